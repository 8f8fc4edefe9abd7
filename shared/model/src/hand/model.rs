//! The hand model read from the repository's URDF: one kinematic chain per finger.

use inhand_frames::{FINGERS, JOINTS};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use std::path::Path;

/// The fingers in frame order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Finger {
    Thumb,
    First,
    Middle,
    Ring,
}

impl Finger {
    pub const ALL: [Finger; FINGERS] = [Finger::Thumb, Finger::First, Finger::Middle, Finger::Ring];

    pub fn index(self) -> usize {
        self as usize
    }

    /// The URDF link that carries the tactile fingertip.
    pub fn tip_link(self) -> &'static str {
        ["thdistal", "ffdistal", "mfdistal", "rfdistal"][self.index()]
    }

    /// Range of this finger's joints in [`JOINT_NAMES`].
    pub fn joint_range(self) -> std::ops::Range<usize> {
        [0..5, 5..9, 9..13, 13..17][self.index()].clone()
    }
}

/// The fingers, in the order of every per-finger array of the frames.
pub const FINGER_NAMES: [&str; inhand_frames::FINGERS] = ["thumb", "first", "middle", "ring"];

/// Joint order of every `joint_angles_rad` array, palm to tip within each finger.
pub const JOINT_NAMES: [&str; JOINTS] = [
    "THJ5", "THJ4", "THJ3", "THJ2", "THJ1", //
    "FFJ4", "FFJ3", "FFJ2", "FFJ1", //
    "MFJ4", "MFJ3", "MFJ2", "MFJ1", //
    "RFJ4", "RFJ3", "RFJ2", "RFJ1",
];

/// The URDF shipped with the repository, embedded so no process depends on the working directory.
pub const HAND_URDF: &str = include_str!("../../shadow_hand_4f.urdf");
/// Its path in the repository, for processes (simulators) that load the file themselves.
pub const HAND_URDF_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/shadow_hand_4f.urdf");

/// Errors loading a hand model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    #[error("hand model {file}: {message}")]
    Invalid { file: String, message: String },
}

/// One revolute joint of a chain.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    pub name: String,
    /// Index into `joint_angles_rad`.
    pub index: usize,
    /// Pose of the joint frame in the parent link's frame.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    pub lower_rad: f64,
    pub upper_rad: f64,
}

/// An actuated degree of freedom: one joint, or several moved together (J1 = J2).
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    /// Chain-local joint indices this DoF drives with equal angles.
    pub joints: Vec<usize>,
    pub lower_rad: f64,
    pub upper_rad: f64,
}

/// The chain from the palm to one fingertip.
#[derive(Debug, Clone)]
pub struct FingerChain {
    pub finger: Finger,
    pub joints: Vec<ChainJoint>,
    pub dofs: Vec<Dof>,
    /// Centre of the fingertip sphere in the tip link's frame.
    pub tip_centre: Point3<f64>,
    pub tip_radius_m: f64,
}

/// The hand: four chains rooted at the palm.
#[derive(Debug, Clone)]
pub struct HandModel {
    pub chains: [FingerChain; FINGERS],
}

/// Centre of the grasp in the palm frame: where objects are placed. Found by a search over
/// the Shadow hand's reach (`shared/model/examples/grasp_search.rs`): from here the fingertips reach
/// objects 2.8–5 cm thick along [`grasp_axis_palm`], and the thumb can do so with its distal
/// link turned towards the object (so its tip, not its middle phalanx, meets it).
pub const GRASP_CENTRE_PALM: [f64; 3] = [0.011, -0.050, 0.115];

/// Direction from the thumb's contact to the fingers' contacts, palm frame: tilted 60° from
/// the palm normal towards the fingers, because the thumb meets the fingertips low in front
/// of the palm.
pub fn grasp_axis_palm() -> Vector3<f64> {
    let tilt = 60f64.to_radians();
    Vector3::new(0.0, tilt.cos(), tilt.sin())
}

/// Pose of the palm in the world. The world is centred on the grasp: world y is the grasp
/// axis (thumb → fingers, so contact normals run along y), world z is the palm's x axis (the
/// fingers' spread, along which cylinder and box lie), as in the paper's Fig. 6.
pub fn palm_in_world() -> Isometry3<f64> {
    let z_world = Vector3::x();
    let y_world = grasp_axis_palm();
    let x_world = y_world.cross(&z_world);
    // Columns: world axes in palm coordinates, i.e. the palm-from-world rotation.
    let palm_from_world =
        nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x_world, y_world, z_world]));
    let world_from_palm = UnitQuaternion::from_rotation_matrix(&palm_from_world.transpose());
    let centre = Vector3::from(GRASP_CENTRE_PALM);
    Isometry3::from_parts(Translation3::from(-(world_from_palm * centre)), world_from_palm)
}

/// Maximum DoFs of one finger (the thumb's five).
pub const MAX_DOFS: usize = 5;

impl HandModel {
    /// The repository's hand model, parsed from its URDF once per process (tools and tests
    /// ask for it per frame; parsing is thousands of times a clone's cost).
    pub fn shadow() -> Self {
        static SHADOW: std::sync::OnceLock<HandModel> = std::sync::OnceLock::new();
        SHADOW
            .get_or_init(|| {
                Self::from_urdf_str(HAND_URDF, "shadow_hand_4f.urdf").expect("the embedded hand URDF is valid (tested)")
            })
            .clone()
    }

