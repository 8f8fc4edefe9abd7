//! Checks on frames as they arrive: a frame that fails one is rejected and counted, never
//! applied. Pure functions over the frames, so that they can be tested on any bytes.

use crate::{FINGERS, JOINTS, JointCommand, Phase, SimState};
use serde::{Deserialize, Serialize};

/// Why a frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Its header's run tag is another run's.
    OtherRun,
    /// A sequence number already answered (or older).
    Repeat,
    /// A NaN or infinite value in the named field.
    NonFinite(&'static str),
    /// A value outside what the field can hold (negative force, unknown phase, a joint target
    /// outside its limits, a non-unit quaternion…).
    OutOfRange(&'static str),
}

/// How many frames were rejected, by reason, and how many sequence numbers were skipped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectCounts {
    pub other_run: u64,
    pub repeats: u64,
    pub non_finite: u64,
    pub out_of_range: u64,
    /// Frames missing between two accepted ones (a gap is counted, the later frame is used).
    pub gaps: u64,
}

impl RejectCounts {
    pub fn add(&mut self, rejection: Rejection) {
        match rejection {
            Rejection::OtherRun => self.other_run += 1,
            Rejection::Repeat => self.repeats += 1,
            Rejection::NonFinite(_) => self.non_finite += 1,
            Rejection::OutOfRange(_) => self.out_of_range += 1,
        }
    }

    pub fn total(&self) -> u64 {
        self.other_run + self.repeats + self.non_finite + self.out_of_range
    }
}

impl RejectCounts {
    /// The counts as the frame that carries them to the recorder.
    pub fn to_report(&self, header: crate::FrameHeader) -> crate::RejectionReport {
        crate::RejectionReport {
            header,
            other_run: self.other_run,
            repeats: self.repeats,
            non_finite: self.non_finite,
            out_of_range: self.out_of_range,
            gaps: self.gaps,
        }
    }

    pub fn from_report(report: &crate::RejectionReport) -> Self {
        Self {
            other_run: report.other_run,
            repeats: report.repeats,
            non_finite: report.non_finite,
            out_of_range: report.out_of_range,
            gaps: report.gaps,
        }
    }

    /// The JSON keys of the counts, in order (the contract other languages check).
    pub const KEYS: [&'static str; 5] = ["other_run", "repeats", "non_finite", "out_of_range", "gaps"];
}

/// Sequence numbers must rise: a repeat is rejected, a jump is counted as a gap.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sequence {
    last: Option<u64>,
}

impl Sequence {
    /// Checks `seq` against the last accepted one and accepts it if it is newer; returns the
    /// number of sequence numbers skipped.
    pub fn accept(&mut self, seq: u64) -> Result<u64, Rejection> {
        match self.last {
            Some(last) if seq <= last => Err(Rejection::Repeat),
            Some(last) => {
                self.last = Some(seq);
                Ok(seq - last - 1)
            }
            None => {
                self.last = Some(seq);
                Ok(0)
            }
        }
    }
}

fn finite(values: impl IntoIterator<Item = f64>, field: &'static str) -> Result<(), Rejection> {
    if values.into_iter().all(f64::is_finite) { Ok(()) } else { Err(Rejection::NonFinite(field)) }
}

fn unit_quaternion(q: &[f64; 4], field: &'static str) -> Result<(), Rejection> {
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() < 1e-3 { Ok(()) } else { Err(Rejection::OutOfRange(field)) }
}

/// The content of a (sensed) state: finite, a known phase, contact flags 0 or 1, forces ≥ 0,
/// a unit quaternion.
pub fn check_state(state: &SimState) -> Result<(), Rejection> {
    if Phase::from_raw(state.header.phase).is_none() {
        return Err(Rejection::OutOfRange("header.phase"));
    }
    finite(state.joint_angles_rad, "joint_angles_rad")?;
    let pose = &state.object_pose_palm;
    finite(pose.position_m.iter().chain(&pose.orientation_xyzw).copied(), "object_pose_palm")?;
    unit_quaternion(&pose.orientation_xyzw, "object_pose_palm.orientation_xyzw")?;
    // A sample cannot be taken after the state it arrives in.
    if state.tactile_time_ns > state.header.sim_time_ns {
        return Err(Rejection::OutOfRange("tactile_time_ns"));
    }
    if state.pose_time_ns > state.header.sim_time_ns {
        return Err(Rejection::OutOfRange("pose_time_ns"));
    }
    if state.header.flags & !crate::STATE_FLAGS_INVALID != 0 {
        return Err(Rejection::OutOfRange("header.flags"));
    }
    for tip in &state.fingertips[..FINGERS] {
        finite(tip.location_palm_m.iter().copied().chain([tip.force_n]), "fingertips")?;
        if tip.in_contact > 1 {
            return Err(Rejection::OutOfRange("fingertips.in_contact"));
        }
        if tip.force_n < 0.0 {
            return Err(Rejection::OutOfRange("fingertips.force_n"));
        }
    }
    Ok(())
}

