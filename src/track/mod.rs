//! Vertical track parameter sets (`data/tracks/*.toml`, embedded in the binary, or a user's
//! file), validated on load, and what the solvers derive from them: the discrete rail-seat
//! layering of the beam model (Xiao/Zhai, `docs/track-models.md` §7), Hunt's
//! equivalent lumped one-DOF track (App. I, [`lumped`]) and the static beam-on-elastic-foundation
//! influence line used to spread a track force to sleepers (Hetényi, [`influence`]), and the
//! lateral track with its lumped equivalent ([`lateral`], whole-track values).
//!
//! Vertical values are per rail. Owns track data and closed-form track mechanics; depends only on
//! `error`. Knows nothing of vehicles, solvers or settlement; never prints.

pub mod curves;
pub mod influence;
pub mod lateral;
pub mod lumped;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

pub use influence::InfluenceLine;
pub use lumped::LumpedTrack;

const BUILTIN: &[(&str, &str)] = &[
    (
        "hunt-standard",
        include_str!("../../data/tracks/hunt-standard.toml"),
    ),
    (
        "hunt-soft-pads",
        include_str!("../../data/tracks/hunt-soft-pads.toml"),
    ),
    (
        "hunt-no-pads",
        include_str!("../../data/tracks/hunt-no-pads.toml"),
    ),
    (
        "xiao-ballasted",
        include_str!("../../data/tracks/xiao-ballasted.toml"),
    ),
    (
        "hunt-bridge-deck",
        include_str!("../../data/tracks/hunt-bridge-deck.toml"),
    ),
];

/// Names of the built-in tracks.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(name, _)| *name).collect()
}

/// In the beam model a rigid pad ("no pads") is a pad this many times stiffer than the ballast
/// per rail seat (docs/track-models.md §7, [M]).
pub const RIGID_PAD_STIFFNESS_FACTOR: f64 = 100.0;

/// The rail (one rail).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Rail {
    /// EI (N m²).
    pub bending_stiffness_n_m2: f64,
    /// Mass per metre m = rho A (kg/m).
    pub mass_kg_per_m: f64,
    /// Density rho (kg/m³), for the rotary inertia rho I.
    pub density_kg_per_m3: f64,
    /// Second moment of area I (m⁴).
    pub second_moment_m4: f64,
    /// Timoshenko shear coefficient kappa.
    pub shear_coefficient: f64,
    /// Shear modulus G (Pa).
    pub shear_modulus_pa: f64,
}

/// Sleepers: spacing and mass per rail (smeared per metre, or per rail seat).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sleepers {
    /// Sleeper spacing (m).
    pub spacing_m: f64,
    /// Sleeper mass per rail smeared per metre of track (kg/m); or
    pub mass_kg_per_m: Option<f64>,
    /// sleeper mass per rail seat (kg), half a sleeper.
    pub mass_kg_per_rail_seat: Option<f64>,
    /// Position of sleeper 0 (m); sleeper i is at offset + i spacing.
    #[serde(default)]
    pub offset_m: f64,
}

/// A spring-damper layer, smeared (per metre of rail) or per rail seat; exactly one basis.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    /// Smeared stiffness per metre of rail (N/m²).
    pub stiffness_n_per_m2: Option<f64>,
    /// Smeared damping per metre of rail (N s/m²).
    pub damping_n_s_per_m2: Option<f64>,
    /// Stiffness per rail seat (N/m).
    pub stiffness_n_per_m: Option<f64>,
    /// Damping per rail seat (N s/m).
    pub damping_n_s_per_m: Option<f64>,
    /// Pads only: rail tied rigidly to the sleeper.
    #[serde(default)]
    pub rigid: bool,
    /// Ballast only: Zhai ballast mass per rail seat (kg); 0 or absent for none.
    pub mass_kg: Option<f64>,
    /// Ballast only: shear coupling to the neighbouring ballast mass (N/m, N s/m).
    pub shear_stiffness_n_per_m: Option<f64>,
    /// Ballast only: damping of that shear coupling (N s/m).
    pub shear_damping_n_s_per_m: Option<f64>,
}

