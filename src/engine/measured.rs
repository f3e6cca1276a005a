//! Measured initial geometry (`[route] initial_profile`): a realisation starts from the
//! recording car's profile instead of a PSD draw where the record covers the route.
//!
//! What is measured replaces the random profile sample for sample (vertical, and alignment
//! when the record has `lateral_mm` and the run has the lateral channel). What is not measured
//! stays random: the ballast variability, the drawn welds and joints of `route.defects` (laid on
//! top, as on a generated profile), and the route beyond the record's ends, where the PSD draw
//! is shifted to meet the record and the shift fades out linearly over [`JOIN_M`]. The record
//! is taken as the full-band geometry: a record band-limited by its recording car is not
//! completed with the PSD's missing band (docs/settlement.md §9).
//!
//! Owns reading and splicing the record; depends on `output` and `profile`.

use std::path::Path;

use crate::error::{Error, Result};
use crate::output::read_profile;
use crate::profile::Profile;
use crate::scenario::Scenario;

/// Length over which the random profile beyond a record's end is brought to the record's
/// level (m): long against the D1 band's 25 m, so the join adds no short-wave content.
pub const JOIN_M: f64 = 50.0;

/// A measured profile on the route's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    profile: Profile,
}

impl Measured {
    /// The scenario's measured profile (resampled to `route.dx_m`), or `None` without
    /// `initial_profile`. The file is relative to the scenario file `file`; it must overlap
    /// the route.
    pub fn load(scenario: &Scenario, file: &str) -> Result<Option<Measured>> {
        let Some(name) = &scenario.route.initial_profile else {
            return Ok(None);
        };
        let path = Path::new(file).parent().unwrap_or(Path::new("")).join(name);
        let key = |e: Error| match e {
            Error::Input(m) => Error::input(format!("{file}: route.initial_profile: {m}")),
            other => other,
        };
        let profile = read_profile(&path, Some(scenario.route.dx_m)).map_err(key)?;
        let end = profile.x0_m + (profile.len().max(1) - 1) as f64 * profile.dx_m;
        if end <= 0.0 || profile.x0_m >= scenario.route.length_m {
            return Err(Error::input(format!(
                "{file}: route.initial_profile: {} covers {} to {end} m, outside the route's 0 to \
                 {} m",
                path.display(),
                profile.x0_m,
                scenario.route.length_m
            )));
        }
        Ok(Some(Measured { profile }))
    }

    /// Lays the record over `profile` (a realisation's draw on the route's grid).
    pub fn apply(&self, profile: &mut Profile) {
        splice(
            &mut profile.vertical_m,
            profile.x0_m,
            profile.dx_m,
            &self.profile.vertical_m,
            self.profile.x0_m,
        );
        if let (Some(drawn), Some(measured)) = (&mut profile.lateral_m, &self.profile.lateral_m) {
            splice(
                drawn,
                profile.x0_m,
                profile.dx_m,
                measured,
                self.profile.x0_m,
            );
        }
    }
}

/// Replaces `drawn` (grid x0 + j dx) by `measured` (grid m0 + k dx, the same dx) where the
/// record covers it, and shifts the draw beyond each end of the record to meet it, the shift
/// fading out over [`JOIN_M`].
fn splice(drawn: &mut [f64], x0: f64, dx: f64, measured: &[f64], m0: f64) {
    let offset = ((m0 - x0) / dx).round() as i64;
    let first = offset.max(0) as usize;
    let last = (offset + measured.len() as i64).min(drawn.len() as i64);
    if measured.is_empty() || last <= first as i64 {
        return;
    }
    let last = last as usize;
    let at = |j: usize| measured[(j as i64 - offset) as usize];
    let fade = (JOIN_M / dx).round().max(1.0) as usize;
    if first > 0 {
        let shift = at(first) - drawn[first - 1];
        for d in 1..=fade.min(first) {
            drawn[first - d] += shift * (1.0 - (d - 1) as f64 / fade as f64);
        }
    }
    if last < drawn.len() {
        let shift = at(last - 1) - drawn[last];
        for d in 0..fade.min(drawn.len() - last) {
            drawn[last + d] += shift * (1.0 - d as f64 / fade as f64);
        }
    }
    for (j, value) in drawn.iter_mut().enumerate().take(last).skip(first) {
        *value = at(j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_record_replaces_the_draw_and_the_draw_meets_it_beyond_its_ends() {
        let dx = 0.5;
        let mut drawn = vec![2.0; 401]; // 0 .. 200 m
        let measured: Vec<f64> = (0..101).map(|k| 0.01 * k as f64).collect(); // 75 .. 125 m
        splice(&mut drawn, 0.0, dx, &measured, 75.0);
        for k in 0..101 {
            assert_eq!(drawn[150 + k], measured[k]);
        }
        // Continuous at both ends, and the draw untouched beyond the fades.
        let fade = (JOIN_M / dx) as usize;
        assert!((drawn[149] - measured[0]).abs() < 1e-12);
        assert!((drawn[251] - measured[100]).abs() < 1e-12);
        assert_eq!(drawn[149 - fade], 2.0);
        assert_eq!(drawn[251 + fade], 2.0);
        assert!(drawn[251 + fade / 2] > measured[100] && drawn[251 + fade / 2] < 2.0);
    }
}
