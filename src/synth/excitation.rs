//! Synthetic excitation: a phase-continuous pulse train and seeded white noise, each with unit
//! mean power, so that "excitation × frame level" through the unit-power-gain lattice has the
//! frame's power (Lewis: "a unit-power excitation times the gain").

use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The shape of one glottal pulse.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PulseShape {
    /// A band-limited unit impulse per period: flat harmonics, as the LPC residual of voiced
    /// speech (the LPC envelope already holds the glottal spectral tilt).
    #[default]
    Impulse,
    /// The derivative of a Rosenberg glottal flow pulse (Rosenberg, JASA 49, 1971; trigonometric
    /// model C: opening over 40 % of the period, closing over 16 %), its closure step band-limited.
    /// Its own spectral tilt comes on top of the envelope's: a darker, softer voice.
    Glottal,
}

impl PulseShape {
    /// Every shape.
    pub const ALL: [PulseShape; 2] = [PulseShape::Impulse, PulseShape::Glottal];

    /// The name used on the command line and in preset files.
    pub fn name(self) -> &'static str {
        match self {
            PulseShape::Impulse => "impulse",
            PulseShape::Glottal => "glottal",
        }
    }
}

impl std::str::FromStr for PulseShape {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        PulseShape::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| Error::invalid("pulse shape", s, "expected impulse or glottal"))
    }
}

/// Opening phase of the Rosenberg pulse, as a fraction of the period.
const ROSENBERG_OPEN: f64 = 0.40;
/// Closing phase of the Rosenberg pulse, as a fraction of the period.
const ROSENBERG_CLOSE: f64 = 0.16;
/// Half-length of the windowed-sinc kernel that places an impulse between samples.
const SINC_HALF_TAPS: usize = 8;

/// The pulse times of a phase-continuous train: a new pulse starts whenever the phase, advanced
/// by `f0_hz[n] / sample_rate_hz` each sample, passes a whole number; samples with F0 ≤ 0 hold
/// the phase. Returns (start in fractional samples, period in samples) per pulse.
#[cfg(test)]
pub fn pulse_times(f0_hz: &[f64], sample_rate_hz: f64) -> Vec<(f64, f64)> {
    let mut pulses = Vec::new();
    // Start half a period in, so the first pulse does not sit on sample 0.
    let mut phase = 0.5;
    for (n, &f0) in f0_hz.iter().enumerate() {
        if f0 <= 0.0 {
            continue;
        }
        let step = f0 / sample_rate_hz;
        phase += step;
        if phase >= 1.0 {
            phase -= phase.floor();
            pulses.push((n as f64 - phase / step, sample_rate_hz / f0));
        }
    }
    pulses
}

/// Renders the pulse train of [`pulse_times`] into `out` (adding to it). Each pulse has energy
/// equal to its period in samples, so the train has unit mean power at any F0. Returns the
/// pulse start times.
#[cfg(test)]
pub fn pulse_train(
    f0_hz: &[f64],
    sample_rate_hz: f64,
    shape: PulseShape,
    out: &mut [f64],
) -> Vec<f64> {
    assert_eq!(f0_hz.len(), out.len());
    pulse_times(f0_hz, sample_rate_hz)
        .into_iter()
        .map(|(start, period)| {
            add_pulse(shape, start, period, 1.0, out);
            start
        })
        .collect()
}

/// Adds `amplitude` × one pulse starting at fractional sample `start` (an impulse is centred
/// there), period `period` samples, energy `amplitude² · period`.
pub fn add_pulse(shape: PulseShape, start: f64, period: f64, amplitude: f64, out: &mut [f64]) {
    add_pulse_at(shape, start, period, amplitude, out, 0);
}

/// [`add_pulse`] into a window of the signal: `out[i]` is sample `base + i`. The arithmetic is
/// on the absolute times, so any window gives the same sample values.
pub(crate) fn add_pulse_at(
    shape: PulseShape,
    start: f64,
    period: f64,
    amplitude: f64,
    out: &mut [f64],
    base: usize,
) {
    match shape {
        PulseShape::Impulse => add_sinc(out, base, start, amplitude * period.sqrt()),
        PulseShape::Glottal => add_rosenberg(out, base, start, period, amplitude),
    }
}

