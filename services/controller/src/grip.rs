//! A grip that adapts to the load (the paper's open issue of gravity, §5 i): slip raises the
//! mean grip force the force planner is given, a held object lets it relax again.
//!
//! Slip is read from sensed data only, once per window of `slip_window_s`: a contact that
//! moved further than `slip_distance_m` in the object's frame within the window (under the
//! micro-manipulation assumption it stands still there; the contact filter tracks it there),
//! or an object whose distance from a reference that stood still grew by more than
//! `slip_pose_distance_m` (the pose is not low-passed, so it shows a fall first). A slow
//! creep (a fingertip rolling a few mm/s) is not slip; a load the grip cannot carry is. Each slipping
//! window adds `grip_rise_n_per_s × slip_window_s`, up to `grip_max_n`; after `grip_hold_s`
//! without slip the grip falls back towards `grip_force_n` at `grip_relax_n_per_s`. The
//! controller learns no mass and no friction: only that the contacts moved.

use inhand_shared::config::ControllerConfig;
use inhand_shared::frames::FINGERS;
use nalgebra::{Point3, Vector3};

/// What one window started from.
#[derive(Debug, Clone, Copy)]
struct Window {
    cycles: u64,
    /// The object's offset from its reference, and the reference's position (palm frame).
    error_m: Vector3<f64>,
    reference_m: Vector3<f64>,
}

/// Why a window counted as slip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slip {
    /// A contact moved on the object.
    Contact,
    /// The object moved away from a reference that stood still.
    Pose,
}

#[derive(Debug, Clone)]
pub struct GripAdapter {
    grip_n: f64,
    window: Option<Window>,
    /// Each touching contact's filtered location in the object frame at the window's start
    /// (or when it was made, within the window).
    anchors: [Option<Point3<f64>>; FINGERS],
    /// Time since the last slip.
    held_s: f64,
    slips: u32,
}

impl GripAdapter {
    pub fn new(config: &ControllerConfig) -> Self {
        Self { grip_n: config.grip_force_n, window: None, anchors: [None; FINGERS], held_s: 0.0, slips: 0 }
    }

    /// The mean grip force to plan with now.
    pub fn grip_n(&self) -> f64 {
        self.grip_n
    }

    /// Slipping windows so far.
    pub fn slips(&self) -> u32 {
        self.slips
    }

    /// One cycle of a released object: `contacts` are the filtered contact locations in the
    /// object frame (`None`: not touching), `object_m` and `reference_m` the sensed object
    /// position and its reference (palm frame). Returns the slip a window just ended with.
    pub fn update(
        &mut self,
        config: &ControllerConfig,
        contacts: &[Option<Point3<f64>>; FINGERS],
        object_m: &Vector3<f64>,
        reference_m: &Vector3<f64>,
        dt_s: f64,
    ) -> Option<Slip> {
        if config.grip_rise_n_per_s <= 0.0 {
            return None;
        }
        let window_cycles = ((config.slip_window_s / dt_s).round() as u64).max(1);
        let error_m = object_m - reference_m;
        for (anchor, now) in self.anchors.iter_mut().zip(contacts) {
            // A contact made (or made again) anchors where it is.
            *anchor = now.and(anchor.or(*now));
        }
        let start = Window { cycles: 0, error_m, reference_m: *reference_m };
        let window = self.window.get_or_insert(start);
        window.cycles += 1;
        let mut slip = None;
        if window.cycles >= window_cycles {
            slip = slip_in(window, &self.anchors, contacts, &error_m, reference_m, config);
            *window = start;
            self.anchors = *contacts;
        }
        if slip.is_some() {
            self.slips += 1;
            self.held_s = 0.0;
            self.grip_n = (self.grip_n + config.grip_rise_n_per_s * config.slip_window_s).min(config.grip_max_n);
        } else {
            self.held_s += dt_s;
            if self.held_s >= config.grip_hold_s {
                self.grip_n = (self.grip_n - config.grip_relax_n_per_s * dt_s).max(config.grip_force_n);
            }
        }
        slip
    }
}

