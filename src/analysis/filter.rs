//! Direct-form LPC filters: pre-emphasis, the inverse filter A(z) that gives the residual,
//! the all-pole synthesis filter 1/A(z), and de-emphasis.
//!
//! The inverse and synthesis filters switch coefficients at segment edges and carry their
//! state across them, so inverse-then-synthesis with the same coefficients reconstructs the
//! input to rounding error (Lewis, "Linear prediction speech resynthesis": the residual
//! x_t = s_t − Σ a_k s_{t−k} drives the all-pole filter).

#[cfg(test)]
use super::kernels::dot;
use super::kernels::{has_avx2_fma, madd};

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
#[cfg(test)]
pub fn pre_emphasis(x: &[f64], mu: f64, y: &mut [f64]) {
    let mut prev = 0.0;
    for (out, &s) in y.iter_mut().zip(x) {
        *out = s - mu * prev;
        prev = s;
    }
}

/// The inverse of [`pre_emphasis`]: x[n] = y[n] + μ x[n−1], in place.
#[cfg(test)]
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
#[cfg(test)]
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

/// A second-order IIR section (Bristow-Johnson's "Audio EQ Cookbook" low- and high-pass),
/// transposed direct form II: y = b0 x + z1, z1' = b1 x − a1 y + z2, z2' = b2 x − a2 y.
/// The one biquad of lpvox: the voicing low-pass of the pitch search and the synthesizer's band
/// filters and high-pass are all built from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Biquad {
    /// Feed-forward coefficients b0, b1, b2 (normalised by a0).
    pub(crate) b: [f64; 3],
    /// Feedback coefficients a1, a2 (normalised by a0).
    pub(crate) a: [f64; 2],
}

impl Biquad {
    /// The section that passes its input unchanged.
    pub(crate) const IDENTITY: Biquad = Biquad {
        b: [1.0, 0.0, 0.0],
        a: [0.0, 0.0],
    };

    /// Cookbook low-pass at `cutoff_hz` with quality factor `q` (α = sin ω0 / 2Q).
    pub(crate) fn low_pass(cutoff_hz: f64, sample_rate_hz: f64, q: f64) -> Self {
        let (sin, cos) = omega(cutoff_hz, sample_rate_hz).sin_cos();
        Self::cookbook(cos, sin / (2.0 * q), false)
    }

    /// Cookbook high-pass at `cutoff_hz` with quality factor `q`.
    pub(crate) fn high_pass(cutoff_hz: f64, sample_rate_hz: f64, q: f64) -> Self {
        let (sin, cos) = omega(cutoff_hz, sample_rate_hz).sin_cos();
        Self::cookbook(cos, sin / (2.0 * q), true)
    }

    /// Cookbook Butterworth section (Q = 1/√2, so α = sin ω0 · (1/√2)): a high-pass when `high`,
    /// else a low-pass.
    pub(crate) fn butterworth(cutoff_hz: f64, sample_rate_hz: f64, high: bool) -> Self {
        let (sin, cos) = omega(cutoff_hz, sample_rate_hz).sin_cos();
        Self::cookbook(cos, sin * std::f64::consts::FRAC_1_SQRT_2, high)
    }

    /// The cookbook's low-pass b = ((1 − cos ω0)/2)·(1, 2, 1) or high-pass
    /// b = ((1 + cos ω0)/2)·(1, −2, 1), and a = (−2 cos ω0, 1 − α), all over a0 = 1 + α.
    fn cookbook(cos: f64, alpha: f64, high: bool) -> Self {
        let a0 = 1.0 + alpha;
        let b = if high {
            let b0 = (1.0 + cos) / 2.0 / a0;
            [b0, -2.0 * b0, b0]
        } else {
            let b0 = (1.0 - cos) / 2.0 / a0;
            [b0, 2.0 * b0, b0]
        };
        Biquad {
            b,
            a: [-2.0 * cos / a0, (1.0 - alpha) / a0],
        }
    }

