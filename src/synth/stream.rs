//! The synthesizer a frame at a time, in bounded memory, for recordings of any length: the one
//! synthesis engine ([`Synthesizer::synthesize`] is this stream run over one block).
//!
//! [`SynthStream`] takes the frames (with their hops of the signal and of the analysis
//! residual) as the streamed analysis ([`crate::analysis::stream`]) hands them out and appends
//! output samples as soon as they are final. It is a chain of small stages, each with a "final
//! up to" position that the next one waits for:
//!
//! 1. the **frame queue** ([`super::queue`]): what synthesis keeps of each frame, its F0 carried
//!    through unvoiced gaps (which waits for the next voiced frame), its controls once resolved,
//!    and where a source position falls between frames (coefficients and controls are
//!    interpolated between frame centres, so a sample waits for the frame after its source
//!    position; the end frame is held once the stream is finished);
//! 2. the **excitation**: the residual through the inverse lattice ([`super::residual`]),
//!    re-timed pitch-synchronously for a tempo or pitch change ([`super::psola_stream`]: a voiced
//!    run is marked once it has ended, a synthesis mark laid once the residual under its window
//!    and the period scale around it are known, a sample final once the last mark laid is
//!    [`super::psola::MAX_HALF_WINDOW_S`] past it), or pulses and noise, mixed per band
//!    ([`super::vocoder`]: band voicing waits for its correlation window);
//! 3. the **output** ([`super::output`]): the synthesis lattice, de-emphasis, the high-pass of
//!    the synthetic excitations and the reverb, all causal; the reverb's tail is appended by
//!    [`SynthStream::finish`].
//!
//! Two figures are whole-file: the median F0 (read by the `pitch_median_hz` and `intonation`
//! controls, [`super::median_of`]) and the loud level (the silence gate of the band voicing);
//! the caller passes them in, e.g. from a first pass ([`crate::analysis::measure_file`]).
//! Every configuration streams.

use super::output::OutputStage;
use super::pauses::TimeMap;
use super::psola_stream::{PsolaStream, Retiming};
use super::queue::FrameQueue;
use super::residual::ResidualStage;
use super::vocoder::VocoderStage;
use super::wsola::PITCH_BANDWIDTH_EXPANSION;
use super::{Excitation, SynthConfig, Synthesizer};
use crate::analysis::filter::pre_emphasis_coefficient;
use crate::analysis::{AnalysisConfig, FrameGrid, FrameHop};
use crate::error::{Error, Result};
use crate::tail::Tail;

/// The synthesizer fed frame by frame; see the module documentation.
pub struct SynthStream {
    cfg: SynthConfig,
    /// Where each output sample's source lies (the tempo, or the pause-only map).
    map: TimeMap,
    median: Option<f64>,
    frames: FrameQueue,
    /// Signal samples received (the analysis rate).
    received: usize,
    /// The residual excitation's inverse lattice (the residual excitation only).
    residual: Option<ResidualStage>,
    /// The residual re-timed by PSOLA (a tempo or pitch change of the residual excitation).
    psola: Option<PsolaStream>,
    /// Pulses and noise (the synthetic excitations).
    vocoder: Option<VocoderStage>,
    /// The excitation, final below `final_end`.
    excitation: Tail,
    /// Re-timed by PSOLA: the source position each excitation sample came from (the synthesis
    /// filter follows it).
    positions: Tail,
    final_end: usize,
    output: OutputStage,
}

impl std::fmt::Debug for SynthStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SynthStream")
            .field("frames_held", &self.frames.held())
            .field("resolved", &self.frames.resolved)
            .field("output", &self.output.position())
            .finish_non_exhaustive()
    }
}

impl SynthConfig {
    /// Whether the output F0 depends on the input's median F0 (a whole-file figure).
    pub fn needs_median_f0(&self) -> bool {
        self.excitation != Excitation::Noise
            && self.pitch_hz.is_none()
            && (self.pitch_median_hz.is_some() || self.intonation != 1.0)
    }

