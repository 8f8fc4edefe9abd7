//! Where the PyBullet bridge lives: its Python package in the repository's `bridge-pybullet/`
//! and the virtual environment `bash scripts/setup-bridge.sh` makes in it.

use std::path::{Path, PathBuf};

/// The bridge's directory in the repository.
pub const DIR: &str = "bridge-pybullet";

/// The bridge's package directory and the Python that runs it.
#[derive(Debug, Clone)]
pub struct Bridge {
    pub package_dir: PathBuf,
    pub python: PathBuf,
}

/// `$INHAND_BRIDGE_DIR`, else the `bridge-pybullet/` of the repository that holds the running
/// binary (found upwards from it), else the one this crate was built from; the Python is
/// `$INHAND_PYTHON`, else the package's `.venv/bin/python`.
pub fn locate() -> Bridge {
    let package_dir = std::env::var_os("INHAND_BRIDGE_DIR").map(PathBuf::from).unwrap_or_else(|| {
        let exe = std::env::current_exe().unwrap_or_default();
        exe.ancestors()
            .map(|dir| dir.join(DIR))
            .find(|candidate| candidate.join("pyproject.toml").is_file())
            .unwrap_or_else(built_from)
    });
    let python = std::env::var_os("INHAND_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| package_dir.join(".venv").join("bin").join("python"));
    Bridge { package_dir, python }
}

/// The bridge of the repository this crate was built from (the crate is `services/cli`).
fn built_from() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(DIR)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_bridge_a_binary_was_built_from_is_found_from_anywhere() {
        assert!(super::built_from().join("pyproject.toml").is_file(), "{}", super::built_from().display());
    }
}
