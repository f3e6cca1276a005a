//! `trackdet run`, `merge` and `scenario`: the Monte-Carlo forecast and its cluster workflow.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Subcommand};

use crate::engine::{self, Item, ItemTables, Plan, RunTables, SCHEMA_VERSION, Shard};
use crate::error::{Error, Result};
use crate::output::{self, Table};
use crate::scenario::{EXAMPLES, Scenario};

/// Options of `trackdet run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario TOML file, or the name of a shipped scenario (default, high-speed, heavy-haul,
    /// weld-quality, lateral-kinks) when no such file exists; without it the embedded default
    /// scenario runs (`trackdet scenario show NAME` prints them).
    pub scenario: Option<PathBuf>,
    /// Output directory; default `out/<scenario name>`. With --shard, the shard's part directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Number of random realisations per policy (overrides the scenario's).
    #[arg(long, value_parser = super::limits::realisations)]
    pub realisations: Option<u64>,
    /// Base random seed (overrides the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads; default all cores. Results do not depend on it.
    #[arg(long, value_parser = super::limits::threads, default_value_t = 0)]
    pub threads: usize,
    /// Run only shard K of N (0 <= K < N) of the (policy, realisation) items, or `auto` to
    /// take K and N from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (minus SLURM_ARRAY_TASK_MIN).
    #[arg(long, value_name = "K/N|auto")]
    pub shard: Option<String>,
    /// Keep realisations already complete in OUT/work from an earlier run of the same scenario.
    #[arg(long)]
    pub resume: bool,
    /// No progress bar and no summary on the terminal.
    #[arg(long)]
    pub quiet: bool,
}

/// Options of `trackdet merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Part directories written by `trackdet run --shard`.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output directory for the merged files.
    #[arg(long)]
    pub out: PathBuf,
}

/// `trackdet scenario` subcommands.
#[derive(Debug, Subcommand)]
pub enum ScenarioCommand {
    /// Print a shipped scenario as TOML (default: the embedded default) to start from.
    Show {
        /// default, high-speed, heavy-haul, weld-quality or lateral-kinks.
        name: Option<String>,
    },
    /// Validate a scenario file (keys, ranges, vehicles, tracks, PSDs) without running it.
    Check { file: PathBuf },
}

fn load_scenario(path: Option<&Path>) -> Result<(Scenario, String)> {
    match path {
        Some(path) if !path.exists() && is_shipped(path) => {
            let name = path.display().to_string();
            Ok((
                Scenario::example(&name)?.0,
                format!("scenarios/{name}.toml (embedded)"),
            ))
        }
        Some(path) => {
            let name = path.display().to_string();
            let text = output::read_text(path)?;
            Ok((Scenario::from_toml(&text, &name)?, name))
        }
        None => Ok((
            Scenario::example("default")?.0,
            "scenarios/default.toml (embedded)".into(),
        )),
    }
}

/// True when `path` is a bare name of a shipped scenario.
fn is_shipped(path: &Path) -> bool {
    path.to_str()
        .is_some_and(|name| EXAMPLES.iter().any(|(shipped, _)| *shipped == name))
}

fn work_file(dir: &Path, item: Item, kind: &str) -> PathBuf {
    dir.join("work").join(format!(
        "p{}-r{}.{kind}.parquet",
        item.policy, item.realisation
    ))
}

