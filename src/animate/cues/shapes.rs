//! From an alignment to one mouth shape every 10 ms. The *choice* and the *timing* come from
//! the coarticulated articulator trajectory (the built-in talker's dynamics: critically
//! damped articulators whose targets lead the sound by 25 ms, lax articulators anticipating
//! the next phone that needs them); the *drawings allowed* for each sound are Rhubarb's
//! conventions ([`super::rules`]), so animators' mouth sets fit.
//!
//! At each frame the candidates are the shapes of the phone sounding then (/p b h/ showing
//! A–D only and /t d k g/ B–D, the tongue shape H kept for /l/), of the next phone when that
//! is a vowel and the consonant now began at most 20 cs before it (the lips may already be on
//! their way), and a stop's lead-in shapes just before it (4–12 cs, half the time before
//! it). A /p b/ before such a vowel has shown its closure in the lead-in, so while it sounds
//! (the release) only the vowel's shapes are candidates, as Rhubarb draws it — unless it
//! starts the recording, with no time before it for a lead-in.
//!
//! The frame shows the candidate whose prototype (lip aperture, rounding = (protrusion −
//! spread)/2, lower lip on the teeth, tongue tip showing) is nearest to the articulators
//! there — so a closure starts where the lips meet and rounding where they round, not at the
//! phone boundary — with two of an animator's habits as costs: changing the drawing
//! costs [`CONTINUITY`] for each step down Rhubarb's order of preference after the shape
//! shown before ([`super::rules::preference`]), and the coming vowel's own shape earns
//! [`ANTICIPATION_BONUS`]. A step costs a sixth of the distance from B's prototype to C's
//! (0.15), so the costs settle near ties (an /r/ after /æ/ is drawn B, not the rounded E its
//! lips are nearest to), but the far end of the order (up to 0.2) can outweigh a clear
//! difference too. Chosen on the three recorded sentences of `tests/data/real-speech`
//! (frames agreeing with Rhubarb's rules on the hand alignment: 73.2% without them, 85.6%
//! with; from audio and text 68.4% → 76.8%) and checked on 30 built-in sentences' own
//! alignments (77.3% → 80.5%), all under the 8 cs minimum for every shape that
//! [`super::timing`] then had.

use super::rules::{has, lead_in_cs, lead_in_shapes, phone_shapes, ShapeMask};
use super::MouthShape;
use crate::corpus::synth::articulators::{sample_track, Articulators};
use crate::phonetics::Alignment;

/// Cost of each step down Rhubarb's order of preference after the shape shown before.
pub const CONTINUITY: f64 = 0.025;
/// Bonus for the shape of the vowel the consonant now anticipates.
pub const ANTICIPATION_BONUS: f64 = 0.03;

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

/// Weighted squared distance from the features `f` to the prototype of `s`.
fn distance(f: &[f64; 4], s: MouthShape) -> f64 {
    let p = prototype(s);
    (0..4).map(|i| WEIGHTS[i] * (f[i] - p[i]).powi(2)).sum()
}

