//! The summary table: distributions over realisations, in long form (one row per policy,
//! section, cycle and metric): mean, P10, P50, P90 and the number of values. Rows with
//! `section = -1` concern the whole route, rows with `cycle = -1` the whole horizon: the time
//! to the first intervention (censored at the horizon when a realisation has none; `count`
//! says how many had one) and the number of interventions over the horizon.
//!
//! Percentiles interpolate linearly between order statistics (Hyndman & Fan type 7); values
//! are sorted first, so the result does not depend on the order realisations arrive in.

use std::collections::BTreeMap;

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

fn column<'a>(table: &'a Table, name: &str) -> Result<&'a [f64]> {
    table
        .f64s(name)
        .ok_or_else(|| Error::Format(format!("summary: column {name} missing")))
}

/// Builds the summary from the joined cycles and events tables.
pub fn summary_table(plan: &Plan, cycles: &Table, events: &Table) -> Result<Table> {
    let missing = |name: &str| Error::Format(format!("summary: column {name} missing"));
    let policy = cycles.strs("policy").ok_or_else(|| missing("policy"))?;
    let section = cycles.i64s("section").ok_or_else(|| missing("section"))?;
    let cycle = cycles.i64s("cycle").ok_or_else(|| missing("cycle"))?;
    let realisation = cycles
        .i64s("realisation")
        .ok_or_else(|| missing("realisation"))?;
    let years = column(cycles, "years")?;
    let mgt = column(cycles, "mgt")?;
    let names: Vec<&str> = SECTION_METRICS
        .iter()
        .copied()
        .chain(
            LATERAL_METRICS
                .iter()
                .copied()
                .filter(|m| cycles.f64s(m).is_some()),
        )
        .collect();
    let metrics: Vec<&[f64]> = names
        .iter()
        .map(|m| column(cycles, m))
        .collect::<Result<_>>()?;
    let order = |name: &str| {
        plan.policies
            .iter()
            .position(|p| p.name == name)
            .unwrap_or(usize::MAX)
    };
    // (policy order, section, cycle) -> rows
    let mut groups: BTreeMap<(usize, i64, i64), Vec<usize>> = BTreeMap::new();
    let mut realisations: BTreeMap<usize, std::collections::BTreeSet<i64>> = BTreeMap::new();
    let mut sections: BTreeMap<usize, std::collections::BTreeSet<i64>> = BTreeMap::new();
    for row in 0..cycles.rows() {
        let p = order(&policy[row]);
        groups
            .entry((p, section[row], cycle[row]))
            .or_default()
            .push(row);
        realisations.entry(p).or_default().insert(realisation[row]);
        sections.entry(p).or_default().insert(section[row]);
    }
    let mut rows = Rows::default();
    for (&(p, s, c), members) in &groups {
        let name = &plan.policies[p].name;
        let first = members[0];
        for (metric, values) in names.iter().zip(&metrics) {
            let picked: Vec<f64> = members.iter().map(|&r| values[r]).collect();
            rows.push(
                name,
                s,
                c,
                years[first],
                mgt[first],
                metric,
                picked,
                members.len(),
            );
        }
    }
    let event_policy = events.strs("policy").ok_or_else(|| missing("policy"))?;
    let event_realisation = events
        .i64s("realisation")
        .ok_or_else(|| missing("realisation"))?;
    let event_section = events.i64s("section").ok_or_else(|| missing("section"))?;
    let event_years = column(events, "years")?;
    // Interventions only: a speed restriction is not work on the track.
    let event_kind = events.strs("kind").ok_or_else(|| missing("kind"))?;
    let horizon = plan.scenario.horizon_years;
    for (&p, members) in &realisations {
        let name = &plan.policies[p].name;
        let final_mgt = groups
            .iter()
            .filter(|((q, _, _), _)| *q == p)
            .map(|(_, rows)| mgt[rows[0]])
            .fold(0.0, f64::max);
        let scopes: Vec<i64> = std::iter::once(-1)
            .chain(sections[&p].iter().copied())
            .collect();
        for scope in scopes {
            let mut first = Vec::new();
            let mut counts = Vec::new();
            let mut with_event = 0;
            for &r in members {
                let times: Vec<f64> = (0..events.rows())
                    .filter(|&e| {
                        event_policy[e] == *name
                            && event_realisation[e] == r
                            && event_kind[e] != "speed-restriction"
                            && (scope < 0 || event_section[e] == scope)
                    })
                    .map(|e| event_years[e])
                    .collect();
                if !times.is_empty() {
                    with_event += 1;
                }
                first.push(times.iter().copied().fold(horizon, f64::min));
                counts.push(times.len() as f64);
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
    Ok(rows.table())
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn percentiles_interpolate_between_order_statistics() {
        let values = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&values, 50.0), 3.0);
        assert!((percentile(&values, 10.0) - 1.4).abs() < 1e-12);
        assert!((percentile(&values, 90.0) - 4.6).abs() < 1e-12);
        assert_eq!(percentile(&[7.0], 90.0), 7.0);
    }
}
