//! The quasi-static wheel loads of a two-axle vehicle in a curve (docs/vehicle-models.md §11,
//! docs/settlement.md §9): the track-plane normal load and the load transfer between the rails.
//!
//! **Model.** In a curve of curvature k and cant angle φ run at speed v, the rails hold a mass m
//! with a force m (g cos φ + v² k sin φ) normal to the track plane and m a in it, where
//! a = v² k cos φ − g sin φ (its magnitude toward the outside is the uncompensated lateral
//! acceleration a_q, `track::curves`). The lateral force acts at the height h of the mass's
//! centre above the rails and is balanced at rail level by load moved from one rail to the
//! other: ΔQ = m a h / (2 l_0) per wheel over the contact-point spacing 2 l_0 (the moment about
//! the track centreline; Garg & Dukkipati, *Dynamics of Railway Vehicle Systems*, 1984, ch. 7;
//! Iwnicki's handbook ch. 8). Cant deficiency loads the outer rail, cant excess the inner one.
//! Each axle of Hunt's two-axle wagon carries half the body at h_cg and its wheelset at r_0:
//!
//! ΔQ = (m_b/2 · h_cg + m_w r_0) a / (2 l_0),  Q_0 = (m_b/2 + m_w) g / 2,
//!
//! and the wheel of the loaded rail carries n Q_0 + |ΔQ| with n = cos φ + v² k sin φ / g. Body
//! roll on the suspension, which moves the centre of gravity outward and adds to ΔQ, is not
//! modelled [M] (as in the lateral solver).
//!
//! **One path.** The lateral pass takes its wheels' normal loads (the contact and the sleeper's
//! P of L/P, hence the BR lateral law) from [`CurveLoads::normal_factor`] and its dynamic
//! transfer from [`load_transfer_n`]; the vertical side's rail ([`RailLoad`]) takes both from
//! [`CurveLoads::rail`]. In steady curving the lateral pass's transfer equals
//! [`CurveLoads::transfer_to_outer_n`] (a test).

use crate::error::Result;
use crate::track::curves::CurvePoint;
use crate::vehicle::{GRAVITY_M_PER_S2, Vehicle};

/// The load a lateral force `lateral_force_n` acting `height_m` above the rails moves from one
/// rail to the other, per wheel: F h / (2 l_0) over the contact-point spacing 2 l_0 (N).
pub fn load_transfer_n(lateral_force_n: f64, height_m: f64, semi_gauge_m: f64) -> f64 {
    lateral_force_n * height_m / (2.0 * semi_gauge_m)
}

/// The quasi-static wheel loads of a two-axle vehicle with lateral data at one speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveLoads {
    /// Static wheel load on straight track, Q_0 (N).
    static_wheel_n: f64,
    /// The body's share of one axle (kg), at `body_height_m` above the rails.
    axle_body_kg: f64,
    body_height_m: f64,
    /// One wheelset (kg), at its axle height r_0 (`axle_height_m`).
    wheelset_kg: f64,
    axle_height_m: f64,
    semi_gauge_m: f64,
    speed_m_s: f64,
}

/// The loaded rail's forces against those of the vertical pass (straight track, one rail):
/// F' = n F + (ΔQ/Q_0) F_static.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RailLoad {
    /// n = cos φ + v² k sin φ / g: every vertical force scales with the track-plane normal
    /// load (exact for the static part; for the dynamic part it overstates by n − 1, under 1 %
    /// for cants up to 200 mm [M]).
    pub normal_factor: f64,
    /// ΔQ/Q_0: the quasi-static transfer toward this rail over the static wheel load
    /// (negative: a pass whose uncompensated force points the other way unloads it).
    pub transfer_ratio: f64,
}

impl RailLoad {
    /// The loaded rail's value of a vertical-pass force `force_n` whose static value (the same
    /// force under the static wheel loads) is `static_force_n`.
    pub fn apply(&self, force_n: f64, static_force_n: f64) -> f64 {
        self.normal_factor * force_n + self.transfer_ratio * static_force_n
    }

    /// The rail's static wheel load over the straight track's: n + ΔQ/Q_0.
    pub fn static_factor(&self) -> f64 {
        self.normal_factor + self.transfer_ratio
    }
}

impl CurveLoads {
    /// The loads of `vehicle` at `speed_m_s`; it needs a two-axle vehicle with a `[lateral]`
    /// table (the centre-of-gravity height, semi-gauge and rolling radius).
    pub fn new(vehicle: &Vehicle, speed_m_s: f64) -> Result<CurveLoads> {
        let data = vehicle.two_axle_lateral("the loads in a curve need")?;
        let body = vehicle.body_mass_kg.unwrap_or(0.0);
        Ok(CurveLoads {
            static_wheel_n: 0.5 * (0.5 * body + vehicle.wheelset_mass_kg) * GRAVITY_M_PER_S2,
            axle_body_kg: 0.5 * body,
            body_height_m: data.body_cg_height_m,
            wheelset_kg: vehicle.wheelset_mass_kg,
            axle_height_m: data.wheel_radius_m,
            semi_gauge_m: data.semi_gauge_m,
            speed_m_s,
        })
    }

    /// Static wheel load on straight track, Q_0 (N).
    pub fn static_wheel_n(&self) -> f64 {
        self.static_wheel_n
    }

