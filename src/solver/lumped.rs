//! The `lumped` solver: Hunt's equivalent one-DOF track (App. I, [`LumpedTrack`]) under each
//! wheel, coupled to the vehicle by unilateral Hertz contact (Hunt §3.3, eq 3.3 with the contact
//! spring): M_t ÿ + C_t ẏ + K_t y = P, compression δ = η_w - y (track-following wheel coordinate
//! minus track displacement; the track masses get no profile forcing, Hunt §3.2 [H]).
//!
//! Sleeper forces follow Hunt's Chapter 5 procedure: the dynamic track force under each wheel,
//! F = K_t y + C_t ẏ (the force the lumped track passes to its foundation), is spread over the
//! sleepers with the static Hetényi influence line of the pad-ballast series foundation
//! (normalised weights; [`crate::track::InfluenceLine`]). Without a sleeper mass the rail-seat
//! and ballast forces are then equal. The static reference F_static,ij is the same procedure
//! applied to the static wheel loads.

use nalgebra::{DMatrix, DVector};

use super::elements::{ViscousState, hertz_approach_m, hertz_force_n, hertz_tangent_n_per_m};
use super::seat_peaks::SeatPeaks;
use super::statics::{ContactMap, equilibrium};
use super::vehicle_state::VehicleState;
use super::{
    Histories, Integrator, Options, PassResult, StepSizes, Summary, TrackLayout, check_contacts,
    check_vehicle, damped_stability_limit, largest_mass_normalised_eigenvalue, pass_extent,
    profile_step_bound, sleeper_grid, step_count, step_size, track_acceleration_between,
};
use crate::error::Result;
use crate::profile::{Cursor, Geometry};
use crate::track::influence::{InfluenceRows, Phase};
use crate::track::lumped::JoinShare;
use crate::track::{InfluenceLine, LumpedTrack, Track};
use crate::vehicle::RailModel;
use crate::vehicle::modes::{FrictionState, damped_modes};

/// Steps per period of ω_max of the fast integrator: the same central-difference scheme at the
/// coarsest step whose peak wheel, peak ballast and per-sleeper ballast forces stay within 1 %
/// of the reference at 80 steps per period on Hunt's dipped welds on every shipped track
/// (convergence study in `docs/numerics.md` §11; checked by the `integrator` tests). Must stay
/// above π, the undamped stability limit ωΔt < 2.
pub const FAST_STEPS_PER_PERIOD: f64 = 17.0;

/// Steps of the fast integrator over the shortest defect feature (`Geometry::
/// shortest_vertical_feature_m`): Xiao's 0.1 m weld waves at 300 km/h pass in 1.2 ms, shorter
/// than the contact period, so the step must follow the shape there (`docs/numerics.md` §11).
/// 17, as per contact period: at 200 km/h 16 gave 112.5 µs, 0.7 % longer than the reference's
/// 111.7 µs for Xiao's vehicle; 17 gives 105.9 µs.
pub const FAST_STEPS_PER_FEATURE: f64 = 17.0;

/// Fraction of the damped stability limit of the explicitly integrated part of a coarse step
/// (the vehicle's suspension, friction locked: `damped_stability_limit` of its own ω_max and
/// γ_max) that the fast integrator's coarse step may reach. The wheel-Hertz-track subsystem is
/// implicit there ([`implicit_contact_step`]), so the stiff contact mode sets no limit; it is
/// not resolved either, and the coarse step is taken only where that mode carries nothing
/// (`docs/numerics.md` §11).
pub const COARSE_STABILITY_FRACTION: f64 = 0.9;

/// Decades by which the contact modes must have rung down after an abrupt change of the
/// forcing (a kink, a defect's end, a short defect) before the fast integrator leaves its fine
/// step: the time is this many decades of the slowest-decaying contact mode's envelope
/// exp(-ζωt) (`docs/numerics.md` §11).
pub const RING_DOWN_DECADES: f64 = 3.0;

/// Decades by which the contact modes ring down after an event on the fast integrator's fine
/// step before its step starts to grow (the graded step inside the windows): a step of k fine
/// steps is taken once the ringing has decayed by this many decades plus 2 log10 k, so that its
/// amplitude times the period error of the step (about k² times the fine step's) stays at the
/// fine step's after this many decades (`docs/numerics.md` §11).
pub const GRADED_FINE_DECADES: f64 = 0.5;

/// A jump Δκ in the curvature of a defect's shape (at the ends of a dipped weld's approaches,
/// say) changes the force a wheel of unsprung mass m_w needs to follow the rail by m_w v² Δκ
/// and starts a contact-mode ringing of that amplitude. Jumps whose force is below this
/// fraction of the smallest static wheel load are left to the coarse step (which keeps the
/// ringing's amplitude, its frequency a few per cent off; `docs/numerics.md` §11).
pub const EVENT_FORCE_FRACTION: f64 = 0.01;

/// A prepared lumped pass for one (vehicle, track, speed).
#[derive(Debug, Clone)]
pub struct LumpedPass {
    model: RailModel,
    track: Track,
    lumped: LumpedTrack,
    speed_m_s: f64,
    dt_s: f64,
    /// Fast integrator (step by accuracy, defects resolved) or the reference.
    integrator: Integrator,
    /// The step was chosen from the model (no user `dt_s`): the fast integrator may shorten it
    /// to resolve a geometry's defects and lengthen it where the forcing is smooth.
    automatic_step: bool,
    /// Longest coarse step of the fast integrator (s): [`COARSE_STABILITY_FRACTION`] of the
    /// damped stability limit of the vehicle alone (the contact is implicit on coarse steps);
    /// the profile's bound is applied per geometry. Zero (no coarse steps) when two wheels
    /// share a DOF, which the per-wheel implicit step does not handle.
    coarse_limit_s: f64,
    /// Longest step the fast integrator takes fully explicitly (s): [`COARSE_STABILITY_FRACTION`]
    /// of the damped stability limit of the whole system; a longer graded or coarse step takes
    /// the wheel-Hertz-track subsystem implicitly.
    explicit_limit_s: f64,
    /// Time for the contact modes to ring down by [`RING_DOWN_DECADES`] (s).
    ring_down_s: f64,
    static_vehicle: Vec<f64>,
    static_track: Vec<f64>,
    static_loads: Vec<f64>,
    record_histories: bool,
    /// The tracks along the pass; `lumped` is its base track's.
    along: Along,
}

/// The lumped track and the sleeper influence line of each track of a layout: a wheel takes
/// the track at its position (Hunt's equivalent track of that track, App. I; near a join, the
/// two tracks blended as the rail spreads the load across it, [`JoinShare`]) and spreads its
/// track force with that track's line.
#[derive(Debug, Clone)]
struct Along {
    layout: TrackLayout,
    lumped: Vec<LumpedTrack>,
    lines: Vec<InfluenceLine>,
    /// Each join of two tracks along the pass.
    joins: Vec<Join>,
}

/// A join: its position (m), the indices of the tracks before and after it, and the blend.
#[derive(Debug, Clone)]
struct Join {
    x_m: f64,
    before: usize,
    after: usize,
    share: JoinShare,
}

