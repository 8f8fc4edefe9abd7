//! Launching runs: one episode's four processes started, placed on cores, watched and
//! stopped, and the one that failed named (`launcher`, `root_cause`, `placement`, `bridge`);
//! the same four as threads of one process (`local_run`); batches of runs under a progress
//! bar (`batch`); and the one error for bad input (`bad_input`).

pub mod bad_input;
pub mod batch;
pub mod bridge;
pub mod launcher;
pub mod local_run;
pub mod placement;
pub mod root_cause;
