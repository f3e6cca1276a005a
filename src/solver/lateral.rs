//! Lateral dynamics of Hunt's two-axle vehicle on the lumped lateral track (Hunt 1986 §3.6-3.8,
//! §4.8; docs/vehicle-models.md §8-9, docs/track-models.md §9).
//!
//! **Model.** Eight DOFs: per wheelset lateral y_i and yaw ψ_i, body lateral y_b and yaw ψ_b,
//! and one lumped track-layer DOF s_i under each wheelset (K = 2k_b/β, M = 3m_t/(2β),
//! C = 3c_b/(2β)). Coordinates are absolute (a straight reference line), so the alignment y_a(x)
//! enters only through the contact offset y_i − y_a(x_i) − s_i. Signs follow the standard
//! linear derivation (Wickens; Garg & Dukkipati 1984 ch. 5; docs/vehicle-models.md §8), y left
//! positive, ψ nose-left.
//!
//! **Curves** (Hunt 1986 §3.6 after Elkins & Gostling; Garg & Dukkipati ch. 7; Iwnicki's
//! handbook ch. 8; docs/vehicle-models.md §11). On a curved layout ([`Layout`]) the coordinates
//! follow the design track: y_i and ψ_i of a wheelset are measured from the track centreline
//! and direction at its own position, the body's at the body centre. The curvature k(x) and the
//! cant angle φ(x) then enter as (a) the inertial and gravity terms m(g sin φ − v² k cos φ) on
//! every wheelset and on the body, (b) the track-frame yaw acceleration v² dk/dx in transitions,
//! (c) the longitudinal creepages ∓l_0 (ψ̇/v + k) and the spin ψ̇/v + k (the outer wheel runs
//! the longer path: pure rolling needs Δr = 2 l_0 r_0 k, the offset y_0 = −r_0 l_0 k/λ), and
//! (d) the suspension seeing the track at the axles displaced from the body centre's tangent by
//! a²(k_b/3 + k_i/6) and turned by a(k_b + k_i)/2 (exact for a curvature linear between body
//! centre and axle). When creep cannot carry the curving force the wheelset runs on to the high
//! rail's flange, the same flange spring as on straight track. Each wheel's load is the
//! track-plane normal load n Q (n = cos φ + v² k sin φ / g on the vertical pass's Q, from
//! [`CurveLoads`]: one value for the contact and for the sleeper's P of L/P) with the load
//! transfer of the wheelset's own uncompensated force at axle height and the body's through
//! the suspension force at h_cg ([`load_transfer_n`]; in steady curving the closed form
//! [`CurveLoads::transfer_to_outer_n`]). The transfer moves load between the rails, not off the
//! sleeper. Only two-axle vehicles with a `[lateral]` table curve (Hunt's wagons A and B);
//! bogie vehicles are refused.
//!
//! **Contact.** Coned tread (r = r_0 ± λ y), Kalker's linear creep with Shen-Hedrick-Elkins
//! saturation, creepages γ_x = ∓l_0 ψ̇/v − Δr/r_0, γ_y = (ẏ − ṡ)/v − ψ, spin ψ̇/v ∓ sin δ/r_0,
//! gravitational force ∓Q tan(δ ± φ) with the wheelset roll φ = λy/l_0 (stiffness W λ/l_0),
//! flange contact as a spring (flange contact stiffness in series with the rail head) past the
//! flangeway clearance whose force acts along the flange angle, so its vertical part unloads the
//! same wheel's tread. Choices [M]: the track-layer velocity
//! enters the lateral creepage (Hunt left it out to save steps; Xiao keeps it), the rail head is
//! in series only with the flange, flange friction is neglected, and the wheel loads are the
//! vertical pass's forces plus a quasi-static load transfer S h_cg/(2 l_0) (body roll omitted).
//!
//! **Integration.** Semi-implicit Euler (Hunt's "pantograph" method, docs/numerics.md §2) with a
//! step below the creep-damping and stiffness limits. No allocation in the time loop.

use crate::error::{Error, Result};
use crate::profile::Geometry;
use crate::track::Track;
use crate::track::curves::{CurvePoint, Layout};
use crate::track::influence::InfluenceLine;
use crate::track::lateral::LateralTrack;
use crate::vehicle::lateral::LateralData;
use crate::vehicle::{GRAVITY_M_PER_S2, Vehicle};

use super::Histories;
use super::contact::{ConedTread, Creep};
use super::curve_loads::{CurveLoads, load_transfer_n};

/// Wheelsets of the two-axle vehicle.
pub const AXLES: usize = 2;
const DOFS: usize = 8;
/// DOF indices: wheelset i lateral 2i and yaw 2i + 1, body lateral and yaw, track layers.
const BODY_LATERAL: usize = 4;
const BODY_YAW: usize = 5;
const TRACK: usize = 6;

/// Vertical wheel load per wheel (N) of each axle against the front-axle position.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelLoads {
    x_m: Vec<f64>,
    per_axle_n: Vec<Vec<f64>>,
}

impl WheelLoads {
    /// The wheel forces of a vertical pass recorded with histories.
    pub fn from_histories(histories: &Histories) -> WheelLoads {
        WheelLoads {
            x_m: histories.x_m.clone(),
            per_axle_n: histories.wheel_force_n.clone(),
        }
    }

    /// Constant static loads: `per_wheel_n` on every wheel at every position.
    pub fn constant(per_wheel_n: f64) -> WheelLoads {
        WheelLoads {
            x_m: vec![f64::NEG_INFINITY],
            per_axle_n: vec![vec![per_wheel_n]; AXLES],
        }
    }

    /// Wheel load of `axle` with the front axle at `front_x_m` (linear interpolation).
    pub fn at(&self, axle: usize, front_x_m: f64) -> f64 {
        let values = &self.per_axle_n[axle];
        let x = &self.x_m;
        if values.len() == 1 || front_x_m <= x[0] {
            return values[0];
        }
        let last = x.len() - 1;
        if front_x_m >= x[last] {
            return values[last];
        }
        let upper = x.partition_point(|&p| p < front_x_m).clamp(1, last);
        let t = (front_x_m - x[upper - 1]) / (x[upper] - x[upper - 1]);
        values[upper - 1] * (1.0 - t) + values[upper] * t
    }

