//! Writers for the lip-sync result: lpvox JSON, the paper's Fig. 5 script, the layouts
//! Rhubarb Lip Sync 1.14 writes (TSV, JSON, XML, Moho switch files), Praat TextGrid, and CSV
//! face tracks.

pub mod csv;
pub mod json;
pub mod moho;
pub mod rhubarb;
pub mod script;
pub mod textgrid;

use super::LipSyncResult;

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Format {
    /// lpvox JSON: metadata, frames, phonemes, mouthCues, tracks
    Json,
    /// The paper's Fig. 5 script: one line per analysis frame
    Script,
    /// Rhubarb TSV: start and shape per cue, then the end with the rest shape
    RhubarbTsv,
    /// Rhubarb JSON
    RhubarbJson,
    /// Rhubarb XML
    RhubarbXml,
    /// Moho switch file with shape letters (Rhubarb -f dat), at the animation rate
    RhubarbDat,
    /// Moho switch file with Preston Blair names (MBP etc E AI O U FV L rest; Rhubarb -f dat
    /// --datUsePrestonBlair)
    Moho,
    /// Praat TextGrid: phoneme and mouth tiers (and words and phones with a transcript)
    #[cfg_attr(feature = "cli", value(name = "textgrid"))]
    TextGrid,
    /// The face tracks, one row per animation frame
    Csv,
    /// The transcript mode's words: start,end,word,confidence (a header only without text)
    WordsCsv,
}

crate::names::named_values!(Format, "format", {
    Json => "json",
    Script => "script",
    RhubarbTsv => "rhubarb-tsv",
    RhubarbJson => "rhubarb-json",
    RhubarbXml => "rhubarb-xml",
    RhubarbDat => "rhubarb-dat",
    Moho => "moho",
    TextGrid => "textgrid",
    Csv => "csv",
    WordsCsv => "words-csv",
});

impl Format {
    /// The file extension (without the dot) an output in this format gets when lpvox names
    /// the file itself (`lpvox lipsync DIR -O OUT`); [`Format::from_extension`] reads it back,
    /// except for Rhubarb JSON, Moho and the words CSV, which share `json`, `dat` and `csv`
    /// with lpvox JSON, Rhubarb DAT and the tracks CSV.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Json | Format::RhubarbJson => "json",
            Format::Script => "txt",
            Format::RhubarbTsv => "tsv",
            Format::RhubarbXml => "xml",
            Format::RhubarbDat | Format::Moho => "dat",
            Format::TextGrid => "TextGrid",
            Format::Csv | Format::WordsCsv => "csv",
        }
    }

    /// The format an output file's extension suggests, if any.
    pub fn from_extension(ext: &str) -> Option<Format> {
        Some(match ext {
            "json" => Format::Json,
            "tsv" => Format::RhubarbTsv,
            "xml" => Format::RhubarbXml,
            "dat" => Format::RhubarbDat,
            "textgrid" => Format::TextGrid,
            "csv" => Format::Csv,
            "txt" | "script" => Format::Script,
            _ => return None,
        })
    }
}

/// Facts about the input written beside the result.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputInfo {
    /// The input file as the user named it (lpvox JSON).
    pub sound_file: String,
    /// The input's absolute path (Rhubarb layouts write it).
    pub absolute_sound_file: String,
}

/// Bytes of text gathered before they are handed to the writer.
pub(super) const FLUSH_BYTES: usize = 1 << 16;

/// Hands `s` to `out` once it holds [`FLUSH_BYTES`].
pub(super) fn flush_if_full(s: &mut String, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    if s.len() >= FLUSH_BYTES {
        out.write_all(s.as_bytes())?;
        s.clear();
    }
    Ok(())
}

/// Renders `result` in `format`.
pub fn render(result: &LipSyncResult, info: &OutputInfo, format: Format) -> String {
    let mut out = Vec::new();
    render_to(result, info, format, &mut out).expect("writing to memory");
    String::from_utf8(out).expect("the writers write UTF-8")
}

