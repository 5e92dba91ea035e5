//! Phone recognition with no transcript: a loop over every phone (and silence), optionally
//! weighted by a phone n-gram, searched with the same Viterbi as alignment. Its score is also
//! the yardstick for an alignment's confidence: a transcript that matches the audio scores
//! nearly as well as the free loop.

use super::acoustic::AcousticModel;
use super::features::Features;
use super::graph::{gather, HistoryWeights, Node, NodeKind, PhoneGraph, Successors, WeightRun};
use super::viterbi::{best_path, PathPhone, SearchError, SearchOptions};
use crate::phonetics::Phone;

/// The phones of the loop: every speech phone and silence.
pub fn loop_phones() -> Vec<Phone> {
    Phone::ALL
        .iter()
        .copied()
        .filter(|p| *p != Phone::Sp)
        .collect()
}

/// A free loop over `phones` (base-phone HMMs); `weight(prev, next)` gives the ln weight of
/// moving from one to the next (0 for a flat loop).
pub fn phone_loop(
    am: &AcousticModel,
    phones: &[Phone],
    weight: impl Fn(Phone, Phone) -> f32,
) -> PhoneGraph {
    let n = phones.len();
    let nodes: Vec<Node> = phones
        .iter()
        .enumerate()
        .map(|(i, &p)| Node {
            phone: p,
            model_phone: am.ci_of(p) as u32,
            kind: if p.is_silence() {
                NodeKind::Silence { before: 0 }
            } else {
                NodeKind::Phone {
                    word: 0,
                    pron: 0,
                    index: i as u16,
                }
            },
            next: (0..n as u32).collect(),
            next_weight: phones.iter().map(|&q| weight(p, q)).collect(),
        })
        .collect();
    PhoneGraph {
        nodes,
        starts: (0..n as u32).collect(),
        finals: vec![true; n],
        ..Default::default()
    }
}

/// The best phone sequence of `feats` through `graph` and its score.
pub fn decode(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    opts: &SearchOptions,
) -> Result<(Vec<PathPhone>, f32), SearchError> {
    best_path(graph, am, feats, opts)
}

/// Search settings for the free loop used as a yardstick: a narrower beam (the loop's many
/// paths all score alike) and a mild penalty per phone.
pub fn yardstick_options(factor: usize) -> SearchOptions {
    SearchOptions {
        beam: 60.0,
        frame_factor: factor,
        phone_penalty: -2.0,
        max_active: 0,
        exit_beam: f32::INFINITY,
        entry_beam: f32::INFINITY,
    }
}

/// How to recognise phones with no transcript.
#[derive(Clone, Debug, PartialEq)]
pub struct RecogniseOptions {
    /// Weight of the phone LM's ln probabilities against the acoustic scores.
    pub lm_weight: f32,
    /// Added (nats) at every phone: negative favours fewer, longer phones.
    pub phone_penalty: f32,
    /// Search beam, nats.
    pub beam: f32,
    /// Use every context-dependent phone HMM ([`triphone_loop`]) rather than the base phones.
    pub triphones: bool,
    /// States kept a frame (0: no limit; a state the loop's HMMs share counts once).
    pub max_active: usize,
    /// Phone exits followed only within this many nats of the frame's best exit.
    pub exit_beam: f32,
    /// Phones entered only within this many nats below the frame's pruning floor.
    pub entry_beam: f32,
    /// Searches after the first, each with the model's means adapted to the audio itself:
    /// a global per-dimension transform (diagonal MLLR) estimated from the previous
    /// search's phones, which fits the model to the talker and the channel. 0: one search.
    pub self_adapt_passes: usize,
    /// Weigh each move by the two phones before it (the LM's trigram, where it has one)
    /// rather than by the one before.
    pub trigram: bool,
    /// Scale of the ln probabilities whose posterior places each recognised phone's
    /// boundaries below the frame, as alignment places them
    /// ([`super::align::AlignOptions::boundary_posterior_scale`]); 0 keeps the best path's
    /// frame boundaries.
    pub boundary_posterior_scale: f32,
}

