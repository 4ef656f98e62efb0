//! Calibration for one speaker (Lewis, "Synchronized speech"; as uLipSync does): a recording
//! of the calibration words said in order with a pause after each is cut into its words by
//! energy, the steady middle of each word gives that class's templates, and the pauses give
//! silence templates.
//!
//! The words ([`CALIBRATION_WORDS`]): *hate hat hot heed head hit hoe hug hoot*, then a held
//! *mmm*, *sss* and *fff* — twelve items, each followed by a pause of about half a second.

use super::classes::PhonemeClass;
use super::features::{SPECTRUM_POINTS, log_spectra, relative_level_db};
use super::gmm::kmeans;
use super::references::{
    ClassTemplates, FORMAT_TAG, FORMAT_VERSION, ReferenceSet, TemplateSet, TrainingInfo,
};
use crate::analysis::{Analysis, Frame};
use crate::error::{Error, Result};

/// The calibration items in the order they are said, with the class each one calibrates.
pub const CALIBRATION_WORDS: [(&str, PhonemeClass); 12] = [
    ("hate", PhonemeClass::Hate),
    ("hat", PhonemeClass::Hat),
    ("hot", PhonemeClass::Hot),
    ("heed", PhonemeClass::Heed),
    ("head", PhonemeClass::Head),
    ("hit", PhonemeClass::Hit),
    ("hoe", PhonemeClass::Hoe),
    ("hug", PhonemeClass::Hug),
    ("hoot", PhonemeClass::Hoot),
    ("mmm", PhonemeClass::M),
    ("sss", PhonemeClass::S),
    ("fff", PhonemeClass::F),
];

/// Settings of [`calibrate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationConfig {
    /// A frame is part of a word when its level is this far above the recording's noise
    /// floor (its 10th-percentile frame level), dB.
    pub above_floor_db: f64,
    /// ... and no more than this far below its loud level, dB.
    pub below_loud_db: f64,
    /// Gaps shorter than this inside a word are bridged, seconds.
    pub bridge_s: f64,
    /// Words shorter than this are dropped as clicks, seconds.
    pub min_word_s: f64,
    /// The share of a word's frames (centred) taken as its steady part.
    pub steady_fraction: f64,
    /// Templates per class.
    pub templates_per_class: usize,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            above_floor_db: 15.0,
            below_loud_db: 45.0,
            bridge_s: 0.12,
            min_word_s: 0.08,
            steady_fraction: 0.5,
            templates_per_class: 3,
        }
    }
}

/// A word found in the recording: its frames `[first, end)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WordSpan {
    /// First frame.
    pub first: usize,
    /// One past the last frame.
    pub end: usize,
}

/// Cuts a recording's frames into words by energy: runs of frames above the threshold, short
/// gaps bridged, short runs dropped.
pub fn segment_words(
    frames: &[Frame],
    frame_rate_hz: f64,
    config: &CalibrationConfig,
) -> Vec<WordSpan> {
    let level = relative_level_db(frames);
    if level.is_empty() {
        return Vec::new();
    }
    let mut sorted = level.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = sorted[(sorted.len() - 1) / 10];
    let threshold = (floor + config.above_floor_db).max(-config.below_loud_db);
    let mut spans: Vec<WordSpan> = Vec::new();
    let bridge = (config.bridge_s * frame_rate_hz).round() as usize;
    for (t, &l) in level.iter().enumerate() {
        if l <= threshold {
            continue;
        }
        match spans.last_mut() {
            Some(s) if t - s.end <= bridge => s.end = t + 1,
            _ => spans.push(WordSpan {
                first: t,
                end: t + 1,
            }),
        }
    }
    let min = (config.min_word_s * frame_rate_hz).round() as usize;
    spans.retain(|s| s.end - s.first >= min.max(1));
    spans
}

/// The steady frames of a word: the central `fraction` of its frames of the right kind
/// (voiced for vowels and m, unvoiced for s and f; all frames if too few are of that kind).
fn steady_frames(
    frames: &[Frame],
    span: WordSpan,
    class: PhonemeClass,
    fraction: f64,
) -> Vec<usize> {
    let want_voiced = !matches!(class, PhonemeClass::S | PhonemeClass::F);
    let mut kind: Vec<usize> = (span.first..span.end)
        .filter(|&t| frames[t].voiced == want_voiced)
        .collect();
    if kind.len() < 4 {
        kind = (span.first..span.end).collect();
    }
    let keep = ((kind.len() as f64 * fraction).round() as usize).clamp(1, kind.len());
    let skip = (kind.len() - keep) / 2;
    kind[skip..skip + keep].to_vec()
}

