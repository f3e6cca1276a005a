//! Lateral track: Hunt's two-layer model (rail head on its web over a track beam on the ballast,
//! Hunt 1986 eqs 2.23-2.24, §2.8, App. III) and its lumped equivalent (Hunt Figs 2.23-2.24;
//! docs/track-models.md §9).
//!
//! The lumped track the lateral solver uses is (a) a one-DOF track layer built as in App. I,
//! K = 2 k_b/β, M = 3 m_t/(2β), C = 3 c_b/(2β) with β = (k_b/(4 EI_l))^(1/4), carrying the
//! whole lateral force of a wheelset, and (b) the rail head as a spring in series with the
//! flange contact. Sleeper forces spread the track-layer force with the Hetényi line of the
//! track beam.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::influence::InfluenceLine;
use crate::error::{Error, Result};

/// The `[lateral]` table of a track file; absent fields take Hunt's §2.8 values.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LateralTrackData {
    /// EI_h, lateral bending stiffness of one rail head (N m²).
    pub head_bending_stiffness_n_m2: f64,
    /// m_h, mass of one rail head (kg/m).
    pub head_mass_kg_per_m: f64,
    /// k_w, web bending stiffness of one rail, foot clamped (N/m²).
    pub web_stiffness_n_per_m2: f64,
    /// c_w, web damping of one rail (N s/m²).
    pub web_damping_n_s_per_m2: f64,
    /// EI_l, lateral bending stiffness of the whole track (N m²).
    pub track_bending_stiffness_n_m2: f64,
    /// m_t, mass of the whole track (kg/m).
    pub track_mass_kg_per_m: f64,
    /// k_b, lateral ballast stiffness of the whole track (N/m²).
    pub ballast_stiffness_n_per_m2: f64,
    /// c_b, lateral ballast damping of the whole track (N s/m²).
    pub ballast_damping_n_s_per_m2: f64,
    /// Lumped rail-head stiffness, head relative to sleeper (N/m); none: 2 k_w/β_h from the
    /// two-layer values. Hunt measured 43 MN/m (App. III).
    pub head_stiffness_n_per_m: Option<f64>,
}

impl Default for LateralTrackData {
    fn default() -> Self {
        LateralTrackData {
            head_bending_stiffness_n_m2: 0.266e6,
            head_mass_kg_per_m: 24.7,
            web_stiffness_n_per_m2: 53.2e6,
            web_damping_n_s_per_m2: 7.25e3,
            track_bending_stiffness_n_m2: 1.44e6,
            track_mass_kg_per_m: 587.0,
            ballast_stiffness_n_per_m2: 25.8e6,
            ballast_damping_n_s_per_m2: 0.167e6,
            head_stiffness_n_per_m: Some(43e6),
        }
    }
}

impl LateralTrackData {
    /// Checks every field; messages name `context`, the field and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        let fields = [
            (
                "head_bending_stiffness_n_m2",
                self.head_bending_stiffness_n_m2,
            ),
            ("head_mass_kg_per_m", self.head_mass_kg_per_m),
            ("web_stiffness_n_per_m2", self.web_stiffness_n_per_m2),
            (
                "track_bending_stiffness_n_m2",
                self.track_bending_stiffness_n_m2,
            ),
            ("track_mass_kg_per_m", self.track_mass_kg_per_m),
            (
                "ballast_stiffness_n_per_m2",
                self.ballast_stiffness_n_per_m2,
            ),
        ];
        for (field, value) in fields {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::input(format!(
                    "{context}: [lateral] {field} = {value} must be a finite number > 0"
                )));
            }
        }
        for (field, value) in [
            ("web_damping_n_s_per_m2", self.web_damping_n_s_per_m2),
            (
                "ballast_damping_n_s_per_m2",
                self.ballast_damping_n_s_per_m2,
            ),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::input(format!(
                    "{context}: [lateral] {field} = {value} must be a finite number >= 0"
                )));
            }
        }
        if let Some(k) = self.head_stiffness_n_per_m
            && !(k.is_finite() && k > 0.0)
        {
            return Err(Error::input(format!(
                "{context}: [lateral] head_stiffness_n_per_m = {k} must be > 0 N/m"
            )));
        }
        Ok(())
    }
}

