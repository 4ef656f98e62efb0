//! The synthesizer a frame at a time, in bounded memory, for recordings of any length.
//!
//! [`SynthStream`] takes the frames (with their hop of the signal) as the streamed analysis
//! ([`crate::analysis::stream`]) hands them out and appends output samples as soon as they are
//! final. The output is the same, bit for bit, as [`Synthesizer::synthesize`] on the whole
//! analysis. What the whole-signal synthesis reads ahead, and how the stream waits for it:
//!
//! * **Coefficients** are interpolated between frame centres: an output block waits for the frame
//!   after its source position (the end frame is held once the stream is finished).
//! * **F0 gap filling** bridges unvoiced frames to the *next* voiced frame: a frame's pulse F0
//!   waits for the next voiced frame (or the end). Configurations whose pulse F0 does not depend
//!   on it (noise, residual, or a fixed `pitch_hz` with whole-frame mixing) never wait.
//! * **Pulses** write a few samples either side of their start: an excitation sample is final
//!   once the pulse search has passed it by [`PULSE_REACH`].
//! * **The median F0** (the `pitch_median_hz` and `intonation` controls) is a whole-file figure:
//!   the caller passes it in (e.g. from an extra analysis pass; [`super::median_of`]).
//! * Pre- and de-emphasis, the lattices, the 60 Hz high-pass and the reverb are causal: their
//!   state carries over, and the reverb's tail is appended by [`SynthStream::finish`].
//!
//! * **PSOLA** (the residual re-timed for a tempo or pitch change, [`super::psola`]): the
//!   residual goes to `PsolaStream`, which marks each voiced run once it has ended (the run's
//!   residual is held for the mark search), lays each synthesis mark once its neighbouring marks,
//!   the residual under its window and the gap-filled F0 around it (its period scale) are known,
//!   and hands on the re-timed residual once the last synthesis mark laid is more than
//!   [`super::psola::MAX_HALF_WINDOW_S`] past it.
//!
//! Not streamed (see [`SynthConfig::streams`]): the band-mixed vocoder ([`Mix::Bands`]).

use std::collections::VecDeque;

use super::bands::{BANDS, HighPass};
use super::excitation::{self, NoiseSource};
use super::formant::FormantShifter;
use super::lattice::{self, LatticeInverse, LatticeSynthesis, StageCoefficients};
use super::psola_stream::PsolaStream;
use super::reverb::{Reverb, ReverbStream};
use super::track::{Grid, GridPoint};
use super::{
    COEFFICIENT_BLOCK, Excitation, FrameTable, Mix, ReverbKind, SYNTHETIC_HIGH_PASS_HZ,
    SynthConfig, Synthesizer,
};
use crate::analysis::filter::pre_emphasis_coefficient;
use crate::analysis::{AnalysisConfig, Frame};
use crate::error::{Error, Result};
use crate::tail::Tail;

/// Samples before the pulse search's position that a pulse found there can still write to (a
/// pulse found at sample n starts after n − 1 and reaches back half a sinc kernel).
pub const PULSE_REACH: usize = 16;

/// What the synthesis keeps of one frame.
#[derive(Clone, Debug)]
struct Rec {
    /// Synthesis stages (formant-shifted when asked).
    k: Vec<f64>,
    c: Vec<f64>,
    /// Analysis stages, when they differ from the synthesis ones (the residual's inverse filter
    /// under a formant shift).
    analysis: Option<(Vec<f64>, Vec<f64>)>,
    level: f64,
    f0: Option<f64>,
    voiced: bool,
    /// Output F0 of the pulse train (valid once the frame is resolved).
    f0_hz: f64,
    /// Output F0 over input F0, the PSOLA period scale (valid once the frame is resolved).
    ratio: f64,
    pulse: [f64; BANDS],
    noise: [f64; BANDS],
}

/// The synthesizer fed frame by frame; see the [module documentation](self).
pub struct SynthStream {
    cfg: SynthConfig,
    order: usize,
    frames_per_sample: f64,
    rate: f64,
    mu: f64,
    median: Option<f64>,
    /// Whether a frame's pulse F0 waits for the next voiced frame.
    fills_gaps: bool,
    shifter: Option<FormantShifter>,

    frames: VecDeque<Rec>,
    frame_base: usize,
    /// Frames below this index have their final controls.
    resolved: usize,
    last_voiced: Option<(usize, f64)>,
    /// Signal samples received (the analysis rate).
    received: usize,
    finished: bool,

