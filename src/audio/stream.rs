//! Reading audio a block at a time, for recordings too long to hold in memory.
//!
//! WAV (hound's PCM and float encodings) is read straight from the file; FLAC, Ogg Vorbis, MP3
//! and the WAV encodings hound lacks are decoded by symphonia a packet at a time; so memory
//! stays bounded whatever the file's length. Only a pipe (read once) is decoded whole by
//! [`read_audio`] and then handed out in blocks. Either way the blocks, joined, are exactly the
//! samples [`read_audio`] returns, and the same checks apply (a bad sample or a truncated file
//! is an error when the stream reaches it).

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::decode::{SymphoniaStream, WavError, is_readable_kind, open_wav};
use super::pcm::{PcmFormat, SHORT_READ};
use super::{Audio, mix_to_mono, read_audio};
use super::{MAX_SAMPLE_RATE_HZ, MIN_SAMPLE_RATE_HZ};
use crate::error::{Error, Result};

/// Mono samples of a file, block by block.
pub struct AudioStream {
    path: PathBuf,
    sample_rate_hz: u32,
    channels: usize,
    source: StreamSource,
    /// Interleaved samples read so far (for error messages).
    read: usize,
    /// Mono samples handed out so far.
    delivered: usize,
    interleaved: Vec<f64>,
}

enum StreamSource {
    Wav {
        samples: WavSamples,
        declared: usize,
        /// The file's size, bytes: a bound on what a header may declare.
        file_bytes: u64,
    },
    Memory {
        audio: Audio,
        position: usize,
    },
    Compressed {
        decoder: Box<SymphoniaStream>,
        /// Decoded samples not yet handed out, from `position`.
        pending: Vec<f64>,
        position: usize,
        ended: bool,
    },
}

/// A WAV file's samples: whole blocks converted at once from the file's bytes
/// ([`PcmFormat`]), or, for layouts only hound knows, hound's sample iterators.
enum WavSamples {
    Bulk {
        file: BufReader<File>,
        format: PcmFormat,
        /// Samples of the data chunk not yet read.
        left: usize,
        /// The raw bytes of the current block.
        bytes: Vec<u8>,
    },
    Float(hound::WavIntoSamples<BufReader<File>, f32>),
    Int(hound::WavIntoSamples<BufReader<File>, i32>, f64),
}

/// Reads into `buf` until it is full or the file ends; how many bytes arrived.
fn read_full(file: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match file.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

impl std::fmt::Debug for AudioStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AudioStream")
            .field("path", &self.path)
            .field("sample_rate_hz", &self.sample_rate_hz)
            .field("channels", &self.channels)
            .field("delivered", &self.delivered)
            .finish()
    }
}

