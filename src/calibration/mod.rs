//! Calibration of a scenario to a route's recorded geometry history (`trackdet calibrate`):
//! the settlement parameters that make the engine reproduce the section SDs the recording car
//! measured, as a Bayesian posterior by ABC-SMC ([`abc`]) with the engine itself as the forward
//! model (in process, [`engine::Plan::run_item`]). The method, its distance and what limits
//! identifiability: docs/calibration.md.
//!
//! A candidate parameter vector is written into the scenario ([`Parameter::set`]), the scenario
//! is planned as `trackdet run` plans it, and `realisations` forward runs of the chosen policy
//! give the simulated section SDs at the recorded times; the distance is the RMS difference
//! of their mean from the record. Each candidate's runs use the seed drawn from its own stream
//! (seed, "calibration", "generation", g, "candidate", j, "forward"), so a calibration is a
//! pure function of scenario, history, settings and seed.
//!
//! Owns the parameters, the history file and the calibration record's numbers; depends on
//! `engine`, `scenario` and `output`. Never prints (progress goes to an [`Observer`]).

pub mod abc;
pub mod history;
mod parameters;

pub use history::{History, Record, Section};
pub use parameters::{PARAMETERS, Parameter, Prior};

use std::sync::atomic::{AtomicUsize, Ordering};

use rand::RngExt;
use rayon::prelude::*;

use crate::deterioration::Outcome;
use crate::engine::{self, Item, Observer, Plan};
use crate::error::{Error, Result};
use crate::maintenance::{Action, RecordedWork};
use crate::rng::{self, Label};
use crate::scenario::{Calibration, Posterior, Scenario};

/// The method's name in `[calibration]`.
pub const METHOD: &str = "abc-smc";

/// Each generation's tolerance: this quantile of the previous population's distances.
pub const QUANTILE: f64 = 0.5;

/// What to calibrate.
#[derive(Debug, Clone)]
pub struct Request {
    /// The scenario to fit (validated) and its file name for messages.
    pub scenario: Scenario,
    /// The scenario's file name, for messages.
    pub file: String,
    /// Index of the policy whose traffic and maintenance run.
    pub policy: usize,
    /// The parameters to fit, each with its prior.
    pub parameters: Vec<Parameter>,
    /// The recorded section SDs.
    pub history: History,
    /// The history file as given (recorded in `[calibration]`).
    pub history_file: String,
    /// The work done on the route (`--events`), replayed in every forward run instead of the
    /// policy's decisions; `None`: the policy decides.
    pub events: Option<Events>,
    /// Forward realisations per candidate.
    pub realisations: u64,
    /// At most this many forward runs (engine items) in all.
    pub budget_runs: u64,
    /// Base seed of the calibration's streams.
    pub seed: u64,
}

/// An events file's recorded work, with the file as given and its SHA-256.
#[derive(Debug, Clone)]
pub struct Events {
    /// The work, one entry per row.
    pub work: Vec<RecordedWork>,
    /// The file as given (recorded in `[calibration]`).
    pub file: String,
    /// SHA-256 of the file's bytes (hex).
    pub sha256: String,
}

/// A calibration's result.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The scenario with the posterior means written in and its `[calibration]` record.
    pub scenario: Scenario,
    /// The ABC-SMC result: posterior sample and cost.
    pub fit: abc::Fit,
    /// Forward runs that failed (a track the traffic could not run over): rejected candidates.
    pub failed_runs: usize,
}

/// The scenario's sections (as the engine's section rows give them).
pub fn sections(scenario: &Scenario) -> Result<Vec<Section>> {
    let route = &scenario.route;
    let ranges = scenario.section_ranges()?;
    Ok(ranges
        .iter()
        .map(|&(a, b)| Section {
            start_m: a as f64 * route.dx_m,
            end_m: b as f64 * route.dx_m,
        })
        .collect())
}

impl Events {
    /// Checks that policy `policy` of `scenario` can carry the work out: it has maintenance
    /// (the recovery model), and a renewal SD where the record holds renewals. Messages name
    /// the file, the row and the policy's key.
    pub fn check(&self, scenario: &Scenario, policy: usize) -> Result<()> {
        let name = &scenario.policies[policy].name;
        let Some(maintenance) = &scenario.policies[policy].maintenance else {
            return Err(Error::input(format!(
                "{}: replaying recorded work needs policy '{name}' to have a [policy.maintenance] \
                 (its recovery model gives the SD after each tamping)",
                self.file
            )));
        };
        match self.work.iter().position(|w| w.action == Action::Renew) {
            Some(row) if !maintenance.renews() => Err(Error::input(format!(
                "{}: row {}, column kind: a renewal needs policy '{name}' to have \
                 maintenance.renewal = {{ kind = \"renew\", sd_after_mm = ... }} (the SD after \
                 renewal)",
                self.file,
                row + 1
            ))),
            _ => Ok(()),
        }
    }
}