    /// Residual excitation: signal samples not yet through the inverse lattice.
    signal: VecDeque<f64>,
    emphasis_prev: f64,
    inverse: LatticeInverse,
    inverse_stages: StageCoefficients,
    inverse_block: usize,

    /// The residual re-timed by PSOLA (a tempo or pitch change of the residual excitation).
    psola: Option<PsolaStream>,

    /// The excitation, final below `final_end`.
    excitation: Tail,
    final_end: usize,
    /// Synthetic excitation: next sample of the pulse search, its phase, the noise.
    search: usize,
    phase: f64,
    noise: NoiseSource,

    stages: StageCoefficients,
    lattice: LatticeSynthesis,
    block: usize,
    de_emphasis_prev: f64,
    high_pass: Option<HighPass>,
    reverb: Option<ReverbStream>,
    scratch: Vec<f64>,
}

impl std::fmt::Debug for SynthStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SynthStream")
            .field("frames_held", &self.frames.len())
            .field("resolved", &self.resolved)
            .field("block", &self.block)
            .finish_non_exhaustive()
    }
}

impl SynthConfig {
    /// Whether [`Synthesizer::stream`] supports this configuration (same output as
    /// [`Synthesizer::synthesize`]): everything but the band-mixed vocoder.
    pub fn streams(&self) -> bool {
        match self.excitation {
            Excitation::Residual => true,
            Excitation::Vocoder => self.mix == Mix::None,
            Excitation::Noise | Excitation::Pulse => true,
        }
    }

    /// Whether the output F0 depends on the input's median F0 (a whole-file figure).
    pub fn needs_median_f0(&self) -> bool {
        self.excitation != Excitation::Noise
            && self.pitch_hz.is_none()
            && (self.pitch_median_hz.is_some() || self.intonation != 1.0)
    }
}

impl Synthesizer {
    /// A stream that synthesizes the frames of an analysis made with `analysis` as they come.
    ///
    /// `median_f0_hz` is the median F0 of the voiced frames of the whole input (`None` if none
    /// is voiced); it is read only when [`SynthConfig::needs_median_f0`]. Fails for the
    /// configurations [`SynthConfig::streams`] refuses.
    pub fn stream(
        &self,
        analysis: &AnalysisConfig,
        median_f0_hz: Option<f64>,
    ) -> Result<SynthStream> {
        let cfg = self.config.clone();
        if !cfg.streams() {
            return Err(Error::invalid(
                "synthesis",
                "a streamed band mixing",
                "not supported by the streaming synthesizer; use synthesize()",
            ));
        }
        let rate = f64::from(analysis.sample_rate_hz);
        let order = analysis.order;
        let synthetic = cfg.excitation != Excitation::Residual;
        let psola = (cfg.excitation == Excitation::Residual
            && !(cfg.tempo == 1.0 && cfg.keeps_pitch()))
        .then(|| PsolaStream::new(rate, Grid::frames_per_sample(analysis), cfg.tempo));
        let reverb = (cfg.reverb != ReverbKind::None).then(|| {
            Reverb::new(cfg.reverb, rate, cfg.room_size, cfg.damping, cfg.reverb_mix).into_stream()
        });
        Ok(SynthStream {
            order,
            frames_per_sample: Grid::frames_per_sample(analysis),
            rate,
            mu: pre_emphasis_coefficient(analysis.pre_emphasis_hz, rate),
            median: median_f0_hz,
            // PSOLA's period scale reads the gap-filled F0 (as `Synthesizer::stretched_residual`).
            fills_gaps: (matches!(cfg.excitation, Excitation::Vocoder | Excitation::Pulse)
                && cfg.pitch_hz.is_none())
                || psola.is_some(),
            shifter: (cfg.formant_shift != 1.0).then(FormantShifter::new),
            frames: VecDeque::new(),
            frame_base: 0,
            resolved: 0,
            last_voiced: None,
            received: 0,
            finished: false,
            signal: VecDeque::new(),
            emphasis_prev: 0.0,
            inverse: LatticeInverse::new(order),
            inverse_stages: StageCoefficients::identity(order),
            inverse_block: 0,
            psola,
            excitation: Tail::default(),
            final_end: 0,
            search: 0,
            phase: 0.5,
            noise: NoiseSource::new(cfg.seed),
            stages: StageCoefficients::identity(order),
            lattice: LatticeSynthesis::new(order),
            block: 0,
            de_emphasis_prev: 0.0,
            high_pass: synthetic.then(|| HighPass::new(SYNTHETIC_HIGH_PASS_HZ, rate)),
            reverb,
            scratch: Vec::with_capacity(COEFFICIENT_BLOCK),
            cfg,
        })
    }
}

