//! Per-sleeper fields: the loaded running surface from sleeper level changes, and the
//! spatially correlated lognormal ballast variability.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Per-sleeper lognormal settlement factors with mean 1 and coefficient of variation `cov`,
/// spatially correlated: the underlying Gaussian is a first-order autoregression along the
/// track, correlation exp(-spacing / correlation length) between neighbours (an exponential
/// correlation function). [L] form: docs/settlement.md §9 asks for a lognormal factor with a
/// correlation length and gives no values; defaults live in the scenario.
pub fn lognormal_factors<R: Rng + ?Sized>(
    sleepers: usize,
    spacing_m: f64,
    cov: f64,
    correlation_m: f64,
    rng: &mut R,
) -> Vec<f64> {
    lognormal_factors_varying(|_| spacing_m, &vec![cov; sleepers], correlation_m, rng)
}

/// [`lognormal_factors`] with each sleeper's own coefficient of variation (route segments of
/// different formation): one Gaussian field along the whole route, each sleeper's factor
/// exp(mu_i + sigma_i g_i) from its own cov, so segments of equal cov give the bits of one
/// segment, and a segment of cov 0 has factors of exactly 1. No draws when every cov is 0.
/// `gap_m(i)` is the distance from sleeper i - 1 to sleeper i (a change of sleeper spacing
/// along the route): the autoregression's step correlation is exp(-gap / correlation length),
/// the exponential correlation function sampled at the sleepers' own positions.
pub fn lognormal_factors_varying<R: Rng + ?Sized>(
    gap_m: impl Fn(usize) -> f64,
    covs: &[f64],
    correlation_m: f64,
    rng: &mut R,
) -> Vec<f64> {
    let sleepers = covs.len();
    if covs.iter().all(|&cov| cov <= 0.0) {
        return vec![1.0; sleepers];
    }
    let mut gaussian: f64 = StandardNormal.sample(rng);
    let mut factors = Vec::with_capacity(sleepers);
    for (i, &cov) in covs.iter().enumerate() {
        if i > 0 {
            let rho = if correlation_m > 0.0 {
                (-gap_m(i) / correlation_m).exp()
            } else {
                0.0
            };
            let innovation = (1.0 - rho * rho).sqrt();
            let e: f64 = StandardNormal.sample(rng);
            gaussian = rho * gaussian + innovation * e;
        }
        if cov <= 0.0 {
            factors.push(1.0);
            continue;
        }
        let sigma2 = (1.0 + cov * cov).ln();
        let (mu, sigma) = (-0.5 * sigma2, sigma2.sqrt());
        factors.push((mu + sigma * gaussian).exp());
    }
    factors
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lognormal_factors_have_mean_one_the_cov_and_the_correlation() {
        let mut rng = crate::rng::stream(3, &["test".into()]);
        let (cov, spacing, correlation) = (0.25, 0.7, 3.0);
        let f = lognormal_factors(200_000, spacing, cov, correlation, &mut rng);
        let mean = f.iter().sum::<f64>() / f.len() as f64;
        let sd = (f.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / f.len() as f64).sqrt();
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
        assert!((sd / cov - 1.0).abs() < 0.03, "{sd}");
        let g: Vec<f64> = f.iter().map(|v| v.ln()).collect();
        let gm = g.iter().sum::<f64>() / g.len() as f64;
        let var = g.iter().map(|v| (v - gm).powi(2)).sum::<f64>();
        let lag: f64 = g.windows(2).map(|w| (w[0] - gm) * (w[1] - gm)).sum();
        let rho = (-spacing / correlation).exp();
        assert!((lag / var - rho).abs() < 0.01, "{} vs {rho}", lag / var);
        assert_eq!(lognormal_factors(3, 0.7, 0.0, 3.0, &mut rng), vec![1.0; 3]);
    }
}

