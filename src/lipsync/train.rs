//! Training a reference set from labelled speech (`lpvox train`): the paper's templates by
//! k-means over each class's steady frames, and per-class diagonal Gaussian mixtures over the
//! cepstral features for the thirteen classes and for the nine mouth shapes.
//!
//! Everything is deterministic (seeded k-means++, frames in file order), so the built-in set
//! is reproducible from the same data with the same command.

use std::collections::BTreeSet;

use super::classes::{ARPABET, Phone, PhonemeClass, Shape};
use super::data::Utterance;
use super::features::{
    FeatureConfig, FeatureMatrix, SPECTRUM_POINTS, cepstral_features, log_spectra,
    relative_level_db, stack_frames,
};
use super::gmm::{GmmTraining, kmeans, train_gmm};
use super::lda::Projection;
use super::mlp::{MlpTraining, train_mlp};
use super::references::{
    ClassModel, ClassTemplates, DecoderSettings, FORMAT_TAG, FORMAT_VERSION, MixtureModel,
    PhoneNetwork, ReferenceSet, SilenceGate, TemplateSet, TrainingInfo,
};
use crate::analysis::{AnalysisConfig, Analyzer, Frame};
use crate::audio::{Audio, read_audio};
use crate::error::{Error, Result};

/// Settings of [`train`].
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
    /// Level rule of the mixture models (None: none).
    pub model_silence_db: Option<f64>,
    /// Decoder settings stored with the phoneme model (analysis-rate frames).
    pub phoneme_decoder: DecoderSettings,
    /// Decoder settings stored with the shape model (animation-rate frames).
    pub shape_decoder: DecoderSettings,
    /// Decide silence with a gate on the level-type features ([`SilenceGate`]).
    pub silence_gate: bool,
    /// The gate's weight ([`SilenceGate::weight`]).
    pub silence_gate_weight: f64,
    /// Frames stacked on each side for the LDA projection (0: no projection).
    pub lda_context: usize,
    /// Dimensions kept by the LDA projection.
    pub lda_dims: usize,
    /// Train a phone-posterior network (used in place of the mixtures).
    pub network: bool,
    /// Frames stacked on each side for the network.
    pub network_context: usize,
    /// Stack every feature (with deltas) rather than the statics.
    pub network_deltas: bool,
    /// Most training frames for the network.
    pub network_frames: usize,
    /// Network training settings.
    pub mlp: MlpTraining,
    /// Also train mixtures per ARPAbet phone (used in place of the class and shape models).
    pub phone_model: bool,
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
            model_silence_db: exp("SIL", 0.0).filter(|v| *v > 0.0),
            phoneme_decoder: DecoderSettings {
                acoustic_scale: exp("PSCALE", 0.3).unwrap(),
                switch_cost: exp("PSWITCH", 3.0).unwrap(),
                min_frames: exp("PMIN", 3.0).unwrap() as usize,
                prior_weight: exp("PPRIOR", 1.0).unwrap(),
            },
            shape_decoder: DecoderSettings {
                acoustic_scale: exp("SSCALE", 0.3).unwrap(),
                switch_cost: exp("SSWITCH", 3.0).unwrap(),
                min_frames: exp("SMIN", 2.0).unwrap() as usize,
                prior_weight: exp("SPRIOR", 1.0).unwrap(),
            },
            phone_model: exp("PHONE", 0.0).unwrap() > 0.0,
            silence_gate: exp("GATE", 1.0).unwrap() > 0.0,
            silence_gate_weight: exp("BETA", 0.5).unwrap(),
            lda_context: exp("LDAK", 0.0).unwrap() as usize,
            network: exp("NET", 0.0).unwrap() > 0.0,
            network_context: exp("NETK", 4.0).unwrap() as usize,
            network_deltas: exp("NETD", 0.0).unwrap() > 0.0,
            network_frames: exp("NETN", 80000.0).unwrap() as usize,
            mlp: MlpTraining {
                hidden: exp("HID", 96.0).unwrap() as usize,
                epochs: exp("EPOCHS", 12.0).unwrap() as usize,
                learning_rate: exp("LR", 0.05).unwrap() as f32,
                weight_decay: exp("WD", 1e-4).unwrap() as f32,
                ..MlpTraining::default()
            },
            lda_dims: exp("LDAD", 32.0).unwrap() as usize,
            description: String::new(),
        }
    }
}

/// EXPERIMENT knob (temporary).
pub fn exp(name: &str, default: f64) -> Option<f64> {
    Some(
        std::env::var(format!("LPVOX_EXP_{name}"))
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default),
    )
}

