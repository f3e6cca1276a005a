//! Route segments as planners describe them (issue 17): stretches of the route from an asset
//! table (`[route] segments = "FILE"`, CSV or Parquet, relative to the scenario file) or inline
//! `[[route.segment]]` tables, each with its own formation (`settlement_scale`,
//! `variability_cov`), line speed (`speed_limit_kmh`) and track; and the kilometre posts the
//! outputs carry beside metres.
//!
//! This module owns the schema, the reading of a segment table (through the one table reader,
//! `output::read_table_with_text`) and the checks: contiguous rows covering the route, values in
//! their `KeyRange`, messages naming the file, the row and the column.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{COV_RANGE, KeyRange, Route, SETTLEMENT_SCALE_RANGE, check_range, context_error};
use crate::error::{Error, Result};
use crate::output::{Column, Table};
use crate::track::curves::Curve;

/// One segment as written (inline table or a row of the asset table); absent values are the
/// route's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Start along the route (m).
    pub start_m: f64,
    /// End along the route (m).
    pub end_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Name for outputs; default its index.
    pub name: Option<String>,
    /// Built-in track name or track file (default the route's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<String>,
    /// The formation's multiplier on the law's settlement (default the route's
    /// `ballast.settlement_scale`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settlement_scale: Option<f64>,
    /// Coefficient of variation of the per-sleeper settlement factor (default the route's
    /// `ballast.variability_cov`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variability_cov: Option<f64>,
    /// Each vehicle runs at the lower of its traffic speed and this limit (km/h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_limit_kmh: Option<f64>,
    /// Section length (m); default the route's `section_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub section_m: Option<f64>,
    /// Radius of the segment's curve (m, signed: positive curving left in the direction of
    /// running, magnitude >= 150); absent = straight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve_radius_m: Option<f64>,
    /// Cant of the curve, the outer rail's elevation (mm, 0-200; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cant_mm: Option<f64>,
    /// Clothoid length at each end of the curve, inside the segment (m; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transition_m: Option<f64>,
}

/// The columns (keys) of a segment, in table order.
pub const SEGMENT_COLUMNS: [&str; 11] = [
    "start_m",
    "end_m",
    "name",
    "track",
    "settlement_scale",
    "variability_cov",
    "speed_limit_kmh",
    "section_m",
    "curve_radius_m",
    "cant_mm",
    "transition_m",
];

/// `speed_limit_kmh`: the traffic's own speed range, 1 to 540 km/h.
pub const SPEED_LIMIT_RANGE: KeyRange = KeyRange {
    key: "speed_limit_kmh",
    min: 1.0,
    max: 540.0,
    unit: " km/h",
};

/// Segment ends this close (m) are the same point: a table written in km with three decimals
/// still joins.
const JOIN_TOLERANCE_M: f64 = 1e-6;

/// A segment with the route's values filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// The segment's name, or its index (from 0) when unnamed: the `segment` output column.
    pub label: String,
    /// Start along the route (m).
    pub start_m: f64,
    /// End along the route (m).
    pub end_m: f64,
    /// Built-in track name or track file.
    pub track: String,
    /// Multiplier on the law's settlement.
    pub settlement_scale: f64,
    /// Coefficient of variation of the per-sleeper settlement factor.
    pub variability_cov: f64,
    /// Speed limit (km/h); none = the traffic's speeds.
    pub speed_limit_kmh: Option<f64>,
    /// Section length (m).
    pub section_m: f64,
    /// The segment's curve (none: straight).
    pub curve: Option<Curve>,
}

/// The direction of the kilometre posts along the route's metres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KmDirection {
    /// Posts increase with the route's metres.
    #[default]
    Increasing,
    /// Posts decrease with the route's metres (the route runs against the mileage).
    Decreasing,
}

/// Where segments were written, for messages: the scenario's inline tables or an asset table.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// `[[route.segment]]` of the scenario file.
    Inline(&'a str),
    /// A segment table file (rows counted from 1 after the header).
    Table(&'a str),
}

impl Source<'_> {
    /// The file and the place of `column` in row `row` (from 0).
    fn at(self, row: usize, column: &str) -> (String, String) {
        match self {
            Source::Inline(file) => (file.to_string(), format!("route.segment[{row}].{column}")),
            Source::Table(file) => (
                file.to_string(),
                format!("row {}, column {column}", row + 1),
            ),
        }
    }

    fn error(self, row: usize, column: &str, message: impl std::fmt::Display) -> Error {
        let (file, path) = self.at(row, column);
        context_error(&file, &path, message)
    }
}

