//! The synthetic excitations as a stream: pulse/noise by voicing (with band mixing), noise
//! only, pulses only.
//!
//! Per frame: the level (RMS of the pre-emphasised frame, which the unit-power-gain lattice
//! reproduces from a unit-power excitation), the output F0 (analysed, carried through unvoiced
//! gaps, then mapped by the pitch controls), and per band the amplitude of pulses and of noise.
//! Every value is interpolated linearly between frame centres at the output sample's source
//! position, so the excitation changes smoothly and the pulse phase runs on across frames.
//!
//! What the stage waits for:
//! * **Band voicing** ([`super::Mix::Bands`], after MELP: McCree & Barnwell 1995) correlates the
//!   band-passed analysis residual around each frame centre at the frame's carried pitch
//!   period: the band filters run causally over the residual hops as they arrive
//!   ([`BandStream`]), a frame's band mix waits for its correlation window (centre ± len/2 ± the
//!   widest lag/2, [`BandVoicing::reads`]), and the tracks are kept from the window start of the
//!   first frame that may still read them (its period bounded by the analysis's lowest F0
//!   candidate, 0.98 × `f0_min_hz`, until its F0 is known). The silence gate of the
//!   partly-voiced test is a whole-file figure: the caller passes the loud level in.
//! * **Pulses** write a few samples either side of their start (and half a shaping filter more
//!   when band-mixed): an excitation sample is final once the pulse search has passed it by
//!   [`PULSE_REACH`] (plus half a shaping filter, 33 samples, when band-mixed).
//! * **Shaped noise** (band-mixed) is a zero-phase FIR over the seeded noise, which is zero past
//!   the signal's end: a block of it waits until the output is known to run half a filter past it.

use super::bands::{
    BANDS, BandStream, BandVoicing, FilterKind, FrameBands, SHAPING_HALF_TAPS, ShapingBank,
    shape_block,
};
use super::excitation::{self, NoiseSource, PulseShape};
use super::queue::{FrameQueue, SynthFrame};
use super::{Excitation, SynthConfig};
#[cfg(test)]
use crate::analysis::Analysis;
use crate::analysis::AnalysisConfig;
use crate::tail::Tail;

/// Lowest-band periodicity (normalized correlation at the carried F0) above which a frame the
/// analysis calls unvoiced is still partly voiced and gets pulses where its bands are periodic.
pub const PARTLY_VOICED_MIN: f64 = 0.3;
/// Band correlations map to pulse power shares linearly from this value (share 0) ...
pub const BAND_VOICING_LOW: f64 = 0.1;
/// ... to this one (share 1). Measured on the shared speech (scripts/synth_quality.py): looser
/// mappings let more noise in and cost PESQ, stricter ones buzz.
pub const BAND_VOICING_HIGH: f64 = 0.4;
/// Shaping filters are re-interpolated every this many samples.
pub(crate) const SHAPING_BLOCK: usize = 8;

/// The silence gate for a loud level (the 99th-percentile frame RMS) and `silence_db`.
pub(crate) fn silence_gate_of(loud_level: f64, silence_db: f64) -> f64 {
    loud_level * 10f64.powf(-silence_db / 20.0)
}

/// Where a frame's band voicing is measured (MELP: McCree & Barnwell 1995): the window's
/// centre and length in samples, and the expected pitch period in samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BandWindow {
    pub centre: usize,
    pub len: usize,
    pub period: f64,
}

impl BandWindow {
    /// The window of frame `m` (hop `hop` and window `window` samples), given its carried
    /// (gap-filled) F0, whether the analysis calls it voiced, its RMS and the silence gate;
    /// `None` where the frame stays noise without looking: no F0 to carry, or an unvoiced frame
    /// at or below the gate.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn of(
        m: usize,
        carried_f0_hz: Option<f64>,
        voiced: bool,
        rms: f64,
        gate: f64,
        sample_rate_hz: f64,
        hop: f64,
        window: usize,
    ) -> Option<Self> {
        let carried = carried_f0_hz?;
        if !voiced && rms <= gate {
            return None;
        }
        let period = sample_rate_hz / carried;
        let centre = ((m as f64 + 0.5) * hop) as usize;
        // At least two and a half periods, so one lag fits inside the window.
        let len = window.max((2.5 * period) as usize);
        Some(BandWindow {
            centre,
            len,
            period,
        })
    }
}

