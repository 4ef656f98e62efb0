//! Training a reference set from labelled speech (`lpvox train`): the paper's templates by
//! k-means over each class's steady frames, per-class diagonal Gaussian mixtures over the
//! cepstral features for the thirteen classes and for the nine mouth shapes, and the network
//! over the 40 phones ([`super::nettrain`]).
//!
//! Everything is deterministic (seeded k-means++ and network training, frames in file order,
//! augmented copies seeded by each recording's name), so the built-in set is reproducible from
//! the same data with the same command.

use std::collections::BTreeSet;

use super::augment::{AugmentKinds, Augmentation};
use super::classes::{PhonemeClass, Shape};
use super::data::Utterance;
use super::envelope::{EnvelopeConfig, EnvelopeExtractor, envelope_features};
use super::features::{
    FeatureConfig, FeatureMatrix, SPECTRUM_POINTS, cepstral_features, log_spectra,
    relative_level_db,
};
use super::gmm::{GmmTraining, kmeans, train_gmm};
use super::net::NetDecoder;
use super::nettrain::{IGNORE, NetSequence, NetTraining, SplitMix64, train_network_with};
use super::phones::phone_index;
use super::references::{
    ClassModel, ClassTemplates, DecoderSettings, FORMAT_TAG, FORMAT_VERSION, MixtureModel,
    ReferenceSet, TemplateSet, TrainingInfo,
};
use crate::analysis::{AnalysisConfig, Analyzer, Frame};
use crate::audio::{Audio, read_audio};
use crate::error::{Error, Result};

/// Settings of [`train`]. The defaults are the built-in set's (measured leave-one-speaker-out
/// on the shared speech; see the README, "Lip-sync").
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingConfig {
    /// Analysis settings the references are made with.
    pub analysis: AnalysisConfig,
    /// Features of the mixture models.
    pub features: FeatureConfig,
    /// Templates per class (k of the k-means).
    pub templates_per_class: usize,
    /// Mixture training.
    pub gmm: GmmTraining,
    /// Most frames used per class (evenly subsampled beyond that).
    pub max_frames_per_class: usize,
    /// Level rule of the template classifier, dB below the loud level.
    pub silence_db: f64,
    /// Decoder settings stored with the phoneme model (analysis-rate frames).
    pub phoneme_decoder: DecoderSettings,
    /// Decoder settings stored with the shape model (animation-rate frames).
    pub shape_decoder: DecoderSettings,
    /// Augmented copies of every training file ([`prepare_augmented`]).
    pub augment: usize,
    /// The transforms the copies may use.
    pub augment_kinds: AugmentKinds,
    /// Train the Gaussian mixtures.
    pub mixtures: bool,
    /// Features of the network.
    pub envelope: EnvelopeConfig,
    /// Network training, if a network is trained.
    pub network: Option<NetTraining>,
    /// Decoder settings stored with the network.
    pub net_decoder: NetDecoder,
    /// Report each epoch's loss on standard error.
    pub verbose: bool,
    /// Free text stored in the set.
    pub description: String,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        TrainingConfig {
            analysis: default_analysis(),
            features: FeatureConfig::default(),
            templates_per_class: 4,
            gmm: GmmTraining::default(),
            max_frames_per_class: 30_000,
            silence_db: 30.0,
            phoneme_decoder: DecoderSettings {
                acoustic_scale: 0.3,
                switch_cost: 3.0,
                min_frames: 3,
                prior_weight: 1.0,
            },
            // Half-weight priors: the majority shape B (38% of frames) wins less by default.
            shape_decoder: DecoderSettings {
                acoustic_scale: 0.3,
                switch_cost: 3.0,
                min_frames: 2,
                prior_weight: 0.5,
            },
            augment: 4,
            augment_kinds: AugmentKinds::ALL,
            mixtures: true,
            envelope: EnvelopeConfig::default(),
            network: Some(NetTraining::default()),
            net_decoder: NetDecoder::default(),
            verbose: false,
            description: String::new(),
        }
    }
}

/// The front end's high-pass: below the lowest voice's F0 (the analysis searches from 77 Hz),
/// above wind and handling rumble.
pub const DEFAULT_HIGH_PASS_HZ: f64 = 60.0;

/// The analysis settings lip-sync references are made with by default: 16 kHz (the envelope
/// sees the fricative noise up to 8 kHz), order 20 (P = fs / 1000 + 4), at a fixed
/// 100 frames/s with a 25 ms window, whatever the animation rate.
pub fn default_analysis() -> AnalysisConfig {
    AnalysisConfig {
        frame_rate_hz: 100.0,
        window_ms: Some(25.0),
        high_pass_hz: DEFAULT_HIGH_PASS_HZ,
        ..AnalysisConfig::for_rate(16_000)
    }
}

