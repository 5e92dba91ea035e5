//! The triphone loop's HMMs as a prefix tree of states, for the search. A free loop enters
//! every triphone that may follow a phone, and most of them begin alike: the HMMs of one base
//! phone, transition matrix and set of predecessors that share their first senones are
//! scored identically until they part. Here they share those states, so a phone is entered
//! once a distinct first state (53,822 entries in the shipped model's 2,052 lists, where the
//! HMMs took 238,397), and splits only where its senones do.
//!
//! The search over the tree scores every state exactly as over the separate HMMs (a state
//! stands for HMMs with the same predecessors, weights, emissions and start and end, so their
//! paths into it are the same; the path names one of them, of the same phone); only a limit
//! on the number of active states counts differently, each shared state once.

use super::graph::{gather, PhoneGraph, Successors, WeightRun};
use super::viterbi::Hmms;
use std::cell::{OnceCell, RefCell};
use std::collections::HashMap;

const NONE: u32 = u32::MAX;

/// A graph's HMMs with the states they share merged, as the search walks them.
pub(super) struct StateTree<'g> {
    /// Each state's senone and codebook.
    pub(super) senones: Vec<u16>,
    pub(super) codebooks: Vec<u16>,
    /// A graph node each state belongs to (all of them have its phone).
    pub(super) node: Vec<u32>,
    /// ln probability of leaving the phone from each state (−∞: it cannot).
    pub(super) exit: Vec<f32>,
    /// ln probability of each state's self-loop.
    pub(super) self_loop: Vec<f32>,
    /// Moves on within a phone: `moves[move_at[s]..move_at[s + 1]]`.
    move_at: Vec<u32>,
    moves: Vec<(u32, f32)>,
    /// The shared lists a phone left from each state enters:
    /// `exit_lists[exit_at[s]..exit_at[s + 1]]`.
    exit_at: Vec<u32>,
    exit_lists: Vec<u32>,
    /// The graph's shared lists, each entry the first state of the HMMs it entered: made
    /// as the search first enters each (a short clip enters few).
    lists: Vec<OnceCell<Successors>>,
    graph: &'g PhoneGraph,
    /// Each node's first state.
    root_of: Vec<u32>,
    /// Scratch for [`StateTree::list`]: the last list each first state was put in.
    seen: RefCell<Vec<u32>>,
    /// The states a path may start in.
    pub(super) starts: Vec<u32>,
}

/// One vertex of the tree while it is built: its first child and next sibling (by senone).
struct Vertex {
    senone: u16,
    first_child: u32,
    sibling: u32,
}

