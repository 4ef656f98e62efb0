//! The lip-sync path: analysis frames → phonetic script, mouth cues and face tracks.
//!
//! After Lewis, "Synchronized speech": every analysis frame is compared with reference
//! phonemes of thirteen classes (`hate hat hot heed head hit hoe hug hoot m s f sil`), the
//! per-frame results are decoded into a timed phonetic script, mapped to the nine
//! Rhubarb / Preston Blair mouth shapes (A–H, X) and timed for animation.
//!
//! Two classifiers share the same LPC analysis:
//! * the paper's nearest-template matcher on 32-point log LPC spectra (`classify::classify_templates`);
//! * the default: per-class diagonal Gaussian mixtures over LPC cepstra with deltas, log level
//!   and voicing error, with per-utterance cepstral mean normalisation
//!   (`classify::classify_features`); one model for the thirteen classes, one over the nine
//!   mouth shapes directly (so the half of the frames that are other phones — b d g k l n r t
//!   w… — are modelled too).
//!
//! ```no_run
//! use lpvox::lipsync::{LipSyncConfig, ReferenceSet, lipsync_audio};
//! let audio = lpvox::read_audio("speech.wav")?;
//! let result = lipsync_audio(&audio, ReferenceSet::builtin(), &LipSyncConfig::default())?;
//! for cue in &result.mouth_cues {
//!     println!("{:.2}\t{}", cue.start_s, cue.value);
//! }
//! # Ok::<(), lpvox::Error>(())
//! ```

pub(crate) mod align;
pub(crate) mod augment;
pub(crate) mod calibrate;
pub(crate) mod classes;
pub(crate) mod classify;
pub(crate) mod cues;
pub(crate) mod data;
pub(crate) mod decode;
pub(crate) mod envelope;
pub(crate) mod eval;
pub mod export;
pub(crate) mod features;
pub(crate) mod frames;
mod gemm;
pub(crate) mod gmm;
pub mod live;
pub(crate) mod net;
pub(crate) mod nettrain;
pub(crate) mod noise;
pub(crate) mod phones;
pub(crate) mod references;
pub(crate) mod text_eval;
mod text_mode;
pub(crate) mod tracks;
pub(crate) mod train;
pub mod training;
pub(crate) mod transcript;

pub use classes::{PhonemeClass, Shape, ShapeSet};
pub use cues::Segment;
pub use live::{LOOKAHEAD_MS_RANGE, LiveConfig, LiveFrame, LiveLipSync};
pub use net::NetDecoder;
pub use references::{DecoderSettings, ReferenceSet};
pub use text_mode::{
    TextLipSync, TextTiming, WordTiming, lipsync_file_with_text, lipsync_frames_with_text,
};
pub use tracks::FaceTracks;

use classify::{Candidates, FrameScores, shape_costs_from_classes};
use cues::{CueTiming, animation_costs, animation_frames, build_cues, frame_segments};
use decode::{ViterbiSettings, frame_decode, viterbi};
use frames::{FrameTable, FrameView};

use crate::analysis::{Analysis, AnalysisConfig, Analyzer, Frame};
use crate::audio::Audio;
use crate::error::{Error, Result};

/// Which frame classifier to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ClassifierKind {
    /// The network when the reference set has one, else the mixture models when it has them,
    /// else the templates
    #[default]
    Auto,
    /// The time-delay network over the 40 phones (the built-in set's)
    #[cfg_attr(feature = "cli", value(name = "net"))]
    Network,
    /// Per-class Gaussian mixtures over LPC cepstra
    #[cfg_attr(feature = "cli", value(name = "gmm"))]
    Mixture,
    /// The paper's nearest template (32-point log LPC spectra)
    Template,
}

crate::names::named_values!(ClassifierKind, "classifier", {
    Auto => "auto",
    Network => "net",
    Mixture => "gmm",
    Template => "template",
});

/// How per-frame results become segments.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum DecoderKind {
    /// Viterbi with a switching cost and a minimum segment length
    #[default]
    Viterbi,
    /// The raw per-frame best (flickers; for inspection)
    Frame,
}

crate::names::named_values!(DecoderKind, "decoder", {
    Viterbi => "viterbi",
    Frame => "frame",
});

