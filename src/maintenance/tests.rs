//! Maintenance tests with a plain SD as the section metric.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::*;
use crate::settlement::{EffectiveLoad, SettlementLaw, Shenton, TONNE_FORCE_N};

/// Population SD: the plain metric the tests use in place of the D1 band-passed SD.
fn plain_sd(values: &[f64]) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

/// SD after removing the least-squares line, written out independently of the module.
fn detrended_sd(values: &[f64]) -> f64 {
    let (slope, intercept) = least_squares(values);
    let residual: Vec<f64> = values
        .iter()
        .enumerate()
        .map(|(i, v)| v - intercept - slope * i as f64)
        .collect();
    plain_sd(&residual)
}

fn least_squares(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let (sx, sy) = (
        (0..values.len()).map(|i| i as f64).sum::<f64>(),
        values.iter().sum::<f64>(),
    );
    let sxx = (0..values.len()).map(|i| (i * i) as f64).sum::<f64>();
    let sxy = values
        .iter()
        .enumerate()
        .map(|(i, v)| i as f64 * v)
        .sum::<f64>();
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    (slope, (sy - slope * sx) / n)
}

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// 40 sleeper levels (m): a trend plus random deviations of a few mm.
fn rough_section(seed: u64) -> Vec<f64> {
    let mut generator = rng(seed);
    (0..40)
        .map(|i| 0.01 + 2e-5 * i as f64 + 3e-3 * (generator.random::<f64>() - 0.5))
        .collect()
}

fn base_policy(trigger: Trigger) -> Policy {
    Policy {
        trigger,
        delay_cycles: 0,
        delay_years: 0.0,
        delay_months: 0.0,
        inspection_interval_months: 6.0,
        urgent: None,
        recovery: Recovery::AudleyAndrews(AudleyAndrews {
            intercept_mm: 0.4,
            slope: 0.4,
            scatter_sd_mm: 0.0,
            recorded_after_days: 0.0,
        }),
        memory_fraction: 0.5,
        rate_increase_per_tamping: 0.1,
        max_tampings: None,
        renewal: None,
        lining_limit_mm: None,
        run_out_m: 20.0,
    }
}

fn condition(sd_mm: f64) -> SectionCondition {
    SectionCondition {
        sd_mm,
        worst_defect_mm: 0.0,
        lateral_sd_mm: None,
    }
}

#[test]
fn a_lining_limit_triggers_on_the_alignment_alone() {
    let mut policy = base_policy(Trigger::SectionSd { limit_mm: 3.0 });
    policy.lining_limit_mm = Some(1.5);
    let lateral = |sd: f64| SectionCondition {
        lateral_sd_mm: Some(sd),
        ..condition(1.0)
    };
    let mut section = SectionMaintenance::default();
    assert_eq!(
        policy.decide(&mut section, 1, 1.0, lateral(1.4)),
        Action::Nothing
    );
    assert_eq!(
        policy.decide(&mut section, 1, 1.0, lateral(1.6)),
        Action::Tamp
    );
    // Without lateral data the lining limit cannot fire.
    assert_eq!(
        policy.decide(&mut section, 1, 1.0, condition(1.0)),
        Action::Nothing
    );
    policy.lining_limit_mm = Some(0.0);
    assert!(
        policy
            .validate("maintenance")
            .unwrap_err()
            .to_string()
            .contains("lining_limit_mm")
    );
}

#[test]
fn soleimanmeigouni_regression_at_two_mm() {
    let normal = Recovery::Soleimanmeigouni(Soleimanmeigouni::default());
    let complete = Recovery::Soleimanmeigouni(Soleimanmeigouni {
        complete: true,
        ..Soleimanmeigouni::default()
    });
    let normal_expected = 2.0 - (-0.269 + 0.51 * 2.0);
    let complete_expected = 2.0 - (-0.269 + 0.51 * 2.0 + 0.207 - 0.043 * 2.0);
    assert!((normal.mean_sd_after_mm(2.0) - normal_expected).abs() < 1e-12);
    assert!((complete.mean_sd_after_mm(2.0) - complete_expected).abs() < 1e-12);
    assert!((normal_expected - 1.25).abs() < 0.01 && (complete_expected - 1.13).abs() < 0.01);
    assert!((normal.scatter_mm() - 0.041f64.sqrt()).abs() < 1e-15);
}

