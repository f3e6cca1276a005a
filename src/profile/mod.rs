//! Track geometry: synthesis of random profiles from PSDs, discrete defects, geometry sampling
//! for the solvers (elevation, slope, curvature at any x), quality indices, Welch PSD
//! estimation and PSD fitting.
//!
//! May depend on `psd` and `rng`; knows nothing of vehicles, tracks, settlement or files
//! (measured profiles arrive here as columns read by `output`).

pub mod defects;
pub mod fit;
pub mod geometry;
pub mod quality;
pub mod synthesis;
pub mod welch;

pub use defects::{Channel, Defect, DefectSpec, Kink};
pub use geometry::{Cursor, Geometry, Sample};
pub use synthesis::Amplitudes;

use crate::error::{Error, Result};
use crate::psd::{Band, Psd};
use crate::rng::{self, Label};

/// A track profile on a uniform grid x_j = x0 + j dx: the sampled random (or measured) part of
/// each channel, in metres, and the analytic defects laid on top.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Position of the first sample (m).
    pub x0_m: f64,
    /// Sample spacing (m).
    pub dx_m: f64,
    /// Vertical profile (rail-top elevation, up positive), without defects.
    pub vertical_m: Vec<f64>,
    /// Alignment, without defects; `None` when the profile has no lateral channel.
    pub lateral_m: Option<Vec<f64>>,
    /// Discrete defects (analytic shapes), both channels.
    pub defects: Vec<Defect>,
}

/// What to generate: length, spacing, band, the PSD of each channel (or none) and defects.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSpec {
    /// Length (m).
    pub length_m: f64,
    /// Sample spacing (m).
    pub dx_m: f64,
    /// Wavelength band of the random parts.
    pub band: Band,
    /// PSD of the vertical profile; none = level.
    pub vertical: Option<Psd>,
    /// PSD of the alignment; none = no lateral channel.
    pub lateral: Option<Psd>,
    /// Defects laid on top.
    pub defects: Vec<DefectSpec>,
    /// Fixed or Rayleigh-distributed harmonic amplitudes.
    pub amplitudes: Amplitudes,
}

impl Profile {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.vertical_m.len()
    }

    /// True for a profile without samples.
    pub fn is_empty(&self) -> bool {
        self.vertical_m.is_empty()
    }

    /// Positions of the samples (m).
    pub fn x_m(&self) -> Vec<f64> {
        (0..self.len())
            .map(|j| self.x0_m + j as f64 * self.dx_m)
            .collect()
    }

    fn sampled(&self, base: &[f64], channel: Channel) -> Vec<f64> {
        let mut values = base.to_vec();
        for defect in self.defects.iter().filter(|d| d.channel() == channel) {
            let (start, _) = defect.support();
            let first = (((start - self.x0_m) / self.dx_m).floor().max(0.0)) as usize;
            let persistent = defect.persistent_offset() != 0.0 || defect.support().1.is_infinite();
            let (_, end) = defect.support();
            for (j, value) in values.iter_mut().enumerate().skip(first) {
                let x = self.x0_m + j as f64 * self.dx_m;
                if x > end && !persistent {
                    break;
                }
                *value += defect.value(x);
            }
        }
        values
    }

    /// Vertical profile with the defects sampled on the grid (m).
    pub fn vertical_with_defects(&self) -> Vec<f64> {
        self.sampled(&self.vertical_m, Channel::Vertical)
    }

    /// Alignment with lateral defects sampled on the grid (m); `None` when there is neither a
    /// lateral channel nor a lateral defect.
    pub fn lateral_with_defects(&self) -> Option<Vec<f64>> {
        let has_defect = self.defects.iter().any(|d| d.channel() == Channel::Lateral);
        match (&self.lateral_m, has_defect) {
            (Some(lateral), _) => Some(self.sampled(lateral, Channel::Lateral)),
            (None, true) => Some(self.sampled(&vec![0.0; self.len()], Channel::Lateral)),
            (None, false) => None,
        }
    }

    /// The geometry a solver samples: parabola-interpolated samples plus exact defects.
    pub fn geometry(&self) -> Geometry {
        Geometry::new(
            self.x0_m,
            self.dx_m,
            self.vertical_m.clone(),
            self.lateral_m.clone().unwrap_or_default(),
            &self.defects,
        )
    }

    /// A measured profile from columns (m). Samples must be finite and evenly spaced; with
    /// `resample_dx_m` uneven or missing (NaN) samples are instead interpolated linearly onto a
    /// uniform grid. `context` names the source for messages.
    pub fn from_samples(
        x_m: &[f64],
        vertical_m: &[f64],
        lateral_m: Option<&[f64]>,
        resample_dx_m: Option<f64>,
        context: &str,
    ) -> Result<Profile> {
        match resample_dx_m {
            Some(dx) => resample(x_m, vertical_m, lateral_m, dx, context),
            None => uniform(x_m, vertical_m, lateral_m, context),
        }
    }
}

