//! Added noise, for multi-condition training (`lpvox train --augment N`) and for measuring
//! robustness (`lpvox eval --noise-db SNR`).
//!
//! A model that has only heard clean pauses takes another recording's hiss for a fricative;
//! training copies with noise floors of random colour and level teach the rest and silence
//! classes what pauses sound like elsewhere.

use rand::{RngExt, SeedableRng};

use crate::audio::Audio;

/// The speech level of `samples`: the RMS of the louder half of its 10 ms blocks (pauses do
/// not lower it).
pub fn speech_rms(samples: &[f64], sample_rate_hz: u32) -> f64 {
    let block = (sample_rate_hz as usize / 100).max(1);
    let mut powers: Vec<f64> = samples
        .chunks(block)
        .map(|b| b.iter().map(|x| x * x).sum::<f64>() / b.len() as f64)
        .collect();
    if powers.is_empty() {
        return 0.0;
    }
    powers.sort_by(|a, b| b.total_cmp(a));
    let half = powers.len().div_ceil(2);
    (powers[..half].iter().sum::<f64>() / half as f64).sqrt()
}

/// `audio` plus Gaussian noise `snr_db` below its `speech_rms`, coloured by a one-pole
/// filter with pole `pole` (0 white, towards 1 ever darker, towards −1 ever brighter; the
/// noise's power is the same),
/// from a generator seeded with `seed`.
pub fn add_noise(audio: &Audio, snr_db: f64, pole: f64, seed: u64) -> Audio {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let level = speech_rms(&audio.samples, audio.sample_rate_hz) * 10f64.powf(-snr_db / 20.0);
    let gain = level * (1.0 - pole * pole).sqrt();
    let mut state = 0.0;
    let samples = audio
        .samples
        .iter()
        .map(|x| {
            // Box–Muller.
            let u: f64 = rng.random::<f64>().max(1e-300);
            let v: f64 = rng.random();
            let g = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
            state = pole * state + g;
            x + gain * state
        })
        .collect();
    Audio {
        samples,
        ..audio.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_lands_at_the_requested_snr_whatever_its_colour() {
        // A "speech" burst half the time, silence the rest.
        let samples: Vec<f64> = (0..32_000)
            .map(|i| {
                if (i / 4000) % 2 == 0 {
                    0.3 * (i as f64 * 0.05).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let clean = Audio::mono(samples, 16_000);
        let level = speech_rms(&clean.samples, 16_000);
        assert!((level - 0.3 / 2f64.sqrt()).abs() < 0.01, "{level}");
        for pole in [0.0, 0.9] {
            let noisy = add_noise(&clean, 30.0, pole, 7);
            let noise: Vec<f64> = noisy
                .samples
                .iter()
                .zip(&clean.samples)
                .map(|(a, b)| a - b)
                .collect();
            let rms = (noise.iter().map(|x| x * x).sum::<f64>() / noise.len() as f64).sqrt();
            let snr = 20.0 * (level / rms).log10();
            assert!((snr - 30.0).abs() < 0.5, "pole {pole}: {snr} dB");
        }
        assert_eq!(
            add_noise(&clean, 30.0, 0.5, 3),
            add_noise(&clean, 30.0, 0.5, 3)
        );
    }
}
