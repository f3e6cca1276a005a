//! The BR lateral permanent-displacement law and its mixed-load form.

use serde::{Deserialize, Serialize};

use super::{EffectiveLoad, SettlementLaw, SleeperState, check_inputs, require};
use crate::error::{Error, Result};

/// BR lateral law (Gilchrist, Hunt ref. 44; Hunt 1986 eq. 5.3) [M-H]:
///
/// δ = C · B^(s L/P) · N^e       (δ in mm; C = 0.0324 mm, B = 2.1, s = 10, e = 0.25)
///
/// with L/P the lateral/vertical **sleeper** force ratio and N the axle passes. The factor 10
/// in the exponent is restored from Hunt Ch. 1 and the mixed-load form [M]. Mixed loads (Hunt,
/// by analogy with eq. 5.2):
///
/// δ = C [ Σ_cycles B^(s (L/P)_i / e) ]^e,
///
/// so D = (δ / C)^(1/e) is additive over passes: continuation across cycles is exact (strain
/// hardening and the mixed-load form coincide), and mixed traffic within a cycle is this form
/// itself, reached by superposing the blocks pass by pass (the trait's default; any order).
///
/// Inputs ([M], trackdet's choice): L and P simultaneous, at the instant of peak L, and the
/// ratio as a magnitude; the law returns the magnitude of the shift (the caller gives it the
/// direction of the lateral force). The state's `settlement_m` holds the lateral shift in m.
///
/// **Warning:** the law's basis is about 300 passes of moving-load tests ([`Self::BASIS_CYCLES`])
/// and it is extremely steep in L/P; over years of traffic it is a relative indicator only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrLateral {
    /// C, mm (0.0324).
    #[serde(default = "default_coefficient")]
    pub coefficient_mm: f64,
    /// B (2.1).
    #[serde(default = "default_base")]
    pub base: f64,
    /// s, the multiplier of L/P in the exponent (10).
    #[serde(default = "default_ratio_scale")]
    pub ratio_scale: f64,
    /// e, the exponent of N (0.25).
    #[serde(default = "default_cycles_exponent")]
    pub cycles_exponent: f64,
}

fn default_coefficient() -> f64 {
    0.0324
}
fn default_base() -> f64 {
    2.1
}
fn default_ratio_scale() -> f64 {
    10.0
}
fn default_cycles_exponent() -> f64 {
    0.25
}

impl Default for BrLateral {
    fn default() -> Self {
        BrLateral {
            coefficient_mm: default_coefficient(),
            base: default_base(),
            ratio_scale: default_ratio_scale(),
            cycles_exponent: default_cycles_exponent(),
        }
    }
}

impl BrLateral {
    /// Passes covered by the BR moving-load tests the law was fitted to (about 300).
    pub const BASIS_CYCLES: f64 = 300.0;

    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.coefficient_mm > 0.0,
            context,
            "coefficient_mm",
            self.coefficient_mm,
            "> 0",
        )?;
        require(self.base > 1.0, context, "base", self.base, "> 1")?;
        require(
            self.ratio_scale > 0.0,
            context,
            "ratio_scale",
            self.ratio_scale,
            "> 0",
        )?;
        require(
            self.cycles_exponent > 0.0 && self.cycles_exponent < 1.0,
            context,
            "cycles_exponent",
            self.cycles_exponent,
            "in (0, 1)",
        )
    }

    /// Eq. 5.3 in closed form: shift in mm after `cycles` passes at ratio `lateral_ratio`.
    pub fn shift_mm(&self, lateral_ratio: f64, cycles: f64) -> f64 {
        self.coefficient_mm
            * self.base.powf(self.ratio_scale * lateral_ratio.abs())
            * cycles.powf(self.cycles_exponent)
    }

    /// The rate k in exp(k r): B^(s r / e) = exp(s ln B / e · r).
    fn lateral_rate(&self) -> f64 {
        self.ratio_scale * self.base.ln() / self.cycles_exponent
    }
}

impl SettlementLaw for BrLateral {
    fn name(&self) -> &'static str {
        "br-lateral"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        check_inputs(self.name(), state, &load, cycles)?;
        let scale_mm = self.coefficient_mm * state.rate_factor();
        let inverse = 1.0 / self.cycles_exponent;
        let accumulated = (state.settlement_m * 1e3 / scale_mm).powf(inverse);
        let added = (self.lateral_rate() * load.lateral_ratio.abs()).exp() * cycles;
        let shift_m = scale_mm * (accumulated + added).powf(self.cycles_exponent) * 1e-3;
        if !shift_m.is_finite() {
            return Err(Error::Numerics(format!(
                "settlement law br-lateral: shift overflowed at L/P = {}",
                load.lateral_ratio
            )));
        }
        let increment_m = (shift_m - state.settlement_m).max(0.0);
        state.settlement_m += increment_m;
        state.cycles += cycles;
        Ok(increment_m)
    }
}
