//! The run directory: what `run` and `merge` write, and what `compare`, `export` and `plot`
//! read back. Owns the layout, the manifest (typed, `Manifest`), ownership, the lock, the work
//! files that make a run resumable (the checkpoint) and the order of writes that keeps a
//! directory either finished or visibly unfinished.
//!
//! **Layout** of `OUT/`: `cycles`, `events`, `inspections`, `costs`, `spectra`, `warnings`,
//! `summary` `.parquet`; `manifest.json`
//! (written last: its presence marks a finished run); `work/p<policy>-r<realisation>.<table>.parquet`
//! (one finished item each, the cycles file written last) with `work/fingerprint.sha256`;
//! `.trackdet` (the ownership marker) and `.trackdet.lock`.
//!
//! **Nothing lost**: trackdet replaces or deletes only files it names as its own (`OWN_FILES`,
//! the work files, its temporaries), only in a directory that carries its marker, which it
//! writes into directories it creates. A directory without the marker is adopted only when it
//! holds none of trackdet's names (or is a run directory of an earlier trackdet); otherwise it
//! is refused, so `--out .` never deletes a user's `./work`.
//!
//! **Nothing mixed**: one run at a time holds the exclusive lock on `OUT/.trackdet.lock`; resume
//! reuses work only under the same fingerprint (and refuses work without one); every refusal
//! happens before anything is changed; the manifest is removed before the first table changes
//! and written after the last, so a failure never leaves an old manifest over new tables.
//! Outputs other commands derive from a run (`DERIVED_FILES`, in the run directory or in a
//! chart directory `plot` created inside it) go when a new run starts.
//!
//! Never prints: progress goes to an `Observer`.

use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{Item, ItemTables, Plan, SCHEMA_VERSION, Shard};
use crate::error::{Error, Result};
use crate::output::{self, Table};
use crate::scenario::Scenario;

/// The manifest's file name.
pub const MANIFEST: &str = "manifest.json";
/// The ownership marker trackdet writes into the directories it creates.
pub const MARKER: &str = ".trackdet";
/// The lock file of a run directory.
pub const LOCK: &str = ".trackdet.lock";
/// The work directory (checkpoint) inside a run directory.
pub const WORK: &str = "work";
/// The fingerprint of the work directory's items.
const FINGERPRINT: &str = "fingerprint.sha256";
/// The table kinds of a work item, in the order they are saved (cycles last: it marks the
/// item complete).
const ITEM_KINDS: [&str; 6] = [
    "events",
    "inspections",
    "costs",
    "spectra",
    "warnings",
    "cycles",
];
/// The item tables of a run, in the order they are written (each `KIND.parquet`).
pub const ITEM_TABLES: [&str; 6] = [
    "cycles",
    "events",
    "inspections",
    "costs",
    "spectra",
    "warnings",
];
/// At most this many warning messages are listed in the manifest (all are counted, and all
/// are in `warnings.parquet`).
pub const WARNINGS_LISTED: usize = 20;
/// Files other commands write into a run directory by default (`compare`'s table; `plot`'s
/// charts when pointed at it): derived from the run, stale once a new run starts there.
pub const DERIVED_FILES: [&str; 15] = [
    "compare.parquet",
    "sd_d1_fan.png",
    "sd_d1_fan.svg",
    "tamping_per_year.png",
    "tamping_per_year.svg",
    "peak_ballast_force.png",
    "peak_ballast_force.svg",
    "sd_lateral_d1_fan.png",
    "sd_lateral_d1_fan.svg",
    "lateral_shift.png",
    "lateral_shift.svg",
    "spectrum.png",
    "spectrum.svg",
    "cost_npv.png",
    "cost_npv.svg",
];
/// The tables of a run, in the order they are written (`ITEM_TABLES`, then the summary).
pub const TABLE_FILES: [&str; 7] = [
    "cycles.parquet",
    "events.parquet",
    "inspections.parquet",
    "costs.parquet",
    "spectra.parquet",
    "warnings.parquet",
    "summary.parquet",
];

/// Every name trackdet owns at the top of a run directory.
fn own_names() -> impl Iterator<Item = &'static str> {
    [MANIFEST, WORK, MARKER]
        .into_iter()
        .chain(TABLE_FILES)
        .chain(DERIVED_FILES)
}

