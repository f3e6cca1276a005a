//! The parameters `trackdet calibrate` can fit, their scenario keys and their priors.

use crate::error::{Error, Result};
use crate::maintenance::{Action, Recovery};
use crate::scenario::Scenario;

use super::Events;

/// A calibrated scenario value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// `route.ballast.settlement_scale`: the route's multiplier on the law's settlement.
    SettlementScale,
    /// `route.ballast.variability_cov`: CoV of the per-sleeper settlement factor.
    VariabilityCov,
    /// `policy[P].maintenance.memory_fraction`: share of the pre-tamping shape kept.
    MemoryFraction,
    /// `policy[P].maintenance.recovery.intercept_mm`: the recovery model's intercept (Audley &
    /// Andrews' a, or Soleimanmeigouni's r_0).
    RecoveryInterceptMm,
    /// `policy[P].maintenance.recovery.slope`: the recovery model's slope on the SD before
    /// tamping (Audley & Andrews' b, or Soleimanmeigouni's r_1).
    RecoverySlope,
}

/// Every parameter, in the order they are listed in messages.
pub const PARAMETERS: [Parameter; 5] = [
    Parameter::SettlementScale,
    Parameter::VariabilityCov,
    Parameter::MemoryFraction,
    Parameter::RecoveryInterceptMm,
    Parameter::RecoverySlope,
];

/// A prior: uniform on [min, max], or uniform in ln(value) (log-uniform) when `log`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// Lower end, in the parameter's unit.
    pub min: f64,
    /// Upper end, in the parameter's unit.
    pub max: f64,
    /// Uniform in ln(value) rather than in the value.
    pub log: bool,
}

impl Prior {
    /// The prior's bounds in the sampling coordinate (ln of the value when `log`).
    pub fn bounds(&self) -> (f64, f64) {
        if self.log {
            (self.min.ln(), self.max.ln())
        } else {
            (self.min, self.max)
        }
    }

    /// A value from the sampling coordinate.
    pub fn value(&self, z: f64) -> f64 {
        if self.log { z.exp() } else { z }
    }
}

