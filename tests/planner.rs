//! `trackdet compare`, `export` and `plot` end to end on a small run: the comparison's ratios
//! and noise marks, the workbook read back with Python's openpyxl and checked against the
//! Parquet, and the charts decoded as images of the stated size.

use std::path::{Path, PathBuf};
use std::process::Command;

use trackdet::output::{Table, read_table};

use crate::common;
use common::{ok, trackdet};

fn fails(args: &[&str]) -> String {
    let out = trackdet(args);
    assert_eq!(out.status.code(), Some(2), "{args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The default scenario cut to 300 m, 4 realisations, three 2-year cycles, plus a third policy
/// carrying twice the traffic of `today`.
fn small_run(dir: &Path) -> PathBuf {
    let base = ok(&["scenario", "show"])
        .replace("realisations = 8", "realisations = 4")
        .replace("length_m = 1000", "length_m = 300")
        .replace("section_m = 200", "section_m = 100")
        .replace("horizon_years = 10", "horizon_years = 6");
    let doubled = r#"
[[policy]]
name = "double-traffic"
traffic = [
  { vehicle = "hunt-freight-25t", speed_kmh = 96, mgt_per_year = 12.0 },
  { vehicle = "passenger-coach-8.5t", speed_kmh = 200, mgt_per_year = 12.0 },
]
[policy.maintenance]
trigger = { kind = "section-sd", limit_mm = 1.5 }
recovery = { model = "soleimanmeigouni" }
memory_fraction = 0.4
"#;
    let scenario = dir.join("small.toml");
    std::fs::write(&scenario, base + doubled).unwrap();
    let out = dir.join("run");
    ok(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    out
}

fn f64s<'a>(table: &'a Table, name: &str) -> &'a [f64] {
    table
        .f64s(name)
        .unwrap_or_else(|| panic!("column {name} missing"))
}

fn bools<'a>(table: &'a Table, name: &str) -> &'a [bool] {
    match table.get(name) {
        Some(trackdet::output::Column::Bool(v)) => v,
        _ => panic!("column {name} missing or not boolean"),
    }
}