    /// Whether the synthesis mixes pulses and noise per frequency band (the vocoder with
    /// [`super::Mix::Bands`]), reading the analysis residual and the file's loud level.
    pub fn mixes_bands(&self) -> bool {
        self.excitation == Excitation::Vocoder && self.mix == super::Mix::Bands
    }

    /// Whether synthesis reads the analysed voicing and F0: the synthetic excitations do, and so
    /// does LP-PSOLA (its marks and period scale). The residual excitation, as it is or re-timed
    /// by WSOLA (with or without resampling), reads only the envelope, so its analysis needs no
    /// pitch search ([`super::file::synthesize_stream`] then makes one pass, not two).
    pub(crate) fn reads_f0(&self) -> bool {
        self.excitation != Excitation::Residual || self.retiming() == Retiming::Psola
    }

    /// Whether the residual is re-timed by WSOLA with the pitch kept: the one path that follows
    /// a varying tempo (the pauses' time map, [`super::pauses`]).
    pub(crate) fn follows_time_map(&self) -> bool {
        self.excitation == Excitation::Residual && self.keeps_pitch()
    }

    /// Whether the residual is re-timed (a tempo or pitch change of the residual excitation).
    fn retimes_residual(&self) -> bool {
        self.excitation == Excitation::Residual && !(self.tempo == 1.0 && self.keeps_pitch())
    }

    /// How the residual is re-timed: by WSOLA with the pitch kept; by WSOLA and resampling for
    /// a constant pitch factor (`pitch_scale` alone); by LP-PSOLA for the pitch controls whose
    /// factor varies or depends on the whole file (a fixed pitch, a median, the intonation).
    pub(crate) fn retiming(&self) -> Retiming {
        if self.keeps_pitch() {
            Retiming::Wsola
        } else if self.pitch_hz.is_none()
            && self.pitch_median_hz.is_none()
            && self.intonation == 1.0
        {
            Retiming::WsolaResampled(self.pitch_scale)
        } else {
            Retiming::Psola
        }
    }
}

impl Synthesizer {
    /// A stream that synthesizes the frames of an analysis made with `analysis` as they come.
    ///
    /// `median_f0_hz` is the median F0 of the voiced frames of the whole input (`None` if none
    /// is voiced); it is read only when [`SynthConfig::needs_median_f0`]. `loud_level` is the
    /// input's loud level (the 99th-percentile frame RMS: [`crate::analysis::StreamInfo`]'s, or
    /// the [`crate::analysis::LoudnessMeter`]'s); it is read only when
    /// [`SynthConfig::mixes_bands`] (the silence gate of the band voicing).
    ///
    /// A [`SynthConfig::pause_only`] synthesizer needs the file's time map: see
    /// [`Self::stream_with_map`].
    pub fn stream(
        &self,
        analysis: &AnalysisConfig,
        median_f0_hz: Option<f64>,
        loud_level: f64,
    ) -> Result<SynthStream> {
        if self.config.retimes_pauses() {
            return Err(Error::invalid(
                "pause-only",
                "a stream without the file's pause map",
                "Synthesizer::stream_with_map with Synthesizer::time_map_of_levels",
            ));
        }
        self.stream_with_map(
            analysis,
            median_f0_hz,
            loud_level,
            TimeMap::Constant(self.config.tempo),
        )
    }

