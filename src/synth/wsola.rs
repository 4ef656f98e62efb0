//! Waveform-similarity overlap-add (WSOLA: Verhelst & Roelands, "An overlap-add technique based
//! on waveform similarity (WSOLA) for high quality time-scale modification of speech", ICASSP
//! 1993) of the LPC residual, for a tempo change with the pitch kept.
//!
//! Output frame k (a periodic Hann window of [`WSOLA_FRAME_S`], laid every half frame) takes
//! the residual from the source start, within ±[`WSOLA_TOLERANCE_S`] of its nominal place
//! k·hop·tempo, whose *signal* best continues the previous frame's: the normalised
//! cross-correlation of the signal there with the signal just after the previous frame's
//! source (its "natural continuation"). Between splices the residual is copied unchanged, so
//! through the synthesis filter (which follows the source positions) speech comes out as it
//! went in; a splice joins two pieces whose waveforms agree. Where the signal is silent the
//! natural continuation is kept.
//!
//! The round trip (tempo T then 1/T) on the shared speech, 1 file per speaker: PESQ-WB 4.01 /
//! 3.78 / 3.34 at T = 0.95 / 0.8 / 0.5, against 2.81 / 2.41 / 2.69 for the LP-PSOLA re-timing
//! it replaces there (docs/stretch-diagnosis.md).

/// Length of the WSOLA frames, in seconds (half of it is the hop). Round trip PESQ-WB on the
/// shared speech (1 file per speaker; rows 0.95 / 0.8 / 0.5) with a 5 ms tolerance: 3.78 /
/// 3.70 / 3.39 at 15 ms, 4.01 / 3.78 / 3.34 at 20 ms; 30 ms with 4 ms: 3.88 / 3.46 / 3.16.
pub const WSOLA_FRAME_S: f64 = 0.020;
/// How far a frame's source may move from its nominal place, in seconds: ±5 ms spans a whole
/// period down to 100 Hz. Same measure at a 20 ms frame: 3.81 / 3.79 / 3.22 at 4 ms, 4.01 /
/// 3.78 / 3.34 at 5 ms, 3.76 / 3.59 / 3.37 at 6 ms; 30 ms frames with 10 ms: 2.99 / 3.15 / 2.86.
pub const WSOLA_TOLERANCE_S: f64 = 0.005;

/// Bandwidth expansion γ of the filters of a pitch change by resampling (a_k → γ^k a_k, both the
/// inverse filter that makes the residual and the synthesis filter, so the two stay each other's
/// inverse): every pole moves to γ times its radius, widening each resonance by
/// −ln γ · fs / π (129 Hz at 20 kHz). The analysis filter follows the harmonics of the voice as
/// well as its formants; resampled, the residual moves its harmonics off the sharp peaks the
/// filter put under them, and the round trip pays for it. Measured (pitch ×1.2 then ×1/1.2,
/// PESQ-WB mean over the first file of each of the 7 shared speakers; warp = median envelope
/// warp of one change, 1 = formants kept): γ 1: about 2.4 (warp 1.005); 0.985: 2.98 (1.010);
/// 0.98: 3.06 (1.015); 0.975: 3.07 (1.025); 0.97: 3.03 (1.030); 0.96: 3.11 (1.080); 0.92: 3.36
/// (1.171): narrower filters leave more of the envelope in the residual, which then moves with
/// the pitch. A Gaussian smoothing of the envelope instead (a lag window on its
/// autocorrelation) measured 2.73 / 3.01 / 3.05 at σ = 60 / 120 / 200 Hz (warp 1.005 / 1.010 /
/// 1.056).
pub const PITCH_BANDWIDTH_EXPANSION: f64 = 0.98;

use super::pauses::TimeMap;
use crate::audio::RateConverter;
use crate::error::Result;
use crate::tail::Tail;

/// A signal known on samples `base..base + data.len()` and zero elsewhere (before its start,
/// past its end, or forgotten): what WSOLA's search reads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Padded<'a> {
    pub(crate) data: &'a [f64],
    pub(crate) base: usize,
}

