//! The exact two-step propagator of one wheel's linearised wheel-Hertz-track subsystem, the
//! lumped fast integrator's step inside the event windows (`docs/numerics.md` §11 item 5).
//!
//! The subsystem is the wheel DOF z (unsprung mass m_w) on its lumped track mass y (M_t, K_t)
//! through the Hertz spring linearised at the current compression (tangent k_H). With
//! p = M^{1/2} q (q = (z, y)) its stiffness is K̃ = M^{-1/2} K M^{-1/2},
//! K = [[k_H, -k_H], [-k_H, k_H + K_t]], with eigenpairs (ω_i², e_i). Each modal coordinate
//! u_i = e_iᵀ p under a force f_i held over the steps h' (last) and h (next) obeys exactly
//! u(T + τ) = u_T + sin(ωτ)/ω u̇_T + (1 - cos ωτ)/ω² Q_i, Q_i = f_i - ω² u_T the whole force at T,
//! and eliminating u̇_T between τ = h and τ = -h' gives the two-step recurrence
//! u_{T+1} = u_T + r (u_T - u_{T-1}) + β Q_i, r = sin ωh / sin ωh',
//! β = [2 sin²(ωh/2) + r 2 sin²(ωh'/2)]/ω²,
//! which is the central difference (r = h/h', β = h(h + h')/2) with the frequency put right:
//! on equal steps r = 1, β = h² sinc²(ωh/2) (Gautschi 1961; Hairer, Lubich & Wanner, Geometric
//! Numerical Integration, 2006, §XIII.2). It is exact for the linear undamped subsystem under
//! forces held over the step, whatever ωh < π. Everything else on the two masses - the Hertz
//! law's departure from its tangent, the track damper, the suspension, gravity, the
//! track-following forcing - enters Q_i explicitly, as in Hughes & Liu's (1978) partition; a
//! kink, an impulse J on the wheel, is applied as the velocity jump it is (sin(ωh)/ω J_i), not as
//! a force held over the step (which would give tan(ωh/2)/(ωh/2) times the response).
//! Dense output: between T and T+1 the same modal solution gives the compression at
//! [`SAMPLES_PER_FINE_STEP`] instants per fine step, whose extremes are the step's peak and least
//! wheel force.

use super::StepSizes;

/// Masses and track constants of one wheel's wheel-Hertz-track subsystem.
#[derive(Debug, Clone, Copy)]
pub(super) struct ContactSubsystem {
    pub wheel_mass_kg: f64,
    pub track_mass_kg: f64,
    pub track_stiffness_n_per_m: f64,
    pub track_damping_n_s_per_m: f64,
}

/// One wheel's instants T and T-1 for the exact step: wheel and track displacements, the Hertz
/// tangent at T, and the part of the wheel's force at T that is a kink's impulse spread over
/// (h + h')/2 (N).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ExactTerms {
    pub z_m: f64,
    pub y_m: f64,
    pub z_previous_m: f64,
    pub y_previous_m: f64,
    pub hertz_tangent_n_per_m: f64,
    pub kink_force_n: f64,
}

/// The result of an exact step: the displacements and the track mass's velocity at T+1, and
/// the largest and smallest compression z - y at the instants of the dense output strictly
/// inside the step.
#[derive(Debug, Clone, Copy)]
pub(super) struct ExactStep {
    pub z_m: f64,
    pub y_m: f64,
    pub track_velocity_m_s: f64,
    pub largest_compression_m: f64,
    pub least_compression_m: f64,
}

/// Largest ωh or ωh' of a mode the exact step takes (rad): r = sin ωh / sin ωh' is singular at
/// π. Beyond it [`exact_contact_step`] returns `None` and the caller takes another scheme.
pub(super) const LARGEST_PHASE_RAD: f64 = 2.8;

