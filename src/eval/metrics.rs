//! Objective metrics shared by every evaluation: PSNR and SSIM over a frame or a region,
//! landmark error, and lip-aperture correlation. One implementation for all callers.

use crate::geometry::blur::{blur_in_place, gaussian_taps};
pub use crate::geometry::hull::convex_hull;
use crate::geometry::hull::hull_mask;
use crate::geometry::{landmarks, Shape};
use image::RgbImage;
use std::ops::Range;

/// PSNR reported for identical images (keeps JSON finite).
pub(crate) const PSNR_CAP_DB: f64 = 100.0;

/// An axis-aligned pixel rectangle `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left edge (inclusive), pixels.
    pub x0: u32,
    /// Top edge (inclusive), pixels.
    pub y0: u32,
    /// Right edge (exclusive), pixels.
    pub x1: u32,
    /// Bottom edge (exclusive), pixels.
    pub y1: u32,
}

impl Rect {
    /// The whole of a `width × height` image.
    pub fn full(width: u32, height: u32) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// This rectangle clipped to a `width × height` image.
    pub fn clipped(self, width: u32, height: u32) -> Rect {
        Rect {
            x0: self.x0.min(width),
            y0: self.y0.min(height),
            x1: self.x1.min(width),
            y1: self.y1.min(height),
        }
    }

    /// Pixels inside the rectangle.
    pub fn area(&self) -> u64 {
        (self.x1.saturating_sub(self.x0)) as u64 * (self.y1.saturating_sub(self.y0)) as u64
    }
}

/// The box around the 20 mouth landmarks, grown by `margin` (a fraction of the mouth width).
pub fn mouth_rect(shape: &Shape, margin: f64, width: u32, height: u32) -> Rect {
    let pts = &shape.points
        [landmarks::MOUTH.start.min(shape.len())..landmarks::MOUTH.end.min(shape.len())];
    if pts.is_empty() {
        return Rect::full(width, height);
    }
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
    }
    let m = margin * (x1 - x0);
    let c = |v: f64, hi: u32| v.clamp(0.0, hi as f64) as u32;
    Rect {
        x0: c((x0 - m).floor(), width),
        y0: c((y0 - m).floor(), height),
        x1: c((x1 + m).ceil() + 1.0, width),
        y1: c((y1 + m).ceil() + 1.0, height),
    }
}

/// Sum of squared differences over RGB in `r`, and the number of values summed.
fn sse(a: &RgbImage, b: &RgbImage, r: Rect) -> (f64, u64) {
    let r = r.clipped(a.width().min(b.width()), a.height().min(b.height()));
    let mut s = 0.0;
    for y in r.y0..r.y1 {
        for x in r.x0..r.x1 {
            let (pa, pb) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            for k in 0..3 {
                let d = pa[k] as f64 - pb[k] as f64;
                s += d * d;
            }
        }
    }
    (s, r.area() * 3)
}

/// PSNR in dB (peak 255) of a mean squared error; capped for a perfect match.
pub fn psnr_from_mse(mse: f64) -> f64 {
    if mse <= 0.0 {
        PSNR_CAP_DB
    } else {
        (10.0 * (255.0 * 255.0 / mse).log10()).min(PSNR_CAP_DB)
    }
}

/// PSNR in dB over the whole frame (RGB, peak 255). Images must have the same size.
pub fn psnr_db(a: &RgbImage, b: &RgbImage) -> f64 {
    psnr_rect_db(a, b, Rect::full(a.width(), a.height()))
}

/// PSNR in dB inside `r`.
pub fn psnr_rect_db(a: &RgbImage, b: &RgbImage, r: Rect) -> f64 {
    let (s, n) = sse(a, b, r);
    psnr_from_mse(if n == 0 { 0.0 } else { s / n as f64 })
}

