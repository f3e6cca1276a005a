//! The Monte-Carlo engine: realisations x policies of the deterioration loop, in parallel on
//! rayon, with seeding that makes every result a pure function of the scenario and its seed;
//! shards (for cluster arrays); the executor (`Plan::execute`: items in parallel into a
//! `Checkpoint`, failing fast) and the output tables streamed from it (`Plan::write_tables`,
//! memory bounded whatever the number of realisations).
//!
//! **Streams** (see `rng`): a realisation's route — random profile, defect sizes, ballast
//! variability — comes from (seed, "scenario", name, "realisation", r, purpose), shared by all
//! policies (common random numbers: policies are compared on the same track, which makes their
//! differences far less noisy); the tamping scatter comes from (seed, "scenario", name,
//! "policy", policy name, "realisation", r, "maintenance"). No stream depends on thread order,
//! thread count or shard.
//!
//! **Shards**: work items are the (policy, realisation) pairs in scenario order; shard K of N
//! (0 <= K < N) takes the items whose index is K mod N. Output rows are always in item order, so
//! merging parts gives the same bytes as an unsharded run.
//!
//! **Spectra**: each item also gives the Welch PSD (Hann, 50 % overlap, `WelchOptions::default_for`)
//! of its running surface at cycle 0 and at the horizon, so planners can compare the spectrum
//! before and after without keeping whole profiles.
//!
//! Depends on `scenario`, `deterioration` and below, and on `output` for tables; never prints
//! (progress goes to an `Observer`). The run directory, its manifest and checkpoint: `rundir`.

pub mod measured;
mod route;
pub mod rundir;
mod summary;

pub use route::RouteColumns;
pub use rundir::{Checkpoint, Observer};
pub use summary::{SummaryBuilder, percentile, summary_table};

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::deterioration::{
    self, ForceUpdates, LateralSettings, Outcome, Settings, Stretch, Traffic, Variability,
};
use crate::error::{Error, Result};
use crate::maintenance::Policy as MaintenancePolicy;
use crate::output::{Column, ParquetStream, Table};
use crate::profile::quality::Limits;
use crate::profile::{self, Amplitudes, ProfileSpec};
use crate::psd::{Band, Psd};
use crate::rng::{self, Label};
use crate::scenario::{Ballast, DefectLimits, Scenario};
use crate::settlement::Law;
use crate::solver::{Options, Piece, Solver, TrackLayout};
use crate::track::Track;
use crate::track::curves::{CurvedStretch, Layout};
use crate::vehicle::Vehicle;

/// Output schema version (bump when a column changes).
pub const SCHEMA_VERSION: u32 = 3;

/// One policy, resolved: vehicles loaded, volumes turned into vehicles per cycle.
#[derive(Debug, Clone)]
pub struct PolicyPlan {
    /// The policy's name.
    pub name: String,
    /// Its vehicles with speeds and volumes per cycle.
    pub traffic: Vec<Traffic>,
    /// Force-update cycles over the horizon.
    pub cycles: usize,
    /// Calendar length of a cycle (years).
    pub years_per_cycle: f64,
    /// The deterioration run's settings.
    pub settings: Settings,
}

/// A scenario resolved into everything a realisation needs.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The scenario as validated.
    pub scenario: Scenario,
    /// What each realisation's profile is drawn from.
    pub profile: ProfileSpec,
    /// The track model and its layout.
    pub solver: Solver,
    /// The policies, in scenario order.
    pub policies: Vec<PolicyPlan>,
    /// The segment and km-post columns of the per-section rows.
    pub route_columns: RouteColumns,
    /// The measured initial geometry (`route.initial_profile`), laid over each draw.
    pub measured: Option<measured::Measured>,
}

/// A (policy, realisation) pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Item {
    /// Policy index.
    pub policy: usize,
    /// Realisation index.
    pub realisation: u64,
}

/// A shard of the items: index K of N, 0 <= K < N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// K, from 0.
    pub index: u64,
    /// N, the number of shards.
    pub count: u64,
}

