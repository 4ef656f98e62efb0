//! Forced alignment of a transcript to per-frame phone scores (issue 11): which word and phone
//! is spoken when, robust to text that does not match the audio.
//!
//! The input is a [`PhoneScores`] matrix — for every analysis frame, the natural-log posterior
//! `ln P(phone | frame)` of each of the 40 [`Phone`]s (39 ARPAbet phones and silence), as the
//! acoustic model of issue 10 gives them — and a [`Transcript`] from
//! [`crate::lipsync::transcript::pronounce`]. The aligner does not depend on that model: any
//! source of log posteriors at a fixed frame rate works (the tests build them from phone
//! labels).
//!
//! # The model
//! A left-to-right hidden Markov model built from the words ([`graph`]), decoded by Viterbi
//! (Rabiner 1989, "A tutorial on hidden Markov models", eq. 30–35):
//! * every phone of a pronunciation is a chain of `min_phone_frames` states, the last with a
//!   self-loop, so a phone lasts at least that long (3 frames at 100 frames/s by default);
//! * every pronunciation variant of a word is a parallel path between the word's entry and
//!   exit;
//! * between words, and before the first and after the last, a *gap*: nothing, or any
//!   alternation of silence ([`Phone::Sil`], at least `min_silence_frames`) and *garbage* — a
//!   filler state that scores each frame by the best non-silence phone minus
//!   `garbage_penalty_per_frame` (Rose & Paul 1990's "filler" or Bourlard's "on-line garbage"
//!   model), so speech the text does not hold (an ad-lib, a replaced word) is left unmatched
//!   instead of dragging the neighbouring words onto it;
//! * any word may be skipped for `skip_penalty` (a word in the text that is not in the audio).
//!
//! The emission score of phone `q` at frame `t` is the scaled likelihood of the hybrid
//! HMM/network recognisers (Bourlard & Morgan 1994, eq. 7.14): `ln p(x_t | q) ∝ ln P(q | x_t) −
//! ln P(q)`, weighted: `acoustic_scale × (ln P(q | x_t) − prior_weight × ln P(q))`, with the
//! priors from [`PhoneScores::log_priors`] (`prior_weight` 0, the default, uses the posteriors
//! as they are).
//!
//! # Search, memory and cost
//! [`viterbi`]: a beam search over a contiguous window of states (every state within
//! `beam` nats of the frame's best is kept, the window at most `max_window_states` wide), with
//! a checkpointed back-trace: the forward pass keeps only the window bounds of every frame and
//! the scores of every `K`-th frame (`K = √T` clamped to 64–4096); the back-trace recomputes one
//! block of `K` frames at a time from its checkpoint, with one back-pointer byte per state and
//! node of the window. Memory is at most `16·T + 8·(W + 2G)·T/K + (W + 2G)·K` bytes for `T`
//! frames, a window of `W` states and `G` word gaps in it: for a 20-minute file at 100
//! frames/s (`T` = 120 000, `K` = 347) with `W` at its cap of 20 000 states, 2 + 55 + 7 MB; as
//! measured on such a file with the brief's noisy scores (`W` ≤ 151), 1.9 MB of bounds, 0.2 MB
//! of checkpoints and 40 kB of back-pointers. Besides the search: the model, about 48 bytes
//! and four 8-byte scores per state (61 039 states for 3100 words: 4.9 MB), the path (4 bytes a
//! frame) and the scores themselves, `T × 40` f64 (38 MB for 20 minutes at 100 frames/s: the
//! largest item; the caller may drop its own copy once they are built). The work is two
//! forward passes, `O(T·W)`. See
//! [`viterbi::SearchStats`] and the speed run in the tests
//! (`cargo test --release --lib lipsync::align::tests::speed -- --ignored --nocapture`; median
//! thread CPU time of 5 runs, 1182 s of synthetic speech, 3100 words, 61 039 states): 0.15 s,
//! about 8000× real time, with the brief's noisy scores (mean window 68 states) and with
//! scores where the right phone wins only 35 % of frames (window 84); 0.54 s, 2200×, with
//! scores unrelated to the text (window 338, peak 1074, 49 words skipped).
//!
//! # Output
//! An [`Alignment`]: every word of the transcript in order, with its span, a confidence and
//! whether it was skipped; and phone spans covering the file (silence as [`Phone::Sil`],
//! unmatched speech as the phones a free decode finds there, with no word). [`mapping`] turns
//! the phone spans into the thirteen-class script and into mouth-shape costs for the shape
//! decoder.

