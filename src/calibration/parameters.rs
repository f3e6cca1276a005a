//! The parameters `trackdet calibrate` can fit, their scenario keys and their priors.

use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// A calibrated scenario value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// `route.ballast.settlement_scale`: the route's multiplier on the law's settlement.
    SettlementScale,
    /// `route.ballast.variability_cov`: CoV of the per-sleeper settlement factor.
    VariabilityCov,
    /// `policy[P].maintenance.memory_fraction`: share of the pre-tamping shape kept.
    MemoryFraction,
}

/// Every parameter, in the order they are listed in messages.
pub const PARAMETERS: [Parameter; 3] = [
    Parameter::SettlementScale,
    Parameter::VariabilityCov,
    Parameter::MemoryFraction,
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
        }
    }

    /// The prior (documented in docs/calibration.md §2). The settlement scale spans an order
    /// of magnitude either way of the published law, log-uniform: the spread of degradation
    /// rates between sections of one line is about a factor of ten. The ballast CoV covers
    /// uniform to strongly variable support (0.5: one sleeper in six settles 50 % more than
    /// the mean); the memory fraction its whole range.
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

    /// Checks that the scenario's policy has what the parameter acts on.
    pub fn check(self, scenario: &Scenario, policy: usize, file: &str) -> Result<()> {
        if self == Parameter::MemoryFraction && scenario.policies[policy].maintenance.is_none() {
            return Err(Error::input(format!(
                "parameter memory_fraction: {file}: policy '{}' has no [policy.maintenance], \
                 so no tamping for the memory fraction to act on",
                scenario.policies[policy].name
            )));
        }
        Ok(())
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

    #[test]
    fn a_log_prior_maps_its_bounds() {
        let prior = Parameter::SettlementScale.prior();
        let (low, high) = prior.bounds();
        assert!((prior.value(low) - 0.1).abs() < 1e-12 && (prior.value(high) - 10.0).abs() < 1e-9);
    }
}
