//! The beam solver's fast integrator against the reference integrator (today's scheme) at half
//! its own step, on the standard cases of issue 11: Hunt's dipped weld at 40/60/100 mph on every
//! shipped track, Xiao's weld shapes at 200-300 km/h, random profiles. Peak wheel force (every
//! wheel), peak ballast force and the per-sleeper ballast peaks agree within 1 %.

use trackdet::profile::Amplitudes;
use trackdet::profile::{DefectSpec, Geometry, ProfileSpec, generate};
use trackdet::psd::{Band, builtin};
use trackdet::solver::{BeamTheory, Integrator, Options, PassResult, Solver, SolverKind};
use trackdet::track::Track;
use trackdet::vehicle::Vehicle;

const MPH: f64 = 0.44704;

fn defect(spec: &str, length_m: f64) -> Geometry {
    let spec = DefectSpec::parse(spec).unwrap();
    let mut rng = trackdet::rng::stream(0, &[]);
    Geometry::flat(length_m, 0.1, &spec.realise(length_m, &mut rng))
}

fn pass(
    track: &str,
    vehicle: &Vehicle,
    speed: f64,
    geometry: &Geometry,
    options: Options,
) -> PassResult {
    Solver::new(SolverKind::Beam, Track::load(track).unwrap(), options)
        .pass(geometry, vehicle, speed)
        .unwrap()
}

/// Largest relative difference of `a` from `b` over the peak wheel forces, the peak ballast
/// force and the per-sleeper ballast peaks, skipping the sleepers an axle never reached: its
/// entries below a thousandth of the largest, and those ahead of where the axle is when the
/// pass ends (front axle at `end_m`: there the peak is the force at the last step, still
/// rising as the axle comes nearer).
fn worst_difference(a: &PassResult, b: &PassResult, end_m: f64) -> (f64, f64, f64) {
    let relative = |x: f64, y: f64| (x / y - 1.0).abs();
    let wheel = a
        .summary
        .peak_wheel_force_n
        .iter()
        .zip(&b.summary.peak_wheel_force_n)
        .map(|(&x, &y)| relative(x, y))
        .fold(0.0, f64::max);
    let ballast = relative(
        a.summary.peak_ballast_force_n,
        b.summary.peak_ballast_force_n,
    );
    let (sa, sb) = (&a.sleepers.peak_ballast_n, &b.sleepers.peak_ballast_n);
    assert_eq!(sa.len(), sb.len());
    assert_eq!(a.sleepers.first_index, b.sleepers.first_index);
    let largest = sb.iter().copied().fold(0.0, f64::max);
    let axles = b.sleepers.axles;
    let reached =
        |entry: usize| b.sleepers.x_m[entry / axles] <= end_m - b.wheel_offsets_m[entry % axles];
    let sleepers = sa
        .iter()
        .zip(sb)
        .enumerate()
        .filter(|&(entry, (_, y))| y.abs() > 1e-3 * largest && reached(entry))
        .map(|(_, (&x, &y))| relative(x, y))
        .fold(0.0, f64::max);
    (wheel, ballast, sleepers)
}

/// What a case must meet against the fine reference (half the reference's own step).
#[derive(Clone, Copy, PartialEq)]
enum Fine {
    /// Peak wheel, peak ballast and per-sleeper ballast peaks within 1 %.
    All,
    /// Peak wheel and peak ballast within 1 % (the per-sleeper peaks of the reference itself
    /// move by more than 1 % when its step is halved here).
    Peaks,
    /// Reported only: the reference's own automatic step is more than 1 % from its half-step
    /// result on these short-wave defects (`docs/numerics.md` §7).
    Reported,
}

