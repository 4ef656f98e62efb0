//! `lpvox lipsync --text / --text-file / -d / --dialog-file / --text-dir` (issue 11, the
//! transcript mode) end to end on the bundled samples. The built-in set may have no network
//! yet, so these run with an untrained network of the default shape (written to a temporary
//! reference set): they check the flags, the outputs' words and phones and the bad-input
//! handling, not accuracy (that is `lpvox eval --text`'s).

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

#[path = "support/cli.rs"]
mod cli;
#[path = "support/shared.rs"]
mod shared;

use cli::{lpvox, sample};

const FOX: &str = "slt-fox-16k-s16.wav";
const FOX_TEXT: &str = "The quick brown fox jumps over the lazy dog.";
const FOX_WORDS: [&str; 9] = [
    "the", "quick", "brown", "fox", "jumps", "over", "the", "lazy", "dog",
];

/// The built-in reference set (which has a trained network),
/// written to `dir/refs.json`.
fn refs_with_network(dir: &Path) -> PathBuf {
    use lpvox::lipsync::ReferenceSet;
    // The built-in set's own network (trained: the words' placement means something).
    let set = ReferenceSet::builtin();
    assert!(set.has_network(), "the built-in set has a network");
    let path = dir.join("refs.json");
    std::fs::write(&path, set.to_json()).unwrap();
    path
}

