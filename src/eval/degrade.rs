//! The paper's four ways of degrading a reference video (section 3): Gaussian spatial blur,
//! temporal blur, a low-pass morphological filter, and temporal warping. Each takes a level
//! on the paper's slider scale, 15 = untouched, 0 = worst, degrading monotonically in between.

use crate::geometry::blur::{blur_image, gaussian_taps};
use image::RgbImage;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::fmt;
use std::str::FromStr;

/// The top of the slider scale: the reference untouched.
pub const LEVEL_MAX: f64 = 15.0;
/// Gaussian blur σ at level 0, as a fraction of the smaller image side.
pub(crate) const BLUR_SIGMA_MAX_FRACTION: f64 = 0.05;
/// Temporal blur σ at level 0, in frames.
pub(crate) const TEMPORAL_SIGMA_MAX_FRAME: f64 = 4.0;
/// Largest structuring-element radius at level 0, as a fraction of the smaller image side.
pub(crate) const MORPH_RADIUS_MAX_FRACTION: f64 = 0.04;
/// Temporal warp at level 0: the largest time jitter, in frames.
pub(crate) const WARP_JITTER_MAX_FRAME: f64 = 3.0;
/// Temporal warp at level 0: each frame is held for this many frames (the frame rate falls by
/// this factor).
pub(crate) const WARP_HOLD_PERIOD_FRAME: f64 = 4.0;

/// A way of degrading the reference video.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Method 1: Gaussian spatial blur of every frame.
    GaussianBlur,
    /// Method 2: Gaussian blur along the time axis.
    TemporalBlur,
    /// Method 3: alternating open–close by a growing square (a low-pass morphological filter).
    Morphological,
    /// Method 4: resampling the time axis with a growing smooth jitter and frame hold.
    TemporalWarp,
}

impl Method {
    /// Every method, in the paper's order.
    pub const ALL: [Method; 4] = [
        Method::GaussianBlur,
        Method::TemporalBlur,
        Method::Morphological,
        Method::TemporalWarp,
    ];

    /// The name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::GaussianBlur => "blur",
            Method::TemporalBlur => "temporal-blur",
            Method::Morphological => "morph",
            Method::TemporalWarp => "warp",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Method, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                format!("unknown degradation method {s:?} (expected blur, temporal-blur, morph or warp)")
            })
    }
}

/// How strong the degradation is at `level`: 0 at level 15, 1 at level 0 (clamped).
pub(crate) fn strength(level: f64) -> f64 {
    if level.is_nan() {
        return 0.0;
    }
    ((LEVEL_MAX - level) / LEVEL_MAX).clamp(0.0, 1.0)
}

/// Degrades `frames` by `method` at `level` (0..=15, 15 = identity). `seed` fixes the random
/// jitter of the temporal warp (the other methods are not random); the same seed gives the
/// same jitter pattern at every level, only scaled, so the distortion grows monotonically.
pub fn degrade(frames: &[RgbImage], method: Method, level: f64, seed: u64) -> Vec<RgbImage> {
    let s = strength(level);
    if s == 0.0 || frames.is_empty() {
        return frames.to_vec();
    }
    match method {
        Method::GaussianBlur => {
            let side = frames[0].width().min(frames[0].height()) as f64;
            let sigma = s * BLUR_SIGMA_MAX_FRACTION * side;
            frames.par_iter().map(|f| blur_image(f, sigma)).collect()
        }
        Method::TemporalBlur => temporal_blur(frames, s * TEMPORAL_SIGMA_MAX_FRAME),
        Method::Morphological => {
            let side = frames[0].width().min(frames[0].height()) as f64;
            let radius = s * MORPH_RADIUS_MAX_FRACTION * side;
            frames
                .par_iter()
                .map(|f| morph_low_pass(f, radius))
                .collect()
        }
        Method::TemporalWarp => {
            let map = warp_map(frames.len(), s, seed);
            map.into_iter().map(|k| frames[k].clone()).collect()
        }
    }
}

