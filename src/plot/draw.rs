//! Drawing a figure with plotters, on its bitmap or SVG backend.
//!
//! Data are drawn in pixel coordinates mapped from each panel's [`Rect`] (so a test can find a
//! cue's colour at the pixel its time maps to); plotters' charts give the axes, ticks and
//! labels over exactly the same rectangles. The spectrogram and its colour bar are rasters:
//! written straight into the bitmap before plotters draws over it, or embedded in the SVG as
//! PNG images.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::colour::{self, Rgb};
use super::layout::{ColumnLayout, Layout, Panel, Rect};
use super::{Recording, SpectrogramScale};
use crate::error::{Error, Result};
use crate::lipsync::Segment;

/// The colour of the waveform's envelope.
pub const WAVE: Rgb = [49, 104, 158];
/// The colour of F0.
pub const F0: Rgb = [20, 40, 120];
/// The voicing band under the F0 track.
pub const VOICED: Rgb = [60, 170, 90];
/// The second match's distance line.
pub const SECOND: Rgb = [150, 150, 150];
/// Labels and axes.
const INK: RGBColor = RGBColor(30, 30, 30);

/// The error of a plotters call.
fn fail(e: impl std::fmt::Display) -> Error {
    Error::Internal(format!("drawing the figure: {e}"))
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// An RGB image (row-major, top row first) to place at a rectangle of the figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    /// Where it goes (its size is the image's).
    pub rect: Rect,
    /// 3 bytes per pixel.
    pub pixels: Vec<u8>,
}

/// The spectrogram of `overview` as an image of its columns × rows, top row the highest
/// frequency, each value placed on `scale`.
pub fn spectrogram_raster(recording: &Recording, scale: &SpectrogramScale, rect: Rect) -> Raster {
    let ov = &recording.overview;
    let (w, h) = (rect.width as usize, rect.height as usize);
    let mut pixels = vec![0u8; w * h * 3];
    if ov.columns == w && ov.rows == h {
        for y in 0..h {
            let row = h - 1 - y;
            for x in 0..w {
                let db = f64::from(ov.spectrum_db[x * h + row]);
                let c = colour::scale_colour(scale.position(db));
                pixels[(y * w + x) * 3..][..3].copy_from_slice(&c);
            }
        }
    }
    Raster { rect, pixels }
}

/// The colour bar: the scale from its floor (bottom) to its top.
pub fn colour_bar_raster(rect: Rect) -> Raster {
    let (w, h) = (rect.width as usize, rect.height as usize);
    let mut pixels = vec![0u8; w * h * 3];
    for y in 0..h {
        let c = colour::scale_colour(1.0 - y as f64 / (h.max(2) - 1) as f64);
        for x in 0..w {
            pixels[(y * w + x) * 3..][..3].copy_from_slice(&c);
        }
    }
    Raster { rect, pixels }
}

/// The colour bar's rectangle beside a spectrogram panel.
pub fn colour_bar_rect(spectrogram: Rect, font_px: u32) -> Rect {
    Rect {
        x: spectrogram.right() + font_px / 2,
        y: spectrogram.y,
        width: (font_px * 4 / 5).max(4),
        height: spectrogram.height,
    }
}

/// Every raster of the figure: each recording's spectrogram and colour bar.
pub fn rasters(recordings: &[Recording], layout: &Layout, scale: &SpectrogramScale) -> Vec<Raster> {
    let mut out = Vec::new();
    for (recording, column) in recordings.iter().zip(&layout.columns) {
        if let Some(rect) = column.rect(Panel::Spectrogram) {
            out.push(spectrogram_raster(recording, scale, rect));
            out.push(colour_bar_raster(colour_bar_rect(rect, layout.font_px)));
        }
    }
    out
}

/// Maps times to pixel columns of a panel: t = 0 at the left edge, the duration at the right.
#[derive(Clone, Copy, Debug)]
pub struct TimeAxis {
    x: f64,
    width: f64,
    duration_s: f64,
}

impl TimeAxis {
    /// The axis of a panel showing `duration_s` seconds.
    pub fn new(rect: Rect, duration_s: f64) -> Self {
        TimeAxis {
            x: f64::from(rect.x),
            width: f64::from(rect.width),
            duration_s: duration_s.max(1e-9),
        }
    }

