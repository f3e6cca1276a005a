//! Modal analysis of the linearised per-rail vehicle on Hunt's lumped track (docs/vehicle-models.md
//! §4): K = B diag(k) Bᵀ from the suspension elements (friction dampers locked: k + k_f, or
//! sliding: k alone, Hunt §3.3), the Hertz contact linearised at the static wheel load,
//! k_H = 1.5 P^(1/3)/G, and one lumped track mass per wheel (App. I). Undamped frequencies come
//! from the symmetric eigendecomposition of M^(-1/2) K M^(-1/2) (nalgebra); each mode is named
//! after the DOF group holding most of its kinetic energy. Damped modes (for damping ratios)
//! come from the state-space eigenvalues.

use nalgebra::{DMatrix, DVector};

use super::{DofKind, RailModel};
use crate::track::LumpedTrack;

/// Friction-damper state for the linearisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionState {
    /// Friction dampers stuck: their series springs act.
    Locked,
    /// Friction dampers sliding: they carry no stiffness.
    Sliding,
}

/// One natural mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// What moves most (e.g. "body bounce").
    pub name: &'static str,
    /// Undamped natural frequency (Hz).
    pub frequency_hz: f64,
}

/// Hertz tangent stiffness k_H = dP/dδ = 1.5 P^(1/3) / G (docs/vehicle-models.md §7).
pub fn hertz_tangent_n_per_m(load_n: f64, hertz_coefficient: f64) -> f64 {
    1.5 * load_n.max(0.0).cbrt() / hertz_coefficient
}

/// Linear mass, damping and stiffness of vehicle + contact + lumped track (vehicle DOFs first,
/// then one track DOF per wheel).
pub fn linear_system(
    model: &RailModel,
    track: &LumpedTrack,
    friction: FrictionState,
) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n_vehicle = model.len();
    let n = n_vehicle + model.wheels.len();
    let vehicle_k = model.stiffness_matrix(friction == FrictionState::Locked);
    let vehicle_c = model.damping_matrix();
    let mut k = DMatrix::from_fn(n, n, |r, c| {
        if r < n_vehicle && c < n_vehicle {
            vehicle_k[r * n_vehicle + c]
        } else {
            0.0
        }
    });
    let mut c = DMatrix::from_fn(n, n, |r, col| {
        if r < n_vehicle && col < n_vehicle {
            vehicle_c[r * n_vehicle + col]
        } else {
            0.0
        }
    });
    let mut m = DVector::from_fn(n, |i, _| {
        if i < n_vehicle {
            model.dofs[i].inertia
        } else {
            track.mass_kg
        }
    });
    let loads = model.static_wheel_loads_n();
    for (j, wheel) in model.wheels.iter().enumerate() {
        let t = n_vehicle + j;
        let kh = hertz_tangent_n_per_m(loads[j], model.hertz_coefficient_m_per_n_2_3);
        k[(wheel.dof, wheel.dof)] += kh;
        k[(t, t)] += kh + track.stiffness_n_per_m;
        k[(wheel.dof, t)] -= kh;
        k[(t, wheel.dof)] -= kh;
        c[(t, t)] += track.damping_n_s_per_m;
        m[t] = track.mass_kg;
    }
    (m, c, k)
}

/// Undamped natural modes, lowest first.
pub fn natural_modes(model: &RailModel, track: &LumpedTrack, friction: FrictionState) -> Vec<Mode> {
    let (m, _, k) = linear_system(model, track, friction);
    let n = m.len();
    let scale = m.map(|mi| 1.0 / mi.sqrt());
    let a = DMatrix::from_fn(n, n, |r, c| k[(r, c)] * scale[r] * scale[c]);
    let eigen = a.symmetric_eigen();
    let mut modes: Vec<Mode> = (0..n)
        .map(|i| {
            let omega_squared = eigen.eigenvalues[i].max(0.0);
            // Mass-weighted shape: kinetic-energy share per DOF is (M^(1/2) φ)_r² = v_r².
            let vector = eigen.eigenvectors.column(i);
            Mode {
                name: mode_name(model, |r| vector[r] * vector[r]),
                frequency_hz: omega_squared.sqrt() / (2.0 * std::f64::consts::PI),
            }
        })
        .collect();
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    modes
}

/// Names a mode by the DOF group with the largest kinetic-energy share.
fn mode_name(model: &RailModel, energy: impl Fn(usize) -> f64) -> &'static str {
    let mut groups = [0.0; 5];
    let n_vehicle = model.len();
    for r in 0..n_vehicle + model.wheels.len() {
        let group = if r >= n_vehicle {
            4
        } else {
            match model.dofs[r].kind {
                DofKind::BodyBounce => 0,
                DofKind::BodyPitch => 1,
                DofKind::BogieBounce => 2,
                DofKind::BogiePitch => 3,
                DofKind::Wheelset => 4,
            }
        };
        groups[group] += energy(r);
    }
    let best = (0..5)
        .max_by(|&a, &b| groups[a].total_cmp(&groups[b]))
        .unwrap_or(4);
    [
        "body bounce",
        "body pitch",
        "bogie bounce",
        "bogie pitch",
        "wheelset on track",
    ][best]
}

/// Damped modes from the state-space matrix [[0, I], [-M⁻¹K, -M⁻¹C]]: (natural frequency Hz,
/// damping ratio) of each complex pair, lowest frequency first. Overdamped real roots are
/// reported with ratio 1.
pub fn damped_modes(
    model: &RailModel,
    track: &LumpedTrack,
    friction: FrictionState,
) -> Vec<(f64, f64)> {
    let (m, c, k) = linear_system(model, track, friction);
    let n = m.len();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for r in 0..n {
        a[(r, n + r)] = 1.0;
        for col in 0..n {
            a[(n + r, col)] = -k[(r, col)] / m[r];
            a[(n + r, n + col)] = -c[(r, col)] / m[r];
        }
    }
    let mut modes: Vec<(f64, f64)> = a
        .complex_eigenvalues()
        .iter()
        .filter(|lambda| lambda.im >= 0.0)
        .map(|lambda| {
            let magnitude = lambda.norm();
            let ratio = if lambda.im == 0.0 {
                1.0
            } else {
                -lambda.re / magnitude
            };
            (magnitude / (2.0 * std::f64::consts::PI), ratio)
        })
        .collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    modes
}