/// The index of the policy named `name` (default: the first policy).
pub fn policy_index(scenario: &Scenario, name: Option<&str>, file: &str) -> Result<usize> {
    let Some(name) = name else {
        return Ok(0);
    };
    scenario
        .policies
        .iter()
        .position(|p| p.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = scenario.policies.iter().map(|p| p.name.as_str()).collect();
            Error::input(format!(
                "{file} has no policy named '{name}'; its policies: {}",
                names.join(", ")
            ))
        })
}

/// Particles per population for a number of candidate evaluations: a sixteenth of them, so
/// the budget holds the prior population and four or more generations, each costing two or
/// more populations' worth of candidates as the acceptance falls (5 to 200).
pub fn particles(evaluations: usize) -> usize {
    (evaluations / 16).clamp(5, 200)
}

/// Runs the calibration, telling `observer` the forward runs done of the budget.
pub fn calibrate(request: &Request, observer: &dyn Observer) -> Result<Calibrated> {
    let r = request.realisations.max(1);
    for parameter in &request.parameters {
        parameter.check(
            &request.scenario,
            request.policy,
            &request.file,
            request.events.as_ref(),
        )?;
    }
    // The forecast at the fitted values takes one candidate's runs.
    let evaluations = (request.budget_runs / r).saturating_sub(1) as usize;
    let settings = abc::Settings {
        particles: particles(evaluations),
        quantile: QUANTILE,
        max_evaluations: evaluations,
        seed: request.seed,
    };
    let priors: Vec<Prior> = request.parameters.iter().map(|p| p.prior()).collect();
    let total = request.budget_runs as usize;
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    observer.started(total, 0);
    let model = |candidates: &[abc::Candidate]| -> Result<Vec<f64>> {
        let scenarios = candidates
            .iter()
            .map(|c| {
                let values = natural(&priors, &c.z);
                let mut path = c.path().to_vec();
                path.push(Label::Text("forward"));
                self::candidate(request, &values, rng::stream(request.seed, &path).random())
            })
            .collect::<Vec<_>>();
        let runs = forward_runs(request, &scenarios, &|| {
            observer.progressed(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        })?;
        failed.fetch_add(
            runs.iter().filter(|r| r.is_none()).count(),
            Ordering::Relaxed,
        );
        Ok(runs
            .chunks(r as usize)
            .map(|chunk| distance(chunk, &request.history.records))
            .collect())
    };
    let fit = abc::run(&priors, &settings, &model, &|_, _, _| {})?;
    let posteriors = posteriors(&request.parameters, &priors, &fit);
    let means: Vec<f64> = posteriors.iter().map(|p| p.mean).collect();
    let mut fitted = self::candidate(
        request,
        &means,
        rng::stream(
            request.seed,
            &[Label::Text("calibration"), Label::Text("fit")],
        )
        .random(),
    );
    let runs = forward_runs(request, std::slice::from_ref(&fitted), &|| {
        observer.progressed(done.fetch_add(1, Ordering::Relaxed) + 1, total);
    })?;
    observer.finished();
    // None: the forecast at the posterior means could not complete (reported, not an error:
    // the posterior itself stands).
    let (rmse_mm, bias_mm) = misfit(&runs, &request.history.records).unzip();
    // The fitted scenario keeps the original's seed and realisations.
    fitted.seed = request.scenario.seed;
    fitted.realisations = request.scenario.realisations;
    let posterior = |wanted: Parameter| {
        request
            .parameters
            .iter()
            .position(|p| *p == wanted)
            .map(|i| posteriors[i].clone())
    };
    fitted.calibration = Some(Calibration {
        method: METHOD.into(),
        policy: request.scenario.policies[request.policy].name.clone(),
        particles: settings.particles as u64,
        quantile: settings.quantile,
        generations: fit.population.generation,
        posterior_particles: fit.population.z.len() as u64,
        tolerance_mm: fit.population.tolerance,
        realisations: r,
        budget_runs: request.budget_runs,
        forward_runs: (fit.evaluations as u64 + 1) * r,
        seed: request.seed,
        history: request.history_file.clone(),
        history_sha256: request.history.sha256.clone(),
        events: request.events.as_ref().map(|e| e.file.clone()),
        events_sha256: request.events.as_ref().map(|e| e.sha256.clone()),
        rmse_mm,
        bias_mm,
        settlement_scale: posterior(Parameter::SettlementScale),
        variability_cov: posterior(Parameter::VariabilityCov),
        memory_fraction: posterior(Parameter::MemoryFraction),
        recovery_intercept_mm: posterior(Parameter::RecoveryInterceptMm),
        recovery_slope: posterior(Parameter::RecoverySlope),
    });
    Ok(Calibrated {
        scenario: fitted,
        fit,
        failed_runs: failed.load(Ordering::Relaxed),
    })
}

/// The values of sampling coordinates.
fn natural(priors: &[Prior], z: &[f64]) -> Vec<f64> {
    priors.iter().zip(z).map(|(p, z)| p.value(*z)).collect()
}

/// The request's scenario with `values` written in, `seed` and the request's realisations.
fn candidate(request: &Request, values: &[f64], seed: u64) -> Scenario {
    let mut scenario = request.scenario.clone();
    for (parameter, value) in request.parameters.iter().zip(values) {
        parameter.set(&mut scenario, request.policy, *value);
    }
    scenario.seed = seed;
    scenario.realisations = request.realisations.max(1);
    scenario.calibration = None;
    scenario
}

/// The simulated section SDs at the records for every (scenario, realisation), scenario-major
/// (`None`: the run could not complete: the traffic could not run over the track). Runs in
/// parallel on rayon; `tick` is called per finished run.
fn forward_runs(
    request: &Request,
    scenarios: &[Scenario],
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<Option<Vec<f64>>>> {
    let plans = scenarios
        .iter()
        .map(|s| {
            let mut plan = engine::plan(s.clone(), &request.file)?;
            if let Some(events) = &request.events {
                plan.policies[request.policy].settings.replay = events.work.clone();
            }
            Ok(plan)
        })
        .collect::<Result<Vec<Plan>>>()?;
    let r = request.realisations.max(1);
    let items: Vec<(usize, u64)> = (0..plans.len())
        .flat_map(|c| (0..r).map(move |k| (c, k)))
        .collect();
    items
        .par_iter()
        .map(|&(c, realisation)| {
            let item = Item {
                policy: request.policy,
                realisation,
            };
            let result = match plans[c].run_item(item) {
                Ok(outcome) => Ok(Some(sds_at(&outcome, &request.history.records))),
                Err(Error::Numerics(_) | Error::Divergence { .. }) => Ok(None),
                Err(e) => Err(e),
            };
            tick();
            result
        })
        .collect()
}

/// A run's section SD (mm) at each record: the inspection or cycle-end value at the recorded
/// time (an inspection when both), else linear in time between the nearest two.
pub fn sds_at(outcome: &Outcome, records: &[Record]) -> Vec<f64> {
    let sections = outcome
        .rows
        .iter()
        .map(|r| r.section)
        .max()
        .map_or(0, |m| m + 1);
    // Per section, (years, inspection?, sd_mm) sorted by time, inspections after rows.
    let mut series: Vec<Vec<(f64, bool, f64)>> = vec![Vec::new(); sections];
    for row in &outcome.rows {
        series[row.section].push((row.years, false, 1e3 * row.quality.sd_d1_m));
    }
    for inspection in &outcome.inspections {
        if let Some(s) = series.get_mut(inspection.section) {
            s.push((inspection.years, true, inspection.condition.sd_mm));
        }
    }
    for s in &mut series {
        s.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }
    records
        .iter()
        .map(|record| {
            let Some(s) = series.get(record.section).filter(|s| !s.is_empty()) else {
                return f64::NAN;
            };
            interpolate(s, record.years)
        })
        .collect()
}

fn interpolate(series: &[(f64, bool, f64)], years: f64) -> f64 {
    const SAME_YEARS: f64 = 1e-6;
    if let Some(exact) = series
        .iter()
        .rev()
        .find(|(t, ..)| (t - years).abs() <= SAME_YEARS)
    {
        return exact.2;
    }
    let after = series.partition_point(|(t, ..)| *t < years);
    match (after.checked_sub(1).map(|i| series[i]), series.get(after)) {
        (Some((t0, _, a)), Some(&(t1, _, b))) => a + (b - a) * (years - t0) / (t1 - t0),
        (Some((.., a)), None) => a,
        (None, Some(&(.., b))) => b,
        (None, None) => f64::NAN,
    }
}

/// The mean over completed realisations of the simulated SDs at each record (`None` when no
/// realisation completed).
fn mean_sds(runs: &[Option<Vec<f64>>], records: usize) -> Option<Vec<f64>> {
    let done: Vec<&Vec<f64>> = runs.iter().flatten().collect();
    if done.is_empty() || done.len() < runs.len() {
        return None;
    }
    Some(
        (0..records)
            .map(|i| done.iter().map(|r| r[i]).sum::<f64>() / done.len() as f64)
            .collect(),
    )
}

/// The ABC distance of one candidate (docs/calibration.md §3). A section's
/// initial SD is its random profile's, not the parameters', and persists through its record
/// as an offset: each section with two or more records is compared by its change since its
/// first record (simulated minus recorded), a section with one record by its level. The
/// distance is the RMS of these residuals (mm); infinite when a run failed.
pub fn distance(runs: &[Option<Vec<f64>>], records: &[Record]) -> f64 {
    let Some(mean) = mean_sds(runs, records.len()) else {
        return f64::INFINITY;
    };
    let residual: Vec<f64> = mean
        .iter()
        .zip(records)
        .map(|(m, r)| m - r.sd_d1_mm)
        .collect();
    let mut first: Vec<Option<usize>> = Vec::new();
    let mut count: Vec<usize> = Vec::new();
    for (k, record) in records.iter().enumerate() {
        if first.len() <= record.section {
            first.resize(record.section + 1, None);
            count.resize(record.section + 1, 0);
        }
        count[record.section] += 1;
        let earliest = first[record.section].is_none_or(|f| record.years < records[f].years);
        if earliest {
            first[record.section] = Some(k);
        }
    }
    let used: Vec<(f64, f64)> = records
        .iter()
        .enumerate()
        .filter_map(|(k, record)| {
            let base = first[record.section].expect("every record's section has a first");
            match count[record.section] {
                1 => Some((record.years, residual[k])),
                _ if k == base => None,
                _ => Some((record.years, residual[k] - residual[base])),
            }
        })
        .collect();
    let n = used.len() as f64;
    let rms = (used.iter().map(|(_, e)| e * e).sum::<f64>() / n).sqrt();
    if rms.is_finite() { rms } else { f64::INFINITY }
}

/// (RMS, mean) of (mean simulated - recorded) section SD over the records, mm.
fn misfit(runs: &[Option<Vec<f64>>], records: &[Record]) -> Option<(f64, f64)> {
    let mean = mean_sds(runs, records.len())?;
    let n = records.len() as f64;
    let residuals: Vec<f64> = mean
        .iter()
        .zip(records)
        .map(|(m, r)| m - r.sd_d1_mm)
        .collect();
    let rmse = (residuals.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    let bias = residuals.iter().sum::<f64>() / n;
    rmse.is_finite().then_some((rmse, bias))
}

/// Weighted mean and 5 % / 95 % quantiles of each parameter in the final population.
fn posteriors(parameters: &[Parameter], priors: &[Prior], fit: &abc::Fit) -> Vec<Posterior> {
    let w = &fit.population.weights;
    parameters
        .iter()
        .enumerate()
        .map(|(k, _)| {
            let values: Vec<f64> = fit
                .population
                .z
                .iter()
                .map(|z| priors[k].value(z[k]))
                .collect();
            Posterior {
                mean: values.iter().zip(w).map(|(v, w)| v * w).sum(),
                p05: abc::weighted_quantile(&values, w, 0.05),
                p95: abc::weighted_quantile(&values, w, 0.95),
                prior_min: priors[k].min,
                prior_max: priors[k].max,
                prior: if priors[k].log {
                    "log-uniform"
                } else {
                    "uniform"
                }
                .into(),
            }
        })
        .collect()
}

/// Pairs of parameters the posterior cannot separate: a weighted correlation beyond 0.7 in
/// magnitude means the record constrains a combination of them (e.g. a short history that
/// fixes the growth rate of the SD but not how it splits between the settlement scale and the
/// ballast variability). One note per such pair.
pub fn tradeoffs(parameters: &[Parameter], fit: &abc::Fit) -> Vec<String> {
    let w = &fit.population.weights;
    let column = |k: usize| -> Vec<f64> { fit.population.z.iter().map(|z| z[k]).collect() };
    let mut notes = Vec::new();
    for a in 0..parameters.len() {
        for b in a + 1..parameters.len() {
            let (x, y) = (column(a), column(b));
            let mean = |v: &[f64]| v.iter().zip(w).map(|(v, w)| v * w).sum::<f64>();
            let (mx, my) = (mean(&x), mean(&y));
            let cov: f64 = (0..x.len()).map(|i| w[i] * (x[i] - mx) * (y[i] - my)).sum();
            let vx: f64 = (0..x.len()).map(|i| w[i] * (x[i] - mx).powi(2)).sum();
            let vy: f64 = (0..x.len()).map(|i| w[i] * (y[i] - my).powi(2)).sum();
            let rho = cov / (vx * vy).sqrt();
            if rho.abs() > 0.7 {
                notes.push(format!(
                    "{} and {} trade off (posterior correlation {rho:+.2}): the history fixes a \
                     combination of them, not each",
                    parameters[a].name(),
                    parameters[b].name()
                ));
            }
        }
    }
    notes
}
