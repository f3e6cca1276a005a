//! Track quality indices per section: SD of the band-passed profile in the EN 13848-1 bands D1
//! (3-25 m) and D2 (25-70 m), maximum absolute D1 value, and counts of excursions beyond alert
//! and intervention limits (`docs/settlement.md` §12, docs/irregularities.md §8).
//!
//! Band-pass filter (the EN 13848 filters approximated, as docs/irregularities.md §8
//! allows): remove the least-squares line, extend the record evenly (mirror) so it is periodic
//! and continuous, and multiply its FFT by a gain that is 1 inside the band and 0 outside with
//! raised-cosine edges in ln(n), half-width 0.1 (about +-10 % in wavelength), gain 0.5 exactly
//! at the nominal edge. Adjacent bands then sum to unity gain, so D1 and D2 partition the
//! spectrum at 25 m.
//!
//! FFTs use rustfft's scalar planner: SIMD planners are chosen at run time by CPU and may round
//! differently, and results must be bit-identical on every node of a cluster.

use std::f64::consts::PI;
use std::sync::Arc;

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlannerScalar};

use crate::error::{Error, Result};
use crate::psd::Band;

/// Half-width of the raised-cosine band edges, in ln(spatial frequency).
pub const EDGE_HALF_WIDTH: f64 = 0.1;

fn edge(s: f64) -> f64 {
    if s <= -1.0 {
        0.0
    } else if s >= 1.0 {
        1.0
    } else {
        0.5 * (1.0 + (0.5 * PI * s).sin())
    }
}

/// Gain of the band-pass filter at spatial frequency `n` (cycles/m).
pub fn band_gain(band: &Band, n: f64) -> f64 {
    if n <= 0.0 {
        return 0.0;
    }
    let ln = n.ln();
    edge((ln - band.low().0.ln()) / EDGE_HALF_WIDTH)
        * edge((band.high().0.ln() - ln) / EDGE_HALF_WIDTH)
}

/// Removes the least-squares straight line from `values`.
pub fn detrend(values: &mut [f64]) {
    let n = values.len() as f64;
    if values.len() < 2 {
        return;
    }
    let mean_index = (n - 1.0) / 2.0;
    let mean = values.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in values.iter().enumerate() {
        let d = i as f64 - mean_index;
        sxy += d * (v - mean);
        sxx += d * d;
    }
    let slope = sxy / sxx;
    for (i, v) in values.iter_mut().enumerate() {
        *v -= mean + slope * (i as f64 - mean_index);
    }
}

/// Band-passed copies of `values` (sampled at `dx_m`) for each band, sharing one forward FFT
/// ([`BandPass`] made for this one record).
pub fn band_pass_many(values: &[f64], dx_m: f64, bands: &[Band]) -> Vec<Vec<f64>> {
    BandPass::new(values.len(), dx_m, bands)
        .filter(values)
        .to_vec()
}

/// The band-pass filter of the module doc for records of one length and sample spacing and a
/// set of bands: the FFT plans of the mirrored record, each band's gain per bin and the
/// buffers, made once. A run that measures the same route again and again (every inspection)
/// keeps one: planning (twiddle factors), the gains (a logarithm and up to two sines per bin
/// and band) and the buffers are then paid once, and each record costs its FFTs alone. The
/// same operations on the same values as making them afresh, so the same bits.
pub struct BandPass {
    len: usize,
    dx_m: f64,
    bands: Vec<Band>,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    /// Per band, the gain of each bin k = 0..2n (frequency min(k, 2n - k)/(2n dx)).
    gains: Vec<Vec<f64>>,
    spectrum: Vec<Complex64>,
    filtered: Vec<Complex64>,
    scratch: Vec<Complex64>,
    line: Vec<f64>,
    /// The band-passed records, one per band.
    outputs: Vec<Vec<f64>>,
}