/// `manifest.json`: what a finished run is, for merges, the planner commands and outside tools
/// (the keys are a contract).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The binary's version.
    pub trackdet_version: String,
    /// Version of the output schema.
    pub schema_version: u32,
    /// The scenario's name.
    pub scenario_name: String,
    /// SHA-256 of the effective scenario.
    pub scenario_hash: String,
    /// The effective scenario as TOML.
    pub scenario: String,
    /// The base seed.
    pub seed: u64,
    /// Realisations per policy.
    pub realisations: u64,
    /// Policy names, in order.
    pub policies: Vec<String>,
    /// The shard a part holds; `null` for a whole run or a merge.
    pub shard: Option<Shard>,
    /// Merges only: the part directories.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged_from: Option<Vec<String>>,
    /// Merges only: the parts' shards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part_shards: Option<Vec<Option<Shard>>>,
    /// Items (policy x realisation) in the directory's tables.
    pub items: usize,
    /// Runs only: the `--threads` value (0 = all cores).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Seconds of the run (for a merge: the sum over the parts).
    pub wall_time_s: f64,
    /// What the items had to do to complete (steps halved, track maintained out of plan).
    #[serde(default)]
    pub warnings: Warnings,
}

/// The warnings of a run: how many, and the first `WARNINGS_LISTED` in item order, each
/// prefixed with its policy and realisation (`warnings.parquet` holds all of them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Warnings {
    /// Warnings in all.
    pub count: usize,
    /// The first ones, in item order.
    pub first: Vec<String>,
}

impl Warnings {
    /// Takes in an item's warnings table (in item order).
    pub fn add(&mut self, policy: &str, item: Item, table: &Table) {
        self.count += table.rows();
        let messages = table.strs("message").unwrap_or_default();
        for message in messages
            .iter()
            .take(WARNINGS_LISTED.saturating_sub(self.first.len()))
        {
            self.first.push(format!(
                "policy '{policy}' realisation {}: {message}",
                item.realisation
            ));
        }
    }

    /// One line for the terminal, `None` without warnings.
    pub fn line(&self) -> Option<String> {
        let first = self.first.first()?;
        Some(format!(
            "{} warning(s) (manifest.json lists the first {}, warnings.parquet all), e.g. {first}",
            self.count,
            self.first.len()
        ))
    }
}

impl Manifest {
    /// The fields every run and merge writes.
    fn new(plan: &Plan, items: usize, wall_time_s: f64) -> Manifest {
        Manifest {
            trackdet_version: env!("CARGO_PKG_VERSION").into(),
            schema_version: SCHEMA_VERSION,
            scenario_name: plan.scenario.name.clone(),
            scenario_hash: plan.scenario.hash(),
            scenario: plan.scenario.to_toml(),
            seed: plan.scenario.seed,
            realisations: plan.scenario.realisations,
            policies: plan.policies.iter().map(|p| p.name.clone()).collect(),
            shard: None,
            merged_from: None,
            part_shards: None,
            items,
            threads: None,
            wall_time_s,
            warnings: Warnings::default(),
        }
    }

    /// Reads `DIR/manifest.json`.
    pub fn read(dir: &Path) -> Result<Manifest> {
        let path = dir.join(MANIFEST);
        serde_json::from_str(&output::read_text(&path)?)
            .map_err(|e| Error::input(format!("{}: {e}", path.display())))
    }

    /// The manifest's scenario, checked against its hash.
    pub fn scenario(&self, dir: &Path) -> Result<Scenario> {
        let path = dir.join(MANIFEST);
        let scenario =
            Scenario::from_toml(&self.scenario, &format!("{} scenario", path.display()))?;
        if scenario.hash() != self.scenario_hash {
            return Err(Error::input(format!(
                "{}: the scenario in manifest.json does not reproduce its hash {}",
                dir.display(),
                self.scenario_hash
            )));
        }
        Ok(scenario)
    }

    /// Writes `DIR/manifest.json` (keys in alphabetical order, as JSON objects serialise).
    fn write(&self, dir: &Path) -> Result<()> {
        let value = serde_json::to_value(self).map_err(|e| Error::Format(e.to_string()))?;
        let text =
            serde_json::to_string_pretty(&value).map_err(|e| Error::Format(e.to_string()))?;
        output::write_text(&dir.join(MANIFEST), &(text + "\n"))
    }
}

