//! `inhand bench objects` (in [`objects`]): success over randomised objects.
//!
//! `inhand bench latency`: what the process-per-component loop costs, beside what the transport
//! itself costs, measured in one run on one machine.
//!
//! The loop is a real `inhand run` (the same four binaries, lockstep) moving the cylinder
//! through a figure eight for `--cycles` steps. Every frame header carries CLOCK_MONOTONIC stamps, shared by all
//! processes: when its sender took in the frame it answers (`recv_time_ns`) and when it sent
//! it (`send_time_ns`). From the log, per cycle `k`:
//!
//! - `sim_to_noise` = sensed(k).recv − state(k).send (one way, wake-up included)
//! - `noise_to_controller` = command(k).recv − sensed(k).send
//! - `controller_to_sim` = state(k+1).recv − command(k).send
//! - `controller_step` = command(k).send − command(k).recv (planners, eq. 6, IK)
//! - `sim_step` = state(k+1).send − state(k+1).recv (physics, sensing; and the wait for the
//!   recorder's acknowledgement, should it trail)
//! - `cycle` = state(k+1).send − state(k).send
//!
//! The baselines, in the same run: a raw iceoryx2 ping-pong and a Unix-socket + bincode
//! ping-pong, with the same frame sizes and waiting strategy (see [`pingpong`]).

pub mod episode;
pub mod pingpong;
pub mod plot;

use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_recorder::Percentiles;
use inhand_recorder::read_log;
use inhand_runtime::Placement;
use inhand_runtime::RunOptions;
use inhand_runtime::run::fresh_run_id;
use inhand_runtime::service::Events;
use inhand_runtime::{Component, EpisodeArgs};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::{Command, Stdio};

/// The first cycles are left out: processes are still faulting in their pages.
const SKIP_CYCLES: usize = 10;
/// The default timing's grasp, stabilise and hold phases around the figure eight, seconds.
const EPISODE_BESIDES_MOTION_S: f64 = 1.5;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Hops {
    pub sim_to_noise: Percentiles,
    pub noise_to_controller: Percentiles,
    pub controller_to_sim: Percentiles,
}

