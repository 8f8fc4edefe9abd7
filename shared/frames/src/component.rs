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

/// The simulator processes: rapier3d (`inhand-sim-rapier`) and MuJoCo (`inhand-sim-mujoco`) in
/// Rust, or the Python bridge's two engines, PyBullet (`bridge-pybullet`) and MuJoCo again
/// (`bridge-mujoco`, `--sim mujoco-py`: the same library on the same model, to check the hosts
/// against each other).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Engine {
    Rapier,
    Pybullet,
    Mujoco,
    MujocoPy,
}

impl Engine {
    pub const ALL: [Engine; 4] = [Engine::Rapier, Engine::Pybullet, Engine::Mujoco, Engine::MujocoPy];
    /// One host of each engine: what `inhand crossval` compares by default.
    pub const DISTINCT: [Engine; 3] = [Engine::Rapier, Engine::Pybullet, Engine::Mujoco];

    pub fn name(self) -> &'static str {
        match self {
            Engine::Rapier => "rapier",
            Engine::Pybullet => "pybullet",
            Engine::Mujoco => "mujoco",
            Engine::MujocoPy => "mujoco-py",
        }
    }

    /// The simulator process of this engine, for messages.
    pub fn process_name(self) -> &'static str {
        match self {
            Engine::Rapier => "inhand-sim-rapier",
            Engine::Pybullet => "bridge-pybullet",
            Engine::Mujoco => "inhand-sim-mujoco",
            Engine::MujocoPy => "bridge-mujoco",
        }
    }

    /// Whether this engine runs in the Python bridge (lockstep only, socket events).
    pub fn is_python(self) -> bool {
        matches!(self, Engine::Pybullet | Engine::MujocoPy)
    }

    /// Whether this is MuJoCo, on either host (pyramidal friction cones, for one).
    pub fn is_mujoco(self) -> bool {
        matches!(self, Engine::Mujoco | Engine::MujocoPy)
    }
}

/// The process names of `components` in a run on `sim`, comma-separated, for messages.
pub fn process_names(components: &[Component], sim: Engine) -> String {
    components.iter().map(|c| c.process_name(sim)).collect::<Vec<_>>().join(", ")
}
