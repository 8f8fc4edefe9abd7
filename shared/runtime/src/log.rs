//! The episode log the recorder writes: a magic, a version, a length-prefixed JSON header, then one
//! length-prefixed record per cycle, flushed after each batch of cycles the recorder writes (and
//! when the writer is dropped). A log cut short (a crash
//! mid-write) reads back as truncated, with every complete record before the cut.
//!
//! Records are bincode with fixed-width little-endian integers: a record is its frames' bytes
//! field by field (the frames' `#[repr(C)]` layout, which has no implicit padding) with a
//! one-byte tag before the optional command, so readers in other languages decode it with
//! the frames' own layout (`bridge_pybullet.log` does, into numpy arrays). The header is JSON
//! and carries everything a replay needs: the run's options and the resolved episode (object,
//! configuration, gravity), each whole.

use crate::provenance::Provenance;
use crate::run::{Run, RunOptions};
use inhand_model::Episode;
use inhand_model::config::SensingConfig;
use serde::{Deserialize, Serialize};
use std::io::{BufWriter, Read, Write};
use std::path::Path;

pub const LOG_MAGIC: &[u8; 8] = b"INHNDLOG";
/// Bump when [`LogRecord`] changes or [`LogHeader`] loses or changes a field (a new header
/// field with a default reads from older logs).
pub const LOG_VERSION: u32 = 6;
/// No record is this large; a larger length prefix is garbage.
const MAX_RECORD_BYTES: u32 = 1 << 20;

/// Who and what the episode was: the run's options and the episode they resolved to, each
/// whole (what `inhand replay` runs again from), and the names `summary.json` gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    pub frame_version: u32,
    pub run_id: String,
    /// The run's options as given (`inhand run`'s flags).
    pub options: RunOptions,
    /// What they resolved to: the object, task, noise, seed, configuration and gravity.
    pub episode: Episode,
    /// At a glance, named as in `summary.json`.
    pub sim: String,
    pub object: String,
    pub motion: String,
    pub pos_noise_m: f64,
    pub force_noise: f64,
    pub seed: u64,
    /// The sensor model the noise injector ran (`--sensor`, `[sensing]`, the white noise).
    pub sensing: SensingConfig,
    /// `--gravity` as given, and the world vector it was.
    pub gravity: String,
    pub gravity_m_s2: [f64; 3],
    /// The build the run's binaries came from, and the configuration's hash (unknown in a log
    /// written before they were recorded).
    #[serde(default)]
    pub provenance: Provenance,
}

impl LogHeader {
    /// The header of `run`'s log.
    pub fn of(run: &Run) -> Self {
        let episode = &run.episode;
        LogHeader {
            frame_version: inhand_frames::FRAME_VERSION,
            run_id: run.run_id.clone(),
            options: run.options.clone(),
            episode: episode.clone(),
            sim: run.sim().name().to_string(),
            object: episode.object.name.clone(),
            motion: episode.task.name().to_string(),
            pos_noise_m: episode.pos_noise_m,
            force_noise: episode.force_noise_n,
            seed: episode.seed,
            sensing: episode.sensing(),
            gravity: episode.gravity.to_string(),
            gravity_m_s2: episode.gravity.world_m_s2(),
            provenance: Provenance::of_build(&episode.config),
        }
    }
}

/// One cycle's record, as the sink joins it.
pub use inhand_roles::sink::LogRecord;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    #[error("log {file}: {message}")]
    Io { file: String, message: String },
    #[error("{file} is not an inhand episode log")]
    NotALog { file: String },
    #[error("log {file} has version {found}; this build reads version {LOG_VERSION}")]
    Version { file: String, found: u32 },
}

/// A log read back.
#[derive(Debug, Clone)]
pub struct LogContents {
    pub header: LogHeader,
    pub records: Vec<LogRecord>,
    /// True when the file ends inside a record.
    pub truncated: bool,
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding()
}

