//! Each failure class is provoked for real and detected from the simulator's
//! ground truth by the recorder's metrics: the physical ones on the rapier simulation with the
//! real controller whose joint targets a script tampers with, `timeout` and `component_died`
//! on real processes (a stopped and a killed peer). Untampered, the same episode succeeds.
//! The metrics beside the classes are provoked the same way: a fingertip that loses its
//! contact for good, a rotation pushed sideways, a contact that flickers at the release.

use inhand_controller::Controller;
use inhand_frames::{GroundTruth, JOINTS, Phase};
use inhand_model::config::InhandConfig;
use inhand_model::gravity::Gravity;
use inhand_model::hand::{Finger, HandModel};
use inhand_model::object::ObjectSpec;
use inhand_model::scenario::Scenario;
use inhand_model::task::Task;
use inhand_recorder::{EpisodeMetrics, Failure, Outcome};
use inhand_sim_rapier::Simulation;
use inhand_tests::{Summary, binary, fresh_dir};
use std::process::{Command, Stdio};
use std::time::Duration;

/// One episode with the real controller, its targets passed through `tamper`, which sees the
/// phase, the time since it began, the first state's joint angles (the pre-grasp posture) and
/// the controller's joint targets to change.
fn episode(object: &str, task: Task, tamper: impl FnMut(Phase, f64, &[f64; JOINTS], &mut [f64; JOINTS])) -> Outcome {
    traced_episode(object, task, tamper).0
}

/// As [`episode`], with every step's ground truth.
fn traced_episode(
    object: &str,
    task: Task,
    mut tamper: impl FnMut(Phase, f64, &[f64; JOINTS], &mut [f64; JOINTS]),
) -> (Outcome, Vec<GroundTruth>) {
    let object = ObjectSpec::resolve(object).unwrap();
    let config = InhandConfig::default();
    let mut trace = Vec::new();
    let mut sim = Simulation::new(&Scenario::new(&object, task, &config.timing, Gravity::Axis).unwrap(), 1).unwrap();
    let mut controller = Controller::new(HandModel::shadow(), config.controller.clone(), config.timing.clone(), task);
    let mut metrics = EpisodeMetrics::new(task, &config.timing);
    let pregrasp = sim.observe().0.joint_angles_rad;
    let (mut phase, mut phase_start) = (Phase::Grasp, 0);
    while sim.phase() != Phase::Done {
        let (state, truth) = sim.observe();
        if sim.phase() != phase {
            (phase, phase_start) = (sim.phase(), sim.seq());
        }
        let mut command = controller.step(&state);
        let t = (sim.seq() - phase_start) as f64 * config.timing.step_s;
        tamper(phase, t, &pregrasp, &mut command.target_joint_angles_rad);
        metrics.add(&truth, &command);
        trace.push(truth);
        sim.advance(&command);
    }
    (metrics.outcome(), trace)
}

fn assert_fails_with(outcome: &Outcome, failure: Failure) {
    assert_eq!(outcome.failure, Some(failure), "{outcome:?}");
    assert!(!outcome.success);
}

/// A box 2.2 cm deep across the fingers, as an object file in a fresh directory.
fn narrow_box() -> (inhand_tests::TestDir, String) {
    let dir = fresh_dir("narrow-box");
    let file = dir.join("narrow-box.toml");
    std::fs::write(&file, "shape = \"box\"\nsize_m = [0.022, 0.04, 0.21]\nmass_kg = 0.03\nfriction = 0.8\n").unwrap();
    (dir, file.to_str().unwrap().to_string())
}

