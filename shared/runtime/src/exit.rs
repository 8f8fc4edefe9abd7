//! A component binary's `main`: its command line, its run, and its error turned into one line
//! and an exit status whose kind ([`ExitKind`], the protocol's) the launcher reads.

use crate::run::RunError;
pub use inhand_protocol::exit::{Classify, ExitKind};

impl Classify for RunError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

/// Every component's command line: the run's options.
#[cfg(feature = "clap")]
#[derive(Debug, clap::Parser)]
#[command(version)]
struct ComponentArgs {
    #[command(flatten)]
    run: crate::run::RunOptions,
}

#[cfg(feature = "clap")]
/// The run of a component whose `main` is not Rust's (the Python bridge's simulator) from its
/// command line (without the program's name), or the kind and message of what is wrong.
pub fn component_run(process: &'static str, argv: &[String]) -> Result<crate::run::Run, (ExitKind, String)> {
    use clap::Parser;
    let args = ComponentArgs::try_parse_from(std::iter::once(process.to_string()).chain(argv.iter().cloned()))
        .map_err(|e| (ExitKind::BadInput, e.to_string().lines().next().unwrap_or_default().to_string()))?;
    args.run.resolve_component().map_err(|e| (e.exit_kind(), e.to_string()))
}

#[cfg(feature = "clap")]
/// The `main` of a component binary: parse the run's options, validate them, run `body`,
/// and turn any error into one line on stderr and the exit status of its kind.
pub fn component_main<E: std::fmt::Display + Classify>(
    process: &'static str,
    about: &'static str,
    body: impl FnOnce(&crate::run::Run) -> Result<(), E>,
) -> std::process::ExitCode {
    use clap::{CommandFactory, FromArgMatches};

    crate::logging::init();
    let matches = ComponentArgs::command().name(process).about(about).get_matches();
    let args = match ComponentArgs::from_arg_matches(&matches) {
        Ok(args) => args,
        Err(e) => e.exit(),
    };
    let fail = |kind: ExitKind, message: &dyn std::fmt::Display| {
        eprintln!("{process}: error: {message}");
        std::process::ExitCode::from(kind.code())
    };
    let run = match args.run.resolve_component() {
        Ok(run) => run,
        Err(e) => return fail(e.exit_kind(), &e),
    };
    match body(&run) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => fail(e.exit_kind(), &e),
    }
}