pub(crate) mod graph;
pub(crate) mod mapping;
pub(crate) mod viterbi;

#[cfg(test)]
pub(crate) mod testdata;
#[cfg(test)]
mod tests;

use crate::error::{Error, Result};
use crate::lipsync::decode::{CostMatrix, ViterbiSettings};
use crate::lipsync::transcript::{Phone, Transcript};

use graph::{Graph, StateKind};

/// Number of phone labels of a score row: the 39 ARPAbet phones and silence, in
/// [`Phone::ALL`] order.
pub(crate) const PHONES: usize = 40;

/// Log posteriors below this (natural log) are raised to it, so a model's zero probability
/// (`−∞`) stays a finite, very large cost and no path is ever impossible for the numbers alone.
pub(crate) const LOG_FLOOR: f64 = -30.0;

/// Per-frame phone scores: `frames × 40` natural-log posteriors `ln P(phone | frame)`, columns
/// in [`Phone::ALL`] order, frame `t` covering `[t / frame_rate_hz, (t + 1) / frame_rate_hz)`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PhoneScores {
    /// Frames per second of the scores (100 for a 10 ms hop).
    pub(crate) frame_rate_hz: f64,
    /// `frames × 40` log posteriors, row by row. Values need not be normalised; `−∞` is
    /// allowed (raised to [`LOG_FLOOR`]), NaN and `+∞` are not.
    pub(crate) log_posteriors: Vec<f64>,
    /// The model's log prior of each phone (natural log, [`Phone::ALL`] order), for the
    /// scaled likelihoods (`prior_weight` in [`AlignConfig`]); `None`: no division.
    pub(crate) log_priors: Option<[f64; PHONES]>,
    /// Where the last frame ends, seconds (the file's duration; the last span is stretched or
    /// cut to it). Defaults to `frames / frame_rate_hz`.
    pub(crate) duration_s: f64,
}

impl PhoneScores {
    /// Scores from a `frames × 40` row-major matrix of natural-log posteriors.
    pub(crate) fn new(frame_rate_hz: f64, log_posteriors: Vec<f64>) -> Result<Self> {
        if !(frame_rate_hz.is_finite() && (1.0..=1000.0).contains(&frame_rate_hz)) {
            return Err(Error::invalid(
                "score frame rate",
                frame_rate_hz,
                "expected 1-1000 frames per second",
            ));
        }
        if log_posteriors.len() % PHONES != 0 {
            return Err(Error::invalid(
                "phone score matrix length",
                log_posteriors.len(),
                format!("expected a multiple of {PHONES} (frames × phones)"),
            ));
        }
        let frames = log_posteriors.len() / PHONES;
        Ok(PhoneScores {
            frame_rate_hz,
            log_posteriors,
            log_priors: None,
            duration_s: frames as f64 / frame_rate_hz,
        })
    }

    /// Number of frames.
    pub(crate) fn frames(&self) -> usize {
        self.log_posteriors.len() / PHONES
    }

    /// Temperature scaling (Guo et al. 2017, "On calibration of modern neural networks"):
    /// every row becomes `ln softmax(ln P / temperature)`, the posteriors of a model whose
    /// confidence is divided by `temperature` (> 1: flatter). The winner of each frame is
    /// unchanged; rows stay normalised; `−∞` stays `−∞`. A row with no finite value is left
    /// as it is.
    pub(crate) fn temper(&mut self, temperature: f64) -> Result<()> {
        if !(temperature.is_finite() && (0.05..=20.0).contains(&temperature)) {
            return Err(Error::invalid(
                "posterior temperature",
                temperature,
                "expected 0.05-20",
            ));
        }
        for row in self.log_posteriors.chunks_exact_mut(PHONES) {
            let top = row.iter().copied().fold(f64::NEG_INFINITY, f64::max) / temperature;
            if !top.is_finite() {
                continue;
            }
            let sum: f64 = row.iter().map(|v| (v / temperature - top).exp()).sum();
            let log_norm = top + sum.ln();
            for v in row.iter_mut() {
                *v = *v / temperature - log_norm;
            }
        }
        Ok(())
    }

