//! `lpvox lipsync --live`: raw PCM (or a WAV stream) on standard input, one JSON object per
//! animation frame on standard output as soon as it is final (issue 15).
//!
//! Two threads: the reader decodes standard input a 10 ms block at a time into
//! [`LiveLipSync`] and hands each final frame to a bounded queue; the writer prints them, one
//! line each, flushed. When the reader of standard output is slower than the audio, the queue
//! fills and the newest frames are dropped (counted, and said on standard error) rather than
//! buffered without bound.

use std::io::{Read, Write};
use std::process::ExitCode;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use lpvox::lipsync::{LiveConfig, LiveFrame, LiveLipSync, ReferenceSet, Shape};

/// Real-time lip-sync of standard input (`--live`).
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Live (real time)")]
pub struct LiveArgs {
    /// Read raw PCM (or a WAV stream) from standard input and write one JSON line per animation frame as soon as it is final: {"time", "shape", "weights", "emittedAt"}
    #[arg(long)]
    pub live: bool,
    /// Sample format of raw input (a WAV stream's header overrides it)
    #[arg(long = "raw-format", value_enum, default_value_t = RawFormat::S16le)]
    pub raw_format: RawFormat,
    /// Sample rate of raw input, Hz
    #[arg(long = "raw-rate", value_name = "HZ", default_value_t = 16_000)]
    pub raw_rate: u32,
    /// Interleaved channels of raw input (mixed to mono)
    #[arg(long = "raw-channels", value_name = "N", default_value_t = 1)]
    pub raw_channels: u16,
    /// How long a frame may wait for later audio, ms (0-200): latency against accuracy
    #[arg(long = "lookahead-ms", value_name = "MS", default_value_t = 80.0)]
    pub lookahead_ms: f64,
}

/// Raw sample formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RawFormat {
    /// 16-bit signed little-endian integers
    S16le,
    /// 32-bit IEEE float little-endian
    F32le,
}

impl RawFormat {
    fn bytes(self) -> usize {
        match self {
            RawFormat::S16le => 2,
            RawFormat::F32le => 4,
        }
    }
}

/// Frames the writer may lag behind before frames are dropped (8.5 s at 30 fps: a file piped
/// in faster than real time is not cut, a reader that stalls holds at most this many).
const QUEUE_FRAMES: usize = 256;

/// The input's layout once known (raw flags, or a WAV stream's header).
#[derive(Clone, Copy, Debug)]
struct Layout {
    format: RawFormat,
    rate_hz: u32,
    channels: u16,
}

/// Runs the live mode with the flags' reference set, frame rate and minimum hold (`--min-hold`;
/// 1 is allowed here: the end of the decoder's best path as it stands).
pub fn run(args: &LiveArgs, refs: &ReferenceSet, fps: f64, min_hold: usize) -> Result<ExitCode> {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let raw = Layout {
        format: args.raw_format,
        rate_hz: args.raw_rate,
        channels: args.raw_channels,
    };
    let mut pending = Vec::with_capacity(4096);
    let layout = sniff_wav(&mut input, &mut pending)?.unwrap_or(raw);
    let config = LiveConfig {
        lookahead_ms: args.lookahead_ms,
        fps,
        sample_rate_hz: layout.rate_hz,
        channels: layout.channels,
        min_hold_frames: min_hold,
    };
    let mut live = LiveLipSync::new(refs, config)?;
    let (sender, receiver) = sync_channel::<LiveFrame>(QUEUE_FRAMES);
    let writer = std::thread::spawn(move || write_frames(receiver));
    let outcome = read_frames(&mut input, pending, layout, &mut live, &sender);
    drop(sender);
    let written = writer
        .join()
        .map_err(|_| anyhow!("the output thread failed"))?;
    let (dropped, made) = outcome.counts;
    if dropped > 0 {
        eprintln!(
            "lpvox: dropped {dropped} of {made} animation frames: standard output was read too slowly"
        );
    }
    outcome.result?;
    written.context("writing standard output")?;
    Ok(ExitCode::SUCCESS)
}

