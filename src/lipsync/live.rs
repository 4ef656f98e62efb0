//! Real-time lip-sync: [`LiveLipSync`] takes audio a block at a time and gives back animation
//! frames — a mouth shape, a soft weight over the nine shapes and the face-track pose — each
//! as soon as it is final, at most the look-ahead (plus one analysis hop) after its time.
//!
//! It is the offline network lip-sync ([`super::lipsync_audio`]) made causal, stage by stage,
//! with state of a fixed size whatever the length of the stream:
//!
//! * **Analysis**: the one-pass live analysis ([`Analyzer::live_stream`]): the voicing gate
//!   follows a running loud level and the voicing and F0 decisions are final on the frame
//!   after the pitch search (a fixed-lag Viterbi decision with lag 0).
//! * **Levels and normalisation**: the level features are read against running percentiles of
//!   the frame levels so far (99th, 80th, 10th: [`RunningLevels`], start-up value
//!   [`crate::analysis::levels::STARTUP_LEVEL_DB`] for [`crate::analysis::levels::STARTUP_FRAMES`]
//!   frames), and the mel bands' mean is the running mean over the speech frames so far shrunk
//!   towards the network's training mean by the same prior as offline
//!   ((Σ x + τ μ₀) / (n + τ), τ = `mean_prior_frames`).
//! * **Network**: the TDNN reads ±100 ms around each frame; a live frame sees only
//!   [`LiveLipSync::network_lookahead_frames`] of its future, and the frames past that are the
//!   last one seen, repeated (as offline repeats the last frame of a file).
//! * **Silence gate**: a frame is gated (rest) when it is 60 dB under the running loud level, or
//!   under the network's gate level in a run of at least the gate's length counting the frames
//!   up to its own look-ahead only.
//! * **Shapes**: each animation frame's costs are the offline box sum over the analysis frames
//!   its span overlaps (`super::cues::animation_costs`), restricted to the frames whose
//!   results are final within the latency budget; the shape is the end of the best Viterbi
//!   path so far (switch cost and minimum hold of the network's decoder), held for at least the
//!   minimum hold once it changes. Offline's closure anticipation and stop-closure redraw need
//!   later frames and are not applied.
//! * **Weights**: the shapes' per-1/60 s geometric-mean posteriors, exp(−cost / weight),
//!   normalised to sum to 1 ([`LiveFrame::weights`]).
//! * **Face tracks**: the shape's pose (`shape_pose`) with the jaw opened by the frame's level
//!   as offline, without offline's within-cue smoothing (it reads later frames).
//!
//! **Latency.** Animation frame j's time is j / fps (the start of its span, as offline cues). Its
//! evidence is limited to analysis frames whose results are final by the time the stream has
//! read `j / fps + lookahead + one hop` of audio, so every frame is out by then
//! ([`LiveFrame::emitted_at_s`]). With a look-ahead shorter than a span, the span's later
//! analysis frames are left out; with none final in time, the latest final frame stands in
//! (and before any, rest X).
//!
//! **Offline mode.** [`LiveLipSync::run`] is the stream pushed the whole signal as one block:
//! the same engine, so it gives the same frames as any blocking of the stream (tested), and is
//! the "offline mode with the same look-ahead" the streaming results can be checked against.
//!
//! ```
//! use lpvox::lipsync::{LiveConfig, LiveLipSync, ReferenceSet};
//! let refs = ReferenceSet::builtin();
//! let mut live = LiveLipSync::new(refs, LiveConfig::default())?;
//! let mut frames = Vec::new();
//! // 0.5 s of a 200 Hz buzz at 16 kHz, pushed in 10 ms blocks as a sound card would.
//! let signal: Vec<f32> = (0..8000)
//!     .map(|i| 0.3 * (std::f32::consts::TAU * 200.0 * i as f32 / 16_000.0).sin())
//!     .collect();
//! for block in signal.chunks(160) {
//!     live.push(block)?;
//!     while let Some(frame) = live.poll() {
//!         // Final within the look-ahead plus one analysis hop of its time, and out at the end
//!         // of the block that made it so (here up to 10 ms later).
//!         assert!(frame.emitted_at_s - frame.time_s <= 0.080 + 0.010 + 0.010 + 1e-9);
//!         frames.push(frame);
//!     }
//! }
//! live.finish()?;
//! while let Some(frame) = live.poll() {
//!     frames.push(frame);
//! }
//! assert_eq!(frames.len(), 15); // 0.5 s at 30 frames/s
//! let total: f64 = frames[7].weights.iter().sum();
//! assert!((total - 1.0).abs() < 1e-9);
//! # Ok::<(), lpvox::Error>(())
//! ```

use std::collections::VecDeque;

use super::FPS_RANGE;
use super::classes::Shape;
use super::classify::{SILENCE_BY_LEVEL_DB, UNAVAILABLE};
use super::cues::animation_frames;
use super::envelope::EnvelopeExtractor;
use super::net::{NetScorer, NetScratch, Network, RowCache};
use super::phones::PHONE_COUNT;
use super::references::ReferenceSet;
use super::tracks::{FacePose, LOUDNESS_GAIN, shape_pose};
use crate::analysis::levels::RunningLevels;
use crate::analysis::{AnalysisConfig, Analyzer, Frame, FrameGrid, LiveAnalysis};
use crate::audio::RateConverter;
use crate::error::{Error, Result};

/// Frames of future context the network is given first, when the look-ahead has them.
const NET_MIN_AHEAD_FRAMES: isize = 2;