/// The exact step of one wheel (module documentation) from the explicit central-difference
/// results `z_explicit`, `y_explicit` (every force at T, which gives Q = M (q_e - q_T -
/// (h/h')(q_T - q_{T-1}))/c, c = h(h + h')/2), on steps that are whole numbers of the fine step
/// `fine_s`, with the contact law `contact_n` (force of a compression, whose tangent at T is
/// the terms'). `None` when the tangent is zero or a mode turns beyond
/// [`LARGEST_PHASE_RAD`] in a step.
pub(super) fn exact_contact_step(
    system: ContactSubsystem,
    terms: &ExactTerms,
    z_explicit: f64,
    y_explicit: f64,
    steps: StepSizes,
    fine_s: f64,
    contact_n: impl Fn(f64) -> f64,
) -> Option<ExactStep> {
    let (h, last) = (steps.next_s, steps.last_s);
    let k = terms.hertz_tangent_n_per_m;
    if !(k > 0.0) {
        return None;
    }
    let (m, mt) = (system.wheel_mass_kg, system.track_mass_kg);
    let (sm, st) = (m.sqrt(), mt.sqrt());
    // K̃ = [[a, b], [b, d]] and its eigenpairs (the low mode from the determinant: no
    // cancellation).
    let (a, d, b) = (
        k / m,
        (k + system.track_stiffness_n_per_m) / mt,
        -k / (sm * st),
    );
    let radius = (0.5 * (a - d)).hypot(b);
    let high = 0.5 * (a + d) + radius;
    let low = (a * d - b * b) / high;
    let norm = b.hypot(high - a);
    let e_high = [b / norm, (high - a) / norm];
    let e_low = [-e_high[1], e_high[0]];
    // Scaled increments: the last step's, the explicit one's without the kink, the impulse.
    let rho = h / last;
    let span = 0.5 * h * (h + last);
    let (dz, dy) = (
        terms.z_m - terms.z_previous_m,
        terms.y_m - terms.y_previous_m,
    );
    let last_p = [sm * dz, st * dy];
    let kink_p = terms.kink_force_n / sm;
    let held_p = [
        sm * (z_explicit - terms.z_m - rho * dz) - span * kink_p,
        st * (y_explicit - terms.y_m - rho * dy),
    ];
    let impulse_p = kink_p * 0.5 * (h + last);
    // The instants of the dense output: SAMPLES_PER_FINE_STEP per fine step.
    let sample_s = fine_s / SAMPLES_PER_FINE_STEP as f64;
    let (next_k, last_k) = (
        (h / sample_s).round() as usize,
        (last / sample_s).round() as usize,
    );
    let inside = next_k.saturating_sub(1).min(STEPS_INSIDE);
    let mut modes = [Mode::default(); 2];
    for (mode, (lambda, e)) in modes.iter_mut().zip([(low, e_low), (high, e_high)]) {
        let omega = lambda.sqrt();
        if omega * h.max(last) > LARGEST_PHASE_RAD || next_k == 0 || last_k == 0 {
            return None;
        }
        *mode = Mode::new(lambda, e, [sm, st], omega * sample_s, (next_k, last_k));
        let u_last = e[0] * last_p[0] + e[1] * last_p[1];
        mode.force = (e[0] * held_p[0] + e[1] * held_p[1]) / span;
        mode.r = mode.s_next / mode.s_last;
        let beta = (mode.v_next + mode.r * mode.v_last) / lambda;
        mode.increment =
            mode.r * u_last + beta * mode.force + mode.s_next / omega * e[0] * impulse_p;
    }
    // The Hertz law's departure from its tangent at T, R = P(δ) - P_T - k_H (δ - δ_T), zero
    // with its rate at T, as R_± (τ/h_±)² on either side (R_+ from the predicted δ_{T+1}):
    // the forced response of each mode to it, added once (a predictor-corrector).
    let compression = terms.z_m - terms.y_m;
    let at_t = contact_n(compression);
    let residual = |delta: f64| contact_n(delta) - at_t - k * (delta - compression);
    let predicted =
        compression + modes[0].weight * modes[0].increment + modes[1].weight * modes[1].increment;
    let ahead = residual(predicted);
    let behind = residual(terms.z_previous_m - terms.y_previous_m);
    for mode in &mut modes {
        mode.residual = -mode.weight * ahead;
        let back = -mode.weight * behind;
        mode.increment += quadratic_response(mode.a_next, mode.lambda) * mode.residual
            + mode.r * quadratic_response(mode.a_last, mode.lambda) * back;
    }
    let (mut largest, mut least) = (f64::NEG_INFINITY, f64::INFINITY);
    for j in 0..inside {
        let value = compression + modes[0].inside(j) + modes[1].inside(j);
        largest = largest.max(value);
        least = least.min(value);
    }
    let step = |i: usize| modes[0].e[i] * modes[0].increment + modes[1].e[i] * modes[1].increment;
    Some(ExactStep {
        z_m: terms.z_m + step(0) / sm,
        y_m: terms.y_m + step(1) / st,
        track_velocity_m_s: (modes[0].e[1] * modes[0].rate() + modes[1].e[1] * modes[1].rate())
            / st,
        largest_compression_m: largest,
        least_compression_m: least,
    })
}

