//! Vehicle/track solvers in the time domain. Lateral: [`lateral`] (Hunt's two-axle vehicle on
//! the lumped lateral track, contact in [`contact`], modes in [`lateral_modes`]; the
//! quasi-static wheel loads in a curve, for it and the vertical side, in [`curve_loads`]).
//! Vertical: `lumped` (Hunt's equivalent one-DOF track under each wheel, App. I, sleeper forces
//! by the static Hetényi influence line, Hunt Chapter 5)
//! and `beam` (a discretely supported Timoshenko or Euler rail on pads, sleepers and ballast,
//! Xiao 2010 / Zhai, in a window moving with the vehicle). Both use Hunt's component element
//! method for the vehicle (central difference, three-point damper velocities), unilateral Hertz
//! contact, and start from the static equilibrium.
//!
//! The seam for the deterioration loop is [`Solver::pass`]; [`Solver::prepare`] builds what does
//! not change between passes of one (vehicle, track, speed) triple. Owns solvers, contact,
//! friction elements, integrator, step selection and statics. Depends on `vehicle`, `track`,
//! `profile` and `error`; knows nothing of settlement, files or printing.

pub mod beam;
pub mod contact;
pub mod curve_loads;
pub mod elements;
pub mod grid;
pub mod lateral;
pub mod lateral_modes;
pub mod layout;
pub mod lumped;
mod seat_peaks;
pub mod statics;
pub mod vehicle_state;

use crate::error::{Error, Result};
use crate::profile::{Cursor, Geometry};
use crate::track::Track;
use crate::vehicle::{RailModel, Vehicle};

pub use grid::SleeperGrid;
pub use layout::{Piece, TrackLayout};

/// Which track model a pass uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverKind {
    /// Hunt's equivalent lumped track under each wheel.
    Lumped,
    /// Discretely supported rail on pads, sleepers and ballast.
    Beam,
}

/// Beam theory for the rail of the `beam` solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum BeamTheory {
    /// Timoshenko beam (shear and rotary inertia).
    Timoshenko,
    /// Euler-Bernoulli beam.
    Euler,
}

/// Which time integrator a pass uses: the fast path, or today's scheme kept as the reference
/// against which every fast path is measured (accuracy and speed side by side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    #[default]
    /// The fast path: the step set by accuracy.
    Fast,
    /// Today's scheme and step rule, kept as the reference.
    Reference,
}

/// Settings of a pass.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Options {
    /// Time step (s); `None` chooses it from the model (see `step_size`).
    pub dt_s: Option<f64>,
    /// Keep per-wheel force histories.
    pub record_histories: bool,
    /// Rail theory of the beam solver.
    pub beam_theory: BeamTheory,
    /// Rail length kept ahead of the front axle and behind the rear axle in the beam window (m).
    pub window_margin_m: f64,
    /// Steps per period of the highest natural frequency for the lumped solver's reference
    /// integrator (accuracy); the fast integrator uses `lumped::FAST_STEPS_PER_PERIOD`.
    pub steps_per_period: f64,
    /// Fraction of the explicit stability limit used by the beam solver (see `beam`: the limit
    /// of its mixed scheme, set by the explicitly coupled pad, sleeper and contact modes).
    pub stability_safety: f64,
    /// The time integrator (fast path or the reference scheme).
    pub integrator: Integrator,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            dt_s: None,
            record_histories: false,
            beam_theory: BeamTheory::Timoshenko,
            window_margin_m: 16.0,
            steps_per_period: 20.0,
            stability_safety: 0.7,
            integrator: Integrator::default(),
        }
    }
}

/// A track model with its settings; `pass` runs a vehicle over a geometry.
#[derive(Debug, Clone)]
pub struct Solver {
    /// Which track model.
    pub kind: SolverKind,
    /// The track of the pass statics: the layout's first (`layout.base()`).
    pub track: Track,
    /// Its settings.
    pub options: Options,
    /// The tracks along the pass (uniform: `track` everywhere).
    pub layout: TrackLayout,
}

/// Per-wheel force histories of a pass.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Histories {
    /// Time of each step (s).
    pub t_s: Vec<f64>,
    /// Front-axle position (m).
    pub x_m: Vec<f64>,
    /// Wheel/rail force per wheel from the front (N): `wheel_force_n[j][step]`.
    pub wheel_force_n: Vec<Vec<f64>>,
}

/// Summary of a pass. Forces are per wheel on one rail, compression positive.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    /// Static wheel force of each wheel from the front (N).
    pub static_wheel_force_n: Vec<f64>,
    /// Peak and minimum wheel/rail force of each wheel from the front (N).
    pub peak_wheel_force_n: Vec<f64>,
    /// Minimum wheel/rail force of each wheel (N).
    pub min_wheel_force_n: Vec<f64>,
    /// True if any wheel lost contact (force zero) in any step.
    pub contact_loss: bool,
    /// Largest sleeper/ballast force per rail seat over the run (N).
    pub peak_ballast_force_n: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Steps taken.
    pub steps: usize,
    /// How often the automatic step was halved after a divergence (0: the first try ran).
    pub step_halvings: u32,
    /// The divergence that made the first try fail, if it did.
    pub first_divergence: Option<String>,
}