    /// The front-axle range covered (m).
    pub fn range_m(&self) -> Option<(f64, f64)> {
        (self.x_m.len() > 1).then(|| (self.x_m[0], self.x_m[self.x_m.len() - 1]))
    }
}

/// Time histories of a lateral pass, per wheelset from the front.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LateralHistories {
    /// Time of each step (s).
    pub t_s: Vec<f64>,
    /// Front-axle position (m).
    pub x_m: Vec<f64>,
    /// Lateral force of the wheelset on the track, both wheels (N, left positive).
    pub lateral_force_n: Vec<Vec<f64>>,
    /// Lateral force of the left and right wheel on its rail (N, left positive).
    pub left_force_n: Vec<Vec<f64>>,
    /// The right wheel's.
    pub right_force_n: Vec<Vec<f64>>,
    /// Wheelset lateral displacement relative to the rails (m, left positive).
    pub offset_m: Vec<Vec<f64>>,
    /// Lateral force of the track layer on the sleepers, whole track (N).
    pub track_force_n: Vec<Vec<f64>>,
}

/// Lateral sleeper loads of a pass, per sleeper and wheelset (row-major sleeper × axle).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LateralSleeperLoads {
    /// Sleeper positions (m).
    pub x_m: Vec<f64>,
    /// Index of the first sleeper in the track's grid.
    pub first_index: i64,
    /// Wheelsets of the vehicle.
    pub axles: usize,
    /// Lateral sleeper force at its peak magnitude from each axle, taken while the axle is
    /// within the positive lobe of the lateral influence line, 3π/(4β) (N, signed).
    pub peak_lateral_n: Vec<f64>,
    /// Vertical sleeper force at the same instant: static Hetényi share of the wheel loads
    /// (uplift dropped) plus the sleeper's weight (N, whole sleeper).
    pub vertical_at_peak_n: Vec<f64>,
    /// Largest lateral force of a wheelset on the track while it is over the sleeper (within
    /// half a spacing), any axle (N, magnitude), one per sleeper.
    pub peak_wheelset_force_n: Vec<f64>,
}

impl LateralSleeperLoads {
    /// L/P at the instant of peak L (signed with L).
    pub fn ratio(&self, sleeper: usize, axle: usize) -> f64 {
        let k = sleeper * self.axles + axle;
        self.peak_lateral_n[k] / self.vertical_at_peak_n[k]
    }
}

/// The result of one lateral pass.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LateralResult {
    /// Largest magnitude of the wheelset's lateral force on the track (N), per wheelset.
    pub peak_lateral_force_n: Vec<f64>,
    /// Largest lateral/vertical force ratio Y/Q of either wheel, per wheelset.
    pub peak_y_over_q: Vec<f64>,
    /// Largest wheelset lateral offset relative to the rails (m, magnitude), per wheelset.
    pub peak_offset_m: Vec<f64>,
    /// True if any flange touched its rail.
    pub flange_contact: bool,
    /// True if any wheel lost its vertical load (its Y/Q is then not defined).
    pub wheel_unloaded: bool,
    /// Largest creep-force utilisation F/(μN) of any wheel (1 = sliding).
    pub peak_utilisation: f64,
    /// Time histories, when recorded.
    pub histories: Option<LateralHistories>,
    /// Per-sleeper lateral loads.
    pub sleepers: LateralSleeperLoads,
    /// Time step (s).
    pub dt_s: f64,
    /// Steps taken.
    pub steps: usize,
}

/// Forces of one wheelset's contact, evaluated from the state.
#[derive(Debug, Clone, Copy, Default)]
struct WheelsetForces {
    /// Net lateral force on the wheelset from the rails (N).
    lateral_n: f64,
    /// Yaw moment on the wheelset from the rails (N m).
    yaw_n_m: f64,
    left_n: f64,
    right_n: f64,
    flange: bool,
    unloaded: bool,
    utilisation: f64,
    y_over_q: f64,
    offset_m: f64,
    /// Load moved from the left wheel to the right one (N).
    transfer_n: f64,
}

/// A two-axle vehicle on the lumped lateral track at one speed, ready to run.
#[derive(Debug, Clone)]
pub struct LateralPass {
    name: String,
    data: LateralData,
    creep: Creep,
    tread: ConedTread,
    track: LateralTrack,
    vertical_line: InfluenceLine,
    sleeper_weight_n: f64,
    semi_wheelbase_m: f64,
    wheelset_mass_kg: f64,
    body_mass_kg: f64,
    flange_stiffness_n_per_m: f64,
    /// The static wheel load and the quasi-static loads in a curve.
    loads: CurveLoads,
    speed_m_s: f64,
    dt_s: f64,
    record: bool,
    /// Linear contact (no saturation, no flange, no damper blow-off, no load transfer) for the
    /// modal analysis.
    linear: bool,
    /// Initial lateral offset of both wheelsets from the alignment (m).
    initial_offset_m: f64,
    /// The design curves (none: straight track, the absolute coordinates of a straight line).
    curves: Option<Layout>,
}

/// The design curve as the vehicle sees it at one instant (track-following coordinates).
#[derive(Debug, Clone, Copy, Default)]
struct Curving {
    axle: [CurvePoint; AXLES],
    body: CurvePoint,
    /// The track centreline at each axle from the body centre's tangent (m, left) and its rate
    /// (m/s).
    offset_m: [f64; AXLES],
    offset_rate_m_s: [f64; AXLES],
    /// The track direction at each axle against the body centre's (rad, nose left) and its
    /// rate (rad/s).
    yaw_rad: [f64; AXLES],
    yaw_rate_rad_s: [f64; AXLES],
}

