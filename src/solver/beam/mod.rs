//! The `beam` solver: the rail as a discretely supported Timoshenko (or Euler) beam on rail
//! pads, rigid sleeper masses and ballast (Xiao 2010 §2.2-2.4 after Zhai;
//! `docs/track-models.md` §7), in Xiao's moving-sleeper frame (`docs/numerics.md` §8).
//!
//! * The rail is a hinged beam of length L (whole sleeper bays) that moves with the vehicle, the
//!   whole vehicle centred on it with `window_margin_m` of rail beyond the outer axles. Its
//!   vertical motion is expanded in mass-normalised hinged modes (Xiao eqs 20-27):
//!   Z_k = sqrt(2/(mL)) sin(kπs/L), Ψ_k = sqrt(2/(ρIL)) cos(kπs/L), with
//!   q̈_k + a_k q_k - c_k w_k = Σ_j P_j Z_k(s_j) - Σ_i R_i Z_k(s_i) and ẅ_k + b_k w_k - c_k q_k = 0,
//!   a_k = (κGA/m)(kπ/L)², b_k = κGA/(ρI) + (E/ρ)(kπ/L)², c_k = κGA(kπ/L)/sqrt(mρI) (the printed
//!   sign and index misprints corrected, [M]). Euler option: q̈_k + (EI/m)(kπ/L)⁴ q_k = ....
//!   [`MODES_PER_BAY`] = 3 modes per bay resolve the compliance variation across a bay that
//!   excites sleeper passing. No modal damping (Xiao). ([`modal`])
//! * Ground sleepers pass backwards through the window at the train speed. Each rail seat:
//!   pad R_i = K_p (z_r - z_s) + C_p (ż_r - ż_s), with the rail velocity at the moving sleeper
//!   including the convective term -v ∂z_r/∂s; sleeper m_s z̈_s = R_i - B_i with the ballast force
//!   B_i = K_b (z_s - z_b) + C_b (ż_s - ż_b); Zhai ballast mass m_b z̈_b = B_i - K_f z_b - C_f ż_b -
//!   K_w (2z_b - z_b,i-1 - z_b,i+1) - C_w (...), neighbours outside the window held at zero; with
//!   no ballast mass the ballast spring goes to rigid ground. The moving-sleeper frame neglects
//!   the rail's own convective inertia (error of order (v/v_c)², [M]).
//! * A sleeper's state lives with the ground sleeper: ahead of the window it is at rest, inside
//!   it is integrated, behind it is frozen; per-sleeper peaks are recorded as it passes.
//! * Integration (mixed): the rail modes, linear and uncoupled, by an exact two-step propagator
//!   ([`modal::Propagator`], Gautschi 1961 / Hochbruck & Lubich 1999); every force on the rail
//!   (pads, contact) explicit and held over the step; sleepers, ballast and the vehicle by
//!   Hunt's central difference with three-point velocities. The time loop ([`step`]) is a
//!   sequence of named stages. Δt = min(`stability_safety` × 1.61, [`ACCURACY_XI`])/ω_e, ω_e the
//!   highest frequency of the explicit part, damped and profile limits applied; the derivation
//!   and the convergence study behind these numbers are in `docs/numerics.md` §7.
//! * Two integrators ([`Integrator`]): `Reference` is the scheme above, unchanged. `Fast` (the
//!   default) takes the sleeper sums Σ_k q_k Z_k(s_n) and Σ_n R_n Z_k(s_n) by FFT ([`spectral`];
//!   the same sums regrouped) and the Hertz contact implicitly, as Newmark's average-
//!   acceleration mean solved by Newton at each step ([`implicit`]), so the contact spring on
//!   the rail's modal masses no longer bounds stability; the accuracy bound on ω_e is kept
//!   ([`FAST_ACCURACY_XI`]; `docs/numerics.md` §7). With an automatic step it takes that fine
//!   step only around abrupt changes of the forcing and a coarse step of whole fine steps
//!   elsewhere, up to the stability limit of the explicit part ([`variable`]).
//! * The reference's per-step cost is the shape table Z_k(s_n) of the moving sleepers
//!   ([`kernels`]).
//! * Static state: Newton on vehicle + modes + sleepers with the sleepers at mid-bay phase; each
//!   run starts the vehicle at a position (up to one bay before the geometry) where the sleepers
//!   have that phase ([`statics`]).

use std::f64::consts::PI;

use self::implicit::ImplicitContact;
use self::kernels::avx2_available;
use self::modal::{ModalRail, Propagator, stability_bound};
use self::spectral::SleeperTransform;
use self::statics::Coefficients;
use self::variable::{MAX_COARSE_RATIO, StepTables};
use super::lumped::ring_down_s;
use super::statics::equilibrium;
use super::{Integrator, Options, TrackLayout, damped_stability_limit, step_size};
use crate::error::{Error, Result};
use crate::track::{InfluenceLine, Seat, Track};
use crate::vehicle::RailModel;

mod implicit;
mod kernels;
mod modal;
mod spectral;
mod statics;
mod step;
mod variable;

/// Rail modes kept per sleeper bay of the window. The static compliance under a wheel varies
/// across a bay through the rail's bending between the seats, whose first harmonic has the
/// wavelength of the bay (mode index 2N for N bays); the hinged-beam Green's function on the
/// discrete seats (closed form) gives its amplitude. With 3 N modes the first harmonic and the
/// mean compliance are within 2 % of it (Timoshenko; Euler exact to 0.1 %): sleeper passing is
/// resolved. The former 1.3 N kept a tenth of the first harmonic. The peak-to-peak variation of
/// a Timoshenko rail converges slowly (the shear kink under a point force; 88 % at 3 N) and
/// would need a residual-flexibility correction; the force at the sleeper-passing frequency
/// is set by the first harmonic.
const MODES_PER_BAY: f64 = 3.0;

/// Default accuracy bound on ω_e Δt, ω_e the highest frequency of the explicitly coupled part
/// (wheel on Hertz spring on the rail's modal masses, pads, sleepers, ballast): about 14 steps
/// per period of that (contact) mode. Chosen from the step-halving convergence of weld peaks
/// (`docs/numerics.md` §7).
const ACCURACY_XI: f64 = 0.45;

