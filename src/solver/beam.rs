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
//!   Modes are kept up to [`MODES_PER_BAY`] = 3 times the pinned-pinned index (half-wavelength =
//!   sleeper spacing): the quasi-static rail bending between the seats, and with it the
//!   compliance variation across a bay that excites sleeper passing, lives at wavenumbers 2π/l
//!   (index 2N for N bays) and above, which the former 1.3 N cut off (test
//!   `the_static_compliance_across_a_bay_matches_the_discretely_supported_beam`). No modal
//!   damping (Xiao).
//! * Ground sleepers pass backwards through the window at the train speed. Each rail seat:
//!   pad R_i = K_p (z_r - z_s) + C_p (ż_r - ż_s), with the rail velocity at the moving sleeper
//!   including the convective term -v ∂z_r/∂s; sleeper m_s z̈_s = R_i - B_i with the ballast force
//!   B_i = K_b (z_s - z_b) + C_b (ż_s - ż_b); Zhai ballast mass m_b z̈_b = B_i - K_f z_b - C_f ż_b -
//!   K_w (2z_b - z_b,i-1 - z_b,i+1) - C_w (...), neighbours outside the window held at zero; with
//!   no ballast mass the ballast spring goes to rigid ground. The moving-sleeper frame neglects
//!   the rail's own convective inertia (error of order (v/v_c)², [M]).
//! * A sleeper's state lives with the ground sleeper: ahead of the window it is at rest, inside
//!   it is integrated, behind it is frozen; per-sleeper peaks are recorded as it passes.
//! * Integration (mixed, after Gautschi 1961 / Hochbruck & Lubich 1999 for the rail): the rail
//!   modal blocks are linear and uncoupled, so they are advanced by an exact two-step
//!   propagator x_{n+1} = 2cos(ΔtΩ) x_n - x_{n-1} + Δt² sinc²(ΔtΩ/2) F_n ([`Propagator`]): exact
//!   free modal frequencies and exact statics for any ω Δt. All forces on the rail (pads,
//!   contact) are explicit, evaluated at step n and held over the step; sleepers, ballast and the
//!   vehicle use Hunt's central difference with three-point velocities. The rail velocity at a
//!   moving sleeper is the three-point backward difference of z_r following that sleeper, which
//!   is ∂z_r/∂t - v ∂z_r/∂s (the convective term included), second order like the rest.
//!   Stability (derived, linearised): with y = ψ^{-1/2} x the scheme is y_{n+1} + y_{n-1} =
//!   (2cos ξ̃ - Δt² ψ^{1/2} K_e ψ^{1/2}) y_n, bounded iff that symmetric matrix has eigenvalues in
//!   (-2, 2), i.e. Δt² K_e < 2(1 + cos ξ̃)/ψ; exact-mapped modes up to ξ = 1.5 and
//!   trapezoidal-mapped modes above (the shear branch) make this hold whenever
//!   ω_e Δt < 1.5 cot(0.75) = 1.61, ω_e the highest frequency of the system without the rail's
//!   own modal stiffness (the wheel on its Hertz spring against the rail's modal masses, pads,
//!   sleepers; Hertz tangent at three times the static load, friction locked). So the ~6-8 kHz
//!   shear branch no longer sets Δt (it forced 31 µs before). Δt = min(`stability_safety` × 1.61,
//!   0.45)/ω_e and the profile rule: the accuracy bound 0.45 (about 14 steps per period of that
//!   contact mode) is what binds; at it weld peak wheel forces are within 0.15 % of the Δt → 0
//!   limit (hunt-freight-25t, 6 mrad weld, 25 m/s: 38 µs; error ∝ Δt², 0.35 % at 57 µs, 0.6 % at
//!   76 µs), as with the previous all-central-difference scheme at 31 µs.
//! * Cost per step: the sleepers move through the window, so Z_k(s_n) changes every step. It is
//!   rebuilt for all modes by the Chebyshev recurrence sin((k+1)θ) = 2cosθ sin(kθ) - sin((k-1)θ)
//!   in blocks of 16 sleepers held in registers (one sin_cos per step; the first-mode angles by
//!   angle addition from a table of nπ/N), fused with z_r(s_n) = Σ q_k Z_k(s_n); the pad forces
//!   are projected back F_k -= Σ_n R_n Z_k(s_n) four modes at a time. Both kernels have an
//!   AVX2/FMA version chosen at run time. Nothing allocates in the time loop.
//! * Static state: Newton on vehicle + modes + sleepers with the sleepers at mid-bay phase; each
//!   run starts the vehicle at a position (up to one bay before the geometry) where the sleepers
//!   have that phase. The static rail-seat influence line of this same model is the static
//!   reference for the per-axle sleeper peaks.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};

use super::elements::{hertz_approach_m, hertz_force_n, hertz_tangent_n_per_m};
use super::statics::{ContactMap, equilibrium};
use super::vehicle_state::VehicleState;
use super::{
    BeamTheory, Histories, Options, PassResult, Summary, damped_stability_limit, divergence,
    largest_mass_normalised_eigenvalue, sleeper_grid, step_count, step_size, track_acceleration,
};
use crate::error::{Error, Result};
use crate::profile::Geometry;
use crate::track::{InfluenceLine, Seat, Track};
use crate::vehicle::RailModel;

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

