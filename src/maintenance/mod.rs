//! Maintenance: when to tamp (a [`Policy`] with its [`Trigger`], response delay and cap before
//! renewal), what tamping does to the geometry ([`Recovery`] models and [`restore_section`]),
//! and the record of every intervention ([`Event`]).
//!
//! The loop, at each inspection (recording-car run, every `inspection_interval_months`) and
//! section: measure the section ([`SectionCondition`]: SD metric and worst isolated defect, from
//! the profile module), ask [`Policy::decide`] (planned work on the SD trigger) and
//! [`Policy::urgent_decision`] (immediate action on an isolated defect, [`Urgent`]), and when
//! work is due call [`Policy::intervene`] with the section's sleeper levels and states. What the
//! interventions, restrictions and inspections cost is [`Costs`]. The
//! section SD metric is passed in as a function ([`SdMetric`]), so this module does not depend
//! on the profile module. Randomness comes from the caller's generator.
//!
//! May depend on `settlement` (sleeper state); must not depend on `solver`, `profile`,
//! `engine` or any I/O. No printing.

mod costs;
mod recovery;
mod restore;
mod urgent;

pub use costs::{CostKind, CostRow, Costs, cost_rows};
pub use recovery::{AudleyAndrews, Recovery, Soleimanmeigouni};
pub use restore::{
    RESIDUAL_CORRELATION, Restoration, SdMetric, lifts_mm, restore_section, retarget_section,
};
pub use urgent::{EMERGENCY_SPEED_KMH, EN13848_5_LEVEL_IAL_MM, Urgent, UrgentAction, UrgentLimit};

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::settlement::{SleeperState, require};

/// What starts an intervention, tagged by `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Trigger {
    /// The section SD metric (D1 band, EN 13848) above `limit_mm`.
    SectionSd {
        /// SD D1 limit (mm).
        limit_mm: f64,
    },
    /// The worst isolated defect (mean-to-peak, D1) in the section above `limit_mm`.
    IsolatedDefect {
        /// Limit on the worst |D1| (mm).
        limit_mm: f64,
    },
    /// Planned cyclic tamping every `interval_years` since the last intervention.
    FixedInterval {
        /// Years between interventions.
        interval_years: f64,
    },
}

/// What happens once the cap on tampings is reached, tagged by `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Renewal {
    /// Renew the ballast: new-track state (L = 0, deterioration factor 1, tampings 0) and the
    /// section restored to `sd_after_mm` with no memory of the old shape.
    Renew {
        /// Section SD D1 after the renewal (mm).
        sd_after_mm: f64,
    },
    /// No more tamping: the section keeps deteriorating (for studies of deferred renewal).
    StopTamping,
}

/// A maintenance policy for every section of a route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Policy {
    /// What starts planned work on a section.
    pub trigger: Trigger,
    /// Response delay from trigger to work, in loop cycles (0 = the same cycle).
    #[serde(default)]
    pub delay_cycles: u64,
    /// Response delay from trigger to work, in years (0 = none); with several delays set the
    /// work waits for all of them (`delay_years` and `delay_months` add up).
    #[serde(default)]
    pub delay_years: f64,
    /// Response delay from trigger to work, in months (0 = none).
    #[serde(default)]
    pub delay_months: f64,
    /// Months between inspections (recording-car runs): when the sections are measured and
    /// decisions taken, independently of the force-update cycle. Default 6.
    #[serde(default = "default_inspection_interval_months")]
    pub inspection_interval_months: f64,
    /// Immediate action on isolated defects (EN 13848-5 IAL); none = no urgent action.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urgent: Option<Urgent>,
    /// Post-tamping SD model.
    pub recovery: Recovery,
    /// Share of the post-tamping variance carried by the pre-tamping shape ("track memory",
    /// Audley & Andrews), in [0, 1]. No value in docs/settlement.md §10 [L]: required.
    pub memory_fraction: f64,
    /// Deterioration-rate growth per tamping (docs/settlement.md §10): every law's settlement
    /// is multiplied by (1 + this) after each tamping. Default 0 (no growth) as docs/settlement.md
    /// gives no value.
    #[serde(default)]
    pub rate_increase_per_tamping: f64,
    /// Cap on tampings before renewal (per section); none = unlimited.
    #[serde(default)]
    pub max_tampings: Option<u32>,
    /// What happens at the cap; required when `max_tampings` is set.
    #[serde(default)]
    pub renewal: Option<Renewal>,
    /// Runs with the lateral channel: also intervene (tamp and line) when the section's
    /// alignment SD D1 exceeds this (mm), whatever the main trigger says. None: lining only
    /// with the tamping the main trigger starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lining_limit_mm: Option<f64>,
    /// Run-out length (m): a tamper ramps its level change out to the untouched track over this
    /// length at each end of the work instead of leaving a step (the worked section's end
    /// sleepers blend linearly into the neighbours' levels). Default 20 m: a 20 mm step out at
    /// 1:1000, the run-off gradient tamping practice keeps to on main lines (typically 10-20 m)
    /// [M]. 0 = no run-out (steps at the section ends stay).
    #[serde(
        default = "default_run_out_m",
        skip_serializing_if = "is_default_run_out"
    )]
    pub run_out_m: f64,
}

