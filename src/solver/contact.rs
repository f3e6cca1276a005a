//! Lateral wheel/rail contact: contact geometry of a coned tread with a flange, the Hertz
//! ellipse, Kalker's linear creep coefficients and Shen-Hedrick-Elkins saturation
//! (docs/vehicle-models.md §9).

use std::f64::consts::PI;

use crate::vehicle::lateral::LateralData;

/// Young's modulus and Poisson's ratio of wheel and rail steel.
const STEEL_MODULUS_PA: f64 = 2.1e11;
const STEEL_POISSON: f64 = 0.3;
/// Shear modulus of steel, E/(2(1 + ν)) ≈ 8.1e10 Pa (docs/vehicle-models.md §9: 8e10).
const STEEL_SHEAR_PA: f64 = STEEL_MODULUS_PA / (2.0 * (1.0 + STEEL_POISSON));

/// Kalker's creep and spin coefficients for ν = 0.25 (Kalker 1967, as tabulated in Garg &
/// Dukkipati 1984 and Iwnicki's handbook) against g = a/b for a <= b (first ten rows, g = 0.1 ..
/// 1.0) and g = b/a for b <= a (last nine rows, g = 0.9 .. 0.1): columns C11, C22, C23, C33.
/// a is the semi-axis along the rolling direction. [M: transcribed; at a = b it gives the
/// C11-C33 of docs/vehicle-models.md §9 (4.12, 3.67, 1.47, 1.19).] The Hertz patch uses steel's
/// ν = 0.3; the table's nearest column is ν = 0.25 (a few per cent in the coefficients).
#[allow(clippy::approx_constant)] // 3.14 is Kalker's C22 at a/b = 0.6, not π
const KALKER_A_OVER_B: [[f64; 4]; 10] = [
    [3.31, 2.52, 0.473, 8.28],
    [3.37, 2.63, 0.603, 4.27],
    [3.44, 2.75, 0.715, 2.96],
    [3.53, 2.88, 0.823, 2.32],
    [3.62, 3.01, 0.929, 1.93],
    [3.72, 3.14, 1.03, 1.68],
    [3.81, 3.28, 1.14, 1.50],
    [3.91, 3.41, 1.25, 1.37],
    [4.01, 3.54, 1.36, 1.27],
    [4.12, 3.67, 1.47, 1.19],
];
const KALKER_B_OVER_A: [[f64; 4]; 9] = [
    [4.22, 3.81, 1.59, 1.11],
    [4.36, 3.99, 1.75, 1.04],
    [4.54, 4.21, 1.95, 0.965],
    [4.78, 4.50, 2.23, 0.892],
    [5.10, 4.90, 2.62, 0.819],
    [5.57, 5.48, 3.24, 0.747],
    [6.34, 6.40, 4.32, 0.674],
    [7.78, 8.14, 6.63, 0.601],
    [11.7, 12.8, 14.6, 0.526],
];

/// Kalker's C11, C22, C23, C33 for the semi-axis ratio `a_over_b` (linear interpolation in the
/// table's g; ratios outside 0.1 .. 10 take the end rows).
pub fn kalker_coefficients(a_over_b: f64) -> [f64; 4] {
    let lerp = |rows: &[[f64; 4]], position: f64| {
        let position = position.clamp(0.0, (rows.len() - 1) as f64);
        let low = position.floor() as usize;
        let high = (low + 1).min(rows.len() - 1);
        let t = position - low as f64;
        let mut out = [0.0; 4];
        for (k, value) in out.iter_mut().enumerate() {
            *value = rows[low][k] * (1.0 - t) + rows[high][k] * t;
        }
        out
    };
    if a_over_b <= 1.0 {
        // Row i holds g = 0.1 (i + 1).
        lerp(&KALKER_A_OVER_B, a_over_b * 10.0 - 1.0)
    } else {
        // Row i holds b/a = 0.9 − 0.1 i; b/a = 1 is the last row of the first table.
        let g = 1.0 / a_over_b;
        if g > 0.9 {
            let t = (1.0 - g) / 0.1;
            let (at_one, at_next) = (KALKER_A_OVER_B[9], KALKER_B_OVER_A[0]);
            let mut out = [0.0; 4];
            for k in 0..4 {
                out[k] = at_one[k] * (1.0 - t) + at_next[k] * t;
            }
            return out;
        }
        lerp(&KALKER_B_OVER_A, (0.9 - g) * 10.0)
    }
}