/// What the reader ends with: its error if any, and (frames dropped, frames made).
struct ReadOutcome {
    result: Result<()>,
    counts: (usize, usize),
}

/// Hands `frame` to the writer: without waiting while the stream runs (a full queue drops it),
/// waiting at the end and before an error (every earlier frame is written). False once the
/// writer has stopped.
fn send(sender: &SyncSender<LiveFrame>, frame: LiveFrame, wait: bool, dropped: &mut usize) -> bool {
    if wait {
        return sender.send(frame).is_ok();
    }
    match sender.try_send(frame) {
        Ok(()) => true,
        Err(TrySendError::Full(_)) => {
            if *dropped == 0 {
                eprintln!(
                    "lpvox: warning: standard output is not keeping up; dropping animation frames (counted at the end)"
                );
            }
            *dropped += 1;
            true
        }
        Err(TrySendError::Disconnected(_)) => false,
    }
}

fn read_frames(
    input: &mut impl Read,
    mut pending: Vec<u8>,
    layout: Layout,
    live: &mut LiveLipSync,
    sender: &SyncSender<LiveFrame>,
) -> ReadOutcome {
    let (mut dropped, mut made) = (0usize, 0usize);
    let width = layout.format.bytes();
    // 10 ms of audio a read, all channels.
    let block_bytes = (layout.rate_hz as usize / 100).max(1) * usize::from(layout.channels) * width;
    let mut buffer = vec![0u8; block_bytes];
    let mut samples: Vec<f32> = Vec::with_capacity(block_bytes / width + 1);
    let mut result = Ok(());
    let mut open = true;
    let mut total_bytes = pending.len() as u64;
    // The bytes the WAV sniffing read first are audio when the input is raw.
    let mut first = true;
    loop {
        let n = if !std::mem::take(&mut first) {
            // A read ends at the next frame's deadline, so the frame is written by then.
            let deadline = (live.next_deadline_s() * f64::from(layout.rate_hz)).floor() as u64
                * u64::from(layout.channels);
            let room = match deadline.saturating_sub(live.samples_pushed()) as usize {
                0 => buffer.len(),
                samples => (samples * width).saturating_sub(pending.len()).max(1),
            };
            let room = room.min(buffer.len());
            match input.read(&mut buffer[..room]) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    result = Err(anyhow!("reading standard input: {e}"));
                    break;
                }
            }
        } else {
            0
        };
        pending.extend_from_slice(&buffer[..n]);
        total_bytes += n as u64;
        let whole = pending.len() / width * width;
        samples.clear();
        decode(&pending[..whole], layout.format, &mut samples);
        pending.drain(..whole);
        let pushed = live.push(&samples);
        while let Some(f) = live.poll() {
            made += 1;
            open &= send(sender, f, pushed.is_err(), &mut dropped);
        }
        if let Err(e) = pushed {
            result = Err(anyhow!("standard input: {e}"));
            break;
        }
        if !open {
            result = Err(anyhow!("standard output was closed"));
            break;
        }
    }
    if result.is_ok() {
        let frame_bytes = width * usize::from(layout.channels);
        let partial = (total_bytes % frame_bytes as u64) as usize;
        if partial != 0 {
            result = Err(if pending.is_empty() {
                anyhow!(
                    "standard input ended inside a sample frame: {} bytes, not a multiple of {frame_bytes} ({} channels of {width}-byte samples)",
                    total_bytes,
                    layout.channels
                )
            } else {
                anyhow!(
                    "standard input ended inside a sample: {} bytes, not a multiple of {width} ({:?})",
                    total_bytes,
                    layout.format
                )
            });
        }
    }
    // The rest of the frames (the stream so far), also before an error.
    let end = live.finish();
    while let Some(f) = live.poll() {
        made += 1;
        send(sender, f, true, &mut dropped);
    }
    if let (Ok(()), Err(e)) = (&result, end) {
        result = Err(e.into());
    }
    ReadOutcome {
        result,
        counts: (dropped, made),
    }
}

