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

/// Lip-closure counts of the evaluator: M/B/P runs of at least 50 ms, those an A cue
/// overlaps (each widened by 20 ms), A cues, and A cues that overlap no M/B/P run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Closures {
    /// M/B/P label runs (adjacent ones merged) lasting at least 50 ms.
    pub runs: usize,
    /// Those an A cue overlaps within ±20 ms.
    pub caught: usize,
    /// A cues.
    pub a_cues: usize,
    /// A cues overlapping no M/B/P run (of any length) within ±20 ms.
    pub false_cues: usize,
}

impl Closures {
    fn add(&mut self, o: Closures) {
        self.runs += o.runs;
        self.caught += o.caught;
        self.a_cues += o.a_cues;
        self.false_cues += o.false_cues;
    }

    /// Share of the runs caught.
    pub fn caught_rate(&self) -> Option<f64> {
        (self.runs > 0).then(|| self.caught as f64 / self.runs as f64)
    }

    /// Share of the A cues that are false.
    pub fn false_rate(&self) -> Option<f64> {
        (self.a_cues > 0).then(|| self.false_cues as f64 / self.a_cues as f64)
    }
}

/// Shortest M/B/P run counted, seconds.
pub const CLOSURE_MIN_S: f64 = 0.05;
/// Widening of runs and cues, seconds.
pub const CLOSURE_TOLERANCE_S: f64 = 0.02;

/// The closure counts of one file, exactly as `eval_lipsync.py`'s `closure_counts`.
pub fn closure_counts(alignment: &[PhoneSpan], cues: &[Segment<Shape>]) -> Closures {
    let mut runs: Vec<(f64, f64)> = Vec::new();
    for p in alignment {
        if matches!(normalise_phone(&p.phone).as_str(), "M" | "B" | "P") {
            match runs.last_mut() {
                Some(r) if (r.1 - p.start_s).abs() < 1e-6 => r.1 = p.end_s,
                _ => runs.push((p.start_s, p.end_s)),
            }
        }
    }
    let a: Vec<(f64, f64)> = cues
        .iter()
        .filter(|c| c.value == Shape::A && c.end_s > c.start_s)
        .map(|c| (c.start_s, c.end_s))
        .collect();
    let touches = |(cs, ce): (f64, f64), (rs, re): (f64, f64)| {
        cs < re + CLOSURE_TOLERANCE_S && ce > rs - CLOSURE_TOLERANCE_S
    };
    let long: Vec<(f64, f64)> = runs
        .iter()
        .copied()
        .filter(|r| r.1 - r.0 >= CLOSURE_MIN_S - 1e-9)
        .collect();
    Closures {
        runs: long.len(),
        caught: long
            .iter()
            .filter(|&&r| a.iter().any(|&c| touches(c, r)))
            .count(),
        a_cues: a.len(),
        false_cues: a
            .iter()
            .filter(|&&c| !runs.iter().any(|&r| touches(c, r)))
            .count(),
    }
}

/// One speaker's scores.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeakerScores {
    /// Sex from the metadata (may be empty).
    pub sex: String,
    /// Files.
    pub files: usize,
    /// Seconds.
    pub seconds: f64,
    /// Strict 13-class tally.
    pub strict: Tally,
    /// Mouth-shape tally.
    pub shapes: Tally,
    /// Strict confusions: label class × predicted class (13 × 14, the last column "none").
    pub class_confusion: Vec<[usize; 14]>,
    /// Shape confusions: label shape × predicted shape (9 × 10, the last column "none").
    pub shape_confusion: Vec<[usize; 10]>,
    /// Lip closures.
    pub closures: Closures,
}

impl SpeakerScores {
    fn new(sex: &str) -> Self {
        SpeakerScores {
            sex: sex.to_owned(),
            files: 0,
            seconds: 0.0,
            strict: Tally::default(),
            shapes: Tally::default(),
            class_confusion: vec![[0; 14]; 13],
            shape_confusion: vec![[0; 10]; 9],
            closures: Closures::default(),
        }
    }