/// The running surface under load from the sleeper level changes, by Maxwell-Betti reciprocity:
/// the rail level under a wheel at x equals the reaction-weighted mean of the support levels,
/// with the reactions of a beam on elastic foundation (Hetényi),
/// R_j(x) proportional to e^(-b|x - x_j|) (cos b|x - x_j| + sin b|x - x_j|), b = (k/(4EI))^(1/4),
/// normalised to sum to one. It is the beam's own smoothing of the support field: a sleeper that
/// settled more than its neighbours lowers the loaded rail over about 1/b either side instead
/// of making a sleeper-scale kink (the rail cannot follow one; docs/settlement.md §7 asks for an
/// interpolation that respects rail bending). Supports are assumed to stay in contact (no voids).
/// A run that evaluates it again and again over the same sleepers and grid keeps their
/// [`SurfaceWeights`] instead (the same bits).
pub fn loaded_surface(
    sleeper_x_m: &[f64],
    change_m: &[f64],
    beta_per_m: f64,
    x0_m: f64,
    dx_m: f64,
    out: &mut [f64],
) {
    SurfaceWeights::new(sleeper_x_m, beta_per_m, x0_m, dx_m, out.len()).apply(change_m, out);
}

/// The reaction weights of [`loaded_surface`] for one set of sleepers and one sample grid: per
/// sample the sleepers within 5/b of it, their weights R_j(x) and the weights' sum. The
/// sleepers of a run do not move, so a run computes these once (the exp, sin and cos per
/// sample and sleeper) and each surface after a settlement step or a tamping is a weighted
/// sum: the same products and sums in the same order as computing the weights afresh, so the
/// same bits. Memory: about 2 x 5/b / spacing weights per sample (11 for the vertical
/// surface of BR track at 0.1 m, 0.9 MB per km).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceWeights {
    /// Per sample: the first sleeper not further than 5/b behind it.
    first: Vec<usize>,
    /// Sample j's weights are `weights[offsets[j]..offsets[j + 1]]`, of sleepers
    /// `first[j]..`.
    offsets: Vec<usize>,
    weights: Vec<f64>,
    /// Per sample: the sum of its weights, in their order.
    totals: Vec<f64>,
    /// The number of sleepers.
    sleepers: usize,
}

impl SurfaceWeights {
    /// The weights of the sleepers at `sleeper_x_m` (ascending) at wavenumber `beta_per_m`
    /// (1/m) for the `samples` samples at `x0_m + j dx_m`.
    pub fn new(
        sleeper_x_m: &[f64],
        beta_per_m: f64,
        x0_m: f64,
        dx_m: f64,
        samples: usize,
    ) -> SurfaceWeights {
        let reach = 5.0 / beta_per_m;
        let mut table = SurfaceWeights {
            first: Vec::with_capacity(samples),
            offsets: Vec::with_capacity(samples + 1),
            weights: Vec::new(),
            totals: Vec::with_capacity(samples),
            sleepers: sleeper_x_m.len(),
        };
        table.offsets.push(0);
        let mut first = 0;
        for j in 0..samples {
            let x = x0_m + j as f64 * dx_m;
            while first < sleeper_x_m.len() && sleeper_x_m[first] < x - reach {
                first += 1;
            }
            let mut total = 0.0;
            for &xs in &sleeper_x_m[first..] {
                if xs > x + reach {
                    break;
                }
                let xi = beta_per_m * (x - xs).abs();
                let w = (-xi).exp() * (xi.cos() + xi.sin());
                table.weights.push(w);
                total += w;
            }
            table.first.push(first);
            table.offsets.push(table.weights.len());
            table.totals.push(total);
        }
        table
    }

    /// The loaded surface of the sleepers' level changes `change_m` (one per sleeper, m) into
    /// `out` (one per sample): [`loaded_surface`]'s values.
    pub fn apply(&self, change_m: &[f64], out: &mut [f64]) {
        debug_assert_eq!(change_m.len(), self.sleepers);
        debug_assert_eq!(out.len(), self.totals.len());
        for (j, value) in out.iter_mut().enumerate() {
            let first = self.first[j];
            let weights = &self.weights[self.offsets[j]..self.offsets[j + 1]];
            let mut sum = 0.0;
            for (&w, &c) in weights.iter().zip(&change_m[first..]) {
                sum += w * c;
            }
            let total = self.totals[j];
            *value = if total > 0.0 {
                sum / total
            } else {
                // Beyond the sleepers: hold the nearest level.
                let nearest = first.min(change_m.len().saturating_sub(1));
                change_m.get(nearest).copied().unwrap_or(0.0)
            };
        }
    }
}

