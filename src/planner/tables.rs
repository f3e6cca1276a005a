//! The tables behind the spreadsheets and charts, each a distribution over realisations (mean,
//! P10, P50, P90; type-7 percentiles as in `summary.parquet`): tamping per cycle, SD D1
//! trajectories per section and for the route, peak ballast force along the route, and the
//! mean spectrum before and after.

use std::collections::BTreeMap;

use super::run::Run;
use crate::engine::percentile;
use crate::error::{Error, Result};
use crate::maintenance::CostKind;
use crate::output::{Column, Table};

/// Mean, P10, P50, P90 of `values`.
fn spread(mut values: Vec<f64>) -> [f64; 4] {
    values.sort_by(f64::total_cmp);
    let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
    [
        mean,
        percentile(&values, 10.0),
        percentile(&values, 50.0),
        percentile(&values, 90.0),
    ]
}

/// Four columns `{stem}_mean{unit}`, `_p10`, `_p50`, `_p90` from rows of `spread`.
fn push_spread(table: &mut Table, stem: &str, unit: &str, rows: &[[f64; 4]]) {
    for (k, stat) in ["mean", "p10", "p50", "p90"].iter().enumerate() {
        table.push(
            format!("{stem}_{stat}{unit}"),
            Column::F64(rows.iter().map(|r| r[k]).collect()),
        );
    }
}

fn policy_index(run: &Run) -> impl Fn(&str) -> usize {
    let names = run.policies();
    move |name: &str| names.iter().position(|p| p == name).unwrap_or(usize::MAX)
}

/// The cycles columns most tables need.
struct Cycles<'a> {
    policy: &'a [String],
    realisation: &'a [i64],
    cycle: &'a [i64],
    section: &'a [i64],
    years: &'a [f64],
    mgt: &'a [f64],
    start: &'a [f64],
    end: &'a [f64],
    sd: &'a [f64],
    ballast: &'a [f64],
}

