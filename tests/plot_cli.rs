//! `lpvox plot` and `lpvox preview` end to end: where their outputs go, batches, and one-line
//! errors that leave nothing behind.
#![cfg(feature = "plot")]

#[path = "support/cli.rs"]
mod cli;

use std::path::{Path, PathBuf};
use std::process::Output;

use cli::{lpvox, sample};

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A failure: exit status `code`, one line on stderr starting `lpvox: error:` and holding
/// `needle`, no panic.
fn assert_one_line_failure(out: &Output, code: i32, needle: &str, what: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "{what}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    assert!(err.starts_with("lpvox: error: "), "{what}: {err}");
    assert!(err.contains(needle), "{what}: should say {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    let reader = png::Decoder::new(std::io::Cursor::new(&bytes[..]))
        .read_info()
        .unwrap();
    (reader.info().width, reader.info().height)
}

/// The files in `dir`, sorted (hidden ones too: a left-over temporary file would show).
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A folder holding copies of the two speech samples.
fn takes() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("fox.wav");
    let b = dir.path().join("hello.wav");
    std::fs::copy(sample("slt-fox-16k-s16.wav"), &a).unwrap();
    std::fs::copy(sample("ked-hello-16k-s16.wav"), &b).unwrap();
    (dir, a, b)
}

