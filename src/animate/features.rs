//! Dynamic features: the Δ and Δ² windows that phone models learn and MLPG inverts.
//!
//! With frames `c[0..T]` and the edges padded by repeating the first and last frame,
//! `Δc[t] = 0.5·(c[t+1] − c[t−1])` and `Δ²c[t] = c[t+1] − 2·c[t] + c[t−1]`. Training and
//! generation use exactly these windows (including the edge padding), so the Gaussians of the
//! dynamic features describe what MLPG will be asked to reproduce.

use nalgebra::DVector;

/// The Δ window over offsets −1, 0, +1.
pub(crate) const DELTA_WINDOW: [f64; 3] = [-0.5, 0.0, 0.5];
/// The Δ² window over offsets −1, 0, +1.
pub(crate) const DELTA2_WINDOW: [f64; 3] = [1.0, -2.0, 1.0];

/// Index `t + offset` clamped to `0..n` (the edge padding of every window).
pub(crate) fn clamped(t: usize, offset: isize, n: usize) -> usize {
    (t as isize + offset).clamp(0, n as isize - 1) as usize
}

/// The observation vector of every frame: `[c, Δc, Δ²c]` stacked (length `3·dim`).
pub(crate) fn observations(c: &[DVector<f64>]) -> Vec<DVector<f64>> {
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

/// [`observations`] with the sentence's mean velocity taken out of `Δc`: what phone models
/// learn from. A slow drift across a whole sentence (lighting, a head turning) is a constant
/// velocity that has nothing to do with the phones; left in, every state's `Δc` mean carries
/// a sample of it, and MLPG, which integrates the `Δc` means, turns those samples into drift
/// of its own. Articulation starts and ends at rest, so its velocity averages to about zero
/// over a sentence and is left as it was.
pub(crate) fn drift_free_observations(c: &[DVector<f64>]) -> Vec<DVector<f64>> {
    let mut obs = observations(c);
    let n = obs.len();
    if n == 0 {
        return obs;
    }
    let dim = c[0].len();
    for d in dim..2 * dim {
        let mean = obs.iter().map(|o| o[d]).sum::<f64>() / n as f64;
        for o in obs.iter_mut() {
            o[d] -= mean;
        }
    }
    obs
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

    #[test]
    fn a_sentence_long_drift_leaves_no_velocity_but_articulation_keeps_its_own() {
        // A ramp (drift) plus a rise and fall (a gesture from rest back to rest).
        let gesture = [0.0, 0.0, 1.0, 3.0, 1.0, 0.0, 0.0];
        let c: Vec<DVector<f64>> = gesture
            .iter()
            .enumerate()
            .map(|(t, g)| DVector::from_vec(vec![0.7 * t as f64, *g]))
            .collect();
        let raw = observations(&c);
        let free = drift_free_observations(&c);
        let mean = |o: &[DVector<f64>], d: usize| o.iter().map(|x| x[d]).sum::<f64>() / 7.0;
        assert!(mean(&raw, 2) > 0.5);
        assert!(mean(&free, 2).abs() < 1e-12);
        for t in 0..7 {
            // The gesture's velocity is untouched (it already averages to zero).
            assert!((free[t][3] - raw[t][3]).abs() < 1e-12);
            // Static and Δ² features are never changed.
            for d in [0, 1, 4, 5] {
                assert_eq!(free[t][d], raw[t][d]);
            }
        }
    }
}
