//! Praat TextGrid (long text format) with two interval tiers: `phonemes` (the thirteen-class
//! script) and `mouth` (the mouth cues), for checking the result against the waveform in Praat.

use std::fmt::Write as _;

use crate::lipsync::{LipSyncResult, Segment};

fn tier<L: std::fmt::Display>(
    s: &mut String,
    index: usize,
    name: &str,
    xmax: f64,
    segs: &[Segment<L>],
) {
    let _ = writeln!(s, "    item [{index}]:");
    s.push_str("        class = \"IntervalTier\" \n");
    let _ = writeln!(s, "        name = \"{name}\" ");
    s.push_str("        xmin = 0 \n");
    let _ = writeln!(s, "        xmax = {xmax} ");
    let _ = writeln!(s, "        intervals: size = {} ", segs.len());
    for (i, seg) in segs.iter().enumerate() {
        let _ = writeln!(s, "        intervals [{}]:", i + 1);
        let _ = writeln!(s, "            xmin = {} ", seg.start_s);
        let _ = writeln!(s, "            xmax = {} ", seg.end_s);
        let _ = writeln!(s, "            text = \"{}\" ", seg.value);
    }
}

/// The TextGrid text.
pub fn write(result: &LipSyncResult) -> String {
    let xmax = result.duration_s;
    let mut s = String::from("File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n");
    s.push_str("xmin = 0 \n");
    let _ = writeln!(s, "xmax = {xmax} ");
    s.push_str("tiers? <exists> \nsize = 2 \nitem []: \n");
    tier(&mut s, 1, "phonemes", xmax, &result.phonemes);
    tier(&mut s, 2, "mouth", xmax, &result.mouth_cues);
    s
}
