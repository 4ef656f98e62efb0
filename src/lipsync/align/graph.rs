//! The aligner's hidden Markov model, built from a transcript: emitting states in one array,
//! ordered left to right, and two non-emitting nodes per word gap.
//!
//! For `N` words there are `N + 1` gaps (before the first word, between words, after the
//! last) and `2N + 1` blocks of states: block `2g` is gap `g` (a chain of silence states, then
//! a chain of garbage states), block `2g + 1` is word `g` (each pronunciation a chain of phone
//! chains, one after the other). Gap `g` has an entry node `E_g = 2g` and an exit node
//! `X_g = 2g + 1`:
//!
//! ```text
//!  word g-1 ends ──► E_g ──────────────────────────► X_g ──► word g (every pronunciation)
//!  X_(g-1) ─skip──►   │ └─► Sil ⇄ Garbage ─────────► ▲   └──skip──► E_(g+1)
//!                     └────────────────────────────────┘
//! ```
//!
//! A state is entered from at most: itself (the self-loop of a chain's last state), the state
//! before it in its chain, one other state (silence from garbage and back) and one node; so one
//! back-pointer byte per state holds its choice. Nodes hold the index of their best
//! predecessor in their list.

use super::{AlignConfig, GARBAGE};
use crate::lipsync::transcript::{Phone, Transcript};

/// No state or node.
pub(crate) const NONE: u32 = u32::MAX;

/// Minimum durations, in frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Durations {
    /// Every phone of a word.
    pub(crate) phone: usize,
    /// A pause.
    pub(crate) silence: usize,
    /// Unmatched speech.
    pub(crate) garbage: usize,
}

/// An emitting state and its predecessors (the hot part, read every frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct State {
    /// Column of its emission row: a [`Phone::index`] or [`GARBAGE`].
    pub(crate) emit: u8,
    /// Whether it may stay (the last state of a chain).
    pub(crate) self_loop: bool,
    /// The state before it in its chain ([`NONE`] for a chain's first state), free to enter.
    pub(crate) prev: u32,
    /// Another state it may be entered from, at `alt_cost` ([`NONE`] if none).
    pub(crate) alt: u32,
    /// The node it may be entered from, at `entry_cost` ([`NONE`] if none).
    pub(crate) entry: u32,
    /// Cost of entering from `alt`.
    pub(crate) alt_cost: f64,
    /// Cost of entering from `entry`.
    pub(crate) entry_cost: f64,
}

/// What a state stands for (the cold part, read by the back-trace).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StateKind {
    /// Phone `position` of pronunciation `variant` of word `word`.
    Phone {
        /// Word index in the transcript.
        word: u32,
        /// Pronunciation index.
        variant: u16,
        /// Phone index in the pronunciation.
        position: u16,
    },
    /// A pause in gap `gap`.
    Silence {
        /// Gap index (gap `g` is before word `g`).
        gap: u32,
    },
    /// Unmatched speech in gap `gap`.
    Garbage {
        /// Gap index.
        gap: u32,
    },
}

/// A predecessor of a node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NodePred {
    /// A state or node index.
    pub(crate) from: u32,
    /// `from` is a node (of the same frame), not a state.
    pub(crate) node: bool,
    /// Cost of the arc.
    pub(crate) cost: f64,
}

/// The model of one transcript.
#[derive(Clone, Debug)]
pub(crate) struct Graph {
    pub(crate) states: Vec<State>,
    kinds: Vec<StateKind>,
    /// Block of every state.
    block_of: Vec<u32>,
    /// `block_start[k]..block_start[k + 1]` are block `k`'s states (`2N + 2` entries).
    block_start: Vec<u32>,
    /// Predecessor lists of the nodes: `node_preds[node_pred_start[n]..node_pred_start[n + 1]]`.
    node_preds: Vec<NodePred>,
    node_pred_start: Vec<u32>,
    words: usize,
    /// Frames and phones of the shortest pronunciation of every word, summed.
    min_word_frames: usize,
    min_word_phones: usize,
}

/// Appends a chain of `len` states emitting `emit`; returns (first, last).
fn push_chain(
    states: &mut Vec<State>,
    emit: usize,
    len: usize,
    entry: (u32, f64),
    prev: u32,
) -> (u32, u32) {
    let first = states.len() as u32;
    for k in 0..len.max(1) {
        states.push(State {
            emit: emit as u8,
            self_loop: k + 1 == len.max(1),
            prev: if k == 0 { prev } else { first + k as u32 - 1 },
            alt: NONE,
            entry: if k == 0 { entry.0 } else { NONE },
            alt_cost: 0.0,
            entry_cost: if k == 0 { entry.1 } else { 0.0 },
        });
    }
    (first, states.len() as u32 - 1)
}

/// Node `E_g`.
pub(crate) fn entry_node(gap: usize) -> u32 {
    2 * gap as u32
}

/// Node `X_g`.
pub(crate) fn exit_node(gap: usize) -> u32 {
    2 * gap as u32 + 1
}

