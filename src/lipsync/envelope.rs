//! Per-frame inputs of the network classifier, all read from the shared analysis frames:
//!
//! * the log LPC envelope on a mel grid: the gain-normalised all-pole power spectrum
//!   1/|A(e^jω)|² (Lewis eq. 4) at `spectrum_points` frequencies up to Nyquist, averaged in
//!   triangular bands equally spaced in mel (O'Shaughnessy's mel = 2595 log10(1 + f/700)) and
//!   logged (a log mel filterbank of the envelope), so it sees the fricative noise above 4 kHz
//!   at 16 kHz; the utterance's mean over its speech
//!   frames is subtracted (cepstral mean normalisation in the spectral domain), shrunk towards
//!   the training mean by a prior of `mean_prior_frames` frames so a short file is not
//!   normalised by a handful of frames (a MAP estimate of the mean);
//! * the level in dB re the file's loud level (its 99th-percentile frame), re its 80th
//!   percentile (about the speech level, which a cough or a shout does not move) and re its
//!   10th percentile (about the noise floor), /20 (log10 units), within ±80 dB;
//! * ln of the normalised prediction error E_P/R(0) (vowels and nasals ≈ 0.01, noise ≈ 1);
//! * the voicing error 1 − ρ, the voicing decision, and ln(F0 / 150 Hz) on voiced frames.
//!
//! The network's context (its spliced layers) sees the energy dip of a closure, the burst
//! after it and the low, steady nasal murmur of m around each frame.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

use super::features::relative_level_db;
use super::frames::FrameView;
use super::gmm::fast_ln;
use crate::error::{Error, Result};

/// Features of the envelope front end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default)]
pub struct EnvelopeConfig {
    /// Mel bands of the log envelope.
    pub mel_bands: usize,
    /// Frequencies the envelope is evaluated at, 0 to Nyquist (an FFT of twice as many).
    pub spectrum_points: usize,
    /// Frames this far below the loud level are left out of the utterance's mean, dB.
    pub speech_floor_db: f64,
    /// Weight of the training mean in the utterance's mean, in frames.
    pub mean_prior_frames: f64,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        EnvelopeConfig {
            mel_bands: 24,
            spectrum_points: 128,
            speech_floor_db: 30.0,
            mean_prior_frames: 100.0,
        }
    }
}

/// Values per frame after the mel bands: three levels, ln error, voicing error, voiced, ln F0.
pub const EXTRA_DIMS: usize = 7;

/// The percentiles of the frame levels the second and third level features are taken from.
pub const LEVEL_PERCENTILES: [f64; 2] = [0.8, 0.1];

/// The levels (dB re the loud level) at [`LEVEL_PERCENTILES`] of a file's frames.
pub fn level_references(level_db: &[f64]) -> [f64; 2] {
    if level_db.is_empty() {
        return [0.0; 2];
    }
    let mut sorted = level_db.to_vec();
    sorted.sort_by(f64::total_cmp);
    LEVEL_PERCENTILES.map(|q| sorted[((sorted.len() - 1) as f64 * q).round() as usize])
}

impl EnvelopeConfig {
    /// Values per frame.
    pub fn dims(&self) -> usize {
        self.mel_bands + EXTRA_DIMS
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(4..=80).contains(&self.mel_bands) {
            return Err(Error::invalid("mel bands", self.mel_bands, "expected 4-80"));
        }
        if !(self.mel_bands..=4096).contains(&self.spectrum_points) {
            return Err(Error::invalid(
                "spectrum points",
                self.spectrum_points,
                "expected at least one per mel band, at most 4096",
            ));
        }
        if !(self.speech_floor_db.is_finite() && self.speech_floor_db > 0.0) {
            return Err(Error::invalid(
                "speech floor",
                self.speech_floor_db,
                "expected > 0 dB",
            ));
        }
        if !(self.mean_prior_frames.is_finite() && self.mean_prior_frames >= 0.0) {
            return Err(Error::invalid(
                "mean prior",
                self.mean_prior_frames,
                "expected >= 0 frames",
            ));
        }
        Ok(())
    }
}

