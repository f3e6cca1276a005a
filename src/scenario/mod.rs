//! Scenarios: the TOML schema of a forecast (route, irregularity, defects, ballast, settlement
//! law, cycle definition, horizon, realisations, seed and traffic policies), validation with
//! messages naming the file, the key path and the allowed range, the embedded examples and the
//! scenario hash.
//!
//! Unknown keys are errors (serde `deny_unknown_fields`). Depends on `psd`, `profile`,
//! `settlement` and `maintenance` for their parameter types. The one file it reads is a route's
//! segment table (`segments`), inlined when the scenario is loaded; PSD files, vehicles and
//! tracks are resolved by the engine.

mod calibration;
pub mod segments;

pub use calibration::{Calibration, Posterior};
pub use segments::{KmDirection, Segment, SegmentSpec};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::deterioration::ForceUpdates;
use crate::error::{Error, Result};
use crate::maintenance::{Costs, Policy as MaintenancePolicy};
use crate::profile::DefectSpec;
use crate::profile::quality::Limits;
use crate::psd::Band;
use crate::settlement::Law;
use crate::solver::{Integrator, SolverKind};

/// The embedded examples: (name, TOML text). The first is the default of `trackdet run`.
pub const EXAMPLES: &[(&str, &str)] = &[
    ("default", include_str!("../../scenarios/default.toml")),
    (
        "high-speed",
        include_str!("../../scenarios/high-speed.toml"),
    ),
    (
        "heavy-haul",
        include_str!("../../scenarios/heavy-haul.toml"),
    ),
    (
        "weld-quality",
        include_str!("../../scenarios/weld-quality.toml"),
    ),
    (
        "lateral-kinks",
        include_str!("../../scenarios/lateral-kinks.toml"),
    ),
    (
        "segments-transition",
        include_str!("../../scenarios/segments-transition.toml"),
    ),
    (
        "curved-route",
        include_str!("../../scenarios/curved-route.toml"),
    ),
];

/// A forecast scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (the default output directory is `out/NAME`).
    pub name: String,
    #[serde(default)]
    /// One line on what the scenario studies.
    pub description: String,
    /// Base seed of every random stream.
    pub seed: u64,
    /// Random realisations per policy.
    pub realisations: u64,
    /// Forecast horizon (years).
    pub horizon_years: f64,
    /// When the geometry is updated.
    pub cycle: Cycle,
    /// The route.
    pub route: Route,
    /// The settlement law (`[settlement]`).
    pub settlement: Law,
    /// Evolve the alignment too (BR lateral law on the lateral solver); every vehicle needs
    /// lateral data (hunt-wagon-a, hunt-wagon-b).
    #[serde(default, skip_serializing_if = "is_false")]
    pub lateral: bool,
    #[serde(rename = "policy")]
    /// The policies compared (`[[policy]]`).
    pub policies: Vec<PolicySpec>,
    /// Unit costs of maintenance (all optional; absent = 0).
    #[serde(default, skip_serializing_if = "is_default_costs")]
    pub costs: Costs,
    /// How the scenario was fitted to a route's record (`trackdet calibrate`); a record, not
    /// read by the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

fn is_default_costs(costs: &Costs) -> bool {
    *costs == Costs::default()
}

/// The traffic increment after which the geometry is updated: a tonnage or a calendar period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cycle {
    /// Cycle length in million gross tonnes; or
    pub mgt: Option<f64>,
    /// cycle length in years.
    pub years: Option<f64>,
}

