//! Lip-sync a recording held in memory and print its mouth cues the way Rhubarb's TSV does
//! (start time, shape letter), then the phonetic script.
//!
//! ```text
//! cargo run --release --example lipsync_buffer [IN.wav]
//! ```
//!
//! With no argument it reads the bundled sample.

use lpvox::lipsync::{LipSyncConfig, ReferenceSet, lipsync_audio};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), lpvox::Error> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav").to_owned()
    });
    // Any buffer will do: here it comes from a file, but `Audio::mono(samples, rate)` or
    // `Audio::from_interleaved(samples, channels, rate)` wrap samples you already have.
    let audio = lpvox::read_audio(&path)?;
    let config = LipSyncConfig {
        fps: 24.0, // the animation's frame rate
        ..LipSyncConfig::default()
    };
    let result = lipsync_audio(&audio, ReferenceSet::builtin(), &config)?;
    println!(
        "# {path}: {:.2} s, {} cues",
        result.duration_s,
        result.mouth_cues.len()
    );
    for cue in &result.mouth_cues {
        println!("{:.2}\t{}", cue.start_s, cue.value.letter());
    }
    println!("{:.2}\tX", result.duration_s);
    println!("# phonetic script");
    for segment in &result.phonemes {
        println!(
            "{:.3}\t{:.3}\t{}",
            segment.start_s,
            segment.end_s,
            segment.value.name()
        );
    }
    Ok(())
}
