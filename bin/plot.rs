//! `lpvox plot`: one picture of a recording (flags → validated [`PlotConfig`] → the library's
//! [`plot_files`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use lpvox::AnalysisConfig;
use lpvox::plot::{ImageFormat, LipSyncSettings, Panels, PlotConfig, Size, plot_files};

use crate::batch::{BATCH_HELP, BatchArgs, Outputs};
use crate::common::{AnalysisArgs, extension};
use crate::lipsync::{LipSyncSettingsArgs, load_refs};

/// Image formats of `plot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ImageArg {
    /// PNG
    Png,
    /// SVG (text as text, the spectrogram an embedded PNG)
    Svg,
}

fn parse_size(text: &str) -> Result<Size, String> {
    text.parse().map_err(|e: lpvox::Error| e.to_string())
}

fn parse_panels(text: &str) -> Result<Panels, String> {
    text.parse().map_err(|e: lpvox::Error| e.to_string())
}

/// Draw recordings: waveform with the phonetic script and mouth cues, LPC spectrogram with formant tracks, F0 and voicing, Fig. 5 match distances
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true, after_long_help = BATCH_HELP)]
pub struct PlotArgs {
    /// Input audio files (WAV, FLAC, Ogg Vorbis, MP3) and folders (with -O)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output image, .png or .svg (one input) [default: the input's name with .png, beside it]
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Image format [default: from the output's extension, else png]
    #[arg(short = 'f', long, value_enum)]
    pub format: Option<ImageArg>,
    /// Panels, top to bottom: all, or a comma-separated list of waveform, script, cues, spectrogram, f0, matches [default: all; with --compare: waveform,spectrogram]
    #[arg(long, value_name = "LIST", value_parser = parse_panels)]
    pub what: Option<Panels>,
    /// Figure size in pixels
    #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "1600x900")]
    pub size: Size,
    /// A second recording (a resynthesis, say) drawn beside the input on the same dB scale
    #[arg(long, value_name = "OTHER")]
    pub compare: Option<PathBuf>,
    /// Spectrogram colour scale: this many dB below the loudest bin
    #[arg(long = "range-db", value_name = "DB", default_value_t = 70.0)]
    pub range_db: f64,
    /// Spectrogram top frequency [default: half the analysis rate]
    #[arg(long = "max-frequency", value_name = "HZ")]
    pub max_frequency: Option<f64>,
    /// The script, cue and match panels come from this lip-sync (its analysis is its reference set's)
    #[command(flatten)]
    pub lipsync: LipSyncSettingsArgs,
    /// The waveform, spectrogram, formant and F0 panels' analysis [default rate: the input's, at most 20000]
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    #[command(flatten)]
    pub batch: BatchArgs,
}

impl PlotArgs {
    /// The figure's analysis of `input`: the flags, with the input's own rate (at most
    /// 20 kHz) unless `--rate` is given.
    fn analysis_for(&self, input: Option<&Path>) -> Result<AnalysisConfig> {
        let mut flags = self.analysis.clone();
        if flags.rate.is_none() {
            if let Some(path) = input {
                let rate = lpvox::audio::AudioStream::open(path)?.sample_rate_hz();
                flags.rate = Some(rate.clamp(4_000, 20_000));
            }
        }
        flags.config(None)
    }
}

/// `lpvox plot`: one figure per input.
pub fn run(args: PlotArgs) -> Result<ExitCode> {
    let format = match args.format {
        Some(ImageArg::Png) => ImageFormat::Png,
        Some(ImageArg::Svg) => ImageFormat::Svg,
        None => match extension(args.output.as_ref()) {
            None => ImageFormat::Png,
            Some(e) => match ImageFormat::from_extension(&e) {
                Some(f) => f,
                None => {
                    return crate::batch::usage(format!(
                        "plot writes .png or .svg, not .{e} (or give -f png|svg)"
                    ));
                }
            },
        },
    };
    if args.compare.is_some() && (args.inputs.len() != 1 || args.batch.output_dir.is_some()) {
        return crate::batch::usage(
            "--compare OTHER draws one input beside OTHER: give one input and no -O".into(),
        );
    }
    let panels = args.what.unwrap_or(if args.compare.is_some() {
        Panels::COMPARE
    } else {
        Panels::ALL
    });
    let refs = load_refs(args.lipsync.refs.as_deref())?;
    let lipsync_config = args.lipsync.config(&refs)?;
    let lipsync_analysis = lipsync_config.analysis_for(&refs);
    let base = PlotConfig {
        size: args.size,
        panels,
        range_db: args.range_db,
        max_frequency_hz: args.max_frequency,
        analysis: args.analysis_for(None)?,
    };
    // A bad size or setting fails once, before any file (the maximum frequency is checked
    // against each file's analysis rate).
    PlotConfig {
        max_frequency_hz: None,
        ..base
    }
    .validate()?;
    let plan = crate::batch::plan_beside_input(
        &args.inputs,
        args.output.as_deref(),
        args.batch.output_dir.as_deref(),
        Outputs {
            command: "plot",
            extension: format.extension(),
            stdout: false,
        },
    )?;
    let compare = args.compare.as_deref();
    Ok(crate::batch::run(&plan, &args.batch, |input, output| {
        let output = output.context("internal error: a plot job without an output file")?;
        let inputs: Vec<&Path> = std::iter::once(input).chain(compare).collect();
        lpvox::audio::ensure_not_input(output, &inputs)?;
        let config = PlotConfig {
            analysis: args.analysis_for(Some(input))?,
            ..base
        };
        let lipsync = LipSyncSettings {
            refs: &refs,
            config: &lipsync_config,
            analysis: lipsync_analysis,
        };
        let figure = plot_files(input, compare, &config, Some(lipsync), format)?;
        lpvox::audio::write_atomic(output, &figure.bytes)?;
        Ok(None)
    }))
}
