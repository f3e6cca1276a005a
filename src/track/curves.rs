//! The design horizontal geometry of the track: curvature and cant along the route
//! (docs/vehicle-models.md §11).
//!
//! A curve has a signed curvature k = 1/R (positive = curving left in the direction of running)
//! and a cant h (the outer rail's elevation over the inner one, mm at the edges). Clothoid
//! transitions change both linearly with position (the usual linear-cant-ramp clothoid,
//! Iwnicki's handbook ch. 3; EN 13803). The cant angle is φ = asin(h/e) over the rail-centre
//! spacing e = 1.5 m of standard gauge (EN 13803's basis), signed like k: a positive φ tilts the
//! track plane so that gravity pulls to the left.
//!
//! Owns the geometry and the curving kinematics of a point moving along it (equilibrium cant,
//! cant deficiency, uncompensated lateral acceleration); the forces are the lateral solver's.

use crate::error::{Error, Result};

/// Rail-centre spacing of standard gauge (m): the base of cant and cant deficiency in EN 13803
/// (equilibrium cant 11.8 V²/R mm with V in km/h, R in m).
pub const RAIL_CENTRES_M: f64 = 1.5;

/// Smallest radius of a curve (m): the design minimum of main lines and sidings the model is
/// meant for (EN 13803 allows 150 m on sidings); the coned tread cannot curve sharper.
pub const MIN_RADIUS_M: f64 = 150.0;

/// Largest cant (m): EN 13803's limit on ballasted track is 160-180 mm; 200 mm is the
/// largest any line uses.
pub const MAX_CANT_M: f64 = 0.2;

/// One curve: radius (signed), cant and transitions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Curve {
    /// Signed curvature 1/R (1/m): positive curving left; 0 straight.
    pub curvature_per_m: f64,
    /// Cant, the outer rail's elevation (m, >= 0).
    pub cant_m: f64,
    /// Clothoid length at the curve's entry and at its exit (m): curvature and cant rise from
    /// zero over the entry and fall back over the exit.
    pub entry_m: f64,
    /// Clothoid length at the exit (m).
    pub exit_m: f64,
}

impl Curve {
    /// A curve of signed radius `radius_m` (positive: left) and cant `cant_m`, with equal
    /// transitions `transition_m` at both ends.
    pub fn new(radius_m: f64, cant_m: f64, transition_m: f64) -> Curve {
        Curve {
            curvature_per_m: 1.0 / radius_m,
            cant_m,
            entry_m: transition_m,
            exit_m: transition_m,
        }
    }

    /// Checks radius, cant and the transitions against a curve of `length_m`; an error gives
    /// which value is wrong (0 radius, 1 cant, 2 transitions) and why.
    pub fn check(&self, length_m: f64) -> std::result::Result<(), (usize, String)> {
        let radius = 1.0 / self.curvature_per_m;
        if !(radius.is_finite() && radius.abs() >= MIN_RADIUS_M) {
            return Err((
                0,
                format!(
                    "{radius} m is out of range; allowed |R| >= {MIN_RADIUS_M} m (positive \
                     curving left, negative right)"
                ),
            ));
        }
        if !(self.cant_m.is_finite() && (0.0..=MAX_CANT_M).contains(&self.cant_m)) {
            return Err((
                1,
                format!(
                    "{} mm is out of range; allowed [0, {}] mm",
                    self.cant_m * 1e3,
                    MAX_CANT_M * 1e3
                ),
            ));
        }
        let fits = [self.entry_m, self.exit_m]
            .iter()
            .all(|t| t.is_finite() && *t >= 0.0)
            && self.entry_m + self.exit_m <= length_m + 1e-9;
        if !fits {
            return Err((
                2,
                format!(
                    "transitions of {} m and {} m must be >= 0 and fit in the curve's {length_m} m",
                    self.entry_m, self.exit_m
                ),
            ));
        }
        Ok(())
    }

    /// [`Curve::check`] with the values named `keys` (radius, cant, transition) after
    /// `context`: "{context}{key}: {why}".
    pub fn validate(&self, length_m: f64, context: &str, keys: [&str; 3]) -> Result<()> {
        self.check(length_m)
            .map_err(|(k, why)| Error::input(format!("{context}{}: {why}", keys[k])))
    }
}

/// The design geometry at one position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurvePoint {
    /// Signed curvature (1/m, positive left).
    pub curvature_per_m: f64,
    /// Its rate along the track, dk/dx (1/m²): nonzero in transitions.
    pub curvature_rate_per_m2: f64,
    /// Signed cant angle (rad): positive where gravity in the track plane pulls left.
    pub cant_rad: f64,
    /// Cant (m, >= 0).
    pub cant_m: f64,
}

