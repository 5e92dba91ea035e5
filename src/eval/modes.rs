//! The paper's Figure 4: how many combined modes capture 70/90/92/95% of the variance as the
//! number of training images grows, each point the mean (± 2 s.d.) over random draws.
//!
//! Efficient by construction: every training frame is warped to the shape-free texture once
//! (into one reference frame, from the mean of all training shapes), and the textures' Gram
//! matrix `Xᵀ X` is formed once. A draw of n frames then needs only its n × n block of that
//! matrix, double-centred: its eigen-decomposition gives the texture PCA's variances and each
//! frame's texture parameters (`b_a[k, j] = √λ_k v_kj`, the snapshot identity), so no texture
//! is touched again. Shapes (136 values) get their own Procrustes and PCA per draw, and the
//! combined PCA is fitted by the model code (`CombinedModel::fit`) exactly as `train` does.
//! The one difference from training on the draw alone is the shared reference frame: its
//! shape is the mean of all frames rather than of the draw's, which moves sample positions by
//! a fraction of a pixel.

use super::EvalError;
use crate::corpus::{CorpusSource, Split};
use crate::geometry::procrustes;
use crate::geometry::triangulation::triangulate;
use crate::geometry::warp::ReferenceFrame;
use crate::geometry::{Shape, N_LANDMARKS};
use crate::model::combined::CombinedModel;
use crate::model::pca;
use crate::model::shape_model::ShapeModel;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// The variance fractions of the paper's Figure 4.
pub const PAPER_FRACTIONS: [f64; 4] = [0.70, 0.90, 0.92, 0.95];

/// Every training frame of a corpus as shape + a column of the textures' Gram matrix.
pub struct TexturePool {
    /// Landmarks of each pooled frame (image pixels).
    pub shapes: Vec<Shape>,
    /// `Xᵀ X` of the uncentred shape-free textures (one row and column a frame).
    pub gram: DMatrix<f64>,
    /// Values per texture (3 per reference pixel).
    pub texture_len: usize,
}

