//! The recorder: episode metrics (and, with the process split, the episode log and plots).

pub mod metrics;