    /// The (fractional) pixel x of time `t`.
    pub fn x(&self, t: f64) -> f64 {
        self.x + t / self.duration_s * self.width
    }

    /// The pixel columns `[x0, x1)` a segment `[start, end)` covers.
    pub fn span(&self, start_s: f64, end_s: f64) -> (i32, i32) {
        (self.x(start_s).round() as i32, self.x(end_s).round() as i32)
    }
}

/// Draws everything but the rasters on `root` (whose pixels are the figure's).
pub fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    recordings: &[Recording],
    layout: &Layout,
    scale: &SpectrogramScale,
) -> Result<()> {
    for (recording, column) in recordings.iter().zip(&layout.columns) {
        draw_column(root, recording, column, layout.font_px, scale)?;
    }
    root.present().map_err(fail)
}

fn font(px: u32) -> TextStyle<'static> {
    ("sans-serif", f64::from(px)).into_font().color(&INK)
}

/// One recording's panels.
fn draw_column<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    recording: &Recording,
    column: &ColumnLayout,
    font_px: u32,
    scale: &SpectrogramScale,
) -> Result<()> {
    let ov = &recording.overview;
    let duration = ov.duration_s;
    let left = column
        .panels
        .first()
        .map_or(0, |(_, r)| r.x - column.title.x);
    // Title: the recording and its analysis.
    root.draw(&Text::new(
        recording.title.clone(),
        (
            (column.title.x + left) as i32,
            (column.title.y + column.title.height / 2) as i32,
        ),
        font(font_px + 1).pos(Pos::new(HPos::Left, VPos::Center)),
    ))
    .map_err(fail)?;
    let bottom_panel = column.bottom_panel();
    for &(panel, rect) in &column.panels {
        let is_bottom = Some(panel) == bottom_panel;
        let axis = TimeAxis::new(rect, duration);
        match panel {
            Panel::Waveform => {
                let peak = (ov.peak_amplitude() * 1.05).max(1e-6);
                axes(
                    root,
                    rect,
                    left,
                    is_bottom,
                    font_px,
                    duration,
                    (-peak, peak),
                    "amplitude",
                    true,
                )?;
                draw_waveform(root, rect, recording, peak)?;
            }
            Panel::Script | Panel::Cues => {
                let script = panel == Panel::Script;
                strip_name(
                    root,
                    rect,
                    left,
                    font_px,
                    if script { "script" } else { "cues" },
                )?;
                match &recording.lipsync {
                    Some(ls) if script => {
                        draw_strip(root, rect, &axis, font_px, &ls.phonemes, |c| {
                            (colour::class_colour(*c), c.name().to_string())
                        })?
                    }
                    Some(ls) => draw_strip(root, rect, &axis, font_px, &ls.mouth_cues, |s| {
                        (colour::shape_colour(*s), s.letter().to_string())
                    })?,
                    None => {}
                }
                if is_bottom {
                    axes(
                        root,
                        rect,
                        left,
                        true,
                        font_px,
                        duration,
                        (0.0, 1.0),
                        "",
                        false,
                    )?;
                }
            }
            Panel::Spectrogram => {
                let top_khz = ov.max_frequency_hz / 1000.0;
                axes(
                    root,
                    rect,
                    left,
                    is_bottom,
                    font_px,
                    duration,
                    (0.0, top_khz),
                    "kHz",
                    false,
                )?;
                draw_formants(root, rect, recording)?;
                draw_colour_bar_labels(root, rect, font_px, scale)?;
            }
            Panel::F0 => {
                let (lo, hi) = recording.f0_range_hz;
                // The axis reaches below the search range's floor by the voicing band.
                let (foot, _) = f0_foot(rect, font_px);
                let per_px = (hi - lo) / f64::from(foot - rect.y as i32);
                let floor = lo - per_px * f64::from(rect.bottom() as i32 - foot);
                axes(
                    root,
                    rect,
                    left,
                    is_bottom,
                    font_px,
                    duration,
                    (floor, hi),
                    "F0 (Hz)",
                    true,
                )?;
                draw_f0(root, rect, recording, font_px)?;
            }
            Panel::Matches => {
                let range = match_range(recording);
                axes(
                    root, rect, left, is_bottom, font_px, duration, range, "distance", true,
                )?;
                draw_matches(root, rect, &axis, recording, range, font_px)?;
            }
        }
    }
    Ok(())
}