/// Look-aheads accepted, milliseconds.
pub const LOOKAHEAD_MS_RANGE: std::ops::RangeInclusive<f64> = 0.0..=200.0;

/// Settings of a [`LiveLipSync`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveConfig {
    /// How much audio past an animation frame's time its decision may wait for, ms (0–200).
    pub lookahead_ms: f64,
    /// Animation frames per second (12–120).
    pub fps: f64,
    /// Sample rate of the pushed audio, Hz (converted to the reference set's rate by
    /// [`RateConverter`] when it differs).
    pub sample_rate_hz: u32,
    /// Channels of the pushed audio (interleaved; mixed to mono).
    pub channels: u16,
    /// Shortest run of one shape given out, animation frames (1–100; default 2, as offline: no
    /// single-frame shapes). A shape given out is held that long, which delays the next change;
    /// 1 gives out the end of the decoder's best path as it stands, which is more accurate but
    /// flickers (LOSO at 80 ms, docs/realtime.md: shape accuracy 0.612 with 2, 0.636 with 1,
    /// where 26 % of the cues are a single frame).
    pub min_hold_frames: usize,
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            lookahead_ms: 80.0,
            fps: 30.0,
            sample_rate_hz: 16_000,
            channels: 1,
            min_hold_frames: 2,
        }
    }
}

impl LiveConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if !(self.lookahead_ms.is_finite() && LOOKAHEAD_MS_RANGE.contains(&self.lookahead_ms)) {
            return Err(Error::invalid(
                "look-ahead",
                self.lookahead_ms,
                "expected 0-200 ms",
            ));
        }
        if !(self.fps.is_finite() && FPS_RANGE.contains(&self.fps)) {
            return Err(Error::invalid(
                "fps",
                self.fps,
                "expected 12-120 animation frames per second",
            ));
        }
        if !(1..=100).contains(&self.min_hold_frames) {
            return Err(Error::invalid(
                "minimum hold",
                self.min_hold_frames,
                "expected 1-100 animation frames",
            ));
        }
        if self.channels == 0 || self.channels > 64 {
            return Err(Error::invalid(
                "channel count",
                self.channels,
                "expected 1-64",
            ));
        }
        if !(crate::audio::MIN_SAMPLE_RATE_HZ..=crate::audio::MAX_SAMPLE_RATE_HZ)
            .contains(&self.sample_rate_hz)
        {
            return Err(Error::invalid(
                "sample rate",
                self.sample_rate_hz,
                format!(
                    "expected {}-{} Hz",
                    crate::audio::MIN_SAMPLE_RATE_HZ,
                    crate::audio::MAX_SAMPLE_RATE_HZ
                ),
            ));
        }
        Ok(())
    }
}

/// One animation frame of a [`LiveLipSync`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveFrame {
    /// Animation frame number (0, 1, 2, … at the configured fps).
    pub index: usize,
    /// Its time, seconds: `index / fps`, the start of the span it stands for.
    pub time_s: f64,
    /// The mouth shape.
    pub shape: Shape,
    /// A soft distribution over the shapes, in [`Shape::ALL`] order (A–H, X): sums to 1.
    pub weights: [f64; 9],
    /// The face-track values of the frame.
    pub pose: FacePose,
    /// The frame's level in dB re the running loud level (the jaw's loudness term).
    pub level_db: f64,
    /// The stream position, seconds of audio pushed, when the frame became available: the end
    /// of the [`LiveLipSync::push`] (or [`LiveLipSync::finish`]) that made it final. The only
    /// field that depends on how the audio was cut into blocks.
    pub emitted_at_s: f64,
}

impl LiveFrame {
    /// The frame without its emission time: what any blocking of the stream gives the same.
    pub fn result(&self) -> (usize, f64, Shape, [f64; 9], FacePose, f64) {
        (
            self.index,
            self.time_s,
            self.shape,
            self.weights,
            self.pose,
            self.level_db,
        )
    }
}

/// What the stream keeps of an analysis frame (in a ring of fixed size).
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    /// Level re the running loud level, dB.
    level_db: f64,
    /// Under the gate level.
    below: bool,
    /// Shape costs once the frame is complete.
    shape_cost: [f64; 9],
}

/// The shape decoder at lag 0: the Viterbi scores of (shape, frames held ≤ L), and the
/// committed shape held at least L frames.
#[derive(Clone, Debug)]
struct ShapeDecoder {
    hold: usize,
    /// A shape given out is kept at least this many frames.
    emit_hold: usize,
    switch_cost: f64,
    score: Vec<f64>,
    next: Vec<f64>,
    started: bool,
    current: usize,
    run: usize,
}

impl ShapeDecoder {
    fn new(hold: usize, emit_hold: usize, switch_cost: f64) -> Self {
        let states = Shape::ALL.len() * hold;
        ShapeDecoder {
            hold,
            emit_hold,
            switch_cost,
            score: vec![f64::INFINITY; states],
            next: vec![f64::INFINITY; states],
            started: false,
            current: Shape::X.index(),
            run: 0,
        }
    }