fn default_inspection_interval_months() -> f64 {
    6.0
}

fn default_run_out_m() -> f64 {
    20.0
}

fn is_default_run_out(run_out_m: &f64) -> bool {
    *run_out_m == default_run_out_m()
}

/// One section's measured condition at a cycle, in mm.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionCondition {
    /// Section SD metric, mm.
    pub sd_mm: f64,
    /// Worst isolated defect, mm (mean-to-peak of the D1 signal).
    pub worst_defect_mm: f64,
    /// Section alignment SD D1, mm, when the lateral channel runs.
    pub lateral_sd_mm: Option<f64>,
}

/// An intervention waiting for its response delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Due {
    /// Earliest loop cycle of the work.
    pub cycle: u64,
    /// Earliest time of the work (years).
    pub years: f64,
}

/// One section's maintenance history, kept by the loop per section.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SectionMaintenance {
    /// Tampings since the last renewal.
    pub tampings: u32,
    /// Renewals so far.
    pub renewals: u32,
    /// Time of the last intervention (0 = start of the forecast), years.
    pub last_intervention_years: f64,
    /// A triggered intervention waiting for its delay.
    pub due: Option<Due>,
    /// An urgent tamping ordered on an isolated defect, due at this time (years).
    pub urgent_due_years: Option<f64>,
    /// Start of the speed restriction in force on the section (years), if any.
    pub restricted_since_years: Option<f64>,
    /// The restriction in force is an emergency one: the traffic could not run over the
    /// section at line speed even after out-of-plan work ([`Policy::emergency_restriction`]).
    pub emergency: bool,
    /// The section was worked under an emergency restriction, which stays until the line-speed
    /// traffic is found to run over it again (or is imposed afresh, from its old start).
    pub emergency_check: bool,
}

/// What [`Policy::decide`] asks the loop to do now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// No work.
    Nothing,
    /// Tamping (planned).
    Tamp,
    /// Ballast renewal.
    Renew,
    /// Tamping on an urgent order (an isolated defect beyond the urgent limit).
    UrgentTamp,
}

/// Work recorded on the route (`trackdet calibrate --events`): replayed at its time instead of
/// the policy's decisions, because the record is what was done.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedWork {
    /// Years since the scenario's start.
    pub years: f64,
    /// Index of the section worked.
    pub section: usize,
    /// [`Action::Tamp`] or [`Action::Renew`].
    pub action: Action,
}

/// The kind of a recorded intervention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// Planned tamping on the trigger.
    Tamping,
    /// Ballast renewal: at the cap on tampings, or out of plan on track the traffic can no
    /// longer run over (when the policy renews).
    Renewal,
    /// Tamping ordered on an isolated defect beyond the urgent limit.
    UrgentTamping,
    /// A speed restriction over the section, from its start to the tamping that lifts it.
    SpeedRestriction,
}