/// One mode of the subsystem over a step: its eigenpair, its turn per dense instant's sines and
/// versines (1 - cos) at the instants inside the step and at its ends, and its terms.
#[derive(Debug, Clone, Copy, Default)]
struct Mode {
    lambda: f64,
    omega: f64,
    e: [f64; 2],
    /// Compression per unit of this modal coordinate, e_0/√m_w - e_1/√M_t.
    weight: f64,
    a_next: f64,
    a_last: f64,
    s_next: f64,
    v_next: f64,
    s_last: f64,
    v_last: f64,
    sines: [f64; STEPS_INSIDE],
    versines: [f64; STEPS_INSIDE],
    turn: f64,
    /// Held modal force Q, r, the increment u_{T+1} - u_T, the forward residual R_+.
    force: f64,
    r: f64,
    increment: f64,
    residual: f64,
}

impl Mode {
    /// Mode `lambda`, `e` in the coordinates scaled by `scale` = (√m_w, √M_t), turning by
    /// `turn` per instant of the dense output, over steps of (next, last) such instants.
    fn new(lambda: f64, e: [f64; 2], scale: [f64; 2], turn: f64, steps: (usize, usize)) -> Mode {
        let (next_k, last_k) = steps;
        let mut mode = Mode {
            lambda,
            omega: lambda.sqrt(),
            e,
            weight: e[0] / scale[0] - e[1] / scale[1],
            a_next: turn * next_k as f64,
            a_last: turn * last_k as f64,
            turn,
            ..Mode::default()
        };
        let (s1, c1) = turn.sin_cos();
        let v1 = s1 * s1 / (1.0 + c1);
        // sin and 1 - cos of ω j Δt for j = 1..=max(next, last) by the angle sums (the
        // instants are whole numbers of fine steps), 1 - cos without cancellation.
        let (mut s, mut versine) = (0.0_f64, 0.0_f64);
        for j in 1..=next_k.max(last_k) {
            let c = 1.0 - versine;
            (s, versine) = (s * c1 + c * s1, versine + v1 - versine * v1 + s * s1);
            if j < next_k && j <= STEPS_INSIDE {
                mode.sines[j - 1] = s;
                mode.versines[j - 1] = versine;
            }
            if j == next_k {
                (mode.s_next, mode.v_next) = (s, versine);
            }
            if j == last_k {
                (mode.s_last, mode.v_last) = (s, versine);
            }
        }
        mode
    }

    /// The part of the increment that is the free motion from T+, sin(ωh) u̇_T+/ω: the
    /// increment less the held force's and the residual's forced responses at h.
    fn free(&self) -> f64 {
        self.increment
            - self.v_next / self.lambda * self.force
            - quadratic_response(self.a_next, self.lambda) * self.residual
    }

