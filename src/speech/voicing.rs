//! Whether the audio under a transcript's vowels is voiced: an absolute check beside the
//! alignment's relative confidence. Noise explains a transcript about as badly as it
//! explains any phones, so the relative yardstick passes it; vowels spoken aloud are periodic
//! and noise is not.

/// Window of one voicing measurement (seconds).
const WINDOW_S: f64 = 0.03;
/// Pitch periods searched: 60–400 Hz.
const MIN_F0_HZ: f64 = 60.0;
const MAX_F0_HZ: f64 = 400.0;
/// A window whose normalised autocorrelation peaks at or above this within the pitch range
/// is voiced.
pub const VOICED_CORRELATION: f64 = 0.5;

/// The highest peak of the normalised autocorrelation of `x` within lags `lags`: a local
/// maximum inside the range, as a pitch period makes. Low-pass noise correlates with itself
/// at every short lag, falling steadily with the lag, so it has no such peak; counting the
/// range's edge would pass brown noise for a voice.
fn peak_correlation(x: &[f32], lags: std::ops::RangeInclusive<usize>) -> f64 {
    // Energy of x[..k] for every k, so each lag's two energies cost nothing.
    let mut energy = Vec::with_capacity(x.len() + 1);
    energy.push(0f64);
    for &v in x {
        energy.push(energy.last().copied().unwrap_or(0.0) + (v as f64) * (v as f64));
    }
    let total = energy[x.len()];
    let (lo, hi) = (lags.start().saturating_sub(1), *lags.end() + 1);
    let r: Vec<f64> = (lo..=hi.min(x.len().saturating_sub(1)))
        .map(|lag| {
            let (aa, bb) = (energy[x.len() - lag], total - energy[lag]);
            if aa > 0.0 && bb > 0.0 {
                dot(&x[..x.len() - lag], &x[lag..]) / (aa * bb).sqrt()
            } else {
                0.0
            }
        })
        .collect();
    r.windows(3)
        .filter(|w| w[1] >= w[0] && w[1] >= w[2])
        .map(|w| w[1])
        .fold(0.0, f64::max)
}

/// `Σ a·b`, in eight lanes the compiler vectorises.
fn dot(a: &[f32], b: &[f32]) -> f64 {
    let mut lanes = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(p, q)| p * q)
        .sum();
    for (p, q) in ca.zip(cb) {
        for k in 0..8 {
            lanes[k] += p[k] * q[k];
        }
    }
    (lanes.iter().sum::<f32>() + tail) as f64
}

/// Rate the voicing check works at: pitch lives well below its 4 kHz band.
const WORKING_RATE_HZ: f64 = 8000.0;

/// The share of voiced windows among up to `max_windows` spread evenly over the `spans`
/// (start, end in seconds) of `samples` at `rate_hz`; `None` when the spans hold no window.
pub fn voiced_share(
    samples: &[f32],
    rate_hz: u32,
    spans: &[(f64, f64)],
    max_windows: usize,
) -> Option<f64> {
    let rate = rate_hz as f64;
    // Pairs (or runs) of samples averaged down to about the working rate.
    let down = ((rate / WORKING_RATE_HZ).floor() as usize).max(1);
    let work = rate / down as f64;
    let len = (WINDOW_S * rate).round() as usize;
    let lags = (work / MAX_F0_HZ).floor() as usize..=(work / MIN_F0_HZ).ceil() as usize;
    if samples.len() < len || len / down <= *lags.end() + 1 || max_windows == 0 {
        return None;
    }
    // Window starts every 10 ms inside the spans; a span shorter than a window gets one
    // window centred on it.
    let hop = (0.01 * rate).round().max(1.0) as usize;
    let last_start = samples.len() - len;
    let starts: Vec<usize> = spans
        .iter()
        .filter(|&&(a, b)| b > a)
        .flat_map(|&(a, b)| {
            let a = ((a * rate).max(0.0) as usize).min(samples.len());
            let b = ((b * rate).max(0.0) as usize).min(samples.len());
            if b >= a + len {
                (a..=b - len).step_by(hop).collect::<Vec<_>>()
            } else {
                vec![((a + b) / 2).saturating_sub(len / 2).min(last_start)]
            }
        })
        .collect();
    if starts.is_empty() {
        return None;
    }
    let step = starts.len().div_ceil(max_windows);
    let (mut voiced, mut n) = (0usize, 0usize);
    let mut window = Vec::with_capacity(len / down);
    for &s in starts.iter().step_by(step) {
        n += 1;
        window.clear();
        window.extend(
            samples[s..s + len]
                .chunks_exact(down)
                .map(|c| c.iter().sum::<f32>() / down as f32),
        );
        let mean = window.iter().sum::<f32>() / window.len() as f32;
        window.iter_mut().for_each(|w| *w -= mean);
        if peak_correlation(&window, lags.clone()) >= VOICED_CORRELATION {
            voiced += 1;
        }
    }
    Some(voiced as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn a_vowel_like_buzz_is_voiced_and_white_and_brown_noise_are_not() {
        let rate = 16000;
        let buzz: Vec<f32> = (0..rate)
            .map(|i| {
                let t = i as f64 / rate as f64;
                ((2.0 * std::f64::consts::PI * 120.0 * t).sin()
                    + 0.5 * (2.0 * std::f64::consts::PI * 240.0 * t).sin()
                    + 0.3 * (2.0 * std::f64::consts::PI * 720.0 * t).sin()) as f32
                    * 0.2
            })
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let noise: Vec<f32> = (0..rate).map(|_| rng.random_range(-0.1f32..0.1)).collect();
        // Brown noise (integrated white noise, a little leaky) correlates with itself at
        // every short lag: only an interior peak of the autocorrelation tells it from a voice.
        let mut level = 0f32;
        let brown: Vec<f32> = noise
            .iter()
            .map(|&w| {
                level = 0.995 * level + w;
                level * 0.1
            })
            .collect();
        let spans = [(0.1, 0.9)];
        assert!(voiced_share(&buzz, rate as u32, &spans, 50).unwrap() > 0.9);
        assert!(voiced_share(&noise, rate as u32, &spans, 50).unwrap() < 0.1);
        assert!(voiced_share(&brown, rate as u32, &spans, 50).unwrap() < 0.25);
        // A vowel shorter than a window is measured once, centred on it.
        assert_eq!(
            voiced_share(&buzz, rate as u32, &[(0.5, 0.51)], 50),
            Some(1.0)
        );
        assert_eq!(
            voiced_share(&noise, rate as u32, &[(0.5, 0.51)], 50),
            Some(0.0)
        );
        // Audio shorter than one window, or no vowel at all: nothing to measure.
        assert_eq!(
            voiced_share(&buzz[..100], rate as u32, &[(0.0, 0.005)], 50),
            None
        );
        assert_eq!(voiced_share(&buzz, rate as u32, &[], 50), None);
    }
}
