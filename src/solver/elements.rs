//! Element laws of Hunt's component element method (Hunt 1986 §3.3, Figs 3.3-3.4;
//! docs/vehicle-models.md §3, §7). Each law keeps its own history between steps, so hysteresis and
//! damper memory survive from one step to the next; nothing here allocates.

/// Unilateral Hertz contact: P = (δ/G)^1.5 for δ > 0, else 0 (loss of contact is real).
#[inline]
pub fn hertz_force_n(compression_m: f64, hertz_coefficient: f64) -> f64 {
    if compression_m > 0.0 {
        let ratio = compression_m / hertz_coefficient;
        ratio * ratio.sqrt()
    } else {
        0.0
    }
}

/// Tangent stiffness dP/dδ of the Hertz law (N/m); zero out of contact.
#[inline]
pub fn hertz_tangent_n_per_m(compression_m: f64, hertz_coefficient: f64) -> f64 {
    if compression_m > 0.0 {
        1.5 * (compression_m / hertz_coefficient).sqrt() / hertz_coefficient
    } else {
        0.0
    }
}

/// Static approach δ0 = G W^(2/3) under load W.
pub fn hertz_approach_m(load_n: f64, hertz_coefficient: f64) -> f64 {
    hertz_coefficient * load_n.max(0.0).powf(2.0 / 3.0)
}

/// Viscous damper c in series with a stiffness k (Hunt Fig 3.4), with the velocity from the
/// three-point backward difference (Hunt eq 3.5). The damper deflection is y = X - P/k and
/// P_T = c [3X_T - 4(X_{T-1} - P_{T-1}/k) + (X_{T-2} - P_{T-2}/k)] / (2Δt + 3c/k), exact for that
/// rule; k = infinity gives the plain damper P = c (3X_T - 4X_{T-1} + X_{T-2}) / (2Δt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViscousState {
    damping: f64,
    compliance: f64,
    previous_x: [f64; 2],
    previous_force: [f64; 2],
}

impl ViscousState {
    /// A damper at rest at deflection `x_m` carrying no force.
    pub fn at_rest(damping_n_s_per_m: f64, series_stiffness_n_per_m: f64, x_m: f64) -> Self {
        ViscousState {
            damping: damping_n_s_per_m,
            compliance: 1.0 / series_stiffness_n_per_m,
            previous_x: [x_m; 2],
            previous_force: [0.0; 2],
        }
    }

    /// Changes the damping coefficient (N s/m), the history kept: a wheel's lumped track
    /// damper when the wheel passes onto another track (`solver::TrackLayout`).
    #[inline]
    pub fn set_damping(&mut self, damping_n_s_per_m: f64) {
        self.damping = damping_n_s_per_m;
    }

    /// Force at deflection `x_m` (N); advances the history.
    #[inline]
    pub fn force(&mut self, x_m: f64, dt_s: f64) -> f64 {
        let [x1, x2] = self.previous_x;
        let [p1, p2] = self.previous_force;
        let c = self.damping;
        let e = self.compliance;
        let force =
            c * (3.0 * x_m - 4.0 * (x1 - p1 * e) + (x2 - p2 * e)) / (2.0 * dt_s + 3.0 * c * e);
        self.previous_x = [x_m, x1];
        self.previous_force = [force, p1];
        force
    }

