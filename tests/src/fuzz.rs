//! The simulator's fuzz target, for every engine: each engine's tests call it with its own
//! simulation (rapier's in `tests/tests/fuzz.rs`, MuJoCo's in `services/sim-mujoco/tests/`).

use inhand_frames::validate::RejectCounts;
use inhand_frames::{FrameHeader, JOINTS, JointCommand, Phase, SimState};
use inhand_model::hand::HandModel;
use inhand_runtime::memory::{Answer, run_source_in_memory};
use inhand_runtime::run::run_tag;
use inhand_runtime::source::{Pacing, Source};
use inhand_runtime::{EpisodeArgs, Run, RunOptions, Settings};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

pub const RUN: &str = "fuzz";

/// `INHAND_FUZZ_FRAMES` frames per component (3 000 by default, so that the suite stays quick).
pub fn frames_per_component() -> u64 {
    std::env::var("INHAND_FUZZ_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(3_000)
}

/// A short episode (a quicker motion and hold: 1 500 cycles), for the simulator's target.
pub fn short_run(dir: &std::path::Path) -> Run {
    let config = dir.join("short.toml");
    std::fs::write(&config, "[timing]\nmotion_s = 0.3\nhold_s = 0.2\n").expect("config");
    let args =
        EpisodeArgs { settings: Settings { config: Some(config), ..Settings::default() }, ..EpisodeArgs::default() };
    RunOptions::lockstep(args, RUN, "unused").resolve().expect("valid")
}

pub fn limits() -> [(f64, f64); JOINTS] {
    HandModel::shadow().joint_limits()
}

/// A value no frame may carry.
pub fn bad(rng: &mut StdRng) -> f64 {
    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.random_range(0..3)]
}

/// The simulator's target on `engine` (`build` makes its episode of a run and run tag):
/// generated answers to every state (another run's, another cycle's, NaN, out of range, and
/// the cycle's own, sound or not); each rejection counted exactly, nothing corrupt applied.
pub fn simulator_applies_only_its_runs_sound_command_for_the_cycle<Src: Source, E: std::fmt::Debug>(
    engine: &str,
    build: impl Fn(&Run, u64) -> Result<Src, E>,
) {
    let mut rng = StdRng::seed_from_u64(3);
    let limits = limits();
    let tag = run_tag(RUN);
    let dir = crate::fresh_dir(&format!("fuzz-simulator-{engine}"));
    let run = short_run(&dir);
    let (mut frames_done, mut episodes) = (0u64, 0u64);
    while frames_done < frames_per_component() {
        let mut expected = RejectCounts::default();
        let mut sent = 0u64;
        let mut answer = |state: &SimState| {
            // No command answers the last state (the controller sends none).
            if state.header.phase() == Some(Phase::Done) {
                return Answer { commands: vec![], ack: true };
            }
            let seq = state.header.seq;
            let command = |seq| JointCommand {
                header: FrameHeader { seq, run_tag: tag, ..FrameHeader::ZERO },
                target_joint_angles_rad: limits.map(|(lo, hi)| (lo + hi) / 2.0),
                reference_pose_palm: state.object_pose_palm,
                planned_force_n: [0.0; 4],
            };
            let mut commands = Vec::new();
            for _ in 0..rng.random_range(0..6) {
                let mut c = command(seq);
                match rng.random_range(0..3) {
                    0 => {
                        c.header.run_tag ^= rng.random_range(1..u64::MAX);
                        expected.other_run += 1;
                    }
                    1 => {
                        // Another cycle's: an old one, or one from the future.
                        c.header.seq =
                            if rng.random_bool(0.5) { seq.saturating_sub(1 + rng.random_range(0..3)) } else { seq + 1 };
                        if c.header.seq == seq {
                            c.header.seq = seq + 1;
                        }
                        expected.repeats += 1;
                    }
                    _ => {
                        c.target_joint_angles_rad[rng.random_range(0..JOINTS)] = f64::NAN;
                        expected.non_finite += 1;
                    }
                }
                commands.push(c);
            }
            // The cycle's own answer comes last, sound or not.
            let mut last = command(seq);
            match rng.random_range(0..10) {
                0 => {
                    last.target_joint_angles_rad[rng.random_range(0..JOINTS)] = bad(&mut rng);
                    expected.non_finite += 1;
                }
                1 => {
                    let j = rng.random_range(0..JOINTS);
                    last.target_joint_angles_rad[j] = limits[j].1 + 0.1;
                    expected.out_of_range += 1;
                }
                _ => {}
            }
            commands.push(last);
            sent += commands.len() as u64;
            Answer { commands, ack: true }
        };
        let mut simulation = build(&run, tag).expect("scene");
        let done = run_source_in_memory(&mut simulation, limits, Pacing::Lockstep, tag, &mut answer, &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        assert_eq!(done.report.rejected, expected);
        assert_eq!(done.rejections[0].0.non_finite, expected.non_finite);
        assert!(
            done.states.iter().all(|s| s.joint_angles_rad.iter().all(|q| q.is_finite())),
            "nothing corrupt applied"
        );
        frames_done += sent;
        episodes += 1;
    }
    println!("simulator ({engine}): {frames_done} commands in {episodes} episodes, 0 panics, every count exact");
}

/// What a mutated frame is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Clean,
    Corrupt,
    Foreign,
    /// A sequence number not newer than the last accepted: a repeat, or one out of order.
    Stale,
}