impl<'g> StateTree<'g> {
    /// The tree of `graph`'s HMMs (`h`, built for it), or none when the graph is not a loop
    /// of shared lists (every node must leave through one) or a transition matrix moves
    /// backwards (the states would not form a tree).
    pub(super) fn build(graph: &'g PhoneGraph, h: &Hmms, sen_to_ci: &[u16]) -> Option<Self> {
        let n = graph.nodes.len();
        let ns = h.n_state;
        let nd = ns + 1;
        if n == 0
            || graph.shared.is_empty()
            || graph.shared_of.len() != n
            || graph.shared_of.iter().any(|k| k.is_none())
            || graph.nodes.iter().any(|nd| !nd.next.is_empty())
        {
            return None;
        }
        // Each matrix once, not once a node (the shipped loop's 29,322 nodes use 42).
        for m in h.matrices() {
            for from in 0..ns {
                if (0..from).any(|to| m[from * nd + to] != f32::NEG_INFINITY) {
                    return None;
                }
            }
        }
        // HMMs share a first state only if the same lists enter them with the same weights:
        // which lists do, as a hash of (list, weight) in order (two of the shipped loop's
        // 29,322 HMMs collide with odds of about 10⁻¹¹), and whether they start a path.
        let mut entered_by = vec![0u64; n];
        for (k, list) in graph.shared.iter().enumerate() {
            for run in &list.runs {
                // The run's weight too: HMMs a list enters with different weights differ.
                let entry = k as u64 | (run.weight.to_bits() as u64) << 32;
                for &m in &list.next[run.start as usize..run.end as usize] {
                    let e = &mut entered_by[m as usize];
                    *e = mix(*e, entry);
                }
            }
        }
        let mut is_start = vec![false; n];
        for &s in &graph.starts {
            is_start[s as usize] = true;
        }
        // The vertices: a root for each (phone, matrix, entries, final, first senone), then a
        // child of each vertex for each senone its HMMs continue with.
        // (phone, start, final, first senone, matrix) in one word, then the entries' hash.
        type RootKey = (u64, u64);
        let mut roots: HashMap<RootKey, u32, foldhash::fast::FixedState> =
            HashMap::with_capacity_and_hasher(n / 4, foldhash::fast::FixedState::default());
        let mut vertices: Vec<Vertex> = Vec::with_capacity(2 * n);
        // Each state's senone, codebook, node, ln exit and self-loop, as it is made.
        let mut senones: Vec<u16> = Vec::with_capacity(2 * n);
        let mut codebooks: Vec<u16> = Vec::with_capacity(2 * n);
        let mut node_of: Vec<u32> = Vec::with_capacity(2 * n);
        let mut exit: Vec<f32> = Vec::with_capacity(2 * n);
        let mut self_loop: Vec<f32> = Vec::with_capacity(2 * n);
        // Moves between vertices (from, to, ln probability) and exits (vertex, list).
        let mut edges: Vec<(u32, u32, f32)> = Vec::with_capacity(4 * n);
        let mut exits: Vec<(u32, u32)> = Vec::with_capacity(n + n / 2);
        let mut root_of = vec![NONE; n];
        let mut path = vec![0u32; ns];
        for node in 0..n {
            let hmm = &h.senones[node * ns..(node + 1) * ns];
            let m = h.matrix(node);
            for pos in 0..ns {
                let sen = hmm[pos];
                // The vertex, whether it is new, and (new) the sibling it is linked before.
                let (v, new, sibling) = if pos == 0 {
                    let key = (
                        (graph.nodes[node].phone as u64) << 56
                            | (is_start[node] as u64) << 49
                            | (graph.finals[node] as u64) << 48
                            | (sen as u64) << 32
                            | h.tmat(node) as u64,
                        entered_by[node],
                    );
                    let next = vertices.len() as u32;
                    let v = *roots.entry(key).or_insert(next);
                    (v, v == next, NONE)
                } else {
                    let parent = path[pos - 1] as usize;
                    let first = vertices[parent].first_child;
                    let mut c = first;
                    while c != NONE && vertices[c as usize].senone != sen {
                        c = vertices[c as usize].sibling;
                    }
                    if c == NONE {
                        c = vertices.len() as u32;
                        vertices[parent].first_child = c;
                        (c, true, first)
                    } else {
                        (c, false, NONE)
                    }
                };
                if new {
                    vertices.push(Vertex {
                        senone: sen,
                        first_child: NONE,
                        sibling,
                    });
                    senones.push(sen);
                    codebooks.push(sen_to_ci[sen as usize]);
                    node_of.push(node as u32);
                    exit.push(m[pos * nd + ns]);
                    self_loop.push(m[pos * nd + pos]);
                    // A vertex's ancestors are fixed, so its moves in are made once, here.
                    for from in 0..pos {
                        let lp = m[from * nd + pos];
                        if lp != f32::NEG_INFINITY {
                            edges.push((path[from], v, lp));
                        }
                    }
                }
                path[pos] = v;
            }
            root_of[node] = path[0];
            let list = graph.shared_of[node].expect("checked above");
            for (pos, &v) in path.iter().enumerate() {
                if m[pos * nd + ns] != f32::NEG_INFINITY {
                    exits.push((v, list));
                }
            }
        }
        let n_states = vertices.len();
        drop((roots, vertices));
        // Moves and exits by state (counted, then filled; the order within a state is the
        // order they were made in).
        let (move_at, moves) = gather(n_states, edges.iter().map(|&(u, v, lp)| (u, (v, lp))));
        let (exit_at, exit_lists) = distinct(gather(n_states, exits.iter().copied()));
        // A first state is shared only by HMMs that all start a path, or none.
        let mut root_starts = vec![false; n_states];
        for &s in &graph.starts {
            root_starts[root_of[s as usize] as usize] = true;
        }
        let starts = (0..n_states as u32)
            .filter(|&s| root_starts[s as usize])
            .collect();
        Some(StateTree {
            senones,
            codebooks,
            node: node_of,
            exit,
            self_loop,
            move_at,
            moves,
            exit_at,
            exit_lists,
            lists: (0..graph.shared.len()).map(|_| OnceCell::new()).collect(),
            graph,
            root_of,
            seen: RefCell::new(vec![NONE; n_states]),
            starts,
        })
    }

