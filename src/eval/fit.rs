//! `eval fit`: on a corpus's test sentences, start each frame's fit from its true landmarks
//! moved by a random similarity of relative size `p` (or from the mean shape in their box,
//! moved as menpofit moves it), and measure the point-to-point error.

use super::EvalError;
use crate::corpus::{CorpusSource, Split};
use crate::fit::{check_points, init, Fitter};
use crate::geometry::landmarks::interocular_px;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// A normalised error above this counts as diverged (the reference toolkit's convention).
pub const DIVERGED_NIE: f64 = 0.2;

/// Figures of `eval fit` (JSON keys as in the issue).
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitReport {
    /// Frames fitted.
    pub frames: usize,
    /// Mean point-to-point error, pixels.
    pub mean_error_px: f64,
    /// Median point-to-point error, pixels.
    pub median_error_px: f64,
    /// Mean error divided by the distance between the outer eye corners (points 37 and 46).
    pub mean_error_nie: f64,
    /// Share of frames with normalised error above [`DIVERGED_NIE`].
    pub diverged: f64,
    /// Frames whose normalised error is above [`DIVERGED_NIE`].
    pub diverged_frames: usize,
    /// Share of fits that failed their own quality test (residual over the limit).
    pub flagged: f64,
    /// Share of fits whose finest level did not settle below the step tolerance.
    pub not_converged: f64,
    /// Fits that failed the quality test and were recovered by the fallback (wider starts
    /// or the combined-model fit, [`crate::fit::FitOptions::fallback`]).
    pub recovered_frames: usize,
    /// Mean error of the perturbed starts, pixels.
    pub mean_initial_error_px: f64,
    /// Mean iterations a fit, all levels.
    pub mean_iterations: f64,
    /// Wall time a fit, milliseconds.
    pub ms_per_fit: f64,
    /// Relative size of the perturbation.
    pub perturb: f64,
    /// How the starts were made (`normal` or `menpofit`).
    pub perturb_style: init::PerturbStyle,
    /// Seed of the random draws (the same seed gives the same figures).
    pub seed: u64,
}

/// Per-frame outcome (`eval fit --per-frame` prints these).
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameError {
    /// Sentence index in the corpus and its id.
    pub sentence: usize,
    /// The sentence's id.
    pub sentence_id: String,
    /// The frame in its sentence, counted from 0.
    pub frame: usize,
    /// Error of the start, pixels.
    pub initial_px: f64,
    /// Error of the fit, pixels.
    pub error_px: f64,
    /// The fallback's fit was kept.
    pub recovered: bool,
    /// Error of the fit over the outer-eye-corner distance.
    pub error_nie: f64,
    /// Whether the fit passed its quality test.
    pub ok: bool,
    /// Whether the finest level settled below the step tolerance.
    pub converged: bool,
    /// The fit's relative residual (see [`crate::fit::FitResult::residual`]).
    pub residual: f64,
    /// Iterations, all levels.
    pub iterations: usize,
    /// The fitted landmarks, image pixels.
    #[serde(skip)]
    pub shape: crate::geometry::Shape,
}

/// Fits every test frame (or every frame, if the corpus has no test sentences) from its
/// perturbed truth (`style`); at most `max_frames` frames when given (evenly spaced). Timing
/// is wall time of the fits alone on one thread.
pub fn evaluate(
    fitter: &Fitter,
    corpus: &dyn CorpusSource,
    p: f64,
    style: init::PerturbStyle,
    seed: u64,
    max_frames: Option<usize>,
) -> Result<(FitReport, Vec<FrameError>), EvalError> {
    if !(0.0..=1.0).contains(&p) {
        return Err(EvalError::Invalid(format!(
            "invalid perturbation {p} (expected 0 to 1)"
        )));
    }
    let mut sents = corpus.split_indices(Split::Test);
    if sents.is_empty() {
        sents = (0..corpus.sentences().len()).collect();
    }
    let mut all: Vec<(usize, usize)> = Vec::new();
    for &s in &sents {
        for f in 0..corpus.sentences()[s].n_frames {
            all.push((s, f));
        }
    }
    if let Some(m) = max_frames {
        if m > 0 && m < all.len() {
            let n = all.len();
            all = (0..m).map(|i| all[i * n / m]).collect();
        }
    }
    if all.is_empty() {
        return Err(EvalError::Invalid("the corpus has no frames to fit".into()));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mean = fitter.model().mean_shape();
    let mut out = Vec::with_capacity(all.len());
    let mut secs = 0.0;
    let mut loaded: Option<(usize, crate::corpus::Sentence)> = None;
    for &(s, f) in &all {
        if loaded.as_ref().is_none_or(|l| l.0 != s) {
            loaded = Some((s, corpus.load(s)?));
        }
        let sent = &loaded.as_ref().unwrap().1;
        let name = format!("sentence {}, frame {f}", sent.info.id);
        let truth = sent
            .shapes
            .get(f)
            .ok_or_else(|| EvalError::Invalid(format!("{name}: no landmarks")))?;
        check_points(truth, &name)?;
        let img = sent
            .frames
            .get(f)
            .ok_or_else(|| EvalError::Invalid(format!("{name}: no image")))?;
        let start = match style {
            init::PerturbStyle::Normal => init::perturb(truth, p, &mut rng),
            init::PerturbStyle::Menpofit => init::perturb_menpofit(&mean, truth, p, &mut rng),
        };
        let t0 = Instant::now();
        let r = fitter.fit(img, &start)?;
        secs += t0.elapsed().as_secs_f64();
        let e = r.shape.mean_distance(truth);
        let io = interocular_px(truth).max(1e-9);
        out.push(FrameError {
            sentence: s,
            sentence_id: sent.info.id.clone(),
            frame: f,
            initial_px: start.mean_distance(truth),
            error_px: e,
            recovered: r.fell_back,
            error_nie: e / io,
            ok: r.ok(fitter.options()),
            converged: r.converged,
            residual: r.residual,
            iterations: r.iterations,
            shape: r.shape,
        });
    }
    let n = out.len() as f64;
    let mut errs: Vec<f64> = out.iter().map(|e| e.error_px).collect();
    errs.sort_by(|a, b| a.total_cmp(b));
    let median = if errs.len() % 2 == 1 {
        errs[errs.len() / 2]
    } else {
        0.5 * (errs[errs.len() / 2 - 1] + errs[errs.len() / 2])
    };
    let diverged_frames = out
        .iter()
        .filter(|e| !(e.error_nie <= DIVERGED_NIE))
        .count();
    let report = FitReport {
        frames: out.len(),
        mean_error_px: errs.iter().sum::<f64>() / n,
        median_error_px: median,
        mean_error_nie: out.iter().map(|e| e.error_nie).sum::<f64>() / n,
        diverged: diverged_frames as f64 / n,
        diverged_frames,
        flagged: out.iter().filter(|e| !e.ok).count() as f64 / n,
        not_converged: out.iter().filter(|e| !e.converged).count() as f64 / n,
        recovered_frames: out.iter().filter(|e| e.recovered).count(),
        mean_initial_error_px: out.iter().map(|e| e.initial_px).sum::<f64>() / n,
        mean_iterations: out.iter().map(|e| e.iterations as f64).sum::<f64>() / n,
        ms_per_fit: 1000.0 * secs / n,
        perturb: p,
        perturb_style: style,
        seed,
    };
    Ok((report, out))
}
