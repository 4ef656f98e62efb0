//! Colours of the figure and the preview page: the spectrogram's dB scale and one colour per
//! phonetic-script class and per mouth shape (the strips, the Fig. 5 points and the page's
//! cue strips share them).

use crate::lipsync::{PhonemeClass, Shape};

/// An sRGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// Anchors of the spectrogram scale, low to high (matplotlib's "magma", sampled at nine even
/// steps): dark for the floor, light for the loudest bins, perceptually ordered in between.
const MAGMA: [Rgb; 9] = [
    [0, 0, 4],
    [28, 16, 68],
    [79, 18, 123],
    [129, 37, 129],
    [181, 54, 122],
    [229, 80, 100],
    [251, 135, 97],
    [254, 194, 135],
    [252, 253, 191],
];

/// The colour of a position `x` on the dB scale, 0 the floor and 1 the top (clamped; NaN is
/// the floor), by linear interpolation between the magma anchors.
pub fn scale_colour(x: f64) -> Rgb {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    let position = x * (MAGMA.len() - 1) as f64;
    let i = (position.floor() as usize).min(MAGMA.len() - 2);
    let f = position - i as f64;
    let (a, b) = (MAGMA[i], MAGMA[i + 1]);
    std::array::from_fn(|k| {
        (f64::from(a[k]) + f * (f64::from(b[k]) - f64::from(a[k]))).round() as u8
    })
}

/// The formant tracks' colour over the spectrogram (absent from the magma scale).
pub const FORMANT: Rgb = [0, 230, 255];

/// One colour per phonetic-script class, in [`PhonemeClass::ALL`] order: the nine vowels in
/// light tints, m s f in stronger ones, silence pale grey (dark labels read on all of them).
const CLASS_COLOURS: [Rgb; 13] = [
    [255, 187, 120], // hate
    [255, 152, 150], // hat
    [214, 39, 40],   // hot
    [174, 199, 232], // heed
    [152, 223, 138], // head
    [219, 219, 141], // hit
    [197, 176, 213], // hoe
    [247, 182, 210], // hug
    [158, 218, 229], // hoot
    [140, 86, 75],   // m
    [188, 189, 34],  // s
    [23, 190, 207],  // f
    [225, 225, 225], // sil
];

/// One colour per mouth shape, in [`Shape::ALL`] order (A closed is dark red, D wide open
/// bright orange, X rest pale grey).
const SHAPE_COLOURS: [Rgb; 9] = [
    [178, 24, 43],   // A closed (M B P)
    [239, 138, 98],  // B slightly open, teeth
    [253, 219, 120], // C open
    [255, 127, 14],  // D wide open
    [166, 206, 227], // E rounded
    [31, 120, 180],  // F puckered
    [178, 223, 138], // G F V
    [202, 178, 214], // H L
    [230, 230, 230], // X rest
];

/// The colour of a phonetic-script class.
pub fn class_colour(class: PhonemeClass) -> Rgb {
    CLASS_COLOURS[class.index()]
}

/// The colour of a mouth shape.
pub fn shape_colour(shape: Shape) -> Rgb {
    SHAPE_COLOURS[shape.index()]
}

/// `#rrggbb`.
pub fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_runs_dark_to_light_through_its_anchors() {
        assert_eq!(scale_colour(0.0), MAGMA[0]);
        assert_eq!(scale_colour(1.0), MAGMA[8]);
        assert_eq!(scale_colour(0.5), MAGMA[4]);
        assert_eq!(scale_colour(-3.0), MAGMA[0]);
        assert_eq!(scale_colour(f64::NAN), MAGMA[0]);
        assert_eq!(scale_colour(7.0), MAGMA[8]);
        // Halfway between two anchors is their mean.
        assert_eq!(scale_colour(1.0 / 16.0), [14, 8, 36]);
        // Brightness (sum of channels) never falls as the level rises.
        let sum = |c: Rgb| c.iter().map(|&v| u32::from(v)).sum::<u32>();
        for i in 0..1000 {
            let (a, b) = (f64::from(i) / 1000.0, f64::from(i + 1) / 1000.0);
            assert!(sum(scale_colour(a)) <= sum(scale_colour(b)) + 1, "{a}");
        }
    }

    #[test]
    fn every_class_and_shape_has_its_own_colour_none_on_the_scale() {
        let mut all: Vec<Rgb> = PhonemeClass::ALL.iter().map(|&c| class_colour(c)).collect();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 13);
        let mut shapes: Vec<Rgb> = Shape::ALL.iter().map(|&s| shape_colour(s)).collect();
        shapes.sort();
        shapes.dedup();
        assert_eq!(shapes.len(), 9);
        assert!(!MAGMA.contains(&FORMANT));
        assert_eq!(hex([255, 0, 16]), "#ff0010");
        assert_eq!(class_colour(PhonemeClass::Sil), [225, 225, 225]);
    }
}
