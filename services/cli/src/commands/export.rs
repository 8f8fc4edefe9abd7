//! `inhand export mcap`: a run as an MCAP recording; `inhand export video` and `inhand export
//! frame`: a run as an animated GIF, or one moment of it as a PNG.

use clap::Subcommand;
use inhand_launcher::bad_input::BadInput;
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum ExportCommand {
    /// An MCAP recording with Foxglove's protobuf schemas, in simulated time: the hand's links,
    /// the object (true and sensed) as frame transforms; a 3-D scene per cycle (the hand, the
    /// object, contact points, force arrows); joints, forces, phase and the summary as JSON
    /// channels; the URDF as an attachment.
    Mcap {
        /// A run's output directory (or its episode.log).
        run_dir: PathBuf,
        /// The recording (default RUN_DIR/episode.mcap).
        #[arg(short = 'o', long)]
        out: Option<PathBuf>,
    },
    /// An animated GIF of the episode, drawn from the log's ground truth on the CPU (the same
    /// picture on every engine): the hand at its joint angles, the object at its true pose,
    /// true contacts (green, with their normals), sensed contacts with the sensed force (blue)
    /// and the planned force (red).
    Video {
        /// A run's output directory (or its episode.log).
        run_dir: PathBuf,
        /// The video (default RUN_DIR/episode.gif).
        #[arg(short = 'o', long)]
        out: Option<PathBuf>,
        /// Frames per second.
        #[arg(long, default_value_t = 25.0)]
        fps: f64,
        /// Simulated seconds per second of video (0.25: four times slower than real time).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        #[command(flatten)]
        size: Size,
    },
    /// One moment of the episode as a PNG, drawn as `inhand export video` draws its frames.
    Frame {
        /// A run's output directory (or its episode.log).
        run_dir: PathBuf,
        /// Simulated time of the moment, in seconds (the last cycle if the episode is shorter).
        #[arg(long, default_value_t = 1.5)]
        at: f64,
        /// The picture (default RUN_DIR/frame.png).
        #[arg(short = 'o', long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        size: Size,
    },
}

/// A picture's size in pixels.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct Size {
    #[arg(long, default_value_t = inhand_export::video::VideoOptions::default().width)]
    pub width: usize,
    #[arg(long, default_value_t = inhand_export::video::VideoOptions::default().height)]
    pub height: usize,
}

/// `inhand export video`.
pub fn export_video(
    run_dir: &std::path::Path,
    out: Option<&std::path::Path>,
    options: &inhand_export::video::VideoOptions,
) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let written = inhand_export::video::export_video(run_dir, out, options).map_err(BadInput::cause)?;
    eprintln!(
        "{}: {} frames, {:.1} MB in {:.2} s",
        written.path.display(),
        written.frames,
        written.bytes as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `inhand export frame`.
pub fn export_frame(
    run_dir: &std::path::Path,
    at: f64,
    out: Option<&std::path::Path>,
    size: Size,
) -> anyhow::Result<()> {
    let written =
        inhand_export::video::export_frame(run_dir, at, out, size.width, size.height).map_err(BadInput::cause)?;
    eprintln!("{}: {:.0} kB", written.path.display(), written.bytes as f64 / 1e3);
    Ok(())
}

pub fn export_mcap(run_dir: &std::path::Path, out: Option<&std::path::Path>) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let written = inhand_export::export_run(run_dir, out).map_err(BadInput::cause)?;
    eprintln!(
        "{}: {} messages, {:.1} MB in {:.2} s",
        written.path.display(),
        written.messages,
        written.bytes as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
