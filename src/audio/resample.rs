//! Sample-rate conversion with rubato's synchronous FFT resampler.

use audioadapter_buffers::direct::InterleavedSlice;
use rubato::{Fft, FixedSync, Resampler};

use super::Audio;
use crate::error::{Error, Result};

/// Resamples mono audio to `to_hz`; returns the input unchanged when the rates already match.
///
/// Uses rubato's FFT resampler (fixed ratio, band-limited), which trims its own start-up delay
/// so the output is time-aligned with the input and `len × to / from` samples long (rounded up).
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
    let mut resampler = Fft::<f64>::new(from_hz as usize, to_hz as usize, 1024, 1, FixedSync::Both)
        .map_err(|e| err(e.to_string()))?;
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
    fn equal_rates_are_a_copy() {
        let a = Audio::mono(vec![0.1, 0.2, 0.3], 16_000);
        assert_eq!(resample(&a, 16_000).unwrap(), a);
    }
}