/// The content of a command: finite, every target within its joint's limits.
pub fn check_command(command: &JointCommand, limits: &[(f64, f64); JOINTS]) -> Result<(), Rejection> {
    finite(command.target_joint_angles_rad, "target_joint_angles_rad")?;
    let pose = &command.reference_pose_palm;
    finite(pose.position_m.iter().chain(&pose.orientation_xyzw).copied(), "reference_pose_palm")?;
    finite(command.planned_force_n, "planned_force_n")?;
    const SLACK_RAD: f64 = 1e-9;
    let within = command
        .target_joint_angles_rad
        .iter()
        .zip(limits)
        .all(|(t, (lo, hi))| *t >= lo - SLACK_RAD && *t <= hi + SLACK_RAD);
    if within { Ok(()) } else { Err(Rejection::OutOfRange("target_joint_angles_rad")) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FingertipContact, FrameHeader, Pose};

    fn state() -> SimState {
        let tip = FingertipContact { location_palm_m: [0.0, -0.05, 0.1], force_n: 0.5, in_contact: 1, _reserved: 0 };
        SimState {
            header: FrameHeader { phase: Phase::Manipulate as u32, ..FrameHeader::ZERO },
            joint_angles_rad: [0.1; JOINTS],
            fingertips: [tip; FINGERS],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        }
    }

    #[test]
    fn a_good_state_passes_and_each_kind_of_bad_one_is_named() {
        assert_eq!(check_state(&state()), Ok(()));
        let mut s = state();
        s.joint_angles_rad[3] = f64::NAN;
        assert_eq!(check_state(&s), Err(Rejection::NonFinite("joint_angles_rad")));
        let mut s = state();
        s.fingertips[2].force_n = f64::INFINITY;
        assert_eq!(check_state(&s), Err(Rejection::NonFinite("fingertips")));
        let mut s = state();
        s.fingertips[1].force_n = -0.1;
        assert_eq!(check_state(&s), Err(Rejection::OutOfRange("fingertips.force_n")));
        let mut s = state();
        s.header.phase = 9;
        assert_eq!(check_state(&s), Err(Rejection::OutOfRange("header.phase")));
        let mut s = state();
        s.object_pose_palm.orientation_xyzw = [0.0, 0.0, 0.0, 2.0];
        assert!(matches!(check_state(&s), Err(Rejection::OutOfRange(_))));
        let mut s = state();
        s.header.sim_time_ns = 10;
        s.pose_time_ns = 11;
        assert_eq!(check_state(&s), Err(Rejection::OutOfRange("pose_time_ns")));
        let mut s = state();
        s.header.flags = 1 << 7;
        assert_eq!(check_state(&s), Err(Rejection::OutOfRange("header.flags")));
    }

    #[test]
    fn sequence_numbers_must_rise_and_jumps_are_gaps() {
        let mut seq = Sequence::default();
        assert_eq!(seq.accept(5), Ok(0));
        assert_eq!(seq.accept(6), Ok(0));
        assert_eq!(seq.accept(6), Err(Rejection::Repeat));
        assert_eq!(seq.accept(2), Err(Rejection::Repeat));
        assert_eq!(seq.accept(9), Ok(2));
    }

    #[test]
    fn commands_outside_the_joint_limits_are_rejected() {
        let limits = [(-0.5, 0.5); JOINTS];
        let mut command = JointCommand {
            header: FrameHeader::ZERO,
            target_joint_angles_rad: [0.2; JOINTS],
            reference_pose_palm: Pose::IDENTITY,
            planned_force_n: [1.0; FINGERS],
        };
        assert_eq!(check_command(&command, &limits), Ok(()));
        command.target_joint_angles_rad[16] = 0.6;
        assert_eq!(check_command(&command, &limits), Err(Rejection::OutOfRange("target_joint_angles_rad")));
        command.target_joint_angles_rad[16] = f64::NAN;
        assert_eq!(check_command(&command, &limits), Err(Rejection::NonFinite("target_joint_angles_rad")));
    }
}
