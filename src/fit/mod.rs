//! Fitting the model to an image, and tracking a video from a few labelled frames.
//!
//! [`Fitter`] finds the pose and shape parameters that best explain an image (project-out
//! inverse compositional, coarse to fine, `ic`), then `c` by projecting the image at the
//! fitted landmarks. Starting points come from [`init`]: a shape (the previous frame, a
//! user's `.pts`), a bounding box, or an automatic search. [`track`] fits every frame of a
//! video and writes a corpus; [`bootstrap`] trains, tracks and retrains from a few labelled
//! frames (`eval::fit` measures fitting error from perturbed true landmarks).
//!
//! Why project-out (measured with `eval fit`, built-in talker, 20 sentences, 6,000-pixel
//! model, P = 0.05, 326 test frames, 9 starts, no retries, no blur): project-out 1.23 px mean,
//! 4 diverged, 27 ms; combined-model Gauss–Newton 1.45 px, 2 diverged, 46 ms; combined then
//! project-out 1.43 px, 3 diverged, 65 ms. A third pyramid level made every variant worse
//! (brows on the mesh edge drift at quarter size).
//!
//! Why the blurred coarse level: on the sharp synthetic face the cost's basin is about 5 px
//! (relative residual 0.08 at the truth, 0.45 at 5 px), and the frames that diverged did so
//! from every one of 13 starts. Blurring the coarse level by 1.5 px took its basin past
//! 12 px. With 13 ranked starts and up to 3 retries on a failed residual: 0.30 px mean,
//! 0.25 px median, 0 of 326 diverged (seed 1); without the blur 0.88 px and 2 diverged. A
//! 2,000-pixel model with 20 shape and 35 texture modes fits in about 8 ms on one core
//! (`cargo bench --bench fit`, 48 ms before).
//!
//! What real video changed (carphone, a 50-pixel face in a moving car, `tests/real_face.rs`):
//! - The blur is done on the samples inside the mesh (normalised convolution), not on the
//!   image over the model's mean frame: the background around a real face moves, and
//!   blurring it into the face pulled the coarse level 2.7 px off the truth.
//! - It shrinks with the face below [`FULL_BLUR_FACE_PX`] at that level: at half size the
//!   clip's face is 25 pixels, and a full blur left too few independent samples.
//! - The mesh's outermost image pixel is left out of the fit and the next one weighed in
//!   gradually (`ic::edge_weights`): those samples mix the face with what is behind it, and
//!   the fitted scale followed them (1.9% too large at one reference size).
//! - The shape prior is weighed against the texture noise the model leaves unexplained (not
//!   the template's contrast), counted once per image pixel, so a model that explains little
//!   or samples densely leans on the prior more.
//! - A fit that fails its quality test is retried from starts spread three times as widely,
//!   then with the combined model; the one that explains the image best is kept.
//!
//! - A model frame denser than the image (a small face: the default gives it three pixels
//!   for each of its own) is fitted on a regular subset of its pixels, about one an image
//!   pixel ([`FitOptions::grid_density`]): the same fit at a third of the cost.
//!
//! With the defaults (a 5,884-pixel model, fitted on one pixel in three) carphone `b` fits at
//! 0.992 px mean, 0 of 36 diverged, about 7 ms a fit (a 6,000-pixel frame fitted on every
//! pixel: 25.4 px, 10 diverged; face-sized, 1,962 pixels: 1.046 px); 1,000 to 8,000 pixels:
//! 1.000–1.036 px, none diverged, 3.6–6.9 ms. The built-in talker's 7-mode model: 0.301 px
//! (0.296 before), 0 of 613 diverged.
pub mod bootstrap;
pub(crate) mod ic;
pub mod init;
pub mod pyramid;
pub mod refine;
pub mod track;

use crate::geometry::{Pose, Shape, N_LANDMARKS};
use crate::model::params::FrameParams;
use crate::model::AppearanceModel;
use image::RgbImage;
use nalgebra::DVector;