/// The route: length, sections, track model and its geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Route {
    /// Route length (m).
    pub length_m: f64,
    #[serde(default = "default_section_m")]
    /// Section length for quality indices and maintenance (m).
    pub section_m: f64,
    #[serde(default = "default_dx_m")]
    /// Profile sample spacing (m).
    pub dx_m: f64,
    /// Built-in track name or track file.
    pub track: String,
    #[serde(default = "default_solver", with = "solver_key")]
    /// Track model of the passes.
    pub solver: SolverKind,
    /// Time integrator of the passes; `reference` is today's scheme, kept to measure the fast
    /// path against (`trackdet run --integrator` overrides it). Not serialised at its default,
    /// so the hash of a scenario without the key is unchanged.
    #[serde(default, skip_serializing_if = "is_fast")]
    pub integrator: Integrator,
    /// How the forces follow work on the track: `local` (passes over the changed stretch),
    /// `local-passes` (as local, with a pass after every re-sizing of a tamped section too) or
    /// `full` (over the whole route, the reference; `trackdet run --force-updates` overrides
    /// it). Not serialised at its default, so the hash of a scenario without the key is
    /// unchanged.
    #[serde(default, skip_serializing_if = "is_local")]
    pub force_updates: ForceUpdates,
    /// Segment table (CSV or Parquet, relative to the scenario file): read into `segment` when
    /// the scenario is loaded, so the effective scenario carries the rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<String>,
    /// Measured initial geometry: a profile file as `analyse` reads it (`x_m`, `vertical_mm`,
    /// optional `lateral_mm`; CSV or Parquet, relative to the scenario file). Every realisation
    /// starts from it where it covers the route (`engine::measured`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_profile: Option<String>,
    /// SHA-256 of `initial_profile`'s file, written when the scenario is loaded, so the
    /// scenario's hash (and a resumed or merged run) follows the file's content; a given value
    /// must match the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_profile_sha256: Option<String>,
    /// Kilometre post at the route's 0 m (km): outputs carry `start_km`/`end_km` beside metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub km_post_start: Option<f64>,
    /// Whether the posts increase or decrease along the route's metres.
    #[serde(default, skip_serializing_if = "is_increasing")]
    pub km_post_direction: KmDirection,
    /// PSDs and band of the random profile.
    pub irregularity: Irregularity,
    #[serde(default)]
    /// Defects (`[[route.defects]]`), parsed by `Scenario::defect_specs`.
    pub defects: Vec<toml::Table>,
    #[serde(default)]
    /// Ballast variability, voids and the settlement multiplier.
    pub ballast: Ballast,
    /// Isolated-defect limits on |D1| for exceedance counts (columns appear when set).
    #[serde(default)]
    pub limits: DefectLimits,
    /// Route segments (`[[route.segment]]`, or the rows of `segments`); none = one segment
    /// equal to the route (not written, so older scenarios keep their text and hash).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segment: Vec<SegmentSpec>,
}

fn is_increasing(direction: &KmDirection) -> bool {
    *direction == KmDirection::Increasing
}

/// The shipped examples' segment tables (file name, CSV text), for the embedded examples.
pub const EXAMPLE_TABLES: &[(&str, &str)] = &[(
    "segments-transition.csv",
    include_str!("../../scenarios/segments-transition.csv"),
)];

/// Isolated-defect limits (mm, mean to peak of the D1 signal).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefectLimits {
    /// Alert limit (mm).
    pub alert_mm: Option<f64>,
    /// Intervention limit (mm).
    pub intervention_mm: Option<f64>,
}

impl DefectLimits {
    /// The limits in metres, as the quality indices take them (the one mm-to-m conversion).
    pub fn metres(self) -> Limits {
        Limits {
            alert_m: self.alert_mm.map(|mm| 1e-3 * mm),
            intervention_m: self.intervention_mm.map(|mm| 1e-3 * mm),
        }
    }
}

/// Default section length for the indices and maintenance (m): `route.section_m` and the
/// `--section-m` flags.
pub const DEFAULT_SECTION_M: f64 = 200.0;

/// Default sample spacing (m), Hunt's 0.1 m (docs/numerics.md §3): `route.dx_m` and `--dx-m`.
pub const DEFAULT_DX_M: f64 = 0.1;

/// Default correlation length of the ballast variability (m): `route.ballast.correlation_m`
/// and `--ballast-correlation-m`.
pub const DEFAULT_CORRELATION_M: f64 = 3.0;

/// Default depth of an initial void (mm): `route.ballast.void_depth_mm` and `--void-depth-mm`.
pub const DEFAULT_VOID_DEPTH_MM: f64 = 2.0;

/// The allowed range of each ballast value: one table, in `deterioration` (which checks its
/// settings with it), for the scenario keys and the flags that set the same values.
pub use crate::deterioration::ranges::{
    CORRELATION_RANGE, COV_RANGE, KeyRange, LATERAL_COV_RANGE, SETTLEMENT_SCALE_RANGE,
    VOID_DEPTH_RANGE, VOID_FRACTION_RANGE,
};

