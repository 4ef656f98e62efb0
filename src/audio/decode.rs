//! Decoding audio files to mono `f64`.
//!
//! WAV goes through hound (8/16/24/32-bit integer PCM, 32-bit float, any channel count); if hound
//! does not support a WAV's encoding (A-law, µ-law, ADPCM) symphonia gets a try. FLAC, Ogg Vorbis
//! and MP3 are decoded by symphonia. Whatever the path, the result is validated: a channel count
//! above zero, a sample rate in range, at least one sample, and only finite values.

use std::io::Cursor;
use std::path::Path;

use symphonia::core::codecs::audio::AudioDecoderOptions;
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::probe::Hint;
use symphonia::core::formats::{FormatOptions, TrackType};
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;

use super::pcm::{PcmFormat, SHORT_READ, wav_fmt_chunk};
use super::{Audio, MAX_SAMPLE_RATE_HZ, MIN_SAMPLE_RATE_HZ, mix_to_mono};
use crate::error::{Error, Result};

/// Reads an audio file and mixes it to mono.
///
/// Errors name the file and the problem: missing file, directory, not audio, truncated or
/// empty data, zero channels, a sample rate outside 1 kHz–768 kHz, NaN or infinite samples.
pub fn read_audio(path: impl AsRef<Path>) -> Result<Audio> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::IsDirectory { path: path.into() });
    }
    if !is_readable_kind(&meta) {
        // A device such as /dev/zero would be read until memory runs out.
        return Err(Error::Decode {
            path: path.into(),
            reason: "not a regular file (a device or socket)".into(),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    read_audio_bytes(&bytes, path)
}

/// Whether a path's kind can be read as a file: a regular file, or a pipe (a shell's
/// `<(command)`), which ends when its writer closes it.
pub(super) fn is_readable_kind(meta: &std::fs::Metadata) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        meta.is_file() || meta.file_type().is_fifo()
    }
    #[cfg(not(unix))]
    {
        meta.is_file()
    }
}

/// Decodes audio held in memory; `path` is used for error messages and as a format hint.
pub fn read_audio_bytes(bytes: &[u8], path: &Path) -> Result<Audio> {
    if bytes.is_empty() {
        return Err(Error::Empty { path: path.into() });
    }
    let is_riff_wave = bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WAVE";
    if is_riff_wave {
        match decode_wav(bytes, path) {
            Ok((interleaved, channels, rate)) => validate(interleaved, channels, rate, path),
            // hound reads 8-32-bit PCM and 32-bit float; symphonia gets a try at the rest
            // (64-bit float, A-law, µ-law, ADPCM), and if it fails too, hound's reason stands.
            Err(WavError::Unsupported(reason)) => {
                let decoded = decode_symphonia(bytes, path).map_err(|_| Error::Decode {
                    path: path.into(),
                    reason,
                })?;
                validate_mono(decoded, path)
            }
            Err(WavError::Fatal(e)) => Err(e),
        }
    } else {
        validate_mono(decode_symphonia(bytes, path)?, path)
    }
}

/// [`validate`] for audio already mixed to mono from `channels` channels.
fn validate_mono((mono, channels, rate): (Vec<f64>, usize, u32), path: &Path) -> Result<Audio> {
    if channels == 0 {
        return Err(Error::NoChannels { path: path.into() });
    }
    let audio = validate(mono, 1, rate, path)?;
    Ok(Audio {
        source_channels: u16::try_from(channels).unwrap_or(u16::MAX),
        ..audio
    })
}

fn validate(interleaved: Vec<f64>, channels: usize, rate: u32, path: &Path) -> Result<Audio> {
    if channels == 0 {
        return Err(Error::NoChannels { path: path.into() });
    }
    if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&rate) {
        return Err(Error::SampleRate {
            path: path.into(),
            sample_rate_hz: rate,
        });
    }
    if let Some((index, &value)) = interleaved.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite {
            path: path.into(),
            index,
            value,
        });
    }
    let samples = mix_to_mono(&interleaved, channels);
    if samples.is_empty() {
        return Err(Error::Empty { path: path.into() });
    }
    Ok(Audio {
        samples,
        sample_rate_hz: rate,
        source_channels: u16::try_from(channels).unwrap_or(u16::MAX),
    })
}

/// Why hound did not decode a WAV file.
pub(super) enum WavError {
    /// An encoding or layout hound does not read: another decoder may; the message is the
    /// error to give if none does.
    Unsupported(String),
    /// Damaged or absurd: no other decoder should try.
    Fatal(Error),
}

