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
    tempo: f64,
    /// The next frame.
    k: usize,
    /// The source start of the previous frame.
    previous: Option<isize>,
    /// The signal over the next frame's [`Self::needs`] (reused).
    scratch: Vec<f64>,
}

impl Wsola {
    pub(crate) fn new(rate_hz: f64, tempo: f64) -> Self {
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
            tempo,
            k: 0,
            previous: None,
            scratch: Vec::new(),
        }
    }

    /// Output start of frame `k`: one hop before `k` hops, so every output sample lies under
    /// two frames.
    fn at(&self, k: usize) -> isize {
        (k * self.hop) as isize - self.hop as isize
    }

    fn nominal(&self, k: usize) -> isize {
        (self.at(k) as f64 * self.tempo).round() as isize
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

    /// Lays the next frame: `signal(n)` is the signal at source sample n (0 outside it; every
    /// sample of [`Self::needs`] must be known).
    pub(crate) fn lay(&mut self, signal: impl Fn(isize) -> f64) -> WsolaFrame {
        let at = self.at(self.k);
        let nominal = self.nominal(self.k);
        let source = match self.previous {
            None => nominal,
            Some(p) => {
                let (lo, hi) = self.needs();
                let mut scratch = std::mem::take(&mut self.scratch);
                scratch.clear();
                scratch.extend((lo..hi).map(&signal));
                let best = self.best_source(p + self.hop as isize, nominal, lo, &scratch);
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
    fn best_source(&self, natural: isize, nominal: isize, lo: isize, signal: &[f64]) -> isize {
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
        let mut p = first;
        while p <= last {
            let c = score(p, 2);
            if c > best.0 + 1e-12 {
                best = (c, p);
            }
            p += 2;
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
    let at = |n: isize| {
        if n >= 0 && (n as usize) < signal.len() {
            signal[n as usize]
        } else {
            0.0
        }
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
                let f = w.lay(at);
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
