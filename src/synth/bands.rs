//! Mixed excitation by frequency band (after MELP: McCree & Barnwell, "A mixed excitation LPC
//! vocoder model for low bit rate speech coding", IEEE Trans. Speech Audio Proc. 3(4), 1995).
//!
//! **Analysis.** Per frame and band, the voicing strength is the normalized autocorrelation of
//! the band-passed residual at the pitch lag (searched a little around the frame's F0 in the
//! lowest band, then refined by one sample either way in the others). In the upper bands the
//! correlation of the band's envelope counts too (less 0.1, as in MELP), since jitter
//! decorrelates the waveform there while its envelope still pulses at F0.
//!
//! **Synthesis.** The excitation of band b is √v_b × pulses + √(1 − v_b) × noise. As in MELP
//! this is done with two shaping filters per frame, h_p = Σ_b √v_b g_b for the pulses and
//! h_n = Σ_b √(1 − v_b) g_b for the noise, where the g_b are zero-phase FIR band-passes that sum
//! to a unit impulse; a voiced fricative thus gets pulses below and noise above, a breathy vowel
//! noise in its top bands.

use crate::analysis::filter::Biquad;

/// Upper edges of the bands below the top one, Hz (the top band runs to Nyquist).
pub const BAND_EDGES_HZ: [f64; 4] = [1000.0, 2000.0, 4000.0, 6000.0];
/// Number of bands.
pub const BANDS: usize = BAND_EDGES_HZ.len() + 1;
/// How far around the frame's pitch period the lag is searched in the lowest band, as a
/// fraction of the period.
const LAG_SEARCH_FRACTION: f64 = 0.03;
/// Penalty on the envelope correlation (MELP's 0.1): envelope periodicity is weaker evidence.
const ENVELOPE_PENALTY: f64 = 0.1;
/// Bands below this one refine the lag by ±1 sample (above it a sample is too coarse for the
/// waveform, and the envelope carries the periodicity).
const REFINED_BANDS: usize = 3;
/// Lowest band whose envelope correlation is used.
const FIRST_ENVELOPE_BAND: usize = 2;
/// Corner of the envelope smoothing, Hz.
const ENVELOPE_SMOOTHING_HZ: f64 = 500.0;
/// Half-length of the shaping filters, taps (65 taps: ≈ 400 Hz transitions at 20 kHz).
pub const SHAPING_HALF_TAPS: usize = 32;

/// The band edges below Nyquist at `sample_rate_hz`; bands above the last merge into the top.
fn edges(sample_rate_hz: f64) -> Vec<f64> {
    BAND_EDGES_HZ
        .iter()
        .copied()
        .filter(|&f| f < 0.45 * sample_rate_hz)
        .collect()
}

/// A 4th-order Butterworth-squared high-pass (two 2nd-order sections, run in one pass), in place.
#[cfg(test)]
pub(crate) fn high_pass(x: &mut [f64], cutoff_hz: f64, sample_rate_hz: f64) {
    HighPass::new(cutoff_hz, sample_rate_hz).process(x);
}

/// A 4th-order Butterworth-squared high-pass (two 2nd-order sections) a block at a time, in
/// place: the state carries from block to block.
#[derive(Clone, Debug)]
pub struct HighPass {
    section: Biquad,
    first: [f64; 2],
    second: [f64; 2],
}

impl HighPass {
    /// The filter with zero state.
    pub fn new(cutoff_hz: f64, sample_rate_hz: f64) -> Self {
        HighPass {
            section: Biquad::butterworth(cutoff_hz, sample_rate_hz, true),
            first: [0.0; 2],
            second: [0.0; 2],
        }
    }

    /// Filters the next samples in place.
    pub fn process(&mut self, x: &mut [f64]) {
        for s in x.iter_mut() {
            let y = self.section.tick(&mut self.first, *s);
            *s = self.section.tick(&mut self.second, y);
        }
    }
}

/// Corner of the DC blocker on the envelopes, Hz (well below any F0).
const ENVELOPE_DC_HZ: f64 = 30.0;

/// A signal stored for correlations (single precision halves the memory traffic).
type Track = Vec<f32>;

