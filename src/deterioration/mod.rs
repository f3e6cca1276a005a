//! The deterioration loop (Hunt 1986 Chapter 5 procedure with the refinement he names: forces
//! recomputed as the geometry evolves; `docs/settlement.md` §7, §9). Per cycle:
//! every vehicle type of the traffic runs over the current geometry; each sleeper's peak
//! ballast force per axle becomes an effective load (docs/settlement.md §1), the loads of the cycle
//! are combined by the law's rule and the law advances the sleeper's state; sleeper levels
//! become the loaded running surface (Geometry, below). Maintenance acts at the policy's
//! inspections, which fall between the force updates: the laws advance with the cycle's loads
//! to each inspection, a fraction of the cycle's passes at a time (`inspections`).
//! `feedback = false` computes the forces once, on the initial geometry, for all cycles (Hunt's
//! one-shot procedure).
//!
//! Force updates: at each cycle's start over the whole route; after work (and each re-sizing of
//! a tamped section, `Cycles::retarget`) by default only over windows around the sleepers the
//! work changed (`ForceUpdates::Local`, `local_forces`): each group of passes (line speed,
//! each stretch limit) runs over the window, its forces on the window's sleepers are spliced
//! into that group's forces in effect (`Parts`) and the groups are merged again, so sleepers
//! outside keep theirs bit for bit. `ForceUpdates::Full` runs every update over the whole route
//! (the reference). docs/settlement.md §9 says what the local updates change.
//!
//! Geometry: the route's own profile (random part, measured samples and defects) plus the level
//! change of each sleeper (settlement down, tamping lift up) as the loaded rail sees it: the
//! reaction-weighted mean of the support levels (Maxwell-Betti with the Hetényi reactions,
//! [`field::loaded_surface`]). A cubic spline through the sleepers (docs/settlement.md §7's first
//! suggestion) was tried first: it lets sleeper-to-sleeper
//! differences of a few mm become 8-16 mrad kinks after one 20 MGT cycle, which a loaded rail
//! cannot form and which drove the 8.5 t coach at 200 km/h past 20 x its static wheel force.
//! Each pass runs over the route extended at both ends by a level run-in (`run_in_m`, holding
//! the end elevation), so every route sleeper is passed by every axle and start-up transients
//! have decayed before the route begins.
//!
//! Curves (the lateral channel's layout): the vertical pass is one rail, and in a curve it is
//! the one the traffic loads more ([`represented_rail`]), its forces carrying the quasi-static
//! track-plane load and each pass's transfer toward that rail ([`loaded_rail`],
//! docs/settlement.md §9).
//!
//! Depends on `profile`, `solver`, `settlement`, `maintenance`; knows nothing of files,
//! scenarios or printing.

pub mod field;
mod inspections;
pub mod lateral;
pub mod ranges;

pub use lateral::{LateralRow, LateralSettings};

use rand::{Rng, RngExt};

use crate::error::{Error, Result};
use crate::maintenance::{
    Event, EventKind, Inspection, Policy, RecordedWork, SectionMaintenance, Trigger, YEARS_SLACK,
    merge_adjacent_restrictions,
};
use crate::profile::quality::{self, Limits, SectionQuality};
use crate::profile::{Channel, Defect, Geometry, Profile};
use crate::psd::Band;
use crate::settlement::{EffectiveLoad, Law, LoadBlock, SleeperState};
use crate::solver::lateral::{LateralPass, WheelLoads};
use crate::solver::{Options, PassResult, Prepared, Solver};
use crate::track::curves::Layout;

use crate::solver::curve_loads::CurveLoads;
use crate::vehicle::Vehicle;
use inspections::{Care, Point};
use lateral::{LateralChannel, LateralForces};

/// One vehicle type of the traffic.
#[derive(Debug, Clone)]
pub struct Traffic {
    /// Vehicle parameters.
    pub vehicle: Vehicle,
    /// Running speed (m/s).
    pub speed_m_s: f64,
    /// Vehicles of this type per cycle.
    pub vehicles_per_cycle: f64,
}

/// Per-sleeper ballast variability: lognormal settlement factor, mean 1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Variability {
    /// Coefficient of variation of the factor (0 = uniform ballast).
    pub cov: f64,
    /// Correlation length of the factor along the track (m).
    pub correlation_m: f64,
    /// Share of sleepers with an initial void (0 to 1).
    pub void_fraction: f64,
    /// Depth of each initial void (m). A void is modelled as a support level lowered by its
    /// depth under a rail that stays in contact (a closed gap) [L]: the unilateral opening of
    /// the gap under an unloaded rail is not modelled, so shallow voids are represented best.
    pub void_depth_m: f64,
}

/// A stretch of the route with its own formation and line speed (a scenario's segment, in SI
/// and route metres from the profile's first sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    /// Start (m).
    pub start_m: f64,
    /// End (m).
    pub end_m: f64,
    /// Multiplier on the law's settlement on this stretch (replaces the route's).
    pub settlement_scale: f64,
    /// Coefficient of variation of the per-sleeper settlement factor (replaces the route's).
    pub variability_cov: f64,
    /// Each vehicle runs at the lower of its speed and this limit over the stretch (m/s).
    pub speed_limit_m_s: Option<f64>,
}

/// Settings of a deterioration run.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Force-update cycles to run.
    pub cycles: usize,
    /// Recompute forces every cycle (true) or once on the initial geometry (false).
    pub feedback: bool,
    /// Section length for quality indices and maintenance (m).
    pub section_m: f64,
    /// Sections of their own length per stretch of the route: (start m, section length m) in
    /// order (route segments with their own `section_m`, section boundaries then following
    /// the segments'); empty = `section_m` from the route's start.
    pub section_pieces: Vec<(f64, f64)>,
    /// The settlement law.
    pub law: Law,
    /// Route multiplier on every law's settlement (`route.ballast.settlement_scale`, 1 =
    /// the law as published): applied where each increment reaches the sleepers (`settle`).
    pub settlement_scale: f64,
    /// Maintenance policy; none = the track is left alone.
    pub maintenance: Option<Policy>,
    /// Per-sleeper ballast variability.
    pub variability: Variability,
    /// Calendar time per cycle (years), for time-based maintenance rules; 0 if unknown.
    pub years_per_cycle: f64,
    /// Keep the profile of every cycle (otherwise the initial and final ones).
    pub keep_profiles: bool,
    /// Level run-in before and after the route (m).
    pub run_in_m: f64,
    /// Isolated-defect limits on |D1| for the exceedance counts.
    pub limits: Limits,
    /// Evolve the alignment too (BR lateral law on the lateral solver's L/P); every vehicle
    /// needs lateral data.
    pub lateral: Option<LateralSettings>,
    /// The route's stretches in order (contiguous); empty = one stretch of the route's
    /// `settlement_scale` and `variability.cov` without a speed limit. A sleeper takes the
    /// stretch it lies on, a section the stretch of its midpoint.
    pub stretches: Vec<Stretch>,
    /// Recorded work replayed at its times instead of the maintenance policy's decisions
    /// (empty: the policy decides). The policy still gives the recovery model and renewal SD.
    pub replay: Vec<RecordedWork>,
    /// How the forces follow work on the track with feedback (`route.force_updates`): passes
    /// over the changed stretch only, or over the whole route (the reference).
    pub force_updates: ForceUpdates,
}

/// How the forces follow work on the track (feedback on): after tamping, renewal and each
/// re-sizing of [`Cycles::retarget`]. The force update at each cycle's start always runs over
/// the whole route.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForceUpdates {
    /// Passes only over a window around the sleepers the work changed (see `local_windows`),
    /// spliced into the forces in effect; the whole route where a window cannot be exact (the
    /// alignment channel, a change of track along the route, a change of emergency masks).
    /// The last re-sizing of a tamped section before its recording takes its forces from the
    /// two updates before it, linear in the size of the tamper's shape (`extrapolated_parts`,
    /// docs/settlement.md §10), in place of a third pass.
    #[default]
    Local,
    /// As `Local`, with a pass after every re-sizing too: the reference the extrapolated
    /// forces of the last re-sizing are measured against.
    LocalPasses,
    /// Passes over the whole route after every piece of work: the reference the local
    /// updates are measured against.
    Full,
}

/// Indices of one section after one cycle (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionRow {
    /// The cycle it closes (0 = the initial geometry).
    pub cycle: usize,
    /// Axle passes and million gross tonnes so far.
    pub axles: f64,
    /// Million gross tonnes so far.
    pub mgt: f64,
    /// Years so far.
    pub years: f64,
    /// Section index.
    pub section: usize,
    /// The section's quality indices on the running surface.
    pub quality: SectionQuality,
    /// Mean and largest sleeper settlement in the section (m, down positive, net of tamping).
    pub mean_settlement_m: f64,
    /// Largest sleeper settlement in the section (m).
    pub max_settlement_m: f64,
    /// Largest wheel/rail and ballast force per rail seat in the section during the cycle (N).
    pub peak_wheel_force_n: f64,
    /// Largest ballast force per rail seat in the section during the cycle (N).
    pub peak_ballast_force_n: f64,
    /// Whether the section was tamped or renewed in the cycle.
    pub tamped: bool,
    /// The alignment's indices, when the lateral channel runs.
    pub lateral: Option<LateralRow>,
}

/// The largest forces one vehicle type of the traffic put on one section in one cycle (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TypeRow {
    /// The cycle.
    pub cycle: usize,
    /// Section index.
    pub section: usize,
    /// Index into the traffic list.
    pub vehicle: usize,
    /// Largest wheel/rail force (N).
    pub peak_wheel_force_n: f64,
    /// Largest ballast force per rail seat (N).
    pub peak_ballast_force_n: f64,
}

/// The profile after a cycle (m on the route's grid).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The cycle it closes.
    pub cycle: usize,
    /// Running-surface level (m, up positive).
    pub vertical_m: Vec<f64>,
    /// Settlement of the route's grid (m, down positive).
    pub settlement_m: Vec<f64>,
    /// Alignment (m, left positive); empty without the lateral channel.
    pub lateral_m: Vec<f64>,
}

/// Everything a run produces.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Section indices per section and cycle.
    pub rows: Vec<SectionRow>,
    /// Interventions and speed restrictions.
    pub events: Vec<Event>,
    /// Every section at every inspection (with maintenance).
    pub inspections: Vec<Inspection>,
    /// Profiles kept (initial and final, or every cycle).
    pub snapshots: Vec<Snapshot>,
    /// Peak forces per vehicle type, section and cycle.
    pub type_rows: Vec<TypeRow>,
    /// Sleeper positions (m) and their final settlement (m, down positive).
    pub sleeper_x_m: Vec<f64>,
    /// Final settlement of each sleeper (m, down positive).
    pub sleeper_settlement_m: Vec<f64>,
    /// Final lateral shift of each sleeper (m, left positive); empty without the lateral
    /// channel.
    pub sleeper_lateral_shift_m: Vec<f64>,
    /// What the run had to do to complete that the caller should report: automatic steps
    /// halved after a divergence, sections tamped or renewed out of plan because a vehicle
    /// could not run over them, and emergency speed restrictions where that work did not make
    /// them runnable (their `speed-restriction` events are in `events`).
    pub warnings: Vec<String>,
}