impl CurvePoint {
    /// The lateral acceleration, in the track plane and left positive, the rails must supply to
    /// a body running at `speed_m_s`: v² k cos φ − g sin φ (m/s²).
    pub fn lateral_m_s2(&self, speed_m_s: f64, gravity_m_s2: f64) -> f64 {
        speed_m_s * speed_m_s * self.curvature_per_m * self.cant_rad.cos()
            - gravity_m_s2 * self.cant_rad.sin()
    }

    /// The track-plane normal load per unit weight, cos φ + v² k sin φ / g: what the rails of
    /// both sides carry together against the weight on straight track (1 there; 1/cos φ at the
    /// balancing speed, where v² k = g tan φ).
    pub fn normal_factor(&self, speed_m_s: f64, gravity_m_s2: f64) -> f64 {
        self.cant_rad.cos()
            + speed_m_s * speed_m_s * self.curvature_per_m * self.cant_rad.sin() / gravity_m_s2
    }

    /// The uncompensated lateral acceleration (m/s²): positive toward the outside of the curve
    /// (cant deficiency), negative toward the inside (cant excess); 0 on straight track.
    pub fn uncompensated_m_s2(&self, speed_m_s: f64, gravity_m_s2: f64) -> f64 {
        self.curvature_per_m.signum() * self.lateral_m_s2(speed_m_s, gravity_m_s2)
    }

    /// Cant deficiency (m, negative = cant excess): e v²/(g R) − h (EN 13803; 11.8 V²/R − h in
    /// mm with V in km/h).
    pub fn cant_deficiency_m(&self, speed_m_s: f64, gravity_m_s2: f64) -> f64 {
        if self.curvature_per_m == 0.0 {
            return 0.0;
        }
        RAIL_CENTRES_M * speed_m_s * speed_m_s * self.curvature_per_m.abs() / gravity_m_s2
            - self.cant_m
    }
}

/// A curve over route positions `start_m .. end_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvedStretch {
    /// Start of the entry clothoid (m along the route).
    pub start_m: f64,
    /// End of the exit clothoid (m along the route).
    pub end_m: f64,
    /// Its curvature, cant and transitions.
    pub curve: Curve,
}

/// The route's curves in order (straight between and outside them).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Layout {
    stretches: Vec<CurvedStretch>,
}

impl Layout {
    /// The layout of `stretches` (ordered, not overlapping; straight ones are dropped).
    pub fn new(stretches: Vec<CurvedStretch>) -> Result<Layout> {
        let stretches: Vec<CurvedStretch> = stretches
            .into_iter()
            .filter(|s| s.curve.curvature_per_m != 0.0)
            .collect();
        for (i, s) in stretches.iter().enumerate() {
            let ordered = s.end_m > s.start_m
                && i.checked_sub(1)
                    .is_none_or(|p| stretches[p].end_m <= s.start_m);
            if !ordered {
                return Err(Error::input(format!(
                    "curve {i} ({} m to {} m): curves must be ordered and not overlap",
                    s.start_m, s.end_m
                )));
            }
            s.curve.validate(
                s.end_m - s.start_m,
                &format!("curve {i}: "),
                ["radius", "cant", "transition"],
            )?;
        }
        Ok(Layout { stretches })
    }

    /// One curve over `start_m .. end_m`.
    pub fn single(start_m: f64, end_m: f64, curve: Curve) -> Result<Layout> {
        Layout::new(vec![CurvedStretch {
            start_m,
            end_m,
            curve,
        }])
    }

    /// The same layout with every position moved by `shift_m`.
    pub fn shifted(&self, shift_m: f64) -> Layout {
        Layout {
            stretches: self
                .stretches
                .iter()
                .map(|s| CurvedStretch {
                    start_m: s.start_m + shift_m,
                    end_m: s.end_m + shift_m,
                    curve: s.curve,
                })
                .collect(),
        }
    }

    /// True without curves (every point straight).
    pub fn is_straight(&self) -> bool {
        self.stretches.is_empty()
    }

    /// The curves.
    pub fn stretches(&self) -> &[CurvedStretch] {
        &self.stretches
    }