/// Steady curving of the vehicle on a uniform curve: forces and attitudes once the motion has
/// died out (Hunt's steady-curving force balance). Signs are relative to the curve: positive
/// toward its outside.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyCurving {
    /// Curvature, cant and speed it was solved for.
    pub point: CurvePoint,
    /// Lateral force of each wheelset on the track, toward the outer rail (N), from the front.
    pub lateral_force_n: Vec<f64>,
    /// Angle of attack: each wheelset's yaw against the track, positive with its nose toward
    /// the outer rail (rad).
    pub angle_of_attack_rad: Vec<f64>,
    /// Each wheelset's offset relative to the rails, toward the outer rail (m).
    pub offset_m: Vec<f64>,
    /// Whether each wheelset's flange touches its rail.
    pub flange_contact: Vec<bool>,
    /// Load moved to each wheelset's outer wheel from its inner one (N, per wheel; negative:
    /// to the inner wheel).
    pub load_transfer_n: Vec<f64>,
    /// Uncompensated lateral acceleration (m/s², positive toward the outside: cant deficiency).
    pub uncompensated_m_s2: f64,
    /// Cant deficiency (m, negative: cant excess).
    pub cant_deficiency_m: f64,
    /// Mass of the vehicle the rails turn (kg): body and wheelsets.
    pub mass_kg: f64,
    /// False when the motion had not died out within the solve's time (an unstable vehicle
    /// hunting in the curve): the values are then the mean over the last seconds.
    pub converged: bool,
}

impl LateralPass {
    /// Checks that `vehicle` has lateral data and builds the pass at `speed_m_s`; `dt_s`
    /// overrides the step (checked against the stability limit).
    pub fn new(
        vehicle: &Vehicle,
        track: &Track,
        speed_m_s: f64,
        dt_s: Option<f64>,
        record: bool,
    ) -> Result<LateralPass> {
        let data = vehicle
            .two_axle_lateral("the lateral solver needs")?
            .clone();
        if !(0.5..=100.0).contains(&speed_m_s) {
            return Err(Error::input(format!(
                "lateral pass: speed {speed_m_s} m/s ({:.1} km/h) is outside 0.5 ..= 100 m/s",
                speed_m_s * 3.6
            )));
        }
        let lateral = track.lateral();
        let body_mass = vehicle.body_mass_kg.unwrap_or(0.0);
        let flange = 1.0
            / (1.0 / data.flange_contact_stiffness_n_per_m + 1.0 / lateral.head_stiffness_n_per_m);
        let vertical_line = InfluenceLine::hetenyi(
            track.series_foundation_n_per_m2(),
            track.data.rail.bending_stiffness_n_m2,
            track.spacing_m(),
            track.sleeper_offset_m(),
        );
        let mut pass = LateralPass {
            name: vehicle.name.clone(),
            creep: Creep::new(&data),
            tread: ConedTread::new(&data),
            sleeper_weight_n: 2.0 * track.seat.sleeper_mass_kg * GRAVITY_M_PER_S2,
            semi_wheelbase_m: vehicle.semi_axle_spacing_m.unwrap_or(0.0),
            wheelset_mass_kg: vehicle.wheelset_mass_kg,
            body_mass_kg: body_mass,
            flange_stiffness_n_per_m: flange,
            loads: CurveLoads::new(vehicle, speed_m_s)?,
            speed_m_s,
            dt_s: 0.0,
            record,
            linear: false,
            initial_offset_m: 0.0,
            curves: None,
            track: lateral,
            vertical_line,
            data,
        };
        let limit = pass.stability_limit_s();
        pass.dt_s = match dt_s {
            None => 0.4 * limit,
            // Each bound is the marginal value of its own term; half of it keeps the combined
            // spring-damper criterion of semi-implicit Euler satisfied too.
            Some(dt) if dt.is_finite() && dt > 0.0 && dt <= 0.5 * limit => dt,
            Some(dt) => {
                return Err(Error::input(format!(
                    "lateral time step dt_s = {dt} s exceeds half the lateral solver's explicit stability limit \
                     ({:.3e} s) for {} at {:.1} km/h",
                    0.5 * limit,
                    vehicle.name,
                    speed_m_s * 3.6
                )));
            }
        };
        Ok(pass)
    }

    /// Time step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Starts both wheelsets `offset_m` off the alignment (free-oscillation tests).
    pub fn with_initial_offset(self, offset_m: f64) -> LateralPass {
        LateralPass {
            initial_offset_m: offset_m,
            ..self
        }
    }

    /// Runs the pass on the design curves of `layout` (positions in the geometry's metres);
    /// a straight layout leaves the pass as it was.
    pub fn with_curves(self, layout: &Layout) -> LateralPass {
        LateralPass {
            curves: (!layout.is_straight()).then(|| layout.clone()),
            ..self
        }
    }

    /// Mass of the vehicle in the lateral model: body and both wheelsets (kg).
    pub fn mass_kg(&self) -> f64 {
        self.body_mass_kg + AXLES as f64 * self.wheelset_mass_kg
    }

    /// The design curve seen with the front axle at `front_m`.
    fn curving_at(&self, layout: &Layout, front_m: f64) -> Curving {
        let body = layout.at(front_m - self.semi_wheelbase_m);
        let mut axle = [CurvePoint::default(); AXLES];
        for (i, point) in axle.iter_mut().enumerate() {
            *point = layout.at(self.axle_x(front_m, i));
        }
        self.curving(body, axle)
    }

    /// The track at the axles against the body centre's tangent, for a curvature linear from
    /// the body centre to each axle: ∫(a − s) k ds = a²(k_b/3 + k_i/6) and ∫k ds = a(k_b + k_i)/2.
    fn curving(&self, body: CurvePoint, axle: [CurvePoint; AXLES]) -> Curving {
        let v = self.speed_m_s;
        let mut curving = Curving {
            axle,
            body,
            ..Curving::default()
        };
        for (i, point) in axle.iter().enumerate() {
            let a = self.axle_offset_m(i);
            let (kb, ki) = (body.curvature_per_m, point.curvature_per_m);
            let (rb, ri) = (body.curvature_rate_per_m2, point.curvature_rate_per_m2);
            curving.offset_m[i] = a * a * (kb / 3.0 + ki / 6.0);
            curving.offset_rate_m_s[i] = v * a * a * (rb / 3.0 + ri / 6.0);
            curving.yaw_rad[i] = 0.5 * a * (kb + ki);
            // x_b and x_i move at v: d/dt of a (k_b + k_i)/2 is a v (k_b' + k_i')/2; the
            // trailing axle's a is negative.
            curving.yaw_rate_rad_s[i] = 0.5 * a * v * (rb + ri);
        }
        curving
    }