fn ok(args: &[&str]) -> Output {
    let out = lpvox(args);
    assert!(
        out.status.success(),
        "lpvox {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A failing run: non-zero exit and one line on stderr naming the problem.
fn one_line_error(args: &[&str], needle: &str) {
    let out = lpvox(args);
    assert!(!out.status.success(), "lpvox {args:?} should fail");
    let err = stderr(&out);
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn words(v: &Value) -> Vec<(f64, f64, String, f64)> {
    v["words"]
        .as_array()
        .expect("a words list")
        .iter()
        .map(|w| {
            (
                w["start"].as_f64().unwrap(),
                w["end"].as_f64().unwrap(),
                w["word"].as_str().unwrap().to_owned(),
                w["confidence"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// The phones tile the file from 0 to its duration, each an ARPAbet phone or `sil`.
fn check_phones(v: &Value) {
    let duration = v["metadata"]["duration"].as_f64().unwrap();
    let phones = v["phones"].as_array().expect("a phones list");
    assert!(phones.len() >= 10, "{} phones", phones.len());
    let mut at = 0.0;
    for p in phones {
        let (s, e) = (p["start"].as_f64().unwrap(), p["end"].as_f64().unwrap());
        assert_eq!(s, at, "phones leave a gap or overlap at {at}");
        assert!(e > s);
        let name = p["phone"].as_str().unwrap();
        assert!(
            name == "sil" || (name.len() <= 2 && name.chars().all(|c| c.is_ascii_uppercase())),
            "{name}"
        );
        at = e;
    }
    assert!(
        (at - duration).abs() < 0.03,
        "phones end at {at} of {duration}"
    );
}

#[test]
fn text_gives_words_and_phones_in_the_json_and_the_textgrid() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let input = sample(FOX);
    let input = input.to_str().unwrap();
    let out = ok(&["lipsync", input, "--refs", refs, "--text", FOX_TEXT]);
    let v = json(&out);
    let w = words(&v);
    let spoken: Vec<&str> = w.iter().map(|w| w.2.as_str()).collect();
    assert_eq!(spoken, FOX_WORDS);
    let duration = v["metadata"]["duration"].as_f64().unwrap();
    let mut last_end = 0.0;
    for (start, end, word, confidence) in &w {
        assert!(
            *start >= last_end - 1e-9,
            "{word} starts before the last word ends"
        );
        assert!(
            start <= end && *end <= duration + 1e-9,
            "{word}: {start}-{end}"
        );
        assert!((0.0..=1.0).contains(confidence), "{word}: {confidence}");
        last_end = *end;
    }
    // The words take most of the 2.8 s line, not a corner of it.
    let placed: f64 = w.iter().map(|w| w.1 - w.0).sum();
    assert!(
        placed > 0.5 * duration,
        "{placed} s of words in {duration} s"
    );
    check_phones(&v);
    for key in ["frames", "phonemes", "mouthCues", "tracks"] {
        assert!(!v[key].is_null(), "{key} missing");
    }
    // Without text: no words, no phones.
    let plain = json(&ok(&["lipsync", input, "--refs", refs]));
    assert!(plain.get("words").is_none() && plain.get("phones").is_none());
    // The TextGrid gains two tiers; the words tier holds the words in order.
    let grid = String::from_utf8(
        ok(&[
            "lipsync", input, "--refs", refs, "--text", FOX_TEXT, "-f", "textgrid",
        ])
        .stdout,
    )
    .unwrap();
    assert!(grid.contains("size = 4 \n"), "{grid}");
    for tier in ["phonemes", "mouth", "words", "phones"] {
        assert!(
            grid.contains(&format!("name = \"{tier}\" ")),
            "no {tier} tier"
        );
    }
    let words_tier =
        &grid[grid.find("name = \"words\"").unwrap()..grid.find("name = \"phones\"").unwrap()];
    let labels: Vec<&str> = words_tier
        .lines()
        .filter_map(|l| l.trim().strip_prefix("text = \""))
        .map(|l| l.trim_end().trim_end_matches('"'))
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(labels, FOX_WORDS);
    let plain_grid =
        String::from_utf8(ok(&["lipsync", input, "--refs", refs, "-f", "textgrid"]).stdout)
            .unwrap();
    assert!(plain_grid.contains("size = 2 \n") && !plain_grid.contains("\"words\""));
    // Rhubarb's layouts stay Rhubarb's: TSV lines of a time and a shape letter.
    let tsv = String::from_utf8(
        ok(&[
            "lipsync",
            input,
            "--refs",
            refs,
            "--text",
            FOX_TEXT,
            "-f",
            "rhubarb-tsv",
        ])
        .stdout,
    )
    .unwrap();
    for line in tsv.lines() {
        let (t, shape) = line.split_once('\t').expect("start<TAB>shape");
        t.parse::<f64>().unwrap();
        assert!("ABCDEFGHX".contains(shape) && shape.len() == 1, "{line}");
    }
}

#[test]
fn text_file_dialog_file_and_d_are_the_same_as_text() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let input = sample(FOX);
    let input = input.to_str().unwrap();
    let file = dir.path().join("line.txt");
    // A byte-order mark and a trailing newline, as editors write them.
    std::fs::write(&file, format!("\u{feff}{FOX_TEXT}\n")).unwrap();
    let file = file.to_str().unwrap();
    let by_text = ok(&["lipsync", input, "--refs", refs, "--text", FOX_TEXT]).stdout;
    for flag in ["--text-file", "-d", "--dialog-file", "--dialogFile"] {
        let out = ok(&["lipsync", input, "--refs", refs, flag, file]).stdout;
        assert!(out == by_text, "{flag} differs from --text");
    }
    // Rhubarb's command line: lpvox lipsync -f rhubarb-tsv -d FILE IN.
    ok(&[
        "lipsync",
        "-f",
        "rhubarb-tsv",
        "--refs",
        refs,
        "-d",
        file,
        input,
    ]);
}

#[test]
fn bad_text_files_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let input = sample(FOX);
    let input = input.to_str().unwrap();
    let latin1 = dir.path().join("latin1.txt");
    std::fs::write(&latin1, b"caf\xe9 au lait").unwrap();
    let output = dir.path().join("out.json");
    one_line_error(
        &[
            "lipsync",
            input,
            "--refs",
            refs,
            "-d",
            latin1.to_str().unwrap(),
            "-o",
            output.to_str().unwrap(),
        ],
        "not UTF-8 text (invalid byte at offset 3)",
    );
    assert!(!output.exists(), "nothing is written for a bad text file");
    one_line_error(
        &[
            "lipsync",
            input,
            "--refs",
            refs,
            "-d",
            "/nonexistent/line.txt",
        ],
        "/nonexistent/line.txt",
    );
    // --text and --text-file are one or the other.
    let out = lpvox(&["lipsync", input, "--text", "a", "--text-file", "x.txt"]);
    assert_eq!(out.status.code(), Some(2));
    // One text for several inputs is a usage error: --text-dir is the batch form.
    let other = sample("ked-hello-16k-s16.wav");
    let out = lpvox(&[
        "lipsync",
        input,
        other.to_str().unwrap(),
        "--text",
        FOX_TEXT,
        "-O",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--text-dir"), "{}", stderr(&out));
}

#[test]
fn empty_text_or_no_network_is_the_lipsync_without_text_and_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let input = sample(FOX);
    let input = input.to_str().unwrap();
    let plain = ok(&["lipsync", input, "--refs", refs]).stdout;
    for text in ["", "  ...  ", "🙂 ♪"] {
        let out = ok(&["lipsync", input, "--refs", refs, "--text", text]);
        assert!(
            out.stdout == plain,
            "{text:?}: not the lip-sync without text"
        );
        let err = stderr(&out);
        assert!(
            err.contains("note:") && err.contains("no words"),
            "{text:?}: {err}"
        );
    }
    // The mixtures cannot be aligned: the text is not used, and a note says so.
    let gmm = ok(&["lipsync", input, "--refs", refs, "--classifier", "gmm"]).stdout;
    let out = ok(&[
        "lipsync",
        input,
        "--refs",
        refs,
        "--classifier",
        "gmm",
        "--text",
        FOX_TEXT,
    ]);
    assert!(out.stdout == gmm);
    assert!(
        stderr(&out).contains("needs the network"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn text_far_longer_than_the_audio_skips_what_does_not_fit() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let input = sample(FOX);
    let input = input.to_str().unwrap();
    // 300 words for a 2.8 s line (at 30 ms a phone, it cannot hold them).
    let text = FOX_TEXT.repeat(34);
    let out = ok(&["lipsync", input, "--refs", refs, "--text", &text]);
    let v = json(&out);
    let w = words(&v);
    assert_eq!(w.len(), 9 * 34);
    let skipped = w.iter().filter(|w| w.0 == w.1).count();
    assert!(skipped > 200, "{skipped} of {} skipped", w.len());
    for w in w.iter().filter(|w| w.0 == w.1) {
        assert_eq!(w.3, 0.0, "a skipped word has no confidence");
    }
    check_phones(&v);
    let err = stderr(&out);
    assert!(err.contains("skipped"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one note line: {err}");
}

#[test]
fn text_dir_gives_each_input_its_text_and_notes_a_missing_one() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let audio = dir.path().join("audio");
    std::fs::create_dir_all(audio.join("scene1")).unwrap();
    std::fs::copy(sample(FOX), audio.join("scene1/fox.wav")).unwrap();
    std::fs::copy(sample(FOX), audio.join("untexted.wav")).unwrap();
    let texts = dir.path().join("texts");
    std::fs::create_dir_all(texts.join("scene1")).unwrap();
    std::fs::write(texts.join("scene1/fox.txt"), FOX_TEXT).unwrap();
    let out_dir = dir.path().join("out");
    let out = ok(&[
        "lipsync",
        audio.to_str().unwrap(),
        "--refs",
        refs,
        "--text-dir",
        texts.to_str().unwrap(),
        "-O",
        out_dir.to_str().unwrap(),
        "-j",
        "1",
    ]);
    let read = |p: &str| -> Value {
        serde_json::from_slice(&std::fs::read(out_dir.join(p)).unwrap()).unwrap()
    };
    let fox = read("scene1/fox.json");
    let spoken: Vec<String> = words(&fox).into_iter().map(|w| w.2).collect();
    assert_eq!(spoken, FOX_WORDS);
    let untexted = read("untexted.json");
    assert!(untexted.get("words").is_none());
    let err = stderr(&out);
    assert!(
        err.contains("untexted.wav: no text file") && err.contains("lip-synced without text"),
        "{err}"
    );
    // A file given by name takes its own name's text.
    std::fs::write(texts.join("untexted.txt"), "dog").unwrap();
    let one = ok(&[
        "lipsync",
        audio.join("untexted.wav").to_str().unwrap(),
        "--refs",
        refs,
        "--text-dir",
        texts.to_str().unwrap(),
    ]);
    let spoken: Vec<String> = words(&json(&one)).into_iter().map(|w| w.2).collect();
    assert_eq!(spoken, ["dog"]);
    one_line_error(
        &[
            "lipsync",
            audio.join("untexted.wav").to_str().unwrap(),
            "--text-dir",
            "/nonexistent",
        ],
        "not a folder",
    );
}

#[test]
fn words_csv_lists_the_json_words() {
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let input = sample(FOX);
    let input = input.to_str().unwrap();
    let v = json(&ok(&["lipsync", input, "--refs", refs, "--text", FOX_TEXT]));
    let csv = String::from_utf8(
        ok(&[
            "lipsync",
            input,
            "--refs",
            refs,
            "--text",
            FOX_TEXT,
            "-f",
            "words-csv",
        ])
        .stdout,
    )
    .unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("start,end,word,confidence"));
    let rows: Vec<(f64, f64, String, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 4, "{l}");
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].to_owned(),
                f[3].parse().unwrap(),
            )
        })
        .collect();
    let from_json = words(&v);
    assert_eq!(rows.len(), from_json.len());
    for (c, j) in rows.iter().zip(&from_json) {
        assert_eq!((c.0, c.1, &c.2), (j.0, j.1, &j.2));
        assert!((c.3 - j.3).abs() < 1e-9);
    }
    one_line_error(&["lipsync", input, "-f", "words-csv"], "--text");
}

/// `lpvox eval --text` lip-syncs each labelled file with its metadata.tsv text and counts its
/// word boundaries against align/<utt>.words.tsv: two a labelled word, per speaker and pooled,
/// shares between 0 and 1, the transcript mode's frames scored as without it.
#[test]
fn eval_text_counts_every_labelled_word_boundary() {
    let Some(speech) = shared::speech_dir("eval_text_counts_every_labelled_word_boundary") else {
        return;
    };
    let data = speech.join("cmu-arctic-samples");
    let dir = tempfile::tempdir().unwrap();
    let refs = refs_with_network(dir.path());
    let refs = refs.to_str().unwrap();
    let data_s = data.to_str().unwrap();
    let out = ok(&["eval", "--data", data_s, "--refs", refs, "--text", "--json"]);
    let v = json(&out);
    let wb = &v["word_boundaries"];
    let mut labelled = 0;
    for entry in std::fs::read_dir(data.join("align")).unwrap() {
        let path = entry.unwrap().path();
        if path.to_string_lossy().ends_with(".words.tsv") {
            let text = std::fs::read_to_string(&path).unwrap();
            labelled += 2 * text
                .lines()
                .skip(1)
                .filter(|l| !l.trim().is_empty())
                .count();
        }
    }
    assert!(labelled > 50, "{labelled}");
    assert_eq!(wb["pooled"]["labelled"].as_u64(), Some(labelled as u64));
    let per = wb["per_speaker"].as_object().unwrap();
    assert_eq!(per.len(), 2, "{per:?}"); // aew and axb
    let sum: u64 = per.values().map(|s| s["labelled"].as_u64().unwrap()).sum();
    assert_eq!(sum, labelled as u64);
    for key in ["within_20ms", "within_50ms", "precision_50ms"] {
        let x = wb["pooled"][key].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&x), "{key}: {x}");
    }
    assert!(wb["pooled"]["within_20ms"].as_f64() <= wb["pooled"]["within_50ms"].as_f64());
    // The frame scores are there as without --text.
    let plain = json(&ok(&["eval", "--data", data_s, "--refs", refs, "--json"]));
    assert!(plain.get("word_boundaries").is_none());
    assert_eq!(
        v.as_object().unwrap().len(),
        plain.as_object().unwrap().len() + 1
    );
}
