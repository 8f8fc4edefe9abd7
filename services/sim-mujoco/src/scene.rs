//! The MuJoCo scene, built as the Python host builds it (`bridge_pybullet/mujoco_scene.py`,
//! whose notes say why each setting is what it is): the hand's URDF through MuJoCo's importer,
//! the same edits in the same order, one MuJoCo step per control step. Sensing uses MuJoCo's
//! own functions for every frame conversion and sums the contacts in the order the Python host
//! does, so that both hosts, one library on one model, report the same bits.

use inhand_engine::{Scene as EngineScene, Sensed};
use inhand_frames::{FINGERS, FingertipContact, GroundTruth, JOINTS, Pose, TrueContact};
use inhand_model::config::{ForceReading, FrictionCone};
use inhand_model::object::Shape;
use inhand_model::scenario::Scenario;
use mujoco_rs::mujoco_c::{
    mj_contactForce, mju_mulMatTVec3, mju_mulQuat, mju_negQuat, mju_quat2Mat, mju_rotVecQuat, mju_sub3,
};
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_editing::MjtLimited;
use std::sync::Arc;

/// One MuJoCo step per control step.
const SUBSTEPS: usize = 1;
/// Contacts: critically damped 2 ms springs, impedance 0.95–0.99 over 1 mm (the Python host's
/// CONTACT_SOLREF and CONTACT_SOLIMP, measured there against rapier).
const CONTACT_SOLREF: [f64; 2] = [0.002, 1.0];
const CONTACT_SOLIMP: [f64; 5] = [0.95, 0.99, 0.001, 0.5, 2.0];
/// The grasp phase's weld, as stiff as the step allows.
const WELD_SOLREF: [f64; 2] = [0.002, 1.0];
const FINGER_PREFIXES: [&str; FINGERS] = ["th", "ff", "mf", "rf"];
const MUJOCO_COMPILER: &str = r#"<mujoco><compiler discardvisual="true" fusestatic="false" angle="radian"/></mujoco>"#;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("MuJoCo could not load the hand URDF: {0}")]
    Urdf(String),
    #[error("hand URDF: {0}")]
    Hand(String),
    #[error("MuJoCo could not compile the scene: {0}")]
    Compile(String),
    #[error("{0}")]
    Unreachable(#[from] inhand_model::hand::Unreachable),
}

/// [x, y, z, w] as MuJoCo's [w, x, y, z].
fn wxyz([x, y, z, w]: [f64; 4]) -> [f64; 4] {
    [w, x, y, z]
}

fn finger_of(body_name: &str) -> Option<usize> {
    FINGER_PREFIXES.iter().position(|p| body_name.starts_with(p))
}

/// The hand's URDF with the `<mujoco>` element MuJoCo's importer reads.
fn hand_urdf_for_mujoco(urdf: &str) -> Result<String, SceneError> {
    let at = urdf.find("<robot").ok_or_else(|| SceneError::Hand("no <robot> element".into()))?;
    let end = at + urdf[at..].find('>').ok_or_else(|| SceneError::Hand("an unclosed <robot>".into()))? + 1;
    Ok(format!("{}\n  {MUJOCO_COMPILER}{}", &urdf[..end], &urdf[end..]))
}

/// The ground truth's bit for a contact between two fingers (0 for one finger with itself).
fn collision_bit(a: Option<usize>, b: Option<usize>) -> u32 {
    match (a, b) {
        (Some(a), Some(b)) if a != b => 1 << (a.min(b) * FINGERS + a.max(b)),
        _ => 0,
    }
}

/// The touching contacts of one step, summed per fingertip (`tactile.py`'s Fingertips): the
/// normal force, the force-weighted point and normal (world), and the force reading.
#[derive(Default)]
struct Fingertips {
    tips: [(f64, [f64; 3], [f64; 3], f64); FINGERS],
}