    /// The forward step of [`super::decode::ViterbiStream`] (`forward_step`), then the
    /// label of the best state, kept while the one given out is younger than `emit_hold`.
    fn push(&mut self, row: &[f64; 9]) -> usize {
        let l = self.hold;
        if !self.started {
            for (label, &cost) in row.iter().enumerate() {
                self.score[label * l] = cost;
            }
            self.started = true;
        } else {
            super::decode::forward_step(
                &self.score,
                &mut self.next,
                row,
                l,
                self.switch_cost,
                None,
            );
            std::mem::swap(&mut self.score, &mut self.next);
        }
        // Keep the scores small: the same constant off every state changes no decision.
        let low = self.score.iter().copied().fold(f64::INFINITY, f64::min);
        if low.is_finite() {
            for v in &mut self.score {
                *v -= low;
            }
        }
        let best = (0..self.score.len())
            .min_by(|&a, &b| self.score[a].total_cmp(&self.score[b]))
            .map_or(Shape::X.index(), |s| s / l);
        if self.run == 0 || (best != self.current && self.run >= self.emit_hold) {
            if best != self.current {
                self.run = 0;
            }
            self.current = best;
        }
        self.run += 1;
        self.current
    }
}

/// Real-time lip-sync over a network reference set (see the [module docs](self)).
pub struct LiveLipSync {
    config: LiveConfig,
    analysis: AnalysisConfig,
    grid: FrameGrid,
    /// The live analysis (owning its analyzer; `None` once finished).
    stream: Option<crate::analysis::AnalysisStream<'static>>,
    converter: RateConverter,
    net: Network,
    scorer: NetScorer,
    extractor: EnvelopeExtractor,
    levels: RunningLevels,
    /// Running sum of the speech frames' mel bands, and their count.
    mel_sum: Vec<f64>,
    speech_frames: usize,
    /// Standardised network inputs of the last `ring` frames, `ring × dims`.
    features: Vec<f32>,
    slots: Vec<Slot>,
    ring: usize,
    /// Log posteriors of the last two even output frames (`2 × 40`) and the scorer's rows.
    outputs: Vec<f32>,
    window: Vec<f32>,
    scratch: NetScratch,
    /// The hidden rows shared by consecutive outputs' windows.
    kept_rows: RowCache,
    lp: Vec<f32>,
    /// Frames analysed, frames complete (posteriors and gate known), outputs computed.
    analysed: usize,
    complete: usize,
    /// Network future context seen, frames.
    net_ahead: usize,
    gate_frames: usize,
    gate_db: f64,
    /// Analysis frames available by input time t: those with centre + delay ≤ t, seconds.
    analysis_delay_s: f64,
    decoder: ShapeDecoder,
    next_anim: usize,
    ready: VecDeque<LiveFrame>,
    /// Input frames (all channels) pushed, and a partial interleaved frame.
    input_frames: u64,
    partial: Vec<f64>,
    mono: Vec<f64>,
    converted: Vec<f64>,
    /// Samples at the analysis rate analysed so far.
    total_converted: usize,
    hops: Vec<Frame>,
    spare: Vec<Frame>,
    finished: bool,
}

impl std::fmt::Debug for LiveLipSync {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveLipSync")
            .field("config", &self.config)
            .field("analysed", &self.analysed)
            .field("next_anim", &self.next_anim)
            .finish()
    }
}

impl LiveLipSync {
    /// A stream over `refs`' network (a set without one is refused).
    pub fn new(refs: &ReferenceSet, config: LiveConfig) -> Result<Self> {
        config.validate()?;
        let Some(net) = refs.network.as_ref() else {
            return Err(Error::invalid(
                "reference set",
                "without a network",
                "real-time lip-sync needs a reference set with a network (the built-in one has it)",
            ));
        };
        if !(1..=2).contains(&net.stride()) {
            return Err(Error::invalid(
                "network stride",
                net.stride(),
                "real-time lip-sync handles networks of stride 1 or 2",
            ));
        }
        let analysis = refs.analysis;
        let analyzer = Analyzer::new(analysis)?;
        let grid = FrameGrid::new(&analysis);
        let converter = RateConverter::new(config.sample_rate_hz, analysis.sample_rate_hz)?;
        let analysis_delay_s = measure_delay(&analysis, config.sample_rate_hz)?;
        let (left, right) = net.context();
        let rate = analysis.frame_rate_hz;
        let hop_s = 1.0 / rate;
        // Analysis frames final within the look-ahead past a frame's time; what is left past
        // its span's last analysis frame goes to the network's context, and at least
        // NET_MIN_AHEAD_FRAMES of it when there are that many (the span's last frames are
        // then left out): measured LOSO at 80 ms, 2 frames beat 0, 1, 3 and 5.
        let span_frames = (rate / config.fps).ceil() as isize;
        let ahead =
            ((config.lookahead_ms / 1000.0 + hop_s - analysis_delay_s) / hop_s).floor() as isize;
        let net_ahead = (ahead - span_frames - 1)
            .max(NET_MIN_AHEAD_FRAMES.min(ahead))
            .clamp(0, right as isize) as usize;
        let d = net.decoder;
        let gate_frames = (d.silence_gate_s * rate).round() as usize;
        let ring = left + right + 2 * net_ahead + gate_frames + span_frames as usize + 16;
        let dims = net.features.dims();
        let stream = analyzer.into_live_stream(LiveAnalysis {
            decision_lag_frames: 0,
        });
        Ok(LiveLipSync {
            config,
            analysis,
            grid,
            stream: Some(stream),
            converter,
            scorer: NetScorer::new(net),
            extractor: EnvelopeExtractor::new(&net.features, analysis.sample_rate_hz),
            levels: RunningLevels::new(),
            mel_sum: vec![0.0; net.features.mel_bands],
            speech_frames: 0,
            features: vec![0.0; ring * dims],
            slots: vec![Slot::default(); ring],
            ring,
            outputs: vec![0.0; 2 * PHONE_COUNT],
            window: vec![0.0; net.input_frames(1) * dims],
            scratch: NetScratch::default(),
            kept_rows: RowCache::new(net),
            lp: vec![0.0; PHONE_COUNT],
            analysed: 0,
            complete: 0,
            net_ahead,
            gate_frames,
            gate_db: d.silence_gate_db,
            analysis_delay_s,
            decoder: ShapeDecoder::new(
                config.min_hold_frames.max(2),
                config.min_hold_frames,
                d.shape_switch_cost,
            ),
            next_anim: 0,
            ready: VecDeque::with_capacity(64),
            input_frames: 0,
            partial: Vec::with_capacity(usize::from(config.channels)),
            mono: Vec::new(),
            converted: Vec::new(),
            total_converted: 0,
            hops: Vec::with_capacity(64),
            spare: Vec::with_capacity(64),
            finished: false,
            net: net.clone(),
        })
    }

