//! Diagonal-covariance Gaussian mixtures and k-means, trained by EM (Dempster, Laird & Rubin
//! 1977; k-means++ seeding, Arthur & Vassilvitskii 2007). Used for the per-class acoustic models
//! and, through k-means, for the paper's several templates per class.

use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// ln(2π).
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A mixture of Gaussians with diagonal covariances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagonalGmm {
    /// Mixture weights, summing to 1.
    pub weights: Vec<f64>,
    /// Component means, `components × dims`.
    pub means: Vec<Vec<f64>>,
    /// Component variances, `components × dims`, all positive.
    pub variances: Vec<Vec<f64>>,
}

impl DiagonalGmm {
    /// Feature dimension.
    pub fn dims(&self) -> usize {
        self.means.first().map_or(0, Vec::len)
    }

    /// Checks shapes and values (for mixtures read from files).
    pub fn validate(&self, dims: usize, what: &str) -> std::result::Result<(), String> {
        if self.weights.is_empty() {
            return Err(format!("{what}: mixture has no components"));
        }
        if self.means.len() != self.weights.len() || self.variances.len() != self.weights.len() {
            return Err(format!(
                "{what}: {} weights but {} means and {} variances",
                self.weights.len(),
                self.means.len(),
                self.variances.len()
            ));
        }
        for (m, v) in self.means.iter().zip(&self.variances) {
            if m.len() != dims || v.len() != dims {
                return Err(format!(
                    "{what}: component of {} / {} values, expected {dims}",
                    m.len(),
                    v.len()
                ));
            }
            if m.iter().any(|x| !x.is_finite()) || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(format!("{what}: non-finite mean or non-positive variance"));
            }
        }
        if self.weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(format!("{what}: weights must be positive"));
        }
        Ok(())
    }

    /// Log-likelihood of one vector (slow path; [`GmmScorer`] is the fast one).
    pub fn log_likelihood(&self, x: &[f64]) -> f64 {
        GmmScorer::new(std::slice::from_ref(self)).score_one(0, x)
    }
}

/// Precomputed constants for scoring many frames against several mixtures.
#[derive(Clone, Debug)]
pub struct GmmScorer {
    dims: usize,
    /// Per mixture, the range of its components in the flat arrays.
    ranges: Vec<(usize, usize)>,
    /// ln w_k − ½ Σ_d ln(2π σ²_kd).
    constants: Vec<f64>,
    /// Means, flat `components × dims`.
    means: Vec<f64>,
    /// ½ / σ², flat `components × dims`.
    half_precisions: Vec<f64>,
}

impl GmmScorer {
    /// Prepares `mixtures` (all of the same dimension) for scoring.
    pub fn new(mixtures: &[DiagonalGmm]) -> Self {
        let dims = mixtures.first().map_or(0, DiagonalGmm::dims);
        let mut s = GmmScorer {
            dims,
            ranges: Vec::new(),
            constants: Vec::new(),
            means: Vec::new(),
            half_precisions: Vec::new(),
        };
        for g in mixtures {
            let start = s.constants.len();
            for ((w, m), v) in g.weights.iter().zip(&g.means).zip(&g.variances) {
                let log_det: f64 = v.iter().map(|x| LN_2PI + x.ln()).sum();
                s.constants.push(w.ln() - 0.5 * log_det);
                s.means.extend_from_slice(m);
                s.half_precisions.extend(v.iter().map(|x| 0.5 / x));
            }
            s.ranges.push((start, s.constants.len()));
        }
        s
    }

    /// Number of mixtures.
    pub fn mixtures(&self) -> usize {
        self.ranges.len()
    }

