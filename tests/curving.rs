//! Integration tests of curving (issue 18): Hunt's steady-curving force balance against closed
//! forms (balancing speed, the uncompensated lateral acceleration carried by the wheelsets, the
//! pure-rolling offset of a free coned wheelset, leading against trailing wheelset, the load
//! transfer against the closed form the vertical side uses), the curved pass, and the
//! `pass --lateral --curve-radius-m` command line.

use trackdet::solver::curve_loads::CurveLoads;
use trackdet::solver::lateral::{LateralPass, SteadyCurving};
use trackdet::track::Track;
use trackdet::track::curves::{Curve, CurvePoint, Layout};
use trackdet::vehicle::Vehicle;

use crate::common::captured as trackdet;

const G: f64 = 9.81;

fn pass(vehicle: &Vehicle, speed_m_s: f64) -> LateralPass {
    let track = Track::load("hunt-standard").unwrap();
    LateralPass::new(vehicle, &track, speed_m_s, None, false).unwrap()
}

/// The full curve of radius `radius_m` (signed) and cant `cant_mm`.
fn curve(radius_m: f64, cant_mm: f64) -> CurvePoint {
    Layout::single(0.0, 100.0, Curve::new(radius_m, cant_mm * 1e-3, 0.0))
        .unwrap()
        .full_curve_at(50.0)
        .unwrap()
}

fn steady(name: &str, speed_m_s: f64, point: CurvePoint) -> SteadyCurving {
    let vehicle = Vehicle::load(name).unwrap();
    let result = pass(&vehicle, speed_m_s).steady_curving(point).unwrap();
    assert!(result.converged, "{name} did not settle: {result:?}");
    result
}

/// The speed at which v² k cos φ = g sin φ.
fn balancing_speed(point: &CurvePoint) -> f64 {
    (G * point.cant_rad.tan() / point.curvature_per_m).sqrt()
}

#[test]
fn at_the_balancing_speed_the_steady_forces_sum_to_zero() {
    for name in ["hunt-wagon-a", "hunt-wagon-b"] {
        for radius in [600.0, -600.0] {
            let point = curve(radius, 100.0);
            let result = steady(name, balancing_speed(&point), point);
            assert!(result.cant_deficiency_m.abs() < 1e-3, "{result:?}");
            let sum: f64 = result.lateral_force_n.iter().sum();
            // Each wheelset still steers (the leading outward, the trailing inward), but the
            // track carries no net force.
            let largest = result
                .lateral_force_n
                .iter()
                .fold(0.0_f64, |m, f| m.max(f.abs()));
            assert!(
                largest > 1e3,
                "{name}: the wheelsets steer the wagon: {result:?}"
            );
            assert!(
                sum.abs() < 1.0,
                "{name} R {radius}: sum {sum} N: {result:?}"
            );
        }
    }
}

#[test]
fn with_cant_deficiency_the_wheelsets_carry_the_mass_times_the_uncompensated_acceleration() {
    for name in ["hunt-wagon-a", "hunt-wagon-b"] {
        for (radius, cant_mm, speed_kmh) in [
            (600.0, 50.0, 80.0),
            (-1000.0, 0.0, 60.0),
            (400.0, 150.0, 40.0),
        ] {
            let point = curve(radius, cant_mm);
            let result = steady(name, speed_kmh / 3.6, point);
            let sum: f64 = result.lateral_force_n.iter().sum();
            let expected = result.mass_kg * result.uncompensated_m_s2;
            assert!(expected.abs() > 5e3, "{expected}");
            assert!(
                (sum - expected).abs() < 1e-4 * expected.abs(),
                "{name} R {radius} h {cant_mm} {speed_kmh} km/h: sum {sum} N, M a_q {expected} N"
            );
            // With cant deficiency the leading wheelset takes more than the trailing one (with
            // cant excess the trailing one carries the inward force).
            let [lead, trail] = [result.lateral_force_n[0], result.lateral_force_n[1]];
            if result.uncompensated_m_s2 > 0.0 {
                assert!(
                    lead > trail && lead > 0.0,
                    "{name}: lead {lead} N, trail {trail} N"
                );
            } else {
                assert!(
                    trail < lead && trail < 0.0,
                    "{name}: lead {lead} N, trail {trail} N"
                );
            }
        }
    }
}

