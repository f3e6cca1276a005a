//! The fast path's transforms between the rail modes and the window sleepers, by FFT.
//!
//! The N window sleepers are equally spaced: θ_n = θ_0 + nπ/N with θ = πs/L, so
//! Z_k(s_n) = A sin(kθ_0 + 2πkn/M) with M = 2N, and e^{2πikn/M} depends on k only modulo M.
//! Hence, with r_k = e^{ikθ_0} and one complex DFT of length M (the e^{+2πi} direction):
//!
//! * rail at the sleepers: z_r(s_n) = A Im Σ_m c_m e^{2πimn/M}, c_m = Σ_{k ≡ m (mod M)} q_k r_k;
//! * pad forces on the modes: Σ_n R_n Z_k(s_n) = A Im(r_k D_{k mod M}), D_m = Σ_n R_n e^{2πimn/M}.
//!
//! Both are the same sums as the shape table of [`super::kernels`] (the reference path),
//! regrouped: O(K + M log M) per step instead of O(K N), so the cost of a mode is a few
//! multiply-adds and the modes per bay no longer set the cost of the step.

use std::sync::Arc;

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// A planned length-M DFT (e^{+2πimn/M}) of the window, M = 2 × bays.
#[derive(Clone)]
pub(super) struct SleeperTransform {
    fft: Arc<dyn Fft<f64>>,
    /// sqrt(2/(mL)) of the modes.
    amplitude: f64,
}

impl std::fmt::Debug for SleeperTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SleeperTransform")
            .field("length", &self.fft.len())
            .field("amplitude", &self.amplitude)
            .finish()
    }
}

/// Work space of one pass: the DFT buffer and scratch, and r_k = e^{ikθ_0} of this step.
pub(super) struct Spectrum {
    buffer: Vec<Complex64>,
    scratch: Vec<Complex64>,
    rotation: Vec<Complex64>,
}

/// The runs of modes that fall on consecutive DFT bins: (first mode index, first bin, length)
/// for mode k + 1 on bin (k + 1) mod `m`, k = 0..`modes`, each run up to the end of the bins.
/// The sums over a bin keep their order (k ascending) without a wrap test per mode.
fn folds(modes: usize, m: usize) -> impl Iterator<Item = (usize, usize, usize)> {
    let mut k = 0;
    let mut bin = 1 % m;
    std::iter::from_fn(move || {
        if k >= modes {
            return None;
        }
        let len = (m - bin).min(modes - k);
        let run = (k, bin, len);
        k += len;
        bin = 0;
        Some(run)
    })
}

/// r_k = s^k, k = 1..=`out.len()`, for a unit `s` = e^{iθ₀}, on four independent chains
/// r_{k+4} = r_k s⁴ so that the complex products do not wait on one another (one chain of K
/// products was the transform's largest cost). Each r_k is a product of at most k/4 + 3
/// factors (k before), so the rounding drifts less, not more.
#[inline]
fn rotations(s: Complex64, out: &mut [Complex64]) {
    let (mut a, mut b) = (s, s * s);
    let (mut c, mut d) = (b * s, b * b);
    let stride = d;
    let mut blocks = out.chunks_exact_mut(4);
    for block in &mut blocks {
        block[0] = a;
        block[1] = b;
        block[2] = c;
        block[3] = d;
        a *= stride;
        b *= stride;
        c *= stride;
        d *= stride;
    }
    for (r, value) in blocks.into_remainder().iter_mut().zip([a, b, c]) {
        *r = value;
    }
}

impl SleeperTransform {
    pub(super) fn new(bays: usize, amplitude: f64) -> SleeperTransform {
        SleeperTransform {
            fft: FftPlanner::new().plan_fft_inverse(2 * bays),
            amplitude,
        }
    }

    /// Buffers for `modes` modes.
    pub(super) fn spectrum(&self, modes: usize) -> Spectrum {
        Spectrum {
            buffer: vec![Complex64::default(); self.fft.len()],
            scratch: vec![Complex64::default(); self.fft.get_inplace_scratch_len()],
            rotation: vec![Complex64::default(); modes],
        }
    }

    /// z_r(s_n) = Σ_k q_k Z_k(s_n) at the `rail.len()` sleepers from θ_0 (`sin0`, `cos0`); keeps
    /// r_k for [`Self::pads_on_modes`] of the same step.
    pub(super) fn rail_at_sleepers(
        &self,
        spectrum: &mut Spectrum,
        sin0: f64,
        cos0: f64,
        q: &[f64],
        rail: &mut [f64],
    ) {
        let m = spectrum.buffer.len();
        rotations(Complex64::new(cos0, sin0), &mut spectrum.rotation);
        spectrum.buffer.fill(Complex64::default());
        for (k, bin, len) in folds(q.len().min(spectrum.rotation.len()), m) {
            for ((c, r), &qk) in spectrum.buffer[bin..bin + len]
                .iter_mut()
                .zip(&spectrum.rotation[k..k + len])
                .zip(&q[k..k + len])
            {
                *c += r * qk;
            }
        }
        self.fft
            .process_with_scratch(&mut spectrum.buffer, &mut spectrum.scratch);
        for (z, c) in rail.iter_mut().zip(&spectrum.buffer) {
            *z = self.amplitude * c.im;
        }
    }

    /// `force[k] -= Σ_n pad[n] Z_k(s_n)` with the r_k of the last [`Self::rail_at_sleepers`].
    pub(super) fn pads_on_modes(&self, spectrum: &mut Spectrum, pad: &[f64], force: &mut [f64]) {
        let m = spectrum.buffer.len();
        spectrum.buffer.fill(Complex64::default());
        for (b, &p) in spectrum.buffer.iter_mut().zip(pad) {
            b.re = p;
        }
        self.fft
            .process_with_scratch(&mut spectrum.buffer, &mut spectrum.scratch);
        for (k, bin, len) in folds(force.len().min(spectrum.rotation.len()), m) {
            for ((f, r), d) in force[k..k + len]
                .iter_mut()
                .zip(&spectrum.rotation[k..k + len])
                .zip(&spectrum.buffer[bin..bin + len])
            {
                *f -= self.amplitude * (r.re * d.im + r.im * d.re);
            }
        }
    }
}