/// Adds `value` at absolute sample `n` of the window `out` starting at `base` (dropped outside).
#[inline]
fn add_at(out: &mut [f64], base: usize, n: isize, value: f64) {
    if n >= base as isize && ((n - base as isize) as usize) < out.len() {
        out[(n - base as isize) as usize] += value;
    }
}

/// The first and last sample a pulse from [`add_pulse`] touches (may lie outside the signal).
pub fn pulse_support(shape: PulseShape, start: f64, period: f64) -> (isize, isize) {
    match shape {
        PulseShape::Impulse => (
            (start - SINC_HALF_TAPS as f64).ceil() as isize,
            (start + SINC_HALF_TAPS as f64).floor() as isize,
        ),
        PulseShape::Glottal => (
            start.ceil() as isize,
            (start + (ROSENBERG_OPEN + ROSENBERG_CLOSE) * period).floor() as isize + 1,
        ),
    }
}

/// Adds `amplitude` × a Hann-windowed sinc centred at fractional sample `at`.
fn add_sinc(out: &mut [f64], base: usize, at: f64, amplitude: f64) {
    let half = SINC_HALF_TAPS as f64;
    let first = (at - half).ceil();
    let mut kernel = [0.0; 2 * SINC_HALF_TAPS + 1];
    for (j, k) in kernel.iter_mut().enumerate() {
        let x = first + j as f64 - at;
        if x > half {
            break;
        }
        let sinc = if x.abs() < 1e-12 {
            1.0
        } else {
            let px = std::f64::consts::PI * x;
            px.sin() / px
        };
        *k = sinc * (0.5 + 0.5 * (std::f64::consts::PI * x / (half + 1.0)).cos());
    }
    // Unit energy at every fractional position (the window takes a little off the sinc's).
    let energy: f64 = kernel.iter().map(|k| k * k).sum();
    let scale = amplitude / energy.sqrt();
    for (j, k) in kernel.iter().enumerate() {
        add_at(out, base, first as isize + j as isize, scale * k);
    }
}

/// Adds a Rosenberg (model C) glottal flow derivative pulse of period `period` samples starting
/// at `start`, scaled to energy `amplitude² · period`; the step at closure is smoothed with a two-sample
/// polynomial band-limited step (polyBLEP, Välimäki & Huovilainen 2007).
fn add_rosenberg(out: &mut [f64], base: usize, start: f64, period: f64, amplitude: f64) {
    use std::f64::consts::PI;
    let open = ROSENBERG_OPEN * period;
    let close = ROSENBERG_CLOSE * period;
    let end = start + open + close;
    let first = start.ceil();
    // Samples first ..= floor(end) + 1 (the last one for the band-limited step).
    let count = (end.floor() - first) as usize + 2;
    let mut pulse = vec![0.0; count];
    for (j, p) in pulse.iter_mut().enumerate() {
        let t = first + j as f64 - start;
        if t <= open {
            *p = PI / (2.0 * open) * (PI * t / open).sin();
        } else if t <= open + close {
            *p = -PI / (2.0 * close) * (PI * (t - open) / (2.0 * close)).sin();
        }
    }
    // The derivative jumps from −π/(2 Tn) back to 0 at closure: a step of +π/(2 Tn), smoothed
    // over the two samples around it.
    let height = PI / (2.0 * close);
    let below = end.floor() - first;
    for j in [below as usize, below as usize + 1] {
        let t = first + j as f64 - end; // in [−1, 1)
        let residual = if t < 0.0 {
            0.5 * (t + 1.0) * (t + 1.0)
        } else {
            -0.5 * (1.0 - t) * (1.0 - t)
        };
        pulse[j] += height * residual;
    }
    // Energy amplitude² · period, measured on the samples themselves.
    let energy: f64 = pulse.iter().map(|p| p * p).sum();
    let scale = amplitude * (period / energy.max(1e-300)).sqrt();
    for (j, p) in pulse.iter().enumerate() {
        add_at(out, base, first as isize + j as isize, scale * p);
    }
}

