//! Sample-rate conversion: the one converter of lpvox, [`RateConverter`], and [`resample`]
//! (it over one block).
//!
//! The converter is chosen from the two rates, in one place: a pass-through when they match; a
//! decimating FIR ([`super::decimate`]) when the input rate is 2 to 8 times the output's (16 or
//! 48 kHz to 8 kHz, 40 kHz to 20 kHz); otherwise rubato, its synchronous FFT resampler for the
//! rates files have and its asynchronous sinc resampler for rate pairs with no usable common
//! divisor.

use audioadapter_buffers::direct::InterleavedSlice;
use rubato::{
    Async, Fft, FixedAsync, FixedSync, Indexing, Resampler, SincInterpolationParameters,
    WindowFunction,
};

use super::Audio;
use super::decimate::StreamDecimator;
use crate::error::{Error, Result};

/// The FFT resampler works in blocks of `rate / gcd(from, to)` frames on each side; above this
/// it uses the sinc resampler instead. The usual pairs are far below it (44.1 kHz → 20 kHz:
/// 441 and 200; 48 kHz → 20 kHz: 12 and 5); a coprime pair such as 767 999 Hz → 20 kHz would
/// need a 768 000-point block: half a gigabyte and seconds of set-up even for a short file.
pub const MAX_FFT_BLOCK: usize = 4096;

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// Resamples mono audio to `to_hz` with [`RateConverter`] (over one block); returns the input
/// unchanged when the rates already match.
///
/// The output is time-aligned with the input and ⌈len × to / from⌉ samples long. The same
/// converter a block at a time gives the same samples.
pub fn resample(audio: &Audio, to_hz: u32) -> Result<Audio> {
    if audio.sample_rate_hz == to_hz {
        return Ok(audio.clone());
    }
    let mut converter = RateConverter::new(audio.sample_rate_hz, to_hz)?;
    let mut samples = Vec::with_capacity(converter.expected_len(audio.samples.len()) + 1);
    converter.push(&audio.samples, &mut samples)?;
    converter.finish(&mut samples)?;
    Ok(Audio {
        samples,
        sample_rate_hz: to_hz,
        source_channels: audio.source_channels,
    })
}

/// Largest integer ratio the decimating FIR takes (its filter grows with the ratio).
const MAX_DECIMATION: u32 = 8;

/// Sample-rate conversion a block at a time, in bounded memory: the same output whatever the
/// block sizes. See the [module documentation](self) for which converter runs.
#[derive(Debug)]
pub struct RateConverter(Converter);

#[derive(Debug)]
enum Converter {
    Same,
    Decimate(StreamDecimator),
    Resample(StreamResampler),
}

impl RateConverter {
    /// A converter from `from_hz` to `to_hz`.
    pub fn new(from_hz: u32, to_hz: u32) -> Result<Self> {
        Ok(RateConverter(if from_hz == to_hz {
            Converter::Same
        } else if to_hz > 0 && from_hz % to_hz == 0 && from_hz / to_hz <= MAX_DECIMATION {
            Converter::Decimate(StreamDecimator::new((from_hz / to_hz) as usize))
        } else {
            Converter::Resample(StreamResampler::new(from_hz, to_hz)?)
        }))
    }

    /// The output length for `input_len` input samples: ⌈input_len × to / from⌉.
    pub fn expected_len(&self, input_len: usize) -> usize {
        match &self.0 {
            Converter::Same => input_len,
            Converter::Decimate(d) => input_len.div_ceil(d.factor()),
            Converter::Resample(r) => r.expected_len(input_len),
        }
    }

    /// Feeds `input`, appending the output that is ready to `out`.
    pub fn push(&mut self, input: &[f64], out: &mut Vec<f64>) -> Result<()> {
        match &mut self.0 {
            Converter::Same => {
                out.extend_from_slice(input);
                Ok(())
            }
            Converter::Decimate(d) => {
                d.push(input, out);
                Ok(())
            }
            Converter::Resample(r) => r.push(input, out),
        }
    }

    /// Ends the input, appending the rest of the output to `out`.
    pub fn finish(&mut self, out: &mut Vec<f64>) -> Result<()> {
        match &mut self.0 {
            Converter::Same => Ok(()),
            Converter::Decimate(d) => {
                d.finish(out);
                Ok(())
            }
            Converter::Resample(r) => r.finish(out),
        }
    }
}

