//! Hostile command lines, table-driven: each row must be refused with exit 2 (never a panic,
//! exit 101, or a hang) and a message naming the flag or scenario key and the allowed range.
//! Scenario rows run through both `scenario check` and `run`: one validation serves both, and
//! its messages name the file and key path, never a CLI flag or a Rust debug structure.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary with `args`, killing it after `limit`: (exit code, stderr).
fn run_bounded(args: &[&str], limit: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_trackdet"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut stderr)
                .unwrap();
            return (status.code(), stderr);
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("{args:?} still ran after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Asserts exit 2 and that stderr holds every `needle`.
fn refused(args: &[&str], needles: &[&str]) {
    let (code, stderr) = run_bounded(args, Duration::from_secs(60));
    assert_eq!(code, Some(2), "{args:?}: exit {code:?}, stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?}: '{needle}' missing from: {stderr}"
        );
    }
}

fn default_scenario() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/default.toml"))
        .unwrap()
}

#[test]
fn hostile_flags_are_refused_with_the_flag_and_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let out = out.to_str().unwrap();
    let profile = |extra: &[&str]| -> Vec<String> {
        let mut args = vec!["profile", "--psd", "hunt-vertical", "--out", out];
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect()
    };
    let pass = |extra: &[&str]| -> Vec<String> {
        let mut args = vec![
            "pass",
            "--vehicle",
            "hunt-freight-25t",
            "--track",
            "hunt-standard",
        ];
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect()
    };
    let deteriorate = |extra: &[&str]| -> Vec<String> {
        let mut args = vec![
            "deteriorate",
            "--psd",
            "hunt-vertical",
            "--length-m",
            "200",
            "--track",
            "hunt-standard",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect()
    };
    let traffic = ["--traffic", "hunt-freight-25t@96:1000"];
    let rows: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            profile(&["--length-m", "1e300", "--band-m", "1:70"]),
            vec!["--length-m", "1 to 1000000 m"],
        ),
        (
            profile(&["--length-m", "100", "--band-m", "1:1e17"]),
            vec!["band", "0.001 to 10000 m"],
        ),
        (
            profile(&["--length-m", "100", "--band-m", "1:1e12"]),
            vec!["band", "10000 m"],
        ),
        (
            profile(&["--length-m", "100", "--band-m", "1:70", "--dx-m", "1e-12"]),
            vec!["--dx-m", "0.001 to 10 m"],
        ),
        (
            profile(&["--length-m", "100", "--band-m", "1:2:3"]),
            vec!["band", "MIN:MAX"],
        ),
        (
            profile(&[
                "--length-m",
                "100",
                "--band-m",
                "1:70",
                "--defect",
                "dipped-weld:angle_mrad=5,length_m=4.5,at_m=1e300",
            ]),
            vec!["at_m", "1000000"],
        ),
        (
            pass(&["--speed-kmh", "100", "--length-m", "50", "--dt-s", "1e-15"]),
            vec!["--dt-s", "1e-7 to 0.01 s"],
        ),
        (
            pass(&["--speed-kmh", "1e-300", "--length-m", "50"]),
            vec!["--speed-kmh", "1 to 540 km/h"],
        ),
        (
            pass(&["--speed-kmh", "nan", "--length-m", "50"]),
            vec!["--speed-kmh", "1 to 540 km/h"],
        ),
        (
            pass(&[
                "--speed-kmh",
                "100",
                "--length-m",
                "50",
                "--defect",
                "dipped-weld:angle_mrad=5,length_m=4.5,at_m=500",
            ]),
            vec!["--defect", "outside the track (0 to 50 m)"],
        ),
        (
            pass(&[
                "--speed-kmh",
                "100",
                "--length-m",
                "50",
                "--defect",
                "periodic-welds:every_m=1e-9,angle_mrad_mean=3,length_m=0.05",
            ]),
            vec!["every_m", "[1, 10000]"],
        ),
        (
            pass(&[
                "--speed-kmh",
                "100",
                "--length-m",
                "50",
                "--defect",
                "periodic-welds:every_m=18.3,angle_mrad_mean=3,first_m=-1e300",
            ]),
            vec!["first_m", "1000000"],
        ),
        (
            pass(&["--speed-kmh", "100", "--length-m", "1e300"]),
            vec!["--length-m", "1 to 1000000 m"],
        ),
        (
            ["run", "--threads", "100000", "--out", out]
                .map(String::from)
                .to_vec(),
            vec!["--threads", "0 to 1024"],
        ),
        (
            ["run", "--realisations", "0", "--out", out]
                .map(String::from)
                .to_vec(),
            vec!["--realisations", "1 to 1000000"],
        ),
        (
            ["compare", out, "--resamples", "1e12"]
                .map(String::from)
                .to_vec(),
            vec!["--resamples", "0 to 100000"],
        ),
        (
            ["plot", out, "--out", out, "--width", "100000"]
                .map(String::from)
                .to_vec(),
            vec!["--width", "200 to 4000"],
        ),
        (
            deteriorate(&["--traffic", "hunt-freight-25t@1e-300:100"]),
            vec!["--traffic", "1 to 540 km/h"],
        ),
        (
            deteriorate(&["--traffic", "hunt-freight-25t@96:1e300"]),
            vec!["--traffic", "0 to 1e10 vehicles"],
        ),
        (
            deteriorate(&[traffic[0], traffic[1], "--cycles", "1000000000"]),
            vec!["--cycles", "1 to 100000"],
        ),
        (
            deteriorate(&[traffic[0], traffic[1], "--section-m", "1e-300"]),
            vec!["--section-m", "1 to 1000000 m"],
        ),
        (
            deteriorate(&[traffic[0], traffic[1], "--ballast-cov", "1e300"]),
            vec!["--ballast-cov", "0 to 2"],
        ),
    ];
    for (args, needles) in &rows {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&args, needles);
    }
}

