//! Pitch marks on the LPC residual and pitch-synchronous overlap-add (LP-PSOLA: Moulines &
//! Charpentier, "Pitch-synchronous waveform processing techniques for text-to-speech synthesis
//! using diphones", Speech Communication 9, 1990, applied to the prediction residual as in
//! Moulines & Laroche 1995).
//!
//! In voiced stretches the residual has one sharp peak per period at the glottal closure; the
//! marks follow those peaks one period apart. Unvoiced stretches get marks at a fixed spacing.
//! Stretching re-uses whole periods: output marks are laid one (possibly rescaled) period apart
//! and each takes the residual around the analysis mark nearest its source time, windowed from
//! the previous mark to the next, so the voice keeps its own pulse shape and pitch.

use std::collections::VecDeque;

#[cfg(test)]
use crate::analysis::Analysis;
use crate::analysis::FrameGrid;

/// Spacing of the marks, and half-length of the windows, in unvoiced stretches, in seconds.
/// 10 ms: on the shared speech the stretch round trip (x2 then x0.5) scores PESQ 2.65 with
/// 10 ms, 2.55 with 5 ms, 2.41 with 20 ms (scripts/stretch_roundtrip.py).
pub const UNVOICED_SPACING_S: f64 = 0.010;

/// One analysis pitch mark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark {
    /// Position in samples (at the analysis rate), fractional after peak interpolation.
    pub position: f64,
    /// Whether the mark is a glottal closure in a voiced stretch.
    pub voiced: bool,
}

/// Longest half-window of a synthesis period, in seconds. Marks are at most 1.6 periods apart
/// in voiced runs (80 ms at the lowest analysable F0, 20 Hz) and 10 ms in unvoiced stretches;
/// only a voiced run the mark search found no chain in leaves a longer gap. Capping the Hann
/// windows there bounds how far back a later synthesis mark can write, so the streaming
/// synthesizer knows when an output sample is final (the spacing of the marks, hence the
/// timing, still uses the whole gap).
pub const MAX_HALF_WINDOW_S: f64 = 0.25;

/// Pitch marks of `residual` (the residual of `analysis`'s signal), in time order.
#[cfg(test)]
pub(crate) fn pitch_marks(analysis: &Analysis, residual: &[f64]) -> Vec<Mark> {
    let rate = f64::from(analysis.config.sample_rate_hz);
    let mut track = MarkTrack::new(rate, FrameGrid::new(&analysis.config));
    for f in &analysis.frames {
        track.push_frame(f.start_sample, f.end_sample, f.f0_hz);
    }
    let mut marks = Vec::new();
    track.run(residual, 0, true, &mut marks);
    marks
}

/// The pitch marks frame by frame ([`pitch_marks`] is this fed every frame at once): unvoiced
/// frames get marks at a fixed spacing through their hop, a voiced run gets its marks by
/// [`voiced_run_marks`] once it has ended (and its residual has arrived).
#[derive(Clone, Debug)]
pub(crate) struct MarkTrack {
    rate_hz: f64,
    grid: FrameGrid,
    unvoiced_step: f64,
    /// Hop start, hop end and F0 (0 when unvoiced) of frames `base..`.
    frames: VecDeque<(usize, usize, f64)>,
    base: usize,
    /// The next frame to mark.
    next: usize,
    next_unvoiced: f64,
}

impl MarkTrack {
    pub(crate) fn new(rate_hz: f64, grid: FrameGrid) -> Self {
        MarkTrack {
            rate_hz,
            grid,
            unvoiced_step: UNVOICED_SPACING_S * rate_hz,
            frames: VecDeque::new(),
            base: 0,
            next: 0,
            next_unvoiced: 0.0,
        }
    }

    /// Adds the next frame: its hop `start..end` (samples) and F0.
    pub(crate) fn push_frame(&mut self, start: usize, end: usize, f0_hz: Option<f64>) {
        self.frames.push_back((start, end, f0_hz.unwrap_or(0.0)));
    }

    fn count(&self) -> usize {
        self.base + self.frames.len()
    }

    fn frame(&self, m: usize) -> (usize, usize, f64) {
        self.frames[m - self.base]
    }

