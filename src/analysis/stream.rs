//! The analysis a block at a time, in bounded memory, for recordings of any length.
//!
//! Two passes, as the whole-signal [`Analyzer::analyze_signal`] (which is these two passes over
//! one block):
//!
//! 1. [`LoudnessMeter`]: every frame's RMS, for the file's loud level (the 99th percentile),
//!    which sets the silence gate of the voicing decision. It keeps one number per frame.
//! 2. [`AnalysisStream`]: LPC frames as soon as their window has arrived, the residual of each
//!    hop, the voicing low-pass a decimation step at a time, each frame's pitch search once the
//!    low-passed residual covers its window, and the voicing and F0 paths, which decide a frame
//!    once every surviving path agrees on it. Finished frames go to a sink in order, with their
//!    hop of the signal and of the residual; only the samples still needed are kept.
//!
//! The frames are the same, bit for bit, however the signal is cut into blocks.

use std::collections::VecDeque;
use std::path::Path;

use crate::audio::{AudioStream, RateConverter, Sample};
use crate::error::Result;
use crate::tail::Tail;

use super::filter::{HighPass4, inverse_filter, pre_emphasis_coefficient};
use super::pitch::{F0Path, FramePitch, PrepareStream, VOICING_SWITCH_COST, VoicingPath};
use super::{
    Analyzer, Frame, FrameGrid, FrameHop, SignalView, emphasis_into_predictor, loud_level,
};

impl Tail {
    fn view(&self, len: usize) -> SignalView<'_> {
        SignalView {
            samples: &self.data,
            base: self.base,
            len,
        }
    }
}

/// Pass 1: the loud level of a signal fed a block at a time.
pub struct LoudnessMeter<'a> {
    analyzer: &'a Analyzer,
    high_pass: Option<HighPass4>,
    grid: FrameGrid,
    signal: Tail,
    next: usize,
    rms: Vec<f64>,
}

impl std::fmt::Debug for LoudnessMeter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoudnessMeter")
            .field("frames", &self.rms.len())
            .finish()
    }
}

impl<'a> LoudnessMeter<'a> {
    fn measure(&mut self, len: usize) {
        let view = self.signal.view(len);
        let first = self.grid.window_start(self.next);
        let energy = self.analyzer.window_energy_at(&view, first);
        self.rms.push((energy / self.analyzer.window_energy).sqrt());
        self.next += 1;
    }

    /// Feeds the next samples (at the analysis rate).
    pub fn push<S: Sample>(&mut self, samples: &[S]) {
        let from = self.signal.data.len();
        self.signal.data.extend(samples.iter().map(|s| s.to_f64()));
        if let Some(h) = &mut self.high_pass {
            h.process(&mut self.signal.data[from..]);
        }
        let received = self.signal.end();
        while self.grid.needs(self.next) <= received {
            self.measure(received);
        }
        let keep = self.grid.first_read(self.next, 0);
        self.signal.forget_below(keep);
    }

    /// The loud level: the 99th percentile of the frames' RMS (0 for an empty signal).
    pub fn finish(mut self) -> f64 {
        self.measure_rest();
        loud_level(std::mem::take(&mut self.rms))
    }

    fn measure_rest(&mut self) {
        let len = self.signal.end();
        while self.next < self.grid.count(len) {
            self.measure(len);
        }
    }

    /// The loud level and every frame's RMS (the analysis's [`super::Frame::rms`]), in order.
    pub(crate) fn finish_with_levels(mut self) -> (f64, Vec<f64>) {
        self.measure_rest();
        let rms = std::mem::take(&mut self.rms);
        (loud_level(rms.clone()), rms)
    }
}

/// The analyzer a stream runs: borrowed ([`Analyzer::stream`]) or its own
/// ([`Analyzer::into_live_stream`]).
enum AnalyzerRef<'a> {
    Borrowed(&'a mut Analyzer),
    Owned(Box<Analyzer>),
}

impl std::ops::Deref for AnalyzerRef<'_> {
    type Target = Analyzer;
    fn deref(&self) -> &Analyzer {
        match self {
            AnalyzerRef::Borrowed(a) => a,
            AnalyzerRef::Owned(a) => a,
        }
    }
}

impl std::ops::DerefMut for AnalyzerRef<'_> {
    fn deref_mut(&mut self) -> &mut Analyzer {
        match self {
            AnalyzerRef::Borrowed(a) => a,
            AnalyzerRef::Owned(a) => a,
        }
    }
}

/// A frame that is analysed but not yet decided (voicing, F0).
#[derive(Debug)]
struct Pending {
    frame: Frame,
    pitch: Option<FramePitch>,
    /// The voicing gate (RMS) of this frame in a live stream: from the running loud level of
    /// the frames up to it.
    gate: f64,
}

/// Most emitted frames a stream keeps to reuse their buffers.
const SPARE_FRAMES: usize = 64;

/// Settings of a live (real-time) analysis stream, [`Analyzer::live_stream`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LiveAnalysis {
    /// Frames after a frame's pitch search by which its voicing decision is final, and again
    /// by which its F0 is (fixed-lag Viterbi decisions of the voicing and F0 paths): every
    /// frame leaves the stream at most `2 × decision_lag_frames` frames after its pitch search.
    pub decision_lag_frames: usize,
}

/// The live stream's running loud level (the voicing gate) and frame pools.
#[derive(Debug)]
struct Live {
    levels: super::levels::RunningLevels,
}

/// What the voicing and F0 decisions read of each frame, kept by a deferred stream until the
/// signal's end: its RMS (for the silence gate), its voicing error and its F0 candidates.
#[derive(Debug, Default)]
struct Deferred {
    rms: Vec<f64>,
    voicing_error: Vec<f64>,
    /// Candidates per frame, and all of them in frame order.
    counts: Vec<u8>,
    candidates: Vec<super::pitch::PitchCandidate>,
}

impl Deferred {
    /// Room for `frames` frames' records (about three candidates each).
    fn reserve(&mut self, frames: usize) {
        self.rms.reserve_exact(frames);
        self.voicing_error.reserve_exact(frames);
        self.counts.reserve_exact(frames);
        self.candidates.reserve(3 * frames);
    }
}

/// The decisions of a deferred stream ([`AnalysisStream::finish_deferred`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DeferredDecisions {
    /// The signal's loud level, as [`measure_file`] finds it.
    pub loud_level: f64,
    /// Each frame's F0 in Hz, in order; `None` for an unvoiced frame. It is what the two-pass
    /// analysis gives as [`super::Frame::f0_hz`] (and `voiced` is `f0_hz.is_some()`).
    pub f0_hz: Vec<Option<f64>>,
}