    /// Scores from a model whose output columns are in its own order — the network of issue 10
    /// writes silence first, then ARPAbet alphabetically, where [`Phone::ALL`] puts silence
    /// last. `columns[j]` names column `j` of `rows` (ARPAbet, stress digits ignored; `sil`,
    /// `sp` or `pau` for silence; [`Phone::from_arpabet`]) and must name each of the 40 phones
    /// once. `rows`: `frames × 40` natural-log posteriors, as the network gives them (f32).
    /// `prior_shares`: the share of each phone among the model's training frames, in the same
    /// column order (e.g. the network's `phone_prior`), stored as natural-log priors for
    /// [`AlignConfig::prior_weight`]; shares are renormalised to sum to one, and a share of 0
    /// (a phone never seen in training) is raised to 1e-12 so its log stays finite.
    pub(crate) fn from_columns(
        frame_rate_hz: f64,
        columns: &[&str],
        rows: &[f32],
        prior_shares: Option<&[f64]>,
    ) -> Result<Self> {
        if columns.len() != PHONES {
            return Err(Error::invalid(
                "phone score columns",
                columns.len(),
                format!("expected the {PHONES} phones"),
            ));
        }
        // target[j]: the column of Phone::ALL that model column j fills.
        let mut target = [0usize; PHONES];
        let mut seen = [false; PHONES];
        for (j, name) in columns.iter().enumerate() {
            let Some(phone) = Phone::from_arpabet(name) else {
                return Err(Error::invalid(
                    "phone score column",
                    name,
                    format!("column {j}: expected an ARPAbet phone or sil"),
                ));
            };
            if std::mem::replace(&mut seen[phone.index()], true) {
                return Err(Error::invalid(
                    "phone score column",
                    name,
                    format!("column {j}: {phone} is named twice"),
                ));
            }
            target[j] = phone.index();
        }
        if rows.len() % PHONES != 0 {
            return Err(Error::invalid(
                "phone score matrix length",
                rows.len(),
                format!("expected a multiple of {PHONES} (frames × phones)"),
            ));
        }
        let mut log_posteriors = vec![0.0; rows.len()];
        for (out, row) in log_posteriors
            .chunks_exact_mut(PHONES)
            .zip(rows.chunks_exact(PHONES))
        {
            for (j, &v) in row.iter().enumerate() {
                out[target[j]] = f64::from(v);
            }
        }
        let mut scores = PhoneScores::new(frame_rate_hz, log_posteriors)?;
        if let Some(shares) = prior_shares {
            let total: f64 = shares.iter().sum();
            if shares.len() != PHONES
                || !(total.is_finite() && total > 0.0)
                || shares.iter().any(|v| !(v.is_finite() && *v >= 0.0))
            {
                return Err(Error::invalid(
                    "phone priors",
                    format!("{} values summing to {total}", shares.len()),
                    format!("expected {PHONES} non-negative shares with a positive sum"),
                ));
            }
            let mut log_priors = [0.0; PHONES];
            for (j, &v) in shares.iter().enumerate() {
                log_priors[target[j]] = (v / total).max(1e-12).ln();
            }
            scores.log_priors = Some(log_priors);
        }
        Ok(scores)
    }

    /// The 40 log posteriors of frame `t`.
    pub(crate) fn row(&self, t: usize) -> &[f64] {
        &self.log_posteriors[t * PHONES..(t + 1) * PHONES]
    }

    /// Checks the values: finite or `−∞`, the priors finite, the duration within two frames of
    /// the frames' span.
    fn validate(&self) -> Result<()> {
        if let Some(i) = self
            .log_posteriors
            .iter()
            .position(|v| v.is_nan() || *v == f64::INFINITY)
        {
            return Err(Error::invalid(
                "phone score",
                self.log_posteriors[i],
                format!(
                    "frame {} phone {}: expected a log probability (finite or -inf)",
                    i / PHONES,
                    Phone::ALL[i % PHONES]
                ),
            ));
        }
        if let Some(p) = &self.log_priors {
            if let Some(i) = p.iter().position(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    "phone log prior",
                    p[i],
                    format!("phone {}: expected a finite log probability", Phone::ALL[i]),
                ));
            }
        }
        let span_s = self.frames() as f64 / self.frame_rate_hz;
        let frame_s = 1.0 / self.frame_rate_hz;
        if !(self.duration_s.is_finite()
            && self.duration_s > span_s - frame_s
            && self.duration_s <= span_s + 2.0 * frame_s)
        {
            return Err(Error::invalid(
                "scored duration",
                format!("{} s", self.duration_s),
                format!(
                    "the {} frames span {span_s:.3} s: expected a duration within the last frame or two frames after it",
                    self.frames()
                ),
            ));
        }
        Ok(())
    }
}

