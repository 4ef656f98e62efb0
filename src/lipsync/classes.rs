//! The thirteen reference classes of Lewis's "Synchronized speech" and the nine mouth shapes of
//! Rhubarb Lip Sync / Preston Blair, with the ARPAbet mappings the evaluator uses.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::Error;

/// A reference phoneme class: the vowels of hate hat hot heed head hit hoe hug hoot, the
/// consonants m, s, f, and silence (Lewis, "Synchronized speech").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PhonemeClass {
    /// EY as in "hate".
    Hate,
    /// AE as in "hat".
    Hat,
    /// AA / AO as in "hot".
    Hot,
    /// IY as in "heed".
    Heed,
    /// EH as in "head".
    Head,
    /// IH as in "hit".
    Hit,
    /// OW as in "hoe".
    Hoe,
    /// AH as in "hug".
    Hug,
    /// UW as in "hoot".
    Hoot,
    /// M.
    M,
    /// S.
    S,
    /// F.
    F,
    /// Silence.
    Sil,
}

impl PhonemeClass {
    /// All classes in their canonical order.
    pub const ALL: [PhonemeClass; 13] = [
        PhonemeClass::Hate,
        PhonemeClass::Hat,
        PhonemeClass::Hot,
        PhonemeClass::Heed,
        PhonemeClass::Head,
        PhonemeClass::Hit,
        PhonemeClass::Hoe,
        PhonemeClass::Hug,
        PhonemeClass::Hoot,
        PhonemeClass::M,
        PhonemeClass::S,
        PhonemeClass::F,
        PhonemeClass::Sil,
    ];

    /// The class's name: `hate hat hot heed head hit hoe hug hoot m s f sil`.
    pub fn name(self) -> &'static str {
        match self {
            PhonemeClass::Hate => "hate",
            PhonemeClass::Hat => "hat",
            PhonemeClass::Hot => "hot",
            PhonemeClass::Heed => "heed",
            PhonemeClass::Head => "head",
            PhonemeClass::Hit => "hit",
            PhonemeClass::Hoe => "hoe",
            PhonemeClass::Hug => "hug",
            PhonemeClass::Hoot => "hoot",
            PhonemeClass::M => "m",
            PhonemeClass::S => "s",
            PhonemeClass::F => "f",
            PhonemeClass::Sil => "sil",
        }
    }

    /// Position in [`PhonemeClass::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The class an ARPAbet phone (stress digits allowed, any case) belongs to, if any:
    /// EY AE AA/AO IY EH IH OW AH UW M S F and silence.
    pub fn from_arpabet(phone: &str) -> Option<PhonemeClass> {
        Some(match normalise_phone(phone).as_str() {
            "EY" => PhonemeClass::Hate,
            "AE" => PhonemeClass::Hat,
            "AA" | "AO" => PhonemeClass::Hot,
            "IY" => PhonemeClass::Heed,
            "EH" => PhonemeClass::Head,
            "IH" => PhonemeClass::Hit,
            "OW" => PhonemeClass::Hoe,
            "AH" => PhonemeClass::Hug,
            "UW" => PhonemeClass::Hoot,
            "M" => PhonemeClass::M,
            "S" => PhonemeClass::S,
            "F" => PhonemeClass::F,
            "sil" => PhonemeClass::Sil,
            _ => return None,
        })
    }

    /// The mouth shape drawn for this class (the evaluator's table: vowels as in
    /// [`Shape::from_arpabet`], m → A, s → B, f → G, sil → X).
    pub fn shape(self) -> Shape {
        match self {
            PhonemeClass::Hate | PhonemeClass::Hat | PhonemeClass::Head | PhonemeClass::Hug => {
                Shape::C
            }
            PhonemeClass::Hot => Shape::D,
            PhonemeClass::Heed | PhonemeClass::Hit | PhonemeClass::S => Shape::B,
            PhonemeClass::Hoe => Shape::E,
            PhonemeClass::Hoot => Shape::F,
            PhonemeClass::M => Shape::A,
            PhonemeClass::F => Shape::G,
            PhonemeClass::Sil => Shape::X,
        }
    }
}

/// A phone label as the shared alignments and the evaluator read it: stress digits dropped,
/// upper case, every spelling of silence (`sil sp pau h# <sil> silence` or empty) as `sil`.
pub fn normalise_phone(phone: &str) -> String {
    let p: String = phone
        .trim()
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .collect();
    let upper = p.to_ascii_uppercase();
    match upper.as_str() {
        "" | "SIL" | "SP" | "PAU" | "H#" | "<SIL>" | "SILENCE" | "X" => "sil".to_owned(),
        "SPN" => "spn".to_owned(),
        _ => upper,
    }
}