#[test]
fn the_steady_load_transfer_is_the_closed_form_the_vertical_side_uses() {
    // One path for the loads in a curve: in steady curving the suspension carries the body's
    // uncompensated force, so the mean transfer of the two wheelsets is
    // (m_b/2 h_cg + m_w r_0) a_q / (2 l_0), the loaded rail's ΔQ of the vertical side.
    for name in ["hunt-wagon-a", "hunt-wagon-b"] {
        let vehicle = Vehicle::load(name).unwrap();
        let data = vehicle.lateral.clone().unwrap();
        let (m_b, m_w) = (vehicle.body_mass_kg.unwrap(), vehicle.wheelset_mass_kg);
        for (radius, cant_mm, speed_kmh) in [(600.0, 50.0, 80.0), (-400.0, 150.0, 40.0)] {
            let point = curve(radius, cant_mm);
            let result = steady(name, speed_kmh / 3.6, point);
            let expected = (0.5 * m_b * data.body_cg_height_m + m_w * data.wheel_radius_m)
                * result.uncompensated_m_s2
                / (2.0 * data.semi_gauge_m);
            let closed = CurveLoads::new(&vehicle, speed_kmh / 3.6)
                .unwrap()
                .transfer_to_outer_n(&point);
            assert!((closed - expected).abs() < 1e-9 * expected.abs());
            let mean = 0.5 * result.load_transfer_n.iter().sum::<f64>();
            assert!(expected.abs() > 1e3, "{expected}");
            assert!(
                (mean - expected).abs() < 1e-3 * expected.abs(),
                "{name} R {radius}: steady transfer {:?} N, closed form {expected} N",
                result.load_transfer_n
            );
        }
    }
}

#[test]
fn a_free_coned_wheelset_settles_at_the_pure_rolling_offset() {
    let mut vehicle = Vehicle::load("hunt-wagon-a").unwrap();
    let lateral = vehicle.lateral.as_mut().unwrap();
    lateral.lateral_stiffness_n_per_m = 0.0;
    lateral.lateral_damping_n_s_per_m = 0.0;
    lateral.yaw_stiffness_n_m_per_rad = 0.0;
    let (r0, l0, conicity) = (
        lateral.wheel_radius_m,
        lateral.semi_gauge_m,
        lateral.conicity,
    );
    let speed = 10.0;
    for radius in [3000.0, -5000.0] {
        // Balanced cant: the wheelsets carry no net lateral force, only the creep of rolling.
        let mut point = curve(radius, 0.0);
        point.cant_rad = (speed * speed * point.curvature_per_m / G).atan();
        let result = pass(&vehicle, speed).steady_curving(point).unwrap();
        // The free wheelset's kinematic oscillation is hardly damped, so the solve may end on
        // the mean of its last seconds rather than at rest.
        assert!(result.uncompensated_m_s2.abs() < 1e-12, "{result:?}");
        let expected = r0 * l0 / (conicity * radius.abs());
        for offset in &result.offset_m {
            assert!(
                (offset / expected - 1.0).abs() < 1e-2,
                "R {radius}: offset {offset} m against r0 l0/(λR) = {expected} m"
            );
        }
        // Radial: no angle of attack beyond a micro-radian.
        for angle in &result.angle_of_attack_rad {
            assert!(angle.abs() < 1e-6, "R {radius}: {angle} rad");
        }
    }
}

#[test]
fn a_pass_through_a_transition_settles_on_the_steady_curving_forces() {
    use trackdet::profile::Geometry;
    use trackdet::solver::lateral::WheelLoads;
    let vehicle = Vehicle::load("hunt-wagon-a").unwrap();
    let speed = 60.0 / 3.6;
    let layout = Layout::single(
        20.0,
        400.0,
        Curve {
            exit_m: 0.0,
            ..Curve::new(-600.0, 0.06, 40.0)
        },
    )
    .unwrap();
    let curved = LateralPass::new(
        &vehicle,
        &Track::load("hunt-standard").unwrap(),
        speed,
        None,
        true,
    )
    .unwrap()
    .with_curves(&layout);
    let static_wheel = 0.5 * (0.5 * vehicle.body_mass_kg.unwrap() + vehicle.wheelset_mass_kg) * G;
    let result = curved
        .run(
            &Geometry::flat(400.0, 0.1, &[]),
            &WheelLoads::constant(static_wheel),
            10.0,
            390.0,
        )
        .unwrap();
    let steady = curved
        .steady_curving(layout.full_curve_at(300.0).unwrap())
        .unwrap();
    let h = result.histories.unwrap();
    let last = h.x_m.len() - 1;
    for axle in 0..2 {
        // Histories are left positive: the outside of a right-hand curve is to the left.
        let dynamic = h.lateral_force_n[axle][last];
        let expected = -steady.point.curvature_per_m.signum() * steady.lateral_force_n[axle];
        assert!(
            (dynamic / expected - 1.0).abs() < 1e-3,
            "wheelset {}: pass {dynamic} N, steady {expected} N",
            axle + 1
        );
    }
}

