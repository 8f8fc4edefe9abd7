//! The inhand services: the controller, the noise injector, the recorder and the launcher,
//! as libraries under thin process mains.

pub mod cli;
pub mod controller;
