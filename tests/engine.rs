//! `trackdet run`, `merge` and `scenario` end to end: determinism across threads and shards,
//! resume, the output schema (also read from Python when pyarrow is available) and bad
//! scenarios.

use std::path::Path;
use std::process::Command;

use crate::common;
use common::{ok, small_scenario, trackdet};

fn bytes(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(file).display()))
}

const TABLES: [&str; 7] = [
    "cycles.parquet",
    "events.parquet",
    "inspections.parquet",
    "costs.parquet",
    "summary.parquet",
    "spectra.parquet",
    "warnings.parquet",
];

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn threads_and_shards_give_bit_identical_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    ok(&["run", s, "--out", &path("one"), "--threads", "1", "--quiet"]);
    ok(&["run", s, "--out", &path("two"), "--threads", "2", "--quiet"]);
    ok(&[
        "run",
        s,
        "--out",
        &path("part0"),
        "--shard",
        "0/2",
        "--quiet",
    ]);
    ok(&[
        "run",
        s,
        "--out",
        &path("part1"),
        "--shard",
        "1/2",
        "--quiet",
    ]);
    let merged = ok(&[
        "merge",
        &path("part0"),
        &path("part1"),
        "--out",
        &path("merged"),
    ]);
    assert!(merged.contains("merged 2 parts"), "{merged}");
    for table in TABLES {
        let reference = bytes(&dir.path().join("one"), table);
        assert_eq!(
            reference,
            bytes(&dir.path().join("two"), table),
            "{table}: 1 vs 2 threads"
        );
        assert_eq!(
            reference,
            bytes(&dir.path().join("merged"), table),
            "{table}: merged shards"
        );
    }
    // The new tables are not trivially identical: the small default scenario inspects and
    // costs every section.
    for table in ["inspections.parquet", "costs.parquet"] {
        let rows = trackdet::output::parquet_rows(&dir.path().join("one").join(table)).unwrap();
        assert!(rows > 0, "{table}: no rows");
    }
    let manifest = manifest(&dir.path().join("one"));
    for other in ["two", "merged"] {
        assert_eq!(
            manifest["warnings"],
            self::manifest(&dir.path().join(other))["warnings"],
            "warnings: one vs {other}"
        );
    }
    for key in [
        "trackdet_version",
        "scenario_hash",
        "scenario",
        "seed",
        "schema_version",
        "wall_time_s",
        "warnings",
    ] {
        assert!(!manifest[key].is_null(), "{key}");
    }
    // Missing or duplicated parts are refused.
    let missing = trackdet(&["merge", &path("part0"), "--out", &path("bad")]);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("missing"));
    let twice = trackdet(&[
        "merge",
        &path("part0"),
        &path("part0"),
        &path("part1"),
        "--out",
        &path("bad"),
    ]);
    assert!(String::from_utf8_lossy(&twice.stderr).contains("duplicated"));
    python_schema_check(&dir.path().join("one"));
    ok(&[
        "export",
        &path("one"),
        "--xlsx",
        &path("one/tables.xlsx"),
        "--csv",
        &path("csv"),
    ]);
    assert_eq!(&bytes(&dir.path().join("one"), "tables.xlsx")[..2], b"PK");
    let csv = std::fs::read_to_string(dir.path().join("csv/sd_trajectories.csv")).unwrap();
    assert!(csv.starts_with("policy,section,start_m,end_m,cycle,years,mgt,sd_d1_mean_mm"));
}

