//! Band-limited audio: telephone speech at 8 kHz, game dialogue at 11.025 kHz. The shipped
//! model's mel filters reach 6.8 kHz; once such audio is resampled to the model's 16 kHz, a
//! filter above half its own rate holds only the resampler's residue, whose logarithm swings
//! from frame to frame and drags every cepstrum with it. Free recognition suffers most: on
//! the three recorded sentences at 8 kHz, audio-only cue agreement fell from 73.2% to 61.4%
//! (11.025 kHz: 58.6%).
//!
//! So the filters the recording lacks are left out, and each frame's cepstra are estimated
//! from the filters it has: the posterior mean of the cepstra given those log energies, under
//! a Gaussian prior over cepstra taken from the acoustic model's own Gaussians (the spread
//! of their means plus their average variance). Under a vague prior that is the
//! least-squares fit of the cepstra to the filters present; the fit to 19 of 25 filters is
//! badly conditioned (about 10⁴), and the prior's covariance holds it to how cepstra vary
//! in the speech the model knows. The estimate is shrunk: at 8 kHz c1…c12 keep 0.62–0.86 of
//! their spread. (Widening the model's variances by the estimate's own uncertainty, tried on
//! the static and Δ streams, gained nowhere consistently.) With cepstral mean normalisation
//! the prior's mean drops out; only its covariance shapes the estimate.
//!
//! Only with at least as many filters present as cepstra: at 4 kHz (12 of 25 filters)
//! audio-only agreement on the recordings / espeak-ng / en-us+f3 was 58.1 / 48.6 / 44.7%
//! estimated against 57.1 / 45.1 / 54.4% read as they are; at 6 kHz (16 filters) 64.4 / 51.8 /
//! 51.2% against 59.3 / 44.8 / 53.7%.

use nalgebra::{DMatrix, DVector};

/// Variance (ln energy², per filter) of what 13 cepstra do not describe in a frame's log mel
/// energies: how loosely the estimate follows the filters present. Audio-only cue agreement
/// on the three recorded sentences / twenty espeak-ng sentences / the same in en-us+f3, at
/// 8 kHz, for 0.03, 0.3, 1 and 3: 61.6/43.6/50.9, 66.9/51.7/59.2, 67.7/52.0/55.7 and
/// 55.3/49.7/51.2% (at 11.025 kHz 68.4/55.2/57.1, 71.7/57.8/57.9, 70.2/58.4/57.6 and
/// 60.4/55.6/52.7%); copying the last filter present into the ones missing gave
/// 65.4/48.3/59.6% and 71.7/54.3/58.9%.
pub const UNEXPLAINED_LOG_VAR: f64 = 0.3;

/// A Gaussian over a frame's (lifted, mean-normalised) static cepstra: what speech looks
/// like to the acoustic model.
#[derive(Clone, Debug)]
pub struct CepstralPrior {
    /// The mean of the model's density means.
    pub mean: DVector<f64>,
    /// Their covariance plus the densities' average variance.
    pub covariance: DMatrix<f64>,
}

impl CepstralPrior {
    /// The prior of densities given as (mean, variance) rows of the static cepstra, each
    /// counted once.
    pub fn of_densities<'a>(
        dim: usize,
        densities: impl Iterator<Item = (&'a [f32], &'a [f32])>,
    ) -> CepstralPrior {
        let mut sum = DVector::<f64>::zeros(dim);
        let mut outer = DMatrix::<f64>::zeros(dim, dim);
        let mut var = DVector::<f64>::zeros(dim);
        let mut n = 0f64;
        for (mu, v) in densities {
            let mu = DVector::from_iterator(dim, mu.iter().map(|&x| x as f64));
            outer.ger(1.0, &mu, &mu, 1.0);
            sum += &mu;
            var += DVector::from_iterator(dim, v.iter().map(|&x| x as f64));
            n += 1.0;
        }
        let n = n.max(1.0);
        let mean = sum / n;
        let mut covariance = outer / n - &mean * mean.transpose();
        for d in 0..dim {
            covariance[(d, d)] += var[d] / n;
        }
        CepstralPrior { mean, covariance }
    }
}

/// How many of the filters (given by their top edges, Hz, lowest first) lie wholly below
/// `band_hz`, half the rate the audio was recorded at. (A recording resampled up before it
/// reaches us is taken at its new rate: the rounding of its samples leaves a floor in the
/// empty filters that a quiet recording's top filters share, so they cannot be told apart,
/// and the model copes better with a floor than with a resampler's residue.)
pub fn filters_present(tops_hz: &[f64], band_hz: f64) -> usize {
    tops_hz.iter().take_while(|&&top| top <= band_hz).count()
}

/// The estimate of a frame's cepstra from its first `present` log mel energies.
#[derive(Clone, Debug)]
pub struct MissingBand {
    present: usize,
    /// `n_cep × present`: from the present energies' deviations to the cepstra's.
    gain: DMatrix<f64>,
    /// The prior mean, and what it predicts for the present energies.
    mean: DVector<f64>,
    predicted: DVector<f64>,
    /// `n_cep × n_filters`: lifted DCT, energies to cepstra.
    basis: DMatrix<f64>,
}

