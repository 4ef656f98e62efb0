//! Training copies of labelled speech, made with lpvox's own transforms, so the network hears
//! other voices, rooms and channels than the few speakers it is trained on:
//!
//! * formant shift ×0.85–1.2 through the synthesizer (residual excitation, so the voice's own
//!   source): a crude vocal-tract length perturbation (Jaitly & Hinton 2013);
//! * tempo ×0.9–1.1 by WSOLA on the residual, the labels' times scaled with it (Ko et al. 2015
//!   perturb speed for the same reason);
//! * pitch ×0.85–1.2 with the formants kept (`pitch`, not in [`AugmentKinds::ALL`]: the
//!   synthesizer's WSOLA and resampling of the residual), so a phone is heard at the F0 of
//!   other voices, and the envelope's harmonics move under its formants;
//! * reverb (the synthesizer's room, hall and plate);
//! * added noise of random colour 3–35 dB below the speech ([`super::noise`]);
//! * band-limiting to 4–6 kHz (a low sample rate somewhere upstream);
//! * telephone-like coding: 300–3400 Hz at 8 kHz through 8-bit µ-law (ITU-T G.711);
//! * level: a slowly wandering gain (±3–12 dB, a talker moving about the microphone) and a
//!   loud noise burst in a pause (a cough, a door), which moves the file's loud level but not
//!   its speech.
//!
//! Every copy draws a random subset of these from a seed, so the set of copies is the same on
//! every run.

use super::data::{PhoneSpan, Utterance};
use super::nettrain::SplitMix64;
use crate::analysis::{AnalysisConfig, Analyzer};
use crate::audio::{Audio, resample};
use crate::error::Result;
use crate::synth::{ReverbKind, SynthConfig, Synthesizer};

/// Which transforms copies may use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AugmentKinds {
    /// Formant shift (vocal-tract length perturbation).
    pub formant: bool,
    /// Tempo change.
    pub tempo: bool,
    /// Reverb.
    pub reverb: bool,
    /// Added noise.
    pub noise: bool,
    /// Band-limiting and telephone coding.
    pub channel: bool,
    /// Gain wander and loud bursts.
    pub level: bool,
    /// Pitch change with the formants kept.
    pub pitch: bool,
}

impl AugmentKinds {
    /// Every transform.
    pub const ALL: AugmentKinds = AugmentKinds {
        formant: true,
        tempo: true,
        reverb: true,
        noise: true,
        channel: true,
        level: true,
        pitch: false,
    };

    /// Parses a comma-separated list of `formant tempo reverb noise channel level pitch` (or
    /// `all`: every one but `pitch`).
    pub fn parse(s: &str) -> std::result::Result<Self, String> {
        let mut k = AugmentKinds {
            formant: false,
            tempo: false,
            reverb: false,
            noise: false,
            channel: false,
            level: false,
            pitch: false,
        };
        for word in s.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            match word {
                "all" => k = AugmentKinds::ALL,
                "formant" => k.formant = true,
                "tempo" => k.tempo = true,
                "reverb" => k.reverb = true,
                "noise" => k.noise = true,
                "channel" => k.channel = true,
                "level" => k.level = true,
                "pitch" => k.pitch = true,
                _ => {
                    return Err(format!(
                        "unknown augmentation {word:?}: expected formant, tempo, reverb, noise, channel, level, pitch or all"
                    ));
                }
            }
        }
        Ok(k)
    }
}

/// One copy's transforms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Augmentation {
    /// Formant scale (1: none).
    pub formant_shift: f64,
    /// Tempo (1: none); the copy lasts 1 / tempo as long.
    pub tempo: f64,
    /// Pitch scale with the formants kept (1: none).
    pub pitch_scale: f64,
    /// Reverb, if any.
    pub reverb: Option<ReverbKind>,
    /// Noise: dB below the speech and the colour pole, if any.
    pub noise: Option<(f64, f64)>,
    /// Band-limit: the rate it is resampled through (Nyquist = the cut-off), if any.
    pub band_limit_hz: Option<u32>,
    /// Telephone coding.
    pub telephone: bool,
    /// Gain wander: its depth in dB, if any.
    pub gain_wander_db: Option<f64>,
    /// A noise burst in a pause: dB above the speech level, if any.
    pub burst_db: Option<f64>,
    /// Seed of the synthesizer and noise.
    pub seed: u64,
}

