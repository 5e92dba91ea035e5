//! Resynthesis: a sentence projected onto a model and re-rendered with the model truncated to
//! each of several mode counts t — the test videos of the paper's Figure 5 and of a
//! perceptual plan. Projection once with every mode, then c zeroed beyond t: with an
//! orthonormal combined basis that is the projection onto the truncated model.

use super::perceptual::plan::PlanVideo;
use crate::geometry::Shape;
use crate::model::{AppearanceModel, ModelError};
use image::RgbImage;
use rayon::prelude::*;

/// The name a resynthesis with `t` modes gets in plans and results (`t14`).
pub(crate) fn model_name(t: usize) -> String {
    format!("t{t}")
}

/// The mode counts of `modes` the model can show: each clamped to the model's modes, in the
/// given order, duplicates (after clamping) dropped.
pub(crate) fn reachable_modes(model: &AppearanceModel, modes: &[usize]) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for &t in modes {
        let t = t.min(model.n_modes());
        if t > 0 && !out.contains(&t) {
            out.push(t);
        }
    }
    out
}

/// The frames of sentence `id` re-rendered with each t of `modes` (see `reachable_modes`),
/// one video a t, named by `model_name`. `frames` and `shapes` pair up frame by frame
/// (checked by [`AppearanceModel::project_sequence`]).
pub fn resynthesise(
    model: &AppearanceModel,
    id: &str,
    frames: &[RgbImage],
    shapes: &[Shape],
    modes: &[usize],
) -> Result<Vec<PlanVideo>, ModelError> {
    let params = model.project_sequence(id, frames, shapes)?.frames;
    Ok(reachable_modes(model, modes)
        .into_iter()
        .map(|t| {
            let frames = params
                .par_iter()
                .map(|p| {
                    let mut p = p.clone();
                    p.c.rows_mut(t, p.c.len() - t).fill(0.0);
                    model.render(&p)
                })
                .collect();
            PlanVideo {
                model: model_name(t),
                frames,
            }
        })
        .collect())
}
