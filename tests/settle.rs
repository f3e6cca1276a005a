//! `trackdet settle` end to end: the laws' closed forms through the loads route, the output
//! contract (CSV and Parquet), and bad rows named by row and column (exit 2).

use std::path::Path;

use trackdet::output::{Column, Table, read_table, write_table};

use crate::common;
use common::{captured, ok, trackdet};

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn column(path: &Path, name: &str) -> Vec<f64> {
    read_table(path)
        .unwrap()
        .f64s(name)
        .unwrap_or_else(|| panic!("{name} in {}", path.display()))
        .to_vec()
}

/// Σ_{k=1}^{count} k^(−β), term by term.
fn partial(count: u64, beta: f64) -> f64 {
    (1..=count).map(|k| (k as f64).powf(-beta)).sum()
}

/// Varandas et al. (2014) for a load histogram, order-independent: u = γ Σ_intervals
/// (f_hi^(α+1) − f_lo^(α+1)) P(H) / Σ_{n=1}^{N_0} n^(−β), f = F / F_0, H the passes above the
/// interval; defaults α = 0.6, β = 0.82, γ = 10 mm, N_0 = 10⁶, F_0 = 50 kN. `levels` (kN,
/// passes) descending.
fn varandas_mm(levels: &[(f64, u64)]) -> f64 {
    let (alpha, beta) = (0.6, 0.82);
    let mut above = 0;
    let mut total = 0.0;
    for (i, &(force, passes)) in levels.iter().enumerate() {
        above += passes;
        let lower = levels.get(i + 1).map_or(0.0, |l| l.0 / 50.0);
        total +=
            ((force / 50.0).powf(alpha + 1.0) - lower.powf(alpha + 1.0)) * partial(above, beta);
    }
    10.0 * total / partial(1_000_000, beta)
}

#[test]
fn varandas_through_the_loads_route_matches_the_histogram_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let loads = dir.path().join("loads.csv");
    // Sleeper 0.6 m: the cross-check's two traffic types plus a third level, rows interleaved
    // with those of sleeper 0.0 m (one level only).
    write(
        &loads,
        "x_m,force_kn,passes\n0.6,41.87,6000\n0.0,30,2500\n0.6,20.93,10000\n0.6,41.87,4000\n\
         0.0,30,2500\n0.6,60,500\n",
    );
    let out = dir.path().join("settlement.csv");
    let history = dir.path().join("history.parquet");
    let text = ok(&[
        "settle",
        "--loads",
        loads.to_str().unwrap(),
        "--law",
        "varandas",
        "--out",
        out.to_str().unwrap(),
        "--history",
        history.to_str().unwrap(),
    ]);
    assert!(text.contains("6 rows on 2 sleepers"), "{text}");
    assert_eq!(column(&out, "x_m"), vec![0.0, 0.6]);
    let settlement = column(&out, "settlement_mm");
    let single = varandas_mm(&[(30.0, 5000)]);
    let mixed = varandas_mm(&[(60.0, 500), (41.87, 10_000), (20.93, 10_000)]);
    assert!(
        (settlement[0] / single - 1.0).abs() < 1e-9,
        "{} vs {single}",
        settlement[0]
    );
    assert!(
        (settlement[1] / mixed - 1.0).abs() < 1e-9,
        "{} vs {mixed}",
        settlement[1]
    );
    // History: one row per input row, the settlement of its sleeper after it.
    let after = column(&history, "settlement_mm");
    assert_eq!(after.len(), 6);
    assert_eq!(column(&history, "force_kn")[2], 20.93);
    let first = varandas_mm(&[(41.87, 6000)]);
    assert!((after[0] / first - 1.0).abs() < 1e-9);
    assert!((after[1] / varandas_mm(&[(30.0, 2500)]) - 1.0).abs() < 1e-9);
    assert_eq!(after[4], settlement[0]);
    assert_eq!(after[5], settlement[1]);
}

