//! The `[calibration]` table `trackdet calibrate` writes into a fitted scenario: the method
//! and its settings, the history it was fitted to (file and SHA-256), the fit of the section
//! SDs, and the posterior of each fitted parameter. A record only: a run does not read it, so
//! `trackdet run` and `scenario check` accept a calibrated scenario as any other.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How a scenario was calibrated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// "abc-smc" (docs/calibration.md).
    pub method: String,
    /// The policy whose traffic and maintenance were run.
    pub policy: String,
    /// Particles per population, the tolerance quantile, generations completed.
    pub particles: u64,
    /// The tolerance quantile.
    pub quantile: f64,
    /// Generations completed.
    pub generations: u64,
    /// Particles in the final population (fewer than `particles` when the budget cut its
    /// generation short).
    pub posterior_particles: u64,
    /// The final population's tolerance on the distance (RMS of the section SDs, mm).
    pub tolerance_mm: f64,
    /// Forward realisations per particle, the budget of forward runs and what was used.
    pub realisations: u64,
    /// The budget of forward runs.
    pub budget_runs: u64,
    /// Forward runs used.
    pub forward_runs: u64,
    /// The calibration's seed.
    pub seed: u64,
    /// The history file as given, and its SHA-256.
    pub history: String,
    /// SHA-256 of the history file.
    pub history_sha256: String,
    /// Recorded interventions replayed instead of the policy's trigger (file and SHA-256).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub events: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// SHA-256 of the events file.
    pub events_sha256: Option<String>,
    /// The forecast at the fitted values against the record: RMS and mean of (forecast mean -
    /// recorded) section SD over the recorded points, mm; absent when that forecast could not
    /// complete (a track the traffic could not run over).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rmse_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Mean of forecast minus record (mm).
    pub bias_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Posterior of `route.ballast.settlement_scale`, when fitted.
    pub settlement_scale: Option<Posterior>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Posterior of `route.ballast.variability_cov`, when fitted.
    pub variability_cov: Option<Posterior>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Posterior of the policy's `memory_fraction`, when fitted.
    pub memory_fraction: Option<Posterior>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Posterior of the policy's `maintenance.recovery.intercept_mm`, when fitted.
    pub recovery_intercept_mm: Option<Posterior>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Posterior of the policy's `maintenance.recovery.slope`, when fitted.
    pub recovery_slope: Option<Posterior>,
}

/// The posterior of one parameter: weighted mean and 5 % / 95 % quantiles of the final
/// population, and the prior it was drawn from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Posterior {
    /// Weighted mean.
    pub mean: f64,
    /// 5 % quantile.
    pub p05: f64,
    /// 95 % quantile.
    pub p95: f64,
    /// Lower end of the prior.
    pub prior_min: f64,
    /// Upper end of the prior.
    pub prior_max: f64,
    /// "uniform" or "log-uniform".
    pub prior: String,
}

impl Calibration {
    /// Each calibratable parameter's name (as `--parameters` spells it) and its posterior.
    pub fn posteriors(&self) -> [(&'static str, &Option<Posterior>); 5] {
        [
            ("settlement_scale", &self.settlement_scale),
            ("variability_cov", &self.variability_cov),
            ("memory_fraction", &self.memory_fraction),
            ("recovery_intercept_mm", &self.recovery_intercept_mm),
            ("recovery_slope", &self.recovery_slope),
        ]
    }

    /// Checks the record is consistent (finite numbers, p05 <= p95), naming `calibration.<key>`.
    pub fn validate(&self, file: &str) -> Result<()> {
        for (key, value) in [
            ("rmse_mm", self.rmse_mm.unwrap_or(0.0)),
            ("bias_mm", self.bias_mm.unwrap_or(0.0)),
            ("quantile", self.quantile),
        ] {
            if !value.is_finite() {
                return Err(Error::input(format!(
                    "{file}: calibration.{key}: {value} is not a finite number"
                )));
            }
        }
        for (name, posterior) in self.posteriors() {
            if let Some(p) = posterior
                && !(p.p05.is_finite() && p.mean.is_finite() && p.p95.is_finite() && p.p05 <= p.p95)
            {
                return Err(Error::input(format!(
                    "{file}: calibration.{name}: give finite mean, p05 <= p95 (got {}, {}, {})",
                    p.mean, p.p05, p.p95
                )));
            }
        }
        Ok(())
    }
}