impl Along {
    fn new(layout: &TrackLayout) -> Along {
        let lumped: Vec<LumpedTrack> = layout.tracks().iter().map(Track::lumped).collect();
        let ei = layout.base().data.rail.bending_stiffness_n_m2;
        let joins = layout
            .joins()
            .map(|(x, before, after)| {
                let share = JoinShare::new(&lumped[before], &lumped[after], ei);
                Join {
                    x_m: x,
                    before,
                    after,
                    share,
                }
            })
            .collect();
        Along {
            layout: layout.clone(),
            lumped,
            lines: layout.tracks().iter().map(influence_line).collect(),
            joins,
        }
    }

    /// The lumped track under a wheel at `x_m`: inside a join's zone (the nearest join's, where
    /// a short segment puts two zones over each other) the blend across it.
    #[inline]
    fn lumped_at(&self, x_m: f64) -> LumpedTrack {
        let mut nearest: Option<(f64, &Join)> = None;
        for join in &self.joins {
            let a = x_m - join.x_m;
            if a.abs() < join.share.half_width_m() && nearest.is_none_or(|(b, _)| a.abs() < b.abs())
            {
                nearest = Some((a, join));
            }
        }
        match nearest {
            Some((a, join)) => {
                self.lumped[join.before].blend(&self.lumped[join.after], join.share.at(a))
            }
            None => self.lumped[self.layout.index_at(x_m)],
        }
    }

    /// Ground sleepers on each side of a wheel that the widest line reaches (on a grid of
    /// several spacings its metres over the closest gap).
    fn reach(&self) -> usize {
        let grid = self.layout.grid();
        if grid.is_uniform() {
            return self
                .lines
                .iter()
                .map(InfluenceLine::reach)
                .max()
                .unwrap_or(0);
        }
        let metres = self.lines.iter().map(|l| l.reach_m()).fold(0.0, f64::max);
        (metres / grid.min_gap_m()).ceil() as usize + 1
    }
}

/// The static Hetényi line of `track`'s pad-ballast series foundation.
fn influence_line(track: &Track) -> InfluenceLine {
    InfluenceLine::hetenyi(
        track.series_foundation_n_per_m2(),
        track.data.rail.bending_stiffness_n_m2,
        track.spacing_m(),
        track.sleeper_offset_m(),
    )
}

impl LumpedPass {
    /// [`LumpedPass::new`] on the base track of `layout`, each wheel then taking the track at
    /// its position; the step is the smallest any of its tracks needs (the coarse step too),
    /// the ring-down the longest.
    pub fn on_layout(
        model: RailModel,
        layout: &TrackLayout,
        speed_m_s: f64,
        profile_dx_m: f64,
        options: &Options,
    ) -> Result<LumpedPass> {
        let mut pass = LumpedPass::new(
            model.clone(),
            layout.base(),
            speed_m_s,
            profile_dx_m,
            options,
        )?;
        if layout.is_uniform() {
            return Ok(pass);
        }
        for track in &layout.tracks()[1..] {
            let other = LumpedPass::new(model.clone(), track, speed_m_s, profile_dx_m, options)?;
            pass.dt_s = pass.dt_s.min(other.dt_s);
            pass.coarse_limit_s = pass.coarse_limit_s.min(other.coarse_limit_s);
            pass.explicit_limit_s = pass.explicit_limit_s.min(other.explicit_limit_s);
            pass.ring_down_s = pass.ring_down_s.max(other.ring_down_s);
        }
        pass.along = Along::new(layout);
        Ok(pass)
    }

    /// The lumped track under a wheel at `x_m`.
    #[inline]
    fn lumped_at(&self, x_m: f64) -> LumpedTrack {
        self.along.lumped_at(x_m)
    }

    /// The ground index of the first sleeper of `line` (track `track` of the layout) at
    /// `rows` when the line's sleepers are consecutive ground sleepers of its spacing, else
    /// `None`. On a grid of several spacings the answer takes two searches of the grid's
    /// runs; a wheel keeps it in `known` until its line or its first sleeper changes (every
    /// sleeper bay or so), so the searches run once per bay instead of once per step.
    #[inline]
    fn first_ground(
        &self,
        known: &mut FirstGround,
        track: usize,
        line: &InfluenceLine,
        rows: &InfluenceRows,
    ) -> Option<i64> {
        let grid = self.along.layout.grid();
        if grid.is_uniform() {
            return Some(rows.first);
        }
        if (known.track, known.first) != (track, rows.first) {
            let x0 = line.sleeper_x_m(rows.first);
            let g0 = grid.nearest_index(x0);
            let last = g0 + rows.low.len() as i64 - 1;
            let consecutive = grid.x_m(g0) == x0 && grid.one_run_of(g0, last, line.spacing_m());
            *known = FirstGround {
                track,
                first: rows.first,
                ground: consecutive.then_some(g0),
            };
        }
        known.ground
    }

    /// Static state, influence line and step for `model` on `track` at `speed_m_s`.
    pub fn new(
        model: RailModel,
        track: &Track,
        speed_m_s: f64,
        profile_dx_m: f64,
        options: &Options,
    ) -> Result<LumpedPass> {
        let lumped = track.lumped();
        let context = format!(
            "vehicle '{}' on lumped track '{}'",
            model.name,
            track.name()
        );
        let (stiffness, force, contacts) = static_system(&model, &lumped);
        let guess = model.static_wheel_loads_n();
        let (state, loads) = equilibrium(
            &stiffness,
            &force,
            &contacts,
            model.hertz_coefficient_m_per_n_2_3,
            &guess,
            &context,
        )?;
        let n = model.len();
        let (omega_max, gamma_max) = highest_rates(&model, &lumped, &loads);
        let steps_per_period = match options.integrator {
            Integrator::Reference => options.steps_per_period,
            Integrator::Fast => FAST_STEPS_PER_PERIOD,
        };
        let stability_limit_s = damped_stability_limit(omega_max, gamma_max, 2.0);
        let ring_down_s = ring_down_s(&model, &lumped);
        let coarse_limit_s = coarse_limit_s(&model);
        let dt_s = step_size(
            2.0 * std::f64::consts::PI / (steps_per_period * omega_max),
            stability_limit_s,
            profile_dx_m,
            speed_m_s,
            options.dt_s,
            &context,
        )?;
        Ok(LumpedPass {
            along: Along::new(&TrackLayout::uniform(track.clone())),
            static_vehicle: state.as_slice()[..n].to_vec(),
            static_track: state.as_slice()[n..].to_vec(),
            static_loads: loads,
            model,
            track: track.clone(),
            lumped,
            speed_m_s,
            dt_s,
            integrator: options.integrator,
            automatic_step: options.dt_s.is_none(),
            coarse_limit_s,
            explicit_limit_s: COARSE_STABILITY_FRACTION * stability_limit_s,
            ring_down_s,
            record_histories: options.record_histories,
        })
    }

    /// The same pass at another step (the coarse step of the fast integrator in proportion).
    pub fn with_dt_s(&self, dt_s: f64) -> LumpedPass {
        LumpedPass {
            dt_s,
            coarse_limit_s: self.coarse_limit_s * dt_s / self.dt_s,
            explicit_limit_s: self.explicit_limit_s * dt_s / self.dt_s,
            ..self.clone()
        }
    }

