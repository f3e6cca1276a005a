//! Integration tests of the lateral dynamics: Klingel's kinematic wavelength, the modes, a
//! lateral kink with wagons A and B, step convergence, and the `pass --lateral` /
//! `modes --lateral` command line.

use trackdet::profile::{DefectSpec, Geometry};
use trackdet::solver::lateral::{LateralPass, LateralResult, WheelLoads};
use trackdet::solver::lateral_modes::lateral_modes;
use trackdet::track::Track;
use trackdet::vehicle::Vehicle;

use crate::common;
use common::captured as trackdet;

fn wagon(name: &str) -> Vehicle {
    Vehicle::load(name).unwrap()
}

/// Wagon A with its wheelsets free of the body: Klingel's wheelset.
fn free_wheelsets() -> Vehicle {
    let mut vehicle = wagon("hunt-wagon-a");
    let lateral = vehicle.lateral.as_mut().unwrap();
    lateral.lateral_stiffness_n_per_m = 0.0;
    lateral.lateral_damping_n_s_per_m = 0.0;
    lateral.yaw_stiffness_n_m_per_rad = 0.0;
    vehicle
}

fn static_wheel_n(vehicle: &Vehicle) -> f64 {
    0.5 * (0.5 * vehicle.body_mass_kg.unwrap() + vehicle.wheelset_mass_kg) * 9.81
}

fn kink_geometry(angle_mrad: f64) -> Geometry {
    let spec = DefectSpec::parse(&format!("lateral-kink:at_m=40,angle_mrad={angle_mrad}")).unwrap();
    let mut rng = trackdet::rng::stream(0, &[]);
    Geometry::flat(110.0, 0.1, &spec.realise(110.0, &mut rng))
}

fn kink_pass(name: &str, speed_mph: f64, angle_mrad: f64, dt_s: Option<f64>) -> LateralResult {
    let vehicle = wagon(name);
    let track = Track::load("hunt-standard").unwrap();
    let pass = LateralPass::new(&vehicle, &track, speed_mph * 0.44704, dt_s, false).unwrap();
    let loads = WheelLoads::constant(static_wheel_n(&vehicle));
    pass.run(&kink_geometry(angle_mrad), &loads, 10.0, 110.0)
        .unwrap()
}

/// Distance between successive upward zero crossings of the leading wheelset's offset.
fn wavelengths(result: &LateralResult) -> Vec<f64> {
    let h = result.histories.as_ref().unwrap();
    let offset = &h.offset_m[0];
    let mut crossings = Vec::new();
    for k in 1..offset.len() {
        if offset[k - 1] < 0.0 && offset[k] >= 0.0 {
            let t = offset[k - 1] / (offset[k - 1] - offset[k]);
            crossings.push(h.x_m[k - 1] + t * (h.x_m[k] - h.x_m[k - 1]));
        }
    }
    crossings.windows(2).map(|w| w[1] - w[0]).collect()
}

#[test]
fn a_free_coned_wheelset_runs_at_klingels_wavelength() {
    // L = 2π sqrt(r_0 l_0/λ) = 15.00 m for r_0 = 0.375 m, l_0 = 0.76 m, λ = 0.05.
    let vehicle = free_wheelsets();
    let track = Track::load("hunt-standard").unwrap();
    let pass = LateralPass::new(&vehicle, &track, 3.0, None, true)
        .unwrap()
        .with_initial_offset(2e-3);
    let expected = pass.klingel_wavelength_m();
    assert!((expected - 15.0).abs() < 0.01, "{expected}");
    let geometry = Geometry::flat(80.0, 0.1, &[]);
    let loads = WheelLoads::constant(static_wheel_n(&vehicle));
    let result = pass.run(&geometry, &loads, 7.0, 80.0).unwrap();
    assert!(
        !result.flange_contact,
        "the oscillation must stay on the tread"
    );
    let measured = wavelengths(&result);
    assert!(measured.len() >= 3, "{measured:?}");
    for wavelength in measured {
        assert!(
            (wavelength / expected - 1.0).abs() < 0.02,
            "wavelength {wavelength:.3} m against Klingel {expected:.3} m"
        );
    }
}

#[test]
fn free_wheelset_modes_include_the_kinematic_frequency() {
    let vehicle = free_wheelsets();
    let track = Track::load("hunt-standard").unwrap();
    let speed = 5.0;
    let pass = LateralPass::new(&vehicle, &track, speed, None, false).unwrap();
    let kinematic = speed / pass.klingel_wavelength_m();
    let modes = lateral_modes(&pass);
    let nearest = modes
        .iter()
        .filter(|m| m.name.starts_with("kinematic"))
        .map(|m| (m.frequency_hz / kinematic - 1.0).abs())
        .fold(f64::INFINITY, f64::min);
    assert!(nearest < 0.03, "{modes:?}");
}