impl Fingertips {
    fn add(&mut self, finger: usize, force: f64, point: &[f64; 3], normal: &[f64; 3], friction: [f64; 2], total: bool) {
        let tip = &mut self.tips[finger];
        tip.0 += force;
        tip.3 +=
            if total { (force * force + friction[0] * friction[0] + friction[1] * friction[1]).sqrt() } else { force };
        for axis in 0..3 {
            tip.1[axis] += point[axis] * force;
            tip.2[axis] += normal[axis] * force;
        }
    }
}

/// The hand, the object, the MuJoCo model and its data.
pub struct Scene {
    data: MjData<Arc<MjModel>>,
    total_force: bool,
    qpos_of_joints: [usize; JOINTS],
    object_qpos: usize,
    object_dof: usize,
    object_geom: usize,
    /// Each geom's finger (`None`: the palm or the object).
    geom_finger: Vec<Option<usize>>,
    /// Each geom's finger if it is a fingertip's (distal link).
    tip_geom: Vec<Option<usize>>,
    palm_position: [f64; 3],
    /// The palm's rotation matrix (row-major) and inverse quaternion.
    palm_rotation: [f64; 9],
    palm_quat_inverse: [f64; 4],
    targets: [f64; JOINTS],
}

impl Scene {
    pub fn new(scenario: &Scenario) -> Result<Self, SceneError> {
        let model = Arc::new(spec(scenario)?.compile().map_err(|e| SceneError::Compile(e.to_string()))?);
        let name = |kind, i| model.id_to_name(kind, i).unwrap_or("").to_string();
        let id = |kind, n: &str| model.name_to_id(kind, n).ok_or_else(|| SceneError::Hand(format!("no {n}")));
        let joint_qpos = |n: &str| -> Result<usize, SceneError> {
            Ok(model.jnt_qposadr()[id(MjtObjBase::mjOBJ_JOINT, n)?] as usize)
        };
        let mut qpos_of_joints = [0; JOINTS];
        for (k, n) in scenario.joint_names.iter().enumerate() {
            qpos_of_joints[k] = joint_qpos(n)?;
        }
        let object_joint = id(MjtObjBase::mjOBJ_JOINT, "object")?;
        let ngeom = model.ffi().ngeom as usize;
        let geom_body = |g: usize| name(MjtObjBase::mjOBJ_BODY, model.geom_bodyid()[g] as usize);
        let geom_finger: Vec<_> = (0..ngeom).map(|g| finger_of(&geom_body(g))).collect();
        let tip_geom = (0..ngeom).map(|g| geom_finger[g].filter(|_| geom_body(g).ends_with("distal"))).collect();
        let palm = &scenario.palm_in_world;
        let palm_quat = wxyz(palm.orientation_xyzw);
        let (mut palm_rotation, mut palm_quat_inverse) = ([0.0; 9], [0.0; 4]);
        // SAFETY: MuJoCo's math on fixed-size arrays of the sizes it takes.
        unsafe {
            mju_quat2Mat(&mut palm_rotation, &palm_quat);
            mju_negQuat(&mut palm_quat_inverse, &palm_quat);
        }
        let object_qpos = model.jnt_qposadr()[object_joint] as usize;
        let object_dof = model.jnt_dofadr()[object_joint] as usize;
        let object_geom = id(MjtObjBase::mjOBJ_GEOM, "object")?;
        let mut data = MjData::new(model.clone());
        let targets = scenario.initial_joint_angles_rad;
        for (k, &q) in targets.iter().enumerate() {
            data.qpos_mut()[qpos_of_joints[k]] = q;
        }
        data.ctrl_mut().copy_from_slice(&targets);
        data.forward();
        let mut scene = Self {
            data,
            total_force: scenario.force_reading == ForceReading::Total,
            qpos_of_joints,
            object_qpos,
            object_dof,
            object_geom,
            geom_finger,
            tip_geom,
            palm_position: palm.position_m,
            palm_rotation,
            palm_quat_inverse,
            targets,
        };
        scene.set_object_fixed(true);
        Ok(scene)
    }

