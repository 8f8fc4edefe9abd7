//! `inhand`: the user's command line. Logic lives in `inhand_cli::cli`.

use clap::Parser;
use inhand_cli::cli::{BadInput, Cli, execute};

fn main() -> std::process::ExitCode {
    inhand_runtime::logging::init();
    let cli = Cli::parse();
    if cli.command.only_prints() {
        // SAFETY: restoring a signal's default disposition before any thread starts.
        unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    }
    match execute(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("inhand: error: {e:#}");
            let bad_input = e.downcast_ref::<BadInput>().is_some()
                || e.downcast_ref::<inhand_model::config::ConfigError>().is_some();
            std::process::ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}
