//! Helpers shared by the cross-process tests: where the built binaries are, and how to run
//! an episode and read what it wrote.

pub mod fuzz;

use inhand_runtime::RunOptions;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The directory of the workspace's binaries (the test executable lives in its `deps/`).
/// When they are missing (a bare `cargo test` on a fresh checkout), they are built first, in
/// the tests' own profile; scripts/test.sh builds them before any test.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps dir");
    let dir = deps.parent().expect("profile dir").to_path_buf();
    // Every process of a rapier run: a workspace test run builds only some of them itself.
    let components = ["inhand", "inhand-sim-rapier", "inhand-noise", "inhand-controller", "inhand-recorder"];
    let built = || components.iter().all(|c| dir.join(c).is_file());
    static BUILD: std::sync::Once = std::sync::Once::new();
    if !built() {
        BUILD.call_once(|| {
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            let profile = dir.file_name().and_then(|p| p.to_str()).unwrap_or("debug");
            let profile = if profile == "debug" { "dev" } else { profile };
            eprintln!("building the workspace's binaries ({profile} profile) for the tests that run them");
            // With MuJoCo set up, the Rust MuJoCo simulator is built with it (scripts/run.sh's rule).
            let mujoco = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.mujoco/lib/libmujoco.so").exists();
            let features: &[&str] = if mujoco { &["--features", "inhand-sim-mujoco/mujoco"] } else { &[] };
            let status = Command::new(cargo)
                .args(["build", "--workspace", "--bins", "--profile", profile])
                .args(features)
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .status()
                .expect("cargo runs");
            assert!(status.success(), "cargo build --workspace --bins failed");
        });
    }
    assert!(built(), "build the binaries first: cargo build --release --workspace --bins (scripts/test.sh does)");
    dir
}

/// Whether the Python environment of `python` (made by `setup`) is there. Without it, a test
/// that needs it says how to make it and is skipped — unless `INHAND_REQUIRE_ENVS` is set, as
/// scripts/test.sh sets it after making both environments: then its absence fails the test.
pub fn python_env(python: &Path, setup: &str) -> bool {
    if python.is_file() {
        return true;
    }
    assert!(
        std::env::var_os("INHAND_REQUIRE_ENVS").is_none(),
        "{} is missing: {setup} (scripts/test.sh does)",
        python.display()
    );
    eprintln!("skipped: {} is missing; make it with: {setup}", python.display());
    false
}

/// Whether the Rust MuJoCo simulator was built with MuJoCo (it answers its version flag).
/// Without it, a test that needs it says how to build it and is skipped, unless
/// `INHAND_REQUIRE_ENVS` is set (scripts/test.sh sets MuJoCo up first): then it fails.
pub fn rust_mujoco() -> bool {
    let answer = Command::new(binary("inhand-sim-mujoco")).arg("--mujoco-version").output().expect("it runs");
    if answer.status.success() {
        assert_eq!(String::from_utf8_lossy(&answer.stdout).trim(), "3.17.0");
        return true;
    }
    let setup =
        "bash scripts/setup-mujoco.sh, then cargo build --release --workspace --features inhand-sim-mujoco/mujoco";
    assert!(std::env::var_os("INHAND_REQUIRE_ENVS").is_none(), "inhand-sim-mujoco has no MuJoCo: {setup}");
    eprintln!("skipped: inhand-sim-mujoco has no MuJoCo; build it with: {setup}");
    false
}

pub fn binary(name: &str) -> PathBuf {
    bin_dir().join(name)
}

/// A fresh, empty output directory under the system temp dir, removed when the test passes
/// (kept, for a look, when it fails).
pub fn fresh_dir(name: &str) -> TestDir {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    let dir = std::env::temp_dir().join(format!("inhand-test-{name}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    TestDir(dir)
}

/// A test's output directory (see [`fresh_dir`]).
#[derive(Debug)]
pub struct TestDir(PathBuf);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TestDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for TestDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            std::fs::remove_dir_all(&self.0).ok();
        }
    }
}

/// A run id unique to this test.
pub fn run_id(name: &str) -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    format!("t{}{name}{:x}", std::process::id(), nanos % 0xfff_ffff)
}

/// Runs `inhand run ARGS --out DIR --json` with a peer timeout generous enough for a loaded
/// test machine.
pub fn inhand_run(args: &[&str], out: &Path) -> Output {
    Command::new(binary("inhand"))
        .arg("run")
        .args(args)
        .args(["--out", out.to_str().unwrap(), "--json", "--peer-timeout-ms", "20000"])
        .output()
        .expect("inhand runs")
}

/// A timing config for tests whose point is not the paper's motion: the grasp as always,
/// 0.1 s to stabilise and a 0.3 s motion held 0.1 s (1100 cycles instead of 3000).
pub fn short_config() -> PathBuf {
    static PATH: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PATH.get_or_init(|| {
        // Written whole before any run reads it: each process of a run reads the file itself,
        // and a half-written one would give them different timings.
        // One file for every test process (named by its content's hash, so that no run leaves
        // one behind of its own), replaced whole by each: a rename is atomic.
        let hash = inhand_runtime::run::run_tag(SHORT_TIMING);
        let path = std::env::temp_dir().join(format!("inhand-test-short-{hash:016x}.toml"));
        let partial = path.with_extension(format!("{}.partial", std::process::id()));
        std::fs::write(&partial, SHORT_TIMING).unwrap();
        std::fs::rename(&partial, &path).unwrap();
        path
    })
    .clone()
}

