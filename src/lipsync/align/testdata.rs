//! Test material for the aligner: phone scores made from known phone labels with noise, the
//! shared speech set's labels and texts, synthetic utterances, and word-boundary scoring.

use std::io::Write;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};

use super::{Alignment, PHONES, PhoneScores};
use crate::lipsync::transcript::{Phone, pronounce};

/// How noisy scores are made from a label per frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct Noise {
    /// Chance that a frame's most likely phone is the labelled one.
    pub(super) p_correct: f64,
    /// Of the other frames, the share whose winner is a confusable phone (same mouth shape);
    /// the rest get a random phone.
    pub(super) p_confusable: f64,
    /// Triangular blur of the probability vectors over ±`blur` frames.
    pub(super) blur: usize,
}

/// The brief's noise: the right phone wins 70 % of frames, a confusable or random phone
/// otherwise, blurred over ±2 frames.
pub(super) const BRIEF_NOISE: Noise = Noise {
    p_correct: 0.7,
    p_confusable: 0.5,
    blur: 2,
};

/// Scores at `rate` for per-frame `labels`: every frame's winner (by [`Noise`]) gets a share of
/// 0.4–0.9 of the probability, the rest spread evenly; then blurred; natural log.
pub(super) fn noisy_scores(labels: &[Phone], noise: &Noise, rate: f64, seed: u64) -> PhoneScores {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let n = labels.len();
    let mut probs = vec![0.0; n * PHONES];
    for (t, &label) in labels.iter().enumerate() {
        let winner = if rng.random::<f64>() < noise.p_correct {
            label
        } else if rng.random::<f64>() < noise.p_confusable {
            let alike: Vec<Phone> = Phone::ALL
                .into_iter()
                .filter(|p| *p != label && p.shape() == label.shape())
                .collect();
            if alike.is_empty() {
                Phone::ALL[rng.random_range(0..PHONES)]
            } else {
                alike[rng.random_range(0..alike.len())]
            }
        } else {
            Phone::ALL[rng.random_range(0..PHONES)]
        };
        let share = 0.4 + 0.5 * rng.random::<f64>();
        let row = &mut probs[t * PHONES..(t + 1) * PHONES];
        row.fill((1.0 - share) / (PHONES - 1) as f64);
        row[winner.index()] = share;
    }
    let b = noise.blur as isize;
    let mut out = vec![0.0; n * PHONES];
    for t in 0..n as isize {
        let mut total = 0.0;
        for d in -b..=b {
            let u = t + d;
            if u < 0 || u >= n as isize {
                continue;
            }
            let w = (b + 1 - d.abs()) as f64;
            total += w;
            for q in 0..PHONES {
                out[t as usize * PHONES + q] += w * probs[u as usize * PHONES + q];
            }
        }
        for q in 0..PHONES {
            let v = &mut out[t as usize * PHONES + q];
            *v = (*v / total).ln();
        }
    }
    PhoneScores::new(rate, out).expect("valid scores")
}

/// The label of every frame at `rate` (the span holding the frame's centre) of labelled spans
/// `(start_s, end_s, phone)` covering `duration_s`.
pub(super) fn frame_labels(spans: &[(f64, f64, Phone)], rate: f64, duration_s: f64) -> Vec<Phone> {
    let n = (duration_s * rate).round() as usize;
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    for t in 0..n {
        let centre = (t as f64 + 0.5) / rate;
        while i + 1 < spans.len() && spans[i].1 <= centre {
            i += 1;
        }
        out.push(spans.get(i).map_or(Phone::Sil, |s| s.2));
    }
    out
}

/// Labelled phone spans as another speaker's pronunciation of them: each non-silence span is,
/// with chance `p_substitute`, spoken as a random other non-silence phone, and with chance
/// `p_delete` not at all (its time goes to the span before it), as an accent or a reduction
/// departs from the dictionary the transcript is read with (a non-rhotic speaker's missing R, a
/// reduced vowel). Seeded.
pub(super) fn perturb_pronunciation(
    spans: &[(f64, f64, Phone)],
    p_substitute: f64,
    p_delete: f64,
    seed: u64,
) -> Vec<(f64, f64, Phone)> {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<(f64, f64, Phone)> = Vec::with_capacity(spans.len());
    for &(a, b, phone) in spans {
        if phone == Phone::Sil {
            out.push((a, b, phone));
            continue;
        }
        let u = rng.random::<f64>();
        if u < p_delete {
            if let Some(last) = out.last_mut() {
                last.1 = b;
                continue;
            }
            out.push((a, b, phone));
        } else if u < p_delete + p_substitute {
            let mut other = phone;
            while other == phone || other == Phone::Sil {
                other = Phone::ALL[rng.random_range(0..PHONES)];
            }
            out.push((a, b, other));
        } else {
            out.push((a, b, phone));
        }
    }
    out
}

