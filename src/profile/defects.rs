//! Discrete track defects laid on top of the random profile: Hunt's dipped weld, Xiao's three
//! weld irregularities, the cusp-type dipped joint, rail-length periodic welds and joints, and
//! the lateral kink. Definitions follow `docs/irregularities.md` §10.
//!
//! Every shape is a rail-top elevation r(x) in metres, **up positive** (lateral shapes: a
//! lateral offset, positive to the left of the direction of travel). Each shape supplies its
//! value, slope and regular curvature analytically, plus its kinks (slope jumps) as separate
//! impulses, so a solver can sample geometry exactly at any x.
//!
//! This module knows nothing of PSDs, vehicles or files; the only randomness (periodic weld
//! angles) is drawn from a generator the caller passes in.

use std::f64::consts::PI;

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};

use crate::error::{Error, Result};

/// Which profile channel a defect belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Longitudinal level (rail-top elevation, up positive).
    Vertical,
    /// Alignment (lateral offset).
    Lateral,
}

/// A slope discontinuity: at `x_m` the slope jumps by `angle_rad` (slope right minus slope left).
/// In the curvature it is the impulse `angle_rad * delta(x - x_m)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kink {
    /// Position (m).
    pub x_m: f64,
    /// Slope jump (rad), right minus left.
    pub angle_rad: f64,
}

/// One concrete defect shape at one position, all lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub enum Defect {
    /// Hunt's dipped weld (Hunt 1986 §3.4, Fig 3.9): two parabolic approaches of length
    /// `length_m` each side, zero slope at their outer ends, meeting at the weld in a kink of
    /// total angle alpha. r(xi) = -d (1 - |xi|/l)^2 with depth d = alpha l / 4.
    /// Reading alpha as the total angle is the [M] choice of docs/irregularities.md §10.1.
    DippedWeld {
        /// Weld position (m).
        at_m: f64,
        /// Total kink angle alpha at the weld (rad).
        angle_rad: f64,
        /// Approach length l on each side (m).
        length_m: f64,
    },
    /// Xiao et al. (2010) eq. 35, compound weld irregularity (CWI): a 1 m long wave of depth
    /// `long_depth_m` with a short 1-cos wave of base `wavelength_m` and depth `depth_m` on top,
    /// the long wave frozen at its junction value under the short wave. Positive = convex.
    XiaoCompound {
        /// Weld position (m).
        at_m: f64,
        /// Base of the short wave (m).
        wavelength_m: f64,
        /// Depth of the short wave (m).
        depth_m: f64,
        /// Depth of the 1 m long wave (m).
        long_depth_m: f64,
    },
    /// Xiao et al. (2010) single weld irregularity (SWI): one 1-cos bump of base `wavelength_m`
    /// and height `depth_m` centred on the weld (positive convex, negative a dip).
    XiaoSingle {
        /// Weld position (m).
        at_m: f64,
        /// Base of the bump (m).
        wavelength_m: f64,
        /// Height of the bump (m; negative for a dip).
        depth_m: f64,
    },
    /// Xiao et al. (2010) eq. 36, step irregularity (TSI) of height `height_m` over `length_m`.
    /// Default (`printed = false`): docs/irregularities.md §10.2's smooth half-cosine ramp over the
    /// full length, centred on the weld [M]. `printed = true`: eq. 36 as printed, rising over
    /// only l/2 and ending in a kink at the weld. The step persists beyond the ramp.
    XiaoStep {
        /// Weld position (m).
        at_m: f64,
        /// Ramp length (m).
        length_m: f64,
        /// Step height (m).
        height_m: f64,
        /// Eq. 36 as printed instead of the smooth ramp.
        printed: bool,
    },
    /// Cusp-type dipped joint after Kabo, Nielsen & Ekberg (2006):
    /// r(xi) = -d [1 - sin(pi |xi| / w)] for |xi| <= w/2, kink 2 pi d / w at the joint.
    Cusp {
        /// Joint position (m).
        at_m: f64,
        /// Depth d at the joint (m).
        depth_m: f64,
        /// Total width w (m).
        width_m: f64,
    },
    /// Lateral kink (Hunt §4.8): alignment y = alpha (x - x_k) after the kink. With
    /// `return_after_m`, a second kink of -alpha that distance further on ("kink and return").
    LateralKink {
        /// Kink position (m).
        at_m: f64,
        /// Change of direction alpha (rad).
        angle_rad: f64,
        /// Distance to the returning kink (m); none for a single kink.
        return_after_m: Option<f64>,
    },
}

