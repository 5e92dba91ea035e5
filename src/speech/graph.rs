//! The alignment graph: the words of a transcript, each with its alternative pronunciations,
//! optional silence between words, silence at both ends (required or optional), expanded into context-dependent phones
//! (a node a triphone in its word position; a word's first and last phones copied once for
//! each phone that can precede or follow them).

use super::acoustic::AcousticModel;
use super::sphinx::WordPos;
use crate::phonetics::Phone;
use std::collections::HashMap;

/// Whether the audio must begin and end with silence.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EdgeSilence {
    /// At least one silence HMM (30 ms) before the first word and after the last, as HTK and
    /// Sphinx align: a recording's quiet edges (breath, low noise, a vowel fading out) are
    /// then silence rather than stretched into the first and last phones.
    #[default]
    Required,
    /// The audio may start and end mid-speech (audio cut tight to the words).
    Optional,
}

impl EdgeSilence {
    /// Both values, in the order the flags list them.
    pub const ALL: [EdgeSilence; 2] = [EdgeSilence::Required, EdgeSilence::Optional];

    /// The name the command line and JSON use.
    pub fn as_str(self) -> &'static str {
        match self {
            EdgeSilence::Required => "required",
            EdgeSilence::Optional => "optional",
        }
    }
}

impl std::str::FromStr for EdgeSilence {
    type Err = String;
    fn from_str(s: &str) -> Result<EdgeSilence, String> {
        EdgeSilence::ALL
            .into_iter()
            .find(|e| e.as_str() == s)
            .ok_or_else(|| format!("{s:?}: expected required or optional"))
    }
}

/// A word to align and the ways it may be said.
#[derive(Clone, Debug, PartialEq)]
pub struct WordChoice {
    /// The word as spoken.
    pub text: String,
    /// Alternative pronunciations (phones without pauses), at least one, none empty.
    pub prons: Vec<Vec<Phone>>,
}

/// What a node of the graph stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// Phone `index` of pronunciation `pron` of word `word`.
    Phone {
        /// The word.
        word: u32,
        /// Its pronunciation.
        pron: u16,
        /// The phone in it.
        index: u16,
    },
    /// Silence before word `before` (`before == n_words` after the last word).
    Silence {
        /// The word it comes before.
        before: u32,
    },
}

/// One HMM of the graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// The phone written to the alignment.
    pub phone: Phone,
    /// The acoustic model's phone (a triphone where it has one).
    pub model_phone: u32,
    /// What the node stands for.
    pub kind: NodeKind,
    /// Nodes that may follow this one, unless [`PhoneGraph::shared_of`] names a shared list
    /// for it (read them through [`PhoneGraph::successor_nodes`]).
    pub next: Vec<u32>,
    /// ln weight of each move in `next` (a language model's), or empty for none.
    pub next_weight: Vec<f32>,
}

/// A graph of phone HMMs with its entry and exit nodes.
#[derive(Clone, Debug, Default)]
pub struct PhoneGraph {
    /// The HMMs.
    pub nodes: Vec<Node>,
    /// Nodes a path may start in.
    pub starts: Vec<u32>,
    /// Whether a path may end after each node.
    pub finals: Vec<bool>,
    /// Successor lists that many nodes share (in a triphone loop every node with the same
    /// base phone and right context has the same successors and weights): a list per entry.
    pub shared: Vec<Successors>,
    /// For each node, the index in `shared` of its successors, or none to use its own
    /// `next` (empty: every node uses its own).
    pub shared_of: Vec<Option<u32>>,
    /// Weights of moves out of shared lists that depend on the phone before the one left
    /// (a phone trigram); none: the runs' own weights.
    pub history: Option<HistoryWeights>,
}

/// ln weights of a move that depend on the phone before the one left as well as on the one
/// left and the one entered (a phone trigram, weighted): the search applies them at shared
/// lists, taking the phone before from the best path into the list, and each run's weight
/// is then an upper bound over that phone (so a walk may still stop at the first run too
/// light).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HistoryWeights {
    /// The phones indexed (n of them).
    phones: Vec<Phone>,
    /// `weights[(before · n + left) · n + entered]`, indices into `phones`.
    weights: Vec<f32>,
    /// Each [`Phone`]'s index in `phones` (by `Phone as usize`), or `u16::MAX`.
    index_of: Vec<u16>,
}

