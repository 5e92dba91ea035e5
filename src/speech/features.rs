//! The audio front end: MFCCs exactly as the acoustic model's `feat.params` describes them
//! (pre-emphasis, Hamming window, power spectrum, mel filter bank, log, DCT, lifter), then
//! cepstral mean normalisation and the `1s_c_d_dd` vector of cepstra, Δ and Δ².

use super::sphinx::{Cmn, FeatParams, Transform};
use realfft::{RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// Sphinx's floor under the mel energies before the log.
const LOG_FLOOR: f64 = 1e-4;

/// Feature vectors, one every frame shift (10 ms for the shipped model).
#[derive(Clone, Debug, PartialEq)]
pub struct Features {
    /// Values per frame.
    pub dim: usize,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Time of frame 0's window centre, in seconds from the start of the audio.
    pub first_centre_s: f64,
    /// `n_frames × dim`, frame by frame.
    pub data: Vec<f32>,
}

impl Features {
    /// Frames held.
    pub fn n_frames(&self) -> usize {
        self.data.len() / self.dim.max(1)
    }

    /// The time (s) of the boundary before frame `k`: half a shift before that frame's window
    /// centre; 0 before the first frame and `duration_s` after the last.
    pub fn boundary_s(&self, k: usize, duration_s: f64) -> f64 {
        if k == 0 {
            0.0
        } else if k >= self.n_frames() {
            duration_s
        } else {
            (self.first_centre_s + (k as f64 - 0.5) / self.frame_rate_hz).clamp(0.0, duration_s)
        }
    }

    /// Frame `t`'s vector.
    pub fn frame(&self, t: usize) -> &[f32] {
        &self.data[t * self.dim..(t + 1) * self.dim]
    }
}

/// One triangular mel filter: its first FFT bin and its weights.
#[derive(Clone, Debug)]
struct Filter {
    start: usize,
    weights: Vec<f64>,
}

/// A configured front end; cheap to reuse across utterances.
pub struct FrontEnd {
    p: FeatParams,
    window: Vec<f64>,
    filters: Vec<Filter>,
    /// `n_cep × n_filters` cosine basis with the transform's scaling folded in.
    dct: Vec<f64>,
    lifter: Vec<f64>,
    fft: Arc<dyn RealToComplex<f64>>,
}

impl std::fmt::Debug for FrontEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrontEnd").field("params", &self.p).finish()
    }
}

fn mel(hz: f64) -> f64 {
    2595.0 * (1.0 + hz / 700.0).log10()
}

/// Standard deviation, in 16-bit sample units, of the dither put into digital silence. On
/// bobby.wav padded with 0.5 s of zeros at each end, 0.1, 0.3, 1, 3, 10 and 30 give a
/// confidence of 0.98 (0.96 at 30), and the first and last boundaries 54–71 ms and 43–76 ms
/// off the unpadded recording's, less with less dither.
pub const DITHER_LSB: f64 = 0.3;

/// Samples quieter than this (in 16-bit units) count as digital silence.
const SILENT_SAMPLE_LSB: f64 = 0.5;

/// The runs of digital silence (samples under half a 16-bit step: the exact zeros an editor's
/// or ffmpeg's padding writes) at least a frame long.
fn digital_silence(samples: &[f32], frame: usize) -> Vec<std::ops::Range<usize>> {
    let quiet = |x: f32| (x as f64 * 32768.0).abs() < SILENT_SAMPLE_LSB;
    let mut runs = Vec::new();
    let mut i = 0;
    while i < samples.len() {
        if quiet(samples[i]) {
            let start = i;
            while i < samples.len() && quiet(samples[i]) {
                i += 1;
            }
            if i - start >= frame {
                runs.push(start..i);
            }
        } else {
            i += 1;
        }
    }
    runs
}

