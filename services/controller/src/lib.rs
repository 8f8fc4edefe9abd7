//! The paper's controller (§3) as a pure function of the sensed state, its own state
//! (force integrals, accumulated joint targets) and its gains: no IPC, no clock, no I/O.
//!
//! It reads only what a real hand would sense — joint angles, each fingertip's contact
//! location and force magnitude, and the object pose — and the user's task. Nothing about the
//! object's shape, size, mass or friction, and no contact normals, is an input.

mod composite;
mod contact_filter;
mod finger_spacing;
mod force_planner;
mod grip;
mod guard;
mod internal_motion;
mod load;
mod pose_estimator;
mod position_planner;
mod reference;
mod tracker_slip;

pub use force_planner::{ForcePlan, NoForcePlan, plan_forces};
pub use grip::{Contacts, GripAdapter};
pub use guard::{GuardedController, first_hold};
pub use reference::ReferencePose;
/// The crates of the types its API takes (frames; the model's configuration and task), so that
/// a binding links this one crate.
pub use {inhand_frames as frames, inhand_model as model, nalgebra};

use composite::{ForceIntegrator, force_branch_step, offset_force};
use contact_filter::{ContactFilter, FilterTimes};
use force_planner::directions;
use inhand_frames::{
    COMMAND_FLAG_NO_POSITIVE_FORCES, FINGERS, FrameHeader, JOINTS, JointCommand, Phase, Pose, SimState,
};
use inhand_model::config::{ControllerConfig, ForceBranchStart, TimingConfig};
use inhand_model::hand::{ChainPose, DofVector, HandModel};
use inhand_model::task::Task;
use load::LoadEstimate;
use nalgebra::{Isometry3, Point3, Vector3};
use pose_estimator::PoseEstimator;
use tracker_slip::TrackerSlip;

/// The controller of one episode.
#[derive(Debug, Clone)]
pub struct Controller {
    hand: HandModel,
    config: ControllerConfig,
    timing: TimingConfig,
    integrators: [ForceIntegrator; FINGERS],
    filter: ContactFilter,
    grip: GripAdapter,
    /// The reference pose, from the object pose the controller sees.
    reference: ReferencePose,
    /// The last cycle's reference and its phase: how fast the reference itself moves.
    last_reference: Option<(Phase, Isometry3<f64>)>,
    /// The joint targets of the last command: each cycle moves them by the IK's step.
    targets: Option<[f64; JOINTS]>,
    /// The object pose between and through the delay of its samples.
    estimator: PoseEstimator,
    /// How old the tactile samples are when used, and how far apart they come.
    tactile_timing: TactileTiming,
    /// The pose tracker's noise, measured while the object is fixed (the grasp phase).
    tracker_noise: TrackerNoise,
    tracker_slip: TrackerSlip,
    /// The load the fingers carry once the object is released (`carry_load`).
    load: LoadEstimate,
    /// Whether the grip was lifted for the release (`release_grip_force_n`).
    lifted: bool,
}

/// The damping of the projection that keeps the turn off the limits in the contact's null
/// space (m): small enough to be exact (the contact held, unlike the mobility turn, whose
/// damped projection's leak is what frees a trapped thumb).
const EXACT_PROJECTION_M: f64 = 1e-6;
/// The tracker noise `pose_filter_s` is set for.
const TRACKER_NOISE_REFERENCE_M: f64 = 0.001;
/// A stream whose samples come further apart than this many cycles is slower than the
/// control loop (below it, readings of every cycle up to rounding).
const SLOWER_THAN_CYCLE: f64 = 1.5;

/// The spread of the pose samples about their mean while the object stands still: the
/// tracker's own noise, in metres per axis (Welford's running variance).
#[derive(Debug, Clone, Default)]
struct TrackerNoise {
    samples: u64,
    first_ns: Option<u64>,
    last_ns: Option<u64>,
    mean: Vector3<f64>,
    sum_sq: Vector3<f64>,
}

