//! Accuracy against labelled speech, scored exactly as `../shared/tools/eval_lipsync.py` does:
//! on a 10 ms grid (frame k = [10k, 10k + 10) ms, sampled at its centre) over each file's
//! duration; strict phoneme accuracy over frames labelled with one of the thirteen classes;
//! mouth-shape accuracy over every frame with labels mapped to A–H, X; pooled over frames and
//! averaged over speakers; a ±20 ms tolerant variant; per-class recall and confusions.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::LipSyncResult;
use super::classes::{PhonemeClass, Shape, normalise_phone};
use super::cues::Segment;
use super::data::PhoneSpan;

/// The scoring grid, seconds.
pub const HOP_S: f64 = 0.01;
/// Tolerance of the tolerant scores, grid frames (±20 ms).
pub const TOLERANCE_FRAMES: usize = 2;

/// Number of grid frames in `duration_s`.
pub fn grid_frames(duration_s: f64) -> usize {
    (duration_s / HOP_S + 1e-6).floor().max(0.0) as usize
}

/// The value of the segment covering each grid frame's centre (later segments win), else
/// `default`.
pub fn sample_segments<L: Copy>(segs: &[(f64, f64, L)], n: usize, default: L) -> Vec<L> {
    let mut out = vec![default; n];
    for &(s, e, v) in segs {
        if e <= s {
            continue;
        }
        let k0 = ((s / HOP_S - 0.5 - 1e-9).ceil().max(0.0)) as usize;
        let k1 = ((e / HOP_S - 0.5 - 1e-9).ceil().max(0.0) as usize).min(n);
        for slot in out.iter_mut().take(k1).skip(k0.min(k1)) {
            *slot = v;
        }
    }
    out
}

/// Correct-frame counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Frames scored.
    pub frames: usize,
    /// Exactly right.
    pub correct: usize,
    /// Right within ±20 ms.
    pub correct_tolerant: usize,
}

impl Tally {
    fn add(&mut self, other: Tally) {
        self.frames += other.frames;
        self.correct += other.correct;
        self.correct_tolerant += other.correct_tolerant;
    }

    /// Accuracy, or `None` with no frames.
    pub fn accuracy(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.correct as f64 / self.frames as f64)
    }

    /// Tolerant accuracy.
    pub fn accuracy_tolerant(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.correct_tolerant as f64 / self.frames as f64)
    }
}

fn score<L: PartialEq + Copy>(label: &[Option<L>], pred: &[Option<L>]) -> Tally {
    let mut t = Tally::default();
    for k in 0..label.len() {
        let Some(l) = label[k] else { continue };
        t.frames += 1;
        if pred[k] == Some(l) {
            t.correct += 1;
            t.correct_tolerant += 1;
        } else {
            let lo = k.saturating_sub(TOLERANCE_FRAMES);
            let hi = (k + TOLERANCE_FRAMES + 1).min(label.len());
            if pred[lo..hi].contains(&Some(l)) {
                t.correct_tolerant += 1;
            }
        }
    }
    t
}

/// Accumulated scores over many files.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvalReport {
    /// Files scored.
    pub files: usize,
    /// Seconds scored.
    pub seconds: f64,
    /// Strict phoneme tally, pooled.
    pub strict: Tally,
    /// Mouth-shape tally, pooled.
    pub shapes: Tally,
    /// Per speaker: (strict, shapes, files, seconds).
    pub speakers: BTreeMap<String, (Tally, Tally, usize, f64)>,
    /// Strict confusions: label class × predicted class (13 × 14, the last column "none").
    pub class_confusion: Vec<[usize; 14]>,
    /// Shape confusions: label shape × predicted shape (9 × 10, the last column "none").
    pub shape_confusion: Vec<[usize; 10]>,
}

impl EvalReport {
    /// An empty report.
    pub fn new() -> Self {
        EvalReport {
            class_confusion: vec![[0; 14]; 13],
            shape_confusion: vec![[0; 10]; 9],
            ..EvalReport::default()
        }
    }