/// Errors of fitting and tracking; each names the input and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A shape has another number of landmarks than the model.
    #[error("{source_name}: {got} landmarks, the model has {expected}")]
    PointCount {
        /// What the shape is (a file name, or a description such as "starting shape").
        source_name: String,
        /// Landmarks of the shape.
        got: usize,
        /// Landmarks of the model.
        expected: usize,
    },
    /// The image is smaller than 16×16 pixels.
    #[error("{source_name}: image is {got_w}x{got_h}, expected at least 16x16")]
    ImageTooSmall {
        /// What the shape is (a file name, or a description such as "starting shape").
        source_name: String,
        /// The image's width in pixels.
        got_w: u32,
        /// The image's height in pixels.
        got_h: u32,
    },
    /// A starting box is not inside the image.
    #[error("bounding box {x},{y},{w},{h} is not inside the {width}x{height} image")]
    BoxOutside {
        /// The box's left edge, pixels.
        x: f64,
        /// The box's top edge, pixels.
        y: f64,
        /// The box's width, pixels.
        w: f64,
        /// The box's height, pixels.
        h: f64,
        /// The image's width, pixels.
        width: u32,
        /// The image's height, pixels.
        height: u32,
    },
    /// A setting or an argument is out of range (the text says which).
    #[error("{0}")]
    Invalid(String),
    /// An input file or folder is not usable (the text says why).
    #[error("{path}: {message}")]
    Input {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// Fitting frame `frame` of a video failed; the source says why.
    #[error("frame {frame}")]
    Frame {
        /// The frame, counted from 0.
        frame: usize,
        /// The error underneath.
        #[source]
        source: Box<FitError>,
    },
    /// A landmark file could not be read.
    #[error(transparent)]
    Pts(#[from] crate::geometry::pts::PtsError),
    /// The model could not be trained or loaded.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A frame or sound file could not be read or written.
    #[error(transparent)]
    Media(#[from] crate::media::MediaError),
    /// A file or folder could not be read or written.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
}

/// The fitting algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Project-out inverse compositional on the shape sub-model (texture projected out).
    ProjectOut,
    /// Gauss–Newton on pose and the combined parameters `c` with a fixed Jacobian.
    Combined,
    /// Combined coarse to fine, then project-out at the finest level.
    CombinedThenProjectOut,
}

impl Method {
    /// Parses `project-out`, `combined` or `combined+po`.
    pub fn parse(s: &str) -> Result<Method, FitError> {
        match s {
            "project-out" | "po" => Ok(Method::ProjectOut),
            "combined" => Ok(Method::Combined),
            "combined+po" => Ok(Method::CombinedThenProjectOut),
            _ => Err(FitError::Invalid(format!(
                "unknown fitting method {s:?} (expected project-out, combined or combined+po)"
            ))),
        }
    }
}

/// Face size (pixels across, at a pyramid level) from which a coarse level gets the whole
/// [`FitOptions::smooth_px`]; smaller faces get proportionally less.
pub const FULL_BLUR_FACE_PX: f64 = 64.0;

/// Settings of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Pyramid levels (1 = full resolution only).
    pub levels: usize,
    /// Iterations at most at level `l` (0 = finest): `iterations[l]`, the last value repeating
    /// for deeper levels.
    pub iterations: Vec<usize>,
    /// Stop a level (converged) when the mean landmark step falls below this
    /// (full-resolution px).
    pub tolerance_px: f64,
    /// Shape parameters are kept within ± this many standard deviations.
    pub limit_sd: f64,
    /// A fit whose relative residual exceeds this fails its quality test.
    pub max_residual: f64,
    /// Weight κ of the Gaussian shape prior, in units of the texture noise the model leaves
    /// unexplained (see `ic::Level::new`); 0 turns it off.
    pub prior_weight: f64,
    /// The fitting algorithm.
    pub method: Method,
    /// Starting points tried at the coarsest level around the given one (1 = just it): the
    /// start shifted by ±`start_spread` of the face size and scaled by 1 ± `start_spread`;
    /// the one with the smallest residual after a few iterations goes on.
    pub starts: usize,
    /// Relative spread of the starting points: shifts of ± this fraction of the face size,
    /// scales of 1 ± it.
    pub start_spread: f64,
    /// When a fit fails its quality test, the next best starting points are tried, up to
    /// this many fits in all; the one with the smallest residual is kept.
    pub retries: usize,
    /// Deviation (pixels of that level's image) of the Gaussian blur at every level but the
    /// finest; the model's textures there are blurred to match. Widens the basin of
    /// convergence of the coarse levels; 0 turns it off.
    pub smooth_px: f64,
    /// When a project-out fit still fails its quality test after the retries, fit again
    /// with the combined model and keep whichever explains the image better.
    pub fallback: bool,
    /// Most reference-grid samples the fit takes per image pixel, each way, at the model's
    /// mean pose. A model frame denser than this (by default a small face gets three pixels
    /// for each of its own, for a finer texture model) is fitted on one in 2, 3 or 4 of its
    /// pixels at the finest level (a regular lattice, the model's own values) and on a
    /// grid as much sparser at the coarse levels, so a fit costs about the same whatever
    /// `--pixels` the model has (carphone: 3.6–6.9 ms from 1,000 to 8,000 pixels; 4,000
    /// took 13.5 ms on every pixel, 6.4 ms on one in two, at 1.010 and 1.011 px).
    /// `f64::INFINITY` fits every pixel.
    pub grid_density: f64,
}