/// The lumped lateral track under one wheelset.
#[derive(Debug, Clone, PartialEq)]
pub struct LateralTrack {
    /// The file's lateral values.
    pub data: LateralTrackData,
    /// β_l = (k_b/(4 EI_l))^(1/4) of the track beam (1/m).
    pub beta_per_m: f64,
    /// K = 2 k_b/β_l (N/m).
    pub stiffness_n_per_m: f64,
    /// M = 3 m_t/(2 β_l) (kg).
    pub mass_kg: f64,
    /// C = 3 c_b/(2 β_l) (N s/m).
    pub damping_n_s_per_m: f64,
    /// Rail-head spring in series with the flange (N/m).
    pub head_stiffness_n_per_m: f64,
    /// Spreads the track-layer force over the sleepers (normalised Hetényi line).
    pub influence: InfluenceLine,
    /// Sleeper spacing and the position of sleeper 0 (m).
    pub spacing_m: f64,
    /// Position of sleeper 0 (m).
    pub offset_m: f64,
}

impl LateralTrack {
    /// The lumped track of `data` with sleepers at `offset_m + i spacing_m`.
    pub fn new(data: LateralTrackData, spacing_m: f64, offset_m: f64) -> LateralTrack {
        let beta = beta(
            data.ballast_stiffness_n_per_m2,
            data.track_bending_stiffness_n_m2,
        );
        let head = data
            .head_stiffness_n_per_m
            .unwrap_or_else(|| head_stiffness_n_per_m(&data));
        LateralTrack {
            beta_per_m: beta,
            stiffness_n_per_m: 2.0 * data.ballast_stiffness_n_per_m2 / beta,
            mass_kg: 1.5 * data.track_mass_kg_per_m / beta,
            damping_n_s_per_m: 1.5 * data.ballast_damping_n_s_per_m2 / beta,
            head_stiffness_n_per_m: head,
            influence: InfluenceLine::hetenyi(
                data.ballast_stiffness_n_per_m2,
                data.track_bending_stiffness_n_m2,
                spacing_m,
                offset_m,
            ),
            spacing_m,
            offset_m,
            data,
        }
    }

    /// Static lateral stiffness at the rail head of the lumped model: track layer and rail
    /// head in series (N/m).
    pub fn static_head_stiffness_n_per_m(&self) -> f64 {
        1.0 / (1.0 / self.stiffness_n_per_m + 1.0 / self.head_stiffness_n_per_m)
    }
}

fn beta(k: f64, ei: f64) -> f64 {
    (k / (4.0 * ei)).powf(0.25)
}

/// The rail head as a beam EI_h on its web k_w: 2 k_w/β_h (Hetényi point stiffness).
pub fn head_stiffness_n_per_m(data: &LateralTrackData) -> f64 {
    let beta_h = beta(
        data.web_stiffness_n_per_m2,
        data.head_bending_stiffness_n_m2,
    );
    2.0 * data.web_stiffness_n_per_m2 / beta_h
}

/// Static rail-head deflection per unit force of the full two-layer model (m/N), by the
/// Fourier integral of eqs 2.25-2.26 at ω = 0 for one rail head over the track beam:
/// y1(0)/F = (1/π) ∫_0^∞ a2/(a1 a2 − k_w²) ds with a1 = EI_h s⁴ + k_w and
/// a2 = EI_l s⁴ + k_b + k_w. Used to check the lumped model (no closed form for two layers).
pub fn two_layer_static_compliance_m_per_n(data: &LateralTrackData) -> f64 {
    let kw = data.web_stiffness_n_per_m2;
    let kb = data.ballast_stiffness_n_per_m2;
    let receptance = |s: f64| {
        let s4 = s.powi(4);
        let head = data.head_bending_stiffness_n_m2 * s4;
        let track = data.track_bending_stiffness_n_m2 * s4 + kb;
        // (a1 a2 − k_w²) rewritten without the cancellation of k_w² terms.
        (track + kw) / (head * (track + kw) + kw * track)
    };
    point_compliance(beta(kb, data.track_bending_stiffness_n_m2), receptance)
}

