//! The allowed range of each ballast value of a run: one table, read by the loop's own check of
//! its settings ([`run`](super::run)), by the scenario's keys under `route.ballast` and by the flags that set the
//! same values (`deteriorate --ballast-cov` ...).

use crate::error::{Error, Result};

/// The allowed range of a ballast value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyRange {
    /// The parameter's name (and its key under `route.ballast`).
    pub key: &'static str,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// Unit for messages (with a leading space), empty for a pure number.
    pub unit: &'static str,
}

/// `variability_cov`: a coefficient of variation, 0 to 2.
pub const COV_RANGE: KeyRange = KeyRange {
    key: "variability_cov",
    min: 0.0,
    max: 2.0,
    unit: "",
};
/// `lateral_cov`: the lateral resistance factor's coefficient of variation, as `COV_RANGE`.
pub const LATERAL_COV_RANGE: KeyRange = KeyRange {
    key: "lateral_cov",
    ..COV_RANGE
};
/// `correlation_m`: 0 to 10 km.
pub const CORRELATION_RANGE: KeyRange = KeyRange {
    key: "correlation_m",
    min: 0.0,
    max: 1e4,
    unit: " m",
};
/// `void_fraction`: a share of the sleepers, 0 to 1.
pub const VOID_FRACTION_RANGE: KeyRange = KeyRange {
    key: "void_fraction",
    min: 0.0,
    max: 1.0,
    unit: "",
};
/// `void_depth_mm`: 0 to 50 mm.
pub const VOID_DEPTH_RANGE: KeyRange = KeyRange {
    key: "void_depth_mm",
    min: 0.0,
    max: 50.0,
    unit: " mm",
};
/// `settlement_scale`: a multiplier on the law, 0.01 to 100.
pub const SETTLEMENT_SCALE_RANGE: KeyRange = KeyRange {
    key: "settlement_scale",
    min: 0.01,
    max: 100.0,
    unit: "",
};

impl KeyRange {
    /// Whether `value` is finite and inside the range.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite() && (self.min..=self.max).contains(&value)
    }

    /// Refuses a value outside the range, naming the parameter and the range.
    pub fn check(&self, value: f64) -> Result<()> {
        if self.contains(value) {
            return Ok(());
        }
        Err(Error::input(format!(
            "{} = {value}{unit}: allowed {} to {}{unit}",
            self.key,
            self.min,
            self.max,
            unit = self.unit
        )))
    }
}
