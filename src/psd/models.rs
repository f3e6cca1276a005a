//! The PSD families. Each one documents its equation and source; parameters are public and
//! serialisable so a user can write the same family with other values in a TOML file.
//! Densities are one-sided; `density` returns S_n in m^2/(cycle/m).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::quadrature::integrate_log;
use super::units::CyclesPerMetre;

/// Hunt's fitted vertical PSD (Hunt 1986 eq. 2.22, Fig 2.11), a density per metre of
/// wavelength:
/// S_lambda = scale [gain_h lambda^2 / (1 + knee lambda^p) + gain_t lambda^q]  (m^2/m),
/// with Hunt's values 0.448, 1.71e-5, p = 7.5 [M: OCR "X75"], 0.063, q = 1.317, scale 1e-8.
/// It fits only the random part of BR recording-car profiles; rail-length peaks are defects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HuntVertical {
    /// Gain of the rail-length hump term (0.448).
    pub hump_gain: f64,
    /// Knee coefficient of the hump term (1.71e-5, in m^-p).
    pub hump_knee: f64,
    /// Exponent p of the hump knee (7.5).
    pub hump_exponent: f64,
    /// Gain of the long-wave trend term (0.063).
    pub trend_gain: f64,
    /// Exponent q of the trend term (1.317).
    pub trend_exponent: f64,
    /// Overall scale of S_lambda (1e-8 m^2/m).
    pub scale_m2_per_m: f64,
}

impl Default for HuntVertical {
    fn default() -> Self {
        HuntVertical {
            hump_gain: 0.448,
            hump_knee: 1.71e-5,
            hump_exponent: 7.5,
            trend_gain: 0.063,
            trend_exponent: 1.317,
            scale_m2_per_m: 1e-8,
        }
    }
}

impl HuntVertical {
    fn density(&self, n: CyclesPerMetre) -> f64 {
        let lambda = n.wavelength_m();
        let per_wavelength = self.scale_m2_per_m
            * (self.hump_gain * lambda * lambda
                / (1.0 + self.hump_knee * lambda.powf(self.hump_exponent))
                + self.trend_gain * lambda.powf(self.trend_exponent));
        lambda * lambda * per_wavelength
    }
}

/// Hunt's lateral PSD (Hunt 1986, after eq. 2.26), reference reading B [L-M]:
/// G_lambda = [long_gain lambda^8 / (1 + (lambda/knee)^6) + mid_gain lambda^r + floor] lambda^2 scale
/// (m^2/m) with 3e-9, knee 25 m, 12, r = 0.9, 54, scale 1e-12. Above 25 m S_n grows like
/// lambda^6, so the band must be capped: see [`hunt_lateral_cap_m`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HuntLateral {
    /// Gain of the long-wave term (3e-9).
    pub long_gain: f64,
    /// Knee wavelength of the long-wave term (25 m).
    pub long_knee_m: f64,
    /// Gain of the mid-wave term (12).
    pub mid_gain: f64,
    /// Exponent r of the mid-wave term (0.9).
    pub mid_exponent: f64,
    /// Constant floor of the bracket (54).
    pub floor_gain: f64,
    /// Overall scale of G_lambda (1e-12 m^2/m).
    pub scale_m2_per_m: f64,
}

impl Default for HuntLateral {
    fn default() -> Self {
        HuntLateral {
            long_gain: 3e-9,
            long_knee_m: 25.0,
            mid_gain: 12.0,
            mid_exponent: 0.9,
            floor_gain: 54.0,
            scale_m2_per_m: 1e-12,
        }
    }
}

impl HuntLateral {
    fn density(&self, n: CyclesPerMetre) -> f64 {
        let lambda = n.wavelength_m();
        let bracket = self.long_gain * lambda.powi(8) / (1.0 + (lambda / self.long_knee_m).powi(6))
            + self.mid_gain * lambda.powf(self.mid_exponent)
            + self.floor_gain;
        let per_wavelength = bracket * lambda * lambda * self.scale_m2_per_m;
        lambda * lambda * per_wavelength
    }
}

/// FRA track classes (Hamid & Yang 1981; Garg & Dukkipati 1984), vertical profile or
/// alignment: S_Omega = k A Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)) in cm^2/(rad/m), one-sided,
/// A in cm^2 rad/m, k = 0.25 customary (sources quote 0.25-1; a parameter). Valid 1.524-304.8 m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fra {
    /// Roughness parameter A of the track class (cm^2 rad/m).
    pub a_cm2_rad_per_m: f64,
    /// Critical wavenumber Omega_c (rad/m; 0.8245 for the FRA classes).
    #[serde(default = "fra_omega_c")]
    pub omega_c_rad_per_m: f64,
    /// Safety factor k (0.25 customary; sources quote 0.25-1).
    #[serde(default = "fra_k")]
    pub k: f64,
}

