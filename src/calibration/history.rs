//! A route's recorded geometry history: section SDs (D1 band, mm) at the recording-car runs,
//! and the work done on it (tamping, renewal), read from CSV or Parquet and checked against
//! the scenario (its sections and horizon).

use std::path::Path;

use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::maintenance::{Action, RecordedWork};
use crate::output::{self, Column, Table};

/// One recorded section SD.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Years since the scenario's start.
    pub years: f64,
    /// Index of the scenario's section.
    pub section: usize,
    /// The recorded SD of longitudinal level D1 (mm).
    pub sd_d1_mm: f64,
}

/// The history file's records, in file order, with the file's SHA-256.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    /// The records, in file order.
    pub records: Vec<Record>,
    /// SHA-256 of the file's bytes (hex), recorded in the fitted scenario.
    pub sha256: String,
}

/// The columns of a history file.
pub const COLUMNS: [&str; 4] = ["years", "start_m", "end_m", "sd_d1_mm"];

/// A section of the scenario: [start_m, end_m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Start along the route (m).
    pub start_m: f64,
    /// End along the route (m).
    pub end_m: f64,
}

/// Reads and checks a history. `sections` are the scenario's, `tolerance_m` how far a
/// recorded section end may lie from the scenario's (half a sample), `horizon_years` the
/// scenario's horizon. Every message names the file, the row (data rows from 1) and the column.
pub fn read(
    path: &Path,
    sections: &[Section],
    tolerance_m: f64,
    horizon_years: f64,
) -> Result<History> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let table = output::read_table(path)?;
    let records = records(&table, &file, sections, tolerance_m, horizon_years)?;
    Ok(History {
        records,
        sha256: output::hex(&Sha256::digest(&bytes)),
    })
}

/// The records of a history table (see [`read`]).
pub fn records(
    table: &Table,
    file: &str,
    sections: &[Section],
    tolerance_m: f64,
    horizon_years: f64,
) -> Result<Vec<Record>> {
    let columns = COLUMNS
        .iter()
        .map(|name| numbers(table, name, file, &COLUMNS))
        .collect::<Result<Vec<_>>>()?;
    let rows = table.rows();
    if rows == 0 {
        return Err(Error::input(format!(
            "{file}: the history is empty (no rows); give one row per section and recording \
             run with columns {}",
            COLUMNS.join(", ")
        )));
    }
    (0..rows)
        .map(|i| {
            let at = |c: usize| columns[c][i];
            let bad = |c: usize, why: String| {
                Error::input(format!(
                    "{file}: row {}, column {}: {} {why}",
                    i + 1,
                    COLUMNS[c],
                    at(c)
                ))
            };
            let years = at(0);
            if !(years.is_finite() && years >= 0.0) {
                return Err(bad(0, "is not a time since the start (>= 0 years)".into()));
            }
            if years > horizon_years + 1e-9 {
                return Err(bad(
                    0,
                    format!(
                        "is beyond the scenario's horizon_years = {horizon_years}: the \
                         history is longer than the forecast (raise horizon_years)"
                    ),
                ));
            }
            let sd = at(3);
            if !(sd.is_finite() && (0.0..=1000.0).contains(&sd)) {
                return Err(bad(3, "is not a section SD in [0, 1000] mm".into()));
            }
            let section = section_of(sections, tolerance_m, (at(1), at(2)), bad)?;
            Ok(Record {
                years,
                section,
                sd_d1_mm: sd,
            })
        })
        .collect()
}

/// The index of the scenario's section [start, end) (within `tolerance_m`); `bad(column, why)`
/// makes the error (column 1 for the start, 2 for the end).
fn section_of(
    sections: &[Section],
    tolerance_m: f64,
    (start_m, end_m): (f64, f64),
    bad: impl Fn(usize, String) -> Error,
) -> Result<usize> {
    let section = sections
        .iter()
        .position(|s| (s.start_m - start_m).abs() <= tolerance_m)
        .ok_or_else(|| {
            bad(
                1,
                format!(
                    "m starts no section of the scenario (sections start at {})",
                    list(sections.iter().map(|s| s.start_m))
                ),
            )
        })?;
    if (sections[section].end_m - end_m).abs() > tolerance_m {
        return Err(bad(
            2,
            format!(
                "m does not end the scenario's section starting at {} m (it ends at {} m)",
                sections[section].start_m, sections[section].end_m
            ),
        ));
    }
    Ok(section)
}

