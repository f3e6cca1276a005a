//! Issue 11: one km of the default scenario's route (Hunt-vertical irregularity, 1-70 m, with
//! 18.3 m welds) under the 25 t wagon at 96 km/h, lumped against beam and each solver's fast
//! integrator against its reference, CPU time per km measured in the same run ([`per_km`]).
//! Reference cases. Issue 3: a 4-axle vehicle (hunt-freight-25t) over 200 m at 200 km/h on
//! hunt-standard with a dipped weld, for both solvers (beam: Timoshenko and Euler rail). Reports the time of one pass (the
//! prepared part reused, as the deterioration loop does); steps per second and ns per step per
//! DOF follow from `steps` and `dofs` printed once per solver. Issue 7: a lateral pass of wagon
//! A over a 10 mrad kink.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use trackdet::profile::{Amplitudes, DefectSpec, Geometry, ProfileSpec, generate};
use trackdet::psd::{Band, builtin};
use trackdet::solver::lateral::{LateralPass, WheelLoads};
use trackdet::solver::{BeamTheory, Integrator, Options, Solver, SolverKind};
use trackdet::track::Track;
use trackdet::vehicle::Vehicle;

fn reference_case(c: &mut Criterion) {
    let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
    let spec = DefectSpec::parse("dipped-weld:angle_mrad=4,length_m=4.5,at_m=100").unwrap();
    let mut rng = trackdet::rng::stream(0, &[]);
    let geometry = Geometry::flat(200.0, 0.1, &spec.realise(200.0, &mut rng));
    let speed = 200.0 / 3.6;
    let mut group = c.benchmark_group("pass_200m_200kmh");
    group.sample_size(10);
    for (name, kind, beam_theory, integrator) in [
        (
            "lumped",
            SolverKind::Lumped,
            BeamTheory::Timoshenko,
            Integrator::Fast,
        ),
        (
            "beam",
            SolverKind::Beam,
            BeamTheory::Timoshenko,
            Integrator::Fast,
        ),
        (
            "beam-reference",
            SolverKind::Beam,
            BeamTheory::Timoshenko,
            Integrator::Reference,
        ),
        (
            "beam-euler",
            SolverKind::Beam,
            BeamTheory::Euler,
            Integrator::Fast,
        ),
    ] {
        let options = Options {
            beam_theory,
            integrator,
            ..Options::default()
        };
        let solver = Solver::new(kind, Track::load("hunt-standard").unwrap(), options);
        let prepared = solver.prepare(&vehicle, speed, geometry.dx_m()).unwrap();
        let steps = prepared.run(&geometry).unwrap().summary.steps;
        let dofs = prepared.degrees_of_freedom();
        let start = std::time::Instant::now();
        let runs = 3;
        for _ in 0..runs {
            black_box(prepared.run(&geometry).unwrap());
        }
        let seconds = start.elapsed().as_secs_f64() / runs as f64;
        println!(
            "{name}: dt {:.3e} s, {steps} steps, {dofs} DOF, {:.1} ms per pass, {:.3e} steps/s, {:.2} ns/step/DOF",
            prepared.dt_s(),
            1e3 * seconds,
            steps as f64 / seconds,
            1e9 * seconds / (steps as f64 * dofs as f64)
        );
        group.bench_function(name, |b| {
            b.iter(|| black_box(prepared.run(&geometry).unwrap()))
        });
        let start = std::time::Instant::now();
        black_box(solver.prepare(&vehicle, speed, geometry.dx_m()).unwrap());
        println!(
            "{name}: prepare {:.1} ms",
            1e3 * start.elapsed().as_secs_f64()
        );
    }
    group.finish();
}

/// CPU seconds of this thread (Linux schedstat, ns), else wall-clock seconds since `start`: the
/// machine is shared, so CPU time is the honest cost of a pass.
fn cpu_seconds(start: std::time::Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|text| text.split_whitespace().next()?.parse::<f64>().ok())
        .map_or_else(|| start.elapsed().as_secs_f64(), |ns| 1e-9 * ns)
}

/// The least CPU time of `runs` calls of `f`.
fn least_cpu_seconds(runs: usize, mut f: impl FnMut()) -> f64 {
    let start = std::time::Instant::now();
    (0..runs)
        .map(|_| {
            let before = cpu_seconds(start);
            f();
            cpu_seconds(start) - before
        })
        .fold(f64::INFINITY, f64::min)
}

