//! The fixed-size frames every inhand process exchanges over iceoryx2, their validation
//! (`validate`) and the components' names (`component`).
//!
//! All frames are `#[repr(C)]`, hold only primitives and fixed-size arrays, and have no
//! implicit padding (padding is an explicit `_reserved` field), so a Python `ctypes` mirror
//! can match them byte for byte. Their iceoryx2 type names carry a version: change a layout,
//! bump the version, and old peers fail to connect instead of misreading bytes.
//!
//! Ground truth that only the recorder may read lives in [`GroundTruth`], a separate frame on
//! a separate service: the controller links no code that subscribes to it.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

pub mod component;
pub mod validate;

pub use component::{Component, Engine};

/// The iceoryx2 version every process (Rust or Python) must run.
pub const ICEORYX2_VERSION: &str = "0.10.0";

/// Fingertips in frame order: thumb, first, middle, ring.
pub const FINGERS: usize = 4;
/// Joints of the hand model in frame order (named in the hand model's `JOINT_NAMES`).
pub const JOINTS: usize = 17;

/// Version of the frame layouts; part of every type name.
pub const FRAME_VERSION: u32 = 4;

/// The episode phase a frame belongs to (paper §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Phase {
    /// Object fixed in the world; the fingers close until they touch it.
    Grasp = 1,
    /// Object released; force control settles the grasp.
    Stabilise = 2,
    /// The target pose follows the task's reference trajectory.
    Manipulate = 3,
    /// The episode is over; peers shut down.
    Done = 4,
}

impl Phase {
    /// Decodes the header's raw phase; `None` for a value no phase has.
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::Grasp),
            2 => Some(Self::Stabilise),
            3 => Some(Self::Manipulate),
            4 => Some(Self::Done),
            _ => None,
        }
    }

    /// The phase's name in the contract, logs and plots.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Grasp => "grasp",
            Phase::Stabilise => "stabilise",
            Phase::Manipulate => "manipulate",
            Phase::Done => "done",
        }
    }
}

/// Carried by every frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.FrameHeader.v4"))]
#[repr(C)]
pub struct FrameHeader {
    /// Control cycle this frame belongs to; a command answers the state of the same `seq`.
    pub seq: u64,
    /// Simulation time of the state this frame belongs to.
    pub sim_time_ns: u64,
    /// CLOCK_MONOTONIC when the frame was sent, for latency measurement only.
    pub send_time_ns: u64,
    /// CLOCK_MONOTONIC when its sender took in the frame this one answers (the noise injector
    /// the state, the controller the sensed state, the simulator the command); 0 for none.
    pub recv_time_ns: u64,
    /// Hash of the run id: frames of another run are rejected.
    pub run_tag: u64,
    /// [`Phase`] as `u32`.
    pub phase: u32,
    /// Frame-specific status bits (see each frame's `*_FLAG_*` constants).
    pub flags: u32,
}

/// A rigid pose: position and unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.Pose.v4"))]
#[repr(C)]
pub struct Pose {
    pub position_m: [f64; 3],
    /// Unit quaternion, scalar last.
    pub orientation_xyzw: [f64; 4],
}

impl Pose {
    pub const IDENTITY: Self = Self { position_m: [0.0; 3], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
}

/// What one tactile fingertip reports.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.FingertipContact.v4"))]
#[repr(C)]
pub struct FingertipContact {
    /// Contact location (force-weighted over the patch) in the palm frame.
    pub location_palm_m: [f64; 3],
    /// Contact force magnitude.
    pub force_n: f64,
    /// 1 when the fingertip touches something, else 0.
    pub in_contact: u32,
    pub _reserved: u32,
}

impl FingertipContact {
    pub const NONE: Self = Self { location_palm_m: [0.0; 3], force_n: 0.0, in_contact: 0, _reserved: 0 };

