//! Time-synchronous Viterbi search with a beam over a graph of phone HMMs: the best path,
//! each phone's first and last frame and score, in time linear in the number of frames and
//! memory for the histories of the paths the beam keeps alive (dead ones are dropped as they
//! accumulate) besides a slot for every state. A free loop of shared successor lists is
//! searched with its HMMs' common first states merged ([`StateTree`]).

use super::acoustic::{AcousticModel, FrameScores};
use super::features::Features;
use super::graph::{PhoneGraph, Successors, WeightRun};
use super::state_tree::StateTree;
use crate::phonetics::Phone;

const NONE: u32 = u32::MAX;
/// Frames scored together: each codebook a block needs is read once for the rest of it.
const BATCH: usize = 8;
/// Graphs up to this many nodes have their frames scored in batches.
const BATCH_GRAPH_NODES: usize = 128;

/// Search settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchOptions {
    /// States scoring more than this many nats below the frame's best are dropped.
    pub beam: f32,
    /// Frames per 10 ms model frame (2 = features every 5 ms; transitions are slowed and
    /// acoustic scores weighted so a phone's expected length in seconds stays the same).
    pub frame_factor: usize,
    /// Added (in nats) each time a phone is entered: negative favours fewer phones.
    pub phone_penalty: f32,
    /// At most this many states survive a frame (0: no limit), the best ones; in a free
    /// loop a state its HMMs share counts once.
    pub max_active: usize,
    /// Phone exits more than this many nats below the frame's best exit are not followed.
    pub exit_beam: f32,
    /// A phone is entered only with a score within this many nats below the pruning floor of
    /// the frame it leaves (the best score minus `beam`, or the `max_active`-th best when that
    /// is higher): the states it would join are scored like the ones that survived.
    pub entry_beam: f32,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            beam: 150.0,
            frame_factor: 1,
            phone_penalty: 0.0,
            max_active: 0,
            exit_beam: f32::INFINITY,
            entry_beam: f32::INFINITY,
        }
    }
}

/// One phone of the best path: graph node, frames `start..end`, and its share of the
/// path score (acoustic plus transitions, in nats).
#[derive(Clone, Debug, PartialEq)]
pub struct PathPhone {
    /// The graph node (for a free loop searched as shared states, one whose states the path
    /// took: one of the HMMs with the same senones and transitions).
    pub node: u32,
    /// First frame.
    pub start: usize,
    /// One past its last frame.
    pub end: usize,
    /// Its share of the path score.
    pub score: f32,
    /// Acoustic score alone (unweighted ln likelihood of its frames).
    pub acoustic: f32,
}

/// Why no path was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// The audio has fewer frames than the shortest path needs.
    #[error("the audio has {frames} frames but the phones need at least {needed}: it is too short for the text")]
    TooShort {
        /// Frames of audio.
        frames: usize,
        /// Frames the phones need.
        needed: usize,
    },
    /// The beam lost every path.
    #[error("no path through the phones survived the search beam at frame {frame}: the audio does not match the text")]
    NoPath {
        /// Where.
        frame: usize,
    },
}

#[derive(Clone, Copy, Debug)]
struct Hist {
    node: u32,
    start: u32,
    prev: u32,
    /// The node of the state the phone before was left from (in a tree of shared states,
    /// `prev`'s `node` is only the one that made its first state), or NONE.
    left_from: u32,
    /// Path score and acoustic total when the phone was entered.
    entry_score: f32,
    entry_acoustic: f32,
}

/// The best path into one state for the coming frame.
#[derive(Clone, Copy)]
struct Slot {
    score: f32,
    acoustic: f32,
    hist: u32,
    /// The frame it is for, times two, plus one if the path enters a phone there.
    stamp: u32,
}

impl Slot {
    const EMPTY: Slot = Slot {
        score: f32::NEG_INFINITY,
        acoustic: 0.0,
        hist: NONE,
        stamp: u32::MAX,
    };

    fn stamp(frame: u32, entered: bool) -> u32 {
        frame << 1 | entered as u32
    }

    fn frame(&self) -> u32 {
        self.stamp >> 1
    }

    fn entered(&self) -> bool {
        self.stamp & 1 == 1
    }
}

/// A state that survived the beam, with its path.
#[derive(Clone, Copy)]
struct Token {
    state: u32,
    score: f32,
    acoustic: f32,
    hist: u32,
}

