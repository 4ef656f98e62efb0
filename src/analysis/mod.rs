//! The shared LPC analysis core: audio → [`Frame`]s.
//!
//! Per frame (Lewis, "Linear prediction speech model" and "Algorithm"): pre-emphasis, a
//! window of about two hops, the autocorrelation R(0..P), the Durbin recursion for the
//! predictor coefficients a_k and reflection coefficients k_i, the normalized error E_P/R(0),
//! the gain α, the RMS, and a voicing decision with F0 from the residual (the pitch module: low-pass, period search, voicing path, F0 path).
//! Both the lip-sync path and the synthesizer read these frames and nothing else.

pub mod autocorrelation;
pub mod export;
pub(crate) mod filter;
pub(crate) mod formants;
mod grid;
pub(crate) mod kernels;
pub mod levels;
pub mod levinson;
pub(crate) mod pitch;
pub(crate) mod spectrum;
mod stream;
mod window;

use serde::{Deserialize, Serialize};

pub use formants::{Formant, formants};
pub use grid::{FrameGrid, GridPoint};
pub use spectrum::LpcSpectrum;
pub use stream::{
    AnalysisStream, DeferredDecisions, LiveAnalysis, LoudnessMeter, StreamInfo, analyze_file,
    analyze_file_deferred, measure_file, stream_file,
};
pub(crate) use stream::{measure_file_levels, stream_file_envelope};
pub use window::WindowKind;

use crate::audio::{Audio, Sample, resample};
use crate::error::{Error, Result};
use autocorrelation::{autocorrelation_padded, padded_len};
use filter::pre_emphasis_coefficient;
use levinson::levinson_durbin;
use pitch::PitchTracker;

/// Analysis settings. Defaults follow the paper: 20 kHz, order 24, 60 frames/s (twice a 30 fps
/// animation), a window of two hops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default)]
pub struct AnalysisConfig {
    /// The rate audio is resampled to before analysis, in Hz.
    pub sample_rate_hz: u32,
    /// LPC order P (number of predictor coefficients).
    pub order: usize,
    /// Analysis frames per second (the hop is `sample_rate_hz / frame_rate_hz` samples).
    pub frame_rate_hz: f64,
    /// Window length in milliseconds; `None` means two hops.
    pub window_ms: Option<f64>,
    /// Window shape.
    pub window: WindowKind,
    /// Corner of the one-pole pre-emphasis, μ = exp(−2π f / fs); 0 turns it off. The
    /// coefficients describe the pre-emphasised signal, and the synthesizer de-emphasises.
    pub pre_emphasis_hz: f64,
    /// Voicing threshold on the residual's pitch-prediction error: a frame is
    /// voiced when its error is below this. Lewis's 0.3.
    pub voicing_threshold: f64,
    /// Lowest F0 searched, Hz (the 13 ms longest lag).
    pub f0_min_hz: f64,
    /// Highest F0 searched, Hz (the 2.5 ms shortest lag).
    pub f0_max_hz: f64,
    /// Frames this many dB or more below the file's loud level (its 99th-percentile frame RMS)
    /// are silence: never voiced.
    pub silence_db: f64,
    /// Corner of a fourth-order Butterworth high-pass the signal goes through before anything
    /// else (the loud level included), in Hz; 0 turns it off. It takes out rumble below the
    /// voice (wind, handling, a knocked table), which otherwise sets the level and the envelope.
    /// Left out of the JSON when off.
    #[serde(skip_serializing_if = "is_zero")]
    pub high_pass_hz: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        AnalysisConfig {
            sample_rate_hz: 20_000,
            order: 24,
            frame_rate_hz: 60.0,
            window_ms: None,
            window: WindowKind::Hamming,
            pre_emphasis_hz: 50.0,
            voicing_threshold: 0.3,
            f0_min_hz: 1000.0 / 13.0,
            f0_max_hz: 400.0,
            silence_db: 30.0,
            high_pass_hz: 0.0,
        }
    }
}

impl AnalysisConfig {
    /// Defaults at another rate, with the paper's rule of thumb for the order:
    /// one pole pair per kHz plus four, P = rate / 1000 + 4.
    pub fn for_rate(sample_rate_hz: u32) -> Self {
        AnalysisConfig {
            sample_rate_hz,
            order: sample_rate_hz as usize / 1000 + 4,
            ..Self::default()
        }
    }

