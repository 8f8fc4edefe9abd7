//! Whole episodes across real processes (`inhand run` starts simulator, noise injector,
//! controller and recorder): the paper's tasks succeed within its tracking bound on the three
//! presets and on objects from files, with and without noise, with the same blind controller;
//! the process-per-component loop and the in-process `local` loop give the same episode.

use inhand_tests::{Summary, assert_pictures_of, assert_provenance, comparable, fresh_dir, inhand_run, summary_of};

fn assert_succeeds(args: &[&str]) -> Summary {
    let out = fresh_dir("episode");
    let summary = summary_of(&inhand_run(args, &out));
    let outcome = &summary.outcome;
    assert!(outcome.success && outcome.max_tracking_error_ratio < 0.2, "{args:?}: {summary:?}");
    // The log holds every cycle and the plot exists.
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    assert!(!log.truncated);
    assert_eq!(log.records.len() as u64, summary.outcome.cycles + 1);
    assert!(std::fs::metadata(out.join("trajectory.svg")).unwrap().len() > 1000);
    assert!(std::fs::metadata(out.join("margins.svg")).unwrap().len() > 1000);
    // Every joint's margins, each share a share and each margin what the log's angles say.
    assert_eq!(summary.joint_margins.len(), inhand_frames::JOINTS, "{:?}", summary.joint_margins);
    let limits = inhand_model::hand::HandModel::shadow().joint_limits();
    for (j, name) in inhand_model::hand::JOINT_NAMES.iter().enumerate() {
        let margin = summary.joint_margins[*name];
        assert!((0.0..=1.0).contains(&margin.share_within_0_02_rad), "{name}: {margin:?}");
        let (lo, hi) = limits[j];
        let logged = log
            .records
            .iter()
            .filter(|r| r.command.is_some())
            .map(|r| (r.state.joint_angles_rad[j] - lo).min(hi - r.state.joint_angles_rad[j]))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(margin.min_margin_rad, logged, "{name}");
    }
    std::fs::remove_dir_all(out).unwrap();
    summary
}

#[test]
fn the_cylinder_translates_within_the_papers_bound() {
    assert_succeeds(&["--object", "cylinder", "--motion", "translate-y"]);
}

#[test]
fn a_run_names_the_build_and_the_library_it_came_from() {
    let out = fresh_dir("provenance");
    let summary = summary_of(&inhand_run(&[], &out));
    assert_provenance(&summary, &out, "rapier3d");
    assert_eq!(summary.provenance.versions.engine.unwrap().version, inhand_runtime::provenance::RAPIER3D_VERSION);
}

#[test]
fn a_rapier_episode_exports_as_a_video_and_stills() {
    let out = fresh_dir("pictures");
    let summary = summary_of(&inhand_run(&["--object", "box", "--motion", "rotate-y"], &out));
    assert!(summary.outcome.success, "{summary:?}");
    assert_pictures_of(&out);
}

#[test]
fn presets_succeed_with_the_papers_noise() {
    assert_succeeds(&["--object", "sphere", "--motion", "translate-y", "--pos-noise", "0.005", "--force-noise", "0.3"]);
    assert_succeeds(&["--object", "box", "--motion", "rotate-y", "--pos-noise", "0.005", "--force-noise", "0.3"]);
}

#[test]
fn objects_from_files_run_with_the_same_controller() {
    // The repository's own object files, beside this crate.
    let objects = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("shared").join("objects");
    let heavy = objects.join("cylinder-heavy.toml").display().to_string();
    let capsule = objects.join("capsule.toml").display().to_string();
    let a = assert_succeeds(&["--object", &heavy, "--motion", "translate-y"]);
    let b = assert_succeeds(&["--object", &capsule, "--motion", "translate-y"]);
    assert_succeeds(&["--object", &capsule, "--motion", "rotate-y", "--pos-noise", "0.005", "--force-noise", "0.3"]);
    // Each ran the object of its file (its physics differs: so do the trajectories).
    assert_eq!((a.object, b.object), (heavy, capsule));
    assert_ne!(a.outcome.rms_tracking_error_ratio, b.outcome.rms_tracking_error_ratio);
}

#[test]
fn processes_and_threads_give_the_same_episode() {
    use inhand_runtime::{EpisodeArgs, RunOptions};
    let args =
        EpisodeArgs { object: "box".into(), pos_noise: 0.002, force_noise: 0.1, seed: 5, ..EpisodeArgs::default() };
    let out = fresh_dir("local");
    let run = RunOptions::lockstep(args, inhand_tests::run_id("local"), out.to_path_buf()).resolve().unwrap();
    let local = inhand_launcher::local_run::run_local(&run).unwrap();
    let local = comparable(local);

    let out2 = fresh_dir("ipc");
    let ipc = summary_of(&inhand_run(
        &["--object", "box", "--motion", "translate-y", "--pos-noise", "0.002", "--force-noise", "0.1", "--seed", "5"],
        &out2,
    ));
    assert_eq!(local, comparable(ipc));
    std::fs::remove_dir_all(out).unwrap();
    std::fs::remove_dir_all(out2).unwrap();
}
