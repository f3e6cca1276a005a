//! The lateral channel of the deterioration loop (Hunt 1986 §5.4 with trackdet's refinements;
//! docs/settlement.md §5.1, §8): every cycle each vehicle type runs the lateral
//! solver over the current alignment (wheel loads from its vertical pass), each sleeper's L/P
//! at the instant of peak L per axle feeds the BR lateral law (mixed-load form), and the
//! sleepers shift in the direction of their lateral force. The alignment is the base alignment
//! plus the sleeper shifts as the rail carries them (the Hetényi-weighted mean with the lateral
//! track beam's β, as for the vertical running surface). Tamping lines the section too.
//!
//! The BR law gives a shift C N^0.25 even at L/P = 0: the bedding-in of its test panels under
//! a moving load, not a lateral movement (straight track without lateral force does not
//! shift). trackdet applies only the excess over that zero-force shift, computed for every
//! sleeper with the same law and passes at L/P = 0, so the shift vanishes with the force and
//! equals the law's growth wherever L/P matters [M].
//!
//! Passes that push the sleeper from opposite sides cancel in part: the shift is the excess
//! times the net share of the pushes [M].
//!
//! Choices [M]: the lateral resistance varies per sleeper as a correlated lognormal factor on
//! the law (default cov 0.2 from the spread of Hunt's App. III stiffness fits); a lined
//! section's sleepers restart the law (disturbed ballast resists less, so the N^0.25 growth
//! starts again); the policy's recovery model is applied to the alignment SD.
//!
//! On a curved route (`LateralSettings::curves`) every lateral pass runs on the design curves:
//! the steady curving force adds to each sleeper's L/P and pushes the track outward where the
//! cant is deficient (inward where it is in excess), so the alignment grows fastest in tight
//! curves run above their balancing speed.

use rand::Rng;

use crate::error::{Error, Result};
use crate::maintenance::{Policy, SdMetric, restore_section};
use crate::profile::quality::{self, Limits, SectionQuality};
use crate::profile::{Geometry, Profile};
use crate::settlement::{BrLateral, EffectiveLoad, LoadBlock, SettlementLaw, SleeperState};
use crate::solver::Solver;
use crate::solver::lateral::{LateralPass, LateralSleeperLoads, WheelLoads};
use crate::track::curves::Layout;

use super::{Traffic, field};

/// Largest |L/P| the BR law is applied to. A sleeper resists sliding with roughly ballast
/// friction times its load (friction coefficients of about 1; Prud'homme's limit is
/// 0.85 (10 kN + P/3) per axle), so beyond L/P = 1 it slides rather than creeps [L].
pub const MAX_RATIO: f64 = 1.0;

/// Settings of the lateral channel.
#[derive(Debug, Clone, PartialEq)]
pub struct LateralSettings {
    /// The BR lateral law turning sleeper L/P into shift.
    pub law: BrLateral,
    /// Coefficient of variation of the per-sleeper lateral factor (lognormal, mean 1).
    pub cov: f64,
    /// The route's curves (route metres from the profile's first sample); straight by default.
    pub curves: Layout,
}

impl LateralSettings {
    /// Default coefficient of variation of the lateral resistance factor: Hunt's App. III
    /// stiffness fits spread by about 0.2 (the scenario key and the `--lateral-cov` flag).
    pub const DEFAULT_COV: f64 = 0.2;
}

impl Default for LateralSettings {
    fn default() -> Self {
        LateralSettings {
            law: BrLateral::default(),
            cov: Self::DEFAULT_COV,
            curves: Layout::default(),
        }
    }
}

/// Lateral indices of one section after one cycle (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralRow {
    /// D1/D2 SDs and the largest |D1| of the alignment.
    pub quality: SectionQuality,
    /// Mean and largest magnitude of the sleepers' lateral shift, and the SD of the shifts
    /// (Hunt's §5.4 measure, m).
    pub mean_shift_m: f64,
    /// SD of the sleepers' shifts in the section (m).
    pub sd_shift_m: f64,
    /// Largest shift magnitude in the section (m).
    pub max_shift_m: f64,
    /// Largest lateral force of a wheelset on the track over the section's sleepers, and the
    /// largest |L/P| at a sleeper (N, -).
    pub peak_lateral_force_n: f64,
    /// Largest |L/P| at a sleeper of the section.
    pub peak_ratio: f64,
}

/// Lateral forces of one cycle on the route's sleepers.
#[derive(Clone)]
pub(super) struct LateralForces {
    /// [type][sleeper * axles + axle] signed L/P at peak L.
    ratio: Vec<Vec<f64>>,
    section_force_n: Vec<f64>,
    section_ratio: Vec<f64>,
}

