//! `lpvox preview`: a self-contained HTML page with an animated mouth (flags → validated
//! settings → the library's [`preview_file`]).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use lpvox::plot::LipSyncSettings;
use lpvox::preview::{PreviewOptions, preview_file};

use crate::batch::{BATCH_HELP, BatchArgs, Outputs};
use crate::common::AnalysisArgs;
use crate::lipsync::{LipSyncSettingsArgs, load_refs, overlay};

/// Write an HTML page that plays the recording with an animated mouth, the scrolling script, cues, face tracks and spectrogram (no network needed)
#[derive(Args, Debug)]
#[command(after_long_help = BATCH_HELP)]
pub struct PreviewArgs {
    /// Input audio files (WAV, FLAC, Ogg Vorbis, MP3) and folders (with -O)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output page (one input) [default: the input's name with .html, beside it]
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// A second mouth beside lpvox's, driven by this cue file: Rhubarb TSV or JSON, or lpvox JSON
    #[arg(long, value_name = "FILE")]
    pub cues: Option<PathBuf>,
    /// Add the robot resynthesis (the `robot` preset) as a second audio track to switch to
    #[arg(long)]
    pub robot: bool,
    /// Write the audio beside the page (PAGE.audio.wav, PAGE.robot.wav) instead of embedding it
    #[arg(long = "link-audio")]
    pub link_audio: bool,
    #[command(flatten)]
    pub lipsync: LipSyncSettingsArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    #[command(flatten)]
    pub batch: BatchArgs,
}

/// `lpvox preview`: one page per input.
pub fn run(args: PreviewArgs) -> Result<ExitCode> {
    if args.cues.is_some() && (args.inputs.len() != 1 || args.batch.output_dir.is_some()) {
        return crate::batch::usage(
            "--cues FILE is the cues of one recording: give one input and no -O".into(),
        );
    }
    let refs = load_refs(args.lipsync.refs.as_deref())?;
    let config = args.lipsync.config(&refs)?;
    let analysis = overlay(&args.analysis, config.analysis_for(&refs))?;
    lpvox::Analyzer::new(analysis)?; // a bad configuration fails once, before any file
    let plan = crate::batch::plan_beside_input(
        &args.inputs,
        args.output.as_deref(),
        args.batch.output_dir.as_deref(),
        Outputs {
            command: "preview",
            extension: "html",
            stdout: false,
        },
    )?;
    let options = PreviewOptions {
        cues: args.cues.as_deref(),
        robot: args.robot,
        link_audio: args.link_audio,
        lipsync: LipSyncSettings {
            refs: &refs,
            config: &config,
            analysis,
        },
    };
    Ok(crate::batch::run(&plan, &args.batch, |input, output| {
        let output = output.context("internal error: a preview job without an output file")?;
        preview_file(input, output, &options)?;
        Ok(None)
    }))
}
