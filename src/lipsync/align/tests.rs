//! The aligner's tests: exact recovery of known boundaries, the search against a full-trellis
//! reference, the shared speech set's word boundaries from noisy scores, wrong transcripts,
//! bad input, and a speed run (ignored; see [`speed_of_a_20_minute_file`]).

use std::collections::BTreeMap;

use super::graph::{self, Graph};
use super::testdata::{self, BRIEF_NOISE, Boundaries, Noise};
use super::*;
use crate::lipsync::transcript::pronounce;

const RATE: f64 = 100.0;

/// Frame index of a time on the 100 frames/s grid.
fn frame(t_s: f64) -> i64 {
    (t_s * RATE).round() as i64
}

/// The path's cost recomputed from its states: emissions plus every transition's cost, node
/// routes between states found by relaxing the nodes from the state alone.
fn path_cost(graph: &Graph, emissions: &Emissions<'_>, path: &[u32]) -> f64 {
    let gaps = graph.words() + 1;
    let mut emis = [0.0; PHONES + 1];
    let nodes_from = |from: Option<u32>| -> Vec<f64> {
        let mut d = vec![f64::INFINITY; graph.len()];
        if let Some(s) = from {
            d[s as usize] = 0.0;
        }
        let mut n = vec![f64::INFINITY; graph.nodes()];
        for g in 0..gaps {
            super::viterbi::relax_gap_for_tests(graph, g, from.is_none() && g == 0, &d, &mut n);
        }
        n
    };
    let mut total = 0.0;
    for (t, &s) in path.iter().enumerate() {
        emissions.row_into(t, &mut emis);
        let st = graph.states[s as usize];
        total += emis[st.emit as usize];
        let step = if t == 0 {
            let n = nodes_from(None);
            n[st.entry as usize] + st.entry_cost
        } else {
            let p = path[t - 1];
            if (p == s && st.self_loop) || st.prev == p {
                0.0
            } else if st.alt == p {
                st.alt_cost
            } else if st.entry != graph::NONE {
                nodes_from(Some(p))[st.entry as usize] + st.entry_cost
            } else {
                f64::INFINITY
            }
        };
        total += step;
    }
    total + nodes_from(path.last().copied())[graph::exit_node(gaps - 1) as usize]
}

/// The best cost over the full trellis (every state, every frame, no beam): Rabiner's
/// recursion written out plainly.
fn reference_cost(graph: &Graph, emissions: &Emissions<'_>) -> f64 {
    let inf = f64::INFINITY;
    let gaps = graph.words() + 1;
    let relax_nodes = |d: &[f64], n: &mut [f64], start: bool| {
        for node in 0..graph.nodes() as u32 {
            let mut best = if start && node == 0 { 0.0 } else { inf };
            for p in graph.node_preds(node) {
                let v = if p.node {
                    n[p.from as usize]
                } else {
                    d[p.from as usize]
                };
                best = best.min(v + p.cost);
            }
            n[node as usize] = best;
        }
    };
    let mut d = vec![inf; graph.len()];
    let mut n = vec![inf; graph.nodes()];
    relax_nodes(&d, &mut n, true);
    let mut emis = [0.0; PHONES + 1];
    for t in 0..emissions.frames() {
        emissions.row_into(t, &mut emis);
        let mut next = vec![inf; graph.len()];
        for (s, st) in graph.states.iter().enumerate() {
            let mut best = inf;
            if st.self_loop {
                best = best.min(d[s]);
            }
            if st.prev != graph::NONE {
                best = best.min(d[st.prev as usize]);
            }
            if st.alt != graph::NONE {
                best = best.min(d[st.alt as usize] + st.alt_cost);
            }
            if st.entry != graph::NONE {
                best = best.min(n[st.entry as usize] + st.entry_cost);
            }
            next[s] = best + emis[st.emit as usize];
        }
        d = next;
        n.fill(inf);
        relax_nodes(&d, &mut n, false);
    }
    n[graph::exit_node(gaps - 1) as usize]
}

/// Aligns, and checks the result's invariants.
fn align_checked(scores: &PhoneScores, transcript: &Transcript, config: &AlignConfig) -> Alignment {
    let a = align(scores, transcript, config).expect("alignment");
    check_alignment(&a, scores, transcript);
    a
}

/// The invariants of every alignment: phones contiguous from 0 to the end, words in order and
/// inside the file, phones inside their words, confidences in 0–1.
fn check_alignment(a: &Alignment, scores: &PhoneScores, transcript: &Transcript) {
    assert_eq!(a.words.len(), transcript.words.len());
    assert!(!a.phones.is_empty());
    assert_eq!(a.phones[0].start_s, 0.0);
    assert!((a.phones.last().unwrap().end_s - scores.duration_s).abs() < 1e-9);
    for pair in a.phones.windows(2) {
        assert_eq!(pair[0].end_s, pair[1].start_s);
    }
    for p in &a.phones {
        assert!(p.start_s < p.end_s, "{p:?}");
        // A word's phone is one of the pronunciation chosen; silence is in no word.
        if let Some(i) = p.word {
            let w = &a.words[i];
            assert!(!w.skipped);
            assert!(w.start_s <= p.start_s && p.end_s <= w.end_s + 1e-9);
            let pron = &transcript.words[i].pronunciations[w.variant.unwrap()];
            assert!(pron.contains(&p.phone), "{p:?} not in {pron:?}");
        }
    }
    let mut last_end = 0.0;
    for (i, w) in a.words.iter().enumerate() {
        assert_eq!(w.word, transcript.words[i].text);
        assert!((0.0..=1.0).contains(&w.confidence));
        assert!(
            w.start_s >= last_end - 1e-9,
            "word {i} {w:?} before {last_end}"
        );
        assert!(w.end_s <= scores.duration_s + 1e-9);
        if w.skipped {
            assert_eq!(w.start_s, w.end_s);
            assert!(w.low_confidence && w.variant.is_none());
        } else {
            assert!(w.start_s < w.end_s);
            assert!(w.variant.is_some());
        }
        last_end = w.end_s;
    }
}

