//! Hunt's equivalent lumped (one-DOF) track under a wheel (Hunt 1986 App. I; reference
//! `docs/track-models.md` §6), per rail.
//!
//! Single layer (eqs I.4-I.6): matching the low-frequency expansion of the beam-on-Winkler
//! receptance to a mass-spring-damper gives K_t = 2k/β, M_t = 3m/(2β), C_t = 3c/(2β) with
//! β = (k/(4EI))^(1/4). Layered tracks (App. I.2) are first reduced to an equivalent single
//! layer from the static deflected shape: the layers are springs in series, each layer deflects
//! the share f_i = (1/k_i)/Σ(1/k_j) of the rail deflection, and equating strain energy,
//! dissipation and kinetic energy gives k_e = 1/Σ(1/k_j), c_e = Σ c_i f_i², and
//! m_e = m_r + m_s (1 - f_pad)² + m_b f_subgrade². For pad + ballast this is Hunt's
//! c_e = (c_p k_f² + c_f k_p²)/(k_f + k_p)² and the physical reading (docs/track-models.md §6)
//! m_e = m_r + m_s k_p²/(k_f + k_p)² [M] (the alternative m_r k_f²/(k_f+k_p)² rail weighting is
//! not implemented). A rigid pad is the limit k_p -> infinity (single layer, m = m_r + m_s).
//! Zhai's ballast mass and subgrade extend the same series rule; the ballast shear coupling is
//! ignored by the lumped track [M].
//!
//! Valid to ~50 Hz (docs/track-models.md §6); it represents the ballast force poorly because it
//! has no sleeper layer.

use super::Track;

/// Equivalent one-DOF track under one wheel, per rail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LumpedTrack {
    /// Equivalent single-layer foundation modulus k_e (N/m²).
    pub foundation_n_per_m2: f64,
    /// Equivalent damping c_e (N s/m²).
    pub damping_n_s_per_m2: f64,
    /// Equivalent track mass m_e (kg/m).
    pub mass_kg_per_m: f64,
    /// β = (k_e/(4EI))^(1/4) (1/m).
    pub beta_per_m: f64,
    /// K_t (N/m).
    pub stiffness_n_per_m: f64,
    /// M_t (kg).
    pub mass_kg: f64,
    /// C_t (N s/m).
    pub damping_n_s_per_m: f64,
}

impl LumpedTrack {
    /// App. I applied to `track` (layers per metre = rail-seat values / spacing).
    pub fn from_track(track: &Track) -> LumpedTrack {
        let spacing = track.spacing_m();
        let seat = &track.seat;
        // (stiffness, damping) per metre of each series layer, top to bottom.
        let pad = (!track.rigid_pad).then(|| {
            (
                seat.pad_stiffness_n_per_m / spacing,
                seat.pad_damping_n_s_per_m / spacing,
            )
        });
        let ballast = (
            seat.ballast_stiffness_n_per_m / spacing,
            seat.ballast_damping_n_s_per_m / spacing,
        );
        let subgrade = (seat.ballast_mass_kg > 0.0).then(|| {
            (
                seat.subgrade_stiffness_n_per_m / spacing,
                seat.subgrade_damping_n_s_per_m / spacing,
            )
        });
        let layers: Vec<(f64, f64)> = pad.into_iter().chain([ballast]).chain(subgrade).collect();
        let compliance: f64 = layers.iter().map(|(k, _)| 1.0 / k).sum();
        let share = |k: f64| (1.0 / k) / compliance;
        let foundation = 1.0 / compliance;
        let damping: f64 = layers.iter().map(|&(k, c)| c * share(k).powi(2)).sum();
        let below_pad = 1.0 - pad.map_or(0.0, |(k, _)| share(k));
        let ballast_share = subgrade.map_or(0.0, |(k, _)| share(k));
        let mass = track.data.rail.mass_kg_per_m
            + seat.sleeper_mass_kg / spacing * below_pad.powi(2)
            + seat.ballast_mass_kg / spacing * ballast_share.powi(2);
        LumpedTrack::single_layer(
            foundation,
            damping,
            mass,
            track.data.rail.bending_stiffness_n_m2,
        )
    }

