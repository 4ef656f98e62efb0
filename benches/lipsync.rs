//! Lip-sync speed, end to end: `cargo bench --bench lipsync`.
//!
//! A 60 s WAV (the bundled samples, repeated) is written to a temporary file; each timed run
//! streams it in (`lipsync_file`), analyses it with the built-in reference set's settings at twice 30 fps,
//! classifies, decodes, builds cues and tracks, renders lpvox JSON and writes it atomically
//! (as `lpvox lipsync -o` does). Also reported: the stages on their own, and the paper's
//! template classifier. Medians of 9 runs, × real time, on one core. Besides wall time, the
//! CPU time of the benchmark thread (Linux `/proc/thread-self/schedstat`) is reported, which
//! does not count time spent waiting for a core another process holds, nor the wait for the
//! disk to confirm the write (`fsync`).

#[path = "common/mod.rs"]
mod common;

use lpvox::audio::resample as to_rate;
use lpvox::lipsync::export::{Format, OutputInfo, render, render_to};
use lpvox::lipsync::{
    ClassifierKind, LipSyncConfig, ReferenceSet, lipsync_audio, lipsync_file, lipsync_frames,
};
use lpvox::{Analyzer, read_audio};

/// CPU time this thread has run, if the kernel reports it.
fn thread_cpu() -> Option<std::time::Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(std::time::Duration::from_nanos(ns))
}

/// Median thread CPU time of `runs` calls of `f` (after one warm-up).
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
    let samples = common::speech(rate, seconds);
    let dir = std::env::temp_dir().join(format!("lpvox-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let wav = dir.join("speech-60s.wav");
    lpvox::audio::write_wav(&wav, &samples, rate, lpvox::audio::WavFormat::Pcm16).unwrap();
    let out = dir.join("speech-60s.json");
    let refs = ReferenceSet::builtin();
    let config = LipSyncConfig::default();
    let analysis_config = config.analysis_for(refs);
    println!(
        "input: {seconds:.0} s at {rate} Hz; analysis {} Hz, order {}, {} frames/s; one core",
        analysis_config.sample_rate_hz, analysis_config.order, analysis_config.frame_rate_hz
    );
    let info = OutputInfo {
        sound_file: wav.to_string_lossy().into_owned(),
        absolute_sound_file: wav.to_string_lossy().into_owned(),
    };
    // As `lpvox lipsync -o` runs: the file streamed in, the JSON streamed to an atomic file.
    let mut run = || {
        let result = lipsync_file(&wav, analysis_config, refs, &config).unwrap();
        let mut file = lpvox::audio::AtomicFile::create(&out).unwrap();
        render_to(&result, &info, Format::Json, &mut file).unwrap();
        file.commit().unwrap();
    };
    let mut in_memory = || {
        let audio = read_audio(&wav).unwrap();
        let result = lipsync_audio(&audio, refs, &config).unwrap();
        render(&result, &info, Format::Json)
    };
    let t = common::median_time(9, &mut in_memory);
    common::report("end to end: WAV file in, JSON text out", t, seconds);
    let end_to_end = common::median_time(9, &mut run);
    common::report(
        "end to end: WAV file in, JSON file out",
        end_to_end,
        seconds,
    );
    if let Some(cpu) = median_cpu(9, &mut run) {
        common::report("end to end, thread CPU time", cpu, seconds);
    }

    // Stages.
    let mut analyzer = Analyzer::new(analysis_config).unwrap();
    let audio = read_audio(&wav).unwrap();
    let t = common::median_time(9, || read_audio(&wav).unwrap());
    common::report("  read WAV", t, seconds);
    let t = common::median_time(9, || {
        to_rate(&audio, analysis_config.sample_rate_hz).unwrap()
    });
    common::report("  decimate to the analysis rate", t, seconds);
    let at_rate = to_rate(&audio, analysis_config.sample_rate_hz).unwrap();
    let t = common::median_time(9, || analyzer.analyze(&at_rate.samples));
    common::report("  LPC analysis (with voicing and F0)", t, seconds);
    let analysis = analyzer.analyze(&at_rate.samples);
    let t = common::median_time(9, || {
        lipsync_frames(
            &analysis.frames,
            &analysis.config,
            audio.duration_s(),
            refs,
            &config,
        )
        .unwrap()
    });
    common::report("  classify + decode + cues + tracks", t, seconds);
    let result = lipsync_frames(
        &analysis.frames,
        &analysis.config,
        audio.duration_s(),
        refs,
        &config,
    )
    .unwrap();
    let t = common::median_time(9, || render(&result, &info, Format::Json));
    common::report("  render JSON", t, seconds);
    let template = LipSyncConfig {
        classifier: ClassifierKind::Template,
        ..config
    };
    let t = common::median_time(9, || {
        lipsync_frames(
            &analysis.frames,
            &analysis.config,
            audio.duration_s(),
            refs,
            &template,
        )
        .unwrap()
    });
    common::report("  template classifier (paper) instead", t, seconds);
    // Baseline in the same process: the analysis at the core's defaults (20 kHz, order 24).
    let mut core = Analyzer::new(lpvox::AnalysisConfig::default()).unwrap();
    let t = common::median_time(9, || core.analyze_audio(&audio).unwrap());
    common::report("baseline: analysis at 20 kHz, order 24", t, seconds);
    if let Some(cpu) = median_cpu(9, || core.analyze_audio(&audio).unwrap()) {
        common::report("baseline, thread CPU time", cpu, seconds);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
