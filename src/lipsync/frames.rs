//! What the lip-sync reads of the analysis frames, and a compact store of it for long files.
//!
//! The lip-sync reads the predictor coefficients (features and spectra), the RMS and voicing
//! error (level and features), the hop each frame owns (segment and animation timing) and the
//! values the Fig. 5 script prints (time, gain, error, voicing). [`FrameView`] is that reading;
//! it is implemented by a slice of [`Frame`]s and by [`FrameTable`], which keeps the same values
//! a column each (≈ 150 bytes a frame at order 12, against a [`Frame`]'s 128 bytes plus its
//! coefficient and reflection blocks) and can let go of the coefficients once the frames are
//! classified.

use super::envelope::{EnvelopeConfig, EnvelopeExtractor};
use crate::analysis::{Frame, FrameGrid};

/// Read access to a sequence of analysis frames, by index.
pub trait FrameView {
    /// Number of frames.
    fn len(&self) -> usize;
    /// True when there are no frames.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Predictor coefficients a_1..a_P of frame `t`.
    fn coefficients(&self, t: usize) -> &[f64];
    /// Centre time of frame `t`, seconds.
    fn time_s(&self, t: usize) -> f64;
    /// First sample of the hop frame `t` owns (analysis rate).
    fn start_sample(&self, t: usize) -> usize;
    /// One past the last sample of the hop frame `t` owns.
    fn end_sample(&self, t: usize) -> usize;
    /// LPC gain of frame `t`.
    fn gain(&self, t: usize) -> f64;
    /// Normalised prediction error of frame `t`.
    fn error(&self, t: usize) -> f64;
    /// Voicing error 1 − ρ of frame `t`.
    fn voicing_error(&self, t: usize) -> f64;
    /// Window-weighted RMS of frame `t`.
    fn rms(&self, t: usize) -> f64;
    /// Voicing decision of frame `t`.
    fn voiced(&self, t: usize) -> bool;
    /// F0 of frame `t` in Hz when voiced.
    fn f0_hz(&self, t: usize) -> Option<f64>;
    /// The log mel envelope of frame `t` when the store keeps it instead of computing it from
    /// the coefficients ([`super::envelope::EnvelopeExtractor::mel_f32`]).
    fn mel_bands(&self, t: usize) -> Option<&[f32]> {
        let _ = t;
        None
    }
    /// A promise that the coefficients of frames before `t` will not be read again: a store
    /// may free them (a [`FrameTable`] does, a block at a time; a slice keeps them).
    fn release_coefficients_before(&mut self, t: usize) {
        let _ = t;
    }
}

/// A borrowed view reads through; it frees nothing.
impl<T: FrameView + ?Sized> FrameView for &T {
    fn len(&self) -> usize {
        (**self).len()
    }
    fn coefficients(&self, t: usize) -> &[f64] {
        (**self).coefficients(t)
    }
    fn time_s(&self, t: usize) -> f64 {
        (**self).time_s(t)
    }
    fn start_sample(&self, t: usize) -> usize {
        (**self).start_sample(t)
    }
    fn end_sample(&self, t: usize) -> usize {
        (**self).end_sample(t)
    }
    fn gain(&self, t: usize) -> f64 {
        (**self).gain(t)
    }
    fn error(&self, t: usize) -> f64 {
        (**self).error(t)
    }
    fn voicing_error(&self, t: usize) -> f64 {
        (**self).voicing_error(t)
    }
    fn rms(&self, t: usize) -> f64 {
        (**self).rms(t)
    }
    fn voiced(&self, t: usize) -> bool {
        (**self).voiced(t)
    }
    fn f0_hz(&self, t: usize) -> Option<f64> {
        (**self).f0_hz(t)
    }
    fn mel_bands(&self, t: usize) -> Option<&[f32]> {
        (**self).mel_bands(t)
    }
}

impl FrameView for [Frame] {
    fn len(&self) -> usize {
        <[Frame]>::len(self)
    }
    fn coefficients(&self, t: usize) -> &[f64] {
        &self[t].coefficients
    }
    fn time_s(&self, t: usize) -> f64 {
        self[t].time_s
    }
    fn start_sample(&self, t: usize) -> usize {
        self[t].start_sample
    }
    fn end_sample(&self, t: usize) -> usize {
        self[t].end_sample
    }
    fn gain(&self, t: usize) -> f64 {
        self[t].gain
    }
    fn error(&self, t: usize) -> f64 {
        self[t].error
    }
    fn voicing_error(&self, t: usize) -> f64 {
        self[t].voicing_error
    }
    fn rms(&self, t: usize) -> f64 {
        self[t].rms
    }
    fn voiced(&self, t: usize) -> bool {
        self[t].voiced
    }
    fn f0_hz(&self, t: usize) -> Option<f64> {
        self[t].f0_hz
    }
}

