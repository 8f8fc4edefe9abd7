//! The episode as the simulator runs it: it owns time and the phases (paper §4). The object is
//! fixed while the fingers close, released for stabilisation, then manipulated.

use crate::scene::{Scene, SceneError, SimSettings};
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, Phase, SimState};
use inhand_model::scenario::{PhaseSteps, Scenario};

/// One episode on rapier.
pub struct Simulation {
    scene: Scene,
    step_s: f64,
    phases: PhaseSteps,
    seq: u64,
    run_tag: u64,
    phase: Phase,
}

impl Simulation {
    pub fn new(scenario: &Scenario, run_tag: u64) -> Result<Self, SceneError> {
        let settings = SimSettings {
            step_s: scenario.step_s,
            gravity_m_s2: scenario.gravity_m_s2,
            force_reading: scenario.force_reading,
            ..SimSettings::default()
        };
        let scene = Scene::new(&scenario.object, &scenario.initial_joint_angles_rad, settings)?;
        Ok(Self { scene, step_s: scenario.step_s, phases: scenario.phases, seq: 0, run_tag, phase: Phase::Grasp })
    }

    /// The simulation of a validated episode (its object, task, timing and gravity).
    pub fn for_episode(episode: &inhand_runtime::Episode, run_tag: u64) -> Result<Self, SceneError> {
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

    pub fn scene(&self) -> &Scene {
        &self.scene
    }
}