/// The fast integrator's accuracy bound on ω_e Δt (ω_e as for [`ACCURACY_XI`], the Hertz spring
/// included): with the contact implicit this is its only bound below the stability limit. The
/// step studies (`docs/numerics.md` §7) found no longer step that keeps Xiao's short weld shapes
/// and the per-sleeper ballast peaks of Hunt's 6 mrad weld at 100 mph as accurate (1.78 times
/// the step: 2.4 % on one of them), so it is the reference's; the fast path takes longer
/// steps only where the forcing is smooth (its variable step, [`variable`]).
const FAST_ACCURACY_XI: f64 = ACCURACY_XI;

/// The smallest n >= `bays` whose prime factors are 2, 3 and 5: the fast path's window, so
/// that its DFT of length 2n is a fast mixed-radix one (a prime length such as 2 x 61 costs
/// Rader's algorithm, about three times as much). The window is at most a few bays longer
/// than the reference's, which only moves its ends further from the wheels; the wheels keep
/// their place over the sleepers (`BeamPass::uniform`).
fn smooth_bays(bays: usize) -> usize {
    (bays.max(1)..)
        .find(|&n| {
            let mut m = n;
            for p in [2, 3, 5] {
                while m % p == 0 {
                    m /= p;
                }
            }
            m == 1
        })
        .unwrap_or(bays)
}

/// A prepared beam pass for one (vehicle, track, speed).
#[derive(Debug, Clone)]
pub struct BeamPass {
    model: RailModel,
    track: Track,
    seat: Seat,
    rail: ModalRail,
    speed_m_s: f64,
    dt_s: f64,
    /// Window position of the front axle (m).
    front_s: f64,
    /// Z_k at each wheel, row-major wheels x modes.
    wheel_shapes: Vec<f64>,
    /// Static state: vehicle, modal coordinates, sleepers (at mid-bay phase), ballast masses.
    static_vehicle: Vec<f64>,
    static_modal: Vec<f64>,
    static_sleepers: Vec<f64>,
    static_ballast: Vec<f64>,
    static_loads: Vec<f64>,
    /// The static rail-seat influence line of each track of `layout` (entry 0 the base's).
    static_lines: Vec<InfluenceLine>,
    /// The tracks along the pass: each ground sleeper's seat is its track's, its position the
    /// layout's grid.
    layout: TrackLayout,
    /// The most sleepers the window holds at once (the bays on one grid).
    capacity: usize,
    /// Two-step propagator of the rail modal blocks for `dt_s`.
    propagator: Propagator,
    /// The AVX2/FMA shape-table kernels may be used (detected at run time). They round the
    /// multiply-adds once instead of twice, so results differ from the portable kernels in the
    /// last bits only; on one machine a pass is reproducible bit for bit.
    avx2: bool,
    /// sin and cos of nπ/N, n = 0..N (N bays): sleeper n of the window is at θ_0 + nπ/N.
    sin_bay: Vec<f64>,
    cos_bay: Vec<f64>,
    /// `Fast`: the sleeper transforms by FFT ([`spectral`]); `Reference`: the shape table.
    integrator: Integrator,
    transform: SleeperTransform,
    /// The fast path's implicit contact at `dt_s`.
    implicit: ImplicitContact,
    /// The step was chosen from the model (no user `dt_s`): the fast path takes a variable
    /// step ([`variable`]).
    automatic_step: bool,
    /// The fast path's longest step (s): `stability_safety` times the damped stability limit
    /// of the explicit part (the Hertz contact implicit); zero for the reference.
    coarse_limit_s: f64,
    /// Time for the contact modes to ring down by `lumped::RING_DOWN_DECADES` (s), from
    /// Hunt's equivalent lumped track of this track under the vehicle.
    ring_down_s: f64,
    /// The fast path's coefficients for the pairs of step sizes of its variable step.
    tables: StepTables,
    record_histories: bool,
}

impl BeamPass {
    /// A pass on one track everywhere.
    pub fn new(
        model: RailModel,
        track: &Track,
        speed_m_s: f64,
        profile_dx_m: f64,
        options: &Options,
    ) -> Result<BeamPass> {
        BeamPass::on_layout(
            model,
            &TrackLayout::uniform(track.clone()),
            speed_m_s,
            profile_dx_m,
            options,
        )
    }

    /// A pass whose seats follow `layout`: statics on its base track, each track's static
    /// influence line, and the smallest step any of its tracks needs (each track's uniform
    /// pass chooses and checks its own; a user step is checked against every one).
    ///
    /// On a grid of more than one spacing the window keeps [`MODES_PER_BAY`] modes per bay of
    /// the closest spacing, holds up to [`SleeperGrid::most_within`] sleepers, and takes the
    /// sleeper sums by the shape table wherever it spans sleepers off the base track's grid
    /// (the FFT of the fast path needs equally spaced sleepers at the window's bay; `step`).
    ///
    /// [`SleeperGrid::most_within`]: crate::solver::SleeperGrid::most_within
    pub fn on_layout(
        model: RailModel,
        layout: &TrackLayout,
        speed_m_s: f64,
        profile_dx_m: f64,
        options: &Options,
    ) -> Result<BeamPass> {
        let grid = layout.grid();
        let density = if grid.is_uniform() {
            1.0
        } else {
            (layout.base().spacing_m() / grid.min_spacing_m()).max(1.0)
        };
        let mut pass = BeamPass::uniform(
            model.clone(),
            layout.base(),
            speed_m_s,
            profile_dx_m,
            options,
            density,
        )?;
        if layout.is_uniform() {
            return Ok(pass);
        }
        let mut dt_s = pass.dt_s;
        let (mut coarse_limit_s, mut ring_down_s) = (pass.coarse_limit_s, pass.ring_down_s);
        for track in &layout.tracks()[1..] {
            let other =
                BeamPass::uniform(model.clone(), track, speed_m_s, profile_dx_m, options, 1.0)?;
            dt_s = dt_s.min(other.dt_s);
            coarse_limit_s = coarse_limit_s.min(other.coarse_limit_s);
            ring_down_s = ring_down_s.max(other.ring_down_s);
            pass.static_lines.extend(other.static_lines);
        }
        pass.layout = layout.clone();
        if !grid.is_uniform() {
            pass.capacity = grid.most_within(pass.rail.length_m).max(pass.capacity);
        }
        let mut pass = if dt_s < pass.dt_s {
            pass.with_dt_s(dt_s)
        } else {
            pass
        };
        pass.coarse_limit_s = coarse_limit_s;
        pass.ring_down_s = ring_down_s;
        pass.tables = pass.step_tables();
        Ok(pass)
    }

