//! Rendering: `c` (and a pose) to shape + texture to image — the synthesis hot path.
//!
//! `Synthesiser` folds the combined and sub-model bases into two linear maps of `c`, one to
//! the landmarks (136 × t) and one to the shape-free texture (D × t, f32), so a frame costs
//! one small matrix–vector product each, a copy of the background, and the piecewise-affine
//! warp of the texture into the shape.

use crate::geometry::warp::ReferenceFrame;
use crate::geometry::{Pose, Shape};
use image::RgbImage;
use nalgebra::{DMatrix, DVector, Point2};
use std::cell::RefCell;

/// Linear maps from `c` to the reference-frame shape and to the texture.
#[derive(Clone, Debug)]
pub(crate) struct Synthesiser {
    /// Reference shape for `c = 0` (interleaved x, y).
    pub shape_offset: DVector<f64>,
    /// 2·n_landmarks × t.
    pub shape_basis: DMatrix<f64>,
    /// Texture (RGB 0–255) for `c = 0`.
    pub texture_offset: Vec<f32>,
    /// D × t, column-major.
    pub texture_basis: Vec<f32>,
    pub modes: usize,
}

thread_local! {
    static SCRATCH: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

impl Synthesiser {
    /// The shape in the normalised reference frame for `c` (shorter `c` is zero-padded,
    /// longer is cut).
    pub(crate) fn reference_shape(&self, c: &DVector<f64>) -> Shape {
        let mut v = self.shape_offset.clone();
        for j in 0..self.modes.min(c.len()) {
            v.axpy(c[j], &self.shape_basis.column(j), 1.0);
        }
        Shape::from_vector(&v)
    }

    /// Landmarks in image pixels for `(c, pose)`.
    pub fn shape_px(&self, c: &DVector<f64>, pose: &Pose) -> Shape {
        let r = self.reference_shape(c);
        let (a, b) = pose.ab();
        Shape {
            points: r
                .points
                .iter()
                .map(|p| {
                    Point2::new(
                        a * p.x - b * p.y + pose.tx_px,
                        b * p.x + a * p.y + pose.ty_px,
                    )
                })
                .collect(),
        }
    }

    /// The texture for `c` into `out` (length D).
    pub(crate) fn texture_into(&self, c: &DVector<f64>, out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(&self.texture_offset);
        let d = self.texture_offset.len();
        for j in 0..self.modes.min(c.len()) {
            let cj = c[j] as f32;
            let col = &self.texture_basis[j * d..(j + 1) * d];
            for (o, &v) in out.iter_mut().zip(col) {
                *o += cj * v;
            }
        }
    }

    /// Draws the frame for `(c, pose)` over `background` into `out` (resized only if its size
    /// differs from the background's). Reuses per-thread scratch buffers: no allocation once
    /// warm.
    pub fn render_into(
        &self,
        frame: &ReferenceFrame,
        background: &RgbImage,
        c: &DVector<f64>,
        pose: &Pose,
        out: &mut RgbImage,
    ) {
        self.render_blended_into(frame, background, c, pose, None, out)
    }

    /// Draws an already made `texture` (from [`texture_into`](Self::texture_into), perhaps
    /// moved along one mode's column) at `shape` (image pixels) over `background` into `out`,
    /// as float RGB values not rounded to bytes (`background` and `out`: `3 × width × height`
    /// floats): for callers that tell apart many small variations of one frame.
    pub(crate) fn draw_texture_f32(
        frame: &ReferenceFrame,
        background: &[f32],
        texture: &[f32],
        shape: &Shape,
        (width, height): (usize, usize),
        out: &mut [f32],
    ) {
        out.copy_from_slice(background);
        SCRATCH.with(|s| {
            let (_, grid) = &mut *s.borrow_mut();
            grid.resize(3 * frame.width * frame.height, 0.0);
            frame.fill_grid(texture, grid);
            frame.draw_f32(grid, shape, width, height, out);
        });
    }

    /// The texture's change for a unit change of mode `j` (length D).
    pub(crate) fn texture_column(&self, j: usize) -> &[f32] {
        let d = self.texture_offset.len();
        &self.texture_basis[j * d..(j + 1) * d]
    }

    /// [`render_into`](Self::render_into), the face blended over `background` by `alpha`
    /// (per reference-grid cell, `ReferenceFrame::edge_alpha`) when given.
    pub fn render_blended_into(
        &self,
        frame: &ReferenceFrame,
        background: &RgbImage,
        c: &DVector<f64>,
        pose: &Pose,
        alpha: Option<&[f32]>,
        out: &mut RgbImage,
    ) {
        if out.dimensions() != background.dimensions() {
            *out = background.clone();
        } else {
            out.as_mut().copy_from_slice(background.as_raw());
        }
        let shape = self.shape_px(c, pose);
        SCRATCH.with(|s| {
            let (tex, grid) = &mut *s.borrow_mut();
            self.texture_into(c, tex);
            grid.resize(3 * frame.width * frame.height, 0.0);
            frame.fill_grid(tex, grid);
            match alpha {
                Some(a) => frame.draw_blended(grid, a, &shape, out),
                None => frame.draw(grid, &shape, out),
            }
        });
    }
}
