//! Settlement tests: closed forms evaluated here from the equations, continuation properties,
//! the flat-track rule and parameter validation.

use super::varandas::power_sum;
use super::*;

const T: f64 = TONNE_FORCE_N;

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A static (flat-track) load: peak = static sleeper force.
fn static_load(axle_t: f64, sleeper_force_n: f64, deflection_m: f64) -> EffectiveLoad {
    EffectiveLoad::from_peak(axle_t * T, sleeper_force_n, sleeper_force_n, deflection_m).unwrap()
}

/// Runs `blocks` equal blocks of `total` passes and returns the settlement in m.
fn split_run(
    law: &dyn SettlementLaw,
    state: &mut SleeperState,
    load: EffectiveLoad,
    total: f64,
    blocks: usize,
) -> f64 {
    for _ in 0..blocks {
        law.advance(state, load, total / blocks as f64).unwrap();
    }
    state.settlement_m
}

/// Varandas' law by its definition, one pass at a time in the given order of load levels
/// F / F_0: u_n = (γ / M) ∫_0^{F_n} F^α (h(F) + 1)^(−β) dF, h(F) the earlier passes above F.
fn varandas_by_definition(law: &Varandas, order: &[f64]) -> f64 {
    let (alpha, beta) = (law.alpha, law.beta);
    let normalisation: f64 = (1..=law.reference_cycles as u64)
        .map(|n| (n as f64).powf(-beta))
        .sum::<f64>()
        / (alpha + 1.0);
    let mut seen: Vec<f64> = Vec::new();
    let mut total = 0.0;
    for &level in order {
        let mut edges: Vec<f64> = seen.iter().copied().filter(|&f| f < level).collect();
        edges.extend([0.0, level]);
        edges.sort_by(f64::total_cmp);
        edges.dedup();
        for pair in edges.windows(2) {
            let middle = 0.5 * (pair[0] + pair[1]);
            let exceeded = seen.iter().filter(|&&f| f > middle).count() as f64;
            let integral = (pair[1].powf(alpha + 1.0) - pair[0].powf(alpha + 1.0)) / (alpha + 1.0);
            total += integral * (exceeded + 1.0).powf(-beta);
        }
        seen.push(level);
    }
    law.gamma_mm * total / normalisation
}

/// Varandas' law for a whole histogram in closed form (order-independent): with H(f) the
/// passes above f = F / F_0 and P(H) = Σ_{k=1}^H k^(−β) summed term by term,
/// u = γ Σ_intervals (f_hi^(α+1) − f_lo^(α+1)) P(H) / Σ_{n=1}^{N_0} n^(−β)   (mm).
/// `levels` are (F / F_0, whole passes).
pub(crate) fn varandas_histogram_mm(law: &Varandas, levels: &[(f64, f64)]) -> f64 {
    let power = law.alpha + 1.0;
    let partial =
        |count: f64| -> f64 { (1..=count as u64).map(|k| (k as f64).powf(-law.beta)).sum() };
    let mut sorted = levels.to_vec();
    sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut above, mut total) = (0.0, 0.0);
    for (i, &(level, passes)) in sorted.iter().enumerate() {
        above += passes;
        let lower = sorted.get(i + 1).map_or(0.0, |next| next.0);
        total += (level.powf(power) - lower.powf(power)) * partial(above);
    }
    law.gamma_mm * total / partial(law.reference_cycles)
}

