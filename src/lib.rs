#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod analysis;
pub mod audio;
pub mod error;
pub mod lipsync;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "plot")]
pub mod preview;
pub mod synth;
mod tail;

pub use analysis::{Analysis, AnalysisConfig, Analyzer, Frame, WindowKind};
pub use audio::{Audio, read_audio};
pub use error::{Error, Result};
pub use synth::{SynthConfig, Synthesizer};

#[cfg(test)]
pub(crate) mod test_support {
    use proptest::test_runner::{Config, RngSeed};

    /// Settings for the crate's property tests: `cases` cases drawn from a fixed seed, so a
    /// failure reproduces on every run and in CI. `PROPTEST_RNG_SEED=<n>` and `PROPTEST_CASES=<n>`
    /// explore further (`PROPTEST_RNG_SEED=$RANDOM PROPTEST_CASES=5000 cargo test --release`).
    pub fn proptest_config(cases: u32) -> Config {
        let mut config = Config::default();
        if std::env::var_os("PROPTEST_CASES").is_none() {
            config.cases = cases;
        }
        if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
            config.rng_seed = RngSeed::Fixed(0x006c_7076_6f78);
        }
        config
    }
}
