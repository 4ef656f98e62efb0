//! Per-frame features for the classifiers, all computed from the analysis frames' LPC.
//!
//! * The paper's template feature: the 32-point gain-normalised log LPC spectrum
//!   ln 1/|A(e^jω)| ([`LpcSpectrum::log_shape`], Lewis eq. 4).
//! * The mixture models' feature: LPC cepstra c_1..c_N by the standard recursion from the
//!   predictor coefficients (Markel & Gray; Rabiner & Juang eq. 3.83), the frame's log level,
//!   optionally its voicing error, with per-utterance cepstral mean normalisation and
//!   regression deltas.

use serde::{Deserialize, Serialize};

use super::frames::FrameView;
use crate::analysis::LpcSpectrum;
use crate::error::{Error, Result};

/// Points of the template spectrum (the paper's 32).
pub const SPECTRUM_POINTS: usize = 32;

/// LPC cepstrum of H(z) = 1 / A(z), A(z) = 1 − Σ a_k z^−k, for n = 1..=out.len():
/// c_n = a_n + Σ_{k=1}^{n−1} (k/n) c_k a_{n−k}, with a_n = 0 for n > P.
/// (c_0 = ln gain is left to the caller.)
pub fn lpc_cepstrum(a: &[f64], out: &mut [f64]) {
    let p = a.len();
    for n in 1..=out.len() {
        let mut c = if n <= p { a[n - 1] } else { 0.0 };
        let lo = n.saturating_sub(p).max(1);
        for k in lo..n {
            c += (k as f64 / n as f64) * out[k - 1] * a[n - k - 1];
        }
        out[n - 1] = c;
    }
}

/// What the mixture models see per frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default)]
pub struct FeatureConfig {
    /// Number of LPC cepstra c_1..c_N.
    pub cepstra: usize,
    /// Add the frame's log level (ln RMS relative to the file's loud level).
    pub energy: bool,
    /// Add the frame's voicing error (the residual's pitch-prediction error, 0–1).
    pub voicing: bool,
    /// Subtract the utterance's mean cepstrum over its speech frames (CMN).
    pub mean_normalisation: bool,
    /// Add regression deltas of every static feature.
    pub deltas: bool,
    /// Add second-order deltas (accelerations; only with `deltas`).
    pub accelerations: bool,
    /// Half-width of the delta regression, seconds (rounded to whole frames, at least one).
    pub delta_half_width_s: f64,
    /// Frames this far below the file's loud level are left out of the cepstral mean, dB.
    pub speech_floor_db: f64,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        FeatureConfig {
            cepstra: 16,
            energy: true,
            voicing: true,
            mean_normalisation: true,
            deltas: true,
            accelerations: false,
            delta_half_width_s: 2.0 / 60.0,
            speech_floor_db: 30.0,
        }
    }
}

impl FeatureConfig {
    /// Static features per frame.
    pub fn static_dims(&self) -> usize {
        self.cepstra + usize::from(self.energy) + usize::from(self.voicing)
    }

    /// Total features per frame.
    pub fn dims(&self) -> usize {
        self.static_dims()
            * (1 + usize::from(self.deltas) + usize::from(self.deltas && self.accelerations))
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(1..=64).contains(&self.cepstra) {
            return Err(Error::invalid("cepstra", self.cepstra, "expected 1-64"));
        }
        if !(self.delta_half_width_s.is_finite() && self.delta_half_width_s > 0.0) {
            return Err(Error::invalid(
                "delta half-width",
                self.delta_half_width_s,
                "expected > 0 s",
            ));
        }
        if !(self.speech_floor_db.is_finite() && self.speech_floor_db > 0.0) {
            return Err(Error::invalid(
                "speech floor",
                self.speech_floor_db,
                "expected > 0 dB",
            ));
        }
        Ok(())
    }
}

/// Features of every frame of an utterance, row-major (`frames × dims`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FeatureMatrix {
    /// Values per frame.
    pub dims: usize,
    /// `frames × dims` values.
    pub data: Vec<f64>,
}

impl FeatureMatrix {
    /// A matrix of no frames.
    pub fn empty(dims: usize) -> Self {
        FeatureMatrix {
            dims,
            data: Vec::new(),
        }
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.data.len().checked_div(self.dims).unwrap_or(0)
    }