    /// Scores one file: its alignment, duration and speaker, against a lip-sync result.
    pub fn add(
        &mut self,
        speaker: &str,
        alignment: &[PhoneSpan],
        duration_s: f64,
        result: &LipSyncResult,
    ) {
        self.add_segments(
            speaker,
            alignment,
            duration_s,
            &result.phonemes,
            &result.mouth_cues,
        );
    }

    /// Scores one file from predicted segments.
    pub fn add_segments(
        &mut self,
        speaker: &str,
        alignment: &[PhoneSpan],
        duration_s: f64,
        phonemes: &[Segment<PhonemeClass>],
        cues: &[Segment<Shape>],
    ) {
        let n = grid_frames(duration_s);
        let phones: Vec<(f64, f64, usize)> = alignment
            .iter()
            .enumerate()
            .map(|(i, p)| (p.start_s, p.end_s, i))
            .collect();
        let idx = sample_segments(&phones, n, usize::MAX);
        let label_phone: Vec<String> = idx
            .iter()
            .map(|&i| {
                if i == usize::MAX {
                    "sil".to_owned()
                } else {
                    normalise_phone(&alignment[i].phone)
                }
            })
            .collect();
        let label_class: Vec<Option<PhonemeClass>> = label_phone
            .iter()
            .map(|p| PhonemeClass::from_arpabet(p))
            .collect();
        let label_shape: Vec<Option<Shape>> = label_phone
            .iter()
            .map(|p| Some(Shape::from_arpabet(p)))
            .collect();
        let pc: Vec<(f64, f64, Option<PhonemeClass>)> = phonemes
            .iter()
            .map(|s| (s.start_s, s.end_s, Some(s.value)))
            .collect();
        let pred_class = sample_segments(&pc, n, None);
        let ps: Vec<(f64, f64, Option<Shape>)> = cues
            .iter()
            .map(|s| (s.start_s, s.end_s, Some(s.value)))
            .collect();
        let pred_shape = sample_segments(&ps, n, None);
        let strict = score(&label_class, &pred_class);
        let shapes = score(&label_shape, &pred_shape);
        for k in 0..n {
            if let Some(l) = label_class[k] {
                let col = pred_class[k].map_or(13, |p| p.index());
                self.class_confusion[l.index()][col] += 1;
            }
            if let Some(l) = label_shape[k] {
                let col = pred_shape[k].map_or(9, |p| p.index());
                self.shape_confusion[l.index()][col] += 1;
            }
        }
        self.files += 1;
        self.seconds += duration_s;
        self.strict.add(strict);
        self.shapes.add(shapes);
        let e = self.speakers.entry(speaker.to_owned()).or_insert((
            Tally::default(),
            Tally::default(),
            0,
            0.0,
        ));
        e.0.add(strict);
        e.1.add(shapes);
        e.2 += 1;
        e.3 += duration_s;
    }

