//! A small cascade formant synthesiser: a glottal pulse train through three resonators for
//! voiced sounds (vowel formants glide between phones), filtered noise for frication and
//! aspiration, silent closures with a release burst for stops, and a low murmur for nasals.
//! Driven by the same alignment as the face, sample-exact at 16 kHz.

use super::durations::SAMPLE_RATE_HZ;
use crate::media::Audio;
use crate::phonetics::{Alignment, Manner, Phone};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Formants F1–F3 in Hz (vowels; consonants take a neutral-ish locus).
fn formants(p: Phone, second_part: bool) -> [f64; 3] {
    use Phone::*;
    match (p, second_part) {
        (Aa, _) => [730.0, 1090.0, 2440.0],
        (Ae, _) => [660.0, 1720.0, 2410.0],
        (Ah, _) => [620.0, 1220.0, 2550.0],
        (Ao, _) | (Oy, false) => [570.0, 840.0, 2410.0],
        (Aw, false) | (Ay, false) => [750.0, 1250.0, 2500.0],
        (Aw, true) | (Ow, true) | (Uw, _) => [300.0, 870.0, 2240.0],
        (Ay, true) | (Oy, true) | (Ey, true) | (Iy, _) | (Y, _) => [270.0, 2290.0, 3010.0],
        (Eh, _) | (Ey, false) => [530.0, 1840.0, 2480.0],
        (Er, _) | (R, _) => [490.0, 1350.0, 1690.0],
        (Ih, _) => [390.0, 1990.0, 2550.0],
        (Ow, false) => [500.0, 900.0, 2400.0],
        (Uh, _) => [440.0, 1020.0, 2240.0],
        (W, _) => [300.0, 700.0, 2200.0],
        (L, _) => [360.0, 1100.0, 2700.0],
        (M | N | Ng, _) => [250.0, 1300.0, 2300.0],
        _ => [450.0, 1500.0, 2500.0],
    }
}

/// A two-pole resonator (Klatt form) with gain normalised at DC.
#[derive(Default, Clone, Copy)]
struct Resonator {
    y1: f64,
    y2: f64,
}

impl Resonator {
    fn step(&mut self, x: f64, f_hz: f64, bw_hz: f64) -> f64 {
        let t = 1.0 / SAMPLE_RATE_HZ as f64;
        let c = -(-2.0 * std::f64::consts::PI * bw_hz * t).exp();
        let b = 2.0
            * (-std::f64::consts::PI * bw_hz * t).exp()
            * (2.0 * std::f64::consts::PI * f_hz * t).cos();
        let a = 1.0 - b - c;
        let y = a * x + b * self.y1 + c * self.y2;
        self.y2 = self.y1;
        self.y1 = y;
        y
    }
}

/// Frication centre frequency and bandwidth, and level, for fricatives and bursts.
fn frication(p: Phone) -> (f64, f64, f64) {
    use Phone::*;
    match p {
        S | Z => (5500.0, 1500.0, 0.5),
        Sh | Zh | Ch | Jh => (2900.0, 1200.0, 0.5),
        F | V | Th | Dh => (4500.0, 4000.0, 0.15),
        Hh => (1500.0, 2500.0, 0.12),
        T | D => (4000.0, 2500.0, 0.5),
        K | G => (2000.0, 1200.0, 0.45),
        P | B => (1200.0, 2500.0, 0.35),
        _ => (3000.0, 3000.0, 0.0),
    }
}

/// Synthesises the voice for an alignment; `seed` fixes the noise. The result has exactly
/// `round(end_s · 16000)` samples.
pub fn synthesise(al: &Alignment, seed: u64) -> Audio {
    let sr = SAMPLE_RATE_HZ as f64;
    let n = (al.end_s() * sr).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    let mut res = [Resonator::default(); 3];
    let mut fric = Resonator::default();
    let mut phase = 0.0f64;
    let mut formant_now = formants(Phone::Ah, false);
    let mut amp_now = 0.0f64;
    let mut seg = 0usize;
    let total = al.duration_s().max(1e-3);
    for i in 0..n {
        let t = i as f64 / sr;
        while seg + 1 < al.segments.len() && al.segments[seg].end_s <= t {
            seg += 1;
        }
        let s = &al.segments[seg];
        let p = s.phone;
        let f = p.features();
        let pos = ((t - s.start_s) / s.duration_s().max(1e-6)).clamp(0.0, 1.0);
        let second = f.manner == Manner::Diphthong && pos > 0.45;
        // Formants glide towards the current target (about 20 ms time constant).
        let target = formants(p, second);
        let k = 1.0 - (-1.0 / (0.02 * sr)).exp();
        for j in 0..3 {
            formant_now[j] += (target[j] - formant_now[j]) * k;
        }
        let (voice_amp, noise_amp) = match f.manner {
            Manner::Silence => (0.0, 0.0),
            Manner::Vowel | Manner::Diphthong => (1.0, 0.0),
            Manner::Liquid | Manner::Glide => (0.7, 0.0),
            Manner::Nasal => (0.45, 0.0),
            Manner::Fricative => (if f.voiced { 0.35 } else { 0.0 }, frication(p).2),
            Manner::Affricate => (
                if f.voiced { 0.2 } else { 0.0 },
                if pos > 0.4 { frication(p).2 } else { 0.0 },
            ),
            Manner::Stop => {
                // Closure (a voicing bar if voiced), then a burst in the last 12 ms.
                let burst = s.end_s - t < 0.012;
                (
                    if f.voiced && !burst { 0.12 } else { 0.0 },
                    if burst { frication(p).2 } else { 0.0 },
                )
            }
        };
        let k_amp = 1.0 - (-1.0 / (0.006 * sr)).exp();
        amp_now += (voice_amp - amp_now) * k_amp;
        // Pitch: declining over the sentence with a small vibrato.
        let f0 = 135.0 - 30.0 * (t / total) + 3.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
        phase += f0 / sr;
        let pulse = if phase >= 1.0 {
            phase -= 1.0;
            1.0
        } else {
            0.0
        };
        let mut v = pulse * 8.0 * amp_now;
        for (j, r) in res.iter_mut().enumerate() {
            v = r.step(v, formant_now[j], 60.0 + 40.0 * j as f64);
        }
        let mut sample = v;
        if noise_amp > 0.0 {
            let (fc, bw, _) = frication(p);
            let w: f64 = rng.random_range(-1.0..1.0);
            sample += noise_amp * fric.step(w, fc, bw) * 0.9;
        } else {
            fric.step(0.0, 3000.0, 3000.0);
        }
        out.push((sample * 0.22).tanh() as f32);
    }
    Audio {
        sample_rate: SAMPLE_RATE_HZ,
        samples: out,
    }
}