/// Mel of a frequency in Hz (O'Shaughnessy 1987).
pub fn hz_to_mel(hz: f64) -> f64 {
    2595.0 * (1.0 + hz / 700.0).log10()
}

/// Frequency in Hz of a mel value.
pub fn mel_to_hz(mel: f64) -> f64 {
    700.0 * (10f64.powf(mel / 2595.0) - 1.0)
}

/// Triangular mel filters over `points` frequencies ω_m = π m / points, as (first point,
/// weights normalised to sum to 1) per band: the band value is a weighted mean of the log
/// envelope. Centres are equally spaced in mel from 0 to Nyquist (bands + 2 edges).
pub fn mel_filters(bands: usize, points: usize, sample_rate_hz: u32) -> Vec<(usize, Vec<f64>)> {
    let nyquist = f64::from(sample_rate_hz) / 2.0;
    let top = hz_to_mel(nyquist);
    let edge = |b: usize| mel_to_hz(top * b as f64 / (bands + 1) as f64);
    let hz_of = |m: usize| nyquist * m as f64 / points as f64;
    (0..bands)
        .map(|b| {
            let (lo, mid, hi) = (edge(b), edge(b + 1), edge(b + 2));
            let mut first = usize::MAX;
            let mut w = Vec::new();
            for m in 0..points {
                let f = hz_of(m);
                let v = if f > lo && f <= mid {
                    (f - lo) / (mid - lo)
                } else if f > mid && f < hi {
                    (hi - f) / (hi - mid)
                } else {
                    0.0
                };
                if v > 0.0 {
                    if first == usize::MAX {
                        first = m;
                    }
                    // Points between two with weight are contiguous: a triangle.
                    w.resize(m - first, 0.0);
                    w.push(v);
                }
            }
            if w.is_empty() {
                // A band narrower than the point spacing: the nearest point.
                let m = ((mid / nyquist * points as f64).round() as usize).min(points - 1);
                return (m, vec![1.0]);
            }
            let sum: f64 = w.iter().sum();
            (first, w.into_iter().map(|v| v / sum).collect())
        })
        .collect()
}

/// Computes the static features of frames one at a time (owns the FFT plan and scratch).
pub struct EnvelopeExtractor {
    config: EnvelopeConfig,
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    filters: Vec<(usize, Vec<f64>)>,
    power: Vec<f64>,
}

impl std::fmt::Debug for EnvelopeExtractor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvelopeExtractor")
            .field("config", &self.config)
            .finish()
    }
}

impl EnvelopeExtractor {
    /// An extractor for frames analysed at `sample_rate_hz`.
    pub fn new(config: &EnvelopeConfig, sample_rate_hz: u32) -> Self {
        let n = config.spectrum_points;
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(2 * n);
        EnvelopeExtractor {
            config: *config,
            input: fft.make_input_vec(),
            output: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            fft,
            filters: mel_filters(config.mel_bands, n, sample_rate_hz),
            power: vec![0.0; n],
        }
    }

    /// The log mel bands ln Σ_m w_bm / |A(e^{jπm/N})|² of predictor coefficients `a` into
    /// `out` (`mel_bands` values): A from an FFT of 1, −a_1, …, −a_P zero-extended to 2N
    /// (Lewis eq. 4; orders of 2N or more folded, which samples A at the same frequencies).
    pub fn mel_envelope(&mut self, a: &[f64], out: &mut [f64]) {
        let n2 = 2 * self.config.spectrum_points;
        self.input.fill(0.0);
        self.input[0] = 1.0;
        for (k, &ak) in a.iter().enumerate() {
            self.input[(k + 1) % n2] -= ak;
        }
        self.fft
            .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
            .expect("buffer sizes come from the plan");
        for (p, c) in self.power.iter_mut().zip(&self.output) {
            *p = 1.0 / (c.re * c.re + c.im * c.im).max(1e-24);
        }
        for ((first, w), o) in self.filters.iter().zip(out.iter_mut()) {
            let s: f64 = w
                .iter()
                .zip(&self.power[*first..])
                .map(|(w, v)| w * v)
                .sum();
            *o = fast_ln(s.max(1e-300));
        }
    }