impl TrackerNoise {
    fn add(&mut self, time_ns: u64, position: &Vector3<f64>) {
        if self.last_ns.is_some_and(|t| time_ns <= t) {
            return;
        }
        self.first_ns.get_or_insert(time_ns);
        self.last_ns = Some(time_ns);
        self.samples += 1;
        let delta = position - self.mean;
        self.mean += delta / self.samples as f64;
        self.sum_sq += delta.component_mul(&(position - self.mean));
    }

    /// How far two samples' difference may move a point from noise alone: 3σ of the norm of
    /// a 3-D difference of two samples (3·√6·σ).
    fn slip_margin_m(&self) -> f64 {
        3.0 * 6f64.sqrt() * self.sigma_m()
    }

    /// Whether the samples came further apart than `SLOWER_THAN_CYCLE` cycles of `dt_s` (a
    /// tracker slower than the control loop); false before two samples.
    fn slower_than_cycle(&self, dt_s: f64) -> bool {
        match (self.first_ns, self.last_ns) {
            (Some(first), Some(last)) if self.samples >= 2 => {
                (last - first) as f64 * 1e-9 / (self.samples - 1) as f64 > SLOWER_THAN_CYCLE * dt_s
            }
            _ => false,
        }
    }

    /// σ per axis (the mean of the three), 0 before two samples.
    fn sigma_m(&self) -> f64 {
        if self.samples < 2 { 0.0 } else { (self.sum_sq.sum() / (3.0 * (self.samples - 1) as f64)).sqrt() }
    }
}

/// The tactile stream's timing as the controller sees it: running means of the samples' age
/// when used and of their spacing, from the frames' `tactile_time_ns`.
#[derive(Debug, Clone, Default)]
struct TactileTiming {
    /// Mean age, seconds: a held sample's latency plus half its interval.
    age_s: Option<f64>,
    /// The last sample's time and the mean spacing of samples, seconds.
    spacing: Option<(u64, f64)>,
}

impl TactileTiming {
    fn observe(&mut self, state: &SimState, dt_s: f64) {
        let age_s = state.header.sim_time_ns.saturating_sub(state.tactile_time_ns) as f64 * 1e-9;
        let mean = self.age_s.get_or_insert(age_s);
        *mean += (age_s - *mean) * 0.01;
        let (last_ns, spacing_s) = self.spacing.get_or_insert((state.tactile_time_ns, dt_s));
        if state.tactile_time_ns > *last_ns {
            let new_s = (state.tactile_time_ns - *last_ns) as f64 * 1e-9;
            *spacing_s += (new_s - *spacing_s) * 0.1;
            *last_ns = state.tactile_time_ns;
        }
    }

    /// The mean age, 0 before the first observation.
    fn age_s(&self) -> f64 {
        self.age_s.unwrap_or(0.0)
    }

    /// The mean spacing in cycles of `dt_s`, 1 before the first observation.
    fn spacing_cycles(&self, dt_s: f64) -> f64 {
        self.spacing.map_or(1.0, |(_, s)| s / dt_s)
    }

    /// Whether the samples come slower than the control loop.
    fn slower_than_cycle(&self, dt_s: f64) -> bool {
        self.spacing_cycles(dt_s) >= SLOWER_THAN_CYCLE
    }
}

impl Controller {
    pub fn new(hand: HandModel, config: ControllerConfig, timing: TimingConfig, task: Task) -> Self {
        let reference = ReferencePose::new(task, timing.clone());
        Self {
            hand,
            grip: GripAdapter::new(&config),
            config,
            timing,
            integrators: [ForceIntegrator::default(); FINGERS],
            filter: ContactFilter::default(),
            reference,
            last_reference: None,
            targets: None,
            estimator: PoseEstimator::default(),
            tactile_timing: TactileTiming::default(),
            tracker_noise: TrackerNoise::default(),
            tracker_slip: TrackerSlip::default(),
            load: LoadEstimate::default(),
            lifted: false,
        }
    }

