//! Planner outputs: a finished run turned into what maintenance planners and cost models
//! read without writing code. Owns reading a run back (`run`), quality bands (`bands`), the
//! policy comparison with its Monte-Carlo noise (`compare`), the distribution tables behind
//! spreadsheets and charts (`tables`), and which charts to draw from them (`charts`).
//!
//! Reads and writes files only through `output` (never polars); renders nothing itself (that
//! is `plot`); uses `engine::percentile` so every percentile matches `summary.parquet`. Does
//! not depend on the physics (solver, settlement, deterioration) or on `cli`; never prints.

pub mod bands;
pub mod charts;
pub mod compare;
pub mod run;
pub mod tables;

pub use bands::Bands;
pub use compare::{Comparison, Options, compare};
pub use run::Run;

use crate::error::{Error, Result};
use crate::output::{self, Column, Table};

/// Where the quality bands come from (`compare --bands`, parsed by the CLI).
#[derive(Debug, Clone, PartialEq)]
pub enum BandChoice {
    /// The EN 13848-5 alert limit of the line-speed band.
    En13848_5,
    /// Good/satisfactory/poor/very-poor bands: refused, it needs the user's thresholds (see
    /// `bands::UK_STYLE_TEMPLATE`).
    UkStyle,
    /// A band file (`.toml`).
    File(std::path::PathBuf),
}

/// The bands of `choice`: for EN 13848-5 the speed band of `speed_kmh` (default the run's line
/// speed) with the alert limit at `alert_position` within its range (0 lower end, 1 upper).
pub fn resolve_bands(
    choice: &BandChoice,
    speed_kmh: Option<f64>,
    alert_position: f64,
    run: &Run,
) -> Result<Bands> {
    match choice {
        BandChoice::En13848_5 => Bands::en13848_5(
            speed_kmh.unwrap_or_else(|| run.line_speed_kmh()),
            alert_position,
        ),
        BandChoice::UkStyle => Err(Error::input(format!(
            "bands uk-style: the good/satisfactory/poor/very-poor thresholds of Network Rail's \
             standards are not in trackdet's sources, so none are shipped. Save this template \
             as a .toml file, fill in your thresholds (SD D1, mm) and their source, and give \
             bands FILE.toml:\n\n{}",
            bands::UK_STYLE_TEMPLATE
        ))),
        BandChoice::File(path) => {
            Bands::from_toml(&output::read_text(path)?, &path.display().to_string())
        }
    }
}

/// The tables of `trackdet export`, (sheet or file name, table), in workbook order.
pub fn export_tables(run: &Run, comparison: &Comparison) -> Result<Vec<(&'static str, Table)>> {
    let mut sheets = vec![
        ("policy_summary", comparison.table()),
        ("tamping_per_year", tables::tamping_per_cycle(run)?),
        ("sd_trajectories", tables::sd_trajectories(run)?),
        ("route_sd", tables::route_sd(run)?),
    ];
    if let Some(by_segment) = tables::route_sd_by_segment(run)? {
        sheets.push(("route_sd_by_segment", by_segment));
    }
    if let Some(lateral) = tables::route_lateral_sd(run)? {
        sheets.push(("route_lateral_sd", lateral));
    }
    sheets.push(("ballast_along_route", tables::ballast_along_route(run)?));
    if let Some(costs) = tables::costs(run)? {
        sheets.push(("costs", costs));
    }
    sheets.extend([
        ("events", run.events.clone()),
        ("about", about(run, comparison)),
    ]);
    Ok(sheets)
}

/// Where the numbers come from: scenario, bands, baseline and noise method, as key/value rows.
fn about(run: &Run, comparison: &Comparison) -> Table {
    let limits: Vec<String> = comparison
        .bands
        .bands
        .iter()
        .map(|b| match b.upper_mm {
            Some(upper) => format!("{} <= {upper:.3} mm", b.name),
            None => format!("{} above", b.name),
        })
        .collect();
    let rows = [
        ("run_directory", run.dir.display().to_string()),
        ("scenario", run.scenario.name.clone()),
        ("scenario_hash", run.scenario.hash()),
        ("horizon_years", run.scenario.horizon_years.to_string()),
        ("route_length_m", run.scenario.route.length_m.to_string()),
        ("realisations", comparison.realisations.to_string()),
        ("baseline_policy", comparison.baseline.clone()),
        ("bands", comparison.bands.name.clone()),
        ("bands_source", comparison.bands.source.clone()),
        ("band_limits_sd_d1", limits.join("; ")),
        (
            "noise",
            format!(
                "95 % paired bootstrap interval of the difference to the baseline, {} resamples \
                 of the realisations (fixed seed); within_noise = the interval contains 0",
                comparison.resamples
            ),
        ),
        (
            "percentiles",
            "Hyndman & Fan type 7 (linear between order statistics)".into(),
        ),
        ("unit_costs_given", unit_costs_given(run)),
    ];
    Table::new()
        .with(
            "key",
            Column::Str(rows.iter().map(|(k, _)| k.to_string()).collect()),
        )
        .with(
            "value",
            Column::Str(rows.iter().map(|(_, v)| v.clone()).collect()),
        )
}

/// Which `[costs]` keys the scenario gave (the others count as 0).
pub fn unit_costs_given(run: &Run) -> String {
    let given = run.scenario.costs.given();
    if given.is_empty() {
        "none (every cost counts as 0)".into()
    } else {
        format!("{} (absent keys count as 0)", given.join(", "))
    }
}

/// Excel number formats by column name (unit suffix).
pub fn number_format(column: &str) -> Option<&'static str> {
    let ends = |suffix: &str| column.ends_with(suffix);
    if ends("_share") {
        Some("0.0%")
    } else if ends("_ratio") {
        Some("0.000")
    } else if ends("_years") || column == "years" || ends("_kn") || column == "mgt" {
        Some("0.00")
    } else if ends("_per_km_year") || ends("_mm") || ends("_diff_low") || ends("_diff_high") {
        Some("0.0000")
    } else if ends("_m") {
        Some("0.0")
    } else if column.contains("m2_per") {
        Some("0.000E+00")
    } else {
        None
    }
}
