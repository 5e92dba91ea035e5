//! The public appearance model: training from a [`TrainingSet`], projection of a frame to `(pose, c)`,
//! synthesis and rendering of `(pose, c)`, truncation, and its section of the model file.

use super::combined::CombinedModel;
use super::params::{FrameParams, Params};
use super::pca::PcaError;
use super::shape_model::ShapeModel;
use super::texture_model::TextureModel;
use super::training::{TrainingSentence, TrainingSet};
use crate::container::{ByteReader, ByteWriter, Container, DecodeError, FileError};
use crate::geometry::procrustes::{self, pose_for};
use crate::geometry::triangulation::triangulate;
use crate::geometry::warp::ReferenceFrame;
use crate::geometry::{Pose, Shape, N_LANDMARKS};
use crate::render::Synthesiser;
use image::RgbImage;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rayon::prelude::*;
use std::path::Path;

/// The container section holding the appearance model.
pub(crate) const SECTION: &[u8; 4] = b"AAM1";
/// Version of the layout inside [`SECTION`].
const SECTION_VERSION: u32 = 1;

/// The slowest frame rate a model file may hold (frames a second); slower is no video.
pub const MIN_FRAME_RATE: f64 = 0.1;
/// The fastest frame rate a model file may hold (frames a second).
pub const MAX_FRAME_RATE: f64 = 1000.0;

/// Training options. `variance` truncates the combined model (unless `modes` is given);
/// `variance >= 1` also keeps every mode of every sub-model.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainOptions {
    /// Keep exactly this many combined modes (at most the number available).
    pub modes: Option<usize>,
    /// Fraction of the combined variance to keep when `modes` is `None`.
    pub variance: f64,
    /// Fraction of variance each sub-model (shape, texture) keeps.
    pub sub_variance: f64,
    /// Keep exactly this many shape modes (at most the number of non-zero variance),
    /// instead of those `sub_variance` asks for.
    pub shape_modes: Option<usize>,
    /// Keep exactly this many texture modes (at most the number of non-zero variance),
    /// instead of those `sub_variance` asks for.
    pub texture_modes: Option<usize>,
    /// Reference-frame pixels (the texture has three values a pixel); `None` sizes the frame
    /// from the training faces ([`default_pixels`]).
    pub pixels: Option<usize>,
    /// Train on at most this many frames, drawn at random (with `seed`) from the train split.
    pub max_images: Option<usize>,
    /// Seed of the draw of `max_images`.
    pub seed: u64,
    /// Photometric normalisation of the textures before their PCA.
    pub normalise_light: bool,
}

impl Default for TrainOptions {
    /// 98% combined variance: on the test corpora the last 2% is mostly landmark and sampling
    /// noise (the paper's Figure 5 finds perceived quality saturating near the top of the
    /// variance range), and it keeps t small for the codec. 95% per sub-model as in the paper;
    /// the reference frame three pixels for each the training faces cover, at most 6,000
    /// (18,000 RGB values, the paper's; see [`default_pixels`]).
    fn default() -> Self {
        TrainOptions {
            modes: None,
            variance: 0.98,
            sub_variance: 0.95,
            shape_modes: None,
            texture_modes: None,
            pixels: None,
            max_images: None,
            seed: 0,
            normalise_light: false,
        }
    }
}

/// Most reference-frame pixels the default frame gets: the paper's 6,000.
pub const MAX_DEFAULT_PIXELS: usize = 6000;
/// Fewest reference-frame pixels the default frame gets.
pub const MIN_DEFAULT_PIXELS: usize = 500;
/// Reference-frame pixels the default frame gives each image pixel of the training faces.
pub const FACE_OVERSAMPLING: f64 = 3.0;
/// The least oversampling the default frame takes where [`MAX_DEFAULT_PIXELS`] caps it;
/// below it the frame is face-sized. A carphone face scaled up 1.5 times (4,414 pixels)
/// at 6,000 fitted 38% slower, 2% less accurately, and reconstructed 0.03 dB worse.
pub const MIN_FACE_OVERSAMPLING: f64 = 1.5;

