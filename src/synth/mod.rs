//! The synthesizer path: analysis frames → audio (Lewis, "Linear prediction speech
//! resynthesis").
//!
//! An excitation drives the all-pole vocal-tract filter 1/A(z) of each frame, then de-emphasis
//! undoes the analysis pre-emphasis. The filter is a lattice whose reflection coefficients are
//! interpolated sample by sample between frame centres (the lattice filter), so frame edges do not click
//! and the filter stays stable (every |k| < 1).
//!
//! * **Residual** excitation: the prediction residual of the same time-varying lattice. With no
//!   other change the output is the input again (to rounding error). A new tempo re-times the
//!   residual by WSOLA (`wsola.rs`); a constant pitch factor p re-times it by WSOLA to p times
//!   the length and resamples it by 1/p (formants kept by the source's filters); a fixed pitch,
//!   median or intonation re-times it pitch-synchronously (LP-PSOLA, `psola.rs`).
//! * **Vocoder** (pulse/noise): a phase-continuous pulse train at the analysed F0 (carried
//!   through unvoiced gaps) and seeded white noise, mixed per frequency band by the residual's
//!   periodicity in that band (MELP-style, [`Mix::Bands`]) or per whole frame by the voicing
//!   decision ([`Mix::None`]), times the frame's level.
//! * **Noise** only (a whisper) and **pulse** only (a drone).

mod bands;
mod excitation;
mod file;
mod formant;
mod lattice;
mod output;
pub mod pauses;
mod preset;
mod psola;
mod psola_stream;
mod queue;
#[cfg(test)]
mod reference;
mod residual;
mod reverb;
mod stream;
mod vocoder;
mod wsola;

use serde::{Deserialize, Serialize};

use crate::analysis::{Analysis, FrameHop};
use crate::error::{Error, Result};
pub use excitation::PulseShape;
pub use file::{FileOutput, OutputRate, SynthReport, synthesize_file, synthesize_stream};
pub use pauses::{PauseReport, TimeMap};
pub use preset::{Preset, SynthPatch};
pub use reverb::ReverbKind;
pub use stream::SynthStream;
pub use vocoder::median_of;

/// Which excitation drives the vocal-tract filter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Excitation {
    /// The analysis residual: the input's own excitation (natural voice).
    #[default]
    Residual,
    /// Pulse/noise by the voicing decision: pulses at F0 in voiced frames, noise elsewhere.
    Vocoder,
    /// Noise only: a whisper.
    Noise,
    /// Pulses only, at F0 carried through the unvoiced stretches: a buzzing drone.
    Pulse,
}

crate::names::named_values!(Excitation, "excitation", {
    Residual => "residual",
    Vocoder => "vocoder",
    Noise => "noise",
    Pulse => "pulse",
});

/// How the vocoder mixes pulses and noise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mix {
    /// Per frequency band, by the periodicity of the residual in that band (MELP-style); frames
    /// the analysis calls unvoiced can still be partly voiced.
    #[default]
    Bands,
    /// Whole frames: pulses where the analysis says voiced, noise elsewhere (the paper's vocoder).
    None,
}

crate::names::named_values!(Mix, "mix", {
    Bands => "bands",
    None => "none",
});

