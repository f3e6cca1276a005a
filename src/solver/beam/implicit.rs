//! The fast path's implicit Hertz contact. The reference holds every contact force P_n over
//! the step; its step is then bounded by the wheel on its Hertz spring against the rail's modal
//! masses (a frequency that rises without end as modes are added). Here the contact force
//! enters the wheel and the rail modes as the Newmark average-acceleration (trapezoidal) mean
//! β P_{n+1} + (1 - 2β) P_n + β P_{n-1}, β = 1/4 (Newmark 1959, in its two-step form; Hughes
//! 1987 §9.1), with P_{n+1} = H(z_w,n+1 - Σ_k Z_k(s_j) q_k,n+1) the Hertz law at the new state.
//! Both the wheel's central difference and the modal propagator are linear in the unknown, so
//! after the explicit advance (P_{n+1} = 0) the new approaches are δ = δ̃ - A P_{n+1} with the
//! constant W x W one-step compliance
//!
//! A_jl = β [Δt²/m_j δ_jl + Σ_k Z_k(s_j) Δt²ψ_k Z_k(s_l)]
//!
//! (m_j the wheel's mass, Δt²ψ_k the propagator's force gain on q_k), and P_{n+1} solves the W
//! equations P = H(δ̃ - A P) by semismooth Newton (the Jacobian I + H'(δ) A is nonsingular: A is
//! positive definite, H' >= 0, and H' = 0 out of contact). A static state stays a fixed point.

use crate::vehicle::RailModel;

/// Newmark's β of the contact mean (average acceleration: second order, and unconditionally
/// stable for a linear spring integrated alone).
const BETA: f64 = 0.25;

/// Newton stops when no wheel force changes by more than this fraction of the largest static
/// wheel load.
const TOLERANCE: f64 = 1e-12;
const MAX_ITERATIONS: usize = 50;

/// The constant parts of the implicit contact at one step.
#[derive(Debug, Clone, Default)]
pub(super) struct ImplicitContact {
    wheels: usize,
    /// A, row-major W x W.
    compliance: Vec<f64>,
    /// β Δt²/m_j: the wheel's own share of A, applied to the wheel after the solve.
    wheel_gain: Vec<f64>,
    /// Newton's absolute tolerance (N).
    tolerance_n: f64,
}

/// Newton's work space (W x W and W), allocated once per pass.
pub(super) struct ContactScratch {
    jacobian: Vec<f64>,
    residual: Vec<f64>,
    pub(super) delta: Vec<f64>,
}

/// The weights of P_{n-1} and P_n in the mean the explicit advance applies.
pub(super) fn explicit_weights() -> (f64, f64) {
    (BETA, 1.0 - 2.0 * BETA)
}

impl ImplicitContact {
    /// For wheel shapes `wheel_shapes` (W x K row-major), the propagator's force gains `gain`
    /// on q_k and the central difference's force gain on the wheels, `span_s2` / m_j (Δt² on
    /// equal steps, h (h + h')/2 on uneven ones).
    pub(super) fn new(
        model: &RailModel,
        wheel_shapes: &[f64],
        gain: &[f64],
        span_s2: f64,
        static_loads: &[f64],
    ) -> ImplicitContact {
        let wheels = model.wheels.len();
        let modes = gain.len();
        let shape = |j: usize| &wheel_shapes[j * modes..(j + 1) * modes];
        let mut compliance = vec![0.0; wheels * wheels];
        for j in 0..wheels {
            for l in 0..wheels {
                let rail: f64 = shape(j)
                    .iter()
                    .zip(shape(l))
                    .zip(gain)
                    .map(|((a, b), g)| a * g * b)
                    .sum();
                compliance[j * wheels + l] = BETA * rail;
            }
        }
        let wheel_gain: Vec<f64> = model
            .wheels
            .iter()
            .map(|wheel| BETA * span_s2 / model.dofs[wheel.dof].inertia)
            .collect();
        for (j, g) in wheel_gain.iter().enumerate() {
            compliance[j * wheels + j] += g;
        }
        let largest = static_loads.iter().copied().fold(0.0, f64::max);
        ImplicitContact {
            wheels,
            compliance,
            wheel_gain,
            tolerance_n: TOLERANCE * largest,
        }
    }