/// One lateral pass per vehicle type of the traffic, at its speed capped at `speed_cap_m_s`
/// (a speed restriction; infinity for the line speed), on the design `curves` (pass
/// coordinates).
pub(super) fn lateral_passes(
    traffic: &[Traffic],
    solver: &Solver,
    speed_cap_m_s: f64,
    curves: &Layout,
) -> Result<Vec<LateralPass>> {
    traffic
        .iter()
        .map(|t| {
            let speed_m_s = t.speed_m_s.min(speed_cap_m_s);
            let pass = LateralPass::new(&t.vehicle, &solver.track, speed_m_s, None, false)?;
            Ok(pass.with_curves(curves))
        })
        .collect()
}

impl LateralForces {
    /// Takes the restricted passes' forces (`slow`) on the sleepers marked in `in_zone` and,
    /// for the section peaks, on `sections`.
    pub(super) fn restrict(&mut self, slow: &LateralForces, in_zone: &[bool], sections: &[usize]) {
        for (line, slow) in self.ratio.iter_mut().zip(&slow.ratio) {
            let axles = line.len() / in_zone.len().max(1);
            for (s, _) in in_zone.iter().enumerate().filter(|(_, inside)| **inside) {
                let span = s * axles..(s + 1) * axles;
                line[span.clone()].copy_from_slice(&slow[span]);
            }
        }
        for &k in sections {
            self.section_force_n[k] = slow.section_force_n[k];
            self.section_ratio[k] = slow.section_ratio[k];
        }
    }
}

/// Index of the sleeper at `x_m` in a pass's sleeper table (its length if absent).
fn index_of(loads: &LateralSleeperLoads, x_m: f64) -> usize {
    loads.x_m.partition_point(|&v| v < x_m - 1e-6)
}

/// The lateral state of the route.
pub(super) struct LateralChannel {
    passes: Vec<LateralPass>,
    law: BrLateral,
    /// Base alignment (profile with lateral defects) on the grid (m).
    base_m: Vec<f64>,
    /// The random part of the base alignment at the sleepers (m): what lining restores,
    /// together with the shifts; the defects (kinks: switch entries, designed or not) stay.
    random_at_sleepers_m: Vec<f64>,
    /// Sleeper shift since the start (m, left positive).
    shift_m: Vec<f64>,
    states: Vec<SleeperState>,
    /// The same sleepers under the same passes at L/P = 0 (the law's zero-force shift).
    baseline: Vec<SleeperState>,
    /// The loaded-surface weights of the sleepers on the profile's grid at the track's
    /// lateral wavenumber ([`field::loaded_surface`]; the sleepers do not move).
    surface: field::SurfaceWeights,
    /// Current alignment on the grid (m).
    pub alignment_m: Vec<f64>,
}

impl LateralChannel {
    /// Builds the channel; every vehicle of the traffic needs lateral data.
    pub fn new<R: Rng + ?Sized>(
        profile: &Profile,
        solver: &Solver,
        traffic: &[Traffic],
        settings: &LateralSettings,
        sleeper_x_m: &[f64],
        correlation_m: f64,
        rng: &mut R,
    ) -> Result<LateralChannel> {
        settings.law.validate("lateral law")?;
        super::ranges::LATERAL_COV_RANGE.check(settings.cov)?;
        let curves = settings.curves.shifted(profile.x0_m);
        let passes = lateral_passes(traffic, solver, f64::INFINITY, &curves)?;
        let base_m = profile
            .lateral_with_defects()
            .unwrap_or_else(|| vec![0.0; profile.len()]);
        let random = profile
            .lateral_m
            .clone()
            .unwrap_or_else(|| vec![0.0; profile.len()]);
        let geometry = Geometry::new(
            profile.x0_m,
            profile.dx_m,
            vec![0.0; profile.len()],
            random,
            &[],
        );
        let random_at_sleepers_m = sleeper_x_m
            .iter()
            .map(|&x| geometry.lateral(x).value_m)
            .collect();
        let spacing = solver.track.spacing_m();
        let factors =
            field::lognormal_factors(sleeper_x_m.len(), spacing, settings.cov, correlation_m, rng);
        let surface = field::SurfaceWeights::new(
            sleeper_x_m,
            solver.track.lateral().beta_per_m,
            profile.x0_m,
            profile.dx_m,
            base_m.len(),
        );
        Ok(LateralChannel {
            passes,
            law: settings.law.clone(),
            alignment_m: base_m.clone(),
            base_m,
            random_at_sleepers_m,
            shift_m: vec![0.0; sleeper_x_m.len()],
            baseline: factors.iter().map(|&f| SleeperState::new(f)).collect(),
            states: factors.into_iter().map(SleeperState::new).collect(),
            surface,
        })
    }

    /// Alignment SD D1 of every section (mm), what a lining limit is compared with.
    pub fn section_sd_mm(&self, profile: &Profile, ranges: &[(usize, usize)]) -> Vec<f64> {
        let indices = self.sections(profile, ranges);
        indices.iter().map(|q| 1e3 * q.sd_d1_m).collect()
    }