/// Progress of a run, as the executor reports it (items = policy x realisation pairs).
pub trait Observer: Sync {
    /// The run starts `total` items, of which `reused` come from the checkpoint.
    fn started(&self, _total: usize, _reused: usize) {}
    /// `done` of `total` items are finished (computed or reused).
    fn progressed(&self, _done: usize, _total: usize) {}
    /// Every item is finished; the tables are being written.
    fn finished(&self) {}
}

/// An observer that ignores everything.
pub struct Silent;

impl Observer for Silent {}

/// Where finished items are kept until the tables are written, and found again on resume.
pub trait Checkpoint: Sync {
    /// The item's tables, if it is complete in the checkpoint.
    fn load(&self, item: Item) -> Result<Option<ItemTables>>;
    /// Keeps a finished item.
    fn save(&self, item: Item, tables: &ItemTables) -> Result<()>;
}

/// A run directory held by this process: owned by trackdet and locked.
#[derive(Debug)]
pub struct RunDir {
    path: PathBuf,
    /// Held (flock) until dropped.
    _lock: fs::File,
}

impl RunDir {
    /// Opens (creating it if needed) `path` as a run directory: takes the lock, checks or
    /// writes the ownership marker and removes temporaries a killed run left. Changes no
    /// output.
    pub fn open(path: &Path) -> Result<RunDir> {
        let created = !path.exists();
        if created {
            fs::create_dir_all(path).map_err(|e| Error::io(path, e))?;
        } else if !path.is_dir() {
            return Err(Error::input(format!(
                "{}: not a directory; give a directory for the outputs",
                path.display()
            )));
        }
        let lock = lock(path)?;
        if !path.join(MARKER).exists() {
            if !created {
                check_adoptable(path)?;
            }
            write_marker(path)?;
        }
        remove_temporaries(path, |name| own_names().any(|own| own == name))?;
        Ok(RunDir {
            path: path.to_path_buf(),
            _lock: lock,
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Opens the work directory for items of `fingerprint`. With `resume`, complete items of
    /// the same fingerprint are kept; work of another fingerprint, or without one, is refused.
    /// Without, the work files are removed. Every refusal comes before any change; then the
    /// directory stops being a finished run (manifest and derived outputs removed).
    pub fn start(&self, fingerprint: &str, resume: bool) -> Result<WorkDir> {
        let work = self.path.join(WORK);
        let owned = check_work(&work)?;
        let previous = fs::read_to_string(work.join(FINGERPRINT)).ok();
        let previous = previous.as_deref().map(str::trim);
        let keep = resume && previous == Some(fingerprint);
        if resume {
            if let Some(previous) = previous.filter(|p| *p != fingerprint) {
                return Err(Error::input(format!(
                    "resume: {} holds work of another scenario or trackdet version \
                     (fingerprint {previous}); this one is {fingerprint}. Use another output \
                     directory or start afresh (no resume)",
                    work.display()
                )));
            }
            if previous.is_none() && owned && has_items(&work)? {
                return Err(Error::input(format!(
                    "resume: {} holds work items but no {FINGERPRINT}, so which scenario and \
                     seed they belong to is unknown; start afresh (no resume)",
                    work.display()
                )));
            }
        }
        self.invalidate()?;
        fs::create_dir_all(&work).map_err(|e| Error::io(&work, e))?;
        if !work.join(MARKER).exists() {
            write_marker(&work)?;
        }
        remove_temporaries(&work, |name| {
            [FINGERPRINT, MARKER].contains(&name) || parse_item_file(name).is_some()
        })?;
        if !keep {
            clear_items(&work)?;
            output::write_text(&work.join(FINGERPRINT), fingerprint)?;
        }
        Ok(WorkDir { dir: work })
    }

    /// The directory no longer holds a finished run: the manifest goes first, then what other
    /// commands derived from the old run.
    fn invalidate(&self) -> Result<()> {
        for name in std::iter::once(MANIFEST).chain(DERIVED_FILES) {
            remove_if_present(&self.path.join(name))?;
        }
        // Chart directories `plot` created inside (marked, and not run directories themselves).
        for name in entries(&self.path)? {
            let sub = self.path.join(&name);
            if name != WORK && sub.join(MARKER).is_file() && !sub.join(LOCK).exists() {
                for file in DERIVED_FILES {
                    remove_if_present(&sub.join(file))?;
                }
            }
        }
        Ok(())
    }

    /// Writes the manifest: the last write of a run or merge.
    fn finish(&self, manifest: &Manifest) -> Result<()> {
        manifest.write(&self.path)
    }
}

/// Takes the exclusive lock of a run directory, or says who holds it.
fn lock(dir: &Path) -> Result<fs::File> {
    let path = dir.join(LOCK);
    let file = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(fs::TryLockError::WouldBlock) => Err(Error::input(format!(
            "{}: another trackdet run or merge is writing this directory (it holds {LOCK}); \
             wait for it to end or give another output directory",
            dir.display()
        ))),
        Err(fs::TryLockError::Error(e)) => Err(Error::io(&path, e)),
    }
}

/// Marks a directory a planner command created for its outputs (`plot --out`), so that a new
/// run in the directory above removes the charts there as stale.
pub fn mark_created(dir: &Path) -> Result<()> {
    write_marker(dir)
}

fn write_marker(dir: &Path) -> Result<()> {
    output::write_text(
        &dir.join(MARKER),
        &format!(
            "trackdet {} writes here. It replaces or deletes only the files it names as its \
             own (manifest.json, its tables, work/ items, charts and compare.parquet), never \
             anything else.\n",
            env!("CARGO_PKG_VERSION")
        ),
    )
}

/// A directory without the marker becomes trackdet's only when none of trackdet's names are
/// taken in it, or when it is the run directory of an earlier trackdet (a readable manifest,
/// or a work directory with a fingerprint).
fn check_adoptable(dir: &Path) -> Result<()> {
    if Manifest::read(dir).is_ok() || dir.join(WORK).join(FINGERPRINT).is_file() {
        return Ok(());
    }
    match own_names().find(|name| dir.join(name).exists()) {
        Some(name) => Err(Error::input(format!(
            "{}: holds {name}, which trackdet did not write (the directory has no {MARKER} \
             marker), and a run would replace it; give a new or empty output directory",
            dir.display()
        ))),
        None => Ok(()),
    }
}

/// Whether `work` is trackdet's (marker or fingerprint); refuses a foreign non-empty one.
fn check_work(work: &Path) -> Result<bool> {
    if !work.exists() {
        return Ok(false);
    }
    if !work.is_dir() {
        return Err(Error::input(format!(
            "{}: trackdet keeps its work files there, but it is not a directory; move it or \
             give another output directory",
            work.display()
        )));
    }
    if work.join(MARKER).exists() || work.join(FINGERPRINT).exists() {
        return Ok(true);
    }
    let empty = fs::read_dir(work)
        .map_err(|e| Error::io(work, e))?
        .next()
        .is_none();
    if empty {
        return Ok(false);
    }
    Err(Error::input(format!(
        "{}: not written by trackdet (no {MARKER} marker), and trackdet keeps its work files \
         there; move it or give another output directory",
        work.display()
    )))
}

fn entries(dir: &Path) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for entry in fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        if let Some(name) = entry.file_name().to_str() {
            names.push(name.to_string());
        }
    }
    names.sort();
    Ok(names)
}

