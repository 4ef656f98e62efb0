//! The lip-sync path: analysis frames → phonetic script, mouth cues and face tracks.
//!
//! After Lewis, "Synchronized speech": every analysis frame is compared with reference
//! phonemes of thirteen classes (`hate hat hot heed head hit hoe hug hoot m s f sil`), the
//! per-frame results are decoded into a timed phonetic script, mapped to the nine
//! Rhubarb / Preston Blair mouth shapes (A–H, X) and timed for animation.
//!
//! Two classifiers share the same LPC analysis:
//! * the paper's nearest-template matcher on 32-point log LPC spectra ([`classify::classify_templates`]);
//! * the default: per-class diagonal Gaussian mixtures over LPC cepstra with deltas, log level
//!   and voicing error, with per-utterance cepstral mean normalisation
//!   ([`classify::classify_mixtures`]); one model for the thirteen classes, one over the nine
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

pub mod calibrate;
pub mod classes;
pub mod classify;
pub mod cues;
pub mod data;
pub mod decimate;
pub mod decode;
pub mod eval;
pub mod export;
pub mod features;
pub mod gmm;
pub mod noise;
pub mod references;
pub mod tracks;
pub mod train;

pub use classes::{PhonemeClass, Shape, ShapeSet};
pub use cues::Segment;
pub use references::ReferenceSet;
pub use tracks::FaceTracks;

use classify::{
    Candidates, FrameScores, classify_mixtures, classify_templates, shape_costs_from_classes,
};
use cues::{CueTiming, animation_costs, animation_frames, build_cues, frame_segments};
use decode::{ViterbiSettings, frame_decode, viterbi};
use references::DecoderSettings;

use crate::analysis::{Analysis, AnalysisConfig, Analyzer, Frame};
use crate::audio::Audio;
use crate::error::{Error, Result};

/// Which frame classifier to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClassifierKind {
    /// The mixture models when the reference set has them, else the templates.
    #[default]
    Auto,
    /// Per-class Gaussian mixtures over LPC cepstra.
    Mixture,
    /// The paper's nearest template.
    Template,
}

impl ClassifierKind {
    /// The name used on the command line and in output metadata.
    pub fn name(self) -> &'static str {
        match self {
            ClassifierKind::Auto => "auto",
            ClassifierKind::Mixture => "gmm",
            ClassifierKind::Template => "template",
        }
    }
}

