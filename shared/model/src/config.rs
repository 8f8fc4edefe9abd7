//! The configuration a user can set with `--preset` and `--config FILE.toml`: controller
//! gains, the desired grip force, the episode timing and the references' shape. A preset is a
//! whole configuration; a file overrides the keys it names. Every key is checked: unknown
//! keys and out-of-range values are errors naming the key.

mod keys;

pub use keys::{Bounds, Key, KeyValue, range, unit_of};
use keys::{config_table, named_key_value};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors reading a configuration; each names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("config {file}: {message}")]
    Read { file: String, message: String },
    /// Not TOML, or a value of the wrong type (a name that is none, a negative count).
    #[error("config {file}: {message}")]
    Parse { file: String, message: String },
    /// A table or key no configuration has.
    #[error("config {file}: line {line}: unknown key {key} (every key is in docs/config.md)")]
    UnknownKey { file: String, key: String, line: usize },
    /// A value outside its key's range, or values that contradict each other.
    #[error("config {file}: {problem}")]
    Value { file: String, problem: ConfigProblem },
}

/// What is wrong with a configuration's values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigProblem {
    /// `key` (`table.name`) is outside `lo … hi`; `note` says what else it may be.
    #[error("{key} = {value} is out of range {lo} … {hi}{note}")]
    OutOfRange { key: String, value: f64, lo: f64, hi: f64, note: &'static str },
    /// Two keys' values contradict each other.
    #[error("{0}")]
    Conflict(String),
}

