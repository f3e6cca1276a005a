//! The planners' charts, built from the planner tables: SD D1 fan per policy with the
//! intervention limit, tamping per year, the spectrum before and after, and the peak ballast
//! force along the route (with the route segments' boundaries marked).

use super::run::Run;
use crate::error::{Error, Result};
use crate::output::Table;
use crate::plot::{Chart, Corner, Level, Mark, Series};

/// The x axis of time charts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeAxis {
    /// Time since the start (years).
    Years,
    /// Traffic carried (million gross tonnes).
    Mgt,
}

/// The rows of `table` whose `policy` is `name`.
fn rows_of(table: &Table, name: &str) -> Table {
    let rows: Vec<usize> = table
        .strs("policy")
        .unwrap_or_default()
        .iter()
        .enumerate()
        .filter(|(_, p)| *p == name)
        .map(|(i, _)| i)
        .collect();
    table.select_rows(&rows)
}

fn values(table: &Table, name: &str) -> Vec<f64> {
    table.f64s(name).map(<[f64]>::to_vec).unwrap_or_default()
}

/// A fan series: `{stem}_p50{unit}` with the band `_p10` to `_p90`.
fn fan(table: &Table, label: &str, x: Vec<f64>, stem: &str, unit: &str) -> Series {
    Series {
        label: format!("{label} (P50, P10-P90)"),
        x,
        y: values(table, &format!("{stem}_p50{unit}")),
        band: Some((
            values(table, &format!("{stem}_p10{unit}")),
            values(table, &format!("{stem}_p90{unit}")),
        )),
    }
}

fn blank(title: &str, x_label: &str, y_label: &str) -> Chart {
    Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series: Vec::new(),
        levels: Vec::new(),
        marks: Vec::new(),
        log_x: false,
        log_y: false,
        y_from_zero: true,
        legend: Corner::UpperLeft,
    }
}

/// A route-mean fan chart per policy from `table` (columns `{stem}_p10/p50/p90_mm`).
fn route_fan(run: &Run, table: &Table, axis: TimeAxis, what: &str, stem: &str) -> Chart {
    let (column, x_label) = match axis {
        TimeAxis::Years => ("years", "time (years)"),
        TimeAxis::Mgt => ("mgt", "traffic (MGT)"),
    };
    let mut chart = blank(
        &format!(
            "{}: {what} D1, route mean of the section SDs",
            run.scenario.name
        ),
        x_label,
        &format!("{what} D1 (mm)"),
    );
    for name in run.policies() {
        let mine = rows_of(table, &name);
        chart
            .series
            .push(fan(&mine, &name, values(&mine, column), stem, "_mm"));
    }
    chart
}

/// Route-mean SD D1 against years or MGT per policy (table: `tables::route_sd`), with each
/// distinct section-SD intervention limit as a dashed line.
pub fn sd_fan(run: &Run, table: &Table, axis: TimeAxis) -> Chart {
    let mut chart = route_fan(run, table, axis, "SD of longitudinal level", "route_sd_d1");
    chart.title = format!(
        "{}: SD D1, route mean of the section SDs",
        run.scenario.name
    );
    for name in run.policies() {
        if let Some(limit) = run.intervention_limit_mm(&name)
            && chart.levels.iter().all(|l| l.y != limit)
        {
            chart.levels.push(Level {
                label: format!("intervention limit {limit} mm (section SD)"),
                y: limit,
            });
        }
    }
    chart
}

/// Route-mean alignment SD D1 against years or MGT per policy (table:
/// `tables::route_lateral_sd`), runs with the lateral channel.
pub fn lateral_sd_fan(run: &Run, table: &Table, axis: TimeAxis) -> Chart {
    route_fan(run, table, axis, "SD of alignment", "route_sd_lateral_d1")
}

/// Tamping per km-year in each cycle per policy (table: `tables::tamping_per_cycle`).
pub fn tamping(run: &Run, table: &Table) -> Chart {
    let mut chart = blank(
        &format!("{}: tamping per cycle", run.scenario.name),
        "time (years), one step per cycle",
        "tamping (interventions per km-year)",
    );
    for name in run.policies() {
        let mine = rows_of(table, &name);
        chart.series.push(steps(fan(
            &mine,
            &name,
            values(&mine, "years"),
            "tamping",
            "_per_km_year",
        )));
    }
    chart
}