/// Settings of the aligner. Durations are in seconds and become frames at the score rate
/// (at least one); penalties are in nats of the (scaled) log-probability scores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AlignConfig {
    /// Shortest phone, seconds (0.03: three frames at 100 frames/s, the topology of the
    /// usual three-state phone HMMs).
    pub(crate) min_phone_s: f64,
    /// Shortest pause between words, seconds.
    pub(crate) min_silence_s: f64,
    /// Shortest stretch of unmatched speech, seconds.
    pub(crate) min_garbage_s: f64,
    /// Weight of the log posteriors in the emission scores.
    pub(crate) acoustic_scale: f64,
    /// Share of the log prior divided out of the posteriors (0: none, 1: scaled likelihoods).
    pub(crate) prior_weight: f64,
    /// Cost of entering a pause (between words or at the ends).
    pub(crate) pause_penalty: f64,
    /// Cost of entering unmatched speech.
    pub(crate) garbage_entry_penalty: f64,
    /// Cost per frame of unmatched speech on top of the best phone's score.
    pub(crate) garbage_penalty_per_frame: f64,
    /// Cost of skipping a word of the text.
    pub(crate) skip_penalty: f64,
    /// Beam: states this many nats worse than the frame's best are dropped.
    pub(crate) beam: f64,
    /// Widest window of states kept per frame.
    pub(crate) max_window_states: usize,
    /// Frames per checkpoint of the back-trace; `None`: `√frames` clamped to 64–4096.
    pub(crate) checkpoint_frames: Option<usize>,
    /// Pronunciations per word offered (the dictionary's order; more are dropped).
    pub(crate) max_variants: usize,
    /// Words below this confidence are flagged `low_confidence`.
    pub(crate) low_confidence_below: f64,
    /// Switching cost of the free phone decode of unmatched speech, nats.
    pub(crate) free_switch_penalty: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        AlignConfig {
            min_phone_s: 0.03,
            min_silence_s: 0.03,
            min_garbage_s: 0.05,
            acoustic_scale: 1.0,
            prior_weight: 0.0,
            pause_penalty: 2.0,
            garbage_entry_penalty: 5.0,
            garbage_penalty_per_frame: 2.0,
            skip_penalty: 20.0,
            beam: 60.0,
            max_window_states: 20_000,
            checkpoint_frames: None,
            max_variants: 16,
            low_confidence_below: 0.4,
            free_switch_penalty: 2.0,
        }
    }
}

impl AlignConfig {
    /// Checks every field.
    pub(crate) fn validate(&self) -> Result<()> {
        let durations = [
            ("minimum phone duration", self.min_phone_s),
            ("minimum silence duration", self.min_silence_s),
            ("minimum garbage duration", self.min_garbage_s),
        ];
        for (name, v) in durations {
            if !(v.is_finite() && (0.0..=0.5).contains(&v)) {
                return Err(Error::invalid(name, v, "expected 0-0.5 s"));
            }
        }
        let weights = [
            ("acoustic scale", self.acoustic_scale, 1e-3, 100.0),
            ("prior weight", self.prior_weight, 0.0, 1.0),
            ("pause penalty", self.pause_penalty, 0.0, 1e4),
            (
                "garbage entry penalty",
                self.garbage_entry_penalty,
                0.0,
                1e4,
            ),
            ("garbage penalty", self.garbage_penalty_per_frame, 0.0, 1e3),
            ("skip penalty", self.skip_penalty, 0.0, 1e5),
            ("beam", self.beam, 1e-3, 1e7),
            (
                "low-confidence threshold",
                self.low_confidence_below,
                0.0,
                1.0,
            ),
            ("free switch penalty", self.free_switch_penalty, 0.0, 1e4),
        ];
        for (name, v, lo, hi) in weights {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Error::invalid(name, v, format!("expected {lo}-{hi}")));
            }
        }
        if !(16..=10_000_000).contains(&self.max_window_states) {
            return Err(Error::invalid(
                "search window",
                self.max_window_states,
                "expected 16-10000000 states",
            ));
        }
        if let Some(k) = self.checkpoint_frames {
            if k == 0 {
                return Err(Error::invalid(
                    "checkpoint interval",
                    k,
                    "expected at least one frame",
                ));
            }
        }
        if !(1..=255).contains(&self.max_variants) {
            return Err(Error::invalid(
                "pronunciations per word",
                self.max_variants,
                "expected 1-255",
            ));
        }
        Ok(())
    }

    /// A duration in frames at `rate` (at least one).
    fn frames(seconds: f64, rate: f64) -> usize {
        ((seconds * rate).round() as usize).max(1)
    }
}

