//! Replays fuzz inputs through the fuzzed pipeline (`tests/support/pipeline.rs`, the same code
//! the cargo-fuzz target runs): every file in `tests/data/fuzz/` (inputs the fuzzer found to
//! crash, hang or break an invariant, kept after the fix), and the corpus seeds, the bundled
//! samples cut to a few kilobytes, under every selector.

mod support;

use std::path::Path;

use support::pipeline::{NAMES, Selector, run, run_fuzz_input};

#[test]
fn every_kept_fuzz_input_runs_clean() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no inputs in {}", dir.display());
    for path in files {
        eprintln!("{}", path.display());
        run_fuzz_input(&std::fs::read(&path).unwrap());
    }
}

#[test]
fn truncated_samples_run_clean_under_every_selector() {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples");
    for (file, cut) in [
        ("slt-fox-16k-s16.wav", 12_000),
        ("slt-fox-16k-u8.wav", 6_000),
        ("slt-fox-44k1-s24-stereo.wav", 16_000),
        ("slt-fox-16k.flac", 8_000),
        ("slt-fox-16k.ogg", 16_000),
        ("slt-fox-16k.mp3", 8_000),
    ] {
        let bytes = std::fs::read(samples.join(file)).unwrap();
        let mut bytes = bytes[..cut.min(bytes.len())].to_vec();
        if file.ends_with(".wav") {
            fix_wav_sizes(&mut bytes);
        }
        // The seeds are audio: they reach the analysis, not just the decoder.
        let audio = lpvox::audio::read_audio_bytes(&bytes, Path::new(file))
            .unwrap_or_else(|e| panic!("{file} cut to {cut} bytes: {e}"));
        assert!(
            audio.duration_s() > 0.05,
            "{file}: {} s",
            audio.duration_s()
        );
        for selector in 0..16u8 {
            let s = Selector::from_byte(selector);
            // Only the format hints that name the file's own format, and one that does not.
            if s.name != NAMES[0] && !file.ends_with(&s.name[4..]) {
                continue;
            }
            run(&bytes, s);
        }
    }
}

/// A WAV file cut short, made whole again: the RIFF and data chunk sizes rewritten to what is
/// left (a cut WAV is otherwise refused as truncated and never reaches the analysis).
fn fix_wav_sizes(bytes: &mut [u8]) {
    let data = bytes
        .windows(4)
        .position(|w| w == b"data")
        .expect("a data chunk");
    let riff = u32::try_from(bytes.len() - 8).unwrap();
    bytes[4..8].copy_from_slice(&riff.to_le_bytes());
    // Whole frames only (the stereo 24-bit sample has 6-byte frames).
    let size = (bytes.len() - data - 8) / 6 * 6;
    let size = u32::try_from(size).unwrap();
    bytes[data + 4..data + 8].copy_from_slice(&size.to_le_bytes());
}
