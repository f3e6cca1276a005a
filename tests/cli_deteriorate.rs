//! `trackdet deteriorate` end to end: output contract, the behaviour at a dipped weld, and one
//! curve over the profile (`--curve-radius-m`, `--cant-mm`, `--transition-m`).

use trackdet::output::{Column, read_table};

use crate::common;
use common::trackdet;

#[test]
fn a_dipped_weld_deteriorates_with_and_without_feedback() {
    let dir = tempfile::tempdir().unwrap();
    let mut sd_final = Vec::new();
    for feedback in [true, false] {
        let out = dir.path().join(if feedback { "fb" } else { "once" });
        let mut args = vec![
            "deteriorate",
            "--psd",
            "none",
            "--length-m",
            "55",
            "--defect",
            "dipped-weld:angle_mrad=10,length_m=4.5,at_m=27.5",
            "--track",
            "hunt-standard",
            "--traffic",
            "hunt-freight-25t@96.56:200000",
            "--cycles",
            "5",
            "--section-m",
            "55",
            "--out",
            out.to_str().unwrap(),
        ];
        let spectrum = out.join("spectrum.csv");
        let spectrum_s = spectrum.to_str().unwrap().to_string();
        if !feedback {
            args.push("--no-feedback");
        } else {
            args.extend([
                "--traffic",
                "passenger-coach-8.5t@200:100000",
                "--spectrum-out",
                &spectrum_s,
                "--alert-mm",
                "5",
            ]);
        }
        let result = trackdet(&args);
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        let cycles = read_table(&out.join("cycles.parquet")).unwrap();
        for column in [
            "cycle",
            "axles",
            "mgt",
            "section",
            "sd_d1_mm",
            "sd_d2_mm",
            "mean_settlement_mm",
            "max_settlement_mm",
            "peak_wheel_force_kn",
            "peak_ballast_force_kn",
            "tamped",
        ] {
            assert!(cycles.get(column).is_some(), "{column}");
        }
        let sd = cycles.f64s("sd_d1_mm").unwrap();
        assert_eq!(sd.len(), 6);
        assert!(sd.windows(2).all(|w| w[1] > w[0]), "{sd:?}");
        // 200 000 four-axle wagons of 100 t: 20 MGT; with feedback also 100 000 coaches of
        // 4 x 8.5 t: 3.4 MGT more.
        let mgt = cycles.f64s("mgt").unwrap();
        let expected = if feedback { 23.4 } else { 20.0 };
        assert!((mgt[5] - expected).abs() < 0.01, "{mgt:?}");
        let wheel = cycles.f64s("peak_wheel_force_kn").unwrap();
        assert!(
            wheel[0] > 122.6,
            "the weld raises the wheel force above static: {wheel:?}"
        );
        let profiles = read_table(&out.join("profiles.parquet")).unwrap();
        assert_eq!(
            profiles.names(),
            ["cycle", "x_m", "vertical_mm", "settlement_mm"]
        );
        match profiles.get("cycle") {
            Some(Column::I64(c)) => assert_eq!((c[0], c[c.len() - 1]), (0, 5)),
            other => panic!("{other:?}"),
        }
        let forces = read_table(&out.join("forces.parquet")).unwrap();
        let types = if feedback { 2 } else { 1 };
        assert_eq!(forces.rows(), 6 * types);
        let by_type = forces.f64s("peak_wheel_force_kn").unwrap();
        for (row, overall) in wheel.iter().enumerate() {
            let largest = by_type[row * types..(row + 1) * types]
                .iter()
                .fold(0.0, |m: f64, v| m.max(*v));
            assert!((largest - overall).abs() < 1e-9, "{largest} vs {overall}");
        }
        assert_eq!(cycles.get("alert_exceedances").is_some(), feedback);
        if feedback {
            // The 11.25 mm weld dip exceeds a 5 mm alert limit on D1 from the start.
            match cycles.get("alert_exceedances") {
                Some(Column::I64(counts)) => assert!(counts.iter().all(|&c| c >= 1), "{counts:?}"),
                other => panic!("{other:?}"),
            }
            let text = std::fs::read_to_string(&spectrum).unwrap();
            assert!(text.starts_with("cycle,wavelength_m,cycles_per_m,density_m2_per_cycle_per_m"));
            assert!(
                text.lines().any(|l| l.starts_with("5,"))
                    && text.lines().any(|l| l.starts_with("0,"))
            );
        }
        sd_final.push(sd[5]);
    }
    assert_ne!(sd_final[0], sd_final[1]);
}