impl Default for RecogniseOptions {
    fn default() -> Self {
        RecogniseOptions {
            // With the shipped trigram and one adapted pass, audio-only cue agreement on the
            // three recorded sentences / twenty espeak-ng sentences / the same in en-us+f3
            // at weights 4, 5, 5.5, 6, 6.5, 7, 10 and 12: 62.9/56.0/60.7, 66.7/56.8/60.7,
            // 66.7/57.0/60.7, 66.9/57.2/60.8, 66.9/56.8/60.6, 66.9/55.3/59.6, 68.7/50.9/57.7
            // and 61.1/49.0/52.5%. With the bigram alone (`trigram: false`) 8 was best
            // (65.9/55.0/60.6%; at 6 65.2/54.8/60.5%). Earlier, with the bigram and one
            // search, the espeak-ng set fell from 51.4% at 7 to 38.5% at 6 and below, where
            // stretches of speech were taken for a pause.
            lm_weight: 6.0,
            phone_penalty: 0.0,
            // The triphone loop: phone error 34% (15/44) on the three recorded sentences
            // against 52% (23/44) for base phones (34% and 43% with the dictionary's bigram).
            // Beam 30–80 and 1,000–10,000 states (counting each HMM's copy of a state, before
            // the shared states below) gave the same phones there; the exit beam
            // changes none on a 15 s concatenation of them and saves 14% of the instructions
            // (callgrind, mary.wav).
            beam: 60.0,
            triphones: true,
            // Counted in the search's shared states (`state_tree`), where the separate HMMs
            // counted every copy of a first state: at 1,000 separate states the recordings
            // gave 64.4% audio-only cue agreement and the espeak-ng set 50.1%; shared, at
            // 450 / 500 / 600 / 700 / 1,000 states 63.4 / 64.4 / 64.4 / 64.4 / 64.9% and
            // 51.1 / 50.5 / 51.0 / 50.8 / 49.8%. 600 keeps a step from where the
            // recordings begin to lose, and scores a tenth more senones a frame than the
            // separate 1,000 did (about 520 against 454).
            max_active: 600,
            exit_beam: 20.0,
            // Entering a phone only at or above the frame's pruning floor (measured with the
            // dictionary's bigram at weight 3): the same phones on the recorded sentences,
            // 38.9% against 38.5% cue agreement on twenty espeak-ng sentences, and the search
            // on 15.9 s 316 → 274 ms (at most 700 or 500 states, or scoring the codebooks
            // every other frame, each lost about a point on the espeak-ng set).
            entry_beam: 0.0,
            // Audio-only cue agreement with 0 / 1 / 2 / 3 adapted passes: the recordings
            // 64.4 / 65.9 / 65.4 / 65.4% (bobby 67.2 → 69.7, mary 66.7 → 67.7, damon 56.0 →
            // 57.1 at 1), the espeak-ng set 51.0 / 55.0 / 55.3 / 57.0%, its second voice
            // (en-us+f3) 56.7 / 60.6 / – / 60.5%. A pass costs a second search: 15.9 s of
            // speech took 156 → 296 ms of CPU (README). A first search held to 200 states cost
            // 229 ms where two full ones took 300 in the same runs, and gained less (65.2%,
            // 56.2%, 58.7%).
            self_adapt_passes: 1,
            // One search: the recordings 64.4 → 68.2%, the espeak-ng sets 51.0 → 54.4% and
            // 56.7 → 58.2% (the bigram at 8 against the trigram at 6); with one adapted pass
            // 65.9 → 66.9%, 55.0 → 57.2% and 60.6 → 60.8%.
            trigram: true,
            // Audio-only cue agreement (recordings / espeak-ng / en-us+f3) with the best
            // path's frame boundaries 66.9 / 57.2 / 60.8%; at scales 0.05, 0.07, 0.1 and 0.2
            // 73.2 / 56.3 / 61.0%, 73.2 / 56.6 / 61.0%, 73.0 / 57.3 / 60.9% and 72.0 / 57.5 /
            // 61.0%. In noise (the recordings at 20 and 15 dB, the espeak-ng sets at 20 dB)
            // 62.6 / 50.6 / 53.0 / 53.9% before, 63.3 / 53.2 / 52.1 / 54.8% at 0.05 and 61.9 /
            // 51.5 / 52.6 / 54.3% at 0.1. The aligner's scale, then.
            boundary_posterior_scale: super::align::BOUNDARY_POSTERIOR_SCALE,
        }
    }
}