#[test]
fn audley_andrews_draws_have_the_models_mean_and_scatter() {
    let model = Recovery::AudleyAndrews(AudleyAndrews {
        intercept_mm: 0.5,
        slope: 0.45,
        scatter_sd_mm: 0.1,
        recorded_after_days: 0.0,
    });
    let mut generator = rng(7);
    let draws: Vec<f64> = (0..20_000)
        .map(|_| model.draw_sd_after_mm(2.4, &mut generator))
        .collect();
    let mean = draws.iter().sum::<f64>() / draws.len() as f64;
    let expected = 0.5 + 0.45 * 2.4;
    assert!(
        (mean - expected).abs() < 4.0 * 0.1 / (draws.len() as f64).sqrt(),
        "{mean}"
    );
    assert!((plain_sd(&draws) / 0.1 - 1.0).abs() < 0.03);
    let negative = Recovery::AudleyAndrews(AudleyAndrews {
        intercept_mm: -5.0,
        slope: 0.1,
        scatter_sd_mm: 0.0,
        recorded_after_days: 0.0,
    });
    assert_eq!(negative.draw_sd_after_mm(2.0, &mut generator), 0.0);
    // Below the regression's crossing (a / (1 - b) = 0.91 mm) work would leave the section
    // rougher than it found it: it leaves it as it was.
    assert_eq!(model.draw_sd_after_mm(0.5, &mut generator), 0.5);
}

#[test]
fn restoration_hits_the_target_and_keeps_the_line() {
    for memory in [0.0, 0.3, 1.0] {
        let mut levels = rough_section(1);
        let before = levels.clone();
        let mut lift = vec![0.0; levels.len()];
        let target = 0.6e-3;
        let result = restore_section(
            &mut levels,
            &before,
            target,
            memory,
            &plain_sd,
            &mut rng(2),
            &mut lift,
        )
        .unwrap();
        assert!(
            (plain_sd(&levels) - target).abs() < 1e-9 * target,
            "memory {memory}"
        );
        assert!((result.sd_after_m - target).abs() < 1e-9 * target);
        assert!((result.sd_before_m - plain_sd(&before)).abs() < 1e-18);
        let (old_slope, old_intercept) = least_squares(&before);
        let (new_slope, new_intercept) = least_squares(&levels);
        assert!(
            (old_slope - new_slope).abs() < 1e-12 && (old_intercept - new_intercept).abs() < 1e-12
        );
        let lowest = lift.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(lowest.abs() < 1e-12);
        let raise = lift[0] - (levels[0] - before[0]) * 1e3;
        for i in 0..levels.len() {
            assert!((lift[i] - (levels[i] - before[i]) * 1e3 - raise).abs() < 1e-9);
        }
    }
}

/// The tamper lifts settled track back to the design level (docs/settlement.md §10): the new
/// levels lie about the design's line, not about the settled section's own, and the lift is
/// what the track settled (no uniform raise on top where every sleeper is lifted).
#[test]
fn restoration_lifts_settled_track_back_to_the_design_line() {
    let design = rough_section(12);
    // Settled by 20 mm in the middle, 5 mm at the ends: a bowl.
    let settled: Vec<f64> = design
        .iter()
        .enumerate()
        .map(|(i, d)| d - 5e-3 - 15e-3 * (std::f64::consts::PI * i as f64 / 39.0).sin())
        .collect();
    let mut levels = settled.clone();
    let mut lift = vec![0.0; levels.len()];
    let target = 0.3e-3;
    restore_section(
        &mut levels,
        &design,
        target,
        0.0,
        &detrended_sd,
        &mut rng(13),
        &mut lift,
    )
    .unwrap();
    assert!((detrended_sd(&levels) - target).abs() < 1e-9 * target);
    let (slope, intercept) = least_squares(&design);
    let (new_slope, new_intercept) = least_squares(&levels);
    assert!((new_slope - slope).abs() < 1e-12 && (new_intercept - intercept).abs() < 1e-12);
    for i in 0..levels.len() {
        assert!((lift[i] - 1e3 * (levels[i] - settled[i])).abs() < 1e-9);
        assert!(lift[i] > 0.0, "{i}: {}", lift[i]);
    }
    // The mean lift is the mean settlement (the design's and the residual's lines have the
    // mean of the design): 5 mm + 15 mm x the sine's mean over the section.
    let mean_lift = lift.iter().sum::<f64>() / lift.len() as f64;
    let settled_mean =
        1e3 * design.iter().zip(&settled).map(|(d, s)| d - s).sum::<f64>() / design.len() as f64;
    assert!(
        (mean_lift - settled_mean).abs() < 1e-9,
        "{mean_lift} vs {settled_mean}"
    );
    assert!(settled_mean > 14.0, "{settled_mean}");
}

