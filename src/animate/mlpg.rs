//! Maximum-likelihood parameter generation (Tokuda et al. 2000) for one parameter dimension.
//!
//! Given per-frame Gaussians of the static value, its Δ and its Δ² (mean `μ`, precision
//! `1/σ²`, diagonal), the trajectory `x` that maximises the likelihood of `o = W·x` solves
//! `(Wᵀ Σ⁻¹ W) x = Wᵀ Σ⁻¹ μ`. With 3-tap windows `Wᵀ Σ⁻¹ W` is symmetric, positive definite
//! (the static precisions are positive) and pentadiagonal, so a banded Cholesky factorisation
//! `L Lᵀ` with two sub-diagonals solves it in `O(T)`.

use super::features::{clamped, DELTA2_WINDOW, DELTA_WINDOW};

/// MLPG failure (only on non-finite or non-positive precisions).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("MLPG system is not positive definite at frame {frame} (precisions must be finite and the static ones positive)")]
pub struct NotPositiveDefinite {
    /// The first frame whose system was not positive definite.
    pub frame: usize,
}

/// The pentadiagonal system `A x = b`, `A` stored by its diagonal and two sub-diagonals.
#[derive(Clone, Debug, Default)]
pub(crate) struct BandedSystem {
    /// `A[t][t]`.
    pub d0: Vec<f64>,
    /// `A[t][t−1]` (entry 0 unused).
    pub d1: Vec<f64>,
    /// `A[t][t−2]` (entries 0 and 1 unused).
    pub d2: Vec<f64>,
    pub b: Vec<f64>,
}

impl BandedSystem {
    /// Zeroed system for `n` frames (reuses the allocation).
    pub(crate) fn reset(&mut self, n: usize) {
        for v in [&mut self.d0, &mut self.d1, &mut self.d2, &mut self.b] {
            v.clear();
            v.resize(n, 0.0);
        }
    }

    /// Adds one window observation `Σ_k w_k x[t+k−1] ~ N(mean, 1/precision)` to the system.
    fn add(&mut self, t: usize, w: &[f64; 3], mean: f64, precision: f64) {
        let n = self.d0.len();
        // Window taps with edge padding; `add_taps` merges taps that land on the same frame.
        let mut taps = [(0usize, 0.0f64); 3];
        let mut m = 0;
        for (k, &wk) in w.iter().enumerate() {
            if wk != 0.0 {
                taps[m] = (clamped(t, k as isize - 1, n), wk);
                m += 1;
            }
        }
        self.add_taps(&taps[..m], mean, precision);
    }

    /// Adds the observation `Σ w·x[i] ~ N(mean, 1/precision)` over `taps` `(i, w)` (at most
    /// three, spanning at most three consecutive frames; repeated frames are merged).
    pub(crate) fn add_taps(&mut self, taps: &[(usize, f64)], mean: f64, precision: f64) {
        let mut idx = [0usize; 3];
        let mut cof = [0.0f64; 3];
        let mut m = 0;
        for &(i, wk) in taps {
            if let Some(j) = idx[..m].iter().position(|&x| x == i) {
                cof[j] += wk;
            } else {
                idx[m] = i;
                cof[m] = wk;
                m += 1;
            }
        }
        for a in 0..m {
            self.b[idx[a]] += cof[a] * precision * mean;
            for b in 0..m {
                if idx[a] < idx[b] {
                    continue;
                }
                let v = cof[a] * cof[b] * precision;
                match idx[a] - idx[b] {
                    0 => self.d0[idx[a]] += v,
                    1 => self.d1[idx[a]] += v,
                    _ => self.d2[idx[a]] += v,
                }
            }
        }
    }

    /// Solves `A x = b` in place of a banded Cholesky factorisation; `x` gets the solution.
    pub(crate) fn solve(&mut self, x: &mut Vec<f64>) -> Result<(), NotPositiveDefinite> {
        let n = self.d0.len();
        // Factor: L's sub-diagonals overwrite d1, d2 and the *reciprocal* of its diagonal
        // overwrites d0, so the serial recurrences below multiply instead of divide.
        for t in 0..n {
            let l2 = if t >= 2 {
                self.d2[t] * self.d0[t - 2]
            } else {
                0.0
            };
            let l1 = if t >= 1 {
                let prev_l1 = if t >= 2 { self.d1[t - 1] } else { 0.0 };
                (self.d1[t] - l2 * prev_l1) * self.d0[t - 1]
            } else {
                0.0
            };
            let s = self.d0[t] - l1 * l1 - l2 * l2;
            if !s.is_finite() || s <= 0.0 {
                return Err(NotPositiveDefinite { frame: t });
            }
            self.d0[t] = 1.0 / s.sqrt();
            self.d1[t] = l1;
            self.d2[t] = l2;
        }
        // Forward substitution L y = b (y stored in b).
        for t in 0..n {
            let mut v = self.b[t];
            if t >= 1 {
                v -= self.d1[t] * self.b[t - 1];
            }
            if t >= 2 {
                v -= self.d2[t] * self.b[t - 2];
            }
            self.b[t] = v * self.d0[t];
        }
        // Back substitution Lᵀ x = y.
        x.clear();
        x.resize(n, 0.0);
        for t in (0..n).rev() {
            let mut v = self.b[t];
            if t + 1 < n {
                v -= self.d1[t + 1] * x[t + 1];
            }
            if t + 2 < n {
                v -= self.d2[t + 2] * x[t + 2];
            }
            x[t] = v * self.d0[t];
        }
        Ok(())
    }
}