    /// The object pose to act on: the estimator's, or the sensed one as it arrives.
    /// Only a `released` object moves with the fingertips.
    fn object_pose(
        &mut self,
        state: &SimState,
        phase: Phase,
        released: bool,
        tip_links: &[Isometry3<f64>; FINGERS],
    ) -> Isometry3<f64> {
        let sensed = state.object_pose_palm.to_isometry();
        if !self.config.estimate_state {
            return sensed;
        }
        let touching = std::array::from_fn(|i| (released && self.filter.touching(i)).then_some(tip_links[i]));
        self.estimator.predict(state.header.sim_time_ns, &touching);
        if state.pose_valid() && phase == Phase::Grasp {
            self.tracker_noise.add(state.pose_time_ns, &sensed.translation.vector);
        }
        if state.pose_valid() {
            self.estimator.correct(state.pose_time_ns, &sensed, self.pose_filter_s());
        }
        self.estimator.estimate().unwrap_or(sensed)
    }

    /// The pose filter's time constant for this tracker: `pose_filter_s` for one of 1 mm of
    /// noise, in proportion for others, so that a noise-free tracker's samples are taken whole.
    fn pose_filter_s(&self) -> f64 {
        self.config.pose_filter_s * (self.tracker_noise.sigma_m() / TRACKER_NOISE_REFERENCE_M).min(1.0)
    }

    /// The share of the force gains the tactile delay allows (1 without scaling).
    fn force_gain_scale(&self) -> f64 {
        if self.config.delay_reference_s <= 0.0 {
            return 1.0;
        }
        let delay_s = self.tactile_timing.age_s() + self.timing.step_s;
        (self.config.delay_reference_s / delay_s).min(1.0)
    }

    /// The contact location filter's time constant for this sensor: `contact_filter_s` for
    /// readings of every cycle; a sensor sampled every T holds each noisy sample for T/dt
    /// cycles, so fewer independent samples fall in the filter: it is lengthened by √(T/dt),
    /// a compromise between the noise left and the lag behind a rolling contact.
    fn contact_filter_s(&self) -> f64 {
        let dt_s = self.timing.step_s;
        // Readings of every cycle (to rounding) keep the configured filter exactly.
        if self.config.estimate_state && self.tactile_timing.slower_than_cycle(dt_s) {
            self.config.contact_filter_s * self.tactile_timing.spacing_cycles(dt_s).sqrt()
        } else {
            self.config.contact_filter_s
        }
    }

    /// How long an ended contact is remembered: `contact_memory_s` for a sensor sampled
    /// slower than the cycle, none for one read every cycle (its no-contact reading lasts a
    /// cycle, and a restarted filter averages a cycle's samples within milliseconds).
    fn contact_memory_s(&self) -> f64 {
        let slow = self.tactile_timing.slower_than_cycle(self.timing.step_s);
        if self.config.estimate_state && slow { self.config.contact_memory_s } else { 0.0 }
    }

    /// Each finger's force integral (N·s, eq. 6's ∫Δf, within
    /// `ControllerConfig::force_integral_bound_n_s`): how far a finger's force loop has wound
    /// up, for studies of the planner.
    pub fn force_integrals_n_s(&self) -> [f64; FINGERS] {
        self.integrators.map(|i| i.integral_n_s)
    }

