//! Sleeper-load files for `trackdet settle`: CSV or Parquet with the numeric columns `x_m`,
//! `force_kn` and `passes` (whole numbers may be stored as integers), one row per block of
//! consecutive passes on one sleeper.

use std::path::Path;

use super::{Column, read_table};
use crate::error::{Error, Result};

/// The three columns of a load file, row by row as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadColumns {
    /// Position along the track (m).
    pub x_m: Vec<f64>,
    /// Force (kN).
    pub force_kn: Vec<f64>,
    /// Passes at that force.
    pub passes: Vec<f64>,
}

/// Reads a load file; a missing or non-numeric column is an error naming the file and column.
pub fn read_loads(path: &Path) -> Result<LoadColumns> {
    let table = read_table(path)?;
    let column = |name: &str| -> Result<Vec<f64>> {
        match table.get(name) {
            Some(Column::F64(values)) => Ok(values.clone()),
            Some(Column::I64(values)) => Ok(values.iter().map(|&v| v as f64).collect()),
            Some(_) => Err(Error::input(format!(
                "{}: column {name} must hold numbers",
                path.display()
            ))),
            None => Err(Error::input(format!(
                "{}: missing column {name} (expected x_m, force_kn, passes; found {})",
                path.display(),
                table.names().join(", ")
            ))),
        }
    };
    Ok(LoadColumns {
        x_m: column("x_m")?,
        force_kn: column("force_kn")?,
        passes: column("passes")?,
    })
}