/// The route's sleepers and their state.
struct Sleepers {
    x_m: Vec<f64>,
    /// Base (initial) rail elevation at each sleeper (m).
    base_m: Vec<f64>,
    /// Level change since the start (m, up positive).
    change_m: Vec<f64>,
    states: Vec<SleeperState>,
    /// Beam-on-foundation wavenumber of the track (1/m), for the loaded running surface: the
    /// solver's base track's (a track layout keeps one rail; the smoothing of the level
    /// changes near a change of foundation takes the base foundation's length [M]).
    beta_per_m: f64,
    /// Support stiffness under each sleeper's rail seat (N/m, its track's), for the static
    /// deflection of deflection laws.
    seat_stiffness_n_per_m: Vec<f64>,
    /// Section of each sleeper (`None` past the last section kept by the indices).
    section: Vec<Option<usize>>,
    /// Sleeper index range of each section.
    spans: Vec<(usize, usize)>,
    /// Multiplier on the law's settlement of each sleeper (its stretch's).
    settlement_scale: Vec<f64>,
    /// Speed limit of each sleeper's stretch (m/s), if any.
    speed_limit_m_s: Vec<Option<f64>>,
    /// Speed limit of each section's stretch (m/s), if any.
    section_limit_m_s: Vec<Option<f64>>,
}

/// Forces of one cycle, per vehicle type, on the route's sleepers.
#[derive(Clone)]
struct CycleForces {
    /// [type][sleeper * axles + axle] peak ballast force (N).
    peak_n: Vec<Vec<f64>>,
    static_n: Vec<Vec<f64>>,
    /// [type][sleeper * axles + axle] peak wheel/rail force while that axle is nearest (N):
    /// kept so that a local update can recompute a section's largest wheel force.
    wheel_n: Vec<Vec<f64>>,
    static_axle_n: Vec<Vec<f64>>,
    /// Per section: largest wheel and ballast force (N), over all types and per type.
    section_wheel_n: Vec<f64>,
    section_ballast_n: Vec<f64>,
    type_wheel_n: Vec<Vec<f64>>,
    type_ballast_n: Vec<Vec<f64>>,
    /// Warnings of passes whose automatic step was halved.
    step_warnings: Vec<String>,
}

impl Settings {
    /// The sample ranges of the sections over a profile of `samples` at `dx_m`: `section_m`
    /// from the start, or each stretch's own length from its start (`section_pieces`).
    pub fn section_ranges(&self, samples: usize, dx_m: f64) -> Result<Vec<(usize, usize)>> {
        quality::route_section_ranges(samples, dx_m, self.section_m, &self.section_pieces)
    }
}

/// Runs the deterioration loop over `profile`.
/// `ballast_rng` draws the per-sleeper variability (a property of the route, so a Monte-Carlo can
/// share it between policies); `maintenance_rng` draws the tamping scatter.
///
/// The loop is a list of named stages over plain state (`Cycles`): the forces on the initial
/// geometry and cycle 0's rows; then per cycle the forces on the geometry the last cycle left
/// (`start_cycle`), the traffic settled from one inspection or due job to the next with the
/// decisions taken there (`advance_cycle`: `settle_interval`, `maintain`), and the cycle's rows
/// (`record_cycle`). Passes run in one place, `Track::runnable_forces`.
pub fn run<R: Rng + ?Sized, M: Rng + ?Sized>(
    profile: &Profile,
    solver: &Solver,
    traffic: &[Traffic],
    settings: &Settings,
    ballast_rng: &mut R,
    maintenance_rng: &mut M,
) -> Result<Outcome> {
    check(settings, traffic)?;
    if settings.lateral.is_some() && !solver.layout.is_uniform() {
        return Err(Error::input(
            "a change of track along the route with the alignment channel on (lateral = true) \
             is not supported yet (the lateral passes take one lateral track); give every \
             segment the route's track or turn lateral off",
        ));
    }
    let base = profile.vertical_with_defects();
    let ranges = settings.section_ranges(profile.len(), profile.dx_m)?;
    let sleepers = route_sleepers(profile, solver, &base, settings, &ranges, ballast_rng)?;
    if settings.maintenance.is_some() && sleepers.spans.iter().any(|(a, b)| b - a < 4) {
        return Err(Error::input(format!(
            "section length {} m: with maintenance every section needs at least 4 sleepers \
             ({} m at this track's spacing); sections of 200 m are usual",
            settings.section_m,
            4.0 * solver.track.spacing_m()
        )));
    }
    // The lateral channel takes its wheel loads from the vertical passes' histories.
    let vertical_solver = Solver {
        options: Options {
            record_histories: settings.lateral.is_some(),
            ..solver.options.clone()
        },
        ..solver.clone()
    };
    let curves = settings
        .lateral
        .as_ref()
        .map(|l| l.curves.shifted(profile.x0_m));
    let passes = Passes::new(
        &vertical_solver,
        traffic,
        profile.dx_m,
        None,
        &sleepers,
        curves.as_ref(),
    )?;
    let lateral = match &settings.lateral {
        Some(lateral) => Some(LateralChannel::new(
            profile,
            solver,
            traffic,
            lateral,
            &sleepers.x_m,
            settings.variability.correlation_m,
            ballast_rng,
        )?),
        None => None,
    };
    let route = Route {
        profile,
        base: &base,
        passes: &passes,
        ranges: &ranges,
        settings,
    };
    // The initial surface carries the initial voids, if any.
    let mut track = Track::new(route, sleepers, lateral);
    let mut care = Care::new(
        settings,
        traffic,
        &vertical_solver,
        profile,
        (&ranges, &track.sleepers),
    )?;
    let mut outcome = Outcome::empty(track.sleepers.x_m.clone());
    // Out-of-plan work before the first cycle shows in cycle 1's rows.
    let mut tamped_at_start = vec![false; ranges.len()];
    let start = Point {
        cycle: 0,
        years: 0.0,
        mgt: 0.0,
        inspect: false,
    };
    let loads = track.runnable_forces(
        start,
        route,
        &mut care,
        maintenance_rng,
        (&mut outcome, &mut tamped_at_start),
        None,
    )?;
    let axles_per_cycle: f64 = traffic
        .iter()
        .map(|t| t.vehicles_per_cycle * t.vehicle.axles() as f64)
        .sum();
    let mgt_per_cycle: f64 = traffic
        .iter()
        .map(|t| t.vehicles_per_cycle * t.vehicle.total_mass_kg() * 1e-9)
        .sum();
    let mut cycles = Cycles {
        route,
        traffic,
        // Hunt's one-shot procedure computes every force on the initial geometry.
        initial: (!settings.feedback).then(|| track.vertical.clone()),
        track,
        care,
        loads,
        outcome,
        step_traffic: traffic.to_vec(),
        cycles_done: 0.0,
        mgt_per_cycle,
    };
    cycles.record_cycle(0, [0.0; 3], &[])?;
    for cycle in 1..=settings.cycles {
        let mut tamped = if cycle == 1 {
            std::mem::take(&mut tamped_at_start)
        } else {
            vec![false; ranges.len()]
        };
        if settings.feedback && cycle > 1 {
            cycles.start_cycle(cycle, &mut tamped, maintenance_rng)?;
        }
        cycles.advance_cycle(cycle, &mut tamped, maintenance_rng)?;
        let traffic_so_far = [
            cycle as f64 * axles_per_cycle,
            cycle as f64 * mgt_per_cycle,
            cycle as f64 * settings.years_per_cycle,
        ];
        cycles.record_cycle(cycle, traffic_so_far, &tamped)?;
    }
    Ok(cycles.finish())
}

impl Outcome {
    /// An outcome with nothing recorded yet, on sleepers at `sleeper_x_m`.
    fn empty(sleeper_x_m: Vec<f64>) -> Outcome {
        Outcome {
            rows: Vec::new(),
            events: Vec::new(),
            inspections: Vec::new(),
            snapshots: Vec::new(),
            type_rows: Vec::new(),
            sleeper_x_m,
            sleeper_settlement_m: Vec::new(),
            sleeper_lateral_shift_m: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

/// Passes of [`Cycles::retarget`] with feedback: the second re-sizes with the forces of the
/// levels the first left (measured on the default scenario, docs/settlement.md §10).
const RETARGET_PASSES: usize = 2;

/// What stays fixed over one run: the route's profile and base levels, the prepared passes,
/// the sections and the settings.
#[derive(Clone, Copy)]
struct Route<'a> {
    profile: &'a Profile,
    base: &'a [f64],
    passes: &'a Passes,
    ranges: &'a [(usize, usize)],
    settings: &'a Settings,
}

/// The forces the traffic puts on the track: vertical per type, and lateral when the
/// alignment evolves.
struct Loads {
    line: CycleForces,
    lateral: Option<LateralForces>,
    /// What `line` was merged from, for a local update to splice into.
    parts: Parts,
}

impl Loads {
    /// A copy of the vertical forces for [`Cycles::extrapolated`]; `None` with the lateral
    /// channel (whose forces are not extrapolated).
    fn clone_vertical(&self) -> Option<Loads> {
        self.lateral.is_none().then(|| Loads {
            line: self.line.clone(),
            lateral: None,
            parts: self.parts.clone(),
        })
    }
}

/// The forces of each group of passes before they are merged ([`overlay`]): the line-speed
/// passes and those at each stretch limit (`Passes::limited`, in order), each over the route,
/// and the emergency masks they ran with. A local update splices a window's forces into each
/// group and merges again, so a section's maxima come from the same group as in a full update.
#[derive(Clone)]
struct Parts {
    line: CycleForces,
    limited: Vec<CycleForces>,
    masked: Vec<(usize, usize)>,
}

/// The cycle loop's plain state: the track, the forces on it, the decision clock (`care`) and
/// the outcome so far. Each stage is a method.
struct Cycles<'a> {
    route: Route<'a>,
    traffic: &'a [Traffic],
    track: Track,
    care: Care,
    loads: Loads,
    outcome: Outcome,
    /// The traffic of the interval being settled (a share of each type's cycle).
    step_traffic: Vec<Traffic>,
    /// Cycles of traffic settled so far, in fractions between inspections.
    cycles_done: f64,
    mgt_per_cycle: f64,
    /// The initial geometry, when every decision reads forces from it (no feedback).
    initial: Option<Vec<f64>>,
}

impl Cycles<'_> {
    /// Stage: the forces on the current geometry (passes, out-of-plan work where a vehicle
    /// cannot run). `changed`: the sleepers whose levels work changed since the forces in
    /// effect were computed, for a local update (`None`: over the whole route).
    fn update_forces<M: Rng + ?Sized>(
        &mut self,
        point: Point,
        changed: Option<&[usize]>,
        tamped: &mut [bool],
        rng: &mut M,
    ) -> Result<()> {
        let local = changed
            .filter(|_| self.route.settings.force_updates != ForceUpdates::Full)
            .map(|changed| (&self.loads.parts, changed));
        self.loads = self.track.runnable_forces(
            point,
            self.route,
            &mut self.care,
            rng,
            (&mut self.outcome, tamped),
            local,
        )?;
        Ok(())
    }

    /// Stage (feedback on): at the start of `cycle`, the forces on the geometry the last
    /// cycle left, and the decisions that read them.
    fn start_cycle<M: Rng + ?Sized>(
        &mut self,
        cycle: usize,
        tamped: &mut [bool],
        rng: &mut M,
    ) -> Result<()> {
        let settings = self.route.settings;
        let point = Point {
            cycle,
            years: (cycle - 1) as f64 * settings.years_per_cycle,
            mgt: self.cycles_done * self.mgt_per_cycle,
            inspect: false,
        };
        self.update_forces(point, None, tamped, rng)?;
        self.refresh_decisions()
    }

