//! A run, defined once: [`RunOptions`] holds every option of one episode and of the run that
//! executes it. `inhand run` and every component binary flatten it into their command line,
//! [`RunOptions::to_args`] turns it back into a child's arguments, and [`RunOptions::resolve`]
//! is the one place that validates it, so that processes started one by one agree. The options
//! are serde too (keys named as the flags, with underscores): the episode log's header and
//! `summary.json` store them whole.

use crate::controller_choice::ControllerChoice;
use crate::service::Events;
use inhand_frames::component::Engine;
use inhand_model::Episode;
use inhand_model::config::{ConfigError, InhandConfig, Preset, Reference, SensorPreset};
use inhand_model::gravity::Gravity;
use inhand_model::object::{ObjectError, ObjectSpec};
use inhand_model::task::Task;
use std::path::PathBuf;
use std::time::Duration;

/// What an episode computes: object, motion, noise, seed and the controller's config.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(feature = "clap", command(allow_negative_numbers = true))]
#[serde(default)]
pub struct EpisodeArgs {
    /// Object preset (sphere, cylinder, box) or an object FILE.toml.
    #[cfg_attr(feature = "clap", arg(long, default_value = "cylinder"))]
    pub object: String,
    /// Task: translate-y, rotate-y or figure-eight.
    #[cfg_attr(feature = "clap", arg(long, default_value = "translate-y"))]
    pub motion: String,
    /// Contact position noise σ_p, metres per axis.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.0))]
    pub pos_noise: f64,
    /// Contact force noise σ_f, newtons.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0.0))]
    pub force_noise: f64,
    /// Seed of the noise injector.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1))]
    pub seed: u64,
    #[cfg_attr(feature = "clap", command(flatten))]
    #[serde(flatten)]
    pub settings: Settings,
}

impl Default for EpisodeArgs {
    fn default() -> Self {
        Self {
            object: "cylinder".into(),
            motion: "translate-y".into(),
            pos_noise: 0.0,
            force_noise: 0.0,
            seed: 1,
            settings: Settings::default(),
        }
    }
}

/// The configuration an episode runs with: a preset, a file over it, the reference's shape,
/// the sensor and gravity. The commands that run many episodes take it once for all of them.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(default)]
pub struct Settings {
    /// Controller gains and episode timing over the preset's (see `inhand config`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub config: Option<PathBuf>,
    /// The configuration the file's keys override: `inhand` (this project's controller) or
    /// `paper` (what the paper specifies, with step references).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "inhand"))]
    pub preset: Preset,
    /// Shape of the translate-y and rotate-y references (default: the configuration's
    /// `timing.reference`; in the sweeps, the paper's step).
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub reference: Option<Reference>,
    /// The tactile sensor the noise injector models (its `[sensing]` table, under the
    /// `--config` file's keys); `--pos-noise`/`--force-noise`, when given, set its white noise.
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub sensor: Option<SensorPreset>,
    /// Where gravity points, relative to the hand: axis (along the object's axis), palm-down,
    /// palm-up, thumb-down, thumb-up (along the contact normals), sideways, or a world vector
    /// X,Y,Z in m/s².
    #[cfg_attr(feature = "clap", arg(long, default_value = "axis", value_parser = clap::builder::ValueParser::new(<Gravity as std::str::FromStr>::from_str)))]
    pub gravity: Gravity,
}

impl Settings {
    /// The configuration every episode of these settings runs with, or the file's error.
    pub fn resolve(&self) -> Result<InhandConfig, ConfigError> {
        InhandConfig::load_with(self.preset, self.sensor, self.config.as_deref(), self.reference)
    }

    /// These settings with `reference` where they name none (the sweeps' default: the step).
    pub fn or_reference(&self, reference: Reference) -> Self {
        Self { reference: Some(self.reference.unwrap_or(reference)), ..self.clone() }
    }

    /// One episode of these settings.
    pub fn episode(&self, object: &str, motion: &str, noise: (f64, f64), seed: u64) -> EpisodeArgs {
        EpisodeArgs {
            object: object.into(),
            motion: motion.into(),
            pos_noise: noise.0,
            force_noise: noise.1,
            seed,
            settings: self.clone(),
        }
    }
}