    /// The time step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Vehicle DOFs plus one track mass per wheel.
    pub fn degrees_of_freedom(&self) -> usize {
        self.model.len() + self.model.wheels.len()
    }

    /// Static contact force of each wheel (N).
    pub fn static_loads_n(&self) -> &[f64] {
        &self.static_loads
    }

    /// Runs the pass over `geometry`: per step the named stages over [`LumpedState`] - contact
    /// and track forces, sleeper forces, vehicle and track advance - and the one divergence
    /// guard. Instants lie on the grid of the fine step `dt`; the fast integrator takes a
    /// step of `ratio` fine steps where its [`StepPlan`] allows, with the contact implicit
    /// when that step is beyond the explicit limit.
    pub fn run(&self, geometry: &Geometry) -> Result<PassResult> {
        let model = &self.model;
        let wheels = model.wheels.len();
        let (start, end) = pass_extent(geometry, model.length_m(), &model.name)?;
        let (v, dt) = (self.speed_m_s, self.step_over(geometry));
        let steps = step_count(end - start, v, dt, &model.name)?;
        let plan = self.step_plan(geometry, start, dt);
        let mut state = self.initial_state();
        let mut sleepers = sleeper_grid(geometry, self.along.layout.grid(), wheels);
        let mut peaks = SeatPeaks::new(&sleepers);
        let mut summary = Summary::start(&self.static_loads, dt, steps);
        let mut histories = self
            .record_histories
            .then(|| Histories::with_capacity(steps, wheels));
        let limit = 20.0 * self.static_loads.iter().copied().fold(0.0, f64::max);

        let mut sizes = StepSizes::uniform(dt);
        let mut place = PlanCursor::default();
        let mut taken = 0;
        let mut step = 0;
        while step <= steps {
            let t = step as f64 * dt;
            let x_front = start + v * t;
            let ratio = plan.ratio_at(&mut place, x_front, steps - step, &state.contact);
            let here = StepSizes {
                next_s: ratio as f64 * dt,
                ..sizes
            };
            self.contact_forces(&mut state, geometry, x_front, here, &mut summary);
            if let Some(h) = histories.as_mut() {
                h.push_step(t, x_front, &state.contact);
            }
            self.sleeper_forces(&mut state, &mut peaks);
            let coarse = ratio > plan.explicit_ratio;
            if coarse {
                self.keep_implicit_terms(&mut state);
            }
            state
                .vehicle
                .step_between(model, &state.contact, &state.acceleration, here);
            self.advance_track(&mut state, here);
            if coarse {
                self.implicit_contact(&mut state, here);
            }
            check_contacts(model, v, &state.axle_x, &state.contact, limit)?;
            check_vehicle(
                model,
                v,
                x_front,
                &state.vehicle.current,
                &self.static_vehicle,
            )?;
            sizes = here.then(here.next_s);
            step += ratio;
            taken += 1;
        }
        summary.steps = taken - 1;
        summary.peak_ballast_force_n = peaks.largest_n();
        peaks.write_into(&mut sleepers);
        sleepers.finish();
        Ok(PassResult {
            summary,
            wheel_offsets_m: model.wheels.iter().map(|w| w.offset_m).collect(),
            histories,
            sleepers,
        })
    }

    /// The step over `geometry`: the prepared one, for the fast integrator with an automatic
    /// step at most the time to cross the shortest defect feature in
    /// [`FAST_STEPS_PER_FEATURE`] steps.
    fn step_over(&self, geometry: &Geometry) -> f64 {
        match self.integrator {
            Integrator::Fast if self.automatic_step => {
                let feature = geometry.shortest_vertical_feature_m();
                self.dt_s
                    .min(feature / (self.speed_m_s * FAST_STEPS_PER_FEATURE))
            }
            _ => self.dt_s,
        }
    }

    /// Where the fast integrator may take longer steps over `geometry` (front axle from
    /// `start_m`, fine step `dt`): a coarse step of `ratio` fine steps, as long as
    /// [`COARSE_STABILITY_FRACTION`] of the stability limit and the profile's bound allow; the
    /// fine step from one coarse step before any wheel reaches an abrupt change of the forcing
    /// (`Geometry::vertical_events`: kinks, curvature jumps above [`EVENT_FORCE_FRACTION`], a
    /// short defect's whole support) until it leaves it, and from the start; after each such
    /// end a step that grows with the ring-down ([`GRADED_FINE_DECADES`]) up to the coarse step,
    /// reached at the latest [`RING_DOWN_DECADES`] after it. The reference integrator, a user
    /// step or a coarse step under two fine ones give the uniform grid.
    fn step_plan(&self, geometry: &Geometry, start_m: f64, dt: f64) -> StepPlan {
        let v = self.speed_m_s;
        let coarse = self
            .coarse_limit_s
            .min(profile_step_bound(geometry.dx_m(), v));
        let ratio = (coarse / dt).floor();
        if self.integrator != Integrator::Fast
            || !self.automatic_step
            || !(ratio >= 2.0 && self.ring_down_s.is_finite())
        {
            return StepPlan::uniform();
        }
        let ratio = ratio as usize;
        let explicit_ratio = ((self.explicit_limit_s / dt).floor() as usize).clamp(1, ratio);
        StepPlan::around_events(
            &self.model,
            &self.static_loads,
            geometry,
            start_m,
            (v, dt),
            (ratio, explicit_ratio),
            graded_distances_m(ratio, v, self.ring_down_s),
        )
    }

    /// The static state with every buffer of the time loop allocated.
    fn initial_state(&self) -> LumpedState {
        let wheels = self.model.wheels.len();
        let reach = self.along.reach() as i64;
        let grid = self.along.layout.grid();
        let bays = if grid.is_uniform() {
            (self.model.length_m() / self.track.spacing_m()).ceil() as i64
        } else {
            grid.most_within(self.model.length_m()) as i64
        };
        let span = (bays + 2 * reach + 4) as usize;
        LumpedState {
            vehicle: VehicleState::at_rest(&self.model, &self.static_vehicle),
            y: self.static_track.clone(),
            y_previous: self.static_track.clone(),
            dampers: self
                .static_track
                .iter()
                .map(|&yj| ViscousState::at_rest(self.lumped.damping_n_s_per_m, f64::INFINITY, yj))
                .collect(),
            contact: vec![0.0; wheels],
            acceleration: vec![0.0; wheels],
            track_force: vec![0.0; wheels],
            axle_x: vec![0.0; wheels],
            implicit: vec![ImplicitTerms::default(); wheels],
            tracks: vec![self.lumped; wheels],
            cursors: vec![Cursor::default(); wheels],
            reach,
            phases: vec![(0, Phase::default()); wheels],
            first_grounds: vec![FirstGround::UNKNOWN; wheels],
            dynamic_buffer: vec![0.0; span],
            static_buffer: vec![0.0; span],
        }
    }

