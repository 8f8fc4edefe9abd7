//! The configuration a user can set with `--preset` and `--config FILE.toml`: controller
//! gains, the desired grip force, the episode timing and the references' shape. A preset is a
//! whole configuration; a file overrides the keys it names. Every key is checked: unknown
//! keys and out-of-range values are errors naming the key.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors reading a configuration.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    #[error("config {file}: {message}")]
    Invalid { file: String, message: String },
}

/// Gains of the composite position+force controller (paper eq. 6) and its helpers.
///
/// `u_i` of eq. 6 is the motion of fingertip `i` in one control cycle; the joint targets
/// accumulate those motions, so the position gain is the fraction of the remaining contact
/// step taken per cycle and the force gains act per cycle too.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// k_P^p: fraction of the planned contact step commanded per cycle.
    pub kp_position: f64,
    /// k_stiff: metres of fingertip displacement per newton of force correction.
    pub k_stiff_m_per_n: f64,
    /// k_P^f: proportional force gain (dimensionless, per cycle).
    pub kp_force: f64,
    /// k_I^f: integral force gain, per second.
    pub ki_force_per_s: f64,
    /// Anti-windup: bound on each finger's force-error integral.
    pub force_integral_limit_n_s: f64,
    /// Desired grip force: the mean of the planned contact force magnitudes.
    pub grip_force_n: f64,
    /// Force directions (eq. 3): 0 points every contact force at the contacts' centroid, as
    /// the paper does; 1 makes them parallel to the thumb–fingers opposition axis; between,
    /// a blend. The centroid's directions are mostly sideways for fingers spread along an
    /// object, outside any friction cone, and the fingers slide into each other.
    pub opposition_blend: f64,
    /// Speed at which a fingertip without contact closes along the opposition axis.
    pub approach_speed_m_s: f64,
    /// Anti-windup of the accumulated joint targets: how far they may lead the measured angles.
    pub max_target_lead_rad: f64,
    /// Damping of the damped-least-squares inverse kinematics, metres.
    pub ik_damping_m: f64,
    /// Fingertip centres closer than this are never stepped towards each other (0 disables;
    /// the fingertip spheres are 2 cm across).
    pub min_fingertip_distance_m: f64,
    /// Time constant of the low-pass filter on each contact location, taken in the object's
    /// frame where a contact that does not slide stands still (the paper's micro-manipulation
    /// assumption); 0 uses the raw readings, as the paper does.
    pub contact_filter_s: f64,
    /// Time constant of the low-pass filter on each contact force magnitude; 0 = raw.
    pub force_filter_s: f64,
    /// The command guard around the controller: no joint target moves further than this in
    /// one cycle (the controller's own steps are a few milliradians).
    pub max_target_step_rad: f64,
    /// The reading of eq. 6's `u`. `true`: a per-cycle fingertip motion, added to the previous
    /// cycle's targets, so that the motions accumulate into the servos' lead (the contact
    /// force of indirect force control). `false`: a bounded offset from the measured angles,
    /// remade every cycle with the `offset_*` gains: a touching finger's targets are its
    /// measured angles, plus the IK of `offset_kp_position` × its position error, plus the
    /// joint lead that makes the servos push the force `F = offset_kp_force·Δf +
    /// offset_ki_force_per_s·∫Δf` along f̂ (Jᵀ F f̂ / `servo_stiffness_nm_per_rad`: k_stiff
    /// follows from the servos' stiffness), each joint within `max_target_lead_rad` of its
    /// angle. Fingers without contact close as in the other reading.
    pub accumulate_targets: bool,
    /// The offset reading's position gain: the share of each contact's position error placed
    /// as the fingertip's lead (dimensionless).
    pub offset_kp_position: f64,
    /// The offset reading's force gains: newtons of pushed force per newton of force error,
    /// and per newton-second of its integral (1/s).
    pub offset_kp_force: f64,
    pub offset_ki_force_per_s: f64,
    /// The offset reading's anti-windup, in its own unit: the integral term
    /// `offset_ki_force_per_s·∫Δf` builds at most this force (N). The other reading's
    /// `force_integral_limit_n_s` bounds an integral whose term is a step per cycle.
    pub offset_force_limit_n: f64,
    /// The hand's joint servos' stiffness (N·m/rad), what the offset reading's force lead is
    /// computed with: a property of the hand, not of the object.
    pub servo_stiffness_nm_per_rad: f64,
    /// The load-adaptive grip: each window of `slip_window_s` in which a contact slid (object
    /// and fingertip moving apart there by more than `slip_distance_m`) raises the mean grip
    /// by this rate × the window, up to `grip_max_n`. 0 keeps the grip fixed at
    /// `grip_force_n`, as the paper does.
    pub grip_rise_n_per_s: f64,
    /// Ceiling of the adapted mean grip, within what the servos deliver (the thumb carries
    /// about twice the mean).
    pub grip_max_n: f64,
    /// How fast the grip falls back towards `grip_force_n` once the object has been held
    /// without slip for `grip_hold_s`.
    pub grip_relax_n_per_s: f64,
    pub grip_hold_s: f64,
    /// The grip's base while the tactile readings are late (while their delay scales the
    /// force gains down, see `delay_reference_s`), instead of `grip_force_n` (N; 0: off). A
    /// late reading shows a slide only after the object has gone, so the grip holds with a
    /// margin from the start; slip raises it from there and it relaxes back to this base.
    pub late_grip_force_n: f64,
    pub slip_distance_m: f64,
    pub slip_window_s: f64,
    /// The state estimators for sensors as real hands have them: a fingertip reading the
    /// sensor flags invalid (a dropout) holds the contact's last state instead of ending it,
    /// and the object pose is estimated from the fingertips' kinematics between and through
    /// the delay of the pose samples, corrected by each sample at its own time. `false` takes
    /// every reading as it arrives, as the paper does.
    pub estimate_state: bool,
    /// Time constant over which the pose estimate takes in the pose samples (white tracker
    /// noise is averaged over it), for a tracker of 1 mm of noise; the controller measures its
    /// tracker's noise while the object is fixed and scales this in proportion (up to 1 mm), so
    /// that a noise-free tracker's samples are taken whole. 0 takes each sample whole.
    pub pose_filter_s: f64,
    /// The tactile delay the force gains are set for: when the readings arrive later (the
    /// measured mean age of the tactile samples plus a cycle), k_P^f is scaled by
    /// r = this / delay and k_I^f by r², so that the force loop stays stable. 0: never scaled.
    pub delay_reference_s: f64,
    /// How much faster than the reference itself moves them the position branch may move the
    /// contacts (m/s) while the tactile readings are later than `delay_reference_s`: the force
    /// loop, slowed for the delay, can follow the fingertips only that fast (a step reference
    /// otherwise moves them 5 mm in 30 ms and opens the grip before a reading shows it). All
    /// contacts' steps are scaled alike, so the object's motion keeps its direction. 0: never
    /// limited.
    pub late_contact_speed_m_s: f64,
    /// Whether eq. 6's force branch may move the object: `true` removes from the released
    /// object's force-branch motions their common rigid motion (a translation and a turn of
    /// the contacts, least squares), while the readings are of this cycle, so that the force
    /// loop only squeezes and the position branch alone moves the object (opposite fingers'
    /// force integrals otherwise hold a position error between them); `false` (both presets)
    /// adds each finger's force branch as it is, as the paper does. An option: it loses the
    /// noisy figure eights (docs/design.md).
    pub internal_force_branch: bool,
    /// Whether the force plan carries the load: once the object is released, the net force
    /// of the sensed magnitudes along the planned directions (filtered over `load_filter_s`,
    /// at most `load_max_n`) is added to the zero-net plan, with no finger below its unloaded
    /// plan, and the force branch's rigid motion is removed as `internal_force_branch` does,
    /// so that the force loop does not fight a weight along the contact normals and the
    /// position branch takes the object back to its reference. Only with readings of this
    /// cycle (r = 1). `false` (the paper preset) plans zero net force, as the paper does.
    pub carry_load: bool,
    /// The adaptive grip's grip through the grasp and the release (N, mean; 0: off; with the
    /// grip fixed, `grip_rise_n_per_s` = 0, never): the weight comes onto the
    /// fingers all at once at the release, faster than a slip can be sensed and answered, so
    /// the grasp squeezes with this margin and relaxes back to its base as after slip, once the
    /// released object has been held without slip for `grip_hold_s` (`grip_relax_n_per_s`).
    pub release_grip_force_n: f64,
    /// Time constant of the load estimate (s); 0 takes each cycle's sum whole.
    pub load_filter_s: f64,
    /// The largest load the plan carries (N).
    pub load_max_n: f64,
    /// How long a contact that ended is remembered (s): one that starts again within it
    /// resumes from its filtered location instead of its first reading (force noise dipping
    /// under the sensor's threshold for a sample ends a contact, and each new start took a
    /// reading with the full location noise). 0: every start from its first reading.
    pub contact_memory_s: f64,
    /// How fast a redundant finger (the thumb: five DoFs for a contact point) turns in the
    /// null space of its contact's Jacobian, away from a posture where the contact cannot be
    /// moved one way (rad/s, at a singular posture; less as its mobility nears the floor).
    /// There the damped least squares drops that part of every step, and a position error
    /// along it stays: a thumb in such a posture held the object off its target for the rest
    /// of the episode (under late readings, left there by the speed-bounded step; with readings
    /// of every cycle, the cylinder 0.6 mm off across its axis). 0: off.
    pub null_space_rate_rad_s: f64,
    /// The contact's mobility (the least singular value of its point Jacobian, m/rad) below
    /// which the null-space turn acts.
    pub mobility_floor_m_per_rad: f64,
    /// How fast a redundant finger (the thumb) turns in the null space of its contact's
    /// Jacobian away from a joint limit (rad/s, with a joint driven to its limit; less as it
    /// leaves the last `limit_turn_zone_rad` before it, nothing beyond). A joint held at a
    /// limit takes a DoF out of the IK; the turn keeps it off while the contact stays where it
    /// is. 0: off.
    pub limit_avoidance_rate_rad_s: f64,
    /// How far before each limit the turn away from it begins, judged at the targets (rad).
    pub limit_turn_zone_rad: f64,
    /// How far before each limit a redundant finger's DoF, judged at its measured angle,
    /// hands its share of a step towards the limit to the others (rad): its share falls with
    /// the square of its margin over the zone. 0 (both presets): only at the limit. An option:
    /// 0.15 keeps the thumb off its limits in most of the figure eights' cycles, but lost 8 of
    /// the tuning objects' 38 eights that hold without it.
    pub limit_zone_rad: f64,
    /// When eq. 6's force branch starts acting: from the grasp of the fixed object (both
    /// presets), or only from its release, the phase the paper analyses. Before it, touching
    /// fingers hold their targets and the force integrals stay at zero.
    pub force_branch_from: ForceBranchStart,
}