/// Normalized correlation Σ x[n] x[n+τ] / √(Σ x[n]² Σ x[n+τ]²) over a window of `len` samples
/// centred on `centre − τ/2`, in a track holding samples `base..base + x.len()` of a signal that
/// ends there (0 where the window does not fit in the signal, reaches below `base`, or is
/// silent).
fn correlation(x: &[f32], base: usize, centre: usize, len: usize, lag: usize) -> f64 {
    let Some(lo) = centre
        .checked_add(len / 2)
        .and_then(|v| v.checked_sub(len))
        .and_then(|v| v.checked_sub(lag / 2))
    else {
        return 0.0;
    };
    let (Some(hi), Some(lo)) = (lo.checked_add(len), lo.checked_sub(base)) else {
        return 0.0;
    };
    let hi = hi - base;
    if lag == 0 || hi.saturating_add(lag) > x.len() {
        return 0.0;
    }
    let (a, b) = (&x[lo..hi], &x[lo + lag..hi + lag]);
    // Eight lanes of single-precision sums, folded into double at the end of each chunk of
    // 64 samples so the sums stay accurate over long windows.
    let (mut xy, mut xx, mut yy) = (0.0f64, 0.0f64, 0.0f64);
    for (ca, cb) in a.chunks(64).zip(b.chunks(64)) {
        let (mut sxy, mut sxx, mut syy) = ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
        let (ea, eb) = (ca.chunks_exact(8), cb.chunks_exact(8));
        for (p, q) in ea.remainder().iter().zip(eb.remainder()) {
            sxy[0] += p * q;
            sxx[0] += p * p;
            syy[0] += q * q;
        }
        for (p, q) in ea.zip(eb) {
            for i in 0..8 {
                sxy[i] += p[i] * q[i];
                sxx[i] += p[i] * p[i];
                syy[i] += q[i] * q[i];
            }
        }
        xy += sxy.iter().map(|&v| f64::from(v)).sum::<f64>();
        xx += sxx.iter().map(|&v| f64::from(v)).sum::<f64>();
        yy += syy.iter().map(|&v| f64::from(v)).sum::<f64>();
    }
    if !(xy.is_finite() && xx.is_finite() && yy.is_finite()) {
        // Single-precision squares overflow above ~1.8e19 (a float file of huge samples, which
        // the decoder passes on as finite): the same sums in double precision.
        (xy, xx, yy) = a
            .iter()
            .zip(b)
            .fold((0.0, 0.0, 0.0), |(xy, xx, yy), (&p, &q)| {
                let (p, q) = (f64::from(p), f64::from(q));
                (xy + p * q, xx + p * p, yy + q * q)
            });
    }
    let r = xy / (xx * yy).sqrt();
    if xx > 0.0 && yy > 0.0 && r.is_finite() {
        r
    } else {
        0.0
    }
}

/// The lags the lowest band's search may try for an expected period of `period` samples:
/// (expected, lowest, highest). The bands up to 4 kHz also read one sample either side.
fn lag_range(period: f64) -> (usize, usize, usize) {
    let span = (period * LAG_SEARCH_FRACTION).ceil().max(1.0) as usize;
    let expected = period.round().max(3.0) as usize;
    (
        expected,
        expected.saturating_sub(span).max(2),
        expected.saturating_add(span),
    )
}

/// The band-pass and envelope filters of [`BandVoicing`], run causally a sample at a time with
/// their state carried over (the same arithmetic however the residual is cut).
#[derive(Clone, Debug)]
struct BandFilters {
    used: usize,
    hb: [[f64; BANDS]; 3],
    ha: [[f64; BANDS]; 2],
    lb: [[f64; BANDS]; 3],
    la: [[f64; BANDS]; 2],
    smooth: f64,
    dc: f64,
    h1: [f64; BANDS],
    h2: [f64; BANDS],
    l1: [f64; BANDS],
    l2: [f64; BANDS],
    e_prev: [f64; BANDS],
    out_prev: [f64; BANDS],
}

