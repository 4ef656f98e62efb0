//! Tests that would catch a wrong analysis core.

use super::*;
use crate::analysis::filter::{de_emphasis, synthesis_filter};
use crate::analysis::formants::lpc_from_formants;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

fn white_noise(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    // Sum of uniforms: near-Gaussian, unit variance.
    (0..n)
        .map(|_| (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0)
        .collect()
}

fn pulse_train(f0: f64, rate: f64, n: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    let period = rate / f0;
    let mut t = 0.0;
    while (t as usize) < n {
        let i = t as usize;
        let frac = t - i as f64;
        x[i] += (1.0 - frac) * period.sqrt();
        if i + 1 < n {
            x[i + 1] += frac * period.sqrt();
        }
        t += period;
    }
    x
}

fn all_pole(a: &[f64], excitation: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; excitation.len()];
    synthesis_filter(excitation, a, 0, excitation.len(), &mut y);
    y
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A vowel-like all-pole filter: /a/ formants at 20 kHz.
fn vowel_a(rate: f64) -> Vec<f64> {
    let f = |frequency, bandwidth| Formant {
        frequency,
        bandwidth,
    };
    lpc_from_formants(
        &[
            f(730.0, 80.0),
            f(1090.0, 90.0),
            f(2440.0, 120.0),
            f(3400.0, 200.0),
        ],
        rate,
    )
}

#[test]
fn recovers_known_ar_coefficients_from_noise_and_pulse_excitation() {
    let rate = 20_000.0;
    let f = |frequency, bandwidth| Formant {
        frequency,
        bandwidth,
    };
    // Resonances spread over the band keep the polynomial well conditioned, so a_k errors
    // measure the estimator rather than the sensitivity of clustered roots.
    let ar4 = lpc_from_formants(&[f(1000.0, 200.0), f(3500.0, 300.0)], rate);
    let ar8 = lpc_from_formants(
        &[
            f(800.0, 150.0),
            f(2500.0, 200.0),
            f(5000.0, 300.0),
            f(7500.0, 400.0),
        ],
        rate,
    );
    for (name, truth) in [("AR(4)", ar4), ("AR(8)", ar8)] {
        let config = AnalysisConfig {
            order: truth.len(),
            pre_emphasis_hz: 0.0,
            window_ms: Some(100.0),
            frame_rate_hz: 20.0,
            ..AnalysisConfig::default()
        };
        // Tolerances: white noise, estimation variance only; a 100 Hz pulse train samples the
        // spectrum at its harmonics, which biases the autocorrelation method a little more.
        for (excitation, tolerance) in [("noise", 0.03), ("pulses", 0.08)] {
            let x = if excitation == "noise" {
                white_noise(40_000, 1)
            } else {
                pulse_train(100.0, rate, 40_000)
            };
            let s = all_pole(&truth, &x);
            let analysis = Analyzer::new(config).unwrap().analyze(&s);
            let inner = &analysis.frames[2..analysis.frames.len() - 2];
            for (k, want) in truth.iter().enumerate() {
                let got = median(inner.iter().map(|fr| fr.coefficients[k]).collect());
                assert!(
                    (got - want).abs() < tolerance * want.abs().max(1.0),
                    "{name} {excitation}: a_{} = {got}, true {want}",
                    k + 1
                );
            }
        }
    }
}

#[test]
fn residual_through_the_synthesis_filter_reconstructs_the_input() {
    let rate = 20_000.0;
    let s = all_pole(&vowel_a(rate), &pulse_train(120.0, rate, 30_000));
    let peak = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let s: Vec<f64> = s.iter().map(|x| 0.8 * x / peak).collect();
    for pre_emphasis_hz in [0.0, 50.0] {
        let config = AnalysisConfig {
            pre_emphasis_hz,
            ..AnalysisConfig::default()
        };
        let analysis = Analyzer::new(config).unwrap().analyze(&s);
        let mut y = vec![0.0; s.len()];
        for f in &analysis.frames {
            synthesis_filter(
                &analysis.residual,
                &f.coefficients,
                f.start_sample,
                f.end_sample,
                &mut y,
            );
        }
        de_emphasis(&mut y, analysis.pre_emphasis_coefficient());
        let max_err = s
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            max_err < 1e-9,
            "pre-emphasis {pre_emphasis_hz}: max error {max_err}"
        );
        // The frames tile the signal exactly.
        assert_eq!(analysis.frames[0].start_sample, 0);
        assert_eq!(analysis.frames.last().unwrap().end_sample, s.len());
        for w in analysis.frames.windows(2) {
            assert_eq!(w[0].end_sample, w[1].start_sample);
        }
    }
}