impl BandPass {
    /// The filter for records of `len` samples at `dx_m` into `bands`.
    pub fn new(len: usize, dx_m: f64, bands: &[Band]) -> BandPass {
        let points = 2 * len;
        let mut planner = FftPlannerScalar::new();
        let forward = planner.plan_fft_forward(points);
        let inverse = planner.plan_fft_inverse(points);
        let dn = 1.0 / (points as f64 * dx_m);
        let gains = bands
            .iter()
            .map(|band| {
                (0..points)
                    .map(|k| {
                        let bin = k.min(points - k) as f64;
                        band_gain(band, bin * dn)
                    })
                    .collect()
            })
            .collect();
        let scratch = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        BandPass {
            len,
            dx_m,
            bands: bands.to_vec(),
            forward,
            inverse,
            gains,
            spectrum: vec![Complex64::default(); points],
            filtered: vec![Complex64::default(); points],
            scratch: vec![Complex64::default(); scratch],
            line: vec![0.0; len],
            outputs: vec![vec![0.0; len]; bands.len()],
        }
    }

    /// The band-passed copies of `values`, one per band: detrended, mirrored, the spectrum
    /// times each band's gain, transformed back. A record of another length than the last
    /// makes the filter for its length first.
    pub fn filter(&mut self, values: &[f64]) -> &[Vec<f64>] {
        if values.len() != self.len {
            *self = BandPass::new(values.len(), self.dx_m, &self.bands);
        }
        let n = self.len;
        if n < 2 {
            self.outputs.iter_mut().for_each(|o| o.fill(0.0));
            return &self.outputs;
        }
        self.line.copy_from_slice(values);
        detrend(&mut self.line);
        let points = 2 * n;
        for (slot, &v) in self
            .spectrum
            .iter_mut()
            .zip(self.line.iter().chain(self.line.iter().rev()))
        {
            *slot = Complex64::new(v, 0.0);
        }
        // Scratch zeroed as a fresh `Fft::process` makes it.
        self.scratch.fill(Complex64::default());
        self.forward
            .process_with_scratch(&mut self.spectrum, &mut self.scratch);
        for (gains, output) in self.gains.iter().zip(&mut self.outputs) {
            for ((slot, &c), &gain) in self.filtered.iter_mut().zip(&self.spectrum).zip(gains) {
                *slot = c * gain;
            }
            self.scratch.fill(Complex64::default());
            self.inverse
                .process_with_scratch(&mut self.filtered, &mut self.scratch);
            for (out, c) in output.iter_mut().zip(&self.filtered[..n]) {
                *out = c.re / points as f64;
            }
        }
        &self.outputs
    }
}

/// Band-passed copy of `values` (sampled at `dx_m`).
pub fn band_pass(values: &[f64], dx_m: f64, band: &Band) -> Vec<f64> {
    band_pass_many(values, dx_m, std::slice::from_ref(band)).remove(0)
}

/// Isolated-defect limits on the D1 band-passed signal (mean to peak, m).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Limits {
    /// Alert limit (m); none = not counted.
    pub alert_m: Option<f64>,
    /// Intervention limit (m); none = not counted.
    pub intervention_m: Option<f64>,
}

/// Indices of one section of one channel (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionQuality {
    /// Section index from the profile's start.
    pub section: usize,
    /// Start (m).
    pub start_m: f64,
    /// End (m).
    pub end_m: f64,
    /// SD of the D1 band (3-25 m) signal (m).
    pub sd_d1_m: f64,
    /// SD of the D2 band (25-70 m) signal (m).
    pub sd_d2_m: f64,
    /// Largest |D1| (mean to peak, m).
    pub max_abs_d1_m: f64,
    /// Excursions of |D1| beyond the alert limit (0 when no limit is given).
    pub alert_exceedances: usize,
    /// Excursions of |D1| beyond the intervention limit (0 when no limit is given).
    pub intervention_exceedances: usize,
}

