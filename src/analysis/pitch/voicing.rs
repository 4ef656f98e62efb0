//! The voiced/unvoiced decision: a two-state Viterbi path over the frames' voicing errors,
//! decided a frame at a time.

#[cfg(test)]
use super::FramePitch;

/// Voiced/unvoiced decisions by a two-state Viterbi path: a frame costs
/// max(0, error − threshold) to call voiced and max(0, threshold − error) to call unvoiced, and
/// every switch costs `switch_cost`. With a zero switch cost this is the plain threshold; a
/// small one removes single-frame flips and lets a boundary frame follow its neighbours.
/// Frames not `allowed` (silence, no pitch candidate) are never voiced.
#[cfg(test)]
pub fn decide_voicing(
    pitch: &[FramePitch],
    allowed: &[bool],
    threshold: f64,
    switch_cost: f64,
) -> Vec<bool> {
    let mut path = VoicingPath::new(threshold, switch_cost);
    let mut out = Vec::with_capacity(pitch.len());
    for (p, &a) in pitch.iter().zip(allowed) {
        path.push(p.voicing_error, a, &mut out);
    }
    path.finish(&mut out);
    out
}

/// Most frames a stream holds undecided before it forces a decision (about 18 minutes at 60
/// frames/s). Real signals decide within a few frames; only this cap could make a stream differ
/// from the whole-signal path, and no speech has come near it.
pub const MAX_UNDECIDED_FRAMES: usize = 1 << 16;

/// [`decide_voicing`] a frame at a time. A frame is decided as soon as both surviving paths
/// agree on it (their back-pointers meet), which is exactly the whole-signal answer: the part
/// every survivor shares is the part of the final best path.
#[derive(Clone, Debug)]
pub struct VoicingPath {
    threshold: f64,
    switch_cost: f64,
    cost: [f64; 2],
    /// Back-pointers of the undecided frames: `back[j][s]` is the state at the frame before
    /// frame `decided + j` on the best path into state `s`.
    back: std::collections::VecDeque<[u8; 2]>,
    frames: usize,
    decided: usize,
    /// Fixed-lag mode ([`VoicingPath::with_lag`]): frame k is final once frame k + lag is in.
    lag: Option<usize>,
}

impl VoicingPath {
    /// An empty path.
    pub fn new(threshold: f64, switch_cost: f64) -> Self {
        VoicingPath {
            threshold,
            switch_cost,
            cost: [0.0; 2],
            back: std::collections::VecDeque::new(),
            frames: 0,
            decided: 0,
            lag: None,
        }
    }

    /// A path whose decisions are final at most `lag` frames after each frame arrives (a
    /// fixed-lag Viterbi decision, for real time): when the survivors have not met by then,
    /// the frame takes its state on the best path into the newest frame. With lag 0 every
    /// frame is decided on arrival. The decisions may then differ from the whole-signal path
    /// (which [`VoicingPath::new`] reproduces exactly).
    pub fn with_lag(threshold: f64, switch_cost: f64, lag: usize) -> Self {
        VoicingPath {
            lag: Some(lag),
            back: std::collections::VecDeque::with_capacity(lag + 2),
            ..VoicingPath::new(threshold, switch_cost)
        }
    }

    /// Adds the next frame; appends to `out` the decisions that became final (in order).
    pub fn push(&mut self, voicing_error: f64, allowed: bool, out: &mut Vec<bool>) {
        let unvoiced = (self.threshold - voicing_error).max(0.0);
        let voiced = if allowed {
            (voicing_error - self.threshold).max(0.0)
        } else {
            f64::INFINITY
        };
        let local = [unvoiced, voiced];
        if self.frames == 0 {
            self.cost = local;
            self.back.push_back([0, 0]);
        } else {
            let mut next = [0.0; 2];
            let mut step = [0u8; 2];
            for s in 0..2 {
                let stay = self.cost[s];
                let switch = self.cost[1 - s] + self.switch_cost;
                if stay <= switch {
                    next[s] = stay + local[s];
                    step[s] = s as u8;
                } else {
                    next[s] = switch + local[s];
                    step[s] = (1 - s) as u8;
                }
            }
            self.cost = next;
            self.back.push_back(step);
        }
        self.frames += 1;
        // Where do the two survivors meet? Walk back until their states coincide.
        let (mut a, mut b) = (0u8, 1u8);
        let mut meet = None;
        for j in (1..self.back.len()).rev() {
            a = self.back[j][usize::from(a)];
            b = self.back[j][usize::from(b)];
            if a == b {
                meet = Some((j - 1, a));
                break;
            }
        }
        match meet {
            Some((j, state)) => self.emit_through(j, state, out),
            None if self.back.len() > MAX_UNDECIDED_FRAMES => {
                let state = u8::from(self.cost[1] < self.cost[0]);
                let last = self.back.len() - 1;
                self.emit_through(last, state, out);
            }
            None => {}
        }
        if let Some(lag) = self.lag {
            if self.back.len() > lag {
                // Fixed lag: the best path into the newest frame decides the oldest open ones.
                let j = self.back.len() - 1 - lag;
                let mut state = u8::from(self.cost[1] < self.cost[0]);
                for i in (j + 1..self.back.len()).rev() {
                    state = self.back[i][usize::from(state)];
                }
                self.emit_through(j, state, out);
            }
        }
    }

    /// Decides the undecided frames `0..=j` (relative), frame `j` being in `state`.
    fn emit_through(&mut self, j: usize, mut state: u8, out: &mut Vec<bool>) {
        let start = out.len();
        out.resize(start + j + 1, false);
        for i in (0..=j).rev() {
            out[start + i] = state == 1;
            state = self.back[i][usize::from(state)];
        }
        self.back.drain(..=j);
        self.decided += j + 1;
    }

    /// Decides every frame still open (the end of the signal); appends them to `out`.
    pub fn finish(&mut self, out: &mut Vec<bool>) {
        if self.back.is_empty() {
            return;
        }
        let state = u8::from(self.cost[1] < self.cost[0]);
        let last = self.back.len() - 1;
        self.emit_through(last, state, out);
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    // The whole-signal Viterbi paths as they were before the streaming versions: the
    // reference every streamed decision is checked against.
    pub(in crate::analysis::pitch) fn reference_decide_voicing(
        pitch: &[FramePitch],
        allowed: &[bool],
        threshold: f64,
        switch_cost: f64,
    ) -> Vec<bool> {
        let n = pitch.len();
        if n == 0 {
            return Vec::new();
        }
        let local = |i: usize| -> [f64; 2] {
            let e = pitch[i].voicing_error;
            let unvoiced = (threshold - e).max(0.0);
            let voiced = if allowed[i] {
                (e - threshold).max(0.0)
            } else {
                f64::INFINITY
            };
            [unvoiced, voiced]
        };
        let mut cost = local(0);
        let mut back = vec![[0u8; 2]; n];
        for (i, step) in back.iter_mut().enumerate().skip(1) {
            let l = local(i);
            let mut next = [0.0; 2];
            for s in 0..2 {
                let stay = cost[s];
                let switch = cost[1 - s] + switch_cost;
                if stay <= switch {
                    next[s] = stay + l[s];
                    step[s] = s as u8;
                } else {
                    next[s] = switch + l[s];
                    step[s] = (1 - s) as u8;
                }
            }
            cost = next;
        }
        let mut state = usize::from(cost[1] < cost[0]);
        let mut out = vec![false; n];
        for i in (0..n).rev() {
            out[i] = state == 1;
            state = usize::from(back[i][state]);
        }
        out
    }
}