    /// One control cycle: the joint targets answering `state`.
    pub fn step(&mut self, state: &SimState) -> JointCommand {
        let q = state.joint_angles_rad;
        let phase = state.header.phase().unwrap_or(Phase::Grasp);
        // Each finger's forward kinematics, once per cycle.
        let chain_poses: [ChainPose; FINGERS] = std::array::from_fn(|i| self.hand.chains[i].forward(&q));
        let tip_links: [Isometry3<f64>; FINGERS] = std::array::from_fn(|i| chain_poses[i].tip());
        // Released, the object is no longer fixed: it moves with the fingertips and may slip.
        let released = matches!(phase, Phase::Stabilise | Phase::Manipulate);
        let object = self.object_pose(state, phase, released, &tip_links);
        let reference = self.reference.at(phase, state.header.sim_time_ns, &object);
        let dt_s = self.timing.step_s;
        self.tactile_timing.observe(state, dt_s);
        let times = FilterTimes {
            location_s: self.contact_filter_s(),
            force_s: self.config.force_filter_s,
            memory_s: self.contact_memory_s(),
        };
        let valid: [bool; FINGERS] = std::array::from_fn(|i| !self.config.estimate_state || state.tip_valid(i));
        let sensed = self.filter.update(&state.fingertips, &valid, &object, dt_s, times);

        // Each finger acts at its contact or, without one, at its fingertip's centre.
        let touching: [bool; FINGERS] = std::array::from_fn(|i| sensed[i].touching());
        let tips: [Point3<f64>; FINGERS] = std::array::from_fn(|i| tip_links[i] * self.hand.chains[i].tip_centre);
        let points: [Point3<f64>; FINGERS] =
            std::array::from_fn(|i| if touching[i] { Point3::from(sensed[i].location_palm_m) } else { tips[i] });
        if self.config.estimate_state {
            self.estimator.hold(std::array::from_fn(|i| touching[i].then_some((points[i], tip_links[i]))));
        }
        let gain_scale = self.force_gain_scale();
        // Late readings catch a slide only after the object has gone: hold with a margin.
        if gain_scale < 1.0 && self.config.late_grip_force_n > 0.0 {
            self.grip.raise_base(self.config.late_grip_force_n.min(self.config.grip_max_n));
        }
        // The weight comes on at the release, faster than slip is sensed and answered: the
        // adaptive grip squeezes with a margin from the start, relaxed once the object is held.
        // Under late readings the late base raises it by as much again (2.0 N): measured on the
        // tuning objects against a grip of 1.5 N, palm down 0.876 against 0.820.
        if !self.lifted && self.config.grip_rise_n_per_s > 0.0 {
            self.lifted = true;
            self.grip.lift(self.config.release_grip_force_n.min(self.config.grip_max_n));
        }
        // Once released, slip (object and fingertip moving apart at a contact) raises the grip.
        if released {
            let locations = std::array::from_fn(|i| touching[i].then_some(points[i]));
            // Slip is judged against the last sample carried by the kinematics (the sensed pose
            // itself when it comes every cycle): the filtered estimate follows the fingertips
            // and would hide a slide. A noisy tracker widens the slip distance by 3σ of the
            // difference of two samples, so that its noise alone is not slip.
            let (slip_pose, noise_m) = if self.config.estimate_state {
                (self.estimator.carried_sample().unwrap_or(object), self.tracker_noise.slip_margin_m())
            } else {
                (object, 0.0)
            };
            // A slow, noisy tracker's slip shows only in the mean of several samples.
            let sigma_m = self.tracker_noise.sigma_m();
            let seen_by_tracker = self.config.estimate_state
                && sigma_m > 0.0
                && self.tracker_noise.slower_than_cycle(dt_s)
                && state.pose_valid()
                && self.tracker_slip.add(
                    state.pose_time_ns,
                    &state.object_pose_palm.to_isometry(),
                    &self.estimator,
                    &locations,
                    self.config.slip_distance_m,
                    sigma_m,
                );
            let contacts = Contacts { locations, object: slip_pose, tips: tip_links };
            self.grip.update(&self.config, &contacts, dt_s, noise_m, seen_by_tracker);
        }
        let grip_n = self.grip.grip_n();
        let mut flags = 0;
        let blend = self.config.opposition_blend;
        let mut plan = plan_forces(&points, &[true; FINGERS], grip_n, blend).unwrap_or_else(|_| {
            flags |= COMMAND_FLAG_NO_POSITIVE_FORCES;
            equal_forces(&points, grip_n, blend)
        });
        // Before the release the fixture carries the object: only a released one has a load.
        // It is carried with the force branch's rigid motion removed (below), only with
        // readings of this cycle (r = 1), where that removal acts.
        let carry_load = released && self.config.carry_load && gain_scale >= 1.0;
        if carry_load {
            let forces = std::array::from_fn(|i| touching[i].then_some(sensed[i].force_n));
            let (tau, max) = (self.config.load_filter_s, self.config.load_max_n);
            self.load.update(&forces, &plan.directions, dt_s, tau, max);
            plan = load::carry(&plan, &touching, &self.load.net_n());
        }

        // Eq. 2 per contact: the step that carries it with the object to the reference.
        let mut position_steps: [Vector3<f64>; FINGERS] = std::array::from_fn(|i| match &reference {
            Some(target) if touching[i] => position_planner::contact_step(&object, target, &points[i]),
            _ => Vector3::zeros(),
        });
        // The reference's own motion this cycle at the contacts (a jump between phases, or a
        // step's, is no speed): the limit lets it pass and bounds what is added to it.
        let previous_reference = self.last_reference.take().filter(|(p, _)| *p == phase).map(|(_, r)| r);
        self.last_reference = reference.map(|r| (phase, r));
        if gain_scale < 1.0 && self.config.late_contact_speed_m_s > 0.0 {
            let reference_step_m = match (previous_reference, reference) {
                (Some(before), Some(now)) => (0..FINGERS)
                    .filter(|&i| touching[i])
                    .map(|i| position_planner::contact_step(&before, &now, &points[i]).norm())
                    .fold(0.0, f64::max),
                _ => 0.0,
            };
            let allowed_m = self.config.late_contact_speed_m_s * dt_s + reference_step_m;
            limit_contact_speed(&mut position_steps, allowed_m / self.config.kp_position);
        }

        // Eq. 6 per finger: this cycle's fingertip motion.
        let mut force_steps = [Vector3::zeros(); FINGERS];
        // The offset reading's forces to push (N, along f̂), made into joint leads below.
        let mut offset_forces = [Vector3::zeros(); FINGERS];
        let force_branch_acts = released || self.config.force_branch_from == ForceBranchStart::Grasp;
        for i in 0..FINGERS {
            if touching[i] && force_branch_acts {
                let force_error = plan.magnitudes_n[i] - sensed[i].force_n;
                let (c, r, e, f) = (&self.config, gain_scale, force_error, &plan.directions[i]);
                let integrator = &mut self.integrators[i];
                if self.config.accumulate_targets {
                    force_steps[i] = force_branch_step(c, r, e, f, integrator, dt_s);
                } else {
                    offset_forces[i] = offset_force(c, r, e, f, integrator, dt_s);
                }
            }
        }
        // A released object is moved by the position branch alone; the force branch squeezes.
        // Only with readings of this cycle: under late ones (r < 1) it was measured to cost
        // more than it gave (docs/design.md).
        if carry_load || (released && self.config.internal_force_branch && gain_scale >= 1.0) {
            internal_motion::remove_rigid_motion(&points, &mut force_steps, &touching);
        }
        let mut steps = [Vector3::zeros(); FINGERS];
        for i in 0..FINGERS {
            steps[i] = if touching[i] {
                let kp = if self.config.accumulate_targets {
                    self.config.kp_position
                } else {
                    self.config.offset_kp_position
                };
                position_steps[i] * kp + force_steps[i]
            } else {
                // No contact: close along the opposition axis; the force integral waits. Once
                // released, a late sensor's no-contact reading lasts a whole sample, and one
                // made by force noise would push the object at full speed for all of it: the
                // closing slows with the force loop (√ of its gain scale, 1 with readings of
                // this cycle).
                let speed = if released {
                    self.config.approach_speed_m_s * gain_scale.sqrt()
                } else {
                    self.config.approach_speed_m_s
                };
                approach_direction(i, &points) * (speed * dt_s)
            };
        }
        if self.config.min_fingertip_distance_m > 0.0 {
            finger_spacing::keep_fingertips_apart(&mut steps, &tips, self.config.min_fingertip_distance_m);
        }

        // IK at the measured posture; the joint steps move the previous targets (the offset
        // reading: a touching finger's measured angles).
        let accumulated = *self.targets.get_or_insert(q);
        let mut targets = accumulated;
        for (i, chain) in self.hand.chains.iter().enumerate() {
            let offset_reading = !self.config.accumulate_targets && touching[i];
            let previous = if offset_reading { q } else { accumulated };
            // The offset reading's force lead: the joint angles by which the servos must lead
            // to push offset_forces[i] at the contact (τ = Jᵀ f, lead = τ / stiffness, shared
            // by a DoF's coupled joints).
            let jac = chain.point_jacobian_at(&chain_poses[i], &points[i]);
            let force_lead = if offset_reading {
                jac.transpose() * offset_forces[i] / self.config.servo_stiffness_nm_per_rad
            } else {
                DofVector::zeros()
            };
            // The step is limited where the joints are driven (the targets it moves), so that
            // a DoF at its limit hands its share of the motion to the others.
            let base = chain.dof_values(&previous);
            let damping = self.config.ik_damping_m;
            // With `limit_zone_rad` (an option, off in both presets), a redundant finger's DoFs
            // hand the motion to the others before they meet a limit, judged at the measured
            // angles: gravity and the grip bend a servo a few hundredths of a radian off its
            // target, and the measured joint is the one at the stop.
            let measured = chain.dof_values(&q);
            let (delta, _) =
                chain.ik_delta_avoiding(&jac, &steps[i], damping, &base, &measured, self.config.limit_zone_rad);
            // A redundant finger turns, its contact held, out of the zone before a limit where
            // it drives them. Judged at the measured angles, the turn kept going where a load
            // holds a joint at its stop, and the thumb rolled the box out of its turn (MuJoCo).
            let off_limits = chain.limit_avoidance(&jac, EXACT_PROJECTION_M, self.config.limit_turn_zone_rad, &base)
                * (self.config.limit_avoidance_rate_rad_s * dt_s);
            // A redundant finger turns, barely moving its contact, away from a posture where
            // its contact cannot be moved one way (zero for the others and above the floor):
            // there the damped least squares drops that part of every step, and a position
            // error along it stays (the thumb was measured to hold the cylinder 0.6 mm off
            // across its axis; with late readings, the bounded step left it there too).
            let posture = if self.config.null_space_rate_rad_s > 0.0 {
                let floor = self.config.mobility_floor_m_per_rad;
                chain.mobility_direction_at(&chain_poses[i], &q, &points[i], self.config.ik_damping_m, floor)
                    * (self.config.null_space_rate_rad_s * dt_s)
            } else {
                DofVector::zeros()
            };
            // The posture turn never works against the turn off the limits (both lie in the
            // contact's null space; where they oppose, the limits win).
            let posture = match off_limits.try_normalize(1e-12) {
                Some(away) => posture - away * posture.dot(&away).min(0.0),
                None => posture,
            };
            for (dof, d) in chain.dofs.iter().enumerate() {
                for joint in d.joints.iter().map(|&k| &chain.joints[k]) {
                    let index = joint.index;
                    let lead = self.config.max_target_lead_rad;
                    targets[index] = (previous[index]
                        + delta[dof]
                        + posture[dof]
                        + off_limits[dof]
                        + force_lead[dof] / d.joints.len() as f64)
                        .clamp(q[index] - lead, q[index] + lead)
                        .clamp(joint.lower_rad, joint.upper_rad);
                }
            }
        }
        self.targets = Some(targets);

        JointCommand {
            header: FrameHeader { flags, send_time_ns: 0, ..state.header },
            target_joint_angles_rad: targets,
            reference_pose_palm: Pose::from_isometry(&reference.unwrap_or(object)),
            planned_force_n: plan.magnitudes_n,
        }
    }
}

