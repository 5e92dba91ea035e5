//! From an alignment to one mouth shape every 10 ms. The *choice* and the *timing* come from
//! the coarticulated articulator trajectory (the built-in talker's dynamics: critically
//! damped articulators whose targets lead the sound by 25 ms, lax articulators anticipating
//! the next phone that needs them); the *drawings allowed* for each sound are Rhubarb's
//! conventions ([`super::rules`]), so animators' mouth sets fit.
//!
//! At each frame the candidates are the shapes of the phone sounding then (an /h/ or a stop
//! opening to A–D only, the tongue shape H kept for /l/), of the next phone when that is a
//! vowel and the consonant now began at most 20 cs before it (the lips may already be on
//! their way), and a stop's lead-in shapes just before it (4–12 cs, half the time before it). The frame shows the
//! candidate whose prototype (lip aperture, rounding = (protrusion − spread)/2, lower lip on
//! the teeth, tongue tip showing) is nearest to the articulators there — so a closure starts
//! where the lips meet and rounding where they round, not at the phone boundary.

use super::rules::{has, lead_in_cs, lead_in_shapes, phone_shapes, ShapeMask};
use super::MouthShape;
use crate::corpus::synth::articulators::{sample_track, Articulators};
use crate::phonetics::Alignment;

/// How far ahead (cs) the next phone's shapes are candidates.
pub const ANTICIPATION_CS: i64 = 20;

/// The articulator features of a shape's drawing: aperture, rounding, lip on teeth, tongue.
pub fn prototype(s: MouthShape) -> [f64; 4] {
    use MouthShape::*;
    match s {
        A => [0.0, 0.0, 0.0, 0.0],
        B => [0.28, 0.0, 0.0, 0.3],
        C => [0.55, 0.0, 0.0, 0.2],
        D => [0.95, 0.0, 0.0, 0.0],
        E => [0.45, 0.5, 0.0, 0.0],
        F => [0.2, 1.0, 0.0, 0.0],
        G => [0.2, 0.0, 1.0, 0.0],
        H => [0.4, 0.0, 0.0, 0.8],
        X => [0.02, 0.0, 0.0, 0.0],
    }
}

fn features(a: &Articulators) -> [f64; 4] {
    [
        a.lip_aperture,
        (a.lip_protrusion - a.lip_spread) / 2.0,
        a.lower_lip_to_teeth,
        a.tongue_tip,
    ]
}

/// How much each feature counts in the distance (aperture is what animators see first).
const WEIGHTS: [f64; 4] = [2.0, 1.0, 1.0, 0.25];

/// The candidate in `candidates` nearest to the state `a`.
pub fn nearest(a: &Articulators, candidates: ShapeMask) -> MouthShape {
    let f = features(a);
    MouthShape::ALL
        .iter()
        .copied()
        .filter(|&s| has(candidates, s))
        .min_by(|&x, &y| {
            let d = |s: MouthShape| {
                let p = prototype(s);
                (0..4)
                    .map(|i| WEIGHTS[i] * (f[i] - p[i]).powi(2))
                    .sum::<f64>()
            };
            d(x).total_cmp(&d(y))
        })
        .unwrap_or(MouthShape::X)
}

/// Phones as (start, end) centiseconds and phone, pauses included.
fn timed(al: &Alignment) -> Vec<(i64, i64, crate::phonetics::Phone)> {
    al.segments
        .iter()
        .map(|s| {
            (
                (s.start_s * 100.0).round() as i64,
                (s.end_s * 100.0).round() as i64,
                s.phone,
            )
        })
        .filter(|(a, b, _)| b > a)
        .collect()
}

/// The shapes allowed at centisecond `k`.
fn candidates(ph: &[(i64, i64, crate::phonetics::Phone)], k: i64) -> ShapeMask {
    let i = ph.partition_point(|p| p.1 <= k);
    let Some(&(a, b, p)) = ph.get(i) else {
        return super::rules::mask(&[MouthShape::X]);
    };
    let mut m = phone_shapes(p, b - a, k - a);
    // The tongue shape is an /l/'s; a stop or /h/ opens as far as its neighbours do.
    if p != crate::phonetics::Phone::L {
        m &= !super::rules::mask(&[MouthShape::H]);
    }
    if m == super::rules::ANY || m == super::rules::ANY_OPEN {
        m &= super::rules::mask(&[MouthShape::A, MouthShape::B, MouthShape::C, MouthShape::D]);
    }
    if let Some(&(na, nb, np)) = ph.get(i + 1) {
        // A vowel's shape may start in the consonants before it (never the other way).
        if na - a <= ANTICIPATION_CS && np.is_vowel() && !p.is_vowel() && !p.is_silence() {
            m |= phone_shapes(np, nb - na, 0);
        }
        if let Some(lead) = lead_in_shapes(np) {
            if na - k <= lead_in_cs(b - a) {
                // The lips prepare for the stop: only its lead-in shapes.
                m = lead;
            }
        }
    }
    m
}

/// One shape for every centisecond of `[0, duration_cs)`, read at the frame centres.
pub fn frame_shapes(al: &Alignment, duration_cs: u32) -> Vec<MouthShape> {
    let times: Vec<f64> = (0..duration_cs).map(|k| (k as f64 + 0.5) / 100.0).collect();
    let track = sample_track(al, &times);
    let ph = timed(al);
    (0..duration_cs as i64)
        .zip(&track)
        .map(|(k, a)| nearest(a, candidates(&ph, k)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::{Phone, Segment};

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

    #[test]
    fn closures_open_vowels_rounding_and_lip_teeth_read_as_their_shapes() {
        use Phone::*;
        let al = timed(&[
            (Sil, 0.3),
            (M, 0.1),
            (Aa, 0.2),
            (F, 0.1),
            (Uw, 0.2),
            (Sil, 0.3),
        ]);
        let f = frame_shapes(&al, 120);
        let at = |t: f64| f[(t * 100.0) as usize];
        assert_eq!(at(0.1), MouthShape::X);
        assert_eq!(at(0.36), MouthShape::A);
        assert_eq!(at(0.52), MouthShape::D);
        assert_eq!(at(0.66), MouthShape::G);
        assert_eq!(at(0.8), MouthShape::F);
    }

    #[test]
    fn rounding_is_anticipated_in_the_consonant_before_a_rounded_vowel() {
        use Phone::*;
        // "stew" against "steep": the /t/ is rounded only before /uw/.
        let stew = timed(&[(Sil, 0.3), (S, 0.1), (T, 0.1), (Uw, 0.2), (Sil, 0.3)]);
        let steep = timed(&[(Sil, 0.3), (S, 0.1), (T, 0.1), (Iy, 0.2), (Sil, 0.3)]);
        let late_t = 48; // the end of the /t/
        assert!(matches!(
            frame_shapes(&stew, 100)[late_t],
            MouthShape::F | MouthShape::E
        ));
        assert_eq!(frame_shapes(&steep, 100)[late_t], MouthShape::B);
    }
}