#[test]
fn full_memory_scales_the_old_shape_and_no_memory_forgets_it() {
    let old = rough_section(3);
    let mut kept = old.clone();
    let mut lift = vec![0.0; old.len()];
    restore_section(
        &mut kept,
        &old,
        0.5e-3,
        1.0,
        &plain_sd,
        &mut rng(4),
        &mut lift,
    )
    .unwrap();
    let deviation = |values: &[f64], line: &[f64], i: usize| values[i] - line[i];
    let (slope, intercept) = least_squares(&old);
    let line: Vec<f64> = (0..old.len())
        .map(|i| intercept + slope * i as f64)
        .collect();
    let ratio = deviation(&kept, &line, 0) / deviation(&old, &line, 0);
    for i in 1..old.len() {
        assert!((deviation(&kept, &line, i) - ratio * deviation(&old, &line, i)).abs() < 1e-12);
    }
    // Plain SD sees the line: SD² = SD(line)² + ratio² SD(deviations)².
    let expected = (0.5e-3f64.powi(2) - plain_sd(&line).powi(2)).sqrt() / detrended_sd(&old);
    assert!(
        (ratio / expected - 1.0).abs() < 1e-9,
        "{ratio} vs {expected}"
    );

    let mut first = rough_section(5);
    let mut second = rough_section(6);
    let own = first.clone();
    restore_section(
        &mut first,
        &own,
        0.5e-3,
        0.0,
        &detrended_sd,
        &mut rng(8),
        &mut lift,
    )
    .unwrap();
    let own = second.clone();
    restore_section(
        &mut second,
        &own,
        0.5e-3,
        0.0,
        &detrended_sd,
        &mut rng(8),
        &mut lift,
    )
    .unwrap();
    let (first_slope, first_intercept) = least_squares(&first);
    let (second_slope, second_intercept) = least_squares(&second);
    for i in 0..first.len() {
        let a = first[i] - first_intercept - first_slope * i as f64;
        let b = second[i] - second_intercept - second_slope * i as f64;
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn section_sd_trigger_waits_for_the_response_delay() {
    let policy = Policy {
        delay_cycles: 2,
        ..base_policy(Trigger::SectionSd { limit_mm: 2.0 })
    };
    let mut section = SectionMaintenance::default();
    assert_eq!(
        policy.decide(&mut section, 4, 4.0, condition(1.9)),
        Action::Nothing
    );
    assert_eq!(
        policy.decide(&mut section, 5, 5.0, condition(2.1)),
        Action::Nothing
    );
    assert_eq!(
        policy.decide(&mut section, 6, 6.0, condition(2.2)),
        Action::Nothing
    );
    assert_eq!(
        policy.decide(&mut section, 7, 7.0, condition(2.3)),
        Action::Tamp
    );
    let immediate = base_policy(Trigger::IsolatedDefect { limit_mm: 10.0 });
    let defect = SectionCondition {
        sd_mm: 0.5,
        worst_defect_mm: 12.0,
        lateral_sd_mm: None,
    };
    assert_eq!(
        immediate.decide(&mut SectionMaintenance::default(), 1, 1.0, defect),
        Action::Tamp
    );
    let years = Policy {
        delay_years: 0.5,
        ..base_policy(Trigger::SectionSd { limit_mm: 2.0 })
    };
    let mut section = SectionMaintenance::default();
    assert_eq!(
        years.decide(&mut section, 3, 0.75, condition(2.5)),
        Action::Nothing
    );
    assert_eq!(
        years.decide(&mut section, 4, 1.0, condition(2.5)),
        Action::Nothing
    );
    assert_eq!(
        years.decide(&mut section, 5, 1.25, condition(2.5)),
        Action::Tamp
    );
}

#[test]
fn fixed_interval_and_the_cap_before_renewal() {
    let renew = Policy {
        max_tampings: Some(2),
        renewal: Some(Renewal::Renew { sd_after_mm: 0.5 }),
        ..base_policy(Trigger::FixedInterval {
            interval_years: 3.0,
        })
    };
    let mut section = SectionMaintenance::default();
    let mut actions = Vec::new();
    for year in 1..=9u64 {
        let action = renew.decide(&mut section, year, year as f64, condition(0.0));
        if action != Action::Nothing {
            section.last_intervention_years = year as f64;
            if action == Action::Tamp {
                section.tampings += 1;
            } else {
                section.tampings = 0;
            }
        }
        actions.push(action);
    }
    use Action::{Nothing as N, Renew as R, Tamp as T};
    assert_eq!(actions, vec![N, N, T, N, N, T, N, N, R]);
    let stop = Policy {
        renewal: Some(Renewal::StopTamping),
        ..renew
    };
    let capped = SectionMaintenance {
        tampings: 2,
        ..SectionMaintenance::default()
    };
    assert_eq!(
        stop.decide(&mut capped.clone(), 10, 10.0, condition(0.0)),
        Action::Nothing
    );
}

#[test]
fn tamping_restores_the_section_sets_lift_and_restarts_consolidation() {
    let policy = base_policy(Trigger::SectionSd { limit_mm: 1.0 });
    let law = Shenton::default();
    let mut levels = rough_section(9);
    let design = levels.clone();
    let mut sleepers = vec![crate::settlement::SleeperState::default(); levels.len()];
    let load = EffectiveLoad::from_peak(25.0 * TONNE_FORCE_N, 8e4, 8e4, 1e-3).unwrap();
    for sleeper in sleepers.iter_mut() {
        law.advance(sleeper, load, 1e6).unwrap();
    }
    let before = plain_sd(&levels) * 1e3;
    let mut maintenance = SectionMaintenance::default();
    let section = Section {
        length_m: 10.0,
        index: 3,
        levels_m: &mut levels,
        design_m: &design,
        sleepers: &mut sleepers,
        maintenance: &mut maintenance,
    };
    let event = policy
        .intervene(Action::Tamp, 12, 6.0, section, &plain_sd, &mut rng(10))
        .unwrap()
        .unwrap();
    assert_eq!(
        (event.cycle, event.section, event.kind),
        (12, 3, EventKind::Tamping)
    );
    assert!((event.sd_before_mm - before).abs() < 1e-12);
    assert!((event.sd_after_mm - (0.4 + 0.4 * before)).abs() < 1e-9);
    assert!((event.sd_after_mm - plain_sd(&levels) * 1e3).abs() < 1e-12);
    assert_eq!(
        (maintenance.tampings, maintenance.last_intervention_years),
        (1, 6.0)
    );
    // The tamper's lift varies along the section (the event's max is above its mean, the
    // smallest is 0), Shenton's L is the section's mean lift on every sleeper.
    assert!(event.max_lift_mm > event.mean_lift_mm && event.mean_lift_mm > 0.0);
    for sleeper in &sleepers {
        assert_eq!(sleeper.lift_mm, event.mean_lift_mm);
    }
    for sleeper in &sleepers {
        assert_eq!(
            (sleeper.settlement_m, sleeper.cycles, sleeper.tampings),
            (0.0, 0.0, 1)
        );
        assert!((sleeper.deterioration_factor - 1.1).abs() < 1e-15);
    }
}

#[test]
fn renewal_restores_new_track() {
    let policy = Policy {
        max_tampings: Some(1),
        renewal: Some(Renewal::Renew { sd_after_mm: 0.3 }),
        ..base_policy(Trigger::SectionSd { limit_mm: 1.0 })
    };
    let mut levels = rough_section(11);
    let design = levels.clone();
    let mut sleepers = vec![crate::settlement::SleeperState::new(1.2); levels.len()];
    sleepers.iter_mut().for_each(|s| s.tamp(4.0, 1.3));
    let mut maintenance = SectionMaintenance {
        tampings: 1,
        ..SectionMaintenance::default()
    };
    let section = Section {
        length_m: 10.0,
        index: 0,
        levels_m: &mut levels,
        design_m: &design,
        sleepers: &mut sleepers,
        maintenance: &mut maintenance,
    };
    let event = policy
        .intervene(
            Action::Renew,
            20,
            10.0,
            section,
            &detrended_sd,
            &mut rng(12),
        )
        .unwrap()
        .unwrap();
    assert_eq!(event.kind, EventKind::Renewal);
    assert!((event.sd_after_mm - 0.3).abs() < 1e-9);
    assert_eq!(
        (
            event.max_lift_mm,
            maintenance.tampings,
            maintenance.renewals
        ),
        (0.0, 0, 1)
    );
    for sleeper in &sleepers {
        assert_eq!(
            (
                sleeper.lift_mm,
                sleeper.tampings,
                sleeper.deterioration_factor
            ),
            (0.0, 0, 1.0)
        );
        assert_eq!(sleeper.variability_factor, 1.2);
    }
}

#[test]
fn bad_policy_parameters_name_the_field() {
    let bad = base_policy(Trigger::SectionSd { limit_mm: -1.0 });
    let message = bad
        .validate("policy[0].maintenance")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("policy[0].maintenance.trigger.limit_mm") && message.contains("> 0"),
        "{message}"
    );
    let bad = Policy {
        memory_fraction: 1.5,
        ..base_policy(Trigger::SectionSd { limit_mm: 2.0 })
    };
    assert!(
        bad.validate("p")
            .unwrap_err()
            .to_string()
            .contains("p.memory_fraction")
    );
    let bad = Policy {
        max_tampings: Some(3),
        ..base_policy(Trigger::SectionSd { limit_mm: 2.0 })
    };
    assert!(
        bad.validate("p")
            .unwrap_err()
            .to_string()
            .contains("p.renewal")
    );
    let bad = Policy {
        recovery: Recovery::AudleyAndrews(AudleyAndrews {
            intercept_mm: 0.3,
            slope: 1.2,
            scatter_sd_mm: 0.1,
            recorded_after_days: 0.0,
        }),
        ..base_policy(Trigger::SectionSd { limit_mm: 2.0 })
    };
    assert!(
        bad.validate("p")
            .unwrap_err()
            .to_string()
            .contains("p.recovery.slope")
    );
    base_policy(Trigger::FixedInterval {
        interval_years: 4.0,
    })
    .validate("p")
    .unwrap();
}

#[test]
fn policies_deserialise_and_refuse_unknown_fields() {
    let text = r#"
        trigger = { kind = "section-sd", limit_mm = 2.0 }
        delay_years = 0.1
        memory_fraction = 0.4
        recovery = { model = "soleimanmeigouni", complete = true }
        max_tampings = 5
        renewal = { kind = "renew", sd_after_mm = 0.6 }
    "#;
    let policy: Policy = toml::from_str(text).unwrap();
    policy.validate("p").unwrap();
    assert_eq!(
        policy.recovery,
        Recovery::Soleimanmeigouni(Soleimanmeigouni {
            complete: true,
            ..Soleimanmeigouni::default()
        })
    );
    let unknown = toml::from_str::<Policy>(&text.replace("limit_mm", "limit_m"))
        .unwrap_err()
        .to_string();
    assert!(unknown.contains("limit_m"), "{unknown}");
    let unknown = toml::from_str::<Policy>(&text.replace("complete = true", "complet = true"))
        .unwrap_err()
        .to_string();
    assert!(unknown.contains("complet"), "{unknown}");
    let missing = toml::from_str::<Policy>(&text.replace("memory_fraction = 0.4", ""))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("memory_fraction"), "{missing}");
}

