//! `inhand run`: starts the four component processes of one run with the run's arguments,
//! waits for them, and names the one whose failure explains the run's (from exit statuses,
//! see [`crate::root_cause`]). Inputs are validated before anything starts, so bad input
//! leaves no process and no shared memory behind.

use crate::bad_input::BadInput;
use crate::root_cause::{Cause, Ending, root_cause};
use inhand_recorder::Summary;
use inhand_runtime::exit::ExitKind;
use inhand_runtime::transport::remove_stale_nodes;
use inhand_runtime::{Component, ControllerChoice, Engine, EpisodeArgs, Run, RunOptions};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LaunchError {
    #[error(transparent)]
    BadInput(#[from] BadInput),
    #[error(
        "cannot find {binary} next to inhand in {dir}: build them first: cargo build --release --workspace --bins (or bash scripts/run.sh)"
    )]
    MissingBinary { binary: String, dir: String },
    #[error(
        "{what}: the Python bridge's environment is not set up ({python} is missing): set it up with: bash scripts/setup-bridge.sh"
    )]
    NoBridgeEnv { what: String, python: String },
    #[error("--sim mujoco: {0}")]
    NoMujoco(String),
    #[error("could not start {binary}: {message}")]
    Spawn { binary: String, message: String },
    #[error("{binary} failed ({status}): {message}")]
    ComponentFailed { binary: String, status: String, message: String, bad_input: bool },
    #[error("the run did not finish within {0} s")]
    Timeout(f64),
    #[error("{binary} stopped answering: still running, but silent for more than {peer_timeout_ms} ms; killed it")]
    Stalled { binary: String, peer_timeout_ms: u64 },
    #[error("{0}")]
    Summary(String),
}

impl LaunchError {
    /// A rule of the command line, broken: bad input.
    pub fn rule(message: impl Into<String>) -> Self {
        LaunchError::BadInput(BadInput::rule(message))
    }

    /// Whether the user's input is at fault (exit code 2) rather than the run (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            LaunchError::BadInput(_)
                | LaunchError::NoBridgeEnv { .. }
                | LaunchError::NoMujoco(_)
                | LaunchError::ComponentFailed { bad_input: true, .. }
        )
    }
}

/// The peer timeout of an episode of a batch: generous, for a machine running as many
/// episodes at once as it has cores (a starved peer can be descheduled for seconds).
pub const BATCH_PEER_TIMEOUT_MS: u64 = 20_000;

/// The options of one episode of a batch (sweeps, the report, crossval, benchmarks): lockstep,
/// with the batch's peer timeout.
pub fn batch_run(episode: EpisodeArgs, out: PathBuf, run_id: String) -> RunOptions {
    RunOptions { peer_timeout_ms: BATCH_PEER_TIMEOUT_MS, ..RunOptions::lockstep(episode, run_id, out) }
}

