//! `lpvox resynth`, `lpvox stretch`, `lpvox robot`: analysis frames back to audio.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;
use lpvox::audio::{WavFormat, WavWriteReport};
use lpvox::synth::{
    Excitation, FileOutput, Mix, OutputRate, Preset, PulseShape, ReverbKind, SynthConfig,
    SynthPatch, Synthesizer, synthesize_file,
};

use crate::batch::{BatchArgs, Outputs};
use crate::common::AnalysisArgs;

/// Analysis frames per second of the synthesis commands when `--analysis-fps` is absent: finer
/// than the lip-sync's 60 (the vocoder's PESQ on the shared speech: 1.94 at 60, 2.16 at 100;
/// scripts/synth_quality.py), and no slower, the window (two hops) being shorter.
pub const SYNTH_ANALYSIS_FPS: f64 = 100.0;

/// Resynthesize speech from its LPC frames: residual or pulse/noise excitation
#[derive(Args, Debug)]
#[command(
    after_help = "The synthesis commands analyse at 100 frames/s (window 20 ms) unless --analysis-fps says otherwise.",
    after_long_help = concat!(
        "The synthesis commands analyse at 100 frames/s (window 20 ms) unless --analysis-fps says otherwise.\n\n",
        batch_help!()
    )
)]
pub struct SynthArgs {
    /// Input audio files (WAV, FLAC, Ogg Vorbis, MP3) and folders (with -O)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output WAV file (one input; -O DIR for several)
    #[arg(short, long, value_name = "OUT.wav")]
    pub output: Option<PathBuf>,
    /// A built-in voice preset (see `lpvox presets`); other flags override its settings
    #[arg(long, value_name = "NAME", conflicts_with = "preset_file")]
    pub preset: Option<String>,
    /// A preset file of your own (JSON; `lpvox presets NAME` prints one to start from)
    #[arg(long = "preset-file", value_name = "FILE")]
    pub preset_file: Option<PathBuf>,
    /// Excitation: residual (the voice's own), vocoder (pulse/noise by voicing), noise (whisper), pulse (drone) [default: residual]
    #[arg(long, value_name = "KIND")]
    pub excitation: Option<Excitation>,
    /// Pulse shape of the synthetic excitation: impulse (flat, as the LPC residual) or glottal (Rosenberg: darker, softer) [default: impulse]
    #[arg(long, value_name = "SHAPE")]
    pub pulse: Option<PulseShape>,
    /// Vocoder mixing of pulses and noise: bands (per frequency band, by periodicity) or none (whole frames by the voicing decision) [default: bands]
    #[arg(long, value_name = "MODE")]
    pub mix: Option<Mix>,
    /// Speed, 0.25-4: above 1 is faster, below 1 slower; pitch is kept [default: 1]
    #[arg(long, value_name = "T", conflicts_with = "duration_scale")]
    pub tempo: Option<f64>,
    /// Output duration / input duration, 0.25-4 (the inverse of --tempo)
    #[arg(long = "duration-scale", value_name = "D")]
    pub duration_scale: Option<f64>,
    /// Put the length change of --tempo/--duration-scale into the pauses (quiet runs of 150 ms
    /// or more, kept at 50 ms or more, lengthened at most 4x) and keep the speech at 1x; the
    /// output still lasts input / tempo. When the pauses cannot absorb it, the speech takes the
    /// rest at one tempo and a note says so. Residual excitation, pitch kept
    #[arg(long = "pause-only", conflicts_with = "pause_weight")]
    pub pause_only: bool,
    /// Share the length change of --tempo/--duration-scale: pauses change W times as much as
    /// the speech in log tempo, 0-20 (1: as the speech; large: towards --pause-only)
    #[arg(long = "pause-weight", value_name = "W")]
    pub pause_weight: Option<f64>,
    /// Multiply the F0 by S, 0.25-4 [default: 1, intonation untouched]
    #[arg(long = "pitch-scale", value_name = "S")]
    pub pitch_scale: Option<f64>,
    /// A fixed F0 in Hz (monotone: the classic robot)
    #[arg(long = "pitch-hz", value_name = "F", conflicts_with_all = ["pitch_scale", "pitch_median_hz"])]
    pub pitch_hz: Option<f64>,
    /// Move the median F0 to F Hz, keeping the intonation (the same register for every speaker)
    #[arg(long = "pitch-median-hz", value_name = "F")]
    pub pitch_median_hz: Option<f64>,
    /// Intonation range around the median, 0-3: 0 flat, 1 as spoken, 2 exaggerated [default: 1]
    #[arg(long, value_name = "X")]
    pub intonation: Option<f64>,
    /// Scale the formant frequencies by F, 0.6-1.6, pitch unchanged (0.85: bigger, deeper; 1.2: smaller, younger) [default: 1]
    #[arg(long = "formant-shift", value_name = "F")]
    pub formant_shift: Option<f64>,
    /// Reverb: none, room, hall, plate, tin (a tin can / metal hull, for robots) [default: none]
    #[arg(long, value_name = "NAME|none")]
    pub reverb: Option<ReverbKind>,
    /// Wet share of the reverb, 0-1 [default: the reverb's own]
    #[arg(long = "reverb-mix", value_name = "X")]
    pub reverb_mix: Option<f64>,
    /// Room size, 0-1: longer decay [default: the reverb's own]
    #[arg(long = "room-size", value_name = "X")]
    pub room_size: Option<f64>,
    /// High-frequency damping of the reverb, 0-1 [default: the reverb's own]
    #[arg(long, value_name = "X")]
    pub damping: Option<f64>,
    /// Seed of the noise generator (same inputs and seed, same output bytes) [default: 0]
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Output sample rate in Hz, or `input` for the input file's rate [default: the analysis rate]
    #[arg(long = "output-rate", value_name = "HZ|input")]
    pub output_rate: Option<OutputRate>,
    /// Write 32-bit float samples (levels above full scale are kept, not scaled down)
    #[arg(long)]
    pub float: bool,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    #[command(flatten)]
    pub batch: BatchArgs,
}