    fn add(&mut self, o: &SpeakerScores) {
        self.files += o.files;
        self.seconds += o.seconds;
        self.strict.add(o.strict);
        self.shapes.add(o.shapes);
        for (a, b) in self.class_confusion.iter_mut().zip(&o.class_confusion) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        for (a, b) in self.shape_confusion.iter_mut().zip(&o.shape_confusion) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self.closures.add(o.closures);
    }

    /// Recall of each shape (`None` without frames).
    pub fn shape_recall(&self) -> Vec<Option<f64>> {
        recall(&self.shape_confusion)
    }

    /// Precision of each shape: of the frames predicted as it, the share labelled it.
    pub fn shape_precision(&self) -> Vec<Option<f64>> {
        (0..9)
            .map(|s| {
                let col: usize = self.shape_confusion.iter().map(|row| row[s]).sum();
                (col > 0).then(|| self.shape_confusion[s][s] as f64 / col as f64)
            })
            .collect()
    }

    /// The mean of the nine per-shape recalls (balanced shape recall).
    pub fn balanced_recall(&self) -> Option<f64> {
        mean(self.shape_recall().into_iter().flatten())
    }

    /// The mean of the per-shape precisions.
    pub fn balanced_precision(&self) -> Option<f64> {
        mean(self.shape_precision().into_iter().flatten())
    }
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = v.collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Accumulated scores over many files, per speaker.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvalReport {
    /// Per speaker.
    pub speakers: BTreeMap<String, SpeakerScores>,
}

impl EvalReport {
    /// An empty report.
    pub fn new() -> Self {
        EvalReport::default()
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
            "",
            alignment,
            duration_s,
            &result.phonemes,
            &result.mouth_cues,
        );
    }

    /// Scores one file from predicted segments (`sex` is the speaker's, from the metadata).
    pub fn add_segments(
        &mut self,
        speaker: &str,
        sex: &str,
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
        let e = self
            .speakers
            .entry(speaker.to_owned())
            .or_insert_with(|| SpeakerScores::new(sex));
        if e.sex.is_empty() {
            e.sex = sex.to_owned();
        }
        e.strict.add(score(&label_class, &pred_class));
        e.shapes.add(score(&label_shape, &pred_shape));
        for k in 0..n {
            if let Some(l) = label_class[k] {
                let col = pred_class[k].map_or(13, |p| p.index());
                e.class_confusion[l.index()][col] += 1;
            }
            if let Some(l) = label_shape[k] {
                let col = pred_shape[k].map_or(9, |p| p.index());
                e.shape_confusion[l.index()][col] += 1;
            }
        }
        e.closures.add(closure_counts(alignment, cues));
        e.files += 1;
        e.seconds += duration_s;
    }

    /// Merges another report into this one.
    pub fn merge(&mut self, other: &EvalReport) {
        for (k, v) in &other.speakers {
            self.speakers
                .entry(k.clone())
                .or_insert_with(|| SpeakerScores::new(&v.sex))
                .add(v);
        }
    }

    /// Everything pooled over the speakers (sex left empty).
    pub fn pooled(&self) -> SpeakerScores {
        let mut all = SpeakerScores::new("");
        for v in self.speakers.values() {
            all.add(v);
        }
        all
    }

    /// The speakers of one sex, as a report of their own.
    pub fn of_sex(&self, sex: &str) -> EvalReport {
        EvalReport {
            speakers: self
                .speakers
                .iter()
                .filter(|(_, v)| v.sex == sex)
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        }
    }

    /// The sexes present, in order.
    pub fn sexes(&self) -> Vec<String> {
        let set: std::collections::BTreeSet<String> = self
            .speakers
            .values()
            .map(|v| v.sex.clone())
            .filter(|s| !s.is_empty())
            .collect();
        set.into_iter().collect()
    }