/// (a) Scores from a known phone sequence with noise (the right phone wins 90 % of frames, a
/// confusable or random phone the others, blurred over ±1 frame): every word and phone boundary comes back
/// within one frame, and the search's path is the full trellis's best. (With blur, runs of a
/// neighbour's phone past a boundary move it by what the scores say: test (b).)
#[test]
fn known_sequences_come_back_within_one_frame() {
    let noise = Noise {
        p_correct: 0.9,
        p_confusable: 0.5,
        blur: 1,
    };
    let mut worst_phone = 0i64;
    let mut phone_boundaries = 0usize;
    for seed in 0..4u64 {
        let (text, labels, spans) = testdata::synthetic(40, seed);
        let transcript = pronounce(&text);
        let scores = testdata::noisy_scores(&labels, &noise, RATE, 100 + seed);
        let config = AlignConfig::default();
        let a = align_checked(&scores, &transcript, &config);
        for (i, (w, &(first, end))) in a.words.iter().zip(&spans).enumerate() {
            assert!(!w.skipped, "seed {seed} word {i}");
            assert!(
                (frame(w.start_s) - first as i64).abs() <= 1
                    && (frame(w.end_s) - end as i64).abs() <= 1,
                "seed {seed} word {i} {:?}: {}..{} vs {first}..{end}",
                w.word,
                frame(w.start_s),
                frame(w.end_s)
            );
            assert_eq!(w.variant, Some(0));
            assert!(w.confidence > 0.5, "{w:?}");
        }
        // Every labelled phone boundary inside the words.
        let mut truth: Vec<(usize, Phone)> = Vec::new();
        for &(first, end) in &spans {
            let mut t = first;
            while t < end {
                truth.push((t, labels[t]));
                while t < end && labels[t] == truth.last().unwrap().1 {
                    t += 1;
                }
            }
        }
        let got: Vec<(i64, Phone)> = a
            .phones
            .iter()
            .filter(|p| p.word.is_some())
            .map(|p| (frame(p.start_s), p.phone))
            .collect();
        assert_eq!(got.len(), truth.len(), "seed {seed}");
        for (g, t) in got.iter().zip(&truth) {
            assert_eq!(g.1, t.1);
            worst_phone = worst_phone.max((g.0 - t.0 as i64).abs());
            phone_boundaries += 1;
        }
        // No unmatched speech, and the path is the best one.
        assert!(
            a.phones
                .iter()
                .all(|p| p.word.is_some() || p.phone == Phone::Sil)
        );
        let d = graph::Durations {
            phone: 3,
            silence: 3,
            garbage: 5,
        };
        let g = Graph::build(&transcript, &d, &config);
        let e = Emissions::new(&scores, &config);
        let best = reference_cost(&g, &e);
        assert!(
            (a.cost - best).abs() < 1e-6 * best.abs(),
            "{} vs {best}",
            a.cost
        );
    }
    assert!(
        worst_phone <= 1,
        "a phone boundary {worst_phone} frames off"
    );
    assert!(phone_boundaries > 400);
}

/// The checkpoint interval, the beam (when it holds the best path) and the window cap (when
/// wide enough) do not change the path; a narrow beam costs at most a little.
#[test]
fn checkpoints_and_beam_do_not_change_the_path() {
    let (text, labels, _) = testdata::synthetic(60, 7);
    let transcript = pronounce(&text);
    let scores = testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, 8);
    let base = AlignConfig::default();
    let reference = align_checked(&scores, &transcript, &base);
    for k in [1usize, 2, 7, 64, 1000, 1_000_000] {
        let c = AlignConfig {
            checkpoint_frames: Some(k),
            ..base
        };
        let a = align_checked(&scores, &transcript, &c);
        assert_eq!(a.phones, reference.phones, "checkpoints every {k}");
        assert_eq!(a.words, reference.words);
        assert_eq!(a.cost, reference.cost);
        if k <= labels.len() {
            assert!(a.stats.checkpoint_bytes > 0 || k >= labels.len());
        }
    }
    let wide = AlignConfig {
        beam: 1e6,
        max_window_states: 10_000_000,
        ..base
    };
    let a = align_checked(&scores, &transcript, &wide);
    assert_eq!(a.cost, reference.cost);
    assert_eq!(a.phones, reference.phones);
    assert!(a.stats.mean_window > 3.0 * reference.stats.mean_window);
    // The path's cost recomputed from its states.
    let d = graph::Durations {
        phone: 3,
        silence: 3,
        garbage: 5,
    };
    let g = Graph::build(&transcript, &d, &base);
    let e = Emissions::new(&scores, &base);
    let path = viterbi::search(&g, &e, &viterbi::SearchSettings::from(&base)).unwrap();
    let recomputed = path_cost(&g, &e, &path.states);
    assert!(
        (recomputed - path.cost).abs() < 1e-6 * path.cost,
        "{recomputed} vs {}",
        path.cost
    );
    // The narrowest beam keeps one state a frame, which can strand the path before the end:
    // the search is redone with a wider one, and the result is still an alignment.
    let tiny = AlignConfig { beam: 1e-3, ..base };
    let a = align_checked(&scores, &transcript, &tiny);
    assert!(a.cost >= reference.cost);
    // A beam of 5 nats loses the best path somewhere but still aligns.
    let narrow = AlignConfig { beam: 5.0, ..base };
    let a = align_checked(&scores, &transcript, &narrow);
    assert!(a.cost >= reference.cost);
    assert!(a.stats.mean_window < reference.stats.mean_window);
}

/// The search memory stays within the documented bound `16·T + 8·(W + 2G)·T/K + (W + 2G)·K`
/// (plus the block offsets), and far below back-pointers for every frame.
#[test]
fn search_memory_stays_within_the_documented_bound() {
    let (text, labels, _) = testdata::synthetic(600, 3);
    let transcript = pronounce(&text);
    let scores = testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, 4);
    let a = align_checked(&scores, &transcript, &AlignConfig::default());
    let s = a.stats;
    let t = s.frames;
    assert!(t > 20_000, "{t} frames");
    assert_eq!(s.checkpoint_frames, (t as f64).sqrt().ceil() as usize);
    // W + 2G: the window and, generously, the nodes of every gap it could touch.
    let w = s.peak_window + 2 * 64;
    let k = s.checkpoint_frames;
    let bound = 16 * (t + 1) + 8 * w * (t / k + 1) + (w + 8) * (k + 1) + 16 * t / k;
    assert!(s.memory_bytes() <= bound, "{} > {bound}", s.memory_bytes());
    // Checkpoints and back-pointers against a back-pointer byte per kept state of every
    // frame (the window is narrow here, so the 16 bytes a frame of bounds dominate).
    let full = (s.mean_window * t as f64) as usize;
    let held = s.checkpoint_bytes + s.back_pointer_bytes;
    assert!(held * 10 < full, "{held} vs {full}");
    assert!(s.peak_window < 2000, "{s:?}");
}

