//! `lpvox plot`: one picture of a recording on one time axis, as the paper makes its case
//! (Lewis, Fig. 1 the waveform and its phonetic script, Fig. 2 the LPC spectra, Fig. 5 the
//! per-frame best and second matches):
//!
//! * the waveform's envelope, with the phonetic script and the mouth cues as labelled strips;
//! * the LPC spectrogram: each frame's envelope |H(e^{jω})| = α / |A(e^{jω})| (eq. 4) in dB on a
//!   colour scale, with the formant tracks (roots of A(z));
//! * F0 and voicing;
//! * the best and second match distances of every analysis frame (Fig. 5).
//!
//! `--compare` draws two recordings (a resynthesis beside its input) side by side on one dB
//! scale. Figures are PNG (plotters' bitmap backend, encoded by the `png` crate) or SVG
//! (plotters' SVG backend, the spectrogram embedded as a PNG image); the text is drawn with the
//! bundled DejaVu Sans, so no system font library is needed.
//!
//! ```no_run
//! use lpvox::plot::{ImageFormat, PlotConfig, plot_file};
//! let figure = plot_file(
//!     std::path::Path::new("speech.wav"),
//!     None,
//!     &PlotConfig::default(),
//!     ImageFormat::Png,
//! )?;
//! std::fs::write("speech.png", &figure.bytes).unwrap();
//! # Ok::<(), lpvox::Error>(())
//! ```

pub mod colour;
pub mod draw;
pub mod layout;
pub mod overview;

use std::path::Path;
use std::sync::OnceLock;

use base64::Engine as _;
use plotters::prelude::*;

use draw::Raster;

pub use layout::{Layout, Panel, Panels, Rect, Size};
pub use overview::Overview;

use crate::analysis::AnalysisConfig;
use crate::error::{Error, Result};
use crate::lipsync::{LipSyncConfig, LipSyncResult, ReferenceSet, lipsync_file};

/// The image formats a figure is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// PNG (8-bit RGB).
    Png,
    /// SVG 1.1, text as text, the spectrogram an embedded PNG.
    Svg,
}

impl ImageFormat {
    /// The format a file extension names (`png`, `svg`, any case).
    pub fn from_extension(extension: &str) -> Option<ImageFormat> {
        match extension.to_ascii_lowercase().as_str() {
            "png" => Some(ImageFormat::Png),
            "svg" => Some(ImageFormat::Svg),
            _ => None,
        }
    }

    /// The extension lpvox gives such files.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Svg => "svg",
        }
    }
}

/// Settings of a figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotConfig {
    /// The figure's size.
    pub size: Size,
    /// The panels drawn.
    pub panels: Panels,
    /// The spectrogram's colour scale spans this many dB below the loudest bin (20–150).
    pub range_db: f64,
    /// The spectrogram's top frequency, Hz (`None`: half the analysis rate).
    pub max_frequency_hz: Option<f64>,
    /// The analysis of the waveform, spectrogram, formants and F0 (the lip-sync panels come
    /// from the lip-sync's own analysis, at its reference set's settings).
    pub analysis: AnalysisConfig,
}

impl Default for PlotConfig {
    fn default() -> Self {
        PlotConfig {
            size: Size::default(),
            panels: Panels::ALL,
            range_db: 70.0,
            max_frequency_hz: None,
            analysis: AnalysisConfig::default(),
        }
    }
}

impl PlotConfig {
    /// Checks every field (the layout is checked when it is made).
    pub fn validate(&self) -> Result<()> {
        self.analysis.validate()?;
        if !(self.range_db.is_finite() && (20.0..=150.0).contains(&self.range_db)) {
            return Err(Error::invalid(
                "dB range",
                self.range_db,
                "expected 20-150 dB",
            ));
        }
        let nyquist = f64::from(self.analysis.sample_rate_hz) / 2.0;
        if let Some(f) = self.max_frequency_hz {
            if !(f.is_finite() && f >= 500.0 && f <= nyquist) {
                return Err(Error::invalid(
                    "maximum frequency",
                    f,
                    format!(
                        "expected 500-{nyquist} Hz (half the {} Hz analysis rate)",
                        self.analysis.sample_rate_hz
                    ),
                ));
            }
        }
        Layout::new(self.size, self.panels, 1)?;
        Ok(())
    }
}

