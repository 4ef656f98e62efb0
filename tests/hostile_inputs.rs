//! Hostile inputs for every processing command, generated in a temporary folder: damaged and
//! absurd WAV files, odd but valid audio, things that are not audio at all, and outputs that
//! cannot be written. Each run must either succeed with a sane output or fail with one line on
//! stderr that names the file, a non-zero exit status that is not a panic's, and nothing left
//! in the output folder. Then the same files as one batch.

#[path = "support/cli.rs"]
mod cli;
use cli::sample_bytes as sample;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const LPVOX: &str = env!("CARGO_BIN_EXE_lpvox");
/// The generated files' sample rate.
const RATE_HZ: u32 = 16_000;

fn lpvox(args: &[&str]) -> Output {
    Command::new(LPVOX).args(args).output().expect("lpvox runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// WAV format tags.
const PCM: u16 = 1;
const FLOAT: u16 = 3;

/// A canonical 44-byte-header WAV with the given fields, written by hand so that any field can
/// lie; `data_size` overrides the data chunk's declared size.
fn wav(
    format_tag: u16,
    channels: u16,
    rate_hz: u32,
    bits: u16,
    data: &[u8],
    data_size: Option<u32>,
) -> Vec<u8> {
    let block_align = channels.wrapping_mul(bits / 8);
    let byte_rate = rate_hz.wrapping_mul(u32::from(block_align));
    let declared = data_size.unwrap_or(data.len() as u32);
    let mut b = Vec::with_capacity(44 + data.len());
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36u32.wrapping_add(declared)).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&format_tag.to_le_bytes());
    b.extend_from_slice(&channels.to_le_bytes());
    b.extend_from_slice(&rate_hz.to_le_bytes());
    b.extend_from_slice(&byte_rate.to_le_bytes());
    b.extend_from_slice(&block_align.to_le_bytes());
    b.extend_from_slice(&bits.to_le_bytes());
    b.extend_from_slice(b"data");
    b.extend_from_slice(&declared.to_le_bytes());
    b.extend_from_slice(data);
    b
}

/// 16-bit mono PCM at [`RATE_HZ`] from samples in [-1, 1].
fn pcm16(samples: impl IntoIterator<Item = f64>) -> Vec<u8> {
    let data: Vec<u8> = samples
        .into_iter()
        .flat_map(|x| ((x * 32767.0).round() as i16).to_le_bytes())
        .collect();
    wav(PCM, 1, RATE_HZ, 16, &data, None)
}

/// 32-bit float mono at [`RATE_HZ`].
fn float32(samples: &[f32]) -> Vec<u8> {
    let data: Vec<u8> = samples.iter().flat_map(|x| x.to_le_bytes()).collect();
    wav(FLOAT, 1, RATE_HZ, 32, &data, None)
}