#[test]
fn wheelset_on_track_mode_is_the_locked_wheelset_and_track_mass() {
    // At low speed the creep forces lock wheelset and track layer: f ≈ sqrt(K/(M_w + M))/2π.
    let vehicle = wagon("hunt-wagon-a");
    let track = Track::load("hunt-standard").unwrap();
    let pass = LateralPass::new(&vehicle, &track, 10.0, None, false).unwrap();
    let lumped = pass.track();
    let undamped = (lumped.stiffness_n_per_m / (vehicle.wheelset_mass_kg + lumped.mass_kg)).sqrt()
        / (2.0 * std::f64::consts::PI);
    let modes = lateral_modes(&pass);
    let on_track: Vec<_> = modes
        .iter()
        .filter(|m| m.name.starts_with("wheelset on track"))
        .collect();
    assert_eq!(on_track.len(), 2, "{modes:?}");
    for mode in on_track {
        let natural = mode.frequency_hz / (1.0 - mode.damping_ratio.powi(2)).sqrt();
        assert!(
            (natural / undamped - 1.0).abs() < 0.05,
            "{natural} Hz against {undamped} Hz"
        );
        assert!(mode.damping_ratio > 0.1 && mode.damping_ratio < 0.7);
    }
}

#[test]
fn a_kink_pushes_the_leading_wheelset_into_flange_contact_and_the_track_outwards() {
    for name in ["hunt-wagon-a", "hunt-wagon-b"] {
        let mut previous = 0.0;
        for mph in [10.0, 20.0, 30.0, 45.0] {
            let result = kink_pass(name, mph, 10.0, None);
            assert!(result.flange_contact, "{name} at {mph} mph");
            let peak = result.peak_lateral_force_n[0];
            assert!(peak > previous, "{name}: peak force must grow with speed");
            previous = peak;
            assert!(result.peak_offset_m[0] < 0.012);
        }
        assert!(
            previous > 20e3 && previous < 80e3,
            "{name}: {previous} N at 45 mph"
        );
    }
}