    /// The first residual sample the marks still to come read.
    pub(crate) fn keep_from(&self) -> usize {
        if self.next < self.count() {
            self.frame(self.next).0
        } else if let Some(last) = self.frames.back() {
            last.1
        } else {
            0
        }
    }

    /// Appends the marks that are final to `marks`; true once every frame is marked.
    /// `residual` holds the residual samples `residual_base..` that are final; `finished`: no
    /// more frames come and the residual is complete.
    pub(crate) fn run(
        &mut self,
        residual: &[f64],
        residual_base: usize,
        finished: bool,
        marks: &mut impl Extend<Mark>,
    ) -> bool {
        let residual_end = residual_base + residual.len();
        while self.next < self.count() {
            let (_, end, f0) = self.frame(self.next);
            if f0 <= 0.0 {
                // Unvoiced frame: fixed spacing through its hop.
                let end = end as f64;
                while self.next_unvoiced < end {
                    marks.extend([Mark {
                        position: self.next_unvoiced,
                        voiced: false,
                    }]);
                    self.next_unvoiced += self.unvoiced_step;
                }
                self.next += 1;
                continue;
            }
            let first = self.next;
            let mut m = first;
            while m < self.count() && self.frame(m).2 > 0.0 {
                m += 1;
            }
            let start = self.frame(first).0;
            let mut end = self.frame(m - 1).1;
            if finished {
                end = end.min(residual_end);
            } else {
                // The run must have ended, its residual arrived, and the frames its periods
                // are read from (up to the one after its end) too.
                if m == self.count()
                    || end > residual_end
                    || self.count() < 2
                    || self.grid.locate_known(end as f64, self.count()).is_none()
                {
                    break;
                }
            }
            let run = if end <= start + 4 {
                Vec::new()
            } else {
                match residual.get(start.saturating_sub(residual_base)..end - residual_base) {
                    Some(seg) if start >= residual_base => {
                        voiced_run_marks(seg, start, |pos| self.period_at(pos))
                    }
                    _ => {
                        debug_assert!(false, "the run's residual is kept");
                        Vec::new()
                    }
                }
            };
            if let Some(last) = run.last() {
                self.next_unvoiced = (last.position + self.unvoiced_step).max(end as f64);
            } else {
                self.next_unvoiced = end as f64;
            }
            marks.extend(run);
            self.next = m;
        }
        // A run reads the frame before its start at most.
        while self.base + 2 < self.next && !self.frames.is_empty() {
            self.frames.pop_front();
            self.base += 1;
        }
        finished && self.next == self.count()
    }

    /// The expected period in samples at `pos` inside a voiced run.
    fn period_at(&self, pos: f64) -> f64 {
        let at = self.grid.locate(pos, self.count());
        // Both neighbours voiced inside a run, except at its edges: use the voiced one.
        let (a, b) = (self.frame(at.m0).2, self.frame(at.m1).2);
        let f = match (a > 0.0, b > 0.0) {
            (true, true) => a + at.w * (b - a),
            (true, false) => a,
            _ => b,
        };
        self.rate_hz / f
    }
}

