//! trackdet: a Monte-Carlo engine that forecasts how railway track geometry deteriorates under
//! traffic. Data flows one way: scenario -> profiles -> forces -> settlement -> summaries.
//!
//! | layer | module | owns |
//! | --- | --- | --- |
//! | interface | [`cli`] | clap commands; the only module that prints |
//! | domain | [`profile`] | synthesis, defects, geometry sampling, quality indices, Welch, fitting |
//! | | [`psd`] | PSD families, wavenumber units, band integrals |
//! | edges | [`output`] | every file format in and out (CSV, Parquet, XLSX, TOML); atomic writes |
//! | support | [`rng`], [`error`] | seeded random streams; the error type |

pub mod cli;
pub mod error;
pub mod output;
pub mod profile;
pub mod psd;
pub mod rng;
pub mod settlement;

pub use error::{Error, Result};
