//! Decision trees, one per centre phone and state, whose leaves index the models' pool of
//! Gaussians; and the backoff of a phone (or state) without a tree of its own to the nearest
//! phone by articulatory features.

use super::questions::{Context, Question};
use crate::phonetics::Phone;

/// A node of a decision tree; children always follow their parent in `nodes`.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Node {
    Split {
        question: Question,
        yes: u32,
        no: u32,
    },
    Leaf(u32),
}

/// The tree of one centre phone's state; its leaves index the model's Gaussian pool.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Tree {
    pub(super) phone: Phone,
    pub(super) state: u8,
    pub(super) nodes: Vec<Node>,
    /// Distinct triphone contexts seen in training.
    pub(super) contexts_seen: u32,
    /// Training frames.
    pub(super) frames: u64,
}

impl Tree {
    pub(super) fn leaf(&self, ctx: &Context) -> u32 {
        let mut at = 0usize;
        loop {
            match &self.nodes[at] {
                Node::Leaf(l) => return *l,
                Node::Split { question, yes, no } => {
                    at = if question.ask(ctx) { *yes } else { *no } as usize;
                }
            }
        }
    }

    /// Depth of the tree (children follow parents, so one backward pass, no recursion).
    pub(super) fn depth(&self) -> usize {
        let mut d = vec![0usize; self.nodes.len()];
        for i in (0..self.nodes.len()).rev() {
            if let Node::Split { yes, no, .. } = &self.nodes[i] {
                d[i] = 1 + d[*yes as usize].max(d[*no as usize]);
            }
        }
        d.first().copied().unwrap_or(0)
    }
}

/// How different two phones are for backoff: place and manner weigh 3, rounding 2, height
/// and voicing 1, and silence against speech 20.
pub fn feature_distance(a: Phone, b: Phone) -> u32 {
    let (fa, fb) = (a.features(), b.features());
    3 * (fa.place != fb.place) as u32
        + 3 * (fa.manner != fb.manner) as u32
        + 2 * (fa.rounded != fb.rounded) as u32
        + (fa.height != fb.height) as u32
        + (fa.voiced != fb.voiced) as u32
        + 20 * (a.is_silence() != b.is_silence()) as u32
}

/// For every state and phone, the tree to use: the phone's own, else the nearest phone's by
/// `feature_distance` (ties to the lower phone index). `None` if a state has no tree.
pub(super) fn build_lookup(trees: &[Tree], states: usize) -> Option<Vec<Vec<u32>>> {
    (0..states)
        .map(|s| {
            let own: Vec<(Phone, u32)> = trees
                .iter()
                .enumerate()
                .filter(|(_, t)| t.state as usize == s)
                .map(|(i, t)| (t.phone, i as u32))
                .collect();
            Phone::ALL
                .iter()
                .map(|&p| {
                    own.iter()
                        .min_by_key(|(q, _)| (*q != p, feature_distance(p, *q), q.index()))
                        .map(|&(_, i)| i)
                })
                .collect::<Option<Vec<u32>>>()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_prefers_the_phone_itself_then_the_nearest_by_features() {
        assert_eq!(feature_distance(Phone::Zh, Phone::Zh), 0);
        let nearest = |p: Phone| {
            Phone::ALL
                .iter()
                .copied()
                .filter(|&q| q != p)
                .min_by_key(|&q| (feature_distance(p, q), q.index()))
                .unwrap()
        };
        assert_eq!(nearest(Phone::Zh), Phone::Sh);
        assert_eq!(nearest(Phone::B), Phone::P);
        assert_eq!(nearest(Phone::Sp), Phone::Sil);
    }
}
