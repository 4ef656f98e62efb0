//! LP-PSOLA (Moulines & Charpentier 1990, on the prediction residual) as a stream: the
//! residual re-timed for a tempo or pitch change while the residual and frames arrive, for
//! [`super::SynthStream`].
//!
//! The pieces are those of the whole-signal reference (`psola::pitch_marks`, `psola::overlap_add`),
//! fed as the data arrives:
//!
//! * **Marks** ([`psola::MarkTrack`]): an unvoiced frame is marked as it arrives; a voiced run
//!   once it has ended and its residual is in (the mark search is a dynamic programme over the
//!   whole run, so the run's residual is held: memory bounded by the longest voiced run).
//! * **Synthesis marks** ([`psola::OverlapAdd`]): each is laid once its analysis mark's
//!   neighbours are known, the period scale at it is (the frames around it have their gap-filled
//!   F0: the caller's), and the residual under its window has arrived.
//! * **Output**: synthesis marks are laid in non-decreasing output time and no window reaches
//!   back more than [`psola::MAX_HALF_WINDOW_S`], so an excitation sample is final once the last
//!   laid mark is that far (plus a sample) past it.

use std::collections::VecDeque;

use super::psola::{self, Mark, MarkTrack, Next, OverlapAdd};
use crate::analysis::FrameGrid;
use crate::tail::Tail;

/// The residual re-timed pitch-synchronously, fed a frame and a residual sample at a time.
#[derive(Clone, Debug)]
pub(crate) struct PsolaStream {
    rate_hz: f64,
    tempo: f64,
    track: MarkTrack,
    marks_complete: bool,
    /// The residual, final below its end.
    pub(crate) residual: Tail,
    marks: VecDeque<Mark>,
    marks_base: usize,
    ola: OverlapAdd,
    done: bool,
    /// The re-timed residual; samples below `emitted` are handed on.
    out: Tail,
    emitted: usize,
    /// Samples a segment could not add because they were handed on or forgotten already (the
    /// bounds above make it 0; the tests check it).
    pub(crate) missed: usize,
}

impl PsolaStream {
    /// A stream at `rate_hz` on the frame grid `grid`, output sample n
    /// reading the source around n · `tempo`.
    pub(crate) fn new(rate_hz: f64, grid: FrameGrid, tempo: f64) -> Self {
        PsolaStream {
            rate_hz,
            tempo,
            track: MarkTrack::new(rate_hz, grid),
            marks_complete: false,
            residual: Tail::default(),
            marks: VecDeque::new(),
            marks_base: 0,
            ola: OverlapAdd::new(),
            done: false,
            out: Tail::default(),
            emitted: 0,
            missed: 0,
        }
    }

    /// Adds the next frame's hop `start..end` and F0.
    pub(crate) fn push_frame(&mut self, start: usize, end: usize, f0_hz: Option<f64>) {
        self.track.push_frame(start, end, f0_hz);
    }

    /// The earliest source position (samples) at which later synthesis marks ask for the period
    /// scale.
    pub(crate) fn earliest_source(&self) -> f64 {
        let j = self.ola.j;
        if j >= self.marks_base && j < self.marks_base + self.marks.len() {
            self.marks[j - self.marks_base].position
        } else {
            self.track.keep_from() as f64
        }
    }

