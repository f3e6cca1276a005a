//! The documented ranges of the command line's numbers, checked by clap while the flags are
//! parsed: a value outside is refused with exit 2, naming the flag, the value and the range,
//! before anything is allocated or looped over. Relations between values (a band against the
//! spacing, a section against the profile) are checked by the library where they meet.

use crate::scenario::{self, KeyRange};

/// A bound as written in a message: plain, or in exponent form when very small.
fn bound(value: f64) -> String {
    if value != 0.0 && value.abs() < 1e-3 {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// Parses a finite number in `min ..= max` (`unit` for the message).
fn ranged(text: &str, min: f64, max: f64, unit: &str) -> Result<f64, String> {
    let (low, high) = (bound(min), bound(max));
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("not a number; allowed {low} to {high}{unit}"))?;
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(format!("outside the allowed range {low} to {high}{unit}"))
    }
}

/// Parses a whole number in `min ..= max`.
fn count(text: &str, min: u64, max: u64) -> Result<u64, String> {
    let value: u64 = text
        .trim()
        .parse()
        .map_err(|_| format!("not a whole number from {min} to {max}"))?;
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(format!("outside the allowed range {min} to {max}"))
    }
}

/// Profile or route length: 1 m to 1000 km.
pub fn length_m(text: &str) -> Result<f64, String> {
    ranged(text, 1.0, 1e6, " m")
}

/// Curve radius: |R| >= 150 m, signed (positive curving left, negative right).
pub fn curve_radius_m(text: &str) -> Result<f64, String> {
    let min = crate::track::curves::MIN_RADIUS_M;
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("not a number; allowed |R| >= {min} m"))?;
    if value.is_finite() && value.abs() >= min {
        Ok(value)
    } else {
        Err(format!(
            "outside the allowed range |R| >= {min} m (positive curving left, negative right)"
        ))
    }
}

/// Cant: 0 to 200 mm.
pub fn cant_mm(text: &str) -> Result<f64, String> {
    ranged(text, 0.0, 1e3 * crate::track::curves::MAX_CANT_M, " mm")
}

/// Transition length: 0 to 100 km.
pub fn transition_m(text: &str) -> Result<f64, String> {
    ranged(text, 0.0, 1e5, " m")
}

/// Sample spacing of a profile: 1 mm to 10 m.
pub fn dx_m(text: &str) -> Result<f64, String> {
    ranged(text, 1e-3, 10.0, " m")
}

/// Section length for indices and maintenance: 1 m to 1000 km.
pub fn section_m(text: &str) -> Result<f64, String> {
    ranged(text, 1.0, 1e6, " m")
}

/// Welch segment length: 1 cm to 1000 km.
pub fn segment_m(text: &str) -> Result<f64, String> {
    ranged(text, 1e-2, 1e6, " m")
}

/// Welch segment overlap: 0 to 0.95.
pub fn overlap(text: &str) -> Result<f64, String> {
    ranged(text, 0.0, 0.95, "")
}

/// Train speed: 1 to 540 km/h (the solvers' 150 m/s).
pub fn speed_kmh(text: &str) -> Result<f64, String> {
    ranged(text, 1.0, 540.0, " km/h")
}

/// Solver time step: 0.1 µs to 10 ms.
pub fn dt_s(text: &str) -> Result<f64, String> {
    ranged(text, 1e-7, 1e-2, " s")
}

/// Geometry limits on |D1|: 0.001 to 1000 mm.
pub fn limit_mm(text: &str) -> Result<f64, String> {
    ranged(text, 1e-3, 1e3, " mm")
}

/// A ballast value in the range its scenario key allows (one table: `scenario::KeyRange`).
fn ballast(text: &str, range: KeyRange) -> Result<f64, String> {
    ranged(text, range.min, range.max, range.unit)
}

/// Coefficient of variation: 0 to 2 (`route.ballast.variability_cov`, `lateral_cov`).
pub fn cov(text: &str) -> Result<f64, String> {
    ballast(text, scenario::COV_RANGE)
}

/// Correlation length: 0 to 10 km (`route.ballast.correlation_m`).
pub fn correlation_m(text: &str) -> Result<f64, String> {
    ballast(text, scenario::CORRELATION_RANGE)
}

/// Share of sleepers with a void: 0 to 1 (`route.ballast.void_fraction`).
pub fn void_fraction(text: &str) -> Result<f64, String> {
    ballast(text, scenario::VOID_FRACTION_RANGE)
}

/// Void depth under a sleeper: 0 to 50 mm (`route.ballast.void_depth_mm`).
pub fn void_depth_mm(text: &str) -> Result<f64, String> {
    ballast(text, scenario::VOID_DEPTH_RANGE)
}

/// Bootstrap resamples: 0 (no intervals) to 100 000.
pub fn resamples(text: &str) -> Result<usize, String> {
    count(text, 0, 100_000).map(|n| n as usize)
}

/// Worker threads: 0 (all cores) to 1024.
pub fn threads(text: &str) -> Result<usize, String> {
    count(text, 0, 1024).map(|n| n as usize)
}

/// Deterioration cycles: 1 to 100 000.
pub fn cycles(text: &str) -> Result<usize, String> {
    count(text, 1, 100_000).map(|n| n as usize)
}

/// Monte-Carlo realisations per policy: 1 to 1 000 000 (as the scenario key).
pub fn realisations(text: &str) -> Result<u64, String> {
    count(text, 1, 1_000_000)
}

/// Forward-run budget of a calibration: 10 to 10 000 000 engine runs.
pub fn budget_runs(text: &str) -> Result<u64, String> {
    count(text, 10, 10_000_000)
}

/// Chart size: 200 to 4000 pixels.
pub fn pixels(text: &str) -> Result<u32, String> {
    count(text, 200, 4000).map(|n| n as u32)
}

/// Rows of a tabulated PSD: 2 to 100 000.
pub fn rows(text: &str) -> Result<usize, String> {
    count(text, 2, 100_000).map(|n| n as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_outside_the_range_are_refused_with_the_range() {
        assert_eq!(length_m("200").unwrap(), 200.0);
        for bad in ["1e300", "-5", "nan", "inf", "0.5", "x"] {
            let message = length_m(bad).unwrap_err();
            assert!(message.contains("1 to 1000000 m"), "{bad}: {message}");
        }
        assert!(dt_s("1e-15").unwrap_err().contains("1e-7 to 0.01 s"));
        assert!(speed_kmh("1e-300").is_err());
        assert!(threads("100000").unwrap_err().contains("0 to 1024"));
        assert!(resamples("1000000000000").is_err());
        assert!(resamples("-1").unwrap_err().contains("0 to 100000"));
    }
}