    /// Eqs I.4-I.6 for a single layer of modulus k, damping c and mass m per metre under EI.
    pub fn single_layer(
        k_n_per_m2: f64,
        c_n_s_per_m2: f64,
        m_kg_per_m: f64,
        ei_n_m2: f64,
    ) -> LumpedTrack {
        let beta = (k_n_per_m2 / (4.0 * ei_n_m2)).powf(0.25);
        LumpedTrack {
            foundation_n_per_m2: k_n_per_m2,
            damping_n_s_per_m2: c_n_s_per_m2,
            mass_kg_per_m: m_kg_per_m,
            beta_per_m: beta,
            stiffness_n_per_m: 2.0 * k_n_per_m2 / beta,
            mass_kg: 1.5 * m_kg_per_m / beta,
            damping_n_s_per_m: 1.5 * c_n_s_per_m2 / beta,
        }
    }
}

impl LumpedTrack {
    /// The track `share` of the way from `self` to `other` (each field linearly; 0 is `self`).
    pub fn blend(&self, other: &LumpedTrack, share: f64) -> LumpedTrack {
        let mix = |a: f64, b: f64| a + share * (b - a);
        LumpedTrack {
            foundation_n_per_m2: mix(self.foundation_n_per_m2, other.foundation_n_per_m2),
            damping_n_s_per_m2: mix(self.damping_n_s_per_m2, other.damping_n_s_per_m2),
            mass_kg_per_m: mix(self.mass_kg_per_m, other.mass_kg_per_m),
            beta_per_m: mix(self.beta_per_m, other.beta_per_m),
            stiffness_n_per_m: mix(self.stiffness_n_per_m, other.stiffness_n_per_m),
            mass_kg: mix(self.mass_kg, other.mass_kg),
            damping_n_s_per_m: mix(self.damping_n_s_per_m, other.damping_n_s_per_m),
        }
    }
}

/// How a wheel's lumped track passes from one track to the next at a join of two tracks along
/// a pass (a bridge deck and its approach). A lumped spring that changed at once would meet
/// the wheel with the new track's stiffness at the old track's deflection and kick the track
/// mass into the wheel, which the real track does not: the rail spreads the load over ~1/β on
/// both sides. The lumped stiffness under a wheel at `a` from the join is therefore taken as
/// the point stiffness 1/w(a, a) of Hetényi's beam on the two equivalent foundations
/// ([`two_foundation_deflection`]); the share s(a) = (K(a) − K_before)/(K_after − K_before) of
/// that change then blends every lumped parameter ([`LumpedTrack::blend`]). Far from the join
/// (beyond 5/β of the softer track, where the free solutions have decayed to e^-5 < 1 %) each
/// track is its own. Tracks of one stiffness blend linearly over ±1/β.
#[derive(Debug, Clone, PartialEq)]
pub struct JoinShare {
    /// Half-width of the blended zone around the join (m).
    half_width_m: f64,
    /// s at `-half_width_m + i step`, i = 0..=SAMPLES.
    share: Vec<f64>,
}

impl JoinShare {
    const SAMPLES: usize = 400;

    /// The share across a join from `before` to `after` under a rail of bending stiffness
    /// `ei_n_m2`.
    pub fn new(before: &LumpedTrack, after: &LumpedTrack, ei_n_m2: f64) -> JoinShare {
        let softer_beta = before.beta_per_m.min(after.beta_per_m);
        let half_width_m = 5.0 / softer_beta;
        let (k1, k2) = (before.foundation_n_per_m2, after.foundation_n_per_m2);
        // K = 2k/β, the point stiffness of the infinite beam on each foundation.
        let (stiff_before, stiff_after) = (before.stiffness_n_per_m, after.stiffness_n_per_m);
        let step = 2.0 * half_width_m / Self::SAMPLES as f64;
        let share = (0..=Self::SAMPLES)
            .map(|i| {
                let a = -half_width_m + i as f64 * step;
                if (stiff_after - stiff_before).abs() <= 1e-9 * stiff_before {
                    return ((a * softer_beta + 1.0) / 2.0).clamp(0.0, 1.0);
                }
                let point = 1.0 / two_foundation_deflection(ei_n_m2, k1, k2, a, a);
                (point - stiff_before) / (stiff_after - stiff_before)
            })
            .collect();
        JoinShare {
            half_width_m,
            share,
        }
    }

