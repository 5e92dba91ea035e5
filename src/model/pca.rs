//! Principal component analysis for few examples of many values (N ≪ D).
//!
//! With `X` the centred D×N data (one column an example), the snapshot method takes the
//! eigen-decomposition of the small N×N Gram matrix `G = Xᵀ X = V Λ Vᵀ`; the principal axes are
//! `U = X V Λ^{-1/2}` and the covariance eigenvalues `Λ / (N − 1)`. When D ≤ N the D×D matrix
//! `X Xᵀ` is decomposed directly (also for D up to 512, where it is cheap and more accurate). The Gram product is a blocked GEMM (faer, on a view of X;
//! nalgebra's `tr_mul` measured 50× slower) and the symmetric eigen-decomposition faer's
//! `self_adjoint_eigen` (measured 12× faster than nalgebra's at N = 4,000).

use crate::container::{ByteReader, ByteWriter, DecodeError};
use nalgebra::{DMatrix, DVector};

/// Errors of a PCA.
#[derive(Debug, thiserror::Error)]
pub enum PcaError {
    /// Fewer than 2 examples.
    #[error("PCA needs at least 2 examples, got {0}")]
    TooFew(usize),
    /// A value of the data is not finite.
    #[error("PCA data contain a non-finite value (example {example}, value {index})")]
    NonFinite {
        /// The example (column), counted from 0.
        example: usize,
        /// The value (row), counted from 0.
        index: usize,
    },
    /// The symmetric eigen-decomposition did not converge.
    #[error("the eigen-decomposition did not converge")]
    NoConvergence,
}

/// A fitted PCA: `x ≈ mean + basis · b`, `b = basisᵀ (x − mean)`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Pca {
    pub mean: DVector<f64>,
    /// D × k, orthonormal columns, in order of decreasing variance.
    pub basis: DMatrix<f64>,
    /// Variance along each kept axis (covariance eigenvalues), decreasing.
    pub variances: Vec<f64>,
    /// Total variance of the data (trace of the covariance), kept modes or not.
    pub total_variance: f64,
}

/// Up to this many values the D×D covariance is decomposed directly even when D > N: its
/// eigenvectors are orthonormal to machine precision, while the snapshot method's lose
/// orthogonality in modes of tiny variance (error ~ ε·λ_max/λ).
const DIRECT_MAX_DIM: usize = 512;

/// Eigenvalues below this fraction of the largest are numerical zero (the data's rank).
const RANK_TOLERANCE: f64 = 1e-11;

/// The Gram matrix `Xᵀ X` of the columns of `x`, through faer on a view of `x`: no transposed
/// copy of the data (faer and nalgebra's `X.transpose() * &X` measured alike, 2.3–2.8 s at
/// 18,000 × 1,000 under load; `tr_mul` was 50× slower).
pub fn gram(x: &DMatrix<f64>) -> DMatrix<f64> {
    let (d, n) = x.shape();
    let xf = faer::MatRef::from_column_major_slice(x.as_slice(), d, n);
    let gf = xf.transpose() * xf;
    DMatrix::from_fn(n, n, |i, j| gf[(i, j)])
}

/// How many of the decreasing eigenvalues `vals` are not numerical zero: those above
/// `RANK_TOLERANCE` (10⁻¹¹) times the largest, and positive.
pub fn rank(vals: &[f64]) -> usize {
    let top = vals.first().copied().unwrap_or(0.0).max(0.0);
    vals.iter()
        .take_while(|&&l| l > top * RANK_TOLERANCE && l > 0.0)
        .count()
}

/// The fewest leading values of `variances` (decreasing) that sum to `fraction` of `total`;
/// all of them when `fraction >= 1`, `total` is not positive, or they never get there.
pub(crate) fn modes_for_fraction(variances: &[f64], total: f64, fraction: f64) -> usize {
    if fraction >= 1.0 || total <= 0.0 {
        return variances.len();
    }
    let mut acc = 0.0;
    for (k, v) in variances.iter().enumerate() {
        acc += v;
        if acc >= fraction * total {
            return k + 1;
        }
    }
    variances.len()
}