/// Which subcommand the arguments came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// `lpvox resynth`
    Resynth,
    /// `lpvox stretch`: a tempo or duration scale is required.
    Stretch,
    /// `lpvox robot`: the `robot` preset unless another is given.
    Robot,
}

impl Mode {
    /// The subcommand's name.
    fn name(self) -> &'static str {
        match self {
            Mode::Resynth => "resynth",
            Mode::Stretch => "stretch",
            Mode::Robot => "robot",
        }
    }
}

impl SynthArgs {
    /// The settings the flags give (unset flags leave the preset's or the default).
    fn patch(&self) -> Result<SynthPatch> {
        let tempo = match self.duration_scale {
            Some(d) if !(d.is_finite() && (0.25..=4.0).contains(&d)) => {
                bail!("invalid duration scale {d}: expected 0.25-4")
            }
            Some(d) => Some(1.0 / d),
            None => self.tempo,
        };
        Ok(SynthPatch {
            excitation: self.excitation,
            pulse: self.pulse,
            mix: self.mix,
            tempo,
            pause_only: self.pause_only.then_some(true),
            pause_weight: self.pause_weight,
            pitch_scale: self.pitch_scale,
            pitch_hz: self.pitch_hz,
            pitch_median_hz: self.pitch_median_hz,
            intonation: self.intonation,
            formant_shift: self.formant_shift,
            reverb: self.reverb,
            reverb_mix: self.reverb_mix,
            room_size: self.room_size,
            damping: self.damping,
            seed: self.seed,
        })
    }