impl SynthStream {
    /// Feeds the next frame with its hop of the analysed signal (as the analysis stream's sink
    /// receives them), appending the output samples that are final to `out`.
    pub fn push(&mut self, frame: &Frame, hop_signal: &[f64], out: &mut Vec<f64>) {
        if let Some(psola) = &mut self.psola {
            psola.push_frame(frame.start_sample, frame.end_sample, frame.f0_hz);
        }
        self.add_frame(frame);
        self.received += hop_signal.len();
        if self.cfg.excitation == Excitation::Residual {
            self.signal.extend(hop_signal.iter().copied());
        }
        self.advance(out);
    }

    /// Ends the input: appends the rest of the output, the reverb's tail included.
    pub fn finish(mut self, out: &mut Vec<f64>) {
        self.end(out);
    }

    fn end(&mut self, out: &mut Vec<f64>) {
        self.finished = true;
        let end = self.frame_base + self.frames.len();
        let trailing = self.last_voiced.map(|(_, f0)| f0);
        for m in self.resolved..end {
            self.resolve(m, trailing);
        }
        self.resolved = end;
        if end == 0 {
            return; // no frames: no output, not even a reverb tail
        }
        self.advance(out);
        debug_assert!(self.block * COEFFICIENT_BLOCK >= self.output_len());
        if let Some(reverb) = self.reverb.take() {
            reverb.finish(out);
        }
    }

    fn output_len(&self) -> usize {
        self.cfg.output_len(self.received)
    }

    fn add_frame(&mut self, frame: &Frame) {
        let k = frame.reflection.clone();
        let c: Vec<f64> = k.iter().map(|&k| lattice::cosine(k)).collect();
        let level = frame.gain / c.iter().product::<f64>();
        let (k, c, analysis) = match &mut self.shifter {
            None => (k, c, None),
            Some(shifter) => {
                let mut shifted = vec![0.0; self.order];
                shifter.shift(&frame.coefficients, self.cfg.formant_shift, &mut shifted);
                let sc = shifted.iter().map(|&k| lattice::cosine(k)).collect();
                (shifted, sc, Some((k, c)))
            }
        };
        self.frames.push_back(Rec {
            k,
            c,
            analysis,
            level,
            f0: frame.f0_hz,
            voiced: frame.voiced,
            f0_hz: 0.0,
            ratio: 1.0,
            pulse: [0.0; BANDS],
            noise: [1.0; BANDS],
        });
        let m = self.frame_base + self.frames.len() - 1;
        if !self.fills_gaps {
            self.resolve(m, None);
            self.resolved = m + 1;
        } else if let Some(f0) = frame.f0_hz {
            // Every frame since the last resolved one is bridged to this one (vocoder::fill_f0_gaps).
            for i in self.resolved..m {
                let filled = match self.last_voiced {
                    None => f0,
                    Some((a, fa)) => {
                        let (la, lb) = (fa.ln(), f0.ln());
                        let w = (i - a) as f64 / (m - a) as f64;
                        (la + w * (lb - la)).exp()
                    }
                };
                self.resolve(i, Some(filled));
            }
            self.resolve(m, Some(f0));
            self.resolved = m + 1;
            self.last_voiced = Some((m, f0));
        }
    }

    /// Sets frame `m`'s controls, given its gap-filled F0 (vocoder `Controls::new`).
    fn resolve(&mut self, m: usize, filled: Option<f64>) {
        let cfg = &self.cfg;
        let median = self.median;
        let rec = &mut self.frames[m - self.frame_base];
        let (on, off) = ([1.0; BANDS], [0.0; BANDS]);
        match cfg.excitation {
            Excitation::Noise | Excitation::Residual => {}
            Excitation::Pulse => (rec.pulse, rec.noise) = (on, off),
            Excitation::Vocoder => {
                if rec.voiced && rec.f0.is_some() {
                    (rec.pulse, rec.noise) = (on, off);
                }
            }
        }
        // With a fixed pitch the F0 is the same filled or not; the median is only read by the
        // controls that need it (the caller's).
        let filled = if self.fills_gaps { filled } else { rec.f0 };
        rec.f0_hz = match (filled, median.or(filled)) {
            (Some(f0), Some(median)) => cfg.map_f0(f0, median),
            _ => cfg.pitch_hz.map_or(0.0, |hz| hz * cfg.pitch_scale),
        };
        if self.psola.is_some() {
            rec.ratio = match (filled, median.or(filled)) {
                (Some(f0), Some(median)) => cfg.map_f0(f0, median) / f0,
                _ => 1.0,
            };
        }
    }

