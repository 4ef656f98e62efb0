//! Timed segments: the phonetic script at the analysis rate, and mouth cues on the animation
//! frame grid with animation timing (minimum hold, no single-frame shapes, closures anticipated).
//!
//! Following the paper's advice, the classifier runs at twice the animation rate (or more)
//! and its scores are low-pass filtered down: each animation frame's cost is the
//! overlap-weighted sum of the costs of the analysis frames it covers (a box filter over the
//! animation frame), and a Viterbi pass at the animation rate with a minimum hold of at least
//! two frames picks the shapes.

use serde::Serialize;

use super::classes::{Shape, ShapeSet};
use super::decode::CostMatrix;
use super::frames::FrameView;

/// A labelled time span `[start_s, end_s)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Segment<L> {
    /// Start, seconds.
    #[serde(rename = "start")]
    pub start_s: f64,
    /// End, seconds.
    #[serde(rename = "end")]
    pub end_s: f64,
    /// The label.
    pub value: L,
}

/// Merges runs of equal labels over consecutive spans `bounds[i]..bounds[i + 1]`.
fn merge<L: Copy + PartialEq>(labels: &[L], bounds: &[f64]) -> Vec<Segment<L>> {
    let mut out: Vec<Segment<L>> = Vec::new();
    for (i, &value) in labels.iter().enumerate() {
        let (start_s, end_s) = (bounds[i], bounds[i + 1]);
        match out.last_mut() {
            Some(last) if last.value == value => last.end_s = end_s,
            _ => out.push(Segment {
                start_s,
                end_s,
                value,
            }),
        }
    }
    out
}

/// Segments from one label per analysis frame: frame n spans the hop it owns,
/// [start_sample, end_sample) at `sample_rate_hz`; the first starts at 0 and the last ends at
/// `duration_s`, so the segments cover the file without gaps or overlaps.
pub fn frame_segments<L: Copy + PartialEq, F: FrameView + ?Sized>(
    labels: &[L],
    frames: &F,
    sample_rate_hz: u32,
    duration_s: f64,
) -> Vec<Segment<L>> {
    assert_eq!(labels.len(), frames.len());
    if frames.is_empty() {
        return Vec::new();
    }
    let rate = f64::from(sample_rate_hz);
    let mut bounds: Vec<f64> = std::iter::once(0.0)
        .chain((1..frames.len()).map(|t| frames.start_sample(t) as f64 / rate))
        .collect();
    bounds.push(duration_s);
    // Frames whose hop starts past the end (rounding) collapse onto it.
    for b in bounds.iter_mut() {
        *b = b.min(duration_s);
    }
    merge(labels, &bounds)
        .into_iter()
        .filter(|s| s.end_s > s.start_s)
        .collect()
}

/// Number of animation frames covering `duration_s` at `fps` (the last may be partial).
pub fn animation_frames(duration_s: f64, fps: f64) -> usize {
    ((duration_s * fps - 1e-9).ceil() as usize).max(1)
}

/// Costs per animation frame: the overlap-weighted sum of the analysis frames' costs over the
/// animation frame, in units of a 1/60 s frame (so the weight of the evidence per second does
/// not depend on the analysis or animation rate).
pub fn animation_costs<F: FrameView + ?Sized>(
    costs: &CostMatrix,
    frames: &F,
    sample_rate_hz: u32,
    duration_s: f64,
    fps: f64,
) -> CostMatrix {
    let rate = f64::from(sample_rate_hz);
    let count = animation_frames(duration_s, fps);
    let mut out = CostMatrix::zeros(count, costs.labels);
    let hop_bounds = |n: usize| -> (f64, f64) {
        let start = if n == 0 {
            0.0
        } else {
            frames.start_sample(n) as f64 / rate
        };
        let end = if n + 1 == frames.len() {
            duration_s.max(start)
        } else {
            frames.end_sample(n) as f64 / rate
        };
        (start, end)
    };
    let mut n = 0;
    for j in 0..count {
        let (a, b) = (
            j as f64 / fps,
            ((j + 1) as f64 / fps).min(duration_s.max(j as f64 / fps)),
        );
        // Analysis frames overlapping [a, b).
        while n + 1 < frames.len() && hop_bounds(n).1 <= a {
            n += 1;
        }
        let mut m = n;
        let row = out.row_mut(j);
        let mut weight_total = 0.0;
        while m < frames.len() {
            let (s, e) = hop_bounds(m);
            if s >= b {
                break;
            }
            let w = (e.min(b) - s.max(a)).max(0.0) * 60.0;
            if w > 0.0 {
                weight_total += w;
                for (o, c) in row.iter_mut().zip(costs.row(m)) {
                    *o += w * c;
                }
            }
            m += 1;
        }
        if weight_total == 0.0 && !frames.is_empty() {
            // A sliver past the last hop: use the nearest frame with a nominal weight.
            let m = n.min(frames.len() - 1);
            row.copy_from_slice(costs.row(m));
        }
    }
    out
}