    /// Merges another report into this one.
    pub fn merge(&mut self, other: &EvalReport) {
        self.files += other.files;
        self.seconds += other.seconds;
        self.strict.add(other.strict);
        self.shapes.add(other.shapes);
        for (k, v) in &other.speakers {
            let e = self.speakers.entry(k.clone()).or_insert((
                Tally::default(),
                Tally::default(),
                0,
                0.0,
            ));
            e.0.add(v.0);
            e.1.add(v.1);
            e.2 += v.2;
            e.3 += v.3;
        }
        for (a, b) in self.class_confusion.iter_mut().zip(&other.class_confusion) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        for (a, b) in self.shape_confusion.iter_mut().zip(&other.shape_confusion) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    fn mean_over_speakers(
        &self,
        f: impl Fn(&(Tally, Tally, usize, f64)) -> Option<f64>,
    ) -> Option<f64> {
        let v: Vec<f64> = self.speakers.values().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Strict accuracy averaged over speakers.
    pub fn strict_speaker_mean(&self) -> Option<f64> {
        self.mean_over_speakers(|s| s.0.accuracy())
    }

    /// Shape accuracy averaged over speakers.
    pub fn shape_speaker_mean(&self) -> Option<f64> {
        self.mean_over_speakers(|s| s.1.accuracy())
    }

    /// Tolerant shape accuracy averaged over speakers.
    pub fn shape_speaker_mean_tolerant(&self) -> Option<f64> {
        self.mean_over_speakers(|s| s.1.accuracy_tolerant())
    }

    /// Recall of each class (`None` without frames).
    pub fn class_recall(&self) -> Vec<Option<f64>> {
        recall(&self.class_confusion)
    }

    /// Recall of each shape.
    pub fn shape_recall(&self) -> Vec<Option<f64>> {
        recall(&self.shape_confusion)
    }

    /// The human-readable report.
    pub fn table(&self) -> String {
        let f = |x: Option<f64>| x.map_or("n/a".to_owned(), |v| format!("{v:.3}"));
        let mut s = String::new();
        let _ = writeln!(
            s,
            "files: {} ({:.1} min, {} frames of 10 ms)",
            self.files,
            self.seconds / 60.0,
            self.shapes.frames
        );
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<28} {:>8} {:>8} {:>10} {:>10}",
            "", "pooled", "macro", "pooled+-20", "macro+-20"
        );
        let _ = writeln!(
            s,
            "{:<28} {:>8} {:>8} {:>10} {:>10}",
            "strict phoneme (13 classes)",
            f(self.strict.accuracy()),
            f(self.strict_speaker_mean()),
            f(self.strict.accuracy_tolerant()),
            f(self.mean_over_speakers(|s| s.0.accuracy_tolerant()))
        );
        let _ = writeln!(
            s,
            "{:<28} {:>8} {:>8} {:>10} {:>10}",
            "mouth shape (A-H, X)",
            f(self.shapes.accuracy()),
            f(self.shape_speaker_mean()),
            f(self.shapes.accuracy_tolerant()),
            f(self.shape_speaker_mean_tolerant())
        );
        let _ = writeln!(s, "(macro = mean over speakers)");
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<14} {:>5} {:>7} {:>8} {:>8} {:>10}",
            "speaker", "files", "min", "strict", "shape", "shape+-20"
        );
        for (spk, (st, sh, files, secs)) in &self.speakers {
            let _ = writeln!(
                s,
                "{:<14} {:>5} {:>7.2} {:>8} {:>8} {:>10}",
                spk,
                files,
                secs / 60.0,
                f(st.accuracy()),
                f(sh.accuracy()),
                f(sh.accuracy_tolerant())
            );
        }
        let _ = writeln!(s);
        let recall = self.class_recall();
        let _ = writeln!(s, "strict per-class recall (frames):");
        for (c, r) in PhonemeClass::ALL.iter().zip(&recall) {
            let total: usize = self.class_confusion[c.index()].iter().sum();
            let _ = write!(s, "  {c} {} ({total})", f(*r));
        }
        let _ = writeln!(s);
        let _ = writeln!(s);
        let names: Vec<String> = PhonemeClass::ALL.iter().map(|c| c.name().into()).collect();
        write_confusion(
            &mut s,
            "strict confusion (rows = label, columns = predicted, - = none), frames:",
            &names,
            &self.class_confusion,
            (5, 6),
        );
        let _ = writeln!(s);
        let _ = write!(s, "shape per-shape recall (frames):");
        for (sh, r) in Shape::ALL.iter().zip(self.shape_recall()) {
            let total: usize = self.shape_confusion[sh.index()].iter().sum();
            let _ = write!(s, "  {sh} {} ({total})", f(r));
        }
        let _ = writeln!(s);
        let letters: Vec<String> = Shape::ALL.iter().map(|sh| sh.letter().into()).collect();
        write_confusion(
            &mut s,
            "shape confusion (rows = label, columns = predicted), frames:",
            &letters,
            &self.shape_confusion,
            (3, 7),
        );
        s
    }
}

