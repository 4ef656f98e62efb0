//! Writing an [`Analysis`] as JSON or CSV (the `lpvox analyze` output).

use std::fmt::Write as _;
use std::io::{self, Seek, Write};

use serde::Serialize;

use super::{Analysis, Formant, Frame, formants};

/// Output format of [`write_frames`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum FrameFormat {
    /// {"metadata": {...}, "frames": [...]}
    #[default]
    Json,
    /// One row per frame, with a header
    Csv,
}

crate::names::named_values!(FrameFormat, "analysis format", {
    Json => "json",
    Csv => "csv",
});

impl FrameFormat {
    /// The file extension (without the dot) of an output in this format.
    pub fn extension(self) -> &'static str {
        self.name()
    }
}

/// File-level facts written beside the frames.
#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct FrameMetadata {
    /// The input path as given.
    pub sound_file: String,
    /// Duration in seconds.
    pub duration: f64,
    /// Sample rate of the input file, Hz.
    pub input_sample_rate: u32,
    /// Analysis sample rate, Hz.
    pub sample_rate: u32,
    /// Analysis frames per second.
    pub frame_rate: f64,
    /// LPC order.
    pub order: usize,
    /// Window length, ms.
    pub window_ms: f64,
    /// Window shape.
    pub window: String,
    /// Pre-emphasis corner, Hz (0: none).
    pub pre_emphasis_hz: f64,
    /// Voicing threshold on `voicingError`.
    pub voicing_threshold: f64,
    /// Number of frames.
    pub frame_count: usize,
    /// The lpvox version that wrote the file.
    pub lpvox_version: &'static str,
}

impl FrameMetadata {
    /// Metadata for `analysis` of `sound_file` whose own rate was `input_sample_rate`.
    pub fn new(analysis: &Analysis, sound_file: &str, input_sample_rate: u32) -> Self {
        let c = &analysis.config;
        FrameMetadata {
            sound_file: sound_file.to_owned(),
            duration: analysis.duration_s(),
            input_sample_rate,
            sample_rate: c.sample_rate_hz,
            frame_rate: c.frame_rate_hz,
            order: c.order,
            window_ms: c.window_length_ms(),
            window: c.window.to_string(),
            pre_emphasis_hz: c.pre_emphasis_hz,
            voicing_threshold: c.voicing_threshold,
            frame_count: analysis.frames.len(),
            lpvox_version: env!("CARGO_PKG_VERSION"),
        }
    }
}

impl FrameMetadata {
    /// Metadata for a streamed analysis ([`super::analyze_file`]) of `sound_file`, from what
    /// its first pass found.
    pub fn streamed(
        config: &super::AnalysisConfig,
        info: &super::StreamInfo,
        sound_file: &str,
    ) -> Self {
        FrameMetadata {
            sound_file: sound_file.to_owned(),
            duration: info.duration_s(config.sample_rate_hz),
            input_sample_rate: info.input_sample_rate_hz,
            sample_rate: config.sample_rate_hz,
            frame_rate: config.frame_rate_hz,
            order: config.order,
            window_ms: config.window_length_ms(),
            window: config.window.to_string(),
            pre_emphasis_hz: config.pre_emphasis_hz,
            voicing_threshold: config.voicing_threshold,
            frame_count: info.frames,
            lpvox_version: env!("CARGO_PKG_VERSION"),
        }
    }
}

#[derive(Serialize)]
struct FrameRecord<'a> {
    #[serde(flatten)]
    frame: &'a Frame,
    #[serde(skip_serializing_if = "Option::is_none")]
    formants: Option<Vec<Formant>>,
}

#[derive(Serialize)]
struct Document<'a> {
    metadata: &'a FrameMetadata,
    frames: Vec<FrameRecord<'a>>,
}

/// Renders the frames (and, if asked, each frame's formants) in `format`.
pub fn write_frames(
    analysis: &Analysis,
    metadata: &FrameMetadata,
    with_formants: bool,
    format: FrameFormat,
) -> String {
    let rate = f64::from(analysis.config.sample_rate_hz);
    let formant_list = |f: &Frame| with_formants.then(|| formants(&f.coefficients, rate));
    match format {
        FrameFormat::Json => {
            let doc = Document {
                metadata,
                frames: analysis
                    .frames
                    .iter()
                    .map(|frame| FrameRecord {
                        frame,
                        formants: formant_list(frame),
                    })
                    .collect(),
            };
            let mut s = serde_json::to_string_pretty(&doc).expect("frames serialise");
            s.push('\n');
            s
        }
        FrameFormat::Csv => {
            let order = analysis.config.order;
            let all: Vec<Option<Vec<Formant>>> = analysis.frames.iter().map(formant_list).collect();
            let columns = all.iter().flatten().map(Vec::len).max().unwrap_or(0);
            let mut s = csv_header(order, columns);
            for (f, fm) in analysis.frames.iter().zip(&all) {
                csv_row(&mut s, f);
                if let Some(fm) = fm {
                    for i in 0..columns {
                        match fm.get(i) {
                            Some(x) => {
                                let _ = write!(s, ",{},{}", x.frequency, x.bandwidth);
                            }
                            None => s.push_str(",,"),
                        }
                    }
                }
                s.push('\n');
            }
            s
        }
    }
}