    /// Files scored.
    pub fn files(&self) -> usize {
        self.speakers.values().map(|v| v.files).sum()
    }

    fn mean_over_speakers(&self, f: impl Fn(&SpeakerScores) -> Option<f64>) -> Option<f64> {
        mean(self.speakers.values().filter_map(f))
    }

    /// Strict accuracy averaged over speakers.
    pub fn strict_speaker_mean(&self) -> Option<f64> {
        self.mean_over_speakers(|s| s.strict.accuracy())
    }

    /// Shape accuracy averaged over speakers.
    pub fn shape_speaker_mean(&self) -> Option<f64> {
        self.mean_over_speakers(|s| s.shapes.accuracy())
    }

    /// Tolerant shape accuracy averaged over speakers.
    pub fn shape_speaker_mean_tolerant(&self) -> Option<f64> {
        self.mean_over_speakers(|s| s.shapes.accuracy_tolerant())
    }

    /// The headline figures by name (the `summary` of [`EvalReport::to_json`]).
    pub fn summary(&self) -> Vec<(String, Option<f64>)> {
        let all = self.pooled();
        let mut v = vec![
            ("shape_pooled".to_owned(), all.shapes.accuracy()),
            ("shape_macro".to_owned(), self.shape_speaker_mean()),
            ("strict_pooled".to_owned(), all.strict.accuracy()),
            ("strict_macro".to_owned(), self.strict_speaker_mean()),
            ("balanced_recall".to_owned(), all.balanced_recall()),
            ("balanced_precision".to_owned(), all.balanced_precision()),
            ("closures_caught".to_owned(), all.closures.caught_rate()),
            ("closures_false".to_owned(), all.closures.false_rate()),
        ];
        for (s, r) in Shape::ALL.iter().zip(all.shape_recall()) {
            v.push((format!("recall_{s}"), r));
        }
        for (s, p) in Shape::ALL.iter().zip(all.shape_precision()) {
            v.push((format!("precision_{s}"), p));
        }
        for (spk, sc) in &self.speakers {
            v.push((format!("shape_{spk}"), sc.shapes.accuracy()));
        }
        for (spk, sc) in &self.speakers {
            v.push((format!("strict_{spk}"), sc.strict.accuracy()));
        }
        for sex in self.sexes() {
            let r = self.of_sex(&sex);
            let p = r.pooled();
            v.push((format!("shape_macro_{sex}"), r.shape_speaker_mean()));
            v.push((format!("balanced_recall_{sex}"), p.balanced_recall()));
            v.push((format!("closures_caught_{sex}"), p.closures.caught_rate()));
            v.push((format!("closures_false_{sex}"), p.closures.false_rate()));
        }
        v
    }

