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

use super::track::Grid;
use crate::analysis::Analysis;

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

/// Pitch marks of `residual` (the residual of `analysis`'s signal), in time order.
pub fn pitch_marks(analysis: &Analysis, residual: &[f64]) -> Vec<Mark> {
    let rate = f64::from(analysis.config.sample_rate_hz);
    let grid = Grid::of(analysis);
    let frames = &analysis.frames;
    let f0: Vec<f64> = frames.iter().map(|f| f.f0_hz.unwrap_or(0.0)).collect();
    let unvoiced_step = UNVOICED_SPACING_S * rate;
    let mut marks = Vec::new();
    let mut next_unvoiced = 0.0f64;
    let mut m = 0;
    while m < frames.len() {
        if f0[m] <= 0.0 {
            // Unvoiced frame: fixed spacing through its hop.
            let end = frames[m].end_sample as f64;
            while next_unvoiced < end {
                marks.push(Mark {
                    position: next_unvoiced,
                    voiced: false,
                });
                next_unvoiced += unvoiced_step;
            }
            m += 1;
            continue;
        }
        let first = m;
        while m < frames.len() && f0[m] > 0.0 {
            m += 1;
        }
        let start = frames[first].start_sample;
        let end = frames[m - 1].end_sample.min(residual.len());
        let run = voiced_run_marks(residual, start, end, |pos| {
            let at = grid.locate(pos);
            // Both neighbours voiced inside a run, except at its edges: use the voiced one.
            let (a, b) = (f0[at.m0], f0[at.m1]);
            let f = match (a > 0.0, b > 0.0) {
                (true, true) => a + at.w * (b - a),
                (true, false) => a,
                _ => b,
            };
            rate / f
        });
        if let Some(last) = run.last() {
            next_unvoiced = (last.position + unvoiced_step).max(end as f64);
        } else {
            next_unvoiced = end as f64;
        }
        marks.extend(run);
    }
    marks
}

/// Marks about one period apart on the residual's glottal peaks in samples `start..end`;
/// `period(pos)` gives the expected period in samples around `pos`.
///
/// The peaks (local maxima of the residual, turned to the run's dominant polarity and lightly
/// smoothed) are candidates; a dynamic programme picks the sequence that maximises the summed
/// peak strength (each peak relative to the largest within a period around it) minus
/// [`PERIOD_COST`] × |ln(gap / expected period)| per step, gaps limited to 0.6–1.6 periods.
/// This keeps one mark per period where a greedy search would jump to a stray peak and drift.
fn voiced_run_marks(
    residual: &[f64],
    start: usize,
    end: usize,
    period: impl Fn(f64) -> f64,
) -> Vec<Mark> {
    if end <= start + 4 {
        return Vec::new();
    }
    let seg = &residual[start..end];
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
/// it under a Hann window from the previous analysis mark to the next, so with tempo 1 and the
/// pitch kept the windows are complementary and the residual comes back unchanged. The first
/// synthesis mark of a voiced run sits exactly at its analysis mark's mapped time, so voiced
/// periods never drift from their filter frames. Unvoiced marks are 10 ms apart, so a slower
/// tempo repeats noise in 20 ms pieces, as WSOLA does; randomising the repeats (tried) sounds
/// no better and costs the stretch round trip 0.35 PESQ.
pub fn overlap_add(
    residual: &[f64],
    marks: &[Mark],
    rate_hz: f64,
    tempo: f64,
    len: usize,
    period_scale: impl Fn(f64) -> f64,
) -> Vec<f64> {
    let mut out = vec![0.0; len];
    if marks.is_empty() || residual.is_empty() {
        return out;
    }
    let unvoiced_step = UNVOICED_SPACING_S * rate_hz;
    let mut t = 0.0f64; // output time of the next synthesis mark
    let mut j = 0usize; // analysis mark nearest the source time (moves forward only)
    let mut used: Option<usize> = None; // the analysis mark the previous synthesis mark took
    let mut previous_voiced = false;
    while t < len as f64 {
        let source = t * tempo;
        while j + 1 < marks.len()
            && (marks[j + 1].position - source).abs() <= (marks[j].position - source).abs()
        {
            j += 1;
        }
        let mark = marks[j];
        let gap_before = (j > 0).then(|| mark.position - marks[j - 1].position);
        let gap_after = marks.get(j + 1).map(|next| next.position - mark.position);
        let right = gap_after.or(gap_before).unwrap_or(unvoiced_step);
        let left = gap_before.unwrap_or(right);
        if mark.voiced {
            if !previous_voiced && used != Some(j) {
                // Entering a voiced run: place its first period where it belongs.
                t = (mark.position / tempo).max(0.0);
                if t >= len as f64 {
                    break;
                }
            }
            let scale = period_scale(mark.position);
            // The output period is the analysis period after this mark, rescaled; 1/√scale
            // keeps the power with more or fewer periods per second.
            add_segment(
                residual,
                mark.position,
                (left, right),
                t,
                1.0 / scale.sqrt(),
                &mut out,
            );
            t += right / scale;
        } else {
            add_segment(residual, mark.position, (left, right), t, 1.0, &mut out);
            t += right;
        }
        used = Some(j);
        previous_voiced = mark.voiced;
    }
    out
}

/// Adds `gain` × the residual around `centre`, under a Hann window rising over `left` samples
/// and falling over `right` (halves that sum to one with their neighbours'), to `out` centred at
/// output time `at`.
fn add_segment(
    residual: &[f64],
    centre: f64,
    (left, right): (f64, f64),
    at: f64,
    gain: f64,
    out: &mut [f64],
) {
    let lo = (at - left).ceil().max(0.0) as usize;
    let hi = ((at + right).floor() as usize).min(out.len().saturating_sub(1));
    let shift = centre - at;
    for (n, o) in out.iter_mut().enumerate().take(hi + 1).skip(lo) {
        let d = n as f64 - at;
        let half = if d < 0.0 { left } else { right };
        let w = 0.5 + 0.5 * (std::f64::consts::PI * d / half).cos();
        // The source sample, linearly interpolated (centre and at differ by a fraction).
        let s = n as f64 + shift;
        if s < 0.0 || s > (residual.len() - 1) as f64 {
            continue;
        }
        let i = s.floor() as usize;
        let f = s - i as f64;
        let v = if i + 1 < residual.len() {
            residual[i] + f * (residual[i + 1] - residual[i])
        } else {
            residual[i]
        };
        *o += gain * w * v;
    }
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
        let residual = crate::synth::debug_lattice_residual(&analysis);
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
        let residual = crate::synth::debug_lattice_residual(&analysis);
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