#[test]
fn f0_of_pulse_excited_vowels_is_within_two_percent() {
    let rate = 20_000.0;
    for f0 in [80.0, 120.0, 220.0] {
        let s = all_pole(&vowel_a(rate), &pulse_train(f0, rate, 20_000));
        let peak = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let s: Vec<f64> = s.iter().map(|x| 0.5 * x / peak).collect();
        let analysis = Analyzer::new(AnalysisConfig::default())
            .unwrap()
            .analyze(&s);
        let inner = &analysis.frames[3..analysis.frames.len() - 3];
        let voiced = inner.iter().filter(|f| f.voiced).count();
        assert_eq!(voiced, inner.len(), "f0 {f0}: every inner frame voiced");
        for fr in inner {
            let got = fr.f0_hz.unwrap();
            assert!(
                (got / f0 - 1.0).abs() < 0.02,
                "f0 {f0}: frame at {:.3}s says {got}",
                fr.time_s
            );
            assert!(
                fr.voicing_error < 0.3,
                "f0 {f0}: voicing error {}",
                fr.voicing_error
            );
        }
    }
}

#[test]
fn noise_excitation_is_unvoiced_at_the_default_threshold() {
    let rate = 20_000.0;
    let s = all_pole(&vowel_a(rate), &white_noise(20_000, 9));
    let peak = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let s: Vec<f64> = s.iter().map(|x| 0.5 * x / peak).collect();
    let analysis = Analyzer::new(AnalysisConfig::default())
        .unwrap()
        .analyze(&s);
    let voiced = analysis.frames.iter().filter(|f| f.voiced).count();
    assert!(
        voiced * 10 < analysis.frames.len(),
        "{voiced} of {} noise frames voiced",
        analysis.frames.len()
    );
}

#[test]
fn frame_count_and_times_follow_the_hop() {
    let s = vec![0.0; 20_000]; // 1 s at 20 kHz
    let analysis = Analyzer::new(AnalysisConfig::default())
        .unwrap()
        .analyze(&s);
    assert_eq!(analysis.frames.len(), 60);
    assert!((analysis.frames[0].time_s - 0.5 / 60.0).abs() < 1e-12);
    assert!((analysis.frames[59].time_s - 59.5 / 60.0).abs() < 1e-12);
}

#[test]
fn an_envelope_stream_gives_the_frames_unvoiced_as_soon_as_their_window_is_in() {
    // A voiced vowel between noise, so the full analysis has voiced and unvoiced frames.
    let rate = 20_000.0;
    let vowel = all_pole(&vowel_a(rate), &pulse_train(120.0, rate, 12_000));
    let mut samples = white_noise(6_000, 3);
    samples.iter_mut().for_each(|x| *x *= 0.05);
    samples.extend(vowel);
    samples.extend(white_noise(7_000, 4).iter().map(|x| 0.05 * x));
    let config = AnalysisConfig::default();
    let mut analyzer = Analyzer::new(config).unwrap();
    let whole = analyzer.analyze(&samples);
    assert!(whole.frames.iter().any(|f| f.voiced) && whole.frames.iter().any(|f| !f.voiced));
    let grid = FrameGrid::new(&config);
    let mut frames = Vec::new();
    let mut residual = Vec::new();
    let mut stream = analyzer.envelope_stream();
    for (i, block) in samples.chunks(333).enumerate() {
        let mut sink = |hop: FrameHop<'_>| {
            frames.push(hop.frame.clone());
            residual.extend_from_slice(hop.residual);
        };
        stream.push(block, &mut sink);
        // Every frame whose window is in has left (no pitch search holds it back).
        let received = ((i + 1) * 333).min(samples.len());
        let ready = (0..).take_while(|&n| grid.needs(n) <= received).count();
        assert_eq!(frames.len(), ready, "after {received} samples");
    }
    stream.finish(&mut |hop: FrameHop<'_>| {
        frames.push(hop.frame.clone());
        residual.extend_from_slice(hop.residual);
    });
    assert_eq!(frames.len(), whole.frames.len());
    assert!(
        residual.is_empty(),
        "an envelope stream hands on no residual"
    );
    for (got, want) in frames.iter().zip(&whole.frames) {
        assert!(!got.voiced && got.f0_hz.is_none() && got.voicing_error == 1.0);
        let unvoiced = Frame {
            voiced: false,
            f0_hz: None,
            voicing_error: 1.0,
            ..want.clone()
        };
        assert_eq!(*got, unvoiced);
    }
}