/// Bytes of coefficients per block of a [`FrameTable`], the unit in which they are freed
/// (large enough that an allocator maps each block on its own and unmaps it when freed).
/// (Unit tests use blocks of 48 frames at order 12, a multiple of their 16-frame feature
/// chunks, so a short file spans several and a chunk's margin reaches back into the block
/// before.)
pub const COEFFICIENT_BLOCK_BYTES: usize = if cfg!(test) { 48 * 96 } else { 2 << 20 };

/// The log mel envelopes a [`FrameTable`] keeps for the network instead of the coefficients.
#[derive(Debug)]
struct MelStore {
    extractor: EnvelopeExtractor,
    bands: usize,
    /// Frames per block.
    block_frames: usize,
    /// Blocks of `block_frames` frames' bands; freed blocks are empty.
    blocks: Vec<Vec<f32>>,
    scratch: Vec<f32>,
}

/// The lip-sync's columns of a file's analysis frames (see the module docs).
#[derive(Debug, Default)]
pub struct FrameTable {
    order: usize,
    /// Frames per block of coefficients.
    block_frames: usize,
    /// Whether the coefficients are kept (not when only the network reads the frames).
    keep_coefficients: bool,
    /// Blocks of `block_frames` frames' coefficients; freed blocks are empty.
    coefficients: Vec<Vec<f64>>,
    /// The log mel envelopes, for the network.
    mel: Option<MelStore>,
    /// Blocks before this one are freed.
    released_blocks: usize,
    /// The frames' grid when their timing follows it (`with_grid`): then the three timing
    /// columns stay empty and are computed as the analysis computes them.
    grid: Option<GridTiming>,
    time_s: Vec<f64>,
    start_sample: Vec<usize>,
    end_sample: Vec<usize>,
    gain: Vec<f64>,
    error: Vec<f64>,
    voicing_error: Vec<f64>,
    rms: Vec<f64>,
    voiced: Vec<bool>,
    /// F0 in Hz, NaN when the frame has none.
    f0_hz: Vec<f64>,
}

/// The timing of a table's frames on an analysis grid: frame n's centre is
/// [`FrameGrid::centre`]`(n)`, its hop starts at [`FrameGrid::hop_start`]`(n)` and ends where
/// the next begins, the last one at the signal's end.
#[derive(Clone, Copy, Debug)]
struct GridTiming {
    grid: FrameGrid,
    sample_rate_hz: f64,
    /// The last frame's end sample.
    last_end: usize,
}

impl GridTiming {
    fn time_s(&self, t: usize) -> f64 {
        // As the analysis makes it (`Analyzer::lpc_frame_reusing`): centre / rate.
        self.grid.centre(t) / self.sample_rate_hz
    }
    fn end_sample(&self, t: usize, frames: usize) -> usize {
        if t + 1 == frames {
            self.last_end
        } else {
            self.grid.hop_start(t + 1)
        }
    }
}

impl FrameTable {
    /// A table that computes its frames' timing from the analysis `grid` at `sample_rate_hz`
    /// instead of storing it (24 bytes a frame). A frame whose timing is not the grid's turns
    /// the table back to storing it.
    pub fn with_grid(mut self, grid: FrameGrid, sample_rate_hz: u32) -> Self {
        if self.gain.is_empty() {
            self.grid = Some(GridTiming {
                grid,
                sample_rate_hz: f64::from(sample_rate_hz),
                last_end: 0,
            });
            self.time_s = Vec::new();
            self.start_sample = Vec::new();
            self.end_sample = Vec::new();
        }
        self
    }

