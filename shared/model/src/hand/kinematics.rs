//! Forward kinematics, contact-point Jacobians and damped-least-squares inverse kinematics of
//! one finger chain. Everything is expressed in the palm frame.

use super::model::{FingerChain, MAX_DOFS};
use inhand_frames::JOINTS;
use nalgebra::{Isometry3, Matrix3, Point3, SMatrix, SVector, Vector3};

/// A 3 × `MAX_DOFS` point Jacobian over a chain's actuated DoFs; unused columns are zero.
pub type PointJacobian = SMatrix<f64, 3, MAX_DOFS>;
/// Per-DoF values of one chain; unused entries are zero.
pub type DofVector = SVector<f64, MAX_DOFS>;

/// The smallest share of a step a DoF near its limit keeps (as a fraction of its margin over the
/// zone, squared): never zero, so that the step stays solvable.
const MIN_LIMIT_GAIN: f64 = 0.1;

/// Joint frames of one chain at one configuration.
#[derive(Debug, Clone)]
pub struct ChainPose {
    /// Pose of each joint's frame (after its rotation) in the palm frame.
    pub joint_frames: Vec<Isometry3<f64>>,
}

impl ChainPose {
    /// Pose of the fingertip link in the palm frame.
    pub fn tip(&self) -> Isometry3<f64> {
        *self.joint_frames.last().expect("chains have at least one joint")
    }
}

/// Result of one inverse-kinematics step.
#[derive(Debug, Clone, PartialEq)]
pub struct IkStep {
    /// New joint targets of the chain's joints, as `(index into joint_angles_rad, angle)`.
    pub targets: Vec<(usize, f64)>,
    /// True when a joint limit cut the step short.
    pub limited: bool,
}

impl FingerChain {
    /// Forward kinematics of the chain at the hand configuration `q`.
    pub fn forward(&self, q: &[f64; JOINTS]) -> ChainPose {
        let mut pose = Isometry3::identity();
        let joint_frames = self
            .joints
            .iter()
            .map(|j| {
                let rotation = nalgebra::UnitQuaternion::from_axis_angle(&j.axis, q[j.index]);
                pose = pose * j.origin * rotation;
                pose
            })
            .collect();
        ChainPose { joint_frames }
    }

    /// Centre of the fingertip sphere in the palm frame.
    pub fn tip_centre(&self, q: &[f64; JOINTS]) -> Point3<f64> {
        self.forward(q).tip() * self.tip_centre
    }

    /// Current value of each actuated DoF (coupled joints: their mean).
    pub fn dof_values(&self, q: &[f64; JOINTS]) -> DofVector {
        let mut s = DofVector::zeros();
        for (d, dof) in self.dofs.iter().enumerate() {
            let sum: f64 = dof.joints.iter().map(|&k| q[self.joints[k].index]).sum();
            s[d] = sum / dof.joints.len() as f64;
        }
        s
    }

    /// Jacobian of a point rigidly attached to the fingertip link (given in the palm frame at
    /// configuration `q`) with respect to the chain's actuated DoFs.
    pub fn point_jacobian(&self, q: &[f64; JOINTS], point_palm: &Point3<f64>) -> PointJacobian {
        self.point_jacobian_at(&self.forward(q), point_palm)
    }

    /// [`Self::point_jacobian`] at a posture whose forward kinematics is already known.
    pub fn point_jacobian_at(&self, pose: &ChainPose, point_palm: &Point3<f64>) -> PointJacobian {
        let mut jac = PointJacobian::zeros();
        for (d, dof) in self.dofs.iter().enumerate() {
            for &k in &dof.joints {
                let frame = pose.joint_frames[k];
                let axis = frame.rotation * self.joints[k].axis.into_inner();
                let column = axis.cross(&(point_palm - Point3::from(frame.translation.vector)));
                jac.set_column(d, &(jac.column(d) + column));
            }
        }
        jac
    }

    /// The least singular value of the point Jacobian (metres per radian): how fast the chain
    /// can move `point_palm` in its worst direction. Zero at a singular posture, where the
    /// damped least squares no longer moves the point that way at all.
    pub fn point_mobility(&self, q: &[f64; JOINTS], point_palm: &Point3<f64>) -> f64 {
        least_singular_value(&self.point_jacobian(q, point_palm))
    }

    /// The gradient of [`Self::point_mobility`] over the chain's DoFs (m/rad per rad), the point
    /// carried with the fingertip link. None at a posture of exactly zero mobility.
    pub fn point_mobility_gradient(&self, q: &[f64; JOINTS], point_palm: &Point3<f64>) -> Option<DofVector> {
        let pose = self.forward(q);
        let jac = self.point_jacobian_at(&pose, point_palm);
        let (_, least_direction) = least_singular_pair(&jac);
        self.mobility_gradient(&pose, point_palm, &jac, &least_direction)
    }