/// Scales every step alike so that none is longer than `max_m` (no limit when 0).
fn limit_contact_speed(steps: &mut [Vector3<f64>; FINGERS], max_m: f64) {
    let longest = steps.iter().map(|s| s.norm()).fold(0.0, f64::max);
    if max_m > 0.0 && longest > max_m {
        steps.iter_mut().for_each(|s| *s *= max_m / longest);
    }
}

/// The direction a fingertip without contact closes in: the thumb towards the fingers' mean,
/// each finger parallel to that axis the other way. Unlike the direction to the centroid it
/// does not draw the fingers together sideways, so they close without colliding.
fn approach_direction(finger: usize, points: &[Point3<f64>; FINGERS]) -> Vector3<f64> {
    let fingers_mean = (points[1].coords + points[2].coords + points[3].coords) / 3.0;
    let axis = (fingers_mean - points[0].coords).try_normalize(1e-9).unwrap_or_else(Vector3::zeros);
    if finger == 0 { axis } else { -axis }
}

/// Fallback when no plan can be made: the desired force on every finger, along the planned
/// directions where there are any.
fn equal_forces(points: &[Point3<f64>; FINGERS], grip_force_n: f64, blend: f64) -> ForcePlan {
    let (centroid, dirs) =
        directions(points, &[true; FINGERS], blend).unwrap_or((Point3::origin(), [Vector3::zeros(); FINGERS]));
    ForcePlan { directions: dirs, magnitudes_n: [grip_force_n; FINGERS], centroid }
}