/// The format tag of a RIFF/WAVE file's `fmt ` chunk (the sub-format's for
/// WAVE_FORMAT_EXTENSIBLE), if the chunk can be found.
fn wav_format_tag(bytes: &[u8]) -> Option<u16> {
    let body = wav_fmt_chunk(bytes)?;
    let tag = u16::from_le_bytes(body.get(0..2)?.try_into().ok()?);
    if tag == 0xFFFE {
        // The sub-format GUID's first two bytes are the format tag.
        return body.get(24..26).map(|b| u16::from_le_bytes([b[0], b[1]]));
    }
    Some(tag)
}

/// A WAV format tag as a user would know it.
fn format_tag_name(tag: u16) -> String {
    let name = match tag {
        0x0001 => "PCM",
        0x0002 => "Microsoft ADPCM",
        0x0003 => "IEEE float",
        0x0006 => "A-law",
        0x0007 => "µ-law",
        0x0011 => "IMA ADPCM",
        0x0031 => "GSM 6.10",
        0x0050 | 0x0055 => "MPEG audio",
        _ => return format!("format tag 0x{tag:04X}"),
    };
    format!("{name}, format tag 0x{tag:04X}")
}

/// Reads a WAV header with hound and checks the channel count, the sample rate and that
/// hound reads the encoding; `bytes` (the file's start, if at hand) names an unsupported one.
pub(super) fn open_wav<R: std::io::Read>(
    source: R,
    bytes: Option<&[u8]>,
    path: &Path,
) -> std::result::Result<hound::WavReader<R>, WavError> {
    let fatal = |reason: String| {
        WavError::Fatal(Error::Decode {
            path: path.into(),
            reason,
        })
    };
    let reader = match hound::WavReader::new(source) {
        Ok(r) => r,
        Err(hound::Error::Unsupported) => {
            let encoding = bytes
                .and_then(wav_format_tag)
                .map_or_else(|| "unknown".into(), format_tag_name);
            return Err(WavError::Unsupported(format!(
                "unsupported WAV encoding ({encoding})"
            )));
        }
        Err(hound::Error::FormatError(msg)) if msg.contains("channels") => {
            return Err(WavError::Fatal(Error::NoChannels { path: path.into() }));
        }
        // hound also refuses layouts it does not read as malformed (64-bit float, ADPCM's
        // fmt chunk): another decoder may know them.
        Err(hound::Error::FormatError(msg)) => {
            return Err(WavError::Unsupported(format!(
                "not a valid WAV file ({msg})"
            )));
        }
        Err(hound::Error::IoError(e)) => return Err(fatal(format!("truncated WAV header ({e})"))),
        Err(e) => return Err(fatal(format!("not a valid WAV file ({e})"))),
    };
    let spec = reader.spec();
    if spec.channels == 0 {
        return Err(WavError::Fatal(Error::NoChannels { path: path.into() }));
    }
    if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&spec.sample_rate) {
        return Err(WavError::Fatal(Error::SampleRate {
            path: path.into(),
            sample_rate_hz: spec.sample_rate,
        }));
    }
    match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, 32) | (hound::SampleFormat::Int, 1..=32) => Ok(reader),
        (format, bits) => Err(WavError::Unsupported(format!(
            "unsupported WAV encoding ({bits}-bit {format:?})"
        ))),
    }
}

fn decode_wav(bytes: &[u8], path: &Path) -> std::result::Result<(Vec<f64>, usize, u32), WavError> {
    let fatal = |reason: String| {
        WavError::Fatal(Error::Decode {
            path: path.into(),
            reason,
        })
    };
    let reader = open_wav(Cursor::new(bytes), Some(bytes), path)?;
    let spec = reader.spec();
    let channels = usize::from(spec.channels);
    let declared = reader.len() as usize;
    let truncated = |got: usize, e: hound::Error| {
        fatal(format!(
            "truncated WAV data: {got} of {declared} samples readable ({e})"
        ))
    };
    // The header's sample count is only a claim: a damaged one can ask for gigabytes. Every
    // sample takes at least one byte of the file, so the file's size bounds what can be read.
    let mut out = Vec::with_capacity(declared.min(bytes.len()));
    if let Some(pcm) = PcmFormat::of(spec, bytes) {
        // The data chunk converted in one go: the same values as hound's iterator.
        let data = &bytes[reader.into_inner().position() as usize..];
        let available = data.len() / pcm.bytes_per_sample();
        pcm.convert(
            &data[..declared.min(available) * pcm.bytes_per_sample()],
            &mut out,
        );
        if available < declared {
            return Err(fatal(format!(
                "truncated WAV data: {available} of {declared} samples readable ({SHORT_READ})"
            )));
        }
    } else {
        hound_samples(reader, &mut out, truncated)?;
    }
    if out.len() % channels != 0 {
        return Err(fatal(format!(
            "truncated WAV data: {} samples is not a whole number of {channels}-channel frames",
            out.len()
        )));
    }
    Ok((out, channels, spec.sample_rate))
}