/// Little-endian samples to f32 in [−1, 1).
fn decode(bytes: &[u8], format: RawFormat, out: &mut Vec<f32>) {
    match format {
        RawFormat::S16le => out.extend(
            bytes
                .chunks_exact(2)
                .map(|b| f32::from(i16::from_le_bytes([b[0], b[1]])) / 32768.0),
        ),
        RawFormat::F32le => out.extend(
            bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        ),
    }
}

/// Reads exactly `n` more bytes into `buf` (false at the end of input first).
fn fill(input: &mut impl Read, buf: &mut Vec<u8>, n: usize) -> Result<bool> {
    let start = buf.len();
    buf.resize(start + n, 0);
    let mut got = 0;
    while got < n {
        match input.read(&mut buf[start + got..]) {
            Ok(0) => {
                buf.truncate(start + got);
                return Ok(false);
            }
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => bail!("reading standard input: {e}"),
        }
    }
    Ok(true)
}

/// A WAV stream's layout when the input starts with a RIFF header (read up to its data chunk,
/// whose length is ignored: a stream may not know it). Otherwise `None`, and the bytes read
/// stay in `pending` as audio.
fn sniff_wav(input: &mut impl Read, pending: &mut Vec<u8>) -> Result<Option<Layout>> {
    if !fill(input, pending, 12)? || &pending[..4] != b"RIFF" || &pending[8..12] != b"WAVE" {
        return Ok(None);
    }
    pending.clear();
    let mut layout = None;
    loop {
        let mut header = Vec::with_capacity(8);
        if !fill(input, &mut header, 8)? {
            bail!("standard input: the WAV stream ends before its data chunk");
        }
        let id = [header[0], header[1], header[2], header[3]];
        let size = u32::from_le_bytes([header[4], header[5], header[6], header[7]]) as usize;
        if &id == b"data" {
            return layout
                .map(Some)
                .ok_or_else(|| anyhow!("standard input: the WAV stream has no fmt chunk"));
        }
        let mut body = Vec::new();
        if size > 1 << 20 || !fill(input, &mut body, size + (size & 1))? {
            bail!(
                "standard input: a broken WAV header (chunk {:?})",
                String::from_utf8_lossy(&id)
            );
        }
        if &id == b"fmt " {
            if size < 16 {
                bail!("standard input: a WAV fmt chunk of {size} bytes");
            }
            let u16_at = |i: usize| u16::from_le_bytes([body[i], body[i + 1]]);
            let mut tag = u16_at(0);
            if tag == 0xFFFE && size >= 26 {
                tag = u16_at(24); // WAVE_FORMAT_EXTENSIBLE: the sub-format's tag
            }
            let channels = u16_at(2);
            let rate_hz = u32::from_le_bytes([body[4], body[5], body[6], body[7]]);
            let bits = u16_at(14);
            let format = match (tag, bits) {
                (1, 16) => RawFormat::S16le,
                (3, 32) => RawFormat::F32le,
                _ => bail!(
                    "standard input: a WAV stream of format {tag}, {bits}-bit: --live reads 16-bit PCM and 32-bit float"
                ),
            };
            layout = Some(Layout {
                format,
                rate_hz,
                channels,
            });
        }
    }
}

/// The writer thread: one JSON line per frame, flushed.
fn write_frames(frames: Receiver<LiveFrame>) -> Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut line = String::with_capacity(256);
    for f in frames {
        line.clear();
        format_frame(&f, &mut line);
        out.write_all(line.as_bytes())?;
        out.flush()?;
    }
    Ok(())
}

/// `{"time": s, "shape": "A".."X", "weights": {"A": w, …, "X": w}, "emittedAt": s}` and a
/// newline.
fn format_frame(f: &LiveFrame, line: &mut String) {
    use std::fmt::Write as _;
    let _ = write!(
        line,
        "{{\"time\": {:.4}, \"shape\": \"{}\", \"weights\": {{",
        f.time_s,
        f.shape.letter()
    );
    for (i, (s, w)) in Shape::ALL.iter().zip(&f.weights).enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        let _ = write!(line, "{sep}\"{}\": {:.4}", s.letter(), w);
    }
    let _ = writeln!(line, "}}, \"emittedAt\": {:.4}}}", f.emitted_at_s);
}
