//! The objective observer: for a test video, the slider level at which the degraded reference
//! is as far from the reference as the test video is, by a chosen metric. It fills the same
//! results file as people do, so `analyse` and the plots work without viewers.

use super::degrade::{degrade, Method, LEVEL_MAX};
use super::metrics::{self, Rect};
use super::perceptual::plan::PlanVideo;
use super::perceptual::results::ResultRow;
use image::RgbImage;
use std::fmt;

/// How the observer measures how far a sequence is from the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// PSNR pooled over every frame (farther = lower PSNR).
    Psnr,
    /// Mean SSIM over frames (farther = lower SSIM).
    Ssim,
    /// PSNR pooled over a mouth rectangle (see [`metrics::mouth_rect`]).
    MouthPsnr(Rect),
    /// Mean SSIM over a mouth rectangle.
    MouthSsim(Rect),
}

impl Metric {
    /// A short name for files and viewer ids: `psnr`, `ssim`, `mouth-psnr`, `mouth-ssim`.
    pub fn name(&self) -> &'static str {
        match self {
            Metric::Psnr => "psnr",
            Metric::Ssim => "ssim",
            Metric::MouthPsnr(_) => "mouth-psnr",
            Metric::MouthSsim(_) => "mouth-ssim",
        }
    }

    /// The distance of `b` from `a` over their common frames: −PSNR in dB for the PSNR
    /// metrics, 1 − mean SSIM for the SSIM ones. Larger means farther; identical gives the
    /// smallest value.
    pub fn distance(&self, a: &[RgbImage], b: &[RgbImage]) -> f64 {
        let n = a.len().min(b.len());
        let (a, b) = (&a[..n], &b[..n]);
        match *self {
            Metric::Psnr => -metrics::sequence_psnr_db(a, b, None),
            Metric::MouthPsnr(r) => -metrics::sequence_psnr_db(a, b, Some(&|_| r)),
            Metric::Ssim | Metric::MouthSsim(_) => {
                if n == 0 {
                    return 0.0;
                }
                let total: f64 = a
                    .iter()
                    .zip(b)
                    .map(|(fa, fb)| match *self {
                        Metric::MouthSsim(r) => metrics::ssim_rect(fa, fb, r),
                        _ => metrics::ssim(fa, fb),
                    })
                    .sum();
                1.0 - total / n as f64
            }
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Bisection steps inside the bracketing unit interval (2⁻⁸ of a level).
const BISECTION_STEPS: usize = 8;

/// The level (0..=15) whose degraded reference is as far from the reference as `test` is,
/// by `metric`. The distance is sampled at every whole level from 15 down; the first
/// interval where it reaches the test's distance is refined by bisection. A test farther
/// than level 0 gives 0; one as close as the reference itself gives 15.
pub fn observer_level(
    reference: &[RgbImage],
    test: &[RgbImage],
    method: Method,
    metric: Metric,
    seed: u64,
) -> f64 {
    let target = metric.distance(reference, test);
    let dist = |level: f64| metric.distance(reference, &degrade(reference, method, level, seed));
    let top = LEVEL_MAX as i64;
    let mut above = (LEVEL_MAX, dist(LEVEL_MAX));
    if target <= above.1 {
        return LEVEL_MAX;
    }
    for l in (0..top).rev() {
        let d = dist(l as f64);
        if d >= target {
            let (mut lo, mut hi) = (l as f64, above.0);
            for _ in 0..BISECTION_STEPS {
                let mid = 0.5 * (lo + hi);
                if dist(mid) >= target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return 0.5 * (lo + hi);
        }
        above = (l as f64, d);
    }
    0.0
}

/// The observer's verdict on each test video, as rows of a results file: viewer `viewer`,
/// trials numbered in order, time stamps zero (so the output is deterministic).
pub fn observer_results(
    reference: &[RgbImage],
    tests: &[PlanVideo],
    method: Method,
    metric: Metric,
    seed: u64,
    viewer: &str,
) -> Vec<ResultRow> {
    tests
        .iter()
        .enumerate()
        .map(|(trial, t)| ResultRow {
            viewer: viewer.to_string(),
            trial,
            model: t.model.clone(),
            level: observer_level(reference, &t.frames, method, metric, seed),
            unix_time_s: 0.0,
            response_s: 0.0,
        })
        .collect()
}