/// Mixed traffic on a fresh sleeper, by each law's closed form for a mix (evaluated here from
/// the equations, not by the laws' code): `levels` are (axle load t, sleeper force kN,
/// deflection mm, whole passes); returns the settlement in mm. BR lateral is not vertical.
pub(crate) fn closed_form_mix_mm(law: &Law, levels: &[(f64, f64, f64, f64)]) -> f64 {
    let passes: f64 = levels.iter().map(|l| l.3).sum();
    let tonnage_t: f64 = levels.iter().map(|l| l.0 * l.3).sum();
    match law {
        // Hunt eq. 5.2 then eq. 5.1.
        Law::Shenton(law) => {
            let b = law.consolidation_exponent;
            let fifth: f64 = levels.iter().map(|l| l.3 * l.0.powf(1.0 / b)).sum();
            let equivalent_t = (fifth / passes).powf(b);
            law.sleeper_factor * equivalent_t / law.reference_axle_load_t
                * (law.consolidation_coefficient * passes.powf(b) + law.linear_coefficient * passes)
        }
        Law::Sato(law) => {
            let x = tonnage_t / 1e6;
            law.gamma_mm * (1.0 - (-law.alpha_per_mgt * x).exp()) + law.beta_mm_per_mgt * x
        }
        Law::OreD117(law) => (law.settlement_at_reference_mm
            + law.slope_mm_per_decade * (tonnage_t / law.reference_tonnage_t).log10())
        .max(0.0),
        Law::Guerin(law) => levels
            .iter()
            .map(|l| law.alpha_mm_per_cycle * l.2.powf(law.beta) * l.3)
            .sum(),
        Law::Varandas(law) => {
            let histogram: Vec<(f64, f64)> = levels
                .iter()
                .map(|l| (l.1 / law.reference_force_kn, l.3))
                .collect();
            varandas_histogram_mm(law, &histogram)
        }
        // Equivalent passes at σ_s: (ε / a)^(1/b) = Σ N_i (σ_i / σ_s)^(m/b).
        Law::LiSelig(law) => {
            let (a, b, m) = law.coefficients();
            let equivalent: f64 = levels
                .iter()
                .map(|l| l.3 * (l.1 * law.stress_kpa_per_kn / law.strength_kpa).powf(m / b))
                .sum();
            a * equivalent.powf(b) / 100.0 * law.thickness_m * 1e3
        }
        Law::BrLateral(_) => panic!("br-lateral is a lateral law"),
    }
}

/// Four load levels of one cycle: (axle load t, sleeper force kN, deflection mm, passes).
pub(crate) const MIXED_LEVELS: [(f64, f64, f64, f64); 4] = [
    (25.0, 78.0, 1.3, 3000.0),
    (8.5, 26.0, 0.45, 9000.0),
    (17.0, 52.0, 0.9, 5000.0),
    (22.5, 70.0, 1.15, 2000.0),
];

fn li_selig() -> LiSelig {
    LiSelig::new(SoilClass::CL, 2.0, 100.0, 0.4)
}

pub(crate) fn every_law() -> Vec<Law> {
    vec![
        Law::Shenton(Shenton::default()),
        Law::BrLateral(BrLateral::default()),
        Law::Sato(Sato {
            gamma_mm: 3.0,
            alpha_per_mgt: 0.5,
            beta_mm_per_mgt: 0.2,
        }),
        Law::OreD117(OreD117 {
            settlement_at_reference_mm: 4.0,
            slope_mm_per_decade: 2.0,
            reference_tonnage_t: 2e6,
        }),
        Law::Guerin(Guerin {
            alpha_mm_per_cycle: 1e-6,
            beta: 2.0,
        }),
        Law::Varandas(Varandas::default()),
        Law::LiSelig(li_selig()),
    ]
}

#[test]
fn shenton_reproduces_eq_5_1_at_25_t_and_800000_axles() {
    let law = Shenton::default();
    let mut state = SleeperState::default();
    let load = static_load(25.0, 80e3, 1e-3);
    let increment = law.advance(&mut state, load, 800_000.0).unwrap();
    let expected_mm = 1.1 * (25.0 / 20.0) * (0.69 * 800_000f64.powf(0.2) + 2.7e-6 * 800_000.0);
    assert!(
        relative(increment * 1e3, expected_mm) < 1e-12,
        "{increment} vs {expected_mm}"
    );
    assert!(
        (expected_mm - 17.35).abs() < 0.01,
        "sanity of the hand value: {expected_mm}"
    );
}

#[test]
fn shenton_lift_term_after_tamping() {
    let law = Shenton::default();
    let mut state = SleeperState::default();
    law.advance(&mut state, static_load(25.0, 80e3, 1e-3), 1e6)
        .unwrap();
    state.tamp(8.0, 1.0);
    assert_eq!(
        (state.settlement_m, state.cycles, state.lift_mm),
        (0.0, 0.0, 8.0)
    );
    law.advance(&mut state, static_load(20.0, 80e3, 1e-3), 1e5)
        .unwrap();
    let expected_mm = 1.1 * ((0.69 + 0.028 * 8.0) * 1e5f64.powf(0.2) + 2.7e-6 * 1e5);
    assert!(relative(state.settlement_m * 1e3, expected_mm) < 1e-12);
}