/// Makes a template reference set from a calibration recording's analysis.
pub fn calibrate(
    analysis: &Analysis,
    source: &str,
    config: &CalibrationConfig,
) -> Result<ReferenceSet> {
    let frames = &analysis.frames;
    let rate = analysis.config.frame_rate_hz;
    let words = segment_words(frames, rate, config);
    if words.len() != CALIBRATION_WORDS.len() {
        let list: Vec<&str> = CALIBRATION_WORDS.iter().map(|w| w.0).collect();
        return Err(Error::invalid(
            "calibration recording",
            format!("{source} ({} words found)", words.len()),
            format!(
                "expected the {} calibration items in order with a pause after each: {}",
                CALIBRATION_WORDS.len(),
                list.join(" ")
            ),
        ));
    }
    let spectra = log_spectra(frames.as_slice());
    let mut classes = Vec::new();
    for (span, &(_, class)) in words.iter().zip(&CALIBRATION_WORDS) {
        let chosen = steady_frames(frames, *span, class, config.steady_fraction);
        classes.push(ClassTemplates {
            class,
            templates: templates_of(
                &spectra.data,
                &chosen,
                config.templates_per_class,
                class.index() as u64,
            ),
        });
    }
    // Silence: the frames outside every word, away from the word edges.
    let margin = (0.05 * rate).round() as usize;
    let pause: Vec<usize> = (0..frames.len())
        .filter(|&t| {
            words
                .iter()
                .all(|w| t + margin < w.first || t >= w.end + margin)
        })
        .collect();
    if pause.len() >= 2 {
        classes.push(ClassTemplates {
            class: PhonemeClass::Sil,
            templates: templates_of(&spectra.data, &pause, 2, 99),
        });
    }
    let level = relative_level_db(frames.as_slice());
    let mut sorted = level.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = sorted[(sorted.len() - 1) / 10];
    let threshold = (floor + config.above_floor_db).max(-config.below_loud_db);
    let set = ReferenceSet {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        description: format!(
            "calibration of {source}: templates from the steady parts of {}",
            CALIBRATION_WORDS.map(|w| w.0).join(" ")
        ),
        analysis: analysis.config,
        templates: TemplateSet {
            points: SPECTRUM_POINTS,
            spectrum: "logShape".into(),
            // The level rule: below the word threshold is silence.
            silence_db: (-threshold).max(1.0),
            classes,
        },
        phoneme_model: None,
        shape_model: None,
        network: None,
        training: Some(TrainingInfo {
            data: vec![source.to_owned()],
            speakers: vec![],
            utterances: 1,
            frames: frames.len(),
            seconds: (analysis.duration_s() * 1000.0).round() / 1000.0,
        }),
    };
    set.validate().map_err(|reason| Error::Parse {
        path: source.into(),
        reason,
    })?;
    Ok(set)
}

/// The phone each calibration item holds in its steady part (the vowel of the word; the held
/// consonant).
pub const CALIBRATION_PHONES: [&str; 12] = [
    "EY", "AE", "AA", "IY", "EH", "IH", "OW", "AH", "UW", "M", "S", "F",
];

/// Frame labels of a calibration recording for adapting the network: each item's steady
/// frames its phone, the pauses (away from the items) `sil`, every other frame `spn` (not
/// trained on).
pub fn word_labels(
    frames: &[Frame],
    words: &[WordSpan],
    frame_rate_hz: f64,
    config: &CalibrationConfig,
) -> Vec<String> {
    let mut labels = vec!["spn".to_owned(); frames.len()];
    let margin = (0.05 * frame_rate_hz).round() as usize;
    for (t, l) in labels.iter_mut().enumerate() {
        if words
            .iter()
            .all(|w| t + margin < w.first || t >= w.end + margin)
        {
            *l = "sil".to_owned();
        }
    }
    for (span, (&(_, class), phone)) in words
        .iter()
        .zip(CALIBRATION_WORDS.iter().zip(CALIBRATION_PHONES))
    {
        for t in steady_frames(frames, *span, class, config.steady_fraction) {
            labels[t] = phone.to_owned();
        }
    }
    labels
}

/// A calibration for a set with a network: `base` with its network adapted to the speaker
/// (see [`super::train::adapt_network`]) on the calibration items and pauses
/// (`word_labels`), and the speaker's own templates from `calibrate` in place of the
/// base set's; the mixtures are left out (they are not adapted).
pub fn calibrate_network(
    analysis: &Analysis,
    source: &str,
    config: &CalibrationConfig,
    base: &ReferenceSet,
    adaptation: &super::train::Adaptation,
) -> Result<ReferenceSet> {
    let templates = calibrate(analysis, source, config)?;
    let Some(net) = &base.network else {
        return Ok(templates);
    };
    let rate = analysis.config.frame_rate_hz;
    let words = segment_words(&analysis.frames, rate, config);
    let phones = word_labels(&analysis.frames, &words, rate, config);
    let prepared = super::train::PreparedUtterance {
        utterance: super::data::Utterance {
            id: source.to_owned(),
            speaker: String::new(),
            set: String::new(),
            sex: String::new(),
            wav: source.into(),
            phones: Vec::new(),
        },
        duration_s: analysis.duration_s(),
        analysis: analysis.config,
        frames: analysis.frames.clone(),
        phones,
    };
    let adapted = super::train::adapt_network(net, &[&prepared], adaptation)?;
    let set = ReferenceSet {
        description: format!(
            "{}; the built-in network adapted to the speaker on the same items",
            templates.description
        ),
        network: Some(adapted),
        ..templates
    };
    set.validate().map_err(|reason| Error::Parse {
        path: source.into(),
        reason,
    })?;
    Ok(set)
}

/// Up to `k` templates from the chosen rows of the spectra: k-means centroids.
fn templates_of(spectra: &[f64], rows: &[usize], k: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut data = Vec::with_capacity(rows.len() * SPECTRUM_POINTS);
    for &t in rows {
        data.extend_from_slice(&spectra[t * SPECTRUM_POINTS..(t + 1) * SPECTRUM_POINTS]);
    }
    kmeans(&data, SPECTRUM_POINTS, k.min(rows.len()).max(1), 20, seed).0
}
