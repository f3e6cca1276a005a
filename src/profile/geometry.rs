//! Track geometry as the solvers see it: a sampled rail-top profile on a uniform grid, read
//! between samples with Hunt's overlapping-parabola interpolation (Hunt 1986 §3.4, Fig 3.6, with
//! the corrected curvature formula of `docs/numerics.md` §3), plus analytic
//! defects evaluated exactly, with their kinks kept as separate curvature impulses.
//!
//! Elevation is up positive, in metres. Solvers (down-positive) convert with one sign in one
//! place; this module does not know about vehicles.

use super::defects::{Channel, Defect, Kink};
use crate::rounding::floor_i64;

/// Value, slope and curvature of the geometry at one point.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sample {
    /// Rail-top elevation or lateral offset (m).
    pub value_m: f64,
    /// First derivative along the track (m/m).
    pub slope: f64,
    /// Regular second derivative (1/m); kinks are reported separately.
    pub curvature_per_m: f64,
}

/// A uniformly sampled channel read by overlapping parabolas.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledChannel {
    /// Position of the first sample (m).
    pub x0_m: f64,
    /// Sample spacing (m).
    pub dx_m: f64,
    /// The samples (m).
    pub values_m: Vec<f64>,
}

impl SampledChannel {
    /// A channel of `values_m` at `x0_m + j dx_m`.
    pub fn new(x0_m: f64, dx_m: f64, values_m: Vec<f64>) -> Self {
        SampledChannel {
            x0_m,
            dx_m,
            values_m,
        }
    }

    /// Value with linear ghost points beyond the ends, so the end bays stay well defined.
    fn at(&self, index: isize) -> f64 {
        let n = self.values_m.len() as isize;
        match n {
            0 => 0.0,
            1 => self.values_m[0],
            _ if index < 0 => 2.0 * self.values_m[0] - self.values_m[1],
            _ if index >= n => {
                2.0 * self.values_m[(n - 1) as usize] - self.values_m[(n - 2) as usize]
            }
            _ => self.values_m[index as usize],
        }
    }

    /// Overlapping-parabola interpolation (Hunt Fig 3.6). Outside the sampled range the end
    /// value is held with zero slope and curvature.
    pub fn sample(&self, x_m: f64) -> Sample {
        let n = self.values_m.len();
        if n == 0 {
            return Sample::default();
        }
        let last_x = self.x0_m + (n - 1) as f64 * self.dx_m;
        if n == 1 || x_m <= self.x0_m || x_m >= last_x {
            let value = if x_m >= last_x {
                self.values_m[n - 1]
            } else {
                self.values_m[0]
            };
            return Sample {
                value_m: value,
                ..Sample::default()
            };
        }
        self.bay(self.bay_index(x_m)).sample(x_m)
    }

    /// True where `sample` holds the end value (outside the interior of the sampled range).
    #[inline]
    fn is_outside(&self, x_m: f64) -> bool {
        let n = self.values_m.len();
        n <= 1 || x_m <= self.x0_m || x_m >= self.x0_m + (n - 1) as f64 * self.dx_m
    }

    /// Bay index of an interior `x_m` (as `sample` finds it).
    #[inline]
    fn bay_index(&self, x_m: f64) -> isize {
        let position = (x_m - self.x0_m) / self.dx_m;
        (floor_i64(position) as isize).min(self.values_m.len() as isize - 2)
    }

    /// The two overlapping parabolas of bay `bay` (samples bay - 1 ..= bay + 2).
    fn bay(&self, bay: isize) -> Bay {
        let l = self.dx_m;
        let (zm, z0, z1, z2) = (
            self.at(bay - 1),
            self.at(bay),
            self.at(bay + 1),
            self.at(bay + 2),
        );
        let (a1, b1) = ((z1 - 2.0 * z0 + zm) / (2.0 * l * l), (z1 - zm) / (2.0 * l));
        let (a2, b2) = ((z2 - 2.0 * z1 + z0) / (2.0 * l * l), (z2 - z0) / (2.0 * l));
        Bay {
            index: bay,
            start_m: self.x0_m + bay as f64 * l,
            l,
            z0,
            z1,
            a1,
            b1,
            a2,
            b2,
            curvature_start: 2.0 * a1 - 4.0 * a2,
            curvature_rise: a2 - a1,
            curvature_slopes: 2.0 * (b2 - b1) / l,
        }
    }
}

/// One bay of Hunt's overlapping parabolas: the parabola through samples bay - 1, bay, bay + 1
/// (a1, b1 about sample bay) blended linearly with the one through bay, bay + 1, bay + 2 (a2, b2
/// about sample bay + 1).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bay {
    index: isize,
    start_m: f64,
    l: f64,
    z0: f64,
    z1: f64,
    a1: f64,
    b1: f64,
    a2: f64,
    b2: f64,
    /// The parts of the blended curvature that stay over the bay, each the value its place
    /// in [`Bay::curvature_per_m`]'s formula gives (so the same bits, computed once per bay
    /// instead of per call): 2 a1 - 4 a2, a2 - a1 and 2 (b2 - b1)/l.
    curvature_start: f64,
    curvature_rise: f64,
    curvature_slopes: f64,
}

