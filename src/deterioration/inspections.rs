//! Maintenance inside the deterioration loop as infrastructure managers run it: the inspection
//! clock (recording-car runs every `inspection_interval_months`, independent of the force
//! updates), the work due between inspections (response delays, urgent orders), and the speed
//! restrictions on sections with an isolated defect beyond the urgent limit.
//!
//! A restricted section and its run-in (`run_in_m` either side: the whole train runs over it at
//! the restricted speed) take their forces from passes of the same traffic at the restricted
//! speed (vehicles already slower keep theirs), on the same geometry as the line-speed passes;
//! the settlement follows those forces until the urgent tamping lifts the restriction. Where
//! the alignment channel runs, its lateral passes over the zones run at the restricted speed
//! too, so the lateral forces and the alignment's growth follow the restriction as well.
//!
//! With recorded work to replay (`Settings::replay`, calibration's `--events`) the record
//! decides the work instead of the policy: each recorded tamping or renewal is carried out at
//! its time (a point of the loop), the trigger orders nothing and there is no work out of the
//! record. The policy's operating rules still act, because they are not work and the record
//! of work does not hold them: the urgent rule's speed restriction (until a recorded tamping
//! lifts it) and the emergency restriction on a section the traffic cannot run over.
//!
//! A section the traffic cannot run over at line speed even after out-of-plan work gets an
//! emergency speed restriction ([`Care::emergency`]) at the policy's restricted speed (its
//! urgent `restricted_speed_kmh`, else [`EMERGENCY_SPEED_KMH`]), with the same restricted passes.

use rand::Rng;

use super::lateral::{LateralChannel, LateralForces, lateral_passes};
use super::{CycleForces, Passes, Settings, Sleepers, Traffic, cycle_forces, overlay, sleeper_sd};
use crate::error::{Error, Result};
use crate::maintenance::{
    Action, DAYS_PER_YEAR, EMERGENCY_SPEED_KMH, Event, EventKind, Inspection, Policy, RecordedWork,
    Section, SectionCondition, SectionMaintenance, UrgentAction, YEARS_SLACK, lifts_mm,
    retarget_section,
};
use crate::profile::Profile;
use crate::profile::quality::{Limits, QualityMeter, SectionQuality};
use crate::settlement::SleeperState;
use crate::solver::Solver;
use crate::solver::lateral::LateralPass;
use crate::track::curves::Layout;

/// A time point of the loop: an inspection, due work, or the end of a cycle.
#[derive(Debug, Clone, Copy)]
pub(super) struct Point {
    pub cycle: usize,
    pub years: f64,
    /// Million gross tonnes so far.
    pub mgt: f64,
    pub inspect: bool,
}

/// What a time point changed.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Change {
    /// Some section was tamped or renewed (the geometry changed).
    pub worked: bool,
    /// A speed restriction started or ended.
    pub restrictions: bool,
}

/// The loop's maintenance context: clock, urgent limit and restricted-speed passes.
pub(super) struct Care {
    policy: Option<Policy>,
    /// Years between inspections; `None` without calendar time (an inspection per cycle).
    interval_years: Option<f64>,
    /// Index of the next inspection (at `next * interval_years`).
    next: u64,
    /// The worst isolated defect beyond which the urgent rule acts (mm).
    urgent_limit_mm: Option<f64>,
    /// The passes at the restricted speed: built at the start for an urgent speed restriction,
    /// at the first emergency restriction otherwise.
    restricted: Option<Restricted>,
    /// What the restricted passes are built from: the traffic, its solver and the speed.
    slow: Slow,
    /// Forces follow the geometry (otherwise an emergency restriction stays to the horizon:
    /// the forces of the geometry it was imposed on do not change).
    feedback: bool,
    years_per_cycle: f64,
    /// Sample ranges of the sections on the route's grid, and its spacing (m).
    ranges: Vec<(usize, usize)>,
    dx_m: f64,
    /// The recording car's indices, its filter kept from one inspection to the next.
    meter: QualityMeter,
    /// Recorded work to replay, by time (empty: the policy decides), and the next one's index.
    replay: Vec<RecordedWork>,
    replayed: usize,
    /// The tampings of the point just acted on whose recovery is applied at its recording
    /// ([`Care::retarget`]).
    recorded: Vec<Recorded>,
}

/// A tamping whose recovery model gives the SD at the first recording after the work
/// ([`crate::maintenance::Recovery::recorded_after_days`]): what re-targeting it needs.
struct Recorded {
    section: usize,
    /// The section's sleeper levels before the work and as the tamper left them (before the
    /// run-outs), m.
    before_m: Vec<f64>,
    restored_m: Vec<f64>,
    /// The recovery model's drawn SD after, m: the SD the recording is to find.
    target_m: f64,
    /// The work's event in the outcome.
    event: usize,
}