impl Summary {
    /// The summary at the start of a pass: peaks at -inf, minima at +inf.
    pub(crate) fn start(static_loads: &[f64], dt_s: f64, steps: usize) -> Summary {
        let wheels = static_loads.len();
        Summary {
            static_wheel_force_n: static_loads.to_vec(),
            peak_wheel_force_n: vec![f64::NEG_INFINITY; wheels],
            min_wheel_force_n: vec![f64::INFINITY; wheels],
            dt_s,
            steps,
            ..Summary::default()
        }
    }
}

impl Summary {
    /// A warning for the caller to surface when the automatic step had to be halved.
    pub fn step_warning(&self) -> Option<String> {
        self.first_divergence.as_ref().map(|first| {
            format!(
                "{first}; rerun at {} halving(s) of the automatic step (dt_s = {:e} s)",
                self.step_halvings, self.dt_s
            )
        })
    }
}

impl Histories {
    /// Empty histories with room for `steps + 1` samples of `wheels` wheels.
    pub(crate) fn with_capacity(steps: usize, wheels: usize) -> Histories {
        Histories {
            t_s: Vec::with_capacity(steps + 1),
            x_m: Vec::with_capacity(steps + 1),
            wheel_force_n: vec![Vec::with_capacity(steps + 1); wheels],
        }
    }

    /// Appends one step: time, front-axle position and every wheel's force.
    pub(crate) fn push_step(&mut self, t_s: f64, x_m: f64, wheel_force_n: &[f64]) {
        self.t_s.push(t_s);
        self.x_m.push(x_m);
        for (history, &force) in self.wheel_force_n.iter_mut().zip(wheel_force_n) {
            history.push(force);
        }
    }
}

/// Per-sleeper forces per rail seat (N), sleeper-major arrays `[sleeper * axles + axle]`. A
/// sleeper's force at each instant is attributed to the axle nearest to it. Forces exclude the
/// track's self weight.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SleeperLoads {
    /// Sleeper positions (m).
    pub x_m: Vec<f64>,
    /// Ground index of the first sleeper ([`SleeperGrid`]; one track: sleeper i at offset + i
    /// spacing).
    pub first_index: i64,
    /// Axles of the vehicle (entries per sleeper in the per-axle arrays).
    pub axles: usize,
    /// Peak rail-seat (pad) force while each axle passes.
    pub peak_rail_seat_n: Vec<f64>,
    /// Peak sleeper-to-ballast force while each axle passes.
    pub peak_ballast_n: Vec<f64>,
    /// The same peak for the static wheel loads on the same track model (rail-seat and ballast
    /// static forces are equal): the F_static,ij of docs/settlement.md §1.
    pub static_n: Vec<f64>,
    /// Minimum rail-seat force over the pass (negative = uplift), per sleeper.
    pub min_rail_seat_n: Vec<f64>,
    /// Peak wheel/rail force of each axle (its wheel on this rail) while that axle is the one
    /// nearest the sleeper (the same attribution as the other per-axle arrays), so the largest
    /// value over a sleeper's entries of one axle over all sleepers is that wheel's summary peak.
    pub peak_wheel_n: Vec<f64>,
}

/// Everything a pass produces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PassResult {
    /// The pass summary.
    pub summary: Summary,
    /// Distance of each wheel behind the front axle (m), from the front: wheel j is at
    /// `histories.x_m - wheel_offsets_m[j]`.
    pub wheel_offsets_m: Vec<f64>,
    /// Per-wheel histories, when recorded.
    pub histories: Option<Histories>,
    /// Per-sleeper loads.
    pub sleepers: SleeperLoads,
}

/// A (vehicle, track, speed) triple ready to run over geometries.
#[derive(Debug, Clone)]
pub struct Prepared {
    pass: PreparedPass,
    /// The step was chosen from the model (no user `dt_s`): a diverging pass is retried.
    automatic_step: bool,
}

#[derive(Debug, Clone)]
enum PreparedPass {
    Lumped(Box<lumped::LumpedPass>),
    Beam(Box<beam::BeamPass>),
}

/// How many times a diverging pass with an automatic step is rerun at half the step.
pub const STEP_HALVINGS: u32 = 3;

impl PreparedPass {
    fn run(&self, geometry: &Geometry) -> Result<PassResult> {
        match self {
            PreparedPass::Lumped(pass) => pass.run(geometry),
            PreparedPass::Beam(pass) => pass.run(geometry),
        }
    }