    fn config(&self, mode: Mode) -> Result<SynthConfig> {
        if mode == Mode::Stretch && self.tempo.is_none() && self.duration_scale.is_none() {
            bail!("stretch needs --tempo T or --duration-scale D");
        }
        if self.tempo.is_none() && self.duration_scale.is_none() {
            if self.pause_only {
                bail!("--pause-only needs --tempo T or --duration-scale D");
            }
            if self.pause_weight.is_some() {
                bail!("--pause-weight needs --tempo T or --duration-scale D");
            }
        }
        let mut config = SynthConfig::default();
        let preset = match (&self.preset, &self.preset_file) {
            (Some(name), _) => Some(Preset::named(name)?),
            (None, Some(path)) => Some(Preset::from_file(path)?),
            (None, None) if mode == Mode::Robot => Some(Preset::named("robot")?),
            (None, None) => None,
        };
        // Defaults, then the preset, then the flags: a flag always wins.
        if let Some(preset) = preset {
            preset.settings.apply(&mut config);
        }
        self.patch()?.apply(&mut config);
        config.validate()?;
        Ok(config)
    }
}

/// `lpvox resynth`, `stretch`, `robot`: every input resynthesized, one WAV per input.
pub fn run(args: SynthArgs, mode: Mode) -> Result<ExitCode> {
    let analysis_config = args.analysis.config(Some(SYNTH_ANALYSIS_FPS))?;
    let config = args.config(mode)?;
    // A bad configuration fails once, before any file.
    lpvox::Analyzer::new(analysis_config)?;
    let outputs = Outputs {
        command: mode.name(),
        extension: "wav",
        stdout: false,
    };
    let plan = crate::batch::plan(
        &args.inputs,
        args.output.as_deref(),
        args.batch.output_dir.as_deref(),
        outputs,
    )?;
    let format = if args.float {
        WavFormat::Float32
    } else {
        WavFormat::Pcm16
    };
    let written = FileOutput {
        rate: args.output_rate.unwrap_or_default(),
        format,
    };
    let synth = Synthesizer::new(config)?;
    Ok(crate::batch::run(&plan, &args.batch, |input, output| {
        let output = output.context("internal error: a synthesis job without an output file")?;
        let report = synthesize_file(input, output, analysis_config, &synth, written)?;
        let pauses = report.pauses.as_ref().and_then(|p| p.note());
        let scaled = scaled_note(output, report.written);
        Ok(match (pauses, scaled) {
            (Some(p), Some(s)) => Some(format!("{}: {p}; {s}", input.display())),
            (Some(p), None) => Some(format!("{}: {p}", input.display())),
            (None, s) => s,
        })
    }))
}

/// The note for a 16-bit file that was scaled down to fit.
fn scaled_note(path: &Path, report: WavWriteReport) -> Option<String> {
    (report.scaled_by < 1.0).then(|| {
        format!(
            "{}: the output peaked at {:.3} ({:+.1} dBFS) and was scaled by {:.3} ({:.1} dB) to fit 16-bit PCM; use --float to keep the level",
            path.display(),
            report.peak,
            20.0 * report.peak.log10(),
            report.scaled_by,
            20.0 * report.scaled_by.log10()
        )
    })
}

/// List the built-in voice presets, or print one as JSON (a template for --preset-file)
#[derive(Args, Debug)]
pub struct PresetsArgs {
    /// Print this preset's JSON instead of the list
    pub name: Option<String>,
}

pub fn presets(args: PresetsArgs) -> Result<()> {
    let text = match args.name {
        Some(name) => {
            let preset = Preset::named(&name)?;
            serde_json::to_string_pretty(&preset)? + "\n"
        }
        None => {
            let mut text = String::new();
            for p in Preset::builtin() {
                text += &format!(
                    "{:<10} {}\n{:<10} {}\n",
                    p.name,
                    p.description,
                    "",
                    p.settings.summary()
                );
            }
            text +=
                "\nUse: lpvox resynth IN -o OUT --preset NAME (flags override preset settings);\n";
            text += "     lpvox presets NAME > mine.json, edit, then --preset-file mine.json\n";
            text
        }
    };
    crate::common::emit(None, &[], text.as_bytes())
}
