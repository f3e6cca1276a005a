//! Varandas' load-histogram settlement law.

use serde::{Deserialize, Serialize};

use super::{EffectiveLoad, LoadBlock, SettlementLaw, SleeperState, check_inputs, require};
use crate::error::Result;

/// Varandas, Hölscher & Silva (2014), *Proc. IMechE F* 228:242 [M]: the settlement of pass n is
///
/// u_n = (γ / M) ∫_0^{F_n} F^α (1 / (h(F) + 1))^β dF,
/// M = F_0^(α+1) / (α+1) · Σ_{n=1}^{N_0} n^(−β),
///
/// with h(F) the number of previous passes whose load exceeded F: load levels seen before
/// count less. γ is the settlement after N_0 passes of F_0, by construction. Defaults as in
/// ROSE: α = 0.6, β = 0.82, γ = 10 mm, N_0 = 10⁶, F_0 = 50 kN (sleeper force).
///
/// **State:** the sleeper's load history (level, passes), one entry per distinct load, so h is
/// a step function. A block of m passes at F' is summed exactly: on each interval of F where h
/// = H, the passes j = 0..m−1 of the block see h = H + j, so the block contributes
/// (F_hi^(α+1) − F_lo^(α+1))/(α+1) · Σ_{n=H+1}^{H+m} n^(−β), and that power sum is a difference
/// of Hurwitz zeta values (Euler-Maclaurin). Splitting a constant load into any number of
/// blocks therefore gives the same settlement, and one block of N_0 passes at F_0 gives γ.
///
/// **Mixed traffic** is the law's own load histogram: every pass is one entry of h, so the
/// settlement after any traffic is (γ / M) ∫_0^∞ F^α Σ_{k=1}^{H(F)} k^(−β) dF with H(F) the
/// total passes above F, which does not depend on the order of the passes. One cycle's blocks
/// are therefore swept together, from the highest level down over the union of the cycle's and
/// the history's levels: on each interval the cycle adds Σ_{n=H_old+1}^{H_old+M} n^(−β), M its
/// passes above the interval. This is exact, not an equivalent load (a power mean of the levels
/// underestimates: 10⁴ passes each at 41.87 and 20.93 kN settle 26.7 % less with the mean).
///
/// The load is the effective sleeper force of the §1 rule (peak sleeper force), in N. The
/// history grows by one entry per new load level (amortised allocation only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Varandas {
    /// α, load exponent (0.6).
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// β, history exponent (0.82).
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// γ, settlement after N_0 passes of F_0, mm (10).
    #[serde(default = "default_gamma")]
    pub gamma_mm: f64,
    /// N_0, passes (10⁶).
    #[serde(default = "default_reference_cycles")]
    pub reference_cycles: f64,
    /// F_0, sleeper force, kN (50).
    #[serde(default = "default_reference_force")]
    pub reference_force_kn: f64,
}

fn default_alpha() -> f64 {
    0.6
}
fn default_beta() -> f64 {
    0.82
}
fn default_gamma() -> f64 {
    10.0
}
fn default_reference_cycles() -> f64 {
    1e6
}
fn default_reference_force() -> f64 {
    50.0
}

impl Default for Varandas {
    fn default() -> Self {
        Varandas {
            alpha: default_alpha(),
            beta: default_beta(),
            gamma_mm: default_gamma(),
            reference_cycles: default_reference_cycles(),
            reference_force_kn: default_reference_force(),
        }
    }
}

/// Relative tolerance under which two load levels are merged into one history entry.
const SAME_LEVEL: f64 = 1e-12;

impl Varandas {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        require(self.alpha > -1.0, context, "alpha", self.alpha, "> -1")?;
        require(self.beta >= 0.0, context, "beta", self.beta, ">= 0")?;
        require(
            self.gamma_mm >= 0.0,
            context,
            "gamma_mm",
            self.gamma_mm,
            ">= 0",
        )?;
        require(
            self.reference_cycles >= 1.0,
            context,
            "reference_cycles",
            self.reference_cycles,
            ">= 1",
        )?;
        require(
            self.reference_force_kn > 0.0,
            context,
            "reference_force_kn",
            self.reference_force_kn,
            "> 0",
        )
    }

    /// Σ_{n=1}^{N_0} n^(−β): the normalisation M without the F_0^(α+1)/(α+1) factor.
    fn normalisation(&self) -> f64 {
        power_sum(1.0, self.reference_cycles, self.beta)
    }
}

impl SettlementLaw for Varandas {
    fn name(&self) -> &'static str {
        "varandas"
    }

    fn advance(&self, state: &mut SleeperState, load: EffectiveLoad, cycles: f64) -> Result<f64> {
        self.advance_cycle(state, &[LoadBlock::new(load, cycles)])
    }

    fn advance_cycle(&self, state: &mut SleeperState, loads: &[LoadBlock]) -> Result<f64> {
        let mut passes = 0.0;
        for block in loads {
            check_inputs(self.name(), state, &block.load, block.passes)?;
            passes += block.passes;
        }
        state.cycles += passes;
        let weighted = self.cycle_integral(&state.history, loads);
        for block in loads {
            let level = self.level(block);
            if level > 0.0 {
                record(&mut state.history, level, block.passes);
            }
        }
        let increment_m =
            state.rate_factor() * self.gamma_mm * weighted / self.normalisation() * 1e-3;
        state.settlement_m += increment_m;
        Ok(increment_m)
    }
}