/// PSNR in dB over the pixels where `mask(x, y)` holds.
pub fn psnr_masked_db(a: &RgbImage, b: &RgbImage, mask: impl Fn(u32, u32) -> bool) -> f64 {
    let (mut s, mut n) = (0.0, 0u64);
    for y in 0..a.height().min(b.height()) {
        for x in 0..a.width().min(b.width()) {
            if mask(x, y) {
                let (pa, pb) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
                for k in 0..3 {
                    let d = pa[k] as f64 - pb[k] as f64;
                    s += d * d;
                }
                n += 3;
            }
        }
    }
    psnr_from_mse(if n == 0 { 0.0 } else { s / n as f64 })
}

/// PSNR of a whole sequence: the MSE pooled over every frame (optionally a region per frame).
pub fn sequence_psnr_db(
    a: &[RgbImage],
    b: &[RgbImage],
    region: Option<&dyn Fn(usize) -> Rect>,
) -> f64 {
    let (mut s, mut n) = (0.0, 0u64);
    for (k, (fa, fb)) in a.iter().zip(b).enumerate() {
        let r = region.map_or(Rect::full(fa.width(), fa.height()), |f| f(k));
        let (ds, dn) = sse(fa, fb, r);
        s += ds;
        n += dn;
    }
    psnr_from_mse(if n == 0 { 0.0 } else { s / n as f64 })
}

/// A pixel's luma (BT.601 weights, 0–255).
fn pixel_luma(p: &image::Rgb<u8>) -> f64 {
    0.299 * p.0[0] as f64 + 0.587 * p.0[1] as f64 + 0.114 * p.0[2] as f64
}

fn luma(img: &RgbImage, r: Rect) -> (Vec<f64>, usize, usize) {
    let (w, h) = ((r.x1 - r.x0) as usize, (r.y1 - r.y0) as usize);
    let mut out = Vec::with_capacity(w * h);
    for y in r.y0..r.y1 {
        for x in r.x0..r.x1 {
            out.push(pixel_luma(img.get_pixel(x, y)));
        }
    }
    (out, w, h)
}

/// Sum of squared luma (BT.601) differences over the pixels where `mask` (row-major, one
/// flag a pixel of `a`) holds, and the pixels summed. Panics if the images' sizes differ or
/// the mask is not one flag a pixel (a caller's mistake, not bad input).
pub fn masked_luma_sse(a: &RgbImage, b: &RgbImage, mask: &[bool]) -> (f64, u64) {
    assert_eq!(a.dimensions(), b.dimensions(), "images of different sizes");
    assert_eq!(mask.len(), (a.width() * a.height()) as usize, "mask size");
    let (mut s, mut n) = (0.0, 0u64);
    for ((pa, pb), &inside) in a.pixels().zip(b.pixels()).zip(mask) {
        if inside {
            let d = pixel_luma(pa) - pixel_luma(pb);
            s += d * d;
            n += 1;
        }
    }
    (s, n)
}

/// SSIM's Gaussian window (σ = 1.5, 11 taps, edges clamped), as in Wang et al.
fn gauss(v: &[f64], w: usize, h: usize) -> Vec<f64> {
    let mut out = v.to_vec();
    blur_in_place(&mut out, w, h, 1, &gaussian_taps(1.5));
    out
}

/// Mean SSIM on luma over the whole frame (Wang, Bovik, Sheikh & Simoncelli 2004; Gaussian
/// window σ = 1.5, K1 = 0.01, K2 = 0.03). 1 means identical.
pub fn ssim(a: &RgbImage, b: &RgbImage) -> f64 {
    ssim_rect(a, b, Rect::full(a.width(), a.height()))
}

/// Mean SSIM inside `r`.
pub fn ssim_rect(a: &RgbImage, b: &RgbImage, r: Rect) -> f64 {
    let map = ssim_map(a, b, r);
    if map.is_empty() {
        return 1.0;
    }
    map.iter().sum::<f64>() / map.len() as f64
}