/// One word of the transcript, placed.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AlignedWord {
    /// Start, seconds (for a skipped word, where it would have been: start = end).
    pub(crate) start_s: f64,
    /// End, seconds.
    pub(crate) end_s: f64,
    /// The word as the transcript spells it ([`crate::lipsync::transcript::Word::text`]).
    pub(crate) word: String,
    /// The pronunciation used (index into the word's pronunciations; `None` when skipped).
    pub(crate) variant: Option<usize>,
    /// 0–1: `exp` of the mean, over the word's frames, of the aligned phone's log posterior
    /// minus the best phone's (1: every frame's best phone is the aligned one; 0.37: one nat
    /// worse on average). 0 for a skipped word.
    pub(crate) confidence: f64,
    /// Confidence below [`AlignConfig::low_confidence_below`] (always for a skipped word).
    pub(crate) low_confidence: bool,
    /// The word was not found in the audio.
    pub(crate) skipped: bool,
}

/// A phone span of the alignment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AlignedPhone {
    /// Start, seconds.
    pub(crate) start_s: f64,
    /// End, seconds.
    pub(crate) end_s: f64,
    /// The phone ([`Phone::Sil`] for a pause).
    pub(crate) phone: Phone,
    /// Index of its word in [`Alignment::words`]; `None` for silence and for unmatched speech
    /// (a non-silence phone with no word: speech the text does not hold).
    pub(crate) word: Option<usize>,
}

/// The alignment of a transcript to a file.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Alignment {
    /// Every word of the transcript, in order.
    pub(crate) words: Vec<AlignedWord>,
    /// Contiguous phone spans from 0 to the file's end.
    pub(crate) phones: Vec<AlignedPhone>,
    /// The transcript's notes, then the aligner's (words skipped, text too long, speech
    /// unmatched).
    pub(crate) notes: Vec<String>,
    /// Cost of the best path, nats.
    pub(crate) cost: f64,
    /// What the search used.
    pub(crate) stats: viterbi::SearchStats,
}

/// The emission costs of one frame: `−acoustic_scale × (ln P(q | x) − prior_weight × ln P(q))`
/// for the 40 phones (log posteriors floored at [`LOG_FLOOR`]), then the garbage state's: the
/// best non-silence phone's cost plus the per-frame garbage penalty.
pub(crate) struct Emissions<'a> {
    scores: &'a PhoneScores,
    scale: f64,
    prior: [f64; PHONES],
    garbage_penalty: f64,
}

/// Column of the garbage state in an emission row.
pub(crate) const GARBAGE: usize = PHONES;

impl<'a> Emissions<'a> {
    fn new(scores: &'a PhoneScores, config: &AlignConfig) -> Self {
        let mut prior = [0.0; PHONES];
        if let Some(p) = &scores.log_priors {
            for (o, v) in prior.iter_mut().zip(p) {
                *o = config.prior_weight * v;
            }
        }
        Emissions {
            scores,
            scale: config.acoustic_scale,
            prior,
            garbage_penalty: config.garbage_penalty_per_frame,
        }
    }

    /// Writes frame `t`'s 41 costs into `out`.
    pub(crate) fn row_into(&self, t: usize, out: &mut [f64; PHONES + 1]) {
        let row = self.scores.row(t);
        let mut best = f64::INFINITY;
        for q in 0..PHONES {
            let c = -self.scale * (row[q].max(LOG_FLOOR) - self.prior[q]);
            out[q] = c;
            if q != Phone::Sil.index() && c < best {
                best = c;
            }
        }
        out[GARBAGE] = best + self.garbage_penalty;
    }

    /// Number of frames.
    pub(crate) fn frames(&self) -> usize {
        self.scores.frames()
    }
}

