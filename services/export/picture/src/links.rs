//! The hand's links as a tree of frames, from the URDF: each revolute joint turns its child
//! link about its axis by the recorded angle. What Foxglove needs to place every link, and
//! what the pictures draw.

use inhand_frames::JOINTS;
use inhand_model::hand::{HAND_URDF, JOINT_NAMES, urdf_isometry};
use nalgebra::{Isometry3, Unit, UnitQuaternion, Vector3};

/// One joint: the child link's frame in the parent's, turned by `angle` about `axis`.
#[derive(Debug, Clone)]
pub struct LinkJoint {
    pub parent: String,
    pub child: String,
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    /// Index into the recorded joint angles; `None` for a fixed joint.
    pub angle_index: Option<usize>,
}

/// A collision shape of a link, in the link's frame.
#[derive(Debug, Clone)]
pub enum LinkShape {
    Box {
        size_m: [f64; 3],
    },
    Sphere {
        radius_m: f64,
    },
    /// Axis along the shape frame's z.
    Cylinder {
        radius_m: f64,
        length_m: f64,
    },
    Capsule {
        radius_m: f64,
        length_m: f64,
    },
}

#[derive(Debug, Clone)]
pub struct LinkTree {
    pub root: String,
    pub joints: Vec<LinkJoint>,
    /// (link, pose of the shape in the link frame, shape).
    pub shapes: Vec<(String, Isometry3<f64>, LinkShape)>,
}

impl LinkTree {
    /// The repository's hand.
    pub fn shadow() -> Result<Self, String> {
        Self::from_urdf(HAND_URDF)
    }

    pub fn from_urdf(text: &str) -> Result<Self, String> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| e.to_string())?;
        let joints = robot
            .joints
            .iter()
            .map(|j| {
                let angle_index = match j.joint_type {
                    urdf_rs::JointType::Fixed => None,
                    _ => Some(
                        JOINT_NAMES
                            .iter()
                            .position(|n| *n == j.name)
                            .ok_or_else(|| format!("joint {} is not one of the hand's {JOINTS}", j.name))?,
                    ),
                };
                let [x, y, z] = j.axis.xyz.0;
                let axis = Unit::try_new(Vector3::new(x, y, z), 1e-12).unwrap_or(Vector3::z_axis());
                Ok(LinkJoint {
                    parent: j.parent.link.clone(),
                    child: j.child.link.clone(),
                    origin: urdf_isometry(&j.origin),
                    axis,
                    angle_index,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        let root = robot
            .links
            .iter()
            .map(|l| l.name.clone())
            .find(|l| !joints.iter().any(|j| &j.child == l))
            .ok_or("the URDF has no root link")?;
        let mut shapes = Vec::new();
        for link in &robot.links {
            for collision in &link.collision {
                let shape = match &collision.geometry {
                    urdf_rs::Geometry::Box { size } => LinkShape::Box { size_m: size.0 },
                    urdf_rs::Geometry::Sphere { radius } => LinkShape::Sphere { radius_m: *radius },
                    urdf_rs::Geometry::Cylinder { radius, length } => {
                        LinkShape::Cylinder { radius_m: *radius, length_m: *length }
                    }
                    urdf_rs::Geometry::Capsule { radius, length } => {
                        LinkShape::Capsule { radius_m: *radius, length_m: *length }
                    }
                    urdf_rs::Geometry::Mesh { .. } => continue,
                };
                shapes.push((link.name.clone(), urdf_isometry(&collision.origin), shape));
            }
        }
        Ok(Self { root, joints, shapes })
    }

    /// Each joint's child link in its parent's frame at the recorded angles: (parent, child,
    /// transform).
    pub fn transforms(&self, q: &[f64; JOINTS]) -> Vec<(&str, &str, Isometry3<f64>)> {
        self.joints
            .iter()
            .map(|j| {
                let angle = j.angle_index.map_or(0.0, |k| q[k]);
                let turn = UnitQuaternion::from_axis_angle(&j.axis, angle);
                (j.parent.as_str(), j.child.as_str(), j.origin * turn)
            })
            .collect()
    }

    /// Every link's pose in the root's (the palm's) frame at the recorded angles, composing
    /// the joints' transforms as a viewer does. Links not connected to the root are left out.
    pub fn poses(&self, q: &[f64; JOINTS]) -> Vec<(String, Isometry3<f64>)> {
        let mut poses = vec![(self.root.clone(), Isometry3::identity())];
        // The URDF lists a parent's joint before its children's, but do not rely on it.
        let mut pending: Vec<_> = self.transforms(q);
        while !pending.is_empty() {
            let before = pending.len();
            pending.retain(|(parent, child, t)| match poses.iter().find(|(l, _)| l == parent) {
                Some((_, p)) => {
                    let pose = p * t;
                    poses.push((child.to_string(), pose));
                    false
                }
                None => true,
            });
            if pending.len() == before {
                break;
            }
        }
        poses
    }
}

#[cfg(test)]
mod tests {
    //! The tree's fingertip poses are the controller's forward kinematics (one model, two
    //! readers), at any joint angles.
    use super::*;
    use inhand_model::hand::HandModel;

    #[test]
    fn fingertips_sit_where_the_kinematics_puts_them() {
        let tree = LinkTree::shadow().unwrap();
        assert_eq!(tree.root, "palm");
        let hand = HandModel::shadow();
        let limits = hand.joint_limits();
        for fraction in [0.0, 0.3, 0.5, 0.9] {
            let q: [f64; JOINTS] = std::array::from_fn(|k| limits[k].0 + fraction * (limits[k].1 - limits[k].0));
            let poses = tree.poses(&q);
            assert_eq!(poses.len(), 18, "palm and 17 links");
            for chain in &hand.chains {
                let tip = chain.forward(&q).tip();
                let name = chain.finger.tip_link();
                let (_, pose) = poses.iter().find(|(l, _)| l == name).expect("tip link placed");
                assert!((pose.translation.vector - tip.translation.vector).norm() < 1e-12, "{name}");
                assert!(pose.rotation.angle_to(&tip.rotation) < 1e-12, "{name}");
            }
        }
    }
}