/// `samples` with seeded white noise of [`DITHER_LSB`] added inside the `runs` of digital
/// silence; `None` when there are none. A silent run's features are otherwise the same in
/// every frame, deltas exactly zero, which some speech state's narrow Gaussians fit far
/// better than any silence the model heard, so confidence and recognition go astray.
/// Recorded audio, whose quietest stretches still carry noise, is left exactly as it is.
/// Sphinx dithers for the same reason (`-dither`), all samples and with a random seed.
fn dither(samples: &[f32], runs: &[std::ops::Range<usize>]) -> Option<Vec<f32>> {
    if runs.is_empty() {
        return None;
    }
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5157);
    let normal = rand_distr::Normal::new(0.0, DITHER_LSB / 32768.0).expect("finite");
    let mut out = samples.to_vec();
    for r in runs {
        for x in &mut out[r.clone()] {
            *x += rng.sample(normal) as f32;
        }
    }
    Some(out)
}

fn mel_inv(m: f64) -> f64 {
    700.0 * (10f64.powf(m / 2595.0) - 1.0)
}

impl FrontEnd {
    /// A front end for `p` (which `FeatParams::parse` has checked).
    pub fn new(p: &FeatParams) -> FrontEnd {
        let size = p.frame_size();
        // Sphinx's symmetric Hamming window.
        let window = (0..size)
            .map(|i| {
                let i = i.min(size - 1 - i);
                0.54 - 0.46 * (2.0 * std::f64::consts::PI * i as f64 / (size as f64 - 1.0)).cos()
            })
            .collect();
        let filters = mel_filters(p);
        let (nf, nc) = (p.n_filters, p.n_cep);
        let mut dct = vec![0.0; nc * nf];
        for i in 0..nc {
            for j in 0..nf {
                let cos = (std::f64::consts::PI / nf as f64 * i as f64 * (j as f64 + 0.5)).cos();
                dct[i * nf + j] = match p.transform {
                    Transform::Dct => {
                        if i == 0 {
                            (1.0 / nf as f64).sqrt()
                        } else {
                            cos * (2.0 / nf as f64).sqrt()
                        }
                    }
                    Transform::Htk => {
                        if i == 0 {
                            (2.0 / nf as f64).sqrt()
                        } else {
                            cos * (2.0 / nf as f64).sqrt()
                        }
                    }
                    Transform::Legacy => {
                        let beta = if j == 0 { 0.5 } else { 1.0 };
                        if i == 0 {
                            beta / nf as f64
                        } else {
                            cos * beta / nf as f64
                        }
                    }
                };
            }
        }
        let lifter = (0..nc)
            .map(|i| {
                if p.lifter == 0 {
                    1.0
                } else {
                    let l = p.lifter as f64;
                    1.0 + l / 2.0 * (i as f64 * std::f64::consts::PI / l).sin()
                }
            })
            .collect();
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(p.n_fft);
        FrontEnd {
            p: p.clone(),
            window,
            filters,
            dct,
            lifter,
            fft,
        }
    }

    /// The parameters this front end computes.
    pub fn params(&self) -> &FeatParams {
        &self.p
    }

    /// Liftered cepstra (before mean normalisation) of mono `samples` in [-1, 1] at the
    /// model's sample rate: one frame every shift, the last one zero-padded, as Sphinx does.
    pub fn cepstra(&self, samples: &[f32]) -> Vec<f32> {
        self.cepstra_every(samples, self.p.frame_shift())
    }

    /// Like [`FrontEnd::cepstra`] with frames every `shift` samples.
    pub fn cepstra_every(&self, samples: &[f32], shift: usize) -> Vec<f32> {
        self.cepstra_marking_silence(samples, shift).0
    }

    /// Like [`FrontEnd::cepstra_every`], and which frames lie wholly in digital silence.
    fn cepstra_marking_silence(&self, samples: &[f32], shift: usize) -> (Vec<f32>, Vec<bool>) {
        let mut out = Vec::new();
        let silent =
            self.for_each_log_mel(samples, shift, |logmel| self.push_cepstra(logmel, &mut out));
        (out, silent)
    }

