//! Synthesis of a whole recording in bounded memory: the passes a file takes on its way to a
//! resynthesized WAV (what `lpvox resynth`, `stretch` and `robot` run).
//!
//! 1. A loudness pass sets the silence gate of the voicing decision
//!    ([`crate::analysis::measure_file`]); with [`super::SynthConfig::pause_only`] its frame
//!    levels also give the pauses and the time map ([`super::pauses`]).
//! 2. When the pitch controls read the median F0 ([`super::SynthConfig::needs_median_f0`]), a pitch
//!    pass finds it.
//! 3. The frames go straight into the [`SynthStream`](super::SynthStream), and its output to the
//!    sink (for [`synthesize_file`]: resampled to the output rate and written as it comes).
//!
//! The input is decoded and resampled a block at a time in every pass, so memory stays flat
//! whatever the length of the recording.

use std::path::Path;

use super::pauses::{PauseReport, TimeMap};
use super::{Synthesizer, median_of};
use crate::analysis::{
    AnalysisConfig, Analyzer, FrameHop, measure_file, measure_file_levels, stream_file,
    stream_file_envelope,
};
use crate::audio::{
    AudioStream, RateConverter, WavFormat, WavStreamWriter, WavWriteReport, ensure_not_input,
};
use crate::error::{Error, Result};

/// The sample rate of a written synthesis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OutputRate {
    /// The analysis rate (no resampling on the way out).
    #[default]
    Analysis,
    /// The input file's own rate.
    Input,
    /// A rate in Hz (4000–192000).
    Hz(u32),
}

impl std::str::FromStr for OutputRate {
    type Err = Error;
    /// `input`, or a rate in Hz.
    fn from_str(s: &str) -> Result<Self> {
        if s.eq_ignore_ascii_case("input") {
            return Ok(OutputRate::Input);
        }
        match s.parse::<u32>() {
            Ok(hz) if (4_000..=192_000).contains(&hz) => Ok(OutputRate::Hz(hz)),
            _ => Err(Error::invalid(
                "output rate",
                s,
                "expected a rate in Hz (4000-192000) or `input`",
            )),
        }
    }
}

/// How [`synthesize_file`] writes its output.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FileOutput {
    /// The written file's sample rate.
    pub rate: OutputRate,
    /// The sample format (16-bit PCM is scaled down to fit if the synthesis peaks above full
    /// scale; the report says by how much).
    pub format: WavFormat,
}

/// What [`synthesize_file`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthReport {
    /// What writing the WAV file took (a scaling to fit 16-bit PCM).
    pub written: WavWriteReport,
    /// What the pause-only re-timing did ([`super::SynthConfig::pause_only`] only).
    pub pauses: Option<PauseReport>,
}

/// Synthesizes the recording at `input` with `synth` into the WAV file `output`, analysed with
/// `analysis`, in bounded memory (see the module documentation). The output is written
/// atomically: a failure leaves no file under its name. Refuses to write over the input.
pub fn synthesize_file(
    input: &Path,
    output: &Path,
    analysis: AnalysisConfig,
    synth: &Synthesizer,
    written: FileOutput,
) -> Result<SynthReport> {
    ensure_not_input(output, &[input])?;
    let mut audio = AudioStream::open(input)?;
    let out_rate = match written.rate {
        OutputRate::Analysis => analysis.sample_rate_hz,
        OutputRate::Input => audio.sample_rate_hz(),
        OutputRate::Hz(hz) => hz,
    };
    let mut resampler = RateConverter::new(analysis.sample_rate_hz, out_rate)?;
    let mut writer = WavStreamWriter::create(output, out_rate, written.format)?;
    let mut resampled = Vec::new();
    let mut write = |resampled: &[f64]| -> Result<()> {
        if !resampled.iter().all(|s| s.is_finite()) {
            return Err(Error::Internal(
                "the synthesized signal is not finite".into(),
            ));
        }
        writer.write(resampled)
    };
    let pauses = synthesize_stream(&mut audio, analysis, synth, |samples| {
        resampled.clear();
        resampler.push(samples, &mut resampled)?;
        write(&resampled)
    })?;
    resampled.clear();
    resampler.finish(&mut resampled)?;
    write(&resampled)?;
    Ok(SynthReport {
        written: writer.finish()?,
        pauses,
    })
}

