//! Arbitrary bytes through decode → analysis → lip-sync (every export format) → resynthesis.
//! The first byte selects the file name the decoder sees (its format hint) and the lip-sync
//! classifier and decoder; the rest is the file. The pipeline and its invariants live in the
//! root package's `tests/support/pipeline.rs`, which `tests/fuzz_regressions.rs` replays.

#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../tests/support/pipeline.rs"]
mod pipeline;

fuzz_target!(|data: &[u8]| {
    pipeline::run_fuzz_input(data);
});