/// What the restricted passes are built from.
struct Slow {
    traffic: Vec<Traffic>,
    solver: Solver,
    dx_m: f64,
    /// Every vehicle's speed over a restricted section (km/h; vehicles already slower keep
    /// theirs).
    speed_kmh: f64,
    /// The lateral channel's curves (pass coordinates), when the channel runs.
    lateral: Option<Layout>,
}

impl Slow {
    /// The passes at the restricted speed (and any lower stretch limit).
    fn passes(&self, sleepers: &Sleepers) -> Result<Restricted> {
        let passes = Passes::new(
            &self.solver,
            &self.traffic,
            self.dx_m,
            Some(self.speed_kmh / 3.6),
            sleepers,
            self.lateral.as_ref(),
        )?;
        let lateral_passes = match &self.lateral {
            Some(curves) => Some(lateral_passes(
                &self.traffic,
                &self.solver,
                self.speed_kmh / 3.6,
                curves,
            )?),
            None => None,
        };
        Ok(Restricted {
            passes,
            lateral_passes,
            forces: None,
            merged: None,
            merged_lateral: None,
        })
    }
}

/// The passes at the restricted speed and the forces they give.
struct Restricted {
    /// At the restricted speed (and any lower stretch limit).
    passes: Passes,
    /// The lateral passes at the restricted speed (runs with the alignment channel).
    lateral_passes: Option<Vec<LateralPass>>,
    /// On the geometry of the line-speed forces; `None` once those changed.
    forces: Option<(CycleForces, Option<LateralForces>)>,
    /// The line-speed forces with the restricted zones' sleepers and sections replaced.
    merged: Option<CycleForces>,
    merged_lateral: Option<LateralForces>,
}

impl Care {
    pub fn new(
        settings: &Settings,
        traffic: &[Traffic],
        solver: &Solver,
        profile: &Profile,
        (ranges, sleepers): (&[(usize, usize)], &Sleepers),
    ) -> Result<Care> {
        let policy = settings.maintenance.clone();
        let line_speed_kmh = traffic
            .iter()
            .map(|t| 3.6 * t.speed_m_s)
            .fold(0.0, f64::max);
        let urgent = policy.as_ref().and_then(|p| p.urgent.as_ref());
        let urgent_limit_mm = urgent
            .map(|u| u.limit_mm(line_speed_kmh))
            .transpose()
            .map_err(|e| Error::input(format!("maintenance.{e}")))?;
        let slow = Slow {
            traffic: traffic.to_vec(),
            solver: solver.clone(),
            dx_m: profile.dx_m,
            speed_kmh: urgent
                .and_then(|u| u.restricted_speed_kmh)
                .unwrap_or(EMERGENCY_SPEED_KMH),
            lateral: settings
                .lateral
                .as_ref()
                .map(|l| l.curves.shifted(profile.x0_m)),
        };
        let restricted = match urgent {
            Some(u) if u.action == UrgentAction::SpeedRestriction => Some(slow.passes(sleepers)?),
            _ => None,
        };
        let interval_years = policy
            .as_ref()
            .filter(|_| settings.years_per_cycle > 0.0)
            .map(|p| p.inspection_interval_months / 12.0);
        let replay = checked_replay(&settings.replay, policy.as_ref(), ranges.len())?;
        Ok(Care {
            policy,
            interval_years,
            next: 1,
            urgent_limit_mm,
            restricted,
            slow,
            feedback: settings.feedback,
            years_per_cycle: settings.years_per_cycle,
            ranges: ranges.to_vec(),
            dx_m: profile.dx_m,
            meter: QualityMeter::new(profile.len(), profile.dx_m),
            replay,
            replayed: 0,
            recorded: Vec::new(),
        })
    }

    /// The next time point after `years` (at most the cycle's `end`) and whether the
    /// sections are inspected there.
    pub fn next_point(
        &self,
        years: f64,
        end: f64,
        maintenance: &[SectionMaintenance],
    ) -> (f64, bool) {
        let Some(interval) = self.interval_years else {
            return (end, self.policy.is_some());
        };
        let inspection = self.next as f64 * interval;
        let due = maintenance
            .iter()
            .flat_map(|m| {
                let planned = m
                    .due
                    .map(|d| d.years.max(d.cycle as f64 * self.years_per_cycle));
                planned.into_iter().chain(m.urgent_due_years)
            })
            .fold(f64::INFINITY, f64::min)
            .max(years);
        let recorded = self
            .replay
            .get(self.replayed)
            .map_or(f64::INFINITY, |w| w.years.max(years));
        let next = inspection.min(due).min(recorded).min(end);
        (next, inspection <= next + YEARS_SLACK)
    }

    /// The forces the traffic puts on the sleepers now: the line-speed ones, with the
    /// restricted zones' from the restricted passes.
    pub fn effective<'a>(&'a self, line: &'a CycleForces) -> &'a CycleForces {
        self.restricted
            .as_ref()
            .and_then(|r| r.merged.as_ref())
            .unwrap_or(line)
    }

