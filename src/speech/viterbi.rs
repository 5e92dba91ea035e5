//! Time-synchronous Viterbi search with a beam over a graph of phone HMMs: the best path,
//! each phone's first and last frame and score, in time linear in the number of frames and
//! memory linear in the number of phone entries the beam keeps.

use super::acoustic::{AcousticModel, FrameScores};
use super::features::Features;
use super::graph::PhoneGraph;

const NONE: u32 = u32::MAX;
/// Frames scored together for small graphs.
const BATCH: usize = 16;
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
    /// At most this many states survive a frame (0: no limit), the best ones.
    pub max_active: usize,
    /// Phone exits more than this many nats below the frame's best exit are not followed.
    pub exit_beam: f32,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            beam: 150.0,
            frame_factor: 1,
            phone_penalty: 0.0,
            max_active: 0,
            exit_beam: f32::INFINITY,
        }
    }
}

/// One phone of the best path: graph node, frames `start..end`, and its share of the
/// path score (acoustic plus transitions, in nats).
#[derive(Clone, Debug, PartialEq)]
pub struct PathPhone {
    /// The graph node.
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

#[derive(Clone, Copy)]
struct Hist {
    node: u32,
    start: u32,
    prev: u32,
    /// Path score and acoustic total when the phone was entered.
    entry_score: f32,
    entry_acoustic: f32,
}

/// The HMM of each node: its senones and ln transitions `[from][to]` (last column = exit).
pub(super) struct Hmms {
    pub(super) n_state: usize,
    pub(super) senones: Vec<u16>,
    pub(super) trans: Vec<f32>,
}

pub(super) fn hmms(graph: &PhoneGraph, am: &AcousticModel, factor: usize) -> Hmms {
    let mdef = &am.files.mdef;
    let ns = mdef.n_emit_state;
    let nd = ns + 1;
    let mut senones = Vec::with_capacity(graph.nodes.len() * ns);
    let mut trans = Vec::with_capacity(graph.nodes.len() * ns * nd);
    for node in &graph.nodes {
        let pid = node.model_phone as usize;
        senones.extend_from_slice(mdef.senones(pid));
        let t = mdef.phones[pid].tmat as usize;
        let m = &am.files.transitions[t * ns * nd..(t + 1) * ns * nd];
        for from in 0..ns {
            let row = &m[from * nd..(from + 1) * nd];
            if factor == 1 {
                trans.extend_from_slice(row);
                continue;
            }
            // Slow the state down: leave with 1/factor of the probability each (shorter) frame.
            let f = factor as f32;
            let leave: f32 = row
                .iter()
                .enumerate()
                .filter(|(to, _)| *to != from)
                .map(|(_, v)| v.exp())
                .sum();
            for (to, &v) in row.iter().enumerate() {
                trans.push(if to == from {
                    (1.0 - leave / f).max(1e-12).ln()
                } else {
                    v - f.ln()
                });
            }
        }
    }
    Hmms {
        n_state: ns,
        senones,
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
    let nd = ns + 1;
    let n_frames = feats.n_frames();
    let needed = graph.min_frames(ns);
    if n_frames < needed || n_frames == 0 {
        return Err(SearchError::TooShort {
            frames: n_frames,
            needed,
        });
    }
    let weight = 1.0 / factor as f32;
    let n_states = graph.nodes.len() * ns;
    let mut score = vec![f32::NEG_INFINITY; n_states];
    let mut acoustic = vec![0f32; n_states];
    let mut hist_of = vec![NONE; n_states];
    let mut next_score = vec![f32::NEG_INFINITY; n_states];
    let mut next_acoustic = vec![0f32; n_states];
    let mut next_hist = vec![NONE; n_states];
    // For a state 0 entered this frame: the history it came from (a new entry is made).
    let mut entered = vec![false; n_states];
    let mut stamp = vec![u32::MAX; n_states];
    let mut active: Vec<u32> = Vec::new();
    let mut next_active: Vec<u32> = Vec::new();
    let mut hist: Vec<Hist> = Vec::new();
    let mut scratch: Vec<f32> = Vec::new();
    let n_cb = am.n_codebooks();
    let mut cb_needed = vec![false; n_cb];
    let mut sen_stamp = vec![u32::MAX; am.files.mdef.n_sen];
    let mut sen_score = vec![0f32; am.files.mdef.n_sen];
    let mut fs_one: FrameScores = am.new_frame_scores();
    let sen_to_ci = &am.files.mdef.sen_to_ci;
    let mut graph_cbs = vec![false; n_cb];
    for &sen in &h.senones {
        graph_cbs[sen_to_ci[sen as usize] as usize] = true;
    }
    // The best exit into each shared successor list this frame (score, acoustic, history).
    const JUNCTION_EMPTY: (f32, f32, u32) = (f32::NEG_INFINITY, 0.0, NONE);
    let mut junction = vec![JUNCTION_EMPTY; graph.shared.len()];
    let mut touched: Vec<u32> = Vec::new();
    let mut batch: Option<Vec<FrameScores>> = (graph.nodes.len() <= BATCH_GRAPH_NODES)
        .then(|| (0..BATCH).map(|_| am.new_frame_scores()).collect());

    // Frame 0: enter every start node.
    for &s in &graph.starts {
        let st = s as usize * ns;
        if stamp[st] != 0 {
            stamp[st] = 0;
            next_active.push(st as u32);
        }
        next_score[st] = opts.phone_penalty;
        next_acoustic[st] = 0.0;
        next_hist[st] = NONE;
        entered[st] = true;
    }
    for t in 0..n_frames {
        // Turn this frame's entries into histories.
        for &st in &next_active {
            let st = st as usize;
            if entered[st] {
                entered[st] = false;
                hist.push(Hist {
                    node: (st / ns) as u32,
                    start: t as u32,
                    prev: next_hist[st],
                    entry_score: next_score[st],
                    entry_acoustic: next_acoustic[st],
                });
                next_hist[st] = (hist.len() - 1) as u32;
            }
        }
        // Emissions: a small graph (a phone loop) keeps every codebook busy, so score blocks
        // of frames at once; a long transcript touches few codebooks a frame.
        let fs: &FrameScores = if let Some(b) = batch.as_mut() {
            if t % BATCH == 0 {
                let end = (t + BATCH).min(n_frames);
                let frames: Vec<&[f32]> = (t..end).map(|k| feats.frame(k)).collect();
                am.score_frames(&frames, |cb| graph_cbs[cb], &mut b[..end - t]);
            }
            &b[t % BATCH]
        } else {
            cb_needed.iter_mut().for_each(|c| *c = false);
            for &st in &next_active {
                let sen = h.senones[st as usize] as usize;
                cb_needed[sen_to_ci[sen] as usize] = true;
            }
            am.score_frame(feats.frame(t), |cb| cb_needed[cb], &mut fs_one);
            &fs_one
        };
        let mut best = f32::NEG_INFINITY;
        for &st in &next_active {
            let st = st as usize;
            let sen = h.senones[st] as usize;
            if sen_stamp[sen] != t as u32 {
                sen_stamp[sen] = t as u32;
                sen_score[sen] = am.senone_score(sen, fs);
            }
            let a = sen_score[sen];
            next_score[st] += a * weight;
            next_acoustic[st] += a;
            best = best.max(next_score[st]);
        }
        // Swap in, pruning by the beam.
        for &st in &active {
            score[st as usize] = f32::NEG_INFINITY;
        }
        active.clear();
        let mut floor = best - opts.beam;
        if opts.max_active > 0 && next_active.len() > opts.max_active {
            scratch.clear();
            scratch.extend(next_active.iter().map(|&st| next_score[st as usize]));
            let k = opts.max_active - 1;
            scratch.select_nth_unstable_by(k, |a, b| b.total_cmp(a));
            floor = floor.max(scratch[k]);
        }
        for &st in &next_active {
            let s = st as usize;
            if next_score[s] >= floor {
                score[s] = next_score[s];
                acoustic[s] = next_acoustic[s];
                hist_of[s] = next_hist[s];
                active.push(st);
            }
            next_score[s] = f32::NEG_INFINITY;
        }
        next_active.clear();
        if active.is_empty() {
            return Err(SearchError::NoPath { frame: t });
        }
        if t + 1 == n_frames {
            break;
        }
        // Transitions into frame t + 1. Phone exits far below the best exit are not expanded
        // (each fans out to every successor of its node).
        let tn = (t + 1) as u32;
        let exit_floor = if opts.exit_beam.is_finite() {
            let mut best_exit = f32::NEG_INFINITY;
            for &st in &active {
                let s = st as usize;
                let node = s / ns;
                best_exit = best_exit.max(score[s] + h.trans[(node * ns + s % ns) * nd + ns]);
            }
            best_exit - opts.exit_beam
        } else {
            // Forced alignment follows every exit: no pass over the states for it.
            f32::NEG_INFINITY
        };
        /// A phone exit's path entering node `m`'s first state in frame t + 1.
        macro_rules! enter {
            ($m:expr, $cand:expr, $acoustic:expr, $hist:expr) => {
                let d = $m as usize * ns;
                if stamp[d] != tn {
                    stamp[d] = tn;
                    next_active.push(d as u32);
                    next_score[d] = f32::NEG_INFINITY;
                }
                if $cand > next_score[d] {
                    next_score[d] = $cand;
                    next_acoustic[d] = $acoustic;
                    next_hist[d] = $hist;
                    entered[d] = true;
                }
            };
        }
        for &st in &active {
            let s = st as usize;
            let node = s / ns;
            let from = s % ns;
            let base = node * ns;
            let row = &h.trans[(node * ns + from) * nd..(node * ns + from + 1) * nd];
            let sc = score[s];
            for (to, &lp) in row.iter().enumerate() {
                if lp == f32::NEG_INFINITY {
                    continue;
                }
                let cand = sc + lp;
                if to < ns {
                    let d = base + to;
                    if stamp[d] != tn {
                        stamp[d] = tn;
                        next_active.push(d as u32);
                        next_score[d] = f32::NEG_INFINITY;
                    }
                    if cand > next_score[d] {
                        next_score[d] = cand;
                        next_acoustic[d] = acoustic[s];
                        next_hist[d] = hist_of[s];
                        entered[d] = false;
                    }
                } else if cand >= exit_floor {
                    let cand = cand + opts.phone_penalty;
                    if let Some(k) = graph.shared_list(node) {
                        // Nodes sharing a list share its weights: only the best exit into
                        // it this frame can win, so the list is walked once, below.
                        if cand > junction[k].0 {
                            if junction[k].0 == f32::NEG_INFINITY {
                                touched.push(k as u32);
                            }
                            junction[k] = (cand, acoustic[s], hist_of[s]);
                        }
                    } else {
                        let gn = &graph.nodes[node];
                        for (i, &m) in gn.next.iter().enumerate() {
                            let cand = cand + gn.next_weight.get(i).copied().unwrap_or(0.0);
                            enter!(m, cand, acoustic[s], hist_of[s]);
                        }
                    }
                }
            }
        }
        for &k in &touched {
            let (cand, a, hist) = std::mem::replace(&mut junction[k as usize], JUNCTION_EMPTY);
            let list = &graph.shared[k as usize];
            for (i, &m) in list.next.iter().enumerate() {
                let cand = cand + list.weight.get(i).copied().unwrap_or(0.0);
                enter!(m, cand, a, hist);
            }
        }
        touched.clear();
    }
    // The best state that can leave a final node.
    let mut best: Option<(f32, usize)> = None;
    for &st in &active {
        let s = st as usize;
        let node = s / ns;
        if !graph.finals[node] {
            continue;
        }
        let exit = h.trans[(node * ns + s % ns) * nd + ns];
        let v = score[s] + exit;
        if v > f32::NEG_INFINITY && best.is_none_or(|(b, _)| v > b) {
            best = Some((v, s));
        }
    }
    let Some((total, s)) = best else {
        return Err(SearchError::NoPath { frame: n_frames });
    };
    let mut path = Vec::new();
    let mut end = n_frames;
    let mut end_score = total;
    let mut end_acoustic = acoustic[s];
    let mut hi = hist_of[s];
    while hi != NONE {
        let e = hist[hi as usize];
        path.push(PathPhone {
            node: e.node,
            start: e.start as usize,
            end,
            score: end_score - e.entry_score,
            acoustic: end_acoustic - e.entry_acoustic,
        });
        end = e.start as usize;
        end_score = e.entry_score;
        end_acoustic = e.entry_acoustic;
        hi = e.prev;
    }
    path.reverse();
    Ok((path, total))
}