/// The analysis settings lip-sync references are made with by default.
pub fn default_analysis() -> AnalysisConfig {
    AnalysisConfig::for_rate(exp("RATE", 8000.0).unwrap() as u32)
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
    /// The phone at each frame's centre, normalised (see [`super::classes::normalise_phone`]).
    pub phones: Vec<String>,
}

impl PreparedUtterance {
    /// Reads and analyses `utterance` with `analysis`.
    pub fn prepare(utterance: &Utterance, analyzer: &mut Analyzer) -> Result<Self> {
        let audio = read_audio(&utterance.wav)?;
        Ok(Self::from_audio(utterance, &audio, analyzer)?)
    }

    /// Analyses `audio` as the recording of `utterance`.
    pub fn from_audio(
        utterance: &Utterance,
        audio: &Audio,
        analyzer: &mut Analyzer,
    ) -> Result<Self> {
        let at_rate = super::decimate::to_rate(audio, analyzer.config().sample_rate_hz)?;
        let analysis = analyzer.analyze(&at_rate.samples);
        let phones = analysis
            .frames
            .iter()
            .map(|f| super::classes::normalise_phone(utterance.phone_at(f.time_s)))
            .collect();
        Ok(PreparedUtterance {
            utterance: utterance.clone(),
            duration_s: audio.duration_s(),
            analysis: analysis.config,
            frames: analysis.frames,
            phones,
        })
    }
}

/// Copies of `audio` with added noise of random colour at a random level 25–55 dB below its
/// loud level (multi-condition training: pauses with other recordings' noise floors, so the
/// silence and rest models do not learn one corpus's room tone). Seeded by `seed`.
pub fn noisy_copies(audio: &Audio, copies: usize, seed: u64) -> Vec<Audio> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let mut sorted: Vec<f64> = audio.samples.iter().map(|x| x.abs()).collect();
    sorted.sort_by(f64::total_cmp);
    let loud = sorted
        .get(sorted.len() * 99 / 100)
        .copied()
        .unwrap_or(0.0)
        .max(1e-6);
    (0..copies)
        .map(|_| {
            let snr_db = 25.0 + 30.0 * rng.random::<f64>();
            // One-pole colouring: 0 white, towards 1 brown-ish.
            let pole = 0.97 * rng.random::<f64>();
            let level = loud * 10f64.powf(-snr_db / 20.0);
            let gain = level * (1.0 - pole * pole).sqrt();
            let mut state = 0.0;
            let samples = audio
                .samples
                .iter()
                .map(|x| {
                    let u: f64 = rng.random::<f64>().max(1e-300);
                    let v: f64 = rng.random();
                    let g = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
                    state = pole * state + g;
                    x + gain * state
                })
                .collect();
            Audio {
                samples,
                ..audio.clone()
            }
        })
        .collect()
}