    /// The decisions (restrictions) re-read from the forces in effect, on the geometry the
    /// forces come from (the initial one without feedback).
    fn refresh_decisions(&mut self) -> Result<()> {
        let Route {
            profile,
            ranges,
            settings,
            ..
        } = self.route;
        let geometry = self.initial.as_deref().unwrap_or(&self.track.vertical);
        self.care.refresh(
            profile,
            geometry,
            (&self.loads.line, self.loads.lateral.as_ref()),
            &self.track.sleepers,
            ranges,
            settings,
            &self.track.maintenance,
            self.track.lateral.as_ref(),
        )
    }

    /// Stage: one cycle's traffic, from one inspection or due job (or the cycle's end) to the
    /// next, with the decisions taken at each.
    fn advance_cycle<M: Rng + ?Sized>(
        &mut self,
        cycle: usize,
        tamped: &mut [bool],
        rng: &mut M,
    ) -> Result<()> {
        let settings = self.route.settings;
        let years_per_cycle = settings.years_per_cycle;
        let end = cycle as f64 * years_per_cycle;
        let mut years = (cycle - 1) as f64 * years_per_cycle;
        loop {
            let (next, inspect) = self.care.next_point(years, end, &self.track.maintenance);
            let fraction = if years_per_cycle > 0.0 {
                (next - years) / years_per_cycle
            } else {
                1.0
            };
            if fraction > 0.0 {
                self.settle_interval(cycle, fraction)?;
            }
            years = next;
            if settings.maintenance.is_some() {
                let point = Point {
                    cycle,
                    years,
                    mgt: self.cycles_done * self.mgt_per_cycle,
                    inspect,
                };
                self.maintain(point, tamped, rng)?;
            }
            if next + YEARS_SLACK >= end {
                return Ok(());
            }
        }
    }

    /// Stage: settle `fraction` of the cycle's passes with the cycle's loads, then the
    /// running surface (and alignment) they leave.
    fn settle_interval(&mut self, cycle: usize, fraction: f64) -> Result<()> {
        let Route { base, settings, .. } = self.route;
        for (step, full) in self.step_traffic.iter_mut().zip(self.traffic) {
            step.vehicles_per_cycle = full.vehicles_per_cycle * fraction;
        }
        let track = &mut self.track;
        settle(
            &mut track.sleepers,
            &self.step_traffic,
            self.care.effective(&self.loads.line),
            &settings.law,
            cycle,
        )?;
        if let (Some(channel), Some(lateral_forces)) = (
            track.lateral.as_mut(),
            self.care.effective_lateral(self.loads.lateral.as_ref()),
        ) {
            channel.settle(
                &self.step_traffic,
                lateral_forces,
                &track.sleepers.x_m,
                cycle,
            )?;
            channel.update_alignment();
        }
        self.cycles_done += fraction;
        surface(
            &track.surface,
            base,
            &track.sleepers,
            &mut track.vertical,
            &mut track.settlement,
        );
        Ok(())
    }

    /// Stage: the inspection or due work at `point`. After work, the surface and (feedback
    /// on) the forces follow the new geometry; after work or a change of restrictions, the
    /// decisions do.
    fn maintain<M: Rng + ?Sized>(
        &mut self,
        point: Point,
        tamped: &mut [bool],
        rng: &mut M,
    ) -> Result<()> {
        let Route {
            profile, settings, ..
        } = self.route;
        let track = &mut self.track;
        let levels = track.sleepers.change_m.clone();
        let change = self.care.act(
            point,
            profile,
            &track.vertical,
            &mut track.sleepers,
            &mut track.maintenance,
            rng,
            &mut self.outcome,
            track.lateral.as_mut(),
            tamped,
        )?;
        if change.worked {
            self.track.resurface(self.route);
            if settings.feedback {
                // Tamping changes the geometry the traffic runs over, so the forces.
                let changed = changed_sleepers(&levels, &self.track.sleepers.change_m);
                self.update_forces(point, Some(&changed), tamped, rng)?;
            }
        }
        if change.worked || change.restrictions {
            self.refresh_decisions()?;
        }
        self.retarget(point, tamped, rng)
    }

    /// Stage, after tamping with a recovery model recorded some time after the work: the
    /// tamped sections re-sized so that the settlement the traffic puts on them by then (the
    /// law and the forces in effect after the work) leaves the model's SD ([`Care::retarget`]),
    /// then the surface, the forces and the decisions again.
    fn retarget<M: Rng + ?Sized>(
        &mut self,
        point: Point,
        tamped: &mut [bool],
        rng: &mut M,
    ) -> Result<()> {
        let spans = self.care.recorded_spans(&self.track.sleepers);
        let Some(delay_years) = self
            .care
            .recorded_after_years()
            .filter(|_| !spans.is_empty())
        else {
            return Ok(());
        };
        let settings = self.route.settings;
        let fraction = delay_years / settings.years_per_cycle;
        let traffic: Vec<Traffic> = self
            .traffic
            .iter()
            .map(|t| Traffic {
                vehicles_per_cycle: t.vehicles_per_cycle * fraction,
                ..t.clone()
            })
            .collect();
        // The settlement follows the forces, which follow the re-sized levels: a second pass
        // with the forces of the first one's levels (with feedback) settles the fixed point.
        let passes = if settings.feedback {
            RETARGET_PASSES
        } else {
            1
        };
        // The levels and the forces before the latest update, which with those after it give
        // the line the last re-sizing's forces are extrapolated on.
        let mut before: Option<(Vec<f64>, Loads)> = None;
        for pass in 0..passes {
            let levels = self.track.sleepers.change_m.clone();
            let drop_m = predicted_drop(
                &self.track.sleepers,
                &spans,
                &traffic,
                self.care.effective(&self.loads.line),
                &settings.law,
                point.cycle,
            )?;
            self.care
                .retarget(&mut self.track.sleepers, &drop_m, &mut self.outcome)?;
            self.track.resurface(self.route);
            if settings.feedback {
                let changed = changed_sleepers(&levels, &self.track.sleepers.change_m);
                let last = pass + 1 == passes;
                let extrapolated = match (&before, last) {
                    (Some((earlier, forces)), true) => self.extrapolated(
                        &spans,
                        (earlier.as_slice(), &forces.parts),
                        &levels,
                        &changed,
                    ),
                    _ => None,
                };
                match extrapolated {
                    Some(loads) => {
                        self.loads = loads;
                        self.care.forces_changed();
                    }
                    None => {
                        let kept = self.loads.clone_vertical();
                        self.update_forces(point, Some(&changed), tamped, rng)?;
                        before = kept.map(|loads| (levels, loads));
                    }
                }
            }
            self.refresh_decisions()?;
        }
        self.care.retargeted();
        Ok(())
    }

    /// The forces of the last re-sizing of [`Cycles::retarget`] without a pass
    /// (`ForceUpdates::Local`): extrapolated per sleeper from the forces at the levels of the
    /// two re-sizings before (`earlier` with its parts, and `levels` with the forces in effect),
    /// along the re-sizing of the nearest tamped section of `spans`
    /// ([`extrapolated_parts`]). `None` (a pass is needed) where a local update would not be
    /// used (see [`Track::local_windows`]), where anything but those sections' levels changed
    /// between the three (out-of-plan work) or a section's re-sizing is not close enough to
    /// the one before to extrapolate ([`EXTRAPOLATION_RANGE`]).
    fn extrapolated(
        &self,
        spans: &[(usize, usize)],
        (earlier, earlier_parts): (&[f64], &Parts),
        levels: &[f64],
        changed: &[usize],
    ) -> Option<Loads> {
        if self.route.settings.force_updates != ForceUpdates::Local
            || self.loads.lateral.is_some()
            || earlier_parts.masked != self.loads.parts.masked
        {
            return None;
        }
        // Where a local update would not be used, neither are extrapolated forces.
        self.track
            .local_windows(self.route, &self.loads.parts, changed)?;
        let now = &self.track.sleepers.change_m;
        let weights = resizing_weights(spans, [earlier, levels, now])?;
        let (line, parts) = extrapolated_parts(
            earlier_parts,
            &self.loads.parts,
            &weights,
            self.route.passes,
            &self.track.sleepers.spans,
        );
        Some(Loads {
            line,
            lateral: None,
            parts,
        })
    }

    /// Stage: the rows of `cycle` (cycle 0: the line-speed forces of the initial geometry,
    /// unless a section is under an emergency restriction from the start; later, the forces in
    /// effect under any restrictions) and, when kept, its profile.
    fn record_cycle(
        &mut self,
        cycle: usize,
        traffic_so_far: [f64; 3],
        tamped: &[bool],
    ) -> Result<()> {
        let Route {
            profile,
            ranges,
            settings,
            ..
        } = self.route;
        // The sections' indices through the recording car's kept filter (the same route).
        let indices =
            self.care
                .sections(&self.track.vertical, profile.x0_m, ranges, settings.limits);
        let track = &self.track;
        // Under an emergency restriction from the start the line speed has no forces there.
        let line_speed = cycle == 0 && !track.maintenance.iter().any(|m| m.emergency);
        let (forces, lateral_forces) = if line_speed {
            (&self.loads.line, self.loads.lateral.as_ref())
        } else {
            (
                self.care.effective(&self.loads.line),
                self.care.effective_lateral(self.loads.lateral.as_ref()),
            )
        };
        record(
            &mut self.outcome,
            cycle,
            traffic_so_far,
            profile,
            (ranges, indices),
            &track.sleepers,
            (forces, track.lateral.as_ref().zip(lateral_forces)),
            tamped,
        )?;
        if cycle == 0 || settings.keep_profiles || cycle == settings.cycles {
            let snapshot = snapshot(
                cycle,
                &track.vertical,
                &track.settlement,
                track.lateral.as_ref(),
            );
            self.outcome.snapshots.push(snapshot);
        }
        Ok(())
    }

    /// The outcome: open work closed at the horizon, the sleepers' final settlement and shift.
    fn finish(mut self) -> Outcome {
        let cycles = self.route.settings.cycles;
        let outcome = &mut self.outcome;
        self.care
            .close(cycles, &mut self.track.maintenance, &mut outcome.events);
        merge_adjacent_restrictions(&mut outcome.events);
        outcome.sleeper_settlement_m = self.track.sleepers.change_m.iter().map(|c| -c).collect();
        if let Some(channel) = &self.track.lateral {
            outcome.sleeper_lateral_shift_m = channel.shift_m().to_vec();
        }
        self.outcome
    }
}

fn check(settings: &Settings, traffic: &[Traffic]) -> Result<()> {
    if traffic.is_empty() {
        return Err(Error::input(
            "traffic: no vehicle type given; at least one is needed",
        ));
    }
    for t in traffic {
        if !(t.vehicles_per_cycle.is_finite() && t.vehicles_per_cycle >= 0.0) {
            return Err(Error::input(format!(
                "traffic {}: vehicles per cycle {} must be a finite non-negative number",
                t.vehicle.name, t.vehicles_per_cycle
            )));
        }
    }
    settings.law.validate("law")?;
    if let Some(policy) = &settings.maintenance {
        policy.validate("maintenance")?;
    }
    let v = settings.variability;
    for (range, value) in [
        (ranges::SETTLEMENT_SCALE_RANGE, settings.settlement_scale),
        (ranges::COV_RANGE, v.cov),
        (ranges::CORRELATION_RANGE, v.correlation_m),
        (ranges::VOID_FRACTION_RANGE, v.void_fraction),
        (ranges::VOID_DEPTH_RANGE, 1e3 * v.void_depth_m),
    ] {
        range.check(value)?;
    }
    if matches!(settings.law, Law::BrLateral(_)) {
        return Err(Error::input(
            "law br-lateral is a lateral law (it needs lateral/vertical sleeper force ratios); \
             the vertical deterioration loop cannot use it",
        ));
    }
    if let Some(policy) = &settings.maintenance {
        let needs_time = matches!(policy.trigger, Trigger::FixedInterval { .. })
            || policy.delay_years > 0.0
            || policy.delay_months > 0.0
            || policy
                .urgent
                .as_ref()
                .is_some_and(|u| u.response_days > 0.0);
        if needs_time && settings.years_per_cycle <= 0.0 {
            return Err(Error::input(
                "maintenance: a fixed-interval trigger, delay_years, delay_months or \
                 urgent.response_days needs calendar time per cycle, which this run does not \
                 have (use delay_cycles, or a scenario with cycle years)",
            ));
        }
    }
    if !(settings.run_in_m.is_finite() && settings.run_in_m >= 0.0) {
        return Err(Error::input("run-in length must be non-negative"));
    }
    check_stretches(settings)
}