impl<'a> Cycles<'a> {
    fn of(run: &'a Run) -> Result<Cycles<'a>> {
        let (c, f) = (&run.cycles, "cycles.parquet");
        Ok(Cycles {
            policy: run.column(c, f, "policy", Table::strs)?,
            realisation: run.column(c, f, "realisation", Table::i64s)?,
            cycle: run.column(c, f, "cycle", Table::i64s)?,
            section: run.column(c, f, "section", Table::i64s)?,
            years: run.column(c, f, "years", Table::f64s)?,
            mgt: run.column(c, f, "mgt", Table::f64s)?,
            start: run.column(c, f, "start_m", Table::f64s)?,
            end: run.column(c, f, "end_m", Table::f64s)?,
            sd: run.column(c, f, "sd_d1_mm", Table::f64s)?,
            ballast: run.column(c, f, "peak_ballast_force_kn", Table::f64s)?,
        })
    }
}

/// Tamping per km-year in each cycle, per policy: `policy`, `cycle`, `years` (end of the
/// cycle), `tamping_{mean,p10,p50,p90}_per_km_year`.
pub fn tamping_per_cycle(run: &Run) -> Result<Table> {
    let cycles = Cycles::of(run)?;
    let order = policy_index(run);
    // (policy, cycle) -> (years, years per cycle), realisations per policy.
    let mut times: BTreeMap<(usize, i64), f64> = BTreeMap::new();
    let mut realisations: BTreeMap<usize, std::collections::BTreeSet<i64>> = BTreeMap::new();
    for row in 0..run.cycles.rows() {
        let p = order(&cycles.policy[row]);
        times.insert((p, cycles.cycle[row]), cycles.years[row]);
        realisations
            .entry(p)
            .or_default()
            .insert(cycles.realisation[row]);
    }
    let (e, f) = (&run.events, "events.parquet");
    let event_policy = run.column(e, f, "policy", Table::strs)?;
    let event_realisation = run.column(e, f, "realisation", Table::i64s)?;
    let event_cycle = run.column(e, f, "cycle", Table::i64s)?;
    let event_kind = run.column(e, f, "kind", Table::strs)?;
    let mut counts: BTreeMap<(usize, i64, i64), f64> = BTreeMap::new();
    for row in (0..e.rows()).filter(|&r| event_kind[r] == "tamping") {
        let key = (
            order(&event_policy[row]),
            event_cycle[row],
            event_realisation[row],
        );
        *counts.entry(key).or_default() += 1.0;
    }
    let names = run.policies();
    let (mut policy, mut cycle, mut years, mut stats) = (vec![], vec![], vec![], vec![]);
    for (&(p, c), &end) in times.iter().filter(|((_, c), _)| *c >= 1) {
        let length = end / c as f64;
        let exposure = run.route_km() * length;
        let values = realisations[&p]
            .iter()
            .map(|&r| counts.get(&(p, c, r)).copied().unwrap_or(0.0) / exposure)
            .collect();
        policy.push(names[p].clone());
        cycle.push(c);
        years.push(end);
        stats.push(spread(values));
    }
    let mut table = Table::new()
        .with("policy", Column::Str(policy))
        .with("cycle", Column::I64(cycle))
        .with("years", Column::F64(years));
    push_spread(&mut table, "tamping", "_per_km_year", &stats);
    Ok(table)
}

/// SD D1 per section and cycle from `summary.parquet`: `policy`, `section`, `start_m`,
/// `end_m`, `cycle`, `years`, `mgt`, `sd_d1_{mean,p10,p50,p90}_mm`, `realisations`.
pub fn sd_trajectories(run: &Run) -> Result<Table> {
    let cycles = Cycles::of(run)?;
    let mut spans: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for row in 0..run.cycles.rows() {
        spans.insert(cycles.section[row], (cycles.start[row], cycles.end[row]));
    }
    let (s, f) = (&run.summary, "summary.parquet");
    let metric = run.column(s, f, "metric", Table::strs)?;
    let section = run.column(s, f, "section", Table::i64s)?;
    let cycle = run.column(s, f, "cycle", Table::i64s)?;
    let rows: Vec<usize> = (0..s.rows())
        .filter(|&r| metric[r] == "sd_d1_mm" && section[r] >= 0 && cycle[r] >= 0)
        .collect();
    let picked = s.select_rows(&rows);
    let sections = picked.i64s("section").unwrap_or_default();
    let span = |end: bool| -> Vec<f64> {
        sections
            .iter()
            .map(|x| {
                spans
                    .get(x)
                    .map_or(f64::NAN, |v| if end { v.1 } else { v.0 })
            })
            .collect()
    };
    let copy =
        |name: &str| -> Result<Column> { Ok(run.column(&picked, f, name, Table::get)?.clone()) };
    let mut table = Table::new()
        .with("policy", copy("policy")?)
        .with("section", copy("section")?)
        .with("start_m", Column::F64(span(false)))
        .with("end_m", Column::F64(span(true)))
        .with("cycle", copy("cycle")?)
        .with("years", copy("years")?)
        .with("mgt", copy("mgt")?);
    for stat in ["mean", "p10", "p50", "p90"] {
        table.push(format!("sd_d1_{stat}_mm"), copy(stat)?);
    }
    table.push("realisations", copy("count")?);
    Ok(table)
}

/// The route-mean SD D1 per cycle (the fan chart): `policy`, `cycle`, `years`, `mgt`,
/// `route_sd_d1_{mean,p10,p50,p90}_mm` over realisations of the length-weighted mean over sections.
pub fn route_sd(run: &Run) -> Result<Table> {
    let cycles = Cycles::of(run)?;
    route_mean(run, &cycles, cycles.sd, "route_sd_d1")
}

/// The route-mean SD D1 at each inspection, as the recording car measured it (before that
/// inspection's decision), for runs with `inspections.parquet` (`None` otherwise): `policy`,
/// `inspection` (1 the first), `years`, `mgt`, `route_sd_d1_{mean,p10,p50,p90}_mm` over
/// realisations of the length-weighted mean over sections. A record of recording runs compares
/// with this, not with the cycle ends, which come after the decisions.
pub fn route_sd_at_inspections(run: &Run) -> Result<Option<Table>> {
    let Some(table) = &run.inspections else {
        return Ok(None);
    };
    let f = "inspections.parquet";
    let section = run.column(table, f, "section", Table::i64s)?;
    let years = run.column(table, f, "years", Table::f64s)?;
    let policy = run.column(table, f, "policy", Table::strs)?;
    // Section lengths from the cycles (the inspections do not repeat them).
    let cycles = Cycles::of(run)?;
    let mut lengths: BTreeMap<i64, f64> = BTreeMap::new();
    for (k, s) in cycles.section.iter().enumerate() {
        lengths.insert(*s, cycles.end[k] - cycles.start[k]);
    }
    let length_m = section
        .iter()
        .map(|s| {
            lengths.get(s).copied().ok_or_else(|| {
                Error::input(format!(
                    "{}: section {s} is not in cycles.parquet",
                    run.dir.join(f).display()
                ))
            })
        })
        .collect::<Result<Vec<f64>>>()?;
    // Each policy's inspections numbered in time order (the clock is the policy's).
    let mut times: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for (p, y) in policy.iter().zip(years) {
        times.entry(p.as_str()).or_default().push(*y);
    }
    for list in times.values_mut() {
        list.sort_by(f64::total_cmp);
        list.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    }
    let point: Vec<i64> = policy
        .iter()
        .zip(years)
        .map(|(p, y)| times[p.as_str()].partition_point(|t| *t < y - 1e-9) as i64 + 1)
        .collect();
    let points = Points {
        point_name: "inspection",
        policy,
        realisation: run.column(table, f, "realisation", Table::i64s)?,
        point: &point,
        length_m,
        years,
        mgt: run.column(table, f, "mgt", Table::f64s)?,
    };
    let sd = run.column(table, f, "sd_d1_mm", Table::f64s)?;
    let table = route_mean_by(run, &points, sd, "route_sd_d1", &vec![0; sd.len()])?;
    Ok(Some(name_groups(table, None)))
}

/// The route-mean alignment SD D1 per cycle, for runs with the lateral channel (`None`
/// otherwise): as [`route_sd`] with `route_sd_lateral_d1_{mean,p10,p50,p90}_mm`.
pub fn route_lateral_sd(run: &Run) -> Result<Option<Table>> {
    let Some(lateral) = run.cycles.f64s("sd_lateral_d1_mm") else {
        return Ok(None);
    };
    let cycles = Cycles::of(run)?;
    route_mean(run, &cycles, lateral, "route_sd_lateral_d1").map(Some)
}

/// The route-mean SD D1 per segment and cycle, for runs with route segments (`None`
/// otherwise): `policy`, `segment`, `cycle`, `years`, `mgt`,
/// `route_sd_d1_{mean,p10,p50,p90}_mm` over realisations of the mean over the segment's
/// sections (segments in route order).
pub fn route_sd_by_segment(run: &Run) -> Result<Option<Table>> {
    let Some(segment) = run.cycles.strs("segment") else {
        return Ok(None);
    };
    let cycles = Cycles::of(run)?;
    let labels = super::compare::segment_labels(run);
    let group: Vec<usize> = segment
        .iter()
        .map(|s| labels.iter().position(|l| l == s).unwrap_or(0))
        .collect();
    let points = Points::of_cycles(&cycles);
    let table = route_mean_by(run, &points, cycles.sd, "route_sd_d1", &group)?;
    Ok(Some(name_groups(table, Some(&labels))))
}

/// Per (policy, cycle): spread over realisations of the length-weighted section mean of `values` (mm).
fn route_mean(run: &Run, cycles: &Cycles, values: &[f64], stem: &str) -> Result<Table> {
    let points = Points::of_cycles(cycles);
    let table = route_mean_by(run, &points, values, stem, &vec![0; values.len()])?;
    Ok(name_groups(table, None))
}

/// `table` with its `group` column dropped (`None`) or replaced by `segment` names.
fn name_groups(table: Table, labels: Option<&[String]>) -> Table {
    let mut out = Table::new();
    for (name, column) in table.names().iter().zip(table.columns()) {
        match (name.as_str(), labels, column) {
            ("group", Some(labels), Column::I64(groups)) => {
                let names = groups.iter().map(|&g| labels[g as usize].clone()).collect();
                out.push("segment", Column::Str(names));
            }
            ("group", _, _) => {}
            _ => out.push(name.clone(), column.clone()),
        }
    }
    out
}

/// (policy order, group, cycle).
type GroupKey = (usize, usize, i64);

/// Per (policy, group, cycle): spread over realisations of the mean of `values` over the rows
/// of the group (`group` per row), each row (section) weighted by its length, with a `group`
/// column after `policy`.
fn route_mean_by(
    run: &Run,
    points: &Points,
    values: &[f64],
    stem: &str,
    group: &[usize],
) -> Result<Table> {
    let order = policy_index(run);
    // (policy, group, point) -> realisation -> (sum, n); and the point's years and mgt.
    let mut sums: BTreeMap<GroupKey, BTreeMap<i64, (f64, f64)>> = BTreeMap::new();
    let mut times: BTreeMap<GroupKey, (f64, f64)> = BTreeMap::new();
    for (row, value) in values.iter().enumerate() {
        let key = (order(&points.policy[row]), group[row], points.point[row]);
        let entry = sums
            .entry(key)
            .or_default()
            .entry(points.realisation[row])
            .or_default();
        let length = points.length_m[row];
        entry.0 += length * value;
        entry.1 += length;
        times.insert(key, (points.years[row], points.mgt[row]));
    }
    let names = run.policies();
    let (mut policy, mut groups, mut cycle, mut years, mut mgt, mut stats) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for (&(p, g, c), per) in &sums {
        policy.push(names[p].clone());
        groups.push(g as i64);
        cycle.push(c);
        years.push(times[&(p, g, c)].0);
        mgt.push(times[&(p, g, c)].1);
        stats.push(spread(per.values().map(|(s, n)| s / n).collect()));
    }
    let mut table = Table::new()
        .with("policy", Column::Str(policy))
        .with("group", Column::I64(groups))
        .with(points.point_name, Column::I64(cycle))
        .with("years", Column::F64(years))
        .with("mgt", Column::F64(mgt));
    push_spread(&mut table, stem, "_mm", &stats);
    Ok(table)
}

/// The rows a route mean is taken over: per row (a section at a time point) its policy,
/// realisation, time point (`point_name`: a cycle or an inspection), section length, years
/// and MGT.
struct Points<'a> {
    point_name: &'static str,
    policy: &'a [String],
    realisation: &'a [i64],
    point: &'a [i64],
    length_m: Vec<f64>,
    years: &'a [f64],
    mgt: &'a [f64],
}