    pub(super) fn scratch(&self) -> ContactScratch {
        ContactScratch {
            jacobian: vec![0.0; self.wheels * self.wheels],
            residual: vec![0.0; self.wheels],
            delta: vec![0.0; self.wheels],
        }
    }

    /// β of the wheel's own mass term.
    pub(super) fn wheel_gain(&self, j: usize) -> f64 {
        self.wheel_gain[j]
    }

    pub(super) fn beta(&self) -> f64 {
        BETA
    }

    /// P = H(δ̃ - A P) for δ̃ = `scratch.delta`, starting from `p`; false if Newton did not
    /// converge.
    // Rows of A, J, δ̃ and P are walked together by wheel index.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn solve(&self, g: f64, scratch: &mut ContactScratch, p: &mut [f64]) -> bool {
        match self.wheels {
            4 => self.solve_fixed::<4>(g, &scratch.delta, p),
            2 => self.solve_fixed::<2>(g, &scratch.delta, p),
            _ => self.solve_any(g, scratch, p),
        }
    }

    /// [`ImplicitContact::solve`] for `N` wheels in arrays (no bounds checks or loops of
    /// unknown length): the same operations in the same order, so the same bits.
    #[allow(clippy::needless_range_loop)]
    fn solve_fixed<const N: usize>(&self, g: f64, delta: &[f64], p: &mut [f64]) -> bool {
        let a: [[f64; N]; N] =
            std::array::from_fn(|j| std::array::from_fn(|l| self.compliance[j * N + l]));
        let delta: [f64; N] = std::array::from_fn(|j| delta[j]);
        let mut x: [f64; N] = std::array::from_fn(|j| p[j]);
        let mut result = false;
        for _ in 0..MAX_ITERATIONS {
            let mut jacobian = [[0.0; N]; N];
            let mut residual = [0.0; N];
            for j in 0..N {
                let row = &a[j];
                let d = delta[j] - row.iter().zip(&x).map(|(u, v)| u * v).sum::<f64>();
                let (force, tangent) = hertz(d, g);
                residual[j] = force - x[j];
                for (entry, a) in jacobian[j].iter_mut().zip(row) {
                    *entry = tangent * a;
                }
                jacobian[j][j] += 1.0;
            }
            if !solve_fixed_in_place(&mut jacobian, &mut residual) {
                break;
            }
            let mut change: f64 = 0.0;
            for (xj, dp) in x.iter_mut().zip(&residual) {
                *xj += dp;
                change = change.max(dp.abs());
            }
            if !change.is_finite() {
                break;
            }
            if change <= self.tolerance_n {
                result = true;
                break;
            }
        }
        p[..N].copy_from_slice(&x);
        result
    }

    #[allow(clippy::needless_range_loop)]
    fn solve_any(&self, g: f64, scratch: &mut ContactScratch, p: &mut [f64]) -> bool {
        let w = self.wheels;
        let a = &self.compliance;
        for _ in 0..MAX_ITERATIONS {
            // r = P - H(d), J = I + H'(d) A, d = δ̃ - A P.
            for j in 0..w {
                let row = &a[j * w..(j + 1) * w];
                let d = scratch.delta[j] - row.iter().zip(&*p).map(|(x, y)| x * y).sum::<f64>();
                let (force, tangent) = hertz(d, g);
                scratch.residual[j] = force - p[j];
                let jacobian = &mut scratch.jacobian[j * w..(j + 1) * w];
                for (entry, a) in jacobian.iter_mut().zip(row) {
                    *entry = tangent * a;
                }
                jacobian[j] += 1.0;
            }
            if !solve_in_place(&mut scratch.jacobian, &mut scratch.residual, w) {
                return false;
            }
            let mut change: f64 = 0.0;
            for (pj, dp) in p.iter_mut().zip(&scratch.residual) {
                *pj += dp;
                change = change.max(dp.abs());
            }
            if !change.is_finite() {
                return false;
            }
            if change <= self.tolerance_n {
                return true;
            }
        }
        false
    }
}

