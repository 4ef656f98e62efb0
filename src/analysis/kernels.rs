//! Small numeric kernels shared by the analysis, written so the compiler vectorises them.
//!
//! The hot loops are compiled twice: a portable version, and one with AVX2 + FMA enabled that
//! is chosen at run time where the CPU has both (`has_avx2_fma`). Inside the fast version
//! `madd::<true>` is one fused multiply-add; in the portable one it is a multiply and an add
//! (a software `fma` call would be far slower than either).

/// a·b + c, fused when `FUSED` (only instantiate `true` in code compiled with FMA enabled).
#[inline(always)]
pub(crate) fn madd<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

/// Whether this CPU runs the AVX2 + FMA versions of the kernels.
#[inline]
pub(crate) fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Dot product with eight independent accumulators (four SSE2 chains), so the additions
/// pipeline instead of waiting on one another. With `FUSED` it is the AVX2 + FMA version:
/// only instantiate `true` in code compiled with those features, on a CPU that has them.
#[inline(always)]
pub(crate) fn dot_kernel<const FUSED: bool>(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if FUSED {
        // SAFETY: FUSED is only instantiated inside functions compiled for AVX2 + FMA, which
        // are only called after `has_avx2_fma()`.
        return unsafe { dot_avx2(a, b) };
    }
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Four 4-lane FMA chains over the common prefix of `a` and `b` (LLVM will not pick 256-bit
/// lanes for the portable loop by itself).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::{
        _mm_add_pd, _mm_cvtsd_f64, _mm_unpackhi_pd, _mm256_add_pd, _mm256_castpd256_pd128,
        _mm256_extractf128_pd, _mm256_fmadd_pd, _mm256_loadu_pd, _mm256_setzero_pd,
    };
    let n = a.len().min(b.len());
    let (pa, pb) = (a.as_ptr(), b.as_ptr());
    // Four chains of four lanes: enough independent FMAs to cover their latency.
    let mut acc = [_mm256_setzero_pd(); 4];
    let mut i = 0;
    while i + 16 <= n {
        for (k, a_k) in acc.iter_mut().enumerate() {
            // SAFETY: i + 16 <= n, the length of both slices' common prefix.
            unsafe {
                let j = i + 4 * k;
                *a_k =
                    _mm256_fmadd_pd(_mm256_loadu_pd(pa.add(j)), _mm256_loadu_pd(pb.add(j)), *a_k);
            }
        }
        i += 16;
    }
    while i + 4 <= n {
        // SAFETY: i + 4 <= n.
        unsafe {
            acc[0] = _mm256_fmadd_pd(
                _mm256_loadu_pd(pa.add(i)),
                _mm256_loadu_pd(pb.add(i)),
                acc[0],
            );
        }
        i += 4;
    }
    let acc = _mm256_add_pd(_mm256_add_pd(acc[0], acc[1]), _mm256_add_pd(acc[2], acc[3]));
    let pair = _mm_add_pd(_mm256_castpd256_pd128(acc), _mm256_extractf128_pd(acc, 1));
    let mut sum = _mm_cvtsd_f64(_mm_add_pd(pair, _mm_unpackhi_pd(pair, pair)));
    for j in i..n {
        sum = a[j].mul_add(b[j], sum);
    }
    sum
}

/// Dot product of the common prefix of `a` and `b` (portable; for code off the hot path).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    dot_kernel::<false>(a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_matches_a_plain_sum_for_every_length() {
        for n in 0..40usize {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..n + 3).map(|i| (i as f64 * 0.11).cos()).collect();
            let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - want).abs() < 1e-12, "n {n}");
            assert!(
                (dot_kernel::<true>(&a, &b) - want).abs() < 1e-12,
                "fused, n {n}"
            );
        }
    }
}