    /// ln p(x | mixture `i`).
    pub fn score_one(&self, i: usize, x: &[f64]) -> f64 {
        let (a, b) = self.ranges[i];
        let d = self.dims;
        let mut best = f64::NEG_INFINITY;
        let mut terms = [0.0f64; 64];
        let mut spill = Vec::new();
        let count = b - a;
        let out: &mut [f64] = if count <= 64 {
            &mut terms[..count]
        } else {
            spill.resize(count, 0.0);
            &mut spill
        };
        for (slot, k) in out.iter_mut().zip(a..b) {
            let m = &self.means[k * d..(k + 1) * d];
            let h = &self.half_precisions[k * d..(k + 1) * d];
            let mut q = 0.0;
            for ((xv, mv), hv) in x.iter().zip(m).zip(h) {
                let e = xv - mv;
                q += e * e * hv;
            }
            *slot = self.constants[k] - q;
            best = best.max(*slot);
        }
        if !best.is_finite() {
            return best;
        }
        best + out.iter().map(|v| (v - best).exp()).sum::<f64>().ln()
    }

    /// ln p(x | mixture i) for every mixture, into `out`.
    pub fn score_all(&self, x: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.score_one(i, x);
        }
    }
}

/// Settings of [`train_gmm`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GmmTraining {
    /// Components wanted (fewer when the data are few: at least `min_frames_per_component`
    /// frames per component).
    pub components: usize,
    /// EM iterations after the k-means start.
    pub iterations: usize,
    /// Frames needed per component.
    pub min_frames_per_component: usize,
    /// Variance floor as a fraction of the data's own variance per dimension.
    pub variance_floor: f64,
    /// Seed of the k-means++ start.
    pub seed: u64,
}

impl Default for GmmTraining {
    fn default() -> Self {
        GmmTraining {
            components: 8,
            iterations: 15,
            min_frames_per_component: 40,
            variance_floor: 0.01,
            seed: 1,
        }
    }
}

fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// k-means (Lloyd) with k-means++ seeding over `rows` (each `dims` long, row-major `data`);
/// returns the centroids (at most `k`, fewer when there are fewer distinct rows) and the
/// assignment of every row. Deterministic for a given seed.
pub fn kmeans(
    data: &[f64],
    dims: usize,
    k: usize,
    iterations: usize,
    seed: u64,
) -> (Vec<Vec<f64>>, Vec<usize>) {
    let n = data.len() / dims.max(1);
    if n == 0 || k == 0 {
        return (Vec::new(), vec![0; n]);
    }
    let row = |i: usize| &data[i * dims..(i + 1) * dims];
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let mut centroids: Vec<Vec<f64>> = vec![row(rng.random_range(0..n)).to_vec()];
    let mut nearest: Vec<f64> = (0..n).map(|i| sq_dist(row(i), &centroids[0])).collect();
    while centroids.len() < k {
        let total: f64 = nearest.iter().sum();
        if total <= 0.0 {
            break; // every row equals a centroid already
        }
        let mut target = rng.random::<f64>() * total;
        let mut pick = n - 1;
        for (i, d) in nearest.iter().enumerate() {
            target -= d;
            if target <= 0.0 && *d > 0.0 {
                pick = i;
                break;
            }
        }
        let c = row(pick).to_vec();
        for (i, d) in nearest.iter_mut().enumerate() {
            *d = d.min(sq_dist(row(i), &c));
        }
        centroids.push(c);
    }
    let mut assign = vec![0usize; n];
    for _ in 0..iterations.max(1) {
        let mut changed = false;
        for (i, a) in assign.iter_mut().enumerate() {
            let best = (0..centroids.len())
                .min_by(|&x, &y| {
                    sq_dist(row(i), &centroids[x]).total_cmp(&sq_dist(row(i), &centroids[y]))
                })
                .unwrap_or(0);
            if best != *a {
                *a = best;
                changed = true;
            }
        }
        let mut sums = vec![vec![0.0; dims]; centroids.len()];
        let mut counts = vec![0usize; centroids.len()];
        for (i, &a) in assign.iter().enumerate() {
            counts[a] += 1;
            for (s, v) in sums[a].iter_mut().zip(row(i)) {
                *s += v;
            }
        }
        for ((c, s), &m) in centroids.iter_mut().zip(&sums).zip(&counts) {
            if m > 0 {
                for (cv, sv) in c.iter_mut().zip(s) {
                    *cv = sv / m as f64;
                }
            }
        }
        if !changed {
            break;
        }
    }
    (centroids, assign)
}

