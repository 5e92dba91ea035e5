//! Everything speaking needs in one value: the appearance model, the phone models and the
//! duration model, loaded from and saved to one model file; and the training step that
//! makes the speech part from a corpus with alignments (frames projected into the model).

use super::phone_models::PhoneModelSummary;
use super::{generate, AnimateError, Generator, PhoneModelOptions, PhoneModels, TrainExample};
use crate::container::Container;
use crate::corpus::{CorpusSource, Split};
use crate::geometry::landmarks::apertures_px;
use crate::model::params::FrameParams;
use crate::model::AppearanceModel;
use crate::phonetics::duration::SECTION as DURATION_SECTION;
use crate::phonetics::{Alignment, DurationModel, Frontend, Utterance};
use nalgebra::DVector;
use std::path::Path;

/// The appearance model with the speech models trained on it.
#[derive(Clone, Debug)]
pub struct TalkingHead {
    /// The appearance model.
    pub model: AppearanceModel,
    /// The phone models trained on it.
    pub phones: PhoneModels,
    /// The duration model.
    pub durations: DurationModel,
}

/// One sentence projected into a model: its id, text, alignment, the c of every frame, and
/// the inner-lip aperture of the corpus's own landmarks (before projection) per frame.
#[derive(Clone, Debug)]
pub struct ProjectedSentence {
    /// The sentence's id in the corpus.
    pub id: String,
    /// The sentence's text, when known.
    pub text: Option<String>,
    /// The phones with their times.
    pub alignment: Alignment,
    /// c of every frame, projected into the model.
    pub c: Vec<DVector<f64>>,
    /// The inner-lip aperture of the corpus's own landmarks at every frame, pixels.
    pub landmark_aperture_px: Vec<f64>,
    /// Frames flagged in the corpus (failed fits), sorted: the phone models skip them.
    pub flagged_frames: Vec<usize>,
}

/// What [`train_speech`] trained, for the `train` command's report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SpeechTrainReport {
    /// Train sentences with an alignment, and the frames projected from them.
    pub sentences: usize,
    /// Frames projected from those sentences.
    pub frames: usize,
    /// Sentences the duration model learnt from, and skipped (phones not matching the text).
    pub duration_sentences: usize,
    /// Train sentences the duration model skipped (their phones do not match their text).
    pub duration_skipped: usize,
    /// The phone models' own summary (trees, clusters, backoff).
    pub phone_models: PhoneModelSummary,
    /// What training had to do because the data were thin (`PhoneModels::train_noting`);
    /// empty when it needed nothing.
    pub warnings: Vec<String>,
}

impl TalkingHead {
    /// Reads the three models from a container; `path` names it in errors.
    pub(crate) fn from_container(c: &Container, path: &str) -> Result<Self, AnimateError> {
        let model = AppearanceModel::from_container(c, path)?;
        let Some(ph) = c.get(super::phone_models::SECTION_TAG) else {
            return Err(AnimateError::NoPhoneModels {
                path: path.to_string(),
            });
        };
        let phones = PhoneModels::read_section(ph)?;
        if phones.n_modes() != model.n_modes() {
            return Err(AnimateError::ModeMismatch {
                path: path.to_string(),
                phones: phones.n_modes(),
                model: model.n_modes(),
            });
        }
        let durations = match c.get(DURATION_SECTION) {
            Some(b) => DurationModel::read_section(b)?,
            None => DurationModel::builtin_default(),
        };
        Ok(TalkingHead {
            model,
            phones,
            durations,
        })
    }

    /// Loads a model file that has phone models (a clear error if it has none: retrain with a
    /// corpus that has alignments).
    pub fn load(path: &Path) -> Result<Self, AnimateError> {
        let name = path.display().to_string();
        let c = Container::load(path)?;
        Self::from_container(&c, &name)
    }

    /// Puts the three models' sections into `c`.
    pub fn write_sections(&self, c: &mut Container) {
        self.model.write_sections(c);
        c.put(
            super::phone_models::SECTION_TAG,
            self.phones.write_section(),
        );
        c.put(DURATION_SECTION, self.durations.write_section());
    }

    /// Saves the three models to `path` (a fresh file, written atomically).
    pub fn save(&self, path: &Path) -> Result<(), AnimateError> {
        let mut c = Container::new();
        self.write_sections(&mut c);
        Ok(c.save(path)?)
    }

    /// The frame rate of the models.
    pub fn fps(&self) -> f64 {
        self.phones.fps()
    }

    /// `(pose, c)` for each of `n_frames` frames of `a` (frame `k` shows time `k / fps`), the
    /// pose being the model's mean pose.
    pub fn frames_for_alignment(
        &self,
        a: &Alignment,
        n_frames: usize,
        g: Generator,
    ) -> Result<Vec<FrameParams>, AnimateError> {
        let pose = self.model.mean_pose();
        Ok(generate(&self.phones, a, self.fps(), n_frames, g)?
            .into_iter()
            .map(|c| FrameParams { pose, c })
            .collect())
    }

    /// The alignment `say` animates for `text`: the front end's phones (with a leading and
    /// trailing silence from the front end), timed by the duration model at speaking `rate`
    /// on the model's frame grid.
    pub fn alignment_for_text(
        &self,
        fe: &Frontend,
        text: &str,
        rate: f64,
    ) -> Result<(Alignment, Utterance), AnimateError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(AnimateError::BadOptions(format!(
                "speaking rate {rate} (expected a positive number; 1 is normal, 2 twice as fast)"
            )));
        }
        let utt = fe.phones(text)?;
        let a = self.durations.alignment(&utt, rate, self.fps());
        Ok((a, utt))
    }
}