/// Reads a segment table (CSV or Parquet): columns `start_m`, `end_m` and any of
/// [`SEGMENT_COLUMNS`]; an empty cell is the route's value.
pub fn read_segments(path: &Path) -> Result<Vec<SegmentSpec>> {
    let table = crate::output::read_table_with_text(path, &["name", "track"])?;
    segments_from_table(&table, &path.display().to_string())
}

/// The segments of a table read from `source` (a file name for messages).
pub fn segments_from_table(table: &Table, source: &str) -> Result<Vec<SegmentSpec>> {
    let at = Source::Table(source);
    if let Some(unknown) = table
        .names()
        .iter()
        .find(|n| !SEGMENT_COLUMNS.contains(&n.as_str()))
    {
        return Err(Error::input(format!(
            "{source}: unknown column '{unknown}'; segment columns: {}",
            SEGMENT_COLUMNS.join(", ")
        )));
    }
    let number = |column: &str, row: usize| -> Result<Option<f64>> {
        let value = match table.get(column) {
            None => None,
            Some(Column::F64(v)) => Some(v[row]),
            Some(Column::I64(v)) => Some(v[row] as f64),
            Some(_) => return Err(at.error(row, column, "must be a number")),
        };
        Ok(value.filter(|v| !v.is_nan()))
    };
    let text = |column: &str, row: usize| -> Result<Option<String>> {
        match table.get(column) {
            None => Ok(None),
            Some(Column::Str(v)) => Ok(Some(v[row].clone()).filter(|t| !t.is_empty())),
            Some(_) => Err(at.error(row, column, "must be text")),
        }
    };
    let required = |column: &str, row: usize| -> Result<f64> {
        number(column, row)?.ok_or_else(|| {
            at.error(
                row,
                column,
                "is missing; every segment needs start_m and end_m",
            )
        })
    };
    (0..table.rows())
        .map(|row| {
            Ok(SegmentSpec {
                start_m: required("start_m", row)?,
                end_m: required("end_m", row)?,
                name: text("name", row)?,
                track: text("track", row)?,
                settlement_scale: number("settlement_scale", row)?,
                variability_cov: number("variability_cov", row)?,
                speed_limit_kmh: number("speed_limit_kmh", row)?,
                section_m: number("section_m", row)?,
                curve_radius_m: number("curve_radius_m", row)?,
                cant_mm: number("cant_mm", row)?,
                transition_m: number("transition_m", row)?,
            })
        })
        .collect()
}

