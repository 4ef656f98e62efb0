//! `lpvox preview`: one self-contained HTML page to judge a lip-sync by watching it.
//!
//! The page holds everything it shows: the audio (a WAV as a `data:` URL, or beside the page
//! with `--link-audio`), the script, the CSS, the nine mouth drawings ([`mouths`]), the LPC
//! spectrogram (a PNG `data:` URL) and the lip-sync's data; it makes no network request. It has
//! play, pause and scrub; a mouth switching with the audio; the face tracks, the phonetic script
//! and the cues scrolling under a playhead; a second mouth driven by another cue file
//! ([`cues`]) and the robot resynthesis as a second audio track to switch to; space to play or
//! pause and the arrow keys to step one animation frame. `page.html#t=1.50` opens at 1.50 s.
//!
//! The element `#mouth` (and `#mouth2`, the second mouth) carries the shape shown as
//! `data-shape` and the page's time as `data-time` (seconds, three decimals), so a program can
//! check what the page shows when.

pub mod cues;
pub mod mouths;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;

use crate::analysis::AnalysisConfig;
use crate::audio::{AudioStream, ensure_not_input, read_audio, write_atomic};
use crate::error::{Error, Result};
use crate::lipsync::{LipSyncResult, PhonemeClass, Segment, Shape, lipsync_file};
use crate::plot::{LipSyncSettings, Overview, colour, encode_png};
use crate::synth::{Preset, SynthConfig, Synthesizer, synthesize_stream};

const PAGE_JS: &str = include_str!("page.js");
const PAGE_CSS: &str = include_str!("page.css");

/// Where a track's audio is.
#[derive(Clone, Debug, PartialEq)]
pub enum AudioSource {
    /// WAV bytes, embedded as a `data:` URL.
    Embedded(Vec<u8>),
    /// A URL relative to the page (a file beside it).
    Linked(String),
}

/// One audio track of the page.
#[derive(Clone, Debug, PartialEq)]
pub struct AudioTrack {
    /// Its name on the track switch.
    pub label: String,
    /// Its audio.
    pub source: AudioSource,
}

/// The second mouth.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondMouth {
    /// Its caption (the cue file's name).
    pub label: String,
    /// Its cues.
    pub cues: Vec<Segment<Shape>>,
}

/// Everything a page shows.
#[derive(Clone, Debug)]
pub struct Page<'a> {
    /// The heading (the recording's name).
    pub title: String,
    /// The lip-sync: its cues drive `#mouth`; its script and tracks scroll on the timeline.
    pub result: &'a LipSyncResult,
    /// The audio tracks; the first plays at first.
    pub tracks: Vec<AudioTrack>,
    /// A second mouth to compare with.
    pub second: Option<SecondMouth>,
    /// The spectrogram image (PNG, time left to right over the whole recording, low
    /// frequencies at the bottom).
    pub spectrogram_png: Option<Vec<u8>>,
}

/// Escapes text for HTML content and attribute values.
pub fn html_escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&#39;"),
            c => s.push(c),
        }
    }
    s
}

/// Percent-encodes a file name for a relative URL.
pub fn url_path_escape(name: &str) -> String {
    let mut s = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            s.push(b as char);
        } else {
            let _ = write!(s, "%{b:02X}");
        }
    }
    s
}