impl Default for FitOptions {
    /// Two levels, up to 30 iterations each, 0.01 px tolerance, ±3 sd, coarse level blurred
    /// by 1.5 px.
    fn default() -> Self {
        FitOptions {
            levels: 2,
            iterations: vec![30, 30],
            tolerance_px: 0.01,
            limit_sd: 3.0,
            max_residual: 0.5,
            prior_weight: 14.0,
            method: Method::ProjectOut,
            starts: 13,
            start_spread: 0.06,
            retries: 3,
            smooth_px: 1.5,
            fallback: true,
            grid_density: 1.0,
        }
    }
}

/// The outcome of one fit.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Fitted landmarks, image pixels.
    pub shape: Shape,
    /// `(pose, c)` of the image at the fitted landmarks.
    pub params: FrameParams,
    /// Iterations used over all levels.
    pub iterations: usize,
    /// Whether the finest level's step fell below the tolerance (reported; not part of the
    /// quality test: a fit that settles within a few hundredths of a pixel and keeps
    /// moving by that much is a good fit, and its residual says so).
    pub converged: bool,
    /// RMS residual with texture, brightness and contrast projected out, relative to the
    /// template's deviation.
    pub residual: f64,
    /// The project-out fit failed its quality test and the combined-model fit, which
    /// explained the image better, was kept ([`FitOptions::fallback`]).
    pub fell_back: bool,
}

impl FitResult {
    /// The fit passed its quality test: a finite residual under
    /// [`FitOptions::max_residual`]. On the built-in talker good fits (under 1 px) have
    /// 0.06–0.34 and fits a few pixels off 0.45 and more.
    pub fn ok(&self, opts: &FitOptions) -> bool {
        self.residual.is_finite() && self.residual <= opts.max_residual
    }
}

/// A model prepared for fitting: one precomputed `ic::Level` per pyramid level.
#[derive(Clone, Debug)]
pub struct Fitter<'m> {
    model: &'m AppearanceModel,
    levels: Vec<ic::Level>,
    opts: FitOptions,
    limits: Vec<f64>,
}

/// Checks that `shape` has the model's landmark count; `source_name` names it in the error.
pub fn check_points(shape: &Shape, source_name: &str) -> Result<(), FitError> {
    if shape.len() != N_LANDMARKS {
        return Err(FitError::PointCount {
            source_name: source_name.into(),
            got: shape.len(),
            expected: N_LANDMARKS,
        });
    }
    Ok(())
}

