//! Writing WAV files atomically, and the guard against overwriting an input.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Sample encoding of a written WAV file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WavFormat {
    /// 16-bit signed integer PCM (the default).
    #[default]
    Pcm16,
    /// 32-bit IEEE float.
    Float32,
}

/// What [`write_wav`] had to do to the signal.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WavWriteReport {
    /// The signal's absolute peak before writing.
    pub peak: f64,
    /// The gain applied to keep 16-bit output from clipping (1.0 when none was needed).
    pub scaled_by: f64,
}

/// Writes mono samples as a WAV file, atomically (temporary file in the same folder, then rename).
///
/// 16-bit output never clips silently: a signal peaking above full scale is scaled down to
/// 0.999 of full scale and the returned report says by how much. Float output keeps the values.
pub fn write_wav(
    path: &Path,
    samples: &[f64],
    sample_rate_hz: u32,
    format: WavFormat,
) -> Result<WavWriteReport> {
    let peak = samples.iter().fold(0.0f64, |m, &s| m.max(s.abs()));
    if !peak.is_finite() {
        return Err(Error::invalid(
            "output signal",
            peak,
            "samples must be finite",
        ));
    }
    if format == WavFormat::Float32 && peak > f64::from(f32::MAX) {
        // Found by tests/hostile_inputs.rs: a float input near f32::MAX resynthesized a little
        // louder and was written as infinities.
        return Err(Error::invalid(
            "output peak",
            format!("{peak:.3e}"),
            "within the 32-bit float range (without --float the output is scaled into 16-bit PCM)",
        ));
    }
    let scaled_by = if format == WavFormat::Pcm16 && peak > 1.0 {
        0.999 / peak
    } else {
        1.0
    };
    let spec = spec(sample_rate_hz, format);
    let mut bytes = std::io::Cursor::new(Vec::with_capacity(44 + samples.len() * 4));
    {
        let hound_err = |e: hound::Error| Error::io(path, std::io::Error::other(e.to_string()));
        let mut writer = hound::WavWriter::new(&mut bytes, spec).map_err(hound_err)?;
        match format {
            WavFormat::Pcm16 => {
                for &s in samples {
                    let v = (s * scaled_by * 32767.0).round().clamp(-32768.0, 32767.0) as i16;
                    writer.write_sample(v).map_err(hound_err)?;
                }
            }
            WavFormat::Float32 => {
                for &s in samples {
                    writer.write_sample(s as f32).map_err(hound_err)?;
                }
            }
        }
        writer.finalize().map_err(hound_err)?;
    }
    write_atomic(path, &bytes.into_inner())?;
    Ok(WavWriteReport { peak, scaled_by })
}

/// A WAV file written a block at a time, in bounded memory, with the same bytes as
/// [`write_wav`] on the whole signal.
///
/// Samples go to a hidden temporary file beside `path`, renamed over it by
/// [`finish`](Self::finish): a reader never sees a half-written file, and a failed or abandoned
/// write (an error, or dropping the writer) removes the temporary files and leaves any existing
/// file untouched. 32-bit float output is written as it comes. 16-bit output is scaled by the
/// whole signal's peak when that exceeds full scale, which is known only at the end: the samples
/// are first kept at full precision in a second temporary file (8 bytes a sample), then
/// converted in one pass.
pub struct WavStreamWriter {
    path: PathBuf,
    tmp: PathBuf,
    spill: Option<PathBuf>,
    sink: Sink,
    sample_rate_hz: u32,
    peak: f64,
}

enum Sink {
    Float(hound::WavWriter<std::io::BufWriter<std::fs::File>>),
    Spill(std::io::BufWriter<std::fs::File>),
    Done,
}

impl std::fmt::Debug for WavStreamWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WavStreamWriter")
            .field("path", &self.path)
            .field("peak", &self.peak)
            .finish_non_exhaustive()
    }
}

fn hound_error(path: &Path, e: hound::Error) -> Error {
    match e {
        hound::Error::IoError(e) => Error::io(path, e),
        e => Error::io(path, std::io::Error::other(e.to_string())),
    }
}

fn spec(sample_rate_hz: u32, format: WavFormat) -> hound::WavSpec {
    match format {
        WavFormat::Pcm16 => hound::WavSpec {
            channels: 1,
            sample_rate: sample_rate_hz,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        },
        WavFormat::Float32 => hound::WavSpec {
            channels: 1,
            sample_rate: sample_rate_hz,
            bits_per_sample: 32,
            sample_format: hound::SampleFormat::Float,
        },
    }
}

/// A hidden temporary sibling of `path`, unique to this process and call.
fn temp_sibling(path: &Path, suffix: &str) -> Result<PathBuf> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if path.is_dir() {
        return Err(Error::IsDirectory { path: path.into() });
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let serial = TEMP_SERIAL.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".{name}.{}-{serial}.{suffix}", std::process::id())))
}

