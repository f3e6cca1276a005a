//! `trackdet calibrate`: fits a scenario's settlement parameters to a route's recorded section
//! SDs (ABC-SMC, `calibration`), writes the fitted scenario with its `[calibration]` record and
//! prints the posterior and what it says about identifiability.

use std::path::PathBuf;

use clap::Args;

use super::run::{Progress, load_scenario};
use crate::calibration::{self, Parameter, Request, history};
use crate::error::{Error, Result};
use crate::output;

/// Options of `trackdet calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Scenario TOML file (or a shipped scenario's name) whose route is calibrated.
    pub scenario: PathBuf,
    /// Recorded section SDs, CSV or Parquet: `years` (since the scenario's start), `start_m`,
    /// `end_m` (m, the scenario's sections), `sd_d1_mm` (SD of longitudinal level D1, mm).
    #[arg(long)]
    pub history: PathBuf,
    /// The work done on the route, CSV or Parquet: `years` (since the scenario's start),
    /// `start_m`, `end_m` (m, the scenario's sections), `kind` (`tamping` or `renewal`). Every
    /// forward run replays it at those times instead of the policy's trigger (the record is
    /// what happened); the policy still gives the recovery model and the renewal SD.
    #[arg(long, value_name = "FILE")]
    pub events: Option<PathBuf>,
    /// Policy whose traffic and maintenance the route carried; default the first.
    #[arg(long)]
    pub policy: Option<String>,
    /// Parameters to fit, comma-separated: settlement_scale (route.ballast.settlement_scale,
    /// prior log-uniform 0.1 to 10), variability_cov (route.ballast.variability_cov, uniform 0 to
    /// 0.5), memory_fraction (the policy's maintenance.memory_fraction, uniform 0 to 1),
    /// recovery_intercept_mm and recovery_slope (the policy's maintenance.recovery.intercept_mm,
    /// mm, uniform -1 to 1, and .slope, uniform 0.05 to 0.95; they need tampings in the record).
    #[arg(long, value_name = "NAME[,NAME...]")]
    pub parameters: String,
    /// Where to write the fitted scenario (TOML, with its [calibration] table).
    #[arg(long)]
    pub out: PathBuf,
    /// Forward realisations per candidate parameter set (their mean is compared with the record;
    /// 1, the default, is plain ABC: the simulation as noisy as the record).
    #[arg(long, value_parser = super::limits::realisations, default_value_t = 1)]
    pub realisations: u64,
    /// At most this many forward runs (engine realisations) in all, 10 to 10 000 000.
    #[arg(long, value_name = "RUNS", value_parser = super::limits::budget_runs, default_value_t = 400)]
    pub budget: u64,
    /// Seed of the calibration's streams (candidates and their forward runs); default the
    /// scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `trackdet calibrate`.
pub fn run_calibrate(args: &CalibrateArgs) -> Result<String> {
    let (scenario, file) = load_scenario(Some(&args.scenario))?;
    let parameters =
        Parameter::parse_list(&args.parameters).map_err(|e| flag(e, "--parameters"))?;
    let policy =
        calibration::policy_index(&scenario, args.policy.as_deref(), &file).map_err(|e| {
            flag(
                e,
                &format!("--policy {}", args.policy.as_deref().unwrap_or("")),
            )
        })?;
    let sections = calibration::sections(&scenario)?;
    let history = history::read(
        &args.history,
        &sections,
        0.5 * scenario.route.dx_m,
        scenario.horizon_years,
    )?;
    let events = match &args.events {
        Some(path) => {
            let (work, sha256) = history::read_events(
                path,
                &sections,
                0.5 * scenario.route.dx_m,
                scenario.horizon_years,
            )?;
            Some(calibration::Events {
                work,
                file: path.display().to_string(),
                sha256,
            })
        }
        None => None,
    };
    if let Some(events) = &events {
        events.check(&scenario, policy)?;
    }
    if args.out.extension().and_then(|e| e.to_str()) != Some("toml") {
        return Err(Error::input(format!(
            "--out {}: give a .toml file for the fitted scenario",
            args.out.display()
        )));
    }
    let request = Request {
        seed: args.seed.unwrap_or(scenario.seed),
        scenario,
        file,
        policy,
        parameters,
        history,
        history_file: args.history.display().to_string(),
        events,
        realisations: args.realisations,
        budget_runs: args.budget,
    };
    let progress = Progress::counting(args.quiet, "trackdet calibrate", "forward runs");
    let calibrated = calibration::calibrate(&request, &progress).map_err(|e| match e {
        Error::Input(m) => Error::Input(m.replace("budget_runs", "--budget")),
        other => other,
    })?;
    let text = format!(
        "# Fitted by trackdet calibrate to {} (see [calibration]); `trackdet run` forecasts from it.\n{}",
        request.history_file,
        calibrated.scenario.to_toml()
    );
    output::write_text(&args.out, &text)?;
    Ok(report(&request, &calibrated, &args.out))
}

/// An input error about one flag, prefixed with it.
fn flag(error: Error, flag: &str) -> Error {
    match error {
        Error::Input(m) => Error::Input(format!("{flag}: {m}")),
        other => other,
    }
}

/// The posterior, the fit and the identifiability notes.
fn report(
    request: &Request,
    calibrated: &calibration::Calibrated,
    out: &std::path::Path,
) -> String {
    let record = calibrated
        .scenario
        .calibration
        .as_ref()
        .expect("a calibrated scenario has its record");
    let mut text = format!(
        "calibrated {} against {} ({} records): ABC-SMC, {} particles ({} in the final \
         population), {} generations, tolerance {:.4} mm, {} of {} forward runs",
        request.file,
        request.history_file,
        request.history.records.len(),
        record.particles,
        record.posterior_particles,
        record.generations,
        record.tolerance_mm,
        record.forward_runs,
        record.budget_runs
    );
    for (name, posterior) in record.posteriors() {
        if let Some(p) = posterior {
            text.push_str(&format!(
                "\n  {name}: mean {:.4}, 90 % interval {:.4} to {:.4} (prior {} {} to {})",
                p.mean, p.p05, p.p95, p.prior, p.prior_min, p.prior_max
            ));
            if p.p95 - p.p05 > 0.5 * (p.prior_max - p.prior_min) {
                text.push_str(&format!(
                    "\n    not identified: the 90 % interval spans over half the prior; this \
                     history says little about {name}"
                ));
            }
        }
    }
    for note in calibration::tradeoffs(&request.parameters, &calibrated.fit) {
        text.push_str(&format!("\n  {note}"));
    }
    match (record.rmse_mm, record.bias_mm) {
        (Some(rmse), Some(bias)) => text.push_str(&format!(
            "\n  fit at the posterior means: rmse {rmse:.4} mm, bias {bias:+.4} mm (forecast - record)"
        )),
        _ => text.push_str(
            "\n  the forecast at the posterior means could not complete (a track the traffic \
             could not run over): the posterior is wide; a larger --budget narrows it",
        ),
    }
    if calibrated.failed_runs > 0 {
        text.push_str(&format!(
            "\n  {} forward runs could not complete (track the traffic could not run over); \
             their candidates were rejected",
            calibrated.failed_runs
        ));
    }
    if calibrated.fit.unused > 0 {
        text.push_str(&format!(
            "\n  the budget ran out during generation {}: its {} runs are not in the posterior \
             (a larger --budget refines it)",
            record.generations + 1,
            calibrated.fit.unused as u64 * record.realisations
        ));
    }
    text.push_str(&format!("\nwrote {}", out.display()));
    text
}
