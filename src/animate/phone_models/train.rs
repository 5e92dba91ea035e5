//! Training: every frame's observation `[c, Δc, Δ²c]` gathered by sub-phone state and triphone
//! context, one tree grown per centre phone and state, the variances shrunk, the durations
//! averaged, then the closures learnt.

use super::cluster::{shrink_variances, Builder, Stats};
use super::questions::{Context, Question};
use super::tree::{build_lookup, Tree};
use super::{check_alignment, state_at, PhoneModelOptions, PhoneModels};
use crate::animate::features::drift_free_observations;
use crate::animate::AnimateError;
use crate::phonetics::{Alignment, Phone};
use nalgebra::DVector;
use std::collections::BTreeMap;

/// One training sentence: its alignment and the c of each frame (frame `k` shows time `k/fps`).
pub struct TrainExample<'a> {
    /// The sentence's phones with their times.
    pub alignment: &'a Alignment,
    /// c of every frame; frame `k` shows time `k / fps`.
    pub c: &'a [DVector<f64>],
    /// The inner-lip aperture (px) of the talker's own landmarks at each frame, when known. It
    /// shows when the lips actually meet in each /p b m/, which teaches the closure targets
    /// (`PhoneModels::closure_offset`); without it the closure is the middle state's mean.
    pub aperture_px: Option<&'a [f64]>,
    /// Frames (0-based, sorted) whose c is not to be trusted, such as fits that failed their
    /// quality test: no observation is taken whose Δ window touches one.
    pub flagged_frames: &'a [usize],
}

impl<'a> TrainExample<'a> {
    /// A sentence with no apertures and no flagged frames.
    pub fn new(alignment: &'a Alignment, c: &'a [DVector<f64>]) -> Self {
        TrainExample {
            alignment,
            c,
            aperture_px: None,
            flagged_frames: &[],
        }
    }
}

/// The fewest frames a phone's state may be trained from when the data are too thin for
/// `min_count` (below it the Gaussian would have no variance).
const THINNEST_TREE_FRAMES: f64 = 2.0;

impl PhoneModels {
    /// Learns the models from aligned training sentences at `fps`.
    ///
    /// Errors: no examples, a bad alignment, c of the wrong length (more than one frame away
    /// from `alignment.n_frames(fps)`), c vectors of differing lengths, non-finite values.
    pub fn train(
        examples: &[TrainExample],
        fps: f64,
        opts: &PhoneModelOptions,
    ) -> Result<Self, AnimateError> {
        Self::train_noting(examples, fps, opts).map(|(m, _)| m)
    }