/// The columns of an events file (`--events`): what was done where and when.
pub const EVENT_COLUMNS: [&str; 4] = ["years", "start_m", "end_m", "kind"];

/// The work kinds an events file may hold, as written in its `kind` column.
pub const EVENT_KINDS: [&str; 2] = ["tamping", "renewal"];

/// Reads and checks an events file (`--events`): one row per intervention, `years` in
/// (0, horizon], `start_m`/`end_m` one of the scenario's sections, `kind` tamping or renewal.
/// Returns the work and the file's SHA-256; messages name the file, row and column.
pub fn read_events(
    path: &Path,
    sections: &[Section],
    tolerance_m: f64,
    horizon_years: f64,
) -> Result<(Vec<RecordedWork>, String)> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let table = output::read_table_with_text(path, &["kind"])?;
    let work = recorded_work(&table, &file, sections, tolerance_m, horizon_years)?;
    Ok((work, output::hex(&Sha256::digest(&bytes))))
}

/// The recorded work of an events table (see [`read_events`]).
pub fn recorded_work(
    table: &Table,
    file: &str,
    sections: &[Section],
    tolerance_m: f64,
    horizon_years: f64,
) -> Result<Vec<RecordedWork>> {
    let columns = EVENT_COLUMNS[..3]
        .iter()
        .map(|name| numbers(table, name, file, &EVENT_COLUMNS))
        .collect::<Result<Vec<_>>>()?;
    let kinds = match table.get("kind") {
        Some(Column::Str(values)) => values.clone(),
        Some(_) => {
            return Err(Error::input(format!(
                "{file}: column kind must hold text ({})",
                EVENT_KINDS.join(" or ")
            )));
        }
        None => {
            return Err(Error::input(format!(
                "{file}: no column kind; an events file needs the columns {} (found: {})",
                EVENT_COLUMNS.join(", "),
                table.names().join(", ")
            )));
        }
    };
    (0..table.rows())
        .map(|i| {
            let at = |c: usize| columns[c][i];
            let bad = |c: usize, why: String| {
                Error::input(format!(
                    "{file}: row {}, column {}: {} {why}",
                    i + 1,
                    EVENT_COLUMNS[c],
                    at(c)
                ))
            };
            let years = at(0);
            if !(years.is_finite() && years > 0.0 && years <= horizon_years + 1e-9) {
                return Err(bad(
                    0,
                    format!(
                        "is not a time in (0, {horizon_years}] years (the scenario's                          horizon_years)"
                    ),
                ));
            }
            let section = section_of(sections, tolerance_m, (at(1), at(2)), bad)?;
            let action = match kinds[i].trim() {
                "tamping" => Action::Tamp,
                "renewal" => Action::Renew,
                other => {
                    return Err(Error::input(format!(
                        "{file}: row {}, column kind: '{other}' is not one of {}",
                        i + 1,
                        EVENT_KINDS.join(", ")
                    )));
                }
            };
            Ok(RecordedWork {
                years,
                section,
                action,
            })
        })
        .collect()
}

/// A numeric column, or an error naming the file, the missing column and `all`, the columns
/// the file needs.
fn numbers(table: &Table, name: &str, file: &str, all: &[&str]) -> Result<Vec<f64>> {
    match table.get(name) {
        Some(Column::F64(values)) => Ok(values.clone()),
        Some(Column::I64(values)) => Ok(values.iter().map(|v| *v as f64).collect()),
        Some(_) => Err(Error::input(format!(
            "{file}: column {name} must be numeric"
        ))),
        None => Err(Error::input(format!(
            "{file}: no column {name}; the file needs the columns {} (found: {})",
            all.join(", "),
            table.names().join(", ")
        ))),
    }
}

fn list(values: impl Iterator<Item = f64>) -> String {
    let values: Vec<String> = values.map(|v| format!("{v}")).collect();
    if values.len() > 8 {
        format!(
            "{}, ..., {} m",
            values[..4].join(", "),
            values[values.len() - 1]
        )
    } else {
        format!("{} m", values.join(", "))
    }
}
