//! Voicing and F0 from the LPC residual.
//!
//! The voicing measure is the normalized error of predicting the residual from one pitch
//! period earlier: the residual is low-passed at 500 Hz, windowed, and its autocorrelation
//! r(τ) is divided by that of the window, r_w(τ) (Boersma 1993, "Accurate short-term analysis
//! of the fundamental frequency"). With ρ = max over lags 2.5–13 ms of
//! (r(τ)/r(0)) / (r_w(τ)/r_w(0)), the error is 1 − ρ: near 0 for a periodic residual, near 1 for
//! noise. This is the "normalized error" lpvox compares with the paper's 0.3 threshold.
//!
//! F0 is picked among the peaks of ρ by a Viterbi path over each voiced run with Praat's
//! octave cost (prefer the higher of near-equal peaks) and octave-jump cost (prefer smooth
//! tracks), which removes the octave errors a per-frame maximum makes.
//!
//! The pieces, in the order a frame passes them: [`lowpass`] (the residual low-passed and
//! decimated, a block at a time), [`period`] (the window-corrected autocorrelation of each frame
//! and its peaks), [`voicing`] (the voiced/unvoiced path) and [`f0`] (the F0 path over each voiced
//! run). Each later piece decides a frame as soon as every surviving path agrees on it.

mod f0;
mod lowpass;
mod period;
mod voicing;

pub use f0::F0Path;
#[cfg(test)]
pub use f0::track_f0;
pub use lowpass::PrepareStream;
pub use period::PitchTracker;
#[cfg(test)]
pub use voicing::decide_voicing;
pub use voicing::{MAX_UNDECIDED_FRAMES, VoicingPath};

/// The low-pass corner applied to the residual before the pitch search (part of the
/// voicing measure's definition: the best threshold moves with it).
pub const VOICING_LOWPASS_HZ: f64 = 500.0;
/// The rate the low-passed residual is decimated to (at least), to make the lag search cheap.
pub(crate) const DECIMATED_RATE_HZ: f64 = 4000.0;
/// Most peaks kept per frame for the F0 path.
pub(crate) const MAX_CANDIDATES: usize = 6;
/// Octave cost: bonus per octave up, so near-equal peaks resolve to the higher F0. Praat uses
/// 0.01 on the full-band signal; on the 500 Hz low-passed residual the subharmonic peak is
/// stronger, and 0.05 halves the gross F0 errors against Praat on the shared speech (386 → 197
/// frames of 14 000, mostly octave-down errors on the two female VCTK speakers).
pub(crate) const OCTAVE_COST: f64 = 0.05;
/// Praat's octave-jump cost per octave between frames 10 ms apart.
pub(crate) const OCTAVE_JUMP_COST: f64 = 0.35;
/// Cost of switching between voiced and unvoiced in [`decide_voicing`], in units of voicing
/// error: measured on the shared speech, 0.1 adds about 1.5 points of agreement with Praat.
pub const VOICING_SWITCH_COST: f64 = 0.1;

/// One peak of the window-corrected autocorrelation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PitchCandidate {
    /// Candidate F0 in Hz.
    pub f0_hz: f64,
    /// Window-corrected normalized autocorrelation at that lag (≈ 1 for a periodic residual).
    pub strength: f64,
}

/// Per-frame result of the pitch search.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FramePitch {
    /// 1 − ρ, clamped to [0, 1]; 1 for a silent frame.
    pub voicing_error: f64,
    /// Peaks of ρ, strongest first.
    pub candidates: Vec<PitchCandidate>,
}