impl Bay {
    #[inline]
    fn sample(&self, x_m: f64) -> Sample {
        let Bay {
            l,
            z0,
            z1,
            a1,
            b1,
            a2,
            b2,
            ..
        } = *self;
        let u = x_m - self.start_m;
        let w = u - l;
        let first = a1 * u * u + b1 * u + z0;
        let second = a2 * w * w + b2 * w + z1;
        let first_slope = 2.0 * a1 * u + b1;
        let second_slope = 2.0 * a2 * w + b2;
        Sample {
            value_m: first + (u / l) * (second - first),
            slope: first_slope + (second - first) / l + (u / l) * (second_slope - first_slope),
            curvature_per_m: self.curvature_per_m(x_m),
        }
    }

    /// The blended curvature (the `curvature_per_m` of `sample`),
    /// 2 a1 - 4 a2 + 6 u (a2 - a1)/l + 2 (b2 - b1)/l, evaluated in that order.
    #[inline]
    fn curvature_per_m(&self, x_m: f64) -> f64 {
        let u = x_m - self.start_m;
        self.curvature_start + 6.0 * u * self.curvature_rise / self.l + self.curvature_slopes
    }
}

/// Analytic defects of one channel, sorted so a query touches only nearby shapes.
#[derive(Debug, Clone, Default, PartialEq)]
struct DefectIndex {
    /// Defects with bounded support, sorted by support start.
    local: Vec<Defect>,
    /// Support starts of `local`, for binary search.
    starts: Vec<f64>,
    /// Longest support among `local` (m).
    longest_m: f64,
    /// Defects whose support is unbounded or that leave an offset behind (steps, kinks);
    /// always evaluated.
    persistent: Vec<Defect>,
    /// All kinks, sorted by position.
    kinks: Vec<Kink>,
}

impl DefectIndex {
    fn new(mut defects: Vec<Defect>) -> Self {
        let (persistent, mut local): (Vec<Defect>, Vec<Defect>) = defects
            .drain(..)
            .partition(|d| d.persistent_offset() != 0.0 || d.support().1.is_infinite());
        local.sort_by(|a, b| a.support().0.total_cmp(&b.support().0));
        let starts = local.iter().map(|d| d.support().0).collect();
        let longest_m = local
            .iter()
            .map(|d| d.support().1 - d.support().0)
            .fold(0.0, f64::max);
        let mut kinks: Vec<Kink> = local
            .iter()
            .chain(persistent.iter())
            .flat_map(|d| d.kinks())
            .collect();
        kinks.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
        DefectIndex {
            local,
            starts,
            longest_m,
            persistent,
            kinks,
        }
    }

    fn add_to(&self, x_m: f64, sample: &mut Sample) {
        let mut add = |defect: &Defect| {
            let local = defect.local(x_m);
            sample.value_m += local.value;
            sample.slope += local.slope;
            sample.curvature_per_m += local.curvature;
        };
        for defect in &self.persistent {
            add(defect);
        }
        // Defects starting after x cannot contribute; those starting before x - longest have ended.
        let end = self.starts.partition_point(|&start| start <= x_m);
        let begin = self.starts[..end].partition_point(|&start| start < x_m - self.longest_m);
        for defect in &self.local[begin..end] {
            add(defect);
        }
    }

    /// Regular curvature of the defects at `x_m`, added to `sampled` in the order of `add_to`
    /// (persistent defects, then the local ones by start), with the window of local defects
    /// kept in `cursor` for rising `x_m`.
    #[inline]
    fn add_curvature(&self, cursor: &mut Cursor, x_m: f64, sampled: f64) -> f64 {
        let mut curvature = sampled;
        for defect in &self.persistent {
            curvature += defect.local(x_m).curvature;
        }
        self.advance_local(cursor, x_m);
        for defect in &self.local[cursor.local_begin..cursor.local_end] {
            curvature += defect.local(x_m).curvature;
        }
        curvature
    }

    /// Moves the window of local defects that can touch `x_m` forward.
    #[inline]
    fn advance_local(&self, cursor: &mut Cursor, x_m: f64) {
        let starts = &self.starts;
        while cursor.local_end < starts.len() && starts[cursor.local_end] <= x_m {
            cursor.local_end += 1;
        }
        let from = x_m - self.longest_m;
        while cursor.local_begin < cursor.local_end && starts[cursor.local_begin] < from {
            cursor.local_begin += 1;
        }
    }

