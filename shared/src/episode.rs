//! What every component of a run is told: one argument set, shared by the launcher, the launch
//! scripts and every component binary, so that processes started one by one agree.

use crate::config::{ConfigError, InhandConfig};
use crate::object::{ObjectError, ObjectSpec};
use crate::task::Task;
use crate::transport::{TransportError, validate_run_id};
use std::path::PathBuf;
use std::time::Duration;

/// The arguments of one episode (every component accepts all of them).
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct EpisodeArgs {
    /// Object preset (sphere, cylinder, box) or an object FILE.toml.
    #[arg(long, default_value = "cylinder")]
    pub object: String,
    /// Task: translate-y, rotate-y or figure-eight.
    #[arg(long, default_value = "translate-y")]
    pub motion: String,
    /// Contact position noise σ_p, metres per axis.
    #[arg(long, default_value_t = 0.0)]
    pub pos_noise: f64,
    /// Contact force noise σ_f, newtons.
    #[arg(long, default_value_t = 0.0)]
    pub force_noise: f64,
    /// Seed of the noise injector.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Controller gains and episode timing (see `inhand config`).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// The arguments that place a component in a run.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The run id every process of one run shares (isolates its shared memory).
    #[arg(long)]
    pub run_id: String,
    /// Where the recorder writes the log, the summary and the plots.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// A peer silent this long is taken for dead.
    #[arg(long, default_value_t = 2000)]
    pub peer_timeout_ms: u64,
    /// How long to wait for every component to be up.
    #[arg(long, default_value_t = 20000)]
    pub startup_timeout_ms: u64,
    /// Step at wall-clock rate (`--rate`) with the latest command, instead of in lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Steps per second of wall time with `--realtime` (the step's simulated length stays
    /// `timing.step_s`: 1000 Hz with the default 1 ms is real time).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Busy-poll instead of blocking on events: for latency measurements on machines with a
    /// core per process to spare; never the default.
    #[arg(long)]
    pub spin: bool,
    /// Fault injection for robustness tests: the noise injector corrupts sensed states, or the
    /// controller its commands (after its guard), every `--inject-every` cycles.
    #[arg(long, value_enum, default_value = "none")]
    pub inject_fault: Fault,
    /// Cycles between two injected faults.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub inject_every: u64,
    /// The physics engine the run's simulator process runs (the recorder names it in the log
    /// and the summary).
    #[arg(long, value_enum, default_value = "rapier")]
    pub sim: Engine,
}

/// The simulator processes: rapier3d (`inhand-sim-rapier`) or PyBullet (`bridge-pybullet`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    Rapier,
    Pybullet,
}

impl Engine {
    pub fn name(self) -> &'static str {
        match self {
            Engine::Rapier => "rapier",
            Engine::Pybullet => "pybullet",
        }
    }

    /// The simulator process of this engine, for messages.
    pub fn binary(self) -> &'static str {
        match self {
            Engine::Rapier => "inhand-sim-rapier",
            Engine::Pybullet => "bridge-pybullet",
        }
    }
}

/// A fault to inject (`--inject-fault`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Fault {
    None,
    /// A NaN force in a sensed state.
    NanState,
    /// An extra copy of a sensed state under another run's tag.
    ForeignState,
    /// A sensed state sent twice.
    RepeatState,
    /// A NaN joint target in a command.
    NanCommand,
    /// A joint target outside its limits in a command.
    OutOfRangeCommand,
}

impl Fault {
    pub fn name(self) -> String {
        use clap::ValueEnum;
        self.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default()
    }
}

