//! Decoders over per-frame label costs: the raw per-frame minimum, and a Viterbi search with a
//! switching cost and a minimum segment length, which removes the one-frame flicker the paper's
//! animator called "too much data".
//!
//! The Viterbi state is (label, frames held so far, capped at the minimum length L): a label can
//! only change from a state that has been held L frames, at the switching cost. The best path
//! minimises Σ_t cost[t][label_t] + switch_cost × (number of changes) subject to every segment
//! (the last included, when the input is at least L frames long) lasting ≥ L frames.

/// Settings of [`viterbi`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViterbiSettings {
    /// Cost added at each change of label.
    pub switch_cost: f64,
    /// Shortest segment, in frames (1 = no constraint).
    pub min_frames: usize,
}

/// Costs of `labels` labels per frame, row-major (`frames × labels`), lower is better.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CostMatrix {
    /// Columns.
    pub labels: usize,
    /// `frames × labels` values.
    pub data: Vec<f64>,
}

impl CostMatrix {
    /// A matrix of zeros.
    pub fn zeros(frames: usize, labels: usize) -> Self {
        CostMatrix {
            labels,
            data: vec![0.0; frames * labels],
        }
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.data.len().checked_div(self.labels).unwrap_or(0)
    }

    /// Costs of frame `t`.
    pub fn row(&self, t: usize) -> &[f64] {
        &self.data[t * self.labels..(t + 1) * self.labels]
    }

    /// Costs of frame `t`, mutable.
    pub fn row_mut(&mut self, t: usize) -> &mut [f64] {
        &mut self.data[t * self.labels..(t + 1) * self.labels]
    }
}

/// The cheapest label of every frame (ties to the lower index).
pub fn frame_decode(costs: &CostMatrix) -> Vec<usize> {
    (0..costs.frames()).map(|t| argmin(costs.row(t))).collect()
}

fn argmin(row: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in row.iter().enumerate() {
        if *v < row[best] {
            best = i;
        }
    }
    best
}

/// The minimum-cost label path with a switching cost and a minimum segment length.
pub fn viterbi(costs: &CostMatrix, settings: &ViterbiSettings) -> Vec<usize> {
    let n = costs.frames();
    let c = costs.labels;
    if n == 0 || c == 0 {
        return Vec::new();
    }
    let l = settings.min_frames.max(1).min(n);
    let states = c * l;
    let idx = |label: usize, held: usize| label * l + (held - 1);
    // Back pointers: predecessor state of every (frame, state).
    let mut back = vec![0u32; n * states];
    let mut score = vec![f64::INFINITY; states];
    let mut next = vec![f64::INFINITY; states];
    for label in 0..c {
        score[idx(label, 1)] = costs.row(0)[label];
    }
    for t in 1..n {
        let row = costs.row(t);
        // Best and second-best label among states held L frames, for the switches.
        let (mut b1, mut b2) = (usize::MAX, usize::MAX);
        for label in 0..c {
            let v = score[idx(label, l)];
            if b1 == usize::MAX || v < score[idx(b1, l)] {
                b2 = b1;
                b1 = label;
            } else if b2 == usize::MAX || v < score[idx(b2, l)] {
                b2 = label;
            }
        }
        let bp = &mut back[t * states..(t + 1) * states];
        for label in 0..c {
            // Enter (label, 1) by switching from another label held L frames.
            let from = if label == b1 { b2 } else { b1 };
            let s1 = idx(label, 1);
            if l == 1 {
                // (label, 1) is also the "held" state: stay or switch.
                let stay = score[s1];
                let switch = if from == usize::MAX {
                    f64::INFINITY
                } else {
                    score[idx(from, 1)] + settings.switch_cost
                };
                if stay <= switch {
                    next[s1] = stay + row[label];
                    bp[s1] = s1 as u32;
                } else {
                    next[s1] = switch + row[label];
                    bp[s1] = idx(from, 1) as u32;
                }
                continue;
            }
            if from == usize::MAX {
                next[s1] = f64::INFINITY;
                bp[s1] = s1 as u32;
            } else {
                next[s1] = score[idx(from, l)] + settings.switch_cost + row[label];
                bp[s1] = idx(from, l) as u32;
            }
            // Advance the hold counter.
            for held in 2..l {
                let s = idx(label, held);
                next[s] = score[idx(label, held - 1)] + row[label];
                bp[s] = idx(label, held - 1) as u32;
            }
            // (label, L): from (label, L − 1) or staying in (label, L).
            let sl = idx(label, l);
            let (stay, up) = (score[sl], score[idx(label, l - 1)]);
            if stay <= up {
                next[sl] = stay + row[label];
                bp[sl] = sl as u32;
            } else {
                next[sl] = up + row[label];
                bp[sl] = idx(label, l - 1) as u32;
            }
        }
        std::mem::swap(&mut score, &mut next);
    }
    // End in a state held L frames (the last segment obeys the minimum too).
    let mut state = (0..c)
        .map(|label| idx(label, l))
        .min_by(|&a, &b| score[a].total_cmp(&score[b]))
        .unwrap_or(0);
    let mut path = vec![0usize; n];
    for t in (0..n).rev() {
        path[t] = state / l;
        if t > 0 {
            state = back[t * states + state] as usize;
        }
    }
    path
}