impl Augmentation {
    /// The copy that changes nothing.
    pub const NONE: Augmentation = Augmentation {
        formant_shift: 1.0,
        tempo: 1.0,
        pitch_scale: 1.0,
        reverb: None,
        noise: None,
        band_limit_hz: None,
        telephone: false,
        gain_wander_db: None,
        burst_db: None,
        seed: 0,
    };

    /// A random copy from `kinds`: each transform is taken with probability ½ (the formant
    /// shift with ¾), and at least one is.
    pub fn random(kinds: &AugmentKinds, rng: &mut SplitMix64) -> Augmentation {
        loop {
            let mut a = Augmentation {
                seed: rng.next_u64(),
                ..Augmentation::NONE
            };
            if kinds.formant && rng.uniform() < 0.75 {
                // Log-uniform over 0.85–1.2.
                a.formant_shift = (0.85f64.ln() + rng.uniform() * (1.2f64 / 0.85).ln()).exp();
            }
            if kinds.tempo && rng.uniform() < 0.5 {
                a.tempo = 0.9 + 0.2 * rng.uniform();
            }
            if kinds.reverb && rng.uniform() < 0.5 {
                a.reverb =
                    Some([ReverbKind::Room, ReverbKind::Hall, ReverbKind::Plate][rng.below(3)]);
            }
            if kinds.noise && rng.uniform() < 0.5 {
                a.noise = Some((3.0 + 32.0 * rng.uniform(), 1.9 * rng.uniform() - 0.95));
            }
            if kinds.channel && rng.uniform() < 0.5 {
                if rng.uniform() < 0.5 {
                    a.telephone = true;
                } else {
                    a.band_limit_hz = Some([8_000, 11_025, 12_000][rng.below(3)]);
                }
            }
            if kinds.level && rng.uniform() < 0.5 {
                if rng.uniform() < 0.5 {
                    a.gain_wander_db = Some(3.0 + 9.0 * rng.uniform());
                } else {
                    a.burst_db = Some(10.0 * rng.uniform());
                }
            }
            // Drawn last, so the other kinds' draws are those of a set without it.
            if kinds.pitch && rng.uniform() < 0.5 {
                // Log-uniform over 0.85–1.2 (the formant shift's range): a 120 Hz voice to
                // 102–144 Hz, 190 Hz to 162–228 Hz. ×0.7–1.45 made more false closures
                // (docs/lipsync-model.md, "Pitch-changed copies").
                a.pitch_scale = (0.85f64.ln() + rng.uniform() * (1.2f64 / 0.85).ln()).exp();
            }
            if a.formant_shift != 1.0
                || a.pitch_scale != 1.0
                || a.tempo != 1.0
                || a.reverb.is_some()
                || a.noise.is_some()
                || a.band_limit_hz.is_some()
                || a.telephone
                || a.gain_wander_db.is_some()
                || a.burst_db.is_some()
            {
                return a;
            }
        }
    }