/// The default reference-frame size: [`FACE_OVERSAMPLING`] times the mesh's area at the
/// faces' mean scale (about 1.7 samples an image pixel each way), within 500 to 6,000
/// pixels, or the face's own area where the cap would leave less than
/// [`MIN_FACE_OVERSAMPLING`]. Sampled once an image pixel, bilinear interpolation blurs a
/// texture by up to half a pixel, differently at each frame's sub-pixel offset; three
/// samples a pixel keep that detail. On carphone (a 1,960-pixel face) the held-out faces' texture reconstruction gains
/// 0.1–0.2 dB and passes menpofit's at every mode count (`eval reconstruction`). The fitter
/// samples a frame this dense at the image's own density
/// ([`FitOptions::grid_density`](crate::fit::FitOptions::grid_density)), so a fit costs
/// what a face-sized frame's does.
pub fn default_pixels(mean: &Shape, mean_scale: f64) -> usize {
    let probe = ReferenceFrame::new(mean, triangulate(mean), MAX_DEFAULT_PIXELS);
    let image_px_per_cell = mean_scale / probe.to_grid.scale.max(1e-12);
    let face_px = probe.n_pixels() as f64 * image_px_per_cell * image_px_per_cell;
    if !face_px.is_finite() {
        return MAX_DEFAULT_PIXELS;
    }
    let most = MAX_DEFAULT_PIXELS as f64;
    let px = if FACE_OVERSAMPLING * face_px <= most {
        FACE_OVERSAMPLING * face_px
    } else if MIN_FACE_OVERSAMPLING * face_px <= most {
        most
    } else {
        // The cap leaves too little oversampling for the fitter to thin (it would fit every
        // pixel, up to 1.5 times the face's, for no measurable gain): the face's own size.
        face_px
    };
    (px.round() as usize).clamp(MIN_DEFAULT_PIXELS, MAX_DEFAULT_PIXELS)
}

/// Errors training, loading or saving a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The training set could not read a sentence.
    #[error(transparent)]
    Data(super::training::DataError),
    /// The model file could not be read or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The model's section is truncated or malformed.
    #[error("{path}")]
    Decode {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: DecodeError,
    },
    /// The model's section decodes but is inconsistent (the text says how).
    #[error("{path}: {message}")]
    Invalid {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// A frame to train on or to project does not fit (the text says why).
    #[error("sentence {sentence:?}, frame {frame}: {message}")]
    BadFrame {
        /// The sentence's id.
        sentence: String,
        /// The frame, counted from 0.
        frame: usize,
        /// What is wrong, in words.
        message: String,
    },
    /// A sentence has another number of landmark sets than frames.
    #[error("sentence {sentence:?}: {frames} frames but {shapes} landmark sets")]
    FrameCount {
        /// The sentence's id.
        sentence: String,
        /// Frames of the sentence.
        frames: usize,
        /// Landmark sets of the sentence.
        shapes: usize,
    },
    /// The training set has no frames.
    #[error("the corpus has no training frames (no sentence with split \"train\" and frames)")]
    NoTrainingData,
    /// The training set has fewer than 2 frames.
    #[error("training needs at least 2 frames, the train split has {0}")]
    TooFewFrames(usize),
    /// A training option is out of range.
    #[error("invalid option: {0}")]
    Option(String),
    /// A PCA of the training data failed.
    #[error("PCA failed")]
    Pca(#[from] PcaError),
    /// An input to rendering does not fit the model (the text says how).
    #[error("{0}")]
    BadInput(String),
}

/// What `mouthpiece info` reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ModelInfo {
    /// Modes of the shape model.
    pub shape_modes: usize,
    /// Modes of the texture model.
    pub texture_modes: usize,
    /// Modes of the combined model (t).
    pub combined_modes: usize,
    /// Pixels of the reference frame.
    pub pixels: usize,
    /// Values of a shape-free texture (3 a reference pixel).
    pub texture_values: usize,
    /// Training images.
    pub images: usize,
    /// Share of the shape variance the shape modes keep.
    pub shape_variance_captured: f64,
    /// Share of the texture variance the texture modes keep.
    pub texture_variance_captured: f64,
    /// Share of the combined variance the combined modes keep.
    pub combined_variance_captured: f64,
    /// Cumulative fraction of the combined variance after each mode.
    pub combined_cumulative_variance: Vec<f64>,
    /// The weight r of the shape parameters in the combined model.
    pub shape_weight_r: f64,
    /// Whether the textures were photometrically normalised.
    pub normalise_light: bool,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Frames per second of the training video.
    pub frame_rate: f64,
    /// Width of the reference frame, pixels.
    pub reference_width: usize,
    /// Height of the reference frame, pixels.
    pub reference_height: usize,
    /// Triangles of the mesh.
    pub triangles: usize,
    /// The model's fingerprint, 16 hex digits.
    pub fingerprint: String,
}

/// A combined shape and appearance model with the frame it renders into.
#[derive(Clone, Debug)]
pub struct AppearanceModel {
    frame_rate: f64,
    width: u32,
    height: u32,
    images: usize,
    shape: ShapeModel,
    texture: TextureModel,
    combined: CombinedModel,
    frame: ReferenceFrame,
    background: RgbImage,
    mean_pose: Pose,
    synth: Synthesiser,
    combined_sd: Vec<f64>,
    proj: Projector,
}

/// The projection folded into two matrices:
/// `c = Mₛᵀ (x − x̄) + Mₐᵀ (g − ā) − Qᵀ b̄`, with `Mₛ = r P_s Q_s` and `Mₐ = P_a Q_a`, so
/// projecting a frame costs `t` dot products over the texture instead of `t_a`.
#[derive(Clone, Debug)]
struct Projector {
    shape: DMatrix<f64>,
    texture: DMatrix<f64>,
    offset: DVector<f64>,
}