impl<'a> Points<'a> {
    /// The rows of `cycles.parquet`, one time point per cycle.
    fn of_cycles(cycles: &Cycles<'a>) -> Points<'a> {
        Points {
            point_name: "cycle",
            policy: cycles.policy,
            realisation: cycles.realisation,
            point: cycles.cycle,
            length_m: cycles
                .end
                .iter()
                .zip(cycles.start)
                .map(|(e, s)| e - s)
                .collect(),
            years: cycles.years,
            mgt: cycles.mgt,
        }
    }
}

/// Peak ballast force along the route: `policy`, `section`, `start_m`, `end_m`,
/// `peak_ballast_force_{mean,p10,p50,p90}_kn` over realisations of the largest force in the
/// section over the horizon.
pub fn ballast_along_route(run: &Run) -> Result<Table> {
    let cycles = Cycles::of(run)?;
    let order = policy_index(run);
    let mut peaks: BTreeMap<(usize, i64), BTreeMap<i64, f64>> = BTreeMap::new();
    let mut spans: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for row in 0..run.cycles.rows() {
        let key = (order(&cycles.policy[row]), cycles.section[row]);
        let peak = peaks
            .entry(key)
            .or_default()
            .entry(cycles.realisation[row])
            .or_insert(0.0);
        *peak = peak.max(cycles.ballast[row]);
        spans.insert(cycles.section[row], (cycles.start[row], cycles.end[row]));
    }
    let names = run.policies();
    let (mut policy, mut section, mut start, mut end, mut stats) =
        (vec![], vec![], vec![], vec![], vec![]);
    for (&(p, s), per) in &peaks {
        policy.push(names[p].clone());
        section.push(s);
        start.push(spans[&s].0);
        end.push(spans[&s].1);
        stats.push(spread(per.values().copied().collect()));
    }
    let mut table = Table::new()
        .with("policy", Column::Str(policy))
        .with("section", Column::I64(section))
        .with("start_m", Column::F64(start))
        .with("end_m", Column::F64(end));
    push_spread(&mut table, "peak_ballast_force", "_kn", &stats);
    Ok(table)
}

/// The sleepers' mean lateral shift per section at the horizon (the last cycle), spread over
/// realisations, for lateral runs (`None` otherwise): `policy`, `section`, `start_m`, `end_m`,
/// `lateral_shift_{mean,p10,p50,p90}_mm`.
pub fn lateral_shift_along_route(run: &Run) -> Result<Option<Table>> {
    let Some(shift) = run.cycles.f64s("mean_lateral_shift_mm") else {
        return Ok(None);
    };
    let cycles = Cycles::of(run)?;
    let order = policy_index(run);
    // (policy, section) -> realisation -> (cycle, shift) at the latest cycle.
    let mut last: BTreeMap<(usize, i64), BTreeMap<i64, (i64, f64)>> = BTreeMap::new();
    let mut spans: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for (row, &value) in shift.iter().enumerate() {
        let key = (order(&cycles.policy[row]), cycles.section[row]);
        let entry = last
            .entry(key)
            .or_default()
            .entry(cycles.realisation[row])
            .or_insert((i64::MIN, 0.0));
        if cycles.cycle[row] >= entry.0 {
            *entry = (cycles.cycle[row], value);
        }
        spans.insert(cycles.section[row], (cycles.start[row], cycles.end[row]));
    }
    let names = run.policies();
    let (mut policy, mut section, mut start, mut end, mut stats) =
        (vec![], vec![], vec![], vec![], vec![]);
    for (&(p, s), per) in &last {
        policy.push(names[p].clone());
        section.push(s);
        start.push(spans[&s].0);
        end.push(spans[&s].1);
        stats.push(spread(per.values().map(|v| v.1).collect()));
    }
    let mut table = Table::new()
        .with("policy", Column::Str(policy))
        .with("section", Column::I64(section))
        .with("start_m", Column::F64(start))
        .with("end_m", Column::F64(end));
    push_spread(&mut table, "lateral_shift", "_mm", &stats);
    Ok(Some(table))
}

/// The spectrum of the running surface at cycle 0 and at the horizon, averaged over
/// realisations: `policy`, `cycle`, `years`, `wavelength_m`, `cycles_per_m`,
/// `density_mean_m2_per_cycle_per_m`. None when the run has no `spectra.parquet`.
pub fn mean_spectra(run: &Run) -> Result<Option<Table>> {
    let Some(spectra) = &run.spectra else {
        return Ok(None);
    };
    let f = "spectra.parquet";
    let policy_column = run.column(spectra, f, "policy", Table::strs)?;
    let cycle_column = run.column(spectra, f, "cycle", Table::i64s)?;
    let years_column = run.column(spectra, f, "years", Table::f64s)?;
    let frequency = run.column(spectra, f, "cycles_per_m", Table::f64s)?;
    let density = run.column(spectra, f, "density_m2_per_cycle_per_m", Table::f64s)?;
    let order = policy_index(run);
    // Non-negative frequencies order like their bit patterns.
    let mut sums: BTreeMap<(usize, i64, u64), (f64, f64, f64)> = BTreeMap::new();
    for row in 0..spectra.rows() {
        let key = (
            order(&policy_column[row]),
            cycle_column[row],
            frequency[row].to_bits(),
        );
        let entry = sums.entry(key).or_insert((years_column[row], 0.0, 0.0));
        entry.1 += density[row];
        entry.2 += 1.0;
    }
    let names = run.policies();
    let (mut policy, mut cycle, mut years, mut cycles_per_m, mut mean) =
        (vec![], vec![], vec![], vec![], vec![]);
    for (&(p, c, bits), &(y, sum, n)) in &sums {
        policy.push(names[p].clone());
        cycle.push(c);
        years.push(y);
        cycles_per_m.push(f64::from_bits(bits));
        mean.push(sum / n);
    }
    Ok(Some(
        Table::new()
            .with("policy", Column::Str(policy))
            .with("cycle", Column::I64(cycle))
            .with("years", Column::F64(years))
            .with(
                "wavelength_m",
                Column::F64(cycles_per_m.iter().map(|f| 1.0 / f).collect()),
            )
            .with("cycles_per_m", Column::F64(cycles_per_m))
            .with("density_mean_m2_per_cycle_per_m", Column::F64(mean)),
    ))
}

/// Per (policy, realisation): the costs of each whole year of the horizon (year k holds the
/// costs in (k - 1, k]; year 1 also those at 0) per kind, as (cost, discounted cost). Every
/// realisation of the cycles table appears, with zeros if it cost nothing.
/// Per (policy index, realisation): [year][kind] of (cost, discounted cost).
type YearlyCosts = BTreeMap<(usize, i64), Vec<Vec<(f64, f64)>>>;

fn yearly_costs(run: &Run) -> Result<Option<(usize, YearlyCosts)>> {
    let Some(c) = &run.costs else {
        return Ok(None);
    };
    let years = run.scenario.horizon_years.ceil().max(1.0) as usize;
    let kinds = CostKind::ALL.len();
    let cycles = Cycles::of(run)?;
    let order = policy_index(run);
    let mut out: YearlyCosts = BTreeMap::new();
    for row in 0..run.cycles.rows() {
        out.entry((order(&cycles.policy[row]), cycles.realisation[row]))
            .or_insert_with(|| vec![vec![(0.0, 0.0); kinds]; years]);
    }
    let f = "costs.parquet";
    let policy = run.column(c, f, "policy", Table::strs)?;
    let realisation = run.column(c, f, "realisation", Table::i64s)?;
    let at = run.column(c, f, "years", Table::f64s)?;
    let kind = run.column(c, f, "kind", Table::strs)?;
    let cost = run.column(c, f, "cost", Table::f64s)?;
    let discounted = run.column(c, f, "discounted_cost", Table::f64s)?;
    for row in 0..c.rows() {
        let Some(cells) = out.get_mut(&(order(&policy[row]), realisation[row])) else {
            continue;
        };
        let year = ((at[row] - 1e-9).ceil().max(1.0) as usize).min(years) - 1;
        let Some(k) = CostKind::ALL.iter().position(|k| k.as_str() == kind[row]) else {
            continue;
        };
        cells[year][k].0 += cost[row];
        cells[year][k].1 += discounted[row];
    }
    Ok(Some((years, out)))
}

/// The costs sheet: `policy`, `year`, `kind`, `cost_{mean,p10,p50,p90}` and
/// `discounted_cost_{...}` over realisations of each year's costs of each kind; `None` for runs
/// without `costs.parquet`.
pub fn costs(run: &Run) -> Result<Option<Table>> {
    let Some((years, cells)) = yearly_costs(run)? else {
        return Ok(None);
    };
    let names = run.policies();
    let (mut policy, mut year, mut kind, mut plain, mut discounted) =
        (vec![], vec![], vec![], vec![], vec![]);
    for (p, name) in names.iter().enumerate() {
        let mine: Vec<&Vec<Vec<(f64, f64)>>> = cells
            .iter()
            .filter(|((q, _), _)| *q == p)
            .map(|(_, v)| v)
            .collect();
        for y in 0..years {
            for (k, cost_kind) in CostKind::ALL.iter().enumerate() {
                policy.push(name.clone());
                year.push(y as i64 + 1);
                kind.push(cost_kind.as_str().to_string());
                plain.push(spread(mine.iter().map(|v| v[y][k].0).collect()));
                discounted.push(spread(mine.iter().map(|v| v[y][k].1).collect()));
            }
        }
    }
    let mut table = Table::new()
        .with("policy", Column::Str(policy))
        .with("year", Column::I64(year))
        .with("kind", Column::Str(kind));
    push_spread(&mut table, "cost", "", &plain);
    push_spread(&mut table, "discounted_cost", "", &discounted);
    Ok(Some(table))
}

/// Cumulative discounted cost (NPV so far) at the end of each year per policy: `policy`,
/// `years`, `cost_npv_{mean,p10,p50,p90}` over realisations; `None` without `costs.parquet`.
pub fn cost_npv(run: &Run) -> Result<Option<Table>> {
    let Some((years, cells)) = yearly_costs(run)? else {
        return Ok(None);
    };
    let names = run.policies();
    let (mut policy, mut at, mut stats) = (vec![], vec![], vec![]);
    for (p, name) in names.iter().enumerate() {
        let mine: Vec<&Vec<Vec<(f64, f64)>>> = cells
            .iter()
            .filter(|((q, _), _)| *q == p)
            .map(|(_, v)| v)
            .collect();
        let mut cumulative = vec![0.0; mine.len()];
        for y in 0..years {
            for (total, v) in cumulative.iter_mut().zip(&mine) {
                *total += v[y].iter().map(|c| c.1).sum::<f64>();
            }
            policy.push(name.clone());
            at.push((y + 1) as f64);
            stats.push(spread(cumulative.clone()));
        }
    }
    let mut table = Table::new()
        .with("policy", Column::Str(policy))
        .with("years", Column::F64(at));
    push_spread(&mut table, "cost_npv", "", &stats);
    Ok(Some(table))
}

#[cfg(test)]
mod tests {
    use super::{route_sd_at_inspections, spread};
    use crate::output::{Column, Table};
    use crate::planner::run::Run;
    use crate::scenario::Scenario;