/// A word of the text that is not in the audio is skipped and the rest aligned as without
/// it; speech not in the text (an ad-lib) is left unmatched and the words around it keep
/// their places; a replaced word gets a low confidence.
#[test]
fn extra_missing_and_replaced_words_do_not_derail_the_rest() {
    let (text, labels, spans) = testdata::synthetic(30, 11);
    let scores = testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, 12);
    let config = AlignConfig::default();
    let words: Vec<&str> = text.split(' ').collect();
    let exact = |a: &Alignment, keep: &[usize]| {
        let mut off = 0i64;
        for (w, &i) in a.words.iter().filter(|w| !w.skipped).zip(keep) {
            let (first, end) = spans[i];
            off = off
                .max((frame(w.start_s) - first as i64).abs())
                .max((frame(w.end_s) - end as i64).abs());
        }
        off
    };
    let right = align_checked(&scores, &pronounce(&text), &config);
    let all: Vec<usize> = (0..30).collect();
    let base_off = exact(&right, &all);
    // An extra word in the text.
    let mut extra = words.clone();
    extra.insert(15, "xylophone");
    let a = align_checked(&scores, &pronounce(&extra.join(" ")), &config);
    assert!(a.words[15].skipped, "{:?}", a.words[15]);
    assert_eq!(a.words.iter().filter(|w| w.skipped).count(), 1);
    assert!(exact(&a, &all) <= base_off.max(2));
    assert!(
        a.notes.iter().any(|n| n.contains("1 of 31 words")),
        "{:?}",
        a.notes
    );
    // A word of the audio missing from the text: its speech is unmatched.
    let mut missing = words.clone();
    missing.remove(10);
    let a = align_checked(&scores, &pronounce(&missing.join(" ")), &config);
    let keep: Vec<usize> = (0..30).filter(|&i| i != 10).collect();
    assert!(a.words.iter().all(|w| !w.skipped));
    assert!(exact(&a, &keep) <= base_off.max(2), "{}", exact(&a, &keep));
    let (first, end) = spans[10];
    let unmatched: usize = a
        .phones
        .iter()
        .filter(|p| p.word.is_none() && p.phone != Phone::Sil)
        .map(|p| (frame(p.end_s) - frame(p.start_s)) as usize)
        .sum();
    assert!(
        unmatched + 4 >= end - first && unmatched <= end - first + 4,
        "{unmatched} unmatched frames for a word of {}",
        end - first
    );
    assert!(a.notes.iter().any(|n| n.contains("matched no word")));
    // A replaced word: skipped or aligned with a low confidence; the words not next to it
    // stay put, and its neighbours stay inside their own audio and the replaced word's (a
    // neighbour's phones may fit the unmatched speech better than the garbage model does:
    // "or" after a replaced "long" takes long's A O N G as a long A O; with "part" replaced,
    // the "are" before it fits the A R of "part" as well as its own audio).
    for r in [5, 12, 20, 23] {
        let mut replaced = words.clone();
        replaced[r] = "banana";
        let a = align_checked(&scores, &pronounce(&replaced.join(" ")), &config);
        let w = &a.words[r];
        assert!(w.skipped || w.low_confidence, "{w:?}");
        let far: Vec<usize> = (0..30).filter(|&i| i + 1 < r || i > r + 1).collect();
        let view = Alignment {
            words: far.iter().map(|&i| a.words[i].clone()).collect(),
            ..a.clone()
        };
        assert!(exact(&view, &far) <= base_off.max(2), "word {r} replaced");
        let inside = |w: &AlignedWord, from: usize, to: usize| {
            frame(w.start_s) >= from as i64 - 2 && frame(w.end_s) <= to as i64 + 2
        };
        let (before, after) = (&a.words[r - 1], &a.words[r + 1]);
        assert!(inside(before, spans[r - 1].0, spans[r].1), "{before:?}");
        assert!(inside(after, spans[r].0, spans[r + 1].1), "{after:?}");
    }
    let confident = right.words.iter().filter(|w| !w.low_confidence).count();
    assert!(confident >= 28, "{confident} of 30 right words confident");
}

/// Word boundaries pooled and per speaker.
type SeedResult = (Boundaries, BTreeMap<String, Boundaries>);

/// Word boundaries of every utterance aligned with `pronounce(text)` over the brief's noisy
/// scores (noise seed `seed`): pooled and per speaker.
fn shared_boundaries(
    utterances: &[testdata::Utterance],
    config: &AlignConfig,
    seed: u64,
) -> SeedResult {
    shared_boundaries_with(utterances, config, &BRIEF_NOISE, seed)
}

/// [`shared_boundaries`] with other noise.
fn shared_boundaries_with(
    utterances: &[testdata::Utterance],
    config: &AlignConfig,
    noise: &Noise,
    seed: u64,
) -> SeedResult {
    let mut pooled = Boundaries::default();
    let mut speakers: BTreeMap<String, Boundaries> = BTreeMap::new();
    for (i, u) in utterances.iter().enumerate() {
        let labels = testdata::frame_labels(&u.phones, RATE, u.duration_s);
        let mut scores = testdata::noisy_scores(&labels, noise, RATE, 1000 * seed + i as u64);
        scores.duration_s = u.duration_s;
        let transcript = pronounce(&u.text);
        let a = align_checked(&scores, &transcript, config);
        let b = testdata::score_words(&a, &u.words, &|_| true);
        pooled.add(&b);
        speakers.entry(u.speaker.clone()).or_default().add(&b);
    }
    (pooled, speakers)
}

