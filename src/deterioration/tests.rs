use super::*;
use crate::profile::{Amplitudes, DefectSpec, ProfileSpec, generate};
use crate::settlement::{BrLateral, SettlementLaw, Shenton};
use crate::solver::{Options, SolverKind};
use crate::track::Track;

fn flat_profile(length_m: f64, defects: &[&str]) -> Profile {
    let spec = ProfileSpec {
        length_m,
        dx_m: 0.1,
        band: Band::new(1.0, 70.0).unwrap(),
        vertical: None,
        lateral: None,
        defects: defects
            .iter()
            .map(|d| DefectSpec::parse(d).unwrap())
            .collect(),
        amplitudes: Amplitudes::Fixed,
    };
    generate(&spec, 1, &[]).unwrap()
}

fn settings(cycles: usize, feedback: bool) -> Settings {
    Settings {
        cycles,
        feedback,
        section_m: 20.0,
        section_pieces: Vec::new(),
        law: Law::Shenton(Shenton::new(1.1).unwrap()),
        settlement_scale: 1.0,
        maintenance: None,
        variability: Variability::default(),
        years_per_cycle: 0.0,
        keep_profiles: false,
        run_in_m: 40.0,
        limits: Default::default(),
        lateral: None,
        stretches: Vec::new(),
        replay: Vec::new(),
        force_updates: ForceUpdates::Local,
    }
}

fn solver(track: &str) -> Solver {
    Solver::new(
        SolverKind::Lumped,
        Track::load(track).unwrap(),
        Options::default(),
    )
}

fn wagon(vehicles: f64) -> Vec<Traffic> {
    vec![Traffic {
        vehicle: Vehicle::load("hunt-freight-25t").unwrap(),
        speed_m_s: 26.8,
        vehicles_per_cycle: vehicles,
    }]
}

#[test]
fn flat_track_settles_uniformly_by_the_law() {
    let profile = flat_profile(60.0, &[]);
    let mut rng = crate::rng::stream(1, &["test".into()]);
    let outcome = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(200_000.0),
        &settings(1, true),
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    // Shenton eq. 5.1 at the static 25 t axle load and 800 000 axle passes, evaluated here.
    let n: f64 = 800_000.0;
    let expected_mm = 1.1 * (25.0 / 20.0) * (0.69 * n.powf(0.2) + 2.7e-6 * n);
    for s in &outcome.sleeper_settlement_m {
        assert!(
            (1e3 * s / expected_mm - 1.0).abs() < 0.01,
            "{} mm vs {expected_mm} mm",
            1e3 * s
        );
    }
}

#[test]
fn the_settlement_scale_multiplies_every_sleepers_settlement() {
    // Flat track settles uniformly, so its forces stay those of the flat track and the
    // scaled run's settlement is exactly the scale times the law's.
    let profile = flat_profile(60.0, &[]);
    let rng = crate::rng::stream(1, &["test".into()]);
    let run_with = |scale: f64| {
        let settings = Settings {
            settlement_scale: scale,
            ..settings(2, true)
        };
        run(
            &profile,
            &solver("hunt-standard"),
            &wagon(100_000.0),
            &settings,
            &mut rng.clone(),
            &mut rng.clone(),
        )
        .unwrap()
    };
    let (unit, scaled) = (run_with(1.0), run_with(2.5));
    for (a, b) in unit
        .sleeper_settlement_m
        .iter()
        .zip(&scaled.sleeper_settlement_m)
    {
        assert!(*a > 0.0 && (b / a - 2.5).abs() < 1e-6, "{a} m, {b} m");
    }
    let refused = Settings {
        settlement_scale: 0.0,
        ..settings(1, true)
    };
    let message = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(1.0),
        &refused,
        &mut rng.clone(),
        &mut rng.clone(),
    )
    .unwrap_err()
    .to_string();
    assert!(message.contains("settlement_scale"), "{message}");
}

#[test]
fn a_dipped_weld_deepens_and_the_sd_grows_with_traffic() {
    let profile = flat_profile(80.0, &["dipped-weld:angle_mrad=10,length_m=4.5,at_m=40"]);
    let mut rng = crate::rng::stream(1, &["test".into()]);
    let mut s = settings(4, true);
    s.section_m = 80.0;
    let outcome = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(50_000.0),
        &s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    let sd: Vec<f64> = outcome.rows.iter().map(|r| r.quality.sd_d1_m).collect();
    assert!(sd.windows(2).all(|w| w[1] > w[0]), "{sd:?}");
    // The settlement is largest near the weld and the final dip is deeper than the weld's 11.25 mm.
    let (x, settlement) = (&outcome.sleeper_x_m, &outcome.sleeper_settlement_m);
    let worst = (0..x.len())
        .max_by(|&a, &b| settlement[a].total_cmp(&settlement[b]))
        .unwrap();
    assert!(
        (x[worst] - 40.0).abs() < 3.0,
        "worst settlement at {} m",
        x[worst]
    );
    let last = outcome.snapshots.last().unwrap();
    let minimum = last.vertical_m.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    let far = 1e3 * settlement[0];
    assert!(-1e3 * minimum > 11.25 + far, "{} mm", -1e3 * minimum);
}

#[test]
fn one_cycle_with_feedback_equals_the_one_shot_procedure() {
    let profile = flat_profile(60.0, &["cusp:depth_mm=3,length_m=1,at_m=30"]);
    let mut rng = crate::rng::stream(1, &["a".into()]);
    let a = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(10_000.0),
        &settings(1, true),
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    let mut rng = crate::rng::stream(1, &["a".into()]);
    let b = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(10_000.0),
        &settings(1, false),
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    assert_eq!(a, b);
}

#[test]
fn without_feedback_the_traffic_may_be_split_into_cycles() {
    let profile = flat_profile(60.0, &["cusp:depth_mm=3,length_m=1,at_m=30"]);
    let mut rng = crate::rng::stream(1, &["a".into()]);
    let one = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(100_000.0),
        &settings(1, false),
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    let mut rng = crate::rng::stream(1, &["a".into()]);
    let ten = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(10_000.0),
        &settings(10, false),
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    for (a, b) in one
        .sleeper_settlement_m
        .iter()
        .zip(&ten.sleeper_settlement_m)
    {
        assert!((a - b).abs() < 1e-9 * a.abs().max(1e-6), "{a} vs {b}");
    }
}

#[test]
fn initial_voids_lower_their_sleepers_and_roughen_the_track() {
    let profile = flat_profile(200.0, &[]);
    let mut s = settings(1, true);
    s.section_m = 200.0;
    s.variability.void_fraction = 0.2;
    s.variability.void_depth_m = 0.002;
    s.limits.alert_m = Some(0.0002);
    let mut rng = crate::rng::stream(4, &["voids".into()]);
    let outcome = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(1000.0),
        &s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    let initial = &outcome.rows[0];
    assert!(initial.quality.sd_d1_m > 5e-5, "{initial:?}");
    assert!(initial.quality.alert_exceedances > 0);
    // About a fifth of the sleepers start 2 mm low (they count as settled by the void depth).
    let voided = outcome
        .sleeper_settlement_m
        .iter()
        .filter(|&&v| {
            v > 0.0019
                + outcome
                    .sleeper_settlement_m
                    .iter()
                    .cloned()
                    .fold(f64::INFINITY, f64::min)
        })
        .count();
    let share = voided as f64 / outcome.sleeper_settlement_m.len() as f64;
    assert!((share - 0.2).abs() < 0.08, "{share}");
}

#[test]
fn deflection_laws_see_the_static_deflection_and_lateral_laws_are_refused() {
    let profile = flat_profile(60.0, &[]);
    let mut s = settings(1, true);
    s.law = toml::from_str("law = \"guerin\"\nalpha_mm_per_cycle = 1e-3\nbeta = 1.0\n").unwrap();
    let mut rng = crate::rng::stream(1, &["g".into()]);
    let outcome = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(1000.0),
        &s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap();
    // Guérin: de/dN = alpha y_e^beta. Flat track, beta = 1: settlement = alpha y_static N with
    // y_static = static rail-seat force / seat stiffness (pad and ballast in series), evaluated here.
    let track = Track::load("hunt-standard").unwrap();
    let seat_stiffness = track.series_foundation_n_per_m2() * track.spacing_m();
    assert!(outcome.sleeper_settlement_m.iter().all(|&v| v > 0.0));
    // Rail-seat force under one 25 t wheel: the Hetényi share beta l / 2 of the wheel load.
    let beta = (track.series_foundation_n_per_m2()
        / (4.0 * track.data.rail.bending_stiffness_n_m2))
        .powf(0.25);
    let static_seat_force = 122_625.0 * beta * track.spacing_m() / 2.0;
    let expected_mm = 1e-3 * (1e3 * static_seat_force / seat_stiffness) * 4000.0;
    let got_mm = 1e3 * outcome.sleeper_settlement_m[40];
    assert!(
        (got_mm / expected_mm - 1.0).abs() < 0.05,
        "{got_mm} vs {expected_mm}"
    );
    s.law = toml::from_str("law = \"br-lateral\"\n").unwrap();
    let error = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(1.0),
        &s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap_err();
    assert!(error.to_string().contains("lateral"), "{error}");
}

fn lateral_wagon(name: &str, vehicles: f64) -> Vec<Traffic> {
    vec![Traffic {
        vehicle: Vehicle::load(name).unwrap(),
        speed_m_s: 17.9,
        vehicles_per_cycle: vehicles,
    }]
}

fn lateral_settings(cycles: usize, feedback: bool) -> Settings {
    let mut s = settings(cycles, feedback);
    s.section_m = 40.0;
    s.lateral = Some(LateralSettings {
        cov: 0.0,
        ..LateralSettings::default()
    });
    s
}