    /// The alignment's quality indices over the sections' sample `ranges`.
    fn sections(&self, profile: &Profile, ranges: &[(usize, usize)]) -> Vec<SectionQuality> {
        quality::sections_over(
            &self.alignment_m,
            profile.x0_m,
            profile.dx_m,
            ranges,
            Limits::default(),
        )
    }

    /// Lateral shift of each sleeper since the start (m, left positive).
    pub fn shift_m(&self) -> &[f64] {
        &self.shift_m
    }

    /// The sampled lateral part for a pass geometry (defects stay analytic), with run-ins of
    /// `pad` samples holding the end values.
    pub fn pass_samples(&self, profile: &Profile, pad: usize) -> Vec<f64> {
        let random = profile.lateral_m.as_deref();
        let sampled: Vec<f64> = (0..self.alignment_m.len())
            .map(|j| self.alignment_m[j] - self.base_m[j] + random.map_or(0.0, |r| r[j]))
            .collect();
        let mut samples = Vec::with_capacity(sampled.len() + 2 * pad);
        samples.extend(std::iter::repeat_n(sampled[0], pad));
        samples.extend_from_slice(&sampled);
        samples.extend(std::iter::repeat_n(sampled[sampled.len() - 1], pad));
        samples
    }

    /// The line-speed lateral passes, one per vehicle type of the traffic.
    pub fn passes(&self) -> &[LateralPass] {
        &self.passes
    }

    /// Runs every type's lateral pass (`passes`: the line-speed ones or restricted ones) over
    /// `geometry` with its vertical wheel loads.
    pub fn forces(
        &self,
        passes: &[LateralPass],
        geometry: &Geometry,
        loads: &[WheelLoads],
        sleeper_x_m: &[f64],
        sections: &[Option<usize>],
        section_count: usize,
    ) -> Result<LateralForces> {
        let mut forces = LateralForces {
            ratio: Vec::with_capacity(self.passes.len()),
            section_force_n: vec![0.0; section_count],
            section_ratio: vec![0.0; section_count],
        };
        for (pass, load) in passes.iter().zip(loads) {
            let (start, end) = load.range_m().ok_or_else(|| {
                Error::Numerics(
                    "the vertical pass recorded no wheel loads for the lateral pass".into(),
                )
            })?;
            let result = pass.run(geometry, load, start, end)?;
            let s = &result.sleepers;
            let mut ratio = Vec::with_capacity(sleeper_x_m.len() * s.axles);
            for (k, &x) in sleeper_x_m.iter().enumerate() {
                let index = index_of(s, x);
                if index >= s.x_m.len() || (s.x_m[index] - x).abs() > 1e-6 {
                    return Err(Error::Numerics(format!(
                        "the lateral pass did not report the sleeper at {x:.3} m; the run-in may \
                         be too short"
                    )));
                }
                for axle in 0..s.axles {
                    let r = s.ratio(index, axle);
                    if !(r.is_finite() && r.abs() <= MAX_RATIO) {
                        return Err(Error::Numerics(format!(
                            "lateral pass of {} at {:.1} km/h: L/P = {r:.2} at the sleeper at \
                             {x:.2} m (axle {}) exceeds {MAX_RATIO}: the sleeper would slide \
                             (Prud'homme) and the BR law is far outside its basis; the alignment \
                             has run away (a kink too sharp for the speed, or cycles too coarse: \
                             use more cycles)",
                            pass.vehicle_name(),
                            pass.speed_m_s() * 3.6,
                            axle + 1
                        )));
                    }
                    ratio.push(r);

                    if let Some(section) = sections[k] {
                        forces.section_ratio[section] = forces.section_ratio[section].max(r.abs());
                    }
                }
            }
            for (k, section) in sections.iter().enumerate() {
                if let Some(section) = *section {
                    let wheelset = s.peak_wheelset_force_n[index_of(s, sleeper_x_m[k])];
                    forces.section_force_n[section] = forces.section_force_n[section].max(wheelset);
                }
            }
            forces.ratio.push(ratio);
        }
        Ok(forces)
    }