impl AudioStream {
    /// Opens `path`: the header is read and checked now, the samples as they are asked for.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if meta.is_dir() {
            return Err(Error::IsDirectory { path: path.into() });
        }
        if meta.len() == 0 && meta.is_file() {
            return Err(Error::Empty { path: path.into() });
        }
        if !meta.is_file() || !is_readable_kind(&meta) {
            // A pipe can be read only once, a device not at all: the whole-file reader takes
            // them (and refuses devices), and the samples are served from memory.
            return Self::from_audio(path, read_audio(path)?);
        }
        // The start of the file: the RIFF magic, and the fmt chunk that names an encoding.
        let mut head = Vec::new();
        File::open(path)
            .and_then(|f| f.take(1 << 16).read_to_end(&mut head))
            .map_err(|e| Error::io(path, e))?;
        let is_riff_wave = head.len() >= 12 && &head[0..4] == b"RIFF" && &head[8..12] == b"WAVE";
        if is_riff_wave {
            let file = File::open(path).map_err(|e| Error::io(path, e))?;
            match open_wav(BufReader::with_capacity(1 << 16, file), Some(&head), path) {
                Ok(reader) => {
                    let spec = reader.spec();
                    let declared = reader.len() as usize;
                    let samples = match (PcmFormat::of(spec, &head), spec.sample_format) {
                        (Some(format), _) => WavSamples::Bulk {
                            // hound has read the header: the reader is at the data chunk.
                            file: reader.into_inner(),
                            format,
                            left: declared,
                            bytes: Vec::new(),
                        },
                        (None, hound::SampleFormat::Float) => {
                            WavSamples::Float(reader.into_samples())
                        }
                        (None, hound::SampleFormat::Int) => WavSamples::Int(
                            reader.into_samples(),
                            1.0 / 2f64.powi(i32::from(spec.bits_per_sample) - 1),
                        ),
                    };
                    return Ok(AudioStream {
                        path: path.into(),
                        sample_rate_hz: spec.sample_rate,
                        channels: usize::from(spec.channels),
                        source: StreamSource::Wav {
                            samples,
                            declared,
                            file_bytes: meta.len(),
                        },
                        read: 0,
                        delivered: 0,
                        interleaved: Vec::new(),
                    });
                }
                Err(WavError::Fatal(e)) => return Err(e),
                // Encodings hound lacks: symphonia may read them, else hound's reason stands.
                Err(WavError::Unsupported(reason)) => {
                    return Self::compressed(path, meta.len()).map_err(|_| Error::Decode {
                        path: path.into(),
                        reason,
                    });
                }
            }
        }
        Self::compressed(path, meta.len())
    }

    /// FLAC, Ogg Vorbis, MP3 and the WAV encodings hound lacks, decoded a packet at a time.
    fn compressed(path: &Path, len: u64) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let len = usize::try_from(len).unwrap_or(usize::MAX);
        let decoder = SymphoniaStream::open(Box::new(file), len, path)?;
        if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&decoder.rate) {
            return Err(Error::SampleRate {
                path: path.into(),
                sample_rate_hz: decoder.rate,
            });
        }
        Ok(AudioStream {
            path: path.into(),
            sample_rate_hz: decoder.rate,
            channels: decoder.channels,
            source: StreamSource::Compressed {
                decoder: Box::new(decoder),
                pending: Vec::new(),
                position: 0,
                ended: false,
            },
            read: 0,
            delivered: 0,
            interleaved: Vec::new(),
        })
    }

    fn from_audio(path: &Path, audio: Audio) -> Result<Self> {
        Ok(AudioStream {
            path: path.into(),
            sample_rate_hz: audio.sample_rate_hz,
            channels: usize::from(audio.source_channels),
            source: StreamSource::Memory { audio, position: 0 },
            read: 0,
            delivered: 0,
            interleaved: Vec::new(),
        })
    }

    /// How many samples per channel the file declares, for sizing buffers ahead: a WAV's
    /// header (at most one per byte of the file) or a compressed container's count (at most
    /// what its size can decode to); `None` when the file does not say. It is not checked:
    /// the samples read may be fewer, or more.
    pub(crate) fn declared_frames(&self) -> Option<usize> {
        match &self.source {
            StreamSource::Wav {
                declared,
                file_bytes,
                ..
            } => {
                let bound = usize::try_from(*file_bytes).unwrap_or(usize::MAX);
                Some((*declared).min(bound) / self.channels.max(1))
            }
            StreamSource::Compressed { decoder, .. } => decoder.declared_frames,
            StreamSource::Memory { .. } => None,
        }
    }

    /// Starts again from the first sample (a second pass over the file).
    pub fn restart(&mut self) -> Result<()> {
        match &mut self.source {
            StreamSource::Memory { position, .. } => *position = 0,
            StreamSource::Wav { .. } | StreamSource::Compressed { .. } => {
                *self = Self::open(&self.path)?
            }
        }
        self.read = 0;
        self.delivered = 0;
        Ok(())
    }

    /// The file's sample rate in Hz.
    pub fn sample_rate_hz(&self) -> u32 {
        self.sample_rate_hz
    }

    /// How many channels the file has (they are mixed to mono).
    pub fn source_channels(&self) -> u16 {
        u16::try_from(self.channels).unwrap_or(u16::MAX)
    }

    /// Mono samples handed out so far.
    pub fn samples_read(&self) -> usize {
        self.delivered
    }

    /// Appends up to `max_samples` mono samples to `out`; returns how many, 0 at the end. A file
    /// with no samples at all is [`Error::Empty`] at its first read.
    pub fn read(&mut self, max_samples: usize, out: &mut Vec<f64>) -> Result<usize> {
        let max_samples = max_samples.max(1);
        let n = match &mut self.source {
            StreamSource::Memory { audio, position } => {
                let end = (*position + max_samples).min(audio.samples.len());
                out.extend_from_slice(&audio.samples[*position..end]);
                let n = end - *position;
                *position = end;
                n
            }
            StreamSource::Compressed {
                decoder,
                pending,
                position,
                ended,
            } => {
                while pending.len() - *position < max_samples && !*ended {
                    if *position > 0 {
                        pending.drain(..*position);
                        *position = 0;
                    }
                    if !decoder.decode_next(pending)? {
                        *ended = true;
                        decoder.finish()?;
                    }
                }
                self.channels = decoder.channels;
                let end = (*position + max_samples).min(pending.len());
                out.extend_from_slice(&pending[*position..end]);
                let n = end - *position;
                *position = end;
                n
            }
            StreamSource::Wav {
                samples, declared, ..
            } => {
                let channels = self.channels;
                let want = max_samples * channels;
                self.interleaved.clear();
                let path = &self.path;
                let read = self.read;
                let truncated = |got: usize, e: hound::Error| Error::Decode {
                    path: path.clone(),
                    reason: format!(
                        "truncated WAV data: {got} of {declared} samples readable ({e})"
                    ),
                };
                match samples {
                    WavSamples::Bulk {
                        file,
                        format,
                        left,
                        bytes,
                    } => {
                        let take = want.min(*left);
                        let width = format.bytes_per_sample();
                        bytes.resize(take * width, 0);
                        let got = read_full(file, bytes).map_err(|e| Error::io(path, e))?;
                        format.convert(&bytes[..got], &mut self.interleaved);
                        *left -= take;
                        if got < bytes.len() {
                            // As hound's iterator: the samples before the short one are
                            // counted, and the block is the error.
                            return Err(Error::Decode {
                                path: path.clone(),
                                reason: format!(
                                    "truncated WAV data: {} of {declared} samples readable \
                                     ({SHORT_READ})",
                                    read + got / width
                                ),
                            });
                        }
                    }
                    WavSamples::Float(it) => {
                        for s in it.take(want) {
                            let v = s.map_err(|e| truncated(read + self.interleaved.len(), e))?;
                            self.interleaved.push(f64::from(v));
                        }
                    }
                    WavSamples::Int(it, scale) => {
                        for s in it.take(want) {
                            let v = s.map_err(|e| truncated(read + self.interleaved.len(), e))?;
                            self.interleaved.push(f64::from(v) * *scale);
                        }
                    }
                }
                if let Some((i, &value)) = self
                    .interleaved
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !v.is_finite())
                {
                    return Err(Error::NonFinite {
                        path: self.path.clone(),
                        index: self.read + i,
                        value,
                    });
                }
                self.read += self.interleaved.len();
                if self.interleaved.len() % channels != 0 {
                    return Err(Error::Decode {
                        path: self.path.clone(),
                        reason: format!(
                            "truncated WAV data: {} samples is not a whole number of \
                             {channels}-channel frames",
                            self.read
                        ),
                    });
                }
                if channels <= 1 {
                    out.extend_from_slice(&self.interleaved);
                } else {
                    out.extend(mix_to_mono(&self.interleaved, channels));
                }
                self.interleaved.len() / channels
            }
        };
        if n == 0 && self.delivered == 0 {
            return Err(Error::Empty {
                path: self.path.clone(),
            });
        }
        self.delivered += n;
        Ok(n)
    }

    /// Reads the rest of the stream into one [`Audio`].
    pub fn read_to_end(mut self) -> Result<Audio> {
        let mut samples = Vec::new();
        while self.read(1 << 16, &mut samples)? > 0 {}
        Ok(Audio {
            samples,
            sample_rate_hz: self.sample_rate_hz,
            source_channels: self.source_channels(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("samples")
    }

    #[test]
    fn every_bundled_sample_streams_to_exactly_what_read_audio_gives() {
        for name in [
            "slt-fox-16k-s16.wav",
            "slt-fox-16k-u8.wav",
            "slt-fox-16k-f32.wav",
            "slt-fox-44k1-s24-stereo.wav",
            "slt-fox-16k.flac",
            "slt-fox-16k.mp3",
            "slt-fox-16k.ogg",
        ] {
            let path = samples_dir().join(name);
            let whole = read_audio(&path).unwrap();
            for block in [1usize, 7, 1000, 1 << 20] {
                let mut stream = AudioStream::open(&path).unwrap();
                assert_eq!(stream.sample_rate_hz(), whole.sample_rate_hz, "{name}");
                assert_eq!(stream.source_channels(), whole.source_channels, "{name}");
                let mut got = Vec::new();
                while stream.read(block, &mut got).unwrap() > 0 {}
                assert_eq!(got, whole.samples, "{name}, blocks of {block}");
            }
        }
    }

    /// A WAV of random words in one of the layouts hound reads, and hound's own values for it
    /// (its per-sample iterator, scaled as lpvox always has), mixed to mono.
    fn random_wav(kind: usize, channels: u16, words: &[u32]) -> (Vec<u8>, Vec<f64>) {
        let (bits, format) = [
            (8u16, hound::SampleFormat::Int),
            (16, hound::SampleFormat::Int),
            (24, hound::SampleFormat::Int),
            (32, hound::SampleFormat::Int),
            (32, hound::SampleFormat::Float),
        ][kind];
        let spec = hound::WavSpec {
            channels,
            sample_rate: 16_000,
            bits_per_sample: bits,
            sample_format: format,
        };
        let frames = words.len() / usize::from(channels) * usize::from(channels);
        let mut cursor = std::io::Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
            for &word in &words[..frames] {
                match format {
                    // Finite floats in ±2 (the exponent's top bits cleared).
                    hound::SampleFormat::Float => {
                        w.write_sample(f32::from_bits(word & 0xbfff_ffff)).unwrap()
                    }
                    hound::SampleFormat::Int => {
                        w.write_sample((word as i32) >> (32 - bits)).unwrap()
                    }
                }
            }
            w.finalize().unwrap();
        }
        let bytes = cursor.into_inner();
        let reader = hound::WavReader::new(std::io::Cursor::new(&bytes)).unwrap();
        let interleaved: Vec<f64> = match format {
            hound::SampleFormat::Float => reader
                .into_samples::<f32>()
                .map(|s| f64::from(s.unwrap()))
                .collect(),
            hound::SampleFormat::Int => {
                let scale = 1.0 / 2f64.powi(i32::from(bits) - 1);
                reader
                    .into_samples::<i32>()
                    .map(|s| f64::from(s.unwrap()) * scale)
                    .collect()
            }
        };
        let mono = mix_to_mono(&interleaved, usize::from(channels));
        (bytes, mono)
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(48))]

        /// The bulk WAV reader, in random block sizes, gives hound's per-sample values bit for
        /// bit in every layout and channel count, as does the whole-file reader; a file cut
        /// anywhere in its data is an error naming as many readable samples as hound could read.
        #[test]
        fn bulk_wav_blocks_are_hounds_samples_bit_for_bit(
            kind in 0usize..5,
            channels in 1u16..4,
            words in proptest::collection::vec(proptest::prelude::any::<u32>(), 3..2000),
            blocks in proptest::collection::vec(1usize..700, 1..6),
            cut in 0.0f64..1.0,
        ) {
            let (bytes, want) = random_wav(kind, channels, &words);
            proptest::prop_assume!(!want.is_empty());
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("x.wav");
            std::fs::write(&path, &bytes).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let mut stream = AudioStream::open(&path).unwrap();
            let mut got = Vec::new();
            let mut i = 0;
            while stream.read(blocks[i % blocks.len()], &mut got).unwrap() > 0 {
                i += 1;
            }
            proptest::prop_assert_eq!(bits(&got), bits(&want));
            proptest::prop_assert_eq!(bits(&read_audio(&path).unwrap().samples), bits(&want));

            // Cut inside the data chunk (44-byte or extensible header before it).
            let header = bytes.len() - want.len() * usize::from(channels)
                * [1usize, 2, 3, 4, 4][kind];
            let keep = header + ((bytes.len() - header - 1) as f64 * cut) as usize;
            std::fs::write(&path, &bytes[..keep]).unwrap();
            let width = [1usize, 2, 3, 4, 4][kind];
            let readable = (keep - header) / width;
            let declared = want.len() * usize::from(channels);
            let message = format!("{readable} of {declared} samples readable");
            let mut stream = AudioStream::open(&path).unwrap();
            let mut out = Vec::new();
            let mut i = 0;
            let err = loop {
                match stream.read(blocks[i % blocks.len()], &mut out) {
                    Ok(0) => panic!("a truncated file streamed to the end"),
                    Ok(_) => i += 1,
                    Err(e) => break e.to_string(),
                }
            };
            proptest::prop_assert!(err.contains(&message), "{} / {}", err, message);
            let whole = read_audio(&path).unwrap_err().to_string();
            proptest::prop_assert!(whole.contains(&message), "{} / {}", whole, message);
        }
    }

    #[test]
    fn a_truncated_or_empty_wav_is_an_error_when_reached() {
        let dir = tempfile::tempdir().unwrap();
        let good = std::fs::read(samples_dir().join("slt-fox-16k-s16.wav")).unwrap();
        let cut = dir.path().join("cut.wav");
        std::fs::write(&cut, &good[..good.len() - 1001]).unwrap();
        let mut stream = AudioStream::open(&cut).unwrap();
        let mut out = Vec::new();
        let err = loop {
            match stream.read(4096, &mut out) {
                Ok(0) => panic!("a truncated file streamed to the end"),
                Ok(_) => {}
                Err(e) => break e,
            }
        };
        assert!(err.to_string().contains("truncated"), "{err}");
        let empty = dir.path().join("empty.wav");
        std::fs::write(&empty, b"").unwrap();
        assert!(matches!(
            AudioStream::open(&empty),
            Err(Error::Empty { .. })
        ));
        assert!(matches!(
            AudioStream::open(dir.path()),
            Err(Error::IsDirectory { .. })
        ));
    }
}
