//! A small multilayer perceptron that estimates phone posteriors from stacked frames — the
//! "hybrid" approach of connectionist speech recognition (Bourlard & Morgan 1994): one hidden
//! layer, softmax outputs, trained by minibatch gradient descent with momentum on the
//! cross-entropy of the aligned labels. Divided by the phone priors, its posteriors act as
//! scaled likelihoods for the decoder.

use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// Network weights (row-major, single precision: the output needs no more).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Mlp {
    /// Inputs.
    pub inputs: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Outputs.
    pub outputs: usize,
    /// Input standardisation: subtract.
    pub input_mean: Vec<f32>,
    /// Input standardisation: then multiply.
    pub input_scale: Vec<f32>,
    /// Hidden weights, `hidden × inputs`.
    pub w1: Vec<f32>,
    /// Hidden biases.
    pub b1: Vec<f32>,
    /// Output weights, `outputs × hidden`.
    pub w2: Vec<f32>,
    /// Output biases.
    pub b2: Vec<f32>,
}

/// Scratch for [`Mlp::forward`].
#[derive(Clone, Debug, Default)]
pub struct MlpScratch {
    x: Vec<f32>,
    h: Vec<f32>,
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    // Eight partial sums let the compiler vectorise.
    let mut acc = [0.0f32; 8];
    let chunks = a.len() / 8;
    for c in 0..chunks {
        for k in 0..8 {
            acc[k] += a[c * 8 + k] * b[c * 8 + k];
        }
    }
    let mut s: f32 = acc.iter().sum();
    for i in chunks * 8..a.len() {
        s += a[i] * b[i];
    }
    s
}

impl Mlp {
    /// Checks the shapes.
    pub fn validate(&self) -> Result<(), String> {
        let ok = self.inputs > 0
            && self.hidden > 0
            && self.outputs > 1
            && self.input_mean.len() == self.inputs
            && self.input_scale.len() == self.inputs
            && self.w1.len() == self.hidden * self.inputs
            && self.b1.len() == self.hidden
            && self.w2.len() == self.outputs * self.hidden
            && self.b2.len() == self.outputs;
        if !ok {
            return Err("network weights do not match its sizes".into());
        }
        let finite = self
            .input_mean
            .iter()
            .chain(&self.input_scale)
            .chain(&self.w1)
            .chain(&self.b1)
            .chain(&self.w2)
            .chain(&self.b2)
            .all(|v| v.is_finite());
        if !finite {
            return Err("network has non-finite weights".into());
        }
        Ok(())
    }

    /// Log-posteriors (log-softmax of the outputs) of one input vector, into `out`.
    pub fn forward(&self, input: &[f64], scratch: &mut MlpScratch, out: &mut [f64]) {
        scratch.x.clear();
        scratch.x.extend(
            input
                .iter()
                .zip(&self.input_mean)
                .zip(&self.input_scale)
                .map(|((v, m), s)| (*v as f32 - m) * s),
        );
        scratch.h.resize(self.hidden, 0.0);
        for (j, h) in scratch.h.iter_mut().enumerate() {
            let z = self.b1[j] + dot(&self.w1[j * self.inputs..(j + 1) * self.inputs], &scratch.x);
            *h = z.max(0.0);
        }
        let mut best = f32::NEG_INFINITY;
        let mut z = vec![0.0f32; 0];
        z.reserve(self.outputs);
        for k in 0..self.outputs {
            let v = self.b2[k] + dot(&self.w2[k * self.hidden..(k + 1) * self.hidden], &scratch.h);
            best = best.max(v);
            z.push(v);
        }
        let norm = best + z.iter().map(|v| (v - best).exp()).sum::<f32>().ln();
        for (o, v) in out.iter_mut().zip(&z) {
            *o = f64::from(v - norm);
        }
    }
}

/// Settings of [`train_mlp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MlpTraining {
    /// Hidden units.
    pub hidden: usize,
    /// Passes over the data.
    pub epochs: usize,
    /// Examples per gradient step.
    pub batch: usize,
    /// Initial learning rate (halved over the last half of the epochs).
    pub learning_rate: f32,
    /// Momentum.
    pub momentum: f32,
    /// L2 weight decay.
    pub weight_decay: f32,
    /// Seed of the initial weights and the shuffles.
    pub seed: u64,
}

impl Default for MlpTraining {
    fn default() -> Self {
        MlpTraining {
            hidden: 96,
            epochs: 12,
            batch: 32,
            learning_rate: 0.05,
            momentum: 0.9,
            weight_decay: 1e-4,
            seed: 1,
        }
    }
}