impl HistoryWeights {
    /// The weights `f(before, left, entered)` over `phones`.
    pub fn from_fn(phones: &[Phone], f: impl Fn(Phone, Phone, Phone) -> f32) -> HistoryWeights {
        let n = phones.len();
        let weights = (0..n * n * n)
            .map(|k| f(phones[k / (n * n)], phones[k / n % n], phones[k % n]))
            .collect();
        HistoryWeights::new(phones.to_vec(), weights)
    }

    /// The weights `weights[(before · n + left) · n + entered]` over `phones` (n of them).
    pub fn new(phones: Vec<Phone>, weights: Vec<f32>) -> HistoryWeights {
        let n = phones.len();
        assert!(n < u16::MAX as usize && weights.len() == n * n * n);
        let mut index_of = vec![u16::MAX; Phone::ALL.len()];
        for (i, &p) in phones.iter().enumerate() {
            index_of[p as usize] = i as u16;
        }
        HistoryWeights {
            phones,
            weights,
            index_of,
        }
    }

    /// The phones indexed.
    pub fn phones(&self) -> &[Phone] {
        &self.phones
    }

    /// The index of `p` among the phones, if it is one.
    #[inline]
    pub fn index(&self, p: Phone) -> Option<u16> {
        Some(self.index_of[p as usize]).filter(|&i| i != u16::MAX)
    }

    /// The weights of entering each phone after `before` then `left` (indices).
    #[inline]
    pub fn row(&self, before: u16, left: u16) -> &[f32] {
        let n = self.phones.len();
        let at = (before as usize * n + left as usize) * n;
        &self.weights[at..at + n]
    }
}

/// Nodes that may follow, in runs that share one ln weight (a language model's weight depends
/// on the next phone, and a list holds each phone's nodes together).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Successors {
    /// The nodes.
    pub next: Vec<u32>,
    /// Runs of `next` with one weight each, heaviest first, so that a search may stop at
    /// the first run below its floor.
    pub runs: Vec<WeightRun>,
}

/// `next[start..end]` of a [`Successors`] list, entered with ln weight `weight`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeightRun {
    /// The ln weight of each of these moves (with [`PhoneGraph::history`], an upper bound).
    pub weight: f32,
    /// The run's first entry.
    pub start: u32,
    /// One past its last entry.
    pub end: u32,
    /// The phone of the run's nodes, as an index of [`PhoneGraph::history`]'s phones
    /// ([`WeightRun::ANY_PHONE`]: none, or not one phone).
    pub phone: u16,
}

impl WeightRun {
    /// [`WeightRun::phone`] for a run not of one phone.
    pub const ANY_PHONE: u16 = u16::MAX;
}

impl Successors {
    /// A list from groups of nodes, each entered with one weight and (for history weights)
    /// of one phone, in the given order: neighbouring groups of equal weight and phone
    /// become one run, and the runs are ordered heaviest first (equal weights keep their
    /// order).
    pub fn from_groups<'a>(groups: impl IntoIterator<Item = (f32, u16, &'a [u32])>) -> Successors {
        let groups: Vec<(f32, u16, &[u32])> = groups.into_iter().collect();
        let mut s = Successors {
            next: Vec::with_capacity(groups.iter().map(|g| g.2.len()).sum()),
            runs: Vec::new(),
        };
        for (weight, phone, nodes) in groups {
            if nodes.is_empty() {
                continue;
            }
            let (start, end) = (s.next.len() as u32, (s.next.len() + nodes.len()) as u32);
            s.next.extend_from_slice(nodes);
            match s.runs.last_mut() {
                Some(r) if r.weight == weight && r.phone == phone => r.end = end,
                _ => s.runs.push(WeightRun {
                    weight,
                    start,
                    end,
                    phone,
                }),
            }
        }
        s.runs.sort_by(|a, b| b.weight.total_cmp(&a.weight));
        s
    }
}

impl PhoneGraph {
    /// The nodes that may follow `node`.
    pub fn successor_nodes(&self, node: usize) -> &[u32] {
        match self.shared_list(node) {
            Some(k) => &self.shared[k].next,
            None => &self.nodes[node].next,
        }
    }

