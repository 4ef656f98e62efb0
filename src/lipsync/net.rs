//! The network classifier: a time-delay neural network (Waibel et al. 1989; Peddinti, Povey &
//! Khudanpur 2015) over the envelope features ([`super::envelope`]) that scores the 40 phones
//! of the shared labels ([`super::phones`]) at every analysis frame.
//!
//! Each layer splices its input at a few frame offsets (e.g. −2…2, then −3, 0, 3, then −6, 0, 6)
//! and applies an affine map and a rectifier, so three layers see ±11 frames (±110 ms at
//! 100 frames/s) with a fraction of the weights a flat window would need. The last layer gives
//! the phones' logits; the log-softmax is the frame's log posterior. Inference is plain Rust
//! over chunks of frames (the crate's blocked GEMM); the weights travel in the reference set as
//! base64 little-endian f32, so a trained set is bit-exact.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::envelope::EnvelopeConfig;
use super::gemm::gemm_acc;
use super::phones::PHONE_COUNT;

fn one() -> usize {
    1
}

/// One spliced affine layer: `out[j] = b + Σ_o W_o · in[stride·j + left + o]` (left = −the
/// lowest offset), rectified when `relu`. A stride of 2 computes every other frame (frame
/// subsampling, as Kaldi's TDNNs do above their first layers), halving the cost of the layers
/// above it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetLayer {
    /// Offsets of the spliced inputs, in the input's rows, ascending.
    pub offsets: Vec<i32>,
    /// Input rows per output row.
    #[serde(default = "one")]
    pub stride: usize,
    /// Values per input frame.
    pub inputs: usize,
    /// Values per output frame.
    pub outputs: usize,
    /// Rectified linear output (hidden layers) or linear (the logits).
    pub relu: bool,
    /// `(offsets × inputs) × outputs`, row-major: row `o · inputs + i` holds the weights from
    /// input `i` at offset `offsets[o]` to every output.
    #[serde(with = "base64_f32")]
    pub weights: Vec<f32>,
    /// One per output.
    #[serde(with = "base64_f32")]
    pub bias: Vec<f32>,
}

impl NetLayer {
    /// Frames of context before and after (−min offset, max offset).
    pub fn context(&self) -> (usize, usize) {
        let lo = self.offsets.first().copied().unwrap_or(0).min(0);
        let hi = self.offsets.last().copied().unwrap_or(0).max(0);
        (lo.unsigned_abs() as usize, hi as usize)
    }

    /// Output rows from `rows_in` input rows.
    pub fn rows_out(&self, rows_in: usize) -> usize {
        let (l, r) = self.context();
        if rows_in <= l + r {
            0
        } else {
            (rows_in - 1 - l - r) / self.stride + 1
        }
    }

    /// out (`rows_out × outputs`) from the input rows it reads (at least
    /// `stride · (rows_out − 1) + left + right + 1`).
    pub fn forward(&self, input: &[f32], rows_out: usize, out: &mut [f32]) {
        let (left, _) = self.context();
        let (k, n) = (self.inputs, self.outputs);
        let out = &mut out[..rows_out * n];
        for row in out.chunks_exact_mut(n) {
            row.copy_from_slice(&self.bias);
        }
        for (o, &off) in self.offsets.iter().enumerate() {
            let first = (left as i64 + i64::from(off)) as usize;
            gemm_acc(
                &input[first * k..],
                self.stride * k,
                rows_out,
                k,
                &self.weights[o * k * n..(o + 1) * k * n],
                n,
                out,
                n,
            );
        }
        if self.relu {
            for v in out.iter_mut() {
                *v = v.max(0.0);
            }
        }
    }

    /// Number of weights and biases.
    pub fn parameters(&self) -> usize {
        self.weights.len() + self.bias.len()
    }
}

