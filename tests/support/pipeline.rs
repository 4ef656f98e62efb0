//! The fuzzed pipeline: bytes → decode → analysis → lip-sync (every export format) → resynthesis
//! (residual, vocoder, stretch, robot), with the invariants each stage promises.
//!
//! Shared by the cargo-fuzz target (`fuzz/fuzz_targets/decode_pipeline.rs`, which includes this
//! file by path) and `tests/fuzz_regressions.rs`, so a crash the fuzzer found is replayed by
//! `cargo test` through exactly the same code. Any broken invariant panics with a message.

use std::path::Path;

use lpvox::analysis::Analysis;
use lpvox::lipsync::export::{Format, OutputInfo, render};
use lpvox::lipsync::{ClassifierKind, DecoderKind, LipSyncConfig, ReferenceSet, lipsync_frames};
use lpvox::synth::{Excitation, Preset};
use lpvox::{AnalysisConfig, Analyzer, Audio, SynthConfig, Synthesizer};

/// At most this much decoded audio goes through analysis and synthesis, so one run stays fast.
pub const MAX_SECONDS: f64 = 2.0;

/// The file name the decoder is given (it is the format hint), by the low two bits of the
/// selector byte.
pub const NAMES: [&str; 4] = ["fuzz.wav", "fuzz.mp3", "fuzz.flac", "fuzz.ogg"];

/// What a fuzz input's first byte selects.
#[derive(Clone, Copy, Debug)]
pub struct Selector {
    /// File name (format hint) for the decoder.
    pub name: &'static str,
    /// The template classifier instead of the built-in mixtures.
    pub template: bool,
    /// The per-frame decoder instead of Viterbi.
    pub frame_decoder: bool,
}

impl Selector {
    /// Reads the selector byte.
    pub fn from_byte(b: u8) -> Self {
        Selector {
            name: NAMES[usize::from(b & 3)],
            template: b & 4 != 0,
            frame_decoder: b & 8 != 0,
        }
    }
}

/// Runs one fuzz input: the first byte is a [`Selector`], the rest is the file.
pub fn run_fuzz_input(data: &[u8]) {
    let Some((&selector, bytes)) = data.split_first() else {
        return;
    };
    run(bytes, Selector::from_byte(selector));
}

/// Decodes `bytes` and, if they are audio, pushes them through everything.
pub fn run(bytes: &[u8], selector: Selector) {
    let audio = match lpvox::audio::read_audio_bytes(bytes, Path::new(selector.name)) {
        Ok(audio) => audio,
        Err(e) => {
            // An error is fine; it must be one line that says something.
            let msg = e.to_string();
            assert!(!msg.is_empty(), "empty error message");
            assert!(!msg.contains('\n'), "multi-line error message: {msg:?}");
            return;
        }
    };
    check_audio(&audio);
    let audio = capped(audio);
    lipsync(&audio, selector);
    synth(&audio);
}

fn check_audio(audio: &Audio) {
    assert!(!audio.samples.is_empty(), "decoded audio with no samples");
    assert!(
        (lpvox::audio::MIN_SAMPLE_RATE_HZ..=lpvox::audio::MAX_SAMPLE_RATE_HZ)
            .contains(&audio.sample_rate_hz),
        "rate {} out of range",
        audio.sample_rate_hz
    );
    assert!(audio.source_channels > 0, "zero channels");
    for (i, s) in audio.samples.iter().enumerate() {
        // Nominally [-1, 1], but a float WAV may hold any finite f32 (some tools write floats
        // at 16-bit scale, ±32768); analysis and synthesis must cope with the scale.
        assert!(
            s.is_finite() && s.abs() <= f64::from(f32::MAX),
            "decoded sample {i} is {s}"
        );
    }
}

fn capped(mut audio: Audio) -> Audio {
    let max = (MAX_SECONDS * f64::from(audio.sample_rate_hz)) as usize;
    audio.samples.truncate(max);
    audio
}

/// The analysis invariants: ⌈len / hop⌉ frames, stable filters, finite numbers in range.
pub fn check_analysis(analysis: &Analysis) {
    let cfg = &analysis.config;
    let len = analysis.signal.len();
    let expected = (len as f64 / cfg.hop_samples()).ceil() as usize;
    assert_eq!(
        analysis.frames.len(),
        expected,
        "{len} samples at hop {}",
        cfg.hop_samples()
    );
    assert_eq!(analysis.residual.len(), len);
    assert!(analysis.residual.iter().all(|r| r.is_finite()), "residual");
    for (n, f) in analysis.frames.iter().enumerate() {
        assert_eq!(f.reflection.len(), cfg.order, "frame {n}");
        assert_eq!(f.coefficients.len(), cfg.order, "frame {n}");
        for k in &f.reflection {
            assert!(k.abs() < 1.0, "frame {n}: reflection coefficient {k}");
        }
        assert!(f.coefficients.iter().all(|a| a.is_finite()), "frame {n}");
        assert!(
            f.gain.is_finite() && f.gain >= 0.0,
            "frame {n}: gain {}",
            f.gain
        );
        assert!(
            f.rms.is_finite() && f.rms >= 0.0,
            "frame {n}: rms {}",
            f.rms
        );
        assert!(
            (0.0..=1.0).contains(&f.error),
            "frame {n}: error {}",
            f.error
        );
        assert!(
            (0.0..=1.0).contains(&f.voicing_error),
            "frame {n}: voicing error {}",
            f.voicing_error
        );
        assert_eq!(f.voiced, f.f0_hz.is_some(), "frame {n}");
        if let Some(f0) = f.f0_hz {
            // The search covers the lags of the pitch range; the sub-sample peak and the F0
            // tracker's smoothing can land a little beyond either end (fuzzing found 404.8 Hz
            // for a 400 Hz top at 8 kHz, and 76.38 Hz for a 76.9 Hz bottom at 20 kHz).
            let rate = f64::from(cfg.sample_rate_hz);
            let (lo, hi) = (
                rate / (rate / cfg.f0_min_hz + 1.0),
                rate / (rate / cfg.f0_max_hz - 1.0),
            );
            assert!(
                f0.is_finite() && f0 >= lo * 0.98 && f0 <= hi * 1.02,
                "frame {n}: f0 {f0} outside {lo}-{hi} Hz"
            );
        }
        assert!(f.start_sample <= f.end_sample && f.end_sample <= len);
    }
}

