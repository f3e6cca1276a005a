//! `trackdet calibrate`: the history file's checks, the recovery of a known settlement scale
//! from a history made by `trackdet run` with another seed, determinism for a seed, and the
//! fitted scenario running and plotting.

use std::path::{Path, PathBuf};

use trackdet::output::read_table;
use trackdet::scenario::Scenario;

use crate::common::{captured, ok};

/// A small route for CI: 200 m in four 50 m sections, 4 years of freight at 20 MGT a year,
/// no maintenance, the geometry updated every year.
fn scenario_text(settlement_scale: f64) -> String {
    format!(
        "name = \"calibration-test\"\n\
         seed = 7\n\
         realisations = 1\n\
         horizon_years = 4\n\
         cycle = {{ years = 1.0 }}\n\
         [route]\n\
         length_m = 200\n\
         section_m = 50\n\
         dx_m = 0.1\n\
         track = \"hunt-standard\"\n\
         solver = \"lumped\"\n\
         [route.irregularity]\n\
         vertical_psd = \"hunt-vertical\"\n\
         band_m = [1.0, 70.0]\n\
         [route.ballast]\n\
         variability_cov = 0.1\n\
         settlement_scale = {settlement_scale}\n\
         [settlement]\n\
         law = \"shenton\"\n\
         sleeper_factor = 1.1\n\
         [[policy]]\n\
         name = \"freight\"\n\
         traffic = [{{ vehicle = \"hunt-freight-25t\", speed_kmh = 96, mgt_per_year = 20.0 }}]\n"
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The section SDs of realisation 0 of a run as a history CSV.
fn history_from_run(run: &Path, path: &Path) {
    let cycles = read_table(&run.join("cycles.parquet")).unwrap();
    let years = cycles.f64s("years").unwrap();
    let start = cycles.f64s("start_m").unwrap();
    let end = cycles.f64s("end_m").unwrap();
    let sd = cycles.f64s("sd_d1_mm").unwrap();
    let realisation = cycles.i64s("realisation").unwrap();
    let mut text = String::from("years,start_m,end_m,sd_d1_mm\n");
    for i in 0..years.len() {
        if realisation[i] == 0 {
            text.push_str(&format!("{},{},{},{}\n", years[i], start[i], end[i], sd[i]));
        }
    }
    std::fs::write(path, text).unwrap();
}

fn refused(args: &[&str]) -> String {
    let (success, _, stderr) = captured(args);
    assert!(!success, "{args:?} should fail");
    stderr
}

#[test]
fn bad_histories_and_parameters_name_the_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "s.toml", &scenario_text(1.0));
    let s = scenario.to_str().unwrap();
    let out = dir.path().join("fitted.toml");
    let o = out.to_str().unwrap();
    let good = "years,start_m,end_m,sd_d1_mm\n0,0,50,0.8\n1,50,100,0.9\n";
    let cases = [
        (
            "empty.csv",
            "years,start_m,end_m,sd_d1_mm\n",
            "settlement_scale",
            vec!["empty.csv", "empty"],
        ),
        (
            "sections.csv",
            "years,start_m,end_m,sd_d1_mm\n0,0,50,0.8\n1,60,110,0.9\n",
            "settlement_scale",
            vec!["sections.csv", "row 2", "column start_m", "60"],
        ),
        (
            "ends.csv",
            "years,start_m,end_m,sd_d1_mm\n0,0,40,0.8\n",
            "settlement_scale",
            vec!["ends.csv", "row 1", "column end_m"],
        ),
        (
            "long.csv",
            "years,start_m,end_m,sd_d1_mm\n0,0,50,0.8\n1,0,50,0.9\n6,0,50,1.0\n",
            "settlement_scale",
            vec!["long.csv", "row 3", "column years", "horizon_years = 4"],
        ),
        (
            "columns.csv",
            "years,start_m,end_m,sd_mm\n0,0,50,0.8\n",
            "settlement_scale",
            vec!["columns.csv", "sd_d1_mm"],
        ),
        (
            "good.csv",
            good,
            "settlement_scale,colour",
            vec![
                "--parameters",
                "colour",
                "settlement_scale, variability_cov, memory_fraction",
            ],
        ),
        (
            "good2.csv",
            good,
            "memory_fraction",
            vec!["memory_fraction", "no [policy.maintenance]"],
        ),
    ];
    for (name, text, parameters, needles) in cases {
        let history = write(dir.path(), name, text);
        let stderr = refused(&[
            "calibrate",
            s,
            "--history",
            history.to_str().unwrap(),
            "--parameters",
            parameters,
            "--out",
            o,
        ]);
        for needle in needles {
            assert!(
                stderr.contains(needle),
                "{name}: '{needle}' not in {stderr}"
            );
        }
        assert!(!out.exists());
    }
    let history = write(dir.path(), "h.csv", good);
    let stderr = refused(&[
        "calibrate",
        s,
        "--history",
        history.to_str().unwrap(),
        "--parameters",
        "settlement_scale",
        "--policy",
        "passenger",
        "--out",
        o,
    ]);
    assert!(
        stderr.contains("--policy passenger") && stderr.contains("freight"),
        "{stderr}"
    );
}