fn python_schema_check(dir: &Path) {
    let script = r#"
import sys
import os
try:
    import pyarrow.parquet as pq
except ImportError:
    if os.environ.get("CI") == "true":
        sys.exit("pyarrow is missing under CI: .ci/run installs it")
    print("skipped: pyarrow not installed"); sys.exit(0)
d = sys.argv[1]
cycles = pq.read_table(d + "/cycles.parquet")
need = ["policy", "realisation", "cycle", "years", "mgt", "section", "sd_d1_mm", "sd_d2_mm",
        "mean_settlement_mm", "max_settlement_mm", "peak_wheel_force_kn", "peak_ballast_force_kn", "tamped"]
missing = [c for c in need if c not in cycles.column_names]
assert not missing, missing
assert str(cycles.schema.field("tamped").type) == "bool"
assert "string" in str(cycles.schema.field("policy").type)
events = pq.read_table(d + "/events.parquet")
for c in ["policy", "realisation", "cycle", "section", "kind", "sd_before_mm", "sd_after_mm"]:
    assert c in events.column_names, c
for c in ["years", "start_years", "end_years", "length_m"]:
    assert c in events.column_names, c
inspections = pq.read_table(d + "/inspections.parquet")
for c in ["policy", "realisation", "years", "mgt", "section", "sd_d1_mm", "max_abs_d1_mm", "action"]:
    assert c in inspections.column_names, c
costs = pq.read_table(d + "/costs.parquet")
for c in ["policy", "realisation", "years", "section", "kind", "cost", "discounted_cost"]:
    assert c in costs.column_names, c
summary = pq.read_table(d + "/summary.parquet").to_pydict()
for c in ["policy", "section", "cycle", "metric", "mean", "p10", "p50", "p90", "count"]:
    assert c in summary, c
assert all(a <= b <= c for a, b, c in zip(summary["p10"], summary["p50"], summary["p90"]))
assert "years_to_first_intervention" in summary["metric"]
spectra = pq.read_table(d + "/spectra.parquet").to_pydict()
for c in ["policy", "realisation", "cycle", "years", "wavelength_m", "cycles_per_m", "density_m2_per_cycle_per_m"]:
    assert c in spectra, c
assert sorted(set(spectra["cycle"])) == [0, 2], sorted(set(spectra["cycle"]))
assert all(v >= 0 for v in spectra["density_m2_per_cycle_per_m"])
print("schema ok")
"#;
    match Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(dir)
        .output()
    {
        Ok(out) => assert!(
            out.status.success(),
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(_) => eprintln!("skipped: python3 not found"),
    }
}

#[test]
fn resume_keeps_finished_realisations() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    ok(&["run", s, "--out", o, "--quiet"]);
    let reference: Vec<Vec<u8>> = TABLES.iter().map(|t| bytes(&out, t)).collect();
    // Mark one realisation's work file so a recomputation would be visible, drop another.
    let work = out.join("work");
    std::fs::remove_file(work.join("p1-r2.cycles.parquet")).unwrap();
    let stamp = std::fs::metadata(work.join("p0-r0.cycles.parquet"))
        .unwrap()
        .modified()
        .unwrap();
    ok(&["run", s, "--out", o, "--quiet", "--resume"]);
    assert_eq!(
        stamp,
        std::fs::metadata(work.join("p0-r0.cycles.parquet"))
            .unwrap()
            .modified()
            .unwrap()
    );
    assert!(work.join("p1-r2.cycles.parquet").exists());
    for (table, expected) in TABLES.iter().zip(&reference) {
        assert_eq!(&bytes(&out, table), expected, "{table}");
    }
    // Resuming another scenario into the same directory is refused.
    let other = ok(&["scenario", "show"]).replace("seed = 20261214", "seed = 5");
    let other_path = dir.path().join("other.toml");
    std::fs::write(&other_path, other).unwrap();
    let refused = trackdet(&[
        "run",
        other_path.to_str().unwrap(),
        "--out",
        o,
        "--resume",
        "--quiet",
    ]);
    assert!(String::from_utf8_lossy(&refused.stderr).contains("another scenario"));
}

