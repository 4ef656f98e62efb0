//! Linear discriminant analysis over stacked frames (Fisher 1936; Haeb-Umbach & Ney 1992 for
//! its use on spliced speech frames): the static features of 2K + 1 neighbouring frames are
//! stacked and projected onto the directions that best separate the phones, which gives the
//! frame classifier the context (closures before releases, glides into vowels) that deltas
//! only hint at.
//!
//! The directions solve S_b v = λ S_w v (between- and within-class scatter): with the Cholesky
//! factor S_w = L Lᵀ, the eigenvectors u of L⁻¹ S_b L⁻ᵀ (cyclic Jacobi) give v = L⁻ᵀ u.

use serde::{Deserialize, Serialize};

use super::features::FeatureMatrix;

/// A learned projection of stacked frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Projection {
    /// Frames stacked on each side.
    pub context: usize,
    /// Features taken from each frame (the first `per_frame` of the feature vector).
    pub per_frame: usize,
    /// Mean of the stacked training vectors (subtracted first).
    pub mean: Vec<f64>,
    /// Output directions, `out × (2 context + 1) per_frame`, best first.
    pub matrix: Vec<Vec<f64>>,
}

impl Projection {
    /// Length of a stacked vector.
    pub fn input_dims(&self) -> usize {
        (2 * self.context + 1) * self.per_frame
    }

    /// Output dimension.
    pub fn output_dims(&self) -> usize {
        self.matrix.len()
    }

    /// Checks shapes against a feature vector of `feature_dims`.
    pub fn validate(&self, feature_dims: usize) -> Result<(), String> {
        let n = self.input_dims();
        if self.per_frame == 0 || self.per_frame > feature_dims {
            return Err(format!(
                "projection takes {} features per frame of {feature_dims}",
                self.per_frame
            ));
        }
        if self.mean.len() != n
            || self.matrix.is_empty()
            || self.matrix.iter().any(|r| r.len() != n)
        {
            return Err(format!("projection rows must have {n} values"));
        }
        if self
            .mean
            .iter()
            .chain(self.matrix.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err("projection has non-finite values".into());
        }
        Ok(())
    }

    /// Writes the stacked vector of frame `t` (ends repeated) into `out`, centred.
    pub fn stack(&self, features: &FeatureMatrix, t: usize, out: &mut [f64]) {
        super::features::stack_frames(features, t, self.context, self.per_frame, out);
        for (v, m) in out.iter_mut().zip(&self.mean) {
            *v -= m;
        }
    }

    /// Projects every frame.
    pub fn apply(&self, features: &FeatureMatrix) -> FeatureMatrix {
        let n = features.frames();
        let d = self.output_dims();
        let mut stacked = vec![0.0; self.input_dims()];
        let mut data = vec![0.0; n * d];
        for t in 0..n {
            self.stack(features, t, &mut stacked);
            for (o, row) in data[t * d..(t + 1) * d].iter_mut().zip(&self.matrix) {
                *o = row.iter().zip(&stacked).map(|(a, b)| a * b).sum();
            }
        }
        FeatureMatrix { dims: d, data }
    }
}

