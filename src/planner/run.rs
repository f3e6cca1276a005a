//! A finished run read back from its directory: the manifest's scenario and the Parquet tables,
//! with errors that name the file and the column.

use std::path::{Path, PathBuf};

use crate::engine::rundir;
use crate::error::{Error, Result};
use crate::maintenance::Trigger;
use crate::output::{self, Table};
use crate::scenario::Scenario;

/// A finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The run directory.
    pub dir: PathBuf,
    /// The scenario the run was made from (from its manifest).
    pub scenario: Scenario,
    /// `cycles.parquet`.
    pub cycles: Table,
    /// `events.parquet`.
    pub events: Table,
    /// `summary.parquet`.
    pub summary: Table,
    /// Absent in runs written before spectra were added (schema 1).
    pub spectra: Option<Table>,
    /// Absent in runs written before inspections and costs were added (schema 2).
    pub inspections: Option<Table>,
    /// `costs.parquet` (absent as `inspections`).
    pub costs: Option<Table>,
}

impl Run {
    /// Reads `DIR/manifest.json` (`engine::rundir::Manifest`) and the tables next to it.
    pub fn load(dir: &Path) -> Result<Run> {
        let (_, scenario) = rundir::read_finished(dir)?;
        let table = |name: &str| -> Result<Table> {
            let path = dir.join(name);
            if !path.exists() {
                return Err(Error::input(format!(
                    "{}: not found; the run directory is incomplete",
                    path.display()
                )));
            }
            output::read_table(&path)
        };
        let optional = |name: &str| -> Result<Option<Table>> {
            let path = dir.join(name);
            if path.exists() {
                Ok(Some(output::read_table(&path)?))
            } else {
                Ok(None)
            }
        };
        let spectra = optional("spectra.parquet")?;
        let inspections = optional("inspections.parquet")?;
        let costs = optional("costs.parquet")?;
        let run = Run {
            dir: dir.to_path_buf(),
            cycles: table("cycles.parquet")?,
            events: table("events.parquet")?,
            summary: table("summary.parquet")?,
            spectra,
            inspections,
            costs,
            scenario,
        };
        run.check_policies()?;
        Ok(run)
    }

    /// Every table's policies must be the scenario's.
    fn check_policies(&self) -> Result<()> {
        let known = self.policies();
        let mut tables = vec![
            ("cycles.parquet", &self.cycles),
            ("events.parquet", &self.events),
            ("summary.parquet", &self.summary),
        ];
        for (file, table) in [
            ("spectra.parquet", &self.spectra),
            ("inspections.parquet", &self.inspections),
            ("costs.parquet", &self.costs),
        ] {
            if let Some(table) = table {
                tables.push((file, table));
            }
        }
        for (file, table) in tables {
            let names = self.column(table, file, "policy", Table::strs)?;
            if let Some(stranger) = names.iter().find(|n| !known.contains(n)) {
                return Err(Error::input(format!(
                    "{}: policy '{stranger}' is not in the manifest's scenario (known: {})",
                    self.dir.join(file).display(),
                    known.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// Policy names in scenario order.
    pub fn policies(&self) -> Vec<String> {
        self.scenario
            .policies
            .iter()
            .map(|p| p.name.clone())
            .collect()
    }

    /// Route length (km).
    pub fn route_km(&self) -> f64 {
        1e-3 * self.scenario.route.length_m
    }

    /// The highest traffic speed of any policy (km/h): the line speed for speed bands.
    pub fn line_speed_kmh(&self) -> f64 {
        self.scenario
            .policies
            .iter()
            .flat_map(|p| p.traffic.iter().map(|t| t.speed_kmh))
            .fold(0.0, f64::max)
    }

    /// The section-SD tamping limit of a policy (mm), if it has one.
    pub fn intervention_limit_mm(&self, policy: &str) -> Option<f64> {
        let spec = self.scenario.policies.iter().find(|p| p.name == policy)?;
        match spec.maintenance.as_ref()?.trigger {
            Trigger::SectionSd { limit_mm } => Some(limit_mm),
            _ => None,
        }
    }

    /// A column of one of the run's tables, or an error naming the file and column.
    pub fn column<'a, T: ?Sized>(
        &self,
        table: &'a Table,
        file: &str,
        name: &str,
        get: fn(&'a Table, &str) -> Option<&'a T>,
    ) -> Result<&'a T> {
        get(table, name).ok_or_else(|| {
            Error::input(format!(
                "{}: column {name} missing or of the wrong type",
                self.dir.join(file).display()
            ))
        })
    }
}
