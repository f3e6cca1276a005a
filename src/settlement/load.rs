//! The effective load a law sees (docs/settlement.md §1), one cycle's traffic on a sleeper as
//! a list of [`LoadBlock`]s, and the weighted power mean of Hunt's eq. 5.2.

use crate::error::{Error, Result};

/// One tonne of load as a force, N (reference convention: 1 t = 9.81 kN).
pub const TONNE_FORCE_N: f64 = 9810.0;

/// The load one axle pass puts on one sleeper, in every form a law may need. All magnitudes
/// are compressive-positive; a negative value (sleeper lifting) is treated as no load.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EffectiveLoad {
    /// Effective axle load, N: what laws written for axle loads (Shenton, tonnage laws) use.
    pub axle_load_n: f64,
    /// Peak sleeper/ballast force, N, including the static load: what force laws use
    /// (Varandas, Li & Selig).
    pub sleeper_force_n: f64,
    /// Peak elastic sleeper deflection, m: what deflection laws use (Guérin).
    pub deflection_m: f64,
    /// Lateral/vertical sleeper force ratio L/P (magnitude) at the instant of peak lateral
    /// force: what the BR lateral law uses.
    pub lateral_ratio: f64,
}

impl EffectiveLoad {
    /// **The effective-load rule (docs/settlement.md §1, trackdet's choice [M], the same for every
    /// law):** with r = F_peak / F_static, the ratio of the peak sleeper force while the axle
    /// passes (static load included) to the static sleeper force the same axle produces on
    /// the same track model,
    ///
    /// A_eff = r A_static,  F_eff = F_peak = r F_static,  y_eff = r y_static,
    ///
    /// so a flat, uniform track (r = 1) gives every law its static-load value exactly. The
    /// deflection scales with the force (linear track); a solver that computes the peak
    /// deflection itself may set `deflection_m` directly instead. Hunt feeds Shenton the peak
    /// sleeper force without stating the normalisation; this ratio is the recommended reading.
    pub fn from_peak(
        static_axle_load_n: f64,
        static_sleeper_force_n: f64,
        peak_sleeper_force_n: f64,
        static_deflection_m: f64,
    ) -> Result<Self> {
        if !(static_sleeper_force_n.is_finite() && static_sleeper_force_n > 0.0) {
            return Err(Error::Numerics(format!(
                "effective load: static sleeper force {static_sleeper_force_n} N, must be finite and > 0"
            )));
        }
        let ratio = peak_sleeper_force_n / static_sleeper_force_n;
        let load = EffectiveLoad {
            axle_load_n: ratio * static_axle_load_n,
            sleeper_force_n: peak_sleeper_force_n,
            deflection_m: ratio * static_deflection_m,
            lateral_ratio: 0.0,
        };
        if load.is_finite() {
            Ok(load)
        } else {
            Err(Error::Numerics(format!(
                "effective load: non-finite result {load:?} from peak force {peak_sleeper_force_n} N"
            )))
        }
    }

    /// The same load with the given lateral/vertical sleeper force ratio.
    pub fn with_lateral_ratio(self, lateral_ratio: f64) -> Self {
        EffectiveLoad {
            lateral_ratio,
            ..self
        }
    }

    /// Effective axle load in tonnes (the unit of Shenton and the tonnage laws).
    pub fn axle_load_t(&self) -> f64 {
        self.axle_load_n.max(0.0) / TONNE_FORCE_N
    }

    /// True if every field is finite.
    pub fn is_finite(&self) -> bool {
        self.axle_load_n.is_finite()
            && self.sleeper_force_n.is_finite()
            && self.deflection_m.is_finite()
            && self.lateral_ratio.is_finite()
    }
}

/// One block of a cycle's traffic on one sleeper: `passes` axle passes of `load` (one axle
/// class of one vehicle type: its vehicles in the cycle × 1). A cycle is a slice of them, which
/// the caller fills in a buffer it reuses, so the loop allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadBlock {
    /// The effective load of one pass.
    pub load: EffectiveLoad,
    /// Axle passes in the cycle (>= 0).
    pub passes: f64,
}

impl LoadBlock {
    /// `passes` passes of `load`.
    pub fn new(load: EffectiveLoad, passes: f64) -> Self {
        LoadBlock { load, passes }
    }
}

/// Hunt eq. 5.2 generalised: the weighted power mean (Σ w x^q / Σ w)^(1/q) of non-negative
/// `values` (negatives count as 0) with `weights` (passes). Eq. 5.2 is q = 5 on axle loads.
/// Returns 0 for no weight. Scaled by the largest value so x^q cannot overflow.
pub fn power_mean(values: &[f64], weights: &[f64], exponent: f64) -> f64 {
    let mut sum = PowerSum::default();
    let mut total = 0.0;
    for (&value, &weight) in values.iter().zip(weights) {
        sum.add(value, weight, exponent);
        total += weight;
    }
    sum.mean(total, exponent)
}

/// Σ w (x / scale)^q with `scale` the largest x seen, so huge exponents do not overflow.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct PowerSum {
    scale: f64,
    sum: f64,
}

impl PowerSum {
    pub(crate) fn add(&mut self, value: f64, weight: f64, exponent: f64) {
        let value = value.max(0.0);
        if value == 0.0 || weight == 0.0 {
            return;
        }
        if value > self.scale {
            self.sum *= (self.scale / value).powf(exponent);
            self.scale = value;
        }
        self.sum += weight * (value / self.scale).powf(exponent);
    }

    pub(crate) fn mean(&self, total_weight: f64, exponent: f64) -> f64 {
        if self.sum == 0.0 || total_weight <= 0.0 {
            0.0
        } else {
            self.scale * (self.sum / total_weight).powf(1.0 / exponent)
        }
    }
}