fn lipsync(audio: &Audio, selector: Selector) {
    let refs = ReferenceSet::builtin();
    let config = LipSyncConfig {
        classifier: if selector.template {
            ClassifierKind::Template
        } else {
            ClassifierKind::Auto
        },
        decoder: if selector.frame_decoder {
            DecoderKind::Frame
        } else {
            DecoderKind::Viterbi
        },
        ..LipSyncConfig::default()
    };
    // What `lpvox lipsync` does.
    let analysis_config = config.analysis_for(refs);
    let at_rate = lpvox::audio::resample(audio, analysis_config.sample_rate_hz).expect("resample");
    assert!(at_rate.samples.iter().all(|s| s.is_finite()), "decimated");
    let analysis = Analyzer::new(analysis_config)
        .expect("the lip-sync analysis settings are valid")
        .analyze(&at_rate.samples);
    check_analysis(&analysis);
    let duration = audio.duration_s();
    let result = lipsync_frames(&analysis.frames, &analysis.config, duration, refs, &config)
        .expect("lip-sync of decoded audio");
    assert_eq!(result.frames.len(), analysis.frames.len());
    for segments in [
        result
            .phonemes
            .iter()
            .map(|s| (s.start_s, s.end_s))
            .collect::<Vec<_>>(),
        result
            .mouth_cues
            .iter()
            .map(|s| (s.start_s, s.end_s))
            .collect(),
    ] {
        assert!(!segments.is_empty(), "no segments");
        assert!(
            segments[0].0.abs() < 1e-9,
            "first segment at {}",
            segments[0].0
        );
        for (i, &(start, end)) in segments.iter().enumerate() {
            assert!(
                start.is_finite() && end.is_finite() && start < end,
                "{segments:?}"
            );
            if i > 0 {
                assert!(
                    (segments[i - 1].1 - start).abs() < 1e-9,
                    "gap: {segments:?}"
                );
            }
        }
    }
    let info = OutputInfo {
        sound_file: "fuzz.wav".into(),
        absolute_sound_file: "/fuzz/fuzz.wav".into(),
    };
    for format in Format::ALL {
        let name = format.name();
        let text = render(&result, &info, format);
        assert!(!text.is_empty(), "{name}: empty output");
        let lower = text.to_ascii_lowercase();
        assert!(
            !lower.contains("nan") && !lower.contains("inf"),
            "{name}: non-finite number in {text}"
        );
        if matches!(format, Format::Json | Format::RhubarbJson) {
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("{name}: invalid JSON ({e})"));
        }
    }
}

fn synth(audio: &Audio) {
    let peak_in = audio.samples.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    // What `lpvox resynth` does: 20 kHz, 100 frames/s.
    let analysis_config = AnalysisConfig {
        frame_rate_hz: 100.0,
        ..AnalysisConfig::default()
    };
    let analysis = Analyzer::new(analysis_config)
        .expect("the synthesis analysis settings are valid")
        .analyze_audio(audio)
        .expect("resampling to the analysis rate");
    check_analysis(&analysis);
    let robot = {
        let mut c = SynthConfig::default();
        Preset::named("robot")
            .expect("built-in")
            .settings
            .apply(&mut c);
        c
    };
    let configs = [
        ("residual", SynthConfig::default()),
        (
            "vocoder",
            SynthConfig {
                excitation: Excitation::Vocoder,
                ..SynthConfig::default()
            },
        ),
        (
            "stretch",
            SynthConfig {
                tempo: 0.8,
                ..SynthConfig::default()
            },
        ),
        ("robot", robot),
    ];
    for (name, config) in configs {
        let expected = config.output_len(analysis.signal.len());
        let has_reverb = config.reverb != lpvox::synth::ReverbKind::None;
        let out = Synthesizer::new(config)
            .expect("valid synthesis settings")
            .synthesize(&analysis);
        if has_reverb {
            assert!(out.len() >= expected, "{name}: {} < {expected}", out.len());
        } else {
            assert_eq!(out.len(), expected, "{name}");
        }
        // The WAV writer scales a 16-bit file that peaks above full scale, so a little over
        // the input's level is allowed; far over means an unstable filter or a runaway gain.
        let limit = 8.0 * peak_in.max(1.0);
        for (i, s) in out.iter().enumerate() {
            assert!(
                s.is_finite() && s.abs() <= limit,
                "{name}: sample {i} is {s} (input peak {peak_in})"
            );
        }
    }
}