    /// The lateral forces the traffic puts on the sleepers now, as [`Care::effective`].
    pub fn effective_lateral<'a>(
        &'a self,
        line: Option<&'a LateralForces>,
    ) -> Option<&'a LateralForces> {
        self.restricted
            .as_ref()
            .and_then(|r| r.merged_lateral.as_ref())
            .or(line)
    }

    /// The line-speed forces were recomputed: the restricted ones are stale.
    pub fn forces_changed(&mut self) {
        if let Some(restricted) = &mut self.restricted {
            restricted.forces = None;
            restricted.merged = None;
            restricted.merged_lateral = None;
        }
    }

    /// Rebuilds the effective forces for the restrictions in force (computing the restricted
    /// passes on `geometry` when needed).
    #[allow(clippy::too_many_arguments)]
    pub fn refresh(
        &mut self,
        profile: &Profile,
        geometry: &[f64],
        (line, line_lateral): (&CycleForces, Option<&LateralForces>),
        sleepers: &Sleepers,
        ranges: &[(usize, usize)],
        settings: &Settings,
        maintenance: &[SectionMaintenance],
        lateral: Option<&LateralChannel>,
    ) -> Result<()> {
        let Some(restricted) = &mut self.restricted else {
            return Ok(());
        };
        let sections: Vec<usize> = (0..maintenance.len())
            .filter(|&k| maintenance[k].restricted_since_years.is_some())
            .collect();
        if sections.is_empty() {
            restricted.merged = None;
            restricted.merged_lateral = None;
            return Ok(());
        }
        if restricted.forces.is_none() {
            let slow_lateral = lateral.zip(restricted.lateral_passes.as_deref());
            restricted.forces = Some(cycle_forces(
                profile,
                geometry,
                &restricted.passes,
                sleepers,
                ranges,
                settings,
                slow_lateral,
                &[],
            )?);
        }
        let (slow, slow_lateral) = restricted.forces.as_ref().expect("computed above");
        let mut merged = line.clone();
        let zones: Vec<(f64, f64)> = sections
            .iter()
            .map(|&k| {
                let (a, b) = ranges[k];
                (
                    profile.x0_m + a as f64 * profile.dx_m - settings.run_in_m,
                    profile.x0_m + b as f64 * profile.dx_m + settings.run_in_m,
                )
            })
            .collect();
        let in_zone: Vec<bool> = sleepers
            .x_m
            .iter()
            .map(|&x| zones.iter().any(|&(a, b)| (a..=b).contains(&x)))
            .collect();
        overlay(&mut merged, slow, &in_zone, &sections);
        restricted.merged = Some(merged);
        restricted.merged_lateral = match (line_lateral, slow_lateral) {
            (Some(line), Some(slow)) => {
                let mut merged = line.clone();
                merged.restrict(slow, &in_zone, &sections);
                Some(merged)
            }
            _ => None,
        };
        Ok(())
    }

    /// Inspects (at an inspection) and carries out the work due at `point`, section by
    /// section: planned work on the policy's trigger first, then the urgent rule.
    #[allow(clippy::too_many_arguments)]
    pub fn act<R: Rng + ?Sized>(
        &mut self,
        point: Point,
        profile: &Profile,
        vertical: &[f64],
        sleepers: &mut Sleepers,
        maintenance: &mut [SectionMaintenance],
        rng: &mut R,
        outcome: &mut super::Outcome,
        mut lateral: Option<&mut LateralChannel>,
        tamped: &mut [bool],
    ) -> Result<Change> {
        let mut change = Change::default();
        let Some(policy) = self.policy.clone() else {
            return Ok(change);
        };
        if !self.replay.is_empty() {
            return self.replay_work(
                &policy,
                point,
                profile,
                vertical,
                sleepers,
                maintenance,
                rng,
                outcome,
                lateral,
                tamped,
            );
        }
        let conditions = self.measure(point, profile, vertical, lateral.as_deref())?;
        let (cycle, years) = (point.cycle as u64, point.years);
        let mut actions = vec![Action::Nothing; sleepers.spans.len()];
        for section in 0..sleepers.spans.len() {
            let length_m = self.length_m(section);
            let m = &mut maintenance[section];
            let condition = conditions.as_ref().map(|c| c[section]);
            let mut action = Action::Nothing;
            let mut decided = None;
            if let Some(condition) = condition.or(m.due.map(|_| SectionCondition::default())) {
                let pending = m.due.is_some();
                action = policy.decide(m, cycle, years, condition);
                if conditions.is_some() {
                    let ordered = !pending && m.due.is_some();
                    decided = work_kind(action)
                        .or_else(|| work_kind(policy.next_action(m)).filter(|_| ordered));
                }
            }
            if action == Action::Nothing {
                if let (Some(condition), Some(limit)) = (condition, self.urgent_limit_mm) {
                    let order = policy.urgent_decision(m, years, condition, limit);
                    change.restrictions |= order == Some(EventKind::SpeedRestriction);
                    decided = decided.or(order);
                }
                if m.urgent_due_years
                    .is_some_and(|due| due <= years + YEARS_SLACK)
                {
                    m.urgent_due_years = None;
                    action = policy.urgent_action(m);
                }
            }
            if let Some(condition) = condition {
                outcome.inspections.push(Inspection {
                    cycle,
                    years,
                    mgt: point.mgt,
                    section,
                    length_m,
                    condition,
                    action: decided.or(work_kind(action)),
                });
            }
            actions[section] = action;
        }
        // The sections due now are worked together: adjacent ones form one worked length,
        // whose run-outs lie only at its ends.
        for (section, &action) in actions.iter().enumerate() {
            if action == Action::Nothing {
                continue;
            }
            if self.work(
                &policy,
                action,
                point,
                (section, untouched_ends(&actions, section)),
                sleepers,
                maintenance,
                rng,
                outcome,
                lateral.as_deref_mut(),
                true,
            )? {
                tamped[section] = true;
                change.worked = true;
                change.restrictions |= outcome
                    .events
                    .last()
                    .is_some_and(|e| e.kind == EventKind::SpeedRestriction);
            }
        }
        Ok(change)
    }

    /// Out-of-plan work on `section` when the traffic cannot run over it (a pass diverged
    /// there): the urgent work the policy does next (urgent tamping, or the renewal the cap
    /// on tampings asks for), or with `renew` the policy's renewal (tamping did not help).
    /// Returns why nothing could be done (no policy, or no more work on the section), or
    /// `None` when the section was worked.
    #[allow(clippy::too_many_arguments)]
    pub fn out_of_plan<R: Rng + ?Sized>(
        &mut self,
        point: Point,
        section: usize,
        sleepers: &mut Sleepers,
        maintenance: &mut [SectionMaintenance],
        rng: &mut R,
        outcome: &mut super::Outcome,
        lateral: Option<&mut LateralChannel>,
        renew: bool,
    ) -> Result<Option<String>> {
        let Some(policy) = self.policy.clone() else {
            return Ok(Some(
                "the policy has no maintenance to act on it".to_string(),
            ));
        };
        if !self.replay.is_empty() {
            return Ok(Some(
                "the recorded work is replayed, and the record holds no work out of it".to_string(),
            ));
        }
        let action = match renew {
            true if policy.renews() => Action::Renew,
            true => Action::Nothing,
            false => policy.urgent_action(&maintenance[section]),
        };
        if action == Action::Nothing
            || !self.work(
                &policy,
                action,
                point,
                (section, [true; 2]),
                sleepers,
                maintenance,
                rng,
                outcome,
                lateral,
                false,
            )?
        {
            return Ok(Some(format!(
                "the policy does no more work on section {section}"
            )));
        }
        Ok(None)
    }

    /// How long after a tamping the policy's recovery model's SD after was recorded, years
    /// (`None`: at the work, or no calendar time to count it in).
    pub fn recorded_after_years(&self) -> Option<f64> {
        let days = self.policy.as_ref()?.recovery.recorded_after_days();
        (days > 0.0 && self.years_per_cycle > 0.0).then(|| days / DAYS_PER_YEAR)
    }

    /// The tampings of the point are re-targeted.
    pub fn retargeted(&mut self) {
        self.recorded.clear();
    }

    /// The sections of the tampings waiting for [`Care::retarget`] (empty: none).
    pub fn recorded_spans(&self, sleepers: &Sleepers) -> Vec<(usize, usize)> {
        self.recorded
            .iter()
            .map(|r| sleepers.spans[r.section])
            .collect()
    }

    /// The recovery applied at its recording (docs/settlement.md §10): the recovery model's
    /// SD after is what the recording car found at its first run after the work, so it
    /// already holds the rapid settlement of that time, which the loop adds itself. Each
    /// tamping of the point just acted on is re-sized ([`retarget_section`], the tamper's
    /// shape and line kept) so that the settlement `drop_m` (m per sleeper, downwards
    /// positive: what the traffic puts on the tamped sleepers in `recorded_after_years`, from
    /// the loop's own law and forces) leaves the drawn SD; then the lifts (Shenton's L), the
    /// run-outs and the events follow the new levels. The tampings stay for another pass
    /// (with the forces of the levels this one left) until [`Care::retargeted`].
    pub fn retarget(
        &mut self,
        sleepers: &mut Sleepers,
        drop_m: &[f64],
        outcome: &mut super::Outcome,
    ) -> Result<()> {
        let Some(policy) = &self.policy else {
            return Ok(());
        };
        // Work done on the section since (out of plan, after the passes that followed) stands.
        self.recorded.retain(|work| {
            !outcome.events[work.event + 1..]
                .iter()
                .any(|e| e.section == work.section && e.kind != EventKind::SpeedRestriction)
        });
        let recorded = &self.recorded;
        for work in recorded {
            let (a, b) = sleepers.spans[work.section];
            let spacing = section_spacing_m(&sleepers.x_m, (a, b));
            let metric = |levels: &[f64]| sleeper_sd(levels, spacing);
            let mut levels = work.restored_m.clone();
            retarget_section(&mut levels, &drop_m[a..b], work.target_m, &metric)?;
            let mut lift_mm = vec![0.0; levels.len()];
            lifts_mm(&work.before_m, &levels, &mut lift_mm);
            let mean_lift_mm = lift_mm.iter().sum::<f64>() / lift_mm.len() as f64;
            for (k, s) in (a..b).enumerate() {
                sleepers.change_m[s] = levels[k] - sleepers.base_m[s];
                sleepers.states[s].lift_mm = mean_lift_mm.max(0.0);
            }
            let event = &mut outcome.events[work.event];
            event.mean_lift_mm = mean_lift_mm;
            event.max_lift_mm = lift_mm.iter().copied().fold(0.0, f64::max);
        }
        for work in recorded {
            let (a, b) = sleepers.spans[work.section];
            if policy.run_out_m > 0.0 {
                run_out(sleepers, (a, b), policy.run_out_m);
            }
            let spacing = section_spacing_m(&sleepers.x_m, (a, b));
            let levels: Vec<f64> = (a..b)
                .map(|s| sleepers.base_m[s] + sleepers.change_m[s])
                .collect();
            outcome.events[work.event].sd_after_mm = 1e3 * sleeper_sd(&levels, spacing);
        }
        Ok(())
    }

    /// Whether a maintenance policy decides the work (not without one, nor when recorded
    /// work is replayed).
    pub fn decides(&self) -> bool {
        self.policy.is_some() && self.replay.is_empty()
    }

    /// Whether recorded work is replayed (calibration's `--events`).
    pub fn replays(&self) -> bool {
        !self.replay.is_empty()
    }

    /// Whether the policy renews ballast (the escalation when tamping does not help).
    pub fn renews(&self) -> bool {
        self.policy.as_ref().is_some_and(Policy::renews)
    }

    /// An emergency speed restriction on `section` from `years` (the passes at the restricted
    /// speed built if needed); returns the restricted speed (km/h), or `None` without a
    /// maintenance policy (nobody to impose it).
    pub fn emergency(
        &mut self,
        years: f64,
        section: usize,
        maintenance: &mut [SectionMaintenance],
        sleepers: &Sleepers,
    ) -> Result<Option<f64>> {
        let Some(policy) = &self.policy else {
            return Ok(None);
        };
        if self.restricted.is_none() {
            self.restricted = Some(self.slow.passes(sleepers)?);
        }
        policy.emergency_restriction(&mut maintenance[section], years);
        Ok(Some(self.slow.speed_kmh))
    }

    /// After passes at line speed that ran: ends the emergency restrictions of the sections
    /// worked under one (they can be run over again) at `point`, and clears the check of those
    /// imposed afresh (they go on from their old start). Returns whether one ended.
    pub fn end_checked_restrictions(
        &self,
        point: Point,
        maintenance: &mut [SectionMaintenance],
        events: &mut Vec<Event>,
    ) -> bool {
        let mut ended = false;
        for (section, m) in maintenance.iter_mut().enumerate() {
            if !std::mem::take(&mut m.emergency_check) || m.emergency {
                continue;
            }
            let length_m = self.length_m(section);
            if let Some(event) =
                m.lift_restriction(point.cycle as u64, point.years, section, length_m)
            {
                events.push(event);
                ended = true;
            }
        }
        ended
    }

    /// Closes the restrictions still in force at the horizon (their events end there).
    pub fn close(
        &self,
        cycles: usize,
        maintenance: &mut [SectionMaintenance],
        events: &mut Vec<Event>,
    ) {
        let horizon = cycles as f64 * self.years_per_cycle;
        for (section, m) in maintenance.iter_mut().enumerate() {
            let length_m = self.length_m(section);
            if let Some(event) = m.lift_restriction(cycles as u64, horizon, section, length_m) {
                events.push(event);
            }
        }
    }

    /// The quality indices of the running surface `vertical` (from `x0_m`) over the sample
    /// `ranges` of the sections with `limits`, through the recording car's kept filter (the
    /// outputs' rows measure the route the inspections do).
    pub fn sections(
        &mut self,
        vertical: &[f64],
        x0_m: f64,
        ranges: &[(usize, usize)],
        limits: Limits,
    ) -> Vec<SectionQuality> {
        self.meter.sections_over(vertical, x0_m, ranges, limits)
    }

    /// At an inspection (which advances the clock), what the recording car measures; `None`
    /// at other points.
    fn measure(
        &mut self,
        point: Point,
        profile: &Profile,
        vertical: &[f64],
        lateral: Option<&LateralChannel>,
    ) -> Result<Option<Vec<SectionCondition>>> {
        if !point.inspect {
            return Ok(None);
        }
        self.next += 1;
        Ok(Some(self.conditions(profile, vertical, lateral)?))
    }

    /// What the recording car measures per section: the outputs' indices on the loaded
    /// surface (D1) and, with the lateral channel, the alignment SD.
    fn conditions(
        &mut self,
        profile: &Profile,
        vertical: &[f64],
        lateral: Option<&LateralChannel>,
    ) -> Result<Vec<SectionCondition>> {
        let indices =
            self.meter
                .sections_over(vertical, profile.x0_m, &self.ranges, Default::default());
        let lateral_sd_mm = lateral.map(|channel| channel.section_sd_mm(profile, &self.ranges));
        Ok(indices
            .iter()
            .enumerate()
            .map(|(k, q)| SectionCondition {
                sd_mm: 1e3 * q.sd_d1_m,
                worst_defect_mm: 1e3 * q.max_abs_d1_m,
                lateral_sd_mm: lateral_sd_mm.as_ref().map(|sd| sd[k]),
            })
            .collect())
    }

    /// Carries out `action` on `section` at `point` (levels, states, alignment), records its
    /// event and lifts the section's speed restriction; false if nothing was done. `untouched`
    /// says whether the track before and after the section is left as it is (not worked at
    /// this point): there the consolidation a tamping restarts tapers out over the run-out
    /// ([`run_out_share`]). With `retarget`, a tamping whose recovery model gives the SD at the
    /// first recording after the work is kept for [`Care::retarget`] (out-of-plan work is
    /// not: it is checked by passes on the geometry it leaves at once).
    #[allow(clippy::too_many_arguments)]
    fn work<R: Rng + ?Sized>(
        &mut self,
        policy: &Policy,
        action: Action,
        point: Point,
        (section, untouched): (usize, [bool; 2]),
        sleepers: &mut Sleepers,
        maintenance: &mut [SectionMaintenance],
        rng: &mut R,
        outcome: &mut super::Outcome,
        lateral: Option<&mut LateralChannel>,
        retarget: bool,
    ) -> Result<bool> {
        let (a, b) = sleepers.spans[section];
        let spacing = section_spacing_m(&sleepers.x_m, (a, b));
        let metric = |levels: &[f64]| sleeper_sd(levels, spacing);
        let (cycle, years) = (point.cycle as u64, point.years);
        let length_m = self.length_m(section);
        let mut levels: Vec<f64> = (a..b)
            .map(|s| sleepers.base_m[s] + sleepers.change_m[s])
            .collect();
        // The run-out sleepers' states before the work (tamping is rare: a small allocation).
        let tapered: Vec<(usize, f64, SleeperState)> = (a..b)
            .filter_map(|s| {
                let share = run_out_share(sleepers, (a, b), untouched, policy.run_out_m, s);
                (share < 1.0).then(|| (s, share, sleepers.states[s].clone()))
            })
            .collect();
        let before_m = levels.clone();
        let event = policy.intervene(
            action,
            cycle,
            years,
            Section {
                index: section,
                length_m,
                levels_m: &mut levels,
                design_m: &sleepers.base_m[a..b],
                sleepers: &mut sleepers.states[a..b],
                maintenance: &mut maintenance[section],
            },
            &metric,
            rng,
        )?;
        let Some(mut event) = event else {
            return Ok(false);
        };
        if retarget && event.kind != EventKind::Renewal && self.recorded_after_years().is_some() {
            self.recorded.push(Recorded {
                section,
                before_m,
                restored_m: levels.clone(),
                target_m: 1e-3 * event.sd_after_mm,
                event: outcome.events.len(),
            });
        }
        for (k, s) in (a..b).enumerate() {
            sleepers.change_m[s] = levels[k] - sleepers.base_m[s];
        }
        if event.kind != EventKind::Renewal {
            taper_consolidation(&mut sleepers.states, &tapered);
        }
        if policy.run_out_m > 0.0 {
            run_out(sleepers, (a, b), policy.run_out_m);
            for (k, s) in (a..b).enumerate() {
                levels[k] = sleepers.base_m[s] + sleepers.change_m[s];
            }
            event.sd_after_mm = 1e3 * metric(&levels);
        }
        if let Some(channel) = lateral {
            channel.line(policy, (a, b), &metric, rng)?;
        }
        outcome.events.push(event);
        // An emergency restriction stays until the line-speed traffic runs over the section
        // again: with feedback the passes that follow the work check it (see
        // `Track::runnable_forces`); without, the forces stay those of the geometry it was
        // imposed on, so it stays.
        let m = &mut maintenance[section];
        if m.emergency {
            if self.feedback {
                m.emergency = false;
                m.emergency_check = true;
            }
        } else if let Some(lifted) = m.lift_restriction(cycle, years, section, length_m) {
            outcome.events.push(lifted);
        }
        Ok(true)
    }

    /// The replayed counterpart of [`Care::act`]: measures the sections at an inspection and
    /// carries out the recorded work due by `point` (a renewal where a section has both).
    #[allow(clippy::too_many_arguments)]
    fn replay_work<R: Rng + ?Sized>(
        &mut self,
        policy: &Policy,
        point: Point,
        profile: &Profile,
        vertical: &[f64],
        sleepers: &mut Sleepers,
        maintenance: &mut [SectionMaintenance],
        rng: &mut R,
        outcome: &mut super::Outcome,
        mut lateral: Option<&mut LateralChannel>,
        tamped: &mut [bool],
    ) -> Result<Change> {
        let conditions = self.measure(point, profile, vertical, lateral.as_deref())?;
        let mut actions = vec![Action::Nothing; sleepers.spans.len()];
        let restricts = policy
            .urgent
            .as_ref()
            .is_some_and(|u| u.action == UrgentAction::SpeedRestriction);
        while let Some(work) = self
            .replay
            .get(self.replayed)
            .filter(|w| w.years <= point.years + YEARS_SLACK)
        {
            let action = &mut actions[work.section];
            if *action != Action::Renew {
                *action = work.action;
            }
            self.replayed += 1;
        }
        let mut change = Change::default();
        for (section, &action) in actions.iter().enumerate() {
            if let Some(condition) = conditions.as_ref().map(|c| c[section]) {
                // The urgent rule's restriction, without its work order (the record holds the
                // work; an order left pending would be due for ever).
                let m = &mut maintenance[section];
                let restriction = match self.urgent_limit_mm {
                    Some(limit) if restricts && action == Action::Nothing => {
                        let order = policy.urgent_decision(m, point.years, condition, limit);
                        m.urgent_due_years = None;
                        order
                    }
                    _ => None,
                };
                change.restrictions |= restriction.is_some();
                outcome.inspections.push(Inspection {
                    cycle: point.cycle as u64,
                    years: point.years,
                    mgt: point.mgt,
                    section,
                    length_m: self.length_m(section),
                    condition,
                    action: work_kind(action).or(restriction),
                });
            }
            if action != Action::Nothing
                && self.work(
                    policy,
                    action,
                    point,
                    (section, untouched_ends(&actions, section)),
                    sleepers,
                    maintenance,
                    rng,
                    outcome,
                    lateral.as_deref_mut(),
                    true,
                )?
            {
                tamped[section] = true;
                change.worked = true;
            }
        }
        Ok(change)
    }

    /// Section length on the route's grid (m).
    fn length_m(&self, section: usize) -> f64 {
        let (a, b) = self.ranges[section];
        (b - a) as f64 * self.dx_m
    }
}