#[test]
fn kink_sleeper_ratio_peaks_at_the_kink() {
    let result = kink_pass("hunt-wagon-a", 40.0, 10.0, None);
    let sleepers = &result.sleepers;
    let ratio = |i: usize| {
        (0..sleepers.axles)
            .map(|a| sleepers.ratio(i, a).abs())
            .fold(0.0, f64::max)
    };
    let (peak_index, peak) = (0..sleepers.x_m.len())
        .map(|i| (i, ratio(i)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let at = sleepers.x_m[peak_index];
    assert!((38.0..50.0).contains(&at), "peak L/P {peak} at {at} m");
    let far: f64 = (0..sleepers.x_m.len())
        .filter(|&i| sleepers.x_m[i] < 30.0)
        .map(ratio)
        .fold(0.0, f64::max);
    assert!(
        peak > 5.0 * far.max(1e-9),
        "peak {peak}, before the kink {far}"
    );
    // The kink turns left: the track is pushed to the right (negative) at the peak.
    let k = peak_index * sleepers.axles;
    let signed = if sleepers.peak_lateral_n[k].abs() >= sleepers.peak_lateral_n[k + 1].abs() {
        sleepers.peak_lateral_n[k]
    } else {
        sleepers.peak_lateral_n[k + 1]
    };
    assert!(signed < 0.0);
    // The vertical sleeper force at peak L is the sleeper's weight plus at most the Hetényi
    // share of one axle under a wheel (β s/2 ≈ 0.46 of 170.6 kN here, within the lobe).
    let weight = 2.0 * 175.0 * 9.81;
    for &p in &sleepers.vertical_at_peak_n {
        assert!(p >= weight - 1e-9 && p < weight + 0.6 * 170.6e3, "{p}");
    }
    assert!(
        sleepers.vertical_at_peak_n[k] > weight + 20e3,
        "the kink sleeper is loaded when L peaks"
    );
}

#[test]
fn after_a_kink_the_vehicle_settles_on_the_new_straight() {
    let vehicle = wagon("hunt-wagon-a");
    let track = Track::load("hunt-standard").unwrap();
    let pass = LateralPass::new(&vehicle, &track, 40.0 * 0.44704, None, true).unwrap();
    let loads = WheelLoads::constant(static_wheel_n(&vehicle));
    let geometry = Geometry::flat(
        200.0,
        0.1,
        &DefectSpec::parse("lateral-kink:at_m=40,angle_mrad=10")
            .unwrap()
            .realise(200.0, &mut trackdet::rng::stream(0, &[])),
    );
    let result = pass.run(&geometry, &loads, 10.0, 200.0).unwrap();
    let h = result.histories.unwrap();
    let tail = h.x_m.iter().position(|&x| x > 180.0).unwrap();
    for axle in 0..2 {
        let worst = h.offset_m[axle][tail..]
            .iter()
            .fold(0.0, |m: f64, v| m.max(v.abs()));
        assert!(
            worst < 1e-3,
            "axle {axle}: {worst} m off centre 140 m past the kink"
        );
    }
}

#[test]
fn a_coned_wheelset_has_the_gravitational_stiffness_w_lambda_over_l0() {
    // The free wheelset's linear lateral stiffness at rest, read from the state matrix:
    // d(F_y)/dy = −W λ/l_0 with W the axle load (normal forces leaning with the roll λy/l_0).
    let vehicle = free_wheelsets();
    let track = Track::load("hunt-standard").unwrap();
    let pass = LateralPass::new(&vehicle, &track, 5.0, None, false).unwrap();
    let matrix = pass.state_matrix();
    let axle_load = 2.0 * static_wheel_n(&vehicle);
    let lateral = vehicle.lateral.unwrap();
    let expected = -axle_load * lateral.conicity / lateral.semi_gauge_m / vehicle.wheelset_mass_kg;
    // Row: wheelset 1 lateral acceleration (state index 8); column: its displacement (0).
    let measured = matrix[(8, 0)];
    assert!(
        (measured / expected - 1.0).abs() < 0.02,
        "{measured} against {expected} 1/s²"
    );
}

#[test]
fn halving_the_step_changes_the_kink_force_little() {
    let coarse = kink_pass("hunt-wagon-b", 30.0, 10.0, None);
    let fine = kink_pass("hunt-wagon-b", 30.0, 10.0, Some(0.5 * coarse.dt_s));
    for axle in 0..2 {
        let change = fine.peak_lateral_force_n[axle] / coarse.peak_lateral_force_n[axle] - 1.0;
        assert!(change.abs() < 0.02, "axle {axle}: {change}");
    }
}

#[test]
fn vehicles_without_lateral_data_are_refused_by_name() {
    let vehicle = wagon("hunt-freight-25t");
    let track = Track::load("hunt-standard").unwrap();
    let error = LateralPass::new(&vehicle, &track, 20.0, None, false).unwrap_err();
    assert!(error.to_string().contains("hunt-freight-25t"), "{error}");
    assert!(error.to_string().contains("[lateral]"), "{error}");
}

#[test]
fn pass_lateral_cli_writes_the_contract_names() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("history.csv");
    let sleepers = dir.path().join("sleepers.csv");
    let (ok, stdout, stderr) = trackdet(&[
        "pass",
        "--vehicle",
        "hunt-wagon-b",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "64.4",
        "--length-m",
        "90",
        "--defect",
        "lateral-kink:at_m=40,angle_mrad=10",
        "--lateral",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--sleepers-out",
        sleepers.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let peaks = json["peak_lateral_force_kn"].as_array().unwrap();
    assert_eq!(peaks.len(), 2);
    assert!(peaks[0].as_f64().unwrap() > 10.0);
    assert_eq!(json["flange_contact"], serde_json::Value::Bool(true));
    assert!(json["peak_wheel_force_kn"].is_array(), "vertical keys stay");
    let header = std::fs::read_to_string(&out).unwrap();
    let header = header.lines().next().unwrap();
    for column in [
        "t_s",
        "x_m",
        "wheel1_kn",
        "wheel1_lat_kn",
        "wheel2_lat_kn",
        "wheel1_left_lat_kn",
        "wheel1_right_lat_kn",
        "wheel1_lat_disp_mm",
        "wheel2_track_lat_kn",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "{column} in {header}"
        );
    }
    let header = std::fs::read_to_string(&sleepers).unwrap();
    let header = header.lines().next().unwrap();
    for column in [
        "sleeper",
        "x_m",
        "peak_lateral_kn",
        "lateral_vertical_ratio",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "{column} in {header}"
        );
    }
}

#[test]
fn modes_lateral_cli_names_the_modes() {
    let (ok, stdout, stderr) = trackdet(&[
        "modes",
        "--vehicle",
        "hunt-wagon-a",
        "--lateral",
        "--speed-kmh",
        "64.4",
        "--json",
    ]);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let names: Vec<&str> = json["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert!(
        names.iter().any(|n| n.starts_with("wheelset on track")),
        "{names:?}"
    );
    assert!(names.iter().any(|n| n.starts_with("body")), "{names:?}");
    assert!((json["klingel_wavelength_m"].as_f64().unwrap() - 15.0).abs() < 0.01);
    let (ok, _, stderr) = trackdet(&["modes", "--vehicle", "hunt-wagon-a", "--lateral"]);
    assert!(!ok && stderr.contains("--speed-kmh"), "{stderr}");
}