/// A track file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrackData {
    /// Stable name (built-in tracks are loaded by it).
    pub name: String,
    /// One line on what the track is.
    #[serde(default)]
    pub description: String,
    /// Where its values come from.
    pub source: String,
    /// Confidence markers of the values (H/M/L with reasons, docs/README.md).
    pub confidence: String,
    /// The rail (per rail).
    pub rail: Rail,
    /// Sleeper spacing and mass.
    pub sleepers: Sleepers,
    /// Rail pad (between rail and sleeper).
    pub pad: Layer,
    /// Ballast (between sleeper and ground or subgrade).
    pub ballast: Layer,
    /// Subgrade below a Zhai ballast mass; none = the ballast rests on rigid ground.
    pub subgrade: Option<Layer>,
    /// Lateral track (Hunt §2.8 values when absent).
    pub lateral: Option<lateral::LateralTrackData>,
}

/// Per-rail-seat values of the discrete support (docs/track-models.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seat {
    /// Pad stiffness per rail seat (N/m).
    pub pad_stiffness_n_per_m: f64,
    /// Pad damping per rail seat (N s/m).
    pub pad_damping_n_s_per_m: f64,
    /// Sleeper mass per rail seat (kg).
    pub sleeper_mass_kg: f64,
    /// Ballast stiffness per rail seat (N/m).
    pub ballast_stiffness_n_per_m: f64,
    /// Ballast damping per rail seat (N s/m).
    pub ballast_damping_n_s_per_m: f64,
    /// Zhai ballast mass (kg); 0 means the ballast spring goes straight to rigid ground.
    pub ballast_mass_kg: f64,
    /// Shear stiffness between neighbouring ballast masses (N/m).
    pub shear_stiffness_n_per_m: f64,
    /// Shear damping between neighbouring ballast masses (N s/m).
    pub shear_damping_n_s_per_m: f64,
    /// Subgrade stiffness under a ballast mass (N/m).
    pub subgrade_stiffness_n_per_m: f64,
    /// Subgrade damping under a ballast mass (N s/m).
    pub subgrade_damping_n_s_per_m: f64,
}

/// A validated track: the file's data plus the derived rail-seat values.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The file's values.
    pub data: TrackData,
    /// The rail-seat values derived from them.
    pub seat: Seat,
    /// True when the pad is a rigid tie (lumped model uses the k_p -> infinity limit).
    pub rigid_pad: bool,
}

impl Track {
    /// Loads a built-in track by name, or a track file.
    pub fn load(name_or_path: &str) -> Result<Track> {
        if let Some((_, text)) = BUILTIN.iter().find(|(name, _)| *name == name_or_path) {
            return Track::from_toml(text, &format!("built-in track '{name_or_path}'"));
        }
        let path = Path::new(name_or_path);
        if path.exists() || name_or_path.ends_with(".toml") {
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            return Track::from_toml(&text, &format!("track file {}", path.display()));
        }
        Err(Error::input(format!(
            "unknown track '{name_or_path}': not a file and not a built-in track; built-in \
             tracks: {}",
            builtin_names().join(", ")
        )))
    }

    /// Parses and validates a track file's text.
    pub fn from_toml(text: &str, context: &str) -> Result<Track> {
        let data: TrackData =
            toml::from_str(text).map_err(|e| Error::input(format!("{context}: {e}")))?;
        Track::from_data(data, context)
    }