/// (b) The shared speech set's labels as noisy scores (the brief's noise: the right phone wins
/// 70 % of frames, a confusable or random one otherwise, blurred ±2 frames), aligned with
/// `pronounce(text)` of metadata.tsv: the share of labelled word starts and ends within 20 and
/// 50 ms, per speaker and pooled, mean over three noise seeds.
#[test]
fn shared_set_word_boundaries_from_noisy_scores() {
    let Some(dir) = testdata::speech_dir("shared_set_word_boundaries_from_noisy_scores") else {
        return;
    };
    let utterances = testdata::load_utterances(&dir);
    assert!(utterances.len() >= 70);
    let config = AlignConfig::default();
    let per_seed: Vec<SeedResult> = (0..3)
        .map(|seed| shared_boundaries(&utterances, &config, seed))
        .collect();
    let stats = |f: &dyn Fn(&SeedResult) -> f64| {
        let v: Vec<f64> = per_seed.iter().map(f).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let (lo, hi) = v
            .iter()
            .fold((1.0f64, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
        (mean, lo, hi)
    };
    let line = |name: &str, f20: (f64, f64, f64), f50: (f64, f64, f64), paired: f64| {
        eprintln!(
            "{name:>12}  within 20 ms {:.3} ({:.3}-{:.3})  within 50 ms {:.3} ({:.3}-{:.3})  paired {paired:.3}",
            f20.0, f20.1, f20.2, f50.0, f50.1, f50.2
        );
    };
    let speakers: Vec<String> = per_seed[0].1.keys().cloned().collect();
    let mut worst50 = 1.0f64;
    for s in &speakers {
        let f20 = stats(&|r| r.1[s].share_20());
        let f50 = stats(&|r| r.1[s].share_50());
        let b = &per_seed[0].1[s];
        line(s, f20, f50, b.paired as f64 / b.total as f64);
        worst50 = worst50.min(f50.0);
    }
    let f20 = stats(&|r| r.0.share_20());
    let f50 = stats(&|r| r.0.share_50());
    let b = &per_seed[0].0;
    line("pooled", f20, f50, b.paired as f64 / b.total as f64);
    eprintln!(
        "{} labelled boundaries; 3 noise seeds, mean (min-max)",
        b.total
    );
    // Measured: pooled 0.989 within 20 ms, 0.995 within 50 ms; worst speaker 0.963 (aew,
    // whose unpaired words — metadata text and word labels that differ — count as misses).
    assert!(f20.0 >= 0.97, "pooled within 20 ms {:.3}", f20.0);
    assert!(f50.0 >= 0.98, "pooled within 50 ms {:.3}", f50.0);
    assert!(worst50 >= 0.94, "worst speaker within 50 ms {worst50:.3}");
}

/// (b, harder) How the shared set's word boundaries degrade as the scores get worse than the
/// brief's: the right phone winning 50 % and 35 % of frames, blurred ±3 frames (a network
/// whose posteriors lag and smear). Pooled over the set, mean of three noise seeds, and the
/// worst speaker; floors a little under what was measured (noise seeds 10-12: 0.986 / 0.994 /
/// aew 0.963 with the brief's noise; 0.950 / 0.989 / aew 0.963 at 50 %; 0.870 / 0.963 / aew
/// 0.907 at 35 %, within 20 ms / within 50 ms / worst speaker within 50 ms).
#[test]
fn shared_set_word_boundaries_with_noisier_scores() {
    let Some(dir) = testdata::speech_dir("shared_set_word_boundaries_with_noisier_scores") else {
        return;
    };
    let utterances = testdata::load_utterances(&dir);
    let config = AlignConfig::default();
    // (noise, floor within 20 ms, floor within 50 ms pooled, floor within 50 ms worst speaker)
    let cases = [
        (BRIEF_NOISE, 0.97, 0.98, 0.94),
        (
            Noise {
                p_correct: 0.5,
                p_confusable: 0.5,
                blur: 3,
            },
            0.93,
            0.98,
            0.94,
        ),
        (
            Noise {
                p_correct: 0.35,
                p_confusable: 0.5,
                blur: 3,
            },
            0.84,
            0.94,
            0.88,
        ),
    ];
    for (noise, floor20, floor50, floor_worst) in cases {
        let runs: Vec<SeedResult> = (0..3)
            .map(|seed| shared_boundaries_with(&utterances, &config, &noise, 10 + seed))
            .collect();
        let mean = |f: &dyn Fn(&SeedResult) -> f64| runs.iter().map(f).sum::<f64>() / 3.0;
        let f20 = mean(&|r| r.0.share_20());
        let f50 = mean(&|r| r.0.share_50());
        let (worst, worst_name) = runs[0]
            .1
            .keys()
            .map(|k| (mean(&|r| r.1[k].share_50()), k.clone()))
            .fold((1.0, String::new()), |a, b| if b.0 < a.0 { b } else { a });
        eprintln!(
            "right phone wins {:.0} %, blur ±{}: within 20 ms {f20:.3}, within 50 ms {f50:.3}, worst speaker {worst_name} {worst:.3} (50 ms)",
            100.0 * noise.p_correct,
            noise.blur
        );
        assert!(f20 >= floor20, "{noise:?}: within 20 ms {f20:.3}");
        assert!(f50 >= floor50, "{noise:?}: within 50 ms {f50:.3}");
        assert!(worst >= floor_worst, "{noise:?}: worst speaker {worst:.3}");
    }
}

/// Word boundaries of the shared set spoken with other pronunciations (see
/// [`shared_set_word_boundaries_with_other_pronunciations`]), noise seed `seed`, pooled.
fn accent_boundaries(
    utterances: &[testdata::Utterance],
    config: &AlignConfig,
    seed: u64,
) -> Boundaries {
    accent_boundaries_with(utterances, config, (0.15, 0.05), seed)
}

/// [`accent_boundaries`] with `(p_substitute, p_delete)`.
fn accent_boundaries_with(
    utterances: &[testdata::Utterance],
    config: &AlignConfig,
    (p_substitute, p_delete): (f64, f64),
    seed: u64,
) -> Boundaries {
    let mut b = Boundaries::default();
    let mut skipped = 0usize;
    for (i, u) in utterances.iter().enumerate() {
        let spoken = testdata::perturb_pronunciation(
            &u.phones,
            p_substitute,
            p_delete,
            500 * seed + i as u64,
        );
        let labels = testdata::frame_labels(&spoken, RATE, u.duration_s);
        let mut scores =
            testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, 7000 + 500 * seed + i as u64);
        scores.duration_s = u.duration_s;
        let transcript = pronounce(&u.text);
        let a = align_checked(&scores, &transcript, config);
        skipped += a.words.iter().filter(|w| w.skipped).count();
        b.add(&testdata::score_words(&a, &u.words, &|_| true));
    }
    if seed == 0 {
        eprintln!("  (seed 0: {skipped} words skipped)");
    }
    b
}

/// Tuning aid, not a test: the garbage and skip penalties against the brief's noise, other
/// pronunciations and wrong transcripts, one seed each.
/// `cargo test --release --lib lipsync::align::tests::penalty_sweep -- --ignored --nocapture`
#[test]
#[ignore = "tuning sweep: run with --ignored --nocapture"]
fn penalty_sweep() {
    let Some(dir) = testdata::speech_dir("penalty_sweep") else {
        return;
    };
    let utterances = testdata::load_utterances(&dir);
    for garbage in [2.0, 3.0, 4.0, 6.0] {
        for skip in [20.0, 40.0] {
            let config = AlignConfig {
                garbage_penalty_per_frame: garbage,
                skip_penalty: skip,
                ..AlignConfig::default()
            };
            let right = shared_boundaries(&utterances, &config, 0).0;
            let accent = accent_boundaries(&utterances, &config, 0);
            let w = wrong_transcript_metrics(&utterances, &config, 77);
            eprintln!(
                "garbage {garbage} skip {skip}: right text {:.3}/{:.3}, accents {:.3}/{:.3}, wrong text kept words {:.3}/{:.3} (right {:.3}/{:.3}), visemes {:.3} -> {:.3}, wrong words low {:.3}, kept low {:.3}",
                right.share_20(),
                right.share_50(),
                accent.share_20(),
                accent.share_50(),
                w.wrong_b.share_20(),
                w.wrong_b.share_50(),
                w.right_b.share_20(),
                w.right_b.share_50(),
                w.right_v as f64 / w.frames as f64,
                w.wrong_v as f64 / w.frames as f64,
                w.replaced_low as f64 / w.replaced_n.max(1) as f64,
                w.kept_low as f64 / w.kept_n.max(1) as f64,
            );
        }
    }
}

/// (b, accents) The shared set's labels spoken "otherwise" than the dictionary reads the text
/// ([`testdata::perturb_pronunciation`]: phones substituted by a random phone, phones dropped),
/// then the brief's noise: the word boundaries the transcript gives, pooled, mean of three
/// seeds. Measured: 15 % substituted 0.895 within 20 ms / 0.930 within 50 ms; 5 % dropped
/// 0.938 / 0.970; both 0.846 / 0.899 (against 0.986 / 0.995 as the dictionary says). A random
/// substitute with a sharp posterior is the worst case: at a word's edge next to a pause, the
/// pause and the word's own phone fit its frames equally badly, so the boundary may fall
/// anywhere in it (and a drop moves the audible start). The penalties barely matter here (the
/// `penalty_sweep` tuning run: 0.889-0.903 within 50 ms for garbage 2-6 nats a frame, skip
/// 20-40); a real network's substitute keeps some of the dictionary phone's probability.
#[test]
fn shared_set_word_boundaries_with_other_pronunciations() {
    let Some(dir) = testdata::speech_dir("shared_set_word_boundaries_with_other_pronunciations")
    else {
        return;
    };
    let utterances = testdata::load_utterances(&dir);
    let config = AlignConfig::default();
    for (p, floor20, floor50) in [
        ((0.15, 0.0), 0.87, 0.91),
        ((0.0, 0.05), 0.92, 0.95),
        ((0.15, 0.05), 0.82, 0.88),
    ] {
        let pooled: Vec<Boundaries> = (0..3)
            .map(|seed| accent_boundaries_with(&utterances, &config, p, seed))
            .collect();
        let f20 = pooled.iter().map(Boundaries::share_20).sum::<f64>() / 3.0;
        let f50 = pooled.iter().map(Boundaries::share_50).sum::<f64>() / 3.0;
        eprintln!(
            "{:.0} % of phones substituted, {:.0} % dropped, the brief's noise: within 20 ms {f20:.3}, within 50 ms {f50:.3}",
            100.0 * p.0,
            100.0 * p.1
        );
        assert!(f20 >= floor20, "{p:?}: within 20 ms {f20:.3}");
        assert!(f50 >= floor50, "{p:?}: within 50 ms {f50:.3}");
    }
}

/// Frames whose aligned phone's mouth shape is the label's (the viseme accuracy of the
/// alignment's phones), counted and total.
fn viseme_frames(a: &Alignment, labels: &[Phone]) -> (usize, usize) {
    let mut right = 0;
    let mut i = 0;
    for (t, l) in labels.iter().enumerate() {
        let c = (t as f64 + 0.5) / RATE;
        while i + 1 < a.phones.len() && a.phones[i].end_s <= c {
            i += 1;
        }
        if a.phones[i].phone.shape() == l.shape() {
            right += 1;
        }
    }
    (right, labels.len())
}

/// What a wrong transcript costs, summed over the utterances.
#[derive(Clone, Copy, Debug, Default)]
struct WrongMetrics {
    /// Boundaries of the words kept, aligned with the right and the wrong text.
    right_b: Boundaries,
    wrong_b: Boundaries,
    /// Frames of the right mouth shape, right and wrong text, of `frames`.
    right_v: usize,
    wrong_v: usize,
    frames: usize,
    /// Replaced or inserted words flagged low-confidence, of all; the same for kept words.
    replaced_low: usize,
    replaced_n: usize,
    kept_low: usize,
    kept_n: usize,
}

/// Each utterance's labelled words as the text, and the same with one word in five replaced,
/// one deleted and one inserted (noise seed `seed`).
fn wrong_transcript_metrics(
    utterances: &[testdata::Utterance],
    config: &AlignConfig,
    seed: u64,
) -> WrongMetrics {
    const OTHER: [&str; 6] = [
        "banana",
        "telephone",
        "quickly",
        "yesterday",
        "purple",
        "garden",
    ];
    let (mut right_b, mut wrong_b) = (Boundaries::default(), Boundaries::default());
    let (mut right_v, mut wrong_v, mut frames) = (0usize, 0usize, 0usize);
    let (mut replaced_low, mut replaced_n, mut kept_low, mut kept_n) = (0, 0, 0, 0);
    for (i, u) in utterances.iter().enumerate() {
        let labels = testdata::frame_labels(&u.phones, RATE, u.duration_s);
        let mut scores = testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, seed + i as u64);
        scores.duration_s = u.duration_s;
        let words: Vec<&str> = u.words.iter().map(|w| w.2.as_str()).collect();
        let n = words.len();
        // Which labelled words are replaced (every fifth from the third) and deleted (the
        // middle one, or the next not replaced), and where a word is inserted (a third in).
        let replaced: Vec<bool> = (0..n).map(|j| j % 5 == 2).collect();
        let mut deleted = n / 2;
        while deleted < n && replaced[deleted] {
            deleted += 1;
        }
        let mut wrong: Vec<String> = Vec::new();
        let mut origin: Vec<Option<usize>> = Vec::new();
        for (j, w) in words.iter().enumerate() {
            if j == n / 3 {
                wrong.push("elephant".to_owned());
                origin.push(None);
            }
            if j == deleted && n >= 3 {
                continue;
            }
            if replaced[j] {
                let r = OTHER[(i + j) % OTHER.len()];
                wrong.push(if r == *w { "orange" } else { r }.to_owned());
                origin.push(None);
            } else {
                wrong.push((*w).to_owned());
                origin.push(Some(j));
            }
        }
        let keep = |j: usize| !(replaced[j] || (j == deleted && n >= 3));
        let right = align_checked(&scores, &pronounce(&words.join(" ")), config);
        let wrong_t = pronounce(&wrong.join(" "));
        let wrong_a = align(&scores, &wrong_t, config).expect("a wrong transcript never fails");
        check_alignment(&wrong_a, &scores, &wrong_t);
        right_b.add(&testdata::score_words(&right, &u.words, &keep));
        wrong_b.add(&testdata::score_words(&wrong_a, &u.words, &keep));
        right_v += viseme_frames(&right, &labels).0;
        wrong_v += viseme_frames(&wrong_a, &labels).0;
        frames += labels.len();
        if wrong_t.words.len() == origin.len() {
            for (w, o) in wrong_a.words.iter().zip(&origin) {
                match o {
                    None => {
                        replaced_n += 1;
                        replaced_low += usize::from(w.low_confidence);
                    }
                    Some(_) => {
                        kept_n += 1;
                        kept_low += usize::from(w.low_confidence);
                    }
                }
            }
        }
    }
    WrongMetrics {
        right_b,
        wrong_b,
        right_v,
        wrong_v,
        frames,
        replaced_low,
        replaced_n,
        kept_low,
        kept_n,
    }
}

