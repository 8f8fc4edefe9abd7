//! Studies past one machine: `--shard K/N` runs the K-th of N disjoint parts of a study's
//! episodes (sweep, ablation, object benchmark) with the very seeds and settings the whole
//! study gives them, and writes their results to `DIR/shard.json`; `inhand merge DIR…` puts
//! the parts back together and writes the same JSON and figures as the whole study run on one
//! machine.
//!
//! A part is every episode whose index in the study's order is K − 1 modulo N: interleaved, so
//! that every part has its share of every level and the parts take about as long. A shard file
//! records the study's command line (without `--shard`, `--out`, `--jobs` and `--json`, which
//! do not change a result): the merge checks that all parts come from the same command, that
//! every part is there once, and runs the command's report on the merged results.

use inhand_launcher::bad_input::BadInput;
use inhand_launcher::batch::{EpisodeResult, run_all};
use inhand_launcher::launcher::LaunchError;
use inhand_runtime::RunOptions;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The K-th (from 1) of N parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?} is not K/N with 1 ≤ K ≤ N (e.g. 2/8)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) = (k.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if k == 0 || k > n { Err(bad()) } else { Ok(Self { k, n }) }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl Shard {
    /// Whether episode `index` of the study is in this part.
    pub fn has(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

/// How a study gets its episodes' results.
#[derive(Debug, Default)]
pub enum Batch {
    /// Runs them all here.
    #[default]
    All,
    /// Runs one part and writes it to the study's `shard.json`; the study stops there.
    Part(Shard),
    /// Runs none: the results of merged parts.
    Merged(Merged),
}

/// `DIR/shard.json`: one part's results.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShardFile {
    /// The study's `inhand` arguments, less those that change no result.
    pub command: Vec<String>,
    pub shard: String,
    pub k: usize,
    pub n: usize,
    /// Episodes in the whole study.
    pub episodes: usize,
    pub wall_s: f64,
    /// (index in the study, result) of this part's episodes.
    pub results: Vec<(usize, EpisodeResult)>,
}

pub const SHARD_FILE: &str = "shard.json";

/// The options that change no result: dropped from a shard's recorded command.
const NEUTRAL_OPTIONS: [&str; 3] = ["--shard", "--out", "--jobs"];

/// This process's arguments as a shard records them.
pub fn recorded_command() -> Vec<String> {
    recorded(std::env::args().skip(1))
}

/// `args` less the options that change no result, either spelling (`--out DIR`, `--out=DIR`).
fn recorded(mut args: impl Iterator<Item = String>) -> Vec<String> {
    let mut kept = Vec::new();
    while let Some(arg) = args.next() {
        if NEUTRAL_OPTIONS.contains(&arg.as_str()) {
            args.next();
        } else if arg == "--json" || NEUTRAL_OPTIONS.iter().any(|o| arg.starts_with(&format!("{o}="))) {
        } else {
            kept.push(arg);
        }
    }
    kept
}

/// A study's results, every episode's in order; with merged parts, the parts' wall time.
#[derive(Debug)]
pub struct StudyResults {
    pub results: Vec<EpisodeResult>,
    merged_wall_s: Option<f64>,
}

impl StudyResults {
    /// The study's wall time: since `started`, or the merged parts' together.
    pub fn wall_s(&self, started: std::time::Instant) -> f64 {
        self.merged_wall_s.unwrap_or_else(|| started.elapsed().as_secs_f64())
    }
}

/// The results of a study's `launches` as `batch` says: `None` after running a part (its
/// results are then in `out/shard.json`).
pub fn run_study(
    launches: &[RunOptions],
    jobs: usize,
    label: &str,
    batch: Batch,
    out: &Path,
) -> Result<Option<StudyResults>, LaunchError> {
    match batch {
        Batch::All => Ok(Some(StudyResults { results: run_all(launches, jobs, label)?, merged_wall_s: None })),
        Batch::Merged(Merged { results, wall_s, .. }) => {
            if results.len() != launches.len() {
                return Err(LaunchError::rule(format!(
                    "merge: the parts hold {} episodes, the study has {}",
                    results.len(),
                    launches.len()
                )));
            }
            Ok(Some(StudyResults { results, merged_wall_s: Some(wall_s) }))
        }
        Batch::Part(shard) => {
            let started = std::time::Instant::now();
            let indices: Vec<usize> = (0..launches.len()).filter(|&i| shard.has(i)).collect();
            let mine: Vec<RunOptions> = indices.iter().map(|&i| launches[i].clone()).collect();
            let results = run_all(&mine, jobs, &format!("{label} {shard}"))?;
            let file = ShardFile {
                command: recorded_command(),
                shard: shard.to_string(),
                k: shard.k,
                n: shard.n,
                episodes: launches.len(),
                wall_s: started.elapsed().as_secs_f64(),
                results: indices.into_iter().zip(results).collect(),
            };
            let path = out.join(SHARD_FILE);
            std::fs::create_dir_all(out)
                .map_err(|e| LaunchError::BadInput(BadInput::input(format!("{}", out.display()), e)))?;
            let text = serde_json::to_string_pretty(&file).expect("the shard serialises");
            std::fs::write(&path, text + "\n").map_err(|e| LaunchError::Summary(format!("{}: {e}", path.display())))?;
            Ok(None)
        }
    }
}

/// The parts of one study, put together: its command, and every episode's result in order.
#[derive(Debug)]
pub struct Merged {
    pub command: Vec<String>,
    pub results: Vec<EpisodeResult>,
    pub wall_s: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("merge: {0}: {1}")]
    Read(String, String),
    #[error("merge: {0} is part of another study ({1:?}) than {2} ({3:?})")]
    OtherStudy(String, String, String, String),
    #[error("merge: part {0} is there twice ({1} and {2})")]
    Twice(String, String, String),
    #[error("merge: parts {0} of {1} are missing")]
    Missing(String, usize),
    #[error("merge: {0} does not hold the episodes its part should ({1})")]
    Inconsistent(String, String),
}

/// Reads the parts in `dirs` and checks that together they are one whole study.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, MergeError> {
    let mut parts: Vec<(PathBuf, ShardFile)> = Vec::new();
    for dir in dirs {
        let path = dir.join(SHARD_FILE);
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| MergeError::Read(name.clone(), e.to_string()))?;
        let file: ShardFile = serde_json::from_str(&text).map_err(|e| MergeError::Read(name.clone(), e.to_string()))?;
        if let Some((first_dir, first)) = parts.first()
            && (first.command != file.command || first.n != file.n || first.episodes != file.episodes)
        {
            return Err(MergeError::OtherStudy(
                dir.display().to_string(),
                format!("{} {}", file.command.join(" "), file.shard),
                first_dir.display().to_string(),
                format!("{} {}", first.command.join(" "), first.shard),
            ));
        }
        if let Some((other, _)) = parts.iter().find(|(_, p)| p.k == file.k) {
            return Err(MergeError::Twice(file.shard.clone(), other.display().to_string(), dir.display().to_string()));
        }
        parts.push((dir.clone(), file));
    }
    let Some((_, first)) = parts.first() else {
        return Err(MergeError::Missing("all".into(), 0));
    };
    let n = first.n;
    let missing: Vec<String> =
        (1..=n).filter(|k| !parts.iter().any(|(_, p)| p.k == *k)).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing(missing.join(", "), n));
    }
    let (command, episodes) = (first.command.clone(), first.episodes);
    let mut results: Vec<Option<EpisodeResult>> = vec![None; episodes];
    let mut wall_s = 0.0;
    for (dir, part) in parts {
        let shard = Shard { k: part.k, n: part.n };
        let expected = (0..episodes).filter(|&i| shard.has(i)).count();
        let inconsistent = |why: String| MergeError::Inconsistent(dir.display().to_string(), why);
        if part.results.len() != expected {
            return Err(inconsistent(format!("{} episodes instead of {expected}", part.results.len())));
        }
        for (index, result) in part.results {
            if !shard.has(index) || index >= episodes {
                return Err(inconsistent(format!("episode {index} is not in part {shard}")));
            }
            results[index] = Some(result);
        }
        wall_s += part.wall_s;
    }
    let results = results.into_iter().map(|r| r.expect("every index checked")).collect();
    Ok(Merged { command, results, wall_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parts_are_disjoint_and_cover_the_study() {
        for n in 1..6 {
            for i in 0..40 {
                let owners = (1..=n).filter(|&k| Shard { k, n }.has(i)).count();
                assert_eq!(owners, 1, "episode {i} of {n} parts");
            }
        }
    }

    #[test]
    fn a_part_records_its_command_without_what_changes_no_result() {
        let args = "sweep --exp exp1 --shard 2/3 --out=parts/2 --jobs 4 --runs 10 --json --config c.toml";
        let kept = recorded(args.split(' ').map(String::from));
        assert_eq!(kept, ["sweep", "--exp", "exp1", "--runs", "10", "--config", "c.toml"]);
    }

    #[test]
    fn a_shard_is_k_of_n() {
        assert_eq!("2/8".parse::<Shard>(), Ok(Shard { k: 2, n: 8 }));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