/// Runs `trackdet run`.
pub fn run_forecast(args: &RunArgs) -> Result<String> {
    let started = Instant::now();
    let (mut scenario, file) = load_scenario(args.scenario.as_deref())?;
    if let Some(n) = args.realisations {
        scenario.realisations = n;
    }
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    scenario.validate(&file)?;
    let shard = match args.shard.as_deref() {
        None => None,
        Some("auto") => Some(Shard::from_slurm(|name| std::env::var(name).ok())?),
        Some(text) => Some(Shard::parse(text)?),
    };
    // Shards default to their own part directory, so array tasks never share one.
    let out = args.out.clone().unwrap_or_else(|| {
        let base = PathBuf::from("out").join(&scenario.name);
        match shard {
            Some(s) => base.join(format!("part-{}-of-{}", s.index, s.count)),
            None => base,
        }
    });
    let plan = engine::plan(scenario, &file)?;
    let hash = plan.scenario.hash();
    // From here on the directory no longer holds a finished run.
    let _ = std::fs::remove_file(out.join("manifest.json"));
    prepare_work(&out, &plan.fingerprint(), args.resume)?;
    let items = plan.shard_items(shard);
    let bar = progress_bar(items.len(), args.quiet);
    let cached = |item: Item| -> Option<ItemTables> {
        if !args.resume {
            return None;
        }
        let cycles = output::read_table(&work_file(&out, item, "cycles")).ok()?;
        let events = output::read_table(&work_file(&out, item, "events")).ok()?;
        let spectra = output::read_table(&work_file(&out, item, "spectra")).ok()?;
        Some(ItemTables {
            cycles,
            events,
            spectra,
        })
    };
    // Events and spectra first: the cycles file marks an item complete.
    let store = |item: Item, tables: &ItemTables| -> Result<()> {
        output::write_table(&work_file(&out, item, "events"), &tables.events)?;
        output::write_table(&work_file(&out, item, "spectra"), &tables.spectra)?;
        output::write_table(&work_file(&out, item, "cycles"), &tables.cycles)
    };
    let progress = |done: usize, _total: usize| {
        if let Some(bar) = &bar {
            bar.set_position(done as u64);
        }
    };
    let tables = plan.run_items(&items, args.threads, &cached, &store, &progress)?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let results = plan.assemble(&tables)?;
    write_results(&out, &results)?;
    let mut manifest = manifest_base(&plan, &hash);
    manifest.insert(
        "shard".into(),
        serde_json::json!(shard.map(|s| serde_json::json!({"index": s.index, "count": s.count}))),
    );
    manifest.insert("items".into(), serde_json::json!(items.len()));
    manifest.insert("threads".into(), serde_json::json!(args.threads));
    manifest.insert(
        "wall_time_s".into(),
        serde_json::json!(started.elapsed().as_secs_f64()),
    );
    let manifest = serde_json::Value::Object(manifest);
    write_manifest(&out, &manifest)?;
    if args.quiet {
        return Ok(String::new());
    }
    Ok(report(
        &plan,
        &results.summary,
        &out,
        items.len(),
        started.elapsed().as_secs_f64(),
    ))
}

fn prepare_work(out: &Path, hash: &str, resume: bool) -> Result<()> {
    let work = out.join("work");
    let marker = work.join("fingerprint.sha256");
    let previous = std::fs::read_to_string(&marker).ok();
    if resume {
        if let Some(previous) = previous.filter(|p| p.trim() != hash) {
            return Err(Error::input(format!(
                "--resume: {} holds work of another scenario or trackdet version (fingerprint {}); this one is \
                 {hash}. Use another --out or drop --resume",
                work.display(),
                previous.trim()
            )));
        }
    } else if work.exists() {
        std::fs::remove_dir_all(&work).map_err(|e| Error::io(&work, e))?;
    }
    std::fs::create_dir_all(&work).map_err(|e| Error::io(&work, e))?;
    output::write_text(&marker, hash)
}

fn write_results(out: &Path, results: &RunTables) -> Result<()> {
    // The manifest is written last, after every table: its presence marks a complete run.
    for (name, table) in results.named() {
        output::write_table(&out.join(format!("{name}.parquet")), table)?;
    }
    Ok(())
}

/// The manifest fields every run and merge writes.
fn manifest_base(plan: &Plan, hash: &str) -> serde_json::Map<String, serde_json::Value> {
    let value = serde_json::json!({
        "trackdet_version": env!("CARGO_PKG_VERSION"),
        "schema_version": SCHEMA_VERSION,
        "scenario_name": plan.scenario.name,
        "scenario_hash": hash,
        "scenario": plan.scenario.to_toml(),
        "seed": plan.scenario.seed,
        "realisations": plan.scenario.realisations,
        "policies": plan.policies.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
    });
    match value {
        serde_json::Value::Object(map) => map,
        _ => unreachable!("a JSON object literal"),
    }
}

fn write_manifest(out: &Path, manifest: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(manifest).map_err(|e| Error::Format(e.to_string()))?;
    output::write_text(&out.join("manifest.json"), &(text + "\n"))
}

fn progress_bar(total: usize, quiet: bool) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total as u64);
    let style = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} realisations, ETA {eta}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    Some(bar)
}

