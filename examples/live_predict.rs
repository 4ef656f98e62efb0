//! Writes the real-time lip-sync's mouth cues of WAV files as lpvox JSON predictions, for the
//! shared scorer (`../shared/tools/eval_lipsync.py --kind lpvox`): how `docs/realtime.md`
//! measures the live mode against the offline one.
//!
//! `cargo run --release --example live_predict -- [--min-hold N] [--weights FPS] REFS.json LOOKAHEAD_MS OUT_DIR FILE.wav...`
//! (REFS `-` for the built-in set). Each file's frames are the stream's offline mode
//! (`LiveLipSync::run`, which equals any blocking of the stream); consecutive frames of one
//! shape become one cue, the last ending at the file's end.
//!
//! With `--weights FPS` the stream runs at FPS animation frames a second and each file gets
//! `OUT_DIR/<stem>.weights.tsv` instead: one line per frame, its time then the nine shape
//! weights (A–H, X), as `scripts/closure_ceiling.py` reads them.

use std::path::Path;

use lpvox::lipsync::{LiveConfig, LiveLipSync, ReferenceSet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut min_hold_frames = LiveConfig::default().min_hold_frames;
    let mut weights_fps = None;
    loop {
        match args.first().map(String::as_str) {
            Some("--min-hold") if args.len() > 1 => min_hold_frames = args[1].parse()?,
            Some("--weights") if args.len() > 1 => weights_fps = Some(args[1].parse::<f64>()?),
            _ => break,
        }
        args.drain(..2);
    }
    if args.len() < 4 {
        return Err(
            "usage: live_predict [--min-hold N] [--weights FPS] REFS.json|- LOOKAHEAD_MS OUT_DIR FILE.wav..."
                .into(),
        );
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
            fps: weights_fps.unwrap_or(LiveConfig::default().fps),
            ..LiveConfig::default()
        };
        let frames = LiveLipSync::run(refs, config, &samples)?;
        let stem = Path::new(file).file_stem().unwrap().to_string_lossy();
        if weights_fps.is_some() {
            let mut table = String::new();
            for f in &frames {
                table += &format!("{:.4}", f.time_s);
                for w in f.weights {
                    table += &format!("\t{w:.5}");
                }
                table.push('\n');
            }
            std::fs::write(out_dir.join(format!("{stem}.weights.tsv")), table)?;
            continue;
        }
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
        std::fs::write(
            out_dir.join(format!("{stem}.json")),
            serde_json::to_string(&serde_json::json!({ "mouthCues": json }))?,
        )?;
    }
    Ok(())
}
