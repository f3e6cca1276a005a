//! The policy comparison: one row per policy with the planners' figures, each figure's ratio to
//! a baseline policy and whether the difference is within the Monte-Carlo noise.
//!
//! **Noise.** Realisation r of every policy runs on the same random track (common random
//! numbers), so policies are compared *paired*: a bootstrap resamples realisation indices with
//! replacement (the same indices for every policy), recomputes every figure for the policy and
//! the baseline, and takes the 2.5 and 97.5 percentiles of the difference (a 95 % paired
//! bootstrap interval). A difference whose interval contains 0 is *within noise*. The resampling
//! stream is fixed (ChaCha8, labels "planner"/"bootstrap"), so the table is deterministic. With
//! fewer than two realisations there is no noise estimate: the interval is empty (NaN) and every
//! difference counts as within noise.
//!
//! Percentiles are Hyndman & Fan type 7, the same as `summary.parquet`.

use std::collections::BTreeMap;

use rand::RngExt;

use super::bands::Bands;
use super::run::Run;
use crate::engine::percentile;
use crate::error::{Error, Result};
use crate::maintenance::CostKind;
use crate::output::{Column, Table};
use crate::rng::{self, Label};

/// Comparison options.
#[derive(Debug, Clone)]
pub struct Options {
    /// The policy the others are divided by; default the first of the scenario.
    pub baseline: Option<String>,
    /// The quality bands the shares are counted in.
    pub bands: Bands,
    /// Bootstrap resamples for the noise intervals.
    pub resamples: usize,
}

/// What one realisation of one policy gave.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// Tamping events per km of route per year of horizon.
    pub tamping_per_km_year: f64,
    /// Years to each section's first intervention, censored at the horizon.
    pub first_years: Vec<f64>,
    /// Share of sections without an intervention over the horizon.
    pub untouched_share: f64,
    /// Route mean of the section SD D1 at the horizon (mm).
    pub sd_horizon_mm: f64,
    /// Share of section-cycles (cycles 1..N, equal lengths) in each band.
    pub band_shares: Vec<f64>,
    /// Largest ballast force anywhere over the horizon (kN).
    pub peak_ballast_kn: f64,
    /// Runs with the lateral channel: route mean of the section alignment SD D1 and the
    /// largest sleeper shift, both at the horizon (mm).
    pub lateral: Option<(f64, f64)>,
    /// Net present value of every cost over the horizon (`costs.parquet`, discounted), in
    /// total and per cost kind ([`CostKind::ALL`] order); 0 without unit costs.
    pub cost_npv: f64,
    /// The NPV per cost kind.
    pub cost_npv_by_kind: Vec<f64>,
    /// Runs with route segments: the mean of the section SD D1 at the horizon over each
    /// segment's sections ([`segment_labels`] order; mm).
    pub segment_sd_horizon_mm: Vec<f64>,
}

/// The run's segments in route order (first appearance in `cycles.parquet`), empty for a run
/// without segments.
pub fn segment_labels(run: &Run) -> Vec<String> {
    let mut labels: Vec<String> = Vec::new();
    for label in run.cycles.strs("segment").unwrap_or_default() {
        if !labels.contains(label) {
            labels.push(label.clone());
        }
    }
    labels
}

/// A segment label as part of a column name (letters, digits and underscores).
fn column_safe(label: &str) -> String {
    label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// One policy's row.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyRow {
    /// Policy name.
    pub policy: String,
    /// Each figure's value (mean or percentile, as its name says).
    pub values: Vec<f64>,
    /// Each value over the baseline's.
    pub ratios: Vec<f64>,
    /// Lower end of the bootstrap interval of the difference from the baseline.
    pub difference_low: Vec<f64>,
    /// Upper end of that interval.
    pub difference_high: Vec<f64>,
    /// Whether the interval contains 0 (the difference is within the Monte-Carlo noise).
    pub within_noise: Vec<bool>,
}

/// The comparison table.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The policy the others are compared with.
    pub baseline: String,
    /// Realisations per policy.
    pub realisations: usize,
    /// Bootstrap resamples of the intervals (0: none).
    pub resamples: usize,
    /// The quality bands of the shares.
    pub bands: Bands,
    /// Figure names (column names, unit last).
    pub figures: Vec<String>,
    /// One row per policy, the baseline first.
    pub rows: Vec<PolicyRow>,
}

