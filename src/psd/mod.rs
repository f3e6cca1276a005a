//! Spatial power spectral densities of track irregularity.