impl Projector {
    fn new(shape: &ShapeModel, texture: &TextureModel, combined: &CombinedModel) -> Projector {
        let ts = combined.shape_modes;
        let q = &combined.pca.basis;
        let ta = q.nrows() - ts;
        Projector {
            shape: (&shape.pca.basis * q.rows(0, ts)) * combined.r,
            texture: &texture.pca.basis * q.rows(ts, ta),
            offset: -q.tr_mul(&combined.pca.mean),
        }
    }
}

/// The (sentence, frame) pairs to learn from (sentences by their position in `sentences`):
/// every frame but those flagged by a failed fit, or `max_images` of them drawn at random
/// with `seed`.
fn frames_to_use(sentences: &[TrainingSentence], opts: &TrainOptions) -> Vec<(usize, usize)> {
    let mut all = Vec::new();
    for (i, s) in sentences.iter().enumerate() {
        for f in (0..s.n_frames).filter(|f| !s.flagged_frames.contains(f)) {
            all.push((i, f));
        }
    }
    match opts.max_images {
        Some(m) if m < all.len() => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
            let mut pick = rand::seq::index::sample(&mut rng, all.len(), m).into_vec();
            pick.sort_unstable();
            pick.into_iter().map(|k| all[k]).collect()
        }
        _ => all,
    }
}

fn check_shape(shape: &Shape, sentence: &str, frame: usize) -> Result<(), ModelError> {
    if shape.len() != N_LANDMARKS {
        return Err(ModelError::BadFrame {
            sentence: sentence.into(),
            frame,
            message: format!("{} landmarks, expected {N_LANDMARKS}", shape.len()),
        });
    }
    if shape
        .points
        .iter()
        .any(|p| !p.x.is_finite() || !p.y.is_finite())
    {
        return Err(ModelError::BadFrame {
            sentence: sentence.into(),
            frame,
            message: "a landmark is not a finite number".into(),
        });
    }
    Ok(())
}

impl AppearanceModel {
    /// Trains on a training set, such as a corpus's train split (see [`TrainOptions`]).
    pub fn train<D: TrainingSet + ?Sized>(
        data: &D,
        opts: &TrainOptions,
    ) -> Result<Self, ModelError> {
        Self::train_with_progress(data, opts, &|_, _| {})
    }

