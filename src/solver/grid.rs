//! The ground sleepers along a pass: one sorted set of positions, indexed by integers, built from
//! the sleeper grids of a [`super::TrackLayout`]'s pieces (a bridge deck with closer sleepers,
//! say; issue 17).
//!
//! Each piece's sleepers are its own track's grid, x = offset + j spacing, inside the piece
//! ([start, next start)); the first piece's grid extends backwards and the last's forwards
//! without end. A [`SleeperGrid`] is a list of runs, each one such grid over consecutive ground
//! indices. Run 0 keeps the first track's own indices (x_i = offset + i spacing, the bits of a
//! uniform track); the next run continues the count. Consecutive pieces on the same grid are one
//! run, so a route whose tracks share one spacing and offset is the uniform grid bit for bit.
//!
//! At a join the two grids meet wherever their offsets put them: the gap between the last
//! sleeper of one piece and the first of the next lies between 0 and the sum of their spacings.
//! A first sleeper closer than half the smaller spacing to the one before it is left out (two
//! sleepers that close would be one wide sleeper, not two), so every gap is at least half the
//! smaller spacing of its two sides.

use crate::rounding::{ceil_i64, floor_i64};
use crate::track::Track;

/// One uniform run of sleepers: ground index i (from `from` on) at
/// `offset_m + (i + shift) spacing_m`.
#[derive(Debug, Clone, PartialEq)]
struct Run {
    /// First ground index of the run (`i64::MIN` for run 0, which has no start).
    from: i64,
    /// Position of its first sleeper (m; -inf for run 0).
    start_m: f64,
    offset_m: f64,
    spacing_m: f64,
    /// Grid index of the track minus ground index.
    shift: i64,
}

impl Run {
    #[inline]
    fn x_m(&self, index: i64) -> f64 {
        self.offset_m + (index + self.shift) as f64 * self.spacing_m
    }
}

/// The ground sleepers of a pass (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct SleeperGrid {
    runs: Vec<Run>,
}

impl SleeperGrid {
    /// The grid of one track everywhere: sleeper i at offset + i spacing.
    pub fn uniform(track: &Track) -> SleeperGrid {
        SleeperGrid {
            runs: vec![Run {
                from: i64::MIN,
                start_m: f64::NEG_INFINITY,
                offset_m: track.sleeper_offset_m(),
                spacing_m: track.spacing_m(),
                shift: 0,
            }],
        }
    }

    /// The grid of pieces `(start_m, track)` in increasing order of start (the first piece's
    /// start is not used: it extends backwards). A piece holding no sleeper of its own adds
    /// none.
    pub fn from_pieces(pieces: &[(f64, &Track)]) -> SleeperGrid {
        let mut grid = SleeperGrid::uniform(pieces[0].1);
        for &(start_m, track) in &pieces[1..] {
            let (offset, spacing) = (track.sleeper_offset_m(), track.spacing_m());
            let last = grid.runs.last().expect("run 0");
            if last.offset_m == offset && last.spacing_m == spacing {
                continue;
            }
            // The sleeper before the piece: the previous run's last below its start.
            let before_index = grid.floor_index(start_m - 1e-9 * spacing.max(last.spacing_m));
            let before_x = grid.x_m(before_index);
            let min_gap = 0.5 * spacing.min(grid.run_of(before_index).spacing_m);
            let mut j = ((start_m - offset) / spacing).ceil() as i64;
            while offset + j as f64 * spacing - before_x < min_gap {
                j += 1;
            }
            let from = before_index + 1;
            let run = Run {
                from,
                start_m: offset + j as f64 * spacing,
                offset_m: offset,
                spacing_m: spacing,
                shift: j - from,
            };
            // The next piece starts before this one's first sleeper: this piece adds none,
            // so its run is dropped and the one after it joins the previous run.
            grid.runs.retain(|r| r.from < from);
            let last = grid.runs.last().expect("run 0");
            if !(last.offset_m == offset && last.spacing_m == spacing) {
                grid.runs.push(run);
            }
        }
        grid
    }

    /// True with one spacing and offset everywhere.
    pub fn is_uniform(&self) -> bool {
        self.runs.len() == 1
    }

