//! The inhand services: the controller, the noise injector, the recorder and the launcher,
//! as libraries under thin process mains.

pub mod batch;
pub mod bench;
pub mod bridge;
pub mod cli;
pub mod controller;
pub mod controller_process;
pub mod crossval;
pub mod launcher;
pub mod local_run;
pub mod noise;
pub mod percentiles;
pub mod placement;
pub mod recorder;
pub mod report;
pub mod sweep;