    /// Applies the copy's transforms to `audio` and its alignment.
    pub fn apply(&self, audio: &Audio, utterance: &Utterance) -> Result<(Audio, Utterance)> {
        let rate = audio.sample_rate_hz;
        let mut out = audio.clone();
        let mut labels = utterance.clone();
        if self.formant_shift != 1.0
            || self.tempo != 1.0
            || self.pitch_scale != 1.0
            || self.reverb.is_some()
        {
            let analysis_config = AnalysisConfig {
                frame_rate_hz: 100.0,
                ..AnalysisConfig::for_rate(rate)
            };
            let analysis = Analyzer::new(analysis_config)?.analyze(&out.samples);
            let synth = SynthConfig {
                formant_shift: self.formant_shift,
                tempo: self.tempo,
                pitch_scale: self.pitch_scale,
                reverb: self.reverb.unwrap_or(ReverbKind::None),
                seed: self.seed,
                ..SynthConfig::default()
            };
            out.samples = Synthesizer::new(synth)?.synthesize(&analysis);
            if self.tempo != 1.0 {
                let scale = 1.0 / self.tempo;
                labels.phones = utterance
                    .phones
                    .iter()
                    .map(|p| PhoneSpan {
                        start_s: p.start_s * scale,
                        end_s: p.end_s * scale,
                        phone: p.phone.clone(),
                    })
                    .collect();
            }
        }
        let len = out.samples.len();
        if let Some(through) = self.band_limit_hz {
            out = resample(&resample(&out, through)?, rate)?;
        }
        if self.telephone {
            out = telephone(&out)?;
        }
        // A round trip through another rate may round the length up.
        out.samples.resize(len, 0.0);
        if let Some((snr_db, pole)) = self.noise {
            out = super::noise::add_noise(&out, snr_db, pole, self.seed ^ 0x9e37);
        }
        if let Some(depth) = self.gain_wander_db {
            gain_wander(&mut out, depth, self.seed ^ 0x51);
        }
        if let Some(db) = self.burst_db {
            burst_in_a_pause(&mut out, &labels, db, self.seed ^ 0xb0);
        }
        Ok((out, labels))
    }
}

/// Multiplies `audio` by a gain wandering within ±`depth_db`: random values every 0.5 s,
/// linearly interpolated in dB.
pub fn gain_wander(audio: &mut Audio, depth_db: f64, seed: u64) {
    let mut rng = SplitMix64(seed);
    let step = (audio.sample_rate_hz as usize / 2).max(1);
    let knots: Vec<f64> = (0..audio.samples.len() / step + 2)
        .map(|_| depth_db * (2.0 * rng.uniform() - 1.0))
        .collect();
    for (i, x) in audio.samples.iter_mut().enumerate() {
        let (k, f) = (i / step, (i % step) as f64 / step as f64);
        let db = knots[k] * (1.0 - f) + knots[k + 1] * f;
        *x *= 10f64.powf(db / 20.0);
    }
}

/// Adds a burst of white noise, 0.15–0.4 s long and `db` above the speech level
/// ([`super::noise::speech_rms`]), inside the longest pause of `labels` that holds it (none
/// when no pause is long enough): the labels stay silence there.
pub fn burst_in_a_pause(audio: &mut Audio, labels: &Utterance, db: f64, seed: u64) {
    let mut rng = SplitMix64(seed);
    let rate = f64::from(audio.sample_rate_hz);
    let seconds = 0.15 + 0.25 * rng.uniform();
    let Some(pause) = labels
        .phones
        .iter()
        .filter(|p| super::classes::normalise_phone(&p.phone) == "sil")
        .filter(|p| p.end_s - p.start_s >= seconds + 0.1)
        .max_by(|a, b| (a.end_s - a.start_s).total_cmp(&(b.end_s - b.start_s)))
    else {
        return;
    };
    let level =
        super::noise::speech_rms(&audio.samples, audio.sample_rate_hz) * 10f64.powf(db / 20.0);
    let room = pause.end_s - pause.start_s - seconds - 0.1;
    let start = ((pause.start_s + 0.05 + room * rng.uniform()) * rate) as usize;
    let end = (start + (seconds * rate) as usize).min(audio.samples.len());
    let amplitude = level * 3f64.sqrt(); // uniform on ±a has RMS a/√3
    for x in audio.samples.iter_mut().take(end).skip(start) {
        *x += amplitude * (2.0 * rng.uniform() - 1.0);
    }
}

