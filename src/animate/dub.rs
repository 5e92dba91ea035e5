//! Dubbing real footage: the footage's own frames with the lower face re-animated to new
//! speech, everything the speech does not drive (head pose, eyes, brows, blinks) kept.
//!
//! Per frame, given the footage's tracked `(pose, c_track)` and the speech trajectory's
//! `c_speech`:
//! 1. **Which modes:** `c_dub = c_track + A (c_speech − c_track)`, with `A` the model's
//!    lower-face operator ([`AppearanceModel::region_operator`] over
//!    [`AppearanceModel::lower_face_region`]): the `c` whose lips, jaw and lower-face texture
//!    are closest to the speech's and whose eyes, brows and nose are closest to the footage's.
//! 2. **Colour:** a gain and offset per channel, fitted over the lower face between the
//!    footage's own texture and `c_track`'s rendering, corrects `c_dub`'s texture to the
//!    frame's light.
//! 3. **Composite:** the corrected face is drawn at the footage's pose onto the footage frame
//!    and kept only inside a feathered mask around the lower face (the jaw from ear level down
//!    and up to the nose base, of both the footage's and the dubbed shape), so no pixel
//!    outside that mask changes.

use crate::geometry::Shape;
use crate::model::region::{blend_region, FaceRegion};
use crate::model::{AppearanceModel, ModelError};
use crate::FrameParams;
use image::RgbImage;
use nalgebra::{DMatrix, DVector};

/// The lower-face outline, 0-based iBUG indices: the jaw from point 3 to 15 (1-based), then
/// the nose base from right to left.
const MASK_OUTLINE: [usize; 18] = [
    2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 35, 34, 33, 32, 31,
];

/// Outer jaw points whose distance is the face width (0-based iBUG 0 and 16).
const FACE_WIDTH_POINTS: (usize, usize) = (0, 16);

/// Default width of the mask's feathered edge, as a fraction of the face's width.
pub const DEFAULT_FEATHER: f64 = 0.06;

/// How a dub is made.
#[derive(Clone, Debug, PartialEq)]
pub struct DubOptions {
    /// Width of the mask's feathered edge as a fraction of the face width (0: a hard edge).
    pub feather: f64,
    /// Correct the face's colour to each frame's light.
    pub colour_match: bool,
}

impl Default for DubOptions {
    fn default() -> Self {
        DubOptions {
            feather: DEFAULT_FEATHER,
            colour_match: true,
        }
    }
}

/// One dubbed frame and what it was made from.
#[derive(Clone, Debug)]
pub struct DubbedFrame {
    /// The frame.
    pub image: RgbImage,
    /// Its `(pose, c)`: the footage's pose, the blended `c`.
    pub params: FrameParams,
    /// Landmarks of the dubbed face (image pixels).
    pub shape: Shape,
    /// Pixels the mask let change (weight above 0), of the frame's.
    pub masked_share: f64,
    /// The mask, one weight 0–1 per pixel (row-major): 0 where the frame is the footage's.
    pub mask: Vec<f32>,
}

/// Dubs frames with one model: its lower-face operator and edge alpha, computed once.
pub struct Dubber<'m> {
    model: &'m AppearanceModel,
    region: FaceRegion,
    operator: DMatrix<f64>,
    edge_alpha: Vec<f32>,
    opts: DubOptions,
}

impl<'m> Dubber<'m> {
    /// A dubber for `model` (trained on the 68-point scheme). Refuses a feather outside 0–0.5.
    pub fn new(model: &'m AppearanceModel, opts: DubOptions) -> Result<Self, ModelError> {
        if !(opts.feather.is_finite() && (0.0..=0.5).contains(&opts.feather)) {
            return Err(ModelError::BadInput(format!(
                "dub feather {} (expected a fraction of the face width from 0 to 0.5)",
                opts.feather
            )));
        }
        let n = model.reference_frame().shape_px.len();
        if n != crate::geometry::N_LANDMARKS {
            return Err(ModelError::BadInput(format!(
                "dubbing needs a model of the 68-point iBUG scheme (its lower face and mask are named by those points); this one has {n} landmarks"
            )));
        }
        let region = model.lower_face_region();
        let operator = model.region_operator(&region);
        Ok(Dubber {
            model,
            region,
            operator,
            edge_alpha: model.edge_alpha(0.05),
            opts,
        })
    }

    /// The lower-face operator `A` (`t × t`).
    pub fn operator(&self) -> &DMatrix<f64> {
        &self.operator
    }

