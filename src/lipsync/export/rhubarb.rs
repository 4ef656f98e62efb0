//! The layouts Rhubarb Lip Sync 1.14 writes (`-f tsv`, `-f json`, `-f xml`), byte for byte:
//! two-decimal times, Rhubarb's indentation and ordering, and for TSV the closing line with
//! the clip's end and the rest shape. Integrations built for Rhubarb read these unchanged.

use std::fmt::Write as _;

use crate::lipsync::{Segment, Shape, ShapeSet};

/// Seconds with two decimals, as Rhubarb prints its centisecond times.
pub fn centiseconds(t: f64) -> String {
    format!("{:.2}", (t * 100.0).round() / 100.0)
}

/// `start<TAB>shape` per cue, then `end<TAB>rest` (X, or A for the basic shapes).
pub fn tsv(cues: &[Segment<Shape>], duration_s: f64, shapes: ShapeSet) -> String {
    let mut s = String::new();
    for c in cues {
        let _ = writeln!(s, "{}\t{}", centiseconds(c.start_s), c.value);
    }
    let _ = writeln!(
        s,
        "{}\t{}",
        centiseconds(duration_s),
        shapes.convert(Shape::X)
    );
    s
}

/// Cues to print: the given ones, or one zero-length rest cue when there are none (Rhubarb's
/// `dummyShapeIfEmpty`).
fn cues_or_rest(cues: &[Segment<Shape>], shapes: ShapeSet) -> Vec<Segment<Shape>> {
    if cues.is_empty() {
        vec![Segment {
            start_s: 0.0,
            end_s: 0.0,
            value: shapes.convert(Shape::X),
        }]
    } else {
        cues.to_vec()
    }
}

/// Rhubarb's JSON: metadata (soundFile, duration) and mouthCues, one cue per line.
pub fn json(
    cues: &[Segment<Shape>],
    duration_s: f64,
    sound_file: &str,
    shapes: ShapeSet,
) -> String {
    let mut s = String::from("{\n  \"metadata\": {\n");
    let _ = writeln!(
        s,
        "    \"soundFile\": {},",
        serde_json::to_string(sound_file).expect("strings serialise")
    );
    let _ = writeln!(s, "    \"duration\": {}", centiseconds(duration_s));
    s.push_str("  },\n  \"mouthCues\": [\n");
    let cues = cues_or_rest(cues, shapes);
    for (i, c) in cues.iter().enumerate() {
        let _ = write!(
            s,
            "    {{ \"start\": {}, \"end\": {}, \"value\": \"{}\" }}",
            centiseconds(c.start_s),
            centiseconds(c.end_s),
            c.value
        );
        s.push_str(if i + 1 < cues.len() { ",\n" } else { "\n" });
    }
    s.push_str("  ]\n}\n");
    s
}

/// Escapes XML text and attribute values.
pub fn xml_escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&apos;"),
            c => s.push(c),
        }
    }
    s
}

/// Rhubarb's XML: `<rhubarbResult>` with metadata and one `<mouthCue>` per line.
pub fn xml(cues: &[Segment<Shape>], duration_s: f64, sound_file: &str, shapes: ShapeSet) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<rhubarbResult>\n  <metadata>\n");
    let _ = writeln!(s, "    <soundFile>{}</soundFile>", xml_escape(sound_file));
    let _ = writeln!(s, "    <duration>{}</duration>", centiseconds(duration_s));
    s.push_str("  </metadata>\n  <mouthCues>\n");
    for c in cues_or_rest(cues, shapes) {
        let _ = writeln!(
            s,
            "    <mouthCue start=\"{}\" end=\"{}\">{}</mouthCue>",
            centiseconds(c.start_s),
            centiseconds(c.end_s),
            c.value
        );
    }
    s.push_str("  </mouthCues>\n</rhubarbResult>\n");
    s
}

/// Parses Rhubarb TSV (`start<TAB>shape` lines, the last one the end) back into cues.
pub fn parse_tsv(text: &str) -> Option<(Vec<Segment<Shape>>, f64)> {
    let mut points: Vec<(f64, Shape)> = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let (t, v) = line.split_once('\t')?;
        let shape = Shape::from_letter(v.trim().chars().next()?)?;
        points.push((t.trim().parse().ok()?, shape));
    }
    let (end, _) = points.pop()?;
    let cues = points
        .iter()
        .enumerate()
        .map(|(i, &(start_s, value))| Segment {
            start_s,
            end_s: points.get(i + 1).map_or(end, |p| p.0),
            value,
        })
        .collect();
    Some((cues, end))
}
