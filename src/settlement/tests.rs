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

fn li_selig() -> LiSelig {
    LiSelig::new(SoilClass::CL, 2.0, 100.0, 0.4)
}

fn every_law() -> Vec<Law> {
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
    let mut mix = Shenton::default().mix();
    mix.add(static_load(25.0, 80e3, 1e-3), 100.0);
    mix.add(static_load(10.0, 32e3, 0.4e-3), 300.0);
    let (load, passes) = mix.finish();
    assert_eq!(passes, 400.0);
    assert!(relative(load.axle_load_t(), expected_t) < 1e-14);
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
        let mut mix = law.mix();
        for _axle in 0..4 {
            let load =
                EffectiveLoad::from_peak(25.0 * T, static_force_n, static_force_n, deflection_m)
                    .unwrap();
            mix.add(load, vehicles);
        }
        let (load, passes) = mix.finish();
        assert_eq!(passes, 800_000.0);
        levels.push(law.advance(&mut state, load, passes).unwrap());
    }
    let expected_m = 1.1 * 1.25 * (0.69 * 800_000f64.powf(0.2) + 2.7e-6 * 800_000.0) * 1e-3;
    for level in &levels {
        assert!(relative(*level, expected_m) < 1e-12);
    }
    for law in every_law() {
        let mut mix = law.mix();
        for _axle in 0..4 {
            mix.add(
                static_load(25.0, static_force_n, deflection_m).with_lateral_ratio(0.2),
                vehicles,
            );
        }
        let (load, passes) = mix.finish();
        assert!(relative(load.axle_load_t(), 25.0) < 1e-14, "{}", law.name());
        let first = law
            .advance(&mut SleeperState::default(), load, passes)
            .unwrap();
        let again = law
            .advance(&mut SleeperState::default(), load, passes)
            .unwrap();
        assert!(first > 0.0 && first == again, "{}", law.name());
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

    let mut mix = law.mix();
    mix.add(EffectiveLoad::default().with_lateral_ratio(0.3), 1e5);
    mix.add(EffectiveLoad::default().with_lateral_ratio(0.5), 3e4);
    let (load, passes) = mix.finish();
    let mean = (1e5 * 2.1f64.powf(12.0) + 3e4 * 2.1f64.powf(20.0)) / 1.3e5;
    assert!(relative(2.1f64.powf(10.0 * load.lateral_ratio), mean.powf(0.25)) < 1e-12);
    let equivalent = law
        .advance(&mut SleeperState::default(), load, passes)
        .unwrap();
    assert!(relative(equivalent * 1e3, mixed_mm) < 1e-12);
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
    // The definition, one pass at a time: h(F) counts earlier passes with a larger load.
    let (alpha, beta) = (0.6, 0.82);
    let normalisation: f64 = (1..=100).map(|n| (n as f64).powf(-beta)).sum::<f64>() / (alpha + 1.0);
    let mut seen: Vec<f64> = Vec::new();
    let mut total = 0.0;
    for &(level, passes) in &blocks {
        for _ in 0..passes as usize {
            let mut edges: Vec<f64> = seen.iter().copied().filter(|&f| f < level).collect();
            edges.extend([0.0, level]);
            edges.sort_by(f64::total_cmp);
            edges.dedup();
            for pair in edges.windows(2) {
                let middle = 0.5 * (pair[0] + pair[1]);
                let exceeded = seen.iter().filter(|&&f| f > middle).count() as f64;
                let integral =
                    (pair[1].powf(alpha + 1.0) - pair[0].powf(alpha + 1.0)) / (alpha + 1.0);
                total += integral * (exceeded + 1.0).powf(-beta);
            }
            seen.push(level);
        }
    }
    let expected_mm = 10.0 * total / normalisation;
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
fn the_mix_exponent_makes_pure_power_laws_independent_of_how_loads_are_grouped() {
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
        let mut mix = law.mix();
        mix.add(heavy, 3e5);
        mix.add(light, 7e5);
        let (load, passes) = mix.finish();
        let mixed = law
            .advance(&mut SleeperState::default(), load, passes)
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
    let mut mix = law.mix();
    mix.add(heavy, 3e5);
    mix.add(light, 7e5);
    let (load, passes) = mix.finish();
    let mixed = law
        .advance(&mut SleeperState::default(), load, passes)
        .unwrap();
    let mut sequential = SleeperState::default();
    law.advance(&mut sequential, light, 7e5).unwrap();
    law.advance(&mut sequential, heavy, 3e5).unwrap();
    // The 5th-power mean also scales the linear term, which is additive in A N: for this mix
    // eq. 5.2 settles more than the sequential (strain-hardening) run, by about a tenth.
    let excess = mixed / sequential.settlement_m - 1.0;
    assert!(excess > 0.05 && excess < 0.2, "{excess}");
}