    /// Shared list `k` of the graph, entering first states.
    pub(super) fn list(&self, k: usize) -> &Successors {
        self.lists[k].get_or_init(|| {
            // Each first state once: its HMMs share one phone, and so one weight.
            let list = &self.graph.shared[k];
            let mut seen = self.seen.borrow_mut();
            let mut out = Successors {
                next: Vec::new(),
                runs: Vec::with_capacity(list.runs.len()),
            };
            for run in &list.runs {
                let start = out.next.len() as u32;
                let mut last = NONE;
                for &m in &list.next[run.start as usize..run.end as usize] {
                    let r = self.root_of[m as usize];
                    if r != last && seen[r as usize] != k as u32 {
                        seen[r as usize] = k as u32;
                        out.next.push(r);
                    }
                    last = r;
                }
                out.runs.push(WeightRun {
                    start,
                    end: out.next.len() as u32,
                    ..*run
                });
            }
            out
        })
    }

    /// The states of the tree.
    pub(super) fn n_states(&self) -> usize {
        self.senones.len()
    }

    /// The moves on within a phone from state `s` (its self-loop is [`StateTree::self_loop`]).
    #[inline]
    pub(super) fn moves(&self, s: usize) -> &[(u32, f32)] {
        &self.moves[self.move_at[s] as usize..self.move_at[s + 1] as usize]
    }

    /// The shared lists a phone left from state `s` enters.
    #[inline]
    pub(super) fn exit_lists(&self, s: usize) -> &[u32] {
        &self.exit_lists[self.exit_at[s] as usize..self.exit_at[s + 1] as usize]
    }
}

/// [`gather`]'s output with each state's repeated values dropped (a state's values are few:
/// the lists of the HMMs below it; in the shipped loop only a last state leaves, so none
/// repeats).
fn distinct((at, values): (Vec<u32>, Vec<u32>)) -> (Vec<u32>, Vec<u32>) {
    if at.windows(2).all(|w| w[1] - w[0] <= 1) {
        return (at, values);
    }
    let mut out_at = Vec::with_capacity(at.len());
    let mut out = Vec::with_capacity(values.len());
    out_at.push(0);
    for w in at.windows(2) {
        let first = out.len();
        for &v in &values[w[0] as usize..w[1] as usize] {
            if !out[first..].contains(&v) {
                out.push(v);
            }
        }
        out_at.push(out.len() as u32);
    }
    (out_at, out)
}