#[test]
fn bad_scenarios_fail_with_the_key_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let base = ok(&["scenario", "show"]);
    for (edit, needle) in [
        (base.replace("realisations = 8", "realisations = 8\ncolour = \"red\""), "colour"),
        (base.replacen("speed_kmh = 96", "speed_kmh = -96", 1), "speed_kmh"),
        (base.replacen("vehicle = \"hunt-freight-25t\"", "vehicle = \"no-such-wagon\"", 1), "no-such-wagon"),
        (
            base.replacen(
                "traffic = [\n  { vehicle = \"hunt-freight-25t\", speed_kmh = 96, mgt_per_year = 6.0 },\n  { vehicle = \"passenger-coach-8.5t\", speed_kmh = 200, mgt_per_year = 6.0 },\n]",
                "traffic = []",
                1,
            ),
            "no traffic",
        ),
        (base.replacen("discount_rate = 0.035", "discount_rate = 2", 1), "costs.discount_rate = 2: must be in [0, 1]"),
        (base.replacen("response_days = 7", "response_days = -1", 1), "urgent.response_days = -1"),
        (
            base.replacen("inspection_interval_months = 6", "inspection_interval_months = 0", 1),
            "inspection_interval_months = 0: must be in (0, 120]",
        ),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, &edit).unwrap();
        let out = trackdet(&["scenario", "check", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{needle}: {stderr}");
        assert!(stderr.contains(needle) && stderr.contains("bad.toml"), "{needle}: {stderr}");
        let run = trackdet(&["run", path.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
        assert_eq!(run.status.code(), Some(2));
    }
    for example in ["default", "high-speed", "heavy-haul", "weld-quality"] {
        let text = ok(&["scenario", "show", example]);
        let path = dir.path().join(format!("{example}.toml"));
        std::fs::write(&path, text).unwrap();
        assert!(ok(&["scenario", "check", path.to_str().unwrap()]).contains("ok"));
    }
}

/// The default scenario inspected monthly (the busiest legal decision clock of both policies)
/// runs to its horizon, and no tamping lifts a sleeper by more than a tamper does (tens of mm):
/// with each sleeper's own lift in Shenton's L term the most-lifted sleepers settled most and
/// were lifted most next time, until the lifts reached hundreds of mm and the run stopped.
#[test]
fn a_monthly_clock_runs_the_default_to_its_horizon_with_tamper_sized_lifts() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/default.toml"),
    )
    .unwrap()
    .replace(
        "inspection_interval_months = 6",
        "inspection_interval_months = 1",
    );
    assert_eq!(text.matches("inspection_interval_months = 1").count(), 2);
    let scenario = dir.path().join("monthly.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.path().join("out");
    ok(&[
        "run",
        scenario.to_str().unwrap(),
        "--realisations",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let events =
        trackdet::output::read_table_with_text(&out.join("events.parquet"), &["kind"]).unwrap();
    let Some(trackdet::output::Column::F64(lifts)) = events.get("max_lift_mm") else {
        panic!("events.parquet has no max_lift_mm column");
    };
    let tampings = lifts.iter().filter(|l| l.is_finite()).count();
    assert!(tampings > 10, "{tampings} tampings");
    let largest = lifts
        .iter()
        .copied()
        .filter(|l| l.is_finite())
        .fold(0.0, f64::max);
    assert!(largest < 60.0, "largest lift {largest} mm");
}

/// A measured initial profile (`route.initial_profile`) is every realisation's geometry at
/// cycle 0: its section SDs are the ones `analyse` reads from the file, in each realisation,
/// while the ballast variability stays random; a changed file no longer matches the recorded
/// hash, and a missing one names the key.
#[test]
fn a_measured_initial_profile_is_reproduced_at_cycle_0() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("x_m,vertical_mm\n");
    for k in 0..=2000 {
        let x = 0.1 * k as f64;
        let z = 2.0 * (2.0 * std::f64::consts::PI * x / 17.0).sin()
            + 1.0 * (2.0 * std::f64::consts::PI * x / 7.3).cos();
        csv.push_str(&format!("{x:.1},{z:.6}\n"));
    }
    std::fs::write(dir.path().join("measured.csv"), &csv).unwrap();
    let scenario = "name = \"measured\"\nseed = 3\nrealisations = 2\nhorizon_years = 2\n\
         cycle = { years = 1.0 }\n[route]\nlength_m = 200\nsection_m = 50\ndx_m = 0.1\n\
         track = \"hunt-standard\"\nsolver = \"lumped\"\ninitial_profile = \"measured.csv\"\n\
         [route.irregularity]\nvertical_psd = \"hunt-vertical\"\nband_m = [1.0, 70.0]\n\
         [route.ballast]\nvariability_cov = 0.1\n[settlement]\nlaw = \"shenton\"\n\
         sleeper_factor = 1.1\n[[policy]]\nname = \"freight\"\n\
         traffic = [{ vehicle = \"hunt-freight-25t\", speed_kmh = 96, mgt_per_year = 20.0 }]\n";
    let path = dir.path().join("s.toml");
    std::fs::write(&path, scenario).unwrap();
    let out = dir.path().join("out");
    ok(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let sections = dir.path().join("sections.csv");
    ok(&[
        "analyse",
        dir.path().join("measured.csv").to_str().unwrap(),
        "--section-m",
        "50",
        "--out",
        sections.to_str().unwrap(),
    ]);
    let measured = trackdet::output::read_table(&sections).unwrap();
    let expected = measured.f64s("sd_d1_mm").unwrap();
    assert_eq!(expected.len(), 4);
    let cycles = trackdet::output::read_table(&out.join("cycles.parquet")).unwrap();
    let (cycle, sd) = (
        cycles.i64s("cycle").unwrap(),
        cycles.f64s("sd_d1_mm").unwrap(),
    );
    let realisation = cycles.i64s("realisation").unwrap();
    let section = cycles.i64s("section").unwrap();
    let mut checked = 0;
    for i in 0..cycle.len() {
        if cycle[i] == 0 {
            let want = expected[section[i] as usize];
            assert!((sd[i] - want).abs() < 1e-9 * want, "{} vs {want}", sd[i]);
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
    // The realisations differ after the first cycle (their ballast is drawn).
    let after: Vec<(i64, f64)> = (0..cycle.len())
        .filter(|&i| cycle[i] == 1 && section[i] == 0)
        .map(|i| (realisation[i], sd[i]))
        .collect();
    assert_eq!(after.len(), 2);
    assert_ne!(after[0].1, after[1].1);
    let manifest = manifest(&out);
    assert!(
        manifest["scenario"]
            .as_str()
            .unwrap()
            .contains("initial_profile_sha256"),
        "{manifest}"
    );
    // A changed file against the recorded hash; a missing file names the key.
    let recorded = manifest["scenario"].as_str().unwrap().to_string();
    std::fs::write(
        dir.path().join("measured.csv"),
        csv.replace("0.0,", "0.0,0"),
    )
    .unwrap();
    std::fs::write(&path, &recorded).unwrap();
    let (success, _, stderr) = common::captured(&["scenario", "check", path.to_str().unwrap()]);
    assert!(
        !success && stderr.contains("initial_profile_sha256"),
        "{stderr}"
    );
    std::fs::write(&path, scenario.replace("measured.csv", "nowhere.csv")).unwrap();
    let (success, _, stderr) = common::captured(&["scenario", "check", path.to_str().unwrap()]);
    assert!(
        !success && stderr.contains("route.initial_profile") && stderr.contains("nowhere.csv"),
        "{stderr}"
    );
}
