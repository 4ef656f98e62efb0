//! Viterbi search through the aligner's model ([`super::graph`]): a beam over a contiguous
//! window of states, and a checkpointed back-trace.
//!
//! The recursion (Rabiner 1989, eq. 33a–b) over costs (negated log scores): for an emitting
//! state `s` at step `τ` (frame `τ − 1`; step 0 is before the first frame),
//! `δ_τ(s) = e_(τ−1)(s) + min(δ_(τ−1)(s) [self-loop], δ_(τ−1)(prev), δ_(τ−1)(alt) + c_alt,
//! ν_(τ−1)(entry) + c_entry)`; for a node `n`, in gap order within the step,
//! `ν_τ(n) = min over its predecessors p of (δ_τ(p) or ν_τ(p)) + c`, with `ν_0(E_0) = 0`. The best
//! path ends at `X_N` after the last frame.
//!
//! **Beam.** After each frame the states kept are the contiguous range from the first to the
//! last within `beam` of the frame's best (cut to `max_window` around the best if wider); the
//! nodes computed are those of the gaps the range touches, and beyond it as long as the next
//! gap's exit is within the beam (runs of skipped words). After the last frame every node is
//! computed, so the end is always reached (by skipping the words the audio had no room for).
//! The model is left to right, so the next frame's states lie in the range from the start of
//! the first kept state's block to the end of the word after the last node computed.
//!
//! **Memory.** The forward pass keeps, per step, the range bounds (16 bytes) and, every `K`
//! steps, the kept scores (8 bytes a state or node). The back-trace then goes back a block of
//! `K` steps at a time: it recomputes the block from its checkpoint over the same ranges (so
//! the same numbers) with one back-pointer byte per kept state and node, and follows them. For
//! `T` frames, windows of at most `W` states and `G` gaps: `16·T + 8·(W + 2G)·T/K + (W + 2G)·K`
//! bytes (`K = √T`: `O(T + W·√T)`), against `W·T` for back-pointers kept for every frame; the
//! cost is a second forward pass.

use super::graph::{Graph, NONE, State, entry_node, exit_node};
use super::{AlignConfig, Emissions, PHONES};
use crate::error::{Error, Result};

const INF: f64 = f64::INFINITY;

/// A beam that keeps every reachable state (finite costs stay far below it).
pub(crate) const UNBOUNDED_BEAM: f64 = 1e300;

/// The search's settings (from [`AlignConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SearchSettings {
    /// Beam width, nats.
    pub(crate) beam: f64,
    /// Widest range of states kept.
    pub(crate) max_window: usize,
    /// Steps per checkpoint (`None`: `√T` clamped to 64–4096).
    pub(crate) checkpoint_frames: Option<usize>,
}

impl From<&AlignConfig> for SearchSettings {
    fn from(c: &AlignConfig) -> Self {
        SearchSettings {
            beam: c.beam,
            max_window: c.max_window_states,
            checkpoint_frames: c.checkpoint_frames,
        }
    }
}

/// What a search used.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct SearchStats {
    /// Frames aligned.
    pub(crate) frames: usize,
    /// States of the model.
    pub(crate) states: usize,
    /// Widest range of states kept after a frame.
    pub(crate) peak_window: usize,
    /// Mean range of states kept.
    pub(crate) mean_window: f64,
    /// States relaxed in the forward pass (the back-trace relaxes about as many again).
    pub(crate) state_updates: u64,
    /// Steps per checkpoint.
    pub(crate) checkpoint_frames: usize,
    /// Bytes of the per-step range bounds.
    pub(crate) bound_bytes: usize,
    /// Bytes of the checkpoints.
    pub(crate) checkpoint_bytes: usize,
    /// Bytes of back-pointers of the largest block.
    pub(crate) back_pointer_bytes: usize,
}

impl SearchStats {
    /// Bytes the search held at most beyond the model and the four score vectors.
    #[cfg(test)]
    pub(crate) fn memory_bytes(&self) -> usize {
        self.bound_bytes + self.checkpoint_bytes + self.back_pointer_bytes
    }
}

/// The best path.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Path {
    /// The state of every frame.
    pub(crate) states: Vec<u32>,
    /// Skipped words: (word, step at which the path passed it).
    pub(crate) skips: Vec<(usize, usize)>,
    /// Its cost.
    pub(crate) cost: f64,
    /// The search's figures.
    pub(crate) stats: SearchStats,
}

/// The kept range of one step: states `lo..hi`, gaps `glo..=ghi`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Bounds {
    lo: u32,
    hi: u32,
    glo: u32,
    ghi: u32,
}