fn remove_if_present(path: &Path) -> Result<()> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != ErrorKind::NotFound => Err(Error::io(path, e)),
        _ => Ok(()),
    }
}

/// Removes the temporaries of killed writes (`.NAME.PID.tmp`) of the names `own` accepts.
fn remove_temporaries(dir: &Path, own: impl Fn(&str) -> bool) -> Result<()> {
    for name in entries(dir)? {
        if output::temporary_target(&name).is_some_and(&own) {
            remove_if_present(&dir.join(&name))?;
        }
    }
    Ok(())
}

fn has_items(work: &Path) -> Result<bool> {
    Ok(entries(work)?
        .iter()
        .any(|name| parse_item_file(name).is_some()))
}

/// Removes the work items and the fingerprint (nothing else).
fn clear_items(work: &Path) -> Result<()> {
    for name in entries(work)? {
        if name == FINGERPRINT || parse_item_file(&name).is_some() {
            remove_if_present(&work.join(&name))?;
        }
    }
    Ok(())
}

fn item_file(item: Item, kind: &str) -> String {
    format!("p{}-r{}.{kind}.parquet", item.policy, item.realisation)
}

/// (item, kind) of a work file name `p<policy>-r<realisation>.<kind>.parquet`.
fn parse_item_file(name: &str) -> Option<(Item, &str)> {
    let rest = name.strip_prefix('p')?.strip_suffix(".parquet")?;
    let (numbers, kind) = rest.split_once('.')?;
    let (policy, realisation) = numbers.split_once("-r")?;
    let item = Item {
        policy: policy.parse().ok()?,
        realisation: realisation.parse().ok()?,
    };
    ITEM_KINDS.contains(&kind).then_some((item, kind))
}