/// Projects every frame of the sentences of `split` that have an alignment into `model`
/// (frames of one sentence in parallel). Sentences without an alignment are left out.
pub fn project_sentences(
    model: &AppearanceModel,
    corpus: &dyn CorpusSource,
    split: Split,
) -> Result<Vec<ProjectedSentence>, AnimateError> {
    let mut out = Vec::new();
    for i in corpus.split_indices(split) {
        let s = corpus.load(i)?;
        let Some(alignment) = s.alignment else {
            continue;
        };
        let c: Vec<DVector<f64>> = model
            .project_sequence(&s.info.id, &s.frames, &s.shapes)?
            .frames
            .into_iter()
            .map(|f| f.c)
            .collect();
        out.push(ProjectedSentence {
            id: s.info.id,
            text: s.info.text,
            alignment,
            c,
            landmark_aperture_px: apertures_px(&s.shapes),
            flagged_frames: {
                let mut f = s.info.flagged_frames;
                f.sort_unstable();
                f.dedup();
                f
            },
        });
    }
    Ok(out)
}

/// The signed inner-lip gap of `model`'s shape (at its mean pose) as a linear function of c,
/// for [`PhoneModels::set_closure_geometry`] (see [`linear_gap`]).
pub fn closure_geometry(model: &AppearanceModel) -> (Vec<f64>, f64) {
    let pose = model.mean_pose();
    linear_gap(&|c| model.shape_of(c, &pose), model.mode_sd())
}

/// The signed inner-lip gap (`geometry::landmarks::inner_lip_gap_px`) of `shape_of(c)` linearised at c = 0: its
/// gradient by central differences of `steps[d]` along each mode `d` (one standard deviation
/// is a good step), and its value at 0. The gap is linear in the landmarks but for the small
/// turn of the mouth's axis, so for a linear shape model this is close to exact over the
/// model's range.
pub fn linear_gap(
    shape_of: &dyn Fn(&DVector<f64>) -> crate::geometry::Shape,
    steps: &[f64],
) -> (Vec<f64>, f64) {
    use crate::geometry::landmarks::inner_lip_gap_px;
    let n = steps.len();
    let gap = |c: &DVector<f64>| inner_lip_gap_px(&shape_of(c));
    let zero = DVector::zeros(n);
    let gradient = (0..n)
        .map(|d| {
            let h = if steps[d] > 1e-9 { steps[d] } else { 1.0 };
            let (mut up, mut down) = (zero.clone(), zero.clone());
            up[d] = h;
            down[d] = -h;
            (gap(&up) - gap(&down)) / (2.0 * h)
        })
        .collect();
    (gradient, gap(&zero))
}

/// Phone models for `model` from sentences projected into it ([`project_sentences`]) at
/// `fps`: closure targets from the landmarks' apertures, closure geometry from `model`; and
/// the notes of [`PhoneModels::train_noting`].
pub(crate) fn train_phone_models(
    model: &AppearanceModel,
    sentences: &[ProjectedSentence],
    fps: f64,
    opts: &PhoneModelOptions,
) -> Result<(PhoneModels, Vec<String>), AnimateError> {
    let examples: Vec<TrainExample> = sentences
        .iter()
        .map(|s| TrainExample {
            alignment: &s.alignment,
            c: &s.c,
            aperture_px: Some(&s.landmark_aperture_px),
            flagged_frames: &s.flagged_frames,
        })
        .collect();
    let (mut phones, notes) = PhoneModels::train_noting(&examples, fps, opts)?;
    let (gradient, gap_at_zero) = closure_geometry(model);
    phones.set_closure_geometry(gradient, gap_at_zero)?;
    Ok((phones, notes))
}

/// Phone models for `model` from the train sentences of `corpus` that have an alignment (as
/// [`train_speech`] trains them), for a model file without phone models. Errors when no train
/// sentence has an alignment.
pub fn train_phone_models_from(
    model: &AppearanceModel,
    corpus: &dyn CorpusSource,
    opts: &PhoneModelOptions,
) -> Result<PhoneModels, AnimateError> {
    let train = project_sentences(model, corpus, Split::Train)?;
    if train.is_empty() {
        return Err(AnimateError::NoAlignedSentences);
    }
    train_phone_models(model, &train, model.frame_rate(), opts).map(|(m, _)| m)
}

/// Trains the phone models (on the projected train frames) and the duration model (on the
/// train sentences' texts and alignments) for `model`. Errors when the corpus has no
/// aligned train sentence.
pub fn train_speech(
    model: AppearanceModel,
    corpus: &dyn CorpusSource,
    opts: &PhoneModelOptions,
) -> Result<(TalkingHead, SpeechTrainReport), AnimateError> {
    let train = project_sentences(&model, corpus, Split::Train)?;
    if train.is_empty() {
        return Err(AnimateError::NoTrainingData);
    }
    let (phones, warnings) = train_phone_models(&model, &train, corpus.info().frame_rate, opts)?;
    let fe = Frontend::builtin();
    let dur_examples: Vec<(Option<&str>, &Alignment)> = train
        .iter()
        .map(|s| (s.text.as_deref(), &s.alignment))
        .collect();
    let durations = DurationModel::train(&dur_examples, &fe);
    let report = SpeechTrainReport {
        sentences: train.len(),
        frames: train.iter().map(|s| s.c.len()).sum(),
        duration_sentences: durations.n_trained,
        duration_skipped: durations.n_skipped,
        phone_models: phones.summary(),
        warnings,
    };
    Ok((
        TalkingHead {
            model,
            phones,
            durations,
        },
        report,
    ))
}
