//! The rapier3d scene: the Shadow hand from the repository's URDF, one object, joint position
//! servos, and tactile sensing of each fingertip.
//!
//! Physics settings for centimetre-scale objects (measured in a grasp probe; see the README):
//! - `length_unit` 0.01: rapier's tolerances (allowed error, prediction distance) scale with
//!   it; at the default 1 a 2 cm prediction distance made touch register early.
//! - contact natural frequency 300 Hz: the default 30 Hz let a 1 N grip sink ~1 mm and the
//!   grasp went soft.
//! - dt 1 ms with 8 solver iterations: what matters is dt ÷ iterations.
//! - force-based motors (gains in N·m/rad, as in PyBullet), stiffness 5, damping 0.1.

use ::nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use inhand_engine::Sensed;
use inhand_frames::{FINGERS, FingertipContact, GroundTruth, JOINTS, Pose, TrueContact};
use inhand_model::config::ForceReading;
use inhand_model::gravity::Gravity;
use inhand_model::hand::{Finger, HAND_URDF, JOINT_NAMES, palm_in_world};
use inhand_model::object::{ObjectSpec, Shape};
use inhand_model::scenario::{FINGER_FRICTION, SERVO, Scenario};
use rapier3d::math::{Pose as RPose, Rotation, Vector as RVec};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

/// Physics and servo settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    pub step_s: f64,
    pub solver_iterations: usize,
    pub contact_natural_frequency_hz: f64,
    pub length_unit_m: f64,
    pub servo_stiffness_nm_per_rad: f64,
    pub servo_damping_nms_per_rad: f64,
    pub servo_max_torque_nm: f64,
    /// World frame, m/s².
    pub gravity_m_s2: [f64; 3],
    /// What the sensed fingertip force is: the normal force, or the whole contact force's
    /// magnitude (normal and friction impulses of each contact point).
    pub force_reading: ForceReading,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            step_s: 0.001,
            solver_iterations: 8,
            contact_natural_frequency_hz: 300.0,
            length_unit_m: 0.01,
            servo_stiffness_nm_per_rad: SERVO.stiffness_nm_per_rad,
            servo_damping_nms_per_rad: SERVO.damping_nms_per_rad,
            servo_max_torque_nm: SERVO.max_torque_nm,
            gravity_m_s2: Gravity::Axis.world_m_s2(),
            force_reading: ForceReading::Normal,
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    #[error("hand URDF: {0}")]
    Urdf(String),
    #[error("{0}")]
    Unreachable(#[from] inhand_model::hand::Unreachable),
}

/// Collision groups: each finger collides with the object and the other fingers, not with
/// itself or the palm (their capsules overlap at the joints by construction).
const PALM_GROUP: Group = Group::GROUP_1;
const OBJECT_GROUP: Group = Group::GROUP_6;
fn finger_group(finger: usize) -> Group {
    [Group::GROUP_2, Group::GROUP_3, Group::GROUP_4, Group::GROUP_5][finger]
}

/// The hand, the object and the physics world.
pub struct Scene {
    world: PhysicsWorld,
    /// Multibody handle of each joint, in frame order.
    joints: [MultibodyJointHandle; JOINTS],
    /// Colliders of each finger's tactile distal link.
    tip_colliders: [Vec<ColliderHandle>; FINGERS],
    /// Colliders of each finger's other links.
    link_colliders: [Vec<ColliderHandle>; FINGERS],
    /// All colliders of each finger (distal and the rest), for finger–finger contacts.
    finger_colliders: [Vec<ColliderHandle>; FINGERS],
    object_body: RigidBodyHandle,
    object_collider: ColliderHandle,
    /// URDF link name of every hand collider, for diagnostics.
    link_of_collider: std::collections::HashMap<ColliderHandle, String>,
    palm_in_world: Isometry3<f64>,
    settings: SimSettings,
}

fn to_rapier(pose: &Isometry3<f64>) -> RPose {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    RPose::from_parts(
        RVec::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

fn from_rapier(pose: &RPose) -> Isometry3<f64> {
    let t = pose.translation;
    let q = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w as f64, q.x as f64, q.y as f64, q.z as f64)),
    )
}

fn vec3(v: RVec) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