impl ControllerConfig {
    /// The bound on each finger's force integral ∫Δf (N·s) under the configured reading of u:
    /// `force_integral_limit_n_s` when accumulating, else the offset reading's force limit over
    /// its integral gain (0 without an integral).
    pub fn force_integral_bound_n_s(&self) -> f64 {
        match (self.accumulate_targets, self.offset_ki_force_per_s > 0.0) {
            (true, _) => self.force_integral_limit_n_s,
            (false, true) => self.offset_force_limit_n / self.offset_ki_force_per_s,
            (false, false) => 0.0,
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            kp_position: 0.1,
            k_stiff_m_per_n: 0.001,
            kp_force: 0.05,
            ki_force_per_s: 0.5,
            force_integral_limit_n_s: 0.2,
            grip_force_n: 1.0,
            opposition_blend: 0.9,
            approach_speed_m_s: 0.05,
            max_target_lead_rad: 0.15,
            ik_damping_m: 0.002,
            min_fingertip_distance_m: 0.023,
            contact_filter_s: 0.1,
            force_filter_s: 0.005,
            max_target_step_rad: 0.02,
            accumulate_targets: true,
            offset_kp_position: 1.0,
            offset_kp_force: 0.5,
            offset_ki_force_per_s: 2.0,
            offset_force_limit_n: 5.0,
            servo_stiffness_nm_per_rad: 5.0,
            grip_rise_n_per_s: 50.0,
            grip_max_n: 2.5,
            grip_relax_n_per_s: 0.2,
            grip_hold_s: 1.0,
            late_grip_force_n: 1.5,
            slip_distance_m: 0.0005,
            slip_window_s: 0.02,
            estimate_state: true,
            pose_filter_s: 1.0,
            delay_reference_s: 0.003,
            late_contact_speed_m_s: 0.02,
            internal_force_branch: false,
            carry_load: true,
            release_grip_force_n: 1.5,
            load_filter_s: 0.02,
            load_max_n: 4.0,
            contact_memory_s: 0.05,
            null_space_rate_rad_s: 1.45,
            mobility_floor_m_per_rad: 0.02,
            limit_avoidance_rate_rad_s: 0.2,
            limit_turn_zone_rad: 0.08,
            limit_zone_rad: 0.0,
            force_branch_from: ForceBranchStart::Grasp,
        }
    }
}

