//! Analysis by synthesis: the parameters whose render looks most like the frame.
//!
//! A frame's parameters are usually its projection: the shape and texture sampled at its
//! landmarks, mapped into the model. On real video the landmarks carry a detector's noise
//! (about a pixel for dlib's), and a shape the model can only approximate moves the drawn
//! texture off the face it was sampled from, so the render misses the frame by more than
//! the model needs to. [`refine`] starts from the projection and moves the pose and every
//! `c` to minimise the render's RGB error over the hull of the frame's landmarks
//! (Levenberg–Marquardt on central differences of the render itself, kept in floats so a
//! small step is not lost to rounding; what is optimised is what a decoder draws, onto the
//! model's mean frame). On carphone `b` (the
//! default 32-mode model) the face's luma PSNR against the real frames goes from 27.31 to
//! 28.79 dB in 8 iterations, about 68 ms a frame.

use super::FitError;
use crate::geometry::hull::hull_mask;
use crate::geometry::warp::ReferenceFrame;
use crate::geometry::Shape;
use crate::model::params::{FrameParams, Params};
use crate::model::AppearanceModel;
use crate::render::Synthesiser;
use image::RgbImage;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Default iterations of [`refine`] (the CLI's `--refine` without a count): 8 reach most of
/// the gain (carphone: 28.13, 28.57, 28.79 and 28.85 dB after 2, 4, 8 and 20).
pub const DEFAULT_REFINE_ITERATIONS: usize = 8;

/// Difference steps: of each `c` in units of its standard deviation, of the translation in
/// pixels, of the log scale and of the rotation (radians) in hundredths.
const STEP: f64 = 0.3;
const SCALE_UNIT: f64 = 0.01;
const ROTATION_UNIT: f64 = 0.01;

/// The pixels compared, inside the landmarks' hull.
struct Target {
    /// Byte offset of each pixel's red value in an RGB image of the frame's width.
    offsets: Vec<usize>,
    /// The frame's RGB values there.
    rgb: DVector<f64>,
}

impl Target {
    fn of(image: &RgbImage, shape: &Shape) -> Target {
        let w = image.width() as usize;
        let offsets: Vec<usize> = hull_mask(&shape.points, image.width(), image.height())
            .pixels()
            .map(|(x, y)| 3 * (y as usize * w + x as usize))
            .collect();
        let raw = image.as_raw();
        let rgb = DVector::from_iterator(
            3 * offsets.len(),
            offsets
                .iter()
                .flat_map(|&o| raw[o..o + 3].iter().map(|&v| f64::from(v))),
        );
        Target { offsets, rgb }
    }

    /// A render's RGB values (as floats) minus the frame's, at the target's pixels.
    fn residual_of(&self, render: &[f32]) -> DVector<f64> {
        DVector::from_iterator(
            self.rgb.len(),
            self.offsets
                .iter()
                .flat_map(|&o| render[o..o + 3].iter().map(|&v| f64::from(v)))
                .zip(self.rgb.iter())
                .map(|(r, &f)| r - f),
        )
    }
}

/// Renders for one refinement: the model's parts and scratch buffers. Renders are kept as
/// floats: a difference of a render rounded to bytes is mostly rounding for small steps.
struct Drawer<'a> {
    synth: &'a Synthesiser,
    frame: &'a ReferenceFrame,
    size: (usize, usize),
    background: Vec<f32>,
    image: Vec<f32>,
    /// The texture of the parameters being moved, and a scratch texture.
    base: Vec<f32>,
    texture: Vec<f32>,
}

