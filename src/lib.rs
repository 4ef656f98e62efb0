//! # lpvox: linear-prediction speech analysis, lip-sync and resynthesis
//!
//! After J. Lewis, *Automated Lip-Sync: Background and Techniques*: speech is an excitation
//! through an all-pole vocal-tract filter, `s[t] = α x[t] + Σ a_k s[t−k]`. One analysis core
//! ([`analysis`]: the autocorrelation method and the Durbin recursion, voicing and F0) makes the
//! frames; two paths read them: the lip-sync ([`lipsync`]: a phonetic script, mouth cues, face
//! tracks) and the synthesizer ([`synth`]: resynthesis from the residual or from pulses and
//! noise, time-stretch, pitch and formant shift, reverb). Data flows one way, audio → frames →
//! (script, cues, tracks) or → audio, and every whole-buffer form is the streaming form run over
//! one block.
//!
//! This page is the embedder's guide; the `lpvox` command and its workflows are described in the
//! README, and `examples/` holds small programs to copy.
//!
//! ## Analyse a buffer
//!
//! [`Analyzer::analyze`] takes mono samples at the analysis rate (`f32`, `f64` or `i16`);
//! [`Analyzer::analyze_audio`] converts an [`Audio`] to that rate first. Each [`Frame`] holds the
//! predictor coefficients a_k, the gain α, the normalised prediction error, voicing and F0.
//!
//! ```
//! use lpvox::{AnalysisConfig, Analyzer};
//!
//! // Half a second of a 120 Hz pulse train through one resonance at 700 Hz, at 16 kHz.
//! let rate = 16_000.0;
//! let (r, w) = (0.97f64, std::f64::consts::TAU * 700.0 / rate);
//! let (mut y1, mut y2) = (0.0, 0.0);
//! let samples: Vec<f32> = (0..8000)
//!     .map(|n| {
//!         let pulse = if n % (rate as usize / 120) == 0 { 1.0 } else { 0.0 };
//!         let y = pulse + 2.0 * r * w.cos() * y1 - r * r * y2;
//!         (y2, y1) = (y1, y);
//!         (0.05 * y) as f32
//!     })
//!     .collect();
//!
//! let mut analyzer = Analyzer::new(AnalysisConfig::for_rate(16_000))?;
//! let analysis = analyzer.analyze(&samples);
//! assert_eq!(analysis.frames.len(), 30); // 60 frames/s by default
//! let middle = &analysis.frames[15];
//! assert!(middle.voiced);
//! let f0 = middle.f0_hz.expect("a voiced frame has an F0");
//! assert!((f0 - 120.0).abs() < 3.0, "{f0} Hz");
//! assert!(middle.error < 0.3); // Lewis's voicing threshold on the normalised error
//! # Ok::<(), lpvox::Error>(())
//! ```
//!
//! ## Lip-sync a buffer
//!
//! [`lipsync::lipsync_audio`] runs the built-in model ([`lipsync::ReferenceSet::builtin`]) over an
//! [`Audio`] and returns the phonetic script, the mouth cues (Rhubarb's Preston Blair shapes
//! A–H and X) and the face tracks. [`lipsync::lipsync_file`] does the same for a file of any
//! length in bounded memory, and [`lipsync::export`] writes the cues in Rhubarb's formats and
//! for animation tools.
//!
//! ```
//! use lpvox::lipsync::{LipSyncConfig, ReferenceSet, lipsync_audio};
//!
//! let audio = lpvox::read_audio(concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav"))?;
//! let result = lipsync_audio(&audio, ReferenceSet::builtin(), &LipSyncConfig::default())?;
//! // The cues cover the file without gaps, and the mouth moves.
//! assert_eq!(result.mouth_cues.first().unwrap().start_s, 0.0);
//! assert!((result.mouth_cues.last().unwrap().end_s - audio.duration_s()).abs() < 1e-9);
//! assert!(result.mouth_cues.windows(2).all(|w| w[0].end_s == w[1].start_s));
//! assert!(result.mouth_cues.len() > 10);
//! for cue in result.mouth_cues.iter().take(3) {
//!     println!("{:.2}\t{}", cue.start_s, cue.value.letter());
//! }
//! # Ok::<(), lpvox::Error>(())
//! ```
//!
//! ## A robot voice from a stream
//!
//! A stream is analysed in two passes: the [`analysis::LoudnessMeter`] finds the loud level that
//! the silence gate is set from, then the [`analysis::AnalysisStream`] hands each finished frame
//! on, with its hop of the signal and of the residual, as an [`analysis::FrameHop`]. A
//! [`synth::SynthStream`] turns those into output samples as they come. The built-in presets
//! ([`synth::Preset::named`]) are patches over [`SynthConfig`]'s defaults. Nothing grows with
//! the length of the input; [`synth::synthesize_file`] strings the same parts together for files.
//!
//! ```
//! use lpvox::synth::Preset;
//! use lpvox::{AnalysisConfig, Analyzer, SynthConfig, Synthesizer};
//!
//! let audio = lpvox::read_audio(concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav"))?;
//! let analysis = AnalysisConfig::for_rate(audio.sample_rate_hz);
//! let mut analyzer = Analyzer::new(analysis)?;
//!
//! // Pass 1: the loud level.
//! let mut meter = analyzer.loudness_meter();
//! for block in audio.samples.chunks(4096) {
//!     meter.push(block);
//! }
//! let loud_level = meter.finish();
//!
//! // Pass 2: frames in, robot voice out, a block at a time.
//! let mut config = SynthConfig::default();
//! Preset::named("robot")?.settings.apply(&mut config);
//! let mut voice = Synthesizer::new(config)?.stream(&analysis, None, loud_level)?;
//! let mut out = Vec::new();
//! let mut stream = analyzer.stream(loud_level);
//! for block in audio.samples.chunks(4096) {
//!     stream.push(block, &mut |hop| voice.push(hop, &mut out));
//! }
//! stream.finish(&mut |hop| voice.push(hop, &mut out));
//! voice.finish(&mut out);
//!
//! assert!(out.len() >= audio.samples.len()); // the input's length, plus any reverb tail
//! assert!(out.iter().all(|s| s.is_finite()));
//! # Ok::<(), lpvox::Error>(())
//! ```
//!
//! ## Where things are
//!
//! - [`audio`]: decoding (WAV, FLAC, Ogg Vorbis, MP3), the one rate converter
//!   ([`audio::RateConverter`]), block readers and atomic writers.
//! - [`analysis`]: [`AnalysisConfig`], [`Analyzer`], the streaming passes and
//!   [`analysis::analyze_file`].
//! - [`lipsync`]: the lip-sync configs, the reference sets (models), cues, tracks and exports.
//! - [`synth`]: [`SynthConfig`], [`Synthesizer`], presets, [`synth::synthesize_file`].
//! - [`Error`]: the one error type; every bad input is an error value, never a panic.
#![warn(missing_docs)]

