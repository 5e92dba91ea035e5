//! The paper's Figure 5 by the objective observer: a model trained on random frames,
//! truncated to each t, the test sentences resynthesised (project → truncate → render), and the
//! level at which a degraded original is as far from the original as the resynthesis is.
//!
//! Every degradation method × metric is tried on every test sentence (each degraded video
//! made once and measured by all metrics); the figure uses the observer whose levels for a
//! model vary least across sentences (the paper's reason for preferring method 4), among
//! those that tell the models apart (model means spanning at least
//! `MIN_DISCRIMINATING_RANGE_LEVEL`) — a degenerate observer that gives every video the
//! same level would otherwise win.

use super::degrade::{degrade_levels, Method, LEVEL_MAX};
use super::metrics::{mouth_rect, Rect};
use super::observer::{sample_sd, Metric, ObserverCurve};
use super::perceptual::results::ResultRow;
use super::resynth::{reachable_modes, resynthesise};
use super::EvalError;
use crate::corpus::{CorpusSource, Split};
use crate::geometry::Shape;
use crate::model::{AppearanceModel, TrainOptions};
use image::RgbImage;
use rayon::prelude::*;
use serde::Serialize;

/// An observer must spread the models' mean levels over at least this many levels to be
/// chosen (see the module docs).
pub(crate) const MIN_DISCRIMINATING_RANGE_LEVEL: f64 = 3.0;
/// The paper's mode counts for Figure 5.
pub const PAPER_MODES: [usize; 7] = [1, 2, 3, 6, 14, 67, 207];
/// Margin of the mouth rectangle, as a fraction of the mouth width.
pub(crate) const MOUTH_MARGIN: f64 = 0.3;

/// What Figure 5 is run with.
#[derive(Clone, Debug)]
pub struct QualityOptions {
    /// Mode counts t.
    pub modes: Vec<usize>,
    /// Training images, drawn at random from the train split.
    pub images: usize,
    /// Reference-frame pixels of the textures.
    pub pixels: usize,
    /// Seed of the random draws (the same seed gives the same figures).
    pub seed: u64,
    /// Degradations the observer may use.
    pub methods: Vec<Method>,
    /// Spacing of the observer curves' levels.
    pub level_step: f64,
    /// Use at most this many test sentences (all when `None`).
    pub max_sentences: Option<usize>,
}

impl Default for QualityOptions {
    fn default() -> Self {
        QualityOptions {
            modes: PAPER_MODES.to_vec(),
            images: 1000,
            pixels: crate::model::MAX_DEFAULT_PIXELS,
            seed: 0,
            methods: Method::ALL.to_vec(),
            level_step: 1.0,
            max_sentences: None,
        }
    }
}

/// One observer's consistency across the test sentences.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObserverSpread {
    /// The degradation method's name.
    pub method: String,
    /// The image metric's name.
    pub metric: String,
    /// Per t, the sample s.d. of the level across sentences; then the mean over t.
    pub mean_sd_level: f64,
    /// Largest minus smallest of the per-t mean levels.
    pub range_of_means_level: f64,
    /// Per t, the mean level over sentences.
    pub mean_level_by_t: Vec<f64>,
}

/// One point of Figure 5.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QualityPoint {
    /// Combined modes of the resynthesis.
    pub t: usize,
    /// Fraction of the combined variance the first t modes capture.
    pub variance_fraction: f64,
    /// Mean slider level the viewers (or the observer) matched.
    pub mean_level: f64,
    /// Standard error of the mean over sentences.
    pub se_level: f64,
    /// Per sentence, in [`QualityFigure::sentences`] order.
    pub levels: Vec<f64>,
}

/// Figure 5's numbers and the observer table behind them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QualityFigure {
    /// Training images of the model.
    pub images: usize,
    /// Modes of the trained model.
    pub model_modes: usize,
    /// Ids of the test sentences.
    pub sentences: Vec<String>,
    /// The degradation method's name.
    pub method: String,
    /// The image metric's name.
    pub metric: String,
    /// How the observers (method × metric) agree.
    pub observers: Vec<ObserverSpread>,
    /// One point a mode count.
    pub points: Vec<QualityPoint>,
}

