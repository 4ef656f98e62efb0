//! The voicing low-pass: the residual through a 4th-order Butterworth low-pass at
//! [`VOICING_LOWPASS_HZ`], decimated to about 4 kHz, whole or a block at a time.

use std::f64::consts::PI;

use super::{PitchTracker, VOICING_LOWPASS_HZ};
use crate::analysis::filter::Biquad;

/// Two biquads in cascade, as one 4-state system advanced `step` samples at a time and read
/// only at every `step`-th sample (block state-space, "look-ahead" IIR):
/// X[n+K] = A^K X[n] + Σ_j A^(K−1−j) B s[n+j], y[n] = C X[n] + D s[n].
///
/// The same filter as running the sections sample by sample, but the recursion that limits
/// speed is one 4×4 product per kept output instead of K biquad steps per output.
#[derive(Clone, Debug)]
struct BlockIir {
    step: usize,
    /// A^K.
    a_k: [[f64; 4]; 4],
    /// A^(K−1−j) B for j = 0..K.
    inputs: Vec<[f64; 4]>,
    c: [f64; 4],
    d: f64,
}

impl BlockIir {
    fn new(first: &Biquad, second: &Biquad, step: usize) -> Self {
        // One transposed direct-form II section: state (z1, z2), y = b0 s + z1,
        // z1' = −a1 z1 + z2 + (b1 − a1 b0) s, z2' = −a2 z1 + (b2 − a2 b0) s.
        let section = |q: &Biquad| {
            let (b0, b1, b2, a1, a2) = (q.b[0], q.b[1], q.b[2], q.a[0], q.a[1]);
            ([[-a1, 1.0], [-a2, 0.0]], [b1 - a1 * b0, b2 - a2 * b0], b0)
        };
        let (a1, b1, d1) = section(first);
        let (a2, b2, d2) = section(second);
        // Cascade: x1' = A1 x1 + B1 s; y1 = x1[0] + D1 s; x2' = A2 x2 + B2 y1; y = x2[0] + D2 y1.
        let mut a = [[0.0; 4]; 4];
        for r in 0..2 {
            for c in 0..2 {
                a[r][c] = a1[r][c];
                a[r + 2][c + 2] = a2[r][c];
            }
            a[r + 2][0] = b2[r]; // B2 · C1, with C1 = (1, 0)
        }
        let b = [b1[0], b1[1], b2[0] * d1, b2[1] * d1];
        let c = [d2, 0.0, 1.0, 0.0]; // D2 · C1 and C2
        let mul = |m: &[[f64; 4]; 4], v: &[f64; 4]| -> [f64; 4] {
            std::array::from_fn(|r| (0..4).map(|k| m[r][k] * v[k]).sum())
        };
        // inputs[K−1] = B, inputs[j] = A · inputs[j+1]; then A^K column by column.
        let mut inputs = vec![[0.0; 4]; step];
        inputs[step - 1] = b;
        for j in (0..step - 1).rev() {
            inputs[j] = mul(&a, &inputs[j + 1]);
        }
        let mut a_k = [[0.0; 4]; 4];
        for col in 0..4 {
            let mut v = [0.0; 4];
            v[col] = 1.0;
            for _ in 0..step {
                v = mul(&a, &v);
            }
            for r in 0..4 {
                a_k[r][col] = v[r];
            }
        }
        BlockIir {
            step,
            a_k,
            inputs,
            c,
            d: d2 * d1,
        }
    }

    /// y[0], y[K], y[2K], … of `x` filtered from a zero state.
    #[cfg(test)]
    fn run(&self, x: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(x.len().div_ceil(self.step));
        let mut state = [0.0f64; 4];
        for block in x.chunks(self.step) {
            out.push(self.advance(&mut state, block));
        }
        out
    }

    /// The output at the first sample of `block` (at most `step` samples), then the state
    /// advanced over it. A short last block is the input followed by zeros: its later outputs
    /// are not read.
    #[inline]
    fn advance(&self, state: &mut [f64; 4], block: &[f64]) -> f64 {
        let y = self.c.iter().zip(&*state).map(|(c, s)| c * s).sum::<f64>() + self.d * block[0];
        let mut next: [f64; 4] =
            std::array::from_fn(|r| (0..4).map(|col| self.a_k[r][col] * state[col]).sum());
        for (g, &s) in self.inputs.iter().zip(block) {
            for r in 0..4 {
                next[r] += g[r] * s;
            }
        }
        *state = next;
        y
    }
}

/// The voicing low-pass run a block at a time: [`PitchTracker::prepare`] in pieces, carrying
/// the filter state, so the decimated output is the same whatever the pieces.
#[derive(Clone, Debug)]
pub struct PrepareStream {
    iir: BlockIir,
    state: [f64; 4],
}

