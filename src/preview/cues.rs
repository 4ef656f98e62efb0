//! Reading the second mouth's cues (`lpvox preview --cues FILE`): Rhubarb Lip Sync's TSV
//! (`start<TAB>shape` per line, as `rhubarb -f tsv` and `lpvox lipsync -f rhubarb-tsv` write)
//! or JSON (`{"mouthCues": [{"start", "end", "value"}]}`, which both Rhubarb's `-f json` and
//! lpvox's own JSON have).

use std::path::Path;

use crate::error::{Error, Result};
use crate::lipsync::{Segment, Shape};

/// Cues read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct CueFile {
    /// The cues in time order; each lasts until the next starts (a TSV's last cue, its closing
    /// rest, lasts until `end_s`).
    pub cues: Vec<Segment<Shape>>,
    /// The end of the last cue, seconds.
    pub end_s: f64,
}

/// Reads a cue file: JSON when its first character is `{`, otherwise TSV. `duration_s` (the
/// recording's) extends the last cue of a TSV, whose last line starts the closing rest.
pub fn read_cue_file(path: &Path, duration_s: f64) -> Result<CueFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let parse = |reason: String| Error::Parse {
        path: path.into(),
        reason,
    };
    let text = String::from_utf8(bytes).map_err(|_| {
        parse("not a cue file: not UTF-8 text (expected Rhubarb TSV or JSON, or lpvox JSON)".into())
    })?;
    let text = text.trim_start_matches('\u{feff}');
    let cues = if text.trim_start().starts_with('{') {
        parse_json(text).map_err(parse)?
    } else {
        parse_tsv(text, duration_s).map_err(parse)?
    };
    let end_s = cues.last().map_or(0.0, |c| c.end_s);
    Ok(CueFile { cues, end_s })
}

fn shape_of(value: &str) -> Option<Shape> {
    let mut chars = value.trim().chars();
    match (chars.next(), chars.next()) {
        (Some(c), None) => Shape::from_letter(c),
        _ => None,
    }
}

/// Rhubarb TSV: each line a cue's start and shape; the last line starts the closing rest.
pub fn parse_tsv(text: &str, duration_s: f64) -> std::result::Result<Vec<Segment<Shape>>, String> {
    let mut starts: Vec<(f64, Shape)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        if line.trim().is_empty() {
            continue;
        }
        let Some((t, v)) = line.split_once('\t') else {
            return Err(format!(
                "line {line_no}: expected `start<TAB>shape` (Rhubarb TSV), got `{}`",
                line.chars().take(40).collect::<String>()
            ));
        };
        let start: f64 = t
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite() && *x >= 0.0)
            .ok_or_else(|| format!("line {line_no}: `{}` is not a time in seconds", t.trim()))?;
        let shape = shape_of(v).ok_or_else(|| {
            format!(
                "line {line_no}: `{}` is not a mouth shape (A-H or X)",
                v.trim()
            )
        })?;
        if let Some(&(before, _)) = starts.last() {
            if start < before {
                return Err(format!(
                    "line {line_no}: {start} s is before the previous cue's {before} s"
                ));
            }
        }
        starts.push((start, shape));
    }
    if starts.is_empty() {
        return Err("no cues (expected Rhubarb TSV or JSON, or lpvox JSON)".into());
    }
    let last_start = starts.last().map_or(0.0, |s| s.0);
    let end = duration_s.max(last_start);
    Ok(starts
        .iter()
        .enumerate()
        .map(|(i, &(start_s, value))| Segment {
            start_s,
            end_s: starts.get(i + 1).map_or(end, |next| next.0),
            value,
        })
        .collect())
}

/// Rhubarb or lpvox JSON: the `mouthCues` array.
pub fn parse_json(text: &str) -> std::result::Result<Vec<Segment<Shape>>, String> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let list = value
        .get("mouthCues")
        .and_then(|v| v.as_array())
        .ok_or("no \"mouthCues\" array (expected Rhubarb JSON or lpvox JSON)")?;
    let mut cues: Vec<Segment<Shape>> = Vec::with_capacity(list.len());
    for (i, cue) in list.iter().enumerate() {
        let time = |key: &str| {
            cue.get(key)
                .and_then(|v| v.as_f64())
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| format!("mouthCues[{i}]: no time \"{key}\" in seconds"))
        };
        let (start_s, end_s) = (time("start")?, time("end")?);
        let value = cue
            .get("value")
            .and_then(|v| v.as_str())
            .and_then(shape_of)
            .ok_or_else(|| format!("mouthCues[{i}]: \"value\" is not a mouth shape (A-H or X)"))?;
        if end_s < start_s {
            return Err(format!(
                "mouthCues[{i}]: ends at {end_s} s before it starts at {start_s} s"
            ));
        }
        if let Some(before) = cues.last() {
            if start_s < before.start_s {
                return Err(format!(
                    "mouthCues[{i}]: starts at {start_s} s, before the previous cue's {} s",
                    before.start_s
                ));
            }
        }
        cues.push(Segment {
            start_s,
            end_s,
            value,
        });
    }
    if cues.is_empty() {
        return Err("\"mouthCues\" is empty".into());
    }
    Ok(cues)
}