/// Marks about one period apart on the glottal peaks of `seg`, the residual samples from
/// `start` of one voiced run; `period(pos)` gives the expected period in samples around `pos`.
///
/// The peaks (local maxima of the residual, turned to the run's dominant polarity and lightly
/// smoothed) are candidates; a dynamic programme picks the sequence that maximises the summed
/// peak strength (each peak relative to the largest within a period around it) minus
/// [`PERIOD_COST`] × |ln(gap / expected period)| per step, gaps limited to 0.6–1.6 periods.
/// This keeps one mark per period where a greedy search would jump to a stray peak and drift.
fn voiced_run_marks(seg: &[f64], start: usize, period: impl Fn(f64) -> f64) -> Vec<Mark> {
    if seg.len() <= 4 {
        return Vec::new();
    }
    let end = start + seg.len();
    // The glottal pulses of one speaker point one way: take the polarity whose cubed excursions
    // dominate (the sign of the skewness).
    let skew: f64 = seg.iter().map(|x| x * x * x).sum();
    let sign = if skew < 0.0 { -1.0 } else { 1.0 };
    // [1 2 1]/4 smoothing against single-sample spikes.
    let g: Vec<f64> = (0..seg.len())
        .map(|i| {
            let a = seg[i.saturating_sub(1)];
            let c = seg[(i + 1).min(seg.len() - 1)];
            sign * (a + 2.0 * seg[i] + c) / 4.0
        })
        .collect();
    let candidates: Vec<usize> = (1..g.len() - 1)
        .filter(|&i| g[i] > 0.0 && g[i] >= g[i - 1] && g[i] > g[i + 1])
        .collect();
    if candidates.is_empty() {
        return Vec::new();
    }
    // Strength: the peak over the largest peak within half a period either side.
    let strength: Vec<f64> = candidates
        .iter()
        .map(|&c| {
            let half = (period((start + c) as f64) / 2.0).ceil() as usize;
            let lo = c.saturating_sub(half);
            let hi = (c + half + 1).min(g.len());
            let local = g[lo..hi].iter().copied().fold(0.0, f64::max);
            if local > 0.0 { g[c] / local } else { 0.0 }
        })
        .collect();
    // best[i]: score of the best chain ending at candidate i; from[i]: its predecessor.
    let n = candidates.len();
    let mut best = vec![f64::NEG_INFINITY; n];
    let mut from = vec![usize::MAX; n];
    let first_period = period(start as f64);
    let mut lo_index = 0;
    for i in 0..n {
        let c = candidates[i] as f64;
        if c < first_period * 1.1 {
            best[i] = strength[i]; // may open the chain
        }
        let t0 = period((start + candidates[i]) as f64);
        while lo_index < i && (candidates[lo_index] as f64) < c - MAX_GAP * t0 {
            lo_index += 1;
        }
        for k in lo_index..i {
            let gap = c - candidates[k] as f64;
            if gap < MIN_GAP * t0 || !best[k].is_finite() {
                continue;
            }
            let score = best[k] + strength[i] - PERIOD_COST * (gap / t0).ln().abs();
            if score > best[i] {
                best[i] = score;
                from[i] = k;
            }
        }
    }
    // End on the best chain whose last mark is within a period of the run's end.
    let last_period = period(end as f64);
    let tail = seg.len() as f64 - last_period * 1.1;
    let Some(mut i) = (0..n)
        .filter(|&i| candidates[i] as f64 >= tail && best[i].is_finite())
        .max_by(|&a, &b| best[a].total_cmp(&best[b]))
    else {
        return Vec::new();
    };
    let mut chain = vec![i];
    while from[i] != usize::MAX {
        i = from[i];
        chain.push(i);
    }
    chain.reverse();
    chain
        .into_iter()
        .map(|i| Mark {
            position: start as f64 + refine(&g, candidates[i], 1.0),
            voiced: true,
        })
        .collect()
}

/// Cost per step of the mark chain, per unit of |ln(gap / expected period)|: a gap 5 % off the
/// analysed period costs as much as a peak at 0.0 instead of 1.0 relative strength. Round trip
/// PESQ on the shared speech: 2.02 at 0.5, 2.12 at 5, 2.21 at 12, 2.24 at 30, 2.19 at 100.
const PERIOD_COST: f64 = 20.0;
/// Shortest and longest gap between marks, in expected periods.
const MIN_GAP: f64 = 0.6;
const MAX_GAP: f64 = 1.6;

