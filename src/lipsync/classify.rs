//! Frame classifiers: the paper's nearest-template matcher and the per-class Gaussian-mixture
//! models. Both give, per analysis frame, a cost per label (lower is better, the decoders'
//! input) and the best and second-best candidates with their distances (the Fig. 5 script).

use super::classes::{Label, Phone, PhonemeClass, Shape};
use super::decode::CostMatrix;
use super::features::{
    FeatureMatrix, cepstral_features, log_spectra, relative_level_db, stack_frames,
};
use super::gmm::{DiagonalGmm, GmmScorer, GmmScratch, fast_exp, fast_ln};
use super::mlp::MlpScratch;
use super::references::{MixtureModel, PhoneNetwork, TemplateSet};
use crate::analysis::Frame;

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
pub fn classify_templates(frames: &[Frame], templates: &TemplateSet) -> FrameScores<PhonemeClass> {
    let spectra = log_spectra(frames);
    let level = relative_level_db(frames);
    let labels = PhonemeClass::ALL.to_vec();
    let mut costs = CostMatrix::zeros(frames.len(), labels.len());
    let mut candidates = Vec::with_capacity(frames.len());
    for (t, &frame_level) in level.iter().enumerate() {
        let x = spectra.row(t);
        let row = costs.row_mut(t);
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
        candidates.push(Candidates {
            best: first.0,
            best_distance: first.1,
            second: second.0,
            second_distance: second.1,
        });
    }
    FrameScores {
        labels,
        costs,
        candidates,
    }
}

/// The mixture classifier: per frame, ln p(x | class) + w ln prior for every class, turned
/// into a posterior; the decoder cost is −scale × that log score (per-frame constants do not
/// change a decode), the reported distance −ln posterior.
pub fn classify_mixtures<L: Label>(
    frames: &[Frame],
    frame_rate_hz: f64,
    model: &MixtureModel<L>,
) -> FrameScores<L> {
    let raw = cepstral_features(frames, frame_rate_hz, &model.features);
    classify_features(&raw, &relative_level_db(frames), model)
}

