//! Fuzz targets for what Python hosts through the Rust module's binding, over real processes
//! and iceoryx2 (the in-memory targets in `fuzz.rs` cannot hold a Python interpreter):
//!
//! - **a Python-hosted simulator** (`--sim pybullet`, `--sim mujoco-py`: the bridge's engine
//!   as a source of `inhand_controller.serve_simulator`): this test joins the run as its
//!   controller and answers every state with generated commands — another run's, an older
//!   cycle's, then the cycle's own, sound, NaN or out of range; the simulator's filter must
//!   count each exactly (its rejection report, in `summary.json`) and apply nothing corrupt;
//! - **a Python controller** (`python -m inhand.controller`, `examples/hold.py`, through
//!   `inhand_controller.Link`): this test plays the simulator, the noise injector and the
//!   recorder around it and sends generated sensed states — clean, corrupt, another run's,
//!   repeated or out of order; the controller must answer each of its run's states once, in
//!   order, holding on a corrupt one, and report exactly what it rejected.
//!
//! `INHAND_FUZZ_FRAMES` frames per target (3 000 by default); `scripts/fuzz.sh` runs 10^6.
//! Needs the bridge's environment (`bash scripts/setup-bridge.sh`).

use inhand_frames::validate::RejectCounts;
use inhand_frames::{
    COMMAND_FLAG_HELD, Component, FrameHeader, JOINTS, JointCommand, Phase, RejectionReport, SimState,
};
use inhand_runtime::port_set::PortSet;
use inhand_runtime::service::FutexIpc;
use inhand_runtime::topology::topic;
use inhand_runtime::transport::RunNode;
use inhand_runtime::{ControllerChoice, EpisodeArgs, RunOptions, Settings};
use inhand_tests::fuzz::{Kind, bad, expected_counts, frames_per_component, limits, state_stream};
use inhand_tests::{binary, fresh_dir, short_config};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn bridge_ready() -> bool {
    inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh")
}

fn run_id(what: &str, n: u64) -> String {
    format!("fz{what}{}x{n}", std::process::id())
}

/// Waits for the next frame of `inbox` for at most 20 s, woken by `wake`.
fn next<T: inhand_runtime::port_set::Carried>(
    inbox: &inhand_runtime::transport::Inbox<FutexIpc, T>,
    wake: &inhand_runtime::transport::Wake<FutexIpc>,
    child: &mut Child,
    what: &str,
) -> T {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(frame) = inbox.take().unwrap() {
            return frame;
        }
        if let Ok(Some(status)) = child.try_wait() {
            // It may have sent the frame and ended since the take above.
            if let Some(frame) = inbox.take().unwrap() {
                return frame;
            }
            let mut stderr = String::new();
            if let Some(mut pipe) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut pipe, &mut stderr);
            }
            panic!("the run ended ({status}) while {what} was awaited: {stderr}");
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let mut stderr = String::new();
            if let Some(mut pipe) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut pipe, &mut stderr);
            }
            panic!("no {what} within 20 s; the run said: {stderr}");
        }
        wake.wait(Duration::from_millis(50)).unwrap();
    }
}

/// The commands answering state `state` of the run tagged `tag`: others first (counted in
/// `expected`), the cycle's own last.
fn answers(state: &SimState, tag: u64, rng: &mut StdRng, expected: &mut RejectCounts) -> Vec<JointCommand> {
    let limits = limits();
    let seq = state.header.seq;
    let command = |seq| JointCommand {
        header: FrameHeader { seq, run_tag: tag, ..FrameHeader::ZERO },
        // Where the joints are, within their limits (a servo pushed by the object may be past one).
        target_joint_angles_rad: std::array::from_fn(|j| state.joint_angles_rad[j].clamp(limits[j].0, limits[j].1)),
        reference_pose_palm: state.object_pose_palm,
        planned_force_n: [0.0; 4],
    };
    let mut commands = Vec::new();
    for _ in 0..rng.random_range(0..4) {
        let mut c = command(seq);
        if rng.random_bool(0.5) || seq == 0 {
            c.header.run_tag ^= rng.random_range(1..u64::MAX);
            expected.other_run += 1;
        } else {
            // An older cycle's (over processes a future cycle's would be the recorder's to keep).
            c.header.seq = seq - 1 - rng.random_range(0..seq.min(3));
            expected.repeats += 1;
        }
        commands.push(c);
    }
    let mut own = command(seq);
    match rng.random_range(0..10) {
        0 => {
            own.target_joint_angles_rad[rng.random_range(0..JOINTS)] = bad(rng);
            expected.non_finite += 1;
        }
        1 => {
            let j = rng.random_range(0..JOINTS);
            own.target_joint_angles_rad[j] = limits[j].1 + 0.1;
            expected.out_of_range += 1;
        }
        _ => {}
    }
    commands.push(own);
    commands
}

