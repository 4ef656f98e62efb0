//! Scoring the transcript mode's word timing (issue 11, `lpvox eval --text`): the share of
//! word starts and ends within 20 ms and 50 ms of the labelled ones.
//!
//! The predicted words (the transcript read out: "etc." may become "et cetera", "21" "twenty
//! one") are paired with the labelled words (`align/<utt>.words.tsv`) by the longest common
//! subsequence of their spellings (lower case, letters, digits and apostrophes); only paired
//! words' boundaries can be right. Recall: paired boundaries within the tolerance over all
//! labelled boundaries (two a word); precision: the same over the boundaries of every word the
//! aligner placed (a skipped word places none).

use std::path::Path;

use crate::error::{Error, Result};
use crate::lipsync::WordTiming;

/// A labelled word: start and end, seconds, and its spelling.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledWord {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// The word.
    pub word: String,
}

/// Reads a word alignment: a header line, then `start_s<TAB>end_s<TAB>word` lines.
pub fn read_words_tsv(path: &Path) -> Result<Vec<LabelledWord>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let fields: Vec<&str> = line.split('\t').collect();
        if line.trim().is_empty() {
            continue;
        }
        let parsed = match fields[..] {
            [s, e, w, ..] => s
                .trim()
                .parse::<f64>()
                .ok()
                .zip(e.trim().parse::<f64>().ok())
                .map(|(s, e)| (s, e, w.trim())),
            _ => None,
        };
        let Some((start_s, end_s, word)) = parsed.filter(|(s, e, _)| s.is_finite() && e >= s)
        else {
            return Err(Error::invalid(
                "word alignment line",
                format!("{}:{}", path.display(), i + 1),
                "expected start_s<TAB>end_s<TAB>word",
            ));
        };
        out.push(LabelledWord {
            start_s,
            end_s,
            word: word.to_owned(),
        });
    }
    Ok(out)
}

/// The `text` column of utterance `id` in a labelled folder's `metadata.tsv` (`None` when the
/// file has no such column or row).
pub fn utterance_text(folder: &Path, id: &str) -> Result<Option<String>> {
    let path = folder.join("metadata.tsv");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split('\t').collect();
    let (Some(utt), Some(col)) = (
        header.iter().position(|h| *h == "utt"),
        header.iter().position(|h| *h == "text"),
    ) else {
        return Ok(None);
    };
    Ok(lines
        .map(|l| l.split('\t').collect::<Vec<_>>())
        .find(|f| f.get(utt) == Some(&id))
        .and_then(|f| f.get(col).map(|t| t.to_string())))
}

/// Word-boundary counts of one or more files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WordBoundaries {
    /// Labelled boundaries (two a labelled word).
    pub labelled: usize,
    /// Predicted boundaries (two a placed word).
    pub predicted: usize,
    /// Paired boundaries within 20 ms.
    pub within_20ms: usize,
    /// Paired boundaries within 50 ms.
    pub within_50ms: usize,
}

impl WordBoundaries {
    /// Adds another tally.
    pub fn add(&mut self, o: WordBoundaries) {
        self.labelled += o.labelled;
        self.predicted += o.predicted;
        self.within_20ms += o.within_20ms;
        self.within_50ms += o.within_50ms;
    }

    fn share(n: usize, d: usize) -> Option<f64> {
        (d > 0).then(|| n as f64 / d as f64)
    }

    /// Share of labelled boundaries within 20 ms.
    pub fn recall_20ms(&self) -> Option<f64> {
        Self::share(self.within_20ms, self.labelled)
    }

    /// Share of labelled boundaries within 50 ms.
    pub fn recall_50ms(&self) -> Option<f64> {
        Self::share(self.within_50ms, self.labelled)
    }

    /// Share of predicted boundaries within 50 ms.
    pub fn precision_50ms(&self) -> Option<f64> {
        Self::share(self.within_50ms, self.predicted)
    }
}

fn spelling(w: &str) -> String {
    w.chars()
        .filter(|c| c.is_alphanumeric() || *c == '\'')
        .flat_map(char::to_lowercase)
        .collect()
}