    /// [`Self::stream`] with output sample n reading the source around `map.source_at(n)`: the
    /// time map of [`Self::time_map_of_levels`] (a constant tempo without
    /// [`SynthConfig::pause_only`]), whose output length the stream ends at.
    pub fn stream_with_map(
        &self,
        analysis: &AnalysisConfig,
        median_f0_hz: Option<f64>,
        loud_level: f64,
        map: TimeMap,
    ) -> Result<SynthStream> {
        analysis.validate()?;
        let cfg = self.config.clone();
        match &map {
            TimeMap::Constant(t) if *t != cfg.tempo => {
                return Err(Error::invalid(
                    "time map",
                    format!("a constant tempo {t}"),
                    format!("the synthesizer's tempo {}", cfg.tempo),
                ));
            }
            TimeMap::Knots { .. } if !cfg.follows_time_map() => {
                return Err(Error::invalid(
                    "time map",
                    "a varying tempo with a pitch control or a synthetic excitation",
                    "the residual excitation with the pitch kept (re-timed by WSOLA)",
                ));
            }
            _ => {}
        }
        // A varying tempo is always re-timed (even where it averages 1).
        let retimes = cfg.retimes_residual() || matches!(map, TimeMap::Knots { .. });
        let rate = f64::from(analysis.sample_rate_hz);
        let order = analysis.order;
        let grid = FrameGrid::new(analysis);
        let mu = pre_emphasis_coefficient(analysis.pre_emphasis_hz, rate);
        let psola = match retimes {
            true => Some(PsolaStream::with_map(
                rate,
                grid,
                map.clone(),
                cfg.retiming(),
            )?),
            false => None,
        };
        // The band voicing reads the carried F0 even under a fixed pitch; LP-PSOLA's period
        // scale reads the gap-filled F0 (WSOLA reads no F0, so its frames never wait for one).
        let fills_gaps = (matches!(cfg.excitation, Excitation::Vocoder | Excitation::Pulse)
            && (cfg.pitch_hz.is_none() || cfg.mixes_bands()))
            || (psola.is_some() && cfg.retiming() == Retiming::Psola);
        let residual =
            (cfg.excitation == Excitation::Residual).then(|| ResidualStage::new(order, mu));
        let vocoder = (cfg.excitation != Excitation::Residual)
            .then(|| VocoderStage::new(&cfg, analysis, loud_level));
        let output = match (&psola, cfg.retiming()) {
            (Some(_), Retiming::WsolaResampled(_)) => {
                OutputStage::new(&cfg, order, mu, rate).with_level_match(rate)
            }
            _ => OutputStage::new(&cfg, order, mu, rate),
        };
        Ok(SynthStream {
            median: median_f0_hz,
            frames: match cfg.retiming() {
                Retiming::WsolaResampled(_) if psola.is_some() => {
                    FrameQueue::new(grid, order, fills_gaps, cfg.formant_shift)
                        .with_expansion(PITCH_BANDWIDTH_EXPANSION)
                }
                _ => FrameQueue::new(grid, order, fills_gaps, cfg.formant_shift),
            },
            received: 0,
            residual,
            psola,
            vocoder,
            excitation: Tail::default(),
            positions: Tail::default(),
            final_end: 0,
            output,
            cfg,
            map,
        })
    }
}

impl SynthStream {
    /// Feeds the next frame with its hop of the analysed signal and of the analysis residual
    /// (as the analysis stream's sink receives them), appending the output samples that are
    /// final to `out`.
    pub fn push(&mut self, hop: FrameHop<'_>, out: &mut Vec<f64>) {
        let FrameHop {
            frame,
            signal: hop_signal,
            residual: hop_residual,
        } = hop;
        if let Some(psola) = &mut self.psola {
            psola.push_frame(frame.start_sample, frame.end_sample, frame.f0_hz);
            psola.push_signal(hop_signal);
        }
        self.frames.push(frame);
        self.received += hop_signal.len();
        if let Some(residual) = &mut self.residual {
            residual.push(hop_signal);
        }
        if let Some(vocoder) = &mut self.vocoder {
            vocoder.push_residual(hop_residual);
        }
        self.advance(out);
    }

    /// Frames held (the tests bound it).
    #[cfg(test)]
    pub(crate) fn held_frames(&self) -> usize {
        self.frames.held()
    }

    /// Ends the input: appends the rest of the output, the reverb's tail included.
    pub fn finish(mut self, out: &mut Vec<f64>) {
        self.end(out);
    }

    fn end(&mut self, out: &mut Vec<f64>) {
        self.frames.finish();
        if self.frames.end() == 0 {
            return; // no frames: no output, not even a reverb tail
        }
        self.advance(out);
        debug_assert_eq!(self.frames.resolved, self.frames.end());
        debug_assert!(self.output.position() >= self.output_len());
        self.output.finish(out);
    }

