//! `inhand export video` and `inhand export frame`: an episode log as an animated GIF, or one
//! moment of it as a PNG, drawn by `inhand-picture` from the log's ground truth (the hand at
//! its joint angles, the object at its true pose, the contacts and force arrows).

use crate::ExportError;
use inhand_picture::video::{Gif, write_png};
use inhand_picture::{Moment, Painter};
use inhand_runtime::log::{LogContents, LogRecord, read_log};
use std::path::{Path, PathBuf};

/// How a video is drawn.
#[derive(Debug, Clone, Copy)]
pub struct VideoOptions {
    /// Frames per second of the video.
    pub fps: f64,
    /// Simulated seconds per second of video (1: real time; 0.25: four times slower).
    pub speed: f64,
    pub width: usize,
    pub height: usize,
}

impl Default for VideoOptions {
    fn default() -> Self {
        Self { fps: 25.0, speed: 1.0, width: inhand_picture::WIDTH, height: inhand_picture::HEIGHT }
    }
}

/// What a picture export wrote.
#[derive(Debug, Clone)]
pub struct Pictures {
    pub path: PathBuf,
    pub frames: usize,
    pub bytes: u64,
}

fn moment(record: &LogRecord) -> Moment<'_> {
    Moment { state: &record.state, truth: &record.truth, command: record.command.as_ref() }
}

fn painter(contents: &LogContents, width: usize, height: usize) -> Result<Painter, ExportError> {
    Painter::new(&contents.header.episode.object.shape, width, height).map_err(|e| ExportError::Picture(e.to_string()))
}

fn written(path: PathBuf, frames: usize) -> Pictures {
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    Pictures { path, frames, bytes }
}

/// The records a video of `options` shows: one per frame, the first at or after each frame's
/// simulated time.
pub fn frame_records<'a>(records: &'a [LogRecord], options: &VideoOptions) -> Vec<&'a LogRecord> {
    let step_ns = options.speed / options.fps * 1e9;
    let mut chosen = Vec::new();
    let mut next = 0.0;
    for record in records {
        if record.truth.header.sim_time_ns as f64 >= next {
            chosen.push(record);
            next += step_ns;
            while (record.truth.header.sim_time_ns as f64) >= next {
                next += step_ns;
            }
        }
    }
    chosen
}

/// Writes `RUN_DIR/episode.log` as an animated GIF to `out`, default `RUN_DIR/episode.gif`.
pub fn export_video(run_dir: &Path, out: Option<&Path>, options: &VideoOptions) -> Result<Pictures, ExportError> {
    if !(options.fps > 0.0 && options.fps <= 100.0 && options.speed > 0.0 && options.speed.is_finite()) {
        return Err(ExportError::Picture(format!(
            "--fps {} --speed {}: the rate must be above 0 and at most 100 frames/s, the speed above 0",
            options.fps, options.speed
        )));
    }
    let log = inhand_runtime::log::log_path(run_dir);
    let contents = read_log(&log)?;
    let painter = painter(&contents, options.width, options.height)?;
    let path = out.map_or_else(|| log.with_file_name("episode.gif"), Path::to_path_buf);
    let io = |e: inhand_picture::video::WriteError| ExportError::Io { file: e.file, message: e.message };
    let mut gif = Gif::create(&path, options.width, options.height, options.fps).map_err(io)?;
    let records = frame_records(&contents.records, options);
    for record in &records {
        gif.add(&painter.paint(moment(record))).map_err(io)?;
    }
    gif.finish().map_err(io)?;
    Ok(written(path, records.len()))
}

/// Writes the moment of `RUN_DIR/episode.log` at simulated time `at_s` (the last record if the
/// episode is shorter) as a PNG to `out`, default `RUN_DIR/frame.png`.
pub fn export_frame(
    run_dir: &Path,
    at_s: f64,
    out: Option<&Path>,
    width: usize,
    height: usize,
) -> Result<Pictures, ExportError> {
    let log = inhand_runtime::log::log_path(run_dir);
    let contents = read_log(&log)?;
    let painter = painter(&contents, width, height)?;
    let at_ns = (at_s.max(0.0) * 1e9) as u64;
    let record = contents
        .records
        .iter()
        .find(|r| r.truth.header.sim_time_ns >= at_ns)
        .or(contents.records.last())
        .ok_or_else(|| ExportError::Picture(format!("{}: the log holds no cycle", log.display())))?;
    let path = out.map_or_else(|| log.with_file_name("frame.png"), Path::to_path_buf);
    write_png(&path, &painter.paint(moment(record)), width, height)
        .map_err(|e| ExportError::Io { file: e.file, message: e.message })?;
    Ok(written(path, 1))
}
