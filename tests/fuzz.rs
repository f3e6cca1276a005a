//! Deterministic fuzz loops over the input parsers (scenario TOML, defect strings, profile
//! files, band and traffic strings), driven by the project's seeded RNG streams: whatever the
//! input, a parser returns a value that passes its own validation or an input error with a
//! message; it never panics, hangs or allocates without bound.

use rand::{Rng, RngExt};

use trackdet::Error;
use trackdet::profile::DefectSpec;
use trackdet::psd::Band;
use trackdet::rng::stream;
use trackdet::scenario::Scenario;

use crate::common;

/// Numbers a careless or hostile user types.
const NUMBERS: [&str; 24] = [
    "0",
    "-0",
    "1",
    "-1",
    "0.1",
    "18.3",
    "1e-300",
    "-1e-300",
    "1e300",
    "-1e300",
    "1e17",
    "1e12",
    "nan",
    "inf",
    "-inf",
    "1e-9",
    "999999999999",
    "2",
    "70",
    "0.05",
    "50",
    "1000",
    "0x10",
    "",
];

fn pick<'a, R: Rng + ?Sized>(rng: &mut R, items: &[&'a str]) -> &'a str {
    items[rng.random_range(0..items.len())]
}

/// An input error with a message (not a numerics error, not an empty message).
fn is_input_error(error: &Error) -> bool {
    matches!(error, Error::Input(message) if !message.trim().is_empty())
}

#[test]
fn band_strings_parse_or_are_refused() {
    let mut rng = stream(12, &["fuzz".into(), "band".into()]);
    for _ in 0..5000 {
        let separator = pick(&mut rng, &[":", ":", "::", "-", ",", " : "]);
        let text = format!(
            "{}{separator}{}",
            pick(&mut rng, &NUMBERS),
            pick(&mut rng, &NUMBERS)
        );
        match Band::parse(&text) {
            Ok(band) => {
                let (min, max) = Band::LIMITS_M;
                assert!(
                    min <= band.shortest_m && band.shortest_m < band.longest_m,
                    "{text}"
                );
                assert!(band.longest_m <= max, "{text}");
            }
            Err(error) => assert!(is_input_error(&error), "{text}: {error:?}"),
        }
    }
}

#[test]
fn defect_strings_parse_or_are_refused_and_realise_boundedly() {
    let shapes = [
        "dipped-weld",
        "xiao-cwi",
        "xiao-swi",
        "xiao-tsi",
        "cusp",
        "periodic-welds",
        "periodic-joints",
        "lateral-kink",
        "bogus",
    ];
    let keys = [
        "at_m",
        "angle_mrad",
        "length_m",
        "depth_mm",
        "wavelength_m",
        "every_m",
        "first_m",
        "angle_mrad_mean",
        "angle_mrad_sd",
        "jitter_m",
        "return_m",
        "long_depth_mm",
        "colour",
    ];
    let mut rng = stream(12, &["fuzz".into(), "defects".into()]);
    let mut parsed = 0;
    let valid = [
        "dipped-weld:angle_mrad=5,length_m=4.5,at_m=50",
        "periodic-welds:every_m=18.3,angle_mrad_mean=3,angle_mrad_sd=1",
        "periodic-joints:every_m=12,angle_mrad_mean=4,jitter_m=1",
        "cusp:depth_mm=2,length_m=1,at_m=30",
        "xiao-swi:wavelength_m=1,depth_mm=1,at_m=20",
        "lateral-kink:angle_mrad=3,at_m=20,return_m=10",
    ];
    for round in 0..20_000 {
        if round % 2 == 0 {
            // A valid spec with one value replaced.
            let template = pick(&mut rng, &valid);
            let (shape, pairs) = template.split_once(':').unwrap();
            let mut pairs: Vec<String> = pairs.split(',').map(String::from).collect();
            let i = rng.random_range(0..pairs.len());
            let key = pairs[i].split_once('=').unwrap().0.to_string();
            if rng.random_range(0..3) > 0 {
                pairs[i] = format!("{key}={}", pick(&mut rng, &NUMBERS));
            }
            let text = format!("{shape}:{}", pairs.join(","));
            match DefectSpec::parse(&text) {
                Ok(spec) => {
                    parsed += 1;
                    let defects = spec.realise(1e4, &mut rng);
                    assert!(defects.len() as f64 <= 1e4 + 1.0, "{text}");
                }
                Err(error) => assert!(is_input_error(&error), "{text}: {error:?}"),
            }
            continue;
        }
        let mut text = pick(&mut rng, &shapes).to_string();
        text.push(':');
        let pairs = rng.random_range(0..6);
        for k in 0..pairs {
            if k > 0 {
                text.push(
                    pick(&mut rng, &[",", ",", ";", ",,"])
                        .chars()
                        .next()
                        .unwrap(),
                );
            }
            text.push_str(pick(&mut rng, &keys));
            text.push_str(pick(&mut rng, &["=", "=", "==", ""]));
            text.push_str(pick(&mut rng, &NUMBERS));
        }
        match DefectSpec::parse(&text) {
            Ok(spec) => {
                parsed += 1;
                // Realising over the longest route stays bounded (at most one defect a metre).
                let length = 1e4;
                let defects = spec.realise(length, &mut rng);
                assert!(defects.len() as f64 <= length + 1.0, "{text}");
                let _ = spec.first_on_track(length);
            }
            Err(error) => assert!(is_input_error(&error), "{text}: {error:?}"),
        }
    }
    assert!(
        parsed > 100,
        "the generator should hit valid specs too ({parsed})"
    );
}