    /// Run holding ground index `index`.
    #[inline]
    fn run_of(&self, index: i64) -> &Run {
        let r = self.runs.partition_point(|r| r.from <= index);
        &self.runs[r.saturating_sub(1)]
    }

    /// Run whose stretch (from its first sleeper to the next run's) holds `x_m`.
    #[inline]
    fn run_at(&self, x_m: f64) -> usize {
        self.runs
            .partition_point(|r| r.start_m <= x_m)
            .saturating_sub(1)
    }

    /// Position of ground sleeper `index` (m).
    #[inline]
    pub fn x_m(&self, index: i64) -> f64 {
        if let [run] = &self.runs[..] {
            return run.x_m(index);
        }
        self.run_of(index).x_m(index)
    }

    /// The spacing of the run holding sleeper `index` (m).
    #[inline]
    pub fn spacing_m(&self, index: i64) -> f64 {
        self.run_of(index).spacing_m
    }

    /// Distance from sleeper `index - 1` to sleeper `index` (m): the run's spacing exactly
    /// inside a run, the difference of positions across a join.
    #[inline]
    pub fn gap_m(&self, index: i64) -> f64 {
        let run = self.run_of(index);
        if index > run.from {
            run.spacing_m
        } else {
            self.x_m(index) - self.x_m(index - 1)
        }
    }

    /// The smallest spacing of its runs (m).
    pub fn min_spacing_m(&self) -> f64 {
        self.runs
            .iter()
            .map(|r| r.spacing_m)
            .fold(f64::INFINITY, f64::min)
    }

    /// The smallest distance between neighbouring sleepers (m), joins included.
    pub fn min_gap_m(&self) -> f64 {
        let spacings = self.runs.iter().map(|r| r.spacing_m);
        let joins = self.runs[1..].iter().map(|r| self.gap_m(r.from));
        spacings.chain(joins).fold(f64::INFINITY, f64::min)
    }

    /// The largest index with x_i <= `x_m` (uniform: floor((x - offset)/spacing)).
    #[inline]
    pub fn floor_index(&self, x_m: f64) -> i64 {
        if let [run] = &self.runs[..] {
            // One run, from i64::MIN: the general path's value without its search and clamp
            // (small enough to inline into the solvers' steps).
            return floor_i64((x_m - run.offset_m) / run.spacing_m) - run.shift;
        }
        self.floor_index_of_runs(x_m)
    }

    /// [`SleeperGrid::floor_index`] on several runs.
    #[inline(never)]
    fn floor_index_of_runs(&self, x_m: f64) -> i64 {
        let r = self.run_at(x_m);
        let run = &self.runs[r];
        let index = floor_i64((x_m - run.offset_m) / run.spacing_m) - run.shift;
        match self.runs.get(r + 1) {
            Some(next) => index.clamp(run.from, next.from - 1),
            None => index.max(run.from),
        }
    }

    /// The smallest index with x_i >= `x_m` (uniform: ceil((x - offset)/spacing)).
    #[inline]
    pub fn ceil_index(&self, x_m: f64) -> i64 {
        if let [run] = &self.runs[..] {
            // As in `floor_index`.
            return ceil_i64((x_m - run.offset_m) / run.spacing_m) - run.shift;
        }
        self.ceil_index_of_runs(x_m)
    }

    /// [`SleeperGrid::ceil_index`] on several runs.
    #[inline(never)]
    fn ceil_index_of_runs(&self, x_m: f64) -> i64 {
        let r = self.run_at(x_m);
        let run = &self.runs[r];
        let index = ceil_i64((x_m - run.offset_m) / run.spacing_m) - run.shift;
        match self.runs.get(r + 1) {
            Some(next) => index.clamp(run.from, next.from),
            None => index.max(run.from),
        }
    }

    /// The sleeper nearest `x_m`.
    #[inline]
    pub fn nearest_index(&self, x_m: f64) -> i64 {
        let below = self.floor_index(x_m);
        if self.x_m(below + 1) - x_m < x_m - self.x_m(below) {
            below + 1
        } else {
            below
        }
    }