/// Trains a diagonal mixture on `data` (row-major, `dims` per row) by k-means then EM.
pub fn train_gmm(data: &[f64], dims: usize, settings: &GmmTraining) -> Result<DiagonalGmm> {
    let n = data.len() / dims.max(1);
    if n < 2 || dims == 0 {
        return Err(Error::invalid(
            "training frames",
            n,
            "expected at least 2 frames per class",
        ));
    }
    let row = |i: usize| &data[i * dims..(i + 1) * dims];
    // Global statistics for the variance floor.
    let mut mean = vec![0.0; dims];
    for i in 0..n {
        for (m, v) in mean.iter_mut().zip(row(i)) {
            *m += v / n as f64;
        }
    }
    let mut var = vec![0.0; dims];
    for i in 0..n {
        for ((s, v), m) in var.iter_mut().zip(row(i)).zip(&mean) {
            *s += (v - m) * (v - m) / n as f64;
        }
    }
    let floor: Vec<f64> = var
        .iter()
        .map(|v| (v * settings.variance_floor).max(1e-8))
        .collect();
    let k = settings
        .components
        .min(n / settings.min_frames_per_component.max(1))
        .max(1);
    let (centroids, assign) = kmeans(data, dims, k, 10, settings.seed);
    let k = centroids.len();
    // Start: hard k-means clusters.
    let mut resp = vec![0.0; n * k];
    for (i, &a) in assign.iter().enumerate() {
        resp[i * k + a] = 1.0;
    }
    let mut gmm = m_step(data, dims, &resp, k, &floor);
    let mut terms = vec![0.0; k];
    for _ in 0..settings.iterations {
        // E step.
        let scorer = GmmScorer::new(&split_components(&gmm));
        for i in 0..n {
            let x = row(i);
            let mut best = f64::NEG_INFINITY;
            for (c, t) in terms.iter_mut().enumerate() {
                *t = scorer.score_one(c, x);
                best = best.max(*t);
            }
            let total: f64 = terms.iter().map(|t| (t - best).exp()).sum();
            for (c, t) in terms.iter().enumerate() {
                resp[i * k + c] = (t - best).exp() / total;
            }
        }
        gmm = m_step(data, dims, &resp, k, &floor);
    }
    // Drop components that lost their data.
    let keep: Vec<usize> = (0..gmm.weights.len())
        .filter(|&c| gmm.weights[c] * n as f64 >= 2.0)
        .collect();
    let total: f64 = keep.iter().map(|&c| gmm.weights[c]).sum();
    Ok(DiagonalGmm {
        weights: keep.iter().map(|&c| gmm.weights[c] / total).collect(),
        means: keep.iter().map(|&c| gmm.means[c].clone()).collect(),
        variances: keep.iter().map(|&c| gmm.variances[c].clone()).collect(),
    })
}

/// Each component of `g` as a one-component mixture carrying its weight in the constant.
fn split_components(g: &DiagonalGmm) -> Vec<DiagonalGmm> {
    (0..g.weights.len())
        .map(|c| DiagonalGmm {
            weights: vec![g.weights[c]],
            means: vec![g.means[c].clone()],
            variances: vec![g.variances[c].clone()],
        })
        .collect()
}

