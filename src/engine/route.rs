//! The columns that tie per-section rows to the route as planners know it (issue 17):
//! `segment` (the segment's name, or its index, when the scenario has segments; a section
//! belongs to the segment holding its midpoint) and `start_km`/`end_km` (when the scenario has
//! `route.km_post_start`). Rows for the whole route (`section = -1` in the summary) carry an
//! empty segment and the route's ends. A scenario with neither gets no new columns, so its
//! tables keep their bytes.

use crate::error::Result;
use crate::output::{Column, Table};
use crate::scenario::segments::{km_post, label_at};
use crate::scenario::{KmDirection, Scenario, Segment};

/// What the route columns need: the segments, the km posts and the sections' spans (m).
#[derive(Debug, Clone, PartialEq)]
pub struct RouteColumns {
    segments: Option<Vec<Segment>>,
    km: Option<(f64, KmDirection)>,
    spans: Vec<(f64, f64)>,
}

impl RouteColumns {
    /// The route columns of `scenario`'s runs (sections as the deterioration loop cuts them).
    pub fn new(scenario: &Scenario) -> Result<RouteColumns> {
        let route = &scenario.route;
        let spans = scenario
            .section_ranges()?
            .into_iter()
            .map(|(a, b)| (a as f64 * route.dx_m, b as f64 * route.dx_m))
            .collect();
        Ok(RouteColumns {
            segments: (!route.segment.is_empty()).then(|| scenario.segments()),
            km: route
                .km_post_start
                .map(|start| (start, route.km_post_direction)),
            spans,
        })
    }

    /// The segments, when the scenario gives them.
    pub fn segments(&self) -> Option<&[Segment]> {
        self.segments.as_deref()
    }

    /// Appends `segment` and `start_km`/`end_km` (those the scenario asks for) for rows at
    /// `sections` (-1: the whole route).
    pub fn append(&self, table: &mut Table, sections: &[i64]) {
        let span = |k: i64| {
            usize::try_from(k)
                .ok()
                .and_then(|k| self.spans.get(k))
                .copied()
        };
        if let Some(segments) = &self.segments {
            let labels = sections
                .iter()
                .map(|&k| {
                    span(k).map_or_else(String::new, |(a, b)| {
                        label_at(segments, 0.5 * (a + b)).to_string()
                    })
                })
                .collect();
            table.push("segment", Column::Str(labels));
        }
        if let Some((start, direction)) = self.km {
            let route_end = self.spans.last().map_or(0.0, |s| s.1);
            let ends = |end: bool| {
                sections
                    .iter()
                    .map(|&k| {
                        let (a, b) = span(k).unwrap_or((0.0, route_end));
                        km_post(start, direction, if end { b } else { a })
                    })
                    .collect()
            };
            table.push("start_km", Column::F64(ends(false)));
            table.push("end_km", Column::F64(ends(true)));
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::engine::{Item, plan};
    use crate::output::Table;
    use crate::scenario::{EXAMPLES, Scenario};

    fn short(extra_route: &str, segments: &str) -> Scenario {
        let text = EXAMPLES[0]
            .1
            .replacen("realisations = 8", "realisations = 1", 1)
            .replacen("horizon_years = 10", "horizon_years = 4", 1)
            .replacen(
                "length_m = 1000",
                &format!("length_m = 400{extra_route}"),
                1,
            )
            .replacen("[settlement]", &format!("{segments}\n[settlement]"), 1);
        Scenario::from_toml(&text, "short.toml").unwrap()
    }

    fn cycles(scenario: Scenario) -> Table {
        let plan = plan(scenario, "short.toml").unwrap();
        let item = Item {
            policy: 0,
            realisation: 0,
        };
        plan.item_tables(item, &plan.run_item(item).unwrap()).cycles
    }

    #[test]
    fn two_segments_of_the_routes_values_give_its_rows_with_segment_and_km_columns() {
        let plain = cycles(short("", ""));
        let split = cycles(short(
            "\nkm_post_start = 10.0\nkm_post_direction = \"decreasing\"",
            "[[route.segment]]\nstart_m = 0\nend_m = 150\nname = \"bridge\"\n\
             [[route.segment]]\nstart_m = 150\nend_m = 400\ntrack = \"hunt-standard\"\n",
        ));
        assert!(plain.get("segment").is_none() && plain.get("start_km").is_none());
        for (name, column) in plain.names().iter().zip(plain.columns()) {
            assert_eq!(split.get(name), Some(column), "{name}");
        }
        let n = plain.rows();
        assert_eq!(split.names().len(), plain.names().len() + 3);
        let segment = split.strs("segment").unwrap();
        let section = split.i64s("section").unwrap();
        let (start_km, end_km) = (
            split.f64s("start_km").unwrap(),
            split.f64s("end_km").unwrap(),
        );
        for row in 0..n {
            // 200 m sections: section 0 (midpoint 100 m) on the bridge, section 1 on segment 1.
            let expected = if section[row] == 0 { "bridge" } else { "1" };
            assert_eq!(segment[row], expected);
            let start_m = 200.0 * section[row] as f64;
            assert!((start_km[row] - (10.0 - 1e-3 * start_m)).abs() < 1e-12);
            assert!((end_km[row] - (10.0 - 1e-3 * (start_m + 200.0))).abs() < 1e-12);
        }
    }

    #[test]
    fn a_segment_on_another_track_changes_its_forces_and_one_of_another_rail_is_refused() {
        let segments = |track: &str| {
            format!(
                "[[route.segment]]\nstart_m = 0\nend_m = 200\n\
                 [[route.segment]]\nstart_m = 200\nend_m = 400\nname = \"soft\"\ntrack = \"{track}\"\n"
            )
        };
        let Err(error) = plan(short("", &segments("xiao-ballasted")), "short.toml") else {
            panic!("a change of rail is refused")
        };
        let error = error.to_string();
        assert!(
            error.contains("short.toml: route.segments:")
                && error.contains("'soft' (track 'xiao-ballasted')")
                && error.contains("the rail differs"),
            "{error}"
        );
        let plain = cycles(short("", ""));
        let soft = cycles(short("", &segments("hunt-soft-pads")));
        let (section, force) = (
            plain.i64s("section").unwrap(),
            plain.f64s("peak_ballast_force_kn").unwrap(),
        );
        let soft_force = soft.f64s("peak_ballast_force_kn").unwrap();
        let cycle = plain.i64s("cycle").unwrap();
        // Cycle 0 (the initial geometry): the sections on soft pads carry less than on the
        // standard pads (the load spreads over more sleepers); the first section's sleepers lie
        // before the soft segment, and away from its start (the vehicle has not reached it).
        for row in (0..plain.rows()).filter(|&r| cycle[r] == 0) {
            if section[row] == 1 {
                assert!(soft_force[row] < 0.97 * force[row], "row {row}");
            }
        }
    }
}