/// Issue 11: CPU seconds per km of the default route for lumped and beam, each with its fast
/// and reference integrator, in one run; the ratios are what the goals are stated in.
fn per_km(_: &mut Criterion) {
    let length_m = 1000.0;
    let spec = ProfileSpec {
        length_m,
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
    let geometry = generate(&spec, 20261214, &[]).unwrap().geometry();
    let vehicle = Vehicle::load("hunt-freight-25t").unwrap();
    let speed = 96.0 / 3.6;
    let mut seconds = std::collections::BTreeMap::new();
    let mut taken = std::collections::BTreeMap::new();
    let mut beam_fine_s = None;
    for (name, kind, integrator) in [
        ("lumped-fast", SolverKind::Lumped, Integrator::Fast),
        (
            "lumped-reference",
            SolverKind::Lumped,
            Integrator::Reference,
        ),
        ("beam-fast", SolverKind::Beam, Integrator::Fast),
        // The fast path on its fine grid (its fine step as a user step: no longer steps).
        ("beam-fast-fine", SolverKind::Beam, Integrator::Fast),
        ("beam-reference", SolverKind::Beam, Integrator::Reference),
    ] {
        let options = Options {
            integrator,
            dt_s: if name == "beam-fast-fine" {
                beam_fine_s
            } else {
                None
            },
            ..Options::default()
        };
        let solver = Solver::new(kind, Track::load("hunt-standard").unwrap(), options);
        let prepared = solver.prepare(&vehicle, speed, geometry.dx_m()).unwrap();
        let mut steps = 0;
        let cpu = least_cpu_seconds(2, || {
            steps = black_box(prepared.run(&geometry).unwrap()).summary.steps;
        });
        let per_km = cpu / (1e-3 * length_m);
        let dofs = prepared.degrees_of_freedom();
        println!(
            "per-km {name}: dt {:.3e} s, {steps} steps, {dofs} DOF, {per_km:.3} CPU s per km, \
             {:.0} ns per step, {:.1} ns per step per DOF",
            prepared.dt_s(),
            1e9 * cpu / steps as f64,
            1e9 * cpu / (steps as f64 * dofs as f64)
        );
        if name == "beam-fast" {
            beam_fine_s = Some(prepared.dt_s());
        }
        seconds.insert(name, per_km);
        taken.insert(name, steps as f64);
    }
    println!(
        "per-km beam-fast variable step: {:.3} of its fine grid's steps, {:.2}x faster than on \
         its fine grid",
        taken["beam-fast"] / taken["beam-fast-fine"],
        seconds["beam-fast-fine"] / seconds["beam-fast"],
    );
    println!(
        "per-km beam-fast / lumped-fast {:.2}, beam-fast / lumped-reference {:.2}; speed-up over \
         the reference integrator: beam {:.2}x, lumped {:.2}x (0.1.0, issue 11: beam 3.1 s, \
         lumped 0.34 s per km)",
        seconds["beam-fast"] / seconds["lumped-fast"],
        seconds["beam-fast"] / seconds["lumped-reference"],
        seconds["beam-reference"] / seconds["beam-fast"],
        seconds["lumped-reference"] / seconds["lumped-fast"],
    );
    println!(
        "per-km goal 2 (beam no dearer than 0.1.0's lumped pass, 0.34 s per km): beam-fast is \
         {:.1}x that",
        seconds["beam-fast"] / 0.34
    );
}

/// Lateral pass of Hunt's wagon A over a 10 mrad kink on 100 m at 40 mph (the kink case of
/// issue 7), static wheel loads.
fn lateral_kink(c: &mut Criterion) {
    let vehicle = Vehicle::load("hunt-wagon-a").unwrap();
    let track = Track::load("hunt-standard").unwrap();
    let spec = DefectSpec::parse("lateral-kink:at_m=50,angle_mrad=10").unwrap();
    let mut rng = trackdet::rng::stream(0, &[]);
    let geometry = Geometry::flat(110.0, 0.1, &spec.realise(110.0, &mut rng));
    let pass = LateralPass::new(&vehicle, &track, 17.88, None, false).unwrap();
    let loads = WheelLoads::constant(85.3e3);
    let steps = pass.run(&geometry, &loads, 10.0, 110.0).unwrap().steps;
    let start = std::time::Instant::now();
    black_box(pass.run(&geometry, &loads, 10.0, 110.0).unwrap());
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "lateral: dt {:.3e} s, {steps} steps, {:.2} ms per pass, {:.3e} steps/s",
        pass.dt_s(),
        1e3 * seconds,
        steps as f64 / seconds
    );
    let mut group = c.benchmark_group("lateral_kink_100m_40mph");
    group.sample_size(20);
    group.bench_function("wagon-a", |b| {
        b.iter(|| black_box(pass.run(&geometry, &loads, 10.0, 110.0).unwrap()))
    });
    group.finish();
}

// No plots: plotters is built with embedded-font text only (ab_glyph), and criterion's
// charts ask for a system font.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = per_km, reference_case, lateral_kink
}
criterion_main!(benches);