/// The box around the mouth over all of a sentence's frames.
pub(crate) fn sentence_mouth_rect(shapes: &[Shape], width: u32, height: u32) -> Rect {
    let mut r: Option<Rect> = None;
    for s in shapes {
        let m = mouth_rect(s, MOUTH_MARGIN, width, height);
        r = Some(match r {
            None => m,
            Some(a) => Rect {
                x0: a.x0.min(m.x0),
                y0: a.y0.min(m.y0),
                x1: a.x1.max(m.x1),
                y1: a.y1.max(m.y1),
            },
        });
    }
    r.unwrap_or(Rect::full(width, height))
}

/// Levels `[method][metric][t]` for one sentence's resynthesised videos.
fn sentence_levels(
    reference: &[RgbImage],
    tests: &[Vec<RgbImage>],
    methods: &[Method],
    metrics: &[Metric],
    step: f64,
    seed: u64,
) -> Vec<Vec<Vec<f64>>> {
    let n_levels = (LEVEL_MAX / step - 1e-9).ceil() as usize;
    let test_d: Vec<Vec<f64>> = metrics
        .iter()
        .map(|m| tests.par_iter().map(|t| m.distance(reference, t)).collect())
        .collect();
    methods
        .iter()
        .map(|&method| {
            // One degraded video per level, measured by every metric.
            let levels: Vec<f64> = (0..=n_levels)
                .map(|i| (i as f64 * step).min(LEVEL_MAX))
                .collect();
            let videos = degrade_levels(reference, method, &levels, seed);
            let per_level: Vec<Vec<f64>> = videos
                .par_iter()
                .map(|d| metrics.iter().map(|m| m.distance(reference, d)).collect())
                .collect();
            metrics
                .iter()
                .enumerate()
                .map(|(mi, &metric)| {
                    let samples = (0..=n_levels)
                        .map(|i| ((i as f64 * step).min(LEVEL_MAX), per_level[i][mi]))
                        .collect();
                    let curve = ObserverCurve::from_samples(reference, metric, samples);
                    test_d[mi]
                        .iter()
                        .map(|&d| curve.level_at_distance(d))
                        .collect()
                })
                .collect()
        })
        .collect()
}