/// A sensed state of cycle `seq`, plausible for the controller (fingertips on a 30 mm object).
pub fn sensed(seq: u64, tag: u64, phase: Phase) -> SimState {
    let tip = inhand_frames::FingertipContact {
        location_palm_m: [0.01, -0.05, 0.11],
        force_n: 0.5,
        in_contact: 1,
        _reserved: 0,
    };
    SimState {
        header: FrameHeader {
            seq,
            run_tag: tag,
            phase: phase as u32,
            sim_time_ns: seq * 10_000_000,
            ..FrameHeader::ZERO
        },
        joint_angles_rad: limits().map(|(lo, hi)| (lo + hi) / 2.0),
        fingertips: [tip; 4],
        object_pose_palm: inhand_frames::Pose { position_m: [0.011, -0.05, 0.115], ..inhand_frames::Pose::IDENTITY },
        tactile_time_ns: seq * 10_000_000,
        pose_time_ns: seq * 10_000_000,
    }
}

/// Makes `state` one the state check must refuse: not finite, a negative force, a contact
/// flag that is no flag, a quaternion that is not unit, a sample from the future, an unknown
/// header flag.
pub fn corrupt_state(state: &mut SimState, rng: &mut StdRng) {
    let tip = rng.random_range(0..4);
    match rng.random_range(0..10) {
        0 => state.fingertips[tip].force_n = bad(rng),
        1 => state.fingertips[tip].location_palm_m[rng.random_range(0..3)] = bad(rng),
        2 => state.joint_angles_rad[rng.random_range(0..JOINTS)] = bad(rng),
        3 => state.object_pose_palm.orientation_xyzw[rng.random_range(0..4)] = bad(rng),
        4 => state.object_pose_palm.position_m[rng.random_range(0..3)] = bad(rng),
        5 => state.fingertips[tip].force_n = -rng.random_range(0.001..10.0),
        6 => state.fingertips[tip].in_contact = rng.random_range(2..u32::MAX),
        7 => state.object_pose_palm.orientation_xyzw[rng.random_range(0..4)] += rng.random_range(0.1..5.0),
        8 => state.tactile_time_ns = state.header.sim_time_ns + rng.random_range(1..1_000_000),
        _ => state.header.flags |= 1 << rng.random_range(8..32),
    }
}

/// A stream of `n` states of one episode of run tag `tag`, mutated, ending with the last state; and the oracle:
/// each frame's kind as the stage's runtime must judge it.
pub fn state_stream(n: u64, rng: &mut StdRng, tag: u64) -> (Vec<SimState>, Vec<Kind>) {
    let (mut frames, mut kinds) = (Vec::new(), Vec::new());
    let mut last: Option<u64> = None;
    let mut seq = 0u64;
    while (frames.len() as u64) < n {
        let kind = match rng.random_range(0..100) {
            0..70 => Kind::Clean,
            70..82 => Kind::Corrupt,
            82..90 => Kind::Foreign,
            _ => Kind::Stale,
        };
        let mut frame = sensed(seq, tag, Phase::Manipulate);
        match kind {
            Kind::Foreign => frame.header.run_tag = tag ^ rng.random_range(1..u64::MAX),
            Kind::Stale => match last {
                // A repeat, or an older cycle out of order.
                Some(l) => frame.header.seq = l.saturating_sub(rng.random_range(0..3)),
                None => continue,
            },
            Kind::Corrupt => corrupt_state(&mut frame, rng),
            Kind::Clean => {}
        }
        if matches!(kind, Kind::Clean | Kind::Corrupt) {
            last = Some(seq);
            // Now and then a jump: the cycles between are gaps.
            seq += if rng.random_range(0..20) == 0 { rng.random_range(2..5) } else { 1 };
        }
        frames.push(frame);
        kinds.push(kind);
    }
    frames.push(sensed(seq, tag, Phase::Done));
    kinds.push(Kind::Clean);
    (frames, kinds)
}

pub fn expected_counts(kinds: &[Kind]) -> (u64, u64) {
    let count = |k| kinds.iter().filter(|x| **x == k).count() as u64;
    (count(Kind::Foreign), count(Kind::Stale))
}