#[test]
fn nonlinear_laws_give_the_same_settlement_in_one_or_ten_cycles() {
    let load = static_load(22.5, 70e3, 1.2e-3).with_lateral_ratio(0.3);
    for law in every_law() {
        let mut one = SleeperState::new(1.3);
        let mut ten = SleeperState::new(1.3);
        one.tamp(3.0, 1.0);
        ten.tamp(3.0, 1.0);
        let whole = split_run(&law, &mut one, load, 2e6, 1);
        let split = split_run(&law, &mut ten, load, 2e6, 10);
        assert!(whole > 0.0, "{}", law.name());
        assert!(
            relative(split, whole) < 1e-9,
            "{}: {split} vs {whole}",
            law.name()
        );
    }
}

#[test]
fn a_switch_to_a_heavier_load_lies_between_light_continuation_and_fresh_heavy_track() {
    let light = static_load(10.0, 30e3, 0.5e-3).with_lateral_ratio(0.1);
    let heavy = static_load(25.0, 75e3, 1.2e-3).with_lateral_ratio(0.4);
    for law in every_law() {
        let mut switched = SleeperState::default();
        law.advance(&mut switched, light, 5e5).unwrap();
        let increment = law.advance(&mut switched, heavy, 5e5).unwrap();
        let mut light_only = SleeperState::default();
        law.advance(&mut light_only, light, 5e5).unwrap();
        let light_increment = law.advance(&mut light_only, light, 5e5).unwrap();
        let fresh_heavy = law
            .advance(&mut SleeperState::default(), heavy, 5e5)
            .unwrap();
        let tolerance = 1e-12 * fresh_heavy;
        assert!(increment + tolerance >= light_increment, "{}", law.name());
        assert!(increment <= fresh_heavy + tolerance, "{}", law.name());
    }
}

#[test]
fn eq_5_2_is_the_fifth_power_mean_over_axles() {
    let expected_t = ((25f64.powi(5) + 3.0 * 10f64.powi(5)) / 4.0).powf(0.2);
    assert!(relative(power_mean(&[25.0, 10.0], &[1.0, 3.0], 5.0), expected_t) < 1e-14);
    let law = Shenton::default();
    let blocks = [
        LoadBlock::new(static_load(25.0, 80e3, 1e-3), 100.0),
        LoadBlock::new(static_load(10.0, 32e3, 0.4e-3), 300.0),
    ];
    let mixed = law
        .advance_cycle(&mut SleeperState::default(), &blocks)
        .unwrap();
    let expected_mm = law.settlement_mm(expected_t, 400.0, 0.0);
    assert!(relative(mixed * 1e3, expected_mm) < 1e-12);
}

#[test]
fn power_mean_does_not_overflow_with_steep_exponents() {
    let mean = power_mean(&[2e5, 1e5], &[1.0, 1.0], 17.0);
    let expected = 2e5 * ((1.0 + 0.5f64.powi(17)) / 2.0).powf(1.0 / 17.0);
    assert!(relative(mean, expected) < 1e-14);
}

#[test]
fn flat_track_with_one_vehicle_settles_uniformly_by_the_laws_amount() {
    let static_force_n = 25.0 * T / 2.0 * 0.45;
    let deflection_m = 1.1e-3;
    let vehicles = 200_000.0;
    let law = Shenton::default();
    let mut levels = Vec::new();
    for _sleeper in 0..40 {
        let mut state = SleeperState::default();
        let load = EffectiveLoad::from_peak(25.0 * T, static_force_n, static_force_n, deflection_m)
            .unwrap();
        let axles = [LoadBlock::new(load, vehicles); 4];
        levels.push(law.advance_cycle(&mut state, &axles).unwrap());
        assert_eq!(state.cycles, 800_000.0);
    }
    let expected_m = 1.1 * 1.25 * (0.69 * 800_000f64.powf(0.2) + 2.7e-6 * 800_000.0) * 1e-3;
    for level in &levels {
        assert!(relative(*level, expected_m) < 1e-12);
    }
    for law in every_law() {
        let load = static_load(25.0, static_force_n, deflection_m).with_lateral_ratio(0.2);
        let axles = [LoadBlock::new(load, vehicles); 4];
        let first = law
            .advance_cycle(&mut SleeperState::default(), &axles)
            .unwrap();
        let whole = law
            .advance(&mut SleeperState::default(), load, 4.0 * vehicles)
            .unwrap();
        assert!(first > 0.0, "{}", law.name());
        assert!(relative(first, whole) < 1e-12, "{}", law.name());
    }
}