/// The FFT chunk size asked of rubato (it rounds it to suit the ratio: `input_frames_next`).
const CHUNK_FRAMES: usize = 1024;

/// rubato's resampling a block at a time, in bounded memory: the same output as rubato's
/// `process_all` on the whole signal, whatever the block sizes (rubato's `process_all` schedule: full chunks while
/// more than a chunk is left, then the partial last chunk, then zeros until the start-up delay
/// is trimmed; the output is cut to ⌈len × to / from⌉).
pub(crate) struct StreamResampler {
    from_hz: u32,
    to_hz: u32,
    /// `None` when the rates match: samples pass through.
    fft: Option<Box<dyn Resampler<f64>>>,
    /// Input frames per chunk (constant with `FixedSync::Both`).
    chunk: usize,
    pending: Vec<f64>,
    scratch: Vec<f64>,
    to_trim: usize,
    input_len: usize,
    emitted: usize,
}

impl std::fmt::Debug for StreamResampler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamResampler")
            .field("from_hz", &self.from_hz)
            .field("to_hz", &self.to_hz)
            .field("input_len", &self.input_len)
            .field("emitted", &self.emitted)
            .finish()
    }
}

impl StreamResampler {
    /// A resampler from `from_hz` to `to_hz` (a pass-through when they are equal).
    pub(crate) fn new(from_hz: u32, to_hz: u32) -> Result<Self> {
        let fft = if from_hz == to_hz {
            None
        } else {
            Some(Self::resampler(from_hz, to_hz).map_err(|e| Self::error(from_hz, to_hz, e))?)
        };
        let (to_trim, scratch, chunk) = match &fft {
            Some(f) => (
                f.output_delay(),
                vec![0.0; f.output_frames_max()],
                f.input_frames_next(),
            ),
            None => (0, Vec::new(), CHUNK_FRAMES),
        };
        Ok(StreamResampler {
            from_hz,
            to_hz,
            fft,
            chunk,
            pending: Vec::with_capacity(2 * chunk),
            scratch,
            to_trim,
            input_len: 0,
            emitted: 0,
        })
    }

    /// rubato's FFT resampler, or its sinc resampler for pairs whose FFT blocks would be huge.
    fn resampler(
        from_hz: u32,
        to_hz: u32,
    ) -> std::result::Result<Box<dyn Resampler<f64>>, rubato::ResamplerConstructionError> {
        let (from, to) = (from_hz as usize, to_hz as usize);
        let divisor = gcd(from, to).max(1);
        Ok(if from.max(to) / divisor <= MAX_FFT_BLOCK {
            Box::new(Fft::<f64>::new(from, to, CHUNK_FRAMES, 1, FixedSync::Both)?)
        } else {
            let parameters = SincInterpolationParameters::new(256, WindowFunction::BlackmanHarris2);
            Box::new(Async::<f64>::new_sinc(
                f64::from(to_hz) / f64::from(from_hz),
                1.0,
                &parameters,
                CHUNK_FRAMES,
                1,
                FixedAsync::Input,
            )?)
        })
    }

    fn error(from_hz: u32, to_hz: u32, e: impl std::fmt::Display) -> Error {
        Error::Resample {
            from_hz,
            to_hz,
            reason: e.to_string(),
        }
    }

    /// The output length for `input_len` input samples: ⌈input_len × to / from⌉.
    pub(crate) fn expected_len(&self, input_len: usize) -> usize {
        match &self.fft {
            Some(f) => (f.resample_ratio() * input_len as f64).ceil() as usize,
            None => input_len,
        }
    }

    /// Feeds `input`, appending the output that is ready to `out`.
    pub(crate) fn push(&mut self, input: &[f64], out: &mut Vec<f64>) -> Result<()> {
        self.input_len += input.len();
        if self.fft.is_none() {
            out.extend_from_slice(input);
            self.emitted += input.len();
            return Ok(());
        }
        self.pending.extend_from_slice(input);
        // A full chunk only while more than a chunk is pending: the last chunk, even a full
        // one, goes through `finish` as the partial chunk, as in `process_all`.
        let mut used = 0;
        while self.pending.len() - used > self.chunk {
            self.process(used, None, out)?;
            used += self.chunk;
        }
        self.pending.drain(..used);
        Ok(())
    }