    /// The hop between frame centres, in (fractional) samples.
    pub fn hop_samples(&self) -> f64 {
        f64::from(self.sample_rate_hz) / self.frame_rate_hz
    }

    /// The window length in samples.
    pub fn window_samples(&self) -> usize {
        let ms = self.window_ms.unwrap_or(2000.0 / self.frame_rate_hz);
        (ms * f64::from(self.sample_rate_hz) / 1000.0).round() as usize
    }

    /// The window length in milliseconds, after the two-hop default is applied.
    pub fn window_length_ms(&self) -> f64 {
        self.window_ms.unwrap_or(2000.0 / self.frame_rate_hz)
    }

    /// Checks every field; the error names the first bad one and its accepted range.
    pub fn validate(&self) -> Result<()> {
        let rate = f64::from(self.sample_rate_hz);
        if !(4_000..=192_000).contains(&self.sample_rate_hz) {
            return Err(Error::invalid(
                "analysis rate",
                self.sample_rate_hz,
                "expected 4000-192000 Hz",
            ));
        }
        if !(self.frame_rate_hz.is_finite()
            && self.frame_rate_hz >= 1.0
            && self.frame_rate_hz <= rate / 8.0)
        {
            return Err(Error::invalid(
                "analysis frame rate",
                self.frame_rate_hz,
                format!(
                    "expected 1-{} frames/s at {} Hz",
                    rate / 8.0,
                    self.sample_rate_hz
                ),
            ));
        }
        if let Some(ms) = self.window_ms {
            if !(ms.is_finite() && ms > 0.0 && ms <= 1000.0) {
                return Err(Error::invalid("window length", ms, "expected 0-1000 ms"));
            }
        }
        let window = self.window_samples();
        if self.order == 0 || self.order > 100 || self.order >= window {
            return Err(Error::invalid(
                "order",
                self.order,
                format!(
                    "expected 1-{} (below the window's {window} samples)",
                    (window.saturating_sub(1)).min(100)
                ),
            ));
        }
        if !(self.pre_emphasis_hz.is_finite() && (0.0..=rate / 4.0).contains(&self.pre_emphasis_hz))
        {
            return Err(Error::invalid(
                "pre-emphasis",
                self.pre_emphasis_hz,
                format!("expected 0-{} Hz", rate / 4.0),
            ));
        }
        if !(self.voicing_threshold.is_finite() && (0.0..=1.0).contains(&self.voicing_threshold)) {
            return Err(Error::invalid(
                "voicing threshold",
                self.voicing_threshold,
                "expected 0-1",
            ));
        }
        if !(self.f0_min_hz.is_finite()
            && self.f0_min_hz >= 20.0
            && self.f0_max_hz.is_finite()
            && self.f0_max_hz > self.f0_min_hz * 1.5
            && self.f0_max_hz <= 1000.0)
        {
            return Err(Error::invalid(
                "pitch range",
                format!("{}-{} Hz", self.f0_min_hz, self.f0_max_hz),
                "expected 20 Hz <= min, max >= 1.5 x min, max <= 1000 Hz",
            ));
        }
        if !(self.silence_db.is_finite() && (0.0..=200.0).contains(&self.silence_db)) {
            return Err(Error::invalid(
                "silence level",
                self.silence_db,
                "expected 0-200 dB",
            ));
        }
        if !(self.high_pass_hz.is_finite() && (0.0..=rate / 8.0).contains(&self.high_pass_hz)) {
            return Err(Error::invalid(
                "high-pass corner",
                self.high_pass_hz,
                format!("expected 0-{} Hz (0: none)", rate / 8.0),
            ));
        }
        Ok(())
    }
}