fn m_step(data: &[f64], dims: usize, resp: &[f64], k: usize, floor: &[f64]) -> DiagonalGmm {
    let n = data.len() / dims;
    let mut weights = vec![0.0; k];
    let mut means = vec![vec![0.0; dims]; k];
    let mut second = vec![vec![0.0; dims]; k];
    for i in 0..n {
        let x = &data[i * dims..(i + 1) * dims];
        for c in 0..k {
            let r = resp[i * k + c];
            if r < 1e-12 {
                continue;
            }
            weights[c] += r;
            for ((m, s), v) in means[c].iter_mut().zip(&mut second[c]).zip(x) {
                *m += r * v;
                *s += r * v * v;
            }
        }
    }
    let mut variances = vec![vec![0.0; dims]; k];
    for c in 0..k {
        let w = weights[c].max(1e-12);
        for d in 0..dims {
            let m = means[c][d] / w;
            means[c][d] = m;
            variances[c][d] = (second[c][d] / w - m * m).max(floor[d]);
        }
    }
    let total: f64 = weights.iter().sum();
    for w in &mut weights {
        *w = (*w / total).max(1e-12);
    }
    DiagonalGmm {
        weights,
        means,
        variances,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaussian(rng: &mut rand::rngs::ChaCha8Rng) -> f64 {
        // Box–Muller.
        let u: f64 = rng.random::<f64>().max(1e-300);
        let v: f64 = rng.random();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    #[test]
    fn em_recovers_two_separated_components() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
        let mut data = Vec::new();
        for i in 0..3000 {
            let (mx, my, s, n) = if i % 4 == 0 {
                (5.0, -2.0, 0.5, 0)
            } else {
                (-1.0, 1.0, 1.5, 1)
            };
            let _ = n;
            data.push(mx + s * gaussian(&mut rng));
            data.push(my + s * gaussian(&mut rng));
        }
        let g = train_gmm(
            &data,
            2,
            &GmmTraining {
                components: 2,
                ..GmmTraining::default()
            },
        )
        .unwrap();
        assert_eq!(g.weights.len(), 2);
        let (small, large) = if g.means[0][0] > g.means[1][0] {
            (0, 1)
        } else {
            (1, 0)
        };
        assert!((g.weights[small] - 0.25).abs() < 0.02, "{:?}", g.weights);
        assert!((g.means[small][0] - 5.0).abs() < 0.1 && (g.means[small][1] + 2.0).abs() < 0.1);
        assert!((g.means[large][0] + 1.0).abs() < 0.15 && (g.means[large][1] - 1.0).abs() < 0.15);
        assert!(
            (g.variances[small][0] - 0.25).abs() < 0.05,
            "{:?}",
            g.variances
        );
        assert!(
            (g.variances[large][1] - 2.25).abs() < 0.3,
            "{:?}",
            g.variances
        );
    }

    #[test]
    fn scorer_matches_the_density_formula() {
        let g = DiagonalGmm {
            weights: vec![0.3, 0.7],
            means: vec![vec![0.0, 1.0], vec![2.0, -1.0]],
            variances: vec![vec![1.0, 4.0], vec![0.5, 0.25]],
        };
        let x = [0.5, 0.2];
        let density: f64 = (0..2)
            .map(|c| {
                let mut p = g.weights[c];
                for (d, xd) in x.iter().enumerate() {
                    let v = g.variances[c][d];
                    let e = xd - g.means[c][d];
                    p *= (-e * e / (2.0 * v)).exp() / (std::f64::consts::TAU * v).sqrt();
                }
                p
            })
            .sum();
        assert!((g.log_likelihood(&x) - density.ln()).abs() < 1e-12);
        assert!(g.validate(2, "test").is_ok());
        assert!(g.validate(3, "test").is_err());
    }

    #[test]
    fn kmeans_is_deterministic_and_finds_clusters() {
        let data: Vec<f64> = (0..60)
            .flat_map(|i| {
                let c = (i % 3) as f64 * 10.0;
                [c + (i as f64 * 0.37).sin() * 0.1, -c]
            })
            .collect();
        let (a, assign_a) = kmeans(&data, 2, 3, 20, 7);
        let (b, _) = kmeans(&data, 2, 3, 20, 7);
        assert_eq!(a, b);
        let mut xs: Vec<f64> = a.iter().map(|c| c[0].round()).collect();
        xs.sort_by(f64::total_cmp);
        assert_eq!(xs, vec![0.0, 10.0, 20.0]);
        assert_eq!(assign_a[0], assign_a[3]);
        assert_ne!(assign_a[0], assign_a[1]);
        // Asking for more clusters than distinct rows gives the distinct rows.
        let (c, _) = kmeans(&[1.0, 1.0, 1.0], 1, 3, 5, 1);
        assert_eq!(c.len(), 1);
    }
}