    /// The features of frame `t`.
    pub fn row(&self, t: usize) -> &[f64] {
        &self.data[t * self.dims..(t + 1) * self.dims]
    }
}

/// The file's loud level from its frames ([`crate::analysis::loud_level`], the figure the
/// analysis computed as [`crate::Analysis::loud_level`]).
pub fn loud_level<F: FrameView + ?Sized>(frames: &F) -> f64 {
    crate::analysis::loud_level((0..frames.len()).map(|t| frames.rms(t)).collect())
}

/// Frame level in dB relative to the file's loud level, floored at −100 dB (and −100 dB for
/// frames of digital silence). The loud level is taken as at least 1e−9 (−180 dBFS), so a file
/// of digital silence is silence throughout rather than "as loud as itself".
pub fn relative_level_db<F: FrameView + ?Sized>(frames: &F) -> Vec<f64> {
    let loud = loud_level(frames).max(1e-9);
    (0..frames.len())
        .map(|t| {
            let rms = frames.rms(t);
            if rms <= 1e-12 {
                -100.0 // digital silence
            } else {
                (20.0 * (rms / loud).log10()).max(-100.0)
            }
        })
        .collect()
}

/// The 32-point log spectra ln 1/|A| of every frame (the template feature), row-major.
pub fn log_spectra<F: FrameView + ?Sized>(frames: &F) -> FeatureMatrix {
    let mut spectrum = LpcSpectrum::new(SPECTRUM_POINTS);
    let mut data = vec![0.0; frames.len() * SPECTRUM_POINTS];
    for (t, out) in data.chunks_exact_mut(SPECTRUM_POINTS).enumerate() {
        spectrum.log_shape(frames.coefficients(t), out);
    }
    FeatureMatrix {
        dims: SPECTRUM_POINTS,
        data,
    }
}

/// Computes the mixture-model features of an utterance's frames analysed at `frame_rate_hz`:
/// [`cepstral_feature_chunks`] with the whole utterance as one chunk.
pub fn cepstral_features<F: FrameView + ?Sized>(
    frames: &F,
    frame_rate_hz: f64,
    config: &FeatureConfig,
) -> FeatureMatrix {
    let mut out = FeatureMatrix::empty(config.dims());
    let level_db = relative_level_db(frames);
    let whole = frames.len();
    cepstral_feature_chunks(
        &mut { frames },
        &level_db,
        frame_rate_hz,
        config,
        whole,
        |_, rows| {
            out.data.extend_from_slice(&rows.data);
        },
    );
    out
}

/// [`cepstral_features`] a chunk at a time, in bounded memory: `each(first, rows)` gets the
/// features of frames `first..first + rows.frames()` for consecutive chunks of `chunk_frames`,
/// the same values as the whole matrix. `level_db` is every frame's [`relative_level_db`].
/// After each chunk the frames are told which coefficients no later chunk reads
/// ([`FrameView::release_coefficients_before`]; borrowed frames keep them).
pub fn cepstral_feature_chunks<F: FrameView>(
    frames: &mut F,
    level_db: &[f64],
    frame_rate_hz: f64,
    config: &FeatureConfig,
    chunk_frames: usize,
    mut each: impl FnMut(usize, &FeatureMatrix),
) {
    let mut chunks = CepstralChunks::new(&*frames, level_db, frame_rate_hz, config, chunk_frames);
    let mut rows = FeatureMatrix::empty(config.dims());
    while let Some(first) = chunks.next_chunk(&*frames, &mut rows) {
        each(first, &rows);
        frames.release_coefficients_before(chunks.needed_from());
    }
}

/// The cepstral features of an utterance computed a chunk of frames at a time. The cepstral
/// mean is summed over all the frames first (in the same order as the whole-matrix features);
/// the deltas are local, so each chunk is computed with a margin of neighbours. It holds no
/// borrow of the frames between chunks, so the frames before
/// [`CepstralChunks::needed_from`] can be let go once a chunk is out.
#[derive(Clone, Debug)]
struct CepstralChunks<'a> {
    config: FeatureConfig,
    frame_rate_hz: f64,
    frames: usize,
    chunk_frames: usize,
    level_db: &'a [f64],
    mean: Vec<f64>,
    half: usize,
    margin: usize,
    next: usize,
    local: Vec<f64>,
}