/// The sleeper spacing of a section's levels for the D1 band-pass (m): the route's first gap on
/// one grid (as it always was), the section's mean gap where its spacing changes (a bridge
/// deck's closer sleepers; the band-pass then takes the levels as equally spaced, which
/// misplaces wavelengths across the change by at most the ratio of the spacings).
fn section_spacing_m(x_m: &[f64], (a, b): (usize, usize)) -> f64 {
    if x_m.len() < 2 {
        return 1.0;
    }
    let first = x_m[1] - x_m[0];
    if b < a + 2 {
        return first;
    }
    let mean = (x_m[b - 1] - x_m[a]) / (b - a - 1) as f64;
    if (mean / first - 1.0).abs() < 1e-9 {
        first
    } else {
        mean
    }
}

/// Ramps the new levels of the worked sleepers `a..b` out to the neighbours over `length_m`
/// at each end (`Policy::run_out_m`): the step δ between the end sleeper and its outside
/// neighbour is taken out in full at the neighbour and not at all `length_m` away, linearly
/// between (a gradient δ / `length_m`). Both steps are measured before either ramp. A
/// neighbour worked at the same point is ramped to as well (its new level), which joins the
/// two sections' design lines.
fn run_out(sleepers: &mut Sleepers, (a, b): (usize, usize), length_m: f64) {
    let level = |s: usize| sleepers.base_m[s] + sleepers.change_m[s];
    let start = (a > 0).then(|| (a - 1, level(a) - level(a - 1)));
    let end = (b < sleepers.x_m.len()).then(|| (b, level(b - 1) - level(b)));
    for (outside, step) in start.into_iter().chain(end) {
        let x0 = sleepers.x_m[outside];
        for s in a..b {
            let weight = 1.0 - (sleepers.x_m[s] - x0).abs() / length_m;
            if weight > 0.0 {
                sleepers.change_m[s] -= step * weight;
            }
        }
    }
}