/// The samples of a layout only hound's own reader knows (or refuses: then the first sample is
/// the error), one at a time.
fn hound_samples<R: std::io::Read>(
    reader: hound::WavReader<R>,
    out: &mut Vec<f64>,
    truncated: impl Fn(usize, hound::Error) -> WavError,
) -> std::result::Result<(), WavError> {
    let spec = reader.spec();
    match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, 32) => {
            for s in reader.into_samples::<f32>() {
                out.push(f64::from(s.map_err(|e| truncated(out.len(), e))?));
            }
        }
        (hound::SampleFormat::Int, bits @ 1..=32) => {
            let scale = 1.0 / 2f64.powi(i32::from(bits) - 1);
            for s in reader.into_samples::<i32>() {
                out.push(f64::from(s.map_err(|e| truncated(out.len(), e))?) * scale);
            }
        }
        (format, bits) => {
            return Err(WavError::Unsupported(format!(
                "unsupported WAV encoding ({bits}-bit {format:?})"
            )));
        }
    }
    Ok(())
}

/// Decoded audio frames (samples per channel) always accepted from a compressed file: 2^24,
/// 17 minutes at 16 kHz, 6 at 48 kHz.
pub const MIN_DECODED_FRAMES: usize = 1 << 24;

/// Beyond [`MIN_DECODED_FRAMES`], frames accepted per byte of a compressed file. Speech in
/// FLAC takes about a byte per sample, in MP3 or Vorbis at low bit rates a tenth of one; only a
/// file that is nearly all digital silence, or damaged, packs more than 256 frames into a byte.
pub const DECODED_FRAMES_PER_BYTE: usize = 256;

/// How many frames a compressed file of `len` bytes may decode to.
fn decoded_frame_budget(len: usize) -> usize {
    MIN_DECODED_FRAMES.max(len.saturating_mul(DECODED_FRAMES_PER_BYTE))
}

/// Decodes with symphonia, mixed to mono: (samples, source channels, rate).
fn decode_symphonia(bytes: &[u8], path: &Path) -> Result<(Vec<f64>, usize, u32)> {
    let source = Box::new(Cursor::new(bytes.to_vec()));
    let mut stream = SymphoniaStream::open(source, bytes.len(), path)?;
    let mut samples = Vec::new();
    while stream.decode_next(&mut samples)? {}
    stream.finish()?;
    Ok((samples, stream.channels, stream.rate))
}

/// Symphonia's decoder pulled a packet at a time, mixed to mono: the whole-file decoder is this
/// stream read to its end, and [`super::AudioStream`] reads long compressed files with it.
pub(super) struct SymphoniaStream {
    path: std::path::PathBuf,
    format: Box<dyn symphonia::core::formats::FormatReader>,
    decoder: Box<dyn symphonia::core::codecs::audio::AudioDecoder>,
    track_id: u32,
    /// Channels (the most any packet had) and the rate (every packet's).
    pub(super) channels: usize,
    pub(super) rate: u32,
    /// The samples per channel the container declares (FLAC's STREAMINFO, say), at most the
    /// budget; not checked.
    pub(super) declared_frames: Option<usize>,
    budget: usize,
    source_len: usize,
    decoded: usize,
    interleaved_index: usize,
    good_packets: usize,
    bad_packets: usize,
    planes: Vec<Vec<f64>>,
    /// The first packet's samples, decoded by `open` to learn the rate.
    first: Vec<f64>,
}