    /// [`train`](Self::train), calling `progress(done, total)` as frames are sampled.
    pub fn train_with_progress<D: TrainingSet + ?Sized>(
        data: &D,
        opts: &TrainOptions,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Self, ModelError> {
        if !(opts.variance > 0.0) || !(opts.sub_variance > 0.0) {
            return Err(ModelError::Option(format!(
                "variance fractions must be in (0, 1], got {} and {}",
                opts.variance, opts.sub_variance
            )));
        }
        if opts.modes == Some(0) {
            return Err(ModelError::Option("--modes must be at least 1".into()));
        }
        if opts.shape_modes == Some(0) || opts.texture_modes == Some(0) {
            return Err(ModelError::Option(
                "--shape-modes and --texture-modes must be at least 1".into(),
            ));
        }
        if let Some(p) = opts.pixels.filter(|&p| p < 100) {
            return Err(ModelError::Option(format!(
                "--pixels {p} is too small (at least 100)"
            )));
        }
        let keep_all = opts.variance >= 1.0;
        let sub_variance = if keep_all { 1.0 } else { opts.sub_variance };
        let frame_rate = data.training_frame_rate();
        let sentences = data.training_sentences();
        let use_frames = frames_to_use(&sentences, opts);
        if use_frames.is_empty() {
            return Err(ModelError::NoTrainingData);
        }
        if use_frames.len() < 2 {
            return Err(ModelError::TooFewFrames(use_frames.len()));
        }
        let n = use_frames.len();

        // Shapes first: Procrustes fixes the mean and hence the reference frame.
        let mut shapes = Vec::with_capacity(n);
        let mut cur: Option<(usize, Vec<Shape>)> = None;
        for &(s, f) in &use_frames {
            if cur.as_ref().is_none_or(|c| c.0 != s) {
                cur = Some((
                    s,
                    data.training_shapes(sentences[s].index)
                        .map_err(ModelError::Data)?,
                ));
            }
            let id = &sentences[s].id;
            let sh = cur
                .as_ref()
                .unwrap()
                .1
                .get(f)
                .ok_or_else(|| ModelError::BadFrame {
                    sentence: id.clone(),
                    frame: f,
                    message: "no landmarks for this frame".into(),
                })?;
            check_shape(sh, id, f)?;
            shapes.push(sh.clone());
        }
        let gpa = procrustes::align(&shapes);
        let mut shape = ShapeModel::fit(
            &gpa.aligned,
            gpa.mean.clone(),
            if opts.shape_modes.is_some() {
                1.0
            } else {
                sub_variance
            },
        )?;
        if let Some(k) = opts.shape_modes {
            shape.pca = shape.pca.truncated(k);
        }
        let mean = shape.mean();
        let mean_scale = gpa.poses.iter().map(|p| p.scale).sum::<f64>() / n as f64;
        let pixels = opts
            .pixels
            .unwrap_or_else(|| default_pixels(&mean, mean_scale));
        let frame = ReferenceFrame::new(&mean, triangulate(&mean), pixels);

        // Textures and the background, one sentence at a time.
        let d = frame.texture_len();
        let mut textures = DMatrix::<f64>::zeros(d, n);
        let (w, h) = data.training_frame_size();
        // In usize: a u32 product overflows above 37837×37837 pixels.
        let bg_len = (w as usize)
            .checked_mul(h as usize)
            .and_then(|p| p.checked_mul(3))
            .ok_or_else(|| ModelError::BadFrame {
                sentence: String::new(),
                frame: 0,
                message: format!("frame size {w}×{h} is too large"),
            })?;
        let mut bg_sum = vec![0u64; bg_len];
        let mut start = 0;
        while start < n {
            let s = use_frames[start].0;
            let end = start + use_frames[start..].iter().take_while(|x| x.0 == s).count();
            let images = data
                .training_frames(sentences[s].index)
                .map_err(ModelError::Data)?;
            let id = sentences[s].id.clone();
            for &(_, f) in &use_frames[start..end] {
                let img = images.get(f).ok_or_else(|| ModelError::BadFrame {
                    sentence: id.clone(),
                    frame: f,
                    message: "no image for this frame".into(),
                })?;
                if img.dimensions() != (w, h) {
                    return Err(ModelError::BadFrame {
                        sentence: id.clone(),
                        frame: f,
                        message: format!(
                            "image is {}x{}, the corpus says {w}x{h}",
                            img.width(),
                            img.height()
                        ),
                    });
                }
                for (acc, &v) in bg_sum.iter_mut().zip(img.as_raw()) {
                    *acc += v as u64;
                }
            }
            textures.as_mut_slice()[start * d..end * d]
                .par_chunks_mut(d)
                .zip(&use_frames[start..end])
                .zip(&shapes[start..end])
                .for_each(|((col, &(_, f)), sh)| frame.sample(&images[f], sh, col));
            start = end;
            progress(start, n);
        }
        let background = RgbImage::from_raw(
            w,
            h,
            bg_sum
                .iter()
                .map(|&v| ((v as f64 / n as f64).round()) as u8)
                .collect(),
        )
        .expect("background buffer has the frames' size");

        let mut texture = TextureModel::fit(
            &textures,
            if opts.texture_modes.is_some() {
                1.0
            } else {
                sub_variance
            },
            opts.normalise_light,
        )?;
        if let Some(k) = opts.texture_modes {
            texture.pca = texture.pca.truncated(k);
        }
        let mut bs = DMatrix::zeros(shape.pca.n_modes(), n);
        let mut ba = DMatrix::zeros(texture.pca.n_modes(), n);
        for j in 0..n {
            bs.set_column(j, &shape.params(&gpa.aligned[j]));
            ba.set_column(j, &texture.params(textures.column(j).as_slice()));
        }
        drop(textures);
        let r = CombinedModel::weight(shape.pca.total_variance, texture.pca.total_variance);
        let mut combined = CombinedModel::fit(&bs, &ba, r)?;
        let t = match opts.modes {
            Some(m) => m,
            None => combined.pca.modes_for(opts.variance),
        };
        combined.pca = combined.pca.truncated(t);

        let k = 1.0 / n as f64;
        let mean_pose = Pose {
            scale: gpa.poses.iter().map(|p| p.scale).sum::<f64>() * k,
            rotation_rad: gpa.poses.iter().map(|p| p.rotation_rad).sum::<f64>() * k,
            tx_px: gpa.poses.iter().map(|p| p.tx_px).sum::<f64>() * k,
            ty_px: gpa.poses.iter().map(|p| p.ty_px).sum::<f64>() * k,
        };
        Ok(Self::assemble(
            frame_rate, w, h, n, shape, texture, combined, frame, background, mean_pose,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        frame_rate: f64,
        width: u32,
        height: u32,
        images: usize,
        shape: ShapeModel,
        texture: TextureModel,
        combined: CombinedModel,
        frame: ReferenceFrame,
        background: RgbImage,
        mean_pose: Pose,
    ) -> Self {
        let synth = synthesiser(&shape, &texture, &combined);
        let combined_sd = combined.pca.variances.iter().map(|v| v.sqrt()).collect();
        let proj = Projector::new(&shape, &texture, &combined);
        AppearanceModel {
            proj,
            combined_sd,
            frame_rate,
            width,
            height,
            images,
            shape,
            texture,
            combined,
            frame,
            background,
            mean_pose,
            synth,
        }
    }

    /// Number of combined modes t.
    pub fn n_modes(&self) -> usize {
        self.combined.pca.n_modes()
    }

    /// Standard deviation of each `c` over the training set.
    pub fn mode_sd(&self) -> &[f64] {
        &self.combined_sd
    }

    /// The model with only its first `t` combined modes (t larger than available keeps all).
    pub fn truncated(&self, t: usize) -> Self {
        let mut combined = self.combined.clone();
        combined.pca = combined.pca.truncated(t);
        Self::assemble(
            self.frame_rate,
            self.width,
            self.height,
            self.images,
            self.shape.clone(),
            self.texture.clone(),
            combined,
            self.frame.clone(),
            self.background.clone(),
            self.mean_pose,
        )
    }

    /// `(pose, c)` of an image with known landmarks (image pixels). `shape` must have the
    /// model's 68 landmarks (a shorter one panics: [`project_sequence`](Self::project_sequence)
    /// checks).
    pub fn project(&self, image: &RgbImage, shape: &Shape) -> FrameParams {
        let pose = pose_for(&self.shape.reference, shape);
        let mut x = shape.transformed(&pose.inverse()).to_vector();
        x -= &self.shape.pca.mean;
        let mut g = DVector::zeros(self.frame.texture_len());
        self.frame.sample(image, shape, g.as_mut_slice());
        self.texture.normalise(g.as_mut_slice());
        g -= &self.texture.pca.mean;
        let mut c = self.proj.shape.tr_mul(&x);
        c += self.proj.texture.tr_mul(&g);
        c += &self.proj.offset;
        FrameParams { pose, c }
    }

    /// `(pose, c)` of every frame of a sentence (frames in parallel), after checking that
    /// there is one landmark set a frame, that every image has the model's size and that every
    /// shape has the model's 68 landmarks. `sentence` names the result and the errors
    /// ([`ModelError::FrameCount`], [`ModelError::BadFrame`]).
    pub fn project_sequence(
        &self,
        sentence: &str,
        frames: &[RgbImage],
        shapes: &[Shape],
    ) -> Result<Params, ModelError> {
        if frames.len() != shapes.len() {
            return Err(ModelError::FrameCount {
                sentence: sentence.into(),
                frames: frames.len(),
                shapes: shapes.len(),
            });
        }
        for (k, (f, sh)) in frames.iter().zip(shapes).enumerate() {
            let bad = |message: String| ModelError::BadFrame {
                sentence: sentence.into(),
                frame: k,
                message,
            };
            if f.dimensions() != (self.width, self.height) {
                return Err(bad(format!(
                    "image is {}x{}, the model was trained on {}x{}",
                    f.width(),
                    f.height(),
                    self.width,
                    self.height
                )));
            }
            if sh.len() != N_LANDMARKS {
                return Err(bad(format!(
                    "{} landmarks, expected {N_LANDMARKS}",
                    sh.len()
                )));
            }
        }
        let projected: Vec<FrameParams> = frames
            .par_iter()
            .zip(shapes)
            .map(|(f, sh)| self.project(f, sh))
            .collect();
        if let Some(k) = projected.iter().position(|p| !p.is_finite()) {
            return Err(ModelError::BadFrame {
                sentence: sentence.into(),
                frame: k,
                message: "its projection is not finite (degenerate landmarks: all points \
                          together, or coordinates far outside the image?)"
                    .into(),
            });
        }
        Ok(Params {
            sentence: sentence.to_string(),
            frames: projected,
        })
    }

    /// Number of texture modes (the texture sub-model's, before combining).
    pub fn n_texture_modes(&self) -> usize {
        self.texture.pca.n_modes()
    }

    /// A shape-free `texture` (from [`sample_texture`](Self::sample_texture)) reconstructed
    /// by the texture model alone from its first `n` modes, RGB 0–255 over the reference
    /// pixels: what a toolkit that keeps shape and appearance apart (menpofit's HolisticAAM)
    /// reconstructs, for comparing with one at equal appearance modes. A light-normalised
    /// model puts back the frame's own level and gain, two numbers beyond the `n` modes.
    pub fn texture_reconstruction(&self, texture: &[f64], n: usize) -> Vec<f32> {
        self.texture
            .reconstruct(texture, n)
            .iter()
            .map(|&v| v as f32)
            .collect()
    }

    /// Landmarks in image pixels for `(c, pose)`.
    pub fn shape_of(&self, c: &DVector<f64>, pose: &Pose) -> Shape {
        self.synth.shape_px(c, pose)
    }

    /// The frame for `p`: the texture warped into the shape over the mean training frame.
    pub fn render(&self, p: &FrameParams) -> RgbImage {
        let mut out = self.background.clone();
        self.render_into(p, &mut out);
        out
    }

    /// The face's opacity over its reference grid for compositing onto another background:
    /// 1 inside, fading to 0 at the mesh's edge over `feather` of the reference frame's
    /// width (0.05 is a soft edge a few pixels wide). See [`render_onto`](Self::render_onto).
    pub fn edge_alpha(&self, feather: f64) -> Vec<f32> {
        self.frame.edge_alpha(feather * self.frame.width as f64)
    }

    /// The frame for `p` drawn onto `background` (a still, or the talker's own footage, of
    /// the model's frame size) instead of the mean training frame, blended by `alpha`
    /// ([`edge_alpha`](Self::edge_alpha)) so no seam shows where the face meets it. A
    /// background of another size is an error.
    pub fn render_onto(
        &self,
        p: &FrameParams,
        background: &RgbImage,
        alpha: &[f32],
    ) -> Result<RgbImage, ModelError> {
        self.check_background(background)?;
        if alpha.len() != self.frame.width * self.frame.height {
            return Err(ModelError::BadInput(format!(
                "edge alpha of {} cells for a reference grid of {}x{}",
                alpha.len(),
                self.frame.width,
                self.frame.height
            )));
        }
        let mut out = background.clone();
        self.synth.render_blended_into(
            &self.frame,
            background,
            &p.c,
            &p.pose,
            Some(alpha),
            &mut out,
        );
        Ok(out)
    }

    /// The parts of the renderer: the linear maps of `c`, the reference frame and the mean
    /// frame drawn behind the face (for callers that draw many variations of one frame).
    pub(crate) fn renderer(&self) -> (&Synthesiser, &ReferenceFrame, &RgbImage) {
        (&self.synth, &self.frame, &self.background)
    }

    /// [`render`](Self::render) into an existing image (the hot path: no allocation when
    /// `out` already has the model's size).
    pub fn render_into(&self, p: &FrameParams, out: &mut RgbImage) {
        self.synth
            .render_into(&self.frame, &self.background, &p.c, &p.pose, out);
    }

    /// The shape-free texture (RGB 0–255, the reference frame's pixels in order) that `c`
    /// renders.
    pub fn texture_of(&self, c: &DVector<f64>) -> Vec<f32> {
        let mut t = Vec::new();
        self.synth.texture_into(c, &mut t);
        t
    }

    /// The shape-free texture of `image` at `shape` (image pixels): what projection samples,
    /// before any light normalisation.
    pub fn sample_texture(&self, image: &RgbImage, shape: &Shape) -> Vec<f64> {
        let mut g = vec![0.0; self.frame.texture_len()];
        self.frame.sample(image, shape, &mut g);
        g
    }

    /// Draws a shape-free `texture` (from [`texture_of`](Self::texture_of), perhaps colour
    /// corrected) at `shape` (image pixels) onto `background`, blended by `alpha`
    /// ([`edge_alpha`](Self::edge_alpha)). A texture or alpha of another length, or a
    /// background of another size, is an error.
    pub fn draw_texture_onto(
        &self,
        texture: &[f32],
        shape: &Shape,
        background: &RgbImage,
        alpha: &[f32],
    ) -> Result<RgbImage, ModelError> {
        self.check_background(background)?;
        if texture.len() != self.frame.texture_len()
            || alpha.len() != self.frame.width * self.frame.height
        {
            return Err(ModelError::BadInput(format!(
                "a texture of {} values and an alpha of {} cells for a reference frame of {} values and {} cells",
                texture.len(),
                alpha.len(),
                self.frame.texture_len(),
                self.frame.width * self.frame.height
            )));
        }
        let mut grid = vec![0.0f32; 3 * self.frame.width * self.frame.height];
        self.frame.fill_grid(texture, &mut grid);
        let mut out = background.clone();
        self.frame.draw_blended(&grid, alpha, shape, &mut out);
        Ok(out)
    }

    /// A background of another size than the model's frames is an error.
    fn check_background(&self, background: &RgbImage) -> Result<(), ModelError> {
        if background.dimensions() != (self.width, self.height) {
            return Err(ModelError::BadInput(format!(
                "background of {}x{} for a model of {}x{} frames (expected the model's size)",
                background.width(),
                background.height(),
                self.width,
                self.height
            )));
        }
        Ok(())
    }

    /// The folded linear maps of `c` (for [`region_operator`](Self::region_operator)).
    pub(crate) fn synthesiser(&self) -> &crate::render::Synthesiser {
        &self.synth
    }

    /// The shape sub-model (PCA of Procrustes-aligned shapes); the fitter searches its
    /// parameters and the pose.
    pub(crate) fn shape_model(&self) -> &ShapeModel {
        &self.shape
    }

    /// The combined model `b ≈ Q c`; the fitter searches `c` through it.
    pub(crate) fn combined_model(&self) -> &CombinedModel {
        &self.combined
    }

    /// The texture sub-model; the fitter projects its modes out of the residual.
    pub(crate) fn texture_model(&self) -> &TextureModel {
        &self.texture
    }

    /// The mean training pose.
    pub fn mean_pose(&self) -> Pose {
        self.mean_pose
    }

    /// Frames per second of the training video.
    pub fn frame_rate(&self) -> f64 {
        self.frame_rate
    }
    /// Width in pixels of the frames the model renders.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height in pixels of the frames the model renders.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The reference frame (mesh, pixels) the textures live in.
    pub fn reference_frame(&self) -> &ReferenceFrame {
        &self.frame
    }

    /// The background drawn outside the face (the mean training frame).
    pub fn background(&self) -> &RgbImage {
        &self.background
    }

    /// The mean shape in the normalised reference frame.
    pub(crate) fn mean_shape(&self) -> Shape {
        self.shape.mean()
    }

    /// Stable 64-bit FNV-1a hash of the model's section bytes.
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for &b in &self.section_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    }

    fn section_bytes(&self) -> Vec<u8> {
        let mut w = ByteWriter::new();
        w.u32(SECTION_VERSION);
        w.f64(self.frame_rate);
        w.u32(self.width);
        w.u32(self.height);
        w.u64(self.images as u64);
        w.u8(self.texture.normalise_light as u8);
        w.f64(self.texture.level);
        w.f64(self.texture.gain);
        w.f64(self.combined.r);
        self.shape.pca.write(&mut w);
        w.f64s(self.shape.reference.to_vector().as_slice());
        self.texture.pca.write(&mut w);
        self.combined.pca.write(&mut w);
        for v in self.frame.to_grid.to_array() {
            w.f64(v);
        }
        let tris: Vec<u32> = self.frame.triangles.iter().flatten().copied().collect();
        w.u32s(&tris);
        for v in self.mean_pose.to_array() {
            w.f64(v);
        }
        w.bytes(self.background.as_raw());
        w.into_bytes()
    }

    /// Puts this model's section into `c` (other sections are left alone).
    pub fn write_sections(&self, c: &mut Container) {
        c.put(SECTION, self.section_bytes());
    }

    /// Reads the model from a container; `path` names it in errors.
    pub(crate) fn from_container(c: &Container, path: &str) -> Result<Self, ModelError> {
        let bytes = c.section(SECTION, path)?;
        let dec = |source: DecodeError| ModelError::Decode {
            path: path.into(),
            source,
        };
        let invalid = |message: String| ModelError::Invalid {
            path: path.into(),
            message,
        };
        let mut r = ByteReader::new(bytes, "AAM1");
        let version = r.u32().map_err(dec)?;
        if version != SECTION_VERSION {
            return Err(invalid(format!(
                "appearance model section version {version}, this build reads {SECTION_VERSION}"
            )));
        }
        let frame_rate = r.f64().map_err(dec)?;
        let width = r.u32().map_err(dec)?;
        let height = r.u32().map_err(dec)?;
        let images = r.u64().map_err(dec)? as usize;
        let normalise_light = r.u8().map_err(dec)? != 0;
        let level = r.f64().map_err(dec)?;
        let gain = r.f64().map_err(dec)?;
        let rw = r.f64().map_err(dec)?;
        let spca = super::pca::Pca::read(&mut r).map_err(dec)?;
        let reference = r.f64s().map_err(dec)?;
        let tpca = super::pca::Pca::read(&mut r).map_err(dec)?;
        let cpca = super::pca::Pca::read(&mut r).map_err(dec)?;
        let mut g = [0.0; 4];
        for v in &mut g {
            *v = r.f64().map_err(dec)?;
        }
        let tris = r.u32s().map_err(dec)?;
        let mut mp = [0.0; 4];
        for v in &mut mp {
            *v = r.f64().map_err(dec)?;
        }
        let bg = r.bytes().map_err(dec)?;
        if !r.is_done() {
            return Err(invalid("trailing bytes after the appearance model".into()));
        }
        if !(frame_rate.is_finite() && (MIN_FRAME_RATE..=MAX_FRAME_RATE).contains(&frame_rate)) {
            return Err(invalid(format!(
                "frame rate {frame_rate} (expected {MIN_FRAME_RATE} to {MAX_FRAME_RATE} frames a second)"
            )));
        }
        let named = [
            ("light level", level),
            ("light gain", gain),
            ("shape weight", rw),
        ];
        if let Some((what, v)) = named.iter().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(format!("{what} is {v}")));
        }
        if let Some(v) = reference.iter().chain(&mp).find(|v| !v.is_finite()) {
            return Err(invalid(format!("reference shape or mean pose holds {v}")));
        }
        if spca.mean.len() != 2 * N_LANDMARKS || reference.len() != 2 * N_LANDMARKS {
            return Err(invalid(format!(
                "shape model has {} values, expected {}",
                spca.mean.len(),
                2 * N_LANDMARKS
            )));
        }
        let (ts, ta) = (spca.n_modes(), tpca.n_modes());
        if cpca.mean.len() != ts + ta {
            return Err(invalid(format!(
                "combined model has {} rows, expected {ts} + {ta}",
                cpca.mean.len()
            )));
        }
        if tris.len() % 3 != 0 || tris.iter().any(|&i| i as usize >= N_LANDMARKS) {
            return Err(invalid("triangle list is malformed".into()));
        }
        if !(g[0].is_finite() && g[0] > 0.0 && g[0] < 1e5) {
            return Err(invalid(format!(
                "reference frame scale {} is not sensible",
                g[0]
            )));
        }
        let triangles: Vec<[u32; 3]> = tris.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        let mean = Shape::from_vector(&spca.mean);
        let (bx0, by0, bx1, by1) = mean.transformed(&Pose::from_array(g)).bounds();
        let sensible = |v: f64| v.is_finite() && (-1.0..4096.0).contains(&v);
        if ![bx0, by0, bx1, by1].iter().all(|&v| sensible(v)) {
            return Err(invalid(format!(
                "reference frame spans ({bx0:.1}, {by0:.1})–({bx1:.1}, {by1:.1}) px, expected inside 0–4096"
            )));
        }
        let frame = ReferenceFrame::from_parts(&mean, triangles, Pose::from_array(g));
        if 3 * frame.n_pixels() != tpca.mean.len() {
            return Err(invalid(format!(
                "texture model has {} values but the reference frame has {} pixels",
                tpca.mean.len(),
                frame.n_pixels()
            )));
        }
        let background = RgbImage::from_raw(width, height, bg)
            .ok_or_else(|| invalid(format!("background is not {width}x{height} RGB")))?;
        let shape = ShapeModel {
            pca: spca,
            reference: Shape::from_vector(&DVector::from_vec(reference)),
        };
        let texture = TextureModel {
            pca: tpca,
            normalise_light,
            level,
            gain,
        };
        let combined = CombinedModel {
            r: rw,
            shape_modes: ts,
            pca: cpca,
        };
        Ok(Self::assemble(
            frame_rate,
            width,
            height,
            images,
            shape,
            texture,
            combined,
            frame,
            background,
            Pose::from_array(mp),
        ))
    }