    pub fn object_fixed(&self) -> bool {
        self.data.eq_active()[0]
    }

    pub fn joint_angles(&self) -> [f64; JOINTS] {
        std::array::from_fn(|k| self.data.qpos()[self.qpos_of_joints[k]])
    }

    fn to_palm(&self, point: &[f64; 3]) -> [f64; 3] {
        let (mut offset, mut palm) = ([0.0; 3], [0.0; 3]);
        // SAFETY: as above.
        unsafe {
            mju_sub3(&mut offset, point, &self.palm_position);
            mju_mulMatTVec3(&mut palm, &self.palm_rotation, &offset);
        }
        palm
    }
}

/// The scene's specification, edited as the Python host edits its own.
fn spec(scenario: &Scenario) -> Result<MjSpec, SceneError> {
    let mut spec = MjSpec::from_xml_string(&hand_urdf_for_mujoco(scenario.hand_urdf)?)
        .map_err(|e| SceneError::Urdf(e.to_string()))?;
    let o = spec.option_mut();
    o.timestep = scenario.step_s / SUBSTEPS as f64;
    o.gravity = scenario.gravity_m_s2;
    o.integrator = MjtIntegrator::mjINT_IMPLICITFAST as i32;
    o.cone = match scenario.friction_cone {
        FrictionCone::Elliptic => MjtCone::mjCONE_ELLIPTIC,
        FrictionCone::Pyramidal => MjtCone::mjCONE_PYRAMIDAL,
    } as i32;
    o.solver = MjtSolver::mjSOL_NEWTON as i32;
    let palm = spec.body_mut("palm").ok_or_else(|| SceneError::Hand("no palm link".into()))?;
    *palm.pos_mut() = scenario.palm_in_world.position_m;
    *palm.quat_mut() = wxyz(scenario.palm_in_world.orientation_xyzw);
    for joint in spec.joint_iter_mut() {
        *joint.damping_mut() = [0.0; 3];
    }
    let missing: Vec<_> = scenario.joint_names.iter().filter(|n| spec.joint(n).is_none()).collect();
    if !missing.is_empty() {
        return Err(SceneError::Hand(format!("joints {missing:?} missing")));
    }
    let servo = &scenario.servo;
    let (k, d, limit) = (servo.stiffness_nm_per_rad, servo.damping_nms_per_rad, servo.max_torque_nm);
    for n in scenario.joint_names {
        let mut gain = [0.0; 10];
        gain[0] = k;
        let mut bias = [0.0; 10];
        (bias[1], bias[2]) = (-k, -d);
        spec.add_actuator()
            .with_name(n)
            .with_target(n)
            .with_trntype(MjtTrn::mjTRN_JOINT)
            .with_gaintype(MjtGain::mjGAIN_FIXED)
            .with_gainprm(gain)
            .with_biastype(MjtBias::mjBIAS_AFFINE)
            .with_biasprm(bias)
            .with_forcelimited(MjtLimited::mjLIMITED_TRUE)
            .with_forcerange([-limit, limit])
            .with_ctrllimited(MjtLimited::mjLIMITED_FALSE);
    }
    let hand_bodies: Vec<String> =
        spec.body_iter().map(|b| b.name().to_string()).filter(|n| !n.is_empty() && n != "world").collect();
    let mut tips = 0;
    for name in &hand_bodies {
        tips += usize::from(name.ends_with("distal") && finger_of(name).is_some());
        let body = spec.body_mut(name).expect("a body just listed");
        for geom in body.geom_iter_mut(false) {
            *geom.friction_mut() = [scenario.finger_friction, 0.0, 0.0];
            geom.set_condim(3);
            *geom.solref_mut() = CONTACT_SOLREF;
            *geom.solimp_mut() = CONTACT_SOLIMP;
        }
    }
    if tips != FINGERS {
        return Err(SceneError::Hand(format!("{tips} fingertip links, not {FINGERS}")));
    }
    // A finger never touches itself or the palm: their capsules overlap at the joints.
    for (i, a) in hand_bodies.iter().enumerate() {
        for b in &hand_bodies[i + 1..] {
            let (fa, fb) = (finger_of(a), finger_of(b));
            if fa == fb || fa.is_none() || fb.is_none() {
                spec.add_exclude().with_bodyname1(a).with_bodyname2(b);
            }
        }
    }
    let pose = &scenario.object_pose_world;
    let body = spec
        .world_body_mut()
        .add_body()
        .with_name("object")
        .with_pos(pose.position_m)
        .with_quat(wxyz(pose.orientation_xyzw));
    body.add_free_joint().with_name("object");
    let object = &scenario.object;
    let (geom_type, size) = match object.shape {
        Shape::Sphere { radius_m } => (MjtGeomBase::mjGEOM_SPHERE, [radius_m, 0.0, 0.0]),
        Shape::Cylinder { radius_m, height_m } => (MjtGeomBase::mjGEOM_CYLINDER, [radius_m, height_m / 2.0, 0.0]),
        // As rapier's capsule_z: `height_m` is the segment between the two centres.
        Shape::Capsule { radius_m, height_m } => (MjtGeomBase::mjGEOM_CAPSULE, [radius_m, height_m / 2.0, 0.0]),
        Shape::Box { size_m } => (MjtGeomBase::mjGEOM_BOX, size_m.map(|s| s / 2.0)),
    };
    body.add_geom()
        .with_name("object")
        .with_type(geom_type)
        .with_size(size)
        .with_mass(object.mass_kg)
        .with_friction([object.friction.min(scenario.finger_friction), 0.0, 0.0])
        .with_priority(1)
        .with_condim(3)
        .with_solref(CONTACT_SOLREF)
        .with_solimp(CONTACT_SOLIMP);
    // The weld's anchor at the object's origin, its relative pose the start's (a zero
    // quaternion: the pose in the model's reference configuration), torque scale 1.
    let mut weld = [0.0; 11];
    weld[10] = 1.0;
    let mut data = [0.0; mujoco_rs::mujoco_c::mjNEQDATA as usize];
    data[..weld.len()].copy_from_slice(&weld);
    spec.add_equality()
        .with_name("grasp")
        .with_type(MjtEq::mjEQ_WELD)
        .with_objtype(MjtObjBase::mjOBJ_BODY)
        .with_name1("object")
        .with_data(data)
        .with_solref(WELD_SOLREF)
        .with_solimp(CONTACT_SOLIMP);
    Ok(spec)
}

