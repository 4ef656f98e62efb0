//! Tests that would catch a wrong synthesizer.

use super::*;
use crate::analysis::{AnalysisConfig, Analyzer};

fn sample(name: &str) -> crate::Audio {
    crate::read_audio(format!("{}/samples/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn analyze(audio: &crate::Audio, config: AnalysisConfig) -> Analysis {
    Analyzer::new(config).unwrap().analyze_audio(audio).unwrap()
}

fn snr_db(reference: &[f64], test: &[f64]) -> f64 {
    assert_eq!(reference.len(), test.len());
    let signal: f64 = reference.iter().map(|x| x * x).sum();
    let noise: f64 = reference
        .iter()
        .zip(test)
        .map(|(a, b)| (a - b) * (a - b))
        .sum();
    10.0 * (signal / noise.max(1e-300)).log10()
}

#[test]
fn residual_excitation_with_no_change_reconstructs_the_input() {
    for (name, rate) in [
        ("slt-fox-16k-s16.wav", 20_000),
        ("ked-hello-16k-s16.wav", 20_000),
        ("ked-hello-16k-s16.wav", 16_000),
    ] {
        let analysis = analyze(&sample(name), AnalysisConfig::for_rate(rate));
        let out = Synthesizer::new(SynthConfig::default())
            .unwrap()
            .synthesize(&analysis);
        let snr = snr_db(&analysis.signal, &out);
        assert!(snr >= 60.0, "{name} at {rate} Hz: SNR {snr:.1} dB");
    }
}

#[test]
fn an_empty_analysis_gives_empty_output() {
    let analysis = Analyzer::new(AnalysisConfig::default())
        .unwrap()
        .analyze::<f64>(&[]);
    assert!(
        Synthesizer::new(SynthConfig::default())
            .unwrap()
            .synthesize(&analysis)
            .is_empty()
    );
}

fn vocoder(overrides: impl FnOnce(&mut SynthConfig)) -> SynthConfig {
    let mut cfg = SynthConfig {
        excitation: Excitation::Vocoder,
        ..SynthConfig::default()
    };
    overrides(&mut cfg);
    cfg
}

fn synth_config_fps(fps: f64) -> AnalysisConfig {
    AnalysisConfig {
        frame_rate_hz: fps,
        ..AnalysisConfig::default()
    }
}

/// Voiced frames' F0 in a signal at the default analysis settings.
fn voiced_f0(signal: &[f64]) -> Vec<f64> {
    Analyzer::new(AnalysisConfig::default())
        .unwrap()
        .analyze(signal)
        .frames
        .iter()
        .filter_map(|f| f.f0_hz)
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn a_fixed_pitch_gives_that_f0_in_every_voiced_frame() {
    for name in ["slt-fox-16k-s16.wav", "ked-hello-16k-s16.wav"] {
        let analysis = analyze(&sample(name), synth_config_fps(100.0));
        for (excitation, shape) in [
            (Excitation::Vocoder, PulseShape::Impulse),
            (Excitation::Vocoder, PulseShape::Glottal),
            (Excitation::Residual, PulseShape::Impulse),
        ] {
            let cfg = vocoder(|c| {
                c.pitch_hz = Some(100.0);
                c.pulse = shape;
                c.excitation = excitation;
            });
            let out = Synthesizer::new(cfg).unwrap().synthesize(&analysis);
            let f0 = voiced_f0(&out);
            assert!(f0.len() > 50, "{name}: only {} voiced frames", f0.len());
            let within = f0
                .iter()
                .filter(|f| (*f / 100.0 - 1.0).abs() <= 0.02)
                .count();
            let share = within as f64 / f0.len() as f64;
            // PSOLA lowering a 170 Hz voice to 100 Hz leaves gaps between the re-spaced periods
            // that the tracker reads less cleanly than a synthetic pulse train.
            let floor = if excitation == Excitation::Residual {
                0.8
            } else {
                0.95
            };
            assert!(
                share >= floor,
                "{name} {excitation:?} {shape:?}: {share:.3} of voiced frames within 2 %"
            );
            let m = median(f0);
            assert!(
                (m / 100.0 - 1.0).abs() < 0.01,
                "{name} {excitation:?} {shape:?}: median {m}"
            );
        }
    }
}

/// Frame RMS in dB over 20 ms blocks at 20 kHz.
fn block_db(x: &[f64]) -> Vec<f64> {
    x.chunks(400)
        .map(|c| 10.0 * (c.iter().map(|v| v * v).sum::<f64>() / c.len() as f64 + 1e-12).log10())
        .collect()
}

#[test]
fn synthetic_excitations_keep_the_level_of_every_loud_frame() {
    let analysis = analyze(&sample("ked-hello-16k-s16.wav"), synth_config_fps(100.0));
    let reference = block_db(&analysis.signal);
    let loudest = reference.iter().copied().fold(f64::MIN, f64::max);
    for excitation in [Excitation::Vocoder, Excitation::Noise, Excitation::Pulse] {
        for mix in [Mix::None, Mix::Bands] {
            let cfg = vocoder(|c| {
                c.excitation = excitation;
                c.mix = mix;
            });
            let out = Synthesizer::new(cfg).unwrap().synthesize(&analysis);
            assert_eq!(out.len(), analysis.signal.len());
            assert!(out.iter().all(|v| v.is_finite()));
            let got = block_db(&out);
            let diffs: Vec<f64> = reference
                .iter()
                .zip(&got)
                .filter(|(r, _)| **r > loudest - 30.0)
                .map(|(r, g)| (g - r).abs())
                .collect();
            let bias = median(
                reference
                    .iter()
                    .zip(&got)
                    .filter(|(r, _)| **r > loudest - 30.0)
                    .map(|(r, g)| g - r)
                    .collect(),
            );
            assert!(
                bias.abs() < 1.0,
                "{excitation:?}/{mix:?}: level bias {bias:.2} dB"
            );
            let m = median(diffs.clone());
            assert!(
                m < 2.0,
                "{excitation:?}/{mix:?}: median level error {m:.2} dB"
            );
            let within = diffs.iter().filter(|d| **d < 6.0).count() as f64 / diffs.len() as f64;
            assert!(
                within > 0.9,
                "{excitation:?}/{mix:?}: {within:.2} of frames within 6 dB"
            );
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_samples_and_another_seed_other_noise() {
    let analysis = analyze(&sample("slt-fox-16k-s16.wav"), synth_config_fps(100.0));
    let run = |seed| {
        Synthesizer::new(vocoder(|c| c.seed = seed))
            .unwrap()
            .synthesize(&analysis)
    };
    let (a, b, c) = (run(1), run(1), run(2));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn a_whisper_has_no_voiced_frames_and_a_drone_no_unvoiced_ones() {
    let analysis = analyze(&sample("slt-fox-16k-s16.wav"), synth_config_fps(100.0));
    let voiced_share = |excitation| {
        let out = Synthesizer::new(vocoder(|c| c.excitation = excitation))
            .unwrap()
            .synthesize(&analysis);
        let frames = Analyzer::new(AnalysisConfig::default())
            .unwrap()
            .analyze(&out)
            .frames;
        frames.iter().filter(|f| f.voiced).count() as f64 / frames.len() as f64
    };
    let input = {
        let frames = Analyzer::new(AnalysisConfig::default())
            .unwrap()
            .analyze(&analysis.signal)
            .frames;
        frames.iter().filter(|f| f.voiced).count() as f64 / frames.len() as f64
    };
    let (whisper, vocoded, drone) = (
        voiced_share(Excitation::Noise),
        voiced_share(Excitation::Vocoder),
        voiced_share(Excitation::Pulse),
    );
    assert!(whisper < 0.05, "whisper voiced share {whisper}");
    assert!(
        (vocoded - input).abs() < 0.1,
        "vocoder {vocoded} vs input {input}"
    );
    assert!(drone > input + 0.05, "drone {drone} vs input {input}");
}

/// Frame-aligned pitch after a tempo change: the F0 of each voiced output frame at time t over
/// the input's at t · tempo (both voiced). Returns (median ratio, share within 2 % of `expect`,
/// whole-file median ratio).
fn aligned_f0(input: &[f64], output: &[f64], tempo: f64, expect: f64) -> (f64, f64, f64) {
    let mut an = Analyzer::new(AnalysisConfig::default()).unwrap();
    let a = an.analyze(input).frames;
    let b = an.analyze(output).frames;
    let hop = AnalysisConfig::default().hop_samples() / 20_000.0;
    let mut ratios = Vec::new();
    for f in &b {
        let t = f.time_s * tempo;
        let m = ((t / hop - 0.5).round().max(0.0) as usize).min(a.len() - 1);
        if let (Some(x), Some(y)) = (a[m].f0_hz, f.f0_hz) {
            ratios.push(y / x);
        }
    }
    let within = ratios
        .iter()
        .filter(|r| (*r / expect - 1.0).abs() <= 0.02)
        .count() as f64
        / ratios.len() as f64;
    let whole = median(b.iter().filter_map(|f| f.f0_hz).collect())
        / median(a.iter().filter_map(|f| f.f0_hz).collect());
    (median(ratios), within, whole)
}

#[test]
fn tempo_changes_give_the_stated_length_and_keep_the_pitch() {
    for name in ["slt-fox-16k-s16.wav", "ked-hello-16k-s16.wav"] {
        let analysis = analyze(&sample(name), synth_config_fps(100.0));
        let hop = analysis.config.hop_samples();
        for excitation in [Excitation::Residual, Excitation::Vocoder] {
            for tempo in [0.5, 2.0] {
                let cfg = SynthConfig {
                    excitation,
                    tempo,
                    ..SynthConfig::default()
                };
                let out = Synthesizer::new(cfg).unwrap().synthesize(&analysis);
                let want = analysis.signal.len() as f64 / tempo;
                assert!(
                    (out.len() as f64 - want).abs() <= hop,
                    "{name} {excitation:?} x{tempo}: {} samples for {want}",
                    out.len()
                );
                assert!(out.iter().all(|v| v.is_finite()));
                let (ratio, within, whole) = aligned_f0(&analysis.signal, &out, tempo, 1.0);
                let what = format!("{name} {excitation:?} x{tempo}");
                assert!(
                    (ratio - 1.0).abs() < 0.01,
                    "{what}: aligned F0 ratio {ratio}"
                );
                assert!(
                    (whole - 1.0).abs() < 0.02,
                    "{what}: median F0 ratio {whole}"
                );
                // Output frames see twice (half) the input's pitch movement per window.
                let floor = if tempo < 1.0 { 0.8 } else { 0.6 };
                assert!(within > floor, "{what}: {within:.2} of frames within 2 %");
            }
        }
    }
}

#[test]
fn pitch_scaling_moves_every_voiced_frame_by_the_factor() {
    for name in ["slt-fox-16k-s16.wav", "ked-hello-16k-s16.wav"] {
        let analysis = analyze(&sample(name), synth_config_fps(100.0));
        for excitation in [Excitation::Residual, Excitation::Vocoder] {
            for scale in [0.8, 1.25] {
                let cfg = SynthConfig {
                    excitation,
                    pitch_scale: scale,
                    ..SynthConfig::default()
                };
                let out = Synthesizer::new(cfg).unwrap().synthesize(&analysis);
                assert_eq!(out.len(), analysis.signal.len());
                let (ratio, within, _) = aligned_f0(&analysis.signal, &out, 1.0, scale);
                let what = format!("{name} {excitation:?} x{scale}");
                assert!(
                    (ratio / scale - 1.0).abs() < 0.01,
                    "{what}: F0 ratio {ratio}"
                );
                // PSOLA moves whole residual periods; a mark off the glottal pulse shows.
                let floor = if excitation == Excitation::Residual {
                    0.85
                } else {
                    0.9
                };
                assert!(within > floor, "{what}: {within:.2} of frames within 2 %");
            }
        }
    }
}

/// Two seconds of a vowel: a 120 Hz pulse train through /a/-like formants at 20 kHz.
fn synthetic_vowel(formants: &[(f64, f64)]) -> Vec<f64> {
    use crate::analysis::filter::synthesis_filter;
    use crate::analysis::formants::{Formant, lpc_from_formants};
    let rate = 20_000.0;
    let n = 40_000;
    let mut excitation = vec![0.0; n];
    excitation::pulse_train(&vec![120.0; n], rate, PulseShape::Impulse, &mut excitation);
    let f: Vec<Formant> = formants
        .iter()
        .map(|&(frequency, bandwidth)| Formant {
            frequency,
            bandwidth,
        })
        .collect();
    let a = lpc_from_formants(&f, rate);
    let mut out = vec![0.0; n];
    synthesis_filter(&excitation, &a, 0, n, &mut out);
    let peak = out.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    out.iter().map(|v| 0.5 * v / peak).collect()
}

/// Median over the middle frames of the two lowest sharp formants (bandwidth < 400 Hz).
fn first_two_formants(signal: &[f64]) -> (f64, f64) {
    let frames = Analyzer::new(AnalysisConfig::default())
        .unwrap()
        .analyze(signal)
        .frames;
    let count = frames.len();
    let (mut f1, mut f2) = (Vec::new(), Vec::new());
    for f in &frames[count / 4..3 * count / 4] {
        let sharp: Vec<f64> = crate::analysis::formants(&f.coefficients, 20_000.0)
            .into_iter()
            .filter(|x| x.bandwidth < 400.0 && x.frequency > 200.0)
            .map(|x| x.frequency)
            .collect();
        if sharp.len() >= 2 {
            f1.push(sharp[0]);
            f2.push(sharp[1]);
        }
    }
    (median(f1), median(f2))
}

#[test]
fn a_formant_shift_moves_the_first_two_formants_and_keeps_the_pitch() {
    let vowel = synthetic_vowel(&[
        (730.0, 80.0),
        (1090.0, 90.0),
        (2440.0, 120.0),
        (3400.0, 200.0),
        (4500.0, 250.0),
    ]);
    let analysis = Analyzer::new(synth_config_fps(100.0))
        .unwrap()
        .analyze(&vowel);
    let (f1, f2) = first_two_formants(&vowel);
    assert!(
        (f1 / 730.0 - 1.0).abs() < 0.05 && (f2 / 1090.0 - 1.0).abs() < 0.05,
        "{f1} {f2}"
    );
    for excitation in [Excitation::Residual, Excitation::Vocoder] {
        for factor in [0.85, 1.2] {
            let cfg = SynthConfig {
                excitation,
                formant_shift: factor,
                ..SynthConfig::default()
            };
            let out = Synthesizer::new(cfg).unwrap().synthesize(&analysis);
            assert!(out.iter().all(|v| v.is_finite()));
            let (g1, g2) = first_two_formants(&out);
            let what = format!("{excitation:?} x{factor}");
            assert!(
                (g1 / f1 / factor - 1.0).abs() < 0.05,
                "{what}: F1 {f1} -> {g1}"
            );
            assert!(
                (g2 / f2 / factor - 1.0).abs() < 0.05,
                "{what}: F2 {f2} -> {g2}"
            );
            let f0 = median(voiced_f0(&out));
            assert!((f0 / 120.0 - 1.0).abs() < 0.02, "{what}: F0 {f0}");
            // The level stays within a little: the normalized lattice keeps the power of a white
            // excitation (pre-emphasised); de-emphasis then weights lower formants up.
            let power = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
            let db = 10.0 * (power(&out) / power(&analysis.signal)).log10();
            assert!(db.abs() < 3.0, "{what}: level change {db:.2} dB");
        }
    }
}

#[test]
fn a_preset_gives_two_speakers_the_same_kind_of_voice() {
    let female = analyze(&sample("slt-fox-16k-s16.wav"), synth_config_fps(100.0));
    let male = analyze(&sample("ked-hello-16k-s16.wav"), synth_config_fps(100.0));
    let (f_in, m_in) = (
        median(voiced_f0(&female.signal)),
        median(voiced_f0(&male.signal)),
    );
    assert!(
        f_in > 1.4 * m_in,
        "the samples are a higher and a lower voice: {f_in} {m_in}"
    );
    let run = |preset: &str, analysis: &Analysis| {
        let mut cfg = SynthConfig::default();
        Preset::named(preset).unwrap().settings.apply(&mut cfg);
        let out = Synthesizer::new(cfg).unwrap().synthesize(analysis);
        assert!(out.iter().all(|v| v.is_finite()), "{preset}");
        out
    };
    // Presets with a target register put both speakers in it.
    for (preset, target) in [
        ("robot", 100.0),
        ("drone", 80.0),
        ("giant", 70.0),
        ("android", 140.0),
        ("child", 300.0),
    ] {
        for (who, analysis) in [("female", &female), ("male", &male)] {
            let out = run(preset, analysis);
            // The default search floor (76.9 Hz) is above the giant's 70 Hz.
            let low = AnalysisConfig {
                f0_min_hz: 50.0,
                ..AnalysisConfig::default()
            };
            let f0: Vec<f64> = Analyzer::new(low)
                .unwrap()
                .analyze(&out[..analysis.signal.len()])
                .frames
                .iter()
                .filter_map(|f| f.f0_hz)
                .collect();
            assert!(f0.len() > 20, "{preset} {who}: {} voiced frames", f0.len());
            let m = median(f0);
            assert!(
                (m / target - 1.0).abs() < 0.1,
                "{preset} {who}: median F0 {m} for {target}"
            );
        }
    }
    // The monotone keeps each speaker's register but flattens the intonation.
    for (who, analysis, register) in [("female", &female, f_in), ("male", &male, m_in)] {
        let out = run("monotone", analysis);
        let f0 = voiced_f0(&out);
        let m = median(f0.clone());
        assert!(
            (m / register - 1.0).abs() < 0.1,
            "monotone {who}: {m} vs {register}"
        );
        let flat =
            f0.iter().filter(|f| (*f / m - 1.0).abs() < 0.03).count() as f64 / f0.len() as f64;
        assert!(
            flat > 0.85,
            "monotone {who}: {flat:.2} of frames within 3 % of the median"
        );
        let spoken = voiced_f0(&analysis.signal);
        let spoken_flat = spoken
            .iter()
            .filter(|f| (*f / register - 1.0).abs() < 0.03)
            .count() as f64
            / spoken.len() as f64;
        assert!(
            spoken_flat < 0.5,
            "{who}: the input is not already flat ({spoken_flat:.2})"
        );
    }
    // Whispers and ghosts have no voicing left in either voice.
    for preset in ["whisper", "ghost"] {
        for analysis in [&female, &male] {
            let out = run(preset, analysis);
            let frames = Analyzer::new(AnalysisConfig::default())
                .unwrap()
                .analyze(&out)
                .frames;
            let voiced = frames.iter().filter(|f| f.voiced).count() as f64 / frames.len() as f64;
            assert!(voiced < 0.05, "{preset}: voiced share {voiced}");
        }
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    /// One second of the male sample, analysed once.
    fn short() -> &'static Analysis {
        static A: OnceLock<Analysis> = OnceLock::new();
        A.get_or_init(|| {
            let mut audio = sample("ked-hello-16k-s16.wav");
            audio.samples.truncate(16_000);
            analyze(&audio, synth_config_fps(100.0))
        })
    }

    fn any_config() -> impl Strategy<Value = SynthConfig> {
        (
            (0usize..4, 0usize..2, 0usize..2, 0.25f64..4.0, 0.25f64..4.0),
            (
                proptest::option::of(40.0f64..500.0),
                0.0f64..3.0,
                0.6f64..1.6,
                0usize..5,
                proptest::option::of(0.0f64..1.0),
                proptest::option::of(0.0f64..1.0),
                any::<u64>(),
            ),
        )
            .prop_map(
                |((e, p, m, tempo, scale), (hz, intonation, formant, r, size, damping, seed))| {
                    SynthConfig {
                        excitation: Excitation::ALL[e],
                        pulse: PulseShape::ALL[p],
                        mix: [Mix::Bands, Mix::None][m],
                        tempo,
                        pitch_scale: scale,
                        pitch_hz: hz,
                        pitch_median_hz: None,
                        intonation,
                        formant_shift: formant,
                        reverb: ReverbKind::ALL[r],
                        reverb_mix: None,
                        room_size: size,
                        damping,
                        seed,
                    }
                },
            )
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(24))]

        #[test]
        fn every_output_is_finite_the_stated_length_and_fits_a_16_bit_file(cfg in any_config()) {
            let analysis = short();
            let out = Synthesizer::new(cfg.clone()).unwrap().synthesize(analysis);
            let len = cfg.output_len(analysis.signal.len());
            prop_assert!(out.len() >= len);
            if cfg.reverb == ReverbKind::None {
                prop_assert_eq!(out.len(), len);
            }
            prop_assert!(out.iter().all(|v| v.is_finite()));
            // No blow-up: within 30 dB of the input's peak (the input peaks near 0.5).
            let peak = out.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            prop_assert!(peak < 20.0, "peak {}", peak);
            // Through the WAV writer every sample lands in [-1, 1].
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("o.wav");
            crate::audio::write_wav(&path, &out, 20_000, crate::audio::WavFormat::Pcm16).unwrap();
            let back = crate::read_audio(&path).unwrap();
            prop_assert!(back.samples.iter().all(|v| (-1.0..=1.0).contains(v)));
            // Deterministic.
            let again = Synthesizer::new(cfg).unwrap().synthesize(analysis);
            prop_assert_eq!(out, again);
        }
    }
}
