//! lpvox JSON: one object
//! `{"metadata": {"soundFile", "duration", "sampleRate", "frameRate", "fps"},
//!   "frames": [{"time", "gain", "error", "voiced", "best", "bestDistance", "second", "secondDistance"}],
//!   "phonemes": [{"start", "end", "phoneme"}], "mouthCues": [{"start", "end", "value"}],
//!   "words": [{"start", "end", "word", "confidence"}], "phones": [{"start", "end", "phone"}],
//!   "tracks": {"fps", "jawOpen": [...], "lipWidth": [...], "lipRounding": [...],
//!              "lowerLipTuck": [...], "lipClosure": [...]}}`,
//! one record per line; `words` and `phones` (ARPAbet, `sil` for a pause) only in the
//! transcript mode ([`crate::lipsync::TextTiming`]; a word not found in the audio has
//! `start == end` and confidence 0). Times in seconds (6 decimals: boundaries shared by neighbouring
//! segments print identically, so the segments tile the file).

use std::fmt::Write as _;
use std::io::{self, Write};

use super::{OutputInfo, flush_if_full, number, push_number};
use crate::lipsync::{LipSyncResult, Segment};

fn quoted(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialise")
}

fn array(s: &mut String, name: &str, values: &[f64], last: bool) {
    let _ = write!(s, "    {}: [", quoted(name));
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        push_number(s, *v, 4);
    }
    s.push_str(if last { "]\n" } else { "],\n" });
}

/// The JSON text.
pub fn write(r: &LipSyncResult, info: &OutputInfo) -> String {
    let mut out = Vec::with_capacity(200 + r.frames.len() * 140 + r.tracks.len() * 40);
    write_to(r, info, &mut out).expect("writing to memory");
    String::from_utf8(out).expect("the writer writes UTF-8")
}

/// Writes the JSON to `out` a piece at a time (the frames are the bulk of it: about 180
/// bytes each), never holding the whole text.
pub fn write_to(r: &LipSyncResult, info: &OutputInfo, out: &mut dyn Write) -> io::Result<()> {
    let mut s = String::with_capacity(super::FLUSH_BYTES + 1024);
    s.push_str("{\n  \"metadata\": {\n");
    let _ = writeln!(s, "    \"soundFile\": {},", quoted(&info.sound_file));
    let _ = writeln!(s, "    \"duration\": {},", number(r.duration_s, 6));
    let _ = writeln!(s, "    \"sampleRate\": {},", r.sample_rate_hz);
    let _ = writeln!(s, "    \"frameRate\": {},", number(r.frame_rate_hz, 6));
    let _ = writeln!(s, "    \"fps\": {}", number(r.fps, 6));
    s.push_str("  },\n  \"frames\": [\n");
    for (i, f) in r.frames.iter().enumerate() {
        let c = &f.candidates;
        s.push_str("    {\"time\": ");
        push_number(&mut s, f.time_s, 6);
        s.push_str(", \"gain\": ");
        s.push_str(&number_sig(f.gain));
        s.push_str(", \"error\": ");
        push_number(&mut s, f.error, 6);
        s.push_str(if f.voiced {
            ", \"voiced\": true, \"best\": \""
        } else {
            ", \"voiced\": false, \"best\": \""
        });
        s.push_str(c.best.name());
        s.push_str("\", \"bestDistance\": ");
        push_number(&mut s, c.best_distance, 4);
        s.push_str(", \"second\": \"");
        s.push_str(c.second.name());
        s.push_str("\", \"secondDistance\": ");
        push_number(&mut s, c.second_distance, 4);
        s.push('}');
        s.push_str(if i + 1 < r.frames.len() { ",\n" } else { "\n" });
        flush_if_full(&mut s, out)?;
    }
    s.push_str("  ],\n  \"phonemes\": [\n");
    segments(&mut s, &r.phonemes, "phoneme");
    flush_if_full(&mut s, out)?;
    s.push_str("  ],\n  \"mouthCues\": [\n");
    segments(&mut s, &r.mouth_cues, "value");
    flush_if_full(&mut s, out)?;
    if let Some(text) = &r.text {
        s.push_str("  ],\n  \"words\": [\n");
        for (i, w) in text.words.iter().enumerate() {
            let _ = write!(
                s,
                "    {{\"start\": {}, \"end\": {}, \"word\": {}, \"confidence\": {}}}",
                number(w.start_s, 6),
                number(w.end_s, 6),
                quoted(&w.word),
                number(w.confidence, 3)
            );
            s.push_str(if i + 1 < text.words.len() {
                ",\n"
            } else {
                "\n"
            });
            flush_if_full(&mut s, out)?;
        }
        s.push_str("  ],\n  \"phones\": [\n");
        segments(&mut s, &text.phones, "phone");
        flush_if_full(&mut s, out)?;
    }
    s.push_str("  ],\n  \"tracks\": {\n");
    let _ = writeln!(s, "    \"fps\": {},", number(r.fps, 6));
    let t = &r.tracks;
    array(&mut s, "jawOpen", &t.jaw_open, false);
    array(&mut s, "lipWidth", &t.lip_width, false);
    array(&mut s, "lipRounding", &t.lip_rounding, false);
    array(&mut s, "lowerLipTuck", &t.lower_lip_tuck, false);
    array(&mut s, "lipClosure", &t.lip_closure, true);
    s.push_str("  }\n}\n");
    out.write_all(s.as_bytes())
}

/// Six significant digits (gains span many decades).
/// One line per segment, `{"start": …, "end": …, "<key>": "<label>"}`, comma-separated.
fn segments<L: std::fmt::Display>(s: &mut String, items: &[Segment<L>], key: &str) {
    for (i, item) in items.iter().enumerate() {
        let _ = write!(
            s,
            "    {{\"start\": {}, \"end\": {}, \"{key}\": \"{}\"}}",
            number(item.start_s, 6),
            number(item.end_s, 6),
            item.value
        );
        s.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
    }
}

fn number_sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return "0".into();
    }
    let decimals = (5 - x.abs().log10().floor() as i32).clamp(0, 15) as usize;
    number(x, decimals)
}