impl BandFilters {
    fn new(sample_rate_hz: f64) -> Self {
        let edges = edges(sample_rate_hz);
        let used = edges.len() + 1;
        // Every band's high-pass and low-pass section as lanes of fixed-size arrays, so one
        // sample updates all bands with vector arithmetic (a section that a band lacks is the
        // identity: b = [1, 0, 0], a = [0, 0]).
        let mut high = [Biquad::IDENTITY; BANDS];
        let mut low = [Biquad::IDENTITY; BANDS];
        for b in 0..used {
            if b > 0 {
                high[b] = Biquad::butterworth(edges[b - 1], sample_rate_hz, true);
            }
            if b < edges.len() {
                low[b] = Biquad::butterworth(edges[b], sample_rate_hz, false);
            }
        }
        let lanes = |sections: &[Biquad; BANDS], f: &dyn Fn(&Biquad) -> f64| -> [f64; BANDS] {
            std::array::from_fn(|b| f(&sections[b]))
        };
        BandFilters {
            used,
            hb: std::array::from_fn(|i| lanes(&high, &|s| s.b[i])),
            ha: std::array::from_fn(|i| lanes(&high, &|s| s.a[i])),
            lb: std::array::from_fn(|i| lanes(&low, &|s| s.b[i])),
            la: std::array::from_fn(|i| lanes(&low, &|s| s.a[i])),
            smooth: (-std::f64::consts::TAU * ENVELOPE_SMOOTHING_HZ / sample_rate_hz).exp(),
            dc: (-std::f64::consts::TAU * ENVELOPE_DC_HZ / sample_rate_hz).exp(),
            h1: [0.0; BANDS],
            h2: [0.0; BANDS],
            l1: [0.0; BANDS],
            l2: [0.0; BANDS],
            e_prev: [0.0; BANDS],
            out_prev: [0.0; BANDS],
        }
    }

    /// Empty tracks for the bands and envelopes these filters fill, with room for `capacity`
    /// samples each.
    fn tracks(&self, capacity: usize) -> (Vec<Track>, Vec<Track>) {
        let bands = (0..BANDS)
            .map(|b| {
                if b < self.used {
                    Vec::with_capacity(capacity)
                } else {
                    Vec::new()
                }
            })
            .collect();
        let envelopes = (0..BANDS)
            .map(|b| {
                if b < self.used && b >= FIRST_ENVELOPE_BAND {
                    Vec::with_capacity(capacity)
                } else {
                    Vec::new()
                }
            })
            .collect();
        (bands, envelopes)
    }

    /// Filters the next residual samples, appending each band's signal and (upper bands)
    /// envelope to the tracks.
    fn process(&mut self, residual: &[f64], bands: &mut [Track], envelopes: &mut [Track]) {
        let used = self.used;
        let [hb0, hb1, hb2] = self.hb;
        let [ha0, ha1] = self.ha;
        let [lb0, lb1, lb2] = self.lb;
        let [la0, la1] = self.la;
        let (smooth, dc) = (self.smooth, self.dc);
        let (mut h1, mut h2, mut l1, mut l2) = (self.h1, self.h2, self.l1, self.l2);
        let (mut e_prev, mut out_prev) = (self.e_prev, self.out_prev);
        let mut y = [0.0; BANDS];
        let mut env = [0.0; BANDS];
        let at = bands[0].len();
        for t in bands[..used].iter_mut() {
            t.resize(at + residual.len(), 0.0);
        }
        for t in envelopes[FIRST_ENVELOPE_BAND.min(used)..used].iter_mut() {
            t.resize(at + residual.len(), 0.0);
        }
        for (i, &x) in residual.iter().enumerate() {
            for b in 0..BANDS {
                let u = hb0[b] * x + h1[b];
                h1[b] = hb1[b] * x - ha0[b] * u + h2[b];
                h2[b] = hb2[b] * x - ha1[b] * u;
                let v = lb0[b] * u + l1[b];
                l1[b] = lb1[b] * u - la0[b] * v + l2[b];
                l2[b] = lb2[b] * u - la1[b] * v;
                y[b] = v;
                // Smoothed magnitude, then a one-pole DC blocker: e − e_prev + dc·out_prev.
                let e = smooth * e_prev[b] + (1.0 - smooth) * v.abs();
                let o = e - e_prev[b] + dc * out_prev[b];
                (e_prev[b], out_prev[b]) = (e, o);
                env[b] = o;
            }
            for b in 0..used {
                bands[b][at + i] = y[b] as f32;
            }
            for b in FIRST_ENVELOPE_BAND..used {
                envelopes[b][at + i] = env[b] as f32;
            }
        }
        (self.h1, self.h2, self.l1, self.l2) = (h1, h2, l1, l2);
        (self.e_prev, self.out_prev) = (e_prev, out_prev);
    }
}