/// When eq. 6's force branch starts (`controller.force_branch_from`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ForceBranchStart {
    /// From the grasp phase on, while the object is still fixed.
    #[default]
    Grasp,
    /// Only once the object is released (stabilise and manipulate).
    Release,
}

/// The time course of the translate-y and rotate-y references.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Reference {
    /// A minimum-jerk ramp over `timing.motion_s`, then hold.
    #[default]
    Ramp,
    /// The whole displacement at once when the manipulate phase starts (the paper's "step
    /// responding test"); its tracking errors count from `timing.step_settle_s` on.
    Step,
}

impl Reference {
    pub fn name(self) -> &'static str {
        match self {
            Reference::Ramp => "ramp",
            Reference::Step => "step",
        }
    }
}

/// A whole configuration by name (`--preset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// inhand's controller: directions blended towards the opposition axis, the fingertip
    /// spacing guard, filtered readings; ramp references.
    #[default]
    Inhand,
    /// What the paper specifies: eq. 3's centroid directions, raw readings, no spacing guard;
    /// step references. Where the paper is silent (gains, the reading of u, the IK, the
    /// approach) it keeps inhand's choices.
    Paper,
}

impl Preset {
    pub fn name(self) -> &'static str {
        match self {
            Preset::Inhand => "inhand",
            Preset::Paper => "paper",
        }
    }

    /// The preset's configuration.
    pub fn config(self) -> InhandConfig {
        match self {
            Preset::Inhand => InhandConfig::default(),
            Preset::Paper => InhandConfig {
                controller: ControllerConfig {
                    opposition_blend: 0.0,
                    min_fingertip_distance_m: 0.0,
                    contact_filter_s: 0.0,
                    force_filter_s: 0.0,
                    grip_rise_n_per_s: 0.0,
                    late_grip_force_n: 0.0,
                    carry_load: false,
                    release_grip_force_n: 0.0,
                    estimate_state: false,
                    pose_filter_s: 0.0,
                    delay_reference_s: 0.0,
                    late_contact_speed_m_s: 0.0,
                    contact_memory_s: 0.0,
                    null_space_rate_rad_s: 0.0,
                    ..ControllerConfig::default()
                },
                timing: TimingConfig { reference: Reference::Step, ..TimingConfig::default() },
                sensing: SensingConfig::default(),
                engine: EngineConfig::default(),
                grasp: GraspConfig::default(),
            },
        }
    }
}

/// Durations of the episode's phases and the simulation step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// Simulation step = control period (lockstep: one command per step).
    pub step_s: f64,
    /// Grasp phase (object fixed) length.
    pub grasp_s: f64,
    /// Stabilise phase (object released) length.
    pub stabilise_s: f64,
    /// Ramp time of `translate-y` and `rotate-y`.
    pub motion_s: f64,
    /// Duration of one `figure-eight`.
    pub figure_eight_s: f64,
    /// Hold time after the motion, before the final error is measured.
    pub hold_s: f64,
    /// Shape of the translate-y and rotate-y references: "ramp" or "step" (the figure eight
    /// is always a trajectory).
    pub reference: Reference,
    /// After a step, the time the object is given to settle before its tracking error
    /// counts (the final error is measured at the same moment for both shapes).
    pub step_settle_s: f64,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            step_s: 0.001,
            grasp_s: 0.6,
            stabilise_s: 0.4,
            motion_s: 1.5,
            figure_eight_s: 4.0,
            hold_s: 0.5,
            reference: Reference::Ramp,
            step_settle_s: 0.5,
        }
    }
}