impl PrepareStream {
    /// The decimation step: every `step()`-th low-passed sample is kept.
    pub fn step(&self) -> usize {
        self.iir.step
    }

    /// Filters `residual` (a whole number of steps, or the signal's last samples) and appends
    /// one output per step to `out`.
    pub fn push(&mut self, residual: &[f64], out: &mut Vec<f64>) {
        for block in residual.chunks(self.iir.step) {
            out.push(self.iir.advance(&mut self.state, block));
        }
    }
}

impl PitchTracker {
    /// Low-passes the residual at [`VOICING_LOWPASS_HZ`] (4th-order Butterworth) and decimates
    /// it to about 4 kHz, keeping only the decimated samples.
    ///
    /// Measured on the shared speech against zero-phase windowed-sinc low-passes at the same
    /// corner (voicing agreement with Praat; lip-sync shapes leave-one-speaker-out, pooled /
    /// per-speaker mean): Butterworth 92.7%, 0.660 / 0.620; sinc ±2 ms 93.4%, 0.632 / 0.615;
    /// sinc ±6 ms 92.9%, 0.649 / 0.631. The sincs also read F0 less precisely on vocoded
    /// speech (their smoother output flattens the autocorrelation peak), so Butterworth it is.
    #[cfg(test)]
    pub fn prepare(&self, residual: &[f64]) -> Vec<f64> {
        self.block_iir().run(residual)
    }

    /// [`prepare`](Self::prepare) a block at a time (for streams).
    pub fn prepare_stream(&self) -> PrepareStream {
        PrepareStream {
            iir: self.block_iir(),
            state: [0.0; 4],
        }
    }

    fn block_iir(&self) -> BlockIir {
        // Butterworth 4th order = two sections with Q = 1 / (2 cos(π/8)), 1 / (2 cos(3π/8)).
        let section = |q: f64| Biquad::low_pass(VOICING_LOWPASS_HZ, self.sample_rate_hz, q);
        BlockIir::new(
            &section(1.0 / (2.0 * (PI / 8.0).cos())),
            &section(1.0 / (2.0 * (3.0 * PI / 8.0).cos())),
            self.decimation,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Runs two sections in cascade sample by sample and keeps every `step`-th output: the
    /// reference for [`BlockIir`].
    fn cascade_decimate(first: &Biquad, second: &Biquad, x: &[f64], step: usize) -> Vec<f64> {
        let (mut z1, mut z2) = ([0.0; 2], [0.0; 2]);
        x.iter()
            .enumerate()
            .map(|(n, &s)| (n, second.tick(&mut z2, first.tick(&mut z1, s))))
            .filter(|(n, _)| n % step == 0)
            .map(|(_, y)| y)
            .collect()
    }

    #[test]
    fn the_block_iir_equals_the_sections_run_sample_by_sample() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(21);
        let x: Vec<f64> = (0..5003).map(|_| rng.random::<f64>() - 0.5).collect();
        for (rate, step) in [
            (20_000.0, 5usize),
            (16_000.0, 4),
            (8_000.0, 2),
            (4_000.0, 1),
            (44_100.0, 11),
        ] {
            let section = |q: f64| Biquad::low_pass(VOICING_LOWPASS_HZ, rate, q);
            let (s1, s2) = (
                section(1.0 / (2.0 * (PI / 8.0).cos())),
                section(1.0 / (2.0 * (3.0 * PI / 8.0).cos())),
            );
            let want = cascade_decimate(&s1, &s2, &x, step);
            let got = BlockIir::new(&s1, &s2, step).run(&x);
            assert_eq!(got.len(), want.len(), "{rate} Hz");
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-12, "{rate} Hz / {step}: {g} vs {w}");
            }
        }
    }

    #[test]
    fn the_lowpass_passes_pitch_and_stops_formants() {
        let rate = 20_000.0;
        let tracker = PitchTracker::new(rate, 1.0 / 30.0, 1000.0 / 13.0, 400.0);
        // Steady-state gain of a sine through prepare(), from the decimated output's RMS.
        let gain = |f: f64| {
            let x: Vec<f64> = (0..40_000)
                .map(|i| (2.0 * PI * f * i as f64 / rate).sin())
                .collect();
            let y = tracker.prepare(&x);
            let tail = &y[y.len() / 2..];
            (2.0 * tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt()
        };
        assert!(gain(100.0) > 0.99, "100 Hz: {}", gain(100.0));
        assert!(gain(250.0) > 0.98, "250 Hz: {}", gain(250.0));
        assert!(
            (gain(500.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.02,
            "corner: {}",
            gain(500.0)
        );
        // 24 dB per octave: formants and what would alias after decimation to 4 kHz are gone.
        assert!(gain(2000.0) < 0.005, "2 kHz: {}", gain(2000.0));
        assert!(gain(1000.0) < 0.07, "1 kHz: {}", gain(1000.0));
    }
}
