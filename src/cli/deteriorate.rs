//! `trackdet deteriorate`: the deterioration loop on one profile, with force feedback.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use super::values::{self, DefectArg, TrafficArg};
use crate::deterioration::{self, LateralSettings, Outcome, Traffic};
use crate::engine::{self, PolicyInputs};
use crate::error::{Error, Result};
use crate::maintenance::Policy;
use crate::output::{self, Column, Table};
use crate::profile::quality::Limits;
use crate::profile::{self, Amplitudes, Profile, ProfileSpec};
use crate::psd::Band;
use crate::scenario::{self, Ballast, DefectLimits};
use crate::settlement::Law;
use crate::solver::{Integrator, Options, Solver, SolverKind};
use crate::track::Track;

/// Options of `trackdet deteriorate`.
#[derive(Debug, Args)]
pub struct DeteriorateArgs {
    /// Measured or generated profile (.csv or .parquet: x_m, vertical_mm); or use --psd.
    #[arg(long, conflicts_with = "psd")]
    pub profile: Option<PathBuf>,
    /// Generate the initial profile from this PSD (built-in name, `none` or a PSD file).
    #[arg(long)]
    pub psd: Option<String>,
    /// Wavelength band MIN:MAX (m) of the generated profile.
    #[arg(long, value_name = "MIN:MAX", default_value = values::DEFAULT_BAND_M, value_parser = values::band)]
    pub band_m: Band,
    /// Length of the generated profile (m).
    #[arg(long, value_parser = super::limits::length_m, allow_negative_numbers = true)]
    pub length_m: Option<f64>,
    /// Sample spacing of the generated profile (m).
    #[arg(long, value_parser = super::limits::dx_m, default_value_t = scenario::DEFAULT_DX_M, allow_negative_numbers = true)]
    pub dx_m: f64,
    /// Random seed (profile, ballast variability, tamping scatter).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A discrete defect SHAPE:key=value,... added to the profile (repeatable).
    #[arg(long = "defect", value_name = "SPEC", value_parser = values::defect)]
    pub defects: Vec<DefectArg>,
    /// Track: a built-in name (hunt-standard, hunt-soft-pads, hunt-no-pads, xiao-ballasted, hunt-bridge-deck) or a file.
    #[arg(long)]
    pub track: String,
    /// Traffic VEHICLE@SPEED_KMH:COUNT (repeatable); COUNT is vehicles over the whole run,
    /// e.g. hunt-freight-25t@96:200000.
    #[arg(
        long = "traffic",
        value_name = "VEHICLE@SPEED_KMH:COUNT",
        required = true,
        value_parser = values::traffic
    )]
    pub traffic: Vec<TrafficArg>,
    /// Number of cycles the traffic is split into; the forces are recomputed every cycle.
    #[arg(long, value_parser = super::limits::cycles, default_value_t = 10)]
    pub cycles: usize,
    /// Settlement law: shenton (default parameters), another law name, or a TOML file with
    /// `law = "NAME"` and its parameters (laws without defaults need the file).
    #[arg(long, default_value = "shenton")]
    pub law: String,
    /// Track model of the passes.
    #[arg(long, value_enum, default_value = "lumped")]
    pub solver: SolverKind,
    /// Time integrator of the passes: `fast` (default) or `reference`, today's scheme kept to
    /// measure the fast path's accuracy and speed-up against.
    #[arg(long, value_enum, default_value = "fast")]
    pub integrator: Integrator,
    /// Compute forces once on the initial geometry for all cycles (Hunt's procedure).
    #[arg(long)]
    pub no_feedback: bool,
    /// Maintenance policy TOML (trigger, recovery, memory_fraction, ...); none by default.
    #[arg(long)]
    pub maintenance: Option<PathBuf>,
    /// Section length for the indices (m).
    #[arg(long, value_parser = super::limits::section_m, default_value_t = scenario::DEFAULT_SECTION_M, allow_negative_numbers = true)]
    pub section_m: f64,
    /// Coefficient of variation of the per-sleeper lognormal settlement factor.
    #[arg(long, value_parser = super::limits::cov, default_value_t = 0.0, allow_negative_numbers = true)]
    pub ballast_cov: f64,
    /// Correlation length of the ballast variability (m).
    #[arg(long, value_parser = super::limits::correlation_m, default_value_t = scenario::DEFAULT_CORRELATION_M, allow_negative_numbers = true)]
    pub ballast_correlation_m: f64,
    /// Share of sleepers (0-1) with an initial void (a support level lowered by --void-depth-mm).
    #[arg(long, value_parser = super::limits::void_fraction, default_value_t = 0.0, allow_negative_numbers = true)]
    pub void_fraction: f64,
    /// Depth of each initial void (mm).
    #[arg(long, value_parser = super::limits::void_depth_mm, default_value_t = scenario::DEFAULT_VOID_DEPTH_MM, allow_negative_numbers = true)]
    pub void_depth_mm: f64,
    /// Alert limit on |D1| (mm): excursions beyond it are counted per section and cycle.
    #[arg(long, value_parser = super::limits::limit_mm, allow_negative_numbers = true)]
    pub alert_mm: Option<f64>,
    /// Intervention limit on |D1| (mm): excursions beyond it are counted per section and cycle.
    #[arg(long, value_parser = super::limits::limit_mm, allow_negative_numbers = true)]
    pub intervention_mm: Option<f64>,
    /// Write the profile of every cycle to profiles.parquet (default: initial and final).
    #[arg(long)]
    pub keep_profiles: bool,
    /// Also write the Welch PSD of the initial and final profile to this file (.csv, .parquet
    /// or .xlsx; columns cycle, wavelength_m, cycles_per_m, density_m2_per_cycle_per_m).
    #[arg(long)]
    pub spectrum_out: Option<PathBuf>,
    /// Evolve the alignment too: every vehicle needs lateral data (e.g. hunt-wagon-a); the BR
    /// lateral law (Hunt eq. 5.3, default parameters) turns each sleeper's L/P into lateral
    /// shift. Adds sd_lateral_d1_mm, sd_lateral_d2_mm, max_abs_lateral_d1_mm,
    /// mean_lateral_shift_mm, max_lateral_shift_mm, sd_lateral_shift_mm, peak_lateral_force_kn and
    /// peak_lateral_ratio to cycles.parquet and lateral_mm to profiles.parquet. The law is
    /// fitted to about 300 load cycles: read it as a relative indicator over years of traffic.
    #[arg(long)]
    pub lateral: bool,
    /// Coefficient of variation of the per-sleeper lateral resistance factor (lognormal;
    /// Hunt's App. III stiffness fits spread by about 0.2).
    #[arg(
        value_parser = super::limits::cov,
        long,
        default_value_t = LateralSettings::DEFAULT_COV,
        allow_negative_numbers = true,
        requires = "lateral"
    )]
    pub lateral_cov: f64,
    /// Generate a random alignment from this PSD too (built-in name such as hunt-lateral or
    /// fra-4-alignment, or a PSD file), in the same band as --psd.
    #[arg(long)]
    pub lateral_psd: Option<String>,
    #[command(flatten)]
    pub curve: super::dynamics::CurveArgs,
    /// Output directory (cycles.parquet, forces.parquet, profiles.parquet, events.parquet).
    #[arg(long)]
    pub out: PathBuf,
}