/// (c) A wrong transcript — one word in five replaced by another, one word deleted, one
/// inserted — built from each file's labelled words: word boundaries of the words left as
/// they were, and the viseme accuracy of every frame, against the right transcript's; never
/// fails.
#[test]
fn wrong_transcripts_cost_little() {
    let Some(dir) = testdata::speech_dir("wrong_transcripts_cost_little") else {
        return;
    };
    let utterances = testdata::load_utterances(&dir);
    let m = wrong_transcript_metrics(&utterances, &AlignConfig::default(), 77);
    let WrongMetrics {
        right_b,
        wrong_b,
        right_v,
        wrong_v,
        frames,
        replaced_low,
        replaced_n,
        kept_low,
        kept_n,
    } = m;
    let (rv, wv) = (
        right_v as f64 / frames as f64,
        wrong_v as f64 / frames as f64,
    );
    eprintln!(
        "kept words' boundaries within 20 ms: right text {:.3}, wrong text {:.3}; within 50 ms: {:.3}, {:.3} ({} boundaries)",
        right_b.share_20(),
        wrong_b.share_20(),
        right_b.share_50(),
        wrong_b.share_50(),
        right_b.total
    );
    eprintln!("viseme frames: right text {rv:.3}, wrong text {wv:.3} ({frames} frames)");
    eprintln!(
        "low confidence: {replaced_low} of {replaced_n} replaced or inserted words, {kept_low} of {kept_n} kept words"
    );
    // Measured (seed 77): 0.994 → 0.960 within 50 ms, 0.983 → 0.933 within 20 ms, visemes
    // 0.973 → 0.932; 345 of 346 wrong words and 21 of 1000 kept ones low-confidence.
    assert!(right_b.share_50() - wrong_b.share_50() <= 0.05);
    assert!(right_b.share_20() - wrong_b.share_20() <= 0.07);
    assert!(rv - wv <= 0.06, "viseme accuracy {rv:.3} → {wv:.3}");
    assert!(replaced_low as f64 >= 0.95 * replaced_n as f64);
    assert!(kept_low as f64 <= 0.04 * kept_n as f64);
}