/// Trains a network on `rows` (row-major, `inputs` wide) with labels in `0..outputs`.
pub fn train_mlp(
    rows: &[f64],
    inputs: usize,
    labels: &[usize],
    outputs: usize,
    s: &MlpTraining,
) -> Mlp {
    let n = labels.len();
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(s.seed);
    // Standardise inputs.
    let mut mean = vec![0.0f64; inputs];
    let mut var = vec![0.0f64; inputs];
    for r in rows.chunks_exact(inputs) {
        for (m, v) in mean.iter_mut().zip(r) {
            *m += v / n as f64;
        }
    }
    for r in rows.chunks_exact(inputs) {
        for ((q, v), m) in var.iter_mut().zip(r).zip(&mean) {
            *q += (v - m) * (v - m) / n as f64;
        }
    }
    let input_mean: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
    let input_scale: Vec<f32> = var
        .iter()
        .map(|&v| (1.0 / v.sqrt().max(1e-6)) as f32)
        .collect();
    let x: Vec<f32> = rows
        .chunks_exact(inputs)
        .flat_map(|r| {
            r.iter()
                .zip(&input_mean)
                .zip(&input_scale)
                .map(|((v, m), sc)| (*v as f32 - m) * sc)
                .collect::<Vec<f32>>()
        })
        .collect();
    let h = s.hidden;
    let mut uniform = |fan_in: usize| {
        let a = (6.0 / fan_in as f64).sqrt();
        (a * (2.0 * rng.random::<f64>() - 1.0)) as f32
    };
    let mut net = Mlp {
        inputs,
        hidden: h,
        outputs,
        input_mean,
        input_scale,
        w1: (0..h * inputs).map(|_| uniform(inputs)).collect(),
        b1: vec![0.0; h],
        w2: (0..outputs * h).map(|_| uniform(h) * 0.5).collect(),
        b2: vec![0.0; outputs],
    };
    let mut v_w1 = vec![0.0f32; net.w1.len()];
    let mut v_b1 = vec![0.0f32; h];
    let mut v_w2 = vec![0.0f32; net.w2.len()];
    let mut v_b2 = vec![0.0f32; outputs];
    let mut g_w1 = vec![0.0f32; net.w1.len()];
    let mut g_b1 = vec![0.0f32; h];
    let mut g_w2 = vec![0.0f32; net.w2.len()];
    let mut g_b2 = vec![0.0f32; outputs];
    let mut hid = vec![0.0f32; h];
    let mut out = vec![0.0f32; outputs];
    let mut dh = vec![0.0f32; h];
    let mut order: Vec<usize> = (0..n).collect();
    for epoch in 0..s.epochs {
        // Fisher–Yates with the seeded generator.
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        let half = s.epochs / 2;
        let lr = if epoch < half {
            s.learning_rate
        } else {
            s.learning_rate * 0.5f32.powi((epoch - half + 1) as i32)
        };
        for batch in order.chunks(s.batch) {
            g_w1.fill(0.0);
            g_b1.fill(0.0);
            g_w2.fill(0.0);
            g_b2.fill(0.0);
            for &i in batch {
                let xi = &x[i * inputs..(i + 1) * inputs];
                for j in 0..h {
                    hid[j] = (net.b1[j] + dot(&net.w1[j * inputs..(j + 1) * inputs], xi)).max(0.0);
                }
                let mut best = f32::NEG_INFINITY;
                for k in 0..outputs {
                    out[k] = net.b2[k] + dot(&net.w2[k * h..(k + 1) * h], &hid);
                    best = best.max(out[k]);
                }
                let total: f32 = out.iter().map(|v| (v - best).exp()).sum();
                // dL/dz = softmax − one-hot.
                for k in 0..outputs {
                    out[k] = (out[k] - best).exp() / total;
                }
                out[labels[i]] -= 1.0;
                dh.fill(0.0);
                for k in 0..outputs {
                    let d = out[k];
                    g_b2[k] += d;
                    let row = &mut g_w2[k * h..(k + 1) * h];
                    let wrow = &net.w2[k * h..(k + 1) * h];
                    for j in 0..h {
                        row[j] += d * hid[j];
                        dh[j] += d * wrow[j];
                    }
                }
                for j in 0..h {
                    if hid[j] <= 0.0 {
                        continue;
                    }
                    let d = dh[j];
                    g_b1[j] += d;
                    let row = &mut g_w1[j * inputs..(j + 1) * inputs];
                    for (g, xv) in row.iter_mut().zip(xi) {
                        *g += d * xv;
                    }
                }
            }
            let scale = 1.0 / batch.len() as f32;
            let step = |w: &mut [f32], v: &mut [f32], g: &[f32], decay: f32| {
                for ((wi, vi), gi) in w.iter_mut().zip(v.iter_mut()).zip(g) {
                    *vi = s.momentum * *vi - lr * (gi * scale + decay * *wi);
                    *wi += *vi;
                }
            };
            step(&mut net.w1, &mut v_w1, &g_w1, s.weight_decay);
            step(&mut net.b1, &mut v_b1, &g_b1, 0.0);
            step(&mut net.w2, &mut v_w2, &g_w2, s.weight_decay);
            step(&mut net.b2, &mut v_b2, &g_b2, 0.0);
        }
    }
    net
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_a_problem_no_linear_rule_solves() {
        // XOR-like: class = sign(x) == sign(y), on noisy points.
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(4);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for _ in 0..4000 {
            let (a, b) = (
                2.0 * rng.random::<f64>() - 1.0,
                2.0 * rng.random::<f64>() - 1.0,
            );
            rows.extend([a, b]);
            labels.push(usize::from((a > 0.0) == (b > 0.0)));
        }
        let net = train_mlp(
            &rows,
            2,
            &labels,
            2,
            &MlpTraining {
                hidden: 16,
                epochs: 20,
                ..MlpTraining::default()
            },
        );
        assert!(net.validate().is_ok());
        let mut scratch = MlpScratch::default();
        let mut out = [0.0; 2];
        let mut correct = 0;
        for (r, &l) in rows.chunks_exact(2).zip(&labels) {
            net.forward(r, &mut scratch, &mut out);
            let total: f64 = out.iter().map(|v| v.exp()).sum();
            assert!((total - 1.0).abs() < 1e-4);
            correct += usize::from(usize::from(out[1] > out[0]) == l);
        }
        assert!(correct as f64 / labels.len() as f64 > 0.95, "{correct}");
    }
}
