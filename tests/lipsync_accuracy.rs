//! An honest, cheap accuracy floor: references trained on the four VCTK speakers of the
//! shared speech (British, 4.8 min) score the two CMU ARCTIC speakers (US and Indian English,
//! six files) they never heard, on the evaluator's 10 ms grid. Measured with
//! `lpvox train --data ../shared/data/speech/vctk-4spk -o vctk.json` and
//! `lpvox eval --data ../shared/data/speech/cmu-arctic-samples --refs vctk.json`:
//! shapes 0.553 pooled, strict 0.576, the paper's template matcher 0.363 on shapes. The
//! floors leave room for small changes, not for a broken classifier.

use std::path::PathBuf;

use lpvox::lipsync::data::read_labelled;
use lpvox::lipsync::eval::EvalReport;
use lpvox::lipsync::train::{
    PreparedUtterance, TrainingConfig, prepare_all, prepare_augmented, train,
};
use lpvox::lipsync::{ClassifierKind, LipSyncConfig, lipsync_frames};

fn speech_dir() -> PathBuf {
    let dir = std::env::var_os("LPVOX_SPEECH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../shared/data/speech"
            ))
        });
    assert!(
        dir.is_dir(),
        "the shared speech set is needed at {} (set LPVOX_SPEECH_DIR)",
        dir.display()
    );
    dir
}

#[test]
fn references_trained_on_other_speakers_beat_the_floor_and_the_templates() {
    let dir = speech_dir();
    let config = TrainingConfig::default();
    let train_utts = read_labelled(&[dir.join("vctk-4spk")]).unwrap();
    let test_utts = read_labelled(&[dir.join("cmu-arctic-samples")]).unwrap();
    assert_eq!((train_utts.len(), test_utts.len()), (40, 6));
    let train_set = prepare_augmented(
        &train_utts,
        config.analysis,
        config.augment,
        &config.augment_kinds,
    )
    .unwrap();
    let refs: Vec<&PreparedUtterance> = train_set.iter().collect();
    let set = train(&refs, &config, &["vctk-4spk".into()]).unwrap();
    let test_set = prepare_all(&test_utts, config.analysis).unwrap();
    let score = |classifier| {
        let mut report = EvalReport::new();
        let lipsync = LipSyncConfig {
            classifier,
            ..LipSyncConfig::default()
        };
        for u in &test_set {
            let r = lipsync_frames(&u.frames, &u.analysis, u.duration_s, &set, &lipsync).unwrap();
            report.add(&u.utterance.speaker, &u.utterance.phones, u.duration_s, &r);
        }
        report
    };
    let gmm = score(ClassifierKind::Mixture);
    let template = score(ClassifierKind::Template);
    let shapes = gmm.shapes.accuracy().unwrap();
    let strict = gmm.strict.accuracy().unwrap();
    let template_shapes = template.shapes.accuracy().unwrap();
    eprintln!("shapes {shapes:.3} strict {strict:.3} template shapes {template_shapes:.3}");
    assert!(
        shapes >= 0.50,
        "mouth-shape accuracy {shapes:.3} below the 0.50 floor"
    );
    assert!(
        strict >= 0.50,
        "13-class accuracy {strict:.3} below the 0.50 floor"
    );
    assert!(
        shapes >= template_shapes + 0.10,
        "mixtures {shapes:.3} should clearly beat the templates {template_shapes:.3}"
    );
    // Always drawing the majority shape B scores 0.402 on these files.
    let majority = gmm.shape_confusion[lpvox::lipsync::Shape::B.index()]
        .iter()
        .sum::<usize>() as f64
        / gmm.shapes.frames as f64;
    assert!(
        shapes > majority + 0.10,
        "{shapes:.3} vs majority {majority:.3}"
    );
}
