//! The `inhand` command line: argument types and the subcommands' bodies.

use clap::{Parser, Subcommand};
use inhand_shared::config::InhandConfig;
use inhand_shared::layout::protocol_layout;
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(name = "inhand", version, about = "In-hand manipulation of unknown objects from tactile contacts")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print every frame's type name, size, alignment and fields (the Python bridge checks its
    /// mirror against this).
    Layout {
        /// Machine-readable JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Print the default configuration as TOML (a valid `--config` file), or check a file.
    Config {
        /// Validate this file and print it with every default filled in.
        #[arg(long)]
        check: Option<PathBuf>,
    },
}

/// Runs a parsed command; errors are one line for `main` to print.
pub fn execute(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Layout { json } => print_layout(json),
        Command::Config { check } => {
            let config = match check {
                Some(path) => InhandConfig::from_toml_file(&path)?,
                None => InhandConfig::default(),
            };
            print!("{}", config.to_toml());
            Ok(())
        }
    }
}

fn print_layout(json: bool) -> anyhow::Result<()> {
    let layout = protocol_layout();
    if json {
        println!("{}", serde_json::to_string(&layout)?);
        return Ok(());
    }
    println!("frame version {}, iceoryx2 {}", layout.frame_version, layout.iceoryx2_version);
    for ty in &layout.types {
        println!("\n{} ({}): {} bytes, align {}", ty.name, ty.type_name, ty.size, ty.align);
        for f in &ty.fields {
            println!("  {:>4}  {:<32} {:<24} {:>4} bytes", f.offset, f.name, f.type_name, f.size);
        }
    }
    Ok(())
}