/// Reads every utterance and analyses it plus `copies` noisy copies of it ([`noisy_copies`]).
pub fn prepare_augmented(
    utterances: &[Utterance],
    analysis: AnalysisConfig,
    copies: usize,
) -> Result<Vec<PreparedUtterance>> {
    let mut analyzer = Analyzer::new(analysis)?;
    let mut out = Vec::new();
    for (i, u) in utterances.iter().enumerate() {
        let audio = read_audio(&u.wav)?;
        out.push(PreparedUtterance::from_audio(u, &audio, &mut analyzer)?);
        for noisy in noisy_copies(&audio, copies, 0x5eed + i as u64) {
            out.push(PreparedUtterance::from_audio(u, &noisy, &mut analyzer)?);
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
    let raw: Vec<FeatureMatrix> = utterances
        .iter()
        .map(|u| cepstral_features(&u.frames, rate, &config.features))
        .collect();
    let projection = (config.lda_context > 0).then(|| learn_projection(utterances, &raw, config));
    let dims = projection
        .as_ref()
        .map_or(config.features.dims(), Projection::output_dims);
    let mut spectra_by_class: Vec<Vec<f64>> = vec![Vec::new(); nclass];
    let mut feats_by_class: Vec<Vec<f64>> = vec![Vec::new(); nclass];
    let mut feats_by_shape: Vec<Vec<f64>> = vec![Vec::new(); nshape];
    let mut feats_by_phone: Vec<Vec<f64>> = vec![Vec::new(); ARPABET.len()];
    let mut phone_counts = vec![0usize; ARPABET.len()];
    let gate_dims = config.features.level_dims();
    let mut gate_sil: Vec<f64> = Vec::new();
    let mut gate_speech: Vec<f64> = Vec::new();
    let mut class_counts = vec![0usize; nclass];
    let mut shape_counts = vec![0usize; nshape];
    let mut frames_total = 0usize;
    let mut seconds = 0.0;
    let mut speakers = BTreeSet::new();
    for (u, feats_raw) in utterances.iter().zip(&raw) {
        if u.analysis != config.analysis {
            return Err(Error::invalid(
                "training analysis",
                u.utterance.id.clone(),
                "every utterance must be analysed with the training settings",
            ));
        }
        speakers.insert(u.utterance.speaker.clone());
        seconds += u.duration_s;
        frames_total += u.frames.len();
        let spectra: FeatureMatrix = log_spectra(&u.frames);
        let projected = projection.as_ref().map(|p| p.apply(feats_raw));
        let feats = projected.as_ref().unwrap_or(feats_raw);
        let level = relative_level_db(&u.frames);
        for (t, &frame_level) in level.iter().enumerate() {
            let phone = u.phones[t].as_str();
            let shape = Shape::from_arpabet(phone);
            shape_counts[shape.index()] += 1;
            feats_by_shape[shape.index()].extend_from_slice(feats.row(t));
            let target = if shape == Shape::X {
                &mut gate_sil
            } else {
                &mut gate_speech
            };
            target.extend(gate_dims.iter().map(|&d| feats_raw.row(t)[d]));
            if let Some(p) = Phone::from_label(phone) {
                phone_counts[p.index()] += 1;
                if config.phone_model {
                    feats_by_phone[p.index()].extend_from_slice(feats.row(t));
                }
            }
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
    let class_total: usize = class_counts.iter().sum();
    let mut phoneme_classes = Vec::new();
    for class in PhonemeClass::ALL {
        let data = subsample(
            std::mem::take(&mut feats_by_class[class.index()]),
            dims,
            config.max_frames_per_class,
        );
        if data.len() / dims < 2 {
            continue;
        }
        let mixture = train_gmm(
            &data,
            dims,
            &GmmTraining {
                seed: config.gmm.seed + 100 + class.index() as u64,
                ..config.gmm
            },
        )?;
        phoneme_classes.push(ClassModel {
            label: class,
            prior: class_counts[class.index()] as f64 / class_total as f64,
            mixture,
        });
    }
    let mut shape_classes = Vec::new();
    for shape in Shape::ALL {
        let data = subsample(
            std::mem::take(&mut feats_by_shape[shape.index()]),
            dims,
            config.max_frames_per_class,
        );
        if data.len() / dims < 2 {
            continue;
        }
        let mixture = train_gmm(
            &data,
            dims,
            &GmmTraining {
                seed: config.gmm.seed + 200 + shape.index() as u64,
                ..config.gmm
            },
        )?;
        shape_classes.push(ClassModel {
            label: shape,
            prior: shape_counts[shape.index()] as f64 / frames_total as f64,
            mixture,
        });
    }
    let silence_gate = if config.silence_gate && !gate_sil.is_empty() && !gate_speech.is_empty() {
        let n_sil = gate_sil.len() / gate_dims.len();
        let n_speech = gate_speech.len() / gate_dims.len();
        let settings = GmmTraining {
            components: 4,
            seed: config.gmm.seed + 400,
            ..config.gmm
        };
        Some(SilenceGate {
            weight: config.silence_gate_weight,
            dims: gate_dims.clone(),
            silence_prior: n_sil as f64 / (n_sil + n_speech) as f64,
            silence: train_gmm(
                &subsample(gate_sil, gate_dims.len(), 4 * config.max_frames_per_class),
                gate_dims.len(),
                &settings,
            )?,
            speech: train_gmm(
                &subsample(
                    gate_speech,
                    gate_dims.len(),
                    4 * config.max_frames_per_class,
                ),
                gate_dims.len(),
                &settings,
            )?,
        })
    } else {
        None
    };
    let mut phone_classes = Vec::new();
    let phone_total: usize = phone_counts.iter().sum();
    for phone in Phone::all() {
        let data = subsample(
            std::mem::take(&mut feats_by_phone[phone.index()]),
            dims,
            config.max_frames_per_class,
        );
        if data.len() / dims < config.gmm.min_frames_per_component {
            continue;
        }
        let mixture = train_gmm(
            &data,
            dims,
            &GmmTraining {
                seed: config.gmm.seed + 300 + phone.index() as u64,
                ..config.gmm
            },
        )?;
        phone_classes.push(ClassModel {
            label: phone,
            prior: phone_counts[phone.index()] as f64 / phone_total as f64,
            mixture,
        });
    }
    let phone_network = if config.network {
        Some(train_network(utterances, &raw, config))
    } else {
        None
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
            shape_decoder: None,
            silence_db: config.model_silence_db,
            silence_gate: silence_gate.clone(),
            projection: projection.clone(),
            classes: phoneme_classes,
        }),
        shape_model: (shape_classes.len() >= 2).then_some(MixtureModel {
            features: config.features,
            decoder: config.shape_decoder,
            shape_decoder: None,
            silence_db: config.model_silence_db,
            silence_gate: silence_gate.clone(),
            projection: projection.clone(),
            classes: shape_classes,
        }),
        phone_model: (phone_classes.len() >= 2).then_some(MixtureModel {
            features: config.features,
            decoder: config.phoneme_decoder,
            shape_decoder: Some(config.shape_decoder),
            silence_db: config.model_silence_db,
            silence_gate: silence_gate.clone(),
            projection: projection.clone(),
            classes: phone_classes,
        }),
        phone_network,
        training: Some(TrainingInfo {
            data: data_names.to_vec(),
            speakers: speakers.into_iter().collect(),
            utterances: utterances.len(),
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

/// Trains the phone-posterior network on stacked frames of every phone-labelled frame.
fn train_network(
    utterances: &[&PreparedUtterance],
    raw: &[FeatureMatrix],
    config: &TrainingConfig,
) -> PhoneNetwork {
    let per_frame = if config.network_deltas {
        config.features.dims()
    } else {
        config.features.static_dims()
    };
    let context = config.network_context;
    let width = (2 * context + 1) * per_frame;
    let mut counts = vec![0usize; ARPABET.len()];
    for u in utterances {
        for p in &u.phones {
            if let Some(p) = Phone::from_label(p) {
                counts[p.index()] += 1;
            }
        }
    }
    let phones: Vec<Phone> = Phone::all().filter(|p| counts[p.index()] >= 20).collect();
    let output_of = |p: Phone| phones.iter().position(|q| *q == p);
    let total: usize = phones.iter().map(|p| counts[p.index()]).sum();
    let step = total.div_ceil(config.network_frames).max(1);
    let mut rows = Vec::new();
    let mut labels = Vec::new();
    let mut stacked = vec![0.0; width];
    let mut k = 0usize;
    for (u, f) in utterances.iter().zip(raw) {
        for t in 0..u.frames.len() {
            let Some(out) = Phone::from_label(&u.phones[t]).and_then(output_of) else {
                continue;
            };
            k += 1;
            if k % step != 0 {
                continue;
            }
            stack_frames(f, t, context, per_frame, &mut stacked);
            rows.extend_from_slice(&stacked);
            labels.push(out);
        }
    }
    let network = train_mlp(&rows, width, &labels, phones.len(), &config.mlp);
    PhoneNetwork {
        features: config.features,
        context,
        per_frame,
        priors: phones
            .iter()
            .map(|p| counts[p.index()] as f64 / total as f64)
            .collect(),
        phones,
        prior_division: exp("ALPHA", 0.5).unwrap(),
        decoder: config.phoneme_decoder,
        shape_decoder: config.shape_decoder,
        network,
    }
}

/// Learns the LDA projection of stacked frames on the phone labels of (a subsample of) the
/// training frames.
fn learn_projection(
    utterances: &[&PreparedUtterance],
    raw: &[FeatureMatrix],
    config: &TrainingConfig,
) -> Projection {
    let per_frame = config.features.static_dims();
    let template = Projection {
        context: config.lda_context,
        per_frame,
        mean: vec![0.0; (2 * config.lda_context + 1) * per_frame],
        matrix: Vec::new(),
    };
    let total: usize = utterances.iter().map(|u| u.frames.len()).sum();
    let step = total.div_ceil(120_000).max(1);
    let width = template.input_dims();
    let mut rows = Vec::new();
    let mut labels = Vec::new();
    let mut stacked = vec![0.0; width];
    let mut k = 0usize;
    for (u, f) in utterances.iter().zip(raw) {
        for t in 0..u.frames.len() {
            k += 1;
            if k % step != 0 {
                continue;
            }
            let Some(p) = Phone::from_label(&u.phones[t]) else {
                continue;
            };
            template.stack(f, t, &mut stacked);
            rows.extend_from_slice(&stacked);
            labels.push(p.index());
        }
    }
    let (mean, matrix) = super::lda::learn(&rows, width, &labels, ARPABET.len(), config.lda_dims);
    Projection {
        mean,
        matrix,
        ..template
    }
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