#[test]
fn the_ratio_rule_scales_every_magnitude_by_the_dynamic_factor() {
    let load = EffectiveLoad::from_peak(20.0 * T, 60e3, 90e3, 1e-3).unwrap();
    assert!(relative(load.axle_load_n, 30.0 * T) < 1e-14);
    assert_eq!(load.sleeper_force_n, 90e3);
    assert!(relative(load.deflection_m, 1.5e-3) < 1e-14);
    assert!(EffectiveLoad::from_peak(20.0 * T, 0.0, 90e3, 1e-3).is_err());
}

#[test]
fn br_lateral_closed_form_and_mixed_load_form() {
    let law = BrLateral::default();
    let mut state = SleeperState::default();
    law.advance(
        &mut state,
        EffectiveLoad::default().with_lateral_ratio(0.3),
        1e5,
    )
    .unwrap();
    let expected_mm = 0.0324 * 2.1f64.powf(10.0 * 0.3) * 1e5f64.powf(0.25);
    assert!(relative(state.settlement_m * 1e3, expected_mm) < 1e-12);
    assert!(relative(law.shift_mm(0.3, 1e5), expected_mm) < 1e-14);

    law.advance(
        &mut state,
        EffectiveLoad::default().with_lateral_ratio(0.5),
        3e4,
    )
    .unwrap();
    let mixed_mm =
        0.0324 * (1e5 * 2.1f64.powf(40.0 * 0.3) + 3e4 * 2.1f64.powf(40.0 * 0.5)).powf(0.25);
    assert!(relative(state.settlement_m * 1e3, mixed_mm) < 1e-12);

    let blocks = [
        LoadBlock::new(EffectiveLoad::default().with_lateral_ratio(0.5), 3e4),
        LoadBlock::new(EffectiveLoad::default().with_lateral_ratio(0.3), 1e5),
    ];
    let one_cycle = law
        .advance_cycle(&mut SleeperState::default(), &blocks)
        .unwrap();
    assert!(relative(one_cycle * 1e3, mixed_mm) < 1e-12);
}

#[test]
fn sato_and_ore_closed_forms_in_effective_tonnage() {
    let sato = Sato {
        gamma_mm: 3.0,
        alpha_per_mgt: 0.5,
        beta_mm_per_mgt: 0.2,
    };
    let mut state = SleeperState::default();
    sato.advance(&mut state, static_load(25.0, 80e3, 1e-3), 200_000.0)
        .unwrap();
    let mgt: f64 = 25.0 * 200_000.0 / 1e6;
    let expected_mm = 3.0 * (1.0 - (-0.5 * mgt).exp()) + 0.2 * mgt;
    assert!(relative(state.settlement_m * 1e3, expected_mm) < 1e-12);

    let ore = OreD117 {
        settlement_at_reference_mm: 4.0,
        slope_mm_per_decade: 2.0,
        reference_tonnage_t: 2e6,
    };
    assert!(relative(ore.settlement_mm(2e6), 4.0) < 1e-14);
    assert!(relative(ore.settlement_mm(2e7), 6.0) < 1e-14);
    assert_eq!(ore.settlement_mm(2e6 * 10f64.powf(-2.5)), 0.0);
    let mut state = SleeperState::default();
    ore.advance(&mut state, static_load(20.0, 60e3, 1e-3), 1e6)
        .unwrap();
    assert!(relative(state.settlement_m * 1e3, 4.0 + 2.0 * 10f64.log10()) < 1e-12);
}

#[test]
fn guerin_is_linear_in_passes_at_the_deflection_power() {
    let law = Guerin {
        alpha_mm_per_cycle: 2e-6,
        beta: 1.5,
    };
    let load = EffectiveLoad::from_peak(20.0 * T, 60e3, 72e3, 1.0e-3).unwrap();
    let mut state = SleeperState::default();
    law.advance(&mut state, load, 1e6).unwrap();
    let expected_mm = 2e-6 * 1.2f64.powf(1.5) * 1e6;
    assert!(relative(state.settlement_m * 1e3, expected_mm) < 1e-12);
}

