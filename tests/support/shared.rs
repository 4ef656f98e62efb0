//! Where the integration tests find `../shared` (the shared speech set and the golden Rhubarb
//! files), and what they do when it is not there.
//!
//! On a fresh clone without `../shared` a test that needs it prints one line saying it was
//! skipped and why, and passes. `.ci/run` sets `LPVOX_REQUIRE_SHARED=1`: there a missing set
//! fails the test instead, so CI runs every test.
// Each test crate uses some of these, not all.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

/// The variable that makes a missing shared set a failure rather than a skip.
pub const REQUIRE: &str = "LPVOX_REQUIRE_SHARED";

/// `../shared`, or `$LPVOX_SHARED_DIR`.
fn shared_root() -> PathBuf {
    std::env::var_os("LPVOX_SHARED_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"))
}

fn found(dir: PathBuf, what: &str, variable: &str, test: &str) -> Option<PathBuf> {
    if dir.is_dir() {
        return Some(dir);
    }
    let required = std::env::var_os(REQUIRE).is_some_and(|v| !v.is_empty() && v != "0");
    assert!(
        !required,
        "{test}: {what} is needed at {} ({REQUIRE} is set; set {variable} if it lives elsewhere)",
        dir.display()
    );
    // Straight to the stream, past the test harness's capture, so a plain `cargo test` shows it.
    let line = format!(
        "skipped {test}: {what} not found at {} (set {variable}; {REQUIRE}=1 makes this a failure)\n",
        dir.display()
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
    None
}

/// The shared speech set (`../shared/data/speech` or `$LPVOX_SPEECH_DIR`), or `None` after
/// printing that `test` was skipped.
pub fn speech_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("LPVOX_SPEECH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| shared_root().join("data/speech"));
    found(dir, "the shared speech set", "LPVOX_SPEECH_DIR", test)
}

/// The golden Rhubarb files (`../shared/formats/rhubarb`), or `None` after printing that `test`
/// was skipped.
pub fn rhubarb_dir(test: &str) -> Option<PathBuf> {
    found(
        shared_root().join("formats/rhubarb"),
        "the golden Rhubarb files",
        "LPVOX_SHARED_DIR",
        test,
    )
}