    /// Hertz contact force, track acceleration and track force F = K_t y + C_t ẏ under each
    /// wheel, and the wheel-force peaks.
    fn contact_forces(
        &self,
        state: &mut LumpedState,
        geometry: &Geometry,
        x_front: f64,
        steps: StepSizes,
        summary: &mut Summary,
    ) {
        let g = self.model.hertz_coefficient_m_per_n_2_3;
        // Stage by stage over the wheels (each wheel's quantities depend on its own state
        // only): the independent wheels' divisions and roots overlap.
        for (j, wheel) in self.model.wheels.iter().enumerate() {
            let x = x_front - wheel.offset_m;
            let track = self.lumped_at(x);
            state.tracks[j] = track;
            state.dampers[j].set_damping(track.damping_n_s_per_m);
            let p = hertz_force_n(state.vehicle.current[wheel.dof] - state.y[j], g);
            state.axle_x[j] = x;
            state.contact[j] = p;
            summary.peak_wheel_force_n[j] = summary.peak_wheel_force_n[j].max(p);
            summary.min_wheel_force_n[j] = summary.min_wheel_force_n[j].min(p);
            summary.contact_loss |= p == 0.0;
        }
        for ((acceleration, cursor), &x) in state
            .acceleration
            .iter_mut()
            .zip(state.cursors.iter_mut())
            .zip(state.axle_x.iter())
        {
            *acceleration = track_acceleration_between(geometry, cursor, x, self.speed_m_s, steps);
        }
        for j in 0..state.y.len() {
            let y = state.y[j];
            state.track_force[j] = state.tracks[j].stiffness_n_per_m * y
                + state.dampers[j].force_uneven(y, steps.last_s, steps.before_s);
        }
    }

    /// Sleepers: every wheel's track force (and static load) superposed by the influence line,
    /// each sleeper attributed to the nearest axle.
    fn sleeper_forces(&self, state: &mut LumpedState, peaks: &mut SeatPeaks) {
        let grid = self.along.layout.grid();
        let LumpedState {
            axle_x,
            contact,
            track_force,
            phases,
            first_grounds,
            dynamic_buffer,
            static_buffer,
            reach,
            ..
        } = state;
        // Every wheel's line and place on it first: the divisions of independent wheels
        // overlap instead of each waiting behind the previous wheel's spread.
        for (place, &x) in phases.iter_mut().zip(axle_x.iter()) {
            let track = self.along.layout.index_at(x);
            *place = (track, self.along.lines[track].phase(x));
        }
        let low = grid.floor_index(axle_x[axle_x.len() - 1]) - *reach;
        dynamic_buffer.iter_mut().for_each(|value| *value = 0.0);
        static_buffer.iter_mut().for_each(|value| *value = 0.0);
        for (((&force, &reference), &(track, phase)), known) in track_force
            .iter()
            .zip(&self.static_loads)
            .zip(phases.iter())
            .zip(first_grounds.iter_mut())
        {
            let line = &self.along.lines[track];
            let rows = line.rows_at(phase);
            let width = rows.low.len();
            // The slot of the line's first sleeper when its sleepers are consecutive ground
            // sleepers (always on one grid; on several, everywhere but near a change).
            let first = self.first_ground(known, track, line, &rows);
            let start = first
                .and_then(|g| usize::try_from(g - low).ok())
                .filter(|&start| start + width <= dynamic_buffer.len());
            let Some(start) = start else {
                // Near a change of spacing: each sleeper of the line's grid (its track's) onto
                // the ground sleeper nearest it; the spread is approximate, its sum the
                // wheel's force.
                for (k, (&a, &b)) in rows.low.iter().zip(rows.high).enumerate() {
                    let ground = grid.nearest_index(line.sleeper_x_m(rows.first + k as i64));
                    let Ok(slot) = usize::try_from(ground - low) else {
                        continue;
                    };
                    if let (Some(dynamic), Some(fixed)) =
                        (dynamic_buffer.get_mut(slot), static_buffer.get_mut(slot))
                    {
                        let weight = rows.weight(a, b);
                        *dynamic += weight * force;
                        *fixed += weight * reference;
                    }
                }
                continue;
            };
            spread(
                &mut dynamic_buffer[start..start + width],
                &mut static_buffer[start..start + width],
                &rows,
                force,
                reference,
            );
        }
        peaks.record(grid, low, dynamic_buffer, static_buffer, contact, axle_x);
    }

    /// Before a coarse step: what [`LumpedPass::implicit_contact`] needs of the instants T and
    /// T-1 under each wheel (the central differences overwrite them).
    fn keep_implicit_terms(&self, state: &mut LumpedState) {
        let g = self.model.hertz_coefficient_m_per_n_2_3;
        let vehicle = &state.vehicle;
        for (j, wheel) in self.model.wheels.iter().enumerate() {
            let (y, y_previous) = (state.y[j], state.y_previous[j]);
            let compression = vehicle.current[wheel.dof] - y;
            let compression_previous = vehicle.previous[wheel.dof] - y_previous;
            state.implicit[j] = ImplicitTerms {
                hertz_tangent_n_per_m: hertz_tangent_n_per_m(compression, g),
                compression_difference_m: compression_previous - 2.0 * compression,
                track_difference_m: y_previous - 2.0 * y,
                track_previous_m: y_previous,
                damper_force_n: state.track_force[j] - state.tracks[j].stiffness_n_per_m * y,
            };
        }
    }

    /// The coarse step's implicit correction of each wheel and its track mass (the explicit
    /// central differences have run): [`implicit_contact_step`] with this wheel's mass, the
    /// lumped track under it and the terms kept before the step.
    fn implicit_contact(&self, state: &mut LumpedState, steps: StepSizes) {
        for (j, wheel) in self.model.wheels.iter().enumerate() {
            let track = state.tracks[j];
            let (z, y) = implicit_contact_step(
                ContactSubsystem {
                    wheel_mass_kg: self.model.dofs[wheel.dof].inertia,
                    track_mass_kg: track.mass_kg,
                    track_stiffness_n_per_m: track.stiffness_n_per_m,
                    track_damping_n_s_per_m: track.damping_n_s_per_m,
                },
                &state.implicit[j],
                state.vehicle.current[wheel.dof],
                state.y[j],
                steps,
            );
            state.vehicle.current[wheel.dof] = z;
            state.y[j] = y;
        }
    }

    /// Central difference of the lumped track masses: M_t ÿ = P - F (M_t of the track under
    /// each wheel).
    fn advance_track(&self, state: &mut LumpedState, steps: StepSizes) {
        for j in 0..state.y.len() {
            let mass = state.tracks[j].mass_kg;
            let next = steps.central_difference(
                state.y[j],
                state.y_previous[j],
                state.contact[j] - state.track_force[j],
                mass,
            );
            state.y_previous[j] = state.y[j];
            state.y[j] = next;
        }
    }
}

/// One wheel's track force `force` and static load `reference` added to the slots of its
/// line's sleepers, weighted by the line's `rows`. Slices in arguments, so that the compiler
/// knows they do not overlap.
#[inline]
fn spread(
    dynamic: &mut [f64],
    fixed: &mut [f64],
    rows: &InfluenceRows,
    force: f64,
    reference: f64,
) {
    let n = rows.low.len();
    let (dynamic, fixed) = (&mut dynamic[..n], &mut fixed[..n]);
    let (low, high) = (&rows.low[..n], &rows.high[..n]);
    for k in 0..n {
        let weight = rows.weight(low[k], high[k]);
        dynamic[k] += weight * force;
        fixed[k] += weight * reference;
    }
}

