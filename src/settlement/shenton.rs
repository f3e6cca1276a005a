//! Shenton's vertical settlement law with the sleeper factor and the tamping-lift term.

use serde::{Deserialize, Serialize};

use super::load::PowerSum;
use super::{EffectiveLoad, LoadBlock, SettlementLaw, SleeperState, check_inputs, require};
use crate::error::Result;

/// Shenton's law (Shenton 1985, "Ballast deformation and track deterioration"; Hunt 1986
/// eq. 5.1) [H]:
///
/// S = K_s (A_e / A_ref) [ (c + l L) N^b + d N ]      (S in mm)
///
/// with K_s the sleeper factor (1.1 for BR concrete sleepers), A_e the equivalent axle load in
/// t (A_ref = 20 t), L the lift at the last tamping in mm (0 on new track, Hunt Ch. 5 [M]),
/// N the axle passes, and Shenton's c = 0.69, l = 0.028 /mm, b = 0.2, d = 2.7e-6.
///
/// Units at the boundary: the effective axle load arrives in N and is divided by 9.81 kN/t;
/// the settlement leaves in m. L comes from the sleeper's state (set by tamping).
///
/// Continuation (docs/settlement.md §4, [M]): strain hardening. With the new load, the equivalent
/// cycles N_eq solve K_s (A/A_ref) f(N_eq) = S_current, then S = K_s (A/A_ref) f(N_eq + ΔN).
/// In u = N^b the equation c' u + d u^(1/b) = s is convex and increasing, so Newton started
/// above the root (at the smaller of s/c' and (s/d)^b) decreases monotonically onto it:
/// no bracketing fallback is needed, a handful of steps reach machine precision.
///
/// Mixed traffic within a cycle: the law's own rule, Hunt's eq. 5.2 equivalent axle load
/// A_e = (Σ N_i A_i^(1/b) / Σ N_i)^b over every axle of every vehicle type (1/b = 5), then
/// eq. 5.1 for Σ N_i passes. Hunt derives it neglecting the linear term; because the
/// 5th-power mean also scales that term (which is additive in A N), eq. 5.2 settles more than
/// advancing each vehicle type in turn (about +12 % for 30 % 25 t / 70 % 12 t axles over 10⁶
/// passes, pinned by a test). The sequential reading is `advance` once per block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shenton {
    /// K_s, dimensionless; 1.1 for BR concrete sleepers [H]; other types to be sourced.
    #[serde(default = "default_sleeper_factor")]
    pub sleeper_factor: f64,
    /// c, the consolidation coefficient (0.69).
    #[serde(default = "default_consolidation_coefficient")]
    pub consolidation_coefficient: f64,
    /// l, the lift coefficient, per mm of lift (0.028).
    #[serde(default = "default_lift_coefficient")]
    pub lift_coefficient_per_mm: f64,
    /// b, the exponent of N in the consolidation term (0.2).
    #[serde(default = "default_consolidation_exponent")]
    pub consolidation_exponent: f64,
    /// d, the coefficient of the linear term (2.7e-6 per axle pass).
    #[serde(default = "default_linear_coefficient")]
    pub linear_coefficient: f64,
    /// A_ref, t (20).
    #[serde(default = "default_reference_axle_load")]
    pub reference_axle_load_t: f64,
}

fn default_sleeper_factor() -> f64 {
    1.1
}
fn default_consolidation_coefficient() -> f64 {
    0.69
}
fn default_lift_coefficient() -> f64 {
    0.028
}
fn default_consolidation_exponent() -> f64 {
    0.2
}
fn default_linear_coefficient() -> f64 {
    2.7e-6
}
fn default_reference_axle_load() -> f64 {
    20.0
}

impl Default for Shenton {
    fn default() -> Self {
        Shenton {
            sleeper_factor: default_sleeper_factor(),
            consolidation_coefficient: default_consolidation_coefficient(),
            lift_coefficient_per_mm: default_lift_coefficient(),
            consolidation_exponent: default_consolidation_exponent(),
            linear_coefficient: default_linear_coefficient(),
            reference_axle_load_t: default_reference_axle_load(),
        }
    }
}

