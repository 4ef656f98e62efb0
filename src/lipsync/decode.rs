//! Decoders over per-frame label costs: the raw per-frame minimum, and a Viterbi search with a
//! switching cost and a minimum segment length, which removes the one-frame flicker the paper's
//! animator called "too much data".
//!
//! The Viterbi state is (label, frames held so far, capped at the minimum length L): a label can
//! only change from a state that has been held L frames, at the switching cost. The best path
//! minimises `Σ_t cost[t][label_t]` + switch_cost × (number of changes) subject to every segment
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

/// The index of the smallest value (ties to the lower index; 0 for an empty row).
pub fn argmin(row: &[f64]) -> usize {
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
    let mut decoder = ViterbiStream::new(costs.labels, n, settings);
    for t in 0..n {
        decoder.push(costs.row(t));
    }
    decoder.finish()
}

/// [`viterbi`] a frame at a time: the forward pass takes each frame's costs as they are
/// computed, so the cost matrix is never held; the back-trace runs at the end.
///
/// Every state has at most two predecessors, so instead of a back pointer per (frame, state)
/// (4 × labels × L bytes a frame) each frame keeps the two best labels held L frames (the only
/// switch sources) and one bit per label: 8 + ⌈labels / 8⌉ bytes a frame, the same path.
#[derive(Clone, Debug)]
pub struct ViterbiStream {
    labels: usize,
    frames: usize,
    /// The minimum length L, capped at the frame count.
    hold: usize,
    switch_cost: f64,
    pushed: usize,
    score: Vec<f64>,
    next: Vec<f64>,
    /// Per frame after the first: the best and second-best label held L frames
    /// (`u32::MAX`: none).
    sources: Vec<[u32; 2]>,
    /// Per frame after the first, a bit per label: the (label, L) state came up from
    /// (label, L − 1) rather than staying (L > 1), or (label, 1) switched (L = 1).
    bits: Vec<u8>,
}

const NONE: u32 = u32::MAX;

/// One forward step of the minimum-hold trellis ([`viterbi`]): state (label, held) for held =
/// 1…`hold` frames, `score` the scores after the last frame, `next` written with those after
/// `row`. A label is entered at held 1 by switching from the best other label held `hold`
/// frames (cost `switch_cost`); held counts up to `hold` and stays there. Returns the best and
/// second-best label held `hold` frames before the step (`usize::MAX`: none). With `bits`,
/// sets a label's bit where its (label, `hold`) state came up from `hold` − 1 rather than
/// staying (or, at `hold` 1, switched): the back-pointers of [`ViterbiStream`]; the live
/// decoder keeps none.
pub(crate) fn forward_step(
    score: &[f64],
    next: &mut [f64],
    row: &[f64],
    hold: usize,
    switch_cost: f64,
    mut bits: Option<&mut [u8]>,
) -> (usize, usize) {
    let (c, l) = (row.len(), hold);
    let idx = |label: usize, held: usize| label * l + (held - 1);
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
    let mut mark = |label: usize| {
        if let Some(bits) = bits.as_deref_mut() {
            bits[label / 8] |= 1 << (label % 8);
        }
    };
    for (label, &cost) in row.iter().enumerate() {
        // Enter (label, 1) by switching from another label held L frames.
        let from = if label == b1 { b2 } else { b1 };
        let s1 = idx(label, 1);
        if l == 1 {
            // (label, 1) is also the "held" state: stay or switch.
            let stay = score[s1];
            let switch = if from == usize::MAX {
                f64::INFINITY
            } else {
                score[idx(from, 1)] + switch_cost
            };
            if stay <= switch {
                next[s1] = stay + cost;
            } else {
                next[s1] = switch + cost;
                mark(label);
            }
            continue;
        }
        next[s1] = if from == usize::MAX {
            f64::INFINITY
        } else {
            score[idx(from, l)] + switch_cost + cost
        };
        // Advance the hold counter.
        for held in 2..l {
            next[idx(label, held)] = score[idx(label, held - 1)] + cost;
        }
        // (label, L): from (label, L − 1) or staying in (label, L).
        let sl = idx(label, l);
        let (stay, up) = (score[sl], score[idx(label, l - 1)]);
        if stay <= up {
            next[sl] = stay + cost;
        } else {
            next[sl] = up + cost;
            mark(label);
        }
    }
    (b1, b2)
}