    /// One sample through the section with state `z`.
    #[inline]
    pub(crate) fn tick(&self, z: &mut [f64; 2], x: f64) -> f64 {
        let y = self.b[0] * x + z[0];
        z[0] = self.b[1] * x - self.a[0] * y + z[1];
        z[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// A fourth-order Butterworth high-pass: two cookbook sections with Q = 1/(2 cos(π/8)) and
/// 1/(2 cos(3π/8)), the pole pairs of the fourth-order prototype. Its state carries over from
/// one call to the next, so a signal filtered a block at a time is filtered as a whole.
#[derive(Clone, Debug)]
pub(crate) struct HighPass4 {
    sections: [Biquad; 2],
    state: [[f64; 2]; 2],
}

impl HighPass4 {
    /// The filter at `corner_hz` for samples at `sample_rate_hz`.
    pub(crate) fn new(corner_hz: f64, sample_rate_hz: f64) -> Self {
        let q = |k: f64| 1.0 / (2.0 * (k * std::f64::consts::PI / 8.0).cos());
        HighPass4 {
            sections: [
                Biquad::high_pass(corner_hz, sample_rate_hz, q(1.0)),
                Biquad::high_pass(corner_hz, sample_rate_hz, q(3.0)),
            ],
            state: [[0.0; 2]; 2],
        }
    }

    /// Filters `x` in place.
    pub(crate) fn process(&mut self, x: &mut [f64]) {
        let [s0, s1] = &self.sections;
        let [z0, z1] = &mut self.state;
        for v in x.iter_mut() {
            *v = s1.tick(z1, s0.tick(z0, *v));
        }
    }
}

/// ω0 = 2π f / fs.
fn omega(cutoff_hz: f64, sample_rate_hz: f64) -> f64 {
    std::f64::consts::TAU * cutoff_hz / sample_rate_hz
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

    /// |H(e^{jω})| of a section at `hz`.
    fn gain(q: &Biquad, hz: f64, rate: f64) -> f64 {
        let w = std::f64::consts::TAU * hz / rate;
        let z = |k: f64| (k * w).cos();
        let zs = |k: f64| -(k * w).sin();
        let (nr, ni) = (
            q.b[0] + q.b[1] * z(1.0) + q.b[2] * z(2.0),
            q.b[1] * zs(1.0) + q.b[2] * zs(2.0),
        );
        let (dr, di) = (
            1.0 + q.a[0] * z(1.0) + q.a[1] * z(2.0),
            q.a[0] * zs(1.0) + q.a[1] * zs(2.0),
        );
        ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
    }

    /// The two sections make the bilinear-transformed fourth-order Butterworth high-pass,
    /// |H(f)|² = 1 / (1 + (tan(π fc / fs) / tan(π f / fs))⁸), and filtering block by block is
    /// filtering the whole.
    #[test]
    fn fourth_order_high_pass_is_butterworth_and_blocks_filter_as_a_whole() {
        let (rate, corner) = (16_000.0, 60.0);
        let filter = HighPass4::new(corner, rate);
        for hz in [10.0, 30.0, 60.0, 90.0, 200.0, 1000.0, 7000.0] {
            let ratio = (std::f64::consts::PI * corner / rate).tan()
                / (std::f64::consts::PI * hz / rate).tan();
            let want = (1.0 / (1.0 + ratio.powi(8))).sqrt();
            let got = gain(&filter.sections[0], hz, rate) * gain(&filter.sections[1], hz, rate);
            assert!((got - want).abs() < 1e-9, "{hz} Hz: {got} vs {want}");
        }
        let x: Vec<f64> = (0..5000)
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let mut whole = x.clone();
        HighPass4::new(corner, rate).process(&mut whole);
        let mut blocks = x;
        let mut f = HighPass4::new(corner, rate);
        for chunk in blocks.chunks_mut(333) {
            f.process(chunk);
        }
        assert_eq!(whole, blocks);
    }

    #[test]
    fn biquads_are_butterworth_at_the_corner_and_pass_or_stop_the_ends() {
        let rate = 16_000.0;
        let low = Biquad::butterworth(1000.0, rate, false);
        let high = Biquad::butterworth(1000.0, rate, true);
        let half = std::f64::consts::FRAC_1_SQRT_2;
        for q in [&low, &high] {
            assert!((gain(q, 1000.0, rate) - half).abs() < 1e-9, "{q:?}");
        }
        assert!((gain(&low, 0.0, rate) - 1.0).abs() < 1e-12);
        assert!(gain(&low, 7900.0, rate) < 1e-3);
        assert!((gain(&high, 8000.0, rate) - 1.0).abs() < 1e-12);
        assert!(gain(&high, 10.0, rate) < 1e-3);
        // The Q form at 1/√2 is the same filter (to rounding: α is computed another way).
        let q = Biquad::low_pass(1000.0, rate, half);
        for (x, y) in q.b.iter().chain(&q.a).zip(low.b.iter().chain(&low.a)) {
            assert!((x - y).abs() < 1e-15);
        }
        // A higher Q peaks above the corner's level.
        assert!(gain(&Biquad::low_pass(1000.0, rate, 1.3), 1000.0, rate) > 1.25);
        // tick() is the difference equation: the impulse response starts b0, b1 − a1 b0.
        let mut z = [0.0; 2];
        let h: Vec<f64> = (0..2)
            .map(|n| low.tick(&mut z, f64::from(u8::from(n == 0))))
            .collect();
        assert_eq!(h[0], low.b[0]);
        assert!((h[1] - (low.b[1] - low.a[0] * low.b[0])).abs() < 1e-15);
    }
}