impl Scene {
    /// Builds the hand at `initial_q` and the object at the grasp centre, fixed.
    pub fn new(object: &ObjectSpec, initial_q: &[f64; JOINTS], settings: SimSettings) -> Result<Self, SceneError> {
        let mut world = PhysicsWorld::new();
        let [gx, gy, gz] = settings.gravity_m_s2.map(|a| a as f32);
        world.gravity = RVec::new(gx, gy, gz);
        let p = &mut world.integration_parameters;
        p.dt = settings.step_s as f32;
        p.num_solver_iterations = settings.solver_iterations;
        p.length_unit = settings.length_unit_m as f32;
        p.contact_softness.natural_frequency = settings.contact_natural_frequency_hz as f32;
        p.static_contact_softness.natural_frequency = 2.0 * settings.contact_natural_frequency_hz as f32;

        let palm_in_world = palm_in_world();
        let options =
            UrdfLoaderOptions { make_roots_fixed: true, shift: to_rapier(&palm_in_world), ..Default::default() };
        let urdf = urdf_rs::read_from_string(HAND_URDF).map_err(|e| SceneError::Urdf(e.to_string()))?;
        let prefixes = ["th", "ff", "mf", "rf"];
        let mut joints = [MultibodyJointHandle::invalid(); JOINTS];
        let mut tip_colliders: [Vec<ColliderHandle>; FINGERS] = Default::default();
        let mut link_colliders: [Vec<ColliderHandle>; FINGERS] = Default::default();
        let mut link_of_collider = std::collections::HashMap::new();
        // One multibody per finger, each on its own fixed copy of the palm: about 3× faster
        // than one multibody for the whole hand, with the same physics (a rapier probe).
        for (f, prefix) in prefixes.iter().enumerate() {
            let finger_urdf = finger_robot(&urdf, prefix, f == 0);
            let robot = UrdfRobot::from_robot(&finger_urdf, options.clone(), std::path::Path::new("."));
            let link_names: Vec<String> =
                robot.links.iter().map(|l| finger_urdf.links[l.urdf_link_index].name.clone()).collect();
            let joint_names: Vec<String> =
                robot.joints.iter().map(|j| finger_urdf.joints[j.urdf_joint_index].name.clone()).collect();
            let handles = robot.insert_using_multibody_joints(
                &mut world.bodies,
                &mut world.colliders,
                &mut world.multibody_joints,
                UrdfMultibodyOptions::empty(),
            );
            for (at, name) in joint_names.iter().enumerate() {
                let k = JOINT_NAMES
                    .iter()
                    .position(|n| n == name)
                    .ok_or_else(|| SceneError::Urdf(format!("unexpected joint {name}")))?;
                joints[k] =
                    handles.joints[at].joint.ok_or_else(|| SceneError::Urdf(format!("joint {name} not inserted")))?;
            }
            for (link, name) in handles.links.iter().zip(&link_names) {
                let finger = prefixes.iter().position(|p| name.starts_with(p));
                let (member, filter) = match finger {
                    Some(g) => (finger_group(g), Group::ALL.difference(finger_group(g)).difference(PALM_GROUP)),
                    None => (PALM_GROUP, OBJECT_GROUP),
                };
                for c in &link.colliders {
                    link_of_collider.insert(c.handle, name.clone());
                    let collider = world.colliders.get_mut(c.handle).expect("just inserted");
                    collider.set_collision_groups(InteractionGroups::new(member, filter, InteractionTestMode::And));
                    collider.set_friction(FINGER_FRICTION as f32);
                    if let Some(g) = finger {
                        if name.ends_with("distal") {
                            tip_colliders[g].push(c.handle)
                        } else {
                            link_colliders[g].push(c.handle)
                        }
                    }
                }
            }
        }
        if let Some(k) = joints.iter().position(|j| *j == MultibodyJointHandle::invalid()) {
            return Err(SceneError::Urdf(format!("no joint {}", JOINT_NAMES[k])));
        }

        let (object_body, object_collider) = insert_object(&mut world, object);
        // Nothing sleeps: a sleeping finger ignores its motor's new target, and a held object at
        // rest would put the whole grasp to sleep while the controller keeps adjusting it.
        for (_, body) in world.bodies.iter_mut() {
            *body.activation_mut() = RigidBodyActivation::cannot_sleep();
        }
        let mut scene = Self {
            world,
            joints,
            finger_colliders: std::array::from_fn(|f| [tip_colliders[f].clone(), link_colliders[f].clone()].concat()),
            tip_colliders,
            link_colliders,
            object_body,
            object_collider,
            link_of_collider,
            palm_in_world,
            settings,
        };
        scene.set_posture(initial_q);
        scene.command(initial_q);
        Ok(scene)
    }

