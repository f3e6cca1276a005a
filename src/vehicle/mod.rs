//! Vehicles for the vertical dynamics: parameter sets read from TOML (`data/vehicles/*.toml`,
//! embedded in the binary, or a user's file), validated on load, and assembled into the
//! per-rail model the solvers integrate (Hunt 1986 §3.1-3.5), plus modal analysis ([`modes`]).
//!
//! Owns: vehicle data, the half-vehicle-per-rail assembly, the suspension element data and the
//! linearised modal analysis. May depend on `track` (modal analysis on a lumped track) and
//! `error`; knows nothing of solvers, settlement or printing.

pub mod lateral;
pub mod model;
pub mod modes;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

pub use model::{Dof, DofKind, Friction, RailModel, Suspension, Viscous, Wheel};

/// Standard gravity (m/s²); a source's "t" of load is 9.81 kN (docs/README.md).
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Vehicle files shipped with trackdet, embedded so names work from any directory.
const BUILTIN: &[(&str, &str)] = &[
    (
        "hunt-freight-25t",
        include_str!("../../data/vehicles/hunt-freight-25t.toml"),
    ),
    (
        "hunt-freight-25t-worn",
        include_str!("../../data/vehicles/hunt-freight-25t-worn.toml"),
    ),
    (
        "hunt-freight-25t-viscous",
        include_str!("../../data/vehicles/hunt-freight-25t-viscous.toml"),
    ),
    (
        "unsprung-mass-25t",
        include_str!("../../data/vehicles/unsprung-mass-25t.toml"),
    ),
    (
        "hs-locomotive-17t",
        include_str!("../../data/vehicles/hs-locomotive-17t.toml"),
    ),
    (
        "passenger-coach-8.5t",
        include_str!("../../data/vehicles/passenger-coach-8.5t.toml"),
    ),
    (
        "xiao-hsr",
        include_str!("../../data/vehicles/xiao-hsr.toml"),
    ),
    (
        "xiao-hsr-conventional",
        include_str!("../../data/vehicles/xiao-hsr-conventional.toml"),
    ),
    (
        "hunt-wagon-a",
        include_str!("../../data/vehicles/hunt-wagon-a.toml"),
    ),
    (
        "hunt-wagon-b",
        include_str!("../../data/vehicles/hunt-wagon-b.toml"),
    ),
];

/// Names of the built-in vehicles.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(name, _)| *name).collect()
}

/// The vehicle layouts of Hunt §3.1 and §3.5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Hunt's 10-DOF bogie vehicle: body bounce/pitch, two bogie frames bounce/pitch, four
    /// wheelsets (§3.1, Fig 3.1).
    Bogie,
    /// Two-axle vehicle: body bounce/pitch on two primary suspensions at +-a (§3.5).
    TwoAxle,
    /// Wheelsets alone, each pressed down by a constant share of the axle load (§3.5).
    Wheelsets,
}

/// One suspension stage as written in a vehicle file. Values per wheelset (primary) or per
/// bogie (secondary), both rails together.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SuspensionData {
    /// Linear spring (N/m).
    pub stiffness_n_per_m: f64,
    /// Viscous damper (N s/m); 0 for none.
    #[serde(default)]
    pub damping_n_s_per_m: f64,
    /// Stiffness in series with the viscous damper (N/m); 0 means a rigid connection.
    #[serde(default)]
    pub damper_series_stiffness_n_per_m: f64,
    /// Coulomb friction limit of the friction damper (N); 0 for none.
    #[serde(default)]
    pub friction_force_n: f64,
    /// Stiffness in series with the friction slider (N/m); required with friction.
    #[serde(default)]
    pub friction_series_stiffness_n_per_m: f64,
}

