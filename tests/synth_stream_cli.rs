//! The synthesis commands stream (analysis, synthesis and writing a block at a time): their
//! files must be byte for byte what the whole-file library path writes.

#[path = "support/cli.rs"]
mod cli;
use cli::{lpvox, sample};

use std::path::{Path, PathBuf};

use lpvox::audio::{WavFormat, resample, write_wav};
use lpvox::synth::{Preset, SynthConfig, Synthesizer};
use lpvox::{AnalysisConfig, Analyzer, Audio};

/// What the command wrote before it streamed: decode, analyse, synthesize, resample, write.
fn whole_file(
    input: &Path,
    config: &SynthConfig,
    output_rate: Option<u32>,
    format: WavFormat,
    dir: &Path,
) -> (Vec<u8>, bool) {
    let audio = lpvox::read_audio(input).unwrap();
    let analysis_config = AnalysisConfig {
        frame_rate_hz: 100.0,
        ..AnalysisConfig::default()
    };
    let analysis = Analyzer::new(analysis_config)
        .unwrap()
        .analyze_audio(&audio)
        .unwrap();
    let samples = Synthesizer::new(config.clone())
        .unwrap()
        .synthesize(&analysis);
    let out = Audio::mono(samples, analysis_config.sample_rate_hz);
    let out = match output_rate {
        Some(hz) => resample(&out, hz).unwrap(),
        None => out,
    };
    let path = dir.join("expected.wav");
    let report = write_wav(&path, &out.samples, out.sample_rate_hz, format).unwrap();
    (std::fs::read(&path).unwrap(), report.scaled_by < 1.0)
}

/// Command and flags, input, configuration, output rate, format, whether 16-bit output scales.
type Case<'a> = (
    Vec<&'a str>,
    PathBuf,
    SynthConfig,
    Option<u32>,
    WavFormat,
    bool,
);

fn preset(name: &str) -> SynthConfig {
    let mut c = SynthConfig::default();
    Preset::named(name).unwrap().settings.apply(&mut c);
    c
}

/// About 13 s of speech (several read blocks), a 16-bit mono WAV; `gain` scales it (a float
/// file when the peak would clip).
fn long_input(dir: &Path, gain: f64) -> PathBuf {
    let mut x = Vec::new();
    for name in [
        "slt-fox-16k-s16.wav",
        "ked-hello-16k-s16.wav",
        "slt-calibration-16k-s16.wav",
    ] {
        x.extend(lpvox::read_audio(sample(name)).unwrap().samples);
        x.extend(std::iter::repeat_n(0.0, 4321));
    }
    x.truncate(x.len().min(16_000 * 13 + 77));
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let path = dir.join(format!("long-{gain}.wav"));
    let format = if gain * peak > 1.0 {
        WavFormat::Float32
    } else {
        WavFormat::Pcm16
    };
    let x: Vec<f64> = x.iter().map(|v| v * gain).collect();
    write_wav(&path, &x, 16_000, format).unwrap();
    path
}

