//! What maintenance costs: the scenario's `[costs]` unit costs and the cost of every
//! intervention, possession, speed restriction and inspection run, discounted to the start of
//! the forecast (net present value at `discount_rate` per year).
//!
//! No unit cost has a default: an absent one costs 0 and gives no rows, and [`Costs::given`]
//! says which were given so outputs can show it.

use serde::{Deserialize, Serialize};

use super::{DAYS_PER_YEAR, Event, EventKind, Inspection};
use crate::error::Result;
use crate::settlement::require;

/// The `[costs]` table of a scenario (all optional; absent = 0).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Costs {
    /// Currency of every amount (a label only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub currency: Option<String>,
    /// Discount rate per year (0.04 = 4 %).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub discount_rate: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Tamping, per km of section worked.
    pub tamping_per_km: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Urgent tamping (an urgent order or out-of-plan work), per km of section worked.
    pub urgent_tamping_per_km: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Ballast renewal, per km of section renewed.
    pub renewal_per_km: Option<f64>,
    /// Each intervention's possession of the line (tamping, urgent tamping, renewal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per_possession: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// A speed restriction, per km of restricted section and day in force.
    pub speed_restriction_per_km_day: Option<f64>,
    /// Each inspection (recording-car) run, per km of route.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inspection_per_km: Option<f64>,
}

/// The kind of a cost row, as written to `costs.parquet`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostKind {
    /// Planned tamping.
    Tamping,
    /// Urgent tamping.
    UrgentTamping,
    /// Ballast renewal.
    Renewal,
    /// The possession of the line for an intervention.
    Possession,
    /// A speed restriction.
    SpeedRestriction,
    /// An inspection (recording-car) run.
    Inspection,
}

impl CostKind {
    /// Every kind, in output order.
    pub const ALL: [CostKind; 6] = [
        CostKind::Tamping,
        CostKind::UrgentTamping,
        CostKind::Renewal,
        CostKind::Possession,
        CostKind::SpeedRestriction,
        CostKind::Inspection,
    ];

    /// The name written to outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            CostKind::Tamping => "tamping",
            CostKind::UrgentTamping => "urgent-tamping",
            CostKind::Renewal => "renewal",
            CostKind::Possession => "possession",
            CostKind::SpeedRestriction => "speed-restriction",
            CostKind::Inspection => "inspection",
        }
    }
}

/// One cost, at `years` (the start, for a speed restriction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostRow {
    /// Time of the cost (years since the start).
    pub years: f64,
    /// Section index along the route.
    pub section: usize,
    /// What the cost is for.
    pub kind: CostKind,
    /// The undiscounted cost (in the scenario currency).
    pub cost: f64,
    /// The cost discounted to year 0 (a restriction's daily cost continuously over its days).
    pub discounted_cost: f64,
}

impl Costs {
    /// The numeric keys with their values, in scenario order.
    fn amounts(&self) -> [(&'static str, Option<f64>); 7] {
        [
            ("discount_rate", self.discount_rate),
            ("tamping_per_km", self.tamping_per_km),
            ("urgent_tamping_per_km", self.urgent_tamping_per_km),
            ("renewal_per_km", self.renewal_per_km),
            ("per_possession", self.per_possession),
            (
                "speed_restriction_per_km_day",
                self.speed_restriction_per_km_day,
            ),
            ("inspection_per_km", self.inspection_per_km),
        ]
    }

    /// Checks every value; the message names `context.key` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        for (key, value) in self.amounts() {
            let Some(value) = value else { continue };
            if key == "discount_rate" {
                require(
                    (0.0..=1.0).contains(&value),
                    context,
                    key,
                    value,
                    "in [0, 1]",
                )?;
            } else {
                require(
                    (0.0..=1e12).contains(&value),
                    context,
                    key,
                    value,
                    "in [0, 1e12]",
                )?;
            }
        }
        Ok(())
    }

    /// The keys given in the scenario (currency included), for outputs to show.
    pub fn given(&self) -> Vec<&'static str> {
        let currency = self.currency.as_ref().map(|_| "currency");
        currency
            .into_iter()
            .chain(
                self.amounts()
                    .into_iter()
                    .filter(|(_, v)| v.is_some())
                    .map(|(k, _)| k),
            )
            .collect()
    }

    /// The discount factor (1 + r)^-t at `years`.
    fn discount(&self, years: f64) -> f64 {
        (1.0 + self.discount_rate.unwrap_or(0.0)).powf(-years)
    }

    /// The mean discount factor over [start, end] (a cost spread evenly over the interval).
    fn mean_discount(&self, start: f64, end: f64) -> f64 {
        let r = self.discount_rate.unwrap_or(0.0);
        if r == 0.0 || end - start <= 0.0 {
            return self.discount(start);
        }
        (self.discount(start) - self.discount(end)) / ((1.0 + r).ln() * (end - start))
    }

    fn row(&self, years: f64, section: usize, kind: CostKind, cost: f64) -> CostRow {
        CostRow {
            years,
            section,
            kind,
            cost,
            discounted_cost: cost * self.discount(years),
        }
    }
}

/// Every cost of one item: each event at its unit cost per km of its length (plus a
/// possession for each intervention), each speed restriction per km and day, each section's
/// share of an inspection run per km. Only given unit costs give rows.
pub fn cost_rows(costs: &Costs, events: &[Event], inspections: &[Inspection]) -> Vec<CostRow> {
    let mut rows = Vec::new();
    for event in events {
        let km = 1e-3 * event.length_m;
        let per_km = match event.kind {
            EventKind::Tamping => costs.tamping_per_km.map(|c| (CostKind::Tamping, c)),
            EventKind::UrgentTamping => costs
                .urgent_tamping_per_km
                .map(|c| (CostKind::UrgentTamping, c)),
            EventKind::Renewal => costs.renewal_per_km.map(|c| (CostKind::Renewal, c)),
            EventKind::SpeedRestriction => {
                if let Some(rate) = costs.speed_restriction_per_km_day {
                    let days = (event.end_years - event.years) * DAYS_PER_YEAR;
                    let cost = rate * km * days;
                    rows.push(CostRow {
                        years: event.years,
                        section: event.section,
                        kind: CostKind::SpeedRestriction,
                        cost,
                        discounted_cost: cost * costs.mean_discount(event.years, event.end_years),
                    });
                }
                continue;
            }
        };
        if let Some((kind, unit)) = per_km {
            rows.push(costs.row(event.years, event.section, kind, unit * km));
        }
        if let Some(unit) = costs.per_possession {
            rows.push(costs.row(event.years, event.section, CostKind::Possession, unit));
        }
    }
    if let Some(unit) = costs.inspection_per_km {
        for inspection in inspections {
            rows.push(costs.row(
                inspection.years,
                inspection.section,
                CostKind::Inspection,
                unit * 1e-3 * inspection.length_m,
            ));
        }
    }
    rows
}
