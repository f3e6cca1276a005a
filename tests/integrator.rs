//! The fast integrator of the lumped solver against the reference integrator at a fine step
//! (issue 11): peak wheel force, peak ballast force and every sleeper's peak ballast force
//! within 1 % on the standard cases; the reference integrator is today's scheme and step; the
//! `--integrator` flag reaches the passes.

use trackdet::profile::{Amplitudes, DefectSpec, Geometry, ProfileSpec, generate};
use trackdet::psd::{Band, builtin};
use trackdet::solver::{Integrator, Options, PassResult, Solver, SolverKind};
use trackdet::track::Track;
use trackdet::vehicle::Vehicle;

use crate::common;

/// Steps per period of the fine reference: four times today's 20.
const FINE_STEPS_PER_PERIOD: f64 = 80.0;

const TOLERANCE: f64 = 0.01;

fn pass(
    track: &str,
    vehicle: &str,
    speed_kmh: f64,
    geometry: &Geometry,
    options: Options,
) -> PassResult {
    Solver::new(SolverKind::Lumped, Track::load(track).unwrap(), options)
        .pass(geometry, &Vehicle::load(vehicle).unwrap(), speed_kmh / 3.6)
        .unwrap()
}

fn fast() -> Options {
    Options::default()
}

fn fine_reference() -> Options {
    Options {
        integrator: Integrator::Reference,
        steps_per_period: FINE_STEPS_PER_PERIOD,
        ..Options::default()
    }
}

/// Largest relative differences of (peak wheel force over wheels, peak ballast force, sleeper
/// peak ballast forces relative to the largest of them).
fn differences(fast: &PassResult, fine: &PassResult) -> [f64; 3] {
    let (a, b) = (&fast.summary, &fine.summary);
    let wheel = a
        .peak_wheel_force_n
        .iter()
        .zip(&b.peak_wheel_force_n)
        .map(|(x, y)| (x / y - 1.0).abs())
        .fold(0.0, f64::max);
    let ballast = (a.peak_ballast_force_n / b.peak_ballast_force_n - 1.0).abs();
    let per_sleeper = |r: &PassResult| -> Vec<f64> {
        let s = &r.sleepers;
        (0..s.x_m.len())
            .map(|i| s.max_over_axles(&s.peak_ballast_n, i))
            .collect()
    };
    let (sa, sb) = (per_sleeper(fast), per_sleeper(fine));
    assert_eq!(sa.len(), sb.len());
    let largest = sb.iter().copied().fold(0.0, f64::max);
    let sleeper = sa
        .iter()
        .zip(&sb)
        .map(|(x, y)| (x - y).abs() / largest)
        .fold(0.0, f64::max);
    [wheel, ballast, sleeper]
}

fn check(label: &str, track: &str, vehicle: &str, speed_kmh: f64, geometry: &Geometry) -> [f64; 3] {
    let a = pass(track, vehicle, speed_kmh, geometry, fast());
    let b = pass(track, vehicle, speed_kmh, geometry, fine_reference());
    assert!(a.summary.dt_s > b.summary.dt_s, "{label}");
    let d = differences(&a, &b);
    eprintln!(
        "{label}: fast dt {:.1} us, {} steps, fine {:.1} us; wheel {:.3} %, ballast {:.3} %, sleepers {:.3} %",
        a.summary.dt_s * 1e6,
        a.summary.steps,
        b.summary.dt_s * 1e6,
        100.0 * d[0],
        100.0 * d[1],
        100.0 * d[2]
    );
    d
}

fn defects(text: &str, length_m: f64) -> Vec<trackdet::profile::Defect> {
    let mut rng = trackdet::rng::stream(0, &[]);
    DefectSpec::parse(text).unwrap().realise(length_m, &mut rng)
}

