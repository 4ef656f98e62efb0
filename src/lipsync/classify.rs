//! Frame classifiers: the paper's nearest-template matcher and the per-class Gaussian-mixture
//! models. Both give, per analysis frame, a cost per label (lower is better, the decoders'
//! input) and the best and second-best candidates with their distances (the Fig. 5 script).

use super::classes::{PhonemeClass, Shape};
use super::decode::CostMatrix;
use super::envelope::EnvelopeChunks;
use super::features::{FeatureMatrix, SPECTRUM_POINTS};
use super::frames::FrameView;
use super::gmm::{DiagonalGmm, GmmScorer, GmmScratch, fast_exp, fast_ln};
use super::net::{NetScorer, NetScratch, Network};
use super::phones::PHONE_COUNT;
use super::references::{MixtureModel, TemplateSet};
use crate::analysis::LpcSpectrum;

/// Cost given to a label a classifier cannot produce (no templates, or a silent frame's
/// non-silence classes): large but finite so sums stay ordered.
pub const UNAVAILABLE: f64 = 1e6;

/// One frame's two best candidates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidates<L> {
    /// The best label.
    pub best: L,
    /// Its distance (template: Euclidean distance; mixtures: −ln posterior).
    pub best_distance: f64,
    /// The second-best label (for templates, the class of the second-nearest template,
    /// which may be the same class, as in the paper's Fig. 5).
    pub second: L,
    /// Its distance.
    pub second_distance: f64,
}

/// Per-frame results of a classifier over labels `L`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameScores<L> {
    /// The label of each cost column.
    pub labels: Vec<L>,
    /// Decoder costs, `frames × labels`.
    pub costs: CostMatrix,
    /// Best and second-best per frame.
    pub candidates: Vec<Candidates<L>>,
}

/// The paper's classifier: Euclidean distance from the frame's 32-point gain-normalised log
/// LPC spectrum to every template; a class's cost is its nearest template's distance. Frames
/// more than `silence_db` below the file's loud level are silence by level.
#[cfg(test)]
pub fn classify_templates<F: FrameView + ?Sized>(
    frames: &F,
    templates: &TemplateSet,
) -> FrameScores<PhonemeClass> {
    let level_db = super::features::relative_level_db(frames);
    classify_template_range(frames, templates, &level_db, 0..frames.len())
}

/// [`classify_templates`] of the frames `range`, given every frame's level re the loud level
/// ([`relative_level_db`]).
pub fn classify_template_range<F: FrameView + ?Sized>(
    frames: &F,
    templates: &TemplateSet,
    level_db: &[f64],
    range: std::ops::Range<usize>,
) -> FrameScores<PhonemeClass> {
    let labels = PhonemeClass::ALL.to_vec();
    let mut spectrum = LpcSpectrum::new(SPECTRUM_POINTS);
    let mut x = vec![0.0; SPECTRUM_POINTS];
    let mut costs = CostMatrix::zeros(range.len(), labels.len());
    let mut candidates = Vec::with_capacity(range.len());
    for (i, t) in range.enumerate() {
        spectrum.log_shape(frames.coefficients(t), &mut x);
        candidates.push(template_frame(&x, level_db[t], templates, costs.row_mut(i)));
    }
    FrameScores {
        labels,
        costs,
        candidates,
    }
}

/// One frame of the template classifier: its log spectrum `x` and level, the class costs
/// written into `row`.
fn template_frame(
    x: &[f64],
    frame_level: f64,
    templates: &TemplateSet,
    row: &mut [f64],
) -> Candidates<PhonemeClass> {
    row.fill(UNAVAILABLE);
    let mut first = (PhonemeClass::Sil, f64::INFINITY);
    let mut second = (PhonemeClass::Sil, f64::INFINITY);
    for class in &templates.classes {
        for tpl in &class.templates {
            let d = x
                .iter()
                .zip(tpl)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let slot = &mut row[class.class.index()];
            *slot = slot.min(d);
            if d < first.1 {
                second = first;
                first = (class.class, d);
            } else if d < second.1 {
                second = (class.class, d);
            }
        }
    }
    if frame_level < -templates.silence_db {
        // Silence by level: the rule wins whatever the spectrum says.
        second = if first.0 == PhonemeClass::Sil {
            second
        } else {
            first
        };
        first = (PhonemeClass::Sil, 0.0);
        for (i, v) in row.iter_mut().enumerate() {
            *v = if i == PhonemeClass::Sil.index() {
                0.0
            } else {
                UNAVAILABLE
            };
        }
    }
    if !second.1.is_finite() {
        second = first;
    }
    Candidates {
        best: first.0,
        best_distance: first.1,
        second: second.0,
        second_distance: second.1,
    }
}