fn binary_path(name: &str) -> Result<PathBuf, LaunchError> {
    let exe = std::env::current_exe().map_err(BadInput::cause)?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    // Test binaries live one level below the binaries, in deps/.
    for candidate in [dir.join(name), dir.join("..").join(name)] {
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    Err(LaunchError::MissingBinary { binary: name.to_string(), dir: dir.display().to_string() })
}

/// Runs one episode as four processes; returns the summary the recorder wrote.
pub fn launch(options: &RunOptions) -> Result<Summary, LaunchError> {
    let run = options.resolve().map_err(BadInput::cause)?;
    launch_run(&run)
}

/// Runs a validated run as four processes.
pub fn launch_run(run: &Run) -> Result<Summary, LaunchError> {
    // An external controller is no process of the launcher's: it joins the run by its id.
    let programs: Vec<Program> = Component::ALL
        .iter()
        .filter(|&&c| !(c == Component::Controller && run.options.controller == ControllerChoice::External))
        .map(|&c| program(c, run))
        .collect::<Result<_, _>>()?;
    let name_of = |component: Component| run.process_name(component);
    std::fs::create_dir_all(&run.out)
        .map_err(|e| LaunchError::BadInput(BadInput::input(format!("--out {}", run.out.display()), e)))?;

    // What killed runs of earlier launches left behind (runs with no live process).
    let _ = inhand_runtime::with_service!(run.events(), S => remove_stale_nodes::<S>(None));
    let started = Instant::now();
    // Held until the run's processes have ended (this function returns).
    let cores = crate::placement::Cores::take(run.placement());
    if run.options.controller == ControllerChoice::External {
        let core =
            crate::placement::core_of(run.placement(), run.options.realtime, cores.as_ref(), Component::Controller);
        write_controller_core(&run.out, core);
    }
    let args = run.to_args();
    let (done_tx, done_rx) = mpsc::channel();
    let mut pids = Vec::new();
    for program in &programs {
        let mut command = Command::new(&program.path);
        command.args(&program.args_before).args(&args).args(&program.args_after);
        command.envs(program.env.iter().map(|(k, v)| (k, v)));
        command.stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped());
        let core = crate::placement::core_of(run.placement(), run.options.realtime, cores.as_ref(), program.component);
        crate::placement::place(&mut command, core);
        let mut child = command
            .spawn()
            .map_err(|e| LaunchError::Spawn { binary: name_of(program.component), message: e.to_string() })?;
        pids.push((program.component, child.id()));
        let tx = done_tx.clone();
        let component = program.component;
        // One thread per child blocks on its stderr and exit: nothing polls.
        std::thread::spawn(move || {
            let mut stderr = String::new();
            if let Some(mut pipe) = child.stderr.take() {
                let _ = pipe.read_to_string(&mut stderr);
            }
            let (status, usage) = wait_with_usage(&mut child);
            let _ = tx.send((component, status, stderr, usage));
        });
    }
    drop(done_tx);

    // A generous bound on the whole run: the simulated time at well under real time, plus start-up.
    let limit = Duration::from_secs_f64(60.0 + 20.0 * run.episode.task.episode_s(&run.episode.config.timing));
    let mut exits: Vec<Exit> = Vec::new();
    let mut usages: Vec<ProcessUsage> = Vec::new();
    let mut deadline = started + limit;
    let mut overran = false;
    while exits.len() < programs.len() {
        match done_rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            Ok((component, status, stderr, usage)) => {
                usages.extend(usage.map(|u| ProcessUsage { process: name_of(component), ..u }));
                for line in stderr.lines().filter(|l| !l.trim().is_empty()) {
                    tracing::info!(component = name_of(component), "{line}");
                }
                let exit = Exit::new(component, status, stderr);
                // After the first failure the others notice the missing peer within their
                // timeout and exit, writing what they have; whoever is left after that is stuck.
                if !exit.ok() && exits.iter().all(Exit::ok) {
                    let grace = run.peer_timeout() + Duration::from_secs(2);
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
            let Ok((component, status, stderr, _)) = done_rx.recv_timeout(Duration::from_secs(5)) else { break };
            let mut exit = Exit::new(component, status, stderr);
            exit.ending = Ending::Stuck;
            exits.push(exit);
        }
        for &component in &stuck {
            if !exits.iter().any(|e| e.component == component) {
                exits.push(Exit { component, ending: Ending::Stuck, status: String::new(), last_line: None });
            }
        }
    }
    let endings: Vec<(Component, Ending)> = exits.iter().map(|e| (e.component, e.ending)).collect();
    let cause = if overran { None } else { root_cause(&endings) };
    let failure = if overran {
        Some(LaunchError::Timeout(limit.as_secs_f64()))
    } else {
        cause.map(|cause| {
            let exit = exits.iter().find(|e| e.component == cause.component()).expect("the cause ended");
            exit.error(cause, &name_of(cause.component()), run.options.peer_timeout_ms)
        })
    };
    let wall_s = started.elapsed().as_secs_f64();
    tracing::info!(wall_s, "run ended");
    drop(cores);
    write_usage(&run.out, wall_s, &usages);
    if let Some(failure) = failure {
        remove_dead_nodes(run);
        // A dead recorder wrote no summary: the recorder's library makes it from the log it
        // flushed as it went.
        let summary = run.out.join("summary.json");
        let log = run.out.join("episode.log");
        if !summary.exists()
            && log.exists()
            && let Ok(s) = inhand_recorder::summary_from_log(&log, run)
        {
            let _ = s.write(&summary);
        }
        // The recorder saw only a peer that went quiet; a component that failed or died is
        // what ended the run, and the summary says so.
        if matches!(cause, Some(Cause::Failed(_) | Cause::Died(_)))
            && let Ok(mut s) = Summary::read(&summary)
            && s.outcome.failure == Some(inhand_recorder::Failure::Timeout)
        {
            s.outcome.failure = Some(inhand_recorder::Failure::ComponentDied);
            let _ = s.write(&summary);
        }
        return Err(failure);
    }
    Summary::read(&run.out.join("summary.json")).map_err(|e| LaunchError::Summary(e.to_string()))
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
pub fn require_bridge(sim: Engine) -> Result<crate::bridge::Bridge, LaunchError> {
    require_bridge_for(&format!("--sim {}", sim.name()))
}

/// As [`require_bridge`], for what needs the bridge's Python (an engine, a controller).
fn require_bridge_for(what: &str) -> Result<crate::bridge::Bridge, LaunchError> {
    let bridge = crate::bridge::locate();
    if bridge.python.is_file() {
        Ok(bridge)
    } else {
        Err(LaunchError::NoBridgeEnv { what: what.to_string(), python: bridge.python.display().to_string() })
    }
}

/// That the MuJoCo simulator at `path` was built with MuJoCo and finds its library: it answers
/// its version flag, or the error says how to set MuJoCo up.
fn require_mujoco(path: &Path) -> Result<(), LaunchError> {
    const SETUP: &str = "set it up with: bash scripts/setup-mujoco.sh, then cargo build --release --workspace --features inhand-sim-mujoco/mujoco";
    let answer = std::process::Command::new(path).arg("--mujoco-version").output();
    match answer {
        Ok(out) if out.status.success() => Ok(()),
        Ok(out) if out.status.code() == Some(2) => {
            Err(LaunchError::NoMujoco(format!("{} was built without MuJoCo: {SETUP}", path.display())))
        }
        Ok(out) => {
            let stderr = String::from_utf8_lossy(&out.stderr);
            let why = stderr.lines().find(|l| !l.trim().is_empty()).unwrap_or("no message").trim().to_string();
            Err(LaunchError::NoMujoco(format!("{} cannot start ({why}): {SETUP}", path.display())))
        }
        Err(e) => Err(LaunchError::NoMujoco(format!("{} cannot start ({e}): {SETUP}", path.display()))),
    }
}

fn program(component: Component, run: &Run) -> Result<Program, LaunchError> {
    let sim = run.sim();
    if component == Component::Controller && run.options.controller.is_python() {
        let bridge = require_bridge_for(&run.process_name(component))?;
        // The user's module is found on the Python path of the launch, and in its directory.
        let mut path = vec![bridge.package_dir.display().to_string(), ".".to_string()];
        path.extend(std::env::var("PYTHONPATH").ok().filter(|p| !p.is_empty()));
        return Ok(Program {
            component,
            path: bridge.python,
            args_before: vec!["-m".into(), "inhand.controller".into()],
            args_after: vec!["--inhand".into(), binary_path("inhand")?.display().to_string()],
            env: vec![("PYTHONPATH".into(), path.join(":"))],
        });
    }
    if component == Component::Simulator && sim.is_python() {
        let bridge = require_bridge(sim)?;
        return Ok(Program {
            component,
            path: bridge.python,
            args_before: vec!["-m".into(), "bridge_pybullet".into()],
            // The bridge asks this very inhand for the contract and the episode's setup.
            args_after: vec!["--inhand".into(), binary_path("inhand")?.display().to_string()],
            env: vec![("PYTHONPATH".into(), bridge.package_dir.display().to_string())],
        });
    }
    let path = binary_path(component.process_name(sim))?;
    // Checked once per process: a study launches the same binary for each of its episodes.
    static MUJOCO_ANSWERED: std::sync::OnceLock<()> = std::sync::OnceLock::new();
    if component == Component::Simulator && sim == Engine::Mujoco && MUJOCO_ANSWERED.get().is_none() {
        require_mujoco(&path)?;
        let _ = MUJOCO_ANSWERED.set(());
    }
    Ok(Program { component, path, args_before: Vec::new(), args_after: Vec::new(), env: Vec::new() })
}

/// How one component process ended, and its last words for the message.
struct Exit {
    component: Component,
    ending: Ending,
    status: String,
    last_line: Option<String>,
}

impl Exit {
    fn new(component: Component, status: std::io::Result<std::process::ExitStatus>, stderr: String) -> Self {
        use std::os::unix::process::ExitStatusExt;
        let last_line = stderr.lines().rev().find(|l| !l.trim().is_empty()).map(String::from);
        let (ending, status) = match status {
            Ok(s) => match (s.code(), s.signal()) {
                (Some(code), _) => (Ending::Exited(ExitKind::from_code(code)), s.to_string()),
                (None, Some(signal)) => (Ending::Killed(signal), s.to_string()),
                (None, None) => (Ending::Exited(None), s.to_string()),
            },
            Err(e) => (Ending::Exited(None), e.to_string()),
        };
        Self { component, ending, status, last_line }
    }

    fn ok(&self) -> bool {
        self.ending == Ending::Exited(Some(ExitKind::Success))
    }

    fn error(&self, cause: Cause, binary: &str, peer_timeout_ms: u64) -> LaunchError {
        if let Cause::Stalled(_) = cause {
            return LaunchError::Stalled { binary: binary.into(), peer_timeout_ms };
        }
        let killed = matches!(self.ending, Ending::Killed(_));
        let silent = if killed { "it died without a word" } else { "no message" };
        // What a killed process printed last is no cause unless it is its error (a banner, or
        // "episode done" as it was exiting, is not).
        let message = self
            .last_line
            .clone()
            .filter(|line| !killed || line.contains("error:"))
            .unwrap_or_else(|| silent.to_string());
        // A component that refused its input (a Python controller's missing class, say) makes
        // the run's input bad, as the launcher's own checks do.
        let bad_input = self.ending == Ending::Exited(Some(ExitKind::BadInput));
        LaunchError::ComponentFailed { binary: binary.into(), status: self.status.clone(), message, bad_input }
    }
}

fn kill_all(pids: &[(Component, u32)], which: &[Component]) {
    for (component, pid) in pids {
        if which.contains(component) {
            // SAFETY: kill(2) on a child we spawned and have not reaped.
            unsafe { libc::kill(*pid as libc::pid_t, libc::SIGKILL) };
        }
    }
}

/// Removes what the run's dead processes left in shared memory. Another launcher's sweep of
/// stale nodes may be removing the same node at that moment (the removal then fails here and
/// there is not done): a few tries, until none of the run's nodes is left dead.
fn remove_dead_nodes(run: &Run) {
    use inhand_runtime::transport::dead_components;
    for _ in 0..5 {
        let left = inhand_runtime::with_service!(run.events(), S => {
            let _ = remove_stale_nodes::<S>(Some(&run.run_id));
            dead_components::<S>(&run.run_id)
        });
        if left.is_ok_and(|dead| dead.is_empty()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// What one process of a run used, from the kernel's accounting when it was reaped (wait4).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ProcessUsage {
    pub process: String,
    pub user_s: f64,
    pub system_s: f64,
    /// Peak resident memory.
    pub max_rss_mb: f64,
    /// Context switches: waits (voluntary) and preemptions (involuntary).
    pub voluntary_switches: u64,
    pub involuntary_switches: u64,
}

/// `DIR/placement.json` of a run with an external controller: the core its loop runs on
/// (`controller_core`, null when unpinned). The controller moves its waits there (the
/// Gymnasium environment does): a wake-up across the cores of a virtual machine costs tens
/// of microseconds, on a running core a context switch.
pub const PLACEMENT_FILE: &str = "placement.json";

fn write_controller_core(out: &Path, core: Option<usize>) {
    let text = serde_json::json!({ "controller_core": core }).to_string();
    if let Err(e) = std::fs::write(out.join(PLACEMENT_FILE), text) {
        tracing::warn!("{PLACEMENT_FILE}: {e}");
    }
}

/// `DIR/processes.json`: the run's wall time as the launcher saw it and each process's usage.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct RunUsage {
    pub wall_s: f64,
    pub processes: Vec<ProcessUsage>,
}

impl RunUsage {
    pub fn read(dir: &Path) -> Option<Self> {
        serde_json::from_str(&std::fs::read_to_string(dir.join(USAGE_FILE)).ok()?).ok()
    }
}

pub const USAGE_FILE: &str = "processes.json";

fn write_usage(out: &Path, wall_s: f64, processes: &[ProcessUsage]) {
    let usage = RunUsage { wall_s, processes: processes.to_vec() };
    let _ = std::fs::write(out.join(USAGE_FILE), serde_json::to_string_pretty(&usage).expect("plain data") + "\n");
}

/// Reaps `child` with wait4, which also gives what it used.
fn wait_with_usage(
    child: &mut std::process::Child,
) -> (std::io::Result<std::process::ExitStatus>, Option<ProcessUsage>) {
    use std::os::unix::process::ExitStatusExt;
    let mut status = 0;
    // SAFETY: a zeroed rusage is valid for wait4 to fill in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: wait4 on our own child's pid with valid pointers.
        let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
        if pid > 0 {
            break;
        }
        let error = std::io::Error::last_os_error();
        if error.kind() != std::io::ErrorKind::Interrupted {
            return (child.wait(), None);
        }
    }
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    let used = ProcessUsage {
        process: String::new(),
        user_s: seconds(usage.ru_utime),
        system_s: seconds(usage.ru_stime),
        max_rss_mb: usage.ru_maxrss as f64 / 1024.0,
        voluntary_switches: usage.ru_nvcsw as u64,
        involuntary_switches: usage.ru_nivcsw as u64,
    };
    (Ok(std::process::ExitStatus::from_raw(status)), Some(used))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in for the simulator binary: a script that answers as `body` says.
    fn fake_simulator(name: &str, body: &str) -> PathBuf {
        let path = std::env::temp_dir().join(format!("inhand-fake-{name}-{}", std::process::id()));
        std::fs::write(&path, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(&path, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
        path
    }

    #[test]
    fn a_killed_process_is_named_by_its_death_not_by_what_it_printed_last() {
        use std::os::unix::process::ExitStatusExt;
        let killed = || Ok(std::process::ExitStatus::from_raw(9));
        let said = |stderr: &str| {
            let exit = Exit::new(Component::Simulator, killed(), stderr.to_string());
            exit.error(Cause::Died(Component::Simulator), "bridge-pybullet", 2000).to_string()
        };
        assert!(said("pybullet build time: Jan 29 2025\n").ends_with("it died without a word"));
        assert!(said("bridge-pybullet: episode done, 1500 cycles\n").ends_with("it died without a word"));
        assert!(said("bridge-pybullet: error: the scene's step raised\n").ends_with("the scene's step raised"));
    }

    #[test]
    fn a_mujoco_simulator_without_mujoco_is_bad_input_naming_the_set_up() {
        let cases = [
            // Built without the feature: the binary says so, exit 2.
            ("stub", "echo 'inhand-sim-mujoco: built without MuJoCo' >&2; exit 2", "was built without MuJoCo"),
            // Its library gone: the loader's words, exit 127.
            ("nolib", "echo 'error while loading shared libraries: libmujoco.so.3.17.0' >&2; exit 127", "libmujoco"),
        ];
        for (name, body, says) in cases {
            let path = fake_simulator(name, body);
            let error = require_mujoco(&path).expect_err(name);
            std::fs::remove_file(&path).unwrap();
            let message = error.to_string();
            assert!(error.is_bad_input(), "{message}");
            assert!(message.contains(says) && message.contains("bash scripts/setup-mujoco.sh"), "{message}");
        }
        let path = fake_simulator("ok", "echo 3.17.0");
        assert!(require_mujoco(&path).is_ok());
        std::fs::remove_file(&path).unwrap();
    }
}