impl SymphoniaStream {
    /// Probes `source` (`source_len` bytes long) and decodes up to its first good packet, so
    /// the rate is known.
    pub(super) fn open(
        source: Box<dyn symphonia::core::io::MediaSource>,
        source_len: usize,
        path: &Path,
    ) -> Result<Self> {
        let decode_err = |reason: String| Error::Decode {
            path: path.into(),
            reason,
        };
        let mss = MediaSourceStream::new(source, Default::default());
        let mut hint = Hint::new();
        if let Some(ext) = path.extension().and_then(|e| e.to_str()) {
            hint.with_extension(ext);
        }
        let format = symphonia::default::get_probe()
            .probe(
                &hint,
                mss,
                FormatOptions::default(),
                MetadataOptions::default(),
            )
            .map_err(|_| {
                decode_err("not an audio file lpvox can read (WAV, FLAC, Ogg Vorbis, MP3)".into())
            })?;
        let track = format
            .default_track(TrackType::Audio)
            .ok_or_else(|| decode_err("no audio track".into()))?;
        let track_id = track.id;
        let declared = track.num_frames;
        let params = track
            .codec_params
            .as_ref()
            .and_then(|p| p.audio())
            .ok_or_else(|| decode_err("no audio codec parameters".into()))?
            .clone();
        let decoder = symphonia::default::get_codecs()
            .make_audio_decoder(&params, &AudioDecoderOptions::default())
            .map_err(|e| decode_err(format!("unsupported codec ({e})")))?;
        let mut stream = SymphoniaStream {
            path: path.into(),
            format,
            decoder,
            track_id,
            channels: params.channels.as_ref().map_or(0, |c| c.count()),
            rate: 0,
            declared_frames: declared.filter(|&n| n > 0).map(|n| {
                usize::try_from(n)
                    .unwrap_or(usize::MAX)
                    .min(decoded_frame_budget(source_len))
            }),
            // Compressed audio can decode to far more than its size (a FLAC frame of a dozen
            // bytes can hold 65 535 samples of one value), so the output is bounded by the
            // input's size.
            budget: decoded_frame_budget(source_len),
            source_len,
            decoded: 0,
            interleaved_index: 0,
            good_packets: 0,
            bad_packets: 0,
            planes: Vec::new(),
            first: Vec::new(),
        };
        let mut first = Vec::new();
        while stream.good_packets == 0 && stream.decode_next(&mut first)? {}
        if stream.good_packets == 0 {
            stream.rate = params.sample_rate.unwrap_or(0);
        }
        stream.first = first;
        Ok(stream)
    }

    fn error(&self, reason: String) -> Error {
        Error::Decode {
            path: self.path.clone(),
            reason,
        }
    }

