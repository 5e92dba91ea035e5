//! The point distribution model: Procrustes-aligned shapes, `x ≈ x̄ + P_s b_s`.

use super::pca::{Pca, PcaError};
use crate::geometry::Shape;
use nalgebra::{DMatrix, DVector};

/// Shape PCA in the normalised reference frame (the aligned mean has unit norm).
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeModel {
    pub pca: Pca,
}

impl ShapeModel {
    /// Fits the model to aligned shapes, keeping the fewest modes that capture `variance`.
    pub fn fit(aligned: &[Shape], variance: f64) -> Result<ShapeModel, PcaError> {
        let d = aligned.first().map_or(0, |s| 2 * s.len());
        let mut data = DMatrix::zeros(d, aligned.len());
        for (j, s) in aligned.iter().enumerate() {
            data.set_column(j, &s.to_vector());
        }
        let pca = Pca::fit(&data)?;
        let k = pca.modes_for(variance);
        Ok(ShapeModel {
            pca: pca.truncated(k),
        })
    }

    /// The mean shape (reference frame).
    pub fn mean(&self) -> Shape {
        Shape::from_vector(&self.pca.mean)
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
