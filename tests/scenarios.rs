//! Every shipped scenario (`scenarios/*.toml`) runs to completion, cut down to a fast check: one
//! realisation and a horizon of two geometry cycles, so that a shipped example cannot break
//! unnoticed. The route and the physics are the shipped ones.

use std::path::Path;

use crate::common;
use common::captured;

/// Years of `cycles` geometry cycles of `scenario`: a calendar cycle directly, a tonnage cycle
/// through the first policy's tonnage per year.
fn horizon_years(scenario: &toml::Table, cycles: f64) -> f64 {
    let cycle = scenario["cycle"].as_table().unwrap();
    if let Some(years) = cycle.get("years") {
        return cycles * years.as_float().unwrap();
    }
    let mgt = cycle["mgt"].as_float().unwrap();
    let policy = &scenario["policy"].as_array().unwrap()[0];
    let mgt_per_year: f64 = policy["traffic"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["mgt_per_year"].as_float().unwrap())
        .sum();
    cycles * mgt / mgt_per_year
}

#[test]
fn every_shipped_scenario_runs_to_completion() {
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<_> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios"))
            .unwrap()
            .map(|entry| entry.unwrap().path())
            .filter(|path| path.extension().is_some_and(|e| e == "toml"))
            .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    // Segment tables are read relative to the scenario file: they go next to the copies.
    for entry in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")).unwrap()
    {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "csv") {
            std::fs::copy(&path, dir.path().join(path.file_name().unwrap())).unwrap();
        }
    }
    for file in files {
        let mut scenario: toml::Table =
            toml::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        let horizon = horizon_years(&scenario, 2.0);
        scenario.insert("horizon_years".into(), toml::Value::Float(horizon));
        scenario.insert("realisations".into(), toml::Value::Integer(1));
        let name = file.file_stem().unwrap().to_str().unwrap();
        let short = dir.path().join(format!("{name}.toml"));
        std::fs::write(&short, toml::to_string(&scenario).unwrap()).unwrap();
        let out = dir.path().join(name);
        let (success, _, stderr) = captured(&[
            "run",
            short.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(success, "scenario {name} failed: {stderr}");
        assert!(out.join("manifest.json").exists(), "{name}");
    }
}

#[test]
fn a_scenario_without_the_maintenance_keys_runs() {
    // The default scenario as written before inspections, urgent actions and costs existed:
    // no `inspection_interval_months`, `delay_months`, `urgent`, `run_out_m` or `[costs]`.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/default.toml"),
    )
    .unwrap();
    let new_keys = [
        "inspection_interval_months",
        "delay_months",
        "urgent",
        "run_out_m",
    ];
    let old: String = text
        .lines()
        .filter(|l| !new_keys.iter().any(|k| l.trim_start().starts_with(k)))
        .take_while(|l| !l.starts_with("[costs]"))
        .collect::<Vec<_>>()
        .join("\n");
    let mut scenario: toml::Table = toml::from_str(&old).unwrap();
    assert!(!scenario.contains_key("costs"));
    let horizon = horizon_years(&scenario, 2.0);
    scenario.insert("horizon_years".into(), toml::Value::Float(horizon));
    scenario.insert("realisations".into(), toml::Value::Integer(1));
    let file = dir.path().join("old.toml");
    std::fs::write(&file, toml::to_string(&scenario).unwrap()).unwrap();
    let out = dir.path().join("old");
    let (success, _, stderr) = captured(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(success, "the old scenario failed: {stderr}");
    assert!(out.join("manifest.json").exists());
    assert!(out.join("inspections.parquet").exists());
}