/// Whether the window that started at `window` ends in slip.
fn slip_in(
    window: &Window,
    anchors: &[Option<Point3<f64>>; FINGERS],
    contacts: &[Option<Point3<f64>>; FINGERS],
    error_m: &Vector3<f64>,
    reference_m: &Vector3<f64>,
    config: &ControllerConfig,
) -> Option<Slip> {
    let distance_m = config.slip_distance_m;
    let moved_on_object = anchors
        .iter()
        .zip(contacts)
        .any(|(anchor, now)| matches!((anchor, now), (Some(a), Some(b)) if (b - a).norm() > distance_m));
    if moved_on_object {
        return Some(Slip::Contact);
    }
    let pose_m = config.slip_pose_distance_m;
    let reference_still = (reference_m - window.reference_m).norm() < pose_m;
    let drifted = error_m.norm() - window.error_m.norm() > pose_m;
    (reference_still && drifted).then_some(Slip::Pose)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn adaptive() -> ControllerConfig {
        ControllerConfig::default()
    }

    /// A contact on the object, sliding along it at a given rate.
    struct Probe {
        adapter: GripAdapter,
        config: ControllerConfig,
        along_m: f64,
    }

    impl Probe {
        fn new(config: ControllerConfig) -> Self {
            Self { adapter: GripAdapter::new(&config), config, along_m: 0.01 }
        }

        /// Slipping windows in `cycles` of 1 ms with the contact sliding this far per cycle.
        fn run(&mut self, cycles: usize, slide_m_per_cycle: f64) -> u32 {
            let mut slips = 0;
            for _ in 0..cycles {
                self.along_m += slide_m_per_cycle;
                let contacts = [Some(Point3::new(0.0, 0.0, self.along_m)); FINGERS];
                let zero = Vector3::zeros();
                slips += self.adapter.update(&self.config, &contacts, &zero, &zero, 0.001).is_some() as u32;
            }
            slips
        }
    }

    #[test]
    fn a_sliding_contact_raises_the_grip_up_to_its_maximum() {
        let mut probe = Probe::new(adaptive());
        // 100 mm/s along the object: every window slips.
        let slips = probe.run(2000, 1e-4);
        assert!(slips >= 99, "{slips}");
        assert_eq!(probe.adapter.grip_n(), probe.config.grip_max_n);
    }

    #[test]
    fn a_held_object_keeps_and_then_relaxes_its_grip() {
        let mut probe = Probe::new(adaptive());
        let config = probe.config.clone();
        probe.run(100, 1e-4);
        let raised = probe.adapter.grip_n();
        assert!(raised > config.grip_force_n);
        // Still for less than the hold time: the grip stays.
        let hold_cycles = (config.grip_hold_s * 1000.0) as usize;
        assert_eq!(probe.run(hold_cycles - 10, 0.0), 0);
        assert_eq!(probe.adapter.grip_n(), raised);
        // Then it relaxes at the configured rate, down to the base grip and no further.
        probe.run(210, 0.0);
        let relaxed = raised - config.grip_relax_n_per_s * 0.2;
        assert!((probe.adapter.grip_n() - relaxed).abs() < 0.01, "{} vs {relaxed}", probe.adapter.grip_n());
        probe.run(100_000, 0.0);
        assert_eq!(probe.adapter.grip_n(), config.grip_force_n);
    }

    #[test]
    fn an_object_leaving_a_still_reference_is_slip_a_moving_reference_is_not() {
        let config = adaptive();
        let mut adapter = GripAdapter::new(&config);
        let contacts = [Some(Point3::origin()); FINGERS];
        let mut slips = Vec::new();
        for k in 0..200 {
            // The object falls at 40 mm/s while the reference stands still.
            let object = Vector3::new(0.0, 0.0, -4e-5 * k as f64);
            slips.extend(adapter.update(&config, &contacts, &object, &Vector3::zeros(), 0.001));
        }
        assert!(!slips.is_empty() && slips.iter().all(|s| *s == Slip::Pose));
        // A step of the reference (the object far from it, then closing in) is no slip.
        let mut adapter = GripAdapter::new(&config);
        let reference = Vector3::new(0.0, 0.005, 0.0);
        for k in 0..200 {
            let object = Vector3::new(0.0, 0.005 * (1.0 - (-(k as f64) / 50.0).exp()), 0.0);
            let reference = if k < 10 { Vector3::zeros() } else { reference };
            assert_eq!(adapter.update(&config, &contacts, &object, &reference, 0.001), None, "cycle {k}");
        }
    }

    #[test]
    fn no_rise_rate_is_the_fixed_grip() {
        let mut probe = Probe::new(ControllerConfig { grip_rise_n_per_s: 0.0, ..adaptive() });
        assert_eq!(probe.run(2000, 1e-4), 0);
        assert_eq!(probe.adapter.grip_n(), probe.config.grip_force_n);
    }
}