/// Every option of one run: the episode and how the run executes it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[cfg_attr(feature = "clap", command(allow_negative_numbers = true))]
#[serde(default)]
pub struct RunOptions {
    #[cfg_attr(feature = "clap", command(flatten))]
    #[serde(flatten)]
    pub episode: EpisodeArgs,
    /// The physics engine of the run's simulator process.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "rapier"))]
    pub sim: Engine,
    /// The run id every process of one run shares (isolates its shared memory); `inhand run`
    /// makes a fresh one, a component started by hand must be given it.
    #[cfg_attr(feature = "clap", arg(long))]
    pub run_id: Option<String>,
    /// Where the recorder writes the log, the summary and the plots (default
    /// runs/OBJECT-MOTION-SEED).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: Option<PathBuf>,
    /// A peer silent this long is taken for dead.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 2000))]
    pub peer_timeout_ms: u64,
    /// How long to wait for every component to be up.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 20000))]
    pub startup_timeout_ms: u64,
    /// Step at wall-clock rate (`--rate`) with the latest command, instead of in lockstep; the
    /// summary adds deadline misses, late commands and the step jitter.
    #[cfg_attr(feature = "clap", arg(long))]
    pub realtime: bool,
    /// Steps per second of wall time with `--realtime` (the step's simulated length stays
    /// `timing.step_s`: 1000 Hz with the default 1 ms is real time).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1000.0))]
    pub rate: f64,
    /// Busy-poll instead of blocking on events: for latency measurements on machines with a
    /// core per process to spare; never the default.
    #[cfg_attr(feature = "clap", arg(long))]
    pub spin: bool,
    /// The wake-up events of the run's processes: `futex` (a semaphore in shared memory; the
    /// default) or `socket` (iceoryx2's standard `ipc` service: for a tool of another language
    /// that joins the run speaking iceoryx2 itself).
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub events: Option<Events>,
    /// Where the launcher puts the run's processes (components ignore it): `core`, the control
    /// path on a core of its own and the recorder on another idle one, if any (the default in
    /// lockstep: the loop is serial, and a hand-over on a running core is cheaper than waking
    /// an idle one); `split`, the control path on the last
    /// core and the recorder on the first; `free`, wherever the scheduler likes (the default in
    /// real time).
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub placement: Option<Placement>,
    /// Fault injection for robustness tests: the noise injector corrupts sensed states, or the
    /// controller its commands (after its guard), every `--inject-every` cycles.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "none"))]
    pub inject_fault: Fault,
    /// Cycles between two injected faults.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..)))]
    pub inject_every: u64,
    /// The controller process plays the commands of this episode log, cycle by cycle, instead
    /// of computing them (`inhand replay --open-loop`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub play_commands: Option<PathBuf>,
    /// Who answers the sensed states: `inhand` (the controller process), `python:MODULE:CLASS`
    /// (your class, MODULE a module on the Python path or a .py file, run by the bridge's
    /// Python as the controller process), or `external` (no process is started: a program
    /// joins the run under its id, as the Gymnasium environment does).
    #[cfg_attr(feature = "clap", arg(long, default_value = "inhand"))]
    pub controller: ControllerChoice,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            episode: EpisodeArgs::default(),
            sim: Engine::Rapier,
            run_id: None,
            out: None,
            peer_timeout_ms: 2000,
            startup_timeout_ms: 20000,
            realtime: false,
            rate: 1000.0,
            spin: false,
            events: None,
            placement: None,
            inject_fault: Fault::None,
            inject_every: 100,
            play_commands: None,
            controller: ControllerChoice::Inhand,
        }
    }
}

/// A fault to inject (`--inject-fault`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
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
    /// The command-line spelling.
    pub fn name(self) -> &'static str {
        match self {
            Fault::None => "none",
            Fault::NanState => "nan-state",
            Fault::ForeignState => "foreign-state",
            Fault::RepeatState => "repeat-state",
            Fault::NanCommand => "nan-command",
            Fault::OutOfRangeCommand => "out-of-range-command",
        }
    }
}

/// Which fault to inject, and how often (`--inject-fault`, `--inject-every`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultPlan {
    pub fault: Fault,
    pub every: u64,
}

