//! End-to-end tests of `lpvox resynth`, `stretch`, `robot` and `presets`.

#[path = "support/cli.rs"]
mod cli;
use cli::{lpvox, sample};

use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_wav(path: &Path) -> (Vec<f64>, u32) {
    let audio = lpvox::read_audio(path).unwrap();
    (audio.samples, audio.sample_rate_hz)
}

#[test]
fn resynth_writes_the_input_back_at_the_analysis_rate() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.wav");
    let input = sample("ked-hello-16k-s16.wav");
    let o = lpvox(&[
        "resynth",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--rate",
        "16000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (x, _) = read_wav(&input);
    let (y, rate) = read_wav(&out);
    assert_eq!(rate, 16_000);
    assert_eq!(x.len(), y.len());
    // 16-bit in, 16-bit out: the difference is within a couple of quantisation steps.
    let worst = x
        .iter()
        .zip(&y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 3.0 / 32768.0, "worst sample difference {worst}");
}

#[test]
fn output_rate_flag_resamples_and_float_writes_float() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.wav");
    let input = sample("slt-fox-16k-s16.wav");
    let o = lpvox(&[
        "resynth",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--output-rate",
        "input",
        "--float",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let reader = hound::WavReader::open(&out).unwrap();
    let spec = reader.spec();
    assert_eq!(spec.sample_rate, 16_000);
    assert_eq!(spec.sample_format, hound::SampleFormat::Float);
    let (x, _) = read_wav(&input);
    assert!(reader.len() as usize >= x.len() && reader.len() as usize <= x.len() + 2);
}

#[test]
fn refuses_to_write_over_the_input_and_leaves_it_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.wav");
    std::fs::copy(sample("ked-hello-16k-s16.wav"), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let o = lpvox(&[
        "resynth",
        input.to_str().unwrap(),
        "-o",
        input.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("refusing to overwrite"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

#[test]
fn bad_flags_and_files_give_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.wav");
    let input = sample("ked-hello-16k-s16.wav");
    let i = input.to_str().unwrap();
    let o_path = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["resynth", i, "-o", o_path, "--excitation", "banana"],
            "excitation",
        ),
        (
            vec!["resynth", i, "-o", o_path, "--output-rate", "12"],
            "output-rate",
        ),
        (
            vec!["resynth", i, "-o", o_path, "--threshold", "2"],
            "voicing threshold",
        ),
        (
            vec!["resynth", "/no/such/file.wav", "-o", o_path],
            "/no/such/file.wav",
        ),
        (vec!["resynth", i], "--output"),
    ];
    for (args, needle) in cases {
        let o = lpvox(&args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let err = stderr(&o);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out.exists());
}

#[test]
fn stretch_gives_the_stated_length_and_needs_a_tempo() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample("ked-hello-16k-s16.wav");
    let (x, rate) = read_wav(&input);
    for (flag, value, factor) in [
        ("--tempo", "2", 0.5),
        ("--tempo", "0.5", 2.0),
        ("--duration-scale", "1.5", 1.5),
    ] {
        let out = dir.path().join(format!("s{value}.wav"));
        let o = lpvox(&[
            "stretch",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            flag,
            value,
            "--output-rate",
            "input",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let (y, out_rate) = read_wav(&out);
        assert_eq!(out_rate, rate);
        let want = x.len() as f64 * factor;
        // Within one analysis frame (100 frames/s).
        assert!(
            (y.len() as f64 - want).abs() <= f64::from(rate) / 100.0,
            "{flag} {value}: {} samples for {want}",
            y.len()
        );
        assert!(y.iter().all(|v| v.is_finite() && v.abs() <= 1.0));
    }
    let out = dir.path().join("x.wav");
    let o_path = out.to_str().unwrap();
    let i = input.to_str().unwrap();
    for (args, needle) in [
        (vec!["stretch", i, "-o", o_path], "--tempo"),
        (vec!["stretch", i, "-o", o_path, "--tempo", "5"], "tempo"),
        (vec!["stretch", i, "-o", o_path, "--tempo", "nan"], "tempo"),
        (
            vec!["stretch", i, "-o", o_path, "--duration-scale", "0.1"],
            "duration scale",
        ),
        (
            vec![
                "stretch",
                i,
                "-o",
                o_path,
                "--tempo",
                "2",
                "--duration-scale",
                "2",
            ],
            "cannot be used",
        ),
    ] {
        let o = lpvox(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

/// The F0 median of a WAV's voiced frames, by the lpvox analyzer.
fn f0_median(path: &Path) -> f64 {
    let audio = lpvox::read_audio(path).unwrap();
    let analysis = lpvox::Analyzer::new(lpvox::AnalysisConfig::default())
        .unwrap()
        .analyze_audio(&audio)
        .unwrap();
    let mut f0: Vec<f64> = analysis.frames.iter().filter_map(|f| f.f0_hz).collect();
    f0.sort_by(f64::total_cmp);
    f0[f0.len() / 2]
}

#[test]
fn presets_list_print_and_load_and_flags_override_them() {
    let o = lpvox(&["presets"]);
    assert!(o.status.success());
    let list = String::from_utf8(o.stdout).unwrap();
    for name in ["robot", "monotone", "whisper", "giant", "child", "android"] {
        assert!(
            list.lines().any(|l| l.starts_with(name)),
            "{name} missing:\n{list}"
        );
    }
    // `presets NAME` prints a file that --preset-file accepts.
    let dir = tempfile::tempdir().unwrap();
    let o = lpvox(&["presets", "robot"]);
    assert!(o.status.success());
    let file = dir.path().join("mine.json");
    std::fs::write(&file, &o.stdout).unwrap();
    let input = sample("slt-fox-16k-s16.wav");
    let i = input.to_str().unwrap();
    let run = |args: &[&str], out: &Path| {
        let mut all = vec!["resynth", i, "-o", out.to_str().unwrap()];
        all.extend_from_slice(args);
        let o = lpvox(&all);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    let (a, b, c, d) = (
        dir.path().join("a.wav"),
        dir.path().join("b.wav"),
        dir.path().join("c.wav"),
        dir.path().join("d.wav"),
    );
    run(&["--preset", "robot"], &a);
    run(&["--preset-file", file.to_str().unwrap()], &b);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // `lpvox robot` is the robot preset; a flag overrides the preset's pitch.
    let o = lpvox(&["robot", i, "-o", c.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    let f0 = f0_median(&a);
    assert!((f0 / 100.0 - 1.0).abs() < 0.02, "robot F0 {f0}");
    let o = lpvox(&["robot", i, "-o", d.to_str().unwrap(), "--pitch-hz", "150"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let f0 = f0_median(&d);
    assert!(
        (f0 / 150.0 - 1.0).abs() < 0.02,
        "robot --pitch-hz 150: F0 {f0}"
    );
    // Errors name the problem.
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"name":"x","description":"y","settings":{"formantShift":3}}"#,
    )
    .unwrap();
    let out = dir.path().join("e.wav");
    let e = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["resynth", i, "-o", e, "--preset", "pirate"], "pirate"),
        (
            vec![
                "resynth",
                i,
                "-o",
                e,
                "--preset-file",
                bad.to_str().unwrap(),
            ],
            "formant shift",
        ),
        (
            vec!["resynth", i, "-o", e, "--preset-file", "/no/such.json"],
            "/no/such.json",
        ),
        (
            vec![
                "resynth",
                i,
                "-o",
                e,
                "--preset",
                "robot",
                "--preset-file",
                "x.json",
            ],
            "cannot be used",
        ),
        (vec!["presets", "pirate"], "pirate"),
    ] {
        let o = lpvox(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    assert!(!out.exists());
}

#[test]
fn a_hot_output_is_scaled_with_a_note_or_kept_in_float() {
    let dir = tempfile::tempdir().unwrap();
    // A float input peaking at 1.5: residual resynthesis gives it back at 1.5.
    let (x, rate) = read_wav(&sample("ked-hello-16k-s16.wav"));
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let hot: Vec<f64> = x.iter().map(|v| v * 1.5 / peak).collect();
    let input = dir.path().join("hot.wav");
    lpvox::audio::write_wav(&input, &hot, rate, lpvox::audio::WavFormat::Float32).unwrap();
    let (pcm, float) = (dir.path().join("pcm.wav"), dir.path().join("float.wav"));
    let i = input.to_str().unwrap();
    let o = lpvox(&["resynth", i, "-o", pcm.to_str().unwrap(), "--rate", "16000"]);
    assert!(o.status.success());
    let note = stderr(&o);
    assert!(
        note.contains("scaled") && note.contains("--float"),
        "{note}"
    );
    let (y, _) = read_wav(&pcm);
    let out_peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(out_peak <= 1.0 && out_peak > 0.99, "{out_peak}");
    let o = lpvox(&[
        "resynth",
        i,
        "-o",
        float.to_str().unwrap(),
        "--rate",
        "16000",
        "--float",
    ]);
    assert!(o.status.success());
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    let (z, _) = read_wav(&float);
    let float_peak = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!((float_peak - 1.5).abs() < 1e-3, "{float_peak}");
}

/// The quiet runs of `x` (at `rate`) by lpvox's own level detector: frames under the analysis's
/// silence gate (the loud level, 30 dB down) in runs of at least `min_s`, as (is quiet,
/// seconds) in order.
fn level_runs(x: &[f64], rate: u32, min_s: f64) -> Vec<(bool, f64)> {
    let config = lpvox::AnalysisConfig {
        frame_rate_hz: 100.0,
        ..lpvox::AnalysisConfig::default()
    };
    let analysis = lpvox::Analyzer::new(config)
        .unwrap()
        .analyze_audio(&lpvox::Audio::mono(x.to_vec(), rate))
        .unwrap();
    let gate = analysis.loud_level * 10f64.powf(-config.silence_db / 20.0);
    let hop_s = 0.01;
    let quiet: Vec<bool> = analysis.frames.iter().map(|f| f.rms < gate).collect();
    let mut runs: Vec<(bool, f64)> = Vec::new();
    let mut m = 0;
    while m < quiet.len() {
        let start = m;
        while m < quiet.len() && quiet[m] == quiet[start] {
            m += 1;
        }
        let (q, s) = (quiet[start], (m - start) as f64 * hop_s);
        // A quiet run too short to be a pause is part of the speech around it.
        let q = q && s >= min_s;
        match runs.last_mut() {
            Some(last) if last.0 == q => last.1 += s,
            _ => runs.push((q, s)),
        }
    }
    runs
}

#[test]
fn stretch_pause_only_keeps_the_speech_and_the_length() {
    let dir = tempfile::tempdir().unwrap();
    // Two takes of the sample with half a second of room tone (-60 dBFS) between them.
    let (hello, rate) = read_wav(&sample("ked-hello-16k-s16.wav"));
    let mut x = hello.clone();
    let mut state = 1u32;
    x.extend((0..rate / 2).map(|_| {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (f64::from(state >> 8) / f64::from(1u32 << 24) - 0.5) * 2e-3
    }));
    x.extend_from_slice(&hello);
    let input = dir.path().join("in.wav");
    lpvox::audio::write_wav(&input, &x, rate, lpvox::audio::WavFormat::Float32).unwrap();
    let i = input.to_str().unwrap();
    let pauses_in: f64 = level_runs(&x, rate, 0.15)
        .iter()
        .filter(|r| r.0)
        .map(|r| r.1)
        .sum();
    assert!(pauses_in > 0.6, "{pauses_in}");
    // Speech is what is not quiet for 30 ms or more (a shortened pause lasts 50 ms or more).
    let runs_in = level_runs(&x, rate, 0.03);
    for (tempo, absorbed) in [("0.8", true), ("1.25", true), ("2", false)] {
        let out = dir.path().join(format!("t{tempo}.wav"));
        let o = lpvox(&[
            "stretch",
            i,
            "-o",
            out.to_str().unwrap(),
            "--tempo",
            tempo,
            "--pause-only",
            "--output-rate",
            "input",
            "--float",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let t: f64 = tempo.parse().unwrap();
        let (y, out_rate) = read_wav(&out);
        assert_eq!(out_rate, rate);
        // The length of a plain stretch: input / tempo, within a frame.
        let want = x.len() as f64 / t;
        assert!(
            (y.len() as f64 - want).abs() <= f64::from(rate) / 100.0,
            "tempo {tempo}: {} samples for {want}",
            y.len()
        );
        let runs_out = level_runs(&y, rate, 0.03);
        let speech = |r: &[(bool, f64)]| r.iter().filter(|r| !r.0).map(|r| r.1).sum::<f64>();
        let (speech_in, speech_out) = (speech(&runs_in), speech(&runs_out));
        let err = stderr(&o);
        if absorbed {
            // Nothing to say, and the speech lasts as long as before (within 2 frames a run).
            assert!(err.is_empty(), "tempo {tempo}: {err}");
            let speech_runs = runs_in.iter().filter(|r| !r.0).count() as f64;
            assert!(
                (speech_out - speech_in).abs() <= 0.02 * speech_runs,
                "tempo {tempo}: speech {speech_in:.3} s -> {speech_out:.3} s ({runs_in:?} -> {runs_out:?})"
            );
        } else {
            // x2 needs more than the pauses have: one line says the speech took the rest.
            assert!(
                err.contains("--pause-only:") && err.contains("the speech was stretched too"),
                "{err}"
            );
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            assert!(speech_out < 0.9 * speech_in, "{speech_in} -> {speech_out}");
        }
    }
    // A pause weight shares the change: the length exact, the speech between the plain
    // stretch's and pause-only's, no note.
    let out = dir.path().join("w3.wav");
    let o = lpvox(&[
        "stretch",
        i,
        "-o",
        out.to_str().unwrap(),
        "--tempo",
        "0.8",
        "--pause-weight",
        "3",
        "--output-rate",
        "input",
        "--float",
    ]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
    let (y, _) = read_wav(&out);
    let want = x.len() as f64 / 0.8;
    assert!((y.len() as f64 - want).abs() <= f64::from(rate) / 100.0);
    let speech = |r: &[(bool, f64)]| r.iter().filter(|r| !r.0).map(|r| r.1).sum::<f64>();
    let ratio = speech(&level_runs(&y, rate, 0.03)) / speech(&runs_in);
    assert!(ratio > 1.03 && ratio < 1.2, "speech x{ratio}");
    // Bad combinations: one line each, nothing written.
    let out = dir.path().join("bad.wav");
    let o_path = out.to_str().unwrap();
    // Each case: the command, its flags after `IN -o OUT`, and what the error must name.
    for (command, flags, needle) in [
        ("stretch", "--pitch-scale 1.2 --pause-only", "--tempo"),
        ("resynth", "--pause-only", "--pause-only needs"),
        (
            "stretch",
            "--tempo 0.8 --pause-only --pitch-scale 1.2",
            "pause-only",
        ),
        (
            "stretch",
            "--tempo 0.8 --pause-only --excitation vocoder",
            "pause-only",
        ),
        ("stretch", "--tempo 5 --pause-only", "tempo"),
        (
            "stretch",
            "--tempo 0.8 --pause-only --pause-weight 2",
            "cannot be used with",
        ),
        ("stretch", "--tempo 0.8 --pause-weight 30", "pause weight"),
        ("resynth", "--pause-weight 2", "--pause-weight needs"),
    ] {
        let mut args = vec![command, i, "-o", o_path];
        args.extend(flags.split_whitespace());
        let o = lpvox(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = stderr(&o);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}");
    }
}