#[cfg(test)]
mod tests {
    //! The contact filter's time constant and the contact memory follow the tactile samples'
    //! spacing; a released finger's closing follows their age.
    use super::*;

    fn filter_after(spacing_ms: u64, config: ControllerConfig) -> f64 {
        timing_after(spacing_ms, config).0
    }

    /// The contact filter's time constant and the contact memory after 1 s of tactile samples
    /// taken every `spacing_ms`.
    fn timing_after(spacing_ms: u64, config: ControllerConfig) -> (f64, f64) {
        let mut controller = Controller::new(HandModel::shadow(), config, TimingConfig::default(), Task::TranslateY);
        let (mut tau, mut memory) = (0.0, 0.0);
        for k in 0..1000u64 {
            let t_ns = k * 1_000_000;
            let header = FrameHeader { seq: k, sim_time_ns: t_ns, ..FrameHeader::ZERO };
            let state = SimState {
                header,
                joint_angles_rad: [0.0; JOINTS],
                fingertips: [inhand_frames::FingertipContact::NONE; FINGERS],
                object_pose_palm: Pose::IDENTITY,
                // Samples taken every `spacing_ms`, each held until the next.
                tactile_time_ns: t_ns / (spacing_ms * 1_000_000) * spacing_ms * 1_000_000,
                pose_time_ns: t_ns,
            };
            controller.tactile_timing.observe(&state, 0.001);
            (tau, memory) = (controller.contact_filter_s(), controller.contact_memory_s());
        }
        (tau, memory)
    }