/// Unit-variance white noise, uniform in ±√3, from ChaCha8 seeded with `seed`: the same seed
/// gives the same samples on every machine.
#[cfg(test)]
pub fn white_noise(seed: u64, out: &mut [f64]) {
    let mut noise = NoiseSource::new(seed);
    for o in out.iter_mut() {
        *o = noise.next_sample();
    }
}

/// The samples of [`white_noise`] one at a time.
pub(crate) struct NoiseSource {
    rng: rand::rngs::ChaCha8Rng,
}

impl std::fmt::Debug for NoiseSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NoiseSource").finish_non_exhaustive()
    }
}

impl NoiseSource {
    pub(crate) fn new(seed: u64) -> Self {
        NoiseSource {
            rng: rand::rngs::ChaCha8Rng::seed_from_u64(seed),
        }
    }

    #[inline]
    pub(crate) fn next_sample(&mut self) -> f64 {
        (self.rng.random::<f64>() - 0.5) * (2.0 * 3f64.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn power(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64
    }

    #[test]
    fn pulse_trains_have_unit_power_and_the_asked_period_at_any_f0() {
        let rate = 20_000.0;
        for shape in PulseShape::ALL {
            for f0 in [77.0, 100.0, 133.3, 210.0, 397.0] {
                let n = 40_000;
                let mut out = vec![0.0; n];
                let starts = pulse_train(&vec![f0; n], rate, shape, &mut out);
                // Away from the edges the power is 1 within a few percent.
                let p = power(&out[2000..n - 2000]);
                assert!((p - 1.0).abs() < 0.03, "{shape:?} {f0} Hz: power {p}");
                // Pulses are exactly one period apart.
                let period = rate / f0;
                for w in starts.windows(2) {
                    assert!((w[1] - w[0] - period).abs() < 1e-6, "{shape:?} {f0} Hz");
                }
                assert!((starts.len() as f64 - n as f64 / period).abs() <= 1.0);
            }
        }
    }

    #[test]
    fn the_phase_carries_across_f0_changes_and_unvoiced_holds() {
        // F0 jumps from 100 to 200 Hz: no pulse interval is shorter than the new period or
        // longer than the old one (a phase reset would make one).
        let rate = 20_000.0;
        let mut f0 = vec![100.0; 10_000];
        f0.extend(vec![200.0; 10_000]);
        let mut out = vec![0.0; f0.len()];
        let starts = pulse_train(&f0, rate, PulseShape::Impulse, &mut out);
        for w in starts.windows(2) {
            let gap = w[1] - w[0];
            assert!((100.0 - 1e-6..=200.0 + 1e-6).contains(&gap), "gap {gap}");
        }
        // F0 of zero emits nothing.
        let mut silent = vec![0.0; 1000];
        assert!(pulse_train(&[0.0; 1000], rate, PulseShape::Glottal, &mut silent).is_empty());
        assert!(silent.iter().all(|&s| s == 0.0));
    }

    #[test]
    fn the_glottal_pulse_has_no_dc_and_its_main_excitation_at_closure() {
        let period = 200.0;
        let mut out = vec![0.0; 400];
        add_rosenberg(&mut out, 0, 100.0, period, 1.0);
        let sum: f64 = out.iter().sum();
        assert!(
            sum.abs() < 0.05 * out.iter().map(|x| x.abs()).sum::<f64>(),
            "DC {sum}"
        );
        let (argmin, _) = out
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let closure = 100.0 + (ROSENBERG_OPEN + ROSENBERG_CLOSE) * period;
        assert!(
            (argmin as f64 - closure).abs() <= 2.0,
            "{argmin} vs {closure}"
        );
    }

    #[test]
    fn noise_is_seeded_unit_variance_and_white() {
        let mut a = vec![0.0; 50_000];
        let mut b = vec![0.0; 50_000];
        let mut c = vec![0.0; 50_000];
        white_noise(7, &mut a);
        white_noise(7, &mut b);
        white_noise(8, &mut c);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!((power(&a) - 1.0).abs() < 0.02);
        let lag1: f64 = a.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / a.len() as f64;
        assert!(lag1.abs() < 0.02, "lag-1 correlation {lag1}");
    }
}
