//! Objective metrics shared by every evaluation: PSNR and SSIM over a frame or a region,
//! landmark error, and lip-aperture correlation. One implementation for all callers.

use crate::geometry::blur::{blur_in_place, gaussian_taps};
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

fn psnr_from_mse(mse: f64) -> f64 {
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
pub(crate) fn psnr_rect_db(a: &RgbImage, b: &RgbImage, r: Rect) -> f64 {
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

fn luma(img: &RgbImage, r: Rect) -> (Vec<f64>, usize, usize) {
    let (w, h) = ((r.x1 - r.x0) as usize, (r.y1 - r.y0) as usize);
    let mut out = Vec::with_capacity(w * h);
    for y in r.y0..r.y1 {
        for x in r.x0..r.x1 {
            let p = img.get_pixel(x, y).0;
            out.push(0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64);
        }
    }
    (out, w, h)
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
pub(crate) fn ssim_rect(a: &RgbImage, b: &RgbImage, r: Rect) -> f64 {
    let r = r.clipped(a.width().min(b.width()), a.height().min(b.height()));
    if r.area() == 0 {
        return 1.0;
    }
    let (la, w, h) = luma(a, r);
    let (lb, _, _) = luma(b, r);
    let aa: Vec<f64> = la.iter().map(|v| v * v).collect();
    let bb: Vec<f64> = lb.iter().map(|v| v * v).collect();
    let ab: Vec<f64> = la.iter().zip(&lb).map(|(x, y)| x * y).collect();
    let (ma, mb) = (gauss(&la, w, h), gauss(&lb, w, h));
    let (saa, sbb, sab) = (gauss(&aa, w, h), gauss(&bb, w, h), gauss(&ab, w, h));
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    let mut total = 0.0;
    for i in 0..la.len() {
        let (mx, my) = (ma[i], mb[i]);
        let vx = (saa[i] - mx * mx).max(0.0);
        let vy = (sbb[i] - my * my).max(0.0);
        let cxy = sab[i] - mx * my;
        total +=
            ((2.0 * mx * my + c1) * (2.0 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
    }
    total / la.len() as f64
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
    fn pearson_of_linear_series_is_one() {
        let a: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let b: Vec<f64> = a.iter().map(|v| 3.0 * v - 2.0).collect();
        assert!((pearson(&a, &b) - 1.0).abs() < 1e-12);
        let c: Vec<f64> = a.iter().map(|v| -v).collect();
        assert!((pearson(&a, &c) + 1.0).abs() < 1e-12);
    }
}
