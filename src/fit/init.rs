//! Starting points for a fit: the mean shape placed in a bounding box, a perturbed shape (for
//! evaluation), and an automatic search for the face over positions and scales at the
//! coarsest pyramid level.

use super::{check_points, FitError, Fitter};
use crate::geometry::{pts, Pose, Shape};
use image::RgbImage;
use nalgebra::Point2;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::{Path, PathBuf};

/// Every `.pts` file of the folder `dir` (any case of the extension) in file-name order, each
/// checked to hold the model's 68 landmarks: the starting or labelled shapes a user gives.
pub fn read_pts_folder(dir: &Path) -> Result<Vec<(PathBuf, Shape)>, FitError> {
    let files = crate::media::list_files(dir, &["pts"])?;
    if files.is_empty() {
        return Err(FitError::Input {
            path: dir.display().to_string(),
            message: "no .pts files".into(),
        });
    }
    files
        .into_iter()
        .map(|f| {
            let s = pts::read_pts(&f)?;
            check_points(&s, &f.display().to_string())?;
            Ok((f, s))
        })
        .collect()
}

/// A box in image pixels: left, top, width, height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BBox {
    /// Left edge in pixels.
    pub x: f64,
    /// Top edge in pixels.
    pub y: f64,
    /// Width in pixels.
    pub w: f64,
    /// Height in pixels.
    pub h: f64,
}

impl BBox {
    /// Parses `X,Y,W,H` (pixels).
    pub fn parse(s: &str) -> Result<BBox, FitError> {
        let v: Vec<f64> = s
            .split(',')
            .map(|t| t.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                FitError::Invalid(format!("bounding box {s:?}: expected X,Y,W,H numbers"))
            })?;
        if v.len() != 4 {
            return Err(FitError::Invalid(format!(
                "bounding box {s:?}: expected 4 numbers X,Y,W,H, got {}",
                v.len()
            )));
        }
        Ok(BBox {
            x: v[0],
            y: v[1],
            w: v[2],
            h: v[3],
        })
    }

    /// The landmarks' bounding box.
    pub fn of(shape: &Shape) -> BBox {
        let (x0, y0, x1, y1) = shape.bounds();
        BBox {
            x: x0,
            y: y0,
            w: x1 - x0,
            h: y1 - y0,
        }
    }

    /// Fails unless the box has a positive size and lies inside a `width × height` image.
    pub fn check_inside(&self, width: u32, height: u32) -> Result<(), FitError> {
        let ok = [self.x, self.y, self.w, self.h]
            .iter()
            .all(|v| v.is_finite())
            && self.w >= 4.0
            && self.h >= 4.0
            && self.x >= 0.0
            && self.y >= 0.0
            && self.x + self.w <= width as f64
            && self.y + self.h <= height as f64;
        if ok {
            Ok(())
        } else {
            Err(FitError::BoxOutside {
                x: self.x,
                y: self.y,
                w: self.w,
                h: self.h,
                width,
                height,
            })
        }
    }
}

/// The model's mean shape scaled and moved so its landmark bounding box is `b` (the scale from
/// the box's mean side, keeping the mean shape's aspect).
pub fn shape_in_box(fitter: &Fitter, b: &BBox) -> Shape {
    let mean = fitter.model().mean_shape();
    let mb = BBox::of(&mean);
    let s = 0.5 * (b.w / mb.w.max(1e-12) + b.h / mb.h.max(1e-12));
    let (cx, cy) = (mb.x + mb.w / 2.0, mb.y + mb.h / 2.0);
    let pose = Pose {
        scale: s,
        rotation_rad: 0.0,
        tx_px: b.x + b.w / 2.0 - s * cx,
        ty_px: b.y + b.h / 2.0 - s * cy,
    };
    mean.transformed(&pose)
}

/// `shape` moved by a random similarity about its centroid: scale `1 + p·n₁`, rotation `p·n₂`
/// rad and translation `p·size·(n₃, n₄)` with `nᵢ` standard normal and `size` the mean side of
/// the landmarks' box (the reference toolkit's perturbation of relative size `p`).
pub fn perturb<R: Rng + ?Sized>(shape: &Shape, p: f64, rng: &mut R) -> Shape {
    let mut n = || -> f64 { StandardNormal.sample(rng) };
    let b = BBox::of(shape);
    let size = 0.5 * (b.w + b.h);
    let (s, r, tx, ty) = (1.0 + p * n(), p * n(), p * size * n(), p * size * n());
    let c = shape.centroid();
    let (a, bb) = (s * r.cos(), s * r.sin());
    Shape {
        points: shape
            .points
            .iter()
            .map(|q| {
                let (dx, dy) = (q.x - c.x, q.y - c.y);
                Point2::new(c.x + a * dx - bb * dy + tx, c.y + bb * dx + a * dy + ty)
            })
            .collect(),
    }
}

/// Looks for the face without a starting point: the mean shape at the model's mean pose,
/// moved over a grid of positions (steps of a fifth of the face, across the image) and
/// scaled by 0.8, 1 and 1.25, each refined by a few iterations at the coarsest level; the
/// candidate with the smallest residual is returned (full-resolution px).
pub fn search(fitter: &Fitter, image: &RgbImage) -> Result<Shape, FitError> {
    let model = fitter.model();
    let pyr = fitter.pyramid(image);
    let top = pyr.len() - 1;
    let mean = model.mean_shape().transformed(&model.mean_pose());
    let mb = BBox::of(&mean);
    let (w, h) = (image.width() as f64, image.height() as f64);
    let mut best: Option<(f64, Shape)> = None;
    for &s in &[0.8, 1.0, 1.25] {
        let (bw, bh) = (mb.w * s, mb.h * s);
        let step = 0.2 * bw.min(bh).max(4.0);
        let nx = ((w - bw) / step).floor().max(0.0) as usize;
        let ny = ((h - bh) / step).floor().max(0.0) as usize;
        for iy in 0..=ny {
            for ix in 0..=nx {
                let x = if nx == 0 {
                    (w - bw) / 2.0
                } else {
                    ix as f64 * step + (w - bw - nx as f64 * step) / 2.0
                };
                let y = if ny == 0 {
                    (h - bh) / 2.0
                } else {
                    iy as f64 * step + (h - bh - ny as f64 * step) / 2.0
                };
                let start = shape_in_box(fitter, &BBox { x, y, w: bw, h: bh });
                let (shape, _, _) = fitter.run_level(&pyr[top], top, start, 8);
                let r = fitter.residual_at(&pyr, &shape, top);
                if r.is_finite() && best.as_ref().is_none_or(|b| r < b.0) {
                    best = Some((r, shape));
                }
            }
        }
    }
    best.map(|b| b.1)
        .ok_or_else(|| FitError::Invalid("automatic face search found no candidate".into()))
}
