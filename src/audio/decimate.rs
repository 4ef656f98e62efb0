//! Decimation by a small integer factor: a windowed-sinc low-pass evaluated only at the kept
//! samples (a decimating FIR), a fraction of the cost of a general resampler. Phase is linear
//! and the output is aligned with the input (the filter is centred), so frame times do not move.
//! [`super::RateConverter`] uses it wherever the input rate is 2 to 8 times the output rate.

/// Half-length of the decimation filter, in output samples (taps = 2 · HALF · M + 1).
const HALF: usize = 16;

/// The low-pass of a decimation by `m`: cutoff at 0.9 × the output Nyquist, Blackman
/// window, unit gain at DC.
pub(crate) fn decimation_filter(m: usize) -> Vec<f64> {
    let half = HALF * m;
    let cutoff = 0.45 / m as f64; // cycles per input sample
    let mut h: Vec<f64> = (0..=2 * half)
        .map(|i| {
            let n = i as f64 - half as f64;
            let sinc = if n == 0.0 {
                2.0 * cutoff
            } else {
                (2.0 * std::f64::consts::PI * cutoff * n).sin() / (std::f64::consts::PI * n)
            };
            let w = 2.0 * std::f64::consts::PI * i as f64 / (2 * half) as f64;
            sinc * (0.42 - 0.5 * w.cos() + 0.08 * (2.0 * w).cos())
        })
        .collect();
    let sum: f64 = h.iter().sum();
    h.iter_mut().for_each(|v| *v /= sum);
    h
}

/// Decimates `x` by `m` with [`decimation_filter`]: y[n] = Σ_k h[k] x[n m + half − k] (the
/// filter centred on input n m), zeros outside the input; ⌈len / m⌉ outputs.
#[cfg(test)]
pub(crate) fn decimate(x: &[f64], m: usize) -> Vec<f64> {
    if m <= 1 {
        return x.to_vec();
    }
    let h = decimation_filter(m);
    let half = (h.len() - 1) / 2;
    let count = x.len().div_ceil(m);
    let mut y = vec![0.0; count];
    for (n, out) in y.iter_mut().enumerate() {
        let centre = n * m;
        // h is symmetric, so y[n] = Σ_k h[k] x[centre − half + k]: a forward dot product,
        // with zeros outside the input at the ends.
        if centre >= half && centre + half < x.len() {
            *out = dot(&h, &x[centre - half..=centre + half]);
        } else {
            let mut acc = 0.0;
            for (k, hk) in h.iter().enumerate() {
                let i = centre as isize - half as isize + k as isize;
                if i >= 0 && (i as usize) < x.len() {
                    acc += hk * x[i as usize];
                }
            }
            *out = acc;
        }
    }
    y
}

/// Σ a_i b_i with four partial sums (vectorises).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let chunks = a.len() / 4;
    for (ca, cb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for l in 0..4 {
            acc[l] += ca[l] * cb[l];
        }
    }
    let mut s = acc[0] + acc[1] + acc[2] + acc[3];
    for i in chunks * 4..a.len() {
        s += a[i] * b[i];
    }
    s
}

/// Decimation by an integer factor a block at a time: y[n] = Σ_k h[k] x[n m + half − k] (the
/// filter centred on input n m), zeros outside the input; ⌈len / m⌉ outputs, the same whatever
/// the blocks.
#[derive(Debug)]
pub(crate) struct StreamDecimator {
    m: usize,
    h: Vec<f64>,
    half: usize,
    /// Input samples `base..base + buf.len()`.
    buf: Vec<f64>,
    base: usize,
    /// The next output sample.
    next: usize,
}

impl StreamDecimator {
    /// Decimation by `m` (at least 2).
    pub(crate) fn new(m: usize) -> Self {
        let h = decimation_filter(m);
        StreamDecimator {
            m,
            half: (h.len() - 1) / 2,
            h,
            buf: Vec::new(),
            base: 0,
            next: 0,
        }
    }

    /// The decimation factor.
    pub(crate) fn factor(&self) -> usize {
        self.m
    }

