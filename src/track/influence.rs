//! Influence lines that spread a force at a wheel over the sleepers around it, tabulated once
//! per track over the wheel's phase within a sleeper bay so that the time loop only
//! interpolates.
//!
//! [`InfluenceLine::hetenyi`] is the static beam on an elastic foundation (Hetényi 1946; Hunt
//! 1986 Ch. 5; docs/track-models.md §5): support pressure q(ξ) = (Pβ/2) e^(-βξ)(cos βξ + sin βξ),
//! sleeper load ≈ q(ξ) l, with the discrete weights normalised to sum to one (recommended) so
//! that the sleepers carry exactly the track force. [`InfluenceLine::from_phases`] takes
//! ordinates computed elsewhere (the beam solver's own static solution).

use std::f64::consts::PI;

use crate::rounding::floor_i64;

/// Sleeper weights around a wheel as a function of the wheel's phase in its bay.
#[derive(Debug, Clone, PartialEq)]
pub struct InfluenceLine {
    spacing_m: f64,
    offset_m: f64,
    /// Sleepers considered on each side: n = -reach ..= reach + 1 around the sleeper behind.
    reach: usize,
    /// Phase samples per bay (the table has phases + 1 rows, the last equal to a shifted first).
    phases: usize,
    /// Row-major (phases + 1) x (2 reach + 2).
    weights: Vec<f64>,
}

impl InfluenceLine {
    /// The normalised Hetényi line for foundation modulus `k_n_per_m2` under a rail of
    /// bending stiffness `ei_n_m2`, sleepers at `offset_m + i spacing_m`.
    pub fn hetenyi(k_n_per_m2: f64, ei_n_m2: f64, spacing_m: f64, offset_m: f64) -> InfluenceLine {
        let beta = (k_n_per_m2 / (4.0 * ei_n_m2)).powf(0.25);
        // e^(-3π) ≈ 8e-5 of the peak: further sleepers carry nothing measurable.
        let reach = (3.0 * PI / (beta * spacing_m)).ceil() as usize + 1;
        let phases = 64;
        InfluenceLine::from_phases(spacing_m, offset_m, reach, phases, |phase_m, out| {
            for (slot, value) in out.iter_mut().enumerate() {
                let xi = ((slot as f64 - reach as f64) * spacing_m - phase_m).abs();
                let bx = beta * xi;
                *value = (-bx).exp() * (bx.cos() + bx.sin());
            }
            let sum: f64 = out.iter().sum();
            out.iter_mut().for_each(|w| *w /= sum);
        })
    }

    /// A line from ordinates: `fill(phase_m, out)` writes the force at sleepers
    /// n = -reach ..= reach + 1 (relative to the sleeper at or behind the wheel, which is
    /// `phase_m` behind it) for a unit wheel force.
    pub fn from_phases(
        spacing_m: f64,
        offset_m: f64,
        reach: usize,
        phases: usize,
        mut fill: impl FnMut(f64, &mut [f64]),
    ) -> InfluenceLine {
        let width = 2 * reach + 2;
        let mut weights = vec![0.0; (phases + 1) * width];
        for row in 0..=phases {
            let phase = spacing_m * row as f64 / phases as f64;
            fill(phase, &mut weights[row * width..(row + 1) * width]);
        }
        InfluenceLine {
            spacing_m,
            offset_m,
            reach,
            phases,
            weights,
        }
    }

    /// Sleepers on each side of the wheel that carry load.
    pub fn reach(&self) -> usize {
        self.reach
    }

    /// Position of sleeper `index` of this line's grid (m).
    #[inline]
    pub fn sleeper_x_m(&self, index: i64) -> f64 {
        self.offset_m + index as f64 * self.spacing_m
    }

    /// The spacing of the line's sleepers (m).
    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }

    /// The line's reach in metres (reach x spacing).
    pub fn reach_m(&self) -> f64 {
        self.reach as f64 * self.spacing_m
    }

    /// Calls `visit(sleeper_index, weight)` for every sleeper loaded by a unit force at `x_m`.
    #[inline]
    pub fn for_each(&self, x_m: f64, mut visit: impl FnMut(i64, f64)) {
        let rows = self.rows(x_m);
        for (slot, (&low, &high)) in rows.low.iter().zip(rows.high).enumerate() {
            visit(rows.first + slot as i64, rows.weight(low, high));
        }
    }

    /// The two tabulated rows around the phase of a unit force at `x_m` and the fraction
    /// between them: the weight of sleeper `first + k` is `weight(low[k], high[k])` (what
    /// [`InfluenceLine::for_each`] visits, for callers that add whole rows at once).
    #[inline]
    pub fn rows(&self, x_m: f64) -> InfluenceRows<'_> {
        self.rows_at(self.phase(x_m))
    }

    /// Where a unit force at `x_m` falls in the table (the arithmetic of
    /// [`InfluenceLine::rows`]; a caller with several forces finds all their phases first, so
    /// that their divisions overlap).
    #[inline]
    pub fn phase(&self, x_m: f64) -> Phase {
        let position = (x_m - self.offset_m) / self.spacing_m;
        // `position.floor()` without libm's call (crate::rounding; positions are far inside
        // the i64 range).
        let behind = floor_i64(position);
        let fraction = (position - behind as f64) * self.phases as f64;
        // fraction >= 0, so truncation is its floor.
        let row = (fraction as usize).min(self.phases - 1);
        Phase {
            first: behind - self.reach as i64,
            row,
            t: fraction - row as f64,
        }
    }

    /// The rows of a [`Phase`] of this line.
    #[inline]
    pub fn rows_at(&self, phase: Phase) -> InfluenceRows<'_> {
        let width = 2 * self.reach + 2;
        let row = phase.row;
        InfluenceRows {
            first: phase.first,
            low: &self.weights[row * width..(row + 1) * width],
            high: &self.weights[(row + 1) * width..(row + 2) * width],
            t: phase.t,
        }
    }
}

/// A position on an [`InfluenceLine`]: its first sleeper, the table row below it and the
/// fraction towards the next row.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Phase {
    first: i64,
    row: usize,
    t: f64,
}

/// The weights of one position of the wheel ([`InfluenceLine::rows`]).
#[derive(Debug, Clone, Copy)]
pub struct InfluenceRows<'a> {
    /// Index of the sleeper of the first weight.
    pub first: i64,
    /// The tabulated weights at the grid point below the position.
    pub low: &'a [f64],
    /// The tabulated weights at the grid point above (interpolated with `low`).
    pub high: &'a [f64],
    t: f64,
}

impl InfluenceRows<'_> {
    /// The interpolated weight between the tabulated `low` and `high`.
    #[inline]
    pub fn weight(&self, low: f64, high: f64) -> f64 {
        low + self.t * (high - low)
    }
}
