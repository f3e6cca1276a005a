//! A series of sleeper loads applied to a law: measured loads (wheel-impact load detectors,
//! instrumented sleepers) or another code's forces, row by row, each sleeper on its own.

use super::{EffectiveLoad, Law, SettlementLaw, SleeperState};
use crate::error::{Error, Result};

/// Distinct sleepers closer than this (m) are taken for a mistyped duplicate of one sleeper.
pub const SAME_SLEEPER_M: f64 = 1e-3;

/// One row of a load series: `passes` consecutive axle passes of sleeper force `force_n`
/// on the sleeper at `x_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadRow {
    /// Sleeper position (m).
    pub x_m: f64,
    /// Sleeper (rail-seat) force of each pass (N).
    pub force_n: f64,
    /// Number of consecutive axle passes at that force.
    pub passes: f64,
}

/// The settlement of every sleeper of a series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesSettlement {
    /// Sleeper positions, ascending, each once.
    pub x_m: Vec<f64>,
    /// Settlement of each sleeper after all its rows, m.
    pub settlement_m: Vec<f64>,
    /// Settlement of the row's sleeper after each row, in the rows' order, m.
    pub after_row_m: Vec<f64>,
}

/// Applies `rows` in order to fresh sleepers (one per distinct `x_m`), each row as one block
/// of constant load by [`SettlementLaw::advance`]: a law continues from row to row by its own
/// rule (strain hardening, Varandas' histogram), so rows of one sleeper may be interleaved
/// with other sleepers' rows in any way. `load_of` turns a sleeper force (N) into what the
/// law reads. Errors name the row (1-based, in the input's order) and the column: a force
/// that is negative or not finite, passes that are not a whole number >= 1, a position that
/// is not finite or lies within [`SAME_SLEEPER_M`] of another without being equal to it.
pub fn settle_series(
    law: &Law,
    rows: &[LoadRow],
    load_of: impl Fn(f64) -> Result<EffectiveLoad>,
) -> Result<SeriesSettlement> {
    if rows.is_empty() {
        return Err(Error::input("no load rows"));
    }
    for (i, row) in rows.iter().enumerate() {
        check_row(i + 1, row)?;
    }
    let x_m = sleepers(rows)?;
    let mut states = vec![SleeperState::default(); x_m.len()];
    let mut after_row_m = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let sleeper = x_m.partition_point(|&x| x < row.x_m);
        let state = &mut states[sleeper];
        law.advance(state, load_of(row.force_n)?, row.passes)
            .map_err(|e| Error::Numerics(format!("row {}: {e}", i + 1)))?;
        after_row_m.push(state.settlement_m);
    }
    Ok(SeriesSettlement {
        settlement_m: states.iter().map(|s| s.settlement_m).collect(),
        x_m,
        after_row_m,
    })
}

fn check_row(row: usize, load: &LoadRow) -> Result<()> {
    let bad = |column: &str, value: f64, allowed: &str| {
        Err(Error::input(format!(
            "row {row}, column {column}: {value} must be {allowed}"
        )))
    };
    if !load.x_m.is_finite() {
        return bad("x_m", load.x_m, "a finite position in m");
    }
    if !(load.force_n.is_finite() && load.force_n >= 0.0) {
        return bad("force_kn", load.force_n * 1e-3, "finite and >= 0 kN");
    }
    if !(load.passes.is_finite() && load.passes >= 1.0 && load.passes.fract() == 0.0) {
        return bad("passes", load.passes, "a whole number >= 1");
    }
    Ok(())
}

/// The distinct sleeper positions, ascending; near-duplicates are an error naming both rows.
fn sleepers(rows: &[LoadRow]) -> Result<Vec<f64>> {
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| rows[a].x_m.total_cmp(&rows[b].x_m).then(a.cmp(&b)));
    let mut x_m: Vec<f64> = Vec::new();
    let mut first_row = 0;
    for &i in &order {
        let x = rows[i].x_m;
        match x_m.last() {
            Some(&last) if last == x => {}
            Some(&last) if x - last < SAME_SLEEPER_M => {
                return Err(Error::input(format!(
                    "row {}, column x_m: {x} m is within {} mm of the sleeper at {last} m \
                     (row {}) but not equal to it; give one sleeper's rows the same x_m",
                    i + 1,
                    SAME_SLEEPER_M * 1e3,
                    first_row + 1
                )));
            }
            _ => {
                x_m.push(x);
                first_row = i;
            }
        }
    }
    Ok(x_m)
}
