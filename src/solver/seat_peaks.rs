//! The per-sleeper peaks of a pass, kept while it runs: each instant's sleeper forces around the
//! vehicle, a run of consecutive ground sleepers ("slots"), raise the running peaks of the axle
//! nearest each sleeper. On the lumped track (no sleeper mass) the rail-seat and ballast forces
//! are equal ([`SeatPeaks::record`]); the beam's sleepers carry both ([`SeatPeaks::record_seats`]).
//!
//! The same values as [`SleeperLoads::record`] called per slot (the test below pins it), at a
//! fraction of the cost per step: the slots nearest each axle are one run, found from the
//! midpoints between axles by a few comparisons instead of a test per slot, and the running
//! peaks are stored axle-major, so that one axle's run is a plain loop over contiguous memory
//! (compare and select, no bounds checks or index arithmetic per slot). The peaks go into the
//! sleeper-major [`SleeperLoads`] once, after the pass.

use super::{SleeperGrid, SleeperLoads};

/// Running peaks of one pass, axle-major (`[axle * sleepers + sleeper]`), and the largest
/// force of any slot, on or off the sleepers of the pass.
#[derive(Debug, Clone)]
pub(crate) struct SeatPeaks {
    /// Ground index of the first sleeper and the number of sleepers.
    first_index: i64,
    sleepers: usize,
    axles: usize,
    ballast: Vec<f64>,
    statics: Vec<f64>,
    wheel: Vec<f64>,
    /// Rail-seat peaks where they differ from the ballast ones ([`SeatPeaks::with_rail_seats`]),
    /// axle-major; empty otherwise.
    rail_seat: Vec<f64>,
    /// Per sleeper, whatever the axle: of the rail-seat forces.
    minimum: Vec<f64>,
    /// Largest slot force (N), from 0 (the summary's start).
    largest: f64,
    /// Per axle boundary: the first slot of the run of the axle in front.
    bounds: Vec<usize>,
}

/// `*peak = max(*peak, value)` as the comparison of `SleeperLoads::record`: a NaN value is
/// skipped, and the forces recorded here are never -0.0, so the result is the same bits in any
/// order of the values.
#[inline]
fn raise(peak: &mut f64, value: f64) {
    *peak = if value > *peak { value } else { *peak };
}

/// One axle's run of slots: the running peaks (`ballast`, `fixed`, `wheels`, one entry per
/// slot) raised by the slots' forces, static forces and the axle's wheel force, the minima
/// lowered. Slices in arguments, so that the compiler knows they do not overlap.
#[inline]
fn raise_run(
    ballast: &mut [f64],
    fixed: &mut [f64],
    wheels: &mut [f64],
    minimum: &mut [f64],
    forces: &[f64],
    statics: &[f64],
    wheel: f64,
) {
    let n = forces.len();
    let (ballast, fixed, wheels) = (&mut ballast[..n], &mut fixed[..n], &mut wheels[..n]);
    let (minimum, statics) = (&mut minimum[..n], &statics[..n]);
    for k in 0..n {
        let force = forces[k];
        raise(&mut ballast[k], force);
        raise(&mut fixed[k], statics[k]);
        raise(&mut wheels[k], wheel);
        minimum[k] = if force < minimum[k] {
            force
        } else {
            minimum[k]
        };
    }
}

/// [`raise_run`] for sleepers whose rail-seat forces `seats` differ from their ballast forces
/// `forces`: the rail-seat peaks `rail_seat` raised and the minima lowered by `seats`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn raise_seat_run(
    ballast: &mut [f64],
    rail_seat: &mut [f64],
    fixed: &mut [f64],
    wheels: &mut [f64],
    minimum: &mut [f64],
    forces: &[f64],
    seats: &[f64],
    statics: &[f64],
    wheel: f64,
) {
    let n = forces.len();
    let (ballast, rail_seat) = (&mut ballast[..n], &mut rail_seat[..n]);
    let (fixed, wheels, minimum) = (&mut fixed[..n], &mut wheels[..n], &mut minimum[..n]);
    let (seats, statics) = (&seats[..n], &statics[..n]);
    for k in 0..n {
        let seat = seats[k];
        raise(&mut ballast[k], forces[k]);
        raise(&mut rail_seat[k], seat);
        raise(&mut fixed[k], statics[k]);
        raise(&mut wheels[k], wheel);
        minimum[k] = if seat < minimum[k] { seat } else { minimum[k] };
    }
}

