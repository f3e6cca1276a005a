//! The beam pass in time. Each step is a sequence of named stages over plain state
//! ([`BeamState`]): contact forces at the wheels, wheel loads onto the modes, the rail at the
//! window sleepers, seat forces (pads, sleepers, ballast), pad forces onto the modes, sleeper
//! records, mode advance, vehicle advance and the one finiteness check. In the reference
//! integrator every force is explicit: the stages read step n and the two advances write step
//! n + 1. The fast integrator takes the sleeper sums by FFT and closes the step with the
//! implicit contact ([`super::implicit`]); with an automatic step it takes the variable step of
//! [`super::variable`] (instants on the grid of the fine step, steps of whole fine steps, every
//! two-step recursion in its uneven form). Nothing allocates in the loop.

use std::f64::consts::PI;

use super::BeamPass;
use super::implicit::{ContactScratch, ImplicitContact, explicit_weights};
use super::kernels::{LANES, backward, combine, dot, forward};
use super::modal::Propagator;
use super::spectral::Spectrum;
use super::statics::mean;
use crate::error::{Error, Result};
use crate::profile::{Cursor, Geometry};
use crate::solver::elements::hertz_force_n;
use crate::solver::lumped::{PlanCursor, StepPlan, graded_distances_m};
use crate::solver::seat_peaks::SeatPeaks;
use crate::solver::vehicle_state::VehicleState;
use crate::solver::{
    BeamTheory, Histories, Integrator, PassResult, StepSizes, Summary, check_contacts,
    check_vehicle, divergence, profile_step_bound, sleeper_grid, step_count, track_acceleration,
    track_acceleration_between,
};
use crate::track::Seat;

/// Where a pass runs: the window origin X0 at t = 0 (ground sleepers at the reference phase),
/// the front axle's start, the step count and the ground sleepers that ever enter the window.
struct Course {
    origin: f64,
    start: f64,
    steps: usize,
    /// Ground index of the first sleeper in the window, at s = l/2 at t = 0.
    first_ground: i64,
    ground_count: usize,
}

/// The sleepers in the window at one step: ground indices `low`, `low + 1`, ... at s_n in
/// (0, L); `base` is `low` in the ground-indexed levels. With `equal` they are the base track's
/// grid, s_n = s_0 + n l_s, s_0 in (0, l_s] (the angle-addition table and the FFT apply);
/// otherwise (a window across a change of sleeper spacing) s_n is `BeamState::window_s`.
#[derive(Debug, Clone, Copy)]
struct Window {
    low: i64,
    s0: f64,
    equal: bool,
    count: usize,
    /// `count` rounded up to whole kernel blocks.
    padded: usize,
    base: usize,
}

/// The state of one pass, allocated before the time loop.
struct BeamState {
    vehicle: VehicleState,
    /// Per wheel: contact force (N), track acceleration under it, position (m).
    contact: Vec<f64>,
    /// Fast path: the contact force of the last step, the explicit share of the contact mean
    /// that the advance applies, the implicit solve's unknowns and work space.
    contact_previous: Vec<f64>,
    contact_mean: Vec<f64>,
    contact_next: Vec<f64>,
    /// Fast path: β P_{n+1}, the implicit share the correction adds.
    contact_share: Vec<f64>,
    contact_scratch: ContactScratch,
    acceleration: Vec<f64>,
    axle_x: Vec<f64>,
    /// Fast path: each wheel's place in the geometry (it only moves forward).
    cursors: Vec<Cursor>,
    /// Modal coordinates q (and w), current and previous, and the modal force of this step.
    q: Vec<f64>,
    q_previous: Vec<f64>,
    w: Vec<f64>,
    w_previous: Vec<f64>,
    modal_force: Vec<f64>,
    /// Shape table of the window sleepers, mode-major: table[k * stride + n] = Z_k(s_n), rows
    /// padded to whole kernel blocks; Z_1 and 2 cos θ_n that seed it.
    stride: usize,
    table: Vec<f64>,
    first: Vec<f64>,
    two_cos: Vec<f64>,
    /// Per window sleeper: position in the window (m; written for windows of unequal
    /// spacing only), rail displacement, pad and ballast force.
    window_s: Vec<f64>,
    rail_z: Vec<f64>,
    pad_force: Vec<f64>,
    ballast_force: Vec<f64>,
    /// Ground-indexed sleeper, ballast and rail-seat displacements, levels [current, previous,
    /// older, next], rotated each step. Entries are written only while a sleeper is in the
    /// window: ahead of it every level is the rest state, behind it they are never read again.
    zs: [Vec<f64>; 4],
    zb: [Vec<f64>; 4],
    zr: [Vec<f64>; 4],
    /// Static rail-seat forces of the axles around the window (the sleeper peaks' reference).
    static_buffer: Vec<f64>,
    /// The fast path's DFT work space.
    spectrum: Spectrum,
    /// Each ground sleeper's track (index into the layout's tracks and `seats`).
    ground_track: Vec<usize>,
    /// Each track's seat coefficients at this pass's step.
    seats: Vec<SeatStep>,
}

