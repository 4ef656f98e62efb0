//! `lpvox analyze`: one record per analysis frame, as JSON or CSV.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;
use lpvox::analysis::export::{FrameFormat, FrameMetadata, FrameWriter};

use crate::batch::{BATCH_HELP, BatchArgs, Outputs};
use crate::common::{AnalysisArgs, extension};

/// Analyse speech into LPC frames: gain, errors, voicing, F0, reflection and predictor coefficients
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true, after_long_help = BATCH_HELP)]
pub struct AnalyzeArgs {
    /// Input audio files (WAV, FLAC, Ogg Vorbis, MP3) and folders (with -O)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input); standard output when absent
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Output format [default: from the output's extension, else json]
    #[arg(short = 'f', long, value_enum)]
    pub format: Option<FrameFormat>,
    /// Not an analyze flag: says to use --analysis-fps (`--fps` is the lip-sync's animation rate)
    #[arg(long, hide = true, value_name = "N", allow_hyphen_values = true)]
    pub fps: Option<String>,
    /// Add each frame's formants (roots of A(z)): frequency and bandwidth in Hz, ascending
    #[arg(long)]
    pub formants: bool,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    #[command(flatten)]
    pub batch: BatchArgs,
}

/// `lpvox analyze`: every input's frames, one output per input.
pub fn run(args: AnalyzeArgs) -> Result<ExitCode> {
    if args.fps.is_some() {
        return crate::batch::usage(
            "analyze has no --fps (that is the lip-sync's animation rate): use --analysis-fps N"
                .into(),
        );
    }
    let config = args.analysis.config(None)?;
    lpvox::Analyzer::new(config)?; // a bad configuration fails once, before any file
    let format = match args.format {
        Some(f) => f,
        None if extension(args.output.as_ref()).as_deref() == Some("csv") => FrameFormat::Csv,
        None => FrameFormat::Json,
    };
    let extension = format.extension();
    let outputs = Outputs {
        command: "analyze",
        extension,
        stdout: true,
    };
    let plan = crate::batch::plan(
        &args.inputs,
        args.output.as_deref(),
        args.batch.output_dir.as_deref(),
        outputs,
    )?;
    Ok(crate::batch::run(&plan, &args.batch, |input, output| {
        let mut analyzer = lpvox::Analyzer::new(config)?;
        let job = FrameJob {
            input,
            with_formants: args.formants,
            format,
        };
        match output {
            Some(path) => {
                lpvox::audio::ensure_not_input(path, &[input])?;
                let file = lpvox::audio::AtomicFile::create(path)?;
                job.run(&mut analyzer, file, path)?.commit()?;
            }
            None => {
                let stdout = std::io::BufWriter::new(std::io::stdout().lock());
                job.run(&mut analyzer, stdout, Path::new("<stdout>"))?;
            }
        }
        Ok(None)
    }))
}

/// One file's frames to one writer.
struct FrameJob<'a> {
    input: &'a Path,
    with_formants: bool,
    format: FrameFormat,
}

impl FrameJob<'_> {
    /// Streamed: decoded, resampled and analysed a block at a time, each frame written as soon
    /// as it is decided, so memory stays bounded for recordings of any length. `label` names
    /// the output in errors.
    fn run<W: Write>(&self, analyzer: &mut lpvox::Analyzer, out: W, label: &Path) -> Result<W> {
        let config = *analyzer.config();
        let sound_file = self.input.to_string_lossy();
        let io_error = |e| lpvox::Error::io(label, e);
        let (_, writer) = lpvox::analysis::analyze_file(
            self.input,
            analyzer,
            |info| {
                let metadata = FrameMetadata::streamed(&config, info, &sound_file);
                FrameWriter::new(out, &metadata, self.with_formants, self.format).map_err(io_error)
            },
            |writer, hop| writer.write_frame(hop.frame).map_err(io_error),
        )?;
        Ok(writer.finish().map_err(io_error)?)
    }
}
