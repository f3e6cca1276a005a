//! trackdet: a Monte-Carlo engine that forecasts how railway track geometry deteriorates under
//! traffic. Data flows one way: scenario -> profiles -> forces -> settlement -> summaries.
//!
//! | layer | module | owns |
//! | --- | --- | --- |
//! | interface | [`cli`] | clap commands; the only module that prints |
//! | orchestration | [`engine`] | realisations x policies on rayon, seeding, shards, summaries; `engine::rundir`: the run directory (manifest, lock, ownership, checkpoint, merge) |
//! | | [`planner`] | policy comparison with Monte-Carlo noise, quality bands, export and chart tables |
//! | | [`calibration`] | `trackdet calibrate`: ABC-SMC fit of settlement parameters to a recorded history, the engine as forward model |
//! | | [`scenario`] | TOML schema, validation with precise messages, examples, hashing |
//! | | [`deterioration`] | the cycle loop: forces, settlement, running surface, tamping |
//! | domain | [`maintenance`] | tamping policies (triggers, delay, cap, renewal), recovery models, events |
//! | | [`settlement`] | `SettlementLaw` trait + laws, per-sleeper state, effective and equivalent loads |
//! | | [`solver`] | `lumped` and `beam` vertical time-domain solvers, contact, friction, integrator, statics |
//! | | [`vehicle`], [`track`] | vehicle and track parameter sets (TOML), assembled models, modal analysis |
//! | | [`profile`] | synthesis, defects, geometry sampling, quality indices, Welch, fitting |
//! | | [`psd`] | PSD families, wavenumber units, band integrals |
//! | edges | [`output`] | every file format in and out (CSV, Parquet, XLSX, TOML); atomic writes |
//! | | [`plot`] | PNG/SVG line charts with fans (plotters, embedded font) |
//! | support | [`rng`], [`rounding`], [`error`] | seeded random streams; integer floor and ceiling for the hot loops; the error type |
//!
//! # Examples
//!
//! A shipped scenario, resolved into the plan the engine runs (PSD, track, vehicles and
//! volumes), and one of its (policy, realisation) items:
//!
//! ```
//! use trackdet::{engine, scenario::Scenario};
//!
//! let (scenario, _toml) = Scenario::example("default")?;
//! assert_eq!(scenario.policies.len(), 2);
//! let plan = engine::plan(scenario, "scenarios/default.toml")?;
//! let items = plan.items();
//! assert_eq!(items.len(), 2 * 8); // policies x realisations
//! # Ok::<(), trackdet::Error>(())
//! ```
//!
//! One vehicle pass over a dipped weld (Hunt 1986 §3.4) on Hunt's standard track: the
//! wheel/rail force peaks above the static wheel load.
//!
//! ```
//! use trackdet::profile::{Defect, Geometry};
//! use trackdet::solver::{Options, Solver, SolverKind};
//! use trackdet::{track::Track, vehicle::Vehicle};
//!
//! let solver = Solver::new(SolverKind::Lumped, Track::load("hunt-standard")?, Options::default());
//! let wagon = Vehicle::load("hunt-freight-25t")?;
//! let pass = solver.prepare(&wagon, 100.0 / 3.6, 0.1)?;
//! let weld = Defect::DippedWeld { at_m: 40.0, angle_rad: 10e-3, length_m: 1.0 };
//! let geometry = Geometry::new(0.0, 0.1, vec![0.0; 801], Vec::new(), &[weld]);
//! let result = pass.run(&geometry)?;
//! let summary = &result.summary;
//! assert!(summary.peak_wheel_force_n[0] > 1.5 * summary.static_wheel_force_n[0]);
//! # Ok::<(), trackdet::Error>(())
//! ```

#![warn(missing_docs)]

pub mod calibration;
pub mod cli;
pub mod deterioration;
pub mod engine;
pub mod error;
pub mod maintenance;
pub mod output;
pub mod planner;
pub mod plot;
pub mod profile;
pub mod psd;
pub mod rng;
pub mod rounding;
pub mod scenario;
pub mod settlement;
pub mod solver;
pub mod track;
pub mod vehicle;

pub use error::{Error, Result};