fn fra_omega_c() -> f64 {
    0.8245
}

fn fra_k() -> f64 {
    0.25
}

/// FRA A_v (vertical profile) for classes 1-6, cm^2 rad/m.
pub const FRA_VERTICAL_A: [f64; 6] = [1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339];
/// FRA A_a (alignment) for classes 1-6, cm^2 rad/m.
pub const FRA_ALIGNMENT_A: [f64; 6] = [3.3634, 1.2107, 0.4128, 0.3027, 0.0762, 0.0339];

impl Fra {
    /// Density in m^2/(rad/m).
    fn density_rad(&self, omega: f64) -> f64 {
        let wc2 = self.omega_c_rad_per_m * self.omega_c_rad_per_m;
        1e-4 * self.k * self.a_cm2_rad_per_m * wc2 / (omega * omega * (omega * omega + wc2))
    }

    /// Exact variance between two angular wavenumbers:
    /// k A' [-1/Omega - atan(Omega/Omega_c)/Omega_c] evaluated between the limits.
    fn variance_rad(&self, low: f64, high: f64) -> f64 {
        let wc = self.omega_c_rad_per_m;
        let primitive = |w: f64| -1.0 / w - (w / wc).atan() / wc;
        1e-4 * self.k * self.a_cm2_rad_per_m * (primitive(high) - primitive(low))
    }
}

/// ORE/ERRI B176 ("German") low/high disturbance spectra, vertical or alignment:
/// S_Omega = A Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)) in m^2/(rad/m), A in m rad.
/// Treated as one-sided (docs/irregularities.md §5: sidedness disputed, a factor 2 in variance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct German {
    /// Roughness parameter A (m rad): low or high disturbance.
    pub a_m2_rad_per_m: f64,
    /// Critical wavenumber Omega_c (rad/m).
    #[serde(default = "german_omega_c")]
    pub omega_c_rad_per_m: f64,
    /// Long-wave wavenumber Omega_r (rad/m).
    #[serde(default = "german_omega_r")]
    pub omega_r_rad_per_m: f64,
}

fn german_omega_c() -> f64 {
    0.8246
}

fn german_omega_r() -> f64 {
    0.0206
}

impl German {
    fn density_rad(&self, omega: f64) -> f64 {
        let wc2 = self.omega_c_rad_per_m.powi(2);
        let wr2 = self.omega_r_rad_per_m.powi(2);
        let w2 = omega * omega;
        self.a_m2_rad_per_m * wc2 / ((w2 + wr2) * (w2 + wc2))
    }

    /// Exact variance by partial fractions:
    /// A Omega_c^2/(Omega_c^2 - Omega_r^2) [atan(Omega/Omega_r)/Omega_r - atan(Omega/Omega_c)/Omega_c].
    fn variance_rad(&self, low: f64, high: f64) -> f64 {
        let (wc, wr) = (self.omega_c_rad_per_m, self.omega_r_rad_per_m);
        let factor = self.a_m2_rad_per_m * wc * wc / (wc * wc - wr * wr);
        let primitive = |w: f64| (w / wr).atan() / wr - (w / wc).atan() / wc;
        factor * (primitive(high) - primitive(low))
    }
}

/// Piecewise power law S_n = c_i n^(-k_i) between breakpoints (China TB/T 3352-2014 form).
/// `breakpoints_cycles_per_m` has one entry fewer than the segments; coefficients are in
/// m^2/(cycle/m) at n = 1 cycle/m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiecewisePower {
    /// Spatial frequencies where the power law changes (cycles/m), increasing.
    pub breakpoints_cycles_per_m: Vec<f64>,
    /// Coefficient c_i of each segment: S_n at n = 1 cycle/m (m^2/(cycle/m)).
    pub coefficients_m2_per_cycle_per_m: Vec<f64>,
    /// Exponent k_i of each segment (S_n = c_i n^(-k_i)).
    pub exponents: Vec<f64>,
}

impl PiecewisePower {
    /// A China TB/T 3352-2014 channel from the standard's (A in mm^2/(1/m), k) pairs.
    fn china(breakpoints: &[f64], segments: &[(f64, f64)]) -> Self {
        PiecewisePower {
            breakpoints_cycles_per_m: breakpoints.to_vec(),
            coefficients_m2_per_cycle_per_m: segments.iter().map(|(a, _)| 1e-6 * a).collect(),
            exponents: segments.iter().map(|(_, k)| *k).collect(),
        }
    }

    fn segment(&self, n: f64) -> usize {
        self.breakpoints_cycles_per_m.partition_point(|&b| b <= n)
    }

    fn density(&self, n: f64) -> f64 {
        let i = self.segment(n);
        self.coefficients_m2_per_cycle_per_m[i] * n.powf(-self.exponents[i])
    }

