//! Shape-table kernels of the beam window. The sleepers move through the window, so Z_k(s_n)
//! changes every step: it is rebuilt for all modes by the Chebyshev recurrence
//! sin((k+1)θ) = 2cosθ sin(kθ) - sin((k-1)θ) in blocks of [`LANES`] sleepers held in registers,
//! fused with z_r(s_n) = Σ q_k Z_k(s_n) ([`forward`]); the pad forces are projected back
//! F_k -= Σ_n R_n Z_k(s_n) four modes at a time ([`backward`]). Both have an AVX2/FMA version
//! chosen at run time, which rounds each multiply-add once instead of twice.

/// a b + c, fused (one rounding) in the AVX2/FMA kernels.
#[inline(always)]
fn madd<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

/// Lanes of the sleeper blocks of the shape-table kernels.
pub(super) const LANES: usize = 16;

pub(super) fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Shape table and rail displacement at the window sleepers: rows k of `table` (stride
/// `stride`) get Z_{k+1}(s_n) from Z_1 = `first` by the Chebyshev recurrence with 2 cos θ_n =
/// `two_cos`, and `rail` gets Σ_k q_k Z_k(s_n). Blocks of `LANES` sleepers stay in registers
/// over the mode loop; only the table is stored.
#[inline(always)]
fn forward_body<const FUSED: bool>(
    first: &[f64],
    two_cos: &[f64],
    q: &[f64],
    table: &mut [f64],
    stride: usize,
    rail: &mut [f64],
) {
    for (block, ((first, two_cos), rail)) in first
        .chunks_exact(LANES)
        .zip(two_cos.chunks_exact(LANES))
        .zip(rail.chunks_exact_mut(LANES))
        .enumerate()
    {
        let offset = block * LANES;
        let mut current = [0.0; LANES];
        let mut older = [0.0; LANES];
        let mut c = [0.0; LANES];
        let mut z = [0.0; LANES];
        current.copy_from_slice(first);
        c.copy_from_slice(two_cos);
        for l in 0..LANES {
            z[l] = q[0] * current[l];
        }
        table[offset..offset + LANES].copy_from_slice(&current);
        for (k, &qk) in q.iter().enumerate().skip(1) {
            let row = &mut table[k * stride + offset..k * stride + offset + LANES];
            let mut next = [0.0; LANES];
            for l in 0..LANES {
                next[l] = madd::<FUSED>(c[l], current[l], -older[l]);
                z[l] = madd::<FUSED>(qk, next[l], z[l]);
            }
            row.copy_from_slice(&next);
            older = current;
            current = next;
        }
        rail.copy_from_slice(&z);
    }
}

/// `force[k] -= Σ_n table[k][n] pad[n]` (`pad.len()` a multiple of 8), four modes at a time with
/// eight partial sums each so that the additions do not wait on one another.
#[inline(always)]
fn backward_body<const FUSED: bool>(table: &[f64], stride: usize, pad: &[f64], force: &mut [f64]) {
    let n = pad.len();
    let row = |k: usize| &table[k * stride..k * stride + n];
    let mut k = 0;
    while k + 4 <= force.len() {
        let rows = [row(k), row(k + 1), row(k + 2), row(k + 3)];
        let mut sums = [[0.0; 8]; 4];
        for (c, p) in pad.chunks_exact(8).enumerate() {
            for (sum, r) in sums.iter_mut().zip(&rows) {
                let r = &r[c * 8..c * 8 + 8];
                for l in 0..8 {
                    sum[l] = madd::<FUSED>(r[l], p[l], sum[l]);
                }
            }
        }
        for (f, sum) in force[k..k + 4].iter_mut().zip(&sums) {
            *f -= ((sum[0] + sum[4]) + (sum[1] + sum[5])) + ((sum[2] + sum[6]) + (sum[3] + sum[7]));
        }
        k += 4;
    }
    for (j, f) in force.iter_mut().enumerate().skip(k) {
        *f -= dot(row(j), pad);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn forward_avx2(
    first: &[f64],
    two_cos: &[f64],
    q: &[f64],
    table: &mut [f64],
    stride: usize,
    rail: &mut [f64],
) {
    forward_body::<true>(first, two_cos, q, table, stride, rail);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn backward_avx2(table: &[f64], stride: usize, pad: &[f64], force: &mut [f64]) {
    backward_body::<true>(table, stride, pad, force);
}

pub(super) fn forward(
    avx2: bool,
    first: &[f64],
    two_cos: &[f64],
    q: &[f64],
    table: &mut [f64],
    stride: usize,
    rail: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is true only when the CPU reports AVX2 (`avx2_available`).
        return unsafe { forward_avx2(first, two_cos, q, table, stride, rail) };
    }
    let _ = avx2;
    forward_body::<false>(first, two_cos, q, table, stride, rail);
}

pub(super) fn backward(avx2: bool, table: &[f64], stride: usize, pad: &[f64], force: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: as in `forward`.
        return unsafe { backward_avx2(table, stride, pad, force) };
    }
    let _ = avx2;
    backward_body::<false>(table, stride, pad, force);
}

/// Σ a_i b_i with independent partial sums (vectorisable without reassociation).
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut sums = [0.0; 8];
    let (a_chunks, b_chunks) = (a.chunks_exact(8), b.chunks_exact(8));
    let (a_rest, b_rest) = (a_chunks.remainder(), b_chunks.remainder());
    for (x, y) in a_chunks.zip(b_chunks) {
        for l in 0..8 {
            sums[l] += x[l] * y[l];
        }
    }
    let tail: f64 = a_rest.iter().zip(b_rest).map(|(x, y)| x * y).sum();
    (sums[0] + sums[4]) + (sums[1] + sums[5]) + (sums[2] + sums[6]) + (sums[3] + sums[7]) + tail
}

/// y += a x.
#[inline]
pub(super) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// `y = Σ_j a[j] (row j of shapes)`, rows of `y.len()` entries: the bits of zeroing `y` and one
/// [`axpy`] per row in order, in one pass over `y` for four rows (the wagons' wheels).
#[inline]
pub(super) fn combine(a: &[f64], shapes: &[f64], y: &mut [f64]) {
    let n = y.len();
    let row = |j: usize| &shapes[j * n..(j + 1) * n];
    if let [a0, a1, a2, a3] = *a {
        for ((((value, &s0), &s1), &s2), &s3) in
            y.iter_mut().zip(row(0)).zip(row(1)).zip(row(2)).zip(row(3))
        {
            *value = 0.0 + a0 * s0 + a1 * s1 + a2 * s2 + a3 * s3;
        }
        return;
    }
    y.iter_mut().for_each(|value| *value = 0.0);
    for (j, &aj) in a.iter().enumerate() {
        axpy(aj, row(j), y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wheel_loads_in_one_pass_give_the_bits_of_one_axpy_per_row() {
        for rows in 1..=5 {
            for n in [5, 13, 192] {
                let shapes: Vec<f64> = (0..rows * n)
                    .map(|i| ((i * 37 % 101) as f64 - 50.0) / 7.0)
                    .collect();
                let a: Vec<f64> = (0..rows).map(|j| 1e5 * (1.0 + j as f64 / 3.0)).collect();
                let mut combined = vec![1.0; n];
                combine(&a, &shapes, &mut combined);
                let mut plain = vec![0.0; n];
                for j in 0..rows {
                    let row = &shapes[j * n..(j + 1) * n];
                    axpy(a[j], row, &mut plain);
                }
                let bits = |v: &[f64]| v.iter().map(|z| z.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&combined), bits(&plain), "{rows} x {n}");
            }
        }
    }
}
