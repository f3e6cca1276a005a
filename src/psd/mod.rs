//! Spatial power spectral densities of track irregularity: the built-in families of
//! `docs/irregularities.md` (Hunt, FRA, ORE B176, China TB/T 3352, SNCF), tabulated
//! PSDs, user-parameterised PSD files (TOML), wavenumber units and exact or numerical band
//! integrals.
//!
//! All densities are one-sided (variance = integral over positive wavenumbers only). Depends on
//! nothing else in the crate but the error type; file reading is done by `output`.

mod models;
mod quadrature;
mod units;

pub use models::{
    FRA_ALIGNMENT_A, FRA_VERTICAL_A, Fra, German, HuntLateral, HuntVertical, PiecewisePower, Psd,
    Sncf, Tabulated, china_alignment, china_vertical, hunt_lateral_cap_m,
};
pub use quadrature::integrate_log;
pub use units::{Band, CyclesPerMetre, RadPerMetre};

use crate::error::{Error, Result};

/// A built-in PSD: its stable name, what it is and where it comes from.
#[derive(Debug, Clone)]
pub struct Entry {
    /// Stable name used in scenarios and on the command line.
    pub name: String,
    /// One line on what the spectrum describes.
    pub description: String,
    /// Where its equation and values come from.
    pub source: &'static str,
    /// Wavelength range the source calls valid (m), for guidance.
    pub valid_m: (f64, f64),
    /// The spectrum itself.
    pub psd: Psd,
}

const HUNT: &str = "Hunt 1986, eq. 2.22 / after eq. 2.26 (docs/irregularities.md §2-3)";
const FRA: &str =
    "FRA classes, Hamid & Yang 1981; Garg & Dukkipati 1984 (docs/irregularities.md §4); k = 0.25";
const GERMAN: &str = "ORE/ERRI B176 (docs/irregularities.md §5); treated as one-sided";
const CHINA: &str = "China TB/T 3352-2014 ballastless track (docs/irregularities.md §6)";
const SNCF: &str = "SNCF via TTB-2D (Cantero 2022) citing Berawi (docs/irregularities.md §7) [M]";

/// Every built-in PSD, in a stable order.
pub fn catalogue() -> Vec<Entry> {
    let mut entries = vec![
        Entry {
            name: "hunt-vertical".into(),
            description: "Hunt's fitted vertical PSD of BR track (random component)".into(),
            source: HUNT,
            valid_m: (0.2, 70.0),
            psd: Psd::HuntVertical(HuntVertical::default()),
        },
        Entry {
            name: "hunt-lateral".into(),
            description:
                "Hunt's lateral PSD, reading B; cap the band (2 mm rms from 1 m needs ~31 m)".into(),
            source: HUNT,
            valid_m: (1.0, 31.0),
            psd: Psd::HuntLateral(HuntLateral::default()),
        },
    ];
    for class in 1..=6 {
        for (channel, table) in [("vertical", FRA_VERTICAL_A), ("alignment", FRA_ALIGNMENT_A)] {
            entries.push(Entry {
                name: format!("fra-{class}-{channel}"),
                description: format!("FRA class {class} {channel} (class 6 is the best track)"),
                source: FRA,
                valid_m: (1.524, 304.8),
                psd: Psd::Fra(Fra {
                    a_cm2_rad_per_m: table[class - 1],
                    omega_c_rad_per_m: 0.8245,
                    k: 0.25,
                }),
            });
        }
    }
    for (level, vertical, alignment) in [("low", 4.032e-7, 2.119e-7), ("high", 1.080e-6, 6.125e-7)]
    {
        for (channel, a) in [("vertical", vertical), ("alignment", alignment)] {
            entries.push(Entry {
                name: format!("german-{level}-{channel}"),
                description: format!("ORE B176 {level} disturbance, {channel}"),
                source: GERMAN,
                valid_m: (1.0, 120.0),
                psd: Psd::German(German {
                    a_m2_rad_per_m: a,
                    omega_c_rad_per_m: 0.8246,
                    omega_r_rad_per_m: 0.0206,
                }),
            });
        }
    }
    entries.push(Entry {
        name: "china-vertical".into(),
        description: "China high-speed ballastless track, longitudinal level".into(),
        source: CHINA,
        valid_m: (2.0, 200.0),
        psd: Psd::PiecewisePower(china_vertical()),
    });
    entries.push(Entry {
        name: "china-alignment".into(),
        description: "China high-speed ballastless track, alignment".into(),
        source: CHINA,
        valid_m: (2.0, 200.0),
        psd: Psd::PiecewisePower(china_alignment()),
    });
    for (quality, factor) in [("good", 0.509), ("poor", 1.790)] {
        entries.push(Entry {
            name: format!("sncf-{quality}"),
            description: format!("SNCF {quality} track, vertical"),
            source: SNCF,
            valid_m: (2.0, 40.0),
            psd: Psd::Sncf(Sncf {
                a_m2_per_cycle_per_m: factor * 308e-6,
                n0_cycles_per_m: 0.0489,
            }),
        });
    }
    entries
}