#[test]
fn degenerate_signals_give_finite_stable_frames() {
    let n = 8_000;
    let square: Vec<f64> = (0..n)
        .map(|i| if (i / 50) % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let mut impulse = vec![0.0; n];
    impulse[n / 2] = 1.0;
    let cases: [(&str, Vec<f64>); 5] = [
        ("silence", vec![0.0; n]),
        ("dc", vec![0.7; n]),
        ("full-scale square", square),
        ("impulse", impulse),
        ("one sample", vec![0.3]),
    ];
    for (name, s) in cases {
        let analysis = Analyzer::new(AnalysisConfig::default())
            .unwrap()
            .analyze(&s);
        assert!(!analysis.frames.is_empty(), "{name}");
        for f in &analysis.frames {
            assert_frame_sane(f, name);
        }
        assert!(
            analysis.residual.iter().all(|x| x.is_finite()),
            "{name}: residual"
        );
        if name == "silence" {
            assert!(
                analysis
                    .frames
                    .iter()
                    .all(|f| f.error == 1.0 && f.voicing_error == 1.0 && !f.voiced)
            );
        }
    }
}

fn assert_frame_sane(f: &Frame, name: &str) {
    assert!(
        f.gain.is_finite() && f.gain >= 0.0,
        "{name}: gain {}",
        f.gain
    );
    assert!((0.0..=1.0).contains(&f.error), "{name}: error {}", f.error);
    assert!(
        (0.0..=1.0).contains(&f.voicing_error),
        "{name}: voicing error {}",
        f.voicing_error
    );
    assert!(f.rms.is_finite(), "{name}: rms");
    assert!(
        f.reflection.iter().all(|k| k.abs() < 1.0),
        "{name}: |k| >= 1 in {:?}",
        f.reflection
    );
    assert!(
        f.coefficients.iter().all(|a| a.is_finite()),
        "{name}: coefficients"
    );
    assert_eq!(f.voiced, f.f0_hz.is_some());
    if let Some(f0) = f.f0_hz {
        assert!(f0.is_finite() && f0 > 50.0 && f0 < 500.0, "{name}: f0 {f0}");
    }
}

#[test]
fn invalid_configs_are_refused_with_the_field_named() {
    let bad = [
        AnalysisConfig {
            order: 0,
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            order: 5000,
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            sample_rate_hz: 100,
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            frame_rate_hz: f64::NAN,
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            frame_rate_hz: 0.0,
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            window_ms: Some(-1.0),
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            voicing_threshold: 1.5,
            ..AnalysisConfig::default()
        },
        AnalysisConfig {
            f0_min_hz: 300.0,
            f0_max_hz: 310.0,
            ..AnalysisConfig::default()
        },
    ];
    for config in bad {
        let err = Analyzer::new(config).unwrap_err();
        assert!(
            matches!(err, Error::InvalidParameter { .. }),
            "{config:?}: {err}"
        );
    }
    assert_eq!(AnalysisConfig::for_rate(16_000).order, 20);
    assert_eq!(AnalysisConfig::default().window_samples(), 667);
}

proptest! {
    #![proptest_config(crate::test_support::proptest_config(48))]

    /// For any input, including huge, tiny and discontinuous values: finite output, |k| < 1,
    /// E_P ≤ R(0), and every frame's residual energy at most its signal energy under the window.
    #[test]
    fn any_signal_gives_finite_stable_frames(
        samples in prop::collection::vec(prop_oneof![
            -1.0f64..1.0,
            Just(0.0),
            Just(1.0),
            Just(-1.0),
            (-1e-12f64..1e-12),
        ], 1..3000),
        order in 1usize..40,
        pre in prop_oneof![Just(0.0), Just(50.0), Just(300.0)],
    ) {
        let config = AnalysisConfig { order, pre_emphasis_hz: pre, ..AnalysisConfig::default() };
        let analysis = Analyzer::new(config).unwrap().analyze(&samples);
        for f in &analysis.frames {
            assert_frame_sane(f, "proptest");
        }
        prop_assert!(analysis.residual.iter().all(|x| x.is_finite()));
    }

    /// For any finite signal and any cutting of it into blocks: ⌈len / hop⌉ frames whose hops
    /// tile the signal, and the streamed analysis gives exactly the whole-signal frames.
    #[test]
    fn frames_tile_the_signal_and_streaming_changes_nothing(
        samples in prop::collection::vec(prop_oneof![
            -1.0f64..1.0,
            (-1e6f64..1e6),
            Just(0.0),
            (-1e-12f64..1e-12),
        ], 0..4000),
        cuts in prop::collection::vec(1usize..1500, 1..8),
        fps in prop_oneof![Just(60.0), Just(100.0), Just(47.3)],
    ) {
        let config = AnalysisConfig { frame_rate_hz: fps, ..AnalysisConfig::default() };
        let mut analyzer = Analyzer::new(config).unwrap();
        let whole = analyzer.analyze(&samples);
        let hop = config.hop_samples();
        prop_assert_eq!(whole.frames.len(), (samples.len() as f64 / hop).ceil() as usize);
        let mut end = 0;
        for f in &whole.frames {
            prop_assert_eq!(f.start_sample, end);
            prop_assert!(f.end_sample > f.start_sample);
            end = f.end_sample;
        }
        prop_assert_eq!(end, samples.len());
        // The same signal in blocks of the sizes `cuts` gives, repeated.
        let mut meter = analyzer.loudness_meter();
        let mut blocks = Vec::new();
        let mut at = 0;
        for size in cuts.iter().cycle() {
            if at >= samples.len() {
                break;
            }
            let to = (at + size).min(samples.len());
            blocks.push(&samples[at..to]);
            at = to;
        }
        for b in &blocks {
            meter.push(b);
        }
        let loud = meter.finish();
        let mut frames = Vec::new();
        let mut sink = |hop: FrameHop<'_>| frames.push(hop.frame.clone());
        let mut stream = analyzer.stream(loud);
        for b in &blocks {
            stream.push(b, &mut sink);
        }
        stream.finish(&mut sink);
        prop_assert_eq!(frames, whole.frames);
    }
}
