//! Analysis by synthesis: the parameters whose render looks most like the frame.
//!
//! A frame's parameters are usually its projection: the shape and texture sampled at its
//! landmarks, mapped into the model. On real video the landmarks carry a detector's noise
//! (about a pixel for dlib's), and a shape the model can only approximate moves the drawn
//! texture off the face it was sampled from, so the render misses the frame by more than
//! the model needs to. [`refine`] starts from the projection and moves the pose and every
//! `c` to minimise the render's RGB error over the hull of the frame's landmarks
//! (Levenberg–Marquardt on central differences of the render itself, so what is optimised
//! is exactly what a decoder draws, onto the model's mean frame). On carphone `b` (the
//! default 32-mode model) the face's luma PSNR against the real frames goes from 27.31 to
//! 28.73 dB in 8 iterations, about 0.1 s a frame.

use super::FitError;
use crate::geometry::hull::hull_mask;
use crate::geometry::Shape;
use crate::model::params::{FrameParams, Params};
use crate::model::AppearanceModel;
use image::RgbImage;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Default iterations of [`refine`] (the CLI's `--refine` without a count): 8 reach most of
/// the gain (carphone: 28.09, 28.52, 28.73 and 28.80 dB after 2, 4, 8 and 20).
pub const DEFAULT_REFINE_ITERATIONS: usize = 8;

/// Difference steps: of each `c` in units of its standard deviation, of the translation in
/// pixels, of the log scale and of the rotation (radians) in hundredths.
const STEP: f64 = 0.3;
const SCALE_UNIT: f64 = 0.01;
const ROTATION_UNIT: f64 = 0.01;

/// The pixels compared, inside the landmarks' hull.
struct Target {
    /// `(x, y)` of each pixel.
    pixels: Vec<(u32, u32)>,
    /// The frame's RGB values there.
    rgb: DVector<f64>,
}

impl Target {
    fn of(image: &RgbImage, shape: &Shape) -> Target {
        let pixels: Vec<(u32, u32)> = hull_mask(&shape.points, image.width(), image.height())
            .pixels()
            .collect();
        let rgb = DVector::from_iterator(
            3 * pixels.len(),
            pixels
                .iter()
                .flat_map(|&(x, y)| image.get_pixel(x, y).0.map(f64::from)),
        );
        Target { pixels, rgb }
    }

    /// The render's RGB values minus the frame's, at the target's pixels.
    fn residual(
        &self,
        model: &AppearanceModel,
        p: &FrameParams,
        buf: &mut RgbImage,
    ) -> DVector<f64> {
        model.render_into(p, buf);
        DVector::from_iterator(
            self.rgb.len(),
            self.pixels
                .iter()
                .flat_map(|&(x, y)| buf.get_pixel(x, y).0.map(f64::from))
                .zip(self.rgb.iter())
                .map(|(r, &f)| r - f),
        )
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
/// the frame `2 (4 + t) + 1` times or more, so its cost grows with the frame's size (0.1 s
/// a frame of 176×144 at t = 32 and 8 iterations). An image of another size than the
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
    if target.pixels.is_empty() || iterations == 0 || !start.is_finite() {
        return Ok(start.clone());
    }
    let limit = super::FitOptions::default().limit_sd;
    let mut buf = RgbImage::new(w, h);
    let mut p = start.clone();
    let mut r = target.residual(model, &p, &mut buf);
    let mut err = r.norm_squared();
    let mut lambda = 1.0;
    let mut d = DVector::zeros(np);
    for _ in 0..iterations {
        let mut jac = DMatrix::zeros(r.len(), np);
        for k in 0..np {
            d.fill(0.0);
            d[k] = STEP;
            let plus = target.residual(model, &moved(&p, &d, sd, limit), &mut buf);
            d[k] = -STEP;
            let minus = target.residual(model, &moved(&p, &d, sd, limit), &mut buf);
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
            let rq = target.residual(model, &q, &mut buf);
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
