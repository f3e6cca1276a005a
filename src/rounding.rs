//! Integer floor and ceiling of a position on a grid, for the solvers' per-step lookups
//! (sleeper, phase and profile-bay indices).
//!
//! `x.floor() as i64` costs a call to libm's `floor` on baseline x86-64 (its inline
//! instruction, `roundsd`, needs SSE4.1), a few per wheel per step. These take the truncating
//! conversion (one instruction) and correct it by one where it rounded the wrong way: the same
//! value as `x.floor() as i64` (`x.ceil() as i64`) for every `x`, the saturation at the ends of
//! the `i64` range and NaN's 0 included, so a caller's results keep their bits.

/// `x.floor() as i64`, without the call to libm's `floor`.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let truncated = x as i64;
    // Truncation rounds towards zero: one too high for a negative non-integer.
    if (truncated as f64) > x {
        truncated.saturating_sub(1)
    } else {
        truncated
    }
}

/// `x.ceil() as i64`, without the call to libm's `ceil`.
#[inline]
pub fn ceil_i64(x: f64) -> i64 {
    let truncated = x as i64;
    // Truncation rounds towards zero: one too low for a positive non-integer.
    if (truncated as f64) < x {
        truncated.saturating_add(1)
    } else {
        truncated
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values around every kind of edge: integers, just below and above them (one ulp),
    /// the signed zeros, halves, the ends of the exactly representable integers and of the
    /// `i64` range, infinities and NaN.
    fn edges() -> Vec<f64> {
        let mut values = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::EPSILON,
            -f64::EPSILON,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
            f64::MIN,
        ];
        let two = |p: i32| 2f64.powi(p);
        for x in [two(53), two(52) - 0.5, two(63), two(63) - 1024.0, two(64)] {
            values.extend([x, -x]);
        }
        for n in [1.0f64, 2.0, 3.0, 7.0, 64.0, 1000.0, 14_285.0, 1e6, 1e12] {
            for x in [n, -n] {
                values.extend([
                    x,
                    x + 0.5,
                    x - 0.5,
                    f64::from_bits(x.to_bits() + 1),
                    f64::from_bits(x.to_bits() - 1),
                ]);
            }
        }
        // Positions divided by spacings as the grids divide them.
        for k in 0..2000 {
            let x = -50.0 + 0.1 * k as f64;
            values.extend([x / 0.7, x / 0.6, x / 0.1, (x - 0.35) / 0.7 * 64.0]);
        }
        values
    }

    #[test]
    fn the_integer_floor_and_ceiling_equal_the_libm_ones_cast() {
        for x in edges() {
            assert_eq!(floor_i64(x), x.floor() as i64, "floor {x:e}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "ceil {x:e}");
        }
        // The cases a plain truncation gets wrong.
        assert_eq!(floor_i64(-0.5), -1);
        assert_eq!(floor_i64(f64::from_bits(3f64.to_bits() - 1)), 2);
        assert_eq!(floor_i64(-3.0), -3);
        assert_eq!(ceil_i64(0.5), 1);
        assert_eq!(ceil_i64(f64::from_bits(3f64.to_bits() + 1)), 4);
        assert_eq!(floor_i64(f64::NEG_INFINITY), i64::MIN);
        assert_eq!(ceil_i64(f64::INFINITY), i64::MAX);
    }
}