/// (d) Bad input: an empty transcript, no frames, too few frames, non-numbers in the scores
/// and bad settings are errors naming the problem; a text far longer than the audio is
/// aligned as far as it fits, with a note.
#[test]
fn bad_input_gives_an_error_or_a_degraded_alignment_with_a_note() {
    let config = AlignConfig::default();
    let (text, labels, _) = testdata::synthetic(5, 1);
    let scores = testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, 2);
    let message = |r: Result<Alignment>| r.unwrap_err().to_string();
    let m = message(align(&scores, &pronounce(""), &config));
    assert!(m.contains("transcript") && m.contains("no words"), "{m}");
    let m = message(align(&scores, &pronounce("\u{1f600} ..."), &config));
    assert!(m.contains("no words"), "{m}");
    let empty = PhoneScores::new(RATE, vec![]).unwrap();
    assert!(message(align(&empty, &pronounce(&text), &config)).contains("0 frames"));
    let two = PhoneScores::new(RATE, scores.log_posteriors[..2 * PHONES].to_vec()).unwrap();
    assert!(message(align(&two, &pronounce(&text), &config)).contains("at least 3 frames"));
    for bad in [f64::NAN, f64::INFINITY] {
        let mut s = scores.clone();
        s.log_posteriors[7 * PHONES + 3] = bad;
        let m = message(align(&s, &pronounce(&text), &config));
        assert!(m.contains("frame 7 phone AO"), "{m}");
    }
    let mut s = scores.clone();
    s.log_posteriors[7 * PHONES + 3] = f64::NEG_INFINITY;
    align_checked(&s, &pronounce(&text), &config);
    assert!(PhoneScores::new(RATE, vec![0.0; 41]).is_err());
    assert!(PhoneScores::new(0.0, vec![]).is_err());
    let mut s = scores.clone();
    s.duration_s = 100.0;
    assert!(message(align(&s, &pronounce(&text), &config)).contains("duration"));
    let bad = AlignConfig {
        beam: f64::NAN,
        ..config
    };
    assert!(message(align(&scores, &pronounce(&text), &bad)).contains("beam"));
    // 300 words on half a second: degraded, with a note, never a panic.
    let (long_text, _, _) = testdata::synthetic(300, 5);
    let short = PhoneScores::new(RATE, scores.log_posteriors[..50 * PHONES].to_vec()).unwrap();
    let t = pronounce(&long_text);
    let a = align_checked(&short, &t, &config);
    let aligned = a.words.iter().filter(|w| !w.skipped).count();
    assert!(aligned <= 50 / 3, "{aligned} words on 50 frames");
    assert!(
        a.notes
            .iter()
            .any(|n| n.contains("the text needs at least")),
        "{:?}",
        a.notes
    );
    assert!(a.notes.iter().any(|n| n.contains("were skipped")));
}