pub mod analysis;
pub mod audio;
#[cfg(feature = "capi")]
pub mod capi;
pub mod error;
pub mod lipsync;
mod names;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "plot")]
pub mod preview;
pub mod synth;
mod tail;

// The hot kernels beside their naive references, for `benches/kernels.rs` only.
#[cfg(any(test, feature = "bench-kernels"))]
#[doc(hidden)]
#[allow(missing_docs)]
pub mod bench_kernels;

pub use analysis::{Analysis, AnalysisConfig, Analyzer, Frame, WindowKind};
pub use audio::{Audio, read_audio};
pub use error::{Error, Result};
pub use synth::{SynthConfig, Synthesizer};

#[cfg(test)]
pub(crate) mod test_support {
    use proptest::test_runner::{Config, RngSeed};

    /// Settings for the crate's property tests: `cases` cases drawn from a fixed seed, so a
    /// failure reproduces on every run and in CI. `PROPTEST_RNG_SEED=<n>` and `PROPTEST_CASES=<n>`
    /// explore further (`PROPTEST_RNG_SEED=$RANDOM PROPTEST_CASES=5000 cargo test --release`).
    pub fn proptest_config(cases: u32) -> Config {
        let mut config = Config::default();
        if std::env::var_os("PROPTEST_CASES").is_none() {
            config.cases = cases;
        }
        if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
            config.rng_seed = RngSeed::Fixed(0x006c_7076_6f78);
        }
        config
    }
}