/// The peak position between samples, by a parabola through the peak and its neighbours.
fn refine(x: &[f64], i: usize, sign: f64) -> f64 {
    if i == 0 || i + 1 >= x.len() {
        return i as f64;
    }
    let (a, b, c) = (sign * x[i - 1], sign * x[i], sign * x[i + 1]);
    let denom = a - 2.0 * b + c;
    if denom >= 0.0 {
        return i as f64;
    }
    i as f64 + (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
}

/// Overlap-adds residual periods at new times: output length `len`, output sample n reading the
/// source around n · `tempo`, voiced periods shortened by `period_scale(source position)`
/// (1 keeps the pitch).
///
/// Each synthesis mark takes the analysis mark nearest its source time and the residual around
/// it under a Hann window from the previous analysis mark to the next (each half at most
/// [`MAX_HALF_WINDOW_S`]), so with tempo 1 and the
/// pitch kept the windows are complementary and the residual comes back unchanged. The first
/// synthesis mark of a voiced run sits exactly at its analysis mark's mapped time, so voiced
/// periods never drift from their filter frames. Unvoiced marks are 10 ms apart, so a slower
/// tempo repeats noise in 20 ms pieces, as WSOLA does; randomising the repeats (tried) sounds
/// no better and costs the stretch round trip 0.35 PESQ.
#[cfg(test)]
pub(crate) fn overlap_add(
    residual: &[f64],
    marks: &[Mark],
    rate_hz: f64,
    tempo: f64,
    len: usize,
    period_scale: impl Fn(f64) -> f64,
) -> Vec<f64> {
    overlap_add_with_positions(residual, marks, rate_hz, tempo, len, period_scale).0
}

/// [`overlap_add`] and the source position of every output sample
/// ([`SourceSums::position_of`]).
#[cfg(test)]
pub(crate) fn overlap_add_with_positions(
    residual: &[f64],
    marks: &[Mark],
    rate_hz: f64,
    tempo: f64,
    len: usize,
    period_scale: impl Fn(f64) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut out = vec![0.0; len];
    let mut position = vec![0.0; len];
    let mut weight = vec![0.0; len];
    let mut ola = OverlapAdd::new();
    while let Next::Grain(segment, next) =
        ola.next(marks, 0, true, len, true, rate_hz, tempo, |p| {
            Some(period_scale(p))
        })
    {
        let mut sums = SourceSums {
            position: &mut position,
            weight: &mut weight,
        };
        add_segment(residual, 0, &segment, &mut out, &mut sums, 0);
        ola = next;
    }
    let positions = (0..len)
        .map(|n| SourceSums::position_of(position[n], weight[n], n, tempo))
        .collect();
    (out, positions)
}

/// The state of [`overlap_add`] between synthesis marks, so a stream can lay them as the marks,
/// the residual and the output length become known.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OverlapAdd {
    /// Output time of the next synthesis mark.
    t: f64,
    /// Analysis mark nearest the source time (moves forward only).
    pub(crate) j: usize,
    /// The analysis mark the previous synthesis mark took.
    used: Option<usize>,
    previous_voiced: bool,
    /// Output time of the previous synthesis mark (−∞ before the first). No later synthesis
    /// mark lies before it, so none writes before it minus [`MAX_HALF_WINDOW_S`].
    pub(crate) last_t: f64,
}

/// What [`OverlapAdd::next`] found.
pub(crate) enum Next {
    /// The next synthesis mark's segment, and the state after it.
    Grain(Grain, OverlapAdd),
    /// It needs a mark, a period scale or output samples not known yet.
    Wait,
    /// Every synthesis mark is laid.
    Done,
}

/// One period of residual to add: the residual around `centre` under a Hann window rising over
/// `halves.0` samples and falling over `halves.1`, times `gain`, centred at output time `at`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Grain {
    pub(crate) centre: f64,
    pub(crate) halves: (f64, f64),
    pub(crate) at: f64,
    pub(crate) gain: f64,
}

impl OverlapAdd {
    pub(crate) fn new() -> Self {
        OverlapAdd {
            t: 0.0,
            j: 0,
            used: None,
            previous_voiced: false,
            last_t: f64::NEG_INFINITY,
        }
    }

