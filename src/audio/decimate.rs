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
/// filter centred on input n m), zeros outside the input; ⌈len / m⌉ outputs. One [`dot`] per
/// output: the form the stream had before [`dot_rows`], kept as its reference.
#[cfg(any(test, feature = "bench-kernels"))]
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

/// Σ a_i b_i with four partial sums (vectorises), reduced as ((s₀ + s₁) + s₂) + s₃, then the
/// tail added in order. [`dot_rows`] computes the same sums, bit for bit.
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

/// Outputs computed together by [`dot_rows`]: independent accumulator chains, so the
/// additions pipeline and each load of the taps serves them all.
const ROWS: usize = 4;

/// `out[j] = dot(h, &x[j · stride..][..h.len()])` for every j: the decimating FIR at
/// consecutive kept outputs (stride m), with exactly [`dot`]'s products and summation order, so
/// the results are bit-identical to it. Compiled for AVX2 where the CPU has it (each row's four
/// partial sums are one 256-bit register; Rust never fuses a multiply and an add, so the
/// arithmetic is the same IEEE operations either way).
fn dot_rows(h: &[f64], x: &[f64], stride: usize, out: &mut [f64]) {
    assert!(out.is_empty() || x.len() >= (out.len() - 1) * stride + h.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has the feature the function is compiled for (checked just above).
        unsafe { dot_rows_avx2(h, x, stride, out) };
        return;
    }
    dot_rows_kernel(h, x, stride, out);
}

/// [`dot_rows_kernel`] in AVX2 intrinsics: each row's four partial sums are one 256-bit
/// register, multiplied and added as separate IEEE operations (no FMA, which would change bits),
/// then reduced in [`dot`]'s order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dot_rows_avx2(h: &[f64], x: &[f64], stride: usize, out: &mut [f64]) {
    use std::arch::x86_64::{__m256d, _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd};
    use std::arch::x86_64::{_mm256_setzero_pd, _mm256_storeu_pd};
    let taps = h.len();
    let body = taps / 4 * 4;
    let rows = out.len() / ROWS * ROWS;
    for j in (0..rows).step_by(ROWS) {
        let rows: [&[f64]; ROWS] = std::array::from_fn(|r| &x[(j + r) * stride..][..taps]);
        let mut acc: [__m256d; ROWS] = [_mm256_setzero_pd(); ROWS];
        for c in (0..body).step_by(4) {
            // SAFETY: c + 4 <= body <= taps, the length of h and of every row.
            unsafe {
                let hc = _mm256_loadu_pd(h.as_ptr().add(c));
                for r in 0..ROWS {
                    let xc = _mm256_loadu_pd(rows[r].as_ptr().add(c));
                    acc[r] = _mm256_add_pd(acc[r], _mm256_mul_pd(hc, xc));
                }
            }
        }
        for r in 0..ROWS {
            let mut lanes = [0.0f64; 4];
            // SAFETY: `lanes` holds four f64.
            unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc[r]) };
            let mut s = lanes[0] + lanes[1] + lanes[2] + lanes[3];
            for i in body..taps {
                s += h[i] * rows[r][i];
            }
            out[j + r] = s;
        }
    }
    for j in rows..out.len() {
        out[j] = dot(h, &x[j * stride..][..taps]);
    }
}

#[inline(always)]
fn dot_rows_kernel(h: &[f64], x: &[f64], stride: usize, out: &mut [f64]) {
    let taps = h.len();
    let body = taps / 4 * 4;
    let mut blocks = out.chunks_exact_mut(ROWS);
    let mut j = 0;
    for block in &mut blocks {
        let rows: [&[f64]; ROWS] = std::array::from_fn(|r| &x[(j + r) * stride..][..taps]);
        let mut acc = [[0.0f64; 4]; ROWS];
        for c in (0..body).step_by(4) {
            let hc = &h[c..c + 4];
            for r in 0..ROWS {
                let xc = &rows[r][c..c + 4];
                for l in 0..4 {
                    acc[r][l] += hc[l] * xc[l];
                }
            }
        }
        for r in 0..ROWS {
            let mut s = acc[r][0] + acc[r][1] + acc[r][2] + acc[r][3];
            for i in body..taps {
                s += h[i] * rows[r][i];
            }
            block[r] = s;
        }
        j += ROWS;
    }
    for o in blocks.into_remainder() {
        *o = dot(h, &x[j * stride..][..taps]);
        j += 1;
    }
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
        // The first outputs reach before the signal (zeros there): one at a time.
        while self.next * self.m < self.half && self.next * self.m + self.half < end {
            out.push(self.output(None));
            self.next += 1;
        }
        // The rest whose span has arrived, all inside the signal: together.
        if self.next * self.m + self.half < end {
            let count = (end - 1 - self.half) / self.m + 1 - self.next;
            let from = self.next * self.m - self.half - self.base;
            let at = out.len();
            out.resize(at + count, 0.0);
            dot_rows(&self.h, &self.buf[from..], self.m, &mut out[at..]);
            self.next += count;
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
    fn rows_of_dot_products_are_each_dot_bit_for_bit_in_both_builds() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for taps in [1usize, 3, 4, 5, 33, 65, 257] {
            for stride in [1usize, 2, 3, 8] {
                for rows in [0usize, 1, 3, 4, 5, 9] {
                    let h: Vec<f64> = (0..taps).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let len = rows.saturating_sub(1) * stride + taps;
                    let x: Vec<f64> = (0..len).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let want: Vec<u64> = (0..rows)
                        .map(|j| dot(&h, &x[j * stride..][..taps]).to_bits())
                        .collect();
                    let mut portable = vec![0.0; rows];
                    dot_rows_kernel(&h, &x, stride, &mut portable);
                    let mut chosen = vec![0.0; rows];
                    dot_rows(&h, &x, stride, &mut chosen);
                    let bits = |v: &[f64]| v.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&portable), want, "{taps} taps, stride {stride}");
                    assert_eq!(bits(&chosen), want, "{taps} taps, stride {stride}");
                }
            }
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