    /// Output `self.next` from the samples so far; `len` is the signal's length if known.
    fn output(&self, len: Option<usize>) -> f64 {
        let centre = self.next * self.m;
        let end = self.base + self.buf.len();
        if centre >= self.half && centre + self.half < len.unwrap_or(end) {
            let from = centre - self.half - self.base;
            dot(&self.h, &self.buf[from..=from + 2 * self.half])
        } else {
            let len = len.unwrap_or(end);
            let mut acc = 0.0;
            for (k, hk) in self.h.iter().enumerate() {
                let i = centre as isize - self.half as isize + k as isize;
                if i >= 0 && (i as usize) < len {
                    acc += hk * self.buf[i as usize - self.base];
                }
            }
            acc
        }
    }

    /// Feeds `input`, appending the outputs whose filter span has arrived.
    pub(crate) fn push(&mut self, input: &[f64], out: &mut Vec<f64>) {
        self.buf.extend_from_slice(input);
        let end = self.base + self.buf.len();
        while self.next * self.m + self.half < end {
            out.push(self.output(None));
            self.next += 1;
        }
        // Keep what the next output reads.
        let keep = (self.next * self.m).saturating_sub(self.half);
        let drop = keep.saturating_sub(self.base);
        if drop > 1 << 14 {
            self.buf.drain(..drop);
            self.base += drop;
        }
    }

    /// The last outputs (their filter reaches past the end).
    pub(crate) fn finish(&mut self, out: &mut Vec<f64>) {
        let len = self.base + self.buf.len();
        while self.next < len.div_ceil(self.m) {
            out.push(self.output(Some(len)));
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn sine(freq: f64, rate: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (TAU * freq * i as f64 / rate).sin())
            .collect()
    }

    /// Amplitude and delay (in output samples) of a sine fitted over the middle.
    fn fit(y: &[f64], freq: f64, rate: f64) -> (f64, f64) {
        let (mut s, mut c) = (0.0, 0.0);
        let range = 200..y.len() - 200;
        let count = range.len() as f64;
        for i in range {
            let ph = TAU * freq * i as f64 / rate;
            s += y[i] * ph.sin();
            c += y[i] * ph.cos();
        }
        let amp = 2.0 * s.hypot(c) / count;
        (amp, -c.atan2(s) / (TAU * freq / rate))
    }

    #[test]
    fn passband_is_kept_in_level_and_time_and_aliases_are_removed() {
        for m in [2usize, 3, 6] {
            let rate_in = 8000.0 * m as f64;
            // Flat to 1% up to 2.5 kHz, within 0.5 dB at 3 kHz (0.75 of the new Nyquist).
            for (f, tol) in [
                (300.0, 0.01),
                (1000.0, 0.01),
                (2500.0, 0.01),
                (3000.0, 0.06),
            ] {
                let y = decimate(&sine(f, rate_in, 8000 * m), m);
                assert_eq!(y.len(), 8000);
                let (amp, delay) = fit(&y, f, 8000.0);
                assert!((amp - 1.0).abs() < tol, "m {m} {f} Hz: amplitude {amp}");
                assert!(delay.abs() < 1e-6, "m {m} {f} Hz: delay {delay}");
            }
            // 5 kHz would alias to 3 kHz at 8 kHz: it must be 50 dB down.
            let y = decimate(&sine(5000.0, rate_in, 8000 * m), m);
            let (amp, _) = fit(&y, 3000.0, 8000.0);
            assert!(amp < 10f64.powf(-50.0 / 20.0), "m {m}: alias at {amp}");
        }
    }

    #[test]
    fn the_stream_decimates_as_the_whole_signal_reference_in_any_blocks() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for m in [2usize, 3, 6, 8] {
            for n in [1usize, 20, 33, 5000] {
                let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let want = decimate(&x, m);
                for max_block in [1usize, 7, 1000] {
                    let mut stream = StreamDecimator::new(m);
                    let mut got = Vec::new();
                    let mut i = 0;
                    while i < n {
                        let b = rng.random_range(1..=max_block).min(n - i);
                        stream.push(&x[i..i + b], &mut got);
                        i += b;
                    }
                    stream.finish(&mut got);
                    assert_eq!(got, want, "m {m}, {n} samples, blocks up to {max_block}");
                }
            }
        }
    }
}