    fn with_dt_s(&self, dt_s: f64) -> PreparedPass {
        match self {
            PreparedPass::Lumped(pass) => PreparedPass::Lumped(Box::new(pass.with_dt_s(dt_s))),
            PreparedPass::Beam(pass) => PreparedPass::Beam(Box::new(pass.with_dt_s(dt_s))),
        }
    }
}

impl Prepared {
    /// Runs the prepared pass over `geometry`. With an automatic step a pass that diverges is
    /// rerun at half the step, up to [`STEP_HALVINGS`] times; `summary.step_halvings` reports
    /// it (the caller surfaces it as a warning). A user step is never changed.
    pub fn run(&self, geometry: &Geometry) -> Result<PassResult> {
        let (x_m, first) = match self.pass.run(geometry) {
            Err(Error::Divergence { x_m, message }) => (x_m, message),
            other => return other,
        };
        if !self.automatic_step {
            return Err(Error::Divergence {
                x_m,
                message: format!(
                    "{first}; the time step dt_s = {:e} s may be too large",
                    self.dt_s()
                ),
            });
        }
        let mut dt = self.dt_s();
        for halving in 1..=STEP_HALVINGS {
            dt *= 0.5;
            match self.pass.with_dt_s(dt).run(geometry) {
                Ok(mut result) => {
                    result.summary.step_halvings = halving;
                    result.summary.first_divergence = Some(first);
                    return Ok(result);
                }
                Err(Error::Divergence { .. }) => {}
                Err(other) => return Err(other),
            }
        }
        Err(Error::Divergence {
            x_m,
            message: format!(
                "{first}; it diverges at every step down to {dt:e} s ({STEP_HALVINGS} halvings \
                 of the automatic step), so the geometry or the input there is beyond what the \
                 vehicle can run over"
            ),
        })
    }

    /// Time step (s).
    pub fn dt_s(&self) -> f64 {
        match &self.pass {
            PreparedPass::Lumped(pass) => pass.dt_s(),
            PreparedPass::Beam(pass) => pass.dt_s(),
        }
    }

    /// Degrees of freedom integrated per step.
    pub fn degrees_of_freedom(&self) -> usize {
        match &self.pass {
            PreparedPass::Lumped(pass) => pass.degrees_of_freedom(),
            PreparedPass::Beam(pass) => pass.degrees_of_freedom(),
        }
    }
}

impl Solver {
    /// A solver of `kind` on one track everywhere.
    pub fn new(kind: SolverKind, track: Track, options: Options) -> Solver {
        Solver::on_layout(kind, TrackLayout::uniform(track), options)
    }

    /// A solver whose track changes along the pass ([`TrackLayout`]).
    pub fn on_layout(kind: SolverKind, layout: TrackLayout, options: Options) -> Solver {
        Solver {
            kind,
            track: layout.base().clone(),
            options,
            layout,
        }
    }

    /// Builds what does not change between passes: assembled models, influence lines, static
    /// state and time step. `profile_dx_m` is the geometry's sample spacing (for the step rule).
    pub fn prepare(
        &self,
        vehicle: &Vehicle,
        speed_m_s: f64,
        profile_dx_m: f64,
    ) -> Result<Prepared> {
        if !(speed_m_s.is_finite() && speed_m_s > 0.0 && speed_m_s <= 150.0) {
            return Err(Error::input(format!(
                "speed {speed_m_s} m/s ({:.1} km/h) is outside 0 < v <= 150 m/s (540 km/h)",
                speed_m_s * 3.6
            )));
        }
        let model = vehicle.rail_model();
        let pass = match self.kind {
            SolverKind::Lumped => PreparedPass::Lumped(Box::new(lumped::LumpedPass::on_layout(
                model,
                &self.layout,
                speed_m_s,
                profile_dx_m,
                &self.options,
            )?)),
            SolverKind::Beam => PreparedPass::Beam(Box::new(beam::BeamPass::on_layout(
                model,
                &self.layout,
                speed_m_s,
                profile_dx_m,
                &self.options,
            )?)),
        };
        Ok(Prepared {
            pass,
            automatic_step: self.options.dt_s.is_none(),
        })
    }

    /// One vehicle pass over `geometry` at `speed_m_s`: the rear axle starts at the start of
    /// the geometry and the front axle ends at its end.
    pub fn pass(
        &self,
        geometry: &Geometry,
        vehicle: &Vehicle,
        speed_m_s: f64,
    ) -> Result<PassResult> {
        self.prepare(vehicle, speed_m_s, geometry.dx_m())?
            .run(geometry)
    }
}

