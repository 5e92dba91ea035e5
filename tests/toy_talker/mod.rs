//! A toy talker in parameter space, for the animation tests and benchmark.
//!
//! c has four modes: c[0] lip opening, c[1] rounding, c[2] front/back, c[3] an arbitrary
//! per-phone mode. Each phone has a target that depends on its neighbours (coarticulation:
//! non-critical modes are pulled towards the neighbours' targets; /p b m/ keep a lip target
//! beyond closure, as real lips press together). c(t) follows the targets as a critically
//! damped second-order system simulated at 1 ms, sampled at 25 frames/s, plus a little noise.
//! `shape_of` turns c into a 68-point shape whose inner-lip aperture is `8·max(c[0], 0)` px.
#![allow(dead_code)]

use image::{Rgb, RgbImage};
use mouthpiece::phonetics::{Manner, Phone, Place};
use mouthpiece::{Alignment, Segment, Shape};
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const FPS: f64 = 25.0;
pub const N_MODES: usize = 4;
/// Aperture in pixels per unit of c[0].
pub const APERTURE_PX_PER_UNIT: f64 = 8.0;

pub fn is_bilabial(p: Phone) -> bool {
    matches!(p, Phone::P | Phone::B | Phone::M)
}

/// The context-free target of a phone.
pub fn base_target(p: Phone) -> [f64; 4] {
    let f = p.features();
    let open = match (f.manner, f.height) {
        _ if is_bilabial(p) => -0.6,
        (Manner::Silence, _) => {
            if p == Phone::Sil {
                0.05
            } else {
                0.25
            }
        }
        (Manner::Vowel | Manner::Diphthong, h) => match h {
            mouthpiece::phonetics::Height::Low => 1.25,
            mouthpiece::phonetics::Height::Mid => 0.95,
            _ => 0.6,
        },
        _ if f.place == Place::Labiodental => 0.12,
        (Manner::Glide, _) => 0.3,
        _ => 0.4,
    };
    let round = if f.rounded { 1.0 } else { 0.0 };
    let front = match f.place {
        Place::Front | Place::Palatal | Place::Alveolar | Place::Dental => 0.8,
        Place::Back | Place::Velar => -0.8,
        _ => 0.0,
    };
    let other = ((p.index() * 37 % 17) as f64 / 16.0) - 0.5;
    [open, round, front, other]
}

/// The target of segment `i` in context.
pub fn target_in_context(phones: &[Phone], i: usize) -> [f64; 4] {
    let me = base_target(phones[i]);
    let l = base_target(if i > 0 { phones[i - 1] } else { Phone::Sil });
    let r = base_target(phones.get(i + 1).copied().unwrap_or(Phone::Sil));
    let kappa = if phones[i].is_vowel() { 0.25 } else { 0.55 };
    let mut t = me;
    for d in 0..4 {
        if d == 0 && is_bilabial(phones[i]) {
            continue; // critical articulation: the lips must close
        }
        t[d] = me[d] + kappa * (0.5 * (l[d] + r[d]) - me[d]);
    }
    t
}

const CONSONANTS: &[Phone] = &[
    Phone::P,
    Phone::B,
    Phone::M,
    Phone::F,
    Phone::V,
    Phone::Th,
    Phone::Dh,
    Phone::T,
    Phone::D,
    Phone::N,
    Phone::S,
    Phone::Z,
    Phone::L,
    Phone::R,
    Phone::Sh,
    Phone::Ch,
    Phone::Jh,
    Phone::Y,
    Phone::W,
    Phone::K,
    Phone::G,
    Phone::Ng,
    Phone::Hh,
];
const VOWELS: &[Phone] = &[
    Phone::Aa,
    Phone::Ae,
    Phone::Ah,
    Phone::Ao,
    Phone::Aw,
    Phone::Ay,
    Phone::Eh,
    Phone::Er,
    Phone::Ey,
    Phone::Ih,
    Phone::Iy,
    Phone::Ow,
    Phone::Oy,
    Phone::Uh,
    Phone::Uw,
];

/// A random sentence: sil, 4–7 (C)V syllables with an occasional sp, sil. Never uses `zh`.
pub fn random_alignment(rng: &mut ChaCha8Rng) -> Alignment {
    let mut phones = vec![Phone::Sil];
    let syllables = rng.random_range(4..8);
    for s in 0..syllables {
        for _ in 0..rng.random_range(1..3) {
            phones.push(CONSONANTS[rng.random_range(0..CONSONANTS.len())]);
        }
        phones.push(VOWELS[rng.random_range(0..VOWELS.len())]);
        if s + 1 < syllables && rng.random_bool(0.15) {
            phones.push(Phone::Sp);
        }
    }
    phones.push(Phone::Sil);
    alignment_of(&phones, rng)
}

