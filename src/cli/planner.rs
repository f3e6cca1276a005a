//! `trackdet compare`, `export` and `plot`: a finished run's results for planners, cost models
//! and people (tables with noise marks, spreadsheets, charts).

use std::path::PathBuf;

use clap::{ArgGroup, Args, ValueEnum};

use crate::engine::rundir;
use crate::error::{Error, Result};
use crate::output::{self, Sheet};
use crate::planner::{self, Comparison, Run, charts::TimeAxis};
use crate::plot;

/// How policies are compared (shared by compare and export).
#[derive(Debug, Args)]
pub struct ComparisonArgs {
    /// Policy the others are compared with (ratios and differences); default: the scenario's
    /// first policy.
    #[arg(long)]
    pub baseline: Option<String>,
    /// Quality bands on the section SD of longitudinal level D1 (mm): `en13848-5` (alert
    /// limit of EN 13848-5 for the line speed), `uk-style` (good/satisfactory/poor/very-poor:
    /// needs your thresholds; prints a template) or a band file FILE.toml.
    #[arg(long, value_parser = super::values::bands, default_value = "en13848-5")]
    pub bands: planner::BandChoice,
    /// Line speed (km/h) selecting the EN 13848-5 speed band; default: the highest traffic
    /// speed in the scenario.
    #[arg(long, value_parser = super::limits::speed_kmh)]
    pub speed_kmh: Option<f64>,
    /// Where the EN 13848-5 alert limit lies in its range: lower, midpoint, upper or a
    /// fraction from 0 (lower end) to 1 (upper end).
    #[arg(long, value_parser = super::values::alert_position, default_value = "midpoint")]
    pub alert_position: f64,
    /// Bootstrap resamples of the realisations for the noise intervals (0: no intervals).
    #[arg(long, value_parser = super::limits::resamples, default_value_t = 2000)]
    pub resamples: usize,
}

/// Options of `trackdet compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A finished run's directory (manifest.json, cycles/events/summary.parquet).
    pub dir: PathBuf,
    #[command(flatten)]
    pub comparison: ComparisonArgs,
    /// Where to save the table (.parquet or .csv); default DIR/compare.parquet.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Options of `trackdet export`.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("target").required(true).multiple(true).args(["xlsx", "csv"])))]
pub struct ExportArgs {
    /// A finished run's directory (manifest.json, cycles/events/summary.parquet).
    pub dir: PathBuf,
    /// Workbook to write (.xlsx): one sheet per table, units in the headers.
    #[arg(long)]
    pub xlsx: Option<PathBuf>,
    /// Directory for the same tables as plain CSV files (one per sheet).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub comparison: ComparisonArgs,
}

/// The x axis of the SD chart.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum XAxis {
    /// Time since the start (years).
    Years,
    /// Traffic carried (million gross tonnes).
    Mgt,
}

/// Image formats to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ImageFormat {
    Png,
    Svg,
    Both,
}

/// Options of `trackdet plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A finished run's directory (manifest.json, cycles/events/summary/spectra.parquet).
    pub dir: PathBuf,
    /// Directory for the charts (NAME.png and NAME.svg).
    #[arg(long)]
    pub out: PathBuf,
    /// Image width (pixels, 200 to 4000).
    #[arg(long, value_parser = super::limits::pixels, default_value_t = 1000)]
    pub width: u32,
    /// Image height (pixels, 200 to 4000).
    #[arg(long, value_parser = super::limits::pixels, default_value_t = 600)]
    pub height: u32,
    /// x axis of the SD D1 chart: years or MGT.
    #[arg(long, value_enum, default_value = "years")]
    pub x: XAxis,
    /// Which images to write.
    #[arg(long, value_enum, default_value = "both")]
    pub format: ImageFormat,
}

fn comparison(run: &Run, args: &ComparisonArgs) -> Result<Comparison> {
    let bands = planner::resolve_bands(&args.bands, args.speed_kmh, args.alert_position, run)?;
    planner::compare(
        run,
        &planner::Options {
            baseline: args.baseline.clone(),
            bands,
            resamples: args.resamples,
        },
    )
}

/// A number for the terminal: about four significant digits, `-` for none.
fn number(value: f64) -> String {
    if !value.is_finite() {
        "-".into()
    } else if value.abs() >= 100.0 {
        format!("{value:.1}")
    } else if value.abs() >= 1.0 {
        format!("{value:.3}")
    } else {
        format!("{value:.4}")
    }
}

