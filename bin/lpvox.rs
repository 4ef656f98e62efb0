//! The `lpvox` command: parses flags into a validated configuration and calls the library.

mod analyze;
mod common;
mod lipsync;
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
    Lipsync(lipsync::LipsyncArgs),
    Train(lipsync::TrainArgs),
    Calibrate(lipsync::CalibrateArgs),
    Eval(lipsync::EvalArgs),
    Resynth(synth::SynthArgs),
    /// Change the tempo without changing the pitch (residual excitation: the voice's own)
    Stretch(synth::SynthArgs),
    /// Robot voice: the `robot` preset (or --preset NAME) with every resynth flag
    Robot(synth::SynthArgs),
    /// List the voice presets, or print one as JSON
    Presets(synth::PresetsArgs),
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Analyze(args) => analyze::run(args)?,
        Command::Lipsync(args) => lipsync::run_lipsync(args)?,
        Command::Train(args) => lipsync::run_train(args)?,
        Command::Calibrate(args) => lipsync::run_calibrate(args)?,
        Command::Eval(args) => lipsync::run_eval(args)?,
        Command::Resynth(args) => synth::run(args, synth::Mode::Resynth)?,
        Command::Stretch(args) => synth::run(args, synth::Mode::Stretch)?,
        Command::Robot(args) => synth::run(args, synth::Mode::Robot)?,
        Command::Presets(args) => synth::presets(args)?,
    }
    Ok(ExitCode::SUCCESS)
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
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("lpvox: error: {}", one_line(&err));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, leaving out a cause the message before already quotes
/// (the library's messages name their underlying error, e.g. `dir: Not a directory`).
fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.replace('\n', " ")
}