/// Runs a Python check; skipped without python3 or `module` unless CI=true.
fn python(script: &str, args: &[&str], module: &str) {
    let guard = format!(
        "import os, sys\ntry:\n    import {module}\nexcept ImportError:\n    if os.environ.get('CI') == 'true':\n        sys.exit('{module} is missing under CI: .ci/run installs it')\n    print('skipped: {module} not installed'); sys.exit(0)\n"
    );
    match Command::new("python3")
        .arg("-c")
        .arg(guard + script)
        .args(args)
        .output()
    {
        Ok(out) => assert!(
            out.status.success(),
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(_) if std::env::var("CI").as_deref() != Ok("true") => {
            eprintln!("skipped: python3 not found")
        }
        Err(e) => panic!("python3 under CI: {e}"),
    }
}

#[test]
fn compare_gives_ratios_noise_marks_and_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path());
    let r = run.to_str().unwrap();
    let text = ok(&["compare", r]);
    assert!(
        text.contains("baseline 'today'") && text.contains("~"),
        "{text}"
    );
    let table = read_table(&run.join("compare.parquet")).unwrap();
    assert_eq!(
        table.strs("policy").unwrap(),
        ["today", "worn-freight-bogies", "double-traffic"]
    );
    assert_eq!(bools(&table, "is_baseline"), [true, false, false]);
    let figures: Vec<String> = table
        .names()
        .iter()
        .filter(|n| n.ends_with("_ratio"))
        .map(|n| n.trim_end_matches("_ratio").to_string())
        .collect();
    assert!(figures.len() >= 15, "{figures:?}");
    let mut within = 0;
    for figure in &figures {
        let ratio = f64s(&table, &format!("{figure}_ratio"));
        assert_eq!(ratio[0], 1.0, "{figure}: the baseline's ratio");
        let (low, high) = (
            f64s(&table, &format!("{figure}_diff_low")),
            f64s(&table, &format!("{figure}_diff_high")),
        );
        let noise = bools(&table, &format!("{figure}_within_noise"));
        assert_eq!((low[0], high[0], noise[0]), (0.0, 0.0, true), "{figure}");
        for p in 0..3 {
            assert!(low[p] <= high[p], "{figure}");
            assert_eq!(noise[p], low[p] <= 0.0 && high[p] >= 0.0, "{figure}");
            within += usize::from(p > 0 && noise[p]);
        }
    }
    assert!(within > 0, "no difference within noise");
    // The NPV figures are the mean over realisations of the discounted costs in costs.parquet.
    let costs = read_table(&run.join("costs.parquet")).unwrap();
    let policy = costs.strs("policy").unwrap();
    let discounted = f64s(&costs, "discounted_cost");
    let npv = f64s(&table, "cost_npv_mean");
    for (p, name) in ["today", "worn-freight-bogies", "double-traffic"]
        .iter()
        .enumerate()
    {
        let total: f64 = (0..costs.rows())
            .filter(|&i| policy[i] == *name)
            .map(|i| discounted[i])
            .sum();
        assert!(
            (npv[p] - total / 4.0).abs() <= 1e-9 * npv[p],
            "{name}: {} vs {}",
            npv[p],
            total / 4.0
        );
        assert!(npv[p] > 0.0);
    }
    for column in [
        "cost_npv_p10",
        "cost_npv_p50",
        "cost_npv_p90",
        "cost_npv_inspection_mean",
    ] {
        assert!(table.f64s(column).is_some(), "{column}");
    }
    assert!(
        text.contains("unit costs given: currency, discount_rate"),
        "{text}"
    );
    // Twice the traffic tamps more, and clearly more than the noise.
    let tamping = f64s(&table, "tamping_mean_per_km_year");
    assert!(tamping[2] > tamping[0] && tamping[0] > 0.0, "{tamping:?}");
    assert!(f64s(&table, "tamping_mean_per_km_year_ratio")[2] > 1.0);
    assert!(!bools(&table, "tamping_mean_per_km_year_within_noise")[2]);
    // The rate is the events file's tamping count per km-year: 4 realisations, 0.3 km, 6 years.
    let events = read_table(&run.join("events.parquet")).unwrap();
    let (policy, kind) = (events.strs("policy").unwrap(), events.strs("kind").unwrap());
    for (i, name) in ["today", "worn-freight-bogies", "double-traffic"]
        .iter()
        .enumerate()
    {
        let count = (0..events.rows())
            .filter(|&e| policy[e] == *name && kind[e] == "tamping")
            .count();
        let expected = count as f64 / (4.0 * 0.3 * 6.0);
        assert!(
            (tamping[i] - expected).abs() < 1e-12,
            "{name}: {} vs {expected}",
            tamping[i]
        );
    }
    let shares: f64 = ["band_below_alert_share", "band_above_alert_share"]
        .iter()
        .map(|c| f64s(&table, c)[1])
        .sum();
    assert!((shares - 1.0).abs() < 1e-12);
    // Deterministic (fixed bootstrap stream), and the CSV form of the same table.
    let again = dir.path().join("again.parquet");
    ok(&["compare", r, "--out", again.to_str().unwrap()]);
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(run.join("compare.parquet")).unwrap()
    );
    let csv = dir.path().join("compare.csv");
    ok(&[
        "compare",
        r,
        "--out",
        csv.to_str().unwrap(),
        "--baseline",
        "double-traffic",
    ]);
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(header.starts_with("policy,is_baseline,realisations,tamping_mean_per_km_year,"));
    // A user band table with the UK-style names.
    let bands = dir.path().join("uk.toml");
    let template = fails(&["compare", r, "--bands", "uk-style"]);
    assert!(template.contains("not in trackdet's sources") && template.contains("very-poor"));
    let file: String = template[template.find("name = \"uk-style\"").unwrap()..]
        .replacen("upper_mm = 0.0", "upper_mm = 0.9", 1)
        .replacen("upper_mm = 0.0", "upper_mm = 1.2", 1)
        .replacen("upper_mm = 0.0", "upper_mm = 1.4", 1);
    std::fs::write(&bands, &file).unwrap();
    let uk = dir.path().join("uk.parquet");
    let b = bands.to_str().unwrap();
    ok(&["compare", r, "--bands", b, "--out", uk.to_str().unwrap()]);
    let uk = read_table(&uk).unwrap();
    let total: f64 = ["good", "satisfactory", "poor", "very_poor"]
        .iter()
        .map(|n| f64s(&uk, &format!("band_{n}_share"))[0])
        .sum();
    assert!((total - 1.0).abs() < 1e-12, "{total}");
    // Bad input names what is wrong.
    std::fs::write(&bands, file.replacen("upper_mm = 1.2", "upper_mm = 0.5", 1)).unwrap();
    let message = fails(&["compare", r, "--bands", b]);
    assert!(
        message.contains("uk.toml") && message.contains("band[1].upper_mm = 0.5"),
        "{message}"
    );
    let message = fails(&["compare", r, "--baseline", "nope"]);
    assert!(
        message.contains("known: today, worn-freight-bogies, double-traffic"),
        "{message}"
    );
    let message = fails(&["compare", dir.path().join("none").to_str().unwrap()]);
    assert!(message.contains("no such directory"), "{message}");
    let message = fails(&["compare", r, "--speed-kmh", "350"]);
    assert!(message.contains("300 km/h"), "{message}");
    let broken = dir.path().join("broken");
    std::fs::create_dir(&broken).unwrap();
    for file in ["manifest.json", "cycles.parquet", "summary.parquet"] {
        std::fs::copy(run.join(file), broken.join(file)).unwrap();
    }
    let message = fails(&["compare", broken.to_str().unwrap()]);
    assert!(message.contains("events.parquet: not found"), "{message}");
}