/// One utterance analysed and labelled frame by frame, ready for training or scoring.
#[derive(Clone, Debug)]
pub struct PreparedUtterance {
    /// The labelled recording.
    pub utterance: Utterance,
    /// Duration of the recording, seconds.
    pub duration_s: f64,
    /// The analysis settings used.
    pub analysis: AnalysisConfig,
    /// Analysis frames.
    pub frames: Vec<Frame>,
    /// The phone at each frame's centre, normalised (see `super::classes::normalise_phone`).
    pub phones: Vec<String>,
}

impl PreparedUtterance {
    /// Reads and analyses `utterance` with `analyzer`.
    pub fn prepare(utterance: &Utterance, analyzer: &mut Analyzer) -> Result<Self> {
        let audio = read_audio(&utterance.wav)?;
        Self::from_audio(utterance, &audio, analyzer)
    }

    /// Analyses `audio` as the recording of `utterance` (see [`PreparedUtterance::prepare`]).
    pub fn from_audio(
        utterance: &Utterance,
        audio: &Audio,
        analyzer: &mut Analyzer,
    ) -> Result<Self> {
        let at_rate = crate::audio::resample(audio, analyzer.config().sample_rate_hz)?;
        Ok(Self::from_analysis_rate(
            utterance,
            &at_rate,
            audio.duration_s(),
            analyzer,
        ))
    }

    /// Analyses `at_rate` (already at the analysis rate) as the recording of `utterance`.
    fn from_analysis_rate(
        utterance: &Utterance,
        at_rate: &Audio,
        duration_s: f64,
        analyzer: &mut Analyzer,
    ) -> Self {
        let mut analysis = analyzer.analyze(&at_rate.samples);
        let phones = analysis
            .frames
            .iter()
            .map(|f| super::classes::normalise_phone(utterance.phone_at(f.time_s)))
            .collect();
        // The lip-sync never reads the reflection coefficients.
        for f in &mut analysis.frames {
            f.reflection = Vec::new();
        }
        PreparedUtterance {
            utterance: utterance.clone(),
            duration_s,
            analysis: analysis.config,
            frames: analysis.frames,
            phones,
        }
    }
}

