//! Static equilibrium of vehicle + track + Hertz preload under gravity (`docs/numerics.md` §6):
//! Newton iteration on K u + Σ_j P_j(a_j·u) a_j = f, where a_j maps the displacements to the
//! Hertz compression of wheel j (wheel DOF minus the rail displacement under it) and P is the
//! unilateral Hertz law. The start is the linearised contact at the rigid-support wheel loads.

use nalgebra::{DMatrix, DVector};

use super::elements::{hertz_approach_m, hertz_force_n, hertz_tangent_n_per_m};
use crate::error::{Error, Result};

/// The compression of one contact: δ = Σ coefficient × u over `terms` (wheel +1, rail -shape).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactMap {
    /// (DOF index, coefficient) pairs.
    pub terms: Vec<(usize, f64)>,
}

impl ContactMap {
    fn compression(&self, u: &DVector<f64>) -> f64 {
        self.terms.iter().map(|&(i, c)| c * u[i]).sum()
    }

    fn add_outer(&self, matrix: &mut DMatrix<f64>, k: f64) {
        for &(i, ci) in &self.terms {
            for &(j, cj) in &self.terms {
                matrix[(i, j)] += k * ci * cj;
            }
        }
    }

    fn add_vector(&self, vector: &mut DVector<f64>, value: f64) {
        for &(i, c) in &self.terms {
            vector[i] += value * c;
        }
    }
}

/// Solves the static state; `loads_guess_n` are the expected contact forces (rigid supports).
/// Returns the displacements and the contact forces.
pub fn equilibrium(
    stiffness: &DMatrix<f64>,
    force: &DVector<f64>,
    contacts: &[ContactMap],
    hertz_coefficient: f64,
    loads_guess_n: &[f64],
    context: &str,
) -> Result<(DVector<f64>, Vec<f64>)> {
    let mut matrix = stiffness.clone();
    let mut rhs = force.clone();
    for (contact, &load) in contacts.iter().zip(loads_guess_n) {
        let approach = hertz_approach_m(load, hertz_coefficient);
        let k = hertz_tangent_n_per_m(approach, hertz_coefficient);
        contact.add_outer(&mut matrix, k);
        contact.add_vector(&mut rhs, -(load - k * approach));
    }
    let mut u = solve(matrix, &rhs, context)?;
    let scale = force.amax().max(1.0);
    for _ in 0..60 {
        let mut residual = force - stiffness * &u;
        let mut jacobian = stiffness.clone();
        for contact in contacts {
            let delta = contact.compression(&u);
            contact.add_vector(&mut residual, -hertz_force_n(delta, hertz_coefficient));
            // A floor keeps the Jacobian regular if a wheel is momentarily out of contact.
            let k = hertz_tangent_n_per_m(delta, hertz_coefficient).max(1e3);
            contact.add_outer(&mut jacobian, k);
        }
        if residual.amax() < 1e-10 * scale {
            let loads = contacts
                .iter()
                .map(|c| hertz_force_n(c.compression(&u), hertz_coefficient))
                .collect();
            return Ok((u, loads));
        }
        u += solve(jacobian, &residual, context)?;
    }
    Err(Error::Numerics(format!(
        "{context}: the static equilibrium (Newton on the Hertz contacts) did not converge in 60 \
         iterations"
    )))
}

fn solve(matrix: DMatrix<f64>, rhs: &DVector<f64>, context: &str) -> Result<DVector<f64>> {
    matrix.lu().solve(rhs).ok_or_else(|| {
        Error::Numerics(format!(
            "{context}: the static stiffness matrix is singular"
        ))
    })
}