/// Where a pass may take longer steps than its fine one `dt`, as front-axle positions: the
/// intervals (sorted, disjoint) on the fine step, the instants after which the step grows
/// again, and the longest step (in fine steps; 1: a uniform grid). Shared by the lumped and
/// the beam fast paths.
pub(super) struct StepPlan {
    ratio: usize,
    /// Longest step taken with every force explicit; longer ones take the contact implicitly.
    explicit_ratio: usize,
    /// Distance the front axle travels in one fine step (m).
    fine_m: f64,
    /// From one coarse step before a wheel reaches an event to its leaving it.
    fine: Vec<(f64, f64)>,
    /// Where a wheel leaves an event, and the start of the pass (sorted).
    ends: Vec<f64>,
    /// `grown_m[k]`: distance after an end from which a step of k fine steps may be taken
    /// (k = 0..=ratio, non-decreasing; [`graded_distances_m`]).
    grown_m: Vec<f64>,
}

/// A pass's place in its [`StepPlan`]: the first fine interval not yet passed, the last end
/// passed (both only move forward).
#[derive(Debug, Default)]
pub(super) struct PlanCursor {
    fine: usize,
    end: usize,
}

impl StepPlan {
    /// The plan of a pass at `speed_m_s` on the fine step `dt` (`motion`) over `geometry`,
    /// front axle from `start_m`, with the longest step of `ratio` fine steps and the longest
    /// explicit one of `explicit_ratio` (`ratios`): the fine step from one longest step before
    /// any wheel of `model` reaches an event (`Geometry::vertical_events`: kinks, curvature
    /// jumps above [`EVENT_FORCE_FRACTION`] of the smallest of `static_loads`, a short defect's
    /// whole support) until it leaves it; after each such end and the start, a step of k fine
    /// steps from `grown_m[k]` on (k = 0..=ratio, non-decreasing).
    pub(super) fn around_events(
        model: &RailModel,
        static_loads: &[f64],
        geometry: &Geometry,
        start_m: f64,
        motion: (f64, f64),
        ratios: (usize, usize),
        grown_m: Vec<f64>,
    ) -> StepPlan {
        let ((v, dt), (ratio, explicit_ratio)) = (motion, ratios);
        let reach = v * dt * ratio as f64;
        // A defect crossed in fewer coarse steps than a feature needs is fine all along.
        let resolved = FAST_STEPS_PER_FEATURE * reach;
        let jump = model
            .wheels
            .iter()
            .zip(static_loads)
            .map(|(wheel, load)| {
                EVENT_FORCE_FRACTION * load / (model.dofs[wheel.dof].inertia * v * v)
            })
            .fold(f64::INFINITY, f64::min);
        let events = geometry.vertical_events(resolved, jump);
        let mut fine = Vec::with_capacity(events.len() * model.wheels.len());
        let mut ends = Vec::with_capacity(fine.capacity() + 1);
        ends.push(start_m);
        for (from, to) in events {
            for wheel in &model.wheels {
                fine.push((from + wheel.offset_m - reach, to + wheel.offset_m));
                ends.push(to + wheel.offset_m);
            }
        }
        fine.sort_by(|a, b| a.0.total_cmp(&b.0));
        ends.sort_by(f64::total_cmp);
        let mut merged: Vec<(f64, f64)> = Vec::with_capacity(fine.len());
        for (from, to) in fine {
            match merged.last_mut() {
                Some(last) if from <= last.1 => last.1 = last.1.max(to),
                _ => merged.push((from, to)),
            }
        }
        StepPlan {
            ratio,
            explicit_ratio,
            fine_m: v * dt,
            fine: merged,
            ends,
            grown_m,
        }
    }

    pub(super) fn uniform() -> StepPlan {
        StepPlan {
            ratio: 1,
            explicit_ratio: 1,
            fine_m: 0.0,
            fine: Vec::new(),
            ends: Vec::new(),
            grown_m: Vec::new(),
        }
    }

    /// Fine steps in the step from the front axle at `x_front_m` with `left` fine steps of
    /// the pass to go: the longest the ring-down since the last end allows, ending before the
    /// next fine interval and within the pass; 1 inside a fine interval or when a wheel was
    /// out of contact at the last instant (`contact_n`).
    #[inline]
    pub(super) fn ratio_at(
        &self,
        place: &mut PlanCursor,
        x_front_m: f64,
        left: usize,
        contact_n: &[f64],
    ) -> usize {
        if self.ratio == 1 || left < 2 {
            return 1;
        }
        while place.fine < self.fine.len() && self.fine[place.fine].1 < x_front_m {
            place.fine += 1;
        }
        while place.end + 1 < self.ends.len() && self.ends[place.end + 1] <= x_front_m {
            place.end += 1;
        }
        let since = x_front_m - self.ends[place.end];
        let mut ratio = self.ratio.min(left);
        while ratio > 1 && self.grown_m[ratio] > since {
            ratio -= 1;
        }
        if let Some(&(from, _)) = self.fine.get(place.fine) {
            while ratio > 1 && x_front_m + ratio as f64 * self.fine_m >= from {
                ratio -= 1;
            }
        }
        if ratio > 1 && contact_n.iter().all(|&p| p > 0.0) {
            ratio
        } else {
            1
        }
    }
}

/// The graded step after an abrupt change of the forcing: the distance (m, at `speed_m_s`)
/// after it from which a step of k fine steps may be taken, k = 0..=`ratio`. The contact
/// modes' ringing decays by a decade every `ring_down_s`/[`RING_DOWN_DECADES`], and a step of k
/// fine steps has about k² times the fine step's period error (central difference,
/// 2 asin(ωh/2)/(ωh) - 1 ≈ (ωh)²/24; the implicit step's 1 - 2 atan(ωh/2)/(ωh) ≈ (ωh)²/12), so
/// k is taken once the ringing is down by [`GRADED_FINE_DECADES`] + 2 log10 k decades: its
/// amplitude times its period error then stays at the fine step's after
/// [`GRADED_FINE_DECADES`]. Capped at the full ring-down, after which the coarse step is taken
/// as before (the contact mode at rest to 10⁻³).
pub(super) fn graded_distances_m(ratio: usize, speed_m_s: f64, ring_down_s: f64) -> Vec<f64> {
    let per_decade_s = ring_down_s / RING_DOWN_DECADES;
    (0..=ratio)
        .map(|k| {
            if k < 2 {
                return 0.0;
            }
            let decades = GRADED_FINE_DECADES + 2.0 * (k as f64).log10();
            speed_m_s * (decades * per_decade_s).min(ring_down_s)
        })
        .collect()
}

/// Masses and track constants of one wheel's wheel-Hertz-track subsystem.
#[derive(Debug, Clone, Copy)]
struct ContactSubsystem {
    wheel_mass_kg: f64,
    track_mass_kg: f64,
    track_stiffness_n_per_m: f64,
    track_damping_n_s_per_m: f64,
}

