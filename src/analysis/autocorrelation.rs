//! The autocorrelation of a windowed frame (Lewis, eq. for R(τ); Rabiner & Schafer 8.1.1):
//! R(τ) = Σ_n x[n] x[n+τ], τ = 0..P.

/// Dot product with four independent accumulators, so the compiler can vectorise it.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Writes R(0) … R(r.len() − 1) of `x` into `r` (lags beyond the frame give 0).
pub fn autocorrelation(x: &[f64], r: &mut [f64]) {
    for (lag, slot) in r.iter_mut().enumerate() {
        *slot = if lag < x.len() {
            dot(&x[..x.len() - lag], &x[lag..])
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_definition_on_seeded_random_input() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for len in [0usize, 1, 3, 5, 17, 333] {
            let x: Vec<f64> = (0..len).map(|_| rng.random::<f64>() - 0.5).collect();
            let mut r = vec![0.0; 30];
            autocorrelation(&x, &mut r);
            for (lag, &got) in r.iter().enumerate() {
                let mut want = 0.0;
                for n in 0..len.saturating_sub(lag) {
                    want += x[n] * x[n + lag];
                }
                assert!((got - want).abs() < 1e-12, "len {len} lag {lag}");
            }
        }
    }
}
