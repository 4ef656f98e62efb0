//! The transcript front end: text → words → ARPAbet phones, for the forced aligner of the
//! transcript lip-sync (issue 11).
//!
//! [`pronounce`] reads a text out as words ([`normalize`]: numbers, abbreviations, symbols,
//! letters outside ASCII), and gives each every pronunciation the CMU Pronouncing Dictionary
//! has for it ([`dict`]), else one from the letter-to-sound rules ([`lts`]). It never fails:
//! what cannot be read is skipped with a note, and empty text gives no words (the caller
//! decides whether that is an error).

pub(crate) mod dict;
mod fold_table;
pub(crate) mod lts;
pub(crate) mod normalize;
pub(crate) mod phone;

use std::ops::Range;

pub(crate) use phone::Phone;

/// Where a word's pronunciations came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PronunciationSource {
    /// The CMU Pronouncing Dictionary (for "zorblax's" or "CDs", the dictionary's or rules'
    /// stem with the possessive or plural ending added is still counted by its stem's source).
    Dictionary,
    /// The letter-to-sound rules: one pronunciation.
    LetterToSound,
}

/// One word of a transcript.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Word {
    /// The word as spoken, lower case (`doctor` for "Dr.", `u` for the letter of "U.S.").
    pub(crate) text: String,
    /// Byte range of the input text it came from.
    pub(crate) span: Range<usize>,
    /// Every pronunciation, none empty, at least one.
    pub(crate) pronunciations: Vec<Vec<Phone>>,
    /// Where they came from.
    pub(crate) source: PronunciationSource,
}

/// A text read out as words.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Transcript {
    /// The words in order.
    pub(crate) words: Vec<Word>,
    /// One line for each stretch of text skipped (emoji, other scripts, unknown symbols).
    pub(crate) notes: Vec<String>,
}

/// Reads `text` out as words with their pronunciations. Never panics, for any text.
pub(crate) fn pronounce(text: &str) -> Transcript {
    let dict = dict::cmudict();
    let normalized = normalize::normalize(text, &|w| dict.contains(w));
    let words = normalized
        .words
        .into_iter()
        .map(|spoken| {
            let (pronunciations, source) = pronounce_word(dict, &spoken);
            Word {
                text: spoken.text,
                span: spoken.span,
                pronunciations,
                source,
            }
        })
        .collect();
    Transcript {
        words,
        notes: normalized.notes,
    }
}

/// The ending of a possessive or plural after `last`: IH Z after a sibilant, S after another
/// voiceless consonant, Z otherwise (cats, dogs, horses).
fn s_ending(last: Option<Phone>) -> &'static [Phone] {
    use Phone::*;
    match last {
        Some(S | Z | SH | ZH | CH | JH) => &[IH, Z],
        Some(P | T | K | F | TH) => &[S],
        _ => &[Z],
    }
}