    /// Explicit limit from the creep damping (2m/c) and the stiffest springs (2/ω), with the
    /// wheel loads up to twice static.
    fn stability_limit_s(&self) -> f64 {
        let [f11, f22, _, _] = self.creep.coefficients(2.0 * self.loads.static_wheel_n());
        let v = self.speed_m_s;
        let l0 = self.data.semi_gauge_m;
        let coupled = 1.0 / (1.0 / self.wheelset_mass_kg + 1.0 / self.track.mass_kg);
        let creep_lateral = 2.0 * coupled / (2.0 * f22 / v);
        let creep_yaw = 2.0 * self.data.wheelset_yaw_inertia_kg_m2 / (2.0 * l0 * l0 * f11 / v);
        let stiff = |k: f64, m: f64| 2.0 / (k / m).sqrt();
        let flange = stiff(self.flange_stiffness_n_per_m, coupled);
        let track = stiff(self.track.stiffness_n_per_m, self.track.mass_kg);
        let track_damping = 2.0 * self.track.mass_kg / self.track.damping_n_s_per_m.max(1e-9);
        creep_lateral
            .min(creep_yaw)
            .min(flange)
            .min(track)
            .min(track_damping)
            .min(1e-3)
    }

    fn axle_offset_m(&self, axle: usize) -> f64 {
        // Leading axle +a_0 ahead of the body centre, trailing −a_0.
        if axle == 0 {
            self.semi_wheelbase_m
        } else {
            -self.semi_wheelbase_m
        }
    }

    /// Suspension force on wheelset `axle` (lateral, N) and yaw moment (N m).
    fn suspension(
        &self,
        axle: usize,
        q: &[f64; DOFS],
        u: &[f64; DOFS],
        curving: Option<&Curving>,
    ) -> (f64, f64) {
        let a = self.axle_offset_m(axle);
        let (y, psi) = (2 * axle, 2 * axle + 1);
        let mut stretch = q[BODY_LATERAL] + a * q[BODY_YAW] - q[y];
        let mut rate = u[BODY_LATERAL] + a * u[BODY_YAW] - u[y];
        let mut twist = q[BODY_YAW] - q[psi];
        let mut twist_rate = u[BODY_YAW] - u[psi];
        // In a curve the wheelset's coordinates are those of the track at its axle, which lies
        // off the body centre's tangent and turned against it.
        if let Some(c) = curving {
            stretch -= c.offset_m[axle];
            rate -= c.offset_rate_m_s[axle];
            twist -= c.yaw_rad[axle];
            twist_rate -= c.yaw_rate_rad_s[axle];
        }
        let mut damper = self.data.lateral_damping_n_s_per_m * rate;
        if let (Some(limit), false) = (self.data.lateral_damper_force_limit_n, self.linear) {
            damper = damper.clamp(-limit, limit);
        }
        let lateral = self.data.lateral_stiffness_n_per_m * stretch + damper;
        let yaw = self.data.yaw_stiffness_n_m_per_rad * twist
            + self.data.yaw_damping_n_m_s_per_rad * twist_rate;
        (lateral, yaw)
    }

    /// Contact forces on wheelset `axle` with the rails at alignment `alignment_m`, for wheel
    /// load `wheel_n` (per wheel) and suspension force `suspension_n`.
    #[allow(clippy::too_many_arguments)]
    fn contact(
        &self,
        axle: usize,
        q: &[f64; DOFS],
        u: &[f64; DOFS],
        alignment_m: f64,
        wheel_n: f64,
        suspension_n: f64,
        curving: Option<&Curving>,
    ) -> WheelsetForces {
        let v = self.speed_m_s;
        let l0 = self.data.semi_gauge_m;
        let r0 = self.data.wheel_radius_m;
        let (y, psi, s) = (2 * axle, 2 * axle + 1, TRACK + axle);
        let offset = q[y] - alignment_m - q[s];
        let mut point = self.tread.at(offset);
        if self.linear {
            point.flange_left_m = 0.0;
            point.flange_right_m = 0.0;
        }
        // Quasi-static load transfer: the body's inertial force equals +S (the suspension
        // pulls the body by −S), acting at h_cg and balanced at rail level, so S > 0 (to the
        // left) loads the left wheel.
        let mut transfer = if self.linear {
            0.0
        } else {
            -load_transfer_n(suspension_n, self.data.body_cg_height_m, l0)
        };
        // The wheelset's own uncompensated force acts at axle height r_0.
        if let (Some(c), false) = (curving, self.linear) {
            let lateral = c.axle[axle].lateral_m_s2(v, GRAVITY_M_PER_S2);
            transfer += load_transfer_n(self.wheelset_mass_kg * lateral, r0, l0);
        }
        let load_left = (wheel_n - transfer).max(0.0);
        let load_right = (wheel_n + transfer).max(0.0);
        // Flange forces (lateral components) act along the flange angle δ_f: their vertical
        // part F/tan δ_f is taken off the same wheel's tread (two-point contact) [M].
        let flange_left = self.flange_stiffness_n_per_m * point.flange_left_m;
        let flange_right = self.flange_stiffness_n_per_m * point.flange_right_m;
        let flange_tan = self.data.flange_angle_rad.tan();
        let tread_left = (load_left - flange_left / flange_tan).max(0.0);
        let tread_right = (load_right - flange_right / flange_tan).max(0.0);
        let yaw_rate = u[psi] / v;
        // The wheelset turns with the track too (rate v k): the outer wheel runs the longer path.
        let turn = match curving {
            Some(c) => yaw_rate + c.axle[axle].curvature_per_m,
            None => yaw_rate,
        };
        let lateral_creep = (u[y] - u[s]) / v - q[psi];
        let creep_force = |load: f64, longitudinal: f64, spin: f64| {
            if self.linear {
                let [f11, f22, f23, f33] = self.creep.coefficients(load);
                super::contact::CreepForce {
                    longitudinal_n: -f11 * longitudinal,
                    lateral_n: -f22 * lateral_creep - f23 * spin,
                    spin_moment_n_m: f23 * lateral_creep - f33 * spin,
                    utilisation: 0.0,
                }
            } else {
                self.creep.force(load, longitudinal, lateral_creep, spin)
            }
        };
        let left = creep_force(
            tread_left,
            -l0 * turn - point.radius_change_left_m / r0,
            turn - point.angle_left_rad.sin() / r0,
        );
        let right = creep_force(
            tread_right,
            l0 * turn - point.radius_change_right_m / r0,
            turn + point.angle_right_rad.sin() / r0,
        );
        // Tread normal forces lean by the contact angle ± the wheelset roll relative to the
        // track: the gravitational force (W λ/l_0 stiffness for a cone).
        let gravity_left = -tread_left * (point.angle_left_rad + point.roll_rad).tan();
        let gravity_right = tread_right * (point.angle_right_rad - point.roll_rad).tan();
        let on_left = left.lateral_n + gravity_left - flange_left;
        let on_right = right.lateral_n + gravity_right + flange_right;
        // Y/Q of a wheel with load; an unloaded wheel is reported by `wheel_unloaded`.
        let ratio = |force: f64, load: f64| if load > 0.0 { force.abs() / load } else { 0.0 };
        WheelsetForces {
            lateral_n: on_left + on_right,
            yaw_n_m: l0 * (right.longitudinal_n - left.longitudinal_n)
                + left.spin_moment_n_m
                + right.spin_moment_n_m,
            left_n: -on_left,
            right_n: -on_right,
            flange: point.flange_left_m > 0.0 || point.flange_right_m > 0.0,
            unloaded: load_left <= 0.0 || load_right <= 0.0,
            utilisation: left.utilisation.max(right.utilisation),
            y_over_q: ratio(on_left, load_left).max(ratio(on_right, load_right)),
            offset_m: offset,
            transfer_n: transfer,
        }
    }