/// Aligns `transcript` to `scores`.
///
/// Errors: invalid settings or scores, no frames, a transcript with no words (the caller
/// lip-syncs without text instead), or audio shorter than the shortest pause. A transcript too
/// long for the audio is not an error: the words that do not fit are skipped, with a note.
pub(crate) fn align(
    scores: &PhoneScores,
    transcript: &Transcript,
    config: &AlignConfig,
) -> Result<Alignment> {
    config.validate()?;
    scores.validate()?;
    let frames = scores.frames();
    if frames == 0 {
        return Err(Error::invalid(
            "phone scores",
            "0 frames",
            "expected at least one frame of audio to align to",
        ));
    }
    if transcript.words.is_empty() {
        return Err(Error::invalid(
            "transcript",
            "no words",
            "expected a text with at least one readable word (lip-sync without the text instead)",
        ));
    }
    let rate = scores.frame_rate_hz;
    let durations = graph::Durations {
        phone: AlignConfig::frames(config.min_phone_s, rate),
        silence: AlignConfig::frames(config.min_silence_s, rate),
        garbage: AlignConfig::frames(config.min_garbage_s, rate),
    };
    if frames < durations.silence.min(durations.garbage) {
        return Err(Error::invalid(
            "phone scores",
            format!("{frames} frames"),
            format!(
                "expected at least {} frames (the shortest pause) to align a text to",
                durations.silence.min(durations.garbage)
            ),
        ));
    }
    let graph = Graph::build(transcript, &durations, config);
    let emissions = Emissions::new(scores, config);
    // The beam may, rarely, drop every state that could still end the text in time (the
    // shortest files, or a last word mid-phone): then search again with a wider beam, then
    // with none.
    let mut settings = viterbi::SearchSettings::from(config);
    let path = loop {
        match viterbi::search(&graph, &emissions, &settings) {
            Ok(path) => break path,
            Err(_) if settings.beam < viterbi::UNBOUNDED_BEAM => {
                settings.beam = if settings.beam < 1e4 {
                    settings.beam * 10.0
                } else {
                    viterbi::UNBOUNDED_BEAM
                };
                settings.max_window = usize::MAX;
            }
            Err(e) => return Err(e),
        }
    };
    Ok(assemble(
        scores, transcript, config, &graph, &path, &durations,
    ))
}