impl Shard {
    /// The shard of a Slurm array task: K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN (MIN
    /// defaults to 0), N = SLURM_ARRAY_TASK_COUNT.
    pub fn from_slurm(env: impl Fn(&str) -> Option<String>) -> Result<Shard> {
        let read = |name: &str| -> Result<Option<u64>> {
            env(name)
                .map(|v| {
                    v.trim()
                        .parse::<u64>()
                        .map_err(|_| Error::input(format!("{name} = '{v}' is not a whole number")))
                })
                .transpose()
        };
        let id = read("SLURM_ARRAY_TASK_ID")?.ok_or_else(|| {
            Error::input("SLURM_ARRAY_TASK_ID is not set (not inside a Slurm array job)")
        })?;
        let count = read("SLURM_ARRAY_TASK_COUNT")?
            .ok_or_else(|| Error::input("SLURM_ARRAY_TASK_COUNT is not set"))?;
        let min = read("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let index = id.checked_sub(min).ok_or_else(|| {
            Error::input(format!("task id {id} is below the array minimum {min}"))
        })?;
        if count == 0 || index >= count {
            return Err(Error::input(format!(
                "task {index} (id {id} - min {min}) is not below the task count {count}; \
                 submit a contiguous array such as --array=0-{}",
                count.saturating_sub(1)
            )));
        }
        Ok(Shard { index, count })
    }
}

/// Resolves a scenario: PSD, track, vehicles and volumes. `file` names it in messages.
pub fn plan(scenario: Scenario, file: &str) -> Result<Plan> {
    let route = &scenario.route;
    let [low, high] = route.irregularity.band_m;
    let vertical: Option<Psd> = crate::output::resolve_psd(
        &route.irregularity.vertical_psd,
        &format!("{file}: route.irregularity.vertical_psd"),
    )?;
    let lateral = match &route.irregularity.lateral_psd {
        Some(name) => {
            crate::output::resolve_psd(name, &format!("{file}: route.irregularity.lateral_psd"))?
        }
        None => None,
    };
    let profile = ProfileSpec {
        length_m: route.length_m,
        dx_m: route.dx_m,
        band: Band::new(low, high)?,
        vertical,
        lateral,
        defects: scenario.defect_specs(file)?,
        amplitudes: Amplitudes::Fixed,
    };
    let options = Options {
        integrator: route.integrator,
        ..Options::default()
    };
    let solver = Solver::on_layout(route.solver, track_layout(&scenario, file)?, options);
    let policies = scenario
        .policies
        .iter()
        .enumerate()
        .map(|(i, _)| plan_policy(&scenario, i, file))
        .collect::<Result<Vec<_>>>()?;
    // Each vehicle must run on this track at its speed: prepare once to surface errors early.
    for policy in &policies {
        for traffic in &policy.traffic {
            solver
                .prepare(&traffic.vehicle, traffic.speed_m_s, route.dx_m)
                .map_err(|e| Error::input(format!("{file}: policy '{}': {e}", policy.name)))?;
        }
    }
    Ok(Plan {
        route_columns: RouteColumns::new(&scenario)?,
        measured: measured::Measured::load(&scenario, file)?,
        scenario,
        profile,
        solver,
        policies,
    })
}

