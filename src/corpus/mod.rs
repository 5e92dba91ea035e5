//! Corpora: the on-disk layout (`corpus.json` + frames + `.pts` + `.lab` [+ `.wav`]), loading and
//! validation, and the built-in synthetic talker (`synth/`), all behind one small trait so the
//! rest of the pipeline never cares where frames come from. `merge` joins corpus folders;
//! `summary` counts what one holds (`corpus info`).

pub mod disk;
pub mod manifest;
pub mod merge;
pub mod summary;
pub mod synth;

pub use disk::{DiskCorpus, PathPolicy};

/// The seed of the built-in talker when none is given: every command that takes a corpus uses
/// it, so `builtin` means the same sentences everywhere.
pub const DEFAULT_SEED: u64 = 1;

use crate::geometry::Shape;
use crate::media::Audio;
use crate::model::{DataError, TrainingSentence, TrainingSet};
use crate::phonetics::Alignment;
use image::RgbImage;

/// Whether a sentence is for training or for evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// For training.
    Train,
    /// Held out for evaluation.
    Test,
}

/// Corpus-wide facts.
#[derive(Clone, Debug, PartialEq)]
pub struct CorpusInfo {
    /// Frames per second.
    pub frame_rate: f64,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
}

/// What is known about a sentence without loading its frames.
#[derive(Clone, Debug, PartialEq)]
pub struct SentenceInfo {
    /// The sentence's id.
    pub id: String,
    /// The sentence's text, when known.
    pub text: Option<String>,
    /// Whether it is for training or for evaluation.
    pub split: Split,
    /// Number of frames.
    pub n_frames: usize,
    /// Frames (0-based) whose landmarks failed a quality test (`track` writes them to
    /// `corpus.json`); `train` leaves them out of the appearance model.
    pub flagged_frames: Vec<usize>,
}

/// A sentence with everything loaded.
#[derive(Clone, Debug)]
pub struct Sentence {
    /// What is known about the sentence without loading it.
    pub info: SentenceInfo,
    /// The sentence's frames, in order.
    pub frames: Vec<RgbImage>,
    /// The landmarks of every frame, image pixels.
    pub shapes: Vec<Shape>,
    /// The phones with their times, when the corpus has them.
    pub alignment: Option<Alignment>,
    /// The recording, when the corpus has one.
    pub audio: Option<Audio>,
}

/// Errors of corpus loading; each names the file and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum CorpusError {
    /// A corpus file exists but is not what the corpus needs (the text says what).
    #[error("{path}: {message}")]
    Invalid {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// A corpus file could not be read.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// A sentence index beyond the corpus.
    #[error("sentence index {0} out of range")]
    NoSuchSentence(usize),
    /// A frame index beyond its sentence.
    #[error("sentence {sentence:?}: frame {frame} out of range (it has {frames})")]
    NoSuchFrame {
        /// The sentence's id.
        sentence: String,
        /// The frame asked for.
        frame: usize,
        /// Frames the sentence has.
        frames: usize,
    },
    /// A frame or sound file could not be read.
    #[error(transparent)]
    Media(#[from] crate::media::MediaError),
    /// A landmark file could not be read.
    #[error(transparent)]
    Pts(#[from] crate::geometry::pts::PtsError),
    /// An alignment file could not be read.
    #[error(transparent)]
    Labels(#[from] crate::phonetics::LabelError),
    /// The built-in talker's settings are invalid.
    #[error(transparent)]
    Synth(#[from] synth::SynthError),
}

/// A source of sentences: a corpus folder on disk, or the built-in talker in memory.
pub trait CorpusSource: Send + Sync {
    /// Corpus-wide facts: frame rate and frame size.
    fn info(&self) -> &CorpusInfo;
    /// What is known about every sentence without loading it, in corpus order.
    fn sentences(&self) -> &[SentenceInfo];
    /// Loads sentence `index` whole: frames, landmarks, alignment, audio.
    fn load(&self, index: usize) -> Result<Sentence, CorpusError>;
    /// Landmarks of sentence `index` only (cheap for sources that can skip the pixels).
    fn load_shapes(&self, index: usize) -> Result<Vec<Shape>, CorpusError> {
        Ok(self.load(index)?.shapes)
    }
    /// The alignment of sentence `index`, if it has one.
    fn load_alignment(&self, index: usize) -> Result<Option<Alignment>, CorpusError> {
        Ok(self.load(index)?.alignment)
    }
    /// The recording of sentence `index`, if it has one (without loading its frames).
    fn load_audio(&self, index: usize) -> Result<Option<Audio>, CorpusError> {
        Ok(self.load(index)?.audio)
    }
    /// One frame and its landmarks.
    fn load_frame(&self, index: usize, frame: usize) -> Result<(RgbImage, Shape), CorpusError> {
        let s = self.load(index)?;
        let n = s.frames.len();
        match (
            s.frames.into_iter().nth(frame),
            s.shapes.into_iter().nth(frame),
        ) {
            (Some(f), Some(p)) => Ok((f, p)),
            _ => Err(CorpusError::NoSuchFrame {
                sentence: s.info.id,
                frame,
                frames: n,
            }),
        }
    }

    /// Indices of the sentences in `split`.
    fn split_indices(&self, split: Split) -> Vec<usize> {
        self.sentences()
            .iter()
            .enumerate()
            .filter(|(_, s)| s.split == split)
            .map(|(i, _)| i)
            .collect()
    }

    /// Total frames over all sentences.
    fn total_frames(&self) -> usize {
        self.sentences().iter().map(|s| s.n_frames).sum()
    }
}

/// A corpus trains an appearance model on its train split: every frame of its train
/// sentences but the flagged ones.
impl<T: CorpusSource + ?Sized> TrainingSet for T {
    fn training_frame_rate(&self) -> f64 {
        self.info().frame_rate
    }
    fn training_frame_size(&self) -> (u32, u32) {
        (self.info().width, self.info().height)
    }
    fn training_sentences(&self) -> Vec<TrainingSentence> {
        self.split_indices(Split::Train)
            .into_iter()
            .map(|index| {
                let s = &self.sentences()[index];
                TrainingSentence {
                    index,
                    id: s.id.clone(),
                    n_frames: s.n_frames,
                    flagged_frames: s.flagged_frames.clone(),
                }
            })
            .collect()
    }
    fn training_shapes(&self, index: usize) -> Result<Vec<Shape>, DataError> {
        Ok(self.load_shapes(index)?)
    }
    fn training_frames(&self, index: usize) -> Result<Vec<RgbImage>, DataError> {
        Ok(self.load(index)?.frames)
    }
}

/// Opens a corpus named on the command line: `builtin` / `builtin:N` (the built-in talker in
/// memory, N sentences, with `seed`), or a corpus folder (or its `corpus.json`).
pub fn open(spec: &str, seed: u64) -> Result<Box<dyn CorpusSource>, CorpusError> {
    open_with(spec, seed, PathPolicy::Inside)
}

/// [`open`] with a choice of whether a corpus folder's manifest may name files outside it.
pub fn open_with(
    spec: &str,
    seed: u64,
    policy: PathPolicy,
) -> Result<Box<dyn CorpusSource>, CorpusError> {
    if let Some(b) = synth::BuiltinCorpus::from_spec(spec, seed) {
        return Ok(Box::new(b?));
    }
    Ok(Box::new(DiskCorpus::open_with(
        std::path::Path::new(spec),
        policy,
    )?))
}
