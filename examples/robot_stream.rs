//! A robot voice from a file of any length, in bounded memory: the file is read a block at a
//! time twice (the loud level first, then the frames), every finished frame goes straight into
//! the synthesizer, and its output straight into a WAV writer that commits the file atomically.
//!
//! ```text
//! cargo run --release --example robot_stream [IN.wav [OUT.wav [PRESET]]]
//! ```
//!
//! Defaults: the bundled sample, `robot.wav` in the current folder, the `robot` preset (see
//! `lpvox presets` for the others).

use std::path::PathBuf;

use lpvox::audio::{AudioStream, WavFormat, WavStreamWriter, ensure_not_input};
use lpvox::synth::Preset;
use lpvox::{AnalysisConfig, Analyzer, SynthConfig, Synthesizer};

const BLOCK: usize = 8192;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), lpvox::Error> {
    let mut args = std::env::args().skip(1);
    let input = PathBuf::from(args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/samples/slt-fox-16k-s16.wav").to_owned()
    }));
    let output = PathBuf::from(args.next().unwrap_or_else(|| "robot.wav".into()));
    let preset = Preset::named(&args.next().unwrap_or_else(|| "robot".into()))?;
    ensure_not_input(&output, &[&input])?;

    let mut reader = AudioStream::open(&input)?;
    let analysis = AnalysisConfig::for_rate(reader.sample_rate_hz());
    let mut analyzer = Analyzer::new(analysis)?;
    let mut block = Vec::with_capacity(BLOCK);

    // Pass 1: the loud level the silence gate is set from.
    let mut meter = analyzer.loudness_meter();
    while reader.read(BLOCK, &mut block)? > 0 {
        meter.push(&block);
        block.clear();
    }
    let loud_level = meter.finish();

    // Pass 2: frames → synthesizer → writer, a block at a time.
    let mut config = SynthConfig::default();
    preset.settings.apply(&mut config);
    let synth = Synthesizer::new(config)?;
    // A preset with a median target register needs the input's median F0, which takes one more
    // pass; the robot preset sets a fixed pitch instead.
    if synth.config().needs_median_f0() {
        eprintln!(
            "the {} preset needs the median F0: use `lpvox robot`",
            preset.name
        );
        std::process::exit(2);
    }
    let mut voice = synth.stream(&analysis, None, loud_level)?;
    let mut writer = WavStreamWriter::create(&output, analysis.sample_rate_hz, WavFormat::Pcm16)?;
    let mut out = Vec::new();
    let mut stream = analyzer.stream(loud_level);
    reader.restart()?;
    while reader.read(BLOCK, &mut block)? > 0 {
        stream.push(&block, &mut |hop| voice.push(hop, &mut out));
        block.clear();
        writer.write(&out)?;
        out.clear();
    }
    stream.finish(&mut |hop| voice.push(hop, &mut out));
    voice.finish(&mut out);
    writer.write(&out)?;
    let report = writer.finish()?;
    eprintln!(
        "wrote {} (peak {:.3}{})",
        output.display(),
        report.peak,
        if report.scaled_by < 1.0 {
            format!(", scaled by {:.3} to fit 16 bits", report.scaled_by)
        } else {
            String::new()
        }
    );
    Ok(())
}