    /// Pushes a frame's timing: checked against the grid's, or stored.
    fn push_timing(&mut self, frame: &Frame) {
        let n = self.gain.len();
        if let Some(g) = &mut self.grid {
            let follows = frame.time_s.to_bits() == g.time_s(n).to_bits()
                && frame.start_sample == g.grid.hop_start(n)
                && (n == 0 || g.last_end == frame.start_sample)
                && frame.end_sample <= g.grid.hop_start(n + 1);
            if follows {
                g.last_end = frame.end_sample;
                return;
            }
            // Not the grid's: store every frame's timing from here on.
            let g = self.grid.take().expect("checked above");
            self.time_s = (0..n).map(|t| g.time_s(t)).collect();
            self.start_sample = (0..n).map(|t| g.grid.hop_start(t)).collect();
            self.end_sample = (0..n).map(|t| g.end_sample(t, n)).collect();
        }
        self.time_s.push(frame.time_s);
        self.start_sample.push(frame.start_sample);
        self.end_sample.push(frame.end_sample);
    }

    /// An empty table for frames of LPC order `order`, with room for `frames` frames.
    pub fn with_capacity(order: usize, frames: usize) -> Self {
        let block_frames = (COEFFICIENT_BLOCK_BYTES / (8 * order.max(1))).max(1);
        FrameTable {
            order,
            block_frames,
            keep_coefficients: true,
            coefficients: Vec::with_capacity(frames.div_ceil(block_frames)),
            mel: None,
            released_blocks: 0,
            grid: None,
            time_s: Vec::with_capacity(frames),
            start_sample: Vec::with_capacity(frames),
            end_sample: Vec::with_capacity(frames),
            gain: Vec::with_capacity(frames),
            error: Vec::with_capacity(frames),
            voicing_error: Vec::with_capacity(frames),
            rms: Vec::with_capacity(frames),
            voiced: Vec::with_capacity(frames),
            f0_hz: Vec::with_capacity(frames),
        }
    }

    /// A table for the network classifier: it keeps each frame's log mel envelope
    /// (`envelope`'s bands, computed as the frame arrives, 4 bytes a band) instead of its
    /// coefficients, so [`FrameView::coefficients`] panics.
    pub fn for_network(
        order: usize,
        frames: usize,
        envelope: &EnvelopeConfig,
        sample_rate_hz: u32,
    ) -> Self {
        let mut table = FrameTable::with_capacity(order, frames);
        table.keep_coefficients = false;
        let bands = envelope.mel_bands;
        table.mel = Some(MelStore {
            extractor: EnvelopeExtractor::new(envelope, sample_rate_hz),
            bands,
            block_frames: (COEFFICIENT_BLOCK_BYTES / (4 * bands.max(1))).max(1),
            blocks: Vec::new(),
            scratch: vec![0.0; bands],
        });
        table
    }

    /// The table of `frames` (all of one order, as an analysis makes them).
    #[cfg(test)]
    pub fn from_frames(frames: &[Frame]) -> Self {
        let order = frames.first().map_or(0, |f| f.coefficients.len());
        let mut table = FrameTable::with_capacity(order, frames.len());
        for f in frames {
            table.push(f);
        }
        table
    }

    /// Appends a frame. Its coefficients must number the table's order.
    pub fn push(&mut self, frame: &Frame) {
        assert_eq!(
            frame.coefficients.len(),
            self.order,
            "an analysis makes frames of one order"
        );
        if self.keep_coefficients {
            push_blocked(
                &mut self.coefficients,
                self.block_frames * self.order,
                &frame.coefficients,
            );
        }
        if let Some(mel) = &mut self.mel {
            mel.extractor.mel_f32(&frame.coefficients, &mut mel.scratch);
            push_blocked(&mut mel.blocks, mel.block_frames * mel.bands, &mel.scratch);
        }
        self.push_timing(frame);
        self.gain.push(frame.gain);
        self.error.push(frame.error);
        self.voicing_error.push(frame.voicing_error);
        self.rms.push(frame.rms);
        self.voiced.push(frame.voiced);
        self.f0_hz.push(frame.f0_hz.unwrap_or(f64::NAN));
    }

    /// Sets every frame's voicing and F0 from a one-pass analysis's decisions
    /// ([`crate::analysis::DeferredDecisions::f0_hz`], one per frame, in order): `voiced` is
    /// `f0_hz.is_some()`, as the analysis sets it.
    pub fn set_f0(&mut self, f0_hz: &[Option<f64>]) {
        assert_eq!(f0_hz.len(), self.f0_hz.len(), "one decision per frame");
        for ((v, f), d) in self.voiced.iter_mut().zip(&mut self.f0_hz).zip(f0_hz) {
            *v = d.is_some();
            *f = d.unwrap_or(f64::NAN);
        }
    }

