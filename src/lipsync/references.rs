//! Reference sets: what the classifiers compare frames with, as one plain JSON file.
//!
//! A set holds the analysis settings it was made with, the paper's templates (several 32-point
//! gain-normalised log LPC spectra per class, Lewis's `hit1…hit4`), and optionally the
//! per-class Gaussian-mixture models of the default classifier with their decoder settings.
//! `lpvox train` writes one from labelled speech, `lpvox calibrate` from one speaker's
//! calibration recording; the built-in set ([`ReferenceSet::builtin`]) is compiled in.

use std::path::Path;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::classes::{PhonemeClass, Shape};
use super::features::{FeatureConfig, SPECTRUM_POINTS};
use super::gmm::DiagonalGmm;
use super::net::Network;
use crate::analysis::AnalysisConfig;
use crate::error::{Error, Result};

/// The `format` tag of every reference file.
pub const FORMAT_TAG: &str = "lpvox-references";
/// The current file version.
pub const FORMAT_VERSION: u32 = 1;

/// The built-in set's JSON (made by `lpvox train`, see the README, "Lip-sync").
const BUILTIN_JSON: &str = include_str!("default_refs.json");

/// Several templates of one class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassTemplates {
    /// The class.
    pub class: PhonemeClass,
    /// Its templates, each `points` values of ln 1/|A(e^jω)| at ω = π m / points.
    pub templates: Vec<Vec<f64>>,
}

/// The paper's reference templates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct TemplateSet {
    /// Points per spectrum (32).
    pub points: usize,
    /// What the points are: `logShape` = ln 1/|A|, the gain-normalised log LPC spectrum.
    pub spectrum: String,
    /// Frames this far below the file's loud level are silence whatever their spectrum, dB.
    pub silence_db: f64,
    /// Templates by class.
    pub classes: Vec<ClassTemplates>,
}

/// One class of a mixture model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound(serialize = "L: Serialize", deserialize = "L: Deserialize<'de>"))]
pub struct ClassModel<L> {
    /// The label (a phoneme class or a mouth shape).
    pub label: L,
    /// Prior probability (the class's share of the training frames).
    pub prior: f64,
    /// Its feature density.
    pub mixture: DiagonalGmm,
}

/// Viterbi settings that go with a model (see `super::decode`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default)]
pub struct DecoderSettings {
    /// Scale applied to log-likelihoods (frames are correlated, so < 1).
    pub acoustic_scale: f64,
    /// Cost of changing label, in scaled log-likelihood units.
    pub switch_cost: f64,
    /// Shortest segment, in frames of the rate the decoder runs at.
    pub min_frames: usize,
    /// Weight of the class priors (0 = ignore).
    pub prior_weight: f64,
}

impl Default for DecoderSettings {
    fn default() -> Self {
        DecoderSettings {
            acoustic_scale: 0.3,
            switch_cost: 2.0,
            min_frames: 2,
            prior_weight: 1.0,
        }
    }
}

impl DecoderSettings {
    /// Checks every field: a finite scale > 0, a finite switching cost ≥ 0, a minimum length
    /// of 1–100 frames and a finite prior weight.
    pub fn validate(&self) -> Result<()> {
        if !(self.acoustic_scale.is_finite() && self.acoustic_scale > 0.0) {
            return Err(Error::invalid(
                "decoder scale",
                self.acoustic_scale,
                "expected a number > 0",
            ));
        }
        if !(self.switch_cost.is_finite() && self.switch_cost >= 0.0) {
            return Err(Error::invalid(
                "switch cost",
                self.switch_cost,
                "expected a number >= 0",
            ));
        }
        if !(1..=100).contains(&self.min_frames) {
            return Err(Error::invalid(
                "minimum segment",
                self.min_frames,
                "expected 1-100 frames",
            ));
        }
        if !self.prior_weight.is_finite() {
            return Err(Error::invalid(
                "prior weight",
                self.prior_weight,
                "expected a finite number",
            ));
        }
        Ok(())
    }
}

/// A set of per-class Gaussian mixtures over one feature configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    rename_all = "camelCase",
    bound(serialize = "L: Serialize", deserialize = "L: Deserialize<'de>")
)]
pub struct MixtureModel<L> {
    /// The features the mixtures are over.
    pub features: FeatureConfig,
    /// Decoder settings tuned with this model.
    pub decoder: DecoderSettings,
    /// One mixture per class.
    pub classes: Vec<ClassModel<L>>,
}

