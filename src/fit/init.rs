//! Starting points for a fit: the mean shape placed in a bounding box, a perturbed shape (for
//! evaluation), and an automatic search for the face over positions and scales at the
//! coarsest pyramid level.

use super::{check_points, FitError, Fitter};
use crate::geometry::{pts, Pose, Shape};
use image::RgbImage;
use nalgebra::Point2;
use rand::{Rng, RngExt};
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
/// the landmarks' box (`eval fit`'s default starts; [`perturb_menpofit`] makes menpofit's).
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

/// How a start is made from the true landmarks for `eval fit`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PerturbStyle {
    /// [`perturb`]: the true shape moved by a random similarity with normal noise.
    #[default]
    Normal,
    /// [`perturb_menpofit`]: the mean shape in the true landmarks' box, moved by menpofit's
    /// uniform noise, so the figures compare with menpofit's.
    Menpofit,
}

/// A start made with menpofit 0.7's noise (`noisy_shape_from_bounding_box(reference_shape,
/// gt_shape.bounding_box(), noise_type='uniform', noise_percentage=p)`): the model's mean
/// shape fitted to the true landmarks' box as menpo aligns two boxes without rotation (the
/// ratio of their diagonals, centre on centre), then, about the box's centre, rotated by an
/// angle uniform in ±`p`·180° (±9° at 5%), scaled by `1 + p·(2n − 1)/2` with `n` standard
/// normal (menpofit draws this one from a normal, not a uniform, distribution) and moved by
/// up to ±`p` of the box's width and height, uniformly.
///
/// This is the noise menpofit describes, not exactly the start it produces: menpofit applies
/// the rotation and scale about the true box's centre while the points are still in the mean
/// shape's own frame, and aligns to the box after, so its translation is also multiplied by
/// the alignment's scale `k`, and when the mean shape's box lies away from the true one its
/// start drifts by a further `k(σR − I)(c_mean − c_box)` (σR the noise's scaled rotation).
/// That drift depends on where menpofit's reference shape happens to sit, so it is left out.
pub fn perturb_menpofit<R: Rng + ?Sized>(
    mean: &Shape,
    truth: &Shape,
    p: f64,
    rng: &mut R,
) -> Shape {
    let (src, dst) = (BBox::of(mean), BBox::of(truth));
    let s = dst.w.hypot(dst.h) / src.w.hypot(src.h).max(1e-300);
    let (sc, dc) = (
        (src.x + src.w / 2.0, src.y + src.h / 2.0),
        (dst.x + dst.w / 2.0, dst.y + dst.h / 2.0),
    );
    let n: f64 = StandardNormal.sample(rng);
    let scale = 1.0 + p * 0.5 * (2.0 * n - 1.0);
    let angle = (p * 180.0 * rng.random_range(-1.0..=1.0)).to_radians();
    let tx = p * dst.w * rng.random_range(-1.0..=1.0);
    let ty = p * dst.h * rng.random_range(-1.0..=1.0);
    let (a, b) = (scale * angle.cos(), scale * angle.sin());
    Shape {
        points: mean
            .points
            .iter()
            .map(|q| {
                // Into the box, then the noise about the box's centre.
                let (dx, dy) = (s * (q.x - sc.0), s * (q.y - sc.1));
                Point2::new(dc.0 + a * dx - b * dy + tx, dc.1 + b * dx + a * dy + ty)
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A face-like outline: 17 jaw points and a row of 5 inner points, in its own frame.
    fn mean() -> Shape {
        let mut points: Vec<Point2<f64>> = (0..17)
            .map(|i| {
                let a = std::f64::consts::PI * i as f64 / 16.0;
                Point2::new(-a.cos(), 0.2 + 0.9 * a.sin())
            })
            .collect();
        points.extend((0..5).map(|i| Point2::new(-0.4 + 0.2 * i as f64, -0.6)));
        Shape { points }
    }

    fn truth() -> Shape {
        let m = mean();
        Shape {
            points: m
                .points
                .iter()
                .map(|p| Point2::new(90.0 + 30.0 * p.x, 70.0 + 33.0 * p.y))
                .collect(),
        }
    }

    fn centre(s: &Shape) -> (f64, f64) {
        let b = BBox::of(s);
        (b.x + b.w / 2.0, b.y + b.h / 2.0)
    }

    #[test]
    fn menpofit_style_starts_put_the_mean_shape_in_the_box_and_stay_in_menpofits_ranges() {
        let (m, t) = (mean(), truth());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // No noise: the mean shape fitted to the true box, centred on it, not rotated.
        let s0 = perturb_menpofit(&m, &t, 0.0, &mut rng);
        let (c0, ct) = (centre(&s0), centre(&t));
        assert!((c0.0 - ct.0).abs() < 1e-9 && (c0.1 - ct.1).abs() < 1e-9);
        let (b0, bt) = (BBox::of(&s0), BBox::of(&t));
        // menpo's box alignment scales by the ratio of the diagonals: between the side ratios.
        let k = b0.w / BBox::of(&m).w;
        assert!((30.0..=33.0).contains(&k), "{k}");
        assert!((b0.h / b0.w - BBox::of(&m).h / BBox::of(&m).w).abs() < 1e-9);
        assert!(bt.w > 0.0);
        // 5%: rotation within ±9°, the box centre within ±5% of the box's sides.
        let angle = |s: &Shape| {
            let (a, b) = (s.points[0], s.points[16]);
            (b.y - a.y).atan2(b.x - a.x).to_degrees()
        };
        let (mut max_angle, mut max_dx, mut max_dy, mut sum_scale) = (0f64, 0f64, 0f64, 0.0);
        let n = 4000;
        for _ in 0..n {
            let s = perturb_menpofit(&m, &t, 0.05, &mut rng);
            let r = angle(&s) - angle(&s0);
            assert!(r.abs() <= 9.0 + 1e-9, "{r}");
            max_angle = max_angle.max(r.abs());
            let span = |s: &Shape| {
                let (a, b) = (s.points[0], s.points[16]);
                ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt()
            };
            sum_scale += span(&s) / span(&s0);
            // Rotation and scale are about the box centre, so the similarity from the
            // noise-free start moves that centre by the translation alone.
            let (dx, dy) = translation_of(&s0, &s, ct);
            assert!(dx.abs() <= 0.05 * bt.w + 1e-9 && dy.abs() <= 0.05 * bt.h + 1e-9);
            max_dx = max_dx.max(dx.abs() / bt.w);
            max_dy = max_dy.max(dy.abs() / bt.h);
        }
        assert!(max_angle > 8.5, "{max_angle}");
        assert!(max_dx > 0.045 && max_dy > 0.045, "{max_dx} {max_dy}");
        // menpofit's scale noise is 1 + p(2n − 1)/2 with n normal: a mean of 1 − p/2.
        let mean_scale = sum_scale / n as f64;
        assert!((mean_scale - 0.975).abs() < 0.003, "{mean_scale}");
    }

    /// The translation of the similarity taking `a` to `b` (fitted by least squares), at the
    /// point `c`: where `c` goes minus `c`.
    fn translation_of(a: &Shape, b: &Shape, c: (f64, f64)) -> (f64, f64) {
        let (ma, mb) = (a.centroid(), b.centroid());
        let (mut sxx, mut sxy, mut norm) = (0.0, 0.0, 0.0);
        for (p, q) in a.points.iter().zip(&b.points) {
            let (ax, ay, bx, by) = (p.x - ma.x, p.y - ma.y, q.x - mb.x, q.y - mb.y);
            sxx += ax * bx + ay * by;
            sxy += ax * by - ay * bx;
            norm += ax * ax + ay * ay;
        }
        let (u, v) = (sxx / norm, sxy / norm);
        let (dx, dy) = (c.0 - ma.x, c.1 - ma.y);
        (mb.x + u * dx - v * dy - c.0, mb.y + v * dx + u * dy - c.1)
    }
}