    /// Exact integral segment by segment: c n^(1-k)/(1-k), or c ln n for k = 1.
    fn variance(&self, low: f64, high: f64) -> f64 {
        let mut edges = vec![low];
        edges.extend(
            self.breakpoints_cycles_per_m
                .iter()
                .copied()
                .filter(|&b| b > low && b < high),
        );
        edges.push(high);
        edges
            .windows(2)
            .map(|pair| {
                let (a, b) = (pair[0], pair[1]);
                let i = self.segment(0.5 * (a + b));
                let (c, k) = (self.coefficients_m2_per_cycle_per_m[i], self.exponents[i]);
                if (k - 1.0).abs() < 1e-12 {
                    c * (b / a).ln()
                } else {
                    c * (b.powf(1.0 - k) - a.powf(1.0 - k)) / (1.0 - k)
                }
            })
            .sum()
    }
}

/// SNCF good/poor track (via TTB-2D, Cantero 2022, citing Berawi's thesis) [M]:
/// S_n = A / (1 + n/n0)^3, n0 = 0.0489 cycles/m, A = 0.509 or 1.790 times 308e-6 m^2/(cycle/m)
/// (TTB-2D labels it m^3, read as m^2/(cycle/m)). Intended for 2-40 m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sncf {
    /// Level A (m^2/(cycle/m)): 0.509 or 1.790 times 308e-6 for good or poor track.
    pub a_m2_per_cycle_per_m: f64,
    /// Corner frequency n0 (cycles/m; 0.0489).
    #[serde(default = "sncf_n0")]
    pub n0_cycles_per_m: f64,
}

fn sncf_n0() -> f64 {
    0.0489
}

impl Sncf {
    fn density(&self, n: f64) -> f64 {
        self.a_m2_per_cycle_per_m / (1.0 + n / self.n0_cycles_per_m).powi(3)
    }

    /// Exact: -A n0 / (2 (1 + n/n0)^2) between the limits.
    fn variance(&self, low: f64, high: f64) -> f64 {
        let n0 = self.n0_cycles_per_m;
        let primitive = |n: f64| -self.a_m2_per_cycle_per_m * n0 / (2.0 * (1.0 + n / n0).powi(2));
        primitive(high) - primitive(low)
    }
}

/// A tabulated PSD: points (n, S_n) with log-log interpolation (a power law between points),
/// zero outside the table. Integrated exactly segment by segment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tabulated {
    /// Spatial frequencies of the points (cycles/m), increasing.
    pub cycles_per_m: Vec<f64>,
    /// One-sided density at each point (m^2/(cycle/m)).
    pub density_m2_per_cycle_per_m: Vec<f64>,
}

impl Tabulated {
    fn density(&self, n: f64) -> f64 {
        let x = &self.cycles_per_m;
        if n < x[0] || n > x[x.len() - 1] {
            return 0.0;
        }
        let i = x.partition_point(|&v| v <= n).clamp(1, x.len() - 1);
        let (n0, n1) = (x[i - 1], x[i]);
        let (s0, s1) = (
            self.density_m2_per_cycle_per_m[i - 1],
            self.density_m2_per_cycle_per_m[i],
        );
        let slope = (s1 / s0).ln() / (n1 / n0).ln();
        s0 * (n / n0).powf(slope)
    }

    fn variance(&self, low: f64, high: f64) -> f64 {
        let x = &self.cycles_per_m;
        let s = &self.density_m2_per_cycle_per_m;
        let mut total = 0.0;
        for i in 1..x.len() {
            let a = x[i - 1].max(low);
            let b = x[i].min(high);
            if b <= a {
                continue;
            }
            let slope = (s[i] / s[i - 1]).ln() / (x[i] / x[i - 1]).ln();
            let c = s[i - 1] / x[i - 1].powf(slope);
            let e = slope + 1.0;
            total += if e.abs() < 1e-12 {
                c * (b / a).ln()
            } else {
                c * (b.powf(e) - a.powf(e)) / e
            };
        }
        total
    }
}

/// Any PSD trackdet can synthesise from. One-sided; S_n in m^2/(cycle/m).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Psd {
    /// Hunt's fitted vertical PSD.
    HuntVertical(HuntVertical),
    /// Hunt's lateral PSD.
    HuntLateral(HuntLateral),
    /// An FRA track class.
    Fra(Fra),
    /// The ORE/ERRI B176 low or high disturbance spectrum.
    German(German),
    /// A piecewise power law (China TB/T 3352 form).
    PiecewisePower(PiecewisePower),
    /// The SNCF good or poor track spectrum.
    Sncf(Sncf),
    /// A tabulated PSD (from a CSV file).
    Tabulated(Tabulated),
}