#[test]
fn a_known_settlement_scale_is_recovered_and_the_fit_runs_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let truth = 2.0;
    let record_run = dir.path().join("record");
    let truth_file = write(dir.path(), "truth.toml", &scenario_text(truth));
    ok(&[
        "run",
        truth_file.to_str().unwrap(),
        "--seed",
        "99",
        "--out",
        record_run.to_str().unwrap(),
        "--quiet",
    ]);
    let history = dir.path().join("history.csv");
    history_from_run(&record_run, &history);
    let prior = write(dir.path(), "prior.toml", &scenario_text(1.0));
    let fitted = dir.path().join("fitted.toml");
    let text = ok(&[
        "calibrate",
        prior.to_str().unwrap(),
        "--history",
        history.to_str().unwrap(),
        "--parameters",
        "settlement_scale",
        "--realisations",
        "1",
        "--budget",
        "200",
        "--seed",
        "5",
        "--out",
        fitted.to_str().unwrap(),
        "--quiet",
    ]);
    let scenario =
        Scenario::from_toml(&std::fs::read_to_string(&fitted).unwrap(), "fitted.toml").unwrap();
    let record = scenario.calibration.as_ref().unwrap();
    let posterior = record.settlement_scale.as_ref().unwrap();
    assert!(
        (posterior.mean / truth - 1.0).abs() < 0.15,
        "posterior mean {} vs truth {truth}: {text}",
        posterior.mean
    );
    assert_eq!(scenario.route.ballast.settlement_scale, posterior.mean);
    assert!(posterior.p05 <= posterior.mean && posterior.mean <= posterior.p95);
    assert_eq!(record.method, "abc-smc");
    assert_eq!(record.history_sha256.len(), 64);
    assert!(
        record.forward_runs <= 200 && record.generations >= 1,
        "{record:?}"
    );
    assert!(record.rmse_mm.is_some_and(|r| r.is_finite() && r > 0.0));
    assert_eq!(scenario.seed, 7);
    // The fitted scenario checks, runs and plots the record against the forecast.
    ok(&["scenario", "check", fitted.to_str().unwrap()]);
    let forecast = dir.path().join("forecast");
    ok(&[
        "run",
        fitted.to_str().unwrap(),
        "--realisations",
        "2",
        "--out",
        forecast.to_str().unwrap(),
        "--quiet",
    ]);
    let plots = dir.path().join("plots");
    let text = ok(&[
        "plot",
        forecast.to_str().unwrap(),
        "--out",
        plots.to_str().unwrap(),
    ]);
    assert!(text.contains("calibration"), "{text}");
    assert!(plots.join("calibration.png").exists() && plots.join("calibration.svg").exists());
}