/// Value, slope and regular curvature of a shape at one point.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Local {
    /// Value (m).
    pub value: f64,
    /// Slope (rad).
    pub slope: f64,
    /// Regular curvature (1/m), kinks excluded.
    pub curvature: f64,
}

impl Defect {
    /// The channel the defect acts on.
    pub fn channel(&self) -> Channel {
        match self {
            Defect::LateralKink { .. } => Channel::Lateral,
            _ => Channel::Vertical,
        }
    }

    /// Interval outside which the shape has zero slope and zero curvature. Its value there is
    /// zero before the interval and `persistent_offset()` after it.
    pub fn support(&self) -> (f64, f64) {
        match *self {
            Defect::DippedWeld { at_m, length_m, .. } => (at_m - length_m, at_m + length_m),
            Defect::XiaoCompound { at_m, .. } => (at_m - 0.5, at_m + 0.5),
            Defect::XiaoSingle {
                at_m, wavelength_m, ..
            } => (at_m - wavelength_m / 2.0, at_m + wavelength_m / 2.0),
            Defect::XiaoStep {
                at_m,
                length_m,
                printed,
                ..
            } => {
                let end = if printed { at_m } else { at_m + length_m / 2.0 };
                (at_m - length_m / 2.0, end)
            }
            Defect::Cusp { at_m, width_m, .. } => (at_m - width_m / 2.0, at_m + width_m / 2.0),
            Defect::LateralKink {
                at_m,
                return_after_m,
                ..
            } => (at_m, at_m + return_after_m.unwrap_or(f64::INFINITY)),
        }
    }

    /// Shortest length over which the shape changes (m): the short wave of a Xiao weld, a
    /// ramp, a cusp width, a weld approach; infinite for a lateral kink (no vertical shape).
    pub fn feature_length_m(&self) -> f64 {
        match *self {
            Defect::DippedWeld { length_m, .. } => length_m,
            Defect::XiaoCompound { wavelength_m, .. } | Defect::XiaoSingle { wavelength_m, .. } => {
                wavelength_m
            }
            Defect::XiaoStep { length_m, .. } => length_m,
            Defect::Cusp { width_m, .. } => width_m,
            Defect::LateralKink { .. } => f64::INFINITY,
        }
    }

    /// The value the shape keeps after its support (a step height, a kink's offset); zero for
    /// shapes that return to the datum. Infinite supports have no after-value.
    pub fn persistent_offset(&self) -> f64 {
        match *self {
            Defect::XiaoStep { height_m, .. } => height_m,
            Defect::LateralKink {
                angle_rad,
                return_after_m: Some(distance),
                ..
            } => angle_rad * distance,
            _ => 0.0,
        }
    }

    /// Slope discontinuities of the shape.
    pub fn kinks(&self) -> Vec<Kink> {
        let kink = |x_m, angle_rad| Kink { x_m, angle_rad };
        match *self {
            Defect::DippedWeld {
                at_m, angle_rad, ..
            } => vec![kink(at_m, angle_rad)],
            Defect::XiaoCompound {
                at_m,
                wavelength_m,
                long_depth_m,
                ..
            } => {
                let jump = -PI * long_depth_m * (PI * wavelength_m).sin();
                vec![
                    kink(at_m - wavelength_m / 2.0, jump),
                    kink(at_m + wavelength_m / 2.0, jump),
                ]
            }
            Defect::XiaoSingle { .. } => Vec::new(),
            Defect::XiaoStep {
                at_m,
                length_m,
                height_m,
                printed,
            } => {
                if printed {
                    vec![kink(at_m, -PI * height_m / length_m)]
                } else {
                    Vec::new()
                }
            }
            Defect::Cusp {
                at_m,
                depth_m,
                width_m,
            } => vec![kink(at_m, 2.0 * PI * depth_m / width_m)],
            Defect::LateralKink {
                at_m,
                angle_rad,
                return_after_m,
            } => {
                let mut kinks = vec![kink(at_m, angle_rad)];
                if let Some(distance) = return_after_m {
                    kinks.push(kink(at_m + distance, -angle_rad));
                }
                kinks
            }
        }
    }