impl Varandas {
    /// The block's load level F / F_0, or 0 if it carries no load or no passes.
    fn level(&self, block: &LoadBlock) -> f64 {
        if block.passes > 0.0 {
            block.load.sleeper_force_n.max(0.0) * 1e-3 / self.reference_force_kn
        } else {
            0.0
        }
    }

    /// (α+1) ∫_0^∞ f^α Σ_{n=H_old(f)+1}^{H_old(f)+M(f)} n^(−β) df with f = F/F_0, H_old the
    /// history's passes above f and M the cycle's: the cycle's settlement in units of
    /// γ / Σ_{n=1}^{N_0} n^(−β), summed interval by interval down the union of the levels.
    fn cycle_integral(&self, history: &[(f64, f64)], loads: &[LoadBlock]) -> f64 {
        let power = self.alpha + 1.0;
        let below = |level: f64, upper: f64| level > 0.0 && level < upper * (1.0 - SAME_LEVEL);
        // The cycle's next level below `upper` by a scan (a cycle has a few dozen blocks at
        // most), so nothing is sorted or allocated.
        let next_below = |upper: f64| {
            loads
                .iter()
                .map(|block| self.level(block))
                .filter(|&level| below(level, upper))
                .fold(0.0, f64::max)
        };
        let mut cycle_level = next_below(f64::INFINITY);
        let mut ceiling = f64::INFINITY;
        let mut upper = cycle_level;
        let (mut index, mut old, mut new) = (history.len(), 0.0, 0.0);
        let mut weighted = 0.0;
        while upper > 0.0 {
            // Absorb every pass at `upper` (within the merge tolerance), old and new.
            while index > 0 && history[index - 1].0 >= upper * (1.0 - SAME_LEVEL) {
                index -= 1;
                old += history[index].1;
            }
            if cycle_level > 0.0 && !below(cycle_level, upper) {
                new += loads
                    .iter()
                    .filter(|block| {
                        let level = self.level(block);
                        !below(level, upper) && below(level, ceiling)
                    })
                    .map(|block| block.passes)
                    .sum::<f64>();
                ceiling = upper;
                cycle_level = next_below(upper);
            }
            let history_below = if index > 0 { history[index - 1].0 } else { 0.0 };
            let lower = cycle_level.max(history_below);
            weighted +=
                (upper.powf(power) - lower.powf(power)) * power_sum(old + 1.0, new, self.beta);
            upper = lower;
        }
        weighted
    }
}

/// Adds `passes` at `level` to the sorted history, merging equal levels.
fn record(history: &mut Vec<(f64, f64)>, level: f64, passes: f64) {
    let split = history.partition_point(|&(seen, _)| seen < level * (1.0 - SAME_LEVEL));
    match history.get_mut(split) {
        Some(entry) if entry.0 <= level * (1.0 + SAME_LEVEL) => entry.1 += passes,
        _ => history.insert(split, (level, passes)),
    }
}

/// Σ_{j=0}^{count−1} (first + j)^(−s) for first >= 1 and real count >= 0: exact terms for a
/// small whole count, else ζ(s, first) − ζ(s, first + count) with the Hurwitz zeta of
/// [`hurwitz`] (the difference is what matters, so it holds for s <= 1 as well).
pub(crate) fn power_sum(first: f64, count: f64, s: f64) -> f64 {
    if count <= 64.0 && count.fract() == 0.0 {
        return (0..count as u32).map(|j| (first + j as f64).powf(-s)).sum();
    }
    hurwitz(s, first) - hurwitz(s, first + count)
}

/// ζ(s, x) up to a constant independent of x (exact analytic continuation for s < 1; for
/// s = 1, −ψ(x)): direct terms until x >= 10, then the Euler-Maclaurin expansion to x^(−s−5),
/// whose truncation error there is below 1e-13 relative for s <= 2.
fn hurwitz(s: f64, x: f64) -> f64 {
    let mut x = x;
    let mut direct = 0.0;
    while x < 10.0 {
        direct += x.powf(-s);
        x += 1.0;
    }
    let leading = if (s - 1.0).abs() < 1e-12 {
        -x.ln()
    } else {
        x.powf(1.0 - s) / (s - 1.0)
    };
    let term = x.powf(-s);
    let inverse_square = 1.0 / (x * x);
    let first = s / 12.0 / x;
    let second = -s * (s + 1.0) * (s + 2.0) / 720.0 / x * inverse_square;
    let third = s * (s + 1.0) * (s + 2.0) * (s + 3.0) * (s + 4.0) / 30240.0 / x
        * inverse_square
        * inverse_square;
    direct + leading + term * (0.5 + first + second + third)
}