/// Stretches in order with usable values.
fn check_stretches(settings: &Settings) -> Result<()> {
    for (i, s) in settings.stretches.iter().enumerate() {
        let ordered = s.start_m.is_finite()
            && s.end_m > s.start_m
            && i.checked_sub(1)
                .is_none_or(|p| settings.stretches[p].end_m <= s.start_m);
        if !ordered {
            return Err(Error::input(format!(
                "stretch {i} ({} m to {} m): stretches must be ordered and not overlap",
                s.start_m, s.end_m
            )));
        }
        if !(s.settlement_scale.is_finite() && s.settlement_scale > 0.0) {
            return Err(Error::input(format!(
                "stretch {i}: settlement scale = {}: allowed a positive number",
                s.settlement_scale
            )));
        }
        if !(s.variability_cov.is_finite() && (0.0..=2.0).contains(&s.variability_cov)) {
            return Err(Error::input(format!(
                "stretch {i}: ballast variability cov = {}: allowed 0 to 2",
                s.variability_cov
            )));
        }
        if let Some(limit) = s.speed_limit_m_s
            && !(limit.is_finite() && limit > 0.0)
        {
            return Err(Error::input(format!(
                "stretch {i}: speed limit = {} km/h: allowed a positive speed",
                3.6 * limit
            )));
        }
    }
    Ok(())
}

/// Sleepers of the track's grid inside the route, with their base level and variability.
fn route_sleepers<R: Rng + ?Sized>(
    profile: &Profile,
    solver: &Solver,
    base: &[f64],
    settings: &Settings,
    ranges: &[(usize, usize)],
    rng: &mut R,
) -> Result<Sleepers> {
    let grid = solver.layout.grid();
    let end = profile.x0_m + (profile.len() - 1) as f64 * profile.dx_m;
    let first = grid.ceil_index(profile.x0_m);
    let last = grid.floor_index(end);
    if last < first + 3 {
        return Err(Error::input(format!(
            "the route ({:.1} m) holds fewer than four sleepers at {} m spacing",
            end - profile.x0_m,
            solver.track.spacing_m()
        )));
    }
    let x_m: Vec<f64> = (first..=last).map(|i| grid.x_m(i)).collect();
    let geometry = Geometry::new(profile.x0_m, profile.dx_m, base.to_vec(), Vec::new(), &[]);
    let base_m = x_m.iter().map(|&x| geometry.elevation_m(x)).collect();
    let stretch: Vec<Option<Stretch>> = x_m
        .iter()
        .map(|&x| stretch_at(settings, x - profile.x0_m))
        .collect();
    let covs: Vec<f64> = stretch
        .iter()
        .map(|s| s.map_or(settings.variability.cov, |s| s.variability_cov))
        .collect();
    let factors = field::lognormal_factors_varying(
        |i| grid.gap_m(first + i as i64),
        &covs,
        settings.variability.correlation_m,
        rng,
    );
    // Voids are drawn after the factors, so adding voids leaves the factors unchanged.
    let change_m = (0..x_m.len())
        .map(|_| {
            let void = settings.variability.void_fraction > 0.0
                && rng.random::<f64>() < settings.variability.void_fraction;
            if void {
                -settings.variability.void_depth_m
            } else {
                0.0
            }
        })
        .collect();
    let foundation = solver.track.series_foundation_n_per_m2();
    let bending = solver.track.data.rail.bending_stiffness_n_m2;
    let section: Vec<Option<usize>> = x_m
        .iter()
        .map(|&x| section_of(x, profile, ranges))
        .collect();
    let spans = (0..ranges.len())
        .map(|k| {
            let start = section.partition_point(|s| s.is_some_and(|s| s < k));
            let end = section.partition_point(|s| s.is_some_and(|s| s <= k));
            (start, end)
        })
        .collect();
    let section_limit_m_s = ranges
        .iter()
        .map(|&(a, b)| {
            let middle = 0.5 * (a + b) as f64 * profile.dx_m;
            stretch_at(settings, middle).and_then(|s| s.speed_limit_m_s)
        })
        .collect();
    Ok(Sleepers {
        settlement_scale: stretch
            .iter()
            .map(|s| s.map_or(settings.settlement_scale, |s| s.settlement_scale))
            .collect(),
        speed_limit_m_s: stretch
            .iter()
            .map(|s| s.and_then(|s| s.speed_limit_m_s))
            .collect(),
        section_limit_m_s,
        beta_per_m: (foundation / (4.0 * bending)).powf(0.25),
        seat_stiffness_n_per_m: x_m
            .iter()
            .map(|&x| {
                // The rail seat's own series stiffness (its track's modulus over its spacing).
                let track = solver.layout.track_at(x);
                track.series_foundation_n_per_m2() * track.spacing_m()
            })
            .collect(),
        section,
        spans,
        change_m,
        states: factors.into_iter().map(SleeperState::new).collect(),
        x_m,
        base_m,
    })
}

/// The stretch holding route position `x_m` (m from the profile's first sample): [start, end),
/// the last stretch holding the route's end; `None` without stretches.
fn stretch_at(settings: &Settings, x_m: f64) -> Option<Stretch> {
    let stretches = &settings.stretches;
    let k = stretches.partition_point(|s| s.end_m <= x_m);
    stretches
        .get(k.min(stretches.len().checked_sub(1)?))
        .copied()
}

/// The current geometry extended by level run-ins, with the profile's defects kept analytic.
/// The vertical level over each `masked` sample range is replaced by the straight line between
/// its ends (see [`mask`]).
fn pass_geometry(
    profile: &Profile,
    vertical: &[f64],
    run_in_m: f64,
    lateral: Option<&LateralChannel>,
    masked: &[(usize, usize)],
) -> Geometry {
    let (x0, samples, lateral_samples, defects) =
        pass_samples(profile, vertical, run_in_m, lateral, masked);
    Geometry::new(x0, profile.dx_m, samples, lateral_samples, &defects)
}

/// The parts of [`pass_geometry`]: its first position (m), vertical and lateral samples and
/// defects.
fn pass_samples(
    profile: &Profile,
    vertical: &[f64],
    run_in_m: f64,
    lateral: Option<&LateralChannel>,
    masked: &[(usize, usize)],
) -> (f64, Vec<f64>, Vec<f64>, Vec<Defect>) {
    let pad = (run_in_m / profile.dx_m).ceil() as usize;
    let base = profile.vertical_with_defects();
    // The defects are analytic in the geometry, so the sampled part is the current profile
    // without their sampled values; run-ins hold the end levels.
    let mut samples = Vec::with_capacity(vertical.len() + 2 * pad);
    let mut sampled: Vec<f64> = vertical
        .iter()
        .zip(&base)
        .zip(&profile.vertical_m)
        .map(|((v, b), random)| v - b + random)
        .collect();
    let mut defects = std::borrow::Cow::Borrowed(&profile.defects);
    for &range in masked {
        mask(profile, range, &mut sampled, defects.to_mut());
    }
    samples.extend(std::iter::repeat_n(sampled[0], pad));
    samples.extend_from_slice(&sampled);
    samples.extend(std::iter::repeat_n(sampled[sampled.len() - 1], pad));
    let x0 = profile.x0_m - pad as f64 * profile.dx_m;
    let lateral_samples = lateral.map_or_else(Vec::new, |l| l.pass_samples(profile, pad));
    (x0, samples, lateral_samples, defects.into_owned())
}

/// Levels a section under an emergency speed restriction for the line-speed passes: the
/// sampled level over samples `a..b` becomes the straight line between its neighbours, and the
/// vertical defects lying inside it are taken out (a step's persistent offset is kept by
/// raising the samples after it). The line-speed traffic does not run there (its forces over
/// the section and its run-in come from the passes at the restricted speed, on the real
/// geometry), and a vehicle's response to the section has decayed within the run-in, so the
/// line-speed forces outside are those of the real track.
fn mask(profile: &Profile, (a, b): (usize, usize), sampled: &mut [f64], defects: &mut Vec<Defect>) {
    let x = |sample: usize| profile.x0_m + sample as f64 * profile.dx_m;
    let inside = |d: &Defect| {
        let (start, end) = d.support();
        d.channel() == Channel::Vertical && start >= x(a) && end <= x(b)
    };
    let offset: f64 = defects
        .iter()
        .filter(|d| inside(d))
        .map(Defect::persistent_offset)
        .sum();
    defects.retain(|d| !inside(d));
    let b = b.min(sampled.len());
    for value in &mut sampled[b..] {
        *value += offset;
    }
    let (left, right) = (a.saturating_sub(1), b.min(sampled.len() - 1));
    let (y0, y1) = (sampled[left], sampled[right]);
    let span = (right - left).max(1) as f64;
    for (j, value) in sampled.iter_mut().enumerate().take(b).skip(a) {
        *value = y0 + (y1 - y0) * (j - left) as f64 / span;
    }
}

/// The passes of the traffic: at its speed (capped under a restriction) over the whole route,
/// and at each stretch speed limit that slows some vehicle down, whose forces replace the
/// others on that limit's sleepers and sections ([`overlay`], the mechanism of the speed
/// restrictions). The speed changes at the stretch boundary (no acceleration model): a sleeper
/// sees each vehicle at the speed of its own stretch, from passes on the same geometry.
/// On a curved route each pass also carries its vehicle's quasi-static loads in the curves at
/// its speed ([`loaded_rail`]).
pub(crate) struct Passes {
    line: Vec<VerticalPass>,
    limited: Vec<Limited>,
    curves: RouteCurves,
    /// What sets the reach of a local update ([`Reach`]); `None` on a route whose track
    /// changes along it (a pass must start on its first track's grid, so windows are not
    /// used there).
    local: Option<LocalReach>,
}

/// The traffic's part of a local update's [`Reach`] (m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct LocalReach {
    /// The longest vehicle, the beam's rail window behind its rear axle and the loaded
    /// surface's spread ([`surface_reach_m`]).
    back_m: f64,
    /// The distance the fastest vehicle runs in [`DECAY_S`].
    decay_m: f64,
}

/// Time over which a vehicle's response to the track before it has decayed to a few 0.1 %
/// of the forces, beyond the run-in (s). Measured on the local-update test's route (a 6 mrad
/// dipped weld every 18.3 m, the 8.5 t coach at 200 km/h and the 25 t wagon at 96 km/h, 40 m
/// run-in): a window pass starting from static equilibrium the run-in alone before the
/// spliced sleepers leaves ballast forces up to 0.65 % off there, with 0.75 s more (42 m at
/// 200 km/h) 0.13-0.30 %; forces past a tamped section the run-in alone after it move by up
/// to 0.29 % in a full update, past 0.75 s more by 0.04 %.
const DECAY_S: f64 = 0.75;

