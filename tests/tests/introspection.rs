//! A user's own tools on a run's streams (`iox2 service subscribe`, a recorder of their own):
//! an extra subscriber on every stream, reading as iceoryx2's CLI does (every millisecond) or
//! never reading at all, neither blocks a lockstep episode nor changes it.

use inhand_tests::{Summary, binary, comparable, fresh_dir, inhand_run, run_id, summary_of};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

/// The episode's outcome and its true object trajectory, bit for bit.
fn episode(out: &std::path::Path, summary: Summary) -> (Summary, Vec<[u64; 7]>) {
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    let poses = log
        .records
        .iter()
        .map(|r| {
            let p = r.truth.object_pose_world;
            let v = [p.position_m.as_slice(), p.orientation_xyzw.as_slice()].concat();
            std::array::from_fn(|k| v[k].to_bits())
        })
        .collect();
    (comparable(summary), poses)
}

#[test]
fn an_extra_subscriber_on_every_stream_neither_blocks_nor_changes_a_lockstep_episode() {
    let args = ["--object", "box", "--motion", "rotate-y", "--pos-noise", "0.002", "--force-noise", "0.1"];
    let out = fresh_dir("alone");
    let alone = episode(&out, summary_of(&inhand_run(&args, &out)));

    for mode in ["read", "idle"] {
        let id = run_id(mode);
        let mut spy = Command::new(binary("eavesdropper"))
            .args([id.as_str(), mode])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let out = fresh_dir(mode);
        let run = std::thread::scope(|s| {
            let run = s.spawn(|| inhand_run(&[&args[..], &["--run-id", &id]].concat(), &out));
            let mut lines = BufReader::new(spy.stdout.take().unwrap()).lines();
            assert_eq!(lines.next().unwrap().unwrap(), "subscribed", "{mode}: on every stream");
            let run = run.join().unwrap();
            drop(spy.stdin.take()); // the idle one waits for this
            let counts: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
            (run, counts)
        });
        assert!(spy.wait().unwrap().success());
        let (output, counts) = run;
        let watched = episode(&out, summary_of(&output));
        assert_eq!(watched.0, alone.0, "{mode}: the same summary");
        assert!(watched.1 == alone.1, "{mode}: the same trajectory, to the bit");
        if mode == "read" {
            // Polling every millisecond, it sees most of the 3001 states (the run does not wait).
            let states = counts["sim_state"].as_u64().unwrap();
            assert!(states > 100 && states <= 3001, "{counts}");
            assert!(counts["command"].as_u64().unwrap() > 100, "{counts}");
        }
    }
}
