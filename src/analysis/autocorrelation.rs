//! The autocorrelation of a windowed frame (Lewis, eq. for R(τ); Rabiner & Schafer 8.1.1):
//! `R(τ) = Σ_n x[n] x[n+τ]`, τ = 0..P.
//!
//! The fast path is a lag-blocked direct sum ([`autocorrelation_padded`]); measured with
//! `cargo bench --bench throughput` it beats one dot product per lag by 2× and the FFT route
//! (|FFT|² of the zero-padded frame, inverse-transformed) by 1.3× at LPC orders.

pub use super::kernels::dot;
use super::kernels::{has_avx2_fma, madd};

/// Writes R(0) … R(r.len() − 1) of `x` into `r` (lags beyond the frame give 0).
pub fn autocorrelation(x: &[f64], r: &mut [f64]) {
    autocorrelation_from_lag(x, 0, r);
}

/// Writes R(first_lag) … R(first_lag + r.len() − 1) of `x` into `r`.
pub fn autocorrelation_from_lag(x: &[f64], first_lag: usize, r: &mut [f64]) {
    let mut padded = x.to_vec();
    padded.resize(padded_len(x.len(), first_lag, r.len()), 0.0);
    autocorrelation_padded(&padded, x.len(), first_lag, r);
}

/// Lags computed together by [`autocorrelation_padded`].
pub const LAG_BLOCK: usize = 16;

/// The buffer length [`autocorrelation_padded`] needs for a frame of `len` samples.
pub fn padded_len(len: usize, first_lag: usize, lags: usize) -> usize {
    len + first_lag + lags.div_ceil(LAG_BLOCK).max(1) * LAG_BLOCK
}

/// The allocation-free kernel behind [`autocorrelation_from_lag`]: `x` holds the frame's `len`
/// samples followed by zeros up to [`padded_len`].
///
/// Lag-parallel in blocks of [`LAG_BLOCK`]: for each n, `acc[j] += x[n]·x[n+τ₀+j]` over a
/// fixed-size block the compiler keeps in vector registers (no loop-carried memory traffic,
/// no per-lag reduction). Compiled for AVX2 + FMA where the CPU has them.
pub fn autocorrelation_padded(x: &[f64], len: usize, first_lag: usize, r: &mut [f64]) {
    assert!(
        x.len() >= padded_len(len, first_lag, r.len()),
        "frame buffer not padded"
    );
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU has the features the function is compiled for (checked just above).
        unsafe { autocorrelation_avx2(x, len, first_lag, r) };
        return;
    }
    autocorrelation_kernel::<false>(x, len, first_lag, r);
}

/// [`autocorrelation_kernel`] compiled for AVX2 + FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn autocorrelation_avx2(x: &[f64], len: usize, first_lag: usize, r: &mut [f64]) {
    autocorrelation_kernel::<true>(x, len, first_lag, r);
}

#[inline(always)]
fn autocorrelation_kernel<const FUSED: bool>(
    x: &[f64],
    len: usize,
    first_lag: usize,
    r: &mut [f64],
) {
    let head = &x[..len];
    let mut lag0 = first_lag;
    let mut rest = r;
    while !rest.is_empty() {
        // Blocks of LAG_BLOCK lags, and a last block of half that when it holds all that is
        // left (an order-20 LPC needs 21 lags: 16 + 8, not 16 + 16). Each lag's sum is taken
        // the same way in either, so the results do not depend on the blocking.
        let take = rest.len().min(LAG_BLOCK);
        let (block, tail) = rest.split_at_mut(take);
        if take <= LAG_BLOCK / 2 {
            lag_block::<FUSED, { LAG_BLOCK / 2 }>(head, &x[lag0..], block);
        } else {
            lag_block::<FUSED, LAG_BLOCK>(head, &x[lag0..], block);
        }
        lag0 += take;
        rest = tail;
    }
}

/// `out[j] = Σ_n head[n] · ahead[n + j]` for j < `out.len()` ≤ `L`, computed for all `L` lags.
#[inline(always)]
fn lag_block<const FUSED: bool, const L: usize>(head: &[f64], ahead: &[f64], out: &mut [f64]) {
    let len = head.len();
    // Every window ahead[n..][..L] for n < len lies inside `ahead`, so the compiler can drop
    // the per-sample bounds checks.
    let ahead = &ahead[..len + L - 1];
    // Two sets of accumulators, for even and odd n: twice as many independent chains, so the
    // multiply-adds are limited by throughput rather than by their latency.
    let mut even = [0.0f64; L];
    let mut odd = [0.0f64; L];
    let pairs = len / 2;
    for p in 0..pairs {
        let n = 2 * p;
        let (x0, x1) = (head[n], head[n + 1]);
        let w0 = &ahead[n..n + L];
        let w1 = &ahead[n + 1..n + 1 + L];
        for j in 0..L {
            even[j] = madd::<FUSED>(x0, w0[j], even[j]);
            odd[j] = madd::<FUSED>(x1, w1[j], odd[j]);
        }
    }
    if len % 2 == 1 {
        let n = len - 1;
        let w = &ahead[n..n + L];
        for j in 0..L {
            even[j] = madd::<FUSED>(head[n], w[j], even[j]);
        }
    }
    for ((out, e), o) in out.iter_mut().zip(&even).zip(&odd) {
        *out = e + o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lag's sum does not depend on the block it falls in: 21 lags (16 + 8), 8 lags (one
    /// half block) and 5 lags from lag 16 give the bits of the same lags among 48.
    #[test]
    fn each_lag_has_the_same_bits_whatever_the_blocking() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for len in [1usize, 2, 9, 400, 667] {
            let x: Vec<f64> = (0..len).map(|_| rng.random::<f64>() - 0.5).collect();
            let mut all = vec![0.0; 48];
            autocorrelation(&x, &mut all);
            for (first, lags) in [(0usize, 21usize), (0, 8), (16, 5), (3, 19), (0, 1)] {
                let mut part = vec![0.0; lags];
                autocorrelation_from_lag(&x, first, &mut part);
                for (j, v) in part.iter().enumerate() {
                    assert_eq!(
                        v.to_bits(),
                        all[first + j].to_bits(),
                        "len {len}, lag {} of {lags} from {first}",
                        first + j
                    );
                }
            }
        }
    }

    #[test]
    fn matches_the_definition_on_seeded_random_input() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for len in [0usize, 1, 3, 5, 17, 333] {
            let x: Vec<f64> = (0..len).map(|_| rng.random::<f64>() - 0.5).collect();
            let mut r = vec![0.0; 30];
            autocorrelation(&x, &mut r);
            let mut shifted = vec![0.0; 9];
            autocorrelation_from_lag(&x, 7, &mut shifted);
            let mut portable = vec![0.0; 30];
            let mut padded = x.clone();
            padded.resize(padded_len(len, 0, 30), 0.0);
            autocorrelation_kernel::<false>(&padded, len, 0, &mut portable);
            for (lag, &got) in r.iter().enumerate() {
                let mut want = 0.0;
                for n in 0..len.saturating_sub(lag) {
                    want += x[n] * x[n + lag];
                }
                assert!((got - want).abs() < 1e-12, "len {len} lag {lag}");
                assert!(
                    (portable[lag] - want).abs() < 1e-12,
                    "portable: len {len} lag {lag}"
                );
                if (7..16).contains(&lag) {
                    assert!(
                        (shifted[lag - 7] - want).abs() < 1e-12,
                        "from lag 7: len {len} lag {lag}"
                    );
                }
            }
        }
    }
}
