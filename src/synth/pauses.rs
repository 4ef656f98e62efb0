//! Pause-only re-timing (`lpvox stretch --pause-only`, [`super::SynthConfig::pause_only`]): the
//! length change of a tempo goes into the pauses and the speech keeps its own timing.
//!
//! An editor fitting dialogue to a slot changes the pauses first: a longer or shorter silence
//! is far less audible than slower or faster words. The re-timing is the one WSOLA engine
//! (`synth/wsola.rs`) driven by a [`TimeMap`] instead of a constant tempo: output sample n reads
//! the source around `map.source_at(n)`, a monotone piecewise-linear map whose slope is 1 over
//! the speech and `source / output` over each pause. Inside a pause WSOLA repeats (slower) or
//! skips (faster) pieces of the low-level signal under its crossfading Hann windows, so a
//! lengthened pause keeps the recording's room tone: no digital zeros are inserted.
//!
//! **Pauses** are runs of analysis frames whose RMS lies under the analysis's silence gate (the
//! file's loud level, `analysis::loud_level` at `LOUD_PERCENTILE`, `silence_db` down:
//! the frames the analysis never calls voiced) lasting at least [`PAUSE_MIN_S`]; shorter quiet
//! runs are stop closures and belong to the speech's rhythm. [`PAUSE_EDGE_S`] at each end of a
//! pause is kept at 1× (decays and onsets under the gate); the interior is re-timed, and no
//! pause becomes shorter than [`PAUSE_SHORTEST_S`] (so words do not collide) nor longer than
//! [`PAUSE_MAX_LENGTHENING`] times its interior (WSOLA's slowest tempo, 0.25).
//!
//! **The length** is always round(input / tempo), as without `--pause-only`. Each pause
//! interior of length i becomes clamp(k·i, shortest, longest) with one factor k for the file,
//! found by bisection so the total is exact. When the pauses cannot absorb the change (too few
//! or too short pauses, or a speed-up beyond what removing pause time gives) they are set to
//! their limit and the speech takes the rest at one tempo ([`PauseReport::speech_tempo`]), and
//! [`PauseReport::note`] says so in one line: the editor still gets the length asked for, with
//! as little change to the speech as the pauses allow. (Erroring instead would leave them to
//! re-run without the flag for the same result.)
//!
//! **Streaming**: the pauses are found from the frame levels of the loudness pass, which keeps
//! every frame's RMS already to take the loud level's percentile; they are copied out before
//! the percentile sorts them (8 bytes a frame: 8.6 MB for 3 hours at 100 frames/s; measured
//! 29.1 MB resident for a 3-hour `stretch --pause-only` against 20.5 MB without), and the map
//! holds at most four knots a pause (64 bytes). No look-ahead is added to the synthesis stream.

use crate::analysis::FrameGrid;

/// Shortest quiet run (frames under the silence gate) taken as a pause, in seconds. Stop
/// closures last about 50–120 ms and are part of the speech.
pub const PAUSE_MIN_S: f64 = 0.15;
/// Kept at 1× at each end of a pause, in seconds: the decay of the word before and the onset of
/// the one after lie under the level gate.
pub const PAUSE_EDGE_S: f64 = 0.02;
/// The shortest a pause becomes, in seconds (its two edges and 10 ms of its interior): words do
/// not collide.
pub const PAUSE_SHORTEST_S: f64 = 0.05;
/// Longest a pause interior becomes, as a multiple of its length: WSOLA's slowest tempo (0.25);
/// beyond it 20 ms pieces of room tone would repeat audibly.
pub const PAUSE_MAX_LENGTHENING: f64 = 4.0;

/// Where each output sample's source lies: a constant tempo, or a monotone piecewise-linear map
/// from output samples to source samples.
#[derive(Clone, Debug, PartialEq)]
pub enum TimeMap {
    /// Output sample n reads the source at n · tempo; the output lasts round(input / tempo).
    Constant(f64),
    /// Knots (output sample, source sample), both strictly increasing from (0, 0) to (output
    /// length, input length); extrapolated beyond the ends with the end segments' slopes.
    Knots {
        /// Output sample of each knot.
        out: Vec<f64>,
        /// Source sample of each knot.
        src: Vec<f64>,
    },
}