/// Checks segments against the route: at least one; each longer than zero; contiguous rows
/// from 0 to `route.length_m` (a gap or an overlap names both rows); values in their range
/// (`section_m` from `shortest_section_m`, the route's own lower bound, to the route's length).
pub fn validate(
    specs: &[SegmentSpec],
    route: &Route,
    source: Source,
    shortest_section_m: f64,
) -> Result<()> {
    if specs.is_empty() {
        let (file, _) = source.at(0, "");
        return Err(Error::input(format!(
            "{file}: the segment table has no rows; give at least one segment from 0 to \
             route.length_m"
        )));
    }
    for (row, spec) in specs.iter().enumerate() {
        for (column, value) in [("start_m", spec.start_m), ("end_m", spec.end_m)] {
            let (file, path) = source.at(row, column);
            check_range(&file, &path, value, 0.0, route.length_m, false)?;
        }
        if spec.end_m <= spec.start_m {
            return Err(source.error(
                row,
                "end_m",
                format!(
                    "{} m must be beyond start_m = {} m",
                    spec.end_m, spec.start_m
                ),
            ));
        }
        let previous_end = if row == 0 { 0.0 } else { specs[row - 1].end_m };
        let step = spec.start_m - previous_end;
        if step.abs() > JOIN_TOLERANCE_M {
            let what = match (row, step > 0.0) {
                (0, _) => format!(
                    "the first segment starts at {} m; segments must cover the route from 0 m",
                    spec.start_m
                ),
                (_, true) => format!(
                    "{} m leaves a gap after row {} (which ends at {previous_end} m)",
                    spec.start_m,
                    display_row(source, row - 1)
                ),
                (_, false) => format!(
                    "{} m overlaps row {} (which ends at {previous_end} m)",
                    spec.start_m,
                    display_row(source, row - 1)
                ),
            };
            return Err(source.error(row, "start_m", what));
        }
        let ranges = [
            (SETTLEMENT_SCALE_RANGE, spec.settlement_scale),
            (COV_RANGE, spec.variability_cov),
            (SPEED_LIMIT_RANGE, spec.speed_limit_kmh),
        ];
        for (range, value) in ranges {
            if let Some(value) = value {
                let (file, path) = source.at(row, range.key);
                check_range(&file, &path, value, range.min, range.max, false)?;
            }
        }
        if let Some(section_m) = spec.section_m {
            let (file, path) = source.at(row, "section_m");
            check_range(
                &file,
                &path,
                section_m,
                shortest_section_m,
                route.length_m,
                false,
            )?;
        }
        if spec.name.as_deref().is_some_and(|n| n.trim().is_empty()) {
            return Err(source.error(row, "name", "must not be blank"));
        }
        if let Some(track) = &spec.track {
            check_track(track, source, row)?;
        }
        check_curve(spec, source, row)?;
    }
    let last = specs.len() - 1;
    let end = specs[last].end_m;
    if (end - route.length_m).abs() > JOIN_TOLERANCE_M {
        return Err(source.error(
            last,
            "end_m",
            format!(
                "the last segment ends at {end} m; segments must cover the route to \
                 route.length_m = {} m",
                route.length_m
            ),
        ));
    }
    Ok(())
}

/// A segment's track: one that cannot be loaded names the row and the column. Whether the
/// tracks of the segments can share a pass (one rail) is the solver's check
/// (`solver::TrackLayout`), run when the scenario is planned.
fn check_track(track: &str, source: Source, row: usize) -> Result<()> {
    crate::track::Track::load(track).map_err(|e| source.error(row, "track", e))?;
    Ok(())
}

/// A segment's curve: radius, cant and transitions in range (the message names the row and
/// the key); cant or transitions without a radius are refused (a straight has neither).
fn check_curve(spec: &SegmentSpec, source: Source, row: usize) -> Result<()> {
    let Some(curve) = curve_of(spec) else {
        for (key, value) in [
            ("cant_mm", spec.cant_mm),
            ("transition_m", spec.transition_m),
        ] {
            if value.is_some_and(|v| v != 0.0) {
                return Err(source.error(
                    row,
                    key,
                    "is given without curve_radius_m; a straight segment has no cant or \
                     transition",
                ));
            }
        }
        return Ok(());
    };
    let keys = ["curve_radius_m", "cant_mm", "transition_m"];
    curve
        .check(spec.end_m - spec.start_m)
        .map_err(|(k, why)| source.error(row, keys[k], why))
}

/// The curve a segment gives (none: straight).
fn curve_of(spec: &SegmentSpec) -> Option<Curve> {
    let radius = spec.curve_radius_m?;
    Some(Curve::new(
        radius,
        1e-3 * spec.cant_mm.unwrap_or(0.0),
        spec.transition_m.unwrap_or(0.0),
    ))
}

/// A row as its source counts them (inline tables from 0, table rows from 1).
fn display_row(source: Source, row: usize) -> usize {
    match source {
        Source::Inline(_) => row,
        Source::Table(_) => row + 1,
    }
}

/// The route's segments with its values filled in; one segment equal to the route when none
/// are given.
pub fn resolve(route: &Route) -> Vec<Segment> {
    let ballast = &route.ballast;
    if route.segment.is_empty() {
        return vec![Segment {
            label: "0".to_string(),
            start_m: 0.0,
            end_m: route.length_m,
            track: route.track.clone(),
            settlement_scale: ballast.settlement_scale,
            variability_cov: ballast.variability_cov,
            speed_limit_kmh: None,
            section_m: route.section_m,
            curve: None,
        }];
    }
    route
        .segment
        .iter()
        .enumerate()
        .map(|(i, spec)| Segment {
            label: spec.name.clone().unwrap_or_else(|| i.to_string()),
            start_m: spec.start_m,
            end_m: spec.end_m,
            track: spec.track.clone().unwrap_or_else(|| route.track.clone()),
            settlement_scale: spec.settlement_scale.unwrap_or(ballast.settlement_scale),
            variability_cov: spec.variability_cov.unwrap_or(ballast.variability_cov),
            speed_limit_kmh: spec.speed_limit_kmh,
            section_m: spec.section_m.unwrap_or(route.section_m),
            curve: curve_of(spec),
        })
        .collect()
}