/// Symmetric eigen-decomposition by faer (its `self_adjoint_eigen`), eigenvalues in
/// decreasing order with their eigenvectors as columns.
pub(crate) fn sym_eigen(m: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), PcaError> {
    let n = m.nrows();
    let fm = faer::Mat::<f64>::from_fn(n, n, |i, j| m[(i, j)]);
    let evd = fm
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| PcaError::NoConvergence)?;
    let s = evd.S().column_vector();
    let u = evd.U();
    // faer sorts increasing; reverse.
    let vals: Vec<f64> = (0..n).rev().map(|i| s[i]).collect();
    let vecs = DMatrix::from_fn(n, n, |i, j| u[(i, n - 1 - j)]);
    Ok((vals, vecs))
}

impl Pca {
    /// Fits a PCA to `data` (D × N, one column an example), keeping every mode of non-zero
    /// variance. Each axis's sign is fixed so that its largest-magnitude entry is positive,
    /// which makes results reproducible.
    pub fn fit(data: &DMatrix<f64>) -> Result<Pca, PcaError> {
        let (d, n) = data.shape();
        if n < 2 {
            return Err(PcaError::TooFew(n));
        }
        if let Some(pos) = data.iter().position(|v| !v.is_finite()) {
            return Err(PcaError::NonFinite {
                example: pos / d,
                index: pos % d,
            });
        }
        let mean = data.column_mean();
        let mut x = data.clone();
        for mut col in x.column_iter_mut() {
            col -= &mean;
        }
        let denom = (n - 1) as f64;
        let total_variance = x.iter().map(|v| v * v).sum::<f64>() / denom;
        let (vals, mut basis) = if d > n.max(DIRECT_MAX_DIM) {
            let (vals, v) = sym_eigen(&gram(&x))?;
            let k = rank(&vals);
            let vk = v.columns(0, k).into_owned();
            let mut u = &x * vk;
            for (j, mut col) in u.column_iter_mut().enumerate() {
                col /= vals[j].sqrt();
            }
            (vals[..k].to_vec(), u)
        } else {
            let c = &x * x.transpose();
            let (vals, v) = sym_eigen(&c)?;
            let k = rank(&vals);
            (vals[..k].to_vec(), v.columns(0, k).into_owned())
        };
        for mut col in basis.column_iter_mut() {
            let imax = col.iamax();
            if col[imax] < 0.0 {
                col.neg_mut();
            }
        }
        let variances = vals.iter().map(|l| l / denom).collect();
        Ok(Pca {
            mean,
            basis,
            variances,
            total_variance,
        })
    }

    /// Number of kept modes.
    pub fn n_modes(&self) -> usize {
        self.variances.len()
    }

    /// Fraction of the total variance the kept modes capture.
    pub fn captured(&self) -> f64 {
        if self.total_variance > 0.0 {
            self.variances.iter().sum::<f64>() / self.total_variance
        } else {
            1.0
        }
    }

    /// The smallest number of leading modes capturing `fraction` of the total variance;
    /// `fraction >= 1` keeps every mode.
    pub(crate) fn modes_for(&self, fraction: f64) -> usize {
        modes_for_fraction(&self.variances, self.total_variance, fraction)
    }

    /// The first `k` modes only.
    pub fn truncated(&self, k: usize) -> Pca {
        let k = k.min(self.n_modes());
        Pca {
            mean: self.mean.clone(),
            basis: self.basis.columns(0, k).into_owned(),
            variances: self.variances[..k].to_vec(),
            total_variance: self.total_variance,
        }
    }

    /// Parameters of `x`: `basisᵀ (x − mean)`.
    pub fn project(&self, x: &DVector<f64>) -> DVector<f64> {
        self.basis.tr_mul(&(x - &self.mean))
    }

    /// `mean + basis · b`.
    pub fn reconstruct(&self, b: &DVector<f64>) -> DVector<f64> {
        &self.mean + &self.basis * b
    }
}