/// The cycles of an episode with [`short_config`].
pub const SHORT_CYCLES: u64 = 1100;
const SHORT_TIMING: &str = "[timing]\nstabilise_s = 0.1\nmotion_s = 0.3\nhold_s = 0.1\nstep_settle_s = 0.2\n";

/// The JSON a successful `inhand … --json` printed on its last line.
pub fn json_of(output: &Output) -> serde_json::Value {
    assert!(output.status.success(), "inhand failed: {}", String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8(output.stdout.clone()).unwrap();
    serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap()
}

/// Runs `inhand ARGS --out DIR --config SHORT --json` (a batch command on the short timing)
/// and gives the JSON it printed last.
pub fn inhand_short_json(args: &[&str], out: &Path) -> serde_json::Value {
    let output = Command::new(binary("inhand"))
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("--config")
        .arg(short_config())
        .arg("--json")
        .output()
        .expect("inhand runs");
    json_of(&output)
}

pub use inhand_recorder::{Failure, Summary};

/// The summary a successful `inhand run --json` printed last.
pub fn summary_of(output: &Output) -> Summary {
    serde_json::from_value(json_of(output)).expect("the last line is a summary")
}

/// Asserts that the run in `out` (summarised as `summary`) names this checkout's build: the
/// commit `git rev-parse HEAD` gives, the versions `Cargo.lock` resolved, the configuration's
/// hash, and `engine` as the library its simulator stepped with; its log header the same build.
pub fn assert_provenance(summary: &Summary, out: &Path, engine: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let head = Command::new("git").arg("-C").arg(&root).args(["rev-parse", "HEAD"]).output().expect("git runs");
    let provenance = &summary.provenance;
    assert_eq!(provenance.commit, String::from_utf8_lossy(&head.stdout).trim(), "{provenance:?}");
    assert!(provenance.dirty.is_some(), "{provenance:?}");
    let lock = std::fs::read_to_string(root.join("Cargo.lock")).expect("Cargo.lock");
    let locked = |package: &str| {
        let entry = format!("name = \"{package}\"\nversion = \"");
        let at = lock.find(&entry).expect("locked") + entry.len();
        lock[at..].split('"').next().unwrap().to_string()
    };
    let versions = &provenance.versions;
    assert_eq!((versions.rapier3d.clone(), versions.iceoryx2.clone()), (locked("rapier3d"), locked("iceoryx2")));
    assert_eq!(versions.inhand, env!("CARGO_PKG_VERSION"));
    let library = versions.engine.as_ref().unwrap_or_else(|| panic!("no engine library: {provenance:?}"));
    assert!(library.name == engine && !library.version.is_empty(), "{library:?}");
    assert!(provenance.config_hash.len() == 64 && provenance.config_hash.chars().all(|c| c.is_ascii_hexdigit()));
    let header = inhand_recorder::read_log(&out.join("episode.log")).expect("the log").header;
    let mut built = provenance.clone();
    built.versions.engine = None;
    assert_eq!(header.provenance, built);
}

/// The `summary.json` of the run in `dir`.
pub fn read_summary(dir: &Path) -> Summary {
    Summary::read(&dir.join("summary.json")).unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

/// The summary without what two runs of one episode need not share: the wall time and the
/// options that say only how the run executed (its id and directory, timeouts, placement,
/// events, busy-polling), keeping every option that changes what it computes.
pub fn comparable(summary: Summary) -> Summary {
    let defaults = RunOptions::default();
    let options = RunOptions {
        run_id: None,
        out: None,
        peer_timeout_ms: defaults.peer_timeout_ms,
        startup_timeout_ms: defaults.startup_timeout_ms,
        placement: None,
        events: None,
        spin: false,
        ..summary.options.clone()
    };
    Summary { wall_s: 0.0, options, ..summary }
}

/// A peer built from frame version 1 (`old_peer`) holding a run's state stream until dropped.
pub struct OldPeer(std::process::Child);

impl OldPeer {
    /// Starts it for `run_id` and waits until it holds the stream.
    pub fn hold(run_id: &str) -> Self {
        use std::io::BufRead;
        use std::process::Stdio;
        let mut child =
            Command::new(binary("old_peer")).arg(run_id).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
        let mut ready = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut ready).unwrap();
        assert_eq!(ready.trim(), "ready");
        Self(child)
    }
}

impl Drop for OldPeer {
    fn drop(&mut self) {
        // It lets go once its standard input closes.
        drop(self.0.stdin.take());
        let _ = self.0.wait();
    }
}

/// `inhand export video` and `inhand export frame` on a run's directory: a playable GIF (its
/// magic, a frame per 0.1 s of the episode, more than 10 kB), and PNG stills of its start and
/// end that differ (the hand moved), the same bytes when drawn again.
pub fn assert_pictures_of(out: &Path) {
    let export = |args: &[&str]| {
        let output = Command::new(binary("inhand")).arg("export").args(args).output().unwrap();
        assert!(output.status.success(), "inhand export {args:?}: {}", String::from_utf8_lossy(&output.stderr));
    };
    let dir = out.to_str().unwrap();
    let gif = out.join("episode.gif");
    export(&["video", dir, "--fps", "10"]);
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a") && bytes.len() > 10_000, "{} bytes", bytes.len());
    let still = |at: &str, name: &str| {
        let path = out.join(name);
        export(&["frame", dir, "--at", at, "--out", path.to_str().unwrap()]);
        let png = std::fs::read(&path).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{name}");
        png
    };
    let (start, end, again) = (still("0", "start.png"), still("100", "end.png"), still("100", "again.png"));
    assert_ne!(start, end, "the first and the last picture are the same");
    assert_eq!(end, again, "a picture drawn twice differs");
}