fn report(plan: &Plan, summary: &Table, out: &Path, items: usize, seconds: f64) -> String {
    let mut text = format!(
        "{}: {items} realisations x policies in {seconds:.1} s; wrote {}\n\
         policy, mean SD D1 at the horizon (mm, P10-P90 of the route mean), interventions over {} years (mean)\n",
        plan.scenario.name,
        out.display(),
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
                policy[r] == p.name && section[r] == -1 && metric[r] == "interventions_over_horizon"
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

/// Runs `trackdet merge`.
pub fn run_merge(args: &MergeArgs) -> Result<String> {
    let mut manifests = Vec::new();
    for part in &args.parts {
        let path = part.join("manifest.json");
        let text = output::read_text(&path).map_err(|_| {
            Error::input(format!(
                "{}: no manifest.json; the part is missing or its run did not finish",
                part.display()
            ))
        })?;
        let manifest: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::input(format!("{}: {e}", path.display())))?;
        manifests.push(manifest);
    }
    let hash = manifests[0]["scenario_hash"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    for (part, manifest) in args.parts.iter().zip(&manifests) {
        if manifest["scenario_hash"].as_str() != Some(hash.as_str()) {
            return Err(Error::input(format!(
                "{}: scenario hash {} differs from {} of {}: parts of different scenarios cannot be merged",
                part.display(),
                manifest["scenario_hash"],
                hash,
                args.parts[0].display()
            )));
        }
    }
    for (part, manifest) in args.parts.iter().zip(&manifests) {
        for key in ["schema_version", "trackdet_version"] {
            if manifest[key] != manifests[0][key] {
                return Err(Error::input(format!(
                    "{}: {key} {} differs from {} of {}: rerun all shards with one trackdet",
                    part.display(),
                    manifest[key],
                    manifests[0][key],
                    args.parts[0].display()
                )));
            }
        }
    }
    let text = manifests[0]["scenario"].as_str().unwrap_or_default();
    let scenario = Scenario::from_toml(text, "manifest.json scenario")?;
    if scenario.hash() != hash {
        return Err(Error::input(format!(
            "{}: the scenario in manifest.json does not reproduce its hash {hash}",
            args.parts[0].display()
        )));
    }
    let plan = engine::plan(scenario, "manifest.json scenario")?;
    let mut found: std::collections::BTreeMap<Item, ItemTables> = Default::default();
    for part in &args.parts {
        let cycles = output::read_table(&part.join("cycles.parquet"))?;
        let events = output::read_table(&part.join("events.parquet"))?;
        let spectra = output::read_table(&part.join("spectra.parquet"))?;
        for (item, tables) in engine::split_items(
            &plan,
            &cycles,
            &events,
            &spectra,
            &part.display().to_string(),
        )? {
            if found.insert(item, tables).is_some() {
                return Err(Error::input(format!(
                    "{}: policy '{}' realisation {} is also in another part (duplicated)",
                    part.display(),
                    plan.policies[item.policy].name,
                    item.realisation
                )));
            }
        }
    }
    let missing: Vec<String> = plan
        .items()
        .into_iter()
        .filter(|item| !found.contains_key(item))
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
    let tables: Vec<ItemTables> = plan
        .items()
        .into_iter()
        .map(|item| found.remove(&item).expect("checked"))
        .collect();
    let results = plan.assemble(&tables)?;
    write_results(&args.out, &results)?;
    let mut manifest = manifest_base(&plan, &hash);
    manifest.insert("shard".into(), serde_json::Value::Null);
    manifest.insert(
        "merged_from".into(),
        serde_json::json!(
            args.parts
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
        ),
    );
    manifest.insert(
        "part_shards".into(),
        serde_json::json!(
            manifests
                .iter()
                .map(|m| m["shard"].clone())
                .collect::<Vec<_>>()
        ),
    );
    manifest.insert("items".into(), serde_json::json!(tables.len()));
    let wall: f64 = manifests
        .iter()
        .map(|m| m["wall_time_s"].as_f64().unwrap_or(0.0))
        .sum();
    manifest.insert("wall_time_s".into(), serde_json::json!(wall));
    let manifest = serde_json::Value::Object(manifest);
    write_manifest(&args.out, &manifest)?;
    Ok(format!(
        "merged {} parts ({} realisations x policies) into {}",
        args.parts.len(),
        tables.len(),
        args.out.display()
    ))
}

/// Runs `trackdet scenario show|check`.
pub fn run_scenario(command: &ScenarioCommand) -> Result<String> {
    match command {
        ScenarioCommand::Show { name } => {
            let name = name.as_deref().unwrap_or("default");
            let (_, text) = Scenario::example(name)?;
            Ok(text.trim_end().to_string())
        }
        ScenarioCommand::Check { file } => {
            let (scenario, name) = load_scenario(Some(file))?;
            let plan = engine::plan(scenario, &name)?;
            let mut text = format!(
                "{name}: ok. Scenario '{}', {} realisations, horizon {} years, hash {}",
                plan.scenario.name,
                plan.scenario.realisations,
                plan.scenario.horizon_years,
                plan.scenario.hash()
            );
            for p in &plan.policies {
                text.push_str(&format!(
                    "\n  policy '{}': {} cycles of {:.3} years, {} vehicle types",
                    p.name,
                    p.cycles,
                    p.years_per_cycle,
                    p.traffic.len()
                ));
            }
            let _ = EXAMPLES;
            Ok(text)
        }
    }
}
