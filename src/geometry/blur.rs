//! Separable Gaussian blur, the one implementation behind the fitter's coarse pyramid levels
//! (images and model textures), the paper's blur degradation and SSIM's window.
//!
//! With taps `k[0..=r]` (`k[0]` the centre, `gaussian_taps`) a pass computes, along rows and
//! then along columns, `y[x] = k[0]·v[x] + Σᵢ k[i]·(v[x − i] + v[x + i])`, the edges clamped.
//! Each pass works a whole row at a time (one multiply–add a tap over a contiguous slice), which
//! the compiler vectorises.

use image::RgbImage;
use std::ops::{Add, AddAssign, Mul};

/// A sample type the blur works in (`f32` for images, `f64` for textures and statistics).
pub(crate) trait Sample:
    Copy + Default + Add<Output = Self> + Mul<Output = Self> + AddAssign
{
    /// `v` rounded to this type.
    fn from_f64(v: f64) -> Self;
}

impl Sample for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
}

impl Sample for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
}

/// Normalised Gaussian taps `k[0..=r]` (one side, `k[0]` the centre) for deviation `sigma`,
/// radius `r = max(⌈3σ⌉, 1)`: `k[i] ∝ exp(−i²/2σ²)`, `k[0] + 2 Σ k[1..] = 1`.
pub(crate) fn gaussian_taps(sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil().max(1.0) as usize;
    let mut k: Vec<f64> = (0..=r)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let sum = k[0] + 2.0 * k[1..].iter().sum::<f64>();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}

/// Blurs `buf`, `h` rows of `w` pixels of `channels` interleaved values, in place with the
/// one-sided `taps` ([`gaussian_taps`]); edges clamped. Nothing happens to an empty buffer.
pub(crate) fn blur_in_place<T: Sample>(
    buf: &mut [T],
    w: usize,
    h: usize,
    channels: usize,
    taps: &[f64],
) {
    let c = channels;
    if w == 0 || h == 0 || c == 0 || taps.is_empty() {
        return;
    }
    assert_eq!(buf.len(), w * h * c, "buffer of {w}x{h}x{c} values");
    let k: Vec<T> = taps.iter().map(|&v| T::from_f64(v)).collect();
    let r = k.len() - 1;
    let stride = w * c;
    // Rows: each padded by clamping, then accumulated tap by tap.
    let mut padded = vec![T::default(); (w + 2 * r) * c];
    let mut acc = vec![T::default(); stride];
    for y in 0..h {
        let row = &mut buf[y * stride..(y + 1) * stride];
        for x in 0..w + 2 * r {
            let xs = x.saturating_sub(r).min(w - 1);
            padded[x * c..(x + 1) * c].copy_from_slice(&row[xs * c..(xs + 1) * c]);
        }
        for (a, &v) in acc.iter_mut().zip(&padded[r * c..]) {
            *a = k[0] * v;
        }
        for (i, &kv) in k.iter().enumerate().skip(1) {
            let left = &padded[(r - i) * c..];
            let right = &padded[(r + i) * c..];
            for ((a, &l), &rt) in acc.iter_mut().zip(left).zip(right) {
                *a += kv * (l + rt);
            }
        }
        row.copy_from_slice(&acc);
    }
    // Columns: each output row a weighted sum of clamped input rows.
    let src = buf.to_vec();
    let line = |yy: usize| &src[yy * stride..(yy + 1) * stride];
    for y in 0..h {
        for (a, &v) in acc.iter_mut().zip(line(y)) {
            *a = k[0] * v;
        }
        for (i, &kv) in k.iter().enumerate().skip(1) {
            let (up, down) = (line(y.saturating_sub(i)), line((y + i).min(h - 1)));
            for ((a, &u), &d) in acc.iter_mut().zip(up).zip(down) {
                *a += kv * (u + d);
            }
        }
        buf[y * stride..(y + 1) * stride].copy_from_slice(&acc);
    }
}

/// `img` blurred by a Gaussian of deviation `sigma` pixels (a copy when `sigma` is not
/// positive), in `f32`, rounded back to 8 bits.
pub(crate) fn blur_image(img: &RgbImage, sigma: f64) -> RgbImage {
    if !(sigma > 0.0) {
        return img.clone();
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut buf: Vec<f32> = img.as_raw().iter().map(|&v| v as f32).collect();
    blur_in_place(&mut buf, w, h, 3, &gaussian_taps(sigma));
    let raw = buf
        .iter()
        .map(|a| a.round().clamp(0.0, 255.0) as u8)
        .collect();
    RgbImage::from_raw(img.width(), img.height(), raw).expect("same size")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taps_sum_to_one_over_both_sides() {
        for sigma in [0.3, 1.5, 7.0] {
            let k = gaussian_taps(sigma);
            assert!((k[0] + 2.0 * k[1..].iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert_eq!(k.len(), (3.0 * sigma).ceil().max(1.0) as usize + 1);
        }
    }

    #[test]
    fn blur_keeps_a_flat_image_and_spreads_an_edge_symmetrically() {
        let flat = RgbImage::from_pixel(20, 10, image::Rgb([90, 120, 200]));
        assert_eq!(blur_image(&flat, 2.0), flat);
        // A dark/bright step between x = 9 and 10: blurred values mirror about the edge.
        let step = RgbImage::from_fn(20, 4, |x, _| image::Rgb([if x < 10 { 0 } else { 200 }; 3]));
        let b = blur_image(&step, 1.5);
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
    fn an_impulse_spreads_as_the_outer_product_of_the_taps() {
        let (w, h) = (15, 11);
        let mut buf = vec![0.0f64; w * h];
        buf[5 * w + 7] = 1.0;
        let k = gaussian_taps(1.2);
        blur_in_place(&mut buf, w, h, 1, &k);
        for (dy, dx) in [(0, 0), (1, 2), (3, 1)] {
            let v = buf[(5 + dy) * w + 7 + dx];
            assert!((v - k[dy] * k[dx]).abs() < 1e-15, "{dy} {dx}: {v}");
        }
        assert!((buf.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
}
