//! The hand model: the URDF, its chains and their kinematics.

mod grasp;
mod kinematics;
mod model;

pub use grasp::{
    MAX_SPREAD_M, MIN_SPREAD_M, TIP_CENTRE_X_M, Unreachable, finger_spread_m, grasp_contacts, object_placement_m,
    pregrasp_posture, pregrasp_posture_at, pregrasp_posture_spread, tip_x_positions,
};
pub use kinematics::{ChainPose, DofVector, IkStep, PointJacobian};
pub use model::{
    ChainJoint, Dof, FINGER_NAMES, Finger, FingerChain, GRASP_CENTRE_PALM, HAND_URDF, HAND_URDF_PATH, HandModel,
    JOINT_NAMES, MAX_DOFS, ModelError, grasp_axis_palm, isometry as urdf_isometry, palm_in_world,
};