impl Bounds {
    fn nodes(&self) -> std::ops::Range<usize> {
        2 * self.glo as usize..2 * self.ghi as usize + 2
    }

    fn width(&self) -> usize {
        (self.hi - self.lo) as usize + self.nodes().len()
    }
}

/// One step over the states `a..b`: `δ_cur` from `δ_prev`, `ν_prev` and the frame's emission
/// costs; with `BP`, each state's choice (0 stay, 1 prev, 2 alt, 3 entry) into `bp[s − a]`.
#[allow(clippy::too_many_arguments)]
fn relax_states<const BP: bool>(
    states: &[State],
    range: std::ops::Range<usize>,
    emis: &[f64; PHONES + 1],
    d_prev: &[f64],
    n_prev: &[f64],
    d_cur: &mut [f64],
    bp: &mut [u8],
) {
    let a = range.start;
    for s in range {
        let st = &states[s];
        let mut best = if st.self_loop { d_prev[s] } else { INF };
        let mut code = 0u8;
        if st.prev != NONE {
            let v = d_prev[st.prev as usize];
            if v < best {
                best = v;
                code = 1;
            }
        }
        if st.alt != NONE {
            let v = d_prev[st.alt as usize] + st.alt_cost;
            if v < best {
                best = v;
                code = 2;
            }
        }
        if st.entry != NONE {
            let v = n_prev[st.entry as usize] + st.entry_cost;
            if v < best {
                best = v;
                code = 3;
            }
        }
        d_cur[s] = best + emis[st.emit as usize];
        if BP {
            bp[s - a] = code;
        }
    }
}

/// The two nodes of gap `g` (`E_g` then `X_g`) from this step's states and earlier nodes;
/// `start`: this is step 0 and `g` = 0 (`E_0` = 0). With `BP`, each node's choice into `bp`.
fn relax_gap<const BP: bool>(
    graph: &Graph,
    g: usize,
    start: bool,
    d_cur: &[f64],
    n_cur: &mut [f64],
    bp: &mut [u8],
) {
    for (k, node) in [entry_node(g), exit_node(g)].into_iter().enumerate() {
        let mut best = if start && k == 0 { 0.0 } else { INF };
        let mut code = u8::MAX;
        for (i, p) in graph.node_preds(node).iter().enumerate() {
            let v = if p.node {
                n_cur[p.from as usize]
            } else {
                d_cur[p.from as usize]
            } + p.cost;
            if v < best {
                best = v;
                code = i as u8;
            }
        }
        n_cur[node as usize] = best;
        if BP {
            bp[k] = code;
        }
    }
}

/// [`relax_gap`] without back-pointers, for the tests' path costs.
#[cfg(test)]
pub(super) fn relax_gap_for_tests(
    graph: &Graph,
    g: usize,
    start: bool,
    d_cur: &[f64],
    n_cur: &mut [f64],
) {
    relax_gap::<false>(graph, g, start, d_cur, n_cur, &mut []);
}

/// The four score vectors (previous and current step, states and nodes), `+∞` outside the
/// kept ranges.
struct Scores {
    d_prev: Vec<f64>,
    d_cur: Vec<f64>,
    n_prev: Vec<f64>,
    n_cur: Vec<f64>,
}

impl Scores {
    fn new(states: usize, nodes: usize) -> Self {
        Scores {
            d_prev: vec![INF; states],
            d_cur: vec![INF; states],
            n_prev: vec![INF; nodes],
            n_cur: vec![INF; nodes],
        }
    }

    fn reset(&mut self) {
        for v in [
            &mut self.d_prev,
            &mut self.d_cur,
            &mut self.n_prev,
            &mut self.n_cur,
        ] {
            v.fill(INF);
        }
    }

    /// Makes the current step the previous one, and clears what step `τ − 2` left in the new
    /// current vectors.
    fn advance(&mut self, older: Option<Bounds>) {
        std::mem::swap(&mut self.d_prev, &mut self.d_cur);
        std::mem::swap(&mut self.n_prev, &mut self.n_cur);
        if let Some(b) = older {
            self.d_cur[b.lo as usize..b.hi as usize].fill(INF);
            self.n_cur[b.nodes()].fill(INF);
        }
    }
}