impl<L> MixtureModel<L> {
    fn validate(&self, what: &str) -> std::result::Result<(), String> {
        self.features
            .validate()
            .map_err(|e| format!("{what}: {e}"))?;
        if self.classes.len() < 2 {
            return Err(format!("{what}: needs at least two classes"));
        }
        let dims = self.features.dims();
        for c in &self.classes {
            c.mixture.validate(dims, what)?;
            if !(c.prior.is_finite() && c.prior > 0.0) {
                return Err(format!("{what}: class prior {} is not positive", c.prior));
            }
        }
        let d = &self.decoder;
        let valid = d.acoustic_scale.is_finite()
            && d.acoustic_scale > 0.0
            && d.switch_cost.is_finite()
            && d.switch_cost >= 0.0
            && d.prior_weight.is_finite()
            && d.prior_weight >= 0.0
            && d.min_frames > 0;
        if !valid {
            return Err(format!("{what}: invalid decoder settings"));
        }
        Ok(())
    }
}

/// Where a trained set came from (informational).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default)]
pub struct TrainingInfo {
    /// The data folders' names.
    pub data: Vec<String>,
    /// Speakers trained on.
    pub speakers: Vec<String>,
    /// Recordings trained on.
    pub utterances: usize,
    /// Analysis frames trained on (noisy copies included).
    pub frames: usize,
    /// Seconds of speech trained on (each recording once).
    pub seconds: f64,
}

/// A complete reference set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ReferenceSet {
    /// Always `FORMAT_TAG`.
    pub format: String,
    /// `FORMAT_VERSION`.
    pub version: u32,
    /// Free text: what the set is and how it was made.
    #[serde(default)]
    pub description: String,
    /// The analysis settings the references were made with (the frame rate may differ at use).
    pub analysis: AnalysisConfig,
    /// The paper's templates.
    pub templates: TemplateSet,
    /// Mixtures over the thirteen classes, for the phonetic script.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phoneme_model: Option<MixtureModel<PhonemeClass>>,
    /// Mixtures over the nine mouth shapes, for the mouth cues.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape_model: Option<MixtureModel<Shape>>,
    /// The network over the 40 phones (the default classifier when present).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<Network>,
    /// Provenance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainingInfo>,
}

impl ReferenceSet {
    /// The set compiled into lpvox (trained on real speech of several speakers).
    pub fn builtin() -> &'static ReferenceSet {
        static SET: OnceLock<ReferenceSet> = OnceLock::new();
        SET.get_or_init(|| {
            ReferenceSet::from_json(BUILTIN_JSON, Path::new("<built-in reference set>"))
                .expect("the built-in reference set is valid (tested)")
        })
    }

    /// Parses and validates a set; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<ReferenceSet> {
        let parse = |reason: String| Error::Parse {
            path: path.to_path_buf(),
            reason,
        };
        let set: ReferenceSet = serde_json::from_str(text)
            .map_err(|e| parse(format!("not an lpvox reference set: {e}")))?;
        set.validate().map_err(parse)?;
        Ok(set)
    }

    /// Reads and validates a set from a file.
    pub fn load(path: &Path) -> Result<ReferenceSet> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        ReferenceSet::from_json(&text, path)
    }

    /// The set as pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("reference sets serialise");
        s.push('\n');
        s
    }

    /// Checks every field; the message names the first problem.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.format != FORMAT_TAG {
            return Err(format!(
                "format is {:?}, expected {FORMAT_TAG:?}",
                self.format
            ));
        }
        if self.version != FORMAT_VERSION {
            return Err(format!(
                "version {} is not supported (expected {FORMAT_VERSION})",
                self.version
            ));
        }
        self.analysis.validate().map_err(|e| e.to_string())?;
        let t = &self.templates;
        if t.points != SPECTRUM_POINTS {
            return Err(format!(
                "templates have {} points, expected {SPECTRUM_POINTS}",
                t.points
            ));
        }
        if !(t.silence_db.is_finite() && t.silence_db > 0.0) {
            return Err(format!("silenceDb {} is not positive", t.silence_db));
        }
        let with_templates = t.classes.iter().filter(|c| !c.templates.is_empty()).count();
        if with_templates < 2 {
            return Err("templates: at least two classes need templates".into());
        }
        for (i, c) in t.classes.iter().enumerate() {
            if t.classes[..i].iter().any(|d| d.class == c.class) {
                return Err(format!("templates: class {} listed twice", c.class));
            }
            for v in &c.templates {
                if v.len() != t.points || v.iter().any(|x| !x.is_finite()) {
                    return Err(format!(
                        "templates: a {} template is not {} finite numbers",
                        c.class, t.points
                    ));
                }
            }
        }
        if let Some(m) = &self.phoneme_model {
            m.validate("phonemeModel")?;
        }
        if let Some(m) = &self.shape_model {
            m.validate("shapeModel")?;
        }
        if let Some(n) = &self.network {
            n.validate()?;
        }
        Ok(())
    }

    /// The (phoneme, mouth-shape) decoder settings of the mixture models, if any.
    pub fn model_decoders(&self) -> Option<(DecoderSettings, DecoderSettings)> {
        match (&self.phoneme_model, &self.shape_model) {
            (Some(p), Some(s)) => Some((p.decoder, s.decoder)),
            _ => None,
        }
    }

    /// Whether the set has the mixture models of the Gaussian-mixture classifier.
    pub fn has_models(&self) -> bool {
        self.phoneme_model.is_some() && self.shape_model.is_some()
    }

    /// Whether the set has the network classifier.
    pub fn has_network(&self) -> bool {
        self.network.is_some()
    }
}

