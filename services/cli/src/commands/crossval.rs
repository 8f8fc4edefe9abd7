//! `inhand crossval`: the same episodes on every engine, compared.

use super::user_or_run_error;
use inhand_launcher::bad_input::BadInput;
use inhand_studies::settings::Settings;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct CrossvalCommand {
    /// Output directory.
    #[arg(long, default_value = "runs/crossval")]
    pub out: PathBuf,
    /// Objects (presets or FILE.toml), comma-separated or repeated.
    #[arg(long = "object", value_delimiter = ',', default_values_t = inhand_studies::crossval::DEFAULT_OBJECTS.map(String::from))]
    pub objects: Vec<String>,
    /// Motions, comma-separated or repeated.
    #[arg(long = "motion", value_delimiter = ',', default_values_t = inhand_studies::crossval::DEFAULT_MOTIONS.map(String::from))]
    pub motions: Vec<String>,
    /// Engines, comma-separated or repeated (at least two).
    #[arg(long = "engines", value_delimiter = ',', value_enum, default_values_t = inhand_runtime::Engine::DISTINCT)]
    pub engines: Vec<inhand_runtime::Engine>,
    /// The seed of every episode.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub settings: Settings,
    /// Episodes at once (1 keeps the engines' loop rates comparable).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: u32,
    /// Print crossval.json on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

pub fn crossval(args: CrossvalCommand) -> anyhow::Result<()> {
    // Every episode's input is checked before any process starts.
    for object in &args.objects {
        for motion in &args.motions {
            args.settings.episode(object, motion, (0.0, 0.0), args.seed).resolve().map_err(BadInput::cause)?;
        }
    }
    let mut engines = Vec::new();
    for engine in &args.engines {
        if !engines.contains(engine) {
            engines.push(*engine);
        }
    }
    if engines.len() < 2 {
        return Err(BadInput::rule(format!(
            "--engines: {} distinct engine{} given ({}); crossval compares two or more",
            engines.len(),
            if engines.len() == 1 { "" } else { "s" },
            engines.iter().map(|e| e.name()).collect::<Vec<_>>().join(", ")
        ))
        .into());
    }
    if let Some(&python) = engines.iter().find(|e| e.is_python()) {
        inhand_launcher::launcher::require_bridge(python).map_err(user_or_run_error)?;
    }
    std::fs::create_dir_all(&args.out).map_err(|e| BadInput::input(format!("--out {}", args.out.display()), e))?;
    let plan = inhand_studies::crossval::CrossvalPlan {
        out: args.out.clone(),
        objects: args.objects,
        motions: args.motions,
        engines,
        seed: args.seed,
        settings: args.settings,
        jobs: args.jobs as usize,
    };
    let report = inhand_studies::crossval::run(&plan).map_err(user_or_run_error)?;
    eprintln!("{}", inhand_studies::crossval::table(&report));
    eprintln!("-> {}", args.out.display());
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}
