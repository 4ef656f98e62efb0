//! The F0 path: one F0 per voiced frame by Viterbi over each voiced run (Praat's octave and
//! octave-jump costs), decided a frame at a time.

use super::{
    FramePitch, MAX_CANDIDATES, MAX_UNDECIDED_FRAMES, OCTAVE_COST, OCTAVE_JUMP_COST, PitchCandidate,
};

/// Picks one F0 per voiced frame by Viterbi over each run of consecutive voiced frames.
///
/// Local score: strength + OCTAVE_COST · log2(F0 / f0_min). Transition cost:
/// OCTAVE_JUMP_COST · |log2(F0₁ / F0₂)| · (0.01 s / frame step), as in Praat's path finder.
/// Frames that are voiced but have no candidate come out unvoiced (`None`).
#[cfg(test)]
pub fn track_f0(
    pitch: &[FramePitch],
    voiced: &[bool],
    frame_step_s: f64,
    f0_min_hz: f64,
) -> Vec<Option<f64>> {
    let mut path = F0Path::new(frame_step_s, f0_min_hz);
    let mut out = Vec::with_capacity(pitch.len());
    for (p, &v) in pitch.iter().zip(voiced) {
        path.push(p, v, &mut out);
    }
    path.finish(&mut out);
    out
}

/// [`track_f0`] a frame at a time: a run's frames are decided when it ends or when every
/// surviving path through it agrees on them (as [`VoicingPath`]). A frame's first
/// [`MAX_CANDIDATES`] candidates are considered (the tracker gives no more).
#[derive(Clone, Debug)]
pub struct F0Path {
    jump: f64,
    f0_min_hz: f64,
    /// Best score into each candidate of the run's last frame, and the next frame's scratch.
    total: Vec<f64>,
    next_total: Vec<f64>,
    /// The undecided frames of the current run: their candidate F0s and back-pointers.
    nodes: std::collections::VecDeque<F0Node>,
    /// Fixed-lag mode ([`F0Path::with_lag`]).
    lag: Option<usize>,
}

/// One undecided frame of an F0 run.
#[derive(Clone, Copy, Debug)]
struct F0Node {
    f0: [f64; MAX_CANDIDATES],
    back: [u8; MAX_CANDIDATES],
    len: u8,
}

impl F0Path {
    /// An empty path for frames `frame_step_s` apart, F0 searched from `f0_min_hz`.
    pub fn new(frame_step_s: f64, f0_min_hz: f64) -> Self {
        F0Path {
            jump: OCTAVE_JUMP_COST * (0.01 / frame_step_s),
            f0_min_hz,
            total: Vec::with_capacity(MAX_CANDIDATES),
            next_total: Vec::with_capacity(MAX_CANDIDATES),
            nodes: std::collections::VecDeque::new(),
            lag: None,
        }
    }

    /// A path whose F0s are final at most `lag` frames after each frame arrives (a fixed-lag
    /// decision, as [`super::VoicingPath::with_lag`]): an open frame then takes its candidate on
    /// the best path into the newest frame.
    pub fn with_lag(frame_step_s: f64, f0_min_hz: f64, lag: usize) -> Self {
        F0Path {
            lag: Some(lag),
            nodes: std::collections::VecDeque::with_capacity(lag + 2),
            ..F0Path::new(frame_step_s, f0_min_hz)
        }
    }

    fn score(&self, c: &PitchCandidate) -> f64 {
        c.strength + OCTAVE_COST * (c.f0_hz / self.f0_min_hz).log2()
    }

