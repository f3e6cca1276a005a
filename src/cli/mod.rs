//! The command line. Turns arguments into calls of the library, prints results and maps errors
//! to exit codes (0 success, 2 bad input or failed run). The only module that prints.

mod calibrate;
mod deteriorate;
mod dynamics;
mod limits;
mod planner;
mod profiles;
mod run;
mod settle;
mod values;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// trackdet: Monte-Carlo forecasts of railway track geometry deterioration under traffic.
///
/// Units: lengths in metres, profile values in millimetres, speeds in km/h, forces in kN.
#[derive(Debug, Parser)]
#[command(name = "trackdet", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    /// The command to run.
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Forecast deterioration under each traffic policy of a scenario over many realisations
    /// (no SCENARIO: the embedded default).
    Run(run::RunArgs),
    /// Fit a scenario's settlement parameters to a route's recorded section SDs (ABC-SMC with
    /// the engine as the forward model); writes the fitted scenario with a [calibration] table.
    Calibrate(calibrate::CalibrateArgs),
    /// Merge the part directories of a sharded run into the files an unsharded run writes.
    Merge(run::MergeArgs),
    /// Compare the policies of a finished run with a baseline: one row per policy, ratios,
    /// differences within the Monte-Carlo noise marked.
    Compare(planner::CompareArgs),
    /// Export a run's planner tables as an XLSX workbook (one sheet per table) and/or CSV.
    Export(planner::ExportArgs),
    /// Charts of a finished run (PNG and SVG): SD D1 fans, tamping per year, spectra, ballast forces.
    Plot(planner::PlotArgs),
    /// Show a shipped scenario or check a scenario file.
    #[command(subcommand)]
    Scenario(run::ScenarioCommand),
    /// Generate a track profile from PSDs and discrete defects (CSV or Parquet).
    Profile(profiles::ProfileArgs),
    /// Per-section quality indices (SD D1/D2, max, exceedances) and the Welch PSD of a profile.
    Analyse(profiles::AnalyseArgs),
    /// Fit a PSD family to a profile by weighted least squares in log space.
    Fit(profiles::FitArgs),
    /// List and tabulate the built-in PSDs.
    #[command(subcommand)]
    Psd(profiles::PsdCommand),
    /// Forecast the settlement of one profile under traffic, cycle by cycle, with tamping.
    Deteriorate(deteriorate::DeteriorateArgs),
    /// Settlement of each sleeper under given sleeper loads (CSV/Parquet: x_m, force_kn,
    /// passes), by one settlement law: no dynamics.
    Settle(settle::SettleArgs),
    /// One vehicle pass over a profile: wheel/rail and sleeper/ballast forces (lumped or beam track).
    Pass(dynamics::PassArgs),
    /// Natural frequencies and names of a vehicle's modes on a lumped track.
    Modes(dynamics::ModesArgs),
}

/// Runs the command line with the process arguments.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli.command) {
        Ok(text) => match print(&text) {
            Ok(()) => ExitCode::SUCCESS,
            // A reader that stopped reading (`| head`) wants no more: not an error.
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "error: writing to stdout: {e}");
                ExitCode::from(2)
            }
        },
        Err(error) => {
            let _ = writeln!(std::io::stderr(), "error: {error}");
            ExitCode::from(2)
        }
    }
}

/// Prints a command's result on stdout, reporting a full or closed stdout instead of panicking.
fn print(text: &str) -> std::io::Result<()> {
    if text.is_empty() {
        return Ok(());
    }
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{text}")?;
    stdout.flush()
}

fn run(command: &Command) -> crate::Result<String> {
    let planner = &["alert_position", "speed_kmh", "bands", "baseline"];
    match command {
        Command::Run(args) => run::run_forecast(args).map_err(|e| flags(e, &["threads", "resume"])),
        Command::Calibrate(args) => calibrate::run_calibrate(args),
        Command::Merge(args) => run::run_merge(args),
        Command::Compare(args) => planner::run_compare(args).map_err(|e| flags(e, planner)),
        Command::Export(args) => planner::run_export(args).map_err(|e| flags(e, planner)),
        Command::Plot(args) => planner::run_plot(args).map_err(|e| flags(e, planner)),
        Command::Scenario(command) => run::run_scenario(command),
        Command::Profile(args) => {
            profiles::run_profile(args).map_err(|e| flags(e, &["length_m", "dx_m", "band_m"]))
        }
        Command::Analyse(args) => profiles::run_analyse(args)
            .map_err(|e| flags(e, &["section_m", "overlap", "resample_m"])),
        Command::Fit(args) => {
            profiles::run_fit(args).map_err(|e| flags(e, &["overlap", "resample_m"]))
        }
        Command::Psd(command) => profiles::run_psd(command),
        Command::Deteriorate(args) => deteriorate::run_deteriorate(args).map_err(|e| {
            let keys = [
                "length_m",
                "dx_m",
                "band_m",
                "section_m",
                "lateral_cov",
                "traffic",
            ];
            flags(e, &keys)
        }),
        Command::Settle(args) => settle::run_settle(args),
        Command::Pass(args) => dynamics::run_pass(args).map_err(|e| flags(e, &["length_m"])),
        Command::Modes(args) => dynamics::run_modes(args),
    }
}

/// Names the command's flags in a library input error: the library names its parameters
/// (`length_m`), and each of `keys` becomes its flag (`--length-m`) where it stands as a word
/// of its own (not inside a key path such as `route.length_m`).
fn flags(error: crate::Error, keys: &[&str]) -> crate::Error {
    match error {
        crate::Error::Input(message) => crate::Error::Input(keys.iter().fold(message, |m, key| {
            replace_word(&m, key, &format!("--{}", key.replace('_', "-")))
        })),
        other => other,
    }
}

/// `text` with each free-standing `word` replaced: neither neighbour is a letter, digit, `_`,
/// `.` or `-`.
fn replace_word(text: &str, word: &str, with: &str) -> String {
    let joins = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || "_.-".contains(c));
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(word) {
        let before = rest[..at].chars().last().or_else(|| out.chars().last());
        let after = rest[at + word.len()..].chars().next();
        out.push_str(&rest[..at]);
        if joins(before) || joins(after) {
            out.push_str(word);
        } else {
            out.push_str(with);
        }
        rest = &rest[at + word.len()..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn library_parameters_become_the_commands_flags() {
        let error = crate::Error::input(
            "length_m 5 at dx_m 0.1; route.length_m and length_mm stay; (length_m)",
        );
        let message = flags(error, &["length_m", "dx_m"]).to_string();
        assert_eq!(
            message,
            "--length-m 5 at --dx-m 0.1; route.length_m and length_mm stay; (--length-m)"
        );
        let numerics = flags(crate::Error::Numerics("length_m".into()), &["length_m"]);
        assert_eq!(numerics.to_string(), "length_m");
    }
}