    /// Accelerations of every DOF; fills `forces` per wheelset.
    fn accelerations(
        &self,
        q: &[f64; DOFS],
        u: &[f64; DOFS],
        alignment_m: &[f64; AXLES],
        wheel_n: &[f64; AXLES],
        curving: Option<&Curving>,
        forces: &mut [WheelsetForces; AXLES],
    ) -> [f64; DOFS] {
        let v = self.speed_m_s;
        let mut a = [0.0; DOFS];
        let mut body_lateral = 0.0;
        let mut body_yaw = 0.0;
        for axle in 0..AXLES {
            let (suspension, yaw) = self.suspension(axle, q, u, curving);
            let contact = self.contact(
                axle,
                q,
                u,
                alignment_m[axle],
                wheel_n[axle],
                suspension,
                curving,
            );
            let mut lateral = contact.lateral_n + suspension;
            let mut yaw_acceleration =
                (contact.yaw_n_m + yaw) / self.data.wheelset_yaw_inertia_kg_m2;
            // Track-following coordinates: the rails must supply m (v² k cos φ − g sin φ), and
            // the track direction turns faster by v² dk/dx in a transition.
            if let Some(c) = curving {
                let point = &c.axle[axle];
                lateral -= self.wheelset_mass_kg * point.lateral_m_s2(v, GRAVITY_M_PER_S2);
                yaw_acceleration -= v * v * point.curvature_rate_per_m2;
            }
            a[2 * axle] = lateral / self.wheelset_mass_kg;
            a[2 * axle + 1] = yaw_acceleration;
            body_lateral -= suspension;
            body_yaw -= self.axle_offset_m(axle) * suspension + yaw;
            let s = TRACK + axle;
            let track_spring =
                self.track.stiffness_n_per_m * q[s] + self.track.damping_n_s_per_m * u[s];
            a[s] = (-contact.lateral_n - track_spring) / self.track.mass_kg;
            forces[axle] = contact;
        }
        a[BODY_LATERAL] = body_lateral / self.body_mass_kg;
        a[BODY_YAW] = body_yaw / self.data.body_yaw_inertia_kg_m2;
        if let Some(c) = curving {
            let body = &c.body;
            a[BODY_LATERAL] -= body.lateral_m_s2(v, GRAVITY_M_PER_S2);
            a[BODY_YAW] -= v * v * body.curvature_rate_per_m2;
        }
        a
    }

    /// One pass over `geometry` with the front axle from `start_m` to `end_m`.
    pub fn run(
        &self,
        geometry: &Geometry,
        loads: &WheelLoads,
        start_m: f64,
        end_m: f64,
    ) -> Result<LateralResult> {
        let v = self.speed_m_s;
        let wheelbase = 2.0 * self.semi_wheelbase_m;
        if !(end_m > start_m && start_m - wheelbase >= geometry.start_m() - 1e-9) {
            return Err(Error::input(format!(
                "lateral pass: the geometry ({:.1} .. {:.1} m) is too short for {} (wheelbase \
                 {wheelbase:.2} m)",
                geometry.start_m(),
                geometry.end_m(),
                self.name
            )));
        }
        let steps = ((end_m - start_m) / (v * self.dt_s)).ceil() as usize;
        let (mut q, mut u) = self.initial_state(geometry, start_m)?;
        let mut sleepers = self.sleeper_table(start_m - wheelbase, end_m);
        let mut result = LateralResult {
            peak_lateral_force_n: vec![0.0; AXLES],
            peak_y_over_q: vec![0.0; AXLES],
            peak_offset_m: vec![0.0; AXLES],
            dt_s: self.dt_s,
            steps,
            ..LateralResult::default()
        };
        let mut histories = self.record.then(|| LateralHistories {
            lateral_force_n: (0..AXLES).map(|_| Vec::with_capacity(steps + 1)).collect(),
            left_force_n: (0..AXLES).map(|_| Vec::with_capacity(steps + 1)).collect(),
            right_force_n: (0..AXLES).map(|_| Vec::with_capacity(steps + 1)).collect(),
            offset_m: (0..AXLES).map(|_| Vec::with_capacity(steps + 1)).collect(),
            track_force_n: (0..AXLES).map(|_| Vec::with_capacity(steps + 1)).collect(),
            ..LateralHistories::default()
        });
        let mut forces = [WheelsetForces::default(); AXLES];
        for step in 0..=steps {
            let front = (start_m + v * self.dt_s * step as f64).min(end_m);
            let (alignment, vertical) = self.inputs(geometry, loads, front);
            let curving = self.curves.as_ref().map(|l| self.curving_at(l, front));
            // One load per wheel for its contact and its sleepers' P.
            let wheel = self.normal_loads(&vertical, curving.as_ref());
            let a = self.accelerations(&q, &u, &alignment, &wheel, curving.as_ref(), &mut forces);
            self.check_finite(&a, &q, &forces, Some(front))?;
            self.record_step(&forces, &q, &u, &wheel, front, &mut sleepers, &mut result);
            if let Some(h) = histories.as_mut() {
                self.record_history(h, step as f64 * self.dt_s, front, &forces, &q, &u);
            }
            self.advance(&mut q, &mut u, &a);
        }
        result.histories = histories;
        result.sleepers = sleepers;
        Ok(result)
    }

