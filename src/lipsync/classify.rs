//! Frame classifiers: the paper's nearest-template matcher and the per-class Gaussian-mixture
//! models. Both give, per analysis frame, a cost per label (lower is better, the decoders'
//! input) and the best and second-best candidates with their distances (the Fig. 5 script).

use super::classes::{PhonemeClass, Shape};
use super::decode::CostMatrix;
use super::features::{FeatureMatrix, cepstral_feature_chunks, log_spectra, relative_level_db};
use super::gmm::{DiagonalGmm, GmmScorer, GmmScratch, fast_exp, fast_ln};
use super::references::{MixtureModel, TemplateSet};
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
pub fn classify_mixtures<L: Copy>(
    frames: &[Frame],
    frame_rate_hz: f64,
    model: &MixtureModel<L>,
) -> FrameScores<L> {
    let mut scores = classify_features(&FeatureMatrix::empty(model.features.dims()), model);
    cepstral_feature_chunks(
        frames,
        frame_rate_hz,
        &model.features,
        FEATURE_CHUNK_FRAMES,
        |_, rows| scores.append(classify_features(rows, model)),
    );
    scores
}

/// Frames of features computed and classified at a time by [`classify_mixtures`] (about 2 MB of
/// features at the default 36 dimensions).
pub const FEATURE_CHUNK_FRAMES: usize = 8192;

/// [`classify_mixtures`] for two models over the same features (the phoneme and the shape
/// model), each chunk of features computed once.
pub fn classify_mixture_pair<A: Copy, B: Copy>(
    frames: &[Frame],
    frame_rate_hz: f64,
    first: &MixtureModel<A>,
    second: &MixtureModel<B>,
) -> (FrameScores<A>, FrameScores<B>) {
    debug_assert!(first.features == second.features);
    let empty = FeatureMatrix::empty(first.features.dims());
    let (mut a, mut b) = (
        classify_features(&empty, first),
        classify_features(&empty, second),
    );
    cepstral_feature_chunks(
        frames,
        frame_rate_hz,
        &first.features,
        FEATURE_CHUNK_FRAMES,
        |_, rows| {
            a.append(classify_features(rows, first));
            b.append(classify_features(rows, second));
        },
    );
    (a, b)
}

impl<L> FrameScores<L> {
    /// Appends the scores of the frames after these (same labels).
    pub fn append(&mut self, mut later: FrameScores<L>) {
        debug_assert_eq!(self.costs.labels, later.costs.labels);
        self.costs.data.append(&mut later.costs.data);
        self.candidates.append(&mut later.candidates);
    }
}

/// [`classify_mixtures`] on features already computed with the model's feature settings:
/// several models over the same features share one computation.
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

/// Sets frames at least `below_db` under the loud level to silence (class `sil`, shape X):
/// their other labels become unavailable and the script shows `sil` at distance 0.
pub fn silence_by_level(
    classes: &mut FrameScores<PhonemeClass>,
    shapes: &mut CostMatrix,
    level_db: &[f64],
    below_db: f64,
) {
    let sil = classes.labels.iter().position(|c| *c == PhonemeClass::Sil);
    for (t, &l) in level_db.iter().enumerate() {
        if l > -below_db {
            continue;
        }
        if let Some(sil) = sil {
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
        for (i, v) in shapes.row_mut(t).iter_mut().enumerate() {
            *v = if i == Shape::X.index() {
                0.0
            } else {
                UNAVAILABLE
            };
        }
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
