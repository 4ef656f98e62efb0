//! `lpvox lipsync`, `lpvox train`, `lpvox calibrate`, `lpvox eval`: the lip-sync commands.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;
use lpvox::AnalysisConfig;
use lpvox::lipsync::DecoderSettings;
use lpvox::lipsync::NetDecoder;
use lpvox::lipsync::export::{Format, OutputInfo, render, render_to};
use lpvox::lipsync::training::AugmentKinds;
use lpvox::lipsync::training::EvalReport;
use lpvox::lipsync::training::read_labelled;
use lpvox::lipsync::training::{
    Adaptation, PreparedUtterance, TrainingConfig, adapt_network, prepare_all, prepare_augmented,
    to_rounded_json, train,
};
use lpvox::lipsync::training::{CalibrationConfig, calibrate, calibrate_network};
use lpvox::lipsync::training::{HiddenLayer, NetTraining};
use lpvox::lipsync::{
    ClassifierKind, DecoderKind, LipSyncConfig, ReferenceSet, ShapeSet, lipsync_frames,
};

use crate::batch::{BATCH_HELP, BatchArgs, Outputs};
use crate::common::{AnalysisArgs, emit, emit_with, extension};

/// Settings shared by `lipsync` and `eval`.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Lip-sync")]
pub struct LipSyncSettingsArgs {
    /// Animation frames per second (12-120); the built-in set analyses at a fixed 100 frames/s (a set without a network at twice this, unless --analysis-fps)
    #[arg(long, value_name = "N", default_value_t = 30.0)]
    pub fps: f64,
    /// Reference set (from `lpvox train` or `lpvox calibrate`) [default: built in]
    #[arg(long, value_name = "FILE")]
    pub refs: Option<PathBuf>,
    /// Frame classifier
    #[arg(long, value_enum, default_value = "auto")]
    pub classifier: ClassifierKind,
    /// Decoder
    #[arg(long, value_enum, default_value = "viterbi")]
    pub decoder: DecoderKind,
    /// Extended shapes to use besides A-F, like Rhubarb's --extendedShapes ("" = basic only)
    #[arg(long = "extended-shapes", value_name = "GHX", default_value = "GHX")]
    pub extended_shapes: String,
    /// Shortest mouth cue, animation frames (at least 2; with --live at least 1)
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

impl LipSyncSettingsArgs {
    pub fn config(&self, refs: &ReferenceSet) -> Result<LipSyncConfig> {
        let shapes: ShapeSet = self.extended_shapes.parse()?;
        let classifier = self.classifier;
        // Decoder overrides start from the settings the chosen model carries.
        let use_net = match classifier {
            ClassifierKind::Network => true,
            ClassifierKind::Auto => refs.has_network(),
            _ => false,
        };
        let use_models = !use_net
            && matches!(classifier, ClassifierKind::Auto | ClassifierKind::Mixture)
            && refs.has_models();
        let (base_phoneme, base_shape) = match (&refs.network, refs.model_decoders()) {
            (Some(net), _) if use_net => {
                let d = net.decoder;
                (
                    DecoderSettings {
                        acoustic_scale: 1.0,
                        switch_cost: d.class_switch_cost,
                        min_frames: d.class_min_frames,
                        prior_weight: 0.0,
                    },
                    DecoderSettings {
                        acoustic_scale: 1.0,
                        switch_cost: d.shape_switch_cost,
                        min_frames: 2,
                        prior_weight: 0.0,
                    },
                )
            }
            (_, Some(d)) if use_models => d,
            _ => (
                lpvox::lipsync::TEMPLATE_DECODER,
                lpvox::lipsync::TEMPLATE_DECODER,
            ),
        };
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
            decoder: self.decoder,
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
pub fn load_refs(path: Option<&Path>) -> Result<std::borrow::Cow<'static, ReferenceSet>> {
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
pub struct LipSyncArgs {
    /// Input audio files (WAV, FLAC, Ogg Vorbis, MP3) and folders (with -O)
    #[arg(
        required_unless_present = "live",
        conflicts_with = "live",
        value_name = "INPUT"
    )]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input); standard output when absent
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Output format [default: from the output's extension, else json]
    #[arg(short = 'f', long, value_enum)]
    pub format: Option<Format>,
    #[command(flatten)]
    pub lipsync: LipSyncSettingsArgs,
    #[command(flatten)]
    pub live: crate::live::LiveArgs,
    #[command(flatten)]
    pub decoder: NetDecoderArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    #[command(flatten)]
    pub batch: BatchArgs,
    #[command(flatten)]
    pub text: crate::lipsync_text::TextArgs,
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

pub fn run_lipsync(args: LipSyncArgs) -> Result<ExitCode> {
    return_freed_blocks_to_the_os();
    let mut refs = load_refs(args.lipsync.refs.as_deref())?;
    if refs.has_network() {
        args.decoder.apply_to(refs.to_mut())?;
    }
    if args.live.live {
        return crate::live::run(&args.live, &refs, args.lipsync.fps, args.lipsync.min_hold);
    }
    let config = args.lipsync.config(&refs)?;
    let analysis_config = overlay(&args.analysis, config.analysis_for(&refs))?;
    lpvox::Analyzer::new(analysis_config)?; // a bad configuration fails once, before any file
    let format = match args.format {
        Some(f) => f,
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
    let text = args.text.source(&args.inputs, &plan)?;
    if format == Format::WordsCsv && matches!(text, crate::lipsync_text::TextSource::None) {
        bail!(
            "-f words-csv writes the words of the transcript mode: give --text, --text-file/-d or --text-dir"
        );
    }
    Ok(crate::batch::run(&plan, &args.batch, |input, output| {
        // Streamed: the signal is never whole in memory, only what the lip-sync reads of each
        // analysis frame (and with text, the network's phone posteriors).
        let (result, note) = text.lipsync(input, analysis_config, &refs, &config)?;
        let absolute = std::path::absolute(input).unwrap_or_else(|_| input.to_path_buf());
        let info = OutputInfo {
            sound_file: input.to_string_lossy().into_owned(),
            absolute_sound_file: absolute.to_string_lossy().into_owned(),
        };
        emit_with(output, &[input], |out| {
            render_to(&result, &info, format, out)
        })?;
        Ok(note)
    }))
}

/// How a reference set is trained: shared by `train` and `eval`.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Training")]
pub struct ModelArgs {
    /// Mixture components per class
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub components: usize,
    /// Templates per class
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub templates: usize,
    /// Augmented copies of every training file (formant shift, tempo, reverb, noise, channel, level)
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub augment: usize,
    /// Transforms the copies may use: a comma-separated list of formant, tempo, reverb, noise, channel, level, pitch, or all (every one but pitch)
    #[arg(long = "augment-kinds", value_name = "LIST", default_value = "all")]
    pub augment_kinds: String,
    /// Network training passes over the frames
    #[arg(long, value_name = "N", default_value_t = 12)]
    pub epochs: usize,
    /// Seed of the network's initial weights and frame order
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Network hidden layers: OFFSETS:WIDTH[:STRIDE] separated by ';', e.g. "-2,-1,0,1,2:128;-3,0,3:128;-6,0,6:128" [default: the built-in set's]
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    pub layers: Option<String>,
    /// Peak learning rate of the network
    #[arg(long = "learning-rate", value_name = "X", default_value_t = 2e-3)]
    pub learning_rate: f64,
    /// Weight of the network's mouth-shape loss beside its phone loss (0: phones only) [default: the built-in set's]
    #[arg(long = "shape-loss", value_name = "X")]
    pub shape_loss: Option<f64>,
    /// Weigh each training frame by its shape's share to the power -X (0: every frame alike) [default: the built-in set's]
    #[arg(long = "shape-balance", value_name = "X")]
    pub shape_balance: Option<f64>,
    /// Corner of the front end's high-pass, Hz (0: none) [default: 60]
    #[arg(long = "high-pass", value_name = "HZ")]
    pub high_pass: Option<f64>,
    /// Do not train the Gaussian mixtures
    #[arg(long = "no-gmm")]
    pub no_gmm: bool,
    /// Do not train the network
    #[arg(long = "no-net")]
    pub no_net: bool,
    /// Print each epoch's training loss
    #[arg(long)]
    pub verbose: bool,
}

/// Parses `--layers`.
fn parse_layers(spec: &str) -> Result<Vec<HiddenLayer>> {
    let mut out = Vec::new();
    for part in spec.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let fields: Vec<&str> = part.split(':').collect();
        let (offsets, width, stride) = match fields[..] {
            [o, w] => (o, w, "1"),
            [o, w, s] => (o, w, s),
            _ => bail!("invalid layer {part:?}: expected OFFSETS:WIDTH[:STRIDE], e.g. -3,0,3:128"),
        };
        let stride: usize = match stride.trim().parse() {
            Ok(s @ 1..=4) => s,
            _ => bail!("invalid layer stride {stride:?}: expected 1-4"),
        };
        let offsets: Vec<i32> = offsets
            .split(',')
            .map(|o| o.trim().parse::<i32>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| anyhow::anyhow!("invalid layer offsets {offsets:?}: expected integers"))?;
        let width: usize = width
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("invalid layer width {width:?}"))?;
        if !(1..=1024).contains(&width)
            || offsets.is_empty()
            || offsets.windows(2).any(|w| w[0] >= w[1])
            || offsets.iter().any(|o| o.abs() > 50)
        {
            bail!("invalid layer {part:?}: ascending offsets within ±50 and a width of 1-1024");
        }
        out.push(HiddenLayer {
            offsets,
            width,
            stride,
        });
    }
    if out.is_empty() {
        bail!("invalid --layers {spec:?}: no layers");
    }
    Ok(out)
}

impl ModelArgs {
    fn config(&self, analysis: &AnalysisArgs) -> Result<TrainingConfig> {
        if !(1..=64).contains(&self.components) {
            bail!("invalid components {}: expected 1-64", self.components);
        }
        if !(1..=64).contains(&self.templates) {
            bail!("invalid templates {}: expected 1-64", self.templates);
        }
        if self.augment > 16 {
            bail!("invalid augment {}: expected 0-16 copies", self.augment);
        }
        if !(1..=200).contains(&self.epochs) {
            bail!("invalid epochs {}: expected 1-200", self.epochs);
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0 && self.learning_rate < 1.0)
        {
            bail!("invalid learning rate {}: expected 0-1", self.learning_rate);
        }
        if self.no_gmm && self.no_net {
            bail!("--no-gmm and --no-net leave nothing but templates to train; drop one");
        }
        let mut config = TrainingConfig::default();
        config.analysis = overlay(analysis, config.analysis)?;
        config.gmm.components = self.components;
        config.templates_per_class = self.templates;
        config.augment = self.augment;
        config.augment_kinds =
            AugmentKinds::parse(&self.augment_kinds).map_err(anyhow::Error::msg)?;
        config.mixtures = !self.no_gmm;
        if let Some(hz) = self.high_pass {
            if !(hz.is_finite() && (0.0..=500.0).contains(&hz)) {
                bail!("invalid high-pass {hz} Hz: expected 0-500");
            }
            config.analysis.high_pass_hz = hz;
        }
        config.verbose = self.verbose;
        config.network = if self.no_net {
            None
        } else {
            let mut net = NetTraining {
                epochs: self.epochs,
                seed: self.seed,
                learning_rate: self.learning_rate,
                ..NetTraining::default()
            };
            if let Some(spec) = &self.layers {
                net.hidden = parse_layers(spec)?;
            }
            if let Some(x) = self.shape_loss {
                if !(x.is_finite() && (0.0..=10.0).contains(&x)) {
                    bail!("invalid shape loss {x}: expected 0-10");
                }
                net.shape_loss = x;
            }
            if let Some(x) = self.shape_balance {
                if !(x.is_finite() && (0.0..=1.0).contains(&x)) {
                    bail!("invalid shape balance {x}: expected 0-1");
                }
                net.shape_balance = x;
            }
            Some(net)
        };
        Ok(config)
    }
}

/// Train a reference set (templates, Gaussian mixtures, the phone network) from labelled speech
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Labelled folder(s) in the shared layout (metadata.tsv, wav/, align/), or their parent
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Output reference set (JSON)
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// More labelled folders to train on, with their own number of augmented copies (e.g. synthetic voices)
    #[arg(long = "extra-data", value_name = "DIR", num_args = 1..)]
    pub extra_data: Vec<PathBuf>,
    /// Augmented copies of each --extra-data file [default: --augment]
    #[arg(long = "extra-augment", value_name = "N")]
    pub extra_augment: Option<usize>,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub decoder: NetDecoderArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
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
    let mut config = args.model.config(&args.analysis)?;
    config.net_decoder = args.decoder.apply(config.net_decoder)?;
    let utterances = read_labelled(&args.data)?;
    if utterances.is_empty() {
        bail!("no labelled utterances in the --data folders");
    }
    if args.extra_augment.is_some_and(|n| n > 16) {
        bail!("invalid extra augment: expected 0-16 copies");
    }
    let extra_utts = if args.extra_data.is_empty() {
        Vec::new()
    } else {
        read_labelled(&args.extra_data)?
    };
    let mut prepared = prepare_augmented(
        &utterances,
        config.analysis,
        config.augment,
        &config.augment_kinds,
    )?;
    prepared.extend(prepare_augmented(
        &extra_utts,
        config.analysis,
        args.extra_augment.unwrap_or(config.augment),
        &config.augment_kinds,
    )?);
    config.description = format!(
        "lpvox reference set: trained by `lpvox train` on {} utterances with {} augmented copies each, and {} more with {} each",
        utterances.len(),
        config.augment,
        extra_utts.len(),
        args.extra_augment.unwrap_or(config.augment)
    );
    let refs: Vec<&PreparedUtterance> = prepared.iter().collect();
    let mut names = data_names(&args.data);
    names.extend(data_names(&args.extra_data));
    let set = train(&refs, &config, &names)?;
    let inputs: Vec<&Path> = utterances
        .iter()
        .chain(&extra_utts)
        .map(|u| u.wav.as_path())
        .collect();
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

/// Decoder settings of the network, laid over the reference set's (`lipsync`, `eval`, `train`).
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Network decoder")]
pub struct NetDecoderArgs {
    /// Mouth shapes: exponent of the shape priors divided out of the posteriors (1 = balanced recall) [default: the set's]
    #[arg(long = "shape-prior-exponent", value_name = "X")]
    pub shape_prior_exponent: Option<f64>,
    /// Phonetic script: exponent of the class priors divided out [default: the set's]
    #[arg(long = "class-prior-exponent", value_name = "X")]
    pub class_prior_exponent: Option<f64>,
    /// Added to the log score of the closed shape A per 1/60 s [default: the set's]
    #[arg(long = "closure-bias", value_name = "X")]
    pub closure_bias: Option<f64>,
    /// Frames this far below the loud level for --silence-gate-ms are rest [default: the set's, 40]
    #[arg(long = "silence-gate-db", value_name = "DB")]
    pub silence_gate_db: Option<f64>,
    /// Shortest run of the silence gate, ms [default: the set's, 100]
    #[arg(long = "silence-gate-ms", value_name = "MS")]
    pub silence_gate_ms: Option<f64>,
    /// A rest this short between other shapes is drawn B (a stop closure), ms; 0 = off [default: the set's, 100]
    #[arg(long = "stop-closure-ms", value_name = "MS")]
    pub stop_closure_ms: Option<f64>,
    /// Scale of the frame scores in the mouth-shape decoder [default: the set's]
    #[arg(long = "shape-scale", value_name = "X")]
    pub shape_scale: Option<f64>,
}

impl NetDecoderArgs {
    fn apply(&self, mut d: NetDecoder) -> Result<NetDecoder> {
        if let Some(x) = self.shape_prior_exponent {
            d.shape_prior_exponent = x;
        }
        if let Some(x) = self.class_prior_exponent {
            d.class_prior_exponent = x;
        }
        if let Some(x) = self.closure_bias {
            d.closure_bias = x;
        }
        if let Some(x) = self.silence_gate_db {
            d.silence_gate_db = x;
        }
        if let Some(x) = self.silence_gate_ms {
            d.silence_gate_s = x / 1000.0;
        }
        if let Some(x) = self.stop_closure_ms {
            d.stop_closure_s = x / 1000.0;
        }
        if let Some(x) = self.shape_scale {
            d.shape_scale = x;
        }
        d.validate()?;
        Ok(d)
    }

    /// `refs` with these settings laid over its network's (unchanged without a network).
    fn apply_to(&self, refs: &mut ReferenceSet) -> Result<()> {
        if let Some(net) = refs.network.as_mut() {
            net.decoder = self.apply(net.decoder)?;
        }
        Ok(())
    }
}

/// Adapt the lip-sync to one speaker: from a recording of the calibration words, or from labelled speech
///
/// Calibration words: say, in order, with a pause of about half a second after each:
/// hate hat hot heed head hit hoe hug hoot, then a held "mmm", "sss" and "fff". The result has
/// the speaker's templates (the paper's matcher) and the reference set's network adapted to the
/// speaker on those items.
///
/// Labelled speech (--data: folders in the shared layout, one speaker): the network is adapted
/// on every labelled frame; the templates and mixtures are the reference set's.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// The calibration recording (the calibration words; not with --data)
    #[arg(required_unless_present = "data", conflicts_with = "data")]
    pub input: Option<PathBuf>,
    /// Labelled speech of the speaker instead (folders in the shared layout, or their parent)
    #[arg(long, value_name = "DIR", num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// Output reference set (JSON)
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Reference set to adapt [default: built in]
    #[arg(long, value_name = "FILE")]
    pub refs: Option<PathBuf>,
    /// Templates per class (calibration words)
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub templates: usize,
    #[command(flatten)]
    pub adapt: AdaptArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

/// How the network is adapted to a speaker (`calibrate`, and `eval --calibrate-seconds`).
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Adaptation")]
pub struct AdaptArgs {
    /// Passes over the speaker's frames (0: only the band prior is re-estimated)
    #[arg(long = "adapt-epochs", value_name = "N", default_value_t = 8)]
    pub adapt_epochs: usize,
    /// Peak learning rate of the adaptation
    #[arg(long = "adapt-learning-rate", value_name = "X", default_value_t = 5e-4)]
    pub adapt_learning_rate: f64,
    /// Layers retrained: last (the phone layer) or all
    #[arg(long = "adapt-layers", value_name = "WHICH", default_value = "last")]
    pub adapt_layers: String,
    /// Pull of the weights back to the original network's, per step (times the learning rate)
    #[arg(long = "adapt-anchor", value_name = "X", default_value_t = 1.0)]
    pub adapt_anchor: f64,
}

impl AdaptArgs {
    fn config(&self) -> Result<Adaptation> {
        if self.adapt_epochs > 100 {
            bail!("invalid adapt epochs {}: expected 0-100", self.adapt_epochs);
        }
        if !(self.adapt_learning_rate.is_finite()
            && self.adapt_learning_rate > 0.0
            && self.adapt_learning_rate < 1.0)
        {
            bail!(
                "invalid adapt learning rate {}: expected 0-1",
                self.adapt_learning_rate
            );
        }
        if !(self.adapt_anchor.is_finite() && (0.0..=1000.0).contains(&self.adapt_anchor)) {
            bail!(
                "invalid adapt anchor {}: expected 0-1000",
                self.adapt_anchor
            );
        }
        let first_layer = match self.adapt_layers.as_str() {
            "last" => None,
            "all" => Some(0),
            other => bail!("invalid adapt layers {other:?}: expected last or all"),
        };
        Ok(Adaptation {
            epochs: self.adapt_epochs,
            learning_rate: self.adapt_learning_rate,
            first_layer,
            anchor_decay: self.adapt_anchor,
            ..Adaptation::default()
        })
    }
}

pub fn run_calibrate(args: CalibrateArgs) -> Result<()> {
    if !(1..=16).contains(&args.templates) {
        bail!("invalid templates {}: expected 1-16", args.templates);
    }
    let adaptation = args.adapt.config()?;
    let base = load_refs(args.refs.as_deref())?;
    let analysis_config = overlay(&args.analysis, base.analysis)?;
    if !args.data.is_empty() {
        let Some(net) = &base.network else {
            bail!(
                "calibrating from labelled speech adapts the network, and this reference set has none"
            );
        };
        if analysis_config != base.analysis {
            bail!(
                "calibrating from labelled speech uses the reference set's analysis; drop the analysis flags"
            );
        }
        let utterances = read_labelled(&args.data)?;
        if utterances.is_empty() {
            bail!("no labelled utterances in the --data folders");
        }
        let prepared = prepare_all(&utterances, analysis_config)?;
        let refs: Vec<&PreparedUtterance> = prepared.iter().collect();
        let adapted = adapt_network(net, &refs, &adaptation)?;
        let seconds: f64 = prepared.iter().map(|u| u.duration_s).sum();
        let mut set = base.into_owned();
        set.description = format!(
            "{}; network adapted by `lpvox calibrate` to {:.1} s of labelled speech ({})",
            set.description,
            seconds,
            data_names(&args.data).join(", ")
        );
        set.network = Some(adapted);
        let inputs: Vec<&Path> = utterances.iter().map(|u| u.wav.as_path()).collect();
        return emit(
            Some(&args.output),
            &inputs,
            to_rounded_json(&set).as_bytes(),
        );
    }
    let input = args
        .input
        .as_ref()
        .expect("clap requires an input without --data");
    let audio = lpvox::read_audio(input)?;
    let at_rate = lpvox::audio::resample(&audio, analysis_config.sample_rate_hz)?;
    let analysis = lpvox::Analyzer::new(analysis_config)?.analyze(&at_rate.samples);
    let config = CalibrationConfig {
        templates_per_class: args.templates,
        ..CalibrationConfig::default()
    };
    let source = input.to_string_lossy();
    let set = if base.has_network() && analysis_config == base.analysis {
        calibrate_network(&analysis, &source, &config, &base, &adaptation)?
    } else {
        calibrate(&analysis, &source, &config)?
    };
    emit(
        Some(&args.output),
        &[input],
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
    /// Labelled folders to train on: added to every fold with --loso; without it, the only training data (--data is then scored whole)
    #[arg(long = "train-data", value_name = "DIR", num_args = 1..)]
    pub train_data: Vec<PathBuf>,
    /// Train and score with N seeds (1..=N) and report the mean and spread
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seeds: u64,
    /// Folds trained at once with --loso (each fold's set is the same whatever this is)
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// Augmented copies of each --train-data file [default: --augment]
    #[arg(long = "train-data-augment", value_name = "N")]
    pub train_data_augment: Option<usize>,
    /// Keep each trained set here (DIR/seed-S/SPEAKER.json, DIR/seed-S/all.json) and reuse sets already there
    #[arg(long = "models-dir", value_name = "DIR")]
    pub models_dir: Option<PathBuf>,
    /// Also write each file's lpvox JSON here (for ../shared/tools/eval_lipsync.py)
    #[arg(long = "pred-dir", value_name = "DIR")]
    pub pred_dir: Option<PathBuf>,
    /// Print the report as JSON (the keys of eval_lipsync.py --json, plus per_sex and summary)
    #[arg(long)]
    pub json: bool,
    /// Transcript mode: lip-sync each file with its words (metadata.tsv's text) and also score the word boundaries against align/<utt>.words.tsv (within 20 and 50 ms)
    #[arg(long)]
    pub text: bool,
    /// Add white noise this many dB below the speech to every file scored (robustness)
    #[arg(long = "noise-db", value_name = "SNR")]
    pub noise_db: Option<f64>,
    /// With --loso: adapt each fold's network to its speaker on the speaker's first files up to this many seconds (as `lpvox calibrate --data`), and score the rest with and without the adaptation (speakers with less than twice this are left out)
    #[arg(long = "calibrate-seconds", value_name = "S")]
    pub calibrate_seconds: Option<f64>,
    #[command(flatten)]
    pub adapt: AdaptArgs,
    #[command(flatten)]
    pub lipsync: LipSyncSettingsArgs,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub decoder: NetDecoderArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

/// Where [`cached_set`] keeps the set `name` in `dir`.
fn cached_set_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.json"))
}

/// A trained set from `dir` if there, else trained by `make` and kept there.
fn cached_set(
    dir: Option<&Path>,
    name: &str,
    make: impl FnOnce() -> Result<ReferenceSet>,
) -> Result<ReferenceSet> {
    let Some(dir) = dir else { return make() };
    let path = cached_set_path(dir, name);
    if path.is_file() {
        return Ok(ReferenceSet::load(&path)?);
    }
    let set = make()?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    lpvox::audio::write_atomic(&path, set.to_json().as_bytes())?;
    Ok(set)
}

pub fn run_eval(args: EvalArgs) -> Result<()> {
    let utterances = read_labelled(&args.data)?;
    if utterances.is_empty() {
        bail!("no labelled utterances in the --data folders");
    }
    let training = args.loso || !args.train_data.is_empty();
    if training && args.lipsync.refs.is_some() {
        bail!(
            "--loso and --train-data train their own reference sets; they cannot be combined with --refs"
        );
    }
    if !(1..=20).contains(&args.seeds) {
        bail!("invalid seeds {}: expected 1-20", args.seeds);
    }
    if !(1..=64).contains(&args.jobs) {
        bail!("invalid jobs {}: expected 1-64", args.jobs);
    }
    if args.train_data_augment.is_some_and(|n| n > 16) {
        bail!("invalid train-data augment: expected 0-16 copies");
    }
    if args.seeds > 1 && !training {
        bail!("--seeds needs training (--loso or --train-data)");
    }
    if let Some(db) = args.noise_db {
        if !(db.is_finite() && (0.0..=100.0).contains(&db)) {
            bail!("invalid noise level {db} dB: expected 0-100 (dB below the speech)");
        }
    }
    let mut train_config = args.model.config(&args.analysis)?;
    train_config.net_decoder = args.decoder.apply(train_config.net_decoder)?;
    let fixed_refs = if training {
        None
    } else {
        let mut refs = load_refs(args.lipsync.refs.as_deref())?.into_owned();
        args.decoder.apply_to(&mut refs)?;
        Some(refs)
    };
    // The analysis the sets are made and used with.
    let analysis_config = match &fixed_refs {
        Some(refs) => {
            let config = args.lipsync.config(refs)?;
            overlay(&args.analysis, config.analysis_for(refs))?
        }
        None => train_config.analysis,
    };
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
                        lpvox::lipsync::training::add_noise(&audio, db, 0.0, 0xe7a1 + i as u64);
                    PreparedUtterance::from_audio(u, &noisy, &mut analyzer)
                })
                .collect::<lpvox::Result<Vec<_>>>()?
        }
    };
    if args.text && args.calibrate_seconds.is_some() {
        bail!("--text and --calibrate-seconds cannot be combined yet");
    }
    // --text: the word-boundary counts of every file scored, by speaker (all seeds together).
    let words = crate::lipsync_text::WordTallies::default();
    let score = |refs: &ReferenceSet,
                 test: &[&PreparedUtterance],
                 pred_dir: Option<&Path>,
                 report: &mut EvalReport|
     -> Result<()> {
        let config = args.lipsync.config(refs)?;
        for u in test {
            let result = if args.text {
                crate::lipsync_text::eval_with_text(u, refs, &config, &words)?
            } else {
                lipsync_frames(&u.frames, &u.analysis, u.duration_s, refs, &config)?
            };
            report.add_segments(
                &u.utterance.speaker,
                &u.utterance.sex,
                &u.utterance.phones,
                u.duration_s,
                &result.phonemes,
                &result.mouth_cues,
            );
            if let Some(dir) = pred_dir {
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
    let seed_dir = |dir: Option<&PathBuf>, seed: u64| dir.map(|d| d.join(format!("seed-{seed}")));
    let mut reports = Vec::new();
    if let Some(refs) = &fixed_refs {
        let mut report = EvalReport::new();
        let test: Vec<&PreparedUtterance> = prepared.iter().collect();
        score(refs, &test, args.pred_dir.as_deref(), &mut report)?;
        reports.push(report);
    } else {
        let speakers: std::collections::BTreeSet<String> =
            utterances.iter().map(|u| u.speaker.clone()).collect();
        // With every set already in --models-dir nothing is trained, so the (slow) augmented
        // training pools are not made.
        // The sets each seed makes: one per left-out speaker, or one on all the training data.
        let set_names: Vec<&str> = if args.loso {
            speakers.iter().map(String::as_str).collect()
        } else {
            vec!["all"]
        };
        let all_cached = (1..=args.seeds).all(|seed| {
            seed_dir(args.models_dir.as_ref(), seed)
                .is_some_and(|d| set_names.iter().all(|n| cached_set_path(&d, n).is_file()))
        });
        // Training pools: the scored folders' files with their copies (for --loso) and the
        // extra folders' (never scored).
        let pool = if args.loso && !all_cached {
            prepare_augmented(
                &utterances,
                train_config.analysis,
                train_config.augment,
                &train_config.augment_kinds,
            )?
        } else {
            Vec::new()
        };
        let extra_utts = if args.train_data.is_empty() || all_cached {
            Vec::new()
        } else {
            read_labelled(&args.train_data)?
        };
        let extra = prepare_augmented(
            &extra_utts,
            train_config.analysis,
            args.train_data_augment.unwrap_or(train_config.augment),
            &train_config.augment_kinds,
        )?;
        let names = data_names(if args.loso {
            &args.data
        } else {
            &args.train_data
        });
        for seed in 1..=args.seeds {
            let mut config = train_config.clone();
            if let Some(net) = config.network.as_mut() {
                net.seed = if args.seeds == 1 { net.seed } else { seed };
            }
            let models = seed_dir(args.models_dir.as_ref(), seed);
            let preds = if args.seeds == 1 {
                args.pred_dir.clone()
            } else {
                seed_dir(args.pred_dir.as_ref(), seed)
            };
            let mut report = EvalReport::new();
            let mut adapted_report = EvalReport::new();
            if args.loso {
                // The folds train independently (each reproducible on its own), --jobs at once.
                let fold = |speaker: &String| -> Result<ReferenceSet> {
                    cached_set(models.as_deref(), speaker, || {
                        let mut train_set: Vec<&PreparedUtterance> = pool
                            .iter()
                            .filter(|u| &u.utterance.speaker != speaker)
                            .collect();
                        train_set.extend(extra.iter().filter(|u| &u.utterance.speaker != speaker));
                        eprintln!(
                            "lpvox: seed {seed}, fold {speaker}: training on {} files",
                            train_set.len()
                        );
                        Ok(train(&train_set, &config, &names)?)
                    })
                };
                let speaker_list: Vec<&String> = speakers.iter().collect();
                let sets: Vec<Result<ReferenceSet>> = rayon::ThreadPoolBuilder::new()
                    .num_threads(args.jobs)
                    .build()
                    .context("starting the fold threads")?
                    .install(|| {
                        use rayon::prelude::*;
                        speaker_list.par_iter().map(|s| fold(s)).collect()
                    });
                for (speaker, refs) in speakers.iter().zip(sets) {
                    let mut refs = refs?;
                    args.decoder.apply_to(&mut refs)?;
                    let test: Vec<&PreparedUtterance> = prepared
                        .iter()
                        .filter(|u| &u.utterance.speaker == speaker)
                        .collect();
                    let Some(calibration_s) = args.calibrate_seconds else {
                        score(&refs, &test, preds.as_deref(), &mut report)?;
                        continue;
                    };
                    // The speaker's first files up to `calibration_s` adapt, the rest are scored.
                    let total: f64 = test.iter().map(|u| u.duration_s).sum();
                    if total < 2.0 * calibration_s {
                        eprintln!(
                            "lpvox: {speaker}: {total:.1} s, too little to calibrate on {calibration_s} s and test"
                        );
                        continue;
                    }
                    let mut used = 0.0;
                    let split = test
                        .iter()
                        .position(|u| {
                            used += u.duration_s;
                            used >= calibration_s
                        })
                        .map_or(test.len(), |i| i + 1);
                    let (calib, rest) = test.split_at(split);
                    let net = refs
                        .network
                        .as_ref()
                        .context("--calibrate-seconds adapts the network: train one")?;
                    let mut adapted = refs.clone();
                    adapted.network = Some(adapt_network(net, calib, &args.adapt.config()?)?);
                    score(&refs, rest, None, &mut report)?;
                    score(&adapted, rest, preds.as_deref(), &mut adapted_report)?;
                }
            } else {
                let mut refs = cached_set(models.as_deref(), "all", || {
                    let train_set: Vec<&PreparedUtterance> = extra.iter().collect();
                    eprintln!("lpvox: seed {seed}: training on {} files", train_set.len());
                    Ok(train(&train_set, &config, &names)?)
                })?;
                args.decoder.apply_to(&mut refs)?;
                let test: Vec<&PreparedUtterance> = prepared.iter().collect();
                score(&refs, &test, preds.as_deref(), &mut report)?;
            }
            if args.seeds > 1 && !args.json {
                let s = report.summary();
                let get = |k: &str| {
                    s.iter()
                        .find(|v| v.0 == k)
                        .and_then(|v| v.1)
                        .unwrap_or(f64::NAN)
                };
                eprintln!(
                    "lpvox: seed {seed}: shapes {:.3} pooled / {:.3} macro, strict macro {:.3}, balanced recall {:.3}, closures {:.3} caught / {:.3} false",
                    get("shape_pooled"),
                    get("shape_macro"),
                    get("strict_macro"),
                    get("balanced_recall"),
                    get("closures_caught"),
                    get("closures_false")
                );
            }
            if args.calibrate_seconds.is_some() {
                println!(
                    "seed {seed}: the files after each speaker's calibration part, not adapted:"
                );
                print!("{}", report.table());
                println!();
                println!("seed {seed}: the same files, network adapted to each speaker:");
                print!("{}", adapted_report.table());
                println!();
                reports.push(adapted_report);
                continue;
            }
            reports.push(report);
        }
    }
    if args.calibrate_seconds.is_some() && !args.loso {
        bail!("--calibrate-seconds needs --loso");
    }
    if args.json {
        let mut value = if reports.len() == 1 {
            reports[0].to_json()
        } else {
            serde_json::json!({"seeds": reports.iter().map(EvalReport::to_json).collect::<Vec<_>>()})
        };
        if args.text {
            value["word_boundaries"] = words.to_json();
        }
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    } else if reports.len() == 1 {
        print!("{}", reports[0].table());
    } else {
        let mut pooled = EvalReport::new();
        for r in &reports {
            pooled.merge(r);
        }
        println!("all seeds together:");
        print!("{}", pooled.table());
        println!();
        print!("{}", lpvox::lipsync::training::seed_summary(&reports));
    }
    if args.text {
        println!();
        print!("{}", words.table());
    }
    Ok(())
}
