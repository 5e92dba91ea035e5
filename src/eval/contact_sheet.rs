//! Contact sheets: a captioned grid of frames, with the landmarks drawn on request — the
//! quickest way to see whether a sequence articulates what its labels say.

use super::EvalError;
use crate::geometry::Shape;
use crate::phonetics::Alignment;
use image::{imageops, Rgb, RgbImage};
use plotters::prelude::*;
use std::path::Path;

/// One cell of a sheet.
pub struct SheetCell<'a> {
    /// The frame.
    pub frame: &'a RgbImage,
    /// The text above it.
    pub caption: String,
    /// Landmarks to draw over the frame (pixel coordinates of the frame).
    pub shape: Option<&'a Shape>,
}

const CAPTION_H: u32 = 18;

/// Lays `cells` out `cols` to a row, each frame scaled to `cell_width` pixels wide, with its
/// caption above it.
pub fn contact_sheet(
    cells: &[SheetCell],
    cols: usize,
    cell_width: u32,
) -> Result<RgbImage, EvalError> {
    let first = cells
        .first()
        .ok_or_else(|| EvalError::Invalid("a contact sheet needs at least one frame".into()))?;
    let cols = cols.clamp(1, cells.len());
    let scale = cell_width as f64 / first.frame.width().max(1) as f64;
    let cell_h = (first.frame.height() as f64 * scale).round() as u32;
    let rows = cells.len().div_ceil(cols) as u32;
    let (w, h) = (cols as u32 * cell_width, rows * (cell_h + CAPTION_H));
    let mut sheet = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    for (i, cell) in cells.iter().enumerate() {
        let (cx, cy) = (
            (i % cols) as u32 * cell_width,
            (i / cols) as u32 * (cell_h + CAPTION_H) + CAPTION_H,
        );
        let mut small = imageops::resize(
            cell.frame,
            cell_width,
            cell_h,
            imageops::FilterType::Triangle,
        );
        if let Some(shape) = cell.shape {
            for p in &shape.points {
                let (x, y) = ((p.x * scale).round() as i64, (p.y * scale).round() as i64);
                for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                    let (px, py) = (x + dx, y + dy);
                    if px >= 0 && py >= 0 && (px as u32) < cell_width && (py as u32) < cell_h {
                        small.put_pixel(px as u32, py as u32, Rgb([40, 230, 60]));
                    }
                }
            }
        }
        imageops::replace(&mut sheet, &small, cx as i64, cy as i64);
    }
    super::plot::register_font();
    {
        let backend = BitMapBackend::with_buffer(sheet.as_mut(), (w, h));
        let root = backend.into_drawing_area();
        let style = ("sans-serif", 13).into_font().color(&BLACK);
        for (i, cell) in cells.iter().enumerate() {
            let (cx, cy) = (
                (i % cols) as i32 * cell_width as i32,
                (i / cols) as i32 * (cell_h + CAPTION_H) as i32,
            );
            root.draw_text(&cell.caption, &style, (cx + 4, cy + 2))
                .map_err(|e| EvalError::Invalid(format!("drawing a caption: {e}")))?;
        }
        root.present()
            .map_err(|e| EvalError::Invalid(format!("drawing the sheet: {e}")))?;
    }
    Ok(sheet)
}

/// Writes a contact sheet PNG atomically.
pub(crate) fn write_contact_sheet(
    path: &Path,
    cells: &[SheetCell],
    cols: usize,
    cell_width: u32,
) -> Result<(), EvalError> {
    let sheet = contact_sheet(cells, cols, cell_width)?;
    Ok(crate::media::write_png(path, &sheet)?)
}

/// A contact sheet of the frames at the middle of each phone of `alignment` (silences left
/// out, frames at `fps`), each captioned with its frame and phone and cropped to the face: the
/// landmark box of `face` grown by a tenth of its width. Ten to a row, 120 pixels wide.
pub fn write_phone_sheet(
    path: &Path,
    frames: &[RgbImage],
    face: &Shape,
    alignment: &Alignment,
    fps: f64,
) -> Result<(), EvalError> {
    let (x0, y0, x1, y1) = face.bounds();
    let m = 0.1 * (x1 - x0);
    let (w, h) = frames.first().map_or((1, 1), |f| f.dimensions());
    let cx = (x0 - m).clamp(0.0, w as f64 - 1.0) as u32;
    let cy = (y0 - m).clamp(0.0, h as f64 - 1.0) as u32;
    let cw = ((x1 + m).min(w as f64) as u32).saturating_sub(cx).max(1);
    let ch = ((y1 + m).min(h as f64) as u32).saturating_sub(cy).max(1);
    let crops: Vec<RgbImage> = frames
        .iter()
        .map(|f| imageops::crop_imm(f, cx, cy, cw, ch).to_image())
        .collect();
    let cells: Vec<SheetCell> = alignment
        .segments
        .iter()
        .filter(|s| !s.phone.is_silence())
        .filter_map(|s| {
            let k = (s.mid_s() * fps).floor() as usize;
            crops.get(k).map(|f| SheetCell {
                frame: f,
                caption: format!("{k} /{}/", s.phone),
                shape: None,
            })
        })
        .collect();
    write_contact_sheet(path, &cells, 10, 120)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_has_one_cell_per_frame_in_rows() {
        let f = RgbImage::from_pixel(90, 72, Rgb([10, 20, 30]));
        let cells: Vec<SheetCell> = (0..5)
            .map(|i| SheetCell {
                frame: &f,
                caption: format!("/{i}/"),
                shape: None,
            })
            .collect();
        let sheet = contact_sheet(&cells, 3, 45).unwrap();
        assert_eq!(sheet.dimensions(), (135, 2 * (36 + CAPTION_H)));
        // A frame pixel, and the empty sixth cell stays white.
        assert_eq!(sheet.get_pixel(20, CAPTION_H + 20).0, [10, 20, 30]);
        assert_eq!(
            sheet.get_pixel(130, 36 + 2 * CAPTION_H + 10).0,
            [255, 255, 255]
        );
        assert!(contact_sheet(&[], 3, 45).is_err());
    }
}
