//! The objective observer: for a test video, the slider level at which the degraded reference
//! is as far from the reference as the test video is, by a chosen metric. It fills the same
//! results file as people do, so `analyse` and the plots work without viewers.

use super::degrade::{degrade, Method, LEVEL_MAX};
use super::metrics::{self, Rect};
use super::perceptual::plan::PlanVideo;
use super::perceptual::results::ResultRow;
use image::RgbImage;
use rayon::prelude::*;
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

impl Metric {
    /// The same kind of metric with its mouth rectangle replaced by `mouth` (whole-frame
    /// metrics are returned unchanged), for applying one choice across sentences.
    pub(crate) fn with_mouth(self, mouth: Rect) -> Metric {
        match self {
            Metric::MouthPsnr(_) => Metric::MouthPsnr(mouth),
            Metric::MouthSsim(_) => Metric::MouthSsim(mouth),
            m => m,
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Spacing of the levels at which an [`ObserverCurve`] is sampled.
pub(crate) const CURVE_STEP_LEVEL: f64 = 0.5;

/// The distance of the degraded reference from the reference at levels 0, 0.5, …, 15, for one
/// reference, method, metric and seed. Built once, it judges any number of test videos at the
/// cost of one distance each.
pub struct ObserverCurve<'a> {
    reference: &'a [RgbImage],
    metric: Metric,
    /// `(level, distance)`, ascending in level.
    samples: Vec<(f64, f64)>,
}

impl<'a> ObserverCurve<'a> {
    /// Samples the curve (the degradations run in parallel).
    pub fn new(reference: &'a [RgbImage], method: Method, metric: Metric, seed: u64) -> Self {
        let n = (LEVEL_MAX / CURVE_STEP_LEVEL).round() as usize;
        let samples = (0..=n)
            .into_par_iter()
            .map(|i| {
                let level = i as f64 * CURVE_STEP_LEVEL;
                let d = metric.distance(reference, &degrade(reference, method, level, seed));
                (level, d)
            })
            .collect();
        ObserverCurve {
            reference,
            metric,
            samples,
        }
    }

    /// A curve from distances already measured (`(level, distance)`, ascending in level, the
    /// last at level 15), for callers that degrade once and measure several metrics.
    pub(crate) fn from_samples(
        reference: &'a [RgbImage],
        metric: Metric,
        samples: Vec<(f64, f64)>,
    ) -> Self {
        ObserverCurve {
            reference,
            metric,
            samples,
        }
    }

    /// The sampled `(level, distance)` pairs.
    pub fn samples(&self) -> &[(f64, f64)] {
        &self.samples
    }

    /// The level whose degraded reference is as far from the reference as `test` is: walking
    /// down from 15, the first interval where the distance reaches the test's, interpolated
    /// linearly. Farther than level 0 gives 0; as close as the reference itself gives 15.
    pub fn level(&self, test: &[RgbImage]) -> f64 {
        self.level_at_distance(self.metric.distance(self.reference, test))
    }

    /// As [`Self::level`], for a distance already measured.
    pub(crate) fn level_at_distance(&self, target: f64) -> f64 {
        let last = self.samples.len() - 1;
        if target <= self.samples[last].1 {
            return LEVEL_MAX;
        }
        for i in (0..last).rev() {
            let (lo, dlo) = self.samples[i];
            let (hi, dhi) = self.samples[i + 1];
            if dlo >= target {
                let f = if dlo > dhi {
                    (dlo - target) / (dlo - dhi)
                } else {
                    0.0
                };
                return lo + f.clamp(0.0, 1.0) * (hi - lo);
            }
        }
        0.0
    }
}

/// The level (0..=15) whose degraded reference is as far from the reference as `test` is,
/// by `metric` (see [`ObserverCurve::level`]). To judge several tests against one reference,
/// build one [`ObserverCurve`] instead.
pub fn observer_level(
    reference: &[RgbImage],
    test: &[RgbImage],
    method: Method,
    metric: Metric,
    seed: u64,
) -> f64 {
    ObserverCurve::new(reference, method, metric, seed).level(test)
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
    let curve = ObserverCurve::new(reference, method, metric, seed);
    tests
        .iter()
        .enumerate()
        .map(|(trial, t)| ResultRow {
            viewer: viewer.to_string(),
            trial,
            model: t.model.clone(),
            level: curve.level(&t.frames),
            unix_time_s: 0.0,
            response_s: 0.0,
        })
        .collect()
}

/// One sentence for [`observer_consistency`]: its reference video, the test videos (the same
/// model names in every sentence) and its mouth rectangle.
pub struct ObserverSentence {
    /// The original frames.
    pub reference: Vec<RgbImage>,
    /// The test videos to match against degradations of the original.
    pub tests: Vec<PlanVideo>,
    /// The mouth region (for the mouth metrics).
    pub mouth: Rect,
}

/// How consistent one observer (method + metric) is across sentences.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Consistency {
    /// The degradation method's name.
    pub method: String,
    /// The image metric's name.
    pub metric: String,
    /// Per model, the sample s.d. of its level across sentences; then the mean over models.
    /// Smaller is more consistent (the paper's criterion for preferring method 4).
    pub mean_sd_level: f64,
    /// Per model (in the first sentence's order): the mean level across sentences.
    pub mean_level_by_model: Vec<(String, f64)>,
}

/// Runs every `method × metric` observer on every sentence and reports, for each, the spread
/// of a model's level across sentences. Needs at least two sentences for a spread.
pub fn observer_consistency(
    sentences: &[ObserverSentence],
    methods: &[Method],
    metrics: &[Metric],
    seed: u64,
) -> Vec<Consistency> {
    let models: Vec<String> = sentences
        .first()
        .map(|s| s.tests.iter().map(|t| t.model.clone()).collect())
        .unwrap_or_default();
    let mut out = Vec::new();
    for &method in methods {
        for &metric in metrics {
            let curves: Vec<ObserverCurve> = sentences
                .iter()
                .map(|s| ObserverCurve::new(&s.reference, method, metric.with_mouth(s.mouth), seed))
                .collect();
            let levels: Vec<Vec<f64>> = models
                .iter()
                .map(|m| {
                    sentences
                        .iter()
                        .zip(&curves)
                        .filter_map(|(s, c)| {
                            let t = s.tests.iter().find(|t| &t.model == m)?;
                            Some(c.level(&t.frames))
                        })
                        .collect()
                })
                .collect();
            let sds: Vec<f64> = levels.iter().map(|l| sample_sd(l)).collect();
            out.push(Consistency {
                method: method.as_str().to_string(),
                metric: metric.name().to_string(),
                mean_sd_level: if sds.is_empty() {
                    0.0
                } else {
                    sds.iter().sum::<f64>() / sds.len() as f64
                },
                mean_level_by_model: models
                    .iter()
                    .zip(&levels)
                    .map(|(m, l)| (m.clone(), l.iter().sum::<f64>() / l.len().max(1) as f64))
                    .collect(),
            });
        }
    }
    out
}

/// Sample standard deviation (n − 1); 0 for fewer than two values.
pub(crate) fn sample_sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curve_interpolates_the_first_crossing_below_fifteen() {
        let reference: Vec<RgbImage> = Vec::new();
        let curve = ObserverCurve {
            reference: &reference,
            metric: Metric::Psnr,
            // Distance falls with level, but with a bump at level 1.
            samples: vec![
                (0.0, 10.0),
                (1.0, 12.0),
                (2.0, 6.0),
                (3.0, 2.0),
                (15.0, 0.0),
            ],
        };
        assert_eq!(curve.level_at_distance(0.0), 15.0);
        assert_eq!(curve.level_at_distance(4.0), 2.5);
        // 11 is first reached walking down at level 1 (12), between 1 and 2.
        assert!((curve.level_at_distance(11.0) - (1.0 + 1.0 / 6.0)).abs() < 1e-12);
        assert_eq!(curve.level_at_distance(20.0), 0.0);
    }
}
