//! `trackdet run`, `merge` and `scenario`: the Monte-Carlo forecast and its cluster workflow.
//! Flags become a `RunRequest` here; the run directory itself (layout, manifest, lock, resume,
//! merge) is `engine::rundir`, and this module only shows its progress and report.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use clap::{Args, Subcommand};

use super::values::ShardArg;
use crate::deterioration::ForceUpdates;
use crate::engine::rundir::{self, RunRequest};
use crate::engine::{self, Observer};
use crate::error::Result;
use crate::output;
use crate::scenario::{EXAMPLES, Scenario};
use crate::solver::Integrator;

/// Options of `trackdet run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario TOML file, or the name of a shipped scenario (default, high-speed, heavy-haul,
    /// weld-quality, lateral-kinks, segments-transition, curved-route) when no such file
    /// exists; without it the embedded default scenario runs (`trackdet scenario show NAME`
    /// prints them).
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
    /// Time integrator of the passes: `fast` or `reference` (today's scheme, kept to measure
    /// the fast path's accuracy and speed-up against); overrides the scenario's
    /// `route.integrator` (default fast).
    #[arg(long, value_enum)]
    pub integrator: Option<Integrator>,
    /// How the forces follow work on the track (feedback on): `local` re-runs the passes only
    /// over a window around the changed sleepers, `local-passes` as local with a pass after
    /// every re-sizing of a tamped section too, `full` over the whole route (the reference,
    /// kept to measure the local updates' speed-up and accuracy against); overrides the
    /// scenario's `route.force_updates` (default local).
    #[arg(long, value_enum)]
    pub force_updates: Option<ForceUpdates>,
    /// Worker threads; default all cores. Results do not depend on it.
    #[arg(long, value_parser = super::limits::threads, default_value_t = 0)]
    pub threads: usize,
    /// Run only shard K of N (0 <= K < N) of the (policy, realisation) items, or `auto` to
    /// take K and N from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (minus SLURM_ARRAY_TASK_MIN).
    #[arg(long, value_name = "K/N|auto", value_parser = super::values::shard)]
    pub shard: Option<ShardArg>,
    /// Keep realisations already complete in OUT/work from an earlier run of the same scenario.
    #[arg(long)]
    pub resume: bool,
    /// No progress (a bar on a terminal, lines on stderr otherwise) and no summary.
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
        /// default, high-speed, heavy-haul, weld-quality, lateral-kinks, segments-transition or
        /// curved-route.
        name: Option<String>,
    },
    /// Validate a scenario file (keys, ranges, vehicles, tracks, PSDs) without running it.
    Check { file: PathBuf },
}

/// The scenario at `path` (a file, else a shipped name; none: the default) and its name for
/// messages.
pub(super) fn load_scenario(path: Option<&Path>) -> Result<(Scenario, String)> {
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

/// Runs `trackdet run`.
pub fn run_forecast(args: &RunArgs) -> Result<String> {
    let (mut scenario, file) = load_scenario(args.scenario.as_deref())?;
    if let Some(n) = args.realisations {
        scenario.realisations = n;
    }
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(integrator) = args.integrator {
        scenario.route.integrator = integrator;
    }
    if let Some(updates) = args.force_updates {
        scenario.route.force_updates = updates;
    }
    // Validated when loaded; the overrides are checked by their flags' parsers.
    let shard = args.shard.map(ShardArg::resolve).transpose()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| rundir::default_out(&scenario, shard));
    let request = RunRequest {
        plan: engine::plan(scenario, &file)?,
        out,
        shard,
        threads: args.threads,
        resume: args.resume,
    };
    let report = rundir::run(&request, &Progress::new(args.quiet))?;
    if args.quiet {
        return Ok(String::new());
    }
    if let Some(line) = report.manifest.warnings.line() {
        eprintln!("trackdet run: {line}");
    }
    Ok(report.text(&request.plan))
}

/// Progress on stderr: a bar on a terminal; otherwise (batch jobs, cluster logs) a line every
/// tenth of the items or every 30 s; nothing with --quiet. Counts items: (policy, realisation)
/// pairs for `run`, forward runs for `calibrate`.
pub(super) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    lines: Option<Mutex<Lines>>,
    /// The command and what it counts, for the lines.
    command: &'static str,
    unit: &'static str,
}

struct Lines {
    started: Instant,
    last: Instant,
    tenth: usize,
}

/// Seconds between progress lines without a terminal (at least).
const LINE_INTERVAL_S: f64 = 30.0;

impl Progress {
    fn new(quiet: bool) -> Progress {
        Progress::counting(quiet, "trackdet run", "items (policy x realisation)")
    }

    /// Progress of `command` counting `unit`s.
    pub(super) fn counting(quiet: bool, command: &'static str, unit: &'static str) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let style = indicatif::ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit}, ETA {{eta}}"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            indicatif::ProgressBar::new(0).with_style(style)
        });
        let now = Instant::now();
        let lines = (!quiet && !terminal).then(|| {
            Mutex::new(Lines {
                started: now,
                last: now,
                tenth: 0,
            })
        });
        Progress {
            bar,
            lines,
            command,
            unit,
        }
    }
}

impl Observer for Progress {
    fn started(&self, total: usize, reused: usize) {
        if let Some(bar) = &self.bar {
            bar.set_length(total as u64);
        }
        if self.lines.is_some() {
            let reused = if reused > 0 {
                format!(", {reused} reused from the work directory")
            } else {
                String::new()
            };
            let _ = writeln!(
                std::io::stderr(),
                "{}: {total} {}{reused}",
                self.command,
                self.unit
            );
        }
    }

    fn progressed(&self, done: usize, total: usize) {
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
        }
        let Some(lines) = &self.lines else {
            return;
        };
        let mut lines = lines.lock().unwrap_or_else(|e| e.into_inner());
        let tenth = (done * 10).checked_div(total).unwrap_or(10);
        let now = Instant::now();
        if tenth <= lines.tenth && now.duration_since(lines.last).as_secs_f64() < LINE_INTERVAL_S {
            return;
        }
        lines.tenth = lines.tenth.max(tenth);
        lines.last = now;
        let elapsed = now.duration_since(lines.started).as_secs_f64();
        let eta = if done > 0 && done < total {
            format!(
                ", about {:.0} s left",
                elapsed * (total - done) as f64 / done as f64
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            std::io::stderr(),
            "{}: {done}/{total} {} done ({:.0} %), {elapsed:.0} s{eta}",
            self.command,
            self.unit,
            100.0 * done as f64 / total.max(1) as f64
        );
    }

    fn finished(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs `trackdet merge`.
pub fn run_merge(args: &MergeArgs) -> Result<String> {
    let report = rundir::merge(&args.parts, &args.out)?;
    Ok(format!(
        "merged {} parts ({} realisations x policies) into {}",
        args.parts.len(),
        report.manifest.items,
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