/// Decoder settings of the template classifier, in units of spectral distance (the
/// templates carry none of their own). Leave-one-speaker-out on the shared speech, switch costs
/// 0.5–2 with minimum lengths 2–3 all score within a point of these.
pub const TEMPLATE_DECODER: DecoderSettings = DecoderSettings {
    acoustic_scale: 1.0,
    switch_cost: 1.0,
    min_frames: 3,
    prior_weight: 0.0,
};

/// Settings of a lip-sync run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LipSyncConfig {
    /// Animation frames per second (12–120); analysis runs at twice this by default.
    pub fps: f64,
    /// The classifier.
    pub classifier: ClassifierKind,
    /// The decoder.
    pub decoder: DecoderKind,
    /// Shapes allowed in the mouth cues.
    pub shapes: ShapeSet,
    /// Shortest mouth cue in animation frames (at least 2: no single-frame shapes).
    pub min_hold_frames: usize,
    /// How early closed shapes (A) start, seconds (rounded to animation frames).
    pub anticipation_s: f64,
    /// Override of the phoneme decoder's switching cost and minimum length.
    pub phoneme_decoder: Option<DecoderSettings>,
    /// Override of the mouth-shape decoder's switching cost and minimum length.
    pub shape_decoder: Option<DecoderSettings>,
}

impl Default for LipSyncConfig {
    fn default() -> Self {
        LipSyncConfig {
            fps: 30.0,
            classifier: ClassifierKind::Auto,
            decoder: DecoderKind::Viterbi,
            shapes: ShapeSet::default(),
            min_hold_frames: 2,
            anticipation_s: 1.0 / 30.0,
            phoneme_decoder: None,
            shape_decoder: None,
        }
    }
}

/// Animation rates accepted.
pub const FPS_RANGE: std::ops::RangeInclusive<f64> = 12.0..=120.0;

impl LipSyncConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if !(self.fps.is_finite() && FPS_RANGE.contains(&self.fps)) {
            return Err(Error::invalid(
                "fps",
                self.fps,
                "expected 12-120 animation frames per second",
            ));
        }
        if !(2..=100).contains(&self.min_hold_frames) {
            return Err(Error::invalid(
                "minimum hold",
                self.min_hold_frames,
                "expected 2-100 animation frames",
            ));
        }
        if !(self.anticipation_s.is_finite() && (0.0..=0.5).contains(&self.anticipation_s)) {
            return Err(Error::invalid(
                "anticipation",
                format!("{} ms", self.anticipation_s * 1000.0),
                "expected 0-500 ms",
            ));
        }
        for d in [self.phoneme_decoder, self.shape_decoder]
            .into_iter()
            .flatten()
        {
            d.validate()?;
        }
        Ok(())
    }

    /// The analysis settings for a run with `refs`: the set's own. A set with a network
    /// analyses at its own fixed frame rate whatever the animation rate; an older set without
    /// one, at twice the animation rate (the paper's advice).
    pub fn analysis_for(&self, refs: &ReferenceSet) -> AnalysisConfig {
        if refs.has_network() {
            return refs.analysis;
        }
        AnalysisConfig {
            frame_rate_hz: 2.0 * self.fps,
            window_ms: refs.analysis.window_ms,
            ..refs.analysis
        }
    }
}

/// One analysis frame of the result (the Fig. 5 script line).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameResult {
    /// Centre time, seconds.
    pub time_s: f64,
    /// LPC gain.
    pub gain: f64,
    /// Normalised prediction error.
    pub error: f64,
    /// Voicing decision.
    pub voiced: bool,
    /// Best and second-best class with distances.
    pub candidates: Candidates<PhonemeClass>,
}

/// Everything a lip-sync run produces.
#[derive(Clone, Debug, PartialEq)]
pub struct LipSyncResult {
    /// Duration of the input, seconds.
    pub duration_s: f64,
    /// Analysis sample rate, Hz.
    pub sample_rate_hz: u32,
    /// Analysis frames per second.
    pub frame_rate_hz: f64,
    /// Animation frames per second.
    pub fps: f64,
    /// The classifier that ran (never `Auto`).
    pub classifier: ClassifierKind,
    /// The shapes the cues were limited to.
    pub shapes: ShapeSet,
    /// Per analysis frame.
    pub frames: Vec<FrameResult>,
    /// The phonetic script: thirteen-class segments covering the file.
    pub phonemes: Vec<Segment<PhonemeClass>>,
    /// Mouth cues covering the file.
    pub mouth_cues: Vec<Segment<Shape>>,
    /// Face tracks, one value per animation frame.
    pub tracks: FaceTracks,
    /// The words and phones placed by the transcript mode (issue 11); `None` without text
    /// (and then every output is exactly the lip-sync's without text).
    pub text: Option<TextTiming>,
}