#[test]
fn the_fresh_residual_is_correlated_along_the_sleepers() {
    // With no memory the new shape is the residual alone: its lag-1 autocorrelation must be the
    // AR(1) coefficient, not the ~0 of white noise per sleeper.
    let mut levels: Vec<f64> = (0..4000).map(|i| 1e-3 * ((i * 7919) % 13) as f64).collect();
    let mut lift = vec![0.0; levels.len()];
    let own = levels.clone();
    restore_section(
        &mut levels,
        &own,
        1e-3,
        0.0,
        &plain_sd,
        &mut rng(9),
        &mut lift,
    )
    .unwrap();
    let mean = levels.iter().sum::<f64>() / levels.len() as f64;
    let var: f64 = levels.iter().map(|v| (v - mean).powi(2)).sum();
    let lag: f64 = levels
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum();
    assert!(
        (lag / var - RESIDUAL_CORRELATION).abs() < 0.05,
        "{}",
        lag / var
    );
}

#[test]
fn delay_months_add_to_delay_years_and_urgent_orders_wait_their_response_days() {
    let policy = Policy {
        delay_years: 0.25,
        delay_months: 3.0,
        urgent: Some(
            toml::from_str(
                "limit_mm = 5.0\naction = \"speed-restriction\"\nrestricted_speed_kmh = 40\nresponse_days = 14",
            )
            .unwrap(),
        ),
        ..base_policy(Trigger::SectionSd { limit_mm: 2.0 })
    };
    let mut section = SectionMaintenance::default();
    assert_eq!(
        policy.decide(&mut section, 1, 1.0, condition(2.1)),
        Action::Nothing
    );
    // 0.25 years + 3 months after the trigger.
    assert_eq!(section.due.map(|d| d.years), Some(1.5));
    assert_eq!(
        policy.decide(&mut section, 1, 1.4, condition(2.5)),
        Action::Nothing
    );
    assert_eq!(
        policy.decide(&mut section, 1, 1.5, condition(2.5)),
        Action::Tamp
    );
    // An isolated defect beyond 5 mm: restriction from now, urgent tamping 14 days later.
    let mut defect = SectionMaintenance::default();
    let found = SectionCondition {
        worst_defect_mm: 6.0,
        ..condition(1.0)
    };
    assert_eq!(
        policy.urgent_decision(&mut defect, 2.0, found, 5.0),
        Some(EventKind::SpeedRestriction)
    );
    assert_eq!(defect.restricted_since_years, Some(2.0));
    assert_eq!(defect.urgent_due_years, Some(2.0 + 14.0 / DAYS_PER_YEAR));
    // Under an order the rule does not order again, and the work is an urgent tamping.
    assert_eq!(policy.urgent_decision(&mut defect, 2.01, found, 5.0), None);
    assert_eq!(policy.urgent_action(&defect), Action::UrgentTamp);
    let lifted = defect.lift_restriction(3, 2.5, 1, 200.0).unwrap();
    assert_eq!(
        (lifted.kind, lifted.years, lifted.end_years, lifted.length_m),
        (EventKind::SpeedRestriction, 2.0, 2.5, 200.0)
    );
    assert!(defect.lift_restriction(3, 2.6, 1, 200.0).is_none());
}