/// Cholesky factor L (lower, row-major n × n) of a symmetric positive-definite matrix; a small
/// ridge is added to the diagonal if needed.
pub fn cholesky(a: &[f64], n: usize) -> Vec<f64> {
    let trace: f64 = (0..n).map(|i| a[i * n + i]).sum::<f64>() / n as f64;
    let mut ridge = 0.0;
    loop {
        let mut l = vec![0.0; n * n];
        let mut ok = true;
        'outer: for i in 0..n {
            for j in 0..=i {
                let mut s = a[i * n + j] + if i == j { ridge } else { 0.0 };
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                if i == j {
                    if s <= 0.0 {
                        ok = false;
                        break 'outer;
                    }
                    l[i * n + i] = s.sqrt();
                } else {
                    l[i * n + j] = s / l[j * n + j];
                }
            }
        }
        if ok {
            return l;
        }
        ridge = if ridge == 0.0 {
            1e-9 * trace.max(1e-12)
        } else {
            ridge * 10.0
        };
    }
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations: eigenvalues
/// (descending) and the matching eigenvectors as rows.
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut m = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i * n + j] * m[i * n + j])
            .sum();
        let scale: f64 = (0..n).map(|i| m[i * n + i] * m[i * n + i]).sum::<f64>();
        if off <= 1e-22 * scale.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = m[p * n + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (m[q * n + q] - m[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let mkp = m[k * n + p];
                    let mkq = m[k * n + q];
                    m[k * n + p] = c * mkp - s * mkq;
                    m[k * n + q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let mpk = m[p * n + k];
                    let mqk = m[q * n + k];
                    m[p * n + k] = c * mpk - s * mqk;
                    m[q * n + k] = s * mpk + c * mqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| m[b * n + b].total_cmp(&m[a * n + a]));
    let values = order.iter().map(|&i| m[i * n + i]).collect();
    let vectors = order
        .iter()
        .map(|&i| (0..n).map(|k| v[k * n + i]).collect())
        .collect();
    (values, vectors)
}

/// Learns an LDA projection to `out` dimensions from stacked vectors (`rows`, row-major
/// `dims` wide) with class labels.
pub fn learn(
    rows: &[f64],
    dims: usize,
    labels: &[usize],
    classes: usize,
    out: usize,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = labels.len();
    let mut mean = vec![0.0; dims];
    for r in rows.chunks_exact(dims) {
        for (m, v) in mean.iter_mut().zip(r) {
            *m += v / n as f64;
        }
    }
    let mut class_mean = vec![vec![0.0; dims]; classes];
    let mut counts = vec![0usize; classes];
    for (r, &c) in rows.chunks_exact(dims).zip(labels) {
        counts[c] += 1;
        for (m, v) in class_mean[c].iter_mut().zip(r) {
            *m += v;
        }
    }
    for (m, &k) in class_mean.iter_mut().zip(&counts) {
        if k > 0 {
            m.iter_mut().for_each(|v| *v /= k as f64);
        }
    }
    // Within-class scatter.
    let mut sw = vec![0.0; dims * dims];
    let mut centred = vec![0.0; dims];
    for (r, &c) in rows.chunks_exact(dims).zip(labels) {
        for ((x, v), m) in centred.iter_mut().zip(r).zip(&class_mean[c]) {
            *x = v - m;
        }
        for i in 0..dims {
            let xi = centred[i];
            if xi == 0.0 {
                continue;
            }
            let row = &mut sw[i * dims..(i + 1) * dims];
            for (s, xj) in row.iter_mut().zip(&centred) {
                *s += xi * xj;
            }
        }
    }
    sw.iter_mut().for_each(|v| *v /= n as f64);
    // Between-class scatter.
    let mut sb = vec![0.0; dims * dims];
    for (m, &k) in class_mean.iter().zip(&counts) {
        if k == 0 {
            continue;
        }
        let w = k as f64 / n as f64;
        let d: Vec<f64> = m.iter().zip(&mean).map(|(a, b)| a - b).collect();
        for i in 0..dims {
            for j in 0..dims {
                sb[i * dims + j] += w * d[i] * d[j];
            }
        }
    }
    let l = cholesky(&sw, dims);
    // M = L⁻¹ S_b L⁻ᵀ: solve L Y = S_b, then M = (L⁻¹ Yᵀ)ᵀ.
    let solve_lower = |b: &[f64]| -> Vec<f64> {
        let mut y = vec![0.0; dims];
        for i in 0..dims {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i * dims + k] * y[k];
            }
            y[i] = s / l[i * dims + i];
        }
        y
    };
    let mut y = vec![0.0; dims * dims];
    for j in 0..dims {
        let col: Vec<f64> = (0..dims).map(|i| sb[i * dims + j]).collect();
        let s = solve_lower(&col);
        for i in 0..dims {
            y[i * dims + j] = s[i];
        }
    }
    let mut m = vec![0.0; dims * dims];
    for i in 0..dims {
        let row: Vec<f64> = y[i * dims..(i + 1) * dims].to_vec();
        let s = solve_lower(&row);
        for j in 0..dims {
            m[i * dims + j] = s[j];
        }
    }
    // Symmetrise against rounding.
    for i in 0..dims {
        for j in 0..i {
            let a = 0.5 * (m[i * dims + j] + m[j * dims + i]);
            m[i * dims + j] = a;
            m[j * dims + i] = a;
        }
    }
    let (_, vectors) = symmetric_eigen(&m, dims);
    // v = L⁻ᵀ u: solve Lᵀ v = u.
    let directions = vectors
        .into_iter()
        .take(out.min(dims))
        .map(|u| {
            let mut v = vec![0.0; dims];
            for i in (0..dims).rev() {
                let mut s = u[i];
                for k in i + 1..dims {
                    s -= l[k * dims + i] * v[k];
                }
                v[i] = s / l[i * dims + i];
            }
            v
        })
        .collect();
    (mean, directions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let (values, vectors) = symmetric_eigen(&a, 3);
        assert!(values[0] >= values[1] && values[1] >= values[2]);
        for (lambda, v) in values.iter().zip(&vectors) {
            for i in 0..3 {
                let av: f64 = (0..3).map(|j| a[i * 3 + j] * v[j]).sum();
                assert!((av - lambda * v[i]).abs() < 1e-10);
            }
        }
        let trace: f64 = values.iter().sum();
        assert!((trace - 8.0).abs() < 1e-10);
    }

    #[test]
    fn lda_finds_the_discriminating_direction() {
        // Two classes differ along x; y has large within-class spread: LDA must pick x.
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(2);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for i in 0..2000 {
            let c = i % 2;
            rows.push(c as f64 + 0.1 * (rng.random::<f64>() - 0.5));
            rows.push(10.0 * (rng.random::<f64>() - 0.5));
            labels.push(c);
        }
        let (_, dirs) = learn(&rows, 2, &labels, 2, 1);
        let v = &dirs[0];
        assert!(v[0].abs() > 50.0 * v[1].abs(), "{v:?}");
    }
}