/// The built-in PSD called `name`, if any.
pub fn builtin(name: &str) -> Option<Psd> {
    catalogue()
        .into_iter()
        .find(|entry| entry.name == name)
        .map(|entry| entry.psd)
}

/// Names of all built-in PSDs.
pub fn builtin_names() -> Vec<String> {
    catalogue().into_iter().map(|entry| entry.name).collect()
}

/// A parameterised PSD as written in a TOML file (`family = "..."` plus the family's fields).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(tag = "family", rename_all = "kebab-case")]
enum FileFamily {
    HuntVertical(HuntVertical),
    HuntLateral(HuntLateral),
    Fra(Fra),
    German(German),
    PiecewisePower(PiecewisePower),
    Sncf(Sncf),
}

/// Keys a PSD file may carry besides the family's parameters.
const DESCRIPTIVE_KEYS: [&str; 3] = ["name", "source", "fit"];

/// Reads a PSD from TOML text: `family` names one of hunt-vertical, hunt-lateral, fra, german,
/// piecewise-power, sncf; the other keys are that family's parameters (unknown keys are errors).
/// `name`, `source` and a `[fit]` table (written by `trackdet fit`) are allowed and ignored.
pub fn from_toml(text: &str, context: &str) -> Result<Psd> {
    let mut table: toml::Table = toml::from_str(text)
        .map_err(|e| Error::input(format!("{context}: not valid TOML: {e}")))?;
    // A fit record whose standard errors are not finite means the parameters were not
    // determined by the data: refuse it rather than synthesise from it.
    if let Some(errors) = table
        .get("fit")
        .and_then(|fit| fit.get("standard_errors"))
        .and_then(|e| e.as_table())
    {
        for (key, value) in errors {
            let finite = value
                .as_float()
                .or_else(|| value.as_integer().map(|i| i as f64))
                .is_some_and(f64::is_finite);
            if !finite {
                return Err(Error::input(format!(
                    "{context}: fit.standard_errors.{key} = {value} is not finite: the fitted \
                     parameters are not determined by the profile"
                )));
            }
        }
    }
    for key in DESCRIPTIVE_KEYS {
        table.remove(key);
    }
    if !table.contains_key("family") {
        return Err(Error::input(format!(
            "{context}: missing key 'family' (one of hunt-vertical, hunt-lateral, fra, german, piecewise-power, sncf)"
        )));
    }
    let family: FileFamily = toml::Value::Table(table)
        .try_into()
        .map_err(|e| Error::input(format!("{context}: {e}")))?;
    let psd = match family {
        FileFamily::HuntVertical(p) => Psd::HuntVertical(p),
        FileFamily::HuntLateral(p) => Psd::HuntLateral(p),
        FileFamily::Fra(p) => Psd::Fra(p),
        FileFamily::German(p) => Psd::German(p),
        FileFamily::PiecewisePower(p) => Psd::PiecewisePower(p),
        FileFamily::Sncf(p) => Psd::Sncf(p),
    };
    validate(&psd, context)?;
    Ok(psd)
}

/// The TOML form of a parameterised PSD (without descriptive keys).
pub fn to_toml(psd: &Psd) -> Result<String> {
    let family = match psd {
        Psd::HuntVertical(p) => FileFamily::HuntVertical(p.clone()),
        Psd::HuntLateral(p) => FileFamily::HuntLateral(p.clone()),
        Psd::Fra(p) => FileFamily::Fra(p.clone()),
        Psd::German(p) => FileFamily::German(p.clone()),
        Psd::PiecewisePower(p) => FileFamily::PiecewisePower(p.clone()),
        Psd::Sncf(p) => FileFamily::Sncf(p.clone()),
        Psd::Tabulated(_) => {
            return Err(Error::input(
                "a tabulated PSD is written as CSV, not as a parameterised TOML file",
            ));
        }
    };
    toml::to_string(&family).map_err(|e| Error::Format(e.to_string()))
}

