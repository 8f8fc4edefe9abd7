//! The inhand services: the controller, the recorder and the launcher, as libraries under
//! thin process mains.

pub mod cli;
pub mod controller;
pub mod episode;
pub mod recorder;