/// A voice-like test signal: a 140 Hz pulse train through two resonances, with some noise.
fn voiceish(seconds: f64) -> Vec<f64> {
    let n = (seconds * f64::from(RATE_HZ)) as usize;
    let period = (f64::from(RATE_HZ) / 140.0) as usize;
    let mut out = Vec::with_capacity(n);
    let (mut y1, mut y2, mut z1, mut z2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut seed = 0x1234_5678u32;
    for i in 0..n {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let noise = f64::from(seed >> 8) / f64::from(1u32 << 24) - 0.5;
        let x = if i % period == 0 { 1.0 } else { 0.0 } + 0.02 * noise;
        // Resonances near 700 Hz and 1200 Hz (two-pole sections).
        let y = x + 1.86 * y1 - 0.94 * y2;
        let z = y + 1.70 * z1 - 0.94 * z2;
        (y2, y1, z2, z1) = (y1, y, z1, z);
        out.push(z);
    }
    let peak = out.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    out.iter().map(|x| 0.5 * x / peak).collect()
}

/// What a hostile case should do.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Fail with a one-line error (the text must contain the given words too).
    Fail(&'static str),
    /// Succeed with a sane output.
    Succeed,
}

/// A generated input.
struct Case {
    name: &'static str,
    /// `None`: no file (the path is missing), or see `dir`.
    bytes: Option<Vec<u8>>,
    /// The path is a directory.
    dir: bool,
    expect: Expect,
}

fn case(name: &'static str, bytes: Vec<u8>, expect: Expect) -> Case {
    Case {
        name,
        bytes: Some(bytes),
        dir: false,
        expect,
    }
}

fn cases() -> Vec<Case> {
    let good = pcm16(voiceish(0.5));
    let half = good.len() - 44;
    let square: Vec<f64> = (0..RATE_HZ as usize / 2)
        .map(|i| if (i / 40) % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let voice = voiceish(0.25);
    let mut many = Vec::with_capacity(voice.len() * 64 * 2);
    for &x in &voice {
        for ch in 0..64 {
            // Every channel the voice, at a level that varies by channel.
            let v = x * (0.5 + f64::from(ch) / 128.0);
            many.extend_from_slice(&((v * 32767.0).round() as i16).to_le_bytes());
        }
    }
    let float64: Vec<u8> = voiceish(0.3).iter().flat_map(|x| x.to_le_bytes()).collect();
    let mut nan = vec![0.1f32; 4000];
    nan[1234] = f32::NAN;
    let mut inf = vec![0.1f32; 4000];
    inf[77] = f32::INFINITY;
    vec![
        case("empty.wav", Vec::new(), Expect::Fail("no audio")),
        case(
            "header-only.wav",
            wav(PCM, 1, RATE_HZ, 16, &[], None),
            Expect::Fail("no audio"),
        ),
        case(
            "truncated.wav",
            wav(
                PCM,
                1,
                RATE_HZ,
                16,
                &good[44..44 + half / 2],
                Some(half as u32),
            ),
            Expect::Fail("truncated"),
        ),
        case(
            "claims-4gb.wav",
            wav(PCM, 1, RATE_HZ, 16, &good[44..], Some(0xFFFF_FFF0)),
            Expect::Fail("truncated"),
        ),
        case(
            "zero-channels.wav",
            wav(PCM, 0, RATE_HZ, 16, &good[44..], None),
            Expect::Fail("channels"),
        ),
        case(
            "rate-0hz.wav",
            wav(PCM, 1, 0, 16, &good[44..], None),
            Expect::Fail("rate"),
        ),
        case(
            "rate-10mhz.wav",
            wav(PCM, 1, 10_000_000, 16, &good[44..], None),
            Expect::Fail("rate"),
        ),
        case(
            "64-channels.wav",
            wav(PCM, 64, RATE_HZ, 16, &many, None),
            Expect::Succeed,
        ),
        case("nan.wav", float32(&nan), Expect::Fail("not a finite")),
        case("inf.wav", float32(&inf), Expect::Fail("not a finite")),
        case(
            "all-zero.wav",
            pcm16(std::iter::repeat_n(0.0, RATE_HZ as usize / 2)),
            Expect::Succeed,
        ),
        case(
            "dc.wav",
            pcm16(std::iter::repeat_n(0.5, RATE_HZ as usize / 2)),
            Expect::Succeed,
        ),
        case("square.wav", pcm16(square), Expect::Succeed),
        // 64-bit float (sox's layout): hound calls it invalid; lpvox must still read it.
        case(
            "float64.wav",
            wav(FLOAT, 1, RATE_HZ, 64, &float64, None),
            Expect::Succeed,
        ),
        case(
            "unknown-encoding.wav",
            wav(0x1234, 1, RATE_HZ, 16, &good[44..], None),
            Expect::Fail("format tag 0x1234"),
        ),
        case("one-sample.wav", pcm16([0.25]), Expect::Succeed),
        case(
            "text.wav",
            b"this is a text file, not audio\n".to_vec(),
            Expect::Fail("not an audio file"),
        ),
        Case {
            name: "directory.wav",
            bytes: None,
            dir: true,
            expect: Expect::Fail("directory"),
        },
        Case {
            name: "missing.wav",
            bytes: None,
            dir: false,
            expect: Expect::Fail("No such file"),
        },
    ]
}

/// Writes the cases into `dir/inputs`; returns their paths.
fn write_cases(dir: &Path, cases: &[Case]) -> Vec<PathBuf> {
    let inputs = dir.join("inputs");
    std::fs::create_dir_all(&inputs).unwrap();
    cases
        .iter()
        .map(|c| {
            let path = inputs.join(c.name);
            if c.dir {
                std::fs::create_dir(&path).unwrap();
            } else if let Some(bytes) = &c.bytes {
                std::fs::write(&path, bytes).unwrap();
            }
            path
        })
        .collect()
}

/// Each processing command with its flags and its output's extension.
const COMMANDS: [(&str, &[&str], &str); 5] = [
    ("analyze", &[], "json"),
    ("lipsync", &[], "json"),
    ("resynth", &[], "wav"),
    ("stretch", &["--tempo", "1.5"], "wav"),
    ("robot", &[], "wav"),
];

/// The names in a folder (recursively), sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let path = e.unwrap().path();
            if path.is_dir() {
                stack.push(path.clone());
            }
            names.push(path.strip_prefix(dir).unwrap().display().to_string());
        }
    }
    names.sort();
    names
}