impl<'a> Drawer<'a> {
    fn new(model: &'a AppearanceModel) -> Drawer<'a> {
        let (synth, frame, background) = model.renderer();
        let background: Vec<f32> = background.as_raw().iter().map(|&v| f32::from(v)).collect();
        Drawer {
            synth,
            frame,
            size: (model.width() as usize, model.height() as usize),
            image: background.clone(),
            background,
            base: Vec::new(),
            texture: Vec::new(),
        }
    }

    fn draw(&mut self, target: &Target, texture_is_base: bool, q: &FrameParams) -> DVector<f64> {
        let shape = self.synth.shape_px(&q.c, &q.pose);
        let tex = if texture_is_base {
            &self.base
        } else {
            &self.texture
        };
        Synthesiser::draw_texture_f32(
            self.frame,
            &self.background,
            tex,
            &shape,
            self.size,
            &mut self.image,
        );
        target.residual_of(&self.image)
    }

    /// The residual of the render of `p`; its texture becomes the base of [`Self::near`].
    fn at(&mut self, target: &Target, p: &FrameParams) -> DVector<f64> {
        self.synth.texture_into(&p.c, &mut self.base);
        self.draw(target, true, p)
    }

    /// The residual of the render of `q`, which differs from the last [`Self::at`]'s `p` in
    /// the pose and at most in mode `j`: the texture moved along that mode's column, not
    /// made again.
    fn near(
        &mut self,
        target: &Target,
        p: &FrameParams,
        q: &FrameParams,
        j: Option<usize>,
    ) -> DVector<f64> {
        self.texture.clear();
        self.texture.extend_from_slice(&self.base);
        if let Some(j) = j {
            let dc = (q.c[j] - p.c[j]) as f32;
            if j < self.synth.modes {
                for (t, &v) in self.texture.iter_mut().zip(self.synth.texture_column(j)) {
                    *t += dc * v;
                }
            }
        }
        self.draw(target, false, q)
    }
}

/// `p` moved by `d` (scale, rotation, tx, ty, then each `c` in units of `sd`), each `c`
/// kept within ±`limit` deviations.
fn moved(p: &FrameParams, d: &DVector<f64>, sd: &[f64], limit: f64) -> FrameParams {
    let mut q = p.clone();
    q.pose.scale *= (d[0] * SCALE_UNIT).exp();
    q.pose.rotation_rad += d[1] * ROTATION_UNIT;
    q.pose.tx_px += d[2];
    q.pose.ty_px += d[3];
    for (j, v) in q.c.iter_mut().enumerate() {
        *v = (*v + d[4 + j] * sd[j]).clamp(-limit * sd[j], limit * sd[j]);
    }
    q
}

/// The parameters near `start` whose render (onto the model's mean frame) best matches
/// `image` in RGB over the hull of `shape` (the frame's landmarks), after `iterations`
/// Levenberg–Marquardt steps, each `c` kept within the fitter's ±3 deviations
/// ([`FitOptions::limit_sd`](super::FitOptions::limit_sd)). A step that does not lower the
/// error is not taken, so the result never matches worse than `start`. Every step renders
/// the frame `2 (4 + t) + 1` times or more, so its cost grows with the face's size in the
/// image: 68 ms of CPU a frame for carphone's 176×144 (a 2,000-pixel face, t = 32, 8
/// iterations), 1.1 s for the same clip scaled to 704×576 (a 31,000-pixel face; drawing the
/// face is half of it). An image of another size than the
/// model's, or a `start` with another number of parameters, is refused.
pub fn refine(
    model: &AppearanceModel,
    image: &RgbImage,
    shape: &Shape,
    start: &FrameParams,
    iterations: usize,
) -> Result<FrameParams, FitError> {
    let (w, h) = (model.width(), model.height());
    if image.dimensions() != (w, h) {
        return Err(FitError::Invalid(format!(
            "a {}x{} image to refine against, the model draws {w}x{h}",
            image.width(),
            image.height()
        )));
    }
    let sd = model.mode_sd();
    if start.c.len() != sd.len() {
        return Err(FitError::Invalid(format!(
            "{} parameters to refine, the model has {}",
            start.c.len(),
            sd.len()
        )));
    }
    let target = Target::of(image, shape);
    let np = 4 + sd.len();
    if target.offsets.is_empty() || iterations == 0 || !start.is_finite() {
        return Ok(start.clone());
    }
    let limit = super::FitOptions::default().limit_sd;
    let mut draw = Drawer::new(model);
    let mut p = start.clone();
    let mut r = draw.at(&target, &p);
    let mut err = r.norm_squared();
    let mut lambda = 1.0;
    let mut d = DVector::zeros(np);
    // The base texture is always `p`'s: the last render of an iteration is its accepted step.
    for _ in 0..iterations {
        let mut jac = DMatrix::zeros(r.len(), np);
        for k in 0..np {
            let mode = k.checked_sub(4);
            d.fill(0.0);
            d[k] = STEP;
            let plus = draw.near(&target, &p, &moved(&p, &d, sd, limit), mode);
            d[k] = -STEP;
            let minus = draw.near(&target, &p, &moved(&p, &d, sd, limit), mode);
            jac.set_column(k, &((plus - minus) / (2.0 * STEP)));
        }
        let jt = jac.transpose();
        let grad = &jt * &r;
        let hess = &jt * &jac;
        let mut improved = false;
        while lambda <= 1e4 {
            let mut a = hess.clone();
            for k in 0..np {
                a[(k, k)] += lambda * (hess[(k, k)] + 1.0);
            }
            let Some(step) = a.lu().solve(&grad) else {
                lambda *= 4.0;
                continue;
            };
            let q = moved(&p, &(-step), sd, limit);
            let rq = draw.at(&target, &q);
            let e = rq.norm_squared();
            if q.is_finite() && e < err {
                (p, r, err) = (q, rq, e);
                lambda *= 0.3;
                improved = true;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    Ok(p)
}

/// [`refine`] for every frame of a track (frames in parallel). `frames` and `shapes` are the
/// track's images and landmarks, one each a frame.
pub fn refine_track(
    model: &AppearanceModel,
    track: &Params,
    frames: &[RgbImage],
    shapes: &[Shape],
    iterations: usize,
) -> Result<Params, FitError> {
    if frames.len() != track.frames.len() || shapes.len() != track.frames.len() {
        return Err(FitError::Invalid(format!(
            "sentence {:?}: {} parameter frames, {} images and {} shapes to refine",
            track.sentence,
            track.frames.len(),
            frames.len(),
            shapes.len()
        )));
    }
    let refined = track
        .frames
        .par_iter()
        .zip(frames.par_iter().zip(shapes.par_iter()))
        .map(|(p, (img, sh))| refine(model, img, sh, p, iterations))
        .collect::<Result<_, _>>()?;
    Ok(Params {
        sentence: track.sentence.clone(),
        frames: refined,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn a_move_changes_the_pose_and_the_modes_in_their_units() {
        let p = FrameParams {
            pose: crate::geometry::Pose {
                scale: 2.0,
                rotation_rad: 0.1,
                tx_px: 5.0,
                ty_px: 6.0,
            },
            c: DVector::from_vec(vec![1.0, -1.0]),
        };
        let d = DVector::from_vec(vec![0.0, 1.0, 2.0, -3.0, 1.0, 0.5]);
        let q = moved(&p, &d, &[2.0, 4.0], 3.0);
        assert_eq!(q.pose.scale, 2.0);
        assert!((q.pose.rotation_rad - 0.11).abs() < 1e-12);
        assert_eq!((q.pose.tx_px, q.pose.ty_px), (7.0, 3.0));
        assert_eq!(q.c.as_slice(), &[3.0, 1.0]);
        // Each c stays within ±3 deviations.
        let far = DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, 10.0, -10.0]);
        assert_eq!(
            moved(&p, &far, &[2.0, 4.0], 3.0).c.as_slice(),
            &[6.0, -12.0]
        );
    }
}