impl fmt::Display for PhonemeClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PhonemeClass {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        PhonemeClass::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                Error::invalid(
                    "phoneme class",
                    s,
                    "expected one of hate hat hot heed head hit hoe hug hoot m s f sil",
                )
            })
    }
}

impl Serialize for PhonemeClass {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for PhonemeClass {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The nine mouth shapes of Rhubarb Lip Sync (Hanna-Barbera / Preston Blair): A–F basic,
/// G H X extended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Shape {
    /// Closed mouth: M, B, P.
    A,
    /// Slightly open, clenched teeth: most consonants, EE.
    B,
    /// Open: EH, AE, AH, EY.
    C,
    /// Wide open: AA.
    D,
    /// Rounded: AO, ER, OW.
    E,
    /// Puckered: UW, W.
    F,
    /// Upper teeth on the lower lip: F, V.
    G,
    /// Tongue raised: L.
    H,
    /// Rest (idle, mouth closed and relaxed).
    X,
}

impl Shape {
    /// All shapes in their canonical order.
    pub const ALL: [Shape; 9] = [
        Shape::A,
        Shape::B,
        Shape::C,
        Shape::D,
        Shape::E,
        Shape::F,
        Shape::G,
        Shape::H,
        Shape::X,
    ];

    /// The shape's letter.
    pub fn letter(self) -> char {
        b"ABCDEFGHX"[self as usize] as char
    }

    /// Position in [`Shape::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The shape from its letter (either case).
    pub fn from_letter(c: char) -> Option<Shape> {
        Shape::ALL
            .into_iter()
            .find(|s| s.letter() == c.to_ascii_uppercase())
    }

    /// Preston Blair's name for the shape, as Moho switch files use it
    /// (Rhubarb's `--datUsePrestonBlair`): MBP etc E AI O U FV L rest.
    pub fn preston_blair(self) -> &'static str {
        match self {
            Shape::A => "MBP",
            Shape::B => "etc",
            Shape::C => "E",
            Shape::D => "AI",
            Shape::E => "O",
            Shape::F => "U",
            Shape::G => "FV",
            Shape::H => "L",
            Shape::X => "rest",
        }
    }

    /// The evaluator's shape for an ARPAbet phone: AA→D; AE AH AW AY EH EY→C; AO ER OW OY→E;
    /// IH IY→B; UH UW W→F; B M P→A; F V→G; L→H; silence→X; every other consonant→B.
    pub fn from_arpabet(phone: &str) -> Shape {
        match normalise_phone(phone).as_str() {
            "AA" => Shape::D,
            "AE" | "AH" | "AW" | "AY" | "EH" | "EY" => Shape::C,
            "AO" | "ER" | "OW" | "OY" => Shape::E,
            "IH" | "IY" => Shape::B,
            "UH" | "UW" | "W" => Shape::F,
            "B" | "M" | "P" => Shape::A,
            "F" | "V" => Shape::G,
            "L" => Shape::H,
            "sil" => Shape::X,
            _ => Shape::B,
        }
    }

    /// The basic shape (A–F) closest to this one, as Rhubarb 1.14 substitutes when an extended
    /// shape is not in the target set: G→B, H→C, X→A.
    pub fn basic(self) -> Shape {
        match self {
            Shape::G => Shape::B,
            Shape::H => Shape::C,
            Shape::X => Shape::A,
            s => s,
        }
    }

    /// Whether this is one of the extended shapes G, H, X.
    pub fn is_extended(self) -> bool {
        matches!(self, Shape::G | Shape::H | Shape::X)
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.letter())
    }
}

impl Serialize for Shape {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut buf = [0u8; 4];
        s.serialize_str(self.letter().encode_utf8(&mut buf))
    }
}

impl<'de> Deserialize<'de> for Shape {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        let mut chars = s.chars();
        match (chars.next(), chars.next()) {
            (Some(c), None) => Shape::from_letter(c),
            _ => None,
        }
        .ok_or_else(|| serde::de::Error::custom(format!("unknown mouth shape {s:?}")))
    }
}

/// Which extended shapes (G, H, X) may appear in the output, like Rhubarb's `--extendedShapes`.
/// Shapes outside the set become their [`Shape::basic`] substitute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapeSet {
    g: bool,
    h: bool,
    x: bool,
}