    /// A pass on `track` everywhere, with `density` times [`MODES_PER_BAY`] modes per bay.
    fn uniform(
        model: RailModel,
        track: &Track,
        speed_m_s: f64,
        profile_dx_m: f64,
        options: &Options,
        density: f64,
    ) -> Result<BeamPass> {
        let spacing = track.spacing_m();
        let margin = options.window_margin_m;
        if !(margin.is_finite() && margin >= 4.0 * spacing) {
            return Err(Error::input(format!(
                "beam window margin {margin} m must be at least 4 sleeper spacings ({} m)",
                4.0 * spacing
            )));
        }
        let reference_bays = ((model.length_m() + 2.0 * margin) / spacing).ceil() as usize;
        let bays = match options.integrator {
            Integrator::Fast => smooth_bays(reference_bays),
            Integrator::Reference => reference_bays,
        };
        let length = bays as f64 * spacing;
        // The vehicle centred on the reference's window, moved by whole bays into the extra
        // ones: the wheels keep their phase to the sleepers (the pass starts where it did).
        let extra_behind = (bays - reference_bays) / 2;
        let front_s = 0.5 * (reference_bays as f64 * spacing + model.length_m())
            + extra_behind as f64 * spacing;
        let modes = (MODES_PER_BAY * bays as f64 * density).ceil() as usize;
        let rail = ModalRail::new(track, length, modes, options.beam_theory);
        let transform = SleeperTransform::new(bays, rail.amplitude);
        let mut wheel_shapes = vec![0.0; model.wheels.len() * modes];
        for (j, wheel) in model.wheels.iter().enumerate() {
            rail.shape(
                front_s - wheel.offset_m,
                &mut wheel_shapes[j * modes..(j + 1) * modes],
            );
        }
        let context = format!("vehicle '{}' on beam track '{}'", model.name, track.name());
        let mut pass = BeamPass {
            seat: track.seat,
            track: track.clone(),
            rail,
            speed_m_s,
            dt_s: 0.0,
            front_s,
            wheel_shapes,
            static_vehicle: Vec::new(),
            static_modal: Vec::new(),
            static_sleepers: Vec::new(),
            static_ballast: Vec::new(),
            static_loads: Vec::new(),
            static_lines: Vec::new(),
            layout: TrackLayout::uniform(track.clone()),
            capacity: bays,
            propagator: Propagator::default(),
            avx2: avx2_available(),
            sin_bay: (0..bays)
                .map(|n| (PI * n as f64 / bays as f64).sin())
                .collect(),
            cos_bay: (0..bays)
                .map(|n| (PI * n as f64 / bays as f64).cos())
                .collect(),
            integrator: options.integrator,
            transform,
            implicit: ImplicitContact::default(),
            automatic_step: options.dt_s.is_none(),
            coarse_limit_s: 0.0,
            ring_down_s: f64::INFINITY,
            tables: StepTables::default(),
            record_histories: options.record_histories,
            model,
        };
        let (layout, stiffness, _) = pass.track_system(true, Coefficients::Stiffness);
        let (system, force, contacts) = pass.coupled_system(&layout, &stiffness);
        let guess = pass.model.static_wheel_loads_n();
        let g = pass.model.hertz_coefficient_m_per_n_2_3;
        let (state, loads) = equilibrium(&system, &force, &contacts, g, &guess, &context)?;
        let (nv, nm, ns) = (layout.vehicle, layout.modal, layout.sleepers);
        pass.static_vehicle = state.as_slice()[..nv].to_vec();
        pass.static_modal = state.as_slice()[nv..nv + nm].to_vec();
        pass.static_sleepers = state.as_slice()[nv + nm..nv + nm + ns].to_vec();
        pass.static_ballast = state.as_slice()[nv + nm + ns..].to_vec();
        // The explicitly integrated part: everything but the rail's own modal stiffness.
        let (_, explicit, mass) = pass.track_system(true, Coefficients::Explicit);
        let (explicit, _, _) = pass.coupled_system(&layout, &explicit);
        // ω_e with the Hertz spring sets the accuracy bound of both integrators; the fast path
        // takes the contact implicitly, so its stability bound is that of the rest (ω_e').
        let largest = statics::largest_for(pass.integrator);
        let omega_contact =
            pass.highest_frequency(largest, &layout, &explicit, &mass, &contacts, &loads);
        let (omega_stability, accuracy_xi) = match pass.integrator {
            Integrator::Reference => (omega_contact, ACCURACY_XI),
            Integrator::Fast => (
                pass.highest_frequency(largest, &layout, &explicit, &mass, &[], &loads),
                FAST_ACCURACY_XI,
            ),
        };
        let gamma = pass.highest_damping_rate(largest, &layout, &mass);
        pass.static_loads = loads;
        let limit = damped_stability_limit(omega_stability, gamma, stability_bound());
        pass.dt_s = step_size(
            (options.stability_safety * limit).min(accuracy_xi / omega_contact),
            limit,
            profile_dx_m,
            speed_m_s,
            options.dt_s,
            &context,
        )?;
        pass.propagator = Propagator::new(&pass.rail, pass.dt_s);
        pass.implicit = pass.implicit_contact();
        if pass.integrator == Integrator::Fast {
            pass.coarse_limit_s = options.stability_safety * limit;
            pass.ring_down_s = ring_down_s(&pass.model, &track.lumped());
        }
        pass.tables = pass.step_tables();
        pass.static_lines =
            vec![pass.static_rail_seat_line(&layout, &stiffness, margin, &context)?];
        Ok(pass)
    }

    /// The same pass at another step (the rail propagator rebuilt for it; the fast path's
    /// longest step in proportion).
    pub fn with_dt_s(&self, dt_s: f64) -> BeamPass {
        let mut pass = BeamPass {
            dt_s,
            propagator: Propagator::new(&self.rail, dt_s),
            coarse_limit_s: self.coarse_limit_s * dt_s / self.dt_s,
            ..self.clone()
        };
        pass.implicit = pass.implicit_contact();
        pass.tables = pass.step_tables();
        pass
    }

    /// The implicit contact for this pass's step and propagator.
    fn implicit_contact(&self) -> ImplicitContact {
        ImplicitContact::new(
            &self.model,
            &self.wheel_shapes,
            &self.propagator.b1,
            self.dt_s * self.dt_s,
            &self.static_loads,
        )
    }