    /// True when sleepers `from..=to` lie in one run of spacing `spacing_m`.
    #[inline]
    pub fn one_run_of(&self, from: i64, to: i64, spacing_m: f64) -> bool {
        let r = self
            .runs
            .partition_point(|r| r.from <= from)
            .saturating_sub(1);
        let run = &self.runs[r];
        run.spacing_m == spacing_m && self.runs.get(r + 1).is_none_or(|next| to < next.from)
    }

    /// The most sleepers inside any open stretch of `length_m` (an upper bound: the stretch
    /// over the closest spacing, plus one).
    pub fn most_within(&self, length_m: f64) -> usize {
        (length_m / self.min_gap_m()).ceil() as usize + 1
    }
}

/// Hunt's standard track with its sleepers (and the same rail seats) at `spacing_m` from
/// `offset_m`: a second grid for the tests of the solvers on grids of several spacings.
#[cfg(test)]
pub(crate) fn spaced(spacing_m: f64, offset_m: f64) -> Track {
    let standard = Track::load("hunt-standard").unwrap();
    let mut data = standard.data.clone();
    data.sleepers.spacing_m = spacing_m;
    data.sleepers.offset_m = offset_m;
    let mut track = Track::from_data(data, "test track").unwrap();
    track.seat = standard.seat;
    track
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_grid_is_the_uniform_grid_and_a_change_of_spacing_starts_a_run() {
        let plain = Track::load("hunt-standard").unwrap();
        let softer = Track::load("hunt-soft-pads").unwrap();
        let same = SleeperGrid::from_pieces(&[(0.0, &plain), (40.0, &softer), (60.0, &plain)]);
        assert_eq!(same, SleeperGrid::uniform(&plain));
        let (s0, o0) = (plain.spacing_m(), plain.sleeper_offset_m());
        for i in [-1000, -1, 0, 1, 57, 10_000] {
            assert_eq!(same.x_m(i), o0 + i as f64 * s0);
            assert_eq!(same.floor_index(same.x_m(i) + 0.3 * s0), i);
            assert_eq!(same.ceil_index(same.x_m(i) - 0.3 * s0), i);
        }
        let deck = spaced(0.6, 0.13);
        let grid = SleeperGrid::from_pieces(&[(0.0, &plain), (40.0, &deck), (61.0, &plain)]);
        assert!(!grid.is_uniform());
        // Positions rise; inside each piece its own grid; gaps at least half the smaller side.
        let (low, high) = (grid.floor_index(-5.0), grid.floor_index(100.0));
        for i in low + 1..=high {
            let (x, gap) = (grid.x_m(i), grid.gap_m(i));
            assert!((gap - (x - grid.x_m(i - 1))).abs() < 1e-12, "{i}");
            assert!(gap >= 0.3 - 1e-12, "gap {gap} at {x}");
            let own = if (40.0..61.0).contains(&x) {
                &deck
            } else {
                &plain
            };
            let j = (x - own.sleeper_offset_m()) / own.spacing_m();
            assert!((j - j.round()).abs() < 1e-9, "{x} is on its piece's grid");
            // (At a sleeper itself the rounding of (x - offset)/spacing decides, as it always did.)
            assert_eq!(grid.floor_index(x + 1e-9), i);
            assert_eq!(grid.ceil_index(x - 1e-9), i);
            assert_eq!(grid.nearest_index(x + 0.1 * gap), i);
            assert_eq!(grid.floor_index(x - 0.1 * gap), i - 1);
            assert_eq!(grid.ceil_index(x - 0.1 * gap), i);
        }
        assert_eq!(grid.x_m(-3), o0 - 3.0 * s0);
        assert!((grid.min_gap_m() - 0.3).abs() < 0.31);
        let first_deck = grid.ceil_index(40.0);
        assert!(grid.x_m(first_deck) >= 40.0 && grid.spacing_m(first_deck) == 0.6);
        assert!(grid.one_run_of(first_deck, first_deck + 20, 0.6));
        assert!(!grid.one_run_of(first_deck - 1, first_deck + 20, 0.6));
        assert!(!grid.one_run_of(first_deck, first_deck + 40, 0.6));
    }
}
