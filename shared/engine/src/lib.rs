//! What every simulator process shares, whatever its engine: the episode as the simulator
//! runs it. It owns time and the phases (paper §4): the object is fixed while the fingers
//! close, released for stabilisation, then manipulated. An engine brings its [`Scene`].

use inhand_frames::{FINGERS, FingertipContact, FrameHeader, GroundTruth, JOINTS, JointCommand, Phase, Pose, SimState};
use inhand_model::scenario::{PhaseSteps, Scenario};
use inhand_roles::source::Source;

/// What one physics step senses.
#[derive(Debug, Clone, Copy)]
pub struct Sensed {
    pub joint_angles_rad: [f64; JOINTS],
    pub fingertips: [FingertipContact; FINGERS],
    pub object_pose_palm: Pose,
    pub truth: GroundTruth,
}

/// One engine's hand and object, built from the scenario.
pub trait Scene: Sized {
    type Error: From<inhand_model::hand::Unreachable>;
    /// The scene of `scenario`, the object fixed where it starts.
    fn for_scenario(scenario: &Scenario) -> Result<Self, Self::Error>;
    /// What the last step left: joints, fingertips, the object's pose and the ground truth
    /// (its header left for the episode).
    fn sense(&self) -> Sensed;
    /// The servos' targets from now on.
    fn command(&mut self, targets: &[f64; JOINTS]);
    /// One physics step of the scenario's length.
    fn step(&mut self);
    /// Holds the object where it started, or frees it.
    fn set_object_fixed(&mut self, fixed: bool);
    /// Why the scene cannot go on, once it cannot (a Python engine's exception).
    fn fault(&self) -> Option<String> {
        None
    }
}

/// One episode on one engine's scene.
pub struct Simulation<S> {
    scene: S,
    step_s: f64,
    phases: PhaseSteps,
    seq: u64,
    run_tag: u64,
    phase: Phase,
}

impl<S: Scene> Simulation<S> {
    pub fn new(scenario: &Scenario, run_tag: u64) -> Result<Self, S::Error> {
        Ok(Self::with_scene(S::for_scenario(scenario)?, scenario, run_tag))
    }

    /// The episode of `scenario` on a scene built elsewhere (a Python bridge's).
    pub fn with_scene(scene: S, scenario: &Scenario, run_tag: u64) -> Self {
        Self { scene, step_s: scenario.step_s, phases: scenario.phases, seq: 0, run_tag, phase: Phase::Grasp }
    }

    /// The simulation of a validated episode (its object, task, timing and gravity).
    pub fn for_episode(episode: &inhand_model::Episode, run_tag: u64) -> Result<Self, S::Error> {
        Self::new(&Scenario::for_episode(episode)?, run_tag)
    }

    /// Number of steps in the whole episode.
    pub fn total_steps(&self) -> u64 {
        self.phases.total_steps
    }

    pub fn seq(&self) -> u64 {
        self.seq
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The sensed state and the ground truth of the current step.
    pub fn observe(&self) -> (SimState, GroundTruth) {
        let sensed = self.scene.sense();
        let header = FrameHeader {
            seq: self.seq,
            sim_time_ns: (self.seq as f64 * self.step_s * 1e9).round() as u64,
            send_time_ns: 0,
            recv_time_ns: 0,
            run_tag: self.run_tag,
            phase: self.phase as u32,
            flags: 0,
        };
        let state = SimState {
            header,
            joint_angles_rad: sensed.joint_angles_rad,
            fingertips: sensed.fingertips,
            object_pose_palm: sensed.object_pose_palm,
            // The simulator's readings are of this instant.
            tactile_time_ns: header.sim_time_ns,
            pose_time_ns: header.sim_time_ns,
        };
        (state, GroundTruth { header, ..sensed.truth })
    }

    /// Applies the command answering the current state and advances one step.
    pub fn advance(&mut self, command: &JointCommand) {
        self.scene.command(&command.target_joint_angles_rad);
        self.scene.step();
        self.seq += 1;
        let next = self.phases.phase_at(self.seq);
        if self.phase == Phase::Grasp && next != Phase::Grasp {
            self.scene.set_object_fixed(false);
        }
        self.phase = next;
    }

    pub fn scene(&self) -> &S {
        &self.scene
    }
}

impl<S: Scene> Source for Simulation<S> {
    fn observe(&self) -> (SimState, GroundTruth) {
        Simulation::observe(self)
    }

    fn advance(&mut self, command: &JointCommand) {
        Simulation::advance(self, command)
    }

    fn fault(&self) -> Option<String> {
        self.scene.fault()
    }
}