/// A chart over exactly `rect` (its labels in the `left` margin and, for the bottom panel,
/// under it), with its mesh and labels.
#[allow(clippy::too_many_arguments)]
fn axes<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    left: u32,
    bottom: bool,
    font_px: u32,
    duration_s: f64,
    (y0, y1): (f64, f64),
    y_name: &str,
    grid: bool,
) -> Result<()> {
    let below = if bottom { 3 * font_px } else { 0 };
    let area = root.clone().shrink(
        ((rect.x - left) as i32, rect.y as i32),
        (rect.width + left, rect.height + below),
    );
    let mut chart = ChartBuilder::on(&area)
        .y_label_area_size(left)
        .x_label_area_size(below)
        .build_cartesian_2d(0.0..duration_s.max(1e-9), y0..y1)
        .map_err(fail)?;
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    debug_assert_eq!(
        (xs.start, ys.start, xs.end - xs.start, ys.end - ys.start),
        (
            rect.x as i32,
            rect.y as i32,
            rect.width as i32,
            rect.height as i32
        ),
        "the chart's plotting area is the panel's rectangle"
    );
    // Grid lines at the labelled ticks only.
    let light = RGBColor(255, 255, 255).mix(0.0);
    let bold = RGBColor(190, 190, 190).mix(if grid { 0.6 } else { 0.0 });
    let time_label = |t: &f64| format!("{t:.1}");
    let value_label = |v: &f64| {
        if v.abs() >= 100.0 || *v == 0.0 {
            format!("{v:.0}")
        } else if v.abs() >= 1.0 {
            format!("{v:.1}")
        } else {
            format!("{v:.2}")
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(if bottom { 12 } else { 0 })
        .y_labels(if y_name.is_empty() { 0 } else { 5 })
        .label_style(font(font_px))
        .axis_desc_style(font(font_px))
        .light_line_style(light)
        .bold_line_style(bold)
        .axis_style(INK)
        .x_label_formatter(&time_label)
        .y_label_formatter(&value_label);
    if bottom {
        mesh.x_desc("time (s)");
    }
    if !y_name.is_empty() {
        mesh.y_desc(y_name);
    }
    mesh.draw().map_err(fail)
}

/// The name of a strip in the margin left of it.
fn strip_name<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    left: u32,
    font_px: u32,
    name: &str,
) -> Result<()> {
    root.draw(&Text::new(
        name.to_string(),
        (
            (rect.x - left + font_px / 2) as i32,
            (rect.y + rect.height / 2) as i32,
        ),
        font(font_px).pos(Pos::new(HPos::Left, VPos::Center)),
    ))
    .map_err(fail)
}

/// The rows `[y0, y1)` the waveform fills in a column whose samples span `lo..=hi`, in a panel
/// whose half height is `peak`: at least one row, at the zero line when the column is silent.
pub fn wave_rows(rect: Rect, peak: f64, lo: f32, hi: f32) -> (i32, i32) {
    let mid = f64::from(rect.y) + f64::from(rect.height) / 2.0;
    let half = f64::from(rect.height) / 2.0;
    let y = |v: f32| (mid - f64::from(v) / peak * half).floor() as i32;
    let (top, bottom) = (rect.y as i32, rect.bottom() as i32);
    let y0 = y(hi).clamp(top, bottom - 1);
    let y1 = (y(lo) + 1).clamp(y0 + 1, bottom);
    (y0, y1)
}

/// The waveform's envelope: each column filled from its highest sample to its lowest.
fn draw_waveform<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    recording: &Recording,
    peak: f64,
) -> Result<()> {
    let ov = &recording.overview;
    let style = rgb(WAVE).filled();
    for c in 0..ov.columns.min(rect.width as usize) {
        let (y0, y1) = wave_rows(rect, peak, ov.wave_min[c], ov.wave_max[c]);
        let x = (rect.x as usize + c) as i32;
        root.draw(&Rectangle::new([(x, y0), (x + 1, y1)], style))
            .map_err(fail)?;
    }
    Ok(())
}

