//! The C ABI of the real-time lip-sync (cargo feature `capi`; header `include/lpvox.h`).
//!
//! Build the shared library with
//! `cargo rustc --release --lib --no-default-features --features capi --crate-type cdylib`
//! (`target/release/liblpvox.so`, `.dylib` or `lpvox.dll`). Every entry point catches panics
//! (none crosses the boundary: a panic becomes [`LPVOX_ERR_INTERNAL`]), checks its pointers,
//! and reports failures as a negative code with a message from [`lpvox_last_error`].

use std::cell::RefCell;
use std::ffi::{CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::lipsync::{LiveConfig, LiveLipSync, ReferenceSet};

/// Success.
pub const LPVOX_OK: i32 = 0;
/// `lpvox_live_poll`: no frame is final yet.
pub const LPVOX_NO_FRAME: i32 = 1;
/// A null pointer or an argument out of range.
pub const LPVOX_ERR_ARGUMENT: i32 = -1;
/// Bad audio (a NaN or infinite sample), or a push after finish.
pub const LPVOX_ERR_INPUT: i32 = -2;
/// A bug in lpvox (a caught panic); the stream should be freed.
pub const LPVOX_ERR_INTERNAL: i32 = -3;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(message: &str) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = text);
}

/// Runs `f`, turning a panic into [`LPVOX_ERR_INTERNAL`] with a message.
fn guarded(f: impl FnOnce() -> i32) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(code) => code,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            set_error(&format!("internal error (a bug in lpvox): {what}"));
            LPVOX_ERR_INTERNAL
        }
    }
}

/// One animation frame, as `lpvox_frame` in `include/lpvox.h`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct LpvoxFrame {
    /// Animation frame number.
    pub index: u64,
    /// Its time, seconds (index / fps).
    pub time_s: f64,
    /// The mouth shape, 'A'–'H' or 'X'.
    pub shape: c_char,
    /// Weights of A, B, C, D, E, F, G, H, X: sum to 1.
    pub weights: [f64; 9],
    /// Face-track values, 0–1.
    pub jaw_open: f64,
    /// See `jaw_open`.
    pub lip_width: f64,
    /// See `jaw_open`.
    pub lip_rounding: f64,
    /// See `jaw_open`.
    pub lower_lip_tuck: f64,
    /// See `jaw_open`.
    pub lip_closure: f64,
    /// Seconds of audio pushed when the frame became final.
    pub emitted_at_s: f64,
}

/// An opaque real-time lip-sync stream (`lpvox_live` in C).
pub struct LpvoxLive(LiveLipSync);

/// The message of the last failure on this thread (empty when none): valid until the next
/// lpvox call on the thread.
#[unsafe(no_mangle)]
pub extern "C" fn lpvox_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// A stream over the built-in reference set: look-ahead 0–200 ms, the pushed audio's rate
/// (Hz) and channel count, animation frames per second (12–120). Null on failure (see
/// [`lpvox_last_error`]). Free it with [`lpvox_live_free`].
#[unsafe(no_mangle)]
pub extern "C" fn lpvox_live_create(
    lookahead_ms: f64,
    sample_rate_hz: u32,
    channels: u32,
    fps: f64,
) -> *mut LpvoxLive {
    let mut out = std::ptr::null_mut();
    guarded(|| {
        let Ok(channels) = u16::try_from(channels) else {
            set_error(&format!("invalid channel count {channels}: expected 1-64"));
            return LPVOX_ERR_ARGUMENT;
        };
        let config = LiveConfig {
            lookahead_ms,
            fps,
            sample_rate_hz,
            channels,
            ..LiveConfig::default()
        };
        match LiveLipSync::new(ReferenceSet::builtin(), config) {
            Ok(live) => {
                out = Box::into_raw(Box::new(LpvoxLive(live)));
                LPVOX_OK
            }
            Err(e) => {
                set_error(&e.to_string());
                LPVOX_ERR_ARGUMENT
            }
        }
    });
    out
}

/// Pushes `count` interleaved float samples. [`LPVOX_OK`], or a negative code: a NaN or
/// infinite sample is [`LPVOX_ERR_INPUT`] (the samples before it were taken).
///
/// # Safety
/// `live` is null or a stream from [`lpvox_live_create`] not yet freed; `samples` is null
/// (with `count` 0) or points to `count` readable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn lpvox_live_push(
    live: *mut LpvoxLive,
    samples: *const f32,
    count: usize,
) -> i32 {
    guarded(|| {
        // SAFETY: the caller passes a live stream or null.
        let Some(live) = (unsafe { live.as_mut() }) else {
            set_error("lpvox_live_push: the stream is null");
            return LPVOX_ERR_ARGUMENT;
        };
        let block: &[f32] = if count == 0 {
            &[]
        } else if samples.is_null() {
            set_error("lpvox_live_push: samples is null");
            return LPVOX_ERR_ARGUMENT;
        } else {
            // SAFETY: the caller guarantees `count` readable floats at `samples`.
            unsafe { std::slice::from_raw_parts(samples, count) }
        };
        match live.0.push(block) {
            Ok(()) => LPVOX_OK,
            Err(e) => {
                set_error(&e.to_string());
                LPVOX_ERR_INPUT
            }
        }
    })
}