impl Padded<'_> {
    /// Appends samples `lo..hi` to `out`: the held ones copied, zeros for the rest.
    pub(crate) fn extend_range(&self, lo: isize, hi: isize, out: &mut Vec<f64>) {
        let (base, end) = (self.base as isize, (self.base + self.data.len()) as isize);
        let (from, to) = (lo.clamp(base, end), hi.clamp(base, end));
        if to <= from {
            out.resize(out.len() + (hi - lo).max(0) as usize, 0.0);
            return;
        }
        out.resize(out.len() + (from - lo) as usize, 0.0);
        out.extend_from_slice(&self.data[(from - base) as usize..(to - base) as usize]);
        out.resize(out.len() + (hi - to) as usize, 0.0);
    }
}

/// One laid frame: the residual from source sample `source` (may be negative: zeros) under the
/// window, added at output sample `at` (may be negative: cut).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WsolaFrame {
    pub(crate) source: isize,
    pub(crate) at: isize,
}

/// The WSOLA schedule: where each frame's source is, given the signal.
#[derive(Clone, Debug)]
pub(crate) struct Wsola {
    pub(crate) frame: usize,
    pub(crate) hop: usize,
    tolerance: usize,
    /// Periodic Hann window of `frame` samples: shifted by `hop` the windows add up to 1.
    pub(crate) window: Vec<f64>,
    /// Where each output sample's source lies nominally (a constant tempo, or the pause-only
    /// map: [`super::pauses`]).
    pub(crate) map: TimeMap,
    /// The next frame.
    k: usize,
    /// The source start of the previous frame.
    previous: Option<isize>,
    /// The signal over the next frame's [`Self::needs`] (reused).
    scratch: Vec<f64>,
    /// The coarse search's working rows (reused): [`LagSums`].
    search: LagSums,
}

/// The coarse search's rows: every second sample of the reference and of the signal from the
/// first lag, and each coarse lag's sums ([`lag_sums`]).
#[derive(Clone, Debug, Default)]
struct LagSums {
    reference: Vec<f64>,
    signal: Vec<f64>,
    xy: Vec<f64>,
    yy: Vec<f64>,
}

impl Wsola {
    #[cfg(test)]
    pub(crate) fn new(rate_hz: f64, tempo: f64) -> Self {
        Self::with_map(rate_hz, TimeMap::Constant(tempo))
    }