/// [`classify_mixtures`] on features already computed with the model's feature settings
/// (`raw`) and the frames' levels in dB re the loud level (`level`): several models over the
/// same features share one computation.
pub fn classify_features<L: Label>(
    raw: &FeatureMatrix,
    level: &[f64],
    model: &MixtureModel<L>,
) -> FrameScores<L> {
    let n = raw.frames();
    let projected = model.projection.as_ref().map(|p| p.apply(&raw));
    let features = projected.as_ref().unwrap_or(raw);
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
    let silence = labels.iter().position(|l| l.is_silence());
    let gate = model.silence_gate.as_ref().map(|g| {
        (
            g,
            GmmScorer::new(&[g.silence.clone(), g.speech.clone()]),
            model.decoder.prior_weight * g.silence_prior.ln(),
            model.decoder.prior_weight * (1.0 - g.silence_prior).ln(),
        )
    });
    let mut sub = Vec::new();
    let mut scratch = GmmScratch::default();
    let mut gate_ll = [0.0; 2];
    for (t, &frame_level) in level.iter().enumerate() {
        let x = features.row(t);
        scorer.score_all_with(x, &mut scratch, &mut ll);
        for (v, p) in ll.iter_mut().zip(&log_prior) {
            *v += p;
        }
        if let (Some((g, gs, lp_sil, lp_speech)), Some(sil)) = (&gate, silence) {
            sub.clear();
            sub.extend(g.dims.iter().map(|&d| raw.row(t)[d]));
            gs.score_all_with(&sub, &mut scratch, &mut gate_ll);
            let g_sil = gate_ll[0] + lp_sil;
            let g_speech = gate_ll[1] + lp_speech;
            let beta = g.weight;
            if beta >= 0.0 {
                // Product of experts: the gate's log-likelihood ratio as extra evidence.
                ll[sil] += beta * (g_sil - g_speech);
            } else {
                // P(class | x, speech) among the other classes.
                let others = ll
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != sil)
                    .fold(f64::NEG_INFINITY, |a, (_, &b)| log_add(a, b));
                for (i, v) in ll.iter_mut().enumerate() {
                    *v = if i == sil {
                        g_sil
                    } else {
                        g_speech + *v - others
                    };
                }
            }
        }
        if let (Some(db), Some(sil)) = (model.silence_db, silence) {
            if frame_level < -db {
                // Silence by level: every other label is ruled out.
                for (i, v) in ll.iter_mut().enumerate() {
                    if i != sil {
                        *v = ll_floor(*v);
                    }
                }
            }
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

/// The phone classifier: ln p(x | phone) + w ln prior per phone; a class's (or shape's) score
/// is the log of the summed posteriors of its phones (ln Σ exp). The thirteen-class result
/// competes among the classes only (frames of other phones go to the nearest class); the
/// shape result covers every phone. Returns the class scores and the shape costs.
pub fn classify_phones(
    frames: &[Frame],
    frame_rate_hz: f64,
    model: &MixtureModel<Phone>,
) -> (FrameScores<PhonemeClass>, CostMatrix) {
    let phones = classify_mixtures(frames, frame_rate_hz, model);
    let scale = model.decoder.acoustic_scale;
    // The phone costs are scale × (best − score): back to log scores relative to the best.
    let mut scores = phones.costs.clone();
    scores.data.iter_mut().for_each(|c| *c = -*c / scale);
    from_phone_scores(&phones.labels, &scores, scale)
}

/// The network classifier: per frame, the network's phone log-posteriors minus
/// `prior_division` × ln prior; classes and shapes as in [`classify_phones`].
pub fn classify_network(
    frames: &[Frame],
    frame_rate_hz: f64,
    net: &PhoneNetwork,
) -> (FrameScores<PhonemeClass>, CostMatrix) {
    let raw = cepstral_features(frames, frame_rate_hz, &net.features);
    let n = frames.len();
    let k = net.phones.len();
    let mut scores = CostMatrix::zeros(n, k);
    let mut stacked = vec![0.0; net.network.inputs];
    let mut scratch = MlpScratch::default();
    let correction: Vec<f64> = net
        .priors
        .iter()
        .map(|p| net.prior_division * p.ln())
        .collect();
    for t in 0..n {
        stack_frames(&raw, t, net.context, net.per_frame, &mut stacked);
        let row = scores.row_mut(t);
        net.network.forward(&stacked, &mut scratch, row);
        for (v, c) in row.iter_mut().zip(&correction) {
            *v -= c;
        }
    }
    from_phone_scores(&net.phones, &scores, net.decoder.acoustic_scale)
}

/// Class and shape results from per-frame phone log scores: a group's score is ln Σ exp of its
/// phones' scores; the thirteen classes compete among themselves only.
fn from_phone_scores(
    phones: &[Phone],
    scores: &CostMatrix,
    scale: f64,
) -> (FrameScores<PhonemeClass>, CostMatrix) {
    let n = scores.frames();
    let class_of: Vec<Option<usize>> = phones
        .iter()
        .map(|p| p.class().map(PhonemeClass::index))
        .collect();
    let shape_of: Vec<usize> = phones.iter().map(|p| p.shape().index()).collect();
    let labels = PhonemeClass::ALL.to_vec();
    let mut costs = CostMatrix::zeros(n, labels.len());
    let mut shapes = CostMatrix::zeros(n, Shape::ALL.len());
    let mut candidates = Vec::with_capacity(n);
    let mut class_score = [f64::NEG_INFINITY; 13];
    let mut shape_score = [f64::NEG_INFINITY; 9];
    for t in 0..n {
        class_score.fill(f64::NEG_INFINITY);
        shape_score.fill(f64::NEG_INFINITY);
        for (i, &s) in scores.row(t).iter().enumerate() {
            if let Some(k) = class_of[i] {
                class_score[k] = log_add(class_score[k], s);
            }
            shape_score[shape_of[i]] = log_add(shape_score[shape_of[i]], s);
        }
        let best = class_score
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let norm = class_score
            .iter()
            .fold(f64::NEG_INFINITY, |a, &b| log_add(a, b));
        let row = costs.row_mut(t);
        let mut order: Vec<usize> = (0..13).collect();
        order.sort_by(|&a, &b| class_score[b].total_cmp(&class_score[a]));
        for (k, v) in row.iter_mut().enumerate() {
            *v = if class_score[k].is_finite() {
                scale * (best - class_score[k])
            } else {
                UNAVAILABLE
            };
        }
        candidates.push(Candidates {
            best: labels[order[0]],
            best_distance: norm - class_score[order[0]],
            second: labels[order[1]],
            second_distance: norm - class_score[order[1]],
        });
        let best_shape = shape_score
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        for (k, v) in shapes.row_mut(t).iter_mut().enumerate() {
            *v = if shape_score[k].is_finite() {
                scale * (best_shape - shape_score[k])
            } else {
                UNAVAILABLE
            };
        }
    }
    (
        FrameScores {
            labels,
            costs,
            candidates,
        },
        shapes,
    )
}

/// ln(e^a + e^b) without overflow.
fn log_add(a: f64, b: f64) -> f64 {
    if a == f64::NEG_INFINITY {
        return b;
    }
    if b == f64::NEG_INFINITY {
        return a;
    }
    let (m, d) = if a > b { (a, b - a) } else { (b, a - b) };
    m + fast_ln(1.0 + fast_exp(d.max(-700.0)))
}

/// A log score far below any real one (keeps arithmetic finite).
fn ll_floor(v: f64) -> f64 {
    v.min(0.0) - UNAVAILABLE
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
        let spectra = log_spectra(&frames);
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
        let s = classify_templates(&frames, &templates);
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
