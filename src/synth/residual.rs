//! The residual excitation as a stream: the pre-emphasised signal through the inverse lattice,
//! its coefficients interpolated between frame centres and switched every
//! [`COEFFICIENT_BLOCK`] samples (the excitation the synthesis lattice turns back into the
//! pre-emphasised signal, to rounding error).

use std::collections::VecDeque;

use super::COEFFICIENT_BLOCK;
use super::lattice::{LatticeInverse, StageCoefficients};
use super::queue::FrameQueue;
use crate::tail::Tail;

/// The source position whose coefficients serve block `b` of samples read at `tempo` (the
/// middle of the block).
#[inline]
pub(super) fn block_position(b: usize, tempo: f64) -> f64 {
    ((b * COEFFICIENT_BLOCK) as f64 + 0.5 * (COEFFICIENT_BLOCK - 1) as f64) * tempo
}

/// The output sample whose source position sets block `b`'s coefficients when the excitation is
/// re-timed (its middle sample, or the last of a short final block of an output of `len`).
pub(super) fn block_source(b: usize, len: usize) -> usize {
    (b * COEFFICIENT_BLOCK + COEFFICIENT_BLOCK / 2).min(len.saturating_sub(1))
}

/// The signal through the inverse lattice, a block of [`COEFFICIENT_BLOCK`] samples at a time.
#[derive(Debug)]
pub(super) struct ResidualStage {
    /// Pre-emphasis coefficient μ.
    mu: f64,
    /// Signal samples received but not yet filtered.
    signal: VecDeque<f64>,
    /// Signal samples received in all.
    received: usize,
    emphasis_prev: f64,
    inverse: LatticeInverse,
    stages: StageCoefficients,
    block: usize,
}

impl ResidualStage {
    /// An empty stage for filters of order `order`, pre-emphasis μ = `mu`.
    pub fn new(order: usize, mu: f64) -> Self {
        ResidualStage {
            mu,
            signal: VecDeque::new(),
            received: 0,
            emphasis_prev: 0.0,
            inverse: LatticeInverse::new(order),
            stages: StageCoefficients::identity(order),
            block: 0,
        }
    }

    /// Takes the next samples of the analysed signal.
    pub fn push(&mut self, hop_signal: &[f64]) {
        self.signal.extend(hop_signal.iter().copied());
        self.received += hop_signal.len();
    }

    /// Filters every block whose samples and frames are known into `residual`; returns the end
    /// of the residual that is final. `finished`: the signal is complete.
    pub fn advance(&mut self, frames: &FrameQueue, finished: bool, residual: &mut Tail) -> usize {
        loop {
            let start = self.block * COEFFICIENT_BLOCK;
            let end = if finished {
                (start + COEFFICIENT_BLOCK).min(self.received)
            } else {
                start + COEFFICIENT_BLOCK
            };
            if start >= end || end > self.received {
                break;
            }
            let Some(at) = frames.locate(block_position(self.block, 1.0)) else {
                break;
            };
            let (k0, c0) = frames.get(at.m0).analysis_stages();
            let (k1, c1) = frames.get(at.m1).analysis_stages();
            self.stages.interpolate(k0, c0, k1, c1, at.w);
            residual.cover(end);
            let mut block = [0.0; COEFFICIENT_BLOCK];
            let block = &mut block[..end - start];
            for e in block.iter_mut() {
                let Some(s) = self.signal.pop_front() else {
                    debug_assert!(false, "the signal has arrived");
                    break;
                };
                *e = s - self.mu * self.emphasis_prev;
                self.emphasis_prev = s;
            }
            self.inverse.block(&self.stages, block);
            for (n, &e) in (start..end).zip(block.iter()) {
                *residual.at(n) = e;
            }
            self.block += 1;
        }
        (self.block * COEFFICIENT_BLOCK).min(self.received)
    }
}