fn default_section_m() -> f64 {
    DEFAULT_SECTION_M
}

fn default_dx_m() -> f64 {
    DEFAULT_DX_M
}

fn default_solver() -> SolverKind {
    SolverKind::Lumped
}

/// The track models by name: `route.solver`, the `--solver` flags and the run fingerprint.
pub const SOLVERS: [SolverKind; 2] = [SolverKind::Lumped, SolverKind::Beam];

/// The name of a track model (`lumped`, `beam`).
pub const fn solver_name(kind: SolverKind) -> &'static str {
    match kind {
        SolverKind::Lumped => "lumped",
        SolverKind::Beam => "beam",
    }
}

/// `route.solver` as the library's `SolverKind`, written and read by its name.
mod solver_key {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serializer};

    use super::{SOLVERS, SolverKind, solver_name};

    const NAMES: [&str; 2] = [solver_name(SOLVERS[0]), solver_name(SOLVERS[1])];

    pub fn serialize<S: Serializer>(kind: &SolverKind, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(solver_name(*kind))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<SolverKind, D::Error> {
        let name = String::deserialize(deserializer)?;
        SOLVERS
            .into_iter()
            .find(|kind| solver_name(*kind) == name)
            .ok_or_else(|| D::Error::unknown_variant(&name, &NAMES))
    }
}

fn is_fast(integrator: &Integrator) -> bool {
    *integrator == Integrator::Fast
}

fn is_local(updates: &ForceUpdates) -> bool {
    *updates == ForceUpdates::Local
}

/// Random vertical irregularity of the route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Irregularity {
    /// Built-in PSD name, `none`, or a PSD file path (relative to the working directory).
    pub vertical_psd: String,
    /// Built-in PSD name or file for a random alignment (none: straight, plus lateral defects).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_psd: Option<String>,
    /// [shortest, longest] wavelength (m): exactly two values.
    #[serde(deserialize_with = "two_wavelengths")]
    pub band_m: [f64; 2],
}

/// `band_m` as exactly two numbers (a longer array is an error, not truncated).
fn two_wavelengths<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> std::result::Result<[f64; 2], D::Error> {
    let values = Vec::<f64>::deserialize(deserializer)?;
    <[f64; 2]>::try_from(values.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "band_m needs exactly two wavelengths [shortest, longest] in metres, got {}",
            values.len()
        ))
    })
}

/// At most this many geometry cycles over the horizon (each reruns every pass).
pub const MAX_CYCLES: f64 = 10_000.0;

/// At most this many profile samples along the route (length_m / dx_m).
pub const MAX_SAMPLES: f64 = 2e7;

/// With maintenance a section must hold 4 sleepers even as a last half section at the widest
/// allowed spacing (2 m): 16 m.
pub const MIN_MAINTAINED_SECTION_M: f64 = 16.0;

/// Per-sleeper ballast variability.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ballast {
    /// Multiplier on every settlement law's settlement for this route (1 = the law as
    /// published; allowed [`SETTLEMENT_SCALE_RANGE`]). Sections of one line differ by an order
    /// of magnitude in degradation rate: this is the route's own rate, fitted by
    /// `trackdet calibrate` to its recorded geometry.
    #[serde(
        default = "default_settlement_scale",
        skip_serializing_if = "is_unit_scale"
    )]
    pub settlement_scale: f64,
    #[serde(default)]
    /// Coefficient of variation of the per-sleeper settlement factor.
    pub variability_cov: f64,
    #[serde(default = "default_correlation")]
    /// Correlation length of that factor (m).
    pub correlation_m: f64,
    /// Share of sleepers with an initial void, and the void depth (mm).
    #[serde(default)]
    pub void_fraction: f64,
    #[serde(default = "default_void_depth")]
    /// Depth of each initial void (mm).
    pub void_depth_mm: f64,
    /// Coefficient of variation of the per-sleeper lateral resistance factor (lateral runs;
    /// default `LateralSettings::DEFAULT_COV`, 0.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_cov: Option<f64>,
}