    /// The nodes that may follow `node`, each with the ln weight of the move (a shared
    /// list's in its runs' order).
    pub fn successors(&self, node: usize) -> Vec<(u32, f32)> {
        match self.shared_list(node) {
            Some(k) => {
                let list = &self.shared[k];
                list.runs
                    .iter()
                    .flat_map(|r| {
                        list.next[r.start as usize..r.end as usize]
                            .iter()
                            .map(move |&v| (v, r.weight))
                    })
                    .collect()
            }
            None => {
                let n = &self.nodes[node];
                let w = |i: usize| n.next_weight.get(i).copied().unwrap_or(0.0);
                n.next.iter().enumerate().map(|(i, &v)| (v, w(i))).collect()
            }
        }
    }

    /// The index in [`PhoneGraph::shared`] of `node`'s successors, if it shares a list.
    pub fn shared_list(&self, node: usize) -> Option<usize> {
        self.shared_of
            .get(node)
            .copied()
            .flatten()
            .map(|k| k as usize)
    }

    /// The graph for `words` in order, with optional silence between words and silence at
    /// both ends as `edges` says.
    pub fn for_words(words: &[WordChoice], am: &AcousticModel, edges: EdgeSilence) -> PhoneGraph {
        let sil = am.files.mdef.sil;
        let ci = |p: Phone| am.ci_of(p);
        let n = words.len();
        let mut g = PhoneGraph::default();
        // Silence nodes at every junction 0..=n.
        let sil_nodes: Vec<u32> = (0..=n)
            .map(|j| {
                g.push(Node {
                    phone: if j == 0 || j == n {
                        Phone::Sil
                    } else {
                        Phone::Sp
                    },
                    model_phone: sil as u32,
                    kind: NodeKind::Silence { before: j as u32 },
                    next: Vec::new(),
                    next_weight: Vec::new(),
                })
            })
            .collect();
        // Per word: its entry nodes by left context and its exit nodes by right context,
        // each exit with the phone it ends on.
        let mut entries: Vec<Vec<(usize, u32, usize)>> = Vec::with_capacity(n); // (left ci, node, first ci)
        let mut exits: Vec<Vec<(usize, u32, usize)>> = Vec::with_capacity(n); // (right ci, node, last ci)
        for (w, word) in words.iter().enumerate() {
            let mut lefts: Vec<usize> = vec![sil];
            if w > 0 {
                for p in &words[w - 1].prons {
                    lefts.push(ci(*p.last().expect("non-empty pronunciation")));
                }
            }
            let mut rights: Vec<usize> = vec![sil];
            if w + 1 < n {
                for p in &words[w + 1].prons {
                    rights.push(ci(p[0]));
                }
            }
            dedup(&mut lefts);
            dedup(&mut rights);
            let mut ins = Vec::new();
            let mut outs = Vec::new();
            for (k, pron) in word.prons.iter().enumerate() {
                let cis: Vec<usize> = pron.iter().map(|&p| ci(p)).collect();
                let m = cis.len();
                let kind = |index: usize| NodeKind::Phone {
                    word: w as u32,
                    pron: k as u16,
                    index: index as u16,
                };
                if m == 1 {
                    for &l in &lefts {
                        for &r in &rights {
                            let pid = am.phone_in_context(cis[0], l, r, WordPos::Single);
                            let node = g.push(Node {
                                phone: pron[0],
                                model_phone: pid as u32,
                                kind: kind(0),
                                next: Vec::new(),
                                next_weight: Vec::new(),
                            });
                            ins.push((l, node, cis[0]));
                            outs.push((r, node, cis[0]));
                        }
                    }
                    continue;
                }
                // Inner phones, shared by every entry and exit copy.
                let inner: Vec<u32> = (1..m - 1)
                    .map(|i| {
                        let pid =
                            am.phone_in_context(cis[i], cis[i - 1], cis[i + 1], WordPos::Internal);
                        g.push(Node {
                            phone: pron[i],
                            model_phone: pid as u32,
                            kind: kind(i),
                            next: Vec::new(),
                            next_weight: Vec::new(),
                        })
                    })
                    .collect();
                for w2 in inner.windows(2) {
                    g.nodes[w2[0] as usize].next.push(w2[1]);
                }
                let last_copies: Vec<u32> = rights
                    .iter()
                    .map(|&r| {
                        let pid = am.phone_in_context(cis[m - 1], cis[m - 2], r, WordPos::End);
                        let node = g.push(Node {
                            phone: pron[m - 1],
                            model_phone: pid as u32,
                            kind: kind(m - 1),
                            next: Vec::new(),
                            next_weight: Vec::new(),
                        });
                        outs.push((r, node, cis[m - 1]));
                        node
                    })
                    .collect();
                for &l in &lefts {
                    let pid = am.phone_in_context(cis[0], l, cis[1], WordPos::Begin);
                    let node = g.push(Node {
                        phone: pron[0],
                        model_phone: pid as u32,
                        kind: kind(0),
                        next: Vec::new(),
                        next_weight: Vec::new(),
                    });
                    ins.push((l, node, cis[0]));
                    if let Some(&first_inner) = inner.first() {
                        g.nodes[node as usize].next.push(first_inner);
                    } else {
                        g.nodes[node as usize].next.extend(&last_copies);
                    }
                }
                if let Some(&last_inner) = inner.last() {
                    g.nodes[last_inner as usize].next.extend(&last_copies);
                }
            }
            entries.push(ins);
            exits.push(outs);
        }
        // Junctions.
        for j in 0..=n {
            let s = sil_nodes[j];
            if j < n {
                // Silence → the next word's entries that follow silence.
                let to: Vec<u32> = entries[j]
                    .iter()
                    .filter(|(l, _, _)| *l == sil)
                    .map(|e| e.1)
                    .collect();
                g.nodes[s as usize].next.extend(&to);
                if j == 0 {
                    g.starts.push(s);
                    g.starts.extend(&to);
                }
            }
            if j > 0 {
                for &(r, node, last) in &exits[j - 1] {
                    if r == sil {
                        g.nodes[node as usize].next.push(s);
                        continue;
                    }
                    // Straight into the next word, through the copy that expects `last`.
                    let to: Vec<u32> = entries[j]
                        .iter()
                        .filter(|(l, _, first)| *l == last && *first == r)
                        .map(|e| e.1)
                        .collect();
                    g.nodes[node as usize].next.extend(to);
                }
            }
        }
        g.finals = vec![false; g.nodes.len()];
        g.finals[sil_nodes[n] as usize] = true;
        if n > 0 {
            for &(r, node, _) in &exits[n - 1] {
                if r == sil {
                    g.finals[node as usize] = true;
                }
            }
        } else {
            g.starts.push(sil_nodes[0]);
        }
        for node in &mut g.nodes {
            dedup(&mut node.next);
        }
        if edges == EdgeSilence::Required && n > 0 {
            g.starts = vec![sil_nodes[0]];
            g.finals = vec![false; g.nodes.len()];
            g.finals[sil_nodes[n] as usize] = true;
        }
        g
    }

