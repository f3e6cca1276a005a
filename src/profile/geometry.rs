//! Track geometry as the solvers see it: a sampled rail-top profile on a uniform grid, read
//! between samples with Hunt's overlapping-parabola interpolation (Hunt 1986 §3.4, Fig 3.6, with
//! the corrected curvature formula of `docs/numerics.md` §3), plus analytic
//! defects evaluated exactly, with their kinks kept as separate curvature impulses.
//!
//! Elevation is up positive, in metres. Solvers (down-positive) convert with one sign in one
//! place; this module does not know about vehicles.

use super::defects::{Channel, Defect, Kink};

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
    pub x0_m: f64,
    pub dx_m: f64,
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
        let position = (x_m - self.x0_m) / self.dx_m;
        let bay = (position.floor() as isize).min(n as isize - 2);
        let l = self.dx_m;
        let u = x_m - (self.x0_m + bay as f64 * l);
        let (zm, z0, z1, z2) = (
            self.at(bay - 1),
            self.at(bay),
            self.at(bay + 1),
            self.at(bay + 2),
        );
        let a1 = (z1 - 2.0 * z0 + zm) / (2.0 * l * l);
        let b1 = (z1 - zm) / (2.0 * l);
        let a2 = (z2 - 2.0 * z1 + z0) / (2.0 * l * l);
        let b2 = (z2 - z0) / (2.0 * l);
        let w = u - l;
        let first = a1 * u * u + b1 * u + z0;
        let second = a2 * w * w + b2 * w + z1;
        let first_slope = 2.0 * a1 * u + b1;
        let second_slope = 2.0 * a2 * w + b2;
        Sample {
            value_m: first + (u / l) * (second - first),
            slope: first_slope + (second - first) / l + (u / l) * (second_slope - first_slope),
            curvature_per_m: 2.0 * a1 - 4.0 * a2 + 6.0 * u * (a2 - a1) / l + 2.0 * (b2 - b1) / l,
        }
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

    fn kinks_in(&self, from_m: f64, to_m: f64) -> &[Kink] {
        let begin = self.kinks.partition_point(|k| k.x_m <= from_m);
        let end = self.kinks.partition_point(|k| k.x_m <= to_m);
        &self.kinks[begin..end]
    }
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
