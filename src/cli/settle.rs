//! `trackdet settle`: a settlement law driven by given sleeper loads (measured, or another
//! code's), with no dynamics: the route by which the laws are checked against other codes.

use std::path::{Path, PathBuf};

use clap::Args;

use super::deteriorate::parse_law;
use crate::error::{Error, Result};
use crate::output::{self, Column, Table};
use crate::settlement::{
    EffectiveLoad, Law, LoadQuantity, LoadRow, SeriesSettlement, SettlementLaw, settle_series,
};
use crate::track::{InfluenceLine, Track};

/// Options of `trackdet settle`.
#[derive(Debug, Args)]
pub struct SettleArgs {
    /// Sleeper loads (.csv or .parquet): x_m (sleeper position), force_kn (sleeper force of
    /// one axle pass), passes (consecutive passes at that force); rows apply in order, each
    /// sleeper on its own.
    #[arg(long)]
    pub loads: PathBuf,
    /// Settlement law: a name (default parameters) or a TOML file with `law = "NAME"` and its
    /// parameters, as for `deteriorate --law`.
    #[arg(long)]
    pub law: String,
    /// Output (.csv or .parquet): x_m, settlement_mm per sleeper.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write one row per input row: x_m, force_kn, passes, settlement_mm after it.
    #[arg(long)]
    pub history: Option<PathBuf>,
    /// Track (built-in name or file) for laws that read an axle load (shenton, sato, ore-d117)
    /// or a deflection (guerin): the sleeper force is turned into them by the track's static
    /// Hetényi line (an axle directly over the sleeper) and its seat stiffness.
    #[arg(long)]
    pub track: Option<String>,
}

/// Runs `trackdet settle`.
pub fn run_settle(args: &SettleArgs) -> Result<String> {
    let law = parse_law(&args.law)?;
    for (flag, path) in [
        ("--out", Some(&args.out)),
        ("--history", args.history.as_ref()),
    ] {
        if path.is_some_and(|p| same_file(p, &args.loads)) {
            return Err(Error::input(format!(
                "{flag} {}: would overwrite the --loads file",
                args.loads.display()
            )));
        }
    }
    if args.history.as_ref() == Some(&args.out) {
        return Err(Error::input(format!(
            "--history {}: the same file as --out",
            args.out.display()
        )));
    }
    let load_of = load_rule(&law, args.track.as_deref())?;
    let columns = output::read_loads(&args.loads)?;
    let rows: Vec<LoadRow> = (0..columns.x_m.len())
        .map(|i| LoadRow {
            x_m: columns.x_m[i],
            force_n: columns.force_kn[i] * 1e3,
            passes: columns.passes[i],
        })
        .collect();
    let settled = settle_series(&law, &rows, load_of)
        .map_err(|e| Error::input(format!("{}: {e}", args.loads.display())))?;
    output::write_table(&args.out, &sleeper_table(&settled))?;
    let mut text = format!(
        "{} rows on {} sleepers, law {}: settlement {:.4} to {:.4} mm; wrote {}",
        rows.len(),
        settled.x_m.len(),
        law.name(),
        1e3 * settled
            .settlement_m
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
        1e3 * settled.settlement_m.iter().copied().fold(0.0, f64::max),
        args.out.display()
    );
    if let Some(path) = &args.history {
        output::write_table(path, &history_table(&columns, &settled))?;
        text.push_str(&format!(", {}", path.display()));
    }
    Ok(text)
}

/// How a sleeper force (N) becomes the load the law reads.
fn load_rule(law: &Law, track: Option<&str>) -> Result<impl Fn(f64) -> Result<EffectiveLoad>> {
    let needs_track = matches!(
        law.reads(),
        LoadQuantity::AxleLoad | LoadQuantity::Deflection
    );
    if law.reads() == LoadQuantity::LateralRatio {
        return Err(Error::input(format!(
            "--law {}: a lateral law; settle takes vertical sleeper forces \
             (use varandas, li-selig, or shenton, sato, ore-d117, guerin with --track)",
            law.name()
        )));
    }
    // Static sleeper force and deflection per newton of axle load (one axle over the sleeper).
    let (force_per_axle_n, deflection_per_n) = match track {
        Some(name) => {
            let track = Track::load(name)?;
            let foundation = track.series_foundation_n_per_m2();
            let spacing = track.spacing_m();
            let line = InfluenceLine::hetenyi(
                foundation,
                track.data.rail.bending_stiffness_n_m2,
                spacing,
                0.0,
            );
            let mut share = 0.0;
            line.for_each(0.0, |sleeper, weight| {
                if sleeper == 0 {
                    share = weight;
                }
            });
            // Two wheels per axle, one rail seat per wheel.
            (0.5 * share, 1.0 / (foundation * spacing))
        }
        None if needs_track => {
            return Err(Error::input(format!(
                "--law {}: the law reads an axle load or a deflection; give --track to turn \
                 the sleeper forces into them",
                law.name()
            )));
        }
        None => (1.0, 0.0),
    };
    Ok(move |force_n: f64| {
        EffectiveLoad::from_peak(
            1.0,
            force_per_axle_n,
            force_n,
            force_per_axle_n * deflection_per_n,
        )
    })
}

fn sleeper_table(settled: &SeriesSettlement) -> Table {
    Table::new()
        .with("x_m", Column::F64(settled.x_m.clone()))
        .with(
            "settlement_mm",
            Column::F64(millimetres(&settled.settlement_m)),
        )
}

fn history_table(columns: &output::LoadColumns, settled: &SeriesSettlement) -> Table {
    Table::new()
        .with("x_m", Column::F64(columns.x_m.clone()))
        .with("force_kn", Column::F64(columns.force_kn.clone()))
        .with("passes", Column::F64(columns.passes.clone()))
        .with(
            "settlement_mm",
            Column::F64(millimetres(&settled.after_row_m)),
        )
}

fn millimetres(values_m: &[f64]) -> Vec<f64> {
    values_m.iter().map(|v| v * 1e3).collect()
}

/// True if both paths name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}
