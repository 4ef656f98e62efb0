//! Praat TextGrid (long text format) with two interval tiers: `phonemes` (the thirteen-class
//! script) and `mouth` (the mouth cues), for checking the result against the waveform in Praat;
//! in the transcript mode two more, `words` (the words placed, empty intervals between them;
//! words not found in the audio left out) and `phones` (ARPAbet, `sil` for a pause).

use std::fmt::Write as _;

use crate::lipsync::{LipSyncResult, Segment, WordTiming};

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
    if let Some(text) = &result.text {
        s.push_str("tiers? <exists> \nsize = 4 \nitem []: \n");
        tier(&mut s, 1, "phonemes", xmax, &result.phonemes);
        tier(&mut s, 2, "mouth", xmax, &result.mouth_cues);
        tier(&mut s, 3, "words", xmax, &word_intervals(&text.words, xmax));
        tier(&mut s, 4, "phones", xmax, &text.phones);
        return s;
    }
    s.push_str("tiers? <exists> \nsize = 2 \nitem []: \n");
    tier(&mut s, 1, "phonemes", xmax, &result.phonemes);
    tier(&mut s, 2, "mouth", xmax, &result.mouth_cues);
    s
}

/// The words as intervals tiling `0..xmax` (a TextGrid tier has no gaps): empty ones between
/// them, zero-length (skipped) words left out. Quotes are doubled, as Praat escapes them.
fn word_intervals(words: &[WordTiming], xmax: f64) -> Vec<Segment<String>> {
    let mut out = Vec::with_capacity(2 * words.len() + 1);
    let mut at = 0.0;
    for w in words.iter().filter(|w| w.end_s > w.start_s) {
        let start = w.start_s.max(at);
        if start > at {
            out.push(Segment {
                start_s: at,
                end_s: start,
                value: String::new(),
            });
        }
        let end = w.end_s.min(xmax);
        if end > start {
            out.push(Segment {
                start_s: start,
                end_s: end,
                value: w.word.replace('"', "\"\""),
            });
            at = end;
        }
    }
    if at < xmax || out.is_empty() {
        out.push(Segment {
            start_s: at,
            end_s: xmax,
            value: String::new(),
        });
    }
    out
}