#[test]
fn untampered_the_episodes_succeed() {
    let (dir, narrow) = narrow_box();
    for object in ["cylinder", narrow.as_str()] {
        let outcome = episode(object, Task::TranslateY, |_, _, _, _| {});
        assert!(outcome.success, "{object}: {outcome:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_finger_held_open_while_the_others_close_is_a_grasp_failure() {
    let ring = Finger::Ring.joint_range();
    let outcome = episode("cylinder", Task::TranslateY, |phase, _, pregrasp, targets| {
        if phase == Phase::Grasp {
            targets[ring.clone()].copy_from_slice(&pregrasp[ring.clone()]);
        }
    });
    assert_fails_with(&outcome, Failure::Grasp);
}

#[test]
fn two_fingers_pushed_into_each_other_are_a_finger_collision() {
    // J4 abduction: positive turns the first finger towards the middle one (−x), negative
    // turns the middle finger towards the first.
    let (ff, mf) = (Finger::First.joint_range().start, Finger::Middle.joint_range().start);
    let outcome = episode("cylinder", Task::TranslateY, |phase, t, _, targets| {
        if phase == Phase::Manipulate && t > 0.2 {
            targets[ff] = 0.349;
            targets[mf] = -0.349;
        }
    });
    assert_fails_with(&outcome, Failure::FingerCollision);
}

#[test]
fn a_fingertip_driven_over_the_edge_of_a_box_is_a_surface_change() {
    // On the narrow box the first finger's proximal joint opens (the
    // controller keeps pressing with its other joints) and rolls the fingertip over the edge
    // onto the neighbouring face.
    let (dir, file) = narrow_box();
    let ffj3 = Finger::First.joint_range().start + 1;
    let mut from = None;
    let outcome = episode(&file, Task::TranslateY, |phase, t, _, targets| {
        if phase == Phase::Manipulate && t > 0.2 {
            let start = *from.get_or_insert(targets[ffj3]);
            targets[ffj3] = (start - 2.0 * (t - 0.2)).max(-0.262);
        }
    });
    std::fs::remove_dir_all(&dir).ok();
    assert_fails_with(&outcome, Failure::SurfaceChange);
}

#[test]
fn a_released_grip_loses_the_object() {
    let outcome = episode("cylinder", Task::TranslateY, |phase, t, pregrasp, targets| {
        if phase == Phase::Manipulate && t > 0.2 {
            *targets = *pregrasp;
        }
    });
    assert_fails_with(&outcome, Failure::ObjectLost);
}

#[test]
fn a_fingertip_that_leaves_for_good_is_counted_while_the_object_stays_held() {
    let ring = Finger::Ring.joint_range();
    let untampered = episode("cylinder", Task::TranslateY, |_, _, _, _| {});
    assert_eq!(untampered.contacts_lost, 0, "{untampered:?}");
    let outcome = episode("cylinder", Task::TranslateY, |phase, t, pregrasp, targets| {
        if phase == Phase::Manipulate && t > 0.2 {
            targets[ring.clone()].copy_from_slice(&pregrasp[ring.clone()]);
        }
    });
    assert_eq!(outcome.contacts_lost, 1, "{outcome:?}");
    assert_ne!(outcome.failure, Some(Failure::ObjectLost), "{outcome:?}");
}

#[test]
fn a_rotation_pushed_sideways_reports_its_translation_drift() {
    let untampered = episode("cylinder", Task::RotateY, |_, _, _, _| {});
    let calm = untampered.translation_drift_m.expect("a rotation reports its translation drift");
    assert_eq!(untampered.orientation_drift_rad, None);
    // Every finger's abduction turned the same way: the grasp, and the object, shift along x.
    let starts = [Finger::First, Finger::Middle, Finger::Ring].map(|f| f.joint_range().start);
    let mut from = None;
    let outcome = episode("cylinder", Task::RotateY, |phase, t, _, targets| {
        if phase == Phase::Manipulate && t > 0.2 {
            let start = *from.get_or_insert(starts.map(|j| targets[j]));
            for (k, j) in starts.iter().enumerate() {
                targets[*j] = start[k] + (0.3 * (t - 0.2)).min(0.12);
            }
        }
    });
    let drift = outcome.translation_drift_m.unwrap();
    let max = outcome.max_translation_drift_m.unwrap();
    assert!(
        drift > 0.0005 && drift > 10.0 * calm && max >= drift,
        "drift {drift} m (untampered {calm} m): {outcome:?}"
    );
    // A translation reports the other drift.
    let translation = episode("cylinder", Task::TranslateY, |_, _, _, _| {});
    assert!(translation.orientation_drift_rad.is_some() && translation.translation_drift_m.is_none());
}

#[test]
fn a_contact_that_flickers_at_the_release_is_not_a_failed_grasp() {
    // The ring finger is opened for a few milliseconds across the release: its contact drops
    // out at the moment of release and comes back.
    let ring = Finger::Ring.joint_range();
    let config = InhandConfig::default();
    let grasp_s = config.timing.grasp_s;
    let (outcome, trace) = traced_episode("cylinder", Task::TranslateY, |phase, t, pregrasp, targets| {
        let near_release =
            (phase == Phase::Grasp && t > grasp_s - FLICKER_BEFORE_S) || (phase == Phase::Stabilise && t < 0.002);
        if near_release {
            targets[ring.clone()].copy_from_slice(&pregrasp[ring.clone()]);
        }
    });
    let ring_touches = |truth: &GroundTruth| truth.contacts[Finger::Ring.index()].in_contact != 0;
    let release = trace.iter().position(|t| t.header.phase() == Some(Phase::Stabilise)).unwrap();
    assert!(!ring_touches(&trace[release]), "the ring finger touched at the release: no flicker provoked");
    let back = trace[release..].iter().position(ring_touches).expect("the ring finger touches again");
    // A single sample at the release would have failed this grasp.
    assert!(trace[release + back..release + back + 500].iter().all(ring_touches), "it holds once back");
    assert_ne!(outcome.failure, Some(Failure::Grasp), "{outcome:?}");
    assert!(outcome.success, "{outcome:?}");
}

/// How long before the release the flickering finger is opened.
const FLICKER_BEFORE_S: f64 = 0.003;

/// Starts `inhand run` and, once the episode runs, sends `signal` to the component `victim`.
fn run_and_signal(victim: &str, signal: libc::c_int, name: &str) -> (std::process::Output, Summary) {
    let out = fresh_dir(name);
    let child = Command::new(binary("inhand"))
        .args(["run", "--out", out.to_str().unwrap(), "--peer-timeout-ms", "1500"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The recorder creates the log when every component is up; then the episode runs for 3 s.
    let log = out.join("episode.log");
    let started = std::time::Instant::now();
    while !log.exists() && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let pid = find_child(child.id(), victim).expect("the victim runs");
    // SAFETY: kill(2) on a process this test's child started.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let output = child.wait_with_output().unwrap();
    let summary = inhand_tests::read_summary(&out);
    std::fs::remove_dir_all(&out).ok();
    (output, summary)
}

/// The pid of the child of `parent` whose command is `name`.
fn find_child(parent: u32, name: &str) -> Option<i32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|entry| {
        let pid: i32 = entry.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(entry.path().join("stat")).ok()?;
        // pid (comm) state ppid …: comm is cut to 15 characters.
        let (comm, rest) = stat.split_once(") ")?;
        let ppid: u32 = rest.split_whitespace().nth(1)?.parse().ok()?;
        (ppid == parent && name.starts_with(comm.split_once('(')?.1)).then_some(pid)
    })
}

#[test]
fn a_stopped_peer_is_a_timeout_and_is_named() {
    let (output, summary) = run_and_signal("inhand-controller", libc::SIGSTOP, "stopped");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("inhand-controller stopped answering"), "{stderr}");
    assert_eq!(summary.outcome.failure, Some(Failure::Timeout), "{summary:?}");
}

#[test]
fn a_killed_peer_is_a_dead_component_and_is_named() {
    let (output, summary) = run_and_signal("inhand-noise", libc::SIGKILL, "killed");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("inhand-noise failed (signal: 9"), "{stderr}");
    assert_eq!(summary.outcome.failure, Some(Failure::ComponentDied), "{summary:?}");
}