    /// [`ViscousState::force`] after uneven steps: `last_s` = t_T - t_{T-1}, `before_s` =
    /// t_{T-1} - t_{T-2}. The velocity is the three-point backward difference on that grid,
    /// ẏ_T = a0 y_T + a1 y_{T-1} + a2 y_{T-2} with a0 = (2h1 + h2)/(h1(h1 + h2)),
    /// a1 = -(h1 + h2)/(h1 h2), a2 = h1/(h2(h1 + h2)) (h1 = `last_s`, h2 = `before_s`), so
    /// P_T = c [a0 X_T + a1 (X_{T-1} - P_{T-1}/k) + a2 (X_{T-2} - P_{T-2}/k)] / (1 + c a0/k).
    /// Equal steps take [`ViscousState::force`] itself (the same bits).
    #[inline]
    pub fn force_uneven(&mut self, x_m: f64, last_s: f64, before_s: f64) -> f64 {
        if last_s == before_s {
            return self.force(x_m, last_s);
        }
        let [x1, x2] = self.previous_x;
        let [p1, p2] = self.previous_force;
        let (h1, h2) = (last_s, before_s);
        let a0 = (2.0 * h1 + h2) / (h1 * (h1 + h2));
        let a1 = -(h1 + h2) / (h1 * h2);
        let a2 = h1 / (h2 * (h1 + h2));
        let c = self.damping;
        let e = self.compliance;
        let force = c * (a0 * x_m + a1 * (x1 - p1 * e) + a2 * (x2 - p2 * e)) / (1.0 + c * a0 * e);
        self.previous_x = [x_m, x1];
        self.previous_force = [force, p1];
        force
    }
}

/// Elastic-plastic friction damper (Hunt Fig 3.3): a Coulomb slider of limit F in series with a
/// stiff spring k_f. Trial P* = k_f (x - d); beyond ±F the slider moves, d = x ∓ F/k_f, so
/// unloading follows a line parallel to the elastic branch and hysteresis loops form (reading of
/// the garbled update as d = x_T - F/k_f, [M]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionState {
    limit_n: f64,
    stiffness: f64,
    /// Slider offset d (m).
    pub offset_m: f64,
}

impl FrictionState {
    /// A damper carrying no force at deflection `x_m`.
    pub fn at_rest(limit_n: f64, series_stiffness_n_per_m: f64, x_m: f64) -> Self {
        FrictionState {
            limit_n,
            stiffness: series_stiffness_n_per_m,
            offset_m: x_m,
        }
    }