/// [`animation_costs`] built a frame at a time: each analysis frame's costs are added into the
/// animation frames its hop overlaps as they come, so the analysis-rate cost matrix is never
/// held. The same sums in the same order, so the same numbers.
#[derive(Clone, Debug)]
pub struct AnimationCosts {
    out: CostMatrix,
    weights: Vec<f64>,
    last_row: Vec<f64>,
    rate: f64,
    fps: f64,
    duration_s: f64,
    frames: usize,
    pushed: usize,
}

impl AnimationCosts {
    /// An accumulator of `labels` costs for `frames` analysis frames at `sample_rate_hz` of a
    /// file `duration_s` long, animated at `fps`.
    pub fn new(
        labels: usize,
        frames: usize,
        sample_rate_hz: u32,
        duration_s: f64,
        fps: f64,
    ) -> Self {
        let count = animation_frames(duration_s, fps);
        AnimationCosts {
            out: CostMatrix::zeros(count, labels),
            weights: vec![0.0; count],
            last_row: vec![0.0; labels],
            rate: f64::from(sample_rate_hz),
            fps,
            duration_s,
            frames,
            pushed: 0,
        }
    }

    /// Adds the next analysis frame, which owns samples `start_sample..end_sample`.
    pub fn push(&mut self, start_sample: usize, end_sample: usize, row: &[f64]) {
        let n = self.pushed;
        let start = if n == 0 {
            0.0
        } else {
            start_sample as f64 / self.rate
        };
        let end = if n + 1 == self.frames {
            self.duration_s.max(start)
        } else {
            end_sample as f64 / self.rate
        };
        let count = self.weights.len();
        let mut j = ((start * self.fps).floor() as usize).saturating_sub(1);
        while j < count {
            let a = j as f64 / self.fps;
            if a >= end {
                break;
            }
            let b = ((j + 1) as f64 / self.fps).min(self.duration_s.max(a));
            let w = (end.min(b) - start.max(a)).max(0.0) * 60.0;
            if w > 0.0 {
                self.weights[j] += w;
                for (o, c) in self.out.row_mut(j).iter_mut().zip(row) {
                    *o += w * c;
                }
            }
            j += 1;
        }
        self.last_row.copy_from_slice(row);
        self.pushed += 1;
    }

    /// The animation-rate costs (an animation frame no hop reaches gets the last frame's).
    pub fn finish(mut self) -> CostMatrix {
        if self.pushed > 0 {
            for j in 0..self.weights.len() {
                if self.weights[j] == 0.0 {
                    self.out.row_mut(j).copy_from_slice(&self.last_row);
                }
            }
        }
        self.out
    }
}

/// Mouth-cue timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CueTiming {
    /// Animation frames per second.
    pub fps: f64,
    /// Shortest cue, animation frames (the decoder enforces it; at least 2 means no
    /// single-frame shapes).
    pub min_hold_frames: usize,
    /// Closed shapes (A) start this many frames early, taken from the shape before when it
    /// stays at least `min_hold_frames` long (lips close before a b/p/m is heard).
    pub anticipation_frames: usize,
    /// The shapes allowed in the output.
    pub shapes: ShapeSet,
}

/// Moves the start of every A run `anticipation` frames earlier where the run before it is an
/// open shape that keeps at least `min_hold` frames.
pub fn anticipate_closures(path: &mut [Shape], anticipation: usize, min_hold: usize) {
    if anticipation == 0 {
        return;
    }
    let mut j = 1;
    while j < path.len() {
        if path[j] == Shape::A && path[j - 1] != Shape::A && path[j - 1] != Shape::X {
            let prev = path[j - 1];
            let mut start = j;
            while start > 0 && path[start - 1] == prev {
                start -= 1;
            }
            let prev_len = j - start;
            let shift = anticipation.min(prev_len.saturating_sub(min_hold));
            for p in &mut path[j - shift..j] {
                *p = Shape::A;
            }
        }
        j += 1;
    }
}

