//! Moho / OpenToonz switch files (`MohoSwitch1`), as Rhubarb 1.14 writes them (`-f dat`):
//! one `frame shape` line per cue, frame = 1 + ⌊fps × start⌋, a cue landing on the frame of
//! the cue before it skipped, and a closing rest line at the end frame (one later if it would
//! repeat the last frame). Shapes as letters or as Preston Blair names
//! (`--datUsePrestonBlair`): MBP etc E AI O U FV L rest.

use std::fmt::Write as _;

use crate::lipsync::{Segment, Shape, ShapeSet};

/// How shapes are spelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Names {
    /// A–H, X.
    Letters,
    /// MBP etc E AI O U FV L rest.
    PrestonBlair,
}

fn name(shape: Shape, names: Names) -> String {
    match names {
        Names::Letters => shape.letter().to_string(),
        Names::PrestonBlair => shape.preston_blair().to_owned(),
    }
}

/// The 1-based switch-file frame of time `t` at `fps`. Times on an exact frame boundary map to
/// that frame (the tolerance absorbs the rounding of j / fps).
pub fn frame_number(t: f64, fps: f64) -> i64 {
    1 + (fps * t + 1e-6).floor() as i64
}

/// The switch file of `cues` at `fps`.
pub fn switch_file(
    cues: &[Segment<Shape>],
    duration_s: f64,
    fps: f64,
    names: Names,
    shapes: ShapeSet,
) -> String {
    let mut s = String::from("MohoSwitch1\n");
    let mut last = 0i64;
    let rest = shapes.convert(Shape::X);
    let dummy = [Segment {
        start_s: 0.0,
        end_s: 0.0,
        value: rest,
    }];
    let cues = if cues.is_empty() { &dummy[..] } else { cues };
    for c in cues {
        let frame = frame_number(c.start_s, fps);
        if frame == last {
            continue;
        }
        let _ = writeln!(s, "{frame} {}", name(c.value, names));
        last = frame;
    }
    let mut end = frame_number(duration_s, fps);
    if end == last {
        end += 1;
    }
    let _ = writeln!(s, "{end} {}", name(rest, names));
    s
}
