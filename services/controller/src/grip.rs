//! A grip that adapts to the load (the paper's open issue of gravity, §5 i): slip raises the
//! mean grip force the force planner is given, a held object lets it relax again.
//!
//! Slip is the relative motion of object and fingertip at a contact, read from sensed data
//! only: over each window of `slip_window_s`, the object's point under a contact moves as the
//! sensed object pose does, the fingertip's point as the fingertip does (the hand's own
//! kinematics at the measured joint angles); their difference is how far the contact slid.
//! A contact that rolls moves on the object and on the fingertip alike and does not count:
//! the contact's drift in the object frame alone cannot tell rolling from sliding (the light
//! cylinder's contacts roll over a millimetre in the 5 mm translation). A window whose slide
//! exceeds `slip_distance_m` at any contact is slip: it adds `grip_rise_n_per_s ×
//! slip_window_s`, up to `grip_max_n`. Slow slides are not: Bullet's contacts creep over a
//! held object at about 1.5 mm/s, and a grip raised for that only shakes the object. After
//! `grip_hold_s` without slip the grip falls back towards `grip_force_n` at
//! `grip_relax_n_per_s`. The controller learns no mass and no friction: only that the
//! contacts slid.

use inhand_frames::FINGERS;
use inhand_model::config::ControllerConfig;
use nalgebra::{Isometry3, Point3, Vector3};

/// The sensed geometry of one cycle, palm frame.
#[derive(Debug, Clone, Copy)]
pub struct Contacts {
    /// Each touching contact's (filtered) location; `None`: not touching.
    pub locations: [Option<Point3<f64>>; FINGERS],
    /// The sensed object pose.
    pub object: Isometry3<f64>,
    /// Each fingertip's distal link pose, from the measured joint angles.
    pub tips: [Isometry3<f64>; FINGERS],
}

impl Contacts {
    /// How far each contact touching now and at `start` slid between the two.
    fn slides_since(&self, start: &Contacts) -> [Option<Vector3<f64>>; FINGERS] {
        let object_motion = self.object * start.object.inverse();
        std::array::from_fn(|i| {
            let (p, _) = (start.locations[i]?, self.locations[i]?);
            let tip_motion = self.tips[i] * start.tips[i].inverse();
            Some(object_motion * p - tip_motion * p)
        })
    }
}

#[derive(Debug, Clone)]
pub struct GripAdapter {
    grip_n: f64,
    /// The grip it relaxes back to: `grip_force_n`, or `late_grip_force_n` once the readings
    /// are late.
    base_n: f64,
    /// The window's start and its cycles so far.
    window: Option<(Contacts, u64)>,
    /// Time since the last slip.
    held_s: f64,
}

impl GripAdapter {
    pub fn new(config: &ControllerConfig) -> Self {
        Self { grip_n: config.grip_force_n, base_n: config.grip_force_n, window: None, held_s: 0.0 }
    }

    /// The mean grip force to plan with now.
    pub fn grip_n(&self) -> f64 {
        self.grip_n
    }

    /// Raises the base to `base_n` (never lowers it), and the grip with it.
    pub fn raise_base(&mut self, base_n: f64) {
        if base_n > self.base_n {
            self.grip_n += base_n - self.base_n;
            self.base_n = base_n;
        }
    }

    /// Lifts the grip to at least `grip_n` now, as after slip: it relaxes back to the base once
    /// the object has been held without slip for `grip_hold_s`.
    pub fn lift(&mut self, grip_n: f64) {
        if grip_n > self.grip_n {
            self.grip_n = grip_n;
            self.held_s = 0.0;
        }
    }

