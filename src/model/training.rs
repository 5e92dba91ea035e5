//! What training an appearance model reads: the frames and landmarks of the sentences to
//! learn from, seen through a small trait so that the model never depends on where they come
//! from. The corpus stage implements it for every corpus (its train split); `fit::bootstrap`
//! for frames held in memory.

use crate::geometry::Shape;
use image::RgbImage;

/// The error of a [`TrainingSet`] that could not read a sentence (kept whole, as the source
/// of [`ModelError::Data`](super::ModelError::Data)).
pub type DataError = Box<dyn std::error::Error + Send + Sync>;

/// One sentence to learn from.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingSentence {
    /// What the set calls it when asked for its frames and landmarks.
    pub index: usize,
    /// Its name in error messages.
    pub id: String,
    /// Number of frames.
    pub n_frames: usize,
    /// Frames (0-based) to leave out, such as fits that failed their quality test.
    pub flagged_frames: Vec<usize>,
}

/// Frames with landmarks to train on.
pub trait TrainingSet {
    /// Frames per second of the video the frames come from.
    fn training_frame_rate(&self) -> f64;
    /// Width and height of every frame, in pixels.
    fn training_frame_size(&self) -> (u32, u32);
    /// The sentences to learn from, in order.
    fn training_sentences(&self) -> Vec<TrainingSentence>;
    /// The landmarks of every frame of sentence `index`.
    fn training_shapes(&self, index: usize) -> Result<Vec<Shape>, DataError>;
    /// The frames of sentence `index`.
    fn training_frames(&self, index: usize) -> Result<Vec<RgbImage>, DataError>;
}