/// A per-cycle series drawn as steps: each value held from the previous x (0 first) to its x.
fn steps(series: Series) -> Series {
    let starts = std::iter::once(0.0).chain(series.x.iter().copied());
    let x: Vec<f64> = starts.zip(&series.x).flat_map(|(a, &b)| [a, b]).collect();
    let twice = |v: &[f64]| -> Vec<f64> { v.iter().flat_map(|&y| [y, y]).collect() };
    Series {
        label: series.label,
        x,
        y: twice(&series.y),
        band: series.band.map(|(low, high)| (twice(&low), twice(&high))),
    }
}

/// Mean PSD of the running surface at the start (first policy's cycle 0, the same track for
/// all) and at the horizon per policy (table: `tables::mean_spectra`).
pub fn spectrum(run: &Run, table: &Table) -> Chart {
    let mut chart = blank(
        &format!("{}: spectrum of the running surface", run.scenario.name),
        "wavelength (m)",
        "PSD (m² per cycle/m), mean over realisations",
    );
    chart.log_x = true;
    chart.log_y = true;
    chart.y_from_zero = false;
    let cycles = |t: &Table| t.i64s("cycle").unwrap_or_default().to_vec();
    let pick = |t: &Table, keep: &dyn Fn(i64) -> bool| {
        let rows: Vec<usize> = cycles(t)
            .iter()
            .enumerate()
            .filter(|(_, c)| keep(**c))
            .map(|(i, _)| i)
            .collect();
        t.select_rows(&rows)
    };
    let series = |t: &Table, label: String| Series {
        label,
        x: values(t, "wavelength_m"),
        y: values(t, "density_mean_m2_per_cycle_per_m"),
        band: None,
    };
    for (i, name) in run.policies().iter().enumerate() {
        let mine = rows_of(table, name);
        if i == 0 {
            chart
                .series
                .push(series(&pick(&mine, &|c| c == 0), "initial (year 0)".into()));
        }
        let last = cycles(&mine).into_iter().max().unwrap_or(0);
        let at_end = pick(&mine, &|c| c == last && c > 0);
        let years = values(&at_end, "years").first().copied().unwrap_or(0.0);
        chart
            .series
            .push(series(&at_end, format!("{name} after {years} years")));
    }
    chart
}

/// Peak ballast force per section along the route (table: `tables::ballast_along_route`),
/// plotted at the section midpoints.
pub fn ballast(run: &Run, table: &Table) -> Chart {
    let mut chart = blank(
        &format!("{}: peak ballast force along the route", run.scenario.name),
        "position along the route, section midpoint (m)",
        "peak ballast force per rail seat (kN)",
    );
    chart.legend = Corner::LowerRight;
    for name in run.policies() {
        let mine = rows_of(table, &name);
        let x: Vec<f64> = values(&mine, "start_m")
            .iter()
            .zip(values(&mine, "end_m"))
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        chart
            .series
            .push(fan(&mine, &name, x, "peak_ballast_force", "_kn"));
    }
    chart.marks = segment_marks(run);
    chart
}

/// The sleepers' mean lateral shift per section at the horizon along the route (table:
/// `tables::lateral_shift_along_route`), at the section midpoints.
pub fn lateral_shift(run: &Run, table: &Table) -> Chart {
    let mut chart = blank(
        &format!(
            "{}: lateral shift along the route at the horizon",
            run.scenario.name
        ),
        "position along the route, section midpoint (m)",
        "mean lateral shift of the sleepers (mm)",
    );
    for name in run.policies() {
        let mine = rows_of(table, &name);
        let x: Vec<f64> = values(&mine, "start_m")
            .iter()
            .zip(values(&mine, "end_m"))
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        chart
            .series
            .push(fan(&mine, &name, x, "lateral_shift", "_mm"));
    }
    chart.marks = segment_marks(run);
    chart
}

/// The route segments' boundaries, each marked with the name of the segment it starts (none
/// for a route without segments).
fn segment_marks(run: &Run) -> Vec<Mark> {
    if run.scenario.route.segment.is_empty() {
        return Vec::new();
    }
    run.scenario
        .segments()
        .into_iter()
        .skip(1)
        .map(|s| Mark {
            label: s.label,
            x: s.start_m,
        })
        .collect()
}