    /// The compression this mode adds at the j+1-th fine instant inside the step:
    /// u(τ) - u_T = (sin ωτ/sin ωh) free + (1 - cos ωτ) Q/ω² + R_+ J(τ).
    fn inside(&self, j: usize) -> f64 {
        let x = self.turn * (j + 1) as f64;
        let scale = (x / self.a_next) * (x / self.a_next);
        self.weight
            * (self.sines[j] / self.s_next * self.free()
                + self.versines[j] / self.lambda * self.force
                + scale * quadratic_response(x, self.lambda) * self.residual)
    }

    /// u̇ at T+1: ω cos ωh free/sin ωh + sin ωh Q/ω + R_+ J'(h),
    /// J'(h) = 2 (ωh - sin ωh)/(ω³ h²) per unit R_+.
    fn rate(&self) -> f64 {
        let (a, w) = (self.a_next, self.omega);
        w * (1.0 - self.v_next) * self.free() / self.s_next
            + self.s_next * self.force / w
            + 2.0 * (a - self.s_next) * w / (a * a * self.lambda) * self.residual
    }
}

/// The response at τ of a mode ω² = `lambda` at rest to a force rising as (s/τ)² from zero
/// over (0, τ), `turn` = ωτ: (x² - 2(1 - cos x))/(x² ω²), x⁴/12 - x⁶/360 + ... over x² ω²
/// (the series below 0.1 rad, where the difference cancels).
fn quadratic_response(turn: f64, lambda: f64) -> f64 {
    let x2 = turn * turn;
    let numerator = if turn < 0.1 {
        x2 * x2 / 12.0 * (1.0 - x2 / 30.0)
    } else {
        let half = (0.5 * turn).sin();
        x2 - 4.0 * half * half
    };
    numerator / (x2 * lambda)
}

/// Instants of the dense output per fine step: the peak of the contact force between them is
/// missed by up to 1 - cos(π/n) of the ringing for n instants per period, 1.2 % at the fine
/// step's 20 per period of the contact mode, 0.3 % at twice that.
pub(super) const SAMPLES_PER_FINE_STEP: usize = 2;

/// Most instants inside one exact step whose compression is reported (the step's longest
/// ratio times [`SAMPLES_PER_FINE_STEP`] is smaller).
const STEPS_INSIDE: usize = 31;

#[cfg(test)]
mod tests {
    use super::*;

    const SYSTEM: ContactSubsystem = ContactSubsystem {
        wheel_mass_kg: 1200.0,
        track_mass_kg: 250.0,
        track_stiffness_n_per_m: 1e8,
        track_damping_n_s_per_m: 0.0,
    };
    const CONTACT_N_PER_M: f64 = 2.5e9;

    /// A linear contact spring (no residual: the subsystem is linear).
    fn linear(compression_m: f64) -> f64 {
        CONTACT_N_PER_M * compression_m
    }

    /// Exact solution of the undamped linear subsystem from (z, y) = (z0, 0) at rest, by its
    /// 2 x 2 modes, at time t, plus a velocity jump `jump` of the wheel at `t_jump`: z, y and
    /// the track's velocity.
    fn exact_with_rate(t: f64, z0: f64, jump: f64, t_jump: f64) -> (f64, f64, f64) {
        let (m, mt, k, kt) = (
            SYSTEM.wheel_mass_kg,
            SYSTEM.track_mass_kg,
            CONTACT_N_PER_M,
            SYSTEM.track_stiffness_n_per_m,
        );
        let (sm, st) = (m.sqrt(), mt.sqrt());
        let (a, d, b) = (k / m, (k + kt) / mt, -k / (sm * st));
        let mut p = [0.0; 2];
        let mut rate = 0.0;
        let disc = ((a - d) * (a - d) + 4.0 * b * b).sqrt();
        for lambda in [0.5 * (a + d - disc), 0.5 * (a + d + disc)] {
            let norm = b.hypot(lambda - a);
            let e = [b / norm, (lambda - a) / norm];
            let w = lambda.sqrt();
            let u0 = e[0] * sm * z0;
            let mut u = u0 * (w * t).cos();
            let mut du = -u0 * w * (w * t).sin();
            if t > t_jump {
                u += e[0] * sm * jump * (w * (t - t_jump)).sin() / w;
                du += e[0] * sm * jump * (w * (t - t_jump)).cos();
            }
            p[0] += e[0] * u;
            p[1] += e[1] * u;
            rate += e[1] * du / st;
        }
        (p[0] / sm, p[1] / st, rate)
    }

