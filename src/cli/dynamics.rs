//! `trackdet pass` and `trackdet modes`: one vehicle pass over a profile with the `lumped` or
//! `beam` solver, and the natural modes of a vehicle on a lumped track. Argument parsing,
//! kN/km/h at the edge, tables and printing only; the physics is in `solver` and `vehicle`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde_json::json;

use crate::error::{Error, Result};
use crate::output::{Column, Table, read_profile, write_table};
use crate::profile::{DefectSpec, Geometry};
use crate::rng::{self, Label};
use crate::solver::{BeamTheory, Options, PassResult, Solver, SolverKind};
use crate::track::Track;
use crate::vehicle::Vehicle;
use crate::vehicle::modes::{FrictionState, natural_modes};

/// Sample spacing of generated flat/defect geometry (m): Hunt's 0.1 m (numerics.md §3).
const GENERATED_DX_M: f64 = 0.1;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverChoice {
    /// Hunt's equivalent lumped track under each wheel (fast).
    Lumped,
    /// Discretely supported rail on pads, sleepers and ballast (resolves sleeper passing).
    Beam,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TheoryChoice {
    Timoshenko,
    Euler,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrictionChoice {
    /// Friction dampers stuck: their series stiffness acts in parallel with the spring.
    Locked,
    /// Friction dampers sliding: the spring alone.
    Sliding,
}

/// Arguments of `trackdet pass`.
#[derive(Debug, Args)]
pub struct PassArgs {
    /// Vehicle: a built-in name (e.g. hunt-freight-25t) or a vehicle TOML file.
    #[arg(long)]
    pub vehicle: String,
    /// Track: a built-in name (e.g. hunt-standard) or a track TOML file.
    #[arg(long)]
    pub track: String,
    /// Speed (km/h).
    #[arg(long)]
    pub speed_kmh: f64,
    /// Track model.
    #[arg(long, value_enum, default_value = "lumped")]
    pub solver: SolverChoice,
    /// Rail theory of the beam solver.
    #[arg(long, value_enum, default_value = "timoshenko")]
    pub beam_theory: TheoryChoice,
    /// Measured or generated profile (CSV/Parquet with x_m, vertical_mm).
    #[arg(long, conflicts_with_all = ["defects", "length_m"])]
    pub profile: Option<PathBuf>,
    /// Discrete defect SHAPE:key=value,... (repeatable); none means flat track.
    #[arg(long = "defect", value_name = "SPEC")]
    pub defects: Vec<String>,
    /// Length of the generated track (m), required without --profile.
    #[arg(long)]
    pub length_m: Option<f64>,
    /// Time step (s); chosen from the model when absent.
    #[arg(long)]
    pub dt_s: Option<f64>,
    /// Write time histories (t_s, x_m, wheel1_kn ... wheelN_kn) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write one row per sleeper (sleeper, x_m, peak_rail_seat_kn, peak_ballast_kn, min_rail_seat_kn).
    #[arg(long)]
    pub sleepers_out: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `trackdet modes`.
#[derive(Debug, Args)]
pub struct ModesArgs {
    /// Vehicle: a built-in name or a vehicle TOML file.
    #[arg(long)]
    pub vehicle: String,
    /// Track whose lumped equivalent carries the wheelsets.
    #[arg(long, default_value = "hunt-standard")]
    pub track: String,
    /// State of friction dampers in the linearisation.
    #[arg(long, value_enum, default_value = "locked")]
    pub friction: FrictionChoice,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `trackdet pass`.
pub fn run_pass(args: &PassArgs) -> Result<String> {
    let vehicle = Vehicle::load(&args.vehicle)?;
    let track = Track::load(&args.track)?;
    let geometry = pass_geometry(args)?;
    let options = Options {
        dt_s: args.dt_s,
        record_histories: args.out.is_some(),
        beam_theory: match args.beam_theory {
            TheoryChoice::Timoshenko => BeamTheory::Timoshenko,
            TheoryChoice::Euler => BeamTheory::Euler,
        },
        ..Options::default()
    };
    let kind = match args.solver {
        SolverChoice::Lumped => SolverKind::Lumped,
        SolverChoice::Beam => SolverKind::Beam,
    };
    if !(args.speed_kmh.is_finite() && args.speed_kmh > 0.0) {
        return Err(Error::input(format!(
            "--speed-kmh {} must be a positive speed",
            args.speed_kmh
        )));
    }
    let solver = Solver::new(kind, track, options);
    let result = solver.pass(&geometry, &vehicle, args.speed_kmh / 3.6)?;
    if let Some(path) = &args.out {
        write_table(path, &history_table(&result))?;
    }
    if let Some(path) = &args.sleepers_out {
        write_table(path, &sleeper_table(&result))?;
    }
    let mut text = String::new();
    for warning in &vehicle.warnings {
        text.push_str(&format!("warning: {warning}\n"));
    }
    text.push_str(&summary_text(&result, args.json));
    Ok(text.trim_end().to_string())
}

fn pass_geometry(args: &PassArgs) -> Result<Geometry> {
    if let Some(path) = &args.profile {
        return Ok(read_profile(path, None)?.geometry());
    }
    let length = args.length_m.ok_or_else(|| {
        Error::input("pass needs --profile FILE or --length-m L (with optional --defect SPEC)")
    })?;
    if !(length.is_finite() && length > 0.0 && length <= 1e5) {
        return Err(Error::input(format!(
            "--length-m {length} must be in 0 < L <= 100000 m"
        )));
    }
    let mut rng = rng::stream(0, &[Label::Text("pass"), Label::Text("defects")]);
    let mut defects = Vec::new();
    for spec in &args.defects {
        defects.extend(DefectSpec::parse(spec)?.realise(length, &mut rng));
    }
    Ok(Geometry::flat(length, GENERATED_DX_M, &defects))
}

fn kn(values: &[f64]) -> Vec<f64> {
    values.iter().map(|v| v / 1e3).collect()
}

fn history_table(result: &PassResult) -> Table {
    let mut table = Table::new();
    if let Some(h) = &result.histories {
        table.push("t_s", Column::F64(h.t_s.clone()));
        table.push("x_m", Column::F64(h.x_m.clone()));
        for (j, forces) in h.wheel_force_n.iter().enumerate() {
            table.push(format!("wheel{}_kn", j + 1), Column::F64(kn(forces)));
        }
    }
    table
}

fn sleeper_table(result: &PassResult) -> Table {
    let s = &result.sleepers;
    let count = s.x_m.len();
    let over_axles = |values: &[f64]| {
        (0..count)
            .map(|i| s.max_over_axles(values, i) / 1e3)
            .collect()
    };
    Table::new()
        .with(
            "sleeper",
            Column::I64((0..count).map(|i| s.first_index + i as i64).collect()),
        )
        .with("x_m", Column::F64(s.x_m.clone()))
        .with(
            "peak_rail_seat_kn",
            Column::F64(over_axles(&s.peak_rail_seat_n)),
        )
        .with(
            "peak_ballast_kn",
            Column::F64(over_axles(&s.peak_ballast_n)),
        )
        .with("min_rail_seat_kn", Column::F64(kn(&s.min_rail_seat_n)))
}

fn summary_text(result: &PassResult, as_json: bool) -> String {
    let s = &result.summary;
    let static_force =
        s.static_wheel_force_n.iter().sum::<f64>() / s.static_wheel_force_n.len().max(1) as f64;
    if as_json {
        return json!({
            "static_wheel_force_kn": static_force / 1e3,
            "peak_wheel_force_kn": kn(&s.peak_wheel_force_n),
            "min_wheel_force_kn": kn(&s.min_wheel_force_n),
            "contact_loss": s.contact_loss,
            "peak_ballast_force_kn": s.peak_ballast_force_n / 1e3,
            "dt_s": s.dt_s,
            "steps": s.steps,
        })
        .to_string();
    }
    let list = |values: &[f64]| {
        values
            .iter()
            .map(|v| format!("{:.1}", v / 1e3))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "static wheel force {:.2} kN\npeak wheel force (kN, from the front): {}\nmin wheel force (kN): {}\n\
         contact loss: {}\npeak ballast force per rail seat {:.2} kN\ndt {:e} s, {} steps",
        static_force / 1e3,
        list(&s.peak_wheel_force_n),
        list(&s.min_wheel_force_n),
        if s.contact_loss { "yes" } else { "no" },
        s.peak_ballast_force_n / 1e3,
        s.dt_s,
        s.steps
    )
}

/// Runs `trackdet modes`.
pub fn run_modes(args: &ModesArgs) -> Result<String> {
    let vehicle = Vehicle::load(&args.vehicle)?;
    let track = Track::load(&args.track)?;
    let friction = match args.friction {
        FrictionChoice::Locked => FrictionState::Locked,
        FrictionChoice::Sliding => FrictionState::Sliding,
    };
    let modes = natural_modes(&vehicle.rail_model(), &track.lumped(), friction);
    if args.json {
        let list: Vec<_> = modes
            .iter()
            .map(|m| json!({"name": m.name, "frequency_hz": m.frequency_hz}))
            .collect();
        return Ok(json!({
            "vehicle": vehicle.name,
            "track": track.name(),
            "friction": if friction == FrictionState::Locked { "locked" } else { "sliding" },
            "modes": list,
        })
        .to_string());
    }
    let mut text = format!(
        "{} on {} (lumped), friction {:?}\n",
        vehicle.name,
        track.name(),
        args.friction
    );
    for mode in &modes {
        text.push_str(&format!("{:>10.3} Hz  {}\n", mode.frequency_hz, mode.name));
    }
    Ok(text.trim_end().to_string())
}