/// A labelled utterance.
#[derive(Clone, Debug)]
pub(super) struct Utterance {
    pub(super) speaker: String,
    pub(super) text: String,
    pub(super) duration_s: f64,
    pub(super) phones: Vec<(f64, f64, Phone)>,
    /// `(start_s, end_s, word)`.
    pub(super) words: Vec<(f64, f64, String)>,
}

/// The shared speech set (`$LPVOX_SPEECH_DIR`, else `../shared/data/speech`), or `None` after
/// printing one line that `test` was skipped (a failure when `LPVOX_REQUIRE_SHARED` is set, as
/// in CI; the integration tests' `tests/support/shared.rs` does the same).
pub(crate) fn speech_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("LPVOX_SPEECH_DIR")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("LPVOX_SHARED_DIR").map(|d| PathBuf::from(d).join("data/speech"))
        })
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/speech"));
    if dir.is_dir() {
        return Some(dir);
    }
    let required =
        std::env::var_os("LPVOX_REQUIRE_SHARED").is_some_and(|v| !v.is_empty() && v != "0");
    assert!(
        !required,
        "{test}: the shared speech set is needed at {} (LPVOX_REQUIRE_SHARED is set)",
        dir.display()
    );
    let line = format!(
        "skipped {test}: the shared speech set not found at {} (set LPVOX_SPEECH_DIR; LPVOX_REQUIRE_SHARED=1 makes this a failure)\n",
        dir.display()
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
    None
}

fn read_tsv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('\t').map(str::to_owned).collect())
        .collect()
}

/// Every utterance of the set: its text (metadata.tsv), phone labels and word labels.
pub(super) fn load_utterances(dir: &Path) -> Vec<Utterance> {
    let mut folders: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("speech dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("metadata.tsv").is_file())
        .collect();
    folders.sort();
    let mut out = Vec::new();
    for folder in folders {
        for row in read_tsv(&folder.join("metadata.tsv")) {
            let (name, speaker) = (row[0].clone(), row[1].clone());
            let duration_s: f64 = row[4].parse().expect("duration");
            let text = row.get(6).cloned().unwrap_or_default();
            let align = folder.join("align");
            let phones = read_tsv(&align.join(format!("{name}.tsv")))
                .into_iter()
                .map(|r| {
                    let phone = Phone::from_arpabet(&r[2]).unwrap_or(Phone::Sil);
                    (r[0].parse().unwrap(), r[1].parse().unwrap(), phone)
                })
                .collect();
            let words = read_tsv(&align.join(format!("{name}.words.tsv")))
                .into_iter()
                .map(|r| {
                    (
                        r[0].parse().unwrap(),
                        r[1].parse().unwrap(),
                        r[2].to_lowercase(),
                    )
                })
                .collect();
            out.push(Utterance {
                speaker,
                text,
                duration_s,
                phones,
                words,
            });
        }
    }
    out
}

/// Word-boundary agreement: labelled words' starts and ends within 20 and 50 ms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Boundaries {
    /// Boundaries counted (two per labelled word considered).
    pub(super) total: usize,
    /// Of those, paired with an aligned word.
    pub(super) paired: usize,
    pub(super) within_20ms: usize,
    pub(super) within_50ms: usize,
}

impl Boundaries {
    pub(super) fn add(&mut self, o: &Boundaries) {
        self.total += o.total;
        self.paired += o.paired;
        self.within_20ms += o.within_20ms;
        self.within_50ms += o.within_50ms;
    }

    pub(super) fn share_20(&self) -> f64 {
        self.within_20ms as f64 / self.total.max(1) as f64
    }

    pub(super) fn share_50(&self) -> f64 {
        self.within_50ms as f64 / self.total.max(1) as f64
    }
}