    /// Frees all the coefficients and envelopes (the largest columns);
    /// [`FrameView::coefficients`] and [`FrameView::mel_bands`] panic after.
    pub fn release_coefficients(&mut self) {
        self.coefficients = Vec::new();
        if let Some(mel) = &mut self.mel {
            mel.blocks = Vec::new();
        }
    }
}

/// Appends `values` to the last block when it has room for them (blocks hold `block_values`),
/// else to a new block.
fn push_blocked<T: Copy>(blocks: &mut Vec<Vec<T>>, block_values: usize, values: &[T]) {
    match blocks.last_mut() {
        Some(block) if block.len() < block_values => block.extend_from_slice(values),
        _ => {
            let mut block = Vec::with_capacity(block_values);
            block.extend_from_slice(values);
            blocks.push(block);
        }
    }
}

/// Empties the blocks wholly before frame `t` (blocks of `block_frames` frames), from
/// `*released` on.
fn release_blocks<T>(blocks: &mut [Vec<T>], block_frames: usize, released: &mut usize, t: usize) {
    let whole = (t / block_frames).min(blocks.len());
    for block in &mut blocks[(*released).min(whole)..whole] {
        *block = Vec::new();
    }
    *released = (*released).max(whole);
}

impl FrameView for FrameTable {
    fn len(&self) -> usize {
        self.gain.len()
    }
    fn coefficients(&self, t: usize) -> &[f64] {
        let (block, i) = (t / self.block_frames, t % self.block_frames);
        &self.coefficients[block][i * self.order..(i + 1) * self.order]
    }
    fn time_s(&self, t: usize) -> f64 {
        match &self.grid {
            Some(g) if t < self.gain.len() => g.time_s(t),
            _ => self.time_s[t],
        }
    }
    fn start_sample(&self, t: usize) -> usize {
        match &self.grid {
            Some(g) if t < self.gain.len() => g.grid.hop_start(t),
            _ => self.start_sample[t],
        }
    }
    fn end_sample(&self, t: usize) -> usize {
        match &self.grid {
            Some(g) if t < self.gain.len() => g.end_sample(t, self.gain.len()),
            _ => self.end_sample[t],
        }
    }
    fn gain(&self, t: usize) -> f64 {
        self.gain[t]
    }
    fn error(&self, t: usize) -> f64 {
        self.error[t]
    }
    fn voicing_error(&self, t: usize) -> f64 {
        self.voicing_error[t]
    }
    fn rms(&self, t: usize) -> f64 {
        self.rms[t]
    }
    fn voiced(&self, t: usize) -> bool {
        self.voiced[t]
    }
    fn f0_hz(&self, t: usize) -> Option<f64> {
        Some(self.f0_hz[t]).filter(|f| !f.is_nan())
    }
    fn mel_bands(&self, t: usize) -> Option<&[f32]> {
        let mel = self.mel.as_ref()?;
        let (block, i) = (t / mel.block_frames, t % mel.block_frames);
        Some(&mel.blocks[block][i * mel.bands..(i + 1) * mel.bands])
    }
    fn release_coefficients_before(&mut self, t: usize) {
        let mut released = self.released_blocks;
        release_blocks(&mut self.coefficients, self.block_frames, &mut released, t);
        if let Some(mel) = &mut self.mel {
            // The same frame boundary in the envelope's blocks.
            let mut done = 0;
            release_blocks(&mut mel.blocks, mel.block_frames, &mut done, t);
        }
        self.released_blocks = released;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table on the analysis grid gives back the timing of a real analysis's frames without
    /// storing it, and one frame off the grid turns it back to storing (same values either way).
    #[test]
    fn grid_timing_is_the_analysis_timing() {
        use crate::analysis::{AnalysisConfig, Analyzer};
        for (config, samples) in [
            (AnalysisConfig::for_rate(16_000), 16_123usize),
            (AnalysisConfig::default(), 7_001),
            (
                AnalysisConfig {
                    frame_rate_hz: 47.0,
                    ..AnalysisConfig::default()
                },
                5_555,
            ),
        ] {
            let x: Vec<f64> = (0..samples)
                .map(|i| ((i * 7919) % 200) as f64 / 400.0 - 0.25)
                .collect();
            let frames = Analyzer::new(config).unwrap().analyze(&x).frames;
            let grid = FrameGrid::new(&config);
            let mut table =
                FrameTable::with_capacity(config.order, 0).with_grid(grid, config.sample_rate_hz);
            for f in &frames {
                table.push(f);
            }
            assert!(
                table.grid.is_some() && table.time_s.is_empty(),
                "the timing was stored"
            );
            assert_eq!(table.len(), frames.len());
            for (t, f) in frames.iter().enumerate() {
                assert_eq!(table.time_s(t).to_bits(), f.time_s.to_bits(), "frame {t}");
                assert_eq!(table.start_sample(t), f.start_sample, "frame {t}");
                assert_eq!(table.end_sample(t), f.end_sample, "frame {t}");
            }
            // A frame off the grid: the table stores every frame's timing from then on.
            let mut off = frames.clone();
            off[3].time_s += 1e-3;
            let mut table =
                FrameTable::with_capacity(config.order, 0).with_grid(grid, config.sample_rate_hz);
            for f in &off {
                table.push(f);
            }
            assert!(table.grid.is_none());
            for (t, f) in off.iter().enumerate() {
                assert_eq!(table.time_s(t).to_bits(), f.time_s.to_bits(), "frame {t}");
                assert_eq!(table.start_sample(t), f.start_sample, "frame {t}");
                assert_eq!(table.end_sample(t), f.end_sample, "frame {t}");
            }
        }
    }

    #[test]
    fn the_table_reads_back_every_column_of_the_frames() {
        let frames: Vec<Frame> = (0..5)
            .map(|n| Frame {
                time_s: n as f64 * 0.01 + 0.005,
                start_sample: n * 80,
                end_sample: n * 80 + 80,
                gain: 0.1 * n as f64,
                error: 0.2 + 0.01 * n as f64,
                voicing_error: 0.5 - 0.01 * n as f64,
                rms: 0.3 * n as f64,
                voiced: n % 2 == 0,
                f0_hz: (n % 2 == 0).then_some(100.0 + n as f64),
                reflection: vec![0.1; 3],
                coefficients: vec![n as f64, -(n as f64), 0.5 * n as f64],
            })
            .collect();
        let table = FrameTable::from_frames(&frames);
        let view: &[Frame] = &frames;
        assert_eq!(FrameView::len(&table), 5);
        for t in 0..5 {
            assert_eq!(table.coefficients(t), view.coefficients(t));
            assert_eq!(table.time_s(t), view.time_s(t));
            assert_eq!(table.start_sample(t), view.start_sample(t));
            assert_eq!(table.end_sample(t), view.end_sample(t));
            assert_eq!(table.gain(t), view.gain(t));
            assert_eq!(table.error(t), view.error(t));
            assert_eq!(table.voicing_error(t), view.voicing_error(t));
            assert_eq!(table.rms(t), view.rms(t));
            assert_eq!(table.voiced(t), view.voiced(t));
            assert_eq!(table.f0_hz(t), view.f0_hz(t));
        }
    }

    #[test]
    fn releasing_frees_whole_blocks_before_the_frame_and_keeps_the_rest() {
        let block = COEFFICIENT_BLOCK_BYTES / 16;
        let n = 2 * block + 10;
        let mut table = FrameTable::with_capacity(2, n);
        for t in 0..n {
            table.push(&Frame {
                time_s: t as f64,
                start_sample: t,
                end_sample: t + 1,
                gain: 1.0,
                error: 0.5,
                voicing_error: 0.5,
                rms: 1.0,
                voiced: false,
                f0_hz: None,
                reflection: Vec::new(),
                coefficients: vec![t as f64, 1.0],
            });
        }
        assert_eq!(table.coefficients.len(), 3);
        // A frame inside the second block: only the first block can go.
        table.release_coefficients_before(block + 5);
        assert!(table.coefficients[0].is_empty());
        assert_eq!(table.coefficients[1].len(), 2 * block);
        let t = block;
        assert_eq!(table.coefficients(t), [t as f64, 1.0]);
        assert_eq!(table.coefficients(n - 1), [(n - 1) as f64, 1.0]);
        // Releasing less than before frees nothing more and breaks nothing.
        table.release_coefficients_before(3);
        assert_eq!(table.coefficients(t + 1), [(t + 1) as f64, 1.0]);
        table.release_coefficients_before(n);
        assert!(table.coefficients[1].is_empty());
        assert_eq!(table.coefficients(n - 1), [(n - 1) as f64, 1.0]);
        assert_eq!(table.time_s(0), 0.0, "the other columns stay");
    }
}