/// A strip of labelled segments, each filled with its colour (the label where it fits).
fn draw_strip<DB: DrawingBackend, L>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    axis: &TimeAxis,
    font_px: u32,
    segments: &[Segment<L>],
    style: impl Fn(&L) -> (Rgb, String),
) -> Result<()> {
    let label_font =
        font(font_px.saturating_sub(2).max(8)).pos(Pos::new(HPos::Center, VPos::Center));
    let (top, bottom) = (rect.y as i32, rect.bottom() as i32);
    for s in segments {
        let (x0, x1) = axis.span(s.start_s, s.end_s);
        let (x0, x1) = (x0.max(rect.x as i32), x1.min(rect.right() as i32));
        if x1 <= x0 {
            continue;
        }
        let (c, label) = style(&s.value);
        // A filled rectangle covers [x0, x1) × [top, bottom) on both backends.
        root.draw(&Rectangle::new([(x0, top), (x1, bottom)], rgb(c).filled()))
            .map_err(fail)?;
        let (w, _) = root.estimate_text_size(&label, &label_font).map_err(fail)?;
        if (w as i32) + 4 <= x1 - x0 {
            root.draw(&Text::new(
                label,
                ((x0 + x1) / 2, (top + bottom) / 2),
                label_font.clone(),
            ))
            .map_err(fail)?;
        }
    }
    Ok(())
}

/// Runs of equal values along the columns: `(first column, one past the last, value)`.
fn runs(values: impl Iterator<Item = f32>) -> Vec<(usize, usize, f32)> {
    let mut out: Vec<(usize, usize, f32)> = Vec::new();
    for (c, v) in values.enumerate() {
        match out.last_mut() {
            Some(last) if last.1 == c && (last.2 == v || (last.2.is_nan() && v.is_nan())) => {
                last.1 = c + 1
            }
            _ => out.push((c, c + 1, v)),
        }
    }
    out
}

/// Formant tracks over the spectrogram: each frame's formants as short level strokes over
/// the columns it covers.
fn draw_formants<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    recording: &Recording,
) -> Result<()> {
    let ov = &recording.overview;
    let y = |f: f32| {
        f64::from(rect.bottom()) - f64::from(f) / ov.max_frequency_hz * f64::from(rect.height)
    };
    let style = rgb(colour::FORMANT).filled();
    let columns = ov.columns.min(rect.width as usize);
    for k in 0..super::overview::FORMANT_TRACKS {
        for (c0, c1, f) in runs((0..columns).map(|c| ov.formants_hz[c][k])) {
            if !f.is_finite() {
                continue;
            }
            let yy = y(f).round() as i32;
            let (x0, x1) = ((rect.x as usize + c0) as i32, (rect.x as usize + c1) as i32);
            root.draw(&Rectangle::new([(x0, yy - 1), (x1, yy + 1)], style))
                .map_err(fail)?;
        }
    }
    Ok(())
}

/// The colour bar's end labels: the scale's top (0 dB, the loudest bin) and floor.
fn draw_colour_bar_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    font_px: u32,
    scale: &SpectrogramScale,
) -> Result<()> {
    let bar = colour_bar_rect(rect, font_px);
    let x = (bar.right() + font_px / 3) as i32;
    let style = font(font_px.saturating_sub(2).max(8));
    root.draw(&Text::new(
        "0 dB".to_string(),
        (x, bar.y as i32),
        style.pos(Pos::new(HPos::Left, VPos::Top)),
    ))
    .map_err(fail)?;
    root.draw(&Text::new(
        format!("-{:.0} dB", scale.range_db),
        (x, bar.bottom() as i32),
        style.pos(Pos::new(HPos::Left, VPos::Bottom)),
    ))
    .map_err(fail)
}

/// The F0 panel's row of the search range's floor, above the voicing band along its foot,
/// and the band's height.
fn f0_foot(rect: Rect, font_px: u32) -> (i32, i32) {
    let band = (font_px / 3).max(3) as i32;
    (rect.bottom() as i32 - band - 2, band)
}