/// Telephone-like coding: down to 8 kHz, a 300 Hz high-pass (second-order Butterworth) for the
/// band's lower edge (the resampler's low-pass near 4 kHz is its upper one), 8-bit µ-law
/// (G.711, µ = 255) and back to the original rate.
pub fn telephone(audio: &Audio) -> Result<Audio> {
    let rate = audio.sample_rate_hz;
    let mut narrow = resample(audio, 8_000)?;
    // Bilinear-transform Butterworth high-pass at 300 Hz (RBJ cookbook, Q = 1/√2).
    let w0 = std::f64::consts::TAU * 300.0 / 8_000.0;
    let alpha = w0.sin() / std::f64::consts::SQRT_2;
    let cos = w0.cos();
    let a0 = 1.0 + alpha;
    let (b0, b1, b2) = (
        (1.0 + cos) / 2.0 / a0,
        -(1.0 + cos) / a0,
        (1.0 + cos) / 2.0 / a0,
    );
    let (a1, a2) = (-2.0 * cos / a0, (1.0 - alpha) / a0);
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    let peak = narrow
        .samples
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-9);
    for v in narrow.samples.iter_mut() {
        let x = *v;
        let y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
        (x2, x1, y2, y1) = (x1, x, y1, y);
        *v = mu_law_8bit(y / peak) * peak;
    }
    resample(&narrow, rate)
}