/// Redraws every rest (X) of at most `longest` animation frames that has another shape on both
/// sides as B: a short silence inside speech is usually a stop closure (t, k, d, g), whose
/// mouth is the slightly open B, not the relaxed rest.
pub fn stop_closures(path: &mut [Shape], longest: usize) {
    if longest == 0 {
        return;
    }
    let mut j = 0;
    while j < path.len() {
        if path[j] != Shape::X {
            j += 1;
            continue;
        }
        let start = j;
        while j < path.len() && path[j] == Shape::X {
            j += 1;
        }
        if start > 0 && j < path.len() && j - start <= longest {
            path[start..j].fill(Shape::B);
        }
    }
}

/// Draws closed lips (A) over every span `(start_s, end_s)` of `closures` on which the decoded
/// `path` (one shape per animation frame at `fps`) shows none: the span's frames, widened to
/// `min_hold` frames about its centre. An animator's rule (and Rhubarb's with a dialog file):
/// a known M, B or P is always seen closed, however short the decoder found it.
pub fn keep_closures(path: &mut [Shape], closures: &[(f64, f64)], fps: f64, min_hold: usize) {
    let n = path.len();
    for &(a, b) in closures {
        let first = ((a * fps).floor().max(0.0) as usize).min(n);
        let end = ((b * fps).ceil().max(0.0) as usize).clamp(first, n);
        if first == end || path[first..end].contains(&Shape::A) {
            continue;
        }
        let len = (end - first).max(min_hold).min(n);
        let centre = 0.5 * (a + b) * fps;
        let start = ((centre - 0.5 * len as f64).round().max(0.0) as usize).min(n - len);
        path[start..start + len].fill(Shape::A);
    }
}

