//! Audio in and out: decoding (WAV by hound; FLAC, Ogg Vorbis and MP3 by symphonia), mixing to
//! mono, rate conversion (one converter: a decimating FIR or rubato) and atomic WAV writing.
//!
//! Everything inside lpvox works on mono `f64` samples in [-1, 1] at one known rate: [`Audio`].

use crate::error::{Error, Result};

mod decimate;
mod decode;
mod resample;
mod stream;
mod wav;

pub use decode::{read_audio, read_audio_bytes};
pub use resample::{RateConverter, resample};
pub use stream::AudioStream;
pub use wav::{
    AtomicFile, WavFormat, WavStreamWriter, WavWriteReport, ensure_not_input, write_atomic,
    write_wav,
};

/// The lowest sample rate lpvox accepts from a file.
pub const MIN_SAMPLE_RATE_HZ: u32 = 1_000;
/// The highest sample rate lpvox accepts from a file.
pub const MAX_SAMPLE_RATE_HZ: u32 = 768_000;

/// Mono audio at a known sample rate: samples are `f64`, nominally in [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    /// The samples, mixed to mono.
    pub samples: Vec<f64>,
    /// Sample rate in Hz.
    pub sample_rate_hz: u32,
    /// How many channels the source had before mixing to mono.
    pub source_channels: u16,
}

impl Audio {
    /// Wraps mono samples at a rate.
    pub fn mono(samples: Vec<f64>, sample_rate_hz: u32) -> Self {
        Audio {
            samples,
            sample_rate_hz,
            source_channels: 1,
        }
    }

    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / f64::from(self.sample_rate_hz)
    }
}

impl Audio {
    /// Audio from interleaved samples of `channels` channels at `sample_rate_hz`, mixed to mono
    /// ([`mix_to_mono`]); `f32`, `f64` and `i16` samples are taken ([`Sample`]). A trailing
    /// partial frame is an error, as are zero channels and a rate outside
    /// [`MIN_SAMPLE_RATE_HZ`]–[`MAX_SAMPLE_RATE_HZ`].
    pub fn from_interleaved<S: Sample>(
        samples: &[S],
        channels: u16,
        sample_rate_hz: u32,
    ) -> Result<Self> {
        check_layout(samples.len(), channels, sample_rate_hz)?;
        let mut mono = Vec::with_capacity(samples.len() / usize::from(channels));
        mix_into(samples, usize::from(channels), &mut mono);
        Ok(Audio {
            samples: mono,
            sample_rate_hz,
            source_channels: channels,
        })
    }
}

/// Checks a block of interleaved samples: whole frames of at least one channel at a rate lpvox
/// accepts.
pub(crate) fn check_layout(len: usize, channels: u16, sample_rate_hz: u32) -> Result<()> {
    if channels == 0 {
        return Err(Error::invalid("channel count", 0, "expected at least 1"));
    }
    if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&sample_rate_hz) {
        return Err(Error::invalid(
            "sample rate",
            sample_rate_hz,
            format!("expected {MIN_SAMPLE_RATE_HZ}-{MAX_SAMPLE_RATE_HZ} Hz"),
        ));
    }
    if len % usize::from(channels) != 0 {
        return Err(Error::invalid(
            "interleaved block",
            format!("{len} samples"),
            format!("expected whole frames of {channels} channels"),
        ));
    }
    Ok(())
}

/// A sample type lpvox takes as input: floating point in [-1, 1], or 16-bit PCM (scaled by
/// 1/32768). Inside, every sample is an `f64`.
pub trait Sample: Copy {
    /// The sample as lpvox's `f64`.
    fn to_f64(self) -> f64;
}

impl Sample for f64 {
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
}

impl Sample for f32 {
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl Sample for i16 {
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self) / 32768.0
    }
}

/// Averages interleaved channels into one (each channel weighted equally).
pub fn mix_to_mono(interleaved: &[f64], channels: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(interleaved.len() / channels.max(1));
    mix_into(interleaved, channels, &mut out);
    out
}

/// [`mix_to_mono`] of any [`Sample`]s, appended to `out` (a trailing partial frame is dropped).
pub(crate) fn mix_into<S: Sample>(interleaved: &[S], channels: usize, out: &mut Vec<f64>) {
    if channels <= 1 {
        out.extend(interleaved.iter().map(|s| s.to_f64()));
        return;
    }
    let scale = 1.0 / channels as f64;
    out.extend(
        interleaved
            .chunks_exact(channels)
            .map(|frame| frame.iter().map(|s| s.to_f64()).sum::<f64>() * scale),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mix_to_mono_averages_each_frame() {
        let stereo = [1.0, 0.0, 0.5, -0.5, -1.0, -1.0];
        assert_eq!(mix_to_mono(&stereo, 2), vec![0.5, 0.0, -1.0]);
        assert_eq!(mix_to_mono(&stereo, 1), stereo.to_vec());
    }

    #[test]
    fn interleaved_f32_and_i16_input_is_mixed_to_mono_and_checked() {
        let stereo = [0.5f32, -0.25, 1.0, 0.0];
        let a = Audio::from_interleaved(&stereo, 2, 16_000).unwrap();
        assert_eq!(a.samples, vec![0.125, 0.5]);
        assert_eq!((a.source_channels, a.sample_rate_hz), (2, 16_000));
        let pcm = Audio::from_interleaved(&[i16::MIN, 16_384], 1, 8_000).unwrap();
        assert_eq!(pcm.samples, vec![-1.0, 0.5]);
        for (len, channels, rate, what) in [
            (3, 2, 16_000, "whole frames"),
            (2, 0, 16_000, "channel count"),
            (2, 1, 10, "sample rate"),
        ] {
            let err = Audio::from_interleaved(&vec![0.0f32; len], channels, rate).unwrap_err();
            assert!(err.to_string().contains(what), "{err}");
        }
    }
}
