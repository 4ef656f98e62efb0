//! The Durbin (Levinson–Durbin) recursion for the autocorrelation normal equations
//! (Lewis, "Algorithm"; Rabiner & Schafer eqs. 8.67–8.72), and the step-up / step-down
//! conversions between predictor and reflection coefficients.
//!
//! Conventions used everywhere in lpvox: the predictor is `s[t] ≈ Σ_{k=1..P} a_k s[t−k]`
//! (the paper's sign), so the inverse filter is A(z) = 1 − Σ a_k z^{−k}; reflection
//! coefficients follow Rabiner & Schafer, k_i = a_i^{(i)}, and |k_i| < 1 ⇔ 1/A(z) is stable.

/// Solves Σ_k a_k R(|i−k|) = R(i), i = 1..P, for `a` (length P), also returning the
/// reflection coefficients in `k` (length P). Returns the prediction error energy E_P.
///
/// `r` holds R(0..=P). The recursion stops early, leaving the remaining coefficients zero, if
/// the error energy stops being positive or a reflection coefficient would reach |k| ≥ 1, which
/// happens only when `r` is not positive definite (silence, rounding): the result is always a
/// stable filter. With R(0) ≤ 0 everything is zero and the returned error is R(0).
pub fn levinson_durbin(r: &[f64], a: &mut [f64], k: &mut [f64]) -> f64 {
    let order = a.len();
    assert!(
        k.len() == order && r.len() > order,
        "levinson_durbin: r needs P+1 lags"
    );
    a.fill(0.0);
    k.fill(0.0);
    let mut error = r[0];
    if error <= 0.0 || !error.is_finite() {
        return error.max(0.0);
    }
    for i in 0..order {
        // k_i = (R(i) − Σ_{j<i} a_j R(i−j)) / E_{i−1}
        let mut acc = r[i + 1];
        for j in 0..i {
            acc -= a[j] * r[i - j];
        }
        let ki = acc / error;
        if !ki.is_finite() || ki.abs() >= 1.0 {
            break;
        }
        step_up(a, i, ki);
        k[i] = ki;
        let next = error * (1.0 - ki * ki);
        if next <= 0.0 {
            break;
        }
        error = next;
    }
    error
}

/// Step-up: reflection coefficients → predictor coefficients (same conventions).
pub fn reflection_to_lpc(k: &[f64], a: &mut [f64]) {
    assert_eq!(k.len(), a.len());
    a.fill(0.0);
    for (i, &ki) in k.iter().enumerate() {
        step_up(a, i, ki);
    }
}

/// One order of the recursion, in place: a_j ← a_j − k a_{i−1−j} for j < i, then a_i ← k.
/// Done in symmetric pairs (j, i−1−j) so no scratch is needed.
#[inline]
fn step_up(a: &mut [f64], i: usize, ki: f64) {
    for j in 0..i.div_ceil(2) {
        let (x, y) = (a[j], a[i - 1 - j]);
        a[j] = x - ki * y;
        if j != i - 1 - j {
            a[i - 1 - j] = y - ki * x;
        }
    }
    a[i] = ki;
}

