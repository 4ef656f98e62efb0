//! The 39 ARPAbet phones of the CMU Pronouncing Dictionary, without stress, and silence.

use std::fmt;

use crate::lipsync::classes::{PhonemeClass, Shape};

/// An ARPAbet phone as the CMU Pronouncing Dictionary writes it, stress dropped, or silence.
/// The order (alphabetical, then [`Phone::Sil`]) is the one of the shipped dictionary and
/// letter-to-sound model files: a phone's byte there is its [`Phone::index`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum Phone {
    AA,
    AE,
    AH,
    AO,
    AW,
    AY,
    B,
    CH,
    D,
    DH,
    EH,
    ER,
    EY,
    F,
    G,
    HH,
    IH,
    IY,
    JH,
    K,
    L,
    M,
    N,
    NG,
    OW,
    OY,
    P,
    R,
    S,
    SH,
    T,
    TH,
    UH,
    UW,
    V,
    W,
    Y,
    Z,
    ZH,
    /// Silence (a pause between words).
    Sil,
}

/// Names in [`Phone::ALL`] order (the variants are the ARPAbet symbols).
const NAMES: [&str; 40] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH",
    "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH",
    "UW", "V", "W", "Y", "Z", "ZH", "sil",
];

impl Phone {
    /// Every phone, the 39 ARPAbet phones in alphabetical order then silence.
    pub(crate) const ALL: [Phone; 40] = {
        use Phone::*;
        [
            AA, AE, AH, AO, AW, AY, B, CH, D, DH, EH, ER, EY, F, G, HH, IH, IY, JH, K, L, M, N, NG,
            OW, OY, P, R, S, SH, T, TH, UH, UW, V, W, Y, Z, ZH, Sil,
        ]
    };

    /// The ARPAbet symbol (upper case, no stress), `sil` for silence.
    pub(crate) fn name(self) -> &'static str {
        NAMES[self.index()]
    }

    /// Position in [`Phone::ALL`].
    pub(crate) fn index(self) -> usize {
        self as usize
    }

    /// The phone at `index` in [`Phone::ALL`].
    pub(crate) fn from_index(index: usize) -> Option<Phone> {
        Phone::ALL.get(index).copied()
    }

    /// The phone an ARPAbet symbol names: any case, with or without a stress digit (`AH0`,
    /// `ih2`); `sil` and the other spellings of silence the evaluator accepts (`sp pau h#`,
    /// see [`crate::lipsync::classes::normalise_phone`]) give [`Phone::Sil`].
    pub(crate) fn from_arpabet(symbol: &str) -> Option<Phone> {
        let s = symbol.trim();
        // At most one stress digit, at the end (CMUdict writes 0, 1 or 2).
        let s = match s.as_bytes().last() {
            Some(b'0'..=b'2') => &s[..s.len() - 1],
            _ => s,
        };
        if s.is_empty() || s.len() > 7 {
            return None;
        }
        let upper = s.to_ascii_uppercase();
        if let Some(i) = NAMES[..39].iter().position(|n| *n == upper) {
            return Phone::from_index(i);
        }
        match upper.as_str() {
            "SIL" | "SP" | "PAU" | "H#" | "<SIL>" | "SILENCE" => Some(Phone::Sil),
            _ => None,
        }
    }

    /// Whether the phone is a vowel (AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW).
    pub(crate) fn is_vowel(self) -> bool {
        use Phone::*;
        matches!(
            self,
            AA | AE | AH | AO | AW | AY | EH | ER | EY | IH | IY | OW | OY | UH | UW
        )
    }

    /// The thirteen-class label of the phone, if it has one (the evaluator's table,
    /// [`PhonemeClass::from_arpabet`]): the paper's vowels EY AE AA/AO IY EH IH OW AH UW, the
    /// consonants M S F and silence; every other phone has none.
    pub(crate) fn class(self) -> Option<PhonemeClass> {
        use Phone::*;
        Some(match self {
            EY => PhonemeClass::Hate,
            AE => PhonemeClass::Hat,
            AA | AO => PhonemeClass::Hot,
            IY => PhonemeClass::Heed,
            EH => PhonemeClass::Head,
            IH => PhonemeClass::Hit,
            OW => PhonemeClass::Hoe,
            AH => PhonemeClass::Hug,
            UW => PhonemeClass::Hoot,
            M => PhonemeClass::M,
            S => PhonemeClass::S,
            F => PhonemeClass::F,
            Sil => PhonemeClass::Sil,
            _ => return None,
        })
    }

    /// The mouth shape of the phone (the evaluator's table, [`Shape::from_arpabet`]): AA→D;
    /// AE AH AW AY EH EY→C; AO ER OW OY→E; IH IY→B; UH UW W→F; B M P→A; F V→G; L→H;
    /// silence→X; every other consonant→B.
    pub(crate) fn shape(self) -> Shape {
        use Phone::*;
        match self {
            AA => Shape::D,
            AE | AH | AW | AY | EH | EY => Shape::C,
            AO | ER | OW | OY => Shape::E,
            IH | IY => Shape::B,
            UH | UW | W => Shape::F,
            B | M | P => Shape::A,
            F | V => Shape::G,
            L => Shape::H,
            Sil => Shape::X,
            CH | D | DH | G | HH | JH | K | N | NG | R | S | SH | T | TH | Y | Z | ZH => Shape::B,
        }
    }
}

