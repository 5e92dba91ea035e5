//! The image pyramid of the coarse-to-fine search: each level halves the previous one with a
//! 2×2 box filter, and landmarks move between levels by `coarse = f·fine + (f − 1)/2` (pixel
//! centres at integer coordinates, `f = 2^-level`).

use crate::geometry::Shape;
use image::RgbImage;
use nalgebra::Point2;

/// Smallest side a pyramid level may have; coarser levels are not built.
pub(crate) const MIN_SIDE_PX: u32 = 16;

/// Half-size image, each pixel the mean of a 2×2 block.
pub(crate) fn half(img: &RgbImage) -> RgbImage {
    let (w, h) = ((img.width() / 2).max(1), (img.height() / 2).max(1));
    let (sw, sh) = (img.width(), img.height());
    let src = img.as_raw();
    let mut out = RgbImage::new(w, h);
    let dst: &mut [u8] = out.as_mut();
    for y in 0..h {
        let (y0, y1) = ((2 * y).min(sh - 1), (2 * y + 1).min(sh - 1));
        for x in 0..w {
            let (x0, x1) = ((2 * x).min(sw - 1), (2 * x + 1).min(sw - 1));
            for k in 0..3 {
                // Offsets in usize: a u32 product overflows on frames above 37837 px square.
                let at = |xx: u32, yy: u32| {
                    src[(yy as usize * sw as usize + xx as usize) * 3 + k] as u32
                };
                let s = at(x0, y0) + at(x1, y0) + at(x0, y1) + at(x1, y1);
                dst[(y as usize * w as usize + x as usize) * 3 + k] = ((s + 2) / 4) as u8;
            }
        }
    }
    out
}

/// The image and its halvings: `levels` images at most, fewer if a side would drop below
/// `MIN_SIDE_PX`. Index 0 is the full image.
pub fn build(img: &RgbImage, levels: usize) -> Vec<RgbImage> {
    let mut out = vec![img.clone()];
    while out.len() < levels.max(1) {
        let last = out.last().unwrap();
        if last.width() / 2 < MIN_SIDE_PX || last.height() / 2 < MIN_SIDE_PX {
            break;
        }
        out.push(half(last));
    }
    out
}

/// Scale factor of pyramid level `level` (1, ½, ¼, …).
pub(crate) fn level_scale(level: usize) -> f64 {
    0.5f64.powi(level as i32)
}

/// Full-resolution landmarks to level `level`'s pixel coordinates.
pub(crate) fn to_level(shape: &Shape, level: usize) -> Shape {
    let f = level_scale(level);
    let o = (f - 1.0) / 2.0;
    Shape {
        points: shape
            .points
            .iter()
            .map(|p| Point2::new(f * p.x + o, f * p.y + o))
            .collect(),
    }
}

/// Level `level`'s pixel coordinates back to full resolution.
pub(crate) fn from_level(shape: &Shape, level: usize) -> Shape {
    let f = level_scale(level);
    let o = (f - 1.0) / 2.0;
    Shape {
        points: shape
            .points
            .iter()
            .map(|p| Point2::new((p.x - o) / f, (p.y - o) / f))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_coordinates_round_trip() {
        let s = Shape::from_xy(&[(10.0, 20.0), (3.5, 7.25)]);
        for l in 0..4 {
            let back = from_level(&to_level(&s, l), l);
            assert!(back.mean_distance(&s) < 1e-12);
        }
    }

    #[test]
    fn halving_a_bright_block_keeps_it_at_the_mapped_place() {
        let mut img = RgbImage::new(40, 40);
        for y in 20..24 {
            for x in 10..14 {
                img.put_pixel(x, y, image::Rgb([200, 200, 200]));
            }
        }
        let h = half(&img);
        assert_eq!(h.dimensions(), (20, 20));
        // Block centre (11.5, 21.5) maps to (5.5, 10.5): pixels 5..=6, 10..=11 are bright.
        let c = to_level(&Shape::from_xy(&[(11.5, 21.5)]), 1).points[0];
        assert!((c.x - 5.5).abs() < 1e-12 && (c.y - 10.5).abs() < 1e-12);
        assert_eq!(h.get_pixel(5, 10)[0], 200);
        assert_eq!(h.get_pixel(6, 11)[0], 200);
        assert_eq!(h.get_pixel(4, 10)[0], 0);
    }

    #[test]
    fn pyramid_stops_before_a_side_gets_too_small() {
        let img = RgbImage::new(70, 40);
        let p = build(&img, 5);
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].dimensions(), (35, 20));
    }
}
