//! ABC-SMC: approximate Bayesian computation by sequential Monte Carlo over a population of
//! weighted particles (Toni et al. 2009, J. R. Soc. Interface 6:187-202, algorithm "ABC SMC";
//! importance weights and the kernel of twice the weighted variance from Beaumont et al. 2009,
//! Biometrika 96:983-990; the tolerance set adaptively from the previous population's
//! distances, after Del Moral, Doucet & Jasra 2012, Stat. Comput. 22:1009-1020, here as its
//! `quantile`). docs/calibration.md gives the algorithm step by step.
//!
//! Written by hand: no maintained Rust crate fits (fugue-ppl's ABC runs its own model monad,
//! not an external stochastic simulator batched in parallel; none of the other ABC tools is
//! Rust). Works in each prior's sampling coordinate (ln of the value for a log-uniform prior),
//! where every prior is uniform, so the prior density cancels in the weights.
//!
//! **Determinism.** Candidate j of generation g draws from the stream (seed, "calibration",
//! "generation", g, "candidate", j): its ancestor, its perturbation and (through the model) its
//! forward runs. Candidates are evaluated in batches (in parallel by the model) and accepted in
//! index order, so the result never depends on thread order or count.

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};

use super::parameters::Prior;
use crate::error::{Error, Result};
use crate::rng::{self, Label};

/// Settings of one ABC-SMC fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Particles per population (also the batch of candidates evaluated together).
    pub particles: usize,
    /// Each generation's tolerance: this quantile of the previous population's distances.
    pub quantile: f64,
    /// At most this many candidates are evaluated (the forward-run budget / realisations).
    pub max_evaluations: usize,
    /// Base seed of every stream (candidate paths hang off it).
    pub seed: u64,
}

/// One proposed parameter vector, in the sampling coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The generation it was proposed for (0 = drawn from the prior).
    pub generation: u64,
    /// Its index within the generation's proposals.
    pub index: u64,
    /// The parameter vector in sampling coordinates (ln for log-uniform priors).
    pub z: Vec<f64>,
}

impl Candidate {
    /// The labelled path of this candidate's random streams (suffix it with a purpose).
    pub fn path(&self) -> [Label<'static>; 5] {
        [
            Label::Text("calibration"),
            Label::Text("generation"),
            Label::Number(self.generation),
            Label::Text("candidate"),
            Label::Number(self.index),
        ]
    }
}

/// A weighted population of accepted particles (the last may hold fewer than `particles`
/// when the budget ran out during its generation).
#[derive(Debug, Clone, PartialEq)]
pub struct Population {
    /// The generation it is the result of.
    pub generation: u64,
    /// Distance every particle is within.
    pub tolerance: f64,
    /// The particles, in sampling coordinates.
    pub z: Vec<Vec<f64>>,
    /// Normalised importance weights.
    pub weights: Vec<f64>,
    /// Each particle's distance to the record (mm).
    pub distances: Vec<f64>,
}

impl Population {
    /// Effective sample size of the weights, 1 / sum w^2.
    pub fn effective_size(&self) -> f64 {
        1.0 / self.weights.iter().map(|w| w * w).sum::<f64>()
    }
}

/// The result: the final population and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The last population: the posterior sample.
    pub population: Population,
    /// Candidates evaluated (each is one model call).
    pub evaluations: usize,
    /// Candidates evaluated for a generation the budget cut short with fewer than half a
    /// population accepted (not used).
    pub unused: usize,
}