#[test]
fn li_selig_zero_load_gives_zero_and_strain_scales_as_n_to_the_b() {
    let law = li_selig();
    let mut state = SleeperState::default();
    assert_eq!(
        law.advance(&mut state, EffectiveLoad::default(), 1e6)
            .unwrap(),
        0.0
    );
    let force_n = 60e3;
    let single = law
        .advance(
            &mut SleeperState::default(),
            static_load(20.0, force_n, 1e-3),
            1e5,
        )
        .unwrap();
    let eightfold = law
        .advance(
            &mut SleeperState::default(),
            static_load(20.0, force_n, 1e-3),
            8e5,
        )
        .unwrap();
    assert!(relative(eightfold / single, 8f64.powf(0.16)) < 1e-12);
    let stress_kpa = 60.0 * 0.4;
    let expected_m = 1.1 * (stress_kpa / 100.0f64).powf(2.0) * 1e5f64.powf(0.16) / 100.0 * 2.0;
    assert!(relative(single, expected_m) < 1e-12);
    assert_eq!(SoilClass::CH.coefficients(), (1.2, 0.18, 2.4));
}

#[test]
fn varandas_constant_reference_load_for_reference_cycles_gives_gamma() {
    let law = Varandas::default();
    let load = static_load(10.0, 50e3, 1e-3);
    let mut state = SleeperState::default();
    law.advance(&mut state, load, 1e6).unwrap();
    assert!(relative(state.settlement_m * 1e3, 10.0) < 1e-12);
    let mut split = SleeperState::default();
    for _ in 0..10 {
        law.advance(&mut split, load, 1e5).unwrap();
    }
    assert!(relative(split.settlement_m * 1e3, 10.0) < 1e-9);
    assert_eq!(split.history_len(), 1);
}

#[test]
fn power_sums_match_brute_force() {
    for &(first, count, s) in &[
        (1.0, 1e6, 0.82),
        (123_457.0, 98_765.0, 0.82),
        (3.0, 500.0, 1.0),
        (1.0, 2e5, 0.0),
    ] {
        let brute: f64 = (0..count as u64).map(|j| (first + j as f64).powf(-s)).sum();
        assert!(
            relative(power_sum(first, count, s), brute) < 1e-10,
            "{first} {count} {s}"
        );
    }
}

#[test]
fn varandas_blocks_equal_pass_by_pass_histogram_integral() {
    let law = Varandas {
        reference_cycles: 100.0,
        ..Varandas::default()
    };
    let blocks = [
        (1.0, 80.0),
        (0.6, 120.0),
        (1.3, 70.0),
        (0.9, 130.0),
        (1.3, 5.0),
    ];
    let mut state = SleeperState::default();
    for &(level, passes) in &blocks {
        law.advance(&mut state, static_load(10.0, level * 50e3, 1e-3), passes)
            .unwrap();
    }
    let order: Vec<f64> = blocks
        .iter()
        .flat_map(|&(level, passes)| std::iter::repeat_n(level, passes as usize))
        .collect();
    let expected_mm = varandas_by_definition(&law, &order);
    assert!(
        relative(state.settlement_m * 1e3, expected_mm) < 1e-9,
        "{} vs {expected_mm}",
        state.settlement_m * 1e3
    );
    assert_eq!(state.history_len(), 4);
}

#[test]
fn tamping_and_renewal_reset_the_state() {
    let law = Varandas::default();
    let mut state = SleeperState::new(1.2);
    law.advance(&mut state, static_load(10.0, 60e3, 1e-3), 1e5)
        .unwrap();
    state.tamp(-2.0, 1.1);
    assert_eq!(
        (
            state.settlement_m,
            state.tonnage_t,
            state.lift_mm,
            state.tampings
        ),
        (0.0, 0.0, 0.0, 1)
    );
    assert_eq!(state.history_len(), 0);
    assert!(relative(state.rate_factor(), 1.2 * 1.1) < 1e-15);
    state.tamp(5.0, 1.1);
    state.renew();
    assert_eq!(
        (state.lift_mm, state.tampings, state.deterioration_factor),
        (0.0, 0, 1.0)
    );
    assert_eq!(state.variability_factor, 1.2);
}

#[test]
fn rate_factor_scales_settlement() {
    for law in every_law() {
        let load = static_load(20.0, 60e3, 1e-3).with_lateral_ratio(0.2);
        let nominal = law
            .advance(&mut SleeperState::default(), load, 1e6)
            .unwrap();
        let mut state = SleeperState::new(1.5);
        let increment = law.advance(&mut state, load, 5e5).unwrap()
            + law.advance(&mut state, load, 5e5).unwrap();
        assert!(relative(increment, 1.5 * nominal) < 1e-9, "{}", law.name());
    }
}

