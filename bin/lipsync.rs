//! `lpvox lipsync`, `lpvox train`, `lpvox calibrate`, `lpvox eval`: the lip-sync commands.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use lpvox::AnalysisConfig;
use lpvox::lipsync::calibrate::{CalibrationConfig, calibrate};
use lpvox::lipsync::data::read_labelled;
use lpvox::lipsync::eval::EvalReport;
use lpvox::lipsync::export::{Format, OutputInfo, render, render_to};
use lpvox::lipsync::references::DecoderSettings;
use lpvox::lipsync::train::{
    PreparedUtterance, TrainingConfig, prepare_all, prepare_augmented, to_rounded_json, train,
};
use lpvox::lipsync::{
    ClassifierKind, DecoderKind, LipSyncConfig, ReferenceSet, ShapeSet, lipsync_file,
    lipsync_frames,
};

use crate::batch::{BATCH_HELP, BatchArgs, Outputs};
use crate::common::{AnalysisArgs, emit, emit_with, extension};

/// Output formats of `lipsync`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// lpvox JSON: metadata, frames, phonemes, mouthCues, tracks
    Json,
    /// The paper's Fig. 5 script: one line per analysis frame
    Script,
    /// Rhubarb TSV (start, shape; closing rest line)
    RhubarbTsv,
    /// Rhubarb JSON
    RhubarbJson,
    /// Rhubarb XML
    RhubarbXml,
    /// Moho switch file with shape letters (Rhubarb -f dat), at --fps
    RhubarbDat,
    /// Moho switch file with Preston Blair names (MBP etc E AI O U FV L rest), at --fps
    Moho,
    /// Praat TextGrid: phoneme and mouth tiers
    Textgrid,
    /// Face tracks per animation frame
    Csv,
}

impl FormatArg {
    fn format(self) -> Format {
        match self {
            FormatArg::Json => Format::Json,
            FormatArg::Script => Format::Script,
            FormatArg::RhubarbTsv => Format::RhubarbTsv,
            FormatArg::RhubarbJson => Format::RhubarbJson,
            FormatArg::RhubarbXml => Format::RhubarbXml,
            FormatArg::RhubarbDat => Format::RhubarbDat,
            FormatArg::Moho => Format::Moho,
            FormatArg::Textgrid => Format::TextGrid,
            FormatArg::Csv => Format::Csv,
        }
    }
}

/// Frame classifiers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ClassifierArg {
    /// Gaussian mixtures when the reference set has them, else templates
    Auto,
    /// Per-class Gaussian mixtures over LPC cepstra (the default set's)
    Gmm,
    /// The paper's nearest template (32-point log LPC spectra)
    Template,
}

/// Decoders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DecoderArg {
    /// Viterbi with a switching cost and a minimum segment length
    Viterbi,
    /// The raw per-frame best (flickers)
    Frame,
}

/// Settings shared by `lipsync` and `eval`.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Lip-sync")]
pub struct LipSyncArgs {
    /// Animation frames per second (12-120); analysis runs at twice this unless --analysis-fps
    #[arg(long, value_name = "N", default_value_t = 30.0)]
    pub fps: f64,
    /// Reference set (from `lpvox train` or `lpvox calibrate`) [default: built in]
    #[arg(long, value_name = "FILE")]
    pub refs: Option<PathBuf>,
    /// Frame classifier
    #[arg(long, value_enum, default_value_t = ClassifierArg::Auto)]
    pub classifier: ClassifierArg,
    /// Decoder
    #[arg(long, value_enum, default_value_t = DecoderArg::Viterbi)]
    pub decoder: DecoderArg,
    /// Extended shapes to use besides A-F, like Rhubarb's --extendedShapes ("" = basic only)
    #[arg(long = "extended-shapes", value_name = "GHX", default_value = "GHX")]
    pub extended_shapes: String,
    /// Shortest mouth cue, animation frames (at least 2)
    #[arg(long = "min-hold", value_name = "FRAMES", default_value_t = 2)]
    pub min_hold: usize,
    /// Closed shapes (A) start this early, ms (rounded to animation frames)
    #[arg(long = "anticipation-ms", value_name = "MS", default_value_t = 33.3)]
    pub anticipation_ms: f64,
    /// Phoneme decoder: cost of a change [default: the reference set's]
    #[arg(long = "switch-cost", value_name = "X")]
    pub switch_cost: Option<f64>,
    /// Phoneme decoder: shortest segment, analysis frames [default: the reference set's]
    #[arg(long = "min-segment", value_name = "FRAMES")]
    pub min_segment: Option<usize>,
    /// Mouth-shape decoder: cost of a change [default: the reference set's]
    #[arg(long = "shape-switch-cost", value_name = "X")]
    pub shape_switch_cost: Option<f64>,
}

