//! `inhand export mcap`: a run as an MCAP recording.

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