    /// Adds the next frame (its candidates and voicing decision); appends to `out` the F0s that
    /// became final, in order.
    pub fn push(&mut self, pitch: &FramePitch, voiced: bool, out: &mut Vec<Option<f64>>) {
        if !voiced || pitch.candidates.is_empty() {
            self.finish(out);
            out.push(None);
            return;
        }
        let candidates = &pitch.candidates[..pitch.candidates.len().min(MAX_CANDIDATES)];
        let mut node = F0Node {
            f0: [0.0; MAX_CANDIDATES],
            back: [0; MAX_CANDIDATES],
            len: candidates.len() as u8,
        };
        for (slot, c) in node.f0.iter_mut().zip(candidates) {
            *slot = c.f0_hz;
        }
        match self.nodes.back() {
            None => {
                self.total.clear();
                for c in candidates {
                    self.total.push(self.score(c));
                }
            }
            Some(prev) => {
                let prev_f0 = &prev.f0[..usize::from(prev.len)];
                self.next_total.clear();
                for (slot, c) in node.back.iter_mut().zip(candidates) {
                    let (arg, val) = prev_f0
                        .iter()
                        .zip(&self.total)
                        .map(|(p, t)| t - self.jump * (c.f0_hz / p).log2().abs())
                        .enumerate()
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                        .unwrap_or((0, 0.0));
                    self.next_total.push(val + self.score(c));
                    *slot = arg as u8;
                }
                std::mem::swap(&mut self.total, &mut self.next_total);
            }
        }
        self.nodes.push_back(node);
        // Frames every survivor agrees on are final.
        let mut states = [0u8; MAX_CANDIDATES];
        let count = self.total.len();
        for (i, s) in states.iter_mut().enumerate().take(count) {
            *s = i as u8;
        }
        let mut met = false;
        for j in (1..self.nodes.len()).rev() {
            let back = &self.nodes[j].back;
            for s in &mut states[..count] {
                *s = back[usize::from(*s)];
            }
            if states[..count].iter().all(|&s| s == states[0]) {
                self.emit_through(j - 1, usize::from(states[0]), out);
                met = true;
                break;
            }
        }
        match self.lag {
            Some(lag) if self.nodes.len() > lag => {
                // Fixed lag: the best path into the newest frame decides the oldest open ones.
                let j = self.nodes.len() - 1 - lag;
                let mut idx = self
                    .total
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(0, |(i, _)| i);
                for i in (j + 1..self.nodes.len()).rev() {
                    idx = usize::from(self.nodes[i].back[idx]);
                }
                self.emit_through(j, idx, out);
            }
            None if !met && self.nodes.len() > MAX_UNDECIDED_FRAMES => self.finish(out),
            _ => {}
        }
    }

    /// Decides the run's frames `0..=j` (relative), frame `j` taking candidate `idx`.
    fn emit_through(&mut self, j: usize, mut idx: usize, out: &mut Vec<Option<f64>>) {
        let start = out.len();
        out.resize(start + j + 1, None);
        for i in (0..=j).rev() {
            let node = &self.nodes[i];
            out[start + i] = Some(node.f0[idx]);
            idx = usize::from(node.back[idx]);
        }
        self.nodes.drain(..=j);
    }

    /// Ends the current run (its best final candidate, traced back); appends its F0s to `out`.
    pub fn finish(&mut self, out: &mut Vec<Option<f64>>) {
        if self.nodes.is_empty() {
            return;
        }
        let idx = self
            .total
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        let last = self.nodes.len() - 1;
        self.emit_through(last, idx, out);
        self.total.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::pitch::voicing::tests::reference_decide_voicing;
    use crate::analysis::pitch::{VoicingPath, decide_voicing};
    use rand::{RngExt, SeedableRng};

    fn reference_track_f0(
        pitch: &[FramePitch],
        voiced: &[bool],
        frame_step_s: f64,
        f0_min_hz: f64,
    ) -> Vec<Option<f64>> {
        let mut out = vec![None; pitch.len()];
        let jump = OCTAVE_JUMP_COST * (0.01 / frame_step_s);
        let score = |c: &PitchCandidate| c.strength + OCTAVE_COST * (c.f0_hz / f0_min_hz).log2();
        let mut n = 0;
        while n < pitch.len() {
            if !voiced[n] || pitch[n].candidates.is_empty() {
                n += 1;
                continue;
            }
            let start = n;
            while n < pitch.len() && voiced[n] && !pitch[n].candidates.is_empty() {
                n += 1;
            }
            // Viterbi over frames start..n.
            let mut total: Vec<f64> = pitch[start].candidates.iter().map(score).collect();
            let mut back: Vec<Vec<usize>> = vec![vec![0; total.len()]];
            for f in start + 1..n {
                let prev_c = &pitch[f - 1].candidates;
                let cur_c = &pitch[f].candidates;
                let mut next_total = Vec::with_capacity(cur_c.len());
                let mut next_back = Vec::with_capacity(cur_c.len());
                for c in cur_c {
                    let (arg, val) = prev_c
                        .iter()
                        .zip(&total)
                        .map(|(p, t)| t - jump * (c.f0_hz / p.f0_hz).log2().abs())
                        .enumerate()
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                        .unwrap_or((0, 0.0));
                    next_total.push(val + score(c));
                    next_back.push(arg);
                }
                total = next_total;
                back.push(next_back);
            }
            let mut idx = total
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0, |(i, _)| i);
            for f in (start..n).rev() {
                out[f] = Some(pitch[f].candidates[idx].f0_hz);
                idx = back[f - start][idx];
            }
        }
        out
    }

    /// `n` frames of random pitch candidates: voicing errors near the threshold in long
    /// stretches either side, so Viterbi paths stay open for a while and then meet.
    fn random_pitch(rng: &mut rand::rngs::ChaCha8Rng, n: usize) -> Vec<FramePitch> {
        let mut e = rng.random_range(0.0..1.0);
        (0..n)
            .map(|_| {
                if rng.random_range(0.0..1.0) < 0.2 {
                    e = rng.random_range(0.0..1.0);
                }
                let k = rng.random_range(0..=MAX_CANDIDATES);
                FramePitch {
                    voicing_error: (e + rng.random_range(-0.1..0.1f64)).clamp(0.0, 1.0),
                    candidates: (0..k)
                        .map(|_| PitchCandidate {
                            f0_hz: 80.0 * 2f64.powf(rng.random_range(0.0..2.3)),
                            strength: rng.random_range(0.0..1.0),
                        })
                        .collect(),
                }
            })
            .collect()
    }