    /// The schedule whose frames are laid nominally where `map` puts their output start.
    pub(crate) fn with_map(rate_hz: f64, map: TimeMap) -> Self {
        let hop = ((WSOLA_FRAME_S * rate_hz / 2.0).round() as usize).max(1);
        let frame = 2 * hop;
        let window = (0..frame)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / frame as f64).cos())
            .collect();
        Wsola {
            frame,
            hop,
            tolerance: (WSOLA_TOLERANCE_S * rate_hz).round() as usize,
            window,
            map,
            k: 0,
            previous: None,
            scratch: Vec::new(),
            search: LagSums::default(),
        }
    }

    /// Output start of frame `k`: one hop before `k` hops, so every output sample lies under
    /// two frames.
    fn at(&self, k: usize) -> isize {
        (k * self.hop) as isize - self.hop as isize
    }

    fn nominal(&self, k: usize) -> isize {
        self.map.source_at(self.at(k) as f64).round() as isize
    }

    /// The source samples the next frame reads (signal and residual): `lo..hi`.
    pub(crate) fn needs(&self) -> (isize, isize) {
        let nominal = self.nominal(self.k);
        let t = self.tolerance as isize;
        let n = self.frame as isize;
        match self.previous {
            None => (nominal, nominal + n),
            Some(p) => {
                let natural = p + self.hop as isize;
                (
                    (nominal - t).min(natural),
                    (nominal + t + n).max(natural + n),
                )
            }
        }
    }

    /// The output samples below the next frame's start are final (no later frame reaches
    /// them).
    pub(crate) fn final_below(&self) -> isize {
        self.at(self.k)
    }

    /// The lowest source sample a frame not yet laid may read.
    pub(crate) fn earliest_read(&self) -> isize {
        self.needs().0
    }

    /// Whether every frame covering an output of `len` samples is laid.
    pub(crate) fn done(&self, len: usize) -> bool {
        self.at(self.k) >= len as isize
    }

    /// Lays the next frame, reading the source `signal` (zero outside the samples it holds;
    /// every sample of [`Self::needs`] within the signal must be held).
    pub(crate) fn lay(&mut self, signal: Padded<'_>) -> WsolaFrame {
        let at = self.at(self.k);
        let nominal = self.nominal(self.k);
        let source = match self.previous {
            None => nominal,
            Some(p) => {
                let (lo, hi) = self.needs();
                let mut scratch = std::mem::take(&mut self.scratch);
                scratch.clear();
                signal.extend_range(lo, hi, &mut scratch);
                let mut search = std::mem::take(&mut self.search);
                let best =
                    self.best_source(p + self.hop as isize, nominal, lo, &scratch, &mut search);
                self.search = search;
                self.scratch = scratch;
                best
            }
        };
        self.previous = Some(source);
        self.k += 1;
        WsolaFrame { source, at }
    }

    /// The start within `nominal` ± tolerance whose signal best matches the signal from
    /// `natural` (normalised cross-correlation over a frame); searched on every second lag and
    /// sample, then refined to the sample. Ties keep the natural continuation, so silence and
    /// tempo 1 copy straight through. `signal` holds the signal from source sample `lo`.
    fn best_source(
        &self,
        natural: isize,
        nominal: isize,
        lo: isize,
        signal: &[f64],
        search: &mut LagSums,
    ) -> isize {
        let t = self.tolerance as isize;
        let (first, last) = (nominal - t, nominal + t);
        let n = self.frame;
        let at = |p: isize| &signal[(p - lo) as usize..(p - lo) as usize + n];
        let reference = at(natural);
        let energy = |x: &[f64], step: usize| x.iter().step_by(step).map(|v| v * v).sum::<f64>();
        let (xx1, xx2) = (energy(reference, 1), energy(reference, 2));
        let score = |p: isize, step: usize| {
            let (xx, candidate) = (if step == 1 { xx1 } else { xx2 }, at(p));
            let (mut xy, mut yy) = (0.0, 0.0);
            for (a, b) in reference
                .iter()
                .step_by(step)
                .zip(candidate.iter().step_by(step))
            {
                xy += a * b;
                yy += b * b;
            }
            if xx <= 1e-20 || yy <= 1e-20 {
                0.0
            } else {
                xy / (xx * yy).sqrt()
            }
        };
        let in_range = natural >= first && natural <= last;
        let mut best = if in_range {
            (score(natural, 2), natural)
        } else {
            (f64::NEG_INFINITY, nominal)
        };
        // The coarse lags first, first + 2, …, last: their sums at once ([`lag_sums`], the
        // same sums in the same order as `score(p, 2)`).
        let lags = ((last - first) / 2 + 1) as usize;
        let m = n.div_ceil(2);
        search.reference.clear();
        search.reference.extend(reference.iter().step_by(2));
        search.signal.clear();
        search.signal.extend(
            signal[(first - lo) as usize..]
                .iter()
                .step_by(2)
                .take(lags - 1 + m),
        );
        search.xy.resize(lags, 0.0);
        search.yy.resize(lags, 0.0);
        lag_sums(
            &search.reference,
            &search.signal,
            &mut search.xy,
            &mut search.yy,
        );
        for (g, (&xy, &yy)) in search.xy.iter().zip(&search.yy).enumerate() {
            let c = if xx2 <= 1e-20 || yy <= 1e-20 {
                0.0
            } else {
                xy / (xx2 * yy).sqrt()
            };
            if c > best.0 + 1e-12 {
                best = (c, first + 2 * g as isize);
            }
        }
        if in_range && best.1 == natural {
            return natural;
        }
        // Refine to the sample around the coarse best.
        let coarse = best.1;
        let mut fine = (score(coarse, 1), coarse);
        for p in [coarse - 1, coarse + 1] {
            if p >= first && p <= last {
                let c = score(p, 1);
                if c > fine.0 + 1e-12 {
                    fine = (c, p);
                }
            }
        }
        fine.1
    }
}

