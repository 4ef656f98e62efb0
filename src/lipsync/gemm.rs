//! Single-precision matrix products for the network classifier and its training, in a fixed
//! order of summation so every path gives the same bits: each output element accumulates its
//! products one at a time in index order, as c ← c + a·b with the product rounded before the
//! sum (no fused multiply-add). The AVX2 kernels (chosen at run time) only do eight or sixteen
//! such elements side by side, so they agree with the portable loops bit for bit, and a
//! training run is reproducible on any x86-64 (or other) machine.
//!
//! Register blocking after Goto & van de Geijn, "Anatomy of high-performance matrix
//! multiplication" (2008): 4 rows × 16 columns of the output are held in eight 256-bit
//! registers while the shared dimension streams past.

/// C (`rows × n`, row stride `ldc`) += A (`rows × k`, row stride `lda`) · B (`k × n`, row
/// stride `n`).
#[allow(clippy::too_many_arguments)]
pub fn gemm_acc(
    a: &[f32],
    lda: usize,
    rows: usize,
    k: usize,
    b: &[f32],
    n: usize,
    c: &mut [f32],
    ldc: usize,
) {
    if rows == 0 || n == 0 {
        return;
    }
    assert!(lda >= k && a.len() >= (rows - 1) * lda + k, "A too short");
    assert!(ldc >= n && c.len() >= (rows - 1) * ldc + n, "C too short");
    assert!(b.len() >= k * n, "B too short");
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: the CPU has AVX2 (checked), and the bounds were asserted above.
        unsafe { x86::gemm_acc(a, lda, rows, k, b, n, c, ldc) };
        return;
    }
    gemm_acc_portable(a, lda, rows, k, b, n, c, ldc);
}

/// DW (`k × n`, row stride `n`) += Aᵀ · DC, with A `rows × k` (row stride `lda`) and DC
/// `rows × n` (row stride `n`): the weight gradient of a layer, summed over rows in order.
pub fn gemm_at_acc(
    a: &[f32],
    lda: usize,
    rows: usize,
    k: usize,
    dc: &[f32],
    n: usize,
    dw: &mut [f32],
) {
    if rows == 0 || n == 0 || k == 0 {
        return;
    }
    assert!(lda >= k && a.len() >= (rows - 1) * lda + k, "A too short");
    assert!(
        dc.len() >= rows * n && dw.len() >= k * n,
        "DC or DW too short"
    );
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: as in `gemm_acc`.
        unsafe { x86::gemm_at_acc(a, lda, rows, k, dc, n, dw) };
        return;
    }
    gemm_at_acc_portable(a, lda, rows, k, dc, n, dw);
}

/// Whether the AVX2 kernels run here.
#[cfg(target_arch = "x86_64")]
fn avx2() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| std::arch::is_x86_feature_detected!("avx2"))
}

/// The portable `gemm_acc`.
#[allow(clippy::too_many_arguments)]
fn gemm_acc_portable(
    a: &[f32],
    lda: usize,
    rows: usize,
    k: usize,
    b: &[f32],
    n: usize,
    c: &mut [f32],
    ldc: usize,
) {
    for r in 0..rows {
        let ar = &a[r * lda..r * lda + k];
        let cr = &mut c[r * ldc..r * ldc + n];
        for j in 0..n {
            let mut acc = cr[j];
            for (kk, &x) in ar.iter().enumerate() {
                acc += x * b[kk * n + j];
            }
            cr[j] = acc;
        }
    }
}