/// The episode log of a run directory; a path to a log file is that file. What every reader of
/// logs (replay, export) accepts for RUN_DIR.
pub fn log_path(run_dir_or_log: &Path) -> std::path::PathBuf {
    if run_dir_or_log.is_file() { run_dir_or_log.to_path_buf() } else { run_dir_or_log.join("episode.log") }
}

/// Writes a log as the episode goes.
pub struct LogWriter {
    file: BufWriter<std::fs::File>,
    name: String,
}

impl LogWriter {
    pub fn create(path: &Path, header: &LogHeader) -> Result<Self, LogError> {
        let name = path.display().to_string();
        let io = |e: std::io::Error| LogError::Io { file: name.clone(), message: e.to_string() };
        let mut file = BufWriter::with_capacity(1 << 17, std::fs::File::create(path).map_err(io)?);
        file.write_all(LOG_MAGIC).map_err(io)?;
        file.write_all(&LOG_VERSION.to_le_bytes()).map_err(io)?;
        let mut writer = Self { file, name: name.clone() };
        writer.write_chunk(&serde_json::to_vec(header).expect("plain data serialises"))?;
        writer.flush()?;
        Ok(writer)
    }

    /// Appends one record to the buffer ([`LogWriter::flush`] writes it to the file).
    pub fn append(&mut self, record: &LogRecord) -> Result<(), LogError> {
        self.write_chunk(&encode(record))
    }

    /// Writes what was appended to the file: the recorder does after each batch of cycles.
    pub fn flush(&mut self) -> Result<(), LogError> {
        let io = |e: std::io::Error| LogError::Io { file: self.name.clone(), message: e.to_string() };
        self.file.flush().map_err(io)
    }

    fn write_chunk(&mut self, bytes: &[u8]) -> Result<(), LogError> {
        let io = |e: std::io::Error| LogError::Io { file: self.name.clone(), message: e.to_string() };
        self.file.write_all(&(bytes.len() as u32).to_le_bytes()).map_err(io)?;
        self.file.write_all(bytes).map_err(io)
    }
}

fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    bincode::serde::encode_to_vec(value, config()).expect("plain data encodes")
}

/// Reads a log; a cut in the last record is reported as `truncated`, not as an error.
pub fn read_log(path: &Path) -> Result<LogContents, LogError> {
    let file = path.display().to_string();
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| LogError::Io { file: file.clone(), message: e.to_string() })?;
    if bytes.len() < 12 || &bytes[..8] != LOG_MAGIC {
        return Err(LogError::NotALog { file });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != LOG_VERSION {
        return Err(LogError::Version { file, found: version });
    }
    let mut chunks = Chunks { bytes: &bytes[12..] };
    let header: LogHeader = match chunks.next_chunk() {
        Some(Ok(chunk)) => serde_json::from_slice(chunk).map_err(|_| LogError::NotALog { file: file.clone() })?,
        _ => return Err(LogError::NotALog { file }),
    };
    let mut records = Vec::new();
    let mut truncated = false;
    while let Some(chunk) = chunks.next_chunk() {
        match chunk.ok().and_then(decode::<LogRecord>) {
            Some(record) => records.push(record),
            None => {
                truncated = true;
                break;
            }
        }
    }
    Ok(LogContents { header, records, truncated })
}

fn decode<T: for<'de> Deserialize<'de>>(chunk: &[u8]) -> Option<T> {
    let (value, used) = bincode::serde::decode_from_slice(chunk, config()).ok()?;
    (used == chunk.len()).then_some(value)
}

struct Chunks<'a> {
    bytes: &'a [u8],
}

impl<'a> Chunks<'a> {
    /// The next length-prefixed chunk; `Err` when the file ends inside it.
    fn next_chunk(&mut self) -> Option<Result<&'a [u8], ()>> {
        if self.bytes.is_empty() {
            return None;
        }
        if self.bytes.len() < 4 {
            self.bytes = &[];
            return Some(Err(()));
        }
        let len = u32::from_le_bytes(self.bytes[..4].try_into().expect("4 bytes"));
        if len > MAX_RECORD_BYTES || self.bytes.len() < 4 + len as usize {
            self.bytes = &[];
            return Some(Err(()));
        }
        let chunk = &self.bytes[4..4 + len as usize];
        self.bytes = &self.bytes[4 + len as usize..];
        Some(Ok(chunk))
    }
}

