//! `inhand bench`: the episode and latency benchmarks (this crate's `bench`) and the object benchmark (the studies').

use super::{StudyArgs, batch_of, part_written, user_or_run_error};
use clap::Subcommand;
use inhand_launcher::bad_input::BadInput;
use inhand_studies::settings::Settings;
use inhand_studies::shard::Merged;
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The default episode as `inhand run` runs it, under each placement side by side: wall
    /// time, context switches, CPU time and (with --syscalls) system calls per cycle, each
    /// process's peak resident memory, the run's shared memory; writes DIR/bench-episode.json.
    Episode {
        /// Episodes per placement.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
        /// The placements to compare, comma-separated (`core` is the default, `free` the old one).
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = [inhand_runtime::Placement::Core, inhand_runtime::Placement::Free])]
        placement: Vec<inhand_runtime::Placement>,
        /// Also count the system calls of one more episode under `strace -f -c`.
        #[arg(long)]
        syscalls: bool,
        /// Output directory.
        #[arg(long, default_value = "runs/bench-episode")]
        out: PathBuf,
        /// Print bench-episode.json on the last line of standard output.
        #[arg(long)]
        json: bool,
    },
    /// The loop's per-hop latency, cycle time, simulator and controller step from the frame
    /// headers' CLOCK_MONOTONIC stamps, beside a raw iceoryx2 and a Unix-socket ping-pong
    /// measured in the same run; writes DIR/latency.json and DIR/latency.svg.
    Latency {
        /// Control cycles of the loop (2500 … 120000: a figure eight of the cylinder), and round trips of
        /// each baseline.
        #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u32).range(2500..=120_000))]
        cycles: u32,
        /// Busy-poll instead of blocking (for machines with a core per process to spare).
        #[arg(long)]
        spin: bool,
        /// Where the loop's processes run (as `inhand run --placement`: one core by default);
        /// both ends of each baseline run on the loop's control core unless `free`.
        #[arg(long, value_enum, default_value = "core")]
        placement: inhand_runtime::Placement,
        /// The loop's and the iceoryx2 baseline's events (as `inhand run --events`).
        #[arg(long, value_enum, default_value = "futex")]
        events: inhand_runtime::service::Events,
        /// Output directory.
        #[arg(long, default_value = "runs/bench-latency")]
        out: PathBuf,
        /// Print the figures as JSON on the last line of standard output.
        #[arg(long)]
        json: bool,
    },
    /// Generalisation over randomised objects: N objects drawn from a documented distribution
    /// (sphere, cylinder, box, capsule; 28–50 mm thick, spheres 40–50 mm; 10–300 g log-uniform; friction
    /// 0.3–1.2), each with a motion, half with the paper's noise, run as ordinary episodes;
    /// writes DIR/objects.json (every object, its outcome, rates with 95 % intervals by shape,
    /// mass, friction and motion) and DIR/objects.svg (the success map over mass × friction).
    #[command(
        mut_arg("out", |a| a.help("Output directory (default runs/bench-objects)")),
        mut_arg("json", |a| a.help("Print objects.json on the last line of standard output"))
    )]
    Objects {
        /// Objects to draw.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        n: u32,
        /// Seed of the draw (the same seed gives the same objects).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        settings: Settings,
        /// A second config file (over the same preset), run on the same objects side by side.
        #[arg(long)]
        compare: Option<PathBuf>,
        /// The simulator every episode runs on.
        #[arg(long, value_enum, default_value_t = inhand_runtime::Engine::Rapier)]
        sim: inhand_runtime::Engine,
        #[command(flatten)]
        study: StudyArgs,
    },
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PeerTransport {
    Iceoryx2,
    Uds,
}

/// `inhand bench …`; the object benchmark takes its results from `merged` if given.
pub fn bench(what: BenchCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    match what {
        BenchCommand::Objects { n, seed, settings, compare, sim, study } => {
            settings.resolve().map_err(BadInput::cause)?;
            if let Some(file) = &compare {
                Settings { config: Some(file.clone()), ..settings.clone() }
                    .resolve()
                    .map_err(|e| BadInput::input("--compare", e))?;
            }
            let (jobs, out) = (study.jobs(), study.out_or("runs/bench-objects"));
            let plan = inhand_studies::objects::ObjectsPlan {
                n: n as usize,
                seed,
                jobs,
                out: out.clone(),
                settings,
                compare,
                sim,
            };
            let Some(report) =
                inhand_studies::objects::run(&plan, batch_of(study.shard, merged)).map_err(user_or_run_error)?
            else {
                part_written(study.shard, &out);
                return Ok(());
            };
            eprintln!("{}", inhand_studies::objects::table(&report));
            eprintln!("-> {}", out.display());
            study.print_json(&report)
        }
        BenchCommand::Episode { runs, placement, syscalls, out, json } => {
            let report = crate::bench::episode::run(runs as usize, &placement, syscalls, &out)?;
            eprintln!("{}", crate::bench::episode::table(&report));
            eprintln!("-> {}", out.display());
            if json {
                println!("{}", serde_json::to_string(&report)?);
            }
            Ok(())
        }
        BenchCommand::Latency { cycles, spin, placement, events, out, json } => {
            let report = crate::bench::latency(cycles as usize, spin, placement, events, &out)?;
            eprintln!("{}", crate::bench::table(&report));
            eprintln!("-> {}", out.display());
            if json {
                println!("{}", serde_json::to_string(&report)?);
            }
            Ok(())
        }
    }
}

/// The peer process of the latency benchmark's ping-pong baselines.
pub fn bench_peer(
    transport: PeerTransport,
    name: &str,
    spin: bool,
    events: inhand_runtime::service::Events,
) -> anyhow::Result<()> {
    match transport {
        PeerTransport::Iceoryx2 => {
            inhand_runtime::with_service!(events, S => crate::bench::pingpong::iceoryx2_peer::<S>(name, spin))?
        }
        PeerTransport::Uds => crate::bench::pingpong::uds_peer(std::path::Path::new(name), spin)?,
    }
    Ok(())
}