impl<'m> Fitter<'m> {
    /// Precomputes the pyramid levels of `model` (about a second per level at 6,000 pixels).
    pub fn new(model: &'m AppearanceModel, opts: FitOptions) -> Result<Self, FitError> {
        if opts.levels == 0 || opts.levels > 5 {
            return Err(FitError::Invalid(format!(
                "invalid pyramid levels {} (expected 1 to 5)",
                opts.levels
            )));
        }
        if opts.iterations.is_empty() || !(opts.tolerance_px > 0.0) || !(opts.limit_sd > 0.0) {
            return Err(FitError::Invalid(
                "fit options need iterations, a positive tolerance and a positive limit".into(),
            ));
        }
        if opts.grid_density.is_nan() || opts.grid_density <= 0.0 {
            return Err(FitError::Invalid(format!(
                "invalid grid density {} (expected samples an image pixel above 0)",
                opts.grid_density
            )));
        }
        // Image pixels per reference-grid pixel at the model's mean pose (the same at every
        // level): turns the image blur into the model textures' blur.
        let ratio = model.mean_pose().scale / model.reference_frame().to_grid.scale;
        // The coarse levels' blur, scaled down where the face there is smaller than
        // `FULL_BLUR_FACE_PX`: on a small face a full blur leaves too few independent samples
        // for the modes the fit solves for (carphone's 50-pixel face at half size: fits from
        // the true landmarks ran off the face).
        let (x0, y0, x1, y1) = model.mean_shape().bounds();
        let face_px = 0.5 * ((x1 - x0) + (y1 - y0)) * model.mean_pose().scale;
        let blur_px: Vec<f64> = (0..opts.levels)
            .map(|l| {
                let face_here = face_px * pyramid::level_scale(l);
                let k = (face_here / FULL_BLUR_FACE_PX).clamp(0.0, 1.0);
                if l == 0 {
                    0.0
                } else {
                    opts.smooth_px.max(0.0) * k
                }
            })
            .collect();
        // The fit keeps one in `stride` of a frame denser than `grid_density`, but never
        // fewer samples than the smallest default frame has (a tiny face needs them all to
        // pin down its modes); its cells, and so its blur's, are that much larger.
        let most = (model.reference_frame().n_pixels() / crate::model::MIN_DEFAULT_PIXELS).max(1);
        let stride = ic::lattice_stride(1.0 / (opts.grid_density * ratio)).min(most);
        let cell_px = ratio.max(1e-9) * (stride as f64).sqrt();
        let levels = (0..opts.levels)
            .map(|l| ic::Level::new(model, l, opts.prior_weight, blur_px[l] / cell_px, stride))
            .collect();
        let limits = model
            .shape_model()
            .pca
            .variances
            .iter()
            .map(|v| opts.limit_sd * v.max(0.0).sqrt())
            .collect();
        Ok(Fitter {
            model,
            levels,
            opts,
            limits,
        })
    }

    /// The image pyramid this fitter works on: halvings (the coarse levels' smoothing,
    /// [`FitOptions::smooth_px`], is done on the samples, inside the mesh).
    pub fn pyramid(&self, image: &RgbImage) -> Vec<RgbImage> {
        pyramid::build(image, self.levels.len())
    }

    /// The model being fitted.
    pub fn model(&self) -> &AppearanceModel {
        self.model
    }

    /// The fitter's settings.
    pub fn options(&self) -> &FitOptions {
        &self.opts
    }

    /// The nearest shape the shape model allows (pose by Procrustes, parameters clamped).
    pub(crate) fn constrain(&self, shape: &Shape) -> (Pose, Shape) {
        let (pose, _, s) = self.constrain_params(shape);
        (pose, s)
    }

