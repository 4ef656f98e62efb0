//! Writing an [`Analysis`] as JSON or CSV (the `lpvox analyze` output).

use std::fmt::Write as _;

use serde::Serialize;

use super::{Analysis, Formant, Frame, formants};

/// Output format of [`write_frames`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrameFormat {
    /// One object `{"metadata": {...}, "frames": [...]}`.
    #[default]
    Json,
    /// One row per frame with a header.
    Csv,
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
            for (f, fm) in analysis.frames.iter().zip(&all) {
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
