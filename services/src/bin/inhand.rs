//! `inhand`: the user's command line. Logic lives in `inhand_services::cli`.

use clap::Parser;
use inhand_services::cli::{Cli, execute};

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .init();
    match execute(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("inhand: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