/// A tabulated PSD from points, checked: at least two, strictly increasing positive
/// frequencies, positive finite densities.
pub fn tabulated(cycles_per_m: Vec<f64>, density: Vec<f64>, context: &str) -> Result<Psd> {
    if cycles_per_m.len() < 2 {
        return Err(Error::input(format!(
            "{context}: a tabulated PSD needs at least two rows"
        )));
    }
    for (i, (&n, &s)) in cycles_per_m.iter().zip(&density).enumerate() {
        if !(n.is_finite() && n > 0.0) {
            return Err(Error::input(format!(
                "{context}: row {}: wavenumber {n} must be positive and finite",
                i + 1
            )));
        }
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::input(format!(
                "{context}: row {}: density {s} must be positive and finite (log-log interpolation)",
                i + 1
            )));
        }
        if i > 0 && n <= cycles_per_m[i - 1] {
            return Err(Error::input(format!(
                "{context}: row {}: wavenumbers must be strictly monotonic",
                i + 1
            )));
        }
    }
    Ok(Psd::Tabulated(Tabulated {
        cycles_per_m,
        density_m2_per_cycle_per_m: density,
    }))
}

fn positive(value: f64, field: &str, context: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::input(format!(
            "{context}: {field} = {value}; allowed: a positive finite number"
        )))
    }
}

/// Checks a parameterised PSD's values, naming the field at fault.
pub fn validate(psd: &Psd, context: &str) -> Result<()> {
    match psd {
        Psd::HuntVertical(p) => {
            positive(p.hump_gain, "hump_gain", context)?;
            positive(p.hump_knee, "hump_knee", context)?;
            positive(p.hump_exponent, "hump_exponent", context)?;
            positive(p.trend_gain, "trend_gain", context)?;
            positive(p.trend_exponent, "trend_exponent", context)?;
            positive(p.scale_m2_per_m, "scale_m2_per_m", context)
        }
        Psd::HuntLateral(p) => {
            positive(p.long_gain, "long_gain", context)?;
            positive(p.long_knee_m, "long_knee_m", context)?;
            positive(p.mid_gain, "mid_gain", context)?;
            positive(p.mid_exponent, "mid_exponent", context)?;
            positive(p.floor_gain, "floor_gain", context)?;
            positive(p.scale_m2_per_m, "scale_m2_per_m", context)
        }
        Psd::Fra(p) => {
            positive(p.a_cm2_rad_per_m, "a_cm2_rad_per_m", context)?;
            positive(p.omega_c_rad_per_m, "omega_c_rad_per_m", context)?;
            positive(p.k, "k", context)
        }
        Psd::German(p) => {
            positive(p.a_m2_rad_per_m, "a_m2_rad_per_m", context)?;
            positive(p.omega_c_rad_per_m, "omega_c_rad_per_m", context)?;
            positive(p.omega_r_rad_per_m, "omega_r_rad_per_m", context)?;
            if p.omega_r_rad_per_m >= p.omega_c_rad_per_m {
                return Err(Error::input(format!(
                    "{context}: omega_r_rad_per_m must be below omega_c_rad_per_m"
                )));
            }
            Ok(())
        }
        Psd::PiecewisePower(p) => {
            let segments = p.coefficients_m2_per_cycle_per_m.len();
            if segments == 0
                || p.exponents.len() != segments
                || p.breakpoints_cycles_per_m.len() + 1 != segments
            {
                return Err(Error::input(format!(
                    "{context}: piecewise-power needs N coefficients, N exponents and N-1 breakpoints"
                )));
            }
            for &c in &p.coefficients_m2_per_cycle_per_m {
                positive(c, "coefficients_m2_per_cycle_per_m", context)?;
            }
            for pair in p.breakpoints_cycles_per_m.windows(2) {
                if pair[1] <= pair[0] {
                    return Err(Error::input(format!(
                        "{context}: breakpoints_cycles_per_m must increase"
                    )));
                }
            }
            Ok(())
        }
        Psd::Sncf(p) => {
            positive(p.a_m2_per_cycle_per_m, "a_m2_per_cycle_per_m", context)?;
            positive(p.n0_cycles_per_m, "n0_cycles_per_m", context)
        }
        Psd::Tabulated(_) => Ok(()),
    }
}

#[cfg(test)]
mod tests;