/// Everything the synthesizer does to the frames, as plain data (presets are patches of it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default, deny_unknown_fields)]
pub struct SynthConfig {
    /// The excitation.
    pub excitation: Excitation,
    /// Pulse shape of the synthetic excitations.
    pub pulse: PulseShape,
    /// How the vocoder mixes pulses and noise.
    pub mix: Mix,
    /// Speed: output duration = input duration / tempo (0.25–4; above 1 is faster).
    pub tempo: f64,
    /// Put the tempo's length change into the pauses and keep the speech at 1× where they can
    /// absorb it ([`pauses`]); the output still lasts input / tempo. Residual excitation with
    /// the pitch kept only.
    #[serde(skip_serializing_if = "is_false")]
    pub pause_only: bool,
    /// Share the tempo's length change between speech and pauses instead: pauses change W
    /// times as much as the speech in log tempo (0–20: 0 keeps them, 1 as the speech;
    /// [`pauses::pause_map`]). Residual excitation with the pitch kept only; not with
    /// [`Self::pause_only`] (its limit W → ∞).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pause_weight: Option<f64>,
    /// Multiplies the F0 of the pulse train (0.25–4).
    pub pitch_scale: f64,
    /// A fixed F0 in Hz for the pulse train (a monotone: the classic robot), times `pitch_scale`.
    pub pitch_hz: Option<f64>,
    /// Moves the median F0 to this many Hz (times `pitch_scale`), keeping the intonation: two
    /// speakers given the same value end up in the same register.
    pub pitch_median_hz: Option<f64>,
    /// Scales the intonation around the median, in octaves: 1 keeps it, 0 flattens it to a
    /// monotone at the median, 2 exaggerates it (0–3).
    pub intonation: f64,
    /// Scales the formant frequencies, independently of pitch (0.6–1.6; ~0.85 bigger and
    /// deeper, ~1.2 smaller and younger).
    pub formant_shift: f64,
    /// Reverb character.
    pub reverb: ReverbKind,
    /// Wet share of the reverb, 0–1 (default: the character's).
    pub reverb_mix: Option<f64>,
    /// Room size, 0–1: longer decay (default: the character's).
    pub room_size: Option<f64>,
    /// High-frequency damping of the reverb, 0–1 (default: the character's).
    pub damping: Option<f64>,
    /// Seed of the noise generator: the same inputs and seed give the same samples.
    pub seed: u64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            excitation: Excitation::Residual,
            pulse: PulseShape::Impulse,
            mix: Mix::Bands,
            tempo: 1.0,
            pause_only: false,
            pause_weight: None,
            pitch_scale: 1.0,
            pitch_hz: None,
            pitch_median_hz: None,
            intonation: 1.0,
            formant_shift: 1.0,
            reverb: ReverbKind::None,
            reverb_mix: None,
            room_size: None,
            damping: None,
            seed: 0,
        }
    }
}

fn is_false(v: &bool) -> bool {
    !*v
}

fn check(name: &'static str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(Error::invalid(name, value, format!("expected {lo}-{hi}")))
    }
}

impl SynthConfig {
    /// Checks every field; the error names the first bad one and its accepted range.
    pub fn validate(&self) -> Result<()> {
        check("tempo", self.tempo, 0.25, 4.0)?;
        if let Some(w) = self.pause_weight {
            check("pause weight", w, 0.0, 20.0)?;
            if self.pause_only {
                return Err(Error::invalid(
                    "pause weight",
                    "with pause-only",
                    "one of them (pause-only is the limit of a large weight)",
                ));
            }
        }
        if self.retimes_pauses() && !self.follows_time_map() {
            return Err(Error::invalid(
                if self.pause_only {
                    "pause-only"
                } else {
                    "pause weight"
                },
                "with a pitch control or a synthetic excitation",
                "expected the residual excitation with the pitch kept (re-timed by WSOLA)",
            ));
        }
        check("pitch scale", self.pitch_scale, 0.25, 4.0)?;
        if let Some(hz) = self.pitch_hz {
            check("pitch", hz, 20.0, 1000.0)?;
        }
        if let Some(hz) = self.pitch_median_hz {
            check("median pitch", hz, 20.0, 1000.0)?;
        }
        if self.pitch_hz.is_some() && self.pitch_median_hz.is_some() {
            return Err(Error::invalid(
                "pitch",
                "both a fixed pitch and a median pitch",
                "give one of them",
            ));
        }
        check("intonation", self.intonation, 0.0, 3.0)?;
        check("formant shift", self.formant_shift, 0.6, 1.6)?;
        for (name, value) in [
            ("reverb mix", self.reverb_mix),
            ("room size", self.room_size),
            ("damping", self.damping),
        ] {
            if let Some(v) = value {
                check(name, v, 0.0, 1.0)?;
            }
        }
        Ok(())
    }

    /// Whether the pauses are re-timed apart from the speech ([`Self::pause_only`] or
    /// [`Self::pause_weight`]): the synthesis then needs the file's time map.
    pub fn retimes_pauses(&self) -> bool {
        self.pause_only || self.pause_weight.is_some()
    }

    /// Whether the pitch contour is left exactly as analysed.
    pub fn keeps_pitch(&self) -> bool {
        self.pitch_scale == 1.0
            && self.pitch_hz.is_none()
            && self.pitch_median_hz.is_none()
            && self.intonation == 1.0
    }

    /// The output F0 for an analysed F0, given the input's median F0 (both Hz).
    pub fn map_f0(&self, f0_hz: f64, median_hz: f64) -> f64 {
        if let Some(hz) = self.pitch_hz {
            return hz * self.pitch_scale;
        }
        let centre = self.pitch_median_hz.unwrap_or(median_hz) * self.pitch_scale;
        if self.intonation == 1.0 && self.pitch_median_hz.is_none() {
            return f0_hz * self.pitch_scale;
        }
        centre * (f0_hz / median_hz).powf(self.intonation)
    }

