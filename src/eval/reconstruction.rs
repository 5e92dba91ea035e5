//! `eval reconstruction`: how well the model reproduces the face of held-out frames from
//! their true landmarks, in the image (luma PSNR over the landmarks' mesh, pooled over the
//! test frames), at each of a list of mode counts. Two rows a count: the texture model alone
//! drawn at the true landmarks (what a toolkit with separate shape and appearance models,
//! such as menpofit's HolisticAAM, reconstructs at that many appearance modes), and the
//! combined model (the paper's `c`, shape and texture in the same modes) projected and
//! rendered onto the mean training frame, as `render` draws it. The ceiling is the
//! resampling alone: each frame's own texture sampled and drawn back.

use super::metrics::{masked_luma_sse, psnr_from_mse};
use super::EvalError;
use crate::corpus::{CorpusSource, Split};
use crate::model::AppearanceModel;

/// One mode count's reconstruction quality.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReconstructionRow {
    /// The mode count asked for.
    pub modes: usize,
    /// Texture modes used (at most the model's).
    pub texture_modes: usize,
    /// Luma PSNR over the mesh of the texture model alone at the true landmarks, dB.
    pub texture_db: f64,
    /// Combined modes used (at most the model's).
    pub combined_modes: usize,
    /// Luma PSNR over the true landmarks' mesh of the combined model's render, dB.
    pub combined_db: f64,
}

/// `eval reconstruction`'s result.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReconstructionReport {
    /// Frames measured.
    pub frames: usize,
    /// Whether they are the corpus's test sentences; without a test split every sentence is
    /// measured, training frames included.
    pub held_out: bool,
    /// Mean mesh pixels a frame.
    pub mesh_pixels: f64,
    /// Luma PSNR over the mesh of each frame's own texture sampled and drawn back, dB: the
    /// most any number of modes could give.
    pub resampling_db: f64,
    /// One row a mode count, in the order asked.
    pub rows: Vec<ReconstructionRow>,
}

/// Measures `model` on the test sentences of `corpus` (every sentence, if it has none) at
/// each count of `modes`.
pub fn evaluate(
    model: &AppearanceModel,
    corpus: &dyn CorpusSource,
    modes: &[usize],
) -> Result<ReconstructionReport, EvalError> {
    if modes.is_empty() || modes.contains(&0) {
        return Err(EvalError::Invalid(
            "mode counts must be at least 1 (and at least one given)".into(),
        ));
    }
    let mut sents = corpus.split_indices(Split::Test);
    let held_out = !sents.is_empty();
    if !held_out {
        sents = (0..corpus.sentences().len()).collect();
    }
    let combined: Vec<AppearanceModel> = modes.iter().map(|&t| model.truncated(t)).collect();
    // Drawn fully opaque: an edge alpha, even a hard one, is sampled bilinearly and would mix
    // the frame itself into the mesh's edge pixels.
    let frame = model.reference_frame();
    let opaque = vec![1.0f32; frame.width * frame.height];
    let mut texture = vec![(0.0, 0u64); modes.len()];
    let mut rendered = vec![(0.0, 0u64); modes.len()];
    let mut resampled = (0.0, 0u64);
    let (mut frames, mut mesh) = (0usize, 0u64);
    let add = |acc: &mut (f64, u64), (s, n): (f64, u64)| {
        acc.0 += s;
        acc.1 += n;
    };
    for &si in &sents {
        let s = corpus.load(si)?;
        // Checks the frame count, image size and landmark count, with the sentence's name.
        let params: Vec<_> = combined
            .iter()
            .map(|m| m.project_sequence(&s.info.id, &s.frames, &s.shapes))
            .collect::<Result<_, _>>()?;
        for (k, (img, shape)) in s.frames.iter().zip(&s.shapes).enumerate() {
            let mask = frame.coverage(shape, model.width(), model.height());
            let covered = mask.iter().filter(|&&m| m).count() as u64;
            if covered == 0 {
                return Err(EvalError::Invalid(format!(
                    "sentence {}, frame {k}: its landmarks' mesh covers no pixel of the frame",
                    s.info.id
                )));
            }
            let sampled = model.sample_texture(img, shape);
            let own: Vec<f32> = sampled.iter().map(|&v| v as f32).collect();
            let drawn = model.draw_texture_onto(&own, shape, img, &opaque)?;
            add(&mut resampled, masked_luma_sse(&drawn, img, &mask));
            for (j, &n) in modes.iter().enumerate() {
                let tex = model.texture_reconstruction(&sampled, n);
                let drawn = model.draw_texture_onto(&tex, shape, img, &opaque)?;
                add(&mut texture[j], masked_luma_sse(&drawn, img, &mask));
                let r = combined[j].render(&params[j].frames[k]);
                add(&mut rendered[j], masked_luma_sse(&r, img, &mask));
            }
            frames += 1;
            mesh += covered;
        }
    }
    if frames == 0 {
        return Err(EvalError::Invalid(
            "the corpus has no frames to measure".into(),
        ));
    }
    let db = |(s, n): (f64, u64)| psnr_from_mse(if n == 0 { 0.0 } else { s / n as f64 });
    Ok(ReconstructionReport {
        frames,
        held_out,
        mesh_pixels: mesh as f64 / frames as f64,
        resampling_db: db(resampled),
        rows: modes
            .iter()
            .enumerate()
            .map(|(j, &n)| ReconstructionRow {
                modes: n,
                texture_modes: n.min(model.n_texture_modes()),
                texture_db: db(texture[j]),
                combined_modes: combined[j].n_modes(),
                combined_db: db(rendered[j]),
            })
            .collect(),
    })
}
