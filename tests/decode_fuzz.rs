//! Damaged audio never panics the decoder: seeded random corruption of every bundled format,
//! random bytes behind real headers, and truncation at random points. Each case must give
//! either audio or an error (this is the hound-style fuzz check run as an ordinary test).

#[path = "support/cli.rs"]
mod cli;
use cli::sample_bytes as sample;

use std::path::Path;

use proptest::prelude::*;

const FORMATS: [&str; 5] = [
    "slt-fox-16k-s16.wav",
    "slt-fox-16k-u8.wav",
    "slt-fox-16k.flac",
    "slt-fox-16k.ogg",
    "slt-fox-16k.mp3",
];

fn decode(bytes: &[u8], name: &str) {
    match lpvox::audio::read_audio_bytes(bytes, Path::new(name)) {
        Ok(audio) => {
            assert!(
                audio.samples.iter().all(|s| s.is_finite()),
                "{name}: non-finite sample"
            );
            assert!(!audio.samples.is_empty());
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

/// 256 cases from a fixed seed, so CI and every run see the same cases (a failure reproduces);
/// `PROPTEST_RNG_SEED=<n> PROPTEST_CASES=<n>` searches further.
fn config() -> ProptestConfig {
    let mut config = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        config.cases = 256;
    }
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = proptest::test_runner::RngSeed::Fixed(0x006c_7076_6f78);
    }
    config
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn corrupted_files_decode_or_fail_cleanly(
        which in 0usize..FORMATS.len(),
        flips in prop::collection::vec((0.0f64..1.0, any::<u8>()), 1..40),
        cut in 0.0f64..1.0,
    ) {
        let name = FORMATS[which];
        let mut bytes = sample(name);
        // Keep mostly the first few kilobytes so the case stays quick.
        bytes.truncate(8192.max((bytes.len() as f64 * cut * 0.2) as usize).min(bytes.len()));
        for (pos, value) in flips {
            let i = (pos * bytes.len() as f64) as usize % bytes.len();
            bytes[i] = value;
        }
        decode(&bytes, name);
    }

    #[test]
    fn random_bytes_behind_a_riff_header_fail_cleanly(tail in prop::collection::vec(any::<u8>(), 0..400)) {
        let mut bytes = b"RIFF\x00\x01\x00\x00WAVEfmt ".to_vec();
        bytes.extend(tail);
        decode(&bytes, "random.wav");
    }
}
