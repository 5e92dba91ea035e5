//! The synthesis evaluation: every generator against the truth of held-out sentences, in
//! parameter space, in landmark space (through the appearance model's shape) and in pixels.

use super::metrics::{landmark_error_px, pearson, sequence_psnr_db, PSNR_CAP_DB};
use crate::animate::{generate, Generator, PhoneModels};
use crate::geometry::landmarks::{apertures_px, MOUTH};
use crate::geometry::Shape;
use crate::phonetics::{Alignment, Phone};
use image::RgbImage;
use nalgebra::DVector;
use rayon::prelude::*;

/// Maps c to the landmark shape in pixels (the appearance model's shape part and pose).
pub(crate) type ShapeFn<'a> = dyn Fn(&DVector<f64>) -> Shape + Sync + 'a;
/// Maps c to a rendered frame.
pub type RenderFn<'a> = dyn Fn(&DVector<f64>) -> RgbImage + Sync + 'a;

/// One held-out sentence: its true alignment and the true c of each frame.
pub struct EvalSentence<'a> {
    /// The true alignment.
    pub alignment: &'a Alignment,
    /// The true c of every frame.
    pub truth_c: &'a [DVector<f64>],
}

/// The figures of one generator over all test sentences (frames pooled).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvalRow {
    /// `mlpg`, `steps` or `spline`.
    pub generator: String,
    /// Root-mean-square error of c over every frame and mode.
    pub rmse_c: f64,
    /// Mean distance in pixels of the 20 mouth landmarks.
    pub mouth_lmd_px: f64,
    /// Pearson correlation over time of the inner-lip aperture (all frames pooled).
    pub aperture_corr: f64,
    /// PSNR of the rendered frames against the rendered truth (MSE pooled); NaN (null in
    /// JSON) when no renderer is given.
    pub psnr_db: f64,
    /// The worst bilabial closure: for every /p b m/ segment, the smallest generated inner-lip
    /// aperture over the frames that show it (the frame nearest its centre when it shows none),
    /// then the largest of those over all segments. 0 means every closure closes; NaN (null in
    /// JSON) when the sentences have no bilabial.
    pub bilabial_max_aperture_px: f64,
}

/// Frames (at `fps`, `n_frames` of them) that show each /p b m/ segment.
pub fn bilabial_frames(alignment: &Alignment, fps: f64, n_frames: usize) -> Vec<Vec<usize>> {
    let fs = alignment.frame_segments(fps, n_frames);
    alignment
        .segments
        .iter()
        .enumerate()
        .filter(|(_, s)| matches!(s.phone, Phone::P | Phone::B | Phone::M))
        .map(|(i, s)| {
            let shown: Vec<usize> = (0..n_frames).filter(|&k| fs[k] == i).collect();
            if shown.is_empty() && n_frames > 0 {
                vec![((s.mid_s() * fps).round().max(0.0) as usize).min(n_frames - 1)]
            } else {
                shown
            }
        })
        .collect()
}

/// Worst bilabial closure over sentences given each sentence's apertures (see [`EvalRow`]).
pub fn bilabial_max_aperture_px(
    alignments: &[&Alignment],
    apertures: &[Vec<f64>],
    fps: f64,
) -> f64 {
    let mut worst = f64::NAN;
    for (a, ap) in alignments.iter().zip(apertures) {
        for frames in bilabial_frames(a, fps, ap.len()) {
            let closest = frames.iter().map(|&k| ap[k]).fold(f64::INFINITY, f64::min);
            if closest.is_finite() {
                worst = if worst.is_nan() {
                    closest
                } else {
                    worst.max(closest)
                };
            }
        }
    }
    worst
}

/// Evaluates MLPG, steps and spline on `sentences`. `shape_of` maps c to the landmark shape in
/// pixels; `render` (optional) maps c to a frame. A sentence whose generation fails (a bad
/// alignment) is skipped; the rows pool every other sentence's frames. PSNR pools the MSE
/// over frames (each sentence's PSNR from `sequence_psnr_db`, turned back into MSE).
pub fn evaluate(
    models: &PhoneModels,
    sentences: &[EvalSentence],
    fps: f64,
    shape_of: &ShapeFn<'_>,
    render: Option<&RenderFn<'_>>,
) -> Vec<EvalRow> {
    const GENERATORS: [Generator; 3] = [Generator::Mlpg, Generator::Steps, Generator::Spline];
    #[derive(Default)]
    struct Acc {
        se: f64,
        n_se: usize,
        gen_shapes: Vec<Shape>,
        ref_shapes: Vec<Shape>,
        apertures: Vec<Vec<f64>>,
        alignments: Vec<usize>,
        // Pooled image MSE: Σ frames·mse and Σ frames.
        mse_frames: f64,
        frames: usize,
    }
    let mut acc: Vec<Acc> = GENERATORS.iter().map(|_| Acc::default()).collect();
    // Sentence by sentence, so only one sentence's frames are ever held in memory.
    for (i, s) in sentences.iter().enumerate() {
        let truth_shapes: Vec<Shape> = s.truth_c.par_iter().map(shape_of).collect();
        let truth_images: Option<Vec<RgbImage>> =
            render.map(|r| s.truth_c.par_iter().map(r).collect());
        for (g, a) in GENERATORS.iter().zip(acc.iter_mut()) {
            let Ok(c) = generate(models, s.alignment, fps, s.truth_c.len(), *g) else {
                continue;
            };
            for (x, y) in c.iter().zip(s.truth_c) {
                if x.len() == y.len() {
                    a.se += (x - y).norm_squared();
                    a.n_se += x.len();
                }
            }
            let shapes: Vec<Shape> = c.par_iter().map(shape_of).collect();
            a.apertures.push(apertures_px(&shapes));
            a.alignments.push(i);
            a.gen_shapes.extend(shapes);
            a.ref_shapes.extend(truth_shapes.iter().cloned());
            if let (Some(r), Some(t)) = (render, &truth_images) {
                let images: Vec<RgbImage> = c.par_iter().map(r).collect();
                let psnr = sequence_psnr_db(&images, t, None);
                a.mse_frames += images.len() as f64 * 255.0 * 255.0 / 10f64.powf(psnr / 10.0);
                a.frames += images.len();
            }
        }
    }
    GENERATORS
        .iter()
        .zip(acc)
        .map(|(g, a)| {
            let als: Vec<&Alignment> = a
                .alignments
                .iter()
                .map(|&i| sentences[i].alignment)
                .collect();
            EvalRow {
                generator: g.to_string(),
                rmse_c: if a.n_se > 0 {
                    (a.se / a.n_se as f64).sqrt()
                } else {
                    f64::NAN
                },
                mouth_lmd_px: landmark_error_px(&a.gen_shapes, &a.ref_shapes, MOUTH),
                aperture_corr: pearson(&apertures_px(&a.gen_shapes), &apertures_px(&a.ref_shapes)),
                psnr_db: if render.is_some() && a.frames > 0 {
                    let mse = a.mse_frames / a.frames as f64;
                    (10.0 * (255.0 * 255.0 / mse).log10()).min(PSNR_CAP_DB)
                } else {
                    f64::NAN
                },
                bilabial_max_aperture_px: bilabial_max_aperture_px(&als, &a.apertures, fps),
            }
        })
        .collect()
}