    /// Teleports the joints (insertion resets them to zero).
    fn set_posture(&mut self, q: &[f64; JOINTS]) {
        for finger in Finger::ALL {
            let range = finger.joint_range();
            let (multibody, _) = self.world.multibody_joints.get(self.joints[range.start]).expect("finger multibody");
            let mut first_dof_of_link = Vec::new();
            let mut dofs = 0;
            for link in multibody.links() {
                first_dof_of_link.push(dofs);
                dofs += link.joint().ndofs();
            }
            let mut displacement = vec![0.0f32; dofs];
            for k in range.clone() {
                let (_, link_id) = self.world.multibody_joints.get(self.joints[k]).expect("joint");
                displacement[first_dof_of_link[link_id]] = q[k] as f32;
            }
            let (multibody, _) =
                self.world.multibody_joints.get_mut(self.joints[range.start]).expect("finger multibody");
            multibody.apply_displacements(&displacement);
            multibody.forward_kinematics(&self.world.bodies, true);
            multibody.update_rigid_bodies(&mut self.world.bodies, true);
        }
    }

    /// Sets the servo targets.
    pub fn command(&mut self, targets: &[f64; JOINTS]) {
        let s = &self.settings;
        for k in 0..JOINTS {
            let (multibody, link_id) = self.world.multibody_joints.get_mut(self.joints[k]).expect("joint");
            let joint = &mut multibody.link_mut(link_id).expect("link").joint.data;
            joint
                .set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                .set_motor_position(
                    JointAxis::AngX,
                    targets[k] as f32,
                    s.servo_stiffness_nm_per_rad as f32,
                    s.servo_damping_nms_per_rad as f32,
                )
                .set_motor_max_force(JointAxis::AngX, s.servo_max_torque_nm as f32);
        }
    }

    /// Frees the object (end of the grasp phase) or fixes it again.
    pub fn set_object_fixed(&mut self, fixed: bool) {
        let body = self.world.bodies.get_mut(self.object_body).expect("object");
        body.set_body_type(if fixed { RigidBodyType::Fixed } else { RigidBodyType::Dynamic }, true);
    }

    pub fn step(&mut self) {
        self.world.step();
    }

    /// Joint angles in frame order.
    pub fn joint_angles(&self) -> [f64; JOINTS] {
        std::array::from_fn(|k| {
            let (multibody, link_id) = self.world.multibody_joints.get(self.joints[k]).expect("joint");
            multibody.link(link_id).expect("link").joint().coords()[3] as f64
        })
    }

    /// World pose of a finger's distal (tactile) link frame.
    pub fn tip_link_pose_world(&self, finger: Finger) -> Isometry3<f64> {
        let last = self.joints[finger.joint_range().end - 1];
        let (multibody, link_id) = self.world.multibody_joints.get(last).expect("joint");
        let body = multibody.link(link_id).expect("link").rigid_body_handle();
        from_rapier(self.world.bodies[body].position())
    }

    /// World pose of the object.
    pub fn object_pose_world(&self) -> Isometry3<f64> {
        from_rapier(self.world.bodies[self.object_body].position())
    }