    /// The next synthesis mark. `marks` are the analysis marks from index `marks_base` on
    /// (`complete`: no more come; the one before `self.j` must be held); `len` is the output
    /// length if `len_final`, else a lower bound of it; `period_scale` is `None` where not yet
    /// known.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn next(
        &self,
        marks: &[Mark],
        marks_base: usize,
        complete: bool,
        len: usize,
        len_final: bool,
        rate_hz: f64,
        tempo: f64,
        period_scale: impl FnOnce(f64) -> Option<f64>,
    ) -> Next {
        let out_of_output = if len_final { Next::Done } else { Next::Wait };
        let mut t = self.t;
        // As `while t < len` (a NaN time ends the marks too).
        if t.partial_cmp(&(len as f64)) != Some(std::cmp::Ordering::Less) {
            return out_of_output;
        }
        let end = marks_base + marks.len();
        if self.j >= end || self.j < marks_base {
            return if complete { Next::Done } else { Next::Wait };
        }
        let position = |i: usize| marks[i - marks_base].position;
        let source = t * tempo;
        let mut j = self.j;
        loop {
            if j + 1 < end {
                if (position(j + 1) - source).abs() <= (position(j) - source).abs() {
                    j += 1;
                    continue;
                }
                break;
            }
            if complete {
                break;
            }
            return Next::Wait;
        }
        let mark = marks[j - marks_base];
        let unvoiced_step = UNVOICED_SPACING_S * rate_hz;
        let max_half = MAX_HALF_WINDOW_S * rate_hz;
        let gap_before = match j {
            0 => None,
            _ if j - 1 < marks_base => return Next::Wait, // not held: never happens
            _ => Some(mark.position - position(j - 1)),
        };
        let gap_after = (j + 1 < end).then(|| position(j + 1) - mark.position);
        let right = gap_after.or(gap_before).unwrap_or(unvoiced_step);
        let left = gap_before.unwrap_or(right);
        let halves = (left.min(max_half), right.min(max_half));
        let mut next = *self;
        next.j = j;
        let segment = if mark.voiced {
            if !self.previous_voiced && self.used != Some(j) {
                // Entering a voiced run: place its first period where it belongs.
                t = (mark.position / tempo).max(0.0);
                if t >= len as f64 {
                    return out_of_output;
                }
            }
            let Some(scale) = period_scale(mark.position) else {
                return Next::Wait;
            };
            // The output period is the analysis period after this mark, rescaled; 1/√scale
            // keeps the power with more or fewer periods per second.
            next.t = t + right / scale;
            Grain {
                centre: mark.position,
                halves,
                at: t,
                gain: 1.0 / scale.sqrt(),
            }
        } else {
            next.t = t + right;
            Grain {
                centre: mark.position,
                halves,
                at: t,
                gain: 1.0,
            }
        };
        next.used = Some(j);
        next.previous_voiced = mark.voiced;
        next.last_t = t;
        Next::Grain(segment, next)
    }
}

/// Where the output samples come from: Σ w·s and Σ w over the windows w that cover each (s the
/// source sample read), over the same samples as the output.
pub(crate) struct SourceSums<'a> {
    pub(crate) position: &'a mut [f64],
    pub(crate) weight: &'a mut [f64],
}

impl SourceSums<'_> {
    /// The source position of output sample `n` from its sums: the window-weighted mean of the
    /// samples it was made of, or `n · tempo` where no window reaches.
    pub(crate) fn position_of(position: f64, weight: f64, n: usize, tempo: f64) -> f64 {
        if weight > 1e-6 {
            position / weight
        } else {
            n as f64 * tempo
        }
    }
}