    /// Value, slope and regular curvature (kink impulses excluded) at `x_m`.
    pub fn local(&self, x_m: f64) -> Local {
        let (start, end) = self.support();
        if x_m < start {
            return Local::default();
        }
        if x_m > end {
            return Local {
                value: self.persistent_offset(),
                ..Local::default()
            };
        }
        match *self {
            Defect::DippedWeld {
                at_m,
                angle_rad,
                length_m,
            } => {
                let depth = angle_rad * length_m / 4.0;
                let xi = x_m - at_m;
                let rest = 1.0 - xi.abs() / length_m;
                Local {
                    value: -depth * rest * rest,
                    slope: 2.0 * depth * rest / length_m * xi.signum(),
                    curvature: -2.0 * depth / (length_m * length_m),
                }
            }
            Defect::XiaoCompound {
                at_m,
                wavelength_m,
                depth_m,
                long_depth_m,
            } => xiao_compound(x_m - at_m + 0.5, wavelength_m, depth_m, long_depth_m),
            Defect::XiaoSingle {
                at_m,
                wavelength_m,
                depth_m,
            } => raised_cosine(x_m - at_m + wavelength_m / 2.0, wavelength_m, depth_m),
            Defect::XiaoStep {
                at_m,
                length_m,
                height_m,
                printed,
            } => {
                let s = x_m - (at_m - length_m / 2.0);
                if printed {
                    // h [1 - cos(pi s / l)] for 0 <= s < l/2 (eq. 36 as printed).
                    let phase = PI * s / length_m;
                    Local {
                        value: height_m * (1.0 - phase.cos()),
                        slope: height_m * PI / length_m * phase.sin(),
                        curvature: height_m * (PI / length_m).powi(2) * phase.cos(),
                    }
                } else {
                    let phase = PI * s / length_m;
                    Local {
                        value: 0.5 * height_m * (1.0 - phase.cos()),
                        slope: 0.5 * height_m * PI / length_m * phase.sin(),
                        curvature: 0.5 * height_m * (PI / length_m).powi(2) * phase.cos(),
                    }
                }
            }
            Defect::Cusp {
                at_m,
                depth_m,
                width_m,
            } => {
                let xi = x_m - at_m;
                let phase = PI * xi.abs() / width_m;
                Local {
                    value: -depth_m * (1.0 - phase.sin()),
                    slope: depth_m * PI / width_m * phase.cos() * xi.signum(),
                    curvature: -depth_m * (PI / width_m).powi(2) * phase.sin(),
                }
            }
            Defect::LateralKink {
                at_m, angle_rad, ..
            } => Local {
                value: angle_rad * (x_m - at_m),
                slope: angle_rad,
                curvature: 0.0,
            },
        }
    }

    /// Value (m) at `x_m`.
    pub fn value(&self, x_m: f64) -> f64 {
        self.local(x_m).value
    }

    /// Largest depth or height of the shape (m), for reports and validation.
    pub fn peak_m(&self) -> f64 {
        match *self {
            Defect::DippedWeld {
                angle_rad,
                length_m,
                ..
            } => angle_rad * length_m / 4.0,
            Defect::XiaoCompound {
                wavelength_m,
                depth_m,
                long_depth_m,
                ..
            } => depth_m + 0.5 * long_depth_m * (1.0 + (PI * wavelength_m).cos()),
            Defect::XiaoSingle { depth_m, .. } => depth_m,
            Defect::XiaoStep { height_m, .. } => height_m,
            Defect::Cusp { depth_m, .. } => depth_m,
            Defect::LateralKink { .. } => f64::NAN,
        }
    }
}

/// One 1-cos bump of base `base` and height `height`, s measured from its start.
fn raised_cosine(s: f64, base: f64, height: f64) -> Local {
    let phase = 2.0 * PI * s / base;
    Local {
        value: 0.5 * height * (1.0 - phase.cos()),
        slope: height * PI / base * phase.sin(),
        curvature: 2.0 * height * (PI / base).powi(2) * phase.cos(),
    }
}

/// Xiao eq. 35 with s in [0, 1] m measured from the window start (weld at s = 0.5).
fn xiao_compound(s: f64, wavelength: f64, depth: f64, long_depth: f64) -> Local {
    let a = (1.0 - wavelength) / 2.0;
    let b = (1.0 + wavelength) / 2.0;
    if s < a || s > b {
        raised_cosine(s, 1.0, long_depth)
    } else {
        let mut short = raised_cosine(s - a, wavelength, depth);
        short.value += 0.5 * long_depth * (1.0 - (PI * (1.0 - wavelength)).cos());
        short
    }
}

