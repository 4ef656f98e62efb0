//! The frame grid: where every analysis frame sits, and where a position falls between frames.
//!
//! Frame n owns the hop [round(n·hop), round((n+1)·hop)) and is centred at c_n = (n + ½)·hop; a
//! signal of `len` samples has ⌈len / hop⌉ frames, and frame n's window starts at
//! round(c_n − window/2). Per-frame parameters live at the centres: a position p (samples)
//! lies between frames m and m + 1 with weight w = p / hop − ½ − m, and before the first centre
//! or after the last the end frame is held. The analysis, its two streaming passes and the
//! synthesizer all read frame timing from here.

use super::AnalysisConfig;

/// The frame grid of an analysis configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameGrid {
    hop_samples: f64,
    /// 1 / hop: a multiply per lookup instead of a divide.
    frames_per_sample: f64,
    window_samples: usize,
}

/// Where a position falls on the frame grid: between frames `m0` and `m1` with weight `w` of
/// `m1` (every per-sample parameter is interpolated linearly with it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPoint {
    /// The frame before (or at) the position.
    pub m0: usize,
    /// The frame after it (equal to `m0` at the ends).
    pub m1: usize,
    /// Interpolation weight of `m1`, in [0, 1].
    pub w: f64,
}

impl GridPoint {
    /// At frame `m` exactly.
    pub const fn at(m: usize) -> Self {
        GridPoint {
            m0: m,
            m1: m,
            w: 0.0,
        }
    }
}

impl FrameGrid {
    /// The grid of `config`'s frames.
    pub fn new(config: &AnalysisConfig) -> Self {
        let hop_samples = config.hop_samples();
        FrameGrid {
            hop_samples,
            frames_per_sample: 1.0 / hop_samples,
            window_samples: config.window_samples(),
        }
    }

    /// The hop between frame centres, in (fractional) samples.
    pub fn hop_samples(&self) -> f64 {
        self.hop_samples
    }

    /// The analysis window's length in samples.
    pub fn window_samples(&self) -> usize {
        self.window_samples
    }

    /// Centre of frame `n`, in (fractional) samples.
    pub fn centre(&self, n: usize) -> f64 {
        (n as f64 + 0.5) * self.hop_samples
    }

    /// First sample of the hop frame `n` owns (one past the last of frame n − 1's).
    pub fn hop_start(&self, n: usize) -> usize {
        (n as f64 * self.hop_samples).round() as usize
    }

    /// First sample of frame `n`'s window (negative for the first frames).
    pub fn window_start(&self, n: usize) -> isize {
        self.window_start_at(self.centre(n))
    }

    /// First sample of the window of a frame centred at `centre`.
    pub(crate) fn window_start_at(&self, centre: f64) -> isize {
        (centre - self.window_samples as f64 / 2.0).round() as isize
    }

    /// The number of frames of a signal `len` samples long.
    pub fn count(&self, len: usize) -> usize {
        (len as f64 / self.hop_samples).ceil() as usize
    }

    /// Samples that must have arrived before frame `n` (not the last ones) can be analysed: its
    /// window and its hop.
    pub(crate) fn needs(&self, n: usize) -> usize {
        let window_end = self.window_start(n) + self.window_samples as isize;
        (window_end.max(0) as usize).max(self.hop_start(n + 1))
    }

    /// The first sample frame `n`'s window (with the pre-emphasis's one before it) or its inverse
    /// filter of order `order` reads.
    pub(crate) fn first_read(&self, n: usize, order: usize) -> usize {
        let window = (self.window_start(n) - 1).max(0) as usize;
        window.min(self.hop_start(n).saturating_sub(order + 1))
    }