/// The step rule of `docs/numerics.md` §9: the profile curvature is held over a step, so
/// Δt ≤ (L_sample/v)/5; an accuracy or stability bound from the model; a user step is checked
/// against the stability limit (see [`damped_stability_limit`]).
pub(crate) fn step_size(
    model_bound_s: f64,
    stability_limit_s: f64,
    profile_dx_m: f64,
    speed_m_s: f64,
    user_dt_s: Option<f64>,
    context: &str,
) -> Result<f64> {
    if let Some(dt) = user_dt_s {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::input(format!(
                "time step dt_s = {dt} must be a positive number of seconds"
            )));
        }
        if dt >= stability_limit_s {
            return Err(Error::input(format!(
                "time step dt_s = {dt:e} s is at or above the stability limit \
                 {stability_limit_s:e} s of {context} (2/ω_max, shortened by damping); use a \
                 smaller step"
            )));
        }
        return Ok(dt);
    }
    let profile_bound = profile_step_bound(profile_dx_m, speed_m_s);
    Ok(model_bound_s.min(profile_bound).min(stability_limit_s))
}

/// The profile's bound on the step (`docs/numerics.md` §9): the curvature is held over a
/// step, so Δt ≤ (L_sample/v)/5; none for an unsampled profile.
pub(crate) fn profile_step_bound(profile_dx_m: f64, speed_m_s: f64) -> f64 {
    if profile_dx_m > 0.0 {
        profile_dx_m / speed_m_s / 5.0
    } else {
        f64::INFINITY
    }
}

/// Largest stable step of Hunt's central difference with three-point backward damper
/// velocities (docs/numerics.md §1) for a system whose undamped limit is `xi_0`/ω.
///
/// Derivation (single DOF, ω and γ = c/m, a = ω²Δt², b = γΔt): the recurrence
/// x_{n+1} - 2x_n + x_{n-1} = -a x_n - (b/2)(3x_n - 4x_{n-1} + x_{n-2}) has the characteristic
/// polynomial z³ + (a + 1.5b - 2) z² + (1 - 2b) z + b/2, whose roots leave the unit disc
/// through z = -1, where it equals a + 4b - 4: stable iff ω²Δt²/4 + γΔt ≤ 1, i.e.
/// Δt ≤ (2/ω)(sqrt(1 + 4ζ²) - 2ζ) with γ = 2ζω. Damping thus shortens the undamped limit
/// 2/ω; a lagged damper is twice as restrictive as the one-step backward velocity of the
/// textbook bound (2/ω)(sqrt(1 + ζ²) - ζ). For a multi-DOF system ω is ω_max and γ the largest
/// eigenvalue of M^-1/2 C M^-1/2; a scheme whose undamped limit is `xi_0`/ω (the beam's mixed
/// scheme) takes (ωΔt/xi_0)² + γΔt ≤ 1. Returns 2/(γ + sqrt(γ² + 4(ω/xi_0)²)), the root of
/// that condition written without cancellation.
pub(crate) fn damped_stability_limit(omega: f64, gamma: f64, xi_0: f64) -> f64 {
    let a = (omega / xi_0).powi(2);
    let gamma = gamma.max(0.0);
    2.0 / (gamma + (gamma * gamma + 4.0 * a).sqrt())
}