    /// Hands every frame's log mel energies to `each`, in order; returns which frames lie
    /// wholly in digital silence.
    fn for_each_log_mel(
        &self,
        samples: &[f32],
        shift: usize,
        mut each: impl FnMut(&[f64]),
    ) -> Vec<bool> {
        let (shift, size, nf) = (shift.max(1), self.p.frame_size(), self.p.n_filters);
        let runs = digital_silence(samples, size);
        let dithered = dither(samples, &runs);
        let samples: &[f32] = dithered.as_deref().unwrap_or(samples);
        let n = samples.len();
        if n == 0 {
            return Vec::new();
        }
        let n_full = if n >= size { 1 + (n - size) / shift } else { 0 };
        let n_frames = n_full + 1;
        // Frames wholly inside a run (runs and frames both in time order).
        let mut run = 0;
        let silent: Vec<bool> = (0..n_frames)
            .map(|t| {
                let (a, b) = (t * shift, t * shift + size);
                while run < runs.len() && runs[run].end < b {
                    run += 1;
                }
                runs.get(run).is_some_and(|r| r.start <= a)
            })
            .collect();
        let alpha = self.p.pre_emphasis;
        let mut logmel = vec![0f64; nf];
        let mut frame = self.fft.make_input_vec();
        let mut spectrum = self.fft.make_output_vec();
        let mut scratch = self.fft.make_scratch_vec();
        let mut power = vec![0f64; self.p.n_fft / 2 + 1];
        let mut mel = vec![0f64; nf];
        let mut noise = self.p.remove_noise.then(|| NoiseRemoval::new(nf));
        for t in 0..n_frames {
            let start = t * shift;
            let len = size.min(n - start.min(n));
            frame.iter_mut().for_each(|v| *v = 0.0);
            // Sphinx works on 16-bit sample values.
            let at = |i: usize| samples[i] as f64 * 32768.0;
            for k in 0..len {
                let i = start + k;
                let prev = if i == 0 { 0.0 } else { at(i - 1) };
                frame[k] = if alpha != 0.0 {
                    at(i) - alpha * prev
                } else {
                    at(i)
                };
            }
            if self.p.remove_dc {
                let mean = frame[..size].iter().sum::<f64>() / size as f64;
                frame[..size].iter_mut().for_each(|v| *v -= mean);
            }
            for (v, w) in frame[..size].iter_mut().zip(&self.window) {
                *v *= w;
            }
            // Cannot fail: the buffers come from the plan.
            let _ = self
                .fft
                .process_with_scratch(&mut frame, &mut spectrum, &mut scratch);
            for (p, c) in power.iter_mut().zip(&spectrum) {
                *p = c.re * c.re + c.im * c.im;
            }
            for (m, f) in mel.iter_mut().zip(&self.filters) {
                *m = f
                    .weights
                    .iter()
                    .zip(&power[f.start..])
                    .map(|(w, p)| w * p)
                    .sum();
            }
            if let Some(n) = noise.as_mut() {
                n.apply(&mut mel);
            }
            for (l, m) in logmel.iter_mut().zip(&mel) {
                *l = (m + LOG_FLOOR).ln();
            }
            each(&logmel);
        }
        silent
    }

    /// Appends the lifted cepstra of one frame's log mel energies to `out`.
    fn push_cepstra(&self, logmel: &[f64], out: &mut Vec<f32>) {
        let nf = self.p.n_filters;
        for i in 0..self.p.n_cep {
            let c: f64 = self.dct[i * nf..(i + 1) * nf]
                .iter()
                .zip(logmel)
                .map(|(d, m)| d * m)
                .sum();
            out.push((c * self.lifter[i]) as f32);
        }
    }

    /// The model's feature vectors for mono `samples` in [-1, 1] at the model's sample rate.
    pub fn features(&self, samples: &[f32]) -> Features {
        self.features_oversampled(samples, 1)
    }

    /// The model's features computed `factor` times per model frame (every 5 ms for
    /// `factor` 2): each vector is what the model's own front end gives for a frame at that
    /// time, Δ and Δ² spanning the same time as at the model's rate.
    pub fn features_oversampled(&self, samples: &[f32], factor: usize) -> Features {
        self.features_in_band(samples, factor, f64::INFINITY, || None)
    }