/// A vehicle as read from its file: whole-vehicle masses and inertias.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Stable name (built-in vehicles are loaded by it).
    pub name: String,
    /// One line on what the vehicle is.
    #[serde(default)]
    pub description: String,
    /// Where the numbers come from.
    pub source: String,
    /// Confidence markers of the values (H/M/L with reasons).
    pub confidence: String,
    /// Its layout: bogie vehicle, two-axle vehicle or wheelset only.
    pub kind: Kind,
    /// Car body mass (kg), bogie and two-axle kinds.
    pub body_mass_kg: Option<f64>,
    /// Car body pitch inertia (kg m²).
    pub body_pitch_inertia_kg_m2: Option<f64>,
    /// Mass of one bogie frame (kg), bogie kind.
    pub bogie_mass_kg: Option<f64>,
    /// Pitch inertia of one bogie frame (kg m²).
    pub bogie_pitch_inertia_kg_m2: Option<f64>,
    /// Mass of one whole wheelset (kg).
    pub wheelset_mass_kg: f64,
    /// Half the axle spacing in a bogie, or in a two-axle vehicle (m).
    pub semi_axle_spacing_m: Option<f64>,
    /// Half the bogie-centre spacing (m), bogie kind.
    pub semi_bogie_spacing_m: Option<f64>,
    /// Static axle load (kg) of the wheelset-only kind, including the wheelset.
    pub axle_load_kg: Option<f64>,
    /// Axle positions behind the front axle (m), wheelset-only kind.
    pub axle_positions_m: Option<Vec<f64>>,
    /// Hertz constant G in P = (delta/G)^1.5 (m N^-2/3), per wheel.
    pub hertz_coefficient_m_per_n_2_3: f64,
    /// Primary suspension, per wheelset.
    pub primary: Option<SuspensionData>,
    /// Secondary suspension, per bogie.
    pub secondary: Option<SuspensionData>,
    /// Lateral parameters (two-axle vehicles only), for `pass --lateral` and lateral
    /// deterioration.
    pub lateral: Option<lateral::LateralData>,
    /// Load-time remarks (e.g. a Hertz constant outside the usual range); the CLI prints them.
    #[serde(skip)]
    pub warnings: Vec<String>,
}

impl Vehicle {
    /// Loads a built-in vehicle by name, or a vehicle file when `name_or_path` names an existing
    /// file (or ends in `.toml`).
    pub fn load(name_or_path: &str) -> Result<Vehicle> {
        if let Some((_, text)) = BUILTIN.iter().find(|(name, _)| *name == name_or_path) {
            return Vehicle::from_toml(text, &format!("built-in vehicle '{name_or_path}'"));
        }
        let path = Path::new(name_or_path);
        if path.exists() || name_or_path.ends_with(".toml") {
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            return Vehicle::from_toml(&text, &format!("vehicle file {}", path.display()));
        }
        Err(Error::input(format!(
            "unknown vehicle '{name_or_path}': not a file and not a built-in vehicle; built-in \
             vehicles: {}",
            builtin_names().join(", ")
        )))
    }

    /// Parses and validates a vehicle file's text; `context` names it in messages.
    pub fn from_toml(text: &str, context: &str) -> Result<Vehicle> {
        let mut vehicle: Vehicle =
            toml::from_str(text).map_err(|e| Error::input(format!("{context}: {e}")))?;
        vehicle.validate(context)?;
        Ok(vehicle)
    }