/// A recovery recorded after the work (`recorded_after_days`): the tamper's shape is re-sized so
/// that the settlement until the recording leaves exactly the target, with the line kept; a
/// settlement that moves with the shape (the dips the traffic deepens) makes the tamper leave
/// less, and a settlement that alone reaches the target leaves the line.
#[test]
fn retargeting_leaves_the_target_after_the_settlement_and_keeps_the_line() {
    let mut restored = rough_section(5);
    let mut lift = vec![0.0; restored.len()];
    let target = 0.8e-3;
    let own = restored.clone();
    restore_section(
        &mut restored,
        &own,
        target,
        0.0,
        &detrended_sd,
        &mut rng(6),
        &mut lift,
    )
    .unwrap();
    let (slope, intercept) = least_squares(&restored);
    let shape: Vec<f64> = (0..restored.len())
        .map(|i| restored[i] - intercept - slope * i as f64)
        .collect();
    // No settlement: nothing changes (k = 1).
    let mut same = restored.clone();
    let none = vec![0.0; same.len()];
    let k = retarget_section(&mut same, &none, target, &detrended_sd).unwrap();
    assert!((k - 1.0).abs() < 1e-9, "{k}");
    // A uniform 12 mm plus the shape deepened by 30 % of the target: the tamper leaves 70 %.
    let drop: Vec<f64> = shape.iter().map(|d| 12e-3 - 0.3 * d).collect();
    let mut levels = restored.clone();
    let k = retarget_section(&mut levels, &drop, target, &detrended_sd).unwrap();
    assert!((k - 0.7).abs() < 1e-9, "{k}");
    let recorded: Vec<f64> = levels.iter().zip(&drop).map(|(l, d)| l - d).collect();
    assert!((detrended_sd(&recorded) - target).abs() < 1e-9 * target);
    let (new_slope, new_intercept) = least_squares(&levels);
    assert!((new_slope - slope).abs() < 1e-12 && (new_intercept - intercept).abs() < 1e-12);
    // An independent settlement pattern: the target is met, the tamper leaving less.
    let pattern: Vec<f64> = rough_section(7).iter().map(|v| 0.5 * v).collect();
    let mut levels = restored.clone();
    let k = retarget_section(&mut levels, &pattern, target, &detrended_sd).unwrap();
    let recorded: Vec<f64> = levels.iter().zip(&pattern).map(|(l, d)| l - d).collect();
    assert!((detrended_sd(&recorded) - target).abs() < 1e-9 * target);
    assert!(k < 1.0 && k > 0.5, "{k}");
    // A settlement that alone makes more than the target: the tamper leaves its line.
    let rough: Vec<f64> = shape.iter().map(|d| -2.0 * d).collect();
    let mut levels = restored.clone();
    assert_eq!(
        retarget_section(&mut levels, &rough, target, &detrended_sd).unwrap(),
        0.0
    );
    assert!(detrended_sd(&levels) < 1e-15);
}

