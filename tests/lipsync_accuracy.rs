//! An honest, cheap accuracy floor: a reduced training on the four VCTK speakers of the shared
//! speech (British, 4.8 min, one augmented copy of each file, four epochs of the network)
//! scores the two CMU ARCTIC speakers (US and Indian English, six files) it never heard, on
//! the evaluator's 10 ms grid. The floors sit below what this reduced run measures (printed
//! by the test) and above what a broken classifier or decoder could reach; the full model's
//! figures are the README's.
//!
//! Skips with one line when the shared speech is not there.

#[path = "support/shared.rs"]
mod shared;

use lpvox::lipsync::training::EvalReport;
use lpvox::lipsync::training::NetTraining;
use lpvox::lipsync::training::read_labelled;
use lpvox::lipsync::training::{
    PreparedUtterance, TrainingConfig, prepare_all, prepare_augmented, train,
};
use lpvox::lipsync::{ClassifierKind, LipSyncConfig, lipsync_frames};

#[test]
fn a_set_trained_on_other_speakers_beats_the_floors_and_the_older_classifiers() {
    let Some(dir) = shared::speech_dir(
        "a_set_trained_on_other_speakers_beats_the_floors_and_the_older_classifiers",
    ) else {
        return;
    };
    let default = TrainingConfig::default();
    let config = TrainingConfig {
        augment: 1,
        network: Some(NetTraining {
            epochs: 4,
            ..default.network.clone().unwrap()
        }),
        ..default
    };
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
        report.pooled()
    };
    let net = score(ClassifierKind::Network);
    let gmm = score(ClassifierKind::Mixture);
    let template = score(ClassifierKind::Template);
    let shapes = net.shapes.accuracy().unwrap();
    let strict = net.strict.accuracy().unwrap();
    let balanced = net.balanced_recall().unwrap();
    let gmm_shapes = gmm.shapes.accuracy().unwrap();
    let template_shapes = template.shapes.accuracy().unwrap();
    eprintln!(
        "network: shapes {shapes:.3}, strict {strict:.3}, balanced recall {balanced:.3}, closures {:?} caught / {:?} false; mixtures {gmm_shapes:.3}; templates {template_shapes:.3}",
        net.closures.caught_rate(),
        net.closures.false_rate()
    );
    assert!(
        shapes >= 0.55,
        "mouth-shape accuracy {shapes:.3} below the 0.55 floor"
    );
    assert!(
        strict >= 0.55,
        "13-class accuracy {strict:.3} below the 0.55 floor"
    );
    // Measured 0.412 when the tempo augmentation re-timed by LP-PSOLA and 0.397 since it
    // re-times by WSOLA (issue 12): a reduced run, so the floor is a sanity floor; always
    // drawing the majority shape scores 1/9 ≈ 0.11.
    assert!(
        balanced >= 0.37,
        "balanced shape recall {balanced:.3} below the 0.37 floor"
    );
    // The six test files hold 12 M/B/P runs of 50 ms or more. This reduced run (one copy,
    // four epochs, four British speakers) catches 3 of them (0.25; the full model catches
    // about 0.66 leaving each speaker out, see docs/lipsync-model.md), so the floor only
    // says that the lips close at all: a decoder that never draws A scores 0.
    assert!(
        net.closures.caught_rate().unwrap() >= 0.2,
        "closures caught {:?}",
        net.closures.caught_rate()
    );
    assert!(
        shapes >= template_shapes + 0.10,
        "the network {shapes:.3} should clearly beat the templates {template_shapes:.3}"
    );
    assert!(
        gmm_shapes >= template_shapes + 0.05,
        "mixtures {gmm_shapes:.3}"
    );
    // Always drawing the majority shape B scores about 0.40 on these files.
    let majority = net.shape_confusion[lpvox::lipsync::Shape::B.index()]
        .iter()
        .sum::<usize>() as f64
        / net.shapes.frames as f64;
    assert!(
        shapes > majority + 0.12,
        "{shapes:.3} vs majority {majority:.3}"
    );
}