/// One analysis frame: what both the lip-sync path and the synthesizer read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Time of the frame centre, seconds.
    #[serde(rename = "time")]
    pub time_s: f64,
    /// First sample (at the analysis rate) of the hop this frame owns.
    #[serde(skip)]
    pub start_sample: usize,
    /// One past the last sample of the hop this frame owns.
    #[serde(skip)]
    pub end_sample: usize,
    /// Gain α: RMS of the prediction error of the (pre-emphasised) signal, so α·x with a
    /// unit-power excitation x has the frame's power through 1/A(z).
    pub gain: f64,
    /// Normalized prediction error E_P / R(0) in [0, 1]; 1 in a silent frame.
    pub error: f64,
    /// The residual's pitch-prediction error 1 − ρ in [0, 1]: the error the
    /// paper's 0.3 voicing threshold is compared with.
    #[serde(rename = "voicingError")]
    pub voicing_error: f64,
    /// Window-weighted RMS of the input (not pre-emphasised) over the frame.
    pub rms: f64,
    /// Voicing decision.
    pub voiced: bool,
    /// Fundamental frequency in Hz for voiced frames.
    #[serde(rename = "f0")]
    pub f0_hz: Option<f64>,
    /// Reflection coefficients k_1..k_P, every |k_i| < 1.
    pub reflection: Vec<f64>,
    /// Predictor coefficients a_1..a_P: `s[t] ≈ Σ a_k s[t−k]`.
    pub coefficients: Vec<f64>,
}

/// One decided frame as a stream hands it on ([`AnalysisStream::push`], [`stream_file`]): the
/// frame, the samples of the hop it owns (`frame.start_sample..frame.end_sample` at the analysis
/// rate) and the prediction residual of those samples (the analysis's own, frame by frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameHop<'a> {
    /// The frame.
    pub frame: &'a Frame,
    /// The hop's samples of the analysed signal.
    pub signal: &'a [f64],
    /// The hop's samples of the prediction residual (empty from the crate's envelope-only
    /// stream, whose one reader filters the signal itself).
    pub residual: &'a [f64],
}

/// The result of analysing one signal: the frames plus the signals they describe.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The settings used.
    pub config: AnalysisConfig,
    /// The input, mono, at the analysis rate.
    pub signal: Vec<f64>,
    /// The prediction residual of the pre-emphasised signal, frame by frame with the frames'
    /// own coefficients: passing it through 1/A(z) and de-emphasis gives back `signal`.
    pub residual: Vec<f64>,
    /// The frames, in time order.
    pub frames: Vec<Frame>,
    /// The signal's loud level: the 99th percentile of its frames' RMS, from which the silence
    /// gate of the voicing decision was set (`silence_db` below it). Later stages that gate on
    /// level read this figure rather than computing it again.
    pub loud_level: f64,
}

impl Analysis {
    /// Duration of the analysed signal in seconds.
    pub fn duration_s(&self) -> f64 {
        self.signal.len() as f64 / f64::from(self.config.sample_rate_hz)
    }

    /// The pre-emphasis coefficient μ the frames were made with (0 for none).
    pub fn pre_emphasis_coefficient(&self) -> f64 {
        pre_emphasis_coefficient(
            self.config.pre_emphasis_hz,
            f64::from(self.config.sample_rate_hz),
        )
    }
}

/// A reusable analyser: owns the window, the pitch tracker and the scratch buffers.
#[derive(Clone, Debug)]
pub struct Analyzer {
    config: AnalysisConfig,
    grid: FrameGrid,
    window: Vec<f64>,
    window_energy: f64,
    pitch: PitchTracker,
    frame: Vec<f64>,
    r: Vec<f64>,
}

impl Analyzer {
    /// Builds an analyser after validating the configuration.
    pub fn new(config: AnalysisConfig) -> Result<Self> {
        config.validate()?;
        let window = config.window.build(config.window_samples());
        let window_energy = window.iter().map(|w| w * w).sum();
        let pitch = PitchTracker::new(
            f64::from(config.sample_rate_hz),
            config.window_length_ms() / 1000.0,
            config.f0_min_hz,
            config.f0_max_hz,
        );
        Ok(Analyzer {
            frame: vec![0.0; padded_len(window.len(), 0, config.order + 1)],
            r: vec![0.0; config.order + 1],
            grid: FrameGrid::new(&config),
            window,
            window_energy,
            pitch,
            config,
        })
    }

    /// The configuration this analyser was built with.
    pub fn config(&self) -> &AnalysisConfig {
        &self.config
    }

