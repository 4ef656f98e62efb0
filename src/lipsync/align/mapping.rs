//! From aligned phones to what the lip-sync draws: the thirteen-class phonetic script
//! (Lewis's classes) and mouth-shape costs per frame for the shape decoder.

use super::{AlignedPhone, Alignment};
use crate::lipsync::classes::{PhonemeClass, Shape};
#[cfg(test)]
use crate::lipsync::cues::Segment;
#[cfg(test)]
use crate::lipsync::decode::CostMatrix;
use crate::lipsync::transcript::Phone;

/// The class a phone is written as in the thirteen-class script: its own
/// ([`Phone::class`]) where it has one (EY AE AA AO IY EH IH OW AH UW M S F, silence); else a
/// class drawn with the same mouth shape ([`Phone::shape`], [`PhonemeClass::shape`]): B P → m,
/// V → f, W UH → hoot, AW AY → hug, ER OY → hoe, the other consonants → s. L (shape H, which no
/// class draws) → hug: Rhubarb's H is "at least as far open as C" (Rhubarb Lip Sync README,
/// mouth shapes), and hug draws C.
pub(crate) fn script_class(phone: Phone) -> PhonemeClass {
    if let Some(c) = phone.class() {
        return c;
    }
    match phone.shape() {
        Shape::A => PhonemeClass::M,
        Shape::B => PhonemeClass::S,
        Shape::C | Shape::H => PhonemeClass::Hug,
        Shape::D => PhonemeClass::Hot,
        Shape::E => PhonemeClass::Hoe,
        Shape::F => PhonemeClass::Hoot,
        Shape::G => PhonemeClass::F,
        Shape::X => PhonemeClass::Sil,
    }
}

/// The phone spans as the thirteen-class script ([`script_class`]), runs of one class merged;
/// covers what the phones cover.
#[cfg(test)]
pub(crate) fn class_segments(alignment: &Alignment) -> Vec<Segment<PhonemeClass>> {
    let mut out: Vec<Segment<PhonemeClass>> = Vec::with_capacity(alignment.phones.len());
    for p in &alignment.phones {
        let value = script_class(p.phone);
        match out.last_mut() {
            Some(last) if last.value == value => last.end_s = p.end_s,
            _ => out.push(Segment {
                start_s: p.start_s,
                end_s: p.end_s,
                value,
            }),
        }
    }
    out
}

/// How [`shape_costs`] weighs the alignment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ShapeCostSettings {
    /// Cost of a shape other than the aligned phone's over a whole frame (in the shape
    /// decoder's units, nats of the classifier's log-likelihoods).
    pub(crate) mismatch_cost: f64,
    /// Scale a word's phones by the word's confidence (a doubtful word says less).
    pub(crate) weight_by_confidence: bool,
    /// Weight of unmatched speech (phones of no word, from the free decode): 0 leaves those
    /// frames to the acoustic shape costs alone.
    pub(crate) unmatched_weight: f64,
}

impl Default for ShapeCostSettings {
    /// The alignment all but decides the shapes where it has words: leave-one-speaker-out
    /// (3 seeds of the fold networks) mismatch costs 4 → 128 raised the shapes macro 0.747 →
    /// 0.780 and closures 0.728 / 0.211 false → 0.782 / 0.123, and still helped with a quarter
    /// of the words wrong (0.730 → 0.743); 64–400 score within 0.002 (docs/lipsync-model.md).
    fn default() -> Self {
        ShapeCostSettings {
            mismatch_cost: 128.0,
            weight_by_confidence: true,
            unmatched_weight: 0.5,
        }
    }
}

fn weight(p: &AlignedPhone, alignment: &Alignment, s: &ShapeCostSettings) -> f64 {
    match p.word {
        Some(w) if s.weight_by_confidence => alignment.words[w].confidence,
        Some(_) => 1.0,
        None if p.phone == Phone::Sil => 1.0,
        None => s.unmatched_weight,
    }
}

/// Mouth-shape costs of frames `n` = 0, 1, … at `frame_rate_hz`, frame `n` covering
/// `[n / rate, (n + 1) / rate)`, written into `out` (`frames × 9`, [`Shape::ALL`] order): shape
/// `k` of frame `n` costs `mismatch_cost × Σ_spans (overlap / frame length) × weight × [shape of
/// the span ≠ k]`, so the aligned phone's shape ([`Phone::shape`]) is free, a frame across a
/// boundary is shared by both shapes, and a frame past the alignment's end costs nothing.
/// Add them to a classifier's shape costs, or use them alone, for the shape decoder.
pub(crate) fn shape_costs_into(
    alignment: &Alignment,
    frame_rate_hz: f64,
    settings: &ShapeCostSettings,
    out: &mut [f64],
) {
    let k = Shape::ALL.len();
    out.fill(0.0);
    let frame_s = 1.0 / frame_rate_hz;
    let mut first = 0usize;
    for (n, row) in out.chunks_exact_mut(k).enumerate() {
        let (a, b) = (n as f64 * frame_s, (n + 1) as f64 * frame_s);
        while first < alignment.phones.len() && alignment.phones[first].end_s <= a {
            first += 1;
        }
        for p in alignment.phones[first..]
            .iter()
            .take_while(|p| p.start_s < b)
        {
            let overlap = (p.end_s.min(b) - p.start_s.max(a)).max(0.0) / frame_s;
            let c = settings.mismatch_cost * overlap * weight(p, alignment, settings);
            let own = p.phone.shape().index();
            for (j, v) in row.iter_mut().enumerate() {
                if j != own {
                    *v += c;
                }
            }
        }
    }
}