#[test]
fn plot_writes_png_or_svg_beside_the_input_or_where_told() {
    let (dir, fox, hello) = takes();
    let out = lpvox(&["plot", s(&fox)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    assert_eq!(png_size(&dir.path().join("fox.png")), (1600, 900));

    let svg = dir.path().join("figure.svg");
    let out = lpvox(&["plot", s(&hello), "-o", s(&svg), "--what", "waveform,cues"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.contains(">\ncues\n</text>"),
        "{}",
        &text[..200]
    );
    assert!(
        !text.contains(">\nkHz\n</text>"),
        "a spectrogram that was not asked for"
    );

    let small = dir.path().join("small.img");
    let out = lpvox(&[
        "plot",
        s(&fox),
        "-o",
        s(&small),
        "-f",
        "png",
        "--size",
        "800x500",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(png_size(&small), (800, 500));

    let side = dir.path().join("side.png");
    let robot = dir.path().join("robot.wav");
    assert!(lpvox(&["robot", s(&fox), "-o", s(&robot)]).status.success());
    let out = lpvox(&["plot", s(&fox), "--compare", s(&robot), "-o", s(&side)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(png_size(&side), (1600, 900));
}

#[test]
fn plot_and_preview_run_as_batches() {
    let (dir, _, _) = takes();
    let figures = dir.path().join("figures");
    let out = lpvox(&[
        "plot",
        s(dir.path()),
        "-O",
        s(&figures),
        "-f",
        "svg",
        "--what",
        "spectrogram",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(listing(&figures), ["fox.svg", "hello.svg"]);
    assert!(
        stderr(&out).contains("2 done, 0 failed, 0 skipped"),
        "{}",
        stderr(&out)
    );

    let pages = dir.path().join("pages");
    let out = lpvox(&[
        "preview",
        s(dir.path()),
        "-O",
        s(&pages),
        "--progress",
        "json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(listing(&pages), ["fox.html", "hello.html"]);
    let events: Vec<serde_json::Value> = stderr(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(events.last().unwrap()["type"], "summary");
    assert_eq!(events.last().unwrap()["done"], 2);
}

#[test]
fn preview_writes_the_page_beside_the_input_and_links_audio_when_asked() {
    let (dir, fox, _) = takes();
    let out = lpvox(&["preview", s(&fox)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let page = std::fs::read_to_string(dir.path().join("fox.html")).unwrap();
    assert!(page.contains("data:audio/wav;base64,"));

    // A second mouth from lpvox's own JSON and from Rhubarb's JSON layout.
    let json = dir.path().join("cues.json");
    assert!(
        lpvox(&[
            "lipsync",
            s(&fox),
            "-o",
            s(&json),
            "--classifier",
            "template"
        ])
        .status
        .success()
    );
    let rhubarb = dir.path().join("rhubarb.json");
    assert!(
        lpvox(&["lipsync", s(&fox), "-o", s(&rhubarb), "-f", "rhubarb-json"])
            .status
            .success()
    );
    for cues in [&json, &rhubarb] {
        let out_page = dir.path().join("with-cues.html");
        let out = lpvox(&["preview", s(&fox), "-o", s(&out_page), "--cues", s(cues)]);
        assert!(out.status.success(), "{}", stderr(&out));
        let page = std::fs::read_to_string(&out_page).unwrap();
        assert!(page.contains(r#"id="mouth2""#));
    }

    let linked = dir.path().join("linked");
    std::fs::create_dir(&linked).unwrap();
    let out_page = linked.join("take.html");
    let out = lpvox(&[
        "preview",
        s(&fox),
        "-o",
        s(&out_page),
        "--link-audio",
        "--robot",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        listing(&linked),
        ["take.audio.wav", "take.html", "take.robot.wav"]
    );
}

#[test]
fn bad_inputs_and_flags_fail_with_one_line_and_leave_nothing() {
    let (dir, fox, hello) = takes();
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let png = out_dir.join("x.png");
    let html = out_dir.join("x.html");
    let text = dir.path().join("notes.wav");
    std::fs::write(&text, "not audio\n").unwrap();
    let missing = dir.path().join("missing.wav");
    let bad_cues = dir.path().join("bad.tsv");
    std::fs::write(&bad_cues, "0.00\tX\n0.40\tZ\n").unwrap();
    let before = std::fs::read(&fox).unwrap();
    let jpg = out_dir.join("x.jpg");
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        (vec!["plot", s(&missing), "-o", s(&png)], 1, "missing.wav"),
        (vec!["plot", s(&text), "-o", s(&png)], 1, "notes.wav"),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--size", "1600"],
            2,
            "WIDTHxHEIGHT",
        ),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--size", "0x900"],
            2,
            "WIDTHxHEIGHT",
        ),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--size", "200x120"],
            1,
            "at least",
        ),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--what", "waveform,pitch"],
            2,
            "pitch",
        ),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--range-db", "5"],
            1,
            "dB range",
        ),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--max-frequency", "12000"],
            1,
            "maximum frequency",
        ),
        (vec!["plot", s(&fox), "-o", s(&jpg)], 2, ".jpg"),
        (
            vec!["plot", s(&fox), "-o", s(&png), "--compare", s(&missing)],
            1,
            "missing.wav",
        ),
        (
            vec![
                "plot",
                s(&fox),
                s(&hello),
                "--compare",
                s(&fox),
                "-O",
                s(&out_dir),
            ],
            2,
            "--compare",
        ),
        (
            vec!["plot", s(&fox), "-f", "png", "-o", s(&fox)],
            1,
            "refusing to overwrite",
        ),
        (
            vec!["preview", s(&missing), "-o", s(&html)],
            1,
            "missing.wav",
        ),
        (
            vec!["preview", s(&fox), "-o", s(&html), "--cues", s(&missing)],
            1,
            "missing.wav",
        ),
        (
            vec!["preview", s(&fox), "-o", s(&html), "--cues", s(dir.path())],
            1,
            "Is a directory",
        ),
        (
            vec!["preview", s(&fox), "-o", s(&html), "--cues", s(&bad_cues)],
            1,
            "line 2",
        ),
        (
            vec!["preview", s(&fox), "-o", s(&html), "--cues", s(&text)],
            1,
            "line 1",
        ),
        (
            vec![
                "preview",
                s(&fox),
                s(&hello),
                "-O",
                s(&out_dir),
                "--cues",
                s(&bad_cues),
            ],
            2,
            "--cues",
        ),
        (
            vec!["preview", s(&fox), "-o", s(&fox)],
            1,
            "refusing to overwrite",
        ),
        (
            vec!["preview", s(&fox), "-o", s(&html), "--fps", "500"],
            1,
            "fps",
        ),
    ];
    for (args, code, needle) in cases {
        let out = lpvox(&args);
        assert_one_line_failure(&out, code, needle, &args.join(" "));
        assert!(
            listing(&out_dir).is_empty(),
            "{args:?} left {:?}",
            listing(&out_dir)
        );
    }
    assert_eq!(std::fs::read(&fox).unwrap(), before);
}

#[test]
fn the_binary_needs_no_system_font_library() {
    let out = match std::process::Command::new("ldd")
        .arg(env!("CARGO_BIN_EXE_lpvox"))
        .output()
    {
        Ok(out) if out.status.success() => out,
        _ => {
            eprintln!("skipped the_binary_needs_no_system_font_library: no ldd here");
            return;
        }
    };
    let libraries = String::from_utf8_lossy(&out.stdout);
    for library in ["fontconfig", "freetype", "expat", "png16", "harfbuzz"] {
        assert!(!libraries.contains(library), "{library}: {libraries}");
    }
}
