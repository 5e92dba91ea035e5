//! The two baselines MLPG is compared with. Both use the same context-dependent models, so
//! the comparison isolates the generator: each phone's *target* is the static mean of its
//! middle state in context.
//!
//! - **Steps**: every frame shows its phone's target, held for the whole segment.
//! - **Spline**: a Catmull–Rom spline (the `splines` crate) through the targets placed at the
//!   phone centres, held flat before the first centre and after the last.

use super::phone_models::{Context, PhoneModels};
use crate::phonetics::Alignment;
use nalgebra::DVector;
use splines::{Interpolation, Key, Spline};

/// The target c of every segment: its middle state's static mean in context.
pub(crate) fn phone_targets(models: &PhoneModels, alignment: &Alignment) -> Vec<DVector<f64>> {
    let mid = models.states() / 2;
    let n = models.n_modes();
    (0..alignment.segments.len())
        .map(|i| {
            let g = models.gaussian(&Context::of(alignment, i), mid);
            DVector::from_column_slice(&g.mean[..n])
        })
        .collect()
}

/// Steps: the phone target held over each segment.
pub fn steps(
    models: &PhoneModels,
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
) -> Vec<DVector<f64>> {
    let targets = phone_targets(models, alignment);
    alignment
        .frame_segments(fps, n_frames)
        .into_iter()
        .map(|s| targets[s].clone())
        .collect()
}

/// Spline: Catmull–Rom through the phone targets at the phone centres.
pub fn spline(
    models: &PhoneModels,
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
) -> Vec<DVector<f64>> {
    let targets = phone_targets(models, alignment);
    let centres: Vec<f64> = alignment.segments.iter().map(|s| s.mid_s()).collect();
    let n = models.n_modes();
    let mut out = vec![DVector::zeros(n); n_frames];
    for d in 0..n {
        // Repeat the end keys outside the range so Catmull–Rom has neighbours everywhere.
        let (first, last) = (centres[0], centres[centres.len() - 1]);
        let mut keys = vec![Key::new(
            first - 1.0,
            targets[0][d],
            Interpolation::CatmullRom,
        )];
        keys.extend(
            centres
                .iter()
                .zip(&targets)
                .map(|(&t, v)| Key::new(t, v[d], Interpolation::CatmullRom)),
        );
        keys.push(Key::new(
            last + 1.0,
            targets[targets.len() - 1][d],
            Interpolation::CatmullRom,
        ));
        let sp = Spline::from_vec(keys);
        for (k, o) in out.iter_mut().enumerate() {
            let t = k as f64 / fps;
            o[d] = if t <= first {
                targets[0][d]
            } else if t >= last {
                targets[targets.len() - 1][d]
            } else {
                sp.sample(t)
                    .unwrap_or(targets[alignment.segment_at(t).unwrap_or(0)][d])
            };
        }
    }
    out
}