fn uniform(x: &[f64], vertical: &[f64], lateral: Option<&[f64]>, context: &str) -> Result<Profile> {
    if x.len() < 4 {
        return Err(Error::input(format!(
            "{context}: a profile needs at least 4 samples, found {}",
            x.len()
        )));
    }
    let channels = [
        ("x_m", Some(x)),
        ("vertical_mm", Some(vertical)),
        ("lateral_mm", lateral),
    ];
    for (name, values) in channels {
        if let Some(row) = values.and_then(|v| v.iter().position(|value| !value.is_finite())) {
            return Err(Error::input(format!(
                "{context}: data row {}: {name} is missing or not finite; remove the row or \
                 resample onto a spacing (resample_m) to interpolate over gaps",
                row + 1
            )));
        }
    }
    let dx = x[1] - x[0];
    if dx <= 0.0 {
        return Err(Error::input(format!(
            "{context}: x_m must increase (rows 1-2 give a step of {dx} m)"
        )));
    }
    for (row, pair) in x.windows(2).enumerate() {
        let step = pair[1] - pair[0];
        if (step - dx).abs() > 1e-6 * dx.max(1.0) {
            return Err(Error::input(format!(
                "{context}: uneven spacing at data row {}: step {step} m where the first step is {dx} m; \
                 resample onto a uniform spacing (resample_m)",
                row + 2
            )));
        }
    }
    // Spacing from the whole record, so round-off in single rows does not accumulate.
    let dx = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
    Ok(Profile {
        x0_m: x[0],
        dx_m: dx,
        vertical_m: vertical.to_vec(),
        lateral_m: lateral.map(<[f64]>::to_vec),
        defects: Vec::new(),
    })
}

fn resample(
    x: &[f64],
    vertical: &[f64],
    lateral: Option<&[f64]>,
    dx: f64,
    context: &str,
) -> Result<Profile> {
    if !(dx.is_finite() && dx > 0.0) {
        return Err(Error::input(format!(
            "resample_m {dx}: the spacing must be a positive number of metres"
        )));
    }
    let keep: Vec<usize> = (0..x.len())
        .filter(|&i| {
            x[i].is_finite() && vertical[i].is_finite() && lateral.is_none_or(|l| l[i].is_finite())
        })
        .collect();
    if keep.len() < 4 {
        return Err(Error::input(format!(
            "{context}: fewer than 4 complete rows to resample"
        )));
    }
    if let Some(w) = keep.windows(2).find(|w| x[w[1]] <= x[w[0]]) {
        return Err(Error::input(format!(
            "{context}: x_m must increase; data row {} is not after row {}",
            w[1] + 1,
            w[0] + 1
        )));
    }
    let (first, last) = (x[keep[0]], x[keep[keep.len() - 1]]);
    let count = ((last - first) / dx).floor() as usize + 1;
    let interpolate = |values: &[f64]| -> Vec<f64> {
        let mut out = Vec::with_capacity(count);
        let mut segment = 0;
        for j in 0..count {
            let position = first + j as f64 * dx;
            while segment + 2 < keep.len() && x[keep[segment + 1]] < position {
                segment += 1;
            }
            let (i0, i1) = (keep[segment], keep[segment + 1]);
            let t = ((position - x[i0]) / (x[i1] - x[i0])).clamp(0.0, 1.0);
            out.push(values[i0] + t * (values[i1] - values[i0]));
        }
        out
    };
    Ok(Profile {
        x0_m: first,
        dx_m: dx,
        vertical_m: interpolate(vertical),
        lateral_m: lateral.map(interpolate),
        defects: Vec::new(),
    })
}

/// Generates a profile. Streams (see `rng`): `prefix` + "profile/vertical", "profile/lateral",
/// "profile/defects", so the channels are independent and each is reproducible from the seed.
pub fn generate(spec: &ProfileSpec, seed: u64, prefix: &[Label]) -> Result<Profile> {
    synthesis::check_inputs(spec.length_m, spec.dx_m, &spec.band)?;
    let stream = |purpose: &'static str| {
        let mut path = prefix.to_vec();
        path.push(Label::Text(purpose));
        rng::stream(seed, &path)
    };
    let samples = synthesis::sample_count(spec.length_m, spec.dx_m);
    let channel = |psd: &Option<Psd>, purpose| -> Result<Option<Vec<f64>>> {
        psd.as_ref()
            .map(|psd| {
                synthesis::synthesise(
                    psd,
                    &spec.band,
                    spec.length_m,
                    spec.dx_m,
                    spec.amplitudes,
                    &mut stream(purpose),
                )
            })
            .transpose()
    };
    let vertical =
        channel(&spec.vertical, "profile/vertical")?.unwrap_or_else(|| vec![0.0; samples]);
    let lateral = channel(&spec.lateral, "profile/lateral")?;
    let mut defect_stream = stream("profile/defects");
    let mut defects = Vec::new();
    for defect in &spec.defects {
        if defect.first_on_track(spec.length_m).is_none() {
            return Err(Error::input(format!(
                "a defect lies outside the profile (0 to {} m); check at_m or first_m",
                spec.length_m
            )));
        }
        defects.extend(defect.realise(spec.length_m, &mut defect_stream));
    }
    Ok(Profile {
        x0_m: 0.0,
        dx_m: spec.dx_m,
        vertical_m: vertical,
        lateral_m: lateral,
        defects,
    })
}

#[cfg(test)]
mod tests;