    /// Decodes the next packet of the track, appending its mono samples to `out`; false at the
    /// end of the stream.
    pub(super) fn decode_next(&mut self, out: &mut Vec<f64>) -> Result<bool> {
        if !self.first.is_empty() {
            out.append(&mut self.first);
            return Ok(true);
        }
        loop {
            let packet = match self.format.next_packet() {
                Ok(Some(p)) => p,
                Ok(None) => return Ok(false),
                Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                    return Ok(false);
                }
                Err(SymError::ResetRequired) => return Ok(false),
                Err(e) => return Err(self.error(format!("damaged stream ({e})"))),
            };
            if packet.track_id != self.track_id {
                continue;
            }
            let buf = match self.decoder.decode(&packet) {
                Ok(buf) => buf,
                Err(SymError::DecodeError(_)) | Err(SymError::IoError(_)) => {
                    self.bad_packets += 1;
                    continue;
                }
                Err(e) => return Err(self.error(format!("decoding failed ({e})"))),
            };
            self.good_packets += 1;
            let spec = buf.spec();
            if self.good_packets == 1 {
                self.rate = spec.rate();
            } else if spec.rate() != self.rate {
                return Err(Error::Decode {
                    path: self.path.clone(),
                    reason: format!(
                        "the sample rate changes from {} Hz to {} Hz within the stream",
                        self.rate,
                        spec.rate()
                    ),
                });
            }
            buf.copy_to_vecs_planar::<f64>(&mut self.planes);
            let width = self.planes.len();
            self.channels = self.channels.max(spec.channels().count()).max(width);
            let frames = self.planes.iter().map(Vec::len).min().unwrap_or(0);
            if self.decoded + frames > self.budget {
                return Err(Error::Decode {
                    path: self.path.clone(),
                    reason: format!(
                        "decodes to more than {} samples per channel from {} bytes \
                         (damaged, or almost all digital silence); lpvox reads at most \
                         {DECODED_FRAMES_PER_BYTE} per byte beyond the first \
                         {MIN_DECODED_FRAMES}",
                        self.budget, self.source_len
                    ),
                });
            }
            for (c, plane) in self.planes.iter().enumerate() {
                if let Some((i, &value)) = plane[..frames]
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !v.is_finite())
                {
                    return Err(Error::NonFinite {
                        path: self.path.clone(),
                        index: self.interleaved_index + i * width + c,
                        value,
                    });
                }
            }
            let scale = 1.0 / width.max(1) as f64;
            let planes = &self.planes;
            out.extend((0..frames).map(|i| planes.iter().map(|p| p[i]).sum::<f64>() * scale));
            self.interleaved_index += frames * width;
            self.decoded += frames;
            return Ok(true);
        }
    }

    /// The checks only the end can make: some packet decoded, some channel declared.
    pub(super) fn finish(&self) -> Result<()> {
        if self.good_packets == 0 && self.bad_packets > 0 {
            return Err(self.error(format!(
                "damaged audio data: none of {} packets decoded",
                self.bad_packets
            )));
        }
        if self.channels == 0 && self.good_packets > 0 {
            return Err(Error::NoChannels {
                path: self.path.clone(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wav_bytes(
        spec: hound::WavSpec,
        write: impl FnOnce(&mut hound::WavWriter<&mut Cursor<Vec<u8>>>),
    ) -> Vec<u8> {
        let mut cursor = Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
            write(&mut w);
            w.finalize().unwrap();
        }
        cursor.into_inner()
    }

    fn spec(channels: u16, rate: u32, bits: u16, format: hound::SampleFormat) -> hound::WavSpec {
        hound::WavSpec {
            channels,
            sample_rate: rate,
            bits_per_sample: bits,
            sample_format: format,
        }
    }

    #[test]
    fn every_integer_depth_scales_full_scale_to_about_one() {
        for bits in [8u16, 16, 24, 32] {
            let max = if bits == 32 {
                i32::MAX
            } else {
                (1i32 << (bits - 1)) - 1
            };
            let min = if bits == 32 {
                i32::MIN
            } else {
                -(1i32 << (bits - 1))
            };
            let bytes = wav_bytes(spec(1, 8000, bits, hound::SampleFormat::Int), |w| {
                for v in [0, max, min] {
                    if bits == 8 {
                        w.write_sample(v as i8).unwrap();
                    } else if bits == 16 {
                        w.write_sample(v as i16).unwrap();
                    } else {
                        w.write_sample(v).unwrap();
                    }
                }
            });
            let audio = read_audio_bytes(&bytes, Path::new("x.wav")).unwrap();
            assert_eq!(audio.samples.len(), 3, "{bits}-bit");
            assert_eq!(audio.samples[0], 0.0);
            assert!(
                (audio.samples[1] - 1.0).abs() < 1e-2,
                "{bits}-bit max {}",
                audio.samples[1]
            );
            assert_eq!(audio.samples[2], -1.0, "{bits}-bit min");
        }
    }

    #[test]
    fn float_stereo_is_mixed_and_nan_is_refused() {
        let bytes = wav_bytes(spec(2, 44100, 32, hound::SampleFormat::Float), |w| {
            for v in [0.5f32, 0.25, -1.0, 1.0] {
                w.write_sample(v).unwrap();
            }
        });
        let audio = read_audio_bytes(&bytes, Path::new("s.wav")).unwrap();
        assert_eq!(audio.samples, vec![0.375, 0.0]);
        assert_eq!(audio.source_channels, 2);

        let bad = wav_bytes(spec(1, 44100, 32, hound::SampleFormat::Float), |w| {
            w.write_sample(0.1f32).unwrap();
            w.write_sample(f32::NAN).unwrap();
        });
        let err = read_audio_bytes(&bad, Path::new("nan.wav")).unwrap_err();
        assert!(matches!(err, Error::NonFinite { index: 1, .. }), "{err}");
        let inf = wav_bytes(spec(1, 44100, 32, hound::SampleFormat::Float), |w| {
            w.write_sample(f32::INFINITY).unwrap();
        });
        assert!(matches!(
            read_audio_bytes(&inf, Path::new("inf.wav")),
            Err(Error::NonFinite { index: 0, .. })
        ));
    }

    #[test]
    fn bad_inputs_get_errors_not_panics() {
        let p = Path::new("bad.wav");
        assert!(matches!(read_audio_bytes(b"", p), Err(Error::Empty { .. })));
        assert!(matches!(
            read_audio_bytes(b"hello, this is text and not audio at all", p),
            Err(Error::Decode { .. })
        ));
        let good = wav_bytes(spec(1, 16000, 16, hound::SampleFormat::Int), |w| {
            for i in 0..100 {
                w.write_sample(i as i16).unwrap();
            }
        });
        // Cut into the data chunk: hound sees fewer bytes than the header declares.
        let cut = &good[..good.len() - 51];
        let err = read_audio_bytes(cut, p).unwrap_err();
        assert!(err.to_string().contains("truncated"), "{err}");
        // A header and no data at all.
        let empty = wav_bytes(spec(1, 16000, 16, hound::SampleFormat::Int), |_| {});
        assert!(matches!(
            read_audio_bytes(&empty, p),
            Err(Error::Empty { .. })
        ));
        // Every prefix of a valid file is an error or a valid decode, never a panic.
        for n in 0..good.len() {
            let _ = read_audio_bytes(&good[..n], p);
        }
    }

    #[test]
    fn a_data_chunk_claiming_gigabytes_is_read_as_truncated() {
        // Found by tests/decode_fuzz.rs: a damaged data-chunk size made the decoder reserve
        // what the header claimed (25 GB) and abort. The claim must not size the buffer.
        // 8-bit, so the claim is 4 G samples = 34 GB of f64, beyond this machine and CI's.
        let mut bytes = wav_bytes(spec(1, 16000, 8, hound::SampleFormat::Int), |w| {
            for i in 0..100 {
                w.write_sample(i as i8).unwrap();
            }
        });
        // The data chunk's size sits at byte 40 of a canonical 44-byte header.
        assert_eq!(&bytes[36..40], b"data");
        bytes[40..44].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        let err = read_audio_bytes(&bytes, Path::new("huge.wav")).unwrap_err();
        assert!(err.to_string().contains("truncated"), "{err}");
    }

    /// A plain (not extensible) WAV header with any format tag, as sox writes them.
    fn raw_wav(tag: u16, bits: u16, data: &[u8]) -> Vec<u8> {
        let block_align = bits / 8;
        let mut b = b"RIFF".to_vec();
        b.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
        b.extend_from_slice(b"WAVEfmt ");
        b.extend_from_slice(&16u32.to_le_bytes());
        b.extend_from_slice(&tag.to_le_bytes());
        b.extend_from_slice(&1u16.to_le_bytes());
        b.extend_from_slice(&8000u32.to_le_bytes());
        b.extend_from_slice(&(8000 * u32::from(block_align)).to_le_bytes());
        b.extend_from_slice(&block_align.to_le_bytes());
        b.extend_from_slice(&bits.to_le_bytes());
        b.extend_from_slice(b"data");
        b.extend_from_slice(&(data.len() as u32).to_le_bytes());
        b.extend_from_slice(data);
        b
    }

    #[test]
    fn float64_wav_decodes_though_hound_calls_it_invalid() {
        // Found by tests/hostile_inputs.rs work: sox's 64-bit float WAV was refused as "not a
        // valid WAV file (bits per sample is not 32)"; symphonia reads it.
        let values = [0.0f64, 0.5, -0.25, 1.0];
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let audio = read_audio_bytes(&raw_wav(3, 64, &data), Path::new("f64.wav")).unwrap();
        assert_eq!(audio.samples, values.to_vec());
    }

    #[test]
    fn an_unknown_encoding_is_named_by_its_format_tag() {
        let err = read_audio_bytes(&raw_wav(0x1234, 16, &[0; 64]), Path::new("u.wav")).unwrap_err();
        assert!(err.to_string().contains("format tag 0x1234"), "{err}");
        let bytes = raw_wav(6, 8, &[0; 64]);
        assert_eq!(wav_format_tag(&bytes), Some(6));
        assert_eq!(wav_format_tag(b"RIFF\0\0\0\0WAVE"), None);
        assert_eq!(wav_format_tag(&bytes[..30]), Some(6));
    }

    #[test]
    fn a_flac_of_tiny_frames_declaring_huge_blocks_is_refused_not_decoded() {
        // Found checking decompression for the fuzz target: FLAC frames of 13 bytes, each a
        // constant subframe of 65 535 samples. 58 KB of them decoded to 17 GB of f64 before
        // any check; the decoder now stops at its budget for the file's size.
        let frames = 1400; // 18 KB: 92 M samples, 5.5 times the budget
        let bytes = flac_constant_frames(frames, 65_535);
        assert!(bytes.len() < 20_000);
        let err = read_audio_bytes(&bytes, Path::new("bomb.flac")).unwrap_err();
        assert!(err.to_string().contains("decodes to more than"), "{err}");
        // The same frames within the budget are read: 200 frames, 13 M samples.
        let audio =
            read_audio_bytes(&flac_constant_frames(200, 65_535), Path::new("ok.flac")).unwrap();
        assert_eq!(audio.samples.len(), 200 * 65_535);
        assert_eq!(audio.sample_rate_hz, 16_000);
        assert!((audio.samples[0] - 1000.0 / 32768.0).abs() < 1e-12);
    }

    /// A mono 16-bit 16 kHz FLAC of `frames` frames, each one constant subframe of `block`
    /// samples of the value 1000.
    fn flac_constant_frames(frames: usize, block: u16) -> Vec<u8> {
        fn crc8(data: &[u8]) -> u8 {
            data.iter().fold(0u8, |mut c, &b| {
                c ^= b;
                for _ in 0..8 {
                    c = if c & 0x80 != 0 {
                        (c << 1) ^ 0x07
                    } else {
                        c << 1
                    };
                }
                c
            })
        }
        fn crc16(data: &[u8]) -> u16 {
            data.iter().fold(0u16, |mut c, &b| {
                c ^= u16::from(b) << 8;
                for _ in 0..8 {
                    c = if c & 0x8000 != 0 {
                        (c << 1) ^ 0x8005
                    } else {
                        c << 1
                    };
                }
                c
            })
        }
        let mut out = b"fLaC".to_vec();
        // STREAMINFO, the last metadata block: block sizes, unknown frame sizes, 16 kHz mono
        // 16-bit, unknown length, no MD5.
        out.extend([0x80, 0, 0, 34]);
        out.extend(block.to_be_bytes());
        out.extend(block.to_be_bytes());
        out.extend([0; 6]);
        out.extend(((16_000u64 << 44) | (15 << 36)).to_be_bytes());
        out.extend([0; 16]);
        for n in 0..frames {
            // Sync, fixed blocking; block size from the end of the header, 16 kHz; mono
            // 16-bit; the frame number (UTF-8 coded); block size − 1; CRC-8.
            let mut frame = vec![0xFF, 0xF8, 0x75, 0x08];
            match n {
                0..0x80 => frame.push(n as u8),
                0x80..0x800 => frame.extend([0xC0 | (n >> 6) as u8, 0x80 | (n & 0x3F) as u8]),
                _ => frame.extend([
                    0xE0 | (n >> 12) as u8,
                    0x80 | ((n >> 6) & 0x3F) as u8,
                    0x80 | (n & 0x3F) as u8,
                ]),
            }
            frame.extend((block - 1).to_be_bytes());
            frame.push(crc8(&frame));
            // A constant subframe of 1000, then the frame's CRC-16.
            frame.push(0);
            frame.extend(1000i16.to_be_bytes());
            frame.extend(crc16(&frame).to_be_bytes());
            out.extend(frame);
        }
        out
    }

    #[test]
    fn absurd_rates_and_zero_channels_are_refused() {
        let mut bytes = wav_bytes(spec(1, 16000, 16, hound::SampleFormat::Int), |w| {
            w.write_sample(1i16).unwrap();
        });
        // fmt chunk: sample rate at byte 24, byte rate (rate × block align 2) at 28.
        bytes[24..28].copy_from_slice(&5u32.to_le_bytes());
        bytes[28..32].copy_from_slice(&10u32.to_le_bytes());
        assert!(matches!(
            read_audio_bytes(&bytes, Path::new("r.wav")),
            Err(Error::SampleRate {
                sample_rate_hz: 5,
                ..
            })
        ));
        bytes[24..28].copy_from_slice(&16000u32.to_le_bytes());
        bytes[28..32].copy_from_slice(&32000u32.to_le_bytes());
        bytes[22..24].copy_from_slice(&0u16.to_le_bytes());
        let err = read_audio_bytes(&bytes, Path::new("c.wav")).unwrap_err();
        assert!(
            matches!(err, Error::NoChannels { .. } | Error::Decode { .. }),
            "{err}"
        );
    }
}
