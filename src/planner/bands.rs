//! Track quality bands on the section SD of longitudinal level (D1, mm): configurable limits,
//! an EN 13848-5 alert-level preset by speed band, and a UK-style good / satisfactory / poor /
//! very-poor banding whose thresholds the user supplies.
//!
//! Sources: EN 13848-5:2008+A1:2010, annex (SD alert-limit ranges over 200 m, D1 band), as
//! tabulated in the physics notes `docs/settlement.md` §12. The UK (Network
//! Rail) band thresholds are *not* in the notes' sources, so trackdet ships none: the
//! `uk-style` preset only fixes the band names and takes the thresholds from a band file.

use serde::Deserialize;

use crate::error::{Error, Result};

/// EN 13848-5 SD alert-limit ranges for longitudinal level (mm) by line speed: (highest speed
/// of the band in km/h, lower end, upper end). Each infrastructure manager picks a value in
/// the range.
pub const EN13848_5_LEVEL: [(f64, f64, f64); 5] = [
    (80.0, 2.3, 3.0),
    (120.0, 1.8, 2.7),
    (160.0, 1.4, 2.4),
    (230.0, 1.2, 1.9),
    (300.0, 1.0, 1.5),
];

/// EN 13848-5 SD alert-limit ranges for alignment (mm), same speed bands: the longitudinal
/// level bands classify the vertical SD; this table is for alignment studies (runs with the
/// lateral channel report `sd_lateral_d1_mm`).
pub const EN13848_5_ALIGNMENT: [(f64, f64, f64); 5] = [
    (80.0, 1.5, 1.8),
    (120.0, 1.2, 1.5),
    (160.0, 1.0, 1.3),
    (230.0, 0.8, 1.1),
    (300.0, 0.7, 1.0),
];

/// The band names of the UK-style preset, best first.
pub const UK_STYLE_NAMES: [&str; 4] = ["good", "satisfactory", "poor", "very-poor"];

/// One band: values up to `upper_mm` (inclusive) that are above the previous band's upper
/// end; the last band has no upper end.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Band {
    /// Band name, e.g. `good`.
    pub name: String,
    /// Upper end of the band on the section SD D1 (mm); none for the last.
    pub upper_mm: Option<f64>,
}

/// Quality bands on the section SD D1 (mm), best first.
#[derive(Debug, Clone, PartialEq)]
pub struct Bands {
    /// Short name of the banding, e.g. `en13848-5` or the file's `name`.
    pub name: String,
    /// Where the limits come from (shown in outputs).
    pub source: String,
    /// The bands, best first.
    pub bands: Vec<Band>,
}

/// A band file (TOML).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BandFile {
    name: String,
    source: String,
    preset: Option<String>,
    band: Vec<Band>,
}

impl Bands {
    /// The index of the band `sd_mm` falls in.
    pub fn classify(&self, sd_mm: f64) -> usize {
        self.bands
            .iter()
            .position(|b| b.upper_mm.is_none_or(|upper| sd_mm <= upper))
            .unwrap_or(self.bands.len() - 1)
    }

    /// Band names, best first.
    pub fn names(&self) -> Vec<&str> {
        self.bands.iter().map(|b| b.name.as_str()).collect()
    }

    /// EN 13848-5: `below-alert` up to the alert limit, `above-alert` beyond it. The limit is
    /// the longitudinal-level range of the speed band of `speed_kmh` at `position` (0 = lower
    /// end, 0.5 = midpoint, 1 = upper end).
    pub fn en13848_5(speed_kmh: f64, position: f64) -> Result<Bands> {
        if !(0.0..=1.0).contains(&position) {
            return Err(Error::input(format!(
                "alert_position {position}: allowed 0 (lower end of the range) to 1 (upper end)"
            )));
        }
        let &(top, low, high) = EN13848_5_LEVEL
            .iter()
            .find(|(top, _, _)| speed_kmh <= *top)
            .filter(|_| speed_kmh > 0.0)
            .ok_or_else(|| {
                Error::input(format!(
                    "line speed {speed_kmh} km/h: EN 13848-5 SD ranges cover 0 to 300 km/h; give \
                     a speed_kmh in that range or a band file"
                ))
            })?;
        let alert = low + position * (high - low);
        let bottom = EN13848_5_LEVEL
            .iter()
            .rev()
            .find(|(t, _, _)| *t < top)
            .map_or(0.0, |(t, _, _)| *t);
        Ok(Bands {
            name: "en13848-5".into(),
            source: format!(
                "EN 13848-5:2008+A1:2010 annex, longitudinal level SD alert range {low}-{high} mm for \
                 {bottom}-{top} km/h, position {position} -> alert limit {alert:.3} mm"
            ),
            bands: vec![
                Band {
                    name: "below-alert".into(),
                    upper_mm: Some(alert),
                },
                Band {
                    name: "above-alert".into(),
                    upper_mm: None,
                },
            ],
        })
    }

