//! Phone recognition with no transcript: a loop over every phone (and silence), optionally
//! weighted by a phone n-gram, searched with the same Viterbi as alignment. Its score is also
//! the yardstick for an alignment's confidence: a transcript that matches the audio scores
//! nearly as well as the free loop.

use super::acoustic::AcousticModel;
use super::features::Features;
use super::graph::{Node, NodeKind, PhoneGraph};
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
    }
}