impl EventKind {
    /// The name written to outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Tamping => "tamping",
            EventKind::Renewal => "renewal",
            EventKind::UrgentTamping => "urgent-tamping",
            EventKind::SpeedRestriction => "speed-restriction",
        }
    }
}

/// One intervention or speed restriction, as written to `events.parquet`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Loop cycle of the event.
    pub cycle: u64,
    /// Start and end, years (equal for work done at once; a speed restriction lasts).
    pub years: f64,
    /// End (years): the start for work, the lift for a restriction.
    pub end_years: f64,
    /// Length of track concerned (the section), m.
    pub length_m: f64,
    /// Section index along the route.
    pub section: usize,
    /// What was done.
    pub kind: EventKind,
    /// Section SD metric before and after, mm (after = achieved, not the drawn target).
    pub sd_before_mm: f64,
    /// Section SD after, mm (NaN for a speed restriction).
    pub sd_after_mm: f64,
    /// Mean and largest lift over the section's sleepers, mm (0 for a renewal).
    pub mean_lift_mm: f64,
    /// Largest lift over the section, mm.
    pub max_lift_mm: f64,
}

/// One section at one inspection, as written to `inspections.parquet`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inspection {
    /// Loop cycle of the inspection.
    pub cycle: u64,
    /// Time of the inspection (years).
    pub years: f64,
    /// Million gross tonnes so far.
    pub mgt: f64,
    /// Section index along the route.
    pub section: usize,
    /// Section length, m.
    pub length_m: f64,
    /// The measured condition (SD D1 and worst |D1|, mm).
    pub condition: SectionCondition,
    /// The decision taken: the work ordered or done (`None`: nothing).
    pub action: Option<EventKind>,
}

impl Inspection {
    /// The decision's name in outputs (`none` when nothing was decided).
    pub fn action_str(&self) -> &'static str {
        self.action.map_or("none", EventKind::as_str)
    }
}

/// One section's data, borrowed from the loop for an intervention.
pub struct Section<'a> {
    /// Section index along the route.
    pub index: usize,
    /// Section length, m (the length the work and its costs concern).
    pub length_m: f64,
    /// Sleeper levels, m, up positive (rail-top elevation at the sleepers).
    pub levels_m: &'a mut [f64],
    /// The section's design levels at the sleepers, m (the as-built levels, before any
    /// settlement): the work lifts the track back to their line ([`restore_section`]).
    pub design_m: &'a [f64],
    /// The sleepers' settlement states, one per level.
    pub sleepers: &'a mut [SleeperState],
    /// The section's maintenance history, updated by the work.
    pub maintenance: &'a mut SectionMaintenance,
}

/// Slack when comparing years, so an interval of exactly k cycles is met in cycle k.
pub const YEARS_SLACK: f64 = 1e-9;

/// Days per year for `response_days` and restriction lengths (Julian year).
pub const DAYS_PER_YEAR: f64 = 365.25;

impl SectionMaintenance {
    /// Ends the speed restriction on the section at `years` (the work that lifts it), as its
    /// event; `None` without one.
    pub fn lift_restriction(
        &mut self,
        cycle: u64,
        years: f64,
        section: usize,
        length_m: f64,
    ) -> Option<Event> {
        let start = self.restricted_since_years.take()?;
        self.emergency = false;
        self.emergency_check = false;
        Some(Event {
            cycle,
            years: start,
            end_years: years,
            length_m,
            section,
            kind: EventKind::SpeedRestriction,
            sd_before_mm: f64::NAN,
            sd_after_mm: f64::NAN,
            mean_lift_mm: 0.0,
            max_lift_mm: 0.0,
        })
    }
}

