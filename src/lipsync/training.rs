//! Making and measuring reference sets: what `lpvox train`, `lpvox eval` and `lpvox calibrate`
//! are built from.
//!
//! An embedder who only lip-syncs needs none of this (see [`crate::lipsync`]); it is for
//! training a network on labelled speech ([`train`] over [`PreparedUtterance`]s read by
//! [`read_labelled`]), adapting one to a speaker ([`adapt_network`], [`calibrate_network`]) and
//! scoring the result the way `../shared/tools/eval_lipsync.py` does ([`EvalReport`]).

pub use super::augment::AugmentKinds;
pub use super::calibrate::{
    CALIBRATION_WORDS, CalibrationConfig, WordSpan, calibrate, calibrate_network, segment_words,
};
pub use super::data::{PhoneSpan, Utterance, read_labelled};
pub use super::eval::{Closures, EvalReport, SpeakerScores, Tally, seed_summary};
pub use super::nettrain::{HiddenLayer, NetTraining};
pub use super::noise::add_noise;
pub use super::text_eval::{
    LabelledWord, WordBoundaries, read_words_tsv, score_word_boundaries, utterance_text,
};
pub use super::train::{
    Adaptation, PreparedUtterance, TrainingConfig, adapt_network, prepare_all, prepare_augmented,
    to_rounded_json, train,
};