    /// The dubbed `(pose, c)`: the footage's pose, its `c` outside the lower face and the
    /// speech's inside.
    pub fn params(&self, tracked: &FrameParams, speech_c: &DVector<f64>) -> FrameParams {
        FrameParams {
            pose: tracked.pose,
            c: blend_region(&self.operator, &tracked.c, speech_c),
        }
    }

    /// Draws the dubbed frame: `dubbed` (from [`params`](Self::params)) onto `footage` whose
    /// tracked parameters are `tracked`, inside the lower-face mask only. A frame of another
    /// size than the model's is an error.
    pub fn frame(
        &self,
        footage: &RgbImage,
        tracked: &FrameParams,
        dubbed: &FrameParams,
    ) -> Result<DubbedFrame, ModelError> {
        let m = self.model;
        let shape_t = m.shape_of(&tracked.c, &tracked.pose);
        let shape_d = m.shape_of(&dubbed.c, &dubbed.pose);
        let mut texture = m.texture_of(&dubbed.c);
        if self.opts.colour_match {
            let own = m.sample_texture(footage, &shape_t);
            let rendered = m.texture_of(&tracked.c);
            let fit = colour_fit(&own, &rendered, &self.region.pixels);
            for (k, v) in texture.iter_mut().enumerate() {
                let (gain, offset) = fit[k % 3];
                *v = gain * *v + offset;
            }
        }
        let face = m.draw_texture_onto(&texture, &shape_d, footage, &self.edge_alpha)?;
        let width_px = face_width_px(&shape_t);
        let mask = lower_face_mask(
            &[&shape_t, &shape_d],
            footage.width(),
            footage.height(),
            self.opts.feather * width_px,
        );
        let mut image = footage.clone();
        let mut changed = 0usize;
        for ((o, f), &w) in image
            .as_mut()
            .chunks_exact_mut(3)
            .zip(face.as_raw().chunks_exact(3))
            .zip(&mask)
        {
            if w <= 0.0 {
                continue;
            }
            changed += 1;
            for (a, &b) in o.iter_mut().zip(f) {
                let v = (1.0 - w) * *a as f32 + w * b as f32;
                *a = (v + 0.5).clamp(0.0, 255.0) as u8;
            }
        }
        Ok(DubbedFrame {
            image,
            params: dubbed.clone(),
            shape: shape_d,
            masked_share: changed as f64 / mask.len().max(1) as f64,
            mask,
        })
    }
}

/// Per channel `(gain, offset)` taking `rendered` to `own` by weighted least squares over
/// the texture's pixels (`weights` per pixel); the gain is kept within ½–2 and a channel with
/// no spread gets an offset only.
fn colour_fit(own: &[f64], rendered: &[f32], weights: &[f64]) -> [(f32, f32); 3] {
    let mut out = [(1.0f32, 0.0f32); 3];
    for (ch, o) in out.iter_mut().enumerate() {
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (p, &w) in weights.iter().enumerate() {
            let k = 3 * p + ch;
            let (Some(&y), Some(&x)) = (own.get(k), rendered.get(k)) else {
                break;
            };
            let x = x as f64;
            sw += w;
            sx += w * x;
            sy += w * y;
            sxx += w * x * x;
            sxy += w * x * y;
        }
        if sw <= 0.0 {
            continue;
        }
        let (mx, my) = (sx / sw, sy / sw);
        let var = sxx / sw - mx * mx;
        let cov = sxy / sw - mx * my;
        let gain = if var > 1.0 {
            (cov / var).clamp(0.5, 2.0)
        } else {
            1.0
        };
        *o = (gain as f32, (my - gain * mx) as f32);
    }
    out
}

/// Distance between the outer jaw points, pixels (at least 1).
fn face_width_px(s: &Shape) -> f64 {
    let (a, b) = FACE_WIDTH_POINTS;
    match (s.points.get(a), s.points.get(b)) {
        (Some(p), Some(q)) => (p - q).norm().max(1.0),
        _ => 1.0,
    }
}

