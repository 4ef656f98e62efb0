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