impl ViterbiStream {
    /// A decoder for `frames` frames of `labels` costs each (the frame count sets the
    /// effective minimum length, as in [`viterbi`]).
    pub fn new(labels: usize, frames: usize, settings: &ViterbiSettings) -> Self {
        let hold = settings.min_frames.max(1).min(frames.max(1));
        let states = labels * hold;
        let row_bytes = labels.div_ceil(8);
        ViterbiStream {
            labels,
            frames,
            hold,
            switch_cost: settings.switch_cost,
            pushed: 0,
            score: vec![f64::INFINITY; states],
            next: vec![f64::INFINITY; states],
            sources: Vec::with_capacity(frames.saturating_sub(1)),
            bits: Vec::with_capacity(frames.saturating_sub(1) * row_bytes),
        }
    }

    fn idx(&self, label: usize, held: usize) -> usize {
        label * self.hold + (held - 1)
    }

    /// The forward step over the next frame's costs (`labels` values).
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.labels);
        debug_assert!(self.pushed < self.frames, "more frames than announced");
        let (c, l) = (self.labels, self.hold);
        if c == 0 {
            self.pushed += 1;
            return;
        }
        if self.pushed == 0 {
            for (label, &cost) in row.iter().enumerate() {
                let s = self.idx(label, 1);
                self.score[s] = cost;
            }
            self.pushed = 1;
            return;
        }
        let bits_at = self.bits.len();
        self.bits.resize(bits_at + c.div_ceil(8), 0);
        let (b1, b2) = forward_step(
            &self.score,
            &mut self.next,
            row,
            l,
            self.switch_cost,
            Some(&mut self.bits[bits_at..]),
        );
        let as_u32 = |b: usize| if b == usize::MAX { NONE } else { b as u32 };
        self.sources.push([as_u32(b1), as_u32(b2)]);
        std::mem::swap(&mut self.score, &mut self.next);
        self.pushed += 1;
    }

    /// The predecessor of `state` at frame `t` ≥ 1.
    fn predecessor(&self, t: usize, state: usize) -> usize {
        let l = self.hold;
        let (label, held) = (state / l, state % l + 1);
        let [b1, b2] = self.sources[t - 1];
        let bit = self.bits[(t - 1) * self.labels.div_ceil(8) + label / 8] >> (label % 8) & 1 == 1;
        let from = if label as u32 == b1 { b2 } else { b1 };
        if l == 1 {
            return if bit { from as usize } else { state };
        }
        match held {
            1 if from == NONE => state,
            1 => self.idx(from as usize, l),
            h if h < l => self.idx(label, h - 1),
            _ if bit => self.idx(label, l - 1),
            _ => state,
        }
    }

    /// The best path over the frames pushed, ending in a state held L frames (the last segment
    /// obeys the minimum too).
    pub fn finish(self) -> Vec<usize> {
        let (n, c, l) = (self.pushed, self.labels, self.hold);
        debug_assert_eq!(n, self.frames, "fewer frames than announced");
        if n == 0 || c == 0 {
            return Vec::new();
        }
        let mut state = (0..c)
            .map(|label| self.idx(label, l))
            .min_by(|&a, &b| self.score[a].total_cmp(&self.score[b]))
            .unwrap_or(0);
        let mut path = vec![0usize; n];
        for t in (0..n).rev() {
            path[t] = state / l;
            if t > 0 {
                state = self.predecessor(t, state);
            }
        }
        path
    }
}

/// Runs of equal labels: (first frame, one past the last frame, label).
#[cfg(test)]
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

    /// The full-back-pointer Viterbi the compact one replaced: the reference it must match.
    fn viterbi_reference(costs: &CostMatrix, settings: &ViterbiSettings) -> Vec<usize> {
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
        /// The compact back-trace takes the same path as a back pointer per state, ties and
        /// unavailable labels included (small integer costs make ties common).
        #[test]
        fn the_compact_viterbi_takes_the_full_back_pointer_path(
            n in 0usize..80,
            c in 1usize..20,
            l in 1usize..6,
            switch in 0u8..4,
            seed in any::<u64>(),
        ) {
            use rand::{RngExt, SeedableRng};
            let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
            let costs = CostMatrix {
                labels: c,
                data: (0..n * c)
                    .map(|_| match rng.random_range(0..10u8) {
                        0 => crate::lipsync::classify::UNAVAILABLE,
                        v => f64::from(v % 4),
                    })
                    .collect(),
            };
            let s = ViterbiSettings { switch_cost: f64::from(switch) * 0.5, min_frames: l };
            prop_assert_eq!(viterbi(&costs, &s), viterbi_reference(&costs, &s));
        }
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
