//! The `beam` solver: the rail as a discretely supported Timoshenko (or Euler) beam on rail
//! pads, rigid sleeper masses and ballast (Xiao 2010 §2.2-2.4 after Zhai;
//! `track-models.md` §7), in Xiao's moving-sleeper frame (`numerics.md` §8).
//!
//! * The rail is a hinged beam of length L (whole sleeper bays) that moves with the vehicle, the
//!   whole vehicle centred on it with `window_margin_m` of rail beyond the outer axles. Its
//!   vertical motion is expanded in mass-normalised hinged modes (Xiao eqs 20-27):
//!   Z_k = sqrt(2/(mL)) sin(kπs/L), Ψ_k = sqrt(2/(ρIL)) cos(kπs/L), with
//!   q̈_k + a_k q_k - c_k w_k = Σ_j P_j Z_k(s_j) - Σ_i R_i Z_k(s_i) and ẅ_k + b_k w_k - c_k q_k = 0,
//!   a_k = (κGA/m)(kπ/L)², b_k = κGA/(ρI) + (E/ρ)(kπ/L)², c_k = κGA(kπ/L)/sqrt(mρI) (the printed
//!   sign and index misprints corrected, [M]). Euler option: q̈_k + (EI/m)(kπ/L)⁴ q_k = ....
//!   Modes are kept up to 1.3 times the pinned-pinned index (half-wavelength = sleeper spacing).
//!   No modal damping (Xiao).
//! * Ground sleepers pass backwards through the window at the train speed. Each rail seat:
//!   pad R_i = K_p (z_r - z_s) + C_p (ż_r - ż_s), with the rail velocity at the moving sleeper
//!   including the convective term -v ∂z_r/∂s; sleeper m_s z̈_s = R_i - B_i with the ballast force
//!   B_i = K_b (z_s - z_b) + C_b (ż_s - ż_b); Zhai ballast mass m_b z̈_b = B_i - K_f z_b - C_f ż_b -
//!   K_w (2z_b - z_b,i-1 - z_b,i+1) - C_w (...), neighbours outside the window held at zero; with
//!   no ballast mass the ballast spring goes to rigid ground. The moving-sleeper frame neglects
//!   the rail's own convective inertia (error of order (v/v_c)², [M]).
//! * A sleeper's state lives with the ground sleeper: ahead of the window it is at rest, inside
//!   it is integrated, behind it is frozen; per-sleeper peaks are recorded as it passes.
//! * Integration is Hunt's central difference with three-point velocities for every DOF, the
//!   vehicle as in the lumped solver; the step is `stability_safety` × 2/ω_max of the linearised
//!   system (Hertz tangent at three times the static load), ω_max from its eigenvalues.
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
    BeamTheory, Histories, Options, PassResult, Summary, divergence, nearest_axle, sleeper_grid,
    step_size, track_acceleration,
};
use crate::error::{Error, Result};
use crate::profile::Geometry;
use crate::track::{InfluenceLine, Seat, Track};
use crate::vehicle::RailModel;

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
    record_histories: bool,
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
        let modes = (1.3 * bays as f64).ceil() as usize;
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
            record_histories: options.record_histories,
            model,
        };
        let (layout, stiffness, mass) = pass.track_system(true);
        let (system, force, contacts) = pass.coupled_system(&layout, &stiffness);
        let guess = pass.model.static_wheel_loads_n();
        let g = pass.model.hertz_coefficient_m_per_n_2_3;
        let (state, loads) = equilibrium(&system, &force, &contacts, g, &guess, &context)?;
        let (nv, nm, ns) = (layout.vehicle, layout.modal, layout.sleepers);
        pass.static_vehicle = state.as_slice()[..nv].to_vec();
        pass.static_modal = state.as_slice()[nv..nv + nm].to_vec();
        pass.static_sleepers = state.as_slice()[nv + nm..nv + nm + ns].to_vec();
        pass.static_ballast = state.as_slice()[nv + nm + ns..].to_vec();
        let omega_max = pass.highest_frequency(&layout, &system, &mass, &contacts, &loads);
        pass.static_loads = loads;
        pass.dt_s = step_size(
            options.stability_safety * 2.0 / omega_max,
            2.0 / omega_max,
            profile_dx_m,
            speed_m_s,
            options.dt_s,
            &context,
        )?;
        pass.static_influence =
            pass.static_rail_seat_line(&layout, &stiffness, margin, &context)?;
        Ok(pass)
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

    /// Window sleeper positions at the reference (mid-bay) phase.
    fn reference_sleepers(&self) -> Vec<f64> {
        let spacing = self.track.spacing_m();
        let bays = (self.rail.length_m / spacing).round() as usize;
        (0..bays).map(|n| (n as f64 + 0.5) * spacing).collect()
    }

    /// Linear stiffness and mass of the track alone (modal + sleepers + ballast) with the
    /// sleepers at the reference phase; `with_vehicle` reserves the vehicle DOFs in front.
    fn track_system(&self, with_vehicle: bool) -> (Layout, DMatrix<f64>, DVector<f64>) {
        let sleepers = self.reference_sleepers();
        let seat = &self.seat;
        let has_ballast = seat.ballast_mass_kg > 0.0;
        let layout = Layout {
            vehicle: if with_vehicle { self.model.len() } else { 0 },
            modal: self.rail.coordinates(),
            sleepers: sleepers.len(),
            ballast: if has_ballast { sleepers.len() } else { 0 },
        };
        let n = layout.total();
        let mut k = DMatrix::zeros(n, n);
        let mut m = DVector::zeros(n);
        let modes = self.rail.modes;
        let base = layout.vehicle;
        for mode in 0..modes {
            let q = base + mode;
            k[(q, q)] += self.rail.a[mode];
            m[q] = 1.0;
            if self.rail.theory == BeamTheory::Timoshenko {
                let w = base + modes + mode;
                k[(w, w)] += self.rail.b[mode];
                k[(q, w)] -= self.rail.c[mode];
                k[(w, q)] -= self.rail.c[mode];
                m[w] = 1.0;
            }
        }
        let mut shape = vec![0.0; modes];
        for (i, &s) in sleepers.iter().enumerate() {
            self.rail.shape(s, &mut shape);
            let sleeper = layout.sleeper(i);
            let kp = seat.pad_stiffness_n_per_m;
            for a in 0..modes {
                for b in 0..modes {
                    k[(base + a, base + b)] += kp * shape[a] * shape[b];
                }
                k[(base + a, sleeper)] -= kp * shape[a];
                k[(sleeper, base + a)] -= kp * shape[a];
            }
            k[(sleeper, sleeper)] += kp + seat.ballast_stiffness_n_per_m;
            m[sleeper] = seat.sleeper_mass_kg;
            if has_ballast {
                let ballast = layout.ballast_dof(i);
                k[(sleeper, ballast)] -= seat.ballast_stiffness_n_per_m;
                k[(ballast, sleeper)] -= seat.ballast_stiffness_n_per_m;
                k[(ballast, ballast)] += seat.ballast_stiffness_n_per_m
                    + seat.subgrade_stiffness_n_per_m
                    + 2.0 * seat.shear_stiffness_n_per_m;
                if i + 1 < sleepers.len() {
                    let next = layout.ballast_dof(i + 1);
                    k[(ballast, next)] -= seat.shear_stiffness_n_per_m;
                    k[(next, ballast)] -= seat.shear_stiffness_n_per_m;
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
        let n = layout.total();
        let a = DMatrix::from_fn(n, n, |r, c| k[(r, c)] / (mass[r] * mass[c]).sqrt());
        a.symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .sqrt()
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
        let (layout, k, _) = self.track_system(false);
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
        let wheels = model.wheels.len();
        let modes = rail.modes;
        let timoshenko = rail.theory == BeamTheory::Timoshenko;
        let spacing = self.track.spacing_m();
        let offset = self.track.sleeper_offset_m();
        let length = rail.length_m;
        let (v, dt) = (self.speed_m_s, self.dt_s);
        let g = model.hertz_coefficient_m_per_n_2_3;
        let has_ballast = seat.ballast_mass_kg > 0.0;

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
        let steps = ((end - start) / (v * dt)).ceil() as usize;
        // Ground sleepers that will ever be in the window: first at s = l/2 at t = 0.
        let first_ground = origin_index as i64 + 1;
        let reference_count = self.static_sleepers.len();
        let last_ground = ((end - self.front_s + length - offset) / spacing).ceil() as i64 + 1;
        let ground_count = (last_ground - first_ground + 1) as usize;
        let mut zs = [
            vec![0.0; ground_count],
            vec![0.0; ground_count],
            vec![0.0; ground_count],
        ];
        let mut zb = [
            vec![0.0; ground_count],
            vec![0.0; ground_count],
            vec![0.0; ground_count],
        ];
        for n in 0..reference_count {
            for level in zs.iter_mut() {
                level[n] = self.static_sleepers[n];
            }
            if has_ballast {
                for level in zb.iter_mut() {
                    level[n] = self.static_ballast[n];
                }
            }
        }
        let mut zs_next = vec![0.0; ground_count];
        let mut zb_next = vec![0.0; ground_count];
        let mut ballast_force = vec![0.0; ground_count];
        let mut seat_force = vec![0.0; ground_count];

        let mut q = [
            self.static_modal.clone(),
            self.static_modal.clone(),
            self.static_modal.clone(),
        ];
        let mut q_next = vec![0.0; q[0].len()];
        let mut modal_force = vec![0.0; modes];
        let mut velocity = vec![0.0; modes];
        let mut sines = vec![0.0; modes];
        let mut vehicle = VehicleState::at_rest(model, &self.static_vehicle);
        let mut contact = vec![0.0; wheels];
        let mut acceleration = vec![0.0; wheels];
        let mut axle_x = vec![0.0; wheels];

        let mut sleepers = sleeper_grid(geometry, &self.track, wheels);
        let reach = self.static_influence.reach() as i64;
        let window_slots = (length / spacing).ceil() as usize + 2 * reach as usize + 4;
        let mut static_buffer = vec![0.0; window_slots];
        let mut summary = Summary {
            static_wheel_force_n: self.static_loads.clone(),
            peak_wheel_force_n: vec![f64::NEG_INFINITY; wheels],
            min_wheel_force_n: vec![f64::INFINITY; wheels],
            dt_s: dt,
            steps,
            ..Summary::default()
        };
        let mut histories = self.record_histories.then(|| Histories {
            t_s: Vec::with_capacity(steps + 1),
            x_m: Vec::with_capacity(steps + 1),
            wheel_force_n: vec![Vec::with_capacity(steps + 1); wheels],
        });
        let limit = 20.0 * self.static_loads.iter().copied().fold(0.0, f64::max);
        let inverse_2dt = 1.0 / (2.0 * dt);
        let dt2 = dt * dt;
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
                let rail_z: f64 = shape.iter().zip(&q[0][..modes]).map(|(a, b)| a * b).sum();
                let p = hertz_force_n(vehicle.current[wheel.dof] - rail_z, g);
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
            for mode in 0..modes {
                velocity[mode] = (3.0 * q[0][mode] - 4.0 * q[1][mode] + q[2][mode]) * inverse_2dt;
                let mut force = 0.0;
                for j in 0..wheels {
                    force += contact[j] * self.wheel_shapes[j * modes + mode];
                }
                modal_force[mode] = force;
            }
            // Sleepers inside the window: s in (0, L).
            let low = ((window_origin - offset) / spacing).floor() as i64 + 1;
            let high = ((window_origin + length - offset) / spacing).ceil() as i64 - 1;
            for index in low..=high {
                let local = (index - first_ground) as usize;
                let s = offset + index as f64 * spacing - window_origin;
                if s <= 0.0 || s >= length || local >= ground_count {
                    continue;
                }
                let (sin1, cos1) = (wave * s).sin_cos();
                let (mut sin_k, mut cos_k) = (sin1, cos1);
                let (mut displacement, mut rail_velocity, mut slope) = (0.0, 0.0, 0.0);
                for mode in 0..modes {
                    sines[mode] = sin_k;
                    displacement += sin_k * q[0][mode];
                    rail_velocity += sin_k * velocity[mode];
                    slope += (mode + 1) as f64 * cos_k * q[0][mode];
                    let next_sin = sin_k * cos1 + cos_k * sin1;
                    cos_k = cos_k * cos1 - sin_k * sin1;
                    sin_k = next_sin;
                }
                let amplitude = rail.amplitude;
                let rail_z = amplitude * displacement;
                let rail_dz = amplitude * (rail_velocity - v * wave * slope);
                let sleeper_z = zs[0][local];
                let sleeper_dz =
                    (3.0 * sleeper_z - 4.0 * zs[1][local] + zs[2][local]) * inverse_2dt;
                let pad = seat.pad_stiffness_n_per_m * (rail_z - sleeper_z)
                    + seat.pad_damping_n_s_per_m * (rail_dz - sleeper_dz);
                let projected = pad * amplitude;
                for mode in 0..modes {
                    modal_force[mode] -= projected * sines[mode];
                }
                let (ballast_z, ballast_dz) = if has_ballast {
                    let z = zb[0][local];
                    (
                        z,
                        (3.0 * z - 4.0 * zb[1][local] + zb[2][local]) * inverse_2dt,
                    )
                } else {
                    (0.0, 0.0)
                };
                let ballast = seat.ballast_stiffness_n_per_m * (sleeper_z - ballast_z)
                    + seat.ballast_damping_n_s_per_m * (sleeper_dz - ballast_dz);
                seat_force[local] = pad;
                ballast_force[local] = ballast;
                zs_next[local] =
                    2.0 * sleeper_z - zs[1][local] + dt2 * (pad - ballast) / seat.sleeper_mass_kg;
                if has_ballast {
                    let neighbour = |n: i64, level: &Vec<f64>| -> f64 {
                        let s_n = offset + n as f64 * spacing - window_origin;
                        if s_n <= 0.0 || s_n >= length {
                            0.0
                        } else {
                            level[(n - first_ground) as usize]
                        }
                    };
                    let (left, right) =
                        (neighbour(index - 1, &zb[0]), neighbour(index + 1, &zb[0]));
                    let left_velocity = (3.0 * left - 4.0 * neighbour(index - 1, &zb[1])
                        + neighbour(index - 1, &zb[2]))
                        * inverse_2dt;
                    let right_velocity = (3.0 * right - 4.0 * neighbour(index + 1, &zb[1])
                        + neighbour(index + 1, &zb[2]))
                        * inverse_2dt;
                    let shear = seat.shear_stiffness_n_per_m * (2.0 * ballast_z - left - right)
                        + seat.shear_damping_n_s_per_m
                            * (2.0 * ballast_dz - left_velocity - right_velocity);
                    let ground = seat.subgrade_stiffness_n_per_m * ballast_z
                        + seat.subgrade_damping_n_s_per_m * ballast_dz;
                    zb_next[local] = 2.0 * ballast_z - zb[1][local]
                        + dt2 * (ballast - ground - shear) / seat.ballast_mass_kg;
                }
                summary.peak_ballast_force_n = summary.peak_ballast_force_n.max(ballast);
            }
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
            for index in low..=high {
                let local = (index - first_ground) as usize;
                if local >= ground_count {
                    continue;
                }
                let x = offset + index as f64 * spacing;
                let slot = (index - buffer_low) as usize;
                let reference = if slot < window_slots {
                    static_buffer[slot]
                } else {
                    0.0
                };
                sleepers.record(
                    index,
                    nearest_axle(x, &axle_x),
                    seat_force[local],
                    ballast_force[local],
                    reference,
                );
            }
            // Advance the rail modes.
            for mode in 0..modes {
                let qk = q[0][mode];
                let mut restoring = rail.a[mode] * qk;
                if timoshenko {
                    let w = q[0][modes + mode];
                    restoring -= rail.c[mode] * w;
                    let w_force = -rail.b[mode] * w + rail.c[mode] * qk;
                    q_next[modes + mode] = 2.0 * w - q[1][modes + mode] + dt2 * w_force;
                }
                q_next[mode] = 2.0 * qk - q[1][mode] + dt2 * (modal_force[mode] - restoring);
            }
            let [current, previous, older] = &mut q;
            std::mem::swap(older, previous);
            std::mem::swap(previous, current);
            std::mem::swap(current, &mut q_next);
            for index in low..=high {
                let local = (index - first_ground) as usize;
                let s = offset + index as f64 * spacing - window_origin;
                if s <= 0.0 || s >= length || local >= ground_count {
                    continue;
                }
                zs[2][local] = zs[1][local];
                zs[1][local] = zs[0][local];
                zs[0][local] = zs_next[local];
                if has_ballast {
                    zb[2][local] = zb[1][local];
                    zb[1][local] = zb[0][local];
                    zb[0][local] = zb_next[local];
                }
            }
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
                if let Some((k, value)) = q[0].iter().enumerate().find(|(_, z)| !z.is_finite()) {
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