/// A frame's band mix from what its band voicing found: the pulse amplitudes √v_b, the noise
/// amplitudes √(1 − v_b) and, for a partly voiced frame (unvoiced to the analysis), the F0 of
/// the lag found; `None` where an unvoiced frame's lowest band is not periodic enough (it stays
/// noise).
pub(crate) fn band_mix(
    found: &FrameBands,
    voiced: bool,
    sample_rate_hz: f64,
) -> Option<([f64; BANDS], [f64; BANDS], Option<f64>)> {
    if !voiced && found.strength[0] < PARTLY_VOICED_MIN {
        return None;
    }
    let mut v = found
        .strength
        .map(|r| ((r - BAND_VOICING_LOW) / (BAND_VOICING_HIGH - BAND_VOICING_LOW)).clamp(0.0, 1.0));
    let f0 = if voiced {
        // The analysis voicing measure is the lowest band's periodicity.
        v[0] = 1.0;
        None
    } else {
        Some(sample_rate_hz / found.period)
    };
    Some((v.map(f64::sqrt), v.map(|v| (1.0 - v).sqrt()), f0))
}

/// A frame's noise shaping filter h_n = Σ_b w_b g_b for its noise amplitudes, and its kind.
pub(crate) fn noise_filter(bank: &ShapingBank, weights: &[f64; BANDS]) -> (Vec<f64>, FilterKind) {
    let mut h = vec![0.0; 2 * SHAPING_HALF_TAPS + 1];
    bank.shape(weights, &mut h);
    let kind = match weights {
        w if w.iter().all(|&v| v == 0.0) => FilterKind::Zero,
        w if w.iter().all(|&v| v == 1.0) => FilterKind::Identity,
        _ => FilterKind::Filter,
    };
    (h, kind)
}

/// The noise shaping filter of a block between two frames' filters (weight `w` of the later):
/// written to `h` unless both frames pass nothing or everything.
pub(crate) fn block_noise_filter(
    (a, ka): (&[f64], FilterKind),
    (b, kb): (&[f64], FilterKind),
    w: f64,
    h: &mut [f64],
) -> FilterKind {
    match (ka, kb) {
        (FilterKind::Zero, FilterKind::Zero) => return FilterKind::Zero,
        (FilterKind::Identity, FilterKind::Identity) => return FilterKind::Identity,
        _ => {}
    }
    for ((o, x), y) in h.iter_mut().zip(a).zip(b) {
        *o = x + w * (y - x);
    }
    FilterKind::Filter
}

/// Median F0 over the voiced frames, if any.
#[cfg(test)]
pub(crate) fn median_f0(analysis: &Analysis) -> Option<f64> {
    median_of(analysis.frames.iter().filter_map(|f| f.f0_hz).collect())
}