/// Standard deviation about the mean.
pub fn standard_deviation(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

/// Number of contiguous runs with |value| > limit.
pub fn excursions(values: &[f64], limit: Option<f64>) -> usize {
    let Some(limit) = limit else { return 0 };
    let mut count = 0;
    let mut inside = false;
    for v in values {
        let above = v.abs() > limit;
        if above && !inside {
            count += 1;
        }
        inside = above;
    }
    count
}

/// Sections of `section_m` from the first sample: [i S, (i+1) S). A last partial section is
/// kept when it is at least half a section long.
pub fn section_ranges(samples: usize, dx_m: f64, section_m: f64) -> Result<Vec<(usize, usize)>> {
    section_ranges_along(samples, dx_m, &[(0.0, section_m)])
}

/// Sections of their own length per stretch of the route (route segments with their own
/// `section_m`): `pieces` are (start m from the first sample, section length m) in increasing
/// order of start, the first's start not used (it starts at the first sample). Each stretch
/// is cut from its start into sections of its length, so section boundaries follow the
/// stretches'. Inside the route a stretch's short tail (under half its section) joins the
/// section before it, or is a section of its own when the stretch holds no other, so sections
/// cover every stretch to its end; at the route's end a short tail is left out as
/// [`section_ranges`] does (one piece is exactly that).
pub fn section_ranges_along(
    samples: usize,
    dx_m: f64,
    pieces: &[(f64, f64)],
) -> Result<Vec<(usize, usize)>> {
    let boundary = |x_m: f64| ((x_m / dx_m).round().max(0.0) as usize).min(samples);
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for (k, &(start_m, section_m)) in pieces.iter().enumerate() {
        if !(section_m.is_finite() && section_m >= 2.0 * dx_m) {
            return Err(Error::input(format!(
                "section_m {section_m}: sections must be at least two samples ({} m) long",
                2.0 * dx_m
            )));
        }
        let per_section = (section_m / dx_m).round() as usize;
        let from = if k == 0 { 0 } else { boundary(start_m) };
        let next = pieces.get(k + 1);
        let to = next.map_or(samples, |&(next_m, _)| boundary(next_m));
        let first_of_piece = ranges.len();
        let mut start = from;
        while start < to {
            let end = (start + per_section).min(to);
            if end - start >= per_section.div_ceil(2)
                || (next.is_some() && ranges.len() == first_of_piece)
            {
                ranges.push((start, end));
            } else if next.is_some() {
                ranges.last_mut().expect("a section of this piece").1 = end;
            }
            start = end;
        }
    }
    if ranges.is_empty() {
        let section_m = pieces.first().map_or(f64::NAN, |p| p.1);
        return Err(Error::input(format!(
            "section_m {section_m}: the profile ({} m) is shorter than half a section",
            (samples.saturating_sub(1)) as f64 * dx_m
        )));
    }
    Ok(ranges)
}

/// A route's sections: `section_m` from the start ([`section_ranges`]) with no `pieces`, each
/// piece's own length otherwise ([`section_ranges_along`]).
pub fn route_section_ranges(
    samples: usize,
    dx_m: f64,
    section_m: f64,
    pieces: &[(f64, f64)],
) -> Result<Vec<(usize, usize)>> {
    if pieces.is_empty() {
        section_ranges(samples, dx_m, section_m)
    } else {
        section_ranges_along(samples, dx_m, pieces)
    }
}

/// Quality indices of one channel over sections of `section_m`.
pub fn sections(
    values: &[f64],
    x0_m: f64,
    dx_m: f64,
    section_m: f64,
    limits: Limits,
) -> Result<Vec<SectionQuality>> {
    let ranges = section_ranges(values.len(), dx_m, section_m)?;
    Ok(sections_over(values, x0_m, dx_m, &ranges, limits))
}

/// Quality indices of one channel over the sample `ranges` of its sections.
pub fn sections_over(
    values: &[f64],
    x0_m: f64,
    dx_m: f64,
    ranges: &[(usize, usize)],
    limits: Limits,
) -> Vec<SectionQuality> {
    QualityMeter::new(values.len(), dx_m).sections_over(values, x0_m, ranges, limits)
}

/// The quality indices of records of one length and spacing (a route's, measured at every
/// inspection), the D1 and D2 filter kept between records ([`BandPass`]); the values of
/// [`sections_over`].
pub struct QualityMeter {
    dx_m: f64,
    filter: BandPass,
}

impl QualityMeter {
    /// The meter for records of `len` samples at `dx_m`.
    pub fn new(len: usize, dx_m: f64) -> QualityMeter {
        QualityMeter {
            dx_m,
            filter: BandPass::new(len, dx_m, &[Band::D1, Band::D2]),
        }
    }

    /// Quality indices of `values` (its first sample at `x0_m`) over the sample `ranges` of
    /// its sections.
    pub fn sections_over(
        &mut self,
        values: &[f64],
        x0_m: f64,
        ranges: &[(usize, usize)],
        limits: Limits,
    ) -> Vec<SectionQuality> {
        let dx_m = self.dx_m;
        let filtered = self.filter.filter(values);
        let (d1, d2) = (&filtered[0], &filtered[1]);
        ranges
            .iter()
            .enumerate()
            .map(|(section, &(a, b))| SectionQuality {
                section,
                start_m: x0_m + a as f64 * dx_m,
                end_m: x0_m + b as f64 * dx_m,
                sd_d1_m: standard_deviation(&d1[a..b]),
                sd_d2_m: standard_deviation(&d2[a..b]),
                max_abs_d1_m: d1[a..b].iter().fold(0.0, |m: f64, v| m.max(v.abs())),
                alert_exceedances: excursions(&d1[a..b], limits.alert_m),
                intervention_exceedances: excursions(&d1[a..b], limits.intervention_m),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(wavelength: f64, amplitude: f64, samples: usize, dx: f64) -> Vec<f64> {
        (0..samples)
            .map(|j| amplitude * (2.0 * PI * j as f64 * dx / wavelength).sin())
            .collect()
    }

    /// The band pass made afresh for one record, gains computed per bin (the function before
    /// its filter was kept): what a kept [`BandPass`] must reproduce.
    fn direct(values: &[f64], dx_m: f64, bands: &[Band]) -> Vec<Vec<f64>> {
        let n = values.len();
        let mut line = values.to_vec();
        detrend(&mut line);
        let points = 2 * n;
        let mut spectrum: Vec<Complex64> = line
            .iter()
            .chain(line.iter().rev())
            .map(|&v| Complex64::new(v, 0.0))
            .collect();
        let mut planner = FftPlannerScalar::new();
        planner.plan_fft_forward(points).process(&mut spectrum);
        let inverse = planner.plan_fft_inverse(points);
        let dn = 1.0 / (points as f64 * dx_m);
        bands
            .iter()
            .map(|band| {
                let mut filtered: Vec<Complex64> = spectrum
                    .iter()
                    .enumerate()
                    .map(|(k, &c)| c * band_gain(band, (k.min(points - k) as f64) * dn))
                    .collect();
                inverse.process(&mut filtered);
                filtered[..n].iter().map(|c| c.re / points as f64).collect()
            })
            .collect()
    }

    #[test]
    fn a_kept_filter_gives_the_bits_of_a_fresh_one_record_after_record() {
        let bits = |v: &[Vec<f64>]| {
            v.iter()
                .map(|b| b.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        let bands = [Band::D1, Band::D2];
        // 2 x 1001 points (7 x 11 x 13 x 2: mixed radices), then 2 x 1201, then 1001 again.
        let mut filter = BandPass::new(1001, 0.1, &bands);
        for (record, len) in [1001, 1001, 1201, 1001].into_iter().enumerate() {
            let values: Vec<f64> = (0..len)
                .map(|j| 1e-3 * (((j * 31 + record * 7) % 97) as f64 / 48.0 - 1.0))
                .collect();
            let kept = filter.filter(&values).to_vec();
            assert_eq!(bits(&kept), bits(&direct(&values, 0.1, &bands)), "{record}");
        }
        // The sections' indices through a kept meter are those of a fresh one.
        let values = sine(12.0, 2e-3, 3000, 0.1);
        let ranges = section_ranges(3000, 0.1, 50.0).unwrap();
        let mut meter = QualityMeter::new(3000, 0.1);
        meter.sections_over(
            &sine(30.0, 1e-3, 3000, 0.1),
            0.0,
            &ranges,
            Limits::default(),
        );
        assert_eq!(
            meter.sections_over(&values, 0.0, &ranges, Limits::default()),
            sections_over(&values, 0.0, 0.1, &ranges, Limits::default())
        );
    }

    #[test]
    fn gains_partition_the_spectrum_at_25_m() {
        for lambda in [20.0, 23.0, 25.0, 27.0, 30.0] {
            let n = 1.0 / lambda;
            let sum = band_gain(&Band::D1, n) + band_gain(&Band::D2, n);
            assert!((sum - 1.0).abs() < 1e-12, "{lambda}: {sum}");
        }
        assert!((band_gain(&Band::D1, 1.0 / 25.0) - 0.5).abs() < 1e-12);
        assert_eq!(band_gain(&Band::D1, 1.0 / 10.0), 1.0);
        assert_eq!(band_gain(&Band::D1, 1.0 / 50.0), 0.0);
    }

    #[test]
    fn a_sine_in_d1_keeps_its_sd_and_vanishes_from_d2() {
        // 10 m sine of amplitude 2 mm over 2000 m: SD = 2/sqrt(2) mm in D1, nothing in D2.
        let values = sine(10.0, 2e-3, 20_000, 0.1);
        let q = sections(&values, 0.0, 0.1, 200.0, Limits::default()).unwrap();
        assert_eq!(q.len(), 10);
        for s in &q[1..9] {
            assert!(
                (s.sd_d1_m / (2e-3 / 2f64.sqrt()) - 1.0).abs() < 1e-3,
                "{s:?}"
            );
            assert!(s.sd_d2_m < 1e-5, "{s:?}");
            assert!((s.max_abs_d1_m / 2e-3 - 1.0).abs() < 2e-3);
        }
    }

    #[test]
    fn excursions_count_runs_not_samples() {
        let values = [0.0, 2.0, 3.0, 0.0, -2.5, 0.0, 1.0];
        assert_eq!(excursions(&values, Some(1.5)), 2);
        assert_eq!(excursions(&values, None), 0);
    }

    #[test]
    fn sections_keep_a_long_enough_tail() {
        assert_eq!(section_ranges(2001, 0.1, 20.0).unwrap().len(), 10);
        assert_eq!(section_ranges(2101, 0.1, 20.0).unwrap().len(), 11);
        assert!(section_ranges(10, 0.1, 0.1).is_err());
    }

    #[test]
    fn sections_of_their_own_length_per_stretch_follow_its_boundaries() {
        // 0-400 m in 100 m sections, 400-448 m in 20 m (its 8 m tail joins the section
        // before), 448-1000 m in 200 m (the 152 m tail is kept, the route's end rule), at 0.1 m.
        let pieces = [(0.0, 100.0), (400.0, 20.0), (448.0, 200.0)];
        let ranges = section_ranges_along(10_001, 0.1, &pieces).unwrap();
        let metres: Vec<(f64, f64)> = ranges
            .iter()
            .map(|&(a, b)| (a as f64 * 0.1, b as f64 * 0.1))
            .collect();
        let expected = [
            (0.0, 100.0),
            (100.0, 200.0),
            (200.0, 300.0),
            (300.0, 400.0),
            (400.0, 420.0),
            (420.0, 448.0),
            (448.0, 648.0),
            (648.0, 848.0),
            (848.0, 1000.1),
        ];
        assert_eq!(metres.len(), expected.len(), "{metres:?}");
        for ((a, b), (c, d)) in metres.iter().zip(expected) {
            assert!((a - c).abs() < 1e-9 && (b - d).abs() < 1e-9, "{metres:?}");
        }
        // Contiguous: every sample of the route up to its last section's end is in one.
        assert!(ranges.windows(2).all(|w| w[0].1 == w[1].0));
        // One piece is the route's sections; a stretch shorter than half its section is one.
        assert_eq!(
            section_ranges_along(2101, 0.1, &[(0.0, 20.0)]).unwrap(),
            section_ranges(2101, 0.1, 20.0).unwrap()
        );
        let short =
            section_ranges_along(2001, 0.1, &[(0.0, 100.0), (100.0, 300.0), (130.0, 100.0)])
                .unwrap();
        assert_eq!(short, vec![(0, 1000), (1000, 1300), (1300, 2001)]);
    }
}