impl TexturePool {
    /// Warps every frame of the train split (at most `max_frames`, drawn with `seed`, when
    /// given) into one reference frame of about `pixels` pixels and forms the Gram matrix.
    pub fn build(
        corpus: &dyn CorpusSource,
        pixels: usize,
        max_frames: Option<usize>,
        seed: u64,
    ) -> Result<TexturePool, EvalError> {
        let mut all = Vec::new();
        for i in corpus.split_indices(Split::Train) {
            for f in 0..corpus.sentences()[i].n_frames {
                all.push((i, f));
            }
        }
        if let Some(m) = max_frames.filter(|&m| m < all.len()) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut pick = rand::seq::index::sample(&mut rng, all.len(), m).into_vec();
            pick.sort_unstable();
            all = pick.into_iter().map(|k| all[k]).collect();
        }
        if all.len() < 2 {
            return Err(EvalError::Invalid(format!(
                "the corpus has {} training frame(s); Figure 4 needs at least 2",
                all.len()
            )));
        }
        let mut shapes = Vec::with_capacity(all.len());
        let mut frames_of: Vec<(usize, Vec<usize>)> = Vec::new();
        for &(s, f) in &all {
            match frames_of.last_mut() {
                Some((cur, v)) if *cur == s => v.push(f),
                _ => frames_of.push((s, vec![f])),
            }
        }
        // Shapes first (cheap), for the shared reference frame.
        for (s, fs) in &frames_of {
            let id = &corpus.sentences()[*s].id;
            let sh = corpus
                .load_shapes(*s)
                .map_err(|source| EvalError::Sentence {
                    sentence: id.clone(),
                    source,
                })?;
            for &f in fs {
                let p = sh.get(f).ok_or_else(|| {
                    EvalError::Invalid(format!("sentence {id}, frame {f}: no landmarks"))
                })?;
                if p.len() != N_LANDMARKS
                    || p.points
                        .iter()
                        .any(|q| !q.x.is_finite() || !q.y.is_finite())
                {
                    return Err(EvalError::Invalid(format!(
                        "sentence {id}, frame {f}: expected {N_LANDMARKS} finite landmarks"
                    )));
                }
                shapes.push(p.clone());
            }
        }
        let gpa = procrustes::align(&shapes);
        let frame = ReferenceFrame::new(&gpa.mean, triangulate(&gpa.mean), pixels);
        let d = frame.texture_len();
        let n = shapes.len();
        let mut x = DMatrix::<f64>::zeros(d, n);
        let mut col = 0;
        for (s, fs) in &frames_of {
            let id = &corpus.sentences()[*s].id;
            let sent = corpus.load(*s).map_err(|source| EvalError::Sentence {
                sentence: id.clone(),
                source,
            })?;
            if let Some(&f) = fs.iter().find(|&&f| f >= sent.frames.len()) {
                return Err(EvalError::Invalid(format!(
                    "sentence {id}, frame {f}: no image for this frame"
                )));
            }
            x.as_mut_slice()[col * d..(col + fs.len()) * d]
                .par_chunks_mut(d)
                .zip(fs.par_iter())
                .zip(shapes[col..col + fs.len()].par_iter())
                .for_each(|((out, &f), sh)| frame.sample(&sent.frames[f], sh, out));
            col += fs.len();
        }
        Ok(TexturePool {
            shapes,
            gram: pca::gram(&x),
            texture_len: d,
        })
    }

    /// Frames in the pool.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Whether the pool is empty.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Combined modes needed for each of `fractions` in a model trained on the frames
    /// `pick` (indices into the pool, at least 2), sub-models keeping `sub_variance`.
    pub fn modes_needed(
        &self,
        pick: &[usize],
        sub_variance: f64,
        fractions: &[f64],
    ) -> Result<Vec<usize>, EvalError> {
        let n = pick.len();
        if n < 2 {
            return Err(EvalError::Invalid(format!(
                "a draw of {n} frame(s); at least 2 needed"
            )));
        }
        // Texture: the draw's centred Gram block.
        let mut g = DMatrix::from_fn(n, n, |i, j| self.gram[(pick[i], pick[j])]);
        let row_mean: Vec<f64> = (0..n).map(|i| g.row(i).sum() / n as f64).collect();
        let all_mean = row_mean.iter().sum::<f64>() / n as f64;
        for j in 0..n {
            for i in 0..n {
                g[(i, j)] += all_mean - row_mean[i] - row_mean[j];
            }
        }
        let denom = (n - 1) as f64;
        let texture_total = g.trace() / denom;
        let (vals, vecs) = pca::sym_eigen(&g).map_err(|_| {
            EvalError::Invalid("texture eigen-decomposition did not converge".into())
        })?;
        let rank = pca::rank(&vals);
        let ka = pca::modes_for_fraction(&vals[..rank], g.trace(), sub_variance);
        let ba = DMatrix::from_fn(ka, n, |k, j| vals[k].sqrt() * vecs[(j, k)]);

        // Shape: its own Procrustes and PCA, as training does.
        let shapes: Vec<Shape> = pick.iter().map(|&k| self.shapes[k].clone()).collect();
        let gpa = procrustes::align(&shapes);
        let shape =
            ShapeModel::fit(&gpa.aligned, gpa.mean.clone(), sub_variance).map_err(|source| {
                EvalError::Pca {
                    what: "shape PCA",
                    source,
                }
            })?;
        let mut bs = DMatrix::zeros(shape.pca.n_modes(), n);
        for (j, a) in gpa.aligned.iter().enumerate() {
            bs.set_column(j, &shape.params(a));
        }
        let r = CombinedModel::weight(shape.pca.total_variance, texture_total);
        let combined = CombinedModel::fit(&bs, &ba, r).map_err(|source| EvalError::Pca {
            what: "combined PCA",
            source,
        })?;
        Ok(fractions
            .iter()
            .map(|&f| combined.pca.modes_for(f))
            .collect())
    }
}

/// One point of Figure 4.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModesPoint {
    /// Training images.
    pub images: usize,
    /// Variance fraction.
    pub fraction: f64,
    /// Mean over draws of the modes needed.
    pub mean_modes: f64,
    /// Sample standard deviation over draws (0 for one draw).
    pub sd_modes: f64,
    /// The modes needed in each draw, in draw order.
    pub draws: Vec<usize>,
}