/// Runs ABC-SMC. `model` returns the distance of each candidate of a batch (in order; NaN or
/// infinity rejects it); `progress` hears (evaluations so far, generation, tolerance).
pub fn run(
    priors: &[Prior],
    settings: &Settings,
    model: &dyn Fn(&[Candidate]) -> Result<Vec<f64>>,
    progress: &dyn Fn(usize, u64, f64),
) -> Result<Fit> {
    let p = settings.particles;
    if p < 2 || settings.max_evaluations < p {
        return Err(Error::input(format!(
            "budget_runs: room for {} candidate evaluations; ABC-SMC needs at least {} (one \
             population of {p} particles drawn from the prior)",
            settings.max_evaluations,
            p.max(2)
        )));
    }
    let bounds: Vec<(f64, f64)> = priors.iter().map(Prior::bounds).collect();
    let first: Vec<Candidate> = (0..p as u64)
        .map(|j| {
            let mut candidate = Candidate {
                generation: 0,
                index: j,
                z: Vec::new(),
            };
            let mut rng = rng::stream(settings.seed, &candidate.path());
            candidate.z = bounds
                .iter()
                .map(|&(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
                .collect();
            candidate
        })
        .collect();
    let distances = model(&first)?;
    let mut evaluations = p;
    let mut population = Population {
        generation: 0,
        tolerance: distances
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max),
        z: first.into_iter().map(|c| c.z).collect(),
        weights: vec![1.0 / p as f64; p],
        distances,
    };
    progress(evaluations, 0, population.tolerance);
    if population.distances.iter().all(|d| !d.is_finite()) {
        return Err(Error::Numerics(
            "calibration: no forward run of the first population completed".into(),
        ));
    }
    let unused = loop {
        let generation = population.generation + 1;
        let tolerance = quantile(&population.distances, settings.quantile);
        let kernel = kernel_sd(&population, &bounds);
        let mut accepted: Vec<(Vec<f64>, f64)> = Vec::with_capacity(p);
        let mut next = 0u64;
        let mut spent = 0;
        while accepted.len() < p && evaluations + p <= settings.max_evaluations {
            let batch: Vec<Candidate> = (next..next + p as u64)
                .map(|j| propose(&population, &kernel, &bounds, settings.seed, generation, j))
                .collect();
            next += p as u64;
            let distances = model(&batch)?;
            evaluations += p;
            spent += p;
            for (candidate, d) in batch.into_iter().zip(distances) {
                if d <= tolerance && accepted.len() < p {
                    accepted.push((candidate.z, d));
                }
            }
            progress(evaluations, generation, tolerance);
        }
        // A generation the budget cut short still samples its tolerance's posterior (each
        // accepted candidate is an independent draw from the same proposal): kept when it
        // holds at least half a population, else its runs are not used.
        let complete = accepted.len() == p;
        if accepted.len() < (p / 2).max(2) {
            break spent;
        }
        let weights = weights(&population, &kernel, &accepted);
        let (z, distances) = accepted.into_iter().unzip();
        population = Population {
            generation,
            tolerance,
            z,
            weights,
            distances,
        };
        if !complete {
            break 0;
        }
    };
    Ok(Fit {
        population,
        evaluations,
        unused,
    })
}

/// Per-coordinate SD of the perturbation kernel: twice the weighted variance of the
/// population (Beaumont et al. 2009), with a floor of 1e-3 of the prior width so a collapsed
/// coordinate can still move.
fn kernel_sd(population: &Population, bounds: &[(f64, f64)]) -> Vec<f64> {
    bounds
        .iter()
        .enumerate()
        .map(|(k, &(lo, hi))| {
            let values: Vec<f64> = population.z.iter().map(|z| z[k]).collect();
            let variance = weighted_variance(&values, &population.weights);
            (2.0 * variance).sqrt().max(1e-3 * (hi - lo))
        })
        .collect()
}

fn weighted_variance(values: &[f64], weights: &[f64]) -> f64 {
    let mean: f64 = values.iter().zip(weights).map(|(v, w)| v * w).sum();
    values
        .iter()
        .zip(weights)
        .map(|(v, w)| w * (v - mean).powi(2))
        .sum()
}

/// Candidate j of `generation`: an ancestor drawn by weight, moved by the Gaussian kernel
/// until it falls inside the prior (a draw outside has prior density 0 and needs no run).
fn propose(
    population: &Population,
    kernel: &[f64],
    bounds: &[(f64, f64)],
    seed: u64,
    generation: u64,
    index: u64,
) -> Candidate {
    let mut candidate = Candidate {
        generation,
        index,
        z: Vec::new(),
    };
    let mut rng = rng::stream(seed, &candidate.path());
    let u: f64 = rng.random();
    let mut cumulative = 0.0;
    let ancestor = population
        .weights
        .iter()
        .position(|w| {
            cumulative += w;
            u < cumulative
        })
        .unwrap_or(population.weights.len() - 1);
    let from = &population.z[ancestor];
    // Inside with probability > 1/2 per coordinate at the edge: 200 tries fail with
    // probability < 2^-200, after which the ancestor itself is proposed.
    candidate.z = from.clone();
    for _ in 0..200 {
        let z: Vec<f64> = from
            .iter()
            .zip(kernel)
            .map(|(x, sd)| {
                let n: f64 = StandardNormal.sample(&mut rng);
                x + sd * n
            })
            .collect();
        if z.iter().zip(bounds).all(|(v, (lo, hi))| v >= lo && v <= hi) {
            candidate.z = z;
            break;
        }
    }
    candidate
}

/// Importance weights of the accepted particles: prior / sum_j W_j K(z | z_j), the prior
/// uniform (a constant), the kernel's normalising constant common to all; normalised.
fn weights(previous: &Population, kernel: &[f64], accepted: &[(Vec<f64>, f64)]) -> Vec<f64> {
    let raw: Vec<f64> = accepted
        .iter()
        .map(|(z, _)| {
            let density: f64 = previous
                .z
                .iter()
                .zip(&previous.weights)
                .map(|(zj, wj)| {
                    let exponent: f64 = z
                        .iter()
                        .zip(zj)
                        .zip(kernel)
                        .map(|((a, b), sd)| ((a - b) / sd).powi(2))
                        .sum();
                    wj * (-0.5 * exponent).exp()
                })
                .sum();
            1.0 / density.max(f64::MIN_POSITIVE)
        })
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter().map(|w| w / total).collect()
}

/// The `q` quantile (linear interpolation) of the finite values.
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    finite.sort_by(f64::total_cmp);
    let position = q * (finite.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = position.ceil() as usize;
    finite[below] + (finite[above] - finite[below]) * (position - below as f64)
}

/// The `q` quantile of weighted values: the smallest value whose cumulative weight reaches q.
pub fn weighted_quantile(values: &[f64], weights: &[f64], q: f64) -> f64 {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut cumulative = 0.0;
    for &i in &order {
        cumulative += weights[i];
        if cumulative >= q - 1e-12 {
            return values[i];
        }
    }
    values[order[order.len() - 1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model with a known posterior: y ~ N(theta, 0.1^2) observed at 0.3, theta ~ U(0, 1);
    /// the distance |mean of 10 draws - 0.3| makes the posterior N(0.3, 0.1^2/10) truncated,
    /// sd 0.0316. ABC-SMC must centre on it and shrink towards that spread.
    fn gaussian_model(candidates: &[Candidate]) -> Result<Vec<f64>> {
        Ok(candidates
            .iter()
            .map(|c| {
                let mut path = c.path().to_vec();
                path.push(Label::Text("model"));
                let mut rng = rng::stream(99, &path);
                let mean: f64 = (0..10)
                    .map(|_| {
                        let n: f64 = StandardNormal.sample(&mut rng);
                        c.z[0] + 0.1 * n
                    })
                    .sum::<f64>()
                    / 10.0;
                (mean - 0.3).abs()
            })
            .collect())
    }

    fn fit(seed: u64) -> Fit {
        let prior = Prior {
            min: 0.0,
            max: 1.0,
            log: false,
        };
        let settings = Settings {
            particles: 200,
            quantile: 0.5,
            max_evaluations: 4000,
            seed,
        };
        run(&[prior], &settings, &gaussian_model, &|_, _, _| {}).unwrap()
    }

    #[test]
    fn recovers_a_gaussian_mean_and_spread() {
        let fit = fit(1);
        let pop = &fit.population;
        let values: Vec<f64> = pop.z.iter().map(|z| z[0]).collect();
        let mean: f64 = values.iter().zip(&pop.weights).map(|(v, w)| v * w).sum();
        let sd = weighted_variance(&values, &pop.weights).sqrt();
        assert!(pop.generation >= 3, "{}", pop.generation);
        assert!((mean - 0.3).abs() < 0.01, "mean {mean}");
        // The ABC posterior is the true one widened by the tolerance: close to 0.032 from above.
        assert!(sd > 0.025 && sd < 0.06, "sd {sd}");
        assert!(fit.evaluations <= 4000);
        let p05 = weighted_quantile(&values, &pop.weights, 0.05);
        let p95 = weighted_quantile(&values, &pop.weights, 0.95);
        assert!(
            p05 < 0.3 && p95 > 0.3 && p05 > 0.2 && p95 < 0.4,
            "{p05} {p95}"
        );
    }

    /// Frequentist coverage at a calibration's budget (200 candidates, 12 particles): the
    /// truth 0.4, a record y_obs = mean of 10 draws of N(0.4, 0.1²) drawn afresh in each of 100
    /// trials (so the record's own noise is in it, as a route's is); the 90 % interval must
    /// cover the truth in at least 80 of them (measured: 85), and the posterior mean must be
    /// centred on the exact posterior's (the record) to a fraction of its SD 0.0316.
    #[test]
    fn the_90_percent_interval_covers_the_truth_in_repeated_trials() {
        let prior = Prior {
            min: 0.0,
            max: 1.0,
            log: false,
        };
        let (truth, trials) = (0.4, 100);
        let mut covered = 0;
        let mut squared = 0.0;
        for trial in 0..trials {
            let mut rng = rng::stream(1000 + trial, &[Label::Text("record")]);
            let record = mean_of_ten(truth, &mut rng);
            let model = |candidates: &[Candidate]| -> Result<Vec<f64>> {
                Ok(candidates
                    .iter()
                    .map(|c| {
                        let mut path = c.path().to_vec();
                        path.push(Label::Text("model"));
                        (mean_of_ten(c.z[0], &mut rng::stream(trial, &path)) - record).abs()
                    })
                    .collect())
            };
            let settings = Settings {
                particles: 12,
                quantile: 0.5,
                max_evaluations: 200,
                seed: trial,
            };
            let fit = run(&[prior], &settings, &model, &|_, _, _| {}).unwrap();
            let pop = &fit.population;
            let values: Vec<f64> = pop.z.iter().map(|z| z[0]).collect();
            let low = weighted_quantile(&values, &pop.weights, 0.05);
            let high = weighted_quantile(&values, &pop.weights, 0.95);
            covered += usize::from(low <= truth && truth <= high);
            let mean: f64 = values.iter().zip(&pop.weights).map(|(v, w)| v * w).sum();
            squared += ((mean - record) / 0.0316).powi(2);
        }
        assert!(covered >= 80, "covered {covered} of {trials}");
        let rms = (squared / trials as f64).sqrt();
        assert!(
            rms < 0.6,
            "posterior means off the exact ones by {rms} SDs (rms)"
        );
    }

    fn mean_of_ten(theta: f64, rng: &mut impl rand::Rng) -> f64 {
        (0..10)
            .map(|_| {
                let n: f64 = StandardNormal.sample(rng);
                theta + 0.1 * n
            })
            .sum::<f64>()
            / 10.0
    }

    #[test]
    fn the_same_seed_gives_the_same_population() {
        assert_eq!(fit(5), fit(5));
        assert_ne!(fit(5).population.z, fit(6).population.z);
    }

    #[test]
    fn a_budget_below_one_population_is_refused() {
        let prior = Prior {
            min: 0.0,
            max: 1.0,
            log: false,
        };
        let settings = Settings {
            particles: 10,
            quantile: 0.5,
            max_evaluations: 5,
            seed: 1,
        };
        let message = run(&[prior], &settings, &gaussian_model, &|_, _, _| {})
            .unwrap_err()
            .to_string();
        assert!(message.contains("budget_runs"), "{message}");
    }
}
