//! Tamping recovery models: the section SD after tamping as a function of the SD before.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::settlement::require;

/// The serialisable choice of recovery model, tagged by `model = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum Recovery {
    /// Audley & Andrews: SD after linear in SD before.
    AudleyAndrews(AudleyAndrews),
    /// Soleimanmeigouni et al.: SD after from SD before with scatter.
    Soleimanmeigouni(Soleimanmeigouni),
}

impl Recovery {
    /// Checks every parameter; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        match self {
            Recovery::AudleyAndrews(model) => model.validate(context),
            Recovery::Soleimanmeigouni(model) => model.validate(context),
        }
    }

    /// The mean SD after tamping, mm, for `sd_before_mm` (no scatter).
    pub fn mean_sd_after_mm(&self, sd_before_mm: f64) -> f64 {
        match self {
            Recovery::AudleyAndrews(model) => model.intercept_mm + model.slope * sd_before_mm,
            Recovery::Soleimanmeigouni(model) => sd_before_mm - model.recovery_mm(sd_before_mm),
        }
    }

    /// The scatter (SD of the normal residual) of the SD after tamping, mm.
    pub fn scatter_mm(&self) -> f64 {
        match self {
            Recovery::AudleyAndrews(model) => model.scatter_sd_mm,
            Recovery::Soleimanmeigouni(model) => model.residual_variance_mm2.sqrt(),
        }
    }

    /// How long after the work the model's SD after was recorded, days
    /// ([`Soleimanmeigouni::recorded_after_days`], [`AudleyAndrews::recorded_after_days`]): the
    /// loop gives the tamped section the shape that its own settlement brings to the drawn SD
    /// that long after the work (0: the drawn SD right after it).
    pub fn recorded_after_days(&self) -> f64 {
        match self {
            Recovery::AudleyAndrews(model) => model.recorded_after_days,
            Recovery::Soleimanmeigouni(model) => model.recorded_after_days,
        }
    }

    /// A random SD after tamping, mm: mean + scatter × N(0, 1), clamped to [0, `sd_before_mm`]
    /// (a residual so negative would make the SD negative; 0 leaves the section on its line).
    /// Work does not leave a section rougher than it found it [M]: a linear regression with
    /// slope below 1 crosses SD_after = SD_before at a / (1 − b) (0.53 mm for the
    /// Soleimanmeigouni example), below the SDs of the tamped track it was fitted on, and a
    /// large residual can cross it too; neither is data about work on such track.
    pub fn draw_sd_after_mm<R: Rng + ?Sized>(&self, sd_before_mm: f64, rng: &mut R) -> f64 {
        let residual: f64 = StandardNormal.sample(rng);
        (self.mean_sd_after_mm(sd_before_mm) + self.scatter_mm() * residual)
            .min(sd_before_mm)
            .max(0.0)
    }
}

/// Audley & Andrews (2013), "The effects of tamping on railway track geometry degradation",
/// *Proc. IMechE F* 227:376-391 [M for details]: SD_after = a + b SD_before + ε, ε ~ N(0, σ),
/// b < 1 (worse track gains more; very good track can come out worse). docs/settlement.md has
/// **no verified values**: a, b and σ must be fitted per line and are required here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AudleyAndrews {
    /// a, mm.
    pub intercept_mm: f64,
    /// b, dimensionless, in [0, 1).
    pub slope: f64,
    /// σ, the residual SD, mm.
    pub scatter_sd_mm: f64,
    /// Days after the work at which the fitted data's SD after was recorded (the first
    /// recording run after it). Default 0 (the SD right after the work): give your data's
    /// delay, as the fit already contains the settlement of that time.
    #[serde(default)]
    pub recorded_after_days: f64,
}

impl AudleyAndrews {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.intercept_mm.is_finite(),
            context,
            "intercept_mm",
            self.intercept_mm,
            "finite",
        )?;
        require(
            (0.0..1.0).contains(&self.slope),
            context,
            "slope",
            self.slope,
            "in [0, 1)",
        )?;
        require(
            self.scatter_sd_mm >= 0.0,
            context,
            "scatter_sd_mm",
            self.scatter_sd_mm,
            ">= 0",
        )?;
        validate_recorded_after(self.recorded_after_days, context)
    }
}

