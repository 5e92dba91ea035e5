//! The appearance model (paper §2): PCA, the shape model, the shape-free texture model, the
//! combined model `b ≈ Q c`, truncation, and saving/loading in one versioned file.

pub mod appearance;
pub mod combined;
pub mod file;
pub mod params;
pub mod pca;
pub mod shape_model;
pub mod texture_model;

pub use appearance::{AppearanceModel, ModelError, ModelInfo, TrainOptions};
