//! Where each panel of a figure goes, in pixels: the panels are stacked on one time axis
//! (one column of them per recording, side by side for `--compare`), so every panel of a
//! column shares its x position and width and one pixel column is one overview column.

use std::str::FromStr;

use crate::error::{Error, Result};

/// A panel of the figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Panel {
    /// The waveform's envelope (each pixel column's lowest and highest sample).
    Waveform,
    /// The phonetic script: thirteen-class segments as a labelled strip.
    Script,
    /// The mouth cues as a labelled strip.
    Cues,
    /// The LPC spectrogram with formant tracks.
    Spectrogram,
    /// F0 and voicing.
    F0,
    /// The Fig. 5 best and second match distances per analysis frame.
    Matches,
}

impl Panel {
    /// Every panel, top to bottom.
    pub const ALL: [Panel; 6] = [
        Panel::Waveform,
        Panel::Script,
        Panel::Cues,
        Panel::Spectrogram,
        Panel::F0,
        Panel::Matches,
    ];

    /// The name `--what` takes.
    pub fn name(self) -> &'static str {
        match self {
            Panel::Waveform => "waveform",
            Panel::Script => "script",
            Panel::Cues => "cues",
            Panel::Spectrogram => "spectrogram",
            Panel::F0 => "f0",
            Panel::Matches => "matches",
        }
    }

    /// Whether the panel shows the lip-sync's results.
    pub fn needs_lipsync(self) -> bool {
        matches!(self, Panel::Script | Panel::Cues | Panel::Matches)
    }

    /// A strip has a fixed height; the other panels share the height left in proportion to
    /// this weight.
    fn weight(self) -> Option<f64> {
        match self {
            Panel::Waveform => Some(2.0),
            Panel::Script | Panel::Cues => None,
            Panel::Spectrogram => Some(4.0),
            Panel::F0 | Panel::Matches => Some(1.5),
        }
    }

    fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// A set of panels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Panels(u8);

impl Panels {
    /// Every panel.
    pub const ALL: Panels = Panels(0b11_1111);
    /// The default of `--compare`: each recording's waveform and spectrogram.
    pub const COMPARE: Panels = Panels(0b00_1001);

    /// The set of the given panels.
    pub fn of(panels: &[Panel]) -> Panels {
        Panels(panels.iter().fold(0, |bits, p| bits | p.bit()))
    }

    /// Whether `panel` is in the set.
    pub fn contains(self, panel: Panel) -> bool {
        self.0 & panel.bit() != 0
    }

    /// The panels of the set, top to bottom.
    pub fn iter(self) -> impl Iterator<Item = Panel> {
        Panel::ALL.into_iter().filter(move |&p| self.contains(p))
    }

    /// Whether any panel shows the lip-sync's results.
    pub fn needs_lipsync(self) -> bool {
        self.iter().any(Panel::needs_lipsync)
    }

    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl FromStr for Panels {
    type Err = Error;

    /// `all`, or a comma-separated list of panel names (`waveform,spectrogram`).
    fn from_str(text: &str) -> Result<Panels> {
        let mut bits = 0;
        for word in text.split(',').map(str::trim) {
            if word.eq_ignore_ascii_case("all") {
                bits |= Panels::ALL.0;
                continue;
            }
            let panel = Panel::ALL
                .into_iter()
                .find(|p| p.name().eq_ignore_ascii_case(word))
                .ok_or_else(|| {
                    Error::invalid(
                        "panel",
                        word,
                        format!(
                            "expected all or a comma-separated list of {}",
                            Panel::ALL.map(Panel::name).join(", ")
                        ),
                    )
                })?;
            bits |= panel.bit();
        }
        Ok(Panels(bits))
    }
}

/// A figure's size in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
}

impl Default for Size {
    fn default() -> Self {
        Size {
            width_px: 1600,
            height_px: 900,
        }
    }
}

/// The largest figure side, pixels (a 8000 × 8000 bitmap is 192 MB).
pub const MAX_SIDE_PX: u32 = 8000;

impl FromStr for Size {
    type Err = Error;

    /// `WxH` in pixels, e.g. `1600x900`.
    fn from_str(text: &str) -> Result<Size> {
        let bad = || {
            Error::invalid(
                "size",
                text,
                format!("expected WIDTHxHEIGHT in pixels, e.g. 1600x900, each 1-{MAX_SIDE_PX}"),
            )
        };
        let (w, h) = text.trim().split_once(['x', 'X', '×']).ok_or_else(bad)?;
        let side = |s: &str| match s.trim().parse::<u32>() {
            Ok(v) if (1..=MAX_SIDE_PX).contains(&v) => Ok(v),
            _ => Err(bad()),
        };
        Ok(Size {
            width_px: side(w)?,
            height_px: side(h)?,
        })
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width_px, self.height_px)
    }
}

