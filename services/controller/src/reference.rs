//! The reference object pose a controller tracks: none while grasping, the pose at the
//! release while stabilising, then the task's displacement of where the manipulation began
//! (in the world's axes, about the object's origin). inhand's controller and the Python
//! module (the Gymnasium environment's observation, a Python controller's log) share it.

use inhand_frames::Phase;
use inhand_model::config::TimingConfig;
use inhand_model::hand::palm_in_world;
use inhand_model::task::Task;
use nalgebra::Isometry3;

/// The reference of one episode, from the object poses it is given cycle by cycle.
#[derive(Debug, Clone)]
pub struct ReferencePose {
    task: Task,
    timing: TimingConfig,
    /// Object pose (palm frame) when it was released: held during stabilisation.
    hold: Option<Isometry3<f64>>,
    /// Sim time and world pose at the start of the manipulate phase.
    manipulate_start: Option<(u64, Isometry3<f64>)>,
}

impl ReferencePose {
    pub fn new(task: Task, timing: TimingConfig) -> Self {
        Self { task, timing, hold: None, manipulate_start: None }
    }

    /// The reference (palm frame) for a state of `phase` at `sim_time_ns` whose object pose
    /// is `object`, or `None` while grasping and at the end.
    pub fn at(&mut self, phase: Phase, sim_time_ns: u64, object: &Isometry3<f64>) -> Option<Isometry3<f64>> {
        match phase {
            Phase::Grasp | Phase::Done => None,
            Phase::Stabilise => Some(*self.hold.get_or_insert(*object)),
            Phase::Manipulate => {
                let mount = palm_in_world();
                let (start_ns, start_world) = *self.manipulate_start.get_or_insert((sim_time_ns, mount * object));
                let t = sim_time_ns.saturating_sub(start_ns) as f64 * 1e-9;
                Some(mount.inverse() * self.task.reference_world(&start_world, t, &self.timing))
            }
        }
    }
}