/// Complete elliptic integrals K(e) and E(e) of modulus e by the arithmetic-geometric mean.
fn elliptic_integrals(e: f64) -> (f64, f64) {
    let (mut a, mut b) = (1.0_f64, (1.0 - e * e).sqrt());
    let mut c = e;
    let mut sum = 0.5 * c * c;
    let mut power = 0.5;
    for _ in 0..40 {
        if c.abs() < 1e-16 {
            break;
        }
        let next_a = 0.5 * (a + b);
        let next_b = (a * b).sqrt();
        c = 0.5 * (a - b);
        power *= 2.0;
        sum += power * c * c;
        a = next_a;
        b = next_b;
    }
    let k = PI / (2.0 * a);
    (k, k * (1.0 - sum))
}

/// Shape of a Hertz contact: semi-axes a = a1 N^(1/3) (rolling direction) and
/// b = b1 N^(1/3) (lateral), from the curvature sums A (rolling) and B (lateral) (Johnson,
/// Contact Mechanics §4.2: B/A = ((a/b)² E − K)/(K − E) with e² = 1 − (b/a)² for a >= b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// a1: rolling-direction semi-axis per N^(1/3) (m N^-1/3).
    pub a_per_n_1_3: f64,
    /// b1: lateral semi-axis per N^(1/3) (m N^-1/3).
    pub b_per_n_1_3: f64,
}

impl Ellipse {
    /// The ellipse for curvature sums A (rolling) and B (lateral) (1/m).
    pub fn new(curvature_rolling_per_m: f64, curvature_lateral_per_m: f64) -> Ellipse {
        let (small, large) = if curvature_rolling_per_m <= curvature_lateral_per_m {
            (curvature_rolling_per_m, curvature_lateral_per_m)
        } else {
            (curvature_lateral_per_m, curvature_rolling_per_m)
        };
        // The long semi-axis lies along the smaller curvature sum.
        let ratio = large / small;
        let shape = |e: f64| {
            let (k, el) = elliptic_integrals(e);
            (el / (1.0 - e * e) - k) / (k - el)
        };
        let (mut low, mut high) = (1e-6, 1.0 - 1e-12);
        for _ in 0..200 {
            let mid = 0.5 * (low + high);
            if shape(mid) < ratio {
                low = mid;
            } else {
                high = mid;
            }
        }
        let e = 0.5 * (low + high);
        let (k, el) = elliptic_integrals(e);
        let reduced = STEEL_MODULUS_PA / (2.0 * (1.0 - STEEL_POISSON * STEEL_POISSON));
        let long = (3.0 * (k - el) / (2.0 * PI * small * reduced * e * e)).cbrt();
        let short = long * (1.0 - e * e).sqrt();
        if curvature_rolling_per_m <= curvature_lateral_per_m {
            Ellipse {
                a_per_n_1_3: long,
                b_per_n_1_3: short,
            }
        } else {
            Ellipse {
                a_per_n_1_3: short,
                b_per_n_1_3: long,
            }
        }
    }
}

/// Kalker's linear coefficients per unit N^(2/3): f11, f22 and f23, f33 scale as
/// G ab C11, G ab C22, G (ab)^1.5 C23, G (ab)² C33 with ab ∝ N^(2/3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Creep {
    ellipse: Ellipse,
    coefficients: [f64; 4],
    factor: f64,
    friction: f64,
}

/// Creep forces on a wheel in the track plane: longitudinal (forward positive), lateral (left
/// positive) and the spin moment about the contact normal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CreepForce {
    /// Longitudinal creep force (N, forward positive).
    pub longitudinal_n: f64,
    /// Lateral creep force (N, left positive).
    pub lateral_n: f64,
    /// Spin moment about the contact normal (N m).
    pub spin_moment_n_m: f64,
    /// Tangential force over μN after saturation (1 = full sliding).
    pub utilisation: f64,
}

impl Creep {
    /// For a coned wheel of radius r_0 (transversely straight) on a rail of crown radius R.
    pub fn new(data: &LateralData) -> Creep {
        let ellipse = Ellipse::new(0.5 / data.wheel_radius_m, 0.5 / data.rail_crown_radius_m);
        Creep {
            ellipse,
            coefficients: kalker_coefficients(ellipse.a_per_n_1_3 / ellipse.b_per_n_1_3),
            factor: data.creep_factor,
            friction: data.friction_coefficient,
        }
    }

    /// (f11, f22, f23, f33) at normal load `normal_n` (N, N, N m, N m²).
    pub fn coefficients(&self, normal_n: f64) -> [f64; 4] {
        let scale = normal_n.max(0.0).cbrt();
        let ab = self.ellipse.a_per_n_1_3 * self.ellipse.b_per_n_1_3 * scale * scale;
        let g = STEEL_SHEAR_PA * self.factor;
        let [c11, c22, c23, c33] = self.coefficients;
        [
            g * ab * c11,
            g * ab * c22,
            g * ab.powf(1.5) * c23,
            g * ab * ab * c33,
        ]
    }