impl RecogniseOptions {
    /// The search settings of these options (one search frame per feature frame).
    pub fn search(&self) -> SearchOptions {
        SearchOptions {
            beam: self.beam,
            frame_factor: 1,
            phone_penalty: self.phone_penalty,
            max_active: self.max_active,
            exit_beam: self.exit_beam,
            entry_beam: self.entry_beam,
        }
    }
}

/// The best phone sequence of `audio` (named `name`) under the phone LM `lm`, as an alignment
/// tiling the audio (`sil` for pauses; adjacent silences merged). Audio that is silent
/// throughout (peak under [`super::audio::SILENT_PEAK`], −80 dB) is one `sil`: with no
/// transcript there is nothing it fails to match; so is audio too short for one phone's
/// states (a few hundredths of a second).
pub fn recognise_phones(
    am: &AcousticModel,
    audio: &crate::media::Audio,
    lm: &crate::phonetics::phone_lm::PhoneLm,
    opts: &RecogniseOptions,
    name: &str,
) -> Result<crate::phonetics::Alignment, super::SpeechError> {
    use crate::phonetics::{Alignment, Segment};
    super::audio::check(audio, name)?;
    if super::audio::is_silent(audio) {
        return Ok(Alignment::new(vec![Segment {
            phone: Phone::Sil,
            start_s: 0.0,
            end_s: audio.duration_s(),
        }]));
    }
    let (audio, feats) = am.features(&am.front_end(), audio, 1);
    let w = opts.lm_weight;
    let lm_weight = |a: Phone, b: Phone| w * lm.log_prob(a, b) as f32;
    let graph = if opts.triphones {
        let history = opts.trigram.then(|| history_weights(lm, w)).flatten();
        triphone_loop(am, lm_weight, history)
    } else {
        phone_loop(am, &loop_phones(), lm_weight)
    };
    let search = |am: &AcousticModel| {
        best_path(&graph, am, &feats, &opts.search()).map_err(|source| super::SpeechError::Search {
            path: name.to_string(),
            duration_s: audio.duration_s(),
            source,
        })
    };
    // Too short for a phone's states (a few hundredths of a second): nothing to hear in it,
    // as in silent audio.
    if feats.n_frames() < graph.min_frames(am.files.mdef.n_emit_state) {
        return Ok(Alignment::new(vec![Segment {
            phone: Phone::Sil,
            start_s: 0.0,
            end_s: audio.duration_s(),
        }]));
    }
    // The transform alone (no MAP): one recording cannot support more.
    let (path, adapted) = super::adapt::self_adapt(
        am,
        &graph,
        &feats,
        1,
        (opts.self_adapt_passes, f64::INFINITY),
        search(am)?.0,
        |m| search(m).map(|r| r.0),
    )?;
    let duration_s = audio.duration_s();
    let bounds = super::refine::path_bounds(
        &graph,
        adapted.as_ref().unwrap_or(am),
        &feats,
        &path,
        1,
        opts.boundary_posterior_scale,
        duration_s,
    );
    let mut segments: Vec<Segment> = Vec::new();
    for (i, p) in path.iter().enumerate() {
        let phone = graph.nodes[p.node as usize].phone;
        let (start_s, end_s) = (bounds[i], bounds[i + 1]);
        if end_s <= start_s {
            continue;
        }
        match segments.last_mut() {
            Some(last) if last.phone.is_silence() && phone.is_silence() => last.end_s = end_s,
            _ => segments.push(Segment {
                phone,
                start_s,
                end_s,
            }),
        }
    }
    Ok(Alignment::new(segments))
}

/// `lm`'s trigram as weights for the search (`weight` times its ln probabilities), if it has
/// one.
pub fn history_weights(
    lm: &crate::phonetics::phone_lm::PhoneLm,
    weight: f32,
) -> Option<HistoryWeights> {
    let table = lm.trigram.as_ref()?;
    Some(HistoryWeights::new(
        lm.phones.clone(),
        table.iter().map(|v| weight * v).collect(),
    ))
}