/// Modal rail of the window.
#[derive(Debug, Clone)]
struct ModalRail {
    length_m: f64,
    modes: usize,
    theory: BeamTheory,
    /// sqrt(2/(mL)).
    amplitude: f64,
    /// a_k (Timoshenko) or ω_k² (Euler), b_k, c_k.
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl ModalRail {
    fn new(track: &Track, length_m: f64, modes: usize, theory: BeamTheory) -> ModalRail {
        let rail = &track.data.rail;
        let m = rail.mass_kg_per_m;
        let ei = rail.bending_stiffness_n_m2;
        let young = ei / rail.second_moment_m4;
        let rho_i = rail.density_kg_per_m3 * rail.second_moment_m4;
        let area = m / rail.density_kg_per_m3;
        let kga = rail.shear_coefficient * rail.shear_modulus_pa * area;
        let mut rail_modes = ModalRail {
            length_m,
            modes,
            theory,
            amplitude: (2.0 / (m * length_m)).sqrt(),
            a: Vec::with_capacity(modes),
            b: Vec::with_capacity(modes),
            c: Vec::with_capacity(modes),
        };
        for k in 1..=modes {
            let s = k as f64 * PI / length_m;
            match theory {
                BeamTheory::Euler => {
                    rail_modes.a.push(ei / m * s.powi(4));
                    rail_modes.b.push(0.0);
                    rail_modes.c.push(0.0);
                }
                BeamTheory::Timoshenko => {
                    rail_modes.a.push(kga / m * s * s);
                    rail_modes
                        .b
                        .push(kga / rho_i + young / rail.density_kg_per_m3 * s * s);
                    rail_modes.c.push(kga * s / (m * rho_i).sqrt());
                }
            }
        }
        rail_modes
    }

    /// Modal coordinates per mode (q, plus w for Timoshenko).
    fn coordinates(&self) -> usize {
        match self.theory {
            BeamTheory::Euler => self.modes,
            BeamTheory::Timoshenko => 2 * self.modes,
        }
    }

    /// Z_k(s) for k = 1..K into `out`.
    fn shape(&self, s: f64, out: &mut [f64]) {
        let theta = PI * s / self.length_m;
        for (k, value) in out.iter_mut().enumerate() {
            *value = self.amplitude * ((k + 1) as f64 * theta).sin();
        }
    }
}

/// Rail eigenmodes with ξ = ω Δt up to this value are propagated exactly; stiffer ones (in
/// practice the Timoshenko shear branch) with the trapezoidal map (see [`Propagator`]).
const XI_EXACT: f64 = 1.5;

/// Default accuracy bound on ω_e Δt, ω_e the highest frequency of the explicitly coupled part
/// (wheel on Hertz spring on the rail's modal masses, pads, sleepers, ballast): about 14 steps
/// per period of that (contact) mode. Chosen from the step-halving convergence of weld peaks.
const ACCURACY_XI: f64 = 0.45;

/// Stability bound on ω_e Δt of the mixed scheme: min over the rail eigenmodes of
/// sqrt(2 (1 + cos ξ̃)/ψ) = ξ cot(ξ/2) at the exact-map cut-off ξ = `XI_EXACT` (2 for the
/// trapezoidal map and for the explicit DOFs).
fn stability_bound() -> f64 {
    (XI_EXACT / (0.5 * XI_EXACT).tan()).min(2.0)
}

/// Two-step propagator of the rail modal blocks (per mode k, x = (q_k, w_k)):
///
/// x_{n+1} = 2 cos(Δt Ω) x_n - x_{n-1} + Δt² ψ(Δt Ω) (F_k, 0)ᵀ,   Ω² = [a_k, -c_k; -c_k, b_k]
///
/// (Euler: the scalar ω_k² = a_k), the matrix functions taken in the eigenbasis of the 2x2
/// block. With ξ̃ = ξ and Δt²ψ = 2(1 - cos ξ)/ω² = Δt² sinc²(ξ/2) this is Gautschi's
/// trigonometric method (Gautschi 1961; Hochbruck & Lubich 1999): exact for the free modes and
/// for a force constant over the step, whatever ω Δt, and it keeps the static state static.
/// With every force on the rail (pads, contact) explicit its linear stability condition is
/// Δt² K_e < 2(1 + cos ξ̃)/ψ in the eigenbasis (K_e the explicit stiffness, mass-normalised),
/// which fails near ξ = π for any coupling: a mode there resonates with the step. Modes with
/// ξ > `XI_EXACT` therefore use the trapezoidal (Newmark average-acceleration) map
/// tan(ξ̃/2) = ξ/2, Δt²ψ = Δt²/(1 + ξ²/4): statics still exact, 2(1 + cos ξ̃)/ψ = 4 for every ξ, so
/// the stiff shear branch (≥ 4 kHz) no longer limits Δt; its frequencies are compressed below
/// the Nyquist frequency, which only affects content far above the wheel/rail frequencies.
#[derive(Debug, Clone, Default)]
struct Propagator {
    /// 2 cos(Δt Ω): (q,q), (q,w), (w,w).
    a11: Vec<f64>,
    a12: Vec<f64>,
    a22: Vec<f64>,
    /// First column of Δt² ψ(Δt Ω): (q,q), (w,q).
    b1: Vec<f64>,
    b2: Vec<f64>,
}

impl Propagator {
    fn new(rail: &ModalRail, dt_s: f64) -> Propagator {
        let modes = rail.modes;
        let mut p = Propagator {
            a11: Vec::with_capacity(modes),
            a12: Vec::with_capacity(modes),
            a22: Vec::with_capacity(modes),
            b1: Vec::with_capacity(modes),
            b2: Vec::with_capacity(modes),
        };
        for k in 0..modes {
            match rail.theory {
                BeamTheory::Euler => {
                    let (two_cos, gain) = mapped(rail.a[k], dt_s);
                    p.a11.push(two_cos);
                    p.a12.push(0.0);
                    p.a22.push(0.0);
                    p.b1.push(gain);
                    p.b2.push(0.0);
                }
                BeamTheory::Timoshenko => {
                    let (k11, k12, k22) = (rail.a[k], -rail.c[k], rail.b[k]);
                    let theta = 0.5 * (2.0 * k12).atan2(k11 - k22);
                    let (s, c) = theta.sin_cos();
                    let l1 = k11 * c * c + 2.0 * k12 * s * c + k22 * s * s;
                    let l2 = k11 * s * s - 2.0 * k12 * s * c + k22 * c * c;
                    let (a1, g1) = mapped(l1, dt_s);
                    let (a2, g2) = mapped(l2, dt_s);
                    // f(K) = f1 e1 e1ᵀ + f2 e2 e2ᵀ, e1 = (c, s), e2 = (-s, c).
                    p.a11.push(a1 * c * c + a2 * s * s);
                    p.a12.push((a1 - a2) * s * c);
                    p.a22.push(a1 * s * s + a2 * c * c);
                    p.b1.push(g1 * c * c + g2 * s * s);
                    p.b2.push((g1 - g2) * s * c);
                }
            }
        }
        p
    }
}

/// (2 cos ξ̃, Δt² ψ) of one eigenmode ω² = `lambda`: exact map up to `XI_EXACT`, trapezoidal
/// above; Δt² ψ = (2 sin(ξ̃/2)/ω)² keeps K x = F a fixed point.
fn mapped(lambda: f64, dt_s: f64) -> (f64, f64) {
    let omega = lambda.max(0.0).sqrt();
    let xi = omega * dt_s;
    if xi == 0.0 {
        return (2.0, dt_s * dt_s);
    }
    let mapped = if xi <= XI_EXACT {
        xi
    } else {
        2.0 * (0.5 * xi).atan()
    };
    let gain = 2.0 * (0.5 * mapped).sin() / omega;
    (2.0 * mapped.cos(), gain * gain)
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
    static_influence: InfluenceLine,
    /// Two-step propagator of the rail modal blocks for `dt_s`.
    propagator: Propagator,
    /// The AVX2/FMA shape-table kernels may be used (detected at run time). They round the
    /// multiply-adds once instead of twice, so results differ from the portable kernels in the
    /// last bits only; on one machine a pass is reproducible bit for bit.
    avx2: bool,
    /// sin and cos of nπ/N, n = 0..N (N bays): sleeper n of the window is at θ_0 + nπ/N.
    sin_bay: Vec<f64>,
    cos_bay: Vec<f64>,
    record_histories: bool,
}

/// Which coefficients [`BeamPass::track_system`] assembles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Coefficients {
    /// Every stiffness, the rail's modal stiffness included.
    Stiffness,
    /// The stiffness of the explicitly integrated part (no rail modal stiffness).
    Explicit,
    /// The dampers of pads, ballast, subgrade and ballast shear.
    Damping,
}