    fn push(&mut self, n: Node) -> u32 {
        self.nodes.push(n);
        (self.nodes.len() - 1) as u32
    }

    /// Fewest frames any path through the graph needs (each HMM state emits at least once).
    pub fn min_frames(&self, states_per_node: usize) -> usize {
        // Shortest path in nodes from a start to a final node: breadth first, so the first
        // final node reached is the nearest (a free phone loop returns above).
        if self.starts.iter().any(|&s| self.finals[s as usize]) {
            return states_per_node;
        }
        let mut dist = vec![usize::MAX; self.nodes.len()];
        let mut queue = std::collections::VecDeque::new();
        for &s in &self.starts {
            dist[s as usize] = 1;
            queue.push_back(s);
        }
        while let Some(u) = queue.pop_front() {
            let d = dist[u as usize];
            if self.finals[u as usize] {
                return d.saturating_mul(states_per_node);
            }
            for &v in self.successor_nodes(u as usize) {
                if dist[v as usize] == usize::MAX {
                    dist[v as usize] = d + 1;
                    queue.push_back(v);
                }
            }
        }
        usize::MAX
    }
}

/// `items` (key below `n`, value) gathered by key, as an array in blocks: offsets (`n + 1`)
/// and values, each key's block `values[at[k]..at[k + 1]]` in the order given (counted, then
/// filled).
pub(super) fn gather<T: Copy + Default>(
    n: usize,
    items: impl Iterator<Item = (u32, T)> + Clone,
) -> (Vec<u32>, Vec<T>) {
    let mut at = vec![0u32; n + 1];
    for (s, _) in items.clone() {
        at[s as usize + 1] += 1;
    }
    for k in 1..at.len() {
        at[k] += at[k - 1];
    }
    let mut out = vec![T::default(); at[n] as usize];
    let mut fill = at.clone();
    for (s, v) in items {
        out[fill[s as usize] as usize] = v;
        fill[s as usize] += 1;
    }
    (at, out)
}