    /// A run of the default scenario's first policy: two sections (200 m and a 100 m last one),
    /// two realisations, the cycles' rows at the cycle ends and the inspections' between.
    fn inspected_run() -> Run {
        let (scenario, _) = Scenario::example("default").unwrap();
        let policy = scenario.policies[0].name.clone();
        let strs = |n: usize| Column::Str(vec![policy.clone(); n]);
        // cycles: realisation, section, years; sd after the decisions.
        let cycle_rows = [(0, 0, 2.0), (0, 1, 2.0), (1, 0, 2.0), (1, 1, 2.0)];
        let cycles = Table::new()
            .with("policy", strs(4))
            .with(
                "realisation",
                Column::I64(cycle_rows.iter().map(|r| r.0).collect()),
            )
            .with("cycle", Column::I64(vec![1; 4]))
            .with(
                "section",
                Column::I64(cycle_rows.iter().map(|r| r.1).collect()),
            )
            .with("years", Column::F64(vec![2.0; 4]))
            .with("mgt", Column::F64(vec![40.0; 4]))
            .with("start_m", Column::F64(vec![0.0, 200.0, 0.0, 200.0]))
            .with("end_m", Column::F64(vec![200.0, 300.0, 200.0, 300.0]))
            .with("sd_d1_mm", Column::F64(vec![0.5; 4]))
            .with("peak_ballast_force_kn", Column::F64(vec![70.0; 4]));
        // inspections at 1 and 2 years, rows out of time order.
        let rows = [
            (1, 1, 2.0, 1.6),
            (0, 0, 1.0, 1.0),
            (0, 1, 1.0, 1.3),
            (1, 0, 1.0, 1.1),
            (1, 1, 1.0, 1.4),
            (0, 0, 2.0, 1.5),
            (0, 1, 2.0, 1.8),
            (1, 0, 2.0, 1.2),
        ];
        let inspections = Table::new()
            .with("policy", strs(rows.len()))
            .with(
                "realisation",
                Column::I64(rows.iter().map(|r| r.0).collect()),
            )
            .with("years", Column::F64(rows.iter().map(|r| r.2).collect()))
            .with(
                "mgt",
                Column::F64(rows.iter().map(|r| 20.0 * r.2).collect()),
            )
            .with("section", Column::I64(rows.iter().map(|r| r.1).collect()))
            .with("sd_d1_mm", Column::F64(rows.iter().map(|r| r.3).collect()));
        Run {
            dir: "run".into(),
            scenario,
            cycles,
            events: Table::new(),
            summary: Table::new(),
            spectra: None,
            inspections: Some(inspections),
            costs: None,
        }
    }

