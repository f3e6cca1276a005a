//! Adaptive Simpson quadrature in the logarithm of the variable, for spectra spanning decades.

/// Integral of f(n) dn from `low` to `high` (both > 0), by adaptive Simpson in u = ln n
/// (integrand f(e^u) e^u), to relative tolerance `tolerance`.
pub fn integrate_log(f: impl Fn(f64) -> f64, low: f64, high: f64, tolerance: f64) -> f64 {
    let g = |u: f64| {
        let n = u.exp();
        f(n) * n
    };
    let (a, b) = (low.ln(), high.ln());
    // Split into panels first so the recursion never misses a narrow feature.
    let panels = 16;
    let width = (b - a) / panels as f64;
    let mut total = 0.0;
    for i in 0..panels {
        let (x0, x1) = (a + i as f64 * width, a + (i + 1) as f64 * width);
        let (f0, f1, fm) = (g(x0), g(x1), g(0.5 * (x0 + x1)));
        let whole = (x1 - x0) / 6.0 * (f0 + 4.0 * fm + f1);
        total += simpson(&g, x0, x1, f0, fm, f1, whole, tolerance, 40);
    }
    total
}

#[allow(clippy::too_many_arguments)]
fn simpson(
    g: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    whole: f64,
    tolerance: f64,
    depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (g(lm), g(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let delta = left + right - whole;
    if depth == 0 || delta.abs() <= 15.0 * tolerance * (left + right).abs().max(f64::MIN_POSITIVE) {
        left + right + delta / 15.0
    } else {
        simpson(g, a, m, fa, flm, fm, left, tolerance, depth - 1)
            + simpson(g, m, b, fm, frm, fb, right, tolerance, depth - 1)
    }
}
