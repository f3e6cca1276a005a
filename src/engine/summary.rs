//! The summary table: distributions over realisations, in long form (one row per policy,
//! section, cycle and metric): mean, P10, P50, P90 and the number of values. Rows with
//! `section = -1` concern the whole route, rows with `cycle = -1` the whole horizon: the time
//! to the first intervention (censored at the horizon when a realisation has none; `count`
//! says how many had one) and the number of interventions over the horizon.
//!
//! Percentiles interpolate linearly between order statistics (Hyndman & Fan type 7); values
//! are sorted first, so the result does not depend on the order realisations arrive in.

use std::collections::{BTreeMap, BTreeSet};

use super::Plan;
use crate::error::{Error, Result};
use crate::output::{Column, Table};

/// Metrics summarised per (policy, section, cycle).
const SECTION_METRICS: [&str; 7] = [
    "sd_d1_mm",
    "sd_d2_mm",
    "max_abs_d1_mm",
    "mean_settlement_mm",
    "max_settlement_mm",
    "peak_wheel_force_kn",
    "peak_ballast_force_kn",
];

/// Alignment metrics, summarised when the run has the lateral channel.
const LATERAL_METRICS: [&str; 5] = [
    "sd_lateral_d1_mm",
    "max_lateral_shift_mm",
    "sd_lateral_shift_mm",
    "peak_lateral_force_kn",
    "peak_lateral_ratio",
];

/// Percentile p (0-100) of sorted values, type 7.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let h = (sorted.len() - 1) as f64 * p / 100.0;
    let (low, high) = (h.floor() as usize, h.ceil() as usize);
    sorted[low] + (h - low as f64) * (sorted[high] - sorted[low])
}

#[derive(Default)]
struct Rows {
    policy: Vec<String>,
    section: Vec<i64>,
    cycle: Vec<i64>,
    years: Vec<f64>,
    mgt: Vec<f64>,
    metric: Vec<String>,
    mean: Vec<f64>,
    p10: Vec<f64>,
    p50: Vec<f64>,
    p90: Vec<f64>,
    count: Vec<i64>,
}

impl Rows {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        policy: &str,
        section: i64,
        cycle: i64,
        years: f64,
        mgt: f64,
        metric: &str,
        mut values: Vec<f64>,
        count: usize,
    ) {
        values.sort_by(f64::total_cmp);
        let mean = if values.is_empty() {
            0.0
        } else {
            values.iter().sum::<f64>() / values.len() as f64
        };
        self.policy.push(policy.to_string());
        self.section.push(section);
        self.cycle.push(cycle);
        self.years.push(years);
        self.mgt.push(mgt);
        self.metric.push(metric.to_string());
        self.mean.push(mean);
        self.p10.push(percentile(&values, 10.0));
        self.p50.push(percentile(&values, 50.0));
        self.p90.push(percentile(&values, 90.0));
        self.count.push(count as i64);
    }

    fn table(self) -> Table {
        Table::new()
            .with("policy", Column::Str(self.policy))
            .with("section", Column::I64(self.section))
            .with("cycle", Column::I64(self.cycle))
            .with("years", Column::F64(self.years))
            .with("mgt", Column::F64(self.mgt))
            .with("metric", Column::Str(self.metric))
            .with("mean", Column::F64(self.mean))
            .with("p10", Column::F64(self.p10))
            .with("p50", Column::F64(self.p50))
            .with("p90", Column::F64(self.p90))
            .with("count", Column::I64(self.count))
    }
}

/// Rows `start..end` of the joined cycles, only the columns named.
pub type ReadRows<'r> = dyn Fn(usize, usize, &[&str]) -> Result<Table> + 'r;

/// Values held at once while the summary reads the cycles back (f64s, about 128 MB): the
/// groups are summarised a bounded batch at a time, so memory does not grow with the number
/// of realisations beyond one group's values.
const VALUES_PER_PASS: usize = 16 << 20;

/// What the summary keeps of a (policy order, section, cycle) group while items stream past:
/// its size and the time and traffic of its first row.
#[derive(Debug, Clone, Copy)]
struct Group {
    count: usize,
    years: f64,
    mgt: f64,
}