/// Layout of the linear static system (vehicle, modal, sleepers, ballast).
struct Layout {
    vehicle: usize,
    modal: usize,
    sleepers: usize,
    ballast: usize,
}

impl Layout {
    fn total(&self) -> usize {
        self.vehicle + self.modal + self.sleepers + self.ballast
    }
    fn sleeper(&self, i: usize) -> usize {
        self.vehicle + self.modal + i
    }
    fn ballast_dof(&self, i: usize) -> usize {
        self.vehicle + self.modal + self.sleepers + i
    }
}

impl BeamPass {
    pub fn new(
        model: RailModel,
        track: &Track,
        speed_m_s: f64,
        profile_dx_m: f64,
        options: &Options,
    ) -> Result<BeamPass> {
        let spacing = track.spacing_m();
        let margin = options.window_margin_m;
        if !(margin.is_finite() && margin >= 4.0 * spacing) {
            return Err(Error::input(format!(
                "beam window margin {margin} m must be at least 4 sleeper spacings ({} m)",
                4.0 * spacing
            )));
        }
        let bays = ((model.length_m() + 2.0 * margin) / spacing).ceil() as usize;
        let length = bays as f64 * spacing;
        let modes = (MODES_PER_BAY * bays as f64).ceil() as usize;
        let rail = ModalRail::new(track, length, modes, options.beam_theory);
        let front_s = 0.5 * (length + model.length_m());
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
            static_influence: InfluenceLine::from_phases(spacing, 0.0, 0, 1, |_, _| {}),
            propagator: Propagator::default(),
            avx2: avx2_available(),
            sin_bay: (0..bays)
                .map(|n| (PI * n as f64 / bays as f64).sin())
                .collect(),
            cos_bay: (0..bays)
                .map(|n| (PI * n as f64 / bays as f64).cos())
                .collect(),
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
        let omega_explicit = pass.highest_frequency(&layout, &explicit, &mass, &contacts, &loads);
        let gamma = pass.highest_damping_rate(&layout, &mass);
        pass.static_loads = loads;
        let limit = damped_stability_limit(omega_explicit, gamma, stability_bound());
        pass.dt_s = step_size(
            (options.stability_safety * limit).min(ACCURACY_XI / omega_explicit),
            limit,
            profile_dx_m,
            speed_m_s,
            options.dt_s,
            &context,
        )?;
        pass.propagator = Propagator::new(&pass.rail, pass.dt_s);
        pass.static_influence =
            pass.static_rail_seat_line(&layout, &stiffness, margin, &context)?;
        Ok(pass)
    }

    /// The same pass at another step (the rail propagator rebuilt for it).
    pub fn with_dt_s(&self, dt_s: f64) -> BeamPass {
        BeamPass {
            dt_s,
            propagator: Propagator::new(&self.rail, dt_s),
            ..self.clone()
        }
    }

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

    /// Static rail displacement at the window sleepers of the reference phase.
    fn static_rail_at_sleepers(&self) -> Vec<f64> {
        let modes = self.rail.modes;
        let mut shape = vec![0.0; modes];
        self.reference_sleepers()
            .iter()
            .map(|&s| {
                self.rail.shape(s, &mut shape);
                dot(&shape, &self.static_modal[..modes])
            })
            .collect()
    }