    /// The axle position `axle` behind the front axle at `front_m`.
    fn axle_x(&self, front_m: f64, axle: usize) -> f64 {
        front_m - 2.0 * self.semi_wheelbase_m * axle as f64
    }

    /// Starts on the alignment at `start_m`, following its direction, at rest relative to the
    /// rails: (q, u). Starting inside a curve, the vehicle starts in its steady curving state
    /// there (the alignment added), so the pass has no start-up transient.
    fn initial_state(
        &self,
        geometry: &Geometry,
        start_m: f64,
    ) -> Result<([f64; DOFS], [f64; DOFS])> {
        let wheelbase = 2.0 * self.semi_wheelbase_m;
        let v = self.speed_m_s;
        let (mut q, mut u) = ([0.0; DOFS], [0.0; DOFS]);
        for axle in 0..AXLES {
            let sample = geometry.lateral(self.axle_x(start_m, axle));
            q[2 * axle] = sample.value_m + self.initial_offset_m;
            q[2 * axle + 1] = sample.slope;
            u[2 * axle] = v * sample.slope;
        }
        q[BODY_LATERAL] = 0.5 * (q[0] + q[2]);
        q[BODY_YAW] = (q[0] - q[2]) / wheelbase.max(1e-9);
        u[BODY_LATERAL] = 0.5 * (u[0] + u[2]);
        if let Some(layout) = &self.curves {
            let curving = self.curving_at(layout, start_m);
            let curved = curving.body.curvature_per_m != 0.0
                || curving.axle.iter().any(|p| p.curvature_per_m != 0.0);
            if curved {
                let steady = self.settle(&curving)?;
                for (value, settled) in q.iter_mut().zip(&steady.q) {
                    *value += settled;
                }
            }
        }
        Ok((q, u))
    }

    /// The wheel loads normal to the track plane: the vertical pass's times
    /// n = cos φ + v² k sin φ / g ([`CurveLoads::normal_factor`]; the cant tilts the plane, and
    /// the transfer between the rails, added in the contact, moves no load off the sleeper).
    fn normal_loads(&self, wheel_n: &[f64; AXLES], curving: Option<&Curving>) -> [f64; AXLES] {
        let Some(c) = curving else {
            return *wheel_n;
        };
        let mut loads = *wheel_n;
        for (load, point) in loads.iter_mut().zip(&c.axle) {
            *load *= self.loads.normal_factor(point);
        }
        loads
    }

    /// Steady curving on the uniform curve `point` at static wheel loads, without
    /// irregularities.
    pub fn steady_curving(&self, point: CurvePoint) -> Result<SteadyCurving> {
        let curving = self.curving(point, [point; AXLES]);
        let steady = self.settle(&curving)?;
        let outward = point.curvature_per_m.signum();
        let v = self.speed_m_s;
        Ok(SteadyCurving {
            point,
            lateral_force_n: steady.lateral_n.iter().map(|f| outward * f).collect(),
            angle_of_attack_rad: (0..AXLES)
                .map(|axle| -outward * steady.q[2 * axle + 1])
                .collect(),
            offset_m: steady.offset_m.iter().map(|y| -outward * y).collect(),
            flange_contact: steady.flange.to_vec(),
            load_transfer_n: steady.transfer_n.iter().map(|t| outward * t).collect(),
            uncompensated_m_s2: point.uncompensated_m_s2(v, GRAVITY_M_PER_S2),
            cant_deficiency_m: point.cant_deficiency_m(v, GRAVITY_M_PER_S2),
            mass_kg: self.mass_kg(),
            converged: steady.converged,
        })
    }

    /// Runs the equations on a fixed curve (static loads, no alignment) from the pure-rolling
    /// offset until the velocities stay below 1e-7 (m/s, rad/s) over 0.5 s; at most 60 s, after
    /// which the last 5 s are averaged and the state is flagged unconverged.
    fn settle(&self, curving: &Curving) -> Result<Settled> {
        const LIMIT_S: f64 = 60.0;
        const WINDOW_S: f64 = 5.0;
        const CALM_S: f64 = 0.5;
        const TOLERANCE: f64 = 1e-7;
        let data = &self.data;
        let clearance = data.flangeway_clearance_m;
        let (mut q, mut u) = ([0.0; DOFS], [0.0; DOFS]);
        for axle in 0..AXLES {
            let rolling =
                -data.wheel_radius_m * data.semi_gauge_m * curving.axle[axle].curvature_per_m
                    / data.conicity;
            q[2 * axle] = rolling.clamp(-clearance, clearance);
        }
        q[BODY_LATERAL] = 0.5 * (q[0] + curving.offset_m[0] + q[2] + curving.offset_m[1]);
        let wheel = self.normal_loads(&[self.loads.static_wheel_n(); AXLES], Some(curving));
        let alignment = [0.0; AXLES];
        let mut forces = [WheelsetForces::default(); AXLES];
        let steps = (LIMIT_S / self.dt_s).ceil() as usize;
        let window = (WINDOW_S / self.dt_s).ceil() as usize;
        let calm_steps = (CALM_S / self.dt_s).ceil() as usize;
        let mut calm = 0;
        let mut mean = Settled::default();
        for step in 0..steps {
            let a = self.accelerations(&q, &u, &alignment, &wheel, Some(curving), &mut forces);
            self.check_finite(&a, &q, &forces, None)?;
            let still = u.iter().all(|v| v.abs() < TOLERANCE);
            calm = if still { calm + 1 } else { 0 };
            if calm >= calm_steps {
                return Ok(Settled::of(&q, &forces, true));
            }
            if step + window >= steps {
                mean.add(&Settled::of(&q, &forces, false), 1.0 / window as f64);
            }
            self.advance(&mut q, &mut u, &a);
        }
        Ok(mean)
    }