/// SSIM at every pixel of `r` (clipped to both images), row by row; empty if nothing is left.
fn ssim_map(a: &RgbImage, b: &RgbImage, r: Rect) -> Vec<f64> {
    let r = r.clipped(a.width().min(b.width()), a.height().min(b.height()));
    if r.area() == 0 {
        return Vec::new();
    }
    let (la, w, h) = luma(a, r);
    let (lb, _, _) = luma(b, r);
    let aa: Vec<f64> = la.iter().map(|v| v * v).collect();
    let bb: Vec<f64> = lb.iter().map(|v| v * v).collect();
    let ab: Vec<f64> = la.iter().zip(&lb).map(|(x, y)| x * y).collect();
    let (ma, mb) = (gauss(&la, w, h), gauss(&lb, w, h));
    let (saa, sbb, sab) = (gauss(&aa, w, h), gauss(&bb, w, h), gauss(&ab, w, h));
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    (0..la.len())
        .map(|i| {
            let (mx, my) = (ma[i], mb[i]);
            let vx = (saa[i] - mx * mx).max(0.0);
            let vy = (sbb[i] - my * my).max(0.0);
            let cxy = sab[i] - mx * my;
            ((2.0 * mx * my + c1) * (2.0 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))
        })
        .collect()
}

/// The pixels of a `width × height` image inside the convex hull of a shape's landmarks: its
/// bounding box, and for each pixel of the box (row by row) whether its centre is inside.
#[derive(Clone, Debug)]
pub struct HullRegion {
    /// The hull's bounding box, clipped to the image.
    pub rect: Rect,
    /// Row by row over `rect`: inside the hull.
    pub inside: Vec<bool>,
}

impl HullRegion {
    /// The region of `shape`'s hull in a `width × height` image (the whole image for fewer
    /// than 3 distinct landmarks).
    pub fn of_shape(shape: &Shape, width: u32, height: u32) -> HullRegion {
        let m = hull_mask(&shape.points, width, height);
        HullRegion {
            rect: Rect {
                x0: m.x0,
                y0: m.y0,
                x1: m.x1,
                y1: m.y1,
            },
            inside: m.inside,
        }
    }

    /// Pixels inside the hull.
    pub fn pixels(&self) -> u64 {
        self.inside.iter().filter(|&&i| i).count() as u64
    }

    /// Sum of squared luma (BT.601) differences inside the hull, and the pixels summed.
    pub fn luma_sse(&self, a: &RgbImage, b: &RgbImage) -> (f64, u64) {
        let r = self.rect;
        if r.x1 > a.width().min(b.width()) || r.y1 > a.height().min(b.height()) {
            return (0.0, 0);
        }
        let (la, _, _) = luma(a, r);
        let (lb, _, _) = luma(b, r);
        let (mut s, mut n) = (0.0, 0u64);
        for ((x, y), &inside) in la.iter().zip(&lb).zip(&self.inside) {
            if inside {
                s += (x - y) * (x - y);
                n += 1;
            }
        }
        (s, n)
    }

    /// Luma PSNR in dB inside the hull (peak 255).
    pub fn psnr_luma_db(&self, a: &RgbImage, b: &RgbImage) -> f64 {
        let (s, n) = self.luma_sse(a, b);
        psnr_from_mse(if n == 0 { 0.0 } else { s / n as f64 })
    }

    /// Mean SSIM (as [`ssim`]) over the pixels inside the hull, the windows computed on its
    /// bounding box; 1 for an empty region.
    pub fn ssim(&self, a: &RgbImage, b: &RgbImage) -> f64 {
        let map = ssim_map(a, b, self.rect);
        if map.len() != self.inside.len() {
            return 1.0;
        }
        let (mut s, mut n) = (0.0, 0usize);
        for (v, &inside) in map.iter().zip(&self.inside) {
            if inside {
                s += v;
                n += 1;
            }
        }
        if n == 0 {
            1.0
        } else {
            s / n as f64
        }
    }
}

/// PSNR in dB from a pooled sum of squared differences over `n` values (capped; `NaN` for
/// none).
pub fn psnr_of_sse(sse: f64, n: u64) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        psnr_from_mse(sse / n as f64)
    }
}