    /// Resamples `audio` to the analysis rate if needed, then analyses it.
    pub fn analyze_audio(&mut self, audio: &Audio) -> Result<Analysis> {
        let audio = resample(audio, self.config.sample_rate_hz)?;
        Ok(self.analyze_signal(audio.samples))
    }

    /// Analyses mono samples that are already at the analysis rate.
    ///
    /// Frame n owns the hop [round(n·hop), round((n+1)·hop)) and is centred at (n + ½)·hop;
    /// there are ⌈len / hop⌉ frames. Windows reaching past either end see zeros.
    pub fn analyze<S: Sample>(&mut self, samples: &[S]) -> Analysis {
        self.analyze_signal(samples.iter().map(|s| s.to_f64()).collect())
    }

    /// [`analyze`](Self::analyze) taking ownership of the signal (no copy).
    ///
    /// This is the two streaming passes ([`LoudnessMeter`], then [`AnalysisStream`]) over the
    /// whole signal at once: streaming a file block by block gives the same frames.
    pub fn analyze_signal(&mut self, signal: Vec<f64>) -> Analysis {
        let mut meter = self.loudness_meter();
        meter.push(&signal);
        let loud = meter.finish();
        let cfg = self.config;
        let mut frames = Vec::with_capacity(self.grid.count(signal.len()));
        let mut collect = |hop: FrameHop<'_>| frames.push(hop.frame.clone());
        let (signal, residual) = self.stream_whole(loud, signal, &mut collect);
        Analysis {
            config: cfg,
            signal,
            residual,
            frames,
            loud_level: loud,
        }
    }

    /// Windows the frame whose window starts at sample `first` into `self.frame` (pre-emphasis
    /// on the fly, e[n] = x[n] − μ x[n−1]); returns the window-weighted energy of the raw
    /// samples, Σ (x[n] w[n])².
    fn window_frame(&mut self, view: &SignalView<'_>, mu: f64, first: isize) -> f64 {
        let len = self.window.len();
        if first >= 1 && first as usize + len <= view.len {
            // Inside the signal: whole-slice loops that vectorise.
            let start = first as usize - view.base;
            let cur = &view.samples[start..start + len];
            let prev = &view.samples[start - 1..start - 1 + len];
            for (((slot, &w), &x), &p) in self.frame.iter_mut().zip(&self.window).zip(cur).zip(prev)
            {
                *slot = (x - mu * p) * w;
            }
            windowed_energy(cur, &self.window)
        } else {
            // At the edges: zeros outside the signal. The pre-emphasised signal is zero outside
            // the file too (as if it had been pre-emphasised as a whole and then zero-extended).
            let mut raw_energy = 0.0;
            for (i, (slot, w)) in self.frame.iter_mut().zip(&self.window).enumerate() {
                let idx = first + i as isize;
                let x = view.sample(idx);
                raw_energy += (x * w) * (x * w);
                let inside = idx >= 0 && (idx as usize) < view.len;
                *slot = if inside {
                    (x - mu * view.sample(idx - 1)) * w
                } else {
                    0.0
                };
            }
            raw_energy
        }
    }

    /// The window-weighted energy Σ (x[n] w[n])² of the frame whose window starts at `first`:
    /// what [`window_frame`](Self::window_frame) returns, by the same arithmetic, without
    /// making the frame (the loudness pass reads only this).
    fn window_energy_at(&self, view: &SignalView<'_>, first: isize) -> f64 {
        let len = self.window.len();
        if first >= 1 && first as usize + len <= view.len {
            let start = first as usize - view.base;
            windowed_energy(&view.samples[start..start + len], &self.window)
        } else {
            let mut raw_energy = 0.0;
            for (i, w) in self.window.iter().enumerate() {
                let x = view.sample(first + i as isize);
                raw_energy += (x * w) * (x * w);
            }
            raw_energy
        }
    }

