//! The output end of the synthesizer as a stream: the excitation through the synthesis lattice
//! (coefficients interpolated between frame centres at each block's source position, every
//! [`COEFFICIENT_BLOCK`] samples), de-emphasis, the 60 Hz high-pass of the synthetic
//! excitations and the reverb. Every one of them is causal: its state carries over, and the
//! reverb's tail is appended at the end.

use super::bands::HighPass;
use super::lattice::{LatticeSynthesis, StageCoefficients};
use super::queue::FrameQueue;
use super::residual::{block_position, block_source};
use super::reverb::{Reverb, ReverbStream};
use super::{COEFFICIENT_BLOCK, Excitation, ReverbKind, SYNTHETIC_HIGH_PASS_HZ, SynthConfig};
use crate::tail::Tail;

/// Time constant of [`LevelMatch`]'s power averages, in seconds: slow, so the gain follows the
/// level the resampling loses or gains (a property of the voice's spectrum) and not the
/// syllables. Pitch round trip x1.2 then x1/1.2, PESQ-WB mean over the first file of each of
/// the 7 shared speakers: 3.06 with no level match, 2.81 at 0.02 s, 3.06 at 0.1 s, 3.12 at
/// 0.3 s, 3.13 at 1 s, 3.07 at 3 s.
pub(super) const LEVEL_MATCH_S: f64 = 1.0;

/// Keeps the output at the input's level under a pitch change by resampling (the resampled
/// residual moves its power across the band, where the synthesis filter's gain differs: x1.2
/// measured −2 dB, x2 −7 dB, x0.5 +3.7 dB on the slt sample without it). Per block: the output
/// power and the target power (the source frames' RMS, interpolated at the block's source
/// position) are averaged by the same one-pole smoother ([`LEVEL_MATCH_S`]), and the block is
/// scaled by the root of their ratio, limited to ±12 dB. Deterministic and causal, so streamed and whole-file outputs
/// agree.
#[derive(Clone, Debug)]
pub(super) struct LevelMatch {
    alpha: f64,
    target: f64,
    actual: f64,
}

impl LevelMatch {
    /// The matcher for blocks of `block` samples at `sample_rate_hz`.
    pub(super) fn new(block: usize, sample_rate_hz: f64) -> Self {
        LevelMatch {
            alpha: (-(block as f64) / (LEVEL_MATCH_S * sample_rate_hz)).exp(),
            target: 0.0,
            actual: 0.0,
        }
    }

    /// Scales `block` (output samples) towards `target_rms`, the source's RMS there.
    pub(super) fn apply(&mut self, block: &mut [f64], target_rms: f64) {
        if block.is_empty() {
            return;
        }
        let power = block.iter().map(|v| v * v).sum::<f64>() / block.len() as f64;
        let a = self.alpha;
        self.actual = a * self.actual + (1.0 - a) * power;
        self.target = a * self.target + (1.0 - a) * target_rms * target_rms;
        // Silence on either side: leave the block as it is.
        if self.actual <= 1e-12 || self.target <= 1e-12 {
            return;
        }
        let gain = (self.target / self.actual).sqrt().clamp(0.25, 4.0);
        for v in block.iter_mut() {
            *v *= gain;
        }
    }
}

/// The synthesis lattice, de-emphasis, high-pass and reverb, a block at a time.
#[derive(Debug)]
pub(super) struct OutputStage {
    tempo: f64,
    /// De-emphasis coefficient μ (the analysis's pre-emphasis).
    mu: f64,
    stages: StageCoefficients,
    lattice: LatticeSynthesis,
    /// The next output block.
    block: usize,
    de_emphasis_prev: f64,
    high_pass: Option<HighPass>,
    reverb: Option<ReverbStream>,
    /// The level kept by a gain (a pitch change by resampling).
    level: Option<LevelMatch>,
    scratch: Vec<f64>,
}

impl OutputStage {
    /// The stage for `cfg` with filters of order `order`, de-emphasis μ = `mu`, at
    /// `sample_rate_hz`.
    pub fn new(cfg: &SynthConfig, order: usize, mu: f64, sample_rate_hz: f64) -> Self {
        let synthetic = cfg.excitation != Excitation::Residual;
        OutputStage {
            tempo: cfg.tempo,
            mu,
            stages: StageCoefficients::identity(order),
            lattice: LatticeSynthesis::new(order),
            block: 0,
            de_emphasis_prev: 0.0,
            high_pass: synthetic.then(|| HighPass::new(SYNTHETIC_HIGH_PASS_HZ, sample_rate_hz)),
            reverb: (cfg.reverb != ReverbKind::None).then(|| {
                Reverb::new(
                    cfg.reverb,
                    sample_rate_hz,
                    cfg.room_size,
                    cfg.damping,
                    cfg.reverb_mix,
                )
                .into_stream()
            }),
            level: None,
            scratch: Vec::with_capacity(COEFFICIENT_BLOCK),
        }
    }

    /// Keeps the output at the source frames' level ([`LevelMatch`]).
    pub fn with_level_match(mut self, sample_rate_hz: f64) -> Self {
        self.level = Some(LevelMatch::new(COEFFICIENT_BLOCK, sample_rate_hz));
        self
    }

    /// Output samples handed on so far (whole blocks, but for the last).
    pub fn position(&self) -> usize {
        self.block * COEFFICIENT_BLOCK
    }

    /// Turns the excitation below `final_end` into output, appended to `out`; `len` is the
    /// output's length once `frames` is finished.
    pub fn advance(
        &mut self,
        frames: &FrameQueue,
        excitation: &Tail,
        positions: Option<&Tail>,
        final_end: usize,
        len: usize,
        out: &mut Vec<f64>,
    ) {
        loop {
            let start = self.block * COEFFICIENT_BLOCK;
            let end = if frames.finished {
                (start + COEFFICIENT_BLOCK).min(len)
            } else {
                start + COEFFICIENT_BLOCK
            };
            if start >= end || end > final_end {
                break;
            }
            // Re-timed by WSOLA, the block's coefficients are those of the source position its
            // middle sample came from: a piece of residual is filtered as where it was taken.
            let pos = match positions {
                Some(p) => {
                    let c = if frames.finished {
                        block_source(self.block, len)
                    } else {
                        start + COEFFICIENT_BLOCK / 2
                    };
                    p.data[c - p.base]
                }
                None => block_position(self.block, self.tempo),
            };
            let Some(at) = frames.locate(pos) else {
                break;
            };
            let (a, b) = (frames.get(at.m0), frames.get(at.m1));
            self.stages.interpolate(&a.k, &a.c, &b.k, &b.c, at.w);
            self.scratch.clear();
            self.scratch.extend_from_slice(
                &excitation.data[start - excitation.base..end - excitation.base],
            );
            self.lattice.block(&self.stages, &mut self.scratch);
            for y in &mut self.scratch {
                *y += self.mu * self.de_emphasis_prev;
                self.de_emphasis_prev = *y;
            }
            if let Some(level) = &mut self.level {
                level.apply(&mut self.scratch, a.rms + at.w * (b.rms - a.rms));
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

    /// Appends the reverb's tail, if there is a reverb.
    pub fn finish(&mut self, out: &mut Vec<f64>) {
        if let Some(reverb) = self.reverb.take() {
            reverb.finish(out);
        }
    }
}