/// Hertz force and tangent at approach `d`.
#[inline]
fn hertz(d: f64, g: f64) -> (f64, f64) {
    if d > 0.0 {
        let root = (d / g).sqrt();
        (d / g * root, 1.5 * root / g)
    } else {
        (0.0, 0.0)
    }
}

/// [`solve_in_place`] on arrays: the same routine on the rows laid end to end, inlined with
/// `N` known so that its loops are unrolled and unchecked.
#[inline(always)]
fn solve_fixed_in_place<const N: usize>(j: &mut [[f64; N]; N], b: &mut [f64; N]) -> bool {
    solve_in_place(j.as_flattened_mut(), b, N)
}

/// Solves J x = b in place (b becomes x) by Gaussian elimination with partial pivoting; false if
/// J is singular.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn solve_in_place(j: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&r, &s| j[r * n + col].abs().total_cmp(&j[s * n + col].abs()))
            .unwrap_or(col);
        if j[pivot * n + col] == 0.0 {
            return false;
        }
        if pivot != col {
            for c in 0..n {
                j.swap(pivot * n + c, col * n + c);
            }
            b.swap(pivot, col);
        }
        let d = j[col * n + col];
        for r in col + 1..n {
            let factor = j[r * n + col] / d;
            if factor != 0.0 {
                for c in col..n {
                    j[r * n + c] -= factor * j[col * n + c];
                }
                b[r] -= factor * b[col];
            }
        }
    }
    for col in (0..n).rev() {
        let row = &j[col * n..(col + 1) * n];
        let tail: f64 = row[col + 1..]
            .iter()
            .zip(&b[col + 1..])
            .map(|(a, x)| a * x)
            .sum();
        b[col] = (b[col] - tail) / row[col];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fixed_size_newton_gives_the_bits_of_the_general_one() {
        // A symmetric positive definite compliance coupling two bogies of two wheels, one
        // wheel out of contact at the start of some cases.
        for wheels in [2, 4] {
            let mut compliance = vec![0.0; wheels * wheels];
            for j in 0..wheels {
                for l in 0..wheels {
                    let gap = (j as f64 - l as f64).abs();
                    compliance[j * wheels + l] = 3e-10 * (-0.9 * gap).exp() * (1.0 + 0.1 * gap);
                }
                compliance[j * wheels + j] += 2e-10;
            }
            let contact = ImplicitContact {
                wheels,
                compliance,
                wheel_gain: vec![1e-10; wheels],
                tolerance_n: TOLERANCE * 1.2e5,
            };
            let g = 4.3e-8;
            for case in 0..6 {
                let mut scratch = contact.scratch();
                for (j, d) in scratch.delta.iter_mut().enumerate() {
                    *d = 1e-4 * (1.0 + 0.3 * ((case * 5 + j * 3) % 7) as f64) - 2e-5 * case as f64;
                }
                let start: Vec<f64> = (0..wheels).map(|j| 1e5 + 3e3 * (j + case) as f64).collect();
                let (mut fixed, mut general) = (start.clone(), start);
                let delta = scratch.delta.clone();
                assert!(contact.solve(g, &mut scratch, &mut fixed));
                assert!(contact.solve_any(g, &mut scratch, &mut general));
                assert_eq!(scratch.delta, delta);
                let bits = |v: &[f64]| v.iter().map(|z| z.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fixed), bits(&general), "{wheels} wheels, case {case}");
                assert!(fixed.iter().any(|&p| p > 0.0));
            }
        }
    }
}