/// Decoding settings that go with a network: how its phone posteriors become the costs of the
/// phonetic-script and mouth-shape decoders (`NetScorer`), and the level rules.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", default)]
pub struct NetDecoder {
    /// Exponent of the training priors divided out of the class posteriors for the script
    /// (0: posteriors, 1: scaled likelihoods).
    pub class_prior_exponent: f64,
    /// The same for the mouth shapes: 1 aims at balanced per-shape recall.
    pub shape_prior_exponent: f64,
    /// Scale of the per-frame log scores in the script's Viterbi.
    pub class_scale: f64,
    /// Cost of a change of class in the script, in scaled log units.
    pub class_switch_cost: f64,
    /// Shortest script segment, analysis frames.
    pub class_min_frames: usize,
    /// Scale of the per-frame log scores in the mouth-shape Viterbi (per 1/60 s of evidence).
    pub shape_scale: f64,
    /// Cost of a change of mouth shape, in scaled log units.
    pub shape_switch_cost: f64,
    /// Added to the log score of shape A (closed lips), per 1/60 s: > 0 keeps closures.
    pub closure_bias: f64,
    /// Silence gate: frames this far below the loud level, in a run of at least
    /// `silence_gate_s`, are rest (X) and silence, dB.
    pub silence_gate_db: f64,
    /// Shortest run of the silence gate, seconds.
    pub silence_gate_s: f64,
    /// A rest (X) this short between two other shapes is a stop closure and drawn B, seconds
    /// (0: off).
    pub stop_closure_s: f64,
}

impl Default for NetDecoder {
    fn default() -> Self {
        NetDecoder {
            class_prior_exponent: 0.5,
            shape_prior_exponent: 0.6,
            class_scale: 1.0,
            class_switch_cost: 3.0,
            class_min_frames: 3,
            shape_scale: 1.0,
            shape_switch_cost: 3.0,
            closure_bias: 0.0,
            silence_gate_db: 40.0,
            silence_gate_s: 0.1,
            stop_closure_s: 0.1,
        }
    }
}

impl NetDecoder {
    /// Checks every field against the ranges `lpvox lipsync` accepts.
    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::error::Error;
        let check = |name: &'static str, v: f64, lo: f64, hi: f64, unit: &str| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::invalid(name, v, format!("expected {lo}-{hi}{unit}")))
            }
        };
        check(
            "shape prior exponent",
            self.shape_prior_exponent,
            -2.0,
            3.0,
            "",
        )?;
        check(
            "class prior exponent",
            self.class_prior_exponent,
            -2.0,
            3.0,
            "",
        )?;
        check("closure bias", self.closure_bias, -20.0, 20.0, "")?;
        check("silence gate", self.silence_gate_db, 1.0, 120.0, " dB")?;
        check(
            "silence gate length (ms)",
            1000.0 * self.silence_gate_s,
            0.0,
            5000.0,
            " ms",
        )?;
        check(
            "stop closure length (ms)",
            1000.0 * self.stop_closure_s,
            0.0,
            1000.0,
            " ms",
        )?;
        check("shape scale", self.shape_scale, 0.01, 100.0, "")?;
        check("class scale", self.class_scale, 0.01, 100.0, "")?;
        check("switch cost", self.class_switch_cost, 0.0, 1e6, "")?;
        check("shape switch cost", self.shape_switch_cost, 0.0, 1e6, "")?;
        if !(1..=100).contains(&self.class_min_frames) {
            return Err(Error::invalid(
                "minimum segment",
                self.class_min_frames,
                "expected 1-100 analysis frames",
            ));
        }
        Ok(())
    }
}

/// A trained network with its input normalisation and the priors of its training frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Network {
    /// The features it reads.
    pub features: EnvelopeConfig,
    /// Training mean of the mel bands (before the utterance mean is taken out): the prior of
    /// every utterance's mean.
    pub band_prior: Vec<f64>,
    /// Per feature: subtracted, then multiplied by `input_scale` (the training frames' mean
    /// and 1 / standard deviation).
    #[serde(with = "base64_f32")]
    pub input_mean: Vec<f32>,
    /// See `input_mean`.
    #[serde(with = "base64_f32")]
    pub input_scale: Vec<f32>,
    /// The layers, input first; the last gives one logit per phone.
    pub layers: Vec<NetLayer>,
    /// Share of each phone among the training frames.
    pub phone_prior: Vec<f64>,
    /// Decoder settings tuned with this network.
    pub decoder: NetDecoder,
}

