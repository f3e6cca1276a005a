//! The effective load a law sees (docs/settlement.md §1) and the equivalent load of a mix of axles
//! and vehicle types within one cycle (Hunt eq. 5.2 and its analogue for each law).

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
struct PowerSum {
    scale: f64,
    sum: f64,
}

impl PowerSum {
    fn add(&mut self, value: f64, weight: f64, exponent: f64) {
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

    fn mean(&self, total_weight: f64, exponent: f64) -> f64 {
        if self.sum == 0.0 || total_weight <= 0.0 {
            0.0
        } else {
            self.scale * (self.sum / total_weight).powf(1.0 / exponent)
        }
    }
}

/// Σ w exp(rate r), kept as log-sum-exp around the largest r so it cannot overflow.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ExponentialSum {
    largest: f64,
    sum: f64,
}

impl Default for ExponentialSum {
    fn default() -> Self {
        ExponentialSum {
            largest: f64::NEG_INFINITY,
            sum: 0.0,
        }
    }
}

impl ExponentialSum {
    fn add(&mut self, value: f64, weight: f64, rate: f64) {
        if weight == 0.0 {
            return;
        }
        if value > self.largest {
            self.sum *= (rate * (self.largest - value)).exp();
            self.largest = value;
        }
        self.sum += weight * (rate * (value - self.largest)).exp();
    }

    /// The r_e with exp(rate r_e) = Σ w exp(rate r) / Σ w.
    fn mean(&self, total_weight: f64, rate: f64) -> f64 {
        if self.sum == 0.0 || total_weight <= 0.0 {
            0.0
        } else {
            self.largest + (self.sum / total_weight).ln() / rate
        }
    }
}

/// Accumulates the loads of one sleeper over the axles of every vehicle type in one cycle and
/// returns one equivalent load for the cycle's total passes (Hunt §7 step 6 and eq. 5.2).
///
/// Magnitudes (axle load, sleeper force, deflection) combine as a power mean with the law's
/// exponent q: the mean that makes a pure power law c x^p N^b order-independent under strain
/// hardening is q = p / b (Shenton: 1 / 0.2 = 5, eq. 5.2; Hunt derives it neglecting the
/// linear term). The lateral ratio's magnitude combines by the BR mixed-load rule
/// exp(k r_e) = Σ N_i exp(k r_i) / Σ N_i (k from [`super::BrLateral`]; arithmetic mean when
/// k = 0). Copy, no allocation: make one per sleeper and cycle with [`super::SettlementLaw::mix`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadMix {
    exponent: f64,
    lateral_rate: f64,
    cycles: f64,
    axle: PowerSum,
    force: PowerSum,
    deflection: PowerSum,
    lateral: ExponentialSum,
    lateral_plain: f64,
}

impl LoadMix {
    /// A mix whose magnitudes combine as the power mean with `exponent` (> 0) and whose
    /// lateral ratio combines arithmetically.
    pub fn power(exponent: f64) -> Self {
        LoadMix {
            exponent,
            lateral_rate: 0.0,
            cycles: 0.0,
            axle: PowerSum::default(),
            force: PowerSum::default(),
            deflection: PowerSum::default(),
            lateral: ExponentialSum::default(),
            lateral_plain: 0.0,
        }
    }

    /// The same mix with the lateral ratio combined as exp(rate r) (BR rule).
    pub fn with_lateral_rate(self, rate: f64) -> Self {
        LoadMix {
            lateral_rate: rate,
            ..self
        }
    }

    /// The power-mean exponent q of the magnitudes.
    pub fn exponent(&self) -> f64 {
        self.exponent
    }

    /// Adds `cycles` passes (axle passes: vehicles of this type in the cycle) of `load`.
    pub fn add(&mut self, load: EffectiveLoad, cycles: f64) {
        let q = self.exponent;
        self.axle.add(load.axle_load_n, cycles, q);
        self.force.add(load.sleeper_force_n, cycles, q);
        self.deflection.add(load.deflection_m, cycles, q);
        if self.lateral_rate != 0.0 {
            let magnitude = load.lateral_ratio.abs();
            self.lateral.add(magnitude, cycles, self.lateral_rate);
        }
        self.lateral_plain += cycles * load.lateral_ratio;
        self.cycles += cycles;
    }

    /// The equivalent load and the total passes added so far.
    pub fn finish(&self) -> (EffectiveLoad, f64) {
        let q = self.exponent;
        let lateral_ratio = if self.cycles <= 0.0 {
            0.0
        } else if self.lateral_rate == 0.0 {
            self.lateral_plain / self.cycles
        } else {
            self.lateral.mean(self.cycles, self.lateral_rate)
        };
        let load = EffectiveLoad {
            axle_load_n: self.axle.mean(self.cycles, q),
            sleeper_force_n: self.force.mean(self.cycles, q),
            deflection_m: self.deflection.mean(self.cycles, q),
            lateral_ratio,
        };
        (load, self.cycles)
    }
}