    /// Touching contacts (those the solver pushed on: a positive impulse) between the object and any of
    /// `colliders`: total normal force, the reading's force (the normal force, or the sum of
    /// each point's whole force magnitude), and the normal-force-weighted world point and normal.
    fn contacts_with(&self, colliders: &[ColliderHandle]) -> Option<(f64, f64, Point3<f64>, Vector3<f64>)> {
        let mut force = 0.0;
        let mut reading = 0.0;
        let mut point = Vector3::zeros();
        let mut normal = Vector3::zeros();
        for &c in colliders {
            let Some(pair) = self.world.narrow_phase.contact_pair(self.object_collider, c) else { continue };
            let object_first = pair.collider1 == self.object_collider;
            let (c1, c2) = (&self.world.colliders[pair.collider1], &self.world.colliders[pair.collider2]);
            for manifold in pair.manifolds() {
                // The manifold normal points from collider 1 to collider 2.
                let n = vec3(manifold.data.normal) * if object_first { 1.0 } else { -1.0 };
                for contact in &manifold.points {
                    // Speculative contacts (bodies apart, no impulse) are no touch. A positive
                    // distance with an impulse is a touch: `dist` is measured before the step
                    // whose solver closed the gap.
                    if contact.data.impulse <= 0.0 {
                        continue;
                    }
                    let f = contact.data.impulse as f64 / self.settings.step_s;
                    let p1 = vec3(c1.position().transform_point(contact.local_p1));
                    let p2 = vec3(c2.position().transform_point(contact.local_p2));
                    force += f;
                    reading += match self.settings.force_reading {
                        ForceReading::Normal => f,
                        ForceReading::Total => {
                            let friction = contact.data.tangent_impulse.norm() as f64 / self.settings.step_s;
                            f.hypot(friction)
                        }
                    };
                    point += (p1 + p2) * (0.5 * f);
                    normal += n * f;
                }
            }
        }
        (force > 0.0).then(|| (force, reading, Point3::from(point / force), normal.normalize()))
    }

    /// Every contact point rapier holds between a fingertip and the object, touching or
    /// speculative, as `(signed distance m, normal impulse N·s, solver contacts)`: for
    /// diagnosing the tactile filter.
    pub fn raw_tip_contacts(&self, finger: Finger) -> Vec<(f64, f64, usize)> {
        let mut out = Vec::new();
        for &c in &self.tip_colliders[finger.index()] {
            let Some(pair) = self.world.narrow_phase.contact_pair(self.object_collider, c) else { continue };
            for manifold in pair.manifolds() {
                for p in &manifold.points {
                    out.push((p.dist as f64, p.data.impulse as f64, manifold.data.solver_contacts.len()));
                }
            }
        }
        out
    }

    /// Pairs of hand links that press on each other (positive impulse), by URDF link name,
    /// with the normal force between them.
    pub fn touching_link_pairs(&self) -> Vec<(String, String, f64)> {
        let mut out = Vec::new();
        for pair in self.world.narrow_phase.contact_pairs() {
            let (Some(a), Some(b)) =
                (self.link_of_collider.get(&pair.collider1), self.link_of_collider.get(&pair.collider2))
            else {
                continue;
            };
            let impulse: f64 = pair.manifolds().iter().flat_map(|m| &m.points).map(|p| p.data.impulse as f64).sum();
            if impulse > 0.0 {
                out.push((a.clone(), b.clone(), impulse / self.settings.step_s));
            }
        }
        out
    }

    fn touching(&self, a: &[ColliderHandle], b: &[ColliderHandle]) -> bool {
        a.iter().any(|&x| {
            b.iter().any(|&y| {
                self.world
                    .narrow_phase
                    .contact_pair(x, y)
                    .is_some_and(|pair| pair.manifolds().iter().any(|m| m.points.iter().any(|p| p.data.impulse > 0.0)))
            })
        })
    }