    /// The fast path's variable-step tables up to its longest step (none for the reference
    /// or a user step).
    fn step_tables(&self) -> StepTables {
        let ratio = if self.integrator == Integrator::Fast
            && self.automatic_step
            && self.ring_down_s.is_finite()
        {
            ((self.coarse_limit_s / self.dt_s).floor() as usize).min(MAX_COARSE_RATIO)
        } else {
            1
        };
        StepTables::new(
            &self.rail,
            &self.model,
            &self.wheel_shapes,
            &self.static_loads,
            self.dt_s,
            ratio,
        )
    }

    /// The time step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Vehicle DOFs, modal coordinates and the sleeper and ballast masses in the window.
    pub fn degrees_of_freedom(&self) -> usize {
        let bays = (self.rail.length_m / self.track.spacing_m()).round() as usize;
        let per_seat = if self.seat.ballast_mass_kg > 0.0 {
            2
        } else {
            1
        };
        self.model.len() + self.rail.coordinates() + per_seat * bays
    }
}

#[cfg(test)]
mod tests {
    use super::kernels::{LANES, backward, forward};
    use super::modal::XI_EXACT;
    use super::*;
    use crate::solver::BeamTheory;
    use nalgebra::{DMatrix, DVector};

    fn rail(theory: BeamTheory) -> (Track, ModalRail) {
        let track = Track::load("hunt-standard").unwrap();
        let rail = ModalRail::new(&track, 42.0, 78, theory);
        (track, rail)
    }

    /// ω² of the 2x2 Timoshenko block in closed form: ((a+b) ∓ sqrt((a-b)² + 4c²))/2.
    fn timoshenko_branches(rail: &ModalRail, k: usize) -> (f64, f64) {
        let (a, b, c) = (rail.a[k], rail.b[k], rail.c[k]);
        let root = ((a - b).powi(2) + 4.0 * c * c).sqrt();
        (0.5 * (a + b - root), 0.5 * (a + b + root))
    }

    /// Advances one mode block freely (F = 0) from x_0 = `x0`, x_{-1} = `x_minus` for `steps`.
    fn run_free(
        p: &Propagator,
        k: usize,
        x0: [f64; 2],
        x_minus: [f64; 2],
        steps: usize,
    ) -> [f64; 2] {
        let (mut x, mut x_old) = (x0, x_minus);
        for _ in 0..steps {
            let next = [
                p.a11[k] * x[0] + p.a12[k] * x[1] - x_old[0],
                p.a12[k] * x[0] + p.a22[k] * x[1] - x_old[1],
            ];
            x_old = x;
            x = next;
        }
        x
    }

    #[test]
    fn the_propagator_reproduces_the_free_timoshenko_and_euler_frequencies() {
        let dt = 3.8e-5;
        let (_, timoshenko) = rail(BeamTheory::Timoshenko);
        let p = Propagator::new(&timoshenko, dt);
        for k in [0, 20, 59, 77] {
            // Bending branch eigenvector (q, w) ∝ (c, a - ω²) ... normalised; free solution
            // x(t) = cos(ω t) e is sampled exactly.
            let (w2, _) = timoshenko_branches(&timoshenko, k);
            let omega = w2.sqrt();
            assert!(omega * dt <= XI_EXACT, "mode {k} should be exact-mapped");
            let (a, c) = (timoshenko.a[k], timoshenko.c[k]);
            let norm = (c * c + (a - w2).powi(2)).sqrt();
            let e = [c / norm, (a - w2) / norm];
            let steps = 2000;
            let x = run_free(
                &p,
                k,
                e,
                [e[0] * (omega * dt).cos(), e[1] * (omega * dt).cos()],
                steps,
            );
            let expected = (omega * dt * steps as f64).cos();
            for i in 0..2 {
                assert!(
                    (x[i] - expected * e[i]).abs() < 1e-9,
                    "mode {k}: {x:?} vs {expected} {e:?}"
                );
            }
        }
        // Euler: ω_k = (kπ/L)² sqrt(EI/m).
        let (track, euler) = rail(BeamTheory::Euler);
        let p = Propagator::new(&euler, dt);
        let r = &track.data.rail;
        for k in [0, 40, 77] {
            let omega = ((k + 1) as f64 * PI / 42.0).powi(2)
                * (r.bending_stiffness_n_m2 / r.mass_kg_per_m).sqrt();
            let steps = 1500;
            let x = run_free(&p, k, [1.0, 0.0], [(omega * dt).cos(), 0.0], steps);
            let expected = (omega * dt * steps as f64).cos();
            assert!((x[0] - expected).abs() < 1e-9, "Euler mode {k}");
        }
    }