/// The work directory: one Parquet file per table of each finished item.
#[derive(Debug)]
pub struct WorkDir {
    dir: PathBuf,
}

impl WorkDir {
    fn path(&self, item: Item, kind: &str) -> PathBuf {
        self.dir.join(item_file(item, kind))
    }
}

impl Checkpoint for WorkDir {
    fn load(&self, item: Item) -> Result<Option<ItemTables>> {
        if !self.path(item, "cycles").exists() {
            return Ok(None);
        }
        let read = |kind: &str| output::read_table(&self.path(item, kind));
        Ok(Some(ItemTables {
            cycles: read("cycles")?,
            events: read("events")?,
            inspections: read("inspections")?,
            costs: read("costs")?,
            spectra: read("spectra")?,
            warnings: read("warnings")?,
        }))
    }

    // In `ITEM_KINDS` order: the cycles file, last, marks an item complete.
    fn save(&self, item: Item, tables: &ItemTables) -> Result<()> {
        for kind in ITEM_KINDS {
            output::write_table(&self.path(item, kind), tables.get(kind).expect("a kind"))?;
        }
        Ok(())
    }
}

/// What `run` is asked to do.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// The resolved scenario.
    pub plan: Plan,
    /// The run directory.
    pub out: PathBuf,
    /// The shard to run; none = every item.
    pub shard: Option<Shard>,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Keep complete items of the same fingerprint from an earlier run in `out`.
    pub resume: bool,
}

/// The default output directory of a scenario: `out/NAME`, a shard's part in
/// `out/NAME/part-K-of-N` (so array tasks never share one).
pub fn default_out(scenario: &Scenario, shard: Option<Shard>) -> PathBuf {
    let base = PathBuf::from("out").join(&scenario.name);
    match shard {
        Some(s) => base.join(format!("part-{}-of-{}", s.index, s.count)),
        None => base,
    }
}

/// What a finished run or merge wrote.
#[derive(Debug, Clone)]
pub struct Report {
    /// The run directory.
    pub out: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// The summary table (`summary.parquet`).
    pub summary: Table,
}

impl Report {
    /// A short account for the terminal: per policy, the mean SD D1 at the horizon (route mean
    /// of the sections, with P10-P90) and the mean interventions over the horizon.
    pub fn text(&self, plan: &Plan) -> String {
        let summary = &self.summary;
        let mut text = format!(
            "{}: {} realisations x policies in {:.1} s; wrote {}\n\
             policy, mean SD D1 at the horizon (mm, P10-P90 of the route mean), interventions over {} years (mean)\n",
            plan.scenario.name,
            self.manifest.items,
            self.manifest.wall_time_s,
            self.out.display(),
            plan.scenario.horizon_years
        );
        let (Some(policy), Some(section), Some(cycle), Some(metric)) = (
            summary.strs("policy"),
            summary.i64s("section"),
            summary.i64s("cycle"),
            summary.strs("metric"),
        ) else {
            return text;
        };
        let (mean, p10, p90) = (
            summary.f64s("mean").unwrap_or_default(),
            summary.f64s("p10").unwrap_or_default(),
            summary.f64s("p90").unwrap_or_default(),
        );
        for p in &plan.policies {
            let last = p.cycles as i64;
            let sd: Vec<usize> = (0..summary.rows())
                .filter(|&r| {
                    policy[r] == p.name
                        && cycle[r] == last
                        && metric[r] == "sd_d1_mm"
                        && section[r] >= 0
                })
                .collect();
            let n = sd.len().max(1) as f64;
            let interventions = (0..summary.rows())
                .find(|&r| {
                    policy[r] == p.name
                        && section[r] == -1
                        && metric[r] == "interventions_over_horizon"
                })
                .map(|r| mean[r])
                .unwrap_or(0.0);
            text.push_str(&format!(
                "  {:<24} {:.3} ({:.3}-{:.3})  {:.2}\n",
                p.name,
                sd.iter().map(|&r| mean[r]).sum::<f64>() / n,
                sd.iter().map(|&r| p10[r]).sum::<f64>() / n,
                sd.iter().map(|&r| p90[r]).sum::<f64>() / n,
                interventions
            ));
        }
        text.trim_end().to_string()
    }
}

