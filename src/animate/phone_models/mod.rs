//! Context-dependent phone models: for every sub-phone state of a phone in its triphone
//! context, a diagonal Gaussian of the observation `[c, Δc, Δ²c]`, tied by phonetic
//! decision-tree clustering (one tree per centre phone and state, as in HTK's `TB`).
//!
//! Each tree starts from every triphone context of its phone and state seen in training and
//! splits greedily on the question about the left or right neighbour (identity, place, manner,
//! height, voicing, rounding, silence, vowel) with the largest log-likelihood gain. A split is
//! kept only when both halves hold at least `min_count` frames and the gain beats the
//! minimum-description-length penalty `mdl_factor · (3·dim) · ln N` (the cost of one more
//! Gaussian's `2·3·dim` parameters over the tree's `N` frames).
//!
//! Trees never mix centre phones, so a critical articulation (the closure of /p b m/) is never
//! averaged with a phone that does not make it. Fallback where data is thin: an unseen
//! triphone follows the feature questions to a leaf; a phone (or one of its states) with fewer
//! than `min_count` training frames uses the tree of the nearest phone by articulatory
//! features ([`feature_distance`]), so every alignment can be generated.
//!
//! - `questions`: the questions and the triphone context they ask about.
//! - `tree`: the trees and the backoff of thin phones ([`feature_distance`]).
//! - `cluster`: sufficient statistics, the MDL split, variance shrinkage.
//! - `train`: [`PhoneModels::train`].
//! - `closure`: the closures of /p b m/ ([`PhoneModels::closure_target`]).
//! - `section`: the `PHMD` section of the model file.
//! - here: the options (checked in one place, [`PhoneModelOptions::validate`]), the models'
//!   queries and their [`PhoneModelSummary`].

mod closure;
mod cluster;
mod questions;
mod section;
mod train;
mod tree;

pub use closure::{is_bilabial_closure, ClosureTarget, MIN_CLOSURE_TOKENS};
pub use questions::{Context, Position, Question, Test};
pub use section::{SECTION_TAG, SECTION_VERSION};
pub use train::TrainExample;
pub use tree::feature_distance;

use super::AnimateError;
use crate::phonetics::{Alignment, Phone};
use closure::{ClosureGeometry, ClosureOffset};
use std::collections::BTreeMap;
use tree::{Node, Tree};

/// Training settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneModelOptions {
    /// Sub-phone states per phone (3: onset, middle, offset), equal thirds of its duration.
    pub states: usize,
    /// Fewest frames a cluster may hold.
    pub min_count: usize,
    /// Weight of the MDL penalty (1 is plain MDL; smaller grows bigger trees).
    pub mdl_factor: f64,
    /// Variance floor as a fraction of each feature's global variance.
    pub var_floor_ratio: f64,
    /// How firmly generation holds the closure of /p b m/: the closure is a critical
    /// articulation that smoothing across a short phone must not undershoot. With the
    /// appearance model's closure geometry ([`PhoneModels::set_closure_geometry`], which
    /// training through `train` always sets), the phone's centre frame is held at its closure
    /// target with this factor on the static precision of the modes that move the lips;
    /// without it, every mode of every middle-state frame gets the factor. 1 leaves the ML
    /// model alone. Default 10,000 (`eval synthesis` on the built-in talker, model of 20
    /// modes: worst held-out /p b m/ 4.5 px open at 1, 0.36 px at 100, 0.06 px at 1,000,
    /// under 0.1 px at 10,000).
    pub closure_precision_gain: f64,
    /// Strength, in frames, of the prior that shrinks each cluster's variances towards the
    /// variance pooled within clusters, scaled per feature by the share of its variance the
    /// clusters do not explain (0 keeps the ML variances; see `shrink_variances`). The
    /// default, 30, was chosen with `eval synthesis` on the built-in talker (default model:
    /// PSNR 31.15 → 31.38 dB, aperture correlation 0.974 → 0.976, mouth error 0.583 → 0.601 px;
    /// 10 and 50 gave within 0.02 dB of it).
    pub var_prior_frames: f64,
}

impl PhoneModelOptions {
    /// Checks the settings: 1–255 states, a closure gain of at least 1 and a variance prior of
    /// at least 0, both finite. Training asks it, and so does the section reader of a file.
    pub fn validate(&self) -> Result<(), AnimateError> {
        match self.problem() {
            None => Ok(()),
            Some(m) => Err(AnimateError::BadOptions(m)),
        }
    }