fn settings(d: &DecoderSettings, min_frames: usize) -> ViterbiSettings {
    ViterbiSettings {
        switch_cost: d.switch_cost,
        min_frames: d.min_frames.max(min_frames),
    }
}

/// Runs the lip-sync on analysis frames (made with `analysis`, of a file `duration_s` long).
pub fn lipsync_frames(
    frames: &[Frame],
    analysis: &AnalysisConfig,
    duration_s: f64,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
) -> Result<LipSyncResult> {
    let classified = classify_frames(&mut { frames }, analysis, duration_s, refs, config, None)?;
    Ok(decode_frames(
        frames, classified, analysis, duration_s, config,
    ))
}

/// What the classification of every frame leaves for the decoders.
struct Classified {
    classifier: ClassifierKind,
    /// Per analysis frame: the Fig. 5 candidates, the decoded class, the level re the loud level.
    candidates: Vec<Candidates<PhonemeClass>>,
    phonemes: Vec<PhonemeClass>,
    level_db: Vec<f64>,
    /// Mouth-shape costs per animation frame, in [`Shape`] order.
    anim: decode::CostMatrix,
    shape_decoder: DecoderSettings,
    /// A rest this short between other shapes becomes B (a stop closure), seconds.
    stop_closure_s: f64,
    /// Spans (start, end, seconds) that must show closed lips: a transcript's aligned M, B and
    /// P ([`cues::keep_closures`]); empty without text.
    closures: Vec<(f64, f64)>,
}

/// A decoder fed a frame of costs at a time.
enum PathDecoder {
    Viterbi(decode::ViterbiStream),
    Frame(Vec<usize>),
}

impl PathDecoder {
    fn new(kind: DecoderKind, labels: usize, frames: usize, settings: &ViterbiSettings) -> Self {
        match kind {
            DecoderKind::Viterbi => {
                PathDecoder::Viterbi(decode::ViterbiStream::new(labels, frames, settings))
            }
            DecoderKind::Frame => PathDecoder::Frame(Vec::with_capacity(frames)),
        }
    }

    fn push(&mut self, row: &[f64]) {
        match self {
            PathDecoder::Viterbi(v) => v.push(row),
            PathDecoder::Frame(path) => path.push(decode::argmin(row)),
        }
    }

    fn finish(self) -> Vec<usize> {
        match self {
            PathDecoder::Viterbi(v) => v.finish(),
            PathDecoder::Frame(path) => path,
        }
    }
}