impl fmt::Display for Phone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_index_and_parse_round_trip() {
        assert_eq!(Phone::ALL.len(), 40);
        for (i, p) in Phone::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(Phone::from_index(i), Some(p));
            assert_eq!(Phone::from_arpabet(p.name()), Some(p), "{p}");
            assert_eq!(Phone::from_arpabet(&p.name().to_ascii_lowercase()), Some(p));
        }
        assert_eq!(Phone::from_index(40), None);
        // The ARPAbet symbols in alphabetical order, as the dictionary file stores them.
        let names: Vec<&str> = Phone::ALL[..39].iter().map(|p| p.name()).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        assert_eq!(names, sorted);
    }

    #[test]
    fn stress_digits_case_and_silence_spellings_are_accepted() {
        assert_eq!(Phone::from_arpabet("AH0"), Some(Phone::AH));
        assert_eq!(Phone::from_arpabet("ah1"), Some(Phone::AH));
        assert_eq!(Phone::from_arpabet(" Ey2 "), Some(Phone::EY));
        assert_eq!(Phone::from_arpabet("zh"), Some(Phone::ZH));
        assert_eq!(Phone::from_arpabet("sil"), Some(Phone::Sil));
        assert_eq!(Phone::from_arpabet("SP"), Some(Phone::Sil));
        assert_eq!(Phone::from_arpabet("pau"), Some(Phone::Sil));
        for bad in ["", "AH3", "AH01", "X", "AX", "Q", "1", "AHH", "ÄH", "A H"] {
            assert_eq!(Phone::from_arpabet(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn vowels_are_the_fifteen_arpabet_vowels() {
        let vowels: Vec<&str> = Phone::ALL
            .iter()
            .filter(|p| p.is_vowel())
            .map(|p| p.name())
            .collect();
        assert_eq!(
            vowels,
            [
                "AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH",
                "UW"
            ]
        );
    }

    /// `class()` and `shape()` agree with the evaluator's string tables for every phone, with
    /// and without stress digits.
    #[test]
    fn class_and_shape_agree_with_the_evaluator_tables_for_every_phone() {
        for p in Phone::ALL {
            for spelling in [p.name().to_owned(), format!("{}1", p.name())] {
                assert_eq!(
                    p.class(),
                    PhonemeClass::from_arpabet(&spelling),
                    "{spelling}"
                );
                assert_eq!(p.shape(), Shape::from_arpabet(&spelling), "{spelling}");
            }
        }
        // The thirteen classes are all reached, and each from the phones the paper names.
        let classes: std::collections::BTreeSet<_> =
            Phone::ALL.iter().filter_map(|p| p.class()).collect();
        assert_eq!(classes.len(), 13);
        assert_eq!(Phone::AO.class(), Some(PhonemeClass::Hot));
        assert_eq!(Phone::B.class(), None);
        let shapes: std::collections::BTreeSet<_> = Phone::ALL.iter().map(|p| p.shape()).collect();
        assert_eq!(shapes.len(), 9);
    }
}
