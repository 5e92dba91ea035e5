//! The combined model (Cootes, Edwards & Taylor 1998): `b = (W_s b_s ; b_a) ≈ Q c`, with
//! `W_s = r I` and `r² = total texture variance / total shape variance`, so that a unit of
//! shape and a unit of texture weigh alike in the third PCA.

use super::pca::{Pca, PcaError};
use nalgebra::DMatrix;

/// The third PCA over concatenated, weighted sub-model parameters.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct CombinedModel {
    /// The shape weight `r` of `W_s = r I`.
    pub r: f64,
    /// Number of shape parameters at the top of `b`.
    pub shape_modes: usize,
    /// `b ≈ mean + Q c`.
    pub pca: Pca,
}

impl CombinedModel {
    /// `r` from the sub-models' total variances (over the parameters kept).
    pub(crate) fn weight(shape_variance: f64, texture_variance: f64) -> f64 {
        if shape_variance > 0.0 {
            (texture_variance / shape_variance).sqrt()
        } else {
            1.0
        }
    }

    /// Fits `Q` to the per-frame parameters (columns of `bs`, `ba`), keeping every mode.
    pub fn fit(bs: &DMatrix<f64>, ba: &DMatrix<f64>, r: f64) -> Result<CombinedModel, PcaError> {
        let (ts, ta, n) = (bs.nrows(), ba.nrows(), bs.ncols());
        let mut b = DMatrix::zeros(ts + ta, n);
        b.view_mut((0, 0), (ts, n)).copy_from(&(bs * r));
        b.view_mut((ts, 0), (ta, n)).copy_from(ba);
        Ok(CombinedModel {
            r,
            shape_modes: ts,
            pca: Pca::fit(&b)?,
        })
    }
}
