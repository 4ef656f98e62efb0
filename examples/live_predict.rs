//! Writes the real-time lip-sync's mouth cues of WAV files as lpvox JSON predictions, for the
//! shared scorer (`../shared/tools/eval_lipsync.py --kind lpvox`): how `docs/realtime.md`
//! measures the live mode against the offline one.
//!
//! `cargo run --release --example live_predict -- [--min-hold N] REFS.json LOOKAHEAD_MS OUT_DIR FILE.wav...`
//! (REFS `-` for the built-in set). Each file's frames are the stream's offline mode
//! (`LiveLipSync::run`, which equals any blocking of the stream); consecutive frames of one
//! shape become one cue, the last ending at the file's end.

use std::path::Path;

use lpvox::lipsync::{LiveConfig, LiveLipSync, ReferenceSet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut min_hold_frames = LiveConfig::default().min_hold_frames;
    if args.first().is_some_and(|a| a == "--min-hold") && args.len() > 1 {
        min_hold_frames = args[1].parse()?;
        args.drain(..2);
    }
    if args.len() < 4 {
        return Err("usage: live_predict REFS.json|- LOOKAHEAD_MS OUT_DIR FILE.wav...".into());
    }
    let loaded;
    let refs = if args[0] == "-" {
        ReferenceSet::builtin()
    } else {
        loaded = ReferenceSet::load(Path::new(&args[0]))?;
        &loaded
    };
    let lookahead_ms: f64 = args[1].parse()?;
    let out_dir = Path::new(&args[2]);
    std::fs::create_dir_all(out_dir)?;
    for file in &args[3..] {
        let audio = lpvox::read_audio(file)?;
        let samples: Vec<f32> = audio.samples.iter().map(|&v| v as f32).collect();
        let config = LiveConfig {
            lookahead_ms,
            sample_rate_hz: audio.sample_rate_hz,
            min_hold_frames,
            ..LiveConfig::default()
        };
        let frames = LiveLipSync::run(refs, config, &samples)?;
        let duration = audio.duration_s();
        let mut cues: Vec<(f64, f64, char)> = Vec::new();
        for f in &frames {
            let end = ((f.index + 1) as f64 / config.fps).min(duration);
            match cues.last_mut() {
                Some(c) if c.2 == f.shape.letter() => c.1 = end,
                _ => cues.push((f.time_s, end, f.shape.letter())),
            }
        }
        let json: Vec<serde_json::Value> = cues
            .iter()
            .map(|(s, e, v)| serde_json::json!({"start": s, "end": e, "value": v.to_string()}))
            .collect();
        let stem = Path::new(file).file_stem().unwrap().to_string_lossy();
        std::fs::write(
            out_dir.join(format!("{stem}.json")),
            serde_json::to_string(&serde_json::json!({ "mouthCues": json }))?,
        )?;
    }
    Ok(())
}