/// The voicing decision's silence gate: the RMS `config.silence_db` below `loud_level`, under
/// which a frame is never voiced.
fn silence_gate(config: &super::AnalysisConfig, loud_level: f64) -> f64 {
    loud_level * 10f64.powf(-config.silence_db / 20.0)
}

/// Pass 2: the frames of a signal fed a block at a time.
pub struct AnalysisStream<'a> {
    analyzer: AnalyzerRef<'a>,
    high_pass: Option<HighPass4>,
    grid: FrameGrid,
    mu: f64,
    gate: f64,
    signal: Tail,
    residual: Tail,
    combined: Vec<f64>,
    /// The next frame to analyse.
    next_lpc: usize,
    /// The residual is complete below this sample.
    residual_end: usize,
    prepare: PrepareStream,
    prepared: Tail,
    /// The next residual sample the low-pass reads.
    prepare_at: usize,
    next_pitch: usize,
    /// Frames from `first_pending` on, analysed and awaiting their decisions.
    pending: VecDeque<Pending>,
    first_pending: usize,
    /// Frames (from the first with no F0 decision yet) whose voicing is decided.
    voicing: VoicingPath,
    voiced: Vec<bool>,
    /// Voicing decided, F0 path not yet fed: index into `pending` of the next one.
    to_track: usize,
    f0: F0Path,
    f0s: Vec<Option<f64>>,
    /// A live stream's running loud level (`None`: the gate is the whole file's).
    live: Option<Live>,
    /// A one-pass stream's pitch results, for the voicing and F0 decisions made once the loud
    /// level is known ([`Analyzer::deferred_stream`]).
    deferred: Option<Deferred>,
    /// Frames and pitch results handed out before, whose buffers the next ones reuse.
    spare_frames: Vec<Frame>,
    spare_pitch: Vec<FramePitch>,
    /// Whether samples no later frame reads are dropped (false: the whole signal and residual
    /// stay, for [`Analyzer::analyze_signal`]).
    forget: bool,
    /// Whether frames get a pitch search and voicing and F0 decisions (false: an
    /// [envelope stream](Analyzer::envelope_stream)).
    searches_pitch: bool,
}

impl std::fmt::Debug for AnalysisStream<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnalysisStream")
            .field("analysed", &self.next_lpc)
            .field("pending", &self.pending.len())
            .finish()
    }
}

impl Analyzer {
    /// Pass 1 of a streamed analysis: measures the loud level.
    pub fn loudness_meter(&self) -> LoudnessMeter<'_> {
        LoudnessMeter {
            high_pass: self.high_pass(),
            grid: self.grid,
            analyzer: self,
            signal: Tail::default(),
            next: 0,
            rms: Vec::new(),
        }
    }

    /// Pass 2 of a streamed analysis, given the signal's loud level from
    /// [`loudness_meter`](Self::loudness_meter).
    pub fn stream(&mut self, loud_level: f64) -> AnalysisStream<'_> {
        AnalysisStream::over(AnalyzerRef::Borrowed(self), loud_level)
    }

    /// A one-pass stream for a whole file: no first pass to find the loud level. Frames go to
    /// the sink as soon as their pitch search is done, with their voicing and F0 not yet
    /// decided (`voiced` false, `f0_hz` `None`). At the end,
    /// [`finish_deferred`](AnalysisStream::finish_deferred) makes those decisions from the
    /// loud level of all the frames, by the same arithmetic and in the same order as the
    /// two-pass stream ([`stream`](Self::stream) after [`loudness_meter`](Self::loudness_meter)),
    /// so the decisions are the same. It keeps about 60 bytes a frame until then.
    pub fn deferred_stream(&mut self) -> AnalysisStream<'_> {
        let mut stream = self.stream(0.0);
        stream.deferred = Some(Deferred::default());
        stream
    }

    /// A one-pass stream for a consumer that reads only the envelope (the residual
    /// excitation's resynthesis and its WSOLA re-timing): no pitch search, so no loud level
    /// and no first pass either. Every frame leaves as soon as its LPC is done, unvoiced
    /// (`voiced` false, `f0_hz` `None`, `voicing_error` 1), with its coefficients, gain, error
    /// and hop of the signal those of [`stream`](Self::stream). No residual is computed: every
    /// [`FrameHop::residual`] is empty (the residual excitation filters the signal itself).
    pub(crate) fn envelope_stream(&mut self) -> AnalysisStream<'_> {
        let mut stream = self.stream(0.0);
        stream.searches_pitch = false;
        stream
    }

    /// A one-pass stream for real time: no first pass over the file. The voicing gate follows
    /// a running loud level (the 99th-percentile frame RMS of the frames so far, from the
    /// start-up value of [`super::levels::RunningLevels`]) and the voicing and F0 decisions are
    /// final a bounded number of frames after each frame ([`LiveAnalysis`]), so a frame leaves
    /// the stream a fixed time after its samples arrive. Its frames are the same however the
    /// signal is cut into blocks; they differ from the offline analysis's (which waits for the
    /// file's loud level and for the survivors of its Viterbi paths to meet).
    pub fn live_stream(&mut self, live: LiveAnalysis) -> AnalysisStream<'_> {
        let stream = self.stream(0.0);
        stream.into_live(live)
    }

    /// [`live_stream`](Self::live_stream) owning its analyzer (a stream that can be kept in a
    /// struct of its own).
    pub fn into_live_stream(self, live: LiveAnalysis) -> AnalysisStream<'static> {
        AnalysisStream::over(AnalyzerRef::Owned(Box::new(self)), 0.0).into_live(live)
    }
}

impl<'a> AnalysisStream<'a> {
    /// A fresh stream over `analyzer` (pass 2, with the silence gate from `loud_level`).
    fn over(analyzer: AnalyzerRef<'a>, loud_level: f64) -> Self {
        let cfg = analyzer.config;
        let rate = f64::from(cfg.sample_rate_hz);
        AnalysisStream {
            high_pass: analyzer.high_pass(),
            grid: analyzer.grid,
            mu: pre_emphasis_coefficient(cfg.pre_emphasis_hz, rate),
            gate: silence_gate(&cfg, loud_level),
            signal: Tail::default(),
            residual: Tail::default(),
            combined: vec![0.0; cfg.order + 1],
            next_lpc: 0,
            residual_end: 0,
            prepare: analyzer.pitch.prepare_stream(),
            prepared: Tail::default(),
            prepare_at: 0,
            next_pitch: 0,
            pending: VecDeque::new(),
            first_pending: 0,
            voicing: VoicingPath::new(cfg.voicing_threshold, VOICING_SWITCH_COST),
            voiced: Vec::new(),
            to_track: 0,
            f0: F0Path::new(1.0 / cfg.frame_rate_hz, cfg.f0_min_hz),
            f0s: Vec::new(),
            live: None,
            deferred: None,
            spare_frames: Vec::new(),
            spare_pitch: Vec::new(),
            forget: true,
            searches_pitch: true,
            analyzer,
        }
    }