impl WavStreamWriter {
    /// Starts writing mono samples at `sample_rate_hz` to `path` in `format`.
    pub fn create(path: &Path, sample_rate_hz: u32, format: WavFormat) -> Result<Self> {
        let tmp = temp_sibling(path, "tmp")?;
        let open = |p: &Path| {
            std::fs::File::create_new(p)
                .map(|f| std::io::BufWriter::with_capacity(1 << 16, f))
                .map_err(|e| Error::io(path, e))
        };
        let (sink, spill) = match format {
            WavFormat::Float32 => {
                let file = open(&tmp)?;
                let writer = hound::WavWriter::new(file, spec(sample_rate_hz, format));
                match writer {
                    Ok(w) => (Sink::Float(w), None),
                    Err(e) => {
                        let _ = std::fs::remove_file(&tmp);
                        return Err(hound_error(path, e));
                    }
                }
            }
            WavFormat::Pcm16 => {
                let spill = temp_sibling(path, "f64.tmp")?;
                (Sink::Spill(open(&spill)?), Some(spill))
            }
        };
        Ok(WavStreamWriter {
            path: path.to_path_buf(),
            tmp,
            spill,
            sink,
            sample_rate_hz,
            peak: 0.0,
        })
    }

    /// Appends samples. Non-finite samples, and for float output samples beyond the 32-bit
    /// range, are errors (as in [`write_wav`]); the temporary files are then removed.
    pub fn write(&mut self, samples: &[f64]) -> Result<()> {
        let result = self.write_inner(samples);
        if result.is_err() {
            self.abandon();
        }
        result
    }

    fn write_inner(&mut self, samples: &[f64]) -> Result<()> {
        for &s in samples {
            if !s.is_finite() {
                return Err(Error::invalid("output signal", s, "samples must be finite"));
            }
            self.peak = self.peak.max(s.abs());
        }
        match &mut self.sink {
            Sink::Float(writer) => {
                if self.peak > f64::from(f32::MAX) {
                    return Err(Error::invalid(
                        "output peak",
                        format!("{:.3e}", self.peak),
                        "within the 32-bit float range (without --float the output is scaled into 16-bit PCM)",
                    ));
                }
                for &s in samples {
                    writer
                        .write_sample(s as f32)
                        .map_err(|e| hound_error(&self.path, e))?;
                }
            }
            Sink::Spill(file) => {
                let mut bytes = Vec::with_capacity(samples.len() * 8);
                for &s in samples {
                    bytes.extend_from_slice(&s.to_le_bytes());
                }
                file.write_all(&bytes)
                    .map_err(|e| Error::io(&self.path, e))?;
            }
            Sink::Done => unreachable!("written after an error"),
        }
        Ok(())
    }

    /// Completes the file and renames it into place; the report is [`write_wav`]'s.
    pub fn finish(mut self) -> Result<WavWriteReport> {
        let result = self.finish_inner();
        if result.is_err() {
            self.abandon();
        }
        result
    }

    fn finish_inner(&mut self) -> Result<WavWriteReport> {
        let path = self.path.clone();
        let io = |e: std::io::Error| Error::io(&path, e);
        let mut scaled_by = 1.0;
        match std::mem::replace(&mut self.sink, Sink::Done) {
            Sink::Float(writer) => writer.finalize().map_err(|e| hound_error(&path, e))?,
            Sink::Spill(file) => {
                let file = file.into_inner().map_err(|e| io(e.into_error()))?;
                drop(file);
                if self.peak > 1.0 {
                    scaled_by = 0.999 / self.peak;
                }
                let spill = self.spill.clone().expect("a 16-bit writer spills");
                let mut reader = std::io::BufReader::with_capacity(
                    1 << 16,
                    std::fs::File::open(&spill).map_err(io)?,
                );
                let out = std::fs::File::create_new(&self.tmp).map_err(io)?;
                let mut writer = hound::WavWriter::new(
                    std::io::BufWriter::with_capacity(1 << 16, out),
                    spec(self.sample_rate_hz, WavFormat::Pcm16),
                )
                .map_err(|e| hound_error(&path, e))?;
                let mut chunk = vec![0u8; 1 << 16];
                loop {
                    let n = read_full(&mut reader, &mut chunk).map_err(io)?;
                    // A chunk's samples converted into hound's 16-bit buffer and written at
                    // once (its per-sample `write_sample` dispatches on the format each time).
                    let samples = &chunk[..n - n % 8];
                    let mut block = writer.get_i16_writer((samples.len() / 8) as u32);
                    for b in samples.chunks_exact(8) {
                        let s = f64::from_le_bytes(b.try_into().expect("8 bytes"));
                        block.write_sample(
                            (s * scaled_by * 32767.0).round().clamp(-32768.0, 32767.0) as i16,
                        );
                    }
                    block.flush().map_err(|e| hound_error(&path, e))?;
                    if n < chunk.len() {
                        break;
                    }
                }
                writer.finalize().map_err(|e| hound_error(&path, e))?;
                let _ = std::fs::remove_file(&spill);
                self.spill = None;
            }
            Sink::Done => unreachable!("finished twice"),
        }
        std::fs::File::open(&self.tmp)
            .and_then(|f| f.sync_all())
            .map_err(io)?;
        std::fs::rename(&self.tmp, &self.path).map_err(io)?;
        Ok(WavWriteReport {
            peak: self.peak,
            scaled_by,
        })
    }

