//! `inhand replay RUN_DIR`: deterministic re-execution of a recorded episode.
//!
//! `--controller` feeds the recorded sensed states, in order, to today's controller in this
//! process and compares its commands with the recorded ones, bit for bit: the regression check
//! for a controller change. `--open-loop` runs the episode's simulator again from the recorded
//! commands (the controller process plays them) and compares the object's trajectory with the
//! recorded one.

use inhand_controller_process::ControllerStage;
use inhand_frames::{FINGERS, JointCommand, Phase};
use inhand_launcher::bad_input::BadInput;
use inhand_launcher::launcher::LaunchError;
use inhand_model::config::InhandConfig;
use inhand_model::hand::HandModel;
use inhand_recorder::{LogContents, LogHeader, Summary, overlay_svg, read_log};
use inhand_runtime::provenance::Provenance;
use inhand_runtime::run::FaultPlan;
use inhand_runtime::{Engine, EpisodeArgs, RunOptions, Settings};
use plotters::style::{BLUE, GREEN, MAGENTA, RED};
use serde::Serialize;
use std::path::{Path, PathBuf};

use inhand_model::hand::FINGER_NAMES;

/// The first cycle whose replayed command is not bit-identical to the recorded one.
#[derive(Debug, Clone, Serialize)]
pub struct FirstDifference {
    pub seq: u64,
    pub sim_time_s: f64,
    pub phase: String,
    /// Which parts differ: targets, reference, planned forces, flags.
    pub fields: Vec<String>,
}

/// `inhand replay --controller`: the replayed commands against the recorded ones.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerReplay {
    pub log: String,
    /// The config file set over the recorded configuration, if any.
    pub config: Option<String>,
    pub commands: usize,
    pub identical: usize,
    pub bit_exact: bool,
    pub first_difference: Option<FirstDifference>,
    /// Per finger (thumb, first, middle, ring): the largest difference of a joint target
    /// (rad) and of the planned force (N) over the episode.
    pub max_target_difference_rad: [f64; FINGERS],
    pub max_planned_force_difference_n: [f64; FINGERS],
}

/// `inhand replay --open-loop`: the replayed object trajectory against the recorded one.
#[derive(Debug, Clone, Serialize)]
pub struct OpenLoopReplay {
    pub log: String,
    pub sim: String,
    pub recorded_sim: String,
    pub out: String,
    pub cycles: usize,
    /// Cycles whose object pose is bit-identical to the recording's.
    pub identical_poses: usize,
    pub bit_exact: bool,
    pub first_difference_seq: Option<u64>,
    pub max_position_difference_m: f64,
    pub max_angle_difference_rad: f64,
    /// The largest difference over the motion's scale (position for translations and the
    /// figure eight, angle for the rotation), as crossval reports engines' differences.
    pub max_difference_of_scale: f64,
    pub success: bool,
    pub recorded_success: bool,
    /// The recorded engine, in lockstep: the replay is expected to be bit-exact.
    pub expected_bit_exact: bool,
}

fn read(run_dir: &Path) -> Result<(PathBuf, LogContents), BadInput> {
    let log = inhand_runtime::log::log_path(run_dir);
    let contents = read_log(&log).map_err(BadInput::cause)?;
    if contents.records.iter().all(|r| r.command.is_none()) {
        return Err(BadInput::rule(format!("{}: the log holds no command", log.display())));
    }
    let header = &contents.header;
    let differences = Provenance::of_build(&header.episode.config).build_differences(&header.provenance);
    if !differences.is_empty() {
        eprintln!(
            "inhand replay: this build is not the recording's: {}; the replay need not match it bit for bit",
            differences.join(", ")
        );
    }
    Ok((log, contents))
}

/// The recorded configuration, with `config`'s keys set over it.
pub(crate) fn configuration(header: &LogHeader, config: Option<&Path>) -> Result<InhandConfig, BadInput> {
    let recorded = header.episode.config.clone();
    let Some(file) = config else { return Ok(recorded) };
    let text = std::fs::read_to_string(file).map_err(|e| BadInput::input(format!("config {}", file.display()), e))?;
    InhandConfig::from_toml_str_over_config(&recorded, &text, &file.display().to_string()).map_err(BadInput::cause)
}

/// Whether two commands are the same, bit for bit.
pub(crate) fn same_command(a: &JointCommand, b: &JointCommand) -> bool {
    differing_fields(a, b).is_empty()
}

