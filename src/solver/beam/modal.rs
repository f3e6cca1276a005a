//! The rail of the beam window in hinged modes (Xiao 2010 eqs 20-27) and the two-step
//! propagator that advances them exactly (Gautschi 1961; Hochbruck & Lubich 1999).

use std::f64::consts::PI;

use crate::solver::BeamTheory;
use crate::track::Track;

/// Modal rail of the window.
#[derive(Debug, Clone)]
pub(super) struct ModalRail {
    pub(super) length_m: f64,
    pub(super) modes: usize,
    pub(super) theory: BeamTheory,
    /// sqrt(2/(mL)).
    pub(super) amplitude: f64,
    /// a_k (Timoshenko) or ω_k² (Euler), b_k, c_k.
    pub(super) a: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) c: Vec<f64>,
}

impl ModalRail {
    pub(super) fn new(track: &Track, length_m: f64, modes: usize, theory: BeamTheory) -> ModalRail {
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
    pub(super) fn coordinates(&self) -> usize {
        match self.theory {
            BeamTheory::Euler => self.modes,
            BeamTheory::Timoshenko => 2 * self.modes,
        }
    }

    /// Z_k(s) for k = 1..K into `out`.
    pub(super) fn shape(&self, s: f64, out: &mut [f64]) {
        let theta = PI * s / self.length_m;
        for (k, value) in out.iter_mut().enumerate() {
            *value = self.amplitude * ((k + 1) as f64 * theta).sin();
        }
    }
}

/// Rail eigenmodes with ξ = ω Δt up to this value are propagated exactly; stiffer ones (in
/// practice the Timoshenko shear branch) with the trapezoidal map (see [`Propagator`]).
pub(super) const XI_EXACT: f64 = 1.5;

/// Stability bound on ω_e Δt of the mixed scheme: min over the rail eigenmodes of
/// sqrt(2 (1 + cos ξ̃)/ψ) = ξ cot(ξ/2) at the exact-map cut-off ξ = `XI_EXACT` (2 for the
/// trapezoidal map and for the explicit DOFs).
pub(super) fn stability_bound() -> f64 {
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
pub(super) struct Propagator {
    /// 2 cos(Δt Ω): (q,q), (q,w), (w,w).
    pub(super) a11: Vec<f64>,
    pub(super) a12: Vec<f64>,
    pub(super) a22: Vec<f64>,
    /// First column of Δt² ψ(Δt Ω): (q,q), (w,q).
    pub(super) b1: Vec<f64>,
    pub(super) b2: Vec<f64>,
    /// On uneven steps ([`Propagator::uneven`]) the factor of x_{n-1}, (q,q), (q,w), (w,w);
    /// empty on equal steps, where it is the identity.
    pub(super) m11: Vec<f64>,
    pub(super) m12: Vec<f64>,
    pub(super) m22: Vec<f64>,
}

impl Propagator {
    pub(super) fn new(rail: &ModalRail, dt_s: f64) -> Propagator {
        let modes = rail.modes;
        let mut p = Propagator {
            a11: Vec::with_capacity(modes),
            a12: Vec::with_capacity(modes),
            a22: Vec::with_capacity(modes),
            b1: Vec::with_capacity(modes),
            b2: Vec::with_capacity(modes),
            ..Propagator::default()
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

impl Propagator {
    /// The propagator of a step of `next_s` after one of `last_s` (the fast path's variable
    /// step): per eigenmode each step is the exact step of the oscillator of its mapped
    /// frequency ω̃ = ξ̃/h (ξ̃ as in [`Propagator::new`] at that step) for a force constant over
    /// the step, x_{n±1} = cos ξ̃ x_n ± sin ξ̃ u_n + G F, G = (1 - cos ξ̃)/ω², with the scaled
    /// velocity u_n = ẋ_n/ω̃ shared by the two steps (the oscillation's amplitude and phase carry
    /// over the change of step). Eliminating u_n:
    ///
    /// x_{n+1} = (c + μ c') x_n - μ x_{n-1} + (G + μ G') F,   μ = sin ξ̃/sin ξ̃',
    ///
    /// primes for the last step. A mode exact-mapped at both steps (ξ̃ = ωh) is propagated
    /// exactly; on equal steps μ = 1 and this is [`Propagator::new`]; statics stay exact (K x = F
    /// is a fixed point for any pair). Sharing ẋ_n itself instead would change the amplitude
    /// of a mode mapped at one step and not the other by ω̃/ω̃' at each change; the product
    /// over the changes of a long welded route then grew without bound (a 600 m pass diverged
    /// at 439 m).
    pub(super) fn uneven(rail: &ModalRail, last_s: f64, next_s: f64) -> Propagator {
        let modes = rail.modes;
        let mut p = Propagator::default();
        for k in 0..modes {
            let (angle, l1, l2) = match rail.theory {
                BeamTheory::Euler => (0.0, rail.a[k], 0.0),
                BeamTheory::Timoshenko => {
                    let (k11, k12, k22) = (rail.a[k], -rail.c[k], rail.b[k]);
                    let theta = 0.5 * (2.0 * k12).atan2(k11 - k22);
                    let (s, c) = theta.sin_cos();
                    (
                        theta,
                        k11 * c * c + 2.0 * k12 * s * c + k22 * s * s,
                        k11 * s * s - 2.0 * k12 * s * c + k22 * c * c,
                    )
                }
            };
            let branch = |lambda: f64| {
                let (c_next, sigma_next, g_next) = one_step(lambda, next_s);
                let (c_last, sigma_last, g_last) = one_step(lambda, last_s);
                let mu = sigma_next / sigma_last;
                (c_next + mu * c_last, mu, g_next + mu * g_last)
            };
            let (a1, m1, g1) = branch(l1);
            if rail.theory == BeamTheory::Euler {
                p.a11.push(a1);
                p.a12.push(0.0);
                p.a22.push(0.0);
                p.m11.push(m1);
                p.m12.push(0.0);
                p.m22.push(0.0);
                p.b1.push(g1);
                p.b2.push(0.0);
                continue;
            }
            let (a2, m2, g2) = branch(l2);
            let (s, c) = angle.sin_cos();
            p.a11.push(a1 * c * c + a2 * s * s);
            p.a12.push((a1 - a2) * s * c);
            p.a22.push(a1 * s * s + a2 * c * c);
            p.m11.push(m1 * c * c + m2 * s * s);
            p.m12.push((m1 - m2) * s * c);
            p.m22.push(m1 * s * s + m2 * c * c);
            p.b1.push(g1 * c * c + g2 * s * s);
            p.b2.push((g1 - g2) * s * c);
        }
        p
    }
}

/// (cos ξ̃, sin ξ̃/ω, (1 - cos ξ̃)/ω²) of one eigenmode ω² = `lambda` over a step `h`, ξ̃ the
/// mapped ξ = ωh of [`mapped`] (the common factor 1/ω of the middle term cancels in μ).
fn one_step(lambda: f64, h: f64) -> (f64, f64, f64) {
    let omega = lambda.max(0.0).sqrt();
    let xi = omega * h;
    if xi == 0.0 {
        return (1.0, h, 0.5 * h * h);
    }
    let mapped = if xi <= XI_EXACT {
        xi
    } else {
        2.0 * (0.5 * xi).atan()
    };
    // 1 - cos ξ̃ as 2 sin²(ξ̃/2): no cancellation for the slow modes.
    let half = (0.5 * mapped).sin();
    (
        mapped.cos(),
        mapped.sin() / omega,
        2.0 * half * half / lambda,
    )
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