#[test]
fn li_selig_law_file_and_parquet_loads_match_the_power_law() {
    let dir = tempfile::tempdir().unwrap();
    let law = dir.path().join("subgrade.toml");
    write(
        &law,
        "law = \"li-selig\"\nsoil = \"CL\"\nthickness_m = 2.0\nstrength_kpa = 100.0\n\
         stress_kpa_per_kn = 0.4\n",
    );
    let loads = dir.path().join("loads.parquet");
    let table = Table::new()
        .with("x_m", Column::F64(vec![1.0, 1.0, 1.0]))
        .with("force_kn", Column::F64(vec![60.0, 30.0, 45.0]))
        .with("passes", Column::I64(vec![20_000, 50_000, 10_000]));
    write_table(&loads, &table).unwrap();
    let out = dir.path().join("settlement.parquet");
    ok(&[
        "settle",
        "--loads",
        loads.to_str().unwrap(),
        "--law",
        law.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    // Li & Selig (1996), CL: ε_p = 1.1 % (σ_d/σ_s)^2.0 N^0.16, σ_d = 0.4 kPa/kN × F; strain
    // hardening row to row is the equivalent passes Σ N_i (σ_i/σ_s)^(m/b); settlement ε_p h.
    let (a, b, m) = (1.1, 0.16, 2.0);
    let equivalent: f64 = [(60.0, 20_000.0), (30.0, 50_000.0), (45.0, 10_000.0)]
        .iter()
        .map(|&(f, n): &(f64, f64)| n * (0.4 * f / 100.0).powf(m / b))
        .sum();
    let expected_mm = a / 100.0 * equivalent.powf(b) * 2.0 * 1e3;
    let settlement = column(&out, "settlement_mm");
    assert_eq!(settlement.len(), 1);
    assert!(
        (settlement[0] / expected_mm - 1.0).abs() < 1e-9,
        "{} vs {expected_mm}",
        settlement[0]
    );
}

#[test]
fn axle_load_laws_need_a_track_and_then_scale_with_the_force() {
    let dir = tempfile::tempdir().unwrap();
    let loads = dir.path().join("loads.csv");
    write(&loads, "x_m,force_kn,passes\n0,40,100000\n0.7,80,100000\n");
    let out = dir.path().join("s.csv");
    let args = [
        "settle",
        "--loads",
        loads.to_str().unwrap(),
        "--law",
        "shenton",
    ];
    let (success, _, stderr) = captured(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert!(!success && stderr.contains("--track"), "{stderr}");
    ok(&[
        &args[..],
        &["--out", out.to_str().unwrap(), "--track", "hunt-standard"],
    ]
    .concat());
    // Shenton eq. 5.1 is linear in the axle load, and the axle load in the sleeper force.
    let settlement = column(&out, "settlement_mm");
    assert!(
        (settlement[1] / settlement[0] - 2.0).abs() < 1e-12,
        "{settlement:?}"
    );
    let (success, _, stderr) = captured(&[
        "settle",
        "--loads",
        loads.to_str().unwrap(),
        "--law",
        "br-lateral",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!success && stderr.contains("lateral"), "{stderr}");
}

#[test]
fn bad_rows_are_named_by_row_and_column_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "x_m,force_kn,passes\n0,40,10\n0.7,-5,10\n",
            "row 2, column force_kn",
        ),
        ("x_m,force_kn,passes\n0,,10\n", "row 1, column force_kn"),
        (
            "x_m,force_kn,passes\n0,40,10\n0.7,40,0\n",
            "row 2, column passes",
        ),
        ("x_m,force_kn,passes\n0,40,2.5\n", "row 1, column passes"),
        (
            "x_m,force_kn,passes\n0,40,10\n0.7,40,10\n0.7001,40,10\n",
            "row 3, column x_m",
        ),
        ("x_m,force_kn\n0,40\n", "missing column passes"),
        ("x_m,force_kn,passes\n", "no load rows"),
    ];
    for (text, expected) in cases {
        let loads = dir.path().join("bad.csv");
        write(&loads, text);
        let out = dir.path().join("never.csv");
        let result = trackdet(&[
            "settle",
            "--loads",
            loads.to_str().unwrap(),
            "--law",
            "varandas",
            "--out",
            out.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{text}: {stderr}");
        assert!(stderr.contains(expected), "{text}: {stderr}");
        assert!(stderr.contains("bad.csv"), "{stderr}");
        assert!(!out.exists());
    }
    // The output never replaces the input.
    let loads = dir.path().join("loads.csv");
    write(&loads, "x_m,force_kn,passes\n0,40,10\n");
    let (success, _, stderr) = captured(&[
        "settle",
        "--loads",
        loads.to_str().unwrap(),
        "--law",
        "varandas",
        "--out",
        loads.to_str().unwrap(),
    ]);
    assert!(!success && stderr.contains("--out"), "{stderr}");
    assert!(std::fs::read_to_string(&loads).unwrap().contains("0,40,10"));
}