/// `xy[g] = Σ_i reference[i] · signal[g + i]` and `yy[g] = Σ_i signal[g + i]²` for every lag
/// g, each summed in the order of i from zero: the WSOLA search's cross-correlations and
/// candidate energies. Compiled for AVX2 where the CPU has it (eight lags at a time, one lane
/// each; Rust never fuses a multiply and an add, so the lanes do the scalar form's IEEE
/// operations and the results are bit-identical to [`lag_sums_scalar`]).
fn lag_sums(reference: &[f64], signal: &[f64], xy: &mut [f64], yy: &mut [f64]) {
    assert_eq!(xy.len(), yy.len());
    assert!(xy.is_empty() || signal.len() + 1 >= xy.len() + reference.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has the feature the function is compiled for (checked just above).
        unsafe { lag_sums_avx2(reference, signal, xy, yy) };
        return;
    }
    lag_sums_scalar(reference, signal, xy, yy, 0);
}

/// [`lag_sums`] from lag `from` on, one lag at a time (the reference form).
fn lag_sums_scalar(reference: &[f64], signal: &[f64], xy: &mut [f64], yy: &mut [f64], from: usize) {
    for g in from..xy.len() {
        let (mut a, mut b) = (0.0, 0.0);
        for (r, v) in reference.iter().zip(&signal[g..]) {
            a += r * v;
            b += v * v;
        }
        xy[g] = a;
        yy[g] = b;
    }
}

