//! Formant estimates from the roots of A(z) (as Praat's "To Formant" users expect): each
//! complex root z = r e^{jθ} in the upper half plane is a resonance at f = θ fs / 2π with
//! bandwidth B = −ln(r) fs / π.

use realfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

/// One resonance of the vocal-tract filter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Formant {
    /// Centre frequency in Hz.
    pub frequency: f64,
    /// 3-dB bandwidth in Hz.
    pub bandwidth: f64,
}

/// The roots of z^P − a_1 z^{P−1} − … − a_P (the zeros of A(z)), by Aberth–Ehrlich iteration
/// followed by Newton polishing.
pub fn lpc_roots(coefficients: &[f64]) -> Vec<Complex<f64>> {
    let degree = coefficients.len();
    if degree == 0 {
        return Vec::new();
    }
    // Monic polynomial, highest power first.
    let poly: Vec<f64> = std::iter::once(1.0)
        .chain(coefficients.iter().map(|a| -a))
        .collect();
    let eval = |z: Complex<f64>| -> (Complex<f64>, Complex<f64>) {
        let mut p = Complex::new(poly[0], 0.0);
        let mut dp = Complex::new(0.0, 0.0);
        for &c in &poly[1..] {
            dp = dp * z + p;
            p = p * z + c;
        }
        (p, dp)
    };
    // Start on a circle bounding the roots (Cauchy bound, capped), at irregular angles.
    let bound = 1.0 + coefficients.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let radius = bound.min(1.2);
    let mut z: Vec<Complex<f64>> = (0..degree)
        .map(|i| {
            Complex::from_polar(
                radius,
                std::f64::consts::TAU * (i as f64 + 0.25) / degree as f64 + 0.4,
            )
        })
        .collect();
    for _ in 0..500 {
        let mut max_step = 0.0f64;
        for i in 0..degree {
            let (p, dp) = eval(z[i]);
            if p.norm() == 0.0 {
                continue;
            }
            let ratio = p / dp;
            let mut sum = Complex::new(0.0, 0.0);
            for j in 0..degree {
                if j != i {
                    let d = z[i] - z[j];
                    if d.norm() > 1e-300 {
                        sum += Complex::new(1.0, 0.0) / d;
                    }
                }
            }
            let step = ratio / (Complex::new(1.0, 0.0) - ratio * sum);
            if step.re.is_finite() && step.im.is_finite() {
                z[i] -= step;
                max_step = max_step.max(step.norm());
            }
        }
        if max_step < 1e-14 {
            break;
        }
    }
    for root in &mut z {
        for _ in 0..3 {
            let (p, dp) = eval(*root);
            if dp.norm() > 0.0 {
                let step = p / dp;
                if step.re.is_finite() && step.im.is_finite() {
                    *root -= step;
                }
            }
        }
    }
    z
}

/// Formants of one frame, ascending in frequency: roots with 50 Hz < f < fs/2 − 50 Hz.
pub fn formants(coefficients: &[f64], sample_rate_hz: f64) -> Vec<Formant> {
    let nyquist = sample_rate_hz / 2.0;
    let mut out: Vec<Formant> = lpc_roots(coefficients)
        .into_iter()
        .filter(|z| z.im > 0.0 && z.norm() > 0.0)
        .map(|z| Formant {
            frequency: z.arg() * sample_rate_hz / std::f64::consts::TAU,
            bandwidth: -z.norm().ln() * sample_rate_hz / std::f64::consts::PI,
        })
        .filter(|f| f.frequency > 50.0 && f.frequency < nyquist - 50.0 && f.bandwidth.is_finite())
        .collect();
    out.sort_by(|a, b| a.frequency.total_cmp(&b.frequency));
    out
}

/// Coefficients of the all-pole filter with the given resonances (conjugate pole pairs):
/// the inverse of [`formants`], used to build test signals and by formant shifting.
#[cfg(test)]
pub fn lpc_from_formants(formants: &[Formant], sample_rate_hz: f64) -> Vec<f64> {
    // Multiply out Π (1 − 2 r cos θ z^−1 + r² z^−2), then a_k = −(coefficient of z^−k).
    let mut poly = vec![1.0];
    for f in formants {
        let r = (-std::f64::consts::PI * f.bandwidth / sample_rate_hz).exp();
        let theta = std::f64::consts::TAU * f.frequency / sample_rate_hz;
        let section = [1.0, -2.0 * r * theta.cos(), r * r];
        let mut next = vec![0.0; poly.len() + 2];
        for (i, p) in poly.iter().enumerate() {
            for (j, s) in section.iter().enumerate() {
                next[i + j] += p * s;
            }
        }
        poly = next;
    }
    poly[1..].iter().map(|c| -c).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_the_resonances_a_filter_was_built_from() {
        let fs = 20_000.0;
        let want = [
            Formant {
                frequency: 730.0,
                bandwidth: 60.0,
            },
            Formant {
                frequency: 1090.0,
                bandwidth: 100.0,
            },
            Formant {
                frequency: 2440.0,
                bandwidth: 120.0,
            },
            Formant {
                frequency: 3400.0,
                bandwidth: 175.0,
            },
            Formant {
                frequency: 4500.0,
                bandwidth: 250.0,
            },
            Formant {
                frequency: 7000.0,
                bandwidth: 400.0,
            },
        ];
        let a = lpc_from_formants(&want, fs);
        assert_eq!(a.len(), 12);
        let got = formants(&a, fs);
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g.frequency - w.frequency).abs() < 1e-6, "{g:?} vs {w:?}");
            assert!((g.bandwidth - w.bandwidth).abs() < 1e-6, "{g:?} vs {w:?}");
        }
    }

    #[test]
    fn roots_satisfy_the_polynomial_for_random_stable_filters() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(17);
        for order in [1usize, 2, 5, 24, 40] {
            let k: Vec<f64> = (0..order)
                .map(|_| 1.9 * (rng.random::<f64>() - 0.5))
                .collect();
            let mut a = vec![0.0; order];
            crate::analysis::levinson::reflection_to_lpc(&k, &mut a);
            let roots = lpc_roots(&a);
            assert_eq!(roots.len(), order);
            for z in roots {
                // A stable filter has every zero of A(z) inside the unit circle.
                assert!(z.norm() < 1.0 + 1e-9, "order {order}: |z| = {}", z.norm());
                let mut p = Complex::new(1.0, 0.0);
                for &c in &a {
                    p = p * z - c;
                }
                assert!(p.norm() < 1e-8, "order {order}: residual {}", p.norm());
            }
        }
        assert!(formants(&[], 16_000.0).is_empty());
    }
}