/// A failed run: one line naming `file` and containing `needle`, exit status 1 or 2 (never a
/// panic's 101), no panic message.
fn assert_clean_failure(out: &Output, file: &str, needle: &str, what: &str) {
    let err = stderr(out);
    assert!(!out.status.success(), "{what}: should fail");
    // 1 for a file that failed, 2 for a usage error (a folder given where a file goes).
    assert!(
        matches!(out.status.code(), Some(1 | 2)),
        "{what}: exit status {:?}; {err}",
        out.status.code()
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    assert!(err.starts_with("lpvox: error: "), "{what}: {err}");
    assert!(err.contains(file), "{what}: should name {file}: {err}");
    assert!(err.contains(needle), "{what}: should say {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
}

/// Checks a successful run's output file: parseable, no NaN, plausible size.
fn assert_sane_output(command: &str, output: &Path, input_seconds: f64, what: &str) {
    match command {
        "analyze" => {
            let doc: Value = serde_json::from_slice(&std::fs::read(output).unwrap())
                .unwrap_or_else(|e| panic!("{what}: not JSON: {e}"));
            let frames = doc["frames"].as_array().expect("frames");
            let expected = input_seconds * 60.0;
            assert!(
                (frames.len() as f64 - expected).abs() <= 2.0,
                "{what}: {} frames for {input_seconds} s",
                frames.len()
            );
            for f in frames {
                for key in ["time", "gain", "error", "rms"] {
                    let v = f[key].as_f64();
                    assert!(v.is_some_and(f64::is_finite), "{what}: {key} = {}", f[key]);
                }
                for k in f["reflection"].as_array().unwrap() {
                    let k = k.as_f64().expect("reflection coefficient");
                    assert!(k.abs() <= 1.0, "{what}: |k| {k} > 1");
                }
            }
        }
        "lipsync" => {
            let doc: Value = serde_json::from_slice(&std::fs::read(output).unwrap())
                .unwrap_or_else(|e| panic!("{what}: not JSON: {e}"));
            let cues = doc["mouthCues"].as_array().expect("mouthCues");
            assert!(!cues.is_empty(), "{what}: no cues");
            let end = cues.last().unwrap()["end"].as_f64().unwrap();
            assert!(
                (end - input_seconds).abs() < 0.05,
                "{what}: cues end at {end} for {input_seconds} s"
            );
            let text = std::fs::read_to_string(output).unwrap();
            assert!(
                !text.contains("null"),
                "{what}: null (a NaN?) in the output"
            );
        }
        "plot" => {
            let bytes = std::fs::read(output).unwrap();
            let decoder = png::Decoder::new(std::io::Cursor::new(&bytes[..]));
            let reader = decoder
                .read_info()
                .unwrap_or_else(|e| panic!("{what}: not a PNG: {e}"));
            assert_eq!(
                (reader.info().width, reader.info().height),
                (1600, 900),
                "{what}"
            );
        }
        "preview" => {
            let text = std::fs::read_to_string(output).unwrap();
            assert!(text.contains(r#"id="mouth""#), "{what}");
            let start = text.find(r#"id="lpvox-data">"#).expect("data block") + 16;
            let stop = start + text[start..].find("</script>").unwrap();
            let data: Value = serde_json::from_str(&text[start..stop])
                .unwrap_or_else(|e| panic!("{what}: data block: {e}"));
            let cues = data["cues"].as_array().expect("cues");
            assert!(!cues.is_empty(), "{what}: no cues");
            for cue in cues {
                // Numbers, not nulls (a NaN would serialise as null).
                assert!(
                    cue[0].as_f64().is_some() && cue[1].as_f64().is_some(),
                    "{what}: {cue}"
                );
            }
            let end = cues.last().unwrap()[1].as_f64().unwrap();
            assert!(
                (end - input_seconds).abs() < 0.05,
                "{what}: cues end at {end}"
            );
        }
        _ => {
            let audio = lpvox::read_audio(output)
                .unwrap_or_else(|e| panic!("{what}: output unreadable: {e}"));
            assert!(audio.samples.iter().all(|x| x.is_finite()), "{what}");
            let seconds = audio.duration_s();
            let expected = if command == "stretch" {
                input_seconds / 1.5
            } else {
                input_seconds
            };
            // The robot preset's reverb adds a tail.
            let tail_s = if command == "robot" { 0.5 } else { 0.0 };
            assert!(
                seconds > expected - 0.05 && seconds < expected + 0.05 + tail_s,
                "{what}: {seconds} s out for {input_seconds} s in"
            );
        }
    }
}

#[test]
fn every_command_survives_every_hostile_input() {
    survive_every_hostile_input(&COMMANDS);
}

/// The commands of the `plot` feature.
#[cfg(feature = "plot")]
const PLOT_COMMANDS: [(&str, &[&str], &str); 2] = [("plot", &[], "png"), ("preview", &[], "html")];

/// Every command: [`COMMANDS`] and, with the `plot` feature, [`PLOT_COMMANDS`].
fn all_commands() -> Vec<(&'static str, &'static [&'static str], &'static str)> {
    #[allow(unused_mut)]
    let mut all = COMMANDS.to_vec();
    #[cfg(feature = "plot")]
    all.extend(PLOT_COMMANDS);
    all
}

#[cfg(feature = "plot")]
#[test]
fn plot_and_preview_survive_every_hostile_input() {
    survive_every_hostile_input(&PLOT_COMMANDS);
}

fn survive_every_hostile_input(commands: &[(&str, &[&str], &str)]) {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases();
    let inputs = write_cases(dir.path(), &cases);
    for (case, input) in cases.iter().zip(&inputs) {
        let seconds = lpvox::read_audio(input).map_or(0.0, |a| a.duration_s());
        for &(command, flags, extension) in commands {
            let what = format!("{command} {}", case.name);
            let out_dir = dir.path().join(format!("out-{command}-{}", case.name));
            std::fs::create_dir(&out_dir).unwrap();
            let output = out_dir.join(format!("result.{extension}"));
            let mut args = vec![command, s(input), "-o", s(&output)];
            args.extend_from_slice(flags);
            let out = lpvox(&args);
            match case.expect {
                Expect::Fail(needle) => {
                    assert_clean_failure(&out, case.name, needle, &what);
                    assert!(listing(&out_dir).is_empty(), "{what}: left files");
                }
                Expect::Succeed => {
                    assert!(out.status.success(), "{what}: {}", stderr(&out));
                    assert!(!stderr(&out).contains("panicked"), "{what}");
                    assert_eq!(listing(&out_dir), vec![format!("result.{extension}")]);
                    assert_sane_output(command, &output, seconds, &what);
                }
            }
        }
    }
}

/// A copy of a bundled sample.

#[test]
fn float_output_never_holds_infinities() {
    // A float input at the edge of the f32 range: the resynthesis can come out louder still.
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("edge.wav");
    let loud: Vec<f32> = voiceish(0.3)
        .iter()
        .map(|x| (x * 2.0 * f64::from(f32::MAX)) as f32)
        .collect();
    std::fs::write(&input, float32(&loud)).unwrap();
    for (command, flags, _) in &COMMANDS[2..] {
        let out_dir = dir.path().join(format!("out-{command}"));
        std::fs::create_dir(&out_dir).unwrap();
        let output = out_dir.join("x.wav");
        let mut args = vec![*command, s(&input), "-o", s(&output), "--float"];
        args.extend_from_slice(flags);
        let out = lpvox(&args);
        if out.status.success() {
            let audio = lpvox::read_audio(&output).unwrap_or_else(|e| panic!("{command}: {e}"));
            assert!(audio.samples.iter().all(|x| x.is_finite()));
        } else {
            assert_clean_failure(&out, "edge.wav", "32-bit float range", command);
            assert!(listing(&out_dir).is_empty());
        }
    }
}

#[test]
fn a_device_is_refused_not_read_forever() {
    // Reading /dev/zero to its end would fill the memory.
    for (command, flags, extension) in all_commands() {
        let dir = tempfile::tempdir().unwrap();
        let output = dir.path().join(format!("out.{extension}"));
        let mut args = vec![command, "/dev/zero", "-o", s(&output)];
        args.extend_from_slice(flags);
        let out = lpvox(&args);
        assert_clean_failure(&out, "/dev/zero", "not a regular file", command);
        assert!(listing(dir.path()).is_empty());
    }
}

#[test]
fn an_output_that_cannot_be_written_fails_cleanly_for_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.wav");
    std::fs::write(&input, pcm16(voiceish(0.3))).unwrap();
    // A "folder" that is a regular file: no one can write under it, not even root.
    let file = dir.path().join("somefile.txt");
    std::fs::write(&file, b"not a folder").unwrap();
    // A read-only folder (root writes into it anyway; then only the case above bites).
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    set_mode(&locked, 0o555);
    let root_ignores_modes = std::fs::write(locked.join("probe"), b"").is_ok();
    let _ = std::fs::remove_file(locked.join("probe"));
    for (command, flags, extension) in all_commands() {
        let mut targets = vec![file.join(format!("out.{extension}"))];
        if !root_ignores_modes {
            targets.push(locked.join(format!("out.{extension}")));
        }
        for target in &targets {
            let what = format!("{command} -o {}", target.display());
            let mut args = vec![command, s(&input), "-o", s(target)];
            args.extend_from_slice(flags);
            let out = lpvox(&args);
            assert_clean_failure(&out, s(target), "", &what);
            assert!(listing(&locked).is_empty(), "{what}: left files");
        }
        // The same in a batch: every file fails, none is written, the summary says so.
        let out_dir = file.join("out");
        let mut args = vec![command, s(&input), "-O", s(&out_dir)];
        args.extend_from_slice(flags);
        let out = lpvox(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{command}: {err}");
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 2, "{command}: {err}");
        assert!(lines[0].starts_with(&format!("lpvox: error: {}: ", s(&input))));
        assert_eq!(lines[1], "lpvox: 0 done, 1 failed, 0 skipped");
    }
    set_mode(&locked, 0o755);
}

fn set_mode(path: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

/// A folder of good files (in subfolders) and hostile ones, plus files a walk must ignore.
/// Returns (folder, good files relative to it, bad files relative to it).
fn mixed_folder(dir: &Path) -> (PathBuf, Vec<&'static str>, Vec<&'static str>) {
    let root = dir.join("dialogue");
    for sub in ["a", "b/deep", ".cache"] {
        std::fs::create_dir_all(root.join(sub)).unwrap();
    }
    let good = vec![
        "a/line1.wav",
        "b/deep/line2.WAV",
        "b/hello.flac",
        "quiet.wav",
    ];
    std::fs::write(root.join(good[0]), sample("slt-fox-16k-s16.wav")).unwrap();
    std::fs::write(root.join(good[1]), sample("ked-hello-16k-s16.wav")).unwrap();
    std::fs::write(root.join(good[2]), sample("slt-fox-16k.flac")).unwrap();
    std::fs::write(root.join(good[3]), pcm16(std::iter::repeat_n(0.0, 8000))).unwrap();
    let bad = vec!["a/empty.wav", "b/nan.wav", "notes.mp3", "zero-channels.ogg"];
    std::fs::write(root.join(bad[0]), b"").unwrap();
    std::fs::write(root.join(bad[1]), float32(&[0.0, f32::NAN, 0.0])).unwrap();
    std::fs::write(root.join(bad[2]), b"not an mp3").unwrap();
    let zero = wav(PCM, 0, RATE_HZ, 16, &[0; 100], None);
    std::fs::write(root.join(bad[3]), zero).unwrap();
    // Ignored: not audio by name, hidden, or inside a hidden folder.
    std::fs::write(root.join("notes.txt"), b"ignore me").unwrap();
    std::fs::write(root.join(".hidden.wav"), sample("slt-fox-16k-s16.wav")).unwrap();
    std::fs::write(root.join(".cache/x.wav"), sample("slt-fox-16k-s16.wav")).unwrap();
    (root, good, bad)
}

/// `a/line1.wav` → `a/line1.tsv`.
fn renamed(relative: &str, extension: &str) -> String {
    Path::new(relative)
        .with_extension(extension)
        .display()
        .to_string()
}

#[test]
fn a_batch_does_the_good_files_reports_the_bad_ones_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let (root, good, bad) = mixed_folder(dir.path());
    let out_dir = dir.path().join("out");
    let run = |extra: &[&str]| {
        let mut args = vec!["lipsync", s(&root), "-O", s(&out_dir), "-f", "rhubarb-tsv"];
        args.extend_from_slice(extra);
        lpvox(&args)
    };
    let out = run(&["--jobs", "2"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), bad.len() + 1, "{err}");
    for name in &bad {
        let path = root.join(name);
        let prefix = format!("lpvox: error: {}: ", path.display());
        assert_eq!(
            lines.iter().filter(|l| l.starts_with(&prefix)).count(),
            1,
            "{name}: {err}"
        );
    }
    assert_eq!(lines.last(), Some(&"lpvox: 4 done, 4 failed, 0 skipped"));
    assert!(!err.contains("panicked"));
    // Outputs for the good files only, in the input layout, and nothing else (no temp files).
    let mut expected: Vec<String> = good.iter().map(|g| renamed(g, "tsv")).collect();
    expected.extend(["a", "b", "b/deep"].map(String::from));
    expected.sort();
    assert_eq!(listing(&out_dir), expected);
    for g in &good {
        let text = std::fs::read_to_string(out_dir.join(renamed(g, "tsv"))).unwrap();
        assert!(text.lines().count() >= 1, "{g}");
        assert!(
            text.lines().all(|l| l.split('\t').count() == 2),
            "{g}: {text}"
        );
    }
    let before: Vec<Vec<u8>> = good
        .iter()
        .map(|g| std::fs::read(out_dir.join(renamed(g, "tsv"))).unwrap())
        .collect();

    // Resume: the done files are skipped, the bad ones fail again.
    let out = run(&["--skip-existing"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out).lines().last(),
        Some("lpvox: 0 done, 4 failed, 4 skipped")
    );

    // The same as JSON events: every line parses, the counts add up.
    let out = run(&["--skip-existing", "--progress", "json"]);
    assert_eq!(out.status.code(), Some(1));
    let events: Vec<Value> = stderr(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    let of_type = |t: &str| events.iter().filter(|e| e["type"] == t).collect::<Vec<_>>();
    assert_eq!(events[0], serde_json::json!({"type": "start", "files": 8}));
    assert_eq!(of_type("skipped").len(), 4);
    assert_eq!(of_type("done").len(), 0);
    let failed = of_type("failed");
    assert_eq!(failed.len(), 4);
    for f in failed {
        let file = f["file"].as_str().unwrap();
        assert!(bad.iter().any(|b| root.join(b) == Path::new(file)), "{f}");
        assert!(f["error"].as_str().unwrap().contains(file), "{f}");
    }
    let progress = of_type("progress");
    assert_eq!(progress.len(), 8);
    assert_eq!(progress.last().unwrap()["done"], 8);
    assert_eq!(progress.last().unwrap()["files"], 8);
    assert_eq!(
        events.last().unwrap(),
        &serde_json::json!({"type": "summary", "done": 0, "failed": 4, "skipped": 4})
    );
    // Nothing was rewritten.
    for (g, bytes) in good.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(out_dir.join(renamed(g, "tsv"))).unwrap(),
            bytes
        );
    }

    // --quiet: only the errors.
    let out = run(&["--skip-existing", "--quiet"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(stderr(&out).lines().count(), bad.len());
}

#[test]
fn parallel_and_sequential_batches_write_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (root, good, _) = mixed_folder(dir.path());
    let mut written = Vec::new();
    for jobs in ["1", "3"] {
        let out_dir = dir.path().join(format!("out-{jobs}"));
        let out = lpvox(&[
            "robot",
            s(&root),
            "-O",
            s(&out_dir),
            "--jobs",
            jobs,
            "--quiet",
        ]);
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        let files: Vec<Vec<u8>> = good
            .iter()
            .map(|g| std::fs::read(out_dir.join(renamed(g, "wav"))).unwrap())
            .collect();
        written.push(files);
    }
    assert_eq!(written[0], written[1]);
}

#[test]
fn batch_mistakes_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    std::fs::create_dir_all(&one).unwrap();
    std::fs::create_dir_all(&two).unwrap();
    std::fs::write(one.join("take.wav"), sample("ked-hello-16k-s16.wav")).unwrap();
    std::fs::write(two.join("take.flac"), sample("slt-fox-16k.flac")).unwrap();
    let out_dir = dir.path().join("out");
    let a = one.join("take.wav");
    let b = two.join("take.flac");

    // Two inputs, one output name.
    let out = lpvox(&["analyze", s(&a), s(&b), "-O", s(&out_dir)]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("take.wav") && err.contains("take.flac"),
        "{err}"
    );
    assert!(!out_dir.exists(), "nothing written");
    // Several inputs need -O, whatever the command.
    for args in [
        vec!["analyze", s(&a), s(&b)],
        vec!["lipsync", s(&a), s(&b), "-o", "x.json"],
        vec!["resynth", s(&a), s(&b), "-o", "x.wav"],
        vec!["stretch", s(&one), "--tempo", "2"],
        vec!["robot", s(&one), "-o", "x.wav"],
    ] {
        let out = lpvox(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains("-O/--output-dir"), "{args:?}: {err}");
    }
    // An output that is an input: that file is refused, the input stays as it was.
    let before = std::fs::read(&a).unwrap();
    let out = lpvox(&["resynth", s(&one), "-O", s(&one)]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("refusing to overwrite"), "{err}");
    assert_eq!(std::fs::read(&a).unwrap(), before);
    assert_eq!(listing(&one), vec!["take.wav".to_string()]);
    // A folder with no audio in it.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = lpvox(&["lipsync", s(&empty), "-O", s(&out_dir)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no audio files"), "{}", stderr(&out));
}