    fn exact(t: f64, z0: f64, jump: f64, t_jump: f64) -> (f64, f64) {
        let (z, y, _) = exact_with_rate(t, z0, jump, t_jump);
        (z, y)
    }

    /// Runs the explicit central difference plus the exact correction over `ratios` (fine
    /// steps per step) from (z0, 0) at rest; a jump of the wheel's velocity is put in as a
    /// kink force at the first instant at or after `t_jump`. Returns the instants and states.
    fn run(ratios: &[usize], fine: f64, z0: f64, jump: f64, t_jump: f64) -> Vec<(f64, f64, f64)> {
        let (m, mt, k, kt) = (
            SYSTEM.wheel_mass_kg,
            SYSTEM.track_mass_kg,
            CONTACT_N_PER_M,
            SYSTEM.track_stiffness_n_per_m,
        );
        let (mut z, mut y, mut zp, mut yp) = (z0, 0.0, z0, 0.0);
        let mut sizes = StepSizes::uniform(ratios[0] as f64 * fine);
        let mut t = 0.0;
        let mut out = vec![(t, z, y)];
        let mut kicked = false;
        for &ratio in ratios {
            let here = StepSizes {
                next_s: ratio as f64 * fine,
                ..sizes
            };
            let p = k * (z - y);
            let kink = if !kicked && t >= t_jump - 1e-12 {
                kicked = true;
                m * jump / (0.5 * (here.next_s + here.last_s))
            } else {
                0.0
            };
            let ze = here.central_difference(z, zp, -p + kink, m);
            let ye = here.central_difference(y, yp, p - kt * y, mt);
            let terms = ExactTerms {
                z_m: z,
                y_m: y,
                z_previous_m: zp,
                y_previous_m: yp,
                hertz_tangent_n_per_m: k,
                kink_force_n: kink,
            };
            let step = exact_contact_step(SYSTEM, &terms, ze, ye, here, fine, linear).unwrap();
            (zp, yp, z, y) = (z, y, step.z_m, step.y_m);
            t += here.next_s;
            out.push((t, z, y));
            sizes = here.then(here.next_s);
        }
        out
    }