fn data_url(mime: &str, bytes: &[u8]) -> String {
    format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

fn segments_json<L>(segments: &[Segment<L>], name: impl Fn(&L) -> String) -> serde_json::Value {
    serde_json::Value::Array(
        segments
            .iter()
            .map(|s| serde_json::json!([s.start_s, s.end_s, name(&s.value)]))
            .collect(),
    )
}

/// The page's data block: times in seconds, cues and script as `[start, end, label]`.
fn page_data(page: &Page<'_>) -> Result<String> {
    let r = page.result;
    let shape_colours: serde_json::Map<String, serde_json::Value> = Shape::ALL
        .iter()
        .map(|&s| {
            (
                s.letter().to_string(),
                colour::hex(colour::shape_colour(s)).into(),
            )
        })
        .collect();
    let class_colours: serde_json::Map<String, serde_json::Value> = PhonemeClass::ALL
        .iter()
        .map(|&c| {
            (
                c.name().to_string(),
                colour::hex(colour::class_colour(c)).into(),
            )
        })
        .collect();
    let data = serde_json::json!({
        "duration": r.duration_s,
        "fps": r.fps,
        "cues": segments_json(&r.mouth_cues, |s| s.letter().to_string()),
        "phonemes": segments_json(&r.phonemes, |c| c.name().to_string()),
        "second": page.second.as_ref().map(|m| serde_json::json!({
            "label": m.label,
            "cues": segments_json(&m.cues, |s| s.letter().to_string()),
        })),
        "tracks": serde_json::to_value(&r.tracks).map_err(|e| Error::Internal(e.to_string()))?,
        "shapeColours": shape_colours,
        "classColours": class_colours,
    });
    // Inside <script> no "<" at all ("</script>" would end it; "<!--" and "<script" change how
    // it is parsed): JSON's \u003c is the same character.
    Ok(data.to_string().replace('<', "\\u003c"))
}

fn mouth_box(id: &str, caption: &str, first: Shape) -> String {
    let svgs: String = Shape::ALL.iter().map(|&s| mouths::mouth_svg(s)).collect();
    format!(
        r#"<figure class="mouth-box"><figcaption>{}</figcaption><div id="{id}" class="mouth" data-shape="{first}" data-time="0.000">{svgs}</div><div class="shape-label" id="{id}-label">{first}</div></figure>"#,
        html_escape(caption)
    )
}

/// The page's HTML.
pub fn render_page(page: &Page<'_>) -> Result<String> {
    let r = page.result;
    if page.tracks.is_empty() {
        return Err(Error::Internal("a preview page without audio".into()));
    }
    let first = |cues: &[Segment<Shape>]| cues::shape_at(cues, 0.0);
    let mut stage = mouth_box("mouth", "lpvox", first(&r.mouth_cues));
    if let Some(m) = &page.second {
        stage.push_str(&mouth_box("mouth2", &m.label, first(&m.cues)));
    }
    let mut audio = String::new();
    let mut switch = String::new();
    for (i, track) in page.tracks.iter().enumerate() {
        let src = match &track.source {
            AudioSource::Embedded(wav) => data_url("audio/wav", wav),
            AudioSource::Linked(url) => html_escape(url),
        };
        let _ = writeln!(
            audio,
            r#"<audio class="track" id="audio{i}" preload="auto" src="{src}"></audio>"#
        );
        if page.tracks.len() > 1 {
            let _ = write!(
                switch,
                r#"<label><input type="radio" name="track" value="{i}"{}> {}</label> "#,
                if i == 0 { " checked" } else { "" },
                html_escape(&track.label)
            );
        }
    }
    let spectrogram = page.spectrogram_png.as_ref().map_or(String::new(), |png| {
        format!(
            r#"<img id="spectrogram" alt="" hidden src="{}">"#,
            data_url("image/png", png)
        )
    });
    let legend: String = Shape::ALL
        .iter()
        .map(|&s| {
            format!(
                r#"<span style="background:{}">{} {}</span>"#,
                colour::hex(colour::shape_colour(s)),
                s.letter(),
                html_escape(mouths::description(s))
            )
        })
        .collect();
    let summary = format!(
        "{:.2} s; {} mouth cues, {} script segments; animation at {} frames/s; classifier {}{}",
        r.duration_s,
        r.mouth_cues.len(),
        r.phonemes.len(),
        r.fps,
        r.classifier.name(),
        page.second
            .as_ref()
            .map_or(String::new(), |m| format!("; second mouth: {}", m.label))
    );
    let title = html_escape(&page.title);
    let summary = html_escape(&summary);
    Ok(format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="icon" href="data:,">
<title>{title}: lpvox preview</title>
<style>
{PAGE_CSS}</style>
</head>
<body>
<header><h1>{title}</h1><p>{summary}</p></header>
<main>
<section id="stage">{stage}</section>
<section id="controls"><button id="play" type="button">Play</button><input id="scrub" type="range" min="0" max="{duration}" step="0.001" value="0" aria-label="time"><span id="clock">0.000 s</span>{switch}</section>
<canvas id="timeline"></canvas>
<canvas id="overview"></canvas>
<p class="help">Space plays and pauses; the left and right arrows step one animation frame (1/{fps} s). Click or drag the timeline or the overview to scrub. Open this page as <code>page.html#t=1.50</code> to start at 1.50 s. Timeline, top to bottom: the LPC spectrogram, the phonetic script, the mouth cues{second_strip}, the face tracks.</p>
<p class="legend">{legend}</p>
</main>
{audio}{spectrogram}
<script type="application/json" id="lpvox-data">{data}</script>
<script>
{PAGE_JS}</script>
</body>
</html>
"#,
        duration = r.duration_s,
        fps = r.fps,
        second_strip = if page.second.is_some() {
            ", the second mouth's cues"
        } else {
            ""
        },
        data = page_data(page)?,
    ))
}