#[test]
fn hunt_dipped_weld_at_40_60_100_mph_on_every_shipped_track_within_one_percent() {
    let geometry = Geometry::flat(
        60.0,
        0.1,
        &defects("dipped-weld:angle_mrad=10,length_m=4.5,at_m=30", 60.0),
    );
    let mut failures = Vec::new();
    for track in trackdet::track::builtin_names() {
        for mph in [40.0, 60.0, 100.0] {
            let label = format!("{track} {mph} mph");
            let d = check(
                &label,
                track,
                "hunt-freight-25t",
                mph * 1.609_344,
                &geometry,
            );
            if d.iter().any(|e| *e > TOLERANCE) {
                failures.push(format!("{label}: {d:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn random_profiles_with_welds_for_the_default_traffic_within_one_percent() {
    let spec = ProfileSpec {
        length_m: 150.0,
        dx_m: 0.1,
        band: Band::new(1.0, 70.0).unwrap(),
        vertical: builtin("hunt-vertical"),
        lateral: None,
        defects: vec![
            DefectSpec::parse(
                "periodic-welds:every_m=18.3,angle_mrad_mean=2,angle_mrad_sd=1,length_m=1",
            )
            .unwrap(),
        ],
        amplitudes: Amplitudes::Fixed,
    };
    let mut failures = Vec::new();
    for seed in [1, 2] {
        let geometry = generate(&spec, seed, &[]).unwrap().geometry();
        for (vehicle, speed_kmh) in [
            ("hunt-freight-25t", 96.0),
            ("hunt-freight-25t-worn", 96.0),
            ("passenger-coach-8.5t", 200.0),
        ] {
            let label = format!("seed {seed} {vehicle} {speed_kmh} km/h");
            let d = check(&label, "hunt-standard", vehicle, speed_kmh, &geometry);
            if d.iter().any(|e| *e > TOLERANCE) {
                failures.push(format!("{label}: {d:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn defects_after_long_smooth_stretches_within_one_percent() {
    // The fast path runs coarse steps over the smooth track and must be back at its fine
    // step before each defect: a cusp joint 100 m and a dipped weld 50 m further on (milder
    // for the coach, whose wheels leave the rail there already).
    let mut failures = Vec::new();
    for (track, vehicle, speed_kmh, cusp_mm, weld_mrad) in [
        ("hunt-standard", "hunt-freight-25t", 96.0, 1.0, 10.0),
        ("hunt-no-pads", "hunt-freight-25t-worn", 120.0, 1.0, 10.0),
        ("hunt-standard", "passenger-coach-8.5t", 200.0, 0.3, 4.0),
    ] {
        let mut shapes = defects(
            &format!("cusp:depth_mm={cusp_mm},length_m=0.6,at_m=120"),
            220.0,
        );
        shapes.extend(defects(
            &format!("dipped-weld:angle_mrad={weld_mrad},length_m=1,at_m=170"),
            220.0,
        ));
        let geometry = Geometry::flat(220.0, 0.1, &shapes);
        let label = format!("{track} {vehicle} {speed_kmh} km/h");
        let d = check(&label, track, vehicle, speed_kmh, &geometry);
        if d.iter().any(|e| *e > TOLERANCE) {
            failures.push(format!("{label}: {d:?}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn the_fast_path_takes_coarse_steps_on_smooth_track_and_is_deterministic() {
    // Over smooth track every step after the start transient is a coarse one: far fewer
    // steps than the fine step's uniform grid; with a defect, more, but still fewer.
    let smooth = Geometry::flat(400.0, 0.1, &[]);
    let welded = Geometry::flat(
        400.0,
        0.1,
        &defects(
            "periodic-welds:every_m=18.3,angle_mrad_mean=2,angle_mrad_sd=1,length_m=1",
            400.0,
        ),
    );
    let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
    let uniform = |result: &PassResult| -> f64 {
        let travel = 400.0 - vehicle.rail_model().length_m();
        travel / (96.0 / 3.6 * result.summary.dt_s)
    };
    let a = pass("hunt-standard", "hunt-freight-25t", 96.0, &smooth, fast());
    let b = pass("hunt-standard", "hunt-freight-25t", 96.0, &welded, fast());
    let (ra, rb) = (
        a.summary.steps as f64 / uniform(&a),
        b.summary.steps as f64 / uniform(&b),
    );
    eprintln!("steps over the fine grid's: smooth {ra:.3}, welded {rb:.3}");
    // The implicit contact takes the coarse step to the profile's bound, 8 fine steps here;
    // inside the windows after the welds the graded step grows (0.343 with the fine step
    // all through the ring-down).
    assert!(ra < 0.2 && rb < 0.3 && ra < rb, "{ra} {rb}");
    assert_eq!(
        b,
        pass("hunt-standard", "hunt-freight-25t", 96.0, &welded, fast())
    );
}

#[test]
fn the_reference_integrator_is_todays_step_rule_and_the_fast_step_is_longer() {
    let geometry = Geometry::flat(40.0, 0.1, &[]);
    let reference = Options {
        integrator: Integrator::Reference,
        ..Options::default()
    };
    let a = pass(
        "hunt-standard",
        "hunt-freight-25t",
        96.0,
        &geometry,
        reference,
    );
    let b = pass("hunt-standard", "hunt-freight-25t", 96.0, &geometry, fast());
    // Today's rule: 2π/(20 ω_max), ω_max of the wagon on Hunt's standard track (72.5 µs).
    assert!(
        (a.summary.dt_s * 1e6 - 72.48).abs() < 0.01,
        "{}",
        a.summary.dt_s
    );
    let ratio = 20.0 / trackdet::solver::lumped::FAST_STEPS_PER_PERIOD;
    assert!((b.summary.dt_s / a.summary.dt_s / ratio - 1.0).abs() < 1e-12);
    // Both are deterministic.
    let again = pass("hunt-standard", "hunt-freight-25t", 96.0, &geometry, fast());
    assert_eq!(b, again);
}

#[test]
fn the_integrator_flag_reaches_the_pass() {
    let run = |integrator: &str| -> serde_json::Value {
        let text = common::ok(&[
            "pass",
            "--vehicle",
            "hunt-freight-25t",
            "--track",
            "hunt-standard",
            "--speed-kmh",
            "96",
            "--length-m",
            "40",
            "--integrator",
            integrator,
            "--json",
        ]);
        serde_json::from_str(&text).unwrap()
    };
    let (fast, reference) = (run("fast"), run("reference"));
    let dt = |v: &serde_json::Value| v["dt_s"].as_f64().unwrap();
    let ratio = 20.0 / trackdet::solver::lumped::FAST_STEPS_PER_PERIOD;
    assert!(
        (dt(&fast) / dt(&reference) / ratio - 1.0).abs() < 1e-9,
        "{fast} {reference}"
    );
    let (ok, _, stderr) = common::captured(&[
        "pass",
        "--vehicle",
        "hunt-freight-25t",
        "--track",
        "hunt-standard",
        "--speed-kmh",
        "96",
        "--length-m",
        "40",
        "--integrator",
        "implicit",
    ]);
    assert!(
        !ok && stderr.contains("fast") && stderr.contains("reference"),
        "{stderr}"
    );
}

#[test]
fn the_fast_step_is_no_coarser_than_the_references_on_xiaos_short_shapes() {
    // Xiao's 0.1 m weld shapes at 200 and 300 km/h: every step of the fast path during which
    // a wheel is on a shape is no longer than the reference's (each shape is one event, and
    // the graded step grows only after a wheel has left it).
    for spec in [
        "xiao-cwi:wavelength_m=0.1,depth_mm=0.3,at_m=30",
        "xiao-swi:wavelength_m=0.1,depth_mm=-0.3,at_m=30",
        "xiao-tsi:wavelength_m=0.05,depth_mm=0.3,at_m=30",
    ] {
        let shapes = defects(spec, 60.0);
        let supports: Vec<(f64, f64)> = shapes.iter().map(|d| d.support()).collect();
        let geometry = Geometry::flat(60.0, 0.1, &shapes);
        for speed_kmh in [200.0, 300.0] {
            let histories = Options {
                record_histories: true,
                ..fast()
            };
            let reference = Options {
                integrator: Integrator::Reference,
                ..Options::default()
            };
            let a = pass(
                "xiao-ballasted",
                "xiao-hsr",
                speed_kmh,
                &geometry,
                histories,
            );
            let b = pass(
                "xiao-ballasted",
                "xiao-hsr",
                speed_kmh,
                &geometry,
                reference,
            );
            let h = a.histories.as_ref().unwrap();
            let mut on = 0;
            for i in 1..h.t_s.len() {
                let (from, to) = (h.x_m[i - 1], h.x_m[i]);
                let touches = a.wheel_offsets_m.iter().any(|offset| {
                    supports
                        .iter()
                        .any(|&(s, e)| from - offset <= e && to - offset >= s)
                });
                if touches {
                    on += 1;
                    let step = h.t_s[i] - h.t_s[i - 1];
                    assert!(
                        step <= b.summary.dt_s * (1.0 + 1e-9),
                        "{spec} {speed_kmh} km/h at {from} m: {step} > {}",
                        b.summary.dt_s
                    );
                }
            }
            // The shapes were crossed, and the pass took longer steps elsewhere.
            assert!(on > 10, "{spec} {speed_kmh}: {on}");
            assert!(h.t_s.windows(2).any(|w| w[1] - w[0] > b.summary.dt_s));
        }
    }
}