#[test]
fn non_finite_inputs_are_refused() {
    let load = EffectiveLoad {
        axle_load_n: f64::NAN,
        ..EffectiveLoad::default()
    };
    for law in every_law() {
        assert!(
            law.advance(&mut SleeperState::default(), load, 1.0)
                .is_err(),
            "{}",
            law.name()
        );
        let good = static_load(20.0, 60e3, 1e-3);
        assert!(
            law.advance(&mut SleeperState::default(), good, f64::INFINITY)
                .is_err()
        );
        assert!(law.advance(&mut SleeperState::new(0.0), good, 1.0).is_err());
    }
}

#[test]
fn bad_parameters_name_the_field() {
    let error = Shenton::new(-1.0).unwrap_err().to_string();
    assert!(
        error.contains("shenton.sleeper_factor") && error.contains("> 0"),
        "{error}"
    );
    let law = Law::LiSelig(LiSelig {
        b: Some(1.5),
        ..li_selig()
    });
    let error = law.validate("route.ballast").unwrap_err().to_string();
    assert!(
        error.contains("route.ballast.b") && error.contains("(0, 1)"),
        "{error}"
    );
    let error = Law::Guerin(Guerin {
        alpha_mm_per_cycle: f64::NAN,
        beta: 1.0,
    })
    .validate("x")
    .unwrap_err()
    .to_string();
    assert!(error.contains("x.alpha_mm_per_cycle"), "{error}");
    for law in every_law() {
        law.validate("ok").unwrap();
    }
}

#[test]
fn laws_deserialise_with_defaults_and_refuse_unknown_or_missing_fields() {
    let law: Law = toml::from_str("law = \"shenton\"\nsleeper_factor = 1.2").unwrap();
    assert_eq!(
        law,
        Law::Shenton(Shenton {
            sleeper_factor: 1.2,
            ..Shenton::default()
        })
    );
    let law: Law = toml::from_str("law = \"li-selig\"\nsoil = \"CH\"\nthickness_m = 1.0\nstrength_kpa = 90.0\nstress_kpa_per_kn = 0.3").unwrap();
    assert!(matches!(
        law,
        Law::LiSelig(LiSelig {
            soil: SoilClass::CH,
            ..
        })
    ));
    let unknown = toml::from_str::<Law>("law = \"shenton\"\nsleeper_facter = 1.2")
        .unwrap_err()
        .to_string();
    assert!(unknown.contains("sleeper_facter"), "{unknown}");
    let missing = toml::from_str::<Law>("law = \"ore-d117\"\nslope_mm_per_decade = 2.0")
        .unwrap_err()
        .to_string();
    assert!(missing.contains("settlement_at_reference_mm"), "{missing}");
    let round_trip: Law = toml::from_str(&toml::to_string(&every_law()[2]).unwrap()).unwrap();
    assert_eq!(round_trip, every_law()[2]);
}

#[test]
fn pure_power_laws_do_not_depend_on_how_the_blocks_of_a_cycle_are_ordered() {
    let pure_shenton = Shenton {
        linear_coefficient: 0.0,
        ..Shenton::default()
    };
    let laws: Vec<Box<dyn SettlementLaw>> = vec![
        Box::new(pure_shenton),
        Box::new(li_selig()),
        Box::new(Guerin {
            alpha_mm_per_cycle: 1e-6,
            beta: 1.7,
        }),
        Box::new(BrLateral::default()),
        Box::new(Sato {
            gamma_mm: 3.0,
            alpha_per_mgt: 0.5,
            beta_mm_per_mgt: 0.2,
        }),
    ];
    let heavy = static_load(25.0, 80e3, 1.3e-3).with_lateral_ratio(0.35);
    let light = static_load(12.0, 40e3, 0.6e-3).with_lateral_ratio(-0.1);
    for law in &laws {
        let blocks = [LoadBlock::new(heavy, 3e5), LoadBlock::new(light, 7e5)];
        let mixed = law
            .advance_cycle(&mut SleeperState::default(), &blocks)
            .unwrap();
        let mut sequential = SleeperState::default();
        law.advance(&mut sequential, light, 7e5).unwrap();
        law.advance(&mut sequential, heavy, 3e5).unwrap();
        assert!(
            relative(mixed, sequential.settlement_m) < 1e-9,
            "{}: {mixed} vs {}",
            law.name(),
            sequential.settlement_m
        );
    }
}