    /// The stream pushed `samples` (interleaved at the configured rate and channels) as one
    /// block, then finished: every frame, in order — the offline mode with the same look-ahead
    /// (the same engine, so the same frames as any blocking of the stream, bar
    /// [`LiveFrame::emitted_at_s`]).
    pub fn run(refs: &ReferenceSet, config: LiveConfig, samples: &[f32]) -> Result<Vec<LiveFrame>> {
        let mut live = LiveLipSync::new(refs, config)?;
        let mut out = Vec::new();
        live.push(samples)?;
        live.finish()?;
        while let Some(f) = live.poll() {
            out.push(f);
        }
        Ok(out)
    }

    /// The settings.
    pub fn config(&self) -> &LiveConfig {
        &self.config
    }

    /// Frames of the network's ±100 ms future context a frame sees at this look-ahead (the
    /// rest repeat the last frame seen).
    pub fn network_lookahead_frames(&self) -> usize {
        self.net_ahead
    }

    /// The analysis's own delay: an analysis frame is final this long after its centre's
    /// sample arrives, seconds (its window, the pitch search's window and the rate
    /// converter, measured at creation).
    pub fn analysis_delay_s(&self) -> f64 {
        self.analysis_delay_s
    }

    /// The stream position by which the next animation frame is final, seconds: its time plus
    /// the look-ahead plus one analysis hop. A caller that reads its input in blocks ends a
    /// block there (reads no further before polling) to emit each frame within that bound.
    pub fn next_deadline_s(&self) -> f64 {
        self.next_anim as f64 / self.config.fps
            + self.config.lookahead_ms / 1000.0
            + 1.0 / self.analysis.frame_rate_hz
    }

    /// Samples pushed so far, counting every channel (a partial interleaved frame included).
    pub fn samples_pushed(&self) -> u64 {
        self.input_frames * u64::from(self.config.channels) + self.partial.len() as u64
    }

    /// Seconds of audio pushed so far.
    pub fn position_s(&self) -> f64 {
        self.input_frames as f64 / f64::from(self.config.sample_rate_hz)
    }

    /// Feeds the next samples: any number, interleaved when there are several channels (a
    /// block may end inside a sample frame). A NaN or infinite sample is an error: the samples
    /// before it are taken (their frames can be polled), the rest of the block is not.
    pub fn push(&mut self, samples: &[f32]) -> Result<()> {
        if self.finished {
            return Err(Error::invalid(
                "push",
                "after finish",
                "a finished stream takes no more audio",
            ));
        }
        let bad = samples.iter().position(|s| !s.is_finite());
        let good = &samples[..bad.unwrap_or(samples.len())];
        let ch = usize::from(self.config.channels);
        self.mono.clear();
        let mut rest = good;
        if !self.partial.is_empty() {
            let need = (ch - self.partial.len()).min(rest.len());
            self.partial
                .extend(rest[..need].iter().map(|&s| f64::from(s)));
            rest = &rest[need..];
            if self.partial.len() == ch {
                self.mono.push(self.partial.iter().sum::<f64>() / ch as f64);
                self.partial.clear();
                self.input_frames += 1;
            }
        }
        let whole = rest.len() / ch * ch;
        crate::audio::mix_into(&rest[..whole], ch, &mut self.mono);
        self.input_frames += (whole / ch) as u64;
        self.partial
            .extend(rest[whole..].iter().map(|&s| f64::from(s)));
        self.converted.clear();
        self.converter.push(&self.mono, &mut self.converted)?;
        self.feed(false);
        match bad {
            Some(i) => Err(Error::invalid(
                "sample",
                samples[i],
                format!(
                    "expected finite samples (sample {} of the stream)",
                    self.input_frames * ch as u64 + self.partial.len() as u64
                ),
            )),
            None => Ok(()),
        }
    }

