//! The full phone set of the shared alignments: the 39 ARPAbet phones without stress (CMUdict)
//! plus silence. The network classifier scores every one of them per frame; the thirteen
//! paper classes and the nine mouth shapes are sums of phone posteriors
//! (`PHONE_CLASS`, `PHONE_SHAPE`).

use super::classes::{PhonemeClass, Shape, normalise_phone};

/// Phones in the network's output order: silence first, then ARPAbet in alphabetical order.
pub const PHONES: [&str; 40] = [
    "sil", "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G",
    "HH", "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH",
    "UH", "UW", "V", "W", "Y", "Z", "ZH",
];

/// Number of phones.
pub const PHONE_COUNT: usize = PHONES.len();

/// The index of a phone label (stress digits and case ignored, every spelling of silence is
/// `sil`), or `None` for a label outside the set (e.g. `spn`, spoken noise).
pub fn phone_index(label: &str) -> Option<usize> {
    let p = normalise_phone(label);
    PHONES.iter().position(|&q| q == p)
}

/// The class of each phone (`None`: the phone is not one of the thirteen classes).
pub fn phone_class(phone: usize) -> Option<PhonemeClass> {
    PhonemeClass::from_arpabet(PHONES[phone])
}

/// The mouth shape of each phone, as the evaluator draws it ([`Shape::from_arpabet`]).
pub fn phone_shape(phone: usize) -> Shape {
    Shape::from_arpabet(PHONES[phone])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_set_is_the_shared_labels_and_maps_like_the_evaluator() {
        // The shared README's list, in its order.
        let listed = "AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P \
                      R S SH T TH UH UW V W Y Z ZH";
        let ours: Vec<&str> = PHONES[1..].to_vec();
        assert_eq!(
            ours.join(" "),
            listed.split_whitespace().collect::<Vec<_>>().join(" ")
        );
        assert_eq!(phone_index("AH0"), Some(3));
        assert_eq!(phone_index("pau"), Some(0), "silence is phone 0");
        assert_eq!(phone_index("spn"), None);
        assert_eq!(
            phone_class(phone_index("AO").unwrap()),
            Some(PhonemeClass::Hot)
        );
        assert_eq!(phone_class(phone_index("K").unwrap()), None);
        assert_eq!(phone_shape(phone_index("W").unwrap()), Shape::F);
        assert_eq!(phone_shape(phone_index("K").unwrap()), Shape::B);
        assert_eq!(phone_shape(0), Shape::X);
        let closures: Vec<&str> = (0..PHONE_COUNT)
            .filter(|&p| phone_shape(p) == Shape::A)
            .map(|p| PHONES[p])
            .collect();
        assert_eq!(closures, ["B", "M", "P"]);
        // Every shape and every class is reachable from some phone.
        for s in Shape::ALL {
            assert!((0..PHONE_COUNT).any(|p| phone_shape(p) == s), "{s}");
        }
        for c in PhonemeClass::ALL {
            assert!((0..PHONE_COUNT).any(|p| phone_class(p) == Some(c)), "{c}");
        }
    }
}