/// Books the speed restrictions as an infrastructure manager books a temporary speed
/// restriction, one per restricted stretch and period: the restriction events of adjacent
/// sections (k and k + 1, on and on) with the same start and the same end (imposed at one
/// inspection, lifted by one work or at the horizon) become one event on the first section,
/// its length the sum. Restricted km-days, and so the costs, are unchanged; restrictions of
/// adjacent sections lifted at different times stay apart (each period its own booking).
/// The merged event takes its first section's place; every other event keeps its order.
pub fn merge_adjacent_restrictions(events: &mut Vec<Event>) {
    let same = |a: f64, b: f64| (a - b).abs() <= YEARS_SLACK;
    let mut restrictions: Vec<usize> = (0..events.len())
        .filter(|&i| events[i].kind == EventKind::SpeedRestriction)
        .collect();
    restrictions.sort_by(|&i, &j| {
        let (a, b) = (&events[i], &events[j]);
        a.years
            .total_cmp(&b.years)
            .then(a.end_years.total_cmp(&b.end_years))
            .then(a.section.cmp(&b.section))
    });
    let mut merged = vec![false; events.len()];
    let mut head: Option<(usize, usize)> = None; // (event kept, last section in it)
    for i in restrictions {
        let event = events[i];
        match head {
            Some((kept, last))
                if event.section == last + 1
                    && same(event.years, events[kept].years)
                    && same(event.end_years, events[kept].end_years) =>
            {
                events[kept].length_m += event.length_m;
                merged[i] = true;
                head = Some((kept, event.section));
            }
            _ => head = Some((i, event.section)),
        }
    }
    let mut index = 0;
    events.retain(|_| {
        index += 1;
        !merged[index - 1]
    });
}

impl Policy {
    /// Checks every field; the message names `context.field` and the allowed range.
    pub fn validate(&self, context: &str) -> Result<()> {
        let trigger = format!("{context}.trigger");
        match self.trigger {
            Trigger::SectionSd { limit_mm } | Trigger::IsolatedDefect { limit_mm } => {
                require(limit_mm > 0.0, &trigger, "limit_mm", limit_mm, "> 0")?
            }
            Trigger::FixedInterval { interval_years } => require(
                interval_years > 0.0,
                &trigger,
                "interval_years",
                interval_years,
                "> 0",
            )?,
        }
        require(
            self.delay_years >= 0.0,
            context,
            "delay_years",
            self.delay_years,
            ">= 0",
        )?;
        require(
            self.delay_months >= 0.0 && self.delay_months <= 1200.0,
            context,
            "delay_months",
            self.delay_months,
            "in [0, 1200]",
        )?;
        require(
            self.inspection_interval_months > 0.0 && self.inspection_interval_months <= 120.0,
            context,
            "inspection_interval_months",
            self.inspection_interval_months,
            "in (0, 120]",
        )?;
        require(
            self.run_out_m >= 0.0 && self.run_out_m <= 200.0,
            context,
            "run_out_m",
            self.run_out_m,
            "in [0, 200]",
        )?;
        if let Some(urgent) = &self.urgent {
            urgent.validate(&format!("{context}.urgent"))?;
        }
        self.recovery.validate(&format!("{context}.recovery"))?;
        require(
            (0.0..=1.0).contains(&self.memory_fraction),
            context,
            "memory_fraction",
            self.memory_fraction,
            "in [0, 1]",
        )?;
        if let Some(limit) = self.lining_limit_mm {
            require(limit > 0.0, context, "lining_limit_mm", limit, "> 0")?;
        }
        require(
            self.rate_increase_per_tamping >= 0.0,
            context,
            "rate_increase_per_tamping",
            self.rate_increase_per_tamping,
            ">= 0",
        )?;
        if let Some(cap) = self.max_tampings {
            require(cap >= 1, context, "max_tampings", cap as f64, ">= 1")?;
        }
        match (&self.max_tampings, &self.renewal) {
            (Some(_), None) => Err(Error::input(format!(
                "{context}.renewal: required when max_tampings is set (kind = \"renew\" or \"stop-tamping\")"
            ))),
            (_, Some(Renewal::Renew { sd_after_mm })) => require(
                *sd_after_mm >= 0.0,
                &format!("{context}.renewal"),
                "sd_after_mm",
                *sd_after_mm,
                ">= 0",
            ),
            _ => Ok(()),
        }
    }