/// Per image pixel (row-major), the mask weight 0–1: 1 inside the lower-face outline of any
/// of `shapes`, falling to 0 over `feather_px` outside it.
pub fn lower_face_mask(shapes: &[&Shape], width: u32, height: u32, feather_px: f64) -> Vec<f32> {
    let (w, h) = (width as usize, height as usize);
    let mut mask = vec![0.0f32; w * h];
    if w == 0 || h == 0 {
        return mask;
    }
    for s in shapes {
        if MASK_OUTLINE.iter().any(|&i| i >= s.len()) {
            continue;
        }
        let poly: Vec<(f64, f64)> = MASK_OUTLINE
            .iter()
            .map(|&i| (s.points[i].x, s.points[i].y))
            .collect();
        let pad = feather_px.max(0.0).ceil() + 1.0;
        let x0 = poly.iter().map(|p| p.0).fold(f64::INFINITY, f64::min) - pad;
        let x1 = poly.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max) + pad;
        let y0 = poly.iter().map(|p| p.1).fold(f64::INFINITY, f64::min) - pad;
        let y1 = poly.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max) + pad;
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
            continue;
        }
        let xs = x0.floor().max(0.0) as usize;
        let xe = (x1.ceil().max(0.0) as usize).min(w.saturating_sub(1));
        let ys = y0.floor().max(0.0) as usize;
        let ye = (y1.ceil().max(0.0) as usize).min(h.saturating_sub(1));
        for y in ys..=ye.min(h.saturating_sub(1)) {
            for x in xs..=xe {
                let p = (x as f64, y as f64);
                let v = if inside(&poly, p) {
                    1.0
                } else if feather_px > 0.0 {
                    let d = distance_to_polygon(&poly, p);
                    (1.0 - d / feather_px).max(0.0)
                } else {
                    0.0
                };
                let m = &mut mask[y * w + x];
                *m = m.max(v as f32);
            }
        }
    }
    mask
}

fn inside(poly: &[(f64, f64)], (x, y): (f64, f64)) -> bool {
    let mut c = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (xi, yi) = poly[i];
        let (xj, yj) = poly[j];
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            c = !c;
        }
        j = i;
    }
    c
}

fn distance_to_polygon(poly: &[(f64, f64)], (x, y): (f64, f64)) -> f64 {
    let mut best = f64::INFINITY;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (ax, ay) = poly[j];
        let (bx, by) = poly[i];
        let (dx, dy) = (bx - ax, by - ay);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (px, py) = (ax + t * dx - x, ay + t * dy - y);
        best = best.min((px * px + py * py).sqrt());
        j = i;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    fn square(x0: f64, y0: f64, side: f64) -> Shape {
        // A 68-point shape whose outline points lie on a square's sides.
        let mut points = vec![Point2::new(x0 + side / 2.0, y0 + side / 2.0); 68];
        let n = MASK_OUTLINE.len();
        for (k, &i) in MASK_OUTLINE.iter().enumerate() {
            let t = k as f64 / n as f64 * 4.0;
            let (x, y) = match t as usize {
                0 => (x0 + side * t, y0),
                1 => (x0 + side, y0 + side * (t - 1.0)),
                2 => (x0 + side * (3.0 - t), y0 + side),
                _ => (x0, y0 + side * (4.0 - t)),
            };
            points[i] = Point2::new(x, y);
        }
        points[0] = Point2::new(x0, y0);
        points[16] = Point2::new(x0 + side, y0);
        Shape { points }
    }

    #[test]
    fn the_mask_is_one_inside_the_outline_zero_far_outside_and_feathered_between() {
        let s = square(10.0, 10.0, 20.0);
        let m = lower_face_mask(&[&s], 50, 50, 4.0);
        let at = |x: usize, y: usize| m[y * 50 + x];
        assert_eq!(at(20, 20), 1.0);
        assert_eq!(at(45, 45), 0.0);
        assert_eq!(at(2, 2), 0.0);
        let edge = at(32, 20);
        assert!(edge > 0.0 && edge < 1.0, "2 px outside the edge: {edge}");
        let hard = lower_face_mask(&[&s], 50, 50, 0.0);
        assert_eq!(hard[20 * 50 + 32], 0.0);
    }

    #[test]
    fn the_colour_fit_recovers_a_gain_and_offset_and_leaves_a_flat_channel_alone() {
        let rendered: Vec<f32> = (0..300).map(|k| (k % 97) as f32 + 50.0).collect();
        let own: Vec<f64> = rendered
            .iter()
            .enumerate()
            .map(|(k, &v)| match k % 3 {
                0 => 1.2 * v as f64 + 5.0,
                1 => v as f64 - 10.0,
                _ => 80.0,
            })
            .collect();
        let fit = colour_fit(&own, &rendered, &vec![1.0; 100]);
        assert!((fit[0].0 - 1.2).abs() < 1e-4 && (fit[0].1 - 5.0).abs() < 1e-2);
        assert!((fit[1].0 - 1.0).abs() < 1e-4 && (fit[1].1 + 10.0).abs() < 1e-2);
        // No correlation at all: the gain is clamped, never zero.
        assert!(fit[2].0 >= 0.5);
    }
}