/// Each label's recall from a confusion table (rows = label, column `i` of row `i` = correct);
/// `None` for a label with no frames.
fn recall<const N: usize>(confusion: &[[usize; N]]) -> Vec<Option<f64>> {
    confusion
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let total: usize = row.iter().sum();
            (total > 0).then(|| row[i] as f64 / total as f64)
        })
        .collect()
}

/// A confusion table under `title`: a header row of `names` and `-` (no prediction), then one
/// row per label; `(label_width, column_width)` in characters.
fn write_confusion<const N: usize>(
    s: &mut String,
    title: &str,
    names: &[String],
    rows: &[[usize; N]],
    (label_width, column_width): (usize, usize),
) {
    let _ = writeln!(s, "{title}");
    let _ = write!(s, "{:<label_width$}", "");
    for name in names {
        let _ = write!(s, "{name:>column_width$}");
    }
    let _ = writeln!(s, "{:>column_width$}", "-");
    for (name, row) in names.iter().zip(rows) {
        let _ = write!(s, "{name:<label_width$}");
        for v in row {
            let _ = write!(s, "{v:>column_width$}");
        }
        let _ = writeln!(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn span(a: f64, b: f64, p: &str) -> PhoneSpan {
        PhoneSpan {
            start_s: a,
            end_s: b,
            phone: p.into(),
        }
    }

    #[test]
    fn grid_sampling_matches_the_reference_scorer() {
        // Frame k's centre is (k + 0.5) × 10 ms; a segment [0.02, 0.05) covers frames 2, 3, 4.
        let v = sample_segments(&[(0.02, 0.05, 1)], 7, 0);
        assert_eq!(v, [0, 0, 1, 1, 1, 0, 0]);
        assert_eq!(grid_frames(0.0699999999), 7);
        assert_eq!(grid_frames(0.0699), 6);
        assert_eq!(grid_frames(0.07), 7);
    }

    #[test]
    fn scores_count_frames_classes_and_tolerance() {
        let align = [
            span(0.0, 0.1, "sil"),
            span(0.1, 0.2, "AA1"),
            span(0.2, 0.3, "K"),
        ];
        let phonemes = [
            Segment {
                start_s: 0.0,
                end_s: 0.12,
                value: PhonemeClass::Sil,
            },
            Segment {
                start_s: 0.12,
                end_s: 0.3,
                value: PhonemeClass::Hot,
            },
        ];
        let cues = [
            Segment {
                start_s: 0.0,
                end_s: 0.1,
                value: Shape::X,
            },
            Segment {
                start_s: 0.1,
                end_s: 0.25,
                value: Shape::D,
            },
            Segment {
                start_s: 0.25,
                end_s: 0.3,
                value: Shape::B,
            },
        ];
        let mut r = EvalReport::new();
        r.add_segments("s1", &align, 0.3, &phonemes, &cues);
        // Strict: 20 frames of sil/AA (K is not a class); 2 AA frames are predicted sil.
        assert_eq!(r.strict.frames, 20);
        assert_eq!(r.strict.correct, 18);
        assert_eq!(r.strict.correct_tolerant, 20);
        // Shapes: 30 frames; K→B is wrong on 5 frames predicted D.
        assert_eq!(r.shapes.frames, 30);
        assert_eq!(r.shapes.correct, 25);
        assert_eq!(r.shapes.correct_tolerant, 27);
        assert_eq!(
            r.class_confusion[PhonemeClass::Hot.index()][PhonemeClass::Sil.index()],
            2
        );
        assert_eq!(r.shape_recall()[Shape::B.index()], Some(0.5));
        assert!(r.table().contains("mouth shape (A-H, X)"));
    }
}
