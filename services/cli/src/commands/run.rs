//! `inhand run`: one episode as four processes, its summary's line.

use super::export::{export_mcap, export_video};
use super::user_or_run_error;
use inhand_launcher::bad_input::BadInput;
use inhand_runtime::RunOptions;

#[derive(Debug, clap::Args)]
pub struct RunCommand {
    #[command(flatten)]
    pub options: RunOptions,
    /// Also write DIR/episode.mcap (as `inhand export mcap`) after the episode.
    #[arg(long)]
    pub mcap: bool,
    /// Also write DIR/episode.gif (as `inhand export video`, real time at 25 frames/s) after
    /// the episode.
    #[arg(long)]
    pub video: bool,
    /// Print the summary as JSON on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: RunCommand) -> anyhow::Result<()> {
    // Everything is checked before any process starts.
    let run = args.options.resolve().map_err(BadInput::cause)?;
    let out = run.out.clone();
    let launched = inhand_launcher::launcher::launch_run(&run);
    // The recording and the video are written for a failed episode too: its log holds what happened.
    if out.join("episode.log").is_file() {
        if args.mcap {
            after_the_run("--mcap", export_mcap(&out, None), &launched)?;
        }
        if args.video {
            let options = inhand_export::video::VideoOptions::default();
            after_the_run("--video", export_video(&out, None, &options), &launched)?;
        }
    }
    let summary = launched.map_err(user_or_run_error)?;
    let o = &summary.outcome;
    eprintln!(
        "{} {}: {}, final error {:.3}, max tracking error {:.3}, rms {:.3}; {} cycles in {:.2} s -> {}",
        summary.object,
        summary.motion,
        match o.failure {
            Some(failure) => format!("failed ({})", failure.name()),
            None if o.success => "success".to_string(),
            None => "failed (final error above the bound)".to_string(),
        },
        o.final_error_ratio,
        o.max_tracking_error_ratio,
        o.rms_tracking_error_ratio,
        o.cycles,
        summary.wall_s,
        out.display()
    );
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

/// What an export after the run did: its error is the command's when the run succeeded; after a
/// failed run the run's own failure is the error to report, and the export's is only printed.
fn after_the_run<T>(flag: &str, exported: anyhow::Result<()>, launched: &Result<T, impl Sized>) -> anyhow::Result<()> {
    match (exported, launched) {
        (Err(e), Ok(_)) => Err(e),
        (Err(e), Err(_)) => {
            eprintln!("inhand: {flag}: {e:#}");
            Ok(())
        }
        (Ok(()), _) => Ok(()),
    }
}