/// Buffers for [`Network::log_posteriors`], reused across chunks.
#[derive(Clone, Debug, Default)]
pub struct NetScratch {
    a: Vec<f32>,
    b: Vec<f32>,
}

impl Network {
    /// Frames of context the whole network reads before and after each output frame.
    pub fn context(&self) -> (usize, usize) {
        let mut spacing = 1;
        let (mut l, mut r) = (0, 0);
        for layer in &self.layers {
            let (a, b) = layer.context();
            l += a * spacing;
            r += b * spacing;
            spacing *= layer.stride;
        }
        (l, r)
    }

    /// Frames between output frames (the product of the strides).
    pub fn stride(&self) -> usize {
        self.layers.iter().map(|l| l.stride).product()
    }

    /// Input frames needed for `outputs` output frames `stride()` apart.
    pub fn input_frames(&self, outputs: usize) -> usize {
        let (l, r) = self.context();
        self.stride() * outputs.saturating_sub(1) + l + r + 1
    }

    /// Number of weights and biases.
    pub fn parameters(&self) -> usize {
        self.layers.iter().map(NetLayer::parameters).sum()
    }

    /// Multiply-adds per frame.
    pub fn multiply_adds(&self) -> usize {
        self.layers.iter().map(|l| l.weights.len()).sum()
    }

    /// Checks the shapes and values (for sets read from files).
    pub fn validate(&self) -> std::result::Result<(), String> {
        self.features
            .validate()
            .map_err(|e| format!("network: {e}"))?;
        let dims = self.features.dims();
        if self.input_mean.len() != dims || self.input_scale.len() != dims {
            return Err(format!("network: input normalisation is not {dims} values"));
        }
        if self.band_prior.len() != self.features.mel_bands {
            return Err("network: band prior does not match the mel bands".into());
        }
        if self.phone_prior.len() != PHONE_COUNT
            || self
                .phone_prior
                .iter()
                .any(|p| !(p.is_finite() && *p > 0.0))
        {
            return Err(format!(
                "network: expected {PHONE_COUNT} positive phone priors"
            ));
        }
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !finite(&self.input_mean) || !finite(&self.input_scale) {
            return Err("network: non-finite input normalisation".into());
        }
        let mut width = dims;
        if self.layers.is_empty() {
            return Err("network: no layers".into());
        }
        for (i, l) in self.layers.iter().enumerate() {
            let sorted = l.offsets.windows(2).all(|w| w[0] < w[1]);
            if l.offsets.is_empty() || !sorted || l.offsets.iter().any(|o| o.abs() > 100) {
                return Err(format!(
                    "network: layer {i} offsets must ascend within ±100"
                ));
            }
            if !(1..=4).contains(&l.stride) {
                return Err(format!("network: layer {i} stride must be 1-4"));
            }
            if l.inputs != width || l.outputs == 0 || l.outputs > 4096 {
                return Err(format!(
                    "network: layer {i} takes {} values, expected {width}",
                    l.inputs
                ));
            }
            if l.weights.len() != l.offsets.len() * l.inputs * l.outputs
                || l.bias.len() != l.outputs
                || !finite(&l.weights)
                || !finite(&l.bias)
            {
                return Err(format!(
                    "network: layer {i} weights are the wrong size or not finite"
                ));
            }
            width = l.outputs;
        }
        if width != PHONE_COUNT || self.layers.last().is_some_and(|l| l.relu) {
            return Err(format!(
                "network: the last layer must give {PHONE_COUNT} linear phone scores"
            ));
        }
        let d = &self.decoder;
        let ok = [
            d.class_prior_exponent,
            d.shape_prior_exponent,
            d.class_scale,
            d.class_switch_cost,
            d.shape_scale,
            d.shape_switch_cost,
            d.closure_bias,
            d.silence_gate_db,
            d.silence_gate_s,
            d.stop_closure_s,
        ]
        .iter()
        .all(|v| v.is_finite())
            && d.class_scale > 0.0
            && d.shape_scale > 0.0
            && d.class_switch_cost >= 0.0
            && d.shape_switch_cost >= 0.0
            && (1..=100).contains(&d.class_min_frames)
            && d.silence_gate_db > 0.0
            && d.silence_gate_s >= 0.0
            && d.stop_closure_s >= 0.0;
        if !ok {
            return Err("network: invalid decoder settings".into());
        }
        Ok(())
    }