/// The summary built as items stream past (`add`, in item order), finished by reading the
/// joined cycles back a bounded batch of groups at a time (`finish`). Events need only a first
/// time and a count per (policy, realisation, scope), kept as they pass.
pub struct SummaryBuilder<'a> {
    plan: &'a Plan,
    metrics: Option<Vec<&'static str>>,
    groups: BTreeMap<(usize, i64, i64), Group>,
    realisations: BTreeMap<usize, BTreeSet<i64>>,
    sections: BTreeMap<usize, BTreeSet<i64>>,
    /// (policy order, realisation, scope: -1 route or a section) -> (first event years, events)
    events: BTreeMap<(usize, i64, i64), (f64, usize)>,
    rows: usize,
}

fn missing(name: &str) -> Error {
    Error::Format(format!("summary: column {name} missing"))
}

fn column<'a>(table: &'a Table, name: &str) -> Result<&'a [f64]> {
    table.f64s(name).ok_or_else(|| missing(name))
}

impl<'a> SummaryBuilder<'a> {
    /// An empty summary of `plan`'s run.
    pub fn new(plan: &'a Plan) -> SummaryBuilder<'a> {
        SummaryBuilder {
            plan,
            metrics: None,
            groups: BTreeMap::new(),
            realisations: BTreeMap::new(),
            sections: BTreeMap::new(),
            events: BTreeMap::new(),
            rows: 0,
        }
    }

    fn order(&self, name: &str) -> Option<usize> {
        self.plan.policies.iter().position(|p| p.name == name)
    }

    /// Takes in the next cycles and events rows (in item order).
    pub fn add(&mut self, cycles: &Table, events: &Table) -> Result<()> {
        let policy = cycles.strs("policy").ok_or_else(|| missing("policy"))?;
        let section = cycles.i64s("section").ok_or_else(|| missing("section"))?;
        let cycle = cycles.i64s("cycle").ok_or_else(|| missing("cycle"))?;
        let realisation = cycles
            .i64s("realisation")
            .ok_or_else(|| missing("realisation"))?;
        let (years, mgt) = (column(cycles, "years")?, column(cycles, "mgt")?);
        if self.metrics.is_none() {
            let names: Vec<&'static str> = SECTION_METRICS
                .iter()
                .copied()
                .chain(
                    LATERAL_METRICS
                        .iter()
                        .copied()
                        .filter(|m| cycles.f64s(m).is_some()),
                )
                .collect();
            self.metrics = Some(names);
        }
        for row in 0..cycles.rows() {
            let p = self.order(&policy[row]).ok_or_else(|| {
                Error::Format(format!(
                    "summary: policy '{}' is not in the plan",
                    policy[row]
                ))
            })?;
            self.groups
                .entry((p, section[row], cycle[row]))
                .or_insert(Group {
                    count: 0,
                    years: years[row],
                    mgt: mgt[row],
                })
                .count += 1;
            self.realisations
                .entry(p)
                .or_default()
                .insert(realisation[row]);
            self.sections.entry(p).or_default().insert(section[row]);
        }
        self.rows += cycles.rows();
        let event_policy = events.strs("policy").ok_or_else(|| missing("policy"))?;
        let event_realisation = events
            .i64s("realisation")
            .ok_or_else(|| missing("realisation"))?;
        let event_section = events.i64s("section").ok_or_else(|| missing("section"))?;
        let event_years = column(events, "years")?;
        // Interventions only: a speed restriction is not work on the track.
        let event_kind = events.strs("kind").ok_or_else(|| missing("kind"))?;
        let horizon = self.plan.scenario.horizon_years;
        for e in 0..events.rows() {
            let Some(p) = self.order(&event_policy[e]) else {
                continue;
            };
            if event_kind[e] == "speed-restriction" {
                continue;
            }
            for scope in [-1, event_section[e]] {
                let (first, count) = self
                    .events
                    .entry((p, event_realisation[e], scope))
                    .or_insert((horizon, 0));
                *first = first.min(event_years[e]);
                *count += 1;
            }
        }
        Ok(())
    }

    /// The summary table. `read(start, end, columns)` returns rows `start..end` of the joined
    /// cycles added so far (only the columns named).
    pub fn finish(self, read: &ReadRows) -> Result<Table> {
        self.finish_within(read, VALUES_PER_PASS)
    }

    /// `finish`, holding at most `budget` values (or one group) per pass over the cycles.
    fn finish_within(self, read: &ReadRows, budget: usize) -> Result<Table> {
        let names = self
            .metrics
            .clone()
            .unwrap_or_else(|| SECTION_METRICS.to_vec());
        let mut rows = Rows::default();
        let keys: Vec<((usize, i64, i64), Group)> =
            self.groups.iter().map(|(k, g)| (*k, *g)).collect();
        let mut columns = vec!["policy", "section", "cycle"];
        columns.extend(names.iter().copied());
        let mut start = 0;
        while start < keys.len() {
            // A batch of whole groups within the value budget (at least one group).
            let mut end = start;
            let mut values = 0;
            while end < keys.len()
                && (end == start || values + keys[end].1.count * names.len() <= budget)
            {
                values += keys[end].1.count * names.len();
                end += 1;
            }
            let batch = &keys[start..end];
            let index: BTreeMap<(usize, i64, i64), usize> = batch
                .iter()
                .enumerate()
                .map(|(i, (k, _))| (*k, i))
                .collect();
            let mut picked: Vec<Vec<Vec<f64>>> = batch
                .iter()
                .map(|(_, g)| vec![Vec::with_capacity(g.count); names.len()])
                .collect();
            let mut row = 0;
            while row < self.rows {
                let chunk = read(
                    row,
                    (row + crate::output::ROW_GROUP_ROWS).min(self.rows),
                    &columns,
                )?;
                self.pick(&chunk, &names, &index, &mut picked)?;
                row += crate::output::ROW_GROUP_ROWS;
            }
            for (((p, s, c), group), values) in batch.iter().zip(picked) {
                let name = &self.plan.policies[*p].name;
                for (metric, values) in names.iter().zip(values) {
                    rows.push(
                        name,
                        *s,
                        *c,
                        group.years,
                        group.mgt,
                        metric,
                        values,
                        group.count,
                    );
                }
            }
            start = end;
        }
        self.push_events(&mut rows);
        let mut table = rows.table();
        let sections = table.i64s("section").unwrap_or_default().to_vec();
        self.plan.route_columns.append(&mut table, &sections);
        Ok(table)
    }

    /// Sorts a chunk's metric values into the groups of the current batch.
    fn pick(
        &self,
        chunk: &Table,
        names: &[&str],
        index: &BTreeMap<(usize, i64, i64), usize>,
        picked: &mut [Vec<Vec<f64>>],
    ) -> Result<()> {
        let policy = chunk.strs("policy").ok_or_else(|| missing("policy"))?;
        let section = chunk.i64s("section").ok_or_else(|| missing("section"))?;
        let cycle = chunk.i64s("cycle").ok_or_else(|| missing("cycle"))?;
        let metrics: Vec<&[f64]> = names
            .iter()
            .map(|m| column(chunk, m))
            .collect::<Result<_>>()?;
        for row in 0..chunk.rows() {
            let Some(p) = self.order(&policy[row]) else {
                continue;
            };
            if let Some(&g) = index.get(&(p, section[row], cycle[row])) {
                for (m, values) in metrics.iter().enumerate() {
                    picked[g][m].push(values[row]);
                }
            }
        }
        Ok(())
    }

    /// The whole-horizon rows: time to the first intervention and interventions, per policy
    /// and scope (the route, then each section).
    fn push_events(&self, rows: &mut Rows) {
        let horizon = self.plan.scenario.horizon_years;
        for (&p, members) in &self.realisations {
            let name = &self.plan.policies[p].name;
            let final_mgt = self
                .groups
                .iter()
                .filter(|((q, _, _), _)| *q == p)
                .map(|(_, g)| g.mgt)
                .fold(0.0, f64::max);
            let scopes = std::iter::once(-1).chain(self.sections[&p].iter().copied());
            for scope in scopes {
                let mut first = Vec::with_capacity(members.len());
                let mut counts = Vec::with_capacity(members.len());
                let mut with_event = 0;
                for &r in members {
                    let (time, count) = self
                        .events
                        .get(&(p, r, scope))
                        .copied()
                        .unwrap_or((horizon, 0));
                    if count > 0 {
                        with_event += 1;
                    }
                    first.push(time);
                    counts.push(count as f64);
                }
                rows.push(
                    name,
                    scope,
                    -1,
                    horizon,
                    final_mgt,
                    "years_to_first_intervention",
                    first,
                    with_event,
                );
                rows.push(
                    name,
                    scope,
                    -1,
                    horizon,
                    final_mgt,
                    "interventions_over_horizon",
                    counts,
                    members.len(),
                );
            }
        }
    }
}

/// Builds the summary from joined cycles and events tables held in memory.
pub fn summary_table(plan: &Plan, cycles: &Table, events: &Table) -> Result<Table> {
    let mut builder = SummaryBuilder::new(plan);
    builder.add(cycles, events)?;
    builder.finish(&|start, end, _| Ok(cycles.slice(start, end)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// Cycles of `realisations` realisations of the default scenario's first policy, two
    /// sections and two cycles, with metric value r + 1 for realisation r.
    fn cycles(plan: &Plan, realisations: i64) -> Table {
        let mut keys = Vec::new();
        for r in 0..realisations {
            for c in 0..2 {
                for s in 0..2 {
                    keys.push((r, c, s));
                }
            }
        }
        let n = keys.len();
        let value = |k: &(i64, i64, i64)| (k.0 + 1) as f64;
        let mut table = Table::new()
            .with(
                "policy",
                Column::Str(vec![plan.policies[0].name.clone(); n]),
            )
            .with(
                "realisation",
                Column::I64(keys.iter().map(|k| k.0).collect()),
            )
            .with("cycle", Column::I64(keys.iter().map(|k| k.1).collect()))
            .with(
                "years",
                Column::F64(keys.iter().map(|k| k.1 as f64).collect()),
            )
            .with(
                "mgt",
                Column::F64(keys.iter().map(|k| 10.0 * k.1 as f64).collect()),
            )
            .with("section", Column::I64(keys.iter().map(|k| k.2).collect()));
        for metric in SECTION_METRICS {
            table.push(metric, Column::F64(keys.iter().map(value).collect()));
        }
        table
    }

    #[test]
    fn summary_in_bounded_passes_equals_one_pass() {
        let plan = crate::engine::plan(Scenario::example("default").unwrap().0, "default").unwrap();
        let cycles = cycles(&plan, 5);
        let name = plan.policies[0].name.clone();
        // The speed restriction (realisation 1) is not an intervention: it counts nowhere.
        let events = Table::new()
            .with("policy", Column::Str(vec![name.clone(); 4]))
            .with("realisation", Column::I64(vec![0, 0, 3, 1]))
            .with("section", Column::I64(vec![1, 0, 1, 0]))
            .with("years", Column::F64(vec![2.0, 1.0, 3.0, 0.5]))
            .with(
                "kind",
                Column::Str(
                    ["tamping", "tamping", "urgent-tamping", "speed-restriction"]
                        .map(String::from)
                        .to_vec(),
                ),
            );
        let read = |start: usize, end: usize, _: &[&str]| Ok(cycles.slice(start, end));
        let summary = |budget: usize| {
            let mut builder = SummaryBuilder::new(&plan);
            builder
                .add(&cycles.slice(0, 7), &events.slice(0, 1))
                .unwrap();
            builder
                .add(&cycles.slice(7, usize::MAX), &events.slice(1, 4))
                .unwrap();
            builder.finish_within(&read, budget).unwrap()
        };
        let one_pass = summary(usize::MAX);
        assert_eq!(summary(1), one_pass);
        assert_eq!(one_pass, summary_table(&plan, &cycles, &events).unwrap());
        // Values 1..5 per group: mean 3, P10 1.4 (type 7), count 5.
        assert_eq!(one_pass.f64s("mean").unwrap()[0], 3.0);
        assert!((one_pass.f64s("p10").unwrap()[0] - 1.4).abs() < 1e-12);
        assert_eq!(one_pass.i64s("count").unwrap()[0], 5);
        // Route scope: realisations 0 and 3 have events (first at 1 and 3 years), the others
        // none (censored at the 10-year horizon): first times {1, 3, 10, 10, 10}, counts
        // {2, 1, 0, 0, 0}.
        let metric = one_pass.strs("metric").unwrap();
        let section = one_pass.i64s("section").unwrap();
        let row = |m: &str| {
            (0..one_pass.rows())
                .find(|&r| metric[r] == m && section[r] == -1)
                .unwrap()
        };
        let first = row("years_to_first_intervention");
        assert_eq!(one_pass.f64s("mean").unwrap()[first], 34.0 / 5.0);
        assert_eq!(one_pass.i64s("count").unwrap()[first], 2);
        assert_eq!(
            one_pass.f64s("mean").unwrap()[row("interventions_over_horizon")],
            3.0 / 5.0
        );
    }

    #[test]
    fn percentiles_interpolate_between_order_statistics() {
        let values = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&values, 50.0), 3.0);
        assert!((percentile(&values, 10.0) - 1.4).abs() < 1e-12);
        assert!((percentile(&values, 90.0) - 4.6).abs() < 1e-12);
        assert_eq!(percentile(&[7.0], 90.0), 7.0);
    }
}