/// The tactile sensor and pose estimate the noise injector models (`[sensing]`, or
/// `--sensor NAME`). Every model is off at its zero; all off, frames pass through bit for bit.
/// The white noise's σ are the episode's `--pos-noise` and `--force-noise` when those are
/// given (non-zero), else the keys here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    /// What a fingertip's force reading is: the normal component of its contact force (every
    /// sensor preset), or the magnitude of the whole contact force, normal and friction (as a
    /// simulator's "contact force magnitude" may be). The simulator makes the reading.
    pub force_reading: ForceReading,
    /// σ of the contact location noise per axis, metres.
    pub position_sigma_m: f64,
    /// σ of the force magnitude noise, newtons.
    pub force_sigma_n: f64,
    /// Correlation time of that noise and of the pose noise (Ornstein–Uhlenbeck, stationary σ
    /// as given); 0 = white, independent every cycle.
    pub correlation_time_s: f64,
    /// σ of each fingertip's location offset, drawn once per episode, metres per axis.
    pub bias_location_m: f64,
    /// σ of each fingertip's force gain error (gain 1 + N(0, σ)), drawn once per episode.
    pub bias_force_gain: f64,
    /// σ of each fingertip's force offset, drawn once per episode, newtons.
    pub bias_force_offset_n: f64,
    /// Tactel pitch on the fingertip's surface, metres (0 = a continuous location).
    pub tactel_pitch_m: f64,
    /// Radius of the pressure patch the tactels see around a contact, metres.
    pub contact_patch_m: f64,
    /// Resolution of the force reading, newtons (0 = continuous).
    pub force_resolution_n: f64,
    /// Contact is reported above this force (0 = the simulator's contact bit).
    pub contact_threshold_n: f64,
    /// A reported contact ends only below threshold − hysteresis.
    pub contact_hysteresis_n: f64,
    /// Probability per fingertip and cycle that a dropout starts (its samples are flagged
    /// invalid). Set this or `dropout_fraction`, not both.
    pub dropout_probability: f64,
    /// Cycles a dropout lasts, when no burst range is set.
    pub dropout_cycles: u32,
    /// Share of the time each fingertip's readings are lost (0 … 0.5); the start probability
    /// per cycle follows from it and the bursts' mean length: p = f / (L̄·(1 − f)).
    pub dropout_fraction: f64,
    /// Dropout bursts last a whole number of cycles drawn uniformly from this range,
    /// seconds (both 0: `dropout_cycles`).
    pub dropout_burst_min_s: f64,
    pub dropout_burst_max_s: f64,
    /// Rate at which the fingertips are sampled (locations and forces), hertz; 0 = every
    /// control cycle. Between samples the last one is held.
    pub tactile_rate_hz: f64,
    /// Delay from a tactile sample to its arrival, seconds, rounded up to whole cycles.
    pub tactile_latency_s: f64,
    /// Rate of the object pose estimate, hertz; 0 = every control cycle.
    pub pose_rate_hz: f64,
    /// Delay from a pose sample to its arrival, seconds, rounded up to whole cycles.
    pub pose_latency_s: f64,
    /// σ of the object position estimate per axis, metres (as from vision).
    pub pose_position_sigma_m: f64,
    /// σ of the object orientation estimate per axis (a small rotation vector), radians.
    pub pose_orientation_sigma_rad: f64,
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self {
            force_reading: ForceReading::Normal,
            position_sigma_m: 0.0,
            force_sigma_n: 0.0,
            correlation_time_s: 0.0,
            bias_location_m: 0.0,
            bias_force_gain: 0.0,
            bias_force_offset_n: 0.0,
            tactel_pitch_m: 0.0,
            contact_patch_m: 0.003,
            force_resolution_n: 0.0,
            contact_threshold_n: 0.0,
            contact_hysteresis_n: 0.0,
            dropout_probability: 0.0,
            dropout_cycles: 1,
            dropout_fraction: 0.0,
            dropout_burst_min_s: 0.0,
            dropout_burst_max_s: 0.0,
            tactile_rate_hz: 0.0,
            tactile_latency_s: 0.0,
            pose_rate_hz: 0.0,
            pose_latency_s: 0.0,
            pose_position_sigma_m: 0.0,
            pose_orientation_sigma_rad: 0.0,
        }
    }
}

/// What a fingertip's force reading measures (`sensing.force_reading`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ForceReading {
    /// The contact force's normal component.
    #[default]
    Normal,
    /// The whole contact force's magnitude, normal and friction.
    Total,
}

/// A tactile sensor by name (`--sensor`): its `[sensing]` table. The values and where they
/// come from are in docs/sensors.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum SensorPreset {
    /// Perfect contacts (every model off).
    Ideal,
    /// The paper's Shadow fingertip sensor: 34 tactels, about 3 mm apart; the paper's noise
    /// (σ_p 5 mm, σ_f 0.3 N), here correlated over 50 ms; contact above 0.05 N.
    Paper,
    /// A SynTouch BioTac-like fingertip: contact location from 19 electrodes (a few mm),
    /// force to 0.06 N, electrodes sampled at 100 Hz (10 ms late).
    Biotac,
    /// A XELA uSkin-like fingertip: 3-axis taxels about 4.7 mm apart, force to about 0.1 N,
    /// read at 100 Hz.
    Uskin,
    /// A hand as it is built: the BioTac-like fingertips (100 Hz, 10 ms late) with 5 % of
    /// their samples lost in bursts of 1–20 ms, and a camera's pose tracker (30 Hz, 40 ms
    /// late, 1 mm / 0.01 rad of white noise per sample).
    Realistic,
}

