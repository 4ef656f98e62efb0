//! Sample-rate conversion with rubato: its synchronous FFT resampler for the rates files have,
//! its asynchronous sinc resampler for rate pairs with no usable common divisor.

use audioadapter_buffers::direct::InterleavedSlice;
use rubato::{
    Async, Fft, FixedAsync, FixedSync, Resampler, SincInterpolationParameters, WindowFunction,
};

use super::Audio;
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

/// Resamples mono audio to `to_hz`; returns the input unchanged when the rates already match.
///
/// Uses rubato's FFT resampler (fixed ratio, band-limited) when the two rates share a divisor
/// that keeps its blocks at most [`MAX_FFT_BLOCK`] frames, else its sinc resampler (256 taps).
/// Both trim their own start-up delay, so the output is time-aligned with the input and
/// `len × to / from` samples long (rounded up).
pub fn resample(audio: &Audio, to_hz: u32) -> Result<Audio> {
    let from_hz = audio.sample_rate_hz;
    if from_hz == to_hz {
        return Ok(audio.clone());
    }
    let err = |reason: String| Error::Resample {
        from_hz,
        to_hz,
        reason,
    };
    let frames = audio.samples.len();
    let input =
        InterleavedSlice::new(&audio.samples[..], 1, frames).map_err(|e| err(e.to_string()))?;
    let (from, to) = (from_hz as usize, to_hz as usize);
    let divisor = gcd(from, to).max(1);
    let mut resampler: Box<dyn Resampler<f64>> = if from.max(to) / divisor <= MAX_FFT_BLOCK {
        Box::new(
            Fft::<f64>::new(from, to, 1024, 1, FixedSync::Both).map_err(|e| err(e.to_string()))?,
        )
    } else {
        let parameters = SincInterpolationParameters::new(256, WindowFunction::BlackmanHarris2);
        Box::new(
            Async::<f64>::new_sinc(
                f64::from(to_hz) / f64::from(from_hz),
                1.0,
                &parameters,
                1024,
                1,
                FixedAsync::Input,
            )
            .map_err(|e| err(e.to_string()))?,
        )
    };
    let output = resampler
        .process_all(&input, frames, None)
        .map_err(|e| err(e.to_string()))?;
    Ok(Audio {
        samples: output.take_data(),
        sample_rate_hz: to_hz,
        source_channels: audio.source_channels,
    })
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
}