    /// Validates the data and derives the rail-seat values.
    pub fn from_data(data: TrackData, context: &str) -> Result<Track> {
        let positive = |field: &str, value: f64| -> Result<()> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(Error::input(format!(
                    "{context}: field '{field}' = {value} must be a finite number > 0"
                )))
            }
        };
        let rail = &data.rail;
        positive("rail.bending_stiffness_n_m2", rail.bending_stiffness_n_m2)?;
        positive("rail.mass_kg_per_m", rail.mass_kg_per_m)?;
        positive("rail.density_kg_per_m3", rail.density_kg_per_m3)?;
        positive("rail.second_moment_m4", rail.second_moment_m4)?;
        positive("rail.shear_modulus_pa", rail.shear_modulus_pa)?;
        if !(rail.shear_coefficient > 0.0 && rail.shear_coefficient <= 1.0) {
            return Err(Error::input(format!(
                "{context}: field 'rail.shear_coefficient' = {} must be in (0, 1]",
                rail.shear_coefficient
            )));
        }
        let spacing = data.sleepers.spacing_m;
        if !(spacing.is_finite() && (0.2..=2.0).contains(&spacing)) {
            return Err(Error::input(format!(
                "{context}: field 'sleepers.spacing_m' = {spacing} must be in 0.2 .. 2.0 m"
            )));
        }
        if !data.sleepers.offset_m.is_finite() {
            return Err(Error::input(format!(
                "{context}: field 'sleepers.offset_m' must be finite"
            )));
        }
        let sleeper_mass = per_seat(
            context,
            "sleepers.mass_kg_per_m",
            data.sleepers.mass_kg_per_m,
            "sleepers.mass_kg_per_rail_seat",
            data.sleepers.mass_kg_per_rail_seat,
            spacing,
            true,
        )?;
        positive("sleepers mass", sleeper_mass)?;
        let ballast = &data.ballast;
        let ballast_stiffness = per_seat(
            context,
            "ballast.stiffness_n_per_m2",
            ballast.stiffness_n_per_m2,
            "ballast.stiffness_n_per_m",
            ballast.stiffness_n_per_m,
            spacing,
            true,
        )?;
        positive("ballast stiffness", ballast_stiffness)?;
        let ballast_damping = per_seat(
            context,
            "ballast.damping_n_s_per_m2",
            ballast.damping_n_s_per_m2,
            "ballast.damping_n_s_per_m",
            ballast.damping_n_s_per_m,
            spacing,
            false,
        )?;
        let rigid_pad = data.pad.rigid;
        let (pad_stiffness, pad_damping) = if rigid_pad {
            if data.pad.stiffness_n_per_m2.is_some() || data.pad.stiffness_n_per_m.is_some() {
                return Err(Error::input(format!(
                    "{context}: pad.rigid = true excludes a pad stiffness"
                )));
            }
            (RIGID_PAD_STIFFNESS_FACTOR * ballast_stiffness, 0.0)
        } else {
            let k = per_seat(
                context,
                "pad.stiffness_n_per_m2",
                data.pad.stiffness_n_per_m2,
                "pad.stiffness_n_per_m",
                data.pad.stiffness_n_per_m,
                spacing,
                true,
            )?;
            positive("pad stiffness", k)?;
            let c = per_seat(
                context,
                "pad.damping_n_s_per_m2",
                data.pad.damping_n_s_per_m2,
                "pad.damping_n_s_per_m",
                data.pad.damping_n_s_per_m,
                spacing,
                false,
            )?;
            (k, c)
        };
        let ballast_mass = ballast.mass_kg.unwrap_or(0.0);
        let non_negative = |field: &str, value: f64| -> Result<f64> {
            if value.is_finite() && value >= 0.0 {
                Ok(value)
            } else {
                Err(Error::input(format!(
                    "{context}: field '{field}' = {value} must be a finite number >= 0"
                )))
            }
        };
        non_negative("ballast.mass_kg", ballast_mass)?;
        let shear_stiffness = non_negative(
            "ballast.shear_stiffness_n_per_m",
            ballast.shear_stiffness_n_per_m.unwrap_or(0.0),
        )?;
        let shear_damping = non_negative(
            "ballast.shear_damping_n_s_per_m",
            ballast.shear_damping_n_s_per_m.unwrap_or(0.0),
        )?;
        non_negative("pad damping", pad_damping)?;
        non_negative("ballast damping", ballast_damping)?;
        let (subgrade_stiffness, subgrade_damping) = match (&data.subgrade, ballast_mass > 0.0) {
            (Some(layer), true) => {
                let k = layer.stiffness_n_per_m.ok_or_else(|| Error::input(format!("{context}: subgrade.stiffness_n_per_m (per rail seat) is required with a ballast mass")))?;
                positive("subgrade.stiffness_n_per_m", k)?;
                (
                    k,
                    non_negative(
                        "subgrade.damping_n_s_per_m",
                        layer.damping_n_s_per_m.unwrap_or(0.0),
                    )?,
                )
            }
            (None, true) => {
                return Err(Error::input(format!(
                    "{context}: ballast.mass_kg > 0 needs a [subgrade] table (stiffness_n_per_m, damping_n_s_per_m per rail seat)"
                )));
            }
            (Some(_), false) => {
                return Err(Error::input(format!(
                    "{context}: [subgrade] applies only with ballast.mass_kg > 0"
                )));
            }
            (None, false) => (0.0, 0.0),
        };
        if ballast_mass == 0.0 && (shear_stiffness > 0.0 || shear_damping > 0.0) {
            return Err(Error::input(format!(
                "{context}: ballast shear coupling needs ballast.mass_kg > 0"
            )));
        }
        let seat = Seat {
            pad_stiffness_n_per_m: pad_stiffness,
            pad_damping_n_s_per_m: pad_damping,
            sleeper_mass_kg: sleeper_mass,
            ballast_stiffness_n_per_m: ballast_stiffness,
            ballast_damping_n_s_per_m: ballast_damping,
            ballast_mass_kg: ballast_mass,
            shear_stiffness_n_per_m: shear_stiffness,
            shear_damping_n_s_per_m: shear_damping,
            subgrade_stiffness_n_per_m: subgrade_stiffness,
            subgrade_damping_n_s_per_m: subgrade_damping,
        };
        if let Some(lateral) = &data.lateral {
            lateral.validate(context)?;
        }
        Ok(Track {
            data,
            seat,
            rigid_pad,
        })
    }

    /// The track's name.
    pub fn name(&self) -> &str {
        &self.data.name
    }

    /// Sleeper spacing (m).
    pub fn spacing_m(&self) -> f64 {
        self.data.sleepers.spacing_m
    }

    /// Position of sleeper 0 (m).
    pub fn sleeper_offset_m(&self) -> f64 {
        self.data.sleepers.offset_m
    }

    /// The lumped lateral track (Hunt §2.8 values unless the file has a `[lateral]` table).
    pub fn lateral(&self) -> lateral::LateralTrack {
        lateral::LateralTrack::new(
            self.data.lateral.clone().unwrap_or_default(),
            self.spacing_m(),
            self.sleeper_offset_m(),
        )
    }

    /// Hunt's equivalent lumped track under one wheel (App. I), per rail.
    pub fn lumped(&self) -> LumpedTrack {
        LumpedTrack::from_track(self)
    }

    /// The equivalent single-layer foundation for the static influence line: pad, ballast and
    /// subgrade in series, per metre (docs/track-models.md §5, [M]: k_e = k_f k_p/(k_f + k_p)).
    pub fn series_foundation_n_per_m2(&self) -> f64 {
        let seat = &self.seat;
        let mut compliance = 1.0 / seat.ballast_stiffness_n_per_m;
        if !self.rigid_pad {
            compliance += 1.0 / seat.pad_stiffness_n_per_m;
        }
        if seat.ballast_mass_kg > 0.0 {
            compliance += 1.0 / seat.subgrade_stiffness_n_per_m;
        }
        1.0 / (compliance * self.spacing_m())
    }
}