/// Pairs of (labelled, predicted) indices: the longest common subsequence of the spellings.
fn pair(labelled: &[LabelledWord], predicted: &[WordTiming]) -> Vec<(usize, usize)> {
    let a: Vec<String> = labelled.iter().map(|w| spelling(&w.word)).collect();
    let b: Vec<String> = predicted.iter().map(|w| spelling(&w.word)).collect();
    let (n, m) = (a.len(), b.len());
    // lcs[i][j]: the LCS length of a[i..] and b[j..], row-major (n + 1) × (m + 1).
    let mut lcs = vec![0u32; (n + 1) * (m + 1)];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            lcs[i * (m + 1) + j] = if a[i] == b[j] {
                lcs[(i + 1) * (m + 1) + j + 1] + 1
            } else {
                lcs[(i + 1) * (m + 1) + j].max(lcs[i * (m + 1) + j + 1])
            };
        }
    }
    let (mut i, mut j, mut out) = (0, 0, Vec::new());
    while i < n && j < m {
        if a[i] == b[j] {
            out.push((i, j));
            i += 1;
            j += 1;
        } else if lcs[(i + 1) * (m + 1) + j] >= lcs[i * (m + 1) + j + 1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// The word-boundary counts of one file.
pub fn score_word_boundaries(
    labelled: &[LabelledWord],
    predicted: &[WordTiming],
) -> WordBoundaries {
    let placed = |w: &WordTiming| w.end_s > w.start_s;
    let mut t = WordBoundaries {
        labelled: 2 * labelled.len(),
        predicted: 2 * predicted.iter().filter(|w| placed(w)).count(),
        ..WordBoundaries::default()
    };
    for (i, j) in pair(labelled, predicted) {
        let (l, p) = (&labelled[i], &predicted[j]);
        if !placed(p) {
            continue;
        }
        for d in [(l.start_s - p.start_s).abs(), (l.end_s - p.end_s).abs()] {
            // A hair over the tolerance for the 6-decimal and 3-decimal roundings.
            t.within_20ms += usize::from(d <= 0.020 + 1e-6);
            t.within_50ms += usize::from(d <= 0.050 + 1e-6);
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lw(s: f64, e: f64, w: &str) -> LabelledWord {
        LabelledWord {
            start_s: s,
            end_s: e,
            word: w.into(),
        }
    }

    fn pw(s: f64, e: f64, w: &str) -> WordTiming {
        WordTiming {
            start_s: s,
            end_s: e,
            word: w.into(),
            confidence: 1.0,
            low_confidence: false,
        }
    }

    /// Boundaries count by their distance to the paired word's; words are paired by spelling
    /// in order, so an inserted reading ("et cetera" for "etc.") and a skipped word only lose
    /// their own boundaries.
    #[test]
    fn boundaries_are_counted_against_the_paired_words() {
        let labelled = [
            lw(0.10, 0.40, "Author"),
            lw(0.40, 0.60, "of"),
            lw(0.60, 0.90, "etc."),
            lw(0.90, 1.20, "trail,"),
        ];
        let predicted = [
            pw(0.115, 0.43, "author"), // start 15 ms off, end 30 ms off
            pw(0.43, 0.43, "of"),      // skipped
            pw(0.60, 0.75, "et"),
            pw(0.75, 0.90, "cetera"),
            pw(0.96, 1.20, "trail"), // start 60 ms off, end exact
        ];
        let t = score_word_boundaries(&labelled, &predicted);
        assert_eq!(t.labelled, 8);
        assert_eq!(t.predicted, 8); // four words placed
        assert_eq!(t.within_20ms, 2); // author's start, trail's end
        assert_eq!(t.within_50ms, 3); // and author's end
        assert_eq!(t.recall_50ms(), Some(3.0 / 8.0));
        assert_eq!(t.precision_50ms(), Some(3.0 / 8.0));
        let perfect: Vec<WordTiming> = labelled
            .iter()
            .map(|l| pw(l.start_s, l.end_s, &l.word))
            .collect();
        let t = score_word_boundaries(&labelled, &perfect);
        assert_eq!((t.within_20ms, t.within_50ms, t.labelled), (8, 8, 8));
        assert_eq!(score_word_boundaries(&[], &[]).recall_50ms(), None);
    }

    #[test]
    fn word_alignments_and_metadata_text_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("u.words.tsv");
        std::fs::write(
            &p,
            "start_s\tend_s\tword\n0.130\t0.590\tauthor\n0.590\t0.750\tof\n",
        )
        .unwrap();
        assert_eq!(
            read_words_tsv(&p).unwrap(),
            [lw(0.13, 0.59, "author"), lw(0.59, 0.75, "of")]
        );
        std::fs::write(&p, "start_s\tend_s\tword\n0.5\tx\tof\n").unwrap();
        assert!(read_words_tsv(&p).unwrap_err().to_string().contains(":2"));
        std::fs::write(
            dir.path().join("metadata.tsv"),
            "utt\tspeaker\ttext\na\ts\tHello there.\nb\ts\tBye\n",
        )
        .unwrap();
        assert_eq!(
            utterance_text(dir.path(), "b").unwrap().as_deref(),
            Some("Bye")
        );
        assert_eq!(utterance_text(dir.path(), "c").unwrap(), None);
    }
}