/// F0 as level strokes over each voiced frame's columns, and a voicing band along the
/// panel's foot.
fn draw_f0<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    recording: &Recording,
    font_px: u32,
) -> Result<()> {
    let ov = &recording.overview;
    let (lo, hi) = recording.f0_range_hz;
    let columns = ov.columns.min(rect.width as usize);
    let (foot, band) = f0_foot(rect, font_px);
    let bottom = rect.bottom() as i32;
    for (c0, c1, v) in runs((0..columns).map(|c| if ov.voiced[c] { 1.0 } else { 0.0 })) {
        if v > 0.0 {
            let (x0, x1) = ((rect.x as usize + c0) as i32, (rect.x as usize + c1) as i32);
            root.draw(&Rectangle::new(
                [(x0, bottom - band), (x1, bottom)],
                rgb(VOICED).filled(),
            ))
            .map_err(fail)?;
        }
    }
    let style = rgb(F0).filled();
    for (c0, c1, f) in runs((0..columns).map(|c| ov.f0_hz[c])) {
        if !f.is_finite() {
            continue;
        }
        // Above the voicing band: lo at its top edge, hi at the panel's top.
        let span = f64::from(foot - rect.y as i32);
        let y = f64::from(foot) - (f64::from(f) - lo) / (hi - lo) * span;
        let y = (y.round() as i32).clamp(rect.y as i32 + 1, foot);
        let (x0, x1) = ((rect.x as usize + c0) as i32, (rect.x as usize + c1) as i32);
        root.draw(&Rectangle::new([(x0, y - 1), (x1, y + 2)], style))
            .map_err(fail)?;
    }
    Ok(())
}

/// The distances shown: from the 1st percentile of the best to the 99th of the second (the
/// "unavailable" costs of silenced classes left out), padded by 5 %.
fn match_range(recording: &Recording) -> (f64, f64) {
    let Some(ls) = &recording.lipsync else {
        return (0.0, 1.0);
    };
    let ok = |v: f64| v.is_finite() && v.abs() < 1e5;
    let mut best: Vec<f64> = ls
        .frames
        .iter()
        .map(|f| f.candidates.best_distance)
        .filter(|&v| ok(v))
        .collect();
    let mut second: Vec<f64> = ls
        .frames
        .iter()
        .map(|f| f.candidates.second_distance)
        .filter(|&v| ok(v))
        .collect();
    if best.is_empty() || second.is_empty() {
        return (0.0, 1.0);
    }
    best.sort_by(f64::total_cmp);
    second.sort_by(f64::total_cmp);
    let pick = |v: &[f64], q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (pick(&best, 0.01), pick(&second, 0.99));
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Fig. 5: each analysis frame's best match distance as a point in its class's colour, the
/// second match's as a grey line above it (the gap is the decision's margin).
fn draw_matches<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    axis: &TimeAxis,
    recording: &Recording,
    (lo, hi): (f64, f64),
    font_px: u32,
) -> Result<()> {
    let Some(ls) = &recording.lipsync else {
        return Ok(());
    };
    if ls.frames.is_empty() {
        return Ok(());
    }
    let (top, bottom) = (rect.y as i32, rect.bottom() as i32);
    let y = |v: f64| {
        let y = f64::from(bottom) - (v - lo) / (hi - lo) * f64::from(rect.height);
        (y.round() as i32).clamp(top, bottom - 1)
    };
    // One frame per pixel column at most (the one covering the column's centre).
    let step = (ls.frames.len() as f64 / f64::from(rect.width)).max(1.0);
    let picks: Vec<usize> = (0..)
        .map(|i| (i as f64 * step) as usize)
        .take_while(|&i| i < ls.frames.len())
        .collect();
    let second: Vec<(i32, i32)> = picks
        .iter()
        .map(|&i| {
            let f = &ls.frames[i];
            (
                axis.x(f.time_s).round() as i32,
                y(f.candidates.second_distance),
            )
        })
        .collect();
    root.draw(&PathElement::new(second, rgb(SECOND).stroke_width(1)))
        .map_err(fail)?;
    let r = (font_px / 6).max(1) as i32;
    for &i in &picks {
        let f = &ls.frames[i];
        let (x, yy) = (
            axis.x(f.time_s).round() as i32,
            y(f.candidates.best_distance),
        );
        root.draw(&Rectangle::new(
            [(x - r, yy - r), (x + r + 1, yy + r + 1)],
            rgb(colour::class_colour(f.candidates.best)).filled(),
        ))
        .map_err(fail)?;
    }
    let legend = font(font_px.saturating_sub(2).max(8)).pos(Pos::new(HPos::Right, VPos::Top));
    root.draw(&Text::new(
        "points: best match (class colour); grey: second".to_string(),
        (rect.right() as i32 - 4, top + 2),
        legend,
    ))
    .map_err(fail)
}
