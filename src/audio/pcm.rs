//! WAV sample data converted in bulk: whole blocks of 8/16/24/32-bit integer PCM or 32-bit
//! float turned into `f64` at once, instead of hound's iterator (one `read` call and one
//! format dispatch per sample). The values are exactly hound's, scaled as before
//! (`f64::from(i32) / 2^(bits − 1)`, `f64::from(f32)`), so every sample is bit-identical.

/// The sample layouts hound reads (`Sample::read` for `i32` and `f32`): (bytes per sample, bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PcmLayout {
    /// (1, 8): unsigned, offset by 128.
    U8,
    /// (2, 16): little-endian signed.
    I16,
    /// (3, 24): little-endian signed, sign-extended.
    I24,
    /// (4, 24): 24 bits in a 4-byte container (the top byte ignored), sign-extended from bit 23.
    I24In4,
    /// (4, 32): little-endian signed.
    I32,
    /// (4, 32) float: little-endian IEEE single.
    F32,
}

/// How to convert a WAV file's data chunk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct PcmFormat {
    layout: PcmLayout,
    /// 1 / 2^(bits − 1) for integers, 1 for float.
    scale: f64,
}

/// The message of hound's reader when the data runs out mid-sample (`ReadExt::read_into`),
/// so a truncated file's error reads as before.
pub(super) const SHORT_READ: &str = "Failed to read enough bytes.";

/// The body of a RIFF/WAVE file's first `fmt ` chunk, if `bytes` (the file's start) holds it.
pub(super) fn wav_fmt_chunk(bytes: &[u8]) -> Option<&[u8]> {
    let mut at = 12usize;
    while at.checked_add(8)? <= bytes.len() {
        let id = &bytes[at..at + 4];
        let size = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().ok()?) as usize;
        let body = bytes.get(at + 8..)?;
        if id == b"fmt " {
            return Some(body);
        }
        at = at
            .checked_add(8)?
            .checked_add(size)?
            .checked_add(size % 2)?;
    }
    None
}

