//! The vehicle half of a pass: Hunt's component element method (Hunt 1986 §3.3, Fig 3.14;
//! `docs/numerics.md` §1). No matrices are assembled; each step sums the element forces on every
//! mass, adds gravity, the contact forces and the track-following forcing -M Z̈_t (eq 3.2), and
//! advances by central difference z_{T+1} = 2 z_T - z_{T-1} + Δt² Q/m. Element velocities come
//! from the three-point backward difference inside the damper law. Nothing allocates per step.

use super::StepSizes;
use super::elements::{FrictionState, ViscousState};
use crate::vehicle::RailModel;

/// History of one suspension element.
#[derive(Debug, Clone)]
struct ElementState {
    viscous: Option<ViscousState>,
    friction: Option<FrictionState>,
}

/// Vehicle displacements (track-following coordinates, down positive) and element memory.
#[derive(Debug, Clone)]
pub struct VehicleState {
    /// DOF values at the current instant.
    pub current: Vec<f64>,
    /// DOF values at the previous instant.
    pub previous: Vec<f64>,
    next: Vec<f64>,
    force: Vec<f64>,
    elements: Vec<ElementState>,
}

impl VehicleState {
    /// At rest at `displacement` (a static equilibrium): z_{-1} = z_0, dampers and friction
    /// sliders carrying nothing (Hunt's equations are about static equilibrium).
    pub fn at_rest(model: &RailModel, displacement: &[f64]) -> VehicleState {
        let elements = model
            .elements
            .iter()
            .map(|element| {
                let x = deflection(&element.coupling, displacement);
                ElementState {
                    viscous: element.viscous.map(|v| {
                        ViscousState::at_rest(v.damping_n_s_per_m, v.series_stiffness_n_per_m, x)
                    }),
                    friction: element
                        .friction
                        .map(|f| FrictionState::at_rest(f.limit_n, f.series_stiffness_n_per_m, x)),
                }
            })
            .collect();
        VehicleState {
            current: displacement.to_vec(),
            previous: displacement.to_vec(),
            next: vec![0.0; displacement.len()],
            force: vec![0.0; displacement.len()],
            elements,
        }
    }

    /// One central-difference step. `contact_n[j]` is the contact force of wheel j (upwards on
    /// the wheel), `track_acceleration[j]` the down-positive irregularity acceleration Z̈_t under
    /// wheel j.
    #[inline]
    pub fn step(
        &mut self,
        model: &RailModel,
        contact_n: &[f64],
        track_acceleration: &[f64],
        dt_s: f64,
    ) {
        self.step_between(
            model,
            contact_n,
            track_acceleration,
            StepSizes::uniform(dt_s),
        );
    }

    /// [`VehicleState::step`] on a variable step grid (`steps` around the current instant):
    /// the dampers' backward differences and the central difference on uneven steps, the same
    /// bits as `step` on equal ones.
    #[inline]
    pub(crate) fn step_between(
        &mut self,
        model: &RailModel,
        contact_n: &[f64],
        track_acceleration: &[f64],
        steps: StepSizes,
    ) {
        let wheels = model.wheels.len();
        for (i, dof) in model.dofs.iter().enumerate() {
            let row = &model.track_map[i * wheels..(i + 1) * wheels];
            let forcing: f64 = row.iter().zip(track_acceleration).map(|(c, a)| c * a).sum();
            self.force[i] = dof.constant_force_n - dof.inertia * forcing;
        }
        for (wheel, p) in model.wheels.iter().zip(contact_n) {
            self.force[wheel.dof] -= p;
        }
        for (element, state) in model.elements.iter().zip(self.elements.iter_mut()) {
            let x = deflection(&element.coupling, &self.current);
            let mut p = element.stiffness_n_per_m * x;
            if let Some(viscous) = state.viscous.as_mut() {
                p += viscous.force_uneven(x, steps.last_s, steps.before_s);
            }
            if let Some(friction) = state.friction.as_mut() {
                p += friction.force(x);
            }
            for &(i, c) in &element.coupling {
                self.force[i] -= c * p;
            }
        }
        for (i, dof) in model.dofs.iter().enumerate() {
            self.next[i] = steps.central_difference(
                self.current[i],
                self.previous[i],
                self.force[i],
                dof.inertia,
            );
        }
        std::mem::swap(&mut self.previous, &mut self.current);
        std::mem::swap(&mut self.current, &mut self.next);
    }
}

/// Element deflection x = Σ c_i z_i.
#[inline]
pub fn deflection(coupling: &[(usize, f64)], z: &[f64]) -> f64 {
    coupling.iter().map(|&(i, c)| c * z[i]).sum()
}
