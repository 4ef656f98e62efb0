//! `lpvox lipsync`, `calibrate`, `train` and `eval` end to end on the bundled samples.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

#[path = "support/shared.rs"]
mod shared;

const LPVOX: &str = env!("CARGO_BIN_EXE_lpvox");

fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("samples")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(LPVOX).args(args).output().expect("lpvox runs")
}

fn ok_stdout(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "lpvox {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A failing run: non-zero exit and one line on stderr naming the problem.
fn one_line_error(args: &[&str], needle: &str) {
    let out = run(args);
    assert!(!out.status.success(), "lpvox {args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
}

fn lipsync_json(args: &[&str]) -> Value {
    let mut all = vec!["lipsync"];
    all.extend_from_slice(args);
    serde_json::from_str(&ok_stdout(&all)).expect("valid JSON")
}

/// (start, end, value) of a JSON list of segments.
fn segments(v: &Value, key: &str, field: &str) -> Vec<(f64, f64, String)> {
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["start"].as_f64().unwrap(),
                s["end"].as_f64().unwrap(),
                s[field].as_str().unwrap().to_owned(),
            )
        })
        .collect()
}

fn assert_tiles(segs: &[(f64, f64, String)], duration: f64, what: &str) {
    assert!(!segs.is_empty(), "{what}: empty");
    assert_eq!(segs[0].0, 0.0, "{what} starts at 0");
    assert_eq!(
        segs.last().unwrap().1,
        duration,
        "{what} ends at the duration"
    );
    for w in segs.windows(2) {
        assert_eq!(w[0].1, w[1].0, "{what}: gap or overlap at {}", w[0].1);
        assert_ne!(w[0].2, w[1].2, "{what}: equal neighbours not merged");
    }
    assert!(segs.iter().all(|s| s.1 > s.0), "{what}: empty segment");
}

/// Animation frames whose start lies in [start, end) (times are printed to 1 µs).
fn frames_in(start: f64, end: f64, fps: f64) -> usize {
    let first = (start * fps - 1e-3).ceil() as i64;
    let last = (end * fps - 1e-3).ceil() as i64;
    (last - first) as usize
}

#[test]
fn json_covers_the_file_with_valid_classes_shapes_and_tracks() {
    let input = sample("slt-fox-16k-s16.wav");
    let v = lipsync_json(&[input.to_str().unwrap()]);
    let meta = &v["metadata"];
    let duration = meta["duration"].as_f64().unwrap();
    assert!((duration - 4.291).abs() < 0.01, "{duration}");
    assert_eq!(meta["fps"], 30);
    // The built-in network set analyses at 16 kHz and a fixed 100 frames/s.
    assert_eq!(meta["frameRate"], 100);
    assert_eq!(meta["sampleRate"], 16000);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), (duration * 100.0).ceil() as usize);
    for key in [
        "time",
        "gain",
        "error",
        "voiced",
        "best",
        "bestDistance",
        "second",
        "secondDistance",
    ] {
        assert!(frames[10].get(key).is_some(), "frame lacks {key}");
    }
    let classes = "hate hat hot heed head hit hoe hug hoot m s f sil";
    let phonemes = segments(&v, "phonemes", "phoneme");
    assert_tiles(&phonemes, duration, "phonemes");
    assert!(
        phonemes
            .iter()
            .all(|p| classes.split(' ').any(|c| c == p.2))
    );
    // A sentence has several vowel classes, and silence at both ends.
    let distinct: std::collections::BTreeSet<&str> =
        phonemes.iter().map(|p| p.2.as_str()).collect();
    assert!(distinct.len() >= 6, "{distinct:?}");
    assert_eq!(phonemes[0].2, "sil");
    assert_eq!(phonemes.last().unwrap().2, "sil");
    let cues = segments(&v, "mouthCues", "value");
    assert_tiles(&cues, duration, "mouthCues");
    assert!(
        cues.iter()
            .all(|c| "ABCDEFGHX".contains(c.2.as_str()) && c.2.len() == 1)
    );
    assert_eq!(cues[0].2, "X");
    let tracks = &v["tracks"];
    let count = (duration * 30.0).ceil() as usize;
    for key in [
        "jawOpen",
        "lipWidth",
        "lipRounding",
        "lowerLipTuck",
        "lipClosure",
    ] {
        let t = tracks[key].as_array().unwrap();
        assert_eq!(t.len(), count, "{key}");
        assert!(
            t.iter().all(|x| (0.0..=1.0).contains(&x.as_f64().unwrap())),
            "{key}"
        );
    }
    // The jaw moves during speech: open on some frames, closed at the start.
    let jaw: Vec<f64> = tracks["jawOpen"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(jaw[0], 0.0);
    assert!(jaw.iter().cloned().fold(0.0, f64::max) > 0.4);
}