    /// `kinks_in` for windows moving forward, the window kept in `cursor`.
    #[inline]
    fn kinks_moving(&self, cursor: &mut Cursor, from_m: f64, to_m: f64) -> &[Kink] {
        let kinks = &self.kinks;
        while cursor.kink_begin < kinks.len() && kinks[cursor.kink_begin].x_m <= from_m {
            cursor.kink_begin += 1;
        }
        cursor.kink_end = cursor.kink_end.max(cursor.kink_begin);
        while cursor.kink_end < kinks.len() && kinks[cursor.kink_end].x_m <= to_m {
            cursor.kink_end += 1;
        }
        &kinks[cursor.kink_begin..cursor.kink_end]
    }

    fn kinks_in(&self, from_m: f64, to_m: f64) -> &[Kink] {
        let begin = self.kinks.partition_point(|k| k.x_m <= from_m);
        let end = self.kinks.partition_point(|k| k.x_m <= to_m);
        &self.kinks[begin..end]
    }
}

/// Where a reader moving forward along the vertical channel is (one per wheel of a pass): the
/// current bay of the sampled part and the windows of local defects and kinks, so that
/// [`Geometry::vertical_forcing`] replaces the searches per step by a few comparisons. A cursor
/// reads exactly the values of [`Geometry::vertical`] and [`Geometry::vertical_kinks_in`];
/// positions must not decrease (a reader moving back starts a new cursor).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cursor {
    bay: Option<Bay>,
    local_begin: usize,
    local_end: usize,
    kink_begin: usize,
    kink_end: usize,
    last_m: f64,
}

/// The geometry a vehicle runs over: vertical profile and alignment, each a sampled part plus
/// analytic defects.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    vertical: SampledChannel,
    lateral: SampledChannel,
    vertical_defects: DefectIndex,
    lateral_defects: DefectIndex,
}

impl Geometry {
    /// Geometry from sampled random parts (vertical and lateral on the same grid, `lateral_m`
    /// may be empty for none) and analytic defects.
    pub fn new(
        x0_m: f64,
        dx_m: f64,
        vertical_m: Vec<f64>,
        lateral_m: Vec<f64>,
        defects: &[Defect],
    ) -> Self {
        let split = |channel| {
            defects
                .iter()
                .filter(|d| d.channel() == channel)
                .cloned()
                .collect::<Vec<_>>()
        };
        Geometry {
            vertical: SampledChannel::new(x0_m, dx_m, vertical_m),
            lateral: SampledChannel::new(x0_m, dx_m, lateral_m),
            vertical_defects: DefectIndex::new(split(Channel::Vertical)),
            lateral_defects: DefectIndex::new(split(Channel::Lateral)),
        }
    }

    /// Perfectly smooth, level track of `length_m` sampled at `dx_m`, with optional defects.
    pub fn flat(length_m: f64, dx_m: f64, defects: &[Defect]) -> Self {
        let n = (length_m / dx_m).round() as usize + 1;
        Geometry::new(0.0, dx_m, vec![0.0; n], Vec::new(), defects)
    }

    /// First sampled position (m).
    pub fn start_m(&self) -> f64 {
        self.vertical.x0_m
    }

    /// Last sampled position (m).
    pub fn end_m(&self) -> f64 {
        self.vertical.x0_m
            + (self.vertical.values_m.len().saturating_sub(1)) as f64 * self.vertical.dx_m
    }

    /// Sample spacing (m).
    pub fn dx_m(&self) -> f64 {
        self.vertical.dx_m
    }

    /// Vertical rail-top elevation, slope and regular curvature at `x_m` (up positive).
    pub fn vertical(&self, x_m: f64) -> Sample {
        let mut sample = self.vertical.sample(x_m);
        self.vertical_defects.add_to(x_m, &mut sample);
        sample
    }

    /// Lateral alignment, slope and regular curvature at `x_m`.
    pub fn lateral(&self, x_m: f64) -> Sample {
        let mut sample = self.lateral.sample(x_m);
        self.lateral_defects.add_to(x_m, &mut sample);
        sample
    }

    /// Rail-top elevation (m, up positive) at `x_m`.
    pub fn elevation_m(&self, x_m: f64) -> f64 {
        self.vertical(x_m).value_m
    }

    /// Vertical kinks with `from_m < x <= to_m` (a solver adds each as a curvature impulse in
    /// the step that crosses it).
    pub fn vertical_kinks_in(&self, from_m: f64, to_m: f64) -> &[Kink] {
        self.vertical_defects.kinks_in(from_m, to_m)
    }