impl SensorPreset {
    pub fn name(self) -> &'static str {
        match self {
            SensorPreset::Ideal => "ideal",
            SensorPreset::Paper => "paper",
            SensorPreset::Biotac => "biotac",
            SensorPreset::Uskin => "uskin",
            SensorPreset::Realistic => "realistic",
        }
    }

    pub fn sensing(self) -> SensingConfig {
        let base = SensingConfig::default();
        match self {
            SensorPreset::Ideal => base,
            SensorPreset::Paper => SensingConfig {
                position_sigma_m: 0.005,
                force_sigma_n: 0.3,
                correlation_time_s: 0.05,
                tactel_pitch_m: 0.003,
                contact_patch_m: 0.003,
                contact_threshold_n: 0.05,
                contact_hysteresis_n: 0.02,
                ..base
            },
            SensorPreset::Biotac => SensingConfig {
                position_sigma_m: 0.002,
                force_sigma_n: 0.06,
                correlation_time_s: 0.05,
                bias_force_gain: 0.05,
                contact_threshold_n: 0.05,
                contact_hysteresis_n: 0.02,
                tactile_rate_hz: 100.0,
                tactile_latency_s: 0.01,
                ..base
            },
            SensorPreset::Uskin => SensingConfig {
                force_sigma_n: 0.1,
                correlation_time_s: 0.02,
                bias_force_offset_n: 0.05,
                tactel_pitch_m: 0.0047,
                contact_patch_m: 0.003,
                force_resolution_n: 0.01,
                contact_threshold_n: 0.1,
                contact_hysteresis_n: 0.04,
                tactile_rate_hz: 100.0,
                tactile_latency_s: 0.01,
                ..base
            },
            SensorPreset::Realistic => SensingConfig {
                pose_rate_hz: 30.0,
                pose_latency_s: 0.04,
                pose_position_sigma_m: 0.001,
                pose_orientation_sigma_rad: 0.01,
                dropout_fraction: 0.05,
                dropout_burst_min_s: 0.001,
                dropout_burst_max_s: 0.02,
                ..SensorPreset::Biotac.sensing()
            },
        }
    }
}

/// Everything `--config FILE.toml` can set.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InhandConfig {
    pub controller: ControllerConfig,
    pub timing: TimingConfig,
    pub sensing: SensingConfig,
    pub engine: EngineConfig,
    pub grasp: GraspConfig,
}

/// Where the hand waits before it closes on the object (`[grasp]`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraspConfig {
    /// The fingertips' spacing along the object (first to middle, middle to ring), metres.
    /// 0: from the object's length (0.8 × its half length, 22 … 34 mm). Below 20 mm the
    /// fingertip spheres (2 cm across) touch each other from the start.
    pub finger_spread_m: f64,
}

/// Physics-engine settings an engine may offer (`[engine]`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineConfig {
    /// MuJoCo's friction cone: `"elliptic"` (the default, a circular cone for isotropic
    /// friction) or `"pyramidal"` (four-sided, as the paper's engine approximated it). Only
    /// MuJoCo takes `"pyramidal"`; rapier and PyBullet refuse it.
    pub friction_cone: FrictionCone,
}

/// The friction cone's shape (`engine.friction_cone`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrictionCone {
    #[default]
    Elliptic,
    Pyramidal,
}

impl InhandConfig {
    /// The configuration of `preset`, its `[sensing]` table `sensor`'s if one is given, the keys
    /// of `file` (if any) over them, and the reference shape `reference` if one is given.
    pub fn load_with(
        preset: Preset,
        sensor: Option<SensorPreset>,
        file: Option<&Path>,
        reference: Option<Reference>,
    ) -> Result<Self, ConfigError> {
        let mut base = preset.config();
        if let Some(sensor) = sensor {
            base.sensing = sensor.sensing();
        }
        let mut config = match file {
            None => base,
            Some(path) => {
                let name = path.display().to_string();
                let text = std::fs::read_to_string(path)
                    .map_err(|e| ConfigError::Invalid { file: name.clone(), message: e.to_string() })?;
                Self::from_toml_str_over_config(&base, &text, &name)?
            }
        };
        if let Some(reference) = reference {
            config.timing.reference = reference;
            let source = file.map_or_else(|| format!("preset {}", preset.name()), |f| f.display().to_string());
            config.validate().map_err(|message| ConfigError::Invalid { file: source, message })?;
        }
        Ok(config)
    }

    /// The configuration of `preset` with the keys of `file` (if any) over it.
    pub fn load(preset: Preset, file: Option<&Path>) -> Result<Self, ConfigError> {
        Self::load_with(preset, None, file, None)
    }

    /// Reads and validates a TOML file over the default preset.
    pub fn from_toml_file(path: &Path) -> Result<Self, ConfigError> {
        Self::load(Preset::Inhand, Some(path))
    }

