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
//! | support | [`rng`], [`error`] | seeded random streams; the error type |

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
pub mod scenario;
pub mod settlement;
pub mod solver;
pub mod track;
pub mod vehicle;

pub use error::{Error, Result};
