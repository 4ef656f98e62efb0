//! Analysis throughput: `cargo bench --bench throughput`.
//!
//! Reports the median of several runs over 60 s of speech at the default settings (20 kHz,
//! order 24, 60 frames/s), as × real time, and what that means for an hour of speech.

#[path = "common/mod.rs"]
mod common;

use lpvox::{AnalysisConfig, Analyzer};

fn main() {
    let seconds = 60.0;
    let config = AnalysisConfig::default();
    let signal = common::speech(config.sample_rate_hz, seconds);
    let mut analyzer = Analyzer::new(config).unwrap();
    let median = common::median_time(9, || analyzer.analyze(&signal));
    common::report("analysis (LPC + voicing + F0)", median, seconds);
    println!(
        "{:<40} {:.2} s for one hour of 20 kHz speech (one core)",
        "",
        median.as_secs_f64() * 3600.0 / seconds
    );

    // The peer scripts' frame settings (20 ms Hamming frames every 10 ms), for comparison with
    // `../shared/tools/peers/bench_lpc_analysis.py` (Praat "To LPC" on the same material).
    let peer = AnalysisConfig {
        frame_rate_hz: 100.0,
        window_ms: Some(20.0),
        ..config
    };
    let mut peer_analyzer = Analyzer::new(peer).unwrap();
    let median = common::median_time(9, || peer_analyzer.analyze(&signal));
    common::report("analysis at 100 frames/s, 20 ms window", median, seconds);

    // Kernels in the same process: the lag-blocked autocorrelation the analyser uses against
    // one dot product per lag, on every 667-sample frame of the signal at order 24.
    let frames: Vec<&[f64]> = signal.chunks_exact(667).collect();
    let padded: Vec<Vec<f64>> = frames
        .iter()
        .map(|f| {
            let mut p = f.to_vec();
            p.resize(
                lpvox::analysis::autocorrelation::padded_len(667, 0, 25),
                0.0,
            );
            p
        })
        .collect();
    let mut r = vec![0.0; 25];
    let blocked = common::median_time(9, || {
        for p in &padded {
            lpvox::analysis::autocorrelation::autocorrelation_padded(p, 667, 0, &mut r);
        }
    });
    let per_lag = common::median_time(9, || {
        for f in &frames {
            for (lag, slot) in r.iter_mut().enumerate() {
                *slot = lpvox::analysis::autocorrelation::dot(&f[..f.len() - lag], &f[lag..]);
            }
        }
    });
    let audio_s = (frames.len() * 667) as f64 / 20_000.0;
    common::report("autocorrelation 667 x 25, lag-blocked", blocked, audio_s);
    common::report("autocorrelation 667 x 25, dot per lag", per_lag, audio_s);

    // The LPC part alone (no pitch search), for the 17k multiply-adds per frame estimate.
    let mut spectrum = lpvox::analysis::LpcSpectrum::new(32);
    let analysis = analyzer.analyze(&signal);
    let mut out = vec![0.0; 32];
    let median = common::median_time(9, || {
        for f in &analysis.frames {
            spectrum.magnitude(&f.coefficients, f.gain, &mut out);
        }
    });
    common::report("LPC spectrum, 32 points, every frame", median, seconds);
}
