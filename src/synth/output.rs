//! The output end of the synthesizer as a stream: the excitation through the synthesis lattice
//! (coefficients interpolated between frame centres at each block's source position, every
//! [`COEFFICIENT_BLOCK`] samples), de-emphasis, the 60 Hz high-pass of the synthetic
//! excitations and the reverb. Every one of them is causal: its state carries over, and the
//! reverb's tail is appended at the end.

use super::bands::HighPass;
use super::lattice::{LatticeSynthesis, StageCoefficients};
use super::queue::FrameQueue;
use super::residual::block_position;
use super::reverb::{Reverb, ReverbStream};
use super::{COEFFICIENT_BLOCK, Excitation, ReverbKind, SYNTHETIC_HIGH_PASS_HZ, SynthConfig};
use crate::tail::Tail;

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
            scratch: Vec::with_capacity(COEFFICIENT_BLOCK),
        }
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
            let Some(at) = frames.locate(block_position(self.block, self.tempo)) else {
                break;
            };
            let (a, b) = (frames.get(at.m0), frames.get(at.m1));
            self.stages.interpolate(&a.k, &a.c, &b.k, &b.c, at.w);
            self.scratch.clear();
            for n in start..end {
                let x = excitation.data[n - excitation.base];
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

    /// Appends the reverb's tail, if there is a reverb.
    pub fn finish(&mut self, out: &mut Vec<f64>) {
        if let Some(reverb) = self.reverb.take() {
            reverb.finish(out);
        }
    }
}