    /// Everything sensed after the last step, and the ground truth beside it.
    pub fn sense(&self) -> Sensed {
        let object_world = self.object_pose_world();
        let world_to_palm = self.palm_in_world.inverse();
        let mut fingertips = [FingertipContact::NONE; FINGERS];
        let mut contacts = [TrueContact::NONE; FINGERS];
        for f in 0..FINGERS {
            if let Some((force, reading, point, normal)) = self.contacts_with(&self.tip_colliders[f]) {
                fingertips[f] = FingertipContact {
                    location_palm_m: (world_to_palm * point).coords.into(),
                    force_n: reading,
                    in_contact: 1,
                    _reserved: 0,
                };
                contacts[f] = TrueContact {
                    point_world_m: point.coords.into(),
                    normal_world: normal.into(),
                    normal_object: (object_world.rotation.inverse() * normal).into(),
                    force_n: force,
                    in_contact: 1,
                    _reserved: 0,
                };
            }
        }
        let mut finger_collisions = 0;
        let mut non_tip = 0;
        for i in 0..FINGERS {
            for j in i + 1..FINGERS {
                if self.touching(&self.finger_colliders[i], &self.finger_colliders[j]) {
                    finger_collisions |= 1 << (i * FINGERS + j);
                }
            }
            if self.touching(&self.link_colliders[i], &[self.object_collider]) {
                non_tip |= 1 << i;
            }
        }
        let body = &self.world.bodies[self.object_body];
        let truth = GroundTruth {
            header: inhand_frames::FrameHeader::ZERO,
            object_pose_world: Pose::from_isometry(&object_world),
            object_linear_velocity_m_s: vec3(body.linvel()).into(),
            object_angular_velocity_rad_s: vec3(body.angvel()).into(),
            contacts,
            finger_collisions,
            non_tip_object_contacts: non_tip,
            object_fixed: u32::from(body.body_type() == RigidBodyType::Fixed),
            late_commands: 0,
            deadline_misses: 0,
            stale_steps: 0,
            step_lateness_ns: 0,
        };
        Sensed {
            joint_angles_rad: self.joint_angles(),
            fingertips,
            object_pose_palm: Pose::from_isometry(&(world_to_palm * object_world)),
            truth,
        }
    }
}

/// The rapier scene as the shared episode drives it (inherent methods first: `self.step()`
/// below is rapier's).
impl inhand_engine::Scene for Scene {
    type Error = SceneError;

    fn for_scenario(scenario: &Scenario) -> Result<Self, SceneError> {
        let settings = SimSettings {
            step_s: scenario.step_s,
            gravity_m_s2: scenario.gravity_m_s2,
            force_reading: scenario.force_reading,
            ..SimSettings::default()
        };
        Scene::new(&scenario.object, &scenario.initial_joint_angles_rad, settings)
    }

    fn sense(&self) -> Sensed {
        self.sense()
    }

    fn command(&mut self, targets: &[f64; JOINTS]) {
        self.command(targets)
    }

    fn step(&mut self) {
        self.step()
    }

    fn set_object_fixed(&mut self, fixed: bool) {
        self.set_object_fixed(fixed)
    }
}

/// The palm and one finger's chain, as a robot of its own. Only the first keeps the palm's
/// collision box (the copies coincide).
fn finger_robot(urdf: &urdf_rs::Robot, prefix: &str, palm_collides: bool) -> urdf_rs::Robot {
    let mut robot = urdf.clone();
    robot.links.retain(|l| l.name == "palm" || l.name.starts_with(prefix));
    if !palm_collides {
        for link in robot.links.iter_mut().filter(|l| l.name == "palm") {
            link.collision.clear();
        }
    }
    robot.joints.retain(|j| j.child.link.starts_with(prefix));
    robot
}

/// The object as a fixed body at the world origin (the grasp centre), principal axis along z.
fn insert_object(world: &mut PhysicsWorld, object: &ObjectSpec) -> (RigidBodyHandle, ColliderHandle) {
    let y = inhand_model::hand::object_placement_m(object.half_width_y_m()) as f32;
    let body = world.bodies.insert(RigidBodyBuilder::fixed().translation(RVec::new(0.0, y, 0.0)).ccd_enabled(false));
    let builder = match object.shape {
        Shape::Sphere { radius_m } => ColliderBuilder::ball(radius_m as f32),
        // rapier's cylinder runs along its local y: turn it onto z.
        Shape::Cylinder { radius_m, height_m } => ColliderBuilder::cylinder(height_m as f32 / 2.0, radius_m as f32)
            .rotation(RVec::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0)),
        Shape::Box { size_m } => {
            ColliderBuilder::cuboid(size_m[0] as f32 / 2.0, size_m[1] as f32 / 2.0, size_m[2] as f32 / 2.0)
        }
        Shape::Capsule { radius_m, height_m } => ColliderBuilder::capsule_z(height_m as f32 / 2.0, radius_m as f32),
    };
    let collider = builder
        .mass(object.mass_kg as f32)
        .friction(object.friction as f32)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .collision_groups(InteractionGroups::new(OBJECT_GROUP, Group::ALL, InteractionTestMode::And));
    let collider = world.colliders.insert_with_parent(collider, body, &mut world.bodies);
    (body, collider)
}