#[test]
fn hostile_profile_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, value: &dyn Fn(usize) -> f64| {
        let mut text = String::from("x_m,vertical_mm\n");
        for i in 0..3000 {
            text.push_str(&format!("{},{:e}\n", i as f64 * 0.1, value(i)));
        }
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let huge = write("huge.csv", &|i| 1e300 * (0.3 * i as f64).sin());
    let constant = write("constant.csv", &|_| 1.0);
    let out = dir.path().join("out.csv");
    let out = out.to_str().unwrap();
    refused(
        &["analyse", &huge, "--out", out],
        &["vertical_mm", "-10000 to 10000 mm"],
    );
    refused(
        &["fit", &constant, "--model", "fra", "--out", out],
        &["constant", "no spectrum to fit"],
    );
}

#[test]
fn scenario_check_and_run_refuse_the_same_scenarios_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let base = default_scenario();
    let rows: Vec<(String, &str, &str)> = vec![
        (
            base.replacen("speed_kmh = 96", "speed_kmh = 1e-300", 1),
            "policy[0].traffic[0].speed_kmh",
            "[1, 540]",
        ),
        (
            base.replace("cycle = { years = 2.0 }", "cycle = { years = 1e-9 }"),
            "cycle.years",
            "[0.001, 10]",
        ),
        (
            base.replace("band_m = [1.0, 70.0]", "band_m = [1.0, 70.0, 200.0]"),
            "band_m",
            "exactly two",
        ),
        (
            base.replace("band_m = [1.0, 70.0]", "band_m = [1.0, 1e17]"),
            "route.irregularity.band_m",
            "0.001 to 10000 m",
        ),
        (
            base.replace("band_m = [1.0, 70.0]", "band_m = [0.1, 70.0]"),
            "route.irregularity.band_m",
            "twice route.dx_m",
        ),
        (
            base.replace("dx_m = 0.1", "dx_m = 1e-9"),
            "route.dx_m",
            "[0.001, 1]",
        ),
        (
            base.replace("section_m = 200", "section_m = 5"),
            "route.section_m",
            "[16, 1000]",
        ),
        (
            base.replace(
                "law = \"shenton\"\nsleeper_factor = 1.1",
                "law = \"br-lateral\"\n#",
            ),
            "settlement.law",
            "lateral law",
        ),
        (
            base.replace("every_m = 18.3", "every_m = 18.3\nfirst_m = 5000"),
            "route.defects[0]",
            "outside the route (0 to route.length_m = 1000 m)",
        ),
        (
            base.replace("length_m = 1000", "length_m = 1e300"),
            "route.length_m",
            "[10, 1000000]",
        ),
        (
            base.replace("realisations = 8", "realisations = 0"),
            "realisations",
            "1 to 1000000",
        ),
    ];
    for (i, (text, key, range)) in rows.iter().enumerate() {
        let path = dir.path().join(format!("hostile-{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let file = path.to_str().unwrap();
        let out = dir.path().join(format!("out-{i}"));
        for args in [
            vec!["scenario", "check", file],
            vec!["run", file, "--out", out.to_str().unwrap(), "--quiet"],
        ] {
            refused(&args, &[&format!("hostile-{i}.toml"), key, range]);
            let (_, stderr) = run_bounded(&args, Duration::from_secs(60));
            for flag in [
                "--section-m",
                "--band-m",
                "--length-m",
                "--dx-m",
                "{",
                "Some(",
            ] {
                assert!(!stderr.contains(flag), "{args:?}: '{flag}' in: {stderr}");
            }
        }
    }
}