/// How per-frame results become segments.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DecoderKind {
    /// Viterbi with a switching cost and a minimum segment length.
    #[default]
    Viterbi,
    /// The raw per-frame best (flickers; for inspection).
    Frame,
}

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
                self.anticipation_s,
                "expected 0-0.5 s",
            ));
        }
        Ok(())
    }

    /// The analysis settings for a run with `refs`: the set's own, at twice the animation
    /// rate (the paper's advice).
    pub fn analysis_for(&self, refs: &ReferenceSet) -> AnalysisConfig {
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
    let classifier = match (config.classifier, refs.has_models()) {
        (ClassifierKind::Auto, true) | (ClassifierKind::Mixture, true) => ClassifierKind::Mixture,
        (ClassifierKind::Auto, false) | (ClassifierKind::Template, _) => ClassifierKind::Template,
        (ClassifierKind::Mixture, false) => {
            return Err(Error::invalid(
                "classifier",
                "gmm",
                "this reference set has templates only (a calibration set): use --classifier template",
            ));
        }
    };
    let rate = analysis.frame_rate_hz;
    let (phoneme_scores, shape_costs, phoneme_dec, shape_dec): (
        FrameScores<PhonemeClass>,
        _,
        _,
        _,
    ) = match classifier {
        ClassifierKind::Mixture => {
            let pm = refs.phoneme_model.as_ref().expect("checked");
            let sm = refs.shape_model.as_ref().expect("checked");
            // Features a chunk at a time: the whole matrix is never held.
            let (ps, ss) = if sm.features == pm.features {
                classify::classify_mixture_pair(frames, rate, pm, sm)
            } else {
                (
                    classify_mixtures(frames, rate, pm),
                    classify_mixtures(frames, rate, sm),
                )
            };
            // Shape model columns in Shape order (missing shapes unavailable).
            let mut costs = decode::CostMatrix::zeros(frames.len(), Shape::ALL.len());
            for t in 0..frames.len() {
                let row = costs.row_mut(t);
                row.fill(classify::UNAVAILABLE);
                for (i, s) in ss.labels.iter().enumerate() {
                    row[s.index()] = ss.costs.row(t)[i];
                }
            }
            let mut ps = ps;
            classify::silence_by_level(
                &mut ps,
                &mut costs,
                &features::relative_level_db(frames),
                classify::SILENCE_BY_LEVEL_DB,
            );
            (ps, costs, pm.decoder, sm.decoder)
        }
        _ => {
            let ps = classify_templates(frames, &refs.templates);
            let costs = shape_costs_from_classes(&ps);
            (ps, costs, TEMPLATE_DECODER, TEMPLATE_DECODER)
        }
    };
    let phoneme_dec = config.phoneme_decoder.unwrap_or(phoneme_dec);
    let shape_dec = config.shape_decoder.unwrap_or(shape_dec);
    // The phonetic script, at the analysis rate.
    let phoneme_path = match config.decoder {
        DecoderKind::Viterbi => viterbi(&phoneme_scores.costs, &settings(&phoneme_dec, 1)),
        DecoderKind::Frame => frame_decode(&phoneme_scores.costs),
    };
    let phoneme_labels: Vec<PhonemeClass> = phoneme_path
        .iter()
        .map(|&i| phoneme_scores.labels[i])
        .collect();
    let phonemes = frame_segments(&phoneme_labels, frames, analysis.sample_rate_hz, duration_s);
    // Mouth shapes, decoded at the animation rate.
    let anim = animation_costs(
        &shape_costs,
        frames,
        analysis.sample_rate_hz,
        duration_s,
        config.fps,
    );
    let (shape_path, anticipation) = match config.decoder {
        DecoderKind::Viterbi => (
            viterbi(&anim, &settings(&shape_dec, config.min_hold_frames)),
            (config.anticipation_s * config.fps).round() as usize,
        ),
        DecoderKind::Frame => (frame_decode(&anim), 0),
    };
    let shape_labels: Vec<Shape> = shape_path.iter().map(|&i| Shape::ALL[i]).collect();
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
    let level = animation_levels(frames, analysis.sample_rate_hz, duration_s, config.fps);
    let tracks = tracks::face_tracks(&mouth_cues, &level, config.fps);
    let frames_out = frames
        .iter()
        .zip(&phoneme_scores.candidates)
        .map(|(f, c)| FrameResult {
            time_s: f.time_s,
            gain: f.gain,
            error: f.error,
            voiced: f.voiced,
            candidates: *c,
        })
        .collect();
    Ok(LipSyncResult {
        duration_s,
        sample_rate_hz: analysis.sample_rate_hz,
        frame_rate_hz: rate,
        fps: config.fps,
        classifier,
        shapes: config.shapes,
        frames: frames_out,
        phonemes,
        mouth_cues,
        tracks,
    })
}

/// Each animation frame's level in dB re the file's loud level (mean over its analysis frames).
fn animation_levels(frames: &[Frame], sample_rate_hz: u32, duration_s: f64, fps: f64) -> Vec<f64> {
    let level = features::relative_level_db(frames);
    let m = decode::CostMatrix {
        labels: 1,
        data: level,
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
    let at_rate = decimate::to_rate(audio, analysis_config.sample_rate_hz)?;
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
    let mut analyzer = Analyzer::new(analysis)?;
    let rate = analysis.sample_rate_hz;
    let (info, frames) = crate::analysis::analyze_file_with(
        path,
        &mut analyzer,
        |from| decimate::RateStream::new(from, rate),
        |info| Ok(Vec::with_capacity(info.frames)),
        |frames: &mut Vec<Frame>, mut frame, _, _| {
            // The lip-sync reads the predictor, not the reflection coefficients.
            frame.reflection = Vec::new();
            frames.push(frame);
            Ok(())
        },
    )?;
    let duration_s = info.input_samples as f64 / f64::from(info.input_sample_rate_hz);
    lipsync_frames(&frames, &analysis, duration_s, refs, config)
}