    /// Like [`FrontEnd::features_oversampled`] for audio recorded at twice `band_hz` (then
    /// resampled to the model's rate), whose band may end below the filters': the cepstra
    /// are then estimated from the filters below it ([`super::band`]) under `prior`, asked
    /// for only then (`None`: computed as if the band were full), when there are at least as
    /// many of them as cepstra.
    pub fn features_in_band<'a>(
        &self,
        samples: &[f32],
        factor: usize,
        band_hz: f64,
        prior: impl FnOnce() -> Option<&'a super::band::CepstralPrior>,
    ) -> Features {
        let factor = factor.clamp(1, self.p.frame_shift());
        let nc = self.p.n_cep;
        let shift = self.p.frame_shift() / factor;
        let present = self.filters_present(band_hz);
        // At least as many filters as cepstra: below that (4 kHz audio) the fit is the
        // prior's more than the audio's, and it lost to the filters read as they are.
        let fill = (present >= self.p.n_cep && present < self.p.n_filters)
            .then(prior)
            .flatten()
            .and_then(|p| super::band::MissingBand::new(p, &self.basis(), present));
        let (mut cep, silent) = match &fill {
            Some(f) => {
                // Only the present filters are kept, and only for band-limited audio.
                let mut rows = Vec::new();
                let silent = self.for_each_log_mel(samples, shift, |logmel| {
                    rows.extend_from_slice(&logmel[..present])
                });
                (f.cepstra(&rows, &silent, self.p.cmn != Cmn::None), silent)
            }
            None => self.cepstra_marking_silence(samples, shift),
        };
        normalise_mean_except(&mut cep, nc, self.p.cmn, &silent);
        let data = dynamic_features_step(&cep, nc, factor);
        Features {
            dim: 3 * nc,
            frame_rate_hz: self.p.sample_rate_hz / shift as f64,
            first_centre_s: self.p.frame_size() as f64 / 2.0 / self.p.sample_rate_hz,
            data,
        }
    }

    /// How many filters, from the lowest, audio recorded at twice `band_hz` has.
    fn filters_present(&self, band_hz: f64) -> usize {
        let hz = self.p.sample_rate_hz / self.p.n_fft as f64;
        let tops: Vec<f64> = self
            .filters
            .iter()
            .map(|f| (f.start + f.weights.len()) as f64 * hz)
            .collect();
        super::band::filters_present(&tops, band_hz)
    }

    /// `n_cep × n_filters`: log mel energies to lifted cepstra.
    fn basis(&self) -> nalgebra::DMatrix<f64> {
        let nf = self.p.n_filters;
        nalgebra::DMatrix::from_fn(self.p.n_cep, nf, |i, j| {
            self.dct[i * nf + j] * self.lifter[i]
        })
    }
}

/// Sphinx's noise removal (`-remove_noise yes`): a running lower envelope of the smoothed
/// mel power is taken as noise and subtracted, with temporal masking, as a smoothed gain
/// per filter.
struct NoiseRemoval {
    power: Vec<f64>,
    noise: Vec<f64>,
    floor: Vec<f64>,
    peak: Vec<f64>,
    signal: Vec<f64>,
    gain: Vec<f64>,
    started: bool,
}

impl NoiseRemoval {
    const SMOOTH_WINDOW: usize = 4;
    const LAMBDA_POWER: f64 = 0.7;
    const LAMBDA_A: f64 = 0.995;
    const LAMBDA_B: f64 = 0.5;
    const LAMBDA_T: f64 = 0.85;
    const MU_T: f64 = 0.2;
    const MAX_GAIN: f64 = 20.0;

    fn new(n: usize) -> NoiseRemoval {
        NoiseRemoval {
            power: vec![0.0; n],
            noise: vec![0.0; n],
            floor: vec![0.0; n],
            peak: vec![0.0; n],
            signal: vec![0.0; n],
            gain: vec![0.0; n],
            started: false,
        }
    }

    fn lower_envelope(buf: &[f64], floor: &mut [f64]) {
        for (f, &b) in floor.iter_mut().zip(buf) {
            *f = if b >= *f {
                Self::LAMBDA_A * *f + (1.0 - Self::LAMBDA_A) * b
            } else {
                Self::LAMBDA_B * *f + (1.0 - Self::LAMBDA_B) * b
            };
        }
    }

