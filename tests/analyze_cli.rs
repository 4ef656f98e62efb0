//! End-to-end tests of `lpvox analyze` on the bundled samples.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn lpvox(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lpvox"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run lpvox")
}

fn sample(name: &str) -> String {
    format!("samples/{name}")
}

fn stderr_line(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).trim().to_owned()
}

#[test]
fn json_has_one_frame_per_hop_and_every_field() {
    let out = lpvox(&["analyze", &sample("slt-fox-16k-s16.wav")]);
    assert!(out.status.success(), "{}", stderr_line(&out));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let meta = &doc["metadata"];
    let duration = meta["duration"].as_f64().unwrap();
    assert!((duration - 4.2911).abs() < 1e-3, "duration {duration}");
    assert_eq!(meta["sampleRate"], 20000);
    assert_eq!(meta["inputSampleRate"], 16000);
    assert_eq!(meta["order"], 24);
    let frames = doc["frames"].as_array().unwrap();
    let expected = duration * 60.0;
    assert!(
        (frames.len() as f64 - expected).abs() <= 1.0,
        "{} frames for {expected}",
        frames.len()
    );
    let mut voiced_f0 = Vec::new();
    for f in frames {
        for key in ["time", "gain", "error", "voicingError", "rms"] {
            assert!(f[key].as_f64().unwrap().is_finite(), "{key}");
        }
        assert_eq!(f["reflection"].as_array().unwrap().len(), 24);
        assert_eq!(f["coefficients"].as_array().unwrap().len(), 24);
        assert!(f.get("formants").is_none(), "formants only on request");
        match (f["voiced"].as_bool().unwrap(), f["f0"].as_f64()) {
            (true, Some(f0)) => voiced_f0.push(f0),
            (false, None) => {}
            other => panic!("voiced and f0 disagree: {other:?}"),
        }
    }
    // A female festival voice: a plausible F0 range, and about half the frames voiced.
    voiced_f0.sort_by(f64::total_cmp);
    let median = voiced_f0[voiced_f0.len() / 2];
    assert!((140.0..230.0).contains(&median), "median F0 {median}");
    assert!(
        voiced_f0.len() * 3 > frames.len(),
        "{} of {} voiced",
        voiced_f0.len(),
        frames.len()
    );
}

#[test]
fn the_male_sample_has_a_lower_pitch_than_the_female_one() {
    let median_f0 = |name: &str| {
        let out = lpvox(&["analyze", &sample(name)]);
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let mut f0: Vec<f64> = doc["frames"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|f| f["f0"].as_f64())
            .collect();
        f0.sort_by(f64::total_cmp);
        f0[f0.len() / 2]
    };
    let (male, female) = (
        median_f0("ked-hello-16k-s16.wav"),
        median_f0("slt-fox-16k-s16.wav"),
    );
    assert!((80.0..140.0).contains(&male), "male median {male}");
    assert!(female > male * 1.3, "female {female} vs male {male}");
}

#[test]
fn every_bundled_format_decodes_to_the_same_frames() {
    let reference = lpvox(&["analyze", &sample("slt-fox-16k-s16.wav")]);
    let reference: serde_json::Value = serde_json::from_slice(&reference.stdout).unwrap();
    let n = reference["frames"].as_array().unwrap().len();
    for name in [
        "slt-fox-16k-f32.wav",
        "slt-fox-16k-u8.wav",
        "slt-fox-16k.flac",
        "slt-fox-16k.ogg",
        "slt-fox-16k.mp3",
    ] {
        let out = lpvox(&["analyze", &sample(name)]);
        assert!(out.status.success(), "{name}: {}", stderr_line(&out));
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let frames = doc["frames"].as_array().unwrap();
        assert!(
            frames.len().abs_diff(n) <= 1,
            "{name}: {} frames vs {n}",
            frames.len()
        );
        // Lossless copies give the same voicing nearly everywhere; lossy ones most of the time.
        let agree = frames
            .iter()
            .zip(reference["frames"].as_array().unwrap())
            .filter(|(a, b)| a["voiced"] == b["voiced"])
            .count();
        assert!(
            agree as f64 >= 0.9 * n as f64,
            "{name}: voicing agrees on {agree} of {n}"
        );
    }
    // 44.1 kHz 24-bit stereo is resampled and mixed to mono.
    let out = lpvox(&["analyze", &sample("slt-fox-44k1-s24-stereo.wav")]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["metadata"]["inputSampleRate"], 44100);
    assert!((doc["frames"].as_array().unwrap().len() as f64 - 90.0).abs() <= 1.0);
}

