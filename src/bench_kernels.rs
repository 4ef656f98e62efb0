//! The hot kernels and their naive references, for `cargo bench --bench kernels
//! --features bench-kernels` only (hidden, not part of the API): each fast kernel is timed
//! against the textbook form of the same sum, so a regression in either shows.

/// R(τ) = Σ_n x[n] x[n+τ] straight from the definition (Rabiner & Schafer 8.1.1), τ = 0..r.len().
pub fn naive_autocorrelation(x: &[f64], r: &mut [f64]) {
    for (lag, slot) in r.iter_mut().enumerate() {
        let mut acc = 0.0;
        for n in 0..x.len().saturating_sub(lag) {
            acc += x[n] * x[n + lag];
        }
        *slot = acc;
    }
}

/// The fast autocorrelation ([`crate::analysis::autocorrelation::autocorrelation_padded`]).
pub use crate::analysis::autocorrelation::{autocorrelation_padded, padded_len};

/// The Durbin recursion ([`crate::analysis::levinson::levinson_durbin`]).
pub use crate::analysis::levinson::levinson_durbin;

/// The normal equations Σ_k a_k R(|i−k|) = R(i) solved by Gaussian elimination with partial
/// pivoting, O(P³): what the Durbin recursion replaces. `m` (P × P) and `a` are scratch.
pub fn naive_normal_equations(r: &[f64], m: &mut [f64], a: &mut [f64]) {
    let n = a.len();
    for i in 0..n {
        for k in 0..n {
            m[i * n + k] = r[i.abs_diff(k)];
        }
        a[i] = r[i + 1];
    }
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&x, &y| m[x * n + col].abs().total_cmp(&m[y * n + col].abs()))
            .unwrap_or(col);
        for k in 0..n {
            m.swap(col * n + k, piv * n + k);
        }
        a.swap(col, piv);
        for row in col + 1..n {
            let f = m[row * n + col] / m[col * n + col];
            for k in col..n {
                m[row * n + k] -= f * m[col * n + k];
            }
            a[row] -= f * a[col];
        }
    }
    for row in (0..n).rev() {
        let mut s = a[row];
        for c in row + 1..n {
            s -= m[row * n + c] * a[c];
        }
        a[row] = s / m[row * n + row];
    }
}

/// The residual e[t] = s[t] − Σ_k a_k s[t−k] for t in `start..end` (the fast, axpy-ordered
/// kernel the analysis uses).
pub fn inverse_filter(signal: &[f64], a: &[f64], start: usize, end: usize, out: &mut [f64]) {
    crate::analysis::filter::inverse_filter(signal, a, start, end, out);
}

/// The same residual, one output at a time from the definition.
pub fn naive_inverse_filter(signal: &[f64], a: &[f64], start: usize, end: usize, out: &mut [f64]) {
    for t in start..end {
        let mut e = signal[t];
        for (k, &ak) in a.iter().enumerate() {
            if t > k {
                e -= ak * signal[t - k - 1];
            }
        }
        out[t] = e;
    }
}

/// Decimation by `m` as the rate converter does it ([`crate::audio::RateConverter`]'s
/// decimating FIR, streamed in blocks of `block` samples).
pub fn decimate(x: &[f64], m: usize, block: usize, out: &mut Vec<f64>) {
    let mut decimator = crate::audio::decimate::StreamDecimator::new(m);
    out.clear();
    for chunk in x.chunks(block.max(1)) {
        decimator.push(chunk, out);
    }
    decimator.finish(out);
}

/// The same decimation over the whole signal, one dot product per kept output (the
/// decimator's form before its outputs were computed four at a time); bit-identical to it.
pub fn previous_decimate(x: &[f64], m: usize) -> Vec<f64> {
    crate::audio::decimate::decimate(x, m)
}

/// The same decimation from the definition: the full-rate convolution y = h ∗ x, then every
/// m-th sample kept (what a polyphase or output-only form avoids).
pub fn naive_decimate(x: &[f64], m: usize, out: &mut Vec<f64>) {
    let h = crate::audio::decimate::decimation_filter(m);
    let half = (h.len() - 1) / 2;
    let full: Vec<f64> = (0..x.len())
        .map(|t| {
            let mut acc = 0.0;
            for (k, &hk) in h.iter().enumerate() {
                // y[t] = Σ_k h[k] x[t + half − k], zeros outside the input.
                let i = t as isize + half as isize - k as isize;
                if i >= 0 && (i as usize) < x.len() {
                    acc += hk * x[i as usize];
                }
            }
            acc
        })
        .collect();
    out.clear();
    out.extend(full.iter().step_by(m));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kernel_agrees_with_its_naive_reference() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(13);
        let x: Vec<f64> = (0..1000).map(|_| rng.random_range(-1.0..1.0)).collect();
        // Autocorrelation, order 24 over 667 samples.
        let mut padded = x[..667].to_vec();
        padded.resize(padded_len(667, 0, 25), 0.0);
        let (mut fast, mut slow) = (vec![0.0; 25], vec![0.0; 25]);
        autocorrelation_padded(&padded, 667, 0, &mut fast);
        naive_autocorrelation(&x[..667], &mut slow);
        for (f, s) in fast.iter().zip(&slow) {
            assert!((f - s).abs() < 1e-11 * slow[0], "{f} vs {s}");
        }
        // Durbin against the dense solve.
        let (mut a, mut k) = (vec![0.0; 24], vec![0.0; 24]);
        levinson_durbin(&fast, &mut a, &mut k);
        let (mut m, mut dense) = (vec![0.0; 24 * 24], vec![0.0; 24]);
        naive_normal_equations(&fast, &mut m, &mut dense);
        for (p, q) in a.iter().zip(&dense) {
            assert!((p - q).abs() < 1e-8, "{p} vs {q}");
        }
        // Inverse filter.
        let (mut fast, mut slow) = (vec![0.0; 1000], vec![0.0; 1000]);
        inverse_filter(&x, &a, 0, 1000, &mut fast);
        naive_inverse_filter(&x, &a, 0, 1000, &mut slow);
        for (f, s) in fast.iter().zip(&slow) {
            assert!((f - s).abs() < 1e-12, "{f} vs {s}");
        }
        // Decimation by 2 and 3, in blocks, against the full convolution.
        for m in [2usize, 3] {
            let (mut fast, mut slow) = (Vec::new(), Vec::new());
            decimate(&x, m, 77, &mut fast);
            naive_decimate(&x, m, &mut slow);
            assert_eq!(fast, previous_decimate(&x, m));
            assert_eq!(fast.len(), slow.len());
            for (f, s) in fast.iter().zip(&slow) {
                assert!((f - s).abs() < 1e-12, "{f} vs {s}");
            }
        }
    }
}