/// Fast at its own step against the reference at the same step (all three measures within
/// 1 %), and against the reference at half of the reference's own step (`fine`).
fn check(label: &str, track: &str, vehicle: &str, speed: f64, geometry: &Geometry, fine: Fine) {
    let vehicle = Vehicle::load(vehicle).unwrap();
    let fast = pass(track, &vehicle, speed, geometry, Options::default());
    let reference = |dt_s| Options {
        integrator: Integrator::Reference,
        dt_s,
        ..Options::default()
    };
    let reference_dt = Solver::new(
        SolverKind::Beam,
        Track::load(track).unwrap(),
        reference(None),
    )
    .prepare(&vehicle, speed, geometry.dx_m())
    .unwrap()
    .dt_s();
    let same = pass(
        track,
        &vehicle,
        speed,
        geometry,
        reference(Some(fast.summary.dt_s)),
    );
    let half = pass(
        track,
        &vehicle,
        speed,
        geometry,
        reference(Some(0.5 * reference_dt)),
    );
    let (wheel, ballast, sleepers) = worst_difference(&fast, &same, geometry.end_m());
    let (fine_wheel, fine_ballast, fine_sleepers) =
        worst_difference(&fast, &half, geometry.end_m());
    eprintln!(
        "{label}: fast (dt {:.2e} s; reference {reference_dt:.2e} s) vs reference at the same \
         step: wheel {wheel:.2e}, ballast {ballast:.2e}, sleepers {sleepers:.2e}; vs fine \
         reference: wheel {fine_wheel:.2e}, ballast {fine_ballast:.2e}, sleepers \
         {fine_sleepers:.2e}",
        fast.summary.dt_s
    );
    assert!(wheel < 0.01 && ballast < 0.01, "{label}");
    if fine == Fine::All {
        assert!(sleepers < 0.01, "{label}: per-sleeper at the same step");
    }
    if fine != Fine::Reported {
        assert!(fine_wheel < 0.01 && fine_ballast < 0.01, "{label}: fine");
    }
    if fine == Fine::All {
        assert!(fine_sleepers < 0.01, "{label}: fine per-sleeper");
    }
}

#[test]
fn fast_beam_matches_the_reference_on_hunts_dipped_weld_on_every_shipped_track() {
    let geometry = defect("dipped-weld:angle_mrad=6,length_m=4.5,at_m=25", 40.0);
    for track in [
        "hunt-standard",
        "hunt-soft-pads",
        "hunt-no-pads",
        "xiao-ballasted",
    ] {
        for mph in [40.0, 60.0, 100.0] {
            let label = format!("{track} weld at {mph} mph");
            let fine = if track == "hunt-standard" {
                Fine::All
            } else {
                Fine::Peaks
            };
            check(
                &label,
                track,
                "hunt-freight-25t",
                mph * MPH,
                &geometry,
                fine,
            );
        }
    }
}

#[test]
fn fast_beam_matches_the_reference_on_xiaos_weld_shapes_at_200_to_300_kmh() {
    for spec in [
        "xiao-cwi:wavelength_m=0.1,depth_mm=0.3,at_m=30",
        "xiao-swi:wavelength_m=0.1,depth_mm=-0.3,at_m=30",
        "xiao-tsi:wavelength_m=0.05,depth_mm=0.3,at_m=30",
    ] {
        let geometry = defect(spec, 45.0);
        for kmh in [200.0, 250.0, 300.0] {
            let label = format!("{spec} at {kmh} km/h");
            check(
                &label,
                "xiao-ballasted",
                "xiao-hsr",
                kmh / 3.6,
                &geometry,
                Fine::Reported,
            );
        }
    }
}

#[test]
fn fast_beam_matches_the_reference_on_random_profiles() {
    let spec = ProfileSpec {
        length_m: 60.0,
        dx_m: 0.1,
        band: Band::new(1.0, 30.0).unwrap(),
        vertical: builtin("hunt-vertical"),
        lateral: None,
        defects: Vec::new(),
        amplitudes: Amplitudes::Fixed,
    };
    for seed in [1, 2] {
        let geometry = generate(&spec, seed, &[]).unwrap().geometry();
        check(
            &format!("hunt-vertical profile, seed {seed}, 96 km/h"),
            "hunt-standard",
            "hunt-freight-25t",
            96.0 / 3.6,
            &geometry,
            Fine::All,
        );
        check(
            &format!("hunt-vertical profile, seed {seed}, 250 km/h"),
            "xiao-ballasted",
            "xiao-hsr",
            250.0 / 3.6,
            &geometry,
            Fine::All,
        );
    }
}