/// The most likely trajectory of one dimension. `mean[t]` and `precision[t]` hold the static,
/// Δ and Δ² Gaussians of frame `t`; `sys` is scratch space reused across calls.
pub(crate) fn generate_1d(
    mean: &[[f64; 3]],
    precision: &[[f64; 3]],
    sys: &mut BandedSystem,
    out: &mut Vec<f64>,
) -> Result<(), NotPositiveDefinite> {
    let n = mean.len().min(precision.len());
    sys.reset(n);
    let static_window = [0.0, 1.0, 0.0];
    for t in 0..n {
        let (m, p) = (mean[t], precision[t]);
        if t == 0 || t + 1 >= n {
            // Edge frames: padded windows, through the general accumulation.
            sys.add(t, &static_window, m[0], p[0]);
            if n > 1 {
                sys.add(t, &DELTA_WINDOW, m[1], p[1]);
                sys.add(t, &DELTA2_WINDOW, m[2], p[2]);
            }
            continue;
        }
        // Interior frames: the same sums written out for the windows [-½, 0, ½] and [1, -2, 1].
        debug_assert_eq!(DELTA_WINDOW, [-0.5, 0.0, 0.5]);
        debug_assert_eq!(DELTA2_WINDOW, [1.0, -2.0, 1.0]);
        let (p1q, p2) = (0.25 * p[1], p[2]);
        sys.d0[t - 1] += p1q + p2;
        sys.d0[t] += p[0] + 4.0 * p2;
        sys.d0[t + 1] += p1q + p2;
        sys.d1[t] -= 2.0 * p2;
        sys.d1[t + 1] -= 2.0 * p2;
        sys.d2[t + 1] += p2 - p1q;
        let (b1, b2) = (0.5 * p[1] * m[1], p2 * m[2]);
        sys.b[t - 1] += b2 - b1;
        sys.b[t] += p[0] * m[0] - 2.0 * b2;
        sys.b[t + 1] += b1 + b2;
    }
    sys.solve(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense `Wᵀ Σ⁻¹ W` solve by Gaussian elimination, as the reference.
    fn dense(mean: &[[f64; 3]], prec: &[[f64; 3]]) -> Vec<f64> {
        let n = mean.len();
        let mut a = vec![vec![0.0; n]; n];
        let mut b = vec![0.0; n];
        let wins = [[0.0, 1.0, 0.0], DELTA_WINDOW, DELTA2_WINDOW];
        for t in 0..n {
            for (k, w) in wins.iter().enumerate() {
                let mut row = vec![0.0; n];
                for (j, wj) in w.iter().enumerate() {
                    row[clamped(t, j as isize - 1, n)] += wj;
                }
                for i in 0..n {
                    b[i] += row[i] * prec[t][k] * mean[t][k];
                    for j in 0..n {
                        a[i][j] += row[i] * row[j] * prec[t][k];
                    }
                }
            }
        }
        for i in 0..n {
            for r in i + 1..n {
                let f = a[r][i] / a[i][i];
                for c in i..n {
                    a[r][c] -= f * a[i][c];
                }
                b[r] -= f * b[i];
            }
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|c| a[i][c] * x[c]).sum();
            x[i] = (b[i] - s) / a[i][i];
        }
        x
    }

    #[test]
    fn banded_solve_matches_dense_solve() {
        let n = 23;
        let mean: Vec<[f64; 3]> = (0..n)
            .map(|t| {
                let t = t as f64;
                [
                    (t * 0.7).sin() * 3.0,
                    (t * 0.3).cos(),
                    0.1 * (t * 1.3).sin(),
                ]
            })
            .collect();
        let prec: Vec<[f64; 3]> = (0..n)
            .map(|t| {
                [
                    1.0 + (t % 5) as f64,
                    4.0 + (t % 3) as f64,
                    10.0 / (1.0 + (t % 4) as f64),
                ]
            })
            .collect();
        let mut sys = BandedSystem::default();
        let mut x = Vec::new();
        generate_1d(&mean, &prec, &mut sys, &mut x).unwrap();
        let reference = dense(&mean, &prec);
        for (a, b) in x.iter().zip(&reference) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn without_dynamic_precision_the_trajectory_is_the_static_means() {
        let mean = vec![[1.0, 5.0, 5.0], [-2.0, 5.0, 5.0], [3.0, 5.0, 5.0]];
        let prec = vec![[2.0, 0.0, 0.0]; 3];
        let (mut sys, mut x) = (BandedSystem::default(), Vec::new());
        generate_1d(&mean, &prec, &mut sys, &mut x).unwrap();
        assert_eq!(x.len(), 3);
        for (a, m) in x.iter().zip(&mean) {
            assert!((a - m[0]).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_static_precision_is_reported_not_a_panic() {
        let mean = vec![[0.0; 3]; 4];
        let prec = vec![[0.0; 3]; 4];
        let (mut sys, mut x) = (BandedSystem::default(), Vec::new());
        assert_eq!(
            generate_1d(&mean, &prec, &mut sys, &mut x),
            Err(NotPositiveDefinite { frame: 0 })
        );
    }
}