    /// What is wrong with the settings, if anything.
    pub(super) fn problem(&self) -> Option<String> {
        if self.states == 0 || self.states > 255 {
            return Some(format!("states = {} (expected 1–255)", self.states));
        }
        if !(self.closure_precision_gain >= 1.0 && self.closure_precision_gain.is_finite()) {
            return Some(format!(
                "closure_precision_gain = {} (expected a finite number ≥ 1)",
                self.closure_precision_gain
            ));
        }
        if !(self.var_prior_frames >= 0.0 && self.var_prior_frames.is_finite()) {
            return Some(format!(
                "var_prior_frames = {} (expected a finite number ≥ 0)",
                self.var_prior_frames
            ));
        }
        None
    }
}

impl Default for PhoneModelOptions {
    fn default() -> Self {
        PhoneModelOptions {
            states: 3,
            min_count: 10,
            mdl_factor: 1.0,
            var_floor_ratio: 0.002,
            closure_precision_gain: 10_000.0,
            var_prior_frames: 30.0,
        }
    }
}

/// A diagonal Gaussian of `[c, Δc, Δ²c]` (length `3·n_modes`), and the frames it was fitted to.
#[derive(Clone, Debug, PartialEq)]
pub struct Gaussian {
    /// Mean of `[c, Δc, Δ²c]`.
    pub mean: Vec<f64>,
    /// Variance of each value of `[c, Δc, Δ²c]`.
    pub var: Vec<f64>,
    /// Training frames the Gaussian was fitted to.
    pub count: u64,
}

/// Trained phone models: decision trees per state, their Gaussians, and phone durations.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneModels {
    n_modes: usize,
    fps: f64,
    opts: PhoneModelOptions,
    frames: u64,
    states: usize,
    /// Sorted by state, then phone.
    trees: Vec<Tree>,
    gaussians: Vec<Gaussian>,
    /// Mean duration in seconds and count, per phone (`Phone::index`).
    durations: Vec<(f64, u32)>,
    /// `lookup[state][phone]`: index in `trees` of the tree modelling that phone's state
    /// (its own, or the nearest phone's by features). Derived from `trees`.
    lookup: Vec<Vec<u32>>,
    /// Closure targets of the bilabials seen with apertures, in phone order.
    closures: Vec<ClosureOffset>,
    /// The inner-lip gap of the appearance model's shape as a linear function of c, when the
    /// models were trained with their appearance model ([`PhoneModels::set_closure_geometry`]).
    closure_geometry: Option<ClosureGeometry>,
}

/// The sub-phone state shown by frame time `t_s` inside `seg` (equal shares of its duration).
pub(crate) fn state_at(alignment: &Alignment, seg: usize, t_s: f64, states: usize) -> usize {
    let s = &alignment.segments[seg];
    state_in(s.start_s, s.end_s, t_s, states)
}

/// The sub-phone state shown at time `t_s` in a phone from `start_s` to `end_s`.
pub(crate) fn state_in(start_s: f64, end_s: f64, t_s: f64, states: usize) -> usize {
    let dur = end_s - start_s;
    let u = if dur > 0.0 {
        ((t_s - start_s) / dur).clamp(0.0, 1.0)
    } else {
        0.5
    };
    ((u * states as f64) as usize).min(states.saturating_sub(1))
}

/// Checks an alignment for generation or training.
pub(crate) fn check_alignment(alignment: &Alignment, what: &str) -> Result<(), AnimateError> {
    alignment
        .validate(1e-6)
        .map_err(|source| AnimateError::Alignment {
            what: what.to_string(),
            source,
        })
}

impl PhoneModels {
    /// Length of c the models describe.
    pub fn n_modes(&self) -> usize {
        self.n_modes
    }

    /// Sub-phone states per phone.
    pub fn states(&self) -> usize {
        self.states
    }

    /// Frame rate of the training data.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The Gaussian of `[c, Δc, Δ²c]` for state `state` of the phone in `ctx`.
    pub fn gaussian(&self, ctx: &Context, state: usize) -> &Gaussian {
        let state = state.min(self.states - 1);
        let tree = &self.trees[self.lookup[state][ctx.centre.index()] as usize];
        &self.gaussians[tree.leaf(ctx) as usize]
    }