    /// The output length for the signal received so far (the final one once finished).
    fn output_len(&self) -> usize {
        self.map.output_len(self.received)
    }

    /// Sets the controls of the filled frames that can be set, in order: the band mix (which
    /// may wait for more residual), then the output F0 and the PSOLA period scale.
    fn resolve_ready(&mut self) {
        let cfg = &self.cfg;
        let finished = self.frames.finished;
        while self.frames.resolved < self.frames.filled() {
            let m = self.frames.resolved;
            let rec = self.frames.get_mut(m);
            let partly = match &self.vocoder {
                None => None,
                Some(vocoder) => match vocoder.resolve(m, rec, finished) {
                    Some(partly) => partly,
                    None => break,
                },
            };
            let f0 = partly.or(rec.carried);
            // The median is only read by the controls that need it (the caller's).
            rec.f0_hz = match (f0, self.median.or(f0)) {
                (Some(f0), Some(median)) => cfg.map_f0(f0, median),
                _ => cfg.pitch_hz.map_or(0.0, |hz| hz * cfg.pitch_scale),
            };
            if self.psola.is_some() {
                let filled = rec.carried;
                rec.ratio = match (filled, self.median.or(filled)) {
                    (Some(f0), Some(median)) => cfg.map_f0(f0, median) / f0,
                    _ => 1.0,
                };
            }
            self.frames.resolved += 1;
        }
    }