/// One recording as a figure draws it.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The title over its panels.
    pub title: String,
    /// Its per-column summary.
    pub overview: Overview,
    /// Its lip-sync (the script, cue and match panels stay empty without it).
    pub lipsync: Option<LipSyncResult>,
    /// The F0 panel's range, Hz (the analysis's pitch search range).
    pub f0_range_hz: (f64, f64),
}

impl Recording {
    /// The title of a recording analysed with `analysis`: its name, duration and settings.
    pub fn title_for(name: &str, duration_s: f64, analysis: &AnalysisConfig) -> String {
        format!(
            "{name}: {duration_s:.2} s; LPC order {} at {} Hz, {:.0} frames/s",
            analysis.order, analysis.sample_rate_hz, analysis.frame_rate_hz
        )
    }
}

/// The spectrogram's dB scale: `top_db` (the loudest bin of all the recordings drawn) maps
/// to the top colour, `top_db − range_db` and below to the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrogramScale {
    /// The level of the top colour, dB.
    pub top_db: f64,
    /// The span of the scale, dB.
    pub range_db: f64,
}

impl SpectrogramScale {
    /// The scale of a set of recordings: the same for all, so their levels compare.
    pub fn of(recordings: &[Recording], range_db: f64) -> Self {
        let top_db = recordings
            .iter()
            .filter_map(|r| r.overview.peak_db())
            .fold(f64::NEG_INFINITY, f64::max);
        SpectrogramScale {
            top_db: if top_db.is_finite() { top_db } else { 0.0 },
            range_db,
        }
    }

    /// A level's position on the scale, 0 the floor, 1 the top (clamped).
    pub fn position(&self, db: f64) -> f64 {
        ((db - (self.top_db - self.range_db)) / self.range_db).clamp(0.0, 1.0)
    }
}

/// A drawn figure.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The file's bytes (PNG or SVG).
    pub bytes: Vec<u8>,
    /// Where every panel went.
    pub layout: Layout,
}

/// The bundled font, registered with plotters once as its `sans-serif` family.
fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Internal("the bundled font did not load".into()))
    }
}

/// The layout for `recordings` recordings with `config`.
pub fn layout(config: &PlotConfig, recordings: usize) -> Result<Layout> {
    Layout::new(config.size, config.panels, recordings)
}

/// Draws `recordings` (one, or two side by side) laid out by `layout` (from [`layout()`], whose
/// column widths and spectrogram heights the overviews were made with).
pub fn render(
    recordings: &[Recording],
    layout: &Layout,
    range_db: f64,
    format: ImageFormat,
) -> Result<Figure> {
    register_font()?;
    if recordings.len() != layout.columns.len() {
        return Err(Error::Internal(format!(
            "{} recordings for a layout of {}",
            recordings.len(),
            layout.columns.len()
        )));
    }
    let scale = SpectrogramScale::of(recordings, range_db);
    let rasters = draw::rasters(recordings, layout, &scale);
    let (w, h) = (layout.size.width_px, layout.size.height_px);
    let bytes = match format {
        ImageFormat::Png => {
            let mut pixels = vec![255u8; w as usize * h as usize * 3];
            for raster in &rasters {
                paste(&mut pixels, w, raster);
            }
            {
                let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
                draw::draw_figure(&root, recordings, layout, &scale)?;
            }
            encode_png(&pixels, w, h)?
        }
        ImageFormat::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                draw::draw_figure(&root, recordings, layout, &scale)?;
            }
            let mut under =
                format!(r##"<rect x="0" y="0" width="{w}" height="{h}" fill="#ffffff"/>"##);
            for raster in &rasters {
                let png = encode_png(&raster.pixels, raster.rect.width, raster.rect.height)?;
                under.push_str(&format!(
                    r#"<image x="{}" y="{}" width="{}" height="{}" preserveAspectRatio="none" style="image-rendering:pixelated" href="data:image/png;base64,{}"/>"#,
                    raster.rect.x,
                    raster.rect.y,
                    raster.rect.width,
                    raster.rect.height,
                    base64::engine::general_purpose::STANDARD.encode(png)
                ));
                under.push('\n');
            }
            // Under everything plotters drew: right after the opening <svg ...> tag.
            let at = svg
                .find('>')
                .map(|i| i + 1)
                .ok_or_else(|| Error::Internal("plotters wrote no <svg> tag".into()))?;
            svg.insert_str(at, &format!("\n{under}"));
            svg.into_bytes()
        }
    };
    Ok(Figure {
        bytes,
        layout: layout.clone(),
    })
}

