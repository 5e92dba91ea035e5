//! Geometry: landmark shapes, the `.pts` format, Procrustes alignment, Delaunay triangulation
//! of the mean shape, the piecewise-affine warp between shapes, and the separable Gaussian blur
//! of images.

pub mod blur;
pub mod hull;
pub mod landmarks;
pub mod procrustes;
pub mod pts;
mod shape;
pub mod triangulation;
pub mod warp;

pub use shape::{Pose, Shape, N_LANDMARKS};