#[cfg(test)]
mod tests {
    //! A log reads back record for record; cut anywhere, it reads as truncated with every
    //! complete record before the cut, never as garbage; foreign files are refused.
    use super::*;
    use inhand_frames::{FingertipContact, FrameHeader, Pose, TrueContact};
    use inhand_frames::{GroundTruth, JointCommand, SimState};

    fn record(seq: u64) -> LogRecord {
        let header = FrameHeader { seq, sim_time_ns: seq * 1_000_000, ..FrameHeader::ZERO };
        let state = SimState {
            header,
            joint_angles_rad: [0.1 * seq as f64; 17],
            fingertips: [FingertipContact::NONE; 4],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        };
        let truth = GroundTruth {
            header,
            object_pose_world: Pose::IDENTITY,
            object_linear_velocity_m_s: [0.0; 3],
            object_angular_velocity_rad_s: [0.0; 3],
            contacts: [TrueContact::NONE; 4],
            finger_collisions: 0,
            non_tip_object_contacts: 0,
            object_fixed: 1,
            late_commands: 0,
            deadline_misses: 0,
            stale_steps: 0,
            step_lateness_ns: 0,
        };
        LogRecord { truth, state, sensed: state, command: None }
    }

    fn header() -> LogHeader {
        let run = RunOptions { run_id: Some("t".into()), ..RunOptions::default() }.resolve().expect("the defaults");
        LogHeader::of(&run)
    }

    #[test]
    fn a_log_reads_back_and_a_cut_log_reads_as_truncated() {
        let dir = std::env::temp_dir().join(format!("inhand-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("episode.log");
        let mut writer = LogWriter::create(&path, &header()).unwrap();
        for seq in 0..5 {
            writer.append(&record(seq)).unwrap();
        }
        drop(writer);
        let full = read_log(&path).unwrap();
        assert_eq!(full.header, header());
        assert_eq!(full.records, (0..5).map(record).collect::<Vec<_>>());
        assert!(!full.truncated);

        let bytes = std::fs::read(&path).unwrap();
        let record_len = (bytes.len() - 12) / 6; // roughly: header chunk + 5 records
        for cut in [bytes.len() - 1, bytes.len() - record_len / 2, bytes.len() - 3 * record_len / 2] {
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let part = read_log(&path).unwrap();
            assert!(part.truncated, "cut at {cut}");
            assert!(part.records.len() < 5);
            assert_eq!(part.records, (0..part.records.len() as u64).map(record).collect::<Vec<_>>());
        }
        std::fs::write(&path, b"not a log at all").unwrap();
        assert!(matches!(read_log(&path), Err(LogError::NotALog { .. })));
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// The bytes of a `#[repr(C)]` frame as it lies in memory.
    fn raw<T: Copy>(frame: &T) -> Vec<u8> {
        // SAFETY: frames are plain `#[repr(C)]` data without implicit padding (asserted in
        // `shared::frames`), so every byte is initialised.
        unsafe { std::slice::from_raw_parts((frame as *const T).cast::<u8>(), size_of::<T>()) }.to_vec()
    }

    #[test]
    fn a_record_is_its_frames_bytes_in_their_memory_layout() {
        let mut with_command = record(7);
        let header = FrameHeader { seq: 7, flags: 3, ..FrameHeader::ZERO };
        let command = JointCommand {
            header,
            target_joint_angles_rad: [0.25; 17],
            reference_pose_palm: Pose::IDENTITY,
            planned_force_n: [1.0, 2.0, 3.0, 4.0],
        };
        with_command.command = Some(command);
        let mut expected = [raw(&with_command.truth), raw(&with_command.state), raw(&with_command.sensed)].concat();
        let without = encode(&record(7));
        assert_eq!(without, [expected.clone(), vec![0]].concat(), "no command: a zero tag");
        expected.push(1);
        expected.extend(raw(&command));
        assert_eq!(encode(&with_command), expected);
    }
}