/// Frames of features computed and classified at a time by the mixture classifier (about 2 MB of
/// features at the default 36 dimensions; 16 in unit tests, so short files span many chunks).
pub const FEATURE_CHUNK_FRAMES: usize = if cfg!(test) { 16 } else { 8192 };

/// The mixture classifier: per frame, ln p(x | class) + w ln prior for every class, turned
/// into a posterior (the decoder cost is −scale × that log score; the reported distance
/// −ln posterior), on features already computed with the model's feature settings: several
/// models over the same features share one computation.
pub fn classify_features<L: Copy>(
    features: &FeatureMatrix,
    model: &MixtureModel<L>,
) -> FrameScores<L> {
    let n = features.frames();
    let mixtures: Vec<DiagonalGmm> = model.classes.iter().map(|c| c.mixture.clone()).collect();
    let scorer = GmmScorer::new(&mixtures);
    let log_prior: Vec<f64> = model
        .classes
        .iter()
        .map(|c| model.decoder.prior_weight * c.prior.ln())
        .collect();
    let labels: Vec<L> = model.classes.iter().map(|c| c.label).collect();
    let k = labels.len();
    let scale = model.decoder.acoustic_scale;
    let mut costs = CostMatrix::zeros(n, k);
    let mut candidates = Vec::with_capacity(n);
    let mut ll = vec![0.0; k];
    let mut scratch = GmmScratch::default();
    for t in 0..n {
        scorer.score_all_with(features.row(t), &mut scratch, &mut ll);
        for (v, p) in ll.iter_mut().zip(&log_prior) {
            *v += p;
        }
        let best = ll.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let norm = best
            + fast_ln(
                ll.iter()
                    .map(|v| fast_exp((v - best).max(-700.0)))
                    .sum::<f64>(),
            );
        let row = costs.row_mut(t);
        let (mut i1, mut i2) = (0usize, usize::MAX);
        for (i, v) in ll.iter().enumerate() {
            // Scaled and shifted so the best label costs 0 (keeps sums small and exact).
            row[i] = scale * (best - v);
            if v > &ll[i1] {
                i2 = i1;
                i1 = i;
            } else if i != i1 && (i2 == usize::MAX || v > &ll[i2]) {
                i2 = i;
            }
        }
        if i2 == usize::MAX {
            i2 = i1;
        }
        candidates.push(Candidates {
            best: labels[i1],
            best_distance: norm - ll[i1],
            second: labels[i2],
            second_distance: norm - ll[i2],
        });
    }
    FrameScores {
        labels,
        costs,
        candidates,
    }
}

/// Frames this far below the file's loud level are silence whatever a model says: no speech
/// sound is that quiet next to the speech around it, and digital silence (whose features no
/// model was trained on) lands here.
pub const SILENCE_BY_LEVEL_DB: f64 = 60.0;

/// Sets frames at least `below_db` under the loud level to silence (class `sil`): their other
/// classes become unavailable and the script shows `sil` at distance 0. `level_db` has a value
/// per frame of `classes`.
pub fn silence_classes_by_level(
    classes: &mut FrameScores<PhonemeClass>,
    level_db: &[f64],
    below_db: f64,
) {
    let Some(sil) = classes.labels.iter().position(|c| *c == PhonemeClass::Sil) else {
        return;
    };
    for (t, &l) in level_db.iter().enumerate() {
        if l > -below_db {
            continue;
        }
        for (i, v) in classes.costs.row_mut(t).iter_mut().enumerate() {
            *v = if i == sil { 0.0 } else { UNAVAILABLE };
        }
        let c = &mut classes.candidates[t];
        if c.best != PhonemeClass::Sil {
            c.second = c.best;
            c.second_distance = c.best_distance;
        }
        c.best = PhonemeClass::Sil;
        c.best_distance = 0.0;
    }
}

/// The shape half of [`silence_classes_by_level`]: frames at least `below_db` under the loud
/// level can only be shape X. `level_db` has a value per row of `shapes` (in [`Shape`] order).
pub fn silence_shapes_by_level(shapes: &mut CostMatrix, level_db: &[f64], below_db: f64) {
    for (t, &l) in level_db.iter().enumerate() {
        if l > -below_db {
            continue;
        }
        for (i, v) in shapes.row_mut(t).iter_mut().enumerate() {
            *v = if i == Shape::X.index() {
                0.0
            } else {
                UNAVAILABLE
            };
        }
    }
}

