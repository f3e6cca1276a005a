//! Wavenumber units and wavelength bands. Spatial frequency n (cycles/m) and angular
//! wavenumber Omega (rad/m) are distinct types, so a density can only change unit through the
//! conversions of `docs/irregularities.md` §1: S_n(n) = 2 pi S_Omega(Omega),
//! S_n(n) = lambda^2 S_lambda(lambda).

use std::f64::consts::PI;
use std::fmt;

use crate::error::{Error, Result};

/// Spatial frequency n = 1 / wavelength, in cycles per metre.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct CyclesPerMetre(pub f64);

/// Angular wavenumber Omega = 2 pi / wavelength, in radians per metre.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct RadPerMetre(pub f64);

impl From<RadPerMetre> for CyclesPerMetre {
    fn from(omega: RadPerMetre) -> Self {
        CyclesPerMetre(omega.0 / (2.0 * PI))
    }
}

impl From<CyclesPerMetre> for RadPerMetre {
    fn from(n: CyclesPerMetre) -> Self {
        RadPerMetre(2.0 * PI * n.0)
    }
}

impl CyclesPerMetre {
    /// The spatial frequency of a wavelength in metres.
    pub fn from_wavelength_m(wavelength_m: f64) -> Self {
        CyclesPerMetre(1.0 / wavelength_m)
    }

    /// The wavelength in metres.
    pub fn wavelength_m(self) -> f64 {
        1.0 / self.0
    }
}

/// A wavelength band [shortest, longest] in metres (inclusive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Shortest wavelength (m).
    pub shortest_m: f64,
    /// Longest wavelength (m).
    pub longest_m: f64,
}

impl Band {
    /// EN 13848-1 D1: 3 m < lambda <= 25 m.
    pub const D1: Band = Band {
        shortest_m: 3.0,
        longest_m: 25.0,
    };
    /// EN 13848-1 D2: 25 m < lambda <= 70 m.
    pub const D2: Band = Band {
        shortest_m: 25.0,
        longest_m: 70.0,
    };

    /// Shortest and longest wavelength a band may name (m): 1 mm to 10 km, which bounds the
    /// FFT lengths that synthesis and filtering allocate.
    pub const LIMITS_M: (f64, f64) = (1e-3, 1e4);

    /// A band, checked: both ends within [`Band::LIMITS_M`], shortest below longest.
    pub fn new(shortest_m: f64, longest_m: f64) -> Result<Band> {
        let (min, max) = Band::LIMITS_M;
        let inside = |w: f64| w.is_finite() && (min..=max).contains(&w);
        if !(inside(shortest_m) && inside(longest_m)) {
            return Err(Error::input(format!(
                "wavelength band {shortest_m}:{longest_m} m: both ends must be wavelengths from \
                 {min} to {max} m"
            )));
        }
        if shortest_m >= longest_m {
            return Err(Error::input(format!(
                "wavelength band {shortest_m}:{longest_m} m is empty; give MIN:MAX with MIN < MAX (e.g. 1:70)"
            )));
        }
        Ok(Band {
            shortest_m,
            longest_m,
        })
    }

    /// Parses `MIN:MAX` in metres, e.g. `1:70`.
    pub fn parse(text: &str) -> Result<Band> {
        let parse = |part: &str| {
            part.trim().parse::<f64>().map_err(|_| {
                Error::input(format!(
                    "wavelength band '{text}': '{part}' is not a number; give MIN:MAX in metres, e.g. 1:70"
                ))
            })
        };
        let (low, high) = text.split_once(':').ok_or_else(|| {
            Error::input(format!(
                "wavelength band '{text}': give MIN:MAX in metres, e.g. 1:70"
            ))
        })?;
        Band::new(parse(low)?, parse(high)?)
    }

    /// Lowest spatial frequency of the band (1 / longest wavelength).
    pub fn low(&self) -> CyclesPerMetre {
        CyclesPerMetre(1.0 / self.longest_m)
    }

    /// Highest spatial frequency of the band (1 / shortest wavelength).
    pub fn high(&self) -> CyclesPerMetre {
        CyclesPerMetre(1.0 / self.shortest_m)
    }
}

impl fmt::Display for Band {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{} m", self.shortest_m, self.longest_m)
    }
}