impl FaultPlan {
    /// Whether the fault `kind` is to be injected at cycle `seq` (the first included).
    pub fn at(&self, kind: Fault, seq: u64) -> bool {
        self.fault == kind && seq.is_multiple_of(self.every)
    }
}

/// Bad run options: each names what is wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    #[error(transparent)]
    Object(#[from] ObjectError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    RunId(#[from] RunIdError),
    #[error("--run-id is required: every component of one run must be given the same id")]
    NoRunId,
    #[error("--motion {0:?} is not one of translate-y, rotate-y, figure-eight")]
    UnknownTask(String),
    #[error("{flag} {value}: must be a finite number ≥ 0 (and at most {max})")]
    BadNoise { flag: &'static str, value: f64, max: f64 },
    #[error("--peer-timeout-ms and --startup-timeout-ms must be 1 … 600000")]
    BadTimeout,
    #[error("--rate {0}: must be a number of steps per second in 1 … 10000")]
    BadRate(f64),
    #[error("--rate applies only with --realtime")]
    RateWithoutRealtime,
    #[error("--realtime: {0} steps in lockstep only (use --sim rapier for real time)")]
    RealtimeOnPython(&'static str),
    #[error("engine.friction_cone = \"pyramidal\": {0} has no pyramidal cones, only MuJoCo does (use --sim mujoco)")]
    PyramidalOutsideMujoco(&'static str),
    #[error("--{0} is a part of inhand's controller process, not of {1} (use --controller inhand)")]
    OnlyInhandController(&'static str, String),
    #[error("--controller python:{0}:…: no such file")]
    NoControllerFile(String),
}

pub use inhand_protocol::naming::{RunIdError, run_tag, validate_run_id};

/// A validated run: its episode, its options as given, and the run id and output directory
/// every process of it shares.
#[derive(Debug, Clone)]
pub struct Run {
    pub episode: Episode,
    pub options: RunOptions,
    pub run_id: String,
    pub out: PathBuf,
}

impl EpisodeArgs {
    /// Checks every argument; the error names the first bad one.
    pub fn resolve(&self) -> Result<Episode, RunError> {
        let task = Task::from_name(&self.motion).ok_or_else(|| RunError::UnknownTask(self.motion.clone()))?;
        for (flag, value, max) in [("--pos-noise", self.pos_noise, 0.05), ("--force-noise", self.force_noise, 10.0)] {
            if !(value.is_finite() && (0.0..=max).contains(&value)) {
                return Err(RunError::BadNoise { flag, value, max });
            }
        }
        let object = ObjectSpec::resolve(&self.object)?;
        let config = self.settings.resolve()?;
        Ok(Episode {
            object,
            task,
            // The flags, when given, are the white noise; else the sensor's.
            pos_noise_m: if self.pos_noise > 0.0 { self.pos_noise } else { config.sensing.position_sigma_m },
            force_noise_n: if self.force_noise > 0.0 { self.force_noise } else { config.sensing.force_sigma_n },
            seed: self.seed,
            config,
            gravity: self.settings.gravity,
        })
    }

    /// The default output directory of this episode: `runs/OBJECT-MOTION-SEED`.
    pub fn default_out(&self) -> PathBuf {
        let stem = std::path::Path::new(&self.object).file_stem().map(|s| s.to_string_lossy().into_owned());
        PathBuf::from("runs").join(format!("{}-{}-{}", stem.unwrap_or_default(), self.motion, self.seed))
    }
}

impl RunOptions {
    /// The options of a lockstep run of `episode` with the given id and output directory.
    pub fn lockstep(episode: EpisodeArgs, run_id: impl Into<String>, out: impl Into<PathBuf>) -> Self {
        Self { episode, run_id: Some(run_id.into()), out: Some(out.into()), ..Self::default() }
    }

    /// The output directory: `--out`, else `runs/OBJECT-MOTION-SEED`.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| self.episode.default_out())
    }

    /// As [`resolve`](Self::resolve), for a component: it cannot invent the run's id.
    pub fn resolve_component(&self) -> Result<Run, RunError> {
        if self.run_id.is_none() {
            return Err(RunError::NoRunId);
        }
        self.resolve()
    }

    /// Checks every option (the error names the first bad one) and fills in the run id (a
    /// fresh one when none is given) and the output directory.
    pub fn resolve(&self) -> Result<Run, RunError> {
        let episode = self.episode.resolve()?;
        for ms in [self.peer_timeout_ms, self.startup_timeout_ms] {
            if !(1..=600_000).contains(&ms) {
                return Err(RunError::BadTimeout);
            }
        }
        if !(self.rate.is_finite() && (1.0..=10_000.0).contains(&self.rate)) {
            return Err(RunError::BadRate(self.rate));
        }
        if !self.realtime && self.rate != RunOptions::default().rate {
            return Err(RunError::RateWithoutRealtime);
        }
        if self.realtime && self.sim.is_python() {
            return Err(RunError::RealtimeOnPython(self.sim.process_name()));
        }
        self.check_controller()?;
        if episode.config.engine.friction_cone == inhand_model::config::FrictionCone::Pyramidal && !self.sim.is_mujoco()
        {
            return Err(RunError::PyramidalOutsideMujoco(self.sim.process_name()));
        }
        let run_id = match &self.run_id {
            Some(id) => {
                validate_run_id(id)?;
                id.clone()
            }
            None => fresh_run_id(),
        };
        Ok(Run { episode, options: self.clone(), run_id, out: self.out_dir() })
    }

    /// The rules of `--controller`: only inhand's controller process plays a log or injects
    /// command faults.
    fn check_controller(&self) -> Result<(), RunError> {
        let controller = &self.controller;
        if !controller.is_python() {
            return Ok(());
        }
        if self.play_commands.is_some() {
            return Err(RunError::OnlyInhandController("play-commands", controller.process_name()));
        }
        if matches!(self.inject_fault, Fault::NanCommand | Fault::OutOfRangeCommand) {
            return Err(RunError::OnlyInhandController("inject-fault", controller.process_name()));
        }
        if let ControllerChoice::Python { module, .. } = controller
            && module.ends_with(".py")
            && !std::path::Path::new(module).is_file()
        {
            return Err(RunError::NoControllerFile(module.clone()));
        }
        Ok(())
    }

    /// The command-line arguments that parse back into these options: every option, spelled
    /// `--name=value` so that no value is taken for a flag. What the launcher gives each child.
    pub fn to_args(&self) -> Vec<String> {
        let e = &self.episode;
        let mut args = vec![
            format!("--object={}", e.object),
            format!("--motion={}", e.motion),
            format!("--pos-noise={}", e.pos_noise),
            format!("--force-noise={}", e.force_noise),
            format!("--seed={}", e.seed),
        ];
        let settings = &e.settings;
        if let Some(config) = &settings.config {
            args.push(format!("--config={}", config.display()));
        }
        args.push(format!("--preset={}", settings.preset.name()));
        if let Some(reference) = settings.reference {
            args.push(format!("--reference={}", reference.name()));
        }
        if let Some(sensor) = settings.sensor {
            args.push(format!("--sensor={}", sensor.name()));
        }
        args.push(format!("--gravity={}", settings.gravity));
        args.push(format!("--sim={}", self.sim.name()));
        if let Some(events) = self.events {
            args.push(format!("--events={}", events.name()));
        }
        if let Some(id) = &self.run_id {
            args.push(format!("--run-id={id}"));
        }
        if let Some(out) = &self.out {
            args.push(format!("--out={}", out.display()));
        }
        args.push(format!("--peer-timeout-ms={}", self.peer_timeout_ms));
        args.push(format!("--startup-timeout-ms={}", self.startup_timeout_ms));
        args.push(format!("--rate={}", self.rate));
        args.push(format!("--inject-fault={}", self.inject_fault.name()));
        args.push(format!("--inject-every={}", self.inject_every));
        if let Some(log) = &self.play_commands {
            args.push(format!("--play-commands={}", log.display()));
        }
        if let Some(placement) = self.placement {
            args.push(format!("--placement={}", placement.name()));
        }
        args.push(format!("--controller={}", self.controller));
        for (on, flag) in [(self.realtime, "--realtime"), (self.spin, "--spin")] {
            if on {
                args.push(flag.into());
            }
        }
        args
    }
}

/// How the launcher places a run's processes on the cores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// The control path on a core that no other run of this user holds (else free), the
    /// recorder on another idle core if there is one (else the same).
    Core,
    /// The control path (simulator, noise injector, controller) on the last core, the recorder
    /// on the first; in real time the simulator alone on the last.
    Split,
    /// Wherever the scheduler puts them.
    Free,
}

impl Placement {
    pub fn name(self) -> &'static str {
        match self {
            Placement::Core => "core",
            Placement::Split => "split",
            Placement::Free => "free",
        }
    }
}

impl Run {
    pub fn sim(&self) -> Engine {
        self.options.sim
    }

    /// The wake-up events of this run: as asked, else futexes (every process of inhand, the
    /// Python ones too, speaks through the Rust runtime; sockets are for tools of other
    /// languages that speak iceoryx2 themselves).
    pub fn events(&self) -> Events {
        self.options.events.unwrap_or(Events::Futex)
    }

    /// The process of `component` in this run, as messages name it.
    pub fn process_name(&self, component: inhand_frames::Component) -> String {
        match (component, &self.options.controller) {
            (inhand_frames::Component::Controller, choice) if choice.is_python() => choice.process_name(),
            _ => component.process_name(self.sim()).into(),
        }
    }

    /// Where the launcher puts this run's processes: as asked, else one core in lockstep.
    pub fn placement(&self) -> Placement {
        self.options.placement.unwrap_or(if self.options.realtime { Placement::Free } else { Placement::Core })
    }

    pub fn peer_timeout(&self) -> Duration {
        Duration::from_millis(self.options.peer_timeout_ms)
    }

    /// What the roles know of this run.
    pub fn context(&self) -> inhand_roles::RunContext {
        let pacing = if self.options.realtime {
            inhand_roles::source::Pacing::Realtime { period: self.period(), spin: self.options.spin }
        } else {
            inhand_roles::source::Pacing::Lockstep
        };
        inhand_roles::RunContext {
            run_id: self.run_id.clone(),
            sim: self.sim(),
            spin: self.options.spin,
            patience: inhand_transport::ports::Patience { startup: self.startup_timeout(), peer: self.peer_timeout() },
            pacing,
        }
    }

    pub fn startup_timeout(&self) -> Duration {
        Duration::from_millis(self.options.startup_timeout_ms)
    }

    /// The faults to inject in this run.
    pub fn faults(&self) -> FaultPlan {
        FaultPlan { fault: self.options.inject_fault, every: self.options.inject_every }
    }

    /// The wall-clock period of a real-time step.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.options.rate)
    }

    /// The arguments every process of this run is started with: its options, with the run id
    /// and output directory they share.
    pub fn to_args(&self) -> Vec<String> {
        let shared =
            RunOptions { run_id: Some(self.run_id.clone()), out: Some(self.out.clone()), ..self.options.clone() };
        shared.to_args()
    }
}

