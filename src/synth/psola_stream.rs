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
//!
//! A tempo change with the pitch kept is re-timed by WSOLA instead ([`super::wsola`]): a frame
//! is laid once the signal and residual around its search range have arrived, the output below
//! the next frame's start is final, and each sample's source position is handed on with it, so
//! the synthesis filter takes the coefficients of where the residual came from.
//!
//! A constant pitch factor p ([`Retiming::WsolaResampled`]) runs the same WSOLA to p times the
//! output length and hands each final re-timed sample to [`wsola::PitchResample`], which
//! resamples it by 1/p (the crate's rate converter) and hands on what the converter gives, with
//! source positions interpolated at m · p.

use std::collections::VecDeque;

use super::pauses::TimeMap;
use super::psola::{self, Mark, MarkTrack, Next, OverlapAdd, SourceSums};
use super::wsola::{self, PitchResample, Wsola};
use crate::analysis::FrameGrid;
use crate::error::Result;
use crate::tail::Tail;

/// How the residual is re-timed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Retiming {
    /// LP-PSOLA: whole periods, moved and rescaled by the period scale (any pitch control).
    Psola,
    /// WSOLA: a tempo change with the pitch kept.
    Wsola,
    /// WSOLA to p times the length, then resampled by 1/p: pitch × p with the formants kept
    /// (a constant factor p).
    WsolaResampled(f64),
}

/// The residual re-timed pitch-synchronously, fed a frame and a residual sample at a time.
#[derive(Debug)]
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
    /// Over the same samples as `out`: Σ w·s and Σ w of the windows w over each (s the source
    /// sample read), for the source position the synthesis filter follows.
    source_position: Tail,
    source_weight: Tail,
    /// The lowest source position any sample not yet handed on reads: (output end, lowest
    /// source sample) of each laid segment still reaching past `emitted`.
    pending: VecDeque<(usize, f64)>,
    emitted: usize,
    /// A tempo change with the pitch kept is re-timed by WSOLA instead, which reads the
    /// signal (`signal`) for the waveform similarity.
    wsola: Option<Wsola>,
    signal: Tail,
    /// A pitch change with the formants kept: WSOLA re-times the residual to p times the output
    /// length (into `retimed`, samples `fed..` not yet converted) and this resamples it by 1/p.
    pitch: Option<PitchResample>,
    retimed: Tail,
    /// Samples a segment could not add because they were handed on or forgotten already (the
    /// bounds above make it 0; the tests check it).
    pub(crate) missed: usize,
}

impl PsolaStream {
    /// A stream at `rate_hz` on the frame grid `grid`, output sample n reading the source around
    /// n · `tempo`, re-timed by `retiming`.
    #[cfg(test)]
    pub(crate) fn new(
        rate_hz: f64,
        grid: FrameGrid,
        tempo: f64,
        retiming: Retiming,
    ) -> Result<Self> {
        Self::with_map(rate_hz, grid, TimeMap::Constant(tempo), retiming)
    }

    /// A stream at `rate_hz` on the frame grid `grid`, output sample n reading the source around
    /// `map.source_at(n)`, re-timed by `retiming`. Only WSOLA with the pitch kept follows a map
    /// that is not a constant tempo ([`super::pauses`]); the others read its first slope.
    pub(crate) fn with_map(
        rate_hz: f64,
        grid: FrameGrid,
        map: TimeMap,
        retiming: Retiming,
    ) -> Result<Self> {
        let pitch = match retiming {
            Retiming::WsolaResampled(p) => Some(PitchResample::new(p)?),
            _ => None,
        };
        let tempo = map.source_at(1.0);
        // WSOLA re-times to p times the output length: source n · tempo / p per re-timed sample.
        let (tempo, map) = match &pitch {
            Some(p) => (tempo / p.ratio(), TimeMap::Constant(tempo / p.ratio())),
            None => (tempo, map),
        };
        let wsola = (retiming != Retiming::Psola).then(|| Wsola::with_map(rate_hz, map));
        Ok(PsolaStream {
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
            source_position: Tail::default(),
            source_weight: Tail::default(),
            pending: VecDeque::new(),
            emitted: 0,
            wsola,
            signal: Tail::default(),
            pitch,
            retimed: Tail::default(),
            missed: 0,
        })
    }