    /// Standardises feature rows in place.
    pub fn standardise(&self, rows: &mut [f32]) {
        let d = self.input_mean.len();
        for row in rows.chunks_exact_mut(d) {
            for ((v, m), s) in row.iter_mut().zip(&self.input_mean).zip(&self.input_scale) {
                *v = (*v - m) * s;
            }
        }
    }

    /// Log posteriors of the phones (`rows_out × 40`, natural log) at `rows_out` frames
    /// [`Network::stride`] apart, from the standardised features of
    /// [`Network::input_frames`]`(rows_out)` consecutive frames starting
    /// [`Network::context`]`.0` frames before the first.
    pub fn log_posteriors(
        &self,
        input: &[f32],
        rows_out: usize,
        scratch: &mut NetScratch,
        out: &mut [f32],
    ) {
        let mut rows = self.input_frames(rows_out);
        debug_assert!(input.len() >= rows * self.features.dims());
        let NetScratch { a, b } = scratch;
        a.clear();
        a.extend_from_slice(&input[..rows * self.features.dims()]);
        for layer in &self.layers {
            rows = layer.rows_out(rows);
            b.resize(rows * layer.outputs, 0.0);
            layer.forward(a, rows, b);
            std::mem::swap(a, b);
        }
        debug_assert_eq!(rows, rows_out);
        log_softmax_rows(&mut a[..rows_out * PHONE_COUNT], PHONE_COUNT);
        out[..rows_out * PHONE_COUNT].copy_from_slice(&a[..rows_out * PHONE_COUNT]);
    }
}

/// The hidden rows a stream of one-output windows can share (`Network::log_posteriors_cached`).
///
/// Consecutive outputs of a stream read overlapping windows. A hidden row whose inputs are all
/// genuine frames, none of them padding, comes out the same in every window that holds it. So
/// it is computed once and kept, keyed by the absolute frame of its centre. Each element's sum
/// is taken in the same order whatever the number of rows computed together
/// ([`super::gemm`]), so a kept row is bit for bit the row the whole window would give.
#[derive(Clone, Debug, Default)]
pub struct RowCache {
    layers: Vec<LayerRows>,
    /// Per row of the current layer's input: the absolute frame of its centre, and the latest
    /// frame it depends on.
    centre: Vec<i64>,
    latest: Vec<i64>,
    next_centre: Vec<i64>,
    next_latest: Vec<i64>,
}

#[derive(Clone, Debug)]
struct LayerRows {
    width: usize,
    /// Frames between the centres of consecutive rows.
    spacing: i64,
    tags: Vec<i64>,
    rows: Vec<f32>,
}

impl LayerRows {
    fn slot(&self, centre: i64) -> usize {
        centre
            .div_euclid(self.spacing)
            .rem_euclid(self.tags.len() as i64) as usize
    }
}

impl RowCache {
    /// A cache for `net`'s hidden layers, sized for one output window.
    pub fn new(net: &Network) -> Self {
        let mut rows = net.input_frames(1);
        let mut spacing = 1i64;
        let mut layers = Vec::new();
        let hidden = net.layers.len().saturating_sub(1);
        for layer in &net.layers[..hidden] {
            rows = layer.rows_out(rows);
            spacing *= layer.stride as i64;
            // A window's rows plus the rows it moves by per output, so a row is not evicted
            // while a later window still holds it.
            let slots = rows + net.stride().div_ceil(spacing as usize) + 1;
            layers.push(LayerRows {
                width: layer.outputs,
                spacing,
                tags: vec![i64::MIN; slots],
                rows: vec![0.0; slots * layer.outputs],
            });
        }
        let frames = net.input_frames(1);
        RowCache {
            layers,
            centre: Vec::with_capacity(frames),
            latest: Vec::with_capacity(frames),
            next_centre: Vec::with_capacity(frames),
            next_latest: Vec::with_capacity(frames),
        }
    }
}