impl Pca {
    /// Appends this PCA to a section payload.
    pub fn write(&self, w: &mut ByteWriter) {
        w.f64s(self.mean.as_slice());
        w.u64(self.basis.ncols() as u64);
        w.f64s(self.basis.as_slice());
        w.f64s(&self.variances);
        w.f64(self.total_variance);
    }

    /// Reads a PCA written by [`write`](Self::write), checking its dimensions agree.
    pub fn read(r: &mut ByteReader) -> Result<Pca, DecodeError> {
        let mean = r.f64s()?;
        let k = r.u64()? as usize;
        let basis = r.f64s()?;
        let variances = r.f64s()?;
        let total_variance = r.f64()?;
        if k != variances.len() || basis.len() != mean.len().saturating_mul(k) {
            return Err(r.error(format!(
                "PCA of {} values with {k} modes has {} basis numbers and {} variances",
                mean.len(),
                basis.len(),
                variances.len()
            )));
        }
        if let Some(i) = mean.iter().position(|v| !v.is_finite()) {
            return Err(r.error(format!("PCA mean value {i} is {}", mean[i])));
        }
        if let Some(i) = basis.iter().position(|v| !v.is_finite()) {
            return Err(r.error(format!(
                "PCA basis number {i} (mode {}) is {}",
                i / mean.len().max(1),
                basis[i]
            )));
        }
        if let Some(i) = variances.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(r.error(format!(
                "PCA variance of mode {i} is {} (expected finite and >= 0)",
                variances[i]
            )));
        }
        if !(total_variance.is_finite() && total_variance >= 0.0) {
            return Err(r.error(format!(
                "PCA total variance is {total_variance} (expected finite and >= 0)"
            )));
        }
        Ok(Pca {
            basis: DMatrix::from_vec(mean.len(), k, basis),
            mean: DVector::from_vec(mean),
            variances,
            total_variance,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn random(d: usize, n: usize, seed: u64) -> DMatrix<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let nd = Normal::new(0.0, 1.0).unwrap();
        DMatrix::from_fn(d, n, |_, _| nd.sample(&mut rng))
    }

    #[test]
    fn all_modes_reconstruct_training_examples_exactly_when_d_exceeds_n() {
        let x = random(500, 30, 1);
        let pca = Pca::fit(&x).unwrap();
        assert_eq!(pca.n_modes(), 29);
        for j in 0..30 {
            let col = x.column(j).into_owned();
            let back = pca.reconstruct(&pca.project(&col));
            let err = (&back - &col).amax();
            assert!(err < 1e-10, "example {j}: max error {err}");
        }
        assert!((pca.captured() - 1.0).abs() < 1e-10);
    }

    #[test]
    fn all_modes_reconstruct_exactly_when_n_exceeds_d() {
        let x = random(6, 40, 2);
        let pca = Pca::fit(&x).unwrap();
        assert_eq!(pca.n_modes(), 6);
        let col = x.column(7).into_owned();
        assert!((pca.reconstruct(&pca.project(&col)) - &col).amax() < 1e-10);
    }

    #[test]
    fn basis_is_orthonormal_and_variances_decrease() {
        let pca = Pca::fit(&random(300, 25, 3)).unwrap();
        let g = pca.basis.transpose() * &pca.basis;
        assert!((g - DMatrix::identity(24, 24)).amax() < 1e-10);
        assert!(pca.variances.windows(2).all(|w| w[0] >= w[1]));
    }

    #[test]
    fn variance_fraction_picks_the_fewest_modes() {
        let mut x = random(50, 20, 4);
        for j in 0..20 {
            x[(0, j)] *= 100.0;
        }
        let pca = Pca::fit(&x).unwrap();
        assert_eq!(pca.modes_for(0.5), 1);
        assert_eq!(pca.modes_for(1.0), pca.n_modes());
    }

    #[test]
    fn one_example_is_an_error() {
        assert!(matches!(
            Pca::fit(&random(5, 1, 5)),
            Err(PcaError::TooFew(1))
        ));
    }
}
