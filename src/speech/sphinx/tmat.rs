//! HMM transition matrices (`transition_matrices`): for each matrix, the probability of going
//! from each emitting state to each state, the last being the exit.

use super::s3::S3Reader;
use super::ModelFileError;

/// Sphinx's floor for non-zero transition probabilities (`-tmatfloor`).
pub const TRANSITION_FLOOR: f32 = 1e-4;

/// Reads the matrices as ln probabilities (`-inf` where a transition is impossible), laid out
/// `[matrix][from][to]`, `to` running over the `n_state` emitting states and the exit.
pub fn read_tmat(bytes: &[u8], file: &str) -> Result<(usize, usize, Vec<f32>), ModelFileError> {
    let mut r = S3Reader::new(bytes, file)?;
    let n_tmat = r.count("matrix count", 1 << 16)?;
    let n_src = r.count("source states", 16)?;
    let n_dst = r.count("destination states", 17)?;
    let n = r.count("value count", 1 << 24)?;
    if n_dst != n_src + 1 || n != n_tmat * n_src * n_dst || n_src == 0 {
        return Err(ModelFileError::new(
            file,
            format!("{n_tmat} matrices of {n_src} × {n_dst} cannot hold {n} values (expected {n_src}+1 destinations)"),
        ));
    }
    let mut tp = r.f32s(n, "transition probabilities")?;
    r.finish()?;
    for (m, mat) in tp.chunks_mut(n_src * n_dst).enumerate() {
        for (from, row) in mat.chunks_mut(n_dst).enumerate() {
            if row.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(ModelFileError::new(
                    file,
                    format!("matrix {m}, state {from}: a probability is negative or not a number"),
                ));
            }
            for (to, v) in row.iter().enumerate() {
                if *v > 0.0 && to < from {
                    return Err(ModelFileError::new(
                        file,
                        format!("matrix {m} goes back from state {from} to {to}; only left-to-right models are supported"),
                    ));
                }
            }
            let sum: f32 = row.iter().sum();
            if sum <= 0.0 {
                return Err(ModelFileError::new(
                    file,
                    format!("matrix {m}, state {from}: no way out"),
                ));
            }
            for v in row.iter_mut() {
                *v /= sum;
                if *v > 0.0 && *v < TRANSITION_FLOOR {
                    *v = TRANSITION_FLOOR;
                }
            }
            let sum: f32 = row.iter().sum();
            for v in row.iter_mut() {
                *v = if *v > 0.0 {
                    (*v / sum).ln()
                } else {
                    f32::NEG_INFINITY
                };
            }
        }
    }
    Ok((n_tmat, n_src, tp))
}