    fn validate(&mut self, context: &str) -> Result<()> {
        let check = Check { context };
        check.positive("wheelset_mass_kg", self.wheelset_mass_kg, "kg")?;
        let g = self.hertz_coefficient_m_per_n_2_3;
        check.range("hertz_coefficient_m_per_n_2_3", g, 1e-9, 1e-6, "m N^-2/3")?;
        if !(2e-8..=8e-8).contains(&g) {
            self.warnings.push(format!(
                "{context}: hertz_coefficient_m_per_n_2_3 = {g:e} is outside the usual \
                 2e-8 .. 8e-8 m N^-2/3 of steel wheels on steel rails"
            ));
        }
        if let Some(lateral) = &self.lateral {
            if self.kind != Kind::TwoAxle {
                return Err(Error::input(format!(
                    "{context}: a [lateral] table needs kind = \"two-axle\" (Hunt's lateral \
                     vehicle); the lateral solver has no bogie or wheelset-only model"
                )));
            }
            lateral.validate(context)?;
        }
        match self.kind {
            Kind::Bogie => {
                for (field, value) in [
                    ("body_mass_kg", self.body_mass_kg),
                    ("body_pitch_inertia_kg_m2", self.body_pitch_inertia_kg_m2),
                    ("bogie_mass_kg", self.bogie_mass_kg),
                    ("bogie_pitch_inertia_kg_m2", self.bogie_pitch_inertia_kg_m2),
                    ("semi_axle_spacing_m", self.semi_axle_spacing_m),
                    ("semi_bogie_spacing_m", self.semi_bogie_spacing_m),
                ] {
                    check.positive(field, check.required(field, value, "bogie")?, "")?;
                }
                if self.semi_bogie_spacing_m <= self.semi_axle_spacing_m {
                    return Err(Error::input(format!(
                        "{context}: semi_bogie_spacing_m must exceed semi_axle_spacing_m \
                         (the bogies would overlap)"
                    )));
                }
                check.suspension("primary", self.primary.as_ref(), "bogie")?;
                check.suspension("secondary", self.secondary.as_ref(), "bogie")?;
                check.absent("axle_load_kg", self.axle_load_kg.is_some(), "bogie")?;
                check.absent("axle_positions_m", self.axle_positions_m.is_some(), "bogie")?;
            }
            Kind::TwoAxle => {
                for (field, value) in [
                    ("body_mass_kg", self.body_mass_kg),
                    ("body_pitch_inertia_kg_m2", self.body_pitch_inertia_kg_m2),
                    ("semi_axle_spacing_m", self.semi_axle_spacing_m),
                ] {
                    check.positive(field, check.required(field, value, "two-axle")?, "")?;
                }
                check.suspension("primary", self.primary.as_ref(), "two-axle")?;
                for (field, present) in [
                    ("bogie_mass_kg", self.bogie_mass_kg.is_some()),
                    ("semi_bogie_spacing_m", self.semi_bogie_spacing_m.is_some()),
                    ("secondary", self.secondary.is_some()),
                    ("axle_load_kg", self.axle_load_kg.is_some()),
                    ("axle_positions_m", self.axle_positions_m.is_some()),
                ] {
                    check.absent(field, present, "two-axle")?;
                }
            }
            Kind::Wheelsets => {
                let load = check.required("axle_load_kg", self.axle_load_kg, "wheelsets")?;
                check.positive("axle_load_kg", load, "kg")?;
                if load < self.wheelset_mass_kg {
                    return Err(Error::input(format!(
                        "{context}: axle_load_kg = {load} is less than wheelset_mass_kg = {}; the \
                         axle load includes the wheelset",
                        self.wheelset_mass_kg
                    )));
                }
                let positions = self.axle_positions_m.as_deref().unwrap_or(&[]);
                if positions.is_empty() || positions.len() > 64 {
                    return Err(Error::input(format!(
                        "{context}: axle_positions_m must list 1 to 64 positions (m behind the \
                         front axle)"
                    )));
                }
                if positions[0] != 0.0
                    || positions.windows(2).any(|pair| pair[1] <= pair[0])
                    || positions.iter().any(|x| !x.is_finite())
                {
                    return Err(Error::input(format!(
                        "{context}: axle_positions_m must start at 0.0 (the front axle) and \
                         increase strictly, got {positions:?}"
                    )));
                }
                for (field, present) in [
                    ("body_mass_kg", self.body_mass_kg.is_some()),
                    ("bogie_mass_kg", self.bogie_mass_kg.is_some()),
                    ("primary", self.primary.is_some()),
                    ("secondary", self.secondary.is_some()),
                ] {
                    check.absent(field, present, "wheelsets")?;
                }
            }
        }
        Ok(())
    }