/// 16-bit PCM WAV bytes of mono samples, scaled down to fit if they peak above full scale.
pub fn wav_bytes(samples: &[f64], sample_rate_hz: u32) -> Result<Vec<u8>> {
    let peak = samples.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    let gain = if peak > 1.0 { 1.0 / peak } else { 1.0 };
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: sample_rate_hz,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let fail = |e: hound::Error| Error::Internal(format!("encoding WAV: {e}"));
    let mut cursor = std::io::Cursor::new(Vec::with_capacity(44 + 2 * samples.len()));
    {
        let mut writer = hound::WavWriter::new(&mut cursor, spec).map_err(fail)?;
        for &s in samples {
            let v = (s * gain * 32767.0).round().clamp(-32768.0, 32767.0) as i16;
            writer.write_sample(v).map_err(fail)?;
        }
        writer.finalize().map_err(fail)?;
    }
    Ok(cursor.into_inner())
}

/// The analysis of the page's spectrogram: 100 frames/s at the input's rate (at most 20 kHz).
pub fn spectrogram_analysis(input_rate_hz: u32) -> AnalysisConfig {
    AnalysisConfig {
        frame_rate_hz: 100.0,
        ..AnalysisConfig::for_rate(input_rate_hz.clamp(8_000, 20_000))
    }
}

/// Columns of the page's spectrogram image per second, and at most.
const SPECTROGRAM_COLUMNS_PER_S: f64 = 100.0;
const SPECTROGRAM_MAX_COLUMNS: usize = 16_000;
const SPECTROGRAM_ROWS: usize = 128;

/// The page's spectrogram image of the file at `path` (`range_db` of colour scale).
pub fn spectrogram_png(path: &Path, duration_s: f64, range_db: f64) -> Result<Vec<u8>> {
    let rate = AudioStream::open(path)?.sample_rate_hz();
    let columns = ((duration_s * SPECTROGRAM_COLUMNS_PER_S).ceil() as usize)
        .clamp(1, SPECTROGRAM_MAX_COLUMNS);
    let overview = Overview::from_file(
        path,
        spectrogram_analysis(rate),
        columns,
        SPECTROGRAM_ROWS,
        None,
    )?;
    let scale = crate::plot::SpectrogramScale {
        top_db: overview.peak_db().unwrap_or(0.0),
        range_db,
    };
    let (w, h) = (overview.columns as u32, overview.rows as u32);
    let recording = crate::plot::Recording {
        title: String::new(),
        overview,
        lipsync: None,
        f0_range_hz: (0.0, 1.0),
    };
    let raster = crate::plot::draw::spectrogram_raster(
        &recording,
        &scale,
        crate::plot::Rect {
            x: 0,
            y: 0,
            width: w,
            height: h,
        },
    );
    encode_png(&raster.pixels, w, h)
}