/// A rectangle of pixels: columns `x..x + width`, rows `y..y + height` (y grows downwards).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl Rect {
    /// One past the right column.
    pub fn right(&self) -> u32 {
        self.x + self.width
    }

    /// One past the bottom row.
    pub fn bottom(&self) -> u32 {
        self.y + self.height
    }
}

/// One recording's column of panels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnLayout {
    /// The title's row band (the recording's name and settings).
    pub title: Rect,
    /// The plotting rectangle of each panel, top to bottom (axes and labels lie outside).
    pub panels: Vec<(Panel, Rect)>,
}

impl ColumnLayout {
    /// The plotting rectangle of `panel`, if the figure has it.
    pub fn rect(&self, panel: Panel) -> Option<Rect> {
        self.panels
            .iter()
            .find(|(p, _)| *p == panel)
            .map(|&(_, r)| r)
    }

    /// The plotting width shared by every panel of the column.
    pub fn plot_width(&self) -> u32 {
        self.panels.first().map_or(0, |(_, r)| r.width)
    }

    /// The panel whose tick labels and "time (s)" sit under it.
    pub fn bottom_panel(&self) -> Option<Panel> {
        self.panels.last().map(|&(p, _)| p)
    }
}

/// Where everything of a figure goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// The figure's size.
    pub size: Size,
    /// The label font's size, pixels.
    pub font_px: u32,
    /// One column per recording, left to right.
    pub columns: Vec<ColumnLayout>,
}