/// A seed from a recording's folder and name (FNV-1a), so its copies do not depend on which
/// other recordings are read with it.
pub fn name_seed(u: &Utterance) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in u.set.bytes().chain([b'/']).chain(u.id.bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Reads every utterance and analyses it plus `copies` augmented copies of it
/// (`Augmentation::random` over `kinds`, seeded by the recording's name); the analysis's
/// input high-pass comes after the transforms, as a recording is heard.
pub fn prepare_augmented(
    utterances: &[Utterance],
    analysis: AnalysisConfig,
    copies: usize,
    kinds: &AugmentKinds,
) -> Result<Vec<PreparedUtterance>> {
    let mut analyzer = Analyzer::new(analysis)?;
    let mut out = Vec::new();
    let rate = analysis.sample_rate_hz;
    for u in utterances {
        let audio = read_audio(&u.wav)?;
        let at_rate = crate::audio::resample(&audio, rate)?;
        out.push(PreparedUtterance::from_analysis_rate(
            u,
            &at_rate,
            audio.duration_s(),
            &mut analyzer,
        ));
        let mut rng = SplitMix64(name_seed(u));
        for _ in 0..copies {
            let aug = Augmentation::random(kinds, &mut rng);
            let (copy, labels) = aug.apply(&at_rate, u)?;
            let seconds = copy.duration_s();
            out.push(PreparedUtterance::from_analysis_rate(
                &labels,
                &copy,
                seconds,
                &mut analyzer,
            ));
        }
    }
    Ok(out)
}

/// Reads and analyses every utterance.
pub fn prepare_all(
    utterances: &[Utterance],
    analysis: AnalysisConfig,
) -> Result<Vec<PreparedUtterance>> {
    let mut analyzer = Analyzer::new(analysis)?;
    utterances
        .iter()
        .map(|u| PreparedUtterance::prepare(u, &mut analyzer))
        .collect()
}

/// Evenly keeps at most `cap` of `rows` (each `dims` long).
fn subsample(data: Vec<f64>, dims: usize, cap: usize) -> Vec<f64> {
    let n = data.len() / dims;
    if n <= cap {
        return data;
    }
    let mut out = Vec::with_capacity(cap * dims);
    for i in 0..cap {
        let src = i * n / cap;
        out.extend_from_slice(&data[src * dims..(src + 1) * dims]);
    }
    out
}

/// Trains a complete reference set on `utterances` (already prepared with `config.analysis`).
pub fn train(
    utterances: &[&PreparedUtterance],
    config: &TrainingConfig,
    data_names: &[String],
) -> Result<ReferenceSet> {
    if utterances.is_empty() {
        return Err(Error::invalid(
            "training data",
            0,
            "expected at least one labelled utterance",
        ));
    }
    config.features.validate()?;
    let rate = config.analysis.frame_rate_hz;
    let nclass = PhonemeClass::ALL.len();
    let nshape = Shape::ALL.len();
    let dims = config.features.dims();
    let mut spectra_by_class: Vec<Vec<f64>> = vec![Vec::new(); nclass];
    let mut feats_by_class: Vec<Vec<f64>> = vec![Vec::new(); nclass];
    let mut feats_by_shape: Vec<Vec<f64>> = vec![Vec::new(); nshape];
    let mut class_counts = vec![0usize; nclass];
    let mut shape_counts = vec![0usize; nshape];
    let mut frames_total = 0usize;
    let mut seconds = 0.0;
    let mut speakers = BTreeSet::new();
    // Noisy copies share their utterance's id: count each recording once.
    let mut recordings = BTreeSet::new();
    for u in utterances {
        if u.analysis != config.analysis {
            return Err(Error::invalid(
                "training analysis",
                u.utterance.id.clone(),
                "every utterance must be analysed with the training settings",
            ));
        }
        speakers.insert(u.utterance.speaker.clone());
        if recordings.insert((u.utterance.set.clone(), u.utterance.id.clone())) {
            seconds += u.duration_s;
        }
        frames_total += u.frames.len();
        let spectra: FeatureMatrix = log_spectra(u.frames.as_slice());
        let feats = cepstral_features(u.frames.as_slice(), rate, &config.features);
        let level = relative_level_db(u.frames.as_slice());
        for (t, &frame_level) in level.iter().enumerate() {
            let phone = u.phones[t].as_str();
            let shape = Shape::from_arpabet(phone);
            shape_counts[shape.index()] += 1;
            feats_by_shape[shape.index()].extend_from_slice(feats.row(t));
            let Some(class) = PhonemeClass::from_arpabet(phone) else {
                continue;
            };
            class_counts[class.index()] += 1;
            feats_by_class[class.index()].extend_from_slice(feats.row(t));
            // Templates from steady frames: the same label on both neighbours, and (except
            // for silence) above the silence level.
            let steady = t > 0
                && t + 1 < u.frames.len()
                && u.phones[t - 1] == phone
                && u.phones[t + 1] == phone;
            let audible = class == PhonemeClass::Sil || frame_level > -config.silence_db;
            if steady && audible {
                spectra_by_class[class.index()].extend_from_slice(spectra.row(t));
            }
        }
    }
    let mut templates = Vec::new();
    for class in PhonemeClass::ALL {
        let data = subsample(
            std::mem::take(&mut spectra_by_class[class.index()]),
            SPECTRUM_POINTS,
            config.max_frames_per_class,
        );
        if data.is_empty() {
            continue;
        }
        let (centroids, _) = kmeans(
            &data,
            SPECTRUM_POINTS,
            config.templates_per_class,
            25,
            config.gmm.seed + class.index() as u64,
        );
        templates.push(ClassTemplates {
            class,
            templates: centroids,
        });
    }
    let mixture = |data: Vec<f64>, seed: u64| -> Result<Option<super::gmm::DiagonalGmm>> {
        let data = subsample(data, dims, config.max_frames_per_class);
        if data.len() / dims < 2 {
            return Ok(None);
        }
        let settings = GmmTraining { seed, ..config.gmm };
        train_gmm(&data, dims, &settings).map(Some)
    };
    if !config.mixtures {
        feats_by_class.iter_mut().for_each(Vec::clear);
        feats_by_shape.iter_mut().for_each(Vec::clear);
    }
    let phoneme_classes = class_models(
        &PhonemeClass::ALL,
        PhonemeClass::index,
        &mut feats_by_class,
        &class_counts,
        config.gmm.seed + 100,
        &mixture,
    )?;
    let shape_classes = class_models(
        &Shape::ALL,
        Shape::index,
        &mut feats_by_shape,
        &shape_counts,
        config.gmm.seed + 200,
        &mixture,
    )?;
    let network = match &config.network {
        Some(net) => Some(train_net(utterances, config, net)?),
        None => None,
    };
    let set = ReferenceSet {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        description: config.description.clone(),
        analysis: config.analysis,
        templates: TemplateSet {
            points: SPECTRUM_POINTS,
            spectrum: "logShape".into(),
            silence_db: config.silence_db,
            classes: templates,
        },
        phoneme_model: (phoneme_classes.len() >= 2).then_some(MixtureModel {
            features: config.features,
            decoder: config.phoneme_decoder,
            classes: phoneme_classes,
        }),
        shape_model: (shape_classes.len() >= 2).then_some(MixtureModel {
            features: config.features,
            decoder: config.shape_decoder,
            classes: shape_classes,
        }),
        network,
        training: Some(TrainingInfo {
            data: data_names.to_vec(),
            speakers: speakers.into_iter().collect(),
            utterances: recordings.len(),
            frames: frames_total,
            seconds: (seconds * 1000.0).round() / 1000.0,
        }),
    };
    set.validate().map_err(|reason| Error::Parse {
        path: "<trained reference set>".into(),
        reason,
    })?;
    Ok(set)
}

/// One mixture per label that has frames (`feats[index(label)]`, taken), seeded `seed +
/// index`, with its share of the frames `counts` as prior: the class and the shape models.
fn class_models<L: Copy>(
    labels: &[L],
    index: fn(L) -> usize,
    feats: &mut [Vec<f64>],
    counts: &[usize],
    seed: u64,
    mixture: &dyn Fn(Vec<f64>, u64) -> Result<Option<super::gmm::DiagonalGmm>>,
) -> Result<Vec<ClassModel<L>>> {
    let total: usize = counts.iter().sum();
    let mut models = Vec::new();
    for &label in labels {
        let i = index(label);
        if let Some(m) = mixture(std::mem::take(&mut feats[i]), seed + i as u64)? {
            models.push(ClassModel {
                label,
                prior: counts[i] as f64 / total as f64,
                mixture: m,
            });
        }
    }
    Ok(models)
}

/// The network's training data: the band prior (the mean of the mel bands over every speech
/// frame of `utterances`) and each utterance's features and phone labels.
pub fn network_sequences(
    utterances: &[&PreparedUtterance],
    envelope: &EnvelopeConfig,
) -> (Vec<f64>, Vec<NetSequence>) {
    let bands = envelope.mel_bands;
    let mut sum = vec![0.0f64; bands];
    let mut n = 0usize;
    let mut mel = vec![0.0f32; bands];
    if let Some(first) = utterances.first() {
        let mut x = EnvelopeExtractor::new(envelope, first.analysis.sample_rate_hz);
        for u in utterances {
            let level = relative_level_db(u.frames.as_slice());
            for (t, &l) in level.iter().enumerate() {
                if l > -envelope.speech_floor_db {
                    x.mel_f32(&u.frames[t].coefficients, &mut mel);
                    for (s, m) in sum.iter_mut().zip(&mel) {
                        *s += f64::from(*m);
                    }
                    n += 1;
                }
            }
        }
    }
    let prior: Vec<f64> = sum.iter().map(|s| s / n.max(1) as f64).collect();
    let seqs = utterances
        .iter()
        .map(|u| NetSequence {
            features: envelope_features(
                u.frames.as_slice(),
                u.analysis.sample_rate_hz,
                envelope,
                &prior,
            ),
            labels: u
                .phones
                .iter()
                .map(|p| phone_index(p).map_or(IGNORE, |i| i as u8))
                .collect(),
        })
        .collect();
    (prior, seqs)
}

/// How [`adapt_network`] adapts a network to one speaker.
#[derive(Clone, Debug, PartialEq)]
pub struct Adaptation {
    /// Passes over the speaker's frames.
    pub epochs: usize,
    /// Peak learning rate.
    pub learning_rate: f64,
    /// The first layer retrained (the last one only by default).
    pub first_layer: Option<usize>,
    /// Pull of every weight back towards the original network's, per step, times the learning
    /// rate.
    pub anchor_decay: f64,
    /// Re-estimate the band prior (the mean every file's envelope is shrunk towards) from the
    /// speaker's frames.
    pub band_prior: bool,
    /// Seed of the frame order.
    pub seed: u64,
}

impl Default for Adaptation {
    fn default() -> Self {
        Adaptation {
            epochs: 8,
            learning_rate: 5e-4,
            first_layer: None,
            anchor_decay: 1.0,
            band_prior: true,
            seed: 1,
        }
    }
}

/// `net` adapted to the speaker of `utterances` (labelled, analysed with the network's
/// settings): its band prior becomes the speaker's mean envelope, and the chosen layers are
/// retrained on the speaker's frames from the network's own weights, pulled back towards them.
pub fn adapt_network(
    net: &super::net::Network,
    utterances: &[&PreparedUtterance],
    config: &Adaptation,
) -> Result<super::net::Network> {
    let (speaker_prior, seqs) = network_sequences(utterances, &net.features);
    let mut adapted = net.clone();
    if config.band_prior {
        adapted.band_prior = speaker_prior;
    }
    // Features normalised as the adapted network will see them.
    let seqs: Vec<NetSequence> = utterances
        .iter()
        .zip(seqs)
        .map(|(u, s)| NetSequence {
            features: envelope_features(
                u.frames.as_slice(),
                u.analysis.sample_rate_hz,
                &net.features,
                &adapted.band_prior,
            ),
            labels: s.labels,
        })
        .collect();
    let training = NetTraining {
        epochs: config.epochs,
        learning_rate: config.learning_rate,
        warmup_steps: 10,
        weight_decay: config.anchor_decay,
        seed: config.seed,
        ..NetTraining::default()
    };
    let fitting = super::nettrain::Fitting {
        first_layer: config
            .first_layer
            .unwrap_or(net.layers.len() - 1)
            .min(net.layers.len() - 1),
        anchor: Some(net.clone()),
    };
    if config.epochs > 0 {
        let mut rng = SplitMix64(config.seed ^ 0xada9);
        super::nettrain::fit(
            &mut adapted,
            &seqs,
            &training,
            &fitting,
            &mut rng,
            |_, _| {},
        )?;
    }
    Ok(adapted)
}

/// Trains the network of a set on `utterances`.
fn train_net(
    utterances: &[&PreparedUtterance],
    config: &TrainingConfig,
    training: &NetTraining,
) -> Result<super::net::Network> {
    config.envelope.validate()?;
    let (prior, seqs) = network_sequences(utterances, &config.envelope);
    let frames: usize = seqs.iter().map(|s| s.labels.len()).sum();
    let start = std::time::Instant::now();
    train_network_with(
        &seqs,
        &config.envelope,
        &prior,
        training,
        config.net_decoder,
        |epoch, loss| {
            if config.verbose {
                eprintln!(
                    "lpvox: network epoch {}: loss {loss:.4} ({frames} frames, {:.0} s)",
                    epoch + 1,
                    start.elapsed().as_secs_f64()
                );
            }
        },
    )
}

/// The set as rounded JSON (6 significant digits) with every list of numbers on one line, as
/// `lpvox train` and `lpvox calibrate` write it: small, readable and diff-able.
pub fn to_rounded_json(set: &ReferenceSet) -> String {
    let mut value = serde_json::to_value(set).expect("reference sets serialise");
    super::references::round_json_numbers(&mut value, 6);
    let rounded: ReferenceSet = serde_json::from_value(value).expect("rounding keeps the layout");
    compact_number_lists(&rounded.to_json())
}

/// Puts every JSON array that holds only numbers on one line (`[1.5, -2, 3]`).
pub fn compact_number_lists(pretty: &str) -> String {
    let mut out = String::with_capacity(pretty.len() / 2);
    let lines: Vec<&str> = pretty.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.trim_end().ends_with('[') {
            // Collect the numbers up to the matching `]` if that is all there is.
            let mut numbers = Vec::new();
            let mut j = i + 1;
            let mut ok = false;
            while j < lines.len() {
                let t = lines[j].trim();
                if t == "]" || t == "]," {
                    ok = !numbers.is_empty();
                    break;
                }
                let v = t.trim_end_matches(',');
                if v.parse::<f64>().is_err() {
                    break;
                }
                numbers.push(v.to_owned());
                j += 1;
            }
            if ok {
                out.push_str(line.trim_end());
                out.push_str(&numbers.join(", "));
                out.push_str(lines[j].trim());
                out.push('\n');
                i = j + 1;
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_lists_go_on_one_line_and_parse_back() {
        let v =
            serde_json::json!({"a": [1.5, -2, 3], "b": [[1, 2], [3]], "c": ["x", "y"], "d": []});
        let pretty = serde_json::to_string_pretty(&v).unwrap();
        let compact = compact_number_lists(&pretty);
        assert!(compact.contains("\"a\": [1.5, -2, 3],"), "{compact}");
        assert!(compact.contains("[1, 2],"), "{compact}");
        let back: serde_json::Value = serde_json::from_str(&compact).unwrap();
        assert_eq!(back, v);
    }
}