#[cfg(test)]
mod surface_tests {
    use super::{SurfaceWeights, loaded_surface};

    /// The loaded surface evaluated directly, every weight computed where it is used (the
    /// function before its weights were kept): what [`SurfaceWeights`] must reproduce.
    fn direct(xs: &[f64], change: &[f64], beta: f64, x0: f64, dx: f64, out: &mut [f64]) {
        let reach = 5.0 / beta;
        let mut first = 0;
        for (j, value) in out.iter_mut().enumerate() {
            let x = x0 + j as f64 * dx;
            while first < xs.len() && xs[first] < x - reach {
                first += 1;
            }
            let (mut sum, mut weights) = (0.0, 0.0);
            for (&s, &c) in xs[first..].iter().zip(&change[first..]) {
                if s > x + reach {
                    break;
                }
                let xi = beta * (x - s).abs();
                let w = (-xi).exp() * (xi.cos() + xi.sin());
                sum += w * c;
                weights += w;
            }
            *value = if weights > 0.0 {
                sum / weights
            } else {
                let nearest = first.min(change.len().saturating_sub(1));
                change.get(nearest).copied().unwrap_or(0.0)
            };
        }
    }

    #[test]
    fn kept_weights_give_the_bits_of_the_direct_surface() {
        // 0.7 m sleepers, then 0.6 m from 30 m (a change of spacing), samples from 10 m
        // before the first sleeper to beyond the last, at two wavenumbers (vertical, lateral).
        let mut xs: Vec<f64> = (0..43).map(|i| 0.35 + 0.7 * i as f64).collect();
        xs.extend((0..40).map(|i| 30.2 + 0.6 * i as f64));
        for beta in [1.306, 0.61] {
            let table = SurfaceWeights::new(&xs, beta, -10.0, 0.1, 800);
            for draw in 0..3 {
                let change: Vec<f64> = (0..xs.len())
                    .map(|i| -1e-3 * (((i * 37 + draw * 11) % 17) as f64 / 7.0 - 0.4))
                    .collect();
                let (mut kept, mut fresh) = (vec![0.0; 800], vec![0.0; 800]);
                table.apply(&change, &mut kept);
                direct(&xs, &change, beta, -10.0, 0.1, &mut fresh);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&kept), bits(&fresh), "beta {beta}, draw {draw}");
                // Before and beyond the sleepers the nearest level is held.
                assert_eq!(kept[0], change[0]);
                assert_eq!(kept[799], change[xs.len() - 1]);
            }
        }
    }

    #[test]
    fn uniform_changes_stay_uniform_and_a_single_sleeper_is_spread() {
        let x: Vec<f64> = (0..60).map(|i| 0.7 * i as f64).collect();
        let beta = 1.306;
        let mut out = vec![0.0; 400];
        loaded_surface(&x, &vec![-0.01; 60], beta, 0.0, 0.1, &mut out);
        assert!(out.iter().all(|v| (v + 0.01).abs() < 1e-12));
        // One sleeper 1 mm lower: the loaded rail dips by less, spread over about 1/beta.
        let mut change = vec![0.0; 60];
        change[30] = -0.001;
        let mut out = vec![0.0; 421];
        loaded_surface(&x, &change, beta, 0.0, 0.1, &mut out);
        let at = out[210];
        // Weight of the sleeper under the wheel: w(0) / sum_j w(j l beta) (Hetényi, evaluated here).
        let w = |xi: f64| (-xi).exp() * (xi.cos() + xi.sin());
        let total: f64 = (-5..=5)
            .map(|j: i32| w((j as f64 * 0.7 * beta).abs()))
            .sum();
        assert!((at + 0.001 / total).abs() < 1e-6, "{at}");
        let slope = out
            .windows(2)
            .map(|p| (p[1] - p[0]).abs() / 0.1)
            .fold(0.0, f64::max);
        assert!(slope < 0.001 * beta, "slope {slope}");
    }
}