/// The robot resynthesis of the file at `path` (the built-in `robot` preset) at the
/// synthesizer's analysis rate, as WAV bytes.
pub fn robot_wav(path: &Path) -> Result<Vec<u8>> {
    let mut config = SynthConfig::default();
    Preset::named("robot")?.settings.apply(&mut config);
    let synth = Synthesizer::new(config)?;
    // The synthesizer's analysis: 100 frames/s (as `lpvox robot`).
    let analysis = AnalysisConfig {
        frame_rate_hz: 100.0,
        ..AnalysisConfig::default()
    };
    let mut audio = AudioStream::open(path)?;
    let mut samples = Vec::new();
    synthesize_stream(&mut audio, analysis, &synth, |block| {
        samples.extend_from_slice(block);
        Ok(())
    })?;
    wav_bytes(&samples, analysis.sample_rate_hz)
}

/// What [`preview_file`] does besides the lip-sync.
#[derive(Clone, Copy, Debug)]
pub struct PreviewOptions<'a> {
    /// A second mouth's cue file (Rhubarb TSV or JSON, lpvox JSON).
    pub cues: Option<&'a Path>,
    /// Add the robot resynthesis as a second track.
    pub robot: bool,
    /// Write the audio beside the page instead of embedding it.
    pub link_audio: bool,
    /// The lip-sync's settings.
    pub lipsync: LipSyncSettings<'a>,
}

/// The files [`preview_file`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PreviewReport {
    /// The page, then any audio written beside it.
    pub written: Vec<PathBuf>,
}

/// The audio file written beside `page` with `--link-audio`: `<page stem>.<what>.wav`.
pub fn linked_audio_path(page: &Path, what: &str) -> PathBuf {
    let stem = page
        .file_stem()
        .map_or_else(|| "preview".into(), |s| s.to_string_lossy().into_owned());
    page.with_file_name(format!("{stem}.{what}.wav"))
}

/// Writes the preview page of the recording at `input` to `output` (atomically, never over an
/// input), with the audio embedded or, with `link_audio`, written beside it.
pub fn preview_file(
    input: &Path,
    output: &Path,
    options: &PreviewOptions<'_>,
) -> Result<PreviewReport> {
    let inputs: Vec<&Path> = std::iter::once(input).chain(options.cues).collect();
    ensure_not_input(output, &inputs)?;
    let s = options.lipsync;
    let result = lipsync_file(input, s.analysis, s.refs, s.config)?;
    let second = match options.cues {
        Some(path) => Some(SecondMouth {
            label: path
                .file_name()
                .map_or_else(|| path.to_string_lossy(), |n| n.to_string_lossy())
                .into_owned(),
            cues: cues::read_cue_file(path, result.duration_s)?.cues,
        }),
        None => None,
    };
    let audio = read_audio(input)?;
    let mut wavs = vec![("original", wav_bytes(&audio.samples, audio.sample_rate_hz)?)];
    drop(audio);
    if options.robot {
        wavs.push(("robot", robot_wav(input)?));
    }
    let spectrogram = spectrogram_png(input, result.duration_s, 70.0)?;
    let mut report = PreviewReport::default();
    let mut tracks = Vec::with_capacity(wavs.len());
    let mut linked = Vec::new();
    for (label, wav) in wavs {
        let source = if options.link_audio {
            let path = linked_audio_path(output, if label == "original" { "audio" } else { label });
            ensure_not_input(&path, &inputs)?;
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            linked.push((path, wav));
            AudioSource::Linked(url_path_escape(&name))
        } else {
            AudioSource::Embedded(wav)
        };
        tracks.push(AudioTrack {
            label: label.into(),
            source,
        });
    }
    let name = input
        .file_name()
        .map_or_else(|| input.to_string_lossy(), |n| n.to_string_lossy())
        .into_owned();
    let html = render_page(&Page {
        title: name,
        result: &result,
        tracks,
        second,
        spectrogram_png: Some(spectrogram),
    })?;
    for (path, wav) in linked {
        write_atomic(&path, &wav)?;
        report.written.push(path);
    }
    write_atomic(output, html.as_bytes())?;
    report.written.insert(0, output.to_path_buf());
    Ok(report)
}

#[cfg(test)]
mod tests;