/// [`lag_sums`] in AVX2 intrinsics: lags g..g + 8 in two 256-bit registers per sum, a multiply
/// and an add per term as separate IEEE operations.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn lag_sums_avx2(reference: &[f64], signal: &[f64], xy: &mut [f64], yy: &mut [f64]) {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd};
    use std::arch::x86_64::{_mm256_setzero_pd, _mm256_storeu_pd};
    const LAGS: usize = 8;
    let m = reference.len();
    let blocks = xy.len() / LAGS * LAGS;
    for g in (0..blocks).step_by(LAGS) {
        let (mut a0, mut a1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        let (mut b0, mut b1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for (i, &r) in reference.iter().enumerate() {
            // SAFETY: g + 7 + i <= xy.len() - 1 + m - 1 < signal.len() (asserted by lag_sums).
            unsafe {
                let rb = _mm256_set1_pd(r);
                let v0 = _mm256_loadu_pd(signal.as_ptr().add(g + i));
                let v1 = _mm256_loadu_pd(signal.as_ptr().add(g + i + 4));
                a0 = _mm256_add_pd(a0, _mm256_mul_pd(rb, v0));
                a1 = _mm256_add_pd(a1, _mm256_mul_pd(rb, v1));
                b0 = _mm256_add_pd(b0, _mm256_mul_pd(v0, v0));
                b1 = _mm256_add_pd(b1, _mm256_mul_pd(v1, v1));
            }
        }
        debug_assert!(g + LAGS - 1 + m <= signal.len());
        // SAFETY: g + 8 <= blocks <= xy.len() = yy.len().
        unsafe {
            _mm256_storeu_pd(xy.as_mut_ptr().add(g), a0);
            _mm256_storeu_pd(xy.as_mut_ptr().add(g + 4), a1);
            _mm256_storeu_pd(yy.as_mut_ptr().add(g), b0);
            _mm256_storeu_pd(yy.as_mut_ptr().add(g + 4), b1);
        }
    }
    lag_sums_scalar(reference, signal, xy, yy, blocks);
}

/// Largest numerator and denominator of the pitch factor as a ratio of whole numbers (the rate
/// converter's two "rates", within its FFT block limit): within 1 / (2 · 4096 · min(p, 1)) of
/// any factor p, at most 0.05 % (under a cent) from x0.25 to x4, far below an audible pitch
/// error.
const MAX_RATIO_TERM: usize = 4096;

/// The pitch factor `p` as `from / to`, both at most [`MAX_RATIO_TERM`]: the first (smallest)
/// denominator within 1e-9 of `p` relative, else the closest (1.2 is 6/5, 1/1.2 is 5/6).
pub(crate) fn pitch_ratio(p: f64) -> (usize, usize) {
    let mut best = (1, 1, f64::INFINITY);
    for to in 1..=MAX_RATIO_TERM {
        let from = (p * to as f64).round();
        if from < 1.0 || from > MAX_RATIO_TERM as f64 {
            continue;
        }
        let error = (from / to as f64 / p - 1.0).abs();
        if error < best.2 {
            best = (from as usize, to, error);
        }
        if error <= 1e-9 {
            break;
        }
    }
    (best.0, best.1)
}

/// The LPC pitch change with the formants kept: the residual re-timed by WSOLA to `p` times the
/// output's length (every period kept), then resampled by 1/p with the crate's rate converter
/// ([`RateConverter`]: from `from` to `to`, p = from / to), so the output has its length and
/// every period is p times shorter, while the synthesis filters stay those of the source
/// positions (the envelope, hence the formants, unmoved). Output sample m is the re-timed
/// residual at m · from / to, and takes its source position by linear interpolation there.
#[derive(Debug)]
pub(crate) struct PitchResample {
    converter: RateConverter,
    from: usize,
    to: usize,
    /// Source positions of the re-timed residual (the converter's input), from the one the
    /// next output sample reads on.
    pub(crate) positions: Tail,
    /// Re-timed samples fed to the converter.
    fed: usize,
    /// Output samples produced.
    produced: usize,
    flushed: bool,
    scratch: Vec<f64>,
}

impl PitchResample {
    /// The stage for pitch factor `pitch_scale`.
    pub(crate) fn new(pitch_scale: f64) -> Result<Self> {
        let (from, to) = pitch_ratio(pitch_scale);
        let rate = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        Ok(PitchResample {
            converter: RateConverter::new(rate(from), rate(to))?,
            from,
            to,
            positions: Tail::default(),
            fed: 0,
            produced: 0,
            flushed: false,
            scratch: Vec::new(),
        })
    }

    /// p as the converter takes it: from / to.
    pub(crate) fn ratio(&self) -> f64 {
        self.from as f64 / self.to as f64
    }

    /// Length of the re-timed residual for an output of `len` samples: enough that the
    /// converter gives `len` (⌈retimed × to / from⌉ ≥ len).
    pub(crate) fn retimed_len(&self, len: usize) -> usize {
        (len * self.from).div_ceil(self.to) + 1
    }

    /// Output samples produced so far.
    pub(crate) fn produced(&self) -> usize {
        self.produced
    }

    /// The first re-timed sample whose source position a later output sample reads.
    fn keep_from(&self) -> usize {
        self.produced * self.from / self.to
    }

    /// The lowest source position a later output sample may take.
    pub(crate) fn earliest_position(&self) -> f64 {
        let from = self.keep_from().max(self.positions.base);
        let end = self.positions.end();
        if from >= end {
            return f64::INFINITY;
        }
        self.positions
            .slice(from, end)
            .iter()
            .fold(f64::INFINITY, |m, &p| m.min(p))
    }

    /// Feeds the next re-timed samples (their source positions already appended to
    /// [`Self::positions`]) and, when `finished`, the end; appends the converted samples to
    /// `excitation` and their source positions to `positions_out`.
    pub(crate) fn push(
        &mut self,
        retimed: &[f64],
        finished: bool,
        excitation: &mut Tail,
        positions_out: &mut Tail,
    ) {
        if self.flushed {
            return;
        }
        self.scratch.clear();
        self.fed += retimed.len();
        // The converter's buffers are sized by itself: it fails only on a misuse of them.
        self.converter
            .push(retimed, &mut self.scratch)
            .expect("the rate converter takes any block");
        if finished {
            self.converter
                .finish(&mut self.scratch)
                .expect("the rate converter takes any block");
            self.flushed = true;
        }
        let start = self.produced;
        let end = start + self.scratch.len();
        excitation.cover(end);
        excitation.data[start - excitation.base..end - excitation.base]
            .copy_from_slice(&self.scratch);
        positions_out.cover(end);
        let last = self.positions.end().saturating_sub(1);
        for m in start..end {
            let i = m * self.from / self.to;
            let f = (m * self.from % self.to) as f64 / self.to as f64;
            let at = |i: usize| self.positions.data[i.min(last) - self.positions.base];
            let (a, b) = (at(i), at(i + 1));
            positions_out.data[m - positions_out.base] = a + f * (b - a);
        }
        self.produced = end;
        let keep = self.keep_from();
        self.positions.forget_below(keep);
    }
}

/// The whole residual re-timed by WSOLA and resampled for pitch factor `pitch_scale` (the
/// reference [`PitchResample`] in the stream is checked against): the residual and the source
/// position of each of the `len` output samples.
#[cfg(test)]
pub(crate) fn wsola_pitch_whole(
    signal: &[f64],
    residual: &[f64],
    rate_hz: f64,
    tempo: f64,
    pitch_scale: f64,
    len: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (from, to) = pitch_ratio(pitch_scale);
    let retimed_len = (len * from).div_ceil(to) + 1;
    let tempo_retimed = tempo / (from as f64 / to as f64);
    let (u, positions) = wsola_whole(signal, residual, rate_hz, tempo_retimed, retimed_len);
    let mut out = crate::audio::resample(
        &crate::Audio::mono(u, from as u32),
        u32::try_from(to).unwrap(),
    )
    .unwrap()
    .samples;
    assert!(out.len() >= len, "{} resampled for {len}", out.len());
    out.truncate(len);
    // Output sample m reads the re-timed residual at m · from / to = i + f.
    let source = (0..len)
        .map(|m| {
            let (i, f) = (m * from / to, (m * from % to) as f64 / to as f64);
            let (a, b) = (
                positions[i.min(retimed_len - 1)],
                positions[(i + 1).min(retimed_len - 1)],
            );
            a + f * (b - a)
        })
        .collect();
    (out, source)
}

/// Adds `frame` of `residual` (samples `residual_base..`, zero outside `0..residual_len`) under
/// `window` to `out` (output samples `out_base..`, cut past its end and before 0), and its source
/// positions to `source`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_frame(
    residual: &[f64],
    residual_base: usize,
    residual_len: usize,
    window: &[f64],
    frame: WsolaFrame,
    out: &mut [f64],
    source: &mut super::psola::SourceSums<'_>,
    out_base: usize,
) {
    for (i, &w) in window.iter().enumerate() {
        let n = frame.at + i as isize;
        if n < out_base as isize {
            continue;
        }
        let o = n as usize - out_base;
        if o >= out.len() {
            break;
        }
        let s = frame.source + i as isize;
        let v = if s >= 0 && (s as usize) < residual_len {
            residual[s as usize - residual_base]
        } else {
            0.0
        };
        out[o] += w * v;
        source.position[o] += w * s as f64;
        source.weight[o] += w;
    }
}