#[test]
fn shenton_eq_5_2_overweights_the_linear_term_for_mixed_traffic() {
    // Eq. 5.2 neglects the linear term (Hunt), so with it the mix is an approximation:
    // pin its size for a 25 t / 12 t mix at 10^6 passes so a change of rule shows.
    let law = Shenton::default();
    let heavy = static_load(25.0, 80e3, 1e-3);
    let light = static_load(12.0, 40e3, 1e-3);
    let blocks = [LoadBlock::new(heavy, 3e5), LoadBlock::new(light, 7e5)];
    let mixed = law
        .advance_cycle(&mut SleeperState::default(), &blocks)
        .unwrap();
    let mut sequential = SleeperState::default();
    law.advance(&mut sequential, light, 7e5).unwrap();
    law.advance(&mut sequential, heavy, 3e5).unwrap();
    // The 5th-power mean also scales the linear term, which is additive in A N: for this mix
    // eq. 5.2 settles more than the sequential (strain-hardening) run, by about a tenth.
    let excess = mixed / sequential.settlement_m - 1.0;
    assert!(excess > 0.05 && excess < 0.2, "{excess}");
}

/// The blocks of `levels` as effective loads (deflection as given, not from the ratio rule).
fn blocks_of(levels: &[(f64, f64, f64, f64)]) -> Vec<LoadBlock> {
    levels
        .iter()
        .map(|&(axle_t, force_kn, deflection_mm, passes)| {
            let load = EffectiveLoad {
                axle_load_n: axle_t * T,
                sleeper_force_n: force_kn * 1e3,
                deflection_m: deflection_mm * 1e-3,
                lateral_ratio: 0.0,
            };
            LoadBlock::new(load, passes)
        })
        .collect()
}

#[test]
fn every_vertical_law_applies_mixed_traffic_by_its_closed_form() {
    for law in every_law() {
        if matches!(law, Law::BrLateral(_)) {
            continue;
        }
        let expected_mm = closed_form_mix_mm(&law, &MIXED_LEVELS);
        let mut state = SleeperState::default();
        let increment = law
            .advance_cycle(&mut state, &blocks_of(&MIXED_LEVELS))
            .unwrap();
        assert!(expected_mm > 0.0, "{}", law.name());
        assert!(
            relative(increment * 1e3, expected_mm) < 1e-9,
            "{}: {} mm vs {expected_mm} mm",
            law.name(),
            increment * 1e3
        );
        assert_eq!(state.cycles, 19_000.0, "{}", law.name());
        // Any order of the blocks gives the same cycle (Shenton: eq. 5.2 is symmetric).
        let mut reversed = blocks_of(&MIXED_LEVELS);
        reversed.reverse();
        let again = law
            .advance_cycle(&mut SleeperState::default(), &reversed)
            .unwrap();
        assert!(relative(again, increment) < 1e-12, "{}", law.name());
    }
}

#[test]
fn br_lateral_applies_mixed_traffic_by_hunts_mixed_load_form() {
    let law = BrLateral::default();
    let levels = [(0.1, 4000.0), (0.35, 500.0), (0.22, 1500.0)];
    let blocks: Vec<LoadBlock> = levels
        .iter()
        .map(|&(r, n)| LoadBlock::new(EffectiveLoad::default().with_lateral_ratio(r), n))
        .collect();
    // δ = C [Σ N_i B^(4 s (L/P)_i)]^e with C = 0.0324 mm, B = 2.1, 4 s = 40, e = 0.25.
    let sum: f64 = levels.iter().map(|&(r, n)| n * 2.1f64.powf(40.0 * r)).sum();
    let expected_mm = 0.0324 * sum.powf(0.25);
    let shift = law
        .advance_cycle(&mut SleeperState::default(), &blocks)
        .unwrap();
    assert!(relative(shift * 1e3, expected_mm) < 1e-12);
}

