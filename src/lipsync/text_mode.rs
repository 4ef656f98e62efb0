//! The transcript mode (issue 11): the lip-sync of a line whose words are known.
//!
//! The network's per-frame phone log posteriors (about 160 bytes a frame, collected as the
//! chunks are classified, on the streaming path too) are aligned to the text's words and
//! pronunciations ([`super::transcript::pronounce`], [`super::align::align`]); the aligned
//! phones give the phonetic script, and their mouth shapes are added as costs to the
//! network's before the shape decoder. The result carries the words and phones placed
//! ([`TextTiming`]); without usable text (no words, no network) it is exactly the lip-sync
//! without text, and a note says why.

use super::align::{self, AlignConfig, Alignment, mapping::ShapeCostSettings};
use super::frames::FrameView;
use super::transcript::{self, Transcript};
use super::{
    ClassifierKind, LipSyncConfig, LipSyncResult, ReferenceSet, Segment, classify_frames,
    decode_frames, phones, stream_frames,
};
use crate::analysis::{AnalysisConfig, Frame};
use crate::error::Result;

/// One word of the transcript, placed in the audio.
#[derive(Clone, Debug, PartialEq)]
pub struct WordTiming {
    /// Start, seconds. A word the aligner did not find in the audio (skipped) has
    /// `start_s == end_s`, where it would have been, and confidence 0.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// The word as spoken, lower case ("doctor" for "Dr.", "twenty" "one" for "21").
    pub word: String,
    /// 0–1: `exp` of the mean over the word's frames of the aligned phone's log posterior
    /// minus the best phone's (1: the network's best phone is the aligned one on every frame).
    pub confidence: f64,
    /// The aligner's confidence was below its threshold (always for a skipped word).
    pub low_confidence: bool,
}

/// The words and phones of a transcript-mode lip-sync.
#[derive(Clone, Debug, PartialEq)]
pub struct TextTiming {
    /// Every word of the transcript, in order (skipped ones included, zero length).
    pub words: Vec<WordTiming>,
    /// Contiguous phone spans from 0 to the end of the file: ARPAbet without stress
    /// (`AA`…`ZH`), `sil` for a pause; speech the text does not hold gets the phones the
    /// network hears there.
    pub phones: Vec<Segment<String>>,
}

impl TextTiming {
    fn from_alignment(a: &Alignment) -> Self {
        TextTiming {
            words: a
                .words
                .iter()
                .map(|w| WordTiming {
                    start_s: w.start_s,
                    end_s: w.end_s,
                    word: w.word.clone(),
                    confidence: w.confidence,
                    low_confidence: w.low_confidence,
                })
                .collect(),
            phones: a
                .phones
                .iter()
                .map(|p| Segment {
                    start_s: p.start_s,
                    end_s: p.end_s,
                    value: p.phone.name().to_owned(),
                })
                .collect(),
        }
    }
}

/// A transcript-mode lip-sync: the result (its `text` is `None` when the text could not be
/// used) and the notes: text skipped while reading it (unknown symbols), words not found in
/// the audio, and why the text was not used.
#[derive(Clone, Debug, PartialEq)]
pub struct TextLipSync {
    /// The lip-sync.
    pub result: LipSyncResult,
    /// One line each.
    pub notes: Vec<String>,
}

/// [`lipsync_frames`](super::lipsync_frames) with the words known: `text` is read out
/// (numbers, abbreviations, symbols; never an error) and aligned to the network's phone
/// posteriors. A text with no words, a reference set without a network or a classifier other
/// than the network gives the lip-sync without text and a note.
pub fn lipsync_frames_with_text(
    frames: &[Frame],
    analysis: &AnalysisConfig,
    duration_s: f64,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
    text: &str,
) -> Result<TextLipSync> {
    with_transcript(
        &mut { frames },
        analysis,
        duration_s,
        refs,
        config,
        &transcript::pronounce(text),
        &AlignConfig::default(),
        &ShapeCostSettings::default(),
    )
}

