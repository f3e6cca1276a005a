//! Typed flag values, parsed by clap while the command line is read (so a malformed value is
//! refused at once with exit 2, naming the flag and the allowed form), and the library enums
//! as clap value enums: one mapping table each, no mirror enums. The numeric ranges are in
//! `limits`; relations between values (a defect against the track length) are checked where
//! they meet.

use clap::ValueEnum;
use clap::builder::PossibleValue;

use crate::deterioration::ForceUpdates;
use crate::engine::Shard;
use crate::planner::BandChoice;
use crate::profile::welch::Window;
use crate::profile::{Amplitudes, Channel, DefectSpec};
use crate::psd::Band;
use crate::scenario;
use crate::solver::{BeamTheory, Integrator, SolverKind};
use crate::vehicle::Vehicle;
use crate::vehicle::modes::FrictionState;

/// Default wavelength band of generated and fitted profiles (m): EN 13848's D1 and D2
/// together, 1 to 70 m.
pub const DEFAULT_BAND_M: &str = "1:70";

/// `--band-m MIN:MAX` (m).
pub fn band(text: &str) -> Result<Band, String> {
    Band::parse(text).map_err(|e| e.to_string())
}

/// `--bands`: `en13848-5`, `uk-style` or a band file ending in `.toml`.
pub fn bands(text: &str) -> Result<BandChoice, String> {
    match text {
        "en13848-5" => Ok(BandChoice::En13848_5),
        "uk-style" => Ok(BandChoice::UkStyle),
        file if file.ends_with(".toml") => Ok(BandChoice::File(file.into())),
        _ => Err(
            "allowed en13848-5, uk-style (with a band file) or a band file ending in .toml".into(),
        ),
    }
}

/// `--alert-position`: where the EN 13848-5 alert limit lies in its range, `lower` (0),
/// `midpoint` (0.5), `upper` (1) or a fraction 0 to 1.
pub fn alert_position(text: &str) -> Result<f64, String> {
    let allowed = "allowed lower, midpoint, upper or a fraction 0 to 1";
    let position = match text.trim() {
        "lower" => 0.0,
        "midpoint" => 0.5,
        "upper" => 1.0,
        other => other.parse().map_err(|_| allowed.to_string())?,
    };
    if (0.0..=1.0).contains(&position) {
        Ok(position)
    } else {
        Err(allowed.into())
    }
}

/// `--shard K/N` (0 <= K < N) or `auto` (from the Slurm array variables when the run starts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardArg {
    Auto,
    Fixed(Shard),
}

impl ShardArg {
    /// The shard: `auto` reads the Slurm array variables from the environment.
    pub fn resolve(self) -> crate::Result<Shard> {
        match self {
            ShardArg::Fixed(shard) => Ok(shard),
            ShardArg::Auto => Shard::from_slurm(|name| std::env::var(name).ok()).map_err(|e| {
                crate::Error::input(format!("--shard auto: {e}; or give --shard K/N"))
            }),
        }
    }
}

/// Parses `--shard`.
pub fn shard(text: &str) -> Result<ShardArg, String> {
    if text == "auto" {
        return Ok(ShardArg::Auto);
    }
    let bad = || "give K/N with 0 <= K < N (e.g. 0/4), or auto".to_string();
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let index: u64 = k.trim().parse().map_err(|_| bad())?;
    let count: u64 = n.trim().parse().map_err(|_| bad())?;
    if count == 0 || index >= count {
        return Err(bad());
    }
    Ok(ShardArg::Fixed(Shard { index, count }))
}

/// `--traffic VEHICLE@SPEED_KMH:COUNT`: the vehicle loaded, the speed and the number of
/// vehicles over the whole run; `text` as given, for tables and messages.
#[derive(Debug, Clone, PartialEq)]
pub struct TrafficArg {
    pub text: String,
    pub vehicle: Vehicle,
    pub speed_kmh: f64,
    pub count: f64,
}

/// Train speeds the solvers take (km/h): 1 to 540 (150 m/s).
const SPEED_KMH: (f64, f64) = (1.0, 540.0);
/// Vehicles over a run: 0 to 1e10.
const MAX_VEHICLES: f64 = 1e10;

/// Parses `--traffic`.
pub fn traffic(text: &str) -> Result<TrafficArg, String> {
    let bad = || "give VEHICLE@SPEED_KMH:COUNT, e.g. hunt-freight-25t@96:200000".to_string();
    let (rest, count) = text.rsplit_once(':').ok_or_else(bad)?;
    let (vehicle, speed) = rest.rsplit_once('@').ok_or_else(bad)?;
    let speed_kmh: f64 = speed.parse().map_err(|_| bad())?;
    let count: f64 = count.parse().map_err(|_| bad())?;
    let (low, high) = SPEED_KMH;
    if !(speed_kmh.is_finite() && (low..=high).contains(&speed_kmh)) {
        return Err(format!(
            "speed {speed_kmh} km/h; allowed {low} to {high} km/h"
        ));
    }
    if !(count.is_finite() && (0.0..=MAX_VEHICLES).contains(&count)) {
        return Err(format!(
            "count {count}; allowed 0 to {MAX_VEHICLES:e} vehicles"
        ));
    }
    Ok(TrafficArg {
        text: text.to_string(),
        vehicle: Vehicle::load(vehicle).map_err(|e| e.to_string())?,
        speed_kmh,
        count,
    })
}

/// `--defect SHAPE:key=value,...`, with its text for messages.
#[derive(Debug, Clone, PartialEq)]
pub struct DefectArg {
    pub text: String,
    pub spec: DefectSpec,
}