/// Times for a phone sequence, with plausible random durations.
pub fn alignment_of(phones: &[Phone], rng: &mut ChaCha8Rng) -> Alignment {
    let mut t = 0.0;
    let mut segs = Vec::new();
    for &p in phones {
        let (lo, hi) = if p == Phone::Sil {
            (0.15, 0.3)
        } else if p == Phone::Sp {
            (0.06, 0.12)
        } else if p.is_vowel() {
            (0.09, 0.2)
        } else if is_bilabial(p) {
            (0.04, 0.12)
        } else {
            (0.045, 0.11)
        };
        let d: f64 = rng.random_range(lo..hi);
        segs.push(Segment {
            phone: p,
            start_s: t,
            end_s: t + d,
        });
        t += d;
    }
    Alignment::new(segs)
}

/// The talker's c for every frame of `alignment` (frame k ↦ time k/FPS).
pub fn speak(alignment: &Alignment, rng: &mut ChaCha8Rng) -> Vec<DVector<f64>> {
    let phones = alignment.phones();
    let targets: Vec<[f64; 4]> = (0..phones.len())
        .map(|i| target_in_context(&phones, i))
        .collect();
    let n = alignment.n_frames(FPS);
    let omega = [70.0, 35.0, 30.0, 40.0]; // rad/s per mode: lips fast, tongue/rounding slower
    let dt = 0.001;
    let mut x = targets[0];
    let mut v = [0.0; 4];
    let noise = Normal::new(0.0, 0.015).unwrap();
    let mut out = Vec::with_capacity(n);
    let mut t = 0.0;
    for k in 0..n {
        let frame_t = k as f64 / FPS;
        while t < frame_t - 1e-9 {
            let seg = alignment.segment_at(t).unwrap();
            for d in 0..4 {
                let a = omega[d] * omega[d] * (targets[seg][d] - x[d]) - 2.0 * omega[d] * v[d];
                v[d] += a * dt;
                x[d] += v[d] * dt;
            }
            t += dt;
        }
        // The lips stop where they meet: the seen opening is never below closure.
        let seen = [x[0].max(0.0), x[1], x[2], x[3]];
        out.push(DVector::from_iterator(
            4,
            (0..4).map(|d| seen[d] + noise.sample(rng)),
        ));
    }
    out
}

/// A 68-point face whose mouth is driven by c (opening, rounding, front/back).
pub fn shape_of(c: &DVector<f64>) -> Shape {
    let open = APERTURE_PX_PER_UNIT * c[0].max(0.0);
    let width = 50.0 - 10.0 * c[1] + 3.0 * c[2];
    let (cx, cy) = (180.0, 200.0);
    let mut pts = vec![(0.0, 0.0); 68];
    for (i, p) in pts.iter_mut().enumerate().take(48) {
        // Fixed face outside the mouth; the chin drops with the opening.
        let a = i as f64 * 0.37;
        let drop = if (4..13).contains(&i) {
            0.5 * open
        } else {
            0.0
        };
        *p = (cx + 90.0 * a.cos(), 150.0 + 80.0 * a.sin() + drop);
    }
    let hw = width / 2.0;
    // Outer lip: 48 corner, 49–53 upper, 54 corner, 55–59 lower.
    pts[48] = (cx - hw, cy);
    pts[54] = (cx + hw, cy);
    for j in 0..5 {
        let x = cx - hw + width * (j as f64 + 1.0) / 6.0;
        pts[49 + j] = (x, cy - open / 2.0 - 6.0);
        pts[59 - j] = (x, cy + open / 2.0 + 7.0);
    }
    // Inner lip: 60 corner, 61–63 upper, 64 corner, 65–67 lower.
    let ihw = hw - 5.0;
    pts[60] = (cx - ihw, cy);
    pts[64] = (cx + ihw, cy);
    for j in 0..3 {
        let x = cx - ihw + 2.0 * ihw * (j as f64 + 1.0) / 4.0;
        pts[61 + j] = (x, cy - open / 2.0);
        pts[67 - j] = (x, cy + open / 2.0);
    }
    Shape::from_xy(&pts)
}

/// A small picture of the mouth: a dark gap of the aperture's height (anti-aliased) between
/// lips whose colour follows rounding.
pub fn render(c: &DVector<f64>) -> RgbImage {
    let (w, h) = (48u32, 32u32);
    let open = APERTURE_PX_PER_UNIT * c[0].max(0.0) * 0.5;
    let half_w = 16.0 - 3.0 * c[1];
    let lip = (150.0 + 40.0 * c[1].clamp(-1.0, 2.0)) as u8;
    RgbImage::from_fn(w, h, |x, y| {
        let (dx, dy) = (x as f64 + 0.5 - 24.0, y as f64 + 0.5 - 16.0);
        if dx.abs() > half_w {
            return Rgb([200, 170, 150]);
        }
        let cover = (open / 2.0 - dy.abs() + 0.5).clamp(0.0, 1.0);
        let v = (lip as f64 * (1.0 - cover) + 20.0 * cover) as u8;
        Rgb([v, (v as f64 * 0.6) as u8, (v as f64 * 0.6) as u8])
    })
}

/// `n` random sentences with their c, from `seed`.
pub fn corpus(n: usize, seed: u64) -> Vec<(Alignment, Vec<DVector<f64>>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let a = random_alignment(&mut rng);
            let c = speak(&a, &mut rng);
            (a, c)
        })
        .collect()
}