    /// The alignment (m) and the vertical wheel load (N) under each wheelset.
    fn inputs(
        &self,
        geometry: &Geometry,
        loads: &WheelLoads,
        front_m: f64,
    ) -> ([f64; AXLES], [f64; AXLES]) {
        let mut alignment = [0.0; AXLES];
        let mut wheel = [0.0; AXLES];
        for axle in 0..AXLES {
            alignment[axle] = geometry.lateral(self.axle_x(front_m, axle)).value_m;
            wheel[axle] = loads.at(axle, front_m);
        }
        (alignment, wheel)
    }

    /// Appends one step to the histories.
    fn record_history(
        &self,
        h: &mut LateralHistories,
        t_s: f64,
        front_m: f64,
        forces: &[WheelsetForces; AXLES],
        q: &[f64; DOFS],
        u: &[f64; DOFS],
    ) {
        h.t_s.push(t_s);
        h.x_m.push(front_m);
        for (axle, f) in forces.iter().enumerate() {
            let s = TRACK + axle;
            h.lateral_force_n[axle].push(-f.lateral_n);
            h.left_force_n[axle].push(f.left_n);
            h.right_force_n[axle].push(f.right_n);
            h.offset_m[axle].push(f.offset_m);
            h.track_force_n[axle]
                .push(self.track.stiffness_n_per_m * q[s] + self.track.damping_n_s_per_m * u[s]);
        }
    }

    /// Semi-implicit Euler (`docs/numerics.md` §2): velocities first, then displacements with the new ones.
    fn advance(&self, q: &mut [f64; DOFS], u: &mut [f64; DOFS], a: &[f64; DOFS]) {
        for k in 0..DOFS {
            u[k] += a[k] * self.dt_s;
            q[k] += u[k] * self.dt_s;
        }
    }

    /// Stops on non-finite values or a wheelset that left the rails (offset beyond 0.1 m,
    /// ten times a flangeway), naming vehicle, speed, position and DOF.
    fn check_finite(
        &self,
        a: &[f64; DOFS],
        q: &[f64; DOFS],
        forces: &[WheelsetForces; AXLES],
        front_m: Option<f64>,
    ) -> Result<()> {
        // A pass names where its front axle was; the steady-curving solve has no position.
        // Built only for a message: this check runs at every step.
        let place = || match front_m {
            Some(x) => format!("front axle at x = {x:.2} m"),
            None => "in the steady-curving solve".to_string(),
        };
        const NAMES: [&str; DOFS] = [
            "wheelset 1 lateral",
            "wheelset 1 yaw",
            "wheelset 2 lateral",
            "wheelset 2 yaw",
            "body lateral",
            "body yaw",
            "track under wheelset 1",
            "track under wheelset 2",
        ];
        if let Some(k) = (0..DOFS).find(|&k| !(a[k].is_finite() && q[k].is_finite())) {
            return Err(Error::Numerics(format!(
                "lateral pass diverged: vehicle {}, {:.1} km/h, {}, {} not finite \
                 (displacement {:e}); reduce the lateral time step dt_s or check the vehicle data",
                self.name,
                self.speed_m_s * 3.6,
                place(),
                NAMES[k],
                q[k]
            )));
        }
        if let Some(axle) = (0..AXLES).find(|&axle| forces[axle].offset_m.abs() > 0.1) {
            return Err(Error::Numerics(format!(
                "lateral pass: vehicle {}, {:.1} km/h, {}: \
                 wheelset {} is {:.0} mm off the rails (flangeway {:.0} mm); the alignment is \
                 beyond what the model can run (derailment is not modelled)",
                self.name,
                self.speed_m_s * 3.6,
                place(),
                axle + 1,
                forces[axle].offset_m * 1e3,
                self.data.flangeway_clearance_m * 1e3
            )));
        }
        Ok(())
    }

