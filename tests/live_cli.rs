//! `lpvox lipsync --live` end to end (issue 15): raw PCM and WAV streams on standard input, one
//! JSON line per animation frame, the latency bound, a slow reader, and bad input.

use std::io::{Read, Write};
use std::process::{Command, Output, Stdio};

use lpvox::lipsync::{LiveConfig, LiveLipSync, ReferenceSet};
use serde_json::Value;

const LPVOX: &str = env!("CARGO_BIN_EXE_lpvox");

/// The bundled fox sample at 16 kHz, as f32 samples.
fn fox() -> Vec<f32> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav");
    let audio = lpvox::read_audio(path).unwrap();
    audio.samples.iter().map(|&v| v as f32).collect()
}

fn s16le(samples: &[f32]) -> Vec<u8> {
    samples
        .iter()
        .flat_map(|&v| ((v * 32768.0).round().clamp(-32768.0, 32767.0) as i16).to_le_bytes())
        .collect()
}

fn f32le(samples: &[f32]) -> Vec<u8> {
    samples.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Runs `lpvox lipsync --live ARGS` with `input` on standard input.
fn live(args: &[&str], input: Vec<u8>) -> Output {
    let mut child = Command::new(LPVOX)
        .args(["lipsync", "--live"])
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("lpvox runs");
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    out
}

fn lines(out: &Output) -> Vec<Value> {
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// Checks every line's fields, the weights' sum, the frame times and the latency bound.
fn check_lines(frames: &[Value], lookahead_s: f64) {
    for (j, f) in frames.iter().enumerate() {
        let time = f["time"].as_f64().unwrap();
        assert!(
            (time - j as f64 / 30.0).abs() < 1e-4,
            "line {j}: time {time}"
        );
        let shape = f["shape"].as_str().unwrap();
        assert!("ABCDEFGHX".contains(shape) && shape.len() == 1, "{shape}");
        let weights = f["weights"].as_object().unwrap();
        assert_eq!(weights.len(), 9);
        let sum: f64 = weights.values().map(|w| w.as_f64().unwrap()).sum();
        // Nine values printed to four decimals.
        assert!((sum - 1.0).abs() < 5e-4, "line {j}: weights sum to {sum}");
        let latency = f["emittedAt"].as_f64().unwrap() - time;
        assert!(
            latency <= lookahead_s + 0.010 + 1e-4,
            "line {j}: out {latency} s after its time (look-ahead {lookahead_s} s)"
        );
    }
}

#[test]
fn raw_and_wav_streams_give_a_line_per_frame_within_the_latency_bound() {
    let x = fox();
    let refs = ReferenceSet::builtin();
    for (lookahead, args) in [
        (0.08, vec![]),
        (0.0, vec!["--lookahead-ms", "0"]),
        (0.2, vec!["--lookahead-ms", "200"]),
    ] {
        let out = live(&args, s16le(&x));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            out.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let frames = lines(&out);
        assert_eq!(frames.len(), 129, "{args:?}");
        check_lines(&frames, lookahead);
        // The CLI's blocks give the library's offline mode (the whole signal as one block).
        let quantised: Vec<f32> = x
            .iter()
            .map(|&v| (v * 32768.0).round().clamp(-32768.0, 32767.0) / 32768.0)
            .collect();
        let config = LiveConfig {
            lookahead_ms: lookahead * 1000.0,
            ..LiveConfig::default()
        };
        let offline = LiveLipSync::run(refs, config, &quantised).unwrap();
        for (line, want) in frames.iter().zip(&offline) {
            assert_eq!(
                line["shape"].as_str().unwrap(),
                want.shape.letter().to_string()
            );
        }
    }
    // A WAV stream (its header read from the pipe), and f32 raw input at 48 kHz in stereo.
    let wav = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/samples/slt-fox-16k-s16.wav"
    ))
    .unwrap();
    let out = live(&[], wav);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let from_wav = lines(&out);
    let from_raw = lines(&live(&[], s16le(&x)));
    assert_eq!(from_wav.len(), 129);
    for (a, b) in from_wav.iter().zip(&from_raw) {
        assert_eq!(a["shape"], b["shape"]);
    }
    let stereo48: Vec<f32> = x.iter().flat_map(|&v| [v, v, v, v, v, v]).collect();
    let out = live(
        &[
            "--raw-format",
            "f32le",
            "--raw-rate",
            "48000",
            "--raw-channels",
            "2",
        ],
        f32le(&stereo48),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = lines(&out);
    assert_eq!(frames.len(), 129);
    check_lines(&frames, 0.08);
}

#[test]
fn bad_input_flushes_the_earlier_frames_then_fails_with_one_line() {
    let x = fox();
    let cut = 16_000; // one second
    let cases: Vec<(Vec<&str>, Vec<u8>, &str)> = vec![
        // An odd byte count: the stream ends inside a 16-bit sample.
        (
            vec![],
            {
                let mut b = s16le(&x[..cut]);
                b.push(7);
                b
            },
            "inside a sample",
        ),
        // Stereo ending inside a frame (one sample of two).
        (
            vec!["--raw-channels", "2"],
            s16le(&[0.0f32; 2 * 8000 + 1]),
            "inside a sample frame",
        ),
        // A NaN among f32 samples.
        (
            vec!["--raw-format", "f32le"],
            {
                let mut v = x[..cut].to_vec();
                v.push(f32::NAN);
                v.extend_from_slice(&x[cut..]);
                f32le(&v)
            },
            "NaN",
        ),
    ];
    for (args, input, message) in cases {
        let out = live(&args, input);
        assert!(!out.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.starts_with("lpvox: error: ") && stderr.contains(message),
            "{stderr}"
        );
        // Every frame of the audio before the fault is out (the stream so far, flushed).
        let frames = lines(&out);
        assert!(frames.len() >= 15, "{args:?}: {} lines", frames.len());
        let last = frames.last().unwrap()["time"].as_f64().unwrap();
        assert!(last >= 0.45, "{args:?}: last line at {last} s");
        check_lines(&frames, 0.08);
    }
    // Flags out of range.
    let out = live(&["--lookahead-ms", "250"], s16le(&x));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("look-ahead"));
}

/// A reader that does not keep up: the frames it cannot take are dropped and counted, not
/// buffered; the lines written plus the frames dropped are every frame.
#[test]
fn a_slow_reader_gets_frames_dropped_and_counted() {
    // Two minutes of the sample repeated, written at once; standard output not read until
    // standard input is consumed.
    let x = fox();
    let mut long = Vec::new();
    while long.len() < 16_000 * 120 {
        long.extend_from_slice(&x);
    }
    let total = (long.len() as f64 / 16_000.0 * 30.0 - 1e-9).ceil() as usize;
    let mut child = Command::new(LPVOX)
        .args(["lipsync", "--live"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(&s16le(&long)).unwrap();
    drop(stdin);
    // The input is consumed far faster than the output pipe (64 KiB, some 350 lines) drains.
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    let written = stdout.lines().count();
    let dropped: usize = stderr
        .split("dropped ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of dropped frames: {stderr}"));
    assert!(
        dropped > 0 && written < total,
        "{written} written, {dropped} dropped"
    );
    assert_eq!(written + dropped, total, "{stderr}");
    assert!(
        stderr.contains(&format!("of {total} animation frames")),
        "{stderr}"
    );
}