/// The share of a full tamping that sleeper `s` of the worked sleepers `a..b` gets: 1 inside,
/// falling linearly to 0 at the outside neighbour across each run-out of `length_m` at an end
/// `untouched` marks (the complement of [`run_out`]'s weight, so the consolidation a tamping
/// restarts tapers out with its lift: docs/settlement.md §10, [M]). 1 everywhere without a
/// run-out.
fn run_out_share(
    sleepers: &Sleepers,
    (a, b): (usize, usize),
    untouched: [bool; 2],
    length_m: f64,
    s: usize,
) -> f64 {
    if length_m <= 0.0 {
        return 1.0;
    }
    let outside = [
        (untouched[0] && a > 0).then(|| a - 1),
        (untouched[1] && b < sleepers.x_m.len()).then_some(b),
    ];
    outside
        .into_iter()
        .flatten()
        .map(|n| ((sleepers.x_m[s] - sleepers.x_m[n]).abs() / length_m).min(1.0))
        .fold(1.0, f64::min)
}

/// Gives each run-out sleeper (index, share, state before the work) its share of the tamping
/// ([`SleeperState::taper_tamping`]).
fn taper_consolidation(states: &mut [SleeperState], tapered: &[(usize, f64, SleeperState)]) {
    for (s, share, before) in tapered {
        states[*s].taper_tamping(before, *share);
    }
}

