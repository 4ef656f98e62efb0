#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod analysis;
pub mod audio;
pub mod error;
pub mod lipsync;
pub mod synth;

pub use analysis::{Analysis, AnalysisConfig, Analyzer, Frame, WindowKind};
pub use audio::{Audio, read_audio};
pub use error::{Error, Result};
pub use synth::{SynthConfig, Synthesizer};