/// The median of the voiced frames' F0 values, in any order (`None` if there are none).
pub fn median_of(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Adds one pulse convolved with the zero-phase shaping filter `h` into a window of the
/// signal: `out[i]` is sample `base + i` (samples
/// outside the window are dropped). The arithmetic is on the absolute times, so any window gives
/// the same sample values.
pub(crate) fn add_shaped_pulse_at(
    shape: PulseShape,
    start: f64,
    period: f64,
    h: &[f64],
    scratch: &mut Vec<f64>,
    out: &mut [f64],
    base: usize,
) {
    let base = base as isize;
    let mut put = |n: isize, v: f64| {
        if n >= base && ((n - base) as usize) < out.len() {
            out[(n - base) as usize] += v;
        }
    };
    let half = SHAPING_HALF_TAPS as isize;
    if shape == PulseShape::Impulse {
        // The shaping filter band-limits the pulse already: place it between two samples by
        // linear weights (exact mean timing) rather than through the windowed sinc.
        let i = start.floor();
        let frac = start - i;
        let amplitude = period.sqrt();
        for (offset, weight) in [(0isize, 1.0 - frac), (1, frac)] {
            let first = i as isize + offset - half;
            for (j, &t) in h.iter().enumerate() {
                put(first + j as isize, amplitude * weight * t);
            }
        }
        return;
    }
    // Render the bare pulse into a scratch buffer covering its support plus the filter's reach.
    let (lo, hi) = excitation::pulse_support(shape, start, period);
    let first = lo - half;
    let width = (hi - lo + 1) as usize;
    scratch.clear();
    scratch.resize(width, 0.0);
    excitation::add_pulse(shape, start - lo as f64, period, 1.0, scratch);
    for (i, &s) in scratch.iter().enumerate() {
        if s == 0.0 {
            continue;
        }
        let at = first + i as isize; // where h[0] lands
        for (j, &t) in h.iter().enumerate() {
            put(at + j as isize, s * t);
        }
    }
}

/// Samples before the pulse search's position that a pulse found there can still write to (a
/// pulse found at sample n starts after n − 1 and reaches back half a sinc kernel).
pub(super) const PULSE_REACH: usize = 16;

/// The lowest F0 the analysis hands out, as a fraction of its `f0_min_hz` (its pitch
/// candidates reach 2 % below the search range), less a margin for the log interpolation of
/// the gap filling: what bounds a not-yet-known carried pitch period.
const LOWEST_F0_FRACTION: f64 = 0.97;

/// The band-mixed vocoder's streaming state.
#[derive(Debug)]
struct BandMix {
    /// The band-passed residual and envelopes, a sliding window of them.
    voicing: BandStream,
    bank: ShapingBank,
    /// The silence gate (from the whole file's loud level).
    gate: f64,
    /// Hop (fractional) and window of the analysis, samples.
    hop: f64,
    window: usize,
    /// Bound on a carried pitch period not known yet, samples.
    max_period: f64,
    /// Frames from the first resolved one below this are known not to read the tracks.
    scan: usize,
    /// The seeded noise, generated below `noise.end()`.
    noise: Tail,
    /// Scratch: a pulse's shaping filter, the rendered pulse, a block's noise filter and window.
    pulse_h: Vec<f64>,
    pulse_scratch: Vec<f64>,
    noise_h: Vec<f64>,
    window_scratch: Vec<f64>,
}

/// Pulses and noise, a stretch of the excitation at a time; see the [module
/// documentation](self).
#[derive(Debug)]
pub(super) struct VocoderStage {
    excitation: Excitation,
    pulse: PulseShape,
    tempo: f64,
    rate: f64,
    /// The next sample of the pulse search, and the pulse phase there.
    search: usize,
    phase: f64,
    noise: NoiseSource,
    /// Band mixing (the vocoder with [`Mix::Bands`]).
    bands: Option<BandMix>,
}

impl VocoderStage {
    /// The stage for `cfg` (a synthetic excitation) over frames of `analysis`, whose input has
    /// the loud level `loud_level` (the band voicing's silence gate).
    pub fn new(cfg: &SynthConfig, analysis: &AnalysisConfig, loud_level: f64) -> Self {
        let rate = f64::from(analysis.sample_rate_hz);
        let taps = 2 * SHAPING_HALF_TAPS + 1;
        let bands = cfg.mixes_bands().then(|| BandMix {
            voicing: BandStream::new(rate),
            bank: ShapingBank::new(rate),
            gate: silence_gate_of(loud_level, analysis.silence_db),
            hop: analysis.hop_samples(),
            window: analysis.window_samples(),
            max_period: rate / (LOWEST_F0_FRACTION * analysis.f0_min_hz) + 2.0,
            scan: 0,
            noise: Tail::default(),
            pulse_h: vec![0.0; taps],
            pulse_scratch: Vec::new(),
            noise_h: vec![0.0; taps],
            window_scratch: Vec::new(),
        });
        VocoderStage {
            excitation: cfg.excitation,
            pulse: cfg.pulse,
            tempo: cfg.tempo,
            rate,
            search: 0,
            phase: 0.5,
            noise: NoiseSource::new(cfg.seed),
            bands,
        }
    }

    /// Takes the next hop of the analysis residual (read by the band voicing).
    pub fn push_residual(&mut self, hop_residual: &[f64]) {
        if let Some(b) = &mut self.bands {
            b.voicing.push(hop_residual);
        }
    }

    /// Sets frame `m`'s pulse and noise amplitudes (and its noise filter when band-mixed);
    /// `None` if its band voicing must wait for more of the residual, else the F0 of a partly
    /// voiced frame where the band voicing found one (`finished`: the residual is complete).
    pub fn resolve(&self, m: usize, rec: &mut SynthFrame, finished: bool) -> Option<Option<f64>> {
        let (on, off) = ([1.0; BANDS], [0.0; BANDS]);
        let mut partly = None;
        match (self.excitation, &self.bands) {
            (Excitation::Noise | Excitation::Residual, _) => {}
            (Excitation::Pulse, _) => (rec.pulse, rec.noise) = (on, off),
            (Excitation::Vocoder, None) => {
                if rec.voiced && rec.f0.is_some() {
                    (rec.pulse, rec.noise) = (on, off);
                }
            }
            (Excitation::Vocoder, Some(b)) => {
                let voiced = rec.voiced && rec.f0.is_some();
                let window = BandWindow::of(
                    m,
                    rec.carried,
                    voiced,
                    rec.rms,
                    b.gate,
                    self.rate,
                    b.hop,
                    b.window,
                );
                if let Some(at) = window {
                    let (_, end) = BandVoicing::reads(at.centre, at.len, at.period);
                    if !finished && b.voicing.received() < end {
                        return None;
                    }
                    let found = b.voicing.voicing().frame(at.centre, at.len, at.period);
                    if let Some((pulse, noise, partly_f0)) = band_mix(&found, voiced, self.rate) {
                        (rec.pulse, rec.noise) = (pulse, noise);
                        partly = partly_f0;
                    }
                }
                (rec.noise_filter, rec.noise_kind) = noise_filter(&b.bank, &rec.noise);
            }
        }
        Some(partly)
    }

    /// Drops the band tracks below the window of the first frame that may still read them.
    pub fn forget(&mut self, frames: &FrameQueue) {
        let end = frames.end();
        let Some(b) = &mut self.bands else { return };
        let mut m = b.scan.max(frames.resolved);
        while m < end {
            let rec = frames.get(m);
            // A frame at or below the gate that the analysis calls unvoiced never looks.
            if (rec.voiced && rec.f0.is_some()) || rec.rms > b.gate {
                break;
            }
            m += 1;
        }
        b.scan = m;
        let mut period = b.max_period;
        if m < frames.filled() {
            let known = frames.get(m).carried.map_or(0.0, |f0| self.rate / f0);
            if known > period {
                period = known;
            }
        }
        let centre = ((m as f64 + 0.5) * b.hop) as usize;
        let len = b.window.max((2.5 * period) as usize);
        let (first, _) = BandVoicing::reads(centre, len, period);
        b.voicing.forget_below(first);
    }

    /// Band-track and noise samples held (for the tests' memory bounds).
    #[cfg(test)]
    pub fn held_samples(&self) -> usize {
        self.bands
            .as_ref()
            .map_or(0, |b| b.voicing.held().max(b.noise.data.len()))
    }

    /// Adds the pulses and noise that are final to `excitation` from `final_end` on, `len`
    /// output samples being known (all of them once `frames` is finished); returns the new end
    /// of the final excitation.
    pub fn advance(
        &mut self,
        frames: &FrameQueue,
        excitation: &mut Tail,
        mut final_end: usize,
        len: usize,
    ) -> usize {
        let tempo = self.tempo;
        let finished = frames.finished;
        let clamp = move |n: usize| {
            if finished {
                n.min(len.saturating_sub(1))
            } else {
                n
            }
        };
        let mixed = self.bands.is_some();
        let pulses = self.excitation != Excitation::Noise;
        if pulses {
            while self.search < len {
                let n = self.search;
                let Some(p) = frames.locate(clamp(n) as f64 * tempo) else {
                    break;
                };
                let f0 = lerp(frames.get(p.m0).f0_hz, frames.get(p.m1).f0_hz, p.w);
                self.search += 1;
                if f0 <= 0.0 {
                    continue;
                }
                let step = f0 / self.rate;
                self.phase += step;
                if self.phase < 1.0 {
                    continue;
                }
                self.phase -= self.phase.floor();
                let start = n as f64 - self.phase / step;
                let period = self.rate / f0;
                let Some(at) = frames.locate(clamp(start.max(0.0) as usize) as f64 * tempo) else {
                    break; // unreachable: frames before a located one are located
                };
                let (a, b) = (&frames.get(at.m0).pulse, &frames.get(at.m1).pulse);
                let weights: [f64; BANDS] = std::array::from_fn(|i| a[i] + at.w * (b[i] - a[i]));
                if weights.iter().all(|&w| w == 0.0) {
                    continue;
                }
                let (_, hi) = excitation::pulse_support(self.pulse, start, period);
                let base = excitation.base;
                match &mut self.bands {
                    None => {
                        excitation.cover(hi.max(0) as usize + 1);
                        debug_assert!(final_end as f64 <= (start - 8.0).ceil().max(0.0));
                        excitation::add_pulse_at(
                            self.pulse,
                            start,
                            period,
                            weights[0],
                            &mut excitation.data,
                            base,
                        );
                    }
                    Some(b) => {
                        // Shaped by the band weights (MELP's pulse filter h_p = Σ √v_b g_b).
                        excitation.cover(hi.max(0) as usize + SHAPING_HALF_TAPS + 2);
                        debug_assert!(
                            final_end as f64
                                <= (start - 9.0 - SHAPING_HALF_TAPS as f64).ceil().max(0.0)
                        );
                        b.bank.shape(&weights, &mut b.pulse_h);
                        add_shaped_pulse_at(
                            self.pulse,
                            start,
                            period,
                            &b.pulse_h,
                            &mut b.pulse_scratch,
                            &mut excitation.data,
                            base,
                        );
                    }
                }
            }
        }
        let reach = if mixed {
            PULSE_REACH + SHAPING_HALF_TAPS + 1
        } else {
            PULSE_REACH
        };
        let limit = if !pulses || (finished && self.search >= len) {
            len
        } else {
            self.search.saturating_sub(reach)
        };
        if mixed {
            return self.shaped_noise(frames, excitation, final_end, limit, len);
        }
        while final_end < limit {
            let n = final_end;
            let Some(p) = frames.locate(clamp(n) as f64 * tempo) else {
                break;
            };
            excitation.cover(n + 1);
            let (a, b) = (frames.get(p.m0), frames.get(p.m1));
            let level = lerp(a.level, b.level, p.w);
            let gain = lerp(a.noise[0], b.noise[0], p.w);
            let mut x = *excitation.at(n);
            if self.excitation != Excitation::Pulse {
                x += gain * self.noise.next_sample();
            }
            *excitation.at(n) = x * level;
            final_end += 1;
        }
        final_end
    }

    /// Band-mixed noise (MELP's noise filter h_n = Σ √(1 − v_b) g_b, interpolated between frames
    /// every [`SHAPING_BLOCK`] samples) added to the pulses below `limit`, times the level, a
    /// block at a time; `len` samples are known. Returns the new end of the final excitation.
    fn shaped_noise(
        &mut self,
        frames: &FrameQueue,
        excitation: &mut Tail,
        mut final_end: usize,
        limit: usize,
        len: usize,
    ) -> usize {
        let tempo = self.tempo;
        let finished = frames.finished;
        let clamp = move |n: usize| {
            if finished {
                n.min(len.saturating_sub(1))
            } else {
                n
            }
        };
        let half = SHAPING_HALF_TAPS;
        let Some(b) = &mut self.bands else {
            return final_end;
        };
        while final_end < limit {
            let n0 = final_end;
            let n1 = if finished {
                (n0 + SHAPING_BLOCK).min(len)
            } else {
                n0 + SHAPING_BLOCK
            };
            // The noise is zero past the signal's end: wait until the filter's reach is known to
            // lie inside it.
            if n1 > limit || (!finished && n1 + half > len) {
                break;
            }
            let (Some(fp), Some(_)) = (
                frames.locate(clamp(n0 + SHAPING_BLOCK / 2) as f64 * tempo),
                frames.locate(clamp(n1 - 1) as f64 * tempo),
            ) else {
                break;
            };
            let noise_to = (n1 + half).min(len);
            // The seeded noise, drawn in order (white noise over the whole output).
            while b.noise.end() < noise_to {
                b.noise.data.push(self.noise.next_sample());
            }
            excitation.cover(n1);
            let (ra, rb) = (frames.get(fp.m0), frames.get(fp.m1));
            let kind = block_noise_filter(
                (&ra.noise_filter, ra.noise_kind),
                (&rb.noise_filter, rb.noise_kind),
                fp.w,
                &mut b.noise_h,
            );
            let block = &mut excitation.data[n0 - excitation.base..n1 - excitation.base];
            match kind {
                FilterKind::Zero => {}
                FilterKind::Identity => {
                    for (o, s) in block.iter_mut().zip(b.noise.slice(n0, n1)) {
                        *o += s;
                    }
                }
                FilterKind::Filter => {
                    // x[n − j] for j = −half..=half: reverse h once per block.
                    b.noise_h.reverse();
                    if n0 >= half && n1 + half <= noise_to {
                        shape_block(&b.noise_h, b.noise.slice(n0 - half, n1 + half), block);
                    } else {
                        // Zeros outside the signal.
                        b.window_scratch.clear();
                        for i in 0..(n1 - n0) + 2 * half {
                            let n = (n0 + i).checked_sub(half);
                            b.window_scratch.push(match n {
                                Some(n) if n < noise_to => b.noise.data[n - b.noise.base],
                                _ => 0.0,
                            });
                        }
                        shape_block(&b.noise_h, &b.window_scratch, block);
                    }
                }
            }
            for n in n0..n1 {
                let Some(p) = frames.locate(clamp(n) as f64 * tempo) else {
                    break; // unreachable: located above
                };
                let (a, b) = (frames.get(p.m0), frames.get(p.m1));
                let level = lerp(a.level, b.level, p.w);
                *excitation.at(n) *= level;
            }
            final_end = n1;
            b.noise.forget_below(n1.saturating_sub(half));
        }
        final_end
    }
}

#[inline]
fn lerp(a: f64, b: f64, w: f64) -> f64 {
    a + w * (b - a)
}