/// The whole residual re-timed by WSOLA (the reference the stream is checked against), and the
/// source position of every output sample.
#[cfg(test)]
pub(crate) fn wsola_whole(
    signal: &[f64],
    residual: &[f64],
    rate_hz: f64,
    tempo: f64,
    len: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut w = Wsola::new(rate_hz, tempo);
    let mut out = vec![0.0; len];
    let mut position = vec![0.0; len];
    let mut weight = vec![0.0; len];
    let at = Padded {
        data: signal,
        base: 0,
    };
    while !w.done(len) {
        let frame = w.lay(at);
        let window = w.window.clone();
        let mut sums = super::psola::SourceSums {
            position: &mut position,
            weight: &mut weight,
        };
        add_frame(
            residual,
            0,
            residual.len(),
            &window,
            frame,
            &mut out,
            &mut sums,
            0,
        );
    }
    let positions = (0..len)
        .map(|n| super::psola::SourceSums::position_of(position[n], weight[n], n, tempo))
        .collect();
    (out, positions)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn speech() -> Vec<f64> {
        let audio = crate::read_audio(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/samples/ked-hello-16k-s16.wav"
        ))
        .unwrap();
        crate::audio::resample(&audio, 20_000).unwrap().samples
    }

    #[test]
    fn a_padded_range_is_the_signal_where_held_and_zero_elsewhere() {
        let data: Vec<f64> = (1..=20).map(f64::from).collect();
        for base in [0usize, 5] {
            let padded = Padded { data: &data, base };
            for lo in -8isize..35 {
                for hi in lo - 2..40 {
                    let mut got = vec![-1.0];
                    padded.extend_range(lo, hi, &mut got);
                    let want: Vec<f64> = std::iter::once(-1.0)
                        .chain((lo..hi).map(|n| {
                            let held = n >= base as isize && n < (base + data.len()) as isize;
                            if held { data[n as usize - base] } else { 0.0 }
                        }))
                        .collect();
                    assert_eq!(got, want, "base {base}, {lo}..{hi}");
                }
            }
        }
    }

    #[test]
    fn the_search_kernel_matches_the_one_lag_at_a_time_sums_bit_for_bit() {
        // Lag counts around the kernel's block of 8, reference lengths with and without a
        // remainder, and signals with a wide dynamic range (rounding would show).
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for lags in [1usize, 7, 8, 9, 16, 51, 101] {
            for m in [1usize, 5, 100, 201] {
                let reference: Vec<f64> = (0..m).map(|i| next() * (1.0 + i as f64)).collect();
                let signal: Vec<f64> = (0..lags - 1 + m).map(|_| next() * 1e3).collect();
                let (mut xy, mut yy) = (vec![0.0; lags], vec![0.0; lags]);
                lag_sums(&reference, &signal, &mut xy, &mut yy);
                let (mut want_xy, mut want_yy) = (vec![0.0; lags], vec![0.0; lags]);
                lag_sums_scalar(&reference, &signal, &mut want_xy, &mut want_yy, 0);
                for g in 0..lags {
                    // The definition, summed in order.
                    let (mut a, mut b) = (0.0f64, 0.0f64);
                    for i in 0..m {
                        a += reference[i] * signal[g + i];
                        b += signal[g + i] * signal[g + i];
                    }
                    assert_eq!(want_xy[g].to_bits(), a.to_bits());
                    assert_eq!(want_yy[g].to_bits(), b.to_bits());
                    assert_eq!(xy[g].to_bits(), a.to_bits(), "lags {lags}, m {m}, g {g}");
                    assert_eq!(yy[g].to_bits(), b.to_bits(), "lags {lags}, m {m}, g {g}");
                }
            }
        }
    }

    #[test]
    fn pitch_factors_become_small_exact_ratios() {
        assert_eq!(pitch_ratio(1.2), (6, 5));
        assert_eq!(pitch_ratio(1.0 / 1.2), (5, 6));
        assert_eq!(pitch_ratio(0.833333333), (5, 6));
        assert_eq!(pitch_ratio(2.0), (2, 1));
        assert_eq!(pitch_ratio(0.25), (1, 4));
        for p in [
            0.2501,
            0.3,
            0.731,
            1.0001,
            1.2345678,
            std::f64::consts::E,
            3.999,
        ] {
            let (from, to) = pitch_ratio(p);
            assert!(from <= MAX_RATIO_TERM && to <= MAX_RATIO_TERM);
            let error = (from as f64 / to as f64 / p - 1.0).abs();
            // At most 0.05 % (under a cent): far below an audible pitch error.
            let bound = 0.5 / (MAX_RATIO_TERM as f64 * p.min(1.0));
            assert!(
                error <= bound && error < 5e-4,
                "{p}: {from}/{to}, error {error}"
            );
        }
    }

    /// The lag (in `lo..hi`) of the largest autocorrelation of `x`.
    fn period_of(x: &[f64], lo: usize, hi: usize) -> usize {
        (lo..hi)
            .max_by(|&a, &b| {
                let r = |l: usize| x.iter().zip(&x[l..]).map(|(u, v)| u * v).sum::<f64>();
                r(a).total_cmp(&r(b))
            })
            .unwrap()
    }

    #[test]
    fn a_resampled_pitch_change_shortens_every_period_and_keeps_the_length() {
        // A residual of glottal pulses every 160 samples (125 Hz at 20 kHz) over a little noise;
        // the signal (for the similarity) is the same.
        let rate = 20_000.0;
        let n = 30_000;
        let mut x = vec![0.0; n];
        crate::synth::excitation::white_noise(7, &mut x);
        x.iter_mut().for_each(|v| *v *= 0.02);
        for i in (40..n).step_by(160) {
            x[i] += 1.0;
        }
        for (tempo, p) in [
            (1.0, 1.25),
            (1.0, 0.8),
            (1.0, 2.0),
            (1.0, 0.5),
            (0.8, 1.2),
            (2.0, 0.7),
        ] {
            let len = (n as f64 / tempo).round() as usize;
            let (out, positions) = wsola_pitch_whole(&x, &x, rate, tempo, p, len);
            assert_eq!(out.len(), len);
            assert_eq!(positions.len(), len);
            assert!(out.iter().all(|v| v.is_finite()));
            let middle = &out[len / 4..3 * len / 4];
            let want = 160.0 / p;
            let got = period_of(middle, (want * 0.7) as usize, (want * 1.3) as usize + 1);
            assert!(
                (got as f64 / want - 1.0).abs() <= 0.02,
                "tempo {tempo}, pitch {p}: period {got} for {want}"
            );
            // Each sample's source position stays within a WSOLA tolerance (and the interpolation
            // of a frame) of where the tempo puts it.
            let slack = (WSOLA_TOLERANCE_S + WSOLA_FRAME_S) * rate;
            for (m, pos) in positions.iter().enumerate().take(len - 200) {
                let nominal = m as f64 * tempo;
                assert!(
                    (pos - nominal).abs() <= slack,
                    "tempo {tempo}, pitch {p}: output {m} from {pos}"
                );
            }
            // Resampling keeps the power of a residual band-limited below 1/p of the band, and
            // loses the part above it otherwise (white here: 10 log10(1/p) dB; the output
            // stage's level match restores the synthesized level). Measured: -3.7 dB at x2.
            let power = |v: &[f64]| v.iter().map(|s| s * s).sum::<f64>() / v.len() as f64;
            let db = 10.0 * (power(middle) / power(&x[n / 4..3 * n / 4])).log10();
            let expected = 10.0 * (1.0 / p).min(1.0).log10();
            assert!(
                (db - expected).abs() < 1.0,
                "tempo {tempo}, pitch {p}: level {db:.2} dB for {expected:.2}"
            );
        }
    }

    #[test]
    fn at_tempo_one_the_residual_is_copied_through() {
        // The natural continuation always scores 1 and ties keep it: every frame reads the
        // source where it lands, and the windows add up to 1 from the first sample on.
        let x = speech();
        let residual: Vec<f64> = x.iter().map(|v| 0.5 * v + 0.01).collect();
        let (out, positions) = wsola_whole(&x, &residual, 20_000.0, 1.0, x.len());
        let worst = out
            .iter()
            .zip(&residual)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "worst error {worst}");
        assert!(
            positions
                .iter()
                .enumerate()
                .all(|(n, p)| (p - n as f64).abs() < 1e-9)
        );
    }

    #[test]
    fn frames_stay_within_the_tolerance_and_splice_where_the_waveforms_agree() {
        let x = speech();
        let rate = 20_000.0;
        let tolerance = WSOLA_TOLERANCE_S * rate;
        for tempo in [0.25, 0.5, 0.8, 0.95, 1.25, 2.0, 4.0] {
            let len = (x.len() as f64 / tempo).round() as usize;
            let mut w = Wsola::new(rate, tempo);
            let padded = Padded { data: &x, base: 0 };
            let at = |n: isize| {
                if n >= 0 && (n as usize) < x.len() {
                    x[n as usize]
                } else {
                    0.0
                }
            };
            let mut previous: Option<WsolaFrame> = None;
            let mut splice_errors = Vec::new();
            let mut nominal_errors = Vec::new();
            while !w.done(len) {
                let f = w.lay(padded);
                let nominal = f.at as f64 * tempo;
                assert!(
                    (f.source as f64 - nominal).abs() <= tolerance + 1.0,
                    "tempo {tempo}: source {} for nominal {nominal}",
                    f.source
                );
                if let Some(p) = previous {
                    // Over the overlap, the new frame's signal against the continuation of the
                    // previous one: the energy of the difference over the energy there (0 where
                    // the continuation is copied, 1 for unrelated waveforms), at the source
                    // chosen and at the nominal one.
                    let hop = w.hop as isize;
                    let error = |source: isize| {
                        let (mut d, mut e) = (0.0, 0.0);
                        for i in 0..hop {
                            let a = at(p.source + hop + i);
                            let b = at(source + i);
                            d += (a - b) * (a - b);
                            e += a * a + b * b;
                        }
                        (e > 1e-4 * hop as f64).then_some(d / e)
                    };
                    if let (Some(chosen), Some(plain)) =
                        (error(f.source), error(nominal.round() as isize))
                    {
                        splice_errors.push(chosen);
                        nominal_errors.push(plain);
                    }
                }
                previous = Some(f);
            }
            let median = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let (chosen, plain) = (median(splice_errors), median(nominal_errors));
            // Measured on this file: 0.18 at x2 against 0.6 or more, 0.49 at x4 against 0.99.
            assert!(
                chosen < 0.6 * plain,
                "tempo {tempo}: median splice error {chosen} (at the nominal source {plain})"
            );
        }
    }
}