/// A law by name (default parameters) or from a TOML file (also `settle --law`).
pub(super) fn parse_law(text: &str) -> Result<Law> {
    let path = Path::new(text);
    let (source, context) = if path.exists() {
        (output::read_text(path)?, text.to_string())
    } else {
        (format!("law = \"{text}\"\n"), format!("--law {text}"))
    };
    let law: Law = toml::from_str(&source).map_err(|e| {
        Error::input(format!(
            "{context}: {e}; laws: shenton, br-lateral, sato, ore-d117, guerin, varandas, li-selig \
             (laws without default parameters need a TOML file with law = \"NAME\" and its fields)"
        ))
    })?;
    law.validate(&context)?;
    Ok(law)
}

fn initial_profile(args: &DeteriorateArgs) -> Result<Profile> {
    if let Some(path) = &args.profile {
        let mut profile = output::read_profile(path, None)?;
        let mut rng = crate::rng::stream(args.seed, &["profile/defects".into()]);
        let length = profile.dx_m * (profile.len() - 1) as f64;
        for d in &super::profiles::on_track(&args.defects, length)? {
            profile.defects.extend(d.realise(length, &mut rng));
        }
        return Ok(profile);
    }
    let psd = args.psd.as_deref().ok_or_else(|| {
        Error::input("give --profile FILE, or --psd NAME with --length-m L (and --band-m, --seed)")
    })?;
    let length_m = args
        .length_m
        .ok_or_else(|| Error::input("--psd needs --length-m L (metres)"))?;
    let spec = ProfileSpec {
        length_m,
        dx_m: args.dx_m,
        band: args.band_m,
        vertical: output::resolve_psd(psd, "--psd")?,
        lateral: match &args.lateral_psd {
            Some(name) => output::resolve_psd(name, "--lateral-psd")?,
            None => None,
        },
        defects: super::profiles::on_track(&args.defects, length_m)?,
        amplitudes: Amplitudes::Fixed,
    };
    profile::generate(&spec, args.seed, &[])
}

