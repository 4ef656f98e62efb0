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

/// e^x for x ≤ 0 to about 1e−10 relative (range reduction to 2^i · e^r, |r| ≤ ln2 / 2, and a
/// degree-9 Taylor polynomial); 0 below −700. Several times faster than libm's exp, which
/// dominated the mixture log-sums.
pub fn fast_exp(x: f64) -> f64 {
    if x < -700.0 {
        return 0.0;
    }
    // Nearest integer to x log2 e by truncation (x ≤ 0): no libm call on baseline x86-64.
    let k = (x * std::f64::consts::LOG2_E - 0.5) as i64 as f64;
    let r = x - k * std::f64::consts::LN_2;
    let mut p = 1.0 / 362_880.0;
    for c in [
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    p * f64::from_bits(((k as i64 + 1023) as u64) << 52)
}

/// e^x for every value of `v`, in place, branch-free so it vectorises: the same range
/// reduction as [`fast_exp`] with the rounding done by the 1.5·2^52 trick and 2^k built from
/// the integer bits; inputs are clamped to [−700, 0] (the callers pass differences from a
/// maximum). Relative error below 1e−9.
#[inline(always)]
pub fn exp_in_place(v: &mut [f64]) {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    for x in v.iter_mut() {
        let xc = x.clamp(-700.0, 0.0);
        let t = xc * std::f64::consts::LOG2_E + MAGIC;
        let k = t - MAGIC;
        let r = xc - k * std::f64::consts::LN_2;
        let mut p = 1.0 / 40_320.0;
        p = p * r + 1.0 / 5_040.0;
        p = p * r + 1.0 / 720.0;
        p = p * r + 1.0 / 120.0;
        p = p * r + 1.0 / 24.0;
        p = p * r + 1.0 / 6.0;
        p = p * r + 0.5;
        p = p * r + 1.0;
        p = p * r + 1.0;
        // The low bits of t hold k (two's complement); k + 1023 into the exponent field.
        let bits = (t.to_bits().wrapping_add(1023)) << 52;
        *x = p * f64::from_bits(bits);
    }
}

/// ln x for finite x > 0 to about 1e−12 (x = m 2^e with m in [√½, √2), ln m by the atanh
/// series).
pub fn fast_ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let mut p = 1.0 / 13.0;
    for c in [1.0 / 11.0, 1.0 / 9.0, 1.0 / 7.0, 1.0 / 5.0, 1.0 / 3.0, 1.0] {
        p = p * s2 + c;
    }
    e as f64 * std::f64::consts::LN_2 + 2.0 * s * p
}

/// Components are processed in groups of this many (the layout is padded to whole groups).
const LANES: usize = 8;

/// Precomputed constants for scoring many frames against several mixtures.
///
/// The means and half-precisions of every component of every mixture are stored transposed
/// (dimension-major, components contiguous, single precision), so the quadratic forms of all
/// components are accumulated together one dimension at a time — a loop the compiler
/// vectorises across components. The log-sum over a mixture's components skips terms more
/// than 30 nats below its best (e^−30 ≈ 1e−13) and uses [`fast_exp`] / [`fast_ln`].
#[derive(Clone, Debug)]
pub struct GmmScorer {
    dims: usize,
    /// Components, padded to whole lanes.
    padded: usize,
    /// Per mixture, the range of its components.
    ranges: Vec<(usize, usize)>,
    /// ln w_k − ½ Σ_d ln(2π σ²_kd), per component.
    constants: Vec<f64>,
    /// Means, `dims × padded`.
    means: Vec<f32>,
    /// ½ / σ², `dims × padded` (padding 0).
    half_precisions: Vec<f32>,
    /// The CPU has AVX2 and FMA.
    avx2: bool,
}

/// acc_k += (x − m_k)² h_k over one dimension's row of components.
#[inline(always)]
fn accumulate_row(acc: &mut [f32], m: &[f32], h: &[f32], xd: f32) {
    // An element-wise update (no reduction): vectorises across components.
    for ((a, mk), hk) in acc.iter_mut().zip(m).zip(h) {
        let e = xd - mk;
        *a += e * e * hk;
    }
}

/// [`accumulate_row`] compiled for AVX2 and FMA (8 lanes), chosen at run time.
///
/// # Safety
/// The CPU must support AVX2 and FMA (checked by the caller).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn accumulate_rows_avx2(
    acc: &mut [f32],
    means: &[f32],
    hp: &[f32],
    x: &[f64],
    padded: usize,
) {
    for (d, &xv) in x.iter().enumerate() {
        let (m, h) = (
            &means[d * padded..(d + 1) * padded],
            &hp[d * padded..(d + 1) * padded],
        );
        accumulate_row(acc, m, h, xv as f32);
    }
}

fn accumulate_rows_portable(acc: &mut [f32], means: &[f32], hp: &[f32], x: &[f64], padded: usize) {
    for (d, &xv) in x.iter().enumerate() {
        let (m, h) = (
            &means[d * padded..(d + 1) * padded],
            &hp[d * padded..(d + 1) * padded],
        );
        accumulate_row(acc, m, h, xv as f32);
    }
}

/// [`exp_in_place`] compiled for AVX2 and FMA.
///
/// # Safety
/// The CPU must support AVX2 and FMA (checked by the caller).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_avx2(v: &mut [f64]) {
    exp_in_place(v);
}