/// [`lipsync_file`](super::lipsync_file) with the words known (streamed: the signal is never
/// whole in memory; besides what the lip-sync keeps of each frame, the network's 40 phone
/// log posteriors, 160 bytes a frame, and the aligner's scores built from them). See
/// [`lipsync_frames_with_text`].
pub fn lipsync_file_with_text(
    path: &std::path::Path,
    analysis: AnalysisConfig,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
    text: &str,
) -> Result<TextLipSync> {
    config.validate()?;
    let (mut frames, duration_s) = stream_frames(path, &analysis, refs, config)?;
    with_transcript(
        &mut frames,
        &analysis,
        duration_s,
        refs,
        config,
        &transcript::pronounce(text),
        &AlignConfig::default(),
        &ShapeCostSettings::default(),
    )
}

/// The temperature the network's phone posteriors are divided by before the aligner reads
/// them (temperature scaling, Guo et al. 2017; [`align::PhoneScores::temper`]): the aligner's
/// penalties are in nats of calibrated log probabilities, and a network trained by
/// `lpvox train` is over-confident on a voice it has not heard. 1.75 is where the mean
/// negative log posterior of the labelled phone is lowest on unheard speakers: the seed-1
/// leave-one-speaker-out fold networks, each on its left-out speaker's frames, pooled
/// (`fold_networks_are_calibrated_near_the_network_temperature`, ignored: it needs the fold
/// sets; every speaker's own best lies in 1.5-2.25). It is the acoustic scale 1/1.75 = 0.57
/// for the aligner, which docs/lipsync-model.md sweeps.
pub(crate) const NETWORK_TEMPERATURE: f64 = 1.75;

/// The transcript mode on any frame store: the network's per-frame phone log posteriors
/// ([`super::classify::classify_network_chunks_with_posteriors`]) as [`align::PhoneScores`]
/// (columns put into [`transcript::Phone::ALL`] order, the network's training phone shares as
/// priors, tempered by [`NETWORK_TEMPERATURE`]), aligned to `transcript` ([`align::align`]);
/// then every analysis frame's script class is that of the aligned phone under its centre
/// ([`align::mapping::script_class`]), and
/// the alignment's shape costs ([`align::mapping::shape_costs_into`] at the animation rate,
/// scaled to the 1/60 s units of the acoustic shape costs, [`super::cues::animation_costs`])
/// are added to the network's before the shape decoder. A reference set without a network, or
/// a text the aligner refuses (no words, audio shorter than a pause), gives the lip-sync
/// without text and a note.
#[allow(clippy::too_many_arguments)]
pub(crate) fn with_transcript<F: FrameView>(
    frames: &mut F,
    analysis: &AnalysisConfig,
    duration_s: f64,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
    transcript: &Transcript,
    align_config: &AlignConfig,
    shape_settings: &ShapeCostSettings,
) -> Result<TextLipSync> {
    let mut notes = transcript.notes.clone();
    let uses_network = matches!(
        config.classifier,
        ClassifierKind::Auto | ClassifierKind::Network
    );
    let net = refs.network.as_ref().filter(|_| uses_network);
    let mut lp = Vec::new();
    if net.is_some() {
        lp.reserve_exact(frames.len() * phones::PHONE_COUNT);
    }
    let mut classified = classify_frames(
        frames,
        analysis,
        duration_s,
        refs,
        config,
        net.is_some().then_some(&mut lp),
    )?;
    // The decoders read the frames' timing and script values only.
    let n = frames.len();
    frames.release_coefficients_before(n);
    let Some(net) = net else {
        notes.push(
            "the text was not used: transcript mode needs the network classifier and a reference set with a network"
                .to_owned(),
        );
        return Ok(TextLipSync {
            result: decode_frames(&*frames, classified, analysis, duration_s, config),
            notes,
        });
    };
    let rate = analysis.frame_rate_hz;
    let mut scores =
        align::PhoneScores::from_columns(rate, &phones::PHONES, &lp, Some(&net.phone_prior))?;
    drop(lp);
    scores.temper(NETWORK_TEMPERATURE)?;
    // The file's end, within the span the aligner accepts of the frames' (the last frame
    // may be partial or the grid a little short of the end).
    let span_s = scores.frames() as f64 / rate;
    scores.duration_s = duration_s.clamp(span_s - 0.5 / rate, span_s + 2.0 / rate);
    let alignment = match align::align(&scores, transcript, align_config) {
        Ok(a) => a,
        Err(e) => {
            notes.push(format!("the text was not used: {e}"));
            return Ok(TextLipSync {
                result: decode_frames(&*frames, classified, analysis, duration_s, config),
                notes,
            });
        }
    };
    drop(scores);
    // The script: the aligned phone under each analysis frame's centre.
    let sample_rate = f64::from(analysis.sample_rate_hz);
    let mut span = 0usize;
    for (t, class) in classified.phonemes.iter_mut().enumerate() {
        let centre_s = 0.5 * (frames.start_sample(t) + frames.end_sample(t)) as f64 / sample_rate;
        while span + 1 < alignment.phones.len() && alignment.phones[span].end_s <= centre_s {
            span += 1;
        }
        *class = align::mapping::script_class(alignment.phones[span].phone);
    }
    // The mouth shapes: the alignment's costs on top of the network's, per 1/60 s like them.
    let mut extra = vec![0.0; classified.anim.data.len()];
    let per_sixtieth = ShapeCostSettings {
        mismatch_cost: shape_settings.mismatch_cost * 60.0 / config.fps,
        ..*shape_settings
    };
    align::mapping::shape_costs_into(&alignment, config.fps, &per_sixtieth, &mut extra);
    for (v, e) in classified.anim.data.iter_mut().zip(&extra) {
        *v += e;
    }
    // Every aligned M, B and P of a placed word shows closed lips.
    classified.closures = closure_spans(&alignment);
    notes.extend(
        alignment.notes[transcript.notes.len().min(alignment.notes.len())..]
            .iter()
            .cloned(),
    );
    let mut result = decode_frames(&*frames, classified, analysis, duration_s, config);
    result.text = Some(TextTiming::from_alignment(&alignment));
    Ok(TextLipSync { result, notes })
}