    /// The track-plane normal load per unit weight at `point`, n (1 on straight track).
    pub fn normal_factor(&self, point: &CurvePoint) -> f64 {
        point.normal_factor(self.speed_m_s, GRAVITY_M_PER_S2)
    }

    /// The quasi-static transfer per wheel toward the outer rail at `point` (N; negative:
    /// toward the inner rail, under cant excess): (m_b/2 · h_cg + m_w r_0) a_q / (2 l_0).
    pub fn transfer_to_outer_n(&self, point: &CurvePoint) -> f64 {
        let a_q = point.uncompensated_m_s2(self.speed_m_s, GRAVITY_M_PER_S2);
        load_transfer_n(
            self.axle_body_kg * a_q,
            self.body_height_m,
            self.semi_gauge_m,
        ) + load_transfer_n(
            self.wheelset_kg * a_q,
            self.axle_height_m,
            self.semi_gauge_m,
        )
    }

    /// The outer rail (`outer`) or the inner one at `point`: n and ΔQ/Q_0 toward it.
    pub fn rail(&self, point: &CurvePoint, outer: bool) -> RailLoad {
        let toward = if outer { 1.0 } else { -1.0 };
        RailLoad {
            normal_factor: self.normal_factor(point),
            transfer_ratio: toward * self.transfer_to_outer_n(point) / self.static_wheel_n,
        }
    }

    /// The rail this vehicle loads more at `point`: the outer one under cant deficiency (and at
    /// the balancing speed), the inner one under cant excess.
    pub fn loaded_rail(&self, point: &CurvePoint) -> RailLoad {
        self.rail(point, self.transfer_to_outer_n(point) >= 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::curves::{Curve, Layout};

    fn full_curve(radius_m: f64, cant_m: f64) -> CurvePoint {
        Layout::single(0.0, 100.0, Curve::new(radius_m, cant_m, 0.0))
            .unwrap()
            .full_curve_at(50.0)
            .unwrap()
    }

    #[test]
    fn at_the_balancing_speed_the_rails_share_the_load_scaled_by_the_track_plane() {
        let vehicle = Vehicle::load("hunt-wagon-a").unwrap();
        for radius in [600.0, -600.0] {
            let point = full_curve(radius, 0.12);
            let phi = (0.12_f64 / 1.5).asin();
            // v² k = g tan φ.
            let speed = (9.81 * phi.tan() * radius.abs()).sqrt();
            let rail = CurveLoads::new(&vehicle, speed)
                .unwrap()
                .loaded_rail(&point);
            assert!(rail.transfer_ratio < 1e-12, "{rail:?}");
            assert!(
                (rail.normal_factor - 1.0 / phi.cos()).abs() < 1e-12,
                "{rail:?}"
            );
        }
        // Straight track: exactly the vertical pass's loads.
        let straight = CurveLoads::new(&vehicle, 20.0)
            .unwrap()
            .loaded_rail(&CurvePoint::default());
        assert_eq!(straight.apply(123.0, 45.0), 123.0);
    }

    #[test]
    fn cant_deficiency_moves_the_moment_of_the_uncompensated_force_to_the_outer_rail() {
        // Wagon B's masses and heights by hand: 30 t body at its cg height, 2.39 t wheelsets.
        let vehicle = Vehicle::load("hunt-wagon-b").unwrap();
        let data = vehicle.lateral.clone().unwrap();
        let (m_b, m_w) = (vehicle.body_mass_kg.unwrap(), vehicle.wheelset_mass_kg);
        let speed = 80.0 / 3.6;
        let loads = CurveLoads::new(&vehicle, speed).unwrap();
        for (radius, cant) in [(500.0, 0.05), (-300.0, 0.0), (800.0, 0.15)] {
            let point = full_curve(radius, cant);
            let phi = (cant / 1.5).asin();
            let k = 1.0 / radius.abs();
            let a_q = speed * speed * k * phi.cos() - 9.81 * phi.sin();
            let expected = (0.5 * m_b * data.body_cg_height_m + m_w * data.wheel_radius_m) * a_q
                / (2.0 * data.semi_gauge_m);
            let transfer = loads.transfer_to_outer_n(&point);
            assert!(
                (transfer - expected).abs() < 1e-9 * expected.abs(),
                "R {radius}: {transfer} N against {expected} N"
            );
            let q0 = 0.5 * (0.5 * m_b + m_w) * 9.81;
            let rail = loads.loaded_rail(&point);
            let n = phi.cos() + speed * speed * k * phi.sin() / 9.81;
            assert!(
                (rail.static_factor() - (n * q0 + expected.abs()) / q0).abs() < 1e-12,
                "{rail:?}"
            );
        }
        // R 800 m with 150 mm at 80 km/h is cant excess: the inner rail is the loaded one,
        // and the pass unloads the outer one by as much.
        let excess = full_curve(800.0, 0.15);
        assert!(loads.transfer_to_outer_n(&excess) < 0.0);
        let (inner, outer) = (loads.rail(&excess, false), loads.rail(&excess, true));
        assert_eq!(loads.loaded_rail(&excess), inner);
        assert!(inner.transfer_ratio > 0.0 && outer.transfer_ratio == -inner.transfer_ratio);
    }

    #[test]
    fn vehicles_without_lateral_data_are_refused_by_name() {
        let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
        let error = CurveLoads::new(&vehicle, 20.0).unwrap_err().to_string();
        assert!(error.contains("hunt-freight-25t") && error.contains("[lateral]"));
    }
}