    /// Parses and validates TOML text over the default preset; `file` only names the source
    /// in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        Self::from_toml_str_over(Preset::Inhand, text, file)
    }

    /// Parses and validates TOML text; the keys it leaves out are `preset`'s.
    pub fn from_toml_str_over(preset: Preset, text: &str, file: &str) -> Result<Self, ConfigError> {
        Self::from_toml_str_over_config(&preset.config(), text, file)
    }

    /// Parses and validates TOML text; the keys it leaves out are `base`'s.
    pub fn from_toml_str_over_config(base: &InhandConfig, text: &str, file: &str) -> Result<Self, ConfigError> {
        let invalid = |message: String| ConfigError::Invalid { file: file.to_string(), message };
        // Parsed alone first, so that unknown keys and wrong types are named with their line.
        let alone: Self = toml::from_str(text).map_err(|e| invalid(one_line(e.message(), e.span(), text)))?;
        let config = if *base == InhandConfig::default() {
            alone
        } else {
            let mut merged = toml::Table::try_from(base.clone()).expect("a configuration serialises");
            let file_table: toml::Table = toml::from_str(text).map_err(|e| invalid(e.message().to_string()))?;
            for (section, values) in file_table {
                match (merged.get_mut(&section), values) {
                    (Some(toml::Value::Table(base)), toml::Value::Table(keys)) => base.extend(keys),
                    (_, values) => drop(merged.insert(section, values)),
                }
            }
            merged.try_into().map_err(|e: toml::de::Error| invalid(e.message().to_string()))?
        };
        config.validate().map_err(invalid)?;
        Ok(config)
    }

    /// The defaults as TOML: a valid `--config` file.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("plain numeric config serialises")
    }

    /// Checks every value's range; the error names the key.
    pub fn validate(&self) -> Result<(), String> {
        let c = &self.controller;
        let t = &self.timing;
        let s = &self.sensing;
        let checks: [(&str, f64, f64, f64); 68] = [
            ("controller.kp_position", c.kp_position, 0.0, 1.0),
            ("controller.k_stiff_m_per_n", c.k_stiff_m_per_n, 0.0, 0.1),
            ("controller.load_filter_s", c.load_filter_s, 0.0, 10.0),
            ("controller.release_grip_force_n", c.release_grip_force_n, 0.0, 100.0),
            ("controller.load_max_n", c.load_max_n, 0.0, 100.0),
            ("controller.kp_force", c.kp_force, 0.0, 1.0),
            ("controller.ki_force_per_s", c.ki_force_per_s, 0.0, 1000.0),
            ("controller.force_integral_limit_n_s", c.force_integral_limit_n_s, 0.0, 100.0),
            ("controller.grip_force_n", c.grip_force_n, 1e-3, 20.0),
            ("controller.opposition_blend", c.opposition_blend, 0.0, 1.0),
            ("controller.approach_speed_m_s", c.approach_speed_m_s, 0.0, 0.5),
            ("controller.max_target_lead_rad", c.max_target_lead_rad, 0.0, 1.0),
            ("controller.offset_kp_position", c.offset_kp_position, 0.0, 1.0),
            ("controller.offset_kp_force", c.offset_kp_force, 0.0, 10.0),
            ("controller.offset_ki_force_per_s", c.offset_ki_force_per_s, 0.0, 1000.0),
            ("controller.offset_force_limit_n", c.offset_force_limit_n, 0.0, 20.0),
            ("controller.servo_stiffness_nm_per_rad", c.servo_stiffness_nm_per_rad, 0.01, 1000.0),
            ("controller.ik_damping_m", c.ik_damping_m, 1e-6, 0.1),
            ("controller.min_fingertip_distance_m", c.min_fingertip_distance_m, 0.0, 0.05),
            ("controller.contact_filter_s", c.contact_filter_s, 0.0, 10.0),
            ("controller.force_filter_s", c.force_filter_s, 0.0, 10.0),
            ("controller.max_target_step_rad", c.max_target_step_rad, 1e-4, 1.0),
            ("controller.grip_rise_n_per_s", c.grip_rise_n_per_s, 0.0, 1000.0),
            ("controller.grip_max_n", c.grip_max_n, 1e-3, 20.0),
            ("controller.grip_relax_n_per_s", c.grip_relax_n_per_s, 0.0, 100.0),
            ("controller.grip_hold_s", c.grip_hold_s, 0.0, 60.0),
            ("controller.late_grip_force_n", c.late_grip_force_n, 0.0, 10.0),
            ("controller.slip_distance_m", c.slip_distance_m, 1e-5, 0.02),
            ("controller.slip_window_s", c.slip_window_s, 1e-3, 1.0),
            ("controller.pose_filter_s", c.pose_filter_s, 0.0, 10.0),
            ("controller.delay_reference_s", c.delay_reference_s, 0.0, 1.0),
            ("controller.late_contact_speed_m_s", c.late_contact_speed_m_s, 0.0, 1.0),
            ("controller.contact_memory_s", c.contact_memory_s, 0.0, 10.0),
            ("controller.null_space_rate_rad_s", c.null_space_rate_rad_s, 0.0, 10.0),
            ("controller.mobility_floor_m_per_rad", c.mobility_floor_m_per_rad, 1e-4, 1.0),
            ("controller.limit_avoidance_rate_rad_s", c.limit_avoidance_rate_rad_s, 0.0, 10.0),
            ("controller.limit_turn_zone_rad", c.limit_turn_zone_rad, 0.0, 1.0),
            ("controller.limit_zone_rad", c.limit_zone_rad, 0.0, 1.0),
            ("timing.step_s", t.step_s, 1e-4, 0.002),
            ("timing.grasp_s", t.grasp_s, 0.05, 10.0),
            ("timing.stabilise_s", t.stabilise_s, 0.0, 10.0),
            ("timing.motion_s", t.motion_s, 0.05, 60.0),
            ("timing.figure_eight_s", t.figure_eight_s, 0.1, 120.0),
            ("timing.hold_s", t.hold_s, 0.0, 60.0),
            ("timing.step_settle_s", t.step_settle_s, 0.0, 60.0),
            ("sensing.position_sigma_m", s.position_sigma_m, 0.0, 0.05),
            ("sensing.force_sigma_n", s.force_sigma_n, 0.0, 10.0),
            ("sensing.correlation_time_s", s.correlation_time_s, 0.0, 10.0),
            ("sensing.bias_location_m", s.bias_location_m, 0.0, 0.02),
            ("sensing.bias_force_gain", s.bias_force_gain, 0.0, 0.5),
            ("sensing.bias_force_offset_n", s.bias_force_offset_n, 0.0, 2.0),
            ("sensing.tactel_pitch_m", s.tactel_pitch_m, 0.0, 0.015),
            ("sensing.contact_patch_m", s.contact_patch_m, 1e-4, 0.01),
            ("sensing.force_resolution_n", s.force_resolution_n, 0.0, 1.0),
            ("sensing.contact_threshold_n", s.contact_threshold_n, 0.0, 2.0),
            ("sensing.contact_hysteresis_n", s.contact_hysteresis_n, 0.0, 2.0),
            ("sensing.dropout_probability", s.dropout_probability, 0.0, 1.0),
            ("sensing.dropout_cycles", f64::from(s.dropout_cycles), 1.0, 10_000.0),
            ("sensing.dropout_fraction", s.dropout_fraction, 0.0, 0.5),
            ("sensing.dropout_burst_min_s", s.dropout_burst_min_s, 0.0, 10.0),
            ("sensing.dropout_burst_max_s", s.dropout_burst_max_s, 0.0, 10.0),
            ("sensing.tactile_rate_hz", s.tactile_rate_hz, 0.0, 100_000.0),
            ("sensing.tactile_latency_s", s.tactile_latency_s, 0.0, 1.0),
            ("sensing.pose_rate_hz", s.pose_rate_hz, 0.0, 100_000.0),
            ("sensing.pose_latency_s", s.pose_latency_s, 0.0, 1.0),
            ("sensing.pose_position_sigma_m", s.pose_position_sigma_m, 0.0, 0.02),
            ("sensing.pose_orientation_sigma_rad", s.pose_orientation_sigma_rad, 0.0, 0.5),
            ("grasp.finger_spread_m", self.grasp.finger_spread_m, 0.0, 0.04),
        ];
        for (key, value, lo, hi) in checks {
            if !(value.is_finite() && (lo..=hi).contains(&value)) {
                return Err(format!("{key} = {value} is out of range {lo} … {hi}"));
            }
        }
        let spread = self.grasp.finger_spread_m;
        if spread > 0.0 && spread < 0.018 {
            return Err(format!(
                "grasp.finger_spread_m = {spread} is out of range 0.018 … 0.04 (or 0: from the object's length)"
            ));
        }
        if c.grip_rise_n_per_s > 0.0 && c.grip_max_n < c.grip_force_n {
            return Err(format!(
                "controller.grip_max_n = {} is below controller.grip_force_n = {}: the adapted grip starts there",
                c.grip_max_n, c.grip_force_n
            ));
        }
        if s.contact_hysteresis_n > 0.0 && s.contact_hysteresis_n >= s.contact_threshold_n {
            return Err(format!(
                "sensing.contact_hysteresis_n = {} must be below sensing.contact_threshold_n = {}",
                s.contact_hysteresis_n, s.contact_threshold_n
            ));
        }
        if s.dropout_fraction > 0.0 && s.dropout_probability > 0.0 {
            return Err(format!(
                "sensing.dropout_fraction = {} and sensing.dropout_probability = {}: set one of them",
                s.dropout_fraction, s.dropout_probability
            ));
        }
        if s.dropout_burst_max_s < s.dropout_burst_min_s {
            return Err(format!(
                "sensing.dropout_burst_max_s = {} is below sensing.dropout_burst_min_s = {}",
                s.dropout_burst_max_s, s.dropout_burst_min_s
            ));
        }
        for (key, rate) in [("tactile_rate_hz", s.tactile_rate_hz), ("pose_rate_hz", s.pose_rate_hz)] {
            if rate > 0.0 && rate < 0.5 {
                return Err(format!("sensing.{key} = {rate} is below 0.5 Hz (0 means every cycle)"));
            }
        }
        if t.reference == Reference::Step && t.step_settle_s > t.motion_s + t.hold_s {
            return Err(format!(
                "timing.step_settle_s = {} is longer than the manipulate phase (motion_s + hold_s = {} s)",
                t.step_settle_s,
                t.motion_s + t.hold_s
            ));
        }
        Ok(())
    }
}

