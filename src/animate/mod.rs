//! Speech animation: phone models (distributions of c, Δc, Δ²c per phone in context) and the
//! trajectory generator that turns an `Alignment` into a smooth c(t), with its baselines.
//!
//! - `features`: the Δ/Δ² windows shared by training and generation.
//! - `phone_models`: context-dependent state Gaussians tied by phonetic decision trees.
//! - `mlpg`: maximum-likelihood parameter generation, a banded solve per dimension.
//! - `baselines`: steps and a spline through phone-centre targets.
//! - `stream`: MLPG for phones that arrive as they become known, with a fixed look-ahead.
//! - `talking_head`: the appearance, phone and duration models bundled for `say`/`animate`.
//! - `dub`: real footage with its lower face re-animated to new speech.
//! - `cues`: Rhubarb-compatible mouth cues for 2D animation, read off the articulator trajectory.

pub mod baselines;
pub mod cues;
pub mod dub;
pub mod features;
pub mod mlpg;
pub mod phone_models;
pub mod stream;
pub mod talking_head;

pub use phone_models::{
    ClosureTarget, Context, Gaussian, PhoneModelOptions, PhoneModels, TrainExample,
};
pub use stream::{StreamOptions, TrajectoryStream};
pub use talking_head::{
    project_sentences, train_phone_models_from, train_speech, ProjectedSentence, SpeechTrainReport,
    TalkingHead,
};

use crate::container::DecodeError;
use crate::phonetics::Alignment;
use crate::phonetics::AlignmentError;
use nalgebra::DVector;
use std::fmt;
use std::str::FromStr;

/// Errors of training, loading and generation.
#[derive(Debug, thiserror::Error)]
pub enum AnimateError {
    /// An alignment given for training or generation is malformed (`what` says which one).
    #[error("{what}")]
    Alignment {
        /// Which alignment ("training example 3", "alignment to animate").
        what: String,
        /// The error underneath.
        source: AlignmentError,
    },
    /// A cue file format or its options are wrong.
    #[error(transparent)]
    CueFormat(#[from] cues::CueFormatError),
    /// A cue file could not be written.
    #[error("{path}")]
    CueWrite {
        /// The file.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// The training data are too thin for phone models (the text says what is missing).
    #[error("too little training data for phone models: {0}")]
    TooLittleData(String),
    /// Training got no example with frames of c.
    #[error("no training data (expected at least one example with frames of c)")]
    NoTrainingData,
    /// No train sentence of the corpus has an alignment to learn phone models from.
    #[error("no train sentence of the corpus has an alignment to learn phone models from")]
    NoAlignedSentences,
    /// A training example's c has more than one frame more or fewer than its alignment covers.
    #[error("training example {example}: {found} frames of c, but its alignment covers {expected} frames (expected within one frame)")]
    FrameCount {
        /// The training example, counted from 0.
        example: usize,
        /// Frames (or modes) expected.
        expected: usize,
        /// Frames (or modes) found.
        found: usize,
    },
    #[error(
        "training example {example}, frame {frame}: c has {found} modes (expected {expected})"
    )]
    /// A frame of a training example has c of another length than the first frame.
    ModeCount {
        /// The training example, counted from 0.
        example: usize,
        /// The frame, counted from 0.
        frame: usize,
        /// Frames (or modes) expected.
        expected: usize,
        /// Frames (or modes) found.
        found: usize,
    },
    /// A frame of a training example has a non-finite value in c.
    #[error("training example {example}, frame {frame}: c is not finite")]
    NotFinite {
        /// The training example, counted from 0.
        example: usize,
        /// The frame, counted from 0.
        frame: usize,
    },
    /// The frame rate is not a positive, finite number.
    #[error("frame rate {0} (expected a positive, finite number of frames per second)")]
    BadFps(f64),
    /// Generation was asked for at another frame rate than the models were trained at.
    #[error("asked for {asked} frames/s, but the phone models were trained at {trained} frames/s (their Δ and Δ² are per frame)")]
    FpsMismatch {
        /// The rate asked for, frames per second.
        asked: f64,
        /// The rate the models were trained at, frames per second.
        trained: f64,
    },
    /// A training or generation setting is out of range (the text says which).
    #[error("phone model options: {0}")]
    BadOptions(String),
    /// The phone models' section of a model file is inconsistent (the text says where).
    #[error("phone model section: {0}")]
    BadSection(String),
    /// The phone models' section is truncated or malformed.
    #[error(transparent)]
    Decode(#[from] DecodeError),
    /// The model file could not be read.
    #[error(transparent)]
    File(#[from] crate::container::FileError),
    /// A section of the model file at `path` is wrong; the source says how.
    #[error("{path}")]
    InFile {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        #[source]
        source: Box<AnimateError>,
    },
    /// A generator name other than `mlpg`, `steps` or `spline`.
    #[error("unknown generator {0:?} (expected mlpg, steps or spline)")]
    UnknownGenerator(String),
    /// MLPG's banded system was not positive definite.
    #[error(transparent)]
    Mlpg(#[from] mlpg::NotPositiveDefinite),
    /// The model file has no phone models (it was trained without alignments).
    #[error("{path}: the model file has no phone models (retrain with a corpus that has alignments: `mouthpiece train CORPUS -o MODEL`)")]
    NoPhoneModels {
        /// The file (or the name of the source) it is about.
        path: String,
    },
    /// The model file's phone models and appearance model come from two trainings.
    #[error("{path}: the phone models describe {phones} modes but the appearance model has {model} (the file mixes two trainings; retrain)")]
    ModeMismatch {
        /// The file (or the name of the source) it is about.
        path: String,
        /// Modes the phone models describe.
        phones: usize,
        /// Modes of the appearance model.
        model: usize,
    },
    /// The appearance model could not be loaded or could not project a sentence.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A corpus sentence could not be loaded.
    #[error(transparent)]
    Corpus(#[from] crate::corpus::CorpusError),
    /// The text front end could not turn the text into phones.
    #[error("text")]
    Text(#[from] crate::phonetics::FrontendError),
}

/// How a trajectory is made from the models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Generator {
    /// Maximum-likelihood parameter generation with Δ and Δ² (smooth, context-dependent).
    Mlpg,
    /// Baseline: each phone's target held as a step.
    Steps,
    /// Baseline: a Catmull–Rom spline through the phone-centre targets.
    Spline,
}

impl fmt::Display for Generator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Generator::Mlpg => "mlpg",
            Generator::Steps => "steps",
            Generator::Spline => "spline",
        })
    }
}