    /// [`train`](Self::train), and what it had to do because the data were thin: when no
    /// speech phone (or no silence) of a state has `min_count` frames, every one with at least
    /// 2 still gets a tree, so a short corpus trains rather than failing, and the others back
    /// off to the nearest of them by features. (On the built-in talker's one- to three-sentence
    /// corpora, `builtin:2`–`builtin:4`, this gave 1.5–1.7 px of mouth error where one tree for
    /// the best-covered phone alone gave 2.0–2.6 px.) Each such state is one note, for the user
    /// to read as a warning.
    pub fn train_noting(
        examples: &[TrainExample],
        fps: f64,
        opts: &PhoneModelOptions,
    ) -> Result<(Self, Vec<String>), AnimateError> {
        if !(fps > 0.0 && fps.is_finite()) {
            return Err(AnimateError::BadFps(fps));
        }
        opts.validate()?;
        if examples.is_empty() {
            return Err(AnimateError::NoTrainingData);
        }
        let n_modes = examples[0].c.first().map_or(0, |c| c.len());
        if n_modes == 0 {
            return Err(AnimateError::NoTrainingData);
        }
        let dim = 3 * n_modes;
        let mut per_state: Vec<BTreeMap<Context, Stats>> = vec![BTreeMap::new(); opts.states];
        let mut global = Stats::new(dim);
        let mut dur_sum = vec![(0.0f64, 0u32); Phone::ALL.len()];
        for (e, ex) in examples.iter().enumerate() {
            check_alignment(ex.alignment, &format!("training example {e}"))?;
            let expected = ex.alignment.n_frames(fps);
            if ex.c.len().abs_diff(expected) > 1 {
                return Err(AnimateError::FrameCount {
                    example: e,
                    expected,
                    found: ex.c.len(),
                });
            }
            for (k, c) in ex.c.iter().enumerate() {
                if c.len() != n_modes {
                    return Err(AnimateError::ModeCount {
                        example: e,
                        frame: k,
                        expected: n_modes,
                        found: c.len(),
                    });
                }
                if c.iter().any(|v| !v.is_finite()) {
                    return Err(AnimateError::NotFinite {
                        example: e,
                        frame: k,
                    });
                }
            }
            if !ex.flagged_frames.windows(2).all(|w| w[0] < w[1]) {
                return Err(AnimateError::BadOptions(format!(
                    "training example {e}: flagged frames must be sorted and distinct"
                )));
            }
            for s in &ex.alignment.segments {
                let d = &mut dur_sum[s.phone.index()];
                d.0 += s.duration_s();
                d.1 += 1;
            }
            let obs = drift_free_observations(ex.c);
            let flagged = |k: usize| ex.flagged_frames.binary_search(&k).is_ok();
            for (k, o) in obs.iter().enumerate() {
                if flagged(k) || (k > 0 && flagged(k - 1)) || flagged(k + 1) {
                    continue;
                }
                let t = k as f64 / fps;
                let Some(seg) = ex.alignment.segment_at(t) else {
                    continue;
                };
                let state = state_at(ex.alignment, seg, t, opts.states);
                let ctx = Context::of(ex.alignment, seg);
                per_state[state]
                    .entry(ctx)
                    .or_insert_with(|| Stats::new(dim))
                    .add_obs(o);
                global.add_obs(o);
            }
        }
        if global.n < 2.0 {
            return Err(AnimateError::NoTrainingData);
        }
        let floor: Vec<f64> = (0..dim)
            .map(|d| (global.var(d, 0.0) * opts.var_floor_ratio).max(1e-12))
            .collect();
        let questions = Question::all();
        let min_count = opts.min_count.max(1) as f64;
        let mut gaussians = Vec::new();
        let mut trees = Vec::new();
        let mut notes = Vec::new();
        for (state, map) in per_state.into_iter().enumerate() {
            // Contexts grouped by centre phone (BTreeMap order keeps this deterministic).
            let mut by_phone: BTreeMap<Phone, Vec<(Context, Stats)>> = BTreeMap::new();
            for (ctx, st) in map {
                by_phone.entry(ctx.centre).or_default().push((ctx, st));
            }
            let frames_of = |items: &[(Context, Stats)]| items.iter().map(|(_, s)| s.n).sum();
            // When no speech phone (or no silence) of this state reaches min_count, every one
            // with at least THINNEST_TREE_FRAMES still gets a tree (see `train_noting`).
            let mut rescued = Vec::new();
            for silence in [false, true] {
                let kind: Vec<(Phone, f64)> = by_phone
                    .iter()
                    .filter(|(p, _)| p.is_silence() == silence)
                    .map(|(&p, items)| (p, frames_of(items)))
                    .collect();
                if kind.iter().any(|&(_, n)| n >= min_count) {
                    continue;
                }
                let thin: Vec<(Phone, f64)> = kind
                    .into_iter()
                    .filter(|&(_, n)| n >= THINNEST_TREE_FRAMES)
                    .collect();
                if thin.is_empty() {
                    continue;
                }
                let most = thin.iter().map(|t| t.1).fold(0.0, f64::max);
                notes.push(format!(
                    "state {state}: no {} has {min_count} training frames; the {} with {THINNEST_TREE_FRAMES} to {most} are trained from them, and the others back off to the nearest of those",
                    if silence { "silence" } else { "speech phone" },
                    thin.len(),
                ));
                rescued.extend(thin.into_iter().map(|t| t.0));
            }
            for (phone, items) in by_phone {
                let n_tree: f64 = frames_of(&items);
                if n_tree < min_count && !rescued.contains(&phone) {
                    continue; // too thin: backs off to the nearest phone by features
                }
                let mut b = Builder {
                    items: &items,
                    floor: &floor,
                    questions: &questions,
                    min_count,
                    threshold: opts.mdl_factor * dim as f64 * n_tree.max(2.0).ln(),
                    nodes: Vec::new(),
                    gaussians: &mut gaussians,
                };
                b.build((0..items.len()).collect());
                trees.push(Tree {
                    phone,
                    state: state as u8,
                    nodes: b.nodes,
                    contexts_seen: items.len() as u32,
                    frames: n_tree as u64,
                });
            }
        }
        let lookup = build_lookup(&trees, opts.states).ok_or_else(|| {
            AnimateError::TooLittleData(format!(
                "some state of {} has no phone with even {THINNEST_TREE_FRAMES} training frames ({} frames in all; phones too short for that many states at {fps} frames/s?)",
                opts.states, global.n
            ))
        })?;
        shrink_variances(&mut gaussians, opts.var_prior_frames);
        let durations = dur_sum
            .iter()
            .map(|&(s, n)| if n > 0 { (s / n as f64, n) } else { (0.0, 0) })
            .collect();
        let mut models = PhoneModels {
            n_modes,
            fps,
            opts: opts.clone(),
            frames: global.n as u64,
            states: opts.states,
            trees,
            gaussians,
            durations,
            lookup,
            closures: Vec::new(),
            closure_geometry: None,
        };
        models.closures = models.learn_closures(examples)?;
        Ok((models, notes))
    }
}