    /// Where source position `pos` falls, once the frames around it are resolved.
    fn locate(&self, pos: f64) -> Option<GridPoint> {
        if self.finished {
            let grid = Grid {
                frames_per_sample: self.frames_per_sample,
                count: self.resolved,
            };
            return Some(grid.locate(pos));
        }
        let u = pos * self.frames_per_sample - 0.5;
        if u <= 0.0 || u.is_nan() {
            return (self.resolved >= 1).then_some(GridPoint {
                m0: 0,
                m1: 0,
                w: 0.0,
            });
        }
        let m0 = u as usize;
        (m0 + 1 < self.resolved).then(|| GridPoint {
            m0,
            m1: m0 + 1,
            w: u - m0 as f64,
        })
    }

    fn rec(&self, m: usize) -> &Rec {
        &self.frames[m - self.frame_base]
    }

    /// Output samples known to exist.
    fn known_len(&self) -> usize {
        self.output_len()
    }

    fn advance(&mut self, out: &mut Vec<f64>) {
        if self.cfg.excitation == Excitation::Residual {
            self.residual_excitation();
            self.psola_excitation();
        } else {
            self.synthetic_excitation();
        }
        self.synthesize(out);
        // Forget what no later sample reads.
        let mut pos = (self.block * COEFFICIENT_BLOCK) as f64 * self.cfg.tempo;
        if let Some(psola) = &self.psola {
            pos = pos.min(psola.earliest_source());
        }
        let first = ((pos * self.frames_per_sample - 0.5).max(0.0) as usize).saturating_sub(2);
        let first = first.min(self.resolved.saturating_sub(2));
        while self.frame_base < first && !self.frames.is_empty() {
            self.frames.pop_front();
            self.frame_base += 1;
        }
        self.excitation.forget_below(self.block * COEFFICIENT_BLOCK);
    }

    /// The lattice residual of the pre-emphasised signal (`FrameTable::residual`).
    fn residual_excitation(&mut self) {
        loop {
            let start = self.inverse_block * COEFFICIENT_BLOCK;
            let end = if self.finished {
                (start + COEFFICIENT_BLOCK).min(self.received)
            } else {
                start + COEFFICIENT_BLOCK
            };
            if start >= end || end > self.received {
                break;
            }
            let Some(at) = self.locate(FrameTable::block_position(self.inverse_block, 1.0)) else {
                break;
            };
            let (a, b) = (
                &self.frames[at.m0 - self.frame_base],
                &self.frames[at.m1 - self.frame_base],
            );
            let ((k0, c0), (k1, c1)) = (
                a.analysis.as_ref().map_or((&a.k, &a.c), |(k, c)| (k, c)),
                b.analysis.as_ref().map_or((&b.k, &b.c), |(k, c)| (k, c)),
            );
            self.inverse_stages.interpolate(k0, c0, k1, c1, at.w);
            // Re-timed by PSOLA, the residual goes to its own buffer first.
            let residual = match &mut self.psola {
                Some(psola) => &mut psola.residual,
                None => &mut self.excitation,
            };
            residual.cover(end);
            for n in start..end {
                let Some(s) = self.signal.pop_front() else {
                    debug_assert!(false, "the signal has arrived");
                    break;
                };
                let e = s - self.mu * self.emphasis_prev;
                self.emphasis_prev = s;
                *residual.at(n) = self.inverse.tick(&self.inverse_stages, e);
            }
            if self.psola.is_none() {
                self.final_end = end;
            }
            self.inverse_block += 1;
        }
    }

    /// The residual re-timed pitch-synchronously (`Synthesizer::stretched_residual`).
    fn psola_excitation(&mut self) {
        let Some(mut psola) = self.psola.take() else {
            return;
        };
        let len = self.output_len();
        let finished = self.finished;
        let mut excitation = std::mem::take(&mut self.excitation);
        self.final_end = psola.advance(
            finished,
            len,
            |pos| {
                let at = self.locate(pos)?;
                let (a, b) = (
                    self.frames.get(at.m0.checked_sub(self.frame_base)?)?,
                    self.frames.get(at.m1.checked_sub(self.frame_base)?)?,
                );
                Some(a.ratio + at.w * (b.ratio - a.ratio))
            },
            &mut excitation,
        );
        self.excitation = excitation;
        self.psola = Some(psola);
    }