impl Psd {
    /// One-sided density S_n(n) in m^2/(cycle/m).
    pub fn density(&self, n: CyclesPerMetre) -> f64 {
        match self {
            Psd::HuntVertical(p) => p.density(n),
            Psd::HuntLateral(p) => p.density(n),
            Psd::Fra(p) => 2.0 * PI * p.density_rad(2.0 * PI * n.0),
            Psd::German(p) => 2.0 * PI * p.density_rad(2.0 * PI * n.0),
            Psd::PiecewisePower(p) => p.density(n.0),
            Psd::Sncf(p) => p.density(n.0),
            Psd::Tabulated(p) => p.density(n.0),
        }
    }

    /// One-sided density S_Omega in m^2/(rad/m) at the same wavenumber: S_n / (2 pi).
    pub fn density_per_rad(&self, n: CyclesPerMetre) -> f64 {
        self.density(n) / (2.0 * PI)
    }

    /// Variance (m^2) of the irregularity between two spatial frequencies: closed form where
    /// the family has one, adaptive Simpson quadrature in ln n (relative tolerance 1e-10) else.
    pub fn variance_between(&self, low: CyclesPerMetre, high: CyclesPerMetre) -> f64 {
        let (low, high) = (low.0, high.0);
        if high <= low {
            return 0.0;
        }
        match self {
            Psd::Fra(p) => p.variance_rad(2.0 * PI * low, 2.0 * PI * high),
            Psd::German(p) => p.variance_rad(2.0 * PI * low, 2.0 * PI * high),
            Psd::PiecewisePower(p) => p.variance(low, high),
            Psd::Sncf(p) => p.variance(low, high),
            Psd::Tabulated(p) => p.variance(low, high),
            Psd::HuntVertical(_) | Psd::HuntLateral(_) => {
                integrate_log(|n| self.density(CyclesPerMetre(n)), low, high, 1e-10)
            }
        }
    }

    /// Variance (m^2) over a wavelength band.
    pub fn band_variance(&self, band: &super::Band) -> f64 {
        self.variance_between(band.low(), band.high())
    }

    /// RMS (m) over a wavelength band.
    pub fn band_rms_m(&self, band: &super::Band) -> f64 {
        self.band_variance(band).sqrt()
    }

    /// Family name as written in PSD files.
    pub fn family(&self) -> &'static str {
        match self {
            Psd::HuntVertical(_) => "hunt-vertical",
            Psd::HuntLateral(_) => "hunt-lateral",
            Psd::Fra(_) => "fra",
            Psd::German(_) => "german",
            Psd::PiecewisePower(_) => "piecewise-power",
            Psd::Sncf(_) => "sncf",
            Psd::Tabulated(_) => "tabulated",
        }
    }
}

/// China TB/T 3352-2014 vertical (longitudinal level), ballastless high-speed track.
pub fn china_vertical() -> PiecewisePower {
    PiecewisePower::china(
        &[0.0187, 0.0474, 0.1533],
        &[
            (1.0544e-5, 3.3891),
            (3.5588e-3, 1.9271),
            (1.9784e-2, 1.3643),
            (3.9488e-4, 3.4516),
        ],
    )
}

/// China TB/T 3352-2014 alignment.
pub fn china_alignment() -> PiecewisePower {
    PiecewisePower::china(
        &[0.0450, 0.1234],
        &[
            (3.9513e-3, 1.8670),
            (1.1047e-2, 1.5354),
            (7.5633e-4, 2.8171),
        ],
    )
}

/// Longest wavelength at which Hunt's lateral PSD, integrated from `shortest_m`, reaches the
/// RMS `target_rms_m`. docs/irregularities.md §3's choice for Hunt's "2 mm rms" alignment [M]:
/// the thesis gives no band, and the variance of this spectrum grows without bound with the
/// longest wavelength, so the cap is derived from the RMS. Bisection in ln(lambda).
pub fn hunt_lateral_cap_m(psd: &HuntLateral, shortest_m: f64, target_rms_m: f64) -> f64 {
    let spectrum = Psd::HuntLateral(psd.clone());
    let rms = |longest: f64| {
        spectrum
            .variance_between(
                CyclesPerMetre::from_wavelength_m(longest),
                CyclesPerMetre::from_wavelength_m(shortest_m),
            )
            .sqrt()
    };
    let (mut low, mut high) = (shortest_m * 1.0001, 1e4);
    if rms(high) < target_rms_m {
        return f64::INFINITY;
    }
    for _ in 0..200 {
        let middle = (low * high).sqrt();
        if rms(middle) < target_rms_m {
            low = middle;
        } else {
            high = middle;
        }
        if high / low < 1.0 + 1e-12 {
            break;
        }
    }
    (low * high).sqrt()
}