/// One wheel's terms from the instants T and T-1 for the implicit coarse step: the Hertz
/// tangent k_H at T, the second-difference remainders δ_{T-1} - 2δ_T and y_{T-1} - 2y_T of the
/// compression and the track displacement, y_{T-1}, and the track damper's force C ẏ_T.
#[derive(Debug, Clone, Copy, Default)]
struct ImplicitTerms {
    hertz_tangent_n_per_m: f64,
    compression_difference_m: f64,
    track_difference_m: f64,
    track_previous_m: f64,
    damper_force_n: f64,
}

/// The implicit coarse step of one wheel (DOF z, unsprung mass m_w) on its lumped track mass
/// (y; M_t, K_t, C_t), from the explicit central-difference results `z_explicit`,
/// `y_explicit` (every force at T). The Hertz force, the track spring and the track damper
/// are taken instead by Newmark's average acceleration (β = 1/4, γ = 1/2; Newmark 1959) in
/// its three-level form on the step (h' = `last_s`, h = `next_s`): P* = P_T + (k_H/4)
/// (δ_{T+1} - 2δ_T + δ_{T-1}) (the Hertz law linearised at T: one Newton iteration),
/// K_t y* = K_t (y_{T+1} + 2y_T + y_{T-1})/4, C_t ẏ* = C_t (y_{T+1} - y_{T-1})/(h + h'); the rest
/// of the wheel's forces (suspension, gravity, track-following forcing) stay explicit.
/// That is Hughes & Liu's (1978) implicit-explicit element partition: stable for any step
/// under the explicit elements' own limit, the contact mode (ω Δt up to about 3) kept bounded
/// without being resolved. With c_w = h(h + h')/(2m_w), c_t = h(h + h')/(2M_t) the correction
/// is the 2 x 2 linear system
/// (1 + a) z - a y = z_e - a s_δ,
/// -b z + (1 + b + e + g) y = y_e + b s_δ - e s_y + g y_{T-1} + c_t C_t ẏ_T,
/// a = c_w k_H/4, b = c_t k_H/4, e = c_t K_t/4, g = c_t C_t/(h + h'), s the remainders of
/// [`ImplicitTerms`]. Returns (z_{T+1}, y_{T+1}).
fn implicit_contact_step(
    system: ContactSubsystem,
    terms: &ImplicitTerms,
    z_explicit: f64,
    y_explicit: f64,
    steps: StepSizes,
) -> (f64, f64) {
    let (h, last) = (steps.next_s, steps.last_s);
    let span = 0.5 * h * (h + last);
    let (cw, ct) = (span / system.wheel_mass_kg, span / system.track_mass_kg);
    let k = terms.hertz_tangent_n_per_m;
    let a = 0.25 * cw * k;
    let b = 0.25 * ct * k;
    let e = 0.25 * ct * system.track_stiffness_n_per_m;
    let g = ct * system.track_damping_n_s_per_m / (h + last);
    let s = terms.compression_difference_m;
    let r1 = z_explicit - a * s;
    let r2 = y_explicit + b * s - e * terms.track_difference_m
        + g * terms.track_previous_m
        + ct * terms.damper_force_n;
    let diagonal = 1.0 + b + e + g;
    let determinant = (1.0 + a) * diagonal - a * b;
    (
        (r1 * diagonal + a * r2) / determinant,
        ((1.0 + a) * r2 + b * r1) / determinant,
    )
}

/// A wheel's line's first ground sleeper for one (track, first line sleeper):
/// [`LumpedPass::first_ground`]'s answer, kept.
#[derive(Debug, Clone, Copy)]
struct FirstGround {
    track: usize,
    first: i64,
    ground: Option<i64>,
}

impl FirstGround {
    /// Matches no line: the first call computes.
    const UNKNOWN: FirstGround = FirstGround {
        track: usize::MAX,
        first: i64::MIN,
        ground: None,
    };
}

/// The state of one lumped pass, allocated before the time loop.
struct LumpedState {
    vehicle: VehicleState,
    /// Lumped track displacement under each wheel, current and previous, and its dampers.
    y: Vec<f64>,
    y_previous: Vec<f64>,
    dampers: Vec<ViscousState>,
    /// Per wheel: contact force (N), track acceleration, track force (N), position (m).
    contact: Vec<f64>,
    acceleration: Vec<f64>,
    track_force: Vec<f64>,
    axle_x: Vec<f64>,
    /// Per wheel: the instants T and T-1 kept for a coarse step's implicit correction.
    implicit: Vec<ImplicitTerms>,
    /// Per wheel: the lumped track under it at this instant ([`LumpedPass::lumped_at`]).
    tracks: Vec<LumpedTrack>,
    /// Each wheel's place in the geometry (it only moves forward).
    cursors: Vec<Cursor>,
    /// Ground sleepers on each side of a wheel that its influence line reaches
    /// ([`Along::reach`]).
    reach: i64,
    /// Per wheel: the index of its track in the layout (its influence line) and its place on
    /// that line at this instant.
    phases: Vec<(usize, Phase)>,
    /// Per wheel: its line's first ground sleeper, kept ([`LumpedPass::first_ground`]).
    first_grounds: Vec<FirstGround>,
    /// Dynamic and static sleeper forces around the vehicle.
    dynamic_buffer: Vec<f64>,
    static_buffer: Vec<f64>,
}

/// Time for the contact modes of `model` on `track` to ring down by [`RING_DOWN_DECADES`]:
/// 3 ln 10/σ, σ = ζω the slowest decay among the damped modes (vehicle and lumped track
/// linearised at the static loads, friction locked; `vehicle::modes::damped_modes`) above
/// half the highest frequency. Infinite (no coarse steps) when that mode is undamped.
pub(super) fn ring_down_s(model: &RailModel, track: &LumpedTrack) -> f64 {
    let modes = damped_modes(model, track, FrictionState::Locked);
    let highest = modes.iter().map(|m| m.0).fold(0.0, f64::max);
    let decay = modes
        .iter()
        .filter(|m| m.0 >= 0.5 * highest)
        .map(|&(hz, ratio)| ratio * 2.0 * std::f64::consts::PI * hz)
        .fold(f64::INFINITY, f64::min);
    if decay > 0.0 && decay.is_finite() {
        RING_DOWN_DECADES * std::f64::consts::LN_10 / decay
    } else {
        f64::INFINITY
    }
}

/// The longest coarse step: [`COARSE_STABILITY_FRACTION`] of the damped stability limit of
/// the explicit part of a coarse step, the vehicle on its own (suspension stiffness with the
/// friction locked, its dampers, its masses; the contact and the track are implicit); zero
/// when two wheels share a DOF.
fn coarse_limit_s(model: &RailModel) -> f64 {
    let distinct = model
        .wheels
        .iter()
        .enumerate()
        .all(|(j, w)| model.wheels[..j].iter().all(|other| other.dof != w.dof));
    if !distinct {
        return 0.0;
    }
    let n = model.len();
    let mass: Vec<f64> = model.dofs.iter().map(|d| d.inertia).collect();
    let k = DMatrix::from_row_slice(n, n, &model.stiffness_matrix(true));
    let c = DMatrix::from_row_slice(n, n, &model.damping_matrix());
    let omega = largest_mass_normalised_eigenvalue(&k, &mass).sqrt();
    let gamma = largest_mass_normalised_eigenvalue(&c, &mass);
    COARSE_STABILITY_FRACTION * damped_stability_limit(omega, gamma, 2.0)
}