impl TimeMap {
    /// The segment of `x` among increasing `xs` (at least two): the last knot at or below x,
    /// clamped to the first and last segments.
    fn segment(xs: &[f64], x: f64) -> usize {
        xs.partition_point(|&k| k <= x)
            .saturating_sub(1)
            .min(xs.len() - 2)
    }

    /// The source position (samples) output position `n` reads.
    #[inline]
    pub fn source_at(&self, n: f64) -> f64 {
        match self {
            TimeMap::Constant(tempo) => n * tempo,
            TimeMap::Knots { out, src } => {
                let i = Self::segment(out, n);
                let slope = (src[i + 1] - src[i]) / (out[i + 1] - out[i]);
                src[i] + (n - out[i]) * slope
            }
        }
    }

    /// The output length for `input_len` source samples: round(input / tempo) at a constant
    /// tempo; for a map, the final length once `input_len` reaches its end and a lower bound of
    /// it before (the output position whose source is `input_len`, rounded down).
    pub fn output_len(&self, input_len: usize) -> usize {
        match self {
            TimeMap::Constant(tempo) => (input_len as f64 / tempo).round() as usize,
            TimeMap::Knots { out, src } => {
                let (last_out, last_src) = (out[out.len() - 1], src[src.len() - 1]);
                let x = input_len as f64;
                if x >= last_src {
                    return last_out as usize;
                }
                let i = Self::segment(src, x);
                let slope = (out[i + 1] - out[i]) / (src[i + 1] - src[i]);
                (out[i] + (x - src[i]) * slope).floor().clamp(0.0, last_out) as usize
            }
        }
    }
}

/// What the pause-only re-timing did to a file.
#[derive(Clone, Debug, PartialEq)]
pub struct PauseReport {
    /// The tempo asked for.
    pub tempo: f64,
    /// The pause weight ([`super::SynthConfig::pause_weight`]); `None` for pause-only.
    pub weight: Option<f64>,
    /// Pauses found.
    pub pauses: usize,
    /// Their total length in the input, seconds.
    pub pause_in_s: f64,
    /// Their total length in the output, seconds.
    pub pause_out_s: f64,
    /// The tempo the speech took: 1 when the pauses absorbed the whole change.
    pub speech_tempo: f64,
    /// Input and output lengths, samples.
    pub input_len: usize,
    /// The output length: round(input / tempo).
    pub output_len: usize,
}

impl PauseReport {
    /// Whether the pauses absorbed the whole length change (the speech at 1×).
    pub fn absorbed(&self) -> bool {
        self.speech_tempo == 1.0
    }

    /// One line saying the pauses could not absorb the change, when they could not (pause-only;
    /// a pause weight shares the change by design).
    pub fn note(&self) -> Option<String> {
        if self.absorbed() || self.weight.is_some() {
            return None;
        }
        let why = if self.pauses == 0 {
            format!(
                "no pauses of {:.0} ms or more were found",
                PAUSE_MIN_S * 1000.0
            )
        } else if self.tempo > 1.0 {
            format!(
                "its {} pause(s) ({:.2} s) can shrink only to {:.0} ms each",
                self.pauses,
                self.pause_in_s,
                PAUSE_SHORTEST_S * 1000.0
            )
        } else {
            format!(
                "its {} pause(s) ({:.2} s) can grow only {}x",
                self.pauses, self.pause_in_s, PAUSE_MAX_LENGTHENING
            )
        };
        let retimed = if self.pauses == 0 {
            String::new()
        } else {
            format!(
                " (pauses {:.2} s -> {:.2} s)",
                self.pause_in_s, self.pause_out_s
            )
        };
        Some(format!(
            "--pause-only: {why}, so the speech was stretched too, at tempo {:.3}{retimed}",
            self.speech_tempo
        ))
    }
}

/// The pauses of a signal of `input_len` samples from its frame levels `rms` (one per frame of
/// `grid`), as source sample ranges: runs of frames under `gate` of at least `min_samples`.
pub(crate) fn find_pauses(
    rms: &[f64],
    grid: &FrameGrid,
    gate: f64,
    input_len: usize,
    min_samples: usize,
) -> Vec<(usize, usize)> {
    let mut pauses = Vec::new();
    let mut m = 0;
    while m < rms.len() {
        if rms[m] >= gate {
            m += 1;
            continue;
        }
        let first = m;
        while m < rms.len() && rms[m] < gate {
            m += 1;
        }
        let (a, b) = (
            grid.hop_start(first).min(input_len),
            grid.hop_start(m).min(input_len),
        );
        if b - a >= min_samples.max(1) {
            pauses.push((a, b));
        }
    }
    pauses
}