    #[test]
    fn the_uneven_propagator_is_exact_on_a_variable_grid_and_keeps_statics() {
        // Steps of 1, 3, 2, 5, 1, 4 fine steps repeated: a free bending-branch mode sampled
        // at the grid's instants stays exact (x(t) = cos(ω t) e) as long as it is exact-mapped
        // at the longest step; every mode, stiff ones included, keeps K x = F a fixed point.
        let dt = 1.0e-5;
        let ratios = [1usize, 3, 2, 5, 1, 4];
        let (_, rail) = rail(BeamTheory::Timoshenko);
        let propagators: Vec<Vec<Propagator>> = (1..=5)
            .map(|last| {
                (1..=5)
                    .map(|next| {
                        if last == next {
                            Propagator::new(&rail, next as f64 * dt)
                        } else {
                            Propagator::uneven(&rail, last as f64 * dt, next as f64 * dt)
                        }
                    })
                    .collect()
            })
            .collect();
        let step = |p: &Propagator, k: usize, x: [f64; 2], old: [f64; 2], f: f64| {
            let (m11, m12, m22) = if p.m11.is_empty() {
                (1.0, 0.0, 1.0)
            } else {
                (p.m11[k], p.m12[k], p.m22[k])
            };
            [
                p.a11[k] * x[0] + p.a12[k] * x[1] - m11 * old[0] - m12 * old[1] + p.b1[k] * f,
                p.a12[k] * x[0] + p.a22[k] * x[1] - m12 * old[0] - m22 * old[1] + p.b2[k] * f,
            ]
        };
        for k in [0, 20, 40] {
            let (w2, _) = timoshenko_branches(&rail, k);
            let omega = w2.sqrt();
            assert!(
                omega * 5.0 * dt <= XI_EXACT,
                "mode {k} should be exact-mapped"
            );
            let (a, c) = (rail.a[k], rail.c[k]);
            let norm = (c * c + (a - w2).powi(2)).sqrt();
            let e = [c / norm, (a - w2) / norm];
            let (mut t, mut last) = (0.0, 1);
            let (mut x, mut old) = (e, [e[0] * (omega * dt).cos(), e[1] * (omega * dt).cos()]);
            for n in 0..600 {
                let next = ratios[n % ratios.len()];
                let new = step(&propagators[last - 1][next - 1], k, x, old, 0.0);
                (old, x, last) = (x, new, next);
                t += next as f64 * dt;
            }
            let expected = (omega * t).cos();
            for i in 0..2 {
                assert!((x[i] - expected * e[i]).abs() < 1e-9, "mode {k}: {x:?}");
            }
        }
        for k in [0, 60, 77] {
            // K x = (F, 0): x = K⁻¹ (F, 0) for the block [a, -c; -c, b].
            let (a, b, c) = (rail.a[k], rail.b[k], rail.c[k]);
            let f = 1.0;
            let det = a * b - c * c;
            let statics = [b * f / det, c * f / det];
            let (mut x, mut old, mut last) = (statics, statics, 1);
            for n in 0..60 {
                let next = ratios[n % ratios.len()];
                let new = step(&propagators[last - 1][next - 1], k, x, old, f);
                (old, x, last) = (x, new, next);
            }
            for i in 0..2 {
                let scale = statics[0].abs().max(statics[1].abs());
                assert!(
                    (x[i] - statics[i]).abs() < 1e-9 * scale,
                    "mode {k}: {x:?} vs {statics:?}"
                );
            }
        }
        // On equal steps the uneven form is the uniform one.
        let (even, uniform) = (
            Propagator::uneven(&rail, 3.0 * dt, 3.0 * dt),
            Propagator::new(&rail, 3.0 * dt),
        );
        for k in 0..rail.modes {
            assert!((even.a11[k] - uniform.a11[k]).abs() < 1e-12, "{k}");
            assert!(
                (even.m11[k] - 1.0).abs() < 1e-12 && even.m12[k].abs() < 1e-12,
                "{k}"
            );
            assert!((even.b1[k] / uniform.b1[k] - 1.0).abs() < 1e-10, "{k}");
        }
    }