impl Default for ShapeSet {
    fn default() -> Self {
        ShapeSet {
            g: true,
            h: true,
            x: true,
        }
    }
}

impl ShapeSet {
    /// Only the basic shapes A–F.
    pub const BASIC: ShapeSet = ShapeSet {
        g: false,
        h: false,
        x: false,
    };

    /// Whether `shape` may appear.
    pub fn contains(self, shape: Shape) -> bool {
        match shape {
            Shape::G => self.g,
            Shape::H => self.h,
            Shape::X => self.x,
            _ => true,
        }
    }

    /// `shape` itself when allowed, else its basic substitute.
    pub fn convert(self, shape: Shape) -> Shape {
        if self.contains(shape) {
            shape
        } else {
            shape.basic()
        }
    }

    /// The extended letters in the set, e.g. `GHX`.
    pub fn extended_letters(self) -> String {
        [(self.g, 'G'), (self.h, 'H'), (self.x, 'X')]
            .into_iter()
            .filter_map(|(on, c)| on.then_some(c))
            .collect()
    }
}

impl FromStr for ShapeSet {
    type Err = Error;
    /// Parses the extended letters (`GHX`, `GX`, ``), in any order and case.
    fn from_str(s: &str) -> Result<Self, Error> {
        let mut set = ShapeSet::BASIC;
        for c in s.chars() {
            match c.to_ascii_uppercase() {
                'G' => set.g = true,
                'H' => set.h = true,
                'X' => set.x = true,
                _ => {
                    return Err(Error::invalid(
                        "extended shapes",
                        format!("{s:?}"),
                        "expected letters from GHX (or empty for the basic shapes A-F)",
                    ));
                }
            }
        }
        Ok(set)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_names_are_the_papers_and_round_trip() {
        let names: Vec<&str> = PhonemeClass::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(
            names.join(" "),
            "hate hat hot heed head hit hoe hug hoot m s f sil"
        );
        for c in PhonemeClass::ALL {
            assert_eq!(c.name().parse::<PhonemeClass>().unwrap(), c);
            assert_eq!(PhonemeClass::ALL[c.index()], c);
        }
        assert!("hut".parse::<PhonemeClass>().is_err());
    }

    #[test]
    fn arpabet_mapping_follows_the_evaluator() {
        assert_eq!(PhonemeClass::from_arpabet("AO1"), Some(PhonemeClass::Hot));
        assert_eq!(PhonemeClass::from_arpabet("aa"), Some(PhonemeClass::Hot));
        assert_eq!(PhonemeClass::from_arpabet("pau"), Some(PhonemeClass::Sil));
        assert_eq!(PhonemeClass::from_arpabet("K"), None);
        assert_eq!(Shape::from_arpabet("AA"), Shape::D);
        assert_eq!(Shape::from_arpabet("AO"), Shape::E);
        assert_eq!(Shape::from_arpabet("W"), Shape::F);
        assert_eq!(Shape::from_arpabet("V"), Shape::G);
        assert_eq!(Shape::from_arpabet("L"), Shape::H);
        assert_eq!(Shape::from_arpabet("P"), Shape::A);
        assert_eq!(Shape::from_arpabet("K"), Shape::B);
        assert_eq!(Shape::from_arpabet("spn"), Shape::B);
        assert_eq!(Shape::from_arpabet(""), Shape::X);
        // Every class's shape is the shape of the phones it stands for.
        for (phone, class) in [("EY", "hate"), ("AE", "hat"), ("IY", "heed"), ("OW", "hoe")] {
            let c: PhonemeClass = class.parse().unwrap();
            assert_eq!(c.shape(), Shape::from_arpabet(phone));
        }
    }

    #[test]
    fn basic_set_substitutes_like_rhubarb() {
        let basic: ShapeSet = "".parse().unwrap();
        assert_eq!(basic, ShapeSet::BASIC);
        assert_eq!(basic.convert(Shape::G), Shape::B);
        assert_eq!(basic.convert(Shape::H), Shape::C);
        assert_eq!(basic.convert(Shape::X), Shape::A);
        assert_eq!(basic.convert(Shape::D), Shape::D);
        let gx: ShapeSet = "xg".parse().unwrap();
        assert_eq!(gx.extended_letters(), "GX");
        assert_eq!(gx.convert(Shape::H), Shape::C);
        assert!("GHQ".parse::<ShapeSet>().is_err());
        assert_eq!(ShapeSet::default().extended_letters(), "GHX");
    }
}
