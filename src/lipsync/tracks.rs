//! Face-parameter tracks for rigs: jaw open, lip width, lip rounding, lower-lip tuck (f/v) and
//! lip closure, one value per animation frame in [0, 1].
//!
//! Each mouth shape has a target pose. The jaw opens a little more on louder speech (Lewis,
//! "Future directions": loudness as jaw rotation, on top of the shape). Smoothing is done
//! inside each cue only — a 3-frame median then a 3-frame mean over the frames of the cue —
//! so level jitter is removed while the step at every vowel/consonant boundary stays a
//! one-frame step (the paper found FIR smoothing across frames blurs exactly those).

use serde::Serialize;

use super::classes::Shape;
use super::cues::Segment;

/// One pose of the face parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePose {
    /// Jaw opening, 0 closed – 1 wide open.
    pub jaw_open: f64,
    /// Mouth-corner spread, 0 narrow (pucker) – 1 wide (smile).
    pub lip_width: f64,
    /// Lip rounding / protrusion, 0 – 1.
    pub lip_rounding: f64,
    /// Lower lip tucked under the upper teeth (f, v), 0 – 1.
    pub lower_lip_tuck: f64,
    /// Lips pressed together, 0 – 1.
    pub lip_closure: f64,
}

/// The target pose of a mouth shape (Preston Blair's drawings read as rig values).
pub fn shape_pose(shape: Shape) -> FacePose {
    let p = |jaw_open, lip_width, lip_rounding, lower_lip_tuck, lip_closure| FacePose {
        jaw_open,
        lip_width,
        lip_rounding,
        lower_lip_tuck,
        lip_closure,
    };
    match shape {
        Shape::A => p(0.0, 0.5, 0.1, 0.0, 1.0),
        Shape::B => p(0.15, 0.65, 0.0, 0.0, 0.0),
        Shape::C => p(0.45, 0.6, 0.05, 0.0, 0.0),
        Shape::D => p(0.8, 0.55, 0.0, 0.0, 0.0),
        Shape::E => p(0.4, 0.35, 0.6, 0.0, 0.0),
        Shape::F => p(0.15, 0.15, 1.0, 0.0, 0.0),
        Shape::G => p(0.1, 0.5, 0.0, 1.0, 0.0),
        Shape::H => p(0.35, 0.55, 0.0, 0.0, 0.0),
        Shape::X => p(0.0, 0.5, 0.0, 0.0, 0.6),
    }
}

/// Level (dB re the file's loud level) at which the jaw gets its shape's nominal opening;
/// at 0 dB it opens `1 + LOUDNESS_GAIN / 2` times as far, at −20 dB `1 − LOUDNESS_GAIN / 2`.
pub(crate) const LOUDNESS_GAIN: f64 = 0.4;

/// The face tracks, one value per animation frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct FaceTracks {
    /// Animation frames per second.
    pub fps: f64,
    /// Jaw opening.
    pub jaw_open: Vec<f64>,
    /// Lip width.
    pub lip_width: Vec<f64>,
    /// Lip rounding.
    pub lip_rounding: Vec<f64>,
    /// Lower-lip tuck.
    pub lower_lip_tuck: Vec<f64>,
    /// Lip closure.
    pub lip_closure: Vec<f64>,
}

impl FaceTracks {
    /// Number of animation frames.
    pub fn len(&self) -> usize {
        self.jaw_open.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.jaw_open.is_empty()
    }
}

/// The shape of each of `count` animation frames: the cue covering the frame's start.
pub fn shapes_per_frame(cues: &[Segment<Shape>], fps: f64, count: usize) -> Vec<Shape> {
    let mut out = Vec::with_capacity(count);
    let mut i = 0;
    for j in 0..count {
        let t = (j as f64 + 0.5) / fps;
        while i + 1 < cues.len() && cues[i].end_s <= t {
            i += 1;
        }
        out.push(cues.get(i).map_or(Shape::X, |c| c.value));
    }
    out
}