/// Rounds every number of a JSON value to `digits` significant digits (keeps files small and
/// diff-able; the models lose nothing that matters at 6 digits).
pub fn round_json_numbers(value: &mut serde_json::Value, digits: i32) {
    match value {
        serde_json::Value::Number(n) => {
            if let (Some(x), false) = (n.as_f64(), n.is_i64() || n.is_u64()) {
                if x != 0.0 && x.is_finite() {
                    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
                    let r = (x * scale).round() / scale;
                    if let Some(m) = serde_json::Number::from_f64(r) {
                        *n = m;
                    }
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|v| round_json_numbers(v, digits)),
        serde_json::Value::Object(o) => o.values_mut().for_each(|v| round_json_numbers(v, digits)),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_set_is_valid_and_has_every_class_and_shape() {
        let set = ReferenceSet::builtin();
        assert!(set.has_models());
        for class in PhonemeClass::ALL {
            let t = set
                .templates
                .classes
                .iter()
                .find(|c| c.class == class)
                .unwrap_or_else(|| panic!("no templates for {class}"));
            assert!(t.templates.len() >= 2, "{class}: {}", t.templates.len());
        }
        let shapes: Vec<Shape> = set
            .shape_model
            .as_ref()
            .unwrap()
            .classes
            .iter()
            .map(|c| c.label)
            .collect();
        assert_eq!(shapes, Shape::ALL.to_vec());
        let info = set.training.as_ref().unwrap();
        assert!(info.speakers.len() >= 5, "{:?}", info.speakers);
    }

    #[test]
    fn json_round_trip_and_bad_files_give_named_errors() {
        let set = ReferenceSet::builtin();
        let again = ReferenceSet::from_json(&set.to_json(), Path::new("x.json")).unwrap();
        assert_eq!(&again, set);
        let p = Path::new("me.json");
        let err = ReferenceSet::from_json("{", p).unwrap_err().to_string();
        assert!(
            err.starts_with("me.json: not an lpvox reference set"),
            "{err}"
        );
        let mut bad = set.clone();
        bad.templates.classes[0].templates[0].pop();
        let err = ReferenceSet::from_json(&bad.to_json(), p)
            .unwrap_err()
            .to_string();
        assert!(err.contains("template is not 32 finite numbers"), "{err}");
        let mut bad = set.clone();
        bad.format = "rhubarb".into();
        let err = ReferenceSet::from_json(&bad.to_json(), p)
            .unwrap_err()
            .to_string();
        assert!(err.contains("expected \"lpvox-references\""), "{err}");
        let json = set.to_json().replacen("\"hit\"", "\"hut\"", 1);
        let err = ReferenceSet::from_json(&json, p).unwrap_err().to_string();
        assert!(err.contains("phoneme class hut"), "{err}");
    }

    #[test]
    fn rounding_keeps_significant_digits() {
        let mut v = serde_json::json!({"a": [1.23456789, -0.000123456789, 3], "b": 0.0});
        round_json_numbers(&mut v, 4);
        assert_eq!(
            v,
            serde_json::json!({"a": [1.235, -0.0001235, 3], "b": 0.0})
        );
    }
}