/// One track's rail-seat coefficients for the seat stage: the springs and dampers of
/// `track::Seat` and the central-difference factors Δt²/m of its sleeper and ballast masses.
#[derive(Debug, Clone, Copy)]
struct SeatStep {
    kp: f64,
    cp: f64,
    kb: f64,
    cb: f64,
    kw: f64,
    cw: f64,
    kf: f64,
    cf: f64,
    sleeper_step: f64,
    ballast_step: f64,
}

impl SeatStep {
    fn new(seat: &Seat, dt: f64) -> SeatStep {
        SeatStep {
            kp: seat.pad_stiffness_n_per_m,
            cp: seat.pad_damping_n_s_per_m,
            kb: seat.ballast_stiffness_n_per_m,
            cb: seat.ballast_damping_n_s_per_m,
            kw: seat.shear_stiffness_n_per_m,
            cw: seat.shear_damping_n_s_per_m,
            kf: seat.subgrade_stiffness_n_per_m,
            cf: seat.subgrade_damping_n_s_per_m,
            sleeper_step: dt * dt / seat.sleeper_mass_kg,
            ballast_step: if seat.ballast_mass_kg > 0.0 {
                dt * dt / seat.ballast_mass_kg
            } else {
                0.0
            },
        }
    }
}

/// The shear force on a ballast mass at `z` from its neighbours `left` and `right` through
/// springs (or dampers) `k_left` and `k_right`; equal springs in the form k (2z - l - r).
#[inline]
fn coupling(k_left: f64, k_right: f64, z: f64, left: f64, right: f64) -> f64 {
    if k_left == k_right {
        k_left * (2.0 * z - left - right)
    } else {
        k_left * (z - left) + k_right * (z - right)
    }
}

/// The two-step forms of the seat stage around instant n: three-point backward velocities
/// over the last two steps h₁, h₂ and the central difference over the last and the next step
/// h', h. On the fine grid each is evaluated as the uniform formula (the reference's bits);
/// otherwise v = a₀ z_n + a₁ z_{n-1} + a₂ z_{n-2}, a₀ = (2h₁ + h₂)/(h₁(h₁ + h₂)),
/// a₁ = -(h₁ + h₂)/(h₁h₂), a₂ = h₁/(h₂(h₁ + h₂)) (exact for quadratics), and
/// z_{n+1} = z_n + (h/h')(z_n - z_{n-1}) + h(h + h')/2 Q/m (`docs/numerics.md` §11).
#[derive(Debug, Clone, Copy)]
struct Differences {
    uniform: bool,
    inverse_2dt: f64,
    velocity: [f64; 3],
    /// h/h' and h(h + h')/(2Δt²) (the factor on `SeatStep`'s Δt²/m).
    ratio: f64,
    span: f64,
}

impl Differences {
    /// Steps of `sizes` (s) on a grid of fine step `dt` (the step of `SeatStep`'s Δt²/m).
    fn new(sizes: StepSizes, dt: f64) -> Differences {
        let (h, last, before) = (sizes.next_s, sizes.last_s, sizes.before_s);
        Differences {
            uniform: h == dt && last == dt && before == dt,
            inverse_2dt: 1.0 / (2.0 * dt),
            velocity: [
                (2.0 * last + before) / (last * (last + before)),
                -(last + before) / (last * before),
                last / (before * (last + before)),
            ],
            ratio: h / last,
            span: 0.5 * h * (h + last) / (dt * dt),
        }
    }

    #[inline]
    fn velocity(&self, now: f64, previous: f64, older: f64) -> f64 {
        if self.uniform {
            (3.0 * now - 4.0 * previous + older) * self.inverse_2dt
        } else {
            self.velocity[0] * now + self.velocity[1] * previous + self.velocity[2] * older
        }
    }

    /// z_{n+1} from z_n, z_{n-1} and the force times `step` = Δt²/m.
    #[inline]
    fn advance(&self, now: f64, previous: f64, step: f64, force: f64) -> f64 {
        if self.uniform {
            2.0 * now - previous + step * force
        } else {
            now + self.ratio * (now - previous) + self.span * step * force
        }
    }
}

impl BeamState {
    /// Rotates the ground-indexed levels: next becomes current.
    fn rotate_levels(&mut self) {
        self.zs.rotate_right(1);
        self.zb.rotate_right(1);
        self.zr.rotate_right(1);
    }
}