impl LipSyncArgs {
    fn config(&self, refs: &ReferenceSet) -> Result<LipSyncConfig> {
        let shapes: ShapeSet = self.extended_shapes.parse()?;
        if !(self.anticipation_ms.is_finite() && (0.0..=500.0).contains(&self.anticipation_ms)) {
            bail!(
                "invalid anticipation {} ms: expected 0-500",
                self.anticipation_ms
            );
        }
        let classifier = match self.classifier {
            ClassifierArg::Auto => ClassifierKind::Auto,
            ClassifierArg::Gmm => ClassifierKind::Mixture,
            ClassifierArg::Template => ClassifierKind::Template,
        };
        // Decoder overrides start from the settings the chosen model carries.
        let use_models = classifier != ClassifierKind::Template && refs.has_models();
        let (base_phoneme, base_shape) = match (refs.model_decoders(), use_models) {
            (Some(d), true) => d,
            _ => (
                lpvox::lipsync::TEMPLATE_DECODER,
                lpvox::lipsync::TEMPLATE_DECODER,
            ),
        };
        if let Some(x) = self.switch_cost.or(self.shape_switch_cost) {
            if !(x.is_finite() && x >= 0.0) {
                bail!("invalid switch cost {x}: expected a number >= 0");
            }
        }
        if let Some(n) = self.min_segment {
            if !(1..=100).contains(&n) {
                bail!("invalid minimum segment {n}: expected 1-100 analysis frames");
            }
        }
        let phoneme_decoder =
            (self.switch_cost.is_some() || self.min_segment.is_some()).then(|| DecoderSettings {
                switch_cost: self.switch_cost.unwrap_or(base_phoneme.switch_cost),
                min_frames: self.min_segment.unwrap_or(base_phoneme.min_frames),
                ..base_phoneme
            });
        let shape_decoder = self.shape_switch_cost.map(|x| DecoderSettings {
            switch_cost: x,
            ..base_shape
        });
        let config = LipSyncConfig {
            fps: self.fps,
            classifier,
            decoder: match self.decoder {
                DecoderArg::Viterbi => DecoderKind::Viterbi,
                DecoderArg::Frame => DecoderKind::Frame,
            },
            shapes,
            min_hold_frames: self.min_hold,
            anticipation_s: self.anticipation_ms / 1000.0,
            phoneme_decoder,
            shape_decoder,
        };
        config.validate()?;
        Ok(config)
    }
}

/// Loads `--refs` or the built-in set.
fn load_refs(path: Option<&Path>) -> Result<std::borrow::Cow<'static, ReferenceSet>> {
    Ok(match path {
        Some(p) => std::borrow::Cow::Owned(ReferenceSet::load(p)?),
        None => std::borrow::Cow::Borrowed(ReferenceSet::builtin()),
    })
}

/// The shared analysis flags laid over `base` (a reference set's settings): only the flags
/// given change anything; a new `--rate` brings its own default order.
pub fn overlay(args: &AnalysisArgs, base: AnalysisConfig) -> Result<AnalysisConfig> {
    let mut c = base;
    if let Some(rate) = args.rate {
        if rate != base.sample_rate_hz {
            c.sample_rate_hz = rate;
            c.order = AnalysisConfig::for_rate(rate).order;
        }
    }
    if let Some(v) = args.order {
        c.order = v;
    }
    if let Some(v) = args.analysis_fps {
        c.frame_rate_hz = v;
    }
    if let Some(v) = args.window_ms {
        c.window_ms = Some(v);
    }
    if let Some(v) = args.window {
        c.window = v;
    }
    if let Some(v) = args.pre_emphasis {
        c.pre_emphasis_hz = v;
    }
    if let Some(v) = args.threshold {
        c.voicing_threshold = v;
    }
    if let Some(v) = args.f0_min {
        c.f0_min_hz = v;
    }
    if let Some(v) = args.f0_max {
        c.f0_max_hz = v;
    }
    if let Some(v) = args.silence_db {
        c.silence_db = v;
    }
    c.validate()?;
    Ok(c)
}