impl MissingBand {
    /// The estimate for `basis` (`n_cep × n_filters`, the front end's lifted DCT) with only
    /// the first `present` filters; `None` when the prior's covariance, or the system it
    /// leads to, cannot be inverted.
    pub fn new(prior: &CepstralPrior, basis: &DMatrix<f64>, present: usize) -> Option<MissingBand> {
        // Energies from cepstra: the smooth spectrum the cepstra describe.
        let synthesis = basis.clone().pseudo_inverse(1e-12).ok()?;
        let p = synthesis.rows(0, present).into_owned();
        let precision = prior.covariance.clone().try_inverse()?;
        // Posterior mean of c given y = P c + e, e ~ N(0, σ² I):
        // m + (σ² Σ⁻¹ + PᵀP)⁻¹ Pᵀ (y − P m).
        let normal = precision * UNEXPLAINED_LOG_VAR + p.transpose() * &p;
        let gain = normal.try_inverse()? * p.transpose();
        Some(MissingBand {
            present,
            predicted: &p * &prior.mean,
            mean: prior.mean.clone(),
            gain,
            basis: basis.clone(),
        })
    }

    /// Lifted cepstra (`n_frames × n_cep`) of the present filters' log mel energies
    /// (`n_frames × present`). With `normalised` (the model's cepstra are mean-normalised)
    /// each frame's deviation from the mean over the speech (`silent` frames left out of it)
    /// is estimated, around the cepstra of that mean spectrum with the last present filter
    /// carried up: a level that mean normalisation removes, but whose c0 its choice of loud
    /// frames reads. Otherwise each frame's cepstra are estimated outright.
    pub fn cepstra(&self, present_log_mel: &[f64], silent: &[bool], normalised: bool) -> Vec<f32> {
        let (v, nc) = (self.present, self.basis.nrows());
        let rows = present_log_mel.chunks_exact(v);
        let mut mean = DVector::<f64>::zeros(v);
        let mut centre = self.mean.clone();
        if normalised {
            let mut count = 0usize;
            for (row, _) in rows.clone().zip(silent).filter(|(_, &s)| !s) {
                mean += DVector::from_column_slice(row);
                count += 1;
            }
            if count > 0 {
                mean /= count as f64;
            }
            let level = DVector::from_fn(self.basis.ncols(), |j, _| mean[j.min(v - 1)]);
            centre += &self.basis * level;
        }
        let mut out = vec![0f32; rows.len() * nc];
        let mut d = DVector::<f64>::zeros(v);
        for (row, c) in rows.zip(out.chunks_exact_mut(nc)) {
            for j in 0..v {
                d[j] = row[j] - mean[j] - self.predicted[j];
            }
            let dc = &self.gain * &d;
            for (i, c) in c.iter_mut().enumerate() {
                *c = (centre[i] + dc[i]) as f32;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn basis(nc: usize, nf: usize) -> DMatrix<f64> {
        DMatrix::from_fn(nc, nf, |i, j| {
            let s = if i == 0 {
                (1.0 / nf as f64).sqrt()
            } else {
                (2.0 / nf as f64).sqrt()
            };
            s * (std::f64::consts::PI / nf as f64 * i as f64 * (j as f64 + 0.5)).cos()
        })
    }

    #[test]
    fn a_spectrum_thirteen_cepstra_describe_is_recovered_from_nineteen_of_its_filters() {
        let (nc, nf) = (13, 25);
        let b = basis(nc, nf);
        let prior = CepstralPrior {
            mean: DVector::zeros(nc),
            // Vague (the fit to 19 of 25 filters has a condition number near 10⁴): the estimate is
            // then the least-squares fit to the filters present.
            covariance: DMatrix::identity(nc, nc) * 1e12,
        };
        let fill = MissingBand::new(&prior, &b, 19).unwrap();
        let synthesis = b.clone().pseudo_inverse(1e-12).unwrap();
        // Frames whose log spectra are smooth (13 cepstra), around a level of 8.
        let frames: Vec<DVector<f64>> = (0..40)
            .map(|t| DVector::from_fn(nc, |i, _| if i == 0 { 0.0 } else { ((t * 7 + i * 3) % 11) as f64 / 5.0 - 1.0 } / (1 + i) as f64))
            .collect();
        let mut log_mel = Vec::new();
        for c in &frames {
            let y = &synthesis * c;
            log_mel.extend(y.iter().map(|v| v + 8.0));
        }
        let silent = vec![false; frames.len()];
        let present: Vec<f64> = log_mel
            .chunks_exact(nf)
            .flat_map(|row| row[..19].to_vec())
            .collect();
        let got = fill.cepstra(&present, &silent, true);
        let full: Vec<f64> = {
            let mut mean = DVector::<f64>::zeros(nf);
            for row in log_mel.chunks_exact(nf) {
                mean += DVector::from_column_slice(row);
            }
            mean /= frames.len() as f64;
            log_mel
                .chunks_exact(nf)
                .flat_map(|row| {
                    (&b * (DVector::from_column_slice(row) - &mean))
                        .iter()
                        .copied()
                        .collect::<Vec<_>>()
                })
                .collect()
        };
        // Deviations from the utterance mean match the full-band cepstra's closely.
        let mean_of = |v: &[f32], i: usize| {
            v.chunks_exact(nc).map(|c| c[i] as f64).sum::<f64>() / frames.len() as f64
        };
        let mut worst = 0f64;
        for (t, c) in got.chunks_exact(nc).enumerate() {
            for i in 1..nc {
                let dev = c[i] as f64 - mean_of(&got, i);
                worst = worst.max((dev - full[t * nc + i]).abs());
            }
        }
        assert!(worst < 1e-3, "worst cepstral error {worst}");
    }

    #[test]
    fn filters_above_the_band_are_missing() {
        let tops = [1000.0, 2000.0, 3000.0, 4100.0, 5000.0];
        assert_eq!(filters_present(&tops, 8000.0), 5);
        assert_eq!(filters_present(&tops, 4000.0), 3);
        assert_eq!(filters_present(&tops, 500.0), 0);
    }
}