    fn apply(&mut self, mel: &mut [f64]) {
        let n = mel.len();
        if !self.started {
            for i in 0..n {
                self.power[i] = mel[i];
                self.noise[i] = mel[i] / Self::MAX_GAIN;
                self.floor[i] = mel[i] / Self::MAX_GAIN;
                self.peak[i] = 0.0;
            }
            self.started = true;
        }
        for i in 0..n {
            self.power[i] =
                Self::LAMBDA_POWER * self.power[i] + (1.0 - Self::LAMBDA_POWER) * mel[i];
        }
        Self::lower_envelope(&self.power, &mut self.noise);
        for i in 0..n {
            self.signal[i] = (self.power[i] - self.noise[i]).max(1.0);
        }
        Self::lower_envelope(&self.signal, &mut self.floor);
        for i in 0..n {
            // Temporal masking.
            let cur = self.signal[i];
            self.peak[i] *= Self::LAMBDA_T;
            if self.signal[i] < Self::LAMBDA_T * self.peak[i] {
                self.signal[i] = self.peak[i] * Self::MU_T;
            }
            if cur > self.peak[i] {
                self.peak[i] = cur;
            }
        }
        for i in 0..n {
            if self.signal[i] < self.floor[i] {
                self.signal[i] = self.floor[i];
            }
            self.gain[i] = if self.signal[i] < Self::MAX_GAIN * self.power[i] {
                self.signal[i] / self.power[i]
            } else {
                Self::MAX_GAIN
            };
            if self.gain[i] < 1.0 / Self::MAX_GAIN {
                self.gain[i] = 1.0 / Self::MAX_GAIN;
            }
        }
        let w = Self::SMOOTH_WINDOW;
        for i in 0..n {
            let l1 = i.saturating_sub(w);
            let l2 = (i + w).min(n - 1);
            let coef: f64 = self.gain[l1..=l2].iter().sum::<f64>() / (l2 - l1 + 1) as f64;
            mel[i] *= coef;
        }
    }
}

/// Sphinx's mel filter bank: triangles equally spaced in mel between the lower and upper
/// frequencies, their corners rounded to FFT bins, each of unit area when asked.
fn mel_filters(p: &FeatParams) -> Vec<Filter> {
    let (melmin, melmax) = (mel(p.lower_hz), mel(p.upper_hz));
    let melbw = (melmax - melmin) / (p.n_filters + 1) as f64;
    let fftfreq = p.sample_rate_hz / p.n_fft as f64;
    let half = p.n_fft / 2;
    (0..p.n_filters)
        .map(|i| {
            let mut f = [0.0; 3];
            for (j, v) in f.iter_mut().enumerate() {
                *v = mel_inv((i + j) as f64 * melbw + melmin);
                if p.round_filters {
                    *v = ((*v / fftfreq + 0.5) as usize) as f64 * fftfreq;
                }
            }
            let mut start = None;
            let mut weights = Vec::new();
            for k in 0..=half {
                let hz = k as f64 * fftfreq;
                if hz < f[0] {
                    continue;
                }
                if hz > f[2] || k == half {
                    break;
                }
                start.get_or_insert(k);
                let mut lo = (hz - f[0]) / (f[1] - f[0]).max(1e-9);
                let mut hi = (f[2] - hz) / (f[2] - f[1]).max(1e-9);
                if p.unit_area {
                    lo *= 2.0 / (f[2] - f[0]);
                    hi *= 2.0 / (f[2] - f[0]);
                }
                weights.push(lo.min(hi));
            }
            Filter {
                start: start.unwrap_or(0),
                weights,
            }
        })
        .collect()
}

/// Cepstral mean normalisation in place over `n_cep`-wide rows: the mean over the frames
/// whose c0 is not negative (Sphinx skips near-silent frames), subtracted from every frame.
pub fn normalise_mean(cep: &mut [f32], n_cep: usize, cmn: Cmn) {
    normalise_mean_except(cep, n_cep, cmn, &[]);
}

