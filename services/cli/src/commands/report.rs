//! `inhand report`: the paper's evaluation rerun, its page.

use super::user_or_run_error;
use inhand_launcher::bad_input::BadInput;
use inhand_launcher::batch::default_jobs;
use inhand_model::config::Reference;
use inhand_studies::settings::Settings;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct ReportCommand {
    /// Output directory.
    #[arg(long, default_value = "runs/report")]
    pub out: PathBuf,
    /// Episodes per sweep level (the paper: 10).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// Episodes run in parallel (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: Option<u32>,
    /// The controller (the sweeps' `--reference` defaults to the paper's step).
    #[command(flatten)]
    pub settings: Settings,
}

pub fn report(args: ReportCommand) -> anyhow::Result<()> {
    // The figures run with the settings as given, the sweeps with the paper's step by default.
    let step = args.settings.or_reference(Reference::Step);
    for settings in [&args.settings, &step] {
        settings.resolve().map_err(BadInput::cause)?;
    }
    let plan = inhand_studies::report::ReportPlan {
        out: args.out,
        runs: args.runs as usize,
        jobs: args.jobs.map_or_else(default_jobs, |j| j as usize),
        settings: args.settings,
    };
    let page = inhand_studies::report::run(&plan).map_err(user_or_run_error)?;
    println!("{}", page.display());
    Ok(())
}
