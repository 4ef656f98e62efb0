//! Letter-to-sound rules for words the dictionary lacks (names, made-up words, typos): one
//! decision tree per letter, after Black, Lenzo & Pagel, "Issues in building general letter to
//! sound rules" (ESCA Workshop on Speech Synthesis, 1998), trained on CMUdict by
//! `scripts/train_lts.py` (its docstring gives the file layout).
//!
//! Each letter, read left to right, gives nothing, one phone or two ("x" → K S), chosen by its
//! letter's tree from the letters around it and the phones already given for the letters
//! before it. The dictionary words whose hash [`is_held_out`] were kept out of the training, and
//! the tests score the model on them.

use std::sync::OnceLock;

use super::phone::Phone;

/// The shipped model.
static LTS_MODEL: &[u8] = include_bytes!("lts.bin");

const MAGIC: &[u8; 8] = b"LPVXLTS1";
/// Letter feature value beyond either end of the word.
const BEYOND: u8 = 26;
/// Phone feature value of an earlier letter that gave no phone.
const NO_PHONE: u8 = 39;
/// Phone feature value before the word's first letter.
const BEFORE_WORD: u8 = 40;
const LEAF: u16 = 0x8000;
/// Bytes of a question node: the question, then the "no" child's offset (u24).
const QUESTION_BYTES: usize = 5;

/// A letter-to-sound model in the layout `scripts/train_lts.py` writes.
pub(crate) struct LetterToSound {
    /// Letters either side that the trees may ask about.
    window: usize,
    /// What each class gives: zero, one or two phones.
    classes: Vec<Vec<Phone>>,
    /// Offset in `area` of the tree of each letter a..z.
    roots: [usize; 26],
    area: &'static [u8],
}

/// The shipped model, read on first use.
pub(crate) fn model() -> &'static LetterToSound {
    static MODEL: OnceLock<LetterToSound> = OnceLock::new();
    MODEL.get_or_init(|| LetterToSound::new(LTS_MODEL).expect("the shipped lts.bin is well formed"))
}

/// Whether a dictionary word was held out of the model's training: FNV-1a (32-bit) of its
/// bytes is 0 mod 20, the rule of `scripts/train_lts.py`.
#[cfg(test)]
pub(crate) fn is_held_out(word: &str) -> bool {
    let mut h: u32 = 0x811c_9dc5;
    for b in word.bytes() {
        h = (h ^ u32::from(b)).wrapping_mul(0x0100_0193);
    }
    h % 20 == 0
}

fn u16_at(data: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes([*data.get(at)?, *data.get(at + 1)?]))
}

fn u24_at(data: &[u8], at: usize) -> Option<usize> {
    Some(
        usize::from(*data.get(at)?)
            | usize::from(*data.get(at + 1)?) << 8
            | usize::from(*data.get(at + 2)?) << 16,
    )
}

impl LetterToSound {
    /// Reads a model and checks every tree (children inside the file and after their parent,
    /// classes and questions in range), so prediction can neither fail nor loop; `None` when the
    /// file is not a model.
    fn new(data: &'static [u8]) -> Option<LetterToSound> {
        if data.len() < 12 || &data[..8] != MAGIC {
            return None;
        }
        let window = usize::from(data[8]);
        let previous = usize::from(data[9]);
        let class_count = usize::from(u16_at(data, 10)?);
        let mut at = 12;
        let mut classes = Vec::with_capacity(class_count);
        for _ in 0..class_count {
            let n = usize::from(*data.get(at)?);
            let phones = data
                .get(at + 1..at + 1 + n)?
                .iter()
                .map(|&b| Phone::from_index(usize::from(b)).filter(|p| *p != Phone::Sil))
                .collect::<Option<Vec<Phone>>>()?;
            classes.push(phones);
            at += 1 + n;
        }
        let mut roots = [0; 26];
        for r in &mut roots {
            let b = data.get(at..at + 4)?;
            *r = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
            at += 4;
        }
        let model = LetterToSound {
            window,
            classes,
            roots,
            area: &data[at..],
        };
        let features = 2 * window + 1 + previous;
        for root in roots {
            let mut stack = vec![root];
            while let Some(node) = stack.pop() {
                let w = u16_at(model.area, node)?;
                if w & LEAF != 0 {
                    if usize::from(w & !LEAF) >= model.classes.len() {
                        return None;
                    }
                    continue;
                }
                let no = u24_at(model.area, node + 2)?;
                if usize::from(w >> 6) >= features || no <= node + QUESTION_BYTES {
                    return None;
                }
                stack.push(node + QUESTION_BYTES);
                stack.push(no);
            }
        }
        Some(model)
    }