/// One episode of `sim` with this test as its controller; the commands sent.
fn fuzz_a_python_simulator_episode(sim: &str, n: u64, rng: &mut StdRng) -> u64 {
    let out = fresh_dir(&format!("fuzz-{sim}"));
    let id = run_id(if sim == "pybullet" { "b" } else { "m" }, n);
    let mut run = Command::new(binary("inhand"))
        .args(["run", "--sim", sim, "--controller", "external", "--run-id", &id, "--peer-timeout-ms", "20000"])
        .arg("--config")
        .arg(short_config())
        .arg("--out")
        .arg(&*out)
        .args(["--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let node = RunNode::<FutexIpc>::new(&id, Component::Controller).unwrap();
    let ports = PortSet::open(&node, Component::Controller).unwrap();
    inhand_runtime::peer::announce(&node).unwrap();
    let (sensed, commands) =
        (ports.inbox::<SimState>(topic::SENSED_STATE).unwrap(), ports.outbox::<JointCommand>(topic::COMMAND).unwrap());
    let tag = node.run_tag;
    let mut expected = RejectCounts::default();
    let mut sent = 0u64;
    loop {
        let state = next(sensed, &ports.wake, &mut run, &format!("the sensed state after {sent} commands"));
        assert_eq!(state.header.run_tag, tag);
        if state.header.phase() == Some(Phase::Done) {
            break;
        }
        for command in answers(&state, tag, rng, &mut expected) {
            commands.send(command).unwrap();
            sent += 1;
        }
    }
    // The controller's rejection counts (none), as a controller sends them after the last state.
    let reports = ports.outbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS).unwrap();
    let header = FrameHeader { run_tag: tag, phase: Phase::Done as u32, ..FrameHeader::ZERO };
    reports.send(RejectCounts::default().to_report(header)).unwrap();
    let output = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    // The episode ends judged (a held corrupt answer may cost it its success, never a crash).
    assert!(matches!(output.status.code(), Some(0 | 1)), "{sim}: {stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
        .unwrap_or_else(|e| panic!("{sim}: summary.json: {e}; {stderr}"));
    let counted = &summary["rejected"]["simulator_commands"];
    let got = |k: &str| counted[k].as_u64().unwrap_or_else(|| panic!("{sim}: no {k} in {counted}"));
    assert_eq!(
        [got("other_run"), got("repeats"), got("non_finite"), got("out_of_range")],
        [expected.other_run, expected.repeats, expected.non_finite, expected.out_of_range],
        "{sim}: the simulator's counts"
    );
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    assert!(
        log.records.iter().all(|r| r.state.joint_angles_rad.iter().all(|q| q.is_finite())),
        "{sim}: nothing corrupt applied"
    );
    std::fs::remove_dir_all(&*out).unwrap();
    sent
}

fn fuzz_a_python_simulator(sim: &str, seed: u64) {
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut sent, mut episodes) = (0, 0);
    while sent < frames_per_component() {
        sent += fuzz_a_python_simulator_episode(sim, episodes, &mut rng);
        episodes += 1;
    }
    println!("simulator ({sim}, Python-hosted): {sent} commands in {episodes} episodes, 0 panics, every count exact");
}

#[test]
fn a_python_hosted_pybullet_simulator_applies_only_its_runs_sound_command_for_the_cycle() {
    if bridge_ready() {
        fuzz_a_python_simulator("pybullet", 11);
    }
}

#[test]
fn a_python_hosted_mujoco_simulator_applies_only_its_runs_sound_command_for_the_cycle() {
    if bridge_ready() {
        fuzz_a_python_simulator("mujoco-py", 12);
    }
}

/// One stream of `frames` states to a Python controller process; the states sent.
fn fuzz_a_python_controller_stream(n: u64, frames: u64, rng: &mut StdRng) -> u64 {
    let out = fresh_dir("fuzz-python-controller");
    let id = run_id("c", n);
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let hold = repo.join("bridge-pybullet/examples/hold.py");
    let episode = EpisodeArgs {
        settings: Settings { config: Some(short_config()), ..Settings::default() },
        ..EpisodeArgs::default()
    };
    let options = RunOptions {
        peer_timeout_ms: 20_000,
        controller: ControllerChoice::Python { module: hold.display().to_string(), class: "Hold".into() },
        ..RunOptions::lockstep(episode, id.clone(), (*out).to_path_buf())
    };
    let run = options.resolve().unwrap();
    let bridge = inhand_launcher::bridge::locate();
    let mut controller = Command::new(&bridge.python)
        .args(["-m", "inhand.controller"])
        .args(run.to_args())
        .arg("--inhand")
        .arg(binary("inhand"))
        .env("PYTHONPATH", &bridge.package_dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // This test is the controller's peers: the noise injector that sends it states, the
    // simulator its commands wake, the recorder its rejection counts go to.
    let noise = RunNode::<FutexIpc>::new(&id, Component::Noise).unwrap();
    let noise_ports = PortSet::open(&noise, Component::Noise).unwrap();
    let states = noise_ports.outbox::<SimState>(topic::SENSED_STATE).unwrap();
    let simulator = RunNode::<FutexIpc>::new(&id, Component::Simulator).unwrap();
    let (woken, commands) =
        (simulator.wake(Component::Simulator).unwrap(), simulator.inbox::<JointCommand>(topic::COMMAND).unwrap());
    let recorder = RunNode::<FutexIpc>::new(&id, Component::Recorder).unwrap();
    let (recorder_woken, reports) = (
        recorder.wake(Component::Recorder).unwrap(),
        recorder.inbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS).unwrap(),
    );
    // Up when its command publisher is (it opens that port last).
    let deadline = Instant::now() + Duration::from_secs(30);
    while simulator.connected::<JointCommand>(topic::COMMAND).unwrap().0 == 0 {
        assert!(Instant::now() < deadline, "the Python controller did not come up");
        assert!(controller.try_wait().unwrap().is_none(), "the Python controller ended before it came up");
        std::thread::sleep(Duration::from_millis(20));
    }
    let tag = noise.run_tag;
    let (stream, kinds) = state_stream(frames, rng, tag);
    let mut answered = Vec::new();
    for (state, kind) in stream.iter().zip(&kinds) {
        states.send(*state).unwrap();
        let answers = matches!(kind, Kind::Clean | Kind::Corrupt) && state.header.phase() != Some(Phase::Done);
        if answers {
            let command = next(&commands, &woken, &mut controller, "a command");
            assert_eq!(command.header.seq, state.header.seq, "answers in order, each once");
            assert_eq!(command.header.run_tag, tag);
            assert!(command.target_joint_angles_rad.iter().all(|q| q.is_finite()));
            let held = command.header.flags & COMMAND_FLAG_HELD != 0;
            assert!(*kind != Kind::Corrupt || held, "a corrupt state is answered by holding");
            answered.push(command.header.seq);
        }
    }
    let report = next(&reports, &recorder_woken, &mut controller, "the controller's rejection counts");
    let status = controller.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut controller.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "{status}: {stderr}");
    let (foreign, stale) = expected_counts(&kinds);
    let corrupt = kinds.iter().filter(|k| **k == Kind::Corrupt).count() as u64;
    assert_eq!((report.other_run, report.repeats), (foreign, stale), "{report:?}");
    assert_eq!(report.non_finite + report.out_of_range, corrupt, "{report:?}");
    assert!(commands.take().unwrap().is_none(), "no command beyond one per state");
    std::fs::remove_dir_all(&*out).unwrap();
    stream.len() as u64
}

#[test]
fn a_python_controller_answers_every_state_of_its_run_once_and_holds_on_a_corrupt_one() {
    if !bridge_ready() {
        return;
    }
    let mut rng = StdRng::seed_from_u64(13);
    let (mut sent, mut streams) = (0, 0);
    while sent < frames_per_component() {
        // Streams of 1 000 states, longer at scale (each is a Python process started).
        let length = (frames_per_component() / 50).clamp(1_000, 20_000);
        sent += fuzz_a_python_controller_stream(streams, length, &mut rng);
        streams += 1;
    }
    println!("controller (Python, through the link): {sent} frames in {streams} streams, 0 panics, every count exact");
}
