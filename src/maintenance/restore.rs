//! Applying a recovery to the actual sleeper levels of one section.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, Result};

/// The section SD metric: sleeper levels (m, up positive) of one section → SD in m. The engine
/// passes the profile module's D1 band-passed SD; tests use a plain SD. It must be positively
/// homogeneous (metric(c x) = c metric(x)) and insensitive to a mean and a linear trend, as any
/// SD of a band-passed signal is; a metric that sees the trend still works (the scale is found
/// by root-finding) but then the trend sets a floor on the SD after tamping.
pub type SdMetric<'a> = &'a dyn Fn(&[f64]) -> f64;

/// Neighbour correlation of the fresh post-tamping residual [L]: 0.8 at the sleeper pitch is a
/// correlation length of about 4.5 pitches (3 m at 0.7 m), inside the D1 band.
pub const RESIDUAL_CORRELATION: f64 = 0.8;

/// What [`restore_section`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Restoration {
    /// The section metric before, m.
    pub sd_before_m: f64,
    /// The section metric after (what was achieved, equal to the target unless the target was
    /// below what the section's trend alone gives), m.
    pub sd_after_m: f64,
}

/// Restores one section's sleeper levels to the SD `target_sd_m` (trackdet's reading of
/// docs/settlement.md §10 [M]):
///
/// 1. the tamper lifts the track back to its design level (Selig & Waters 1994, *Track
///    Geotechnology and Substructure Management*, on tamping: the track is raised to the
///    design level, the lift is the raise; Shenton's L is that lift): the new levels
///    lie about the least-squares line (mean and trend) of `design_m`, the section's design
///    levels (the loop passes the as-built levels, before any settlement; passing the levels
///    themselves keeps the section's own line, as the lateral liner does);
/// 2. build the post-tamping shape from unit-metric parts: √m × (old deviations from the
///    levels' own line) + √(1 − m) × (fresh residual), with m = `memory_fraction` the share of
///    the post-tamping variance carried by the pre-tamping shape ("track memory", Audley &
///    Andrews) and the residual a correlated normal sequence along the sleepers
///    ([`RESIDUAL_CORRELATION`]), detrended;
/// 3. scale the shape so the metric of line + shape equals the target (homogeneity gives the
///    scale; a bracketed bisection corrects it if the metric is not exactly trend-free);
/// 4. write the new levels, and into `lift_mm` the lift per sleeper for Shenton's L term
///    ([`lifts_mm`]: the level change, raised uniformly where the tamper would have to lower).
///
/// Allocates two scratch vectors (tamping is rare). Errors on fewer than 3 sleepers, a length
/// mismatch, or non-finite levels or metric values.
pub fn restore_section<R: Rng + ?Sized>(
    levels_m: &mut [f64],
    design_m: &[f64],
    target_sd_m: f64,
    memory_fraction: f64,
    metric: SdMetric,
    rng: &mut R,
    lift_mm: &mut [f64],
) -> Result<Restoration> {
    let count = levels_m.len();
    check_section(count, lift_mm.len(), "lift", target_sd_m)?;
    check_section(count, design_m.len(), "design level", target_sd_m)?;
    let sd_before_m = finite_metric(metric, levels_m)?;
    let line = Line::fit(levels_m);
    let mut shape: Vec<f64> = (0..count).map(|i| levels_m[i] - line.at(i)).collect();
    normalise(&mut shape, metric)?;
    // The residual is correlated along the section (first-order autoregression, neighbour
    // correlation RESIDUAL_CORRELATION) rather than white per sleeper: a white residual puts
    // most of its variance at 1.4-3 m, outside D1, where the metric does not see it but the
    // next cycle's forces do.
    let innovation = (1.0 - RESIDUAL_CORRELATION * RESIDUAL_CORRELATION).sqrt();
    let mut previous: f64 = StandardNormal.sample(rng);
    let mut residual: Vec<f64> = (0..count)
        .map(|i| {
            if i > 0 {
                let e: f64 = StandardNormal.sample(rng);
                previous = RESIDUAL_CORRELATION * previous + innovation * e;
            }
            previous
        })
        .collect();
    let residual_line = Line::fit(&residual);
    for (i, value) in residual.iter_mut().enumerate() {
        *value -= residual_line.at(i);
    }
    normalise(&mut residual, metric)?;
    let (keep, fresh) = (memory_fraction.sqrt(), (1.0 - memory_fraction).sqrt());
    for (value, noise) in shape.iter_mut().zip(&residual) {
        *value = keep * *value + fresh * noise;
    }
    let design = Line::fit(design_m);
    let base: Vec<f64> = (0..count).map(|i| design.at(i)).collect();
    let scale = find_scale(&base, &shape, target_sd_m, metric, &mut residual)?;
    for (i, value) in residual.iter_mut().enumerate() {
        *value = base[i] + scale * shape[i];
    }
    lifts_mm(levels_m, &residual, lift_mm);
    levels_m.copy_from_slice(&residual);
    let sd_after_m = finite_metric(metric, levels_m)?;
    Ok(Restoration {
        sd_before_m,
        sd_after_m,
    })
}

/// The lift per sleeper of work that takes a section from `before_m` to `after_m` (m), in mm
/// for Shenton's L term: the level change, plus, where the work would lower a sleeper, the
/// uniform raise that makes the smallest lift 0 (a tamper only lifts; the raise itself is not
/// applied to the levels, as ramps at the section ends blend it out and it does not change
/// the geometry). Work to the design level on settled track lifts every sleeper, so no raise
/// is added: the lift is what the track settled since it was last at the design level.
pub fn lifts_mm(before_m: &[f64], after_m: &[f64], lift_mm: &mut [f64]) {
    for ((lift, before), after) in lift_mm.iter_mut().zip(before_m).zip(after_m) {
        *lift = (after - before) * 1e3;
    }
    let lowest = lift_mm.iter().copied().fold(0.0, f64::min);
    for lift in lift_mm.iter_mut() {
        *lift -= lowest;
    }
}