/// The first of `slots` slots from ground sleeper `low` at or beyond `x_m`, searched from
/// `guess` (the rare case of a guess off by rounding).
#[cold]
#[inline(never)]
fn first_at_or_beyond(grid: &SleeperGrid, low: i64, slots: usize, guess: usize, x_m: f64) -> usize {
    let x = |slot: usize| grid.x_m(low + slot as i64);
    let mut slot = guess;
    while slot > 0 && x(slot - 1) >= x_m {
        slot -= 1;
    }
    while slot < slots && x(slot) < x_m {
        slot += 1;
    }
    slot
}

impl SeatPeaks {
    /// Empty peaks for the sleepers of `loads` (as `solver::sleeper_grid` lays them out).
    pub(crate) fn new(loads: &SleeperLoads) -> SeatPeaks {
        let (sleepers, axles) = (loads.x_m.len(), loads.axles);
        SeatPeaks {
            first_index: loads.first_index,
            sleepers,
            axles,
            ballast: vec![f64::NEG_INFINITY; sleepers * axles],
            statics: vec![f64::NEG_INFINITY; sleepers * axles],
            wheel: vec![f64::NEG_INFINITY; sleepers * axles],
            rail_seat: Vec::new(),
            minimum: vec![f64::INFINITY; sleepers],
            largest: 0.0,
            bounds: vec![0; axles + 1],
        }
    }

    /// Empty peaks for the sleepers of `loads` whose rail-seat forces differ from their ballast
    /// forces (recorded by [`SeatPeaks::record_seats`]).
    pub(crate) fn with_rail_seats(loads: &SleeperLoads) -> SeatPeaks {
        let mut peaks = SeatPeaks::new(loads);
        peaks.rail_seat = vec![f64::NEG_INFINITY; peaks.sleepers * peaks.axles];
        peaks
    }

    /// One instant: slot k is ground sleeper `low + k` of `grid`, carrying `forces[k]` and the
    /// static `statics[k]`; it is attributed to the axle nearest it by the midpoints of
    /// `axle_x` (axle positions from the front; the rule of `solver::nearest_axle`), and that
    /// axle's wheel force from `wheel_n` raises its wheel peak.
    #[inline]
    pub(crate) fn record(
        &mut self,
        grid: &SleeperGrid,
        low: i64,
        forces: &[f64],
        statics: &[f64],
        wheel_n: &[f64],
        axle_x: &[f64],
    ) {
        self.record_runs(grid, low, forces, None, statics, wheel_n, axle_x);
    }