impl BeamPass {
    /// Runs the pass over `geometry`. Instants lie on the grid of the step `dt_s`; the fast
    /// path with an automatic step takes steps of `ratio` of them where its [`StepPlan`]
    /// allows ([`BeamPass::step_plan`]), the reference always one.
    pub fn run(&self, geometry: &Geometry) -> Result<PassResult> {
        let model = &self.model;
        let wheels = model.wheels.len();
        let (v, dt) = (self.speed_m_s, self.dt_s);
        let course = self.course(geometry)?;
        let steps = course.steps;
        let plan = self.step_plan(geometry, course.start);
        let mut state = self.initial_state(&course);
        let mut sleepers = sleeper_grid(geometry, self.layout.grid(), wheels);
        let mut peaks = SeatPeaks::with_rail_seats(&sleepers);
        let mut summary = Summary::start(&self.static_loads, dt, steps);
        let mut histories = self
            .record_histories
            .then(|| Histories::with_capacity(steps, wheels));
        let limit = 20.0 * self.static_loads.iter().copied().fold(0.0, f64::max);

        let mut place = PlanCursor::default();
        // Steps (fine steps) next, last and before: the start is at rest (z_{-1} = z_0).
        let mut ratios = (1, 1, 1);
        let mut taken = 0;
        let mut step = 0;
        while step <= steps {
            let t = step as f64 * dt;
            let x_front = course.start + v * t;
            let next = plan.ratio_at(&mut place, x_front, steps - step, &state.contact);
            ratios = (next, ratios.1, ratios.2);
            let sizes = StepSizes {
                next_s: ratios.0 as f64 * dt,
                last_s: ratios.1 as f64 * dt,
                before_s: ratios.2 as f64 * dt,
            };
            self.contact_forces(&mut state, geometry, x_front, sizes, &mut summary);
            if let Some(h) = histories.as_mut() {
                h.push_step(t, x_front, &state.contact);
            }
            if step == 0 {
                state.contact_previous.copy_from_slice(&state.contact);
            }
            self.wheel_loads_on_modes(&mut state);
            let window = self.window(
                course.origin + v * t,
                course.first_ground,
                &mut state.window_s,
            );
            self.rail_at_sleepers(&mut state, &window);
            let differences = Differences::new(sizes, dt);
            self.seat_forces(&mut state, &window, differences, &mut summary);
            self.pads_on_modes(&mut state, &window);
            self.record_sleepers(&mut state, &window, &mut peaks);
            let (propagator, implicit) = self
                .tables
                .get(ratios.1, ratios.0)
                .unwrap_or((&self.propagator, &self.implicit));
            self.advance_modes(&mut state, propagator);
            state.rotate_levels();
            if self.integrator == Integrator::Fast {
                state
                    .vehicle
                    .step_between(model, &state.contact_mean, &state.acceleration, sizes);
                let ratio = ratios.0 as f64 / ratios.1 as f64;
                self.implicit_contact_forces(&mut state, x_front, ratio, propagator, implicit)?;
            } else {
                state
                    .vehicle
                    .step(model, &state.contact, &state.acceleration, dt);
            }
            self.check_finite(&state, taken, x_front, limit)?;
            step += ratios.0;
            taken += 1;
            ratios = (0, ratios.0, ratios.1);
        }
        summary.steps = taken - 1;
        peaks.write_into(&mut sleepers);
        sleepers.finish();
        Ok(PassResult {
            summary,
            wheel_offsets_m: model.wheels.iter().map(|w| w.offset_m).collect(),
            histories,
            sleepers,
        })
    }

    /// Where the fast path with an automatic step may take longer steps over `geometry`
    /// (front axle from `start_m`): the lumped fast path's plan (`lumped::StepPlan`), with the
    /// longest step the coarse limit of the explicit part and the profile's bound allow, the
    /// fine step around each event and a step that grows with the contact modes' ring-down
    /// after it (`docs/numerics.md` §7). Every step is taken with the contact implicit. The
    /// reference, a user step or a longest step under two fine ones give the uniform grid.
    fn step_plan(&self, geometry: &Geometry, start_m: f64) -> StepPlan {
        let (v, dt) = (self.speed_m_s, self.dt_s);
        let coarse = self
            .coarse_limit_s
            .min(profile_step_bound(geometry.dx_m(), v));
        let ratio = ((coarse / dt).floor() as usize).min(self.tables.ratio());
        if ratio < 2 {
            return StepPlan::uniform();
        }
        StepPlan::around_events(
            &self.model,
            &self.static_loads,
            geometry,
            start_m,
            (v, dt),
            (ratio, ratio),
            graded_distances_m(ratio, v, self.ring_down_s),
        )
    }