    /// Advances every sleeper's lateral law by one cycle. The excess shift is split by the
    /// passes' pushes, exp(k |L/P|) − 1 each (k = s ln B/e, the law's weight less its
    /// zero-force part): the sleeper moves by the net share, towards the side that pushed more.
    pub fn settle(
        &mut self,
        traffic: &[Traffic],
        forces: &LateralForces,
        sleeper_x_m: &[f64],
        cycle: usize,
    ) -> Result<()> {
        let rate = self.law.ratio_scale * self.law.base.ln() / self.law.cycles_exponent;
        let unit = EffectiveLoad::from_peak(1.0, 1.0, 1.0, 0.0)?;
        let mut blocks = Vec::new();
        for s in 0..self.shift_m.len() {
            blocks.clear();
            // Net and total lateral "push": each pass weighted by its share of the excess
            // shift, exp(k |r|) − 1 (a pass without lateral force pushes nothing).
            let (mut net, mut total) = (0.0, 0.0);
            for (t, item) in traffic.iter().enumerate() {
                let ratios = &forces.ratio[t];
                let axles = ratios.len() / self.shift_m.len().max(1);
                for axle in 0..axles {
                    let r = ratios[s * axles + axle];
                    let load = unit.with_lateral_ratio(r.abs());
                    blocks.push(LoadBlock::new(load, item.vehicles_per_cycle));
                    let push = (rate * r.abs()).exp_m1() * item.vehicles_per_cycle;
                    net += if r > 0.0 { push } else { -push };
                    total += push;
                }
            }
            let passes: f64 = blocks.iter().map(|block| block.passes).sum();
            let excess_before = self.states[s].settlement_m - self.baseline[s].settlement_m;
            let at_zero = unit.with_lateral_ratio(0.0);
            let numerics = |e: Error| {
                Error::Numerics(format!(
                    "cycle {cycle}, sleeper at {:.2} m (lateral): {e}",
                    sleeper_x_m[s]
                ))
            };
            self.law
                .advance_cycle(&mut self.states[s], &blocks)
                .map_err(numerics)?;
            self.law
                .advance(&mut self.baseline[s], at_zero, passes)
                .map_err(numerics)?;
            let excess = self.states[s].settlement_m - self.baseline[s].settlement_m;
            // Forces from both sides cancel in part: only the net share of the excess moves
            // the sleeper [M].
            let share = if total > 0.0 { net / total } else { 0.0 };
            self.shift_m[s] += share * (excess - excess_before).max(0.0);
        }
        Ok(())
    }

    /// Rebuilds the alignment from the sleeper shifts.
    pub fn update_alignment(&mut self) {
        let mut shift = vec![0.0; self.alignment_m.len()];
        self.surface.apply(&self.shift_m, &mut shift);
        for ((a, b), s) in self.alignment_m.iter_mut().zip(&self.base_m).zip(&shift) {
            *a = b + s;
        }
    }

    /// Lines sleepers `a..b`: the random alignment plus the shifts is restored with `policy`'s
    /// recovery model applied to its SD; kinks and other lateral defects are kept (a liner
    /// cannot straighten a kink whose sharp corner the rail-smoothed shifts cannot cancel,
    /// and a switch entry is designed geometry) [M].
    pub fn line<R: Rng + ?Sized>(
        &mut self,
        policy: &Policy,
        span: (usize, usize),
        metric: SdMetric,
        rng: &mut R,
    ) -> Result<()> {
        let (a, b) = span;
        let mut levels: Vec<f64> = (a..b)
            .map(|s| self.random_at_sleepers_m[s] + self.shift_m[s])
            .collect();
        let before_mm = metric(&levels) * 1e3;
        let target_mm = policy.recovery.draw_sd_after_mm(before_mm, rng);
        let mut lift = vec![0.0; levels.len()];
        // The liner keeps the section's own line (the alignment has no settled mean to undo).
        let own_line = levels.clone();
        restore_section(
            &mut levels,
            &own_line,
            target_mm * 1e-3,
            policy.memory_fraction,
            metric,
            rng,
            &mut lift,
        )?;
        for (k, s) in (a..b).enumerate() {
            self.shift_m[s] = levels[k] - self.random_at_sleepers_m[s];
            self.states[s].renew();
            self.baseline[s].renew();
        }
        Ok(())
    }

    /// The lateral rows of every section for this cycle.
    pub fn rows(
        &self,
        profile: &Profile,
        ranges: &[(usize, usize)],
        spans: &[(usize, usize)],
        forces: &LateralForces,
    ) -> Result<Vec<LateralRow>> {
        let indices = self.sections(profile, ranges);
        Ok(indices
            .into_iter()
            .enumerate()
            .map(|(section, quality)| {
                let (a, b) = spans[section];
                let shifts: Vec<f64> = (a..b).map(|s| self.shift_m[s].abs()).collect();
                let signed = &self.shift_m[a..b];
                let n = signed.len().max(1) as f64;
                let mean = signed.iter().sum::<f64>() / n;
                let variance = signed.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
                LateralRow {
                    quality,
                    sd_shift_m: variance.sqrt(),
                    mean_shift_m: shifts.iter().sum::<f64>() / shifts.len().max(1) as f64,
                    max_shift_m: shifts.iter().fold(0.0, |m: f64, v| m.max(*v)),
                    peak_lateral_force_n: forces.section_force_n[section],
                    peak_ratio: forces.section_ratio[section],
                }
            })
            .collect())
    }
}