/// The candidate in `candidates` nearest to the state `a`, after `previous` was shown, with
/// `anticipated` the coming vowel's shapes (see the module's doc for the costs).
pub fn nearest(
    a: &Articulators,
    candidates: ShapeMask,
    anticipated: ShapeMask,
    previous: MouthShape,
) -> MouthShape {
    let f = features(a);
    let order = super::rules::preference(previous);
    let cost = |s: MouthShape| {
        let step = order.iter().position(|&q| q == s).unwrap_or(order.len()) as f64;
        let bonus = if has(anticipated, s) {
            ANTICIPATION_BONUS
        } else {
            0.0
        };
        distance(&f, s) + CONTINUITY * step - bonus
    };
    MouthShape::ALL
        .iter()
        .copied()
        .filter(|&s| has(candidates, s))
        .min_by(|&x, &y| cost(x).total_cmp(&cost(y)))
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

/// The shapes allowed at centisecond `k`, and among them the next vowel's (anticipated).
fn candidates(ph: &[(i64, i64, crate::phonetics::Phone)], k: i64) -> (ShapeMask, ShapeMask) {
    use crate::phonetics::Phone;
    let i = ph.partition_point(|p| p.1 <= k);
    let Some(&(a, b, p)) = ph.get(i) else {
        return (super::rules::mask(&[MouthShape::X]), 0);
    };
    let mut m = phone_shapes(p, b - a, k - a);
    let mut ahead = 0;
    // A stop or /h/ opens as far as its neighbours do; the tongue shape is an /l/'s.
    if m == super::rules::ANY || m == super::rules::ANY_OPEN {
        m &= super::rules::mask(&[MouthShape::A, MouthShape::B, MouthShape::C, MouthShape::D]);
    }
    if p != Phone::L {
        m &= !super::rules::mask(&[MouthShape::H]);
    }
    if let Some(&(na, nb, np)) = ph.get(i + 1) {
        // A vowel's shape may start in the consonants before it (never the other way).
        if na - a <= ANTICIPATION_CS && np.is_vowel() && !p.is_vowel() && !p.is_silence() {
            ahead = phone_shapes(np, nb - na, 0);
            m |= ahead;
            if matches!(p, Phone::P | Phone::B) && i > 0 {
                // The closure was shown in the lead-in; the lips open into the vowel.
                m = ahead;
            }
        }
        if let Some(lead) = lead_in_shapes(np) {
            if na - k <= lead_in_cs(b - a) {
                // The lips prepare for the stop: only its lead-in shapes.
                m = lead;
                ahead = 0;
            }
        }
    }
    (m, ahead)
}

/// One shape for every centisecond of `[0, duration_cs)`, read at the frame centres.
pub fn frame_shapes(al: &Alignment, duration_cs: u32) -> Vec<MouthShape> {
    let times: Vec<f64> = (0..duration_cs).map(|k| (k as f64 + 0.5) / 100.0).collect();
    let track = sample_track(al, &times);
    let ph = timed(al);
    let mut prev = MouthShape::X;
    (0..duration_cs as i64)
        .zip(&track)
        .map(|(k, a)| {
            let (m, ahead) = candidates(&ph, k);
            let s = nearest(a, m, ahead, prev);
            prev = s;
            s
        })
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
        assert_eq!(frame_shapes(&stew, 100)[late_t], MouthShape::F);
        assert_eq!(frame_shapes(&steep, 100)[late_t], MouthShape::B);
    }

    #[test]
    fn a_bilabial_stop_closes_in_its_lead_in_and_opens_into_the_vowel() {
        use Phone::*;
        // "a bat": the lips meet before the /b/ sounds and are open on its release.
        let al = timed(&[(Sil, 0.3), (Aa, 0.2), (B, 0.08), (Ae, 0.2), (Sil, 0.3)]);
        let f = frame_shapes(&al, 110);
        // Lead-in: half the 20 cs /ɑ/ before the /b/ (0.40–0.50 s).
        assert_eq!(f[42..50], [MouthShape::A; 8]);
        assert_eq!(f[51..58], [MouthShape::C; 7], "{f:?}");
        // A /b/ that starts the recording has no time before it: it shows its own closure.
        let al = timed(&[(B, 0.08), (Ae, 0.2), (Sil, 0.3)]);
        let f = frame_shapes(&al, 58);
        assert!(f[2..6].iter().all(|&s| s == MouthShape::A), "{f:?}");
    }

    #[test]
    fn near_ties_keep_the_drawing_that_changes_least() {
        use Phone::*;
        // An /r/ after /æ/: its lips are a little rounded (nearest E), but Rhubarb's
        // preference after C is B, and the costs of changing settle the near tie.
        let al = timed(&[(Sil, 0.3), (Ae, 0.2), (R, 0.12), (Sil, 0.3)]);
        let f = frame_shapes(&al, 90);
        assert_eq!(f[40], MouthShape::C);
        assert_eq!(f[56], MouthShape::B, "{f:?}");
        // By distance alone the same lips are nearer the rounded E.
        let f = features(&sample_track(&al, &[0.565])[0]);
        assert!(distance(&f, MouthShape::E) < distance(&f, MouthShape::B));
    }
}