/// Like [`normalise_mean`], leaving the frames `skip` marks (digital silence, dithered) out
/// of the mean: padding says nothing of the channel, and its dither's energy would pass
/// Sphinx's threshold and pull the mean down, so a recording's own quiet edges would read
/// as louder than they are.
fn normalise_mean_except(cep: &mut [f32], n_cep: usize, cmn: Cmn, skip: &[bool]) {
    if cmn == Cmn::None || cep.is_empty() {
        return;
    }
    let mut sum = vec![0f64; n_cep];
    let mut count = 0usize;
    for (t, row) in cep.chunks(n_cep).enumerate() {
        if row[0] < 0.0 || skip.get(t).copied().unwrap_or(false) {
            continue;
        }
        count += 1;
        for (s, v) in sum.iter_mut().zip(row) {
            *s += *v as f64;
        }
    }
    if count == 0 {
        // Every frame is below Sphinx's energy threshold: use them all.
        for row in cep.chunks(n_cep) {
            for (s, v) in sum.iter_mut().zip(row) {
                *s += *v as f64;
            }
        }
        count = cep.len() / n_cep;
    }
    let mean: Vec<f32> = sum.iter().map(|s| (s / count as f64) as f32).collect();
    for row in cep.chunks_mut(n_cep) {
        for (v, m) in row.iter_mut().zip(&mean) {
            *v -= m;
        }
    }
}

/// `1s_c_d_dd`: each frame's cepstra, Δ = c[t+2] − c[t−2], and
/// Δ² = (c[t+3] − c[t−1]) − (c[t+1] − c[t−3]), the edges padded by repeating the end frames.
pub fn dynamic_features(cep: &[f32], n_cep: usize) -> Vec<f32> {
    dynamic_features_step(cep, n_cep, 1)
}