/// The comparison transposed for the terminal: one line per figure, one column per policy.
fn render(comparison: &Comparison) -> String {
    let mut text = format!(
        "baseline '{}', {} realisations per policy; bands: {}\n\
         ~ marks a difference to the baseline within the Monte-Carlo noise (its 95 % paired \
         bootstrap interval, {} resamples, contains 0); xR = ratio to the baseline\n",
        comparison.baseline, comparison.realisations, comparison.bands.source, comparison.resamples
    );
    let width = comparison
        .figures
        .iter()
        .map(String::len)
        .max()
        .unwrap_or(6);
    text.push_str(&format!("{:<width$}", "figure"));
    for row in &comparison.rows {
        text.push_str(&format!("  {:>24}", row.policy));
    }
    text.push('\n');
    for (f, name) in comparison.figures.iter().enumerate() {
        text.push_str(&format!("{name:<width$}"));
        for row in &comparison.rows {
            let cell = if row.policy == comparison.baseline {
                number(row.values[f])
            } else {
                format!(
                    "{} x{}{}",
                    number(row.values[f]),
                    number(row.ratios[f]),
                    if row.within_noise[f] { " ~" } else { "  " }
                )
            };
            text.push_str(&format!("  {cell:>24}"));
        }
        text.truncate(text.trim_end().len());
        text.push('\n');
    }
    text
}

/// Runs `trackdet compare`.
pub fn run_compare(args: &CompareArgs) -> Result<String> {
    let run = Run::load(&args.dir)?;
    let comparison = comparison(&run, &args.comparison)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dir.join("compare.parquet"));
    if out.extension().is_some_and(|e| e == "xlsx") {
        return Err(Error::input(format!(
            "--out {}: write .parquet or .csv (a workbook: trackdet export --xlsx)",
            out.display()
        )));
    }
    output::write_table(&out, &comparison.table())?;
    Ok(format!(
        "{}{}\nunit costs given: {}\nwrote {}",
        format_args!("{}: ", run.scenario.name),
        render(&comparison).trim_end(),
        planner::unit_costs_given(&run),
        out.display()
    ))
}

/// Runs `trackdet export`.
pub fn run_export(args: &ExportArgs) -> Result<String> {
    let run = Run::load(&args.dir)?;
    let comparison = comparison(&run, &args.comparison)?;
    let tables = planner::export_tables(&run, &comparison)?;
    let mut written = Vec::new();
    if let Some(path) = &args.xlsx {
        if path.extension().is_none_or(|e| e != "xlsx") {
            return Err(Error::input(format!(
                "--xlsx {}: the workbook's name must end in .xlsx",
                path.display()
            )));
        }
        let sheets: Vec<Sheet> = tables
            .iter()
            .map(|(name, table)| Sheet {
                name,
                table,
                format: planner::number_format,
            })
            .collect();
        output::write_workbook(path, &sheets)?;
        written.push(path.display().to_string());
    }
    if let Some(dir) = &args.csv {
        for (name, table) in &tables {
            let path = dir.join(format!("{name}.csv"));
            output::write_table(&path, table)?;
        }
        written.push(format!("{}/*.csv", dir.display()));
    }
    Ok(format!(
        "wrote {} ({} tables: {})",
        written.join(" and "),
        tables.len(),
        tables
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

/// Runs `trackdet plot`.
pub fn run_plot(args: &PlotArgs) -> Result<String> {
    let run = Run::load(&args.dir)?;
    let axis = match args.x {
        XAxis::Years => TimeAxis::Years,
        XAxis::Mgt => TimeAxis::Mgt,
    };
    let size = (args.width, args.height);
    let charts = planner::charts::all(&run, axis)?;
    let created = !args.out.exists();
    let mut written = Vec::new();
    for (name, chart) in &charts {
        if args.format != ImageFormat::Svg {
            let path = args.out.join(format!("{name}.png"));
            output::write_bytes(&path, &plot::png(chart, size)?)?;
            written.push(path);
        }
        if args.format != ImageFormat::Png {
            let path = args.out.join(format!("{name}.svg"));
            output::write_text(&path, &plot::svg(chart, size)?)?;
            written.push(path);
        }
    }
    if created && !written.is_empty() {
        rundir::mark_created(&args.out)?;
    }
    let mut text = format!(
        "wrote {} charts ({} x {} px) to {}: {}",
        charts.len(),
        args.width,
        args.height,
        args.out.display(),
        charts
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    );
    if run.spectra.is_none() {
        text.push_str(
            "\nno spectra.parquet in the run (written by trackdet runs of schema 2 on): spectrum chart skipped",
        );
    }
    Ok(text)
}