/// Bad episode arguments: each names what is wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    #[error(transparent)]
    Object(#[from] ObjectError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Run(#[from] TransportError),
    #[error("--motion {0:?} is not one of translate-y, rotate-y, figure-eight")]
    UnknownTask(String),
    #[error("{flag} {value}: must be a finite number ≥ 0 (and at most {max})")]
    BadNoise { flag: &'static str, value: f64, max: f64 },
    #[error("--peer-timeout-ms and --startup-timeout-ms must be 1 … 600000")]
    BadTimeout,
    #[error("--rate {0}: must be a number of steps per second in 1 … 10000")]
    BadRate(f64),
}

/// The validated episode.
#[derive(Debug, Clone)]
pub struct Episode {
    pub object: ObjectSpec,
    pub task: Task,
    pub pos_noise_m: f64,
    pub force_noise_n: f64,
    pub seed: u64,
    pub config: InhandConfig,
}

impl EpisodeArgs {
    /// Checks every argument; the error names the first bad one.
    pub fn resolve(&self) -> Result<Episode, EpisodeError> {
        let task = Task::from_name(&self.motion).ok_or_else(|| EpisodeError::UnknownTask(self.motion.clone()))?;
        for (flag, value, max) in [("--pos-noise", self.pos_noise, 0.05), ("--force-noise", self.force_noise, 10.0)] {
            if !(value.is_finite() && (0.0..=max).contains(&value)) {
                return Err(EpisodeError::BadNoise { flag, value, max });
            }
        }
        let object = ObjectSpec::resolve(&self.object)?;
        let config = match &self.config {
            Some(path) => InhandConfig::from_toml_file(path)?,
            None => InhandConfig::default(),
        };
        Ok(Episode {
            object,
            task,
            pos_noise_m: self.pos_noise,
            force_noise_n: self.force_noise,
            seed: self.seed,
            config,
        })
    }
}

impl RunArgs {
    /// A lockstep, blocking run with generous timeouts (tests and benches in one process).
    pub fn lockstep(run_id: String, out: PathBuf) -> Self {
        Self {
            run_id,
            out,
            peer_timeout_ms: 20_000,
            startup_timeout_ms: 20_000,
            realtime: false,
            rate: 1000.0,
            spin: false,
            inject_fault: Fault::None,
            inject_every: 100,
            sim: Engine::Rapier,
        }
    }

    pub fn validate(&self) -> Result<(), EpisodeError> {
        validate_run_id(&self.run_id)?;
        for ms in [self.peer_timeout_ms, self.startup_timeout_ms] {
            if !(1..=600_000).contains(&ms) {
                return Err(EpisodeError::BadTimeout);
            }
        }
        if !(self.rate.is_finite() && (1.0..=10_000.0).contains(&self.rate)) {
            return Err(EpisodeError::BadRate(self.rate));
        }
        Ok(())
    }

    pub fn peer_timeout(&self) -> Duration {
        Duration::from_millis(self.peer_timeout_ms)
    }

    pub fn startup_timeout(&self) -> Duration {
        Duration::from_millis(self.startup_timeout_ms)
    }

    /// Whether the fault `kind` is to be injected at cycle `seq`.
    pub fn inject(&self, kind: Fault, seq: u64) -> bool {
        self.inject_fault == kind && seq > 0 && seq.is_multiple_of(self.inject_every)
    }

    /// The wall-clock period of a real-time step.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.rate)
    }
}

/// The command line of every component binary: where it runs and what episode. All
/// components take the same arguments, so a launch script can pass one set to all.
#[derive(Debug, clap::Parser)]
#[command(version)]
pub struct ComponentArgs {
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub episode: EpisodeArgs,
}

/// The `main` of a component binary: parse, validate, run `body`, and turn any error into one
/// line on stderr and exit code 1 (2 for bad arguments).
pub fn component_main(
    binary: &'static str,
    about: &'static str,
    body: impl FnOnce(&Episode, &RunArgs) -> Result<(), Box<dyn std::error::Error>>,
) -> std::process::ExitCode {
    use clap::{CommandFactory, FromArgMatches};
    crate::logging::init();
    let matches = ComponentArgs::command().name(binary).about(about).get_matches();
    let args = match ComponentArgs::from_arg_matches(&matches) {
        Ok(args) => args,
        Err(e) => e.exit(),
    };
    let episode = match args.run.validate().and_then(|()| args.episode.resolve()) {
        Ok(episode) => episode,
        Err(e) => {
            eprintln!("{binary}: error: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    match body(&episode, &args.run) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{binary}: error: {e}");
            std::process::ExitCode::from(1)
        }
    }
}
