//! The synthesizer's frame queue: what synthesis keeps of each analysis frame, its F0 carried
//! through unvoiced gaps, and where an output sample's source position falls between frames.
//!
//! Frames arrive in order. A frame is *filled* once its carried F0 is known: the F0 of an
//! unvoiced frame is interpolated in log F0 between the voiced frames either side (the ends hold
//! the nearest voiced value), so it waits for the next voiced frame (or the end); configurations
//! whose pulse F0 does not depend on it never wait. A filled frame is *resolved* once its
//! excitation controls are set (by the stream: the band mix may wait for more residual). The
//! stages read frames only below the resolved mark, and the queue forgets the frames no later
//! sample reads.

use std::collections::VecDeque;

use super::bands::{BANDS, FilterKind};
use super::formant::FormantShifter;
use super::lattice;
use crate::analysis::{Frame, FrameGrid, GridPoint};

/// What the synthesis keeps of one frame.
#[derive(Clone, Debug)]
pub(super) struct SynthFrame {
    /// Synthesis stages (formant-shifted when asked): reflection coefficients and their
    /// cosines.
    pub k: Vec<f64>,
    pub c: Vec<f64>,
    /// Analysis stages, when they differ from the synthesis ones (the residual's inverse filter
    /// under a formant shift).
    pub analysis: Option<(Vec<f64>, Vec<f64>)>,
    /// RMS of the pre-emphasised frame, gain / Π c_i: the level of a synthetic excitation.
    pub level: f64,
    pub rms: f64,
    pub f0: Option<f64>,
    pub voiced: bool,
    /// The carried (gap-filled) F0, Hz (valid once the frame is filled).
    pub carried: Option<f64>,
    /// Output F0 of the pulse train (valid once the frame is resolved).
    pub f0_hz: f64,
    /// Output F0 over input F0, the PSOLA period scale (valid once the frame is resolved).
    pub ratio: f64,
    /// Per band: amplitude of the pulses √v_b and of the noise √(1 − v_b) (once resolved).
    pub pulse: [f64; BANDS],
    pub noise: [f64; BANDS],
    /// Band mixing: the noise shaping filter of `noise` and its kind (once resolved).
    pub noise_filter: Vec<f64>,
    pub noise_kind: FilterKind,
}

impl SynthFrame {
    /// The inverse-filter stages of the residual: the analysis's own.
    pub fn analysis_stages(&self) -> (&[f64], &[f64]) {
        self.analysis
            .as_ref()
            .map_or((&self.k, &self.c), |(k, c)| (k, c))
    }
}

/// The frames from the first one still read, in order; see the [module documentation](self).
#[derive(Debug)]
pub(super) struct FrameQueue {
    grid: FrameGrid,
    order: usize,
    /// Whether a frame's carried F0 waits for the next voiced frame.
    fills_gaps: bool,
    /// The formant shifter and its factor, when the synthesis filters are shifted.
    shifter: Option<(FormantShifter, f64)>,
    /// Bandwidth expansion γ of the filters (analysis and synthesis): a_k → γ^k a_k.
    expansion: Option<f64>,
    /// The expanded predictor coefficients of the frame being pushed (reused).
    expanded: Vec<f64>,
    frames: VecDeque<SynthFrame>,
    base: usize,
    /// Frames below this index have their carried F0.
    filled: usize,
    /// Frames below this index have their final controls.
    pub resolved: usize,
    last_voiced: Option<(usize, f64)>,
    /// No more frames come.
    pub finished: bool,
}

impl FrameQueue {
    /// An empty queue on `grid` for filters of order `order`; `fills_gaps`: whether carried F0s
    /// are gap-filled (else a frame's own F0 is its carried one); `formant_shift`: the factor the
    /// synthesis filters' formants are scaled by (1: the analysis's own).
    pub fn new(grid: FrameGrid, order: usize, fills_gaps: bool, formant_shift: f64) -> Self {
        FrameQueue {
            grid,
            order,
            fills_gaps,
            shifter: (formant_shift != 1.0).then(|| (FormantShifter::new(), formant_shift)),
            expansion: None,
            expanded: Vec::new(),
            frames: VecDeque::new(),
            base: 0,
            filled: 0,
            resolved: 0,
            last_voiced: None,
            finished: false,
        }
    }

    /// One past the last frame received.
    pub fn end(&self) -> usize {
        self.base + self.frames.len()
    }

    /// Frames below this index have their carried F0.
    pub fn filled(&self) -> usize {
        self.filled
    }

    /// How many frames are held.
    pub fn held(&self) -> usize {
        self.frames.len()
    }