/// Shapes whose size is drawn per weld: rail-length periodic welds or joints (Hunt §2.5).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicDefects {
    /// Spacing between welds or joints (18.3 m for 60 ft BR rails).
    pub every_m: f64,
    /// Position of the first weld.
    pub first_m: f64,
    /// Mean and standard deviation of the kink angle (normal, truncated at zero by redrawing).
    pub angle_mean_rad: f64,
    /// Standard deviation of the kink angle (rad).
    pub angle_sd_rad: f64,
    /// Approach length each side (weld) or total width (joint).
    pub length_m: f64,
    /// Uniform random position jitter of each weld, +- this value.
    pub jitter_m: f64,
    /// Dipped welds (Hunt shape) or cusp-type joints.
    pub joints: bool,
}

/// Defect positions (`at_m`, `first_m`) lie within ±1000 km, the longest route or profile.
pub const MAX_OFFSET_M: f64 = 1e6;

/// A defect as specified by a user: either one concrete shape, or a periodic family whose
/// sizes are drawn from the realisation's random stream.
#[derive(Debug, Clone, PartialEq)]
pub enum DefectSpec {
    /// One defect as given.
    Single(Defect),
    /// Welds or joints at regular spacing with drawn angles.
    Periodic(PeriodicDefects),
}

/// Default `length_m` of periodic welds (each approach) and joints (total width) [L]: the
/// reference gives no length for a population of welds ("a few metres" at most; Hunt's 4.5 m is
/// his most severe case) and 1 m is the Kabo joint width; a user should set it from measurements.
pub const DEFAULT_PERIODIC_LENGTH_M: f64 = 1.0;

/// Names of every shape, as accepted by `SHAPE:key=value,...`.
pub const SHAPE_NAMES: &[&str] = &[
    "dipped-weld",
    "xiao-cwi",
    "xiao-swi",
    "xiao-tsi",
    "xiao-tsi-printed",
    "cusp",
    "periodic-welds",
    "periodic-joints",
    "lateral-kink",
];

impl DefectSpec {
    /// Parses the command-line form `SHAPE:key=value,...`, e.g.
    /// `dipped-weld:angle_mrad=10,length_m=4.5,at_m=50`.
    pub fn parse(text: &str) -> Result<DefectSpec> {
        let (shape, rest) = text.split_once(':').unwrap_or((text, ""));
        let mut pairs = Vec::new();
        for item in rest.split(',').filter(|item| !item.trim().is_empty()) {
            let (key, value) = item.split_once('=').ok_or_else(|| {
                Error::input(format!(
                    "defect '{text}': '{item}' is not key=value (e.g. at_m=50)"
                ))
            })?;
            let number: f64 = value.trim().parse().map_err(|_| {
                Error::input(format!(
                    "defect '{text}': value of '{}' is '{}', not a number",
                    key.trim(),
                    value.trim()
                ))
            })?;
            pairs.push((key.trim().to_string(), number));
        }
        DefectSpec::from_pairs(shape.trim(), &pairs, &format!("defect '{text}'"))
    }