#[test]
fn bad_law_or_traffic_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, needle) in [
        (vec!["--traffic", "hunt-freight-25t@-5:100"], "speed"),
        (vec!["--traffic", "nosuch@96:100"], "nosuch"),
        (
            vec!["--traffic", "hunt-freight-25t@96:100", "--law", "sato"],
            "sato",
        ),
        (
            vec!["--traffic", "hunt-freight-25t@96:100", "--law", "magic"],
            "magic",
        ),
    ] {
        let mut all = vec![
            "deteriorate",
            "--psd",
            "none",
            "--length-m",
            "40",
            "--track",
            "hunt-standard",
            "--out",
            out,
        ];
        all.extend(args);
        let result = trackdet(&all);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(needle) && !stderr.contains("panicked"),
            "{stderr}"
        );
    }
}

/// `deteriorate` on a flat 100 m profile run by wagon A at 64 km/h with the alignment
/// channel, plus `extra` flags; returns the last cycle's rows of `column`, per section.
fn lateral_run(dir: &std::path::Path, name: &str, extra: &[&str], columns: &[&str]) -> Vec<f64> {
    let out = dir.join(name);
    let mut args = vec![
        "deteriorate",
        "--psd",
        "none",
        "--length-m",
        "100",
        "--track",
        "hunt-standard",
        "--traffic",
        "hunt-wagon-a@64:40000",
        "--cycles",
        "1",
        "--section-m",
        "50",
        "--lateral",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    common::ok(&args);
    let cycles = read_table(&out.join("cycles.parquet")).unwrap();
    let cycle = cycles.i64s("cycle").unwrap();
    columns
        .iter()
        .map(|column| {
            let values = cycles.f64s(column).unwrap();
            let last: Vec<f64> = (0..cycles.rows())
                .filter(|&r| cycle[r] == 1)
                .map(|r| values[r])
                .collect();
            last.iter().sum::<f64>() / last.len() as f64
        })
        .collect()
}

#[test]
fn deteriorate_on_a_curve_loads_the_track_outward_and_the_outer_rail() {
    let dir = tempfile::tempdir().unwrap();
    let columns = [
        "peak_lateral_force_kn",
        "mean_lateral_shift_mm",
        "mean_settlement_mm",
    ];
    let straight = lateral_run(dir.path(), "straight", &[], &columns);
    let curve = ["--curve-radius-m", "-400", "--cant-mm", "20"];
    let curved = lateral_run(dir.path(), "curved", &curve, &columns);
    // 64 km/h on R 400 m with 20 mm of cant: 0.66 m/s² uncompensated, about 23 kN on the
    // wagon's two wheelsets; the flat straight has no lateral force and no shift.
    assert!(
        straight[0] < 0.5 && straight[1] < 1e-9,
        "straight {straight:?}"
    );
    assert!(curved[0] > 8.0 && curved[1] > 1e-3, "curved {curved:?}");
    // The vertical side settles the outer rail, which carries the load transfer.
    assert!(
        curved[2] > 1.03 * straight[2],
        "curved {curved:?}, straight {straight:?}"
    );
}

#[test]
fn deteriorate_refuses_bad_curves_by_flag_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, needles) in [
        (
            vec!["--lateral", "--curve-radius-m", "100"],
            ["--curve-radius-m", "150 m"],
        ),
        (
            vec!["--lateral", "--curve-radius-m", "400", "--cant-mm", "250"],
            ["--cant-mm", "200"],
        ),
        (
            vec![
                "--lateral",
                "--curve-radius-m",
                "400",
                "--transition-m",
                "500",
            ],
            ["--transition-m", "fit in the curve"],
        ),
        // A curve acts through the lateral channel.
        (
            vec!["--curve-radius-m", "400"],
            ["--lateral", "curve-radius-m"],
        ),
    ] {
        let mut all = vec![
            "deteriorate",
            "--psd",
            "none",
            "--length-m",
            "100",
            "--track",
            "hunt-standard",
            "--traffic",
            "hunt-wagon-a@64:100",
            "--out",
            out,
        ];
        all.extend(args);
        let result = trackdet(&all);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{stderr}");
        assert!(
            needles.iter().all(|n| stderr.contains(n)) && !stderr.contains("panicked"),
            "{needles:?}: {stderr}"
        );
    }
}