/// The residual prepared for band voicing: each band's signal and (upper bands) envelope,
/// samples `base..` of them (the whole residual, or what a [`BandStream`] still holds).
#[derive(Clone, Debug)]
pub struct BandVoicing {
    bands: Vec<Track>,
    envelopes: Vec<Track>,
    base: usize,
}

/// What [`BandVoicing::frame`] finds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameBands {
    /// Normalized correlation per band, in [0, 1].
    pub strength: [f64; BANDS],
    /// The pitch period found in the lowest band, samples.
    pub period: f64,
}

impl BandVoicing {
    /// Splits `residual` into bands and envelopes, all filters in one pass over the signal.
    #[cfg(test)]
    pub(crate) fn new(residual: &[f64], sample_rate_hz: f64) -> Self {
        let mut filters = BandFilters::new(sample_rate_hz);
        let (mut bands, mut envelopes) = filters.tracks(residual.len());
        filters.process(residual, &mut bands, &mut envelopes);
        BandVoicing {
            bands,
            envelopes,
            base: 0,
        }
    }

    /// One past the last sample held (the signal's end as the correlations see it).
    fn end(&self) -> usize {
        self.base + self.bands[0].len()
    }

    /// The samples `first..end` that [`Self::frame`] may read for these arguments: a frame can
    /// be decided once the tracks hold them (and the signal's end is known if it comes before
    /// `end`). `first` saturates at 0.
    pub fn reads(centre: usize, len: usize, period: f64) -> (usize, usize) {
        let (_, _, hi) = lag_range(period);
        let widest = hi.saturating_add(1);
        let half = centre.saturating_add(len / 2);
        let first = half.saturating_sub(len).saturating_sub(widest / 2);
        (first, half.saturating_add(widest - widest / 2))
    }

    /// Voicing strengths of the window of `len` samples centred on `centre`, for an expected
    /// pitch period of `period` samples. The lowest band's lag is found by climbing from the
    /// expected period (within ±3 %); the bands up to 4 kHz refine it by a sample either way,
    /// the upper bands' waveforms and envelopes are read at it.
    pub fn frame(&self, centre: usize, len: usize, period: f64) -> FrameBands {
        let (expected, lo, hi) = lag_range(period);
        let base = self.base;
        let low = &self.bands[0];
        let mut lag = expected;
        let mut best = correlation(low, base, centre, len, lag);
        for direction in [1isize, -1] {
            loop {
                let next = lag as isize + direction;
                if next < lo as isize || next > hi as isize {
                    break;
                }
                let r = correlation(low, base, centre, len, next as usize);
                if r <= best {
                    break;
                }
                (lag, best) = (next as usize, r);
            }
        }
        let mut strength = [0.0; BANDS];
        strength[0] = best.clamp(0.0, 1.0);
        for (b, (band, envelope)) in self.bands.iter().zip(&self.envelopes).enumerate().skip(1) {
            if band.is_empty() {
                continue;
            }
            let mut r = if b < REFINED_BANDS {
                (lag - 1..=lag.saturating_add(1))
                    .map(|l| correlation(band, base, centre, len, l))
                    .fold(f64::MIN, f64::max)
            } else {
                correlation(band, base, centre, len, lag)
            };
            if !envelope.is_empty() {
                r = r.max(correlation(envelope, base, centre, len, lag) - ENVELOPE_PENALTY);
            }
            strength[b] = r.clamp(0.0, 1.0);
        }
        FrameBands {
            strength,
            period: lag as f64,
        }
    }
}

/// [`BandVoicing`] over a residual that arrives a block at a time: the band filters run
/// causally as it comes (state carried over, the same operations in the same order as the
/// whole-signal pass), and the tracks keep a sliding window of it, so a frame's band voicing
/// can be read once its correlation window ([`BandVoicing::reads`]) has arrived. The values
/// are those of the same filters run over the whole residual at once.
#[derive(Clone, Debug)]
pub struct BandStream {
    filters: BandFilters,
    voicing: BandVoicing,
}

/// Track samples a [`BandStream`] may hold unused at its front before it drops them.
const BAND_COMPACT_SAMPLES: usize = 1 << 15;