    /// Starts where the ground sleepers sit at the reference phase (mid-bay) of the window.
    fn course(&self, geometry: &Geometry) -> Result<Course> {
        let model = &self.model;
        let spacing = self.track.spacing_m();
        let offset = self.track.sleeper_offset_m();
        let nominal_front = geometry.start_m() + model.length_m();
        let end = geometry.end_m();
        if end <= nominal_front {
            return Err(Error::input(format!(
                "the geometry ({:.2} m) is not longer than vehicle '{}' ({:.2} m between outer axles)",
                end - geometry.start_m(),
                model.name,
                model.length_m()
            )));
        }
        let origin_index = ((nominal_front - self.front_s - offset) / spacing - 0.5).floor();
        let origin = offset + (origin_index + 0.5) * spacing;
        let start = origin + self.front_s;
        let steps = step_count(end - start, self.speed_m_s, self.dt_s, &model.name)?;
        let first_ground = origin_index as i64 + 1;
        let grid = self.layout.grid();
        let last_ground = if grid.is_uniform() {
            ((end - self.front_s + self.rail.length_m - offset) / spacing).ceil() as i64 + 1
        } else {
            // The statics hold the base track's grid at the reference phase in the first
            // window (the run-ins lie on the end tracks).
            let bays = self.sin_bay.len() as i64;
            let on_base = grid.x_m(first_ground) == offset + first_ground as f64 * spacing;
            if !(on_base && grid.one_run_of(first_ground, first_ground + bays, spacing)) {
                return Err(Error::input(format!(
                    "vehicle '{}': the pass starts within {:.1} m of a change of sleeper \
                     spacing; it must start on its first track's grid (a longer run-in)",
                    model.name, self.rail.length_m
                )));
            }
            grid.ceil_index(end - self.front_s + self.rail.length_m) + 1
        };
        Ok(Course {
            origin,
            start,
            steps,
            first_ground,
            ground_count: (last_ground - first_ground + 1) as usize,
        })
    }

    /// The static state with every buffer of the time loop allocated.
    fn initial_state(&self, course: &Course) -> BeamState {
        let levels = |values: &[f64]| -> [Vec<f64>; 4] {
            let level: Vec<f64> = (0..course.ground_count)
                .map(|n| values.get(n).copied().unwrap_or(0.0))
                .collect();
            [level.clone(), level.clone(), level.clone(), level]
        };
        let ballast: &[f64] = if self.seat.ballast_mass_kg > 0.0 {
            &self.static_ballast
        } else {
            &[]
        };
        let modes = self.rail.modes;
        let (static_q, static_w) = self.static_modal.split_at(modes);
        let capacity = self.capacity;
        let stride = capacity.next_multiple_of(LANES);
        let wheels = self.model.wheels.len();
        let reach = self.static_reach();
        let grid = self.layout.grid();
        BeamState {
            vehicle: VehicleState::at_rest(&self.model, &self.static_vehicle),
            contact: vec![0.0; wheels],
            contact_previous: vec![0.0; wheels],
            contact_mean: vec![0.0; wheels],
            contact_next: vec![0.0; wheels],
            contact_share: vec![0.0; wheels],
            contact_scratch: self.implicit.scratch(),
            acceleration: vec![0.0; wheels],
            axle_x: vec![0.0; wheels],
            cursors: vec![Cursor::default(); wheels],
            q: static_q.to_vec(),
            q_previous: static_q.to_vec(),
            w: static_w.to_vec(),
            w_previous: static_w.to_vec(),
            modal_force: vec![0.0; modes],
            stride,
            table: vec![0.0; modes * stride],
            first: vec![0.0; stride],
            two_cos: vec![0.0; stride],
            window_s: vec![0.0; capacity],
            rail_z: vec![0.0; stride],
            pad_force: vec![0.0; stride],
            ballast_force: vec![0.0; stride],
            zs: levels(&self.static_sleepers),
            zb: levels(ballast),
            zr: levels(&self.static_rail_at_sleepers()),
            static_buffer: vec![0.0; capacity + 2 * reach + 4],
            spectrum: self.transform.spectrum(modes),
            ground_track: (0..course.ground_count)
                .map(|n| {
                    let index = course.first_ground + n as i64;
                    self.layout.index_at(grid.x_m(index))
                })
                .collect(),
            seats: self
                .layout
                .tracks()
                .iter()
                .map(|track| SeatStep::new(&track.seat, self.dt_s))
                .collect(),
        }
    }

    /// Ground sleepers on each side of an axle that the static lines reach (the widest
    /// line's; on a grid of several spacings its metres over the closest gap).
    fn static_reach(&self) -> usize {
        let grid = self.layout.grid();
        if grid.is_uniform() {
            return self
                .static_lines
                .iter()
                .map(|l| l.reach())
                .max()
                .unwrap_or(0);
        }
        let metres = self
            .static_lines
            .iter()
            .map(|l| l.reach_m())
            .fold(0.0, f64::max);
        (metres / grid.min_gap_m()).ceil() as usize + 1
    }

