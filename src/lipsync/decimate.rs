//! Getting audio to the lip-sync analysis rate cheaply.
//!
//! The lip-sync path analyses at a low rate (the built-in set: 8 kHz). Most inputs are at an
//! integer multiple of it (16, 24, 32, 48 kHz), where a windowed-sinc low-pass evaluated only
//! at the kept samples (a decimating FIR) does the job at a fraction of the cost of a general
//! resampler; other rates go through the core's rubato resampler. Phase is linear and the
//! output is aligned with the input (the filter is centred), so frame times do not move.

use crate::audio::{Audio, RateConvert, StreamResampler, resample};
use crate::error::Result;

/// Half-length of the decimation filter, in output samples (taps = 2 · HALF · M + 1).
const HALF: usize = 16;

/// The low-pass of a decimation by `m`: cutoff at 0.9 × the output Nyquist, Blackman
/// window, unit gain at DC.
pub fn decimation_filter(m: usize) -> Vec<f64> {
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
pub fn decimate(x: &[f64], m: usize) -> Vec<f64> {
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

/// `audio` at `rate_hz`: unchanged, decimated by an integer factor up to 8, or resampled.
pub fn to_rate(audio: &Audio, rate_hz: u32) -> Result<Audio> {
    if audio.sample_rate_hz == rate_hz {
        return Ok(audio.clone());
    }
    if audio.sample_rate_hz % rate_hz == 0 {
        let m = (audio.sample_rate_hz / rate_hz) as usize;
        if m <= 8 {
            return Ok(Audio {
                samples: decimate(&audio.samples, m),
                sample_rate_hz: rate_hz,
                source_channels: audio.source_channels,
            });
        }
    }
    resample(audio, rate_hz)
}

/// [`to_rate`] a block at a time: the same samples, whatever the blocks.
#[derive(Debug)]
pub enum RateStream {
    /// The rates match.
    Same,
    /// Integer decimation by the windowed-sinc filter of [`decimate`].
    Decimate(StreamDecimator),
    /// Any other ratio.
    Resample(StreamResampler),
}

impl RateStream {
    /// The converter [`to_rate`] would use from `from_hz` to `rate_hz`.
    pub fn new(from_hz: u32, rate_hz: u32) -> Result<Self> {
        if from_hz == rate_hz {
            return Ok(RateStream::Same);
        }
        if from_hz % rate_hz == 0 {
            let m = (from_hz / rate_hz) as usize;
            if m <= 8 {
                return Ok(RateStream::Decimate(StreamDecimator::new(m)));
            }
        }
        Ok(RateStream::Resample(StreamResampler::new(
            from_hz, rate_hz,
        )?))
    }
}

impl RateConvert for RateStream {
    fn push(&mut self, input: &[f64], out: &mut Vec<f64>) -> Result<()> {
        match self {
            RateStream::Same => {
                out.extend_from_slice(input);
                Ok(())
            }
            RateStream::Decimate(d) => {
                d.push(input, out);
                Ok(())
            }
            RateStream::Resample(r) => r.push(input, out),
        }
    }

    fn finish(&mut self, out: &mut Vec<f64>) -> Result<()> {
        match self {
            RateStream::Same => Ok(()),
            RateStream::Decimate(d) => {
                d.finish(out);
                Ok(())
            }
            RateStream::Resample(r) => r.finish(out),
        }
    }
}

/// A fourth-order Butterworth high-pass as two biquad sections (bilinear transform with
/// pre-warping, Q = 0.5412 and 1.3066; transposed direct form II), run sample by sample so a
/// signal filtered a block at a time is filtered exactly as a whole. The lip-sync's front end
/// uses it to take out rumble below the voice (wind, handling, a table knocked): a recording
/// whose energy is mostly below 80 Hz otherwise has its level and LPC envelope set by it.
#[derive(Clone, Debug)]
pub struct HighPass {
    /// Per section: b0, b1, b2, a1, a2.
    coefficients: [[f64; 5]; 2],
    state: [[f64; 2]; 2],
}

impl HighPass {
    /// A high-pass at `corner_hz` for samples at `sample_rate_hz`.
    pub fn new(corner_hz: f64, sample_rate_hz: u32) -> Self {
        let k = (std::f64::consts::PI * corner_hz / f64::from(sample_rate_hz)).tan();
        let section = |q: f64| {
            let norm = 1.0 / (1.0 + k / q + k * k);
            [
                norm,
                -2.0 * norm,
                norm,
                2.0 * (k * k - 1.0) * norm,
                (1.0 - k / q + k * k) * norm,
            ]
        };
        HighPass {
            coefficients: [
                section(0.541_196_100_146_197),
                section(1.306_562_964_876_376_5),
            ],
            state: [[0.0; 2]; 2],
        }
    }

    /// Filters `x` in place, carrying the state on from the previous call.
    pub fn process(&mut self, x: &mut [f64]) {
        for v in x.iter_mut() {
            let mut y = *v;
            for (c, s) in self.coefficients.iter().zip(self.state.iter_mut()) {
                let out = c[0] * y + s[0];
                s[0] = c[1] * y - c[3] * out + s[1];
                s[1] = c[2] * y - c[4] * out;
                y = out;
            }
            *v = y;
        }
    }
}

/// The lip-sync's front end: `audio` at `rate_hz` ([`to_rate`]), high-passed at
/// `high_pass_hz` when it is above zero.
pub fn front_end(audio: &Audio, rate_hz: u32, high_pass_hz: f64) -> Result<Audio> {
    let mut out = to_rate(audio, rate_hz)?;
    if high_pass_hz > 0.0 {
        HighPass::new(high_pass_hz, rate_hz).process(&mut out.samples);
    }
    Ok(out)
}

/// [`front_end`] a block at a time: the same samples, whatever the blocks.
#[derive(Debug)]
pub struct FrontEndStream {
    rate: RateStream,
    high_pass: Option<HighPass>,
}

impl FrontEndStream {
    /// The front end from `from_hz` to `rate_hz`, high-passed at `high_pass_hz` (0: none).
    pub fn new(from_hz: u32, rate_hz: u32, high_pass_hz: f64) -> Result<Self> {
        Ok(FrontEndStream {
            rate: RateStream::new(from_hz, rate_hz)?,
            high_pass: (high_pass_hz > 0.0).then(|| HighPass::new(high_pass_hz, rate_hz)),
        })
    }
}

impl RateConvert for FrontEndStream {
    fn push(&mut self, input: &[f64], out: &mut Vec<f64>) -> Result<()> {
        let from = out.len();
        self.rate.push(input, out)?;
        if let Some(h) = &mut self.high_pass {
            h.process(&mut out[from..]);
        }
        Ok(())
    }

    fn finish(&mut self, out: &mut Vec<f64>) -> Result<()> {
        let from = out.len();
        self.rate.finish(out)?;
        if let Some(h) = &mut self.high_pass {
            h.process(&mut out[from..]);
        }
        Ok(())
    }
}

/// [`decimate`] a block at a time.
#[derive(Debug)]
pub struct StreamDecimator {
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
    pub fn new(m: usize) -> Self {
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
    pub fn push(&mut self, input: &[f64], out: &mut Vec<f64>) {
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
    pub fn finish(&mut self, out: &mut Vec<f64>) {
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

    #[test]
    fn the_high_pass_cuts_rumble_keeps_the_voice_and_streams() {
        let rate = 16_000;
        let tone = |hz: f64| -> Vec<f64> {
            (0..16_000)
                .map(|i| (std::f64::consts::TAU * hz * i as f64 / f64::from(rate)).sin())
                .collect()
        };
        let gain_db = |hz: f64| {
            let mut x = tone(hz);
            HighPass::new(70.0, rate).process(&mut x);
            let tail = &x[8000..];
            let rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
            20.0 * (rms * 2f64.sqrt()).log10()
        };
        // Butterworth: −3 dB at the corner, 24 dB per octave below it, flat above.
        assert!((gain_db(70.0) + 3.01).abs() < 0.1, "{}", gain_db(70.0));
        assert!(gain_db(17.5) < -46.0, "{}", gain_db(17.5));
        assert!(gain_db(300.0).abs() < 0.05, "{}", gain_db(300.0));
        assert!(gain_db(4000.0).abs() < 0.01, "{}", gain_db(4000.0));
        // Blocks of any size give the whole-signal output.
        let x = tone(50.0);
        let mut whole = x.clone();
        HighPass::new(70.0, rate).process(&mut whole);
        let mut h = HighPass::new(70.0, rate);
        let mut parts = Vec::new();
        for block in x.chunks(97) {
            let mut b = block.to_vec();
            h.process(&mut b);
            parts.extend(b);
        }
        assert_eq!(parts, whole);
    }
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
    fn other_ratios_fall_back_to_the_resampler() {
        let a = Audio::mono(sine(440.0, 44_100.0, 44_100), 44_100);
        let b = to_rate(&a, 8000).unwrap();
        assert_eq!(b.sample_rate_hz, 8000);
        assert!(b.samples.len().abs_diff(8000) <= 1);
        let c = to_rate(&Audio::mono(sine(440.0, 16_000.0, 16_000), 16_000), 8000).unwrap();
        assert_eq!(c.samples.len(), 8000);
    }

    #[test]
    fn the_stream_gives_to_rate_s_samples_in_any_blocks() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for (from, to) in [
            (16_000, 8_000),
            (48_000, 8_000),
            (44_100, 8_000),
            (8_000, 8_000),
        ] {
            for n in [1usize, 20, 33, 5000] {
                let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let want = to_rate(&Audio::mono(x.clone(), from), to).unwrap().samples;
                for max_block in [1usize, 7, 1000] {
                    let mut stream = RateStream::new(from, to).unwrap();
                    let mut got = Vec::new();
                    let mut i = 0;
                    while i < n {
                        let b = rng.random_range(1..=max_block).min(n - i);
                        stream.push(&x[i..i + b], &mut got).unwrap();
                        i += b;
                    }
                    stream.finish(&mut got).unwrap();
                    assert_eq!(
                        got, want,
                        "{from} -> {to}, {n} samples, blocks up to {max_block}"
                    );
                }
            }
        }
    }
}