impl FromStr for Generator {
    type Err = AnimateError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mlpg" => Ok(Generator::Mlpg),
            "steps" => Ok(Generator::Steps),
            "spline" => Ok(Generator::Spline),
            _ => Err(AnimateError::UnknownGenerator(s.to_string())),
        }
    }
}

/// c for each of `n_frames` frames at `fps` (frame `k` shows time `k / fps`; frames past the
/// alignment's end show its last phone). `fps` must be the models' training rate. Errors on
/// an empty or malformed alignment or a bad frame rate; never panics.
pub fn generate(
    models: &PhoneModels,
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
    g: Generator,
) -> Result<Vec<DVector<f64>>, AnimateError> {
    models.check_fps(fps)?;
    phone_models::check_alignment(alignment, "alignment to animate")?;
    if n_frames == 0 {
        return Ok(Vec::new());
    }
    Ok(match g {
        Generator::Mlpg => mlpg_trajectory(models, alignment, fps, n_frames)?,
        Generator::Steps => baselines::steps(models, alignment, fps, n_frames),
        Generator::Spline => baselines::spline(models, alignment, fps, n_frames),
    })
}

impl PhoneModels {
    /// Checks that generation at `fps` is possible: a positive, finite rate, the one the
    /// models were trained at (their Δ and Δ² are per frame).
    pub fn check_fps(&self, fps: f64) -> Result<(), AnimateError> {
        if !(fps > 0.0 && fps.is_finite()) {
            return Err(AnimateError::BadFps(fps));
        }
        if !crate::media::same_frame_rate(fps, self.fps()) {
            return Err(AnimateError::FpsMismatch {
                asked: fps,
                trained: self.fps(),
            });
        }
        Ok(())
    }

    /// MLPG generation from these models at `fps` as a function of (alignment, frame count):
    /// what the codec's phone stream decodes with (it is a `codec::Regenerator`).
    pub fn regenerator(
        &self,
        fps: f64,
    ) -> impl Fn(&Alignment, usize) -> Result<Vec<DVector<f64>>, AnimateError> + '_ {
        move |alignment, n_frames| generate(self, alignment, fps, n_frames, Generator::Mlpg)
    }
}