/// The traffic of the whole run split into `cycles` equal cycles.
fn traffic_per_cycle(traffic: &[TrafficArg], cycles: usize) -> Vec<Traffic> {
    traffic
        .iter()
        .map(|t| Traffic {
            vehicle: t.vehicle.clone(),
            speed_m_s: t.speed_kmh / 3.6,
            vehicles_per_cycle: t.count / cycles as f64,
        })
        .collect()
}

/// The maintenance policy file, if any.
fn read_policy(path: Option<&Path>) -> Result<Option<Policy>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let text = output::read_text(path)?;
    let policy: Policy =
        toml::from_str(&text).map_err(|e| Error::input(format!("{}: {e}", path.display())))?;
    policy.validate(&path.display().to_string())?;
    Ok(Some(policy))
}

/// Runs `trackdet deteriorate`.
pub fn run_deteriorate(args: &DeteriorateArgs) -> Result<String> {
    let profile = initial_profile(args)?;
    let traffic = traffic_per_cycle(&args.traffic, args.cycles);
    let options = Options {
        integrator: args.integrator,
        ..Options::default()
    };
    let solver = Solver::new(args.solver, Track::load(&args.track)?, options);
    let ballast = Ballast {
        settlement_scale: 1.0,
        variability_cov: args.ballast_cov,
        correlation_m: args.ballast_correlation_m,
        void_fraction: args.void_fraction,
        void_depth_mm: args.void_depth_mm,
        lateral_cov: Some(args.lateral_cov),
    };
    let law = parse_law(&args.law)?;
    let maintenance = read_policy(args.maintenance.as_deref())?;
    let inputs = PolicyInputs {
        section_m: args.section_m,
        ballast: &ballast,
        limits: DefectLimits {
            alert_mm: args.alert_mm,
            intervention_mm: args.intervention_mm,
        },
        law: &law,
        maintenance: maintenance.as_ref(),
        lateral: args.lateral,
    };
    // No calendar: cycles are shares of the given traffic.
    let mut settings = deterioration::Settings {
        feedback: !args.no_feedback,
        keep_profiles: args.keep_profiles,
        ..engine::settings(&inputs, &traffic, args.cycles, 0.0)
    };
    if let Some(lateral) = settings.lateral.as_mut() {
        lateral.curves = args
            .curve
            .layout(0.0, profile.dx_m * (profile.len() - 1) as f64)?;
    }
    let mut ballast_stream = crate::rng::stream(args.seed, &["ballast".into()]);
    let mut tamping_stream = crate::rng::stream(args.seed, &["maintenance".into()]);
    let outcome = deterioration::run(
        &profile,
        &solver,
        &traffic,
        &settings,
        &mut ballast_stream,
        &mut tamping_stream,
    )?;
    write_outputs(&args.out, &profile, &outcome, settings.limits)?;
    write_forces(&args.out, &outcome, &traffic, &args.traffic)?;
    if let Some(path) = &args.spectrum_out {
        write_spectra(path, &profile, &outcome)?;
    }
    let warnings: String = outcome
        .warnings
        .iter()
        .map(|w| format!("warning: {w}\n"))
        .collect();
    Ok(warnings + &summary(&outcome, args))
}