#[test]
fn varandas_cycles_of_mixed_traffic_equal_the_law_pass_by_pass_interleaved() {
    let law = Varandas {
        reference_cycles: 200.0,
        ..Varandas::default()
    };
    // Two cycles of three levels, the passes of each cycle interleaved (as real traffic).
    let cycles = [
        [(1.2, 30.0), (0.5, 60.0), (0.8, 40.0)],
        [(1.0, 30.0), (0.5, 60.0), (1.4, 10.0)],
    ];
    let mut state = SleeperState::default();
    let mut order = Vec::new();
    for cycle in &cycles {
        let blocks: Vec<LoadBlock> = cycle
            .iter()
            .map(|&(level, n)| LoadBlock::new(static_load(10.0, level * 50e3, 1e-3), n))
            .collect();
        law.advance_cycle(&mut state, &blocks).unwrap();
        let most = cycle.iter().map(|c| c.1 as usize).max().unwrap();
        for pass in 0..most {
            for &(level, n) in cycle {
                if pass < n as usize {
                    order.push(level);
                }
            }
        }
    }
    let expected_mm = varandas_by_definition(&law, &order);
    assert!(
        relative(state.settlement_m * 1e3, expected_mm) < 1e-9,
        "{} mm vs {expected_mm} mm",
        state.settlement_m * 1e3
    );
    // 0.5 appears in both cycles: one history entry.
    assert_eq!(state.history_len(), 5);
}

#[test]
fn varandas_two_traffic_types_exact_and_the_power_mean_26_7_percent_low() {
    // The cross-check's case: 10 000 passes each at 41.87 and 20.93 kN sleeper force.
    let law = Varandas::default();
    let (heavy, light) = (41.87, 20.93);
    let exact_mm = varandas_histogram_mm(&law, &[(heavy / 50.0, 1e4), (light / 50.0, 1e4)]);
    let blocks = [
        LoadBlock::new(static_load(10.0, heavy * 1e3, 1e-3), 1e4),
        LoadBlock::new(static_load(5.0, light * 1e3, 1e-3), 1e4),
    ];
    let cycle = law
        .advance_cycle(&mut SleeperState::default(), &blocks)
        .unwrap();
    assert!(
        relative(cycle * 1e3, exact_mm) < 1e-9,
        "{} vs {exact_mm}",
        cycle * 1e3
    );
    // The former rule: one equivalent load, the power mean with exponent α + 1, for 2×10⁴ passes.
    let mean_kn = power_mean(&[heavy, light], &[1.0, 1.0], 1.6);
    let mean_mm = varandas_histogram_mm(&law, &[(mean_kn / 50.0, 2e4)]);
    let shortfall = 1.0 - mean_mm / exact_mm;
    assert!((shortfall - 0.267).abs() < 0.0005, "{shortfall}");
}

#[test]
fn a_tapered_tamping_settles_by_its_shares_of_a_fresh_and_an_old_bed() {
    // Layers in series (SleeperState::taper_tamping): a run-out sleeper's increment is the
    // disturbed share of the fresh bed's plus the rest of the old bed's, for every law, and a
    // second taper keeps the first one's parts.
    let blocks = [LoadBlock::new(
        static_load(22.5, 70e3, 1.2e-3).with_lateral_ratio(0.3),
        1e5,
    )];
    for law in every_law() {
        let mut old = SleeperState::new(1.2);
        law.advance_bed(&mut old, &blocks).unwrap();
        let mut fresh = old.clone();
        fresh.tamp(6.0, 1.1);
        let step = |state: &SleeperState| law.advance_bed(&mut state.clone(), &blocks).unwrap();
        for share in [0.0, 0.25, 1.0] {
            let mut tapered = fresh.clone();
            tapered.taper_tamping(&old, share);
            let expected = share * step(&fresh) + (1.0 - share) * step(&old);
            assert!(
                relative(step(&tapered), expected) < 1e-12,
                "{:?}: share {share}",
                law.reads()
            );
            // Tapered again at 0.5: half fresh, half the tapered bed.
            let mut again = fresh.clone();
            again.taper_tamping(&tapered, 0.5);
            let expected = 0.5 * step(&fresh) + 0.5 * step(&tapered);
            assert!(
                relative(step(&again), expected) < 1e-12,
                "{:?}",
                law.reads()
            );
        }
        // A full tamping forgets the parts.
        let mut tapered = fresh.clone();
        tapered.taper_tamping(&old, 0.25);
        tapered.tamp(6.0, 1.0);
        assert_eq!(tapered.disturbed_share(), 1.0);
    }
}