fn default_settlement_scale() -> f64 {
    1.0
}

// Not written when 1: a scenario without the key keeps its text and its hash.
fn is_unit_scale(scale: &f64) -> bool {
    *scale == 1.0
}

fn is_false(value: &bool) -> bool {
    !*value
}

fn default_void_depth() -> f64 {
    DEFAULT_VOID_DEPTH_MM
}

impl Ballast {
    /// Checks each value against its `KeyRange`, naming `file` and the key path.
    pub fn validate(&self, file: &str) -> Result<()> {
        let values = [
            (SETTLEMENT_SCALE_RANGE, Some(self.settlement_scale)),
            (COV_RANGE, Some(self.variability_cov)),
            (LATERAL_COV_RANGE, self.lateral_cov),
            (CORRELATION_RANGE, Some(self.correlation_m)),
            (VOID_FRACTION_RANGE, Some(self.void_fraction)),
            (VOID_DEPTH_RANGE, Some(self.void_depth_mm)),
        ];
        for (range, value) in values {
            if let Some(value) = value {
                let path = format!("route.ballast.{}", range.key);
                check_range(file, &path, value, range.min, range.max, false)?;
            }
        }
        Ok(())
    }
}

impl Default for Ballast {
    fn default() -> Self {
        Ballast {
            settlement_scale: default_settlement_scale(),
            variability_cov: 0.0,
            correlation_m: default_correlation(),
            void_fraction: 0.0,
            void_depth_mm: default_void_depth(),
            lateral_cov: None,
        }
    }
}

fn default_correlation() -> f64 {
    DEFAULT_CORRELATION_M
}

/// A traffic policy: a mix of vehicles and a maintenance policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicySpec {
    /// Policy name.
    pub name: String,
    #[serde(default)]
    /// Maintenance policy; none = the track is left alone.
    pub maintenance: Option<MaintenancePolicy>,
    /// The vehicle mix.
    pub traffic: Vec<TrafficSpec>,
}

/// One vehicle type of a policy: its speed and its volume (vehicles or MGT per year).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficSpec {
    /// Built-in vehicle name or vehicle file.
    pub vehicle: String,
    /// Running speed (km/h).
    pub speed_kmh: f64,
    /// Vehicles per year; or
    pub per_year: Option<f64>,
    /// million gross tonnes per year.
    pub mgt_per_year: Option<f64>,
}

/// Where a scenario came from, for messages.
fn context_error(file: &str, path: &str, message: impl std::fmt::Display) -> Error {
    Error::input(format!("{file}: {path}: {message}"))
}

fn check_range(
    file: &str,
    path: &str,
    value: f64,
    min: f64,
    max: f64,
    open_min: bool,
) -> Result<()> {
    let below = if open_min { value <= min } else { value < min };
    if !value.is_finite() || below || value > max {
        let bracket = if open_min { "(" } else { "[" };
        return Err(context_error(
            file,
            path,
            format!("{value} is out of range; allowed {bracket}{min}, {max}]"),
        ));
    }
    Ok(())
}

/// Writes the SHA-256 of the route's `initial_profile` file into `initial_profile_sha256`
/// (checking a given one). A file that cannot be read is an error unless the hash is already
/// recorded (the effective scenario of a finished run, read away from its inputs).
fn record_initial_profile(route: &mut Route, file: &str) -> Result<()> {
    let Some(name) = &route.initial_profile else {
        return Ok(());
    };
    let path = std::path::Path::new(file)
        .parent()
        .unwrap_or(std::path::Path::new(""))
        .join(name);
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(_) if route.initial_profile_sha256.is_some() => return Ok(()),
        Err(e) => {
            return Err(Error::input(format!(
                "{file}: route.initial_profile: {}: {e}",
                path.display()
            )));
        }
    };
    let hash = crate::output::hex(&Sha256::digest(&bytes));
    match &route.initial_profile_sha256 {
        Some(given) if *given != hash => Err(Error::input(format!(
            "{file}: route.initial_profile_sha256: {given} does not match {} (SHA-256 {hash}):              the file changed since the scenario recorded it",
            path.display()
        ))),
        _ => {
            route.initial_profile_sha256 = Some(hash);
            Ok(())
        }
    }
}

