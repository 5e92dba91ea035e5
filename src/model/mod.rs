//! The appearance model (paper §2): PCA, the shape model, the shape-free texture model, the
//! combined model `b ≈ Q c`, truncation, and its section of the model file ([`crate::container`]).

pub mod appearance;
pub mod combined;
pub mod params;
pub(crate) mod pca;
pub mod region;
pub(crate) mod shape_model;
pub(crate) mod texture_model;
pub mod training;

pub use appearance::{
    default_pixels, AppearanceModel, ModelError, ModelInfo, TrainOptions, MAX_DEFAULT_PIXELS,
    MIN_DEFAULT_PIXELS,
};
pub use pca::PcaError;
pub use training::{DataError, TrainingSentence, TrainingSet};