/// [`degrade`] at each of `levels`, the same frames as one call a level. The morphological
/// filter is a chain (the filter at radius r + 1 is one more open–close of the one at r), so
/// here it is run once per frame up to the largest radius and every level read off the chain;
/// the other methods simply degrade once a level.
pub(crate) fn degrade_levels(
    frames: &[RgbImage],
    method: Method,
    levels: &[f64],
    seed: u64,
) -> Vec<Vec<RgbImage>> {
    if method != Method::Morphological || frames.is_empty() {
        return levels
            .iter()
            .map(|&l| degrade(frames, method, l, seed))
            .collect();
    }
    let side = frames[0].width().min(frames[0].height()) as f64;
    let radii: Vec<f64> = levels
        .iter()
        .map(|&l| strength(l) * MORPH_RADIUS_MAX_FRACTION * side)
        .collect();
    let top = radii.iter().fold(0.0f64, |a, &r| a.max(r)).floor() as usize + 1;
    // per frame, per level
    let per_frame: Vec<Vec<RgbImage>> = frames
        .par_iter()
        .map(|img| {
            let (w, h) = (img.width() as usize, img.height() as usize);
            let mut outs: Vec<RgbImage> = radii.iter().map(|_| img.clone()).collect();
            for c in 0..3 {
                let mut chain: Vec<Vec<u8>> = vec![img.pixels().map(|p| p.0[c]).collect()];
                for r in 1..=top {
                    let next = open_close(&chain[r - 1], w, h, r);
                    chain.push(next);
                }
                for (out, &radius) in outs.iter_mut().zip(&radii) {
                    if radius < 1e-3 {
                        continue;
                    }
                    let r0 = radius.floor() as usize;
                    let frac = radius - r0 as f64;
                    let (cur, next) = (&chain[r0], &chain[r0 + 1]);
                    for (i, px) in out.pixels_mut().enumerate() {
                        px.0[c] =
                            ((1.0 - frac) * cur[i] as f64 + frac * next[i] as f64).round() as u8;
                    }
                }
            }
            outs
        })
        .collect();
    (0..levels.len())
        .map(|l| per_frame.iter().map(|f| f[l].clone()).collect())
        .collect()
}

/// Gaussian blur along time with clamped ends.
fn temporal_blur(frames: &[RgbImage], sigma_frame: f64) -> Vec<RgbImage> {
    if sigma_frame < 1e-3 {
        return frames.to_vec();
    }
    let taps = gaussian_taps(sigma_frame);
    let r = (taps.len() - 1) as isize;
    let k: Vec<f64> = (-r..=r).map(|i| taps[i.unsigned_abs()]).collect();
    let n = frames.len() as isize;
    (0..n)
        .map(|t| {
            let (w, h) = frames[t as usize].dimensions();
            let mut acc = vec![0.0f64; w as usize * h as usize * 3];
            for (j, kj) in k.iter().enumerate() {
                let src = &frames[(t + j as isize - r).clamp(0, n - 1) as usize];
                for (a, v) in acc.iter_mut().zip(src.as_raw()) {
                    *a += kj * *v as f64;
                }
            }
            let raw = acc
                .into_iter()
                .map(|v| v.round().clamp(0.0, 255.0) as u8)
                .collect();
            RgbImage::from_raw(w, h, raw).expect("buffer has w*h*3 values")
        })
        .collect()
}

/// Running min (`max == false`) or max over a window of `2r + 1` values of `line` (the
/// window cut at the ends), by van Herk / Gil–Werman: a constant number of comparisons per
/// value whatever `r`. Min and max of 8-bit values are exact, so the filter works on bytes.
fn running_extreme(line: &[u8], r: usize, max: bool, out: &mut [u8]) {
    let pick = |a: u8, b: u8| if max { a.max(b) } else { a.min(b) };
    let neutral = if max { u8::MIN } else { u8::MAX };
    let (n, k) = (line.len(), 2 * r + 1);
    // Padded by r neutral values each side, rounded up to whole blocks of k.
    let len = (n + 2 * r).div_ceil(k) * k;
    let at = |i: usize| {
        if i >= r && i - r < n {
            line[i - r]
        } else {
            neutral
        }
    };
    let mut g = vec![neutral; len];
    let mut h = vec![neutral; len];
    for b in (0..len).step_by(k) {
        g[b] = at(b);
        for i in b + 1..b + k {
            g[i] = pick(g[i - 1], at(i));
        }
        h[b + k - 1] = at(b + k - 1);
        for i in (b..b + k - 1).rev() {
            h[i] = pick(h[i + 1], at(i));
        }
    }
    // Output x covers padded indices x ..= x + 2r.
    for (x, o) in out.iter_mut().enumerate().take(n) {
        *o = pick(h[x], g[x + 2 * r]);
    }
}

/// Running min (`max == false`) or max over a (2r+1)-square, separably, edges cut.
fn square_extreme(plane: &[u8], w: usize, h: usize, r: usize, max: bool) -> Vec<u8> {
    let mut tmp = vec![0u8; w * h];
    for y in 0..h {
        running_extreme(
            &plane[y * w..(y + 1) * w],
            r,
            max,
            &mut tmp[y * w..(y + 1) * w],
        );
    }
    let mut out = vec![0u8; w * h];
    let (mut col, mut res) = (vec![0u8; h], vec![0u8; h]);
    for x in 0..w {
        for y in 0..h {
            col[y] = tmp[y * w + x];
        }
        running_extreme(&col, r, max, &mut res);
        for y in 0..h {
            out[y * w + x] = res[y];
        }
    }
    out
}