#[test]
fn a_recovery_recorded_after_the_work_has_a_default_and_a_checked_range() {
    let text = |recovery: &str| {
        format!(
            "trigger = {{ kind = \"section-sd\", limit_mm = 1.5 }}\n\
             memory_fraction = 0.0\nrecovery = {recovery}\n"
        )
    };
    // Old files: the Soleimanmeigouni example is read at its data's first recording (60 days
    // on average), a fitted Audley & Andrews model at the work unless told.
    let old: Policy = toml::from_str(&text("{ model = \"soleimanmeigouni\" }")).unwrap();
    assert_eq!(old.recovery.recorded_after_days(), 60.0);
    let fitted: Policy = toml::from_str(&text(
        "{ model = \"audley-andrews\", intercept_mm = 0.3, slope = 0.4, scatter_sd_mm = 0.1 }",
    ))
    .unwrap();
    assert_eq!(fitted.recovery.recorded_after_days(), 0.0);
    for (recovery, value) in [
        (
            "{ model = \"soleimanmeigouni\", recorded_after_days = 0 }",
            None,
        ),
        (
            "{ model = \"soleimanmeigouni\", recorded_after_days = -1 }",
            Some("-1"),
        ),
        (
            "{ model = \"audley-andrews\", intercept_mm = 0.3, slope = 0.4, scatter_sd_mm = 0.1, \
             recorded_after_days = 400 }",
            Some("400"),
        ),
    ] {
        let policy: Policy = toml::from_str(&text(recovery)).unwrap();
        match (policy.validate("p"), value) {
            (Ok(()), None) => {}
            (Err(e), Some(value)) => {
                let message = e.to_string();
                assert!(
                    message.contains(&format!("p.recovery.recorded_after_days = {value}"))
                        && message.contains("[0, 365]"),
                    "{message}"
                );
            }
            (other, _) => panic!("{recovery}: {other:?}"),
        }
    }
}