    /// Decides what to do with one section at `cycle` (time `years`). A trigger schedules the
    /// intervention after the response delay; once scheduled it is carried out when due,
    /// without re-checking the trigger (a planned work order). A trigger while one is pending
    /// is ignored. At the cap the intervention becomes a renewal (or nothing, for
    /// `stop-tamping`).
    pub fn decide(
        &self,
        section: &mut SectionMaintenance,
        cycle: u64,
        years: f64,
        condition: SectionCondition,
    ) -> Action {
        if let Some(due) = section.due {
            if cycle >= due.cycle && years + YEARS_SLACK >= due.years {
                section.due = None;
                return self.next_action(section);
            }
            return Action::Nothing;
        }
        if !self.triggered(section, years, condition)
            || self.next_action(section) == Action::Nothing
        {
            return Action::Nothing;
        }
        if self.delay_cycles == 0 && self.delay_years == 0.0 && self.delay_months == 0.0 {
            return self.next_action(section);
        }
        section.due = Some(Due {
            cycle: cycle + self.delay_cycles,
            years: years + self.delay_years + self.delay_months / 12.0,
        });
        Action::Nothing
    }

    /// The urgent rule at an inspection: an isolated defect (worst |D1|) beyond `limit_mm`
    /// orders an urgent tamping `response_days` later and, for `speed-restriction`, restricts
    /// the section from now until the work. Returns the order's kind for the inspection record;
    /// a section already under an order is left as it is.
    pub fn urgent_decision(
        &self,
        section: &mut SectionMaintenance,
        years: f64,
        condition: SectionCondition,
        limit_mm: f64,
    ) -> Option<EventKind> {
        let urgent = self.urgent.as_ref()?;
        if condition.worst_defect_mm <= limit_mm
            || section.urgent_due_years.is_some()
            || section.restricted_since_years.is_some()
        {
            return None;
        }
        section.urgent_due_years = Some(years + urgent.response_days / DAYS_PER_YEAR);
        match urgent.action {
            UrgentAction::SpeedRestriction => {
                section.restricted_since_years = Some(years);
                Some(EventKind::SpeedRestriction)
            }
            UrgentAction::UrgentTamping => Some(EventKind::UrgentTamping),
        }
    }

    /// An emergency speed restriction on the section from `years` (or the restriction in
    /// force made one): the traffic cannot run over it at line speed even after out-of-plan
    /// work, so it runs at the restricted speed until work lifts the restriction. An infrastructure
    /// manager's emergency speed restriction; no urgent tamping is ordered (the out-of-plan work
    /// was done), the planned trigger or the horizon ends it.
    pub fn emergency_restriction(&self, section: &mut SectionMaintenance, years: f64) {
        section.restricted_since_years.get_or_insert(years);
        section.emergency = true;
    }

    /// Whether the policy renews ballast (`renewal = { kind = "renew" }`), the escalation when
    /// tamping does not make a section runnable.
    pub fn renews(&self) -> bool {
        matches!(self.renewal, Some(Renewal::Renew { .. }))
    }

    /// The work an urgent order becomes on this section (urgent tamping, or the renewal or
    /// nothing the cap on tampings asks for).
    pub fn urgent_action(&self, section: &SectionMaintenance) -> Action {
        match self.next_action(section) {
            Action::Tamp => Action::UrgentTamp,
            other => other,
        }
    }

    fn triggered(
        &self,
        section: &SectionMaintenance,
        years: f64,
        condition: SectionCondition,
    ) -> bool {
        let lining = self
            .lining_limit_mm
            .zip(condition.lateral_sd_mm)
            .is_some_and(|(limit, sd)| sd > limit);
        lining
            || match self.trigger {
                Trigger::SectionSd { limit_mm } => condition.sd_mm > limit_mm,
                Trigger::IsolatedDefect { limit_mm } => condition.worst_defect_mm > limit_mm,
                Trigger::FixedInterval { interval_years } => {
                    years - section.last_intervention_years + YEARS_SLACK >= interval_years
                }
            }
    }