    /// The report as JSON, with the keys and meanings of `eval_lipsync.py --json` (`strict`,
    /// `viseme`, `closures`, `per_speaker`) plus `per_sex` and `summary`.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::{Map, Value, json};
        let all = self.pooled();
        let shapes_obj = |vals: Vec<Option<f64>>| -> Value {
            let mut m = Map::new();
            for (s, v) in Shape::ALL.iter().zip(vals) {
                m.insert(s.to_string(), json!(v));
            }
            Value::Object(m)
        };
        let closures = |c: &Closures| {
            json!({"runs": c.runs, "caught": c.caught, "a_cues": c.a_cues, "false": c.false_cues,
                   "caught_rate": c.caught_rate(), "false_rate": c.false_rate()})
        };
        let mut per_speaker = Map::new();
        let mut clos_speaker = Map::new();
        for (k, v) in &self.speakers {
            per_speaker.insert(
                k.clone(),
                json!({"files": v.files, "seconds": v.seconds, "sex": v.sex,
                       "strict_acc": v.strict.accuracy(), "strict_acc_tol20": v.strict.accuracy_tolerant(),
                       "viseme_acc": v.shapes.accuracy(), "viseme_acc_tol20": v.shapes.accuracy_tolerant(),
                       "balanced_recall": v.balanced_recall()}),
            );
            clos_speaker.insert(k.clone(), closures(&v.closures));
        }
        let mut closures_all = closures(&all.closures);
        closures_all["per_speaker"] = Value::Object(clos_speaker);
        let mut per_sex = Map::new();
        for sex in self.sexes() {
            let r = self.of_sex(&sex);
            let p = r.pooled();
            per_sex.insert(
                sex,
                json!({"speakers": r.speakers.len(), "viseme_acc": p.shapes.accuracy(),
                       "viseme_macro_speaker": r.shape_speaker_mean(),
                       "strict_acc": p.strict.accuracy(), "strict_macro_speaker": r.strict_speaker_mean(),
                       "balanced_recall": p.balanced_recall(),
                       "closures": closures(&p.closures)}),
            );
        }
        let class_recall: Map<String, Value> = PhonemeClass::ALL
            .iter()
            .zip(recall(&all.class_confusion))
            .map(|(c, r)| (c.name().to_owned(), json!({"recall": r})))
            .collect();
        let summary: Map<String, Value> = self
            .summary()
            .into_iter()
            .map(|(k, v)| (k, json!(v)))
            .collect();
        json!({
            "files": self.files(),
            "seconds": all.seconds,
            "frames": all.shapes.frames,
            "strict": {
                "frames": all.strict.frames,
                "accuracy": all.strict.accuracy(),
                "accuracy_tol20": all.strict.accuracy_tolerant(),
                "macro_speaker": self.strict_speaker_mean(),
                "macro_speaker_tol20": self.mean_over_speakers(|s| s.strict.accuracy_tolerant()),
                "per_class_recall": class_recall,
            },
            "viseme": {
                "frames": all.shapes.frames,
                "accuracy": all.shapes.accuracy(),
                "accuracy_tol20": all.shapes.accuracy_tolerant(),
                "macro_speaker": self.shape_speaker_mean(),
                "macro_speaker_tol20": self.shape_speaker_mean_tolerant(),
                "balanced_recall": all.balanced_recall(),
                "per_shape_recall": shapes_obj(all.shape_recall()),
                "per_shape_precision": shapes_obj(all.shape_precision()),
            },
            "closures": closures_all,
            "per_speaker": per_speaker,
            "per_sex": per_sex,
            "summary": summary,
        })
    }

    /// The human-readable report.
    pub fn table(&self) -> String {
        let f = |x: Option<f64>| x.map_or("n/a".to_owned(), |v| format!("{v:.3}"));
        let all = self.pooled();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "files: {} ({:.1} min, {} frames of 10 ms)",
            self.files(),
            all.seconds / 60.0,
            all.shapes.frames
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
            f(all.strict.accuracy()),
            f(self.strict_speaker_mean()),
            f(all.strict.accuracy_tolerant()),
            f(self.mean_over_speakers(|s| s.strict.accuracy_tolerant()))
        );
        let _ = writeln!(
            s,
            "{:<28} {:>8} {:>8} {:>10} {:>10}",
            "mouth shape (A-H, X)",
            f(all.shapes.accuracy()),
            f(self.shape_speaker_mean()),
            f(all.shapes.accuracy_tolerant()),
            f(self.shape_speaker_mean_tolerant())
        );
        let _ = writeln!(s, "(macro = mean over speakers)");
        let _ = writeln!(
            s,
            "balanced shape recall (mean of the nine): {}   mean precision: {}",
            f(all.balanced_recall()),
            f(all.balanced_precision())
        );
        let _ = writeln!(
            s,
            "lip closures (M/B/P runs >= 50 ms with an A cue, +-20 ms): caught {} of {}; false A cues {} of {}",
            f(all.closures.caught_rate()),
            all.closures.runs,
            f(all.closures.false_rate()),
            all.closures.a_cues
        );
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<14} {:>5} {:>7} {:>4} {:>8} {:>8} {:>10} {:>9} {:>8} {:>7}",
            "speaker",
            "files",
            "min",
            "sex",
            "strict",
            "shape",
            "shape+-20",
            "balanced",
            "caught",
            "false"
        );
        for (spk, v) in &self.speakers {
            let _ = writeln!(
                s,
                "{:<14} {:>5} {:>7.2} {:>4} {:>8} {:>8} {:>10} {:>9} {:>8} {:>7}",
                spk,
                v.files,
                v.seconds / 60.0,
                v.sex,
                f(v.strict.accuracy()),
                f(v.shapes.accuracy()),
                f(v.shapes.accuracy_tolerant()),
                f(v.balanced_recall()),
                f(v.closures.caught_rate()),
                f(v.closures.false_rate())
            );
        }
        for sex in self.sexes() {
            let r = self.of_sex(&sex);
            let p = r.pooled();
            let _ = writeln!(
                s,
                "{:<14} {:>5} {:>7.2} {:>4} {:>8} {:>8} {:>10} {:>9} {:>8} {:>7}",
                format!("sex {sex} (macro)"),
                p.files,
                p.seconds / 60.0,
                sex,
                f(r.strict_speaker_mean()),
                f(r.shape_speaker_mean()),
                f(r.shape_speaker_mean_tolerant()),
                f(p.balanced_recall()),
                f(p.closures.caught_rate()),
                f(p.closures.false_rate())
            );
        }
        let _ = writeln!(s);
        let recall_c = recall(&all.class_confusion);
        let _ = writeln!(s, "strict per-class recall (frames):");
        for (c, r) in PhonemeClass::ALL.iter().zip(&recall_c) {
            let total: usize = all.class_confusion[c.index()].iter().sum();
            let _ = write!(s, "  {c} {} ({total})", f(*r));
        }
        let _ = writeln!(s);
        let _ = writeln!(s);
        let names: Vec<String> = PhonemeClass::ALL.iter().map(|c| c.name().into()).collect();
        write_confusion(
            &mut s,
            "strict confusion (rows = label, columns = predicted, - = none), frames:",
            &names,
            &all.class_confusion,
            (5, 6),
        );
        let _ = writeln!(s);
        let _ = write!(s, "shape per-shape recall (frames):");
        for (sh, r) in Shape::ALL.iter().zip(all.shape_recall()) {
            let total: usize = all.shape_confusion[sh.index()].iter().sum();
            let _ = write!(s, "  {sh} {} ({total})", f(r));
        }
        let _ = writeln!(s);
        let _ = write!(s, "shape per-shape precision:");
        for (sh, p) in Shape::ALL.iter().zip(all.shape_precision()) {
            let _ = write!(s, "  {sh} {}", f(p));
        }
        let _ = writeln!(s);
        let letters: Vec<String> = Shape::ALL.iter().map(|sh| sh.letter().into()).collect();
        write_confusion(
            &mut s,
            "shape confusion (rows = label, columns = predicted), frames:",
            &letters,
            &all.shape_confusion,
            (3, 7),
        );
        s
    }
}