/// The sub-phone state shown by each frame: equal shares of the phone's duration (as in
/// training), except that the frame nearest each phone's centre always shows the middle
/// state. That changes only phones shorter than three frames, whose one or two frames could
/// otherwise all fall in the onset or offset state: a 40 ms /b/ seen at 25 frames/s must still
/// show its closure (the critical articulation), not the transition into it.
pub fn frame_states(
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
    states: usize,
) -> Vec<(usize, usize)> {
    frame_layout(alignment, fps, n_frames, states).0
}

/// [`frame_states`], and for each segment the frame nearest its centre among the frames that
/// show it (`None` for a segment too short to be shown by any frame), from one pass over the
/// frames' segments.
fn frame_layout(
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
    states: usize,
) -> (Vec<(usize, usize)>, Vec<Option<usize>>) {
    let segs = alignment.frame_segments(fps, n_frames);
    let mut out: Vec<(usize, usize)> = segs
        .iter()
        .enumerate()
        .map(|(k, &seg)| {
            (
                seg,
                phone_models::state_at(alignment, seg, k as f64 / fps, states),
            )
        })
        .collect();
    let mut centres = vec![None; alignment.segments.len()];
    let mut k = 0;
    while k < n_frames {
        let seg = segs[k];
        let end = (k..n_frames).find(|&j| segs[j] != seg).unwrap_or(n_frames);
        let mid_s = alignment.segments[seg].mid_s();
        let nearest = (k..end)
            .min_by(|&a, &b| {
                let da = (a as f64 / fps - mid_s).abs();
                let db = (b as f64 / fps - mid_s).abs();
                da.total_cmp(&db)
            })
            .unwrap_or(k);
        out[nearest].1 = states / 2;
        // A segment shown by two runs of frames keeps the first run's centre.
        centres[seg].get_or_insert(nearest);
        k = end;
    }
    (out, centres)
}

/// What MLPG is asked to reproduce at one frame: the state Gaussian, the gain on its static
/// precision, and at a bilabial's centre frame its closure target, which replaces both.
struct FrameTarget<'m> {
    gaussian: &'m Gaussian,
    gain: f64,
    closure: Option<ClosureTarget>,
}

/// The target of every frame: its state Gaussian, the closure gain of the middle state of
/// /p b m/, and at each bilabial's centre frame its closure target.
fn frame_targets<'m>(
    models: &'m PhoneModels,
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
) -> Vec<FrameTarget<'m>> {
    let states = models.states();
    // One tree walk per segment and state, not per frame.
    let per_seg: Vec<Vec<&Gaussian>> = (0..alignment.segments.len())
        .map(|i| {
            let ctx = Context::of(alignment, i);
            (0..states).map(|s| models.gaussian(&ctx, s)).collect()
        })
        .collect();
    let (shown, centres) = frame_layout(alignment, fps, n_frames, states);
    let mut out: Vec<FrameTarget> = shown
        .into_iter()
        .map(|(seg, st)| FrameTarget {
            gaussian: per_seg[seg][st],
            gain: models.static_precision_gain(alignment.segments[seg].phone, st),
            closure: None,
        })
        .collect();
    for (seg, k) in centres.into_iter().enumerate() {
        if let Some(k) = k {
            let phone = alignment.segments[seg].phone;
            out[k].closure = models.closure_target(phone, out[k].gaussian);
        }
    }
    out
}

fn mlpg_trajectory(
    models: &PhoneModels,
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
) -> Result<Vec<DVector<f64>>, AnimateError> {
    use rayon::prelude::*;
    let targets = frame_targets(models, alignment, fps, n_frames);
    let n = models.n_modes();
    // Dimensions are independent: one banded solve each, in parallel.
    let columns: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map_init(
            || (mlpg::BandedSystem::default(), Vec::new(), Vec::new()),
            |(sys, mean, prec), d| {
                mean.clear();
                prec.clear();
                for t in &targets {
                    let (g, (i0, i1, i2)) = (t.gaussian, (d, n + d, 2 * n + d));
                    let (m0, gain) = t
                        .closure
                        .as_ref()
                        .map_or((g.mean[i0], t.gain), |c| (c.mean[d], c.precision_gain[d]));
                    mean.push([m0, g.mean[i1], g.mean[i2]]);
                    prec.push([gain / g.var[i0], 1.0 / g.var[i1], 1.0 / g.var[i2]]);
                }
                let mut x = Vec::with_capacity(n_frames);
                mlpg::generate_1d(mean, prec, sys, &mut x).map(|_| x)
            },
        )
        .collect::<Result<_, _>>()?;
    Ok((0..n_frames)
        .map(|t| DVector::from_iterator(n, columns.iter().map(|col| col[t])))
        .collect())
}