    /// Hertz contact forces from the rail displacement under each wheel, the track
    /// acceleration there, and the wheel-force peaks.
    fn contact_forces(
        &self,
        state: &mut BeamState,
        geometry: &Geometry,
        x_front: f64,
        sizes: StepSizes,
        summary: &mut Summary,
    ) {
        let modes = self.rail.modes;
        let g = self.model.hertz_coefficient_m_per_n_2_3;
        let v = self.speed_m_s;
        for (j, wheel) in self.model.wheels.iter().enumerate() {
            let x = x_front - wheel.offset_m;
            let shape = &self.wheel_shapes[j * modes..(j + 1) * modes];
            let p = hertz_force_n(state.vehicle.current[wheel.dof] - dot(shape, &state.q), g);
            state.axle_x[j] = x;
            state.contact[j] = p;
            summary.peak_wheel_force_n[j] = summary.peak_wheel_force_n[j].max(p);
            summary.min_wheel_force_n[j] = summary.min_wheel_force_n[j].min(p);
            summary.contact_loss |= p == 0.0;
            state.acceleration[j] = if self.integrator == Integrator::Fast {
                track_acceleration_between(geometry, &mut state.cursors[j], x, v, sizes)
            } else {
                track_acceleration(geometry, x, v, self.dt_s)
            };
        }
    }

    /// F_k = Σ_j P_j Z_k(s_j); on the fast path P_j is the explicit share of the contact mean,
    /// β P_{n-1} + (1 - 2β) P_n ([`super::implicit`]).
    fn wheel_loads_on_modes(&self, state: &mut BeamState) {
        let loads = if self.integrator == Integrator::Fast {
            let (older, now) = explicit_weights();
            for ((mean, &p), &p_old) in state
                .contact_mean
                .iter_mut()
                .zip(&state.contact)
                .zip(&state.contact_previous)
            {
                *mean = older * p_old + now * p;
            }
            &state.contact_mean
        } else {
            &state.contact
        };
        combine(loads, &self.wheel_shapes, &mut state.modal_force);
    }

    /// The ground sleepers in the window whose origin is at `window_origin`; on a grid of
    /// several spacings their positions in the window go to `window_s`.
    fn window(&self, window_origin: f64, first_ground: i64, window_s: &mut [f64]) -> Window {
        let spacing = self.track.spacing_m();
        let grid = self.layout.grid();
        if !grid.is_uniform() {
            let low = grid.floor_index(window_origin) + 1;
            let mut count = 0;
            while count < self.capacity {
                let s = grid.x_m(low + count as i64) - window_origin;
                if s >= self.rail.length_m {
                    break;
                }
                window_s[count] = s;
                count += 1;
            }
            let bays = self.sin_bay.len();
            let equal =
                count <= bays && grid.one_run_of(low, low + count.max(1) as i64 - 1, spacing);
            return Window {
                low,
                s0: window_s[0],
                equal,
                count,
                padded: count.next_multiple_of(LANES),
                base: (low - first_ground) as usize,
            };
        }
        let offset = self.track.sleeper_offset_m();
        let low = ((window_origin - offset) / spacing).floor() as i64 + 1;
        let s0 = offset + low as f64 * spacing - window_origin;
        let count = (((self.rail.length_m - s0) / spacing).ceil().max(0.0) as usize)
            .min(self.sin_bay.len());
        Window {
            low,
            s0,
            equal: true,
            count,
            padded: count.next_multiple_of(LANES),
            base: (low - first_ground) as usize,
        }
    }

    /// Z_k(s_n) for every mode by the Chebyshev recurrence, fused with the rail displacement
    /// z_r(s_n) = Σ_k q_k Z_k(s_n). Z_1 and 2 cos θ_n come by angle addition from one sin_cos
    /// and the table of nπ/N; lanes n >= count are zero. The fast path takes the same sums by
    /// FFT ([`super::spectral`]) and writes no table.
    fn rail_at_sleepers(&self, state: &mut BeamState, window: &Window) {
        let (sin0, cos0) = (PI / self.rail.length_m * window.s0).sin_cos();
        if self.integrator == Integrator::Fast && window.equal {
            self.transform.rail_at_sleepers(
                &mut state.spectrum,
                sin0,
                cos0,
                &state.q,
                &mut state.rail_z[..window.count],
            );
            return;
        }
        let first = &mut state.first[..window.padded];
        let two_cos = &mut state.two_cos[..window.padded];
        let pad_force = &mut state.pad_force[..window.padded];
        for n in 0..window.padded {
            if n >= window.count {
                first[n] = 0.0;
                two_cos[n] = 0.0;
                pad_force[n] = 0.0;
            } else if window.equal {
                let sin_n = sin0 * self.cos_bay[n] + cos0 * self.sin_bay[n];
                let cos_n = cos0 * self.cos_bay[n] - sin0 * self.sin_bay[n];
                first[n] = self.rail.amplitude * sin_n;
                two_cos[n] = 2.0 * cos_n;
            } else {
                // Across a change of spacing: each sleeper's own angle.
                let (sin_n, cos_n) = (PI / self.rail.length_m * state.window_s[n]).sin_cos();
                first[n] = self.rail.amplitude * sin_n;
                two_cos[n] = 2.0 * cos_n;
            }
        }
        forward(
            self.avx2,
            &state.first[..window.padded],
            &state.two_cos[..window.padded],
            &state.q,
            &mut state.table,
            state.stride,
            &mut state.rail_z[..window.padded],
        );
    }