    /// Window sleeper positions at the reference (mid-bay) phase.
    fn reference_sleepers(&self) -> Vec<f64> {
        let spacing = self.track.spacing_m();
        let bays = (self.rail.length_m / spacing).round() as usize;
        (0..bays).map(|n| (n as f64 + 0.5) * spacing).collect()
    }

    /// Linear stiffness (or damping) and mass of the track alone (modal + sleepers + ballast)
    /// with the sleepers at the reference phase; `with_vehicle` reserves the vehicle DOFs in
    /// front. [`Coefficients::Explicit`] leaves out the rail's own modal stiffness (a_k, b_k,
    /// c_k): the part the exact propagator integrates, for the stability bound of the explicit
    /// rest; [`Coefficients::Damping`] assembles the dampers of the same layers.
    fn track_system(
        &self,
        with_vehicle: bool,
        coefficients: Coefficients,
    ) -> (Layout, DMatrix<f64>, DVector<f64>) {
        let sleepers = self.reference_sleepers();
        let seat = &self.seat;
        let has_ballast = seat.ballast_mass_kg > 0.0;
        let layout = Layout {
            vehicle: if with_vehicle { self.model.len() } else { 0 },
            modal: self.rail.coordinates(),
            sleepers: sleepers.len(),
            ballast: if has_ballast { sleepers.len() } else { 0 },
        };
        let (kp, kb, kf, kw) = match coefficients {
            Coefficients::Damping => (
                seat.pad_damping_n_s_per_m,
                seat.ballast_damping_n_s_per_m,
                seat.subgrade_damping_n_s_per_m,
                seat.shear_damping_n_s_per_m,
            ),
            _ => (
                seat.pad_stiffness_n_per_m,
                seat.ballast_stiffness_n_per_m,
                seat.subgrade_stiffness_n_per_m,
                seat.shear_stiffness_n_per_m,
            ),
        };
        let n = layout.total();
        let mut k = DMatrix::zeros(n, n);
        let mut m = DVector::zeros(n);
        let modes = self.rail.modes;
        let base = layout.vehicle;
        let scale = if coefficients == Coefficients::Stiffness {
            1.0
        } else {
            0.0
        };
        for mode in 0..modes {
            let q = base + mode;
            k[(q, q)] += scale * self.rail.a[mode];
            m[q] = 1.0;
            if self.rail.theory == BeamTheory::Timoshenko {
                let w = base + modes + mode;
                k[(w, w)] += scale * self.rail.b[mode];
                k[(q, w)] -= scale * self.rail.c[mode];
                k[(w, q)] -= scale * self.rail.c[mode];
                m[w] = 1.0;
            }
        }
        let mut shape = vec![0.0; modes];
        for (i, &s) in sleepers.iter().enumerate() {
            self.rail.shape(s, &mut shape);
            let sleeper = layout.sleeper(i);
            for a in 0..modes {
                for b in 0..modes {
                    k[(base + a, base + b)] += kp * shape[a] * shape[b];
                }
                k[(base + a, sleeper)] -= kp * shape[a];
                k[(sleeper, base + a)] -= kp * shape[a];
            }
            k[(sleeper, sleeper)] += kp + kb;
            m[sleeper] = seat.sleeper_mass_kg;
            if has_ballast {
                let ballast = layout.ballast_dof(i);
                k[(sleeper, ballast)] -= kb;
                k[(ballast, sleeper)] -= kb;
                k[(ballast, ballast)] += kb + kf + 2.0 * kw;
                if i + 1 < sleepers.len() {
                    let next = layout.ballast_dof(i + 1);
                    k[(ballast, next)] -= kw;
                    k[(next, ballast)] -= kw;
                }
                m[ballast] = seat.ballast_mass_kg;
            }
        }
        (layout, k, m)
    }

    /// Adds the vehicle springs and gravity; returns the system, the force and the contacts.
    fn coupled_system(
        &self,
        layout: &Layout,
        track: &DMatrix<f64>,
    ) -> (DMatrix<f64>, DVector<f64>, Vec<ContactMap>) {
        let nv = self.model.len();
        let vehicle = self.model.stiffness_matrix(false);
        let mut k = track.clone();
        for r in 0..nv {
            for c in 0..nv {
                k[(r, c)] += vehicle[r * nv + c];
            }
        }
        let force = DVector::from_fn(layout.total(), |i, _| {
            if i < nv {
                self.model.dofs[i].constant_force_n
            } else {
                0.0
            }
        });
        let modes = self.rail.modes;
        let contacts = self
            .model
            .wheels
            .iter()
            .enumerate()
            .map(|(j, wheel)| {
                let mut terms = vec![(wheel.dof, 1.0)];
                for mode in 0..modes {
                    terms.push((nv + mode, -self.wheel_shapes[j * modes + mode]));
                }
                ContactMap { terms }
            })
            .collect();
        (k, force, contacts)
    }

    /// ω_max of the linearised system: friction locked, Hertz tangent at 3× static load.
    fn highest_frequency(
        &self,
        layout: &Layout,
        system: &DMatrix<f64>,
        track_mass: &DVector<f64>,
        contacts: &[ContactMap],
        loads: &[f64],
    ) -> f64 {
        let nv = self.model.len();
        let mut k = system.clone();
        let locked = self.model.stiffness_matrix(true);
        let unlocked = self.model.stiffness_matrix(false);
        for r in 0..nv {
            for c in 0..nv {
                k[(r, c)] += locked[r * nv + c] - unlocked[r * nv + c];
            }
        }
        let g = self.model.hertz_coefficient_m_per_n_2_3;
        for (contact, &load) in contacts.iter().zip(loads) {
            let kh = hertz_tangent_n_per_m(hertz_approach_m(3.0 * load, g), g);
            for &(i, ci) in &contact.terms {
                for &(j, cj) in &contact.terms {
                    k[(i, j)] += kh * ci * cj;
                }
            }
        }
        let mass: Vec<f64> = (0..layout.total())
            .map(|i| {
                if i < nv {
                    self.model.dofs[i].inertia
                } else {
                    track_mass[i]
                }
            })
            .collect();
        largest_mass_normalised_eigenvalue(&k, &mass).sqrt()
    }