/// Figure names, in the order `figures` computes them; `lateral` adds the alignment's,
/// `segments` the horizon SD of each segment (`segment_{label}_sd_d1_horizon_mean_mm`).
pub fn figure_names(bands: &Bands, lateral: bool, segments: &[String]) -> Vec<String> {
    let mut names: Vec<String> = [
        "tamping_mean_per_km_year",
        "tamping_p10_per_km_year",
        "tamping_p50_per_km_year",
        "tamping_p90_per_km_year",
        "first_intervention_p10_years",
        "first_intervention_p50_years",
        "first_intervention_p90_years",
        "sections_untouched_share",
        "sd_d1_horizon_mean_mm",
        "sd_d1_horizon_p10_mm",
        "sd_d1_horizon_p90_mm",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    names.extend(
        bands
            .names()
            .iter()
            .map(|b| format!("band_{}_share", b.replace('-', "_"))),
    );
    names.push("peak_ballast_force_mean_kn".into());
    names.push("peak_ballast_force_p90_kn".into());
    if lateral {
        names.push("sd_lateral_d1_horizon_mean_mm".into());
        names.push("max_lateral_shift_horizon_mean_mm".into());
    }
    for stat in ["mean", "p10", "p50", "p90"] {
        names.push(format!("cost_npv_{stat}"));
    }
    for kind in CostKind::ALL {
        names.push(format!("cost_npv_{}_mean", kind.as_str().replace('-', "_")));
    }
    for label in segments {
        names.push(format!(
            "segment_{}_sd_d1_horizon_mean_mm",
            column_safe(label)
        ));
    }
    names
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

fn sorted(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values
}

/// Every figure over a sample of realisations (in `figure_names` order).
pub fn figures(sample: &[&Outcome], bands: usize) -> Vec<f64> {
    let pick = |get: fn(&Outcome) -> f64| sorted(sample.iter().map(|o| get(o)).collect());
    let tamping = pick(|o| o.tamping_per_km_year);
    let first = sorted(
        sample
            .iter()
            .flat_map(|o| o.first_years.iter().copied())
            .collect(),
    );
    let sd = pick(|o| o.sd_horizon_mm);
    let ballast = pick(|o| o.peak_ballast_kn);
    let mut out = vec![
        mean(&tamping),
        percentile(&tamping, 10.0),
        percentile(&tamping, 50.0),
        percentile(&tamping, 90.0),
        percentile(&first, 10.0),
        percentile(&first, 50.0),
        percentile(&first, 90.0),
        mean(&pick(|o| o.untouched_share)),
        mean(&sd),
        percentile(&sd, 10.0),
        percentile(&sd, 90.0),
    ];
    for b in 0..bands {
        let shares: Vec<f64> = sample.iter().map(|o| o.band_shares[b]).collect();
        out.push(mean(&shares));
    }
    out.push(mean(&ballast));
    out.push(percentile(&ballast, 90.0));
    if sample.first().is_some_and(|o| o.lateral.is_some()) {
        let lateral = |k: usize| {
            let values: Vec<f64> = sample
                .iter()
                .filter_map(|o| o.lateral.map(|l| if k == 0 { l.0 } else { l.1 }))
                .collect();
            mean(&values)
        };
        out.push(lateral(0));
        out.push(lateral(1));
    }
    let npv = pick(|o| o.cost_npv);
    out.extend([
        mean(&npv),
        percentile(&npv, 10.0),
        percentile(&npv, 50.0),
        percentile(&npv, 90.0),
    ]);
    for k in 0..CostKind::ALL.len() {
        let kind: Vec<f64> = sample.iter().map(|o| o.cost_npv_by_kind[k]).collect();
        out.push(mean(&kind));
    }
    let segments = sample.first().map_or(0, |o| o.segment_sd_horizon_mm.len());
    for k in 0..segments {
        let sd: Vec<f64> = sample.iter().map(|o| o.segment_sd_horizon_mm[k]).collect();
        out.push(mean(&sd));
    }
    out
}

/// The NPV of one (policy, realisation)'s costs: in total and per kind.
type Npv = (f64, Vec<f64>);

/// Per (policy, realisation): the NPV of its costs in total and per kind (runs written before
/// costs existed have none: all 0).
fn cost_npvs(run: &Run) -> Result<BTreeMap<(String, i64), Npv>> {
    let mut out: BTreeMap<(String, i64), Npv> = BTreeMap::new();
    let Some(c) = &run.costs else {
        return Ok(out);
    };
    let file = "costs.parquet";
    let policy = run.column(c, file, "policy", Table::strs)?;
    let realisation = run.column(c, file, "realisation", Table::i64s)?;
    let kind = run.column(c, file, "kind", Table::strs)?;
    let discounted = run.column(c, file, "discounted_cost", Table::f64s)?;
    for row in 0..c.rows() {
        let entry = out
            .entry((policy[row].clone(), realisation[row]))
            .or_insert_with(|| (0.0, vec![0.0; CostKind::ALL.len()]));
        entry.0 += discounted[row];
        if let Some(k) = CostKind::ALL.iter().position(|k| k.as_str() == kind[row]) {
            entry.1[k] += discounted[row];
        }
    }
    Ok(out)
}

/// Per-policy, per-realisation outcomes (realisations ascending).
pub fn outcomes(run: &Run, bands: &Bands) -> Result<BTreeMap<String, BTreeMap<i64, Outcome>>> {
    let c = &run.cycles;
    let file = "cycles.parquet";
    let policy = run.column(c, file, "policy", Table::strs)?;
    let realisation = run.column(c, file, "realisation", Table::i64s)?;
    let cycle = run.column(c, file, "cycle", Table::i64s)?;
    let section = run.column(c, file, "section", Table::i64s)?;
    let sd = run.column(c, file, "sd_d1_mm", Table::f64s)?;
    let ballast = run.column(c, file, "peak_ballast_force_kn", Table::f64s)?;
    let (start, end) = (
        run.column(c, file, "start_m", Table::f64s)?,
        run.column(c, file, "end_m", Table::f64s)?,
    );
    // Route and segment means weigh each section by its length (segments may give sections of
    // their own length).
    let length = |i: usize| end[i] - start[i];
    let weighted = |rows: &mut dyn Iterator<Item = usize>, value: &dyn Fn(usize) -> f64| {
        let (sum, total) = rows.fold((0.0, 0.0), |(sum, total), i| {
            (sum + length(i) * value(i), total + length(i))
        });
        if total > 0.0 { sum / total } else { f64::NAN }
    };
    let lateral_sd = c.f64s("sd_lateral_d1_mm");
    let labels = segment_labels(run);
    let segment = c.strs("segment").unwrap_or_default();
    let lateral_shift = c.f64s("max_lateral_shift_mm");
    let mut groups: BTreeMap<(String, i64), Vec<usize>> = BTreeMap::new();
    for row in 0..c.rows() {
        groups
            .entry((policy[row].clone(), realisation[row]))
            .or_default()
            .push(row);
    }
    let e = &run.events;
    let file = "events.parquet";
    let event_policy = run.column(e, file, "policy", Table::strs)?;
    let event_realisation = run.column(e, file, "realisation", Table::i64s)?;
    let event_section = run.column(e, file, "section", Table::i64s)?;
    let event_years = run.column(e, file, "years", Table::f64s)?;
    let event_kind = run.column(e, file, "kind", Table::strs)?;
    let mut events: BTreeMap<(String, i64), Vec<usize>> = BTreeMap::new();
    for row in 0..e.rows() {
        events
            .entry((event_policy[row].clone(), event_realisation[row]))
            .or_default()
            .push(row);
    }
    let horizon = run.scenario.horizon_years;
    let exposure = run.route_km() * horizon;
    let npvs = cost_npvs(run)?;
    let mut out: BTreeMap<String, BTreeMap<i64, Outcome>> = BTreeMap::new();
    for ((name, r), rows) in &groups {
        let last = rows.iter().map(|&i| cycle[i]).max().unwrap_or(0);
        let at_horizon = || rows.iter().copied().filter(|&i| cycle[i] == last);
        let segment_sd_horizon_mm = labels
            .iter()
            .map(|label| {
                weighted(&mut at_horizon().filter(|&i| segment[i] == *label), &|i| {
                    sd[i]
                })
            })
            .collect();
        // Shares of section length over the cycles after the start.
        let mut counts = vec![0.0; bands.bands.len()];
        let mut cycled = 0.0;
        for &i in rows.iter().filter(|&&i| cycle[i] >= 1) {
            counts[bands.classify(sd[i])] += length(i);
            cycled += length(i);
        }
        let sections: std::collections::BTreeSet<i64> = rows.iter().map(|&i| section[i]).collect();
        // Interventions only: a speed restriction is not work on the track.
        let mine: Vec<usize> = events
            .get(&(name.clone(), *r))
            .cloned()
            .unwrap_or_default()
            .into_iter()
            .filter(|&j| event_kind[j] != "speed-restriction")
            .collect();
        let first_years: Vec<f64> = sections
            .iter()
            .map(|&s| {
                mine.iter()
                    .filter(|&&j| event_section[j] == s)
                    .map(|&j| event_years[j])
                    .fold(horizon, f64::min)
            })
            .collect();
        let touched: std::collections::BTreeSet<i64> =
            mine.iter().map(|&j| event_section[j]).collect();
        let touched_m: f64 = at_horizon()
            .filter(|i| touched.contains(&section[*i]))
            .map(length)
            .sum();
        let route_m: f64 = at_horizon().map(length).sum();
        let (cost_npv, cost_npv_by_kind) = npvs
            .get(&(name.clone(), *r))
            .cloned()
            .unwrap_or_else(|| (0.0, vec![0.0; CostKind::ALL.len()]));
        let tampings = mine.iter().filter(|&&j| event_kind[j] == "tamping").count();
        let outcome = Outcome {
            tamping_per_km_year: tampings as f64 / exposure,
            untouched_share: if route_m > 0.0 {
                1.0 - touched_m / route_m
            } else {
                1.0
            },
            first_years,
            sd_horizon_mm: weighted(&mut at_horizon(), &|i| sd[i]),
            band_shares: counts
                .iter()
                .map(|&k| if cycled > 0.0 { k / cycled } else { 0.0 })
                .collect(),
            peak_ballast_kn: rows.iter().map(|&i| ballast[i]).fold(0.0, f64::max),
            cost_npv,
            cost_npv_by_kind,
            segment_sd_horizon_mm,
            lateral: lateral_sd.zip(lateral_shift).map(|(sd, shift)| {
                (
                    weighted(&mut at_horizon(), &|i| sd[i]),
                    at_horizon().map(|i| shift[i]).fold(0.0, f64::max),
                )
            }),
        };
        out.entry(name.clone()).or_default().insert(*r, outcome);
    }
    Ok(out)
}

/// Compares every policy of a run with the baseline.
pub fn compare(run: &Run, options: &Options) -> Result<Comparison> {
    let policies = run.policies();
    let baseline = options
        .baseline
        .clone()
        .or_else(|| policies.first().cloned())
        .ok_or_else(|| Error::input("the run has no policies"))?;
    if !policies.contains(&baseline) {
        return Err(Error::input(format!(
            "baseline {baseline}: not a policy of {}; known: {}",
            run.dir.display(),
            policies.join(", ")
        )));
    }
    let all = outcomes(run, &options.bands)?;
    let realisations: Vec<i64> = all
        .get(&baseline)
        .map(|m| m.keys().copied().collect())
        .unwrap_or_default();
    let mut samples: Vec<Vec<&Outcome>> = Vec::new();
    for name in &policies {
        let mine = all.get(name);
        let keys: Vec<i64> = mine
            .map(|m| m.keys().copied().collect())
            .unwrap_or_default();
        if keys != realisations || keys.is_empty() {
            return Err(Error::input(format!(
                "{}: policy '{name}' has realisations {keys:?}, the baseline '{baseline}' {realisations:?}; \
                 a paired comparison needs the same ones (merge all shards first)",
                run.dir.join("cycles.parquet").display()
            )));
        }
        samples.push(mine.map(|m| m.values().collect()).unwrap_or_default());
    }
    let bands = options.bands.bands.len();
    let base = policies.iter().position(|p| *p == baseline).unwrap_or(0);
    let values: Vec<Vec<f64>> = samples.iter().map(|s| figures(s, bands)).collect();
    let intervals = bootstrap(&samples, base, bands, options.resamples);
    let rows = policies
        .iter()
        .enumerate()
        .map(|(p, name)| {
            let (low, high) = &intervals[p];
            PolicyRow {
                policy: name.clone(),
                ratios: values[p]
                    .iter()
                    .zip(&values[base])
                    .map(|(&v, &b)| ratio(v, b))
                    .collect(),
                within_noise: low
                    .iter()
                    .zip(high)
                    .map(|(&l, &h)| !(l > 0.0 || h < 0.0))
                    .collect(),
                difference_low: low.clone(),
                difference_high: high.clone(),
                values: values[p].clone(),
            }
        })
        .collect();
    Ok(Comparison {
        baseline,
        realisations: realisations.len(),
        resamples: options.resamples,
        bands: options.bands.clone(),
        figures: figure_names(
            &options.bands,
            run.cycles.f64s("sd_lateral_d1_mm").is_some(),
            &segment_labels(run),
        ),
        rows,
    })
}

/// `value / baseline`; 1 when both are zero (no difference), NaN when only the baseline is.
pub fn ratio(value: f64, baseline: f64) -> f64 {
    if baseline != 0.0 {
        value / baseline
    } else if value == 0.0 {
        1.0
    } else {
        f64::NAN
    }
}

type Interval = (Vec<f64>, Vec<f64>);

/// 95 % paired bootstrap intervals of (policy - baseline) for every policy and figure.
fn bootstrap(
    samples: &[Vec<&Outcome>],
    base: usize,
    bands: usize,
    resamples: usize,
) -> Vec<Interval> {
    let n = samples[base].len();
    let figures_count = figures(&samples[base], bands).len();
    if n < 2 || resamples == 0 {
        let empty = vec![f64::NAN; figures_count];
        return vec![(empty.clone(), empty); samples.len()];
    }
    let mut rng = rng::stream(0, &[Label::Text("planner"), Label::Text("bootstrap")]);
    let mut differences = vec![vec![Vec::with_capacity(resamples); figures_count]; samples.len()];
    for _ in 0..resamples {
        let picks: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
        let draw = |p: usize| -> Vec<f64> {
            let sample: Vec<&Outcome> = picks.iter().map(|&i| samples[p][i]).collect();
            figures(&sample, bands)
        };
        let reference = draw(base);
        for (p, per_policy) in differences.iter_mut().enumerate() {
            let mine = if p == base {
                reference.clone()
            } else {
                draw(p)
            };
            for (f, list) in per_policy.iter_mut().enumerate() {
                list.push(mine[f] - reference[f]);
            }
        }
    }
    differences
        .into_iter()
        .map(|per_policy| {
            let (low, high): (Vec<f64>, Vec<f64>) = per_policy
                .into_iter()
                .map(|list| {
                    let list = sorted(list);
                    (percentile(&list, 2.5), percentile(&list, 97.5))
                })
                .unzip();
            (low, high)
        })
        .collect()
}

impl Comparison {
    /// The table written to Parquet/CSV/XLSX: `policy`, `is_baseline`, `realisations`, then per
    /// figure the value, `_ratio`, `_diff_low`, `_diff_high` (95 % paired bootstrap interval of
    /// the difference to the baseline, in the figure's unit) and `_within_noise`.
    pub fn table(&self) -> Table {
        let n = self.rows.len();
        let mut table = Table::new()
            .with(
                "policy",
                Column::Str(self.rows.iter().map(|r| r.policy.clone()).collect()),
            )
            .with(
                "is_baseline",
                Column::Bool(
                    self.rows
                        .iter()
                        .map(|r| r.policy == self.baseline)
                        .collect(),
                ),
            )
            .with(
                "realisations",
                Column::I64(vec![self.realisations as i64; n]),
            );
        for (f, name) in self.figures.iter().enumerate() {
            let f64s = |get: fn(&PolicyRow) -> &Vec<f64>| {
                Column::F64(self.rows.iter().map(|r| get(r)[f]).collect())
            };
            table.push(name.clone(), f64s(|r| &r.values));
            table.push(format!("{name}_ratio"), f64s(|r| &r.ratios));
            table.push(format!("{name}_diff_low"), f64s(|r| &r.difference_low));
            table.push(format!("{name}_diff_high"), f64s(|r| &r.difference_high));
            table.push(
                format!("{name}_within_noise"),
                Column::Bool(self.rows.iter().map(|r| r.within_noise[f]).collect()),
            );
        }
        table
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(tamping: f64, sd: f64) -> Outcome {
        Outcome {
            tamping_per_km_year: tamping,
            first_years: vec![1.0, 4.0],
            untouched_share: 0.5,
            sd_horizon_mm: sd,
            band_shares: vec![0.75, 0.25],
            peak_ballast_kn: 60.0,
            lateral: None,
            cost_npv: 0.0,
            cost_npv_by_kind: vec![0.0; CostKind::ALL.len()],
            segment_sd_horizon_mm: vec![sd, 2.0 * sd],
        }
    }

    #[test]
    fn ratios_handle_zero_baselines() {
        assert_eq!(ratio(3.0, 3.0), 1.0);
        assert_eq!(ratio(0.0, 0.0), 1.0);
        assert!(ratio(1.0, 0.0).is_nan());
        assert_eq!(ratio(3.0, 2.0), 1.5);
    }

    #[test]
    fn paired_bootstrap_separates_a_shift_from_noise() {
        // Large realisation-to-realisation spread, but policy 1 is always 0.1 above the
        // baseline in the same realisation: paired, that shift is far outside the noise.
        let base: Vec<Outcome> = (0..10).map(|r| outcome(r as f64, 1.0)).collect();
        let shifted: Vec<Outcome> = (0..10).map(|r| outcome(r as f64 + 0.1, 1.0)).collect();
        let samples = vec![base.iter().collect(), shifted.iter().collect()];
        let intervals = bootstrap(&samples, 0, 2, 500);
        let (low, high) = &intervals[1];
        assert!(low[0] > 0.0 && (low[0] - 0.1).abs() < 1e-9 && (high[0] - 0.1).abs() < 1e-9);
        // SD at the horizon is identical: zero difference, within noise.
        assert_eq!((low[8], high[8]), (0.0, 0.0));
        assert_eq!(intervals[0].0, vec![0.0; low.len()]);
        // Deterministic.
        assert_eq!(bootstrap(&samples, 0, 2, 500), intervals);
    }

    #[test]
    fn unpaired_noise_contains_zero() {
        // Policy 1's values are a shuffled copy of the baseline's: no systematic difference in
        // the mean, so its interval should contain 0.
        let base: Vec<Outcome> = (0..12).map(|r| outcome(r as f64, 1.0)).collect();
        let shuffled: Vec<Outcome> = (0..12)
            .map(|r| outcome(((r * 5) % 12) as f64, 1.0))
            .collect();
        let samples = vec![base.iter().collect(), shuffled.iter().collect()];
        let (low, high) = &bootstrap(&samples, 0, 2, 500)[1];
        assert!(low[0] < 0.0 && high[0] > 0.0, "{} {}", low[0], high[0]);
    }

    #[test]
    fn figures_follow_the_names() {
        let bands = Bands::en13848_5(100.0, 0.5).unwrap();
        let sample = [outcome(2.0, 1.5), outcome(4.0, 2.5)];
        let refs: Vec<&Outcome> = sample.iter().collect();
        let values = figures(&refs, 2);
        let names = figure_names(&bands, false, &["deck".into(), "soft bank".into()]);
        assert_eq!(values.len(), names.len());
        let get = |n: &str| values[names.iter().position(|m| m == n).unwrap()];
        assert_eq!(get("tamping_mean_per_km_year"), 3.0);
        assert_eq!(get("tamping_p50_per_km_year"), 3.0);
        assert_eq!(get("first_intervention_p50_years"), 2.5);
        assert_eq!(get("sd_d1_horizon_mean_mm"), 2.0);
        assert_eq!(get("band_below_alert_share"), 0.75);
        assert_eq!(get("segment_deck_sd_d1_horizon_mean_mm"), 2.0);
        assert_eq!(get("segment_soft_bank_sd_d1_horizon_mean_mm"), 4.0);
    }
}
