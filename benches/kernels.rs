//! Each hot kernel against its naive reference: `cargo bench --bench kernels --features
//! bench-kernels`. Medians of 15 runs over 60 s of speech (20 kHz for the analysis kernels,
//! 16 kHz into the decimator), as × real time, so a regression in a kernel shows as a drop in
//! its row (and a fast kernel falling back to its reference's speed shows as the two rows
//! meeting).

#[path = "common/mod.rs"]
mod common;

use lpvox::bench_kernels as k;

fn main() {
    let seconds = 60.0;
    let signal = common::speech(20_000, seconds);
    // The analysis's frames: 667-sample windows (two hops at 60 frames/s), order 24.
    let (window, order) = (667usize, 24usize);
    let starts: Vec<usize> = (0..)
        .map(|i| i * 333)
        .take_while(|s| s + window <= signal.len())
        .collect();
    let audio_s = seconds;

    let padded: Vec<Vec<f64>> = starts
        .iter()
        .map(|&s| {
            let mut p = signal[s..s + window].to_vec();
            p.resize(k::padded_len(window, 0, order + 1), 0.0);
            p
        })
        .collect();
    let mut r = vec![0.0; order + 1];
    let fast = common::median_time(15, || {
        for p in &padded {
            k::autocorrelation_padded(p, window, 0, &mut r);
        }
    });
    let naive = common::median_time(15, || {
        for &s in &starts {
            k::naive_autocorrelation(&signal[s..s + window], &mut r);
        }
    });
    common::report("autocorrelation 667 x 25", fast, audio_s);
    common::report("  naive (definition)", naive, audio_s);

    // Every frame's R, then the normal equations: Durbin against Gaussian elimination.
    let rs: Vec<Vec<f64>> = padded
        .iter()
        .map(|p| {
            let mut r = vec![0.0; order + 1];
            k::autocorrelation_padded(p, window, 0, &mut r);
            r[0] *= 1.0 + 1e-9; // white-noise correction: the dense solve needs it positive definite
            r
        })
        .collect();
    let (mut a, mut refl) = (vec![0.0; order], vec![0.0; order]);
    let fast = common::median_time(15, || {
        for r in &rs {
            k::levinson_durbin(r, &mut a, &mut refl);
        }
    });
    let mut m = vec![0.0; order * order];
    let naive = common::median_time(15, || {
        for r in &rs {
            k::naive_normal_equations(r, &mut m, &mut a);
        }
    });
    common::report("Levinson-Durbin, order 24", fast, audio_s);
    common::report("  naive (Gaussian elimination)", naive, audio_s);

    // The residual of the whole signal, one hop at a time with its frame's predictor.
    let predictors: Vec<Vec<f64>> = rs
        .iter()
        .map(|r| {
            let (mut a, mut refl) = (vec![0.0; order], vec![0.0; order]);
            k::levinson_durbin(r, &mut a, &mut refl);
            a
        })
        .collect();
    let mut residual = vec![0.0; signal.len()];
    let fast = common::median_time(15, || {
        for (i, a) in predictors.iter().enumerate() {
            let start = i * 333;
            k::inverse_filter(&signal, a, start, start + 333, &mut residual);
        }
    });
    let naive = common::median_time(15, || {
        for (i, a) in predictors.iter().enumerate() {
            let start = i * 333;
            k::naive_inverse_filter(&signal, a, start, start + 333, &mut residual);
        }
    });
    common::report("inverse filter, order 24", fast, audio_s);
    common::report("  naive (per-sample sum)", naive, audio_s);

    // 16 kHz into the lip-sync's 8 kHz: decimation by 2 in 4096-sample blocks.
    let at16 = common::speech(16_000, seconds);
    let mut out = Vec::new();
    let fast = common::median_time(15, || k::decimate(&at16, 2, 4096, &mut out));
    let naive = common::median_time(15, || k::naive_decimate(&at16, 2, &mut out));
    let previous = common::median_time(15, || k::previous_decimate(&at16, 2));
    common::report("decimate by 2 (65 taps), streamed", fast, audio_s);
    common::report("  one dot per output (previous form)", previous, audio_s);
    common::report("  naive (full convolution, every 2nd)", naive, audio_s);
}