fn with_s_ending(pronunciations: Vec<Vec<Phone>>) -> Vec<Vec<Phone>> {
    let mut out: Vec<Vec<Phone>> = Vec::with_capacity(pronunciations.len());
    for mut p in pronunciations {
        p.extend_from_slice(s_ending(p.last().copied()));
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

fn pronounce_word(
    dict: &dict::Dictionary,
    spoken: &normalize::Spoken,
) -> (Vec<Vec<Phone>>, PronunciationSource) {
    let text = spoken.text.as_str();
    if spoken.letter {
        // Letter names are the dictionary's "a." "b." ...; "d's" is "d.'s" or "d." + ending.
        let (letter, plural) = match text.strip_suffix("'s") {
            Some(l) => (l, true),
            None => (text, false),
        };
        if plural {
            let p = dict.lookup(&format!("{letter}.'s"));
            if !p.is_empty() {
                return (p, PronunciationSource::Dictionary);
            }
        }
        let p = dict.lookup(&format!("{letter}."));
        if !p.is_empty() {
            return (
                if plural { with_s_ending(p) } else { p },
                PronunciationSource::Dictionary,
            );
        }
    }
    let p = dict.lookup(text);
    if !p.is_empty() {
        return (p, PronunciationSource::Dictionary);
    }
    // Possessives and plural possessives of words the dictionary has.
    let (stem, ending) = if let Some(stem) = text.strip_suffix("'s") {
        (stem, true)
    } else if let Some(stem) = text.strip_suffix('\'') {
        (stem, false)
    } else {
        (text, false)
    };
    if stem != text {
        let p = dict.lookup(stem);
        if !p.is_empty() {
            return (
                if ending { with_s_ending(p) } else { p },
                PronunciationSource::Dictionary,
            );
        }
    }
    let p = vec![lts::model().pronounce(stem)];
    (
        if ending { with_s_ending(p) } else { p },
        PronunciationSource::LetterToSound,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::strategy::Strategy;

    fn phones(s: &str) -> Vec<Phone> {
        s.split_whitespace()
            .map(|p| Phone::from_arpabet(p).unwrap())
            .collect()
    }

    fn texts(t: &Transcript) -> Vec<&str> {
        t.words.iter().map(|w| w.text.as_str()).collect()
    }

    #[test]
    fn the_briefs_example_with_pronunciations() {
        let text = "Dr. Smith paid $5.50 on the 3rd";
        let t = pronounce(text);
        assert_eq!(
            texts(&t),
            [
                "doctor", "smith", "paid", "five", "dollars", "and", "fifty", "cents", "on", "the",
                "third"
            ]
        );
        assert!(t.notes.is_empty());
        assert!(
            t.words
                .iter()
                .all(|w| w.source == PronunciationSource::Dictionary)
        );
        assert_eq!(&text[t.words[0].span.clone()], "Dr.");
        assert_eq!(&text[t.words[4].span.clone()], "$5.50");
        assert_eq!(
            t.words[0].pronunciations,
            [phones("D AA K T ER"), phones("D AO K T ER")]
        );
        assert_eq!(t.words[10].pronunciations, [phones("TH ER D")]);
    }

    #[test]
    fn every_dictionary_variant_is_offered() {
        let t = pronounce("I read it");
        assert_eq!(
            t.words[1].pronunciations,
            [phones("R EH D"), phones("R IY D")]
        );
        let t = pronounce("1999");
        assert_eq!(texts(&t), ["nineteen", "ninety", "nine"]);
    }

    #[test]
    fn letters_possessives_and_unknown_words() {
        let t = pronounce("U.S. XKCD");
        assert_eq!(texts(&t), ["u", "s", "x", "k", "c", "d"]);
        assert_eq!(t.words[0].pronunciations, [phones("Y UW")]);
        assert_eq!(
            t.words[2].pronunciations,
            [phones("EH K S"), phones("AE K S")]
        );
        // The dictionary has the plural of every letter name ("d.'s", "u.'s").
        let t = pronounce("PDFs GPU's");
        assert_eq!(texts(&t), ["p", "d", "f's", "g", "p", "u's"]);
        assert_eq!(t.words[2].pronunciations, [phones("EH F S")]);
        assert_eq!(t.words[5].pronunciations, [phones("Y UW Z")]);
        // Possessives the dictionary lacks: the stem's pronunciations and the ending.
        let t = pronounce("speech's mouth's kiss's Zorblax's");
        assert_eq!(t.words[0].source, PronunciationSource::Dictionary);
        assert_eq!(t.words[0].pronunciations, [phones("S P IY CH IH Z")]);
        assert_eq!(t.words[1].pronunciations, [phones("M AW TH S")]);
        assert_eq!(t.words[2].pronunciations, [phones("K IH S IH Z")]);
        assert_eq!(t.words[3].source, PronunciationSource::LetterToSound);
        let z = &t.words[3].pronunciations[0];
        assert!(z.ends_with(&phones("S IH Z")), "{z:?}");
        for name in ["Zorblax", "Xiomara", "Blorptastic"] {
            let t = pronounce(name);
            assert_eq!(t.words.len(), 1);
            assert_eq!(
                t.words[0].source,
                PronunciationSource::LetterToSound,
                "{name}"
            );
            assert!(t.words[0].pronunciations[0].iter().any(|p| p.is_vowel()));
        }
    }

    #[test]
    fn empty_and_unreadable_text_gives_no_words() {
        for text in [
            "",
            "   ",
            "\u{1f600}",
            "...",
            "\u{5e9}\u{5dc}\u{5d5}\u{5dd}",
        ] {
            let t = pronounce(text);
            assert!(t.words.is_empty(), "{text:?}: {:?}", t.words);
        }
        assert_eq!(pronounce("\u{1f600}").notes.len(), 1);
    }

    /// Words the normaliser produces for numbers and abbreviations are all in the dictionary
    /// (except "miz" for "Ms.", read by the rules).
    #[test]
    fn number_and_abbreviation_words_are_in_the_dictionary() {
        let t = pronounce(
            "0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 30 40 50 60 70 80 90 100 \
             1,000 1,000,000 1,000,000,000 1,000,000,000,000 1st 2nd 3rd 5th 8th 9th 12th 20th \
             30th 40th 50th 60th 70th 80th 90th 100th 1000th 1990s 1905 3.5 -1 7:05 7:00 \
             $1 $2.01 £2.02 €3 ¥4 50% & + @ = Mr. Mrs. Dr. St. Jr. Sr. etc. vs. e.g. i.e. Jan. \
             Feb. Mar. Apr. Jun. Jul. Aug. Sept. Oct. Nov. Dec. 5 kg 5 km 5 lbs 5 ft 5 mph",
        );
        let rules: Vec<&str> = t
            .words
            .iter()
            .filter(|w| w.source != PronunciationSource::Dictionary)
            .map(|w| w.text.as_str())
            .collect();
        assert!(rules.is_empty(), "{rules:?}");
        let t = pronounce("Ms. Smith");
        assert_eq!(t.words[0].text, "miz");
        assert_eq!(t.words[0].source, PronunciationSource::LetterToSound);
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        /// Any text, including long numbers, emoji, control characters and right-to-left text:
        /// no panic; every word has a span inside the text on character boundaries, a
        /// lower-case spelling and at least one non-empty pronunciation with a vowel or a
        /// syllabic consonant (the dictionary has a few without vowels, e.g. "hmm").
        #[test]
        fn any_text_is_read_without_panicking(
            pieces in proptest::collection::vec(
                proptest::prop_oneof![
                    proptest::prelude::any::<String>(),
                    "[0-9]{1,30}",
                    "[-$£€¥#]?[0-9]{1,4}([.,:][0-9]{1,3}){0,3}(st|nd|rd|th|s|'s|%|¢)?",
                    "[A-Za-z]{1,12}('[a-z]{1,3})?[.]?",
                    "([A-Za-z][.]){1,4}",
                    proptest::sample::select(vec![
                        "99999999999999999999999", "\u{1f600}\u{200d}\u{1f469}", "\u{0}\u{7}\u{1b}[0m",
                        "\u{202e}abc\u{202c}", "שלום עולם", "مرحبا", "\u{301}", "Dr.", "St.", "-",
                        "'", "''", "$", "-$", "1,", ",000", "12:", ":30", "\u{fe0f}", "ǅ", "İ",
                        "\u{ff10}\u{ff11}", "½", "5¢", "¾", "1st.", "No.", "e.g.", " ", "\n",
                    ]).prop_map(|s: &str| s.to_owned()),
                ],
                0..12,
            ),
        ) {
            let text: String = pieces.concat();
            let t = pronounce(&text);
            for w in &t.words {
                proptest::prop_assert!(w.span.start < w.span.end && w.span.end <= text.len());
                proptest::prop_assert!(text.is_char_boundary(w.span.start));
                proptest::prop_assert!(text.is_char_boundary(w.span.end));
                proptest::prop_assert!(!w.text.is_empty());
                proptest::prop_assert!(w.text.bytes().all(|b| b.is_ascii_lowercase() || b == b'\''), "{:?}", w.text);
                proptest::prop_assert!(!w.pronunciations.is_empty());
                for p in &w.pronunciations {
                    proptest::prop_assert!(!p.is_empty());
                    proptest::prop_assert!(!p.contains(&Phone::Sil));
                }
                if w.source == PronunciationSource::LetterToSound {
                    proptest::prop_assert!(w.pronunciations[0].iter().any(|p| p.is_vowel()));
                }
            }
            // Spans are in order.
            for pair in t.words.windows(2) {
                proptest::prop_assert!(pair[0].span.start <= pair[1].span.start);
            }
        }
    }
}