/// State `state`'s node and state within the node, for nodes of `ns` states: a division the
/// compiler makes a multiplication for the usual 3 and 5 states.
#[inline]
fn place(state: u32, ns: usize) -> (usize, usize) {
    let s = state as usize;
    match ns {
        3 => (s / 3, s % 3),
        5 => (s / 5, s % 5),
        _ => (s / ns, s % ns),
    }
}

/// `v`'s bits as an integer that orders as [`f32::total_cmp`] orders the floats.
#[inline]
fn ordered_bits(v: f32) -> u32 {
    let b = v.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 1 << 31
    }
}

/// The float whose [`ordered_bits`] are `k`.
#[inline]
fn from_ordered_bits(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & !(1 << 31) } else { !k })
}

/// Histories kept before the first compaction (1.3 MB).
const COMPACT_HISTORIES_FROM: usize = 1 << 16;

/// Drops the histories no surviving path leads back to and renumbers the rest, in order
/// (each still after the one it points back to); `new_index` is scratch. A free loop enters
/// hundreds of phones a frame that later die: uncompacted, they cost 1.3 MB a second of
/// audio; compacted, memory stays near what the live paths hold (they share all but their
/// last few phones).
fn compact_histories(hist: &mut Vec<Hist>, active: &mut [Token], new_index: &mut Vec<u32>) {
    const LIVE: u32 = 0;
    new_index.clear();
    new_index.resize(hist.len(), NONE);
    for tok in active.iter() {
        let mut h = tok.hist;
        while h != NONE && new_index[h as usize] == NONE {
            new_index[h as usize] = LIVE;
            h = hist[h as usize].prev;
        }
    }
    let mut kept = 0;
    for i in 0..hist.len() {
        if new_index[i] == NONE {
            continue;
        }
        let mut e = hist[i];
        debug_assert!(
            e.prev == NONE || (e.prev as usize) < i,
            "a history follows a later one"
        );
        if e.prev != NONE {
            e.prev = new_index[e.prev as usize];
        }
        hist[kept] = e;
        new_index[i] = kept as u32;
        kept += 1;
    }
    hist.truncate(kept);
    for tok in active.iter_mut() {
        if tok.hist != NONE {
            tok.hist = new_index[tok.hist as usize];
        }
    }
}

/// The HMM of each node: its senones, and its transition matrix (one of the model's few).
pub(super) struct Hmms {
    pub(super) n_state: usize,
    pub(super) senones: Vec<u16>,
    /// Each state's codebook (its senone's base phone): one load where the senone's
    /// would need a second.
    pub(super) codebooks: Vec<u16>,
    /// Each node's matrix in `trans`.
    tmat_of: Vec<u32>,
    /// ln transitions `[matrix][from][to]` (last column = exit).
    trans: Vec<f32>,
}

impl Hmms {
    /// Node `node`'s ln transitions `[from][to]` (last column = exit).
    #[inline]
    pub(super) fn matrix(&self, node: usize) -> &[f32] {
        let size = self.n_state * (self.n_state + 1);
        let t = self.tmat_of[node] as usize * size;
        &self.trans[t..t + size]
    }

    /// Every transition matrix of the model, each `[from][to]` (last column = exit).
    pub(super) fn matrices(&self) -> impl Iterator<Item = &[f32]> {
        self.trans.chunks_exact(self.n_state * (self.n_state + 1))
    }

    /// Node `node`'s transition matrix (an index among the model's).
    #[inline]
    pub(super) fn tmat(&self, node: usize) -> u32 {
        self.tmat_of[node]
    }
}

/// The states a search walks and the moves between them: a graph's HMMs one by one
/// ([`Flat`]), or with the states they share merged ([`StateTree`]).
trait Topology {
    /// Every state (they are numbered from 0).
    fn n_states(&self) -> usize;
    /// The senone state `st` emits with.
    fn senone(&self, st: usize) -> usize;
    /// That senone's codebook.
    fn codebook(&self, st: usize) -> usize;
    /// A graph node `st` belongs to, for the path (all it may stand for have its phone).
    fn node(&self, st: usize) -> usize;
    /// ln probability of leaving the phone from `st` (−∞: it cannot).
    fn exit(&self, st: usize) -> f32;
    /// Each move within the phone from `st`, its self-loop included: (state, ln probability).
    fn for_each_move(&self, st: usize, f: impl FnMut(usize, f32));
    /// The shared lists a phone left from `st` enters; empty: its node's own `next`.
    fn exit_lists(&self, st: usize) -> &[u32];
    /// Shared list `k`, its entries read by [`Topology::entry_state`].
    fn list(&self, k: usize) -> &Successors;
    /// The state a list's (or a node's `next`'s) entry `m` is entered at.
    fn entry_state(&self, m: u32) -> usize;
    /// The states a path may start in.
    fn starts(&self) -> Vec<usize>;
}