    /// A DoF-space direction that raises the point's mobility and barely moves the point: the
    /// gradient of [`Self::point_mobility`] projected into the null space of the damped point
    /// Jacobian, of unit length times how far the mobility is below `floor_m_per_rad` (1 at a
    /// singular posture, 0 at the floor and above). The damping lets a little motion of the
    /// point along its least mobile direction through, and that is what carries a posture out
    /// of a singularity (an exact projection did not). DoFs within 0.02 rad of a limit do not
    /// take part. Zero without redundancy (no more free DoFs than the point has dimensions).
    pub fn mobility_direction(
        &self,
        q: &[f64; JOINTS],
        point_palm: &Point3<f64>,
        damping: f64,
        floor_m_per_rad: f64,
    ) -> DofVector {
        self.mobility_direction_at(&self.forward(q), q, point_palm, damping, floor_m_per_rad)
    }

    /// [`Self::mobility_direction`] at a posture whose forward kinematics `pose` (of `q`) is
    /// already known.
    pub fn mobility_direction_at(
        &self,
        pose: &ChainPose,
        q: &[f64; JOINTS],
        point_palm: &Point3<f64>,
        damping: f64,
        floor_m_per_rad: f64,
    ) -> DofVector {
        let n = self.dofs.len();
        if n <= 3 {
            return DofVector::zeros();
        }
        let full = self.point_jacobian_at(pose, point_palm);
        let (mobility, least_direction) = least_singular_pair(&full);
        if mobility >= floor_m_per_rad {
            return DofVector::zeros();
        }
        // A DoF near a limit takes no part: clamped there, the turn would no longer keep the
        // point still.
        let s = self.dof_values(q);
        let free: [bool; MAX_DOFS] = std::array::from_fn(|d| {
            d < n
                && s[d] > self.dofs[d].lower_rad + POSTURE_LIMIT_MARGIN_RAD
                && s[d] < self.dofs[d].upper_rad - POSTURE_LIMIT_MARGIN_RAD
        });
        if free.iter().filter(|&&f| f).count() <= 3 {
            return DofVector::zeros();
        }
        let mut jac = full;
        for d in (0..MAX_DOFS).filter(|&d| !free[d]) {
            jac.set_column(d, &Vector3::zeros());
        }
        let Some(gradient) = self.mobility_gradient(pose, point_palm, &full, &least_direction) else {
            return DofVector::zeros();
        };
        let gradient = DofVector::from_fn(|d, _| if free[d] { gradient[d] } else { 0.0 });
        let jjt = jac * jac.transpose() + Matrix3::identity() * (damping * damping);
        let Some(inverse) = jjt.try_inverse() else { return DofVector::zeros() };
        let projected = gradient - jac.transpose() * (inverse * (jac * gradient));
        let norm = projected.norm();
        if norm < 1e-9 {
            return DofVector::zeros();
        }
        projected * ((1.0 - mobility / floor_m_per_rad) / norm)
    }

    /// The gradient of the point's mobility over the DoFs, the point carried with the fingertip
    /// link: with `u` (given) and `v` the least singular vectors of the Jacobian `J`,
    /// dσ/dq = uᵀ (∂J/∂q) v, and ∂J/∂q has a closed form for a chain of revolute joints. For
    /// joint `l` and the column `c_k = z_k × (p − o_k)` of joint `k`: `z_l × c_k` when `l` is at
    /// or before `k` (joint `l` turns everything beyond it), `z_k × c_l` after it (it moves only
    /// the point). None at a posture of exactly zero mobility, where the gradient is not defined.
    fn mobility_gradient(
        &self,
        pose: &ChainPose,
        point_palm: &Point3<f64>,
        jac: &PointJacobian,
        u: &Vector3<f64>,
    ) -> Option<DofVector> {
        let w = jac.transpose() * u;
        let sigma = w.norm();
        if sigma < 1e-15 {
            return None;
        }
        let v = w / sigma;
        let joints = self.joints.len();
        let axes: Vec<Vector3<f64>> = pose
            .joint_frames
            .iter()
            .zip(&self.joints)
            .map(|(frame, joint)| frame.rotation * joint.axis.into_inner())
            .collect();
        let columns: Vec<Vector3<f64>> = pose
            .joint_frames
            .iter()
            .zip(&axes)
            .map(|(frame, axis)| axis.cross(&(point_palm - Point3::from(frame.translation.vector))))
            .collect();
        // The DoF of each joint (a joint outside every DoF is fixed).
        let mut dof_of = vec![None; joints];
        for (d, dof) in self.dofs.iter().enumerate() {
            for &k in &dof.joints {
                dof_of[k] = Some(d);
            }
        }
        let mut gradient = DofVector::zeros();
        for l in 0..joints {
            let Some(e) = dof_of[l] else { continue };
            // uᵀ (∂J/∂q_l) v, column by column.
            let mut derivative = 0.0;
            for (k, dof) in dof_of.iter().enumerate() {
                let Some(d) = *dof else { continue };
                let column = if l <= k { axes[l].cross(&columns[k]) } else { axes[k].cross(&columns[l]) };
                derivative += u.dot(&column) * v[d];
            }
            gradient[e] += derivative;
        }
        Some(gradient)
    }