    /// [`EnvelopeExtractor::mel_envelope`] rounded to single precision: the values the
    /// network's features are made of, whether a frame store keeps them or they are computed
    /// again.
    pub fn mel_f32(&mut self, a: &[f64], out: &mut [f32]) {
        let mut mel = [0.0f64; 80];
        let bands = self.config.mel_bands;
        self.mel_envelope(a, &mut mel[..bands]);
        for (o, m) in out.iter_mut().zip(&mel[..bands]) {
            *o = *m as f32;
        }
    }

    /// Frame `t`'s log mel envelope into `out`: the store's copy if it keeps one, else
    /// computed from its coefficients.
    pub fn mel_of<F: FrameView + ?Sized>(&mut self, frames: &F, t: usize, out: &mut [f32]) {
        match frames.mel_bands(t) {
            Some(m) => out.copy_from_slice(m),
            None => self.mel_f32(frames.coefficients(t), out),
        }
    }

    /// Frame `t`'s features, not yet mean-normalised, into `out` (`dims` values), given its
    /// level re the loud level and the file's [`level_references`].
    pub fn frame<F: FrameView + ?Sized>(
        &mut self,
        frames: &F,
        t: usize,
        level_db: f64,
        references: &[f64; 2],
        out: &mut [f32],
    ) {
        let bands = self.config.mel_bands;
        self.mel_of(frames, t, &mut out[..bands]);
        let db = |v: f64| (v.clamp(-80.0, 80.0) / 20.0) as f32;
        out[bands] = db(level_db);
        out[bands + 1] = db(level_db - references[0]);
        out[bands + 2] = db(level_db - references[1]);
        out[bands + 3] = frames.error(t).clamp(1e-5, 1.0).ln() as f32;
        out[bands + 4] = frames.voicing_error(t).clamp(0.0, 1.0) as f32;
        let f0 = frames.f0_hz(t).filter(|f| f.is_finite() && *f > 0.0);
        out[bands + 5] = if frames.voiced(t) { 1.0 } else { 0.0 };
        out[bands + 6] = f0.map_or(0.0, |f| (f / 150.0).ln()) as f32;
    }
}

/// The utterance's mean of the mel bands over its speech frames (level above
/// −`speech_floor_db`; all frames when fewer than ten are), shrunk towards `prior` (the
/// training mean) with the weight of `mean_prior_frames` frames: (Σ x + τ μ₀) / (n + τ).
pub fn utterance_mean<F: FrameView + ?Sized>(
    frames: &F,
    level_db: &[f64],
    extractor: &mut EnvelopeExtractor,
    prior: &[f64],
) -> Vec<f64> {
    let config = extractor.config;
    let bands = config.mel_bands;
    let mut sum = vec![0.0; bands];
    let mut mel = vec![0.0f32; bands];
    let speech = level_db
        .iter()
        .filter(|&&l| l > -config.speech_floor_db)
        .count();
    let all = speech < 10;
    let mut n = 0usize;
    for (t, &l) in level_db.iter().enumerate() {
        if all || l > -config.speech_floor_db {
            extractor.mel_of(frames, t, &mut mel);
            for (s, m) in sum.iter_mut().zip(&mel) {
                *s += f64::from(*m);
            }
            n += 1;
        }
    }
    let tau = config.mean_prior_frames;
    let denom = n as f64 + tau;
    (0..bands)
        .map(|b| {
            let p = prior.get(b).copied().unwrap_or(0.0);
            if denom > 0.0 {
                (sum[b] + tau * p) / denom
            } else {
                p
            }
        })
        .collect()
}

/// Every frame's normalised features, row-major `frames × dims` (the whole-utterance form of
/// [`EnvelopeChunks`]).
pub fn envelope_features<F: FrameView + ?Sized>(
    frames: &F,
    sample_rate_hz: u32,
    config: &EnvelopeConfig,
    prior: &[f64],
) -> Vec<f32> {
    let level = relative_level_db(frames);
    let mut chunks = EnvelopeChunks::new(frames, &level, sample_rate_hz, config, prior);
    let mut out = vec![0.0; frames.len() * config.dims()];
    chunks.rows(frames, 0, frames.len() as isize, &mut out);
    out
}