impl Network {
    /// The log posteriors of one output (`out`: 40 values), as [`Network::log_posteriors`]
    /// gives them for `rows_out` 1, reusing the hidden rows `cache` holds. `input` holds
    /// [`Network::input_frames`]`(1)` rows. Its row `t` is absolute frame `first_frame + t`,
    /// and the rows past frame `genuine_through` are padding (they stand for frames not yet
    /// seen). Only rows that read no padding are kept or reused. One cache serves one stream
    /// of windows over the same frames.
    pub fn log_posteriors_cached(
        &self,
        input: &[f32],
        first_frame: i64,
        genuine_through: i64,
        cache: &mut RowCache,
        scratch: &mut NetScratch,
        out: &mut [f32],
    ) {
        let mut rows = self.input_frames(1);
        let NetScratch { a, b } = scratch;
        a.clear();
        a.extend_from_slice(&input[..rows * self.features.dims()]);
        let RowCache {
            layers,
            centre,
            latest,
            next_centre,
            next_latest,
        } = cache;
        centre.clear();
        latest.clear();
        centre.extend((0..rows as i64).map(|t| first_frame + t));
        latest.extend_from_slice(centre);
        for (l, layer) in self.layers.iter().enumerate() {
            let rows_out = layer.rows_out(rows);
            let (left, _) = layer.context();
            let (k, n) = (layer.inputs, layer.outputs);
            b.resize(rows_out * n, 0.0);
            next_centre.clear();
            next_latest.clear();
            for r in 0..rows_out {
                let base = layer.stride * r;
                let c = centre[base + left];
                let dep = layer
                    .offsets
                    .iter()
                    .map(|&o| latest[(base as i64 + left as i64 + i64::from(o)) as usize])
                    .max()
                    .unwrap_or(c);
                next_centre.push(c);
                next_latest.push(dep);
            }
            // Rows kept from earlier windows are copied; each run of the others is computed
            // in one product (the blocked GEMM is fastest on several rows at once).
            // The slot holding row j from an earlier window, if it reads no padding and is kept.
            let kept_slot = |layers: &[LayerRows], j: usize| {
                let kept = layers.get(l)?;
                let slot = kept.slot(next_centre[j]);
                (next_latest[j] <= genuine_through && kept.tags[slot] == next_centre[j])
                    .then_some(slot)
            };
            let mut r = 0;
            while r < rows_out {
                if let Some(slot) = kept_slot(layers, r) {
                    let w = layers[l].width;
                    b[r * n..(r + 1) * n]
                        .copy_from_slice(&layers[l].rows[slot * w..(slot + 1) * w]);
                    r += 1;
                    continue;
                }
                let mut end = r + 1;
                while end < rows_out && kept_slot(layers, end).is_none() {
                    end += 1;
                }
                layer.forward(&a[layer.stride * r * k..], end - r, &mut b[r * n..end * n]);
                if let Some(kept) = layers.get_mut(l) {
                    let w = kept.width;
                    for j in r..end {
                        if next_latest[j] <= genuine_through {
                            let slot = kept.slot(next_centre[j]);
                            kept.tags[slot] = next_centre[j];
                            kept.rows[slot * w..(slot + 1) * w]
                                .copy_from_slice(&b[j * n..(j + 1) * n]);
                        }
                    }
                }
                r = end;
            }
            std::mem::swap(a, b);
            std::mem::swap(centre, next_centre);
            std::mem::swap(latest, next_latest);
            rows = rows_out;
        }
        debug_assert_eq!(rows, 1);
        log_softmax_rows(&mut a[..PHONE_COUNT], PHONE_COUNT);
        out[..PHONE_COUNT].copy_from_slice(&a[..PHONE_COUNT]);
    }
}