    /// γ_max of the dampers (vehicle, pads, ballast, subgrade, shear) on the masses of the
    /// explicit part, for the damped stability limit.
    fn highest_damping_rate(&self, layout: &Layout, track_mass: &DVector<f64>) -> f64 {
        let nv = self.model.len();
        let (_, mut c, _) = self.track_system(true, Coefficients::Damping);
        let vehicle = self.model.damping_matrix();
        for r in 0..nv {
            for col in 0..nv {
                c[(r, col)] += vehicle[r * nv + col];
            }
        }
        let mass: Vec<f64> = (0..layout.total())
            .map(|i| {
                if i < nv {
                    self.model.dofs[i].inertia
                } else {
                    track_mass[i]
                }
            })
            .collect();
        largest_mass_normalised_eigenvalue(&c, &mass)
    }

    /// Static rail-seat forces of this model for a unit load at phases across the bay nearest
    /// the window centre (one factorisation, one solve per phase).
    fn static_rail_seat_line(
        &self,
        _layout: &Layout,
        _coupled: &DMatrix<f64>,
        margin: f64,
        context: &str,
    ) -> Result<InfluenceLine> {
        let (layout, k, _) = self.track_system(false, Coefficients::Stiffness);
        let lu = k.lu();
        let spacing = self.track.spacing_m();
        let sleepers = self.reference_sleepers();
        let centre = sleepers.len() / 2;
        let reach = ((0.75 * margin / spacing).floor() as usize).min(centre - 1);
        let modes = self.rail.modes;
        let mut shape = vec![0.0; modes];
        let mut failure = None;
        let phases = 20;
        let line = InfluenceLine::from_phases(
            spacing,
            self.track.sleeper_offset_m(),
            reach,
            phases,
            |phase, out| {
                self.rail.shape(sleepers[centre] + phase, &mut shape);
                let rhs = DVector::from_fn(
                    layout.total(),
                    |i, _| if i < modes { shape[i] } else { 0.0 },
                );
                let Some(u) = lu.solve(&rhs) else {
                    failure = Some(());
                    return;
                };
                let mut at = vec![0.0; modes];
                for (slot, value) in out.iter_mut().enumerate() {
                    let index = centre + slot - reach;
                    self.rail.shape(sleepers[index], &mut at);
                    let rail: f64 = (0..modes).map(|m| at[m] * u[m]).sum();
                    *value = self.seat.pad_stiffness_n_per_m * (rail - u[layout.sleeper(index)]);
                }
            },
        );
        if failure.is_some() {
            return Err(Error::Numerics(format!(
                "{context}: the static track stiffness matrix is singular"
            )));
        }
        Ok(line)
    }