    /// One damped-least-squares step moving `point_palm` (fixed to the fingertip) by `step_m`.
    /// DoFs that would leave their limits are clamped there and the rest re-solved without
    /// them, so the step never asks a joint past a limit. Coupled joints get equal targets.
    pub fn ik_step(&self, q: &[f64; JOINTS], point_palm: &Point3<f64>, step_m: &Vector3<f64>, damping: f64) -> IkStep {
        self.ik_step_at(&self.forward(q), q, point_palm, step_m, damping)
    }

    /// [`Self::ik_step`] at a posture whose forward kinematics `pose` (of `q`) is already known.
    pub fn ik_step_at(
        &self,
        pose: &ChainPose,
        q: &[f64; JOINTS],
        point_palm: &Point3<f64>,
        step_m: &Vector3<f64>,
        damping: f64,
    ) -> IkStep {
        let s = self.dof_values(q);
        let jac = self.point_jacobian_at(pose, point_palm);
        let (delta, limited) = self.ik_delta(&jac, step_m, damping, &s);
        let mut targets = Vec::with_capacity(self.joints.len());
        for (d, dof) in self.dofs.iter().enumerate() {
            let value = (s[d] + delta[d]).clamp(dof.lower_rad, dof.upper_rad);
            targets.extend(dof.joints.iter().map(|&k| (self.joints[k].index, value)));
        }
        IkStep { targets, limited }
    }

    /// The DoF steps of one damped-least-squares step moving a point by `step_m`, `jac` the
    /// point's Jacobian, added to the DoF values `s` (where the joints are being driven: the
    /// measured angles, or the targets the step moves). A DoF whose step would carry `s` past a
    /// limit is clamped there and the rest re-solved without it, so its share of the motion
    /// goes to the others instead of being lost at the limit. True when a limit cut the step
    /// short.
    pub fn ik_delta(
        &self,
        jac: &PointJacobian,
        step_m: &Vector3<f64>,
        damping: f64,
        s: &DofVector,
    ) -> (DofVector, bool) {
        self.ik_delta_weighted(jac, step_m, damping, s, &DofVector::repeat(1.0))
    }

    /// [`Self::ik_delta`] that keeps a redundant finger's DoFs out of the last `zone_rad`
    /// before their limits: a DoF whose step would carry it deeper into a zone moves by a share
    /// that falls with the square of its margin over the zone (weighted least norm, as Chan and
    /// Dubey's joint-limit gradient weighting), so the others take the motion before the limit
    /// is met. The margins are those of `judged_at` (the measured angles, where a servo bent
    /// off its target by its load is nearer its stop). The same as [`Self::ik_delta`] without
    /// redundancy or with a zero zone.
    pub fn ik_delta_avoiding(
        &self,
        jac: &PointJacobian,
        step_m: &Vector3<f64>,
        damping: f64,
        s: &DofVector,
        judged_at: &DofVector,
        zone_rad: f64,
    ) -> (DofVector, bool) {
        let plain = self.ik_delta(jac, step_m, damping, s);
        if self.dofs.len() <= 3 || zone_rad <= 0.0 {
            return plain;
        }
        let gains = self.limit_gains(judged_at, &plain.0, zone_rad);
        if gains.iter().all(|&g| g == 1.0) {
            return plain;
        }
        self.ik_delta_weighted(jac, step_m, damping, s, &gains)
    }