    /// The lateral data of a two-axle vehicle (Hunt's wagons: the only ones the lateral and
    /// curving models take); otherwise an error naming the vehicle and `what` needs it.
    pub fn two_axle_lateral(&self, what: &str) -> Result<&lateral::LateralData> {
        self.lateral
            .as_ref()
            .filter(|_| self.kind == Kind::TwoAxle)
            .ok_or_else(|| {
                Error::input(format!(
                    "vehicle '{}' has no [lateral] table: {what} a two-axle vehicle with lateral \
                     data (e.g. hunt-wagon-a, hunt-wagon-b)",
                    self.name
                ))
            })
    }

    /// Number of wheelsets.
    pub fn axles(&self) -> usize {
        match self.kind {
            Kind::Bogie => 4,
            Kind::TwoAxle => 2,
            Kind::Wheelsets => self.axle_positions_m.as_ref().map_or(0, Vec::len),
        }
    }

    /// Total mass (kg).
    pub fn total_mass_kg(&self) -> f64 {
        let wheelsets = self.axles() as f64 * self.wheelset_mass_kg;
        match self.kind {
            Kind::Bogie => {
                self.body_mass_kg.unwrap_or(0.0)
                    + 2.0 * self.bogie_mass_kg.unwrap_or(0.0)
                    + wheelsets
            }
            Kind::TwoAxle => self.body_mass_kg.unwrap_or(0.0) + wheelsets,
            Kind::Wheelsets => self.axles() as f64 * self.axle_load_kg.unwrap_or(0.0),
        }
    }

    /// The per-rail model the solvers integrate (see [`RailModel`]).
    pub fn rail_model(&self) -> RailModel {
        RailModel::new(self)
    }
}

/// Validation helpers that name the file, the field and the allowed range.
struct Check<'a> {
    context: &'a str,
}

