//! Linear systems of the beam window with the sleepers at the reference (mid-bay) phase: the
//! static state (Newton on vehicle + modes + sleepers), the highest frequency and damping rate
//! of the explicit part for the step choice, and the static rail-seat influence line that is the
//! reference of the per-axle sleeper peaks.

use nalgebra::{DMatrix, DVector};

use super::BeamPass;
use super::kernels::dot;
use crate::error::{Error, Result};
use crate::solver::elements::{hertz_approach_m, hertz_tangent_n_per_m};
use crate::solver::statics::ContactMap;
use crate::solver::{BeamTheory, Integrator};
use crate::solver::{
    largest_mass_normalised_eigenvalue, largest_mass_normalised_eigenvalue_lanczos,
};
use crate::track::{InfluenceLine, Seat};

/// The coupling of two neighbouring seats' ballast shear springs: their mean (two equal values
/// give that value exactly).
#[inline]
pub(super) fn mean(a: f64, b: f64) -> f64 {
    0.5 * (a + b)
}

/// A largest mass-normalised eigenvalue solver (`crate::solver`'s dense or Lanczos one).
pub(super) type Largest = fn(&DMatrix<f64>, &[f64]) -> f64;

/// The step-choice eigenvalue solver of `integrator`: the dense one for the reference (its
/// bits are the yardstick), Lanczos rounded up for the fast path.
pub(super) fn largest_for(integrator: Integrator) -> Largest {
    match integrator {
        Integrator::Reference => largest_mass_normalised_eigenvalue,
        Integrator::Fast => largest_mass_normalised_eigenvalue_lanczos,
    }
}

/// Which coefficients [`BeamPass::track_system`] assembles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Coefficients {
    /// Every stiffness, the rail's modal stiffness included.
    Stiffness,
    /// The stiffness of the explicitly integrated part (no rail modal stiffness).
    Explicit,
    /// The dampers of pads, ballast, subgrade and ballast shear.
    Damping,
}

/// Layout of the linear static system (vehicle, modal, sleepers, ballast).
pub(super) struct Layout {
    pub(super) vehicle: usize,
    pub(super) modal: usize,
    pub(super) sleepers: usize,
    pub(super) ballast: usize,
}

impl Layout {
    pub(super) fn total(&self) -> usize {
        self.vehicle + self.modal + self.sleepers + self.ballast
    }
    pub(super) fn sleeper(&self, i: usize) -> usize {
        self.vehicle + self.modal + i
    }
    pub(super) fn ballast_dof(&self, i: usize) -> usize {
        self.vehicle + self.modal + self.sleepers + i
    }
}