impl Parameter {
    /// The name on the command line and in `[calibration.<name>]`.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::SettlementScale => "settlement_scale",
            Parameter::VariabilityCov => "variability_cov",
            Parameter::MemoryFraction => "memory_fraction",
            Parameter::RecoveryInterceptMm => "recovery_intercept_mm",
            Parameter::RecoverySlope => "recovery_slope",
        }
    }

    /// Whether the parameter acts on the policy's tampings (and so needs them in the record).
    fn acts_on_tamping(self) -> bool {
        matches!(
            self,
            Parameter::MemoryFraction | Parameter::RecoveryInterceptMm | Parameter::RecoverySlope
        )
    }

    /// The prior (documented in docs/calibration.md §2). The settlement scale spans an order
    /// of magnitude either way of the published law, log-uniform: the spread of degradation
    /// rates between sections of one line is about a factor of ten. The ballast CoV covers
    /// uniform to strongly variable support (0.5: one sleeper in six settles 50 % more than
    /// the mean); the memory fraction its whole range. The recovery intercept spans ±1 mm of
    /// section SD (both published regressions' intercepts are a few tenths of a mm) and the
    /// slope nearly the whole range the models allow, [0, 1): short of 1 (no recovery at all)
    /// and from 0.05, which leaves Soleimanmeigouni's default complete-tamping slope (−0.043)
    /// a valid sum.
    pub fn prior(self) -> Prior {
        match self {
            Parameter::SettlementScale => Prior {
                min: 0.1,
                max: 10.0,
                log: true,
            },
            Parameter::VariabilityCov => Prior {
                min: 0.0,
                max: 0.5,
                log: false,
            },
            Parameter::MemoryFraction => Prior {
                min: 0.0,
                max: 1.0,
                log: false,
            },
            Parameter::RecoveryInterceptMm => Prior {
                min: -1.0,
                max: 1.0,
                log: false,
            },
            Parameter::RecoverySlope => Prior {
                min: 0.05,
                max: 0.95,
                log: false,
            },
        }
    }

    /// Parses `--parameters NAME[,NAME...]`: known names, each once.
    pub fn parse_list(text: &str) -> Result<Vec<Parameter>> {
        let allowed = || {
            PARAMETERS
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut list = Vec::new();
        for name in text.split(',').map(str::trim) {
            let parameter = PARAMETERS
                .iter()
                .copied()
                .find(|p| p.name() == name)
                .ok_or_else(|| {
                    Error::input(format!(
                        "unknown parameter '{name}'; allowed: {}",
                        allowed()
                    ))
                })?;
            if list.contains(&parameter) {
                return Err(Error::input(format!("'{name}' is given twice")));
            }
            list.push(parameter);
        }
        Ok(list)
    }

    /// Checks that the scenario's policy has what the parameter acts on: maintenance for the
    /// tamping parameters, recorded tampings when `events` replays the record, and a recovery
    /// model that is valid over the whole prior (Soleimanmeigouni's complete-tamping slope is
    /// added to the fitted slope).
    pub fn check(
        self,
        scenario: &Scenario,
        policy: usize,
        file: &str,
        events: Option<&Events>,
    ) -> Result<()> {
        if !self.acts_on_tamping() {
            return Ok(());
        }
        let name = self.name();
        let policy_name = &scenario.policies[policy].name;
        let Some(maintenance) = &scenario.policies[policy].maintenance else {
            return Err(Error::input(format!(
                "parameter {name}: {file}: policy '{policy_name}' has no [policy.maintenance], \
                 so no tamping for it to act on"
            )));
        };
        if let Some(events) = events
            && !events.work.iter().any(|w| w.action == Action::Tamp)
        {
            return Err(Error::input(format!(
                "parameter {name}: {}: the record holds no tamping, so nothing identifies it",
                events.file
            )));
        }
        let prior = self.prior();
        for value in [prior.min, prior.max] {
            let mut recovery = maintenance.recovery.clone();
            self.set_recovery(&mut recovery, value);
            recovery
                .validate(&format!("policy '{policy_name}' maintenance.recovery"))
                .map_err(|e| {
                    Error::input(format!(
                        "parameter {name}: {file}: over its prior [{}, {}] the recovery model \
                         would be invalid: {e}",
                        prior.min, prior.max
                    ))
                })?;
        }
        Ok(())
    }

    /// Writes a recovery coefficient into `recovery` (other parameters leave it alone).
    fn set_recovery(self, recovery: &mut Recovery, value: f64) {
        let (intercept, slope) = match recovery {
            Recovery::AudleyAndrews(m) => (&mut m.intercept_mm, &mut m.slope),
            Recovery::Soleimanmeigouni(m) => (&mut m.intercept_mm, &mut m.slope),
        };
        match self {
            Parameter::RecoveryInterceptMm => *intercept = value,
            Parameter::RecoverySlope => *slope = value,
            _ => {}
        }
    }

    /// Writes `value` into the scenario (policy index `policy` for policy keys).
    pub fn set(self, scenario: &mut Scenario, policy: usize, value: f64) {
        match self {
            Parameter::SettlementScale => scenario.route.ballast.settlement_scale = value,
            Parameter::VariabilityCov => scenario.route.ballast.variability_cov = value,
            Parameter::MemoryFraction => {
                if let Some(maintenance) = scenario.policies[policy].maintenance.as_mut() {
                    maintenance.memory_fraction = value;
                }
            }
            Parameter::RecoveryInterceptMm | Parameter::RecoverySlope => {
                if let Some(maintenance) = scenario.policies[policy].maintenance.as_mut() {
                    self.set_recovery(&mut maintenance.recovery, value);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_unknown_ones_are_refused() {
        assert_eq!(
            Parameter::parse_list("settlement_scale, variability_cov").unwrap(),
            vec![Parameter::SettlementScale, Parameter::VariabilityCov]
        );
        let message = Parameter::parse_list("settlement_scale,colour")
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("unknown parameter") && message.contains("'colour'"),
            "{message}"
        );
        assert!(
            Parameter::parse_list("settlement_scale,settlement_scale")
                .unwrap_err()
                .to_string()
                .contains("twice")
        );
    }

    fn default_scenario() -> Scenario {
        Scenario::from_toml(crate::scenario::EXAMPLES[0].1, "default.toml").unwrap()
    }

    fn events(actions: &[Action]) -> Events {
        Events {
            work: actions
                .iter()
                .enumerate()
                .map(|(i, &action)| crate::maintenance::RecordedWork {
                    years: 1.0 + i as f64,
                    section: 0,
                    action,
                })
                .collect(),
            file: "events.csv".into(),
            sha256: String::new(),
        }
    }

    #[test]
    fn recovery_coefficients_are_written_into_the_calibrated_policy() {
        let mut scenario = default_scenario();
        Parameter::RecoveryInterceptMm.set(&mut scenario, 1, 0.125);
        Parameter::RecoverySlope.set(&mut scenario, 1, 0.375);
        let Recovery::Soleimanmeigouni(model) =
            &scenario.policies[1].maintenance.as_ref().unwrap().recovery
        else {
            panic!("the default's recovery model is Soleimanmeigouni's")
        };
        assert_eq!((model.intercept_mm, model.slope), (0.125, 0.375));
        let Recovery::Soleimanmeigouni(first) =
            &scenario.policies[0].maintenance.as_ref().unwrap().recovery
        else {
            panic!("the default's recovery model is Soleimanmeigouni's")
        };
        assert_ne!(first.slope, 0.375, "only the calibrated policy changes");
        // The mean SD after tamping follows: SD - (r_0 + r_1 SD).
        let sd_after = scenario.policies[1]
            .maintenance
            .as_ref()
            .unwrap()
            .recovery
            .mean_sd_after_mm(2.0);
        assert!((sd_after - (2.0 - 0.125 - 0.375 * 2.0)).abs() < 1e-12);
    }

    #[test]
    fn recovery_coefficients_need_tampings_and_a_model_valid_over_the_prior() {
        let mut scenario = default_scenario();
        for parameter in [Parameter::RecoveryInterceptMm, Parameter::RecoverySlope] {
            assert!(parameter.check(&scenario, 0, "s.toml", None).is_ok());
            assert!(
                parameter
                    .check(&scenario, 0, "s.toml", Some(&events(&[Action::Tamp])))
                    .is_ok()
            );
            let renewals_only = parameter
                .check(&scenario, 0, "s.toml", Some(&events(&[Action::Renew])))
                .unwrap_err()
                .to_string();
            assert!(
                renewals_only.contains("events.csv") && renewals_only.contains("no tamping"),
                "{renewals_only}"
            );
        }
        // A complete-tamping slope that takes slope + complete_slope below 0 at the prior's
        // lower end is refused before any run, naming the key.
        if let Recovery::Soleimanmeigouni(model) =
            &mut scenario.policies[0].maintenance.as_mut().unwrap().recovery
        {
            model.complete_slope = -0.2;
        }
        let message = Parameter::RecoverySlope
            .check(&scenario, 0, "s.toml", None)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("recovery_slope") && message.contains("complete_slope"),
            "{message}"
        );
        scenario.policies[0].maintenance = None;
        let message = Parameter::RecoveryInterceptMm
            .check(&scenario, 0, "s.toml", None)
            .unwrap_err()
            .to_string();
        assert!(message.contains("[policy.maintenance]"), "{message}");
        assert!(
            Parameter::SettlementScale
                .check(&scenario, 0, "s.toml", None)
                .is_ok()
        );
    }

    #[test]
    fn a_log_prior_maps_its_bounds() {
        let prior = Parameter::SettlementScale.prior();
        let (low, high) = prior.bounds();
        assert!((prior.value(low) - 0.1).abs() < 1e-12 && (prior.value(high) - 10.0).abs() < 1e-9);
    }
}