impl PcmFormat {
    /// The bulk converter for a file hound opened with `spec`, whose start is `head`; `None`
    /// when the layout is one hound's own reader must handle (or refuse), such as 12 bits in
    /// 2 bytes, or when the `fmt ` chunk is not in `head`.
    pub(super) fn of(spec: hound::WavSpec, head: &[u8]) -> Option<Self> {
        let fmt = wav_fmt_chunk(head)?;
        let field = |at: usize| {
            fmt.get(at..at + 2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]))
        };
        let (channels, block_align) = (field(2)?, field(12)?);
        if channels != spec.channels || channels == 0 {
            return None;
        }
        // hound's bytes per sample is block_align / channels; its bits are the header's
        // (WAVE_FORMAT_EXTENSIBLE's valid bits, when given).
        let bits = spec.bits_per_sample;
        let layout = match (spec.sample_format, block_align / channels, bits) {
            (hound::SampleFormat::Int, 1, 8) => PcmLayout::U8,
            (hound::SampleFormat::Int, 2, 16) => PcmLayout::I16,
            (hound::SampleFormat::Int, 3, 24) => PcmLayout::I24,
            (hound::SampleFormat::Int, 4, 24) => PcmLayout::I24In4,
            (hound::SampleFormat::Int, 4, 32) => PcmLayout::I32,
            (hound::SampleFormat::Float, 4, 32) => PcmLayout::F32,
            _ => return None,
        };
        let scale = match layout {
            PcmLayout::F32 => 1.0,
            _ => 1.0 / 2f64.powi(i32::from(bits) - 1),
        };
        Some(PcmFormat { layout, scale })
    }

    /// Bytes one sample takes.
    pub(super) fn bytes_per_sample(&self) -> usize {
        match self.layout {
            PcmLayout::U8 => 1,
            PcmLayout::I16 => 2,
            PcmLayout::I24 => 3,
            PcmLayout::I24In4 | PcmLayout::I32 | PcmLayout::F32 => 4,
        }
    }

    /// Appends the value of every whole sample in `bytes` to `out` (a trailing partial sample
    /// is left out); the values are hound's, times the scale.
    pub(super) fn convert(&self, bytes: &[u8], out: &mut Vec<f64>) {
        let scale = self.scale;
        match self.layout {
            PcmLayout::U8 => {
                out.extend(bytes.iter().map(|&b| f64::from(i32::from(b) - 128) * scale))
            }
            PcmLayout::I16 => out.extend(
                bytes
                    .chunks_exact(2)
                    .map(|b| f64::from(i16::from_le_bytes([b[0], b[1]])) * scale),
            ),
            PcmLayout::I24 => out.extend(bytes.chunks_exact(3).map(|b| {
                // Sign-extended from bit 23: the three bytes in the top of an i32, shifted down.
                f64::from(i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) * scale
            })),
            PcmLayout::I24In4 => out.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f64::from(i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) * scale),
            ),
            PcmLayout::I32 => out.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])) * scale),
            ),
            PcmLayout::F32 => out.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    use proptest::prelude::*;

    /// A WAV of `values` (raw sample words) in `spec`, with `block_align` overridden for the
    /// 24-in-4 layout, written by hound.
    fn wav(spec: hound::WavSpec, values: &[i64]) -> Vec<u8> {
        let mut cursor = Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
            for &v in values {
                match spec.sample_format {
                    hound::SampleFormat::Float => w.write_sample(f32::from_bits(v as u32)).unwrap(),
                    hound::SampleFormat::Int => w.write_sample(v as i32).unwrap(),
                }
            }
            w.finalize().unwrap();
        }
        cursor.into_inner()
    }

    /// What hound's iterator gives, scaled as the old reader did.
    fn hound_values(bytes: &[u8]) -> Vec<f64> {
        let reader = hound::WavReader::new(Cursor::new(bytes)).unwrap();
        let spec = reader.spec();
        match spec.sample_format {
            hound::SampleFormat::Float => reader
                .into_samples::<f32>()
                .map(|s| f64::from(s.unwrap()))
                .collect(),
            hound::SampleFormat::Int => {
                let scale = 1.0 / 2f64.powi(i32::from(spec.bits_per_sample) - 1);
                reader
                    .into_samples::<i32>()
                    .map(|s| f64::from(s.unwrap()) * scale)
                    .collect()
            }
        }
    }

    fn bulk_values(bytes: &[u8]) -> Vec<f64> {
        let reader = hound::WavReader::new(Cursor::new(bytes)).unwrap();
        let format = PcmFormat::of(reader.spec(), bytes).expect("a bulk layout");
        let start = reader.into_inner().position() as usize;
        let mut out = Vec::new();
        format.convert(&bytes[start..], &mut out);
        out
    }

    fn spec(bits: u16, format: hound::SampleFormat, channels: u16) -> hound::WavSpec {
        hound::WavSpec {
            channels,
            sample_rate: 16_000,
            bits_per_sample: bits,
            sample_format: format,
        }
    }

    #[test]
    fn the_extremes_of_every_layout_convert_as_hound_reads_them() {
        use hound::SampleFormat::{Float, Int};
        for (bits, format, values) in [
            (8u16, Int, vec![-128i64, -1, 0, 1, 127]),
            (16, Int, vec![-32768, -1, 0, 1, 32767]),
            (24, Int, vec![-8_388_608, -1, 0, 1, 8_388_607]),
            (
                32,
                Int,
                vec![i64::from(i32::MIN), -1, 0, 1, i64::from(i32::MAX)],
            ),
            (
                32,
                Float,
                [-1.0f32, -0.0, 0.0, 1e-40, 0.5, f32::MAX]
                    .iter()
                    .map(|v| i64::from(v.to_bits()))
                    .collect(),
            ),
        ] {
            let bytes = wav(spec(bits, format, 1), &values);
            assert_eq!(
                bulk_values(&bytes),
                hound_values(&bytes),
                "{bits}-bit {format:?}"
            );
        }
        // 24 bits in 4-byte containers (WAVE_FORMAT_EXTENSIBLE, block_align 4): hound ignores
        // the top byte, so garbage there must not show.
        let mut bytes = wav(spec(32, Int, 1), &[0x7f12_3456, -0x1234_5678, 0x0080_0000]);
        let fmt_at = 12 + 8; // RIFF header, then the "fmt " chunk's id and size
        let extensible = bytes[fmt_at..fmt_at + 2] == [0xFE, 0xFF];
        let bits_at = fmt_at + if extensible { 18 } else { 14 };
        bytes[bits_at..bits_at + 2].copy_from_slice(&24u16.to_le_bytes());
        let reader = hound::WavReader::new(Cursor::new(&bytes)).unwrap();
        assert_eq!(reader.spec().bits_per_sample, 24);
        let got = bulk_values(&bytes);
        assert_eq!(got, hound_values(&bytes));
        assert_eq!(got[2], -1.0, "bit 23 is the sign");
    }

    #[test]
    fn a_layout_hound_reads_sample_by_sample_is_left_to_hound() {
        // 8 bits in 2-byte containers: hound's i32 reader refuses it per sample; no bulk form.
        let mut bytes = wav(spec(16, hound::SampleFormat::Int, 1), &[1, 2]);
        bytes[12 + 8 + 14..12 + 8 + 16].copy_from_slice(&8u16.to_le_bytes());
        let spec = hound::WavReader::new(Cursor::new(&bytes)).unwrap().spec();
        assert_eq!(PcmFormat::of(spec, &bytes), None);
        // A header without its fmt chunk at hand: no bulk form either.
        assert_eq!(PcmFormat::of(spec, &bytes[..30]), None);
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(64))]

        /// Random words in every layout and channel count: the bulk conversion of any cut of
        /// the data, joined, is hound's iterator exactly.
        #[test]
        fn bulk_conversion_in_any_cuts_is_hound_bit_for_bit(
            kind in 0usize..5,
            channels in 1u16..4,
            words in proptest::collection::vec(any::<u32>(), 0..300),
            cuts in proptest::collection::vec(1usize..97, 1..8),
        ) {
            let (bits, format) = [
                (8u16, hound::SampleFormat::Int),
                (16, hound::SampleFormat::Int),
                (24, hound::SampleFormat::Int),
                (32, hound::SampleFormat::Int),
                (32, hound::SampleFormat::Float),
            ][kind];
            let frames = words.len() / usize::from(channels) * usize::from(channels);
            let values: Vec<i64> = words[..frames]
                .iter()
                .map(|&w| match (format, bits) {
                    (hound::SampleFormat::Float, _) => {
                        // Finite floats only (hound writes any; lpvox refuses non-finite later).
                        let f = f32::from_bits(w);
                        i64::from(if f.is_finite() { w } else { w & 0x3fff_ffff })
                    }
                    (_, 32) => i64::from(w as i32),
                    (_, b) => i64::from(w as i32) >> (32 - b),
                })
                .collect();
            let bytes = wav(spec(bits, format, channels), &values);
            let reader = hound::WavReader::new(Cursor::new(&bytes)).unwrap();
            let pcm = PcmFormat::of(reader.spec(), &bytes).unwrap();
            let start = reader.into_inner().position() as usize;
            let data = &bytes[start..];
            let mut got = Vec::new();
            let mut at = 0;
            let mut i = 0;
            while at < data.len() {
                // Cuts in whole samples, as the stream reads.
                let take = (cuts[i % cuts.len()] * pcm.bytes_per_sample()).min(data.len() - at);
                pcm.convert(&data[at..at + take], &mut got);
                at += take;
                i += 1;
            }
            let want = hound_values(&bytes);
            prop_assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                prop_assert_eq!(g.to_bits(), w.to_bits());
            }
        }
    }
}