impl BeamPass {
    /// Static rail displacement at the window sleepers of the reference phase.
    pub(super) fn static_rail_at_sleepers(&self) -> Vec<f64> {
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
    pub(super) fn reference_sleepers(&self) -> Vec<f64> {
        let spacing = self.track.spacing_m();
        let bays = (self.rail.length_m / spacing).round() as usize;
        (0..bays).map(|n| (n as f64 + 0.5) * spacing).collect()
    }

    /// Linear stiffness (or damping) and mass of the track alone (modal + sleepers + ballast)
    /// with the sleepers at the reference phase; `with_vehicle` reserves the vehicle DOFs in
    /// front. [`Coefficients::Explicit`] leaves out the rail's own modal stiffness (a_k, b_k,
    /// c_k): the part the exact propagator integrates, for the stability bound of the explicit
    /// rest; [`Coefficients::Damping`] assembles the dampers of the same layers.
    pub(super) fn track_system(
        &self,
        with_vehicle: bool,
        coefficients: Coefficients,
    ) -> (Layout, DMatrix<f64>, DVector<f64>) {
        let seats = vec![self.seat; self.reference_sleepers().len()];
        self.track_system_on(&seats, with_vehicle, coefficients)
    }

    /// [`BeamPass::track_system`] with each window sleeper's own seat (`seats`, one per
    /// reference sleeper). The ballast shear spring between two neighbours is the mean of
    /// their seats' (equal seats: the seat's value exactly).
    pub(super) fn track_system_on(
        &self,
        seats: &[Seat],
        with_vehicle: bool,
        coefficients: Coefficients,
    ) -> (Layout, DMatrix<f64>, DVector<f64>) {
        self.track_system_at(
            &self.reference_sleepers(),
            seats,
            with_vehicle,
            coefficients,
        )
    }

    /// [`BeamPass::track_system_on`] with the sleepers at window positions `sleepers` (m; a
    /// change of sleeper spacing), one seat each.
    pub(super) fn track_system_at(
        &self,
        sleepers: &[f64],
        seats: &[Seat],
        with_vehicle: bool,
        coefficients: Coefficients,
    ) -> (Layout, DMatrix<f64>, DVector<f64>) {
        let has_ballast = self.seat.ballast_mass_kg > 0.0;
        let layout = Layout {
            vehicle: if with_vehicle { self.model.len() } else { 0 },
            modal: self.rail.coordinates(),
            sleepers: sleepers.len(),
            ballast: if has_ballast { sleepers.len() } else { 0 },
        };
        // (pad, ballast, subgrade, shear) of one seat.
        let values = |seat: &Seat| match coefficients {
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
        let shear = |i: usize| values(&seats[i]).3;
        let mut shape = vec![0.0; modes];
        for (i, &s) in sleepers.iter().enumerate() {
            let seat = &seats[i];
            let (kp, kb, kf, kw) = values(seat);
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
                // Neighbours outside the window are held at zero through the seat's own spring.
                let left = if i > 0 { mean(shear(i - 1), kw) } else { kw };
                let right = if i + 1 < sleepers.len() {
                    mean(kw, shear(i + 1))
                } else {
                    kw
                };
                k[(sleeper, ballast)] -= kb;
                k[(ballast, sleeper)] -= kb;
                k[(ballast, ballast)] += kb + kf + (left + right);
                if i + 1 < sleepers.len() {
                    let next = layout.ballast_dof(i + 1);
                    k[(ballast, next)] -= right;
                    k[(next, ballast)] -= right;
                }
                m[ballast] = seat.ballast_mass_kg;
            }
        }
        (layout, k, m)
    }

    /// Adds the vehicle springs and gravity; returns the system, the force and the contacts.
    pub(super) fn coupled_system(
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

    /// ω_max of the linearised system: friction locked, Hertz tangent at 3× static load;
    /// `largest` is the eigenvalue solver (dense or Lanczos, see [`largest_for`]).
    pub(super) fn highest_frequency(
        &self,
        largest: Largest,
        layout: &Layout,
        system: &DMatrix<f64>,
        track_mass: &DVector<f64>,
        contacts: &[ContactMap],
        loads: &[f64],
    ) -> f64 {
        let (k, mass) = self.frequency_system(layout, system, track_mass, contacts, loads);
        largest(&k, &mass).sqrt()
    }

    /// The stiffness and masses whose largest eigenvalue is [`BeamPass::highest_frequency`]'s
    /// ω²_max.
    fn frequency_system(
        &self,
        layout: &Layout,
        system: &DMatrix<f64>,
        track_mass: &DVector<f64>,
        contacts: &[ContactMap],
        loads: &[f64],
    ) -> (DMatrix<f64>, Vec<f64>) {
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
        (k, self.explicit_mass(layout, track_mass))
    }

    /// The vehicle's inertias followed by the track's masses.
    fn explicit_mass(&self, layout: &Layout, track_mass: &DVector<f64>) -> Vec<f64> {
        let nv = self.model.len();
        (0..layout.total())
            .map(|i| {
                if i < nv {
                    self.model.dofs[i].inertia
                } else {
                    track_mass[i]
                }
            })
            .collect()
    }

    /// γ_max of the dampers (vehicle, pads, ballast, subgrade, shear) on the masses of the
    /// explicit part, for the damped stability limit, by `largest`.
    pub(super) fn highest_damping_rate(
        &self,
        largest: Largest,
        layout: &Layout,
        track_mass: &DVector<f64>,
    ) -> f64 {
        let (c, mass) = self.damping_system(layout, track_mass);
        largest(&c, &mass)
    }

    /// The damping matrix and masses of [`BeamPass::highest_damping_rate`].
    fn damping_system(
        &self,
        layout: &Layout,
        track_mass: &DVector<f64>,
    ) -> (DMatrix<f64>, Vec<f64>) {
        let nv = self.model.len();
        let (_, mut c, _) = self.track_system(true, Coefficients::Damping);
        let vehicle = self.model.damping_matrix();
        for r in 0..nv {
            for col in 0..nv {
                c[(r, col)] += vehicle[r * nv + col];
            }
        }
        (c, self.explicit_mass(layout, track_mass))
    }

    /// Static rail-seat forces of this model for a unit load at phases across the bay nearest
    /// the window centre (one factorisation, one solve per phase).
    pub(super) fn static_rail_seat_line(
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::Options;
    use crate::track::Track;
    use crate::vehicle::Vehicle;

    /// The Lanczos value against the dense one: at most 1e-9 above, never more than 1e-12
    /// below (it is rounded up).
    fn assert_close(a: &DMatrix<f64>, mass: &[f64], what: &str) {
        let dense = largest_mass_normalised_eigenvalue(a, mass);
        let lanczos = largest_mass_normalised_eigenvalue_lanczos(a, mass);
        let relative = (lanczos - dense) / dense;
        assert!(
            relative.abs() < 1e-9 && relative > -1e-12,
            "{what}: Lanczos {lanczos:e} against dense {dense:e} ({relative:e})"
        );
    }

    #[test]
    fn lanczos_matches_the_dense_eigenvalues_on_every_shipped_track() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/tracks");
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| {
                let path = e.unwrap().path();
                (path.extension()? == "toml")
                    .then(|| path.file_stem()?.to_str().map(String::from))?
            })
            .collect();
        names.sort();
        assert!(names.len() >= 5, "{names:?}");
        let model = Vehicle::load("hunt-freight-25t").unwrap().rail_model();
        for name in &names {
            let track = Track::load(name).unwrap();
            for theory in [BeamTheory::Timoshenko, BeamTheory::Euler] {
                let options = Options {
                    beam_theory: theory,
                    ..Options::default()
                };
                let pass = BeamPass::new(model.clone(), &track, 30.0, 0.1, &options).unwrap();
                let (layout, explicit, mass) = pass.track_system(true, Coefficients::Explicit);
                let (explicit, _, contacts) = pass.coupled_system(&layout, &explicit);
                let what = format!("{name} {theory:?}");
                for (springs, label) in [(&contacts[..], "with contact"), (&[][..], "without")] {
                    let (k, m) = pass.frequency_system(
                        &layout,
                        &explicit,
                        &mass,
                        springs,
                        &pass.static_loads,
                    );
                    assert_close(&k, &m, &format!("{what} stiffness {label}"));
                }
                let (c, m) = pass.damping_system(&layout, &mass);
                assert_close(&c, &m, &format!("{what} damping"));
            }
        }
    }

    /// A chain of n masses m joined by n + 1 springs k between fixed ends: K = k tridiag(-1,
    /// 2, -1), whose eigenvectors sin(i j π/(n+1)) give k(2 - 2cos(jπ/(n+1))), so
    /// λ_max = (4k/m) sin²(nπ/(2(n+1))). Its clustered top takes k = n iterations (exact);
    /// n = 150 takes the dense fallback after 64.
    #[test]
    fn lanczos_finds_the_top_of_a_spring_chain() {
        for n in [1, 2, 7, 60, 150] {
            let (k, m) = (3.5e7, 250.0);
            let a = DMatrix::from_fn(n, n, |r, c| match r.abs_diff(c) {
                0 => 2.0 * k,
                1 => -k,
                _ => 0.0,
            });
            let exact = 4.0 * k / m
                * (n as f64 * std::f64::consts::PI / (2.0 * (n + 1) as f64))
                    .sin()
                    .powi(2);
            let lanczos = largest_mass_normalised_eigenvalue_lanczos(&a, &vec![m; n]);
            let relative = (lanczos - exact) / exact;
            assert!(
                relative.abs() < 1e-9 && relative > -1e-12,
                "n = {n}: {lanczos:e} against {exact:e} ({relative:e})"
            );
        }
    }
}
