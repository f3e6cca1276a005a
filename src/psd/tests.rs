use super::*;
use std::f64::consts::PI;

/// Independent check of a band integral: trapezoid rule on a fine logarithmic grid, using only
/// `density` (not the closed forms or the adaptive quadrature under test).
fn trapezoid_variance(psd: &Psd, band: &Band) -> f64 {
    let points = 200_000;
    let (a, b) = (band.low().0.ln(), band.high().0.ln());
    let h = (b - a) / points as f64;
    let value = |i: usize| {
        let n = (a + i as f64 * h).exp();
        psd.density(CyclesPerMetre(n)) * n
    };
    let inner: f64 = (1..points).map(value).sum();
    h * (inner + 0.5 * (value(0) + value(points)))
}

#[test]
fn every_builtin_band_integral_matches_independent_quadrature() {
    let bands = [
        Band::new(1.0, 70.0).unwrap(),
        Band::D1,
        Band::D2,
        Band::new(0.5, 3.0).unwrap(),
    ];
    for entry in catalogue() {
        for band in &bands {
            let exact = entry.psd.band_variance(band);
            let reference = trapezoid_variance(&entry.psd, band);
            let error = (exact - reference).abs() / reference;
            assert!(
                error < 1e-6,
                "{} over {band}: {exact:e} vs {reference:e} ({error:e})",
                entry.name
            );
        }
    }
}

#[test]
fn fra_density_in_both_units_follows_the_printed_formula() {
    // FRA class 4 vertical at Omega = 1 rad/m, written out from docs/irregularities.md §4.
    let omega: f64 = 1.0;
    let wc: f64 = 0.8245;
    let per_rad_cm2 = 0.25 * 0.5376 * wc * wc / (omega * omega * (omega * omega + wc * wc));
    let per_rad_m2 = 1e-4 * per_rad_cm2;
    let psd = builtin("fra-4-vertical").unwrap();
    let n = CyclesPerMetre::from(RadPerMetre(omega));
    assert!((psd.density_per_rad(n) - per_rad_m2).abs() < 1e-15 * per_rad_m2.max(1.0));
    assert!((psd.density(n) - 2.0 * PI * per_rad_m2).abs() / per_rad_m2 < 1e-12);
}

#[test]
fn hunt_vertical_follows_equation_2_22() {
    let lambda: f64 = 10.0;
    let per_wavelength = (0.448 * lambda * lambda / (1.0 + 1.71e-5 * lambda.powf(7.5))
        + 0.063 * lambda.powf(1.317))
        * 1e-8;
    let psd = builtin("hunt-vertical").unwrap();
    let value = psd.density(CyclesPerMetre::from_wavelength_m(lambda));
    assert!((value - lambda * lambda * per_wavelength).abs() / value < 1e-12);
}

#[test]
fn china_segments_join_within_half_a_percent() {
    for psd in [china_vertical(), china_alignment()] {
        for (i, &b) in psd.breakpoints_cycles_per_m.iter().enumerate() {
            let left = psd.coefficients_m2_per_cycle_per_m[i] * b.powf(-psd.exponents[i]);
            let right = psd.coefficients_m2_per_cycle_per_m[i + 1] * b.powf(-psd.exponents[i + 1]);
            assert!(
                (left / right - 1.0).abs() < 0.005,
                "breakpoint {b}: {left} vs {right}"
            );
        }
    }
}

#[test]
fn hunt_lateral_cap_gives_two_mm_from_one_metre() {
    let cap = hunt_lateral_cap_m(&HuntLateral::default(), 1.0, 2e-3);
    assert!(cap > 25.0 && cap < 40.0, "cap {cap}");
    let band = Band::new(1.0, cap).unwrap();
    let rms = builtin("hunt-lateral").unwrap().band_rms_m(&band);
    assert!((rms - 2e-3).abs() < 1e-9, "rms {rms}");
}

#[test]
fn sncf_variance_is_the_closed_form() {
    let psd = builtin("sncf-good").unwrap();
    let (a, n0): (f64, f64) = (0.509 * 308e-6, 0.0489);
    let (n1, n2): (f64, f64) = (1.0 / 40.0, 1.0 / 2.0);
    let expected = a * n0 / 2.0 * ((1.0 + n1 / n0).powi(-2) - (1.0 + n2 / n0).powi(-2));
    let got = psd.band_variance(&Band::new(2.0, 40.0).unwrap());
    assert!((got - expected).abs() / expected < 1e-12);
}

#[test]
fn tabulated_power_law_integrates_exactly() {
    // S = 1e-6 n^-3 sampled at three points; integral over [0.1, 1] = 1e-6 (0.1^-2 - 1)/2.
    let n = vec![0.05, 0.3, 2.0];
    let s: Vec<f64> = n.iter().map(|v: &f64| 1e-6 * v.powi(-3)).collect();
    let psd = tabulated(n, s, "test").unwrap();
    let got = psd.variance_between(CyclesPerMetre(0.1), CyclesPerMetre(1.0));
    let expected = 1e-6 * (0.1f64.powi(-2) - 1.0) / 2.0;
    assert!((got - expected).abs() / expected < 1e-12);
    assert_eq!(psd.density(CyclesPerMetre(3.0)), 0.0);
}

#[test]
fn toml_round_trip_and_errors() {
    for name in [
        "hunt-vertical",
        "hunt-lateral",
        "fra-2-alignment",
        "german-high-vertical",
        "china-vertical",
        "sncf-poor",
    ] {
        let psd = builtin(name).unwrap();
        let text = to_toml(&psd).unwrap();
        assert_eq!(from_toml(&text, name).unwrap(), psd, "{text}");
    }
    let unknown = from_toml(
        "family = \"fra\"\na_cm2_rad_per_m = 1\nbogus = 2\n",
        "f.toml",
    );
    assert!(unknown.unwrap_err().to_string().contains("bogus"));
    let missing = from_toml("a_cm2_rad_per_m = 1\n", "f.toml");
    assert!(missing.unwrap_err().to_string().contains("family"));
    let negative = from_toml("family = \"fra\"\na_cm2_rad_per_m = -1\n", "f.toml");
    let message = negative.unwrap_err().to_string();
    assert!(
        message.contains("a_cm2_rad_per_m") && message.contains("positive"),
        "{message}"
    );
    let with_fit = "family = \"german\"\na_m2_rad_per_m = 1e-6\n[fit]\npoints = 3\n";
    assert!(from_toml(with_fit, "f.toml").is_ok());
}

#[test]
fn band_parsing_rejects_bad_bands() {
    assert!(Band::parse("1:70").is_ok());
    for bad in ["70:1", "5:5", "-1:3", "x:3", "3"] {
        assert!(Band::parse(bad).is_err(), "{bad}");
    }
}