impl Graph {
    /// The model of `transcript` (its words' pronunciations, duplicates dropped, at most
    /// `config.max_variants` each).
    pub(crate) fn build(transcript: &Transcript, d: &Durations, config: &AlignConfig) -> Graph {
        let n = transcript.words.len();
        let mut states: Vec<State> = Vec::new();
        let mut kinds: Vec<StateKind> = Vec::new();
        let mut block_of: Vec<u32> = Vec::new();
        let mut block_start: Vec<u32> = Vec::with_capacity(2 * n + 2);
        let mut node_preds: Vec<NodePred> = Vec::new();
        let mut node_pred_start: Vec<u32> = Vec::with_capacity(2 * n + 3);
        let (mut min_word_frames, mut min_word_phones) = (0usize, 0usize);
        // Ends of the previous word's pronunciations (for E_g).
        let mut previous_ends: Vec<u32> = Vec::new();
        for g in 0..=n {
            // Gap g: Sil chain then garbage chain.
            let block = 2 * g as u32;
            block_start.push(states.len() as u32);
            let e = entry_node(g);
            let (sil_first, sil_last) = push_chain(
                &mut states,
                Phone::Sil.index(),
                d.silence,
                (e, config.pause_penalty),
                NONE,
            );
            let (garbage_first, garbage_last) = push_chain(
                &mut states,
                GARBAGE,
                d.garbage,
                (e, config.garbage_entry_penalty),
                NONE,
            );
            states[sil_first as usize].alt = garbage_last;
            states[sil_first as usize].alt_cost = config.pause_penalty;
            states[garbage_first as usize].alt = sil_last;
            states[garbage_first as usize].alt_cost = config.garbage_entry_penalty;
            for _ in sil_first..=sil_last {
                kinds.push(StateKind::Silence { gap: g as u32 });
                block_of.push(block);
            }
            for _ in garbage_first..=garbage_last {
                kinds.push(StateKind::Garbage { gap: g as u32 });
                block_of.push(block);
            }
            // E_g: skip of word g-1 from X_(g-1), or the end of any of its pronunciations.
            node_pred_start.push(node_preds.len() as u32);
            if g > 0 {
                node_preds.push(NodePred {
                    from: exit_node(g - 1),
                    node: true,
                    cost: config.skip_penalty,
                });
                for &end in &previous_ends {
                    node_preds.push(NodePred {
                        from: end,
                        node: false,
                        cost: 0.0,
                    });
                }
            }
            // X_g: straight from E_g (no pause), or after the pause or the garbage.
            node_pred_start.push(node_preds.len() as u32);
            for (from, node) in [(e, true), (sil_last, false), (garbage_last, false)] {
                node_preds.push(NodePred {
                    from,
                    node,
                    cost: 0.0,
                });
            }
            if g == n {
                break;
            }
            // Word g: every distinct pronunciation, entered from X_g.
            let block = 2 * g as u32 + 1;
            block_start.push(states.len() as u32);
            previous_ends.clear();
            let x = exit_node(g);
            let mut seen: Vec<&[Phone]> = Vec::new();
            let mut shortest = usize::MAX;
            for (v, pron) in transcript.words[g].pronunciations.iter().enumerate() {
                if pron.is_empty() || seen.contains(&pron.as_slice()) {
                    continue;
                }
                if seen.len() == config.max_variants {
                    break;
                }
                seen.push(pron);
                shortest = shortest.min(pron.len());
                let mut last = NONE;
                for (p, phone) in pron.iter().enumerate() {
                    let entry = if p == 0 { (x, 0.0) } else { (NONE, 0.0) };
                    let (first, l) = push_chain(&mut states, phone.index(), d.phone, entry, last);
                    for _ in first..=l {
                        kinds.push(StateKind::Phone {
                            word: g as u32,
                            variant: v as u16,
                            position: p as u16,
                        });
                        block_of.push(block);
                    }
                    last = l;
                }
                previous_ends.push(last);
            }
            if shortest != usize::MAX {
                min_word_phones += shortest;
                min_word_frames += shortest * d.phone;
            }
        }
        block_start.push(states.len() as u32);
        node_pred_start.push(node_preds.len() as u32);
        Graph {
            states,
            kinds,
            block_of,
            block_start,
            node_preds,
            node_pred_start,
            words: n,
            min_word_frames,
            min_word_phones,
        }
    }

    /// Number of words.
    pub(crate) fn words(&self) -> usize {
        self.words
    }

    /// Number of emitting states.
    pub(crate) fn len(&self) -> usize {
        self.states.len()
    }

    /// Number of nodes (`2 × gaps`).
    pub(crate) fn nodes(&self) -> usize {
        2 * (self.words + 1)
    }

    /// What state `s` stands for.
    pub(crate) fn kind(&self, s: u32) -> StateKind {
        self.kinds[s as usize]
    }

    /// The block of state `s` (`2g`: gap `g`; `2g + 1`: word `g`).
    pub(crate) fn block_of(&self, s: u32) -> usize {
        self.block_of[s as usize] as usize
    }