impl Layout {
    /// The layout of `panels` for `recordings` recordings side by side in a figure of `size`;
    /// an error names the smallest size that fits when this one does not.
    pub fn new(size: Size, panels: Panels, recordings: usize) -> Result<Layout> {
        if panels.is_empty() {
            return Err(Error::invalid(
                "panel list",
                "(empty)",
                "expected at least one panel",
            ));
        }
        let recordings = recordings.max(1) as u32;
        // Text scales with the figure: 15 px at 1600 x 900, never below 10 px.
        let scale = (f64::from(size.width_px) / recordings as f64 / 1600.0)
            .min(f64::from(size.height_px) / 900.0);
        let font_px = ((15.0 * scale).round() as u32).clamp(10, 40);
        let f = f64::from(font_px);
        let left = (5.2 * f).round() as u32;
        let right = (4.6 * f).round() as u32;
        let top = (2.2 * f).round() as u32;
        let bottom = (3.0 * f).round() as u32;
        let gap = (1.0 * f).round() as u32;
        let strip = (1.7 * f).round() as u32;
        let min_panel = 2 * font_px;
        let min_width = 100;

        let list: Vec<Panel> = panels.iter().collect();
        let strips = list.iter().filter(|p| p.weight().is_none()).count() as u32;
        let weighted: f64 = list.iter().filter_map(|p| p.weight()).sum();
        let lightest = list
            .iter()
            .filter_map(|p| p.weight())
            .fold(f64::INFINITY, f64::min);
        let gaps = gap * (list.len() as u32 - 1);
        let fixed = top + bottom + gaps + strips * strip;
        let column_width = size.width_px / recordings;
        let too_small = size.height_px < fixed + min_panel
            || (weighted > 0.0
                && f64::from(size.height_px - fixed) * lightest / weighted < f64::from(min_panel))
            || column_width < left + right + min_width;
        if too_small {
            let need_h = fixed
                + if weighted > 0.0 {
                    (f64::from(min_panel) * weighted / lightest).ceil() as u32
                } else {
                    0
                };
            let need_w = recordings * (left + right + min_width);
            return Err(Error::invalid(
                "size",
                size,
                format!(
                    "too small for {} panel{} at {font_px} px text; at least {}x{} is needed",
                    list.len(),
                    if list.len() == 1 { "" } else { "s" },
                    need_w.max(size.width_px),
                    need_h.max(size.height_px)
                ),
            ));
        }
        let spare = f64::from(size.height_px - fixed);
        let columns = (0..recordings)
            .map(|k| {
                let x0 = k * column_width;
                let x = x0 + left;
                let width = column_width - left - right;
                let mut y = top;
                let mut panels_out = Vec::with_capacity(list.len());
                let mut used_weight = 0.0;
                for (i, &p) in list.iter().enumerate() {
                    let height = match p.weight() {
                        None => strip,
                        Some(w) => {
                            // Rounded at running totals so the heights add up exactly.
                            let before = (spare * used_weight / weighted).round() as u32;
                            used_weight += w;
                            let after = (spare * used_weight / weighted).round() as u32;
                            after - before
                        }
                    };
                    if i > 0 {
                        // Strips hang under the panel above them.
                        y += if p.weight().is_none() { gap / 4 } else { gap };
                    }
                    panels_out.push((
                        p,
                        Rect {
                            x,
                            y,
                            width,
                            height,
                        },
                    ));
                    y += height;
                }
                ColumnLayout {
                    title: Rect {
                        x: x0,
                        y: 0,
                        width: column_width,
                        height: top,
                    },
                    panels: panels_out,
                }
            })
            .collect();
        Ok(Layout {
            size,
            font_px,
            columns,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_panel_lists_parse_and_bad_ones_say_what_is_expected() {
        assert_eq!(
            "1600x900".parse::<Size>().unwrap(),
            Size {
                width_px: 1600,
                height_px: 900
            }
        );
        assert_eq!("800X600".parse::<Size>().unwrap().height_px, 600);
        assert_eq!("640×480".parse::<Size>().unwrap().width_px, 640);
        for bad in [
            "", "1600", "0x900", "1600x", "axb", "9000x100", "-5x10", "16.5x9",
        ] {
            let err = bad.parse::<Size>().unwrap_err().to_string();
            assert!(err.contains("WIDTHxHEIGHT"), "{bad}: {err}");
        }
        let p: Panels = "waveform, spectrogram".parse().unwrap();
        assert_eq!(
            p.iter().collect::<Vec<_>>(),
            [Panel::Waveform, Panel::Spectrogram]
        );
        assert!(!p.needs_lipsync());
        assert_eq!("all".parse::<Panels>().unwrap(), Panels::ALL);
        assert!("cues".parse::<Panels>().unwrap().needs_lipsync());
        let err = "waveform,spectrum"
            .parse::<Panels>()
            .unwrap_err()
            .to_string();
        assert!(err.contains("spectrum") && err.contains("matches"), "{err}");
    }

    #[test]
    fn panels_stack_without_overlap_inside_the_figure() {
        for (size, recordings) in [
            (Size::default(), 1),
            (Size::default(), 2),
            ("640x480".parse().unwrap(), 1),
            ("3000x2000".parse().unwrap(), 2),
        ] {
            let layout = Layout::new(size, Panels::ALL, recordings).unwrap();
            assert_eq!(layout.columns.len(), recordings);
            for column in &layout.columns {
                let panels = &column.panels;
                assert_eq!(panels.len(), 6);
                for pair in panels.windows(2) {
                    assert!(pair[0].1.bottom() <= pair[1].1.y, "{size} {pair:?}");
                    assert_eq!(pair[0].1.x, pair[1].1.x);
                    assert_eq!(pair[0].1.width, pair[1].1.width);
                }
                let last = panels.last().unwrap().1;
                assert!(
                    last.bottom() + 2 * layout.font_px <= size.height_px,
                    "{size}"
                );
                assert!(last.right() <= size.width_px);
                assert!(panels[0].1.y >= column.title.bottom());
                // The spectrogram gets the most height; strips are the thinnest.
                let h = |p| column.rect(p).unwrap().height;
                assert!(h(Panel::Spectrogram) > h(Panel::Waveform));
                assert!(h(Panel::Waveform) > h(Panel::F0));
                assert!(h(Panel::F0) > h(Panel::Cues));
            }
            if recordings == 2 {
                let (a, b) = (&layout.columns[0], &layout.columns[1]);
                assert!(a.panels[0].1.right() < b.panels[0].1.x);
                assert_eq!(a.plot_width(), b.plot_width());
            }
        }
        let d = Layout::new(Size::default(), Panels::ALL, 1).unwrap();
        assert_eq!(d.font_px, 15);
    }

    #[test]
    fn a_figure_too_small_for_its_panels_is_refused_with_the_size_needed() {
        let tiny = Size {
            width_px: 200,
            height_px: 100,
        };
        let err = Layout::new(tiny, Panels::ALL, 1).unwrap_err().to_string();
        assert!(err.contains("200x100") && err.contains("at least"), "{err}");
        // One panel fits where six do not.
        let small: Size = "400x160".parse().unwrap();
        assert!(Layout::new(small, Panels::ALL, 1).is_err());
        assert!(Layout::new(small, "spectrogram".parse().unwrap(), 1).is_ok());
        assert!(Layout::new(Size::default(), "".parse().unwrap_or(Panels(0)), 1).is_err());
    }
}