/// Ends the stream: the remaining frames become final (poll them). [`LPVOX_OK`] or negative.
///
/// # Safety
/// As [`lpvox_live_push`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn lpvox_live_finish(live: *mut LpvoxLive) -> i32 {
    guarded(|| {
        // SAFETY: the caller passes a live stream or null.
        let Some(live) = (unsafe { live.as_mut() }) else {
            set_error("lpvox_live_finish: the stream is null");
            return LPVOX_ERR_ARGUMENT;
        };
        match live.0.finish() {
            Ok(()) => LPVOX_OK,
            Err(e) => {
                set_error(&e.to_string());
                LPVOX_ERR_INPUT
            }
        }
    })
}

/// Writes the next final frame into `*frame`: [`LPVOX_OK`], [`LPVOX_NO_FRAME`] when there is
/// none yet, or a negative code.
///
/// # Safety
/// `live` as [`lpvox_live_push`]; `frame` is null or points to a writable `lpvox_frame`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn lpvox_live_poll(live: *mut LpvoxLive, frame: *mut LpvoxFrame) -> i32 {
    guarded(|| {
        // SAFETY: the caller passes a live stream or null, and a frame to write or null.
        let (Some(live), Some(out)) = (unsafe { live.as_mut() }, unsafe { frame.as_mut() }) else {
            set_error("lpvox_live_poll: the stream or the frame is null");
            return LPVOX_ERR_ARGUMENT;
        };
        let Some(f) = live.0.poll() else {
            return LPVOX_NO_FRAME;
        };
        *out = LpvoxFrame {
            index: f.index as u64,
            time_s: f.time_s,
            shape: f.shape.letter() as c_char,
            weights: f.weights,
            jaw_open: f.pose.jaw_open,
            lip_width: f.pose.lip_width,
            lip_rounding: f.pose.lip_rounding,
            lower_lip_tuck: f.pose.lower_lip_tuck,
            lip_closure: f.pose.lip_closure,
            emitted_at_s: f.emitted_at_s,
        };
        LPVOX_OK
    })
}

/// Frees a stream (null is ignored).
///
/// # Safety
/// `live` is null or a stream from [`lpvox_live_create`], not used again.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn lpvox_live_free(live: *mut LpvoxLive) {
    guarded(|| {
        if !live.is_null() {
            // SAFETY: made by `Box::into_raw` in `lpvox_live_create`, freed once.
            drop(unsafe { Box::from_raw(live) });
        }
        LPVOX_OK
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn last_error() -> String {
        // SAFETY: a NUL-terminated string owned by this thread.
        unsafe { std::ffi::CStr::from_ptr(lpvox_last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn the_c_entry_points_stream_frames_and_report_errors_as_codes() {
        assert!(lpvox_live_create(500.0, 16_000, 1, 30.0).is_null());
        assert!(last_error().contains("look-ahead"), "{}", last_error());
        assert!(lpvox_live_create(80.0, 16_000, 100_000, 30.0).is_null());
        let live = lpvox_live_create(80.0, 16_000, 1, 30.0);
        assert!(!live.is_null());
        let tone: Vec<f32> = (0..16_000).map(|i| 0.3 * (i as f32 * 0.08).sin()).collect();
        let mut frame = LpvoxFrame::default();
        let mut frames = 0;
        // SAFETY: a live stream, valid pointers and lengths.
        unsafe {
            for block in tone.chunks(160) {
                assert_eq!(lpvox_live_push(live, block.as_ptr(), block.len()), LPVOX_OK);
                while lpvox_live_poll(live, &mut frame) == LPVOX_OK {
                    let sum: f64 = frame.weights.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-9);
                    assert!(b"ABCDEFGHX".contains(&(frame.shape as u8)));
                    frames += 1;
                }
            }
            let nan = [f32::NAN];
            assert_eq!(lpvox_live_push(live, nan.as_ptr(), 1), LPVOX_ERR_INPUT);
            assert!(last_error().contains("NaN"));
            assert_eq!(
                lpvox_live_push(live, std::ptr::null(), 5),
                LPVOX_ERR_ARGUMENT
            );
            assert_eq!(
                lpvox_live_push(std::ptr::null_mut(), nan.as_ptr(), 1),
                LPVOX_ERR_ARGUMENT
            );
            assert_eq!(
                lpvox_live_poll(live, std::ptr::null_mut()),
                LPVOX_ERR_ARGUMENT
            );
            assert_eq!(lpvox_live_finish(live), LPVOX_OK);
            while lpvox_live_poll(live, &mut frame) == LPVOX_OK {
                frames += 1;
            }
            assert_eq!(lpvox_live_poll(live, &mut frame), LPVOX_NO_FRAME);
            assert_eq!(lpvox_live_push(live, tone.as_ptr(), 1), LPVOX_ERR_INPUT);
            lpvox_live_free(live);
            lpvox_live_free(std::ptr::null_mut());
        }
        assert_eq!(frames, 30);
        assert_eq!(guarded(|| panic!("boom")), LPVOX_ERR_INTERNAL);
        assert!(last_error().contains("boom"));
    }
}
