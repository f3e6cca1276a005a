//! Lateral data of a two-axle vehicle: the `[lateral]` table of a vehicle file (Hunt 1986
//! §3.6-3.7 and Table 4.2; docs/vehicle-models.md §6.5, §8-9).
//!
//! Owns the parameters and their validation only; the equations are in `solver::lateral`.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Lateral parameters of a two-axle vehicle. Suspension values are per axle (both axle boxes),
/// inertias are whole-body. The vertical part of the same file (masses, vertical primary) gives
/// the wheel loads.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LateralData {
    /// Wheelset yaw inertia I_w (kg m²), Hunt 1.66 t m².
    pub wheelset_yaw_inertia_kg_m2: f64,
    /// Body yaw inertia I_b (kg m²), Hunt 170 t m².
    pub body_yaw_inertia_kg_m2: f64,
    /// Lateral suspension stiffness per axle k_y (N/m).
    pub lateral_stiffness_n_per_m: f64,
    /// Lateral damping per axle c_y (N s/m).
    pub lateral_damping_n_s_per_m: f64,
    /// Force at which the lateral damper blows off (N); none means a linear damper.
    pub lateral_damper_force_limit_n: Option<f64>,
    /// Yaw stiffness per axle k_psi (N m/rad): wagon A 15.0e6, wagon B 3.10e6.
    pub yaw_stiffness_n_m_per_rad: f64,
    /// Yaw damping per axle c_psi (N m s/rad), Hunt 0.
    #[serde(default)]
    pub yaw_damping_n_m_s_per_rad: f64,
    /// Half the contact-point spacing l_0 (m), 0.76 m for standard gauge.
    pub semi_gauge_m: f64,
    /// Nominal rolling radius r_0 (m).
    pub wheel_radius_m: f64,
    /// Body centre of gravity above the rail (m), for the quasi-static load transfer.
    pub body_cg_height_m: f64,
    /// Equivalent conicity of the tread, lambda_e (-).
    pub conicity: f64,
    /// Lateral play from the centred position to flange contact (m).
    pub flangeway_clearance_m: f64,
    /// Flange contact angle (rad), 60-70 degrees.
    pub flange_angle_rad: f64,
    /// Lateral contact stiffness of the flange (N/m), in series with the rail head.
    pub flange_contact_stiffness_n_per_m: f64,
    /// Transverse crown radius of the rail head (m), for the Hertz ellipse.
    pub rail_crown_radius_m: f64,
    /// Wheel/rail friction coefficient mu (-): dry 0.3, wet 0.18 (Hunt App. III).
    pub friction_coefficient: f64,
    /// Factor on Kalker's creep coefficients (1 = theory; 0.5-0.7 is common for real surfaces).
    #[serde(default = "unit")]
    pub creep_factor: f64,
}

fn unit() -> f64 {
    1.0
}

impl LateralData {
    /// Checks every field; messages name `context`, the field and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        let fields = [
            (
                "wheelset_yaw_inertia_kg_m2",
                self.wheelset_yaw_inertia_kg_m2,
                1.0,
                1e5,
            ),
            (
                "body_yaw_inertia_kg_m2",
                self.body_yaw_inertia_kg_m2,
                1.0,
                1e8,
            ),
            (
                "lateral_stiffness_n_per_m",
                self.lateral_stiffness_n_per_m,
                0.0,
                1e10,
            ),
            (
                "lateral_damping_n_s_per_m",
                self.lateral_damping_n_s_per_m,
                0.0,
                1e8,
            ),
            (
                "yaw_stiffness_n_m_per_rad",
                self.yaw_stiffness_n_m_per_rad,
                0.0,
                1e10,
            ),
            (
                "yaw_damping_n_m_s_per_rad",
                self.yaw_damping_n_m_s_per_rad,
                0.0,
                1e9,
            ),
            ("semi_gauge_m", self.semi_gauge_m, 0.3, 1.0),
            ("wheel_radius_m", self.wheel_radius_m, 0.2, 0.7),
            ("body_cg_height_m", self.body_cg_height_m, 0.0, 5.0),
            ("conicity", self.conicity, 1e-3, 0.6),
            (
                "flangeway_clearance_m",
                self.flangeway_clearance_m,
                1e-3,
                0.03,
            ),
            ("flange_angle_rad", self.flange_angle_rad, 0.5, 1.4),
            (
                "flange_contact_stiffness_n_per_m",
                self.flange_contact_stiffness_n_per_m,
                1e6,
                1e11,
            ),
            ("rail_crown_radius_m", self.rail_crown_radius_m, 0.05, 2.0),
            ("friction_coefficient", self.friction_coefficient, 0.01, 1.0),
            ("creep_factor", self.creep_factor, 0.01, 1.0),
        ];
        for (field, value, low, high) in fields {
            if !(value.is_finite() && value >= low && value <= high) {
                return Err(Error::input(format!(
                    "{context}: [lateral] {field} = {value} must be in {low} ..= {high}"
                )));
            }
        }
        if let Some(limit) = self.lateral_damper_force_limit_n
            && !(limit.is_finite() && limit > 0.0)
        {
            return Err(Error::input(format!(
                "{context}: [lateral] lateral_damper_force_limit_n = {limit} must be > 0 N"
            )));
        }
        Ok(())
    }
}