    /// The vertical curvature at `x_m` (the `curvature_per_m` of [`Geometry::vertical`]) and
    /// the kinks with `from_m < x <= to_m` (those of [`Geometry::vertical_kinks_in`]), for
    /// positions that do not decrease along `cursor`.
    #[inline]
    pub fn vertical_forcing(
        &self,
        cursor: &mut Cursor,
        x_m: f64,
        from_m: f64,
        to_m: f64,
    ) -> (f64, &[Kink]) {
        if x_m < cursor.last_m {
            *cursor = Cursor::default();
        }
        cursor.last_m = x_m;
        let sampled = match self.vertical_bay(cursor, x_m) {
            Some(bay) => bay.curvature_per_m(x_m),
            None => 0.0,
        };
        let curvature = self.vertical_defects.add_curvature(cursor, x_m, sampled);
        let kinks = self.vertical_defects.kinks_moving(cursor, from_m, to_m);
        (curvature, kinks)
    }

    /// The bay of the sampled vertical channel holding an interior `x_m`, kept in `cursor`;
    /// `None` outside the interior (where the end value is held).
    #[inline]
    fn vertical_bay(&self, cursor: &mut Cursor, x_m: f64) -> Option<Bay> {
        let channel = &self.vertical;
        if channel.is_outside(x_m) {
            return None;
        }
        let index = channel.bay_index(x_m);
        match cursor.bay {
            Some(bay) if bay.index == index => Some(bay),
            _ => {
                let bay = channel.bay(index);
                cursor.bay = Some(bay);
                Some(bay)
            }
        }
    }

    /// Shortest length over which a vertical defect's shape changes (a Xiao wavelength or
    /// ramp, a cusp width, a weld approach; m), infinite without defects: what a step rule
    /// that resolves the defects must resolve.
    pub fn shortest_vertical_feature_m(&self) -> f64 {
        let index = &self.vertical_defects;
        index
            .local
            .iter()
            .chain(&index.persistent)
            .map(Defect::feature_length_m)
            .fold(f64::INFINITY, f64::min)
    }

    /// Where the vertical forcing of the defects changes abruptly, as position intervals
    /// (start, end), unsorted: each kink (an impulse) as a point; each end of a defect's
    /// support where the curvature jumps by more than `curvature_jump_per_m` (1/m) as a point;
    /// and the whole support of a defect whose shape changes over less than
    /// `resolved_feature_m` (`Defect::feature_length_m`). Elsewhere the defects' forcing is
    /// smooth on the scale `resolved_feature_m`; a variable-step solver takes its fine step in
    /// and after these intervals.
    pub fn vertical_events(
        &self,
        resolved_feature_m: f64,
        curvature_jump_per_m: f64,
    ) -> Vec<(f64, f64)> {
        let index = &self.vertical_defects;
        let mut events: Vec<(f64, f64)> = index.kinks.iter().map(|k| (k.x_m, k.x_m)).collect();
        for defect in index.local.iter().chain(&index.persistent) {
            let (start, end) = defect.support();
            if defect.feature_length_m() < resolved_feature_m && end.is_finite() {
                events.push((start, end));
                continue;
            }
            // The curvature just inside each end (outside the support it is zero).
            let inside = 1e-9 * (end - start).min(1.0);
            for (at, probe) in [(start, start + inside), (end, end - inside)] {
                if at.is_finite() && defect.local(probe).curvature.abs() > curvature_jump_per_m {
                    events.push((at, at));
                }
            }
        }
        events
    }

    /// Lateral kinks with `from_m < x <= to_m`.
    pub fn lateral_kinks_in(&self, from_m: f64, to_m: f64) -> &[Kink] {
        self.lateral_defects.kinks_in(from_m, to_m)
    }

    /// The sampled vertical part (m), e.g. for the deterioration loop to add settlement.
    pub fn vertical_samples_mut(&mut self) -> &mut [f64] {
        &mut self.vertical.values_m
    }

    /// The sampled vertical part (m).
    pub fn vertical_samples(&self) -> &[f64] {
        &self.vertical.values_m
    }
}

#[cfg(test)]
mod bay_tests {
    use super::*;

    #[test]
    fn a_bays_kept_curvature_terms_give_the_bits_of_the_formula() {
        // A rough sampled channel; every bay, many points across each.
        let values: Vec<f64> = (0..200)
            .map(|j| 1e-3 * ((j * 7919 % 101) as f64 / 50.0 - 1.0))
            .collect();
        let channel = SampledChannel::new(-3.0, 0.1, values);
        for index in 0..198 {
            let bay = channel.bay(index);
            let Bay {
                l, a1, b1, a2, b2, ..
            } = bay;
            for k in 0..=16 {
                let x = bay.start_m + l * k as f64 / 16.0;
                let u = x - bay.start_m;
                let formula = 2.0 * a1 - 4.0 * a2 + 6.0 * u * (a2 - a1) / l + 2.0 * (b2 - b1) / l;
                assert_eq!(bay.curvature_per_m(x).to_bits(), formula.to_bits(), "{x}");
            }
        }
    }
}