/// Cues from one shape per animation frame: frame j spans [j / fps, (j + 1) / fps), the last
/// ends at `duration_s`; shapes outside the allowed set become their basic substitutes.
pub fn build_cues(path: &[Shape], duration_s: f64, timing: &CueTiming) -> Vec<Segment<Shape>> {
    let mut shapes: Vec<Shape> = path.to_vec();
    anticipate_closures(
        &mut shapes,
        timing.anticipation_frames,
        timing.min_hold_frames,
    );
    for s in &mut shapes {
        *s = timing.shapes.convert(*s);
    }
    let mut bounds: Vec<f64> = (0..shapes.len())
        .map(|j| (j as f64 / timing.fps).min(duration_s))
        .collect();
    bounds.push(duration_s);
    merge(&shapes, &bounds)
        .into_iter()
        .filter(|s| s.end_s > s.start_s)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known closure the decoder dropped is drawn A for at least the minimum hold, centred on
    /// it; one already shown, and the shapes elsewhere, are left alone.
    #[test]
    fn keep_closures_draws_every_known_closure() {
        use Shape::*;
        // 30 fps: frame j spans [j/30, (j+1)/30).
        let mut path = vec![X, C, C, C, C, C, D, D, D, B, B, A, A, X];
        let closures = [
            (0.100, 0.130), // 30 ms inside frame 3: 2 frames about 0.115 s, frames 2-3
            (0.360, 0.400), // frames 10-11, already A at 11: kept as it is
            (0.440, 0.600), // runs past the end: clamped
        ];
        keep_closures(&mut path, &closures, 30.0, 2);
        assert_eq!(path, vec![X, C, A, A, C, C, D, D, D, B, B, A, A, A]);
        // Longer than the hold: every frame it touches.
        let mut path = vec![C; 10];
        keep_closures(&mut path, &[(0.05, 0.16)], 30.0, 2);
        assert_eq!(path, [C, A, A, A, A, C, C, C, C, C]);
        // Nothing to draw on.
        let mut empty: Vec<Shape> = Vec::new();
        keep_closures(&mut empty, &[(0.0, 1.0)], 30.0, 2);
        assert!(empty.is_empty());
    }
    use crate::analysis::Frame;

    fn frames(count: usize, hop: usize) -> Vec<Frame> {
        (0..count)
            .map(|n| Frame {
                time_s: 0.0,
                start_sample: n * hop,
                end_sample: (n + 1) * hop,
                gain: 0.0,
                error: 1.0,
                voicing_error: 1.0,
                rms: 0.0,
                voiced: false,
                f0_hz: None,
                reflection: vec![],
                coefficients: vec![],
            })
            .collect()
    }

    #[test]
    fn frame_segments_cover_the_file_exactly() {
        let f = frames(5, 100); // 1000 Hz, 0.1 s hops, duration 0.47 s
        let segs = frame_segments(&[1, 1, 2, 2, 3], f.as_slice(), 1000, 0.47);
        assert_eq!(segs.len(), 3);
        assert_eq!(segs[0].start_s, 0.0);
        assert_eq!((segs[0].end_s, segs[1].start_s), (0.2, 0.2));
        assert_eq!(segs[2].end_s, 0.47);
    }

    #[test]
    fn animation_costs_are_box_filtered_analysis_costs() {
        // 60 analysis frames/s, 30 animation frames/s: each animation frame is the sum of two.
        let f = frames(6, 100); // hop 100 samples at 6000 Hz = 1/60 s
        let costs = CostMatrix {
            labels: 2,
            data: vec![0.0, 1.0, 1.0, 0.0, 2.0, 2.0, 4.0, 0.0, 1.0, 1.0, 3.0, 5.0],
        };
        let anim = animation_costs(&costs, f.as_slice(), 6000, 0.1, 30.0);
        assert_eq!(anim.frames(), 3);
        let expect = [[1.0, 1.0], [6.0, 2.0], [4.0, 6.0]];
        for (j, e) in expect.iter().enumerate() {
            for (k, want) in e.iter().enumerate() {
                assert!(
                    (anim.row(j)[k] - want).abs() < 1e-9,
                    "{j} {k}: {:?}",
                    anim.row(j)
                );
            }
        }
    }

    #[test]
    fn the_accumulated_costs_are_the_box_filtered_costs() {
        // Hops of 160 samples at 16 kHz (100 frames/s) animated at 24, 30 and 60 fps, and
        // 60 frames/s hops at 30 fps; durations that end inside and past the last hop.
        for (hop, rate, n, duration) in [
            (160usize, 16_000u32, 57usize, 0.5655),
            (160, 16_000, 3, 0.03),
            (267, 16_000, 40, 0.667),
        ] {
            let f = frames(n, hop);
            let costs = CostMatrix {
                labels: 3,
                data: (0..n * 3).map(|i| ((i * 37) % 11) as f64 - 4.5).collect(),
            };
            for fps in [24.0, 30.0, 60.0] {
                let whole = animation_costs(&costs, f.as_slice(), rate, duration, fps);
                let mut acc = AnimationCosts::new(3, n, rate, duration, fps);
                for (t, fr) in f.iter().enumerate() {
                    acc.push(fr.start_sample, fr.end_sample, costs.row(t));
                }
                assert_eq!(
                    acc.finish(),
                    whole,
                    "hop {hop}, {n} frames, {duration} s, {fps} fps"
                );
            }
        }
    }

    #[test]
    fn short_rests_inside_speech_become_stop_closures() {
        use Shape::*;
        let mut p = vec![X, X, C, X, X, C, X, X, X, X, D, X, X];
        stop_closures(&mut p, 3);
        // The leading and trailing rests stay, the 2-frame one goes, the 4-frame one stays.
        assert_eq!(p, vec![X, X, C, B, B, C, X, X, X, X, D, X, X]);
        let mut q = vec![C, X, C];
        stop_closures(&mut q, 0);
        assert_eq!(q, vec![C, X, C]);
    }

    #[test]
    fn closures_are_anticipated_without_breaking_the_hold() {
        use Shape::*;
        let mut p = vec![C, C, C, C, A, A, X, X, B, B, A, A];
        anticipate_closures(&mut p, 1, 2);
        assert_eq!(p, vec![C, C, C, A, A, A, X, X, B, B, A, A]);
        let cues = build_cues(
            &p,
            0.4,
            &CueTiming {
                fps: 30.0,
                min_hold_frames: 2,
                anticipation_frames: 0,
                shapes: ShapeSet::BASIC,
            },
        );
        // Basic shapes: X becomes A and merges with its neighbours.
        let values: Vec<Shape> = cues.iter().map(|c| c.value).collect();
        assert_eq!(values, vec![C, A, B, A]);
        assert_eq!(cues.last().unwrap().end_s, 0.4);
        assert!((cues[1].start_s - 0.1).abs() < 1e-12);
    }
}