    /// Pads, sleepers and ballast of the window sleepers: forces from step n (three-point
    /// backward velocities), displacements at n + 1 by central difference. The rail velocity at
    /// a moving sleeper is the backward difference of z_r following it, ∂z_r/∂t - v ∂z_r/∂s.
    fn seat_forces(
        &self,
        state: &mut BeamState,
        window: &Window,
        differences: Differences,
        summary: &mut Summary,
    ) {
        let has_ballast = self.seat.ballast_mass_kg > 0.0;
        let d = differences;
        let count = window.count;
        let range = window.base..window.base + count;
        let seats = &state.seats[..];
        let track = &state.ground_track[range.clone()];
        let [zs_now, zs_previous, zs_older, zs_next] = &mut state.zs;
        let (zs_now, zs_previous, zs_older, zs_next) = (
            &zs_now[range.clone()],
            &zs_previous[range.clone()],
            &zs_older[range.clone()],
            &mut zs_next[range.clone()],
        );
        let [zb_now, zb_previous, zb_older, zb_next] = &mut state.zb;
        let (zb_now, zb_previous, zb_older, zb_next) = (
            &zb_now[range.clone()],
            &zb_previous[range.clone()],
            &zb_older[range.clone()],
            &mut zb_next[range.clone()],
        );
        let [zr_now, zr_previous, zr_older, _] = &mut state.zr;
        let (zr_now, zr_previous, zr_older) = (
            &mut zr_now[range.clone()],
            &zr_previous[range.clone()],
            &zr_older[range],
        );
        let rail_z = &state.rail_z[..count];
        let pad_force = &mut state.pad_force[..count];
        let ballast_force = &mut state.ballast_force[..count];
        let ballast_velocity =
            |n: usize| -> f64 { d.velocity(zb_now[n], zb_previous[n], zb_older[n]) };
        for n in 0..count {
            // Each sleeper's seat is its own track's (`TrackLayout`).
            let seat = &seats[track[n]];
            let rail_now = rail_z[n];
            zr_now[n] = rail_now;
            let rail_dz = d.velocity(rail_now, zr_previous[n], zr_older[n]);
            let sleeper_z = zs_now[n];
            let sleeper_dz = d.velocity(sleeper_z, zs_previous[n], zs_older[n]);
            let pad = seat.kp * (rail_now - sleeper_z) + seat.cp * (rail_dz - sleeper_dz);
            let (ballast_z, ballast_dz) = if has_ballast {
                (zb_now[n], ballast_velocity(n))
            } else {
                (0.0, 0.0)
            };
            let ballast = seat.kb * (sleeper_z - ballast_z) + seat.cb * (sleeper_dz - ballast_dz);
            pad_force[n] = pad;
            ballast_force[n] = ballast;
            zs_next[n] = d.advance(sleeper_z, zs_previous[n], seat.sleeper_step, pad - ballast);
            if has_ballast {
                // Neighbours outside the window are held at zero (through the seat's own
                // spring); a spring between two seats is the mean of theirs.
                let (left, left_dz, kl, cl) = if n > 0 {
                    let other = &seats[track[n - 1]];
                    (
                        zb_now[n - 1],
                        ballast_velocity(n - 1),
                        mean(other.kw, seat.kw),
                        mean(other.cw, seat.cw),
                    )
                } else {
                    (0.0, 0.0, seat.kw, seat.cw)
                };
                let (right, right_dz, kr, cr) = if n + 1 < count {
                    let other = &seats[track[n + 1]];
                    (
                        zb_now[n + 1],
                        ballast_velocity(n + 1),
                        mean(seat.kw, other.kw),
                        mean(seat.cw, other.cw),
                    )
                } else {
                    (0.0, 0.0, seat.kw, seat.cw)
                };
                let shear = coupling(kl, kr, ballast_z, left, right)
                    + coupling(cl, cr, ballast_dz, left_dz, right_dz);
                let ground = seat.kf * ballast_z + seat.cf * ballast_dz;
                zb_next[n] = d.advance(
                    ballast_z,
                    zb_previous[n],
                    seat.ballast_step,
                    ballast - ground - shear,
                );
            }
            summary.peak_ballast_force_n = summary.peak_ballast_force_n.max(ballast);
        }
    }

    /// F_k -= Σ_n R_n Z_k(s_n) (fast path on equally spaced sleepers: by FFT).
    fn pads_on_modes(&self, state: &mut BeamState, window: &Window) {
        if self.integrator == Integrator::Fast && window.equal {
            self.transform.pads_on_modes(
                &mut state.spectrum,
                &state.pad_force[..window.count],
                &mut state.modal_force,
            );
            return;
        }
        backward(
            self.avx2,
            &state.table,
            state.stride,
            &state.pad_force[..window.padded],
            &mut state.modal_force,
        );
    }