#[test]
fn synthesis_commands_write_the_whole_file_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let quiet = long_input(dir.path(), 1.0);
    let hot = long_input(dir.path(), 3.0);
    let stereo = sample("slt-fox-44k1-s24-stereo.wav");
    let flac = sample("slt-fox-16k.flac");
    let vocoder_none = SynthConfig {
        excitation: lpvox::synth::Excitation::Vocoder,
        mix: lpvox::synth::Mix::None,
        ..SynthConfig::default()
    };
    let vocoder_bands = SynthConfig {
        excitation: lpvox::synth::Excitation::Vocoder,
        ..SynthConfig::default()
    };
    let monotone_pulse = SynthConfig {
        excitation: lpvox::synth::Excitation::Pulse,
        intonation: 0.0,
        ..SynthConfig::default()
    };
    let stretched = SynthConfig {
        tempo: 1.3,
        ..SynthConfig::default()
    };
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    // (command and flags, input, configuration, output rate, format, whether 16-bit scales)
    let cases: Vec<Case> = vec![
        (
            vec!["resynth"],
            quiet.clone(),
            SynthConfig::default(),
            None,
            WavFormat::Pcm16,
            false,
        ),
        (
            vec!["robot"],
            quiet.clone(),
            preset("robot"),
            None,
            WavFormat::Pcm16,
            false,
        ),
        (
            vec!["resynth"],
            hot.clone(),
            SynthConfig::default(),
            None,
            WavFormat::Pcm16,
            true,
        ),
        (
            vec!["robot"],
            hot.clone(),
            preset("robot"),
            None,
            WavFormat::Pcm16,
            true,
        ),
        (
            vec!["robot", "--float"],
            hot.clone(),
            preset("robot"),
            None,
            WavFormat::Float32,
            false,
        ),
        (
            vec![
                "resynth",
                "--output-rate",
                "input",
                "--formant-shift",
                "1.2",
                "--reverb",
                "hall",
            ],
            stereo.clone(),
            SynthConfig {
                formant_shift: 1.2,
                reverb: lpvox::synth::ReverbKind::Hall,
                ..SynthConfig::default()
            },
            Some(44_100),
            WavFormat::Pcm16,
            false,
        ),
        (
            vec![
                "resynth",
                "--excitation",
                "vocoder",
                "--mix",
                "none",
                "--output-rate",
                "48000",
            ],
            flac.clone(),
            vocoder_none,
            Some(48_000),
            WavFormat::Pcm16,
            false,
        ),
        // Needs the median F0: an extra analysis pass.
        (
            vec!["resynth", "--excitation", "pulse", "--intonation", "0"],
            quiet.clone(),
            monotone_pulse,
            None,
            WavFormat::Pcm16,
            false,
        ),
        // The band-mixed vocoder (the default mix): band voicing from the streamed residual.
        (
            vec!["resynth", "--excitation", "vocoder"],
            quiet.clone(),
            vocoder_bands,
            None,
            WavFormat::Pcm16,
            false,
        ),
        // Band mixing with the median F0 pass, a formant shift and a plate.
        (
            vec!["resynth", "--preset", "android"],
            hot.clone(),
            preset("android"),
            None,
            WavFormat::Pcm16,
            true,
        ),
        (
            vec!["resynth", "--preset", "monotone", "--output-rate", "input"],
            flac.clone(),
            preset("monotone"),
            Some(16_000),
            WavFormat::Pcm16,
            false,
        ),
        // PSOLA re-timing of the residual, streamed too.
        (
            vec!["stretch", "--tempo", "1.3"],
            quiet.clone(),
            stretched,
            None,
            WavFormat::Pcm16,
            false,
        ),
        (
            vec!["stretch", "--tempo", "1.25"],
            quiet.clone(),
            SynthConfig {
                tempo: 1.25,
                ..SynthConfig::default()
            },
            None,
            WavFormat::Pcm16,
            false,
        ),
        (
            vec!["stretch", "--tempo", "0.8", "--float"],
            hot.clone(),
            SynthConfig {
                tempo: 0.8,
                ..SynthConfig::default()
            },
            None,
            WavFormat::Float32,
            false,
        ),
        (
            vec!["resynth", "--pitch-scale", "1.4"],
            quiet.clone(),
            SynthConfig {
                pitch_scale: 1.4,
                ..SynthConfig::default()
            },
            None,
            WavFormat::Pcm16,
            false,
        ),
        // A median-F0 pitch change: the extra analysis pass, then PSOLA.
        (
            vec!["resynth", "--preset", "child"],
            quiet.clone(),
            preset("child"),
            None,
            WavFormat::Pcm16,
            false,
        ),
    ];
    for (i, (args, input, config, rate, format, scales)) in cases.into_iter().enumerate() {
        let out = dir.path().join(format!("out-{i}.wav"));
        let mut argv: Vec<String> = vec![args[0].into(), s(&input), "-o".into(), s(&out)];
        argv.extend(args[1..].iter().map(|a| a.to_string()));
        let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
        let o = lpvox(&argv);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{argv:?}: {err}");
        let (expected, scaled) = whole_file(&input, &config, rate, format, dir.path());
        assert_eq!(
            scaled,
            scales,
            "{argv:?}: the case should {}scale",
            if scales { "" } else { "not " }
        );
        assert_eq!(err.contains("scaled by"), scaled, "{argv:?}: {err}");
        let got = std::fs::read(&out).unwrap();
        assert_eq!(got.len(), expected.len(), "{argv:?}: lengths differ");
        assert!(got == expected, "{argv:?}: the bytes differ");
    }
    // No temporary file is left in the output folder.
    let hidden: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

#[test]
fn a_failed_synthesis_leaves_no_file_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    // A float input at the edge of the f32 range comes out beyond it: --float refuses.
    let (x, rate) = {
        let a = lpvox::read_audio(sample("ked-hello-16k-s16.wav")).unwrap();
        (a.samples, a.sample_rate_hz)
    };
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let edge: Vec<f64> = x.iter().map(|v| v / peak * f64::from(f32::MAX)).collect();
    let input = dir.path().join("edge.wav");
    write_wav(&input, &edge, rate, WavFormat::Float32).unwrap();
    // Some of these come out beyond the f32 range: each either succeeds or fails cleanly.
    let mut refused = 0;
    for (i, flags) in [
        vec!["resynth"],
        vec!["robot"],
        vec!["resynth", "--excitation", "pulse"],
        vec!["resynth", "--excitation", "noise"],
    ]
    .into_iter()
    .enumerate()
    {
        let out = dir.path().join(format!("out-{i}.wav"));
        let mut args = vec![
            flags[0],
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--float",
        ];
        args.extend_from_slice(&flags[1..]);
        let o = lpvox(&args);
        if o.status.success() {
            std::fs::remove_file(&out).unwrap();
        } else {
            refused += 1;
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains("32-bit float range"), "{flags:?}: {err}");
            assert!(!out.exists());
        }
    }
    assert!(refused > 0, "nothing came out beyond the f32 range");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}
