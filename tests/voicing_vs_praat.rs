//! The voicing decision at the default threshold (0.3) against Praat's To Pitch on the shared
//! speech set (7 speakers). Praat's decisions are stored in `tests/data/praat_voicing.tsv`,
//! made by `scripts/praat_voicing.py`; the speech itself is read from `../shared/data/speech`
//! (or `$LPVOX_SPEECH_DIR`).

use std::collections::BTreeMap;

#[path = "support/shared.rs"]
mod shared;

use lpvox::{AnalysisConfig, Analyzer, read_audio};

struct Agreement {
    frames: usize,
    agree: usize,
    both_voiced: usize,
    f0_within_20pct: usize,
    f0_within_2pct: usize,
}

#[test]
fn voicing_and_f0_agree_with_praat_on_every_speaker() {
    let Some(dir) = shared::speech_dir("voicing_and_f0_agree_with_praat_on_every_speaker") else {
        return;
    };
    let reference = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/praat_voicing.tsv"
    ))
    .unwrap();
    let mut analyzer = Analyzer::new(AnalysisConfig::default()).unwrap();
    let mut per_speaker: BTreeMap<String, Agreement> = BTreeMap::new();
    for line in reference.lines().filter(|l| !l.starts_with('#')) {
        let cols: Vec<&str> = line.split('\t').collect();
        let (utt, speaker, step, t0) = (
            cols[0],
            cols[1],
            cols[2].parse::<f64>().unwrap(),
            cols[3].parse::<f64>().unwrap(),
        );
        let praat: Vec<f64> = cols[4].split(',').map(|v| v.parse().unwrap()).collect();
        let (folder, name) = utt.split_once('/').unwrap();
        let audio = read_audio(dir.join(folder).join("wav").join(format!("{name}.wav"))).unwrap();
        let analysis = analyzer.analyze_audio(&audio).unwrap();
        let entry = per_speaker.entry(speaker.to_owned()).or_insert(Agreement {
            frames: 0,
            agree: 0,
            both_voiced: 0,
            f0_within_20pct: 0,
            f0_within_2pct: 0,
        });
        for frame in &analysis.frames {
            let i = ((frame.time_s - t0) / step).round();
            if i < 0.0 || i as usize >= praat.len() {
                continue;
            }
            let p = praat[i as usize];
            entry.frames += 1;
            entry.agree += usize::from(frame.voiced == (p > 0.0));
            if let (Some(f0), true) = (frame.f0_hz, p > 0.0) {
                entry.both_voiced += 1;
                entry.f0_within_20pct += usize::from((f0 / p - 1.0).abs() < 0.2);
                entry.f0_within_2pct += usize::from((f0 / p - 1.0).abs() < 0.02);
            }
        }
    }
    let (mut frames, mut agree) = (0, 0);
    let mut worst = 1.0f64;
    let mut worst_f0 = 1.0f64;
    let (mut both, mut within, mut fine) = (0, 0, 0);
    for (speaker, a) in &per_speaker {
        let rate = a.agree as f64 / a.frames as f64;
        eprintln!(
            "{speaker:>10}: voicing agreement {:.3} over {} frames; F0 within 20% of Praat's on {:.3} of {} both-voiced frames",
            rate,
            a.frames,
            a.f0_within_20pct as f64 / a.both_voiced.max(1) as f64,
            a.both_voiced
        );
        frames += a.frames;
        agree += a.agree;
        worst = worst.min(rate);
        worst_f0 = worst_f0.min(a.f0_within_20pct as f64 / a.both_voiced as f64);
        both += a.both_voiced;
        within += a.f0_within_20pct;
        fine += a.f0_within_2pct;
    }
    let pooled_f0 = within as f64 / both as f64;
    eprintln!(
        "F0 within 20% of Praat's: pooled {pooled_f0:.4}, worst speaker {worst_f0:.3}; within 2%: {:.4}",
        fine as f64 / both as f64
    );
    let pooled = agree as f64 / frames as f64;
    eprintln!(
        "pooled voicing agreement {pooled:.4} over {frames} frames; worst speaker {worst:.3}"
    );
    assert_eq!(per_speaker.len(), 7, "all seven speakers scored");
    assert!(pooled >= 0.90, "pooled agreement {pooled}");
    assert!(worst >= 0.90, "worst speaker {worst}");
    // Gross pitch errors (octave jumps) are what the synthesizer would hear.
    assert!(pooled_f0 >= 0.97, "F0 agreement pooled {pooled_f0}");
    assert!(worst_f0 >= 0.95, "F0 agreement worst speaker {worst_f0}");
}