/// [`write_frames`] a frame at a time, for analyses streamed by [`super::analyze_file`]: the
/// same bytes, written as the frames arrive. With formants in CSV the header's column count is
/// known only at the end, so the rows wait in an anonymous temporary file until
/// [`finish`](Self::finish).
pub struct FrameWriter<W: Write> {
    out: W,
    format: FrameFormat,
    with_formants: bool,
    sample_rate_hz: f64,
    order: usize,
    frames: usize,
    /// CSV rows with formants, and the most formants in a row so far.
    spool: Option<(io::BufWriter<std::fs::File>, usize)>,
    line: String,
    /// One JSON frame's bytes, reused.
    json: Vec<u8>,
}

impl<W: Write> FrameWriter<W> {
    /// Starts the document: `metadata` describes the analysis of `order` at `sample_rate_hz`.
    pub fn new(
        mut out: W,
        metadata: &FrameMetadata,
        with_formants: bool,
        format: FrameFormat,
    ) -> io::Result<Self> {
        let mut spool = None;
        match format {
            FrameFormat::Json => {
                let meta = serde_json::to_string_pretty(metadata).map_err(io::Error::other)?;
                write!(
                    out,
                    "{{\n  \"metadata\": {},\n  \"frames\": [",
                    indent(&meta, 2, false)
                )?;
            }
            FrameFormat::Csv if with_formants => {
                spool = Some((io::BufWriter::new(tempfile::tempfile()?), 0));
            }
            FrameFormat::Csv => out.write_all(csv_header(metadata.order, 0).as_bytes())?,
        }
        Ok(FrameWriter {
            out,
            format,
            with_formants,
            sample_rate_hz: f64::from(metadata.sample_rate),
            order: metadata.order,
            frames: 0,
            spool,
            line: String::new(),
            json: Vec::new(),
        })
    }

    /// Writes the next frame.
    pub fn write_frame(&mut self, frame: &Frame) -> io::Result<()> {
        let formant_list = self
            .with_formants
            .then(|| formants(&frame.coefficients, self.sample_rate_hz));
        match self.format {
            FrameFormat::Json => {
                let record = FrameRecord {
                    frame,
                    formants: formant_list,
                };
                // serde_json's pretty layout, two levels in (the document's "frames" array),
                // serialised straight into a reused buffer: the bytes of
                // `indent(&to_string_pretty(record), 4, true)` without the two strings.
                self.json.clear();
                let sep: &[u8] = if self.frames == 0 {
                    b"\n    "
                } else {
                    b",\n    "
                };
                self.json.extend_from_slice(sep);
                let mut ser =
                    serde_json::Serializer::with_formatter(&mut self.json, NestedPretty::at(2));
                record.serialize(&mut ser).map_err(io::Error::other)?;
                self.out.write_all(&self.json)?;
            }
            FrameFormat::Csv => {
                self.line.clear();
                csv_row(&mut self.line, frame);
                match (&mut self.spool, formant_list) {
                    (Some((spool, columns)), Some(fm)) => {
                        // Formants as they are; the padding to the widest row comes at the end.
                        *columns = (*columns).max(fm.len());
                        let _ = write!(self.line, "\t{}", fm.len());
                        for x in &fm {
                            let _ = write!(self.line, ",{},{}", x.frequency, x.bandwidth);
                        }
                        self.line.push('\n');
                        spool.write_all(self.line.as_bytes())?;
                    }
                    _ => {
                        self.line.push('\n');
                        self.out.write_all(self.line.as_bytes())?;
                    }
                }
            }
        }
        self.frames += 1;
        Ok(())
    }

    /// Ends the document and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        match self.format {
            FrameFormat::Json => {
                let close = if self.frames == 0 { "]" } else { "\n  ]" };
                write!(self.out, "{close}\n}}\n")?;
            }
            FrameFormat::Csv => {
                if let Some((spool, columns)) = self.spool.take() {
                    let mut file = spool.into_inner().map_err(|e| e.into_error())?;
                    self.out
                        .write_all(csv_header(self.order, columns).as_bytes())?;
                    file.rewind()?;
                    let reader = io::BufReader::new(file);
                    for line in io::BufRead::lines(reader) {
                        let line = line?;
                        let (row, rest) = line.split_once('\t').unwrap_or((&line, "0"));
                        let (count, values) = rest.split_once(',').unwrap_or((rest, ""));
                        let count: usize = count.parse().unwrap_or(0);
                        self.out.write_all(row.as_bytes())?;
                        if !values.is_empty() {
                            self.out.write_all(b",")?;
                            self.out.write_all(values.as_bytes())?;
                        }
                        for _ in count..columns {
                            self.out.write_all(b",,")?;
                        }
                        self.out.write_all(b"\n")?;
                    }
                }
            }
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

/// serde_json's `PrettyFormatter` (two-space indent) starting `depth` levels in: a value
/// written with it is the pretty text of the value with every line but the first indented by
/// `2 · depth` spaces.
struct NestedPretty {
    depth: usize,
    has_value: bool,
}

impl NestedPretty {
    fn at(depth: usize) -> Self {
        NestedPretty {
            depth,
            has_value: false,
        }
    }