    /// How far one cycle moves the joint targets of a released hand touching nothing, its
    /// tactile sample `age_ms` old.
    fn approach_after(age_ms: u64) -> f64 {
        let hand = HandModel::shadow();
        // Every joint mid-range, away from the limits the targets are clamped to.
        let mut q = [0.0; JOINTS];
        for joint in hand.chains.iter().flat_map(|c| c.joints.iter()) {
            q[joint.index] = 0.5 * (joint.lower_rad + joint.upper_rad);
        }
        // Without the thumb's posture turn, which also moves its joints when the readings are late.
        let config = ControllerConfig { null_space_rate_rad_s: 0.0, ..ControllerConfig::default() };
        let mut controller = Controller::new(hand, config, TimingConfig::default(), Task::TranslateY);
        let t_ns = 2_000_000_000;
        let header = FrameHeader { seq: 2000, sim_time_ns: t_ns, phase: Phase::Manipulate as u32, ..FrameHeader::ZERO };
        let state = SimState {
            header,
            joint_angles_rad: q,
            fingertips: [inhand_frames::FingertipContact::NONE; FINGERS],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: t_ns - age_ms * 1_000_000,
            pose_time_ns: t_ns,
        };
        let command = controller.step(&state);
        command.target_joint_angles_rad.iter().zip(&q).map(|(t, q)| (t - q).powi(2)).sum::<f64>().sqrt()
    }