    /// The geometry at `x_m`: in a curve's body its full curvature and cant; in its
    /// transitions both ramp linearly from zero at the curve's ends.
    pub fn at(&self, x_m: f64) -> CurvePoint {
        let k = self.stretches.partition_point(|s| s.end_m <= x_m);
        let Some(s) = self.stretches.get(k).filter(|s| s.start_m <= x_m) else {
            return CurvePoint::default();
        };
        let c = &s.curve;
        let (into, left) = (x_m - s.start_m, s.end_m - x_m);
        // Share of the full curve and its rate along x (1/m).
        let (share, rate) = if into < c.entry_m {
            (into / c.entry_m, 1.0 / c.entry_m)
        } else if left < c.exit_m {
            (left / c.exit_m, -1.0 / c.exit_m)
        } else {
            (1.0, 0.0)
        };
        let cant_m = c.cant_m * share;
        CurvePoint {
            curvature_per_m: c.curvature_per_m * share,
            curvature_rate_per_m2: c.curvature_per_m * rate,
            cant_rad: c.curvature_per_m.signum() * (cant_m / RAIL_CENTRES_M).asin(),
            cant_m,
        }
    }

    /// The body of the curve holding `x_m` (its full curvature and cant), if any.
    pub fn full_curve_at(&self, x_m: f64) -> Option<CurvePoint> {
        let k = self.stretches.partition_point(|s| s.end_m <= x_m);
        let s = self.stretches.get(k).filter(|s| s.start_m <= x_m)?;
        let c = &s.curve;
        Some(CurvePoint {
            curvature_per_m: c.curvature_per_m,
            curvature_rate_per_m2: 0.0,
            cant_rad: c.curvature_per_m.signum() * (c.cant_m / RAIL_CENTRES_M).asin(),
            cant_m: c.cant_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transitions_ramp_curvature_and_cant_linearly() {
        let layout = Layout::single(100.0, 400.0, Curve::new(-500.0, 0.1, 50.0)).unwrap();
        assert_eq!(layout.at(99.0), CurvePoint::default());
        let entry = layout.at(125.0);
        assert!((entry.curvature_per_m + 0.5 / 500.0).abs() < 1e-15);
        assert!((entry.curvature_rate_per_m2 + 1.0 / 500.0 / 50.0).abs() < 1e-15);
        assert!((entry.cant_m - 0.05).abs() < 1e-15);
        // A right-hand curve tilts the plane so that gravity pulls right.
        assert!((entry.cant_rad + (0.05_f64 / 1.5).asin()).abs() < 1e-15);
        let body = layout.at(250.0);
        assert_eq!(body.curvature_rate_per_m2, 0.0);
        assert!((body.curvature_per_m + 1.0 / 500.0).abs() < 1e-15);
        assert!((layout.at(390.0).curvature_per_m + 0.2 / 500.0).abs() < 1e-15);
        assert_eq!(layout.at(400.0), CurvePoint::default());
    }

    #[test]
    fn cant_deficiency_follows_en_13803() {
        // 11.8 V²/R − h: 100 km/h on R = 1000 m with 80 mm cant gives 38 mm.
        let point = Layout::single(0.0, 10.0, Curve::new(1000.0, 0.08, 0.0))
            .unwrap()
            .at(5.0);
        let deficiency_mm = 1e3 * point.cant_deficiency_m(100.0 / 3.6, 9.81);
        assert!(
            (deficiency_mm - (11.8 * 1e4 / 1000.0 - 80.0)).abs() < 0.1,
            "{deficiency_mm}"
        );
        // a_q ≈ g I/e.
        let a_q = point.uncompensated_m_s2(100.0 / 3.6, 9.81);
        assert!(
            (a_q - 9.81 * deficiency_mm * 1e-3 / 1.5).abs() < 5e-3,
            "{a_q}"
        );
    }

    #[test]
    fn bad_curves_name_the_key_and_the_range() {
        let short = Curve::new(100.0, 0.05, 0.0);
        let message = short.validate(
            50.0,
            "row 1: ",
            ["curve_radius_m", "cant_mm", "transition_m"],
        );
        assert!(
            message
                .unwrap_err()
                .to_string()
                .contains("row 1: curve_radius_m: 100 m")
        );
        let cant = Curve::new(300.0, 0.25, 0.0).validate(50.0, "", ["r", "cant_mm", "t"]);
        assert!(cant.unwrap_err().to_string().contains("cant_mm: 250 mm"));
        let long = Curve::new(300.0, 0.1, 30.0).validate(50.0, "", ["r", "c", "transition_m"]);
        assert!(long.unwrap_err().to_string().contains("transition_m"));
    }
}
