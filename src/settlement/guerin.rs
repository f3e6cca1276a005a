//! Guérin's deflection-rate law.

use serde::{Deserialize, Serialize};

use super::{EffectiveLoad, SettlementLaw, SleeperState, check_inputs, require};
use crate::error::Result;

/// Guérin (1996); Guérin, Sab & Moucheront (1999), *Can. Geotech. J.* 36:523 [M form,
/// constants to calibrate]:
///
/// de/dN = α (y_e)^β       (e settlement in mm, y_e elastic sleeper deflection per pass in mm)
///
/// Fitted on reduced-scale tests, so α and β have no defaults here: both are required. The
/// deflection comes from the §1 rule (static deflection × dynamic force ratio) or directly from
/// the solver. The rate does not depend on the history, so continuation is exact. Mixed
/// traffic: the papers fit constant-amplitude tests and give no rule; trackdet superposes pass
/// by pass (the trait's default), Σ α y_i^β N_i, which is what the rate form implies and does
/// not depend on the order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guerin {
    /// α: settlement per pass at 1 mm elastic deflection, mm.
    pub alpha_mm_per_cycle: f64,
    /// β, the deflection exponent.
    pub beta: f64,
}

impl Guerin {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.alpha_mm_per_cycle > 0.0,
            context,
            "alpha_mm_per_cycle",
            self.alpha_mm_per_cycle,
            "> 0",
        )?;
        require(self.beta > 0.0, context, "beta", self.beta, "> 0")
    }

    /// Settlement rate in mm per pass at elastic deflection `deflection_mm`.
    pub fn rate_mm_per_cycle(&self, deflection_mm: f64) -> f64 {
        self.alpha_mm_per_cycle * deflection_mm.max(0.0).powf(self.beta)
    }
}

impl SettlementLaw for Guerin {
    fn name(&self) -> &'static str {
        "guerin"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        check_inputs(self.name(), state, &load, cycles)?;
        let increment_mm = self.rate_mm_per_cycle(load.deflection_m * 1e3) * cycles;
        let increment_m = state.rate_factor() * increment_mm * 1e-3;
        state.settlement_m += increment_m;
        state.cycles += cycles;
        Ok(increment_m)
    }
}