/// Figure 4's numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModesFigure {
    /// Frames in the pool the draws come from.
    pub pool_frames: usize,
    /// Values of a shape-free texture (3 a reference pixel).
    pub texture_values: usize,
    /// Draws per size.
    pub draws: usize,
    /// Seed of the random draws (the same seed gives the same figures).
    pub seed: u64,
    /// Variance fraction each sub-model kept.
    pub sub_variance: f64,
    /// Sizes asked for but larger than the pool (left out).
    pub skipped_sizes: Vec<usize>,
    /// One point a size and fraction.
    pub points: Vec<ModesPoint>,
}

/// Runs Figure 4 on a pool: for each size (≤ pool), `draws` random subsets (seeded by `seed`,
/// size and draw index, so each point is reproducible on its own), the modes for each fraction.
pub fn modes_figure(
    pool: &TexturePool,
    sizes: &[usize],
    fractions: &[f64],
    draws: usize,
    sub_variance: f64,
    seed: u64,
) -> Result<ModesFigure, EvalError> {
    if draws == 0 {
        return Err(EvalError::Invalid("--draws 0 (expected at least 1)".into()));
    }
    if let Some(&s) = sizes.iter().find(|&&s| s < 2) {
        return Err(EvalError::Invalid(format!(
            "size {s} (expected at least 2 images)"
        )));
    }
    let (use_sizes, skipped): (Vec<usize>, Vec<usize>) =
        sizes.iter().partition(|&&s| s <= pool.len());
    let jobs: Vec<(usize, usize)> = use_sizes
        .iter()
        .flat_map(|&s| (0..draws).map(move |d| (s, d)))
        .collect();
    let results: Vec<Vec<usize>> = jobs
        .par_iter()
        .map(|&(size, d)| {
            let mut rng = ChaCha8Rng::seed_from_u64(
                seed ^ (size as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (d as u64) << 48,
            );
            let mut pick = rand::seq::index::sample(&mut rng, pool.len(), size).into_vec();
            pick.sort_unstable();
            pool.modes_needed(&pick, sub_variance, fractions)
        })
        .collect::<Result<_, _>>()?;
    let mut points = Vec::new();
    for (si, &size) in use_sizes.iter().enumerate() {
        let block = &results[si * draws..(si + 1) * draws];
        for (fi, &fraction) in fractions.iter().enumerate() {
            let v: Vec<usize> = block.iter().map(|r| r[fi]).collect();
            let mean = v.iter().sum::<usize>() as f64 / draws as f64;
            let sd = if draws > 1 {
                (v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / (draws - 1) as f64)
                    .sqrt()
            } else {
                0.0
            };
            points.push(ModesPoint {
                images: size,
                fraction,
                mean_modes: mean,
                sd_modes: sd,
                draws: v,
            });
        }
    }
    Ok(ModesFigure {
        pool_frames: pool.len(),
        texture_values: pool.texture_len,
        draws,
        seed,
        sub_variance,
        skipped_sizes: skipped,
        points,
    })
}

impl ModesFigure {
    /// The figure as CSV: `images,fraction,mean_modes,sd_modes`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("images,fraction,mean_modes,sd_modes\n");
        for p in &self.points {
            s.push_str(&format!(
                "{},{},{:.3},{:.3}\n",
                p.images, p.fraction, p.mean_modes, p.sd_modes
            ));
        }
        s
    }

    /// One line per fraction, points `(images, mean, 2 s.d.)`, for [`super::plot_lines`].
    pub fn series(&self) -> Vec<super::Series> {
        let mut fr: Vec<f64> = self.points.iter().map(|p| p.fraction).collect();
        fr.sort_by(f64::total_cmp);
        fr.dedup();
        fr.iter()
            .map(|&f| super::Series {
                name: format!("{:.0}% variance", f * 100.0),
                points: self
                    .points
                    .iter()
                    .filter(|p| p.fraction == f)
                    .map(|p| (p.images as f64, p.mean_modes, 2.0 * p.sd_modes))
                    .collect(),
            })
            .collect()
    }
}