    /// One cycle of a released object. Returns whether a window just ended with slip, or
    /// `seen_elsewhere` (slip another check saw this cycle) raised the grip.
    /// `noise_m` widens the slip distance by what the pose's noise alone can move it.
    pub fn update(
        &mut self,
        config: &ControllerConfig,
        now: &Contacts,
        dt_s: f64,
        noise_m: f64,
        seen_elsewhere: bool,
    ) -> bool {
        if config.grip_rise_n_per_s <= 0.0 {
            return false;
        }
        let window_cycles = ((config.slip_window_s / dt_s).round() as u64).max(1);
        let (start, cycles) = self.window.get_or_insert((*now, 0));
        *cycles += 1;
        let mut slip = false;
        if *cycles >= window_cycles {
            let threshold = config.slip_distance_m + noise_m;
            slip = now.slides_since(start).iter().flatten().any(|s| s.norm() > threshold);
            self.window = Some((*now, 0));
        }
        slip |= seen_elsewhere;
        if slip {
            self.held_s = 0.0;
            self.grip_n = (self.grip_n + config.grip_rise_n_per_s * config.slip_window_s).min(config.grip_max_n);
        } else {
            self.held_s += dt_s;
            if self.held_s >= config.grip_hold_s {
                self.grip_n = (self.grip_n - config.grip_relax_n_per_s * dt_s).max(self.base_n);
            }
        }
        slip
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn adaptive() -> ControllerConfig {
        ControllerConfig::default()
    }

    /// Fingertips holding an object: the object moves down (−z) at its rate, the fingertips
    /// at theirs; `slide` is how fast the object moves through the fingers.
    struct Probe {
        adapter: GripAdapter,
        config: ControllerConfig,
        object_z_m: f64,
        tips_z_m: f64,
    }

    impl Probe {
        fn new(config: ControllerConfig) -> Self {
            Self { adapter: GripAdapter::new(&config), config, object_z_m: 0.0, tips_z_m: 0.0 }
        }

        fn contacts(&self) -> Contacts {
            let object = Isometry3::translation(0.0, 0.0, self.object_z_m);
            let tips = [Isometry3::translation(0.0, 0.0, self.tips_z_m); FINGERS];
            // Each contact on the fingertip's sphere, 1 cm below its link frame.
            let locations = std::array::from_fn(|i| Some(tips[i] * Point3::new(0.0, 0.0, -0.01)));
            Contacts { locations, object, tips }
        }

        /// Slipping windows in `cycles` of 1 ms, the object sliding `slide` m per cycle past
        /// fingertips that move `carry` m per cycle along with it.
        fn run(&mut self, cycles: usize, slide: f64, carry: f64) -> u32 {
            let mut slips = 0;
            for _ in 0..cycles {
                self.object_z_m -= slide + carry;
                self.tips_z_m -= carry;
                slips += self.adapter.update(&self.config, &self.contacts(), 0.001, 0.0, false) as u32;
            }
            slips
        }
    }

    #[test]
    fn a_sliding_contact_raises_the_grip_up_to_its_maximum() {
        let mut probe = Probe::new(adaptive());
        // 100 mm/s through the fingers: every 20 ms window slides 2 mm.
        let slips = probe.run(2000, 1e-4, 0.0);
        assert!(slips >= 99, "{slips}");
        assert_eq!(probe.adapter.grip_n(), probe.config.grip_max_n);
    }

    #[test]
    fn an_object_carried_by_the_fingertips_does_not_slip_however_fast() {
        let mut probe = Probe::new(adaptive());
        assert_eq!(probe.run(2000, 0.0, 1e-4), 0);
        assert_eq!(probe.adapter.grip_n(), probe.config.grip_force_n);
    }

    #[test]
    fn a_rolling_contact_is_no_slip() {
        // The object turns about a fingertip's contact point and the fingertip turns with it:
        // the contact moves on the object, but nothing slides.
        let config = adaptive();
        let mut adapter = GripAdapter::new(&config);
        let pivot = Point3::new(0.0, 0.02, 0.0);
        for k in 0..1000 {
            let turn = Isometry3::rotation_wrt_point(
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 4e-4 * k as f64),
                pivot,
            );
            let contacts = Contacts { locations: [Some(pivot); FINGERS], object: turn, tips: [turn; FINGERS] };
            assert!(!adapter.update(&config, &contacts, 0.001, 0.0, false), "cycle {k}");
        }
    }

    #[test]
    fn a_held_object_keeps_and_then_relaxes_its_grip() {
        let mut probe = Probe::new(adaptive());
        let config = probe.config.clone();
        probe.run(100, 1e-4, 0.0);
        let raised = probe.adapter.grip_n();
        assert!(raised > config.grip_force_n);
        // Still for less than the hold time: the grip stays.
        let hold_cycles = (config.grip_hold_s * 1000.0) as usize;
        assert_eq!(probe.run(hold_cycles - 10, 0.0, 0.0), 0);
        assert_eq!(probe.adapter.grip_n(), raised);
        // Then it relaxes at the configured rate, down to the base grip and no further.
        probe.run(210, 0.0, 0.0);
        let relaxed = raised - config.grip_relax_n_per_s * 0.2;
        assert!((probe.adapter.grip_n() - relaxed).abs() < 0.01, "{} vs {relaxed}", probe.adapter.grip_n());
        probe.run(100_000, 0.0, 0.0);
        assert_eq!(probe.adapter.grip_n(), config.grip_force_n);
    }

    #[test]
    fn a_slow_slide_is_not_slip() {
        let mut probe = Probe::new(adaptive());
        // 4 mm/s, for 2 s: 0.08 mm per window, far below the window's threshold.
        assert_eq!(probe.run(2000, 4e-6, 0.0), 0);
        assert_eq!(probe.adapter.grip_n(), probe.config.grip_force_n);
    }

    #[test]
    fn a_raised_base_lifts_the_grip_and_is_what_it_relaxes_to() {
        let mut probe = Probe::new(adaptive());
        let config = probe.config.clone();
        probe.adapter.raise_base(2.0);
        assert_eq!(probe.adapter.grip_n(), 2.0);
        // A lower base later changes nothing.
        probe.adapter.raise_base(1.5);
        assert_eq!(probe.adapter.grip_n(), 2.0);
        // Slip raises it from the base; held, it relaxes back to the base, not below.
        probe.run(100, 1e-4, 0.0);
        assert!(probe.adapter.grip_n() > 2.0);
        probe.run(100_000, 0.0, 0.0);
        assert_eq!(probe.adapter.grip_n(), 2.0);
        assert!(config.grip_force_n < 2.0);
    }

    #[test]
    fn no_rise_rate_is_the_fixed_grip() {
        let mut probe = Probe::new(ControllerConfig { grip_rise_n_per_s: 0.0, ..adaptive() });
        assert_eq!(probe.run(2000, 1e-4, 0.0), 0);
        assert_eq!(probe.adapter.grip_n(), probe.config.grip_force_n);
    }
}