/// Turns a frame's 40 phone log posteriors into the decoders' costs: per class,
/// ln Σ P(phone) over its phones renormalised over the thirteen (the script scores only them),
/// minus `class_prior_exponent` × ln prior; per shape, ln Σ P(phone) over the phones drawn with
/// it, minus `shape_prior_exponent` × ln prior, plus the closure bias for A. Dividing the
/// posterior by the prior (exponent 1) gives a scaled likelihood, the decision that maximises
/// the mean per-shape recall.
#[derive(Clone, Debug)]
pub struct NetScorer {
    class_of: [Option<usize>; PHONE_COUNT],
    shape_of: [usize; PHONE_COUNT],
    class_offset: [f64; 13],
    shape_offset: [f64; 9],
    class_scale: f64,
    shape_scale: f64,
}

impl NetScorer {
    /// The scorer of `net` with its decoder settings.
    pub fn new(net: &Network) -> Self {
        use super::classes::PhonemeClass;
        use super::phones::{phone_class, phone_shape};
        let d = &net.decoder;
        let class_of = std::array::from_fn(|p| phone_class(p).map(PhonemeClass::index));
        let shape_of = std::array::from_fn(|p| phone_shape(p).index());
        let mut class_prior = [0.0f64; 13];
        let mut shape_prior = [0.0f64; 9];
        for (p, &prior) in net.phone_prior.iter().enumerate() {
            if let Some(c) = class_of[p] {
                class_prior[c] += prior;
            }
            shape_prior[shape_of[p]] += prior;
        }
        let class_total: f64 = class_prior.iter().sum();
        let class_offset = std::array::from_fn(|c| {
            -d.class_prior_exponent * (class_prior[c] / class_total).max(1e-12).ln()
        });
        let shape_offset = std::array::from_fn(|s| {
            let bias = if s == super::classes::Shape::A.index() {
                d.closure_bias
            } else {
                0.0
            };
            -d.shape_prior_exponent * shape_prior[s].max(1e-12).ln() + bias
        });
        NetScorer {
            class_of,
            shape_of,
            class_offset,
            shape_offset,
            class_scale: d.class_scale,
            shape_scale: d.shape_scale,
        }
    }

    /// Costs of one frame from its log posteriors `lp`: the thirteen class costs (best 0) into
    /// `class_cost`, the nine shape costs (best 0) into `shape_cost`; returns each class's
    /// −ln posterior among the thirteen into `class_distance`.
    pub fn score(
        &self,
        lp: &[f32],
        class_cost: &mut [f64],
        class_distance: &mut [f64],
        shape_cost: &mut [f64],
    ) {
        let mut class_sum = [0.0f64; 13];
        let mut shape_sum = [0.0f64; 9];
        let max = lp.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut e = [0.0f64; PHONE_COUNT];
        for (v, &l) in e.iter_mut().zip(lp) {
            *v = f64::from(l - max);
        }
        super::gmm::exp_in_place(&mut e);
        for (p, &e) in e.iter().enumerate() {
            if let Some(c) = self.class_of[p] {
                class_sum[c] += e;
            }
            shape_sum[self.shape_of[p]] += e;
        }
        let total: f64 = class_sum.iter().sum::<f64>().max(1e-300);
        let mut best = f64::NEG_INFINITY;
        for c in 0..13 {
            let post = super::gmm::fast_ln(class_sum[c].max(1e-300) / total);
            class_distance[c] = -post;
            class_cost[c] = post + self.class_offset[c];
            best = best.max(class_cost[c]);
        }
        for v in class_cost.iter_mut() {
            *v = self.class_scale * (best - *v);
        }
        let mut best = f64::NEG_INFINITY;
        for s in 0..9 {
            shape_cost[s] = super::gmm::fast_ln(shape_sum[s].max(1e-300)) + self.shape_offset[s];
            best = best.max(shape_cost[s]);
        }
        for v in shape_cost.iter_mut() {
            *v = self.shape_scale * (best - *v);
        }
    }
}

/// Replaces each row of logits by its log-softmax (in f64 for the sum).
pub fn log_softmax_rows(v: &mut [f32], width: usize) {
    for row in v.chunks_exact_mut(width) {
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let sum: f64 = row.iter().map(|&x| f64::from(x - max).exp()).sum();
        let norm = max + sum.ln() as f32;
        for x in row.iter_mut() {
            *x -= norm;
        }
    }
}