    /// Runs the pass over `geometry`. Wheels, modes and sleepers are indexed in lockstep over
    /// several arrays, hence the index loops.
    #[allow(clippy::needless_range_loop)]
    pub fn run(&self, geometry: &Geometry) -> Result<PassResult> {
        let model = &self.model;
        let seat = &self.seat;
        let rail = &self.rail;
        let step_map = &self.propagator;
        let wheels = model.wheels.len();
        let modes = rail.modes;
        let timoshenko = rail.theory == BeamTheory::Timoshenko;
        let spacing = self.track.spacing_m();
        let offset = self.track.sleeper_offset_m();
        let length = rail.length_m;
        let bays = self.sin_bay.len();
        let (v, dt) = (self.speed_m_s, self.dt_s);
        let g = model.hertz_coefficient_m_per_n_2_3;
        let has_ballast = seat.ballast_mass_kg > 0.0;
        let (kp, cp) = (seat.pad_stiffness_n_per_m, seat.pad_damping_n_s_per_m);
        let (kb, cb) = (
            seat.ballast_stiffness_n_per_m,
            seat.ballast_damping_n_s_per_m,
        );
        let sleeper_step = dt * dt / seat.sleeper_mass_kg;
        let ballast_step = if has_ballast {
            dt * dt / seat.ballast_mass_kg
        } else {
            0.0
        };

        // Start where the ground sleepers sit at the reference phase (mid-bay) of the window.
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
        let origin = offset + (origin_index + 0.5) * spacing; // window origin X0 at t = 0
        let start = origin + self.front_s;
        let steps = step_count(end - start, v, dt, &model.name)?;
        // Ground sleepers that will ever be in the window: first at s = l/2 at t = 0.
        let first_ground = origin_index as i64 + 1;
        let last_ground = ((end - self.front_s + length - offset) / spacing).ceil() as i64 + 1;
        let ground_count = (last_ground - first_ground + 1) as usize;
        // Ground-indexed histories, levels [current, previous, older, next], rotated each step.
        // Entries are written only while a sleeper is in the window: ahead of it every level
        // is the rest state (zero), behind it they are never read again.
        let levels = |initial: &dyn Fn(usize) -> f64| -> [Vec<f64>; 4] {
            let level: Vec<f64> = (0..ground_count).map(initial).collect();
            [level.clone(), level.clone(), level.clone(), level]
        };
        let static_rail = self.static_rail_at_sleepers();
        let at = |values: &[f64]| {
            let values = values.to_vec();
            move |n: usize| values.get(n).copied().unwrap_or(0.0)
        };
        let mut zs = levels(&at(&self.static_sleepers));
        let mut zb = levels(&if has_ballast {
            at(&self.static_ballast)
        } else {
            at(&[])
        });
        let mut zr = levels(&at(&static_rail));

        // Modal coordinates q (and w), current and previous; the two-step propagator.
        let (static_q, static_w) = self.static_modal.split_at(modes);
        let mut q = static_q.to_vec();
        let mut q_previous = q.clone();
        let mut w = static_w.to_vec();
        let mut w_previous = w.clone();
        let mut modal_force = vec![0.0; modes];
        // Shape table of the sleepers in the window, mode-major: table[k * bays + n] = Z_k(s_n).
        // Rows padded to whole SIMD blocks.
        let stride = bays.next_multiple_of(LANES);
        let mut table = vec![0.0; modes * stride];
        let mut first = vec![0.0; stride];
        let mut two_cos = vec![0.0; stride];
        let mut rail_z = vec![0.0; stride];
        let mut pad_force = vec![0.0; stride];
        let mut ballast_force = vec![0.0; stride];

        let mut vehicle = VehicleState::at_rest(model, &self.static_vehicle);
        let mut contact = vec![0.0; wheels];
        let mut acceleration = vec![0.0; wheels];
        let mut axle_x = vec![0.0; wheels];

        let mut sleepers = sleeper_grid(geometry, &self.track, wheels);
        let reach = self.static_influence.reach() as i64;
        let window_slots = bays + 2 * reach as usize + 4;
        let mut static_buffer = vec![0.0; window_slots];
        let mut summary = Summary::start(&self.static_loads, dt, steps);
        let mut histories = self
            .record_histories
            .then(|| Histories::with_capacity(steps, wheels));
        let limit = 20.0 * self.static_loads.iter().copied().fold(0.0, f64::max);
        let inverse_2dt = 1.0 / (2.0 * dt);
        let wave = PI / length;

        for step in 0..=steps {
            let t = step as f64 * dt;
            let x_front = start + v * t;
            let window_origin = origin + v * t;
            // Contact forces from the rail displacement under each wheel.
            for j in 0..wheels {
                let wheel = model.wheels[j];
                axle_x[j] = x_front - wheel.offset_m;
                let shape = &self.wheel_shapes[j * modes..(j + 1) * modes];
                let p = hertz_force_n(vehicle.current[wheel.dof] - dot(shape, &q), g);
                if !(p.is_finite() && p < limit) {
                    return Err(divergence(
                        model,
                        v,
                        axle_x[j],
                        &format!("wheel {} force (N)", j + 1),
                        p,
                    ));
                }
                contact[j] = p;
                summary.peak_wheel_force_n[j] = summary.peak_wheel_force_n[j].max(p);
                summary.min_wheel_force_n[j] = summary.min_wheel_force_n[j].min(p);
                summary.contact_loss |= p == 0.0;
                acceleration[j] = track_acceleration(geometry, axle_x[j], v, dt);
            }
            if let Some(h) = histories.as_mut() {
                h.t_s.push(t);
                h.x_m.push(x_front);
                for j in 0..wheels {
                    h.wheel_force_n[j].push(contact[j]);
                }
            }
            modal_force.iter_mut().for_each(|f| *f = 0.0);
            for j in 0..wheels {
                let shape = &self.wheel_shapes[j * modes..(j + 1) * modes];
                axpy(contact[j], shape, &mut modal_force);
            }

            // Sleepers in the window: ground indices low, low + 1, ... at s_n = s_0 + n l_s in
            // (0, L), s_0 in (0, l_s].
            let low = ((window_origin - offset) / spacing).floor() as i64 + 1;
            let s0 = offset + low as f64 * spacing - window_origin;
            let count = (((length - s0) / spacing).ceil().max(0.0) as usize).min(bays);
            let (sin0, cos0) = (wave * s0).sin_cos();
            // Z_k(s_n) for every mode by the Chebyshev recurrence
            // sin((k+1)θ) = 2 cos θ sin(kθ) - sin((k-1)θ), fused with the rail displacement
            // z_r(s_n) = Σ_k q_k Z_k(s_n); lanes n >= count are zero.
            let padded = count.next_multiple_of(LANES);
            for n in 0..padded {
                if n < count {
                    let sin_n = sin0 * self.cos_bay[n] + cos0 * self.sin_bay[n];
                    let cos_n = cos0 * self.cos_bay[n] - sin0 * self.sin_bay[n];
                    first[n] = rail.amplitude * sin_n;
                    two_cos[n] = 2.0 * cos_n;
                } else {
                    first[n] = 0.0;
                    two_cos[n] = 0.0;
                    pad_force[n] = 0.0;
                }
            }
            forward(
                self.avx2,
                &first[..padded],
                &two_cos[..padded],
                &q,
                &mut table,
                stride,
                &mut rail_z[..padded],
            );
            // Pads, sleepers and ballast (explicit, central difference, three-point velocities).
            let base = (low - first_ground) as usize;
            let window = base..base + count;
            let [zs_now, zs_previous, zs_older, zs_next] = &mut zs;
            let (zs_now, zs_previous, zs_older, zs_next) = (
                &zs_now[window.clone()],
                &zs_previous[window.clone()],
                &zs_older[window.clone()],
                &mut zs_next[window.clone()],
            );
            let [zb_now, zb_previous, zb_older, zb_next] = &mut zb;
            let (zb_now, zb_previous, zb_older, zb_next) = (
                &zb_now[window.clone()],
                &zb_previous[window.clone()],
                &zb_older[window.clone()],
                &mut zb_next[window.clone()],
            );
            let [zr_now, zr_previous, zr_older, _] = &mut zr;
            let (zr_now, zr_previous, zr_older) = (
                &mut zr_now[window.clone()],
                &zr_previous[window.clone()],
                &zr_older[window],
            );
            let ballast_velocity = |n: usize| -> f64 {
                (3.0 * zb_now[n] - 4.0 * zb_previous[n] + zb_older[n]) * inverse_2dt
            };
            for n in 0..count {
                // Rail velocity at the moving sleeper: the backward difference of z_r following
                // the sleeper, i.e. ∂z_r/∂t - v ∂z_r/∂s including the convective term.
                let rail_now = rail_z[n];
                zr_now[n] = rail_now;
                let rail_dz = (3.0 * rail_now - 4.0 * zr_previous[n] + zr_older[n]) * inverse_2dt;
                let sleeper_z = zs_now[n];
                let sleeper_dz =
                    (3.0 * sleeper_z - 4.0 * zs_previous[n] + zs_older[n]) * inverse_2dt;
                let pad = kp * (rail_now - sleeper_z) + cp * (rail_dz - sleeper_dz);
                let (ballast_z, ballast_dz) = if has_ballast {
                    (zb_now[n], ballast_velocity(n))
                } else {
                    (0.0, 0.0)
                };
                let ballast = kb * (sleeper_z - ballast_z) + cb * (sleeper_dz - ballast_dz);
                pad_force[n] = pad;
                ballast_force[n] = ballast;
                zs_next[n] = 2.0 * sleeper_z - zs_previous[n] + sleeper_step * (pad - ballast);
                if has_ballast {
                    // Neighbours outside the window are held at zero.
                    let (left, left_dz) = if n > 0 {
                        (zb_now[n - 1], ballast_velocity(n - 1))
                    } else {
                        (0.0, 0.0)
                    };
                    let (right, right_dz) = if n + 1 < count {
                        (zb_now[n + 1], ballast_velocity(n + 1))
                    } else {
                        (0.0, 0.0)
                    };
                    let shear = seat.shear_stiffness_n_per_m * (2.0 * ballast_z - left - right)
                        + seat.shear_damping_n_s_per_m * (2.0 * ballast_dz - left_dz - right_dz);
                    let ground = seat.subgrade_stiffness_n_per_m * ballast_z
                        + seat.subgrade_damping_n_s_per_m * ballast_dz;
                    zb_next[n] = 2.0 * ballast_z - zb_previous[n]
                        + ballast_step * (ballast - ground - shear);
                }
                summary.peak_ballast_force_n = summary.peak_ballast_force_n.max(ballast);
            }
            // Pad forces projected on the modes: F_k -= Σ_n R_n Z_k(s_n).
            backward(
                self.avx2,
                &table,
                stride,
                &pad_force[..padded],
                &mut modal_force,
            );
            // Static reference and per-axle peaks for the sleepers in the window.
            let buffer_low = low - reach - 1;
            static_buffer.iter_mut().for_each(|value| *value = 0.0);
            for j in 0..wheels {
                let reference = self.static_loads[j];
                self.static_influence.for_each(axle_x[j], |index, weight| {
                    let slot = index - buffer_low;
                    if slot >= 0 && (slot as usize) < window_slots {
                        static_buffer[slot as usize] += weight * reference;
                    }
                });
            }
            let mut axle = 0;
            for n in (0..count).rev() {
                // From the front of the window backwards the nearest axle index only grows.
                let index = low + n as i64;
                let x = offset + index as f64 * spacing;
                while axle + 1 < wheels && x < 0.5 * (axle_x[axle] + axle_x[axle + 1]) {
                    axle += 1;
                }
                let slot = (index - buffer_low) as usize;
                let reference = static_buffer.get(slot).copied().unwrap_or(0.0);
                sleepers.record(
                    index,
                    axle,
                    pad_force[n],
                    ballast_force[n],
                    reference,
                    contact[axle],
                );
            }
            // Advance the rail modes with the exact two-step propagator.
            if timoshenko {
                for k in 0..modes {
                    let (qk, wk, f) = (q[k], w[k], modal_force[k]);
                    let q_next = step_map.a11[k] * qk + step_map.a12[k] * wk - q_previous[k]
                        + step_map.b1[k] * f;
                    let w_next = step_map.a12[k] * qk + step_map.a22[k] * wk - w_previous[k]
                        + step_map.b2[k] * f;
                    q_previous[k] = qk;
                    w_previous[k] = wk;
                    q[k] = q_next;
                    w[k] = w_next;
                }
            } else {
                for k in 0..modes {
                    let qk = q[k];
                    q[k] = step_map.a11[k] * qk - q_previous[k] + step_map.b1[k] * modal_force[k];
                    q_previous[k] = qk;
                }
            }
            zs.rotate_right(1);
            zb.rotate_right(1);
            zr.rotate_right(1);
            vehicle.step(model, &contact, &acceleration, dt);
            if step % 256 == 0 {
                if let Some((i, value)) = vehicle
                    .current
                    .iter()
                    .zip(&self.static_vehicle)
                    .map(|(z, z0)| z - z0)
                    .enumerate()
                    .find(|(_, dz)| dz.is_nan() || dz.abs() >= 0.1)
                {
                    return Err(divergence(
                        model,
                        v,
                        x_front,
                        &format!("vehicle DOF {i} displacement from static (m or rad)"),
                        value,
                    ));
                }
                if let Some((k, value)) = q.iter().enumerate().find(|(_, z)| !z.is_finite()) {
                    return Err(divergence(
                        model,
                        v,
                        x_front,
                        &format!("rail modal coordinate {k}"),
                        *value,
                    ));
                }
            }
        }
        sleepers.finish();
        Ok(PassResult {
            summary,
            wheel_offsets_m: model.wheels.iter().map(|w| w.offset_m).collect(),
            histories,
            sleepers,
        })
    }
}