/// A loop over every context-dependent phone HMM of the model (as Sphinx's all-phone search
/// builds it): one node a distinct senone sequence, joined where the contexts agree — a
/// triphone's right context is the next phone's base, and its base the next one's left
/// context; base phones join anything. `weight(prev, next)` weighs each move, unless
/// `history` (a weighted phone trigram) is given: then the search weighs each move by the
/// phone before as well.
pub fn triphone_loop(
    am: &AcousticModel,
    weight: impl Fn(Phone, Phone) -> f32,
    history: Option<HistoryWeights>,
) -> PhoneGraph {
    use std::collections::HashMap;
    let mdef = &am.files.mdef;
    let n_ci = mdef.ci_names.len();
    // Our phone for each base phone (fillers other than silence are left out).
    let ours: Vec<Option<Phone>> = mdef
        .ci_names
        .iter()
        .map(|n| {
            if n == "SIL" {
                Some(Phone::Sil)
            } else {
                Phone::parse(n).filter(|p| !p.is_silence())
            }
        })
        .collect();
    let ctx_of = |c: usize| if mdef.ci_filler[c] { mdef.sil } else { c };
    // Distinct HMMs: (senone sequence, transition matrix, base) -> node, with the left and
    // right contexts each may take (bit masks over base phones; base phones take all).
    // Found by senone sequence: the first node of each, and a chain through the rest.
    let n_sseq = mdef.sseq.len() / mdef.n_emit_state;
    let mut first_of_sseq = vec![u32::MAX; n_sseq];
    let mut next_of_sseq: Vec<u32> = Vec::with_capacity(n_sseq);
    // (base, lc mask, rc mask, pid): about one a senone sequence.
    let mut nodes: Vec<(usize, u64, u64, u32)> = Vec::with_capacity(n_sseq);
    let all: u64 = if n_ci >= 64 {
        u64::MAX
    } else {
        (1u64 << n_ci) - 1
    };
    // Each node's transition matrix, to tell nodes of one senone sequence apart.
    let mut tmat_of: Vec<u32> = Vec::with_capacity(n_sseq);
    for (pid, (e, context)) in mdef.phones().enumerate() {
        let (base, lc, rc) = match context {
            None => (pid, all, all),
            Some((b, l, r)) => (b, 1u64 << ctx_of(l), 1u64 << ctx_of(r)),
        };
        if base >= n_ci || ours[base].is_none() {
            continue;
        }
        let mut at = first_of_sseq[e.ssid as usize];
        while at != u32::MAX {
            if nodes[at as usize].0 == base && tmat_of[at as usize] == e.tmat {
                break;
            }
            at = next_of_sseq[at as usize];
        }
        if at == u32::MAX {
            at = nodes.len() as u32;
            nodes.push((base, 0, 0, pid as u32));
            tmat_of.push(e.tmat);
            next_of_sseq.push(first_of_sseq[e.ssid as usize]);
            first_of_sseq[e.ssid as usize] = at;
        }
        let i = at as usize;
        nodes[i].1 |= lc;
        nodes[i].2 |= rc;
    }
    // Who can follow whom: the nodes of each (base, a left context they take), as one array
    // in blocks (`by_base_left[at[k]..at[k + 1]]` for block k = base · n_ci + left).
    let set_bits = |mask: u64| {
        let mut m = mask;
        std::iter::from_fn(move || {
            (m != 0).then(|| {
                let b = m.trailing_zeros() as usize;
                m &= m - 1;
                b
            })
        })
    };
    let (at, by_base_left) = gather(
        n_ci * n_ci,
        nodes.iter().enumerate().flat_map(|(i, &(base, lc, _, _))| {
            set_bits(lc).map(move |l| ((base * n_ci + l) as u32, i as u32))
        }),
    );
    let block = |k: usize| &by_base_left[at[k] as usize..at[k + 1] as usize];
    // `weight` of each pair of base phones we keep, asked once a pair rather than once a
    // move of a list (82,000 moves in the shipped loop's lists).
    // With history weights, a pair's weight is the heaviest over the phone before (the
    // search applies the one its path has), and each run is of one phone.
    let phone_index = |p: Phone| {
        history
            .as_ref()
            .and_then(|h| h.index(p))
            .unwrap_or(WeightRun::ANY_PHONE)
    };
    let pair_weight = |a: Phone, b: Phone| match &history {
        None => weight(a, b),
        Some(h) => match (h.index(a), h.index(b)) {
            (Some(ia), Some(ib)) => (0..h.phones().len() as u16)
                .map(|before| h.row(before, ia)[ib as usize])
                .fold(f32::NEG_INFINITY, f32::max),
            _ => f32::NEG_INFINITY,
        },
    };
    let weights: Vec<f32> = (0..n_ci * n_ci)
        .map(|k| match (ours[k / n_ci], ours[k % n_ci]) {
            (Some(a), Some(b)) => pair_weight(a, b),
            _ => f32::NEG_INFINITY,
        })
        .collect();
    let run_phone: Vec<u16> = ours
        .iter()
        .map(|p| p.map_or(WeightRun::ANY_PHONE, phone_index))
        .collect();
    // Nodes with the same base phone and right contexts go to the same nodes with the same
    // weights: one shared list each (2,052 lists for 29,322 nodes in the shipped model).
    let mut list_of: HashMap<(usize, u64), u32, foldhash::fast::FixedState> =
        HashMap::with_capacity_and_hasher(4096, foldhash::fast::FixedState::default());
    let mut shared: Vec<Successors> = Vec::new();
    let mut shared_of = Vec::with_capacity(nodes.len());
    let graph_nodes: Vec<Node> = nodes
        .iter()
        .map(|&(base, _, rc, pid)| {
            let phone = ours[base].expect("kept above");
            let k = *list_of.entry((base, rc)).or_insert_with(|| {
                let s = Successors::from_groups(set_bits(rc).filter_map(|r| {
                    ours[r]?;
                    Some((
                        weights[base * n_ci + r],
                        run_phone[r],
                        block(r * n_ci + ctx_of(base)),
                    ))
                }));
                shared.push(s);
                (shared.len() - 1) as u32
            });
            shared_of.push(Some(k));
            Node {
                phone,
                model_phone: pid,
                kind: if phone.is_silence() {
                    NodeKind::Silence { before: 0 }
                } else {
                    NodeKind::Phone {
                        word: 0,
                        pron: 0,
                        index: 0,
                    }
                },
                next: Vec::new(),
                next_weight: Vec::new(),
            }
        })
        .collect();
    let n = graph_nodes.len();
    PhoneGraph {
        nodes: graph_nodes,
        starts: (0..n as u32).collect(),
        finals: vec![true; n],
        shared,
        shared_of,
        history,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_triphone_loop_shares_successor_lists_and_weighs_each_move() {
        let am = AcousticModel::builtin();
        let w = |a: Phone, b: Phone| -((a as usize * 64 + b as usize) as f32);
        let g = triphone_loop(&am, w, None);
        assert_eq!(g.shared_of.len(), g.nodes.len());
        assert!(g.nodes.iter().all(|n| n.next.is_empty()));
        assert!(
            g.shared.len() * 10 < g.nodes.len(),
            "{} lists for {} nodes",
            g.shared.len(),
            g.nodes.len()
        );
        for u in (0..g.nodes.len()).step_by(97) {
            let moves = g.successors(u);
            assert!(!moves.is_empty());
            assert_eq!(moves.len(), g.successor_nodes(u).len());
            let pu = g.nodes[u].phone;
            for &(v, wv) in &moves {
                assert_eq!(wv, w(pu, g.nodes[v as usize].phone));
            }
            // Runs heaviest first, tiling the list.
            let list = &g.shared[g.shared_list(u).unwrap()];
            assert!(list.runs.windows(2).all(|r| r[0].weight >= r[1].weight));
            let mut covered: Vec<(u32, u32)> = list.runs.iter().map(|r| (r.start, r.end)).collect();
            covered.sort();
            assert_eq!(covered[0].0, 0);
            assert!(covered.windows(2).all(|c| c[0].1 == c[1].0));
            assert_eq!(covered.last().unwrap().1 as usize, list.next.len());
        }
        // Any node may start and end the loop.
        assert_eq!(g.min_frames(3), 3);
    }

    /// bobby.wav's features for the shipped model.
    fn bobby_features(am: &AcousticModel) -> Features {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/real-speech/bobby.wav");
        let audio = super::super::audio::read_speech(&path).unwrap();
        let audio = super::super::audio::resample(&audio, am.files.params.sample_rate_hz as u32);
        am.front_end().features(&audio.samples)
    }

    #[test]
    fn history_weights_weigh_each_move_by_the_path_s_own_phone_before() {
        let am = AcousticModel::builtin();
        let lm = crate::phonetics::phone_lm::PhoneLm::builtin();
        let feats = bobby_features(&am);
        let opts = RecogniseOptions::default().search();
        let bigram = |a: Phone, b: Phone| 6.0 * lm.log_prob(a, b) as f32;
        let phones_of = |g: &PhoneGraph| -> (Vec<(Phone, usize, usize)>, f32) {
            let (path, score) = best_path(g, &am, &feats, &opts).unwrap();
            let p = path
                .iter()
                .map(|p| (g.nodes[p.node as usize].phone, p.start, p.end))
                .collect();
            (p, score)
        };
        // Weights that ignore the phone before search as the bigram does.
        let plain = phones_of(&triphone_loop(&am, bigram, None));
        let ignoring = HistoryWeights::from_fn(&lm.phones, |_, b, c| bigram(b, c));
        let ignored = phones_of(&triphone_loop(&am, |_, _| 0.0, Some(ignoring)));
        assert!(plain.0.len() > 5);
        assert_eq!(plain, ignored);
        // A heavy penalty on one three-phone run of that path, and only after its first
        // phone: the path no longer has it, though each pair in it is as welcome as before.
        let k = plain.0.len() / 2;
        let (x, y, z) = (plain.0[k - 1].0, plain.0[k].0, plain.0[k + 1].0);
        let penalised = HistoryWeights::from_fn(&lm.phones, |a, b, c| {
            bigram(b, c) - if (a, b, c) == (x, y, z) { 200.0 } else { 0.0 }
        });
        let (path, _) = phones_of(&triphone_loop(&am, |_, _| 0.0, Some(penalised)));
        assert_ne!(path, plain.0);
        assert!(
            !path
                .windows(3)
                .any(|w| (w[0].0, w[1].0, w[2].0) == (x, y, z)),
            "{x:?} {y:?} {z:?} in {path:?}"
        );
        assert_eq!(path.last().unwrap().2, feats.n_frames());
    }

    #[test]
    fn shared_lists_and_states_search_exactly_as_the_same_arcs_would() {
        let am = AcousticModel::builtin();
        let lm = crate::phonetics::phone_lm::PhoneLm::builtin();
        let g = triphone_loop(&am, |a, b| 3.0 * lm.log_prob(a, b) as f32, None);
        // The same graph with every node's successors written out as its own arcs: searched
        // HMM by HMM, where the loop's shared lists are searched as a tree of states.
        let mut flat = g.clone();
        for (u, node) in flat.nodes.iter_mut().enumerate() {
            let moves = g.successors(u);
            node.next = moves.iter().map(|m| m.0).collect();
            node.next_weight = moves.iter().map(|m| m.1).collect();
        }
        flat.shared.clear();
        flat.shared_of.clear();
        let feats = bobby_features(&am);
        // With the beam alone: a limit on active states counts a shared state once, and
        // each HMM's copy of it apart.
        let opts = SearchOptions {
            max_active: 0,
            ..RecogniseOptions::default().search()
        };
        // Each phone with the senones of the node the path names: in the tree, the node
        // of the state it was left from, whose senones are the ones scored.
        let h = super::super::viterbi::hmms(&g, &am, 1);
        let senones =
            |n: u32| h.senones[n as usize * h.n_state..(n as usize + 1) * h.n_state].to_vec();
        let phones = |(path, score): (Vec<PathPhone>, f32)| -> (Vec<_>, f32) {
            let p = path
                .iter()
                .map(|p| {
                    (
                        g.nodes[p.node as usize].phone,
                        senones(p.node),
                        p.start,
                        p.end,
                        p.score,
                        p.acoustic,
                    )
                })
                .collect();
            (p, score)
        };
        let shared = phones(best_path(&g, &am, &feats, &opts).unwrap());
        let arcs = phones(best_path(&flat, &am, &feats, &opts).unwrap());
        assert!(shared.0.len() > 5);
        assert_eq!(shared, arcs);
        // A path that must start in one of a few nodes: HMMs that may start share no state
        // with those that may not.
        for start in [0u32, 4_000, 17_001] {
            let (mut g1, mut flat1) = (g.clone(), flat.clone());
            g1.starts = vec![start];
            flat1.starts = vec![start];
            let shared = phones(best_path(&g1, &am, &feats, &opts).unwrap());
            let arcs = phones(best_path(&flat1, &am, &feats, &opts).unwrap());
            assert_eq!(shared, arcs, "start {start}");
        }
    }
}