fn dedup<T: Ord + Copy + std::hash::Hash>(v: &mut Vec<T>) {
    let mut seen = HashMap::new();
    v.retain(|x| seen.insert(*x, ()).is_none());
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::OnceLock;

    pub(crate) fn am() -> &'static AcousticModel {
        static AM: OnceLock<AcousticModel> = OnceLock::new();
        AM.get_or_init(AcousticModel::builtin)
    }

    fn word(text: &str, prons: &[&[Phone]]) -> WordChoice {
        WordChoice {
            text: text.into(),
            prons: prons.iter().map(|p| p.to_vec()).collect(),
        }
    }

    /// Every path's phone sequence (small graphs only).
    fn paths(g: &PhoneGraph) -> Vec<Vec<Phone>> {
        fn walk(g: &PhoneGraph, n: u32, cur: &mut Vec<Phone>, out: &mut Vec<Vec<Phone>>) {
            cur.push(g.nodes[n as usize].phone);
            if g.finals[n as usize] {
                out.push(cur.clone());
            }
            for &m in &g.nodes[n as usize].next {
                walk(g, m, cur, out);
            }
            cur.pop();
        }
        let mut out = Vec::new();
        for &s in &g.starts {
            walk(g, s, &mut Vec::new(), &mut out);
        }
        out.sort();
        out.dedup();
        out
    }

    #[test]
    fn optional_silence_and_alternatives_give_every_path() {
        use Phone::*;
        let words = [
            word("the", &[&[Dh, Ah], &[Dh, Iy]]),
            word("boy", &[&[B, Oy]]),
        ];
        let g = PhoneGraph::for_words(&words, am(), EdgeSilence::Optional);
        let p = paths(&g);
        // 2 pronunciations × silence or not at 3 junctions = 16 paths.
        assert_eq!(p.len(), 16, "{p:?}");
        assert!(p.contains(&vec![Dh, Ah, B, Oy]));
        assert!(p.contains(&vec![Sil, Dh, Iy, Sp, B, Oy, Sil]));
        assert_eq!(g.min_frames(3), 4 * 3);
    }

    #[test]
    fn required_edge_silence_brackets_every_path() {
        use Phone::*;
        let words = [
            word("the", &[&[Dh, Ah], &[Dh, Iy]]),
            word("boy", &[&[B, Oy]]),
        ];
        let g = PhoneGraph::for_words(&words, am(), EdgeSilence::Required);
        let p = paths(&g);
        // 2 pronunciations × a pause between the words or not.
        assert_eq!(p.len(), 4, "{p:?}");
        for path in &p {
            assert_eq!((path[0], *path.last().unwrap()), (Sil, Sil), "{path:?}");
        }
        assert!(p.contains(&vec![Sil, Dh, Ah, B, Oy, Sil]));
        assert_eq!(g.min_frames(3), 6 * 3);
        assert_eq!("optional".parse(), Ok(EdgeSilence::Optional));
        assert!("sometimes".parse::<EdgeSilence>().is_err());
    }

    #[test]
    fn word_edges_take_triphones_of_their_neighbours() {
        use Phone::*;
        let words = [word("a", &[&[Ah]]), word("cat", &[&[K, Ae, T]])];
        let g = PhoneGraph::for_words(&words, am(), EdgeSilence::Optional);
        let mdef = &am().files.mdef;
        // Some node for "a" is a context-dependent phone (not the base AH).
        assert!(g
            .nodes
            .iter()
            .any(|n| n.phone == Ah && !mdef.is_ci(n.model_phone as usize)));
        // Every path is a valid sequence.
        for p in paths(&g) {
            let core: Vec<Phone> = p.into_iter().filter(|p| !p.is_silence()).collect();
            assert_eq!(core, vec![Ah, K, Ae, T]);
        }
    }
}