impl BandStream {
    /// An empty stream at `sample_rate_hz`.
    pub fn new(sample_rate_hz: f64) -> Self {
        let filters = BandFilters::new(sample_rate_hz);
        let (bands, envelopes) = filters.tracks(0);
        BandStream {
            filters,
            voicing: BandVoicing {
                bands,
                envelopes,
                base: 0,
            },
        }
    }

    /// Filters the next residual samples into the tracks.
    pub fn push(&mut self, residual: &[f64]) {
        let v = &mut self.voicing;
        self.filters
            .process(residual, &mut v.bands, &mut v.envelopes);
    }

    /// Residual samples received.
    pub fn received(&self) -> usize {
        self.voicing.end()
    }

    /// Track samples held.
    #[cfg(test)]
    pub fn held(&self) -> usize {
        self.voicing.bands[0].len()
    }

    /// The tracks received so far, for [`BandVoicing::frame`] (whose windows must lie at or
    /// above what [`Self::forget_below`] kept).
    pub fn voicing(&self) -> &BandVoicing {
        &self.voicing
    }

    /// Drops the track samples below `keep_from`, in large steps so the copying stays cheap.
    pub fn forget_below(&mut self, keep_from: usize) {
        let v = &mut self.voicing;
        let held = v.bands[0].len();
        let drop = keep_from.saturating_sub(v.base).min(held);
        if drop >= BAND_COMPACT_SAMPLES && drop * 2 >= held {
            for t in v.bands.iter_mut().chain(v.envelopes.iter_mut()) {
                if !t.is_empty() {
                    t.drain(..drop);
                }
            }
            v.base += drop;
        }
    }
}

/// Zero-phase FIR band-passes g_b (2·[`SHAPING_HALF_TAPS`] + 1 taps, Hann-windowed sincs)
/// that sum to a unit impulse, for building the shaping filters.
#[derive(Clone, Debug)]
pub struct ShapingBank {
    /// g_b, tap j at index j + half.
    taps: Vec<Vec<f64>>,
}

impl ShapingBank {
    /// The bank at `sample_rate_hz`; bands above Nyquist get all-zero filters.
    pub fn new(sample_rate_hz: f64) -> Self {
        let half = SHAPING_HALF_TAPS as isize;
        let len = 2 * SHAPING_HALF_TAPS + 1;
        let lowpass = |cutoff: f64| -> Vec<f64> {
            let fc = cutoff / sample_rate_hz;
            let mut h: Vec<f64> = (-half..=half)
                .map(|j| {
                    let x = j as f64;
                    let sinc = if j == 0 {
                        2.0 * fc
                    } else {
                        (std::f64::consts::TAU * fc * x).sin() / (std::f64::consts::PI * x)
                    };
                    let w = 0.5 + 0.5 * (std::f64::consts::PI * x / (half as f64 + 1.0)).cos();
                    sinc * w
                })
                .collect();
            // Unit gain at DC.
            let sum: f64 = h.iter().sum();
            h.iter_mut().for_each(|v| *v /= sum);
            h
        };
        let edges = edges(sample_rate_hz);
        let mut taps = vec![vec![0.0; len]; BANDS];
        let mut below = vec![0.0; len];
        for (b, &edge) in edges.iter().enumerate() {
            let low = lowpass(edge);
            for ((t, l), p) in taps[b].iter_mut().zip(&low).zip(&below) {
                *t = l - p;
            }
            below = low;
        }
        let top = edges.len();
        for (j, (t, p)) in taps[top].iter_mut().zip(&below).enumerate() {
            *t = f64::from(u8::from(j == SHAPING_HALF_TAPS)) - p;
        }
        ShapingBank { taps }
    }

    /// h = Σ_b weight_b g_b, written to `out` (2·half + 1 taps).
    pub fn shape(&self, weights: &[f64; BANDS], out: &mut [f64]) {
        out.fill(0.0);
        for (g, &w) in self.taps.iter().zip(weights) {
            if w != 0.0 {
                for (o, t) in out.iter_mut().zip(g) {
                    *o += w * t;
                }
            }
        }
    }
}

/// What a block's shaping filter is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    /// All zero: nothing passes.
    Zero,
    /// A unit impulse: the input passes unchanged.
    Identity,
    /// Anything else, written to the tap buffer.
    Filter,
}

