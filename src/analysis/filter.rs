//! Direct-form LPC filters: pre-emphasis, the inverse filter A(z) that gives the residual,
//! the all-pole synthesis filter 1/A(z), and de-emphasis.
//!
//! The inverse and synthesis filters switch coefficients at segment edges and carry their
//! state across them, so inverse-then-synthesis with the same coefficients reconstructs the
//! input to rounding error (Lewis, "Linear prediction speech resynthesis": the residual
//! x_t = s_t − Σ a_k s_{t−k} drives the all-pole filter).

use super::kernels::{dot, has_avx2_fma, madd};

/// The one-pole pre-emphasis coefficient for a corner frequency: μ = exp(−2π f / fs)
/// (Praat's "pre-emphasis from" recipe); 0 Hz gives μ = 0, no emphasis.
pub fn pre_emphasis_coefficient(pre_emphasis_hz: f64, sample_rate_hz: f64) -> f64 {
    if pre_emphasis_hz <= 0.0 {
        0.0
    } else {
        (-std::f64::consts::TAU * pre_emphasis_hz / sample_rate_hz).exp()
    }
}

/// y[n] = x[n] − μ x[n−1], with x[−1] = 0.
pub fn pre_emphasis(x: &[f64], mu: f64, y: &mut [f64]) {
    let mut prev = 0.0;
    for (out, &s) in y.iter_mut().zip(x) {
        *out = s - mu * prev;
        prev = s;
    }
}

/// The inverse of [`pre_emphasis`]: x[n] = y[n] + μ x[n−1], in place.
pub fn de_emphasis(y: &mut [f64], mu: f64) {
    let mut prev = 0.0;
    for s in y.iter_mut() {
        *s += mu * prev;
        prev = *s;
    }
}

/// Residual e[t] = s[t] − Σ_k a_k s[t−k] for t in `start..end`, written to `out[start..end]`;
/// samples before the start of `signal` count as zero.
pub fn inverse_filter(signal: &[f64], a: &[f64], start: usize, end: usize, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU has the features the function is compiled for (checked just above).
        unsafe { inverse_filter_avx2(signal, a, start, end, out) };
        return;
    }
    inverse_filter_kernel::<false>(signal, a, start, end, out);
}

/// [`inverse_filter_kernel`] compiled for AVX2 + FMA (4 lanes, fused multiply-add).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn inverse_filter_avx2(signal: &[f64], a: &[f64], start: usize, end: usize, out: &mut [f64]) {
    inverse_filter_kernel::<true>(signal, a, start, end, out);
}

#[inline(always)]
fn inverse_filter_kernel<const FUSED: bool>(
    signal: &[f64],
    a: &[f64],
    start: usize,
    end: usize,
    out: &mut [f64],
) {
    if start >= end {
        return;
    }
    // FIR form, one tap at a time over the whole segment: out −= a_k · s[t−k]. Each pass is an
    // axpy over contiguous memory, which vectorises (a dot product per sample does not).
    let out = &mut out[start..end];
    out.copy_from_slice(&signal[start..end]);
    for (k, &ak) in a.iter().enumerate() {
        let lag = k + 1;
        // Outputs t < lag have no s[t − lag]: it counts as zero.
        let skip = lag.saturating_sub(start);
        if skip >= out.len() {
            break;
        }
        let past = &signal[start + skip - lag..end - lag];
        for (o, &p) in out[skip..].iter_mut().zip(past) {
            *o = madd::<FUSED>(-ak, p, *o);
        }
    }
}

/// All-pole synthesis s[t] = e[t] + Σ_k a_k s[t−k] for t in `start..end`, reading the
/// excitation from `excitation[t]` and the past output from `out` itself (state carried).
pub fn synthesis_filter(excitation: &[f64], a: &[f64], start: usize, end: usize, out: &mut [f64]) {
    let order = a.len();
    let reversed: Vec<f64> = a.iter().rev().copied().collect();
    let warm = end.min(order.max(start));
    for t in start..warm {
        let mut acc = excitation[t];
        for (k, &ak) in a.iter().enumerate().take(t) {
            acc += ak * out[t - k - 1];
        }
        out[t] = acc;
    }
    for t in warm..end {
        out[t] = excitation[t] + dot(&reversed, &out[t - order..t]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn inverse_then_synthesis_reconstructs_across_switching_segments() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        let n = 5000;
        let x: Vec<f64> = (0..n).map(|_| rng.random::<f64>() - 0.5).collect();
        // A different stable filter every 333 samples, as resonant as speech (|k| < 0.7).
        let segments: Vec<(usize, usize, Vec<f64>)> = (0..n)
            .step_by(333)
            .map(|s| {
                let k: Vec<f64> = (0..24).map(|_| 1.4 * (rng.random::<f64>() - 0.5)).collect();
                let mut a = vec![0.0; 24];
                crate::analysis::levinson::reflection_to_lpc(&k, &mut a);
                (s, (s + 333).min(n), a)
            })
            .collect();
        let mut e = vec![0.0; n];
        for (s, t, a) in &segments {
            inverse_filter(&x, a, *s, *t, &mut e);
        }
        let mut y = vec![0.0; n];
        for (s, t, a) in &segments {
            synthesis_filter(&e, a, *s, *t, &mut y);
        }
        let max_err = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(max_err < 1e-9, "max reconstruction error {max_err}");
    }

    #[test]
    fn de_emphasis_undoes_pre_emphasis() {
        let x: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let mu = pre_emphasis_coefficient(50.0, 20_000.0);
        assert!((mu - 0.984_414).abs() < 1e-6, "{mu}");
        let mut y = vec![0.0; x.len()];
        pre_emphasis(&x, mu, &mut y);
        de_emphasis(&mut y, mu);
        let max_err = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(max_err < 1e-12);
        assert_eq!(pre_emphasis_coefficient(0.0, 20_000.0), 0.0);
    }
}