#[test]
fn no_single_frame_shapes_at_any_animation_rate_and_the_frame_decoder_flickers() {
    let input = sample("ked-hello-16k-s16.wav");
    let input = input.to_str().unwrap();
    for fps in [12.0, 24.0, 30.0, 60.0, 120.0] {
        let fps_s = fps.to_string();
        let v = lipsync_json(&[input, "--fps", &fps_s]);
        let duration = v["metadata"]["duration"].as_f64().unwrap();
        let cues = segments(&v, "mouthCues", "value");
        assert_tiles(&cues, duration, "mouthCues");
        for c in &cues {
            assert!(
                frames_in(c.0, c.1, fps) >= 2,
                "{fps} fps: cue {c:?} holds fewer than two frames"
            );
            // Cue boundaries sit on animation frames.
            let j = c.0 * fps;
            assert!(
                (j - j.round()).abs() < 1e-4,
                "{fps} fps: {c:?} off the frame grid"
            );
        }
    }
    let smooth = segments(&lipsync_json(&[input]), "mouthCues", "value");
    let raw = segments(
        &lipsync_json(&[input, "--decoder", "frame"]),
        "mouthCues",
        "value",
    );
    let single = |cues: &[(f64, f64, String)]| {
        cues.iter()
            .filter(|c| frames_in(c.0, c.1, 30.0) < 2)
            .count()
    };
    // (4 single-frame cues with the session-7 set, 5 or more before.)
    assert!(
        single(&raw) >= 3,
        "the raw decoder was expected to flicker: {}",
        single(&raw)
    );
    assert_eq!(single(&smooth), 0);
    assert!(
        smooth.len() < raw.len(),
        "{} vs {}",
        smooth.len(),
        raw.len()
    );
    let raw_ph = segments(
        &lipsync_json(&[input, "--decoder", "frame"]),
        "phonemes",
        "phoneme",
    );
    let smooth_ph = segments(&lipsync_json(&[input]), "phonemes", "phoneme");
    assert!(
        smooth_ph.len() * 3 < raw_ph.len() * 2,
        "{} vs {}",
        smooth_ph.len(),
        raw_ph.len()
    );
}