/// Parses `--defect`.
pub fn defect(text: &str) -> Result<DefectArg, String> {
    Ok(DefectArg {
        text: text.to_string(),
        spec: DefectSpec::parse(text).map_err(|e| e.to_string())?,
    })
}

/// A library enum as a clap value enum: the variants and their names, one table per enum.
macro_rules! value_enum {
    ($type:ty { $($variant:path => $name:literal $(: $help:literal)?),+ $(,)? }) => {
        impl ValueEnum for $type {
            fn value_variants<'a>() -> &'a [Self] {
                &[$($variant),+]
            }

            fn to_possible_value(&self) -> Option<PossibleValue> {
                // A match, so a variant added to the library type without a name here fails
                // to compile.
                Some(match self {
                    $($variant => PossibleValue::new($name)$(.help($help))?),+
                })
            }
        }
    };
}

/// The track models by the names of `route.solver` (`scenario::solver_name`).
impl ValueEnum for SolverKind {
    fn value_variants<'a>() -> &'a [Self] {
        &scenario::SOLVERS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self {
            SolverKind::Lumped => "Hunt's equivalent lumped track under each wheel (fast)",
            SolverKind::Beam => {
                "Discretely supported rail on pads, sleepers and ballast (resolves sleeper passing)"
            }
        };
        Some(PossibleValue::new(scenario::solver_name(*self)).help(help))
    }
}

value_enum!(Integrator {
    Integrator::Fast => "fast":
        "The fast path: the step set by accuracy (docs/numerics.md §7, §11)",
    Integrator::Reference => "reference":
        "Today's scheme and step rule, unchanged: the reference the fast path is measured against",
});

value_enum!(ForceUpdates {
    ForceUpdates::Local => "local":
        "After work, passes only over a window around the changed sleepers (docs/settlement.md §9)",
    ForceUpdates::LocalPasses => "local-passes":
        "As local, with a pass after the last re-sizing of a tamped section too (docs/settlement.md §10): the reference its extrapolated forces are measured against",
    ForceUpdates::Full => "full":
        "After work, passes over the whole route: the reference the local updates are measured against",
});

value_enum!(BeamTheory {
    BeamTheory::Timoshenko => "timoshenko",
    BeamTheory::Euler => "euler",
});

value_enum!(FrictionState {
    FrictionState::Locked => "locked":
        "Friction dampers stuck: their series stiffness acts in parallel with the spring",
    FrictionState::Sliding => "sliding": "Friction dampers sliding: the spring alone",
});

value_enum!(Amplitudes {
    Amplitudes::Fixed => "fixed",
    Amplitudes::Rayleigh => "rayleigh",
});

value_enum!(Window {
    Window::Hann => "hann",
    Window::Hamming => "hamming",
    Window::Rectangular => "rectangular",
});

value_enum!(Channel {
    Channel::Vertical => "vertical",
    Channel::Lateral => "lateral",
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn malformed_values_are_refused_with_the_form() {
        assert!(band("1:2:3").unwrap_err().contains("MIN:MAX"));
        assert_eq!(band("1:70").unwrap(), Band::new(1.0, 70.0).unwrap());
        for bad in ["3/3", "1", "a/b", "0/0", "-1/2"] {
            assert!(shard(bad).unwrap_err().contains("K/N"), "{bad}");
        }
        assert_eq!(
            shard("1/4").unwrap(),
            ShardArg::Fixed(Shard { index: 1, count: 4 })
        );
        assert_eq!(shard("auto").unwrap(), ShardArg::Auto);
        assert!(
            traffic("hunt-freight-25t@1e-300:100")
                .unwrap_err()
                .contains("1 to 540 km/h")
        );
        assert!(
            traffic("hunt-freight-25t@96:1e300")
                .unwrap_err()
                .contains("0 to 1e10")
        );
        assert!(
            traffic("hunt-freight-25t")
                .unwrap_err()
                .contains("VEHICLE@SPEED_KMH:COUNT")
        );
        let t = traffic("hunt-freight-25t@96:2000").unwrap();
        assert_eq!((t.speed_kmh, t.count), (96.0, 2000.0));
        assert!(defect("dipped-weld:at_m").is_err());
        assert_eq!(bands("en13848-5").unwrap(), BandChoice::En13848_5);
        assert_eq!(bands("uk-style").unwrap(), BandChoice::UkStyle);
        assert_eq!(
            bands("mine.toml").unwrap(),
            BandChoice::File("mine.toml".into())
        );
        assert!(bands("mine.csv").unwrap_err().contains(".toml"));
        for (text, position) in [
            ("lower", 0.0),
            ("midpoint", 0.5),
            ("upper", 1.0),
            ("0.25", 0.25),
        ] {
            assert_eq!(alert_position(text).unwrap(), position, "{text}");
        }
        for bad in ["middle", "1.5", "-0.1", "NaN"] {
            assert!(
                alert_position(bad)
                    .unwrap_err()
                    .contains("lower, midpoint, upper"),
                "{bad}"
            );
        }
    }

    #[test]
    fn every_variant_has_its_name() {
        for (kind, name) in [(SolverKind::Lumped, "lumped"), (SolverKind::Beam, "beam")] {
            assert_eq!(SolverKind::from_str(name, false).unwrap(), kind);
        }
        assert_eq!(Window::value_variants().len(), 3);
        assert_eq!(
            Channel::from_str("lateral", false).unwrap(),
            Channel::Lateral
        );
    }
}