    /// Lays every synthesis mark that can be laid and moves the final re-timed samples to
    /// `excitation` (which they extend from the previous end); returns the new end.
    ///
    /// `len` is the output length if `finished` (no more frames come and the residual is
    /// complete), else a lower bound of it; `period_scale(source position)` is the output F0 over
    /// the input F0 there, `None` where not yet known.
    pub(crate) fn advance(
        &mut self,
        finished: bool,
        len: usize,
        period_scale: impl Fn(f64) -> Option<f64>,
        excitation: &mut Tail,
    ) -> usize {
        let residual_base = self.residual.base;
        let residual_end = self.residual.end();
        if !self.marks_complete {
            self.marks_complete = self.track.run(
                &self.residual.data,
                residual_base,
                finished,
                &mut self.marks,
            );
        }
        while !self.done {
            let marks = self.marks.make_contiguous();
            let next = self.ola.next(
                marks,
                self.marks_base,
                self.marks_complete,
                len,
                finished,
                self.rate_hz,
                self.tempo,
                &period_scale,
            );
            match next {
                Next::Done => self.done = true,
                Next::Wait => break,
                Next::Segment(segment, state) => {
                    // Every residual sample the window reads (and the one after, for the
                    // interpolation) must be final.
                    if !finished && segment.centre + segment.halves.1 + 2.0 > residual_end as f64 {
                        break;
                    }
                    let hi = (segment.at + segment.halves.1).floor();
                    if hi >= 0.0 {
                        self.out.cover((hi as usize).saturating_add(1));
                    }
                    // Samples handed on already are out of reach (counted as missed).
                    let held = self.emitted.max(self.out.base);
                    let out_end = self.out.end().max(held);
                    self.out.cover(out_end);
                    let out = &mut self.out.data[held - self.out.base..];
                    self.missed +=
                        psola::add_segment(&self.residual.data, residual_base, &segment, out, held);
                    self.ola = state;
                }
            }
        }
        let bound = if self.done {
            len
        } else {
            let reach = psola::MAX_HALF_WINDOW_S * self.rate_hz + 1.0;
            let b = (self.ola.last_t - reach).floor();
            if b > 0.0 { (b as usize).min(len) } else { 0 }
        };
        let from = self.emitted;
        if bound > from {
            self.out.cover(bound);
            excitation.cover(bound);
            excitation.data[from - excitation.base..bound - excitation.base]
                .copy_from_slice(self.out.slice(from, bound));
            self.emitted = bound;
        }
        // Forget what no later mark or segment reads.
        self.out.forget_below(self.emitted);
        let j = self.ola.j;
        while self.marks_base + 1 < j && !self.marks.is_empty() {
            self.marks.pop_front();
            self.marks_base += 1;
        }
        let segments_from = match j.checked_sub(1) {
            Some(i) if i >= self.marks_base && i < self.marks_base + self.marks.len() => {
                (self.marks[i - self.marks_base].position.floor().max(0.0) as usize)
                    .saturating_sub(2)
            }
            _ if self.marks_complete && self.marks.is_empty() => usize::MAX,
            _ => 0,
        };
        let keep = segments_from.min(self.track.keep_from());
        self.residual.forget_below(keep);
        self.emitted
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Frames of an 80-sample hop at 16 kHz, as (count, voiced, silent) pieces: unvoiced
    /// frames carry noise, voiced ones pulses 60 samples apart (or silence, where the mark search
    /// finds no chain and leaves a gap).
    #[allow(clippy::type_complexity)]
    fn frames_of(pieces: &[(usize, bool, bool)]) -> (Vec<(usize, usize, Option<f64>)>, Vec<f64>) {
        let hop = 80;
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
        let mut frames = Vec::new();
        let mut residual = Vec::new();
        let mut m = 0;
        for &(count, voiced, silent) in pieces {
            for _ in 0..count {
                let f0 = voiced.then_some(16_000.0 / 60.0);
                frames.push((m * hop, (m + 1) * hop, f0));
                for n in 0..hop {
                    let pulse = if (m * hop + n) % 60 == 0 { 1.0 } else { 0.0 };
                    residual.push(match (silent, voiced) {
                        (true, _) => 0.0,
                        (false, true) => pulse + rng.random_range(-0.05..0.05),
                        (false, false) => rng.random_range(-0.3..0.3),
                    });
                }
                m += 1;
            }
        }
        (frames, residual)
    }

    #[test]
    fn a_long_markless_gap_streams_as_the_whole_file_overlap_add() {
        let rate = 16_000.0;
        // A voiced run, one unvoiced frame too short for a mark, a 1.5 s voiced run without
        // marks: the mark after it, taken at a raised pitch, has a 1.5 s window before it.
        let pieces = [
            (80, false, false),
            (60, true, false),
            (1, false, false),
            (300, true, true),
            (30, false, false),
            (60, true, false),
            (40, false, false),
        ];
        let (frames, residual) = frames_of(&pieces);
        // The 80-sample hop of `frames_of`.
        let grid = FrameGrid::new(&crate::AnalysisConfig {
            sample_rate_hz: 16_000,
            frame_rate_hz: 200.0,
            ..crate::AnalysisConfig::default()
        });
        for (tempo, scale) in [(0.8, 1.3), (1.0, 1.6), (0.5, 1.0), (2.0, 1.3), (3.5, 0.8)] {
            let mut track = MarkTrack::new(rate, grid);
            for &(s, e, f0) in &frames {
                track.push_frame(s, e, f0);
            }
            let mut marks = Vec::new();
            track.run(&residual, 0, true, &mut marks);
            let widest = marks
                .windows(2)
                .map(|w| w[1].position - w[0].position)
                .fold(0.0, f64::max);
            assert!(widest > 1.4 * rate, "widest gap {widest}");
            let len = (residual.len() as f64 / tempo).round() as usize;
            let scale_at = |_: f64| scale;
            let expected = psola::overlap_add(&residual, &marks, rate, tempo, len, scale_at);
            let mut stream = PsolaStream::new(rate, grid, tempo);
            let mut got = Tail::default();
            for &(s, e, f0) in &frames {
                stream.push_frame(s, e, f0);
                stream.residual.data.extend_from_slice(&residual[s..e]);
                let held = (e as f64 / tempo).round() as usize;
                stream.advance(false, held, |p| Some(scale_at(p)), &mut got);
            }
            stream.advance(true, len, |p| Some(scale_at(p)), &mut got);
            assert_eq!(stream.missed, 0, "tempo {tempo}, scale {scale}");
            assert_eq!(got.base, 0);
            assert!(
                got.data == expected,
                "tempo {tempo}, scale {scale}: samples differ"
            );
        }
    }
}