    /// Half-width of the blended zone (m).
    pub fn half_width_m(&self) -> f64 {
        self.half_width_m
    }

    /// s at `a_m` from the join (0 before the zone, 1 after it; linear between samples).
    pub fn at(&self, a_m: f64) -> f64 {
        if a_m <= -self.half_width_m {
            return 0.0;
        }
        if a_m >= self.half_width_m {
            return 1.0;
        }
        let u = (a_m + self.half_width_m) / (2.0 * self.half_width_m) * Self::SAMPLES as f64;
        let i = (u.floor() as usize).min(Self::SAMPLES - 1);
        let f = u - i as f64;
        self.share[i] + f * (self.share[i + 1] - self.share[i])
    }
}

/// Deflection (m) at `x` of an infinite Euler beam (bending stiffness `ei`) on two Winkler
/// foundations joined at x = 0, `k1` for x < 0 and `k2` for x > 0 (N/m²), under a unit
/// force at `a` (Hetényi 1946 Ch. 2: the semi-infinite solutions joined with w, w', M and
/// V continuous). For a > 0 it is the infinite beam on k2, (β₂/2k₂) e^(-β₂|x-a|)
/// (cos β₂|x-a| + sin β₂|x-a|), plus a free solution decaying into x > 0,
/// e^(-β₂x)(C cos β₂x + D sin β₂x), and on x < 0 e^(β₁x)(A cos β₁x + B sin β₁x); the four
/// matching conditions at 0 give A, B, C, D. Derivatives are taken as Re and Im of powers
/// of the complex exponents.
pub fn two_foundation_deflection(ei: f64, k1: f64, k2: f64, a: f64, x: f64) -> f64 {
    use nalgebra::{Complex, Matrix4, Vector4};
    if a < 0.0 {
        return two_foundation_deflection(ei, k2, k1, -a, -x);
    }
    let (b1, b2) = ((k1 / (4.0 * ei)).powf(0.25), (k2 / (4.0 * ei)).powf(0.25));
    let left = Complex::new(b1, b1);
    let right = Complex::new(-b2, b2);
    let amplitude = b2 / (2.0 * k2);
    let loaded = |u: f64| amplitude * (-b2 * u).exp() * ((b2 * u).cos() + (b2 * u).sin());
    let mut m = Matrix4::zeros();
    let mut rhs = Vector4::zeros();
    for n in 0..4 {
        let (l, r) = (left.powi(n), right.powi(n));
        m[(n as usize, 0)] = l.re;
        m[(n as usize, 1)] = l.im;
        m[(n as usize, 2)] = -r.re;
        m[(n as usize, 3)] = -r.im;
        // d^n/dx^n of the loaded solution at 0 (x < a: u = a - x).
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        rhs[n as usize] =
            amplitude * sign * (Complex::new(1.0, -1.0) * right.powi(n) * (right * a).exp()).re;
    }
    // Regular for positive moduli and stiffness (validated tracks): the two decaying
    // solutions' exponents differ.
    let Some(c) = m.lu().solve(&rhs) else {
        return f64::NAN;
    };
    if x < 0.0 {
        (b1 * x).exp() * (c[0] * (b1 * x).cos() + c[1] * (b1 * x).sin())
    } else {
        loaded((x - a).abs()) + (-b2 * x).exp() * (c[2] * (b2 * x).cos() + c[3] * (b2 * x).sin())
    }
}