    #[test]
    fn stiff_modes_take_the_trapezoidal_map_and_statics_stay_exact() {
        // At 1e-4 s the shear branch has ω Δt > 1.5: trapezoidal, tan(ξ̃/2) = ξ/2.
        let dt = 1e-4;
        let (_, rail) = rail(BeamTheory::Timoshenko);
        let p = Propagator::new(&rail, dt);
        for k in [0, 40, 77] {
            let (bending, shear) = timoshenko_branches(&rail, k);
            let xi = shear.sqrt() * dt;
            assert!(xi > XI_EXACT);
            // The eigenvalues of the 2x2 matrix 2cos(ΔtΩ) are 2cos ξ̃ of the two branches.
            let (t, d) = (
                p.a11[k] + p.a22[k],
                p.a11[k] * p.a22[k] - p.a12[k] * p.a12[k],
            );
            let root = (0.25 * t * t - d).max(0.0).sqrt();
            let (low, high) = (0.5 * t - root, 0.5 * t + root);
            let trapezoidal = 2.0 * (2.0 * (0.5 * xi).atan()).cos();
            let exact = 2.0 * (bending.sqrt() * dt).cos();
            assert!((low - trapezoidal).abs() < 1e-12, "{low} vs {trapezoidal}");
            assert!((high - exact).abs() < 1e-12, "{high} vs {exact}");
            // A constant force F on q: the static x = K⁻¹ (F, 0) is a fixed point.
            let (a, b, c) = (rail.a[k], rail.b[k], rail.c[k]);
            let f = 1e3;
            let det = a * b - c * c;
            let x = [b * f / det, c * f / det];
            let next = [
                p.a11[k] * x[0] + p.a12[k] * x[1] - x[0] + p.b1[k] * f,
                p.a12[k] * x[0] + p.a22[k] * x[1] - x[1] + p.b2[k] * f,
            ];
            for i in 0..2 {
                assert!(
                    (next[i] / x[i] - 1.0).abs() < 1e-9,
                    "mode {k}: {next:?} vs {x:?}"
                );
            }
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn the_shape_kernels_match_direct_evaluation() {
        let (_, rail) = rail(BeamTheory::Timoshenko);
        let modes = rail.modes;
        let count: usize = 37;
        let padded = count.next_multiple_of(LANES);
        let theta: Vec<f64> = (0..count).map(|n| 0.013 + n as f64 * 0.081).collect();
        let mut first = vec![0.0; padded];
        let mut two_cos = vec![0.0; padded];
        for n in 0..count {
            first[n] = rail.amplitude * theta[n].sin();
            two_cos[n] = 2.0 * theta[n].cos();
        }
        let q: Vec<f64> = (0..modes).map(|k| 1e-4 / (k as f64 + 1.0)).collect();
        let pad: Vec<f64> = (0..padded)
            .map(|n| {
                if n < count {
                    1e4 * (n as f64).cos()
                } else {
                    0.0
                }
            })
            .collect();
        for avx2 in [false, avx2_available()] {
            let mut table = vec![0.0; modes * padded];
            let mut rail_z = vec![0.0; padded];
            forward(avx2, &first, &two_cos, &q, &mut table, padded, &mut rail_z);
            let mut force = vec![0.0; modes];
            backward(avx2, &table, padded, &pad, &mut force);
            for n in 0..count {
                let direct: f64 = (0..modes)
                    .map(|k| q[k] * rail.amplitude * ((k + 1) as f64 * theta[n]).sin())
                    .sum();
                assert!(
                    (rail_z[n] - direct).abs() < 1e-12 * rail.amplitude,
                    "sleeper {n}"
                );
            }
            for k in 0..modes {
                let direct: f64 = (0..count)
                    .map(|n| pad[n] * rail.amplitude * ((k + 1) as f64 * theta[n]).sin())
                    .sum();
                assert!((force[k] + direct).abs() < 1e-9 * 1e4, "mode {k}");
            }
        }
    }

    #[test]
    fn the_fast_window_has_a_smooth_dft_length_and_the_reference_keeps_its_own() {
        assert_eq!(smooth_bays(61), 64);
        assert_eq!(smooth_bays(60), 60);
        assert_eq!(smooth_bays(77), 80);
        assert_eq!(smooth_bays(1), 1);
        let track = Track::load("hunt-standard").unwrap();
        let model = crate::vehicle::Vehicle::load("hunt-freight-25t")
            .unwrap()
            .rail_model();
        let bays = |integrator| {
            let options = Options {
                integrator,
                ..Options::default()
            };
            let pass = BeamPass::new(model.clone(), &track, 30.0, 0.1, &options).unwrap();
            let bays = (pass.rail.length_m / track.spacing_m()).round() as usize;
            (bays, pass.front_s)
        };
        // The wagon's window is 61 bays (prime: 2 x 61 would take Rader's DFT).
        let (fast, reference) = (bays(Integrator::Fast), bays(Integrator::Reference));
        assert_eq!(reference.0, 61);
        assert_eq!(fast.0, 64);
        // The front axle one whole bay further in (of the 3 extra, 1 behind, 2 ahead): the
        // same phase over the sleepers.
        assert!((fast.1 - reference.1 - track.spacing_m()).abs() < 1e-9);
    }

    #[test]
    fn the_fast_sleeper_transforms_match_direct_evaluation() {
        // K = 78 modes > M = 2N = 40: the folding of k modulo M is exercised.
        let (_, rail) = rail(BeamTheory::Timoshenko);
        let (modes, bays) = (rail.modes, 20);
        let transform = SleeperTransform::new(bays, rail.amplitude);
        let mut spectrum = transform.spectrum(modes);
        let q: Vec<f64> = (0..modes).map(|k| 1e-4 * (0.3 * k as f64).cos()).collect();
        for (theta0, count) in [(0.013, bays), (0.07, bays - 1), (PI / bays as f64, 1)] {
            let theta = |n: usize| theta0 + PI * n as f64 / bays as f64;
            let mut rail_z = vec![0.0; count];
            let (sin0, cos0) = f64::sin_cos(theta0);
            transform.rail_at_sleepers(&mut spectrum, sin0, cos0, &q, &mut rail_z);
            for (n, z) in rail_z.iter().enumerate() {
                let direct: f64 = (0..modes)
                    .map(|k| q[k] * rail.amplitude * ((k + 1) as f64 * theta(n)).sin())
                    .sum();
                assert!((z - direct).abs() < 1e-12 * rail.amplitude, "sleeper {n}");
            }
            let pad: Vec<f64> = (0..count).map(|n| 1e4 * (n as f64).cos()).collect();
            let mut force = vec![1.0; modes];
            transform.pads_on_modes(&mut spectrum, &pad, &mut force);
            for (k, f) in force.iter().enumerate() {
                let direct: f64 = (0..count)
                    .map(|n| pad[n] * rail.amplitude * ((k + 1) as f64 * theta(n)).sin())
                    .sum();
                assert!((f - 1.0 + direct).abs() < 1e-9 * 1e4, "mode {k}");
            }
        }
    }

    /// Static compliance (m/N) of the hinged rail of length `length` on springs `seat` (N/m)
    /// at `seats`, under a unit force at `s`, from the closed-form Green's function of the
    /// hinged beam: bending a (L − b)(2Lb − b² − a²)/(6 EI L) plus, for Timoshenko, shear
    /// a (L − b)/(κGA L) (a <= b): c(s) = g(s,s) − g(s,·)ᵀ (G + I/k)⁻¹ g(·,s).
    fn discretely_supported_compliance(
        length: f64,
        ei: f64,
        kga: Option<f64>,
        seat: &[f64],
        seats: &[f64],
        s: f64,
    ) -> f64 {
        let g = |x: f64, y: f64| {
            let (a, b) = (x.min(y), x.max(y));
            let bending =
                a * (length - b) * (2.0 * length * b - b * b - a * a) / (6.0 * ei * length);
            bending + kga.map_or(0.0, |kga| a * (length - b) / (kga * length))
        };
        let n = seats.len();
        let matrix = DMatrix::from_fn(n, n, |i, j| {
            g(seats[i], seats[j]) + if i == j { 1.0 / seat[i] } else { 0.0 }
        });
        let load = DVector::from_fn(n, |i, _| g(seats[i], s));
        let reactions = matrix.lu().solve(&load).unwrap();
        g(s, s) - load.dot(&reactions)
    }

    #[test]
    fn the_static_compliance_across_a_bay_matches_the_discretely_supported_beam() {
        let track = Track::load("hunt-standard").unwrap();
        let model = crate::vehicle::Vehicle::load("hunt-freight-25t")
            .unwrap()
            .rail_model();
        let r = &track.data.rail;
        let kga = r.shear_coefficient * r.shear_modulus_pa * r.mass_kg_per_m / r.density_kg_per_m3;
        let seat = track.series_foundation_n_per_m2() * track.spacing_m();
        for (theory, shear) in [
            (BeamTheory::Timoshenko, Some(kga)),
            (BeamTheory::Euler, None),
        ] {
            let options = Options {
                beam_theory: theory,
                ..Options::default()
            };
            let pass = BeamPass::new(model.clone(), &track, 30.0, 0.1, &options).unwrap();
            let (layout, stiffness, _) = pass.track_system(false, Coefficients::Stiffness);
            let lu = stiffness.lu();
            let seats = pass.reference_sleepers();
            let centre = seats[seats.len() / 2];
            let modes = pass.rail.modes;
            let mut shape = vec![0.0; modes];
            // Sixteen wheel positions across the centre bay: the model's compliance Zᵀ K⁻¹ Z and
            // the closed form; their means and first harmonics (period = the bay).
            let phases = 16;
            let (mut model_c, mut exact_c) = (Vec::new(), Vec::new());
            for p in 0..phases {
                let s = centre + track.spacing_m() * p as f64 / phases as f64;
                pass.rail.shape(s, &mut shape);
                let rhs = DVector::from_fn(
                    layout.total(),
                    |i, _| if i < modes { shape[i] } else { 0.0 },
                );
                let u = lu.solve(&rhs).unwrap();
                model_c.push((0..modes).map(|k| shape[k] * u[k]).sum::<f64>());
                exact_c.push(discretely_supported_compliance(
                    pass.rail.length_m,
                    r.bending_stiffness_n_m2,
                    shear,
                    &vec![seat; seats.len()],
                    &seats,
                    s,
                ));
            }
            let harmonics = |c: &[f64]| {
                let mean = c.iter().sum::<f64>() / phases as f64;
                let (mut re, mut im) = (0.0, 0.0);
                for (p, value) in c.iter().enumerate() {
                    let angle = 2.0 * PI * p as f64 / phases as f64;
                    re += value * angle.cos();
                    im += value * angle.sin();
                }
                let first = 2.0 * re.hypot(im) / phases as f64;
                let spread = c.iter().copied().fold(f64::MIN, f64::max)
                    / c.iter().copied().fold(f64::MAX, f64::min)
                    - 1.0;
                (mean, first / mean, spread)
            };
            let (mean, first, spread) = harmonics(&model_c);
            let (exact_mean, exact_first, exact_spread) = harmonics(&exact_c);
            eprintln!(
                "{theory:?}: mean {mean:.4e} vs {exact_mean:.4e} m/N, first harmonic {:.3} % vs \
                 {:.3} %, peak to peak {:.3} % vs {:.3} %",
                100.0 * first,
                100.0 * exact_first,
                100.0 * spread,
                100.0 * exact_spread
            );
            assert!((mean / exact_mean - 1.0).abs() < 0.02, "{theory:?} mean");
            assert!(
                (first / exact_first - 1.0).abs() < 0.03,
                "{theory:?} first harmonic"
            );
            if theory == BeamTheory::Euler {
                assert!(
                    (spread / exact_spread - 1.0).abs() < 0.03,
                    "Euler peak to peak"
                );
            } else {
                // The shear kink under the force converges slowly in the modes (see MODES_PER_BAY).
                assert!(spread / exact_spread > 0.8, "Timoshenko peak to peak");
            }
        }
    }

    use crate::track::lumped::two_foundation_deflection;

    #[test]
    fn the_two_foundation_closed_form_is_hetenyis_beam_away_from_the_step() {
        let (ei, k): (f64, f64) = (4.87e6, 57e6);
        let beta = (k / (4.0 * ei)).powf(0.25);
        let single =
            |u: f64| beta / (2.0 * k) * (-beta * u).exp() * ((beta * u).cos() + (beta * u).sin());
        for (a, x) in [(0.5, 0.5), (0.5, -1.0), (-2.0, 0.3), (1.0, 4.0)] {
            let w = two_foundation_deflection(ei, k, k, a, x);
            assert!(
                (w - single((x - a).abs())).abs() < 1e-12 * single(0.0),
                "{a} {x}"
            );
        }
        // Far on the stiff side the load sees the stiff foundation alone.
        let far = two_foundation_deflection(ei, k, 4.0 * k, 12.0, 12.0);
        let stiff = (4.0 * k / (4.0 * ei)).powf(0.25) / (2.0 * 4.0 * k);
        assert!((far / stiff - 1.0).abs() < 1e-6, "{far} vs {stiff}");
        // w, w', w'' continuous at the step (central differences across it).
        let h = 1e-4;
        let w = |x: f64| two_foundation_deflection(ei, k, 4.0 * k, 0.3, x);
        assert!((w(-h) - w(h)).abs() < 1e-3 * w(0.0));
        let slope = |x: f64| (w(x + h) - w(x - h)) / (2.0 * h);
        assert!((slope(-2.0 * h) - slope(2.0 * h)).abs() < 1e-3 * beta * w(0.0));
    }

    #[test]
    fn a_static_load_near_a_stiffness_step_matches_the_two_foundation_beam() {
        // Euler rail (the closed form's) on hunt-standard seats, the ballast four times
        // stiffer from the step on: the window's static system with per-sleeper seats against
        // Hetényi's two joined Winkler foundations (seat stiffness smeared over the spacing)
        // and against the same discrete supports in closed form (hinged beam Green's function).
        // The discrete closed form is the same problem (the modes' error only, 1 %); the
        // continuous foundation differs from discrete seats by a few per cent at β l ≈ 0.9 to
        // 1.2, most next to the step, whose place inside its bay the smearing cannot say.
        let soft = Track::load("hunt-standard").unwrap();
        let mut stiff = soft.clone();
        stiff.seat.ballast_stiffness_n_per_m *= 4.0;
        let model = crate::vehicle::Vehicle::load("hunt-freight-25t")
            .unwrap()
            .rail_model();
        let options = Options {
            beam_theory: BeamTheory::Euler,
            ..Options::default()
        };
        let pass = BeamPass::new(model, &soft, 30.0, 0.1, &options).unwrap();
        let spacing = soft.spacing_m();
        let sleepers = pass.reference_sleepers();
        let centre = sleepers.len() / 2;
        // Each seat carries its bay: the step lies midway between the last soft and the first
        // stiff sleeper.
        let step = sleepers[centre] - 0.5 * spacing;
        let ei = soft.data.rail.bending_stiffness_n_m2;
        let (k1, k2) = (
            soft.series_foundation_n_per_m2(),
            stiff.series_foundation_n_per_m2(),
        );
        let modes = pass.rail.modes;
        let mut shape = vec![0.0; modes];
        let deflection = |seats: &[Seat], s: f64, shape: &mut Vec<f64>| {
            let (layout, k, _) = pass.track_system_on(seats, false, Coefficients::Stiffness);
            pass.rail.shape(s, shape);
            let rhs = DVector::from_fn(
                layout.total(),
                |i, _| if i < modes { shape[i] } else { 0.0 },
            );
            let u = k.lu().solve(&rhs).unwrap();
            (0..modes).map(|k| shape[k] * u[k]).sum::<f64>()
        };
        let stepped: Vec<Seat> = sleepers
            .iter()
            .map(|&x| if x < step { soft.seat } else { stiff.seat })
            .collect();
        let uniform = vec![soft.seat; sleepers.len()];
        let springs: Vec<f64> = stepped
            .iter()
            .map(|seat| {
                let (kp, kb) = (seat.pad_stiffness_n_per_m, seat.ballast_stiffness_n_per_m);
                kp * kb / (kp + kb)
            })
            .collect();
        let mut largest_effect: f64 = 0.0;
        for offset in [-2.45, -1.05, -0.35, 0.0, 0.2, 0.35, 0.7, 1.4, 2.8] {
            let s = step + offset;
            let model_w = deflection(&stepped, s, &mut shape);
            let model_soft = deflection(&uniform, s, &mut shape);
            let closed = two_foundation_deflection(ei, k1, k2, offset, offset);
            let closed_soft = two_foundation_deflection(ei, k1, k1, offset, offset);
            let discrete = discretely_supported_compliance(
                pass.rail.length_m,
                ei,
                None,
                &springs,
                &sleepers,
                s,
            );
            eprintln!(
                "load {offset:+.2} m from the step: model {model_w:.4e}, discrete {discrete:.4e}, \
                 two foundations {closed:.4e} m/N; step effect model {:.4} closed form {:.4}",
                model_w / model_soft,
                closed / closed_soft
            );
            assert!(
                (model_w / discrete - 1.0).abs() < 0.01,
                "discrete at {offset}"
            );
            assert!(
                (model_w / closed - 1.0).abs() < 0.04,
                "continuous at {offset}"
            );
            assert!(
                ((model_w / model_soft) / (closed / closed_soft) - 1.0).abs() < 0.04,
                "step effect at {offset}"
            );
            largest_effect = largest_effect.max(1.0 - closed / closed_soft);
        }
        // The step changes the deflection far beyond the tolerances above.
        assert!(largest_effect > 0.3, "{largest_effect}");
    }

    #[test]
    fn a_static_load_over_closer_sleepers_matches_the_discretely_supported_beam() {
        // The window's static system with its sleepers at 0.7 m up to the middle and at 0.6 m
        // after (the same rail seats: a stretch of closer sleepers), against the hinged beam on
        // the same discrete springs in closed form (the Green's function above), Euler and
        // Timoshenko. The pass is built on a layout with a 0.6 m stretch, so that it keeps
        // three modes per bay of the closer spacing. Far into the closer stretch the rail
        // deflects less: the continuous estimate (k ∝ 1/spacing, w ∝ k^(-3/4)) is
        // (0.6/0.7)^(3/4) = 0.891 of the plain track's.
        let plain = Track::load("hunt-standard").unwrap();
        let mut data = plain.data.clone();
        data.sleepers.spacing_m = 0.6;
        let mut close = Track::from_data(data, "test track").unwrap();
        close.seat = plain.seat;
        let layout = TrackLayout::new(vec![
            crate::solver::Piece {
                start_m: 0.0,
                track: plain.clone(),
                label: "plain".into(),
            },
            crate::solver::Piece {
                start_m: 100.0,
                track: close.clone(),
                label: "close".into(),
            },
        ])
        .unwrap();
        let model = crate::vehicle::Vehicle::load("hunt-freight-25t")
            .unwrap()
            .rail_model();
        let r = &plain.data.rail;
        let kga = r.shear_coefficient * r.shear_modulus_pa * r.mass_kg_per_m / r.density_kg_per_m3;
        for (theory, shear) in [
            (BeamTheory::Euler, None),
            (BeamTheory::Timoshenko, Some(kga)),
        ] {
            let options = Options {
                beam_theory: theory,
                ..Options::default()
            };
            let pass = BeamPass::on_layout(model.clone(), &layout, 30.0, 0.1, &options).unwrap();
            assert!(pass.rail.modes as f64 >= 3.0 * pass.rail.length_m / 0.6);
            let length = pass.rail.length_m;
            let step = 0.5 * length;
            let mut sleepers: Vec<f64> = (0..)
                .map(|n| (n as f64 + 0.5) * 0.7)
                .take_while(|&x| x < step)
                .collect();
            let last = *sleepers.last().unwrap();
            sleepers.extend(
                (1..)
                    .map(|n| last + 0.6 * n as f64)
                    .take_while(|&x| x < length - 0.1),
            );
            let seats = vec![plain.seat; sleepers.len()];
            let (system, k, _) =
                pass.track_system_at(&sleepers, &seats, false, Coefficients::Stiffness);
            let lu = k.lu();
            let modes = pass.rail.modes;
            let mut shape = vec![0.0; modes];
            let mut compliance = |s: f64| {
                pass.rail.shape(s, &mut shape);
                let rhs = DVector::from_fn(
                    system.total(),
                    |i, _| if i < modes { shape[i] } else { 0.0 },
                );
                let u = lu.solve(&rhs).unwrap();
                (0..modes).map(|k| shape[k] * u[k]).sum::<f64>()
            };
            let spring = {
                let (kp, kb) = (
                    plain.seat.pad_stiffness_n_per_m,
                    plain.seat.ballast_stiffness_n_per_m,
                );
                kp * kb / (kp + kb)
            };
            let springs = vec![spring; sleepers.len()];
            let exact = |s: f64| {
                discretely_supported_compliance(
                    length,
                    r.bending_stiffness_n_m2,
                    shear,
                    &springs,
                    &sleepers,
                    s,
                )
            };
            // Mean over a bay of each spacing, 8 m either side of the change, and loads at
            // the change itself.
            let mean_over = |from: f64, bay: f64, f: &mut dyn FnMut(f64) -> f64| {
                (0..8).map(|p| f(from + bay * p as f64 / 8.0)).sum::<f64>() / 8.0
            };
            let wide_at = sleepers[sleepers.partition_point(|&x| x < step - 8.0)];
            let close_at = sleepers[sleepers.partition_point(|&x| x < step + 8.0)];
            let model_wide = mean_over(wide_at, 0.7, &mut compliance);
            let model_close = mean_over(close_at, 0.6, &mut compliance);
            let exact_wide = mean_over(wide_at, 0.7, &mut |s| exact(s));
            let exact_close = mean_over(close_at, 0.6, &mut |s| exact(s));
            eprintln!(
                "{theory:?}: mean compliance over 0.7 m bays {model_wide:.4e} (closed form \
                 {exact_wide:.4e}) m/N, over 0.6 m bays {model_close:.4e} ({exact_close:.4e}); \
                 ratio {:.4} (closed form {:.4}, continuous estimate {:.4})",
                model_close / model_wide,
                exact_close / exact_wide,
                (0.6f64 / 0.7).powf(0.75)
            );
            let tolerance = if theory == BeamTheory::Euler {
                0.01
            } else {
                0.02
            };
            assert!(
                (model_wide / exact_wide - 1.0).abs() < tolerance,
                "{theory:?}"
            );
            assert!(
                (model_close / exact_close - 1.0).abs() < tolerance,
                "{theory:?}"
            );
            assert!(
                ((model_close / model_wide) / (exact_close / exact_wide) - 1.0).abs() < 0.01,
                "{theory:?} ratio"
            );
            assert!(model_close / model_wide < 0.93, "{theory:?} stiffer");
            // Pointwise (the Timoshenko shear kink under the load converges slowly: Euler).
            for offset in [-0.7, -0.3, 0.0, 0.2, 0.5] {
                if theory != BeamTheory::Euler {
                    break;
                }
                let s = last + offset;
                let (m, e) = (compliance(s), exact(s));
                assert!(
                    (m / e - 1.0).abs() < tolerance,
                    "{theory:?} at the change {offset}"
                );
            }
        }
    }
}
