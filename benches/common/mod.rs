//! Shared helpers for lpvox's benchmarks (plain `harness = false` mains: no framework to build).
//!
//! Each measurement runs a closure `runs` times after one warm-up and reports the median wall
//! time, so figures are medians from one process, comparable within a run.
#![allow(dead_code)]

use std::time::{Duration, Instant};

/// Median wall time of `runs` calls of `f` (after one untimed warm-up call).
///
/// `LPVOX_BENCH_RUNS=1` overrides the count, e.g. to count instructions under
/// `valgrind --tool=callgrind`, which is repeatable when the machine is busy.
pub fn median_time<T>(runs: usize, mut f: impl FnMut() -> T) -> Duration {
    let runs = std::env::var("LPVOX_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(runs)
        .max(1);
    std::hint::black_box(f());
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(f());
            start.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

/// About `seconds` of speech at `rate_hz`: the bundled samples, resampled and repeated.
pub fn speech(rate_hz: u32, seconds: f64) -> Vec<f64> {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut one = Vec::new();
    for name in ["slt-fox-16k-s16.wav", "ked-hello-16k-s16.wav"] {
        let audio = lpvox::read_audio(format!("{root}/samples/{name}")).expect("bundled sample");
        one.extend(
            lpvox::audio::resample(&audio, rate_hz)
                .expect("resample")
                .samples,
        );
    }
    let want = (seconds * f64::from(rate_hz)) as usize;
    one.iter().copied().cycle().take(want).collect()
}

/// Prints one result line: name, median, and × real time for `audio_s` seconds of audio.
pub fn report(name: &str, median: Duration, audio_s: f64) {
    let secs = median.as_secs_f64();
    println!(
        "{name:<40} median {:>9.3} ms for {audio_s:.0} s of audio = {:>8.0}x real time",
        secs * 1e3,
        audio_s / secs
    );
}
