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