/// `hash` with one more entry: an xor, multiply and rotation, each one to one, so different
/// sequences of entries collide only by chance.
#[inline]
fn mix(hash: u64, entry: u64) -> u64 {
    ((hash ^ entry.wrapping_add(1)).wrapping_mul(0x9e37_79b9_7f4a_7c15)).rotate_left(29)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speech::acoustic::AcousticModel;
    use crate::speech::recognise::triphone_loop;
    use crate::speech::viterbi::hmms;

    #[test]
    fn the_shipped_loop_shares_its_first_states_and_keeps_every_hmm_whole() {
        let am = AcousticModel::builtin();
        let g = triphone_loop(&am, |a, b| -((a as usize * 64 + b as usize) as f32), None);
        let h = hmms(&g, &am, 1);
        let ns = h.n_state;
        let t = StateTree::build(&g, &h, &am.files.mdef.sen_to_ci).unwrap();
        // 48,537 states for 29,322 HMMs of 3 (87,966); the lists' 238,397 entries enter
        // 53,822 first states.
        assert!(
            t.n_states() * 10 < g.nodes.len() * ns * 6,
            "{}",
            t.n_states()
        );
        let before: usize = g.shared.iter().map(|l| l.next.len()).sum();
        let after: usize = (0..g.shared.len()).map(|k| t.list(k).next.len()).sum();
        assert!(after * 4 < before, "{after} entries for {before}");
        // Every HMM is a path from its first state through states with its senones, each
        // move with its matrix's probability, to a state that leaves into its list.
        for node in (0..g.nodes.len()).step_by(13) {
            let m = h.matrix(node);
            let senones = &h.senones[node * ns..(node + 1) * ns];
            let mut path = vec![t.root_of[node] as usize];
            for pos in 1..ns {
                let here = path[pos - 1];
                let lp = m[(pos - 1) * (ns + 1) + pos];
                let next: Vec<usize> = t
                    .moves(here)
                    .iter()
                    .filter(|&&(_, p)| p == lp)
                    .map(|&(to, _)| to as usize)
                    .filter(|&to| t.senones[to] == senones[pos])
                    .collect();
                assert_eq!(next.len(), 1, "node {node} position {pos}");
                path.push(next[0]);
            }
            for (pos, &s) in path.iter().enumerate() {
                assert_eq!(t.senones[s], senones[pos]);
                assert_eq!(t.exit[s], m[pos * (ns + 1) + ns]);
                assert_eq!(g.nodes[t.node[s] as usize].phone, g.nodes[node].phone);
                assert_eq!(t.self_loop[s], m[pos * (ns + 1) + pos]);
                assert!(t.moves(s).iter().all(|&(v, _)| v as usize != s));
                if t.exit[s] != f32::NEG_INFINITY {
                    assert!(t.exit_lists(s).contains(&g.shared_of[node].unwrap()));
                }
            }
        }
        // A list enters the first states of its HMMs, each once, with the same weights.
        for k in (0..g.shared.len()).step_by(11) {
            let (list, tl) = (&g.shared[k], t.list(k));
            assert_eq!(list.runs.len(), tl.runs.len());
            for (r, tr) in list.runs.iter().zip(&tl.runs) {
                assert_eq!(r.weight, tr.weight);
                let mut want: Vec<u32> = list.next[r.start as usize..r.end as usize]
                    .iter()
                    .map(|&m| t.root_of[m as usize])
                    .collect();
                want.sort_unstable();
                want.dedup();
                let mut got = tl.next[tr.start as usize..tr.end as usize].to_vec();
                got.sort_unstable();
                assert_eq!(got, want, "list {k}");
            }
        }
    }

    #[test]
    fn hmms_a_list_enters_with_different_weights_share_no_state() {
        let am = AcousticModel::builtin();
        let mut g = triphone_loop(&am, |_, _| 0.0, None);
        // Every list's first run split in two, the second half entered more lightly.
        for list in &mut g.shared {
            let r = list.runs[0];
            let mid = (r.start + r.end) / 2;
            list.runs[0].end = mid;
            list.runs.push(WeightRun {
                weight: r.weight - 1.0,
                start: mid,
                end: r.end,
                phone: r.phone,
            });
        }
        let h = hmms(&g, &am, 1);
        let t = StateTree::build(&g, &h, &am.files.mdef.sen_to_ci).unwrap();
        // Without the weights in the key, 1,859 of the 2,052 lists have a first
        // state shared across the two halves.
        for list in &g.shared {
            let roots = |r: &WeightRun| -> Vec<u32> {
                list.next[r.start as usize..r.end as usize]
                    .iter()
                    .map(|&m| t.root_of[m as usize])
                    .collect()
            };
            let (a, b) = (roots(&list.runs[0]), roots(list.runs.last().unwrap()));
            assert!(a.iter().all(|s| !b.contains(s)));
        }
    }

    #[test]
    fn a_graph_that_is_not_a_loop_of_shared_lists_is_searched_hmm_by_hmm() {
        let am = AcousticModel::builtin();
        let words = [crate::speech::graph::WordChoice {
            text: "mary".into(),
            prons: vec![["m", "eh", "r", "iy"]
                .iter()
                .map(|p| crate::phonetics::Phone::parse(p).unwrap())
                .collect()],
        }];
        let g = PhoneGraph::for_words(&words, &am, Default::default());
        let h = hmms(&g, &am, 1);
        assert!(StateTree::build(&g, &h, &am.files.mdef.sen_to_ci).is_none());
    }
}
