//! `trackdet pass` and `trackdet modes`: one vehicle pass over a profile with the `lumped` or
//! `beam` solver, and the natural modes of a vehicle on a lumped track. Argument parsing,
//! kN/km/h at the edge, tables and printing only; the physics is in `solver` and `vehicle`.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::values::DefectArg;
use crate::error::{Error, Result};
use crate::output::{Column, Table, read_profile, write_table};
use crate::profile::Geometry;
use crate::rng::{self, Label};
use crate::solver::curve_loads::CurveLoads;
use crate::solver::lateral::{LateralPass, LateralResult, WheelLoads};
use crate::solver::lateral_modes::lateral_modes;
use crate::solver::{BeamTheory, Integrator, Options, PassResult, Solver, SolverKind};
use crate::track::Track;
use crate::track::curves::{Curve, CurvePoint, Layout};
use crate::vehicle::modes::{FrictionState, natural_modes};
use crate::vehicle::{GRAVITY_M_PER_S2, Vehicle};

/// Sample spacing of generated flat/defect geometry (m): the default spacing, Hunt's 0.1 m.
const GENERATED_DX_M: f64 = crate::scenario::DEFAULT_DX_M;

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
    #[arg(long, value_parser = super::limits::speed_kmh)]
    pub speed_kmh: f64,
    /// Track model.
    #[arg(long, value_enum, default_value = "lumped")]
    pub solver: SolverKind,
    /// Rail theory of the beam solver.
    #[arg(long, value_enum, default_value = "timoshenko")]
    pub beam_theory: BeamTheory,
    /// Time integrator: `fast` (default) or `reference`, today's scheme kept to measure the
    /// fast path's accuracy and speed-up against.
    #[arg(long, value_enum, default_value = "fast")]
    pub integrator: Integrator,
    /// Measured or generated profile (CSV/Parquet with x_m, vertical_mm).
    #[arg(long, conflicts_with_all = ["defects", "length_m"])]
    pub profile: Option<PathBuf>,
    /// Discrete defect SHAPE:key=value,... (repeatable); none means flat track.
    #[arg(long = "defect", value_name = "SPEC", value_parser = super::values::defect)]
    pub defects: Vec<DefectArg>,
    /// Length of the generated track (m), required without --profile.
    #[arg(long, value_parser = super::limits::length_m)]
    pub length_m: Option<f64>,
    /// Time step (s); chosen from the model when absent.
    #[arg(long, value_parser = super::limits::dt_s)]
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
    /// Also run the lateral solver (two-axle vehicles with a [lateral] table, e.g.
    /// hunt-wagon-a): the vertical pass gives the wheel loads, the lateral alignment and
    /// lateral kinks (--defect lateral-kink:at_m=..,angle_mrad=..) drive the lateral motion.
    /// Adds wheelN_lat_kn (wheelset on track, left positive), wheelN_left_lat_kn,
    /// wheelN_right_lat_kn, wheelN_lat_disp_mm (wheelset relative to the rails) and
    /// wheelN_track_lat_kn to --out, lateral sleeper forces and L/P to --sleepers-out, and
    /// peak_lateral_force_kn, flange_contact, wheel_unloaded, peak_y_over_q (wheels with load),
    /// prudhomme_limit_kn and prudhomme_exceeded to --json.
    #[arg(long)]
    pub lateral: bool,
    /// Time step of the lateral solver (s); chosen from the creep damping when absent.
    #[arg(long, value_parser = super::limits::dt_s, requires = "lateral")]
    pub lateral_dt_s: Option<f64>,
    #[command(flatten)]
    pub curve: CurveArgs,
}

/// One curve over the whole profile, for studies of a single curve (`pass`, `deteriorate`).
#[derive(Debug, Clone, Copy, Args)]
pub struct CurveArgs {
    /// Radius of one curve over the whole profile (m, |R| >= 150; positive curving left in the
    /// direction of running, negative right). The curve acts through the lateral solver
    /// (two-axle vehicles with a [lateral] table: hunt-wagon-a, hunt-wagon-b), so it needs
    /// --lateral; `deteriorate` also settles the more loaded rail (its quasi-static load in the
    /// curve). `pass --json` then adds cant_deficiency_mm, uncompensated_lateral_m_s2 (m/s²,
    /// positive toward the outside), the steady curving values steady_lateral_force_kn per
    /// wheelset (kN, on the track, toward the outer rail) and angle_of_attack_mrad (mrad, nose
    /// toward the outer rail), and quasi_static_wheel_kn, the outer and the inner rail's
    /// quasi-static wheel load (kN).
    #[arg(
        long,
        value_parser = super::limits::curve_radius_m,
        allow_negative_numbers = true,
        requires = "lateral"
    )]
    pub curve_radius_m: Option<f64>,
    /// Cant of the curve, the outer rail's elevation (mm, 0-200; default 0).
    #[arg(long, value_parser = super::limits::cant_mm, requires = "curve_radius_m")]
    pub cant_mm: Option<f64>,
    /// Clothoid transition into the curve at the start of the profile (m): curvature and cant
    /// rise linearly over it; default 0, the whole length at full curvature.
    #[arg(long, value_parser = super::limits::transition_m, requires = "curve_radius_m")]
    pub transition_m: Option<f64>,
}

