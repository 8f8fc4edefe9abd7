//! The processes of a run and the physics engines that can take the simulator's place: their
//! names in iceoryx2 (nodes, wake-up events) and in messages.

/// The processes of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Component {
    Simulator,
    Noise,
    Controller,
    Recorder,
}

impl Component {
    pub const ALL: [Component; 4] =
        [Component::Simulator, Component::Noise, Component::Controller, Component::Recorder];

    /// The component's name in its iceoryx2 node (`<name>/<run id>`) and wake-up event.
    pub fn name(self) -> &'static str {
        match self {
            Component::Simulator => "simulator",
            Component::Noise => "noise",
            Component::Controller => "controller",
            Component::Recorder => "recorder",
        }
    }

    /// The process that runs this component when the run's simulator is `sim`.
    pub fn process_name(self, sim: Engine) -> &'static str {
        match self {
            Component::Simulator => sim.process_name(),
            Component::Noise => "inhand-noise",
            Component::Controller => "inhand-controller",
            Component::Recorder => "inhand-recorder",
        }
    }
}

/// The simulator processes: rapier3d (`inhand-sim-rapier`), or PyBullet (`bridge-pybullet`)
/// and MuJoCo (`bridge-mujoco`), the two engines of the Python bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    Rapier,
    Pybullet,
    Mujoco,
}

impl Engine {
    pub const ALL: [Engine; 3] = [Engine::Rapier, Engine::Pybullet, Engine::Mujoco];

    pub fn name(self) -> &'static str {
        match self {
            Engine::Rapier => "rapier",
            Engine::Pybullet => "pybullet",
            Engine::Mujoco => "mujoco",
        }
    }

    /// The simulator process of this engine, for messages.
    pub fn process_name(self) -> &'static str {
        match self {
            Engine::Rapier => "inhand-sim-rapier",
            Engine::Pybullet => "bridge-pybullet",
            Engine::Mujoco => "bridge-mujoco",
        }
    }

    /// Whether this engine runs in the Python bridge (lockstep only, socket events).
    pub fn is_python(self) -> bool {
        self != Engine::Rapier
    }
}

/// The process names of `components` in a run on `sim`, comma-separated, for messages.
pub fn process_names(components: &[Component], sim: Engine) -> String {
    components.iter().map(|c| c.process_name(sim)).collect::<Vec<_>>().join(", ")
}