/// The normalised features of an utterance, any range of frames at a time: the mean is taken
/// over every frame first, then [`EnvelopeChunks::rows`] computes rows on demand (frames
/// outside the utterance repeat its first or last frame), so a long file is featurised a chunk
/// at a time with the values of the whole.
#[derive(Debug)]
pub struct EnvelopeChunks<'a> {
    extractor: EnvelopeExtractor,
    level_db: &'a [f64],
    references: [f64; 2],
    mean: Vec<f64>,
    frames: usize,
}

impl<'a> EnvelopeChunks<'a> {
    /// Prepares the features of `frames`, whose levels are `level_db` (the mean pass).
    pub fn new<F: FrameView + ?Sized>(
        frames: &F,
        level_db: &'a [f64],
        sample_rate_hz: u32,
        config: &EnvelopeConfig,
        prior: &[f64],
    ) -> Self {
        let mut extractor = EnvelopeExtractor::new(config, sample_rate_hz);
        let mean = utterance_mean(frames, level_db, &mut extractor, prior);
        EnvelopeChunks {
            extractor,
            level_db,
            references: level_references(level_db),
            mean,
            frames: frames.len(),
        }
    }

    /// Writes the rows of frames `first..end` (clamped into the utterance: frames before its
    /// start repeat frame 0, after its end the last frame) into `out` (`dims` values a row).
    pub fn rows<F: FrameView + ?Sized>(
        &mut self,
        frames: &F,
        first: isize,
        end: isize,
        out: &mut [f32],
    ) {
        let dims = self.extractor.config.dims();
        let bands = self.extractor.config.mel_bands;
        if self.frames == 0 {
            out.fill(0.0);
            return;
        }
        let last = self.frames as isize - 1;
        for (row, t) in out.chunks_exact_mut(dims).zip(first..end) {
            let t = t.clamp(0, last) as usize;
            self.extractor
                .frame(frames, t, self.level_db[t], &self.references, row);
            for (v, m) in row[..bands].iter_mut().zip(&self.mean) {
                *v = (f64::from(*v) - m) as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Frame;

    fn frame(a: Vec<f64>, rms: f64) -> Frame {
        Frame {
            time_s: 0.0,
            start_sample: 0,
            end_sample: 0,
            gain: rms,
            error: 0.05,
            voicing_error: 0.2,
            rms,
            voiced: true,
            f0_hz: Some(300.0),
            reflection: vec![0.0; a.len()],
            coefficients: a,
        }
    }

    #[test]
    fn mel_filters_tile_the_band_and_average_to_one() {
        let f = mel_filters(24, 128, 16_000);
        assert_eq!(f.len(), 24);
        for (first, w) in &f {
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(first + w.len() <= 128);
        }
        // Centres rise and the top band reaches past 6 kHz (the fricative noise of s and sh).
        let centre = |b: usize| {
            let (first, w) = &f[b];
            w.iter()
                .enumerate()
                .map(|(i, v)| v * (first + i) as f64 * 8000.0 / 128.0)
                .sum::<f64>()
        };
        for b in 1..24 {
            assert!(centre(b) > centre(b - 1));
        }
        assert!(centre(23) > 6000.0, "{}", centre(23));
        assert!((hz_to_mel(1000.0) - 1000.0).abs() < 0.5);
        assert!((mel_to_hz(hz_to_mel(3456.0)) - 3456.0).abs() < 1e-9);
    }

    #[test]
    fn a_resonance_peaks_in_the_band_around_its_frequency() {
        // One pole pair at 5 kHz (r = 0.95) at 16 kHz: the band nearest 5 kHz is the highest.
        let (r, theta) = (0.95f64, std::f64::consts::TAU * 5000.0 / 16_000.0);
        let a = vec![2.0 * r * theta.cos(), -r * r];
        let config = EnvelopeConfig::default();
        let mut x = EnvelopeExtractor::new(&config, 16_000);
        let mut mel = vec![0.0; 24];
        x.mel_envelope(&a, &mut mel);
        let peak = (0..24).max_by(|&i, &j| mel[i].total_cmp(&mel[j])).unwrap();
        let f = mel_filters(24, 128, 16_000);
        let (first, w) = &f[peak];
        let lo = *first as f64 * 62.5;
        let hi = (first + w.len()) as f64 * 62.5;
        assert!(
            lo <= 5000.0 && 5000.0 <= hi,
            "peak band {peak}: {lo}-{hi} Hz"
        );
    }

    #[test]
    fn the_mean_is_shrunk_towards_the_prior_for_short_files() {
        let a = vec![0.5, -0.2];
        let config = EnvelopeConfig {
            mean_prior_frames: 10.0,
            ..EnvelopeConfig::default()
        };
        let mut x = EnvelopeExtractor::new(&config, 16_000);
        let mut own = vec![0.0f32; 24];
        x.mel_f32(&a, &mut own);
        let prior = vec![1.0; 24];
        for n in [10usize, 1000] {
            let frames: Vec<Frame> = (0..n).map(|_| frame(a.clone(), 0.1)).collect();
            let level = relative_level_db(frames.as_slice());
            let mean = utterance_mean(frames.as_slice(), &level, &mut x, &prior);
            let w = n as f64 / (n as f64 + 10.0);
            for b in 0..24 {
                let want = w * f64::from(own[b]) + (1.0 - w) * 1.0;
                assert!((mean[b] - want).abs() < 1e-9, "{n} frames, band {b}");
            }
        }
        // Rows: normalised bands, then the levels re the loud, 80th- and 10th-percentile
        // frames, ln error, voicing error, voiced, ln F0/150. Frames 0-9 are 20 dB down.
        let frames: Vec<Frame> = (0..20)
            .map(|t| frame(a.clone(), if t < 10 { 0.01 } else { 0.1 }))
            .collect();
        let feats = envelope_features(frames.as_slice(), 16_000, &config, &prior);
        assert_eq!(feats.len(), 20 * config.dims());
        let row = &feats[5 * config.dims()..6 * config.dims()];
        assert!((row[24] + 1.0).abs() < 1e-6, "level re loud {}", row[24]);
        assert!(
            (row[25] + 1.0).abs() < 1e-6,
            "level re 80th percentile {}",
            row[25]
        );
        assert!(row[26].abs() < 1e-6, "level re 10th percentile {}", row[26]);
        assert!((row[27] - 0.05f32.ln()).abs() < 1e-6);
        assert!((row[28] - 0.2).abs() < 1e-6);
        assert_eq!(row[29], 1.0);
        assert!((row[30] - 2f32.ln()).abs() < 1e-6);
    }

    #[test]
    fn chunks_give_the_rows_of_the_whole_and_clamp_at_the_ends() {
        let frames: Vec<Frame> = (0..50)
            .map(|t| {
                frame(
                    vec![0.9 * ((t as f64) * 0.3).sin(), -0.3],
                    0.01 + t as f64 * 0.01,
                )
            })
            .collect();
        let config = EnvelopeConfig::default();
        let prior = vec![0.0; 24];
        let whole = envelope_features(frames.as_slice(), 16_000, &config, &prior);
        let level = relative_level_db(frames.as_slice());
        let mut chunks = EnvelopeChunks::new(frames.as_slice(), &level, 16_000, &config, &prior);
        let d = config.dims();
        let mut out = vec![0.0; 13 * d];
        chunks.rows(frames.as_slice(), -3, 10, &mut out);
        for r in 0..13 {
            let t = (r as isize - 3).max(0) as usize;
            assert_eq!(
                &out[r * d..(r + 1) * d],
                &whole[t * d..(t + 1) * d],
                "row {r}"
            );
        }
        chunks.rows(frames.as_slice(), 45, 58, &mut out);
        for r in 0..13 {
            let t = (45 + r).min(49);
            assert_eq!(
                &out[r * d..(r + 1) * d],
                &whole[t * d..(t + 1) * d],
                "row {r}"
            );
        }
    }
}