/// y[n] += Σ_j h_n[j] x[n − j] for a zero-phase filter h_n that `filter(n, taps)` makes every
/// `block` samples (returning [`FilterKind::Zero`] or [`FilterKind::Identity`] when it can, to skip the
/// convolution).
#[cfg(test)]
pub(crate) fn shaped(
    x: &[f64],
    block: usize,
    mut filter: impl FnMut(usize, &mut [f64]) -> FilterKind,
    out: &mut [f64],
) {
    let half = SHAPING_HALF_TAPS;
    let len = 2 * half + 1;
    let mut h = vec![0.0; len];
    // Zero padding on both sides so every output sees a full window.
    let mut padded = vec![0.0; x.len() + 2 * half];
    padded[half..half + x.len()].copy_from_slice(x);
    for (b, chunk) in out.chunks_mut(block).enumerate() {
        let n0 = b * block;
        match filter(n0 + block / 2, &mut h) {
            FilterKind::Zero => continue,
            FilterKind::Identity => {
                for (o, s) in chunk.iter_mut().zip(&x[n0..]) {
                    *o += s;
                }
                continue;
            }
            FilterKind::Filter => {}
        }
        // x[n − j] for j = −half..=half is padded[n + half − j]: reverse h once per block.
        h.reverse();
        shape_block(&h, &padded[n0..n0 + chunk.len() + 2 * half], chunk);
    }
}