/// Mean and spread of the headline figures over several reports (e.g. training seeds):
/// one line per figure with every report's value, the mean, the standard deviation and the
/// range.
pub fn seed_summary(reports: &[EvalReport]) -> String {
    let mut s = String::new();
    let Some(first) = reports.first() else {
        return s;
    };
    let _ = writeln!(
        s,
        "{:<24} {:>8} {:>8} {:>8}   values",
        "over seeds", "mean", "sd", "range"
    );
    for (i, (name, _)) in first.summary().iter().enumerate() {
        let vals: Vec<f64> = reports
            .iter()
            .filter_map(|r| r.summary().get(i).and_then(|v| v.1))
            .collect();
        if vals.is_empty() {
            continue;
        }
        let m = vals.iter().sum::<f64>() / vals.len() as f64;
        let sd = (vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>()
            / (vals.len().max(2) - 1) as f64)
            .sqrt();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let list: Vec<String> = vals.iter().map(|v| format!("{v:.3}")).collect();
        let _ = writeln!(
            s,
            "{name:<24} {m:>8.3} {sd:>8.3} {:>8.3}   {}",
            hi - lo,
            list.join(" ")
        );
    }
    s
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

    #[test]
    fn closures_are_counted_as_the_reference_scorer_counts_them() {
        let align = [
            span(0.0, 0.1, "sil"),
            span(0.1, 0.13, "M"), // merged with the B after it: one 70 ms run
            span(0.13, 0.17, "B"),
            span(0.17, 0.3, "AA"),
            span(0.3, 0.34, "P"), // 40 ms: too short to count, but not a false closure
            span(0.34, 0.5, "IY"),
            span(0.5, 0.6, "P"), // 100 ms, missed
            span(0.6, 0.8, "sil"),
        ];
        let cue = |a: f64, b: f64, v: Shape| Segment {
            start_s: a,
            end_s: b,
            value: v,
        };
        let cues = [
            cue(0.0, 0.08, Shape::X),
            cue(0.08, 0.12, Shape::A), // touches the M/B run (from 0.08 within 20 ms)
            cue(0.12, 0.3, Shape::D),
            cue(0.3, 0.33, Shape::A), // on the short P: neither caught nor false
            cue(0.33, 0.62, Shape::B),
            cue(0.7, 0.8, Shape::A), // false: 100 ms after the last P
        ];
        let c = closure_counts(&align, &cues);
        assert_eq!(
            c,
            Closures {
                runs: 2,
                caught: 1,
                a_cues: 3,
                false_cues: 1
            }
        );
        assert_eq!(c.caught_rate(), Some(0.5));
        assert_eq!(c.false_rate(), Some(1.0 / 3.0));
        // A cue ending 20 ms before a run does not touch it; 19 ms does.
        let run = [span(0.5, 0.6, "M")];
        assert_eq!(closure_counts(&run, &[cue(0.4, 0.48, Shape::A)]).caught, 0);
        assert_eq!(closure_counts(&run, &[cue(0.4, 0.481, Shape::A)]).caught, 1);
    }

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
        r.add_segments("s1", "F", &align, 0.3, &phonemes, &cues);
        let p = r.pooled();
        // Strict: 20 frames of sil/AA (K is not a class); 2 AA frames are predicted sil.
        assert_eq!(p.strict.frames, 20);
        assert_eq!(p.strict.correct, 18);
        assert_eq!(p.strict.correct_tolerant, 20);
        // Shapes: 30 frames; K→B is wrong on 5 frames predicted D.
        assert_eq!(p.shapes.frames, 30);
        assert_eq!(p.shapes.correct, 25);
        assert_eq!(p.shapes.correct_tolerant, 27);
        assert_eq!(
            p.class_confusion[PhonemeClass::Hot.index()][PhonemeClass::Sil.index()],
            2
        );
        // B: 10 label frames, 5 predicted B (recall 0.5); 5 frames predicted B, all right.
        assert_eq!(p.shape_recall()[Shape::B.index()], Some(0.5));
        assert_eq!(p.shape_precision()[Shape::B.index()], Some(1.0));
        // D predicted on 15 frames, 10 of them labelled D.
        assert_eq!(p.shape_precision()[Shape::D.index()], Some(10.0 / 15.0));
        // Recall of X, D, B: 1, 1, 0.5; the other shapes have no frames.
        assert_eq!(p.balanced_recall(), Some(2.5 / 3.0));
        assert!(r.table().contains("mouth shape (A-H, X)"));
        assert_eq!(r.sexes(), ["F"]);
    }
}
