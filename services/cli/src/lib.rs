//! The `inhand` command line: one module per command over the launcher
//! (`inhand-launcher`) and the studies (`inhand-studies`), and the latency benchmarks.

pub mod bench;
pub mod cli;
pub mod commands;