/// Runs a forecast into its directory (the checkpoint, then the tables, then the manifest).
pub fn run(request: &RunRequest, observer: &dyn Observer) -> Result<Report> {
    let started = Instant::now();
    let plan = &request.plan;
    let dir = RunDir::open(&request.out)?;
    let work = dir.start(&plan.fingerprint(), request.resume)?;
    let items = plan.shard_items(request.shard);
    plan.execute(&items, request.threads, &work, request.resume, observer)?;
    observer.finished();
    let (summary, warnings) = plan.write_tables(&items, &work, dir.path())?;
    let mut manifest = Manifest::new(plan, items.len(), started.elapsed().as_secs_f64());
    manifest.warnings = warnings;
    manifest.shard = request.shard;
    manifest.threads = Some(request.threads);
    dir.finish(&manifest)?;
    Ok(Report {
        out: request.out.clone(),
        manifest,
        summary,
    })
}

/// Merges the part directories of a sharded run into `out`: the parts must be finished runs of
/// one scenario and trackdet, holding every item exactly once. Items stream through `out`'s
/// work directory, so memory does not grow with the number of items.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<Report> {
    let manifests = read_parts(parts)?;
    let scenario = manifests[0].scenario(&parts[0])?;
    let plan = super::plan(scenario, "manifest.json scenario")?;
    let items = plan.items();
    // Every refusal before `out` changes.
    check_items(&plan, parts, &items)?;
    let dir = RunDir::open(out)?;
    let work = dir.start(&plan.fingerprint(), false)?;
    for part in parts {
        import_part(&plan, part, &work)?;
    }
    check_complete(&plan, &items, &work)?;
    let (summary, warnings) = plan.write_tables(&items, &work, dir.path())?;
    // The parts' items are copies: the merged tables hold them now.
    clear_items(&work.dir)?;
    let wall = manifests.iter().map(|m| m.wall_time_s).sum();
    let mut manifest = Manifest::new(&plan, items.len(), wall);
    manifest.merged_from = Some(parts.iter().map(|p| p.display().to_string()).collect());
    manifest.part_shards = Some(manifests.iter().map(|m| m.shard).collect());
    manifest.warnings = warnings;
    dir.finish(&manifest)?;
    Ok(Report {
        out: out.to_path_buf(),
        manifest,
        summary,
    })
}

/// The parts' manifests, refusing parts of different scenarios or trackdet versions.
fn read_parts(parts: &[PathBuf]) -> Result<Vec<Manifest>> {
    let mut manifests = Vec::new();
    for part in parts {
        if !part.join(MANIFEST).exists() {
            return Err(Error::input(format!(
                "{}: no manifest.json; the part is missing or its run did not finish",
                part.display()
            )));
        }
        manifests.push(Manifest::read(part)?);
    }
    let first = manifests
        .first()
        .ok_or_else(|| Error::input("merge: give at least one part directory"))?;
    for (part, manifest) in parts.iter().zip(&manifests) {
        if manifest.scenario_hash != first.scenario_hash {
            return Err(Error::input(format!(
                "{}: scenario hash \"{}\" differs from {} of {}: parts of different scenarios cannot be merged",
                part.display(),
                manifest.scenario_hash,
                first.scenario_hash,
                parts[0].display()
            )));
        }
    }
    for (part, manifest) in parts.iter().zip(&manifests) {
        let differs = [
            (
                "schema_version",
                manifest.schema_version.to_string(),
                first.schema_version.to_string(),
            ),
            (
                "trackdet_version",
                format!("\"{}\"", manifest.trackdet_version),
                format!("\"{}\"", first.trackdet_version),
            ),
        ];
        for (key, mine, theirs) in differs {
            if mine != theirs {
                return Err(Error::input(format!(
                    "{}: {key} {mine} differs from {theirs} of {}: rerun all shards with one trackdet",
                    part.display(),
                    parts[0].display()
                )));
            }
        }
    }
    Ok(manifests)
}

