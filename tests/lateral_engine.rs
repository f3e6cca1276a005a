//! The lateral channel through the command line: `deteriorate --lateral` and a scenario with
//! `lateral = true` under `run` (columns, determinism across threads and shards, clear errors).

use std::path::Path;

use trackdet::output::read_table;

use crate::common;
use common::{ok, trackdet};

const LATERAL_COLUMNS: [&str; 8] = [
    "sd_lateral_d1_mm",
    "sd_lateral_d2_mm",
    "max_abs_lateral_d1_mm",
    "mean_lateral_shift_mm",
    "max_lateral_shift_mm",
    "sd_lateral_shift_mm",
    "peak_lateral_force_kn",
    "peak_lateral_ratio",
];

#[test]
fn deteriorate_lateral_writes_the_alignment_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    ok(&[
        "deteriorate",
        "--psd",
        "none",
        "--length-m",
        "100",
        "--defect",
        "lateral-kink:at_m=50,angle_mrad=10",
        "--track",
        "hunt-standard",
        "--traffic",
        "hunt-wagon-b@64:40000",
        "--cycles",
        "2",
        "--section-m",
        "50",
        "--lateral",
        "--out",
        out.to_str().unwrap(),
    ]);
    let cycles = read_table(&out.join("cycles.parquet")).unwrap();
    for column in LATERAL_COLUMNS {
        assert!(cycles.f64s(column).is_some(), "{column}");
    }
    let shift = cycles.f64s("max_lateral_shift_mm").unwrap();
    let cycle = cycles.i64s("cycle").unwrap();
    // No shift before traffic, some after; the kink section moves most.
    for (c, s) in cycle.iter().zip(shift) {
        assert!(if *c == 0 { *s == 0.0 } else { *s > 0.0 }, "cycle {c}: {s}");
    }
    let profiles = read_table(&out.join("profiles.parquet")).unwrap();
    assert!(profiles.f64s("lateral_mm").is_some());
    // Without lateral data the vehicle is named.
    let failed = trackdet(&[
        "deteriorate",
        "--psd",
        "none",
        "--length-m",
        "100",
        "--track",
        "hunt-standard",
        "--traffic",
        "hunt-freight-25t@64:1000",
        "--lateral",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&failed.stderr);
    assert!(
        !failed.status.success() && stderr.contains("hunt-freight-25t"),
        "{stderr}"
    );
}

/// The shipped lateral scenario cut down: 200 m, 2 realisations, two cycles.
fn small_lateral_scenario(dir: &Path) -> String {
    let text = ok(&["scenario", "show", "lateral-kinks"])
        .replace("realisations = 6", "realisations = 2")
        .replace("length_m = 400", "length_m = 200")
        .replace("horizon_years = 4", "horizon_years = 2")
        .replace("at_m = 280", "at_m = 160")
        .replace("return_m = 60", "return_m = 30");
    let path = dir.join("lateral.toml");
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn lateral_scenarios_are_deterministic_across_threads_and_shards() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_lateral_scenario(dir.path());
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    ok(&[
        "run",
        &scenario,
        "--out",
        &path("one"),
        "--threads",
        "1",
        "--quiet",
    ]);
    ok(&[
        "run",
        &scenario,
        "--out",
        &path("two"),
        "--threads",
        "2",
        "--quiet",
    ]);
    ok(&[
        "run",
        &scenario,
        "--out",
        &path("p0"),
        "--shard",
        "0/2",
        "--quiet",
    ]);
    ok(&[
        "run",
        &scenario,
        "--out",
        &path("p1"),
        "--shard",
        "1/2",
        "--quiet",
    ]);
    ok(&["merge", &path("p0"), &path("p1"), "--out", &path("merged")]);
    for table in ["cycles.parquet", "events.parquet", "summary.parquet"] {
        let one = std::fs::read(dir.path().join("one").join(table)).unwrap();
        for other in ["two", "merged"] {
            let bytes = std::fs::read(dir.path().join(other).join(table)).unwrap();
            assert!(one == bytes, "{table} differs in {other}");
        }
    }
    let cycles = read_table(&dir.path().join("one/cycles.parquet")).unwrap();
    for column in LATERAL_COLUMNS {
        let values = cycles.f64s(column).unwrap_or_else(|| panic!("{column}"));
        assert!(values.iter().all(|v| v.is_finite()), "{column}");
    }
    let summary = read_table(&dir.path().join("one/summary.parquet")).unwrap();
    let metrics = summary.strs("metric").unwrap();
    assert!(metrics.iter().any(|m| m == "max_lateral_shift_mm"));
    // The planner outputs carry the alignment: compare figures, a fan chart, an export sheet.
    ok(&["compare", &path("one")]);
    let compare = read_table(&dir.path().join("one/compare.parquet")).unwrap();
    let shift = compare
        .f64s("max_lateral_shift_horizon_mean_mm")
        .expect("lateral figure in compare");
    assert!(shift.iter().all(|v| *v > 0.0), "{shift:?}");
    assert!(
        compare
            .f64s("sd_lateral_d1_horizon_mean_mm_ratio")
            .is_some()
    );
    ok(&["plot", &path("one"), "--out", &path("plots")]);
    assert!(dir.path().join("plots/sd_lateral_d1_fan.png").exists());
    ok(&["export", &path("one"), "--csv", &path("csv")]);
    assert!(dir.path().join("csv/route_lateral_sd.csv").exists());
}

#[test]
fn scenario_check_refuses_vertical_only_vehicles_in_lateral_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        ok(&["scenario", "show", "lateral-kinks"]).replace("hunt-wagon-b", "hunt-freight-25t");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = trackdet(&["scenario", "check", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("policy[1].traffic[0].vehicle") && stderr.contains("[lateral]"),
        "{stderr}"
    );
}

#[test]
fn shipped_scenarios_run_by_name() {
    let out = ok(&["scenario", "check", "lateral-kinks"]);
    assert!(out.contains("lateral-kinks.toml (embedded): ok"), "{out}");
    let failed = trackdet(&["scenario", "check", "no-such-scenario"]);
    assert!(!failed.status.success());
}