impl CurveArgs {
    /// The curve over `start_m .. end_m` (straight without --curve-radius-m).
    pub fn layout(&self, start_m: f64, end_m: f64) -> Result<Layout> {
        let Some(radius) = self.curve_radius_m else {
            return Ok(Layout::default());
        };
        let curve = Curve {
            entry_m: self.transition_m.unwrap_or(0.0),
            exit_m: 0.0,
            ..Curve::new(radius, 1e-3 * self.cant_mm.unwrap_or(0.0), 0.0)
        };
        let keys = ["--curve-radius-m", "--cant-mm", "--transition-m"];
        curve.validate(end_m - start_m, "", keys)?;
        Layout::single(start_m, end_m, curve)
    }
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
    pub friction: FrictionState,
    /// Lateral modes instead: the linearised two-axle vehicle (linear Kalker creep, no flange)
    /// on the lumped lateral track, at --speed-kmh: wheelset-on-track, kinematic and body
    /// modes with frequency and damping ratio (negative = unstable).
    #[arg(long)]
    pub lateral: bool,
    /// Speed for the lateral modes (km/h); creep damping falls as 1/v.
    #[arg(long, value_parser = super::limits::speed_kmh, requires = "lateral")]
    pub speed_kmh: Option<f64>,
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
        beam_theory: args.beam_theory,
        integrator: args.integrator,
        ..Options::default()
    };
    let kind = args.solver;
    if !(args.speed_kmh.is_finite() && args.speed_kmh > 0.0) {
        return Err(Error::input(format!(
            "--speed-kmh {} must be a positive speed",
            args.speed_kmh
        )));
    }
    let options = Options {
        record_histories: options.record_histories || args.lateral,
        ..options
    };
    let solver = Solver::new(kind, track, options);
    let result = solver
        .pass(&geometry, &vehicle, args.speed_kmh / 3.6)
        .map_err(|error| match error {
            Error::Divergence { x_m, message } if args.dt_s.is_some() => Error::Divergence {
                x_m,
                message: format!("{message} (--dt-s)"),
            },
            other => other,
        })?;
    if args.lateral {
        return run_lateral_pass(args, &vehicle, &solver.track, &geometry, &result);
    }
    if let Some(path) = &args.out {
        write_table(path, &history_table(&result))?;
    }
    if let Some(path) = &args.sleepers_out {
        write_table(path, &sleeper_table(&result))?;
    }
    let mut text = warnings(&vehicle);
    if let Some(warning) = result.summary.step_warning() {
        text.push_str(&format!("warning: {warning}\n"));
    }
    text.push_str(&summary_text(&result, args.json));
    Ok(text.trim_end().to_string())
}

fn warnings(vehicle: &Vehicle) -> String {
    vehicle
        .warnings
        .iter()
        .map(|warning| format!("warning: {warning}\n"))
        .collect()
}