/// The first half of [`lipsync_frames`]: every frame classified a chunk at a time, each chunk's
/// class scores handed straight to the phonetic-script decoder (the class score matrix is never
/// held) and its shape scores kept for the animation-rate decoder. The frames' coefficients
/// are released as the chunks pass ([`FrameView::release_coefficients_before`]).
///
/// With `posteriors`, the network's 40 phone log posteriors of every frame are appended to it
/// ([`phones::PHONES`] order, `frames × 40`; nothing for the other classifiers).
fn classify_frames<F: FrameView>(
    frames: &mut F,
    analysis: &AnalysisConfig,
    duration_s: f64,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
    mut posteriors: Option<&mut Vec<f32>>,
) -> Result<Classified> {
    config.validate()?;
    if analysis.sample_rate_hz != refs.analysis.sample_rate_hz {
        return Err(Error::invalid(
            "analysis rate",
            analysis.sample_rate_hz,
            format!(
                "the reference set was made at {} Hz; analyse at that rate or make references at this one (lpvox train --rate)",
                refs.analysis.sample_rate_hz
            ),
        ));
    }
    let classifier = match config.classifier {
        ClassifierKind::Auto if refs.has_network() => ClassifierKind::Network,
        ClassifierKind::Auto if refs.has_models() => ClassifierKind::Mixture,
        ClassifierKind::Auto => ClassifierKind::Template,
        ClassifierKind::Network if !refs.has_network() => {
            return Err(Error::invalid(
                "classifier",
                "net",
                "this reference set has no network: use --classifier gmm or template",
            ));
        }
        ClassifierKind::Mixture if !refs.has_models() => {
            return Err(Error::invalid(
                "classifier",
                "gmm",
                "this reference set has no Gaussian mixtures: use --classifier template",
            ));
        }
        other => other,
    };
    let n = frames.len();
    let rate = analysis.frame_rate_hz;
    let level_db = features::relative_level_db(&*frames);
    let mut candidates = Vec::with_capacity(n);
    // Shape costs go straight into the animation-rate sums, by each frame's hop.
    let hops: Vec<(usize, usize)> = (0..n)
        .map(|t| (frames.start_sample(t), frames.end_sample(t)))
        .collect();
    let mut anim = cues::AnimationCosts::new(
        Shape::ALL.len(),
        n,
        analysis.sample_rate_hz,
        duration_s,
        config.fps,
    );
    let mut pushed = 0usize;
    let mut push_shapes = |costs: &decode::CostMatrix| {
        for r in 0..costs.frames() {
            let (a, b) = hops[pushed];
            anim.push(a, b, costs.row(r));
            pushed += 1;
        }
    };
    let decoder_for = |labels: usize, d: DecoderSettings| {
        let d = config.phoneme_decoder.unwrap_or(d);
        PathDecoder::new(config.decoder, labels, n, &settings(&d, 1))
    };
    let chunk = classify::FEATURE_CHUNK_FRAMES;
    let mut stop_closure_s = 0.0;
    let (labels, phoneme_path, shape_decoder) = match classifier {
        ClassifierKind::Network => {
            let net = refs.network.as_ref().expect("checked");
            let d = net.decoder;
            d.validate()?;
            stop_closure_s = d.stop_closure_s;
            let class_decoder = DecoderSettings {
                acoustic_scale: 1.0,
                switch_cost: d.class_switch_cost,
                min_frames: d.class_min_frames,
                prior_weight: 0.0,
            };
            let mut decoder = decoder_for(PhonemeClass::ALL.len(), class_decoder);
            let gated = classify::silence_gate(
                &level_db,
                d.silence_gate_db,
                (d.silence_gate_s * rate).round() as usize,
            );
            classify::classify_network_chunks_with_posteriors(
                frames,
                &level_db,
                &gated,
                analysis.sample_rate_hz,
                net,
                chunk,
                |costs, cands, shapes| {
                    for t in 0..cands.len() {
                        decoder.push(costs.row(t));
                    }
                    candidates.extend_from_slice(cands);
                    push_shapes(shapes);
                },
                |lp| {
                    if let Some(out) = posteriors.as_deref_mut() {
                        out.extend_from_slice(lp);
                    }
                },
            );
            let shape_decoder = DecoderSettings {
                acoustic_scale: 1.0,
                switch_cost: d.shape_switch_cost,
                min_frames: 2,
                prior_weight: 0.0,
            };
            (PhonemeClass::ALL.to_vec(), decoder.finish(), shape_decoder)
        }
        ClassifierKind::Mixture => {
            let pm = refs.phoneme_model.as_ref().expect("checked");
            let sm = refs.shape_model.as_ref().expect("checked");
            let mut decoder = decoder_for(pm.classes.len(), pm.decoder);
            let mut on_classes = |first: usize, mut ps: FrameScores<PhonemeClass>| {
                let level = &level_db[first..first + ps.candidates.len()];
                classify::silence_classes_by_level(&mut ps, level, classify::SILENCE_BY_LEVEL_DB);
                for t in 0..ps.candidates.len() {
                    decoder.push(ps.costs.row(t));
                }
                candidates.extend_from_slice(&ps.candidates);
            };
            let mut on_shapes = |first: usize, ss: FrameScores<Shape>| {
                // Shape model columns in Shape order (missing shapes unavailable).
                let rows = ss.candidates.len();
                let mut costs = decode::CostMatrix::zeros(rows, Shape::ALL.len());
                for t in 0..rows {
                    let row = costs.row_mut(t);
                    row.fill(classify::UNAVAILABLE);
                    for (i, s) in ss.labels.iter().enumerate() {
                        row[s.index()] = ss.costs.row(t)[i];
                    }
                }
                let level = &level_db[first..first + rows];
                classify::silence_shapes_by_level(&mut costs, level, classify::SILENCE_BY_LEVEL_DB);
                push_shapes(&costs);
            };
            // Features a chunk at a time (the whole matrix is never held), and each chunk's
            // coefficients let go once no later chunk reads them.
            if sm.features == pm.features {
                features::cepstral_feature_chunks(
                    frames,
                    &level_db,
                    rate,
                    &pm.features,
                    chunk,
                    |first, rows| {
                        on_classes(first, classify::classify_features(rows, pm));
                        on_shapes(first, classify::classify_features(rows, sm));
                    },
                );
            } else {
                // The class pass keeps the coefficients for the shape pass.
                features::cepstral_feature_chunks(
                    &mut &*frames,
                    &level_db,
                    rate,
                    &pm.features,
                    chunk,
                    |first, rows| on_classes(first, classify::classify_features(rows, pm)),
                );
                features::cepstral_feature_chunks(
                    frames,
                    &level_db,
                    rate,
                    &sm.features,
                    chunk,
                    |first, rows| on_shapes(first, classify::classify_features(rows, sm)),
                );
            }
            let labels: Vec<PhonemeClass> = pm.classes.iter().map(|c| c.label).collect();
            (labels, decoder.finish(), sm.decoder)
        }
        _ => {
            let mut decoder = decoder_for(PhonemeClass::ALL.len(), TEMPLATE_DECODER);
            for first in (0..n).step_by(chunk) {
                let range = first..(first + chunk).min(n);
                let ps = classify::classify_template_range(
                    &*frames,
                    &refs.templates,
                    &level_db,
                    range.clone(),
                );
                for t in 0..ps.candidates.len() {
                    decoder.push(ps.costs.row(t));
                }
                candidates.extend_from_slice(&ps.candidates);
                push_shapes(&shape_costs_from_classes(&ps));
                frames.release_coefficients_before(range.end);
            }
            (
                PhonemeClass::ALL.to_vec(),
                decoder.finish(),
                TEMPLATE_DECODER,
            )
        }
    };
    Ok(Classified {
        classifier,
        candidates,
        phonemes: phoneme_path.iter().map(|&i| labels[i]).collect(),
        level_db,
        anim: anim.finish(),
        shape_decoder: config.shape_decoder.unwrap_or(shape_decoder),
        stop_closure_s,
        closures: Vec::new(),
    })
}

