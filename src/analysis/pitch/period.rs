//! The period search: each frame's window-corrected normalized autocorrelation of the
//! low-passed residual (Boersma 1993), its voicing error 1 − ρ and its peaks.

use super::{DECIMATED_RATE_HZ, FramePitch, MAX_CANDIDATES, PitchCandidate};
use crate::analysis::kernels::dot;

/// Reusable pitch analyser: owns the window, its autocorrelation and the scratch buffers.
#[derive(Clone, Debug)]
pub struct PitchTracker {
    pub(super) sample_rate_hz: f64,
    pub(super) decimation: usize,
    f0_min_hz: f64,
    f0_max_hz: f64,
    window: Vec<f64>,
    /// r_w(τ)/r_w(0) for τ = 0..=lag_max.
    window_correlation: Vec<f64>,
    lag_min: usize,
    lag_max: usize,
    frame: Vec<f64>,
    r: Vec<f64>,
}

impl PitchTracker {
    /// A tracker for residuals at `sample_rate_hz`, searching F0 in `f0_min_hz..=f0_max_hz`
    /// with a Hann window of `window_s` seconds (at least 2.5 periods of the lowest F0).
    ///
    /// lpvox passes the analysis window (two hops, 33 ms at 60 frames/s): measured against
    /// Praat on the shared speech, 26.7 ms windows agree on 87%, 33 ms on 92%, 45–50 ms on 91%,
    /// and with 33 ms the best threshold sits at 0.30–0.35 (`tests/voicing_vs_praat.rs`).
    pub fn new(sample_rate_hz: f64, window_s: f64, f0_min_hz: f64, f0_max_hz: f64) -> Self {
        let decimation = ((sample_rate_hz / DECIMATED_RATE_HZ).floor() as usize).max(1);
        let rate = sample_rate_hz / decimation as f64;
        let window_s = window_s.max(2.5 / f0_min_hz);
        let len = ((window_s * rate).round() as usize).max(8);
        let window = crate::analysis::WindowKind::Hann.build(len);
        let lag_min = ((rate / f0_max_hz).floor() as usize).max(2);
        let lag_max = ((rate / f0_min_hz).ceil() as usize)
            .min(len - 2)
            .max(lag_min + 2);
        let mut window_correlation = vec![0.0; lag_max + 2];
        crate::analysis::autocorrelation::autocorrelation(&window, &mut window_correlation);
        let r0 = window_correlation[0];
        for v in &mut window_correlation {
            *v /= r0;
        }
        PitchTracker {
            sample_rate_hz,
            decimation,
            f0_min_hz,
            f0_max_hz,
            window,
            window_correlation,
            lag_min,
            lag_max,
            frame: vec![
                0.0;
                crate::analysis::autocorrelation::padded_len(
                    len,
                    lag_min - 1,
                    lag_max - lag_min + 3
                )
            ],
            r: vec![0.0; lag_max + 2],
        }
    }

    /// The decimated samples frame `centre` reads: `[first, first + len)` (first may be
    /// negative; samples outside the prepared signal count as zero).
    pub fn frame_span(&self, centre: f64) -> (isize, usize) {
        let len = self.window.len();
        let centre_d = centre / self.decimation as f64;
        ((centre_d - len as f64 / 2.0).round() as isize, len)
    }

    /// The voicing error and F0 candidates of the frame centred at `centre` (a sample index at
    /// the full rate, may be fractional) of a [`prepare`](Self::prepare)d residual.
    #[cfg(test)]
    pub fn frame(&mut self, prepared: &[f64], centre: f64) -> FramePitch {
        self.frame_at(prepared, 0, centre)
    }

    /// [`frame`](Self::frame) on a window of the prepared residual: `prepared[i]` is decimated
    /// sample `base + i`, samples past its end count as zero, and the frame's span
    /// ([`frame_span`](Self::frame_span)) must not reach below `base` (unless below zero).
    #[cfg(test)]
    pub fn frame_at(&mut self, prepared: &[f64], base: usize, centre: f64) -> FramePitch {
        let mut out = FramePitch::default();
        self.frame_into(prepared, base, centre, &mut out);
        out
    }

