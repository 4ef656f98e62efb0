//! The face tracks as CSV: one row per animation frame with its time, shape and the five
//! parameters.

use std::fmt::Write as _;

use super::number;
use crate::lipsync::tracks::shapes_per_frame;
use crate::lipsync::{FaceTracks, Segment, Shape, WordTiming};

/// Header then one row per animation frame.
pub fn write(tracks: &FaceTracks, cues: &[Segment<Shape>]) -> String {
    let shapes = shapes_per_frame(cues, tracks.fps, tracks.len());
    let mut s =
        String::from("frame,time,shape,jawOpen,lipWidth,lipRounding,lowerLipTuck,lipClosure\n");
    for (j, shape) in shapes.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j},{},{},{},{},{},{},{}",
            number(j as f64 / tracks.fps, 6),
            shape,
            number(tracks.jaw_open[j], 4),
            number(tracks.lip_width[j], 4),
            number(tracks.lip_rounding[j], 4),
            number(tracks.lower_lip_tuck[j], 4),
            number(tracks.lip_closure[j], 4),
        );
    }
    s
}

/// The transcript mode's words: a header, then `start,end,word,confidence` per word (seconds
/// to 6 decimals; a word not found in the audio has start = end and confidence 0). A word
/// holding a comma or a quote is quoted, its quotes doubled (RFC 4180).
pub fn words(words: &[WordTiming]) -> String {
    let mut s = String::from("start,end,word,confidence\n");
    for w in words {
        let word = if w.word.contains([',', '"', '\n']) {
            format!("\"{}\"", w.word.replace('"', "\"\""))
        } else {
            w.word.clone()
        };
        let _ = writeln!(
            s,
            "{},{},{},{}",
            number(w.start_s, 6),
            number(w.end_s, 6),
            word,
            number(w.confidence, 3)
        );
    }
    s
}
