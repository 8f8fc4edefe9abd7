//! The build's provenance, for every run's `summary.json` and log header: the git commit the
//! workspace was built from and whether tracked files differed from it, and the versions of
//! the crates a run's numbers depend on, as `Cargo.lock` resolved them.

use std::path::Path;
use std::process::Command;

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let root = Path::new(&manifest).join("../..");
    // A commit, a checkout, or a change to a Rust source or the lock file builds it again.
    for watched in [".git/HEAD", ".git/refs", ".git/packed-refs", "Cargo.lock", "services", "shared", "sim-rapier"] {
        println!("cargo:rerun-if-changed={}", root.join(watched).display());
    }
    let git = |args: &[&str]| {
        Command::new("git")
            .arg("-C")
            .arg(&root)
            .args(args)
            // Without optional locks `git status` leaves the index alone (a rewritten index
            // would look like a change).
            .env("GIT_OPTIONAL_LOCKS", "0")
            .output()
            .ok()
            .filter(|out| out.status.success())
            .map(|out| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = match git(&["status", "--porcelain", "--untracked-files=no"]) {
        Some(changes) => (!changes.is_empty()).to_string(),
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=INHAND_BUILD_COMMIT={commit}");
    println!("cargo:rustc-env=INHAND_BUILD_DIRTY={dirty}");
    let lock = std::fs::read_to_string(root.join("Cargo.lock")).unwrap_or_default();
    for (package, variable) in [("rapier3d", "INHAND_BUILD_RAPIER3D"), ("iceoryx2", "INHAND_BUILD_ICEORYX2")] {
        println!("cargo:rustc-env={variable}={}", locked_version(&lock, package).unwrap_or("unknown"));
    }
}

/// The version `Cargo.lock` gives `package`.
fn locked_version<'a>(lock: &'a str, package: &str) -> Option<&'a str> {
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == format!("name = \"{package}\"") {
            let version = lines.next()?.trim().strip_prefix("version = \"")?;
            return version.strip_suffix('"');
        }
    }
    None
}