/// (1/π) ∫_0^∞ receptance(s) ds for a static point load on an infinite beam (m/N): the
/// substitution s = scale t/(1 − t) maps [0, ∞) to [0, 1), composite Simpson on 20,000 panels
/// (the integrand is smooth and decays as s^-4).
fn point_compliance(scale: f64, receptance: impl Fn(f64) -> f64) -> f64 {
    let n = 20_000;
    let h = 1.0 / n as f64;
    let f = |t: f64| {
        if t >= 1.0 {
            return 0.0;
        }
        let s = scale * t / (1.0 - t);
        receptance(s) * scale / (1.0 - t).powi(2)
    };
    let mut sum = f(0.0) + f(1.0);
    for i in 1..n {
        let t = i as f64 * h;
        sum += f(t) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0 / PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hunt_values_give_the_derived_lumped_track() {
        let track = LateralTrack::new(LateralTrackData::default(), 0.7, 0.0);
        // docs/track-models.md §9: β_l = 1.455 1/m, K = 3.55e7 N/m, M = 605 kg, C = 1.72e5 N s/m.
        assert!((track.beta_per_m - 1.455).abs() < 2e-3);
        assert!((track.stiffness_n_per_m / 3.55e7 - 1.0).abs() < 3e-3);
        assert!((track.mass_kg / 605.0 - 1.0).abs() < 3e-3);
        assert!((track.damping_n_s_per_m / 1.72e5 - 1.0).abs() < 3e-3);
    }

    #[test]
    fn single_beam_integral_matches_hetenyi() {
        // One beam EI on k: y(0)/F = β/(2k) (Hetényi), the integrator the two-layer check uses.
        let (k, ei) = (25.8e6, 1.44e6);
        let exact = beta(k, ei) / (2.0 * k);
        let numeric = point_compliance(beta(k, ei), |s| 1.0 / (ei * s.powi(4) + k));
        assert!((numeric / exact - 1.0).abs() < 1e-6, "{numeric} vs {exact}");
    }

    #[test]
    fn lumped_static_stiffness_matches_the_two_layer_beam() {
        // The series pair (track layer 2k_b/β_l, head 2k_w/β_h) against the full two-layer
        // static solution. The web spreads the load before it reaches the track beam, so the
        // track deflects less than under a point load: the series pair is a lower bound on the
        // stiffness. With Hunt's values it is 8 % below (18.8 against 20.4 MN/m).
        let data = LateralTrackData {
            head_stiffness_n_per_m: None,
            ..LateralTrackData::default()
        };
        let lumped = LateralTrack::new(data.clone(), 0.7, 0.0);
        let exact = 1.0 / two_layer_static_compliance_m_per_n(&data);
        let series = lumped.static_head_stiffness_n_per_m();
        assert!(
            series < exact && exact / series - 1.0 < 0.1,
            "series {series:e} N/m, two-layer {exact:e} N/m"
        );
        // The derived head stiffness is close to Hunt's measured 43 MN/m.
        let head = head_stiffness_n_per_m(&data);
        assert!((head / 43e6 - 1.0).abs() < 0.1, "{head:e}");
    }

    #[test]
    fn bad_values_are_named() {
        let data = LateralTrackData {
            ballast_stiffness_n_per_m2: -1.0,
            ..LateralTrackData::default()
        };
        let message = data.validate("track file t.toml").unwrap_err().to_string();
        assert!(message.contains("ballast_stiffness_n_per_m2"), "{message}");
    }
}