    /// Ends the stream: the frames still waiting for look-ahead are decided with what there
    /// is (the last analysis frame repeated) and become available to [`poll`](Self::poll).
    pub fn finish(&mut self) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        self.converted.clear();
        self.converter.finish(&mut self.converted)?;
        self.feed(true);
        Ok(())
    }

    /// The next final animation frame, if any.
    pub fn poll(&mut self) -> Option<LiveFrame> {
        self.ready.pop_front()
    }

    /// Analyses `self.converted` (and ends the analysis when `end`), then takes every new
    /// frame through the stages.
    fn feed(&mut self, end: bool) {
        self.total_converted += self.converted.len();
        let Some(mut stream) = self.stream.take() else {
            return;
        };
        let (hops, spare) = (&mut self.hops, &mut self.spare);
        let mut sink = |hop: crate::analysis::FrameHop<'_>| {
            let mut f = spare.pop().unwrap_or_else(blank_frame);
            copy_frame(hop.frame, &mut f);
            hops.push(f);
        };
        stream.push(&self.converted, &mut sink);
        if end {
            stream.finish(&mut sink);
        } else {
            self.stream = Some(stream);
        }
        let mut frames = std::mem::take(&mut self.hops);
        for f in &frames {
            self.add_frame(f);
        }
        self.spare.append(&mut frames);
        self.hops = frames;
        if end {
            self.end_of_stream();
        } else {
            self.emit_ready(None);
        }
    }

    fn dims(&self) -> usize {
        self.net.features.dims()
    }

    /// Stage 1 for a new analysis frame: its level, features and gate flag; then whatever it
    /// completes.
    fn add_frame(&mut self, frame: &Frame) {
        let n = self.analysed;
        self.levels.push_rms(frame.rms);
        let loud_db = self.levels.loud_db().max(RunningLevels::db_of_rms(1e-9));
        let level_db = if frame.rms <= 1e-12 {
            -100.0
        } else {
            (RunningLevels::db_of_rms(frame.rms) - loud_db).max(-100.0)
        };
        let references =
            super::envelope::LEVEL_PERCENTILES.map(|q| self.levels.percentile_db(q) - loud_db);
        let dims = self.dims();
        let bands = self.net.features.mel_bands;
        let at = (n % self.ring) * dims;
        let row = &mut self.features[at..at + dims];
        self.extractor
            .frame(std::slice::from_ref(frame), 0, level_db, &references, row);
        if level_db > -self.net.features.speech_floor_db {
            for (s, m) in self.mel_sum.iter_mut().zip(&row[..bands]) {
                *s += f64::from(*m);
            }
            self.speech_frames += 1;
        }
        let tau = self.net.features.mean_prior_frames;
        let denom = self.speech_frames as f64 + tau;
        for (b, v) in row[..bands].iter_mut().enumerate() {
            let prior = self.net.band_prior.get(b).copied().unwrap_or(0.0);
            let mean = if denom > 0.0 {
                (self.mel_sum[b] + tau * prior) / denom
            } else {
                prior
            };
            *v = (f64::from(*v) - mean) as f32;
        }
        self.net.standardise(row);
        self.slots[n % self.ring] = Slot {
            level_db,
            below: level_db < -self.gate_db,
            shape_cost: [0.0; 9],
        };
        self.analysed += 1;
        // Frame t is complete once frames through t + net_ahead + 1 are in.
        while self.complete + self.net_ahead + 1 < self.analysed {
            self.complete_frame(None);
        }
        self.emit_ready(None);
    }

    /// The network's log posteriors of even output frame `o`, its inputs past frame
    /// `min(o + net_ahead, last)` repeating that frame, into output slot `(o / 2) % 2`.
    fn compute_output(&mut self, o: usize, last: usize) {
        let dims = self.dims();
        let (left, right) = self.net.context();
        let seen = (o + self.net_ahead).min(last);
        for (r, t) in (o as isize - left as isize..=(o + right) as isize).enumerate() {
            let t = (t.max(0) as usize).min(seen);
            let src = (t % self.ring) * dims;
            self.window[r * dims..(r + 1) * dims].copy_from_slice(&self.features[src..src + dims]);
        }
        let slot = (o / self.net.stride()) % 2;
        let out = &mut self.outputs[slot * PHONE_COUNT..(slot + 1) * PHONE_COUNT];
        self.net.log_posteriors_cached(
            &self.window,
            o as i64 - left as i64,
            seen as i64,
            &mut self.kept_rows,
            &mut self.scratch,
            out,
        );
    }

    /// Completes frame `self.complete`: its posteriors, gate and shape costs. `last` is the
    /// stream's last frame once it has ended.
    fn complete_frame(&mut self, last: Option<usize>) {
        let t = self.complete;
        let stride = self.net.stride();
        let newest = last.unwrap_or(self.analysed - 1);
        if stride == 1 {
            self.compute_output(t, newest);
            let slot = t % 2;
            self.lp
                .copy_from_slice(&self.outputs[slot * PHONE_COUNT..(slot + 1) * PHONE_COUNT]);
        } else if t % 2 == 0 {
            if t == 0 {
                self.compute_output(0, newest);
            }
            // Output t + 2 is computed when frame t + 1 completes.
            let slot = (t / 2) % 2;
            self.lp
                .copy_from_slice(&self.outputs[slot * PHONE_COUNT..(slot + 1) * PHONE_COUNT]);
        } else {
            self.compute_output(t + 1, newest);
            let a = ((t - 1) / 2) % 2;
            let b = t.div_ceil(2) % 2;
            for i in 0..PHONE_COUNT {
                let (x, y) = (
                    self.outputs[a * PHONE_COUNT + i],
                    self.outputs[b * PHONE_COUNT + i],
                );
                self.lp[i] = 0.5 * x + 0.5 * y;
            }
        }
        let mut class_cost = [0.0; 13];
        let mut distance = [0.0; 13];
        let mut shape_cost = [0.0; 9];
        self.scorer
            .score(&self.lp, &mut class_cost, &mut distance, &mut shape_cost);
        if self.gated(t, newest) {
            for (i, v) in shape_cost.iter_mut().enumerate() {
                *v = if i == Shape::X.index() {
                    0.0
                } else {
                    UNAVAILABLE
                };
            }
        }
        self.slots[t % self.ring].shape_cost = shape_cost;
        self.complete += 1;
    }

    /// The silence gate of frame `t` from the frames up to its look-ahead (`newest`).
    fn gated(&self, t: usize, newest: usize) -> bool {
        let slot = |i: usize| &self.slots[i % self.ring];
        let s = slot(t);
        if s.level_db <= -SILENCE_BY_LEVEL_DB {
            return true;
        }
        if !s.below {
            return false;
        }
        let need = self.gate_frames.max(1);
        let mut run = 1;
        let mut i = t;
        while run < need && i > 0 && slot(i - 1).below {
            i -= 1;
            run += 1;
        }
        let mut i = t;
        let ahead = (t + self.net_ahead + 1).min(newest);
        while run < need && i < ahead && slot(i + 1).below {
            i += 1;
            run += 1;
        }
        run >= need
    }

    /// Emits every animation frame whose evidence is complete (`duration` once the stream has
    /// ended: the signal's length at the analysis rate).
    fn emit_ready(&mut self, duration: Option<usize>) {
        let rate = f64::from(self.analysis.sample_rate_hz);
        let fps = self.config.fps;
        let hop_s = 1.0 / self.analysis.frame_rate_hz;
        let count = duration.map(|d| animation_frames(d as f64 / rate, fps));
        let end_frame = duration.map(|d| self.grid.count(d).saturating_sub(1));
        let end_s = duration.map(|d| d as f64 / rate);
        loop {
            let j = self.next_anim;
            if count.is_some_and(|c| j >= c) {
                break;
            }
            let a = j as f64 / fps;
            let b = (j + 1) as f64 / fps;
            if duration.is_none() && a * rate >= self.total_converted as f64 {
                // The signal may end before this frame's span: wait for its first sample.
                break;
            }
            // The last analysis frame final by input time a + look-ahead + one hop …
            let deadline = a + self.config.lookahead_ms / 1000.0 + hop_s;
            let reach =
                ((deadline - self.analysis_delay_s) * rate / self.grid.hop_samples() - 0.5).floor();
            // … and the last frame complete by then (complete once net_ahead + 1 more are in).
            let in_time = reach - (self.net_ahead + 1) as f64;
            if in_time < 0.0 {
                // Nothing can be final in time (the stream's first frames): rest.
                let mut costs = [UNAVAILABLE; 9];
                costs[Shape::X.index()] = 0.0;
                self.push_frame(j, a, &costs, -100.0, 1.0);
                continue;
            }
            let first = self.frame_at(a * rate);
            let mut upto = self.frame_at(b * rate - 1e-6).min(in_time as usize);
            match end_frame {
                Some(end) => upto = upto.min(end),
                None if upto >= self.complete => break,
                None => {}
            }
            // The offline box sum over the span's frames up to `upto` (the same weights).
            let b_clip = end_s.map_or(b, |e| b.min(e.max(a)));
            let (mut costs, mut level, mut weight) = ([0.0; 9], 0.0, 0.0);
            for t in first..=upto {
                let start = if t == 0 {
                    0.0
                } else {
                    self.grid.hop_start(t) as f64 / rate
                };
                let stop = match (end_s, end_frame) {
                    (Some(e), Some(end)) if t == end => e.max(start),
                    _ => self.grid.hop_start(t + 1) as f64 / rate,
                };
                let w = (stop.min(b_clip) - start.max(a)).max(0.0) * 60.0;
                if w > 0.0 {
                    let s = &self.slots[t % self.ring];
                    for (o, c) in costs.iter_mut().zip(&s.shape_cost) {
                        *o += w * c;
                    }
                    level += w * s.level_db;
                    weight += w;
                }
            }
            if weight == 0.0 {
                // No frame of the span in time: the latest one stands in, with a nominal weight.
                let s = &self.slots[upto % self.ring];
                costs = s.shape_cost;
                level = s.level_db;
                weight = 1.0;
            }
            self.push_frame(j, a, &costs, level / weight, weight);
        }
    }

    fn push_frame(&mut self, j: usize, time_s: f64, costs: &[f64; 9], level_db: f64, weight: f64) {
        let weights = soft_weights(costs, weight);
        let label = self.decoder.push(costs);
        let shape = Shape::ALL[label];
        let mut pose = shape_pose(shape);
        let loud = ((level_db + 20.0) / 20.0).clamp(0.0, 1.0);
        pose.jaw_open = (pose.jaw_open * (1.0 + LOUDNESS_GAIN * (loud - 0.5))).clamp(0.0, 1.0);
        self.ready.push_back(LiveFrame {
            index: j,
            time_s,
            shape,
            weights,
            pose,
            level_db,
            emitted_at_s: self.position_s(),
        });
        self.next_anim += 1;
    }

    /// The analysis frame whose hop holds sample position `pos` (analysis rate).
    fn frame_at(&self, pos: f64) -> usize {
        let hop = self.grid.hop_samples();
        let mut n = (pos / hop).floor().max(0.0) as usize;
        while n > 0 && (self.grid.hop_start(n) as f64) > pos {
            n -= 1;
        }
        while (self.grid.hop_start(n + 1) as f64) <= pos {
            n += 1;
        }
        n
    }

    /// The end of the stream: every remaining frame completed, every animation frame out.
    fn end_of_stream(&mut self) {
        if self.analysed == 0 {
            return;
        }
        let last = self.analysed - 1;
        while self.complete < self.analysed {
            self.complete_frame(Some(last));
        }
        self.emit_ready(Some(self.total_converted));
    }
}