    /// [`constrain`](Self::constrain) with the shape parameters.
    fn constrain_params(&self, shape: &Shape) -> (Pose, DVector<f64>, Shape) {
        let sm = self.model.shape_model();
        let (pose, mut b) = sm.pose_and_params(shape);
        for (v, &l) in b.iter_mut().zip(&self.limits) {
            *v = v.clamp(-l, l);
        }
        let s = sm.shape(&b).transformed(&pose);
        (pose, b, s)
    }

    /// Iterates level `level` from `shape` (full-resolution px); returns the shape, the
    /// iterations used and whether the step fell below the tolerance.
    pub(crate) fn run_level(
        &self,
        image: &RgbImage,
        level: usize,
        shape: Shape,
        max_iter: usize,
    ) -> (Shape, usize, bool) {
        let lv = &self.levels[level];
        let mut buf = Vec::new();
        let (_, mut b, mut cur) = self.constrain_params(&shape);
        for it in 0..max_iter {
            let at = pyramid::to_level(&cur, level);
            let moved = pyramid::from_level(&lv.step(image, &at, &b, &mut buf), level);
            let (_, nb, next) = self.constrain_params(&moved);
            b = nb;
            if next
                .points
                .iter()
                .any(|p| !p.x.is_finite() || !p.y.is_finite())
            {
                return (cur, it + 1, false);
            }
            let step = next.mean_distance(&cur);
            cur = next;
            if step < self.opts.tolerance_px {
                return (cur, it + 1, true);
            }
        }
        (cur, max_iter, false)
    }

    /// Combined-model iterations at level `level` from `(pose, c)`; returns the new state,
    /// the iterations used and whether the step fell below the tolerance.
    pub(crate) fn run_level_combined(
        &self,
        image: &RgbImage,
        level: usize,
        mut pose: Pose,
        mut c: DVector<f64>,
        max_iter: usize,
    ) -> (Pose, DVector<f64>, usize, bool) {
        let lv = &self.levels[level];
        let sd = self.model.mode_sd();
        let lim = self.opts.limit_sd;
        let mut buf = Vec::new();
        let mut cur = self.model.shape_of(&c, &pose);
        for it in 0..max_iter {
            let at = pyramid::to_level(&cur, level);
            let (moved, dc) = lv.combined_step(image, &at, &c, &mut buf);
            let moved = pyramid::from_level(&moved, level);
            let mut nc = &c + dc;
            for (v, s) in nc.iter_mut().zip(sd) {
                *v = v.clamp(-lim * s, lim * s);
            }
            let reference = self.model.shape_of(&nc, &Pose::IDENTITY);
            let np = crate::geometry::procrustes::similarity_fit(&reference, &moved);
            let next = reference.transformed(&np);
            if !np.scale.is_finite()
                || np.scale <= 0.0
                || next
                    .points
                    .iter()
                    .any(|p| !p.x.is_finite() || !p.y.is_finite())
            {
                return (pose, c, it + 1, false);
            }
            let step = next.mean_distance(&cur);
            pose = np;
            c = nc;
            cur = next;
            if step < self.opts.tolerance_px {
                return (pose, c, it + 1, true);
            }
        }
        (pose, c, max_iter, false)
    }