/// A model's own column order (the network's: silence first, then ARPAbet) is put into
/// [`Phone::ALL`] order, values and priors alike; a wrong column list is an error naming it.
#[test]
fn scores_in_a_models_column_order_are_reordered() {
    // The network of issue 10 (src/lipsync/phones.rs on its branch): sil, then alphabetical.
    let mut columns: Vec<&str> = vec!["sil"];
    columns.extend(Phone::ALL.iter().map(|p| p.name()).filter(|p| *p != "sil"));
    let frames = 3;
    // Value of frame t, column j: t * 100 + j, so every cell says where it came from.
    let rows: Vec<f32> = (0..frames * PHONES)
        .map(|i| -((i / PHONES) as f32 * 100.0 + (i % PHONES) as f32))
        .collect();
    let shares: Vec<f64> = (0..PHONES).map(|j| (j + 1) as f64).collect();
    let s = PhoneScores::from_columns(RATE, &columns, &rows, Some(&shares)).unwrap();
    assert_eq!(s.frames(), frames);
    let total: f64 = shares.iter().sum();
    for (j, name) in columns.iter().enumerate() {
        let q = Phone::from_arpabet(name).unwrap().index();
        for t in 0..frames {
            assert_eq!(
                s.row(t)[q],
                -(t as f64 * 100.0 + j as f64),
                "{name} frame {t}"
            );
        }
        let prior = s.log_priors.unwrap()[q];
        assert!((prior - ((j + 1) as f64 / total).ln()).abs() < 1e-12);
    }
    // Silence: column 0 of the model, the last of Phone::ALL.
    assert_eq!(s.row(1)[Phone::Sil.index()], -100.0);
    assert_eq!(s.row(1)[Phone::AA.index()], -101.0);
    let message = |r: Result<PhoneScores>| r.unwrap_err().to_string();
    let mut twice = columns.clone();
    twice[5] = "AA1";
    assert!(
        message(PhoneScores::from_columns(RATE, &twice, &rows, None)).contains("AA is named twice")
    );
    let mut unknown = columns.clone();
    unknown[7] = "spn";
    assert!(message(PhoneScores::from_columns(RATE, &unknown, &rows, None)).contains("column 7"));
    assert!(PhoneScores::from_columns(RATE, &columns[..39], &rows, None).is_err());
    assert!(PhoneScores::from_columns(RATE, &columns, &rows[..41], None).is_err());
    assert!(PhoneScores::from_columns(RATE, &columns, &rows, Some(&shares[..39])).is_err());
    let mut negative = shares.clone();
    negative[0] = -1.0;
    assert!(PhoneScores::from_columns(RATE, &columns, &rows, Some(&negative)).is_err());
    // A phone never seen in training keeps a finite log prior.
    let mut zero = shares.clone();
    zero[3] = 0.0;
    let s = PhoneScores::from_columns(RATE, &columns, &rows, Some(&zero)).unwrap();
    assert!(s.log_priors.unwrap().iter().all(|v| v.is_finite()));
}

/// Dividing the posteriors by the priors (scaled likelihoods) favours the rarer phone where
/// the posteriors tie.
#[test]
fn prior_division_favours_the_rarer_phone_on_a_tie() {
    use Phone::*;
    let transcript = Transcript {
        words: vec![crate::lipsync::transcript::Word {
            text: "uh".to_owned(),
            span: 0..2,
            pronunciations: vec![vec![AH], vec![IH]],
            source: crate::lipsync::transcript::PronunciationSource::Dictionary,
        }],
        notes: vec![],
    };
    let mut rows = Vec::new();
    for t in 0..30 {
        let mut row = [LOG_FLOOR; PHONES];
        if (10..20).contains(&t) {
            row[AH.index()] = 0.5f64.ln();
            row[IH.index()] = 0.5f64.ln();
        } else {
            row[Sil.index()] = 0.0;
        }
        rows.extend_from_slice(&row);
    }
    let mut scores = PhoneScores::new(RATE, rows).unwrap();
    let mut priors = [(1.0f64 / 40.0).ln(); PHONES];
    priors[AH.index()] = 0.2f64.ln();
    scores.log_priors = Some(priors);
    let plain = align_checked(&scores, &transcript, &AlignConfig::default());
    assert_eq!(plain.words[0].variant, Some(0));
    let scaled = AlignConfig {
        prior_weight: 1.0,
        ..AlignConfig::default()
    };
    let a = align_checked(&scores, &transcript, &scaled);
    assert_eq!(a.words[0].variant, Some(1));
    assert_eq!(
        (frame(a.words[0].start_s), frame(a.words[0].end_s)),
        (10, 20)
    );
    // Both are full confidence: the aligned phone ties the best.
    assert!((a.words[0].confidence - 1.0).abs() < 1e-12);
}

proptest::proptest! {
    #![proptest_config(crate::test_support::proptest_config(96))]
    /// (d) Random scores (some −∞), random short texts, random minimum durations and
    /// checkpoint intervals: an error exactly when the text has no words or the audio is
    /// shorter than a pause; otherwise an alignment whose invariants hold and whose cost is the
    /// full trellis's best when the beam is wide.
    #[test]
    fn any_scores_and_text_align_without_panicking(
        frames in 0usize..90,
        seed in proptest::prelude::any::<u64>(),
        words in proptest::collection::vec(
            proptest::sample::select(vec![
                "a", "the", "robot", "says", "hello", "zorblax", "1999", "", "...", "\u{1f600}",
                "I", "read", "Dr.", "mmm", "x", "strengths",
            ]),
            0..8,
        ),
        min_phone_ms in 10u32..60,
        checkpoint in 1usize..20,
        wide in proptest::prelude::any::<bool>(),
    ) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
        let mut data = Vec::with_capacity(frames * PHONES);
        for _ in 0..frames {
            let temp = rng.random_range(0.1..5.0);
            let raw: Vec<f64> = (0..PHONES).map(|_| rng.random::<f64>() * temp).collect();
            let norm = raw.iter().map(|v| v.exp()).sum::<f64>().ln();
            for v in raw {
                data.push(if rng.random_range(0..20) == 0 { f64::NEG_INFINITY } else { v - norm });
            }
        }
        let scores = PhoneScores::new(RATE, data).unwrap();
        let text = words.join(" ");
        let transcript = pronounce(&text);
        let config = AlignConfig {
            min_phone_s: f64::from(min_phone_ms) / 1000.0,
            checkpoint_frames: Some(checkpoint),
            beam: if wide { 1e7 } else { 30.0 },
            ..AlignConfig::default()
        };
        let r = align(&scores, &transcript, &config);
        let too_short = frames < 3;
        if transcript.words.is_empty() || too_short {
            proptest::prop_assert!(r.is_err());
        } else {
            let a = r.unwrap();
            check_alignment(&a, &scores, &transcript);
            if wide {
                let d = graph::Durations {
                    phone: AlignConfig::frames(config.min_phone_s, RATE),
                    silence: 3,
                    garbage: 5,
                };
                let g = Graph::build(&transcript, &d, &config);
                let e = Emissions::new(&scores, &config);
                let best = reference_cost(&g, &e);
                proptest::prop_assert!((a.cost - best).abs() <= 1e-9 * best.abs().max(1.0), "{} vs {}", a.cost, best);
            }
        }
    }
}