/// Pairs of (aligned index, labelled index) of equal words, the longest common subsequence.
pub(super) fn pair_words(aligned: &[&str], labelled: &[&str]) -> Vec<(usize, usize)> {
    let (n, m) = (aligned.len(), labelled.len());
    let mut l = vec![0u32; (n + 1) * (m + 1)];
    let at = |i: usize, j: usize| i * (m + 1) + j;
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            l[at(i, j)] = if aligned[i] == labelled[j] {
                l[at(i + 1, j + 1)] + 1
            } else {
                l[at(i + 1, j)].max(l[at(i, j + 1)])
            };
        }
    }
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while i < n && j < m {
        if aligned[i] == labelled[j] {
            out.push((i, j));
            i += 1;
            j += 1;
        } else if l[at(i + 1, j)] >= l[at(i, j + 1)] {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// Scores the aligned words against the labelled ones, over the labelled words `keep` allows:
/// each paired word's start and end count within 20 / 50 ms; an unpaired or skipped word's two
/// boundaries count as misses.
pub(super) fn score_words(
    alignment: &Alignment,
    labelled: &[(f64, f64, String)],
    keep: &dyn Fn(usize) -> bool,
) -> Boundaries {
    // Compared without leading or trailing apostrophes ('em and em).
    let bare = |w: &str| w.trim_matches('\'').to_owned();
    let a: Vec<String> = alignment.words.iter().map(|w| bare(&w.word)).collect();
    let l: Vec<String> = labelled.iter().map(|w| bare(&w.2)).collect();
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let l: Vec<&str> = l.iter().map(String::as_str).collect();
    let pairs = pair_words(&a, &l);
    let mut b = Boundaries::default();
    for (j, w) in labelled.iter().enumerate() {
        if !keep(j) {
            continue;
        }
        b.total += 2;
        let Some(&(i, _)) = pairs.iter().find(|p| p.1 == j) else {
            continue;
        };
        let aw = &alignment.words[i];
        if aw.skipped {
            continue;
        }
        b.paired += 2;
        for d in [(aw.start_s - w.0).abs(), (aw.end_s - w.1).abs()] {
            if d <= 0.020 + 1e-6 {
                b.within_20ms += 1;
            }
            if d <= 0.050 + 1e-6 {
                b.within_50ms += 1;
            }
        }
    }
    b
}

/// Common words (all in the dictionary) for synthetic utterances.
const WORDS: &[&str] = &[
    "the",
    "of",
    "and",
    "a",
    "to",
    "in",
    "is",
    "you",
    "that",
    "it",
    "he",
    "was",
    "for",
    "on",
    "are",
    "as",
    "with",
    "his",
    "they",
    "at",
    "be",
    "this",
    "have",
    "from",
    "or",
    "one",
    "had",
    "by",
    "word",
    "but",
    "not",
    "what",
    "all",
    "were",
    "we",
    "when",
    "your",
    "can",
    "said",
    "there",
    "use",
    "each",
    "which",
    "she",
    "do",
    "how",
    "their",
    "if",
    "will",
    "up",
    "other",
    "about",
    "out",
    "many",
    "then",
    "them",
    "these",
    "so",
    "some",
    "her",
    "would",
    "make",
    "like",
    "him",
    "into",
    "time",
    "has",
    "look",
    "two",
    "more",
    "write",
    "go",
    "see",
    "number",
    "no",
    "way",
    "could",
    "people",
    "my",
    "than",
    "first",
    "water",
    "been",
    "call",
    "who",
    "oil",
    "its",
    "now",
    "find",
    "long",
    "down",
    "day",
    "did",
    "get",
    "come",
    "made",
    "may",
    "part",
    "robot",
    "voice",
    "mouth",
    "speech",
    "animation",
    "studio",
    "morning",
    "purple",
    "thousand",
    "whisper",
    "bubble",
    "fish",
    "machine",
    "yellow",
    "garden",
    "plastic",
];

/// A synthetic utterance of `n_words` random common words: the first pronunciation of each,
/// phones of 3–14 frames (vowels 5–20), pauses of 5–40 frames before 30 % of words and at both
/// ends. Returns the text, the per-frame labels and each word's (first, end) frame.
pub(super) fn synthetic(n_words: usize, seed: u64) -> (String, Vec<Phone>, Vec<(usize, usize)>) {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let words: Vec<&str> = (0..n_words)
        .map(|_| WORDS[rng.random_range(0..WORDS.len())])
        .collect();
    let text = words.join(" ");
    let transcript = pronounce(&text);
    assert_eq!(transcript.words.len(), n_words);
    let mut labels = Vec::new();
    let mut spans = Vec::with_capacity(n_words);
    let pause = |rng: &mut rand::rngs::ChaCha8Rng, labels: &mut Vec<Phone>| {
        let n = rng.random_range(5..=40);
        labels.extend(std::iter::repeat_n(Phone::Sil, n));
    };
    pause(&mut rng, &mut labels);
    for (i, w) in transcript.words.iter().enumerate() {
        // A pause before 30 % of words, and wherever the word would start with the phone the
        // last one ended with (no evidence of the boundary there).
        if i > 0 && (rng.random::<f64>() < 0.3 || labels.last() == w.pronunciations[0].first()) {
            pause(&mut rng, &mut labels);
        }
        let start = labels.len();
        for &p in &w.pronunciations[0] {
            let n = if p.is_vowel() {
                rng.random_range(5..=20)
            } else {
                rng.random_range(3..=14)
            };
            labels.extend(std::iter::repeat_n(p, n));
        }
        spans.push((start, labels.len()));
    }
    pause(&mut rng, &mut labels);
    (text, labels, spans)
}