    /// The mean planned force after 200 grasp cycles of tactile samples `age_ms` old.
    fn grip_after(age_ms: u64, config: ControllerConfig) -> f64 {
        let mut controller = Controller::new(HandModel::shadow(), config, TimingConfig::default(), Task::TranslateY);
        let mut grip = 0.0;
        for k in 0..200u64 {
            let t_ns = 100_000_000 + k * 1_000_000;
            let state = SimState {
                header: FrameHeader { seq: k, sim_time_ns: t_ns, ..FrameHeader::ZERO },
                joint_angles_rad: [0.0; JOINTS],
                fingertips: [inhand_frames::FingertipContact::NONE; FINGERS],
                object_pose_palm: Pose::IDENTITY,
                tactile_time_ns: t_ns - age_ms * 1_000_000,
                pose_time_ns: t_ns,
            };
            grip = controller.step(&state).planned_force_n.iter().sum::<f64>() / FINGERS as f64;
        }
        grip
    }

    #[test]
    fn late_readings_grip_with_the_late_base_and_fresh_ones_as_configured() {
        // The grasp squeezes with the release's margin whatever the readings.
        let with_margin = ControllerConfig::default();
        assert!((grip_after(0, with_margin.clone()) - with_margin.release_grip_force_n).abs() < 1e-9);
        let config = ControllerConfig { release_grip_force_n: 0.0, ..ControllerConfig::default() };
        assert!((grip_after(0, config.clone()) - config.grip_force_n).abs() < 1e-9);
        assert!((grip_after(15, config.clone()) - config.late_grip_force_n).abs() < 1e-9);
        let off = ControllerConfig { late_grip_force_n: 0.0, ..config.clone() };
        assert!((grip_after(15, off) - config.grip_force_n).abs() < 1e-9);
    }

    #[test]
    fn a_released_finger_closes_slower_when_its_readings_are_late() {
        // Readings of this cycle: full speed. 15 ms late: the force loop's gains are scaled
        // by r = 3 ms / 16 ms, the closing by √r.
        let (fresh, late) = (approach_after(0), approach_after(15));
        let expected = (0.003f64 / 0.016).sqrt();
        assert!(fresh > 0.0);
        assert!((late / fresh - expected).abs() < 0.02, "{late} / {fresh} vs {expected}");
    }

    #[test]
    fn the_contact_filter_lengthens_by_the_root_of_the_sample_spacing() {
        let config = ControllerConfig::default();
        // Readings every cycle: the configured filter, to the bit.
        assert_eq!(filter_after(1, config.clone()), config.contact_filter_s);
        // A 100 Hz sensor: √10 longer, once the spacing is measured.
        let slow = filter_after(10, config.clone());
        assert!((slow / config.contact_filter_s - 10f64.sqrt()).abs() < 0.01, "{slow}");
        // The paper's reading: the configured filter whatever the sensor.
        let paper = ControllerConfig { estimate_state: false, ..config.clone() };
        assert_eq!(filter_after(10, paper), config.contact_filter_s);
    }

    #[test]
    fn ended_contacts_are_remembered_only_for_sensors_slower_than_the_cycle() {
        let config = ControllerConfig::default();
        assert_eq!(timing_after(1, config.clone()).1, 0.0);
        assert_eq!(timing_after(10, config.clone()).1, config.contact_memory_s);
        let paper = ControllerConfig { estimate_state: false, ..config.clone() };
        assert_eq!(timing_after(10, paper).1, 0.0);
    }
}
