//! Where a run's numbers come from: the build (its git commit, whether tracked files differed
//! from it, the versions of inhand, rapier3d and iceoryx2), the engine's library as the
//! simulator reports it, and the configuration's hash. In every log header and `summary.json`;
//! `inhand replay` says when its build is not the recording's.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The file in a run's directory where the simulator says which library it steps with.
pub const ENGINE_LIBRARY_FILE: &str = "engine.json";

/// A run's provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `git rev-parse HEAD` of the workspace the binaries were built from ("unknown" outside git).
    pub commit: String,
    /// Whether tracked files differed from that commit when the Rust sources were last built
    /// (None outside git).
    pub dirty: Option<bool>,
    pub versions: Versions,
    /// SHA-256 of the resolved configuration's JSON (the log header's `episode.config`).
    pub config_hash: String,
}

/// The versions a run's numbers depend on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Versions {
    pub inhand: String,
    pub rapier3d: String,
    pub iceoryx2: String,
    /// The simulator's physics library and its version, as the simulator reported it (in
    /// `summary.json`; a log header is written before the simulator reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine: Option<EngineLibrary>,
}

/// A physics library: rapier3d, MuJoCo, PyBullet.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EngineLibrary {
    pub name: String,
    pub version: String,
}

impl Default for Provenance {
    /// A provenance nothing is known of (a log written before provenance was recorded).
    fn default() -> Self {
        let unknown = || "unknown".to_string();
        Self {
            commit: unknown(),
            dirty: None,
            versions: Versions { inhand: unknown(), rapier3d: unknown(), iceoryx2: unknown(), engine: None },
            config_hash: unknown(),
        }
    }
}

/// rapier3d's version in this build.
pub const RAPIER3D_VERSION: &str = env!("INHAND_BUILD_RAPIER3D");

impl Provenance {
    /// This build's, for a run of `config` (any serialisable configuration).
    pub fn of_build(config: &impl Serialize) -> Self {
        let json = serde_json::to_vec(config).expect("a configuration serialises");
        let hash = Sha256::digest(&json);
        Self {
            commit: env!("INHAND_BUILD_COMMIT").to_string(),
            dirty: env!("INHAND_BUILD_DIRTY").parse().ok(),
            versions: Versions {
                inhand: env!("CARGO_PKG_VERSION").to_string(),
                rapier3d: RAPIER3D_VERSION.to_string(),
                iceoryx2: env!("INHAND_BUILD_ICEORYX2").to_string(),
                engine: None,
            },
            config_hash: hash.iter().map(|b| format!("{b:02x}")).collect(),
        }
    }

    /// How this build differs from `recorded`'s (commit, tracked changes, versions), in words;
    /// empty when it is the same build.
    pub fn build_differences(&self, recorded: &Self) -> Vec<String> {
        let mut differences = Vec::new();
        let mut differ = |what: &str, now: &str, then: &str| {
            if now != then {
                differences.push(format!("{what} {now} (recorded with {then})"));
            }
        };
        differ("commit", &self.commit, &recorded.commit);
        let words = |dirty: Option<bool>| match dirty {
            Some(true) => "with changes",
            Some(false) => "clean",
            None => "unknown",
        };
        differ("tree", words(self.dirty), words(recorded.dirty));
        let (now, then) = (&self.versions, &recorded.versions);
        differ("inhand", &now.inhand, &then.inhand);
        differ("rapier3d", &now.rapier3d, &then.rapier3d);
        differ("iceoryx2", &now.iceoryx2, &then.iceoryx2);
        differences
    }
}

/// The simulator's report of its library, into the run's directory `out` (the recorder adds
/// it to `summary.json`). A failure to write is logged: the run goes on without the report.
pub fn report_engine_library(out: &Path, name: &str, version: &str) {
    let library = EngineLibrary { name: name.into(), version: version.into() };
    let written = std::fs::create_dir_all(out).and_then(|()| {
        std::fs::write(out.join(ENGINE_LIBRARY_FILE), serde_json::to_vec(&library).expect("plain data serialises"))
    });
    if let Err(e) = written {
        tracing::warn!("the engine's library not reported into {}: {e}", out.display());
    }
}

/// What the simulator of the run in `out` reported, if it did.
pub fn reported_engine_library(out: &Path) -> Option<EngineLibrary> {
    serde_json::from_slice(&std::fs::read(out.join(ENGINE_LIBRARY_FILE)).ok()?).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_build_has_no_differences_and_another_commit_is_named() {
        let build = Provenance::of_build(&1);
        assert!(build.build_differences(&build).is_empty());
        let other = Provenance { commit: "abc".into(), ..build.clone() };
        let words = build.build_differences(&other);
        assert_eq!(words.len(), 1);
        assert!(words[0].starts_with("commit ") && words[0].ends_with("(recorded with abc)"), "{words:?}");
    }

    #[test]
    fn the_configuration_hash_follows_the_configuration() {
        let (a, b) = (Provenance::of_build(&[1, 2]), Provenance::of_build(&[1, 3]));
        assert_eq!(a.config_hash.len(), 64);
        assert_ne!(a.config_hash, b.config_hash);
        assert_eq!(a.config_hash, Provenance::of_build(&[1, 2]).config_hash);
    }

    #[test]
    fn an_engine_library_report_reads_back() {
        let dir = std::env::temp_dir().join(format!("inhand-provenance-{}", std::process::id()));
        report_engine_library(&dir, "rapier3d", RAPIER3D_VERSION);
        let library = reported_engine_library(&dir).unwrap();
        assert_eq!((library.name.as_str(), library.version.as_str()), ("rapier3d", RAPIER3D_VERSION));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
