//! `lpvox analyze`: one record per analysis frame, as JSON or CSV.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use lpvox::analysis::export::{FrameFormat, FrameMetadata, write_frames};

use crate::common::{AnalysisArgs, emit, extension};

/// Output formats of `analyze`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// {"metadata": {...}, "frames": [...]}
    Json,
    /// One row per frame, with a header
    Csv,
}

/// Analyse speech into LPC frames: gain, errors, voicing, F0, reflection and predictor coefficients
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct AnalyzeArgs {
    /// Input audio (WAV, FLAC, Ogg Vorbis, MP3)
    pub input: PathBuf,
    /// Output file; standard output when absent
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Output format [default: from the output's extension, else json]
    #[arg(short = 'f', long, value_enum)]
    pub format: Option<Format>,
    /// Analysis frames per second (same as --analysis-fps) [default: 60]
    #[arg(long, value_name = "N", conflicts_with = "analysis_fps")]
    pub fps: Option<f64>,
    /// Add each frame's formants (roots of A(z)): frequency and bandwidth in Hz, ascending
    #[arg(long)]
    pub formants: bool,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

pub fn run(args: AnalyzeArgs) -> Result<()> {
    let config = args.analysis.config(args.fps)?;
    let audio = lpvox::read_audio(&args.input)?;
    let analysis = lpvox::Analyzer::new(config)?.analyze_audio(&audio)?;
    let format = match args.format {
        Some(Format::Json) => FrameFormat::Json,
        Some(Format::Csv) => FrameFormat::Csv,
        None if extension(args.output.as_ref()).as_deref() == Some("csv") => FrameFormat::Csv,
        None => FrameFormat::Json,
    };
    let metadata = FrameMetadata::new(
        &analysis,
        &args.input.to_string_lossy(),
        audio.sample_rate_hz,
    );
    let text = write_frames(&analysis, &metadata, args.formants, format);
    emit(args.output.as_deref(), &[&args.input], text.as_bytes())
}
