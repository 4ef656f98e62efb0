//! Synthesizer throughput: `cargo bench --bench synth`.
//!
//! Medians over 60 s of speech at the synth commands' settings (20 kHz, order 24, 100 frames/s):
//! analysis plus resynthesis for each excitation, resynthesis alone, and time-stretching; then
//! stretching the same 60 s by 1.5 as whole processes, `lpvox stretch` against the `rubberband`
//! CLI (R2, its default engine) and `sox tempo` run in the same session, with the ratio.

#[path = "common/mod.rs"]
mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use lpvox::synth::{Excitation, Preset, SynthConfig, Synthesizer};
use lpvox::{AnalysisConfig, Analyzer};

fn main() {
    let seconds = 60.0;
    let config = AnalysisConfig {
        frame_rate_hz: 100.0,
        ..AnalysisConfig::default()
    };
    let signal = common::speech(config.sample_rate_hz, seconds);
    let mut analyzer = Analyzer::new(config).unwrap();
    let analysis = analyzer.analyze(&signal);
    let runs = 7;

    let median = common::median_time(runs, || analyzer.analyze(&signal));
    common::report("analysis, 100 frames/s", median, seconds);

    let mut cases: Vec<(String, SynthConfig)> = [
        ("residual (resynthesis)", Excitation::Residual),
        ("vocoder, band mixing", Excitation::Vocoder),
        ("noise (whisper)", Excitation::Noise),
    ]
    .into_iter()
    .map(|(name, excitation)| {
        (
            name.to_string(),
            SynthConfig {
                excitation,
                ..SynthConfig::default()
            },
        )
    })
    .collect();
    cases.push((
        "residual stretch, duration x1.5".into(),
        SynthConfig {
            tempo: 1.0 / 1.5,
            ..SynthConfig::default()
        },
    ));
    cases.push((
        "vocoder stretch, duration x1.5".into(),
        SynthConfig {
            excitation: Excitation::Vocoder,
            tempo: 1.0 / 1.5,
            ..SynthConfig::default()
        },
    ));
    for preset in ["robot", "giant"] {
        let mut cfg = SynthConfig::default();
        Preset::named(preset).unwrap().settings.apply(&mut cfg);
        cases.push((format!("preset {preset}"), cfg));
    }
    for (name, cfg) in &cases {
        let mut synth = Synthesizer::new(cfg.clone()).unwrap();
        let alone = common::median_time(runs, || synth.synthesize(&analysis));
        let both = common::median_time(runs, || {
            let a = analyzer.analyze(&signal);
            synth.synthesize(&a)
        });
        common::report(&format!("{name}: synthesis"), alone, seconds);
        common::report(&format!("{name}: analysis + synthesis"), both, seconds);
    }

    // Whole processes on the same file: lpvox stretch against Rubber Band and sox.
    let dir = std::env::temp_dir().join(format!("lpvox-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("speech60.wav");
    let output = dir.join("out.wav");
    lpvox::audio::write_wav(
        &input,
        &signal,
        config.sample_rate_hz,
        lpvox::audio::WavFormat::Pcm16,
    )
    .unwrap();
    let (i, o) = (input.to_str().unwrap(), output.to_str().unwrap());
    let lpvox_bin = env!("CARGO_BIN_EXE_lpvox");
    let commands: Vec<(&str, Vec<&str>)> = vec![
        (
            "lpvox stretch (residual)",
            vec![lpvox_bin, "stretch", i, "-o", o, "--duration-scale", "1.5"],
        ),
        (
            "lpvox stretch --excitation vocoder",
            vec![
                lpvox_bin,
                "stretch",
                i,
                "-o",
                o,
                "--duration-scale",
                "1.5",
                "--excitation",
                "vocoder",
            ],
        ),
        (
            "rubberband -t 1.5 (R2)",
            vec!["rubberband", "-q", "-t", "1.5", i, o],
        ),
        (
            "rubberband -3 -t 1.5 (R3)",
            vec!["rubberband", "-q", "-3", "-t", "1.5", i, o],
        ),
        (
            "sox tempo -s 0.6667",
            vec!["sox", "-R", i, o, "tempo", "-s", "0.666667"],
        ),
    ];
    println!();
    let mut rubberband = None;
    let mut results = Vec::new();
    for (name, argv) in &commands {
        match time_process(argv, 5) {
            Some(t) => {
                common::report(&format!("process: {name}"), t, seconds);
                if name.starts_with("rubberband -t") {
                    rubberband = Some(t);
                }
                results.push((name, t));
            }
            None => println!("{name:<40} not available ({} not found or failed)", argv[0]),
        }
    }
    if let Some(rb) = rubberband {
        for (name, t) in results {
            println!(
                "{name:<40} {:>6.2}x Rubber Band R2's speed",
                rb.as_secs_f64() / t.as_secs_f64()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Median wall time of `runs` runs of a command (after one warm-up), or `None` if it fails.
fn time_process(argv: &[&str], runs: usize) -> Option<Duration> {
    let run = || {
        Command::new(argv[0])
            .args(&argv[1..])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .ok()
            .filter(|s| s.success())
    };
    if !Path::new(argv[0]).is_absolute() && which(argv[0]).is_none() {
        return None;
    }
    run()?;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        run()?;
        times.push(start.elapsed());
    }
    times.sort();
    Some(times[runs / 2])
}

fn which(name: &str) -> Option<std::path::PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| Path::new(d).join(name))
        .find(|p| p.is_file())
}