/// A sample in [−1, 1] through 8-bit µ-law (µ = 255) and back.
pub fn mu_law_8bit(x: f64) -> f64 {
    const MU: f64 = 255.0;
    let x = x.clamp(-1.0, 1.0);
    let y = x.signum() * (1.0 + MU * x.abs()).ln() / (1.0 + MU).ln();
    // 256 levels over [−1, 1].
    let q = (y * 127.5).round() / 127.5;
    q.signum() * ((1.0 + MU).powf(q.abs()) - 1.0) / MU
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(hz: f64, rate: u32, seconds: f64) -> Audio {
        let n = (f64::from(rate) * seconds) as usize;
        Audio::mono(
            (0..n)
                .map(|i| 0.3 * (std::f64::consts::TAU * hz * i as f64 / f64::from(rate)).sin())
                .collect(),
            rate,
        )
    }

    /// A one-speaker utterance labelled with `(start, end, phone)` spans.
    fn utterance(phones: &[(f64, f64, &str)]) -> Utterance {
        Utterance {
            id: "u".into(),
            speaker: "s".into(),
            set: "x".into(),
            sex: String::new(),
            wav: "u.wav".into(),
            phones: phones
                .iter()
                .map(|&(start_s, end_s, phone)| PhoneSpan {
                    start_s,
                    end_s,
                    phone: phone.into(),
                })
                .collect(),
        }
    }

    fn rms(x: &[f64]) -> f64 {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
    }

    #[test]
    fn telephone_coding_keeps_the_voice_band_and_cuts_above_and_below() {
        let rate = 16_000;
        for (hz, keep) in [(1000.0, true), (6000.0, false), (100.0, false)] {
            let a = tone(hz, rate, 0.5);
            let t = telephone(&a).unwrap();
            assert_eq!(t.sample_rate_hz, rate);
            let mid = &t.samples[2000..6000];
            let ratio = rms(mid) / rms(&a.samples[2000..6000]);
            if keep {
                assert!((ratio - 1.0).abs() < 0.1, "{hz} Hz kept at {ratio}");
            } else {
                assert!(ratio < 0.3, "{hz} Hz should be cut, got {ratio}");
            }
        }
        // µ-law: 8 bits of relative precision, small values kept finely.
        for x in [0.001, 0.01, 0.5, -0.9] {
            let y = mu_law_8bit(x);
            assert!((y - x).abs() <= 0.04 * x.abs() + 1e-4, "{x} -> {y}");
        }
    }

    #[test]
    fn tempo_copies_scale_the_labels_and_the_length() {
        let rate = 16_000;
        let audio = tone(220.0, rate, 1.0);
        let utt = utterance(&[(0.0, 0.4, "AA"), (0.4, 1.0, "sil")]);
        let aug = Augmentation {
            tempo: 0.8,
            seed: 1,
            ..Augmentation::NONE
        };
        let (out, labels) = aug.apply(&audio, &utt).unwrap();
        let seconds = out.samples.len() as f64 / f64::from(rate);
        assert!((seconds - 1.25).abs() < 0.02, "{seconds} s");
        assert!((labels.phones[0].end_s - 0.5).abs() < 1e-12);
        assert!((labels.phones[1].end_s - 1.25).abs() < 1e-12);
        // Random copies are reproducible and always change something.
        let mut r1 = SplitMix64(5);
        let mut r2 = SplitMix64(5);
        for _ in 0..50 {
            let a = Augmentation::random(&AugmentKinds::ALL, &mut r1);
            assert_eq!(a, Augmentation::random(&AugmentKinds::ALL, &mut r2));
            assert!((0.85..=1.2).contains(&a.formant_shift) && (0.9..=1.1).contains(&a.tempo));
        }
        assert!(AugmentKinds::parse("formant,noise").unwrap().noise);
        // A burst lands inside the pause, at the level asked for.
        let mut quiet = tone(220.0, rate, 1.0);
        for x in &mut quiet.samples[6400..] {
            *x = 0.0;
        }
        let speech = super::super::noise::speech_rms(&quiet.samples, rate);
        let mut loud = quiet.clone();
        burst_in_a_pause(&mut loud, &utt, 6.0, 3);
        let added: Vec<usize> = (0..16_000)
            .filter(|&i| loud.samples[i] != quiet.samples[i])
            .collect();
        let (first, last) = (added[0], *added.last().unwrap());
        assert!(first >= 6400 && last < 16_000, "{first}..{last}");
        let burst: Vec<f64> = added.iter().map(|&i| loud.samples[i]).collect();
        let db = 20.0 * (rms(&burst) / speech).log10();
        assert!((db - 6.0).abs() < 0.5, "{db} dB");
        assert!(AugmentKinds::parse("wobble").is_err());
    }

    #[test]
    fn pitch_copies_move_the_f0_and_keep_the_length_and_the_labels() {
        let rate = 16_000;
        // A pulse train at 120 Hz through a vowel-like resonance, 1 s.
        let n = rate as usize;
        let mut x = vec![0.0; n];
        for i in (0..n).step_by((rate / 120) as usize) {
            x[i] = 1.0;
        }
        let (r, w) = (0.97f64, std::f64::consts::TAU * 700.0 / f64::from(rate));
        let (mut y1, mut y2) = (0.0, 0.0);
        for v in x.iter_mut() {
            let y = *v + 2.0 * r * w.cos() * y1 - r * r * y2;
            (y2, y1) = (y1, y);
            *v = 0.05 * y;
        }
        let audio = Audio::mono(x, rate);
        let utt = utterance(&[(0.0, 1.0, "AA")]);
        let f0 = |a: &Audio| {
            let analysis = Analyzer::new(AnalysisConfig {
                frame_rate_hz: 100.0,
                ..AnalysisConfig::for_rate(rate)
            })
            .unwrap()
            .analyze(&a.samples);
            let mut v: Vec<f64> = analysis.frames.iter().filter_map(|f| f.f0_hz).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let before = f0(&audio);
        assert!((before - 120.0).abs() < 3.0, "{before} Hz");
        for scale in [0.75, 1.4] {
            let aug = Augmentation {
                pitch_scale: scale,
                seed: 1,
                ..Augmentation::NONE
            };
            let (out, labels) = aug.apply(&audio, &utt).unwrap();
            assert_eq!(out.samples.len(), audio.samples.len());
            assert_eq!(labels, utt);
            let after = f0(&out);
            assert!(
                (after / before / scale - 1.0).abs() < 0.03,
                "x{scale}: {before} -> {after} Hz"
            );
        }
        // About half the copies change the pitch; without `pitch` none does.
        let with = AugmentKinds::parse("all,pitch").unwrap();
        let (mut r1, mut r2) = (SplitMix64(9), SplitMix64(9));
        let mut changed = 0;
        for _ in 0..200 {
            let a = Augmentation::random(&with, &mut r1);
            assert!((0.85..=1.2).contains(&a.pitch_scale));
            changed += usize::from(a.pitch_scale != 1.0);
            let b = Augmentation::random(&AugmentKinds::ALL, &mut r2);
            assert_eq!(b.pitch_scale, 1.0);
        }
        assert!((60..=140).contains(&changed), "{changed} of 200 copies");
    }
}