/// Step-down: predictor coefficients → reflection coefficients.
///
/// Returns `false` if some |k_i| ≥ 1 (the filter is unstable); `k` then holds what was found.
pub fn lpc_to_reflection(a: &[f64], k: &mut [f64]) -> bool {
    assert_eq!(k.len(), a.len());
    let mut cur = a.to_vec();
    let mut prev = vec![0.0; a.len()];
    for i in (0..a.len()).rev() {
        let ki = cur[i];
        k[i] = ki;
        if ki.is_nan() || ki.abs() >= 1.0 {
            return false;
        }
        let denom = 1.0 - ki * ki;
        for j in 0..i {
            prev[j] = (cur[j] + ki * cur[i - 1 - j]) / denom;
        }
        cur[..i].copy_from_slice(&prev[..i]);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Gaussian elimination with partial pivoting: the reference the fast path is checked against.
    fn solve_dense(mut m: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&x, &y| m[x][col].abs().total_cmp(&m[y][col].abs()))
                .unwrap();
            m.swap(col, piv);
            b.swap(col, piv);
            let (top, rest) = m.split_at_mut(col + 1);
            let pivot_row = &top[col];
            for (offset, row) in rest.iter_mut().enumerate() {
                let f = row[col] / pivot_row[col];
                for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * p;
                }
                b[col + 1 + offset] -= f * b[col];
            }
        }
        let mut x = vec![0.0; n];
        for row in (0..n).rev() {
            let s: f64 = (row + 1..n).map(|c| m[row][c] * x[c]).sum();
            x[row] = (b[row] - s) / m[row][row];
        }
        x
    }

    fn random_autocorrelation(rng: &mut impl rand::Rng, len: usize, lags: usize) -> Vec<f64> {
        let x: Vec<f64> = (0..len).map(|_| rng.random::<f64>() - 0.5).collect();
        let mut r = vec![0.0; lags];
        crate::analysis::autocorrelation::autocorrelation(&x, &mut r);
        r
    }

    #[test]
    fn matches_a_general_linear_solve_of_the_toeplitz_system() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(2024);
        for order in [1usize, 2, 4, 8, 13, 24, 40] {
            for _ in 0..20 {
                let r = random_autocorrelation(&mut rng, 200, order + 1);
                let mut a = vec![0.0; order];
                let mut k = vec![0.0; order];
                let err = levinson_durbin(&r, &mut a, &mut k);
                let m: Vec<Vec<f64>> = (0..order)
                    .map(|i| (0..order).map(|j| r[i.abs_diff(j)]).collect())
                    .collect();
                let want = solve_dense(m, r[1..=order].to_vec());
                for (got, want) in a.iter().zip(&want) {
                    assert!((got - want).abs() < 1e-9, "order {order}: {got} vs {want}");
                }
                // E_P = R(0) − Σ a_k R(k)
                let direct = r[0] - a.iter().zip(&r[1..]).map(|(a, r)| a * r).sum::<f64>();
                assert!((err - direct).abs() < 1e-9 * r[0]);
                assert!(err > 0.0 && err <= r[0]);
                assert!(k.iter().all(|k| k.abs() < 1.0));
            }
        }
    }

    #[test]
    fn step_up_and_step_down_invert_each_other_and_agree_with_durbin() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for order in [1usize, 2, 3, 10, 24] {
            let r = random_autocorrelation(&mut rng, 120, order + 1);
            let (mut a, mut k) = (vec![0.0; order], vec![0.0; order]);
            levinson_durbin(&r, &mut a, &mut k);
            let mut a2 = vec![0.0; order];
            reflection_to_lpc(&k, &mut a2);
            let mut k2 = vec![0.0; order];
            assert!(lpc_to_reflection(&a, &mut k2));
            for i in 0..order {
                assert!((a[i] - a2[i]).abs() < 1e-10, "step-up order {order}");
                assert!((k[i] - k2[i]).abs() < 1e-10, "step-down order {order}");
            }
        }
        // An unstable filter is reported as such.
        let mut k = [0.0; 1];
        assert!(!lpc_to_reflection(&[1.5], &mut k));
    }

    #[test]
    fn degenerate_autocorrelations_give_a_stable_zero_filter() {
        let mut a = [9.0; 4];
        let mut k = [9.0; 4];
        assert_eq!(levinson_durbin(&[0.0; 5], &mut a, &mut k), 0.0);
        assert_eq!(a, [0.0; 4]);
        assert_eq!(k, [0.0; 4]);
        // A constant signal: R(τ) all equal, singular; the recursion stops at |k| → 1.
        let err = levinson_durbin(&[1.0; 5], &mut a, &mut k);
        assert!(err.is_finite() && err >= 0.0);
        assert!(k.iter().all(|k| k.abs() < 1.0));
        assert!(a.iter().all(|a| a.is_finite()));
    }
}