/// The frames of silence by level: at least [`SILENCE_BY_LEVEL_DB`] under the loud level, or
/// `gate_db` under it in a run of at least `min_frames` frames (the silence gate: steady
/// low-level noise after speech, such as a synthesizer's tail 48 dB down, is rest, not a
/// closure).
pub fn silence_gate(level_db: &[f64], gate_db: f64, min_frames: usize) -> Vec<bool> {
    let mut out: Vec<bool> = level_db
        .iter()
        .map(|&l| l <= -SILENCE_BY_LEVEL_DB)
        .collect();
    let mut t = 0;
    while t < level_db.len() {
        if level_db[t] >= -gate_db {
            t += 1;
            continue;
        }
        let start = t;
        while t < level_db.len() && level_db[t] < -gate_db {
            t += 1;
        }
        if t - start >= min_frames.max(1) {
            out[start..t].fill(true);
        }
    }
    out
}

/// The network classifier over the frames, a chunk of `chunk_frames` at a time: the envelope
/// features of each chunk with the network's context around it ([`EnvelopeChunks`]), the
/// phone log posteriors, and from them ([`NetScorer`]) the class costs, the Fig. 5 candidates
/// (distance −ln posterior among the thirteen classes) and the shape costs, handed to
/// `each(class costs, candidates, shape costs)`. Frames `gated` are silence and rest. After
/// each chunk the frames are told which coefficients no later chunk reads.
///
/// Also hands every frame's 40 phone log posteriors (natural
/// log, [`super::phones::PHONES`] order, interpolated between output frames as the scorer
/// sees them, before the silence gate) to `posteriors`, frame by frame in order: the scores the
/// forced aligner reads in transcript mode (issue 11).
#[allow(clippy::too_many_arguments)]
pub(crate) fn classify_network_chunks_with_posteriors<F: FrameView>(
    frames: &mut F,
    level_db: &[f64],
    gated: &[bool],
    sample_rate_hz: u32,
    net: &Network,
    chunk_frames: usize,
    mut each: impl FnMut(&CostMatrix, &[Candidates<PhonemeClass>], &CostMatrix),
    mut posteriors: impl FnMut(&[f32]),
) {
    let n = frames.len();
    let dims = net.features.dims();
    let (left, _) = net.context();
    let stride = net.stride();
    let scorer = NetScorer::new(net);
    let mut chunks = EnvelopeChunks::new(
        &*frames,
        level_db,
        sample_rate_hz,
        &net.features,
        &net.band_prior,
    );
    let mut input = Vec::new();
    let mut out = Vec::new();
    let mut lp = vec![0.0f32; PHONE_COUNT];
    let mut scratch = NetScratch::default();
    let nclass = PhonemeClass::ALL.len();
    let nshape = Shape::ALL.len();
    let mut distance = vec![0.0; nclass];
    // Chunks start on output frames (multiples of the stride).
    let chunk_frames = chunk_frames.max(1).div_ceil(stride) * stride;
    for first in (0..n).step_by(chunk_frames) {
        let end = (first + chunk_frames).min(n);
        let rows = end - first;
        // Outputs every `stride` frames from `first`, one past the chunk's last frame when
        // frames in between are interpolated.
        let outputs = if stride == 1 {
            rows
        } else {
            (rows - 1) / stride + 2
        };
        let inputs = net.input_frames(outputs);
        input.resize(inputs * dims, 0.0);
        let from = first as isize - left as isize;
        chunks.rows(&*frames, from, from + inputs as isize, &mut input);
        net.standardise(&mut input);
        out.resize(outputs * PHONE_COUNT, 0.0);
        net.log_posteriors(&input, outputs, &mut scratch, &mut out);
        let mut costs = CostMatrix::zeros(rows, nclass);
        let mut shapes = CostMatrix::zeros(rows, nshape);
        let mut candidates = Vec::with_capacity(rows);
        for r in 0..rows {
            let t = first + r;
            let (j, part) = (r / stride, r % stride);
            let a = &out[j * PHONE_COUNT..(j + 1) * PHONE_COUNT];
            if part == 0 {
                lp.copy_from_slice(a);
            } else {
                // Linear interpolation of the log posteriors between output frames.
                let b = &out[(j + 1) * PHONE_COUNT..(j + 2) * PHONE_COUNT];
                let w = part as f32 / stride as f32;
                for ((v, x), y) in lp.iter_mut().zip(a).zip(b) {
                    *v = (1.0 - w) * x + w * y;
                }
            }
            posteriors(&lp);
            let class_row = costs.row_mut(r);
            let shape_row = shapes.row_mut(r);
            scorer.score(&lp, class_row, &mut distance, shape_row);
            let (mut i1, mut i2) = (0usize, usize::MAX);
            for i in 1..nclass {
                if distance[i] < distance[i1] {
                    i2 = i1;
                    i1 = i;
                } else if i2 == usize::MAX || distance[i] < distance[i2] {
                    i2 = i;
                }
            }
            if i2 == usize::MAX {
                i2 = i1;
            }
            let mut c = Candidates {
                best: PhonemeClass::ALL[i1],
                best_distance: distance[i1],
                second: PhonemeClass::ALL[i2],
                second_distance: distance[i2],
            };
            if gated[t] {
                for (i, v) in class_row.iter_mut().enumerate() {
                    *v = if i == PhonemeClass::Sil.index() {
                        0.0
                    } else {
                        UNAVAILABLE
                    };
                }
                for (i, v) in shape_row.iter_mut().enumerate() {
                    *v = if i == Shape::X.index() {
                        0.0
                    } else {
                        UNAVAILABLE
                    };
                }
                if c.best != PhonemeClass::Sil {
                    c.second = c.best;
                    c.second_distance = c.best_distance;
                }
                c.best = PhonemeClass::Sil;
                c.best_distance = 0.0;
            }
            candidates.push(c);
        }
        each(&costs, &candidates, &shapes);
        frames.release_coefficients_before(end.saturating_sub(left));
    }
}

