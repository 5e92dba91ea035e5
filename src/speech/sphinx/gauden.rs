//! Gaussian codebooks (`means`, `variances`): `n_codebook × n_stream × n_density` diagonal
//! Gaussians, one codebook a base phone in a phonetically tied (PTM) model.

use super::s3::S3Reader;
use super::ModelFileError;

/// Sphinx's variance floor (`-varfloor`).
pub const VARIANCE_FLOOR: f32 = 1e-4;

/// The dimensions of a Gaussian parameter file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GaudenShape {
    /// Codebooks.
    pub n_codebook: usize,
    /// Gaussians a codebook and stream.
    pub n_density: usize,
    /// Dimensions of each feature stream.
    pub stream_len: Vec<usize>,
}

impl GaudenShape {
    /// Total feature dimension.
    pub fn dim(&self) -> usize {
        self.stream_len.iter().sum()
    }
}

/// Reads one Gaussian parameter file: its shape and its values, laid out
/// `[codebook][stream][density][dimension]`.
pub fn read_gauden(bytes: &[u8], file: &str) -> Result<(GaudenShape, Vec<f32>), ModelFileError> {
    let mut r = S3Reader::new(bytes, file)?;
    let n_codebook = r.count("codebook count", 4096)?;
    let n_stream = r.count("stream count", 16)?;
    let n_density = r.count("densities per codebook", 1 << 16)?;
    let mut stream_len = Vec::with_capacity(n_stream);
    for _ in 0..n_stream {
        stream_len.push(r.count("stream length", 1024)?);
    }
    let n = r.count("value count", 1 << 28)?;
    let shape = GaudenShape {
        n_codebook,
        n_density,
        stream_len,
    };
    let expected = n_codebook * n_density * shape.dim();
    if n != expected || n == 0 {
        return Err(ModelFileError::new(
            file,
            format!(
                "holds {n} values, expected {n_codebook} codebooks × {n_density} densities × {} dimensions",
                shape.dim()
            ),
        ));
    }
    let values = r.f32s(n, "Gaussian parameters")?;
    r.finish()?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(ModelFileError::new(
            file,
            format!("value {i} is not a finite number"),
        ));
    }
    Ok((shape, values))
}