    /// Builds a spec from a shape name and numeric parameters (shared by the CLI and scenario
    /// files). `context` names where the values came from, for error messages.
    pub fn from_pairs(shape: &str, pairs: &[(String, f64)], context: &str) -> Result<DefectSpec> {
        let mut params = Params::new(pairs, context, shape)?;
        let spec = match shape {
            "dipped-weld" => DefectSpec::Single(Defect::DippedWeld {
                at_m: params.required("at_m", -MAX_OFFSET_M, MAX_OFFSET_M)?,
                angle_rad: 1e-3 * params.required("angle_mrad", 0.0, 100.0)?,
                length_m: params.required("length_m", 0.05, 50.0)?,
            }),
            "xiao-cwi" => {
                let depth_mm = params.required("depth_mm", -50.0, 50.0)?;
                let default_long = 0.1 * depth_mm.signum();
                DefectSpec::Single(Defect::XiaoCompound {
                    at_m: params.required("at_m", -MAX_OFFSET_M, MAX_OFFSET_M)?,
                    wavelength_m: params.required_open("wavelength_m", 0.0, 1.0)?,
                    depth_m: 1e-3 * depth_mm,
                    long_depth_m: 1e-3
                        * params.optional("long_depth_mm", default_long, -50.0, 50.0)?,
                })
            }
            "xiao-swi" => DefectSpec::Single(Defect::XiaoSingle {
                at_m: params.required("at_m", -MAX_OFFSET_M, MAX_OFFSET_M)?,
                wavelength_m: params.required_open("wavelength_m", 0.0, 100.0)?,
                depth_m: 1e-3 * params.required("depth_mm", -50.0, 50.0)?,
            }),
            "xiao-tsi" | "xiao-tsi-printed" => DefectSpec::Single(Defect::XiaoStep {
                at_m: params.required("at_m", -MAX_OFFSET_M, MAX_OFFSET_M)?,
                length_m: params.required_open("wavelength_m", 0.0, 1.0)?,
                height_m: 1e-3 * params.required("depth_mm", -50.0, 50.0)?,
                printed: shape == "xiao-tsi-printed",
            }),
            "cusp" => DefectSpec::Single(Defect::Cusp {
                at_m: params.required("at_m", -MAX_OFFSET_M, MAX_OFFSET_M)?,
                depth_m: 1e-3 * params.required("depth_mm", -100.0, 100.0)?,
                width_m: params.required_open("length_m", 0.0, 50.0)?,
            }),
            "periodic-welds" | "periodic-joints" => {
                let every_m = params.required("every_m", 1.0, 1e4)?;
                let joints = shape == "periodic-joints";
                let length_m =
                    params.optional("length_m", DEFAULT_PERIODIC_LENGTH_M, 0.05, 50.0)?;
                let reach = if joints { length_m / 2.0 } else { length_m };
                if 2.0 * reach > every_m {
                    return Err(Error::input(format!(
                        "{context}: length_m = {length_m} makes neighbouring {shape} overlap; \
                         it must be at most {} for every_m = {every_m}",
                        if joints { every_m } else { every_m / 2.0 }
                    )));
                }
                DefectSpec::Periodic(PeriodicDefects {
                    every_m,
                    first_m: params.optional(
                        "first_m",
                        every_m / 2.0,
                        -MAX_OFFSET_M,
                        MAX_OFFSET_M,
                    )?,
                    angle_mean_rad: 1e-3 * params.required("angle_mrad_mean", 0.0, 100.0)?,
                    angle_sd_rad: 1e-3 * params.optional("angle_mrad_sd", 0.0, 0.0, 100.0)?,
                    length_m,
                    jitter_m: params.optional("jitter_m", 0.0, 0.0, every_m / 4.0)?,
                    joints,
                })
            }
            "lateral-kink" => {
                let return_after = params.optional("return_m", 0.0, 0.0, 1e5)?;
                DefectSpec::Single(Defect::LateralKink {
                    at_m: params.required("at_m", -MAX_OFFSET_M, MAX_OFFSET_M)?,
                    angle_rad: 1e-3 * params.required("angle_mrad", -100.0, 100.0)?,
                    return_after_m: (return_after > 0.0).then_some(return_after),
                })
            }
            other => {
                return Err(Error::input(format!(
                    "{context}: unknown defect shape '{other}'; known shapes: {}",
                    SHAPE_NAMES.join(", ")
                )));
            }
        };
        params.finish()?;
        Ok(spec)
    }

    /// Where on a track of `length_m` from 0 this spec acts: `None` if nowhere (a defect whose
    /// support misses the track, or a periodic family with no member on it), else the first
    /// position.
    pub fn first_on_track(&self, length_m: f64) -> Option<f64> {
        match self {
            DefectSpec::Single(defect) => {
                let (start, end) = defect.support();
                let at = match *defect {
                    Defect::DippedWeld { at_m, .. }
                    | Defect::XiaoCompound { at_m, .. }
                    | Defect::XiaoSingle { at_m, .. }
                    | Defect::XiaoStep { at_m, .. }
                    | Defect::Cusp { at_m, .. }
                    | Defect::LateralKink { at_m, .. } => at_m,
                };
                (end >= 0.0 && start <= length_m).then_some(at)
            }
            DefectSpec::Periodic(family) => {
                let first = family.first_index() as f64 * family.every_m + family.first_m;
                (first <= length_m + family.jitter_m).then_some(first)
            }
        }
    }

    /// Turns the spec into concrete defects over a profile of `length_m`, drawing random sizes
    /// from `rng` (only periodic families draw).
    pub fn realise<R: Rng + ?Sized>(&self, length_m: f64, rng: &mut R) -> Vec<Defect> {
        match self {
            DefectSpec::Single(defect) => vec![defect.clone()],
            DefectSpec::Periodic(family) => family.realise(length_m, rng),
        }
    }
}

impl PeriodicDefects {
    /// Index of the first member that can lie at x >= 0 (members before it are never kept, so
    /// a far negative `first_m` costs no loop).
    fn first_index(&self) -> u64 {
        ((-self.first_m - self.jitter_m) / self.every_m)
            .floor()
            .max(0.0) as u64
    }

