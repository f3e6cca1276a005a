//! Integration tests of the vertical dynamics against closed forms and limit cases, and of the
//! `pass` / `modes` command line.

use std::f64::consts::PI;
use std::path::Path;

use trackdet::profile::{DefectSpec, Geometry};
use trackdet::solver::{Options, PassResult, Solver, SolverKind};
use trackdet::track::Track;
use trackdet::vehicle::Vehicle;

use crate::common;
use common::captured as trackdet;

fn solver(kind: SolverKind, track: &str, options: Options) -> Solver {
    Solver::new(kind, Track::load(track).unwrap(), options)
}

fn weld(length_m: f64, at_m: f64, angle_mrad: f64) -> Geometry {
    let spec = DefectSpec::parse(&format!(
        "dipped-weld:angle_mrad={angle_mrad},length_m=4.5,at_m={at_m}"
    ))
    .unwrap();
    let mut rng = trackdet::rng::stream(0, &[]);
    Geometry::flat(length_m, 0.1, &spec.realise(length_m, &mut rng))
}

fn relative_spread(result: &PassResult) -> f64 {
    let s = &result.summary;
    s.peak_wheel_force_n
        .iter()
        .chain(&s.min_wheel_force_n)
        .zip(s.static_wheel_force_n.iter().chain(&s.static_wheel_force_n))
        .map(|(p, w)| (p / w - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn lumped_flat_track_gives_the_static_wheel_load_for_every_vehicle() {
    let flat = Geometry::flat(60.0, 0.1, &[]);
    let lumped = solver(SolverKind::Lumped, "hunt-standard", Options::default());
    for name in trackdet::vehicle::builtin_names() {
        let vehicle = Vehicle::load(name).unwrap();
        let result = lumped.pass(&flat, &vehicle, 100.0 / 3.6).unwrap();
        assert!(
            relative_spread(&result) < 1e-3,
            "{name}: {:?}",
            result.summary
        );
        // Statics: the wheel forces carry half the vehicle weight.
        let total: f64 = result.summary.static_wheel_force_n.iter().sum();
        assert!((total / (0.5 * vehicle.total_mass_kg() * 9.81) - 1.0).abs() < 1e-9);
        assert!(!result.summary.contact_loss);
    }
    // 25 t axle: 122.625 kN per wheel.
    let wagon = Vehicle::load("hunt-freight-25t").unwrap();
    let result = lumped.pass(&flat, &wagon, 20.0).unwrap();
    for w in &result.summary.static_wheel_force_n {
        assert!((w - 122_625.0).abs() < 1e-6 * w);
    }
}

#[test]
fn lumped_flat_track_sleeper_forces_equal_their_static_reference() {
    let flat = Geometry::flat(60.0, 0.1, &[]);
    let wagon = Vehicle::load("hunt-freight-25t").unwrap();
    let result = solver(SolverKind::Lumped, "hunt-standard", Options::default())
        .pass(&flat, &wagon, 25.0)
        .unwrap();
    let s = &result.sleepers;
    // Interior sleepers (every axle passed them fully): A_ij = A_static (docs/settlement.md §1).
    for (i, x) in s.x_m.iter().enumerate() {
        if *x < 20.0 || *x > 45.0 {
            continue;
        }
        for j in 0..s.axles {
            let k = i * s.axles + j;
            assert!(
                (s.peak_ballast_n[k] / s.static_n[k] - 1.0).abs() < 1e-3,
                "sleeper {i} axle {j}"
            );
        }
    }
}

#[test]
fn beam_flat_track_is_static_load_modulated_only_by_sleeper_passing() {
    let flat = Geometry::flat(40.0, 0.1, &[]);
    let wagon = Vehicle::load("hunt-freight-25t").unwrap();
    let result = solver(SolverKind::Beam, "hunt-standard", Options::default())
        .pass(&flat, &wagon, 25.0)
        .unwrap();
    // Sleeper passing: the rail's static compliance varies by 5.8 % peak to peak across a bay
    // (Timoshenko rail on the discrete seats, closed form; see solver::beam MODES_PER_BAY), so
    // the wheel force varies by a few per cent at 90 km/h.
    let spread = relative_spread(&result);
    assert!(spread < 0.05, "{spread} {:?}", result.summary);
    assert!(!result.summary.contact_loss);
    // Per-axle sleeper peaks against the model's own static line: close to one.
    let s = &result.sleepers;
    for (i, x) in s.x_m.iter().enumerate() {
        if *x < 14.0 || *x > 28.0 {
            continue;
        }
        for j in 0..s.axles {
            let k = i * s.axles + j;
            let ratio = s.peak_ballast_n[k] / s.static_n[k];
            assert!((ratio - 1.0).abs() < 0.05, "sleeper {i} axle {j}: {ratio}");
        }
    }
}

#[test]
fn halving_the_step_changes_weld_peak_forces_by_well_under_one_percent() {
    let wagon = Vehicle::load("hunt-freight-25t").unwrap();
    for (kind, length) in [(SolverKind::Lumped, 60.0), (SolverKind::Beam, 40.0)] {
        let geometry = weld(length, 25.0, 6.0);
        let base = solver(kind, "hunt-standard", Options::default());
        let coarse = base.pass(&geometry, &wagon, 25.0).unwrap();
        let options = Options {
            dt_s: Some(0.5 * coarse.summary.dt_s),
            ..Options::default()
        };
        let fine = solver(kind, "hunt-standard", options)
            .pass(&geometry, &wagon, 25.0)
            .unwrap();
        for (a, b) in coarse
            .summary
            .peak_wheel_force_n
            .iter()
            .zip(&fine.summary.peak_wheel_force_n)
        {
            let change = (a / b - 1.0).abs();
            eprintln!("{kind:?}: peak {a:.0} -> {b:.0} N, change {change:.2e}");
            assert!(change < 0.005, "{kind:?}: {a} vs {b}");
        }
        let (a, b) = (
            coarse.summary.peak_ballast_force_n,
            fine.summary.peak_ballast_force_n,
        );
        assert!((a / b - 1.0).abs() < 0.01, "{kind:?} ballast {a} vs {b}");
    }
}

/// Down-positive steady-state contact-force amplitude of half a wheelset (mass m) on a Hertz
/// spring k_h on the lumped track (M, C, K) under a profile z_t = Z e^{iωt} (Hunt eq 3.3):
/// [k_h - mω², -k_h; -k_h, K + k_h - Mω² + iωC] [η; y] = [mω² Z; 0], force = k_h (η - y).
fn two_dof_force_amplitude(
    m: f64,
    kh: f64,
    mass: f64,
    damping: f64,
    stiffness: f64,
    omega: f64,
    z: f64,
) -> f64 {
    let (a, b) = (kh - m * omega * omega, -kh);
    let (d_re, d_im) = (stiffness + kh - mass * omega * omega, omega * damping);
    // Solve by Cramer: det = a d - b², η = d f / det, y = -b f / det.
    let f = m * omega * omega * z;
    let det = (a * d_re - b * b, a * d_im);
    let eta = (d_re * f, d_im * f);
    let y = (-b * f, 0.0);
    let diff = (eta.0 - y.0, eta.1 - y.1);
    let norm = det.0 * det.0 + det.1 * det.1;
    let ratio = (
        (diff.0 * det.0 + diff.1 * det.1) / norm,
        (diff.1 * det.0 - diff.0 * det.1) / norm,
    );
    kh * (ratio.0 * ratio.0 + ratio.1 * ratio.1).sqrt()
}

fn sinusoid(length_m: f64, wavelength_m: f64, amplitude_m: f64, start_m: f64) -> Geometry {
    let dx = 0.02;
    let n = (length_m / dx).round() as usize + 1;
    let values = (0..n)
        .map(|i| {
            let x = i as f64 * dx;
            // Faded in over two wavelengths so that the start-up transient is small.
            let ramp = ((x - start_m) / (2.0 * wavelength_m)).clamp(0.0, 1.0);
            amplitude_m * ramp * (2.0 * PI * x / wavelength_m).sin()
        })
        .collect();
    Geometry::new(0.0, dx, values, Vec::new(), &[])
}

/// Amplitude (half peak-to-peak) of wheel `j`'s force minus `reference` over the last `share`
/// of the pass (after the start-up transient).
fn late_amplitude(
    result: &PassResult,
    reference: Option<&PassResult>,
    j: usize,
    share: f64,
) -> f64 {
    let forces = &result.histories.as_ref().unwrap().wheel_force_n[j];
    let base = reference.map(|r| &r.histories.as_ref().unwrap().wheel_force_n[j]);
    let from = ((1.0 - share) * forces.len() as f64) as usize;
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in from..forces.len() {
        let value = forces[k] - base.map_or(0.0, |b| b[k]);
        low = low.min(value);
        high = high.max(value);
    }
    0.5 * (high - low)
}

#[test]
fn lumped_response_to_a_sinusoid_matches_the_two_degree_of_freedom_closed_form() {
    let vehicle = Vehicle::load("unsprung-mass-25t").unwrap();
    let track = Track::load("hunt-standard").unwrap().lumped();
    // 15 Hz, away from the 35 Hz wheelset-on-track mode; small enough for a linear Hertz spring.
    let (speed, wavelength, amplitude) = (30.0, 2.0, 2e-5);
    let geometry = sinusoid(100.0, wavelength, amplitude, 10.0);
    let options = Options {
        record_histories: true,
        ..Options::default()
    };
    let result = solver(SolverKind::Lumped, "hunt-standard", options)
        .pass(&geometry, &vehicle, speed)
        .unwrap();
    let load = 25_000.0 * 9.81 / 2.0;
    let kh = 1.5 * f64::cbrt(load) / 2.95e-8;
    let omega = 2.0 * PI * speed / wavelength;
    let expected = two_dof_force_amplitude(
        888.0,
        kh,
        track.mass_kg,
        track.damping_n_s_per_m,
        track.stiffness_n_per_m,
        omega,
        amplitude,
    );
    for j in 0..4 {
        let simulated = late_amplitude(&result, None, j, 0.3);
        eprintln!("15 Hz: simulated {simulated:.2} N, closed form {expected:.2} N");
        assert!(
            (simulated / expected - 1.0).abs() < 0.01,
            "{simulated} vs {expected}"
        );
    }
}

#[test]
fn lumped_and_beam_agree_at_low_frequency() {
    // 10 Hz on 3 m waves: well below the lumped track's ~50 Hz validity limit. The beam's
    // sleeper-passing modulation is removed by subtracting its flat-track run.
    let vehicle = Vehicle::load("unsprung-mass-25t").unwrap();
    let geometry = sinusoid(60.0, 3.0, 1e-3, 12.0);
    let flat = sinusoid(60.0, 3.0, 0.0, 12.0);
    let speed = 30.0;
    let options = Options {
        record_histories: true,
        ..Options::default()
    };
    let lumped = solver(SolverKind::Lumped, "hunt-standard", options.clone())
        .pass(&geometry, &vehicle, speed)
        .unwrap();
    let beam_solver = solver(SolverKind::Beam, "hunt-standard", options);
    let beam = beam_solver.pass(&geometry, &vehicle, speed).unwrap();
    let beam_flat = beam_solver.pass(&flat, &vehicle, speed).unwrap();
    for j in 0..4 {
        let a = late_amplitude(&lumped, None, j, 0.3);
        let b = late_amplitude(&beam, Some(&beam_flat), j, 0.3);
        eprintln!("10 Hz dynamic amplitude: lumped {a:.0} N, beam {b:.0} N");
        assert!((a / b - 1.0).abs() < 0.05, "wheel {j}: {a} vs {b}");
    }
}

#[test]
fn beam_static_sleeper_force_matches_hetenyi_under_a_single_wheel() {
    let text = r#"
        name = "one-wheelset"
        source = "test"
        confidence = "test"
        kind = "wheelsets"
        wheelset_mass_kg = 1776.0
        axle_load_kg = 25000.0
        axle_positions_m = [0.0]
        hertz_coefficient_m_per_n_2_3 = 2.95e-8
    "#;
    let vehicle = Vehicle::from_toml(text, "test").unwrap();
    let track = Track::load("hunt-standard").unwrap();
    let k = track.series_foundation_n_per_m2();
    let beta = (k / (4.0 * 4.87e6)).powf(0.25);
    let flat = Geometry::flat(40.0, 0.1, &[]);
    for kind in [SolverKind::Beam, SolverKind::Lumped] {
        let result = solver(kind, "hunt-standard", Options::default())
            .pass(&flat, &vehicle, 10.0)
            .unwrap();
        let w = result.summary.static_wheel_force_n[0];
        let middle = result.sleepers.x_m.len() / 2;
        let ratio = result.sleepers.static_n[middle] / w;
        // Hetényi: the sleeper under the load carries ≈ P β l / 2 (smeared foundation).
        let expected = beta * 0.7 / 2.0;
        eprintln!("{kind:?}: static rail-seat share {ratio:.4}, Hetényi {expected:.4}");
        assert!(
            (ratio / expected - 1.0).abs() < 0.06,
            "{kind:?}: {ratio} vs {expected}"
        );
    }
}

#[test]
fn severe_dips_report_contact_loss_and_zero_minimum_force() {
    let vehicle = Vehicle::load("unsprung-mass-25t").unwrap();
    let geometry = weld(60.0, 30.0, 30.0);
    let result = solver(SolverKind::Lumped, "hunt-standard", Options::default())
        .pass(&geometry, &vehicle, 55.0)
        .unwrap();
    assert!(result.summary.contact_loss);
    assert!(result.summary.min_wheel_force_n.contains(&0.0));
}

#[test]
fn a_user_step_above_the_stability_limit_is_an_error() {
    let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
    let options = Options {
        dt_s: Some(1e-2),
        ..Options::default()
    };
    let error = solver(SolverKind::Lumped, "hunt-standard", options)
        .pass(&Geometry::flat(40.0, 0.1, &[]), &vehicle, 20.0)
        .unwrap_err();
    assert!(error.to_string().contains("stability"), "{error}");
}

#[test]
fn per_sleeper_peak_wheel_force_is_static_on_flat_track_and_the_summary_peak_at_a_weld() {
    let wagon = Vehicle::load("hunt-freight-25t").unwrap();
    let flat = Geometry::flat(40.0, 0.1, &[]);
    // Flat track: every entry of an interior sleeper is its axle's static wheel force (lumped:
    // exactly up to the start-up; beam: modulated only by sleeper passing, < 5 %).
    for (kind, tolerance) in [(SolverKind::Lumped, 1e-3), (SolverKind::Beam, 0.05)] {
        let result = solver(kind, "hunt-standard", Options::default())
            .pass(&flat, &wagon, 25.0)
            .unwrap();
        let s = &result.sleepers;
        assert_eq!(s.peak_wheel_n.len(), s.x_m.len() * s.axles);
        for (i, x) in s.x_m.iter().enumerate() {
            if *x < 14.0 || *x > 28.0 {
                continue;
            }
            for j in 0..s.axles {
                let ratio =
                    s.peak_wheel_n[i * s.axles + j] / result.summary.static_wheel_force_n[j];
                assert!(
                    (ratio - 1.0).abs() < tolerance,
                    "{kind:?} sleeper {i} axle {j}: {ratio}"
                );
            }
        }
    }
    // At a weld the largest per-sleeper entry of each axle is that wheel's peak of the pass.
    let geometry = weld(40.0, 25.0, 6.0);
    for kind in [SolverKind::Lumped, SolverKind::Beam] {
        let result = solver(kind, "hunt-standard", Options::default())
            .pass(&geometry, &wagon, 25.0)
            .unwrap();
        let s = &result.sleepers;
        for j in 0..s.axles {
            let largest = (0..s.x_m.len())
                .map(|i| s.peak_wheel_n[i * s.axles + j])
                .fold(f64::NEG_INFINITY, f64::max);
            let peak = result.summary.peak_wheel_force_n[j];
            assert_eq!(largest, peak, "{kind:?} axle {j}");
            assert!(peak > 1.2 * result.summary.static_wheel_force_n[j]);
        }
    }
}

#[test]
fn doubling_the_beam_window_changes_weld_peak_forces_by_under_half_a_percent() {
    // docs/numerics.md §8: the modelled length must not matter. The window is the vehicle plus a
    // margin each side; doubling its length L adds L/2 to each margin. Same Δt for both runs.
    let wagon = Vehicle::load("hunt-freight-25t").unwrap();
    let geometry = weld(40.0, 25.0, 6.0);
    let base = solver(SolverKind::Beam, "hunt-standard", Options::default());
    let short = base.pass(&geometry, &wagon, 25.0).unwrap();
    let spacing = 0.7;
    let margin = Options::default().window_margin_m;
    let length = ((wagon.rail_model().length_m() + 2.0 * margin) / spacing).ceil() * spacing;
    let options = Options {
        window_margin_m: margin + 0.5 * length,
        dt_s: Some(short.summary.dt_s),
        ..Options::default()
    };
    let long = solver(SolverKind::Beam, "hunt-standard", options)
        .pass(&geometry, &wagon, 25.0)
        .unwrap();
    for (a, b) in short
        .summary
        .peak_wheel_force_n
        .iter()
        .zip(&long.summary.peak_wheel_force_n)
    {
        let change = (a / b - 1.0).abs();
        eprintln!(
            "window {length:.1} m -> {:.1} m: peak {a:.0} -> {b:.0} N, change {change:.2e}",
            2.0 * length
        );
        assert!(change < 0.005, "{a} vs {b}");
    }
    let (a, b) = (
        short.summary.peak_ballast_force_n,
        long.summary.peak_ballast_force_n,
    );
    eprintln!("ballast {a:.0} -> {b:.0} N");
    assert!((a / b - 1.0).abs() < 0.005, "ballast {a} vs {b}");
}

#[test]
fn pass_command_writes_the_contract_names() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("history.csv");
    let sleepers = dir.path().join("sleepers.csv");
    let (ok, stdout, stderr) = trackdet(&[
        "pass",
        "--vehicle",
        "hunt-freight-25t",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "96",
        "--defect",
        "dipped-weld:angle_mrad=4,length_m=4.5,at_m=30",
        "--length-m",
        "50",
        "--out",
        out.to_str().unwrap(),
        "--sleepers-out",
        sleepers.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for key in [
        "static_wheel_force_kn",
        "peak_wheel_force_kn",
        "min_wheel_force_kn",
        "contact_loss",
        "peak_ballast_force_kn",
        "dt_s",
        "steps",
    ] {
        assert!(summary.get(key).is_some(), "missing {key}: {stdout}");
    }
    assert_eq!(summary["peak_wheel_force_kn"].as_array().unwrap().len(), 4);
    assert!((summary["static_wheel_force_kn"].as_f64().unwrap() - 122.625).abs() < 1e-6);
    let history = std::fs::read_to_string(&out).unwrap();
    assert_eq!(
        history.lines().next().unwrap(),
        "t_s,x_m,wheel1_kn,wheel2_kn,wheel3_kn,wheel4_kn"
    );
    let table = std::fs::read_to_string(&sleepers).unwrap();
    assert_eq!(
        table.lines().next().unwrap(),
        "sleeper,x_m,peak_rail_seat_kn,peak_ballast_kn,min_rail_seat_kn"
    );
    assert_eq!(table.lines().count(), 1 + 72); // sleepers at 0, 0.7, ..., 49.7 m
}

#[test]
fn modes_command_names_the_modes() {
    let (ok, stdout, stderr) = trackdet(&[
        "modes",
        "--vehicle",
        "hunt-freight-25t",
        "--friction",
        "sliding",
        "--json",
    ]);
    assert!(ok, "{stderr}");
    let value: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let modes = value["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 14);
    assert_eq!(modes[0]["name"], "body bounce");
    // Sliding friction: body bounce on the primary springs, sqrt(4 k_p / (M_b + 2 M_f)) roughly.
    let estimate = (4.0 * 4.82e6 / (88_600.0 + 2.0 * 2148.0f64)).sqrt() / (2.0 * PI);
    let f = modes[0]["frequency_hz"].as_f64().unwrap();
    assert!((f / estimate - 1.0).abs() < 0.02, "{f} vs {estimate}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let (ok, _, stderr) = trackdet(&[
        "pass",
        "--vehicle",
        "no-such",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "96",
        "--length-m",
        "50",
    ]);
    assert!(
        !ok && stderr.contains("unknown vehicle") && stderr.contains("hunt-freight-25t"),
        "{stderr}"
    );
    let (ok, _, stderr) = trackdet(&[
        "pass",
        "--vehicle",
        "hunt-freight-25t",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "96",
        "--length-m",
        "5",
    ]);
    assert!(!ok && stderr.contains("not longer"), "{stderr}");
    let (ok, _, stderr) = trackdet(&[
        "pass",
        "--vehicle",
        "hunt-freight-25t",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "-3",
        "--length-m",
        "50",
    ]);
    assert!(!ok && stderr.contains("speed"), "{stderr}");
}

/// The stiffly damped track of issue 12, per rail seat: EI = 210 GPa x 2.24e-5 m^4, 54.7 kg/m,
/// pads 750 MN/m with `pad_damping` N s/m, 140 kg sleepers at 0.6 m, ballast 79.2 MN/m and
/// 18 kN s/m.
fn damped_track(pad_damping: f64) -> Track {
    let text = format!(
        r#"
name = "stiffly-damped"
source = "issue 12"
confidence = "L"
[rail]
bending_stiffness_n_m2 = 4.704e6
mass_kg_per_m = 54.7
density_kg_per_m3 = 7850.0
second_moment_m4 = 2.24e-5
shear_coefficient = 0.4
shear_modulus_pa = 8.1e10
[sleepers]
spacing_m = 0.6
mass_kg_per_rail_seat = 140.0
[pad]
stiffness_n_per_m = 7.5e8
damping_n_s_per_m = {pad_damping}
[ballast]
stiffness_n_per_m = 7.92e7
damping_n_s_per_m = 1.8e4
"#
    );
    Track::from_toml(&text, "damped track").unwrap()
}

/// A four-axle bogie car with a 90.7 kN static wheel load (hs-locomotive-17t running gear, body
/// 61.6 t: 74 t x 9.81 / 8 wheels).
fn car_90_7_kn() -> Vehicle {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/vehicles/hs-locomotive-17t.toml"),
    )
    .unwrap()
    .replace("body_mass_kg = 56800.0", "body_mass_kg = 61600.0")
    .replace("name = \"hs-locomotive-17t\"", "name = \"car-90.7kn\"");
    Vehicle::from_toml(&text, "car").unwrap()
}

#[test]
fn the_automatic_beam_step_is_stable_on_a_stiffly_damped_track() {
    let car = car_90_7_kn();
    let speed = 200.0 / 3.6;
    let geometry = weld(60.0, 40.0, 3.0);
    let mut previous_dt = f64::INFINITY;
    for pad_damping in [0.0, 3e5, 7.5e5, 2e6] {
        let track = damped_track(pad_damping);
        let result = Solver::new(SolverKind::Beam, track, Options::default())
            .pass(&geometry, &car, speed)
            .unwrap();
        let s = &result.summary;
        assert!(
            (s.static_wheel_force_n[0] / 90.7e3 - 1.0).abs() < 0.01,
            "{}",
            s.static_wheel_force_n[0]
        );
        // Stable at the first try: no halving, forces bounded by a few times static.
        assert_eq!(
            s.step_halvings, 0,
            "pad damping {pad_damping}: {:?}",
            s.first_divergence
        );
        for (peak, w) in s.peak_wheel_force_n.iter().zip(&s.static_wheel_force_n) {
            assert!(peak.is_finite() && *peak < 3.0 * w, "{pad_damping}: {peak}");
        }
        // More damping, a shorter step (the damped limit binds beyond the accuracy bound).
        assert!(
            s.dt_s <= previous_dt,
            "{pad_damping}: {} > {previous_dt}",
            s.dt_s
        );
        previous_dt = s.dt_s;
        eprintln!("pad damping {pad_damping:e} N s/m: dt {:e} s", s.dt_s);
    }
}
