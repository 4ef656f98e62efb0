//! Helpers the command-line tests share: run lpvox, find a bundled sample.
// Each test crate uses some of these, not all.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the lpvox binary with `args`.
pub fn lpvox(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lpvox"))
        .args(args)
        .output()
        .expect("run lpvox")
}

/// The path of a bundled sample.
pub fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("samples")
        .join(name)
}

/// The bytes of a bundled sample.
pub fn sample_bytes(name: &str) -> Vec<u8> {
    std::fs::read(sample(name)).unwrap()
}