    /// A pronunciation of `word`'s letters a–z (any case; other characters are ignored): never
    /// empty and always with a vowel (AH is put after the first phone of a sequence without
    /// one, and a word without letters gives AH alone).
    pub(crate) fn pronounce(&self, word: &str) -> Vec<Phone> {
        let letters: Vec<u8> = word
            .bytes()
            .filter(u8::is_ascii_alphabetic)
            .map(|b| b.to_ascii_lowercase() - b'a')
            .collect();
        let mut phones = Vec::with_capacity(letters.len() + 2);
        // The last phone each letter gave (the trees' "previous phone" features).
        let mut last = Vec::with_capacity(letters.len());
        for i in 0..letters.len() {
            let given = &self.classes[self.class_of(&letters, i, &last)];
            phones.extend_from_slice(given);
            last.push(given.last().map_or(NO_PHONE, |p| p.index() as u8));
        }
        if !phones.iter().any(|p| p.is_vowel()) {
            phones.insert(phones.len().min(1), Phone::AH);
        }
        phones
    }

    /// The class letter `i` gives, by its tree.
    fn class_of(&self, letters: &[u8], i: usize, last: &[u8]) -> usize {
        let letter_features = 2 * self.window + 1;
        let mut node = self.roots[usize::from(letters[i])];
        // `new` checked every node, so these reads succeed and the walk ends.
        loop {
            let w = u16_at(self.area, node).unwrap_or(LEAF);
            if w & LEAF != 0 {
                return usize::from(w & !LEAF);
            }
            let feature = usize::from(w >> 6);
            let value = (w & 0x3f) as u8;
            let actual = if feature < letter_features {
                (i + feature)
                    .checked_sub(self.window)
                    .and_then(|k| letters.get(k))
                    .copied()
                    .unwrap_or(BEYOND)
            } else {
                let back = feature - letter_features + 1;
                i.checked_sub(back).map_or(BEFORE_WORD, |k| last[k])
            };
            node = if actual == value {
                node + QUESTION_BYTES
            } else {
                u24_at(self.area, node + 2).unwrap_or(0)
            };
            if self.area.len() <= node {
                return 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dict::cmudict;
    use super::*;

    /// Levenshtein distance between two phone sequences.
    fn edit_distance(a: &[Phone], b: &[Phone]) -> usize {
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, pa) in a.iter().enumerate() {
            let mut diagonal = row[0];
            row[0] = i + 1;
            for (j, pb) in b.iter().enumerate() {
                let next = (row[j + 1] + 1)
                    .min(row[j] + 1)
                    .min(diagonal + usize::from(pa != pb));
                diagonal = row[j + 1];
                row[j + 1] = next;
            }
        }
        row[b.len()]
    }

    /// The held-out figures of the shipped model, scored as `scripts/train_lts.py` scores
    /// them: every dictionary word of letters and apostrophes whose hash holds it out (6,247
    /// words), right when equal to any of its variants, phone errors counted against the nearest
    /// variant. Measured: word accuracy 0.630, phone error rate 0.090 (the floors leave room for
    /// a retrained model, not for a worse method).
    #[test]
    fn held_out_words_are_mostly_right() {
        let model = model();
        let (mut words, mut right, mut errors, mut length) = (0usize, 0usize, 0usize, 0usize);
        cmudict().for_each(|w, variants| {
            let eligible = w.bytes().all(|b| b.is_ascii_lowercase() || b == b'\'')
                && w.bytes().any(|b| b.is_ascii_lowercase());
            if !eligible || !is_held_out(w) {
                return;
            }
            let got = model.pronounce(w);
            let (e, len) = variants
                .iter()
                .map(|v| (edit_distance(&got, v), v.len()))
                .min()
                .unwrap_or((got.len(), 0));
            words += 1;
            right += usize::from(e == 0);
            errors += e;
            length += len;
        });
        let accuracy = right as f64 / words as f64;
        let per = errors as f64 / length as f64;
        println!("held-out words {words}: word accuracy {accuracy:.4}, phone error rate {per:.4}");
        assert!(words > 5000, "{words} held-out words");
        assert!(accuracy >= 0.60, "word accuracy {accuracy:.4}");
        assert!(per <= 0.10, "phone error rate {per:.4}");
    }

    fn names(phones: &[Phone]) -> String {
        phones
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(" ")
    }

    #[test]
    fn names_and_made_up_words_are_pronounceable() {
        let model = model();
        for w in [
            "Zorblax",
            "Mcgillicuddy",
            "Xiomara",
            "Qwghlm",
            "brrr",
            "x",
            "zzz",
            "Aaaaaaah",
        ] {
            let p = model.pronounce(w);
            assert!(
                !p.is_empty() && p.iter().any(|p| p.is_vowel()),
                "{w}: {}",
                names(&p)
            );
            assert!(p.len() <= 2 * w.len() + 1, "{w}: {}", names(&p));
        }
        assert_eq!(model.pronounce(""), [Phone::AH]);
        assert_eq!(model.pronounce("'-!"), [Phone::AH]);
        // Plain regular words come out as the dictionary has them.
        let phones = |s: &str| -> Vec<Phone> {
            s.split_whitespace()
                .map(|p| Phone::from_arpabet(p).unwrap())
                .collect()
        };
        assert_eq!(model.pronounce("zorblax"), phones("Z AO R B L AE K S"));
        assert_eq!(model.pronounce("blick"), phones("B L IH K"));
        assert_eq!(model.pronounce("lipsync"), phones("L IH P S IH NG K"));
        // Case does not matter.
        assert_eq!(model.pronounce("XIOMARA"), model.pronounce("xiomara"));
    }

    #[test]
    fn the_held_out_rule_is_fnv1a_mod_20() {
        // FNV-1a 32-bit of "" is 0x811c9dc5 (2166136261 = 1 mod 20); of "a" 0xe40c292c.
        assert!(!is_held_out(""));
        assert_eq!(0xe40c_292c_u32 % 20, 0);
        assert!(is_held_out("a"));
        let held = [
            "the", "of", "and", "to", "in", "hello", "world", "speech", "mouth", "phone",
        ]
        .iter()
        .filter(|w| is_held_out(w))
        .count();
        assert!(held <= 3, "{held}");
    }

    #[test]
    fn a_malformed_model_is_refused() {
        assert!(LetterToSound::new(b"").is_none());
        assert!(LetterToSound::new(b"LPVXLTS1\x04\x02\x01\x00").is_none());
        // A question whose "no" child points backwards would loop: refused.
        let mut m = b"LPVXLTS1\x04\x02\x01\x00\x00".to_vec();
        for _ in 0..26 {
            m.extend_from_slice(&0u32.to_le_bytes());
        }
        let good_len = m.len();
        m.extend_from_slice(&[0x00, 0x80]); // a leaf of class 0 (no phones)
        let leaked: &'static [u8] = Box::leak(m.clone().into_boxed_slice());
        assert!(LetterToSound::new(leaked).is_some());
        m.truncate(good_len);
        m.extend_from_slice(&[0x01, 0x00, 0x00, 0x00, 0x00]);
        let leaked: &'static [u8] = Box::leak(m.into_boxed_slice());
        assert!(LetterToSound::new(leaked).is_none());
    }
}
