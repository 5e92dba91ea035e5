//! Realistic synthetic parameter tracks for tests, benches and rate tables while no trained
//! model is at hand: t modes whose s.d. falls as `SD1 · k^-0.9`, each an AR(2) resonance at a
//! random 2–8 Hz (the syllable and articulation rates of speech) with pole radius 0.9, and a
//! slowly drifting pose with sub-pixel jitter.

use crate::geometry::Pose;
use crate::model::params::{FrameParams, Params};
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// s.d. of the first mode (combined-model units of a few hundred, as AAM parameters are).
pub(crate) const SD1: f64 = 300.0;

/// `SD1 · k^-0.9` for k = 1..=t.
pub fn mode_sd(t: usize) -> Vec<f64> {
    (1..=t).map(|k| SD1 * (k as f64).powf(-0.9)).collect()
}

/// A track of `n_frames` frames at `fps` whose mode k has s.d. `sd[k]`.
pub fn track(name: &str, n_frames: usize, sd: &[f64], fps: f64, seed: u64) -> Params {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let r = 0.9f64;
    let burn_in = 100;
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(sd.len());
    for &s in sd {
        let f_hz: f64 = rng.random_range(2.0..8.0);
        let w = 2.0 * std::f64::consts::PI * f_hz / fps;
        let (a1, a2) = (2.0 * r * w.cos(), -r * r);
        // Stationary variance of x = a1 x' + a2 x'' + e per unit innovation variance.
        let var = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2).powi(2) - a1 * a1));
        let e_sd = s / var.sqrt();
        let (mut x1, mut x2) = (0.0, 0.0);
        let mut col = Vec::with_capacity(n_frames);
        for i in 0..n_frames + burn_in {
            let x = a1 * x1 + a2 * x2 + e_sd * normal.sample(&mut rng);
            x2 = x1;
            x1 = x;
            if i >= burn_in {
                col.push(x);
            }
        }
        cols.push(col);
    }
    let mut drift = [0.0f64; 4];
    let frames = (0..n_frames)
        .map(|i| {
            drift[0] = 0.995 * drift[0] + 0.0005 * normal.sample(&mut rng);
            drift[1] = 0.995 * drift[1] + 0.0005 * normal.sample(&mut rng);
            drift[2] = 0.99 * drift[2] + 0.1 * normal.sample(&mut rng);
            drift[3] = 0.99 * drift[3] + 0.1 * normal.sample(&mut rng);
            FrameParams {
                pose: Pose {
                    scale: 1.0 + drift[0],
                    rotation_rad: drift[1],
                    tx_px: 180.0 + drift[2] + 0.2 * normal.sample(&mut rng),
                    ty_px: 144.0 + drift[3] + 0.2 * normal.sample(&mut rng),
                },
                c: DVector::from_iterator(sd.len(), cols.iter().map(|c| c[i])),
            }
        })
        .collect();
    Params {
        sentence: name.to_string(),
        frames,
    }
}