/// The recording delay of a recovery model's data: [0, 365] days.
fn validate_recorded_after(days: f64, context: &str) -> Result<()> {
    require(
        (0.0..=365.0).contains(&days),
        context,
        "recorded_after_days",
        days,
        "in [0, 365] days",
    )
}

/// Soleimanmeigouni et al. (2016-2020, Luleå/Trafikverket) recovery regression, values as used
/// by a public Python tamping Monte-Carlo script (unvalidated) [L-M]. **Example defaults only:**
/// fit to the line before drawing conclusions.
///
/// R = SD_before − SD_after = r_0 + r_1 SD_before + r_t type + r_ts type × SD_before,
/// type = 1 for complete tamping (else 0); residual variance 0.041 mm² read as the recovery
/// regression's residual [M]. Defaults r_0 = −0.269 mm, r_1 = 0.51, r_t = 0.207 mm,
/// r_ts = −0.043.
///
/// The SD after is what the recording car measured at its first run after the work, the only
/// "after" recording-car data have, so it already holds the settlement of that time: the loop
/// applies it `recorded_after_days` after the work ([`Recovery::recorded_after_days`]). The
/// source does not give the delay per tamping; its recording runs were 120 days apart
/// (docs/settlement.md §10), so the first run after a work came 0-120 days later, 60 days on
/// average: the default [M].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Soleimanmeigouni {
    /// r_0, mm.
    #[serde(default = "default_intercept")]
    pub intercept_mm: f64,
    /// r_1.
    #[serde(default = "default_slope")]
    pub slope: f64,
    /// r_t, mm: extra recovery of a complete tamping.
    #[serde(default = "default_complete_intercept")]
    pub complete_intercept_mm: f64,
    /// r_ts: extra slope of a complete tamping.
    #[serde(default = "default_complete_slope")]
    pub complete_slope: f64,
    /// Residual variance, mm².
    #[serde(default = "default_residual_variance")]
    pub residual_variance_mm2: f64,
    /// Complete tamping (type 1) rather than normal (type 0).
    #[serde(default)]
    pub complete: bool,
    /// Days after the work at which the SD after was recorded (default 60, half the source's
    /// 120-day recording interval [M]).
    #[serde(default = "default_recorded_after_days")]
    pub recorded_after_days: f64,
}

fn default_intercept() -> f64 {
    -0.269
}
fn default_slope() -> f64 {
    0.51
}
fn default_complete_intercept() -> f64 {
    0.207
}
fn default_complete_slope() -> f64 {
    -0.043
}
fn default_residual_variance() -> f64 {
    0.041
}
fn default_recorded_after_days() -> f64 {
    60.0
}

impl Default for Soleimanmeigouni {
    fn default() -> Self {
        Soleimanmeigouni {
            intercept_mm: default_intercept(),
            slope: default_slope(),
            complete_intercept_mm: default_complete_intercept(),
            complete_slope: default_complete_slope(),
            residual_variance_mm2: default_residual_variance(),
            complete: false,
            recorded_after_days: default_recorded_after_days(),
        }
    }
}

impl Soleimanmeigouni {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.intercept_mm.is_finite(),
            context,
            "intercept_mm",
            self.intercept_mm,
            "finite",
        )?;
        require(
            (0.0..1.0).contains(&self.slope),
            context,
            "slope",
            self.slope,
            "in [0, 1)",
        )?;
        require(
            self.complete_intercept_mm.is_finite(),
            context,
            "complete_intercept_mm",
            self.complete_intercept_mm,
            "finite",
        )?;
        let complete_total = self.slope + self.complete_slope;
        require(
            (0.0..1.0).contains(&complete_total),
            context,
            "complete_slope",
            self.complete_slope,
            "such that slope + complete_slope is in [0, 1)",
        )?;
        require(
            self.residual_variance_mm2 >= 0.0,
            context,
            "residual_variance_mm2",
            self.residual_variance_mm2,
            ">= 0",
        )?;
        validate_recorded_after(self.recorded_after_days, context)
    }

    /// The mean recovery R, mm.
    pub fn recovery_mm(&self, sd_before_mm: f64) -> f64 {
        let kind = if self.complete { 1.0 } else { 0.0 };
        self.intercept_mm
            + self.slope * sd_before_mm
            + kind * (self.complete_intercept_mm + self.complete_slope * sd_before_mm)
    }
}