    /// Number of output samples for `input_len` input samples: round(len / tempo) (with
    /// [`Self::pause_only`] too).
    pub fn output_len(&self, input_len: usize) -> usize {
        (input_len as f64 / self.tempo).round() as usize
    }
}

/// A reusable synthesizer.
#[derive(Clone, Debug)]
pub struct Synthesizer {
    config: SynthConfig,
}

impl Synthesizer {
    /// Builds a synthesizer after validating the configuration.
    pub fn new(config: SynthConfig) -> Result<Self> {
        config.validate()?;
        Ok(Synthesizer { config })
    }

    /// The configuration this synthesizer was built with.
    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    /// Where each output sample's source lies for `analysis`: the constant tempo, or with
    /// [`SynthConfig::pause_only`] the pause-only map of its frame levels and what it did.
    pub fn time_map(&self, analysis: &Analysis) -> (pauses::TimeMap, Option<pauses::PauseReport>) {
        if !self.config.retimes_pauses() {
            return (pauses::TimeMap::Constant(self.config.tempo), None);
        }
        let rms: Vec<f64> = analysis.frames.iter().map(|f| f.rms).collect();
        self.time_map_of_levels(
            &analysis.config,
            &rms,
            analysis.loud_level,
            analysis.signal.len(),
        )
    }

    /// [`Self::time_map`] from the frame levels `rms` of a signal of `input_len` samples
    /// analysed with `analysis` (loud level `loud_level`).
    pub fn time_map_of_levels(
        &self,
        analysis: &crate::analysis::AnalysisConfig,
        rms: &[f64],
        loud_level: f64,
        input_len: usize,
    ) -> (pauses::TimeMap, Option<pauses::PauseReport>) {
        if !self.config.retimes_pauses() {
            return (pauses::TimeMap::Constant(self.config.tempo), None);
        }
        let gate = vocoder::silence_gate_of(loud_level, analysis.silence_db);
        let (map, report) = pauses::pause_map(
            rms,
            &crate::analysis::FrameGrid::new(analysis),
            f64::from(analysis.sample_rate_hz),
            gate,
            input_len,
            self.config.tempo,
            self.config.pause_weight,
        );
        (map, Some(report))
    }

    /// Synthesizes audio at the analysis rate from `analysis`: `config.output_len` samples, plus
    /// the reverb's tail when there is one. This is [`stream`](Self::stream) run over the whole
    /// analysis as one block (with its median F0 and its loud level).
    pub fn synthesize(&mut self, analysis: &Analysis) -> Vec<f64> {
        let median = if self.config.needs_median_f0() {
            median_of(analysis.frames.iter().filter_map(|f| f.f0_hz).collect())
        } else {
            None
        };
        let map = self.time_map(analysis).0;
        let mut stream = self
            .stream_with_map(&analysis.config, median, analysis.loud_level, map)
            .expect("an analysis's configuration is valid");
        let mut out = Vec::with_capacity(self.config.output_len(analysis.signal.len()));
        for frame in &analysis.frames {
            let hop = frame.start_sample..frame.end_sample;
            let hop = FrameHop {
                frame,
                signal: &analysis.signal[hop.clone()],
                residual: &analysis.residual[hop],
            };
            stream.push(hop, &mut out);
        }
        stream.finish(&mut out);
        out
    }
}

/// Corner of the 4th-order Butterworth high-pass on synthetic excitations' output, Hz. The
/// all-pole envelope cannot follow the pre-emphasis notch at DC, so below the pre-emphasis
/// corner it overestimates the (pre-emphasised) spectrum and de-emphasis then boosts that
/// error by up to 1/(1 − μ)² (+36 dB at 50 Hz and 20 kHz): pulse trains and noise would come out
/// with a rumble and about 2 dB too loud. Speech has next to nothing below the lowest F0.
pub const SYNTHETIC_HIGH_PASS_HZ: f64 = 60.0;

/// Coefficients are re-interpolated every this many output samples (0.4 ms at 20 kHz: about 40
/// steps per 60 Hz frame, far too fine to hear; the normalized lattice is stable under any
/// steps).
const COEFFICIENT_BLOCK: usize = 8;

#[cfg(test)]
mod tests;