    /// Reads a band file; `file` names it in messages.
    pub fn from_toml(text: &str, file: &str) -> Result<Bands> {
        let parsed: BandFile =
            toml::from_str(text).map_err(|e| Error::input(format!("{file}: {e}")))?;
        check_bands(&parsed.band, file)?;
        if parsed.preset.as_deref() == Some("uk-style") {
            let names: Vec<&str> = parsed.band.iter().map(|b| b.name.as_str()).collect();
            if names != UK_STYLE_NAMES {
                return Err(Error::input(format!(
                    "{file}: preset = \"uk-style\" needs the bands {} in that order; found {}",
                    UK_STYLE_NAMES.join(", "),
                    names.join(", ")
                )));
            }
        } else if let Some(other) = &parsed.preset {
            return Err(Error::input(format!(
                "{file}: preset = \"{other}\": allowed \"uk-style\" (or leave it out)"
            )));
        }
        Ok(Bands {
            name: parsed.name,
            source: parsed.source,
            bands: parsed.band,
        })
    }
}

fn check_bands(bands: &[Band], file: &str) -> Result<()> {
    if bands.len() < 2 {
        return Err(Error::input(format!(
            "{file}: band: give at least two [[band]] tables, best first"
        )));
    }
    let mut previous = 0.0;
    for (i, band) in bands.iter().enumerate() {
        let last = i + 1 == bands.len();
        if band.name.trim().is_empty() || bands[..i].iter().any(|b| b.name == band.name) {
            return Err(Error::input(format!(
                "{file}: band[{i}].name '{}': names must be non-empty and distinct",
                band.name
            )));
        }
        match (band.upper_mm, last) {
            (None, true) => {}
            (Some(_), true) => {
                return Err(Error::input(format!(
                    "{file}: band[{i}].upper_mm: the last band is open-ended; leave upper_mm out"
                )));
            }
            (None, false) => {
                return Err(Error::input(format!(
                    "{file}: band[{i}].upper_mm missing: every band but the last needs one"
                )));
            }
            (Some(upper), false) => {
                if !(upper.is_finite() && upper > previous && upper <= 100.0) {
                    return Err(Error::input(format!(
                        "{file}: band[{i}].upper_mm = {upper}: allowed above {previous} (the band \
                         before, bands go from best to worst) and at most 100 mm"
                    )));
                }
                previous = upper;
            }
        }
    }
    Ok(())
}

/// A band file template for the UK-style preset, without numbers: Network Rail's thresholds
/// depend on line speed and are not in trackdet's sources.
pub const UK_STYLE_TEMPLATE: &str = r#"name = "uk-style"
source = "WRITE THE SOURCE HERE (e.g. your infrastructure manager's track geometry standard)"
preset = "uk-style"
[[band]]
name = "good"
upper_mm = 0.0          # SD D1 (mm) up to which a section is good: fill in
[[band]]
name = "satisfactory"
upper_mm = 0.0          # fill in
[[band]]
name = "poor"
upper_mm = 0.0          # fill in
[[band]]
name = "very-poor"      # everything above: no upper_mm
"#;

#[cfg(test)]
mod tests {
    use super::*;

    fn uk(values: [&str; 3]) -> String {
        UK_STYLE_TEMPLATE
            .replacen("upper_mm = 0.0", &format!("upper_mm = {}", values[0]), 1)
            .replacen("upper_mm = 0.0", &format!("upper_mm = {}", values[1]), 1)
            .replacen("upper_mm = 0.0", &format!("upper_mm = {}", values[2]), 1)
    }

    #[test]
    fn en_preset_picks_the_speed_band_and_the_position() {
        let bands = Bands::en13848_5(200.0, 0.5).unwrap();
        let alert = bands.bands[0].upper_mm.unwrap();
        assert!((alert - 1.55).abs() < 1e-12, "{alert}");
        assert_eq!(
            Bands::en13848_5(80.0, 0.0).unwrap().bands[0].upper_mm,
            Some(2.3)
        );
        assert_eq!(
            Bands::en13848_5(81.0, 1.0).unwrap().bands[0].upper_mm,
            Some(2.7)
        );
        assert!(Bands::en13848_5(301.0, 0.5).is_err());
        assert!(Bands::en13848_5(200.0, 1.5).is_err());
        assert_eq!(bands.classify(1.549), 0);
        assert_eq!(bands.classify(1.551), 1);
    }

    #[test]
    fn band_files_classify_with_inclusive_upper_ends() {
        let bands = Bands::from_toml(&uk(["1.0", "2.0", "3.0"]), "b.toml").unwrap();
        assert_eq!(bands.names(), UK_STYLE_NAMES);
        let classes: Vec<usize> = [0.5, 1.0, 1.01, 2.5, 3.0, 9.0]
            .iter()
            .map(|&v| bands.classify(v))
            .collect();
        assert_eq!(classes, [0, 0, 1, 2, 2, 3]);
    }

    #[test]
    fn bad_band_files_name_the_key_and_range() {
        for (text, needle) in [
            (UK_STYLE_TEMPLATE.to_string(), "band[0].upper_mm = 0"),
            (uk(["1.0", "0.5", "3.0"]), "band[1].upper_mm = 0.5"),
            (
                uk(["1.0", "2.0", "3.0"]).replace("\"poor\"", "\"bad\""),
                "uk-style",
            ),
            (uk(["1.0", "2.0", "3.0"]) + "colour = 1\n", "colour"),
        ] {
            let message = Bands::from_toml(&text, "b.toml").unwrap_err().to_string();
            assert!(
                message.contains("b.toml") && message.contains(needle),
                "{message}"
            );
        }
    }
}