/// Largest eigenvalue of M^-1/2 A M^-1/2 for a symmetric `a` and diagonal `mass`: ω²_max for
/// a stiffness, γ_max for a damping matrix.
pub(crate) fn largest_mass_normalised_eigenvalue(a: &nalgebra::DMatrix<f64>, mass: &[f64]) -> f64 {
    let n = mass.len();
    let scaled = nalgebra::DMatrix::from_fn(n, n, |r, c| a[(r, c)] / (mass[r] * mass[c]).sqrt());
    scaled
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// [`largest_mass_normalised_eigenvalue`] by Lanczos iteration with full reorthogonalisation
/// (Lanczos 1950; Parlett, The Symmetric Eigenvalue Problem, ch. 13), rounded up: for the
/// beam's fast path, whose ~400-DOF dense eigenvalue problems were most of a pass's cost.
///
/// S = M^-1/2 A M^-1/2 is tridiagonalised on the Krylov space of a fixed start vector
/// (v_i = 1 + frac(i φ), φ the golden ratio: deterministic and without the window's mirror
/// symmetry, so not orthogonal to an antisymmetric top mode); each new vector is orthogonalised
/// twice against all earlier ones (classical Gram-Schmidt, which keeps the basis orthonormal to
/// rounding and so the Ritz values free of ghosts). The top Ritz value θ of T_k never exceeds
/// λ_max, and some eigenvalue lies within β_k |s_k1| of it (s_k1 the last component of θ's
/// eigenvector of T_k; Paige 1971, Golub & Van Loan §10.1). It stops when that bound is below
/// 1e-10 θ, on an invariant Krylov space (β_k ≈ 0) or at k = n (exact), and returns θ plus the
/// bound: the step is a stability bound, so an underestimate of ω_max would be unsafe.
/// Cost O(k n²) for k iterations instead of the dense O(n³); after 64 iterations it falls
/// back to the dense solve.
pub(crate) fn largest_mass_normalised_eigenvalue_lanczos(
    a: &nalgebra::DMatrix<f64>,
    mass: &[f64],
) -> f64 {
    use nalgebra::{DMatrix, DVector};
    const TOLERANCE: f64 = 1e-10;
    const MOST_ITERATIONS: usize = 64;
    let n = mass.len();
    if n == 0 {
        return 0.0;
    }
    let scaled = DMatrix::from_fn(n, n, |r, c| a[(r, c)] / (mass[r] * mass[c]).sqrt());
    // An exhausted Krylov space leaves a residual at rounding level of ‖S‖.
    let breakdown = n as f64 * f64::EPSILON * scaled.norm();
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let mut q = DVector::from_fn(n, |i, _| 1.0 + ((i + 1) as f64 * golden).fract());
    q /= q.norm();
    let mut basis: Vec<DVector<f64>> = Vec::with_capacity(n);
    let mut alpha = Vec::with_capacity(n);
    let mut beta: Vec<f64> = Vec::with_capacity(n);
    let mut w = DVector::zeros(n);
    loop {
        w.gemv(1.0, &scaled, &q, 0.0);
        alpha.push(q.dot(&w));
        basis.push(q);
        for _ in 0..2 {
            for v in &basis {
                let h = v.dot(&w);
                w.axpy(-h, v, 1.0);
            }
        }
        let b = w.norm();
        let k = alpha.len();
        let t = DMatrix::from_fn(k, k, |r, c| {
            if r == c {
                alpha[r]
            } else if r == c + 1 {
                beta[c]
            } else if c == r + 1 {
                beta[r]
            } else {
                0.0
            }
        });
        let eigen = t.symmetric_eigen();
        let (top, theta) = eigen.eigenvalues.iter().copied().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |best, e| if e.1 > best.1 { e } else { best },
        );
        let bound = b * eigen.eigenvectors[(k - 1, top)].abs();
        if k == n || b <= breakdown || bound <= TOLERANCE * theta.abs() {
            return (theta + bound).max(0.0);
        }
        if k == MOST_ITERATIONS {
            // A clustered top (not seen on the shipped tracks, which need 2-15): the dense
            // solve costs less than more checks of O(k³) each.
            return largest_mass_normalised_eigenvalue(a, mass);
        }
        beta.push(b);
        q = &w / b;
    }
}

/// Most time steps one pass may take (about an hour of computing).
pub const MAX_STEPS: f64 = 1e9;

/// Steps of a pass over `distance_m` at `speed` and `dt_s`, refused beyond [`MAX_STEPS`] (a
/// crawling speed over a long track) instead of looping without end or wrapping the count.
pub(crate) fn step_count(distance_m: f64, speed: f64, dt_s: f64, name: &str) -> Result<usize> {
    let steps = (distance_m / (speed * dt_s)).ceil();
    if !(steps.is_finite() && steps <= MAX_STEPS) {
        return Err(Error::input(format!(
            "vehicle '{name}' at {:.3} km/h over {distance_m:.1} m with a step of {dt_s:e} s \
             needs {steps:e} steps; at most {MAX_STEPS:e} are allowed (a shorter track or a \
             higher speed)",
            speed * 3.6
        )));
    }
    Ok(steps.max(0.0) as usize)
}

/// Front-axle start and end positions of a pass over `geometry` by a vehicle `length_m` long.
pub(crate) fn pass_extent(geometry: &Geometry, length_m: f64, name: &str) -> Result<(f64, f64)> {
    let start = geometry.start_m() + length_m;
    let end = geometry.end_m();
    if end <= start {
        return Err(Error::input(format!(
            "the geometry ({:.2} m) is not longer than vehicle '{name}' ({length_m:.2} m between \
             outer axles); use a longer track (length_m) or profile",
            geometry.end_m() - geometry.start_m()
        )));
    }
    Ok((start, end))
}

/// Down-positive irregularity acceleration under a wheel at `x_m` moving at `speed`: v² times
/// the curvature of z_t = -r, plus each kink crossed in this step as an impulse -α v/Δt spread
/// over the step (Hunt Fig 3.9; `docs/numerics.md` §3). Kinks are taken in (x - h/2, x + h/2].
#[inline]
pub(crate) fn track_acceleration(geometry: &Geometry, x_m: f64, speed: f64, dt_s: f64) -> f64 {
    let sample = geometry.vertical(x_m);
    let half = 0.5 * speed * dt_s;
    let kinks: f64 = geometry
        .vertical_kinks_in(x_m - half, x_m + half)
        .iter()
        .map(|k| k.angle_rad)
        .sum();
    -speed * speed * sample.curvature_per_m - speed * kinks / dt_s
}