/// The second half of [`lipsync_frames`]: the phonetic script, the mouth shapes decoded at the
/// animation rate, the cues and tracks. Reads only the frames' timing and script values.
fn decode_frames<F: FrameView + ?Sized>(
    frames: &F,
    classified: Classified,
    analysis: &AnalysisConfig,
    duration_s: f64,
    config: &LipSyncConfig,
) -> LipSyncResult {
    let Classified {
        classifier,
        candidates,
        phonemes,
        level_db,
        anim,
        shape_decoder,
        stop_closure_s,
        closures,
    } = classified;
    let rate_hz = analysis.sample_rate_hz;
    // The phonetic script, at the analysis rate.
    let phonemes = frame_segments(&phonemes, frames, rate_hz, duration_s);
    // Mouth shapes, decoded at the animation rate.
    let (shape_path, anticipation) = match config.decoder {
        DecoderKind::Viterbi => (
            viterbi(&anim, &settings(&shape_decoder, config.min_hold_frames)),
            (config.anticipation_s * config.fps).round() as usize,
        ),
        DecoderKind::Frame => (frame_decode(&anim), 0),
    };
    drop(anim);
    let mut shape_labels: Vec<Shape> = shape_path.iter().map(|&i| Shape::ALL[i]).collect();
    if config.decoder == DecoderKind::Viterbi {
        let longest = (stop_closure_s * config.fps + 1e-9).floor() as usize;
        cues::stop_closures(&mut shape_labels, longest);
        cues::keep_closures(
            &mut shape_labels,
            &closures,
            config.fps,
            config.min_hold_frames,
        );
    }
    let mouth_cues = build_cues(
        &shape_labels,
        duration_s,
        &CueTiming {
            fps: config.fps,
            min_hold_frames: config.min_hold_frames,
            anticipation_frames: anticipation,
            shapes: config.shapes,
        },
    );
    let level = animation_levels(frames, level_db, rate_hz, duration_s, config.fps);
    let tracks = tracks::face_tracks(&mouth_cues, &level, config.fps);
    let frames_out = candidates
        .into_iter()
        .enumerate()
        .map(|(t, c)| FrameResult {
            time_s: frames.time_s(t),
            gain: frames.gain(t),
            error: frames.error(t),
            voiced: frames.voiced(t),
            candidates: c,
        })
        .collect();
    LipSyncResult {
        duration_s,
        sample_rate_hz: rate_hz,
        frame_rate_hz: analysis.frame_rate_hz,
        fps: config.fps,
        classifier,
        shapes: config.shapes,
        frames: frames_out,
        phonemes,
        mouth_cues,
        tracks,
        text: None,
    }
}