    /// Each DoF's share of a motion `direction` at `judged_at`: 1 outside the last `zone_rad`
    /// before a limit or moving away from it, falling with the square of the margin over the
    /// zone when moving towards it (never below [`MIN_LIMIT_GAIN`]²). `zone_rad` > 0.
    fn limit_gains(&self, judged_at: &DofVector, direction: &DofVector, zone_rad: f64) -> DofVector {
        let mut gains = DofVector::repeat(1.0);
        for (d, dof) in self.dofs.iter().enumerate() {
            let zone = zone_rad.min(0.5 * (dof.upper_rad - dof.lower_rad));
            let margin = if direction[d] > 0.0 { dof.upper_rad - judged_at[d] } else { judged_at[d] - dof.lower_rad };
            gains[d] = (margin / zone).clamp(MIN_LIMIT_GAIN, 1.0).powi(2);
        }
        gains
    }

    /// [`Self::ik_delta`] with each DoF's column scaled by the square root of its gain: the
    /// weighted least-norm step (a gain of 1 for every DoF is the plain one).
    fn ik_delta_weighted(
        &self,
        jac: &PointJacobian,
        step_m: &Vector3<f64>,
        damping: f64,
        s: &DofVector,
        gains: &DofVector,
    ) -> (DofVector, bool) {
        let n = self.dofs.len();
        let mut active = [false; MAX_DOFS];
        active[..n].fill(true);
        let mut fixed = DofVector::zeros();
        let mut remaining = *step_m;
        let mut limited = false;
        let mut delta = DofVector::zeros();
        let root = gains.map(f64::sqrt);
        for _ in 0..=n {
            let mut j = *jac;
            for d in 0..MAX_DOFS {
                if active[d] {
                    j.set_column(d, &(jac.column(d) * root[d]));
                } else {
                    j.set_column(d, &Vector3::zeros());
                }
            }
            let jjt = j * j.transpose() + Matrix3::identity() * (damping * damping);
            let Some(inverse) = jjt.try_inverse() else { break };
            delta = (j.transpose() * (inverse * remaining)).component_mul(&root);
            // Clamp the DoF that overshoots its limit the most, then re-solve without it.
            let mut worst: Option<(usize, f64, f64)> = None;
            for d in 0..n {
                if !active[d] {
                    continue;
                }
                let (lo, hi) = (self.dofs[d].lower_rad, self.dofs[d].upper_rad);
                let next = s[d] + delta[d];
                let over = (lo - next).max(next - hi);
                if over > 0.0 && worst.is_none_or(|(_, o, _)| over > o) {
                    worst = Some((d, over, next.clamp(lo, hi) - s[d]));
                }
            }
            let Some((d, _, allowed)) = worst else { break };
            limited = true;
            active[d] = false;
            fixed[d] = allowed;
            remaining -= jac.column(d) * allowed;
            delta = DofVector::zeros();
        }
        let delta = DofVector::from_fn(|d, _| if active[d] { delta[d] } else { fixed[d] });
        (delta, limited)
    }

    /// A DoF-space direction that moves DoFs out of the last `zone_rad` before their limits
    /// while barely moving the point whose Jacobian is `jac`: each DoF pushed away from a limit
    /// by the square of its depth into the zone, 1 − margin/zone (margins of `base`, the values
    /// the joints are driven to), projected into the null space of the damped Jacobian. Its
    /// length is the deepest DoF's depth into its zone (1 at the limit, 0 outside every zone).
    /// Zero without redundancy (three DoFs or fewer).
    pub fn limit_avoidance(&self, jac: &PointJacobian, damping: f64, zone_rad: f64, base: &DofVector) -> DofVector {
        let n = self.dofs.len();
        if n <= 3 || zone_rad <= 0.0 {
            return DofVector::zeros();
        }
        let mut push = DofVector::zeros();
        let mut deepest: f64 = 0.0;
        for (d, dof) in self.dofs.iter().enumerate() {
            let (below, above) = (base[d] - dof.lower_rad, dof.upper_rad - base[d]);
            // Narrow ranges (THJ3's 0.42 rad) are pushed to their middle at most.
            let zone = zone_rad.min(0.5 * (dof.upper_rad - dof.lower_rad));
            let depth = |margin: f64| (1.0 - margin / zone).clamp(0.0, 1.0);
            let (low, high) = (depth(below), depth(above));
            push[d] = low * low - high * high;
            deepest = deepest.max(low.max(high));
        }
        if deepest == 0.0 {
            return DofVector::zeros();
        }
        let jjt = jac * jac.transpose() + Matrix3::identity() * (damping * damping);
        let Some(inverse) = jjt.try_inverse() else { return DofVector::zeros() };
        let projected = push - jac.transpose() * (inverse * (jac * push));
        let norm = projected.norm();
        if norm < 1e-9 { DofVector::zeros() } else { projected * (deepest / norm) }
    }