fn write_outputs(dir: &Path, profile: &Profile, outcome: &Outcome, limits: Limits) -> Result<()> {
    let lateral = !outcome.sleeper_lateral_shift_m.is_empty();
    let cycles = engine::section_table(&outcome.rows, limits, false, lateral);
    output::write_table(&dir.join("cycles.parquet"), &cycles)?;
    let x = profile.x_m();
    let mut table = Table::new();
    let (mut c, mut xs, mut v, mut s) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for snapshot in &outcome.snapshots {
        c.extend(std::iter::repeat_n(snapshot.cycle as i64, x.len()));
        xs.extend_from_slice(&x);
        v.extend(snapshot.vertical_m.iter().map(|m| 1e3 * m));
        s.extend(snapshot.settlement_m.iter().map(|m| 1e3 * m));
    }
    table.push("cycle", Column::I64(c));
    table.push("x_m", Column::F64(xs));
    table.push("vertical_mm", Column::F64(v));
    table.push("settlement_mm", Column::F64(s));
    if outcome.snapshots.iter().all(|s| !s.lateral_m.is_empty()) && !outcome.snapshots.is_empty() {
        let lateral = outcome
            .snapshots
            .iter()
            .flat_map(|s| s.lateral_m.iter().map(|m| 1e3 * m))
            .collect();
        table.push("lateral_mm", Column::F64(lateral));
    }
    output::write_table(&dir.join("profiles.parquet"), &table)?;
    let events_table = engine::events_table(&outcome.events, false);
    output::write_table(&dir.join("events.parquet"), &events_table)
}

/// `forces.parquet`: the peak forces of each vehicle type per cycle and section.
fn write_forces(
    dir: &Path,
    outcome: &Outcome,
    traffic: &[Traffic],
    specs: &[TrafficArg],
) -> Result<()> {
    let rows = &outcome.type_rows;
    let table = Table::new()
        .with(
            "cycle",
            Column::I64(rows.iter().map(|r| r.cycle as i64).collect()),
        )
        .with(
            "section",
            Column::I64(rows.iter().map(|r| r.section as i64).collect()),
        )
        .with(
            "traffic",
            Column::Str(rows.iter().map(|r| specs[r.vehicle].text.clone()).collect()),
        )
        .with(
            "vehicle",
            Column::Str(
                rows.iter()
                    .map(|r| traffic[r.vehicle].vehicle.name.clone())
                    .collect(),
            ),
        )
        .with(
            "speed_kmh",
            Column::F64(
                rows.iter()
                    .map(|r| traffic[r.vehicle].speed_m_s * 3.6)
                    .collect(),
            ),
        )
        .with(
            "peak_wheel_force_kn",
            Column::F64(rows.iter().map(|r| 1e-3 * r.peak_wheel_force_n).collect()),
        )
        .with(
            "peak_ballast_force_kn",
            Column::F64(rows.iter().map(|r| 1e-3 * r.peak_ballast_force_n).collect()),
        );
    output::write_table(&dir.join("forces.parquet"), &table)
}

/// Welch spectra of the initial and the final profile (Hunt compared spectra before and after).
fn write_spectra(path: &Path, profile: &Profile, outcome: &Outcome) -> Result<()> {
    let table = engine::spectra_table(outcome, profile.dx_m, None);
    if table.rows() == 0 {
        return Err(Error::input(format!(
            "--spectrum-out {}: the profile ({} samples) is too short for a Welch estimate",
            path.display(),
            profile.len()
        )));
    }
    output::write_table(path, &table)
}

fn summary(outcome: &Outcome, args: &DeteriorateArgs) -> String {
    let mut text = format!(
        "{} cycles, {} ({}); cycle, MGT, mean SD D1 (mm), worst SD D1 (mm), mean settlement (mm), peak ballast force (kN)\n",
        args.cycles,
        if args.no_feedback {
            "forces from the initial geometry"
        } else {
            "forces recomputed every cycle"
        },
        args.law
    );
    let last = outcome.rows.iter().map(|r| r.cycle).max().unwrap_or(0);
    for cycle in 0..=last {
        let rows: Vec<_> = outcome.rows.iter().filter(|r| r.cycle == cycle).collect();
        let n = rows.len() as f64;
        let _ = writeln!(
            text,
            "{cycle:>5} {:>9.3} {:>8.3} {:>8.3} {:>9.3} {:>9.1}",
            rows[0].mgt,
            1e3 * rows.iter().map(|r| r.quality.sd_d1_m).sum::<f64>() / n,
            1e3 * rows.iter().map(|r| r.quality.sd_d1_m).fold(0.0, f64::max),
            1e3 * rows.iter().map(|r| r.mean_settlement_m).sum::<f64>() / n + 0.0,
            1e-3 * rows
                .iter()
                .map(|r| r.peak_ballast_force_n)
                .fold(0.0, f64::max),
        );
    }
    let _ = write!(
        text,
        "{} maintenance events; wrote {}",
        outcome.events.len(),
        args.out.display()
    );
    text
}