impl Check<'_> {
    fn required(&self, field: &str, value: Option<f64>, kind: &str) -> Result<f64> {
        value.ok_or_else(|| {
            Error::input(format!(
                "{}: field '{field}' is required for kind = \"{kind}\"",
                self.context
            ))
        })
    }

    fn absent(&self, field: &str, present: bool, kind: &str) -> Result<()> {
        if present {
            return Err(Error::input(format!(
                "{}: field '{field}' does not apply to kind = \"{kind}\"; remove it",
                self.context
            )));
        }
        Ok(())
    }

    /// A positive quantity within the physical range of its unit (from the field's suffix):
    /// masses 1 kg to 1000 t, pitch inertias 1 to 1e9 kg m², lengths 0.1 to 50 m, stiffnesses
    /// 1e3 to 1e11 N/m. Outside them a vehicle has no meaningful modes or forces.
    fn positive(&self, field: &str, value: f64, unit: &str) -> Result<()> {
        let (low, high, unit) = if field.ends_with("_kg_m2") {
            (1.0, 1e9, "kg m²")
        } else if field.ends_with("_kg") {
            (1.0, 1e6, "kg")
        } else if field.ends_with("_n_per_m") {
            (1e3, 1e11, "N/m")
        } else if field.ends_with("_m") {
            (0.1, 50.0, "m")
        } else {
            (f64::MIN_POSITIVE, f64::MAX, unit)
        };
        self.range(field, value, low, high, unit)
    }

    /// A quantity that may be zero (absent element): dampings up to 1e9 N s/m, forces up to
    /// 1e7 N, series stiffnesses up to 1e12 N/m.
    fn non_negative(&self, field: &str, value: f64) -> Result<()> {
        let (high, unit) = if field.ends_with("_n_s_per_m") {
            (1e9, "N s/m")
        } else if field.ends_with("_n_per_m") {
            (1e12, "N/m")
        } else if field.ends_with("_n") {
            (1e7, "N")
        } else {
            (f64::MAX, "")
        };
        self.range(field, value, 0.0, high, unit)
    }

    fn range(&self, field: &str, value: f64, low: f64, high: f64, unit: &str) -> Result<()> {
        if !(value.is_finite() && (low..=high).contains(&value)) {
            return Err(Error::input(format!(
                "{}: field '{field}' = {value:e} is outside the allowed range {low:e} .. {high:e} \
                 {unit}",
                self.context
            )));
        }
        Ok(())
    }

    fn suspension(&self, stage: &str, data: Option<&SuspensionData>, kind: &str) -> Result<()> {
        let data = data.ok_or_else(|| {
            Error::input(format!(
                "{}: table [{stage}] is required for kind = \"{kind}\"",
                self.context
            ))
        })?;
        let field = |name: &str| format!("{stage}.{name}");
        self.positive(&field("stiffness_n_per_m"), data.stiffness_n_per_m, "N/m")?;
        self.non_negative(&field("damping_n_s_per_m"), data.damping_n_s_per_m)?;
        self.non_negative(
            &field("damper_series_stiffness_n_per_m"),
            data.damper_series_stiffness_n_per_m,
        )?;
        self.non_negative(&field("friction_force_n"), data.friction_force_n)?;
        self.non_negative(
            &field("friction_series_stiffness_n_per_m"),
            data.friction_series_stiffness_n_per_m,
        )?;
        if data.friction_force_n > 0.0 && data.friction_series_stiffness_n_per_m <= 0.0 {
            return Err(Error::input(format!(
                "{}: {stage}.friction_force_n > 0 needs {stage}.friction_series_stiffness_n_per_m \
                 > 0 N/m (the elastic-plastic friction element, Hunt §3.3)",
                self.context
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::modes::{FrictionState, damped_modes, natural_modes};
    use super::*;
    use crate::track::Track;

    #[test]
    fn every_builtin_vehicle_loads_and_carries_its_weight() {
        for name in builtin_names() {
            let vehicle = Vehicle::load(name).unwrap();
            let model = vehicle.rail_model();
            let loads = model.static_wheel_loads_n();
            let total: f64 = loads.iter().sum();
            // Half the vehicle weight on the modelled rail.
            let weight = 0.5 * vehicle.total_mass_kg() * GRAVITY_M_PER_S2;
            assert!(
                (total / weight - 1.0).abs() < 1e-9,
                "{name}: {total} vs {weight}"
            );
        }
        let wagon = Vehicle::load("hunt-freight-25t").unwrap().rail_model();
        for load in wagon.static_wheel_loads_n() {
            assert!((load - 25_000.0 * 9.81 / 2.0).abs() < 1e-6, "{load}");
        }
    }

    #[test]
    fn bad_vehicle_files_name_the_field() {
        let text = include_str!("../../data/vehicles/hunt-freight-25t.toml")
            .replace("stiffness_n_per_m = 4.82e6", "stiffness_n_per_m = -4.82e6");
        let error = Vehicle::from_toml(&text, "my.toml")
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("my.toml") && error.contains("primary.stiffness_n_per_m"),
            "{error}"
        );
        let text = include_str!("../../data/vehicles/hunt-freight-25t.toml")
            .replace("kind = \"bogie\"", "kind = \"tram\"");
        assert!(Vehicle::from_toml(&text, "my.toml").is_err());
        let error = Vehicle::load("no-such-vehicle").unwrap_err().to_string();
        assert!(error.contains("hunt-freight-25t"), "{error}");
    }

    /// Body-bounce damping ratio of the wagon with primary damping `c` on the lumped
    /// hunt-standard track (the lowest damped mode is body bounce).
    fn body_bounce_ratio(c: f64) -> f64 {
        let text = include_str!("../../data/vehicles/hunt-freight-25t-viscous.toml");
        let mut vehicle = Vehicle::from_toml(text, "viscous").unwrap();
        vehicle.primary.as_mut().unwrap().damping_n_s_per_m = c;
        let track = Track::load("hunt-standard").unwrap().lumped();
        damped_modes(&vehicle.rail_model(), &track, FrictionState::Sliding)[0].1
    }

    #[test]
    fn viscous_wagon_body_bounce_has_quarter_critical_damping() {
        let (mut low, mut high) = (1e4, 1e6);
        for _ in 0..60 {
            let middle = 0.5 * (low + high);
            if body_bounce_ratio(middle) < 0.25 {
                low = middle
            } else {
                high = middle
            }
        }
        let file = Vehicle::load("hunt-freight-25t-viscous").unwrap();
        let c = file.primary.unwrap().damping_n_s_per_m;
        eprintln!("calibrated c = {low}");
        assert!((c / low - 1.0).abs() < 0.01, "file {c} vs calibrated {low}");
        assert!((body_bounce_ratio(c) - 0.25).abs() < 0.003);
    }

    #[test]
    fn wheelset_modes_match_the_two_degree_of_freedom_closed_form() {
        // Each wheel of the unsprung vehicle is an independent 2-DOF system: half a wheelset on
        // the Hertz tangent spring on the lumped track mass and spring.
        let vehicle = Vehicle::load("unsprung-mass-25t").unwrap();
        let track = Track::load("hunt-standard").unwrap().lumped();
        let modes = natural_modes(&vehicle.rail_model(), &track, FrictionState::Locked);
        let m1 = 0.5 * 1776.0;
        let m2 = track.mass_kg;
        let load = 25_000.0 * 9.81 / 2.0;
        let k1 = 1.5 * f64::cbrt(load) / 2.95e-8;
        let k2 = track.stiffness_n_per_m;
        // det([k1 - m1 w², -k1], [-k1, k1 + k2 - m2 w²]) = 0, a quadratic in w².
        let a = m1 * m2;
        let b = -(m1 * (k1 + k2) + m2 * k1);
        let c = k1 * k2;
        let root = (b * b - 4.0 * a * c).sqrt();
        let low = ((-b - root) / (2.0 * a)).sqrt() / (2.0 * std::f64::consts::PI);
        let high = ((-b + root) / (2.0 * a)).sqrt() / (2.0 * std::f64::consts::PI);
        assert_eq!(modes.len(), 8);
        for mode in &modes[..4] {
            assert!(
                (mode.frequency_hz / low - 1.0).abs() < 1e-9,
                "{} vs {low}",
                mode.frequency_hz
            );
            assert_eq!(mode.name, "wheelset on track");
        }
        for mode in &modes[4..] {
            assert!((mode.frequency_hz / high - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn two_axle_body_modes_match_the_spring_closed_form() {
        // Two-axle vehicle per rail: bounce w² = 2k/M_b, pitch w² = 2k a²/I_b (the primary spring
        // in series with the much stiffer wheel-on-track support, so slightly lower).
        let text = r#"
            name = "test-two-axle"
            source = "test"
            confidence = "test"
            kind = "two-axle"
            body_mass_kg = 20000.0
            body_pitch_inertia_kg_m2 = 125000.0
            wheelset_mass_kg = 1500.0
            semi_axle_spacing_m = 2.0
            hertz_coefficient_m_per_n_2_3 = 2.95e-8
            [primary]
            stiffness_n_per_m = 2.0e6
        "#;
        let vehicle = Vehicle::from_toml(text, "test").unwrap();
        let track = Track::load("hunt-standard").unwrap().lumped();
        let modes = natural_modes(&vehicle.rail_model(), &track, FrictionState::Locked);
        let hz = |omega_squared: f64| omega_squared.sqrt() / (2.0 * std::f64::consts::PI);
        let pitch = hz(2.0 * 2.0e6 * 4.0 / 125_000.0);
        let bounce = hz(2.0 * 2.0e6 / 20_000.0);
        assert_eq!(modes[0].name, "body pitch");
        assert_eq!(modes[1].name, "body bounce");
        for (mode, expected) in modes.iter().zip([pitch, bounce]) {
            // The support is ~50x stiffer than the spring: within 1.5 %, and below.
            assert!(
                (mode.frequency_hz / expected - 1.0).abs() < 0.015,
                "{} vs {expected}",
                mode.frequency_hz
            );
            assert!(mode.frequency_hz < expected);
        }
    }
}
