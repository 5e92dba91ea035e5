//! Geometry: landmark shapes, the `.pts` format, Procrustes alignment, Delaunay triangulation
//! of the mean shape, and the piecewise-affine warp between shapes.

pub mod landmarks;
mod shape;

pub use shape::{Pose, Shape, N_LANDMARKS};