/// Open then close by a (2r+1)-square: removes bright then dark detail smaller than the square.
fn open_close(plane: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let opened = square_extreme(&square_extreme(plane, w, h, r, false), w, h, r, true);
    square_extreme(&square_extreme(&opened, w, h, r, true), w, h, r, false)
}

/// Alternating sequential open–close filter up to a (possibly fractional) radius: the filter
/// of radius ⌊r⌋ blended with the one of radius ⌊r⌋ + 1, so the level moves smoothly.
fn morph_low_pass(img: &RgbImage, radius: f64) -> RgbImage {
    if radius < 1e-3 {
        return img.clone();
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let r0 = radius.floor() as usize;
    let frac = radius - r0 as f64;
    let mut out = img.clone();
    for c in 0..3 {
        let mut cur: Vec<u8> = img.pixels().map(|p| p.0[c]).collect();
        for r in 1..=r0 {
            cur = open_close(&cur, w, h, r);
        }
        let next = open_close(&cur, w, h, r0 + 1);
        for (i, px) in out.pixels_mut().enumerate() {
            px.0[c] = ((1.0 - frac) * cur[i] as f64 + frac * next[i] as f64).round() as u8;
        }
    }
    out
}

/// The source frame shown at each output frame for a temporal warp of strength `s` (0..=1).
/// The time axis is first jittered by a smooth wave (three seeded sinusoids, periods 8–40
/// frames) of amplitude `s · WARP_JITTER_MAX_FRAME`, then pulled back towards the last
/// multiple of `WARP_HOLD_PERIOD_FRAME` by the fraction `s` (at `s = 1` every frame is held
/// for the whole period). Each frame's displacement from its own time grows with `s`.
///
/// Like every temporal degradation, its effect by a frame metric saturates once the
/// displacement exceeds the time over which the video changes appreciably.
pub(crate) fn warp_map(n_frames: usize, s: f64, seed: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let waves: Vec<(f64, f64)> = (0..3)
        .map(|_| {
            let period = rng.random_range(8.0..40.0);
            let phase = rng.random_range(0.0..std::f64::consts::TAU);
            (std::f64::consts::TAU / period, phase)
        })
        .collect();
    let amplitude = s * WARP_JITTER_MAX_FRAME;
    let last = n_frames.saturating_sub(1) as f64;
    (0..n_frames)
        .map(|k| {
            let t = k as f64;
            let noise = waves
                .iter()
                .map(|(om, ph)| (om * t + ph).sin())
                .sum::<f64>()
                / 3.0;
            let u = t + amplitude * noise;
            let held = u - s * u.rem_euclid(WARP_HOLD_PERIOD_FRAME);
            held.round().clamp(0.0, last) as usize
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.as_str().parse::<Method>().unwrap(), m);
        }
        assert!("sharpen".parse::<Method>().is_err());
    }

    #[test]
    fn running_extreme_matches_the_direct_window() {
        let line: Vec<u8> = (0..23).map(|i| ((i * 37) % 17) as u8).collect();
        for r in 0..6 {
            let mut fast = vec![0u8; line.len()];
            running_extreme(&line, r, false, &mut fast);
            let direct: Vec<u8> = (0..line.len())
                .map(|x| {
                    let (lo, hi) = (x.saturating_sub(r), (x + r).min(line.len() - 1));
                    *line[lo..=hi].iter().min().unwrap()
                })
                .collect();
            assert_eq!(fast, direct, "r = {r}");
            running_extreme(&line, r, true, &mut fast);
            let direct_max: Vec<u8> = (0..line.len())
                .map(|x| {
                    let (lo, hi) = (x.saturating_sub(r), (x + r).min(line.len() - 1));
                    *line[lo..=hi].iter().max().unwrap()
                })
                .collect();
            assert_eq!(fast, direct_max, "r = {r}");
        }
    }

    #[test]
    fn degrade_levels_matches_one_degrade_a_level() {
        let frames: Vec<RgbImage> = (0..2)
            .map(|k| {
                RgbImage::from_fn(40, 32, |x, y| {
                    image::Rgb([((x * 7 + y * 3 + k) % 256) as u8, ((x * y) % 200) as u8, 90])
                })
            })
            .collect();
        let levels = [0.0, 3.5, 10.0, 15.0];
        for m in Method::ALL {
            let all = degrade_levels(&frames, m, &levels, 4);
            for (l, got) in levels.iter().zip(&all) {
                assert!(*got == degrade(&frames, m, *l, 4), "{m} at level {l}");
            }
        }
    }

    #[test]
    fn warp_at_zero_strength_is_the_identity_map() {
        assert_eq!(warp_map(30, 0.0, 9), (0..30).collect::<Vec<_>>());
        assert!(warp_map(30, 1.0, 9) != (0..30).collect::<Vec<_>>());
    }
}