    fn newline_indent<W: ?Sized + io::Write>(&self, w: &mut W) -> io::Result<()> {
        w.write_all(b"\n")?;
        for _ in 0..self.depth {
            w.write_all(b"  ")?;
        }
        Ok(())
    }
}

impl NestedPretty {
    /// Opens an array or object: one level deeper, nothing in it yet.
    fn open<W: ?Sized + io::Write>(&mut self, w: &mut W, bracket: &[u8]) -> io::Result<()> {
        self.depth += 1;
        self.has_value = false;
        w.write_all(bracket)
    }

    /// Closes an array or object, on its own line when it held anything.
    fn close<W: ?Sized + io::Write>(&mut self, w: &mut W, bracket: &[u8]) -> io::Result<()> {
        self.depth -= 1;
        if self.has_value {
            self.newline_indent(w)?;
        }
        w.write_all(bracket)
    }

    /// Starts an array element or an object key: a comma after the first, then a new line.
    fn item<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        self.newline_indent(w)
    }
}

impl serde_json::ser::Formatter for NestedPretty {
    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.open(w, b"[")
    }

    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.close(w, b"]")
    }

    fn begin_array_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        self.item(w, first)
    }

    fn end_array_value<W: ?Sized + io::Write>(&mut self, _: &mut W) -> io::Result<()> {
        self.has_value = true;
        Ok(())
    }

    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.open(w, b"{")
    }

    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.close(w, b"}")
    }

    fn begin_object_key<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        self.item(w, first)
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }

    fn end_object_value<W: ?Sized + io::Write>(&mut self, _: &mut W) -> io::Result<()> {
        self.has_value = true;
        Ok(())
    }
}

/// `text` (serde_json's pretty output) indented by `spaces`, the first line too if `first`.
fn indent(text: &str, spaces: usize, first: bool) -> String {
    let pad = " ".repeat(spaces);
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    for (i, line) in text.lines().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        if i > 0 || first {
            out.push_str(&pad);
        }
        out.push_str(line);
    }
    out
}

/// The CSV header for `order` coefficients and `columns` formants.
fn csv_header(order: usize, columns: usize) -> String {
    let mut s = String::from("time,gain,error,voicingError,rms,voiced,f0");
    for i in 1..=order {
        let _ = write!(s, ",k{i}");
    }
    for i in 1..=order {
        let _ = write!(s, ",a{i}");
    }
    for i in 1..=columns {
        let _ = write!(s, ",F{i},B{i}");
    }
    s.push('\n');
    s
}

/// A frame's CSV fields, without formants or the line end.
fn csv_row(s: &mut String, f: &Frame) {
    let _ = write!(
        s,
        "{},{},{},{},{},{},",
        f.time_s,
        f.gain,
        f.error,
        f.voicing_error,
        f.rms,
        u8::from(f.voiced)
    );
    if let Some(f0) = f.f0_hz {
        let _ = write!(s, "{f0}");
    }
    for v in f.reflection.iter().chain(&f.coefficients) {
        let _ = write!(s, ",{v}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{AnalysisConfig, Analyzer};

    #[test]
    fn the_streaming_writer_writes_the_bytes_of_the_whole_document() {
        let rate = 16_000.0;
        let x: Vec<f64> = (0..9000)
            .map(|i| {
                let t = i as f64 / rate;
                0.3 * (t * 2.0 * std::f64::consts::PI * 140.0).sin().powi(3)
                    + 0.01 * ((i * 7919) % 101) as f64 / 101.0
            })
            .collect();
        let mut analyzer = Analyzer::new(AnalysisConfig::for_rate(16_000)).unwrap();
        let speech = analyzer.analyze(&x);
        // Rows with different formant counts, so the CSV padding is exercised.
        let counts: std::collections::BTreeSet<usize> = speech
            .frames
            .iter()
            .map(|f| formants(&f.coefficients, rate).len())
            .collect();
        assert!(counts.len() > 1, "formant counts {counts:?}");
        for analysis in [speech, analyzer.analyze::<f64>(&[])] {
            let meta = FrameMetadata::new(&analysis, "dir/a \"file\".wav", 44_100);
            for format in [FrameFormat::Json, FrameFormat::Csv] {
                for with_formants in [false, true] {
                    let want = write_frames(&analysis, &meta, with_formants, format);
                    let mut w = FrameWriter::new(Vec::new(), &meta, with_formants, format).unwrap();
                    for f in &analysis.frames {
                        w.write_frame(f).unwrap();
                    }
                    let got = String::from_utf8(w.finish().unwrap()).unwrap();
                    assert_eq!(
                        got,
                        want,
                        "{format:?}, formants {with_formants}, {} frames",
                        analysis.frames.len()
                    );
                }
            }
        }
    }
}