    fn realise<R: Rng + ?Sized>(&self, length_m: f64, rng: &mut R) -> Vec<Defect> {
        let angle = Normal::new(self.angle_mean_rad, self.angle_sd_rad.max(0.0))
            .expect("standard deviation validated as non-negative");
        let mut defects = Vec::new();
        let mut index = self.first_index();
        loop {
            let nominal = self.first_m + index as f64 * self.every_m;
            if nominal > length_m {
                break;
            }
            index += 1;
            // Draw angle and jitter for every weld, in order, so a weld's size does not depend
            // on whether its neighbours were kept.
            let mut alpha = angle.sample(rng);
            let mut tries = 0;
            while alpha < 0.0 && tries < 64 {
                alpha = angle.sample(rng);
                tries += 1;
            }
            let alpha = alpha.max(0.0);
            let jitter = if self.jitter_m > 0.0 {
                rng.random_range(-self.jitter_m..=self.jitter_m)
            } else {
                0.0
            };
            let at_m = nominal + jitter;
            if at_m < 0.0 || alpha == 0.0 {
                continue;
            }
            defects.push(if self.joints {
                Defect::Cusp {
                    at_m,
                    depth_m: alpha * self.length_m / (2.0 * PI),
                    width_m: self.length_m,
                }
            } else {
                Defect::DippedWeld {
                    at_m,
                    angle_rad: alpha,
                    length_m: self.length_m,
                }
            });
        }
        defects
    }
}

/// Keyed numeric parameters with range checks and a check that none is left unused.
struct Params<'a> {
    pairs: Vec<(String, f64, bool)>,
    context: &'a str,
    shape: &'a str,
}

impl<'a> Params<'a> {
    fn new(pairs: &[(String, f64)], context: &'a str, shape: &'a str) -> Result<Self> {
        for (i, (key, value)) in pairs.iter().enumerate() {
            if !value.is_finite() {
                return Err(Error::input(format!(
                    "{context}: {key} = {value} is not a finite number"
                )));
            }
            if pairs[..i].iter().any(|(other, _)| other == key) {
                return Err(Error::input(format!("{context}: {key} is given twice")));
            }
        }
        Ok(Params {
            pairs: pairs.iter().map(|(k, v)| (k.clone(), *v, false)).collect(),
            context,
            shape,
        })
    }

    fn take(&mut self, key: &str) -> Option<f64> {
        self.pairs
            .iter_mut()
            .find(|(k, _, _)| k == key)
            .map(|(_, value, used)| {
                *used = true;
                *value
            })
    }

    fn check(&self, key: &str, value: f64, min: f64, max: f64, open_min: bool) -> Result<f64> {
        let below = if open_min { value <= min } else { value < min };
        if below || value > max {
            let low = if open_min { "(" } else { "[" };
            let range = match (min == f64::MIN, max == f64::MAX) {
                (true, true) => "any finite value".to_string(),
                _ => format!("{low}{min}, {max}]"),
            };
            return Err(Error::input(format!(
                "{}: {} = {} is out of range for {}; allowed {}",
                self.context, key, value, self.shape, range
            )));
        }
        Ok(value)
    }

    fn required(&mut self, key: &str, min: f64, max: f64) -> Result<f64> {
        let value = self.take(key).ok_or_else(|| self.missing(key))?;
        self.check(key, value, min, max, false)
    }

    fn required_open(&mut self, key: &str, min: f64, max: f64) -> Result<f64> {
        let value = self.take(key).ok_or_else(|| self.missing(key))?;
        self.check(key, value, min, max, true)
    }

    fn optional(&mut self, key: &str, default: f64, min: f64, max: f64) -> Result<f64> {
        match self.take(key) {
            Some(value) => self.check(key, value, min, max, false),
            None => Ok(default),
        }
    }

    fn missing(&self, key: &str) -> Error {
        Error::input(format!("{}: {} needs {}", self.context, self.shape, key))
    }

    fn finish(self) -> Result<()> {
        let unused: Vec<&str> = self
            .pairs
            .iter()
            .filter(|(_, _, used)| !used)
            .map(|(k, _, _)| k.as_str())
            .collect();
        if unused.is_empty() {
            Ok(())
        } else {
            Err(Error::input(format!(
                "{}: unknown key(s) {} for {}",
                self.context,
                unused.join(", "),
                self.shape
            )))
        }
    }
}