    /// Reads a URDF file; errors name the file and what is wrong.
    pub fn from_urdf_file(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ModelError::Invalid { file: path.display().to_string(), message: e.to_string() })?;
        Self::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parses URDF text; `file` only names the source in errors.
    pub fn from_urdf_str(text: &str, file: &str) -> Result<Self, ModelError> {
        let invalid = |message: String| ModelError::Invalid { file: file.to_string(), message };
        let robot = urdf_rs::read_from_string(text).map_err(|e| invalid(one_line(&e.to_string())))?;
        let chain = |finger: Finger| build_chain(&robot, finger).map_err(&invalid);
        Ok(Self {
            chains: [chain(Finger::Thumb)?, chain(Finger::First)?, chain(Finger::Middle)?, chain(Finger::Ring)?],
        })
    }

    pub fn chain(&self, finger: Finger) -> &FingerChain {
        &self.chains[finger.index()]
    }

    /// Lower and upper limits of every joint, in frame order.
    pub fn joint_limits(&self) -> [(f64, f64); JOINTS] {
        let mut limits = [(0.0, 0.0); JOINTS];
        for chain in &self.chains {
            for j in &chain.joints {
                limits[j.index] = (j.lower_rad, j.upper_rad);
            }
        }
        limits
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn build_chain(robot: &urdf_rs::Robot, finger: Finger) -> Result<FingerChain, String> {
    // Walk from the fingertip link back to the root, then reverse.
    let mut reversed = Vec::new();
    let mut link = finger.tip_link().to_string();
    if !robot.links.iter().any(|l| l.name == link) {
        return Err(format!("no link named {link:?} (the {finger:?} fingertip)"));
    }
    while let Some(joint) = robot.joints.iter().find(|j| j.child.link == link) {
        reversed.push(joint);
        link = joint.parent.link.clone();
        if reversed.len() > robot.joints.len() {
            return Err(format!("joint loop above link {link:?}"));
        }
    }
    if link != "palm" {
        return Err(format!("the {finger:?} chain is rooted at {link:?}, not \"palm\""));
    }
    let expected = &JOINT_NAMES[finger.joint_range()];
    let mut joints = Vec::new();
    for (k, joint) in reversed.iter().rev().enumerate() {
        if !matches!(joint.joint_type, urdf_rs::JointType::Revolute) {
            return Err(format!(
                "joint {:?} is {:?}; only revolute joints are supported",
                joint.name, joint.joint_type
            ));
        }
        let want = expected.get(k).copied().unwrap_or("<none>");
        if joint.name != want {
            return Err(format!("the {finger:?} chain's joint {k} is {:?}, expected {want:?}", joint.name));
        }
        let (lower, upper) = (joint.limit.lower, joint.limit.upper);
        if !(lower.is_finite() && upper.is_finite() && lower <= upper) {
            return Err(format!("joint {:?} has invalid limits {lower} … {upper}", joint.name));
        }
        let axis = Vector3::from(joint.axis.xyz.0);
        let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| format!("joint {:?} has a zero axis", joint.name))?;
        joints.push(ChainJoint {
            name: joint.name.clone(),
            index: finger.joint_range().start + k,
            origin: isometry(&joint.origin),
            axis,
            lower_rad: lower,
            upper_rad: upper,
        });
    }
    if joints.len() != expected.len() {
        return Err(format!("the {finger:?} chain has {} joints, expected {}", joints.len(), expected.len()));
    }
    let tip = robot.links.iter().find(|l| l.name == finger.tip_link()).ok_or("tip link vanished")?;
    let (tip_centre, tip_radius_m) = tip
        .collision
        .iter()
        .find_map(|c| match c.geometry {
            urdf_rs::Geometry::Sphere { radius } => Some((isometry(&c.origin).translation.vector.into(), radius)),
            _ => None,
        })
        .ok_or_else(|| format!("link {:?} has no spherical fingertip collision", finger.tip_link()))?;
    Ok(FingerChain { finger, dofs: dofs_of(finger, &joints), joints, tip_centre, tip_radius_m })
}

/// The actuated DoFs: the thumb's joints are independent; each finger's J1 and J2 move
/// together (the real hand drives both with one tendon), leaving J4, J3 and J2+J1.
fn dofs_of(finger: Finger, joints: &[ChainJoint]) -> Vec<Dof> {
    let single = |k: usize| Dof { joints: vec![k], lower_rad: joints[k].lower_rad, upper_rad: joints[k].upper_rad };
    match finger {
        Finger::Thumb => (0..joints.len()).map(single).collect(),
        _ => vec![
            single(0),
            single(1),
            Dof {
                joints: vec![2, 3],
                lower_rad: joints[2].lower_rad.max(joints[3].lower_rad),
                upper_rad: joints[2].upper_rad.min(joints[3].upper_rad),
            },
        ],
    }
}

/// A URDF origin (xyz, fixed-axis roll–pitch–yaw) as an isometry.
pub fn isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(roll, pitch, yaw))
}
