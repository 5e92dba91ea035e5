//! A picture of what the first combined modes do: one row a mode, columns c_k = −2, 0, +2
//! standard deviations (all other parameters zero) rendered at the model's mean pose, cropped
//! to the face.

use crate::model::params::FrameParams;
use crate::model::AppearanceModel;
use image::RgbImage;
use nalgebra::DVector;
use rayon::prelude::*;

/// The standard deviations each row shows.
pub const GRID_SD: [f64; 3] = [-2.0, 0.0, 2.0];

/// The grid of the first `count` modes (fewer if the model has fewer), one row a mode and a
/// column per [`GRID_SD`], each cell the face's bounding box (over every cell) grown by 10%.
pub fn modes_grid(model: &AppearanceModel, count: usize) -> RgbImage {
    let k = count
        .min(model.n_modes())
        .max(1)
        .min(model.n_modes().max(1));
    let t = model.n_modes();
    let pose = model.mean_pose();
    let cells: Vec<(RgbImage, crate::geometry::Shape)> = (0..k)
        .flat_map(|m| GRID_SD.iter().map(move |&sd| (m, sd)))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&(m, sd)| {
            let mut c = DVector::zeros(t);
            if m < t {
                c[m] = sd * model.mode_sd()[m];
            }
            let shape = model.shape_of(&c, &pose);
            (model.render(&FrameParams { pose, c }), shape)
        })
        .collect();
    let (w, h) = (model.width(), model.height());
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (_, s) in &cells {
        for p in &s.points {
            x0 = x0.min(p.x);
            y0 = y0.min(p.y);
            x1 = x1.max(p.x);
            y1 = y1.max(p.y);
        }
    }
    let m = 0.1 * (x1 - x0).max(y1 - y0);
    let cx0 = (x0 - m).floor().clamp(0.0, w as f64 - 1.0) as u32;
    let cy0 = (y0 - m).floor().clamp(0.0, h as f64 - 1.0) as u32;
    let cx1 = ((x1 + m).ceil() as u32).clamp(cx0 + 1, w);
    let cy1 = ((y1 + m).ceil() as u32).clamp(cy0 + 1, h);
    let (cw, ch) = (cx1 - cx0, cy1 - cy0);
    let gap = 4;
    let cols = GRID_SD.len() as u32;
    let mut out = RgbImage::from_pixel(
        cols * cw + (cols - 1) * gap,
        k as u32 * ch + (k as u32 - 1) * gap,
        image::Rgb([255, 255, 255]),
    );
    for (i, (img, _)) in cells.iter().enumerate() {
        let (r, c) = (i as u32 / cols, i as u32 % cols);
        let crop = image::imageops::crop_imm(img, cx0, cy0, cw, ch).to_image();
        image::imageops::replace(
            &mut out,
            &crop,
            (c * (cw + gap)) as i64,
            (r * (ch + gap)) as i64,
        );
    }
    out
}