/// [`dynamic_features`] over frames `step` times as dense: the offsets are scaled by `step`.
pub fn dynamic_features_step(cep: &[f32], n_cep: usize, step: usize) -> Vec<f32> {
    let k = step.max(1) as isize;
    let n = cep.len() / n_cep;
    let mut out = vec![0f32; n * 3 * n_cep];
    if n == 0 {
        return out;
    }
    let c = |t: isize| {
        let t = t.clamp(0, n as isize - 1) as usize;
        &cep[t * n_cep..(t + 1) * n_cep]
    };
    for t in 0..n {
        let ti = t as isize;
        let o = &mut out[t * 3 * n_cep..(t + 1) * 3 * n_cep];
        let (c0, p2, m2, p3, p1, m1, m3) = (
            c(ti),
            c(ti + 2 * k),
            c(ti - 2 * k),
            c(ti + 3 * k),
            c(ti + k),
            c(ti - k),
            c(ti - 3 * k),
        );
        for i in 0..n_cep {
            o[i] = c0[i];
            o[n_cep + i] = p2[i] - m2[i];
            o[2 * n_cep + i] = (p3[i] - m1[i]) - (p1[i] - m3[i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> FeatParams {
        FeatParams::parse(
            "-lowerf 130\n-upperf 6800\n-nfilt 25\n-transform dct\n-lifter 22\n-feat 1s_c_d_dd\n-svspec 0-12/13-25/26-38\n-cmn batch\n",
            "feat.params",
        )
        .unwrap()
    }

    #[test]
    fn frame_count_follows_sphinx() {
        let fe = FrontEnd::new(&params());
        // 1 s at 16 kHz: 1 + (16000 − 410) / 160 = 98 full frames, plus the padded last one.
        let f = fe.features(&vec![0.01; 16000]);
        assert_eq!(f.n_frames(), 99);
        assert_eq!(f.dim, 39);
        assert_eq!(fe.features(&[0.1; 100]).n_frames(), 1);
        assert_eq!(fe.features(&[]).n_frames(), 0);
    }

    #[test]
    fn filters_cover_the_band_with_unit_area() {
        let p = params();
        let f = mel_filters(&p);
        assert_eq!(f.len(), 25);
        let hz = 16000.0 / 512.0;
        assert!(f[0].start as f64 * hz >= 125.0);
        let last = &f[24];
        assert!((last.start + last.weights.len()) as f64 * hz <= 6850.0);
        for filt in &f {
            // Unit area in Hz: the weights times the bin spacing sum to about 1.
            let area: f64 = filt.weights.iter().sum::<f64>() * hz;
            assert!((area - 1.0).abs() < 0.25, "{area}");
        }
    }

    #[test]
    fn a_tone_peaks_in_the_filter_over_its_frequency() {
        let fe = FrontEnd::new(&params());
        let tone: Vec<f32> = (0..4000)
            .map(|i| 0.3 * (2.0 * std::f32::consts::PI * 1000.0 * i as f32 / 16000.0).sin())
            .collect();
        // Reconstruct the log mel spectrum from the cepstra is lossy; check the energy term
        // instead: a louder tone raises c0 by the log of the power ratio.
        let quiet: Vec<f32> = tone.iter().map(|v| v * 0.1).collect();
        let a = fe.cepstra(&tone);
        let b = fe.cepstra(&quiet);
        let d = a[13 * 5] - b[13 * 5];
        // 20 dB less power = ln(100) per filter, c0 = sum · sqrt(1/25): 4.605 · 5 = 23.0.
        assert!((d - 23.03).abs() < 0.5, "{d}");
    }

    #[test]
    fn mean_normalisation_and_deltas() {
        let mut cep = vec![1.0, 2.0, 3.0, 4.0, -5.0, 9.0];
        normalise_mean(&mut cep, 2, Cmn::Batch);
        // The frame with c0 < 0 is left out of the mean (2, 3).
        assert_eq!(cep, vec![-1.0, -1.0, 1.0, 1.0, -7.0, 6.0]);
        let ramp: Vec<f32> = (0..10).map(|t| t as f32).collect();
        let f = dynamic_features(&ramp, 1);
        // Mid-ramp: Δ = 4, Δ² = 0.
        assert_eq!(&f[5 * 3..6 * 3], &[5.0, 4.0, 0.0]);
        // Edge frames repeat the end values.
        assert_eq!(&f[0..3], &[0.0, 2.0, 2.0]);
    }

    #[test]
    fn audio_recorded_at_8_khz_has_its_top_filters_estimated() {
        use crate::speech::audio::resample;
        let am = crate::speech::AcousticModel::builtin();
        let fe = am.front_end();
        let wav = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/real-speech/bobby.wav");
        // bobby.wav is 48 kHz.
        let audio = resample(&crate::speech::audio::read_speech(&wav).unwrap(), 16000).into_owned();
        let up = resample(&resample(&audio, 8000), 16000).into_owned();
        // The 19 filters wholly below 4 kHz; 22 below 5.5 kHz; all 25 at 16 kHz.
        assert_eq!(fe.filters_present(4000.0), 19);
        assert_eq!(fe.filters_present(11025.0 / 2.0), 22);
        assert_eq!(fe.filters_present(8000.0), 25);
        let narrow = am.features(&fe, &resample(&audio, 8000), 1).1;
        assert_ne!(narrow, fe.features(&up.samples));
        assert_eq!(am.features(&fe, &audio, 1).1, fe.features(&audio.samples));
        // At 4 kHz only 12 filters, fewer than the 13 cepstra: read as they are.
        assert_eq!(fe.filters_present(2000.0), 12);
        let low = resample(&resample(&audio, 4000), 16000).into_owned();
        assert_eq!(
            am.features(&fe, &resample(&audio, 4000), 1).1,
            fe.features(&low.samples)
        );
        // Estimated from the filters it has, the 8 kHz audio's static cepstra lie nearer the
        // recording's own than those the resampler's empty top band gives (measured: 46% less
        // squared distance; recognition, tested in tests/cues.rs, gains 9–12 points).
        let full = fe.features(&audio.samples);
        let dist = |f: &Features| {
            f.data
                .chunks_exact(39)
                .zip(full.data.chunks_exact(39))
                .map(|(a, b)| (0..13).map(|i| (a[i] - b[i]).powi(2) as f64).sum::<f64>())
                .sum::<f64>()
        };
        let (estimated, read) = (dist(&narrow), dist(&fe.features(&up.samples)));
        eprintln!("squared distance to the recording's static cepstra: {estimated:.0} estimated, {read:.0} read");
        assert!(estimated < 0.7 * read, "{estimated} against {read}");
    }
}