/// [`track_acceleration`] for a wheel moving forward, its place in the geometry kept in
/// `cursor` (the same value without the searches per step), on a variable step grid: the
/// kinks in (x - v h_last/2, x + v h_next/2] (the windows of successive steps tile the track),
/// each an impulse -α v spread over the (h_last + h_next)/2 that the variable-step central
/// difference gives the acceleration at t_T. Equal steps give the uniform rule's bits.
#[inline]
pub(crate) fn track_acceleration_between(
    geometry: &Geometry,
    cursor: &mut Cursor,
    x_m: f64,
    speed: f64,
    steps: StepSizes,
) -> f64 {
    let (back, ahead) = (0.5 * speed * steps.last_s, 0.5 * speed * steps.next_s);
    let (curvature, kinks) = geometry.vertical_forcing(cursor, x_m, x_m - back, x_m + ahead);
    let kinks: f64 = kinks.iter().map(|k| k.angle_rad).sum();
    -speed * speed * curvature - speed * kinks / (0.5 * (steps.last_s + steps.next_s))
}

/// The step sizes around t_T of a variable-step pass: `next_s` = t_{T+1} - t_T, `last_s` =
/// t_T - t_{T-1}, `before_s` = t_{T-1} - t_{T-2} (dampers need the last two, the central
/// difference the next and the last).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepSizes {
    pub next_s: f64,
    pub last_s: f64,
    pub before_s: f64,
}

impl StepSizes {
    /// A uniform grid of step `dt_s` (also the start of a pass: z_{-1} = z_0 at that step).
    pub fn uniform(dt_s: f64) -> StepSizes {
        StepSizes {
            next_s: dt_s,
            last_s: dt_s,
            before_s: dt_s,
        }
    }

    /// The sizes at the next instant, whose next step is `next_s`.
    pub fn then(self, next_s: f64) -> StepSizes {
        StepSizes {
            next_s,
            last_s: self.next_s,
            before_s: self.last_s,
        }
    }

    /// The central difference of m z̈ = Q on uneven steps,
    /// z_{T+1} = z_T + (h_next/h_last)(z_T - z_{T-1}) + h_next (h_next + h_last) Q/(2m),
    /// written as 2 z_T - z_{T-1} + h² Q/m on equal steps (the uniform scheme's bits).
    #[inline]
    pub fn central_difference(self, current: f64, previous: f64, force: f64, mass: f64) -> f64 {
        let (h, last) = (self.next_s, self.last_s);
        if h == last {
            2.0 * current - previous + h * h * force / mass
        } else {
            current + (h / last) * (current - previous) + 0.5 * h * (h + last) * force / mass
        }
    }
}

/// The ground sleepers of `grid` inside a geometry.
pub(crate) fn sleeper_grid(geometry: &Geometry, grid: &SleeperGrid, axles: usize) -> SleeperLoads {
    let first = grid.ceil_index(geometry.start_m());
    let last = grid.floor_index(geometry.end_m());
    let count = (last - first + 1).max(0) as usize;
    SleeperLoads::empty(grid, first, count, axles)
}

impl SleeperLoads {
    /// No forces yet on the `count` sleepers of `grid` from ground index `first`, `axles` per
    /// sleeper.
    pub(crate) fn empty(
        grid: &SleeperGrid,
        first: i64,
        count: usize,
        axles: usize,
    ) -> SleeperLoads {
        SleeperLoads {
            x_m: (0..count).map(|k| grid.x_m(first + k as i64)).collect(),
            first_index: first,
            axles,
            peak_rail_seat_n: vec![f64::NEG_INFINITY; count * axles],
            peak_ballast_n: vec![f64::NEG_INFINITY; count * axles],
            static_n: vec![f64::NEG_INFINITY; count * axles],
            min_rail_seat_n: vec![f64::INFINITY; count],
            peak_wheel_n: vec![f64::NEG_INFINITY; count * axles],
        }
    }

    /// Records forces at sleeper `index` (track grid) attributed to `axle`, with that axle's
    /// wheel/rail force `wheel`: the definition the runs of sleepers by axle (`seat_peaks`)
    /// are checked against.
    #[cfg(test)]
    pub(crate) fn record(
        &mut self,
        index: i64,
        axle: usize,
        rail_seat: f64,
        ballast: f64,
        static_force: f64,
        wheel: f64,
    ) {
        let local = index - self.first_index;
        if local < 0 || local as usize >= self.x_m.len() {
            return;
        }
        let k = local as usize * self.axles + axle;
        raise(&mut self.peak_rail_seat_n[k], rail_seat);
        raise(&mut self.peak_ballast_n[k], ballast);
        raise(&mut self.static_n[k], static_force);
        raise(&mut self.peak_wheel_n[k], wheel);
        let minimum = &mut self.min_rail_seat_n[local as usize];
        if rail_seat < *minimum {
            *minimum = rail_seat;
        }
    }

