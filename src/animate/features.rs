//! Dynamic features: the Δ and Δ² windows that phone models learn and MLPG inverts.
//!
//! With frames `c[0..T]` and the edges padded by repeating the first and last frame,
//! `Δc[t] = 0.5·(c[t+1] − c[t−1])` and `Δ²c[t] = c[t+1] − 2·c[t] + c[t−1]`. Training and
//! generation use exactly these windows (including the edge padding), so the Gaussians of the
//! dynamic features describe what MLPG will be asked to reproduce.

use nalgebra::DVector;

/// The Δ window over offsets −1, 0, +1.
pub const DELTA_WINDOW: [f64; 3] = [-0.5, 0.0, 0.5];
/// The Δ² window over offsets −1, 0, +1.
pub const DELTA2_WINDOW: [f64; 3] = [1.0, -2.0, 1.0];

/// Index `t + offset` clamped to `0..n` (the edge padding of every window).
pub fn clamped(t: usize, offset: isize, n: usize) -> usize {
    (t as isize + offset).clamp(0, n as isize - 1) as usize
}

/// The observation vector of every frame: `[c, Δc, Δ²c]` stacked (length `3·dim`).
pub fn observations(c: &[DVector<f64>]) -> Vec<DVector<f64>> {
    let n = c.len();
    if n == 0 {
        return Vec::new();
    }
    let dim = c[0].len();
    (0..n)
        .map(|t| {
            let (a, b) = (&c[clamped(t, -1, n)], &c[clamped(t, 1, n)]);
            let mut o = DVector::zeros(3 * dim);
            for d in 0..dim {
                o[d] = c[t][d];
                o[dim + d] = DELTA_WINDOW[0] * a[d] + DELTA_WINDOW[2] * b[d];
                o[2 * dim + d] =
                    DELTA2_WINDOW[0] * a[d] + DELTA2_WINDOW[1] * c[t][d] + DELTA2_WINDOW[2] * b[d];
            }
            o
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_of_a_ramp_are_its_slope_and_zero_curvature() {
        let c: Vec<DVector<f64>> = (0..6)
            .map(|t| DVector::from_element(1, 2.0 * t as f64))
            .collect();
        let o = observations(&c);
        for t in 1..5 {
            assert!((o[t][1] - 2.0).abs() < 1e-12);
            assert!(o[t][2].abs() < 1e-12);
        }
        // Edges are padded by repetition: half the slope, and a curvature step.
        assert!((o[0][1] - 1.0).abs() < 1e-12);
        assert!((o[0][2] - 2.0).abs() < 1e-12);
    }
}