/// Thread CPU time (Linux `/proc/thread-self/schedstat`).
fn thread_cpu() -> Option<std::time::Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(std::time::Duration::from_nanos(ns))
}

/// Speed on a 20-minute file at 100 frames/s with its text (about 3000 words): median thread
/// CPU time of 5 alignments after a warm-up, as × real time; and of `pronounce` of the text.
/// A benchmark, not a test (it asserts nothing on time): the module is crate-private, so a
/// `benches/` target cannot reach it yet.
/// `cargo test --release --lib lipsync::align::tests::speed -- --ignored --nocapture`
#[test]
#[ignore = "benchmark: run with --ignored --nocapture"]
fn speed_of_a_20_minute_file() {
    // Synthetic utterances of 100 words (about 40 s each), joined, to 20 minutes.
    let mut text = String::new();
    let mut labels: Vec<Phone> = Vec::new();
    let mut seed = 0;
    while labels.len() < 120_000 - 4000 {
        let (t, l, _) = testdata::synthetic(100, 9000 + seed);
        seed += 1;
        text.push_str(&t);
        text.push(' ');
        labels.extend_from_slice(&l);
    }
    let seconds = labels.len() as f64 / RATE;
    let harsh = Noise {
        p_correct: 0.35,
        p_confusable: 0.5,
        blur: 3,
    };
    // Scores that say nothing of the text: every frame's winner random (the wrong file).
    let unrelated = Noise {
        p_correct: 0.0,
        p_confusable: 0.0,
        blur: 3,
    };
    for (name, noise) in [
        ("brief's noise", BRIEF_NOISE),
        ("35 %, ±3 noise", harsh),
        ("unrelated scores", unrelated),
    ] {
        eprintln!("{name}:");
        speed_run(&text, &labels, seconds, &noise);
    }
}

/// One speed measurement of [`speed_of_a_20_minute_file`].
fn speed_run(text: &str, labels: &[Phone], seconds: f64, noise: &Noise) {
    let scores = testdata::noisy_scores(labels, noise, RATE, 1);
    let median = |f: &mut dyn FnMut()| {
        f();
        let mut times: Vec<f64> = (0..5)
            .map(|_| {
                let start = thread_cpu().unwrap();
                f();
                (thread_cpu().unwrap() - start).as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        times[2]
    };
    let config = AlignConfig::default();
    let transcript = pronounce(text);
    let mut last = None;
    let t_align = median(&mut || last = Some(align(&scores, &transcript, &config).unwrap()));
    let t_text = median(&mut || {
        std::hint::black_box(pronounce(text));
    });
    let a = last.unwrap();
    let s = a.stats;
    eprintln!(
        "{seconds:.0} s, {} words, {} states; align {t_align:.3} s CPU = {:.0}x real time; pronounce {t_text:.3} s; both {:.0}x",
        transcript.words.len(),
        s.states,
        seconds / t_align,
        seconds / (t_align + t_text)
    );
    eprintln!(
        "window mean {:.0} peak {} states; {} state updates/frame; memory: bounds {} KB, checkpoints {} KB (every {} frames), back-pointers {} KB",
        s.mean_window,
        s.peak_window,
        s.state_updates / s.frames as u64,
        s.bound_bytes / 1024,
        s.checkpoint_bytes / 1024,
        s.checkpoint_frames,
        s.back_pointer_bytes / 1024
    );
    eprintln!(
        "skipped {} words",
        a.words.iter().filter(|w| w.skipped).count()
    );
}

/// Temperature scaling keeps each frame's winner and its rows normalised, flattens them for a
/// temperature above 1, and aligns exactly as the acoustic scale 1/T does on the raw scores
/// (every path emits one state per frame, so the per-frame normaliser cancels): the same
/// phones and words. A confidence, exp of the mean log margin of the posteriors, is the raw
/// one to the power 1/T: calibrated posteriors are less sure of every word.
#[test]
fn tempered_scores_align_as_the_inverse_acoustic_scale() {
    let (text, labels, _) = testdata::synthetic(12, 5);
    let raw = testdata::noisy_scores(&labels, &BRIEF_NOISE, RATE, 6);
    let log_sum = |row: &[f64]| row.iter().map(|v| v.exp()).sum::<f64>().ln();
    let mut same = raw.clone();
    same.temper(1.0).unwrap();
    for (a, b) in same.log_posteriors.iter().zip(&raw.log_posteriors) {
        assert!((a - b).abs() < 1e-9, "{a} {b}");
    }
    let temperature = 1.75;
    let mut hot = raw.clone();
    hot.temper(temperature).unwrap();
    let argmax = |row: &[f64]| {
        (0..PHONES)
            .max_by(|&i, &j| row[i].total_cmp(&row[j]))
            .unwrap()
    };
    for (h, r) in hot
        .log_posteriors
        .chunks_exact(PHONES)
        .zip(raw.log_posteriors.chunks_exact(PHONES))
    {
        assert!(log_sum(h).abs() < 1e-9);
        assert_eq!(argmax(h), argmax(r));
        // Flatter: the winner's probability falls, the loser's rises.
        let (top, low) = (
            argmax(r),
            (0..PHONES).min_by(|&i, &j| r[i].total_cmp(&r[j])).unwrap(),
        );
        assert!(h[top] <= r[top] + 1e-12 && h[low] >= r[low] - 1e-12);
    }
    let transcript = pronounce(&text);
    let tempered = align_checked(&hot, &transcript, &AlignConfig::default());
    let scaled = align_checked(
        &raw,
        &transcript,
        &AlignConfig {
            acoustic_scale: 1.0 / temperature,
            ..AlignConfig::default()
        },
    );
    assert_eq!(tempered.phones, scaled.phones);
    for (a, b) in tempered.words.iter().zip(&scaled.words) {
        assert_eq!(
            (a.start_s, a.end_s, a.variant),
            (b.start_s, b.end_s, b.variant)
        );
        assert!((a.confidence - b.confidence.powf(1.0 / temperature)).abs() < 1e-9);
    }
    // −∞ stays −∞; a bad temperature is an error naming it.
    let mut inf = raw.clone();
    inf.log_posteriors[3] = f64::NEG_INFINITY;
    inf.temper(2.0).unwrap();
    assert_eq!(inf.log_posteriors[3], f64::NEG_INFINITY);
    assert!(log_sum(&inf.log_posteriors[..PHONES]).abs() < 1e-9);
    for bad in [0.0, -1.0, f64::NAN, 100.0] {
        let m = raw.clone().temper(bad).unwrap_err().to_string();
        assert!(m.contains("posterior temperature"), "{m}");
    }
}
