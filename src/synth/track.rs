//! Frame parameters laid out for synthesis, and where a source position falls between frames.
//!
//! Parameters live at the frame centres c_m = (m + ½)·hop. A source position p (in samples at
//! the analysis rate) lies between frames m and m + 1 with weight w = p / hop − ½ − m; before the
//! first centre and after the last the end frame is held. Every per-sample parameter (reflection
//! coefficients, gain, F0, voicing) is interpolated linearly with that weight.

use crate::analysis::{Analysis, AnalysisConfig};

/// Where a source position falls on the frame grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GridPoint {
    /// The frame before (or at) the position.
    pub m0: usize,
    /// The frame after it (equal to `m0` at the ends).
    pub m1: usize,
    /// Interpolation weight of `m1`, in [0, 1].
    pub w: f64,
}

/// The frame grid of an analysis: its hop (as frames per sample) and frame count.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Grid {
    /// 1 / hop: a multiply per lookup instead of a divide.
    pub frames_per_sample: f64,
    pub count: usize,
}

impl Grid {
    pub fn of(analysis: &Analysis) -> Self {
        Grid {
            frames_per_sample: Self::frames_per_sample(&analysis.config),
            count: analysis.frames.len(),
        }
    }

    /// 1 / hop of an analysis configuration.
    pub fn frames_per_sample(config: &AnalysisConfig) -> f64 {
        1.0 / config.hop_samples()
    }

    /// The frames around source position `pos` (samples) and the weight of the later one.
    #[inline]
    pub fn locate(&self, pos: f64) -> GridPoint {
        if self.count < 2 {
            return GridPoint {
                m0: 0,
                m1: 0,
                w: 0.0,
            };
        }
        let u = pos * self.frames_per_sample - 0.5;
        // `u > 0` here, so truncation is the floor (and avoids a libm call).
        if u <= 0.0 || u.is_nan() {
            return GridPoint {
                m0: 0,
                m1: 0,
                w: 0.0,
            };
        }
        let last = self.count - 1;
        let m0 = u as usize;
        if m0 >= last {
            return GridPoint {
                m0: last,
                m1: last,
                w: 0.0,
            };
        }
        GridPoint {
            m0,
            m1: m0 + 1,
            w: u - m0 as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_map_to_the_frames_around_them() {
        let grid = Grid {
            frames_per_sample: 0.01,
            count: 4,
        };
        // Centres at 50, 150, 250, 350.
        assert_eq!(
            grid.locate(0.0),
            GridPoint {
                m0: 0,
                m1: 0,
                w: 0.0
            }
        );
        let mid = grid.locate(175.0);
        assert_eq!((mid.m0, mid.m1), (1, 2));
        assert!((mid.w - 0.25).abs() < 1e-12);
        assert_eq!(grid.locate(400.0).m0, 3);
        assert_eq!(grid.locate(400.0).m1, 3);
        let single = Grid {
            frames_per_sample: 0.01,
            count: 1,
        };
        assert_eq!(single.locate(1e6).m1, 0);
    }
}