/// One block of [`shaped`]: out[i] += Σ_j h[j] x[i − j] for a zero-phase filter whose taps are
/// given *reversed* in `reversed` (2·half + 1 of them), `window` holding x from half a filter
/// before the block to half a filter after it (zeros outside the signal).
pub fn shape_block(reversed: &[f64], window: &[f64], out: &mut [f64]) {
    let len = reversed.len();
    for (i, o) in out.iter_mut().enumerate() {
        if let Some(x) = window.get(i..i + len) {
            *o += crate::analysis::kernels::dot(reversed, x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(f: f64, rate: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (std::f64::consts::TAU * f * i as f64 / rate).sin())
            .collect()
    }

    fn power(x: &[f64]) -> f64 {
        let x = &x[500..x.len() - 500];
        x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64
    }

    #[test]
    fn the_shaping_bank_sums_to_an_impulse_and_separates_the_bands() {
        let rate = 20_000.0;
        let bank = ShapingBank::new(rate);
        let len = 2 * SHAPING_HALF_TAPS + 1;
        let mut all = vec![0.0; len];
        bank.shape(&[1.0; BANDS], &mut all);
        for (j, v) in all.iter().enumerate() {
            let want = f64::from(u8::from(j == SHAPING_HALF_TAPS));
            assert!((v - want).abs() < 1e-12, "tap {j}: {v}");
        }
        // Only band 0 kept: a 300 Hz tone passes, a 5 kHz one is removed (and vice versa).
        let n = 8000;
        for (weights, keep, drop) in [
            ([1.0, 0.0, 0.0, 0.0, 0.0], 300.0, 5000.0),
            ([0.0, 0.0, 0.0, 1.0, 0.0], 5000.0, 300.0),
        ] {
            let mut h = vec![0.0; len];
            bank.shape(&weights, &mut h);
            for (f, want) in [(keep, 0.5), (drop, 0.0)] {
                let x = tone(f, rate, n);
                let mut y = vec![0.0; n];
                shaped(
                    &x,
                    8,
                    |_, out| {
                        out.copy_from_slice(&h);
                        FilterKind::Filter
                    },
                    &mut y,
                );
                let p = power(&y);
                assert!((p - want).abs() < 0.03, "{weights:?} at {f} Hz: power {p}");
            }
        }
    }

    #[test]
    fn a_pulse_train_is_voiced_in_every_band_and_noise_in_none() {
        let rate = 20_000.0;
        let period = 160.0; // 125 Hz
        let n = 8000;
        let mut pulses = vec![0.0; n];
        let mut t = 3.0;
        while (t as usize) < n {
            pulses[t as usize] = 1.0;
            t += period;
        }
        let mut noise = vec![0.0; n];
        crate::synth::excitation::white_noise(1, &mut noise);
        for (signal, voiced) in [(pulses, true), (noise, false)] {
            let bv = BandVoicing::new(&signal, rate);
            // The expected period is off by 2 %: the lag search finds the true one.
            let found = bv.frame(4000, 400, period * 1.02);
            for (b, s) in found.strength.iter().enumerate() {
                if voiced {
                    assert!(*s > 0.9, "pulses, band {b}: {s}");
                } else {
                    assert!(*s < 0.45, "noise, band {b}: {s}");
                }
            }
            if voiced {
                assert_eq!(found.period, period);
            }
        }
    }

    #[test]
    fn a_frame_reads_nothing_outside_the_window_reads_states() {
        // A pulse train at 160 samples: an expected period 5 % short climbs to the top of the
        // lag search (the upper bands then read one more), 5 % long to the bottom.
        let rate = 20_000.0;
        let mut x = vec![0.0; 12_000];
        crate::synth::excitation::white_noise(2, &mut x);
        for (i, v) in x.iter_mut().enumerate() {
            *v = 0.05 * *v + f64::from(u8::from(i % 160 == 7));
        }
        let full = BandVoicing::new(&x, rate);
        let cut = |first: usize, end: usize| {
            let slice = |t: &Vec<Vec<f32>>| -> Vec<Vec<f32>> {
                t.iter()
                    .map(|t| {
                        if t.is_empty() {
                            Vec::new()
                        } else {
                            t[first..end].to_vec()
                        }
                    })
                    .collect()
            };
            BandVoicing {
                bands: slice(&full.bands),
                envelopes: slice(&full.envelopes),
                base: first,
            }
        };
        for period in [160.0 / 1.05, 160.0 * 1.05, 160.0] {
            for (centre, len) in [(6000, 400), (6001, (2.5 * period) as usize), (5003, 333)] {
                let (first, end) = BandVoicing::reads(centre, len, period);
                let want = full.frame(centre, len, period);
                assert!(want.strength.iter().all(|&s| s > 0.1), "{want:?}");
                assert_eq!(cut(first, end).frame(centre, len, period), want, "{period}");
            }
        }
        // What the climb found at the top of the search, the window stated reaches.
        let top = full.frame(6000, 400, 160.0 / 1.05);
        assert_eq!(top.period, 157.0);
    }

    #[test]
    fn the_streamed_band_tracks_are_the_whole_signal_s() {
        let mut x = vec![0.0; 100_000];
        crate::synth::excitation::white_noise(3, &mut x);
        let full = BandVoicing::new(&x, 20_000.0);
        let mut stream = BandStream::new(20_000.0);
        let mut i = 0;
        for block in [1, 7, 997, 40_000, 1, 58_994] {
            stream.push(&x[i..i + block]);
            i += block;
            stream.forget_below(i.saturating_sub(1000));
            let v = stream.voicing();
            for (s, f) in v
                .bands
                .iter()
                .chain(&v.envelopes)
                .zip(full.bands.iter().chain(&full.envelopes))
            {
                if !f.is_empty() {
                    assert_eq!(s[..], f[v.base..i]);
                }
            }
        }
        assert_eq!(stream.received(), x.len());
        assert!(stream.held() < 2 * BAND_COMPACT_SAMPLES + 1000);
        assert!(stream.voicing().base > 0);
    }

    #[test]
    fn correlations_match_a_direct_computation() {
        let mut x = vec![0.0; 3000];
        crate::synth::excitation::white_noise(4, &mut x);
        for (i, v) in x.iter_mut().enumerate() {
            *v += (i as f64 * 0.05).sin();
        }
        let single: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let (centre, len, lag) = (1500, 400, 126);
        let lo = centre - len / 2 - lag / 2;
        let (a, b) = (&x[lo..lo + len], &x[lo + lag..lo + lag + len]);
        let xy: f64 = a.iter().zip(b).map(|(p, q)| p * q).sum();
        let xx: f64 = a.iter().map(|p| p * p).sum();
        let yy: f64 = b.iter().map(|q| q * q).sum();
        let got = correlation(&single, 0, centre, len, lag);
        assert!((got - xy / (xx * yy).sqrt()).abs() < 1e-5, "{got}");
        assert_eq!(correlation(&single, 0, 10, 400, 126), 0.0); // does not fit
        // A track holding samples 1000.. gives the same value; below its start, 0.
        assert_eq!(correlation(&single[1000..], 1000, centre, len, lag), got);
        assert_eq!(correlation(&single[1400..], 1400, centre, len, lag), 0.0);
    }
}