/// What `--json` prints.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LatencyReport {
    pub spin: bool,
    /// Whether the loop ran pinned (any placement but `free`).
    pub pin: bool,
    pub placement: Placement,
    pub events: Events,
    pub hops: Hops,
    pub cycle: Percentiles,
    pub sim_step: Percentiles,
    pub controller_step: Percentiles,
    pub baseline_iceoryx2_rtt: Percentiles,
    pub baseline_uds_rtt: Percentiles,
    /// Each hop's p50 and p99 over half the raw iceoryx2 round trip's (the target: ≤ 1.5).
    pub hop_ratio_p50: f64,
    pub hop_ratio_p99: f64,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    #[error(transparent)]
    Launch(#[from] LaunchError),
    #[error(transparent)]
    PingPong(#[from] pingpong::PingPongError),
    #[error("bench: {0}")]
    Other(String),
}

/// The samples of one loop run, nanoseconds.
#[derive(Debug, Default)]
pub struct LoopSamples {
    pub sim_to_noise: Vec<u64>,
    pub noise_to_controller: Vec<u64>,
    pub controller_to_sim: Vec<u64>,
    pub controller_step: Vec<u64>,
    pub sim_step: Vec<u64>,
    pub cycle: Vec<u64>,
}

/// Reads the hop latencies out of an episode log.
pub fn loop_samples(log: &Path) -> Result<LoopSamples, BenchError> {
    let log = read_log(log).map_err(|e| BenchError::Other(e.to_string()))?;
    let mut samples = LoopSamples::default();
    let gap = |later: u64, earlier: u64| (later > 0 && earlier > 0 && later >= earlier).then(|| later - earlier);
    for pair in log.records.windows(2).skip(SKIP_CYCLES) {
        let (now, next) = (&pair[0], &pair[1]);
        let Some(command) = &now.command else { continue };
        let (state, sensed, next_state) = (&now.state.header, &now.sensed.header, &next.state.header);
        let hops = [
            (&mut samples.sim_to_noise, gap(sensed.recv_time_ns, state.send_time_ns)),
            (&mut samples.noise_to_controller, gap(command.header.recv_time_ns, sensed.send_time_ns)),
            (&mut samples.controller_to_sim, gap(next_state.recv_time_ns, command.header.send_time_ns)),
            (&mut samples.controller_step, gap(command.header.send_time_ns, command.header.recv_time_ns)),
            (&mut samples.sim_step, gap(next_state.send_time_ns, next_state.recv_time_ns)),
            (&mut samples.cycle, gap(next_state.send_time_ns, state.send_time_ns)),
        ];
        for (series, value) in hops {
            series.extend(value);
        }
    }
    Ok(samples)
}

/// Starts `inhand bench-peer` (this very binary) for a baseline.
fn spawn_peer(args: &[&str], spin: bool) -> Result<std::process::Child, BenchError> {
    // A peer started by a pinned thread inherits its core.
    let exe = std::env::current_exe().map_err(|e| BenchError::Other(e.to_string()))?;
    let mut command = Command::new(exe);
    command.arg("bench-peer").args(args).stdin(Stdio::null()).stdout(Stdio::null());
    if spin {
        command.arg("--spin");
    }
    command.spawn().map_err(|e| BenchError::Other(format!("cannot start the ping-pong peer: {e}")))
}

fn wait_peer(mut child: std::process::Child) -> Result<(), BenchError> {
    let status = child.wait().map_err(|e| BenchError::Other(e.to_string()))?;
    if status.success() { Ok(()) } else { Err(BenchError::Other(format!("the ping-pong peer failed ({status})"))) }
}

/// Runs the loop and both baselines; writes the loop's run, `latency.json` and `latency.svg`
/// into `out`.
pub fn latency(
    cycles: usize,
    spin: bool,
    placement: Placement,
    events: Events,
    out: &Path,
) -> Result<LatencyReport, BenchError> {
    let pin = placement != Placement::Free;
    std::fs::create_dir_all(out).map_err(|e| BenchError::Other(format!("{}: {e}", out.display())))?;
    // The loop: the cylinder's figure eight, slowed to last `cycles` steps, so the physics
    // stays busy (a hand holding still lets rapier put the bodies to sleep).
    let config = out.join("bench-config.toml");
    let eight_s = cycles as f64 * 0.001 - EPISODE_BESIDES_MOTION_S;
    std::fs::write(&config, format!("[timing]\nfigure_eight_s = {eight_s}\n"))
        .map_err(|e| BenchError::Other(format!("{}: {e}", config.display())))?;
    let episode = EpisodeArgs {
        object: "cylinder".into(),
        motion: "figure-eight".into(),
        pos_noise: 0.0,
        force_noise: 0.0,
        seed: 1,
        settings: inhand_runtime::Settings { config: Some(config), ..Default::default() },
    };
    let run_dir = out.join("loop");
    let launch = RunOptions {
        spin,
        placement: Some(placement),
        events: Some(events),
        ..batch_run(episode, run_dir.clone(), fresh_run_id())
    };
    inhand_launcher::launcher::launch(&launch)?;
    let mut samples = loop_samples(&run_dir.join("episode.log"))?;

    // The baselines, one after the other, with nothing else running; pinned, both ends
    // share the control path's core.
    let cores = inhand_launcher::placement::Cores::take(placement);
    if let Some(core) = inhand_launcher::placement::core_of(placement, false, cores.as_ref(), Component::Simulator) {
        inhand_launcher::placement::pin(0, core).map_err(|e| BenchError::Other(e.to_string()))?;
    }
    let name = format!("{}pp", fresh_run_id());
    let peer = spawn_peer(&["--transport", "iceoryx2", "--name", &name, "--events", events.name()], spin)?;
    let mut iceoryx2_rtt =
        inhand_runtime::with_service!(events, S => pingpong::iceoryx2_ping::<S>(&name, cycles, spin))?;
    wait_peer(peer)?;
    let socket = std::env::temp_dir().join(format!("inhand-bench-{name}.sock"));
    let listener = pingpong::uds_listen(&socket)?;
    let peer = spawn_peer(&["--transport", "uds", "--name", &socket.display().to_string()], spin)?;
    let uds = pingpong::uds_ping(&listener, &socket, cycles, spin);
    let _ = std::fs::remove_file(&socket);
    let mut uds_rtt = uds?;
    wait_peer(peer)?;

    let hops = Hops {
        sim_to_noise: Percentiles::of_ns(&mut samples.sim_to_noise),
        noise_to_controller: Percentiles::of_ns(&mut samples.noise_to_controller),
        controller_to_sim: Percentiles::of_ns(&mut samples.controller_to_sim),
    };
    let baseline_iceoryx2_rtt = Percentiles::of_ns(&mut iceoryx2_rtt);
    let all = [&hops.sim_to_noise, &hops.noise_to_controller, &hops.controller_to_sim];
    let worst = |f: fn(&Percentiles) -> f64| all.iter().map(|p| f(p)).fold(0.0, f64::max);
    let report = LatencyReport {
        spin,
        pin,
        placement,
        events,
        hop_ratio_p50: worst(|p| p.p50_us) / (baseline_iceoryx2_rtt.p50_us / 2.0),
        hop_ratio_p99: worst(|p| p.p99_us) / (baseline_iceoryx2_rtt.p99_us / 2.0),
        hops,
        cycle: Percentiles::of_ns(&mut samples.cycle),
        sim_step: Percentiles::of_ns(&mut samples.sim_step),
        controller_step: Percentiles::of_ns(&mut samples.controller_step),
        baseline_iceoryx2_rtt,
        baseline_uds_rtt: Percentiles::of_ns(&mut uds_rtt),
    };
    let json = out.join("latency.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report).expect("serialises") + "\n")
        .map_err(|e| BenchError::Other(format!("{}: {e}", json.display())))?;
    let svg = out.join("latency.svg");
    plot::histogram(&svg, &samples, &iceoryx2_rtt, &uds_rtt, spin)
        .map_err(|e| BenchError::Other(format!("{}: {e}", svg.display())))?;
    Ok(report)
}

/// The table `inhand bench latency` prints.
pub fn table(report: &LatencyReport) -> String {
    let mut rows = vec![format!(
        "{:<34} {:>9} {:>9} {:>9} {:>10} {:>7}",
        format!(
            "µs ({}, placement {}, {} events)",
            if report.spin { "busy-polling" } else { "blocking waits" },
            report.placement.name(),
            report.events.name()
        ),
        "p50",
        "p90",
        "p99",
        "max",
        "n"
    )];
    let line = |name: &str, p: &Percentiles| {
        format!("{name:<34} {:>9.1} {:>9.1} {:>9.1} {:>10.1} {:>7}", p.p50_us, p.p90_us, p.p99_us, p.max_us, p.n)
    };
    rows.push(line("hop sim → noise", &report.hops.sim_to_noise));
    rows.push(line("hop noise → controller", &report.hops.noise_to_controller));
    rows.push(line("hop controller → sim", &report.hops.controller_to_sim));
    rows.push(line("controller step", &report.controller_step));
    rows.push(line("simulator step", &report.sim_step));
    rows.push(line("whole cycle", &report.cycle));
    rows.push(line("baseline iceoryx2 round trip", &report.baseline_iceoryx2_rtt));
    rows.push(line("baseline unix socket + bincode rtt", &report.baseline_uds_rtt));
    rows.push(format!(
        "slowest hop / half the iceoryx2 round trip: p50 {:.2}, p99 {:.2} (target ≤ 1.5)",
        report.hop_ratio_p50, report.hop_ratio_p99
    ));
    rows.join("\n")
}