/// Each animation frame's level in dB re the file's loud level (mean over its analysis frames).
fn animation_levels<F: FrameView + ?Sized>(
    frames: &F,
    level_db: Vec<f64>,
    sample_rate_hz: u32,
    duration_s: f64,
    fps: f64,
) -> Vec<f64> {
    let m = decode::CostMatrix {
        labels: 1,
        data: level_db,
    };
    let count = animation_frames(duration_s, fps);
    let sums = animation_costs(&m, frames, sample_rate_hz, duration_s, fps);
    let ones = decode::CostMatrix {
        labels: 1,
        data: vec![1.0; frames.len()],
    };
    let weights = animation_costs(&ones, frames, sample_rate_hz, duration_s, fps);
    (0..count)
        .map(|j| sums.row(j)[0] / weights.row(j)[0].max(1e-12))
        .collect()
}

/// Runs the lip-sync on an [`Analysis`].
pub fn lipsync_analysis(
    analysis: &Analysis,
    duration_s: f64,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
) -> Result<LipSyncResult> {
    lipsync_frames(&analysis.frames, &analysis.config, duration_s, refs, config)
}

/// Analyses `audio` with the reference set's settings at twice the animation rate, then runs
/// the lip-sync.
pub fn lipsync_audio(
    audio: &Audio,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
) -> Result<LipSyncResult> {
    config.validate()?;
    let analysis_config = config.analysis_for(refs);
    let at_rate = crate::audio::resample(audio, analysis_config.sample_rate_hz)?;
    let analysis = Analyzer::new(analysis_config)?.analyze(&at_rate.samples);
    lipsync_analysis(&analysis, audio.duration_s(), refs, config)
}

/// Lip-sync of the file at `path`, analysed with `analysis` (see
/// [`LipSyncConfig::analysis_for`]) as a stream: decoded, brought to the analysis rate and
/// analysed a block at a time, keeping only what the lip-sync reads of each frame, so the whole
/// signal is never in memory. The result is that of [`lipsync_frames`] on the whole file's
/// analysis.
pub fn lipsync_file(
    path: &std::path::Path,
    analysis: AnalysisConfig,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
) -> Result<LipSyncResult> {
    config.validate()?;
    let (mut frames, duration_s) = stream_frames(path, &analysis, refs, config)?;
    let classified = classify_frames(&mut frames, &analysis, duration_s, refs, config, None)?;
    // The decoders read the frames' timing and script values only.
    frames.release_coefficients();
    Ok(decode_frames(
        &frames, classified, &analysis, duration_s, config,
    ))
}

/// Longest file read in one pass, seconds of audio by its header: the one pass keeps about 60
/// bytes a frame more until the end (22 MB an hour at 100 frames/s), so a longer file is read
/// twice, within the memory of the two passes (under 200 MB for 3 hours).
const ONE_PASS_MAX_S: f64 = 3600.0;