/// The portable `gemm_at_acc`.
fn gemm_at_acc_portable(
    a: &[f32],
    lda: usize,
    rows: usize,
    k: usize,
    dc: &[f32],
    n: usize,
    dw: &mut [f32],
) {
    for kk in 0..k {
        for j in 0..n {
            let mut acc = dw[kk * n + j];
            for r in 0..rows {
                acc += a[r * lda + kk] * dc[r * n + j];
            }
            dw[kk * n + j] = acc;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// `super::gemm_acc` with 4 × 16 register tiles; the rows and columns left over go to the
    /// portable loops (the same arithmetic, element by element).
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn gemm_acc(
        a: &[f32],
        lda: usize,
        rows: usize,
        k: usize,
        b: &[f32],
        n: usize,
        c: &mut [f32],
        ldc: usize,
    ) {
        let (ap, bp, cp) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        let rows4 = rows / 4 * 4;
        let n16 = n / 16 * 16;
        // SAFETY (whole body): every pointer offset below stays inside the slices, whose
        // lengths the caller asserted (rows ≤ rows, columns < n16 ≤ n, k < k).
        unsafe {
            let mut j = 0;
            while j < n16 {
                let mut r = 0;
                while r < rows4 {
                    let c0 = cp.add(r * ldc + j);
                    let mut acc = [_mm256_setzero_ps(); 8];
                    for i in 0..4 {
                        acc[2 * i] = _mm256_loadu_ps(c0.add(i * ldc));
                        acc[2 * i + 1] = _mm256_loadu_ps(c0.add(i * ldc + 8));
                    }
                    let a0 = ap.add(r * lda);
                    for kk in 0..k {
                        let b0 = _mm256_loadu_ps(bp.add(kk * n + j));
                        let b1 = _mm256_loadu_ps(bp.add(kk * n + j + 8));
                        for i in 0..4 {
                            let x = _mm256_broadcast_ss(&*a0.add(i * lda + kk));
                            acc[2 * i] = _mm256_add_ps(acc[2 * i], _mm256_mul_ps(x, b0));
                            acc[2 * i + 1] = _mm256_add_ps(acc[2 * i + 1], _mm256_mul_ps(x, b1));
                        }
                    }
                    for i in 0..4 {
                        _mm256_storeu_ps(c0.add(i * ldc), acc[2 * i]);
                        _mm256_storeu_ps(c0.add(i * ldc + 8), acc[2 * i + 1]);
                    }
                    r += 4;
                }
                // Rows left over, one at a time.
                while r < rows {
                    let c0 = cp.add(r * ldc + j);
                    let mut acc0 = _mm256_loadu_ps(c0);
                    let mut acc1 = _mm256_loadu_ps(c0.add(8));
                    let a0 = ap.add(r * lda);
                    for kk in 0..k {
                        let x = _mm256_broadcast_ss(&*a0.add(kk));
                        acc0 = _mm256_add_ps(
                            acc0,
                            _mm256_mul_ps(x, _mm256_loadu_ps(bp.add(kk * n + j))),
                        );
                        acc1 = _mm256_add_ps(
                            acc1,
                            _mm256_mul_ps(x, _mm256_loadu_ps(bp.add(kk * n + j + 8))),
                        );
                    }
                    _mm256_storeu_ps(c0, acc0);
                    _mm256_storeu_ps(c0.add(8), acc1);
                    r += 1;
                }
                j += 16;
            }
        }
        if n16 < n {
            // Columns n16.. of every row.
            for r in 0..rows {
                let ar = &a[r * lda..r * lda + k];
                for jj in n16..n {
                    let mut acc = c[r * ldc + jj];
                    for (kk, &x) in ar.iter().enumerate() {
                        acc += x * b[kk * n + jj];
                    }
                    c[r * ldc + jj] = acc;
                }
            }
        }
    }

    /// `super::gemm_at_acc` with 4 × 16 tiles of DW.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn gemm_at_acc(
        a: &[f32],
        lda: usize,
        rows: usize,
        k: usize,
        dc: &[f32],
        n: usize,
        dw: &mut [f32],
    ) {
        let (ap, dp, wp) = (a.as_ptr(), dc.as_ptr(), dw.as_mut_ptr());
        let k4 = k / 4 * 4;
        let n16 = n / 16 * 16;
        // SAFETY (whole body): offsets stay inside the slices the caller checked.
        unsafe {
            let mut j = 0;
            while j < n16 {
                let mut kk = 0;
                while kk < k4 {
                    let w0 = wp.add(kk * n + j);
                    let mut acc = [_mm256_setzero_ps(); 8];
                    for i in 0..4 {
                        acc[2 * i] = _mm256_loadu_ps(w0.add(i * n));
                        acc[2 * i + 1] = _mm256_loadu_ps(w0.add(i * n + 8));
                    }
                    for r in 0..rows {
                        let d0 = _mm256_loadu_ps(dp.add(r * n + j));
                        let d1 = _mm256_loadu_ps(dp.add(r * n + j + 8));
                        let a0 = ap.add(r * lda + kk);
                        for i in 0..4 {
                            let x = _mm256_broadcast_ss(&*a0.add(i));
                            acc[2 * i] = _mm256_add_ps(acc[2 * i], _mm256_mul_ps(x, d0));
                            acc[2 * i + 1] = _mm256_add_ps(acc[2 * i + 1], _mm256_mul_ps(x, d1));
                        }
                    }
                    for i in 0..4 {
                        _mm256_storeu_ps(w0.add(i * n), acc[2 * i]);
                        _mm256_storeu_ps(w0.add(i * n + 8), acc[2 * i + 1]);
                    }
                    kk += 4;
                }
                while kk < k {
                    let w0 = wp.add(kk * n + j);
                    let mut acc0 = _mm256_loadu_ps(w0);
                    let mut acc1 = _mm256_loadu_ps(w0.add(8));
                    for r in 0..rows {
                        let x = _mm256_broadcast_ss(&*ap.add(r * lda + kk));
                        acc0 = _mm256_add_ps(
                            acc0,
                            _mm256_mul_ps(x, _mm256_loadu_ps(dp.add(r * n + j))),
                        );
                        acc1 = _mm256_add_ps(
                            acc1,
                            _mm256_mul_ps(x, _mm256_loadu_ps(dp.add(r * n + j + 8))),
                        );
                    }
                    _mm256_storeu_ps(w0, acc0);
                    _mm256_storeu_ps(w0.add(8), acc1);
                    kk += 1;
                }
                j += 16;
            }
        }
        if n16 < n {
            for kk in 0..k {
                for jj in n16..n {
                    let mut acc = dw[kk * n + jj];
                    for r in 0..rows {
                        acc += a[r * lda + kk] * dc[r * n + jj];
                    }
                    dw[kk * n + jj] = acc;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(len: usize, seed: u32) -> Vec<f32> {
        // Values of mixed sign and size, so any change of summation order shows in the bits.
        (0..len)
            .map(|i| {
                let x = ((i as u32).wrapping_mul(2_654_435_761) ^ seed) % 20_011;
                (x as f32 / 20_011.0 - 0.5) * if i % 7 == 0 { 300.0 } else { 1.0 }
            })
            .collect()
    }

    /// Every shape (tiles and remainders in both dimensions), strided A: the dispatched kernels
    /// give the bits of the portable loops, which give the plain definition's.
    #[test]
    fn kernels_agree_bit_for_bit_with_the_portable_loops() {
        for &(rows, k, n) in &[
            (1, 1, 1),
            (5, 3, 17),
            (9, 37, 40),
            (4, 16, 16),
            (13, 70, 35),
        ] {
            let lda = k + 3;
            let ldc = n + 5;
            let a = data(rows * lda, 1);
            let b = data(k * n, 2);
            let c0 = data(rows * ldc, 3);
            let mut fast = c0.clone();
            gemm_acc(&a, lda, rows, k, &b, n, &mut fast, ldc);
            let mut slow = c0.clone();
            gemm_acc_portable(&a, lda, rows, k, &b, n, &mut slow, ldc);
            let mut plain = c0.clone();
            for r in 0..rows {
                for j in 0..n {
                    let mut acc = plain[r * ldc + j];
                    for kk in 0..k {
                        acc += a[r * lda + kk] * b[kk * n + j];
                    }
                    plain[r * ldc + j] = acc;
                }
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast), bits(&slow), "gemm {rows}x{k}x{n}");
            assert_eq!(bits(&slow), bits(&plain), "gemm {rows}x{k}x{n}");

            // The gaps between C's rows are left alone.
            for r in 0..rows {
                assert_eq!(
                    &fast[r * ldc + n..(r + 1) * ldc],
                    &c0[r * ldc + n..(r + 1) * ldc]
                );
            }
            let dc = data(rows * n, 4);
            let w0 = data(k * n, 5);
            let mut fast = w0.clone();
            gemm_at_acc(&a, lda, rows, k, &dc, n, &mut fast);
            let mut slow = w0.clone();
            gemm_at_acc_portable(&a, lda, rows, k, &dc, n, &mut slow);
            assert_eq!(bits(&fast), bits(&slow), "gemm_at {rows}x{k}x{n}");
            // And it is the transpose product.
            for kk in 0..k {
                for j in 0..n {
                    let want: f64 = w0[kk * n + j] as f64
                        + (0..rows)
                            .map(|r| a[r * lda + kk] as f64 * dc[r * n + j] as f64)
                            .sum::<f64>();
                    let got = slow[kk * n + j] as f64;
                    assert!(
                        (got - want).abs() < 1e-3 * (1.0 + want.abs()),
                        "{got} vs {want}"
                    );
                }
            }
        }
    }
}