    /// Pulses and noise (`vocoder::excitation` for whole-frame mixing).
    fn synthetic_excitation(&mut self) {
        let len = self.known_len();
        let tempo = self.cfg.tempo;
        let finished = self.finished;
        let clamp = move |n: usize| {
            if finished {
                n.min(len.saturating_sub(1))
            } else {
                n
            }
        };
        let pulses = self.cfg.excitation != Excitation::Noise;
        if pulses {
            while self.search < len {
                let n = self.search;
                let Some(p) = self.locate(clamp(n) as f64 * tempo) else {
                    break;
                };
                let f0 = lerp(self.rec(p.m0).f0_hz, self.rec(p.m1).f0_hz, p.w);
                self.search += 1;
                if f0 <= 0.0 {
                    continue;
                }
                let step = f0 / self.rate;
                self.phase += step;
                if self.phase < 1.0 {
                    continue;
                }
                self.phase -= self.phase.floor();
                let start = n as f64 - self.phase / step;
                let period = self.rate / f0;
                let at = self
                    .locate(clamp(start.max(0.0) as usize) as f64 * tempo)
                    .expect("frames before a located one are located");
                let (a, b) = (&self.rec(at.m0).pulse, &self.rec(at.m1).pulse);
                let weights: [f64; BANDS] = std::array::from_fn(|i| a[i] + at.w * (b[i] - a[i]));
                if weights.iter().all(|&w| w == 0.0) {
                    continue;
                }
                let (_, hi) = excitation::pulse_support(self.cfg.pulse, start, period);
                self.excitation.cover(hi.max(0) as usize + 1);
                let base = self.excitation.base;
                debug_assert!(self.final_end as f64 <= (start - 8.0).ceil().max(0.0));
                excitation::add_pulse_at(
                    self.cfg.pulse,
                    start,
                    period,
                    weights[0],
                    &mut self.excitation.data,
                    base,
                );
            }
        }
        let limit = if !pulses || (self.finished && self.search >= len) {
            len
        } else {
            self.search.saturating_sub(PULSE_REACH)
        };
        while self.final_end < limit {
            let n = self.final_end;
            let Some(p) = self.locate(clamp(n) as f64 * tempo) else {
                break;
            };
            self.excitation.cover(n + 1);
            let (a, b) = (self.rec(p.m0), self.rec(p.m1));
            let level = lerp(a.level, b.level, p.w);
            let gain = lerp(a.noise[0], b.noise[0], p.w);
            let mut x = *self.excitation.at(n);
            if self.cfg.excitation != Excitation::Pulse {
                x += gain * self.noise.next_sample();
            }
            *self.excitation.at(n) = x * level;
            self.final_end += 1;
        }
    }

    /// The excitation through the synthesis lattice, de-emphasis, high-pass and reverb.
    fn synthesize(&mut self, out: &mut Vec<f64>) {
        loop {
            let start = self.block * COEFFICIENT_BLOCK;
            let end = if self.finished {
                (start + COEFFICIENT_BLOCK).min(self.output_len())
            } else {
                start + COEFFICIENT_BLOCK
            };
            if start >= end || end > self.final_end {
                break;
            }
            let Some(at) = self.locate(FrameTable::block_position(self.block, self.cfg.tempo))
            else {
                break;
            };
            let (a, b) = (
                &self.frames[at.m0 - self.frame_base],
                &self.frames[at.m1 - self.frame_base],
            );
            self.stages.interpolate(&a.k, &a.c, &b.k, &b.c, at.w);
            self.scratch.clear();
            for n in start..end {
                let x = self.excitation.data[n - self.excitation.base];
                let mut y = self.lattice.tick(&self.stages, x);
                y += self.mu * self.de_emphasis_prev;
                self.de_emphasis_prev = y;
                self.scratch.push(y);
            }
            if let Some(hp) = &mut self.high_pass {
                hp.process(&mut self.scratch);
            }
            match &mut self.reverb {
                Some(reverb) => reverb.push(&self.scratch, out),
                None => out.extend_from_slice(&self.scratch),
            }
            self.block += 1;
        }
    }
}