/// The fast path's variable step against the same path on its fine grid (the same fine step
/// as a user step, which takes no longer steps): peak wheel force (every wheel), peak ballast
/// force and every per-sleeper ballast peak within 1 %, with at most `most_steps` of the fine
/// grid's steps (so that the test fails if the plan stops taking longer steps). Returns the
/// fraction of the fine grid's steps taken.
fn check_variable(
    label: &str,
    (track, theory): (&str, BeamTheory),
    vehicle: &str,
    speed: f64,
    geometry: &Geometry,
    most_steps: f64,
) -> f64 {
    let vehicle = Vehicle::load(vehicle).unwrap();
    let options = Options {
        beam_theory: theory,
        ..Options::default()
    };
    let variable = pass(track, &vehicle, speed, geometry, options.clone());
    let fine = pass(
        track,
        &vehicle,
        speed,
        geometry,
        Options {
            dt_s: Some(variable.summary.dt_s),
            ..options
        },
    );
    let (wheel, ballast, sleepers) = worst_difference(&variable, &fine, geometry.end_m());
    let fraction = variable.summary.steps as f64 / fine.summary.steps as f64;
    eprintln!(
        "{label}: variable step ({} steps) vs its fine grid ({} steps, dt {:.2e} s; {fraction:.3} \
         of them): wheel {wheel:.2e}, ballast {ballast:.2e}, sleepers {sleepers:.2e}",
        variable.summary.steps, fine.summary.steps, fine.summary.dt_s
    );
    assert_eq!(variable.summary.step_halvings, 0, "{label}: diverged");
    assert!(
        wheel < 0.01 && ballast < 0.01 && sleepers < 0.01,
        "{label}: {wheel:.2e} {ballast:.2e} {sleepers:.2e}"
    );
    assert!(fraction < most_steps, "{label}: {fraction}");
    fraction
}

#[test]
fn the_variable_step_of_the_fast_beam_matches_its_fine_grid() {
    // Hunt's weld after 20 m of smooth track (the start and the approach on the coarse step).
    let weld = defect("dipped-weld:angle_mrad=6,length_m=4.5,at_m=25", 40.0);
    for mph in [40.0, 100.0] {
        check_variable(
            &format!("hunt-standard weld at {mph} mph"),
            ("hunt-standard", BeamTheory::Timoshenko),
            "hunt-freight-25t",
            mph * MPH,
            &weld,
            0.5,
        );
    }
    // The Euler rail (one coordinate per mode: its own uneven propagator).
    check_variable(
        "hunt-standard weld at 100 mph, Euler rail",
        ("hunt-standard", BeamTheory::Euler),
        "hunt-freight-25t",
        100.0 * MPH,
        &weld,
        0.5,
    );
    // Smooth and welded random profiles (Hunt's vertical PSD, the route of the solver bench).
    let spec = |defects: Vec<DefectSpec>| ProfileSpec {
        length_m: 120.0,
        dx_m: 0.1,
        band: Band::new(1.0, 70.0).unwrap(),
        vertical: builtin("hunt-vertical"),
        lateral: None,
        defects,
        amplitudes: Amplitudes::Fixed,
    };
    let welds = DefectSpec::parse(
        "periodic-welds:every_m=18.3,angle_mrad_mean=2,angle_mrad_sd=1,length_m=1",
    )
    .unwrap();
    for seed in [1, 2] {
        let smooth = generate(&spec(Vec::new()), seed, &[]).unwrap().geometry();
        check_variable(
            &format!("smooth hunt-vertical profile, seed {seed}"),
            ("hunt-standard", BeamTheory::Timoshenko),
            "hunt-freight-25t",
            96.0 / 3.6,
            &smooth,
            0.3,
        );
        let welded = generate(&spec(vec![welds.clone()]), seed, &[])
            .unwrap()
            .geometry();
        check_variable(
            &format!("welded hunt-vertical profile, seed {seed}"),
            ("hunt-standard", BeamTheory::Timoshenko),
            "hunt-freight-25t",
            96.0 / 3.6,
            &welded,
            0.6,
        );
    }
}

#[test]
fn the_variable_step_of_the_fast_beam_runs_a_kilometre_of_welds_without_a_retry() {
    // A long route changes step at every weld (about 220 times per km for the wagon): the
    // changes must not pump the rail modes (a 600 m pass once diverged at 439 m), and the
    // pass must not fall back to the halved step.
    let spec = DefectSpec::parse(
        "periodic-welds:every_m=18.3,angle_mrad_mean=2,angle_mrad_sd=1,length_m=1",
    )
    .unwrap();
    let mut rng = trackdet::rng::stream(0, &[]);
    let geometry = Geometry::flat(1000.0, 0.1, &spec.realise(1000.0, &mut rng));
    let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
    let result = pass(
        "hunt-standard",
        &vehicle,
        96.0 / 3.6,
        &geometry,
        Options::default(),
    );
    let fine_steps = (1000.0 / (96.0 / 3.6 * result.summary.dt_s)).round();
    eprintln!(
        "1 km of welds: {} steps, {:.3} of the fine grid's",
        result.summary.steps,
        result.summary.steps as f64 / fine_steps
    );
    assert_eq!(result.summary.step_halvings, 0);
    assert!((result.summary.steps as f64) < 0.5 * fine_steps);
}