/// Runs Figure 5 on a corpus (see the module docs). `progress(done, total)` is called after
/// each test sentence.
pub fn quality_figure(
    corpus: &dyn CorpusSource,
    opts: &QualityOptions,
    progress: &dyn Fn(usize, usize),
) -> Result<(QualityFigure, Vec<ResultRow>), EvalError> {
    if opts.modes.is_empty() || opts.modes.contains(&0) {
        return Err(EvalError::Invalid(format!(
            "--modes {:?} (expected mode counts of at least 1)",
            opts.modes
        )));
    }
    if opts.methods.is_empty() {
        return Err(EvalError::Invalid("no degradation methods".into()));
    }
    if !(opts.level_step > 0.0 && opts.level_step <= LEVEL_MAX) {
        return Err(EvalError::Invalid(format!(
            "level step {}",
            opts.level_step
        )));
    }
    let mut test = corpus.split_indices(Split::Test);
    if test.is_empty() {
        return Err(EvalError::Invalid(
            "the corpus has no test sentences (split \"test\")".into(),
        ));
    }
    if let Some(m) = opts.max_sentences {
        test.truncate(m.max(1));
    }
    let train = TrainOptions {
        modes: opts.modes.iter().copied().max(),
        pixels: Some(opts.pixels),
        max_images: Some(opts.images),
        seed: opts.seed,
        ..TrainOptions::default()
    };
    let model = AppearanceModel::train(corpus, &train).map_err(EvalError::Training)?;
    let ts = reachable_modes(&model, &opts.modes);
    let cumulative = model.info().combined_cumulative_variance;
    let (w, h) = (model.width(), model.height());

    let mut names = Vec::new();
    // table[sentence][method][metric][t]
    let mut table = Vec::new();
    for (k, &i) in test.iter().enumerate() {
        let s = corpus.load(i).map_err(|source| EvalError::Sentence {
            sentence: i.to_string(),
            source,
        })?;
        if s.frames.is_empty() {
            return Err(EvalError::Invalid(format!(
                "sentence {}: no frames",
                s.info.id
            )));
        }
        let mouth = sentence_mouth_rect(&s.shapes, w, h);
        let metrics = [
            Metric::Psnr,
            Metric::Ssim,
            Metric::MouthPsnr(mouth),
            Metric::MouthSsim(mouth),
        ];
        let videos: Vec<Vec<RgbImage>> =
            resynthesise(&model, &s.info.id, &s.frames, &s.shapes, &ts)?
                .into_iter()
                .map(|v| v.frames)
                .collect();
        table.push(sentence_levels(
            &s.frames,
            &videos,
            &opts.methods,
            &metrics,
            opts.level_step,
            opts.seed,
        ));
        names.push(s.info.id.clone());
        progress(k + 1, test.len());
    }
    let metric_names = ["psnr", "ssim", "mouth-psnr", "mouth-ssim"];
    let mut observers = Vec::new();
    for (mi, method) in opts.methods.iter().enumerate() {
        for (ki, metric) in metric_names.iter().enumerate() {
            let by_t: Vec<Vec<f64>> = (0..ts.len())
                .map(|ti| table.iter().map(|s| s[mi][ki][ti]).collect())
                .collect();
            let means: Vec<f64> = by_t
                .iter()
                .map(|v| v.iter().sum::<f64>() / v.len() as f64)
                .collect();
            let sds: Vec<f64> = by_t.iter().map(|v| sample_sd(v)).collect();
            let (lo, hi) = means
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &m| {
                    (a.min(m), b.max(m))
                });
            observers.push(ObserverSpread {
                method: method.as_str().to_string(),
                metric: metric.to_string(),
                mean_sd_level: sds.iter().sum::<f64>() / sds.len().max(1) as f64,
                range_of_means_level: if ts.is_empty() { 0.0 } else { hi - lo },
                mean_level_by_t: means,
            });
        }
    }
    let discriminating: Vec<usize> = (0..observers.len())
        .filter(|&o| observers[o].range_of_means_level >= MIN_DISCRIMINATING_RANGE_LEVEL)
        .collect();
    let pool: Vec<usize> = if discriminating.is_empty() {
        (0..observers.len()).collect()
    } else {
        discriminating
    };
    let best = *pool
        .iter()
        .min_by(|&&a, &&b| {
            observers[a]
                .mean_sd_level
                .total_cmp(&observers[b].mean_sd_level)
        })
        .expect("at least one observer");
    let (bm, bk) = (best / metric_names.len(), best % metric_names.len());
    let points: Vec<QualityPoint> = ts
        .iter()
        .enumerate()
        .map(|(ti, &t)| {
            let levels: Vec<f64> = table.iter().map(|s| s[bm][bk][ti]).collect();
            let n = levels.len() as f64;
            QualityPoint {
                t,
                variance_fraction: cumulative.get(t - 1).copied().unwrap_or(1.0),
                mean_level: levels.iter().sum::<f64>() / n,
                se_level: sample_sd(&levels) / n.sqrt(),
                levels,
            }
        })
        .collect();
    let viewer = format!(
        "observer-{}-{}",
        observers[best].method, observers[best].metric
    );
    let mut rows = Vec::new();
    for (si, name) in names.iter().enumerate() {
        for p in &points {
            rows.push(ResultRow {
                viewer: format!("{viewer}-{name}"),
                trial: rows.len(),
                model: super::resynth::model_name(p.t),
                level: p.levels[si],
                unix_time_s: 0.0,
                response_s: 0.0,
            });
        }
    }
    Ok((
        QualityFigure {
            images: model.info().images,
            model_modes: model.n_modes(),
            sentences: names,
            method: observers[best].method.clone(),
            metric: observers[best].metric.clone(),
            observers,
            points,
        },
        rows,
    ))
}

impl QualityFigure {
    /// `t,variance_fraction,mean_level,se_level` per point.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t,variance_fraction,mean_level,se_level\n");
        for p in &self.points {
            s.push_str(&format!(
                "{},{:.5},{:.3},{:.3}\n",
                p.t, p.variance_fraction, p.mean_level, p.se_level
            ));
        }
        s
    }

    /// The observer table as CSV: `method,metric,mean_sd_level,range_of_means_level`.
    pub fn observers_csv(&self) -> String {
        let mut s = String::from("method,metric,mean_sd_level,range_of_means_level,chosen\n");
        for o in &self.observers {
            s.push_str(&format!(
                "{},{},{:.3},{:.3},{}\n",
                o.method,
                o.metric,
                o.mean_sd_level,
                o.range_of_means_level,
                o.method == self.method && o.metric == self.metric
            ));
        }
        s
    }
}