/// Pearson correlation of two equally long series (0 when either is constant).
pub(crate) fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return 0.0;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    if saa <= 1e-18 || sbb <= 1e-18 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Mean point-to-point distance in pixels over the landmarks in `points`, across frames.
pub(crate) fn landmark_error_px(a: &[Shape], b: &[Shape], points: Range<usize>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (sa, sb) in a.iter().zip(b) {
        for i in points.clone() {
            if i < sa.len() && i < sb.len() {
                s += (sa.points[i] - sb.points[i]).norm();
                n += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        s / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;
    use nalgebra::Point2;

    fn gradient(w: u32, h: u32, shift: u8) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            Rgb([(x * 3 % 256) as u8, (y * 5 % 256) as u8, shift])
        })
    }

    #[test]
    fn identical_images_give_capped_psnr_and_unit_ssim() {
        let a = gradient(40, 30, 7);
        assert_eq!(psnr_db(&a, &a), PSNR_CAP_DB);
        assert!((ssim(&a, &a) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn psnr_matches_hand_calculation() {
        let a = RgbImage::from_pixel(10, 10, Rgb([100, 100, 100]));
        let b = RgbImage::from_pixel(10, 10, Rgb([110, 100, 100]));
        // MSE = 100 / 3 over RGB values.
        let expected = 10.0 * (255.0f64 * 255.0 / (100.0 / 3.0)).log10();
        assert!((psnr_db(&a, &b) - expected).abs() < 1e-9);
    }

    #[test]
    fn ssim_falls_with_noise() {
        let a = gradient(64, 48, 0);
        let mut b = a.clone();
        let mut c = a.clone();
        for (i, p) in b.pixels_mut().enumerate() {
            p.0[1] = p.0[1].wrapping_add(((i * 7919) % 11) as u8);
        }
        for (i, p) in c.pixels_mut().enumerate() {
            p.0[1] = p.0[1].wrapping_add(((i * 7919) % 61) as u8);
        }
        let (sb, sc) = (ssim(&a, &b), ssim(&a, &c));
        assert!(sb < 1.0 && sc < sb, "{sb} {sc}");
    }

    #[test]
    fn hull_region_covers_the_polygon_and_measures_only_inside_it() {
        let pts = [
            (10.0, 10.0),
            (30.0, 10.0),
            (30.0, 30.0),
            (10.0, 30.0),
            (20.0, 20.0),
        ];
        let shape = Shape {
            points: pts.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
        };
        let hull = convex_hull(&shape.points);
        assert_eq!(hull.len(), 4, "{hull:?}");
        let r = HullRegion::of_shape(&shape, 64, 48);
        let n = r.pixels();
        assert!((380..=441).contains(&n), "{n}");
        // A difference outside the hull leaves the face figures untouched.
        let a = gradient(64, 48, 0);
        let mut b = a.clone();
        for y in 0..48 {
            for x in 40..64 {
                b.get_pixel_mut(x, y).0 = [0, 0, 0];
            }
        }
        assert_eq!(r.psnr_luma_db(&a, &b), PSNR_CAP_DB);
        assert!((r.ssim(&a, &b) - 1.0).abs() < 1e-12);
        assert!(psnr_db(&a, &b) < 20.0);
        // One inside it is seen.
        b.get_pixel_mut(20, 20).0 = [255, 255, 255];
        assert!(r.psnr_luma_db(&a, &b) < 50.0);
        assert!(r.ssim(&a, &b) < 1.0);
    }

    #[test]
    fn pearson_of_linear_series_is_one() {
        let a: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let b: Vec<f64> = a.iter().map(|v| 3.0 * v - 2.0).collect();
        assert!((pearson(&a, &b) - 1.0).abs() < 1e-12);
        let c: Vec<f64> = a.iter().map(|v| -v).collect();
        assert!((pearson(&a, &c) + 1.0).abs() < 1e-12);
    }
}