    /// Saves the model; if `path` already holds a model file, its other sections are kept.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let mut c = if path.exists() {
            Container::load(path).unwrap_or_default()
        } else {
            Container::new()
        };
        self.write_sections(&mut c);
        c.save(path)?;
        Ok(())
    }

    /// Reads a model from the bytes of a model file (as [`load`](Self::load) reads the
    /// file); `source` names them in errors.
    pub fn from_bytes(bytes: &[u8], source: &str) -> Result<Self, ModelError> {
        let c = Container::from_bytes(bytes, source)?;
        Self::from_container(&c, source)
    }

    /// Loads a model file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let c = Container::load(path)?;
        Self::from_container(&c, &path.display().to_string())
    }

    /// Figures for `mouthpiece info`.
    pub fn info(&self) -> ModelInfo {
        let cp = &self.combined.pca;
        let mut acc = 0.0;
        let cumulative = cp
            .variances
            .iter()
            .map(|v| {
                acc += v;
                if cp.total_variance > 0.0 {
                    acc / cp.total_variance
                } else {
                    1.0
                }
            })
            .collect();
        ModelInfo {
            shape_modes: self.shape.pca.n_modes(),
            texture_modes: self.texture.pca.n_modes(),
            combined_modes: cp.n_modes(),
            pixels: self.frame.n_pixels(),
            texture_values: self.frame.texture_len(),
            images: self.images,
            shape_variance_captured: self.shape.pca.captured(),
            texture_variance_captured: self.texture.pca.captured(),
            combined_variance_captured: cp.captured(),
            combined_cumulative_variance: cumulative,
            shape_weight_r: self.combined.r,
            normalise_light: self.texture.normalise_light,
            width: self.width,
            height: self.height,
            frame_rate: self.frame_rate,
            reference_width: self.frame.width,
            reference_height: self.frame.height,
            triangles: self.frame.triangles.len(),
            fingerprint: format!("{:016x}", self.fingerprint()),
        }
    }
}

/// Folds `Q`, `W_s` and the sub-model bases into linear maps of `c`.
fn synthesiser(
    shape: &ShapeModel,
    texture: &TextureModel,
    combined: &CombinedModel,
) -> Synthesiser {
    let ts = combined.shape_modes;
    let q = &combined.pca.basis;
    let qb = &combined.pca.mean;
    let t = q.ncols();
    let ta = q.nrows() - ts;
    let qs = q.rows(0, ts) / combined.r;
    let qa = q.rows(ts, ta);
    let shape_basis = &shape.pca.basis * qs;
    let shape_offset = &shape.pca.mean + &shape.pca.basis * (qb.rows(0, ts) / combined.r);
    let (lvl, gain) = texture.to_rgb();
    let tex_basis = (&texture.pca.basis * qa) * gain;
    let tex_offset = (&texture.pca.mean + &texture.pca.basis * qb.rows(ts, ta)) * gain;
    Synthesiser {
        shape_offset,
        shape_basis,
        texture_offset: tex_offset.iter().map(|&v| (v + lvl) as f32).collect(),
        texture_basis: tex_basis.iter().map(|&v| v as f32).collect(),
        modes: t,
    }
}