impl EngineScene for Scene {
    type Error = SceneError;

    fn for_scenario(scenario: &Scenario) -> Result<Self, SceneError> {
        Scene::new(scenario)
    }

    /// What the last step left, from the contacts its solver pushed on.
    fn sense(&self) -> Sensed {
        let (model, d) = (self.data.model(), &self.data);
        let mut tips = Fingertips::default();
        let (mut non_tip, mut collisions) = (0u32, 0u32);
        for (i, contact) in d.contact().iter().enumerate() {
            if contact.efc_address < 0 {
                continue; // not in the solver: no touch
            }
            let mut force = [0.0; 6];
            // SAFETY: `i` is one of this step's contacts.
            unsafe { mj_contactForce(model.ffi(), d.ffi(), i as i32, &mut force) };
            if force[0] <= 0.0 {
                continue;
            }
            let (g1, g2) = (contact.geom1 as usize, contact.geom2 as usize);
            if g1 == self.object_geom || g2 == self.object_geom {
                let hand = if g1 == self.object_geom { g2 } else { g1 };
                let Some(finger) = self.tip_geom[hand] else {
                    if let Some(f) = self.geom_finger[hand] {
                        non_tip |= 1 << f;
                    }
                    continue;
                };
                // The contact frame's normal points from geom1 to geom2: on the object, outwards.
                let n = [contact.frame[0], contact.frame[1], contact.frame[2]];
                let normal = if g1 == self.object_geom { n } else { [-n[0], -n[1], -n[2]] };
                tips.add(finger, force[0], &contact.pos, &normal, [force[1], force[2]], self.total_force);
            } else {
                collisions |= collision_bit(self.geom_finger[g1], self.geom_finger[g2]);
            }
        }
        let q = d.qpos();
        let position = [q[self.object_qpos], q[self.object_qpos + 1], q[self.object_qpos + 2]];
        let orientation =
            [q[self.object_qpos + 3], q[self.object_qpos + 4], q[self.object_qpos + 5], q[self.object_qpos + 6]];
        let mut inverse = [0.0; 4];
        // SAFETY: as above.
        unsafe { mju_negQuat(&mut inverse, &orientation) };
        let to_object = |v: &[f64; 3]| {
            let mut out = [0.0; 3];
            // SAFETY: as above.
            unsafe { mju_rotVecQuat(&mut out, v, &inverse) };
            out
        };
        let mut fingertips = [FingertipContact::NONE; FINGERS];
        let mut contacts = [TrueContact::NONE; FINGERS];
        for (f, &(force, weighted_point, weighted_normal, reading)) in tips.tips.iter().enumerate() {
            if force <= 0.0 {
                continue;
            }
            let point = weighted_point.map(|x| x / force);
            let length = weighted_normal.iter().fold(0.0, |sum, n| sum + n * n).sqrt();
            let length = if length == 0.0 { 1.0 } else { length };
            let normal = weighted_normal.map(|n| n / length);
            fingertips[f] = FingertipContact {
                location_palm_m: self.to_palm(&point),
                force_n: reading,
                in_contact: 1,
                _reserved: 0,
            };
            contacts[f] = TrueContact {
                point_world_m: point,
                normal_world: normal,
                normal_object: to_object(&normal),
                force_n: force,
                in_contact: 1,
                _reserved: 0,
            };
        }
        let mut palm_quat = [0.0; 4];
        // SAFETY: as above.
        unsafe { mju_mulQuat(&mut palm_quat, &self.palm_quat_inverse, &orientation) };
        let [w, x, y, z] = palm_quat;
        let object_pose_palm = Pose { position_m: self.to_palm(&position), orientation_xyzw: [x, y, z, w] };
        // A free joint's velocity: linear in the world frame, angular in the body's.
        let v = &d.qvel()[self.object_dof..self.object_dof + 6];
        let mut angular = [0.0; 3];
        // SAFETY: as above.
        unsafe { mju_rotVecQuat(&mut angular, &[v[3], v[4], v[5]], &orientation) };
        let [w, x, y, z] = orientation;
        let truth = GroundTruth {
            header: inhand_frames::FrameHeader::ZERO,
            object_pose_world: Pose { position_m: position, orientation_xyzw: [x, y, z, w] },
            object_linear_velocity_m_s: [v[0], v[1], v[2]],
            object_angular_velocity_rad_s: angular,
            contacts,
            finger_collisions: collisions,
            non_tip_object_contacts: non_tip,
            object_fixed: u32::from(self.object_fixed()),
            late_commands: 0,
            deadline_misses: 0,
            stale_steps: 0,
            step_lateness_ns: 0,
        };
        Sensed { joint_angles_rad: self.joint_angles(), fingertips, object_pose_palm, truth }
    }

    fn command(&mut self, targets: &[f64; JOINTS]) {
        self.targets = *targets;
    }

    /// Applies the servos for the current targets and advances one step.
    fn step(&mut self) {
        self.data.ctrl_mut().copy_from_slice(&self.targets);
        for _ in 0..SUBSTEPS {
            self.data.step();
        }
    }

    /// Holds the object where it started (the grasp phase) or frees it.
    fn set_object_fixed(&mut self, fixed: bool) {
        self.data.eq_active_mut()[0] = fixed;
    }
}
