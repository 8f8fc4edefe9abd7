//! A fuzz target per component, through the in-memory driver of its role: generated streams
//! of frames — clean, corrupt (NaN, infinities, out of range), repeated, another run's, out of
//! order — and for each, the answer the role specifies, checked against an oracle that counts
//! what each frame must be. 0 panics; every count exact.
//!
//! `INHAND_FUZZ_FRAMES` frames per component (3 000 by default, so that the suite stays
//! quick); `scripts/fuzz.sh` runs 1 000 000 each and prints the figures.

use inhand_frames::validate::RejectCounts;
use inhand_frames::{COMMAND_FLAG_HELD, JOINTS, JointCommand, Phase, SimState};
use inhand_runtime::memory::{SinkInputs, run_in_memory, run_sink_in_memory};
use inhand_runtime::ports::Frame;
use inhand_runtime::run::run_tag;
use inhand_runtime::{EpisodeArgs, RunOptions, Settings};
use inhand_tests::fuzz::{
    Kind, RUN, bad, corrupt_state, expected_counts, frames_per_component, limits, sensed, state_stream,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn run() -> inhand_runtime::Run {
    RunOptions::lockstep(EpisodeArgs::default(), RUN, "unused").resolve().expect("valid")
}

#[test]
fn controller_answers_every_state_of_its_run_once_and_holds_on_a_corrupt_one() {
    let mut rng = StdRng::seed_from_u64(1);
    let limits = limits();
    let (mut frames_done, mut episodes) = (0u64, 0u64);
    while frames_done < frames_per_component() {
        let (frames, kinds) = state_stream(1_000, &mut rng, run_tag(RUN));
        let mut stage = inhand_controller_process::ControllerStage::new(&run());
        let done = run_in_memory(&mut stage, frames.clone(), run_tag(RUN), &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        let (foreign, stale) = expected_counts(&kinds);
        let counts = done.report.rejected;
        assert_eq!((counts.other_run, counts.repeats), (foreign, stale));
        // One command for each accepted state but the last, with its cycle, in order.
        let accepted: Vec<u64> = frames
            .iter()
            .zip(&kinds)
            .filter(|(f, k)| matches!(k, Kind::Clean | Kind::Corrupt) && f.header.phase() != Some(Phase::Done))
            .map(|(f, _)| f.header.seq)
            .collect();
        let answered: Vec<u64> = done.frames().iter().map(|c| c.header.seq).collect();
        assert_eq!(answered, accepted);
        // Corrupt states are counted and answered by holding; every command is within the limits.
        let corrupt = kinds.iter().filter(|k| **k == Kind::Corrupt).count() as u64;
        assert_eq!(counts.non_finite + counts.out_of_range, corrupt);
        for (command, _) in &done.sent {
            assert!(command.target_joint_angles_rad.iter().zip(&limits).all(|(t, (lo, hi))| *t >= *lo && *t <= *hi));
        }
        let held = done.frames().iter().filter(|c| c.header.flags & COMMAND_FLAG_HELD != 0).count() as u64;
        assert!(held >= corrupt, "every corrupt state is answered by holding");
        frames_done += frames.len() as u64;
        episodes += 1;
    }
    println!("controller: {frames_done} frames in {episodes} streams, 0 panics, every count exact");
}

#[test]
fn noise_passes_every_state_of_its_run_on_once() {
    let mut rng = StdRng::seed_from_u64(2);
    let (mut frames_done, mut episodes) = (0u64, 0u64);
    while frames_done < frames_per_component() {
        let (frames, kinds) = state_stream(1_000, &mut rng, run_tag(RUN));
        let sensor = if episodes % 2 == 0 { Some(inhand_model::config::SensorPreset::Realistic) } else { None };
        let run = RunOptions::lockstep(
            EpisodeArgs { settings: Settings { sensor, ..Settings::default() }, ..EpisodeArgs::default() },
            RUN,
            "unused",
        )
        .resolve()
        .expect("valid");
        let done = run_in_memory(&mut inhand_noise::NoiseStage::new(&run), frames.clone(), run_tag(RUN), &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        let (foreign, stale) = expected_counts(&kinds);
        assert_eq!((done.report.rejected.other_run, done.report.rejected.repeats), (foreign, stale));
        let accepted: Vec<u64> = frames
            .iter()
            .zip(&kinds)
            .filter(|(_, k)| matches!(k, Kind::Clean | Kind::Corrupt))
            .map(|(f, _)| f.header.seq)
            .collect();
        let passed: Vec<u64> = done.frames().iter().map(|s| s.header.seq).collect();
        assert_eq!(passed, accepted);
        frames_done += frames.len() as u64;
        episodes += 1;
    }
    println!("noise: {frames_done} frames in {episodes} streams, 0 panics, every count exact");
}

#[test]
fn simulator_applies_only_its_runs_sound_command_for_the_cycle() {
    inhand_tests::fuzz::simulator_applies_only_its_runs_sound_command_for_the_cycle("rapier", |run, tag| {
        inhand_sim_rapier::Simulation::for_episode(&run.episode, tag)
    });
}

/// A corrupt state's payload for the recorder (which records it verbatim): its header stays.
fn corrupt_payload(state: &mut SimState, rng: &mut StdRng) {
    let header = state.header;
    corrupt_state(state, rng);
    state.header = header;
}

#[test]
fn recorder_records_each_cycle_of_its_run_once_in_order() {
    let mut rng = StdRng::seed_from_u64(4);
    let tag = run_tag(RUN);
    let dir = inhand_tests::fresh_dir("fuzz-recorder");
    let (mut frames_done, mut episodes) = (0u64, 0u64);
    while frames_done < frames_per_component() {
        let cycles = 300u64;
        let phase = |k: u64| if k + 1 == cycles { Phase::Done } else { Phase::Manipulate };
        let state = |k| sensed(k, tag, phase(k));
        let clean = SinkInputs {
            truths: (0..cycles)
                .map(|k| inhand_frames::GroundTruth { header: state(k).header, ..inhand_frames::GroundTruth::ZERO })
                .collect(),
            states: (0..cycles).map(state).collect(),
            sensed: (0..cycles).map(state).collect(),
            commands: (0..cycles - 1)
                .map(|k| JointCommand {
                    header: state(k).header,
                    target_joint_angles_rad: [0.1; JOINTS],
                    reference_pose_palm: inhand_frames::Pose::IDENTITY,
                    planned_force_n: [0.5; 4],
                })
                .collect(),
            controller_rejections: vec![RejectCounts::default().to_report(state(cycles - 1).header)],
            simulator_rejections: vec![RejectCounts::default().to_report(state(cycles - 1).header)],
        };
        let (mut other_run, mut repeats) = (0u64, 0u64);
        // Each stream: its frames shuffled, some corrupted, repeated, or another run's added.
        fn mutate<T: Frame>(
            frames: &mut Vec<T>,
            rng: &mut StdRng,
            corrupt: impl Fn(&mut T, &mut StdRng),
            other_run: &mut u64,
            repeats: &mut u64,
        ) {
            let n = frames.len();
            for i in 0..n {
                match rng.random_range(0..20) {
                    0 => corrupt(&mut frames[i], rng),
                    1 => {
                        let copy = frames[i];
                        frames.push(copy);
                        *repeats += 1;
                    }
                    2 => {
                        let mut foreign = frames[i];
                        foreign.header_mut().run_tag ^= rng.random_range(1..u64::MAX);
                        frames.push(foreign);
                        *other_run += 1;
                    }
                    _ => {}
                }
            }
            // Out of order: a few swaps near each other (a late frame, an early one).
            for _ in 0..n / 10 {
                let i = rng.random_range(0..frames.len());
                let j = (i + rng.random_range(0..8)).min(frames.len() - 1);
                frames.swap(i, j);
            }
        }
        let mut inputs = clean.clone();
        let (o, r) = (&mut other_run, &mut repeats);
        mutate(&mut inputs.truths, &mut rng, |f, g| f.object_pose_world.position_m[0] = bad(g), o, r);
        mutate(&mut inputs.states, &mut rng, corrupt_payload, o, r);
        mutate(&mut inputs.sensed, &mut rng, corrupt_payload, o, r);
        mutate(&mut inputs.commands, &mut rng, |f, g| f.target_joint_angles_rad[0] = bad(g), o, r);
        let frames = (inputs.truths.len() + inputs.states.len() + inputs.sensed.len() + inputs.commands.len()) as u64;
        let mut recorder = inhand_recorder::Recorder::create(&run(), &dir.join("episode.log")).expect("recorder");
        let done = run_sink_in_memory(&mut recorder, inputs, tag, false, &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        assert_eq!((done.report.rejected.other_run, done.report.rejected.repeats), (other_run, repeats));
        assert_eq!(done.report.written, cycles);
        drop(recorder);
        let records = inhand_runtime::log::read_log(&dir.join("episode.log")).expect("log").records;
        let seqs: Vec<u64> = records.iter().map(|r| r.state.header.seq).collect();
        assert_eq!(seqs, (0..cycles).collect::<Vec<_>>());
        assert!(
            records
                .iter()
                .all(|r| r.truth.header.seq == r.state.header.seq && r.sensed.header.seq == r.state.header.seq)
        );
        assert!(
            records
                .iter()
                .all(|r| r.command.is_none_or(|c| c.header.seq == r.state.header.seq && c.header.run_tag == tag))
        );
        frames_done += frames;
        episodes += 1;
    }
    println!("recorder: {frames_done} frames in {episodes} episodes, 0 panics, every count exact");
}
