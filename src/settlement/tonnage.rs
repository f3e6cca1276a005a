//! Laws written in carried tonnage: Sato's consolidation-plus-linear form and ORE D117's log law.
//!
//! The load enters through the **effective tonnage** T = Σ A_eff ΔN (t), with A_eff the
//! effective axle load of the §1 rule: dynamic overload counts as extra tonnage, the same rule
//! as every other law [M]. The state variable is T since tamping, which is additive, so
//! continuation across load changes is exact. Mixed traffic is the laws' own variable: the
//! tonnage of every axle of every vehicle type adds up (pass-by-pass superposition, the trait's
//! default, gives T = Σ A_i N_i whatever the order).

use serde::{Deserialize, Serialize};

use super::{EffectiveLoad, SettlementLaw, SleeperState, check_inputs, require};
use crate::error::Result;

/// Tonnes per MGT.
const TONNES_PER_MGT: f64 = 1e6;

/// Moves the state's tonnage on by the load's effective tonnage and returns the settlement
/// increment (m) of `settlement_mm(T)` times the state's rate factor.
fn advance_tonnage(
    state: &mut SleeperState,
    load: &EffectiveLoad,
    cycles: f64,
    settlement_mm: impl Fn(f64) -> f64,
) -> f64 {
    let before = settlement_mm(state.tonnage_t);
    state.tonnage_t += load.axle_load_t() * cycles;
    state.cycles += cycles;
    let increment_m =
        state.rate_factor() * (settlement_mm(state.tonnage_t) - before).max(0.0) * 1e-3;
    state.settlement_m += increment_m;
    increment_m
}

/// Sato (1995), "Japanese studies on deterioration of ballasted track", *Veh. Syst. Dyn.* 24
/// (Suppl.) 197-208 [H form, constants to calibrate]:
///
/// y = γ (1 − e^(−α x)) + β x       (y in mm, x = effective tonnage since tamping in MGT)
///
/// Consolidation (γ, α) plus a linear rate (β). docs/settlement.md §6 has no values: all three are
/// required. Reading x as tonnage (not passes) is trackdet's choice [M]: with x as passes the
/// law would not see the load at all.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sato {
    /// γ, the consolidation settlement, mm.
    pub gamma_mm: f64,
    /// α, the consolidation rate, per MGT.
    pub alpha_per_mgt: f64,
    /// β, the long-term settlement rate, mm per MGT.
    pub beta_mm_per_mgt: f64,
}

impl Sato {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.gamma_mm >= 0.0,
            context,
            "gamma_mm",
            self.gamma_mm,
            ">= 0",
        )?;
        require(
            self.alpha_per_mgt > 0.0,
            context,
            "alpha_per_mgt",
            self.alpha_per_mgt,
            "> 0",
        )?;
        require(
            self.beta_mm_per_mgt >= 0.0,
            context,
            "beta_mm_per_mgt",
            self.beta_mm_per_mgt,
            ">= 0",
        )
    }

    /// The law in closed form: settlement in mm after `tonnage_t` of effective tonnage.
    pub fn settlement_mm(&self, tonnage_t: f64) -> f64 {
        let mgt = tonnage_t / TONNES_PER_MGT;
        self.gamma_mm * (-(-self.alpha_per_mgt * mgt).exp_m1()) + self.beta_mm_per_mgt * mgt
    }
}

impl SettlementLaw for Sato {
    fn name(&self) -> &'static str {
        "sato"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        check_inputs(self.name(), state, &load, cycles)?;
        Ok(advance_tonnage(state, &load, cycles, |t| {
            self.settlement_mm(t)
        }))
    }
}

/// ORE D117 (1973/83) log law, as quoted by Hunt [M]:
///
/// σ_e(T) = b_0 + b log10(T / T_ref)       (mm; T = effective tonnage since tamping in t,
///                                          T_ref = 2×10⁶ t)
///
/// Hunt's OCR does not say whether σ_e is the mean settlement or its SD; trackdet reads it as
/// the **mean settlement** of the sleeper (the alternative, an SD, would need a random field
/// the law does not describe). No values exist in docs/settlement.md §6: b_0 and b are required.
/// The log diverges at T → 0, so the settlement is clamped at 0 below the tonnage where the
/// formula crosses zero (T_ref 10^(−b_0/b)): the law describes the long-term phase only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OreD117 {
    /// b_0, settlement after the reference tonnage (2 MGT), mm.
    pub settlement_at_reference_mm: f64,
    /// b, settlement per decade of tonnage, mm.
    pub slope_mm_per_decade: f64,
    /// T_ref, t (2×10⁶ t as in ORE D117).
    #[serde(default = "default_reference_tonnage")]
    pub reference_tonnage_t: f64,
}

fn default_reference_tonnage() -> f64 {
    2e6
}

impl OreD117 {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.settlement_at_reference_mm >= 0.0,
            context,
            "settlement_at_reference_mm",
            self.settlement_at_reference_mm,
            ">= 0",
        )?;
        require(
            self.slope_mm_per_decade > 0.0,
            context,
            "slope_mm_per_decade",
            self.slope_mm_per_decade,
            "> 0",
        )?;
        require(
            self.reference_tonnage_t > 0.0,
            context,
            "reference_tonnage_t",
            self.reference_tonnage_t,
            "> 0",
        )
    }

    /// The law in closed form (clamped at 0): settlement in mm after `tonnage_t`.
    pub fn settlement_mm(&self, tonnage_t: f64) -> f64 {
        if tonnage_t <= 0.0 {
            return 0.0;
        }
        let value = self.settlement_at_reference_mm
            + self.slope_mm_per_decade * (tonnage_t / self.reference_tonnage_t).log10();
        value.max(0.0)
    }
}

impl SettlementLaw for OreD117 {
    fn name(&self) -> &'static str {
        "ore-d117"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        check_inputs(self.name(), state, &load, cycles)?;
        Ok(advance_tonnage(state, &load, cycles, |t| {
            self.settlement_mm(t)
        }))
    }
}