/// a b + c, fused (one rounding) in the AVX2/FMA kernels.
#[inline(always)]
fn madd<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

/// Lanes of the sleeper blocks of the shape-table kernels.
const LANES: usize = 16;

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Shape table and rail displacement at the window sleepers: rows k of `table` (stride
/// `stride`) get Z_{k+1}(s_n) from Z_1 = `first` by the Chebyshev recurrence with 2 cos θ_n =
/// `two_cos`, and `rail` gets Σ_k q_k Z_k(s_n). Blocks of `LANES` sleepers stay in registers
/// over the mode loop; only the table is stored.
#[inline(always)]
fn forward_body<const FUSED: bool>(
    first: &[f64],
    two_cos: &[f64],
    q: &[f64],
    table: &mut [f64],
    stride: usize,
    rail: &mut [f64],
) {
    for (block, ((first, two_cos), rail)) in first
        .chunks_exact(LANES)
        .zip(two_cos.chunks_exact(LANES))
        .zip(rail.chunks_exact_mut(LANES))
        .enumerate()
    {
        let offset = block * LANES;
        let mut current = [0.0; LANES];
        let mut older = [0.0; LANES];
        let mut c = [0.0; LANES];
        let mut z = [0.0; LANES];
        current.copy_from_slice(first);
        c.copy_from_slice(two_cos);
        for l in 0..LANES {
            z[l] = q[0] * current[l];
        }
        table[offset..offset + LANES].copy_from_slice(&current);
        for (k, &qk) in q.iter().enumerate().skip(1) {
            let row = &mut table[k * stride + offset..k * stride + offset + LANES];
            let mut next = [0.0; LANES];
            for l in 0..LANES {
                next[l] = madd::<FUSED>(c[l], current[l], -older[l]);
                z[l] = madd::<FUSED>(qk, next[l], z[l]);
            }
            row.copy_from_slice(&next);
            older = current;
            current = next;
        }
        rail.copy_from_slice(&z);
    }
}

/// `force[k] -= Σ_n table[k][n] pad[n]` (`pad.len()` a multiple of 8), four modes at a time with
/// eight partial sums each so that the additions do not wait on one another.
#[inline(always)]
fn backward_body<const FUSED: bool>(table: &[f64], stride: usize, pad: &[f64], force: &mut [f64]) {
    let n = pad.len();
    let row = |k: usize| &table[k * stride..k * stride + n];
    let mut k = 0;
    while k + 4 <= force.len() {
        let rows = [row(k), row(k + 1), row(k + 2), row(k + 3)];
        let mut sums = [[0.0; 8]; 4];
        for (c, p) in pad.chunks_exact(8).enumerate() {
            for (sum, r) in sums.iter_mut().zip(&rows) {
                let r = &r[c * 8..c * 8 + 8];
                for l in 0..8 {
                    sum[l] = madd::<FUSED>(r[l], p[l], sum[l]);
                }
            }
        }
        for (f, sum) in force[k..k + 4].iter_mut().zip(&sums) {
            *f -= ((sum[0] + sum[4]) + (sum[1] + sum[5])) + ((sum[2] + sum[6]) + (sum[3] + sum[7]));
        }
        k += 4;
    }
    for (j, f) in force.iter_mut().enumerate().skip(k) {
        *f -= dot(row(j), pad);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn forward_avx2(
    first: &[f64],
    two_cos: &[f64],
    q: &[f64],
    table: &mut [f64],
    stride: usize,
    rail: &mut [f64],
) {
    forward_body::<true>(first, two_cos, q, table, stride, rail);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn backward_avx2(table: &[f64], stride: usize, pad: &[f64], force: &mut [f64]) {
    backward_body::<true>(table, stride, pad, force);
}

fn forward(
    avx2: bool,
    first: &[f64],
    two_cos: &[f64],
    q: &[f64],
    table: &mut [f64],
    stride: usize,
    rail: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is true only when the CPU reports AVX2 (`avx2_available`).
        return unsafe { forward_avx2(first, two_cos, q, table, stride, rail) };
    }
    let _ = avx2;
    forward_body::<false>(first, two_cos, q, table, stride, rail);
}

fn backward(avx2: bool, table: &[f64], stride: usize, pad: &[f64], force: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: as in `forward`.
        return unsafe { backward_avx2(table, stride, pad, force) };
    }
    let _ = avx2;
    backward_body::<false>(table, stride, pad, force);
}

/// Σ a_i b_i with independent partial sums (vectorisable without reassociation).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut sums = [0.0; 8];
    let (a_chunks, b_chunks) = (a.chunks_exact(8), b.chunks_exact(8));
    let (a_rest, b_rest) = (a_chunks.remainder(), b_chunks.remainder());
    for (x, y) in a_chunks.zip(b_chunks) {
        for l in 0..8 {
            sums[l] += x[l] * y[l];
        }
    }
    let tail: f64 = a_rest.iter().zip(b_rest).map(|(x, y)| x * y).sum();
    (sums[0] + sums[4]) + (sums[1] + sums[5]) + (sums[2] + sums[6]) + (sums[3] + sums[7]) + tail
}

/// y += a x.
#[inline]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// Static compliance (m/N) of the hinged rail of length `length` on springs `seat` (N/m)
    /// at `seats`, under a unit force at `s`, from the closed-form Green's function of the
    /// hinged beam: bending a (L − b)(2Lb − b² − a²)/(6 EI L) plus, for Timoshenko, shear
    /// a (L − b)/(κGA L) (a <= b): c(s) = g(s,s) − g(s,·)ᵀ (G + I/k)⁻¹ g(·,s).
    fn discretely_supported_compliance(
        length: f64,
        ei: f64,
        kga: Option<f64>,
        seat: f64,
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
            g(seats[i], seats[j]) + if i == j { 1.0 / seat } else { 0.0 }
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
                    seat,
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
}
