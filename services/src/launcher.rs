//! `inhand run`: starts the four component processes of one run, waits for them, and names
//! the one that failed. Inputs are validated before anything starts, so bad input leaves no
//! process and no shared memory behind.

use crate::recorder::summary::Summary;
use iceoryx2::prelude::ipc::Service as Ipc;
use inhand_shared::episode::{EpisodeArgs, Fault};
use inhand_shared::transport::{Component, remove_stale_nodes};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Which simulator takes the simulator's place.
pub use inhand_shared::episode::Engine as Simulator;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LaunchError {
    #[error("{0}")]
    BadInput(String),
    #[error(
        "cannot find {binary} next to inhand in {dir}: build them first: cargo build --release --workspace --bins (or bash scripts/run.sh)"
    )]
    MissingBinary { binary: String, dir: String },
    #[error(
        "--sim pybullet: the PyBullet bridge's Python environment is not set up ({python} is missing): set it up with: bash scripts/setup-bridge.sh"
    )]
    NoBridgeEnv { python: String },
    #[error("could not start {binary}: {message}")]
    Spawn { binary: String, message: String },
    #[error("{binary} failed ({status}): {message}")]
    ComponentFailed { binary: String, status: String, message: String },
    #[error("the run did not finish within {0} s")]
    Timeout(f64),
    #[error("{binary} stopped answering: still running, but silent for more than {peer_timeout_ms} ms; killed it")]
    Stalled { binary: String, peer_timeout_ms: u64 },
    #[error("{0}")]
    Summary(String),
}

/// One launched episode.
#[derive(Debug, Clone)]
pub struct Launch {
    pub episode: EpisodeArgs,
    pub sim: Simulator,
    pub out: PathBuf,
    pub run_id: String,
    pub peer_timeout_ms: u64,
    /// Real-time stepping at this many steps per second; `None` is lockstep.
    pub realtime_hz: Option<f64>,
    /// Busy-polling components (`--spin`).
    pub spin: bool,
    /// The control path on one core, the recorder on another (`--pin`).
    pub pin: bool,
    /// Fault injection (`--inject-fault`, every `inject_every` cycles).
    pub inject_fault: Fault,
    pub inject_every: u64,
}

impl Launch {
    /// A lockstep, blocking launch of `episode`.
    pub fn lockstep(episode: EpisodeArgs, out: PathBuf, run_id: String, peer_timeout_ms: u64) -> Self {
        Self {
            episode,
            sim: Simulator::Rapier,
            out,
            run_id,
            peer_timeout_ms,
            realtime_hz: None,
            spin: false,
            pin: false,
            inject_fault: Fault::None,
            inject_every: 100,
        }
    }
}

/// A run id unique on this machine: process id and a clock reading.
pub fn fresh_run_id() -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    format!("r{}x{:x}", std::process::id(), nanos % 0xffff_ffff)
}