#[test]
fn every_format_writes_its_layout() {
    let input = sample("slt-fox-16k-s16.wav");
    let input = input.to_str().unwrap();
    let tsv = ok_stdout(&["lipsync", input, "-f", "rhubarb-tsv"]);
    let lines: Vec<&str> = tsv.lines().collect();
    assert!(lines.len() > 10);
    let mut last = -1.0;
    for l in &lines {
        let (t, shape) = l.split_once('\t').unwrap();
        assert_eq!(t.split_once('.').unwrap().1.len(), 2, "two decimals: {l}");
        let t: f64 = t.parse().unwrap();
        assert!(t >= last, "times ascend");
        last = t;
        assert!("ABCDEFGHX".contains(shape) && shape.len() == 1);
    }
    assert_eq!(*lines.last().unwrap(), "4.29\tX");
    let rj: Value =
        serde_json::from_str(&ok_stdout(&["lipsync", input, "-f", "rhubarb-json"])).unwrap();
    let sound = rj["metadata"]["soundFile"].as_str().unwrap();
    assert!(Path::new(sound).is_absolute() && sound.ends_with("slt-fox-16k-s16.wav"));
    assert_eq!(rj["mouthCues"].as_array().unwrap().len(), lines.len() - 1);
    let xml = ok_stdout(&["lipsync", input, "-f", "rhubarb-xml"]);
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<rhubarbResult>\n"));
    assert_eq!(xml.matches("<mouthCue ").count(), lines.len() - 1);
    let dat = ok_stdout(&["lipsync", input, "-f", "rhubarb-dat", "--fps", "24"]);
    assert!(dat.starts_with("MohoSwitch1\n1 X\n"), "{dat}");
    let moho = ok_stdout(&["lipsync", input, "-f", "moho"]);
    assert!(moho.starts_with("MohoSwitch1\n1 rest\n"), "{moho}");
    assert!(moho.lines().skip(1).all(|l| {
        let name = l.split_once(' ').unwrap().1;
        ["MBP", "etc", "E", "AI", "O", "U", "FV", "L", "rest"].contains(&name)
    }));
    let script = ok_stdout(&["lipsync", input, "-f", "script"]);
    let first = script.lines().nth(100).unwrap();
    let fields: Vec<&str> = first
        .trim_matches(|c| c == '(' || c == ')')
        .split(' ')
        .collect();
    assert_eq!(fields.len(), 9, "{first}");
    assert_eq!((fields[1], fields[3]), ("gain", "err"));
    // One line per analysis frame: 4.291 s at 100 frames/s.
    assert_eq!(script.lines().count(), 430);
    let grid = ok_stdout(&["lipsync", input, "-f", "textgrid"]);
    assert!(grid.starts_with("File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n"));
    assert!(grid.contains("name = \"phonemes\"") && grid.contains("name = \"mouth\""));
    let csv = ok_stdout(&["lipsync", input, "-f", "csv"]);
    assert!(
        csv.starts_with("frame,time,shape,jawOpen,lipWidth,lipRounding,lowerLipTuck,lipClosure\n")
    );
    assert_eq!(
        csv.lines().count(),
        1 + (4.291062f64 * 30.0).ceil() as usize
    );
    // Basic shapes only.
    let basic = ok_stdout(&[
        "lipsync",
        input,
        "-f",
        "rhubarb-tsv",
        "--extended-shapes",
        "",
    ]);
    assert!(
        basic
            .lines()
            .all(|l| !l.ends_with('G') && !l.ends_with('H') && !l.ends_with('X'))
    );
    assert!(basic.ends_with("4.29\tA\n"));
}

#[test]
fn digital_silence_is_rest_and_silence_with_either_classifier() {
    let dir = tempfile::tempdir().unwrap();
    let wav = dir.path().join("silence.wav");
    lpvox::audio::write_wav(
        &wav,
        &vec![0.0; 16_000],
        16_000,
        lpvox::audio::WavFormat::Pcm16,
    )
    .unwrap();
    for classifier in ["gmm", "template"] {
        let v = lipsync_json(&[wav.to_str().unwrap(), "--classifier", classifier]);
        assert_eq!(
            segments(&v, "mouthCues", "value"),
            [(0.0, 1.0, "X".to_owned())],
            "{classifier}"
        );
        assert_eq!(
            segments(&v, "phonemes", "phoneme"),
            [(0.0, 1.0, "sil".to_owned())],
            "{classifier}"
        );
        let jaw = v["tracks"]["jawOpen"].as_array().unwrap();
        assert!(jaw.iter().all(|x| x.as_f64() == Some(0.0)));
    }
}