    /// The work a trigger or order becomes on this section now (tamping, or what the cap on
    /// tampings asks for).
    pub fn next_action(&self, section: &SectionMaintenance) -> Action {
        match (self.max_tampings, &self.renewal) {
            (Some(cap), Some(Renewal::Renew { .. })) if section.tampings >= cap => Action::Renew,
            (Some(cap), _) if section.tampings >= cap => Action::Nothing,
            _ => Action::Tamp,
        }
    }

    /// Carries out `action` on `section` at `cycle` (time `years`) and returns its event
    /// (`None` for [`Action::Nothing`]). The work clears the section's pending orders (planned
    /// and urgent); the loop lifts a speed restriction with
    /// [`SectionMaintenance::lift_restriction`].
    ///
    /// Tamping: draws SD_after from the recovery model, restores the levels to the design
    /// level ([`restore_section`], with this policy's memory fraction), gives every sleeper of the
    /// section the section's mean lift as Shenton's L, restarts consolidation and raises the deterioration factor
    /// ([`SleeperState::tamp`]). Renewal: restores to the renewal SD with no memory and resets
    /// the sleepers to new track ([`SleeperState::renew`]).
    pub fn intervene<R: Rng + ?Sized>(
        &self,
        action: Action,
        cycle: u64,
        years: f64,
        section: Section,
        metric: SdMetric,
        rng: &mut R,
    ) -> Result<Option<Event>> {
        if section.sleepers.len() != section.levels_m.len() {
            return Err(Error::input(format!(
                "tamping section {}: {} sleeper states for {} levels",
                section.index,
                section.sleepers.len(),
                section.levels_m.len()
            )));
        }
        let (kind, target_mm, memory) = match (action, &self.renewal) {
            (Action::Nothing, _) => return Ok(None),
            (Action::Tamp | Action::UrgentTamp, _) => {
                let sd_before_mm = metric(section.levels_m) * 1e3;
                let kind = if action == Action::UrgentTamp {
                    EventKind::UrgentTamping
                } else {
                    EventKind::Tamping
                };
                (
                    kind,
                    self.recovery.draw_sd_after_mm(sd_before_mm, rng),
                    self.memory_fraction,
                )
            }
            (Action::Renew, Some(Renewal::Renew { sd_after_mm })) => {
                (EventKind::Renewal, *sd_after_mm, 0.0)
            }
            (Action::Renew, _) => {
                return Err(Error::input(
                    "renewal requested but the policy has no renewal = { kind = \"renew\" }",
                ));
            }
        };
        let mut lift_mm = vec![0.0; section.levels_m.len()];
        let restoration = restore_section(
            section.levels_m,
            section.design_m,
            target_mm * 1e-3,
            memory,
            metric,
            rng,
            &mut lift_mm,
        )?;
        let growth = 1.0 + self.rate_increase_per_tamping;
        // Shenton's L is the lift of the tamped track, one value for the worked length (see
        // `SleeperState::tamp`), not each sleeper's own.
        let mean_lift_mm = lift_mm.iter().sum::<f64>() / lift_mm.len() as f64;
        for sleeper in section.sleepers.iter_mut() {
            match kind {
                EventKind::Renewal => sleeper.renew(),
                _ => sleeper.tamp(mean_lift_mm, growth),
            }
        }
        let maintenance = section.maintenance;
        match kind {
            EventKind::Renewal => {
                maintenance.tampings = 0;
                maintenance.renewals += 1;
                lift_mm.iter_mut().for_each(|lift| *lift = 0.0);
            }
            _ => maintenance.tampings += 1,
        }
        maintenance.last_intervention_years = years;
        maintenance.due = None;
        maintenance.urgent_due_years = None;
        let max_lift_mm = lift_mm.iter().copied().fold(0.0, f64::max);
        Ok(Some(Event {
            cycle,
            years,
            end_years: years,
            length_m: section.length_m,
            section: section.index,
            kind,
            sd_before_mm: restoration.sd_before_m * 1e3,
            sd_after_mm: restoration.sd_after_m * 1e3,
            mean_lift_mm: lift_mm.iter().sum::<f64>() / lift_mm.len() as f64,
            max_lift_mm,
        }))
    }
}

#[cfg(test)]
mod tests;