#[test]
fn mutated_scenarios_parse_or_are_refused() {
    let base = Scenario::example("default").unwrap().1;
    let lines: Vec<&str> = base.lines().collect();
    let mut rng = stream(12, &["fuzz".into(), "scenario".into()]);
    let mut accepted = 0;
    for _ in 0..3000 {
        let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..edited.len());
            match rng.random_range(0..4) {
                // Replace the value of a `key = value` line by a hostile number.
                0 | 1 => {
                    if let Some((key, _)) = edited[i].split_once('=') {
                        edited[i] = format!("{key}= {}", pick(&mut rng, &NUMBERS));
                    }
                }
                // Drop a line.
                2 => {
                    edited.remove(i);
                }
                // Duplicate a line.
                _ => {
                    let line = edited[i].clone();
                    edited.insert(i, line);
                }
            }
        }
        let text = edited.join("\n");
        match Scenario::from_toml(&text, "fuzz.toml") {
            Ok(scenario) => {
                accepted += 1;
                // What parses is valid and round-trips through its own TOML.
                scenario.validate("fuzz.toml").unwrap();
                let again = Scenario::from_toml(&scenario.to_toml(), "again.toml").unwrap();
                assert_eq!(again.hash(), scenario.hash());
            }
            Err(error) => {
                assert!(is_input_error(&error), "{error:?}");
                assert!(error.to_string().starts_with("fuzz.toml"), "{error}");
            }
        }
    }
    assert!(
        accepted > 10,
        "some mutations keep the scenario valid ({accepted})"
    );
}

#[test]
fn random_profile_files_are_read_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = stream(12, &["fuzz".into(), "profiles".into()]);
    let headers = [
        "x_m,vertical_mm",
        "x_m,vertical_mm,lateral_mm",
        "vertical_mm,x_m",
        "x_m",
        "x,y",
        "",
    ];
    for case in 0..300 {
        let mut text = pick(&mut rng, &headers).to_string();
        text.push('\n');
        let rows = rng.random_range(0..60);
        let regular = rng.random_range(0..3) > 0;
        for i in 0..rows {
            let x = if regular {
                format!("{}", i as f64 * 0.1)
            } else {
                pick(&mut rng, &NUMBERS).to_string()
            };
            let value = if rng.random_range(0..4) == 0 {
                pick(&mut rng, &NUMBERS).to_string()
            } else {
                format!("{}", rng.random_range(-10.0..10.0))
            };
            let lateral = pick(&mut rng, &["", ",1.0", ",nan", ",1e300"]);
            text.push_str(&format!("{x},{value}{lateral}\n"));
        }
        let path = dir.path().join(format!("case-{case}.csv"));
        std::fs::write(&path, &text).unwrap();
        match trackdet::output::read_profile(&path, None) {
            Ok(profile) => {
                assert!(profile.vertical_m.iter().all(|v| v.is_finite()), "{text}");
                assert!(profile.dx_m > 0.0, "{text}");
            }
            Err(error) => assert!(
                !error.to_string().trim().is_empty() && !matches!(error, Error::Numerics(_)),
                "{text}: {error:?}"
            ),
        }
    }
}

#[test]
fn traffic_strings_are_parsed_or_refused_by_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let mut rng = stream(12, &["fuzz".into(), "traffic".into()]);
    for _ in 0..25 {
        let text = format!(
            "{}{}{}{}{}",
            pick(&mut rng, &["hunt-freight-25t", "nobody", ""]),
            pick(&mut rng, &["@", "@", "@@", ":"]),
            pick(&mut rng, &NUMBERS),
            pick(&mut rng, &[":", ":", "::", "@"]),
            pick(&mut rng, &NUMBERS),
        );
        let output = common::trackdet(&[
            "deteriorate",
            "--psd",
            "none",
            "--length-m",
            "100",
            "--track",
            "hunt-standard",
            "--cycles",
            "1",
            "--traffic",
            &text,
            "--out",
            out.to_str().unwrap(),
        ]);
        let code = output.status.code();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            code == Some(0) || code == Some(2),
            "{text}: {code:?} {stderr}"
        );
        if code == Some(2) {
            assert!(stderr.contains("error:"), "{text}: {stderr}");
        }
    }
}