/// The streamed front end of [`lipsync_file`] (and of [`lipsync_file_with_text`]): the file
/// decoded, brought to the analysis rate and analysed a block at a time into a compact
/// [`FrameTable`] (the network's envelopes, not the coefficients, when the network runs), and
/// the file's duration in seconds.
fn stream_frames(
    path: &std::path::Path,
    analysis: &AnalysisConfig,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
) -> Result<(FrameTable, f64)> {
    let mut analyzer = Analyzer::new(*analysis)?;
    let rate = analysis.sample_rate_hz;
    // Only the network reads the frames: keep their envelopes, not their coefficients.
    let network = match config.classifier {
        ClassifierKind::Auto | ClassifierKind::Network => refs.network.as_ref(),
        _ => None,
    };
    // One pass for a file of up to an hour: the table takes each frame as it is analysed (it
    // reads no voicing on the way), and every frame's voicing and F0 once the file's loud
    // level is known. Longer files, and those whose header does not give a length, get two.
    let one_pass_max_frames = (ONE_PASS_MAX_S * analysis.frame_rate_hz) as usize;
    let (info, mut frames, decisions) = crate::analysis::analyze_file_deferred(
        path,
        &mut analyzer,
        one_pass_max_frames,
        |expected| {
            let table = match network {
                Some(net) => FrameTable::for_network(analysis.order, expected, &net.features, rate),
                None => FrameTable::with_capacity(analysis.order, expected),
            };
            // Its timing is the grid's: computed, not stored.
            Ok(table.with_grid(crate::analysis::FrameGrid::new(analysis), rate))
        },
        |frames: &mut FrameTable, hop| {
            frames.push(hop.frame);
            Ok(())
        },
    )?;
    if let Some(decisions) = decisions {
        frames.set_f0(&decisions.f0_hz);
    }
    let duration_s = info.input_samples as f64 / f64::from(info.input_sample_rate_hz);
    Ok((frames, duration_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every range a flag of `lpvox lipsync` has is checked by the library's configs, so an
    /// embedder gets the same one-line errors.
    #[test]
    fn the_configs_check_every_range() {
        assert!(LipSyncConfig::default().validate().is_ok());
        assert!(NetDecoder::default().validate().is_ok());
        let bad_configs = [
            LipSyncConfig {
                anticipation_s: 0.6,
                ..Default::default()
            },
            LipSyncConfig {
                phoneme_decoder: Some(DecoderSettings {
                    min_frames: 0,
                    ..Default::default()
                }),
                ..Default::default()
            },
            LipSyncConfig {
                shape_decoder: Some(DecoderSettings {
                    switch_cost: -1.0,
                    ..Default::default()
                }),
                ..Default::default()
            },
            LipSyncConfig {
                shape_decoder: Some(DecoderSettings {
                    acoustic_scale: f64::NAN,
                    ..Default::default()
                }),
                ..Default::default()
            },
        ];
        for c in bad_configs {
            let e = c.validate().expect_err("out of range");
            assert!(e.to_string().starts_with("invalid "), "{e}");
        }
        let bad_decoders = [
            NetDecoder {
                closure_bias: 21.0,
                ..Default::default()
            },
            NetDecoder {
                silence_gate_s: 6.0,
                ..Default::default()
            },
            NetDecoder {
                stop_closure_s: f64::INFINITY,
                ..Default::default()
            },
            NetDecoder {
                shape_prior_exponent: -3.0,
                ..Default::default()
            },
            NetDecoder {
                class_min_frames: 0,
                ..Default::default()
            },
        ];
        for d in bad_decoders {
            assert!(d.validate().is_err(), "{d:?}");
        }
        // A reference set carrying a bad decoder is refused when used, not obeyed.
        let mut refs = with_network();
        refs.network.as_mut().unwrap().decoder.silence_gate_db = 0.0;
        let frames = Analyzer::new(refs.analysis)
            .unwrap()
            .analyze(&vec![0.0f32; 1600])
            .frames;
        let e = lipsync_frames(&frames, &refs.analysis, 0.1, &refs, &Default::default())
            .expect_err("a 0 dB silence gate");
        assert!(e.to_string().contains("silence gate"), "{e}");
    }

    /// The built-in set with a network (its own, or an untrained one of the default shape when
    /// it has none): the streaming tests need every classifier.
    pub(super) fn with_network() -> ReferenceSet {
        let builtin = ReferenceSet::builtin();
        if builtin.has_network() {
            return builtin.clone();
        }
        use crate::lipsync::envelope::EnvelopeConfig;
        use crate::lipsync::nettrain::{NetSequence, NetTraining, train_network};
        let env = EnvelopeConfig::default();
        let frames = 64;
        let seqs = vec![NetSequence {
            features: (0..frames * env.dims())
                .map(|i| ((i * 7919) % 101) as f32 / 50.0 - 1.0)
                .collect(),
            labels: (0..frames).map(|t| (t % 40) as u8).collect(),
        }];
        let training = NetTraining {
            epochs: 1,
            ..NetTraining::default()
        };
        let net = train_network(&seqs, &env, &[0.0; 24], &training, Default::default()).unwrap();
        ReferenceSet {
            network: Some(net),
            analysis: crate::AnalysisConfig {
                high_pass_hz: 60.0,
                ..builtin.analysis
            },
            ..builtin.clone()
        }
    }

    /// The streamed front end (a compact frame table whose coefficients are released block by
    /// block as the chunks are classified; in unit tests 16-frame chunks and 48-frame blocks,
    /// so this file spans several of each) gives the result of the whole-file analysis, for
    /// both classifiers and both decoders.
    #[test]
    fn lipsync_file_equals_the_whole_file_lipsync() {
        let path = std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/samples/slt-fox-16k-s16.wav"
        ));
        let audio = crate::read_audio(path).unwrap();
        let refs = &with_network();
        for classifier in [
            ClassifierKind::Auto,
            ClassifierKind::Mixture,
            ClassifierKind::Template,
        ] {
            for decoder in [DecoderKind::Viterbi, DecoderKind::Frame] {
                let config = LipSyncConfig {
                    classifier,
                    decoder,
                    ..LipSyncConfig::default()
                };
                let whole = lipsync_audio(&audio, refs, &config).unwrap();
                let streamed =
                    lipsync_file(path, config.analysis_for(refs), refs, &config).unwrap();
                assert!(whole.frames.len() > 150, "{} frames", whole.frames.len());
                assert_eq!(streamed, whole, "{classifier:?} {decoder:?}");
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(24))]
        /// For any short file — silence, tones, noise bursts, clipped or near-silent, of any
        /// length down to a few samples — the streamed lip-sync is the whole-file one (the
        /// unit-test chunk and block sizes make even these span several).
        #[test]
        fn the_streamed_lipsync_is_the_whole_file_lipsync_for_any_file(
            len in 1usize..40_000,
            pieces in proptest::collection::vec((0u8..4, 0.0f64..1.0, 50.0f64..3000.0), 1..6),
            classifier in 0usize..3,
            frame_decoder in proptest::bool::ANY,
            seed in proptest::prelude::any::<u64>(),
        ) {
            use rand::{RngExt, SeedableRng};
            let rate = 16_000;
            let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
            let piece_len = len.div_ceil(pieces.len());
            let samples: Vec<f64> = (0..len)
                .map(|i| {
                    let (kind, amplitude, hz) = pieces[i / piece_len];
                    let phase = std::f64::consts::TAU * hz * i as f64 / f64::from(rate);
                    match kind {
                        0 => 0.0,
                        1 => amplitude * phase.sin(),
                        2 => amplitude * (rng.random::<f64>() * 2.0 - 1.0),
                        _ => (4.0 * amplitude * phase.sin()).clamp(-1.0, 1.0),
                    }
                })
                .collect();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("x.wav");
            crate::audio::write_wav(&path, &samples, rate, crate::audio::WavFormat::Pcm16).unwrap();
            let audio = crate::read_audio(&path).unwrap();
            let refs = &with_network();
            let config = LipSyncConfig {
                classifier: [ClassifierKind::Network, ClassifierKind::Mixture, ClassifierKind::Template][classifier],
                decoder: if frame_decoder { DecoderKind::Frame } else { DecoderKind::Viterbi },
                ..LipSyncConfig::default()
            };
            let whole = lipsync_audio(&audio, refs, &config);
            let streamed = lipsync_file(&path, config.analysis_for(refs), refs, &config);
            let whole = whole.map_err(|e| e.to_string());
            proptest::prop_assert!(whole.is_ok(), "{:?}", whole);
            proptest::prop_assert_eq!(streamed.map_err(|e| e.to_string()), whole);
        }
    }
}
