//! Track geometry: synthesis of random profiles from PSDs, discrete defects, geometry sampling
//! for the solvers (elevation, slope, curvature at any x), quality indices, Welch PSD
//! estimation and PSD fitting.
//!
//! May depend on `psd` and `rng`; knows nothing of vehicles, tracks, settlement or files.

pub mod defects;
pub mod geometry;

pub use defects::{Channel, Defect, DefectSpec, Kink};
pub use geometry::{Geometry, Sample};