/// Whether the track before and after `section` is left untouched at this point (no section
/// there, or one with nothing to do): where a tamping's run-outs go.
fn untouched_ends(actions: &[Action], section: usize) -> [bool; 2] {
    let idle = |k: Option<usize>| {
        k.and_then(|k| actions.get(k))
            .is_none_or(|a| *a == Action::Nothing)
    };
    [idle(section.checked_sub(1)), idle(Some(section + 1))]
}

/// The recorded work in time order, checked: tamping or renewal on an existing section, a
/// policy to take the recovery from, and its renewal SD for a renewal.
fn checked_replay(
    replay: &[RecordedWork],
    policy: Option<&Policy>,
    sections: usize,
) -> Result<Vec<RecordedWork>> {
    if replay.is_empty() {
        return Ok(Vec::new());
    }
    let Some(policy) = policy else {
        return Err(Error::input(
            "recorded work needs the policy's maintenance (its recovery model) to replay it",
        ));
    };
    for work in replay {
        let at = || {
            format!(
                "recorded work at {} years on section {}",
                work.years, work.section
            )
        };
        if work.section >= sections {
            return Err(Error::input(format!(
                "{}: the route has {sections} sections",
                at()
            )));
        }
        match work.action {
            Action::Tamp => {}
            Action::Renew if policy.renews() => {}
            Action::Renew => {
                return Err(Error::input(format!(
                    "{}: a renewal needs the policy's maintenance.renewal = {{ kind = \"renew\", \
                     sd_after_mm = ... }} (the SD after renewal)",
                    at()
                )));
            }
            other => {
                return Err(Error::input(format!(
                    "{}: only tamping and renewal are replayed, not {other:?}",
                    at()
                )));
            }
        }
    }
    let mut sorted = replay.to_vec();
    sorted.sort_by(|a, b| a.years.total_cmp(&b.years).then(a.section.cmp(&b.section)));
    Ok(sorted)
}

