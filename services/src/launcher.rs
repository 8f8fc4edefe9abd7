//! `inhand run`: starts the four component processes of one run, waits for them, and names
//! the one that failed. Inputs are validated before anything starts, so bad input leaves no
//! process and no shared memory behind.

use crate::recorder::summary::Summary;
use inhand_shared::episode::EpisodeArgs;
use inhand_shared::transport::{Component, remove_stale_nodes};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Which simulator takes the simulator's place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Simulator {
    Rapier,
    Pybullet,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LaunchError {
    #[error("{0}")]
    BadInput(String),
    #[error(
        "cannot find {binary} next to inhand in {dir}: build them first: cargo build --release --workspace --bins (or bash scripts/run.sh)"
    )]
    MissingBinary { binary: String, dir: String },
    #[error("--sim pybullet: the PyBullet bridge is not built yet; use --sim rapier")]
    NoPybullet,
    #[error("could not start {binary}: {message}")]
    Spawn { binary: String, message: String },
    #[error("{binary} failed ({status}): {message}")]
    ComponentFailed { binary: String, status: String, message: String },
    #[error("the run did not finish within {0} s")]
    Timeout(f64),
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
    args
}

/// Runs one episode as four processes; returns its summary (with the launcher's wall time).
pub fn launch(launch: &Launch) -> Result<Summary, LaunchError> {
    let episode = launch.episode.resolve().map_err(|e| LaunchError::BadInput(e.to_string()))?;
    if launch.sim == Simulator::Pybullet {
        return Err(LaunchError::NoPybullet);
    }
    let binaries: Vec<(Component, PathBuf)> =
        Component::ALL.iter().map(|&c| binary_path(c.binary()).map(|p| (c, p))).collect::<Result<_, _>>()?;
    std::fs::create_dir_all(&launch.out)
        .map_err(|e| LaunchError::BadInput(format!("--out {}: {e}", launch.out.display())))?;

    let started = Instant::now();
    let args = component_args(launch);
    let (done_tx, done_rx) = mpsc::channel();
    let mut pids = Vec::new();
    for (component, path) in &binaries {
        let mut child = Command::new(path)
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| LaunchError::Spawn { binary: component.binary().into(), message: e.to_string() })?;
        pids.push((*component, child.id()));
        let tx = done_tx.clone();
        let component = *component;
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
    let mut first_failure: Option<LaunchError> = None;
    let mut exited = Vec::new();
    while exited.len() < binaries.len() {
        let left = limit.saturating_sub(started.elapsed());
        let (component, status, stderr) = match done_rx.recv_timeout(left) {
            Ok(report) => report,
            Err(_) => {
                kill_all(&pids, &exited);
                first_failure.get_or_insert(LaunchError::Timeout(limit.as_secs_f64()));
                break;
            }
        };
        exited.push(component);
        for line in stderr.lines().filter(|l| !l.trim().is_empty()) {
            tracing::info!(component = component.binary(), "{line}");
        }
        let ok = status.as_ref().is_ok_and(|s| s.success());
        if !ok && first_failure.is_none() {
            let status = match &status {
                Ok(s) => s.to_string(),
                Err(e) => e.to_string(),
            };
            let message = stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no message").to_string();
            first_failure = Some(LaunchError::ComponentFailed { binary: component.binary().into(), status, message });
            // The others notice the dead peer within their timeout and exit, writing what they have.
            let grace = Duration::from_millis(launch.peer_timeout_ms) + Duration::from_secs(2);
            let deadline = Instant::now() + grace;
            while exited.len() < binaries.len() {
                match done_rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                    Ok((c, _, _)) => exited.push(c),
                    Err(_) => {
                        kill_all(&pids, &exited);
                        break;
                    }
                }
            }
            break;
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(failure) = first_failure {
        let _ = remove_stale_nodes::<iceoryx2::prelude::ipc::Service>();
        return Err(failure);
    }
    let path = launch.out.join("summary.json");
    let mut summary = Summary::read(&path).map_err(|e| LaunchError::Summary(e.to_string()))?;
    summary.wall_s = wall_s;
    summary.write(&path).map_err(|e| LaunchError::Summary(e.to_string()))?;
    Ok(summary)
}

fn kill_all(pids: &[(Component, u32)], exited: &[Component]) {
    for (component, pid) in pids {
        if !exited.contains(component) {
            // SAFETY: kill(2) on a child we spawned and have not reaped.
            unsafe { libc::kill(*pid as libc::pid_t, libc::SIGKILL) };
        }
    }
}
