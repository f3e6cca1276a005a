//! `trackdet deteriorate` end to end: output contract and the behaviour at a dipped weld.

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
