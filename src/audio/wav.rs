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
    let spec = match format {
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
    };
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
        // Hidden (lpvox skips dot files when it walks folders), and unique to this process and
        // call, so threads writing in parallel never share a temporary file.
        let serial = TEMP_SERIAL.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{}-{serial}.tmp", std::process::id()));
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
