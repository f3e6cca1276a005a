//! The one integration-test binary (as ripgrep does): every suite is a module, so polars and
//! the library link once. Each module drives the `trackdet` binary or the library from outside.

mod common;

mod beam_integrators;
mod calibrate;
mod cli_deteriorate;
mod cli_profiles;
mod curving;
mod dynamics;
mod engine;
mod fuzz;
mod hostile;
mod integrator;
mod lateral;
mod lateral_engine;
mod planner;
mod rundir;
mod scenarios;
mod settle;
mod slurm;