    fn advance(&mut self, out: &mut Vec<f64>) {
        self.resolve_ready();
        let len = self.output_len();
        let finished = self.frames.finished;
        if let Some(residual) = &mut self.residual {
            // Re-timed by PSOLA, the residual goes to its own buffer first.
            match &mut self.psola {
                Some(psola) => {
                    residual.advance(&self.frames, finished, &mut psola.residual);
                    let frames = &self.frames;
                    self.final_end = psola.advance(
                        finished,
                        len,
                        |pos| {
                            let at = frames.locate(pos)?;
                            let (a, b) = (frames.try_get(at.m0)?, frames.try_get(at.m1)?);
                            Some(a.ratio + at.w * (b.ratio - a.ratio))
                        },
                        &mut self.excitation,
                        &mut self.positions,
                    );
                }
                None => {
                    self.final_end = residual.advance(&self.frames, finished, &mut self.excitation);
                }
            }
        }
        if let Some(vocoder) = &mut self.vocoder {
            self.final_end =
                vocoder.advance(&self.frames, &mut self.excitation, self.final_end, len);
        }
        let positions = self
            .psola
            .as_ref()
            .is_some_and(|p| p.follows_source())
            .then_some(&self.positions);
        self.output.advance(
            &self.frames,
            &self.excitation,
            positions,
            self.final_end,
            len,
            out,
        );
        // Forget what no later sample reads.
        let mut pos = self.map.source_at(self.output.position() as f64);
        if let Some(psola) = &self.psola {
            pos = pos.min(psola.earliest_source()).min(psola.earliest_read());
            let held = self.output.position().max(self.positions.base)..self.final_end;
            if !held.is_empty() {
                pos = self
                    .positions
                    .slice(held.start, held.end)
                    .iter()
                    .fold(pos, |m, &p| m.min(p));
            }
        }
        self.frames.forget_before(pos);
        self.excitation.forget_below(self.output.position());
        self.positions.forget_below(self.output.position());
        if let Some(vocoder) = &mut self.vocoder {
            vocoder.forget(&self.frames);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Analyzer;
    use crate::synth::PulseShape;
    use crate::synth::reference;
    use crate::synth::{Mix, ReverbKind};
    use rand::{RngExt, SeedableRng};

    fn speech(rate: u32) -> Vec<f64> {
        let audio = crate::read_audio(format!(
            "{}/samples/slt-fox-16k-s16.wav",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        let mut x = crate::audio::resample(&audio, rate).unwrap().samples;
        // A silence and a noise burst after it, so a long unvoiced gap is bridged too.
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        x.extend((0..rate / 3).map(|_| 0.0));
        x.extend((0..rate / 4).map(|_| rng.random_range(-0.05..0.05)));
        x.extend_from_within(..rate as usize);
        x
    }

    /// The streamed analysis and synthesis of `x` cut into `blocks`.
    fn streamed(
        analyzer: &mut Analyzer,
        synth: &Synthesizer,
        x: &[f64],
        blocks: &[usize],
        median: Option<f64>,
    ) -> Vec<f64> {
        let config = *analyzer.config();
        let mut meter = analyzer.loudness_meter();
        let mut i = 0;
        for &b in blocks {
            meter.push(&x[i..i + b]);
            i += b;
        }
        let loud = meter.finish();
        let mut out = Vec::new();
        let mut stream = synth.stream(&config, median, loud).unwrap();
        let (mut most_held, mut most_samples) = (0, 0);
        {
            let mut sink = |hop: FrameHop<'_>| {
                stream.push(hop, &mut out);
                most_held = most_held.max(stream.frames.held());
                if let Some(v) = &stream.vocoder {
                    most_samples = most_samples.max(v.held_samples());
                }
            };
            let mut analysis = analyzer.stream(loud);
            let mut i = 0;
            for &b in blocks {
                analysis.push(&x[i..i + b], &mut sink);
                i += b;
            }
            analysis.finish(&mut sink);
        }
        stream.end(&mut out);
        assert!(most_held < 400, "{most_held} frames held");
        // The band tracks keep a window of the residual, not the whole of it (the test signal's
        // longest unvoiced stretch above the gate is a quarter of a second).
        assert!(
            most_samples < 4 * crate::tail::COMPACT_SAMPLES,
            "{most_samples} samples held"
        );
        if let Some(psola) = &stream.psola {
            assert_eq!(
                psola.missed, 0,
                "PSOLA samples added after they were handed on"
            );
        }
        out
    }

    fn cuts(rng: &mut rand::rngs::ChaCha8Rng, len: usize, max: usize) -> Vec<usize> {
        let mut v = Vec::new();
        let mut left = len;
        while left > 0 {
            let b = match max {
                0 => rng.random_range(1..=30_000),
                m => m,
            }
            .min(left);
            v.push(b);
            left -= b;
        }
        v
    }

    /// Asserts that `cfg` streams the signal `x`, cut by [`cuts`] into blocks of at most each of
    /// `sizes` samples (0: random sizes), into exactly what the whole-file reference synthesizes
    /// from `whole`, and that [`Synthesizer::synthesize`] (the stream over one block) does too.
    #[allow(clippy::too_many_arguments)]
    fn assert_streams_as_synthesized(
        analyzer: &mut Analyzer,
        x: &[f64],
        whole: &crate::analysis::Analysis,
        median: Option<f64>,
        cfg: &SynthConfig,
        sizes: &[usize],
        rng: &mut rand::rngs::ChaCha8Rng,
        what: &str,
    ) {
        let mut synth = Synthesizer::new(cfg.clone()).unwrap();
        let expected = reference::synthesize(cfg, whole);
        assert!(expected.iter().any(|&v| v != 0.0), "{what}: silent");
        assert!(synth.synthesize(whole) == expected, "{what}: one block");
        for &max in sizes {
            let blocks = cuts(rng, x.len(), max);
            let got = streamed(analyzer, &synth, x, &blocks, median);
            assert_eq!(got.len(), expected.len(), "{what}, blocks {max}");
            assert!(got == expected, "{what}, blocks {max}: samples differ");
        }
    }

    /// Block sizes for [`assert_streams_as_synthesized`]; one sample at a time is slow, so only
    /// where `single` holds.
    fn sizes(single: bool) -> &'static [usize] {
        if single {
            &[1, 7, 997, 0]
        } else {
            &[7, 997, 0]
        }
    }

    #[test]
    fn streamed_synthesis_equals_the_whole_file_synthesis() {
        let (x, mut analyzer, whole, median) = speech_at_100_fps();
        let robot = preset("robot");
        let configs = [
            SynthConfig::default(),
            SynthConfig {
                formant_shift: 1.2,
                reverb: ReverbKind::Hall,
                ..SynthConfig::default()
            },
            robot,
            SynthConfig {
                excitation: Excitation::Vocoder,
                mix: Mix::None,
                pulse: PulseShape::Glottal,
                seed: 3,
                ..SynthConfig::default()
            },
            SynthConfig {
                excitation: Excitation::Vocoder,
                mix: Mix::None,
                intonation: 0.0,
                tempo: 0.7,
                formant_shift: 0.85,
                ..SynthConfig::default()
            },
            SynthConfig {
                excitation: Excitation::Pulse,
                pitch_median_hz: Some(140.0),
                intonation: 2.0,
                tempo: 1.6,
                reverb: ReverbKind::Tin,
                ..SynthConfig::default()
            },
            SynthConfig {
                excitation: Excitation::Noise,
                reverb: ReverbKind::Room,
                tempo: 3.1,
                ..SynthConfig::default()
            },
        ];
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for (c, cfg) in configs.iter().enumerate() {
            // One sample at a time for the first configurations.
            let sizes = sizes(c <= 2);
            let what = format!("config {c}");
            assert_streams_as_synthesized(
                &mut analyzer,
                &x,
                &whole,
                median,
                cfg,
                sizes,
                &mut rng,
                &what,
            );
        }
    }

    /// The bundled speech analysed at 100 frames/s with 20 ms windows: the signal, the
    /// analyzer, the whole-file analysis and its median F0.
    fn speech_at_100_fps() -> (Vec<f64>, Analyzer, crate::analysis::Analysis, Option<f64>) {
        let config = AnalysisConfig {
            frame_rate_hz: 100.0,
            window_ms: Some(20.0),
            ..AnalysisConfig::default()
        };
        let x = speech(config.sample_rate_hz);
        let mut analyzer = Analyzer::new(config).unwrap();
        let whole = analyzer.analyze(&x);
        let median = crate::synth::vocoder::median_f0(&whole);
        (x, analyzer, whole, median)
    }

    /// The settings of the preset `name`.
    fn preset(name: &str) -> SynthConfig {
        let mut c = SynthConfig::default();
        crate::synth::Preset::named(name)
            .unwrap()
            .settings
            .apply(&mut c);
        c
    }

    #[test]
    fn the_band_mixed_vocoder_streams_bit_for_bit() {
        let vocoder = SynthConfig {
            excitation: Excitation::Vocoder,
            ..SynthConfig::default()
        };
        assert_eq!(vocoder.mix, Mix::Bands);
        let configs = [
            vocoder.clone(),
            preset("android"),
            preset("monotone"),
            SynthConfig {
                formant_shift: 0.85,
                reverb: ReverbKind::Room,
                tempo: 0.7,
                pulse: PulseShape::Glottal,
                seed: 9,
                ..vocoder.clone()
            },
            SynthConfig {
                formant_shift: 1.3,
                reverb: ReverbKind::Hall,
                tempo: 1.9,
                pitch_hz: Some(120.0),
                ..vocoder.clone()
            },
        ];
        let analyses = [
            AnalysisConfig {
                frame_rate_hz: 100.0,
                window_ms: Some(20.0),
                ..AnalysisConfig::default()
            },
            // A hop far shorter than the window: frames wait for the band windows sample-finely.
            AnalysisConfig {
                frame_rate_hz: 400.0,
                window_ms: Some(30.0),
                ..AnalysisConfig::default()
            },
            // Fewer bands below Nyquist, a hop that is not a whole number of samples.
            AnalysisConfig {
                sample_rate_hz: 8000,
                order: 12,
                frame_rate_hz: 47.0,
                ..AnalysisConfig::default()
            },
        ];
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(12);
        for (a, config) in analyses.into_iter().enumerate() {
            let x = speech(config.sample_rate_hz);
            let mut analyzer = Analyzer::new(config).unwrap();
            let whole = analyzer.analyze(&x);
            let median = crate::synth::vocoder::median_f0(&whole);
            for (c, cfg) in configs.iter().enumerate() {
                assert!(cfg.mixes_bands(), "config {c}");
                let what = format!("analysis {a}, config {c}");
                let sizes = sizes(a == 0 && c <= 1);
                assert_streams_as_synthesized(
                    &mut analyzer,
                    &x,
                    &whole,
                    median,
                    cfg,
                    sizes,
                    &mut rng,
                    &what,
                );
            }
        }
    }

    #[test]
    fn streamed_psola_equals_the_whole_file_synthesis() {
        let (x, mut analyzer, whole, median) = speech_at_100_fps();
        let tempo = |tempo| SynthConfig {
            tempo,
            ..SynthConfig::default()
        };
        let pitch = |pitch_scale| SynthConfig {
            pitch_scale,
            ..SynthConfig::default()
        };
        let configs = [
            tempo(1.25),
            pitch(1.4),
            tempo(0.5),
            tempo(0.8),
            tempo(2.0),
            tempo(0.25),
            tempo(4.0),
            pitch(0.7),
            pitch(2.0),
            pitch(0.5),
            SynthConfig {
                tempo: 0.5,
                pitch_scale: 1.2,
                ..SynthConfig::default()
            },
            SynthConfig {
                pitch_median_hz: Some(180.0),
                ..SynthConfig::default()
            },
            SynthConfig {
                tempo: 1.25,
                pitch_scale: 1.4,
                formant_shift: 0.85,
                reverb: ReverbKind::Hall,
                ..SynthConfig::default()
            },
            SynthConfig {
                tempo: 0.8,
                pitch_scale: 0.7,
                formant_shift: 1.2,
                reverb: ReverbKind::Room,
                ..SynthConfig::default()
            },
            SynthConfig {
                tempo: 3.7,
                pitch_median_hz: Some(220.0),
                intonation: 2.0,
                ..SynthConfig::default()
            },
            preset("child"),
            preset("giant"),
        ];
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(13);
        for (c, cfg) in configs.iter().enumerate() {
            assert_eq!(cfg.excitation, Excitation::Residual, "config {c}");
            let what = format!("config {c}");
            assert_streams_as_synthesized(
                &mut analyzer,
                &x,
                &whole,
                median,
                cfg,
                sizes(c <= 1),
                &mut rng,
                &what,
            );
        }
    }

    #[test]
    fn short_and_empty_inputs_stream_as_they_synthesize() {
        let config = AnalysisConfig::default();
        let mut analyzer = Analyzer::new(config).unwrap();
        for len in [0, 1, 5, 40, 333, 700] {
            let x: Vec<f64> = (0..len).map(|i| (i as f64 * 0.3).sin() * 0.1).collect();
            let whole = analyzer.analyze(&x);
            for cfg in [
                SynthConfig::default(),
                SynthConfig {
                    excitation: Excitation::Pulse,
                    pitch_hz: Some(90.0),
                    reverb: ReverbKind::Plate,
                    tempo: 0.5,
                    ..SynthConfig::default()
                },
                SynthConfig {
                    excitation: Excitation::Vocoder,
                    tempo: 0.6,
                    ..SynthConfig::default()
                },
                SynthConfig {
                    tempo: 0.6,
                    pitch_scale: 1.3,
                    ..SynthConfig::default()
                },
                SynthConfig {
                    tempo: 2.5,
                    ..SynthConfig::default()
                },
            ] {
                let mut synth = Synthesizer::new(cfg.clone()).unwrap();
                let expected = reference::synthesize(&cfg, &whole);
                assert_eq!(
                    synth.synthesize(&whole),
                    expected,
                    "{len} samples, one block"
                );
                let blocks = if len == 0 { vec![] } else { vec![1; len] };
                let got = streamed(&mut analyzer, &synth, &x, &blocks, None);
                assert_eq!(got, expected, "{len} samples");
            }
        }
    }
}