#[test]
fn a_calibration_is_a_pure_function_of_its_seed() {
    let dir = tempfile::tempdir().unwrap();
    let prior = write(dir.path(), "prior.toml", &scenario_text(1.0));
    let history = write(
        dir.path(),
        "h.csv",
        "years,start_m,end_m,sd_d1_mm\n0,0,50,0.8\n2,0,50,1.4\n2,150,200,1.2\n",
    );
    let calibrate = |seed: &str, name: &str| {
        let out = dir.path().join(name);
        ok(&[
            "calibrate",
            prior.to_str().unwrap(),
            "--history",
            history.to_str().unwrap(),
            "--parameters",
            "settlement_scale,variability_cov",
            "--realisations",
            "1",
            "--budget",
            "12",
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        std::fs::read_to_string(out).unwrap()
    };
    let a = calibrate("3", "a.toml");
    assert_eq!(a, calibrate("3", "b.toml"));
    assert_ne!(a, calibrate("4", "c.toml"));
}

/// The calibration scenario with a maintenance policy whose trigger never fires (the record
/// says when the route was tamped).
fn maintained_text() -> String {
    scenario_text(1.0)
        + "[policy.maintenance]\n\
           trigger = { kind = \"section-sd\", limit_mm = 100.0 }\n\
           recovery = { model = \"audley-andrews\", intercept_mm = 0.3, slope = 0.2, scatter_sd_mm = 0.0 }\n\
           memory_fraction = 0.0\n"
}

#[test]
fn bad_event_files_name_the_file_row_and_column_and_a_good_one_is_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let maintained = write(dir.path(), "m.toml", &maintained_text());
    let bare = write(dir.path(), "bare.toml", &scenario_text(1.0));
    let history = write(
        dir.path(),
        "h.csv",
        "years,start_m,end_m,sd_d1_mm\n0,0,50,0.8\n2,0,50,1.4\n3,0,50,0.9\n",
    );
    let out = dir.path().join("fitted.toml");
    let calibrate = |scenario: &Path, events: &Path| {
        vec![
            "calibrate".to_string(),
            scenario.display().to_string(),
            "--history".into(),
            history.display().to_string(),
            "--events".into(),
            events.display().to_string(),
            "--parameters".into(),
            "settlement_scale".into(),
            "--budget".into(),
            "12".into(),
            "--out".into(),
            out.display().to_string(),
            "--quiet".into(),
        ]
    };
    let header = "years,start_m,end_m,kind\n";
    let cases = [
        (
            "kind.csv",
            "2.5,0,50,grinding\n",
            vec![
                "kind.csv",
                "row 1",
                "column kind",
                "grinding",
                "tamping, renewal",
            ],
        ),
        (
            "section.csv",
            "2.5,0,50,tamping\n1,60,110,tamping\n",
            vec!["section.csv", "row 2", "column start_m", "60"],
        ),
        (
            "late.csv",
            "5,0,50,tamping\n",
            vec!["late.csv", "row 1", "column years", "horizon_years"],
        ),
        (
            "renewal.csv",
            "2.5,50,100,renewal\n",
            vec!["renewal.csv", "row 1", "column kind", "sd_after_mm"],
        ),
    ];
    for (name, rows, needles) in cases {
        let events = write(dir.path(), name, &format!("{header}{rows}"));
        let args = calibrate(&maintained, &events);
        let stderr = refused(&args.iter().map(String::as_str).collect::<Vec<_>>());
        for needle in needles {
            assert!(
                stderr.contains(needle),
                "{name}: '{needle}' not in {stderr}"
            );
        }
        assert!(!out.exists());
    }
    let columns = write(dir.path(), "columns.csv", "years,start_m,end_m\n2.5,0,50\n");
    let args = calibrate(&maintained, &columns);
    let stderr = refused(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        stderr.contains("columns.csv") && stderr.contains("kind"),
        "{stderr}"
    );
    let events = write(
        dir.path(),
        "events.csv",
        &format!("{header}2.5,0,50,tamping\n"),
    );
    let args = calibrate(&bare, &events);
    let stderr = refused(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        stderr.contains("events.csv") && stderr.contains("[policy.maintenance]"),
        "{stderr}"
    );
    // The good file: the fitted scenario records it, and its forecast (the policy deciding)
    // still runs.
    let args = calibrate(&maintained, &events);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let fitted = std::fs::read_to_string(&out).unwrap();
    assert!(
        fitted.contains("events = ") && fitted.contains("events_sha256 = "),
        "{fitted}"
    );
    Scenario::from_toml(&fitted, "fitted.toml").unwrap();
}