/// The event kind of an action (`None` for nothing).
fn work_kind(action: Action) -> Option<EventKind> {
    match action {
        Action::Nothing => None,
        Action::Tamp => Some(EventKind::Tamping),
        Action::Renew => Some(EventKind::Renewal),
        Action::UrgentTamp => Some(EventKind::UrgentTamping),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_out_ramps_a_step_out_at_the_gradient_step_over_length() {
        // 100 sleepers at 0.5 m; sleepers 40..80 worked 10 mm above their neighbours.
        let n = 100;
        let mut sleepers = Sleepers {
            x_m: (0..n).map(|i| 0.5 * i as f64).collect(),
            base_m: vec![0.0; n],
            change_m: (0..n)
                .map(|i| if (40..80).contains(&i) { 0.01 } else { 0.0 })
                .collect(),
            states: vec![SleeperState::default(); n],
            beta_per_m: 1.0,
            seat_stiffness_n_per_m: vec![60e6; n],
            section: vec![None; n],
            spans: vec![(40, 80)],
            settlement_scale: vec![1.0; n],
            speed_limit_m_s: vec![None; n],
            section_limit_m_s: vec![None],
        };
        run_out(&mut sleepers, (40, 80), 10.0);
        let level_mm = |i: usize| 1e3 * sleepers.change_m[i];
        // d metres from the outside neighbour the level is 10 mm x d / 10 m (1:1000).
        for i in 40..80 {
            let d = (0.5 * (i as f64 - 39.0)).min(0.5 * (80.0 - i as f64));
            let expected = 10.0 * (d / 10.0).min(1.0);
            assert!(
                (level_mm(i) - expected).abs() < 1e-9,
                "{i}: {}",
                level_mm(i)
            );
        }
        // The neighbours are untouched.
        assert_eq!(level_mm(39), 0.0);
        assert_eq!(level_mm(80), 0.0);
    }
}
