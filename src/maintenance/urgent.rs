//! Urgent action on isolated defects: the immediate-action limit (IAL) of EN 13848-5 for the
//! isolated longitudinal-level defect, and what the infrastructure manager does when a section
//! exceeds it (a speed restriction until the urgent tamping, or the urgent tamping alone).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::settlement::require;

/// EN 13848-5:2008+A1:2010, isolated defects of longitudinal level (D1 band, mean to peak):
/// immediate-action limit (IAL) by line speed, (highest speed of the band in km/h, IAL in mm).
/// The speed bands are those of the SD alert ranges (`planner::bands::EN13848_5_LEVEL`, the same
/// annex); the values are the standard's as tabulated in `docs/settlement.md` §12, which marks
/// them for checking against the edition in force.
pub const EN13848_5_LEVEL_IAL_MM: [(f64, f64); 5] = [
    (80.0, 28.0),
    (120.0, 26.0),
    (160.0, 23.0),
    (230.0, 20.0),
    (300.0, 16.0),
];

/// Speed of an emergency speed restriction (km/h) on a section the traffic cannot run over at
/// line speed even after out-of-plan work, for policies without an urgent `restricted_speed_kmh`
/// (which is used instead). Emergency restrictions for track-geometry faults are posted at
/// 20-40 km/h on European main lines (20 mph, 32 km/h, in the UK); no source in docs/ gives a
/// value, so 30 km/h is trackdet's choice [L].
pub const EMERGENCY_SPEED_KMH: f64 = 30.0;

/// A preset urgent limit, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum UrgentLimit {
    /// The EN 13848-5 IAL of the line-speed band ([`EN13848_5_LEVEL_IAL_MM`]).
    #[serde(rename = "en13848-5")]
    En13848_5,
}

/// What an urgent order does while the work waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UrgentAction {
    /// Traffic over the section (and its run-in) runs at `restricted_speed_kmh` until the
    /// urgent tamping.
    SpeedRestriction,
    /// The urgent tamping alone, with the line speed kept.
    UrgentTamping,
}

/// `urgent = { limit = "en13848-5" | limit_mm = X, action = ..., restricted_speed_kmh = V,
/// response_days = D }`: an isolated defect beyond the limit at an inspection orders an urgent
/// tamping `response_days` later.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Urgent {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// A preset limit (`en13848-5`), instead of `limit_mm`.
    pub limit: Option<UrgentLimit>,
    /// Limit on the worst isolated defect |D1| (mm), instead of a preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_mm: Option<f64>,
    /// What the order does while the work waits.
    pub action: UrgentAction,
    /// Speed of every vehicle over a restricted section (km/h; vehicles already slower keep
    /// theirs); required for `speed-restriction`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restricted_speed_kmh: Option<f64>,
    /// Days from the inspection that finds the defect to the urgent tamping.
    pub response_days: f64,
}

impl Urgent {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        match (self.limit, self.limit_mm) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(Error::input(format!(
                    "{context}: give exactly one of limit = \"en13848-5\" or limit_mm"
                )));
            }
            (None, Some(mm)) => require(
                mm > 0.0 && mm <= 100.0,
                context,
                "limit_mm",
                mm,
                "in (0, 100]",
            )?,
            (Some(_), None) => {}
        }
        require(
            (0.0..=365.0).contains(&self.response_days),
            context,
            "response_days",
            self.response_days,
            "in [0, 365]",
        )?;
        match (self.action, self.restricted_speed_kmh) {
            (UrgentAction::SpeedRestriction, None) => Err(Error::input(format!(
                "{context}.restricted_speed_kmh: required with action = \"speed-restriction\" (km/h, in (0, 540])"
            ))),
            (_, Some(v)) => require(
                v > 0.0 && v <= 540.0,
                context,
                "restricted_speed_kmh",
                v,
                "in (0, 540]",
            ),
            _ => Ok(()),
        }
    }

    /// The limit on the worst isolated defect (mm) for a line speed (km/h).
    pub fn limit_mm(&self, line_speed_kmh: f64) -> Result<f64> {
        if let Some(mm) = self.limit_mm {
            return Ok(mm);
        }
        EN13848_5_LEVEL_IAL_MM
            .iter()
            .find(|(top, _)| line_speed_kmh <= *top)
            .filter(|_| line_speed_kmh > 0.0)
            .map(|&(_, ial)| ial)
            .ok_or_else(|| {
                Error::input(format!(
                    "urgent.limit = \"en13848-5\": line speed {line_speed_kmh} km/h is outside the \
                     standard's speed bands (0 to 300 km/h); give limit_mm instead"
                ))
            })
    }
}