/// The time map for a signal of `input_len` samples at `rate_hz` whose frames (on `grid`) have
/// levels `rms`, pauses being under `gate`, at `tempo`: with `weight` `None` the pause-only map
/// (see the module documentation); with `weight` W the map whose pauses change W times as much
/// as the speech in log tempo: the speech at one tempo t and every pause interior at t^W
/// (within the same bounds), t found by bisection so the length is exact; W = 1 re-times
/// pauses as the speech, W = 0 keeps them, and pause-only is the limit W → ∞.
pub fn pause_map(
    rms: &[f64],
    grid: &FrameGrid,
    rate_hz: f64,
    gate: f64,
    input_len: usize,
    tempo: f64,
    weight: Option<f64>,
) -> (TimeMap, PauseReport) {
    let output_len = TimeMap::Constant(tempo).output_len(input_len);
    let edge = (PAUSE_EDGE_S * rate_hz).round() as usize;
    let min_samples = ((PAUSE_MIN_S * rate_hz).round() as usize).max(2 * edge + 1);
    let pauses = find_pauses(rms, grid, gate, input_len, min_samples);
    // The re-timed interiors; the edges stay at 1x.
    let lengths: Vec<f64> = pauses
        .iter()
        .map(|&(a, b)| (b - a - 2 * edge) as f64)
        .collect();
    let pause_total: f64 = pauses.iter().map(|&(a, b)| (b - a) as f64).sum();
    let edges = (2 * edge * pauses.len()) as f64;
    let pause_in = pause_total - edges;
    let (l, o) = (input_len as f64, output_len as f64);
    let mut report = PauseReport {
        tempo,
        weight,
        pauses: pauses.len(),
        pause_in_s: pause_total / rate_hz,
        pause_out_s: 0.0,
        speech_tempo: tempo,
        input_len,
        output_len,
    };
    if pauses.is_empty() || output_len == 0 || tempo == 1.0 {
        // No pauses (or nothing to change): the plain stretch.
        report.pause_out_s = report.pause_in_s / tempo;
        return (TimeMap::Constant(tempo), report);
    }
    let speech_in = l - pause_total;
    let shortest = ((PAUSE_SHORTEST_S - 2.0 * PAUSE_EDGE_S) * rate_hz).max(1.0);
    let bounds: Vec<(f64, f64)> = lengths
        .iter()
        .map(|&i| (shortest.min(i), PAUSE_MAX_LENGTHENING * i))
        .collect();
    // Every interior scaled by k within its bounds.
    let clamped = |k: f64| {
        lengths
            .iter()
            .zip(&bounds)
            .map(move |(&i, &(lo, hi))| (k * i).clamp(lo, hi))
    };
    // Every interior scaled past its bounds by the one factor that, with the speech at
    // `speech_tempo`, gives the output length.
    let past_limits = |speech_tempo: f64| -> Vec<f64> {
        let k = ((o - edges - speech_in / speech_tempo) / pause_in).max(1e-3);
        lengths.iter().map(|&i| k * i).collect()
    };
    let (lo_sum, hi_sum) = (
        bounds.iter().map(|b| b.0).sum::<f64>(),
        bounds.iter().map(|b| b.1).sum::<f64>(),
    );
    let wanted = o - speech_in - edges;
    let (pause_out, speech_tempo): (Vec<f64>, f64) = if let Some(w) = weight {
        // One speech tempo t, the interiors at t^W: the output length falls as t rises (bisect
        // ln t within WSOLA's 0.25-4).
        let at = |t: f64| -> Vec<f64> { clamped(t.powf(-w)).collect() };
        let total_at = |t: f64| speech_in / t + edges + at(t).iter().sum::<f64>();
        let (mut a, mut b) = (0.25f64.ln(), 4.0f64.ln());
        if total_at(4.0) > o {
            // Even the fastest speech leaves too much: the pauses take the rest.
            (past_limits(4.0), 4.0)
        } else if total_at(0.25) < o {
            (past_limits(0.25), 0.25)
        } else {
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if total_at(mid.exp()) > o {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            let t = (0.5 * (a + b)).exp();
            (at(t), t)
        }
    } else if wanted >= lo_sum && wanted <= hi_sum {
        // The pauses absorb it: bisect the factor (f is continuous and non-decreasing).
        let (mut a, mut b) = (0.0, PAUSE_MAX_LENGTHENING);
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if clamped(mid).sum::<f64>() < wanted {
                a = mid;
            } else {
                b = mid;
            }
        }
        (clamped(0.5 * (a + b)).collect(), 1.0)
    } else {
        // The pauses at their limit and the speech takes the rest at one tempo, within WSOLA's
        // 0.25-4; if that is not enough the pauses take what is left, past their limit (by at
        // most 4x either way: the output lasts 1/4-4 times the input).
        let limits: Vec<f64> = bounds
            .iter()
            .map(|&(lo, hi)| if wanted < lo_sum { lo } else { hi })
            .collect();
        let speech_out = o - edges - limits.iter().sum::<f64>();
        let fits = speech_out > 0.0 && (0.25..=4.0).contains(&(speech_in / speech_out));
        if fits {
            (limits, speech_in / speech_out)
        } else {
            let speech_tempo = if speech_out > 0.0 {
                (speech_in / speech_out).clamp(0.25, 4.0)
            } else {
                4.0
            };
            // Positive but where the edges alone outlast the output (x4 of 150 ms pauses).
            (past_limits(speech_tempo), speech_tempo)
        }
    };
    report.speech_tempo = speech_tempo;
    report.pause_out_s = (pause_out.iter().sum::<f64>() + edges) / rate_hz;
    // Knots: the speech up to each pause at the speech tempo, the pause's first edge at 1x, its
    // interior, its last edge at 1x; (source end, output length) of each segment.
    let mut segments = Vec::with_capacity(4 * pauses.len() + 1);
    let (mut src_at, e) = (0.0, edge as f64);
    for (&(a, b), &q) in pauses.iter().zip(&pause_out) {
        let (a, b) = (a as f64, b as f64);
        segments.push((a, (a - src_at) / speech_tempo));
        segments.push((a + e, e));
        segments.push((b - e, q));
        segments.push((b, e));
        src_at = b;
    }
    segments.push((l, (l - src_at) / speech_tempo));
    let (mut out_knots, mut src_knots) = (vec![0.0], vec![0.0]);
    let mut out_at = 0.0;
    for (src_end, out_len) in segments {
        out_at += out_len;
        let knot = out_at.round();
        // A knot that would not advance both coordinates is merged into the next.
        if knot > out_knots[out_knots.len() - 1] && src_end > src_knots[src_knots.len() - 1] {
            out_knots.push(knot);
            src_knots.push(src_end);
        }
    }
    // The end is exact: (output length, input length).
    let last = out_knots.len() - 1;
    if last >= 1 && (src_knots[last] == l || o <= out_knots[last]) {
        out_knots[last] = o;
        src_knots[last] = l;
    } else {
        out_knots.push(o);
        src_knots.push(l);
    }
    if out_knots.windows(2).any(|w| w[1] <= w[0]) || src_knots.windows(2).any(|w| w[1] <= w[0]) {
        // Too short to re-time piecewise (a few samples): the plain stretch.
        return (TimeMap::Constant(tempo), report);
    }
    (
        TimeMap::Knots {
            out: out_knots,
            src: src_knots,
        },
        report,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{AnalysisConfig, Analyzer, FrameHop};
    use crate::synth::tests::max_step;
    use crate::synth::{Excitation, SynthConfig, Synthesizer};

    const RATE: f64 = 20_000.0;

    /// Speech-like bursts (a 150 Hz harmonic complex, 5 ms ramps) between pauses of room tone
    /// 50 dB down; `layout` is (is a pause, seconds) in order.
    fn bursts(layout: &[(bool, f64)]) -> Vec<f64> {
        let mut noise = vec![0.0; (layout.iter().map(|l| l.1).sum::<f64>() * RATE) as usize + 1];
        crate::synth::excitation::white_noise(3, &mut noise);
        let mut x = Vec::new();
        for &(pause, s) in layout {
            let n = (s * RATE).round() as usize;
            let ramp = (0.005 * RATE) as usize;
            for i in 0..n {
                let t = i as f64 / RATE;
                let v = if pause {
                    0.001 * noise[x.len()]
                } else {
                    let gain = (i.min(n - 1 - i) as f64 / ramp as f64).min(1.0);
                    gain * (1..=12)
                        .map(|h| {
                            let f = 150.0 * h as f64;
                            (2.0 * std::f64::consts::PI * f * t).sin() / h as f64
                        })
                        .sum::<f64>()
                        * 0.15
                };
                x.push(v);
            }
        }
        x
    }

    /// Pauses (0.3, 0.4, 0.25, 0.3 s) and speech (a stop closure of 80 ms inside).
    fn dialogue() -> Vec<f64> {
        bursts(&[
            (true, 0.3),
            (false, 0.5),
            (true, 0.4),
            (false, 0.3),
            (true, 0.08),
            (false, 0.4),
            (true, 0.25),
            (false, 0.5),
            (true, 0.3),
        ])
    }

    fn analysis_config() -> AnalysisConfig {
        AnalysisConfig {
            frame_rate_hz: 100.0,
            window_ms: Some(20.0),
            ..AnalysisConfig::default()
        }
    }

    /// The runs of `x` by the pause detector with pauses of `min_s` or more: (is a pause,
    /// samples), in order.
    fn runs_of(x: &[f64], min_s: f64) -> Vec<(bool, usize)> {
        let config = analysis_config();
        let analysis = Analyzer::new(config).unwrap().analyze(x);
        let rms: Vec<f64> = analysis.frames.iter().map(|f| f.rms).collect();
        let gate = crate::synth::vocoder::silence_gate_of(analysis.loud_level, config.silence_db);
        let min = (min_s * RATE).round() as usize;
        let pauses = find_pauses(&rms, &FrameGrid::new(&config), gate, x.len(), min);
        let mut out = Vec::new();
        let mut at = 0;
        for (a, b) in pauses {
            if a > at {
                out.push((false, a - at));
            }
            out.push((true, b - a));
            at = b;
        }
        if x.len() > at {
            out.push((false, x.len() - at));
        }
        out
    }

    /// The runs of `x` by the pause detector itself.
    fn runs(x: &[f64]) -> Vec<(bool, usize)> {
        runs_of(x, PAUSE_MIN_S)
    }

    fn pause_only(tempo: f64) -> Synthesizer {
        Synthesizer::new(SynthConfig {
            tempo,
            pause_only: true,
            ..SynthConfig::default()
        })
        .unwrap()
    }

    #[test]
    fn a_constant_map_is_the_tempo_and_a_knotted_one_interpolates() {
        let c = TimeMap::Constant(0.8);
        assert_eq!(c.source_at(1000.0), 800.0);
        assert_eq!(c.source_at(-250.0), -200.0);
        assert_eq!(c.output_len(1001), 1251);
        // 0..100 at 1x, 100..200 from 100 output samples to 50, 200..300 at 1x.
        let m = TimeMap::Knots {
            out: vec![0.0, 100.0, 150.0, 250.0],
            src: vec![0.0, 100.0, 200.0, 300.0],
        };
        assert_eq!(m.source_at(50.0), 50.0);
        assert_eq!(m.source_at(125.0), 150.0);
        assert_eq!(m.source_at(200.0), 250.0);
        // Extrapolated with the end slopes.
        assert_eq!(m.source_at(-10.0), -10.0);
        assert_eq!(m.source_at(260.0), 310.0);
        assert_eq!(m.output_len(300), 250);
        assert_eq!(m.output_len(400), 250);
        assert_eq!(m.output_len(150), 125);
        // A lower bound that never decreases as the input grows.
        let mut last = 0;
        for n in 0..=300 {
            let len = m.output_len(n);
            assert!(len >= last && len <= 250);
            assert!(m.source_at(len as f64) <= n as f64 + 1e-9, "{n}");
            last = len;
        }
    }

    #[test]
    fn pauses_absorb_the_change_and_the_speech_keeps_its_durations() {
        let x = dialogue();
        let input = runs(&x);
        // The detector sees the four pauses and not the 80 ms closure.
        assert_eq!(
            input.iter().filter(|r| r.0).count(),
            4,
            "input runs {input:?}"
        );
        let analysis = Analyzer::new(analysis_config()).unwrap().analyze(&x);
        let frame = (RATE / 100.0) as usize;
        for tempo in [0.5, 0.8, 1.25] {
            let mut synth = pause_only(tempo);
            let (map, report) = synth.time_map(&analysis);
            let report = report.unwrap();
            assert!(matches!(map, TimeMap::Knots { .. }));
            assert!(report.absorbed(), "tempo {tempo}: {report:?}");
            assert_eq!(report.note(), None);
            let y = synth.synthesize(&analysis);
            // Exactly round(input / tempo).
            assert_eq!(y.len(), (x.len() as f64 / tempo).round() as usize);
            // Measured by the same detector down to 30 ms (the shortened pauses and the closure
            // are seen; the closure is speech to the re-timing).
            let (input, output) = (runs_of(&x, 0.03), runs_of(&y, 0.03));
            assert_eq!(
                output.len(),
                input.len(),
                "tempo {tempo}: {output:?} for {input:?}"
            );
            let retimed = |r: &(bool, usize)| r.0 && r.1 as f64 >= PAUSE_MIN_S * RATE;
            let mut pause_change = 0.0;
            for (i, (a, b)) in input.iter().zip(&output).enumerate() {
                assert_eq!(a.0, b.0, "tempo {tempo}, run {i}");
                let change = b.1 as f64 - a.1 as f64;
                if retimed(a) {
                    pause_change += change;
                } else {
                    // Speech within a frame (measured: at most 1 sample off).
                    assert!(
                        change.abs() <= frame as f64,
                        "tempo {tempo}, speech run {i}: {} -> {} samples",
                        a.1,
                        b.1
                    );
                }
            }
            // The pauses took the whole change (to a frame each).
            let want = y.len() as f64 - x.len() as f64;
            assert!(
                (pause_change - want).abs() <= 4.0 * frame as f64,
                "tempo {tempo}: pauses changed by {pause_change} for {want}"
            );
            // Each pause by the same factor (longer pauses change more).
            let ratios: Vec<f64> = input
                .iter()
                .zip(&output)
                .filter(|(a, _)| retimed(a))
                .map(|(a, b)| b.1 as f64 / a.1 as f64)
                .collect();
            let (lo, hi) = ratios
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, h), &r| (l.min(r), h.max(r)));
            assert!(hi / lo < 1.15, "tempo {tempo}: pause ratios {ratios:?}");
            assert!(
                (ratios[1] - 1.0).signum() == (1.0 / tempo - 1.0).signum(),
                "tempo {tempo}: {ratios:?}"
            );
            // No clicks: the largest sample step within the 1.05 times the input's (a
            // click is a step of the waveform's own size). Measured: 1.011 at x0.5, at a splice
            // in the last millisecond of a burst's decay as its pause starts.
            assert!(
                max_step(&y) <= max_step(&x) * 1.05,
                "tempo {tempo}: step {} against {}",
                max_step(&y),
                max_step(&x)
            );
            // A lengthened pause is room tone, not digital zeros: its level stays within 3 dB
            // of the input's (the middle of the second pause).
            let level = |v: &[f64]| (v.iter().map(|s| s * s).sum::<f64>() / v.len() as f64).sqrt();
            assert!(input[2].0 && output[2].0);
            let start = output[..2].iter().map(|r| r.1).sum::<usize>();
            let p = output[2].1;
            let (a0, ap) = (input[..2].iter().map(|r| r.1).sum::<usize>(), input[2].1);
            let db = 20.0
                * (level(&y[start + p / 4..start + 3 * p / 4])
                    / level(&x[a0 + ap / 4..a0 + 3 * ap / 4]))
                .log10();
            assert!(db.abs() < 3.0, "tempo {tempo}: pause level {db:.1} dB");
        }
    }

    #[test]
    fn pauses_that_cannot_absorb_the_change_leave_the_rest_to_the_speech() {
        let x = dialogue();
        let analysis = Analyzer::new(analysis_config()).unwrap().analyze(&x);
        // x2: 1.515 s out, the speech alone lasts 1.78 s.
        let mut synth = pause_only(2.0);
        let (_, report) = synth.time_map(&analysis);
        let report = report.unwrap();
        assert!(!report.absorbed());
        assert_eq!(report.pauses, 4);
        // Every pause at the shortest, the speech takes the rest.
        assert!(
            (report.pause_out_s - 4.0 * PAUSE_SHORTEST_S).abs() < 1e-9,
            "{report:?}"
        );
        let out_s = report.output_len as f64 / RATE;
        let speech_in_s = x.len() as f64 / RATE - report.pause_in_s;
        let want = speech_in_s / (out_s - report.pause_out_s);
        assert!((report.speech_tempo - want).abs() < 1e-9, "{report:?}");
        assert!(report.speech_tempo > 1.2 && report.speech_tempo < 1.5);
        let note = report.note().unwrap();
        assert!(
            note.contains("can shrink only to 50 ms") && note.contains("tempo 1.3"),
            "{note}"
        );
        assert!(!note.contains('\n'));
        let y = synth.synthesize(&analysis);
        assert_eq!(y.len(), (x.len() as f64 / 2.0).round() as usize);
        assert!(max_step(&y) <= max_step(&x) * 1.05);
        // Four pauses of 50 ms fall under the detector's 150 ms: one speech run is left.
        assert_eq!(runs(&y).iter().filter(|r| r.0).count(), 0, "{:?}", runs(&y));

        // No pauses at all: the plain stretch, sample for sample, and a note saying so.
        let x = bursts(&[(false, 0.6), (true, 0.08), (false, 0.7)]);
        let analysis = Analyzer::new(analysis_config()).unwrap().analyze(&x);
        for tempo in [0.8, 1.25] {
            let mut synth = pause_only(tempo);
            let (map, report) = synth.time_map(&analysis);
            let report = report.unwrap();
            assert_eq!(map, TimeMap::Constant(tempo));
            assert_eq!(report.pauses, 0);
            assert_eq!(report.speech_tempo, tempo);
            let note = report.note().unwrap();
            assert!(note.contains("no pauses of 150 ms or more"), "{note}");
            assert!(!note.contains("pauses 0") && !note.contains("-0"), "{note}");
            let plain = Synthesizer::new(SynthConfig {
                tempo,
                ..SynthConfig::default()
            })
            .unwrap()
            .synthesize(&analysis);
            assert!(synth.synthesize(&analysis) == plain, "tempo {tempo}");
        }
    }

    #[test]
    fn a_pause_weight_shares_the_change_in_log_tempo() {
        let x = dialogue();
        let analysis = Analyzer::new(analysis_config()).unwrap().analyze(&x);
        let frame = RATE / 100.0;
        let (input, speech_runs) = (runs_of(&x, 0.03), 4.0);
        let speech_in: usize = input.iter().filter(|r| !r.0).map(|r| r.1).sum();
        let closure = (PAUSE_MIN_S * RATE) as usize;
        let speech_in = speech_in
            + input
                .iter()
                .filter(|r| r.0 && r.1 < closure)
                .map(|r| r.1)
                .sum::<usize>();
        for tempo in [0.8, 1.25] {
            for w in [0.0, 1.0, 3.0, 20.0] {
                let mut synth = Synthesizer::new(SynthConfig {
                    tempo,
                    pause_weight: Some(w),
                    ..SynthConfig::default()
                })
                .unwrap();
                let (_, report) = synth.time_map(&analysis);
                let report = report.unwrap();
                assert_eq!(report.note(), None);
                let t = report.speech_tempo;
                let y = synth.synthesize(&analysis);
                assert_eq!(y.len(), (x.len() as f64 / tempo).round() as usize, "W {w}");
                // The speech at t, measured: what is not a re-timed pause.
                let output = runs_of(&y, 0.03);
                assert_eq!(
                    output.len(),
                    input.len(),
                    "tempo {tempo}, W {w}: {output:?}"
                );
                let speech_out: usize = input
                    .iter()
                    .zip(&output)
                    .filter(|(a, _)| !a.0 || a.1 < closure)
                    .map(|(_, b)| b.1)
                    .sum();
                // Within a frame a run, and WSOLA's tolerance at each of the 8 ends of a pause
                // (a stretched run may start that far from its nominal place).
                let want = speech_in as f64 / t;
                let slack =
                    speech_runs * frame + 8.0 * crate::synth::wsola::WSOLA_TOLERANCE_S * RATE;
                assert!(
                    (speech_out as f64 - want).abs() <= slack,
                    "tempo {tempo}, W {w}: speech {speech_out} for {want} (t {t})"
                );
                // t moves from the whole change (W 0) through the tempo (W 1, where the 1x
                // edges make it a little more) towards 1 (W large). Measured at 0.8 / 1.25:
                // 0.708 / 1.491, 0.791 / 1.268, 0.877 / 1.154, 0.974 / 1.038.
                match w {
                    0.0 => assert!((t / tempo).ln().abs() > 0.0 && (t.ln() / tempo.ln()) > 1.3),
                    1.0 => assert!((t.ln() / tempo.ln() - 1.0).abs() < 0.1, "{t}"),
                    3.0 => assert!(
                        t.ln() / tempo.ln() > 0.2 && t.ln() / tempo.ln() < 0.7,
                        "{t}"
                    ),
                    _ => assert!(t.ln().abs() < 0.2 * tempo.ln().abs(), "{t}"),
                }
                // The pauses, in log tempo, W times the speech (none is at a bound here).
                let pause_tempo = (report.pause_in_s - 4.0 * 2.0 * PAUSE_EDGE_S)
                    / (report.pause_out_s - 4.0 * 2.0 * PAUSE_EDGE_S);
                assert!(
                    (pause_tempo.ln() - w * t.ln()).abs() < 1e-6,
                    "tempo {tempo}, W {w}: pauses at {pause_tempo}, speech at {t}"
                );
            }
        }
        // With pause-only: one or the other.
        let both = SynthConfig {
            tempo: 0.8,
            pause_only: true,
            pause_weight: Some(2.0),
            ..SynthConfig::default()
        };
        assert!(Synthesizer::new(both).is_err());
    }

    #[test]
    fn pause_only_streams_as_it_synthesizes() {
        let x = dialogue();
        let config = analysis_config();
        let mut analyzer = Analyzer::new(config).unwrap();
        let whole = analyzer.analyze(&x);
        for tempo in [0.7, 1.3] {
            let mut synth = pause_only(tempo);
            let expected = synth.synthesize(&whole);
            let (map, _) = synth.time_map(&whole);
            for block in [1usize, 997, 20_000] {
                let mut out = Vec::new();
                let mut stream = synth
                    .stream_with_map(&config, None, whole.loud_level, map.clone())
                    .unwrap();
                let mut most_held = 0;
                {
                    let mut sink = |hop: FrameHop<'_>| {
                        stream.push(hop, &mut out);
                        most_held = most_held.max(stream.held_frames());
                    };
                    let mut a = analyzer.stream(whole.loud_level);
                    for chunk in x.chunks(block) {
                        a.push(chunk, &mut sink);
                    }
                    a.finish(&mut sink);
                }
                stream.finish(&mut out);
                // Bounded: the frames held span the WSOLA search, not the file.
                assert!(
                    most_held < 60,
                    "tempo {tempo}, block {block}: {most_held} frames"
                );
                assert!(
                    out == expected,
                    "tempo {tempo}, block {block}: samples differ"
                );
            }
        }
    }

    #[test]
    fn pause_only_refuses_pitch_controls_synthetic_excitations_and_a_plain_stream() {
        for cfg in [
            SynthConfig {
                pause_only: true,
                pitch_scale: 1.2,
                ..SynthConfig::default()
            },
            SynthConfig {
                pause_only: true,
                pitch_hz: Some(100.0),
                ..SynthConfig::default()
            },
            SynthConfig {
                pause_only: true,
                excitation: Excitation::Vocoder,
                ..SynthConfig::default()
            },
        ] {
            let err = Synthesizer::new(cfg).unwrap_err().to_string();
            assert!(err.contains("pause-only"), "{err}");
        }
        let err = pause_only(0.8)
            .stream(&analysis_config(), None, 0.1)
            .unwrap_err()
            .to_string();
        assert!(err.contains("stream_with_map"), "{err}");
        // A map the synthesizer cannot follow is refused, not half followed.
        let knots = TimeMap::Knots {
            out: vec![0.0, 100.0],
            src: vec![0.0, 80.0],
        };
        let vocoder = Synthesizer::new(SynthConfig {
            excitation: Excitation::Vocoder,
            tempo: 0.8,
            ..SynthConfig::default()
        })
        .unwrap();
        for (synth, map) in [
            (&vocoder, knots.clone()),
            (&pause_only(0.8), TimeMap::Constant(1.25)),
        ] {
            let err = synth
                .stream_with_map(&analysis_config(), None, 0.1, map)
                .unwrap_err()
                .to_string();
            assert!(err.contains("time map"), "{err}");
        }
    }
}