    /// Linear Kalker forces from creepages (longitudinal, lateral, spin in 1/m) saturated by
    /// Shen, Hedrick & Elkins (1983): with β = F/(μN), F' = μN (β − β²/3 + β³/27) for β <= 3,
    /// μN beyond; all components scale by F'/F.
    pub fn force(&self, normal_n: f64, longitudinal: f64, lateral: f64, spin: f64) -> CreepForce {
        if normal_n <= 0.0 {
            return CreepForce::default();
        }
        let [f11, f22, f23, f33] = self.coefficients(normal_n);
        let fx = -f11 * longitudinal;
        let fy = -f22 * lateral - f23 * spin;
        let mz = f23 * lateral - f33 * spin;
        let limit = self.friction * normal_n;
        let magnitude = fx.hypot(fy);
        let scale = saturation(magnitude, limit);
        CreepForce {
            longitudinal_n: fx * scale,
            lateral_n: fy * scale,
            spin_moment_n_m: mz * scale,
            utilisation: magnitude * scale / limit,
        }
    }
}

/// Shen-Hedrick-Elkins factor F'/F for an unsaturated magnitude `magnitude` and limit μN.
pub fn saturation(magnitude: f64, limit: f64) -> f64 {
    if magnitude <= 0.0 || limit <= 0.0 {
        return if limit > 0.0 { 1.0 } else { 0.0 };
    }
    let beta = magnitude / limit;
    let saturated = if beta <= 3.0 {
        beta - beta * beta / 3.0 + beta.powi(3) / 27.0
    } else {
        1.0
    };
    saturated / beta
}

/// Contact geometry at a lateral wheelset offset y relative to the rails (left positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Rolling radius minus r_0, left and right (m).
    pub radius_change_left_m: f64,
    /// Rolling radius minus r_0 on the right wheel (m).
    pub radius_change_right_m: f64,
    /// Contact angle magnitude at the tread relative to the axle, left and right (rad).
    pub angle_left_rad: f64,
    /// Contact angle magnitude on the right wheel (rad).
    pub angle_right_rad: f64,
    /// Wheelset roll from the radius difference, (r_L − r_R)/(2 l_0) (rad, left up): the
    /// contact normals lean by angle ± roll relative to the track, which gives the
    /// gravitational stiffness W λ/l_0 of a coned wheelset.
    pub roll_rad: f64,
    /// Flange penetration past the clearance (m, >= 0), left and right.
    pub flange_left_m: f64,
    /// Flange penetration on the right (m).
    pub flange_right_m: f64,
}

/// Coned tread of equivalent conicity λ with a flange at the flangeway clearance: r = r_0 ± λ y
/// and contact angle atan λ on the tread (Klingel's wheelset); past the clearance the flange
/// touches, modelled by the solver as a stiff spring in series with the rail head whose force
/// acts along the flange's steep contact angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConedTread {
    /// Equivalent conicity λ.
    pub conicity: f64,
    /// Flangeway clearance (m).
    pub clearance_m: f64,
    /// Half the distance between the contact points l_0 (m).
    pub semi_gauge_m: f64,
}

impl ConedTread {
    /// The tread of a vehicle's lateral data.
    pub fn new(data: &LateralData) -> ConedTread {
        ConedTread {
            conicity: data.conicity,
            clearance_m: data.flangeway_clearance_m,
            semi_gauge_m: data.semi_gauge_m,
        }
    }

