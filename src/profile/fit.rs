//! Fitting a PSD family to a measured profile: weighted least squares in log space over a
//! wavelength band, on the Welch estimate.
//!
//! The estimate's bins inside the band are grouped into logarithmic bands (`BINS_PER_DECADE`
//! per decade). For each group the residual is ln(mean of the model over the group's bins) -
//! ln(mean of the estimate), weighted by the number of bins in the group: the variance of the
//! log of an average of m periodogram bins falls as 1/m, so that weight is the inverse variance
//! up to a common factor, estimated from the residuals. Comparing group means of model and
//! estimate (rather than the model at a centre frequency) avoids a bias on steep spectra.
//! Parameters are positive and fitted as logarithms by Levenberg-Marquardt with a
//! finite-difference Jacobian; standard errors follow from s^2 (J^T W J)^-1 (delta method back to
//! the parameters).

use nalgebra::{DMatrix, DVector};

use super::welch::Estimate;
use crate::error::{Error, Result};
use crate::psd::{Band, CyclesPerMetre, Fra, German, HuntLateral, HuntVertical, Psd};

/// Log-spaced groups per decade of spatial frequency.
pub const BINS_PER_DECADE: f64 = 16.0;

/// Families `fit` can fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Hunt eq. 2.22 form (vertical) with free gains, knee and exponents.
    HuntVertical,
    /// Hunt's lateral form (reading B) with free gains, knee and mid exponent.
    HuntLateral,
    /// FRA form with free A and Omega_c (k fixed at 0.25).
    Fra,
    /// ORE B176 form with free A, Omega_c and Omega_r.
    German,
}

impl Family {
    /// Parameter names, as written in the PSD file.
    pub fn parameter_names(self) -> &'static [&'static str] {
        match self {
            Family::HuntVertical => &[
                "hump_gain",
                "hump_knee_wavelength_m",
                "hump_exponent",
                "trend_gain",
                "trend_exponent",
            ],
            Family::HuntLateral => &[
                "long_gain",
                "long_knee_m",
                "mid_gain",
                "mid_exponent",
                "floor_gain",
            ],
            Family::Fra => &["a_cm2_rad_per_m", "omega_c_rad_per_m"],
            Family::German => &["a_m2_rad_per_m", "omega_c_rad_per_m", "omega_r_rad_per_m"],
        }
    }

    /// Starting values (the published defaults: Hunt, FRA class 4, B176 low).
    fn start(self) -> Vec<f64> {
        match self {
            Family::HuntVertical => {
                let p = HuntVertical::default();
                let knee = p.hump_knee.powf(-1.0 / p.hump_exponent);
                vec![
                    p.hump_gain,
                    knee,
                    p.hump_exponent,
                    p.trend_gain,
                    p.trend_exponent,
                ]
            }
            Family::HuntLateral => {
                let p = HuntLateral::default();
                vec![
                    p.long_gain,
                    p.long_knee_m,
                    p.mid_gain,
                    p.mid_exponent,
                    p.floor_gain,
                ]
            }
            Family::Fra => vec![0.5376, 0.8245],
            Family::German => vec![4.032e-7, 0.8246, 0.0206],
        }
    }

    /// Indices of the parameters that scale the level (shifted together for the first guess).
    fn level_parameters(self) -> &'static [usize] {
        match self {
            Family::HuntVertical => &[0, 3],
            Family::HuntLateral => &[0, 2, 4],
            Family::Fra | Family::German => &[0],
        }
    }

    /// The PSD for parameter values in the order of `parameter_names`.
    pub fn psd(self, p: &[f64]) -> Psd {
        match self {
            Family::HuntVertical => Psd::HuntVertical(HuntVertical {
                hump_gain: p[0],
                hump_knee: p[1].powf(-p[2]),
                hump_exponent: p[2],
                trend_gain: p[3],
                trend_exponent: p[4],
                scale_m2_per_m: 1e-8,
            }),
            Family::HuntLateral => Psd::HuntLateral(HuntLateral {
                long_gain: p[0],
                long_knee_m: p[1],
                mid_gain: p[2],
                mid_exponent: p[3],
                floor_gain: p[4],
                scale_m2_per_m: 1e-12,
            }),
            Family::Fra => Psd::Fra(Fra {
                a_cm2_rad_per_m: p[0],
                omega_c_rad_per_m: p[1],
                k: 0.25,
            }),
            Family::German => Psd::German(German {
                a_m2_rad_per_m: p[0],
                omega_c_rad_per_m: p[1],
                omega_r_rad_per_m: p[2],
            }),
        }
    }
}