    /// The `starts` starting points around `shape` after 8 project-out iterations at level
    /// `level`, best (smallest residual) first.
    fn ranked_starts(
        &self,
        image: &RgbImage,
        level: usize,
        shape: &Shape,
        sp: f64,
        iterations: &mut usize,
    ) -> Vec<Shape> {
        let b = init::BBox::of(shape);
        let d = sp * 0.5 * (b.w + b.h);
        let c = shape.centroid();
        let offsets = [
            (0.0, 0.0, 1.0, 0.0),
            (d, 0.0, 1.0, 0.0),
            (-d, 0.0, 1.0, 0.0),
            (0.0, d, 1.0, 0.0),
            (0.0, -d, 1.0, 0.0),
            (0.0, 0.0, 1.0 + sp, 0.0),
            (0.0, 0.0, 1.0 - sp, 0.0),
            (d, d, 1.0, 0.0),
            (-d, -d, 1.0, 0.0),
            (d, -d, 1.0, 0.0),
            (-d, d, 1.0, 0.0),
            (0.0, 0.0, 1.0, 1.5 * sp),
            (0.0, 0.0, 1.0, -1.5 * sp),
        ];
        let mut all: Vec<(f64, Shape)> = Vec::new();
        for &(dx, dy, s, r) in offsets.iter().take(self.opts.starts) {
            let (a, bb) = (s * r.cos(), s * r.sin());
            let pose = Pose::from_ab(
                a,
                bb,
                c.x - (a * c.x - bb * c.y) + dx,
                c.y - (bb * c.x + a * c.y) + dy,
            );
            let (fitted, it, _) = self.run_level(image, level, shape.transformed(&pose), 8);
            *iterations += it;
            let res = self.levels[level].residual(image, &pyramid::to_level(&fitted, level));
            if res.is_finite() {
                all.push((res, fitted));
            }
        }
        all.sort_by(|x, y| x.0.total_cmp(&y.0));
        if all.is_empty() {
            all.push((0.0, shape.clone()));
        }
        all.into_iter().map(|x| x.1).collect()
    }

    /// Fits from `init` (full-resolution px; the model's 68 landmarks), coarse to fine.
    pub fn fit(&self, image: &RgbImage, init: &Shape) -> Result<FitResult, FitError> {
        check_points(init, "starting shape")?;
        let pyr = self.pyramid(image);
        self.fit_pyramid(&pyr, init, 0)
    }

    /// [`fit`](Self::fit) on a pyramid from [`pyramid`](Self::pyramid), finishing at level
    /// `finest`.
    pub(crate) fn fit_pyramid(
        &self,
        pyr: &[RgbImage],
        init: &Shape,
        finest: usize,
    ) -> Result<FitResult, FitError> {
        let img = &pyr[0];
        if img.width() < pyramid::MIN_SIDE_PX || img.height() < pyramid::MIN_SIDE_PX {
            return Err(FitError::ImageTooSmall {
                source_name: "image".into(),
                got_w: img.width(),
                got_h: img.height(),
            });
        }
        let top = pyr.len().min(self.levels.len()) - 1;
        let fl = finest.min(top);
        let (_, start) = self.constrain(init);
        let mut iterations = 0;
        let candidates = if self.opts.starts > 1 {
            self.ranked_starts(
                &pyr[top],
                top,
                &start,
                self.opts.start_spread,
                &mut iterations,
            )
        } else {
            vec![start.clone()]
        };
        let first = candidates[0].clone();
        let mut best = self.best_of(pyr, candidates, fl, top, &mut iterations)?;
        if !self.opts.fallback || best.ok(&self.opts) {
            return Ok(best);
        }
        let mut total = best.iterations;
        // Divergence recovery, first: starts spread three times as widely.
        if self.opts.starts > 1 {
            let wide = self.ranked_starts(
                &pyr[top],
                top,
                &start,
                3.0 * self.opts.start_spread,
                &mut iterations,
            );
            let r = self.best_of(pyr, wide, fl, top, &mut iterations)?;
            total += r.iterations;
            if r.residual < best.residual {
                best = FitResult {
                    fell_back: true,
                    ..r
                };
            }
            if best.ok(&self.opts) {
                best.iterations = total;
                return Ok(best);
            }
        }
        // Then the simultaneous (combined-model) fit from the best start, kept if it explains
        // the image better by the same measure.
        if self.opts.method == Method::ProjectOut {
            let mut alt = self.fit_from_with(pyr, first, fl, top, Method::Combined)?;
            alt.residual = self.levels[fl].residual(&pyr[fl], &pyramid::to_level(&alt.shape, fl));
            total += alt.iterations;
            if alt.residual < best.residual {
                alt.fell_back = true;
                best = alt;
            }
        }
        best.iterations = total;
        Ok(best)
    }