    /// The frames around position `pos` (samples) among `count` frames, and the weight of the
    /// later one.
    #[inline]
    pub fn locate(&self, pos: f64, count: usize) -> GridPoint {
        if count < 2 {
            return GridPoint::at(0);
        }
        let u = pos * self.frames_per_sample - 0.5;
        // `u > 0` here, so truncation is the floor (and avoids a libm call).
        if u <= 0.0 || u.is_nan() {
            return GridPoint::at(0);
        }
        let last = count - 1;
        let m0 = u as usize;
        if m0 >= last {
            return GridPoint::at(last);
        }
        GridPoint {
            m0,
            m1: m0 + 1,
            w: u - m0 as f64,
        }
    }

    /// [`locate`](Self::locate) while frames are still arriving: where `pos` falls once the
    /// frames below `known` are known, or `None` if it needs a later one (more may follow, so
    /// the end frame cannot be held yet).
    #[inline]
    pub(crate) fn locate_known(&self, pos: f64, known: usize) -> Option<GridPoint> {
        let u = pos * self.frames_per_sample - 0.5;
        if u <= 0.0 || u.is_nan() {
            return (known >= 1).then_some(GridPoint::at(0));
        }
        let m0 = u as usize;
        (m0 + 1 < known).then(|| GridPoint {
            m0,
            m1: m0 + 1,
            w: u - m0 as f64,
        })
    }

    /// The frame whose centre is nearest below position `pos` (0 before the first centre),
    /// without an upper bound: the first frame a position may still read.
    #[inline]
    pub(crate) fn frame_before(&self, pos: f64) -> usize {
        (pos * self.frames_per_sample - 0.5).max(0.0) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(hop: f64, window_ms: f64) -> FrameGrid {
        FrameGrid::new(&AnalysisConfig {
            sample_rate_hz: 16_000,
            frame_rate_hz: 16_000.0 / hop,
            window_ms: Some(window_ms),
            order: 16,
            ..AnalysisConfig::default()
        })
    }

    #[test]
    fn frames_own_hops_and_centre_their_windows() {
        let g = grid(160.0 / 3.0, 5.0); // a hop of 53.33 samples, a window of 80
        assert_eq!(g.window_samples(), 80);
        assert_eq!(
            (g.hop_start(0), g.hop_start(1), g.hop_start(3)),
            (0, 53, 160)
        );
        assert!((g.centre(2) - 133.333_333).abs() < 1e-5);
        assert_eq!(g.window_start(0), -13);
        assert_eq!(g.window_start(2), 93);
        assert_eq!(g.count(160), 3);
        assert_eq!(g.count(161), 4);
        assert_eq!(g.count(0), 0);
        // Frame 2 needs its window's end (173) and its hop's (160).
        assert_eq!(g.needs(2), 173);
        assert_eq!(g.first_read(2, 0), 92);
        assert_eq!(g.first_read(2, 16), 90);
    }

    #[test]
    fn positions_map_to_the_frames_around_them() {
        let g = grid(100.0, 10.0); // centres at 50, 150, 250, 350
        assert_eq!(g.locate(0.0, 4), GridPoint::at(0));
        let mid = g.locate(175.0, 4);
        assert_eq!((mid.m0, mid.m1), (1, 2));
        assert!((mid.w - 0.25).abs() < 1e-12);
        assert_eq!(g.locate(400.0, 4), GridPoint::at(3));
        assert_eq!(g.locate(1e6, 1), GridPoint::at(0));
        assert_eq!(g.locate(f64::NAN, 4), GridPoint::at(0));
        // While frames arrive, a position is located once the frame after it is known.
        assert_eq!(g.locate_known(175.0, 2), None);
        assert_eq!(g.locate_known(175.0, 3), Some(mid));
        assert_eq!(g.locate_known(10.0, 0), None);
        assert_eq!(g.locate_known(10.0, 1), Some(GridPoint::at(0)));
        assert_eq!((g.frame_before(10.0), g.frame_before(175.0)), (0, 1));
        // Once known, located as the whole grid locates it.
        for pos in [0.0, 49.0, 51.0, 149.9, 250.0, 300.5] {
            assert_eq!(g.locate_known(pos, 4), Some(g.locate(pos, 4)), "{pos}");
        }
    }
}