/// Serde for `Vec<f32>` as base64 of its little-endian bytes (RFC 4648, with padding).
pub mod base64_f32 {
    use super::*;

    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

    /// Base64 of the values' little-endian bytes.
    pub fn encode(values: &[f32]) -> String {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
        for chunk in bytes.chunks(3) {
            let b = [
                chunk[0],
                chunk.get(1).copied().unwrap_or(0),
                chunk.get(2).copied().unwrap_or(0),
            ];
            let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
            for i in 0..4 {
                if i <= chunk.len() {
                    s.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
                } else {
                    s.push('=');
                }
            }
        }
        s
    }

    /// The values back, or a message.
    pub fn decode(text: &str) -> std::result::Result<Vec<f32>, String> {
        let text = text.trim_end_matches('=');
        let mut value = [u8::MAX; 256];
        for (i, &a) in ALPHABET.iter().enumerate() {
            value[a as usize] = i as u8;
        }
        let mut bytes = Vec::with_capacity(text.len() * 3 / 4);
        let (mut acc, mut bits) = (0u32, 0u32);
        for c in text.bytes() {
            let v = value[c as usize];
            if v == u8::MAX {
                return Err(format!("invalid base64 character {:?}", c as char));
            }
            acc = (acc << 6) | u32::from(v);
            bits += 6;
            if bits >= 8 {
                bits -= 8;
                bytes.push((acc >> bits) as u8);
                acc &= (1 << bits) - 1;
            }
        }
        if bytes.len() % 4 != 0 {
            return Err("base64 data is not a whole number of f32 values".into());
        }
        Ok(bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    /// Serialises as base64.
    pub fn serialize<S: Serializer>(values: &[f32], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&encode(values))
    }

    /// Deserialises from base64.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f32>, D::Error> {
        let text = String::deserialize(d)?;
        decode(&text).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_every_bit_pattern() {
        let values = [
            0.0f32,
            -0.0,
            1.5,
            f32::MIN_POSITIVE,
            -3.25e-7,
            123456.78,
            f32::MAX,
        ];
        for n in 0..values.len() {
            let s = base64_f32::encode(&values[..n]);
            assert_eq!(s.len() % 4, 0);
            let back = base64_f32::decode(&s).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&back), bits(&values[..n]));
        }
        // RFC 4648's examples, through bytes: "foob" → "Zm9vYg==".
        assert_eq!(
            base64_f32::encode(&[f32::from_le_bytes(*b"foob")]),
            "Zm9vYg=="
        );
        assert!(base64_f32::decode("Zm9v!g==").is_err());
        assert!(
            base64_f32::decode("Zm9v").is_err(),
            "3 bytes are not an f32"
        );
    }

    /// The reference for the row cache is the whole window through
    /// [`Network::log_posteriors`]: every output of a stream of windows, at several amounts of
    /// genuine future and with the stream's end, must agree bit for bit.
    #[test]
    fn kept_rows_give_the_bits_of_the_whole_window() {
        use rand::{RngExt, SeedableRng};
        let refs = crate::lipsync::ReferenceSet::builtin();
        let net = refs
            .network
            .as_ref()
            .expect("the built-in set has a network");
        let dims = net.features.dims();
        let (left, right) = net.context();
        let frames = 160usize;
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        let features: Vec<f32> = (0..frames * dims)
            .map(|_| rng.random_range(-2.0f32..2.0))
            .collect();
        let window_rows = net.input_frames(1);
        for (ahead, last) in [
            (0usize, None),
            (2, None),
            (right, None),
            (3, Some(120usize)),
        ] {
            let mut cache = RowCache::new(net);
            let (mut plain_scratch, mut cached_scratch) =
                (NetScratch::default(), NetScratch::default());
            let mut window = vec![0.0f32; window_rows * dims];
            let (mut plain, mut cached) = (vec![0.0f32; PHONE_COUNT], vec![0.0f32; PHONE_COUNT]);
            let end = last.unwrap_or(frames - 1);
            let mut reused = 0usize;
            for o in (0..=end).step_by(net.stride()) {
                let seen = (o + ahead).min(end);
                for (r, t) in (o as isize - left as isize..=(o + right) as isize).enumerate() {
                    let t = (t.max(0) as usize).min(seen);
                    window[r * dims..(r + 1) * dims]
                        .copy_from_slice(&features[t * dims..(t + 1) * dims]);
                }
                net.log_posteriors(&window, 1, &mut plain_scratch, &mut plain);
                let before = cache
                    .layers
                    .iter()
                    .map(|l| l.tags.clone())
                    .collect::<Vec<_>>();
                net.log_posteriors_cached(
                    &window,
                    o as i64 - left as i64,
                    seen as i64,
                    &mut cache,
                    &mut cached_scratch,
                    &mut cached,
                );
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&plain),
                    bits(&cached),
                    "output {o}, {ahead} frames ahead"
                );
                reused += cache
                    .layers
                    .iter()
                    .zip(&before)
                    .map(|(l, b)| {
                        l.tags
                            .iter()
                            .zip(b)
                            .filter(|(x, y)| x == y && **x != i64::MIN)
                            .count()
                    })
                    .sum::<usize>();
            }
            assert!(reused > 0, "{ahead} frames ahead: no row was kept");
        }
    }

    #[test]
    fn a_spliced_layer_is_the_sum_over_its_offsets() {
        // 2 inputs, 3 outputs, offsets −1 and 2: out[t] = b + W_{−1} in[t−1] + W_2 in[t+2].
        let layer = NetLayer {
            offsets: vec![-1, 2],
            stride: 1,
            inputs: 2,
            outputs: 3,
            relu: true,
            weights: vec![1.0, 0.0, -1.0, 0.0, 2.0, 0.0, 0.5, 0.5, 0.5, -1.0, 0.0, 1.0],
            bias: vec![0.1, 0.2, 0.3],
        };
        assert_eq!(layer.context(), (1, 2));
        let input: Vec<f32> = (0..12).map(|v| v as f32).collect(); // 6 rows of 2
        let mut out = vec![0.0; 9];
        layer.forward(&input, 3, &mut out);
        for t in 0..3 {
            // Output row t reads input rows t (offset −1) and t + 3 (offset 2).
            let (x, y) = (
                &input[2 * t..2 * t + 2],
                &input[2 * (t + 3)..2 * (t + 3) + 2],
            );
            let want = [
                0.1 + x[0] + 0.5 * y[0] - y[1],
                0.2 + 2.0 * x[1] + 0.5 * y[0],
                0.3 - x[0] + 0.5 * y[0] + y[1],
            ];
            for j in 0..3 {
                assert!((out[3 * t + j] - want[j].max(0.0)).abs() < 1e-5, "{t} {j}");
            }
        }
    }

    #[test]
    fn a_strided_layer_computes_every_other_frame() {
        let layer = NetLayer {
            offsets: vec![-1, 0, 1],
            stride: 2,
            inputs: 1,
            outputs: 1,
            relu: false,
            weights: vec![1.0, 10.0, 100.0],
            bias: vec![0.0],
        };
        let input: Vec<f32> = (0..7).map(|v| v as f32).collect();
        assert_eq!(layer.rows_out(7), 3);
        let mut out = vec![0.0; 3];
        layer.forward(&input, 3, &mut out);
        // Rows centred on inputs 1, 3, 5.
        for (j, c) in [1.0f32, 3.0, 5.0].iter().enumerate() {
            assert_eq!(out[j], (c - 1.0) + 10.0 * c + 100.0 * (c + 1.0));
        }
    }

    #[test]
    fn log_softmax_rows_normalise() {
        let mut v = vec![1.0f32, 2.0, 3.0, -1000.0, 0.0, 1000.0];
        log_softmax_rows(&mut v, 3);
        for row in v.chunks(3) {
            let s: f64 = row.iter().map(|&x| f64::from(x).exp()).sum();
            assert!((s - 1.0).abs() < 1e-6, "{row:?}");
        }
        assert!((v[2] - v[1] - 1.0).abs() < 1e-6);
    }
}
