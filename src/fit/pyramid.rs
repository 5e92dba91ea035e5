//! The image pyramid of the coarse-to-fine search: each level halves the previous one with a
//! 2×2 box filter, and landmarks move between levels by `coarse = f·fine + (f − 1)/2` (pixel
//! centres at integer coordinates, `f = 2^-level`).

use crate::geometry::Shape;
use image::RgbImage;
use nalgebra::Point2;

/// Smallest side a pyramid level may have; coarser levels are not built.
pub const MIN_SIDE_PX: u32 = 16;

/// Half-size image, each pixel the mean of a 2×2 block.
pub fn half(img: &RgbImage) -> RgbImage {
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
                let at = |xx: u32, yy: u32| src[((yy * sw + xx) * 3) as usize + k] as u32;
                let s = at(x0, y0) + at(x1, y0) + at(x0, y1) + at(x1, y1);
                dst[((y * w + x) * 3) as usize + k] = ((s + 2) / 4) as u8;
            }
        }
    }
    out
}

/// The image and its halvings: `levels` images at most, fewer if a side would drop below
/// [`MIN_SIDE_PX`]. Index 0 is the full image.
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

/// Normalised Gaussian taps `k[0..=r]` (one side, `k[0]` the centre) for deviation `sigma`,
/// radius `r = ⌈3σ⌉`.
pub fn gaussian_taps(sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil().max(1.0) as usize;
    let mut k: Vec<f64> = (0..=r)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let sum = k[0] + 2.0 * k[1..].iter().sum::<f64>();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}

/// Separable Gaussian blur of a `3 × w × h` interleaved buffer in place (edges clamped).
pub fn blur_rgb(buf: &mut [f64], w: usize, h: usize, sigma: f64) {
    if !(sigma > 0.0) || w == 0 || h == 0 {
        return;
    }
    let k = gaussian_taps(sigma);
    let mut tmp = vec![0.0; buf.len()];
    for y in 0..h {
        let row = &buf[y * w * 3..(y + 1) * w * 3];
        let out = &mut tmp[y * w * 3..(y + 1) * w * 3];
        for x in 0..w {
            for c in 0..3 {
                let mut acc = k[0] * row[x * 3 + c];
                for (i, &kv) in k.iter().enumerate().skip(1) {
                    let xl = x.saturating_sub(i);
                    let xr = (x + i).min(w - 1);
                    acc += kv * (row[xl * 3 + c] + row[xr * 3 + c]);
                }
                out[x * 3 + c] = acc;
            }
        }
    }
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let at = |yy: usize| tmp[(yy * w + x) * 3 + c];
                let mut acc = k[0] * at(y);
                for (i, &kv) in k.iter().enumerate().skip(1) {
                    acc += kv * (at(y.saturating_sub(i)) + at((y + i).min(h - 1)));
                }
                buf[(y * w + x) * 3 + c] = acc;
            }
        }
    }
}

/// `img` blurred by a Gaussian of deviation `sigma` pixels (a copy when `sigma` is 0).
/// Rows then columns, in `f32`, edges clamped.
pub fn blur(img: &RgbImage, sigma: f64) -> RgbImage {
    if !(sigma > 0.0) {
        return img.clone();
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let k: Vec<f32> = gaussian_taps(sigma).iter().map(|&v| v as f32).collect();
    let r = k.len() - 1;
    let src = img.as_raw();
    // Horizontal pass into a padded row, then into `tmp`.
    let mut tmp = vec![0f32; w * h * 3];
    let mut row = vec![0f32; (w + 2 * r) * 3];
    for y in 0..h {
        let s = &src[y * w * 3..(y + 1) * w * 3];
        for x in 0..w + 2 * r {
            let xs = x.saturating_sub(r).min(w - 1);
            for c in 0..3 {
                row[x * 3 + c] = s[xs * 3 + c] as f32;
            }
        }
        let out = &mut tmp[y * w * 3..(y + 1) * w * 3];
        for (x, o) in out.chunks_exact_mut(3).enumerate() {
            let centre = (x + r) * 3;
            for c in 0..3 {
                let mut acc = k[0] * row[centre + c];
                for (i, &kv) in k.iter().enumerate().skip(1) {
                    acc += kv * (row[centre - 3 * i + c] + row[centre + 3 * i + c]);
                }
                o[c] = acc;
            }
        }
    }
    // Vertical pass, a whole row at a time.
    let stride = w * 3;
    let mut acc = vec![0f32; stride];
    let mut raw = vec![0u8; w * h * 3];
    for y in 0..h {
        let line = |yy: usize| &tmp[yy * stride..(yy + 1) * stride];
        for (a, &v) in acc.iter_mut().zip(line(y)) {
            *a = k[0] * v;
        }
        for (i, &kv) in k.iter().enumerate().skip(1) {
            let (up, down) = (line(y.saturating_sub(i)), line((y + i).min(h - 1)));
            for ((a, &u), &d) in acc.iter_mut().zip(up).zip(down) {
                *a += kv * (u + d);
            }
        }
        for (o, &a) in raw[y * stride..(y + 1) * stride].iter_mut().zip(&acc) {
            *o = a.round().clamp(0.0, 255.0) as u8;
        }
    }
    RgbImage::from_raw(img.width(), img.height(), raw).expect("same size")
}

/// Scale factor of pyramid level `level` (1, ½, ¼, …).
pub fn level_scale(level: usize) -> f64 {
    0.5f64.powi(level as i32)
}

/// Full-resolution landmarks to level `level`'s pixel coordinates.
pub fn to_level(shape: &Shape, level: usize) -> Shape {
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
pub fn from_level(shape: &Shape, level: usize) -> Shape {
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
    fn blur_keeps_a_flat_image_and_spreads_an_edge_symmetrically() {
        let k = gaussian_taps(1.5);
        assert!((k[0] + 2.0 * k[1..].iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let flat = RgbImage::from_pixel(20, 10, image::Rgb([90, 120, 200]));
        assert_eq!(blur(&flat, 2.0), flat);
        // A dark/bright step between x = 9 and 10: blurred values mirror about the edge.
        let step = RgbImage::from_fn(20, 4, |x, _| image::Rgb([if x < 10 { 0 } else { 200 }; 3]));
        let b = blur(&step, 1.5);
        for d in 0..4 {
            let (l, r) = (
                b.get_pixel(9 - d, 2)[0] as i32,
                b.get_pixel(10 + d, 2)[0] as i32,
            );
            assert!((l + r - 200).abs() <= 1, "{d}: {l} {r}");
        }
        assert!(b.get_pixel(9, 2)[0] > 20 && b.get_pixel(10, 2)[0] < 180);
    }

    #[test]
    fn pyramid_stops_before_a_side_gets_too_small() {
        let img = RgbImage::new(70, 40);
        let p = build(&img, 5);
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].dimensions(), (35, 20));
    }
}