/// [`shape_costs_into`] for `frames` frames, as a cost matrix for the shape decoder.
#[cfg(test)]
pub(crate) fn shape_costs(
    alignment: &Alignment,
    frame_rate_hz: f64,
    frames: usize,
    settings: &ShapeCostSettings,
) -> CostMatrix {
    let mut m = CostMatrix::zeros(frames, Shape::ALL.len());
    shape_costs_into(alignment, frame_rate_hz, settings, &mut m.data);
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lipsync::align::{AlignedWord, viterbi::SearchStats};

    fn alignment() -> Alignment {
        let word = |w: &str, confidence: f64| AlignedWord {
            start_s: 0.0,
            end_s: 0.0,
            word: w.to_owned(),
            variant: Some(0),
            confidence,
            low_confidence: false,
            skipped: false,
        };
        let p = |start_s: f64, end_s: f64, phone: Phone, word: Option<usize>| AlignedPhone {
            start_s,
            end_s,
            phone,
            word,
        };
        use Phone::*;
        Alignment {
            words: vec![word("ma", 1.0), word("lee", 0.5)],
            phones: vec![
                p(0.0, 0.10, Sil, None),
                p(0.10, 0.15, M, Some(0)),
                p(0.15, 0.30, AA, Some(0)),
                p(0.30, 0.35, L, Some(1)),
                p(0.35, 0.50, IY, Some(1)),
                p(0.50, 0.60, K, None),
                p(0.60, 0.70, Z, None),
            ],
            notes: vec![],
            cost: 0.0,
            stats: SearchStats::default(),
        }
    }

    #[test]
    fn every_phone_gets_a_class_drawn_with_its_own_mouth_shape() {
        for p in Phone::ALL {
            let c = script_class(p);
            if let Some(own) = p.class() {
                // (AO is hot, drawn D, though the phone itself is drawn E.)
                assert_eq!(c, own, "{p}");
            } else if p == Phone::L {
                assert_eq!(c, PhonemeClass::Hug);
            } else {
                assert_eq!(c.shape(), p.shape(), "{p} → {c}");
            }
        }
        assert_eq!(script_class(Phone::B), PhonemeClass::M);
        assert_eq!(script_class(Phone::V), PhonemeClass::F);
        assert_eq!(script_class(Phone::T), PhonemeClass::S);
    }

    #[test]
    fn class_segments_merge_runs_and_cover_the_phones() {
        let s = class_segments(&alignment());
        let got: Vec<(f64, f64, &str)> = s
            .iter()
            .map(|g| (g.start_s, g.end_s, g.value.name()))
            .collect();
        // L → hug, K Z → s s merged.
        assert_eq!(
            got,
            [
                (0.0, 0.10, "sil"),
                (0.10, 0.15, "m"),
                (0.15, 0.30, "hot"),
                (0.30, 0.35, "hug"),
                (0.35, 0.50, "heed"),
                (0.50, 0.70, "s")
            ]
        );
    }

    #[test]
    fn shape_costs_are_free_for_the_aligned_shape_and_shared_across_boundaries() {
        let a = alignment();
        let s = ShapeCostSettings {
            mismatch_cost: 4.0,
            ..Default::default()
        };
        // 20 frames/s: frame n covers [n/20, (n+1)/20).
        let m = shape_costs(&a, 20.0, 16, &s);
        let row = |n: usize| m.row(n).to_vec();
        let idx = |sh: Shape| sh.index();
        // Frame 0: silence, weight 1.
        assert!(row(0)[idx(Shape::X)].abs() < 1e-9);
        assert!((row(0)[idx(Shape::A)] - 4.0).abs() < 1e-12);
        // Frame 2 = [0.10, 0.15): M only → A free, others 4 (confidence 1).
        assert!(row(2)[idx(Shape::A)].abs() < 1e-9);
        assert!((row(2)[idx(Shape::D)] - 4.0).abs() < 1e-12);
        // Frame 6 = [0.30, 0.35): L of a word at confidence 0.5 → 2 off H.
        assert!(row(6)[idx(Shape::H)].abs() < 1e-9);
        assert!((row(6)[idx(Shape::B)] - 2.0).abs() < 1e-12);
        // Frame 10 = [0.50, 0.55): unmatched K, weight 0.5.
        assert!((row(10)[idx(Shape::C)] - 2.0).abs() < 1e-12);
        assert!(row(10)[idx(Shape::B)].abs() < 1e-9);
        // Past the end (0.70 s): nothing.
        assert!(row(14).iter().all(|v| *v == 0.0), "{:?}", row(14));
        // 8 frames/s: frame 2 = [0.25, 0.375) is 0.4 AA (D), 0.4 L (H), 0.2 IY (B);
        // AA at weight 1, L and IY at 0.5.
        let m = shape_costs(&a, 8.0, 6, &s);
        let r = m.row(2);
        let (d, h, b) = (4.0 * 0.4, 4.0 * 0.4 * 0.5, 4.0 * 0.2 * 0.5);
        assert!((r[idx(Shape::D)] - (h + b)).abs() < 1e-9, "{r:?}");
        assert!((r[idx(Shape::H)] - (d + b)).abs() < 1e-9);
        assert!((r[idx(Shape::B)] - (d + h)).abs() < 1e-9);
        assert!((r[idx(Shape::X)] - (d + h + b)).abs() < 1e-9);
        // Without confidence weighting every word phone weighs 1.
        let plain = ShapeCostSettings {
            weight_by_confidence: false,
            ..s
        };
        let m = shape_costs(&a, 20.0, 16, &plain);
        assert!((m.row(6)[idx(Shape::B)] - 4.0).abs() < 1e-12);
    }
}