fn one_line(message: &str, span: Option<std::ops::Range<usize>>, text: &str) -> String {
    let message = message.split_whitespace().collect::<Vec<_>>().join(" ");
    match span {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {message}")
        }
        None => message,
    }
}

#[cfg(test)]
mod tests {
    //! Every shipped default is valid, the printed defaults parse back to themselves, and each
    //! kind of bad input is a one-line error naming the file and the key.
    use super::*;

    #[test]
    fn printed_defaults_are_a_valid_config() {
        let text = InhandConfig::default().to_toml();
        assert_eq!(InhandConfig::from_toml_str(&text, "defaults.toml").unwrap(), InhandConfig::default());
    }

    #[test]
    fn partial_files_keep_the_other_defaults() {
        let config = InhandConfig::from_toml_str("[controller]\ngrip_force_n = 1.5\n", "f.toml").unwrap();
        assert_eq!(config.controller.grip_force_n, 1.5);
        assert_eq!(config.timing, TimingConfig::default());
    }

    fn error_of(text: &str) -> String {
        let err = InhandConfig::from_toml_str(text, "bad.toml").unwrap_err().to_string();
        assert!(err.contains("bad.toml") && !err.contains('\n'), "{err}");
        err
    }

    #[test]
    fn unknown_keys_are_errors() {
        assert!(error_of("[controller]\nkp_postion = 1.0\n").contains("kp_postion"));
        assert!(error_of("[gains]\nkp = 1\n").contains("gains"));
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        assert!(error_of("[controller]\ngrip_force_n = -1.0\n").contains("controller.grip_force_n"));
        assert!(error_of("[timing]\nstep_s = 0.01\n").contains("timing.step_s"));
        assert!(error_of("[controller]\nkp_force = nan\n").contains("controller.kp_force"));
    }

    #[test]
    fn malformed_toml_names_the_line() {
        assert!(error_of("[controller]\nkp_force = \n").contains("line 2"));
        assert!(error_of("[controller]\nkp_force = \"high\"\n").contains("line 2"));
    }