/// Runs of equal labels: (first frame, one past the last frame, label).
pub fn runs(path: &[usize]) -> Vec<(usize, usize, usize)> {
    let mut out: Vec<(usize, usize, usize)> = Vec::new();
    for (t, &label) in path.iter().enumerate() {
        match out.last_mut() {
            Some(last) if last.2 == label => last.1 = t + 1,
            _ => out.push((t, t + 1, label)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn matrix(rows: &[&[f64]]) -> CostMatrix {
        CostMatrix {
            labels: rows[0].len(),
            data: rows.iter().flat_map(|r| r.iter().copied()).collect(),
        }
    }

    /// Exhaustive minimum over all paths obeying the constraints (small cases only).
    fn brute_force(costs: &CostMatrix, s: &ViterbiSettings) -> f64 {
        let n = costs.frames();
        let c = costs.labels;
        let l = s.min_frames.max(1).min(n);
        let mut best = f64::INFINITY;
        let total = c.pow(n as u32);
        for code in 0..total {
            let path: Vec<usize> = (0..n).map(|t| (code / c.pow(t as u32)) % c).collect();
            let r = runs(&path);
            if r.iter().any(|&(a, b, _)| b - a < l) {
                continue;
            }
            best = best.min(path_cost(costs, &path, s));
        }
        best
    }

    fn path_cost(costs: &CostMatrix, path: &[usize], s: &ViterbiSettings) -> f64 {
        let mut total: f64 = path.iter().enumerate().map(|(t, &k)| costs.row(t)[k]).sum();
        total += s.switch_cost * (runs(path).len() - 1) as f64;
        total
    }

    #[test]
    fn one_frame_flicker_is_removed_and_real_changes_kept() {
        // Label 0 for 6 frames with a one-frame blip of label 1, then label 1 for 6 frames.
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for t in 0..12 {
            let favour_one = t >= 6 || t == 3;
            rows.push(if favour_one {
                vec![1.0, 0.0]
            } else {
                vec![0.0, 1.0]
            });
        }
        let refs: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
        let costs = matrix(&refs);
        let raw = frame_decode(&costs);
        assert_eq!(runs(&raw).len(), 4, "the raw decoder flickers: {raw:?}");
        let s = ViterbiSettings {
            switch_cost: 0.5,
            min_frames: 3,
        };
        let smooth = viterbi(&costs, &s);
        assert_eq!(smooth, [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]);
    }

    #[test]
    fn a_short_run_survives_only_when_min_frames_allows_it() {
        // Label 1 clearly wins for 2 frames in the middle.
        let mut data = Vec::new();
        for t in 0..9 {
            if (4..6).contains(&t) {
                data.extend([5.0, 0.0]);
            } else {
                data.extend([0.0, 5.0]);
            }
        }
        let costs = CostMatrix { labels: 2, data };
        let two = viterbi(
            &costs,
            &ViterbiSettings {
                switch_cost: 0.1,
                min_frames: 2,
            },
        );
        assert_eq!(two, [0, 0, 0, 0, 1, 1, 0, 0, 0]);
        let three = viterbi(
            &costs,
            &ViterbiSettings {
                switch_cost: 0.1,
                min_frames: 3,
            },
        );
        assert!(
            runs(&three).iter().all(|&(a, b, _)| b - a >= 3),
            "{three:?}"
        );
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        #[test]
        fn viterbi_is_optimal_and_respects_the_minimum(
            n in 1usize..7,
            c in 1usize..4,
            l in 1usize..4,
            switch in 0.0f64..2.0,
            seed in any::<u64>(),
        ) {
            use rand::{RngExt, SeedableRng};
            let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
            let costs = CostMatrix {
                labels: c,
                data: (0..n * c).map(|_| rng.random::<f64>() * 3.0).collect(),
            };
            let s = ViterbiSettings { switch_cost: switch, min_frames: l };
            let path = viterbi(&costs, &s);
            prop_assert_eq!(path.len(), n);
            let lmin = l.min(n);
            for (a, b, _) in runs(&path) {
                prop_assert!(b - a >= lmin);
            }
            let got = path_cost(&costs, &path, &s);
            let best = brute_force(&costs, &s);
            prop_assert!((got - best).abs() < 1e-9, "viterbi {} vs best {}", got, best);
        }
    }
}
