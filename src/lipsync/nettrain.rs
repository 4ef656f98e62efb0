//! Training the network classifier ([`super::net`]) by minibatch gradient descent on the
//! frames' cross-entropy against their phone labels plus that against their mouth shapes
//! ([`NetTraining::shape_loss`]), with Adam and decoupled weight decay (Kingma & Ba 2015;
//! Loshchilov & Hutter 2019) and a cosine learning-rate schedule.
//!
//! Reproducible bit for bit from a seed: the generator is SplitMix64 (Steele, Lea & Flood
//! 2014), initial weights are Irwin–Hall sums of its uniforms (no libm), the frames are taken in
//! chunks of consecutive frames in a seeded shuffle, every gradient is summed in a fixed order
//! on one thread (the crate's GEMM keeps the order inside the products), and the only
//! transcendental calls in the updates are the softmax's `exp` and the Adam `sqrt` (correctly
//! rounded; `ln` only reports the loss, and `powf` sets the frame weights once when
//! [`NetTraining::shape_balance`] is not 0).

use super::classes::Shape;
use super::envelope::EnvelopeConfig;
use super::gemm::{gemm_acc, gemm_at_acc};
use super::net::{NetDecoder, NetLayer, Network};
use super::phones::{PHONE_COUNT, phone_shape};
use crate::error::{Error, Result};

/// SplitMix64: a tiny, fast, well-mixed 64-bit generator whose sequence is fixed forever.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in 0..n (n > 0), by the multiply-shift method.
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }

    /// Approximately standard normal: the Irwin–Hall sum of twelve uniforms, minus six.
    pub fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}

/// One hidden layer of [`NetTraining`].
#[derive(Clone, Debug, PartialEq)]
pub struct HiddenLayer {
    /// Splice offsets in the input's rows, ascending.
    pub offsets: Vec<i32>,
    /// Outputs.
    pub width: usize,
    /// Input rows per output row (2: frame subsampling).
    pub stride: usize,
}

impl HiddenLayer {
    /// A layer of `width` over `offsets` with stride `stride`.
    pub fn new(offsets: &[i32], width: usize, stride: usize) -> Self {
        HiddenLayer {
            offsets: offsets.to_vec(),
            width,
            stride,
        }
    }
}

/// Settings of `train_network`.
#[derive(Clone, Debug, PartialEq)]
pub struct NetTraining {
    /// Hidden layers. A linear phone layer (offset 0, stride 1) follows.
    pub hidden: Vec<HiddenLayer>,
    /// Passes over the training frames.
    pub epochs: usize,
    /// Consecutive frames spanned by a training chunk.
    pub chunk_frames: usize,
    /// Chunks per minibatch.
    pub batch_chunks: usize,
    /// Peak learning rate (Adam).
    pub learning_rate: f64,
    /// Learning rate at the end, as a fraction of the peak (cosine decay).
    pub final_learning_rate: f64,
    /// Steps of linear warm-up.
    pub warmup_steps: usize,
    /// Decoupled weight decay per step, times the learning rate.
    pub weight_decay: f64,
    /// Seed of initial weights and frame order.
    pub seed: u64,
    /// Weight λ of the mouth-shape cross-entropy added to the phone one: −ln Σ q_p over the
    /// phones p of the labelled phone's shape (as the scorer maps phones to shapes). The
    /// phone loss alone counts a phone taken for another of the same shape (d for t) as wrong
    /// as one taken for a different shape (d for m); the decoder and the scorer see only
    /// shapes.
    pub shape_loss: f64,
    /// Exponent β of the frames' loss weights: a frame of shape S weighs P(S)^−β (the share
    /// of S among the training frames), scaled so the mean weight is 1. 0: every frame alike.
    pub shape_balance: f64,
}