    /// Per-axle peaks of the window sleepers against their static reference: the influence
    /// line of each axle's static load (the line of the track under the axle), each sleeper
    /// assigned to its nearest axle (by runs of sleepers, [`SeatPeaks`]).
    fn record_sleepers(&self, state: &mut BeamState, window: &Window, peaks: &mut SeatPeaks) {
        let grid = self.layout.grid();
        let reach = self.static_reach();
        // Slot 0 of the buffer is ground sleeper `buffer_low`; the window's sleepers start at
        // slot reach + 1.
        let buffer_low = window.low - reach as i64 - 1;
        let slots = state.static_buffer.len();
        let buffer = &mut state.static_buffer;
        buffer.iter_mut().for_each(|value| *value = 0.0);
        for (&x, &reference) in state.axle_x.iter().zip(&self.static_loads) {
            let line = &self.static_lines[self.layout.index_at(x)];
            let rows = line.rows(x);
            let start = usize::try_from(rows.first - buffer_low)
                .ok()
                .filter(|&start| start + rows.low.len() <= slots);
            if let (true, Some(start)) = (grid.is_uniform(), start) {
                // One grid: the line's sleepers are consecutive ground sleepers.
                for ((value, &low), &high) in buffer[start..start + rows.low.len()]
                    .iter_mut()
                    .zip(rows.low)
                    .zip(rows.high)
                {
                    *value += rows.weight(low, high) * reference;
                }
                continue;
            }
            for (k, (&low, &high)) in rows.low.iter().zip(rows.high).enumerate() {
                let index = rows.first + k as i64;
                // On a grid of several spacings a line's sleeper (its track's grid) is the
                // ground sleeper nearest it: near a join the reference is approximate, its sum
                // the axle's load.
                let ground = if grid.is_uniform() {
                    index
                } else {
                    grid.nearest_index(line.sleeper_x_m(index))
                };
                let slot = ground - buffer_low;
                if slot >= 0 && (slot as usize) < slots {
                    buffer[slot as usize] += rows.weight(low, high) * reference;
                }
            }
        }
        let count = window.count;
        peaks.record_seats(
            grid,
            window.low,
            &state.pad_force[..count],
            &state.ballast_force[..count],
            &state.static_buffer[reach + 1..reach + 1 + count],
            &state.contact,
            &state.axle_x,
        );
    }

    /// Advances the rail modes with the exact two-step propagator `p` (on uneven steps its
    /// factor of x_{n-1}, [`Propagator::uneven`]).
    fn advance_modes(&self, state: &mut BeamState, p: &Propagator) {
        let BeamState {
            q,
            q_previous,
            w,
            w_previous,
            modal_force,
            ..
        } = state;
        // Every slice cut to the modes, so that the loops run without bounds checks.
        let n = self.rail.modes;
        let (q, q_previous, modal_force) = (&mut q[..n], &mut q_previous[..n], &modal_force[..n]);
        let (a11, b1) = (&p.a11[..n], &p.b1[..n]);
        let timoshenko = self.rail.theory == BeamTheory::Timoshenko;
        if !p.m11.is_empty() && !timoshenko {
            // An uneven pair on the Euler rail: one coordinate per mode (no rotations).
            let m11 = &p.m11[..n];
            for k in 0..n {
                let qk = q[k];
                q[k] = a11[k] * qk - m11[k] * q_previous[k] + b1[k] * modal_force[k];
                q_previous[k] = qk;
            }
        } else if !p.m11.is_empty() {
            let (w, w_previous) = (&mut w[..n], &mut w_previous[..n]);
            let (a12, a22, b2) = (&p.a12[..n], &p.a22[..n], &p.b2[..n]);
            let (m11, m12, m22) = (&p.m11[..n], &p.m12[..n], &p.m22[..n]);
            for k in 0..n {
                let (qk, wk, f) = (q[k], w[k], modal_force[k]);
                let (q_old, w_old) = (q_previous[k], w_previous[k]);
                q[k] = a11[k] * qk + a12[k] * wk - m11[k] * q_old - m12[k] * w_old + b1[k] * f;
                w[k] = a12[k] * qk + a22[k] * wk - m12[k] * q_old - m22[k] * w_old + b2[k] * f;
                q_previous[k] = qk;
                w_previous[k] = wk;
            }
        } else if timoshenko {
            let (w, w_previous) = (&mut w[..n], &mut w_previous[..n]);
            let (a12, a22, b2) = (&p.a12[..n], &p.a22[..n], &p.b2[..n]);
            for k in 0..n {
                let (qk, wk, f) = (q[k], w[k], modal_force[k]);
                let q_next = a11[k] * qk + a12[k] * wk - q_previous[k] + b1[k] * f;
                let w_next = a12[k] * qk + a22[k] * wk - w_previous[k] + b2[k] * f;
                q_previous[k] = qk;
                w_previous[k] = wk;
                q[k] = q_next;
                w[k] = w_next;
            }
        } else {
            for k in 0..n {
                let qk = q[k];
                q[k] = a11[k] * qk - q_previous[k] + b1[k] * modal_force[k];
                q_previous[k] = qk;
            }
        }
    }