/// Writes `result` in `format` to `out`; the layouts of a line per analysis frame (lpvox
/// JSON, the script) are written a piece at a time, never whole in memory.
pub fn render_to(
    result: &LipSyncResult,
    info: &OutputInfo,
    format: Format,
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let text = match format {
        Format::Json => return json::write_to(result, info, out),
        Format::Script => return script::write_to(&result.frames, out),
        Format::RhubarbTsv => {
            rhubarb::tsv(&result.mouth_cues, result.duration_s, shape_set(result))
        }
        Format::RhubarbJson => rhubarb::json(
            &result.mouth_cues,
            result.duration_s,
            &info.absolute_sound_file,
            shape_set(result),
        ),
        Format::RhubarbXml => rhubarb::xml(
            &result.mouth_cues,
            result.duration_s,
            &info.absolute_sound_file,
            shape_set(result),
        ),
        Format::RhubarbDat => moho::switch_file(
            &result.mouth_cues,
            result.duration_s,
            result.fps,
            moho::Names::Letters,
            shape_set(result),
        ),
        Format::Moho => moho::switch_file(
            &result.mouth_cues,
            result.duration_s,
            result.fps,
            moho::Names::PrestonBlair,
            shape_set(result),
        ),
        Format::TextGrid => textgrid::write(result),
        Format::Csv => csv::write(&result.tracks, &result.mouth_cues),
        Format::WordsCsv => csv::words(result.text.as_ref().map_or(&[][..], |t| &t.words)),
    };
    out.write_all(text.as_bytes())
}

fn shape_set(result: &LipSyncResult) -> super::ShapeSet {
    result.shapes
}

/// `x` with at most `decimals` decimals, trailing zeros dropped (`0.25`, `3`, never `-0`).
/// Integer arithmetic (the writers print tens of thousands of numbers per minute of audio).
pub fn number(x: f64, decimals: usize) -> String {
    let mut s = String::with_capacity(12);
    push_number(&mut s, x, decimals);
    s
}

/// Appends [`number`]`(x, decimals)` to `out`.
pub fn push_number(out: &mut String, x: f64, decimals: usize) {
    use std::fmt::Write as _;
    let scale = (decimals <= 17).then(|| 10u64.pow(decimals as u32));
    match scale {
        Some(scale) if x.is_finite() && x.abs() * (scale as f64) < 9.0e18 => {
            let scaled = (x.abs() * scale as f64).round() as u64;
            if scaled == 0 {
                out.push('0');
                return;
            }
            if x < 0.0 {
                out.push('-');
            }
            let (int, mut frac) = (scaled / scale, scaled % scale);
            let _ = write!(out, "{int}");
            if frac > 0 {
                let mut digits = decimals;
                while frac % 10 == 0 {
                    frac /= 10;
                    digits -= 1;
                }
                let _ = write!(out, ".{frac:0digits$}");
            }
        }
        _ => {
            let mut s = format!("{x:.decimals$}");
            if s.contains('.') {
                while s.ends_with('0') {
                    s.pop();
                }
                if s.ends_with('.') {
                    s.pop();
                }
            }
            if s == "-0" {
                s = "0".into();
            }
            out.push_str(&s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extension_a_format_writes_reads_back_as_that_format_or_its_twin() {
        for format in Format::ALL {
            let back = Format::from_extension(&format.extension().to_ascii_lowercase());
            let expected = match format {
                Format::RhubarbJson => Format::Json,
                Format::Moho => Format::RhubarbDat,
                Format::WordsCsv => Format::Csv,
                other => other,
            };
            assert_eq!(back, Some(expected), "{format:?}");
        }
    }

    #[test]
    fn numbers_are_short_and_exact_to_their_decimals() {
        assert_eq!(number(0.25, 6), "0.25");
        assert_eq!(number(1.0 / 3.0, 6), "0.333333");
        assert_eq!(number(3.0, 3), "3");
        assert_eq!(number(-0.0001, 3), "0");
        assert_eq!(number(-1.5, 2), "-1.5");
        assert_eq!(number(0.000_001, 6), "0.000001");
        assert_eq!(number(12.0625, 3), "12.063");
        assert_eq!(number(2.5e12, 2), "2500000000000");
        // The integer path agrees with the formatter's rounding of ordinary values.
        for i in 0..2000 {
            let x = (i as f64 * 0.731).sin() * 37.0;
            let reference = format!("{x:.4}");
            assert_eq!(
                number(x, 4).parse::<f64>().unwrap(),
                reference.parse::<f64>().unwrap(),
                "{x}"
            );
        }
    }
}