    #[test]
    fn every_key_has_its_range_checked() {
        // Each key below its lower bound, above its upper bound, and not finite.
        let defaults = InhandConfig::default().to_toml();
        let mut table = "";
        let mut checked = 0;
        for line in defaults.lines() {
            if line.starts_with('[') {
                table = line.trim_matches(|c| c == '[' || c == ']');
                continue;
            }
            let Some((key, value)) = line.split_once(" = ") else { continue };
            if value.parse::<f64>().is_err() {
                continue; // a switch or a name: the type checks it (see below)
            }
            // A count: a negative one is refused by its type (naming the line), a huge one by
            // its range (naming the key).
            let count = value.parse::<i64>().is_ok();
            let bads: &[&str] = if count { &["-1", "100000"] } else { &["-1.0", "1e9", "nan"] };
            for bad in bads {
                let text = defaults.replace(line, &format!("{key} = {bad}"));
                let error = error_of(&text);
                let named = error.contains(&format!("{table}.{key}")) || (count && error.contains("line"));
                assert!(named, "{table}.{key} = {bad}: {error}");
            }
            checked += 1;
        }
        assert_eq!(checked, 68, "every numeric key of the config was tried");
        assert!(error_of("[grasp]\nfinger_spread_m = 0.01\n").contains("grasp.finger_spread_m"));
        assert!(error_of("[timing]\nreference = \"impulse\"\n").contains("line 2"));
        assert!(error_of("[controller]\naccumulate_targets = 1\n").contains("line 2"));
        assert!(error_of("[controller]\nforce_branch_from = \"later\"\n").contains("line 2"));
        let release = InhandConfig::from_toml_str("[controller]\nforce_branch_from = \"release\"\n", "f.toml").unwrap();
        assert_eq!(release.controller.force_branch_from, ForceBranchStart::Release);
        let pyramidal = InhandConfig::from_toml_str("[engine]\nfriction_cone = \"pyramidal\"\n", "f.toml").unwrap();
        assert_eq!(pyramidal.engine.friction_cone, FrictionCone::Pyramidal);
        assert!(error_of("[engine]\nfriction_cone = \"round\"\n").contains("line 2"));
        let total = InhandConfig::from_toml_str("[sensing]\nforce_reading = \"total\"\n", "f.toml").unwrap();
        assert_eq!(total.sensing.force_reading, ForceReading::Total);
    }

    #[test]
    fn the_controllers_servo_stiffness_is_the_scenarios() {
        assert_eq!(ControllerConfig::default().servo_stiffness_nm_per_rad, crate::scenario::SERVO.stiffness_nm_per_rad);
    }

    #[test]
    fn the_paper_preset_changes_only_inhands_additions() {
        let (paper, inhand) = (Preset::Paper.config(), Preset::Inhand.config());
        let c = &paper.controller;
        assert_eq!((c.opposition_blend, c.min_fingertip_distance_m), (0.0, 0.0));
        assert_eq!((c.contact_filter_s, c.force_filter_s), (0.0, 0.0));
        assert_eq!(c.grip_rise_n_per_s, 0.0);
        assert_eq!((c.estimate_state, c.pose_filter_s, c.delay_reference_s), (false, 0.0, 0.0));
        assert_eq!(c.late_contact_speed_m_s, 0.0);
        // Off in both: it is an option, measured in docs/design.md.
        assert!(!c.internal_force_branch && !inhand.controller.internal_force_branch);
        assert_eq!(c.contact_memory_s, 0.0);
        assert_eq!(c.null_space_rate_rad_s, 0.0);
        assert_eq!(c.late_grip_force_n, 0.0);
        assert!(!c.carry_load && c.release_grip_force_n == 0.0);
        assert_eq!(paper.timing.reference, Reference::Step);
        // Gains, grip, timing and the helpers both keep are the same.
        let same = ControllerConfig {
            opposition_blend: inhand.controller.opposition_blend,
            min_fingertip_distance_m: inhand.controller.min_fingertip_distance_m,
            contact_filter_s: inhand.controller.contact_filter_s,
            force_filter_s: inhand.controller.force_filter_s,
            grip_rise_n_per_s: inhand.controller.grip_rise_n_per_s,
            estimate_state: inhand.controller.estimate_state,
            pose_filter_s: inhand.controller.pose_filter_s,
            delay_reference_s: inhand.controller.delay_reference_s,
            late_contact_speed_m_s: inhand.controller.late_contact_speed_m_s,
            contact_memory_s: inhand.controller.contact_memory_s,
            null_space_rate_rad_s: inhand.controller.null_space_rate_rad_s,
            late_grip_force_n: inhand.controller.late_grip_force_n,
            carry_load: inhand.controller.carry_load,
            release_grip_force_n: inhand.controller.release_grip_force_n,
            ..c.clone()
        };
        assert_eq!(same, inhand.controller);
        assert_eq!(TimingConfig { reference: Reference::Ramp, ..paper.timing.clone() }, inhand.timing);
    }

    #[test]
    fn a_file_overrides_only_the_keys_it_names_over_its_preset() {
        let text = "[controller]\nopposition_blend = 0.9\n";
        let config = InhandConfig::from_toml_str_over(Preset::Paper, text, "f.toml").unwrap();
        assert_eq!(config.controller.opposition_blend, 0.9);
        assert_eq!(config.controller.contact_filter_s, 0.0);
        assert_eq!(config.timing.reference, Reference::Step);
        // Every preset prints as a file that gives it back over either preset.
        for preset in [Preset::Inhand, Preset::Paper] {
            let text = preset.config().to_toml();
            for base in [Preset::Inhand, Preset::Paper] {
                assert_eq!(InhandConfig::from_toml_str_over(base, &text, "p.toml").unwrap(), preset.config());
            }
        }
        // Unknown keys are still named, over any preset.
        let err = InhandConfig::from_toml_str_over(Preset::Paper, "[controller]\nblend = 1\n", "f.toml").unwrap_err();
        assert!(err.to_string().contains("blend"), "{err}");
    }
}
