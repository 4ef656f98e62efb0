//! Real-time lip-sync cost: `cargo bench --bench live`.
//!
//! 60 s of the bundled speech (repeated) through `LiveLipSync` in 10 ms blocks (as a sound
//! card delivers them), polling every frame, at look-aheads 0, 80 and 200 ms; and the offline
//! lip-sync of the same audio for comparison. Medians of 9 runs, × real time, on one core;
//! also the thread's CPU time (Linux `/proc/thread-self/schedstat`), which does not count time
//! waiting for a core another process holds.

#[path = "common/mod.rs"]
mod common;

use lpvox::lipsync::{LipSyncConfig, LiveConfig, LiveLipSync, ReferenceSet, lipsync_audio};

/// CPU time this thread has run, if the kernel reports it.
fn thread_cpu() -> Option<std::time::Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(std::time::Duration::from_nanos(ns))
}

fn median_cpu<T>(runs: usize, mut f: impl FnMut() -> T) -> Option<std::time::Duration> {
    std::hint::black_box(f());
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = thread_cpu()?;
        std::hint::black_box(f());
        times.push(thread_cpu()? - start);
    }
    times.sort();
    Some(times[times.len() / 2])
}

fn main() {
    let seconds = 60.0;
    let rate = 16_000;
    let samples: Vec<f32> = common::speech(rate, seconds)
        .iter()
        .map(|&v| v as f32)
        .collect();
    let refs = ReferenceSet::builtin();
    println!("input: {seconds:.0} s at {rate} Hz, pushed in 10 ms blocks; one core");
    for lookahead_ms in [0.0, 80.0, 200.0] {
        let config = LiveConfig {
            lookahead_ms,
            ..LiveConfig::default()
        };
        let mut run = || {
            let mut live = LiveLipSync::new(refs, config).unwrap();
            let mut frames = 0usize;
            for block in samples.chunks(160) {
                live.push(block).unwrap();
                while let Some(f) = live.poll() {
                    std::hint::black_box(f);
                    frames += 1;
                }
            }
            live.finish().unwrap();
            while live.poll().is_some() {
                frames += 1;
            }
            frames
        };
        let t = common::median_time(9, &mut run);
        common::report(&format!("live, look-ahead {lookahead_ms} ms"), t, seconds);
        if let Some(cpu) = median_cpu(9, &mut run) {
            common::report("  thread CPU time", cpu, seconds);
        }
    }
    let audio = lpvox::Audio {
        samples: samples.iter().map(|&v| f64::from(v)).collect(),
        sample_rate_hz: rate,
        source_channels: 1,
    };
    let config = LipSyncConfig::default();
    let t = common::median_time(9, || lipsync_audio(&audio, refs, &config).unwrap());
    common::report("offline lipsync_audio, same audio", t, seconds);
    if let Some(cpu) = median_cpu(9, || lipsync_audio(&audio, refs, &config).unwrap()) {
        common::report("  thread CPU time", cpu, seconds);
    }
}
