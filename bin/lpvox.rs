//! The `lpvox` command: parses flags into a validated configuration and calls the library.

#[macro_use]
mod batch;
mod analyze;
mod common;
mod lipsync;
mod lipsync_text;
mod live;
#[cfg(feature = "plot")]
mod plot;
#[cfg(feature = "plot")]
mod preview;
mod synth;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// LPC speech analysis and resynthesis: phonetic scripts and mouth cues for lip-sync,
/// robot voices, time-stretch without pitch change.
#[derive(Parser, Debug)]
#[command(name = "lpvox", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    Analyze(analyze::AnalyzeArgs),
    Lipsync(lipsync::LipSyncArgs),
    Train(lipsync::TrainArgs),
    Calibrate(lipsync::CalibrateArgs),
    Eval(Box<lipsync::EvalArgs>),
    Resynth(synth::SynthArgs),
    /// Change the tempo without changing the pitch (residual excitation: the voice's own)
    Stretch(synth::SynthArgs),
    /// Robot voice: the `robot` preset (or --preset NAME) with every resynth flag
    Robot(synth::SynthArgs),
    /// List the voice presets, or print one as JSON
    Presets(synth::PresetsArgs),
    #[cfg(feature = "plot")]
    Plot(plot::PlotArgs),
    #[cfg(feature = "plot")]
    Preview(preview::PreviewArgs),
}

/// Runs the command; the processing commands give their batch's exit status.
fn run(cli: Cli) -> Result<ExitCode> {
    let code = match cli.command {
        Command::Analyze(args) => analyze::run(args)?,
        Command::Lipsync(args) => lipsync::run_lipsync(args)?,
        Command::Train(args) => {
            lipsync::run_train(args)?;
            ExitCode::SUCCESS
        }
        Command::Calibrate(args) => {
            lipsync::run_calibrate(args)?;
            ExitCode::SUCCESS
        }
        Command::Eval(args) => {
            lipsync::run_eval(*args)?;
            ExitCode::SUCCESS
        }
        Command::Resynth(args) => synth::run(args, synth::Mode::Resynth)?,
        Command::Stretch(args) => synth::run(args, synth::Mode::Stretch)?,
        Command::Robot(args) => synth::run(args, synth::Mode::Robot)?,
        Command::Presets(args) => {
            synth::presets(args)?;
            ExitCode::SUCCESS
        }
        #[cfg(feature = "plot")]
        Command::Plot(args) => plot::run(args)?,
        #[cfg(feature = "plot")]
        Command::Preview(args) => preview::run(args)?,
    };
    Ok(code)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) if !err.use_stderr() => err.exit(), // --help, --version
        Err(err) => {
            // One line, like every other lpvox error; `--help` has the rest.
            // Clap's first paragraph (message plus any listed arguments), joined into one line.
            let text = err.to_string();
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(|l| l.trim().trim_start_matches("error: "))
                .collect();
            eprintln!("lpvox: error: {} (see lpvox --help)", message.join(" "));
            return ExitCode::from(2);
        }
    };
    // A panic is a bug; say so on one line (the batch driver also catches it per file).
    std::panic::set_hook(Box::new(|info| {
        let text = info.to_string().replace('\n', " ");
        eprintln!("lpvox: internal error (a bug in lpvox, please report it): {text}");
    }));
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("lpvox: error: {}", batch::one_line(&err));
            if err.downcast_ref::<batch::UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