    /// LPC of the frame centred at `centre` (fractional sample index); its coefficient and
    /// reflection buffers are those of `spare` (a frame no longer needed) when given, so a
    /// stream that hands its frames back allocates none.
    fn lpc_frame_reusing(
        &mut self,
        view: &SignalView<'_>,
        mu: f64,
        centre: f64,
        start_sample: usize,
        end_sample: usize,
        spare: Option<Frame>,
    ) -> Frame {
        let len = self.window.len();
        let raw_energy = self.window_frame(view, mu, self.grid.window_start_at(centre));
        autocorrelation_padded(&self.frame, len, 0, &mut self.r);
        let r0 = self.r[0];
        let order = self.config.order;
        let (mut coefficients, mut reflection) = match spare {
            Some(f) => (f.coefficients, f.reflection),
            None => (Vec::new(), Vec::new()),
        };
        coefficients.clear();
        coefficients.resize(order, 0.0);
        reflection.clear();
        reflection.resize(order, 0.0);
        let (error, gain) = if r0 > 1e-20 * len as f64 {
            // White-noise correction of −90 dB keeps R positive definite on any input.
            self.r[0] *= 1.0 + 1e-9;
            let e = levinson_durbin(&self.r, &mut coefficients, &mut reflection);
            let error = (e / r0).clamp(0.0, 1.0);
            (error, (e.max(0.0) / self.window_energy).sqrt())
        } else {
            (1.0, 0.0)
        };
        Frame {
            time_s: centre / f64::from(self.config.sample_rate_hz),
            start_sample,
            end_sample,
            gain,
            error,
            voicing_error: 1.0,
            rms: (raw_energy / self.window_energy).sqrt(),
            voiced: false,
            f0_hz: None,
            reflection,
            coefficients,
        }
    }
}

/// Samples `base..base + samples.len()` of a signal `len` samples long (or at least that long:
/// a stream passes what it has received). Samples outside `0..len` are zero; samples below
/// `base` must not be asked for.
#[derive(Clone, Copy, Debug)]
struct SignalView<'a> {
    samples: &'a [f64],
    base: usize,
    len: usize,
}

impl SignalView<'_> {
    #[inline]
    fn sample(&self, idx: isize) -> f64 {
        if idx >= 0 && (idx as usize) < self.len {
            self.samples[idx as usize - self.base]
        } else {
            0.0
        }
    }
}

/// Σ (x[n] w[n])², with eight accumulators so it vectorises.
fn windowed_energy(x: &[f64], w: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut cx = x.chunks_exact(8);
    let mut cw = w.chunks_exact(8);
    for (a, b) in (&mut cx).zip(&mut cw) {
        for i in 0..8 {
            let v = a[i] * b[i];
            acc[i] += v * v;
        }
    }
    let tail: f64 = cx
        .remainder()
        .iter()
        .zip(cw.remainder())
        .map(|(a, b)| (a * b) * (a * b))
        .sum();
    acc.iter().sum::<f64>() + tail
}

/// The predictor of A(z)(1 − μz⁻¹), order P + 1: a'_1 = a_1 + μ, a'_k = a_k − μ a_{k−1},
/// a'_{P+1} = −μ a_P. Filtering the raw signal with it gives the residual of the pre-emphasised
/// signal.
fn emphasis_into_predictor(a: &[f64], mu: f64, out: &mut [f64]) {
    let p = a.len();
    out[0] = a.first().copied().unwrap_or(0.0) + mu;
    for k in 1..p {
        out[k] = a[k] - mu * a[k - 1];
    }
    out[p] = if p > 0 { -mu * a[p - 1] } else { -mu };
}

/// The percentile of the frame levels taken as a file's loud level (robust to a stray click).
pub(crate) const LOUD_PERCENTILE: f64 = 0.99;

/// The file's loud level: the 99th percentile of frame RMS (robust to a stray click). The one
/// definition: the analysis's silence gate ([`Analysis::loud_level`]), the vocoder and the
/// lip-sync's level features all read it.
pub(crate) fn loud_level(mut rms: Vec<f64>) -> f64 {
    if rms.is_empty() {
        return 0.0;
    }
    rms.sort_by(f64::total_cmp);
    rms[((rms.len() - 1) as f64 * LOUD_PERCENTILE).round() as usize]
}

/// Convenience: analyse `audio` with `config` in one call.
pub fn analyze(audio: &Audio, config: AnalysisConfig) -> Result<Analysis> {
    Analyzer::new(config)?.analyze_audio(audio)
}

#[cfg(test)]
mod tests;