fn run_lateral_pass(
    args: &PassArgs,
    vehicle: &Vehicle,
    track: &Track,
    geometry: &Geometry,
    vertical: &PassResult,
) -> Result<String> {
    let layout = args.curve.layout(geometry.start_m(), geometry.end_m())?;
    let pass = LateralPass::new(
        vehicle,
        track,
        args.speed_kmh / 3.6,
        args.lateral_dt_s,
        args.out.is_some(),
    )?
    .with_curves(&layout);
    let middle = 0.5 * (geometry.start_m() + geometry.end_m());
    let steady = layout
        .full_curve_at(middle)
        .map(|point| pass.steady_curving(point))
        .transpose()?;
    let histories = vertical.histories.as_ref().ok_or_else(|| {
        Error::Numerics("the vertical pass recorded no histories for the lateral pass".into())
    })?;
    let loads = WheelLoads::from_histories(histories);
    let (start, end) = loads
        .range_m()
        .ok_or_else(|| Error::input("the track is too short for a lateral pass"))?;
    let lateral = pass.run(geometry, &loads, start, end)?;
    if let Some(path) = &args.out {
        write_table(path, &lateral_history_table(&lateral, &loads))?;
    }
    if let Some(path) = &args.sleepers_out {
        write_table(path, &lateral_sleeper_table(vertical, &lateral))?;
    }
    let mut text = warnings(vehicle);
    if args.json {
        let mut summary: serde_json::Value = serde_json::from_str(&summary_text(vertical, true))
            .map_err(|e| Error::Numerics(format!("internal: summary JSON did not parse: {e}")))?;
        summary["peak_lateral_force_kn"] = json!(kn(&lateral.peak_lateral_force_n));
        summary["flange_contact"] = json!(lateral.flange_contact);
        summary["wheel_unloaded"] = json!(lateral.wheel_unloaded);
        summary["peak_y_over_q"] = json!(lateral.peak_y_over_q);
        summary["peak_lateral_offset_mm"] = json!(
            lateral
                .peak_offset_m
                .iter()
                .map(|m| m * 1e3)
                .collect::<Vec<_>>()
        );
        summary["peak_creep_utilisation"] = json!(lateral.peak_utilisation);
        let limits = prudhomme_limits_kn(vertical);
        summary["prudhomme_limit_kn"] = json!(limits);
        summary["prudhomme_exceeded"] = json!(
            lateral
                .peak_lateral_force_n
                .iter()
                .zip(&limits)
                .any(|(force, limit)| force / 1e3 > *limit)
        );
        let v = pass.speed_m_s();
        let point = steady.as_ref().map(|s| s.point).unwrap_or_default();
        summary["cant_deficiency_mm"] = json!(1e3 * point.cant_deficiency_m(v, GRAVITY_M_PER_S2));
        summary["uncompensated_lateral_m_s2"] =
            json!(point.uncompensated_m_s2(v, GRAVITY_M_PER_S2));
        let zeros = vec![0.0; lateral.peak_lateral_force_n.len()];
        summary["steady_lateral_force_kn"] = json!(
            steady
                .as_ref()
                .map_or(zeros.clone(), |s| kn(&s.lateral_force_n))
        );
        summary["angle_of_attack_mrad"] = json!(steady.as_ref().map_or(zeros, |s| {
            s.angle_of_attack_rad.iter().map(|a| a * 1e3).collect()
        }));
        summary["steady_flange_contact"] = json!(steady.as_ref().map(|s| s.flange_contact.clone()));
        summary["steady_converged"] = json!(steady.as_ref().map(|s| s.converged));
        summary["quasi_static_wheel_kn"] = json!(quasi_static_wheel_kn(vehicle, v, &point)?);
        summary["lateral_dt_s"] = json!(lateral.dt_s);
        summary["lateral_steps"] = json!(lateral.steps);
        text.push_str(&summary.to_string());
        return Ok(text);
    }
    text.push_str(&summary_text(vertical, false));
    text.push_str(&format!(
        "\npeak lateral force per wheelset (kN, from the front): {}\nPrud'homme limit (kN): {}\npeak Y/Q: {}\n\
         peak lateral offset (mm): {}\nflange contact: {}\nlateral dt {:e} s, {} steps",
        list_kn(&lateral.peak_lateral_force_n),
        prudhomme_limits_kn(vertical)
            .iter()
            .map(|v| format!("{v:.1}"))
            .collect::<Vec<_>>()
            .join(", "),
        lateral
            .peak_y_over_q
            .iter()
            .map(|r| format!("{r:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
        lateral
            .peak_offset_m
            .iter()
            .map(|m| format!("{:.2}", m * 1e3))
            .collect::<Vec<_>>()
            .join(", "),
        if lateral.flange_contact { "yes" } else { "no" },
        lateral.dt_s,
        lateral.steps
    ));
    if let Some(s) = &steady {
        let list = |values: &[f64], scale: f64| {
            values
                .iter()
                .map(|v| format!("{:.2}", v * scale))
                .collect::<Vec<_>>()
                .join(", ")
        };
        text.push_str(&format!(
            "\ncurve R {:.0} m, cant {:.0} mm: cant deficiency {:.1} mm, uncompensated lateral \
             acceleration {:.3} m/s²\nsteady lateral force per wheelset (kN, toward the outer \
             rail): {}\nangle of attack (mrad): {}\nsteady flange contact: {}{}",
            1.0 / s.point.curvature_per_m,
            1e3 * s.point.cant_m,
            1e3 * s.cant_deficiency_m,
            s.uncompensated_m_s2,
            list(&s.lateral_force_n, 1e-3),
            list(&s.angle_of_attack_rad, 1e3),
            s.flange_contact
                .iter()
                .map(|f| if *f { "yes" } else { "no" })
                .collect::<Vec<_>>()
                .join(", "),
            if s.converged {
                ""
            } else {
                " (the vehicle hunts in the curve: mean of the last 5 s)"
            }
        ));
        let [outer, inner] = quasi_static_wheel_kn(vehicle, pass.speed_m_s(), &s.point)?;
        text.push_str(&format!(
            "
quasi-static wheel load, outer / inner rail (kN): {outer:.1} / {inner:.1}"
        ));
    }
    Ok(text)
}

/// The quasi-static wheel loads of the outer and the inner rail at `point` (kN): n Q_0 ± ΔQ
/// (docs/vehicle-models.md §11); the straight track's Q_0 on both off a curve.
fn quasi_static_wheel_kn(
    vehicle: &Vehicle,
    speed_m_s: f64,
    point: &CurvePoint,
) -> Result<[f64; 2]> {
    let loads = CurveLoads::new(vehicle, speed_m_s)?;
    let normal = loads.normal_factor(point) * loads.static_wheel_n();
    let transfer = loads.transfer_to_outer_n(point);
    Ok([1e-3 * (normal + transfer), 1e-3 * (normal - transfer)])
}

/// Prud'homme's limit on the lateral force of an axle, H = 0.85 (10 + P/3) kN with P the
/// static axle load in kN (well-consolidated track; docs/settlement.md §5.2), per wheelset.
fn prudhomme_limits_kn(vertical: &PassResult) -> Vec<f64> {
    vertical
        .summary
        .static_wheel_force_n
        .iter()
        .map(|wheel| 0.85 * (10.0 + 2.0 * wheel / 1e3 / 3.0))
        .collect()
}

fn list_kn(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| format!("{:.1}", v / 1e3))
        .collect::<Vec<_>>()
        .join(", ")
}

fn lateral_history_table(result: &LateralResult, loads: &WheelLoads) -> Table {
    let mut table = Table::new();
    let Some(h) = &result.histories else {
        return table;
    };
    table.push("t_s", Column::F64(h.t_s.clone()));
    table.push("x_m", Column::F64(h.x_m.clone()));
    for axle in 0..h.lateral_force_n.len() {
        let j = axle + 1;
        let vertical = h.x_m.iter().map(|&x| loads.at(axle, x) / 1e3).collect();
        table.push(format!("wheel{j}_kn"), Column::F64(vertical));
        table.push(
            format!("wheel{j}_lat_kn"),
            Column::F64(kn(&h.lateral_force_n[axle])),
        );
        table.push(
            format!("wheel{j}_left_lat_kn"),
            Column::F64(kn(&h.left_force_n[axle])),
        );
        table.push(
            format!("wheel{j}_right_lat_kn"),
            Column::F64(kn(&h.right_force_n[axle])),
        );
        let mm = h.offset_m[axle].iter().map(|m| m * 1e3).collect();
        table.push(format!("wheel{j}_lat_disp_mm"), Column::F64(mm));
        table.push(
            format!("wheel{j}_track_lat_kn"),
            Column::F64(kn(&h.track_force_n[axle])),
        );
    }
    table
}

/// The vertical sleeper table with the lateral columns for the sleepers both passes cover.
fn lateral_sleeper_table(vertical: &PassResult, lateral: &LateralResult) -> Table {
    let s = &lateral.sleepers;
    let count = s.x_m.len();
    let v = &vertical.sleepers;
    let vertical_peak = |i: usize| {
        let index = s.first_index + i as i64 - v.first_index;
        if (0..v.x_m.len() as i64).contains(&index) {
            v.max_over_axles(&v.peak_ballast_n, index as usize) / 1e3
        } else {
            f64::NAN
        }
    };
    let at_peak = |i: usize| {
        (0..s.axles)
            .max_by(|&a, &b| {
                let k = |axle: usize| s.peak_lateral_n[i * s.axles + axle].abs();
                k(a).total_cmp(&k(b))
            })
            .unwrap_or(0)
    };
    // A per-(sleeper, axle) value at the axle with the largest lateral peak, in kN.
    let at_peak_kn = |values: &[f64]| -> Vec<f64> {
        (0..count)
            .map(|i| values[i * s.axles + at_peak(i)] / 1e3)
            .collect()
    };
    sleeper_columns(s.first_index, &s.x_m)
        .with(
            "peak_ballast_kn",
            Column::F64((0..count).map(vertical_peak).collect()),
        )
        .with(
            "peak_lateral_kn",
            Column::F64(at_peak_kn(&s.peak_lateral_n)),
        )
        .with(
            "vertical_at_peak_lateral_kn",
            Column::F64(at_peak_kn(&s.vertical_at_peak_n)),
        )
        .with(
            "lateral_vertical_ratio",
            Column::F64((0..count).map(|i| s.ratio(i, at_peak(i))).collect()),
        )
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
    for spec in super::profiles::on_track(&args.defects, length)? {
        defects.extend(spec.realise(length, &mut rng));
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

/// The `sleeper` index and `x_m` columns every sleeper table starts with.
fn sleeper_columns(first_index: i64, x_m: &[f64]) -> Table {
    Table::new()
        .with(
            "sleeper",
            Column::I64((0..x_m.len() as i64).map(|i| first_index + i).collect()),
        )
        .with("x_m", Column::F64(x_m.to_vec()))
}

fn sleeper_table(result: &PassResult) -> Table {
    let s = &result.sleepers;
    let count = s.x_m.len();
    let over_axles = |values: &[f64]| {
        (0..count)
            .map(|i| s.max_over_axles(values, i) / 1e3)
            .collect()
    };
    sleeper_columns(s.first_index, &s.x_m)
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
    if args.lateral {
        return run_lateral_modes(args, &vehicle, &track);
    }
    let friction = args.friction;
    let modes = natural_modes(&vehicle.rail_model(), &track.lumped(), friction);
    // A mode printed as 0 Hz (or not a number) is no result: say so instead.
    if let Some(mode) = modes
        .iter()
        .find(|m| !(m.frequency_hz.is_finite() && m.frequency_hz >= 1e-3))
    {
        return Err(Error::Numerics(format!(
            "vehicle '{}' on track '{}': mode '{}' has frequency {:e} Hz; the vehicle's masses \
             and stiffnesses give no meaningful mode",
            vehicle.name,
            track.name(),
            mode.name,
            mode.frequency_hz
        )));
    }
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

fn run_lateral_modes(args: &ModesArgs, vehicle: &Vehicle, track: &Track) -> Result<String> {
    let speed_kmh = args.speed_kmh.ok_or_else(|| {
        Error::input("modes --lateral needs --speed-kmh (the creep forces depend on speed)")
    })?;
    let pass = LateralPass::new(vehicle, track, speed_kmh / 3.6, None, false)?;
    let modes = lateral_modes(&pass);
    let kinematic_hz = pass.speed_m_s() / pass.klingel_wavelength_m();
    if args.json {
        let list: Vec<_> = modes
            .iter()
            .map(|m| {
                json!({"name": m.name, "frequency_hz": m.frequency_hz,
                       "damping_ratio": m.damping_ratio,
                       "energy_share": {"wheelsets": m.energy_share[0],
                                        "body_lateral": m.energy_share[1],
                                        "body_yaw": m.energy_share[2],
                                        "track": m.energy_share[3]}})
            })
            .collect();
        return Ok(json!({
            "vehicle": vehicle.name,
            "track": track.name(),
            "speed_kmh": speed_kmh,
            "klingel_wavelength_m": pass.klingel_wavelength_m(),
            "kinematic_frequency_hz": kinematic_hz,
            "modes": list,
        })
        .to_string());
    }
    let mut text = format!(
        "{} on {} (lumped lateral track) at {speed_kmh} km/h\nKlingel wavelength {:.2} m, \
         kinematic frequency v/L {:.3} Hz\n",
        vehicle.name,
        track.name(),
        pass.klingel_wavelength_m(),
        kinematic_hz
    );
    for mode in &modes {
        text.push_str(&format!(
            "{:>10.3} Hz  damping {:>7.3}  {}  (energy: wheelsets {:.2}, body lateral {:.2}, \
             body yaw {:.2}, track {:.2})\n",
            mode.frequency_hz,
            mode.damping_ratio,
            mode.name,
            mode.energy_share[0],
            mode.energy_share[1],
            mode.energy_share[2],
            mode.energy_share[3]
        ));
    }
    Ok(text.trim_end().to_string())
}