/// Which parts of two commands differ, bit for bit.
fn differing_fields(a: &JointCommand, b: &JointCommand) -> Vec<String> {
    let same = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
    let (ra, rb) = (&a.reference_pose_palm, &b.reference_pose_palm);
    [
        (!same(&a.target_joint_angles_rad, &b.target_joint_angles_rad), "joint targets"),
        (!(same(&ra.position_m, &rb.position_m) && same(&ra.orientation_xyzw, &rb.orientation_xyzw)), "reference pose"),
        (!same(&a.planned_force_n, &b.planned_force_n), "planned forces"),
        (a.header.flags != b.header.flags, "flags"),
    ]
    .into_iter()
    .filter(|(differs, _)| *differs)
    .map(|(_, name)| name.to_string())
    .collect()
}

/// Replays the log's sensed states through the controller; writes the comparison's plot to
/// `plot` when the commands differ.
pub fn controller(run_dir: &Path, config: Option<&Path>, plot: &Path) -> Result<ControllerReplay, BadInput> {
    let (log, contents) = read(run_dir)?;
    let header = &contents.header;
    let config_values = configuration(header, config)?;
    let task = header.episode.task;
    let faults = FaultPlan { fault: header.options.inject_fault, every: header.options.inject_every.max(1) };
    let mut stage = ControllerStage::for_episode(&config_values, task, faults);
    let hand = HandModel::shadow();
    let mut result = ControllerReplay {
        log: log.display().to_string(),
        config: config.map(|c| c.display().to_string()),
        commands: 0,
        identical: 0,
        bit_exact: true,
        first_difference: None,
        max_target_difference_rad: [0.0; FINGERS],
        max_planned_force_difference_n: [0.0; FINGERS],
    };
    let mut lines: [Vec<(f64, f64)>; FINGERS] = Default::default();
    for record in &contents.records {
        let Some(recorded) = &record.command else { continue };
        let Some((replayed, _)) = stage.answer(&record.sensed) else { break };
        result.commands += 1;
        let fields = differing_fields(recorded, &replayed);
        let t = record.sensed.header.sim_time_ns as f64 * 1e-9;
        for (i, chain) in hand.chains.iter().enumerate() {
            let joints = chain.joints.iter().map(|j| j.index);
            let target = joints
                .map(|k| (recorded.target_joint_angles_rad[k] - replayed.target_joint_angles_rad[k]).abs())
                .fold(0.0, f64::max);
            let force = (recorded.planned_force_n[i] - replayed.planned_force_n[i]).abs();
            result.max_target_difference_rad[i] = result.max_target_difference_rad[i].max(target);
            result.max_planned_force_difference_n[i] = result.max_planned_force_difference_n[i].max(force);
            lines[i].push((t, target));
        }
        if fields.is_empty() {
            result.identical += 1;
        } else if result.first_difference.is_none() {
            let phase = record.sensed.header.phase().map_or("unknown", Phase::name).to_string();
            result.first_difference = Some(FirstDifference { seq: recorded.header.seq, sim_time_s: t, phase, fields });
        }
    }
    result.bit_exact = result.identical == result.commands;
    if result.bit_exact {
        // A plot left by an earlier replay that differed no longer says anything.
        let _ = std::fs::remove_file(plot);
    } else {
        let colours = [RED, BLUE, GREEN, MAGENTA];
        let series: Vec<_> =
            (0..FINGERS).map(|i| (FINGER_NAMES[i].to_string(), std::mem::take(&mut lines[i]), colours[i])).collect();
        let title = format!("replay of {}: replayed − recorded joint targets", header.object);
        overlay_svg(plot, &title, "simulated time (s)", "largest |difference| of a joint target (rad)", &series)
            .map_err(|e| BadInput::input(format!("{}", plot.display()), e))?;
    }
    Ok(result)
}

/// The run options that run the recorded episode again on `sim`, its controller playing the
/// recorded commands. The configuration and the object are written into `out` as the files
/// the log's header holds.
pub fn open_loop_options(log: &Path, header: &LogHeader, sim: Engine, out: &Path) -> Result<RunOptions, BadInput> {
    let io = |file: &Path, e: std::io::Error| BadInput::input(format!("{}", file.display()), e);
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    // The files the options named may be gone or elsewhere: the resolved episode's own.
    let recorded = &header.episode;
    let (config, object) = (out.join("config.toml"), out.join("object.toml"));
    std::fs::write(&config, recorded.config.to_toml()).map_err(|e| io(&config, e))?;
    std::fs::write(&object, recorded.object.to_toml()).map_err(|e| io(&object, e))?;
    let episode = EpisodeArgs {
        object: object.display().to_string(),
        motion: recorded.task.name().to_string(),
        pos_noise: recorded.pos_noise_m,
        force_noise: recorded.force_noise_n,
        seed: recorded.seed,
        settings: Settings { config: Some(config), gravity: recorded.gravity, ..Settings::default() },
    };
    let log = std::path::absolute(log).map_err(|e| io(log, e))?;
    Ok(RunOptions { episode, sim, out: Some(out.to_path_buf()), play_commands: Some(log), ..RunOptions::default() })
}