impl Default for NetTraining {
    fn default() -> Self {
        NetTraining {
            // ±10 frames (±100 ms at 100 frames/s): the first layer spans ±2 frames and
            // computes every other one; the next two see ±1 and ±3 of its outputs.
            hidden: vec![
                HiddenLayer::new(&[-2, -1, 0, 1, 2], 96, 2),
                HiddenLayer::new(&[-1, 0, 1], 96, 1),
                HiddenLayer::new(&[-3, 0, 3], 96, 1),
            ],
            epochs: 12,
            chunk_frames: 64,
            batch_chunks: 8,
            learning_rate: 2e-3,
            final_learning_rate: 0.02,
            warmup_steps: 200,
            weight_decay: 1e-4,
            seed: 1,
            shape_loss: 1.0,
            shape_balance: 0.0,
        }
    }
}

/// Label of a frame that is not trained on (a phone outside the set, e.g. spoken noise).
pub const IGNORE: u8 = u8::MAX;

/// One training utterance: its envelope features (`frames × dims`, utterance mean taken out,
/// not yet standardised) and the phone index of each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct NetSequence {
    /// Features, row-major.
    pub features: Vec<f32>,
    /// Phone per frame ([`IGNORE`] for none).
    pub labels: Vec<u8>,
}

/// Gradients (or Adam moments) of one layer.
#[derive(Clone, Debug)]
struct LayerState {
    w: Vec<f32>,
    b: Vec<f32>,
}

impl LayerState {
    fn zeros(l: &NetLayer) -> Self {
        LayerState {
            w: vec![0.0; l.weights.len()],
            b: vec![0.0; l.bias.len()],
        }
    }
    fn clear(&mut self) {
        self.w.fill(0.0);
        self.b.fill(0.0);
    }
}