#[test]
fn output_files_are_written_and_inputs_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.wav");
    std::fs::copy(sample("slt-fox-16k-s16.wav"), &input).unwrap();
    let out = dir.path().join("cues.tsv");
    ok_stdout(&[
        "lipsync",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    // The extension picks the format.
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .ends_with("4.29\tX\n")
    );
    let before = std::fs::read(&input).unwrap();
    one_line_error(
        &[
            "lipsync",
            input.to_str().unwrap(),
            "-o",
            input.to_str().unwrap(),
        ],
        "refusing to overwrite the input",
    );
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

#[test]
fn bad_flags_and_inputs_give_one_line_errors() {
    let input = sample("slt-fox-16k-s16.wav");
    let input = input.to_str().unwrap();
    one_line_error(&["lipsync", input, "--fps", "5"], "fps 5");
    one_line_error(&["lipsync", input, "--fps", "121"], "expected 12-120");
    one_line_error(
        &["lipsync", input, "--extended-shapes", "GQ"],
        "extended shapes",
    );
    one_line_error(&["lipsync", input, "--min-hold", "1"], "minimum hold");
    one_line_error(
        &["lipsync", input, "--refs", "/nonexistent/refs.json"],
        "/nonexistent/refs.json",
    );
    one_line_error(&["lipsync", "/nonexistent.wav"], "/nonexistent.wav");
    one_line_error(
        &["lipsync", input, "--rate", "8000"],
        "the reference set was made at 16000 Hz",
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"format\": \"something else\"}").unwrap();
    one_line_error(
        &["lipsync", input, "--refs", bad.to_str().unwrap()],
        "bad.json: not an lpvox reference set",
    );
    let not_audio = dir.path().join("notes.wav");
    std::fs::write(&not_audio, "hello").unwrap();
    one_line_error(&["lipsync", not_audio.to_str().unwrap()], "notes.wav");
    one_line_error(
        &[
            "calibrate",
            input,
            "-o",
            dir.path().join("me.json").to_str().unwrap(),
        ],
        "calibration recording",
    );
    one_line_error(
        &["eval", "--data", dir.path().to_str().unwrap()],
        "no metadata.tsv",
    );
    // A layer spec starts with a negative offset: it is the flag's value, not another flag.
    one_line_error(
        &[
            "train",
            "--data",
            dir.path().to_str().unwrap(),
            "--layers",
            "-3,0,3:0",
            "-o",
            dir.path().join("set.json").to_str().unwrap(),
        ],
        "invalid layer \"-3,0,3:0\"",
    );
    for (flag, value, message) in [
        ("--shape-loss", "-1", "invalid shape loss -1"),
        ("--shape-loss", "nan", "invalid shape loss NaN"),
        ("--shape-balance", "2", "invalid shape balance 2"),
    ] {
        one_line_error(
            &[
                "train",
                "--data",
                dir.path().to_str().unwrap(),
                &format!("{flag}={value}"),
                "-o",
                dir.path().join("set.json").to_str().unwrap(),
            ],
            message,
        );
    }
}

#[test]
fn calibration_round_trip_picks_each_words_class() {
    let dir = tempfile::tempdir().unwrap();
    let rec = sample("slt-calibration-16k-s16.wav");
    let me = dir.path().join("me.json");
    ok_stdout(&[
        "calibrate",
        rec.to_str().unwrap(),
        "-o",
        me.to_str().unwrap(),
    ]);
    let set = lpvox::lipsync::ReferenceSet::load(&me).unwrap();
    assert!(!set.has_models(), "a calibration holds no mixtures");
    let builtin = lpvox::lipsync::ReferenceSet::builtin();
    let (ours, base) = (
        set.network.as_ref().unwrap(),
        builtin.network.as_ref().unwrap(),
    );
    assert_ne!(
        ours.layers.last(),
        base.layers.last(),
        "the phone layer is adapted"
    );
    assert_eq!(ours.layers[0], base.layers[0], "the lower layers are kept");
    // The words, found the way calibration finds them.
    let audio = lpvox::read_audio(&rec).unwrap();
    let at_rate = lpvox::audio::resample(&audio, set.analysis.sample_rate_hz).unwrap();
    let analysis = lpvox::Analyzer::new(set.analysis)
        .unwrap()
        .analyze(&at_rate.samples);
    let rate = set.analysis.frame_rate_hz;
    let words = lpvox::lipsync::training::segment_words(
        &analysis.frames,
        rate,
        &lpvox::lipsync::training::CalibrationConfig::default(),
    );
    assert_eq!(words.len(), 12);
    // With the adapted network and with the speaker's templates, every item's middle half is
    // mostly its own class.
    for classifier in ["net", "template"] {
        let v = lipsync_json(&[
            rec.to_str().unwrap(),
            "--refs",
            me.to_str().unwrap(),
            "--classifier",
            classifier,
        ]);
        let phonemes = segments(&v, "phonemes", "phoneme");
        let mut misses = Vec::new();
        for (span, (word, class)) in words
            .iter()
            .zip(lpvox::lipsync::training::CALIBRATION_WORDS)
        {
            let (a, b) = (span.first as f64 / rate, span.end as f64 / rate);
            let (a, b) = (a + 0.25 * (b - a), b - 0.25 * (b - a));
            let mut time: std::collections::BTreeMap<&str, f64> = Default::default();
            for p in &phonemes {
                let overlap = p.1.min(b) - p.0.max(a);
                if overlap > 0.0 {
                    *time.entry(p.2.as_str()).or_default() += overlap;
                }
            }
            let best = time.iter().max_by(|x, y| x.1.total_cmp(y.1)).unwrap().0;
            if *best != class.name() {
                misses.push(format!("{word}: {time:?}"));
            }
        }
        // The speaker's templates get every item. The network, adapted or not, hears slt's
        // "hit" as hug (IH and AH are one step apart in her vowel space); the other eleven
        // must be right.
        let allowed = if classifier == "template" { 0 } else { 1 };
        assert!(misses.len() <= allowed, "{classifier}: {misses:?}");
    }
    // The calibrated set has no mixtures, so asking for them is an error.
    one_line_error(
        &[
            "lipsync",
            rec.to_str().unwrap(),
            "--refs",
            me.to_str().unwrap(),
            "--classifier",
            "gmm",
        ],
        "no Gaussian mixtures",
    );
}

/// A reduced `lpvox train` (six files, two augmented copies each, two epochs of a small
/// network, two mixture components) gives the same bytes twice, and other bytes with another
/// seed: the whole pipeline (augmentation through the synthesizer, analysis, features, network
/// training, mixtures, JSON) is deterministic.
#[test]
fn a_reduced_training_run_is_reproducible_byte_for_byte() {
    let Some(speech) = shared::speech_dir("a_reduced_training_run_is_reproducible_byte_for_byte")
    else {
        return;
    };
    let data = speech.join("cmu-arctic-samples");
    let dir = tempfile::tempdir().unwrap();
    let train = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        let run = run(&[
            "train",
            "--data",
            data.to_str().unwrap(),
            "--augment",
            "2",
            "--epochs",
            "2",
            "--layers=-1,0,1:16:2;-2,0,2:16",
            "--components",
            "2",
            "--templates",
            "2",
            "--seed",
            seed,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        std::fs::read(out).unwrap()
    };
    let first = train("a.json", "1");
    let again = train("b.json", "1");
    assert!(first == again, "two runs of the same training differ");
    let other = train("c.json", "2");
    assert!(first != other, "another seed should train another network");
    let set = lpvox::lipsync::ReferenceSet::from_json(
        std::str::from_utf8(&first).unwrap(),
        Path::new("a.json"),
    )
    .unwrap();
    let net = set.network.as_ref().expect("a network is trained");
    assert_eq!(net.layers.len(), 3);
    assert!(set.has_models());
    let info = set.training.unwrap();
    assert_eq!((info.utterances, info.speakers.len()), (6, 2));
}

/// The built-in set is what the documented command trains (README, "Training"). The full run
/// takes far longer than CI allows, so it is ignored by default: `cargo test --release --test
/// lipsync_cli -- --ignored` runs it.
#[test]
#[ignore]
fn lpvox_train_reproduces_the_builtin_reference_set_byte_for_byte() {
    let Some(speech) =
        shared::speech_dir("lpvox_train_reproduces_the_builtin_reference_set_byte_for_byte")
    else {
        return;
    };
    let corpus = std::env::var_os("LPVOX_CORPUS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/work/corpus/train"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("refs.json");
    let mut args: Vec<String> = BUILTIN_TRAINING
        .split_whitespace()
        .map(str::to_owned)
        .collect();
    for a in &mut args {
        *a = a
            .replace("SPEECH", speech.to_str().unwrap())
            .replace("CORPUS", corpus.to_str().unwrap())
            .replace("OUT", out.to_str().unwrap());
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = run(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let built_in = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lipsync/default_refs.json");
    assert!(
        std::fs::read(&out).unwrap() == std::fs::read(&built_in).unwrap(),
        "`lpvox {BUILTIN_TRAINING}` no longer reproduces src/lipsync/default_refs.json: retrain it"
    );
}

/// The command the built-in set is trained with (SPEECH = the shared speech, CORPUS = the
/// synthetic training corpus, OUT = the output); the README gives the same.
const BUILTIN_TRAINING: &str = "train --data SPEECH --extra-data CORPUS --extra-augment 1 -o OUT";