    pub fn touching(&self) -> bool {
        self.in_contact != 0
    }
}

/// What the hand senses: published by the simulator, noised by the noise injector, read by
/// the controller. Contains nothing about the object but its pose.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.SimState.v4"))]
#[repr(C)]
pub struct SimState {
    pub header: FrameHeader,
    pub joint_angles_rad: [f64; JOINTS],
    /// Thumb, first, middle, ring.
    pub fingertips: [FingertipContact; FINGERS],
    /// Object pose in the palm frame (from vision in a real setup).
    pub object_pose_palm: Pose,
    /// Simulation time at which the fingertip readings were sampled (a tactile driver's
    /// time stamp): the state's own time from the simulator, earlier once the noise injector
    /// models the sensor's rate and latency.
    pub tactile_time_ns: u64,
    /// Simulation time at which the object pose was sampled (a pose tracker's time stamp).
    pub pose_time_ns: u64,
}

/// Set in a sensed state's header flags when fingertip `i`'s reading is invalid (the sensor
/// flagged its sample, a dropout): its contact fields say nothing, not "no contact".
pub const fn state_flag_tip_invalid(finger: usize) -> u32 {
    1 << finger
}
/// Set in a sensed state's header flags when the object pose is invalid (no sample yet).
pub const STATE_FLAG_POSE_INVALID: u32 = 1 << FINGERS;
/// Every validity bit of a sensed state.
pub const STATE_FLAGS_INVALID: u32 = (1 << (FINGERS + 1)) - 1;

impl SimState {
    /// Whether fingertip `finger`'s reading is valid (a dropout makes it invalid).
    pub fn tip_valid(&self, finger: usize) -> bool {
        self.header.flags & state_flag_tip_invalid(finger) == 0
    }

    /// Whether the object pose is valid.
    pub fn pose_valid(&self) -> bool {
        self.header.flags & STATE_FLAG_POSE_INVALID == 0
    }
}

/// One fingertip's true contact, as the simulator knows it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.TrueContact.v4"))]
#[repr(C)]
pub struct TrueContact {
    /// Force-weighted contact point in the world frame.
    pub point_world_m: [f64; 3],
    /// Unit contact normal, from the object towards the fingertip, world frame.
    pub normal_world: [f64; 3],
    /// Contact normal in the object's frame: a jump means the fingertip changed face.
    pub normal_object: [f64; 3],
    pub force_n: f64,
    pub in_contact: u32,
    pub _reserved: u32,
}

impl TrueContact {
    pub const NONE: Self = Self {
        point_world_m: [0.0; 3],
        normal_world: [0.0; 3],
        normal_object: [0.0; 3],
        force_n: 0.0,
        in_contact: 0,
        _reserved: 0,
    };
}

/// Simulator ground truth for the recorder only: never subscribed to on the control path.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.GroundTruth.v4"))]
#[repr(C)]
pub struct GroundTruth {
    pub header: FrameHeader,
    pub object_pose_world: Pose,
    pub object_linear_velocity_m_s: [f64; 3],
    pub object_angular_velocity_rad_s: [f64; 3],
    pub contacts: [TrueContact; FINGERS],
    /// Bit `i * FINGERS + j` set when finger `i` touches finger `j` (i < j).
    pub finger_collisions: u32,
    /// Bit `i` set when a link of finger `i` other than its fingertip touches the object.
    pub non_tip_object_contacts: u32,
    /// 1 while the object is held fixed in the world (grasp phase).
    pub object_fixed: u32,
    /// Real-time mode (all 0 in lockstep): commands that arrived after the step they answer
    /// had been taken with an older one, so far.
    pub late_commands: u32,
    /// Steps that started a whole period or more after their tick, so far.
    pub deadline_misses: u32,
    /// Steps taken with no command answering the previous state (the latest one reused), so far.
    pub stale_steps: u32,
    /// How long after its wall-clock tick this step started.
    pub step_lateness_ns: u64,
}

impl GroundTruth {
    /// The object at the origin, at rest and free, no contact, nothing counted: a frame to
    /// start from (the simulator fills in every field).
    pub const ZERO: Self = Self {
        header: FrameHeader::ZERO,
        object_pose_world: Pose::IDENTITY,
        object_linear_velocity_m_s: [0.0; 3],
        object_angular_velocity_rad_s: [0.0; 3],
        contacts: [TrueContact::NONE; FINGERS],
        finger_collisions: 0,
        non_tip_object_contacts: 0,
        object_fixed: 0,
        late_commands: 0,
        deadline_misses: 0,
        stale_steps: 0,
        step_lateness_ns: 0,
    };
}

/// Set in a command's header flags when the force planner found no strictly positive solution
/// and fell back to equal forces.
pub const COMMAND_FLAG_NO_POSITIVE_FORCES: u32 = 1 << 0;
/// Set when the command was clamped to joint limits or the maximum step.
pub const COMMAND_FLAG_CLAMPED: u32 = 1 << 1;
/// Set when the controller rejected the sensed state this answers and held its last targets.
pub const COMMAND_FLAG_HELD: u32 = 1 << 2;

/// The controller's answer to one [`SimState`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.JointCommand.v4"))]
#[repr(C)]
pub struct JointCommand {
    pub header: FrameHeader,
    pub target_joint_angles_rad: [f64; JOINTS],
    /// The controller's reference object pose for this cycle, palm frame.
    pub reference_pose_palm: Pose,
    /// Planned contact force magnitudes (eq. 3–5), thumb, first, middle, ring.
    pub planned_force_n: [f64; FINGERS],
}

/// A component's count of the frames it rejected in one episode, sent once, at the episode's
/// end, to the recorder, which writes it into `summary.json`. The simulator sends its own
/// before the last state, the controller after it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("inhand.RejectionReport.v4"))]
#[repr(C)]
pub struct RejectionReport {
    pub header: FrameHeader,
    /// Frames of another run.
    pub other_run: u64,
    /// Frames of a cycle already answered.
    pub repeats: u64,
    /// Frames with a NaN or infinite value.
    pub non_finite: u64,
    /// Frames with a value outside its range.
    pub out_of_range: u64,
    /// Sequence numbers skipped between two accepted frames.
    pub gaps: u64,
}

impl FrameHeader {
    pub const ZERO: Self =
        Self { seq: 0, sim_time_ns: 0, send_time_ns: 0, recv_time_ns: 0, run_tag: 0, phase: 0, flags: 0 };

