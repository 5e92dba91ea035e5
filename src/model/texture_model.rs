//! The shape-free texture model `a ≈ ā + P_a b_a`, with optional photometric normalisation:
//! each texture shifted and scaled to zero mean and unit deviation before the PCA, and the
//! training set's mean level and gain put back on synthesis (so normalised models render every
//! frame at the average brightness).

use super::pca::{Pca, PcaError};
use nalgebra::{DMatrix, DVector};

/// Texture PCA over RGB values (0–255) of the reference pixels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TextureModel {
    pub pca: Pca,
    pub normalise_light: bool,
    /// Mean over the training set of each texture's mean value (used when normalising).
    pub level: f64,
    /// Mean over the training set of each texture's standard deviation (used when normalising).
    pub gain: f64,
}

/// `(mean, sd)` of a texture's values.
fn level_gain(a: &[f64]) -> (f64, f64) {
    let n = a.len().max(1) as f64;
    let m = a.iter().sum::<f64>() / n;
    let v = a.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, v.sqrt().max(1e-9))
}

impl TextureModel {
    /// Fits the model to textures (D × N, one column a frame), keeping the fewest modes that
    /// capture `variance`.
    pub fn fit(
        textures: &DMatrix<f64>,
        variance: f64,
        normalise_light: bool,
    ) -> Result<TextureModel, PcaError> {
        let (mut level, mut gain) = (0.0, 1.0);
        let mut normalised = None;
        if normalise_light {
            let mut textures = textures.clone();
            let n = textures.ncols().max(1) as f64;
            let (mut ls, mut gs) = (0.0, 0.0);
            for mut col in textures.column_iter_mut() {
                let (m, s) = level_gain(col.as_slice());
                col.apply(|v| *v = (*v - m) / s);
                ls += m;
                gs += s;
            }
            level = ls / n;
            gain = gs / n;
            normalised = Some(textures);
        }
        let pca = Pca::fit(normalised.as_ref().unwrap_or(textures))?;
        let k = pca.modes_for(variance);
        Ok(TextureModel {
            pca: pca.truncated(k),
            normalise_light,
            level,
            gain,
        })
    }

    /// Applies the photometric normalisation (if the model uses it) in place.
    pub(crate) fn normalise(&self, texture: &mut [f64]) {
        if self.normalise_light {
            let (m, s) = level_gain(texture);
            texture.iter_mut().for_each(|v| *v = (*v - m) / s);
        }
    }

    /// Texture parameters of a sampled texture.
    pub fn params(&self, texture: &[f64]) -> DVector<f64> {
        let mut a = texture.to_vec();
        self.normalise(&mut a);
        self.pca.project(&DVector::from_vec(a))
    }

    /// `texture` (RGB 0–255) projected onto the first `n` modes and back (in its own level
    /// and gain when the model normalises light).
    pub fn reconstruct(&self, texture: &[f64], n: usize) -> Vec<f64> {
        let mut a = texture.to_vec();
        let (m, s) = level_gain(texture);
        self.normalise(&mut a);
        let basis = self.pca.basis.columns(0, n.min(self.pca.n_modes()));
        let b = basis.tr_mul(&(DVector::from_vec(a) - &self.pca.mean));
        let r = &self.pca.mean + basis * b;
        if self.normalise_light {
            r.iter().map(|v| m + s * v).collect()
        } else {
            r.iter().copied().collect()
        }
    }

    /// `(offset, scale)` turning the model's values into 0–255 RGB: `rgb = offset + scale · g`.
    pub(crate) fn to_rgb(&self) -> (f64, f64) {
        if self.normalise_light {
            (self.level, self.gain)
        } else {
            (0.0, 1.0)
        }
    }
}