    #[test]
    fn streamed_voicing_and_f0_paths_equal_the_whole_signal_viterbi() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for case in 0..300 {
            let n = rng.random_range(1..400);
            let pitch = random_pitch(&mut rng, n);
            let allowed: Vec<bool> = pitch
                .iter()
                .map(|p| !p.candidates.is_empty() && rng.random_range(0.0..1.0) < 0.95)
                .collect();
            let switch = [0.0, 0.1, 0.5, 3.0][case % 4];
            let want = reference_decide_voicing(&pitch, &allowed, 0.3, switch);
            assert_eq!(
                decide_voicing(&pitch, &allowed, 0.3, switch),
                want,
                "case {case}"
            );
            let want_f0 = reference_track_f0(&pitch, &want, 1.0 / 60.0, 76.9);
            assert_eq!(
                track_f0(&pitch, &want, 1.0 / 60.0, 76.9),
                want_f0,
                "case {case}"
            );
            // A stream decides frames before the end: check it actually does.
            if case == 0 {
                let mut path = VoicingPath::new(0.3, 0.1);
                let mut early = Vec::new();
                for (p, &a) in pitch.iter().zip(&allowed) {
                    path.push(p.voicing_error, a, &mut early);
                }
                assert!(
                    n < 50 || early.len() > n / 2,
                    "{} of {n} decided early",
                    early.len()
                );
            }
        }
    }

    /// Fixed-lag paths: every frame is decided once `lag` more have arrived; a lag longer than
    /// the signal gives the whole-signal paths exactly; a lag of 0 decides each frame as the
    /// plain forward pass's best state.
    #[test]
    fn fixed_lag_paths_decide_within_their_lag() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(12);
        let mut differed = 0;
        for case in 0..200 {
            let n = rng.random_range(1..300);
            let pitch = random_pitch(&mut rng, n);
            let allowed: Vec<bool> = pitch.iter().map(|p| !p.candidates.is_empty()).collect();
            let want = reference_decide_voicing(&pitch, &allowed, 0.3, 0.1);
            for lag in [0usize, 1, 4, 1000] {
                let mut path = VoicingPath::with_lag(0.3, 0.1, lag);
                let mut f0 = F0Path::with_lag(0.01, 76.9, lag);
                let (mut voiced, mut f0s) = (Vec::new(), Vec::new());
                let mut fed = 0;
                for (i, (p, &a)) in pitch.iter().zip(&allowed).enumerate() {
                    path.push(p.voicing_error, a, &mut voiced);
                    assert!(voiced.len() + lag > i, "case {case} lag {lag}: frame {i}");
                    while fed < voiced.len() {
                        f0.push(&pitch[fed], voiced[fed], &mut f0s);
                        fed += 1;
                    }
                    assert!(f0s.len() + 2 * lag > i, "case {case} lag {lag}: F0 of {i}");
                }
                path.finish(&mut voiced);
                while fed < voiced.len() {
                    f0.push(&pitch[fed], voiced[fed], &mut f0s);
                    fed += 1;
                }
                f0.finish(&mut f0s);
                assert_eq!(voiced.len(), n);
                assert_eq!(f0s.len(), n);
                if lag >= n {
                    assert_eq!(voiced, want, "case {case}");
                    assert_eq!(f0s, reference_track_f0(&pitch, &want, 0.01, 76.9));
                } else if voiced != want {
                    differed += 1;
                }
            }
        }
        // Short lags do change some decisions (the test would not notice a lag that is ignored).
        assert!(differed > 10, "{differed}");
    }

    #[test]
    fn viterbi_prefers_a_smooth_track_over_an_isolated_octave_jump() {
        let c = |f0_hz, strength| PitchCandidate { f0_hz, strength };
        let steady = FramePitch {
            voicing_error: 0.1,
            candidates: vec![c(100.0, 0.9), c(200.0, 0.5)],
        };
        // The middle frame's strongest peak is the octave above, barely.
        let jumpy = FramePitch {
            voicing_error: 0.1,
            candidates: vec![c(200.0, 0.91), c(100.0, 0.9)],
        };
        let track = track_f0(&[steady.clone(), jumpy, steady], &[true; 3], 0.01, 77.0);
        assert_eq!(track, vec![Some(100.0); 3]);
        let unvoiced = track_f0(&[FramePitch::default()], &[true], 0.01, 77.0);
        assert_eq!(unvoiced, vec![None]);
    }
}