/// The route's curves as the vertical side sees them (docs/settlement.md §9).
struct RouteCurves {
    /// The curves (pass coordinates).
    layout: Layout,
    /// Per sleeper, whether the vertical side stands for the outer rail (else the inner one).
    outer_rail: Vec<bool>,
}

/// One vehicle type's prepared pass and, on a curved route, its loads in the curves.
struct VerticalPass {
    prepared: Prepared,
    curve: Option<CurveLoads>,
}

/// The passes at one stretch speed limit and where their forces apply.
struct Limited {
    prepared: Vec<VerticalPass>,
    /// The lateral passes at the same speeds (runs with the alignment channel), which take
    /// the wheel loads of `prepared`.
    lateral: Option<Vec<LateralPass>>,
    in_zone: Vec<bool>,
    sections: Vec<usize>,
}

impl Passes {
    fn new(
        solver: &Solver,
        traffic: &[Traffic],
        dx_m: f64,
        cap_m_s: Option<f64>,
        sleepers: &Sleepers,
        lateral_curves: Option<&Layout>,
    ) -> Result<Passes> {
        // The vertical passes see the curves (which need the lateral channel) as the loads of
        // the rail they stand for.
        let straight = Layout::default();
        let curves = lateral_curves.unwrap_or(&straight);
        let speed = |t: &Traffic, limit: Option<f64>| {
            let capped = cap_m_s.map_or(t.speed_m_s, |cap| t.speed_m_s.min(cap));
            limit.map_or(capped, |limit| capped.min(limit))
        };
        let prepare = |limit: Option<f64>| {
            traffic
                .iter()
                .map(|t| {
                    let speed_m_s = speed(t, limit);
                    let curve = (!curves.is_straight())
                        .then(|| CurveLoads::new(&t.vehicle, speed_m_s))
                        .transpose()?;
                    Ok(VerticalPass {
                        prepared: solver.prepare(&t.vehicle, speed_m_s, dx_m)?,
                        curve,
                    })
                })
                .collect::<Result<Vec<_>>>()
        };
        let mut limits: Vec<f64> = sleepers
            .speed_limit_m_s
            .iter()
            .chain(&sleepers.section_limit_m_s)
            .flatten()
            .copied()
            .collect();
        limits.sort_by(f64::total_cmp);
        limits.dedup();
        let mut limited = Vec::new();
        for limit in limits {
            // A limit no vehicle reaches changes nothing and adds no passes.
            if traffic
                .iter()
                .all(|t| speed(t, Some(limit)) == speed(t, None))
            {
                continue;
            }
            let here = |l: &Option<f64>| *l == Some(limit);
            let cap = cap_m_s.map_or(limit, |cap| cap.min(limit));
            limited.push(Limited {
                prepared: prepare(Some(limit))?,
                lateral: match lateral_curves {
                    Some(curves) => Some(lateral::lateral_passes(traffic, solver, cap, curves)?),
                    None => None,
                },
                in_zone: sleepers.speed_limit_m_s.iter().map(here).collect(),
                sections: (0..sleepers.section_limit_m_s.len())
                    .filter(|&k| here(&sleepers.section_limit_m_s[k]))
                    .collect(),
            });
        }
        let longest_m = traffic
            .iter()
            .map(|t| t.vehicle.rail_model().length_m())
            .fold(0.0, f64::max);
        let fastest_m_s = traffic.iter().map(|t| speed(t, None)).fold(0.0, f64::max);
        Ok(Passes {
            line: prepare(None)?,
            limited,
            curves: RouteCurves {
                layout: curves.clone(),
                outer_rail: represented_rail(traffic, sleepers, curves)?,
            },
            local: solver.layout.is_uniform().then(|| LocalReach {
                back_m: longest_m
                    + solver.options.window_margin_m
                    + surface_reach_m(sleepers.beta_per_m),
                decay_m: fastest_m_s * DECAY_S,
            }),
        })
    }
}

/// The rail the vertical side stands for at each sleeper (docs/settlement.md §9): in a curve
/// the one the traffic loads more at the line's speeds (each vehicle at its speed, capped by
/// the sleeper's stretch limit; a restriction does not change it), the outer rail where
/// Σ vehicles × axles × ΔQ toward it is >= 0, else the inner one [M]. One rail per sleeper
/// for every pass, so mixed traffic (fast trains with cant deficiency, slow ones with cant
/// excess) loads and unloads the same rail.
fn represented_rail(
    traffic: &[Traffic],
    sleepers: &Sleepers,
    curves: &Layout,
) -> Result<Vec<bool>> {
    if curves.is_straight() {
        return Ok(vec![true; sleepers.x_m.len()]);
    }
    let mut outer = Vec::with_capacity(sleepers.x_m.len());
    for (&x, limit) in sleepers.x_m.iter().zip(&sleepers.speed_limit_m_s) {
        let point = curves.at(x);
        let mut toward_outer_n = 0.0;
        for t in traffic {
            let speed = limit.map_or(t.speed_m_s, |limit| t.speed_m_s.min(limit));
            let transfer = CurveLoads::new(&t.vehicle, speed)?.transfer_to_outer_n(&point);
            toward_outer_n += t.vehicles_per_cycle * t.vehicle.axles() as f64 * transfer;
        }
        outer.push(toward_outer_n >= 0.0);
    }
    Ok(outer)
}

/// The forces of `slow` in place of those of `merged` on the sleepers `in_zone` (every type
/// and axle) and on `sections` (their largest forces).
fn overlay(merged: &mut CycleForces, slow: &CycleForces, in_zone: &[bool], sections: &[usize]) {
    for (s, _) in in_zone.iter().enumerate().filter(|(_, inside)| **inside) {
        for t in 0..merged.peak_n.len() {
            let axles = merged.static_axle_n[t].len();
            let span = s * axles..(s + 1) * axles;
            merged.peak_n[t][span.clone()].copy_from_slice(&slow.peak_n[t][span.clone()]);
            merged.static_n[t][span.clone()].copy_from_slice(&slow.static_n[t][span.clone()]);
            merged.wheel_n[t][span.clone()].copy_from_slice(&slow.wheel_n[t][span]);
        }
    }
    for &k in sections {
        merged.section_wheel_n[k] = slow.section_wheel_n[k];
        merged.section_ballast_n[k] = slow.section_ballast_n[k];
        for t in 0..merged.type_wheel_n.len() {
            merged.type_wheel_n[t][k] = slow.type_wheel_n[t][k];
            merged.type_ballast_n[t][k] = slow.type_ballast_n[t][k];
        }
    }
}

/// The forces of one pass of each prepared vehicle over the current geometry, `masked` sample
/// ranges levelled (sections under an emergency speed restriction, for the line-speed passes).
#[allow(clippy::too_many_arguments)]
fn cycle_forces(
    profile: &Profile,
    vertical: &[f64],
    passes: &Passes,
    sleepers: &Sleepers,
    ranges: &[(usize, usize)],
    settings: &Settings,
    lateral: Option<(&LateralChannel, &[LateralPass])>,
    masked: &[(usize, usize)],
) -> Result<(CycleForces, Option<LateralForces>)> {
    cycle_parts(
        profile, vertical, passes, sleepers, ranges, settings, lateral, masked,
    )
    .map(|(forces, lateral, _)| (forces, lateral))
}

/// [`cycle_forces`] with the groups' forces before the merge ([`Parts`]).
#[allow(clippy::too_many_arguments)]
fn cycle_parts(
    profile: &Profile,
    vertical: &[f64],
    passes: &Passes,
    sleepers: &Sleepers,
    ranges: &[(usize, usize)],
    settings: &Settings,
    lateral: Option<(&LateralChannel, &[LateralPass])>,
    masked: &[(usize, usize)],
) -> Result<(CycleForces, Option<LateralForces>, Parts)> {
    let geometry = pass_geometry(
        profile,
        vertical,
        settings.run_in_m,
        lateral.map(|l| l.0),
        masked,
    );
    let curves = &passes.curves;
    let whole = 0..sleepers.x_m.len();
    let sections = 0..ranges.len();
    let (mut line, wheel_loads) = pass_forces(
        &geometry,
        &passes.line,
        curves,
        sleepers,
        ranges.len(),
        whole.clone(),
    )?;
    line.refresh_sections(&sleepers.spans, sections.clone());
    let lateral_forces_of =
        |channel: &LateralChannel, passes: &[LateralPass], loads: &[WheelLoads]| {
            channel.forces(
                passes,
                &geometry,
                loads,
                &sleepers.x_m,
                &sleepers.section,
                ranges.len(),
            )
        };
    let mut lateral_forces = match lateral {
        Some((channel, passes)) => Some(lateral_forces_of(channel, passes, &wheel_loads)?),
        None => None,
    };
    let mut forces = line.clone();
    let mut limited = Vec::with_capacity(passes.limited.len());
    for group in &passes.limited {
        let (mut slow, slow_loads) = pass_forces(
            &geometry,
            &group.prepared,
            curves,
            sleepers,
            ranges.len(),
            whole.clone(),
        )?;
        slow.refresh_sections(&sleepers.spans, sections.clone());
        forces
            .step_warnings
            .extend(slow.step_warnings.iter().cloned());
        overlay(&mut forces, &slow, &group.in_zone, &group.sections);
        // The alignment sees the limit the same way: the lateral passes at the limit, on the
        // wheel loads of the vertical passes at the limit, on the limit's sleepers and sections.
        if let (Some(line), Some((channel, _)), Some(slow_passes)) =
            (lateral_forces.as_mut(), lateral, group.lateral.as_deref())
        {
            let slow_lateral = lateral_forces_of(channel, slow_passes, &slow_loads)?;
            line.restrict(&slow_lateral, &group.in_zone, &group.sections);
        }
        limited.push(slow);
    }
    let parts = Parts {
        line,
        limited,
        masked: masked.to_vec(),
    };
    Ok((forces, lateral_forces, parts))
}

/// How far the forces of a local update reach around the sleepers that work changed (m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reach {
    /// Before the first changed sleeper: the longest vehicle (its rear axles load sleepers
    /// there while its front meets the change), the beam's rail window behind the rear axle,
    /// and the loaded surface's spread ([`surface_reach_m`]).
    back_m: f64,
    /// After the last changed sleeper: the run-out over which the vehicles' response to the
    /// changed stretch decays (the run-in, `Settings::run_in_m`, and [`DECAY_S`] of the
    /// fastest vehicle) and the surface's spread.
    ahead_m: f64,
    /// Geometry run before the spliced sleepers, so that the window pass's start from static
    /// equilibrium has decayed (the run-in and [`DECAY_S`] of the fastest vehicle).
    lead_m: f64,
    /// Geometry run after the spliced sleepers, so that every axle passes each of them (the
    /// run-in).
    tail_m: f64,
}

/// How far a change of sleeper levels moves the loaded running surface (m): the Hetényi
/// reaction weights of [`field::loaded_surface`] fall as e^{-βx}, below e^{-6} (0.25 %) of the
/// change past 6/β.
fn surface_reach_m(beta_per_m: f64) -> f64 {
    6.0 / beta_per_m
}

/// One local update: the sleepers whose forces it replaces and the stretch of the pass
/// geometry it runs over (padded-geometry sample indices, inclusive).
#[derive(Debug, Clone, PartialEq)]
struct Window {
    sleepers: std::ops::Range<usize>,
    samples: (usize, usize),
}