#[test]
fn pass_reports_cant_deficiency_and_steady_curving() {
    let args = [
        "pass",
        "--vehicle",
        "hunt-wagon-b",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "80",
        "--length-m",
        "120",
        "--lateral",
        "--curve-radius-m",
        "-600",
        "--cant-mm",
        "50",
        "--json",
    ];
    let (ok, stdout, stderr) = trackdet(&args);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    // 11.8 V²/R − h = 75.8 mm.
    let deficiency = json["cant_deficiency_mm"].as_f64().unwrap();
    assert!(
        (deficiency - (11.8 * 6400.0 / 600.0 - 50.0)).abs() < 0.5,
        "{json}"
    );
    let a_q = json["uncompensated_lateral_m_s2"].as_f64().unwrap();
    let forces: Vec<f64> = json["steady_lateral_force_kn"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let mass_t = 30.0 + 2.0 * 2.39;
    assert!(
        (forces.iter().sum::<f64>() - mass_t * a_q).abs() < 0.01 * mass_t * a_q,
        "{json}"
    );
    assert_eq!(json["angle_of_attack_mrad"].as_array().unwrap().len(), 2);
    // The outer rail carries ΔQ = (m_b/2 h_cg + m_w r_0) a_q / (2 l_0) more than the inner one
    // and both together 2 n Q_0 (wagon B: 30 t body at 1.55 m, 2.39 t wheelsets, r_0 0.375 m).
    let wheels: Vec<f64> = json["quasi_static_wheel_kn"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let transfer_kn = (15.0 * 1.55 + 2.39 * 0.375) * a_q / (2.0 * 0.76);
    assert!(
        (0.5 * (wheels[0] - wheels[1]) - transfer_kn).abs() < 1e-3 * transfer_kn,
        "{json}"
    );
    let phi = (0.05_f64 / 1.5).asin();
    let v = 80.0 / 3.6;
    let n = phi.cos() + v * v / 600.0 * phi.sin() / G;
    let q0_kn = 0.5 * (15.0 + 2.39) * G;
    assert!(
        (0.5 * (wheels[0] + wheels[1]) - n * q0_kn).abs() < 1e-6 * q0_kn,
        "{json}"
    );
    let text: Vec<&str> = args.iter().copied().filter(|a| *a != "--json").collect();
    let (ok, stdout, stderr) = trackdet(&text);
    let line = format!(
        "quasi-static wheel load, outer / inner rail (kN): {:.1} / {:.1}",
        wheels[0], wheels[1]
    );
    assert!(ok && stdout.contains(&line), "{stdout}{stderr}");
    // Bad values name the flag and the range; a curve needs the lateral solver.
    let mut sharp = args.to_vec();
    sharp[11] = "100";
    let (ok, _, stderr) = trackdet(&sharp);
    assert!(
        !ok && stderr.contains("--curve-radius-m") && stderr.contains("150"),
        "{stderr}"
    );
    let without: Vec<&str> = args.iter().copied().filter(|a| *a != "--lateral").collect();
    let (ok, _, stderr) = trackdet(&without);
    assert!(!ok && stderr.contains("--lateral"), "{stderr}");
    let mut long = args.to_vec();
    long.extend(["--transition-m", "500"]);
    let (ok, _, stderr) = trackdet(&long);
    assert!(!ok && stderr.contains("--transition-m"), "{stderr}");
}

#[test]
fn the_curved_route_example_shifts_the_alignment_and_settles_the_track_most_in_the_tight_curve() {
    use trackdet::engine::{Item, plan};
    use trackdet::scenario::Scenario;
    let (mut scenario, _) = Scenario::example("curved-route").unwrap();
    scenario.realisations = 1;
    scenario.horizon_years = 2.0;
    scenario.policies.truncate(1);
    let plan = plan(scenario, "curved-route.toml").unwrap();
    let item = Item {
        policy: 0,
        realisation: 0,
    };
    let cycles = plan.item_tables(item, &plan.run_item(item).unwrap()).cycles;
    let (cycle, segment) = (
        cycles.i64s("cycle").unwrap(),
        cycles.strs("segment").unwrap(),
    );
    let last = *cycle.iter().max().unwrap();
    let mean = |column: &str, name: &str| {
        let values = cycles.f64s(column).unwrap();
        let values: Vec<f64> = (0..cycles.rows())
            .filter(|&r| cycle[r] == last && segment[r] == name)
            .map(|r| values[r])
            .collect();
        values.iter().sum::<f64>() / values.len() as f64
    };
    let shift = |name: &str| mean("mean_lateral_shift_mm", name);
    let tight = shift("tight-curve");
    for other in ["straight", "tangent", "wide-curve"] {
        assert!(
            tight > 2.0 * shift(other),
            "tight {tight} mm, {other} {} mm",
            shift(other)
        );
    }
    // The vertical side settles the outer rail of the tight curve, 9 % more loaded in its body
    // (71 mm of cant deficiency), more than the straight.
    let settled = |name: &str| mean("mean_settlement_mm", name);
    let (curve, straight) = (settled("tight-curve"), settled("straight"));
    assert!(
        curve > 1.05 * straight && curve < 1.09 * straight,
        "tight {curve} mm, straight {straight} mm"
    );
}