/// Word and phone spans from the best path.
fn assemble(
    scores: &PhoneScores,
    transcript: &Transcript,
    config: &AlignConfig,
    graph: &Graph,
    path: &viterbi::Path,
    durations: &graph::Durations,
) -> Alignment {
    let rate = scores.frame_rate_hz;
    let frames = scores.frames();
    let time = |t: usize| {
        if t >= frames {
            scores.duration_s
        } else {
            t as f64 / rate
        }
    };
    // Runs of frames in one phone of one word, one pause or one stretch of garbage.
    let mut runs: Vec<(usize, usize, StateKind)> = Vec::new();
    for (t, &s) in path.states.iter().enumerate() {
        let kind = graph.kind(s);
        match runs.last_mut() {
            Some(last) if last.2 == kind => last.1 = t + 1,
            _ => runs.push((t, t + 1, kind)),
        }
    }
    let n_words = transcript.words.len();
    let mut words: Vec<AlignedWord> = transcript
        .words
        .iter()
        .map(|w| AlignedWord {
            start_s: 0.0,
            end_s: 0.0,
            word: w.text.clone(),
            variant: None,
            confidence: 0.0,
            low_confidence: true,
            skipped: true,
        })
        .collect();
    let mut first_frame = vec![usize::MAX; n_words];
    let mut last_frame = vec![0usize; n_words];
    let mut margin_sum = vec![0.0f64; n_words];
    let mut phones: Vec<AlignedPhone> = Vec::with_capacity(runs.len());
    let mut unmatched_frames = 0usize;
    let free = ViterbiSettings {
        switch_cost: config.free_switch_penalty,
        min_frames: durations.phone,
    };
    for &(t0, t1, kind) in &runs {
        match kind {
            StateKind::Phone {
                word,
                variant,
                position,
            } => {
                let w = word as usize;
                let phone = transcript.words[w].pronunciations[variant as usize][position as usize];
                first_frame[w] = first_frame[w].min(t0);
                last_frame[w] = last_frame[w].max(t1);
                words[w].variant = Some(variant as usize);
                for t in t0..t1 {
                    margin_sum[w] += log_margin(scores.row(t), phone);
                }
                phones.push(AlignedPhone {
                    start_s: time(t0),
                    end_s: time(t1),
                    phone,
                    word: Some(w),
                });
            }
            StateKind::Silence { .. } => phones.push(AlignedPhone {
                start_s: time(t0),
                end_s: time(t1),
                phone: Phone::Sil,
                word: None,
            }),
            StateKind::Garbage { .. } => {
                unmatched_frames += t1 - t0;
                for (a, b, phone) in free_decode(scores, t0, t1, &free) {
                    phones.push(AlignedPhone {
                        start_s: time(a),
                        end_s: time(b),
                        phone,
                        word: None,
                    });
                }
            }
        }
    }
    // Spans of no word that meet across a skipped word (the pause of one gap and the next,
    // or the same free-decoded phone at the end of one garbage run and the start of the
    // next) become one.
    let mut merged: Vec<AlignedPhone> = Vec::with_capacity(phones.len());
    for p in phones {
        match merged.last_mut() {
            Some(last) if last.phone == p.phone && last.word == p.word && p.word.is_none() => {
                last.end_s = p.end_s;
            }
            _ => merged.push(p),
        }
    }
    for (w, word) in words.iter_mut().enumerate() {
        if first_frame[w] == usize::MAX {
            continue;
        }
        let n = (last_frame[w] - first_frame[w]) as f64;
        word.start_s = time(first_frame[w]);
        word.end_s = time(last_frame[w]);
        word.skipped = false;
        word.confidence = (margin_sum[w] / n).exp().clamp(0.0, 1.0);
        word.low_confidence = word.confidence < config.low_confidence_below;
    }
    // Skipped words sit where the path passed them.
    for &(w, tau) in &path.skips {
        let t = time(tau);
        words[w].start_s = t;
        words[w].end_s = t;
    }
    let mut notes = transcript.notes.clone();
    let skipped = words.iter().filter(|w| w.skipped).count();
    let needed = graph.min_frames_of_words();
    if needed > frames {
        notes.push(format!(
            "the text needs at least {:.2} s ({} phones at {:.0} ms each) but the audio is {:.2} s: words that did not fit were skipped",
            needed as f64 / rate,
            graph.phones_of_shortest_words(),
            1000.0 * durations.phone as f64 / rate,
            scores.duration_s
        ));
    }
    if skipped > 0 {
        notes.push(format!(
            "{skipped} of {n_words} words were not found in the audio and were skipped"
        ));
    }
    if unmatched_frames > 0 {
        notes.push(format!(
            "{:.2} s of speech matched no word of the text",
            unmatched_frames as f64 / rate
        ));
    }
    Alignment {
        words,
        phones: merged,
        notes,
        cost: path.cost,
        stats: path.stats,
    }
}

/// `ln P(phone | x) − max_q ln P(q | x)` of one frame (≤ 0), posteriors floored.
fn log_margin(row: &[f64], phone: Phone) -> f64 {
    let best = row.iter().fold(LOG_FLOOR, |m, v| m.max(*v));
    row[phone.index()].max(LOG_FLOOR) - best
}

/// The best non-silence phone sequence over frames `t0..t1` ([`crate::lipsync::decode::viterbi`]
/// over `−ln P`, with a switching cost and the phone minimum), as `(start, end, phone)` frame
/// runs. Long stretches are decoded in blocks of 3000 frames to bound its memory.
fn free_decode(
    scores: &PhoneScores,
    t0: usize,
    t1: usize,
    settings: &ViterbiSettings,
) -> Vec<(usize, usize, Phone)> {
    const BLOCK: usize = 3000;
    let labels = PHONES - 1; // no silence: Phone::Sil is the last
    let mut out: Vec<(usize, usize, Phone)> = Vec::new();
    let mut a = t0;
    while a < t1 {
        let b = (a + BLOCK).min(t1);
        let mut costs = CostMatrix::zeros(b - a, labels);
        for t in a..b {
            let row = scores.row(t);
            for (o, v) in costs.row_mut(t - a).iter_mut().zip(row) {
                *o = -v.max(LOG_FLOOR);
            }
        }
        let path = crate::lipsync::decode::viterbi(&costs, settings);
        for (i, &label) in path.iter().enumerate() {
            let phone = Phone::ALL[label];
            match out.last_mut() {
                Some(last) if last.2 == phone && last.1 == a + i => last.1 = a + i + 1,
                _ => out.push((a + i, a + i + 1, phone)),
            }
        }
        a = b;
    }
    out
}