impl<'a> CepstralChunks<'a> {
    /// Prepares the features of `frames`, whose levels are `level_db` (the cepstral mean pass).
    fn new<F: FrameView + ?Sized>(
        frames: &F,
        level_db: &'a [f64],
        frame_rate_hz: f64,
        config: &FeatureConfig,
        chunk_frames: usize,
    ) -> Self {
        let nc = config.cepstra;
        let mut cepstrum = vec![0.0; nc];
        let mut mean = vec![0.0; nc];
        if config.mean_normalisation && !frames.is_empty() {
            let speech = level_db
                .iter()
                .filter(|&&l| l > -config.speech_floor_db)
                .count();
            let all = speech < 10;
            let mut members = 0usize;
            for (t, &frame_level) in level_db.iter().enumerate() {
                if all || frame_level > -config.speech_floor_db {
                    lpc_cepstrum(frames.coefficients(t), &mut cepstrum);
                    for (m, v) in mean.iter_mut().zip(&cepstrum) {
                        *m += v;
                    }
                    members += 1;
                }
            }
            for m in &mut mean {
                *m /= members as f64;
            }
        }
        let half = ((config.delta_half_width_s * frame_rate_hz).round() as usize).max(1);
        let margin = if config.deltas {
            half * (1 + usize::from(config.accelerations))
        } else {
            0
        };
        CepstralChunks {
            config: *config,
            frame_rate_hz,
            frames: frames.len(),
            chunk_frames: chunk_frames.max(1),
            level_db,
            mean,
            half,
            margin,
            next: 0,
            local: Vec::new(),
        }
    }

    /// The first frame whose coefficients the chunks still to come read.
    fn needed_from(&self) -> usize {
        self.next.saturating_sub(self.margin)
    }

    /// Writes the next chunk's features into `rows` and returns its first frame, or `None`
    /// after the last chunk.
    fn next_chunk<F: FrameView + ?Sized>(
        &mut self,
        frames: &F,
        rows: &mut FeatureMatrix,
    ) -> Option<usize> {
        let (n, first) = (self.frames, self.next);
        if first >= n {
            return None;
        }
        let config = &self.config;
        let dims = config.dims();
        let stat = config.static_dims();
        let nc = config.cepstra;
        let last = (first + self.chunk_frames).min(n);
        let (lo, hi) = (
            first.saturating_sub(self.margin),
            (last + self.margin).min(n),
        );
        let local = &mut self.local;
        local.clear();
        local.resize((hi - lo) * dims, 0.0);
        for t in lo..hi {
            let row = &mut local[(t - lo) * dims..(t - lo) * dims + stat];
            lpc_cepstrum(frames.coefficients(t), &mut row[..nc]);
            let mut j = nc;
            if config.energy {
                row[j] = self.level_db[t].max(-80.0) / 20.0;
                j += 1;
            }
            if config.voicing {
                row[j] = frames.voicing_error(t);
            }
            if config.mean_normalisation {
                for (v, m) in row[..nc].iter_mut().zip(&self.mean) {
                    *v -= m;
                }
            }
        }
        if config.deltas {
            let (half, rate, span) = (self.half, self.frame_rate_hz, (lo, hi, n));
            deltas_within(local, dims, 0, stat, stat, half, rate, span);
            if config.accelerations {
                deltas_within(local, dims, stat, 2 * stat, stat, half, rate, span);
            }
        }
        rows.dims = dims;
        rows.data.clear();
        rows.data
            .extend_from_slice(&local[(first - lo) * dims..(last - lo) * dims]);
        self.next = last;
        Some(first)
    }
}

