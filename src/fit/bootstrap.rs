//! Bootstrapping a corpus from a few labelled frames: train a model on them, track the
//! video, retrain on the labelled frames plus the fits that passed their quality test, and
//! repeat. Labelled frames keep their labels; tracking restarts from each labelled frame.

use super::{FitError, FitOptions, FitResult, Fitter};
use crate::geometry::Shape;
use crate::model::{AppearanceModel, DataError, TrainOptions, TrainingSentence, TrainingSet};
use image::RgbImage;
use std::collections::BTreeMap;

/// Frames with landmarks held in memory: one sentence to train on.
struct MemFrames {
    fps: f64,
    size: (u32, u32),
    frames: Vec<RgbImage>,
    shapes: Vec<Shape>,
}

impl TrainingSet for MemFrames {
    fn training_frame_rate(&self) -> f64 {
        self.fps
    }
    fn training_frame_size(&self) -> (u32, u32) {
        self.size
    }
    fn training_sentences(&self) -> Vec<TrainingSentence> {
        vec![TrainingSentence {
            index: 0,
            id: "bootstrap".into(),
            n_frames: self.frames.len(),
            flagged_frames: Vec::new(),
        }]
    }
    fn training_shapes(&self, _index: usize) -> Result<Vec<Shape>, DataError> {
        Ok(self.shapes.clone())
    }
    fn training_frames(&self, _index: usize) -> Result<Vec<RgbImage>, DataError> {
        Ok(self.frames.clone())
    }
}

/// Settings of [`bootstrap`].
#[derive(Clone, Debug)]
pub struct BootstrapOptions {
    /// Track-and-retrain rounds after the first model.
    pub rounds: usize,
    /// Training settings of every model on the way.
    pub train: TrainOptions,
    /// Fitting settings.
    pub fit: FitOptions,
}

/// One round's figures.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RoundReport {
    /// The round, counted from 0.
    pub round: usize,
    /// Frames the round's model was trained on.
    pub training_frames: usize,
    /// Frames that failed the fit's quality test.
    pub flagged_frames: usize,
    /// Mean relative residual of the fits.
    pub mean_residual: f64,
}

/// The outcome: every frame's landmarks, the flagged frames and per-round figures.
pub struct Bootstrapped {
    /// Landmarks of every frame: labelled frames keep theirs.
    pub shapes: Vec<Shape>,
    /// Frames (0-based) that failed the last round's quality test.
    pub flagged: Vec<usize>,
    /// Each round's figures.
    pub rounds: Vec<RoundReport>,
    /// The last model trained.
    pub model: AppearanceModel,
}

/// Tracks all frames with `fitter`: labelled frames keep their labels and restart tracking;
/// frames before the first labelled one are tracked backwards from it.
fn track_with_labels(
    fitter: &Fitter,
    frames: &[RgbImage],
    labelled: &BTreeMap<usize, Shape>,
) -> Result<Vec<Option<FitResult>>, FitError> {
    let mut out: Vec<Option<FitResult>> = vec![None; frames.len()];
    let (&first, first_shape) = labelled.iter().next().expect("at least one label");
    let mut from = first_shape.clone();
    for k in (0..first).rev() {
        let r = fitter.fit(&frames[k], &from)?;
        if r.ok(fitter.options()) {
            from = r.shape.clone();
        }
        out[k] = Some(r);
    }
    let mut from = first_shape.clone();
    for k in first..frames.len() {
        if let Some(s) = labelled.get(&k) {
            from = s.clone();
            continue;
        }
        let r = fitter.fit(&frames[k], &from)?;
        if r.ok(fitter.options()) {
            from = r.shape.clone();
        }
        out[k] = Some(r);
    }
    Ok(out)
}

/// Trains on `labelled` (frame index → landmarks), then `rounds` times tracks the video and
/// retrains on the labelled frames plus the confident fits.
pub fn bootstrap(
    frames: &[RgbImage],
    fps: f64,
    labelled: &BTreeMap<usize, Shape>,
    opts: &BootstrapOptions,
    progress: &dyn Fn(&RoundReport),
) -> Result<Bootstrapped, FitError> {
    if labelled.len() < 2 {
        return Err(FitError::Invalid(format!(
            "bootstrap needs at least 2 labelled frames, got {}",
            labelled.len()
        )));
    }
    let Some(first) = frames.first() else {
        return Err(FitError::Invalid("the video has no frames".into()));
    };
    if let Some((&k, _)) = labelled.iter().find(|(&k, _)| k >= frames.len()) {
        return Err(FitError::Invalid(format!(
            "labelled frame {k} is past the video's end ({} frames)",
            frames.len()
        )));
    }
    for (k, s) in labelled {
        super::check_points(s, &format!("labelled frame {k}"))?;
    }
    let (w, h) = first.dimensions();
    let make = |keep: &[(usize, Shape)]| MemFrames {
        fps,
        size: (w, h),
        frames: keep.iter().map(|(k, _)| frames[*k].clone()).collect(),
        shapes: keep.iter().map(|(_, s)| s.clone()).collect(),
    };
    let mut keep: Vec<(usize, Shape)> = labelled.iter().map(|(k, s)| (*k, s.clone())).collect();
    let mut model = AppearanceModel::train(&make(&keep), &opts.train)?;
    let mut trained_on = keep.len();
    let mut rounds = Vec::new();
    let mut result = None;
    for round in 0..opts.rounds.max(1) {
        let fitter = Fitter::new(&model, opts.fit.clone())?;
        let fits = track_with_labels(&fitter, frames, labelled)?;
        let mut shapes = Vec::with_capacity(frames.len());
        let mut flagged = Vec::new();
        let mut res = Vec::new();
        keep = labelled.iter().map(|(k, s)| (*k, s.clone())).collect();
        for (k, f) in fits.iter().enumerate() {
            match (f, labelled.get(&k)) {
                (_, Some(s)) => shapes.push(s.clone()),
                (Some(r), None) => {
                    res.push(r.residual);
                    if r.ok(fitter.options()) {
                        keep.push((k, r.shape.clone()));
                    } else {
                        flagged.push(k);
                    }
                    shapes.push(r.shape.clone());
                }
                (None, None) => unreachable!("every unlabelled frame is tracked"),
            }
        }
        keep.sort_by_key(|x| x.0);
        let rep = RoundReport {
            round,
            training_frames: trained_on,
            flagged_frames: flagged.len(),
            mean_residual: res.iter().sum::<f64>() / res.len().max(1) as f64,
        };
        progress(&rep);
        rounds.push(rep);
        drop(fitter);
        if round + 1 < opts.rounds.max(1) {
            model = AppearanceModel::train(&make(&keep), &opts.train)?;
            trained_on = keep.len();
        }
        result = Some((shapes, flagged));
    }
    let (shapes, flagged) = result.expect("at least one round");
    Ok(Bootstrapped {
        shapes,
        flagged,
        rounds,
        model,
    })
}