impl Shenton {
    /// Shenton's law with sleeper factor `sleeper_factor` and his published constants.
    pub fn new(sleeper_factor: f64) -> Result<Self> {
        let law = Shenton {
            sleeper_factor,
            ..Shenton::default()
        };
        law.validate("shenton")?;
        Ok(law)
    }

    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(
            self.sleeper_factor > 0.0,
            context,
            "sleeper_factor",
            self.sleeper_factor,
            "> 0",
        )?;
        require(
            self.consolidation_coefficient > 0.0,
            context,
            "consolidation_coefficient",
            self.consolidation_coefficient,
            "> 0",
        )?;
        require(
            self.lift_coefficient_per_mm >= 0.0,
            context,
            "lift_coefficient_per_mm",
            self.lift_coefficient_per_mm,
            ">= 0",
        )?;
        require(
            self.consolidation_exponent > 0.0 && self.consolidation_exponent < 1.0,
            context,
            "consolidation_exponent",
            self.consolidation_exponent,
            "in (0, 1)",
        )?;
        require(
            self.linear_coefficient >= 0.0,
            context,
            "linear_coefficient",
            self.linear_coefficient,
            ">= 0",
        )?;
        require(
            self.reference_axle_load_t > 0.0,
            context,
            "reference_axle_load_t",
            self.reference_axle_load_t,
            "> 0",
        )
    }

    /// Eq. 5.1 in closed form: settlement in mm of a fresh (just tamped) sleeper after
    /// `cycles` passes of `axle_load_t` with lift `lift_mm`.
    pub fn settlement_mm(&self, axle_load_t: f64, cycles: f64, lift_mm: f64) -> f64 {
        self.scale(axle_load_t) * self.shape(cycles, lift_mm)
    }

    fn scale(&self, axle_load_t: f64) -> f64 {
        self.sleeper_factor * axle_load_t / self.reference_axle_load_t
    }

    fn consolidation(&self, lift_mm: f64) -> f64 {
        self.consolidation_coefficient + self.lift_coefficient_per_mm * lift_mm
    }

    /// f(N) = (c + l L) N^b + d N.
    fn shape(&self, cycles: f64, lift_mm: f64) -> f64 {
        self.consolidation(lift_mm) * cycles.powf(self.consolidation_exponent)
            + self.linear_coefficient * cycles
    }

    /// The N with f(N) = `target` (mm per unit scale), by Newton in u = N^b from above.
    fn equivalent_cycles(&self, target: f64, lift_mm: f64) -> f64 {
        if target <= 0.0 {
            return 0.0;
        }
        let c = self.consolidation(lift_mm);
        let d = self.linear_coefficient;
        let power = 1.0 / self.consolidation_exponent;
        let mut u = target / c;
        if d > 0.0 {
            u = u.min((target / d).powf(self.consolidation_exponent));
        }
        for _ in 0..100 {
            let residual = c * u + d * u.powf(power) - target;
            let slope = c + d * power * u.powf(power - 1.0);
            let step = residual / slope;
            u -= step;
            if step.abs() <= 1e-15 * u.abs() {
                break;
            }
        }
        u.max(0.0).powf(power)
    }
}

impl SettlementLaw for Shenton {
    fn name(&self) -> &'static str {
        "shenton"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        check_inputs(self.name(), state, &load, cycles)?;
        let factor = state.rate_factor();
        let scale = self.scale(load.axle_load_t());
        state.cycles += cycles;
        if scale <= 0.0 || cycles == 0.0 {
            return Ok(0.0);
        }
        let current_mm = state.settlement_m * 1e3 / factor;
        let start = self.equivalent_cycles(current_mm / scale, state.lift_mm);
        let increment_mm =
            scale * (self.shape(start + cycles, state.lift_mm) - self.shape(start, state.lift_mm));
        let increment_m = factor * increment_mm * 1e-3;
        state.settlement_m += increment_m;
        Ok(increment_m)
    }

    /// Eq. 5.2 over the blocks, then eq. 5.1 (the doc comment of [`Shenton`]).
    fn advance_cycle(&self, state: &mut SleeperState, loads: &[LoadBlock]) -> Result<f64> {
        let exponent = 1.0 / self.consolidation_exponent;
        let (mut sum, mut passes) = (PowerSum::default(), 0.0);
        for block in loads {
            check_inputs(self.name(), state, &block.load, block.passes)?;
            sum.add(block.load.axle_load_n, block.passes, exponent);
            passes += block.passes;
        }
        let equivalent = EffectiveLoad {
            axle_load_n: sum.mean(passes, exponent),
            ..EffectiveLoad::default()
        };
        self.advance(state, equivalent, passes)
    }
}