/// Scratch of [`GmmScorer::score_all_with`].
#[derive(Clone, Debug, Default)]
pub struct GmmScratch {
    acc: Vec<f32>,
    values: Vec<f64>,
}

impl GmmScorer {
    /// Prepares `mixtures` (all of the same dimension) for scoring.
    pub fn new(mixtures: &[DiagonalGmm]) -> Self {
        let dims = mixtures.first().map_or(0, DiagonalGmm::dims);
        let mut ranges = Vec::new();
        let mut constants = Vec::new();
        let mut comps: Vec<(&Vec<f64>, &Vec<f64>)> = Vec::new();
        for g in mixtures {
            let start = constants.len();
            for ((w, m), v) in g.weights.iter().zip(&g.means).zip(&g.variances) {
                let log_det: f64 = v.iter().map(|x| LN_2PI + x.ln()).sum();
                constants.push(w.ln() - 0.5 * log_det);
                comps.push((m, v));
            }
            ranges.push((start, constants.len()));
        }
        let padded = comps.len().div_ceil(LANES) * LANES;
        let mut means = vec![0.0f32; dims * padded];
        let mut half_precisions = vec![0.0f32; dims * padded];
        for (k, (m, v)) in comps.iter().enumerate() {
            for d in 0..dims {
                means[d * padded + k] = m[d] as f32;
                half_precisions[d * padded + k] = (0.5 / v[d]) as f32;
            }
        }
        #[cfg(target_arch = "x86_64")]
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        GmmScorer {
            dims,
            padded,
            ranges,
            constants,
            means,
            half_precisions,
            avx2,
        }
    }

    /// Number of mixtures.
    pub fn mixtures(&self) -> usize {
        self.ranges.len()
    }

    /// ln p(x | mixture i) for every mixture, into `out`, with reusable scratch.
    pub fn score_all_with(&self, x: &[f64], scratch: &mut GmmScratch, out: &mut [f64]) {
        let p = self.padded;
        scratch.acc.clear();
        scratch.acc.resize(p, 0.0);
        let acc = &mut scratch.acc[..];
        let x = &x[..self.dims.min(x.len())];
        #[cfg(target_arch = "x86_64")]
        {
            if self.avx2 {
                // SAFETY: `avx2` is set only when the CPU reports AVX2 and FMA.
                unsafe { accumulate_rows_avx2(acc, &self.means, &self.half_precisions, x, p) };
            } else {
                accumulate_rows_portable(acc, &self.means, &self.half_precisions, x, p);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        accumulate_rows_portable(acc, &self.means, &self.half_precisions, x, p);
        // Component log-densities, then each minus its mixture's best, exponentiated together.
        scratch.values.clear();
        scratch.values.extend(
            self.constants
                .iter()
                .zip(acc.iter())
                .map(|(c, a)| c - f64::from(*a)),
        );
        let values = &mut scratch.values[..];
        for (o, &(a, b)) in out.iter_mut().zip(&self.ranges) {
            let best = values[a..b]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            *o = best;
            for v in &mut values[a..b] {
                *v -= best;
            }
        }
        #[cfg(target_arch = "x86_64")]
        {
            if self.avx2 {
                // SAFETY: `avx2` is set only when the CPU reports AVX2 and FMA.
                unsafe { exp_avx2(values) };
            } else {
                exp_in_place(values);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        exp_in_place(values);
        for (o, &(a, b)) in out.iter_mut().zip(&self.ranges) {
            if o.is_finite() {
                *o += fast_ln(values[a..b].iter().sum::<f64>());
            }
        }
    }

    /// ln p(x | mixture i) for every mixture, into `out`.
    pub fn score_all(&self, x: &[f64], out: &mut [f64]) {
        self.score_all_with(x, &mut GmmScratch::default(), out);
    }

    /// ln p(x | mixture `i`) (scores every mixture; for one-off use).
    pub fn score_one(&self, i: usize, x: &[f64]) -> f64 {
        let mut out = vec![0.0; self.mixtures()];
        self.score_all(x, &mut out);
        out[i]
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
        let mut scratch = GmmScratch::default();
        for i in 0..n {
            scorer.score_all_with(row(i), &mut scratch, &mut terms);
            let best = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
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
    fn fast_exp_and_ln_match_libm() {
        let mut x = -60.0;
        while x <= 0.0 {
            let (a, b) = (fast_exp(x), x.exp());
            assert!((a - b).abs() <= 1e-10 * b, "exp({x}): {a} vs {b}");
            x += 0.0137;
        }
        assert_eq!(fast_exp(-800.0), 0.0);
        for x in [
            1e-300,
            1e-5,
            0.3,
            0.7,
            std::f64::consts::FRAC_1_SQRT_2,
            1.0,
            std::f64::consts::SQRT_2,
            1.5,
            2.0,
            3.7,
            64.0,
            1e9,
            1e300,
        ] {
            let (a, b) = (fast_ln(x), f64::ln(x));
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "ln({x}): {a} vs {b}"
            );
        }
    }

    #[test]
    fn vector_exp_matches_libm() {
        let mut xs: Vec<f64> = (0..8000).map(|i| -(i as f64) * 0.0917).collect();
        xs.push(-1e6);
        let want: Vec<f64> = xs.iter().map(|x| x.max(-700.0).exp()).collect();
        exp_in_place(&mut xs);
        for (a, b) in xs.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
        }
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
        // Single-precision quadratic forms: agreement to ~1e-6 relative.
        assert!((g.log_likelihood(&x) - density.ln()).abs() < 1e-5);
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