/// The parts must hold every item exactly once (read from their cycles, a row group at a time).
fn check_items(plan: &Plan, parts: &[PathBuf], items: &[Item]) -> Result<()> {
    let mut found = std::collections::BTreeSet::new();
    for part in parts {
        let context = part.display().to_string();
        let path = part.join("cycles.parquet");
        let rows = output::parquet_rows(&path)?;
        let mut last = None;
        let mut start = 0;
        while start < rows {
            let end = (start + output::ROW_GROUP_ROWS).min(rows);
            let chunk = output::read_parquet_rows(
                &path,
                Some(&["policy", "realisation"]),
                start,
                end - start,
            )?;
            for (item, _) in item_runs(plan, &chunk, &context)? {
                if last != Some(item) && !found.insert(item) {
                    return Err(Error::input(format!(
                        "{context}: policy '{}' realisation {} is also in another part (duplicated)",
                        plan.policies[item.policy].name, item.realisation
                    )));
                }
                last = Some(item);
            }
            start = end;
        }
    }
    let missing: Vec<String> = items
        .iter()
        .filter(|item| !found.contains(*item))
        .map(|item| format!("{}#{}", plan.policies[item.policy].name, item.realisation))
        .collect();
    if !missing.is_empty() {
        return Err(Error::input(format!(
            "merge: {} realisation(s) missing from the parts, e.g. {}; run the missing shards first",
            missing.len(),
            missing
                .iter()
                .take(5)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(())
}

/// Splits a part's tables into items in the work directory, a row group at a time. Each
/// table's rows of one item are contiguous (parts are written in item order); an item met
/// twice, in this or an earlier part, is a duplicate.
fn import_part(plan: &Plan, part: &Path, work: &WorkDir) -> Result<()> {
    let context = part.display().to_string();
    for kind in ITEM_KINDS {
        let path = part.join(format!("{kind}.parquet"));
        let rows = output::parquet_rows(&path)?;
        let mut current: Option<(Item, Table)> = None;
        let mut start = 0;
        while start < rows {
            let end = (start + output::ROW_GROUP_ROWS).min(rows);
            let chunk = output::read_parquet_rows(&path, None, start, end - start)?;
            for (item, range) in item_runs(plan, &chunk, &context)? {
                let rows = chunk.slice(range.start, range.end);
                match &mut current {
                    Some((open, table)) if *open == item => table.extend(&rows)?,
                    _ => {
                        if let Some((done, table)) = current.take() {
                            save_kind(plan, work, part, done, kind, &table)?;
                        }
                        current = Some((item, rows));
                    }
                }
            }
            start = end;
        }
        if let Some((done, table)) = current {
            save_kind(plan, work, part, done, kind, &table)?;
        }
    }
    Ok(())
}

/// Consecutive rows of one item in a chunk: (item, row range).
fn item_runs(
    plan: &Plan,
    chunk: &Table,
    context: &str,
) -> Result<Vec<(Item, std::ops::Range<usize>)>> {
    let policies = chunk
        .strs("policy")
        .ok_or_else(|| Error::input(format!("{context}: no policy column")))?;
    let realisations = chunk
        .i64s("realisation")
        .ok_or_else(|| Error::input(format!("{context}: no realisation column")))?;
    let mut runs: Vec<(Item, std::ops::Range<usize>)> = Vec::new();
    for row in 0..chunk.rows() {
        let policy = plan
            .policies
            .iter()
            .position(|p| p.name == policies[row])
            .ok_or_else(|| {
                Error::input(format!(
                    "{context}: policy '{}' is not in the scenario",
                    policies[row]
                ))
            })?;
        let item = Item {
            policy,
            realisation: u64::try_from(realisations[row]).map_err(|_| {
                Error::input(format!(
                    "{context}: realisation {} is negative",
                    realisations[row]
                ))
            })?,
        };
        match runs.last_mut() {
            Some((last, range)) if *last == item => range.end = row + 1,
            _ => runs.push((item, row..row + 1)),
        }
    }
    Ok(runs)
}

/// Saves one table of an imported item; the other kinds come before cycles, and an item's
/// cycles complete it, filling in empty tables of the kinds it has no rows of.
fn save_kind(
    plan: &Plan,
    work: &WorkDir,
    part: &Path,
    item: Item,
    kind: &str,
    table: &Table,
) -> Result<()> {
    let path = work.path(item, kind);
    if path.exists() {
        return Err(Error::input(format!(
            "{}: policy '{}' realisation {} is also in another part (duplicated)",
            part.display(),
            plan.policies[item.policy].name,
            item.realisation
        )));
    }
    if kind == "cycles" {
        let empty = plan.empty_tables();
        for other in ITEM_KINDS.iter().filter(|k| **k != "cycles") {
            let other_path = work.path(item, other);
            if !other_path.exists() {
                output::write_table(&other_path, empty.get(other).expect("a kind"))?;
            }
        }
    }
    output::write_table(&path, table)
}

/// After the import: every item complete, and no other table of an item without its cycles.
fn check_complete(plan: &Plan, items: &[Item], work: &WorkDir) -> Result<()> {
    if let Some(item) = items
        .iter()
        .find(|item| !work.path(**item, "cycles").exists())
    {
        return Err(Error::Format(format!(
            "merge: policy '{}' realisation {} was not imported",
            plan.policies[item.policy].name, item.realisation
        )));
    }
    for name in entries(&work.dir)? {
        if let Some((item, kind)) = parse_item_file(&name)
            && kind != "cycles"
            && !work.path(item, "cycles").exists()
        {
            return Err(Error::input(format!(
                "merge: {kind} for policy {} realisation {} without cycles",
                plan.policies
                    .get(item.policy)
                    .map_or("?", |p| p.name.as_str()),
                item.realisation
            )));
        }
    }
    Ok(())
}

/// A finished run read back: its manifest and the scenario in it.
pub fn read_finished(dir: &Path) -> Result<(Manifest, Scenario)> {
    if !dir.is_dir() {
        return Err(Error::input(format!(
            "{}: no such directory; give the output directory of `trackdet run` or `merge`",
            dir.display()
        )));
    }
    let path = dir.join(MANIFEST);
    if !path.exists() {
        return Err(Error::input(format!(
            "{}: not found, so {} does not hold a finished run (run and merge write it last)",
            path.display(),
            dir.display()
        )));
    }
    let manifest = Manifest::read(dir)?;
    let scenario =
        Scenario::from_toml(&manifest.scenario, &format!("{} scenario", path.display()))?;
    Ok((manifest, scenario))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::Column;

    fn messages(n: usize) -> Table {
        Table::new()
            .with("policy", Column::Str(vec!["p".into(); n]))
            .with("realisation", Column::I64(vec![0; n]))
            .with(
                "message",
                Column::Str((0..n).map(|i| format!("m{i}")).collect()),
            )
    }

    #[test]
    fn warnings_count_all_and_list_the_first_in_item_order() {
        let mut warnings = Warnings::default();
        assert_eq!(warnings.line(), None);
        let item = |realisation| Item {
            policy: 0,
            realisation,
        };
        warnings.add("p", item(0), &messages(0));
        warnings.add("p", item(1), &messages(15));
        warnings.add("p", item(2), &messages(15));
        assert_eq!(warnings.count, 30);
        assert_eq!(warnings.first.len(), WARNINGS_LISTED);
        assert_eq!(warnings.first[0], "policy 'p' realisation 1: m0");
        assert_eq!(warnings.first[15], "policy 'p' realisation 2: m0");
        let line = warnings.line().unwrap();
        assert!(line.starts_with("30 warning(s)"), "{line}");
        assert!(line.ends_with("policy 'p' realisation 1: m0"), "{line}");
    }

    #[test]
    fn a_manifest_without_warnings_reads_as_none() {
        let manifest = serde_json::json!({
            "trackdet_version": "0", "schema_version": 1, "scenario_name": "s",
            "scenario_hash": "h", "scenario": "", "seed": 1, "realisations": 1,
            "policies": [], "shard": null, "items": 0, "wall_time_s": 0.0
        });
        let manifest: Manifest = serde_json::from_value(manifest).unwrap();
        assert_eq!(manifest.warnings, Warnings::default());
    }
}
