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
    // A pass without an early exit, which the compiler vectorises; the position only on error.
    if values.iter().fold(false, |bad, v| bad | !v.is_finite()) {
        let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        return Err(ModelFileError::new(
            file,
            format!("value {i} is not a finite number"),
        ));
    }
    Ok((shape, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Gaussian file of 1 codebook, 1 stream of 2 dimensions and 2 densities.
    fn file(values: [f32; 4]) -> Vec<u8> {
        let mut b = b"s3\nversion 1.0\nendhdr\n".to_vec();
        b.extend_from_slice(&0x1122_3344u32.to_le_bytes());
        for w in [1u32, 1, 2, 2, 4] {
            b.extend_from_slice(&w.to_le_bytes());
        }
        for v in values {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    #[test]
    fn reads_the_values_and_refuses_one_that_is_not_finite_naming_it() {
        let (shape, v) = read_gauden(&file([0.5, -1.0, 2.0, 3.5]), "means").unwrap();
        assert_eq!((shape.n_codebook, shape.n_density), (1, 2));
        assert_eq!(shape.stream_len, vec![2]);
        assert_eq!(v, vec![0.5, -1.0, 2.0, 3.5]);
        let e = read_gauden(&file([0.5, -1.0, f32::NAN, 3.5]), "bad/means")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad/means") && e.contains("value 2 "), "{e}");
    }
}
