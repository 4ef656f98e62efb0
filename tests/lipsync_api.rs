//! The lip-sync's library entry points agree: lip-syncing an `Analysis` made by
//! `Analyzer::analyze_audio` with the lip-sync's own settings gives exactly the result of
//! `lipsync_audio` on the same audio and of `lipsync_file` on its file (one rate converter, one
//! analysis, whichever door the audio comes in by).

use lpvox::Analyzer;
use lpvox::lipsync::{LipSyncConfig, ReferenceSet, lipsync_analysis, lipsync_audio, lipsync_file};

#[test]
fn every_entry_point_gives_the_same_lipsync() {
    let refs = ReferenceSet::builtin();
    for name in [
        "slt-fox-16k-s16.wav",
        "slt-fox-44k1-s24-stereo.wav",
        "slt-fox-16k.flac",
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("samples")
            .join(name);
        let audio = lpvox::read_audio(&path).unwrap();
        for fps in [24.0, 30.0] {
            let config = LipSyncConfig {
                fps,
                ..LipSyncConfig::default()
            };
            let analysis_config = config.analysis_for(refs);
            let analysis = Analyzer::new(analysis_config)
                .unwrap()
                .analyze_audio(&audio)
                .unwrap();
            let from_analysis =
                lipsync_analysis(&analysis, audio.duration_s(), refs, &config).unwrap();
            let from_audio = lipsync_audio(&audio, refs, &config).unwrap();
            let from_file = lipsync_file(&path, analysis_config, refs, &config).unwrap();
            assert!(from_audio.mouth_cues.len() > 5, "{name}: the mouth moves");
            assert_eq!(
                from_analysis.frames, from_audio.frames,
                "{name} at {fps} fps"
            );
            assert_eq!(
                from_analysis.phonemes, from_audio.phonemes,
                "{name} at {fps} fps"
            );
            assert_eq!(
                from_analysis.mouth_cues, from_audio.mouth_cues,
                "{name} at {fps} fps"
            );
            assert_eq!(
                from_file.mouth_cues, from_audio.mouth_cues,
                "{name} at {fps} fps"
            );
            assert_eq!(
                from_file.phonemes, from_audio.phonemes,
                "{name} at {fps} fps"
            );
        }
    }
}