/// The windows of a local update around the `changed` sleepers (ascending indices), windows
/// whose geometry overlaps merged into one, each clipped to the pass geometry (`samples`
/// samples from `x0_m` at `dx_m`: the route and its run-ins, so a window at a route end runs
/// from the route's own run-in). `None` when the windows together would run over at least
/// the whole route: then the full update is no dearer.
fn local_windows(
    changed: &[usize],
    x_m: &[f64],
    reach: Reach,
    (x0_m, dx_m, samples): (f64, f64, usize),
) -> Option<Vec<Window>> {
    let mut spans: Vec<(f64, f64)> = Vec::new();
    for &s in changed {
        let (lo, hi) = (x_m[s] - reach.back_m, x_m[s] + reach.ahead_m);
        match spans.last_mut() {
            Some(last) if lo - reach.lead_m <= last.1 + reach.tail_m => last.1 = hi,
            _ => spans.push((lo, hi)),
        }
    }
    let last = samples - 1;
    let sample = |x: f64| ((x - x0_m) / dx_m).clamp(0.0, last as f64);
    let windows: Vec<Window> = spans
        .into_iter()
        .map(|(lo, hi)| Window {
            sleepers: x_m.partition_point(|&x| x < lo)..x_m.partition_point(|&x| x <= hi),
            samples: (
                sample(lo - reach.lead_m).floor() as usize,
                sample(hi + reach.tail_m).ceil() as usize,
            ),
        })
        .filter(|w| !w.sleepers.is_empty())
        .collect();
    let run: usize = windows.iter().map(|w| w.samples.1 - w.samples.0).sum();
    (run < last).then_some(windows)
}

/// [`local_windows`] on `route` with the reach of its passes and settings (`None` on a route
/// whose track changes along it).
fn update_windows(route: Route, sleepers: &Sleepers, changed: &[usize]) -> Option<Vec<Window>> {
    let run_in_m = route.settings.run_in_m;
    let LocalReach { back_m, decay_m } = route.passes.local?;
    let reach = Reach {
        back_m,
        ahead_m: run_in_m + decay_m + surface_reach_m(sleepers.beta_per_m),
        lead_m: run_in_m + decay_m,
        tail_m: run_in_m,
    };
    let profile = route.profile;
    // The pass geometry's grid ([`pass_samples`]): the route and a run-in either side.
    let pad = (run_in_m / profile.dx_m).ceil() as usize;
    let grid = (
        profile.x0_m - pad as f64 * profile.dx_m,
        profile.dx_m,
        profile.len() + 2 * pad,
    );
    local_windows(changed, &sleepers.x_m, reach, grid)
}

/// How far the last re-sizing of [`Cycles::retarget`] may lie from the one before, as a
/// multiple of the step between the two before it, for its forces to be extrapolated from
/// theirs ([`resizing_weights`]). The re-sizing converges on its fixed point (the second step
/// a fraction of the first, of the opposite sign: t = -0.21 to -0.46 on the default scenario),
/// so the last levels lie between the two before; past this range a pass runs.
const EXTRAPOLATION_RANGE: std::ops::RangeInclusive<f64> = -1.0..=1.0;

/// Per sleeper, the step t of the last of three level states `[l0, l1, l2]` (m per sleeper)
/// along the one before it, l2 - l1 ≈ t (l1 - l0), on the nearest tamped section of `spans`
/// (sleeper index ranges): t of a section is the least-squares fit over its sleepers (exactly
/// (k2 - k1)/(k1 - k0) for levels line + k shape). `None` when a level outside the sections
/// changed between the states, or a section's t is not finite or lies outside
/// [`EXTRAPOLATION_RANGE`].
fn resizing_weights(spans: &[(usize, usize)], [l0, l1, l2]: [&[f64]; 3]) -> Option<Vec<f64>> {
    let inside = |s: usize| spans.iter().any(|&(a, b)| (a..b).contains(&s));
    let outside_changed = (0..l2.len()).any(|s| !inside(s) && (l0[s] != l1[s] || l1[s] != l2[s]));
    if outside_changed || spans.is_empty() {
        return None;
    }
    let mut steps = Vec::with_capacity(spans.len());
    for &(a, b) in spans {
        let (mut along, mut norm) = (0.0, 0.0);
        for s in a..b {
            let first = l1[s] - l0[s];
            along += (l2[s] - l1[s]) * first;
            norm += first * first;
        }
        let step = if norm > 0.0 { along / norm } else { 0.0 };
        if !(step.is_finite() && EXTRAPOLATION_RANGE.contains(&step)) {
            return None;
        }
        steps.push(step);
    }
    let distance = |s: usize, (a, b): (usize, usize)| {
        if s < a {
            a - s
        } else {
            s.saturating_sub(b - 1)
        }
    };
    let weights = (0..l2.len())
        .map(|s| {
            let nearest = (0..spans.len())
                .min_by_key(|&j| distance(s, spans[j]))
                .expect("spans is not empty");
            steps[nearest]
        })
        .collect();
    Some(weights)
}

/// The forces at the last of three level states from those at the two before (`p0`, `p1`),
/// linear per sleeper: F2 = F1 + t (F1 - F0) with each sleeper's step t (`weights`,
/// [`resizing_weights`]), for every group of passes, then each group's section maxima
/// (sleeper ranges `spans`) and the merge as after a pass ([`local_forces`]). Where the two
/// agree (outside the windows of the update between them) the forces stay bit for bit.
fn extrapolated_parts(
    p0: &Parts,
    p1: &Parts,
    weights: &[f64],
    passes: &Passes,
    spans: &[(usize, usize)],
) -> (CycleForces, Parts) {
    let group = |f0: &CycleForces, f1: &CycleForces| {
        let mut forces = f1.extrapolated(f0, weights);
        forces.refresh_sections(spans, 0..spans.len());
        forces
    };
    let parts = Parts {
        line: group(&p0.line, &p1.line),
        limited: p0
            .limited
            .iter()
            .zip(&p1.limited)
            .map(|(f0, f1)| group(f0, f1))
            .collect(),
        masked: p1.masked.clone(),
    };
    let mut merged = parts.line.clone();
    for (group, slow) in passes.limited.iter().zip(&parts.limited) {
        overlay(&mut merged, slow, &group.in_zone, &group.sections);
    }
    (merged, parts)
}

/// The sleepers whose level differs between `before` and `after` (ascending).
fn changed_sleepers(before: &[f64], after: &[f64]) -> Vec<usize> {
    (0..after.len())
        .filter(|&s| before[s] != after[s])
        .collect()
}

/// A local update: the passes of every group over each of `windows` of the current geometry
/// (`masked` as the `parts` were), their forces on the window's sleepers spliced into
/// `parts`, and the groups merged again. A limit group runs only where its forces are used
/// (its zone's sleepers or sections in the window).
#[allow(clippy::too_many_arguments)]
fn local_forces(
    profile: &Profile,
    vertical: &[f64],
    passes: &Passes,
    sleepers: &Sleepers,
    ranges: &[(usize, usize)],
    settings: &Settings,
    parts: &Parts,
    windows: &[Window],
) -> Result<(CycleForces, Parts)> {
    let (x0_m, samples, _, defects) =
        pass_samples(profile, vertical, settings.run_in_m, None, &parts.masked);
    let mut parts = parts.clone();
    let mut warnings = Vec::new();
    for window in windows {
        let (a, b) = window.samples;
        let geometry = Geometry::new(
            x0_m + a as f64 * profile.dx_m,
            profile.dx_m,
            samples[a..=b].to_vec(),
            Vec::new(),
            &defects,
        );
        let span = window.sleepers.clone();
        let sections = touched_sections(sleepers, span.clone());
        let groups = std::iter::once((&passes.line[..], &mut parts.line, true)).chain(
            passes
                .limited
                .iter()
                .zip(&mut parts.limited)
                .map(|(group, forces)| {
                    let used = group.in_zone[span.clone()].iter().any(|&z| z)
                        || group.sections.iter().any(|k| sections.contains(k));
                    (&group.prepared[..], forces, used)
                }),
        );
        for (prepared, forces, used) in groups {
            if !used {
                continue;
            }
            let (part, _) = pass_forces(
                &geometry,
                prepared,
                &passes.curves,
                sleepers,
                ranges.len(),
                span.clone(),
            )?;
            warnings.extend(part.step_warnings.iter().cloned());
            forces.splice(&part, span.start);
            forces.refresh_sections(&sleepers.spans, sections.clone());
        }
    }
    let mut merged = parts.line.clone();
    for (group, slow) in passes.limited.iter().zip(&parts.limited) {
        overlay(&mut merged, slow, &group.in_zone, &group.sections);
    }
    merged.step_warnings = warnings;
    Ok((merged, parts))
}

/// The sections holding any of the sleepers `span` (an empty range if none does).
fn touched_sections(sleepers: &Sleepers, span: std::ops::Range<usize>) -> std::ops::Range<usize> {
    let mut sections = sleepers.section[span].iter().flatten();
    match (sections.next(), sections.next_back()) {
        (Some(&first), Some(&last)) => first..last + 1,
        (Some(&only), None) => only..only + 1,
        _ => 0..0,
    }
}

impl CycleForces {
    /// These forces (F1) moved on per sleeper by `weights[s]` times their change since `f0`:
    /// F1 + t (F1 - F0) for the peak and static ballast and the peak wheel forces (the wheel
    /// force at least 0, as a pass reports it); section maxima are left for
    /// [`CycleForces::refresh_sections`], step warnings empty (no pass ran).
    fn extrapolated(&self, f0: &CycleForces, weights: &[f64]) -> CycleForces {
        let along = |v1: &[f64], v0: &[f64], axles: usize| -> Vec<f64> {
            v1.iter()
                .zip(v0)
                .enumerate()
                .map(|(i, (&a, &b))| a + weights[i / axles] * (a - b))
                .collect()
        };
        let mut forces = self.clone();
        forces.step_warnings.clear();
        for t in 0..self.peak_n.len() {
            let axles = self.static_axle_n[t].len();
            forces.peak_n[t] = along(&self.peak_n[t], &f0.peak_n[t], axles);
            forces.static_n[t] = along(&self.static_n[t], &f0.static_n[t], axles);
            forces.wheel_n[t] = along(&self.wheel_n[t], &f0.wheel_n[t], axles)
                .into_iter()
                .map(|w| w.max(0.0))
                .collect();
        }
        forces
    }

    /// The per-sleeper forces of `part` (a pass over sleepers from `first` on) in place of
    /// these; the section maxima are left for [`CycleForces::refresh_sections`].
    fn splice(&mut self, part: &CycleForces, first: usize) {
        for t in 0..self.peak_n.len() {
            let axles = self.static_axle_n[t].len();
            let at = first * axles..first * axles + part.peak_n[t].len();
            self.peak_n[t][at.clone()].copy_from_slice(&part.peak_n[t]);
            self.static_n[t][at.clone()].copy_from_slice(&part.static_n[t]);
            self.wheel_n[t][at].copy_from_slice(&part.wheel_n[t]);
        }
    }

    /// The largest wheel and ballast forces of `sections` (sleeper ranges `spans`) from the
    /// per-sleeper forces, per type and over all types (0 for a section without sleepers).
    fn refresh_sections(&mut self, spans: &[(usize, usize)], sections: std::ops::Range<usize>) {
        for k in sections {
            let (a, b) = spans[k];
            let (mut wheel, mut ballast) = (0.0_f64, 0.0_f64);
            for t in 0..self.peak_n.len() {
                let axles = self.static_axle_n[t].len();
                let largest = |values: &[f64]| {
                    values[a * axles..b * axles]
                        .iter()
                        .fold(0.0_f64, |m, v| m.max(*v))
                };
                self.type_ballast_n[t][k] = largest(&self.peak_n[t]);
                self.type_wheel_n[t][k] = largest(&self.wheel_n[t]);
                ballast = ballast.max(self.type_ballast_n[t][k]);
                wheel = wheel.max(self.type_wheel_n[t][k]);
            }
            self.section_ballast_n[k] = ballast;
            self.section_wheel_n[k] = wheel;
        }
    }
}