/// A graph's HMMs one by one: state `node · n_state + s`.
struct Flat<'a> {
    graph: &'a PhoneGraph,
    h: &'a Hmms,
    /// Each node's shared list (`NONE`: its own `next`).
    list_of: Vec<u32>,
}

impl<'a> Flat<'a> {
    fn new(graph: &'a PhoneGraph, h: &'a Hmms) -> Flat<'a> {
        let list_of = (0..graph.nodes.len())
            .map(|n| graph.shared_list(n).map_or(NONE, |k| k as u32))
            .collect();
        Flat { graph, h, list_of }
    }
}

impl Topology for Flat<'_> {
    fn n_states(&self) -> usize {
        self.graph.nodes.len() * self.h.n_state
    }
    #[inline]
    fn senone(&self, st: usize) -> usize {
        self.h.senones[st] as usize
    }
    #[inline]
    fn codebook(&self, st: usize) -> usize {
        self.h.codebooks[st] as usize
    }
    #[inline]
    fn node(&self, st: usize) -> usize {
        place(st as u32, self.h.n_state).0
    }
    #[inline]
    fn exit(&self, st: usize) -> f32 {
        let ns = self.h.n_state;
        let (node, from) = place(st as u32, ns);
        self.h.matrix(node)[from * (ns + 1) + ns]
    }
    #[inline]
    fn for_each_move(&self, st: usize, mut f: impl FnMut(usize, f32)) {
        let ns = self.h.n_state;
        let (node, from) = place(st as u32, ns);
        let base = node * ns;
        let row = &self.h.matrix(node)[from * (ns + 1)..from * (ns + 1) + ns];
        for (to, &lp) in row.iter().enumerate() {
            if lp != f32::NEG_INFINITY {
                f(base + to, lp);
            }
        }
    }
    #[inline]
    fn exit_lists(&self, st: usize) -> &[u32] {
        let k = &self.list_of[self.node(st)];
        if *k == NONE {
            &[]
        } else {
            std::slice::from_ref(k)
        }
    }
    #[inline]
    fn list(&self, k: usize) -> &Successors {
        &self.graph.shared[k]
    }
    #[inline]
    fn entry_state(&self, m: u32) -> usize {
        m as usize * self.h.n_state
    }
    fn starts(&self) -> Vec<usize> {
        self.graph
            .starts
            .iter()
            .map(|&s| self.entry_state(s))
            .collect()
    }
}

impl Topology for StateTree<'_> {
    fn n_states(&self) -> usize {
        StateTree::n_states(self)
    }
    #[inline]
    fn senone(&self, st: usize) -> usize {
        self.senones[st] as usize
    }
    #[inline]
    fn codebook(&self, st: usize) -> usize {
        self.codebooks[st] as usize
    }
    #[inline]
    fn node(&self, st: usize) -> usize {
        self.node[st] as usize
    }
    #[inline]
    fn exit(&self, st: usize) -> f32 {
        self.exit[st]
    }
    #[inline]
    fn for_each_move(&self, st: usize, mut f: impl FnMut(usize, f32)) {
        let own = self.self_loop[st];
        if own != f32::NEG_INFINITY {
            f(st, own);
        }
        for &(to, lp) in self.moves(st) {
            f(to as usize, lp);
        }
    }
    #[inline]
    fn exit_lists(&self, st: usize) -> &[u32] {
        StateTree::exit_lists(self, st)
    }
    #[inline]
    fn list(&self, k: usize) -> &Successors {
        StateTree::list(self, k)
    }
    #[inline]
    fn entry_state(&self, m: u32) -> usize {
        m as usize
    }
    fn starts(&self) -> Vec<usize> {
        self.starts.iter().map(|&s| s as usize).collect()
    }
}