/// Re-targets a tamped section for a recovery model whose SD after was recorded some time
/// after the work ([`crate::maintenance::Recovery::recorded_after_days`]): scales the
/// section's deviations from its least-squares line by the k >= 0 for which the levels the
/// settlement `drop_m` (m, downwards positive, per sleeper) leaves have the metric
/// `target_sd_m`, metric(line + k (levels − line) − drop) = target, writes line + k (levels −
/// line) and returns k. The tamper's shape stays (only its size changes), so does the line.
/// The metric is convex in k, so the root above 0 is unique; k = 0 when the settlement alone
/// already reaches the target (the tamper cannot undo what the traffic will do). Allocates
/// scratch vectors (tamping is rare). Errors as [`restore_section`].
pub fn retarget_section(
    levels_m: &mut [f64],
    drop_m: &[f64],
    target_sd_m: f64,
    metric: SdMetric,
) -> Result<f64> {
    let count = levels_m.len();
    check_section(count, drop_m.len(), "settlement", target_sd_m)?;
    let line = Line::fit(levels_m);
    let shape: Vec<f64> = (0..count).map(|i| levels_m[i] - line.at(i)).collect();
    let base: Vec<f64> = (0..count).map(|i| line.at(i) - drop_m[i]).collect();
    let mut scratch = vec![0.0; count];
    let scale = find_scale(&base, &shape, target_sd_m, metric, &mut scratch)?;
    for (i, level) in levels_m.iter_mut().enumerate() {
        *level = line.at(i) + scale * shape[i];
    }
    Ok(scale)
}

/// The checks of a tamped section's inputs: at least 3 sleepers, one `what` per sleeper
/// (`per_sleeper` of them for `count` levels), a finite target SD >= 0.
fn check_section(count: usize, per_sleeper: usize, what: &str, target_sd_m: f64) -> Result<()> {
    if count < 3 || per_sleeper != count {
        return Err(Error::input(format!(
            "tamping: a section needs at least 3 sleepers and one {what} per sleeper (got {count} levels, {per_sleeper} {what}s)"
        )));
    }
    if !(target_sd_m.is_finite() && target_sd_m >= 0.0) {
        return Err(Error::Numerics(format!(
            "tamping: target SD {target_sd_m} m, must be finite and >= 0"
        )));
    }
    Ok(())
}

fn finite_metric(metric: SdMetric, levels_m: &[f64]) -> Result<f64> {
    let value = metric(levels_m);
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::Numerics(format!(
            "tamping: section SD metric returned {value}"
        )))
    }
}

/// Scales `values` to unit metric; an all-flat shape (metric 0) becomes zeros.
fn normalise(values: &mut [f64], metric: SdMetric) -> Result<()> {
    let size = finite_metric(metric, values)?;
    let factor = if size > 0.0 { 1.0 / size } else { 0.0 };
    for value in values.iter_mut() {
        *value *= factor;
    }
    Ok(())
}

/// The c >= 0 with metric(base + c shape) = target, using `scratch` for the trial levels; 0
/// when the base alone reaches the target. The metric is convex in c (a seminorm of an affine
/// function), so from below the target at 0 it crosses the target once.
fn find_scale(
    base: &[f64],
    shape: &[f64],
    target: f64,
    metric: SdMetric,
    scratch: &mut [f64],
) -> Result<f64> {
    let mut evaluate = |scale: f64| {
        for (i, value) in scratch.iter_mut().enumerate() {
            *value = base[i] + scale * shape[i];
        }
        finite_metric(metric, scratch)
    };
    let floor = evaluate(0.0)?;
    if floor >= target {
        return Ok(0.0);
    }
    let shape_size = finite_metric(metric, shape)?;
    if shape_size == 0.0 {
        return Ok(0.0);
    }
    let tolerance = 1e-12 * target;
    let mut high = target / shape_size;
    let mut value = evaluate(high)?;
    if (value - target).abs() <= tolerance {
        return Ok(high);
    }
    let mut low = 0.0;
    let mut expansions = 0;
    while value < target {
        low = high;
        high *= 2.0;
        value = evaluate(high)?;
        expansions += 1;
        if expansions > 200 {
            return Err(Error::Numerics(
                "tamping: the section metric does not grow with the deviations".into(),
            ));
        }
    }
    for _ in 0..200 {
        let middle = 0.5 * (low + high);
        let value = evaluate(middle)?;
        if (value - target).abs() <= tolerance {
            return Ok(middle);
        }
        if value < target {
            low = middle;
        } else {
            high = middle;
        }
    }
    Ok(0.5 * (low + high))
}

/// A least-squares line through values at indices 0..n.
struct Line {
    intercept: f64,
    slope: f64,
}

impl Line {
    fn fit(values: &[f64]) -> Line {
        let count = values.len() as f64;
        let mean_index = (count - 1.0) / 2.0;
        let mean = values.iter().sum::<f64>() / count;
        let (mut covariance, mut variance) = (0.0, 0.0);
        for (i, value) in values.iter().enumerate() {
            let offset = i as f64 - mean_index;
            covariance += offset * (value - mean);
            variance += offset * offset;
        }
        let slope = if variance > 0.0 {
            covariance / variance
        } else {
            0.0
        };
        Line {
            intercept: mean - slope * mean_index,
            slope,
        }
    }

    fn at(&self, index: usize) -> f64 {
        self.intercept + self.slope * index as f64
    }
}