    fn sleeper_table(&self, from_m: f64, to_m: f64) -> LateralSleeperLoads {
        let spacing = self.track.spacing_m;
        let offset = self.track.offset_m;
        let first = ((from_m - offset) / spacing).ceil() as i64;
        let last = ((to_m - offset) / spacing).floor() as i64;
        let count = (last - first + 1).max(0) as usize;
        LateralSleeperLoads {
            x_m: (0..count)
                .map(|i| offset + (first + i as i64) as f64 * spacing)
                .collect(),
            first_index: first,
            axles: AXLES,
            peak_lateral_n: vec![0.0; count * AXLES],
            vertical_at_peak_n: vec![self.sleeper_weight_n; count * AXLES],
            peak_wheelset_force_n: vec![0.0; count],
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn record_step(
        &self,
        forces: &[WheelsetForces; AXLES],
        q: &[f64; DOFS],
        u: &[f64; DOFS],
        wheel_n: &[f64; AXLES],
        front_m: f64,
        sleepers: &mut LateralSleeperLoads,
        result: &mut LateralResult,
    ) {
        let wheelbase = 2.0 * self.semi_wheelbase_m;
        for (axle, f) in forces.iter().enumerate() {
            result.peak_lateral_force_n[axle] =
                result.peak_lateral_force_n[axle].max(f.lateral_n.abs());
            result.peak_y_over_q[axle] = result.peak_y_over_q[axle].max(f.y_over_q);
            result.peak_offset_m[axle] = result.peak_offset_m[axle].max(f.offset_m.abs());
            result.flange_contact |= f.flange;
            result.wheel_unloaded |= f.unloaded;
            result.peak_utilisation = result.peak_utilisation.max(f.utilisation);
        }
        let count = sleepers.x_m.len() as i64;
        let first = sleepers.first_index;
        for (axle, force) in forces.iter().enumerate() {
            let x = front_m - wheelbase * axle as f64;
            let nearest = ((x - self.track.offset_m) / self.track.spacing_m).round() as i64 - first;
            if (0..count).contains(&nearest) {
                let slot = &mut sleepers.peak_wheelset_force_n[nearest as usize];
                *slot = slot.max(force.lateral_n.abs());
            }
            let s = TRACK + axle;
            let track_force =
                self.track.stiffness_n_per_m * q[s] + self.track.damping_n_s_per_m * u[s];
            // Only the positive lobe of the lateral line (|x − x_j| < 3π/(4β)): there the
            // sleeper is pushed the way the wheel pushes and the static vertical line loads it.
            // Beyond, the reversed forces are tiny and meet the vertical uplift zone, where
            // L/P would be a ratio of two near-zero forces [M].
            let lobe = 0.75 * std::f64::consts::PI / self.track.beta_per_m;
            self.track.influence.for_each(x, |index, weight| {
                let local = index - first;
                let sleeper_x = self.track.offset_m + index as f64 * self.track.spacing_m;
                if !(0..count).contains(&local) || (sleeper_x - x).abs() > lobe {
                    return;
                }
                // Within the lobe (1.6 m) only this axle's force reaches the sleeper: the
                // other axle is a wheelbase (6.3 m) away, where its line has decayed to e^-9.
                let lateral = track_force * weight;
                let k = local as usize * AXLES + axle;
                if lateral.abs() > sleepers.peak_lateral_n[k].abs() {
                    sleepers.peak_lateral_n[k] = lateral;
                    // The static line lifts sleepers between the axles slightly (negative
                    // share); ballast cannot pull, so the uplift is dropped [M].
                    sleepers.vertical_at_peak_n[k] = self.sleeper_weight_n
                        + self.vertical_share(index, front_m, wheel_n).max(0.0);
                }
            });
        }
    }

    /// Static Hetényi share of both axles' loads (two wheels each) at sleeper `index` (N).
    fn vertical_share(&self, index: i64, front_m: f64, wheel_n: &[f64; AXLES]) -> f64 {
        let wheelbase = 2.0 * self.semi_wheelbase_m;
        let mut total = 0.0;
        for (axle, &load) in wheel_n.iter().enumerate() {
            let x = front_m - wheelbase * axle as f64;
            self.vertical_line.for_each(x, |sleeper, weight| {
                if sleeper == index {
                    total += 2.0 * load * weight;
                }
            });
        }
        total
    }

    /// The linearised state matrix (16 × 16, [q; u]) about the centred wheelset at static
    /// loads, by central differences of the (then linear) equations of motion.
    pub fn state_matrix(&self) -> nalgebra::DMatrix<f64> {
        let linear = LateralPass {
            linear: true,
            ..self.clone()
        };
        let n = 2 * DOFS;
        let mut matrix = nalgebra::DMatrix::zeros(n, n);
        let wheel = [self.loads.static_wheel_n(); AXLES];
        let mut forces = [WheelsetForces::default(); AXLES];
        let evaluate = |state: &[f64], forces: &mut [WheelsetForces; AXLES]| {
            let mut q = [0.0; DOFS];
            let mut u = [0.0; DOFS];
            q.copy_from_slice(&state[..DOFS]);
            u.copy_from_slice(&state[DOFS..]);
            linear.accelerations(&q, &u, &[0.0; AXLES], &wheel, None, forces)
        };
        for column in 0..n {
            let step = if column < DOFS { 1e-7 } else { 1e-6 };
            let mut plus = vec![0.0; n];
            let mut minus = vec![0.0; n];
            plus[column] = step;
            minus[column] = -step;
            let a_plus = evaluate(&plus, &mut forces);
            let a_minus = evaluate(&minus, &mut forces);
            if column >= DOFS {
                matrix[(column - DOFS, column)] = 1.0;
            }
            for row in 0..DOFS {
                matrix[(DOFS + row, column)] = (a_plus[row] - a_minus[row]) / (2.0 * step);
            }
        }
        matrix
    }

    /// Mass-like weights of the DOFs (kg or kg m²), for naming modes by their energy share.
    pub fn dof_inertias(&self) -> [f64; DOFS] {
        let iw = self.data.wheelset_yaw_inertia_kg_m2;
        [
            self.wheelset_mass_kg,
            iw,
            self.wheelset_mass_kg,
            iw,
            self.body_mass_kg,
            self.data.body_yaw_inertia_kg_m2,
            self.track.mass_kg,
            self.track.mass_kg,
        ]
    }

    /// Klingel's kinematic wavelength 2π sqrt(r_0 l_0/λ) (m).
    pub fn klingel_wavelength_m(&self) -> f64 {
        2.0 * std::f64::consts::PI
            * (self.data.wheel_radius_m * self.data.semi_gauge_m / self.data.conicity).sqrt()
    }

    /// Running speed (m/s).
    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// The vehicle's name.
    pub fn vehicle_name(&self) -> &str {
        &self.name
    }

    /// The lumped lateral track.
    pub fn track(&self) -> &LateralTrack {
        &self.track
    }

    /// The wheelbase (m).
    pub fn wheelbase_m(&self) -> f64 {
        2.0 * self.semi_wheelbase_m
    }
}

/// A settled state on a fixed curve: displacements and contact results.
#[derive(Debug, Clone, Copy, Default)]
struct Settled {
    q: [f64; DOFS],
    /// Force of the rails on each wheelset (N, left positive).
    lateral_n: [f64; AXLES],
    offset_m: [f64; AXLES],
    flange: [bool; AXLES],
    /// Load moved from the left wheel to the right one (N).
    transfer_n: [f64; AXLES],
    converged: bool,
}

impl Settled {
    fn of(q: &[f64; DOFS], forces: &[WheelsetForces; AXLES], converged: bool) -> Settled {
        let mut settled = Settled {
            q: *q,
            converged,
            ..Settled::default()
        };
        for (axle, f) in forces.iter().enumerate() {
            settled.lateral_n[axle] = f.lateral_n;
            settled.offset_m[axle] = f.offset_m;
            settled.flange[axle] = f.flange;
            settled.transfer_n[axle] = f.transfer_n;
        }
        settled
    }

    /// Adds `weight` times `other` (the flange flags: any).
    fn add(&mut self, other: &Settled, weight: f64) {
        for k in 0..DOFS {
            self.q[k] += weight * other.q[k];
        }
        for axle in 0..AXLES {
            self.lateral_n[axle] += weight * other.lateral_n[axle];
            self.offset_m[axle] += weight * other.offset_m[axle];
            self.transfer_n[axle] += weight * other.transfer_n[axle];
            self.flange[axle] |= other.flange[axle];
        }
    }
}