fn binary_path(name: &str) -> Result<PathBuf, LaunchError> {
    let exe = std::env::current_exe().map_err(|e| LaunchError::BadInput(e.to_string()))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    // Test binaries live one level below the binaries, in deps/.
    for candidate in [dir.join(name), dir.join("..").join(name)] {
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    Err(LaunchError::MissingBinary { binary: name.to_string(), dir: dir.display().to_string() })
}

/// Arguments every component gets, so that a launch script can pass the very same ones.
pub fn component_args(launch: &Launch) -> Vec<String> {
    let e = &launch.episode;
    let mut args = vec![
        "--run-id".into(),
        launch.run_id.clone(),
        "--out".into(),
        launch.out.display().to_string(),
        "--peer-timeout-ms".into(),
        launch.peer_timeout_ms.to_string(),
        "--object".into(),
        e.object.clone(),
        "--motion".into(),
        e.motion.clone(),
        "--pos-noise".into(),
        e.pos_noise.to_string(),
        "--force-noise".into(),
        e.force_noise.to_string(),
        "--seed".into(),
        e.seed.to_string(),
    ];
    if let Some(config) = &e.config {
        args.extend(["--config".into(), config.display().to_string()]);
    }
    if let Some(rate) = launch.realtime_hz {
        args.extend(["--realtime".into(), "--rate".into(), rate.to_string()]);
    }
    if launch.spin {
        args.push("--spin".into());
    }
    if launch.sim != Simulator::Rapier {
        args.extend(["--sim".into(), launch.sim.name().into()]);
    }
    if launch.inject_fault != Fault::None {
        args.extend(["--inject-fault".into(), launch.inject_fault.name(), "--inject-every".into()]);
        args.push(launch.inject_every.to_string());
    }
    args
}

/// Runs one episode as four processes; returns its summary (with the launcher's wall time).
pub fn launch(launch: &Launch) -> Result<Summary, LaunchError> {
    let episode = launch.episode.resolve().map_err(|e| LaunchError::BadInput(e.to_string()))?;
    if launch.sim == Simulator::Pybullet && launch.realtime_hz.is_some() {
        return Err(LaunchError::BadInput(
            "--realtime: the PyBullet bridge steps in lockstep only (use --sim rapier for real time)".into(),
        ));
    }
    let programs: Vec<Program> = Component::ALL.iter().map(|&c| program(c, launch.sim)).collect::<Result<_, _>>()?;
    let name_of = |component: Component| component.process_name(launch.sim);
    std::fs::create_dir_all(&launch.out)
        .map_err(|e| LaunchError::BadInput(format!("--out {}: {e}", launch.out.display())))?;

    // What killed runs of earlier launches left behind (runs with no live process).
    let _ = remove_stale_nodes::<Ipc>(None);
    let started = Instant::now();
    let args = component_args(launch);
    let (done_tx, done_rx) = mpsc::channel();
    let mut pids = Vec::new();
    for program in &programs {
        let mut command = Command::new(&program.path);
        command.args(&program.args_before).args(&args).args(&program.args_after);
        command.envs(program.env.iter().map(|(k, v)| (k, v)));
        command.stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped());
        crate::placement::place(&mut command, launch, program.component);
        let mut child = command
            .spawn()
            .map_err(|e| LaunchError::Spawn { binary: name_of(program.component).into(), message: e.to_string() })?;
        pids.push((program.component, child.id()));
        let tx = done_tx.clone();
        let component = program.component;
        // One thread per child blocks on its stderr and exit: nothing polls.
        std::thread::spawn(move || {
            let mut stderr = String::new();
            if let Some(mut pipe) = child.stderr.take() {
                let _ = pipe.read_to_string(&mut stderr);
            }
            let status = child.wait();
            let _ = tx.send((component, status, stderr));
        });
    }
    drop(done_tx);

    // A generous bound on the whole run: the simulated time at well under real time, plus start-up.
    let timing = &episode.config.timing;
    let sim_s = timing.grasp_s + timing.stabilise_s + episode.task.manipulate_s(timing);
    let limit = Duration::from_secs_f64(60.0 + 20.0 * sim_s);
    let mut exits: Vec<Exit> = Vec::new();
    let mut deadline = started + limit;
    let mut overran = false;
    while exits.len() < programs.len() {
        match done_rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            Ok((component, status, stderr)) => {
                let name = name_of(component);
                for line in stderr.lines().filter(|l| !l.trim().is_empty()) {
                    tracing::info!(component = name, "{line}");
                }
                let exit = Exit { component, name, status, stderr };
                // After the first failure the others notice the missing peer within their
                // timeout and exit, writing what they have; whoever is left after that is stuck.
                if !exit.ok() && exits.iter().all(Exit::ok) {
                    let grace = Duration::from_millis(launch.peer_timeout_ms) + Duration::from_secs(2);
                    deadline = deadline.min(Instant::now() + grace);
                }
                exits.push(exit);
            }
            Err(_) => {
                overran = exits.iter().all(Exit::ok);
                break;
            }
        }
    }
    let stuck: Vec<Component> =
        programs.iter().map(|p| p.component).filter(|c| !exits.iter().any(|e| e.component == *c)).collect();
    if !stuck.is_empty() {
        kill_all(&pids, &stuck);
        // Reap the killed ones: iceoryx2 counts an unreaped zombie's node as alive.
        while exits.len() < programs.len() {
            let Ok((component, status, stderr)) = done_rx.recv_timeout(Duration::from_secs(5)) else { break };
            exits.push(Exit { component, name: name_of(component), status, stderr });
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let failure = if overran {
        Some(LaunchError::Timeout(limit.as_secs_f64()))
    } else {
        root_cause(&exits, &stuck, launch.sim, launch.peer_timeout_ms)
    };
    if let Some(failure) = failure {
        let _ = remove_stale_nodes::<Ipc>(Some(&launch.run_id));
        // A dead recorder wrote no summary: make it from the log it flushed as it went.
        let summary = launch.out.join("summary.json");
        let log = launch.out.join("episode.log");
        if !summary.exists()
            && log.exists()
            && let Ok(mut s) = crate::recorder::summary_from_log(&log, episode.task)
        {
            s.wall_s = wall_s;
            let _ = s.write(&summary);
        }
        return Err(failure);
    }
    let path = launch.out.join("summary.json");
    let mut summary = Summary::read(&path).map_err(|e| LaunchError::Summary(e.to_string()))?;
    summary.wall_s = wall_s;
    summary.attach_component_counts(&launch.out);
    summary.write(&path).map_err(|e| LaunchError::Summary(e.to_string()))?;
    Ok(summary)
}

/// What runs one component: a binary next to inhand, or the bridge's Python.
struct Program {
    component: Component,
    path: PathBuf,
    args_before: Vec<String>,
    args_after: Vec<String>,
    env: Vec<(String, String)>,
}

/// The bridge's package and Python, or the error naming the command that sets them up.
pub fn require_bridge() -> Result<crate::bridge::Bridge, LaunchError> {
    let bridge = crate::bridge::locate();
    if bridge.python.is_file() {
        Ok(bridge)
    } else {
        Err(LaunchError::NoBridgeEnv { python: bridge.python.display().to_string() })
    }
}

fn program(component: Component, sim: Simulator) -> Result<Program, LaunchError> {
    if component == Component::Simulator && sim == Simulator::Pybullet {
        let bridge = require_bridge()?;
        return Ok(Program {
            component,
            path: bridge.python,
            args_before: vec!["-m".into(), "bridge_pybullet".into()],
            // The bridge asks this very inhand for the layouts and the episode's setup.
            args_after: vec!["--inhand".into(), binary_path("inhand")?.display().to_string()],
            env: vec![("PYTHONPATH".into(), bridge.package_dir.display().to_string())],
        });
    }
    Ok(Program {
        component,
        path: binary_path(component.binary())?,
        args_before: Vec::new(),
        args_after: Vec::new(),
        env: Vec::new(),
    })
}

/// How one component process ended.
struct Exit {
    component: Component,
    /// The process's name in messages.
    name: &'static str,
    status: std::io::Result<std::process::ExitStatus>,
    stderr: String,
}

impl Exit {
    fn ok(&self) -> bool {
        self.status.as_ref().is_ok_and(|s| s.success())
    }

    fn killed_by(&self) -> Option<i32> {
        use std::os::unix::process::ExitStatusExt;
        self.status.as_ref().ok().and_then(|s| s.signal())
    }

    /// Whether its last words only say that a peer went missing.
    fn blames_a_peer(&self) -> bool {
        let last = self.stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
        ["stopped answering", "died", "not up after", "incomplete after"].iter().any(|p| last.contains(p))
    }

    fn failed(&self) -> LaunchError {
        let status = match &self.status {
            Ok(s) => s.to_string(),
            Err(e) => e.to_string(),
        };
        let last_words = if self.killed_by().is_some() { "it died without a word" } else { "no message" };
        let message = self.stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or(last_words).to_string();
        LaunchError::ComponentFailed { binary: self.name.into(), status, message }
    }
}

/// The failure to report: a component that died of a signal we did not send, else one that
/// failed of its own accord (bad frames, a mismatched peer…), else one that was still running
/// but silent when the others had given up, else the first that failed. Errors that only
/// report a missing peer ("stopped answering", "died", "not up") are consequences.
fn root_cause(exits: &[Exit], stuck: &[Component], sim: Simulator, peer_timeout_ms: u64) -> Option<LaunchError> {
    if let Some(dead) = exits.iter().find(|e| !stuck.contains(&e.component) && e.killed_by().is_some()) {
        return Some(dead.failed());
    }
    if let Some(own) = exits.iter().find(|e| !e.ok() && !stuck.contains(&e.component) && !e.blames_a_peer()) {
        return Some(own.failed());
    }
    if let Some(component) = stuck.first() {
        return Some(LaunchError::Stalled { binary: component.process_name(sim).into(), peer_timeout_ms });
    }
    exits.iter().find(|e| !e.ok()).map(Exit::failed)
}

fn kill_all(pids: &[(Component, u32)], which: &[Component]) {
    for (component, pid) in pids {
        if which.contains(component) {
            // SAFETY: kill(2) on a child we spawned and have not reaped.
            unsafe { libc::kill(*pid as libc::pid_t, libc::SIGKILL) };
        }
    }
}