    /// The fan a record of recording runs is compared with: per inspection, the spread over
    /// realisations of the length-weighted route mean of the measured section SDs (not the
    /// cycle ends, after the decisions).
    #[test]
    fn the_route_sd_at_inspections_is_the_length_weighted_mean_of_what_was_measured() {
        let table = route_sd_at_inspections(&inspected_run()).unwrap().unwrap();
        assert_eq!(table.i64s("inspection").unwrap(), &[1, 2]);
        assert_eq!(table.f64s("years").unwrap(), &[1.0, 2.0]);
        assert_eq!(table.f64s("mgt").unwrap(), &[20.0, 40.0]);
        let mean = table.f64s("route_sd_d1_mean_mm").unwrap();
        // (200 sd0 + 100 sd1) / 300 per realisation, then the mean over the two.
        let route = |a: f64, b: f64| (200.0 * a + 100.0 * b) / 300.0;
        let expected = [
            0.5 * (route(1.0, 1.3) + route(1.1, 1.4)),
            0.5 * (route(1.5, 1.8) + route(1.2, 1.6)),
        ];
        for (got, want) in mean.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{mean:?} against {expected:?}");
        }
        let mut old = inspected_run();
        old.inspections = None;
        assert!(route_sd_at_inspections(&old).unwrap().is_none());
    }

    #[test]
    fn spread_uses_type_7_percentiles() {
        let [mean, p10, p50, p90] = spread(vec![5.0, 1.0, 3.0, 2.0, 4.0]);
        assert_eq!((mean, p50), (3.0, 3.0));
        assert!((p10 - 1.4).abs() < 1e-12 && (p90 - 4.6).abs() < 1e-12);
    }
}