/// Adjacent sections restricted at one inspection and lifted by one work are one booked
/// restriction; a different period or a gap keeps them apart, and other events keep their order.
#[test]
fn adjacent_restrictions_of_one_period_are_booked_as_one() {
    let event = |kind: EventKind, section: usize, start: f64, end: f64| Event {
        cycle: 1,
        years: start,
        end_years: end,
        length_m: 200.0,
        section,
        kind,
        sd_before_mm: f64::NAN,
        sd_after_mm: f64::NAN,
        mean_lift_mm: 0.0,
        max_lift_mm: 0.0,
    };
    let restriction = |section, start, end| event(EventKind::SpeedRestriction, section, start, end);
    let mut events = vec![
        event(EventKind::UrgentTamping, 2, 0.6, 0.6),
        restriction(2, 0.5, 0.6),
        restriction(1, 0.5, 0.6),
        restriction(3, 0.5, 0.6),
        restriction(4, 0.5, 0.9),
        restriction(6, 0.5, 0.6),
        restriction(1, 0.7, 0.8),
    ];
    let km_days = |events: &[Event]| -> f64 {
        events
            .iter()
            .filter(|e| e.kind == EventKind::SpeedRestriction)
            .map(|e| e.length_m * (e.end_years - e.years))
            .sum()
    };
    let before = km_days(&events);
    merge_adjacent_restrictions(&mut events);
    let booked: Vec<(EventKind, usize, f64, f64, f64)> = events
        .iter()
        .map(|e| (e.kind, e.section, e.years, e.end_years, e.length_m))
        .collect();
    use EventKind::{SpeedRestriction as R, UrgentTamping as U};
    assert_eq!(
        booked,
        [
            (U, 2, 0.6, 0.6, 200.0),
            (R, 1, 0.5, 0.6, 600.0),
            (R, 4, 0.5, 0.9, 200.0),
            (R, 6, 0.5, 0.6, 200.0),
            (R, 1, 0.7, 0.8, 200.0),
        ]
    );
    assert!((km_days(&events) - before).abs() < 1e-12);
}
