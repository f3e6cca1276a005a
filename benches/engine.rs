//! Engine cost of the default scenario, fast and reference integrators side by side in one run
//! (issue 11): CPU-seconds per unit of work, one unit being 1 km of route x 1 cycle x 1 vehicle
//! type x 1 item (a realisation of a policy: profile synthesis, every pass of every cycle,
//! settlement, tamping, indices), the speed-up, and the extrapolated time of a network-scale
//! forecast; and the fast integrator with the reference force updates after work (over the whole
//! route, `route.force_updates = "full"`) and with a pass after every re-sizing of a tamped
//! section (`"local-passes"`) against the local ones; and every reference at once (the
//! reference integrator with whole-route updates), the fast path's total speed-up in the same
//! run. A plain harness (no criterion):
//! the figures are what is printed.
//!
//! CPU time is the thread's own (Linux `/proc/thread-self/schedstat`), so other processes on a
//! shared machine do not inflate it; elsewhere the wall clock stands in for it.

use std::hint::black_box;
use std::time::Instant;

use trackdet::deterioration::ForceUpdates;
use trackdet::engine::{Item, plan};
use trackdet::scenario::Scenario;
use trackdet::solver::Integrator;

/// The network-scale forecast of issue 11: 10 km x 1000 realisations x 3 policies x 30 years
/// in 2-year cycles, 2 vehicle types, on 2 cores.
const NETWORK_KM: f64 = 10.0;
const NETWORK_ITEMS: f64 = 1000.0 * 3.0;
const NETWORK_CYCLES: f64 = 30.0 / 2.0;
const NETWORK_VEHICLE_TYPES: f64 = 2.0;
const NETWORK_CORES: f64 = 2.0;

/// Realisations of each policy measured per integrator.
const REALISATIONS: u64 = 2;

/// CPU time of this thread (s), or wall-clock time where it cannot be read.
fn cpu_s(wall: &Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|text| text.split_whitespace().next()?.parse::<f64>().ok())
        .map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns * 1e-9)
}

/// CPU-seconds per (km x cycle x vehicle type x item) of the default scenario.
fn cost_per_unit(integrator: Integrator, updates: ForceUpdates) -> f64 {
    let (mut scenario, _) = Scenario::example("default").unwrap();
    scenario.route.integrator = integrator;
    scenario.route.force_updates = updates;
    let km = scenario.route.length_m / 1000.0;
    let plan = plan(scenario, "default").unwrap();
    let wall = Instant::now();
    let mut units = 0.0;
    let start = cpu_s(&wall);
    for (policy, spec) in plan.policies.iter().enumerate() {
        for realisation in 0..REALISATIONS {
            black_box(plan.run_item(Item {
                policy,
                realisation,
            }))
            .unwrap();
            units += km * spec.cycles as f64 * spec.traffic.len() as f64;
        }
    }
    (cpu_s(&wall) - start) / units
}

fn main() {
    // `cargo bench` passes --bench; filters are not used by this harness.
    println!(
        "default scenario (scenarios/default.toml), {REALISATIONS} realisations of each policy, \
         one thread"
    );
    let all_references = cost_per_unit(Integrator::Reference, ForceUpdates::Full);
    let reference = cost_per_unit(Integrator::Reference, ForceUpdates::Local);
    let fast = cost_per_unit(Integrator::Fast, ForceUpdates::Local);
    let full_updates = cost_per_unit(Integrator::Fast, ForceUpdates::Full);
    let resizing_passes = cost_per_unit(Integrator::Fast, ForceUpdates::LocalPasses);
    let units = NETWORK_KM * NETWORK_ITEMS * NETWORK_CYCLES * NETWORK_VEHICLE_TYPES;
    let hours = |per_unit: f64| per_unit * units / NETWORK_CORES / 3600.0;
    println!("CPU-seconds per (km x cycle x vehicle type x item):");
    println!("  reference integrator: {reference:.4} s");
    println!("  fast integrator:      {fast:.4} s");
    println!("  speed-up:             {:.2}x", reference / fast);
    println!("  fast, full force updates after work: {full_updates:.4} s");
    println!(
        "  local force updates' speed-up:       {:.2}x",
        full_updates / fast
    );
    println!("  fast, a pass after every re-sizing (local-passes): {resizing_passes:.4} s");
    println!(
        "  extrapolated last re-sizing's speed-up: {:.2}x",
        resizing_passes / fast
    );
    println!("  every reference (reference integrator, full force updates): {all_references:.4} s");
    println!(
        "  the fast path's speed-up over every reference: {:.2}x",
        all_references / fast
    );
    println!(
        "network scale (10 km x 1000 realisations x 3 policies x 30 years in 2-year cycles, \
         2 vehicle types, 2 cores): every reference {:.1} h, reference integrator {:.1} h, fast {:.1} h",
        hours(all_references),
        hours(reference),
        hours(fast)
    );
}