    /// Contact geometry at lateral offset `offset_m` (m, left positive).
    pub fn at(&self, offset_m: f64) -> ContactPoint {
        let angle = self.conicity.atan();
        ContactPoint {
            radius_change_left_m: self.conicity * offset_m,
            radius_change_right_m: -self.conicity * offset_m,
            angle_left_rad: angle,
            angle_right_rad: angle,
            roll_rad: self.conicity * offset_m / self.semi_gauge_m,
            flange_left_m: (offset_m - self.clearance_m).max(0.0),
            flange_right_m: (-offset_m - self.clearance_m).max(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wagon() -> LateralData {
        crate::vehicle::Vehicle::load("hunt-wagon-a")
            .unwrap()
            .lateral
            .unwrap()
    }

    #[test]
    fn elliptic_integrals_match_known_values() {
        let (k, e) = elliptic_integrals(0.0);
        assert!((k - PI / 2.0).abs() < 1e-14 && (e - PI / 2.0).abs() < 1e-14);
        // K(sin 45°) = 1.854074677, E(sin 45°) = 1.350643881 (Abramowitz & Stegun table 17.1).
        let (k, e) = elliptic_integrals(0.5_f64.sqrt());
        assert!((k - 1.854_074_677).abs() < 1e-8, "{k}");
        assert!((e - 1.350_643_881).abs() < 1e-8, "{e}");
    }

    #[test]
    fn hertz_circle_has_the_sphere_radius() {
        // Equal curvature sums: a = b = (3 N R/(4 E*))^(1/3), 1/(2R) = A, E* = E/(2(1 − ν²)).
        let ellipse = Ellipse::new(0.5 / 0.4, 0.5 / 0.4);
        let reduced = STEEL_MODULUS_PA / (2.0 * (1.0 - STEEL_POISSON.powi(2)));
        let radius = (3.0 * 0.4 / (4.0 * reduced)).cbrt();
        assert!((ellipse.a_per_n_1_3 / radius - 1.0).abs() < 1e-6);
        assert!((ellipse.b_per_n_1_3 / radius - 1.0).abs() < 1e-6);
    }

    #[test]
    fn hertz_ellipse_follows_the_curvature_ratio() {
        let ellipse = Ellipse::new(0.5 / 0.375, 0.5 / 0.3);
        // The long axis is along the rolling direction (smaller curvature sum).
        assert!(ellipse.a_per_n_1_3 > ellipse.b_per_n_1_3);
        // Check Johnson's shape relation at the solution.
        let ratio = ellipse.b_per_n_1_3 / ellipse.a_per_n_1_3;
        let e = (1.0 - ratio * ratio).sqrt();
        let (k, el) = elliptic_integrals(e);
        let shape = (el / (1.0 - e * e) - k) / (k - el);
        assert!((shape - 0.375 / 0.3).abs() < 1e-6, "{shape}");
        // At 85 kN the patch is a few mm across, as on real rails.
        let a = ellipse.a_per_n_1_3 * 85e3_f64.cbrt();
        assert!((4e-3..9e-3).contains(&a), "{a}");
    }

    #[test]
    fn kalker_table_is_continuous_and_matches_the_reference_at_a_circle() {
        assert_eq!(kalker_coefficients(1.0), [4.12, 3.67, 1.47, 1.19]);
        let mut previous = kalker_coefficients(0.1);
        let mut ratio: f64 = 0.1;
        while ratio < 10.0 {
            ratio *= 1.01;
            let next = kalker_coefficients(ratio);
            // C33 falls as a/b grows.
            assert!(next[3] <= previous[3] + 1e-12, "C33 at {ratio}");
            assert!(
                (next[3] - previous[3]).abs() < 0.25 * previous[3],
                "C33 jump at {ratio}"
            );
            for k in 0..3 {
                // C11, C22, C23 grow with a/b; no jumps between the two halves of the table.
                assert!(next[k] >= previous[k] - 1e-12, "C at {ratio}");
                assert!(
                    (next[k] - previous[k]).abs() < 0.25 * previous[k],
                    "jump at {ratio}"
                );
            }
            previous = next;
        }
    }

    #[test]
    fn creep_force_is_linear_when_small_and_saturates_at_mu_n() {
        let creep = Creep::new(&wagon());
        let normal = 85e3;
        let [f11, f22, _, _] = creep.coefficients(normal);
        let small = creep.force(normal, 1e-6, 0.0, 0.0);
        assert!((small.longitudinal_n / (-f11 * 1e-6) - 1.0).abs() < 1e-3);
        let small = creep.force(normal, 0.0, 1e-6, 0.0);
        assert!((small.lateral_n / (-f22 * 1e-6) - 1.0).abs() < 1e-3);
        // Far past saturation the resultant is μN in the direction of the linear force.
        let big = creep.force(normal, 0.3, -0.4, 0.0);
        let resultant = big.longitudinal_n.hypot(big.lateral_n);
        assert!((resultant - 0.3 * normal).abs() < 1e-9 * normal);
        assert!((big.lateral_n / big.longitudinal_n - (f22 * 0.4) / (-f11 * 0.3)).abs() < 1e-9);
        // Monotone in creepage and continuous at β = 3.
        let mut last = 0.0;
        for i in 1..400 {
            let f = creep
                .force(normal, 0.0, i as f64 * 1e-4, 0.0)
                .lateral_n
                .abs();
            assert!(f >= last - 1e-9);
            last = f;
        }
        assert!((saturation(3.0 - 1e-9, 1.0) - saturation(3.0 + 1e-9, 1.0)).abs() < 1e-8);
        assert_eq!(creep.force(0.0, 0.1, 0.1, 0.0), CreepForce::default());
    }

    #[test]
    fn coned_tread_has_the_flange_at_the_clearance() {
        let tread = ConedTread {
            conicity: 0.05,
            clearance_m: 0.008,
            semi_gauge_m: 0.76,
        };
        let point = tread.at(0.004);
        assert!((point.radius_change_left_m - 2e-4).abs() < 1e-15);
        assert!((point.radius_change_right_m + 2e-4).abs() < 1e-15);
        assert_eq!(point.flange_left_m, 0.0);
        let point = tread.at(-0.010);
        assert!((point.flange_right_m - 0.002).abs() < 1e-15);
        assert_eq!(point.flange_left_m, 0.0);
    }
}
