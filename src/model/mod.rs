//! The appearance model (paper §2): PCA, the shape model, the shape-free texture model, the
//! combined model `b ≈ Q c`, truncation, and saving/loading in one versioned file.

pub mod file;
pub mod params;