    /// Removes the temporary files.
    fn abandon(&mut self) {
        self.sink = Sink::Done;
        let _ = std::fs::remove_file(&self.tmp);
        if let Some(spill) = self.spill.take() {
            let _ = std::fs::remove_file(spill);
        }
    }
}

impl Drop for WavStreamWriter {
    fn drop(&mut self) {
        if !matches!(self.sink, Sink::Done) || self.spill.is_some() {
            self.abandon();
        }
    }
}

/// Reads until `buf` is full or the end; returns the bytes read.
fn read_full(reader: &mut impl std::io::Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Numbers the temporary files of [`write_atomic`] within this process.
static TEMP_SERIAL: AtomicU64 = AtomicU64::new(0);

/// Writes bytes to `path` atomically: a temporary sibling file is written, synced and renamed
/// over the target, so a reader never sees a half-written file and a failed write leaves any
/// existing file untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes).map_err(|e| Error::io(path, e))?;
    file.commit()
}

/// A file written as a stream and put in place atomically: the bytes go to a hidden temporary
/// sibling, which [`commit`](Self::commit) syncs and renames over the target. Dropped without a
/// commit (an error on the way), the temporary file is removed and the target is untouched.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    /// Starts writing `path` (refused if it is a directory).
    pub fn create(path: &Path) -> Result<Self> {
        // Hidden (lpvox skips dot files when it walks folders), and unique to this process and
        // call, so threads writing in parallel never share a temporary file.
        let tmp = temp_sibling(path, "tmp")?;
        let file = std::fs::File::create_new(&tmp).map_err(|e| Error::io(path, e))?;
        Ok(AtomicFile {
            path: path.into(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(mut self) -> Result<()> {
        let file = self.file.take().expect("committed once");
        let result = (|| -> std::io::Result<()> {
            let file = file.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            std::fs::rename(&self.tmp, &self.path)
        })();
        result.map_err(|e| Error::io(&self.path, e))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.as_mut().expect("not committed").write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().expect("not committed").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // Committed files were renamed away; anything else is a half-written temporary.
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// Refuses an output path that names one of the inputs (after resolving links and `..`).
pub fn ensure_not_input(output: &Path, inputs: &[&Path]) -> Result<()> {
    let Ok(out) = output.canonicalize() else {
        return Ok(()); // the output does not exist yet, so it is no input
    };
    for input in inputs {
        if input.canonicalize().is_ok_and(|i| i == out) {
            return Err(Error::WouldOverwriteInput {
                path: output.into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::read_audio;

    #[test]
    fn pcm16_round_trip_and_no_silent_clipping() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.wav");
        let samples = [0.0, 0.5, -0.5, 0.25];
        let report = write_wav(&path, &samples, 16_000, WavFormat::Pcm16).unwrap();
        assert_eq!(report.scaled_by, 1.0);
        let back = read_audio(&path).unwrap();
        assert_eq!(back.sample_rate_hz, 16_000);
        for (a, b) in back.samples.iter().zip(samples) {
            assert!((a - b).abs() < 1.0 / 32767.0);
        }
        let loud = [0.0, 2.0, -1.5];
        let report = write_wav(&path, &loud, 16_000, WavFormat::Pcm16).unwrap();
        assert!((report.scaled_by - 0.999 / 2.0).abs() < 1e-12);
        let back = read_audio(&path).unwrap();
        assert!(
            (back.samples[1] - 0.999).abs() < 1e-3,
            "{}",
            back.samples[1]
        );
        assert!((back.samples[2] + 0.749).abs() < 1e-3);
    }

    #[test]
    fn float32_keeps_values_beyond_full_scale() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.wav");
        let report = write_wav(&path, &[1.5, -0.25], 8_000, WavFormat::Float32).unwrap();
        assert_eq!(report.scaled_by, 1.0);
        assert_eq!(read_audio(&path).unwrap().samples, vec![1.5, -0.25]);
        // No temporary file is left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn float32_refuses_levels_it_would_write_as_infinity() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.wav");
        let err = write_wav(&path, &[0.0, 1e39], 8_000, WavFormat::Float32).unwrap_err();
        assert!(err.to_string().contains("32-bit float range"), "{err}");
        assert!(!path.exists());
        // 16-bit output scales the same signal down instead.
        let report = write_wav(&path, &[0.0, 1e39], 8_000, WavFormat::Pcm16).unwrap();
        assert!(report.scaled_by < 1e-38);
    }

    #[test]
    fn the_input_is_never_an_output() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.wav");
        std::fs::write(&input, b"x").unwrap();
        let sneaky = dir.path().join(".").join("in.wav");
        assert!(matches!(
            ensure_not_input(&sneaky, &[&input]),
            Err(Error::WouldOverwriteInput { .. })
        ));
        assert!(ensure_not_input(&dir.path().join("out.wav"), &[&input]).is_ok());
    }
}
