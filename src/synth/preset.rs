//! Named voice presets: plain JSON data files built into the binary (`src/synth/presets/`), or
//! a user's own file of the same shape:
//!
//! ```json
//! { "name": "robot", "description": "…", "settings": { "excitation": "vocoder", "pitchHz": 100 } }
//! ```
//!
//! `settings` is a [`SynthPatch`]: any subset of [`SynthConfig`]'s fields, camelCase as in the
//! config. A preset is applied over the defaults and command-line flags are applied over the
//! preset, so a flag always wins. Presets that set a target register (`pitchHz`,
//! `pitchMedianHz`) give every speaker the same kind of voice.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Excitation, Mix, PulseShape, ReverbKind, SynthConfig};
use crate::error::{Error, Result};

/// Any subset of the synthesizer settings; `None` leaves a field as it is.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
#[allow(missing_docs)] // each field is the SynthConfig field of the same name
pub struct SynthPatch {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excitation: Option<Excitation>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pulse: Option<PulseShape>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mix: Option<Mix>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tempo: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pause_only: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pause_weight: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_scale: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_median_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intonation: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub formant_shift: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reverb: Option<ReverbKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reverb_mix: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub room_size: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

impl SynthPatch {
    /// Applies every field that is set. A fixed pitch and a median pitch replace each other.
    pub fn apply(&self, config: &mut SynthConfig) {
        macro_rules! set {
            ($($field:ident),*) => {$(
                if let Some(v) = self.$field {
                    config.$field = v;
                }
            )*};
        }
        set!(
            excitation,
            pulse,
            mix,
            tempo,
            pause_only,
            pitch_scale,
            intonation,
            formant_shift,
            reverb,
            seed
        );
        // A pause weight and pause-only replace each other.
        if let Some(w) = self.pause_weight {
            config.pause_weight = Some(w);
            config.pause_only = false;
        }
        if self.pause_only == Some(true) {
            config.pause_weight = None;
        }
        if let Some(hz) = self.pitch_hz {
            config.pitch_hz = Some(hz);
            config.pitch_median_hz = None;
        }
        if let Some(hz) = self.pitch_median_hz {
            config.pitch_median_hz = Some(hz);
            config.pitch_hz = None;
        }
        for (slot, value) in [
            (&mut config.reverb_mix, self.reverb_mix),
            (&mut config.room_size, self.room_size),
            (&mut config.damping, self.damping),
        ] {
            if value.is_some() {
                *slot = value;
            }
        }
    }

    /// One line listing the fields that are set, `key=value` in JSON names.
    pub fn summary(&self) -> String {
        let value = serde_json::to_value(self).unwrap_or_default();
        value
            .as_object()
            .map(|o| {
                o.iter()
                    .map(|(k, v)| {
                        format!("{k}={}", v.as_str().map_or(v.to_string(), str::to_owned))
                    })
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default()
    }
}

/// A named preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// The name `--preset` takes.
    pub name: String,
    /// What it does, in a line.
    pub description: String,
    /// The settings it applies.
    pub settings: SynthPatch,
}

/// The built-in presets' JSON, in the order `lpvox presets` lists them.
const BUILTIN: [(&str, &str); 8] = [
    ("robot", include_str!("presets/robot.json")),
    ("monotone", include_str!("presets/monotone.json")),
    ("whisper", include_str!("presets/whisper.json")),
    ("giant", include_str!("presets/giant.json")),
    ("child", include_str!("presets/child.json")),
    ("android", include_str!("presets/android.json")),
    ("ghost", include_str!("presets/ghost.json")),
    ("drone", include_str!("presets/drone.json")),
];

impl Preset {
    /// Parses a preset file's text; `origin` names it in errors. The settings are checked by
    /// applying them to the defaults and validating.
    pub fn parse(text: &str, origin: &Path) -> Result<Self> {
        let preset: Preset = serde_json::from_str(text).map_err(|e| Error::Parse {
            path: origin.into(),
            reason: e.to_string(),
        })?;
        let mut config = SynthConfig::default();
        preset.settings.apply(&mut config);
        config.validate().map_err(|e| Error::Parse {
            path: origin.into(),
            reason: e.to_string(),
        })?;
        Ok(preset)
    }

    /// Reads a user's preset file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Every built-in preset.
    pub fn builtin() -> Vec<Preset> {
        BUILTIN
            .iter()
            .map(|(name, text)| {
                Self::parse(text, Path::new(&format!("<built-in preset {name}>")))
                    .expect("built-in presets are checked by the tests")
            })
            .collect()
    }

    /// The built-in preset called `name` (case-insensitive).
    pub fn named(name: &str) -> Result<Self> {
        Self::builtin()
            .into_iter()
            .find(|p| p.name.eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                Error::invalid(
                    "preset",
                    name,
                    format!(
                        "expected one of {} (or --preset-file FILE)",
                        BUILTIN.map(|(n, _)| n).join(", ")
                    ),
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_parses_validates_and_is_named_after_its_file() {
        let all = Preset::builtin();
        assert_eq!(all.len(), BUILTIN.len());
        for (preset, (name, _)) in all.iter().zip(BUILTIN) {
            assert_eq!(preset.name, name);
            assert!(!preset.description.is_empty());
            assert!(!preset.settings.summary().is_empty());
        }
        for required in ["robot", "monotone", "whisper", "giant", "child", "android"] {
            assert!(Preset::named(required).is_ok(), "{required}");
        }
        assert_eq!(
            Preset::named("whisper").unwrap().settings.excitation,
            Some(Excitation::Noise)
        );
    }

    #[test]
    fn bad_preset_files_are_refused_with_the_reason() {
        let origin = Path::new("mine.json");
        let cases = [
            ("{", "EOF"),
            (
                r#"{"name":"x","description":"y","settings":{"pitchHz":5000}}"#,
                "pitch",
            ),
            (
                r#"{"name":"x","description":"y","settings":{"tempoo":2}}"#,
                "tempoo",
            ),
            (
                r#"{"name":"x","description":"y","settings":{"reverb":"cave"}}"#,
                "cave",
            ),
        ];
        for (text, needle) in cases {
            let err = Preset::parse(text, origin).unwrap_err().to_string();
            assert!(
                err.contains("mine.json") && err.contains(needle),
                "{text}: {err}"
            );
        }
        assert!(
            Preset::named("nope")
                .unwrap_err()
                .to_string()
                .contains("robot")
        );
    }

    #[test]
    fn a_patch_overrides_only_what_it_sets() {
        let mut config = SynthConfig {
            pitch_median_hz: Some(200.0),
            tempo: 1.5,
            ..SynthConfig::default()
        };
        Preset::named("robot").unwrap().settings.apply(&mut config);
        assert_eq!(config.pitch_hz, Some(100.0));
        assert_eq!(config.pitch_median_hz, None);
        assert_eq!(config.tempo, 1.5);
        assert_eq!(config.reverb, ReverbKind::Tin);
        assert_eq!(config.reverb_mix, Some(0.2));
        assert_eq!(config.room_size, None);
    }
}