/// Copies a raster into an RGB image `width` pixels wide.
fn paste(pixels: &mut [u8], width: u32, raster: &Raster) {
    let (w, rect) = (width as usize, raster.rect);
    let row_bytes = rect.width as usize * 3;
    for y in 0..rect.height as usize {
        let at = ((rect.y as usize + y) * w + rect.x as usize) * 3;
        if at + row_bytes <= pixels.len() {
            pixels[at..at + row_bytes]
                .copy_from_slice(&raster.pixels[y * row_bytes..][..row_bytes]);
        }
    }
}

/// An 8-bit RGB image as PNG bytes.
pub fn encode_png(pixels: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let fail = |e: png::EncodingError| Error::Internal(format!("encoding PNG: {e}"));
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(fail)?;
        writer.write_image_data(pixels).map_err(fail)?;
        writer.finish().map_err(fail)?;
    }
    Ok(out)
}

/// The lip-sync settings of a figure's script, cue and match panels.
#[derive(Clone, Copy, Debug)]
pub struct LipSyncSettings<'a> {
    /// The reference set.
    pub refs: &'a ReferenceSet,
    /// The lip-sync settings.
    pub config: &'a LipSyncConfig,
    /// Its analysis (see [`LipSyncConfig::analysis_for`]).
    pub analysis: AnalysisConfig,
}

/// One recording of a figure, read from `path`: its overview for the column of `layout`, and
/// its lip-sync when the panels show one (with `lipsync`, or the built-in reference set and
/// default settings when `None`).
pub fn read_recording(
    path: &Path,
    config: &PlotConfig,
    column: &layout::ColumnLayout,
    lipsync: Option<LipSyncSettings<'_>>,
) -> Result<Recording> {
    let rows = column
        .rect(Panel::Spectrogram)
        .map_or(0, |r| r.height as usize);
    let overview = Overview::from_file(
        path,
        config.analysis,
        column.plot_width() as usize,
        rows,
        config.max_frequency_hz,
    )?;
    let lipsync = if config.panels.needs_lipsync() {
        let default = LipSyncConfig::default();
        let settings = lipsync.unwrap_or_else(|| LipSyncSettings {
            refs: ReferenceSet::builtin(),
            config: &default,
            analysis: default.analysis_for(ReferenceSet::builtin()),
        });
        Some(lipsync_file(
            path,
            settings.analysis,
            settings.refs,
            settings.config,
        )?)
    } else {
        None
    };
    let name = path
        .file_name()
        .map_or_else(|| path.to_string_lossy(), |n| n.to_string_lossy());
    Ok(Recording {
        title: Recording::title_for(&name, overview.duration_s, &config.analysis),
        overview,
        lipsync,
        f0_range_hz: (config.analysis.f0_min_hz, config.analysis.f0_max_hz),
    })
}

/// The figure of the recording at `path`, or of it and `compare` side by side.
pub fn plot_file(
    path: &Path,
    compare: Option<&Path>,
    config: &PlotConfig,
    format: ImageFormat,
) -> Result<Figure> {
    plot_files(path, compare, config, None, format)
}

/// [`plot_file`] with the lip-sync's settings.
pub fn plot_files(
    path: &Path,
    compare: Option<&Path>,
    config: &PlotConfig,
    lipsync: Option<LipSyncSettings<'_>>,
    format: ImageFormat,
) -> Result<Figure> {
    config.validate()?;
    let paths: Vec<&Path> = std::iter::once(path).chain(compare).collect();
    let layout = layout(config, paths.len())?;
    let recordings = paths
        .iter()
        .zip(&layout.columns)
        .map(|(p, column)| read_recording(p, config, column, lipsync))
        .collect::<Result<Vec<_>>>()?;
    render(&recordings, &layout, config.range_db, format)
}

#[cfg(test)]
mod tests;