    fn into_live(self, live: LiveAnalysis) -> Self {
        let cfg = self.analyzer.config;
        let lag = live.decision_lag_frames;
        let mut stream = self;
        stream.voicing = VoicingPath::with_lag(cfg.voicing_threshold, VOICING_SWITCH_COST, lag);
        stream.f0 = F0Path::with_lag(1.0 / cfg.frame_rate_hz, cfg.f0_min_hz, lag);
        stream.live = Some(Live {
            levels: super::levels::RunningLevels::new(),
        });
        // The buffers at the most they hold between compactions (about twice
        // `COMPACT_SAMPLES`), so a long-running stream stops allocating after its first frames.
        let most = 2 * crate::tail::COMPACT_SAMPLES + 8192;
        for tail in [
            &mut stream.signal,
            &mut stream.residual,
            &mut stream.prepared,
        ] {
            tail.data.reserve(most);
        }
        stream
    }
}

impl Analyzer {
    /// The input high-pass of the configuration, if it has one.
    fn high_pass(&self) -> Option<HighPass4> {
        let cfg = self.config;
        (cfg.high_pass_hz > 0.0)
            .then(|| HighPass4::new(cfg.high_pass_hz, f64::from(cfg.sample_rate_hz)))
    }

    /// The whole-signal analysis as one block of the stream, which keeps everything: the
    /// signal and residual buffers are the analysis's own, without a copy.
    pub(super) fn stream_whole(
        &mut self,
        loud_level: f64,
        signal: Vec<f64>,
        sink: &mut impl FnMut(FrameHop<'_>),
    ) -> (Vec<f64>, Vec<f64>) {
        let mut stream = self.stream(loud_level);
        stream.forget = false;
        stream.signal.data = signal;
        stream.filter_from(0);
        stream.advance(None, sink);
        stream.end(sink);
        (stream.signal.data, stream.residual.data)
    }
}

impl AnalysisStream<'_> {
    /// Feeds the next samples (mono, at the analysis rate); finished frames go to `sink` in order,
    /// each with its hop of the signal and of the residual.
    pub fn push<S: Sample>(&mut self, samples: &[S], sink: &mut impl FnMut(FrameHop<'_>)) {
        let from = self.signal.data.len();
        self.signal.data.extend(samples.iter().map(|s| s.to_f64()));
        self.filter_from(from);
        self.advance(None, sink);
    }

    /// The input high-pass over the buffered signal from index `from` on (the new samples).
    fn filter_from(&mut self, from: usize) {
        if let Some(h) = &mut self.high_pass {
            h.process(&mut self.signal.data[from..]);
        }
    }

    /// [`push`](Self::push) of interleaved samples of `channels` channels, mixed to mono
    /// ([`crate::audio::mix_to_mono`]); a block must hold whole frames.
    pub fn push_interleaved<S: Sample>(
        &mut self,
        samples: &[S],
        channels: u16,
        sink: &mut impl FnMut(FrameHop<'_>),
    ) -> Result<()> {
        crate::audio::check_layout(samples.len(), channels, self.analyzer.config.sample_rate_hz)?;
        let from = self.signal.data.len();
        crate::audio::mix_into(samples, usize::from(channels), &mut self.signal.data);
        self.filter_from(from);
        self.advance(None, sink);
        Ok(())
    }

    /// Ends the signal: the last frames (their windows reach past the end) go to `sink`.
    pub fn finish(mut self, sink: &mut impl FnMut(FrameHop<'_>)) {
        self.end(sink);
    }

    /// Ends a [`deferred`](Analyzer::deferred_stream) stream: the last frames go to `sink`,
    /// then the voicing and F0 of every frame are decided from the loud level of them all
    /// (`None` for a stream that is not deferred).
    pub fn finish_deferred(
        mut self,
        sink: &mut impl FnMut(FrameHop<'_>),
    ) -> Option<DeferredDecisions> {
        self.end(sink);
        let d = self.deferred.take()?;
        let cfg = self.analyzer.config;
        // The first pass's loud level: its frame RMS are these, by the same arithmetic
        // (`Analyzer::window_energy_at` against `window_frame`).
        let loud_level = loud_level(d.rms.clone());
        let gate = silence_gate(&cfg, loud_level);
        // The two-pass stream's calls, in its order, on its own (so far unused) voicing and F0
        // paths: each frame's voicing, and the F0 path fed every frame as its voicing is
        // decided, with that frame's candidates (the next `counts[n]` of them).
        let (voicing, f0) = (&mut self.voicing, &mut self.f0);
        let mut voiced = Vec::new();
        let mut f0_hz = Vec::with_capacity(d.rms.len());
        let mut pitch = FramePitch::default();
        let (mut tracked, mut next_candidate) = (0usize, 0usize);
        let mut track = |voiced: &[bool], f0_hz: &mut Vec<Option<f64>>, f0: &mut F0Path| {
            for &v in &voiced[tracked..] {
                let count = usize::from(d.counts[tracked]);
                pitch.voicing_error = d.voicing_error[tracked];
                pitch.candidates.clear();
                pitch
                    .candidates
                    .extend_from_slice(&d.candidates[next_candidate..next_candidate + count]);
                f0.push(&pitch, v, f0_hz);
                tracked += 1;
                next_candidate += count;
            }
        };
        for (n, (&rms, &error)) in d.rms.iter().zip(&d.voicing_error).enumerate() {
            let allowed = rms > gate && d.counts[n] > 0;
            voicing.push(error, allowed, &mut voiced);
            track(&voiced, &mut f0_hz, f0);
        }
        voicing.finish(&mut voiced);
        track(&voiced, &mut f0_hz, f0);
        f0.finish(&mut f0_hz);
        Some(DeferredDecisions { loud_level, f0_hz })
    }

    fn end(&mut self, sink: &mut impl FnMut(FrameHop<'_>)) {
        let len = self.signal.end();
        self.advance(Some(len), sink);
        if !self.decides_voicing() {
            debug_assert!(self.pending.is_empty());
            return;
        }
        self.voicing.finish(&mut self.voiced);
        self.track_decided();
        self.f0.finish(&mut self.f0s);
        self.emit(sink);
        debug_assert!(self.pending.is_empty());
    }

    /// Everything the samples so far allow; `end` is the signal's length once it is known.
    fn advance(&mut self, end: Option<usize>, sink: &mut impl FnMut(FrameHop<'_>)) {
        let received = self.signal.end();
        let known_len = end.unwrap_or(received);
        let count = end.map(|len| self.grid.count(len));
        let order = self.analyzer.config.order;

        // LPC frames and the residual of their hops.
        loop {
            let n = self.next_lpc;
            let ready = match count {
                Some(count) => n < count,
                None => self.grid.needs(n) <= received,
            };
            if !ready {
                break;
            }
            let start = self.grid.hop_start(n).min(known_len);
            let end_sample = self.grid.hop_start(n + 1).min(known_len);
            let view = self.signal.view(known_len);
            let frame = self.analyzer.lpc_frame_reusing(
                &view,
                self.mu,
                self.grid.centre(n),
                start,
                end_sample,
                self.spare_frames.pop(),
            );
            let gate = match &mut self.live {
                Some(live) => {
                    live.levels.push_rms(frame.rms);
                    silence_gate(&self.analyzer.config, live.levels.loud_rms())
                }
                None => self.gate,
            };
            // The residual buffer shadows the signal buffer sample for sample (an envelope
            // stream has no pitch search, the residual's one reader here, and hands on none).
            if self.searches_pitch {
                emphasis_into_predictor(&frame.coefficients, self.mu, &mut self.combined);
                self.residual.data.resize(self.signal.data.len(), 0.0);
                self.residual.base = self.signal.base;
                let base = self.signal.base;
                inverse_filter(
                    &self.signal.data,
                    &self.combined,
                    start - base,
                    end_sample - base,
                    &mut self.residual.data,
                );
            }
            self.residual_end = end_sample;
            self.pending.push_back(Pending {
                frame,
                pitch: None,
                gate,
            });
            self.next_lpc += 1;
        }

        if !self.searches_pitch {
            // An envelope stream: no low-pass waits for the residual, no frame for a search.
            self.prepare_at = self.residual_end;
            self.next_pitch = self.next_lpc;
        }

        // The voicing low-pass, a decimation step at a time.
        let step = self.prepare.step();
        while self.prepare_at + step <= self.residual_end {
            let block = self.residual.slice(self.prepare_at, self.prepare_at + step);
            self.prepare.push(block, &mut self.prepared.data);
            self.prepare_at += step;
        }
        if end.is_some() && self.prepare_at < self.residual_end {
            let block = self.residual.slice(self.prepare_at, self.residual_end);
            self.prepare.push(block, &mut self.prepared.data);
            self.prepare_at = self.residual_end;
        }

        // Pitch searches, voicing decisions, F0 paths.
        while self.next_pitch < self.next_lpc {
            let n = self.next_pitch;
            let centre = self.grid.centre(n);
            let (first, len) = self.analyzer.pitch.frame_span(centre);
            if end.is_none() && first + len as isize > self.prepared.end() as isize {
                break;
            }
            let mut pitch = self.spare_pitch.pop().unwrap_or_default();
            self.analyzer.pitch.frame_into(
                &self.prepared.data,
                self.prepared.base,
                centre,
                &mut pitch,
            );
            let slot = &mut self.pending[n - self.first_pending];
            slot.frame.voicing_error = pitch.voicing_error;
            if let Some(d) = &mut self.deferred {
                d.rms.push(slot.frame.rms);
                d.voicing_error.push(pitch.voicing_error);
                d.counts.push(pitch.candidates.len() as u8);
                d.candidates.extend_from_slice(&pitch.candidates);
            } else {
                let allowed = slot.frame.rms > slot.gate && !pitch.candidates.is_empty();
                self.voicing
                    .push(pitch.voicing_error, allowed, &mut self.voiced);
            }
            slot.pitch = Some(pitch);
            self.next_pitch += 1;
        }
        if !self.decides_voicing() {
            // Undecided (deferred, or unvoiced in an envelope stream): every searched frame
            // leaves now.
            self.f0s.resize(self.next_pitch - self.first_pending, None);
            self.voiced.resize(self.f0s.len(), false);
            self.to_track = self.f0s.len();
        } else {
            self.track_decided();
        }
        self.emit(sink);

        // Forget what no later frame reads.
        if !self.forget {
            return;
        }
        let mut keep = self
            .grid
            .first_read(self.next_lpc, order)
            .min(self.prepare_at);
        if let Some(p) = self.pending.front() {
            keep = keep.min(p.frame.start_sample);
        }
        self.signal.forget_below(keep);
        if self.residual.base < self.signal.base {
            let drop = self.signal.base - self.residual.base;
            self.residual
                .data
                .drain(..drop.min(self.residual.data.len()));
            self.residual.base = self.signal.base;
        }
        let (first, _) = self
            .analyzer
            .pitch
            .frame_span(self.grid.centre(self.next_pitch));
        self.prepared.forget_below(first.max(0) as usize);
    }

    /// Whether the stream decides each frame's voicing and F0 as it goes (not deferred to the
    /// end, and not an envelope stream, which decides none).
    fn decides_voicing(&self) -> bool {
        self.deferred.is_none() && self.searches_pitch
    }

    /// Feeds the F0 path every frame whose voicing is decided.
    fn track_decided(&mut self) {
        for &voiced in &self.voiced[self.to_track.min(self.voiced.len())..] {
            let pitch = self.pending[self.to_track]
                .pitch
                .as_ref()
                .expect("voicing is decided after the pitch search");
            self.f0.push(pitch, voiced, &mut self.f0s);
            self.to_track += 1;
        }
        // `voiced[i]` and `pending[i]` both count from the first pending frame.
    }

    /// Hands every fully decided frame to `sink`.
    fn emit(&mut self, sink: &mut impl FnMut(FrameHop<'_>)) {
        let done = self.f0s.len();
        for f0 in self.f0s.drain(..) {
            let Pending {
                mut frame, pitch, ..
            } = self.pending.pop_front().expect("a decided frame");
            frame.f0_hz = f0;
            frame.voiced = f0.is_some();
            let signal = self.signal.slice(frame.start_sample, frame.end_sample);
            let residual = match self.searches_pitch {
                true => self.residual.slice(frame.start_sample, frame.end_sample),
                false => &[],
            };
            sink(FrameHop {
                frame: &frame,
                signal,
                residual,
            });
            // A few spares cover the frames in flight; more would only hold memory.
            if self.spare_frames.len() < SPARE_FRAMES {
                self.spare_frames.push(frame);
                self.spare_pitch.extend(pitch);
            }
        }
        self.first_pending += done;
        self.voiced.drain(..done);
        self.to_track -= done;
    }
}

/// Input samples read per block by [`analyze_file`].
const FILE_BLOCK_SAMPLES: usize = 1 << 16;

/// What is known of a streamed file after the first pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamInfo {
    /// The file's own sample rate, Hz.
    pub input_sample_rate_hz: u32,
    /// The file's channel count (mixed to mono).
    pub source_channels: u16,
    /// The file's length at its own rate, samples.
    pub input_samples: usize,
    /// The signal's length at the analysis rate, samples.
    pub samples: usize,
    /// How many frames the analysis gives.
    pub frames: usize,
    /// The loud level the silence gate is set from.
    pub loud_level: f64,
}

impl StreamInfo {
    /// The signal's duration, seconds.
    pub fn duration_s(&self, sample_rate_hz: u32) -> f64 {
        self.samples as f64 / f64::from(sample_rate_hz)
    }
}

/// Reads `input` from its start to its end, converted to `rate_hz` ([`RateConverter`]), handing
/// `each` the converted blocks (the converter's tail included); `each` returns false to stop
/// early. Returns whether it read to the end.
fn each_block(
    input: &mut AudioStream,
    rate_hz: u32,
    mut each: impl FnMut(&[f64]) -> bool,
) -> Result<bool> {
    if input.samples_read() > 0 {
        input.restart()?;
    }
    let mut converter = RateConverter::new(input.sample_rate_hz(), rate_hz)?;
    let mut block = Vec::with_capacity(FILE_BLOCK_SAMPLES);
    let mut converted = Vec::new();
    loop {
        block.clear();
        if input.read(FILE_BLOCK_SAMPLES, &mut block)? == 0 {
            break;
        }
        converted.clear();
        converter.push(&block, &mut converted)?;
        if !each(&converted) {
            return Ok(false);
        }
    }
    converted.clear();
    converter.finish(&mut converted)?;
    Ok(each(&converted))
}

/// The first pass of a streamed analysis: reads `input` from its start, converted to the
/// analysis rate, and measures the loud level the silence gate is set from.
pub fn measure_file(input: &mut AudioStream, analyzer: &Analyzer) -> Result<StreamInfo> {
    Ok(measure(input, analyzer, false)?.0)
}

/// [`measure_file`] and the RMS of every frame, in order (the loudness pass keeps them for the
/// percentile anyway: 8 bytes a frame).
pub(crate) fn measure_file_levels(
    input: &mut AudioStream,
    analyzer: &Analyzer,
) -> Result<(StreamInfo, Vec<f64>)> {
    measure(input, analyzer, true)
}

/// The loudness pass; the frame levels too if `keep_levels` (else empty).
fn measure(
    input: &mut AudioStream,
    analyzer: &Analyzer,
    keep_levels: bool,
) -> Result<(StreamInfo, Vec<f64>)> {
    let mut meter = analyzer.loudness_meter();
    let mut samples = 0usize;
    each_block(input, analyzer.config.sample_rate_hz, |block| {
        meter.push(block);
        samples += block.len();
        true
    })?;
    let (loud_level, rms) = match keep_levels {
        true => meter.finish_with_levels(),
        false => (meter.finish(), Vec::new()),
    };
    let info = StreamInfo {
        input_sample_rate_hz: input.sample_rate_hz(),
        source_channels: input.source_channels(),
        input_samples: input.samples_read(),
        samples,
        frames: analyzer.grid.count(samples),
        loud_level,
    };
    Ok((info, rms))
}

/// A frame pass of a streamed analysis: reads `input` from its start, converted to the analysis
/// rate, and hands `sink` every frame, in order, with its hop of the signal and of the residual, given
/// the loud level from [`measure_file`]. The first error from `sink` stops the pass and is
/// returned.
pub fn stream_file<E: From<crate::error::Error>>(
    input: &mut AudioStream,
    analyzer: &mut Analyzer,
    loud_level: f64,
    sink: impl FnMut(FrameHop<'_>) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    let rate = analyzer.config.sample_rate_hz;
    run_stream(input, rate, analyzer.stream(loud_level), sink)
}

/// [`stream_file`] of an [envelope stream](Analyzer::envelope_stream): one pass, no loud level,
/// every frame unvoiced.
pub(crate) fn stream_file_envelope<E: From<crate::error::Error>>(
    input: &mut AudioStream,
    analyzer: &mut Analyzer,
    sink: impl FnMut(FrameHop<'_>) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    let rate = analyzer.config.sample_rate_hz;
    run_stream(input, rate, analyzer.envelope_stream(), sink)
}

/// [`run_pass`] ended by [`AnalysisStream::finish`].
fn run_stream<E: From<crate::error::Error>>(
    input: &mut AudioStream,
    rate_hz: u32,
    stream: AnalysisStream<'_>,
    sink: impl FnMut(FrameHop<'_>) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    run_pass(input, rate_hz, stream, sink, |stream, mut deliver| {
        stream.finish(&mut deliver)
    })?;
    Ok(())
}

/// Feeds `stream` all of `input`, converted to `rate_hz` ([`each_block`]), handing `sink` every
/// frame, then ends the stream with `end`. The first error from `sink` stops the pass and is
/// returned. Returns what `end` gives and how many samples the stream was fed.
fn run_pass<'a, E: From<crate::error::Error>, R>(
    input: &mut AudioStream,
    rate_hz: u32,
    mut stream: AnalysisStream<'a>,
    mut sink: impl FnMut(FrameHop<'_>) -> std::result::Result<(), E>,
    end: impl FnOnce(AnalysisStream<'a>, &mut dyn FnMut(FrameHop<'_>)) -> R,
) -> std::result::Result<(R, usize), E> {
    let failure = std::cell::RefCell::new(None);
    let mut deliver = |hop: FrameHop<'_>| {
        if failure.borrow().is_none() {
            if let Err(e) = sink(hop) {
                *failure.borrow_mut() = Some(e);
            }
        }
    };
    let mut samples = 0usize;
    let complete = each_block(input, rate_hz, |block| {
        samples += block.len();
        stream.push(block, &mut deliver);
        failure.borrow().is_none()
    })?;
    let ended = complete.then(|| end(stream, &mut deliver));
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    // `each_block` stops early only when the sink has failed.
    Ok((ended.expect("a pass read to its end"), samples))
}

/// Analyses the file at `path` in bounded memory: decoded and converted to the analysis rate a
/// block at a time, twice ([`measure_file`], then [`stream_file`]). `start` hears what the first
/// pass found and makes the state `S` (a writer, say) that `sink` then receives with every
/// frame, in order, and the frame's hop of the signal and of the residual. The frames are those
/// of [`Analyzer::analyze_audio`] on the whole file. The first error from `start` or `sink` stops
/// the analysis and is returned; otherwise the state comes back.
pub fn analyze_file<S>(
    path: &Path,
    analyzer: &mut Analyzer,
    start: impl FnOnce(&StreamInfo) -> Result<S>,
    mut sink: impl FnMut(&mut S, FrameHop<'_>) -> Result<()>,
) -> Result<(StreamInfo, S)> {
    let mut input = AudioStream::open(path)?;
    let info = measure_file(&mut input, analyzer)?;
    let mut state = start(&info)?;
    stream_file(&mut input, analyzer, info.loud_level, |hop| {
        sink(&mut state, hop)
    })?;
    Ok((info, state))
}

/// [`analyze_file`] in one pass where that is cheap enough ([`Analyzer::deferred_stream`]):
/// `sink` receives every frame, in order, as it is analysed, with its voicing and F0 not yet
/// decided, and the decisions come back at the end (`Some`). They are what [`analyze_file`]
/// gives. For a sink that needs only the frames and can take their voicing afterwards (the
/// lip-sync's frame table), this reads and converts the file once instead of twice.
///
/// The one pass keeps each frame's pitch results until the end (about 60 bytes a frame), so it
/// is used only when the file's header promises at most `one_pass_max_frames` frames. A longer
/// file, or one whose header does not say (a pipe, an Ogg or MP3 without a count), gets the
/// two passes of [`analyze_file`]: its frames reach `sink` decided, and the decisions are
/// `None`.
///
/// `start` hears how many frames to expect and makes the state `S` that `sink` receives with
/// every frame. With two passes that is the first pass's count. With one it is what the header
/// promises: a hint for sizing, not checked.
pub fn analyze_file_deferred<S>(
    path: &Path,
    analyzer: &mut Analyzer,
    one_pass_max_frames: usize,
    start: impl FnOnce(usize) -> Result<S>,
    mut sink: impl FnMut(&mut S, FrameHop<'_>) -> Result<()>,
) -> Result<(StreamInfo, S, Option<DeferredDecisions>)> {
    let mut input = AudioStream::open(path)?;
    let rate = analyzer.config.sample_rate_hz;
    let grid = analyzer.grid;
    let expected = input.declared_frames().map_or(0, |n| {
        let at_rate = n as f64 * f64::from(rate) / f64::from(input.sample_rate_hz());
        grid.count(at_rate.ceil() as usize)
    });
    if expected == 0 || expected > one_pass_max_frames {
        let info = measure_file(&mut input, analyzer)?;
        let mut state = start(info.frames)?;
        stream_file(&mut input, analyzer, info.loud_level, |hop| {
            sink(&mut state, hop)
        })?;
        return Ok((info, state, None));
    }
    let mut state = start(expected)?;
    let mut stream = analyzer.deferred_stream();
    if let Some(d) = &mut stream.deferred {
        d.reserve(expected);
    }
    let (decisions, samples) = run_pass(
        &mut input,
        rate,
        stream,
        |hop| sink(&mut state, hop),
        |stream, mut deliver| stream.finish_deferred(&mut deliver),
    )?;
    let decisions = decisions.expect("a deferred stream decides");
    let info = StreamInfo {
        input_sample_rate_hz: input.sample_rate_hz(),
        source_channels: input.source_channels(),
        input_samples: input.samples_read(),
        samples,
        frames: grid.count(samples),
        loud_level: decisions.loud_level,
    };
    Ok((info, state, Some(decisions)))
}

#[cfg(test)]
mod tests {
    use super::super::{AnalysisConfig, Analyzer, Frame, FrameGrid, FrameHop, WindowKind};
    use super::LiveAnalysis;
    use rand::{RngExt, SeedableRng};
    use std::path::Path;

    /// Speech-like test signal: a gliding pulse train through a resonance, with noise bursts
    /// and silences, so every stage (voicing runs, gaps, the silence gate) is exercised.
    fn signal(rate: f64, seconds: f64, seed: u64) -> Vec<f64> {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
        let n = (rate * seconds) as usize;
        let mut phase = 0.0;
        let (mut y1, mut y2) = (0.0, 0.0);
        (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                let segment = (t * 3.0) as usize % 4;
                let f0 = 110.0 + 40.0 * (t * 1.3).sin();
                phase += f0 / rate;
                let pulse = phase >= 1.0;
                if pulse {
                    phase -= 1.0;
                }
                let x = match segment {
                    0 | 1 if pulse => 1.0,
                    2 => rng.random_range(-0.3..0.3),
                    _ => 0.0,
                };
                let y = x + 1.6 * y1 - 0.8 * y2;
                y2 = y1;
                y1 = y;
                0.05 * y
            })
            .collect()
    }

    #[test]
    fn frames_are_the_same_however_the_signal_is_cut() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
        let configs = [
            AnalysisConfig::default(),
            AnalysisConfig {
                sample_rate_hz: 8000,
                order: 12,
                ..AnalysisConfig::default()
            },
            AnalysisConfig {
                frame_rate_hz: 100.0,
                window_ms: Some(20.0),
                ..AnalysisConfig::default()
            },
            // A window shorter than the hop, and a hop that is not a whole number of samples.
            AnalysisConfig {
                frame_rate_hz: 47.0,
                window_ms: Some(8.0),
                window: WindowKind::Hann,
                ..AnalysisConfig::default()
            },
            // The input high-pass carries its state across the blocks.
            AnalysisConfig {
                high_pass_hz: 60.0,
                ..AnalysisConfig::default()
            },
        ];
        for (c, config) in configs.into_iter().enumerate() {
            let rate = f64::from(config.sample_rate_hz);
            for (seconds, seed) in [(2.3, 1), (0.004, 2), (0.05, 3)] {
                let x = signal(rate, seconds, seed);
                let mut analyzer = Analyzer::new(config).unwrap();
                let whole = analyzer.analyze(&x);
                for cuts in 0..5 {
                    // Blocks of 1 sample, of odd sizes, and of random sizes up to a second.
                    let max_block = [1, 3, 97, 4096, 20_000][cuts];
                    let blocks: Vec<usize> = {
                        let mut v = Vec::new();
                        let mut left = x.len();
                        while left > 0 {
                            let b = rng.random_range(1..=max_block).min(left);
                            v.push(b);
                            left -= b;
                        }
                        v
                    };
                    let mut meter = analyzer.loudness_meter();
                    let mut i = 0;
                    for &b in &blocks {
                        meter.push(&x[i..i + b]);
                        i += b;
                    }
                    let loud = meter.finish();
                    let mut frames = Vec::new();
                    let mut residual = Vec::new();
                    let mut signal_out = Vec::new();
                    let mut sink = |hop: FrameHop<'_>| {
                        frames.push(hop.frame.clone());
                        signal_out.extend_from_slice(hop.signal);
                        residual.extend_from_slice(hop.residual);
                    };
                    let mut stream = analyzer.stream(loud);
                    let mut i = 0;
                    for &b in &blocks {
                        stream.push(&x[i..i + b], &mut sink);
                        i += b;
                    }
                    stream.finish(&mut sink);
                    let what = format!("config {c}, {seconds} s, blocks up to {max_block}");
                    assert_eq!(frames, whole.frames, "{what}");
                    assert_eq!(residual, whole.residual, "{what}");
                    assert_eq!(signal_out, whole.signal, "{what}");
                    // One pass, the voicing decided at the end: the same frames once the
                    // decisions are applied, and the first pass's loud level.
                    let mut undecided = Vec::new();
                    let mut sink = |hop: FrameHop<'_>| {
                        assert!(!hop.frame.voiced && hop.frame.f0_hz.is_none());
                        undecided.push(hop.frame.clone());
                    };
                    let mut stream = analyzer.deferred_stream();
                    let mut i = 0;
                    for &b in &blocks {
                        stream.push(&x[i..i + b], &mut sink);
                        i += b;
                    }
                    let decisions = stream.finish_deferred(&mut sink).expect("deferred");
                    assert_eq!(decisions.loud_level.to_bits(), loud.to_bits(), "{what}");
                    assert_eq!(decisions.f0_hz.len(), undecided.len(), "{what}");
                    for (f, f0) in undecided.iter_mut().zip(&decisions.f0_hz) {
                        f.f0_hz = *f0;
                        f.voiced = f0.is_some();
                    }
                    assert_eq!(undecided, whole.frames, "{what}: deferred");
                    if config.high_pass_hz == 0.0 {
                        assert_eq!(whole.signal, x, "{what}");
                    }
                }
                if seconds > 1.0 {
                    assert!(
                        whole.frames.iter().any(|f| f.voiced),
                        "config {c}: no voicing"
                    );
                    assert!(whole.frames.iter().any(|f| !f.voiced));
                }
            }
        }
    }

    /// The live stream (one pass, running loud level, fixed-lag decisions): the same frames
    /// however the signal is cut, and every frame out a bounded time after its centre — the
    /// pitch search's reach plus two decision lags — whatever the signal; the offline stream's
    /// decisions on the same signal wait far longer for some frames.
    #[test]
    fn the_live_stream_is_blocking_invariant_and_its_delay_is_bounded() {
        let config = AnalysisConfig {
            frame_rate_hz: 100.0,
            high_pass_hz: 60.0,
            ..AnalysisConfig::default()
        };
        let rate = f64::from(config.sample_rate_hz);
        let x = signal(rate, 2.3, 5);
        let live_frames = |lag: usize, block: usize| {
            let mut analyzer = Analyzer::new(config).unwrap();
            let mut stream = analyzer.live_stream(LiveAnalysis {
                decision_lag_frames: lag,
            });
            let mut frames: Vec<(Frame, usize)> = Vec::new();
            let mut pushed = 0;
            for b in x.chunks(block) {
                pushed += b.len();
                stream.push(b, &mut |hop| frames.push((hop.frame.clone(), pushed)));
            }
            stream.finish(&mut |hop| frames.push((hop.frame.clone(), usize::MAX)));
            frames
        };
        let grid = FrameGrid::new(&config);
        let worst_delay = |frames: &[(Frame, usize)]| {
            frames
                .iter()
                .enumerate()
                .filter(|(_, (_, at))| *at != usize::MAX)
                .map(|(n, (_, at))| *at as f64 - grid.centre(n))
                .fold(0.0f64, f64::max)
        };
        let hop = grid.hop_samples();
        let mut base_delay = 0.0;
        for lag in [0usize, 3] {
            let one = live_frames(lag, 1);
            assert_eq!(one.len(), grid.count(x.len()));
            for block in [7, 160, 5000] {
                let other = live_frames(lag, block);
                let a: Vec<&Frame> = one.iter().map(|(f, _)| f).collect();
                let b: Vec<&Frame> = other.iter().map(|(f, _)| f).collect();
                assert_eq!(a, b, "lag {lag}, blocks of {block}");
            }
            let delay = worst_delay(&one);
            if lag == 0 {
                base_delay = delay;
                // The pitch window (1/30 s here) reaches half its length past the centre, and
                // the residual's low-pass and decimation add a little more (30 ms in all).
                assert!(delay < 0.035 * rate, "{} ms", delay / rate * 1000.0);
            } else {
                // Each of the voicing and F0 paths adds at most its lag.
                assert!(
                    delay <= base_delay + 2.0 * lag as f64 * hop + 1.0,
                    "lag {lag}: {delay} vs {base_delay}"
                );
            }
            assert!(one.iter().any(|(f, _)| f.voiced) && one.iter().any(|(f, _)| !f.voiced));
        }
        // The offline stream holds frames until its survivors meet: longer than the live bound.
        let mut analyzer = Analyzer::new(config).unwrap();
        let mut meter = analyzer.loudness_meter();
        meter.push(&x);
        let loud = meter.finish();
        let mut stream = analyzer.stream(loud);
        let mut offline: Vec<(Frame, usize)> = Vec::new();
        for (i, v) in x.iter().enumerate() {
            stream.push(std::slice::from_ref(v), &mut |hop| {
                offline.push((hop.frame.clone(), i + 1))
            });
        }
        stream.finish(&mut |hop| offline.push((hop.frame.clone(), usize::MAX)));
        assert!(worst_delay(&offline) > base_delay + 2.0 * hop);
    }

    #[test]
    fn the_loudness_pass_measures_each_frame_s_rms_exactly() {
        for config in [
            AnalysisConfig::default(),
            AnalysisConfig {
                frame_rate_hz: 47.0,
                window_ms: Some(8.0),
                ..AnalysisConfig::default()
            },
        ] {
            let x = signal(f64::from(config.sample_rate_hz), 1.3, 4);
            let mut analyzer = Analyzer::new(config).unwrap();
            let whole = analyzer.analyze(&x);
            let mut meter = analyzer.loudness_meter();
            for block in x.chunks(777) {
                meter.push(block);
            }
            let len = meter.signal.end();
            while meter.next < meter.grid.count(len) {
                meter.measure(len);
            }
            let rms: Vec<f64> = whole.frames.iter().map(|f| f.rms).collect();
            assert_eq!(meter.rms, rms);
        }
    }

    #[test]
    fn a_long_stream_keeps_only_a_short_tail() {
        let config = AnalysisConfig::default();
        let mut analyzer = Analyzer::new(config).unwrap();
        let x = signal(20_000.0, 20.0, 9);
        let mut stream = analyzer.stream(0.05);
        let mut frames = 0usize;
        let mut sink = |_: FrameHop<'_>| frames += 1;
        let (mut most_samples, mut most_frames) = (0usize, 0usize);
        for block in x.chunks(1000) {
            stream.push(block, &mut sink);
            most_samples = most_samples
                .max(stream.signal.data.len())
                .max(stream.residual.data.len());
            most_frames = most_frames.max(stream.pending.len());
        }
        stream.finish(&mut sink);
        assert_eq!(
            frames,
            (x.len() as f64 / config.hop_samples()).ceil() as usize
        );
        // Buffers stay within a few compaction steps, whatever the signal's length, and frames
        // wait for their decisions a fraction of a second.
        assert!(
            most_samples < 4 * crate::tail::COMPACT_SAMPLES,
            "{most_samples} samples held"
        );
        assert!(most_frames < 60, "{most_frames} frames undecided");
    }

    #[test]
    fn a_file_streams_to_the_frames_of_the_whole_file() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples");
        for (name, config) in [
            ("slt-fox-44k1-s24-stereo.wav", AnalysisConfig::default()),
            (
                "ked-hello-16k-s16.wav",
                AnalysisConfig {
                    sample_rate_hz: 8000,
                    order: 12,
                    ..AnalysisConfig::default()
                },
            ),
            ("slt-fox-16k.flac", AnalysisConfig::for_rate(16_000)),
            ("slt-fox-16k.mp3", AnalysisConfig::for_rate(16_000)),
            ("slt-fox-16k.ogg", AnalysisConfig::for_rate(16_000)),
        ] {
            let path = dir.join(name);
            let mut analyzer = Analyzer::new(config).unwrap();
            let whole = analyzer
                .analyze_audio(&crate::audio::read_audio(&path).unwrap())
                .unwrap();
            let mut frames = Vec::new();
            let mut residual = Vec::new();
            let (info, started) = super::analyze_file(
                &path,
                &mut analyzer,
                |info| Ok(*info),
                |_, hop| {
                    frames.push(hop.frame.clone());
                    residual.extend_from_slice(hop.residual);
                    Ok(())
                },
            )
            .unwrap();
            assert_eq!(started, info);
            assert_eq!(info.frames, whole.frames.len(), "{name}");
            assert_eq!(info.samples, whole.signal.len(), "{name}");
            assert_eq!(frames, whole.frames, "{name}");
            assert_eq!(residual, whole.residual, "{name}");
            // The one-pass form (a file whose header gives its length) and its two-pass
            // fallback: the same frames once the decisions are applied, the same file facts.
            for max_frames in [usize::MAX, 0] {
                let mut frames = Vec::new();
                let (one_pass, expected, decisions) =
                    super::analyze_file_deferred(&path, &mut analyzer, max_frames, Ok, |_, hop| {
                        frames.push(hop.frame.clone());
                        Ok(())
                    })
                    .unwrap();
                let what = format!("{name}, one pass up to {max_frames} frames");
                assert_eq!(one_pass, info, "{what}");
                // One pass for a WAV and a FLAC, whose headers give their lengths; two when
                // the limit is 0.
                let declares = name.ends_with(".wav") || name.ends_with(".flac");
                if max_frames == 0 {
                    assert!(decisions.is_none(), "{what}");
                } else if declares {
                    assert!(decisions.is_some(), "{what}");
                }
                // Two passes expect the first pass's count; one, the header's promise in frames
                // at the analysis rate.
                match decisions {
                    None => assert_eq!(expected, info.frames, "{what}"),
                    Some(_) => assert!(expected.abs_diff(info.frames) <= 1, "{what}: {expected}"),
                }
                if let Some(decisions) = decisions {
                    assert_eq!(decisions.f0_hz.len(), whole.frames.len(), "{what}");
                    for (f, f0) in frames.iter_mut().zip(&decisions.f0_hz) {
                        (f.f0_hz, f.voiced) = (*f0, f0.is_some());
                    }
                }
                assert_eq!(frames, whole.frames, "{what}");
            }
        }
    }

    /// Rumble far below the voice sets the loud level and the envelope unless the input
    /// high-pass takes it out: with it, the level is within 1 dB of the clean signal's.
    #[test]
    fn the_input_high_pass_takes_out_rumble() {
        let rate = 16_000.0;
        let clean = signal(rate, 2.0, 5);
        let rumble: Vec<f64> = clean
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.5 * (std::f64::consts::TAU * 20.0 * i as f64 / rate).sin())
            .collect();
        let level = |x: &[f64], high_pass_hz: f64| {
            let config = AnalysisConfig {
                high_pass_hz,
                ..AnalysisConfig::for_rate(16_000)
            };
            Analyzer::new(config).unwrap().analyze(x).loud_level
        };
        let (want, raw, filtered) = (
            level(&clean, 0.0),
            level(&rumble, 0.0),
            level(&rumble, 60.0),
        );
        let db = |a: f64, b: f64| 20.0 * (a / b).log10();
        assert!(
            db(raw, want) > 6.0,
            "the rumble dominates: {}",
            db(raw, want)
        );
        assert!(db(filtered, want).abs() < 1.0, "{} dB", db(filtered, want));
    }

    /// `f32` and interleaved input give the frames of the same samples as mono `f64`.
    #[test]
    fn f32_and_interleaved_input_analyse_as_their_mono_f64_samples() {
        let config = AnalysisConfig {
            sample_rate_hz: 8000,
            order: 12,
            high_pass_hz: 60.0,
            ..AnalysisConfig::default()
        };
        let mono: Vec<f32> = signal(8000.0, 1.5, 9).iter().map(|&v| v as f32).collect();
        // Two channels whose mean is exactly the mono signal.
        let stereo: Vec<f32> = mono.iter().flat_map(|&v| [v, v]).collect();
        let mut analyzer = Analyzer::new(config).unwrap();
        let want = analyzer.analyze(&mono.iter().map(|&v| f64::from(v)).collect::<Vec<_>>());
        assert_eq!(analyzer.analyze(&mono).frames, want.frames);
        let mut meter = analyzer.loudness_meter();
        meter.push(&mono);
        let loud = meter.finish();
        assert_eq!(loud, want.loud_level);
        let mut frames = Vec::new();
        let mut sink = |hop: FrameHop<'_>| frames.push(hop.frame.clone());
        let mut stream = analyzer.stream(loud);
        for block in stereo.chunks(2 * 333) {
            stream.push_interleaved(block, 2, &mut sink).unwrap();
        }
        // A block that is not whole frames is refused, and nothing of it is taken.
        let err = stream
            .push_interleaved(&[0.0f32; 3], 2, &mut sink)
            .unwrap_err();
        assert!(err.to_string().contains("whole frames"), "{err}");
        stream.finish(&mut sink);
        assert_eq!(frames, want.frames);
    }
}