    /// Adds the next frame's hop `start..end` and F0.
    pub(crate) fn push_frame(&mut self, start: usize, end: usize, f0_hz: Option<f64>) {
        if self.wsola.is_none() {
            self.track.push_frame(start, end, f0_hz);
        }
    }

    /// Whether the synthesis filter should follow the source positions handed on (WSOLA; the
    /// PSOLA periods are filtered at n · tempo).
    pub(crate) fn follows_source(&self) -> bool {
        self.wsola.is_some()
    }

    /// Adds the next hop of the analysed signal (read by WSOLA's similarity).
    pub(crate) fn push_signal(&mut self, hop: &[f64]) {
        if self.wsola.is_some() {
            self.signal.data.extend_from_slice(hop);
        }
    }

    /// The earliest source position (samples) at which later synthesis marks ask for the period
    /// scale.
    pub(crate) fn earliest_source(&self) -> f64 {
        if self.wsola.is_some() {
            return self.earliest_read();
        }
        let j = self.ola.j;
        if j >= self.marks_base && j < self.marks_base + self.marks.len() {
            self.marks[j - self.marks_base].position
        } else {
            self.track.keep_from() as f64
        }
    }

    /// The earliest source position any output sample not yet handed on may come from (the
    /// filter coefficients there must be kept): later segments read at most
    /// [`psola::MAX_HALF_WINDOW_S`] before their mark.
    pub(crate) fn earliest_read(&self) -> f64 {
        if let Some(w) = &self.wsola {
            let mut later = w.earliest_read() as f64 - 1.0;
            if let Some(p) = &self.pitch {
                later = later.min(p.earliest_position() - 1.0);
            }
            return self.pending.iter().fold(later, |m, &(_, s)| m.min(s));
        }
        let later = self.earliest_source() - psola::MAX_HALF_WINDOW_S * self.rate_hz - 1.0;
        self.pending.iter().fold(later, |m, &(_, s)| m.min(s))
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
        positions: &mut Tail,
    ) -> usize {
        if self.wsola.is_some() {
            return self.advance_wsola(finished, len, excitation, positions);
        }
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
                Next::Grain(segment, state) => {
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
                    self.source_position.cover(out_end);
                    self.source_weight.cover(out_end);
                    let from = held - self.out.base;
                    let out = &mut self.out.data[from..];
                    let mut sums = SourceSums {
                        position: &mut self.source_position.data[from..],
                        weight: &mut self.source_weight.data[from..],
                    };
                    self.missed += psola::add_segment(
                        &self.residual.data,
                        residual_base,
                        &segment,
                        out,
                        &mut sums,
                        held,
                    );
                    let reach = (segment.centre - segment.halves.0).floor() - 1.0;
                    self.pending.push_back((out_end, reach.max(0.0)));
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
        self.emit(bound, excitation, positions);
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

    /// [`Self::advance`] for WSOLA: lays every frame whose signal and residual are in.
    fn advance_wsola(
        &mut self,
        finished: bool,
        len: usize,
        excitation: &mut Tail,
        positions: &mut Tail,
    ) -> usize {
        let Some(w) = &mut self.wsola else {
            return self.emitted;
        };
        // Under a pitch change WSOLA fills the re-timed length instead.
        let out_len = len;
        let len = self.pitch.as_ref().map_or(len, |p| p.retimed_len(len));
        // Once finished, both end with the input (zeros past it).
        let known = self.signal.end().min(self.residual.end());
        let signal = &self.signal;
        let residual = &self.residual;
        while !(finished && w.done(len)) {
            let (lo, hi) = w.needs();
            if !finished && (hi > known as isize || w.done(len)) {
                break;
            }
            debug_assert!(lo < 0 || lo as usize >= signal.base.min(residual.base));
            let frame = w.lay(wsola::Padded {
                data: &signal.data,
                base: signal.base,
            });
            let hi_out = frame.at + w.frame as isize;
            if hi_out > 0 {
                self.out.cover(hi_out as usize);
            }
            let held = self.emitted.max(self.out.base);
            let out_end = self.out.end().max(held);
            self.out.cover(out_end);
            self.source_position.cover(out_end);
            self.source_weight.cover(out_end);
            let from = held - self.out.base;
            let mut sums = SourceSums {
                position: &mut self.source_position.data[from..],
                weight: &mut self.source_weight.data[from..],
            };
            if frame.at < held as isize {
                // Only the start of the first frame lies before the output: never a sample
                // handed on.
                debug_assert!(held == 0 || frame.at + (w.frame as isize) <= held as isize);
            }
            wsola::add_frame(
                &residual.data,
                residual.base,
                if finished { residual.end() } else { usize::MAX },
                &w.window,
                frame,
                &mut self.out.data[from..],
                &mut sums,
                held,
            );
            self.pending
                .push_back((out_end, (frame.source - 1).max(0) as f64));
        }
        let bound = if finished && w.done(len) {
            len
        } else {
            (w.final_below().max(0) as usize).min(len)
        };
        let keep = w.earliest_read().max(0) as usize;
        let all_laid = finished && w.done(len);
        let emitted = match self.pitch.take() {
            None => {
                self.emit(bound, excitation, positions);
                self.emitted
            }
            Some(mut pitch) => {
                let (mut retimed, mut retimed_positions) = (
                    std::mem::take(&mut self.retimed),
                    std::mem::take(&mut pitch.positions),
                );
                let fed = self.emitted;
                self.emit(bound, &mut retimed, &mut retimed_positions);
                pitch.positions = retimed_positions;
                pitch.push(
                    retimed.slice(fed, self.emitted),
                    all_laid,
                    excitation,
                    positions,
                );
                retimed.forget_below(self.emitted);
                self.retimed = retimed;
                let produced = pitch.produced();
                self.pitch = Some(pitch);
                if all_laid {
                    out_len
                } else {
                    produced.min(out_len)
                }
            }
        };
        self.residual.forget_below(keep);
        self.signal.forget_below(keep);
        emitted
    }

    /// Hands the re-timed samples `emitted..bound` on to `excitation`, their source positions
    /// to `positions`, and forgets what no later frame or segment writes.
    fn emit(&mut self, bound: usize, excitation: &mut Tail, positions: &mut Tail) {
        let from = self.emitted;
        if bound > from {
            self.out.cover(bound);
            self.source_position.cover(bound);
            self.source_weight.cover(bound);
            excitation.cover(bound);
            excitation.data[from - excitation.base..bound - excitation.base]
                .copy_from_slice(self.out.slice(from, bound));
            positions.cover(bound);
            let map = self.wsola.as_ref().map(|w| &w.map);
            for n in from..bound {
                let i = n - self.out.base;
                let (position, weight) = (self.source_position.data[i], self.source_weight.data[i]);
                positions.data[n - positions.base] = match map {
                    // Where no window reaches: the map's source (n · tempo at a constant tempo).
                    Some(map) if weight <= 1e-6 => map.source_at(n as f64),
                    _ => SourceSums::position_of(position, weight, n, self.tempo),
                };
            }
            self.emitted = bound;
        }
        while self
            .pending
            .front()
            .is_some_and(|&(end, _)| end <= self.emitted)
        {
            self.pending.pop_front();
        }
        self.out.forget_below(self.emitted);
        // The sums cover the samples `out` does and forget with it.
        if self.source_position.base < self.out.base {
            let drop = self.out.base - self.source_position.base;
            self.source_position.data.drain(..drop);
            self.source_weight.data.drain(..drop);
            self.source_position.base = self.out.base;
            self.source_weight.base = self.out.base;
        }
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
            let mut stream = PsolaStream::new(rate, grid, tempo, Retiming::Psola).unwrap();
            let mut got = Tail::default();
            let mut positions = Tail::default();
            for &(s, e, f0) in &frames {
                stream.push_frame(s, e, f0);
                stream.residual.data.extend_from_slice(&residual[s..e]);
                let held = (e as f64 / tempo).round() as usize;
                stream.advance(false, held, |p| Some(scale_at(p)), &mut got, &mut positions);
            }
            stream.advance(true, len, |p| Some(scale_at(p)), &mut got, &mut positions);
            assert_eq!(stream.missed, 0, "tempo {tempo}, scale {scale}");
            assert_eq!(got.base, 0);
            assert!(
                got.data == expected,
                "tempo {tempo}, scale {scale}: samples differ"
            );
        }
    }
}