    /// [`SeatPeaks::record`] for peaks made by [`SeatPeaks::with_rail_seats`]: slot k carries
    /// the ballast force `ballast[k]` and the rail-seat force `rail_seat[k]`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn record_seats(
        &mut self,
        grid: &SleeperGrid,
        low: i64,
        rail_seat: &[f64],
        ballast: &[f64],
        statics: &[f64],
        wheel_n: &[f64],
        axle_x: &[f64],
    ) {
        debug_assert!(!self.rail_seat.is_empty() && rail_seat.len() == ballast.len());
        self.record_runs(
            grid,
            low,
            ballast,
            Some(rail_seat),
            statics,
            wheel_n,
            axle_x,
        );
    }

    /// Both records: `seats` the rail-seat forces, `None` where they are `forces`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn record_runs(
        &mut self,
        grid: &SleeperGrid,
        low: i64,
        forces: &[f64],
        seats: Option<&[f64]>,
        statics: &[f64],
        wheel_n: &[f64],
        axle_x: &[f64],
    ) {
        let slots = forces.len();
        let statics = &statics[..slots];
        self.split_by_axle(grid, low, slots, axle_x);
        // Slots on the sleepers of the pass: from..to.
        let from = (self.first_index - low).clamp(0, slots as i64) as usize;
        let to = (self.first_index + self.sleepers as i64 - low).clamp(from as i64, slots as i64)
            as usize;
        for &force in forces[..from].iter().chain(&forces[to..]) {
            raise(&mut self.largest, force);
        }
        for (axle, &wheel) in wheel_n[..self.axles].iter().enumerate() {
            // Axle `axle` holds slots bounds[axle + 1]..bounds[axle] (the rear axle the first).
            let start = self.bounds[axle + 1].max(from);
            let end = self.bounds[axle].min(to).max(start);
            if start == end {
                continue;
            }
            let local = (low + start as i64 - self.first_index) as usize;
            let (n, row) = (end - start, axle * self.sleepers + local);
            match seats {
                None => raise_run(
                    &mut self.ballast[row..row + n],
                    &mut self.statics[row..row + n],
                    &mut self.wheel[row..row + n],
                    &mut self.minimum[local..local + n],
                    &forces[start..end],
                    &statics[start..end],
                    wheel,
                ),
                Some(seats) => raise_seat_run(
                    &mut self.ballast[row..row + n],
                    &mut self.rail_seat[row..row + n],
                    &mut self.statics[row..row + n],
                    &mut self.wheel[row..row + n],
                    &mut self.minimum[local..local + n],
                    &forces[start..end],
                    &seats[start..end],
                    &statics[start..end],
                    wheel,
                ),
            }
        }
    }

    /// The slots of each axle's run: `bounds[b]` (b = 1..axles) is the first slot at or beyond
    /// the midpoint between axles b - 1 and b, `bounds[axles]` = 0, `bounds[0]` = `slots`.
    /// The midpoints fall from front to rear (axles ordered front to rear), so slot k belongs
    /// to axle a exactly when bounds[a + 1] <= k < bounds[a]: the axle the sweep of
    /// `solver::nearest_axle` gives.
    #[inline]
    fn split_by_axle(&mut self, grid: &SleeperGrid, low: i64, slots: usize, axle_x: &[f64]) {
        let axles = self.axles;
        self.bounds[0] = slots;
        self.bounds[axles] = 0;
        let x = |slot: usize| grid.x_m(low + slot as i64);
        for b in 1..axles {
            let middle = 0.5 * (axle_x[b - 1] + axle_x[b]);
            // The grid's own guess, right but for rounding near a sleeper; exact against the
            // positions themselves.
            let slot = (grid.ceil_index(middle) - low).clamp(0, slots as i64) as usize;
            let exact = (slot == 0 || x(slot - 1) < middle) && (slot == slots || x(slot) >= middle);
            self.bounds[b] = if exact {
                slot
            } else {
                first_at_or_beyond(grid, low, slots, slot, middle)
            };
        }
    }

    /// The largest force of any slot at any instant recorded, at least 0 (N).
    pub(crate) fn largest_n(&self) -> f64 {
        self.ballast.iter().fold(
            self.largest,
            |peak, &force| {
                if force > peak { force } else { peak }
            },
        )
    }

    /// The peaks into the sleeper-major arrays of `loads` (the loads these peaks were made
    /// for), the rail-seat peaks equal to the ballast ones unless recorded apart;
    /// `loads.finish()` is left to the caller.
    pub(crate) fn write_into(&self, loads: &mut SleeperLoads) {
        let (sleepers, axles) = (self.sleepers, self.axles);
        let rail_seat = if self.rail_seat.is_empty() {
            &self.ballast
        } else {
            &self.rail_seat
        };
        for axle in 0..axles {
            let row = axle * sleepers..(axle + 1) * sleepers;
            for ((((s, &ballast), &seat), &fixed), &wheel) in (0..sleepers)
                .zip(&self.ballast[row.clone()])
                .zip(&rail_seat[row.clone()])
                .zip(&self.statics[row.clone()])
                .zip(&self.wheel[row])
            {
                let k = s * axles + axle;
                loads.peak_ballast_n[k] = ballast;
                loads.peak_rail_seat_n[k] = seat;
                loads.static_n[k] = fixed;
                loads.peak_wheel_n[k] = wheel;
            }
        }
        loads.min_rail_seat_n.copy_from_slice(&self.minimum);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::nearest_axle;
    use crate::track::Track;

    /// A pass of bogie-wagon axles over `grid` sampled at many instants: the peaks equal
    /// those of `SleeperLoads::record` per slot with the axle of `nearest_axle`, and the
    /// largest force that of a fold over every slot; with rail-seat forces of their own
    /// (`record_seats`) as well.
    fn check_against_record(grid: &SleeperGrid) {
        let offsets = [0.0, 1.8, 10.0, 11.8];
        let (first, count) = (grid.ceil_index(5.0), 60);
        let mut plain = SleeperLoads::empty(grid, first, count, offsets.len());
        let mut peaks = SeatPeaks::new(&plain);
        let mut plain_seats = plain.clone();
        let mut seat_peaks = SeatPeaks::with_rail_seats(&plain);
        let mut fold: f64 = 0.0;
        let width = 30;
        for instant in 0..400 {
            let front = 3.0 + 0.11 * instant as f64;
            let axle_x: Vec<f64> = offsets.iter().map(|o| front - o).collect();
            let low = grid.floor_index(axle_x[3]) - 8;
            let forces: Vec<f64> = (0..width)
                .map(|k| ((k * 7 + instant) % 11) as f64 - 2.0 + 0.25 * (instant % 3) as f64)
                .collect();
            let statics: Vec<f64> = (0..width).map(|k| (k % 5) as f64).collect();
            let wheel: Vec<f64> = (0..4).map(|j| 100.0 + ((instant + j) % 7) as f64).collect();
            // Rail-seat forces apart from the ballast's, their peaks and minima elsewhere.
            let seats: Vec<f64> = (0..width)
                .map(|k| ((k * 5 + 2 * instant) % 13) as f64 - 4.0)
                .collect();
            peaks.record(grid, low, &forces, &statics, &wheel, &axle_x);
            seat_peaks.record_seats(grid, low, &seats, &forces, &statics, &wheel, &axle_x);
            for (k, (&force, &reference)) in forces.iter().zip(&statics).enumerate() {
                let index = low + k as i64;
                let j = nearest_axle(grid.x_m(index), &axle_x);
                plain.record(index, j, force, force, reference, wheel[j]);
                plain_seats.record(index, j, seats[k], force, reference, wheel[j]);
                fold = if force > fold { force } else { fold };
            }
        }
        let mut written = SleeperLoads::empty(grid, first, count, offsets.len());
        peaks.write_into(&mut written);
        assert_eq!(written, plain);
        assert_eq!(peaks.largest_n(), fold);
        let mut written = SleeperLoads::empty(grid, first, count, offsets.len());
        seat_peaks.write_into(&mut written);
        assert_eq!(written, plain_seats);
        assert_ne!(plain_seats.peak_rail_seat_n, plain_seats.peak_ballast_n);
        assert_ne!(plain_seats.min_rail_seat_n, plain.min_rail_seat_n);
        assert_eq!(seat_peaks.largest_n(), fold);
        // The instants reached both ends of the sleepers and beyond.
        assert!(
            plain.peak_ballast_n[0].is_finite() && plain.min_rail_seat_n[count - 1].is_finite()
        );
    }

    #[test]
    fn the_runs_by_axle_give_the_peaks_of_recording_each_slot() {
        let plain = Track::load("hunt-standard").unwrap();
        check_against_record(&SleeperGrid::uniform(&plain));
        // A change of spacing (0.7 m to 0.6 m) inside the sleepers of the pass.
        let mut data = plain.data.clone();
        data.sleepers.spacing_m = 0.6;
        data.sleepers.offset_m = 0.13;
        let mut close = Track::from_data(data, "test track").unwrap();
        close.seat = plain.seat;
        check_against_record(&SleeperGrid::from_pieces(&[(0.0, &plain), (25.0, &close)]));
    }

    #[test]
    fn a_slot_exactly_at_a_midpoint_goes_to_the_axle_in_front() {
        // Axles at sleepers 4 and 0 of a 0.7 m grid: the midpoint is sleeper 2.
        let track = Track::load("hunt-standard").unwrap();
        let grid = SleeperGrid::uniform(&track);
        let loads = SleeperLoads::empty(&grid, 0, 6, 2);
        let mut peaks = SeatPeaks::new(&loads);
        let axle_x = [grid.x_m(4), grid.x_m(0)];
        assert_eq!(grid.x_m(2), 0.5 * (axle_x[0] + axle_x[1]));
        peaks.split_by_axle(&grid, 0, 6, &axle_x);
        assert_eq!(peaks.bounds, vec![6, 2, 0]);
        assert_eq!(nearest_axle(grid.x_m(2), &axle_x), 0);
        assert_eq!(nearest_axle(grid.x_m(1), &axle_x), 1);
    }
}