#[inline]
fn lerp(a: f64, b: f64, w: f64) -> f64 {
    a + w * (b - a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Analyzer;
    use crate::synth::PulseShape;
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
        let mut stream = synth.stream(&config, median).unwrap();
        let mut most_held = 0;
        {
            let mut sink = |f: Frame, s: &[f64], _: &[f64]| {
                stream.push(&f, s, &mut out);
                most_held = most_held.max(stream.frames.len());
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

    #[test]
    fn streamed_synthesis_equals_the_whole_file_synthesis() {
        let config = AnalysisConfig {
            frame_rate_hz: 100.0,
            window_ms: Some(20.0),
            ..AnalysisConfig::default()
        };
        let x = speech(config.sample_rate_hz);
        let mut analyzer = Analyzer::new(config).unwrap();
        let whole = analyzer.analyze(&x);
        let median = crate::synth::vocoder::median_f0(&whole);
        let robot = {
            let mut c = SynthConfig::default();
            crate::synth::Preset::named("robot")
                .unwrap()
                .settings
                .apply(&mut c);
            c
        };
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
        for (c, cfg) in configs.into_iter().enumerate() {
            assert!(cfg.streams(), "config {c}");
            let mut synth = Synthesizer::new(cfg).unwrap();
            let expected = synth.synthesize(&whole);
            assert!(expected.iter().any(|&v| v != 0.0));
            for max in [1, 7, 997, 0] {
                if max == 1 && c > 2 {
                    continue; // one sample at a time is slow; the first configurations cover it
                }
                let blocks = cuts(&mut rng, x.len(), max);
                let got = streamed(&mut analyzer, &synth, &x, &blocks, median);
                assert_eq!(got.len(), expected.len(), "config {c}, blocks {max}");
                assert!(got == expected, "config {c}, blocks {max}: samples differ");
            }
        }
    }

    #[test]
    fn streamed_psola_equals_the_whole_file_synthesis() {
        let config = AnalysisConfig {
            frame_rate_hz: 100.0,
            window_ms: Some(20.0),
            ..AnalysisConfig::default()
        };
        let x = speech(config.sample_rate_hz);
        let mut analyzer = Analyzer::new(config).unwrap();
        let whole = analyzer.analyze(&x);
        let median = crate::synth::vocoder::median_f0(&whole);
        let preset = |name| {
            let mut c = SynthConfig::default();
            crate::synth::Preset::named(name)
                .unwrap()
                .settings
                .apply(&mut c);
            c
        };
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
            pitch(0.7),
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
        for (c, cfg) in configs.into_iter().enumerate() {
            assert!(
                cfg.excitation == Excitation::Residual && cfg.streams(),
                "config {c}"
            );
            let mut synth = Synthesizer::new(cfg).unwrap();
            let expected = synth.synthesize(&whole);
            assert!(expected.iter().any(|&v| v != 0.0));
            for max in [1, 7, 997, 0] {
                if max == 1 && c > 1 {
                    continue; // one sample at a time is slow; the first configurations cover it
                }
                let blocks = cuts(&mut rng, x.len(), max);
                let got = streamed(&mut analyzer, &synth, &x, &blocks, median);
                assert_eq!(got.len(), expected.len(), "config {c}, blocks {max}");
                assert!(got == expected, "config {c}, blocks {max}: samples differ");
            }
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
                    tempo: 0.6,
                    pitch_scale: 1.3,
                    ..SynthConfig::default()
                },
                SynthConfig {
                    tempo: 2.5,
                    ..SynthConfig::default()
                },
            ] {
                let mut synth = Synthesizer::new(cfg).unwrap();
                let expected = synth.synthesize(&whole);
                let blocks = if len == 0 { vec![] } else { vec![1; len] };
                let got = streamed(&mut analyzer, &synth, &x, &blocks, None);
                assert_eq!(got, expected, "{len} samples");
            }
        }
    }

    #[test]
    fn band_mixing_is_refused() {
        let config = AnalysisConfig::default();
        let cfg = SynthConfig {
            excitation: Excitation::Vocoder,
            ..SynthConfig::default()
        };
        assert!(!cfg.streams());
        assert!(
            Synthesizer::new(cfg)
                .unwrap()
                .stream(&config, None)
                .is_err()
        );
        // PSOLA streams now.
        let stretch = SynthConfig {
            tempo: 1.5,
            ..SynthConfig::default()
        };
        assert!(stretch.streams());
    }
}
