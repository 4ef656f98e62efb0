//! The one error type of the library.
//!
//! Every variant carries the offending value (a path, a number, a name) so the command-line
//! program can print a one-line message that says what was wrong and where.

use std::path::PathBuf;

/// Result alias used throughout lpvox.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in lpvox.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed at the operating-system level.
    #[error("{path}: {source}")]
    Io {
        /// The file that could not be read or written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// The input path names a directory, not a file.
    #[error("{path}: is a directory, not an audio file")]
    IsDirectory {
        /// The directory.
        path: PathBuf,
    },

    /// The file is not audio in a format lpvox reads, or its data is damaged.
    #[error("{path}: {reason}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// What the decoder objected to.
        reason: String,
    },

    /// The file decoded but held no samples.
    #[error("{path}: contains no audio samples")]
    Empty {
        /// The file.
        path: PathBuf,
    },

    /// The file declares zero channels.
    #[error("{path}: declares zero audio channels")]
    NoChannels {
        /// The file.
        path: PathBuf,
    },

    /// The declared sample rate is outside what lpvox accepts.
    #[error("{path}: sample rate {sample_rate_hz} Hz is out of range ({min}-{max} Hz)", min = crate::audio::MIN_SAMPLE_RATE_HZ, max = crate::audio::MAX_SAMPLE_RATE_HZ)]
    SampleRate {
        /// The file.
        path: PathBuf,
        /// The rate it declared.
        sample_rate_hz: u32,
    },

    /// A floating-point file holds NaN or infinite samples.
    #[error("{path}: sample {index} is not a finite number ({value})")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Index of the first bad sample (interleaved).
        index: usize,
        /// The value found.
        value: f64,
    },

    /// A configuration value is out of its valid range.
    #[error("invalid {name} {value}: {expected}")]
    InvalidParameter {
        /// The parameter's name as the user knows it (e.g. `order`, `rate`).
        name: &'static str,
        /// The value given, as text.
        value: String,
        /// What would have been accepted.
        expected: String,
    },

    /// An output path would overwrite an input file.
    #[error("{path}: refusing to overwrite the input file")]
    WouldOverwriteInput {
        /// The output path that equals an input.
        path: PathBuf,
    },

    /// Resampling failed inside rubato.
    #[error("resampling {from_hz} Hz to {to_hz} Hz failed: {reason}")]
    Resample {
        /// Input rate.
        from_hz: u32,
        /// Output rate.
        to_hz: u32,
        /// Rubato's message.
        reason: String,
    },

    /// Something that should not happen did: a bug in lpvox, reported instead of a panic.
    #[error("internal error: {0}")]
    Internal(String),

    /// A data file (reference set, preset, alignment) could not be parsed.
    #[error("{path}: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What was wrong, with line or field where known.
        reason: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(
        name: &'static str,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            name,
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
