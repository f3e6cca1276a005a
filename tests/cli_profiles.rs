//! The track-geometry commands end to end, through the binary: file contracts (column names),
//! defect closed forms as seen in the files, and bad input giving exit code 2 with a message.

use std::path::Path;

use crate::common;
use common::{ok, trackdet};

fn fails_with(args: &[&str], needle: &str) {
    let out = trackdet(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(stderr.contains(needle), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn smooth_track_carries_exactly_the_defect() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("weld.csv");
    let out_s = out.to_str().unwrap();
    ok(&[
        "profile",
        "--psd",
        "none",
        "--length-m",
        "100",
        "--dx-m",
        "0.1",
        "--band-m",
        "1:70",
        "--defect",
        "dipped-weld:angle_mrad=10,length_m=4.5,at_m=50",
        "--out",
        out_s,
    ]);
    let (header, rows) = read_csv(&out);
    assert_eq!(header, ["x_m", "vertical_mm", "lateral_mm"]);
    assert_eq!(rows.len(), 1001);
    // Depth alpha l / 4 = 11.25 mm at the weld, zero beyond the 4.5 m approaches.
    let at_weld = rows.iter().find(|r| (r[0] - 50.0).abs() < 1e-9).unwrap();
    assert!((at_weld[1] + 11.25).abs() < 1e-9);
    let min = rows.iter().map(|r| r[1]).fold(f64::INFINITY, f64::min);
    assert!((min + 11.25).abs() < 1e-9);
    assert!(
        rows.iter()
            .filter(|r| (r[0] - 50.0).abs() > 4.5)
            .all(|r| r[1] == 0.0)
    );
}

#[test]
fn generate_analyse_fit_and_reuse_the_fitted_psd() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let stdout = ok(&[
        "profile",
        "--psd",
        "fra-4-vertical",
        "--lateral-psd",
        "german-low-alignment",
        "--length-m",
        "20000",
        "--band-m",
        "0.5:150",
        "--seed",
        "7",
        "--out",
        &path("p.parquet"),
    ]);
    assert!(stdout.contains("200001 samples"), "{stdout}");
    ok(&[
        "analyse",
        &path("p.parquet"),
        "--alert-mm",
        "4",
        "--out",
        &path("a.csv"),
        "--psd-out",
        &path("w.csv"),
    ]);
    let (header, rows) = read_csv(Path::new(&path("a.csv")));
    for column in [
        "section",
        "start_m",
        "end_m",
        "sd_d1_mm",
        "sd_d2_mm",
        "max_abs_d1_mm",
        "alert_exceedances",
        "lateral_sd_d1_mm",
    ] {
        assert!(header.iter().any(|h| h == column), "{column} in {header:?}");
    }
    assert_eq!(rows.len(), 100);
    let (header, _) = read_csv(Path::new(&path("w.csv")));
    assert_eq!(
        header,
        [
            "wavelength_m",
            "cycles_per_m",
            "density_m2_per_cycle_per_m",
            "lateral_density_m2_per_cycle_per_m"
        ]
    );
    let fitted = ok(&[
        "fit",
        &path("p.parquet"),
        "--model",
        "fra",
        "--out",
        &path("fit.toml"),
    ]);
    assert!(
        fitted.contains("family = \"fra\"") && fitted.contains("standard_errors"),
        "{fitted}"
    );
    ok(&[
        "profile",
        "--psd",
        &path("fit.toml"),
        "--length-m",
        "500",
        "--band-m",
        "1:70",
        "--out",
        &path("again.csv"),
    ]);
    let lateral = ok(&[
        "fit",
        &path("p.parquet"),
        "--model",
        "german",
        "--channel",
        "lateral",
    ]);
    assert!(lateral.contains("family = \"german\""));
}

#[test]
fn psd_list_and_show_report_band_rms() {
    let list = ok(&["psd", "list"]);
    for name in [
        "hunt-vertical",
        "hunt-lateral",
        "fra-6-vertical",
        "fra-4-alignment",
        "german-low-vertical",
        "german-high-alignment",
        "china-vertical",
        "sncf-good",
    ] {
        assert!(list.contains(name), "{name}");
    }
    let show = ok(&["psd", "show", "fra-4-vertical", "--band-m", "1:70"]);
    let rms: f64 = show
        .lines()
        .find(|l| l.starts_with("band RMS"))
        .and_then(|l| l.split(": ").nth(1))
        .and_then(|v| v.trim_end_matches(" mm").parse().ok())
        .unwrap();
    // FRA closed form: k A [1/W - atan(W/Wc)/Wc] between the limits (docs/irregularities.md §4).
    let (k, a, wc) = (0.25, 0.5376e-4, 0.8245f64);
    let primitive = |w: f64| -1.0 / w - (w / wc).atan() / wc;
    let two_pi = 2.0 * std::f64::consts::PI;
    let variance = k * a * (primitive(two_pi) - primitive(two_pi / 70.0));
    assert!((rms - 1e3 * variance.sqrt()).abs() < 1e-3, "{rms}");
}

#[test]
fn bad_input_exits_2_with_a_message_naming_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let out_s = out.to_str().unwrap();
    fails_with(
        &[
            "profile",
            "--psd",
            "bogus",
            "--length-m",
            "10",
            "--band-m",
            "1:5",
            "--out",
            out_s,
        ],
        "bogus",
    );
    fails_with(
        &[
            "profile",
            "--psd",
            "hunt-vertical",
            "--length-m",
            "10",
            "--band-m",
            "5:5",
            "--out",
            out_s,
        ],
        "empty",
    );
    fails_with(
        &[
            "profile",
            "--psd",
            "hunt-vertical",
            "--length-m",
            "-10",
            "--band-m",
            "1:5",
            "--out",
            out_s,
        ],
        "--length-m",
    );
    fails_with(
        &[
            "profile",
            "--psd",
            "none",
            "--length-m",
            "10",
            "--band-m",
            "1:5",
            "--defect",
            "cusp:depth_mm=3",
            "--out",
            out_s,
        ],
        "cusp needs at_m",
    );
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, "x_m,vertical_mm\n0,0\n0.1,NaN\n0.2,1\n0.3,1\n0.4,2\n").unwrap();
    fails_with(
        &["analyse", nan.to_str().unwrap(), "--out", out_s],
        "vertical_mm",
    );
    let text = dir.path().join("text.csv");
    std::fs::write(&text, "x_m,vertical_mm\n0,0\n0.1,high\n").unwrap();
    fails_with(
        &["analyse", text.to_str().unwrap(), "--out", out_s],
        "'high' is not a number",
    );
    let no_column = dir.path().join("nocol.csv");
    std::fs::write(&no_column, "x,z\n0,0\n").unwrap();
    fails_with(
        &["fit", no_column.to_str().unwrap(), "--model", "fra"],
        "x_m",
    );
    fails_with(
        &["analyse", "/nonexistent/p.csv", "--out", out_s],
        "/nonexistent/p.csv",
    );
}