fn plan_policy(scenario: &Scenario, index: usize, file: &str) -> Result<PolicyPlan> {
    let policy = &scenario.policies[index];
    let mut vehicles = Vec::new();
    for (j, spec) in policy.traffic.iter().enumerate() {
        let vehicle = Vehicle::load(&spec.vehicle).map_err(|e| {
            Error::input(format!("{file}: policy[{index}].traffic[{j}].vehicle: {e}"))
        })?;
        if scenario.lateral && vehicle.lateral.is_none() {
            return Err(Error::input(format!(
                "{file}: policy[{index}].traffic[{j}].vehicle '{}' has no [lateral] table, which \
                 lateral = true needs (two-axle vehicles with lateral data: hunt-wagon-a, \
                 hunt-wagon-b)",
                vehicle.name
            )));
        }
        let tonnes = vehicle.total_mass_kg() / 1000.0;
        let per_year = match (spec.per_year, spec.mgt_per_year) {
            (Some(n), _) => n,
            (None, Some(mgt)) => mgt * 1e6 / tonnes,
            (None, None) => 0.0,
        };
        vehicles.push((vehicle, spec.speed_kmh / 3.6, per_year, tonnes));
    }
    let mgt_per_year: f64 = vehicles.iter().map(|(_, _, n, t)| n * t * 1e-6).sum();
    let nominal_years = match (scenario.cycle.years, scenario.cycle.mgt) {
        (Some(years), _) => years,
        (None, Some(mgt)) if mgt_per_year > 0.0 => mgt / mgt_per_year,
        _ => scenario.horizon_years,
    };
    // Whole cycles that end exactly at the horizon.
    let cycles = ((scenario.horizon_years / nominal_years) - 1e-9)
        .ceil()
        .max(1.0) as usize;
    let years_per_cycle = scenario.horizon_years / cycles as f64;
    let traffic: Vec<Traffic> = vehicles
        .into_iter()
        .map(|(vehicle, speed_m_s, per_year, _)| Traffic {
            vehicle,
            speed_m_s,
            vehicles_per_cycle: per_year * years_per_cycle,
        })
        .collect();
    let inputs = PolicyInputs {
        section_m: scenario.route.section_m,
        ballast: &scenario.route.ballast,
        limits: scenario.route.limits,
        law: &scenario.settlement,
        maintenance: policy.maintenance.as_ref(),
        lateral: scenario.lateral,
    };
    let mut settings = Settings {
        stretches: stretches(scenario),
        section_pieces: scenario.section_pieces(),
        force_updates: scenario.route.force_updates,
        ..settings(&inputs, &traffic, cycles, years_per_cycle)
    };
    if let Some(lateral) = settings.lateral.as_mut() {
        lateral.curves = curves(scenario)?;
    }
    Ok(PolicyPlan {
        name: policy.name.clone(),
        traffic,
        cycles,
        years_per_cycle,
        settings,
    })
}

/// What one policy's deterioration run takes from a route and a policy, in the scenario's
/// terms (keys, mm), whether a scenario or the `deteriorate` flags give it.
#[derive(Debug, Clone, Copy)]
pub struct PolicyInputs<'a> {
    /// Section length (m).
    pub section_m: f64,
    /// The route's ballast keys.
    pub ballast: &'a Ballast,
    /// Isolated-defect limits.
    pub limits: DefectLimits,
    /// The settlement law.
    pub law: &'a Law,
    /// The maintenance policy, if any.
    pub maintenance: Option<&'a MaintenancePolicy>,
    /// Evolve the alignment too (the lateral cov from `ballast.lateral_cov`).
    pub lateral: bool,
}

/// Level run-in beyond the longest vehicle before and after the route (m), so that every
/// sleeper sees every axle at the route's ends.
pub const RUN_IN_MARGIN_M: f64 = 30.0;

/// The one place run inputs become `deterioration::Settings` (used by `run` through `plan`
/// and by `deteriorate`): forces recomputed every cycle, initial and final profiles kept.
pub fn settings(
    inputs: &PolicyInputs,
    traffic: &[Traffic],
    cycles: usize,
    years_per_cycle: f64,
) -> Settings {
    let ballast = inputs.ballast;
    let longest = traffic
        .iter()
        .map(|t| t.vehicle.rail_model().length_m())
        .fold(0.0, f64::max);
    Settings {
        cycles,
        feedback: true,
        section_m: inputs.section_m,
        law: inputs.law.clone(),
        settlement_scale: ballast.settlement_scale,
        maintenance: inputs.maintenance.cloned(),
        variability: Variability {
            cov: ballast.variability_cov,
            correlation_m: ballast.correlation_m,
            void_fraction: ballast.void_fraction,
            void_depth_m: 1e-3 * ballast.void_depth_mm,
        },
        limits: inputs.limits.metres(),
        years_per_cycle,
        keep_profiles: false,
        run_in_m: longest + RUN_IN_MARGIN_M,
        lateral: inputs.lateral.then(|| LateralSettings {
            cov: ballast.lateral_cov.unwrap_or(LateralSettings::DEFAULT_COV),
            ..LateralSettings::default()
        }),
        section_pieces: Vec::new(),
        stretches: Vec::new(),
        replay: Vec::new(),
        force_updates: ForceUpdates::default(),
    }
}