    /// The voicing error and F0 candidates of a frame (as `frame_at`) into `out`, reusing its
    /// candidate list (no allocation once
    /// it has held [`MAX_CANDIDATES`] peaks plus one).
    pub fn frame_into(&mut self, prepared: &[f64], base: usize, centre: f64, out: &mut FramePitch) {
        let (start, len) = self.frame_span(centre);
        let end = base + prepared.len();
        let mut mean = 0.0;
        for (i, slot) in self.frame[..len].iter_mut().enumerate() {
            let idx = start + i as isize;
            *slot = if idx >= 0 && (idx as usize) < end {
                debug_assert!(idx as usize >= base, "frame reaches below the kept samples");
                prepared[idx as usize - base]
            } else {
                0.0
            };
            mean += *slot;
        }
        mean /= len as f64;
        for (slot, w) in self.frame.iter_mut().zip(&self.window) {
            *slot = (*slot - mean) * w;
        }
        let r0 = dot(&self.frame[..len], &self.frame[..len]);
        out.voicing_error = 1.0;
        out.candidates.clear();
        if r0.is_nan() || r0 <= 1e-20 {
            return;
        }
        let first = self.lag_min - 1;
        let top = self.lag_max + 1;
        crate::analysis::autocorrelation::autocorrelation_padded(
            &self.frame,
            len,
            first,
            &mut self.r[first..=top],
        );
        for v in &mut self.r[first..=top] {
            *v /= r0;
        }
        let rho = |lag: usize, r: &[f64]| r[lag] / self.window_correlation[lag].max(1e-3);
        let rate = self.sample_rate_hz / self.decimation as f64;
        let mut best = 0.0f64;
        let candidates = &mut out.candidates;
        for lag in self.lag_min..=self.lag_max {
            let (prev, here, next) = (
                rho(lag - 1, &self.r),
                rho(lag, &self.r),
                rho(lag + 1, &self.r),
            );
            best = best.max(here);
            if here > 0.0 && here >= prev && here > next {
                // Parabolic interpolation of the peak position and height.
                let denom = prev - 2.0 * here + next;
                let shift = if denom < 0.0 {
                    (0.5 * (prev - next) / denom).clamp(-0.5, 0.5)
                } else {
                    0.0
                };
                let height = here - 0.25 * (prev - next) * shift;
                let f0 = rate / (lag as f64 + shift);
                if f0 >= self.f0_min_hz * 0.98 && f0 <= self.f0_max_hz * 1.02 {
                    candidates.push(PitchCandidate {
                        f0_hz: f0,
                        strength: height.min(1.0),
                    });
                }
            }
        }
        candidates.sort_by(|a, b| b.strength.total_cmp(&a.strength));
        candidates.truncate(MAX_CANDIDATES);
        out.voicing_error = (1.0 - best).clamp(0.0, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::pitch::track_f0;
    use rand::{RngExt, SeedableRng};

    fn pulse_train(f0: f64, rate: f64, n: usize) -> Vec<f64> {
        let period = rate / f0;
        let mut x = vec![0.0; n];
        let mut t = 0.0f64;
        while (t as usize) < n {
            // Spread each pulse over two samples by its fractional position, so the period is exact.
            let i = t.floor() as usize;
            let frac = t - t.floor();
            x[i] += 1.0 - frac;
            if i + 1 < n {
                x[i + 1] += frac;
            }
            t += period;
        }
        x
    }

    #[test]
    fn a_periodic_residual_has_low_error_and_the_right_f0() {
        let rate = 20_000.0;
        for f0 in [80.0, 120.0, 220.0, 390.0] {
            let x = pulse_train(f0, rate, 20_000);
            let mut tracker = PitchTracker::new(rate, 1.0 / 30.0, 1000.0 / 13.0, 400.0);
            let prepared = tracker.prepare(&x);
            let p = tracker.frame(&prepared, 10_000.0);
            // Below the default 0.3 threshold even at 80 Hz, where the 33 ms window holds only
            // 2.7 periods and the window correction is least exact.
            let bound = if f0 < 100.0 { 0.3 } else { 0.1 };
            assert!(
                p.voicing_error < bound,
                "f0 {f0}: error {}",
                p.voicing_error
            );
            let track = track_f0(
                &[p.clone(), p.clone(), p],
                &[true; 3],
                1.0 / 60.0,
                1000.0 / 13.0,
            );
            let got = track[1].unwrap();
            assert!((got / f0 - 1.0).abs() < 0.01, "f0 {f0}: got {got}");
        }
    }

    #[test]
    fn white_noise_has_high_error_and_silence_has_error_one() {
        let rate = 16_000.0;
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
        let x: Vec<f64> = (0..16_000).map(|_| rng.random::<f64>() - 0.5).collect();
        let mut tracker = PitchTracker::new(rate, 0.04, 77.0, 400.0);
        let prepared = tracker.prepare(&x);
        let mut errors: Vec<f64> = (1..15)
            .map(|i| tracker.frame(&prepared, i as f64 * 1000.0).voicing_error)
            .collect();
        errors.sort_by(f64::total_cmp);
        assert!(
            errors[errors.len() / 2] > 0.4,
            "median noise error {:?}",
            errors
        );
        let silent = tracker.frame(&vec![0.0; 4000], 2000.0);
        assert_eq!(silent.voicing_error, 1.0);
        assert!(silent.candidates.is_empty());
    }
}