    /// Fast path: P_{n+1} from the explicitly advanced wheels and modes (δ̃), then its share
    /// β P_{n+1} added to both ([`super::implicit`]); the next step's contact stage evaluates
    /// the Hertz law at the corrected state, which returns this P_{n+1}.
    /// `ratio` is the next step over the last (the extrapolated start), `propagator` and
    /// `implicit` this step's.
    fn implicit_contact_forces(
        &self,
        state: &mut BeamState,
        x_front: f64,
        ratio: f64,
        propagator: &Propagator,
        implicit: &ImplicitContact,
    ) -> Result<()> {
        let modes = self.rail.modes;
        let model = &self.model;
        for (j, wheel) in model.wheels.iter().enumerate() {
            let shape = &self.wheel_shapes[j * modes..(j + 1) * modes];
            state.contact_scratch.delta[j] =
                state.vehicle.current[wheel.dof] - dot(shape, &state.q);
            let (now, last) = (state.contact[j], state.contact_previous[j]);
            let guess = if ratio == 1.0 {
                2.0 * now - last
            } else {
                now + ratio * (now - last)
            };
            state.contact_next[j] = guess.max(0.0);
        }
        let g = model.hertz_coefficient_m_per_n_2_3;
        if !implicit.solve(g, &mut state.contact_scratch, &mut state.contact_next) {
            return Err(divergence(
                model,
                self.speed_m_s,
                x_front,
                "implicit contact (Newton did not converge), wheel force (N)",
                state.contact_next.iter().copied().fold(0.0, f64::max),
            ));
        }
        let beta = implicit.beta();
        for (j, wheel) in model.wheels.iter().enumerate() {
            let p = state.contact_next[j];
            state.contact_share[j] = beta * p;
            state.vehicle.current[wheel.dof] -= implicit.wheel_gain(j) * p;
        }
        combine(
            &state.contact_share,
            &self.wheel_shapes,
            &mut state.modal_force,
        );
        let force = &state.modal_force[..];
        for ((q, &f), &b) in state.q.iter_mut().zip(force).zip(&propagator.b1) {
            *q += b * f;
        }
        if self.rail.theory == BeamTheory::Timoshenko {
            for ((w, &f), &b) in state.w.iter_mut().zip(force).zip(&propagator.b2) {
                *w += b * f;
            }
        }
        state.contact_previous.copy_from_slice(&state.contact);
        Ok(())
    }

    /// The divergence guard: every contact force of this step finite and below `limit`; every
    /// 256 steps, the advanced vehicle within 0.1 of its static state and the modes finite.
    fn check_finite(&self, state: &BeamState, step: usize, x_front: f64, limit: f64) -> Result<()> {
        let (model, v) = (&self.model, self.speed_m_s);
        check_contacts(model, v, &state.axle_x, &state.contact, limit)?;
        if !step.is_multiple_of(256) {
            return Ok(());
        }
        check_vehicle(
            model,
            v,
            x_front,
            &state.vehicle.current,
            &self.static_vehicle,
        )?;
        if let Some((k, value)) = state.q.iter().enumerate().find(|(_, z)| !z.is_finite()) {
            return Err(divergence(
                model,
                v,
                x_front,
                &format!("rail modal coordinate {k}"),
                *value,
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seat_stage_differences_are_exact_for_quadratics_on_uneven_steps() {
        // z(t) = 1 + 2t + 3t² (seconds) at t_n = 0 after steps h₂, h₁ and before h: the
        // backward velocity is 2 + 6 t_n and the central difference with m z̈ = 6m lands on
        // z(t_n + h); on the fine grid both are the uniform formulas.
        let dt = 1e-3;
        let z = |t: f64| 1.0 + 2.0 * t + 3.0 * t * t;
        for (next, last, before) in [(3.0, 1.0, 1.0), (1.0, 4.0, 2.0), (2.0, 2.0, 5.0)] {
            let sizes = StepSizes {
                next_s: next * dt,
                last_s: last * dt,
                before_s: before * dt,
            };
            let d = Differences::new(sizes, dt);
            assert!(!d.uniform);
            let (now, previous, older) = (z(0.0), z(-last * dt), z(-(last + before) * dt));
            assert!((d.velocity(now, previous, older) - 2.0).abs() < 1e-9);
            let mass = 5.0;
            let advanced = d.advance(now, previous, dt * dt / mass, 6.0 * mass);
            assert!((advanced - z(next * dt)).abs() < 1e-12, "{advanced}");
        }
        let fine = Differences::new(StepSizes::uniform(dt), dt);
        assert!(fine.uniform);
        assert!((fine.velocity(z(0.0), z(-dt), z(-2.0 * dt)) - 2.0).abs() < 1e-9);
    }
}