config_table! {
    /// Gains of the composite position+force controller (paper eq. 6) and its helpers.
    ///
    /// `u_i` of eq. 6 is the motion of fingertip `i` in one control cycle; the joint targets
    /// accumulate those motions, so the position gain is the fraction of the remaining contact
    /// step taken per cycle and the force gains act per cycle too.
    pub struct ControllerConfig in "controller" {
        /// k_P^p: fraction of the planned contact step commanded per cycle.
        kp_position: f64 = 0.1, range(0.0, 1.0);
        /// k_stiff: metres of fingertip displacement per newton of force correction.
        k_stiff_m_per_n: f64 = 0.001, range(0.0, 0.1);
        /// k_P^f: proportional force gain (dimensionless, per cycle).
        kp_force: f64 = 0.05, range(0.0, 1.0);
        /// k_I^f: integral force gain, per second.
        ki_force_per_s: f64 = 0.5, range(0.0, 1000.0);
        /// Anti-windup: bound on each finger's force-error integral.
        force_integral_limit_n_s: f64 = 0.2, range(0.0, 100.0);
        /// Desired grip force: the mean of the planned contact force magnitudes.
        grip_force_n: f64 = 1.0, range(1e-3, 20.0);
        /// Force directions (eq. 3): 0 points every contact force at the contacts' centroid, as
        /// the paper does; 1 makes them parallel to the thumb–fingers opposition axis; between,
        /// a blend. The centroid's directions are mostly sideways for fingers spread along an
        /// object, outside any friction cone, and the fingers slide into each other.
        opposition_blend: f64 = 0.9, range(0.0, 1.0);
        /// Speed at which a fingertip without contact closes along the opposition axis.
        approach_speed_m_s: f64 = 0.05, range(0.0, 0.5);
        /// Anti-windup of the accumulated joint targets: how far they may lead the measured angles.
        max_target_lead_rad: f64 = 0.15, range(0.0, 1.0);
        /// Damping of the damped-least-squares inverse kinematics, metres.
        ik_damping_m: f64 = 0.002, range(1e-6, 0.1);
        /// Fingertip centres closer than this are never stepped towards each other (0 disables;
        /// the fingertip spheres are 2 cm across).
        min_fingertip_distance_m: f64 = 0.023, range(0.0, 0.05);
        /// Time constant of the low-pass filter on each contact location, taken in the object's
        /// frame where a contact that does not slide stands still (the paper's micro-manipulation
        /// assumption); 0 uses the raw readings, as the paper does.
        contact_filter_s: f64 = 0.1, range(0.0, 10.0);
        /// Time constant of the low-pass filter on each contact force magnitude; 0 = raw.
        force_filter_s: f64 = 0.005, range(0.0, 10.0);
        /// The command guard around the controller: no joint target moves further than this in
        /// one cycle (the controller's own steps are a few milliradians).
        max_target_step_rad: f64 = 0.02, range(1e-4, 1.0);
        /// The reading of eq. 6's `u`. `true`: a per-cycle fingertip motion, added to the previous
        /// cycle's targets, so that the motions accumulate into the servos' lead (the contact
        /// force of indirect force control). `false`: a bounded offset from the measured angles,
        /// remade every cycle with the `offset_*` gains: a touching finger's targets are its
        /// measured angles, plus the IK of `offset_kp_position` × its position error, plus the
        /// joint lead that makes the servos push the force `F = offset_kp_force·Δf +
        /// offset_ki_force_per_s·∫Δf` along f̂ (Jᵀ F f̂ / `servo_stiffness_nm_per_rad`: k_stiff
        /// follows from the servos' stiffness), each joint within `max_target_lead_rad` of its
        /// angle. Fingers without contact close as in the other reading.
        accumulate_targets: bool = true, Bounds::Any;
        /// The offset reading's position gain: the share of each contact's position error placed
        /// as the fingertip's lead (dimensionless).
        offset_kp_position: f64 = 1.0, range(0.0, 1.0);
        /// The offset reading's proportional force gain: newtons of pushed force per newton of
        /// force error.
        offset_kp_force: f64 = 0.5, range(0.0, 10.0);
        /// The offset reading's integral force gain: newtons of pushed force per newton-second of
        /// the force error's integral.
        offset_ki_force_per_s: f64 = 2.0, range(0.0, 1000.0);
        /// The offset reading's anti-windup, in its own unit: the integral term
        /// `offset_ki_force_per_s·∫Δf` builds at most this force (N). The other reading's
        /// `force_integral_limit_n_s` bounds an integral whose term is a step per cycle.
        offset_force_limit_n: f64 = 5.0, range(0.0, 20.0);
        /// The hand's joint servos' stiffness (N·m/rad), what the offset reading's force lead is
        /// computed with: a property of the hand, not of the object.
        servo_stiffness_nm_per_rad: f64 = 5.0, range(0.01, 1000.0);
        /// The load-adaptive grip: each window of `slip_window_s` in which a contact slid (object
        /// and fingertip moving apart there by more than `slip_distance_m`) raises the mean grip
        /// by this rate × the window, up to `grip_max_n`. 0 keeps the grip fixed at
        /// `grip_force_n`, as the paper does.
        grip_rise_n_per_s: f64 = 50.0, range(0.0, 1000.0);
        /// Ceiling of the adapted mean grip, within what the servos deliver (the thumb carries
        /// about twice the mean).
        grip_max_n: f64 = 2.5, range(1e-3, 20.0);
        /// How fast the grip falls back towards `grip_force_n` once the object has been held
        /// without slip for `grip_hold_s`.
        grip_relax_n_per_s: f64 = 0.2, range(0.0, 100.0);
        /// How long the object must be held without slip before the grip relaxes, seconds.
        grip_hold_s: f64 = 1.0, range(0.0, 60.0);
        /// The grip's base while the tactile readings are late (while their delay scales the
        /// force gains down, see `delay_reference_s`), instead of `grip_force_n` (N; 0: off). A
        /// late reading shows a slide only after the object has gone, so the grip holds with a
        /// margin from the start; slip raises it from there and it relaxes back to this base.
        late_grip_force_n: f64 = 1.5, range(0.0, 10.0);
        /// How far object and fingertip must move apart at a contact within a window for it to
        /// count as a slide (see `grip_rise_n_per_s`), metres.
        slip_distance_m: f64 = 0.0005, range(1e-5, 0.02);
        /// The window over which slides are looked for, seconds.
        slip_window_s: f64 = 0.02, range(1e-3, 1.0);
        /// The state estimators for sensors as real hands have them: a fingertip reading the
        /// sensor flags invalid (a dropout) holds the contact's last state instead of ending it,
        /// and the object pose is estimated from the fingertips' kinematics between and through
        /// the delay of the pose samples, corrected by each sample at its own time. `false` takes
        /// every reading as it arrives, as the paper does.
        estimate_state: bool = true, Bounds::Any;
        /// Time constant over which the pose estimate takes in the pose samples (white tracker
        /// noise is averaged over it), for a tracker of 1 mm of noise; the controller measures its
        /// tracker's noise while the object is fixed and scales this in proportion (up to 1 mm), so
        /// that a noise-free tracker's samples are taken whole. 0 takes each sample whole.
        pose_filter_s: f64 = 1.0, range(0.0, 10.0);
        /// The tactile delay the force gains are set for: when the readings arrive later (the
        /// measured mean age of the tactile samples plus a cycle), k_P^f is scaled by
        /// r = this / delay and k_I^f by r², so that the force loop stays stable. 0: never scaled.
        delay_reference_s: f64 = 0.003, range(0.0, 1.0);
        /// How much faster than the reference itself moves them the position branch may move the
        /// contacts (m/s) while the tactile readings are later than `delay_reference_s`: the force
        /// loop, slowed for the delay, can follow the fingertips only that fast (a step reference
        /// otherwise moves them 5 mm in 30 ms and opens the grip before a reading shows it). All
        /// contacts' steps are scaled alike, so the object's motion keeps its direction. 0: never
        /// limited.
        late_contact_speed_m_s: f64 = 0.02, range(0.0, 1.0);
        /// Whether eq. 6's force branch may move the object: `true` removes from the released
        /// object's force-branch motions their common rigid motion (a translation and a turn of
        /// the contacts, least squares), while the readings are of this cycle, so that the force
        /// loop only squeezes and the position branch alone moves the object (opposite fingers'
        /// force integrals otherwise hold a position error between them); `false` (both presets)
        /// adds each finger's force branch as it is, as the paper does. An option: it loses the
        /// noisy figure eights (docs/design.md).
        internal_force_branch: bool = false, Bounds::Any;
        /// Whether the force plan carries the load: once the object is released, the net force
        /// of the sensed magnitudes along the planned directions (filtered over `load_filter_s`,
        /// at most `load_max_n`) is added to the zero-net plan, with no finger below its unloaded
        /// plan, and the force branch's rigid motion is removed as `internal_force_branch` does,
        /// so that the force loop does not fight a weight along the contact normals and the
        /// position branch takes the object back to its reference. Only with readings of this
        /// cycle (r = 1). `false` (the paper preset) plans zero net force, as the paper does.
        carry_load: bool = true, Bounds::Any;
        /// The adaptive grip's grip through the grasp and the release (N, mean; 0: off; with the
        /// grip fixed, `grip_rise_n_per_s` = 0, never): the weight comes onto the
        /// fingers all at once at the release, faster than a slip can be sensed and answered, so
        /// the grasp squeezes with this margin and relaxes back to its base as after slip, once the
        /// released object has been held without slip for `grip_hold_s` (`grip_relax_n_per_s`).
        release_grip_force_n: f64 = 1.5, range(0.0, 100.0);
        /// Time constant of the load estimate (s); 0 takes each cycle's sum whole.
        load_filter_s: f64 = 0.02, range(0.0, 10.0);
        /// The largest load the plan carries (N).
        load_max_n: f64 = 4.0, range(0.0, 100.0);
        /// How long a contact that ended is remembered (s): one that starts again within it
        /// resumes from its filtered location instead of its first reading (force noise dipping
        /// under the sensor's threshold for a sample ends a contact, and each new start took a
        /// reading with the full location noise). 0: every start from its first reading.
        contact_memory_s: f64 = 0.05, range(0.0, 10.0);
        /// How fast a redundant finger (the thumb: five DoFs for a contact point) turns in the
        /// null space of its contact's Jacobian, away from a posture where the contact cannot be
        /// moved one way (rad/s, at a singular posture; less as its mobility nears the floor).
        /// There the damped least squares drops that part of every step, and a position error
        /// along it stays: a thumb in such a posture held the object off its target for the rest
        /// of the episode (under late readings, left there by the speed-bounded step; with readings
        /// of every cycle, the cylinder 0.6 mm off across its axis). 0: off.
        null_space_rate_rad_s: f64 = 1.45, range(0.0, 10.0);
        /// The contact's mobility (the least singular value of its point Jacobian, m/rad) below
        /// which the null-space turn acts.
        mobility_floor_m_per_rad: f64 = 0.02, range(1e-4, 1.0);
        /// How fast a redundant finger (the thumb) turns in the null space of its contact's
        /// Jacobian away from a joint limit (rad/s, with a joint driven to its limit; less as it
        /// leaves the last `limit_turn_zone_rad` before it, nothing beyond). A joint held at a
        /// limit takes a DoF out of the IK; the turn keeps it off while the contact stays where it
        /// is. 0: off.
        limit_avoidance_rate_rad_s: f64 = 0.2, range(0.0, 10.0);
        /// How far before each limit the turn away from it begins, judged at the targets (rad).
        limit_turn_zone_rad: f64 = 0.08, range(0.0, 1.0);
        /// How far before each limit a redundant finger's DoF, judged at its measured angle,
        /// hands its share of a step towards the limit to the others (rad): its share falls with
        /// the square of its margin over the zone. 0 (both presets): only at the limit. An option:
        /// 0.15 keeps the thumb off its limits in most of the figure eights' cycles, but lost 8 of
        /// the tuning objects' 38 eights that hold without it.
        limit_zone_rad: f64 = 0.0, range(0.0, 1.0);
        /// When eq. 6's force branch starts acting: from the grasp of the fixed object (both
        /// presets), or only from its release, the phase the paper analyses. Before it, touching
        /// fingers hold their targets and the force integrals stay at zero.
        force_branch_from: ForceBranchStart = ForceBranchStart::Grasp, Bounds::Any;
    }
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

config_table! {
    /// Durations of the episode's phases and the simulation step.
    pub struct TimingConfig in "timing" {
        /// Simulation step = control period (lockstep: one command per step).
        step_s: f64 = 0.001, range(1e-4, 0.002);
        /// Grasp phase (object fixed) length.
        grasp_s: f64 = 0.6, range(0.05, 10.0);
        /// Stabilise phase (object released) length.
        stabilise_s: f64 = 0.4, range(0.0, 10.0);
        /// Ramp time of `translate-y` and `rotate-y`.
        motion_s: f64 = 1.5, range(0.05, 60.0);
        /// Duration of one `figure-eight`.
        figure_eight_s: f64 = 4.0, range(0.1, 120.0);
        /// Hold time after the motion, before the final error is measured.
        hold_s: f64 = 0.5, range(0.0, 60.0);
        /// Shape of the translate-y and rotate-y references: "ramp" or "step" (the figure eight
        /// is always a trajectory).
        reference: Reference = Reference::Ramp, Bounds::Any;
        /// After a step, the time the object is given to settle before its tracking error
        /// counts (the final error is measured at the same moment for both shapes).
        step_settle_s: f64 = 0.5, range(0.0, 60.0);
    }
}

config_table! {
    /// The tactile sensor and pose estimate the noise injector models (`[sensing]`, or
    /// `--sensor NAME`). Every model is off at its zero; all off, frames pass through bit for bit.
    /// The white noise's σ are the episode's `--pos-noise` and `--force-noise` when those are
    /// given (non-zero), else the keys here.
    pub struct SensingConfig in "sensing" {
        /// What a fingertip's force reading is: the normal component of its contact force (every
        /// sensor preset), or the magnitude of the whole contact force, normal and friction (as a
        /// simulator's "contact force magnitude" may be). The simulator makes the reading.
        force_reading: ForceReading = ForceReading::Normal, Bounds::Any;
        /// σ of the contact location noise per axis, metres.
        position_sigma_m: f64 = 0.0, range(0.0, 0.05);
        /// σ of the force magnitude noise, newtons.
        force_sigma_n: f64 = 0.0, range(0.0, 10.0);
        /// Correlation time of that noise and of the pose noise (Ornstein–Uhlenbeck, stationary σ
        /// as given); 0 = white, independent every cycle.
        correlation_time_s: f64 = 0.0, range(0.0, 10.0);
        /// σ of each fingertip's location offset, drawn once per episode, metres per axis.
        bias_location_m: f64 = 0.0, range(0.0, 0.02);
        /// σ of each fingertip's force gain error (gain 1 + N(0, σ)), drawn once per episode.
        bias_force_gain: f64 = 0.0, range(0.0, 0.5);
        /// σ of each fingertip's force offset, drawn once per episode, newtons.
        bias_force_offset_n: f64 = 0.0, range(0.0, 2.0);
        /// Tactel pitch on the fingertip's surface, metres (0 = a continuous location).
        tactel_pitch_m: f64 = 0.0, range(0.0, 0.015);
        /// Radius of the pressure patch the tactels see around a contact, metres.
        contact_patch_m: f64 = 0.003, range(1e-4, 0.01);
        /// Resolution of the force reading, newtons (0 = continuous).
        force_resolution_n: f64 = 0.0, range(0.0, 1.0);
        /// Contact is reported above this force (0 = the simulator's contact bit).
        contact_threshold_n: f64 = 0.0, range(0.0, 2.0);
        /// A reported contact ends only below threshold − hysteresis.
        contact_hysteresis_n: f64 = 0.0, range(0.0, 2.0);
        /// Probability per fingertip and cycle that a dropout starts (its samples are flagged
        /// invalid). Set this or `dropout_fraction`, not both.
        dropout_probability: f64 = 0.0, range(0.0, 1.0);
        /// Cycles a dropout lasts, when no burst range is set.
        dropout_cycles: u32 = 1, range(1.0, 10_000.0);
        /// Share of the time each fingertip's readings are lost (0 … 0.5); the start probability
        /// per cycle follows from it and the bursts' mean length: p = f / (L̄·(1 − f)).
        dropout_fraction: f64 = 0.0, range(0.0, 0.5);
        /// Dropout bursts last a whole number of cycles drawn uniformly from this range,
        /// seconds (both 0: `dropout_cycles`).
        dropout_burst_min_s: f64 = 0.0, range(0.0, 10.0);
        /// The longest dropout burst, seconds (the shortest is `dropout_burst_min_s`).
        dropout_burst_max_s: f64 = 0.0, range(0.0, 10.0);
        /// Rate at which the fingertips are sampled (locations and forces), hertz; 0 = every
        /// control cycle. Between samples the last one is held.
        tactile_rate_hz: f64 = 0.0, range(0.0, 100_000.0);
        /// Delay from a tactile sample to its arrival, seconds, rounded up to whole cycles.
        tactile_latency_s: f64 = 0.0, range(0.0, 1.0);
        /// Rate of the object pose estimate, hertz; 0 = every control cycle.
        pose_rate_hz: f64 = 0.0, range(0.0, 100_000.0);
        /// Delay from a pose sample to its arrival, seconds, rounded up to whole cycles.
        pose_latency_s: f64 = 0.0, range(0.0, 1.0);
        /// σ of the object position estimate per axis, metres (as from vision).
        pose_position_sigma_m: f64 = 0.0, range(0.0, 0.02);
        /// σ of the object orientation estimate per axis (a small rotation vector), radians.
        pose_orientation_sigma_rad: f64 = 0.0, range(0.0, 0.5);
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

config_table! {
    /// Where the hand waits before it closes on the object (`[grasp]`).
    pub struct GraspConfig in "grasp" {
        /// The fingertips' spacing along the object (first to middle, middle to ring), metres.
        /// 0: from the object's length (0.8 × its half length, 22 … 34 mm). Below 20 mm the
        /// fingertip spheres (2 cm across) touch each other from the start.
        finger_spread_m: f64 = 0.0, range(0.0, 0.04);
    }
}

config_table! {
    /// Physics-engine settings an engine may offer (`[engine]`).
    pub struct EngineConfig in "engine" {
        /// MuJoCo's friction cone: `"elliptic"` (the default, a circular cone for isotropic
        /// friction) or `"pyramidal"` (four-sided, as the paper's engine approximated it). Only
        /// MuJoCo takes `"pyramidal"`; rapier and PyBullet refuse it.
        friction_cone: FrictionCone = FrictionCone::default(), Bounds::Any;
    }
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
                    .map_err(|e| ConfigError::Read { file: name.clone(), message: e.to_string() })?;
                Self::from_toml_str_over_config(&base, &text, &name)?
            }
        };
        if let Some(reference) = reference {
            config.timing.reference = reference;
            let source = file.map_or_else(|| format!("preset {}", preset.name()), |f| f.display().to_string());
            config.validate().map_err(|problem| ConfigError::Value { file: source, problem })?;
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
        let invalid = |message: String| ConfigError::Parse { file: file.to_string(), message };
        Self::check_keys(text, file)?;
        // Parsed alone first, so that wrong types are named with their line.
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
        config.validate().map_err(|problem| ConfigError::Value { file: file.to_string(), problem })?;
        Ok(config)
    }

    /// Every table and key of `text` is one a configuration has; else the first that is not.
    fn check_keys(text: &str, file: &str) -> Result<(), ConfigError> {
        let root = toml::de::DeTable::parse(text).map_err(|e| ConfigError::Parse {
            file: file.to_string(),
            message: one_line(e.message(), e.span(), text),
        })?;
        let keys = Self::default().keys();
        let unknown = |key: String, at: std::ops::Range<usize>| ConfigError::UnknownKey {
            file: file.to_string(),
            key,
            line: text[..at.start.min(text.len())].matches('\n').count() + 1,
        };
        for (table, value) in root.get_ref() {
            let table_name: &str = table.get_ref();
            if !keys.iter().any(|k| k.table == table_name) {
                return Err(unknown(table_name.to_string(), table.span()));
            }
            if let toml::de::DeValue::Table(entries) = value.get_ref() {
                for (key, _) in entries {
                    let key_name: &str = key.get_ref();
                    if !keys.iter().any(|k| k.table == table_name && k.name == key_name) {
                        return Err(unknown(format!("{table_name}.{key_name}"), key.span()));
                    }
                }
            }
        }
        Ok(())
    }

    /// Every key of every table, as declared, with its value in this configuration.
    pub fn keys(&self) -> Vec<Key> {
        [self.controller.keys(), self.timing.keys(), self.sensing.keys(), self.engine.keys(), self.grasp.keys()]
            .concat()
    }

    /// `docs/config.md`: every key, its default and the paper preset's value, the values it
    /// takes, its unit and what it is, table by table (`inhand config --markdown`).
    pub fn markdown() -> String {
        let mut out = String::from(
            "# Configuration keys\n\n\
             Every key `--config FILE.toml` can set, table by table, as the code declares it \
             (this file is generated: `inhand config --markdown > docs/config.md`; a test keeps it \
             current). A file sets only the keys it names; the others are the preset's \
             (`--preset inhand`, the default, or `paper`; `--sensor NAME` sets the whole \
             `[sensing]` table first, see sensors.md). `inhand config` prints the defaults as a \
             file, `inhand config --check FILE` checks one. An unknown key, a value of the wrong \
             type or out of its range is an error naming the key, and nothing starts.\n",
        );
        let paper = Preset::Paper.config().keys();
        let mut table = "";
        for (key, paper) in Self::default().keys().iter().zip(paper) {
            if key.table != table {
                table = key.table;
                out.push_str(&format!(
                    "\n## `[{table}]`\n\n| key | default | paper | values | unit | what it is |\n|---|---|---|---|---|---|\n"
                ));
            }
            let values = match key.bounds {
                Bounds::Range { lo, hi } => format!("{lo} … {hi}"),
                Bounds::Any => "see the text".to_string(),
            };
            let paper = if paper.value == key.value { String::new() } else { format!("`{}`", paper.value) };
            let unit = if key.unit.is_empty() { "–" } else { key.unit };
            out.push_str(&format!(
                "| `{}` | `{}` | {paper} | {values} | {unit} | {} |\n",
                key.name,
                key.value,
                key.doc.replace('|', "\\|")
            ));
        }
        out
    }

    /// Each key with a range whose value is outside it.
    fn check_ranges(&self) -> Result<(), ConfigProblem> {
        for key in self.keys() {
            if let (Bounds::Range { lo, hi }, Some(value)) = (key.bounds, key.number)
                && !(value.is_finite() && (lo..=hi).contains(&value))
            {
                return Err(ConfigProblem::OutOfRange { key: key.path(), value, lo, hi, note: "" });
            }
        }
        Ok(())
    }

    /// The defaults as TOML: a valid `--config` file.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("plain numeric config serialises")
    }

    /// Checks every value's range and the keys that depend on each other; the error names
    /// the key.
    pub fn validate(&self) -> Result<(), ConfigProblem> {
        let c = &self.controller;
        let t = &self.timing;
        let s = &self.sensing;
        self.check_ranges()?;
        let spread = self.grasp.finger_spread_m;
        if spread > 0.0 && spread < 0.018 {
            return Err(ConfigProblem::OutOfRange {
                key: "grasp.finger_spread_m".into(),
                value: spread,
                lo: 0.018,
                hi: 0.04,
                note: " (or 0: from the object's length)",
            });
        }
        if c.grip_rise_n_per_s > 0.0 && c.grip_max_n < c.grip_force_n {
            return Err(ConfigProblem::Conflict(format!(
                "controller.grip_max_n = {} is below controller.grip_force_n = {}: the adapted grip starts there",
                c.grip_max_n, c.grip_force_n
            )));
        }
        if s.contact_hysteresis_n > 0.0 && s.contact_hysteresis_n >= s.contact_threshold_n {
            return Err(ConfigProblem::Conflict(format!(
                "sensing.contact_hysteresis_n = {} must be below sensing.contact_threshold_n = {}",
                s.contact_hysteresis_n, s.contact_threshold_n
            )));
        }
        if s.dropout_fraction > 0.0 && s.dropout_probability > 0.0 {
            return Err(ConfigProblem::Conflict(format!(
                "sensing.dropout_fraction = {} and sensing.dropout_probability = {}: set one of them",
                s.dropout_fraction, s.dropout_probability
            )));
        }
        if s.dropout_burst_max_s < s.dropout_burst_min_s {
            return Err(ConfigProblem::Conflict(format!(
                "sensing.dropout_burst_max_s = {} is below sensing.dropout_burst_min_s = {}",
                s.dropout_burst_max_s, s.dropout_burst_min_s
            )));
        }
        for (key, rate) in [("tactile_rate_hz", s.tactile_rate_hz), ("pose_rate_hz", s.pose_rate_hz)] {
            if rate > 0.0 && rate < 0.5 {
                let (lo, hi, note) = (0.5, 100_000.0, " (or 0: every cycle)");
                return Err(ConfigProblem::OutOfRange { key: format!("sensing.{key}"), value: rate, lo, hi, note });
            }
        }
        if t.reference == Reference::Step && t.step_settle_s > t.motion_s + t.hold_s {
            return Err(ConfigProblem::Conflict(format!(
                "timing.step_settle_s = {} is longer than the manipulate phase (motion_s + hold_s = {} s)",
                t.step_settle_s,
                t.motion_s + t.hold_s
            )));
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

named_key_value!(ForceBranchStart, Reference, ForceReading, FrictionCone);

#[cfg(test)]
mod tests {
    //! Every shipped default is valid, the printed defaults parse back to themselves, and each
    //! kind of bad input is a one-line error naming the file and the key.
    use super::*;

    #[test]
    fn docs_config_md_is_the_declared_keys() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md");
        let written = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            written == InhandConfig::markdown(),
            "docs/config.md is not the keys as declared: target/release/inhand config --markdown > docs/config.md"
        );
    }

    #[test]
    fn every_key_is_declared_once_with_its_unit_and_doc() {
        let keys = InhandConfig::default().keys();
        assert_eq!(keys.len(), 76, "every key of the five tables");
        for key in &keys {
            assert!(!key.doc.is_empty(), "{} has no documentation", key.path());
            assert_eq!(keys.iter().filter(|k| k.path() == key.path()).count(), 1, "{}", key.path());
        }
        // A name that ends with a unit's suffix carries it (`_s` seconds, `_n` newtons).
        assert_eq!(unit_of("grip_force_n"), "N");
        assert_eq!(unit_of("grip_rise_n_per_s"), "N/s");
        assert_eq!(unit_of("ki_force_per_s"), "1/s");
        assert_eq!(unit_of("kp_force"), "");
    }

    #[test]
    fn errors_are_typed() {
        let err = InhandConfig::from_toml_str("[controller]\nkp_force = 2.0\n", "f.toml").unwrap_err();
        let expected =
            ConfigProblem::OutOfRange { key: "controller.kp_force".into(), value: 2.0, lo: 0.0, hi: 1.0, note: "" };
        assert_eq!(err, ConfigError::Value { file: "f.toml".into(), problem: expected });
        let err = InhandConfig::from_toml_str("\n[timing]\nstep = 1\n", "f.toml").unwrap_err();
        assert_eq!(err, ConfigError::UnknownKey { file: "f.toml".into(), key: "timing.step".into(), line: 3 });
        let err = InhandConfig::from_toml_str("[gains]\n", "f.toml").unwrap_err();
        assert!(matches!(err, ConfigError::UnknownKey { ref key, line: 1, .. } if key == "gains"), "{err:?}");
    }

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