    /// Peak over axles of sleeper `s` for one of the per-axle arrays.
    pub fn max_over_axles(&self, values: &[f64], s: usize) -> f64 {
        values[s * self.axles..(s + 1) * self.axles]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Sleepers never loaded (outside the loaded range) report zero instead of ±infinity.
    pub(crate) fn finish(&mut self) {
        for value in self
            .peak_rail_seat_n
            .iter_mut()
            .chain(self.peak_ballast_n.iter_mut())
            .chain(self.static_n.iter_mut())
            .chain(self.min_rail_seat_n.iter_mut())
            .chain(self.peak_wheel_n.iter_mut())
        {
            if value.is_infinite() {
                *value = 0.0;
            }
        }
    }
}

/// `*peak = peak.max(value)` as one comparison: the same result for the values recorded here
/// (never NaN in the running peak, which starts at -inf; a NaN value is skipped by both, and
/// the forces never produce -0.0), without `f64::max`'s NaN handling in the per-slot loop.
#[cfg(test)]
fn raise(peak: &mut f64, value: f64) {
    if value > *peak {
        *peak = value;
    }
}

/// Index of the axle nearest to `x_m`, given the axle positions from the front (decreasing x):
/// the definition the lumped solver's runs of sleepers by axle (`seat_peaks`) are checked
/// against.
#[cfg(test)]
pub(crate) fn nearest_axle(x_m: f64, axle_x: &[f64]) -> usize {
    let mut best = 0;
    for j in 1..axle_x.len() {
        // Axles are ordered front to rear; past the midpoint to the next axle, that one is nearer.
        if x_m < 0.5 * (axle_x[j - 1] + axle_x[j]) {
            best = j;
        } else {
            break;
        }
    }
    best
}

/// Stops a diverging pass with the vehicle, speed, position and variable named
/// ([`Prepared::run`] adds what the step had to do with it).
pub(crate) fn divergence(
    model: &RailModel,
    speed: f64,
    x_m: f64,
    variable: &str,
    value: f64,
) -> Error {
    Error::Divergence {
        x_m,
        message: format!(
            "vehicle '{}' at {:.1} km/h diverged at x = {x_m:.3} m: {variable} = {value:e}",
            model.name,
            speed * 3.6
        ),
    }
}

/// The contact guard of the vertical solvers: every wheel/rail force finite and below `limit_n`
/// (the first offending wheel named, at its position in `axle_x`).
#[inline]
pub(crate) fn check_contacts(
    model: &RailModel,
    speed: f64,
    axle_x: &[f64],
    contact_n: &[f64],
    limit_n: f64,
) -> Result<()> {
    // Every step passes: one test of every wheel without a branch each, the search for the
    // wheel to name only when one fails.
    let inside = contact_n
        .iter()
        .fold(true, |inside, p| inside & p.is_finite() & (*p < limit_n));
    if inside {
        Ok(())
    } else {
        contact_divergence(model, speed, axle_x, contact_n, limit_n)
    }
}

/// The error of [`check_contacts`] (`Ok` if no wheel fails).
#[cold]
#[inline(never)]
fn contact_divergence(
    model: &RailModel,
    speed: f64,
    axle_x: &[f64],
    contact_n: &[f64],
    limit_n: f64,
) -> Result<()> {
    match contact_n
        .iter()
        .position(|p| !(p.is_finite() && *p < limit_n))
    {
        Some(j) => Err(divergence(
            model,
            speed,
            axle_x[j],
            &format!("wheel {} force (N)", j + 1),
            contact_n[j],
        )),
        None => Ok(()),
    }
}

/// The vehicle guard of the vertical solvers: every DOF within 0.1 (m or rad) of its static
/// value `static_dofs`, not NaN.
#[inline]
pub(crate) fn check_vehicle(
    model: &RailModel,
    speed: f64,
    x_front_m: f64,
    dofs: &[f64],
    static_dofs: &[f64],
) -> Result<()> {
    // As in `check_contacts`; !(|dz| < 0.1) is the search's condition, NaN included.
    let inside = dofs
        .iter()
        .zip(static_dofs)
        .fold(true, |inside, (z, z0)| inside & ((z - z0).abs() < 0.1));
    if inside {
        Ok(())
    } else {
        vehicle_divergence(model, speed, x_front_m, dofs, static_dofs)
    }
}

/// The error of [`check_vehicle`] (`Ok` if no DOF fails).
#[cold]
#[inline(never)]
fn vehicle_divergence(
    model: &RailModel,
    speed: f64,
    x_front_m: f64,
    dofs: &[f64],
    static_dofs: &[f64],
) -> Result<()> {
    match dofs
        .iter()
        .zip(static_dofs)
        .map(|(z, z0)| z - z0)
        .enumerate()
        .find(|(_, dz)| dz.is_nan() || dz.abs() >= 0.1)
    {
        Some((i, value)) => Err(divergence(
            model,
            speed,
            x_front_m,
            &format!("vehicle DOF {i} displacement from static (m or rad)"),
            value,
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::elements::ViscousState;
    use super::*;

    /// Largest |x| over `steps` of a free oscillator (ω, γ = c/m) integrated as the vehicle is:
    /// central difference, the damper force from the three-point backward difference.
    fn free_response(omega: f64, gamma: f64, dt: f64, steps: usize) -> f64 {
        let mut damper = ViscousState::at_rest(gamma, f64::INFINITY, 1.0);
        let (mut x, mut x_previous) = (1.0, 1.0);
        let mut largest: f64 = 0.0;
        for _ in 0..steps {
            let acceleration = -omega * omega * x - damper.force(x, dt);
            let next = 2.0 * x - x_previous + dt * dt * acceleration;
            x_previous = x;
            x = next;
            largest = largest.max(x.abs());
        }
        largest
    }

    #[test]
    fn the_damped_limit_is_the_stability_boundary_of_the_component_element_scheme() {
        let omega = 1e4;
        for zeta in [0.0, 0.05, 0.3, 1.0, 5.0] {
            let gamma = 2.0 * zeta * omega;
            let limit = damped_stability_limit(omega, gamma, 2.0);
            // Closed form (2/ω)(sqrt(1 + 4ζ²) - 2ζ).
            let closed = 2.0 / omega * ((1.0 + 4.0 * zeta * zeta).sqrt() - 2.0 * zeta);
            assert!((limit / closed - 1.0).abs() < 1e-12, "ζ {zeta}");
            assert!(
                free_response(omega, gamma, 0.98 * limit, 20_000) < 10.0,
                "ζ {zeta}"
            );
            assert!(
                free_response(omega, gamma, 1.03 * limit, 20_000) > 1e3,
                "ζ {zeta}"
            );
        }
        // Without damping the undamped limit xi_0/ω.
        assert!((damped_stability_limit(2.0, 0.0, 1.61) - 0.805).abs() < 1e-12);
    }

    #[test]
    fn a_diverging_automatic_step_is_halved_and_reported() {
        // The stiffly damped track of issue 12 at the old undamped step (3.6e-5 s) diverges;
        // the retry halves it and says so.
        let text = "name = 'damped'\nsource = 'issue 12'\nconfidence = 'L'\n\
            [rail]\nbending_stiffness_n_m2 = 4.704e6\nmass_kg_per_m = 54.7\n\
            density_kg_per_m3 = 7850.0\nsecond_moment_m4 = 2.24e-5\nshear_coefficient = 0.4\n\
            shear_modulus_pa = 8.1e10\n[sleepers]\nspacing_m = 0.6\nmass_kg_per_rail_seat = 140.0\n\
            [pad]\nstiffness_n_per_m = 7.5e8\ndamping_n_s_per_m = 7.5e5\n\
            [ballast]\nstiffness_n_per_m = 7.92e7\ndamping_n_s_per_m = 1.8e4\n";
        let track = Track::from_toml(text, "damped").unwrap();
        let vehicle = Vehicle::load("hs-locomotive-17t").unwrap();
        let speed = 200.0 / 3.6;
        let geometry = Geometry::flat(60.0, 0.1, &[]);
        let solver = Solver::new(SolverKind::Beam, track, Options::default());
        let PreparedPass::Beam(pass) = solver.prepare(&vehicle, speed, 0.1).unwrap().pass else {
            unreachable!()
        };
        let old_step = 3.6e-5;
        assert!(pass.dt_s() < 0.5 * old_step, "{}", pass.dt_s());
        let prepared = Prepared {
            pass: PreparedPass::Beam(Box::new(pass.with_dt_s(old_step))),
            automatic_step: true,
        };
        assert!(matches!(
            prepared.pass.run(&geometry),
            Err(Error::Divergence { .. })
        ));
        let result = prepared.run(&geometry).unwrap();
        let s = &result.summary;
        assert!(s.step_halvings >= 1 && s.dt_s < old_step, "{s:?}");
        let warning = s.step_warning().unwrap();
        assert!(
            warning.contains("diverged") && warning.contains("halving"),
            "{warning}"
        );
        // A user step is never changed: the divergence is an error naming the parameter.
        let user = Prepared {
            automatic_step: false,
            ..prepared
        };
        let Err(Error::Divergence { message, .. }) = user.run(&geometry) else {
            panic!("a user step must not be retried")
        };
        assert!(
            message.contains("dt_s") && !message.contains("--dt-s"),
            "{message}"
        );
    }
}
