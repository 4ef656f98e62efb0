//! `lpvox eval` and the shared scorer `../shared/tools/eval_lipsync.py` agree on the same
//! predictions: lpvox scores the built-in set's lip-sync of the shared speech and writes each
//! file's JSON (`--pred-dir`); the Python scorer reads those files; every figure both print
//! (frames correct, macro over speakers, tolerant scores, per-shape recall and precision,
//! balanced recall, lip closures caught and false, per speaker) must be equal.
//!
//! Skips with one line when python3 or the shared speech is not there.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

const LPVOX: &str = env!("CARGO_BIN_EXE_lpvox");

fn shared() -> Option<(PathBuf, PathBuf)> {
    let speech = std::env::var_os("LPVOX_SPEECH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/speech"));
    let scorer = speech.join("../../tools/eval_lipsync.py");
    (speech.is_dir() && scorer.is_file()).then_some((speech, scorer))
}

fn close(a: &Value, b: &Value, what: &str) {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => assert!((x - y).abs() < 1e-9, "{what}: lpvox {x} vs python {y}"),
        _ => assert_eq!(a, b, "{what}"),
    }
}

#[test]
fn lpvox_eval_and_the_shared_scorer_agree_on_the_same_predictions() {
    let Some((speech, scorer)) = shared() else {
        eprintln!(
            "skipped: the shared speech set and its scorer are not at ../shared (set LPVOX_SPEECH_DIR)"
        );
        return;
    };
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("skipped: no python3 to run the shared scorer");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pred = dir.path().join("pred");
    let out = Command::new(LPVOX)
        .args(["eval", "--data"])
        .arg(&speech)
        .arg("--pred-dir")
        .arg(&pred)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ours: Value = serde_json::from_slice(&out.stdout).unwrap();
    let py = Command::new("python3")
        .arg(&scorer)
        .arg("--data")
        .arg(&speech)
        .arg("--pred")
        .arg(&pred)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let theirs: Value = serde_json::from_slice(&py.stdout).unwrap();
    assert_eq!(theirs["missing_files"], 0);
    assert_eq!(ours["files"], theirs["files"]);
    assert_eq!(ours["frames"], theirs["frames"]);
    for key in [
        "accuracy",
        "accuracy_tol20",
        "macro_speaker",
        "macro_speaker_tol20",
        "frames",
    ] {
        close(
            &ours["strict"][key],
            &theirs["strict"][key],
            &format!("strict {key}"),
        );
        close(
            &ours["viseme"][key],
            &theirs["viseme"][key],
            &format!("viseme {key}"),
        );
    }
    close(
        &ours["viseme"]["balanced_recall"],
        &theirs["viseme"]["balanced_recall"],
        "balanced recall",
    );
    for s in ["A", "B", "C", "D", "E", "F", "G", "H", "X"] {
        close(
            &ours["viseme"]["per_shape_recall"][s],
            &theirs["viseme"]["per_shape_recall"][s]["recall"],
            &format!("recall {s}"),
        );
        close(
            &ours["viseme"]["per_shape_precision"][s],
            &theirs["viseme"]["per_shape_precision"][s],
            &format!("precision {s}"),
        );
    }
    for c in [
        "hate", "hat", "hot", "heed", "head", "hit", "hoe", "hug", "hoot", "m", "s", "f", "sil",
    ] {
        close(
            &ours["strict"]["per_class_recall"][c]["recall"],
            &theirs["strict"]["per_class_recall"][c]["recall"],
            &format!("class recall {c}"),
        );
    }
    for key in [
        "runs",
        "caught",
        "a_cues",
        "false",
        "caught_rate",
        "false_rate",
    ] {
        close(
            &ours["closures"][key],
            &theirs["closures"][key],
            &format!("closures {key}"),
        );
    }
    let speakers = theirs["per_speaker"].as_object().unwrap();
    assert_eq!(speakers.len(), 7);
    for (spk, v) in speakers {
        for key in [
            "files",
            "strict_acc",
            "strict_acc_tol20",
            "viseme_acc",
            "viseme_acc_tol20",
        ] {
            close(
                &ours["per_speaker"][spk][key],
                &v[key],
                &format!("{spk} {key}"),
            );
        }
        for key in ["runs", "caught", "a_cues", "false"] {
            close(
                &ours["closures"]["per_speaker"][spk][key],
                &theirs["closures"]["per_speaker"][spk][key],
                &format!("{spk} closures {key}"),
            );
        }
    }
    // The comparison has teeth: there are closures to catch and cues to score.
    assert!(theirs["closures"]["runs"].as_u64().unwrap() > 200);
    assert!(theirs["closures"]["a_cues"].as_u64().unwrap() > 50);
}