/// Mean and 1 / standard deviation of every feature over all frames (in frame order).
fn input_normalisation(seqs: &[NetSequence], dims: usize) -> (Vec<f32>, Vec<f32>) {
    let mut sum = vec![0.0f64; dims];
    let mut sq = vec![0.0f64; dims];
    let mut n = 0usize;
    for s in seqs {
        for row in s.features.chunks_exact(dims) {
            for (j, &v) in row.iter().enumerate() {
                sum[j] += f64::from(v);
                sq[j] += f64::from(v) * f64::from(v);
            }
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
    let scale = sq
        .iter()
        .zip(&mean)
        .map(|(q, m)| {
            let var = (q / n - m * m).max(1e-8);
            (1.0 / var.sqrt()) as f32
        })
        .collect();
    (mean.iter().map(|&m| m as f32).collect(), scale)
}

/// A chunk: sequence, first output frame, output frames (`stride` apart).
type Chunk = (usize, usize, usize);

/// Working buffers of one chunk's pass.
#[derive(Default)]
struct Buffers {
    acts: Vec<Vec<f32>>,
    d: Vec<f32>,
    d_prev: Vec<f32>,
}

/// What a chunk's pass minimises: the phone cross-entropy of each labelled frame, times its
/// phone's weight, plus `shape_loss` times the shape cross-entropy ([`NetTraining::shape_loss`],
/// [`NetTraining::shape_balance`]).
struct Objective {
    phone_weight: [f32; PHONE_COUNT],
    shape_of: [u8; PHONE_COUNT],
    shape_loss: f32,
}

impl Objective {
    /// The phone cross-entropy alone, every frame alike.
    #[cfg(test)]
    fn phones() -> Self {
        let config = NetTraining {
            shape_loss: 0.0,
            shape_balance: 0.0,
            ..NetTraining::default()
        };
        Objective::new(&[], &config)
    }

    /// The objective `config` asks for on the labelled frames of `seqs`.
    fn new(seqs: &[NetSequence], config: &NetTraining) -> Self {
        let shape_of: [u8; PHONE_COUNT] = std::array::from_fn(|p| phone_shape(p).index() as u8);
        let mut phone_weight = [1.0f32; PHONE_COUNT];
        if config.shape_balance != 0.0 {
            let phone_frames = phone_frames(seqs);
            let mut shape_frames = [0.0f64; Shape::ALL.len()];
            for (p, &n) in phone_frames.iter().enumerate() {
                shape_frames[shape_of[p] as usize] += n;
            }
            let total: f64 = phone_frames.iter().sum::<f64>().max(1.0);
            let w: Vec<f64> = (0..PHONE_COUNT)
                .map(|p| {
                    (shape_frames[shape_of[p] as usize].max(1.0) / total)
                        .powf(-config.shape_balance)
                })
                .collect();
            let mean = w.iter().zip(&phone_frames).map(|(w, n)| w * n).sum::<f64>() / total;
            for (o, w) in phone_weight.iter_mut().zip(&w) {
                *o = (w / mean) as f32;
            }
        }
        Objective {
            phone_weight,
            shape_of,
            shape_loss: config.shape_loss as f32,
        }
    }
}

/// Trains a network on `seqs` (features made with `features`, whose training mean of the mel
/// bands is `band_prior`).
#[cfg(test)]
pub fn train_network(
    seqs: &[NetSequence],
    features: &EnvelopeConfig,
    band_prior: &[f64],
    config: &NetTraining,
    decoder: NetDecoder,
) -> Result<Network> {
    train_network_with(seqs, features, band_prior, config, decoder, |_, _| {})
}

/// [`train_network`], calling `progress(epoch, mean loss)` after each epoch.
pub fn train_network_with(
    seqs: &[NetSequence],
    features: &EnvelopeConfig,
    band_prior: &[f64],
    config: &NetTraining,
    decoder: NetDecoder,
    progress: impl FnMut(usize, f64),
) -> Result<Network> {
    let mut rng = SplitMix64(config.seed ^ 0x6c70_766f_785f_6e6e);
    let mut net = init_network(seqs, features, band_prior, config, decoder, &mut rng)?;
    fit(
        &mut net,
        seqs,
        config,
        &Fitting::default(),
        &mut rng,
        progress,
    )?;
    Ok(net)
}

/// Phone priors of the labelled frames of `seqs` (add-one, so none is zero).
pub fn phone_priors(seqs: &[NetSequence]) -> Vec<f64> {
    let counts = phone_frames(seqs).map(|n| n + 1.0);
    let total: f64 = counts.iter().sum();
    counts.iter().map(|c| c / total).collect()
}

/// How many labelled frames of `seqs` each phone has.
fn phone_frames(seqs: &[NetSequence]) -> [f64; PHONE_COUNT] {
    let mut counts = [0.0f64; PHONE_COUNT];
    for s in seqs {
        for &l in &s.labels {
            if l != IGNORE {
                counts[l as usize] += 1.0;
            }
        }
    }
    counts
}

/// A new network for `seqs`: the input normalisation and phone priors of its frames, and
/// He-initialised layers (Gaussian weights of variance 2 / fan-in, 1 / fan-in for the linear
/// output; He et al. 2015).
fn init_network(
    seqs: &[NetSequence],
    features: &EnvelopeConfig,
    band_prior: &[f64],
    config: &NetTraining,
    decoder: NetDecoder,
    rng: &mut SplitMix64,
) -> Result<Network> {
    let dims = features.dims();
    check_data(seqs, dims, config)?;
    let (input_mean, input_scale) = input_normalisation(seqs, dims);
    let mut layers = Vec::new();
    let mut width = dims;
    let specs: Vec<(Vec<i32>, usize, usize, bool)> = config
        .hidden
        .iter()
        .map(|h| (h.offsets.clone(), h.width, h.stride, true))
        .chain(std::iter::once((vec![0], PHONE_COUNT, 1, false)))
        .collect();
    for (offsets, outputs, stride, relu) in specs {
        let fan_in = (offsets.len() * width) as f64;
        let std = if relu {
            (2.0 / fan_in).sqrt()
        } else {
            (1.0 / fan_in).sqrt()
        };
        let weights = (0..offsets.len() * width * outputs)
            .map(|_| (rng.normal() * std) as f32)
            .collect();
        layers.push(NetLayer {
            offsets,
            stride,
            inputs: width,
            outputs,
            relu,
            weights,
            bias: vec![0.0; outputs],
        });
        width = outputs;
    }
    Ok(Network {
        features: *features,
        band_prior: band_prior.to_vec(),
        input_mean,
        input_scale,
        layers,
        phone_prior: phone_priors(seqs),
        decoder,
    })
}

fn check_data(seqs: &[NetSequence], dims: usize, config: &NetTraining) -> Result<()> {
    let frames: usize = seqs.iter().map(|s| s.labels.len()).sum();
    if frames == 0 {
        return Err(Error::invalid(
            "training data",
            0,
            "expected labelled frames to train the network on",
        ));
    }
    if config.chunk_frames == 0 || config.batch_chunks == 0 {
        return Err(Error::invalid(
            "network training",
            0,
            "empty chunks or batches",
        ));
    }
    for s in seqs {
        assert_eq!(s.features.len(), s.labels.len() * dims, "features × labels");
    }
    Ok(())
}

/// What [`fit`] may change: the layers from `first_layer` on (earlier ones stay fixed), each
/// weight decayed towards `anchor`'s (its initial value) instead of towards zero when given.
#[derive(Clone, Debug, Default)]
pub struct Fitting {
    /// The first layer trained.
    pub first_layer: usize,
    /// The weights the decay pulls towards (the network being adapted), if any.
    pub anchor: Option<Network>,
}

/// Trains `net` on `seqs` for `config.epochs` passes (its normalisation is kept).
pub fn fit(
    net: &mut Network,
    seqs: &[NetSequence],
    config: &NetTraining,
    fitting: &Fitting,
    rng: &mut SplitMix64,
    mut progress: impl FnMut(usize, f64),
) -> Result<()> {
    let dims = net.features.dims();
    check_data(seqs, dims, config)?;
    // Standardised copies of the features.
    let standard: Vec<Vec<f32>> = seqs
        .iter()
        .map(|s| {
            let mut f = s.features.clone();
            net.standardise(&mut f);
            f
        })
        .collect();
    let (left, right) = net.context();
    let stride = net.stride();
    let mut grads: Vec<LayerState> = net.layers.iter().map(LayerState::zeros).collect();
    let mut m1: Vec<LayerState> = net.layers.iter().map(LayerState::zeros).collect();
    let mut m2: Vec<LayerState> = net.layers.iter().map(LayerState::zeros).collect();
    let mut transposed: Vec<Vec<f32>> = net
        .layers
        .iter()
        .map(|l| vec![0.0; l.weights.len()])
        .collect();
    let per_chunk = (config.chunk_frames / stride).max(1);
    let steps_per_epoch = seqs
        .iter()
        .map(|s| s.labels.len().div_ceil(stride).div_ceil(per_chunk) + 1)
        .sum::<usize>()
        .div_ceil(config.batch_chunks);
    let total_steps = (steps_per_epoch * config.epochs).max(1);
    let mut step = 0usize;
    let mut bufs = Buffers::default();
    let objective = Objective::new(seqs, config);
    let mut input = Vec::new();
    let mut labels = Vec::new();
    let (beta1, beta2, eps) = (0.9f64, 0.999f64, 1e-8f32);
    let (mut pow1, mut pow2) = (1.0f64, 1.0f64);
    for epoch in 0..config.epochs {
        // Chunks of output frames (every `stride`-th frame from a random first one, in runs
        // from a random phase), in a random order.
        let mut chunks: Vec<Chunk> = Vec::new();
        for (s, seq) in seqs.iter().enumerate() {
            let n = seq.labels.len();
            let u = rng.below(stride);
            let outputs = if n > u { (n - 1 - u) / stride + 1 } else { 0 };
            let phase = rng.below(per_chunk);
            let mut j = 0;
            if phase > 0 && outputs > 0 {
                chunks.push((s, u, phase.min(outputs)));
                j = phase;
            }
            while j < outputs {
                chunks.push((s, u + stride * j, per_chunk.min(outputs - j)));
                j += per_chunk;
            }
        }
        rng.shuffle(&mut chunks);
        let label_at = |s: usize, a: usize, j: usize| seqs[s].labels[a + stride * j];
        let (mut loss_sum, mut loss_frames) = (0.0f64, 0usize);
        for batch in chunks.chunks(config.batch_chunks) {
            let labelled: usize = batch
                .iter()
                .map(|&(s, a, m)| (0..m).filter(|&j| label_at(s, a, j) != IGNORE).count())
                .sum();
            if labelled == 0 {
                continue;
            }
            for (l, t) in net.layers.iter().zip(transposed.iter_mut()) {
                transpose_offsets(l, t);
            }
            for g in &mut grads {
                g.clear();
            }
            let scale = 1.0 / labelled as f32;
            for &(s, a, m) in batch {
                let span = stride * (m - 1) + 1;
                gather(&standard[s], dims, a, span, left, right, &mut input);
                labels.clear();
                labels.extend((0..m).map(|j| label_at(s, a, j)));
                loss_sum += chunk_pass(
                    net,
                    &transposed,
                    ChunkData {
                        input: &input,
                        labels: &labels,
                    },
                    &objective,
                    scale,
                    &mut grads,
                    &mut bufs,
                );
            }
            loss_frames += labelled;
            // Adam with bias correction and decoupled weight decay.
            step += 1;
            pow1 *= beta1;
            pow2 *= beta2;
            let lr = learning_rate(config, step, total_steps);
            let c1 = (1.0 / (1.0 - pow1)) as f32;
            let c2 = (1.0 / (1.0 - pow2)) as f32;
            let (b1, b2) = (beta1 as f32, beta2 as f32);
            let lr32 = lr as f32;
            let decay = (lr * config.weight_decay) as f32;
            for (i, (((layer, g), m), v)) in net
                .layers
                .iter_mut()
                .zip(&grads)
                .zip(&mut m1)
                .zip(&mut m2)
                .enumerate()
            {
                if i < fitting.first_layer {
                    continue;
                }
                let anchor = fitting.anchor.as_ref().map(|a| &a.layers[i]);
                adam(
                    &mut layer.weights,
                    &g.w,
                    &mut m.w,
                    &mut v.w,
                    anchor.map(|a| &a.weights[..]),
                    (b1, b2, c1, c2, lr32, eps, decay),
                );
                adam(
                    &mut layer.bias,
                    &g.b,
                    &mut m.b,
                    &mut v.b,
                    anchor.map(|a| &a.bias[..]),
                    (
                        b1,
                        b2,
                        c1,
                        c2,
                        lr32,
                        eps,
                        if anchor.is_some() { decay } else { 0.0 },
                    ),
                );
            }
        }
        progress(epoch, loss_sum / loss_frames.max(1) as f64);
    }
    net.validate().map_err(|reason| Error::Parse {
        path: "<trained network>".into(),
        reason,
    })
}

/// The learning rate at `step` of `total`: linear warm-up, then cosine decay from the peak to
/// `final_learning_rate` × peak.
fn learning_rate(config: &NetTraining, step: usize, total: usize) -> f64 {
    let warm = if config.warmup_steps == 0 {
        1.0
    } else {
        (step as f64 / config.warmup_steps as f64).min(1.0)
    };
    let progress = (step as f64 / total as f64).min(1.0);
    let f = config.final_learning_rate;
    let cosine = 0.5 * (1.0 + (std::f64::consts::PI * progress).cos());
    config.learning_rate * warm * (f + (1.0 - f) * cosine)
}

/// One Adam step over a parameter block: (β1, β2, 1/(1−β1^t), 1/(1−β2^t), lr, ε, decay),
/// the decay pulling towards `anchor` (else zero).
#[inline]
fn adam(
    w: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    anchor: Option<&[f32]>,
    (b1, b2, c1, c2, lr, eps, decay): (f32, f32, f32, f32, f32, f32, f32),
) {
    for i in 0..w.len() {
        m[i] = b1 * m[i] + (1.0 - b1) * g[i];
        v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
        let mh = m[i] * c1;
        let vh = v[i] * c2;
        let towards = anchor.map_or(0.0, |a| a[i]);
        w[i] -= lr * mh / (vh.sqrt() + eps) + decay * (w[i] - towards);
    }
}

/// Each offset's weight block transposed (`outputs × inputs`), for the input gradients.
fn transpose_offsets(l: &NetLayer, out: &mut [f32]) {
    let (k, n) = (l.inputs, l.outputs);
    for o in 0..l.offsets.len() {
        let w = &l.weights[o * k * n..(o + 1) * k * n];
        let t = &mut out[o * k * n..(o + 1) * k * n];
        for i in 0..k {
            for j in 0..n {
                t[j * k + i] = w[i * n + j];
            }
        }
    }
}

/// The rows `a − left .. a + len + right` of a sequence's features (clamped into it) into
/// `out`.
fn gather(
    features: &[f32],
    dims: usize,
    a: usize,
    len: usize,
    left: usize,
    right: usize,
    out: &mut Vec<f32>,
) {
    let n = features.len() / dims;
    out.clear();
    for t in a as isize - left as isize..(a + len + right) as isize {
        let t = t.clamp(0, n as isize - 1) as usize;
        out.extend_from_slice(&features[t * dims..(t + 1) * dims]);
    }
}

/// One chunk: the standardised input rows its outputs read ([`gather`]) and the label of each
/// output frame.
struct ChunkData<'a> {
    input: &'a [f32],
    labels: &'a [u8],
}

/// Forward and backward through one chunk; adds its gradients (scaled by `scale`) into
/// `grads` and returns its summed loss.
fn chunk_pass(
    net: &Network,
    transposed: &[Vec<f32>],
    chunk: ChunkData,
    objective: &Objective,
    scale: f32,
    grads: &mut [LayerState],
    bufs: &mut Buffers,
) -> f64 {
    let ChunkData { input, labels } = chunk;
    let layers = &net.layers;
    let dims = net.features.dims();
    let nl = layers.len();
    bufs.acts.resize(nl + 1, Vec::new());
    bufs.acts[0].clear();
    bufs.acts[0].extend_from_slice(input);
    let mut rows = vec![input.len() / dims];
    for (i, layer) in layers.iter().enumerate() {
        let out_rows = layer.rows_out(rows[i]);
        let (done, rest) = bufs.acts.split_at_mut(i + 1);
        rest[0].resize(out_rows * layer.outputs, 0.0);
        layer.forward(&done[i], out_rows, &mut rest[0]);
        rows.push(out_rows);
    }
    debug_assert_eq!(rows[nl], labels.len());
    // Softmax cross-entropy at the output: q = softmax(z), the loss w_y (−ln q_y − λ ln Q_S)
    // with Q_S = Σ_{p ∈ S} q_p over the phones of y's shape S, whose gradient is
    // w_y ((1 + λ) q_p − [p = y] − λ [p ∈ S] q_p / Q_S).
    let logits = &bufs.acts[nl];
    let d = &mut bufs.d;
    d.clear();
    d.resize(logits.len(), 0.0);
    let mut loss = 0.0f64;
    for (t, &y) in labels.iter().enumerate() {
        if y == IGNORE {
            continue;
        }
        let row = &logits[t * PHONE_COUNT..(t + 1) * PHONE_COUNT];
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let dr = &mut d[t * PHONE_COUNT..(t + 1) * PHONE_COUNT];
        let mut sum = 0.0f32;
        for (o, &x) in dr.iter_mut().zip(row) {
            *o = (x - max).exp();
            sum += *o;
        }
        let inv = 1.0 / sum;
        let weight = objective.phone_weight[y as usize];
        let scale = scale * weight;
        let phone_loss = f64::from(((row[y as usize] - max) - sum.ln()).min(0.0));
        let lambda = objective.shape_loss;
        if lambda == 0.0 {
            loss -= f64::from(weight) * phone_loss;
            for o in dr.iter_mut() {
                *o *= inv * scale;
            }
        } else {
            let shape = objective.shape_of[y as usize];
            let mut in_shape = 0.0f32;
            for (o, &s) in dr.iter().zip(&objective.shape_of) {
                if s == shape {
                    in_shape += *o;
                }
            }
            // Q_S = in_shape / sum ≥ q_y > 0.
            let shape_loss = f64::from((in_shape.ln() - sum.ln()).min(0.0));
            loss -= f64::from(weight) * (phone_loss + f64::from(lambda) * shape_loss);
            let inv_shape = 1.0 / in_shape;
            for (o, &s) in dr.iter_mut().zip(&objective.shape_of) {
                let q = *o * inv;
                let own = if s == shape { *o * inv_shape } else { 0.0 };
                *o = scale * (q + lambda * (q - own));
            }
        }
        dr[y as usize] -= scale;
    }
    // Backward.
    for i in (0..nl).rev() {
        let layer = &layers[i];
        let (k, n) = (layer.inputs, layer.outputs);
        let out_rows = rows[i + 1];
        if layer.relu {
            for (g, &a) in bufs.d.iter_mut().zip(&bufs.acts[i + 1]) {
                if a <= 0.0 {
                    *g = 0.0;
                }
            }
        }
        let g = &mut grads[i];
        for row in bufs.d.chunks_exact(n) {
            for (b, &v) in g.b.iter_mut().zip(row) {
                *b += v;
            }
        }
        let (left, _) = layer.context();
        for (o, &off) in layer.offsets.iter().enumerate() {
            let first = (left as i64 + i64::from(off)) as usize;
            gemm_at_acc(
                &bufs.acts[i][first * k..],
                layer.stride * k,
                out_rows,
                k,
                &bufs.d,
                n,
                &mut g.w[o * k * n..(o + 1) * k * n],
            );
        }
        if i > 0 {
            bufs.d_prev.clear();
            bufs.d_prev.resize(rows[i] * k, 0.0);
            for (o, &off) in layer.offsets.iter().enumerate() {
                let first = (left as i64 + i64::from(off)) as usize;
                gemm_acc(
                    &bufs.d,
                    n,
                    out_rows,
                    n,
                    &transposed[i][o * k * n..(o + 1) * k * n],
                    k,
                    &mut bufs.d_prev[first * k..],
                    layer.stride * k,
                );
            }
            std::mem::swap(&mut bufs.d, &mut bufs.d_prev);
        }
    }
    loss
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy(seed: u64, frames: usize) -> (Vec<NetSequence>, EnvelopeConfig) {
        // Two "phones" told apart by the sign of feature 0 two frames earlier: only a network
        // that uses its context can learn it.
        let config = EnvelopeConfig::default();
        let d = config.dims();
        let mut rng = SplitMix64(seed);
        let mut seqs = Vec::new();
        for _ in 0..6 {
            let mut features = vec![0.0f32; frames * d];
            for v in features.iter_mut() {
                *v = rng.normal() as f32;
            }
            let labels = (0..frames)
                .map(|t| {
                    let past = features[t.saturating_sub(2) * d];
                    if past > 0.0 { 1 } else { 2 }
                })
                .collect();
            seqs.push(NetSequence { features, labels });
        }
        (seqs, config)
    }

    fn small() -> NetTraining {
        NetTraining {
            hidden: vec![HiddenLayer::new(&[-2, 0, 2], 16, 1)],
            epochs: 30,
            chunk_frames: 16,
            batch_chunks: 4,
            learning_rate: 5e-3,
            warmup_steps: 10,
            ..NetTraining::default()
        }
    }

    #[test]
    fn training_learns_a_rule_that_needs_context_and_is_reproducible() {
        let (seqs, config) = toy(3, 1000);
        let prior = vec![0.0; config.mel_bands];
        let mut losses = Vec::new();
        let net = train_network_with(
            &seqs,
            &config,
            &prior,
            &small(),
            NetDecoder::default(),
            |_, l| losses.push(l),
        )
        .unwrap();
        assert!(losses[0] > 0.5, "first epoch loss {}", losses[0]);
        let last = *losses.last().unwrap();
        assert!(
            last < 0.15,
            "loss after training {last} (from {})",
            losses[0]
        );
        // Held-out frames of the same rule: frame accuracy.
        let (test, _) = toy(99, 200);
        let (left, right) = net.context();
        let d = config.dims();
        let (mut ok, mut n) = (0, 0);
        let mut scratch = super::super::net::NetScratch::default();
        for s in &test {
            let mut f = s.features.clone();
            net.standardise(&mut f);
            let mut input = Vec::new();
            gather(&f, d, 0, s.labels.len(), left, right, &mut input);
            let mut out = vec![0.0; s.labels.len() * PHONE_COUNT];
            net.log_posteriors(&input, s.labels.len(), &mut scratch, &mut out);
            for (t, &y) in s.labels.iter().enumerate().skip(2) {
                let row = &out[t * PHONE_COUNT..(t + 1) * PHONE_COUNT];
                let best = (0..PHONE_COUNT)
                    .max_by(|&i, &j| row[i].total_cmp(&row[j]))
                    .unwrap();
                ok += usize::from(best == y as usize);
                n += 1;
            }
        }
        let acc = ok as f64 / n as f64;
        assert!(acc > 0.95, "held-out accuracy {acc}");
        // The same seed gives the same bits; another seed other weights.
        let again = train_network(&seqs, &config, &prior, &small(), NetDecoder::default()).unwrap();
        assert_eq!(again, net);
        let other = train_network(
            &seqs,
            &config,
            &prior,
            &NetTraining { seed: 2, ..small() },
            NetDecoder::default(),
        )
        .unwrap();
        assert_ne!(other.layers[0].weights, net.layers[0].weights);
    }

    /// The analytic gradient of the summed cross-entropy matches central differences.
    #[test]
    fn gradients_match_finite_differences() {
        let (seqs, config) = toy(5, 12);
        let prior = vec![0.0; config.mel_bands];
        let training = NetTraining {
            hidden: vec![
                HiddenLayer::new(&[-1, 0, 1], 6, 2),
                HiddenLayer::new(&[-2, 0], 5, 1),
            ],
            epochs: 0,
            ..small()
        };
        let mut net =
            train_network(&seqs, &config, &prior, &training, NetDecoder::default()).unwrap();
        // Biases away from zero so no unit sits exactly at the rectifier's kink.
        let mut rng = SplitMix64(11);
        for l in &mut net.layers {
            for b in &mut l.bias {
                *b = 0.3 * rng.normal() as f32;
            }
        }
        let d = config.dims();
        let (left, right) = net.context();
        let mut f = seqs[0].features.clone();
        net.standardise(&mut f);
        let mut input = Vec::new();
        // Six outputs two frames apart (the first layer's stride).
        assert_eq!(net.stride(), 2);
        gather(&f, d, 0, 11, left, right, &mut input);
        let labels: Vec<u8> = (0..6).map(|j| seqs[0].labels[2 * j]).collect();
        let labels = &labels[..];
        // The phone loss alone, and with the shape loss and uneven frame weights.
        let mut weighted = Objective::phones();
        weighted.shape_loss = 1.5;
        for (p, w) in weighted.phone_weight.iter_mut().enumerate() {
            *w = 0.5 + (p % 3) as f32 * 0.4;
        }
        let mut checked = 0;
        for objective in [Objective::phones(), weighted] {
            let loss_of = |net: &Network| {
                let mut grads: Vec<LayerState> = net.layers.iter().map(LayerState::zeros).collect();
                let tr: Vec<Vec<f32>> = net
                    .layers
                    .iter()
                    .map(|l| {
                        let mut t = vec![0.0; l.weights.len()];
                        transpose_offsets(l, &mut t);
                        t
                    })
                    .collect();
                let loss = chunk_pass(
                    net,
                    &tr,
                    ChunkData {
                        input: &input,
                        labels,
                    },
                    &objective,
                    1.0,
                    &mut grads,
                    &mut Buffers::default(),
                );
                (loss, grads)
            };
            let (_, grads) = loss_of(&net);
            for (li, grad) in grads.iter().enumerate() {
                for wi in (0..net.layers[li].weights.len()).step_by(37) {
                    let h = 1e-3f32;
                    let mut plus = net.clone();
                    plus.layers[li].weights[wi] += h;
                    let mut minus = net.clone();
                    minus.layers[li].weights[wi] -= h;
                    let numeric = (loss_of(&plus).0 - loss_of(&minus).0) / (2.0 * f64::from(h));
                    let analytic = f64::from(grad.w[wi]);
                    assert!(
                        (numeric - analytic).abs() < 2e-2 * (1.0 + analytic.abs()),
                        "layer {li} weight {wi}: {analytic} vs {numeric}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 40);
    }

    #[test]
    fn the_generator_is_splitmix64() {
        // First outputs of SplitMix64 seeded with 0 (Vigna's reference implementation).
        let mut r = SplitMix64(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        let mut v: Vec<usize> = (0..10).collect();
        SplitMix64(1).shuffle(&mut v);
        let mut sorted = v.clone();
        sorted.sort();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>());
        assert_ne!(v, sorted);
    }
}