/// Cumulative discounted cost per policy (table: `tables::cost_npv`), in the scenario's
/// currency when it names one.
pub fn cost_npv(run: &Run, table: &Table) -> Chart {
    let currency = run.scenario.costs.currency.clone().unwrap_or_default();
    let mut chart = blank(
        &format!(
            "{}: cumulative discounted maintenance cost",
            run.scenario.name
        ),
        "time (years)",
        format!("net present value {currency}").trim(),
    );
    for name in run.policies() {
        let mine = rows_of(table, &name);
        chart
            .series
            .push(fan(&mine, &name, values(&mine, "years"), "cost_npv", ""));
    }
    chart
}

/// Every chart of a run: (file stem, chart).
pub fn all(run: &Run, axis: TimeAxis) -> Result<Vec<(&'static str, Chart)>> {
    use super::tables;
    if run.cycles.rows() == 0 {
        return Err(Error::input(format!(
            "{}: the run holds no realisations (an empty shard?), so there is nothing to plot",
            run.dir.display()
        )));
    }
    let mut charts = vec![
        ("sd_d1_fan", sd_fan(run, &tables::route_sd(run)?, axis)),
        (
            "tamping_per_year",
            tamping(run, &tables::tamping_per_cycle(run)?),
        ),
        (
            "peak_ballast_force",
            ballast(run, &tables::ballast_along_route(run)?),
        ),
    ];
    if let Some(lateral) = tables::route_lateral_sd(run)? {
        charts.push(("sd_lateral_d1_fan", lateral_sd_fan(run, &lateral, axis)));
    }
    if let Some(shift) = tables::lateral_shift_along_route(run)? {
        charts.push(("lateral_shift", lateral_shift(run, &shift)));
    }
    if let Some(spectra) = tables::mean_spectra(run)? {
        charts.push(("spectrum", spectrum(run, &spectra)));
    }
    if let Some(costs) = tables::cost_npv(run)? {
        charts.push(("cost_npv", cost_npv(run, &costs)));
    }
    if let Some(chart) = calibration(run)? {
        charts.push(("calibration", chart));
    }
    Ok(charts)
}

/// A run of a calibrated scenario (`trackdet calibrate`): the recorded route-mean section SD
/// (the history named in `[calibration]`, read again and checked against the sections)
/// against the calibrated policy's SD D1 fan at its inspections (what a recording car measures,
/// before the decision; the cycle ends for runs without inspections), in years (the record's
/// time axis). `None` for other runs.
pub fn calibration(run: &Run) -> Result<Option<Chart>> {
    let Some(record) = &run.scenario.calibration else {
        return Ok(None);
    };
    let sections = crate::calibration::sections(&run.scenario)?;
    let history = crate::calibration::history::read(
        std::path::Path::new(&record.history),
        &sections,
        0.5 * run.scenario.route.dx_m,
        run.scenario.horizon_years,
    )?;
    // Route mean of the recorded section SDs per recording run.
    let mut runs: Vec<(f64, f64, f64)> = Vec::new();
    let mut records = history.records.clone();
    records.sort_by(|a, b| a.years.total_cmp(&b.years));
    for r in &records {
        match runs.last_mut() {
            Some((years, sum, n)) if (*years - r.years).abs() < 1e-6 => {
                *sum += r.sd_d1_mm;
                *n += 1.0;
            }
            _ => runs.push((r.years, r.sd_d1_mm, 1.0)),
        }
    }
    // The record is of recording runs: the forecast's own inspections where it has them.
    let forecast = match super::tables::route_sd_at_inspections(run)? {
        Some(table) => table,
        None => super::tables::route_sd(run)?,
    };
    let mut chart = sd_fan(run, &forecast, TimeAxis::Years);
    chart.series.retain(|s| s.label.starts_with(&record.policy));
    // The SD rises from about the built level and the axis starts at zero: the lower right is
    // the part of the chart the fan and the record leave empty.
    chart.legend = Corner::LowerRight;
    chart.title = format!(
        "{}: recorded SD D1 against the calibrated forecast ({})",
        run.scenario.name, record.policy
    );
    chart.series.push(Series {
        label: format!(
            "recorded ({}), route mean of the section SDs",
            record.history
        ),
        x: runs.iter().map(|r| r.0).collect(),
        y: runs.iter().map(|r| r.1 / r.2).collect(),
        band: None,
    });
    Ok(Some(chart))
}