    pub fn phase(&self) -> Option<Phase> {
        Phase::from_raw(self.phase)
    }
}

// Layouts are a protocol: pin them at compile time.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<FrameHeader>() == 48 && align_of::<FrameHeader>() == 8);
    assert!(size_of::<Pose>() == 56 && align_of::<Pose>() == 8);
    assert!(size_of::<FingertipContact>() == 40);
    assert!(size_of::<TrueContact>() == 88);
    assert!(size_of::<SimState>() == 48 + 8 * JOINTS + 40 * FINGERS + 56 + 16);
    assert!(size_of::<SimState>() == 416 && align_of::<SimState>() == 8);
    assert!(size_of::<GroundTruth>() == 48 + 56 + 48 + 88 * FINGERS + 32);
    assert!(size_of::<JointCommand>() == 48 + 8 * JOINTS + 56 + 8 * FINGERS);
    assert!(size_of::<JointCommand>() == 272 && align_of::<JointCommand>() == 8);
    assert!(size_of::<RejectionReport>() == 48 + 5 * 8 && align_of::<RejectionReport>() == 8);
};

impl Pose {
    /// As a nalgebra isometry (the quaternion is renormalised).
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let [x, y, z, w] = self.orientation_xyzw;
        let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        nalgebra::Isometry3::from_parts(nalgebra::Translation3::from(self.position_m), rotation)
    }

    pub fn from_isometry(pose: &nalgebra::Isometry3<f64>) -> Self {
        let q = pose.rotation.quaternion();
        Self { position_m: pose.translation.vector.into(), orientation_xyzw: [q.i, q.j, q.k, q.w] }
    }
}