/// One fitted parameter with its standard error.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The family's parameter name (as in its TOML form).
    pub name: &'static str,
    /// Fitted value, in the parameter's unit.
    pub value: f64,
    /// Its standard error from the fit's covariance.
    pub standard_error: f64,
}

/// The outcome of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    /// The family fitted.
    pub family: Family,
    /// The fitted spectrum.
    pub psd: Psd,
    /// Its free parameters with their standard errors.
    pub parameters: Vec<Parameter>,
    /// The wavelength band fitted over.
    pub band: Band,
    /// Number of log-spaced groups fitted.
    pub points: usize,
    /// RMS of the weighted log10 residuals.
    pub rms_log10_residual: f64,
    /// Weighted coefficient of determination of ln(density).
    pub r_squared_log: f64,
    /// Levenberg-Marquardt iterations taken.
    pub iterations: usize,
}

/// Groups of estimate bins inside the band.
struct Groups {
    frequencies: Vec<Vec<f64>>,
    observed_ln: Vec<f64>,
    weights: Vec<f64>,
}

fn group(estimate: &Estimate, band: &Band) -> Groups {
    let (low, high) = (band.low().0, band.high().0);
    let mut groups = Groups {
        frequencies: Vec::new(),
        observed_ln: Vec::new(),
        weights: Vec::new(),
    };
    let mut current: Option<(i64, Vec<f64>, f64)> = None;
    let mut flush = |entry: Option<(i64, Vec<f64>, f64)>| {
        if let Some((_, frequencies, sum)) = entry {
            let count = frequencies.len() as f64;
            if sum > 0.0 {
                groups.observed_ln.push((sum / count).ln());
                groups.weights.push(count);
                groups.frequencies.push(frequencies);
            }
        }
    };
    for (&n, &s) in estimate
        .cycles_per_m
        .iter()
        .zip(&estimate.density_m2_per_cycle_per_m)
    {
        if n < low || n > high {
            continue;
        }
        let index = ((n / low).log10() * BINS_PER_DECADE).floor() as i64;
        match &mut current {
            Some((i, frequencies, sum)) if *i == index => {
                frequencies.push(n);
                *sum += s;
            }
            _ => {
                flush(current.take());
                current = Some((index, vec![n], s));
            }
        }
    }
    flush(current);
    groups
}

fn residuals(family: Family, ln_parameters: &[f64], groups: &Groups) -> Option<DVector<f64>> {
    let parameters: Vec<f64> = ln_parameters.iter().map(|v| v.exp()).collect();
    let psd = family.psd(&parameters);
    let values: Vec<f64> = groups
        .frequencies
        .iter()
        .zip(&groups.observed_ln)
        .zip(&groups.weights)
        .map(|((frequencies, observed), weight)| {
            let model = frequencies
                .iter()
                .map(|&n| psd.density(CyclesPerMetre(n)))
                .sum::<f64>()
                / frequencies.len() as f64;
            weight.sqrt() * (model.ln() - observed)
        })
        .collect();
    values
        .iter()
        .all(|v| v.is_finite())
        .then(|| DVector::from_vec(values))
}

fn jacobian(
    family: Family,
    theta: &[f64],
    groups: &Groups,
    base: &DVector<f64>,
) -> Option<DMatrix<f64>> {
    let step = 1e-6;
    let mut jacobian = DMatrix::zeros(base.len(), theta.len());
    for j in 0..theta.len() {
        let mut shifted = theta.to_vec();
        shifted[j] += step;
        let r = residuals(family, &shifted, groups)?;
        jacobian.set_column(j, &((r - base) / step));
    }
    Some(jacobian)
}