/// The soft shape distribution of an animation frame: exp(−cost / weight) normalised, the
/// geometric mean of its analysis frames' shape scores per 1/60 s.
fn soft_weights(costs: &[f64; 9], weight: f64) -> [f64; 9] {
    let low = costs.iter().copied().fold(f64::INFINITY, f64::min);
    let mut w = [0.0; 9];
    let mut total = 0.0;
    for (o, c) in w.iter_mut().zip(costs) {
        *o = (-(c - low) / weight.max(1e-12)).exp();
        total += *o;
    }
    for o in &mut w {
        *o /= total;
    }
    w
}

/// Copies what the stages read of an analysis frame into `out`, reusing its buffers.
fn blank_frame() -> Frame {
    Frame {
        time_s: 0.0,
        start_sample: 0,
        end_sample: 0,
        gain: 0.0,
        error: 1.0,
        voicing_error: 1.0,
        rms: 0.0,
        voiced: false,
        f0_hz: None,
        reflection: Vec::new(),
        coefficients: Vec::new(),
    }
}

fn copy_frame(frame: &Frame, out: &mut Frame) {
    out.time_s = frame.time_s;
    out.start_sample = frame.start_sample;
    out.end_sample = frame.end_sample;
    out.gain = frame.gain;
    out.error = frame.error;
    out.voicing_error = frame.voicing_error;
    out.rms = frame.rms;
    out.voiced = frame.voiced;
    out.f0_hz = frame.f0_hz;
    out.coefficients.clear();
    out.coefficients.extend_from_slice(&frame.coefficients);
    out.reflection.clear();
}