    /// Fits from the candidates in turn (at most [`FitOptions::retries`]) until one passes
    /// the quality test; the one with the smallest residual. `iterations` (spent ranking them)
    /// is added to the first.
    fn best_of(
        &self,
        pyr: &[RgbImage],
        candidates: Vec<Shape>,
        fl: usize,
        top: usize,
        iterations: &mut usize,
    ) -> Result<FitResult, FitError> {
        let mut best: Option<FitResult> = None;
        let mut spent = 0;
        for cand in candidates.into_iter().take(self.opts.retries.max(1)) {
            let r = self.fit_from(pyr, cand, fl, top)?;
            spent += r.iterations;
            let done = r.ok(&self.opts);
            if best.as_ref().is_none_or(|b| r.residual < b.residual) {
                best = Some(r);
            }
            if done {
                break;
            }
        }
        let mut best = best.expect("at least one candidate");
        best.iterations = spent + std::mem::take(iterations);
        Ok(best)
    }

    /// One coarse-to-fine fit from `shape` (levels `top` down to `fl`).
    fn fit_from(
        &self,
        pyr: &[RgbImage],
        shape: Shape,
        fl: usize,
        top: usize,
    ) -> Result<FitResult, FitError> {
        self.fit_from_with(pyr, shape, fl, top, self.opts.method)
    }

    /// [`fit_from`](Self::fit_from) with another method than the options'.
    fn fit_from_with(
        &self,
        pyr: &[RgbImage],
        mut shape: Shape,
        fl: usize,
        top: usize,
        method: Method,
    ) -> Result<FitResult, FitError> {
        let img = &pyr[0];
        let mut iterations = 0;
        let mut converged = false;
        let iters = |l: usize| self.opts.iterations[l.min(self.opts.iterations.len() - 1)];
        let residual;
        let params;
        match method {
            Method::ProjectOut => {
                for l in (fl..=top).rev() {
                    let (s, it, conv) = self.run_level(&pyr[l], l, shape, iters(l));
                    shape = s;
                    iterations += it;
                    converged = conv;
                }
                residual = self.levels[fl].residual(&pyr[fl], &pyramid::to_level(&shape, fl));
                params = self.model.project(img, &shape);
            }
            Method::Combined | Method::CombinedThenProjectOut => {
                let start = self.model.project(img, &shape);
                let (mut pose, mut c) = (start.pose, start.c);
                let sd = self.model.mode_sd();
                for (v, s) in c.iter_mut().zip(sd) {
                    *v = v.clamp(-self.opts.limit_sd * s, self.opts.limit_sd * s);
                }
                for l in (fl..=top).rev() {
                    let (p, nc, it, conv) = self.run_level_combined(&pyr[l], l, pose, c, iters(l));
                    pose = p;
                    c = nc;
                    iterations += it;
                    converged = conv;
                }
                shape = self.model.shape_of(&c, &pose);
                if method == Method::CombinedThenProjectOut {
                    let (s, it, conv) = self.run_level(&pyr[fl], fl, shape, iters(fl));
                    shape = s;
                    iterations += it;
                    converged = conv;
                    params = self.model.project(img, &shape);
                    residual = self.levels[fl].residual(&pyr[fl], &pyramid::to_level(&shape, fl));
                } else {
                    residual = self.levels[fl].combined_residual(
                        &pyr[fl],
                        &pyramid::to_level(&shape, fl),
                        &c,
                    );
                    params = FrameParams { pose, c };
                }
            }
        }
        Ok(FitResult {
            shape,
            params,
            iterations,
            converged,
            residual,
            fell_back: false,
        })
    }

    /// The relative residual of `shape` (full-resolution px) at pyramid level `level`.
    pub(crate) fn residual_at(&self, pyr: &[RgbImage], shape: &Shape, level: usize) -> f64 {
        let l = level.min(pyr.len() - 1).min(self.levels.len() - 1);
        self.levels[l].residual(&pyr[l], &pyramid::to_level(shape, l))
    }
}
