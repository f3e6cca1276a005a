//! Li & Selig's cumulative plastic strain law for a subgrade layer.

use serde::{Deserialize, Serialize};

use super::{EffectiveLoad, SettlementLaw, SleeperState, check_inputs, require};
use crate::error::Result;

/// Li & Selig's soil classes (Li & Selig 1996, as tabulated in docs/settlement.md §6) [M-H].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SoilClass {
    /// Silt of low plasticity (ROSE also uses it for sand).
    ML,
    /// Elastic silt.
    MH,
    /// Lean clay.
    CL,
    /// Fat clay.
    CH,
}

impl SoilClass {
    /// (a in %, b, m) for the class.
    pub fn coefficients(self) -> (f64, f64, f64) {
        match self {
            SoilClass::ML => (0.64, 0.10, 1.7),
            SoilClass::MH => (0.84, 0.13, 2.0),
            SoilClass::CL => (1.1, 0.16, 2.0),
            SoilClass::CH => (1.2, 0.18, 2.4),
        }
    }
}

/// Li & Selig (1996), *J. Geotech. Eng.* 122:1006 [M-H]:
///
/// ε_p = a (σ_d / σ_s)^m N^b  (ε_p in %),   settlement = ε_p / 100 × h
///
/// for one subgrade layer of thickness h, with σ_s the soil's compressive strength and σ_d the
/// deviatoric stress the sleeper force produces in the layer, taken here as
/// σ_d = F_sleeper (kN) × `stress_kpa_per_kn`. That stress factor (a Boussinesq or 2:1 spread
/// to the layer's depth) is a user input [L]: no value is given in docs/settlement.md §6.
/// (a, b, m) come from the soil class, each overridable.
///
/// Continuation: strain hardening, in closed form (N_eq = (S / c)^(1/b)). Mixed traffic: the
/// paper fits constant-stress tests and gives no rule for varying stress, so trackdet
/// superposes pass by pass (the trait's default), each stress level in turn by strain
/// hardening. For this pure power law that is order-independent: (S / (a h))^(1/b) =
/// Σ N_i (σ_i / σ_s)^(m/b), an equivalent number of passes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiSelig {
    /// Soil class giving a, b, m.
    pub soil: SoilClass,
    /// h, layer thickness, m.
    pub thickness_m: f64,
    /// σ_s, soil compressive strength, kPa.
    pub strength_kpa: f64,
    /// Deviatoric stress in the layer per kN of sleeper force, kPa/kN.
    pub stress_kpa_per_kn: f64,
    /// Override of a, % (default from the soil class).
    #[serde(default)]
    pub a_percent: Option<f64>,
    /// Override of b (default from the soil class).
    #[serde(default)]
    pub b: Option<f64>,
    /// Override of m (default from the soil class).
    #[serde(default)]
    pub m: Option<f64>,
}

impl LiSelig {
    /// A law for one layer of `soil` with the class's coefficients.
    pub fn new(
        soil: SoilClass,
        thickness_m: f64,
        strength_kpa: f64,
        stress_kpa_per_kn: f64,
    ) -> Self {
        LiSelig {
            soil,
            thickness_m,
            strength_kpa,
            stress_kpa_per_kn,
            a_percent: None,
            b: None,
            m: None,
        }
    }

    /// (a in %, b, m) after overrides.
    pub fn coefficients(&self) -> (f64, f64, f64) {
        let (a, b, m) = self.soil.coefficients();
        (
            self.a_percent.unwrap_or(a),
            self.b.unwrap_or(b),
            self.m.unwrap_or(m),
        )
    }

    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.thickness_m > 0.0,
            context,
            "thickness_m",
            self.thickness_m,
            "> 0",
        )?;
        require(
            self.strength_kpa > 0.0,
            context,
            "strength_kpa",
            self.strength_kpa,
            "> 0",
        )?;
        require(
            self.stress_kpa_per_kn > 0.0,
            context,
            "stress_kpa_per_kn",
            self.stress_kpa_per_kn,
            "> 0",
        )?;
        let (a, b, m) = self.coefficients();
        require(a > 0.0, context, "a_percent", a, "> 0")?;
        require(b > 0.0 && b < 1.0, context, "b", b, "in (0, 1)")?;
        require(m > 0.0, context, "m", m, "> 0")
    }

    /// Plastic strain in % after `cycles` passes of `sleeper_force_n`.
    pub fn strain_percent(&self, sleeper_force_n: f64, cycles: f64) -> f64 {
        let (a, b, m) = self.coefficients();
        let stress_kpa = sleeper_force_n.max(0.0) * 1e-3 * self.stress_kpa_per_kn;
        a * (stress_kpa / self.strength_kpa).powf(m) * cycles.powf(b)
    }

    /// Layer settlement in m per N^b at `sleeper_force_n`.
    fn coefficient_m(&self, sleeper_force_n: f64) -> f64 {
        self.strain_percent(sleeper_force_n, 1.0) * 1e-2 * self.thickness_m
    }
}

impl SettlementLaw for LiSelig {
    fn name(&self) -> &'static str {
        "li-selig"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        check_inputs(self.name(), state, &load, cycles)?;
        let (_, b, _) = self.coefficients();
        let factor = state.rate_factor();
        let coefficient = self.coefficient_m(load.sleeper_force_n);
        state.cycles += cycles;
        if coefficient <= 0.0 || cycles == 0.0 {
            return Ok(0.0);
        }
        let current = state.settlement_m / factor;
        let start = (current / coefficient).powf(1.0 / b);
        let increment_m = factor * coefficient * ((start + cycles).powf(b) - start.powf(b));
        state.settlement_m += increment_m;
        Ok(increment_m)
    }
}