/// The forces of `prepared` passes over `geometry` on the route's sleepers `span` (in the
/// `curves`, the loaded rail's) with `sections` section maxima at 0 (filled by
/// [`CycleForces::refresh_sections`]), and the wheel loads of their histories (when recorded:
/// the vertical pass's own, to which the lateral pass adds the curve's).
fn pass_forces(
    geometry: &Geometry,
    prepared: &[VerticalPass],
    curves: &RouteCurves,
    sleepers: &Sleepers,
    sections: usize,
    span: std::ops::Range<usize>,
) -> Result<(CycleForces, Vec<WheelLoads>)> {
    let mut wheel_loads = Vec::new();
    let types = prepared.len();
    let mut forces = CycleForces {
        peak_n: Vec::with_capacity(types),
        static_n: Vec::with_capacity(types),
        wheel_n: Vec::with_capacity(types),
        static_axle_n: Vec::with_capacity(types),
        section_wheel_n: vec![0.0; sections],
        section_ballast_n: vec![0.0; sections],
        type_wheel_n: vec![vec![0.0; sections]; types],
        type_ballast_n: vec![vec![0.0; sections]; types],
        step_warnings: Vec::new(),
    };
    let x_m = &sleepers.x_m[span.clone()];
    for pass in prepared {
        let result = pass.prepared.run(geometry)?;
        forces.step_warnings.extend(result.summary.step_warning());
        if let Some(histories) = &result.histories {
            wheel_loads.push(WheelLoads::from_histories(histories));
        }
        let (mut peak, statics, mut wheel) = route_loads(&result, x_m)?;
        if let Some(loads) = &pass.curve {
            let static_wheel_n = &result.summary.static_wheel_force_n;
            let rail = (&mut peak[..], &statics[..], &mut wheel[..]);
            let outer_rail = &curves.outer_rail[span.clone()];
            loaded_rail(
                loads,
                (&curves.layout, outer_rail),
                x_m,
                static_wheel_n,
                rail,
            );
        }
        forces.static_axle_n.push(
            result
                .summary
                .static_wheel_force_n
                .iter()
                .map(|w| 2.0 * w)
                .collect(),
        );
        forces.peak_n.push(peak);
        forces.static_n.push(statics);
        forces.wheel_n.push(wheel);
    }
    Ok((forces, wheel_loads))
}

/// Peak and static ballast forces and peak wheel forces of one pass on the sleepers at `x_m`
/// (per sleeper and axle), aligned by position.
fn route_loads(result: &PassResult, x_m: &[f64]) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let loads = &result.sleepers;
    let axles = loads.axles;
    let mut peak = Vec::with_capacity(x_m.len() * axles);
    let mut statics = Vec::with_capacity(x_m.len() * axles);
    let mut wheel = Vec::with_capacity(x_m.len() * axles);
    for &x in x_m {
        let index = loads.x_m.partition_point(|&v| v < x - 1e-6);
        if index >= loads.x_m.len() || (loads.x_m[index] - x).abs() > 1e-6 {
            return Err(Error::Numerics(format!(
                "the pass did not report the sleeper at {x:.3} m; the run-in may be too short"
            )));
        }
        for axle in 0..axles {
            let (p, s) = (
                loads.peak_ballast_n[index * axles + axle],
                loads.static_n[index * axles + axle],
            );
            if !(p.is_finite() && s.is_finite() && s > 0.0) {
                return Err(Error::Numerics(format!(
                    "sleeper at {x:.3} m, axle {}: peak {p} N / static {s} N not usable; \
                     the run-in may be too short",
                    axle + 1
                )));
            }
            peak.push(p);
            statics.push(s);
            wheel.push(loads.peak_wheel_n[index * axles + axle].max(0.0));
        }
    }
    Ok((peak, statics, wheel))
}

/// The represented rail in the curves (docs/settlement.md §9, [`represented_rail`]; the
/// layout and, per sleeper of `sleeper_x_m`, whether it is the outer rail): the
/// peak ballast force of every sleeper in a curve (per axle, `peak_n` with its static value
/// `static_n`) and the peak wheel force (`wheel_n`, static `static_wheel_n` per axle) become
/// that rail's, n F + (ΔQ/Q_0) F_static with ΔQ toward it
/// ([`crate::solver::curve_loads::RailLoad`]). The static forces stay the straight track's,
/// the effective-load rule's reference (§1), so a law sees the curve's quasi-static load as
/// load: on a smooth curve A_eff = (n + ΔQ/Q_0) A_static.
fn loaded_rail(
    loads: &CurveLoads,
    (layout, outer_rail): (&Layout, &[bool]),
    sleeper_x_m: &[f64],
    static_wheel_n: &[f64],
    (peak_n, static_n, wheel_n): (&mut [f64], &[f64], &mut [f64]),
) {
    let axles = static_wheel_n.len();
    for (s, &x) in sleeper_x_m.iter().enumerate() {
        let point = layout.at(x);
        // Straight track keeps the vertical pass's forces bit for bit.
        if point.curvature_per_m == 0.0 {
            continue;
        }
        let rail = loads.rail(&point, outer_rail[s]);
        for (axle, &wheel_static) in static_wheel_n.iter().enumerate() {
            let k = s * axles + axle;
            peak_n[k] = rail.apply(peak_n[k], static_n[k]);
            wheel_n[k] = rail.apply(wheel_n[k], wheel_static);
        }
    }
}

/// The section across the boundary of `section` nearer to `x_m`, if there is one.
fn neighbour(
    section: usize,
    x_m: f64,
    profile: &Profile,
    ranges: &[(usize, usize)],
) -> Option<usize> {
    let (a, b) = ranges[section];
    let x = |sample: usize| profile.x0_m + sample as f64 * profile.dx_m;
    if x_m - x(a) < x(b) - x_m {
        section.checked_sub(1)
    } else {
        Some(section + 1).filter(|&n| n < ranges.len())
    }
}

/// The section holding position `x_m`; `None` past the last section the indices keep.
fn section_of(x_m: f64, profile: &Profile, ranges: &[(usize, usize)]) -> Option<usize> {
    let sample = ((x_m - profile.x0_m) / profile.dx_m).round().max(0.0) as usize;
    let k = ranges.partition_point(|&(_, b)| b <= sample);
    (k < ranges.len()).then_some(k)
}

/// Advances every sleeper's law by one cycle of traffic.
fn settle(
    sleepers: &mut Sleepers,
    traffic: &[Traffic],
    forces: &CycleForces,
    law: &Law,
    cycle: usize,
) -> Result<()> {
    // One buffer for every sleeper's blocks (each axle of each vehicle type): no allocation
    // per sleeper.
    let mut blocks = Vec::with_capacity(forces.static_axle_n.iter().map(Vec::len).sum());
    for s in 0..sleepers.x_m.len() {
        sleeper_blocks(sleepers, s, traffic, forces, &mut blocks)?;
        let increment = law
            .advance_bed(&mut sleepers.states[s], &blocks)
            .map_err(|e| settle_error(cycle, sleepers.x_m[s], e))?;
        // The stretch's scale multiplies the displacement, not the law's state: the law
        // continues from its own settlement, and 1.0 leaves every result bit-identical.
        sleepers.change_m[s] -= sleepers.settlement_scale[s] * increment;
    }
    Ok(())
}

/// The settlement (m, downwards positive) the sleepers of `spans` would take under `traffic`
/// with `forces`, from their states now, which are left as they are; 0 elsewhere. What the
/// loop's own law adds after a tamping before its recording ([`Care::retarget`]).
fn predicted_drop(
    sleepers: &Sleepers,
    spans: &[(usize, usize)],
    traffic: &[Traffic],
    forces: &CycleForces,
    law: &Law,
    cycle: usize,
) -> Result<Vec<f64>> {
    let mut drop_m = vec![0.0; sleepers.x_m.len()];
    let mut blocks = Vec::new();
    for &(a, b) in spans {
        for (s, drop) in drop_m.iter_mut().enumerate().take(b).skip(a) {
            sleeper_blocks(sleepers, s, traffic, forces, &mut blocks)?;
            let mut state = sleepers.states[s].clone();
            let increment = law
                .advance_bed(&mut state, &blocks)
                .map_err(|e| settle_error(cycle, sleepers.x_m[s], e))?;
            *drop = sleepers.settlement_scale[s] * increment;
        }
    }
    Ok(drop_m)
}

/// Sleeper `s`'s load blocks of one cycle of `traffic` (each axle of each vehicle type with
/// its passes) into `blocks`.
fn sleeper_blocks(
    sleepers: &Sleepers,
    s: usize,
    traffic: &[Traffic],
    forces: &CycleForces,
    blocks: &mut Vec<LoadBlock>,
) -> Result<()> {
    blocks.clear();
    for (t, item) in traffic.iter().enumerate() {
        let axles = forces.static_axle_n[t].len();
        for axle in 0..axles {
            let i = s * axles + axle;
            let statics = forces.static_n[t][i];
            let load = EffectiveLoad::from_peak(
                forces.static_axle_n[t][axle],
                statics,
                forces.peak_n[t][i],
                statics / sleepers.seat_stiffness_n_per_m[s],
            )?;
            blocks.push(LoadBlock::new(load, item.vehicles_per_cycle));
        }
    }
    Ok(())
}

fn settle_error(cycle: usize, x_m: f64, e: Error) -> Error {
    Error::Numerics(format!("cycle {cycle}, sleeper at {x_m:.2} m: {e}"))
}

/// SD of the D1 band-passed sleeper levels (m): the maintenance metric.
fn sleeper_sd(levels: &[f64], spacing_m: f64) -> f64 {
    quality::standard_deviation(&quality::band_pass(levels, spacing_m, &Band::D1))
}

/// The evolving track of one run: the running surface and the settlement under it, the
/// sleepers, the sections' maintenance state and the alignment.
struct Track {
    vertical: Vec<f64>,
    settlement: Vec<f64>,
    sleepers: Sleepers,
    /// The loaded surface's weights of the sleepers on the profile's grid (they do not move).
    surface: field::SurfaceWeights,
    maintenance: Vec<SectionMaintenance>,
    lateral: Option<LateralChannel>,
}

impl Track {
    /// The track at the start, its surface carrying the sleepers' initial levels.
    fn new(route: Route, sleepers: Sleepers, lateral: Option<LateralChannel>) -> Track {
        let mut track = Track {
            vertical: route.base.to_vec(),
            settlement: vec![0.0; route.base.len()],
            surface: surface_weights(route.profile, &sleepers, route.base.len()),
            sleepers,
            maintenance: vec![SectionMaintenance::default(); route.ranges.len()],
            lateral,
        };
        surface(
            &track.surface,
            route.base,
            &track.sleepers,
            &mut track.vertical,
            &mut track.settlement,
        );
        track
    }