/// Linear static system: vehicle springs plus K_t per wheel, gravity, and the contact maps.
fn static_system(
    model: &RailModel,
    track: &LumpedTrack,
) -> (DMatrix<f64>, DVector<f64>, Vec<ContactMap>) {
    let n = model.len();
    let total = n + model.wheels.len();
    let vehicle = model.stiffness_matrix(false);
    let mut stiffness = DMatrix::from_fn(total, total, |r, c| {
        if r < n && c < n {
            vehicle[r * n + c]
        } else {
            0.0
        }
    });
    let force = DVector::from_fn(total, |i, _| {
        if i < n {
            model.dofs[i].constant_force_n
        } else {
            0.0
        }
    });
    let mut contacts = Vec::new();
    for (j, wheel) in model.wheels.iter().enumerate() {
        stiffness[(n + j, n + j)] = track.stiffness_n_per_m;
        contacts.push(ContactMap {
            terms: vec![(wheel.dof, 1.0), (n + j, -1.0)],
        });
    }
    (stiffness, force, contacts)
}

/// ω_max of the linearised vehicle (friction locked) on the lumped track with the Hertz
/// tangent at three times the static load (k_H × 1.44, docs/numerics.md §9), and the largest
/// damping rate γ_max of the vehicle dampers and the track damper (for the damped limit).
fn highest_rates(model: &RailModel, track: &LumpedTrack, loads: &[f64]) -> (f64, f64) {
    let n = model.len();
    let total = n + model.wheels.len();
    let vehicle = model.stiffness_matrix(true);
    let g = model.hertz_coefficient_m_per_n_2_3;
    let mut k = DMatrix::from_fn(total, total, |r, c| {
        if r < n && c < n {
            vehicle[r * n + c]
        } else {
            0.0
        }
    });
    let mass: Vec<f64> = (0..total)
        .map(|i| {
            if i < n {
                model.dofs[i].inertia
            } else {
                track.mass_kg
            }
        })
        .collect();
    for (j, wheel) in model.wheels.iter().enumerate() {
        let kh = hertz_tangent_n_per_m(hertz_approach_m(3.0 * loads[j], g), g);
        let t = n + j;
        k[(wheel.dof, wheel.dof)] += kh;
        k[(t, t)] += kh + track.stiffness_n_per_m;
        k[(wheel.dof, t)] -= kh;
        k[(t, wheel.dof)] -= kh;
    }
    let vehicle_damping = model.damping_matrix();
    let mut c = DMatrix::from_fn(total, total, |r, c| {
        if r < n && c < n {
            vehicle_damping[r * n + c]
        } else {
            0.0
        }
    });
    for j in 0..model.wheels.len() {
        c[(n + j, n + j)] = track.damping_n_s_per_m;
    }
    (
        largest_mass_normalised_eigenvalue(&k, &mass).sqrt(),
        largest_mass_normalised_eigenvalue(&c, &mass),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wheel of 1200 kg on a lumped track (250 kg, 1e8 N/m, 1e5 N s/m) over a linear
    /// contact spring of 2.5e9 N/m: a contact mode near 540 Hz.
    const SYSTEM: ContactSubsystem = ContactSubsystem {
        wheel_mass_kg: 1200.0,
        track_mass_kg: 250.0,
        track_stiffness_n_per_m: 1e8,
        track_damping_n_s_per_m: 1e5,
    };
    const CONTACT_N_PER_M: f64 = 2.5e9;

    /// The relative displacement δ = z - y after `steps` coarse steps of `h` from a
    /// displaced contact (gravity and the static load left out: the system is linear), and
    /// the largest |δ| on the way; `implicit` false takes the plain central differences.
    fn free_contact(h: f64, steps: usize, implicit: bool) -> (f64, f64) {
        let (mut z, mut y) = (1e-5, 0.0);
        let (mut z_previous, mut y_previous) = (z, y);
        let mut largest: f64 = 0.0;
        let sizes = StepSizes::uniform(h);
        for _ in 0..steps {
            let p = CONTACT_N_PER_M * (z - y);
            let velocity = (y - y_previous) / h;
            let damper = SYSTEM.track_damping_n_s_per_m * velocity;
            let z_explicit = sizes.central_difference(z, z_previous, -p, SYSTEM.wheel_mass_kg);
            let y_explicit = sizes.central_difference(
                y,
                y_previous,
                p - SYSTEM.track_stiffness_n_per_m * y - damper,
                SYSTEM.track_mass_kg,
            );
            let (z_next, y_next) = if implicit {
                let terms = ImplicitTerms {
                    hertz_tangent_n_per_m: CONTACT_N_PER_M,
                    compression_difference_m: (z_previous - y_previous) - 2.0 * (z - y),
                    track_difference_m: y_previous - 2.0 * y,
                    track_previous_m: y_previous,
                    damper_force_n: damper,
                };
                implicit_contact_step(SYSTEM, &terms, z_explicit, y_explicit, sizes)
            } else {
                (z_explicit, y_explicit)
            };
            (z_previous, y_previous, z, y) = (z, y, z_next, y_next);
            largest = largest.max((z - y).abs());
        }
        (z - y, largest)
    }

    #[test]
    fn the_implicit_contact_step_is_stable_beyond_the_explicit_limit() {
        // ω of the contact mode from the 2 x 2 eigenproblem (wheel free, track on K_t).
        let (m1, m2, k, kt) = (
            SYSTEM.wheel_mass_kg,
            SYSTEM.track_mass_kg,
            CONTACT_N_PER_M,
            SYSTEM.track_stiffness_n_per_m,
        );
        let (trace, det) = (k / m1 + (k + kt) / m2, k * kt / (m1 * m2));
        let omega = (0.5 * (trace + (trace * trace - 4.0 * det).sqrt())).sqrt();
        // At ωh = 3 (the explicit limit is ωh = 2) the central differences blow up, the
        // implicit step keeps the contact mode bounded and lets the damping take it down.
        let h = 3.0 / omega;
        let (_, explicit) = free_contact(h, 200, false);
        assert!(explicit > 1e-2, "{explicit}");
        // (δ sums both modes, so it may pass its start on the way, but stays of its order.)
        let (last, largest) = free_contact(h, 2000, true);
        assert!(largest < 2e-5, "{largest}");
        assert!(last.abs() < 1e-7, "{last}");
        // At a small step both schemes agree (the implicit one is consistent).
        let h = 0.01 / omega;
        let (a, _) = free_contact(h, 2000, false);
        let (b, _) = free_contact(h, 2000, true);
        assert!((a - b).abs() < 5e-3 * 1e-5, "{a} {b}");
    }

    #[test]
    fn the_implicit_contact_step_keeps_a_static_equilibrium() {
        // At rest under a load W the explicit results are the state itself, and so is the
        // implicit correction (to rounding).
        let load = 1.2e5;
        let y = load / SYSTEM.track_stiffness_n_per_m;
        let compression = load / CONTACT_N_PER_M;
        let z = y + compression;
        let terms = ImplicitTerms {
            hertz_tangent_n_per_m: CONTACT_N_PER_M,
            compression_difference_m: -compression,
            track_difference_m: -y,
            track_previous_m: y,
            damper_force_n: 0.0,
        };
        let steps = StepSizes {
            next_s: 6e-4,
            last_s: 8.5e-5,
            before_s: 8.5e-5,
        };
        let (z_next, y_next) = implicit_contact_step(SYSTEM, &terms, z, y, steps);
        assert!((z_next - z).abs() < 1e-12 * z, "{z_next} {z}");
        assert!((y_next - y).abs() < 1e-12 * y, "{y_next} {y}");
    }

    #[test]
    fn the_graded_step_grows_with_the_ring_down_to_the_coarse_step() {
        // 26.7 m/s, 39 ms to ring down by three decades: 0.347 m per decade.
        let (v, ring_down) = (26.7, 0.039);
        let per_decade = v * ring_down / RING_DOWN_DECADES;
        let grown = graded_distances_m(8, v, ring_down);
        assert_eq!(grown.len(), 9);
        assert_eq!((grown[0], grown[1]), (0.0, 0.0));
        // Two fine steps once down by GRADED_FINE_DECADES + log10 4, then k² per decade.
        let two = (GRADED_FINE_DECADES + 4f64.log10()) * per_decade;
        assert!((grown[2] - two).abs() < 1e-12, "{grown:?}");
        assert!((grown[4] - grown[2] - 2.0 * 2f64.log10() * per_decade).abs() < 1e-12);
        assert!(grown.windows(2).all(|w| w[0] <= w[1]), "{grown:?}");
        // Never later than the full ring-down, where the coarse step was taken before.
        assert!(grown[8] <= v * ring_down + 1e-12, "{grown:?}");
        assert_eq!(graded_distances_m(100, v, ring_down)[100], v * ring_down);
    }

    #[test]
    fn the_plan_is_fine_at_an_event_grows_after_it_and_shrinks_before_the_next() {
        let (v, dt, ring_down) = (26.7, 8.5e-5, 0.039);
        let fine_m = v * dt;
        let plan = StepPlan {
            ratio: 8,
            explicit_ratio: 4,
            fine_m,
            fine: vec![(9.9, 10.0), (12.0, 12.1)],
            ends: vec![0.0, 10.0, 12.1],
            grown_m: graded_distances_m(8, v, ring_down),
        };
        let contact = [1e5; 4];
        let mut place = PlanCursor::default();
        let mut x = 9.0;
        let mut ratios = Vec::new();
        while x < 12.5 {
            let ratio = plan.ratio_at(&mut place, x, 1_000_000, &contact);
            // Fine on the events' intervals; no step runs into one.
            let inside = plan.fine.iter().any(|&(a, b)| a <= x && x <= b);
            assert!(!inside || ratio == 1, "{x}");
            let end = x + ratio as f64 * fine_m;
            assert!(
                ratio == 1 || plan.fine.iter().all(|&(a, _)| end < a || x > a),
                "{x} {ratio}"
            );
            ratios.push((x, ratio));
            x += ratio as f64 * fine_m;
        }
        // After the event at 10 m the step grows step by step to the coarse one, which it
        // reaches before the full ring-down (1.04 m), and only ever grows until the approach
        // to the next event shrinks it.
        let after: Vec<usize> = ratios
            .iter()
            .filter(|(x, _)| *x > 10.0 && *x < 12.0 - 8.0 * fine_m)
            .map(|r| r.1)
            .collect();
        assert_eq!(after[0], 1);
        assert!(after.windows(2).all(|w| w[0] <= w[1]), "{after:?}");
        for k in 2..=8 {
            let first = ratios.iter().find(|r| r.0 > 10.0 && r.1 == k).unwrap().0;
            assert!(first - 10.0 >= plan.grown_m[k], "{k} {first}");
            assert!(first - 10.0 < plan.grown_m[k] + 8.0 * fine_m, "{k} {first}");
        }
        // Before the first event (10 m from the start, long rung down): coarse.
        assert_eq!(ratios[0].1, 8);
        // Near the end of the pass and out of contact: fine.
        assert_eq!(
            plan.ratio_at(&mut PlanCursor::default(), 9.0, 1, &contact),
            1
        );
        assert_eq!(
            plan.ratio_at(&mut PlanCursor::default(), 9.0, 5, &contact),
            5
        );
        let lost = [1e5, 0.0, 1e5, 1e5];
        assert_eq!(
            plan.ratio_at(&mut PlanCursor::default(), 9.0, 100, &lost),
            1
        );
    }

    #[test]
    fn the_coarse_step_of_the_wagon_is_beyond_the_explicit_limit_of_its_contact_mode() {
        let model = crate::vehicle::Vehicle::load("hunt-freight-25t")
            .unwrap()
            .rail_model();
        let track = Track::load("hunt-standard").unwrap();
        let pass = LumpedPass::new(model, &track, 96.0 / 3.6, 0.1, &Options::default()).unwrap();
        let (omega, _) = highest_rates(&pass.model, &pass.lumped, &pass.static_loads);
        // The implicit contact leaves only the vehicle's own modes to the stability limit.
        assert!(
            omega * pass.coarse_limit_s > 4.0,
            "{}",
            omega * pass.coarse_limit_s
        );
    }

    /// On a grid of two spacings (a 0.6 m deck between Hunt's standard track), a wheel's kept
    /// first ground sleeper is at every position of a sweep across both changes the one
    /// computed afresh: consecutive sleepers inside each piece, `None` where the line's
    /// sleepers straddle a change.
    #[test]
    fn a_wheels_kept_first_ground_sleeper_is_the_one_computed_afresh() {
        use crate::solver::grid::spaced;
        use crate::solver::layout::Piece;
        let (plain, deck) = (Track::load("hunt-standard").unwrap(), spaced(0.6, 0.13));
        let piece = |start_m: f64, track: &Track| Piece {
            start_m,
            track: track.clone(),
            label: "piece".into(),
        };
        let layout = TrackLayout::new(vec![
            piece(0.0, &plain),
            piece(40.0, &deck),
            piece(61.0, &plain),
        ])
        .unwrap();
        let model = crate::vehicle::Vehicle::load("hunt-freight-25t")
            .unwrap()
            .rail_model();
        let pass =
            LumpedPass::on_layout(model, &layout, 96.0 / 3.6, 0.1, &Options::default()).unwrap();
        let mut known = FirstGround::UNKNOWN;
        let (mut inside, mut straddling) = (0, 0);
        for i in 0..100_000 {
            let x = 20.0 + i as f64 * 0.0006;
            let track = layout.index_at(x);
            let line = &pass.along.lines[track];
            let rows = line.rows_at(line.phase(x));
            let kept = pass.first_ground(&mut known, track, line, &rows);
            let mut fresh = FirstGround::UNKNOWN;
            let afresh = pass.first_ground(&mut fresh, track, line, &rows);
            assert_eq!(kept, afresh, "x = {x} m");
            match kept {
                Some(_) => inside += 1,
                None => straddling += 1,
            }
        }
        assert!(inside > 0 && straddling > 0, "{inside} {straddling}");
    }
}