    /// Flushes the last partial chunk and the filter's delay line, appending to `out`.
    pub(crate) fn finish(&mut self, out: &mut Vec<f64>) -> Result<()> {
        let Some(fft) = &self.fft else {
            return Ok(());
        };
        let expected = (fft.resample_ratio() * self.input_len as f64).ceil() as usize;
        let start = out.len();
        if !self.pending.is_empty() {
            let partial = self.pending.len();
            self.pending.resize(self.chunk, 0.0);
            self.process(0, Some(partial), out)?;
        }
        while self.emitted < expected {
            self.pending.clear();
            self.pending.resize(self.chunk, 0.0);
            self.process(0, Some(0), out)?;
        }
        // Cut to the expected length (what `process_all` keeps). Full chunks never produce more
        // than ⌈len × ratio⌉, so the surplus is all in what this call appended.
        let extra = self.emitted - expected;
        debug_assert!(extra <= out.len() - start);
        out.truncate(out.len() - extra.min(out.len() - start));
        self.emitted = expected;
        self.pending.clear();
        Ok(())
    }

    /// One chunk from `pending[offset..]`; the output after the start-up delay goes to `out`.
    fn process(&mut self, offset: usize, partial: Option<usize>, out: &mut Vec<f64>) -> Result<()> {
        let (from_hz, to_hz) = (self.from_hz, self.to_hz);
        let fft = self.fft.as_mut().expect("only called when resampling");
        let chunk = &self.pending[offset..offset + self.chunk];
        let input = InterleavedSlice::new(chunk, 1, self.chunk)
            .map_err(|e| Self::error(from_hz, to_hz, e))?;
        let frames_out = self.scratch.len();
        let mut output = InterleavedSlice::new_mut(&mut self.scratch[..], 1, frames_out)
            .map_err(|e| Self::error(from_hz, to_hz, e))?;
        let indexing = Indexing {
            input_offset: 0,
            output_offset: 0,
            active_channels_mask: None,
            partial_len: partial,
        };
        let (_, produced) = fft
            .process_into_buffer(&input, &mut output, Some(&indexing))
            .map_err(|e| Self::error(from_hz, to_hz, e))?;
        let skip = self.to_trim.min(produced);
        self.to_trim -= skip;
        out.extend_from_slice(&self.scratch[skip..produced]);
        self.emitted += produced - skip;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn a_sine_keeps_its_frequency_and_level_across_rates() {
        let from = 44_100u32;
        let freq = 440.0;
        let n = from as usize / 2;
        let samples: Vec<f64> = (0..n)
            .map(|i| 0.5 * (TAU * freq * i as f64 / f64::from(from)).sin())
            .collect();
        let out = resample(&Audio::mono(samples, from), 20_000).unwrap();
        let expected_len = (n as f64 * 20_000.0 / 44_100.0).ceil() as usize;
        assert!(
            out.samples.len().abs_diff(expected_len) <= 1,
            "{} vs {expected_len}",
            out.samples.len()
        );
        // Fit amplitude and phase over the middle: the level is kept, and the start-up delay is
        // trimmed to within half an output sample (rubato trims whole samples).
        let (mut in_phase, mut quadrature) = (0.0, 0.0);
        let count = 8000;
        for (i, &s) in out.samples.iter().enumerate().skip(500).take(count) {
            let phase = TAU * freq * i as f64 / 20_000.0;
            in_phase += s * phase.sin();
            quadrature += s * phase.cos();
        }
        let amplitude = 2.0 * in_phase.hypot(quadrature) / count as f64;
        let delay_samples = -quadrature.atan2(in_phase) / (TAU * freq / 20_000.0);
        assert!((amplitude - 0.5).abs() < 1e-3, "amplitude {amplitude}");
        assert!(delay_samples.abs() < 0.5, "delay {delay_samples} samples");
    }

    #[test]
    fn a_coprime_rate_pair_is_resampled_quickly_and_accurately() {
        // Found checking slow inputs for the fuzz target: an 8-bit WAV declaring 767 999 Hz made the FFT resampler plan a
        // 768 000-point block (half a gigabyte, seconds for 60 000 samples). The sinc resampler
        // does it in a blink, keeping length, level and timing.
        for (from, to) in [(767_999u32, 20_000u32), (44_101, 8_000), (7_919, 20_000)] {
            assert!(from as usize / gcd(from as usize, to as usize) > MAX_FFT_BLOCK);
            let freq = 440.0;
            let n = from as usize / 4;
            let samples: Vec<f64> = (0..n)
                .map(|i| 0.5 * (TAU * freq * i as f64 / f64::from(from)).sin())
                .collect();
            let start = std::time::Instant::now();
            let out = resample(&Audio::mono(samples, from), to).unwrap();
            let elapsed = start.elapsed();
            assert!(elapsed.as_secs_f64() < 2.0, "{from} -> {to}: {elapsed:?}");
            let expected_len = (n as f64 * f64::from(to) / f64::from(from)).ceil() as usize;
            assert!(
                out.samples.len().abs_diff(expected_len) <= 1,
                "{from} -> {to}: {} vs {expected_len}",
                out.samples.len()
            );
            let (mut in_phase, mut quadrature) = (0.0, 0.0);
            let count = out.samples.len() / 2;
            let rate = f64::from(to);
            for (i, &s) in out.samples.iter().enumerate().skip(count / 2).take(count) {
                let phase = TAU * freq * i as f64 / rate;
                in_phase += s * phase.sin();
                quadrature += s * phase.cos();
            }
            let amplitude = 2.0 * in_phase.hypot(quadrature) / count as f64;
            let delay_samples = -quadrature.atan2(in_phase) / (TAU * freq / rate);
            assert!(
                (amplitude - 0.5).abs() < 5e-3,
                "{from} -> {to}: amplitude {amplitude}"
            );
            assert!(
                delay_samples.abs() < 1.0,
                "{from} -> {to}: delay {delay_samples}"
            );
        }
    }

    #[test]
    fn equal_rates_are_a_copy() {
        let a = Audio::mono(vec![0.1, 0.2, 0.3], 16_000);
        assert_eq!(resample(&a, 16_000).unwrap(), a);
    }

    /// rubato's own whole-clip call, the reference the streaming schedule reproduces.
    fn process_all(x: &[f64], from: u32, to: u32) -> Vec<f64> {
        let input = InterleavedSlice::new(x, 1, x.len()).unwrap();
        let mut resampler = StreamResampler::resampler(from, to).unwrap();
        resampler
            .process_all(&input, x.len(), None)
            .unwrap()
            .take_data()
    }

    /// rubato a block at a time (including the ratios [`RateConverter`] decimates instead).
    #[test]
    fn streaming_in_any_blocks_gives_the_whole_signal_result() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for (from, to, n) in [
            (44_100, 20_000, 30_000),
            (16_000, 8_000, 5000),
            (8_000, 20_000, 1024),
            (48_000, 8_000, 1025),
            (16_000, 20_000, 300),
        ] {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let whole = process_all(&x, from, to);
            for _ in 0..4 {
                let mut r = StreamResampler::new(from, to).unwrap();
                let mut out = Vec::new();
                let mut i = 0;
                while i < n {
                    let len = rng.random_range(1..3000).min(n - i);
                    r.push(&x[i..i + len], &mut out).unwrap();
                    i += len;
                }
                r.finish(&mut out).unwrap();
                assert_eq!(out, whole, "{from} -> {to}, {n} samples");
            }
        }
    }