/// Adds `segment` to `out`, which holds output samples `out_base..` (samples past its end are
/// left out), and its source positions to `source` (over the same samples). `residual` holds
/// the residual samples `residual_base..`; the residual's length is taken as `residual_base + residual.len()`. Returns how many samples it could not add because
/// they lie before `out_base` or read residual before `residual_base` (0 when the caller keeps
/// what later marks reach).
pub(crate) fn add_segment(
    residual: &[f64],
    residual_base: usize,
    segment: &Grain,
    out: &mut [f64],
    source: &mut SourceSums<'_>,
    out_base: usize,
) -> usize {
    let Grain {
        centre,
        halves: (left, right),
        at,
        gain,
    } = *segment;
    let residual_len = residual_base + residual.len();
    if residual_len == 0 {
        return 0;
    }
    let lo = (at - left).ceil().max(0.0) as usize;
    let hi_end = ((at + right).floor() as usize)
        .saturating_add(1)
        .min(out_base + out.len());
    let shift = centre - at;
    let mut missed = 0;
    for n in lo..hi_end {
        let d = n as f64 - at;
        let half = if d < 0.0 { left } else { right };
        let w = 0.5 + 0.5 * (std::f64::consts::PI * d / half).cos();
        // The source sample, linearly interpolated (centre and at differ by a fraction).
        let s = n as f64 + shift;
        if s < 0.0 || s > (residual_len - 1) as f64 {
            continue;
        }
        let i = s.floor() as usize;
        if n < out_base || i < residual_base {
            missed += 1;
            continue;
        }
        let f = s - i as f64;
        let r = |k: usize| residual[k - residual_base];
        let v = if i + 1 < residual_len {
            r(i) + f * (r(i + 1) - r(i))
        } else {
            r(i)
        };
        out[n - out_base] += gain * w * v;
        source.position[n - out_base] += w * s;
        source.weight[n - out_base] += w;
    }
    missed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{AnalysisConfig, Analyzer};

    fn analysis_of(signal: &[f64]) -> Analysis {
        Analyzer::new(AnalysisConfig::default())
            .unwrap()
            .analyze(signal)
    }

    /// Impulses with ±1 % period jitter over a little noise (so the residual has smaller peaks
    /// between the pulses), through a vowel-like filter; returns the signal and the true pulse
    /// positions.
    fn jittered_vowel(n: usize) -> (Vec<f64>, Vec<f64>) {
        use crate::analysis::filter::synthesis_filter;
        use crate::analysis::formants::{Formant, lpc_from_formants};
        let mut excitation = vec![0.0; n];
        crate::synth::excitation::white_noise(3, &mut excitation);
        excitation.iter_mut().for_each(|v| *v *= 0.03);
        let mut pulses = Vec::new();
        let mut t = 100.0f64;
        let mut k = 0u32;
        while (t as usize) < n {
            excitation[t as usize] += 1.0;
            pulses.push(t.floor());
            let jitter = 0.01 * (f64::from(k) * 2.399).sin();
            t += 160.0 * (1.0 + jitter);
            k += 1;
        }
        let f = |frequency, bandwidth| Formant {
            frequency,
            bandwidth,
        };
        let a = lpc_from_formants(
            &[f(700.0, 80.0), f(1200.0, 90.0), f(2500.0, 150.0)],
            20_000.0,
        );
        let mut signal = vec![0.0; n];
        synthesis_filter(&excitation, &a, 0, n, &mut signal);
        let peak = signal.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        signal.iter_mut().for_each(|v| *v *= 0.5 / peak);
        (signal, pulses)
    }

    #[test]
    fn marks_sit_on_the_glottal_pulses_one_per_period() {
        let (signal, pulses) = jittered_vowel(20_000);
        let analysis = analysis_of(&signal);
        let residual = crate::synth::reference::lattice_residual(&analysis);
        let marks: Vec<f64> = pitch_marks(&analysis, &residual)
            .into_iter()
            .filter(|m| m.voiced)
            .map(|m| m.position)
            .collect();
        // Every mark within a sample of a true pulse, and nearly every pulse away from the
        // ends marked.
        for m in &marks {
            let nearest = pulses
                .iter()
                .map(|p| (p - m).abs())
                .fold(f64::MAX, f64::min);
            assert!(
                nearest <= 1.5,
                "mark at {m} is {nearest} samples from a pulse"
            );
        }
        let voiced = analysis.frames.iter().filter(|f| f.voiced).count();
        assert!(
            voiced > analysis.frames.len() * 9 / 10,
            "{voiced} voiced frames"
        );
        let inner = pulses
            .iter()
            .filter(|p| **p > 1000.0 && **p < 19_000.0)
            .count();
        assert!(
            marks.len() + 2 >= inner,
            "{} marks for {inner} pulses",
            marks.len()
        );
    }

    #[test]
    fn with_tempo_one_and_the_pitch_kept_the_overlap_add_is_the_identity() {
        let audio = crate::read_audio(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/samples/ked-hello-16k-s16.wav"
        ))
        .unwrap();
        let analysis = Analyzer::new(AnalysisConfig::default())
            .unwrap()
            .analyze_audio(&audio)
            .unwrap();
        let residual = crate::synth::reference::lattice_residual(&analysis);
        let marks = pitch_marks(&analysis, &residual);
        assert!(marks.iter().any(|m| m.voiced) && marks.iter().any(|m| !m.voiced));
        assert!(marks.windows(2).all(|w| w[1].position > w[0].position));
        let out = overlap_add(&residual, &marks, 20_000.0, 1.0, residual.len(), |_| 1.0);
        // Past the first mark (the window before it has no left neighbour) the sum is exact.
        let start = marks[1].position.ceil() as usize;
        let end = marks[marks.len() - 2].position.floor() as usize;
        let worst = (start..end)
            .map(|i| (out[i] - residual[i]).abs())
            .fold(0.0, f64::max);
        let peak = residual.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst < 1e-9 * peak, "worst error {worst} (peak {peak})");
    }
}