pub(super) fn hmms(graph: &PhoneGraph, am: &AcousticModel, factor: usize) -> Hmms {
    let mdef = &am.files.mdef;
    let ns = mdef.n_emit_state;
    let nd = ns + 1;
    let mut senones = Vec::with_capacity(graph.nodes.len() * ns);
    let mut tmat_of = Vec::with_capacity(graph.nodes.len());
    for node in &graph.nodes {
        let pid = node.model_phone as usize;
        senones.extend_from_slice(mdef.senones(pid));
        tmat_of.push(mdef.phone(pid).tmat);
    }
    let mut trans = am.files.transitions.clone();
    if factor > 1 {
        // Slow each state down: leave with 1/factor of the probability each (shorter) frame.
        let f = factor as f32;
        for (r, row) in trans.chunks_exact_mut(nd).enumerate() {
            let from = r % ns;
            let leave: f32 = row
                .iter()
                .enumerate()
                .filter(|(to, _)| *to != from)
                .map(|(_, v)| v.exp())
                .sum();
            for (to, v) in row.iter_mut().enumerate() {
                *v = if to == from {
                    (1.0 - leave / f).max(1e-12).ln()
                } else {
                    *v - f.ln()
                };
            }
        }
    }
    let codebooks = senones
        .iter()
        .map(|&s| mdef.sen_to_ci[s as usize])
        .collect();
    Hmms {
        n_state: ns,
        senones,
        codebooks,
        tmat_of,
        trans,
    }
}

/// The best path through `graph` over all frames of `feats` (ending in a final node).
pub fn best_path(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    opts: &SearchOptions,
) -> Result<(Vec<PathPhone>, f32), SearchError> {
    let factor = opts.frame_factor.max(1);
    let h = hmms(graph, am, factor);
    let ns = h.n_state;
    let n_frames = feats.n_frames();
    let needed = graph.min_frames(ns);
    if n_frames < needed || n_frames == 0 {
        return Err(SearchError::TooShort {
            frames: n_frames,
            needed,
        });
    }
    // Slots stamp frames in 31 bits (about 248 days of 10 ms frames).
    debug_assert!(n_frames < (u32::MAX >> 1) as usize);
    match StateTree::build(graph, &h, &am.files.mdef.sen_to_ci) {
        Some(tree) => search(graph, am, feats, opts, &tree),
        None => search(graph, am, feats, opts, &Flat::new(graph, &h)),
    }
}

