//! Articulators: per-phone targets with a criticality each, and the coarticulation dynamics
//! that turn a timed phone string into smooth trajectories.
//!
//! Each articulator is a critically damped second-order system, `x'' = ω²(T − x) − 2ω x'`,
//! whose stiffness `ω` grows with the current phone's criticality for that articulator (the lips
//! *must* close for /p b m/; vowels are lax). Articulators a consonant does not care about
//! (criticality below one half) look ahead to the next phone that does, so lip rounding
//! starts during the consonants before a rounded vowel (anticipatory coarticulation). Targets
//! switch on slightly before the acoustic boundary, as articulation leads sound.

use crate::phonetics::{Alignment, Phone};

/// Number of articulators.
pub(crate) const N_ARTICULATORS: usize = 7;

/// Articulator names, in the order of `Articulators::to_array` (also the truth CSV columns).
pub const ARTICULATOR_NAMES: [&str; N_ARTICULATORS] = [
    "jaw_open",
    "lip_aperture",
    "lip_spread",
    "lip_protrusion",
    "lower_lip_to_teeth",
    "tongue_tip",
    "teeth_visibility",
];

/// One articulatory state. Ranges: `jaw_open`, `lip_aperture`, `lip_protrusion`,
/// `lower_lip_to_teeth`, `tongue_tip`, `teeth_visibility` in [0, 1]; `lip_spread` in [-1, 1]
/// (negative = rounded).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Articulators {
    /// Jaw opening, 0 (closed) to 1.
    pub jaw_open: f64,
    /// Gap between the lips, 0 (pressed together) to 1.
    pub lip_aperture: f64,
    /// Spreading of the mouth corners, 0 to 1.
    pub lip_spread: f64,
    /// Rounding and protrusion of the lips, 0 to 1.
    pub lip_protrusion: f64,
    /// Lower lip raised to the upper teeth (/f v/), 0 to 1.
    pub lower_lip_to_teeth: f64,
    /// Tongue tip raised and forward (/th dh/, alveolars), 0 to 1.
    pub tongue_tip: f64,
    /// How much of the teeth shows, 0 to 1.
    pub teeth_visibility: f64,
}

impl Articulators {
    /// The values in the order of `ARTICULATOR_NAMES`.
    pub fn to_array(&self) -> [f64; N_ARTICULATORS] {
        [
            self.jaw_open,
            self.lip_aperture,
            self.lip_spread,
            self.lip_protrusion,
            self.lower_lip_to_teeth,
            self.tongue_tip,
            self.teeth_visibility,
        ]
    }

    pub(crate) fn from_array(a: [f64; N_ARTICULATORS]) -> Self {
        Articulators {
            jaw_open: a[0],
            lip_aperture: a[1],
            lip_spread: a[2],
            lip_protrusion: a[3],
            lower_lip_to_teeth: a[4],
            tongue_tip: a[5],
            teeth_visibility: a[6],
        }
    }

    /// The state with every value clamped to its physical range (lips cannot overlap).
    pub(crate) fn clamped(&self) -> Self {
        let mut a = self.to_array();
        for (i, v) in a.iter_mut().enumerate() {
            *v = if i == 2 {
                v.clamp(-1.0, 1.0)
            } else {
                v.clamp(0.0, 1.0)
            };
        }
        Articulators::from_array(a)
    }
}

/// Ground-truth articulator values, one per frame (frame `k` at time `k / fps`).
#[derive(Clone, Debug, PartialEq)]
pub struct ArticulatorTrack {
    /// Frames per second.
    pub fps: f64,
    /// The articulators at every frame.
    pub frames: Vec<Articulators>,
}

/// A phone's target and criticality per articulator (criticality in [0, 1]).
#[derive(Clone, Copy, Debug)]
pub struct Target {
    /// The target of each articulator.
    pub value: [f64; N_ARTICULATORS],
    /// How much each target matters (1 must be reached, 0 free).
    pub criticality: [f64; N_ARTICULATORS],
}

const fn t(value: [f64; N_ARTICULATORS], criticality: [f64; N_ARTICULATORS]) -> Target {
    Target { value, criticality }
}

// Order: jaw, aperture, spread, protrusion, lower-lip-to-teeth, tongue tip, teeth.
const VOWEL_CRIT: [f64; 7] = [0.55, 0.55, 0.6, 0.6, 0.7, 0.5, 0.5];