    /// First state of block `k` (`k` up to the block count: one past the last state).
    pub(crate) fn block_start(&self, k: usize) -> u32 {
        self.block_start[k.min(self.block_start.len() - 1)]
    }

    /// Predecessors of node `n`.
    pub(crate) fn node_preds(&self, n: u32) -> &[NodePred] {
        let n = n as usize;
        &self.node_preds[self.node_pred_start[n] as usize..self.node_pred_start[n + 1] as usize]
    }

    /// Frames the shortest reading of the whole text needs (no pauses).
    pub(crate) fn min_frames_of_words(&self) -> usize {
        self.min_word_frames
    }

    /// Phones of the shortest reading of the whole text.
    pub(crate) fn phones_of_shortest_words(&self) -> usize {
        self.min_word_phones
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lipsync::transcript::{PronunciationSource, Word};

    fn word(text: &str, prons: &[&[Phone]]) -> Word {
        Word {
            text: text.to_owned(),
            span: 0..text.len(),
            pronunciations: prons.iter().map(|p| p.to_vec()).collect(),
            source: PronunciationSource::Dictionary,
        }
    }

    /// The layout of "a the": block sizes, chains with self-loops only at their ends, entries
    /// from the right nodes, node predecessor lists, duplicates dropped.
    #[test]
    fn layout_of_a_two_word_text() {
        use Phone::*;
        let t = Transcript {
            words: vec![
                word("a", &[&[AH], &[EY], &[AH]]),
                word("the", &[&[DH, AH], &[DH, IY]]),
            ],
            notes: vec![],
        };
        let d = Durations {
            phone: 3,
            silence: 2,
            garbage: 4,
        };
        let g = Graph::build(&t, &d, &AlignConfig::default());
        // Gaps: 2 + 4 states; word 0: 2 variants × 1 phone × 3; word 1: 2 × 2 × 3.
        assert_eq!(g.len(), 3 * 6 + 6 + 12);
        assert_eq!(g.nodes(), 6);
        let sizes: Vec<u32> = (0..5)
            .map(|k| g.block_start(k + 1) - g.block_start(k))
            .collect();
        assert_eq!(sizes, [6, 6, 6, 12, 6]);
        for s in 0..g.len() as u32 {
            let st = g.states[s as usize];
            let k = g.block_of(s);
            let start = g.block_start(k);
            assert!(start <= s && s < g.block_start(k + 1));
            // Only a chain's last state loops: a pause's second, the garbage's fourth, every
            // phone's third; a chain's other states come from the one before.
            let offset = s - start;
            let last_of_chain = if k % 2 == 0 {
                offset == 1 || offset == 5
            } else {
                offset % 3 == 2
            };
            assert_eq!(st.self_loop, last_of_chain, "state {s}");
            let first_of_chain = if k % 2 == 0 {
                offset == 0 || offset == 2
            } else {
                offset % 3 == 0
            };
            if !first_of_chain {
                assert_eq!(st.prev, s - 1);
                assert_eq!((st.entry, st.alt), (NONE, NONE));
            }
        }
        // Word 1's variants enter from X_1, its second phone from its first.
        let w1 = g.block_start(3) as usize;
        assert_eq!(g.states[w1].entry, exit_node(1));
        assert_eq!(g.states[w1].emit as usize, DH.index());
        assert_eq!(g.states[w1 + 3].prev, w1 as u32 + 2);
        assert_eq!(g.states[w1 + 3].emit as usize, AH.index());
        assert_eq!(g.states[w1 + 6].entry, exit_node(1));
        assert_eq!(g.states[w1 + 9].emit as usize, IY.index());
        // E_1: skip of word 0, then the ends of its two pronunciations.
        let e1 = g.node_preds(entry_node(1));
        assert_eq!(e1.len(), 3);
        assert!(e1[0].node && e1[0].from == exit_node(0));
        assert_eq!(e1[0].cost, AlignConfig::default().skip_penalty);
        let w0 = g.block_start(1);
        assert_eq!((e1[1].from, e1[2].from), (w0 + 2, w0 + 5));
        // X_2 (after the last word): from E_2, the pause's end, the garbage's end.
        let x2 = g.node_preds(exit_node(2));
        assert_eq!(x2.len(), 3);
        let gap2 = g.block_start(4);
        assert_eq!(x2[1].from, gap2 + 1);
        assert_eq!(x2[2].from, gap2 + 5);
        assert_eq!(g.states[gap2 as usize].alt, gap2 + 5);
        assert_eq!(g.states[gap2 as usize + 2].alt, gap2 + 1);
        assert_eq!(g.states[gap2 as usize + 2].emit as usize, GARBAGE);
        assert!(g.node_preds(entry_node(0)).is_empty());
        assert_eq!(g.min_frames_of_words(), 3 * 3);
        assert_eq!(g.phones_of_shortest_words(), 3);
        assert_eq!(
            g.kind(w1 as u32 + 10),
            StateKind::Phone {
                word: 1,
                variant: 1,
                position: 1
            }
        );
    }
}