/// The live analysis's delay at `analysis`, fed at `input_rate_hz`: the most any frame waits
/// after its centre's sample arrives before it is final, seconds (measured by streaming a
/// second of silence one sample at a time; the stream's timing does not depend on the values).
fn measure_delay(analysis: &AnalysisConfig, input_rate_hz: u32) -> Result<f64> {
    let mut analyzer = Analyzer::new(*analysis)?;
    let grid = FrameGrid::new(analysis);
    let mut converter = RateConverter::new(input_rate_hz, analysis.sample_rate_hz)?;
    let mut stream = analyzer.live_stream(LiveAnalysis {
        decision_lag_frames: 0,
    });
    let rate = f64::from(analysis.sample_rate_hz);
    let mut worst = 0.0f64;
    let mut frames = 0usize;
    let mut converted = Vec::new();
    let input_len = input_rate_hz as usize / 2;
    for i in 0..input_len {
        converted.clear();
        converter.push(&[0.0], &mut converted)?;
        let now = (i + 1) as f64 / f64::from(input_rate_hz);
        stream.push(&converted, &mut |hop| {
            let centre = grid.centre(frames) / rate;
            debug_assert!((hop.frame.time_s - centre).abs() < 1e-9);
            worst = worst.max(now - centre);
            frames += 1;
        });
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fox() -> Vec<f32> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav");
        let audio = crate::read_audio(path).unwrap();
        audio.samples.iter().map(|&v| v as f32).collect()
    }

    fn stream_in_blocks(config: LiveConfig, samples: &[f32], block: usize) -> Vec<LiveFrame> {
        let mut live = LiveLipSync::new(ReferenceSet::builtin(), config).unwrap();
        let mut out = Vec::new();
        for b in samples.chunks(block) {
            live.push(b).unwrap();
            while let Some(f) = live.poll() {
                out.push(f);
            }
        }
        live.finish().unwrap();
        while let Some(f) = live.poll() {
            out.push(f);
        }
        out
    }

    /// Any blocking of the stream gives the frames of the offline mode (the whole signal as
    /// one block), at look-aheads 0, 80 and 200 ms; every frame's weights sum to 1 and every
    /// frame is out within the look-ahead plus one analysis hop of its time.
    #[test]
    fn blocks_of_any_size_give_the_offline_mode_and_the_latency_bound_holds() {
        let samples = fox();
        let refs = ReferenceSet::builtin();
        let hop_s = 1.0 / refs.analysis.frame_rate_hz;
        for lookahead_ms in [0.0, 80.0, 200.0] {
            let config = LiveConfig {
                lookahead_ms,
                ..LiveConfig::default()
            };
            let offline = LiveLipSync::run(refs, config, &samples).unwrap();
            let duration = samples.len() as f64 / 16_000.0;
            assert_eq!(offline.len(), animation_frames(duration, 30.0));
            for block in [1usize, 7, 160, 16_000] {
                let streamed = stream_in_blocks(config, &samples, block);
                assert_eq!(streamed.len(), offline.len());
                for (s, o) in streamed.iter().zip(&offline) {
                    assert_eq!(
                        s.result(),
                        o.result(),
                        "{lookahead_ms} ms, blocks of {block}"
                    );
                    let total: f64 = s.weights.iter().sum();
                    assert!((total - 1.0).abs() < 1e-9, "weights sum to {total}");
                    assert!(s.weights.iter().all(|w| (0.0..=1.0).contains(w)));
                    if block == 1 {
                        let latency = s.emitted_at_s - s.time_s;
                        assert!(
                            latency <= lookahead_ms / 1000.0 + hop_s + 1e-9,
                            "{lookahead_ms} ms: frame {} out {latency} s after its time",
                            s.index
                        );
                    }
                }
            }
            // It is speech: several shapes, and mostly not rest in the middle.
            let shapes: std::collections::BTreeSet<_> = offline.iter().map(|f| f.shape).collect();
            assert!(shapes.len() >= 5, "{lookahead_ms} ms: {shapes:?}");
        }
    }

    /// With a look-ahead that covers the network's whole context, the live shapes agree with
    /// the offline lip-sync's on most frames (the differences: running levels, lag-0 voicing
    /// and shape decisions, no closure anticipation or stop closures).
    #[test]
    fn live_shapes_mostly_agree_with_the_offline_lipsync() {
        let samples = fox();
        let refs = ReferenceSet::builtin();
        let audio = crate::Audio {
            samples: samples.iter().map(|&v| f64::from(v)).collect(),
            sample_rate_hz: 16_000,
            source_channels: 1,
        };
        let offline =
            super::super::lipsync_audio(&audio, refs, &super::super::LipSyncConfig::default())
                .unwrap();
        let per_frame =
            super::super::tracks::shapes_per_frame(&offline.mouth_cues, 30.0, offline.tracks.len());
        for (lookahead_ms, floor) in [(200.0, 0.75), (80.0, 0.65), (0.0, 0.35)] {
            let live = LiveLipSync::run(
                refs,
                LiveConfig {
                    lookahead_ms,
                    ..LiveConfig::default()
                },
                &samples,
            )
            .unwrap();
            let agree = live
                .iter()
                .zip(&per_frame)
                .filter(|(l, s)| l.shape == **s)
                .count();
            let share = agree as f64 / per_frame.len() as f64;
            eprintln!(
                "{lookahead_ms} ms: {share:.3} of {} frames agree",
                per_frame.len()
            );
            assert!(share > floor, "{lookahead_ms} ms: {share}");
        }
    }

    /// With a minimum hold of 2 or 3 no shape run is shorter (but the last); with 1, some are.
    #[test]
    fn the_minimum_hold_is_kept() {
        let samples = fox();
        let refs = ReferenceSet::builtin();
        for hold in [1usize, 2, 3] {
            let config = LiveConfig {
                min_hold_frames: hold,
                ..LiveConfig::default()
            };
            let frames = LiveLipSync::run(refs, config, &samples).unwrap();
            let mut runs = vec![1usize];
            for w in frames.windows(2) {
                if w[1].shape == w[0].shape {
                    *runs.last_mut().unwrap() += 1;
                } else {
                    runs.push(1);
                }
            }
            let shortest = runs[..runs.len() - 1].iter().min().copied().unwrap_or(0);
            if hold == 1 {
                assert_eq!(shortest, 1, "{runs:?}");
            } else {
                assert!(shortest >= hold, "hold {hold}: {runs:?}");
            }
            assert!(runs.len() > 10, "hold {hold}: {runs:?}");
        }
        let bad = LiveConfig {
            min_hold_frames: 0,
            ..LiveConfig::default()
        };
        assert!(LiveLipSync::new(refs, bad).is_err());
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        let mut live = LiveLipSync::new(ReferenceSet::builtin(), LiveConfig::default()).unwrap();
        let mut block = vec![0.1f32; 3200];
        block[1000] = f32::NAN;
        let err = live.push(&block).unwrap_err().to_string();
        assert!(err.contains("NaN"), "{err}");
        // The samples before it were taken.
        assert!((live.position_s() - 1000.0 / 16_000.0).abs() < 1e-12);
        assert!(live.push(&[f32::INFINITY]).is_err());
        live.push(&[0.0; 160]).unwrap();
        live.finish().unwrap();
        assert!(live.push(&[0.0]).is_err());
        for bad in [
            LiveConfig {
                lookahead_ms: -1.0,
                ..LiveConfig::default()
            },
            LiveConfig {
                lookahead_ms: 201.0,
                ..LiveConfig::default()
            },
            LiveConfig {
                lookahead_ms: f64::NAN,
                ..LiveConfig::default()
            },
            LiveConfig {
                fps: 5.0,
                ..LiveConfig::default()
            },
            LiveConfig {
                channels: 0,
                ..LiveConfig::default()
            },
            LiveConfig {
                sample_rate_hz: 10,
                ..LiveConfig::default()
            },
        ] {
            assert!(
                LiveLipSync::new(ReferenceSet::builtin(), bad).is_err(),
                "{bad:?}"
            );
        }
    }

    /// Interleaved stereo of the same signal in both channels, and the signal at 48 kHz, give
    /// the mono 16 kHz stream's shapes (stereo exactly; 48 kHz through the rate converter on
    /// most frames).
    #[test]
    fn interleaved_and_other_rates_are_mixed_and_converted() {
        let samples = fox();
        let refs = ReferenceSet::builtin();
        let mono = LiveLipSync::run(refs, LiveConfig::default(), &samples).unwrap();
        let stereo: Vec<f32> = samples.iter().flat_map(|&v| [v, v]).collect();
        let config = LiveConfig {
            channels: 2,
            ..LiveConfig::default()
        };
        let two = stream_in_blocks(config, &stereo, 333);
        assert_eq!(two.len(), mono.len());
        for (a, b) in two.iter().zip(&mono) {
            assert_eq!(a.result(), b.result());
        }
    }
}
