//! The LPC spectrum |H(e^jω)| = α / |A(e^jω)| (Lewis, eq. 4): an FFT of 1, −a_1, …, −a_P
//! zero-extended to 2N points gives A at N frequencies ω_m = π m / N, m = 0..N−1.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

/// Reusable LPC-spectrum evaluator: owns the FFT plan and scratch for one point count.
pub struct LpcSpectrum {
    points: usize,
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for LpcSpectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LpcSpectrum")
            .field("points", &self.points)
            .finish()
    }
}

impl LpcSpectrum {
    /// An evaluator for `points` frequencies from 0 up to (not including) Nyquist.
    ///
    /// # Panics
    /// If `points` is 0.
    pub fn new(points: usize) -> Self {
        assert!(points > 0, "LpcSpectrum needs at least one point");
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(2 * points);
        LpcSpectrum {
            points,
            input: fft.make_input_vec(),
            output: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            fft,
        }
    }

    /// Number of frequency points N.
    pub fn points(&self) -> usize {
        self.points
    }

    /// Writes |H(e^{jπm/N})| = gain / |A(e^{jπm/N})| for m = 0..N−1 into `out` (length N).
    ///
    /// Orders of 2N or more are folded modulo 2N before the FFT, which samples A exactly at the
    /// same frequencies.
    pub fn magnitude(&mut self, coefficients: &[f64], gain: f64, out: &mut [f64]) {
        assert_eq!(out.len(), self.points, "output must hold N points");
        let n2 = 2 * self.points;
        self.input.fill(0.0);
        self.input[0] = 1.0;
        for (k, &a) in coefficients.iter().enumerate() {
            self.input[(k + 1) % n2] -= a;
        }
        self.fft
            .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
            .expect("buffer sizes come from the plan");
        for (o, c) in out.iter_mut().zip(&self.output) {
            *o = gain / c.norm().max(1e-12);
        }
    }

    /// Natural-log magnitude with the gain left out (ln 1/|A|): the gain-normalised spectral
    /// shape the lip-sync templates compare.
    pub fn log_shape(&mut self, coefficients: &[f64], out: &mut [f64]) {
        self.magnitude(coefficients, 1.0, out);
        for v in out.iter_mut() {
            *v = v.ln();
        }
    }
}

/// The same spectrum by direct evaluation of A(e^{jω}) — the slow reference for tests.
#[cfg(test)]
pub fn lpc_spectrum_naive(coefficients: &[f64], gain: f64, points: usize) -> Vec<f64> {
    (0..points)
        .map(|m| {
            let w = std::f64::consts::PI * m as f64 / points as f64;
            let mut re = 1.0;
            let mut im = 0.0;
            for (k, &a) in coefficients.iter().enumerate() {
                let phase = w * (k + 1) as f64;
                re -= a * phase.cos();
                im += a * phase.sin();
            }
            gain / (re * re + im * im).sqrt().max(1e-12)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn fft_path_matches_direct_evaluation_on_seeded_random_filters() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(99);
        for points in [1usize, 8, 32, 64] {
            let mut spec = LpcSpectrum::new(points);
            for order in [0usize, 1, 10, 24, 63, 64, 130] {
                let k: Vec<f64> = (0..order)
                    .map(|_| 1.6 * (rng.random::<f64>() - 0.5))
                    .collect();
                let mut a = vec![0.0; order];
                crate::analysis::levinson::reflection_to_lpc(&k, &mut a);
                let gain = rng.random::<f64>() + 0.1;
                let mut fast = vec![0.0; points];
                spec.magnitude(&a, gain, &mut fast);
                let slow = lpc_spectrum_naive(&a, gain, points);
                // Compare |A| = gain / |H|: rounding in A is relative to Σ|a_k|, not to |A|.
                let scale = 1.0 + a.iter().map(|x| x.abs()).sum::<f64>();
                for (f, s) in fast.iter().zip(&slow) {
                    let (fa, sa) = (gain / f, gain / s);
                    assert!(
                        (fa - sa).abs() <= 1e-12 * scale,
                        "N {points} P {order}: |A| {fa} vs {sa}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_single_resonance_peaks_at_its_frequency() {
        // Pole pair at 0.25 π (bin 8 of 32) with radius 0.95: a_1 = 2 r cos θ, a_2 = −r².
        let (r, theta) = (0.95f64, std::f64::consts::PI * 0.25);
        let a = [2.0 * r * theta.cos(), -r * r];
        let mut spec = LpcSpectrum::new(32);
        let mut out = vec![0.0; 32];
        spec.magnitude(&a, 1.0, &mut out);
        let peak = out
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(y.1))
            .unwrap()
            .0;
        assert_eq!(peak, 8);
    }
}