/// Shape costs implied by class costs: each shape costs the least of the classes drawn with it
/// ([`PhonemeClass::shape`]); shapes no class maps to (H) are unavailable.
pub fn shape_costs_from_classes(scores: &FrameScores<PhonemeClass>) -> CostMatrix {
    let n = scores.costs.frames();
    let mut out = CostMatrix::zeros(n, Shape::ALL.len());
    for t in 0..n {
        let row = scores.costs.row(t);
        let o = out.row_mut(t);
        o.fill(UNAVAILABLE);
        for (i, class) in scores.labels.iter().enumerate() {
            let s = class.shape().index();
            o[s] = o[s].min(row[i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Frame;
    use crate::lipsync::features::log_spectra;
    use crate::lipsync::references::ClassTemplates;

    fn frame(coefficients: Vec<f64>, rms: f64) -> Frame {
        Frame {
            time_s: 0.0,
            start_sample: 0,
            end_sample: 0,
            gain: rms,
            error: 0.1,
            voicing_error: 0.1,
            rms,
            voiced: true,
            f0_hz: None,
            reflection: vec![0.0; coefficients.len()],
            coefficients,
        }
    }

    #[test]
    fn nearest_template_wins_and_quiet_frames_are_silence() {
        let resonance = |theta: f64| {
            let r: f64 = 0.9;
            vec![2.0 * r * theta.cos(), -r * r]
        };
        let frames = vec![
            frame(resonance(0.3), 1.0),
            frame(resonance(1.2), 1.0),
            frame(resonance(1.2), 1e-3), // 60 dB down
        ];
        let spectra = log_spectra(frames.as_slice());
        let templates = TemplateSet {
            points: 32,
            spectrum: "logShape".into(),
            silence_db: 30.0,
            classes: vec![
                ClassTemplates {
                    class: PhonemeClass::Hot,
                    templates: vec![spectra.row(0).iter().map(|v| v + 0.1).collect()],
                },
                ClassTemplates {
                    class: PhonemeClass::Heed,
                    templates: vec![
                        spectra.row(1).to_vec(),
                        spectra.row(1).iter().map(|v| v + 0.2).collect(),
                    ],
                },
            ],
        };
        let s = classify_templates(frames.as_slice(), &templates);
        assert_eq!(s.candidates[0].best, PhonemeClass::Hot);
        let expected = (0.1f64 * 0.1 * 32.0).sqrt();
        assert!((s.candidates[0].best_distance - expected).abs() < 1e-12);
        assert_eq!(s.candidates[1].best, PhonemeClass::Heed);
        assert!(s.candidates[1].best_distance < 1e-12);
        // The second-nearest template is the other heed template, as in the paper's "hit hit".
        assert_eq!(s.candidates[1].second, PhonemeClass::Heed);
        assert!((s.candidates[1].second_distance - (0.04f64 * 32.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.candidates[2].best, PhonemeClass::Sil);
        assert_eq!(s.costs.row(1)[PhonemeClass::M.index()], UNAVAILABLE);
        let shapes = shape_costs_from_classes(&s);
        assert_eq!(
            shapes.row(1)[Shape::B.index()],
            s.costs.row(1)[PhonemeClass::Heed.index()]
        );
        assert_eq!(shapes.row(1)[Shape::H.index()], UNAVAILABLE);
    }
}