/// Fits `family` to a Welch estimate over `band`.
pub fn fit(estimate: &Estimate, band: &Band, family: Family) -> Result<FitResult> {
    let groups = group(estimate, band);
    let p = family.parameter_names().len();
    if groups.weights.len() < p + 2 {
        return Err(Error::input(format!(
            "fit over {band}: only {} spectral points in the band for {p} parameters; \
             use a longer profile, a longer Welch segment or a wider band",
            groups.weights.len()
        )));
    }
    let mut theta: Vec<f64> = family.start().iter().map(|v| v.ln()).collect();
    // First guess of the level: shift the level parameters by the mean log residual.
    if let Some(r) = residuals(family, &theta, &groups) {
        let total: f64 = groups.weights.iter().sum();
        let mean = r
            .iter()
            .zip(&groups.weights)
            .map(|(r, w)| r * w.sqrt())
            .sum::<f64>()
            / total;
        for &i in family.level_parameters() {
            theta[i] -= mean;
        }
    }
    let failed = || {
        Error::Numerics(format!(
            "fit of {family:?} over {band}: the model became non-finite; the profile may not resemble this family"
        ))
    };
    let start = theta.clone();
    let mut r = residuals(family, &theta, &groups).ok_or_else(failed)?;
    let mut cost = r.norm_squared();
    let mut damping = 1e-3;
    let mut iterations = 0;
    for iteration in 0..500 {
        iterations = iteration + 1;
        let j = jacobian(family, &theta, &groups, &r).ok_or_else(failed)?;
        let normal = j.transpose() * &j;
        let gradient = j.transpose() * &r;
        let mut improved = false;
        while damping < 1e12 {
            let mut system = normal.clone();
            for i in 0..p {
                system[(i, i)] += damping * normal[(i, i)].max(1e-12);
            }
            let Some(step) = system.lu().solve(&(-&gradient)) else {
                damping *= 10.0;
                continue;
            };
            // Parameters stay within e^+-30 of the start, so none underflows to zero or
            // overflows when a family does not fit the data.
            let candidate: Vec<f64> = theta
                .iter()
                .zip(step.iter())
                .zip(&start)
                .map(|((t, s), s0)| (t + s).clamp(s0 - 30.0, s0 + 30.0))
                .collect();
            match residuals(family, &candidate, &groups) {
                Some(new_r) if new_r.norm_squared() < cost => {
                    let relative = (cost - new_r.norm_squared()) / cost.max(1e-300);
                    theta = candidate;
                    r = new_r;
                    cost = r.norm_squared();
                    damping = (damping / 10.0).max(1e-12);
                    improved = relative > 1e-14;
                    break;
                }
                _ => damping *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    let j = jacobian(family, &theta, &groups, &r).ok_or_else(failed)?;
    let dof = (groups.weights.len() - p) as f64;
    let variance = cost / dof;
    let covariance = (j.transpose() * &j)
        .try_inverse()
        .map(|inverse| inverse * variance);
    let values: Vec<f64> = theta.iter().map(|t| t.exp()).collect();
    let parameters = family
        .parameter_names()
        .iter()
        .enumerate()
        .map(|(i, &name)| Parameter {
            name,
            value: values[i],
            standard_error: covariance
                .as_ref()
                .map_or(f64::INFINITY, |c| values[i] * c[(i, i)].max(0.0).sqrt()),
        })
        .collect();
    let total_weight: f64 = groups.weights.iter().sum();
    let mean_ln = groups
        .observed_ln
        .iter()
        .zip(&groups.weights)
        .map(|(o, w)| o * w)
        .sum::<f64>()
        / total_weight;
    let spread: f64 = groups
        .observed_ln
        .iter()
        .zip(&groups.weights)
        .map(|(o, w)| w * (o - mean_ln).powi(2))
        .sum();
    Ok(FitResult {
        family,
        psd: family.psd(&values),
        parameters,
        band: *band,
        points: groups.weights.len(),
        rms_log10_residual: (cost / total_weight).sqrt() / std::f64::consts::LN_10,
        r_squared_log: 1.0 - cost / spread,
        iterations,
    })
}