#[test]
fn csv_and_formants() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("frames.csv");
    let out = lpvox(&[
        "analyze",
        &sample("ked-hello-16k-s16.wav"),
        "-o",
        csv.to_str().unwrap(),
        "--formants",
        "--rate",
        "16000",
        "--analysis-fps",
        "100",
    ]);
    assert!(out.status.success(), "{}", stderr_line(&out));
    assert!(out.stdout.is_empty(), "nothing on stdout when -o is given");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..7],
        &[
            "time",
            "gain",
            "error",
            "voicingError",
            "rms",
            "voiced",
            "f0"
        ]
    );
    // --rate 16000 alone gives order 16000/1000 + 4 = 20.
    assert_eq!(header.iter().filter(|h| h.starts_with('k')).count(), 20);
    assert_eq!(header.iter().filter(|h| h.starts_with('a')).count(), 20);
    assert!(header.contains(&"F1") && header.contains(&"B1"));
    let rows: Vec<&str> = lines.collect();
    assert!(
        (rows.len() as f64 - 454.3).abs() <= 1.0,
        "{} rows at 100 fps",
        rows.len()
    );
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));

    let out = lpvox(&[
        "analyze",
        &sample("ked-hello-16k-s16.wav"),
        "--formants",
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut vowel_f1 = Vec::new();
    for f in doc["frames"].as_array().unwrap() {
        let fm = f["formants"].as_array().unwrap();
        let freqs: Vec<f64> = fm
            .iter()
            .map(|x| x["frequency"].as_f64().unwrap())
            .collect();
        assert!(freqs.windows(2).all(|w| w[0] <= w[1]), "ascending");
        assert!(fm.iter().all(|x| x["bandwidth"].as_f64().unwrap() > 0.0));
        if f["voiced"].as_bool().unwrap() {
            // F1: the lowest narrow resonance.
            if let Some(x) = fm.iter().find(|x| x["bandwidth"].as_f64().unwrap() < 400.0) {
                vowel_f1.push(x["frequency"].as_f64().unwrap());
            }
        }
    }
    vowel_f1.sort_by(f64::total_cmp);
    let median = vowel_f1[vowel_f1.len() / 2];
    assert!(
        (200.0..900.0).contains(&median),
        "median F1 of voiced frames {median}"
    );
}

fn assert_one_line_error(out: &Output, needle: &str) {
    assert!(!out.status.success(), "expected failure");
    let err = stderr_line(out);
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_inputs_and_flags_get_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| -> PathBuf { dir.path().join(name) };
    std::fs::write(p("text.wav"), "this is not audio\n").unwrap();
    let good =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/slt-fox-16k-s16.wav"))
            .unwrap();
    std::fs::write(p("cut.wav"), &good[..good.len() / 2]).unwrap();
    std::fs::write(p("empty.wav"), b"").unwrap();
    let s = |p: PathBuf| p.to_string_lossy().into_owned();

    let missing = lpvox(&["analyze", "no/such/file.wav"]);
    assert_one_line_error(&missing, "no/such/file.wav");
    // The operating system's reason once, not again from the error's source chain.
    let text = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(text.matches("os error").count(), 1, "{text}");
    assert_one_line_error(
        &lpvox(&["analyze", &s(dir.path().to_path_buf())]),
        "directory",
    );
    assert_one_line_error(&lpvox(&["analyze", &s(p("text.wav"))]), "text.wav");
    assert_one_line_error(&lpvox(&["analyze", &s(p("cut.wav"))]), "truncated");
    assert_one_line_error(&lpvox(&["analyze", &s(p("empty.wav"))]), "no audio");
    let wav = sample("slt-fox-16k-s16.wav");
    assert_one_line_error(&lpvox(&["analyze", &wav, "--order", "0"]), "order");
    assert_one_line_error(&lpvox(&["analyze", &wav, "--rate", "50"]), "rate");
    assert_one_line_error(
        &lpvox(&["analyze", &wav, "--analysis-fps", "-3"]),
        "frame rate",
    );
    // `--fps` is the lip-sync's animation rate; the analysis rate has one name.
    assert_one_line_error(&lpvox(&["analyze", &wav, "--fps", "30"]), "--analysis-fps");
    assert_one_line_error(&lpvox(&["analyze", &wav, "--threshold", "2"]), "threshold");
    assert_one_line_error(&lpvox(&["analyze", &wav, "--window", "kaiser"]), "window");
    // Clap's own usage errors are one line too, with exit code 2.
    let out = lpvox(&["analyze", &wav, "--order", "many"]);
    assert_one_line_error(&out, "--order");
    assert_eq!(out.status.code(), Some(2));
    assert_one_line_error(&lpvox(&["analyze"]), "required");
    assert_one_line_error(&lpvox(&["analyse-this"]), "unrecognized subcommand");
}

#[test]
fn never_writes_over_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.wav");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/slt-fox-16k-s16.wav"),
        &input,
    )
    .unwrap();
    let before = std::fs::read(&input).unwrap();
    let out = lpvox(&[
        "analyze",
        input.to_str().unwrap(),
        "-o",
        input.to_str().unwrap(),
    ]);
    assert_one_line_error(&out, "overwrite");
    assert_eq!(std::fs::read(&input).unwrap(), before);
}
