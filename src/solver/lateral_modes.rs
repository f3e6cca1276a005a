//! Modes of the linearised lateral system (two-axle vehicle on the lumped lateral track):
//! eigenvalues of the state matrix of [`LateralPass::state_matrix`] with linear Kalker creep,
//! named by the DOF group that holds most of the mode's kinetic energy.

use nalgebra::{Complex, DMatrix, DVector};

use super::lateral::LateralPass;

/// One complex mode pair.
#[derive(Debug, Clone, PartialEq)]
pub struct LateralMode {
    /// What moves most.
    pub name: String,
    /// Damped natural frequency (Hz).
    pub frequency_hz: f64,
    /// Damping ratio −Re λ/|λ| (negative: unstable, e.g. hunting above the critical speed).
    pub damping_ratio: f64,
    /// Share of the mode's kinetic energy in the wheelsets, body lateral, body yaw and the
    /// track layers.
    pub energy_share: [f64; 4],
}

/// DOF groups: wheelsets (lateral and yaw), body lateral, body yaw, track layers.
const GROUPS: [&[usize]; 4] = [&[0, 1, 2, 3], &[4], &[5], &[6, 7]];

/// Names a mode by its energy: the track moving with the wheelset is the wheelset-on-track
/// mode (the creep forces lock the two at these frequencies); otherwise the larger of the
/// wheelset (kinematic) and body shares.
fn name(share: &[f64; 4]) -> &'static str {
    if share[3] > 0.1 {
        "wheelset on track (lateral)"
    } else if share[0] > share[1].max(share[2]) {
        "kinematic (wheelset lateral/yaw)"
    } else if share[1] > share[2] {
        "body lateral (kinematic, lower sway)"
    } else {
        "body yaw (kinematic)"
    }
}

/// The oscillatory modes (Im λ > 0) in order of frequency.
pub fn lateral_modes(pass: &LateralPass) -> Vec<LateralMode> {
    let matrix = pass.state_matrix();
    let inertias = pass.dof_inertias();
    let mut modes: Vec<LateralMode> = matrix
        .complex_eigenvalues()
        .iter()
        .filter(|lambda| lambda.im > 1e-6)
        .map(|&lambda| {
            let vector = eigenvector(&matrix, lambda);
            let energy: Vec<f64> = (0..inertias.len())
                .map(|k| inertias[k] * vector[k + inertias.len()].norm_sqr())
                .collect();
            let total: f64 = energy.iter().sum::<f64>().max(1e-300);
            let mut share = [0.0; 4];
            for (slot, dofs) in share.iter_mut().zip(GROUPS) {
                *slot = dofs.iter().map(|&k| energy[k]).sum::<f64>() / total;
            }
            LateralMode {
                name: name(&share).to_string(),
                frequency_hz: lambda.im / (2.0 * std::f64::consts::PI),
                damping_ratio: -lambda.re / lambda.norm(),
                energy_share: share,
            }
        })
        .collect();
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    modes
}

/// Eigenvector of `matrix` for eigenvalue `lambda` by two steps of inverse iteration.
fn eigenvector(matrix: &DMatrix<f64>, lambda: Complex<f64>) -> DVector<Complex<f64>> {
    let n = matrix.nrows();
    let shift = lambda * Complex::new(1.0 + 1e-9, 1e-9);
    let shifted = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(matrix[(i, j)], 0.0)
            - if i == j {
                shift
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let lu = shifted.lu();
    let mut vector = DVector::from_fn(n, |i, _| Complex::new(1.0 + i as f64 * 0.1, 0.3));
    for _ in 0..3 {
        match lu.solve(&vector) {
            Some(next) => {
                let norm = next.norm();
                vector = next / Complex::new(norm.max(1e-300), 0.0);
            }
            None => break,
        }
    }
    vector
}