/// Smooths `x` within each run `[a, b)` of `runs` only: a 3-point median, then a 3-point mean,
/// both truncated at the run's ends.
pub fn smooth_within(x: &mut [f64], runs: &[(usize, usize)]) {
    for &(a, b) in runs {
        let seg = &x[a..b];
        let n = seg.len();
        if n < 3 {
            continue;
        }
        let med: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 || i + 1 == n {
                    seg[i]
                } else {
                    let mut w = [seg[i - 1], seg[i], seg[i + 1]];
                    w.sort_by(f64::total_cmp);
                    w[1]
                }
            })
            .collect();
        for i in 0..n {
            let lo = i.saturating_sub(1);
            let hi = (i + 2).min(n);
            x[a + i] = med[lo..hi].iter().sum::<f64>() / (hi - lo) as f64;
        }
    }
}

/// Builds the tracks from the cues and each animation frame's level in dB re the file's loud
/// level (`level_db`, one per animation frame).
pub fn face_tracks(cues: &[Segment<Shape>], level_db: &[f64], fps: f64) -> FaceTracks {
    let count = level_db.len();
    let shapes = shapes_per_frame(cues, fps, count);
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for j in 0..count {
        match runs.last_mut() {
            Some(r) if shapes[r.0] == shapes[j] => r.1 = j + 1,
            _ => runs.push((j, j + 1)),
        }
    }
    let mut t = FaceTracks {
        fps,
        ..FaceTracks::default()
    };
    for (j, &s) in shapes.iter().enumerate() {
        let pose = shape_pose(s);
        let loud = ((level_db[j] + 20.0) / 20.0).clamp(0.0, 1.0);
        let jaw = pose.jaw_open * (1.0 + LOUDNESS_GAIN * (loud - 0.5));
        t.jaw_open.push(jaw.clamp(0.0, 1.0));
        t.lip_width.push(pose.lip_width);
        t.lip_rounding.push(pose.lip_rounding);
        t.lower_lip_tuck.push(pose.lower_lip_tuck);
        t.lip_closure.push(pose.lip_closure);
    }
    smooth_within(&mut t.jaw_open, &runs);
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cue(a: f64, b: f64, value: Shape) -> Segment<Shape> {
        Segment {
            start_s: a,
            end_s: b,
            value,
        }
    }

    #[test]
    fn transitions_stay_sharp_and_jitter_is_smoothed_inside_cues() {
        // 10 frames of A then 10 of D at 10 fps, with the level jittering ±3 dB in the D part.
        let cues = [cue(0.0, 1.0, Shape::A), cue(1.0, 2.0, Shape::D)];
        let level: Vec<f64> = (0..20)
            .map(|j| if j % 2 == 0 { -6.0 } else { -12.0 })
            .collect();
        let t = face_tracks(&cues, &level, 10.0);
        assert_eq!(t.len(), 20);
        // Closed lips then open jaw, switching in one frame.
        assert_eq!(t.lip_closure[9], 1.0);
        assert_eq!(t.lip_closure[10], 0.0);
        assert_eq!(t.jaw_open[9], 0.0);
        assert!(t.jaw_open[10] > 0.7, "{}", t.jaw_open[10]);
        // A 3-tap moving average across the boundary would give a third of that.
        // Jitter inside D is smaller than the raw loudness modulation's.
        let raw: Vec<f64> = level[10..]
            .iter()
            .map(|l| 0.8 * (1.0 + LOUDNESS_GAIN * (((l + 20.0) / 20.0) - 0.5)))
            .collect();
        let variation = |x: &[f64]| x.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>();
        assert!(variation(&t.jaw_open[10..]) < 0.3 * variation(&raw));
        // Louder speech opens the jaw more.
        let loud = face_tracks(&[cue(0.0, 1.0, Shape::C)], &[0.0; 10], 10.0);
        let quiet = face_tracks(&[cue(0.0, 1.0, Shape::C)], &[-18.0; 10], 10.0);
        assert!(loud.jaw_open[5] > quiet.jaw_open[5] + 0.1);
        // Rounded and tucked shapes drive their own tracks.
        let f = face_tracks(
            &[cue(0.0, 0.5, Shape::F), cue(0.5, 1.0, Shape::G)],
            &[-6.0; 10],
            10.0,
        );
        assert_eq!(f.lip_rounding[2], 1.0);
        assert_eq!(f.lower_lip_tuck[7], 1.0);
        assert!(f.lip_width[2] < 0.2);
    }
}