impl Scenario {
    /// Parses and validates scenario TOML; `file` names its source in messages.
    pub fn from_toml(text: &str, file: &str) -> Result<Scenario> {
        Scenario::parse(text, file, None)
    }

    /// Parses, inlines the segment table (from `embedded` when it holds it) and validates.
    fn parse(text: &str, file: &str, embedded: Option<&[(&str, &str)]>) -> Result<Scenario> {
        let mut scenario: Scenario =
            toml::from_str(text).map_err(|e| Error::input(format!("{file}: {e}")))?;
        segments::inline_file(&mut scenario.route, file, embedded)?;
        record_initial_profile(&mut scenario.route, file)?;
        scenario.validate(file)?;
        Ok(scenario)
    }

    /// The route's segments with the route's values filled in (one when none are given).
    pub fn segments(&self) -> Vec<Segment> {
        segments::resolve(&self.route)
    }

    /// Sections of their own length per segment (`segments::section_pieces`; empty: the
    /// route's `section_m` from its start).
    pub fn section_pieces(&self) -> Vec<(f64, f64)> {
        segments::section_pieces(&self.route)
    }

    /// The sample ranges of the route's sections, as the deterioration loop cuts them.
    pub fn section_ranges(&self) -> Result<Vec<(usize, usize)>> {
        let route = &self.route;
        let samples = crate::profile::synthesis::sample_count(route.length_m, route.dx_m);
        crate::profile::quality::route_section_ranges(
            samples,
            route.dx_m,
            route.section_m,
            &self.section_pieces(),
        )
    }