/// The aligned M, B and P (runs of them merged) of every placed word, low-confidence ones too:
/// leaving those out missed a closure in 10 of every 100 on the held-out voices and in 7 LOSO,
/// for 1 false one in 100 fewer (docs/lipsync-model.md, "Closures of doubtful words").
fn closure_spans(alignment: &Alignment) -> Vec<(f64, f64)> {
    let mut spans: Vec<(f64, f64)> = Vec::new();
    for p in &alignment.phones {
        if !(p.word.is_some() && p.phone.shape() == super::Shape::A) {
            continue;
        }
        match spans.last_mut() {
            Some(last) if (last.1 - p.start_s).abs() < 1e-9 => last.1 = p.end_s,
            _ => spans.push((p.start_s, p.end_s)),
        }
    }
    spans
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Analyzer;
    use crate::lipsync::cues::animation_frames;
    use crate::lipsync::tests::with_network;
    use crate::lipsync::{lipsync_file, lipsync_frames};

    /// Transcript mode (issue 11) wires the network's posteriors through the aligner into the
    /// script and the mouth shapes: with the alignment's shape costs made overwhelming, the
    /// cues are the aligned phones' shapes, and every analysis frame's script class is its
    /// aligned phone's; a text with no words, or a set without a network, gives exactly the
    /// lip-sync without text and a note. (The network here is untrained, so this checks the
    /// plumbing, not accuracy.)
    #[test]
    fn transcript_mode_follows_the_alignment() {
        use crate::lipsync::align::mapping::script_class;
        use crate::lipsync::transcript::{Phone, pronounce};
        let path = std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/samples/slt-fox-16k-s16.wav"
        ));
        let audio = crate::read_audio(path).unwrap();
        let refs = &with_network();
        let config = LipSyncConfig {
            classifier: ClassifierKind::Network,
            ..LipSyncConfig::default()
        };
        let analysis_config = config.analysis_for(refs);
        let at_rate = crate::audio::resample(&audio, analysis_config.sample_rate_hz).unwrap();
        let analysis = Analyzer::new(analysis_config)
            .unwrap()
            .analyze(&at_rate.samples);
        let duration_s = audio.duration_s();
        let frames = &analysis.frames;
        let text = "The quick brown fox jumps over the lazy dog, then hides in the hat.";
        let strong = ShapeCostSettings {
            // Above even the silence gate's unavailable cost (classify::UNAVAILABLE).
            mismatch_cost: 1e9,
            weight_by_confidence: false,
            unmatched_weight: 1.0,
        };
        let run_with = |text: &str, refs: &ReferenceSet, config: &LipSyncConfig| {
            with_transcript(
                &mut &frames[..],
                &analysis_config,
                duration_s,
                refs,
                config,
                &pronounce(text),
                &AlignConfig::default(),
                &strong,
            )
            .unwrap()
        };
        let run = |text: &str, refs: &ReferenceSet| run_with(text, refs, &config);
        let r = run(text, refs);
        let a = r.result.text.clone().expect("aligned");
        let phone_of = |s: &Segment<String>| Phone::from_arpabet(&s.value).unwrap();
        assert_eq!(a.words.len(), 14);
        assert!(
            (a.phones.last().unwrap().end_s - duration_s).abs()
                < 2.0 / analysis_config.frame_rate_hz
        );
        // The script: each analysis frame's class is its aligned phone's.
        let phone_at = |t_s: f64| {
            a.phones
                .iter()
                .find(|p| p.start_s <= t_s && t_s < p.end_s)
                .unwrap_or(a.phones.last().unwrap())
        };
        let class_at = |t_s: f64| {
            r.result
                .phonemes
                .iter()
                .find(|s| s.start_s <= t_s && t_s < s.end_s)
                .unwrap()
                .value
        };
        for f in frames.iter().take(frames.len() - 1) {
            assert_eq!(
                class_at(f.time_s),
                script_class(phone_of(phone_at(f.time_s))),
                "{}",
                f.time_s
            );
        }
        // The cues: the aligned shapes, but for what the cue timing does to them (a minimum
        // hold of two animation frames, anticipation, stop closures; an untrained network's
        // phones are mostly the 3-frame minimum, shorter than an animation frame): the cue of
        // every animation frame is the shape of a phone aligned within a frame and a half of
        // its centre (or B for a pause short enough to be a stop closure), and of the phone
        // under its centre on most.
        let fps = config.fps;
        let stop_closure_s = refs.network.as_ref().unwrap().decoder.stop_closure_s;
        let n = animation_frames(duration_s, fps);
        let (mut near, mut under) = (0, 0);
        for j in 0..n {
            let c = (j as f64 + 0.5) / fps;
            let cue = r
                .result
                .mouth_cues
                .iter()
                .find(|s| s.start_s <= c && c < s.end_s)
                .map(|s| s.value)
                .unwrap();
            let (a0, a1) = (c - 1.5 / fps, c + 1.5 / fps);
            // The stop-closure rule draws a rest of at most `stop_closure_s` between other
            // shapes as B (cues::stop_closures); the cue timing may stretch it by a frame.
            let closure = |p: &Segment<String>| {
                cue == crate::lipsync::Shape::B
                    && p.value == "sil"
                    && p.end_s - p.start_s <= stop_closure_s + 2.0 / fps
            };
            if a.phones.iter().any(|p| {
                p.start_s < a1 && p.end_s > a0 && (phone_of(p).shape() == cue || closure(p))
            }) {
                near += 1;
            }
            if phone_of(phone_at(c)).shape() == cue {
                under += 1;
            }
        }
        eprintln!(
            "of {n} animation frames, the cue is a shape aligned within 1.5 frames on {near}, the shape under the centre on {under}"
        );
        assert_eq!(near, n);
        assert!(under as f64 >= 0.85 * n as f64, "{under} of {n}");
        // Without usable text: the plain lip-sync, and a note saying why.
        let plain = lipsync_frames(frames, &analysis_config, duration_s, refs, &config).unwrap();
        let empty = run(" ... ", refs);
        assert!(empty.result.text.is_none());
        assert_eq!(empty.result, plain);
        assert!(
            empty.notes.iter().any(|n| n.contains("no words")),
            "{:?}",
            empty.notes
        );
        let no_net = ReferenceSet {
            network: None,
            ..refs.clone()
        };
        let gmm = LipSyncConfig {
            classifier: ClassifierKind::Auto,
            ..config
        };
        let r = run_with(text, &no_net, &gmm);
        assert!(r.result.text.is_none());
        assert!(r.notes.iter().any(|n| n.contains("needs the network")));
        assert_eq!(
            r.result,
            lipsync_frames(frames, &analysis_config, duration_s, &no_net, &gmm).unwrap()
        );
    }

    /// The streamed transcript mode (the network's posteriors collected chunk by chunk as the
    /// frame table releases its blocks) gives the whole-file transcript mode's result, words
    /// and phones; its words are in order, inside the file, and the phones tile it.
    #[test]
    fn streamed_transcript_mode_equals_the_whole_file_one() {
        let path = std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/samples/slt-fox-16k-s16.wav"
        ));
        let audio = crate::read_audio(path).unwrap();
        let refs = &with_network();
        let config = LipSyncConfig::default();
        let analysis_config = config.analysis_for(refs);
        let at_rate = crate::audio::resample(&audio, analysis_config.sample_rate_hz).unwrap();
        let analysis = Analyzer::new(analysis_config)
            .unwrap()
            .analyze(&at_rate.samples);
        let text = "The quick brown fox jumps over the lazy dog.";
        let whole = lipsync_frames_with_text(
            &analysis.frames,
            &analysis_config,
            audio.duration_s(),
            refs,
            &config,
            text,
        )
        .unwrap();
        let streamed = lipsync_file_with_text(path, analysis_config, refs, &config, text).unwrap();
        assert_eq!(streamed, whole);
        let timing = whole.result.text.as_ref().expect("aligned");
        let words: Vec<&str> = timing.words.iter().map(|w| w.word.as_str()).collect();
        assert_eq!(
            words,
            [
                "the", "quick", "brown", "fox", "jumps", "over", "the", "lazy", "dog"
            ]
        );
        for w in timing.words.windows(2) {
            assert!(w[0].end_s <= w[1].start_s + 1e-9, "{w:?}");
        }
        for w in &timing.words {
            assert!(0.0 <= w.start_s && w.start_s <= w.end_s && w.end_s <= audio.duration_s());
            assert!((0.0..=1.0).contains(&w.confidence));
        }
        assert_eq!(timing.phones[0].start_s, 0.0);
        for p in timing.phones.windows(2) {
            assert_eq!(p[0].end_s, p[1].start_s);
        }
        assert!((timing.phones.last().unwrap().end_s - audio.duration_s()).abs() < 0.03);
        // Without text the streamed lip-sync has no timing, and with it the same frames.
        let plain = lipsync_file(path, analysis_config, refs, &config).unwrap();
        assert!(plain.text.is_none());
        assert_eq!(plain.frames, whole.result.frames);
    }

    /// Measures [`NETWORK_TEMPERATURE`]: each seed-1 fold network of the leave-one-speaker-out
    /// evaluation scores its left-out speaker's frames, and the mean negative log posterior of
    /// the labelled phone (at each frame's centre) is lowest near the constant, pooled, and
    /// for every speaker within 1.25-2.5. Ignored: it needs the fold sets, e.g.
    /// `LPVOX_FOLD_SETS=/tmp/lm2/models/syn/seed-1 cargo test --release --lib
    /// fold_networks_are_calibrated -- --ignored --nocapture` (docs/lipsync-model.md).
    #[test]
    #[ignore = "needs the fold sets of lpvox eval --loso (LPVOX_FOLD_SETS) and the shared speech"]
    fn fold_networks_are_calibrated_near_the_network_temperature() {
        use crate::lipsync::data::{find_sets, read_labelled};
        use crate::lipsync::transcript::Phone;
        let Some(sets) = std::env::var_os("LPVOX_FOLD_SETS").map(std::path::PathBuf::from) else {
            eprintln!("skipped: set LPVOX_FOLD_SETS to a folder of <speaker>.json fold sets");
            return;
        };
        let Some(speech) = align::testdata::speech_dir(
            "fold_networks_are_calibrated_near_the_network_temperature",
        ) else {
            return;
        };
        let utterances = read_labelled(&find_sets(&speech).unwrap()).unwrap();
        let temperatures = [1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0, 4.0];
        let config = LipSyncConfig {
            classifier: ClassifierKind::Network,
            ..LipSyncConfig::default()
        };
        let mut pooled = vec![0.0; temperatures.len()];
        let mut pooled_frames = 0usize;
        let mut speakers: Vec<&str> = utterances.iter().map(|u| u.speaker.as_str()).collect();
        speakers.sort();
        speakers.dedup();
        let best_of = |nll: &[f64]| {
            temperatures[(0..nll.len())
                .min_by(|&i, &j| nll[i].total_cmp(&nll[j]))
                .unwrap()]
        };
        for speaker in speakers {
            let refs = ReferenceSet::load(&sets.join(format!("{speaker}.json"))).unwrap();
            let analysis = config.analysis_for(&refs);
            let mut nll = vec![0.0; temperatures.len()];
            let mut n = 0usize;
            for u in utterances.iter().filter(|u| u.speaker == speaker) {
                let (mut frames, duration_s) =
                    crate::lipsync::stream_frames(&u.wav, &analysis, &refs, &config).unwrap();
                let mut lp = Vec::new();
                classify_frames(
                    &mut frames,
                    &analysis,
                    duration_s,
                    &refs,
                    &config,
                    Some(&mut lp),
                )
                .unwrap();
                // The labelled phone (in Phone::ALL order) at each frame's centre.
                let rate = analysis.frame_rate_hz;
                let labels: Vec<Option<usize>> = (0..lp.len() / phones::PHONE_COUNT)
                    .map(|t| Phone::from_arpabet(u.phone_at((t as f64 + 0.5) / rate)))
                    .map(|p| p.map(|p| p.index()))
                    .collect();
                let scores =
                    align::PhoneScores::from_columns(rate, &phones::PHONES, &lp, None).unwrap();
                for (k, &temperature) in temperatures.iter().enumerate() {
                    let mut tempered = scores.clone();
                    tempered.temper(temperature).unwrap();
                    for (t, label) in labels.iter().enumerate() {
                        if let Some(label) = label {
                            nll[k] -= tempered.row(t)[*label];
                        }
                    }
                }
                n += labels.iter().flatten().count();
            }
            for (p, v) in pooled.iter_mut().zip(&nll) {
                *p += v;
            }
            pooled_frames += n;
            let mean: Vec<f64> = nll.iter().map(|v| v / n as f64).collect();
            eprintln!(
                "{speaker}: {n} frames, best temperature {}, mean NLL {mean:.3?}",
                best_of(&mean)
            );
            assert!((1.25..=2.5).contains(&best_of(&mean)), "{speaker}");
        }
        let mean: Vec<f64> = pooled.iter().map(|v| v / pooled_frames as f64).collect();
        eprintln!(
            "pooled: {pooled_frames} frames, best temperature {}, mean NLL {mean:.3?}",
            best_of(&mean)
        );
        assert!((best_of(&mean) - NETWORK_TEMPERATURE).abs() <= 0.25);
    }
}