/// Regression deltas d_t = Σ_k k (x_{t+k} − x_{t−k}) / (2 Σ k²), times the frame rate (units per
/// second), of the columns `src..src + count` into `dst..`, for the rows `lo..hi` (held in
/// `data`, `stride` values a row) of a signal of `n` frames. Neighbours past the signal's ends
/// repeat its end frames; rows whose neighbours lie outside `lo..hi` (but inside the signal)
/// come out wrong and must not be used.
#[allow(clippy::too_many_arguments)]
fn deltas_within(
    data: &mut [f64],
    stride: usize,
    src: usize,
    dst: usize,
    count: usize,
    half: usize,
    frame_rate_hz: f64,
    (lo, hi, n): (usize, usize, usize),
) {
    let norm: f64 = 2.0 * (1..=half).map(|k| (k * k) as f64).sum::<f64>();
    let scale = frame_rate_hz / norm;
    for t in lo..hi {
        for j in 0..count {
            let mut acc = 0.0;
            for k in 1..=half {
                let next = (t + k).min(n - 1).min(hi - 1) - lo;
                let prev = t.saturating_sub(k).max(lo) - lo;
                acc += k as f64 * (data[next * stride + src + j] - data[prev * stride + src + j]);
            }
            data[(t - lo) * stride + dst + j] = acc * scale;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Frame;
    use crate::analysis::levinson::reflection_to_lpc;
    use rand::{RngExt, SeedableRng};

    /// The lip-sync's loud level is the analysis's own figure, to the bit, at the built-in
    /// set's settings and at the analysis defaults (with and without the input high-pass).
    #[test]
    fn the_loud_level_is_the_analysis_figure() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav");
        let audio = crate::read_audio(path).unwrap();
        for config in [
            crate::lipsync::ReferenceSet::builtin().analysis,
            crate::AnalysisConfig::for_rate(16_000),
        ] {
            let analysis = crate::analysis::analyze(&audio, config).unwrap();
            assert!(analysis.loud_level > 1e-3, "{}", analysis.loud_level);
            assert_eq!(
                loud_level(analysis.frames.as_slice()).to_bits(),
                analysis.loud_level.to_bits()
            );
        }
    }

    #[test]
    fn cepstrum_recursion_matches_the_log_spectrum_cosine_series() {
        // ln 1/A(z) = Σ_{n≥1} c_n z^−n for a minimum-phase A with a_0 = 1, so
        // ln|1/A(e^jω)| = Σ c_n cos(nω) and c_n = (2/π) ∫_0^π ln|1/A| cos(nω) dω.
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for order in [1usize, 4, 12, 24] {
            let k: Vec<f64> = (0..order).map(|_| rng.random::<f64>() - 0.5).collect();
            let mut a = vec![0.0; order];
            reflection_to_lpc(&k, &mut a);
            let mut c = vec![0.0; 30];
            lpc_cepstrum(&a, &mut c);
            // Midpoint rule over (0, π): exponentially accurate for this smooth periodic
            // integrand once the points resolve the sharpest resonance.
            let points = 1 << 15;
            let log_mag: Vec<(f64, f64)> = (0..points)
                .map(|m| {
                    let w = std::f64::consts::PI * (m as f64 + 0.5) / points as f64;
                    let (mut re, mut im) = (1.0, 0.0);
                    for (k, &ak) in a.iter().enumerate() {
                        re -= ak * (w * (k + 1) as f64).cos();
                        im += ak * (w * (k + 1) as f64).sin();
                    }
                    (w, -0.5 * (re * re + im * im).ln())
                })
                .collect();
            for (n, &cn) in c.iter().enumerate().map(|(i, v)| (i + 1, v)) {
                let numeric: f64 = log_mag
                    .iter()
                    .map(|(w, l)| l * (w * n as f64).cos())
                    .sum::<f64>()
                    * 2.0
                    / points as f64;
                assert!(
                    (cn - numeric).abs() < 1e-6 * (1.0 + cn.abs()),
                    "P {order} n {n}: recursion {cn} vs integral {numeric}"
                );
            }
        }
    }

    #[test]
    fn single_pole_cepstrum_is_a_power_series() {
        // 1/(1 − r z^−1): ln = Σ r^n / n z^−n, so c_n = r^n / n.
        let r = 0.7f64;
        let mut c = vec![0.0; 8];
        lpc_cepstrum(&[r], &mut c);
        for (i, v) in c.iter().enumerate() {
            let n = (i + 1) as f64;
            assert!((v - r.powf(n) / n).abs() < 1e-12, "c_{n} = {v}");
        }
    }

    fn frame(coefficients: Vec<f64>, rms: f64, voicing_error: f64) -> Frame {
        Frame {
            time_s: 0.0,
            start_sample: 0,
            end_sample: 0,
            gain: rms,
            error: 0.1,
            voicing_error,
            rms,
            voiced: voicing_error < 0.3,
            f0_hz: None,
            reflection: vec![0.0; coefficients.len()],
            coefficients,
        }
    }

    #[test]
    fn mean_normalisation_removes_a_fixed_spectral_tilt_and_deltas_track_slopes() {
        // Two utterances differing by a fixed channel (an extra pole: a constant cepstral
        // offset) give the same normalised cepstra.
        let base: Vec<Vec<f64>> = (0..40)
            .map(|t| vec![0.5 * (t as f64 * 0.3).sin(), -0.2 + 0.01 * t as f64])
            .collect();
        let config = FeatureConfig {
            cepstra: 6,
            voicing: false,
            ..FeatureConfig::default()
        };
        let frames_a: Vec<Frame> = base.iter().map(|a| frame(a.clone(), 0.5, 0.1)).collect();
        let fa = cepstral_features(frames_a.as_slice(), 60.0, &config);
        // Cascade with 1/(1 − 0.4 z^−1): cepstra add r^n/n.
        let frames_b: Vec<Frame> = base
            .iter()
            .map(|a| {
                // (1 − a1 z^−1 − a2 z^−2)(1 − 0.4 z^−1) = 1 − (a1+0.4) z^−1 − (a2 − 0.4 a1) z^−2 + 0.4 a2 z^−3
                let b = vec![a[0] + 0.4, a[1] - 0.4 * a[0], -0.4 * a[1]];
                frame(b, 0.5, 0.1)
            })
            .collect();
        let fb = cepstral_features(frames_b.as_slice(), 60.0, &config);
        assert_eq!(fa.dims, config.dims());
        for t in 0..40 {
            for j in 0..6 {
                assert!(
                    (fa.row(t)[j] - fb.row(t)[j]).abs() < 1e-9,
                    "frame {t} c{j}: {} vs {}",
                    fa.row(t)[j],
                    fb.row(t)[j]
                );
            }
        }
        // The energy delta of a level rising 1 dB per frame at 60 frames/s is 60 dB/s,
        // in the feature's units (dB / 20) 3 per second, away from the ends.
        let rising: Vec<Frame> = (0..30)
            .map(|t| frame(vec![0.1], 10f64.powf((t as f64 - 29.0) / 20.0), 0.1))
            .collect();
        let fr = cepstral_features(rising.as_slice(), 60.0, &config);
        let stat = config.static_dims();
        let energy_delta = fr.row(15)[stat + 6];
        assert!((energy_delta - 3.0).abs() < 1e-9, "{energy_delta}");
    }

    #[test]
    fn features_are_the_same_whatever_the_chunk_size() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(21);
        let frames: Vec<Frame> = (0..230)
            .map(|t| {
                let k: Vec<f64> = (0..12).map(|_| rng.random_range(-0.9..0.9)).collect();
                let mut a = vec![0.0; 12];
                reflection_to_lpc(&k, &mut a);
                let loud = if (t / 40) % 2 == 0 { 0.3 } else { 1e-4 };
                frame(
                    a,
                    loud * rng.random_range(0.5..1.0),
                    rng.random_range(0.0..1.0),
                )
            })
            .collect();
        for config in [
            FeatureConfig::default(),
            FeatureConfig {
                accelerations: true,
                ..FeatureConfig::default()
            },
            FeatureConfig {
                deltas: false,
                mean_normalisation: false,
                ..FeatureConfig::default()
            },
        ] {
            for n in [0, 1, 5, 230] {
                let whole = cepstral_features(&frames[..n], 60.0, &config);
                let level = relative_level_db(&frames[..n]);
                for chunk in [1, 3, 7, 64, 1000] {
                    let mut got = Vec::new();
                    let mut next = 0;
                    let mut borrowed = &frames[..n];
                    cepstral_feature_chunks(
                        &mut borrowed,
                        &level,
                        60.0,
                        &config,
                        chunk,
                        |first, rows| {
                            assert_eq!(first, next);
                            next += rows.frames();
                            got.extend_from_slice(&rows.data);
                        },
                    );
                    assert_eq!(got, whole.data, "{config:?}, {n} frames, chunks of {chunk}");
                    // A frame table lets its coefficient blocks go behind the chunks (48-frame
                    // blocks in unit tests): the features are the same.
                    let mut table = crate::lipsync::frames::FrameTable::from_frames(&frames[..n]);
                    let mut released = Vec::new();
                    cepstral_feature_chunks(&mut table, &level, 60.0, &config, chunk, |_, rows| {
                        released.extend_from_slice(&rows.data);
                    });
                    assert_eq!(
                        released, whole.data,
                        "{config:?}, {n} frames, table, chunks of {chunk}"
                    );
                }
            }
        }
    }
}