/// The shape of the cue covering time `t`: the last cue starting at or before `t`, if `t` is
/// before its end; rest (X) before the first cue and after the last (the page's rule, too).
pub fn shape_at(cues: &[Segment<Shape>], t: f64) -> Shape {
    let i = cues.partition_point(|c| c.start_s <= t);
    match i.checked_sub(1).map(|i| &cues[i]) {
        Some(c) if t < c.end_s => c.value,
        _ => Shape::X,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn letters(cues: &[Segment<Shape>]) -> String {
        cues.iter().map(|c| c.value.letter()).collect()
    }

    #[test]
    fn rhubarb_tsv_cues_last_until_the_next_and_the_rest_to_the_end() {
        let cues = parse_tsv("0.00\tX\n0.50\tA\n0.90\tD\n\n1.40\tf\n2.00\tX\n", 3.0).unwrap();
        assert_eq!(letters(&cues), "XADFX");
        assert_eq!(cues[1].start_s, 0.5);
        assert_eq!(cues[1].end_s, 0.9);
        assert_eq!(cues[4].end_s, 3.0);
        assert_eq!(shape_at(&cues, 1.0), Shape::D);
        assert_eq!(shape_at(&cues, 0.9), Shape::D); // a cue starts at its start
        assert_eq!(shape_at(&cues, 0.899), Shape::A);
        assert_eq!(shape_at(&cues, 2.5), Shape::X);
        assert_eq!(shape_at(&cues, 3.5), Shape::X);
        // A recording shorter than the cues: the rest still starts where the file says.
        let short = parse_tsv("0\tB\n1.5\tX\n", 1.0).unwrap();
        assert_eq!(short[1].end_s, 1.5);
    }

    #[test]
    fn bad_tsv_lines_are_named() {
        let cases = [
            ("0.00 X\n", "line 1: expected `start<TAB>shape`"),
            ("0.00\tX\nabc\tA\n", "line 2: `abc` is not a time"),
            ("0.00\tQ\n", "line 1: `Q` is not a mouth shape"),
            ("0.5\tA\n0.2\tB\n", "line 2: 0.2 s is before"),
            ("\n\n", "no cues"),
            ("-1\tA\n", "line 1: `-1` is not a time"),
        ];
        for (text, want) in cases {
            let err = parse_tsv(text, 1.0).unwrap_err();
            assert!(err.contains(want), "{text:?}: {err}");
        }
    }

    #[test]
    fn rhubarb_and_lpvox_json_read_their_mouth_cues() {
        let rhubarb = r#"{"metadata": {"soundFile": "a.wav", "duration": 1.20},
            "mouthCues": [ { "start": 0.00, "end": 0.35, "value": "X" },
                           { "start": 0.35, "end": 0.80, "value": "C" },
                           { "start": 0.80, "end": 1.20, "value": "X" } ]}"#;
        let cues = parse_json(rhubarb).unwrap();
        assert_eq!(letters(&cues), "XCX");
        assert_eq!(shape_at(&cues, 0.5), Shape::C);
        let lpvox = r#"{"metadata": {}, "frames": [], "phonemes": [],
            "mouthCues": [{"start": 0.000000, "end": 0.100000, "value": "A"},
                          {"start": 0.100000, "end": 0.300000, "value": "H"}], "tracks": {}}"#;
        assert_eq!(letters(&parse_json(lpvox).unwrap()), "AH");
        for (text, want) in [
            ("{", "not JSON"),
            (r#"{"cues": []}"#, "no \"mouthCues\""),
            (r#"{"mouthCues": []}"#, "empty"),
            (
                r#"{"mouthCues": [{"start": 0, "end": 1, "value": "Z"}]}"#,
                "[0]: \"value\"",
            ),
            (
                r#"{"mouthCues": [{"start": 0, "value": "A"}]}"#,
                "no time \"end\"",
            ),
            (
                r#"{"mouthCues": [{"start": 2, "end": 1, "value": "A"}]}"#,
                "before it starts",
            ),
        ] {
            let err = parse_json(text).unwrap_err();
            assert!(err.contains(want), "{text}: {err}");
        }
    }

    #[test]
    fn files_are_read_by_their_first_character_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let tsv = dir.path().join("cues.txt");
        std::fs::write(&tsv, "0.00\tX\n0.40\tB\n1.00\tX\n").unwrap();
        let file = read_cue_file(&tsv, 2.0).unwrap();
        assert_eq!(letters(&file.cues), "XBX");
        assert_eq!(file.end_s, 2.0);
        let json = dir.path().join("cues.json");
        std::fs::write(
            &json,
            "\u{feff}  {\"mouthCues\": [{\"start\": 0, \"end\": 0.5, \"value\": \"D\"}]}",
        )
        .unwrap();
        assert_eq!(read_cue_file(&json, 2.0).unwrap().end_s, 0.5);
        let missing = dir.path().join("none.tsv");
        let err = read_cue_file(&missing, 1.0).unwrap_err().to_string();
        assert!(err.starts_with(&missing.display().to_string()), "{err}");
        let binary = dir.path().join("b.tsv");
        std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x80]).unwrap();
        let err = read_cue_file(&binary, 1.0).unwrap_err().to_string();
        assert!(err.contains("not UTF-8"), "{err}");
    }
}
