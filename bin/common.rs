//! Flags shared by every command that analyses audio, and output helpers.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use lpvox::{AnalysisConfig, WindowKind};

/// The shared analysis flags: every command that analyses accepts them the same way.
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Analysis")]
pub struct AnalysisArgs {
    /// Analysis sample rate; the input is resampled to it [default: 20000; lipsync: the reference set's, 16000 for the built-in one]
    #[arg(long, value_name = "HZ")]
    pub rate: Option<u32>,
    /// LPC order P [default: rate/1000 + 4, i.e. 24 at 20 kHz, 12 at 8 kHz]
    #[arg(long, value_name = "P")]
    pub order: Option<usize>,
    /// Analysis frames per second [default: 60; lipsync: the reference set's, 100 for the built-in one (twice --fps for a set without a network); resynth, stretch, robot: 100]
    #[arg(long = "analysis-fps", value_name = "N")]
    pub analysis_fps: Option<f64>,
    /// Analysis window length in ms [default: two hops, 33.3 ms at 60 frames/s; resynth, stretch, robot: 20]
    #[arg(long = "window-ms", value_name = "MS")]
    pub window_ms: Option<f64>,
    /// Analysis window shape: hamming, hann, blackman, rectangular [default: hamming]
    #[arg(long, value_name = "KIND")]
    pub window: Option<WindowKind>,
    /// Pre-emphasis corner frequency, 0 for none [default: 50]
    #[arg(long = "pre-emphasis", value_name = "HZ")]
    pub pre_emphasis: Option<f64>,
    /// Voicing threshold on the normalized (pitch-prediction) error: below it a frame is voiced [default: 0.3]
    #[arg(long, value_name = "X")]
    pub threshold: Option<f64>,
    /// Lowest F0 searched [default: 76.9, a 13 ms period]
    #[arg(long = "f0-min", value_name = "HZ")]
    pub f0_min: Option<f64>,
    /// Highest F0 searched [default: 400, a 2.5 ms period]
    #[arg(long = "f0-max", value_name = "HZ")]
    pub f0_max: Option<f64>,
    /// Frames this far below the file's loud level are silence, never voiced [default: 30]
    #[arg(long = "silence-db", value_name = "DB")]
    pub silence_db: Option<f64>,
}

impl AnalysisArgs {
    /// The validated configuration; `default_fps` is the command's own analysis frame rate
    /// when `--analysis-fps` is absent.
    pub fn config(&self, default_fps: Option<f64>) -> Result<AnalysisConfig> {
        let base = match self.rate {
            Some(rate) => AnalysisConfig::for_rate(rate),
            None => AnalysisConfig::default(),
        };
        let config = AnalysisConfig {
            order: self.order.unwrap_or(base.order),
            frame_rate_hz: self
                .analysis_fps
                .or(default_fps)
                .unwrap_or(base.frame_rate_hz),
            window_ms: self.window_ms.or(base.window_ms),
            window: self.window.unwrap_or(base.window),
            pre_emphasis_hz: self.pre_emphasis.unwrap_or(base.pre_emphasis_hz),
            voicing_threshold: self.threshold.unwrap_or(base.voicing_threshold),
            f0_min_hz: self.f0_min.unwrap_or(base.f0_min_hz),
            f0_max_hz: self.f0_max.unwrap_or(base.f0_max_hz),
            silence_db: self.silence_db.unwrap_or(base.silence_db),
            ..base
        };
        config.validate()?;
        Ok(config)
    }
}

/// Writes `text` to `output` atomically (refusing to replace any of `inputs`), or to stdout.
pub fn emit(output: Option<&Path>, inputs: &[&Path], text: &[u8]) -> Result<()> {
    emit_with(output, inputs, |out| out.write_all(text))
}

/// [`emit`] of what `write` writes, as it writes it (no whole text in memory).
pub fn emit_with(
    output: Option<&Path>,
    inputs: &[&Path],
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    match output {
        Some(path) => {
            lpvox::audio::ensure_not_input(path, inputs)?;
            let mut file = lpvox::audio::AtomicFile::create(path)?;
            write(&mut file).map_err(|e| lpvox::Error::io(path, e))?;
            file.commit()?;
        }
        None => {
            let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
            match write(&mut out).and_then(|()| out.flush()) {
                Ok(()) => {}
                // `lpvox analyze x.wav | head` is fine: stop quietly.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                Err(e) => return Err(e).context("writing to standard output"),
            }
        }
    }
    Ok(())
}

/// The lowercase extension of a path, if any.
pub fn extension(path: Option<&PathBuf>) -> Option<String> {
    path.and_then(|p| p.extension())
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}