    #[test]
    fn the_exact_step_follows_the_free_vibration_of_the_linear_subsystem_on_uneven_steps() {
        // The contact mode (about 540 Hz) turns by about 1.2 rad in 4 fine steps of 85 µs;
        // steps of 1 to 6 fine steps, most uneven. Start from two instants of the exact
        // solution, which is even about t = 0 (at rest there): z_{-1} = z(h).
        let fine = 8.5e-5;
        let z0 = 1e-5;
        let pattern = [4, 4, 4, 2, 5, 5, 3, 1, 1, 6, 6, 6, 6, 2, 4, 4];
        let (m, mt, k, kt) = (
            SYSTEM.wheel_mass_kg,
            SYSTEM.track_mass_kg,
            CONTACT_N_PER_M,
            SYSTEM.track_stiffness_n_per_m,
        );
        let first = pattern[0] as f64 * fine;
        let (mut zp, mut yp) = exact(first, z0, 0.0, f64::INFINITY);
        let (mut z, mut y) = (z0, 0.0);
        let mut sizes = StepSizes::uniform(first);
        let mut t = 0.0;
        let mut worst: f64 = 0.0;
        let (mut worst_rate, mut largest_rate) = (0.0_f64, 0.0_f64);
        for &ratio in pattern.iter().cycle().take(300) {
            let here = StepSizes {
                next_s: ratio as f64 * fine,
                ..sizes
            };
            let p = k * (z - y);
            let ze = here.central_difference(z, zp, -p, m);
            let ye = here.central_difference(y, yp, p - kt * y, mt);
            let terms = ExactTerms {
                z_m: z,
                y_m: y,
                z_previous_m: zp,
                y_previous_m: yp,
                hertz_tangent_n_per_m: k,
                kink_force_n: 0.0,
            };
            let step = exact_contact_step(SYSTEM, &terms, ze, ye, here, fine, linear).unwrap();
            // The dense compression at the fine instants inside the step lies within the
            // exact one's range there.
            let (mut high, mut low) = (f64::NEG_INFINITY, f64::INFINITY);
            let samples = SAMPLES_PER_FINE_STEP;
            for j in 1..ratio * samples {
                let (ez, ey) = exact(t + j as f64 * fine / samples as f64, z0, 0.0, f64::INFINITY);
                high = high.max(ez - ey);
                low = low.min(ez - ey);
            }
            if ratio > 1 {
                worst = worst.max((step.largest_compression_m - high).abs());
                worst = worst.max((step.least_compression_m - low).abs());
            }
            (zp, yp, z, y) = (z, y, step.z_m, step.y_m);
            t += here.next_s;
            sizes = here.then(here.next_s);
            let (ez, ey) = exact(t, z0, 0.0, f64::INFINITY);
            worst = worst.max((z - ez).abs()).max((y - ey).abs());
            let (_, _, rate) = exact_with_rate(t, z0, 0.0, f64::INFINITY);
            worst_rate = worst_rate.max((step.track_velocity_m_s - rate).abs());
            largest_rate = largest_rate.max(rate.abs());
        }
        assert!(
            worst_rate < 1e-9 * largest_rate,
            "{worst_rate} {largest_rate}"
        );
        // 300 steps, some 500 contact periods: exact to rounding.
        assert!(worst < 1e-9 * z0, "{worst}");
    }

    #[test]
    fn a_kink_is_a_velocity_jump_under_the_exact_step() {
        // At rest, then the wheel's velocity jumps by 0.05 m/s at an instant of the grid:
        // the exact step gives the exact response, the central difference on the same steps
        // with the jump as a held force does not.
        let fine = 8.5e-5;
        let ratios = vec![4; 60];
        let t_jump = 8.0 * 4.0 * fine;
        let states = run(&ratios, fine, 0.0, 0.05, t_jump);
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for &(t, z, y) in &states {
            let (ez, ey) = exact(t, 0.0, 0.05, t_jump);
            worst = worst.max((z - ez).abs()).max((y - ey).abs());
            largest = largest.max(ez.abs());
        }
        assert!(largest > 1e-6, "{largest}");
        assert!(worst < 1e-9 * largest, "{worst} {largest}");
    }

    #[test]
    fn the_exact_step_declines_a_phase_beyond_its_limit_and_a_lost_contact() {
        let terms = ExactTerms {
            z_m: 1e-5,
            hertz_tangent_n_per_m: CONTACT_N_PER_M,
            ..ExactTerms::default()
        };
        let fine = 8.5e-5;
        let long = StepSizes::uniform(12.0 * fine);
        assert!(exact_contact_step(SYSTEM, &terms, 0.0, 0.0, long, fine, linear).is_none());
        let open = ExactTerms {
            hertz_tangent_n_per_m: 0.0,
            ..terms
        };
        let short = StepSizes::uniform(2.0 * fine);
        assert!(exact_contact_step(SYSTEM, &open, 0.0, 0.0, short, fine, linear).is_none());
        assert!(exact_contact_step(SYSTEM, &terms, 0.0, 0.0, short, fine, linear).is_some());
    }
}