    #[test]
    fn one_converter_decimates_integer_ratios_and_resamples_the_rest() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        let kind = |from, to| match RateConverter::new(from, to).unwrap().0 {
            Converter::Same => "same",
            Converter::Decimate(_) => "decimate",
            Converter::Resample(_) => "resample",
        };
        assert_eq!(kind(16_000, 16_000), "same");
        assert_eq!(kind(16_000, 8_000), "decimate");
        assert_eq!(kind(48_000, 8_000), "decimate");
        assert_eq!(kind(40_000, 20_000), "decimate");
        assert_eq!(kind(72_000, 8_000), "resample"); // 9 x: beyond the FIR's range
        assert_eq!(kind(44_100, 8_000), "resample");
        assert_eq!(kind(8_000, 16_000), "resample");
        for (from, to) in [
            (16_000, 8_000),
            (48_000, 8_000),
            (44_100, 8_000),
            (8_000, 8_000),
        ] {
            for n in [1usize, 20, 33, 5000] {
                let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let audio = Audio::mono(x.clone(), from);
                let want = resample(&audio, to).unwrap().samples;
                assert_eq!(
                    want.len(),
                    (n as u64 * u64::from(to)).div_ceil(u64::from(from)) as usize
                );
                for max_block in [1usize, 7, 1000] {
                    let mut stream = RateConverter::new(from, to).unwrap();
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
