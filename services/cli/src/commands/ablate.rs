//! `inhand ablate`: the ablation's rows, or (`--factorial`) the factorial's cells.

use super::{StudyArgs, batch_of, part_written, user_or_run_error};
use inhand_launcher::bad_input::BadInput;
use inhand_model::config::InhandConfig;
use inhand_studies::shard::Merged;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.help("Output directory (default runs/ablation)")),
    mut_arg("json", |a| a.help("Print ablation.json on the last line of standard output"))
)]
pub struct AblateCommand {
    /// Episodes per noise level (the paper: 10).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// The rows to run, comma-separated (default: paper, paper+opposition-blend,
    /// paper+spacing-guard, paper+contact-filter, paper+force-filter, paper+adaptive-grip,
    /// inhand); also inhand-opposition-blend, inhand-spacing-guard, inhand-contact-filter,
    /// inhand-force-filter, inhand-adaptive-grip (inhand's controller with that one change
    /// taken back).
    #[arg(long, value_delimiter = ',')]
    pub variants: Vec<String>,
    /// A config file every row's key is set over (e.g. other timing).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Skip the friction × spread map of where the paper's planner works.
    #[arg(long)]
    pub no_map: bool,
    /// Instead of the rows, the factorial over what the paper leaves open: the reading of u
    /// (accumulate, offset) × the force reading (normal, total) × when the force branch starts
    /// (grasp, release) × the engine (rapier, mujoco-elliptic, mujoco-pyramidal) × the
    /// fingertips' spread (20, 22, 34 mm), the paper preset at σ_p 0.5 cm and σ_f 0.3 N.
    #[arg(long)]
    pub factorial: bool,
    /// The factorial's episodes per cell (the same seeds 1 … N in every cell).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub cell_runs: u32,
    /// The factorial's engines, comma-separated (default: all three); with --sensitivity,
    /// rapier, pybullet or mujoco (default: rapier, mujoco).
    #[arg(long, value_delimiter = ',')]
    pub engines: Vec<String>,
    /// Instead of the rows, the sensitivity study: every continuous key of the inhand preset's
    /// controller at ×0.8 and ×1.2 over the nine default episodes (seed 1), on each engine,
    /// ideal and `--sensor realistic`; writes sensitivity.json, .md and .svg.
    #[arg(long, conflicts_with = "factorial")]
    pub sensitivity: bool,
    /// With --sensitivity: only these keys, comma-separated (default: all).
    #[arg(long, value_delimiter = ',', requires = "sensitivity")]
    pub keys: Vec<String>,
    #[command(flatten)]
    pub study: StudyArgs,
}

pub fn ablate(args: AblateCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    if args.factorial {
        return factorial(args, merged);
    }
    if args.sensitivity {
        return sensitivity(args, merged);
    }
    let variants = if args.variants.is_empty() {
        inhand_studies::ablate::VARIANTS.into_iter().filter(|v| v.default).collect()
    } else {
        let names: Vec<&str> = inhand_studies::ablate::VARIANTS.iter().map(|v| v.name).collect();
        args.variants
            .iter()
            .map(|name| {
                inhand_studies::ablate::variant(name)
                    .ok_or_else(|| BadInput::rule(format!("--variants {name}: not one of {}", names.join(", "))))
            })
            .collect::<Result<_, _>>()?
    };
    if let Some(config) = &args.config {
        InhandConfig::from_toml_file(config).map_err(BadInput::cause)?;
    }
    let plan = inhand_studies::ablate::AblationPlan {
        out: args.study.out_or("runs/ablation"),
        runs: args.runs as usize,
        jobs: args.study.jobs(),
        variants,
        base_file: args.config,
        map: !args.no_map,
    };
    let Some(report) =
        inhand_studies::ablate::run(&plan, batch_of(args.study.shard, merged)).map_err(user_or_run_error)?
    else {
        part_written(args.study.shard, &plan.out);
        return Ok(());
    };
    eprintln!("{}", inhand_studies::ablate::table(&report));
    eprintln!(
        "{} episodes in {:.0} s -> {}",
        report.rows.iter().map(|r| r.episodes).sum::<usize>(),
        report.wall_s,
        plan.out.display()
    );
    args.study.print_json(&report)
}

/// `inhand ablate --factorial`: the cells' episodes, or a part of them, or merged parts.
fn factorial(args: AblateCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    if !args.variants.is_empty() {
        return Err(BadInput::rule("--factorial: its cells are fixed; --variants names the other table's rows").into());
    }
    if let Some(config) = &args.config {
        InhandConfig::from_toml_file(config).map_err(BadInput::cause)?;
    }
    let engines: Vec<&str> = args.engines.iter().map(String::as_str).collect();
    let plan = inhand_studies::ablate::factorial::FactorialPlan {
        out: args.study.out_or("runs/ablation"),
        runs_per_cell: args.cell_runs as usize,
        jobs: args.study.jobs(),
        cells: inhand_studies::ablate::factorial::cells(&engines).map_err(user_or_run_error)?,
        base_file: args.config,
    };
    let Some(report) =
        inhand_studies::ablate::factorial::run(&plan, batch_of(args.study.shard, merged)).map_err(user_or_run_error)?
    else {
        part_written(args.study.shard, &plan.out);
        return Ok(());
    };
    eprintln!("{}", inhand_studies::ablate::factorial::table(&report));
    eprintln!(
        "{} episodes in {:.0} s -> {}",
        report.rows.iter().map(|r| r.runs).sum::<usize>(),
        report.wall_s,
        plan.out.display()
    );
    args.study.print_json(&report)
}

/// `inhand ablate --sensitivity`: each continuous key at ×0.8 and ×1.2, the episodes it flips.
fn sensitivity(args: AblateCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    use inhand_frames::component::Engine;
    if !args.variants.is_empty() {
        return Err(BadInput::rule(
            "--sensitivity: its changes are every key's; --variants names the other table's rows",
        )
        .into());
    }
    if let Some(config) = &args.config {
        InhandConfig::from_toml_file(config).map_err(BadInput::cause)?;
    }
    let engines = if args.engines.is_empty() {
        vec![Engine::Rapier, Engine::Mujoco]
    } else {
        let names: Vec<&str> = Engine::ALL.iter().map(|e| e.name()).collect();
        args.engines
            .iter()
            .map(|name| {
                Engine::ALL
                    .into_iter()
                    .find(|e| e.name() == name)
                    .ok_or_else(|| BadInput::rule(format!("--engines {name}: not one of {}", names.join(", "))))
            })
            .collect::<Result<_, _>>()?
    };
    let plan = inhand_studies::ablate::sensitivity::SensitivityPlan {
        out: args.study.out_or("runs/sensitivity"),
        jobs: args.study.jobs(),
        engines,
        keys: args.keys,
        base_file: args.config,
    };
    let Some(report) = inhand_studies::ablate::sensitivity::run(&plan, batch_of(args.study.shard, merged))
        .map_err(user_or_run_error)?
    else {
        part_written(args.study.shard, &plan.out);
        return Ok(());
    };
    eprintln!("{}", inhand_studies::ablate::sensitivity::table(&report));
    eprintln!("{} episodes in {:.0} s -> {}", report.runs, report.wall_s, plan.out.display());
    args.study.print_json(&report)
}