#[test]
fn export_workbook_matches_the_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path());
    let r = run.to_str().unwrap();
    let xlsx = dir.path().join("planner.xlsx");
    let csv = dir.path().join("csv");
    let message = fails(&["export", r]);
    assert!(
        message.contains("--xlsx") && message.contains("--csv"),
        "{message}"
    );
    ok(&["compare", r]);
    ok(&[
        "export",
        r,
        "--xlsx",
        xlsx.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let sheets = [
        "policy_summary",
        "tamping_per_year",
        "sd_trajectories",
        "route_sd",
        "ballast_along_route",
        "costs",
        "events",
        "about",
    ];
    for sheet in sheets {
        assert!(csv.join(format!("{sheet}.csv")).exists(), "{sheet}.csv");
    }
    // Expected headers and cells, taken from the Parquet files (not from the workbook code).
    let compare = read_table(&run.join("compare.parquet")).unwrap();
    let events = read_table(&run.join("events.parquet")).unwrap();
    let summary = read_table(&run.join("summary.parquet")).unwrap();
    let find = |policy: &str, section: i64, cycle: i64| {
        (0..summary.rows())
            .find(|&i| {
                summary.strs("policy").unwrap()[i] == policy
                    && summary.i64s("section").unwrap()[i] == section
                    && summary.i64s("cycle").unwrap()[i] == cycle
                    && summary.strs("metric").unwrap()[i] == "sd_d1_mm"
            })
            .unwrap()
    };
    let sd_p50 = f64s(&summary, "p50")[find("today", 1, 2)];
    let sd_mean = f64s(&summary, "mean")[find("double-traffic", 2, 3)];
    assert!(events.rows() > 0);
    let expected = serde_json::json!({
        "sheets": sheets,
        "headers": {
            "policy_summary": compare.names(),
            "events": events.names(),
        },
        "header_starts": {
            "sd_trajectories": ["policy", "section", "start_m", "end_m", "cycle", "years", "mgt",
                                "sd_d1_mean_mm", "sd_d1_p10_mm", "sd_d1_p50_mm", "sd_d1_p90_mm"],
            "tamping_per_year": ["policy", "cycle", "years", "tamping_mean_per_km_year"],
        },
        "cells": [
            ["policy_summary", 2, "tamping_mean_per_km_year", f64s(&compare, "tamping_mean_per_km_year")[0]],
            ["policy_summary", 4, "sd_d1_horizon_mean_mm", f64s(&compare, "sd_d1_horizon_mean_mm")[2]],
            ["events", 2, "sd_before_mm", f64s(&events, "sd_before_mm")[0]],
            ["events", events.rows() + 1, "sd_after_mm", f64s(&events, "sd_after_mm")[events.rows() - 1]],
            ["sd_trajectories", ["today", 1, 2], "sd_d1_p50_mm", sd_p50],
            ["sd_trajectories", ["double-traffic", 2, 3], "sd_d1_mean_mm", sd_mean],
        ],
        "texts": [["policy_summary", 3, "policy", "worn-freight-bogies"]],
    });
    let spec = dir.path().join("expected.json");
    std::fs::write(&spec, expected.to_string()).unwrap();
    let script = r#"
import json
wb = openpyxl.load_workbook(sys.argv[1])
e = json.load(open(sys.argv[2]))
assert wb.sheetnames == e["sheets"], wb.sheetnames
def header(ws):
    return [c.value for c in ws[1]]
for name, cols in e["headers"].items():
    assert header(wb[name]) == cols, (name, header(wb[name]), cols)
for name, cols in e["header_starts"].items():
    assert header(wb[name])[:len(cols)] == cols, (name, header(wb[name]))
def cell(sheet, row, col):
    ws = wb[sheet]
    h = header(ws)
    if isinstance(row, list):
        policy, section, cycle = row
        rows = [r for r in range(2, ws.max_row + 1)
                if ws.cell(r, 1).value == policy and ws.cell(r, h.index("section") + 1).value == section
                and ws.cell(r, h.index("cycle") + 1).value == cycle]
        assert len(rows) == 1, (sheet, row, rows)
        row = rows[0]
    return ws.cell(row, h.index(col) + 1)
for sheet, row, col, value in e["cells"]:
    got = cell(sheet, row, col).value
    assert abs(got - value) <= 1e-12 * max(1.0, abs(value)), (sheet, row, col, got, value)
for sheet, row, col, value in e["texts"]:
    assert cell(sheet, row, col).value == value
for ws in wb.worksheets:
    assert ws.freeze_panes == "A2", (ws.title, ws.freeze_panes)
    assert all(c.font.b for c in ws[1]), ws.title
    for row in ws.iter_rows():
        for c in row:
            assert c.data_type != "f", (ws.title, c.coordinate)
assert cell("policy_summary", 2, "band_below_alert_share").number_format == "0.0%"
assert cell("policy_summary", 2, "sd_d1_horizon_mean_mm").number_format == "0.0000"
assert wb["policy_summary"].max_row == 4
print("workbook ok")
"#;
    python(
        script,
        &[xlsx.to_str().unwrap(), spec.to_str().unwrap()],
        "openpyxl",
    );
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let word = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (word(16), word(20))
}

#[test]
fn plots_are_images_of_the_stated_size() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path());
    let out = dir.path().join("plots");
    let text = ok(&[
        "plot",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--width",
        "800",
        "--height",
        "500",
        "--x",
        "mgt",
    ]);
    assert!(text.contains("5 charts"), "{text}");
    let mut svgs = Vec::new();
    for name in [
        "sd_d1_fan",
        "tamping_per_year",
        "peak_ballast_force",
        "spectrum",
        "cost_npv",
    ] {
        let bytes = std::fs::read(out.join(format!("{name}.png"))).unwrap();
        assert_eq!(png_size(&bytes), (800, 500), "{name}");
        let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes))
            .read_info()
            .unwrap();
        let mut pixels = vec![0; reader.output_buffer_size()];
        reader.next_frame(&mut pixels).unwrap();
        let colours: std::collections::BTreeSet<&[u8]> = pixels.chunks(3).collect();
        assert!(colours.len() > 50, "{name}: {} colours", colours.len());
        let svg = out.join(format!("{name}.svg"));
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.contains("<svg") && text.contains("width=\"800\""),
            "{name}"
        );
        svgs.push(svg.to_str().unwrap().to_string());
    }
    let fan = std::fs::read_to_string(out.join("sd_d1_fan.svg")).unwrap();
    assert!(fan.contains("traffic (MGT)") && fan.contains("intervention limit 1.5 mm"));
    let script = r#"
import xml.etree.ElementTree as ET
for path in sys.argv[1:]:
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg"), root.tag
print("svg ok")
"#;
    let args: Vec<&str> = svgs.iter().map(String::as_str).collect();
    python(script, &args, "xml.etree.ElementTree");
    let message = fails(&[
        "plot",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--width",
        "50",
    ]);
    assert!(message.contains("200 to 4000"), "{message}");
}