    /// The Gaussian of `state` of `centre` after `left` while the phone after it is not yet
    /// known (streaming): the Gaussians of every right neighbour seen in training, weighted by
    /// how often that phone was seen, merged into one by moment matching. Its variances are
    /// wider where the right context matters, so generation leans on the dynamics there.
    pub fn gaussian_right_unknown(&self, left: Phone, centre: Phone, state: usize) -> Gaussian {
        let members: Vec<(f64, &Gaussian)> = self
            .seen_phones()
            .map(|(w, right)| {
                (
                    w,
                    self.gaussian(
                        &Context {
                            left,
                            centre,
                            right,
                        },
                        state,
                    ),
                )
            })
            .collect();
        let fallback = Context {
            left,
            centre,
            right: Phone::Sil,
        };
        self.mixture(&members)
            .unwrap_or_else(|| self.gaussian(&fallback, state).clone())
    }

    /// The Gaussian of `state` of whichever phone comes after `left` (streaming: the frames
    /// just past the input's end): every phone's, weighted by how often it was seen, merged.
    pub fn gaussian_next_unknown(&self, left: Phone, state: usize) -> Gaussian {
        let members: Vec<(f64, &Gaussian)> = self
            .seen_phones()
            .map(|(w, centre)| {
                let ctx = Context {
                    left,
                    centre,
                    right: Phone::Sil,
                };
                (w, self.gaussian(&ctx, state))
            })
            .collect();
        let fallback = Context {
            left,
            centre: Phone::Sil,
            right: Phone::Sil,
        };
        self.mixture(&members)
            .unwrap_or_else(|| self.gaussian(&fallback, state).clone())
    }

    /// Every phone seen in training with its count of training segments.
    fn seen_phones(&self) -> impl Iterator<Item = (f64, Phone)> + '_ {
        Phone::ALL
            .iter()
            .map(|&p| (self.durations[p.index()].1 as f64, p))
            .filter(|(w, _)| *w > 0.0)
    }

    /// The moment-matched single Gaussian of a weighted mixture (`None` when it is empty).
    fn mixture(&self, members: &[(f64, &Gaussian)]) -> Option<Gaussian> {
        let total: f64 = members.iter().map(|m| m.0).sum();
        if members.is_empty() || total <= 0.0 {
            return None;
        }
        let dim = 3 * self.n_modes;
        let mut mean = vec![0.0; dim];
        for (w, g) in members {
            for (m, x) in mean.iter_mut().zip(&g.mean) {
                *m += w / total * x;
            }
        }
        // Within-member variance plus the spread of the members' means (never negative).
        let mut var = vec![0.0; dim];
        for (w, g) in members {
            for i in 0..dim {
                let dm = g.mean[i] - mean[i];
                var[i] += w / total * (g.var[i] + dm * dm);
            }
        }
        let count = members.iter().map(|m| m.1.count).max().unwrap_or(0);
        Some(Gaussian { mean, var, count })
    }

    /// The factor on the static precision of `state` of `phone` when generating (see
    /// [`PhoneModelOptions::closure_precision_gain`]).
    pub(crate) fn static_precision_gain(&self, phone: Phone, state: usize) -> f64 {
        // With the closure geometry the closure is held at the phone's centre frame alone,
        // along the modes that move the lips (`closure_target`).
        if self.closure_geometry.is_none() && is_bilabial_closure(phone) && state == self.states / 2
        {
            self.opts.closure_precision_gain
        } else {
            1.0
        }
    }

    /// Mean training duration of `phone` in seconds; for a phone never seen, the mean over
    /// seen phones of the same manner, else over all phones.
    pub fn mean_duration_s(&self, phone: Phone) -> f64 {
        let (d, n) = self.durations[phone.index()];
        if n > 0 {
            return d;
        }
        let pool = |keep: &dyn Fn(Phone) -> bool| {
            let (mut s, mut n) = (0.0, 0u32);
            for p in Phone::ALL.iter().copied().filter(|&p| keep(p)) {
                let (d, c) = self.durations[p.index()];
                s += d * c as f64;
                n += c;
            }
            (n > 0).then(|| s / n as f64)
        };
        let manner = phone.features().manner;
        pool(&|p: Phone| p.features().manner == manner)
            .or_else(|| pool(&|_| true))
            .unwrap_or(0.1)
    }

    /// Figures about the models: frames, contexts seen, trees and clusters per state, the
    /// deepest tree, and which phones back off to another phone's models.
    pub fn summary(&self) -> PhoneModelSummary {
        let per_state = (0..self.states)
            .map(|s| {
                let trees: Vec<&Tree> = self
                    .trees
                    .iter()
                    .filter(|t| t.state as usize == s)
                    .collect();
                StateSummary {
                    state: s,
                    trees: trees.len(),
                    contexts_seen: trees.iter().map(|t| t.contexts_seen as u64).sum(),
                    clusters: trees
                        .iter()
                        .map(|t| {
                            t.nodes
                                .iter()
                                .filter(|n| matches!(n, Node::Leaf(_)))
                                .count()
                        })
                        .sum(),
                    max_tree_depth: trees.iter().map(|t| t.depth()).max().unwrap_or(0),
                }
            })
            .collect();
        let middle_state_backoff = Phone::ALL
            .iter()
            .filter_map(|&p| {
                let t = &self.trees[self.lookup[self.states / 2][p.index()] as usize];
                (t.phone != p).then(|| (p.name().to_string(), t.phone.name().to_string()))
            })
            .collect();
        PhoneModelSummary {
            n_modes: self.n_modes,
            fps: self.fps,
            states: self.states,
            training_frames: self.frames,
            phones_seen: self.durations.iter().filter(|d| d.1 > 0).count(),
            contexts_seen: self.trees.iter().map(|t| t.contexts_seen as u64).sum(),
            trees: self.trees.len(),
            clusters: self.gaussians.len(),
            min_count: self.opts.min_count,
            mdl_factor: self.opts.mdl_factor,
            closure_precision_gain: self.opts.closure_precision_gain,
            var_prior_frames: self.opts.var_prior_frames,
            closure_tokens: self
                .closures
                .iter()
                .map(|c| (c.phone.name().to_string(), c.tokens))
                .collect(),
            closure_geometry: self.closure_geometry.is_some(),
            middle_state_backoff,
            per_state,
        }
    }
}