    /// Frame `m` (held).
    pub fn get(&self, m: usize) -> &SynthFrame {
        &self.frames[m - self.base]
    }

    /// Frame `m` (held), to resolve.
    pub fn get_mut(&mut self, m: usize) -> &mut SynthFrame {
        &mut self.frames[m - self.base]
    }

    /// Frame `m` if it is still held.
    pub fn try_get(&self, m: usize) -> Option<&SynthFrame> {
        self.frames.get(m.checked_sub(self.base)?)
    }

    /// Expands every frame's formant bandwidths, analysis and synthesis filters alike:
    /// a_k → γ^k a_k moves every pole to γ times its radius.
    pub fn with_expansion(mut self, gamma: f64) -> Self {
        self.expansion = Some(gamma);
        self
    }

    /// Adds the next frame and fills what its F0 makes known.
    pub fn push(&mut self, frame: &Frame) {
        let mut k = frame.reflection.clone();
        let mut coefficients = &frame.coefficients[..];
        if let Some(gamma) = self.expansion {
            self.expanded.clear();
            let mut g = 1.0;
            self.expanded.extend(frame.coefficients.iter().map(|a| {
                g *= gamma;
                g * a
            }));
            // Poles at γ times a radius below 1 stay inside: the step-down cannot fail but on
            // rounding, where the frame keeps its own filter.
            let mut expanded_k = vec![0.0; k.len()];
            if crate::analysis::levinson::lpc_to_reflection(&self.expanded, &mut expanded_k) {
                k = expanded_k;
                coefficients = &self.expanded;
            }
        }
        let c: Vec<f64> = k.iter().map(|&k| lattice::cosine(k)).collect();
        let level = frame.gain / c.iter().product::<f64>();
        let (k, c, analysis) = match &mut self.shifter {
            None => (k, c, None),
            Some((shifter, factor)) => {
                let mut shifted = vec![0.0; self.order];
                shifter.shift(coefficients, *factor, &mut shifted);
                let sc = shifted.iter().map(|&k| lattice::cosine(k)).collect();
                (shifted, sc, Some((k, c)))
            }
        };
        self.frames.push_back(SynthFrame {
            k,
            c,
            analysis,
            level,
            rms: frame.rms,
            f0: frame.f0_hz,
            voiced: frame.voiced,
            carried: None,
            f0_hz: 0.0,
            ratio: 1.0,
            pulse: [0.0; BANDS],
            noise: [1.0; BANDS],
            noise_filter: Vec::new(),
            noise_kind: FilterKind::Identity,
        });
        let m = self.end() - 1;
        if !self.fills_gaps {
            self.fill(m, None);
            self.filled = m + 1;
        } else if let Some(f0) = frame.f0_hz {
            // Every frame since the last filled one is bridged to this one, in log F0.
            for i in self.filled..m {
                let filled = match self.last_voiced {
                    None => f0,
                    Some((a, fa)) => {
                        let (la, lb) = (fa.ln(), f0.ln());
                        let w = (i - a) as f64 / (m - a) as f64;
                        (la + w * (lb - la)).exp()
                    }
                };
                self.fill(i, Some(filled));
            }
            self.fill(m, Some(f0));
            self.filled = m + 1;
            self.last_voiced = Some((m, f0));
        }
    }

    /// Ends the input: the frames after the last voiced one hold its F0.
    pub fn finish(&mut self) {
        self.finished = true;
        let end = self.end();
        let trailing = self.last_voiced.map(|(_, f0)| f0);
        for m in self.filled..end {
            self.fill(m, trailing);
        }
        self.filled = end;
    }

    /// Sets frame `m`'s carried F0, given its gap-filled F0.
    fn fill(&mut self, m: usize, filled: Option<f64>) {
        let fills_gaps = self.fills_gaps;
        let rec = self.get_mut(m);
        // With a fixed pitch and whole-frame mixing the F0 is the same filled or not.
        rec.carried = if fills_gaps { filled } else { rec.f0 };
    }

    /// Where source position `pos` falls, once the frames around it are resolved.
    #[inline]
    pub fn locate(&self, pos: f64) -> Option<GridPoint> {
        if self.finished {
            Some(self.grid.locate(pos, self.resolved))
        } else {
            self.grid.locate_known(pos, self.resolved)
        }
    }

    /// Forgets the frames below the second frame before source position `pos`, and never one
    /// that is not resolved yet (nor the one before it).
    pub fn forget_before(&mut self, pos: f64) {
        let first = self.grid.frame_before(pos).saturating_sub(2);
        let first = first.min(self.resolved.saturating_sub(2));
        while self.base < first && !self.frames.is_empty() {
            self.frames.pop_front();
            self.base += 1;
        }
    }
}
