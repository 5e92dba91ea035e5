//! The point distribution model: Procrustes-aligned shapes, `x ≈ x̄ + P_s b_s`.

use super::pca::{Pca, PcaError};
use crate::geometry::procrustes::pose_for;
use crate::geometry::{Pose, Shape};
use nalgebra::{DMatrix, DVector};

/// Shape PCA in the normalised reference frame (the aligned mean has unit norm).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ShapeModel {
    pub pca: Pca,
    /// The Procrustes mean every shape is aligned to (unit norm; the PCA mean is the plain
    /// average of the aligned shapes, a hair smaller).
    pub reference: Shape,
}

impl ShapeModel {
    /// Fits the model to shapes aligned to `reference`, keeping the fewest modes that capture
    /// `variance`.
    pub fn fit(aligned: &[Shape], reference: Shape, variance: f64) -> Result<ShapeModel, PcaError> {
        let d = aligned.first().map_or(0, |s| 2 * s.len());
        let mut data = DMatrix::zeros(d, aligned.len());
        for (j, s) in aligned.iter().enumerate() {
            data.set_column(j, &s.to_vector());
        }
        let pca = Pca::fit(&data)?;
        let k = pca.modes_for(variance);
        Ok(ShapeModel {
            pca: pca.truncated(k),
            reference,
        })
    }

    /// The mean shape (reference frame).
    pub fn mean(&self) -> Shape {
        Shape::from_vector(&self.pca.mean)
    }

    /// The pose of an image shape (reference frame → image) and its shape parameters.
    pub(crate) fn pose_and_params(&self, shape: &Shape) -> (Pose, DVector<f64>) {
        let pose = pose_for(&self.reference, shape);
        let aligned = shape.transformed(&pose.inverse());
        (pose, self.params(&aligned))
    }

    /// Shape parameters of an aligned shape.
    pub fn params(&self, aligned: &Shape) -> DVector<f64> {
        self.pca.project(&aligned.to_vector())
    }

    /// The aligned shape for parameters `b`.
    pub fn shape(&self, b: &DVector<f64>) -> Shape {
        Shape::from_vector(&self.pca.reconstruct(b))
    }
}