/// A value given per metre (times the spacing) or per rail seat; exactly one when `required`.
fn per_seat(
    context: &str,
    per_metre_field: &str,
    per_metre: Option<f64>,
    per_seat_field: &str,
    per_seat: Option<f64>,
    spacing_m: f64,
    required: bool,
) -> Result<f64> {
    match (per_metre, per_seat) {
        (Some(_), Some(_)) => Err(Error::input(format!(
            "{context}: give either '{per_metre_field}' or '{per_seat_field}', not both"
        ))),
        (Some(value), None) => Ok(value * spacing_m),
        (None, Some(value)) => Ok(value),
        (None, None) if required => Err(Error::input(format!(
            "{context}: '{per_metre_field}' (per metre of rail) or '{per_seat_field}' (per rail \
             seat) is required"
        ))),
        (None, None) => Ok(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lumped_tracks_follow_hunt_appendix_one() {
        // Two-layer closed forms (App. I.2) written independently of the series-layer code.
        let (kp, cp, kf, cf, mr, ms, ei): (f64, f64, f64, f64, f64, f64, f64) =
            (300e6, 40e3, 70e6, 0.15e6, 56.0, 250.0, 4.87e6);
        let ke = kf * kp / (kf + kp);
        let ce = (cp * kf * kf + cf * kp * kp) / (kf + kp).powi(2);
        let me = mr + ms * kp * kp / (kf + kp).powi(2);
        let beta = (ke / (4.0 * ei)).powf(0.25);
        let lumped = Track::load("hunt-standard").unwrap().lumped();
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-9;
        assert!(close(lumped.stiffness_n_per_m, 2.0 * ke / beta));
        assert!(close(lumped.mass_kg, 1.5 * me / beta));
        assert!(close(lumped.damping_n_s_per_m, 1.5 * ce / beta));
        // docs/track-models.md §6's derived table (8.69e7 N/m, 253 kg, 1.149e5 N s/m), 3 figures.
        assert!((lumped.stiffness_n_per_m / 8.69e7 - 1.0).abs() < 2e-3);
        assert!((lumped.mass_kg / 253.0 - 1.0).abs() < 3e-3);
        // No pads: the single layer m = 306 kg/m, k = 70e6 N/m² (eqs I.4-I.6).
        let single = Track::load("hunt-no-pads").unwrap().lumped();
        let beta = (70e6f64 / (4.0 * ei)).powf(0.25);
        assert!((beta - 1.377).abs() < 1e-3);
        assert!(close(single.stiffness_n_per_m, 2.0 * 70e6 / beta));
        assert!(close(single.mass_kg, 1.5 * 306.0 / beta));
        // The static stiffness 2k/β is exactly Hetényi's P / w(0) = 2k/β (docs/track-models.md §5).
        for name in builtin_names() {
            let track = Track::load(name).unwrap();
            assert!(track.lumped().stiffness_n_per_m > 1e7, "{name}");
        }
    }

    #[test]
    fn influence_weights_sum_to_one_and_peak_near_beta_l_over_two() {
        let track = Track::load("hunt-standard").unwrap();
        let k = track.series_foundation_n_per_m2();
        let line = InfluenceLine::hetenyi(k, 4.87e6, 0.7, 0.0);
        let beta = (k / (4.0 * 4.87e6)).powf(0.25);
        for x in [0.0, 0.1, 0.35, 0.69, 10.0] {
            let mut sum = 0.0;
            let mut under = 0.0;
            line.for_each(x, |index, weight| {
                sum += weight;
                if (index as f64 * 0.7 - x).abs() < 1e-9 {
                    under = weight;
                }
            });
            assert!((sum - 1.0).abs() < 1e-12, "{sum}");
            if x == 0.0 || x == 10.5 {
                // Continuous Hetényi ordinate β l / 2 under the load, within the discreteness.
                assert!((under / (beta * 0.7 / 2.0) - 1.0).abs() < 0.03, "{under}");
            }
        }
    }

    #[test]
    fn bad_track_files_name_the_field() {
        let text = include_str!("../../data/tracks/hunt-standard.toml")
            .replace("spacing_m = 0.7", "spacing_m = 7.0");
        let error = Track::from_toml(&text, "t.toml").unwrap_err().to_string();
        assert!(
            error.contains("sleepers.spacing_m") && error.contains("t.toml"),
            "{error}"
        );
        let text = include_str!("../../data/tracks/hunt-standard.toml").replace(
            "stiffness_n_per_m2 = 300e6",
            "stiffness_n_per_m2 = 300e6\nstiffness_n_per_m = 2e8",
        );
        assert!(
            Track::from_toml(&text, "t.toml")
                .unwrap_err()
                .to_string()
                .contains("not both")
        );
    }
}