    /// The windows of a local update after work changed the levels of the sleepers `changed`
    /// (ascending) since `parts` were computed; `None` where the update runs over the whole
    /// route: with the alignment channel (its forces come from the whole route's wheel-load
    /// histories), on a route whose track changes along it, when an emergency mask was put on
    /// or taken off since (or a worked section under one is to be checked), or when the
    /// windows together would run over the whole route anyway.
    fn local_windows(&self, route: Route, parts: &Parts, changed: &[usize]) -> Option<Vec<Window>> {
        let masked: Vec<(usize, usize)> = (0..route.ranges.len())
            .filter(|&k| self.maintenance[k].emergency)
            .map(|k| route.ranges[k])
            .collect();
        let pending = self.maintenance.iter().any(|m| m.emergency_check);
        if self.lateral.is_some() || pending || masked != parts.masked {
            return None;
        }
        update_windows(route, &self.sleepers, changed)
    }

    /// The running surface and the alignment after the sleepers changed.
    fn resurface(&mut self, route: Route) {
        surface(
            &self.surface,
            route.base,
            &self.sleepers,
            &mut self.vertical,
            &mut self.settlement,
        );
        if let Some(channel) = self.lateral.as_mut() {
            channel.update_alignment();
        }
    }
    /// The line-speed forces on the current geometry. A pass that diverges at every step (see
    /// [`Prepared::run`]) means the track there is beyond what the vehicle can run over: a track
    /// state for the policy, not the end of the run. The policy acts as an infrastructure
    /// manager would, one step at a time with the passes rerun after each ([`Remedy`]): urgent
    /// work on the section under the divergence (out of plan: an `urgent-tamping` event, or the
    /// renewal the tamping cap asks for), then on the neighbour across the nearer boundary (a
    /// level step has two sides), then the policy's renewal of the section if it has one, then
    /// an emergency speed restriction on the section and then on the neighbour (the traffic
    /// runs there at the restricted speed, [`mask`]). Each step is a warning. Without
    /// maintenance or outside the sections, or when even the restrictions do not make the
    /// track runnable, the divergence stands and is returned.
    fn runnable_forces<M: Rng + ?Sized>(
        &mut self,
        point: Point,
        route: Route,
        care: &mut Care,
        rng: &mut M,
        (outcome, tamped): (&mut Outcome, &mut [bool]),
        local: Option<(&Parts, &[usize])>,
    ) -> Result<Loads> {
        let Route {
            profile,
            passes,
            ranges,
            settings,
            ..
        } = route;
        let mut windows = local.and_then(|(parts, changed)| {
            self.local_windows(route, parts, changed)
                .map(|windows| (parts, windows))
        });
        let track = self;
        let mut treated = vec![false; ranges.len()];
        let mut renewed = vec![false; ranges.len()];
        // A section just worked under an emergency restriction (and its neighbours) had its
        // work: if it still cannot be run over, the restriction goes on at once.
        for k in (0..ranges.len()).filter(|&k| track.maintenance[k].emergency_check) {
            renewed[k] = true;
            let around = k.saturating_sub(1)..(k + 2).min(ranges.len());
            treated[around].iter_mut().for_each(|t| *t = true);
        }
        let mut changed = false;
        loop {
            let masked: Vec<(usize, usize)> = (0..ranges.len())
                .filter(|&k| track.maintenance[k].emergency)
                .map(|k| ranges[k])
                .collect();
            let forces = match &windows {
                Some((parts, windows)) => local_forces(
                    profile,
                    &track.vertical,
                    passes,
                    &track.sleepers,
                    ranges,
                    settings,
                    parts,
                    windows,
                )
                .map(|(line, parts)| (line, None, parts)),
                None => cycle_parts(
                    profile,
                    &track.vertical,
                    passes,
                    &track.sleepers,
                    ranges,
                    settings,
                    track.lateral.as_ref().map(|c| (c, c.passes())),
                    &masked,
                ),
            };
            let error = match forces {
                Ok((line, lateral, parts)) => {
                    outcome.warnings.extend(line.step_warnings.iter().cloned());
                    care.forces_changed();
                    changed |= care.end_checked_restrictions(
                        point,
                        &mut track.maintenance,
                        &mut outcome.events,
                    );
                    if changed {
                        care.refresh(
                            profile,
                            &track.vertical,
                            (&line, lateral.as_ref()),
                            &track.sleepers,
                            ranges,
                            settings,
                            &track.maintenance,
                            track.lateral.as_ref(),
                        )?;
                    }
                    return Ok(Loads {
                        line,
                        lateral,
                        parts,
                    });
                }
                Err(error) => error,
            };
            // A window a vehicle cannot run over: the full update, which takes the remedies.
            if windows.take().is_some() && matches!(error, Error::Divergence { .. }) {
                continue;
            }
            let Error::Divergence { x_m, message } = error else {
                return Err(error);
            };
            let under = track
                .sleepers
                .x_m
                .iter()
                .position(|&x| x >= x_m)
                .and_then(|s| track.sleepers.section[s]);
            let Some(under) = under else {
                return Err(Error::Divergence {
                    x_m,
                    message: format!(
                        "cycle {}: {message}; it lies outside the maintained sections",
                        point.cycle
                    ),
                });
            };
            let near = neighbour(under, x_m, profile, ranges);
            // The next remedy the policy can carry out (a refused one is passed over).
            let refusal = loop {
                let emergency = |k: usize| track.maintenance[k].emergency;
                // Replayed work (calibration): no work out of the record, but the restriction.
                let works = !care.replays();
                let remedy = if works && !treated[under] {
                    Remedy::Work(under)
                } else if let Some(n) = near.filter(|&n| works && !treated[n]) {
                    Remedy::Work(n)
                } else if works && care.renews() && !renewed[under] {
                    Remedy::Renew(under)
                } else if !emergency(under) {
                    Remedy::Restrict(under)
                } else if let Some(n) = near.filter(|&n| !emergency(n)) {
                    Remedy::Restrict(n)
                } else {
                    break Some(format!(
                        "neither out-of-plan work on section {under} (and its neighbour) nor an \
                         emergency speed restriction over them made it runnable"
                    ));
                };
                let (k, renew) = match remedy {
                    Remedy::Work(k) => (k, false),
                    Remedy::Renew(k) => (k, true),
                    Remedy::Restrict(k) => {
                        let Some(speed) = care.emergency(
                            point.years,
                            k,
                            &mut track.maintenance,
                            &track.sleepers,
                        )?
                        else {
                            break Some("the policy has no maintenance to act on it".into());
                        };
                        outcome.warnings.push(format!(
                            "cycle {}: {message}; out-of-plan work did not make section {k} \
                             runnable: emergency speed restriction to {speed} km/h over it from \
                             {:.3} years",
                            point.cycle, point.years
                        ));
                        break None;
                    }
                };
                treated[k] = true;
                renewed[k] |= renew;
                let refusal = care.out_of_plan(
                    point,
                    k,
                    &mut track.sleepers,
                    &mut track.maintenance,
                    rng,
                    outcome,
                    track.lateral.as_mut(),
                    renew,
                )?;
                match refusal {
                    // Without a policy deciding nobody acts on the track.
                    Some(why) if !care.decides() => break Some(why),
                    // No more work on the section: the next remedy.
                    Some(_) => continue,
                    None => {}
                }
                let renewal = outcome
                    .events
                    .last()
                    .is_some_and(|e| e.kind == EventKind::Renewal);
                renewed[k] |= renewal;
                tamped[k] = true;
                track.resurface(route);
                let done = if renew {
                    "renewed out of plan (tamping did not make it runnable)"
                } else {
                    "maintained out of plan"
                };
                outcome.warnings.push(format!(
                    "cycle {}: {message}; section {k} was {done}",
                    point.cycle
                ));
                break None;
            };
            if let Some(why) = refusal {
                return Err(Error::Divergence {
                    x_m,
                    message: format!("cycle {}: {message}; {why}", point.cycle),
                });
            }
            changed = true;
        }
    }
}

/// The next step on track a vehicle cannot run over ([`Track::runnable_forces`]).
#[derive(Debug, Clone, Copy)]
enum Remedy {
    /// Out-of-plan urgent work on the section.
    Work(usize),
    /// Out-of-plan renewal of the section.
    Renew(usize),
    /// An emergency speed restriction over the section.
    Restrict(usize),
}

/// The weights of the loaded surface ([`field::loaded_surface`]) of `sleepers` on the
/// `samples` samples of `profile`'s grid.
fn surface_weights(
    profile: &Profile,
    sleepers: &Sleepers,
    samples: usize,
) -> field::SurfaceWeights {
    field::SurfaceWeights::new(
        &sleepers.x_m,
        sleepers.beta_per_m,
        profile.x0_m,
        profile.dx_m,
        samples,
    )
}

/// The running surface: base profile plus the loaded-rail level of the sleeper level changes
/// (`weights`: [`surface_weights`] of the sleepers).
fn surface(
    weights: &field::SurfaceWeights,
    base: &[f64],
    sleepers: &Sleepers,
    vertical: &mut [f64],
    settlement: &mut [f64],
) {
    weights.apply(&sleepers.change_m, settlement);
    for ((v, s), b) in vertical.iter_mut().zip(settlement.iter_mut()).zip(base) {
        *v = b + *s;
        *s = -*s;
    }
}

fn snapshot(
    cycle: usize,
    vertical: &[f64],
    settlement: &[f64],
    lateral: Option<&LateralChannel>,
) -> Snapshot {
    Snapshot {
        cycle,
        vertical_m: vertical.to_vec(),
        settlement_m: settlement.to_vec(),
        lateral_m: lateral.map_or_else(Vec::new, |l| l.alignment_m.clone()),
    }
}

#[allow(clippy::too_many_arguments)]
fn record(
    outcome: &mut Outcome,
    cycle: usize,
    traffic_so_far: [f64; 3],
    profile: &Profile,
    (ranges, indices): (&[(usize, usize)], Vec<SectionQuality>),
    sleepers: &Sleepers,
    (forces, lateral): (&CycleForces, Option<(&LateralChannel, &LateralForces)>),
    tamped: &[bool],
) -> Result<()> {
    let lateral_rows = match lateral {
        Some((channel, forces)) => Some(channel.rows(profile, ranges, &sleepers.spans, forces)?),
        None => None,
    };
    for (section, quality) in indices.into_iter().enumerate() {
        let (a, b) = sleepers.spans[section];
        let settlements: Vec<f64> = (a..b).map(|s| -sleepers.change_m[s]).collect();
        let mean = settlements.iter().sum::<f64>() / settlements.len().max(1) as f64;
        let max = settlements.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
        let row = SectionRow {
            cycle,
            axles: traffic_so_far[0],
            mgt: traffic_so_far[1],
            years: traffic_so_far[2],
            section,
            quality,
            mean_settlement_m: mean,
            max_settlement_m: if max.is_finite() { max } else { 0.0 },
            peak_wheel_force_n: forces.section_wheel_n[section],
            peak_ballast_force_n: forces.section_ballast_n[section],
            tamped: tamped.get(section).copied().unwrap_or(false),
            lateral: lateral_rows.as_ref().map(|rows| rows[section]),
        };
        if !(row.quality.sd_d1_m.is_finite() && row.mean_settlement_m.is_finite()) {
            return Err(Error::Numerics(format!(
                "cycle {cycle}, section {section}: non-finite quality or settlement"
            )));
        }
        outcome.rows.push(row);
        for (vehicle, (wheel, ballast)) in forces
            .type_wheel_n
            .iter()
            .zip(&forces.type_ballast_n)
            .enumerate()
        {
            outcome.type_rows.push(TypeRow {
                cycle,
                section,
                vehicle,
                peak_wheel_force_n: wheel[section],
                peak_ballast_force_n: ballast[section],
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