/// The passes of [`synthesize_file`] over an opened recording, handing `sink` the synthesized
/// samples (at the analysis rate) as they become final, and returning what the pause-only
/// re-timing did (when on). The first error from `sink` stops the synthesis and is returned.
pub fn synthesize_stream(
    audio: &mut AudioStream,
    analysis: AnalysisConfig,
    synth: &Synthesizer,
    mut sink: impl FnMut(&[f64]) -> Result<()>,
) -> Result<Option<PauseReport>> {
    let mut analyzer = Analyzer::new(analysis)?;
    let config = synth.config();
    // The envelope alone (nothing reads the F0, the voicing or the loud level): one pass with
    // no pitch search.
    let envelope_only = !config.reads_f0() && !config.retimes_pauses();
    let (map, pauses, loud) = if config.retimes_pauses() {
        let (info, rms) = measure_file_levels(audio, &analyzer)?;
        let (map, pauses) =
            synth.time_map_of_levels(&analysis, &rms, info.loud_level, info.samples);
        (map, pauses, info.loud_level)
    } else if envelope_only {
        (TimeMap::Constant(config.tempo), None, 0.0)
    } else {
        let loud = measure_file(audio, &analyzer)?.loud_level;
        (TimeMap::Constant(config.tempo), None, loud)
    };
    let median = if config.needs_median_f0() {
        let mut f0s = Vec::new();
        stream_file(audio, &mut analyzer, loud, |hop| {
            f0s.extend(hop.frame.f0_hz);
            Ok::<(), Error>(())
        })?;
        median_of(f0s)
    } else {
        None
    };
    let mut stream = synth.stream_with_map(&analysis, median, loud, map)?;
    let mut out = Vec::new();
    let mut push = |hop: FrameHop<'_>| {
        stream.push(hop, &mut out);
        sink(&out)?;
        out.clear();
        Ok::<(), Error>(())
    };
    match envelope_only {
        true => stream_file_envelope(audio, &mut analyzer, &mut push)?,
        false => stream_file(audio, &mut analyzer, loud, &mut push)?,
    }
    stream.finish(&mut out);
    sink(&out)?;
    Ok(pauses)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{Excitation, SynthConfig};

    #[test]
    fn a_file_synthesis_is_the_synthesis_of_the_whole_analysis() {
        let input = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/samples/ked-hello-16k-s16.wav"
        ));
        let dir = tempfile::tempdir().unwrap();
        let output = dir.path().join("out.wav");
        let analysis = AnalysisConfig {
            frame_rate_hz: 100.0,
            ..AnalysisConfig::default()
        };
        for cfg in [
            SynthConfig {
                excitation: Excitation::Vocoder,
                pitch_median_hz: Some(150.0),
                ..SynthConfig::default()
            },
            // The residual as it is, re-timed by WSOLA, and resampled for a pitch change: one
            // pass without a pitch search, the same samples as the two-pass analysis gives.
            SynthConfig::default(),
            SynthConfig {
                tempo: 0.8,
                ..SynthConfig::default()
            },
            SynthConfig {
                pitch_scale: 1.2,
                ..SynthConfig::default()
            },
            // LP-PSOLA reads the F0: two passes.
            SynthConfig {
                pitch_hz: Some(120.0),
                ..SynthConfig::default()
            },
            // The pauses from the loudness pass's levels: those of the whole analysis.
            SynthConfig {
                tempo: 0.8,
                pause_only: true,
                ..SynthConfig::default()
            },
            SynthConfig {
                tempo: 1.6,
                pause_only: true,
                ..SynthConfig::default()
            },
        ] {
            let mut synth = Synthesizer::new(cfg).unwrap();
            let written = FileOutput {
                rate: OutputRate::Analysis,
                format: WavFormat::Float32,
            };
            let report = synthesize_file(input, &output, analysis, &synth, written).unwrap();
            assert_eq!(report.written.scaled_by, 1.0);
            let pause_only = synth.config().pause_only;
            let got = crate::read_audio(&output).unwrap();
            assert_eq!(got.sample_rate_hz, 20_000);
            let whole = Analyzer::new(analysis)
                .unwrap()
                .analyze_audio(&crate::read_audio(input).unwrap())
                .unwrap();
            let want = synth.synthesize(&whole);
            assert_eq!(report.pauses, synth.time_map(&whole).1);
            assert_eq!(report.pauses.is_some(), pause_only);
            if let Some(p) = &report.pauses {
                assert_eq!(p.pauses, 4, "{p:?}");
            }
            assert_eq!(got.samples.len(), want.len());
            // The same samples, to the float file's precision.
            for (g, w) in got.samples.iter().zip(&want) {
                assert_eq!(*g, f64::from(*w as f32));
            }
        }
        // The input is never written over.
        let synth = Synthesizer::new(SynthConfig::default()).unwrap();
        let before = std::fs::read(input).unwrap();
        let err = synthesize_file(input, input, analysis, &synth, FileOutput::default());
        assert!(
            matches!(err, Err(Error::WouldOverwriteInput { .. })),
            "{err:?}"
        );
        assert_eq!(std::fs::read(input).unwrap(), before);
    }
}