fn lateral_run(profile: &Profile, s: &Settings, vehicles: f64) -> Outcome {
    let mut rng = crate::rng::stream(1, &["test".into()]);
    run(
        profile,
        &solver("hunt-standard"),
        &lateral_wagon("hunt-wagon-a", vehicles),
        s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap()
}

#[test]
fn straight_track_without_lateral_force_does_not_shift() {
    let outcome = lateral_run(
        &flat_profile(80.0, &[]),
        &lateral_settings(2, true),
        50_000.0,
    );
    assert!(!outcome.sleeper_lateral_shift_m.is_empty());
    for shift in &outcome.sleeper_lateral_shift_m {
        assert!(shift.abs() < 1e-9, "{shift}");
    }
    let row = outcome.rows.last().unwrap().lateral.unwrap();
    assert!(row.sd_shift_m < 1e-9 && row.peak_ratio < 1e-6);
}

#[test]
fn a_kink_shifts_the_track_outwards_and_the_shift_grows_with_traffic() {
    let profile = flat_profile(80.0, &["lateral-kink:at_m=40,angle_mrad=10"]);
    let outcome = lateral_run(&profile, &lateral_settings(3, true), 50_000.0);
    let (x, shift) = (&outcome.sleeper_x_m, &outcome.sleeper_lateral_shift_m);
    let worst = (0..x.len())
        .max_by(|&a, &b| shift[a].abs().total_cmp(&shift[b].abs()))
        .unwrap();
    assert!(
        (38.0..48.0).contains(&x[worst]),
        "largest shift at {} m",
        x[worst]
    );
    // The track turns left at the kink; the vehicle pushes it to the right (negative).
    assert!(shift[worst] < -1e-4, "{} m", shift[worst]);
    let at_kink: Vec<f64> = outcome
        .rows
        .iter()
        .filter(|r| r.section == 1)
        .map(|r| r.lateral.unwrap().max_shift_m)
        .collect();
    assert!(at_kink.windows(2).all(|w| w[1] > w[0]), "{at_kink:?}");
}

#[test]
fn lateral_shift_without_feedback_does_not_depend_on_the_cycle_split() {
    // D = Σ N B^(s r/e) is additive, so the excess shift after the same traffic in 1 or 5
    // cycles is the same when the forces are held (Hunt's one-shot procedure).
    let profile = flat_profile(80.0, &["lateral-kink:at_m=40,angle_mrad=10"]);
    let one = lateral_run(&profile, &lateral_settings(1, false), 100_000.0);
    let five = lateral_run(&profile, &lateral_settings(5, false), 20_000.0);
    for (a, b) in one
        .sleeper_lateral_shift_m
        .iter()
        .zip(&five.sleeper_lateral_shift_m)
    {
        assert!((a - b).abs() < 1e-9 * (1.0 + a.abs() * 1e3), "{a} vs {b}");
    }
    // And it follows the closed form C (B^(s r) − 1) N^e at the worst sleeper's ratio.
    let law = BrLateral::default();
    let row = one
        .rows
        .iter()
        .filter(|r| r.cycle == 1)
        .map(|r| r.lateral.unwrap());
    let ratio = row.map(|r| r.peak_ratio).fold(0.0, f64::max);
    let axles = 2.0 * 100_000.0;
    let bound_mm = law.shift_mm(ratio, axles) - law.shift_mm(0.0, axles);
    let worst_mm = one
        .sleeper_lateral_shift_m
        .iter()
        .fold(0.0, |m: f64, v| m.max(v.abs()))
        * 1e3;
    // Each axle has its own ratio, so the worst sleeper is at most the bound at the worst ratio.
    assert!(
        worst_mm <= bound_mm * (1.0 + 1e-9),
        "{worst_mm} > {bound_mm}"
    );
    assert!(worst_mm > 0.3 * bound_mm, "{worst_mm} vs {bound_mm}");
}

/// Mean settlement of the sleepers of a flat 80 m route run by wagon A at 17.9 m/s, one
/// cycle, on `curves` (straight if empty).
fn curved_settlement(curves: Layout) -> f64 {
    let mut s = lateral_settings(1, true);
    s.lateral.as_mut().unwrap().curves = curves;
    let outcome = lateral_run(&flat_profile(80.0, &[]), &s, 50_000.0);
    let settled = &outcome.sleeper_settlement_m;
    settled.iter().sum::<f64>() / settled.len() as f64
}

#[test]
fn in_a_curve_the_vertical_side_settles_the_loaded_rail_by_the_law() {
    use crate::track::curves::Curve;
    let vehicle = Vehicle::load("hunt-wagon-a").unwrap();
    let data = vehicle.lateral.clone().unwrap();
    let (m_b, m_w) = (vehicle.body_mass_kg.unwrap(), vehicle.wheelset_mass_kg);
    let (g, v) = (9.81, 17.9);
    let q0 = 0.5 * (0.5 * m_b + m_w) * g;
    let over = |radius: f64, cant: f64| {
        let layout = Layout::single(-1.0, 81.0, Curve::new(radius, cant, 0.0)).unwrap();
        curved_settlement(layout)
    };
    let straight = curved_settlement(Layout::default());
    assert!(straight > 0.0);
    // At the balancing speed (v² k = g tan φ) both rails carry n Q_0 with n = 1/cos φ, and
    // Shenton's settlement is linear in the load.
    let phi = (0.1_f64 / 1.5).asin();
    let balancing = over(v * v / (g * phi.tan()), 0.1);
    assert!(
        (balancing / straight - 1.0 / phi.cos()).abs() < 1e-6,
        "{balancing} m against {straight} m / cos φ"
    );
    // With cant deficiency (R 400 m, no cant: a_q = v²/R) the outer rail carries Q_0 + ΔQ,
    // ΔQ = (m_b/2 h_cg + m_w r_0) a_q / (2 l_0), and settles by (Q_0 + ΔQ)/Q_0 more.
    let a_q = v * v / 400.0;
    let transfer = (0.5 * m_b * data.body_cg_height_m + m_w * data.wheel_radius_m) * a_q
        / (2.0 * data.semi_gauge_m);
    let deficient = over(-400.0, 0.0);
    let expected = (q0 + transfer) / q0;
    assert!(expected > 1.05, "{expected}");
    assert!(
        (deficient / straight - expected).abs() < 1e-6,
        "{deficient} m against {straight} m x {expected}"
    );
}

#[test]
fn with_mixed_traffic_the_vertical_side_stands_for_the_rail_most_transfer_goes_to() {
    use crate::track::curves::Curve;
    // R 500 m with 100 mm of cant: 25 m/s runs with a_q = +0.59 m/s² (deficiency), 11.1 m/s
    // with -0.41 m/s² (excess); the transfer is proportional to a_q (same wagon).
    let curves = Layout::single(0.0, 10.0, Curve::new(500.0, 0.1, 0.0)).unwrap();
    let sleepers = |limit: Option<f64>| Sleepers {
        x_m: vec![5.0, 20.0],
        base_m: vec![0.0; 2],
        change_m: vec![0.0; 2],
        states: vec![SleeperState::default(); 2],
        beta_per_m: 1.0,
        seat_stiffness_n_per_m: vec![60e6; 2],
        section: vec![None; 2],
        spans: vec![],
        settlement_scale: vec![1.0; 2],
        speed_limit_m_s: vec![limit; 2],
        section_limit_m_s: vec![],
    };
    let traffic = |fast: f64, slow: f64| {
        let wagon = Vehicle::load("hunt-wagon-a").unwrap();
        vec![
            Traffic {
                vehicle: wagon.clone(),
                speed_m_s: 25.0,
                vehicles_per_cycle: fast,
            },
            Traffic {
                vehicle: wagon,
                speed_m_s: 11.1,
                vehicles_per_cycle: slow,
            },
        ]
    };
    let rail =
        |fast, slow, limit| represented_rail(&traffic(fast, slow), &sleepers(limit), &curves);
    // Mostly slow traffic: the inner rail; mostly fast: the outer one; straight: either.
    assert_eq!(rail(1.0, 10.0, None).unwrap(), [false, true]);
    assert_eq!(rail(10.0, 1.0, None).unwrap(), [true, true]);
    // A stretch limit of 11.1 m/s slows the fast trains too: the inner rail.
    assert_eq!(rail(10.0, 1.0, Some(11.1)).unwrap(), [false, true]);
}

#[test]
fn lateral_runs_need_lateral_vehicles() {
    let profile = flat_profile(60.0, &[]);
    let mut rng = crate::rng::stream(1, &["test".into()]);
    let error = run(
        &profile,
        &solver("hunt-standard"),
        &wagon(1000.0),
        &lateral_settings(1, true),
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap_err();
    assert!(error.to_string().contains("hunt-freight-25t"), "{error}");
}

#[test]
fn a_lining_limit_lines_sections_whose_alignment_crosses_it() {
    // A random alignment (ORE B176 high disturbance) whose SD exceeds the lining limit.
    let spec = ProfileSpec {
        length_m: 80.0,
        dx_m: 0.1,
        band: Band::new(1.0, 70.0).unwrap(),
        vertical: None,
        lateral: crate::output::resolve_psd("german-high-alignment", "test").unwrap(),
        defects: Vec::new(),
        amplitudes: Amplitudes::Fixed,
    };
    let profile = generate(&spec, 3, &[]).unwrap();
    let mut s = lateral_settings(3, true);
    s.maintenance = Some(
        toml::from_str(
            r#"
            trigger = { kind = "section-sd", limit_mm = 50.0 }
            recovery = { model = "audley-andrews", intercept_mm = 0.2, slope = 0.2, scatter_sd_mm = 0.0 }
            memory_fraction = 0.3
            lining_limit_mm = 0.5
            "#,
        )
        .unwrap(),
    );
    let outcome = lateral_run(&profile, &s, 50_000.0);
    assert!(!outcome.events.is_empty(), "the kink section must be lined");
    for event in &outcome.events {
        let before = outcome
            .rows
            .iter()
            .find(|r| r.section == event.section && r.cycle as u64 == event.cycle - 1)
            .unwrap()
            .lateral
            .unwrap()
            .quality
            .sd_d1_m;
        let after = outcome
            .rows
            .iter()
            .find(|r| r.section == event.section && r.cycle as u64 == event.cycle)
            .unwrap()
            .lateral
            .unwrap()
            .quality
            .sd_d1_m;
        assert!(
            after < before,
            "lining must reduce the alignment SD: {before} -> {after}"
        );
    }
    // Without the lining limit nothing is done (the vertical trigger is far away).
    let mut quiet = s.clone();
    if let Some(policy) = quiet.maintenance.as_mut() {
        policy.lining_limit_mm = None;
    }
    assert!(lateral_run(&profile, &quiet, 50_000.0).events.is_empty());
}

fn policy(text: &str) -> Policy {
    toml::from_str(text).unwrap()
}

/// A section-SD policy with the given SD limit and inspection interval.
fn sd_policy(limit_mm: f64, months: f64, extra: &str) -> Policy {
    policy(&format!(
        "trigger = {{ kind = \"section-sd\", limit_mm = {limit_mm} }}\n\
         recovery = {{ model = \"audley-andrews\", intercept_mm = 0.2, slope = 0.2, scatter_sd_mm = 0.0 }}\n\
         memory_fraction = 0.3\ninspection_interval_months = {months}\n{extra}"
    ))
}

fn timed_run(profile: &Profile, s: &Settings, vehicles: f64) -> Outcome {
    let mut rng = crate::rng::stream(1, &["test".into()]);
    run(
        profile,
        &solver("hunt-standard"),
        &wagon(vehicles),
        s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap()
}

#[test]
fn without_triggers_the_horizon_does_not_depend_on_the_inspection_clock() {
    let profile = flat_profile(80.0, &["dipped-weld:angle_mrad=10,length_m=4.5,at_m=40"]);
    let finals: Vec<Outcome> = [12.0, 6.0, 1.0]
        .iter()
        .map(|&months| {
            let mut s = settings(2, false);
            s.section_m = 40.0;
            s.years_per_cycle = 2.0;
            s.maintenance = Some(sd_policy(1e3, months, ""));
            timed_run(&profile, &s, 50_000.0)
        })
        .collect();
    // 2 cycles of 2 years: 4, 8 and 48 inspections of 2 sections, none acting.
    for (outcome, count) in finals.iter().zip([8, 16, 96]) {
        assert_eq!(outcome.inspections.len(), count);
        assert!(outcome.events.is_empty());
        assert!(outcome.inspections.iter().all(|i| i.action.is_none()));
    }
    let reference = &finals[0].snapshots.last().unwrap().vertical_m;
    for outcome in &finals[1..] {
        let last = &outcome.snapshots.last().unwrap().vertical_m;
        let worst = last
            .iter()
            .zip(reference)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst < 1e-12, "{worst} m");
    }
}

#[test]
fn a_shorter_inspection_interval_tamps_earlier_and_keeps_the_sd_lower() {
    let profile = flat_profile(80.0, &["dipped-weld:angle_mrad=10,length_m=4.5,at_m=40"]);
    let base = |maintenance| {
        let mut s = settings(4, true);
        s.section_m = 80.0;
        s.years_per_cycle = 1.0;
        s.maintenance = maintenance;
        s
    };
    // The limit lies a quarter of the way from the initial SD to the SD after one year.
    let free = timed_run(&profile, &base(None), 50_000.0);
    let (sd0, sd1) = (free.rows[0].quality.sd_d1_m, free.rows[1].quality.sd_d1_m);
    assert!(sd1 > sd0);
    let limit_mm = 1e3 * (sd0 + 0.25 * (sd1 - sd0));
    let often = timed_run(
        &profile,
        &base(Some(sd_policy(limit_mm, 3.0, ""))),
        50_000.0,
    );
    let rarely = timed_run(
        &profile,
        &base(Some(sd_policy(limit_mm, 24.0, ""))),
        50_000.0,
    );
    let first = |o: &Outcome| o.events.first().map(|e| e.years).unwrap();
    assert!(
        first(&often) < first(&rarely),
        "{} vs {}",
        first(&often),
        first(&rarely)
    );
    assert!(first(&often) <= 1.0 && first(&rarely) == 2.0);
    // The worst SD the track reaches: at the cycle ends and just before each tamping.
    let worst_sd_mm = |o: &Outcome| {
        let rows = o.rows.iter().map(|r| 1e3 * r.quality.sd_d1_m);
        rows.chain(o.events.iter().map(|e| e.sd_before_mm))
            .fold(0.0, f64::max)
    };
    assert!(
        worst_sd_mm(&often) < worst_sd_mm(&rarely),
        "{} vs {} mm",
        worst_sd_mm(&often),
        worst_sd_mm(&rarely)
    );
    assert!(
        often
            .events
            .iter()
            .all(|e| e.sd_before_mm < worst_sd_mm(&rarely))
    );
}

/// A bad weld in the middle section of three, and a policy whose urgent limit it exceeds.
fn bad_weld_run(action: &str, response_days: f64) -> Outcome {
    bad_weld_replay(action, response_days, Vec::new())
}

/// [`bad_weld_run`] with recorded work replayed (empty: the policy decides).
fn bad_weld_replay(
    action: &str,
    response_days: f64,
    replay: Vec<crate::maintenance::RecordedWork>,
) -> Outcome {
    let profile = flat_profile(
        120.0,
        &[
            "dipped-weld:angle_mrad=2,length_m=1.0,at_m=20",
            "dipped-weld:angle_mrad=12,length_m=1.0,at_m=60",
            "dipped-weld:angle_mrad=2,length_m=1.0,at_m=100",
        ],
    );
    let mut s = settings(2, true);
    s.section_m = 40.0;
    s.years_per_cycle = 0.5;
    s.run_in_m = 40.0;
    // The 12 mrad weld's dip (about 3 mm deep) is far beyond 1.5 mm; the 2 mrad ones are not.
    s.maintenance = Some(sd_policy(
        1e3,
        1.0,
        &format!(
            "urgent = {{ limit_mm = 1.5, action = \"{action}\", restricted_speed_kmh = 30, \
             response_days = {response_days} }}"
        ),
    ));
    s.replay = replay;
    let mut rng = crate::rng::stream(1, &["test".into()]);
    let traffic = vec![Traffic {
        vehicle: Vehicle::load("hunt-freight-25t").unwrap(),
        speed_m_s: 100.0 / 3.6,
        vehicles_per_cycle: 5_000.0,
    }];
    run(
        &profile,
        &solver("hunt-standard"),
        &traffic,
        &s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap()
}

#[test]
fn a_bad_weld_gets_a_speed_restriction_and_the_restricted_traffic_hits_it_less() {
    // Response after a year: the restriction holds over both half-year cycles.
    let restricted = bad_weld_run("speed-restriction", 360.0);
    let kinds: Vec<(&str, usize)> = restricted
        .events
        .iter()
        .map(|e| (e.kind.as_str(), e.section))
        .collect();
    assert_eq!(kinds, [("speed-restriction", 1)], "{kinds:?}");
    let restriction = restricted.events[0];
    // Found at the first monthly inspection, open at the horizon.
    assert!((restriction.years - 1.0 / 12.0).abs() < 1e-9);
    assert!((restriction.end_years - 1.0).abs() < 1e-9);
    assert_eq!(restriction.length_m, 40.0);
    let first = restricted
        .inspections
        .iter()
        .find(|i| i.section == 1)
        .unwrap();
    assert_eq!(first.action_str(), "speed-restriction");
    // The same order without the restriction: line speed until the work.
    let line = bad_weld_run("urgent-tamping", 360.0);
    assert!(line.events.is_empty());
    let force = |o: &Outcome| {
        o.rows
            .iter()
            .find(|r| r.cycle == 1 && r.section == 1)
            .unwrap()
            .peak_wheel_force_n
    };
    assert!(
        force(&restricted) < 0.9 * force(&line),
        "{} vs {} N",
        force(&restricted),
        force(&line)
    );
    // Less force, less settlement under the weld.
    let under = |o: &Outcome| {
        let (x, s) = (&o.sleeper_x_m, &o.sleeper_settlement_m);
        (0..x.len())
            .filter(|&i| (x[i] - 60.0).abs() < 2.0)
            .map(|i| s[i])
            .fold(0.0, f64::max)
    };
    assert!(under(&restricted) < under(&line));
}

/// A 12 mrad weld (60 m) and a 10 mrad lateral kink (50 m) in section 1 (40-80 m), the lateral
/// channel on, and an urgent order on the weld with a response after a year.
fn bad_weld_kink_run(action: &str) -> Outcome {
    let profile = flat_profile(
        120.0,
        &[
            "dipped-weld:angle_mrad=12,length_m=1.0,at_m=60",
            "lateral-kink:at_m=50,angle_mrad=10",
        ],
    );
    let mut s = lateral_settings(2, true);
    s.years_per_cycle = 0.5;
    s.run_in_m = 40.0;
    s.maintenance = Some(sd_policy(
        1e3,
        1.0,
        &format!(
            "urgent = {{ limit_mm = 1.5, action = \"{action}\", restricted_speed_kmh = 20, \
             response_days = 360 }}"
        ),
    ));
    lateral_run(&profile, &s, 20_000.0)
}

#[test]
fn a_speed_restriction_lowers_the_lateral_forces_and_the_shift_at_a_kink() {
    let restricted = bad_weld_kink_run("speed-restriction");
    let line = bad_weld_kink_run("urgent-tamping");
    assert!(
        restricted
            .events
            .iter()
            .any(|e| e.kind.as_str() == "speed-restriction" && e.section == 1)
    );
    assert!(line.events.is_empty());
    let lateral = |o: &Outcome| {
        o.rows
            .iter()
            .find(|r| r.cycle == 1 && r.section == 1)
            .unwrap()
            .lateral
            .unwrap()
    };
    let (slow, fast) = (lateral(&restricted), lateral(&line));
    assert!(
        slow.peak_lateral_force_n < 0.95 * fast.peak_lateral_force_n,
        "{} vs {} N",
        slow.peak_lateral_force_n,
        fast.peak_lateral_force_n
    );
    assert!(slow.max_shift_m < fast.max_shift_m, "{slow:?} vs {fast:?}");
}

#[test]
fn an_urgent_tamping_lifts_the_restriction_after_the_response_time() {
    let outcome = bad_weld_run("speed-restriction", 30.0);
    let restriction = outcome
        .events
        .iter()
        .find(|e| e.kind.as_str() == "speed-restriction")
        .unwrap();
    let urgent = outcome
        .events
        .iter()
        .find(|e| e.kind.as_str() == "urgent-tamping")
        .unwrap();
    assert_eq!((restriction.section, urgent.section), (1, 1));
    assert!((restriction.end_years - restriction.years - 30.0 / 365.25).abs() < 1e-9);
    assert!((urgent.years - restriction.end_years).abs() < 1e-12);
    // The cost identity: every row is an event or inspection times its unit cost.
    let costs = crate::maintenance::Costs {
        currency: Some("EUR".into()),
        discount_rate: Some(0.04),
        tamping_per_km: Some(11.0),
        urgent_tamping_per_km: Some(23.0),
        renewal_per_km: Some(31.0),
        per_possession: Some(7.0),
        speed_restriction_per_km_day: Some(3.0),
        inspection_per_km: Some(2.0),
    };
    let rows = crate::maintenance::cost_rows(&costs, &outcome.events, &outcome.inspections);
    let total: f64 = rows.iter().map(|r| r.cost).sum();
    let mut expected = 0.0;
    for e in &outcome.events {
        let km = e.length_m / 1000.0;
        expected += match e.kind.as_str() {
            "tamping" => 11.0 * km + 7.0,
            "urgent-tamping" => 23.0 * km + 7.0,
            "renewal" => 31.0 * km + 7.0,
            _ => 3.0 * km * (e.end_years - e.years) * 365.25,
        };
    }
    expected += outcome
        .inspections
        .iter()
        .map(|i| 2.0 * i.length_m / 1000.0)
        .sum::<f64>();
    assert!(
        (total - expected).abs() <= 1e-12 * expected,
        "{total} vs {expected}"
    );
    for r in &rows {
        assert!(
            r.discounted_cost <= r.cost && r.discounted_cost >= 0.0,
            "{r:?}"
        );
    }
}

#[test]
fn track_a_vehicle_cannot_run_over_is_maintained_out_of_plan_or_refused() {
    // 30 mm voids under a third of the sleepers: the coach at 300 km/h leaves the rail and
    // lands at 20 times its static load at every step size. The policy tamps those sections
    // at once (cycle 0, a warning), after which the passes run.
    let profile = flat_profile(120.0, &[]);
    let voids = Variability {
        void_fraction: 0.3,
        void_depth_m: 0.03,
        ..Variability::default()
    };
    let coach = vec![Traffic {
        vehicle: Vehicle::load("passenger-coach-8.5t").unwrap(),
        speed_m_s: 300.0 / 3.6,
        vehicles_per_cycle: 1000.0,
    }];
    let policy: Policy = toml::from_str(
        "trigger = { kind = \"section-sd\", limit_mm = 1.5 }\n\
         recovery = { model = \"soleimanmeigouni\" }\nmemory_fraction = 0.0\n",
    )
    .unwrap();
    let run_with = |maintenance: Option<Policy>| {
        let settings = Settings {
            variability: voids,
            maintenance,
            ..settings(1, true)
        };
        let mut rng = crate::rng::stream(3, &["test".into()]);
        run(
            &profile,
            &solver("hunt-standard"),
            &coach,
            &settings,
            &mut rng.clone(),
            &mut rng,
        )
    };
    let outcome = run_with(Some(policy)).unwrap();
    assert!(
        outcome
            .warnings
            .iter()
            .any(|w| w.contains("cycle 0") && w.contains("out of plan")),
        "{:?}",
        outcome.warnings
    );
    // Out-of-plan work is the policy's urgent work, recorded as such.
    let out_of_plan: Vec<_> = outcome.events.iter().filter(|e| e.cycle == 0).collect();
    assert!(!out_of_plan.is_empty(), "{:?}", outcome.events);
    assert!(
        out_of_plan
            .iter()
            .all(|e| e.kind.as_str() == "urgent-tamping"),
        "{out_of_plan:?}"
    );
    // Each warning of out-of-plan work has its event, and the first cycle's rows show the work.
    let warned = outcome
        .warnings
        .iter()
        .filter(|w| w.contains("out of plan"))
        .count();
    assert_eq!(warned, out_of_plan.len(), "{:?}", outcome.warnings);
    for e in &out_of_plan {
        assert!(
            outcome
                .rows
                .iter()
                .any(|r| r.cycle == 1 && r.section == e.section && r.tamped),
            "section {}",
            e.section
        );
    }
    let Err(Error::Divergence { message, .. }) = run_with(None) else {
        panic!("without maintenance the divergence stands");
    };
    assert!(message.contains("no maintenance"), "{message}");
}

/// A 20 mrad dipped weld at 100.5 m (section 2 of five 40 m sections) under the coach at
/// 300 km/h: the rail's own shape, which no tamping or renewal removes, beyond what the coach
/// can run over at that speed (it runs over it at 60 km/h). `extra` adds policy keys.
fn unrunnable_weld_run(extra: &str) -> Outcome {
    unrunnable_weld(1.5, extra, Vec::new())
}

/// [`unrunnable_weld_run`] with the tamping trigger's SD limit `limit_mm` and recorded work
/// replayed (empty: the policy decides).
fn unrunnable_weld(
    limit_mm: f64,
    extra: &str,
    replay: Vec<crate::maintenance::RecordedWork>,
) -> Outcome {
    let profile = flat_profile(
        200.0,
        &["dipped-weld:angle_mrad=20,length_m=1.0,at_m=100.5"],
    );
    let coach = vec![Traffic {
        vehicle: Vehicle::load("passenger-coach-8.5t").unwrap(),
        speed_m_s: 300.0 / 3.6,
        vehicles_per_cycle: 1000.0,
    }];
    let mut s = settings(2, true);
    s.section_m = 40.0;
    s.years_per_cycle = 0.5;
    s.maintenance = Some(policy(&format!(
        "trigger = {{ kind = \"section-sd\", limit_mm = {limit_mm} }}\n\
         recovery = {{ model = \"soleimanmeigouni\" }}\nmemory_fraction = 0.0\n{extra}"
    )));
    s.replay = replay;
    let mut rng = crate::rng::stream(3, &["test".into()]);
    run(
        &profile,
        &solver("hunt-standard"),
        &coach,
        &s,
        &mut rng.clone(),
        &mut rng,
    )
    .unwrap()
}

#[test]
fn track_that_work_cannot_make_runnable_gets_an_emergency_speed_restriction() {
    let outcome = unrunnable_weld_run("");
    // Before the first cycle: urgent tamping of the weld's section and of its neighbour, then
    // an emergency restriction at the default speed, each a warning.
    let kinds: Vec<(&str, usize, f64)> = outcome
        .events
        .iter()
        .map(|e| (e.kind.as_str(), e.section, e.years))
        .collect();
    assert_eq!(
        kinds[..2],
        [("urgent-tamping", 2, 0.0), ("urgent-tamping", 3, 0.0)],
        "{kinds:?}"
    );
    let restriction = outcome
        .events
        .iter()
        .find(|e| e.kind == EventKind::SpeedRestriction)
        .unwrap_or_else(|| panic!("{kinds:?}"));
    assert_eq!((restriction.section, restriction.years), (2, 0.0));
    assert!(restriction.end_years > 0.0, "{restriction:?}");
    let warned = |text: &str| outcome.warnings.iter().filter(|w| w.contains(text)).count();
    assert!(
        warned("emergency speed restriction to 30 km/h over it from 0.000 years") >= 1,
        "{:?}",
        outcome.warnings
    );
    assert!(
        warned("was maintained out of plan") >= 2,
        "{:?}",
        outcome.warnings
    );
    // Every cycle ran, every pass with it: the weld's section carries the forces of the
    // restricted passes, far below the 20 x static wheel force at which the line speed stops.
    let static_n = 8.5e3 * 9.81 / 2.0;
    for cycle in 0..=2 {
        let row = outcome
            .rows
            .iter()
            .find(|r| r.cycle == cycle && r.section == 2)
            .unwrap();
        assert!(
            row.peak_wheel_force_n > 1.5 * static_n && row.peak_wheel_force_n < 10.0 * static_n,
            "cycle {cycle}: {} N",
            row.peak_wheel_force_n
        );
    }
    assert_eq!(outcome.rows.len(), 3 * 5);
}

#[test]
fn a_policy_that_renews_renews_before_it_restricts() {
    let outcome = unrunnable_weld_run("renewal = { kind = \"renew\", sd_after_mm = 0.5 }");
    let first: Vec<(&str, usize)> = outcome
        .events
        .iter()
        .filter(|e| e.years == 0.0)
        .map(|e| (e.kind.as_str(), e.section))
        .collect();
    assert_eq!(
        first[..3],
        [("urgent-tamping", 2), ("urgent-tamping", 3), ("renewal", 2)],
        "{first:?}"
    );
    assert!(
        outcome
            .warnings
            .iter()
            .any(|w| w.contains("section 2 was renewed out of plan")),
        "{:?}",
        outcome.warnings
    );
    assert!(
        outcome
            .events
            .iter()
            .any(|e| e.kind == EventKind::SpeedRestriction && e.section == 2 && e.years == 0.0)
    );
}

#[test]
fn a_cycle_of_mixed_traffic_settles_each_sleeper_by_the_laws_closed_form() {
    use crate::settlement::tests::{closed_form_mix_mm, every_law};
    // Two vehicle types of two axles each: four load levels on one sleeper. Per axle: static
    // axle load (N), static and peak sleeper force (N); vehicles per cycle per type.
    let t = crate::settlement::TONNE_FORCE_N;
    let types = [
        ([25.0 * t, 25.0 * t], [62e3, 62e3], [78e3, 70e3], 3000.0),
        ([8.5 * t, 8.0 * t], [21e3, 20e3], [26e3, 23e3], 7000.0),
    ];
    let seat_stiffness = 60e6;
    let forces = CycleForces {
        peak_n: types.iter().map(|k| k.2.to_vec()).collect(),
        static_n: types.iter().map(|k| k.1.to_vec()).collect(),
        wheel_n: types.iter().map(|k| k.2.to_vec()).collect(),
        static_axle_n: types.iter().map(|k| k.0.to_vec()).collect(),
        section_wheel_n: vec![],
        section_ballast_n: vec![],
        type_wheel_n: vec![],
        type_ballast_n: vec![],
        step_warnings: vec![],
    };
    let traffic: Vec<Traffic> = types
        .iter()
        .map(|k| Traffic {
            vehicles_per_cycle: k.3,
            ..wagon(0.0).remove(0)
        })
        .collect();
    // The §1 rule by hand: r = peak / static scales the axle load and the static deflection.
    let mut levels = Vec::new();
    for (axle_n, static_n, peak_n, vehicles) in &types {
        for axle in 0..2 {
            let r = peak_n[axle] / static_n[axle];
            levels.push((
                r * axle_n[axle] / t,
                peak_n[axle] * 1e-3,
                r * static_n[axle] / seat_stiffness * 1e3,
                *vehicles,
            ));
        }
    }
    for law in every_law() {
        if matches!(law, Law::BrLateral(_)) {
            continue;
        }
        let mut sleepers = Sleepers {
            x_m: vec![0.0],
            base_m: vec![0.0],
            change_m: vec![0.0],
            states: vec![SleeperState::default()],
            beta_per_m: 1.0,
            seat_stiffness_n_per_m: vec![seat_stiffness],
            section: vec![None],
            spans: vec![],
            settlement_scale: vec![1.0],
            speed_limit_m_s: vec![None],
            section_limit_m_s: vec![],
        };
        settle(&mut sleepers, &traffic, &forces, &law, 0).unwrap();
        let expected_mm = closed_form_mix_mm(&law, &levels);
        let settled_mm = -1e3 * sleepers.change_m[0];
        assert!(
            (settled_mm / expected_mm - 1.0).abs() < 1e-9,
            "{}: {settled_mm} mm vs {expected_mm} mm",
            law.name()
        );
    }
}

/// A stretch of the route from `start_m` to `end_m` with the given scale, cov and limit.
fn stretch(start_m: f64, end_m: f64, scale: f64, cov: f64, limit_m_s: Option<f64>) -> Stretch {
    Stretch {
        start_m,
        end_m,
        settlement_scale: scale,
        variability_cov: cov,
        speed_limit_m_s: limit_m_s,
    }
}

fn weld_run(s: &Settings, traffic: &[Traffic]) -> Outcome {
    let profile = flat_profile(80.0, &["dipped-weld:angle_mrad=10,length_m=4.5,at_m=40"]);
    let rng = crate::rng::stream(7, &["stretches".into()]);
    run(
        &profile,
        &solver("hunt-standard"),
        traffic,
        s,
        &mut rng.clone(),
        &mut rng.clone(),
    )
    .unwrap()
}

#[test]
fn a_stretch_settlement_scale_of_two_doubles_its_settlement_and_leaves_the_rest() {
    // Without feedback the forces are those of the initial geometry in both runs, so the
    // scaled stretch settles exactly twice as much (a power of two scales exactly).
    let mut plain = settings(2, false);
    plain.section_m = 40.0;
    let scaled = Settings {
        stretches: vec![
            stretch(0.0, 40.0, 1.0, 0.0, None),
            stretch(40.0, 80.0, 2.0, 0.0, None),
        ],
        ..plain.clone()
    };
    let (a, b) = (
        weld_run(&plain, &wagon(20_000.0)),
        weld_run(&scaled, &wagon(20_000.0)),
    );
    let mut doubled = 0;
    for ((x, one), two) in a
        .sleeper_x_m
        .iter()
        .zip(&a.sleeper_settlement_m)
        .zip(&b.sleeper_settlement_m)
    {
        assert!(*one > 0.0);
        if *x < 40.0 {
            assert_eq!(one, two, "{x} m");
        } else {
            assert_eq!(2.0 * one, *two, "{x} m");
            doubled += 1;
        }
    }
    assert!(doubled > 50, "{doubled}");
}

#[test]
fn two_identical_stretches_give_the_bits_of_one_and_of_none() {
    // Feedback on, variability drawn, a limit above the traffic's speed: the route's values
    // on two stretches, on one, or as the route's own give the same outcome, bit for bit.
    let mut none = settings(2, true);
    none.section_m = 40.0;
    none.settlement_scale = 1.5;
    none.variability = Variability {
        cov: 0.1,
        correlation_m: 3.0,
        ..Variability::default()
    };
    let one = Settings {
        stretches: vec![stretch(0.0, 80.0, 1.5, 0.1, None)],
        ..none.clone()
    };
    let two = Settings {
        stretches: vec![
            stretch(0.0, 33.3, 1.5, 0.1, Some(40.0)),
            stretch(33.3, 80.0, 1.5, 0.1, None),
        ],
        ..none.clone()
    };
    let reference = weld_run(&none, &wagon(20_000.0));
    assert_eq!(weld_run(&one, &wagon(20_000.0)), reference);
    assert_eq!(weld_run(&two, &wagon(20_000.0)), reference);
}

#[test]
fn a_stretch_speed_limit_runs_the_traffic_at_the_limit_there_only() {
    // Without feedback a sleeper's settlement is a function of its own forces: the limited
    // stretch settles as a run at the limit, the rest as a run at line speed, exactly.
    let mut line = settings(1, false);
    line.section_m = 40.0;
    let limited = Settings {
        stretches: vec![
            stretch(0.0, 40.0, 1.0, 0.0, None),
            stretch(40.0, 80.0, 1.0, 0.0, Some(12.0)),
        ],
        ..line.clone()
    };
    let slow_traffic = vec![Traffic {
        speed_m_s: 12.0,
        ..wagon(20_000.0)[0].clone()
    }];
    let fast = weld_run(&line, &wagon(20_000.0));
    let slow = weld_run(&line, &slow_traffic);
    let mixed = weld_run(&limited, &wagon(20_000.0));
    for (s, x) in mixed.sleeper_x_m.iter().enumerate() {
        let expected = if *x < 40.0 { &fast } else { &slow };
        assert_eq!(
            mixed.sleeper_settlement_m[s], expected.sleeper_settlement_m[s],
            "{x} m"
        );
    }
    // The weld sits in the limited stretch, whose section takes the slow forces.
    let cycle0 = |o: &Outcome| o.rows[1].peak_wheel_force_n;
    assert_eq!(cycle0(&mixed), cycle0(&slow));
    assert!(cycle0(&fast) > cycle0(&slow) * 1.05);
    assert_eq!(
        mixed.rows[0].peak_wheel_force_n,
        fast.rows[0].peak_wheel_force_n
    );
}

#[test]
fn recorded_work_is_replayed_at_its_times_instead_of_the_policy() {
    use crate::maintenance::{Action, RecordedWork};
    let profile = flat_profile(80.0, &["dipped-weld:angle_mrad=10,length_m=4.5,at_m=40"]);
    let base = |limit_mm: f64, replay: Vec<RecordedWork>| {
        let mut s = settings(2, true);
        s.section_m = 40.0;
        s.years_per_cycle = 1.0;
        s.maintenance = Some(sd_policy(limit_mm, 6.0, ""));
        s.replay = replay;
        timed_run(&profile, &s, 50_000.0)
    };
    // A trigger that fires at every inspection, overridden by one recorded tamping of section
    // 1 at 0.8 years (between the inspections at 0.5 and 1.0).
    let eager = base(1e-3, Vec::new());
    assert!(eager.events.len() > 2);
    let recorded = vec![RecordedWork {
        years: 0.8,
        section: 1,
        action: Action::Tamp,
    }];
    let replayed = base(1e-3, recorded.clone());
    assert_eq!(replayed.events.len(), 1, "{:?}", replayed.events);
    let event = &replayed.events[0];
    assert_eq!((event.section, event.kind), (1, EventKind::Tamping));
    assert!((event.years - 0.8).abs() < 1e-9, "{}", event.years);
    // The inspections go on at the policy's clock, and record what the record did there.
    assert_eq!(replayed.inspections.len(), 2 * 4);
    assert!(replayed.inspections.iter().all(|i| i.action.is_none()));
    // The replay does not depend on the trigger it replaces.
    let lazy = base(1e3, recorded);
    assert_eq!(lazy.events, replayed.events);
    assert_eq!(
        lazy.snapshots.last().unwrap().vertical_m,
        replayed.snapshots.last().unwrap().vertical_m
    );
}

#[test]
fn recorded_work_on_a_missing_section_or_a_renewal_without_its_sd_is_refused() {
    use crate::maintenance::{Action, RecordedWork};
    let profile = flat_profile(80.0, &[]);
    let refused = |work: RecordedWork| {
        let mut s = settings(1, true);
        s.section_m = 40.0;
        s.years_per_cycle = 1.0;
        s.maintenance = Some(sd_policy(1.0, 6.0, ""));
        s.replay = vec![work];
        let mut rng = crate::rng::stream(1, &["test".into()]);
        let error = run(
            &profile,
            &solver("hunt-standard"),
            &wagon(1000.0),
            &s,
            &mut rng.clone(),
            &mut rng,
        )
        .unwrap_err();
        error.to_string()
    };
    let message = refused(RecordedWork {
        years: 0.5,
        section: 2,
        action: Action::Tamp,
    });
    assert!(
        message.contains("section 2") && message.contains("2 sections"),
        "{message}"
    );
    let message = refused(RecordedWork {
        years: 0.5,
        section: 0,
        action: Action::Renew,
    });
    assert!(
        message.contains("renewal") && message.contains("sd_after_mm"),
        "{message}"
    );
}

#[test]
fn sections_of_their_own_length_per_stretch_are_the_rows() {
    // 0-40 m in one 40 m section, 40-80 m in 20 m sections: the rows' spans follow, and the
    // weld at 40 m is in the first 20 m section.
    let mut s = settings(1, true);
    s.section_m = 40.0;
    s.section_pieces = vec![(0.0, 40.0), (40.0, 20.0)];
    let outcome = weld_run(&s, &wagon(20_000.0));
    let cycle0: Vec<&SectionRow> = outcome.rows.iter().filter(|r| r.cycle == 0).collect();
    let spans: Vec<(f64, f64)> = cycle0
        .iter()
        .map(|r| (r.quality.start_m, r.quality.end_m))
        .collect();
    let expected = [(0.0, 40.0), (40.0, 60.0), (60.0, 80.0)];
    assert_eq!(spans.len(), 3, "{spans:?}");
    for ((a, b), (c, d)) in spans.iter().zip(expected) {
        assert!((a - c).abs() < 1e-9 && (b - d).abs() < 1e-6, "{spans:?}");
    }
    let profile = flat_profile(80.0, &["dipped-weld:angle_mrad=10,length_m=4.5,at_m=40"]);
    let ranges = s.section_ranges(profile.len(), profile.dx_m).unwrap();
    let uniform = {
        let mut u = s.clone();
        u.section_pieces.clear();
        u.section_ranges(profile.len(), profile.dx_m).unwrap()
    };
    assert_eq!(uniform.len(), 2);
    assert_eq!(ranges.len(), 3);
    // The weld at 40 m lies in the second section: the largest SD is its row's.
    let worst = cycle0
        .iter()
        .max_by(|a, b| a.quality.sd_d1_m.total_cmp(&b.quality.sd_d1_m))
        .unwrap();
    assert_eq!(worst.section, 1);
}

#[test]
fn a_stretch_speed_limit_slows_the_lateral_passes_there_only() {
    // With the alignment channel and without feedback a sleeper's shift follows its own
    // forces: the limited stretch shifts as a run at the limit, the rest as one at line
    // speed, exactly (the lateral passes at the limit take the wheel loads of the vertical
    // passes at the limit).
    let profile = flat_profile(80.0, &["lateral-kink:at_m=60,angle_mrad=10"]);
    let line = lateral_settings(1, false);
    let limited = Settings {
        stretches: vec![
            stretch(0.0, 40.0, 1.0, 0.0, None),
            stretch(40.0, 80.0, 1.0, 0.0, Some(12.0)),
        ],
        ..line.clone()
    };
    let run_at = |s: &Settings, speed_m_s: f64| {
        let traffic = vec![Traffic {
            speed_m_s,
            ..lateral_wagon("hunt-wagon-a", 50_000.0)[0].clone()
        }];
        let mut rng = crate::rng::stream(1, &["test".into()]);
        run(
            &profile,
            &solver("hunt-standard"),
            &traffic,
            s,
            &mut rng.clone(),
            &mut rng,
        )
        .unwrap()
    };
    let fast = run_at(&line, 17.9);
    let slow = run_at(&line, 12.0);
    let mixed = run_at(&limited, 17.9);
    for (s, x) in mixed.sleeper_x_m.iter().enumerate() {
        let expected = if *x < 40.0 { &fast } else { &slow };
        assert_eq!(
            mixed.sleeper_lateral_shift_m[s], expected.sleeper_lateral_shift_m[s],
            "{x} m"
        );
        assert_eq!(
            mixed.sleeper_settlement_m[s], expected.sleeper_settlement_m[s],
            "{x} m"
        );
    }
    let worst = |o: &Outcome| {
        o.sleeper_lateral_shift_m
            .iter()
            .fold(0.0, |m: f64, v| m.max(v.abs()))
    };
    eprintln!(
        "largest shift at the kink: {:.4} mm at 17.9 m/s, {:.4} mm at 12 m/s",
        1e3 * worst(&fast),
        1e3 * worst(&slow)
    );
    assert!(
        (worst(&fast) / worst(&slow) - 1.0).abs() > 0.01,
        "the limit changes the shift"
    );
}

/// A tamping of the middle section of three, recorded at half a year on flat, uniform track,
/// with the given run-out: the largest settlement difference between neighbouring sleepers at
/// the horizon a year later, the tamped section's settlement since the work beyond its
/// neighbours', and its mean lift (mm).
fn tamped_middle_section(run_out_m: f64) -> (f64, f64, f64) {
    let profile = flat_profile(120.0, &[]);
    let mut s = settings(3, true);
    s.section_m = 40.0;
    s.years_per_cycle = 0.5;
    s.keep_profiles = true;
    s.maintenance = Some(policy(&format!(
        "trigger = {{ kind = \"section-sd\", limit_mm = 1e3 }}\n\
         recovery = {{ model = \"audley-andrews\", intercept_mm = 0.0, slope = 0.0, scatter_sd_mm = 0.0 }}\n\
         memory_fraction = 0.0\nrun_out_m = {run_out_m}\n"
    )));
    s.replay = vec![RecordedWork {
        years: 0.5,
        section: 1,
        action: crate::maintenance::Action::Tamp,
    }];
    let outcome = timed_run(&profile, &s, 20_000.0);
    let settled = &outcome.sleeper_settlement_m;
    let largest_step_mm = 1e3
        * settled
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
    let mean_mm = |cycle: usize, section: usize| {
        let row = outcome
            .rows
            .iter()
            .find(|r| r.cycle == cycle && r.section == section)
            .unwrap();
        1e3 * row.mean_settlement_m
    };
    let since = |section: usize| mean_mm(3, section) - mean_mm(1, section);
    let lift_mm = outcome.events[0].mean_lift_mm;
    (
        largest_step_mm,
        since(1) - 0.5 * (since(0) + since(2)),
        lift_mm,
    )
}

/// The consolidation a tamping restarts tapers out over the run-out into the untouched track
/// (docs/settlement.md §10): the freshly tamped section settles several mm more than its
/// neighbours in the year after the work, spread over the run-outs instead of concentrated at
/// the section ends. Without the taper every sleeper of the section restarted in full and the
/// whole difference stood as a step between the last tamped and the first untamped sleeper,
/// with a run-out or without one (the run-out then only ramped the levels at the work).
#[test]
fn a_tamped_section_settles_into_its_untamped_neighbours_over_the_run_out() {
    let (abrupt_mm, abrupt_excess_mm, abrupt_lift_mm) = tamped_middle_section(0.0);
    let (tapered_mm, tapered_excess_mm, _) = tamped_middle_section(10.0);
    // The fresh bed settles far more than the half-year-old one (Shenton's N^0.2 restarts);
    // with the run-outs half of the 40 m section is tamped in part, so about 3/4 of that.
    assert!(abrupt_excess_mm > 3.0, "{abrupt_excess_mm} mm");
    assert!(
        tapered_excess_mm > 0.6 * abrupt_excess_mm,
        "{tapered_excess_mm} mm"
    );
    // Without a run-out the difference is one step: the excess less the lift, which took the
    // section back to the design level from the neighbours' half-year settlement; with 10 m
    // at 0.7 m spacing, about a fourteenth of it between neighbours.
    let abrupt_step_mm = abrupt_excess_mm - abrupt_lift_mm;
    assert!(
        abrupt_mm > 0.8 * abrupt_step_mm && abrupt_step_mm > 1.0,
        "{abrupt_mm} vs {abrupt_excess_mm} - {abrupt_lift_mm} mm"
    );
    assert!(
        tapered_mm < 0.2 * abrupt_mm,
        "{tapered_mm} mm against {abrupt_mm} mm without a run-out"
    );
}

/// The middle of three 40 m sections on flat track with variable ballast, tamped every half
/// year (`tampings` times from half a year on) while its neighbours are left untouched, at a
/// high settlement rate (scale 1.25): the tamping events and the middle section's inspections
/// (its SD D1 at each half-yearly run, mm).
fn retamped_middle_section(tampings: usize) -> (Vec<Event>, Vec<f64>) {
    let profile = flat_profile(120.0, &[]);
    let mut s = settings(tampings + 1, true);
    s.section_m = 40.0;
    s.years_per_cycle = 0.5;
    s.settlement_scale = 1.25;
    s.variability = Variability {
        cov: 0.05,
        correlation_m: 3.0,
        ..Variability::default()
    };
    s.maintenance = Some(policy(
        "trigger = { kind = \"section-sd\", limit_mm = 1e3 }\n\
         recovery = { model = \"audley-andrews\", intercept_mm = 0.1, slope = 0.0, scatter_sd_mm = 0.0 }\n\
         memory_fraction = 0.0\ninspection_interval_months = 6\nrun_out_m = 10\n",
    ));
    s.replay = (1..=tampings)
        .map(|k| RecordedWork {
            years: 0.5 * k as f64,
            section: 1,
            action: crate::maintenance::Action::Tamp,
        })
        .collect();
    let outcome = timed_run(&profile, &s, 50_000.0);
    let sds = outcome
        .inspections
        .iter()
        .filter(|i| i.section == 1)
        .map(|i| i.condition.sd_mm)
        .collect();
    let events = outcome
        .events
        .into_iter()
        .filter(|e| e.kind == EventKind::Tamping)
        .collect();
    (events, sds)
}

/// A tamper lifts the track back to its design level (docs/settlement.md §10), so Shenton's L
/// at each tamping is what the section settled since the last one; on a steady half-yearly
/// cycle that lift tends to the law's fixed point L* = L_1 / (1 − g), g = scale K_s (A/20) l N^b
/// the gain of a lift on the next half-year's settlement (< 1): the increments shrink (here
/// 14.5, 21.4, 25.0, 27.2, 28.5, 29.6 mm), and so does the roughness each half-year leaves
/// (SD D1 0.70-0.89 mm half a year after each tamping to 0.1 mm). Before, the lift was measured
/// from the settled section's own line while the run-outs held its ends at the untouched
/// neighbours' level: the section sank further with each tamping, the lift took in the whole
/// bowl and grew without bound (0.9, 8.1, 17.9, 30.2, 44.2, 61.5 mm), and the section came back
/// rougher than it was before each tamping (1.33, 2.75, 4.64, 6.97, 9.63, 13.2 mm).
#[test]
fn repeated_tamping_at_a_high_rate_keeps_the_lift_bounded_and_the_section_smooth() {
    let (events, sds) = retamped_middle_section(6);
    assert_eq!(events.len(), 6);
    let lifts: Vec<f64> = events.iter().map(|e| e.mean_lift_mm).collect();
    // L_2 = L_1 (1 + g): a gain in (0, 1), so a fixed point exists.
    let gain = lifts[1] / lifts[0] - 1.0;
    assert!(gain > 0.0 && gain < 1.0, "{lifts:?}");
    for k in 2..lifts.len() {
        assert!(
            lifts[k] - lifts[k - 1] < lifts[k - 1] - lifts[k - 2],
            "the lift's increments grow: {lifts:?} mm"
        );
    }
    assert!(lifts[5] < 2.5 * lifts[0], "{lifts:?} mm");
    // The section's SD half a year after each tamping (sds[k + 1] after tamping k) stays near
    // that after the first: it grows with the lift towards L*, not with the tampings.
    for k in 1..events.len() {
        assert!(
            sds[k + 1] < 1.5 * sds[1],
            "SD D1 half a year after each tamping: {:?} mm",
            &sds[1..]
        );
    }
}

/// An emergency speed restriction lasts until the traffic can run over the section at line
/// speed again: a planned tamping that leaves the unrunnable weld as it was does not end it.
/// Before, every tamping lifted it, the passes that followed failed again, two more out-of-plan
/// urgent tampings were done and a new restriction began: the restriction came in quarter-year
/// pieces, each after work that could not help.
#[test]
fn an_emergency_restriction_lasts_in_one_piece_through_work_that_cannot_end_it() {
    // A low SD limit, so the weld's section is tamped at the inspections on the SD trigger.
    let outcome = unrunnable_weld(0.3, "inspection_interval_months = 3\n", Vec::new());
    let of = |kind: EventKind| -> Vec<(usize, f64, f64)> {
        outcome
            .events
            .iter()
            .filter(|e| e.kind == kind)
            .map(|e| (e.section, e.years, e.end_years))
            .collect()
    };
    assert!(
        of(EventKind::Tamping).iter().any(|t| t.0 == 2),
        "{:?}",
        outcome.events
    );
    assert_eq!(of(EventKind::SpeedRestriction), [(2, 0.0, 1.0)]);
    // The out-of-plan work is done once, before the first cycle.
    assert!(
        of(EventKind::UrgentTamping).iter().all(|t| t.1 == 0.0),
        "{:?}",
        of(EventKind::UrgentTamping)
    );
}

/// The cycle (of 60 days) at whose end [`recorded_tamping`] tamps: late enough that the
/// section's SD before (1.00 mm) lies above the regression's crossing of SD_after = SD_before
/// (0.269 / (1 − 0.49) = 0.53 mm), so the model's SD after is not capped at the SD before, and
/// that the SD the 60 days' settlement alone leaves (0.53 mm, of a mean 18 mm) stays below it.
const TAMPED_CYCLE: usize = 24;

/// A tamping of the middle of three 40 m sections on flat track with variable ballast,
/// `TAMPED_CYCLE` × 60 days after the start, and the section 60 days later: (its sleeper SD D1
/// then, the recovery model's SD after for the SD before), mm. The Soleimanmeigouni regression
/// without scatter (capped at the SD before, as the loop draws it), read `days` after the work.
fn recorded_tamping(days: f64) -> (f64, f64) {
    let profile = flat_profile(120.0, &[]);
    let delay_years = 60.0 / crate::maintenance::DAYS_PER_YEAR;
    let mut s = settings(TAMPED_CYCLE + 1, true);
    s.section_m = 40.0;
    s.years_per_cycle = delay_years;
    s.variability = Variability {
        cov: 0.05,
        correlation_m: 3.0,
        ..Variability::default()
    };
    s.maintenance = Some(policy(&format!(
        "trigger = {{ kind = \"section-sd\", limit_mm = 1e3 }}\n\
         recovery = {{ model = \"soleimanmeigouni\", residual_variance_mm2 = 0.0, \
         recorded_after_days = {days} }}\nmemory_fraction = 0.0\nrun_out_m = 0\n"
    )));
    // All three at once: the tamper lifts them to the design level together, so no step at the
    // middle section's ends digs into it (run_out_m = 0).
    s.replay = (0..3)
        .map(|section| RecordedWork {
            years: TAMPED_CYCLE as f64 * delay_years,
            section,
            action: crate::maintenance::Action::Tamp,
        })
        .collect();
    let outcome = timed_run(&profile, &s, 20_000.0);
    let tamping = outcome
        .events
        .iter()
        .find(|e| e.kind == EventKind::Tamping && e.section == 1)
        .unwrap();
    let target_mm = (0.269 + 0.49 * tamping.sd_before_mm).min(tamping.sd_before_mm);
    assert!(
        target_mm < tamping.sd_before_mm,
        "the cap binds: SD before {} mm",
        tamping.sd_before_mm
    );
    // Flat track: a sleeper's level is minus its settlement. Section 1 holds the sleepers on
    // samples 400..800 (0.1 m).
    let x = &outcome.sleeper_x_m;
    let levels: Vec<f64> = (0..x.len())
        .filter(|&i| (400..800).contains(&((x[i] / 0.1).round() as usize)))
        .map(|i| -outcome.sleeper_settlement_m[i])
        .collect();
    (1e3 * sleeper_sd(&levels, x[1] - x[0]), target_mm)
}

/// The recovery model's SD after is what the recording car found at its first run after the
/// work, which already holds the rapid settlement after tamping (docs/settlement.md §10):
/// with `recorded_after_days` the section has the model's SD at that recording (0.773 mm for
/// 0.759 mm: the second of the re-targeting's two passes reads the forces of the first one's
/// levels, not its own, docs/settlement.md §10). Applied at the work (0 days, as
/// before) the loop's own settlement of those 60 days comes on top of it. The fixture once
/// tamped after 3 cycles: an SD before of 0.39 mm, below the regression's crossing (0.53 mm),
/// so the loop capped the model's 0.46 mm at 0.39 mm (work does not roughen track) while the
/// test compared with 0.46 mm, and the 60 days' settlement at the design-level lift (12 mm
/// lift, 14 mm settled) alone left 0.40 mm: the re-targeting left the section on its line and the recording found
/// the settlement's own roughness. The prediction of the 60 days was exact (every sleeper's
/// predicted drop equal to the loop's).
#[test]
fn a_recovery_recorded_after_the_work_is_met_at_its_recording() {
    let (recorded_mm, target_mm) = recorded_tamping(60.0);
    let (at_work_mm, at_work_target_mm) = recorded_tamping(0.0);
    assert_eq!(target_mm, at_work_target_mm);
    let error_mm = recorded_mm - target_mm;
    assert!(
        error_mm.abs() < 0.02 * target_mm,
        "{recorded_mm} mm at the recording for {target_mm} mm"
    );
    assert!(
        at_work_mm - target_mm > 0.02 && at_work_mm > recorded_mm + 0.05,
        "{at_work_mm} mm at the recording when applied at the work, for {target_mm} mm"
    );
}

/// A restriction over adjacent sections imposed at one inspection and lifted by one urgent
/// tamping is one event, as an infrastructure manager books it: a bad weld on the boundary of
/// sections 1 and 2 restricts both at the first monthly inspection, both are tamped 30 days
/// later (the tamping leaves the rail's dip, so it comes back at the next inspection). Before,
/// each section's restriction was an event of its own.
#[test]
fn a_restriction_over_adjacent_sections_is_one_event() {
    let profile = flat_profile(160.0, &["dipped-weld:angle_mrad=12,length_m=1.0,at_m=80"]);
    let mut s = settings(2, true);
    s.section_m = 40.0;
    s.years_per_cycle = 0.5;
    s.maintenance = Some(sd_policy(
        1e3,
        1.0,
        "urgent = { limit_mm = 1.5, action = \"speed-restriction\", restricted_speed_kmh = 30, \
         response_days = 30 }",
    ));
    let outcome = timed_run(&profile, &s, 5_000.0);
    let of = |kind: EventKind| -> Vec<(usize, f64, f64, f64)> {
        outcome
            .events
            .iter()
            .filter(|e| e.kind == kind)
            .map(|e| (e.section, e.years, e.end_years, e.length_m))
            .collect()
    };
    let urgent = of(EventKind::UrgentTamping);
    let restrictions = of(EventKind::SpeedRestriction);
    // Each urgent order works sections 1 and 2 at once, and lifts one restriction of both.
    assert!(!urgent.is_empty());
    for (pair, restriction) in urgent.chunks(2).zip(&restrictions) {
        assert_eq!(
            (pair[0].0, pair[1].0, pair[0].1),
            (1, 2, pair[1].1),
            "{urgent:?}"
        );
        assert_eq!(
            (restriction.0, restriction.2, restriction.3),
            (1, pair[0].1, 80.0),
            "{restrictions:?}"
        );
    }
    // The inspection at the horizon restricts both again, closed there.
    assert_eq!(restrictions.len(), urgent.len() / 2 + 1, "{restrictions:?}");
    assert_eq!(restrictions.last(), Some(&(1, 1.0, 1.0, 80.0)));
    let (start, end) = (restrictions[0].1, restrictions[0].2);
    assert!((start - 1.0 / 12.0).abs() < 1e-9, "{start}");
    assert!((end - start - 30.0 / crate::maintenance::DAYS_PER_YEAR).abs() < 1e-9);
}

#[test]
fn replayed_work_keeps_the_operating_rules_the_urgent_and_the_emergency_restriction() {
    use crate::maintenance::{Action, RecordedWork};
    // The urgent rule restricts the bad weld's section at the first inspection; its order is
    // not carried out (the record holds the work), and the recorded tamping lifts it.
    let tamping = |years: f64, section: usize| RecordedWork {
        years,
        section,
        action: Action::Tamp,
    };
    let replayed = bad_weld_replay("speed-restriction", 30.0, vec![tamping(0.75, 1)]);
    let kinds: Vec<(&str, usize, f64, f64)> = replayed
        .events
        .iter()
        .map(|e| (e.kind.as_str(), e.section, e.years, e.end_years))
        .collect();
    // The weld's dip is the rail's own shape, which the tamping leaves: the next inspection
    // restricts the section again, to the horizon.
    assert_eq!(kinds.len(), 3, "{kinds:?}");
    assert_eq!((kinds[0].0, kinds[0].1), ("tamping", 1), "{kinds:?}");
    assert!((kinds[0].2 - 0.75).abs() < 1e-9, "{kinds:?}");
    for (k, (start, end)) in [(1.0 / 12.0, 0.75), (10.0 / 12.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let (kind, section, from, to) = kinds[k + 1];
        assert_eq!((kind, section), ("speed-restriction", 1), "{kinds:?}");
        assert!(
            (from - start).abs() < 1e-9 && (to - end).abs() < 1e-9,
            "{kinds:?}"
        );
    }
    let first = replayed
        .inspections
        .iter()
        .find(|i| i.section == 1)
        .unwrap();
    assert_eq!(first.action_str(), "speed-restriction");
    // The restricted traffic hits the weld less than the line-speed replay with an urgent
    // tamping rule (which restricts nothing and, replayed, orders no work either).
    let line = bad_weld_replay("urgent-tamping", 30.0, vec![tamping(0.75, 1)]);
    assert!(
        line.events.iter().all(|e| e.kind == EventKind::Tamping),
        "{:?}",
        line.events
    );
    let force = |o: &Outcome| {
        o.rows
            .iter()
            .find(|r| r.cycle == 1 && r.section == 1)
            .unwrap()
            .peak_wheel_force_n
    };
    assert!(force(&replayed) < 0.9 * force(&line));
    // Track the traffic cannot run over: no work out of the record, an emergency restriction.
    let outcome = unrunnable_weld(1.5, "", vec![tamping(0.75, 0)]);
    let kinds: Vec<(&str, usize)> = outcome
        .events
        .iter()
        .map(|e| (e.kind.as_str(), e.section))
        .collect();
    assert!(
        kinds.contains(&("speed-restriction", 2)) && kinds.contains(&("tamping", 0)),
        "{kinds:?}"
    );
    assert!(
        !kinds.iter().any(|(k, _)| *k == "urgent-tamping"),
        "{kinds:?}"
    );
    assert!(
        outcome
            .warnings
            .iter()
            .any(|w| w.contains("emergency speed restriction to 30 km/h")),
        "{:?}",
        outcome.warnings
    );
}

/// The pieces of the local-update tests: 480 m of track with a 6 mrad dipped weld every
/// 18.3 m, 40 m sections, the wagon and a coach at 200 km/h that a 100 km/h limit from 300 m
/// slows down (a stretch limit group), and sleepers settled unevenly (0 to 2 mm, the level a
/// cycle's traffic leaves).
struct LocalFixture {
    profile: Profile,
    base: Vec<f64>,
    ranges: Vec<(usize, usize)>,
    sleepers: Sleepers,
    passes: Passes,
    settings: Settings,
}

/// The wagon and the 8.5 t coach at 200 km/h, `vehicles` of each per cycle (the local-update
/// tests' mix).
fn mixed_traffic(vehicles: f64) -> Vec<Traffic> {
    let mut traffic = wagon(vehicles);
    traffic.push(Traffic {
        vehicle: Vehicle::load("passenger-coach-8.5t").unwrap(),
        speed_m_s: 200.0 / 3.6,
        vehicles_per_cycle: vehicles,
    });
    traffic
}

/// `fixture`'s settings for a 4-year forecast in 1-year cycles with a strongly varying,
/// short-correlated ballast (the local-update forecasts).
fn forecast_settings(fixture: &LocalFixture) -> Settings {
    let mut s = fixture.settings.clone();
    s.cycles = 4;
    s.years_per_cycle = 1.0;
    s.variability.cov = 0.3;
    s.variability.correlation_m = 2.0;
    s
}

/// A forecast over `fixture`'s profile on hunt-standard with `settings` and `updates`, its
/// streams from `seed`.
fn forecast_with(
    fixture: &LocalFixture,
    settings: &Settings,
    traffic: &[Traffic],
    updates: ForceUpdates,
    seed: u64,
) -> Outcome {
    let settings = Settings {
        force_updates: updates,
        ..settings.clone()
    };
    let rng = crate::rng::stream(seed, &["forecast".into()]);
    run(
        &fixture.profile,
        &solver("hunt-standard"),
        traffic,
        &settings,
        &mut rng.clone(),
        &mut rng.clone(),
    )
    .unwrap()
}

fn local_fixture() -> LocalFixture {
    local_fixture_on(solver("hunt-standard"), 480.0, true)
}

/// [`local_fixture`] on `solver`'s track over `length_m`, with the coach or the wagon alone.
fn local_fixture_on(solver: Solver, length_m: f64, coach: bool) -> LocalFixture {
    let welds: Vec<String> = (0..(length_m / 18.3) as usize)
        .map(|i| {
            let at_m = 9.0 + 18.3 * i as f64;
            format!("dipped-weld:angle_mrad=6,length_m=1.0,at_m={at_m:.1}")
        })
        .collect();
    let welds: Vec<&str> = welds.iter().map(String::as_str).collect();
    let profile = flat_profile(length_m, &welds);
    let mut settings = settings(1, true);
    settings.section_m = 40.0;
    let traffic = if coach {
        settings.stretches = vec![
            stretch(0.0, 300.0, 1.0, 0.0, None),
            stretch(300.0, length_m, 1.0, 0.0, Some(100.0 / 3.6)),
        ];
        mixed_traffic(1.0)
    } else {
        wagon(1.0)
    };
    let base = profile.vertical_with_defects();
    let ranges = settings
        .section_ranges(profile.len(), profile.dx_m)
        .unwrap();
    let mut rng = crate::rng::stream(3, &["local".into()]);
    let mut sleepers =
        route_sleepers(&profile, &solver, &base, &settings, &ranges, &mut rng).unwrap();
    for (change, &x) in sleepers.change_m.iter_mut().zip(&sleepers.x_m) {
        *change = -1e-3 * (1.0 + (x / 7.0).sin() * (x / 23.0).cos());
    }
    let passes = Passes::new(&solver, &traffic, profile.dx_m, None, &sleepers, None).unwrap();
    LocalFixture {
        profile,
        base,
        ranges,
        sleepers,
        passes,
        settings,
    }
}

impl LocalFixture {
    fn route(&self) -> Route<'_> {
        Route {
            profile: &self.profile,
            base: &self.base,
            passes: &self.passes,
            ranges: &self.ranges,
            settings: &self.settings,
        }
    }

    /// The running surface of the sleepers now.
    fn vertical(&self) -> Vec<f64> {
        let (mut vertical, mut settlement) = (self.base.clone(), self.base.clone());
        surface(
            &surface_weights(&self.profile, &self.sleepers, self.base.len()),
            &self.base,
            &self.sleepers,
            &mut vertical,
            &mut settlement,
        );
        vertical
    }

    /// The full update on the current geometry: merged forces and parts.
    fn full(&self) -> (CycleForces, Parts) {
        let vertical = self.vertical();
        let (forces, _, parts) = cycle_parts(
            &self.profile,
            &vertical,
            &self.passes,
            &self.sleepers,
            &self.ranges,
            &self.settings,
            None,
            &[],
        )
        .unwrap();
        (forces, parts)
    }

    /// The local update of `parts` over `windows` on the current geometry: merged forces.
    fn local(&self, parts: &Parts, windows: &[Window]) -> CycleForces {
        let vertical = self.vertical();
        let (forces, _) = local_forces(
            &self.profile,
            &vertical,
            &self.passes,
            &self.sleepers,
            &self.ranges,
            &self.settings,
            parts,
            windows,
        )
        .unwrap();
        forces
    }

    /// Tamps `sections` back to the design level.
    fn tamp(&mut self, sections: &[usize]) -> Vec<usize> {
        let before = self.sleepers.change_m.clone();
        for &k in sections {
            let (a, b) = self.sleepers.spans[k];
            self.sleepers.change_m[a..b].fill(0.0);
        }
        changed_sleepers(&before, &self.sleepers.change_m)
    }
}

/// Largest relative difference of `a` against `b` over the entries `range`.
fn largest_relative(a: &[f64], b: &[f64], range: std::ops::Range<usize>) -> f64 {
    range
        .map(|i| ((a[i] - b[i]) / b[i].abs().max(1.0)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_local_update_gives_the_full_updates_forces_in_its_windows_and_keeps_the_rest() {
    let mut fixture = local_fixture();
    let (before, parts) = fixture.full();
    // Section 0 (at the route's start: the window runs from the route's run-in) and section 8
    // (320-360 m, in the limited stretch, the window reaching back into the line-speed one).
    let changed = fixture.tamp(&[0, 8]);
    let windows = update_windows(fixture.route(), &fixture.sleepers, &changed).unwrap();
    assert_eq!(windows.len(), 2, "{windows:?}");
    let (full, _) = fixture.full();
    let f = &fixture;
    let local = fixture.local(&parts, &windows);
    let inside = |s: usize| windows.iter().any(|w| w.sleepers.contains(&s));
    assert!(changed.iter().all(|&s| inside(s)));
    let sleepers = f.sleepers.x_m.len();
    let mut outside_change: f64 = 0.0;
    for t in 0..2 {
        let axles = full.static_axle_n[t].len();
        for window in &windows {
            let span = window.sleepers.start * axles..window.sleepers.end * axles;
            for (name, a, b) in [
                ("ballast", &local.peak_n[t], &full.peak_n[t]),
                ("static", &local.static_n[t], &full.static_n[t]),
            ] {
                let error = largest_relative(a, b, span.clone());
                assert!(error < 0.01, "type {t} {name}: {error} in {window:?}");
            }
            // The wheel force per sleeper, the largest over its axles: one axle's entry is
            // the wheel's peak while it is the axle nearest the sleeper, which at a sleeper
            // where that changes during a weld's P1 peak (the coach, 6.7 x its static force
            // with contact loss) moves by several % between two step grids (the fast and the
            // reference integrator's full passes differ by 7 % there), not by the window.
            let largest = |values: &[f64], s: usize| {
                values[s * axles..(s + 1) * axles]
                    .iter()
                    .fold(0.0_f64, |m, v| m.max(*v))
            };
            for s in window.sleepers.clone() {
                let (x, y) = (largest(&local.wheel_n[t], s), largest(&full.wheel_n[t], s));
                assert!(
                    (x / y - 1.0).abs() < 0.01,
                    "type {t} wheel at sleeper {s}: {x} vs {y}"
                );
            }
        }
        for s in (0..sleepers).filter(|&s| !inside(s)) {
            let span = s * axles..(s + 1) * axles;
            assert_eq!(
                local.peak_n[t][span.clone()],
                before.peak_n[t][span.clone()]
            );
            assert_eq!(
                local.static_n[t][span.clone()],
                before.static_n[t][span.clone()]
            );
            assert_eq!(
                local.wheel_n[t][span.clone()],
                before.wheel_n[t][span.clone()]
            );
            // How much the full update moves the forces outside the windows: what the
            // run-out leaves out.
            outside_change =
                outside_change.max(largest_relative(&full.peak_n[t], &before.peak_n[t], span));
        }
    }
    eprintln!("largest change of a full update outside the windows: {outside_change:.2e}");
    assert!(outside_change < 0.01, "{outside_change}");
    // Section maxima: the touched sections' from the spliced forces, the others unchanged.
    for k in 0..f.ranges.len() {
        let (a, b) = f.sleepers.spans[k];
        let touched = (a..b).any(inside);
        let reference = if touched { &full } else { &before };
        for (name, x, y) in [
            (
                "wheel",
                local.section_wheel_n[k],
                reference.section_wheel_n[k],
            ),
            (
                "ballast",
                local.section_ballast_n[k],
                reference.section_ballast_n[k],
            ),
            (
                "coach wheel",
                local.type_wheel_n[1][k],
                reference.type_wheel_n[1][k],
            ),
        ] {
            if touched {
                assert!((x / y - 1.0).abs() < 0.01, "section {k} {name}: {x} vs {y}");
            } else {
                assert_eq!(x, y, "section {k} {name}");
            }
        }
    }
}

#[test]
fn local_windows_merge_when_their_runs_overlap_and_stop_at_the_route_ends() {
    let x_m: Vec<f64> = (0..1000).map(|i| 0.6 * i as f64).collect();
    let reach = Reach {
        back_m: 30.0,
        ahead_m: 50.0,
        lead_m: 40.0,
        tail_m: 40.0,
    };
    // The pass geometry: -40 m to 640 m at 0.1 m.
    let grid = (-40.0, 0.1, 6801);
    let sleeper = |x: f64| (x / 0.6).round() as usize;
    // Changes at 201 m and 351 m: the runs (change - 70 m to change + 90 m) overlap.
    let merged = local_windows(&[sleeper(201.0), sleeper(351.0)], &x_m, reach, grid).unwrap();
    assert_eq!(merged.len(), 1);
    let w = &merged[0];
    let (first, last) = (w.sleepers.start, w.sleepers.end - 1);
    assert!(
        x_m[first] >= 171.0 - 1e-9 && x_m[first - 1] < 171.0 - 1e-9,
        "{w:?}"
    );
    assert!(
        x_m[last] <= 401.0 + 1e-9 && x_m[last + 1] > 401.0 + 1e-9,
        "{w:?}"
    );
    // Samples from 131 m to 441 m (the first at -40 m).
    assert!(
        w.samples.0.abs_diff(1710) <= 1 && w.samples.1.abs_diff(4810) <= 1,
        "{w:?}"
    );
    // At 201 m and 371 m: two windows.
    let two = local_windows(&[sleeper(201.0), sleeper(371.0)], &x_m, reach, grid).unwrap();
    assert_eq!(two.len(), 2);
    // At the start the window runs from the pass geometry's first sample.
    let start = local_windows(&[0, 1], &x_m, reach, grid).unwrap();
    assert_eq!((start[0].sleepers.start, start[0].samples.0), (0, 0));
    let end = local_windows(&[999], &x_m, reach, grid).unwrap();
    assert_eq!((end[0].sleepers.end, end[0].samples.1), (1000, 6800));
    // Changes all along: no cheaper than the full update.
    let everywhere: Vec<usize> = (0..1000).step_by(50).collect();
    assert_eq!(local_windows(&everywhere, &x_m, reach, grid), None);
}

#[test]
fn a_forecast_with_local_updates_keeps_the_full_updates_section_sds() {
    // 480 m with welds, 40 m sections, the wagon and the coach, ballast variability and a
    // section-SD policy inspecting every 3 months: 4 realisations (ballast and tamping
    // streams of their own) with local and with full updates.
    let fixture = local_fixture();
    let mut s = forecast_settings(&fixture);
    s.maintenance = Some(sd_policy(0.6, 3.0, ""));
    let traffic = mixed_traffic(15_000.0);
    let run_with =
        |updates: ForceUpdates, seed: u64| forecast_with(&fixture, &s, &traffic, updates, seed);
    let horizon_sds_mm = |o: &Outcome| -> Vec<f64> {
        o.rows
            .iter()
            .filter(|r| r.cycle == s.cycles)
            .map(|r| 1e3 * r.quality.sd_d1_m)
            .collect()
    };
    let (mut local, mut full, mut tampings) = (Vec::new(), Vec::new(), [0, 0]);
    for seed in 1..=4 {
        let (l, f) = (
            run_with(ForceUpdates::Local, seed),
            run_with(ForceUpdates::Full, seed),
        );
        tampings[0] += l.events.len();
        tampings[1] += f.events.len();
        local.extend(horizon_sds_mm(&l));
        full.extend(horizon_sds_mm(&f));
    }
    assert!(tampings[1] >= 8, "{tampings:?}");
    // The mean section SD at the horizon within the Monte-Carlo noise of comparing two
    // forecasts of these realisations (two standard errors of the difference of the means).
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var / n)
    };
    let ((ml, vl), (mf, vf)) = (stats(&local), stats(&full));
    let noise = 2.0 * (vl + vf).sqrt();
    eprintln!(
        "horizon section SD: local {ml:.4} mm, full {mf:.4} mm (noise {noise:.4}); \
         tampings {tampings:?}"
    );
    assert!((ml - mf).abs() < noise, "{ml} vs {mf} mm, noise {noise}");
}

#[test]
fn a_local_update_on_the_beam_track_gives_the_full_updates_forces_in_its_window() {
    let beam = Solver::new(
        SolverKind::Beam,
        Track::load("hunt-standard").unwrap(),
        Options::default(),
    );
    let mut fixture = local_fixture_on(beam, 320.0, false);
    let (before, parts) = fixture.full();
    let changed = fixture.tamp(&[3]);
    let windows = update_windows(fixture.route(), &fixture.sleepers, &changed).unwrap();
    let (full, _) = fixture.full();
    let local = fixture.local(&parts, &windows);
    let [window] = &windows[..] else {
        panic!("{windows:?}")
    };
    let axles = full.static_axle_n[0].len();
    let span = window.sleepers.start * axles..window.sleepers.end * axles;
    let error = largest_relative(&local.peak_n[0], &full.peak_n[0], span.clone());
    assert!(error < 0.01, "ballast {error} in {window:?}");
    for i in (0..local.peak_n[0].len()).filter(|i| !span.contains(i)) {
        assert_eq!(local.peak_n[0][i], before.peak_n[0][i]);
    }
}

/// The fixture's sleepers of `sections` set to k times a tamper's residual shape about the
/// design level (0.5 mm, levels line + k shape with the line at 0), as the re-sizing of
/// [`Cycles::retarget`] leaves them; returns the sleepers whose level changed.
fn resize(fixture: &mut LocalFixture, sections: &[usize], k: f64) -> Vec<usize> {
    let before = fixture.sleepers.change_m.clone();
    for &j in sections {
        let (a, b) = fixture.sleepers.spans[j];
        for s in a..b {
            let x = fixture.sleepers.x_m[s];
            fixture.sleepers.change_m[s] = k * 0.5e-3 * ((x / 3.1).sin() + 0.5 * (x / 1.3).cos());
        }
    }
    changed_sleepers(&before, &fixture.sleepers.change_m)
}

#[test]
fn the_last_resizings_extrapolated_forces_match_a_pass_at_its_levels() {
    let mut fixture = local_fixture();
    let (_, mut parts) = fixture.full();
    // Section 2 at line speed, section 8 in the limited stretch; sizes 1 (after the work),
    // then 0.7 and 0.79: the second step -0.3 times the first, as the default scenario's
    // re-sizings take it (-0.21 to -0.46).
    let sections = [2, 8];
    let spans: Vec<(usize, usize)> = sections
        .iter()
        .map(|&j| fixture.sleepers.spans[j])
        .collect();
    let mut states = Vec::new();
    for k in [1.0, 0.7, 0.79] {
        let changed = resize(&mut fixture, &sections, k);
        let windows = update_windows(fixture.route(), &fixture.sleepers, &changed).unwrap();
        let vertical = fixture.vertical();
        let (forces, next) = local_forces(
            &fixture.profile,
            &vertical,
            &fixture.passes,
            &fixture.sleepers,
            &fixture.ranges,
            &fixture.settings,
            &parts,
            &windows,
        )
        .unwrap();
        parts = next.clone();
        states.push((fixture.sleepers.change_m.clone(), forces, next, windows));
    }
    let levels: Vec<&[f64]> = states.iter().map(|s| &s.0[..]).collect();
    let weights = resizing_weights(&spans, [levels[0], levels[1], levels[2]]).unwrap();
    for &w in &weights {
        assert!((w + 0.3).abs() < 1e-9, "{w}");
    }
    let (extrapolated, _) = extrapolated_parts(
        &states[0].2,
        &states[1].2,
        &weights,
        &fixture.passes,
        &fixture.sleepers.spans,
    );
    let (pass, previous) = (&states[2].1, &states[1].1);
    let windows = &states[1].3;
    let inside = |s: usize| windows.iter().any(|w| w.sleepers.contains(&s));
    let (mut error, mut stale) = (0.0_f64, 0.0_f64);
    for t in 0..2 {
        let axles = pass.static_axle_n[t].len();
        let n = pass.peak_n[t].len();
        error = error.max(largest_relative(
            &extrapolated.peak_n[t],
            &pass.peak_n[t],
            0..n,
        ));
        stale = stale.max(largest_relative(&previous.peak_n[t], &pass.peak_n[t], 0..n));
        let largest = |values: &[f64], s: usize| {
            values[s * axles..(s + 1) * axles]
                .iter()
                .fold(0.0_f64, |m, v| m.max(*v))
        };
        for s in 0..fixture.sleepers.x_m.len() {
            let (x, y) = (
                largest(&extrapolated.wheel_n[t], s),
                largest(&pass.wheel_n[t], s),
            );
            assert!(
                (x / y - 1.0).abs() < 0.01,
                "type {t} wheel at {s}: {x} vs {y}"
            );
            if !inside(s) {
                let span = s * axles..(s + 1) * axles;
                assert_eq!(
                    extrapolated.peak_n[t][span.clone()],
                    previous.peak_n[t][span]
                );
            }
        }
    }
    for k in 0..fixture.ranges.len() {
        let (x, y) = (extrapolated.section_ballast_n[k], pass.section_ballast_n[k]);
        assert!((x / y - 1.0).abs() < 0.002, "section {k}: {x} vs {y}");
    }
    eprintln!(
        "ballast forces after the last re-sizing: extrapolated {error:.2e}, \
         the forces before it {stale:.2e} off a pass"
    );
    assert!(
        stale > 0.002,
        "the last re-sizing should move the forces: {stale}"
    );
    assert!(error < 0.5 * stale && error < 0.002, "{error} vs {stale}");
    // Out-of-plan work elsewhere, or a step too far, needs a pass.
    let mut elsewhere = levels[2].to_vec();
    elsewhere[fixture.sleepers.spans[5].0] += 1e-4;
    assert!(resizing_weights(&spans, [levels[0], levels[1], &elsewhere]).is_none());
    let far: Vec<f64> = (0..elsewhere.len())
        .map(|s| 3.0 * levels[1][s] - 2.0 * levels[0][s])
        .collect();
    assert!(resizing_weights(&spans, [levels[0], levels[1], &far]).is_none());
}

#[test]
fn a_forecast_with_extrapolated_resizing_forces_keeps_the_passes_section_sds() {
    // The forecast of a_forecast_with_local_updates_keeps_the_full_updates_section_sds,
    // with each tamping's last re-sizing taking extrapolated forces against a pass.
    let fixture = local_fixture();
    let mut s = forecast_settings(&fixture);
    // The recovery read 60 days after the work, so every tamping is re-sized twice.
    s.maintenance = Some(policy(
        "trigger = { kind = \"section-sd\", limit_mm = 0.6 }\n\
         recovery = { model = \"audley-andrews\", intercept_mm = 0.2, slope = 0.2, \
         scatter_sd_mm = 0.0, recorded_after_days = 60 }\n\
         memory_fraction = 0.3\ninspection_interval_months = 3\n",
    ));
    let traffic = mixed_traffic(15_000.0);
    let run_with =
        |updates: ForceUpdates, seed: u64| forecast_with(&fixture, &s, &traffic, updates, seed);
    let (mut largest, mut differ, mut tampings) = (0.0_f64, false, [0, 0]);
    let (mut extrapolated, mut passes) = (Vec::new(), Vec::new());
    for seed in 1..=4 {
        let (x, p) = (
            run_with(ForceUpdates::Local, seed),
            run_with(ForceUpdates::LocalPasses, seed),
        );
        tampings[0] += x.events.len();
        tampings[1] += p.events.len();
        differ |= x.rows != p.rows;
        for (a, b) in x.rows.iter().zip(&p.rows) {
            largest = largest.max((a.quality.sd_d1_m - b.quality.sd_d1_m).abs());
            if a.cycle == s.cycles {
                extrapolated.push(1e3 * a.quality.sd_d1_m);
                passes.push(1e3 * b.quality.sd_d1_m);
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (me, mp) = (mean(&extrapolated), mean(&passes));
    // The Monte-Carlo noise of two forecasts of these realisations, as in the test above.
    let noise = 2.0 * (variance_of_mean(&extrapolated) + variance_of_mean(&passes)).sqrt();
    eprintln!(
        "horizon section SD: extrapolated {me:.4} mm, passes {mp:.4} mm (noise {noise:.4}); \
         largest section SD difference {:.4} mm; tampings {tampings:?}",
        1e3 * largest
    );
    assert!(
        tampings[1] >= 8 && differ,
        "{tampings:?} tampings, differ {differ}"
    );
    assert!((me - mp).abs() < noise, "{me} vs {mp} mm, noise {noise}");
}

/// The variance of the mean of `values` (the sample variance over their count).
fn variance_of_mean(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n
}