/// The best path through `graph` over `emissions`.
pub(crate) fn search(
    graph: &Graph,
    emissions: &Emissions<'_>,
    settings: &SearchSettings,
) -> Result<Path> {
    let frames = emissions.frames();
    let (n_states, gaps) = (graph.len(), graph.words() + 1);
    let k = settings
        .checkpoint_frames
        .unwrap_or_else(|| ((frames as f64).sqrt().ceil() as usize).clamp(64, 4096))
        .max(1);
    let mut scores = Scores::new(n_states, graph.nodes());
    let mut bounds: Vec<Bounds> = Vec::with_capacity(frames + 1);
    let mut checkpoints: Vec<f64> = Vec::new();
    let mut checkpoint_at: Vec<usize> = Vec::new();
    let mut emis = [0.0; PHONES + 1];
    let mut stats = SearchStats {
        frames,
        states: n_states,
        checkpoint_frames: k,
        ..SearchStats::default()
    };
    let mut window_sum = 0usize;
    // Step 0: the nodes reachable before the first frame (skips of the first words).
    let mut ghi = 0usize;
    loop {
        relax_gap::<false>(
            graph,
            ghi,
            ghi == 0,
            &scores.d_cur,
            &mut scores.n_cur,
            &mut [],
        );
        if ghi + 1 == gaps || scores.n_cur[exit_node(ghi) as usize] > settings.beam {
            break;
        }
        ghi += 1;
    }
    bounds.push(Bounds {
        lo: 0,
        hi: 0,
        glo: 0,
        ghi: ghi as u32,
    });
    let mut next_hi = (graph.block_start(2 * ghi + 2) as usize).min(n_states);
    for tau in 1..=frames {
        scores.advance(tau.checked_sub(2).map(|i| bounds[i]));
        let pb = bounds[tau - 1];
        let a = if pb.lo < pb.hi {
            graph.block_start(graph.block_of(pb.lo)) as usize
        } else {
            graph.block_start(2 * pb.glo as usize) as usize
        };
        let b = next_hi.max(a);
        emissions.row_into(tau - 1, &mut emis);
        let Scores {
            d_prev,
            d_cur,
            n_prev,
            n_cur,
        } = &mut scores;
        relax_states::<false>(&graph.states, a..b, &emis, d_prev, n_prev, d_cur, &mut []);
        stats.state_updates += (b - a) as u64;
        // The beam: the contiguous range of states within it, at most max_window wide.
        let best = d_cur[a..b].iter().copied().fold(INF, f64::min);
        if !best.is_finite() {
            return Err(Error::Internal(format!(
                "forced alignment: no state reachable at frame {} of {frames}",
                tau - 1
            )));
        }
        let threshold = best + settings.beam;
        let mut lo = a + d_cur[a..b]
            .iter()
            .position(|&v| v <= threshold)
            .unwrap_or(0);
        let mut hi = a
            + d_cur[a..b]
                .iter()
                .rposition(|&v| v <= threshold)
                .unwrap_or(0)
            + 1;
        while hi - lo > settings.max_window {
            if d_cur[lo] > d_cur[hi - 1] {
                lo += 1;
            } else {
                hi -= 1;
            }
        }
        d_cur[a..lo].fill(INF);
        d_cur[hi..b].fill(INF);
        // The nodes: every gap the range touches, then on while the skips stay in the beam
        // (to the end after the last frame).
        let last = tau == frames;
        let glo = graph.block_of(lo as u32) / 2;
        let touched = graph.block_of(hi as u32 - 1).div_ceil(2);
        let mut g = glo;
        loop {
            relax_gap::<false>(graph, g, false, d_cur, n_cur, &mut []);
            if g + 1 == gaps || !(last || g < touched || n_cur[exit_node(g) as usize] <= threshold)
            {
                break;
            }
            g += 1;
        }
        let here = Bounds {
            lo: lo as u32,
            hi: hi as u32,
            glo: glo as u32,
            ghi: g as u32,
        };
        bounds.push(here);
        window_sum += hi - lo;
        stats.peak_window = stats.peak_window.max(hi - lo);
        next_hi = (hi + 1)
            .max(graph.block_start(2 * g + 2) as usize)
            .min(n_states);
        if tau % k == 0 && tau < frames {
            checkpoint_at.push(checkpoints.len());
            checkpoints.extend_from_slice(&d_cur[lo..hi]);
            checkpoints.extend_from_slice(&n_cur[here.nodes()]);
        }
    }
    let cost = scores.n_cur[exit_node(gaps - 1) as usize];
    if !cost.is_finite() {
        return Err(Error::Internal(
            "forced alignment: the end of the text was not reached".to_owned(),
        ));
    }
    stats.mean_window = window_sum as f64 / frames.max(1) as f64;
    stats.bound_bytes = bounds.len() * std::mem::size_of::<Bounds>();
    stats.checkpoint_bytes = checkpoints.len() * 8 + checkpoint_at.len() * 8;

    // The back-trace, a block of k steps at a time from the last.
    let mut path = vec![NONE; frames];
    let mut skips: Vec<(usize, usize)> = Vec::new();
    #[derive(Clone, Copy)]
    enum Pos {
        State(u32),
        Node(u32),
    }
    let mut pos = Pos::Node(exit_node(gaps - 1));
    let mut tau = frames;
    let blocks = frames.div_ceil(k).max(1);
    let mut bp: Vec<u8> = Vec::new();
    let mut bp_at: Vec<usize> = Vec::new();
    'blocks: for c in (0..blocks).rev() {
        let first = if c == 0 { 0 } else { c * k + 1 };
        let end = ((c + 1) * k).min(frames);
        scores.reset();
        if c > 0 {
            // Step c·k's kept scores, as the current step before `first`.
            let cb = bounds[c * k];
            let at = checkpoint_at[c - 1];
            let w = (cb.hi - cb.lo) as usize;
            scores.d_cur[cb.lo as usize..cb.hi as usize].copy_from_slice(&checkpoints[at..at + w]);
            let nodes = cb.nodes();
            let nn = nodes.len();
            scores.n_cur[nodes].copy_from_slice(&checkpoints[at + w..at + w + nn]);
        }
        bp.clear();
        bp_at.clear();
        for step in first..=end {
            let here = bounds[step];
            let at = bp.len();
            bp_at.push(at);
            bp.resize(at + here.width(), 0);
            let (bp_states, bp_nodes) = bp[at..].split_at_mut((here.hi - here.lo) as usize);
            if step > 0 {
                scores.advance(step.checked_sub(2).map(|i| bounds[i]));
                emissions.row_into(step - 1, &mut emis);
                relax_states::<true>(
                    &graph.states,
                    here.lo as usize..here.hi as usize,
                    &emis,
                    &scores.d_prev,
                    &scores.n_prev,
                    &mut scores.d_cur,
                    bp_states,
                );
            }
            for (i, g) in (here.glo as usize..=here.ghi as usize).enumerate() {
                relax_gap::<true>(
                    graph,
                    g,
                    step == 0 && g == 0,
                    &scores.d_cur,
                    &mut scores.n_cur,
                    &mut bp_nodes[2 * i..2 * i + 2],
                );
            }
        }
        stats.back_pointer_bytes = stats
            .back_pointer_bytes
            .max(bp.len() + bp_at.len() * std::mem::size_of::<usize>());
        while tau >= first {
            let here = bounds[tau];
            let at = bp_at[tau - first];
            match pos {
                Pos::Node(n) => {
                    if tau == 0 && n == entry_node(0) {
                        break 'blocks;
                    }
                    let i = n as usize;
                    let nodes = here.nodes();
                    if !nodes.contains(&i) {
                        return Err(Error::Internal(format!(
                            "forced alignment: back-trace left the kept nodes at step {tau}"
                        )));
                    }
                    let code = bp[at + (here.hi - here.lo) as usize + i - nodes.start];
                    let Some(p) = graph.node_preds(n).get(code as usize) else {
                        return Err(Error::Internal(format!(
                            "forced alignment: node {n} unreachable at step {tau}"
                        )));
                    };
                    if n % 2 == 0 && code == 0 {
                        // E_g from X_(g−1): word g − 1 skipped.
                        skips.push((n as usize / 2 - 1, tau));
                    }
                    pos = if p.node {
                        Pos::Node(p.from)
                    } else {
                        Pos::State(p.from)
                    };
                }
                Pos::State(s) => {
                    if tau == 0 || !(here.lo..here.hi).contains(&s) {
                        return Err(Error::Internal(format!(
                            "forced alignment: back-trace left the kept states at step {tau}"
                        )));
                    }
                    path[tau - 1] = s;
                    let st = &graph.states[s as usize];
                    pos = match bp[at + (s - here.lo) as usize] {
                        0 => Pos::State(s),
                        1 => Pos::State(st.prev),
                        2 => Pos::State(st.alt),
                        _ => Pos::Node(st.entry),
                    };
                    tau -= 1;
                }
            }
        }
    }
    if path.contains(&NONE) {
        return Err(Error::Internal(
            "forced alignment: back-trace did not reach the first frame".to_owned(),
        ));
    }
    skips.reverse();
    Ok(Path {
        states: path,
        skips,
        cost,
        stats,
    })
}