    /// Iterates [`Self::ik_step`] until the fingertip centre reaches `target_palm` or stops
    /// moving; returns the configuration and the remaining distance. For planning postures and
    /// tests, not the control loop (which takes one step per cycle).
    pub fn solve_tip_position(
        &self,
        q0: &[f64; JOINTS],
        target_palm: &Point3<f64>,
        iterations: usize,
    ) -> ([f64; JOINTS], f64) {
        let mut q = *q0;
        for _ in 0..iterations {
            let tip = self.tip_centre(&q);
            let error = target_palm - tip;
            if error.norm() < 1e-7 {
                break;
            }
            let step = if error.norm() > 0.01 { error * (0.01 / error.norm()) } else { error };
            for (index, value) in self.ik_step(&q, &tip, &step, 1e-3).targets {
                q[index] = value;
            }
        }
        let remaining = (target_palm - self.tip_centre(&q)).norm();
        (q, remaining)
    }

    /// Like [`Self::solve_tip_position`], but also turns the fingertip link's z axis (the
    /// direction the finger points) towards `pointing`, weighted by `weight_m` metres per
    /// radian of misalignment. Uses the chain's redundancy (the thumb's five DoFs) for posture.
    pub fn solve_tip_pose(
        &self,
        q0: &[f64; JOINTS],
        target_palm: &Point3<f64>,
        pointing: &Vector3<f64>,
        weight_m: f64,
        iterations: usize,
    ) -> ([f64; JOINTS], f64, f64) {
        let mut q = *q0;
        let pointing = pointing.normalize();
        for _ in 0..iterations {
            let pose = self.forward(&q);
            let tip = pose.tip() * self.tip_centre;
            let z = pose.tip().rotation * Vector3::z();
            let position_error = target_palm - tip;
            let turn = z.cross(&pointing) * weight_m;
            // 6 × DoF Jacobian: tip-centre velocity, then weighted angular velocity.
            let linear = self.point_jacobian(&q, &tip);
            let mut jac = SMatrix::<f64, 6, MAX_DOFS>::zeros();
            for (d, dof) in self.dofs.iter().enumerate() {
                let mut angular = Vector3::zeros();
                for &k in &dof.joints {
                    angular += pose.joint_frames[k].rotation * self.joints[k].axis.into_inner();
                }
                jac.fixed_view_mut::<3, 1>(0, d).copy_from(&linear.column(d));
                jac.fixed_view_mut::<3, 1>(3, d).copy_from(&(angular * weight_m));
            }
            let mut error = SVector::<f64, 6>::zeros();
            error.fixed_rows_mut::<3>(0).copy_from(&position_error);
            error.fixed_rows_mut::<3>(3).copy_from(&turn);
            if error.norm() < 1e-8 {
                break;
            }
            let jjt = jac * jac.transpose() + SMatrix::<f64, 6, 6>::identity() * 1e-6;
            let Some(inverse) = jjt.try_inverse() else { break };
            let step = jac.transpose() * (inverse * error);
            let scale = (0.05 / step.norm()).min(1.0);
            let s = self.dof_values(&q);
            for (d, dof) in self.dofs.iter().enumerate() {
                let value = (s[d] + step[d] * scale).clamp(dof.lower_rad, dof.upper_rad);
                for &k in &dof.joints {
                    q[self.joints[k].index] = value;
                }
            }
        }
        let pose = self.forward(&q);
        let remaining = (target_palm - pose.tip() * self.tip_centre).norm();
        let alignment = (pose.tip().rotation * Vector3::z()).dot(&pointing);
        (q, remaining, alignment)
    }
}

/// How near its limit a DoF may be and still take part in a posture turn (rad).
const POSTURE_LIMIT_MARGIN_RAD: f64 = 0.02;

/// The least singular value of a point Jacobian and its left singular vector (the point's
/// least mobile direction), from the eigen-decomposition of `J·Jᵀ`.
fn least_singular_pair(jac: &PointJacobian) -> (f64, Vector3<f64>) {
    let eigen = (jac * jac.transpose()).symmetric_eigen();
    let least = eigen.eigenvalues.imin();
    (eigen.eigenvalues[least].max(0.0).sqrt(), eigen.eigenvectors.column(least).into_owned())
}

/// The least singular value of a 3 × n Jacobian, from the eigenvalues of `J·Jᵀ`.
fn least_singular_value(jac: &PointJacobian) -> f64 {
    let eigenvalues = (jac * jac.transpose()).symmetric_eigenvalues();
    eigenvalues.min().max(0.0).sqrt()
}