/// Make a timed phonetic script, mouth cues and face tracks from speech
#[derive(Args, Debug)]
#[command(after_long_help = BATCH_HELP)]
pub struct LipsyncArgs {
    /// Input audio files (WAV, FLAC, Ogg Vorbis, MP3) and folders (with -O)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input); standard output when absent
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Output format [default: from the output's extension, else json]
    #[arg(short = 'f', long, value_enum)]
    pub format: Option<FormatArg>,
    #[command(flatten)]
    pub lipsync: LipSyncArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    #[command(flatten)]
    pub batch: BatchArgs,
}

/// `lpvox lipsync`: every input's lip-sync, one output per input.
/// The lip-sync of a long file frees its frames' coefficients a 2 MiB block at a time as it
/// classifies them (src/lipsync/frames.rs) while its outputs grow. glibc maps such blocks on
/// their own only below its mmap threshold, which rises to the size of any large block freed
/// before (rubato's and the decimator's buffers), so the freed blocks stayed in its heap and
/// the process kept them. Fixing the threshold at 1 MiB makes every larger block its own
/// mapping, given back when freed: 3 hours at 48 kHz peak 121 MB instead of 189 MB, a 60 s
/// file as fast (README, "Long recordings"). Other allocators give large blocks back anyway.
fn return_freed_blocks_to_the_os() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt takes two integers and only changes glibc's allocation policy; a failure
    // (return value 0) leaves the default policy, which is merely less frugal.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

pub fn run_lipsync(args: LipsyncArgs) -> Result<ExitCode> {
    return_freed_blocks_to_the_os();
    let refs = load_refs(args.lipsync.refs.as_deref())?;
    let config = args.lipsync.config(&refs)?;
    let analysis_config = overlay(&args.analysis, config.analysis_for(&refs))?;
    lpvox::Analyzer::new(analysis_config)?; // a bad configuration fails once, before any file
    let format = match args.format {
        Some(f) => f.format(),
        None => extension(args.output.as_ref())
            .and_then(|e| Format::from_extension(&e))
            .unwrap_or(Format::Json),
    };
    let outputs = Outputs {
        command: "lipsync",
        extension: format.extension(),
        stdout: true,
    };
    let plan = crate::batch::plan(
        &args.inputs,
        args.output.as_deref(),
        args.batch.output_dir.as_deref(),
        outputs,
    )?;
    Ok(crate::batch::run(&plan, &args.batch, |input, output| {
        // Streamed: the signal is never whole in memory, only what the lip-sync reads of each
        // analysis frame.
        let result = lipsync_file(input, analysis_config, &refs, &config)?;
        let absolute = std::path::absolute(input).unwrap_or_else(|_| input.to_path_buf());
        let info = OutputInfo {
            sound_file: input.to_string_lossy().into_owned(),
            absolute_sound_file: absolute.to_string_lossy().into_owned(),
        };
        emit_with(output, &[input], |out| {
            render_to(&result, &info, format, out)
        })?;
        Ok(None)
    }))
}

/// Train a reference set (templates and Gaussian mixtures) from labelled speech
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Labelled folder(s) in the shared layout (metadata.tsv, wav/, align/), or their parent
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Output reference set (JSON)
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Mixture components per class
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub components: usize,
    /// Templates per class
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub templates: usize,
    /// Also train on N copies of every file with noise of random colour, 20-50 dB below the speech
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub augment: usize,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

fn training_config(
    args: &AnalysisArgs,
    components: usize,
    templates: usize,
) -> Result<TrainingConfig> {
    if !(1..=64).contains(&components) {
        bail!("invalid components {components}: expected 1-64");
    }
    if !(1..=64).contains(&templates) {
        bail!("invalid templates {templates}: expected 1-64");
    }
    let mut config = TrainingConfig::default();
    config.analysis = overlay(args, config.analysis)?;
    config.gmm.components = components;
    config.templates_per_class = templates;
    Ok(config)
}

/// The data folders' names (not their paths, so the file does not depend on where the
/// data sits).
fn data_names(dirs: &[PathBuf]) -> Vec<String> {
    dirs.iter()
        .map(|d| {
            d.file_name()
                .map_or_else(|| d.to_string_lossy(), |n| n.to_string_lossy())
                .into_owned()
        })
        .collect()
}

pub fn run_train(args: TrainArgs) -> Result<()> {
    let mut config = training_config(&args.analysis, args.components, args.templates)?;
    let utterances = read_labelled(&args.data)?;
    config.description = format!(
        "lpvox default reference set: trained by `lpvox train` on {} utterances",
        utterances.len()
    );
    if args.augment > 8 {
        bail!(
            "invalid augment {}: expected 0-8 noisy copies",
            args.augment
        );
    }
    let prepared = prepare_augmented(&utterances, config.analysis, args.augment)?;
    let refs: Vec<&PreparedUtterance> = prepared.iter().collect();
    let set = train(&refs, &config, &data_names(&args.data))?;
    let inputs: Vec<&Path> = utterances.iter().map(|u| u.wav.as_path()).collect();
    emit(
        Some(&args.output),
        &inputs,
        to_rounded_json(&set).as_bytes(),
    )?;
    let info = set
        .training
        .as_ref()
        .expect("trained sets carry their provenance");
    eprintln!(
        "lpvox: trained on {} utterances, {} speakers, {:.1} min: {}",
        info.utterances,
        info.speakers.len(),
        info.seconds / 60.0,
        args.output.display()
    );
    Ok(())
}

/// Make a reference set for one speaker from a recording of the calibration words
///
/// Say, in order, with a pause of about half a second after each:
/// hate hat hot heed head hit hoe hug hoot, then a held "mmm", "sss" and "fff".
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// The calibration recording
    pub input: PathBuf,
    /// Output reference set (JSON)
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Templates per class
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub templates: usize,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

pub fn run_calibrate(args: CalibrateArgs) -> Result<()> {
    if !(1..=16).contains(&args.templates) {
        bail!("invalid templates {}: expected 1-16", args.templates);
    }
    let base = ReferenceSet::builtin().analysis;
    let analysis_config = overlay(&args.analysis, base)?;
    let audio = lpvox::read_audio(&args.input)?;
    let at_rate = lpvox::audio::resample(&audio, analysis_config.sample_rate_hz)?;
    let analysis = lpvox::Analyzer::new(analysis_config)?.analyze(&at_rate.samples);
    let config = CalibrationConfig {
        templates_per_class: args.templates,
        ..CalibrationConfig::default()
    };
    let set = calibrate(&analysis, &args.input.to_string_lossy(), &config)?;
    emit(
        Some(&args.output),
        &[&args.input],
        to_rounded_json(&set).as_bytes(),
    )
}

/// Score the lip-sync against labelled speech (10 ms grid, as ../shared/tools/eval_lipsync.py)
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Labelled folder(s) to score, or their parent
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Leave one speaker out: for each speaker, train on the others (and --train-data), score it
    #[arg(long)]
    pub loso: bool,
    /// Extra labelled folders added to every training fold (with --loso)
    #[arg(long = "train-data", value_name = "DIR", num_args = 1..)]
    pub train_data: Vec<PathBuf>,
    /// Also write each file's lpvox JSON here (for ../shared/tools/eval_lipsync.py)
    #[arg(long = "pred-dir", value_name = "DIR")]
    pub pred_dir: Option<PathBuf>,
    /// Mixture components per class (with --loso)
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub components: usize,
    /// Noisy training copies per file (with --loso; see `lpvox train --augment`)
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub augment: usize,
    /// Add white noise this many dB below the speech to every file scored (robustness)
    #[arg(long = "noise-db", value_name = "SNR")]
    pub noise_db: Option<f64>,
    #[command(flatten)]
    pub lipsync: LipSyncArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

pub fn run_eval(args: EvalArgs) -> Result<()> {
    if !args.train_data.is_empty() && !args.loso {
        bail!("--train-data only applies with --loso");
    }
    let utterances = read_labelled(&args.data)?;
    if utterances.is_empty() {
        bail!("no labelled utterances in the --data folders");
    }
    let fixed_refs = if args.loso {
        if args.lipsync.refs.is_some() {
            bail!("--loso trains its own reference sets; it cannot be combined with --refs");
        }
        None
    } else {
        Some(load_refs(args.lipsync.refs.as_deref())?)
    };
    let train_config = training_config(&args.analysis, args.components, 4)?;
    let base_refs: &ReferenceSet = fixed_refs.as_deref().unwrap_or(ReferenceSet::builtin());
    let config = args.lipsync.config(base_refs)?;
    let analysis_config = if args.loso {
        AnalysisConfig {
            frame_rate_hz: args.analysis.analysis_fps.unwrap_or(2.0 * config.fps),
            ..train_config.analysis
        }
    } else {
        overlay(&args.analysis, config.analysis_for(base_refs))?
    };
    if args.augment > 8 {
        bail!(
            "invalid augment {}: expected 0-8 noisy copies",
            args.augment
        );
    }
    if let Some(db) = args.noise_db {
        if !(db.is_finite() && (0.0..=100.0).contains(&db)) {
            bail!("invalid noise level {db} dB: expected 0-100 (dB below the speech)");
        }
    }
    let prepared = match args.noise_db {
        None => prepare_all(&utterances, analysis_config)?,
        Some(db) => {
            let mut analyzer = lpvox::Analyzer::new(analysis_config)?;
            utterances
                .iter()
                .enumerate()
                .map(|(i, u)| {
                    let audio = lpvox::read_audio(&u.wav)?;
                    let noisy =
                        lpvox::lipsync::noise::add_noise(&audio, db, 0.0, 0xe7a1 + i as u64);
                    PreparedUtterance::from_audio(u, &noisy, &mut analyzer)
                })
                .collect::<lpvox::Result<Vec<_>>>()?
        }
    };
    let mut report = EvalReport::new();
    let mut score = |refs: &ReferenceSet, test: &[&PreparedUtterance]| -> Result<()> {
        for u in test {
            let result = lipsync_frames(&u.frames, &u.analysis, u.duration_s, refs, &config)?;
            report.add(
                &u.utterance.speaker,
                &u.utterance.phones,
                u.duration_s,
                &result,
            );
            if let Some(dir) = &args.pred_dir {
                let folder = dir.join(&u.utterance.set);
                std::fs::create_dir_all(&folder)
                    .with_context(|| format!("creating {}", folder.display()))?;
                let info = OutputInfo {
                    sound_file: u.utterance.wav.to_string_lossy().into_owned(),
                    absolute_sound_file: u.utterance.wav.to_string_lossy().into_owned(),
                };
                let path = folder.join(format!("{}.json", u.utterance.id));
                lpvox::audio::write_atomic(&path, render(&result, &info, Format::Json).as_bytes())?;
            }
        }
        Ok(())
    };
    if args.loso {
        let extra_utts = if args.train_data.is_empty() {
            Vec::new()
        } else {
            read_labelled(&args.train_data)?
        };
        let train_analysis = AnalysisConfig {
            frame_rate_hz: train_config.analysis.frame_rate_hz,
            ..analysis_config
        };
        // Training frames: clean (or augmented) at the training rate; scoring frames at
        // 2 × fps, with --noise-db noise.
        let train_main = if args.augment > 0 {
            Some(prepare_augmented(
                &utterances,
                train_analysis,
                args.augment,
            )?)
        } else if train_analysis == analysis_config && args.noise_db.is_none() {
            None
        } else {
            Some(prepare_all(&utterances, train_analysis)?)
        };
        let extra = prepare_augmented(&extra_utts, train_analysis, args.augment)?;
        let train_pool: &[PreparedUtterance] = train_main.as_deref().unwrap_or(&prepared);
        let speakers: std::collections::BTreeSet<String> =
            utterances.iter().map(|u| u.speaker.clone()).collect();
        for speaker in &speakers {
            let mut train_set: Vec<&PreparedUtterance> = train_pool
                .iter()
                .filter(|u| &u.utterance.speaker != speaker)
                .collect();
            train_set.extend(extra.iter().filter(|u| &u.utterance.speaker != speaker));
            let refs = train(&train_set, &train_config, &data_names(&args.data))?;
            let test: Vec<&PreparedUtterance> = prepared
                .iter()
                .filter(|u| &u.utterance.speaker == speaker)
                .collect();
            score(&refs, &test)?;
            eprintln!(
                "lpvox: fold {speaker}: trained on {} files",
                train_set.len()
            );
        }
    } else {
        let test: Vec<&PreparedUtterance> = prepared.iter().collect();
        score(base_refs, &test)?;
    }
    print!("{}", report.table());
    Ok(())
}
