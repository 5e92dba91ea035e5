//! A region of the face, and the linear map that takes that region from one parameter vector
//! and the rest of the face from another.
//!
//! Combined modes are global: one mode can open the jaw and raise the brows. To give a frame
//! the mouth of `c_b` and everything else of `c_a`, [`AppearanceModel::region_operator`]
//! solves, in the model's own landmark and texture space, for the `c` whose shape and texture
//! are closest to `c_b`'s inside the region and to `c_a`'s outside it (weighted least squares
//! over the 136 landmark coordinates and every texture value). The answer is linear:
//! `c = c_a + A (c_b − c_a)`, with `A = (QᵀQ)⁻¹ Qᵀ W Q` a fixed `t × t` matrix of the model,
//! `Q` its modes' landmark and texture columns and `W` the region's weights.

use super::AppearanceModel;
use crate::geometry::landmarks::{JAW, MOUTH};
use nalgebra::{DMatrix, DVector};

/// Per landmark and per reference pixel, how much a point belongs to the region (0–1).
#[derive(Clone, Debug, PartialEq)]
pub struct FaceRegion {
    /// One weight per landmark.
    pub landmarks: Vec<f64>,
    /// One weight per reference-frame pixel inside the mesh (in the texture's pixel order).
    pub pixels: Vec<f64>,
}

/// Lower-face landmarks that speech moves: the jaw from iBUG point 4 to 14 (1-based) and the
/// 20 lip points.
pub const LOWER_FACE_JAW: std::ops::Range<usize> = 3..14;
const _: () = assert!(LOWER_FACE_JAW.end <= JAW.end);

/// Nose-base centre (subnasale) and upper-lip top, 0-based: the band between them is where
/// the lower-face region's texture weight rises from 0 to 1.
const SUBNASALE: usize = 33;
const UPPER_LIP_TOP: usize = 51;

impl AppearanceModel {
    /// The part of the face that speech drives: the lips and the jaw below the cheeks, with the
    /// texture weight rising smoothly from 0 at the nose base to 1 at the upper lip (over the
    /// model's mean shape in its reference frame), so cheeks and chin come with the mouth and
    /// eyes, brows and nose stay out.
    pub fn lower_face_region(&self) -> FaceRegion {
        let frame = self.reference_frame();
        let n = frame.shape_px.len();
        let mut landmarks = vec![0.0; n];
        for i in MOUTH.chain(LOWER_FACE_JAW).filter(|&i| i < n) {
            landmarks[i] = 1.0;
        }
        let (y0, y1) = if n > UPPER_LIP_TOP {
            (
                frame.shape_px.points[SUBNASALE].y,
                frame.shape_px.points[UPPER_LIP_TOP].y,
            )
        } else {
            // Not the 68-point scheme: the lower half of the grid.
            let h = frame.height as f64;
            (0.45 * h, 0.55 * h)
        };
        let span = (y1 - y0).max(1.0);
        let pixels = frame
            .pixels
            .iter()
            .map(|p| smoothstep(((p.y as f64 - y0) / span).clamp(0.0, 1.0)))
            .collect();
        FaceRegion { landmarks, pixels }
    }

    /// The `t × t` map `A` with which `c_a + A (c_b − c_a)` has `c_b`'s face inside `region`
    /// and `c_a`'s outside it (see the module's note). The landmark rows are scaled so that
    /// shape and texture count equally over the model's modes (their units cancel).
    pub fn region_operator(&self, region: &FaceRegion) -> DMatrix<f64> {
        let synth = self.synthesiser();
        let t = synth.modes;
        let d = synth.texture_offset.len();
        // Normal matrices of the shape rows (in grid pixels) and the texture rows.
        let mut ss = DMatrix::<f64>::zeros(t, t);
        let mut sw = DMatrix::<f64>::zeros(t, t);
        let n_land = synth.shape_basis.nrows() / 2;
        for i in 0..n_land {
            let w = region.landmarks.get(i).copied().unwrap_or(0.0);
            for axis in 0..2 {
                let row = synth.shape_basis.row(2 * i + axis);
                let outer = row.transpose() * row;
                ss += &outer;
                sw += outer * w;
            }
        }
        let mut gg = DMatrix::<f64>::zeros(t, t);
        let mut gw = DMatrix::<f64>::zeros(t, t);
        let col = |j: usize| &synth.texture_basis[j * d..(j + 1) * d];
        for j in 0..t {
            for k in j..t {
                let (cj, ck) = (col(j), col(k));
                let mut all = 0.0;
                let mut weighted = 0.0;
                for (v, (&a, &b)) in cj.iter().zip(ck).enumerate() {
                    let p = a as f64 * b as f64;
                    all += p;
                    weighted += p * region.pixels.get(v / 3).copied().unwrap_or(0.0);
                }
                gg[(j, k)] = all;
                gg[(k, j)] = all;
                gw[(j, k)] = weighted;
                gw[(k, j)] = weighted;
            }
        }
        // Equal say for shape and texture: scale the shape rows by their energy ratio.
        let shape_gain = if ss.trace() > 0.0 {
            gg.trace() / ss.trace()
        } else {
            0.0
        };
        let normal = &gg + &ss * shape_gain;
        let weighted = &gw + &sw * shape_gain;
        match normal.clone().cholesky() {
            Some(ch) => ch.solve(&weighted),
            None => {
                // Degenerate modes: the pseudo-inverse keeps the answer finite.
                let pinv = normal
                    .pseudo_inverse(1e-12)
                    .unwrap_or_else(|_| DMatrix::zeros(t, t));
                pinv * weighted
            }
        }
    }
}

/// `c_a + A (c_b − c_a)`: `c_b`'s region and `c_a`'s rest (vectors of different lengths are
/// zero-padded to `A`'s size).
pub fn blend_region(a_op: &DMatrix<f64>, c_a: &DVector<f64>, c_b: &DVector<f64>) -> DVector<f64> {
    let t = a_op.nrows();
    let pad = |c: &DVector<f64>| DVector::from_fn(t, |i, _| c.get(i).copied().unwrap_or(0.0));
    let (a, b) = (pad(c_a), pad(c_b));
    &a + a_op * (&b - &a)
}

fn smoothstep(x: f64) -> f64 {
    x * x * (3.0 - 2.0 * x)
}