/// A run id unique on this machine: process id and a clock reading.
pub fn fresh_run_id() -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    format!("r{}x{:x}", std::process::id(), nanos % 0xffff_ffff)
}

#[cfg(all(test, feature = "clap"))]
mod tests {
    //! Serialising run options and parsing them back gives the same options, for any values.
    use super::*;
    use clap::Parser;
    use proptest::prelude::*;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        run: RunOptions,
    }

    fn parse(args: &[String]) -> RunOptions {
        Cli::try_parse_from(std::iter::once("x".to_string()).chain(args.iter().cloned()))
            .unwrap_or_else(|e| panic!("{args:?} does not parse: {e}"))
            .run
    }

    fn text() -> impl Strategy<Value = String> {
        "[^\u{0}]{0,24}"
    }

    fn options() -> impl Strategy<Value = RunOptions> {
        let shape = (
            prop_oneof![Just(Preset::Inhand), Just(Preset::Paper)],
            proptest::option::of(prop_oneof![Just(Reference::Ramp), Just(Reference::Step)]),
            proptest::option::of(prop_oneof![Just(SensorPreset::Paper), Just(SensorPreset::Biotac)]),
            prop_oneof![
                Just(Gravity::Axis),
                Just(Gravity::ThumbDown),
                (-20.0..20.0f64, -20.0..20.0f64, -10.0..10.0f64).prop_map(|(x, y, z)| Gravity::Vector([x, y, z]))
            ],
        );
        let episode = (text(), text(), any::<f64>(), any::<f64>(), any::<u64>(), proptest::option::of(text()), shape);
        let engine =
            prop_oneof![Just(Engine::Rapier), Just(Engine::Pybullet), Just(Engine::Mujoco), Just(Engine::MujocoPy)];
        let placement = prop_oneof![Just(Placement::Core), Just(Placement::Split), Just(Placement::Free)];
        let events = prop_oneof![Just(Events::Futex), Just(Events::Socket)];
        let fault = prop_oneof![
            Just(Fault::None),
            Just(Fault::NanState),
            Just(Fault::ForeignState),
            Just(Fault::RepeatState),
            Just(Fault::NanCommand),
            Just(Fault::OutOfRangeCommand)
        ];
        let run = (
            engine,
            proptest::option::of(text()),
            proptest::option::of(text()),
            any::<u64>(),
            any::<u64>(),
            (any::<(bool, bool)>(), proptest::option::of(placement), proptest::option::of(events)),
            any::<f64>(),
            fault,
            1..u64::MAX,
            proptest::option::of(text()),
            prop_oneof![
                Just(ControllerChoice::Inhand),
                Just(ControllerChoice::External),
                ("[a-z][a-z_./]{0,12}", "[A-Z][A-Za-z0-9_]{0,8}")
                    .prop_map(|(module, class)| ControllerChoice::Python { module, class })
            ],
        );
        (episode, run).prop_map(
            |((object, motion, pos, force, seed, config, (preset, reference, sensor, gravity)), run)| {
                let (
                    sim,
                    run_id,
                    out,
                    peer,
                    startup,
                    ((realtime, spin), placement, events),
                    rate,
                    inject_fault,
                    inject_every,
                    play,
                    controller,
                ) = run;
                // NaN is the one value unequal to itself, and clap refuses an empty path: any other
                // value must survive.
                let finite = |v: f64| if v.is_nan() { 0.5 } else { v };
                RunOptions {
                    episode: EpisodeArgs {
                        object,
                        motion,
                        pos_noise: finite(pos),
                        force_noise: finite(force),
                        seed,
                        settings: Settings {
                            config: config.filter(|c| !c.is_empty()).map(PathBuf::from),
                            preset,
                            reference,
                            sensor,
                            gravity,
                        },
                    },
                    sim,
                    run_id,
                    out: out.filter(|o| !o.is_empty()).map(PathBuf::from),
                    peer_timeout_ms: peer,
                    startup_timeout_ms: startup,
                    realtime,
                    rate: finite(rate),
                    spin,
                    events,
                    placement,
                    inject_fault,
                    inject_every,
                    play_commands: play.filter(|p| !p.is_empty()).map(PathBuf::from),
                    controller,
                }
            },
        )
    }

    proptest! {
        #[test]
        fn parse_of_to_args_gives_the_options_back(options in options()) {
            prop_assert_eq!(parse(&options.to_args()), options);
        }
    }

    proptest! {
        #[test]
        fn serde_of_the_options_gives_them_back(mut options in options()) {
            // JSON has no infinities; every finite value must come back to the bit.
            for v in [&mut options.rate, &mut options.episode.pos_noise, &mut options.episode.force_noise] {
                *v = if v.is_finite() { *v } else { 1.5 };
            }
            let json = serde_json::to_string(&options).expect("serialises");
            prop_assert_eq!(serde_json::from_str::<RunOptions>(&json).expect("parses back"), options);
        }
    }

    #[test]
    fn missing_keys_are_the_defaults() {
        let options: RunOptions = serde_json::from_str(r#"{"sim": "mujoco", "seed": 7}"#).expect("parses");
        let expected = EpisodeArgs { seed: 7, ..EpisodeArgs::default() };
        assert_eq!(options, RunOptions { sim: Engine::Mujoco, episode: expected, ..RunOptions::default() });
    }

    #[test]
    fn no_arguments_are_the_defaults() {
        assert_eq!(parse(&[]), RunOptions::default());
        assert_eq!(parse(&RunOptions::default().to_args()), RunOptions::default());
    }

    #[test]
    fn each_rule_is_checked_once_and_names_the_option() {
        let bad = |f: fn(&mut RunOptions)| {
            let mut o = RunOptions::default();
            f(&mut o);
            o.resolve().err().map(|e| e.to_string()).unwrap_or_default()
        };
        assert!(bad(|o| o.rate = 0.5).starts_with("--rate 0.5"));
        assert!(bad(|o| o.rate = 500.0).contains("only with --realtime"));
        assert!(bad(|o| (o.realtime, o.sim) = (true, Engine::Pybullet)).contains("lockstep only"));
        assert!(
            bad(|o| (o.realtime, o.sim) = (true, Engine::MujocoPy)).contains("bridge-mujoco steps in lockstep only")
        );
        let rust_mujoco = RunOptions { realtime: true, sim: Engine::Mujoco, ..RunOptions::default() };
        assert_eq!(rust_mujoco.resolve().expect("MuJoCo in Rust runs in real time").events(), Events::Futex);
        assert!(bad(|o| o.peer_timeout_ms = 0).contains("--peer-timeout-ms"));
        assert!(bad(|o| o.run_id = Some("a/b".into())).contains("run id"));
        assert!(bad(|o| o.episode.pos_noise = f64::NAN).contains("--pos-noise"));
        assert!(bad(|o| o.episode.motion = "jump".into()).contains("--motion"));
        assert!(RunOptions::default().resolve_component().err().is_some_and(|e| matches!(e, RunError::NoRunId)));
        let python = || ControllerChoice::Python { module: "hold".into(), class: "Hold".into() };
        let with_python = |f: fn(&mut RunOptions)| {
            let mut o = RunOptions { controller: python(), ..RunOptions::default() };
            f(&mut o);
            o.resolve().err().map(|e| e.to_string()).unwrap_or_default()
        };
        assert!(with_python(|o| o.events = Some(Events::Futex)).is_empty(), "the Python link wakes on futexes");
        assert!(with_python(|o| o.play_commands = Some("x.log".into())).contains("--play-commands is a part of"));
        assert!(with_python(|o| o.inject_fault = Fault::NanCommand).contains("--inject-fault is a part of"));
        assert!(with_python(|o| o.controller = "python:gone.py:X".parse().unwrap()).contains("gone.py"));
        let run = RunOptions { controller: python(), ..RunOptions::default() }.resolve().expect("valid");
        assert_eq!(run.events(), Events::Futex, "a Python controller speaks through the Rust link");
        let bridge = RunOptions { controller: python(), sim: Engine::Pybullet, ..RunOptions::default() };
        assert_eq!(bridge.resolve().expect("valid").events(), Events::Futex, "the bridge speaks through the runtime");
        assert_eq!(run.process_name(inhand_frames::Component::Controller), "python controller hold:Hold");
        assert_eq!(RunOptions::default().resolve().unwrap().events(), Events::Futex);
        let run = RunOptions { realtime: true, rate: 500.0, ..RunOptions::default() }.resolve().expect("valid");
        assert_eq!(run.out, PathBuf::from("runs/cylinder-translate-y-1"));
        assert!(validate_run_id(&run.run_id).is_ok());
    }

    #[test]
    fn pyramidal_cones_are_refused_outside_mujoco() {
        let file = std::env::temp_dir().join(format!("inhand-pyramidal-{}.toml", std::process::id()));
        std::fs::write(&file, "[engine]\nfriction_cone = \"pyramidal\"\n").unwrap();
        let with = |sim| {
            let mut o = RunOptions { sim, ..RunOptions::default() };
            o.episode.settings.config = Some(file.clone());
            o.resolve().err().map(|e| e.to_string())
        };
        let (rapier, pybullet, mujoco) = (with(Engine::Rapier), with(Engine::Pybullet), with(Engine::Mujoco));
        let mujoco_py = with(Engine::MujocoPy);
        std::fs::remove_file(&file).unwrap();
        assert!(rapier.is_some_and(|e| e.contains("inhand-sim-rapier has no pyramidal cones")));
        assert!(pybullet.is_some_and(|e| e.contains("only MuJoCo")));
        assert_eq!((mujoco, mujoco_py), (None, None));
    }
}
