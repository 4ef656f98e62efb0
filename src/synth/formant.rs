//! Formant shifting by warping the LPC envelope and refitting it, independently of pitch.
//!
//! The frame's all-pole power spectrum P(ω) = 1/|A(e^{jω})|² is sampled on 512 points
//! ([`LpcSpectrum`], Lewis eq. 4), its frequency axis is scaled by F, P′(ω) = P(ω / F) (held at
//! its Nyquist value where ω / F passes Nyquist), the inverse FFT of P′ gives its autocorrelation
//! and the Durbin recursion refits an all-pole filter of the same order. Every formant moves to F
//! times its frequency with F times its bandwidth, the spectral tilt scales with it, and the
//! filter is stable by construction (|k| < 1 from any positive spectrum). This is what resampling
//! does to an envelope (Praat's "Change gender"), without touching the excitation, so the pitch
//! stays.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner};

use crate::analysis::levinson::levinson_durbin;
use crate::analysis::spectrum::LpcSpectrum;

/// Frequency points of the warped envelope (19.5 Hz apart at 20 kHz: finer than any formant
/// bandwidth the analysis produces).
const POINTS: usize = 512;

/// A reusable formant shifter: owns the spectrum evaluator, the inverse FFT and scratch.
pub struct FormantShifter {
    spectrum: LpcSpectrum,
    inverse: Arc<dyn ComplexToReal<f64>>,
    power: Vec<f64>,
    bins: Vec<Complex<f64>>,
    lags: Vec<f64>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for FormantShifter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FormantShifter").finish_non_exhaustive()
    }
}

impl Default for FormantShifter {
    fn default() -> Self {
        Self::new()
    }
}

impl FormantShifter {
    /// A shifter with its FFT plans made.
    pub fn new() -> Self {
        let inverse = RealFftPlanner::<f64>::new().plan_fft_inverse(2 * POINTS);
        FormantShifter {
            spectrum: LpcSpectrum::new(POINTS),
            power: vec![0.0; POINTS],
            bins: inverse.make_input_vec(),
            lags: inverse.make_output_vec(),
            scratch: inverse.make_scratch_vec(),
            inverse,
        }
    }

    /// Reflection coefficients (written to `k`, same order as `coefficients`) of the frame with
    /// predictor `coefficients` after scaling its formant frequencies by `factor`.
    pub fn shift(&mut self, coefficients: &[f64], factor: f64, k: &mut [f64]) {
        let order = coefficients.len();
        assert_eq!(k.len(), order);
        self.spectrum.magnitude(coefficients, 1.0, &mut self.power);
        for p in self.power.iter_mut() {
            *p *= *p;
        }
        // P′ at bins 0..=N (the last is Nyquist): linear interpolation of P at m / factor.
        let last = (POINTS - 1) as f64;
        for (m, bin) in self.bins.iter_mut().enumerate() {
            let u = (m as f64 / factor).min(last);
            let i = (u as usize).min(POINTS - 2);
            let w = u - i as f64;
            let p = self.power[i] + w * (self.power[i + 1] - self.power[i]);
            *bin = Complex::new(p, 0.0);
        }
        self.inverse
            .process_with_scratch(&mut self.bins, &mut self.lags, &mut self.scratch)
            .expect("buffer sizes come from the plan");
        // r(0..=P); the −90 dB white-noise correction the analysis uses keeps R positive definite.
        let mut r: Vec<f64> = self.lags[..=order].to_vec();
        r[0] *= 1.0 + 1e-9;
        let mut a = vec![0.0; order];
        levinson_durbin(&r, &mut a, k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::formants::{Formant, formants, lpc_from_formants};
    use crate::analysis::levinson::{lpc_to_reflection, reflection_to_lpc};

    #[test]
    fn formants_move_by_the_factor_and_the_filter_stays_stable() {
        let fs = 20_000.0;
        let f = |frequency, bandwidth| Formant {
            frequency,
            bandwidth,
        };
        let resonances = [
            f(730.0, 60.0),
            f(1090.0, 100.0),
            f(2440.0, 120.0),
            f(3400.0, 175.0),
        ];
        // Order 24 as the analysis makes: broad resonances above the four formants.
        let mut all = resonances.to_vec();
        all.extend(
            [
                4500.0, 5500.0, 6500.0, 7500.0, 8500.0, 9500.0, 2000.0, 300.0,
            ]
            .map(|hz| f(hz, 1500.0)),
        );
        let a = lpc_from_formants(&all, fs);
        let mut shifter = FormantShifter::new();
        let mut k = vec![0.0; a.len()];
        for factor in [0.6, 0.85, 1.2, 1.6] {
            shifter.shift(&a, factor, &mut k);
            assert!(k.iter().all(|k| k.abs() < 1.0), "{factor}: {k:?}");
            let mut b = vec![0.0; k.len()];
            reflection_to_lpc(&k, &mut b);
            let moved: Vec<Formant> = formants(&b, fs)
                .into_iter()
                .filter(|x| x.bandwidth < 500.0)
                .collect();
            assert_eq!(moved.len(), resonances.len(), "{factor}: {moved:?}");
            for (got, want) in moved.iter().zip(&resonances) {
                let target = want.frequency * factor;
                assert!(
                    (got.frequency / target - 1.0).abs() < 0.01,
                    "{factor}: {got:?} for {target}"
                );
                // Bandwidths scale too, give or take the pull of the broad neighbours.
                let bw = want.bandwidth * factor;
                assert!(
                    (got.bandwidth / bw - 1.0).abs() < 0.6,
                    "{factor}: {got:?} for {bw} Hz wide"
                );
            }
        }
        // Factor 1 gives the frame's own filter back (to the accuracy of a 512-point envelope).
        shifter.shift(&a, 1.0, &mut k);
        let mut own = vec![0.0; a.len()];
        assert!(lpc_to_reflection(&a, &mut own));
        for (x, y) in k.iter().zip(&own) {
            assert!((x - y).abs() < 5e-3, "{k:?} vs {own:?}");
        }
    }
}