/// Runs the recorded commands open loop on `sim` (default: the recorded engine) and compares
/// the object's trajectory, cycle by cycle, with the recorded one.
pub fn open_loop(run_dir: &Path, sim: Option<Engine>, out: Option<&Path>) -> anyhow::Result<OpenLoopReplay> {
    let (log, recorded) = read(run_dir)?;
    let header = &recorded.header;
    let recorded_sim = header.options.sim;
    let sim = sim.unwrap_or(recorded_sim);
    let task = header.episode.task;
    if header.options.realtime {
        eprintln!("inhand replay: the log is of a --realtime run; the replay steps in lockstep and need not match it");
    }
    let out = out.map_or_else(|| log.with_file_name("replay-open-loop"), Path::to_path_buf);
    let options = open_loop_options(&log, header, sim, &out)?;
    let run = options.resolve().map_err(BadInput::cause)?;
    let summary = inhand_launcher::launcher::launch_run(&run)
        .map_err(|e: LaunchError| anyhow::anyhow!("the replay's run: {e}"))?;
    let replayed = read_log(&out.join("episode.log"))?;
    let recorded_success = Summary::read(&log.with_file_name("summary.json")).is_ok_and(|s| s.outcome.success);
    let mut result = OpenLoopReplay {
        log: log.display().to_string(),
        sim: sim.name().to_string(),
        recorded_sim: recorded_sim.name().to_string(),
        out: out.display().to_string(),
        cycles: 0,
        identical_poses: 0,
        bit_exact: false,
        first_difference_seq: None,
        max_position_difference_m: 0.0,
        max_angle_difference_rad: 0.0,
        max_difference_of_scale: 0.0,
        success: summary.outcome.success,
        recorded_success,
        expected_bit_exact: sim == recorded_sim && !header.options.realtime,
    };
    for (a, b) in recorded.records.iter().zip(&replayed.records) {
        result.cycles += 1;
        let (pa, pb) = (&a.truth.object_pose_world, &b.truth.object_pose_world);
        let bits = |p: &inhand_frames::Pose| {
            p.position_m.iter().chain(&p.orientation_xyzw).map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        if bits(pa) == bits(pb) && a.truth.header.seq == b.truth.header.seq {
            result.identical_poses += 1;
            continue;
        }
        result.first_difference_seq.get_or_insert(a.truth.header.seq);
        // Only once the object is free do differences say anything about the physics.
        if a.truth.header.phase() == Some(Phase::Grasp) {
            continue;
        }
        let (ia, ib) = (pa.to_isometry(), pb.to_isometry());
        result.max_position_difference_m =
            result.max_position_difference_m.max((ia.translation.vector - ib.translation.vector).norm());
        result.max_angle_difference_rad = result.max_angle_difference_rad.max(ia.rotation.angle_to(&ib.rotation));
    }
    let scale_difference =
        if task.is_rotation() { result.max_angle_difference_rad } else { result.max_position_difference_m };
    result.max_difference_of_scale = scale_difference / task.scale();
    result.bit_exact = result.identical_poses == result.cycles && recorded.records.len() == replayed.records.len();
    Ok(result)
}

/// The controller replay as the terminal shows it.
pub fn controller_table(r: &ControllerReplay) -> String {
    let mut text =
        format!("replay --controller of {}: {} of {} commands bit-identical", r.log, r.identical, r.commands);
    if let Some(first) = &r.first_difference {
        text += &format!(
            "\nfirst difference at cycle {} ({} s, {}): {}",
            first.seq,
            first.sim_time_s,
            first.phase,
            first.fields.join(", ")
        );
        text += "\nlargest difference per finger: joint target (rad), planned force (N)";
        for i in 0..FINGERS {
            text += &format!(
                "\n  {:<7} {:>10.3e} {:>10.3e}",
                FINGER_NAMES[i], r.max_target_difference_rad[i], r.max_planned_force_difference_n[i]
            );
        }
    }
    text
}

/// The open-loop replay as the terminal shows it.
pub fn open_loop_table(r: &OpenLoopReplay) -> String {
    let exact = if r.bit_exact { "bit-exact" } else { "not bit-exact" };
    let first = r.first_difference_seq.map_or(String::new(), |s| format!(", first difference at cycle {s}"));
    format!(
        "replay --open-loop of {} (recorded on {}) on {}: {} of {} object poses identical, {exact}{first}\n\
         largest difference: {:.3e} m, {:.3e} rad ({:.2} % of the motion's scale); success {} (recorded {}) -> {}",
        r.log,
        r.recorded_sim,
        r.sim,
        r.identical_poses,
        r.cycles,
        r.max_position_difference_m,
        r.max_angle_difference_rad,
        100.0 * r.max_difference_of_scale,
        r.success,
        r.recorded_success,
        r.out
    )
}