/// The tracks along the route: the route's track, or each segment's from its start (route
/// metres are the synthesised profile's, which starts at 0); segments whose tracks cannot share
/// a pass are refused naming them.
fn track_layout(scenario: &Scenario, file: &str) -> Result<TrackLayout> {
    let route = &scenario.route;
    let load = |name: &str, key: &str| {
        Track::load(name).map_err(|e| Error::input(format!("{file}: {key}: {e}")))
    };
    if route.segment.is_empty() {
        return Ok(TrackLayout::uniform(load(&route.track, "route.track")?));
    }
    let pieces = scenario
        .segments()
        .into_iter()
        .map(|s| {
            Ok(Piece {
                start_m: s.start_m,
                track: load(&s.track, &format!("segment '{}' track", s.label))?,
                label: s.label,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    TrackLayout::new(pieces).map_err(|e| Error::input(format!("{file}: route.segments: {e}")))
}

/// The scenario's segments as the loop's stretches; none when the scenario gives no segments
/// (the route's values everywhere, as before segments existed).
fn stretches(scenario: &Scenario) -> Vec<Stretch> {
    if scenario.route.segment.is_empty() {
        return Vec::new();
    }
    scenario
        .segments()
        .iter()
        .map(|s| Stretch {
            start_m: s.start_m,
            end_m: s.end_m,
            settlement_scale: s.settlement_scale,
            variability_cov: s.variability_cov,
            speed_limit_m_s: s.speed_limit_kmh.map(|v| v / 3.6),
        })
        .collect()
}

/// The scenario's curved segments as the lateral channel's layout (route metres).
fn curves(scenario: &Scenario) -> Result<Layout> {
    let curved = scenario.segments().into_iter().filter_map(|s| {
        s.curve.map(|curve| CurvedStretch {
            start_m: s.start_m,
            end_m: s.end_m,
            curve,
        })
    });
    Layout::new(curved.collect())
}

impl Plan {
    /// A fingerprint of everything the results depend on: the scenario, the trackdet and
    /// schema versions, and the resolved track, vehicles, PSDs and solver options (which may
    /// come from files), hashed as serde JSON. Resume reuses work only under the same
    /// fingerprint.
    pub fn fingerprint(&self) -> String {
        use sha2::{Digest, Sha256};
        #[derive(serde::Serialize)]
        struct Inputs<'a> {
            trackdet_version: &'a str,
            schema_version: u32,
            scenario: &'a Scenario,
            solver: &'a str,
            options: &'a Options,
            track: &'a crate::track::TrackData,
            vertical_psd: Option<&'a Psd>,
            lateral_psd: Option<&'a Psd>,
            vehicles: Vec<Vec<&'a Vehicle>>,
            /// The tracks of a layout after the first (none on one track: old fingerprints
            /// unchanged).
            #[serde(skip_serializing_if = "Vec::is_empty")]
            layout_tracks: Vec<&'a crate::track::TrackData>,
        }
        let inputs = Inputs {
            trackdet_version: env!("CARGO_PKG_VERSION"),
            schema_version: SCHEMA_VERSION,
            scenario: &self.scenario,
            solver: crate::scenario::solver_name(self.solver.kind),
            options: &self.solver.options,
            track: &self.solver.track.data,
            vertical_psd: self.profile.vertical.as_ref(),
            lateral_psd: self.profile.lateral.as_ref(),
            vehicles: self
                .policies
                .iter()
                .map(|p| p.traffic.iter().map(|t| &t.vehicle).collect())
                .collect(),
            layout_tracks: self.solver.layout.tracks()[1..]
                .iter()
                .map(|t| &t.data)
                .collect(),
        };
        let json = serde_json::to_string(&inputs).expect("the inputs serialise");
        crate::output::hex(&Sha256::digest(json.as_bytes()))
    }

    /// Every item in canonical order: policies in scenario order, realisations ascending.
    pub fn items(&self) -> Vec<Item> {
        (0..self.policies.len())
            .flat_map(|policy| {
                (0..self.scenario.realisations).map(move |realisation| Item {
                    policy,
                    realisation,
                })
            })
            .collect()
    }

    /// The items of one shard.
    pub fn shard_items(&self, shard: Option<Shard>) -> Vec<Item> {
        self.items()
            .into_iter()
            .enumerate()
            .filter(|(i, _)| shard.is_none_or(|s| *i as u64 % s.count == s.index))
            .map(|(_, item)| item)
            .collect()
    }

    fn route_prefix(&self, realisation: u64) -> Vec<Label<'_>> {
        vec![
            Label::Text("scenario"),
            Label::Text(&self.scenario.name),
            Label::Text("realisation"),
            Label::Number(realisation),
        ]
    }

    /// Runs one item.
    pub fn run_item(&self, item: Item) -> Result<Outcome> {
        let policy = &self.policies[item.policy];
        let seed = self.scenario.seed;
        let prefix = self.route_prefix(item.realisation);
        let mut profile = profile::generate(&self.profile, seed, &prefix)?;
        if let Some(measured) = &self.measured {
            measured.apply(&mut profile);
        }
        let mut ballast_path = prefix.clone();
        ballast_path.push(Label::Text("ballast"));
        let mut ballast = rng::stream(seed, &ballast_path);
        let mut maintenance = rng::stream(
            seed,
            &[
                Label::Text("scenario"),
                Label::Text(&self.scenario.name),
                Label::Text("policy"),
                Label::Text(&policy.name),
                Label::Text("realisation"),
                Label::Number(item.realisation),
                Label::Text("maintenance"),
            ],
        );
        deterioration::run(
            &profile,
            &self.solver,
            &policy.traffic,
            &policy.settings,
            &mut ballast,
            &mut maintenance,
        )
        .map_err(|e| {
            Error::Numerics(format!(
                "policy '{}', realisation {}: {e}",
                policy.name, item.realisation
            ))
        })
    }

    /// Runs `items` on `threads` threads (0 = all cores) into `checkpoint`, telling
    /// `observer` as items finish. With `resume`, items complete in the checkpoint are kept.
    /// Fails fast: after the first failure no further item starts, and its error is returned.
    /// Memory holds only the items in flight.
    pub fn execute(
        &self,
        items: &[Item],
        threads: usize,
        checkpoint: &dyn Checkpoint,
        resume: bool,
        observer: &dyn Observer,
    ) -> Result<()> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::input(format!("threads {threads}: {e}")))?;
        // An item is reused when its tables read back (a damaged one is recomputed).
        let reused: Vec<bool> = if resume {
            pool.install(|| {
                items
                    .par_iter()
                    .map(|&item| checkpoint.load(item).is_ok_and(|t| t.is_some()))
                    .collect()
            })
        } else {
            vec![false; items.len()]
        };
        let total = items.len();
        let done = AtomicUsize::new(reused.iter().filter(|r| **r).count());
        observer.started(total, done.load(Ordering::Relaxed));
        observer.progressed(done.load(Ordering::Relaxed), total);
        pool.install(|| {
            items
                .par_iter()
                .zip(&reused)
                .filter(|(_, reused)| !**reused)
                .try_for_each(|(&item, _)| {
                    let outcome = self.run_item(item)?;
                    checkpoint.save(item, &self.item_tables(item, &outcome))?;
                    observer.progressed(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    Ok(())
                })
        })
    }

    /// Writes the run's tables into `dir` from the items in `checkpoint`, streamed in item
    /// order (one item in memory at a time), and returns the summary table and the run's
    /// warnings.
    pub fn write_tables(
        &self,
        items: &[Item],
        checkpoint: &dyn Checkpoint,
        dir: &std::path::Path,
    ) -> Result<(Table, rundir::Warnings)> {
        let empty = self.empty_tables();
        let path = |name: &str| dir.join(format!("{name}.parquet"));
        let mut streams = rundir::ITEM_TABLES
            .iter()
            .map(|&kind| ParquetStream::create(&path(kind), empty.get(kind).expect("a kind")))
            .collect::<Result<Vec<_>>>()?;
        let mut summary = SummaryBuilder::new(self);
        let mut warnings = rundir::Warnings::default();
        for &item in items {
            let tables = checkpoint.load(item)?.ok_or_else(|| {
                Error::Format(format!(
                    "policy '{}' realisation {}: not in the work directory",
                    self.policies[item.policy].name, item.realisation
                ))
            })?;
            for (stream, kind) in streams.iter_mut().zip(rundir::ITEM_TABLES) {
                stream.push(tables.get(kind).expect("a kind"))?;
            }
            summary.add(&tables.cycles, &tables.events)?;
            warnings.add(&self.policies[item.policy].name, item, &tables.warnings);
        }
        for stream in streams {
            stream.finish()?;
        }
        let cycles_path = path("cycles");
        let table = summary.finish(&|start, end, columns| {
            crate::output::read_parquet_rows(&cycles_path, Some(columns), start, end - start)
        })?;
        crate::output::write_table(&path("summary"), &table)?;
        Ok((table, warnings))
    }

    /// The cycles and events rows of one item.
    pub fn item_tables(&self, item: Item, outcome: &Outcome) -> ItemTables {
        let policy = &self.policies[item.policy];
        let name = &policy.name;
        let settings = &policy.settings;
        let lateral = settings.lateral.is_some();
        let cycles = section_table(&outcome.rows, settings.limits, true, lateral);
        let spectra = spectra_table(outcome, self.profile.dx_m, Some(policy.years_per_cycle));
        let mut tables = ItemTables {
            cycles: keyed(name, item, cycles),
            events: keyed(name, item, events_table(&outcome.events, true)),
            inspections: inspections_table(name, item, &outcome.inspections),
            costs: costs_table(name, item, &self.scenario.costs, outcome),
            spectra: keyed(name, item, spectra),
            warnings: warnings_table(name, item, &outcome.warnings),
        };
        for table in [
            &mut tables.cycles,
            &mut tables.events,
            &mut tables.inspections,
            &mut tables.costs,
        ] {
            let sections = table.i64s("section").unwrap_or_default().to_vec();
            self.route_columns.append(table, &sections);
        }
        tables
    }

    /// Empty tables with the output columns (for joining zero items).
    pub fn empty_tables(&self) -> ItemTables {
        self.item_tables(
            Item {
                policy: 0,
                realisation: 0,
            },
            &Outcome {
                rows: Vec::new(),
                events: Vec::new(),
                inspections: Vec::new(),
                snapshots: Vec::new(),
                type_rows: Vec::new(),
                sleeper_x_m: Vec::new(),
                sleeper_settlement_m: Vec::new(),
                sleeper_lateral_shift_m: Vec::new(),
                warnings: Vec::new(),
            },
        )
    }
}

/// The per-section rows of a deterioration run as a table: `cycle`, (`years`), `mgt`, `axles`,
/// `section`, `start_m`, `end_m`, the indices in mm, settlements in mm, forces in kN, `tamped`,
/// the exceedance counts of the limits that are set, and the alignment's columns when
/// `lateral` (NaN for a row without them). Shared by `run` and `deteriorate`.
pub fn section_table(
    rows: &[deterioration::SectionRow],
    limits: Limits,
    with_years: bool,
    lateral: bool,
) -> Table {
    let f = |get: &dyn Fn(&deterioration::SectionRow) -> f64| {
        Column::F64(rows.iter().map(get).collect())
    };
    let count = |get: &dyn Fn(&deterioration::SectionRow) -> usize| {
        Column::I64(rows.iter().map(|r| get(r) as i64).collect())
    };
    let mut table = Table::new().with("cycle", count(&|r| r.cycle));
    if with_years {
        table.push("years", f(&|r| r.years));
    }
    table.push("mgt", f(&|r| r.mgt));
    table.push("axles", f(&|r| r.axles));
    table.push("section", count(&|r| r.section));
    table.push("start_m", f(&|r| r.quality.start_m));
    table.push("end_m", f(&|r| r.quality.end_m));
    table.push("sd_d1_mm", f(&|r| 1e3 * r.quality.sd_d1_m));
    table.push("sd_d2_mm", f(&|r| 1e3 * r.quality.sd_d2_m));
    table.push("max_abs_d1_mm", f(&|r| 1e3 * r.quality.max_abs_d1_m));
    table.push("mean_settlement_mm", f(&|r| 1e3 * r.mean_settlement_m));
    table.push("max_settlement_mm", f(&|r| 1e3 * r.max_settlement_m));
    table.push("peak_wheel_force_kn", f(&|r| 1e-3 * r.peak_wheel_force_n));
    table.push(
        "peak_ballast_force_kn",
        f(&|r| 1e-3 * r.peak_ballast_force_n),
    );
    table.push(
        "tamped",
        Column::Bool(rows.iter().map(|r| r.tamped).collect()),
    );
    if limits.alert_m.is_some() {
        table.push("alert_exceedances", count(&|r| r.quality.alert_exceedances));
    }
    if limits.intervention_m.is_some() {
        table.push(
            "intervention_exceedances",
            count(&|r| r.quality.intervention_exceedances),
        );
    }
    if lateral {
        push_lateral_columns(&mut table, rows);
    }
    table
}

/// `rows` with the item's `policy` and `realisation` columns in front.
fn keyed(policy: &str, item: Item, rows: Table) -> Table {
    let n = rows.rows();
    let mut table = Table::new()
        .with("policy", Column::Str(vec![policy.to_string(); n]))
        .with("realisation", Column::I64(vec![item.realisation as i64; n]));
    table.append(rows);
    table
}

/// The maintenance events of a deterioration run as a table: `cycle`, (`years`), `section`,
/// `kind`, `sd_before_mm`, `sd_after_mm`, `mean_lift_mm`, `max_lift_mm`, and with `with_years`
/// the run layout's `start_years`, `end_years` and `length_m`. Shared by `run` and
/// `deteriorate`.
pub fn events_table(events: &[crate::maintenance::Event], with_years: bool) -> Table {
    let f = |get: &dyn Fn(&crate::maintenance::Event) -> f64| {
        Column::F64(events.iter().map(get).collect())
    };
    let mut table = Table::new().with(
        "cycle",
        Column::I64(events.iter().map(|e| e.cycle as i64).collect()),
    );
    if with_years {
        table.push("years", f(&|e| e.years));
    }
    table.push(
        "section",
        Column::I64(events.iter().map(|e| e.section as i64).collect()),
    );
    table.push(
        "kind",
        Column::Str(events.iter().map(|e| e.kind.as_str().to_string()).collect()),
    );
    table.push("sd_before_mm", f(&|e| e.sd_before_mm));
    table.push("sd_after_mm", f(&|e| e.sd_after_mm));
    table.push("mean_lift_mm", f(&|e| e.mean_lift_mm));
    table.push("max_lift_mm", f(&|e| e.max_lift_mm));
    if with_years {
        table.push("start_years", f(&|e| e.years));
        table.push("end_years", f(&|e| e.end_years));
        table.push("length_m", f(&|e| e.length_m));
    }
    table
}

/// Welch PSD (Hann, 50 % overlap, `WelchOptions::default_for`) of the running surface at
/// cycle 0 and at the horizon (the first and last snapshots; one row set when there is one
/// snapshot): `cycle`, (`years` at `years_per_cycle`), then `output::welch_table`'s columns.
/// A record too short for a Welch segment gives no rows. Shared by `run` and `deteriorate`.
pub fn spectra_table(outcome: &Outcome, dx_m: f64, years_per_cycle: Option<f64>) -> Table {
    use crate::profile::welch::{Estimate, WelchOptions, welch};
    let ends = [outcome.snapshots.first(), outcome.snapshots.last()];
    let ends = if outcome.snapshots.len() > 1 {
        &ends[..]
    } else {
        &ends[..1]
    };
    let (mut cycle, mut years) = (Vec::new(), Vec::new());
    let mut all = Estimate {
        cycles_per_m: Vec::new(),
        density_m2_per_cycle_per_m: Vec::new(),
        segments: 0,
    };
    for snapshot in ends.iter().flatten() {
        let options = WelchOptions::default_for(snapshot.vertical_m.len());
        let Ok(estimate) = welch(&snapshot.vertical_m, dx_m, options) else {
            continue;
        };
        let n = estimate.cycles_per_m.len();
        cycle.extend(std::iter::repeat_n(snapshot.cycle as i64, n));
        let at = snapshot.cycle as f64 * years_per_cycle.unwrap_or(0.0);
        years.extend(std::iter::repeat_n(at, n));
        all.cycles_per_m.extend_from_slice(&estimate.cycles_per_m);
        all.density_m2_per_cycle_per_m
            .extend_from_slice(&estimate.density_m2_per_cycle_per_m);
    }
    let mut table = Table::new().with("cycle", Column::I64(cycle));
    if years_per_cycle.is_some() {
        table.push("years", Column::F64(years));
    }
    table.append(crate::output::welch_table(&all));
    table
}

/// The alignment's columns of the section table (lateral channel on).
fn push_lateral_columns(table: &mut Table, rows: &[deterioration::SectionRow]) {
    let f = |get: &dyn Fn(&deterioration::LateralRow) -> f64| {
        Column::F64(
            rows.iter()
                .map(|r| r.lateral.as_ref().map_or(f64::NAN, get))
                .collect(),
        )
    };
    table.push("sd_lateral_d1_mm", f(&|l| 1e3 * l.quality.sd_d1_m));
    table.push("sd_lateral_d2_mm", f(&|l| 1e3 * l.quality.sd_d2_m));
    table.push(
        "max_abs_lateral_d1_mm",
        f(&|l| 1e3 * l.quality.max_abs_d1_m),
    );
    table.push("mean_lateral_shift_mm", f(&|l| 1e3 * l.mean_shift_m));
    table.push("max_lateral_shift_mm", f(&|l| 1e3 * l.max_shift_m));
    table.push("sd_lateral_shift_mm", f(&|l| 1e3 * l.sd_shift_m));
    table.push(
        "peak_lateral_force_kn",
        f(&|l| 1e-3 * l.peak_lateral_force_n),
    );
    table.push("peak_lateral_ratio", f(&|l| l.peak_ratio));
}

/// The inspections of one item: a row per section and inspection with the measured indices
/// and the decision taken (`action`: none, tamping, renewal, urgent-tamping, speed-restriction).
fn inspections_table(policy: &str, item: Item, rows: &[crate::maintenance::Inspection]) -> Table {
    let n = rows.len();
    let f = |get: &dyn Fn(&crate::maintenance::Inspection) -> f64| {
        Column::F64(rows.iter().map(get).collect())
    };
    Table::new()
        .with("policy", Column::Str(vec![policy.to_string(); n]))
        .with("realisation", Column::I64(vec![item.realisation as i64; n]))
        .with("years", f(&|r| r.years))
        .with("mgt", f(&|r| r.mgt))
        .with(
            "section",
            Column::I64(rows.iter().map(|r| r.section as i64).collect()),
        )
        .with("sd_d1_mm", f(&|r| r.condition.sd_mm))
        .with("max_abs_d1_mm", f(&|r| r.condition.worst_defect_mm))
        .with(
            "action",
            Column::Str(rows.iter().map(|r| r.action_str().to_string()).collect()),
        )
}

/// The costs of one item (`maintenance::cost_rows` at the scenario's unit costs).
fn costs_table(
    policy: &str,
    item: Item,
    costs: &crate::maintenance::Costs,
    outcome: &Outcome,
) -> Table {
    let rows = crate::maintenance::cost_rows(costs, &outcome.events, &outcome.inspections);
    let n = rows.len();
    let f = |get: &dyn Fn(&crate::maintenance::CostRow) -> f64| {
        Column::F64(rows.iter().map(get).collect())
    };
    Table::new()
        .with("policy", Column::Str(vec![policy.to_string(); n]))
        .with("realisation", Column::I64(vec![item.realisation as i64; n]))
        .with("years", f(&|r| r.years))
        .with(
            "section",
            Column::I64(rows.iter().map(|r| r.section as i64).collect()),
        )
        .with(
            "kind",
            Column::Str(rows.iter().map(|r| r.kind.as_str().to_string()).collect()),
        )
        .with("cost", f(&|r| r.cost))
        .with("discounted_cost", f(&|r| r.discounted_cost))
}

/// The output rows of one item.
#[derive(Debug, Clone, PartialEq)]
pub struct ItemTables {
    /// Rows of `cycles.parquet`.
    pub cycles: Table,
    /// Rows of `events.parquet`.
    pub events: Table,
    /// Rows of `inspections.parquet`.
    pub inspections: Table,
    /// Rows of `costs.parquet`.
    pub costs: Table,
    /// Rows of `spectra.parquet`.
    pub spectra: Table,
    /// What the item had to do to complete (`Outcome::warnings`): `policy`, `realisation`,
    /// `message`.
    pub warnings: Table,
}

impl ItemTables {
    /// The table of a kind (a file stem: `cycles`, `events`, ...).
    pub fn get(&self, kind: &str) -> Option<&Table> {
        Some(match kind {
            "cycles" => &self.cycles,
            "events" => &self.events,
            "inspections" => &self.inspections,
            "costs" => &self.costs,
            "spectra" => &self.spectra,
            "warnings" => &self.warnings,
            _ => return None,
        })
    }
}

/// The warnings of one item as a table.
fn warnings_table(policy: &str, item: Item, warnings: &[String]) -> Table {
    let n = warnings.len();
    Table::new()
        .with("policy", Column::Str(vec![policy.to_string(); n]))
        .with("realisation", Column::I64(vec![item.realisation as i64; n]))
        .with("message", Column::Str(warnings.to_vec()))
}