    /// Force at deflection `x_m` (N); moves the slider when the limit is exceeded.
    #[inline]
    pub fn force(&mut self, x_m: f64) -> f64 {
        let trial = self.stiffness * (x_m - self.offset_m);
        if trial > self.limit_n {
            self.offset_m = x_m - self.limit_n / self.stiffness;
            self.limit_n
        } else if trial < -self.limit_n {
            self.offset_m = x_m + self.limit_n / self.stiffness;
            -self.limit_n
        } else {
            trial
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn hertz_preload_matches_the_closed_form() {
        let g = 2.95e-8;
        let load = 122_625.0;
        let approach = hertz_approach_m(load, g);
        assert!((hertz_force_n(approach, g) / load - 1.0).abs() < 1e-12);
        // Tangent at 98.1 kN is Hunt's 2.35e9 N/m (derived: 1.5 P^(1/3)/G).
        let k = hertz_tangent_n_per_m(hertz_approach_m(98_100.0, g), g);
        assert!((k - 1.5 * 98_100f64.cbrt() / g).abs() < 1e-3 * k);
        assert!((k / 2.35e9 - 1.0).abs() < 0.01, "{k}");
        assert_eq!(hertz_force_n(-1e-6, g), 0.0);
        // Finite-difference check of the tangent.
        let h = 1e-9;
        let fd = (hertz_force_n(approach + h, g) - hertz_force_n(approach - h, g)) / (2.0 * h);
        assert!((fd / hertz_tangent_n_per_m(approach, g) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn friction_loop_dissipates_four_f_times_amplitude_less_elastic_part() {
        let (limit, k) = (8750.0, 5e7);
        let amplitude = 1e-3; // > F/k = 0.175 mm
        let mut element = FrictionState::at_rest(limit, k, 0.0);
        let steps = 20_000;
        let mut energy = 0.0;
        let mut previous_x = 0.0;
        let mut previous_force = 0.0;
        // Two cycles: the first establishes the loop, the second is measured.
        for step in 1..=2 * steps {
            let x = amplitude * (2.0 * PI * step as f64 / steps as f64).sin();
            let force = element.force(x);
            if step > steps {
                energy += 0.5 * (force + previous_force) * (x - previous_x);
            }
            previous_x = x;
            previous_force = force;
        }
        let expected = 4.0 * limit * (amplitude - limit / k);
        assert!(
            (energy / expected - 1.0).abs() < 2e-3,
            "{energy} vs {expected}"
        );
        // Below the limit the element is elastic: no dissipation, no permanent offset.
        let mut elastic = FrictionState::at_rest(limit, k, 0.0);
        let small = 0.5 * limit / k;
        for step in 0..1000 {
            elastic.force(small * (2.0 * PI * step as f64 / 1000.0).sin());
        }
        assert!(elastic.offset_m.abs() < 1e-15);
    }

    #[test]
    fn friction_leaves_a_new_zero_after_an_excursion() {
        let (limit, k) = (1000.0, 1e6);
        let mut element = FrictionState::at_rest(limit, k, 0.0);
        assert_eq!(element.force(0.005), limit);
        // Unloading parallel to the elastic branch: at x = 5 mm - F/k the force is zero.
        let zero = 0.005 - limit / k;
        assert!(element.force(zero).abs() < 1e-9);
        assert!((element.force(zero - 0.0005) + 500.0).abs() < 1e-6);
    }

    #[test]
    fn the_uneven_damper_is_exact_for_a_quadratic_deflection_and_equals_the_even_one() {
        // The three-point rule is exact for quadratics: on a plain damper P = c ẋ exactly.
        let c = 2e5;
        let x = |t: f64| 1e-3 + 0.02 * t + 3.0 * t * t;
        let times = [0.0, 1e-4, 2.5e-4, 7.5e-4, 8.0e-4];
        let mut damper = ViscousState::at_rest(c, f64::INFINITY, x(times[0]));
        damper.force_uneven(x(times[1]), times[1] - times[0], times[1] - times[0]);
        // The history now holds the two last deflections; from here every step is uneven.
        for k in 2..times.len() {
            let (h1, h2) = (times[k] - times[k - 1], times[k - 1] - times[k - 2]);
            let force = damper.force_uneven(x(times[k]), h1, h2);
            let exact = c * (0.02 + 6.0 * times[k]);
            assert!((force / exact - 1.0).abs() < 1e-9, "{force} vs {exact}");
        }
        // Equal steps: the same bits as the even rule, with a series spring.
        let (mut a, mut b) = (
            ViscousState::at_rest(c, 1e7, 0.0),
            ViscousState::at_rest(c, 1e7, 0.0),
        );
        for step in 1..20 {
            let x = 1e-4 * (step as f64).sin();
            assert_eq!(a.force(x, 5e-5), b.force_uneven(x, 5e-5, 5e-5));
        }
    }

    #[test]
    fn series_damper_relaxes_with_time_constant_c_over_k() {
        // Step deflection held: a Maxwell element relaxes as P = k X exp(-t k/c).
        let (c, k, dt) = (1e5, 1e7, 1e-5);
        let mut damper = ViscousState::at_rest(c, k, 0.0);
        let x = 1e-3;
        let mut force = 0.0;
        let steps = 1000; // t = 10 ms = c/k
        for _ in 0..steps {
            force = damper.force(x, dt);
        }
        let expected = k * x * (-1.0f64).exp();
        assert!(
            (force / expected - 1.0).abs() < 0.02,
            "{force} vs {expected}"
        );
        // A rigid connection gives the plain damper on a ramp: P = c v.
        let mut plain = ViscousState::at_rest(c, f64::INFINITY, 0.0);
        let speed = 0.01;
        let mut force = 0.0;
        for step in 1..10 {
            force = plain.force(speed * dt * step as f64, dt);
        }
        assert!((force / (c * speed) - 1.0).abs() < 1e-9);
    }
}