/// What [`PhoneModels::summary`] reports (the `train` command prints it under
/// `speech.phone_models`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PhoneModelSummary {
    /// Length of c.
    pub n_modes: usize,
    /// Frame rate of the training data.
    pub fps: f64,
    /// Sub-phone states per phone.
    pub states: usize,
    /// Observations the models were trained on.
    pub training_frames: u64,
    /// Phones with at least one training segment.
    pub phones_seen: usize,
    /// Distinct triphone contexts over all states.
    pub contexts_seen: u64,
    /// Decision trees.
    pub trees: usize,
    /// Gaussians (tree leaves) over all trees.
    pub clusters: usize,
    /// The fewest frames a cluster could hold.
    pub min_count: usize,
    /// Weight of the MDL penalty.
    pub mdl_factor: f64,
    /// Factor on the static precision of the /p b m/ closures.
    pub closure_precision_gain: f64,
    /// Strength (frames) of the variance shrinkage.
    pub var_prior_frames: f64,
    /// Training tokens of each bilabial's closure target.
    pub closure_tokens: BTreeMap<String, u32>,
    /// Whether the models know their appearance model's closure geometry.
    pub closure_geometry: bool,
    /// Phones whose middle state uses another phone's tree, and that phone.
    pub middle_state_backoff: BTreeMap<String, String>,
    /// The trees of each state.
    pub per_state: Vec<StateSummary>,
}

/// One sub-phone state's trees in a [`PhoneModelSummary`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StateSummary {
    /// The state, counted from 0.
    pub state: usize,
    /// Decision trees.
    pub trees: usize,
    /// Triphone contexts seen in training.
    pub contexts_seen: u64,
    /// Gaussians (tree leaves).
    pub clusters: usize,
    /// Depth of the deepest tree.
    pub max_tree_depth: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Segment;

    fn seg(phone: Phone, start_s: f64, end_s: f64) -> Segment {
        Segment {
            phone,
            start_s,
            end_s,
        }
    }

    #[test]
    fn states_split_a_phone_into_equal_thirds() {
        let a = Alignment::new(vec![seg(Phone::Sil, 0.0, 0.3), seg(Phone::Aa, 0.3, 0.6)]);
        assert_eq!(state_at(&a, 1, 0.31, 3), 0);
        assert_eq!(state_at(&a, 1, 0.45, 3), 1);
        assert_eq!(state_at(&a, 1, 0.59, 3), 2);
        assert_eq!(state_at(&a, 1, 0.9, 3), 2);
        let ctx = Context::of(&a, 0);
        assert_eq!((ctx.left, ctx.right), (Phone::Sil, Phone::Aa));
    }
}