/// The target of `phone`; diphthongs have a second target for their second part.
pub fn target(phone: Phone, second_part: bool) -> Target {
    use Phone::*;
    let v = |jaw, ap, spread, prot, teeth| t([jaw, ap, spread, prot, 0.0, 0.0, teeth], VOWEL_CRIT);
    match (phone, second_part) {
        (Aa, _) => v(0.95, 0.95, 0.1, 0.0, 0.6),
        (Ae, _) => v(0.85, 0.8, 0.45, 0.0, 0.7),
        (Ah, _) => v(0.6, 0.6, 0.1, 0.0, 0.45),
        (Ao, _) => v(0.75, 0.65, -0.6, 0.6, 0.3),
        (Aw, false) | (Ay, false) => v(0.9, 0.9, 0.1, 0.0, 0.55),
        (Aw, true) => v(0.3, 0.25, -0.8, 0.8, 0.2),
        (Ay, true) | (Oy, true) | (Ey, true) => v(0.25, 0.3, 0.8, 0.0, 0.65),
        (Eh, _) | (Ey, false) => v(0.5, 0.5, 0.45, 0.0, 0.6),
        (Er, _) => v(0.3, 0.3, -0.3, 0.4, 0.35),
        (Ih, _) => v(0.3, 0.35, 0.55, 0.0, 0.6),
        (Iy, _) => v(0.2, 0.28, 0.9, 0.0, 0.7),
        (Ow, false) | (Oy, false) => v(0.7, 0.6, -0.6, 0.6, 0.3),
        (Ow, true) => v(0.3, 0.22, -0.9, 0.9, 0.15),
        (Uh, _) => v(0.3, 0.3, -0.5, 0.5, 0.3),
        (Uw, _) => v(0.2, 0.18, -1.0, 1.0, 0.15),
        (P | B | M, _) => t(
            [0.15, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.4, 1.0, 0.1, 0.1, 0.9, 0.3, 0.4],
        ),
        (F | V, _) => t(
            [0.15, 0.2, 0.0, 0.0, 1.0, 0.0, 0.6],
            [0.5, 0.9, 0.1, 0.1, 1.0, 0.3, 0.8],
        ),
        (Th | Dh, _) => t(
            [0.25, 0.35, 0.0, 0.0, 0.0, 1.0, 0.6],
            [0.5, 0.6, 0.1, 0.1, 0.8, 0.9, 0.6],
        ),
        (T | D | N, _) => t(
            [0.2, 0.3, 0.0, 0.0, 0.0, 0.7, 0.55],
            [0.5, 0.5, 0.1, 0.1, 0.8, 0.8, 0.5],
        ),
        (L, _) => t(
            [0.3, 0.35, 0.0, 0.0, 0.0, 0.8, 0.55],
            [0.4, 0.4, 0.1, 0.1, 0.8, 0.8, 0.5],
        ),
        (S | Z, _) => t(
            [0.1, 0.22, 0.4, 0.0, 0.0, 0.0, 0.85],
            [0.8, 0.6, 0.3, 0.3, 0.8, 0.6, 0.7],
        ),
        (Sh | Zh | Ch | Jh, _) => t(
            [0.15, 0.25, -0.6, 0.8, 0.0, 0.0, 0.7],
            [0.7, 0.6, 0.7, 0.8, 0.8, 0.6, 0.6],
        ),
        (R, _) => t(
            [0.2, 0.25, -0.4, 0.5, 0.0, 0.0, 0.3],
            [0.4, 0.5, 0.5, 0.5, 0.8, 0.5, 0.3],
        ),
        (W, _) => t(
            [0.15, 0.1, -1.0, 1.0, 0.0, 0.0, 0.1],
            [0.4, 0.8, 0.85, 0.85, 0.8, 0.3, 0.4],
        ),
        (Y, _) => t(
            [0.15, 0.25, 0.7, 0.0, 0.0, 0.0, 0.6],
            [0.5, 0.5, 0.6, 0.5, 0.8, 0.4, 0.5],
        ),
        (K | G | Ng, _) => t(
            [0.3, 0.3, 0.0, 0.0, 0.0, 0.0, 0.4],
            [0.3, 0.2, 0.1, 0.1, 0.8, 0.6, 0.2],
        ),
        (Hh, _) => t([0.4, 0.4, 0.0, 0.0, 0.0, 0.0, 0.4], [0.05; 7]),
        (Sil | Sp, _) => t(
            [0.06, 0.02, 0.0, 0.0, 0.0, 0.0, 0.05],
            [0.5, 0.5, 0.5, 0.5, 0.8, 0.8, 0.5],
        ),
    }
}

/// Stiffness (rad/s) for a criticality.
fn stiffness(criticality: f64) -> f64 {
    14.0 + 62.0 * criticality
}

/// Articulation leads the acoustic boundary by this much.
const LEAD_S: f64 = 0.025;
/// Integration step of the dynamics.
const DT_S: f64 = 0.0005;

/// One piece of the target timeline: from `start_s`, aim at `value` with stiffness `omega`.
#[derive(Clone, Copy, Debug)]
struct Span {
    start_s: f64,
    value: [f64; N_ARTICULATORS],
    omega: [f64; N_ARTICULATORS],
}

