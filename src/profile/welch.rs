//! Welch estimate of the one-sided PSD of a profile (Welch 1967): the record is cut into
//! overlapping segments, each detrended (least-squares line) and windowed, and their
//! periodograms averaged. Scaling: S_n(n_k) = 2 dx |X_k|^2 / sum(w^2) in m^2/(cycle/m) for
//! 0 < k < M/2 (the DC and Nyquist bins are not reported), so that the integral of the estimate
//! equals the variance of the windowed data.

use std::f64::consts::PI;

use rustfft::FftPlannerScalar;
use rustfft::num_complex::Complex64;

use super::quality::detrend;
use crate::error::{Error, Result};

/// Segment window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Window {
    /// Hann window (the default).
    #[default]
    Hann,
    /// Hamming window.
    Hamming,
    /// No taper.
    Rectangular,
}

impl Window {
    fn weight(self, j: usize, m: usize) -> f64 {
        let phase = 2.0 * PI * j as f64 / m as f64;
        match self {
            Window::Hann => 0.5 - 0.5 * phase.cos(),
            Window::Hamming => 0.54 - 0.46 * phase.cos(),
            Window::Rectangular => 1.0,
        }
    }
}

/// Welch options: segment length in samples, fractional overlap in [0, 1), window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WelchOptions {
    /// Samples per segment.
    pub segment_samples: usize,
    /// Fractional overlap of neighbouring segments, in [0, 1).
    pub overlap: f64,
    /// Taper of each segment.
    pub window: Window,
}

impl WelchOptions {
    /// Hann, 50 % overlap, and the longest power-of-two segment that still gives about eight
    /// segments, at least 64 and at most 2^16 samples (and never longer than the record).
    pub fn default_for(samples: usize) -> Self {
        let target = (samples / 4).clamp(64, 1 << 16);
        let mut segment = 1usize << (usize::BITS - 1 - target.leading_zeros());
        segment = segment.min(samples);
        WelchOptions {
            segment_samples: segment,
            overlap: 0.5,
            window: Window::Hann,
        }
    }
}

/// A PSD estimate: spatial frequencies (cycles/m), one-sided densities (m^2/(cycle/m)) and
/// the number of segments averaged.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Spatial frequencies (cycles/m).
    pub cycles_per_m: Vec<f64>,
    /// One-sided densities (m^2/(cycle/m)).
    pub density_m2_per_cycle_per_m: Vec<f64>,
    /// Segments averaged.
    pub segments: usize,
}

/// Welch estimate of the PSD of `values` sampled at `dx_m`.
pub fn welch(values: &[f64], dx_m: f64, options: WelchOptions) -> Result<Estimate> {
    let m = options.segment_samples;
    if m < 8 || m > values.len() {
        return Err(Error::input(format!(
            "Welch segment of {m} samples: needs at least 8 samples and at most the record length ({})",
            values.len()
        )));
    }
    if !(0.0..0.95).contains(&options.overlap) {
        return Err(Error::input(format!(
            "overlap {}: allowed 0 to 0.95",
            options.overlap
        )));
    }
    let step = ((m as f64) * (1.0 - options.overlap)).round().max(1.0) as usize;
    let weights: Vec<f64> = (0..m).map(|j| options.window.weight(j, m)).collect();
    let power: f64 = weights.iter().map(|w| w * w).sum();
    let fft = FftPlannerScalar::new().plan_fft_forward(m);
    let bins = m / 2;
    let mut sum = vec![0.0; bins];
    let mut buffer = vec![Complex64::new(0.0, 0.0); m];
    let mut segment = vec![0.0; m];
    let mut segments = 0;
    let mut start = 0;
    while start + m <= values.len() {
        segment.copy_from_slice(&values[start..start + m]);
        detrend(&mut segment);
        for ((b, s), w) in buffer.iter_mut().zip(&segment).zip(&weights) {
            *b = Complex64::new(s * w, 0.0);
        }
        fft.process(&mut buffer);
        for (k, total) in sum.iter_mut().enumerate().skip(1) {
            *total += buffer[k].norm_sqr();
        }
        segments += 1;
        start += step;
    }
    let scale = 2.0 * dx_m / (power * segments as f64);
    Ok(Estimate {
        cycles_per_m: (1..bins).map(|k| k as f64 / (m as f64 * dx_m)).collect(),
        density_m2_per_cycle_per_m: sum[1..].iter().map(|s| s * scale).collect(),
        segments,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_puts_its_variance_in_its_bin() {
        // A 12.8 m sine of amplitude a: the integrated estimate equals a^2/2.
        let (dx, a) = (0.1, 3e-3);
        let values: Vec<f64> = (0..40_960)
            .map(|j| a * (2.0 * PI * j as f64 * dx / 12.8).sin())
            .collect();
        let estimate = welch(&values, dx, WelchOptions::default_for(values.len())).unwrap();
        let dn = estimate.cycles_per_m[0];
        let total: f64 = estimate.density_m2_per_cycle_per_m.iter().sum::<f64>() * dn;
        assert!((total / (a * a / 2.0) - 1.0).abs() < 0.01, "{total}");
        let peak = estimate
            .density_m2_per_cycle_per_m
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(y.1))
            .unwrap()
            .0;
        assert!((1.0 / estimate.cycles_per_m[peak] - 12.8).abs() < 0.1);
    }

    #[test]
    fn bad_segments_are_rejected() {
        let values = vec![0.0; 100];
        let mut options = WelchOptions::default_for(100);
        options.segment_samples = 200;
        assert!(welch(&values, 0.1, options).is_err());
    }
}