/// The route's sections as (start m, section length m) per segment when a segment has a
/// section length of its own (then every segment's sections start at its start, so section
/// boundaries follow segment boundaries); empty when every segment takes `route.section_m`
/// (sections from the route's start over segment boundaries, as before the key was taken).
pub fn section_pieces(route: &Route) -> Vec<(f64, f64)> {
    let segments = resolve(route);
    if segments.iter().all(|s| s.section_m == route.section_m) {
        return Vec::new();
    }
    segments.iter().map(|s| (s.start_m, s.section_m)).collect()
}

/// The route's index in metres `x_m` as a kilometre post.
pub fn km_post(start_km: f64, direction: KmDirection, x_m: f64) -> f64 {
    match direction {
        KmDirection::Increasing => start_km + 1e-3 * x_m,
        KmDirection::Decreasing => start_km - 1e-3 * x_m,
    }
}

/// The label of the segment holding `x_m` (the last one past the route's end).
pub fn label_at(segments: &[Segment], x_m: f64) -> &str {
    let k = segments
        .partition_point(|s| s.end_m <= x_m)
        .min(segments.len().saturating_sub(1));
    segments.get(k).map_or("", |s| s.label.as_str())
}

/// Fills the file-based segments inline: after this the scenario carries its segments (its
/// hash and the run's manifest hold them), and reruns need no file. The file is relative to
/// the scenario file; `embedded` holds the shipped examples' tables (name, CSV text), used
/// instead of the disk for an embedded example.
pub fn inline_file(
    route: &mut Route,
    scenario_file: &str,
    embedded: Option<&[(&str, &str)]>,
) -> Result<()> {
    let Some(name) = route.segments.take() else {
        return Ok(());
    };
    if !route.segment.is_empty() {
        return Err(context_error(
            scenario_file,
            "route.segments",
            "give either a segment file or [[route.segment]] tables, not both",
        ));
    }
    let path = Path::new(scenario_file)
        .parent()
        .unwrap_or(Path::new(""))
        .join(&name);
    let label = path.display().to_string();
    let specs = match embedded.and_then(|tables| tables.iter().find(|(n, _)| *n == name)) {
        Some((_, text)) => {
            let table = crate::output::csv_table(text, &label, &["name", "track"])?;
            segments_from_table(&table, &label)
        }
        None => read_segments(&path),
    }
    .map_err(|e| context_error(scenario_file, "route.segments", e))?;
    // Maintained sections' longer lower bound is checked with the rest of the scenario.
    validate(&specs, route, Source::Table(&label), 2.0 * route.dx_m)
        .map_err(|e| context_error(scenario_file, "route.segments", e))?;
    route.segment = specs;
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::scenario::{EXAMPLES, Scenario};

    fn inline(rows: &[&str]) -> String {
        // [[route.segment]] tables go after the route's own tables: appended at the end of the
        // [route] block, before [settlement].
        let tables: String = rows
            .iter()
            .map(|r| format!("[[route.segment]]\n{r}\n"))
            .collect();
        EXAMPLES[0]
            .1
            .replacen("[settlement]", &format!("{tables}\n[settlement]"), 1)
    }

    fn refused(text: &str, file: &str) -> String {
        Scenario::from_toml(text, file).unwrap_err().to_string()
    }

    #[test]
    fn no_segments_keep_the_text_and_the_hash_and_resolve_to_the_route() {
        let (old, _) = Scenario::example("default").unwrap();
        let toml = old.to_toml();
        assert!(
            !toml.contains("segment") && !toml.contains("km_post"),
            "{toml}"
        );
        let segments = old.segments();
        assert_eq!(segments.len(), 1);
        assert_eq!((segments[0].start_m, segments[0].end_m), (0.0, 1000.0));
        assert_eq!(segments[0].settlement_scale, 1.0);
        assert_eq!(segments[0].variability_cov, 0.02);
    }

    #[test]
    fn a_segment_section_m_cuts_sections_from_each_segment_start() {
        // The default route (1000 m, 200 m sections) as 0-300 m in 100 m sections and the rest
        // in the route's 200 m: 100, 200, 300 | 500, 700, 900, 1000.
        let (scenario, _) = Scenario::example("default").unwrap();
        assert!(scenario.section_pieces().is_empty());
        let text = inline(&[
            "start_m = 0\nend_m = 300\nsection_m = 100",
            "start_m = 300\nend_m = 1000",
        ]);
        let scenario = Scenario::from_toml(&text, "s.toml").unwrap();
        assert_eq!(
            scenario.section_pieces(),
            vec![(0.0, 100.0), (300.0, 200.0)]
        );
        let ends: Vec<f64> = scenario
            .section_ranges()
            .unwrap()
            .iter()
            .map(|&(_, b)| (b as f64 * 0.1).round())
            .collect();
        assert_eq!(ends, vec![100.0, 200.0, 300.0, 500.0, 700.0, 900.0, 1000.0]);
        // The route's own length given in a cell keeps the route's grid.
        let same = Scenario::from_toml(
            &inline(&["start_m = 0\nend_m = 1000\nsection_m = 200"]),
            "s.toml",
        )
        .unwrap();
        assert!(same.section_pieces().is_empty());
    }

    #[test]
    fn inline_segments_fill_in_the_routes_values() {
        let text = inline(&[
            "start_m = 0\nend_m = 400\nname = \"plain\"",
            "start_m = 400\nend_m = 1000\nsettlement_scale = 3\nspeed_limit_kmh = 60",
        ]);
        let scenario = Scenario::from_toml(&text, "s.toml").unwrap();
        let segments = scenario.segments();
        assert_eq!(segments[0].label, "plain");
        assert_eq!(segments[1].label, "1");
        assert_eq!(segments[0].settlement_scale, 1.0);
        assert_eq!(segments[1].settlement_scale, 3.0);
        assert_eq!(segments[1].variability_cov, 0.02);
        assert_eq!(segments[1].speed_limit_kmh, Some(60.0));
        assert_eq!(segments[1].track, "hunt-standard");
        // The effective scenario carries them and reads back the same.
        let again = Scenario::from_toml(&scenario.to_toml(), "again.toml").unwrap();
        assert_eq!(again, scenario);
        assert_eq!(again.hash(), scenario.hash());
    }

    #[test]
    fn bad_inline_segments_name_the_row_and_the_key() {
        let cases = [
            (
                inline(&["start_m = 0\nend_m = 400", "start_m = 450\nend_m = 1000"]),
                "s.toml: route.segment[1].start_m: 450 m leaves a gap after row 0",
            ),
            (
                inline(&["start_m = 0\nend_m = 400", "start_m = 350\nend_m = 1000"]),
                "s.toml: route.segment[1].start_m: 350 m overlaps row 0",
            ),
            (
                inline(&["start_m = 10\nend_m = 1000"]),
                "route.segment[0].start_m: the first segment starts at 10 m",
            ),
            (
                inline(&["start_m = 0\nend_m = 900"]),
                "route.segment[0].end_m: the last segment ends at 900 m",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\ntrack = \"no-such-track\""]),
                "route.segment[0].track: unknown track 'no-such-track'",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\nsettlement_scale = 0"]),
                "route.segment[0].settlement_scale: 0 is out of range; allowed [0.01, 100]",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\nvariability_cov = 3"]),
                "route.segment[0].variability_cov: 3 is out of range; allowed [0, 2]",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\nspeed_limit_kmh = 0.5"]),
                "route.segment[0].speed_limit_kmh: 0.5 is out of range; allowed [1, 540]",
            ),
            (
                // The default example maintains its sections: at least 16 m.
                inline(&["start_m = 0\nend_m = 1000\nsection_m = 5"]),
                "route.segment[0].section_m: 5 is out of range",
            ),
            (inline(&["start_m = 0\nend_m = 1000\ncolour = 1"]), "colour"),
            (
                inline(&["start_m = 0\nend_m = 1000\ncurve_radius_m = -120"]),
                "route.segment[0].curve_radius_m: -120 m is out of range; allowed |R| >= 150 m",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\ncurve_radius_m = 400\ncant_mm = 210"]),
                "route.segment[0].cant_mm: 210 mm is out of range; allowed [0, 200] mm",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\ncurve_radius_m = 400\ntransition_m = 600"]),
                "route.segment[0].transition_m: transitions of 600 m and 600 m must be >= 0 and \
                 fit in the curve's 1000 m",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\ncant_mm = 50"]),
                "route.segment[0].cant_mm: is given without curve_radius_m",
            ),
            (
                inline(&["start_m = 0\nend_m = 1000\ncurve_radius_m = 400"]),
                "route.segment[0].curve_radius_m: curves act through the lateral channel",
            ),
        ];
        for (text, needle) in cases {
            let message = refused(&text, "s.toml");
            assert!(message.contains(needle), "{needle}: {message}");
        }
    }

    #[test]
    fn a_segment_file_is_read_relative_to_the_scenario_and_inlined() {
        let dir = tempfile::tempdir().unwrap();
        let csv = "# asset register\nstart_m,end_m,name,settlement_scale,speed_limit_kmh\n\
                   0,400,plain,,\n400,1000,soft,2.5,80\n";
        std::fs::write(dir.path().join("segs.csv"), csv).unwrap();
        let scenario_path = dir.path().join("s.toml");
        let file = scenario_path.display().to_string();
        let text = EXAMPLES[0].1.replacen(
            "track = \"hunt-standard\"",
            "track = \"hunt-standard\"\nsegments = \"segs.csv\"\nkm_post_start = 12.5",
            1,
        );
        let from_file = Scenario::from_toml(&text, &file).unwrap();
        assert!(from_file.route.segments.is_none());
        let inline_text = inline(&[
            "start_m = 0\nend_m = 400\nname = \"plain\"",
            "start_m = 400\nend_m = 1000\nname = \"soft\"\nsettlement_scale = 2.5\n\
             speed_limit_kmh = 80",
        ])
        .replacen(
            "track = \"hunt-standard\"",
            "track = \"hunt-standard\"\nkm_post_start = 12.5",
            1,
        );
        let from_inline = Scenario::from_toml(&inline_text, "s.toml").unwrap();
        assert_eq!(from_file.route, from_inline.route);
        // Bad rows name the table file, the row (from 1 after the header) and the column.
        let table = dir.path().join("segs.csv").display().to_string();
        let cases = [
            (
                "start_m,end_m,settlement_scale\n0,400,1\n400,1000,500\n",
                format!("{table}: row 2, column settlement_scale: 500 is out of range"),
            ),
            (
                "start_m,end_m\n0,400\n500,1000\n",
                format!("{table}: row 2, column start_m: 500 m leaves a gap after row 1"),
            ),
            (
                "start_m,end_m,track\n0,1000,nowhere\n",
                format!("{table}: row 1, column track: unknown track 'nowhere'"),
            ),
            (
                "start_m,end_m,colour\n0,1000,1\n",
                format!("{table}: unknown column 'colour'"),
            ),
            (
                "start_m,end_m\n0,abc\n",
                format!("{table}: line 2, column end_m: 'abc' is not a number"),
            ),
            (
                "start_m,end_m\n0,\n",
                format!("{table}: row 1, column end_m: is missing"),
            ),
        ];
        for (csv, needle) in cases {
            std::fs::write(dir.path().join("segs.csv"), csv).unwrap();
            let message = refused(&text, &file);
            assert!(message.contains(&needle), "{needle}: {message}");
            assert!(message.contains("route.segments"), "{message}");
        }
        std::fs::remove_file(dir.path().join("segs.csv")).unwrap();
        assert!(refused(&text, &file).contains("segs.csv"));
        let both = inline(&["start_m = 0\nend_m = 1000"]).replacen(
            "track = \"hunt-standard\"",
            "track = \"hunt-standard\"\nsegments = \"segs.csv\"",
            1,
        );
        assert!(refused(&both, "s.toml").contains("not both"));
    }
}