/// [`best_path`] over the states of `top`.
fn search(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    opts: &SearchOptions,
    top: &impl Topology,
) -> Result<(Vec<PathPhone>, f32), SearchError> {
    let factor = opts.frame_factor.max(1);
    let n_frames = feats.n_frames();
    let weight = 1.0 / factor as f32;
    let n_states = top.n_states();
    // Every state's path into the coming frame, 16 bytes a state; `stamp` says for
    // which frame it holds one.
    let mut next = vec![Slot::EMPTY; n_states];
    // For a state entered as a phone's first, the node of the state its best path left the
    // phone before from (read when the entry becomes a history).
    let mut entered_from = vec![NONE; n_states];
    // This frame's surviving states, in the order they were reached.
    let mut active: Vec<Token> = Vec::new();
    // The states reached for the coming frame, and (while it is scored) their new scores.
    let mut next_active: Vec<u32> = Vec::new();
    let mut scored: Vec<(f32, f32)> = Vec::new();
    let mut hist: Vec<Hist> = Vec::new();
    // Histories are compacted when they reach this many (twice those kept the last time).
    let mut compact_at = COMPACT_HISTORIES_FROM;
    let mut new_index: Vec<u32> = Vec::new();
    let mut scratch: Vec<u32> = Vec::new();
    let n_cb = am.n_codebooks();
    let mut cb_needed = vec![false; n_cb];
    let mut sen_stamp = vec![u32::MAX; am.files.mdef.n_sen];
    let mut sen_score = vec![0f32; am.files.mdef.n_sen];
    let mut fs_one: FrameScores = am.new_frame_scores();
    // The best exit into each shared successor list this frame (score, acoustic, history,
    // the node of the state it left from).
    const JUNCTION_EMPTY: (f32, f32, u32, u32) = (f32::NEG_INFINITY, 0.0, NONE, NONE);
    let mut junction = vec![JUNCTION_EMPTY; graph.shared.len()];
    let mut touched: Vec<u32> = Vec::new();
    // A small graph, or a free loop (its nodes share successor lists), keeps many codebooks
    // busy every frame: score blocks of frames at once, reading each codebook once a block.
    let batched = graph.nodes.len() <= BATCH_GRAPH_NODES || !graph.shared.is_empty();
    let mut batch: Option<Vec<FrameScores>> =
        batched.then(|| (0..BATCH).map(|_| am.new_frame_scores()).collect());
    // In a block: the frame from which each codebook has been scored (NONE: not yet).
    let mut cb_from = vec![NONE; n_cb];
    let mut cb_missing = vec![false; n_cb];

    // Frame 0: enter every start node.
    for st in top.starts() {
        if next[st].frame() != 0 {
            next_active.push(st as u32);
        }
        next[st] = Slot {
            score: opts.phone_penalty,
            acoustic: 0.0,
            hist: NONE,
            stamp: Slot::stamp(0, true),
        };
    }
    for t in 0..n_frames {
        // Emissions: in blocks of frames (above), or only the codebooks the frame's states
        // need (a long transcript touches few a frame).
        cb_needed.iter_mut().for_each(|c| *c = false);
        for &st in &next_active {
            cb_needed[top.codebook(st as usize)] = true;
        }
        let fs: &FrameScores = if let Some(b) = batch.as_mut() {
            // A codebook is scored from the first frame of the block that needs it to the
            // block's end, in one pass over its Gaussians.
            let start = t - t % BATCH;
            if t == start {
                cb_from.iter_mut().for_each(|f| *f = NONE);
            }
            let mut missing = false;
            for (cb, (&need, from)) in cb_needed.iter().zip(&cb_from).enumerate() {
                cb_missing[cb] = need && *from == NONE;
                missing |= cb_missing[cb];
            }
            if missing {
                let end = (start + BATCH).min(n_frames);
                let frames: Vec<&[f32]> = (t..end).map(|k| feats.frame(k)).collect();
                am.score_frames(&frames, |cb| cb_missing[cb], &mut b[t - start..end - start]);
                for (from, &m) in cb_from.iter_mut().zip(&cb_missing) {
                    if m {
                        *from = t as u32;
                    }
                }
            }
            &b[t - start]
        } else {
            am.score_frame(feats.frame(t), |cb| cb_needed[cb], &mut fs_one);
            &fs_one
        };
        let mut best = f32::NEG_INFINITY;
        scored.clear();
        for &st in &next_active {
            let st = st as usize;
            let sen = top.senone(st);
            if sen_stamp[sen] != t as u32 {
                sen_stamp[sen] = t as u32;
                sen_score[sen] = am.senone_score(sen, fs);
            }
            let a = sen_score[sen];
            let slot = &next[st];
            let score = slot.score + a * weight;
            scored.push((score, slot.acoustic + a));
            // A comparison, not `f32::max` (whose NaN handling costs): scores are never NaN.
            if score > best {
                best = score;
            }
        }
        // Keep what the beam allows; a phone entered this frame that survives becomes a
        // history (its entry scores are the slot's, from before this frame's emission).
        let mut floor = best - opts.beam;
        if opts.max_active > 0 && next_active.len() > opts.max_active {
            // Selected as integers that order as the scores do (`f32::total_cmp`'s order):
            // an integer comparison costs a third of `total_cmp`'s.
            scratch.clear();
            scratch.extend(scored.iter().map(|v| ordered_bits(v.0)));
            let k = scratch.len() - opts.max_active;
            let (_, kth, _) = scratch.select_nth_unstable(k);
            floor = floor.max(from_ordered_bits(*kth));
        }
        active.clear();
        // The best exit among the survivors, for the exit beam (forced alignment, with
        // none, follows every exit).
        let follow_exits = opts.exit_beam.is_finite();
        let mut best_exit = f32::NEG_INFINITY;
        for (&st, &(score, acoustic)) in next_active.iter().zip(&scored) {
            if score < floor {
                continue;
            }
            if follow_exits {
                let exit = score + top.exit(st as usize);
                if exit > best_exit {
                    best_exit = exit;
                }
            }
            let slot = &next[st as usize];
            let mut from = slot.hist;
            if slot.entered() {
                hist.push(Hist {
                    node: top.node(st as usize) as u32,
                    start: t as u32,
                    prev: slot.hist,
                    left_from: entered_from[st as usize],
                    entry_score: slot.score,
                    entry_acoustic: slot.acoustic,
                });
                from = (hist.len() - 1) as u32;
            }
            active.push(Token {
                state: st,
                score,
                acoustic,
                hist: from,
            });
        }
        next_active.clear();
        if active.is_empty() {
            return Err(SearchError::NoPath { frame: t });
        }
        if t + 1 == n_frames {
            break;
        }
        if hist.len() >= compact_at {
            compact_histories(&mut hist, &mut active, &mut new_index);
            compact_at = (2 * hist.len()).max(COMPACT_HISTORIES_FROM);
        }
        // Transitions into frame t + 1. Phone exits far below the best exit are not expanded
        // (each fans out to every successor of its node).
        let tn = (t + 1) as u32;
        let exit_floor = if follow_exits {
            best_exit - opts.exit_beam
        } else {
            f32::NEG_INFINITY
        };
        let entry_floor = floor - opts.entry_beam;
        /// A path into state `d` for frame t + 1 (`entry`: a phone entered there, after
        /// leaving the one before from a state of node `from`).
        macro_rules! reach {
            ($d:expr, $cand:expr, $acoustic:expr, $hist:expr, $entry:expr, $from:expr) => {
                let d = $d;
                let slot = &mut next[d];
                let first = slot.frame() != tn;
                if first {
                    next_active.push(d as u32);
                }
                if first || $cand > slot.score {
                    *slot = Slot {
                        score: $cand,
                        acoustic: $acoustic,
                        hist: $hist,
                        stamp: Slot::stamp(tn, $entry),
                    };
                    if $entry {
                        entered_from[d] = $from;
                    }
                }
            };
        }
        for tok in &active {
            let st = tok.state as usize;
            top.for_each_move(st, |d, lp| {
                reach!(d, tok.score + lp, tok.acoustic, tok.hist, false, NONE);
            });
            let cand = tok.score + top.exit(st);
            if cand == f32::NEG_INFINITY || cand < exit_floor {
                continue;
            }
            let cand = cand + opts.phone_penalty;
            let lists = top.exit_lists(st);
            if lists.is_empty() {
                let gn = &graph.nodes[top.node(st)];
                for (i, &m) in gn.next.iter().enumerate() {
                    let cand = cand + gn.next_weight.get(i).copied().unwrap_or(0.0);
                    if cand >= entry_floor {
                        let from = top.node(st) as u32;
                        reach!(top.entry_state(m), cand, tok.acoustic, tok.hist, true, from);
                    }
                }
            }
            for &k in lists {
                // Nodes sharing a list share its weights: only the best exit into it this
                // frame can win, so the list is walked once, below.
                let k = k as usize;
                if cand > junction[k].0 {
                    if junction[k].0 == f32::NEG_INFINITY {
                        touched.push(k as u32);
                    }
                    junction[k] = (cand, tok.acoustic, tok.hist, top.node(st) as u32);
                }
            }
        }
        for &k in &touched {
            let (cand, a, h, from) = std::mem::replace(&mut junction[k as usize], JUNCTION_EMPTY);
            let list = top.list(k as usize);
            // History weights: the row for the phone before the one left (the pause at the
            // start) and the one left, as the best path into the list has them.
            let row = graph.history.as_ref().and_then(|hw| {
                let e = hist.get(h as usize)?;
                let phone_of =
                    |at: u32| hw.index(graph.nodes[hist[at as usize].node as usize].phone);
                let left = phone_of(h)?;
                let before = if e.prev == NONE {
                    hw.index(Phone::Sil)?
                } else {
                    phone_of(e.prev)?
                };
                Some(hw.row(before, left))
            });
            // Heaviest run first, so the walk stops at the first too light to enter (with
            // history weights, at the first whose bound is). A node appears once in a list,
            // so the order changes nothing but which of two exactly equal paths into a
            // state is reached first (and kept).
            for run in &list.runs {
                let bound = cand + run.weight;
                if bound < entry_floor {
                    break;
                }
                let cand = match row {
                    Some(row) if run.phone != WeightRun::ANY_PHONE => {
                        cand + row[run.phone as usize]
                    }
                    _ => bound,
                };
                if cand < entry_floor {
                    continue;
                }
                for &m in &list.next[run.start as usize..run.end as usize] {
                    reach!(top.entry_state(m), cand, a, h, true, from);
                }
            }
        }
        touched.clear();
    }
    // The best state that can leave a final node.
    let mut best: Option<(f32, &Token)> = None;
    for tok in &active {
        let st = tok.state as usize;
        if !graph.finals[top.node(st)] {
            continue;
        }
        let v = tok.score + top.exit(st);
        if v > f32::NEG_INFINITY && best.is_none_or(|(b, _)| v > b) {
            best = Some((v, tok));
        }
    }
    let Some((total, last)) = best else {
        return Err(SearchError::NoPath { frame: n_frames });
    };
    let mut path = Vec::new();
    let mut end = n_frames;
    let mut end_score = total;
    let mut end_acoustic = last.acoustic;
    let mut hi = last.hist;
    // Each phone's node is the one of the state it was left from: in a tree of shared
    // states that node has every senone the path scored, where the node a phone was entered
    // by may part from it after the first state.
    let mut left_from = top.node(last.state as usize) as u32;
    while hi != NONE {
        let e = hist[hi as usize];
        path.push(PathPhone {
            node: if left_from == NONE { e.node } else { left_from },
            start: e.start as usize,
            end,
            score: end_score - e.entry_score,
            acoustic: end_acoustic - e.entry_acoustic,
        });
        end = e.start as usize;
        end_score = e.entry_score;
        end_acoustic = e.entry_acoustic;
        left_from = e.left_from;
        hi = e.prev;
    }
    path.reverse();
    Ok((path, total))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nodes and start frames a history's chain leads back through.
    fn chain(hist: &[Hist], mut h: u32) -> Vec<(u32, u32, f32)> {
        let mut out = Vec::new();
        while h != NONE {
            let e = hist[h as usize];
            out.push((e.node, e.start, e.entry_score));
            h = e.prev;
        }
        out
    }

    #[test]
    fn ordered_bits_order_as_total_cmp_and_come_back() {
        let v = [
            f32::NEG_INFINITY,
            -1e30,
            -61.5,
            -1.0,
            -f32::MIN_POSITIVE,
            -0.0,
            0.0,
            1e-40,
            2.5,
            f32::MAX,
            f32::INFINITY,
        ];
        for &a in &v {
            assert_eq!(from_ordered_bits(ordered_bits(a)).to_bits(), a.to_bits());
            for &b in &v {
                assert_eq!(
                    ordered_bits(a).cmp(&ordered_bits(b)),
                    a.total_cmp(&b),
                    "{a} {b}"
                );
            }
        }
    }

    #[test]
    fn compacting_histories_keeps_every_live_chain_and_drops_the_dead() {
        // A tree of histories: entry i follows entry i / 3 (the first has none), so most
        // leaves are dead ends; three tokens hold live chains (two share a prefix).
        let hist: Vec<Hist> = (0..300u32)
            .map(|i| Hist {
                node: i * 7 % 11,
                start: i,
                prev: if i == 0 { NONE } else { i / 3 },
                left_from: NONE,
                entry_score: -(i as f32),
                entry_acoustic: 0.0,
            })
            .collect();
        let token = |h: u32| Token {
            state: h,
            score: 0.0,
            acoustic: 0.0,
            hist: h,
        };
        let mut active = vec![token(299), token(298), token(150), token(NONE)];
        let before: Vec<_> = active.iter().map(|t| chain(&hist, t.hist)).collect();
        let mut compacted = hist.clone();
        compact_histories(&mut compacted, &mut active, &mut Vec::new());
        let after: Vec<_> = active.iter().map(|t| chain(&compacted, t.hist)).collect();
        assert_eq!(before, after);
        // Only the entries on those chains are kept: 299 and 298 share 99, 33, 11, 3, 1, 0;
        // 150 adds 150, 50, 16 and 5 (then joins at 1).
        assert_eq!(compacted.len(), 2 + 6 + 3 + 1, "{compacted:?}");
        assert!(compacted
            .iter()
            .enumerate()
            .all(|(i, e)| e.prev == NONE || (e.prev as usize) < i));
    }
}