fn timeline(al: &Alignment) -> Vec<Span> {
    let segs = &al.segments;
    // Raw targets, two per diphthong.
    let mut raw: Vec<(f64, Phone, Target)> = Vec::new();
    for s in segs {
        raw.push((s.start_s, s.phone, target(s.phone, false)));
        if s.phone.features().manner == crate::phonetics::Manner::Diphthong {
            raw.push((
                s.start_s + 0.45 * s.duration_s(),
                s.phone,
                target(s.phone, true),
            ));
        }
    }
    let mut spans = Vec::with_capacity(raw.len());
    for (k, &(start, phone, tg)) in raw.iter().enumerate() {
        let mut value = tg.value;
        let mut omega = [0.0; N_ARTICULATORS];
        for a in 0..N_ARTICULATORS {
            let c = tg.criticality[a];
            omega[a] = stiffness(c);
            if c < 0.5 && !phone.is_silence() {
                // Look ahead to the next phone that specifies this articulator.
                if let Some((_, _, next)) = raw[k + 1..]
                    .iter()
                    .find(|(_, p, n)| n.criticality[a] >= 0.5 && !p.is_silence())
                {
                    let w = c / 0.5;
                    value[a] = w * value[a] + (1.0 - w) * next.value[a];
                }
            }
        }
        spans.push(Span {
            start_s: (start - LEAD_S).max(0.0),
            value,
            omega,
        });
    }
    spans
}

/// Integrates the dynamics over the alignment and samples the (clamped) state at `times_s`,
/// which must be in increasing order.
pub(crate) fn sample_track(al: &Alignment, times_s: &[f64]) -> Vec<Articulators> {
    let spans = timeline(al);
    let mut out = Vec::with_capacity(times_s.len());
    if spans.is_empty() {
        return vec![Articulators::default(); times_s.len()];
    }
    let mut x = spans[0].value;
    let mut v = [0.0; N_ARTICULATORS];
    let mut t = 0.0;
    let mut span = 0;
    for &ts in times_s {
        while t + DT_S <= ts {
            while span + 1 < spans.len() && spans[span + 1].start_s <= t {
                span += 1;
            }
            let s = &spans[span];
            for a in 0..N_ARTICULATORS {
                let w = s.omega[a];
                let acc = w * w * (s.value[a] - x[a]) - 2.0 * w * v[a];
                v[a] += acc * DT_S;
                x[a] += v[a] * DT_S;
            }
            t += DT_S;
        }
        out.push(Articulators::from_array(x).clamped());
    }
    out
}

/// The articulator track of an alignment at `fps`, one state per frame of `al.n_frames(fps)`.
pub fn track(al: &Alignment, fps: f64) -> ArticulatorTrack {
    let n = al.n_frames(fps);
    let times: Vec<f64> = (0..n).map(|k| k as f64 / fps).collect();
    ArticulatorTrack {
        fps,
        frames: sample_track(al, &times),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Segment;

    fn timed(phones: &[(Phone, f64)]) -> Alignment {
        let mut t = 0.0;
        Alignment::new(
            phones
                .iter()
                .map(|&(phone, d)| {
                    let s = Segment {
                        phone,
                        start_s: t,
                        end_s: t + d,
                    };
                    t += d;
                    s
                })
                .collect(),
        )
    }

    fn at(al: &Alignment, t_s: f64) -> Articulators {
        sample_track(al, &[t_s])[0]
    }

    #[test]
    fn lips_round_during_a_consonant_before_a_rounded_vowel() {
        use Phone::*;
        let before_uw = timed(&[(Sil, 0.3), (S, 0.1), (T, 0.08), (Uw, 0.15), (Sil, 0.3)]);
        let before_iy = timed(&[(Sil, 0.3), (S, 0.1), (T, 0.08), (Iy, 0.15), (Sil, 0.3)]);
        let mid_t = 0.3 + 0.1 + 0.04;
        let (r, u) = (at(&before_uw, mid_t), at(&before_iy, mid_t));
        assert!(
            r.lip_protrusion > u.lip_protrusion + 0.2,
            "protrusion {r:?} vs {u:?}"
        );
        assert!(r.lip_spread < u.lip_spread - 0.3);
    }

    #[test]
    fn a_held_target_is_reached_without_overshoot() {
        let al = timed(&[(Phone::Sil, 0.2), (Phone::Aa, 1.0)]);
        let times: Vec<f64> = (0..120).map(|k| k as f64 * 0.01).collect();
        let tr = sample_track(&al, &times);
        let goal = target(Phone::Aa, false).value[0];
        assert!(tr.iter().all(|a| a.jaw_open <= goal + 1e-9));
        assert!(tr
            .windows(2)
            .all(|w| w[1].jaw_open >= w[0].jaw_open - 1e-12));
        assert!((tr.last().unwrap().jaw_open - goal).abs() < 1e-3);
    }

    #[test]
    fn bilabials_close_the_lips_even_between_open_vowels() {
        use Phone::*;
        let al = timed(&[(Sil, 0.2), (Aa, 0.1), (B, 0.05), (Aa, 0.1), (Sil, 0.2)]);
        let a = at(&al, 0.2 + 0.1 + 0.025);
        assert_eq!(a.lip_aperture, 0.0, "{a:?}");
    }
}