    /// An embedded example by name.
    pub fn example(name: &str) -> Result<(Scenario, &'static str)> {
        let (_, text) = EXAMPLES.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            let names: Vec<&str> = EXAMPLES.iter().map(|(n, _)| *n).collect();
            Error::input(format!(
                "no shipped scenario '{name}'; shipped: {}",
                names.join(", ")
            ))
        })?;
        let file = format!("scenarios/{name}.toml");
        Ok((Scenario::parse(text, &file, Some(EXAMPLE_TABLES))?, text))
    }

    /// Checks every value, naming the key path and its allowed range.
    pub fn validate(&self, file: &str) -> Result<()> {
        // The name is a directory name (the default output is out/NAME): never a path.
        let name = self.name.as_str();
        if name.trim().is_empty() || name.contains(['/', '\\', '\0']) || matches!(name, "." | "..")
        {
            return Err(context_error(
                file,
                "name",
                format!(
                    "'{name}' is not allowed: give a non-empty name without slashes that is not \
                     . or .. (it names the output directory out/NAME)"
                ),
            ));
        }
        if self.realisations == 0 || self.realisations > 1_000_000 {
            return Err(context_error(
                file,
                "realisations",
                format!(
                    "{} is out of range; allowed 1 to 1000000",
                    self.realisations
                ),
            ));
        }
        check_range(file, "horizon_years", self.horizon_years, 0.0, 200.0, true)?;
        match (self.cycle.mgt, self.cycle.years) {
            (Some(mgt), None) => check_range(file, "cycle.mgt", mgt, 0.0, 1000.0, true)?,
            (None, Some(years)) => check_range(
                file,
                "cycle.years",
                years,
                self.horizon_years / MAX_CYCLES,
                self.horizon_years,
                false,
            )?,
            _ => {
                return Err(context_error(
                    file,
                    "cycle",
                    "give exactly one of mgt or years, e.g. cycle = { mgt = 1.0 }",
                ));
            }
        }
        let route = &self.route;
        check_range(file, "route.length_m", route.length_m, 10.0, 1e6, false)?;
        check_range(file, "route.dx_m", route.dx_m, 1e-3, 1.0, false)?;
        if route.length_m / route.dx_m > MAX_SAMPLES {
            return Err(context_error(
                file,
                "route.dx_m",
                format!(
                    "{} m gives {:.3e} samples over route.length_m = {} m; at most {MAX_SAMPLES:e} \
                     are allowed (use a coarser spacing)",
                    route.dx_m,
                    route.length_m / route.dx_m,
                    route.length_m
                ),
            ));
        }
        let maintained = self.policies.iter().any(|p| p.maintenance.is_some());
        let shortest_section = if maintained {
            MIN_MAINTAINED_SECTION_M.max(2.0 * route.dx_m)
        } else {
            2.0 * route.dx_m
        };
        check_range(
            file,
            "route.section_m",
            route.section_m,
            shortest_section,
            route.length_m,
            false,
        )?;
        if !route.segment.is_empty() {
            segments::validate(
                &route.segment,
                route,
                segments::Source::Inline(file),
                shortest_section,
            )?;
        }
        if let Some(row) = route
            .segment
            .iter()
            .position(|s| s.curve_radius_m.is_some())
            && !self.lateral
        {
            return Err(context_error(
                file,
                &format!("route.segment[{row}].curve_radius_m"),
                "curves act through the lateral channel: set lateral = true (every vehicle \
                 then needs lateral data, e.g. hunt-wagon-a, hunt-wagon-b)",
            ));
        }
        if let Some(km) = route.km_post_start {
            check_range(file, "route.km_post_start", km, -1e5, 1e5, false)?;
        }
        let [low, high] = route.irregularity.band_m;
        Band::new(low, high).map_err(|e| context_error(file, "route.irregularity.band_m", e))?;
        if low < 2.0 * route.dx_m {
            return Err(context_error(
                file,
                "route.irregularity.band_m",
                format!(
                    "the shortest wavelength {low} m must be at least twice route.dx_m ({} m) \
                     to be resolved",
                    2.0 * route.dx_m
                ),
            ));
        }
        route.ballast.validate(file)?;
        for (key, value) in [
            ("alert_mm", route.limits.alert_mm),
            ("intervention_mm", route.limits.intervention_mm),
        ] {
            if let Some(value) = value {
                check_range(
                    file,
                    &format!("route.limits.{key}"),
                    value,
                    0.0,
                    1000.0,
                    true,
                )?;
            }
        }
        for (i, spec) in self.defect_specs(file)?.iter().enumerate() {
            if spec.first_on_track(route.length_m).is_none() {
                return Err(context_error(
                    file,
                    &format!("route.defects[{i}]"),
                    format!(
                        "the defect lies outside the route (0 to route.length_m = {} m)",
                        route.length_m
                    ),
                ));
            }
        }
        self.settlement.validate(&format!("{file}: settlement"))?;
        self.costs.validate(&format!("{file}: costs"))?;
        if let Some(calibration) = &self.calibration {
            calibration.validate(file)?;
        }
        if matches!(self.settlement, Law::BrLateral(_)) {
            return Err(context_error(
                file,
                "settlement.law",
                "br-lateral is a lateral law (it needs lateral/vertical sleeper force ratios); \
                 the vertical settlement needs a vertical law such as shenton",
            ));
        }
        if self.policies.is_empty() {
            return Err(context_error(
                file,
                "policy",
                "at least one [[policy]] is needed",
            ));
        }
        for (i, policy) in self.policies.iter().enumerate() {
            let path = format!("policy[{i}]");
            if policy.name.trim().is_empty() {
                return Err(context_error(
                    file,
                    &format!("{path}.name"),
                    "must not be empty",
                ));
            }
            if self.policies[..i].iter().any(|p| p.name == policy.name) {
                return Err(context_error(
                    file,
                    &format!("{path}.name"),
                    format!("'{}' is used by two policies", policy.name),
                ));
            }
            if policy.traffic.is_empty() {
                return Err(context_error(
                    file,
                    &format!("{path}.traffic"),
                    "the policy has no traffic; give at least one { vehicle, speed_kmh, per_year }",
                ));
            }
            if let Some(maintenance) = &policy.maintenance {
                maintenance.validate(&format!("{file}: {path}.maintenance"))?;
            }
            for (j, traffic) in policy.traffic.iter().enumerate() {
                let path = format!("{path}.traffic[{j}]");
                check_range(
                    file,
                    &format!("{path}.speed_kmh"),
                    traffic.speed_kmh,
                    1.0,
                    540.0,
                    false,
                )?;
                match (traffic.per_year, traffic.mgt_per_year) {
                    (Some(n), None) => {
                        check_range(file, &format!("{path}.per_year"), n, 0.0, 1e8, false)?
                    }
                    (None, Some(m)) => {
                        check_range(file, &format!("{path}.mgt_per_year"), m, 0.0, 1e4, false)?
                    }
                    _ => {
                        return Err(context_error(
                            file,
                            &path,
                            "give exactly one of per_year (vehicles) or mgt_per_year",
                        ));
                    }
                }
            }
            // Tonnage cycles: their number follows from the policy's tonnage (vehicle counts
            // need the vehicles' masses; the engine bounds those).
            let mgt_per_year: Option<f64> = policy.traffic.iter().map(|t| t.mgt_per_year).sum();
            if let (Some(cycle_mgt), Some(mgt_per_year)) = (self.cycle.mgt, mgt_per_year) {
                let cycles = self.horizon_years * mgt_per_year / cycle_mgt;
                if cycles > MAX_CYCLES {
                    return Err(context_error(
                        file,
                        "cycle.mgt",
                        format!(
                            "{cycle_mgt} MGT gives {cycles:.3e} cycles over horizon_years = {} \
                             for policy '{}'; at most {MAX_CYCLES} are allowed",
                            self.horizon_years, policy.name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The route's defects as specs (same keys as the CLI's SHAPE:key=value form).
    pub fn defect_specs(&self, file: &str) -> Result<Vec<DefectSpec>> {
        self.route
            .defects
            .iter()
            .enumerate()
            .map(|(i, table)| {
                let path = format!("{file}: route.defects[{i}]");
                let shape = table
                    .get("shape")
                    .and_then(|v| v.as_str())
                    .ok_or_else(|| Error::input(format!("{path}: needs shape = \"...\"")))?;
                let pairs = table
                    .iter()
                    .filter(|(k, _)| k.as_str() != "shape")
                    .map(|(k, v)| {
                        let number = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                        number
                            .map(|n| (k.clone(), n))
                            .ok_or_else(|| Error::input(format!("{path}.{k}: must be a number")))
                    })
                    .collect::<Result<Vec<_>>>()?;
                DefectSpec::from_pairs(shape, &pairs, &path)
            })
            .collect()
    }

    /// Hash of the effective scenario (after overrides): SHA-256 of its canonical JSON form.
    pub fn hash(&self) -> String {
        let json = serde_json::to_string(self).expect("a scenario serialises");
        crate::output::hex(&Sha256::digest(json.as_bytes()))
    }

    /// The effective scenario as TOML (for the manifest).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_example_is_valid() {
        for (name, _) in EXAMPLES {
            let (scenario, _) = Scenario::example(name).unwrap();
            assert!(scenario.policies.len() >= 2 || *name != "default");
            assert_eq!(scenario.hash().len(), 64);
        }
    }

    /// Each scenario text is refused with a message naming the file and containing its needle.
    fn assert_refused(cases: &[(String, &str)]) {
        for (text, needle) in cases {
            let message = Scenario::from_toml(text, "s.toml").unwrap_err().to_string();
            assert!(
                message.contains(needle) && message.contains("s.toml"),
                "{needle}: {message}"
            );
        }
    }

    fn default_text() -> &'static str {
        EXAMPLES[0].1
    }

    #[test]
    fn bad_scenarios_name_the_key() {
        let cases = [
            (
                default_text().replace("realisations =", "colour = 3\nrealisations ="),
                "colour",
            ),
            (
                default_text().replacen("speed_kmh = 96", "speed_kmh = -96", 1),
                "speed_kmh",
            ),
            (
                default_text().replacen(
                    "vehicle = \"hunt-freight-25t\"",
                    "vehicle = \"hunt-freight-25t\"\nwheels = 3",
                    1,
                ),
                "wheels",
            ),
            (
                default_text().replacen("length_m = 1000", "length_m = -5", 1),
                "route.length_m",
            ),
            (
                default_text().replacen(
                    "variability_cov = 0.02",
                    "variability_cov = 0.02\nsettlement_scale = 0",
                    1,
                ),
                "route.ballast.settlement_scale: 0 is out of range; allowed [0.01, 100]",
            ),
            (
                Scenario::example("lateral-kinks").unwrap().1.replacen(
                    "lateral_cov = 0.2",
                    "lateral_cov = 3.0",
                    1,
                ),
                "route.ballast.lateral_cov",
            ),
        ];
        assert_refused(&cases);
    }

    #[test]
    fn bad_maintenance_and_cost_values_name_the_key_and_range() {
        let inspection = "inspection_interval_months = 6   # recording-car runs twice a year";
        let urgent = "urgent = { limit = \"en13848-5\", action = \"speed-restriction\", \
                      restricted_speed_kmh = 80, response_days = 7 }";
        assert!(default_text().contains(inspection) && default_text().contains(urgent));
        let cases = [
            (
                default_text().replacen(inspection, "inspection_interval_months = 0", 1),
                "policy[0].maintenance.inspection_interval_months = 0: must be in (0, 120]",
            ),
            (
                default_text().replacen(inspection, "delay_months = -1", 1),
                "policy[0].maintenance.delay_months = -1: must be in [0, 1200]",
            ),
            (
                default_text().replacen(inspection, "run_out_m = 500", 1),
                "policy[0].maintenance.run_out_m = 500: must be in [0, 200]",
            ),
            (
                default_text().replacen("response_days = 7", "response_days = 400", 1),
                "policy[0].maintenance.urgent.response_days = 400: must be in [0, 365]",
            ),
            (
                default_text().replacen("restricted_speed_kmh = 80", "restricted_speed_kmh = 0", 1),
                "urgent.restricted_speed_kmh = 0: must be in (0, 540]",
            ),
            (
                default_text().replacen("limit = \"en13848-5\"", "limit_mm = -2", 1),
                "urgent.limit_mm = -2: must be in (0, 100]",
            ),
            (
                default_text().replacen(
                    "limit = \"en13848-5\"",
                    "limit = \"en13848-5\", limit_mm = 20",
                    1,
                ),
                "urgent: give exactly one of limit",
            ),
            (
                default_text().replacen("discount_rate = 0.035", "discount_rate = 2", 1),
                "costs.discount_rate = 2: must be in [0, 1]",
            ),
            (
                default_text().replacen("tamping_per_km = 4000", "tamping_per_km = -1", 1),
                "costs.tamping_per_km = -1: must be in [0, 1e12]",
            ),
            (
                default_text().replacen("inspection_per_km = 50", "inspection_cost = 50", 1),
                "inspection_cost",
            ),
        ];
        assert_refused(&cases);
    }

    #[test]
    fn scenarios_without_the_maintenance_keys_keep_their_meaning() {
        // No inspection interval, urgent rule or costs: 6-month inspections, no urgent
        // action, every cost 0 with no unit cost given.
        let old: String = default_text()
            .lines()
            .filter(|l| !l.starts_with("inspection_interval_months") && !l.starts_with("urgent"))
            .take_while(|l| !l.starts_with("[costs]"))
            .collect::<Vec<_>>()
            .join("\n");
        let scenario = Scenario::from_toml(&old, "old.toml").unwrap();
        let maintenance = scenario.policies[0].maintenance.as_ref().unwrap();
        assert_eq!(maintenance.inspection_interval_months, 6.0);
        assert!(maintenance.urgent.is_none());
        assert!(scenario.costs.given().is_empty());
        let (shipped, _) = Scenario::example("default").unwrap();
        assert_eq!(shipped.costs.given().len(), 8);
    }

    #[test]
    fn a_unit_settlement_scale_keeps_the_text_and_the_hash() {
        let (old, _) = Scenario::example("default").unwrap();
        assert_eq!(old.route.ballast.settlement_scale, 1.0);
        assert!(!old.to_toml().contains("settlement_scale"));
        let mut scaled = old.clone();
        scaled.route.ballast.settlement_scale = 1.5;
        assert!(scaled.to_toml().contains("settlement_scale = 1.5"));
        assert_ne!(old.hash(), scaled.hash());
    }

    #[test]
    fn the_hash_changes_with_the_content() {
        let (a, _) = Scenario::example("default").unwrap();
        let mut b = a.clone();
        b.seed += 1;
        assert_ne!(a.hash(), b.hash());
        assert_eq!(a.hash(), a.clone().hash());
    }
}
