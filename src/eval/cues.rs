//! How well mouth cues agree with the shapes a reference alignment implies by Rhubarb Lip
//! Sync's own phone-to-shape rules (1.14: its shape sets per phone, plosive lead-ins,
//! diphthong splits, and the rough pass that picks each set's shape from its neighbours and
//! lets a vowel's shape reach back up to 20 cs) — the yardstick animators know.

use crate::animate::cues::{CueTrack, MouthShape, ShapeSet};
use crate::phonetics::{Alignment, Phone};

/// A set of shapes as a bit mask (bit = `MouthShape as u16`).
type Set = u16;

fn set(shapes: &[MouthShape]) -> Set {
    shapes.iter().fold(0, |m, &s| m | 1 << s as u16)
}

fn has(s: Set, shape: MouthShape) -> bool {
    s & (1 << shape as u16) != 0
}

fn single(s: Set) -> Option<MouthShape> {
    (s.count_ones() == 1).then(|| MouthShape::ALL[s.trailing_zeros() as usize])
}

fn closest(r: MouthShape, s: Set) -> MouthShape {
    crate::animate::cues::rules::preference(r)
        .into_iter()
        .find(|&m| has(s, m))
        .unwrap_or(MouthShape::X)
}

/// Is this one of Rhubarb's vowels (anticipation starts from them)?
fn is_vowel(p: Phone) -> bool {
    p.is_vowel()
}

#[derive(Clone, Copy)]
struct Element {
    set: Set,
    vowel: bool,
}

/// The reference shape of every centisecond of `[0, duration_cs)` for `al`.
pub fn rhubarb_reference(al: &Alignment, duration_cs: u32, shapes: &ShapeSet) -> Vec<MouthShape> {
    use MouthShape::*;
    let n = duration_cs as usize;
    let mut elements = vec![Element {
        set: set(&[X]),
        vowel: false,
    }];
    let mut at = vec![0usize; n];
    let mut write = |elements: &mut Vec<Element>, a: i64, b: i64, e: Element| {
        let (a, b) = (a.max(0) as usize, (b.max(0) as usize).min(n));
        if a >= b {
            return;
        }
        elements.push(e);
        let id = elements.len() - 1;
        at[a..b].iter_mut().for_each(|x| *x = id);
    };
    let any = set(&MouthShape::ALL);
    let any_open = set(&[B, C, D, E, F, G, H]);
    let mut prev_end_cs: i64 = 0;
    let mut first = true;
    for s in &al.segments {
        if s.phone.is_silence() {
            continue;
        }
        let start = (s.start_s * 100.0).round() as i64;
        let end = (s.end_s * 100.0).round() as i64;
        let d = end - start;
        if d <= 0 {
            continue;
        }
        // The element before: the silence gap since the previous phone, else that phone.
        let gap = (start - prev_end_cs).max(0);
        let prev_dur = if gap > 0 || first {
            gap
        } else {
            prev_phone_dur(al, s)
        };
        first = false;
        prev_end_cs = end;
        let v = is_vowel(s.phone);
        let one = |x: &[MouthShape]| Element {
            set: set(x),
            vowel: v,
        };
        let diph =
            |write: &mut dyn FnMut(i64, i64, Element), a: &[MouthShape], b: &[MouthShape]| {
                let f = (d as f64 * 0.6) as i64;
                write(start, start + f, one(a));
                write(start + f, end, one(b));
            };
        let mut w = |a: i64, b: i64, e: Element| write(&mut elements, a, b, e);
        use MouthShape as M;
        use Phone::*;
        match s.phone {
            Ao => w(start, end, one(&[M::E])),
            Aa => w(start, end, one(&[M::D])),
            Iy | Ih => w(start, end, one(&[M::B])),
            Uw | Uh => w(start, end, one(&[M::F])),
            Eh | Ae => w(start, end, one(&[M::C])),
            Ah if d < 6 => w(start, end, one(&[M::B, M::C])),
            Ah if d < 20 => w(start, end, one(&[M::C])),
            Ah => w(start, end, one(&[M::D])),
            Ey => diph(&mut w, &[M::C], &[M::B]),
            Ay if d < 20 => diph(&mut w, &[M::C], &[M::B]),
            Ay => diph(&mut w, &[M::D], &[M::B]),
            Ow => diph(&mut w, &[M::E], &[M::F]),
            Aw if d < 30 => diph(&mut w, &[M::C], &[M::E]),
            Aw => diph(&mut w, &[M::D], &[M::E]),
            Oy => diph(&mut w, &[M::E], &[M::B]),
            Er if d < 7 => w(start, end, one(&[M::B, M::C])),
            Er => w(start, end, one(&[M::E])),
            P | B | T | D | K | G => {
                let occ = (prev_dur / 2).clamp(4, 12);
                let lead = match s.phone {
                    P | B => set(&[M::A]),
                    T | D => set(&[M::B, M::F]),
                    _ => set(&[M::B, M::C, M::E, M::F, M::H]),
                };
                w(
                    start - occ,
                    start,
                    Element {
                        set: lead,
                        vowel: false,
                    },
                );
                let rest = if matches!(s.phone, P | B) {
                    any
                } else {
                    any_open
                };
                w(
                    start,
                    end,
                    Element {
                        set: rest,
                        vowel: false,
                    },
                );
            }
            Ch | Jh | Th | Dh | S | Z | Sh | Zh => w(start, end, one(&[M::B, M::F])),
            F | V => w(start, end, one(&[M::G])),
            Hh => w(
                start,
                end,
                Element {
                    set: any,
                    vowel: false,
                },
            ),
            M => w(start, end, one(&[M::A])),
            N => w(start, end, one(&[M::B, M::C, M::F, M::H])),
            Ng => w(start, end, one(&[M::B, M::C, M::E, M::F])),
            L if d < 20 => w(start, end, one(&[M::B, M::E, M::F, M::H])),
            L => w(start, end, one(&[M::H])),
            R => w(start, end, one(&[M::B, M::E, M::F])),
            Y => w(start, end, one(&[M::B, M::C, M::F])),
            W => w(start, end, one(&[M::F])),
            Sil | Sp => {}
        }
    }
    // Reduce every set to the shapes drawn (and X).
    let reduce = |s: Set| -> Set {
        MouthShape::ALL
            .iter()
            .filter(|&&m| has(s, m))
            .fold(0, |acc, &m| {
                let k = if m == X { X } else { shapes.map(m) };
                acc | 1 << k as u16
            })
    };
    // Runs of equal element ids are the timeline's elements.
    let mut runs: Vec<(usize, usize, Element)> = Vec::new();
    for (k, &id) in at.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.1 == k && at[r.0] == id => r.1 = k + 1,
            _ => runs.push((k, k + 1, elements[id])),
        }
    }
    let mut out = vec![X; n];
    let mut reference = X;
    let mut last_anticipated: i64 = -1;
    let mut chosen: Vec<MouthShape> = Vec::with_capacity(runs.len());
    for i in 0..runs.len() {
        let (a, b, e) = runs[i];
        let s = reduce(e.set);
        let shape = closest(reference, s);
        chosen.push(shape);
        out[a..b].iter_mut().for_each(|x| *x = shape);
        let anticipating = e.vowel && single(s).is_some();
        if anticipating {
            let mut r = shape;
            for j in (0..i).rev() {
                let (ja, jb, je) = runs[j];
                if ja as i64 == last_anticipated || a - ja > 20 {
                    break;
                }
                let new = closest(r, reduce(je.set));
                chosen[j] = new;
                out[ja..jb].iter_mut().for_each(|x| *x = new);
                if new.basic() != shape.basic() {
                    break;
                }
                r = new;
            }
            last_anticipated = a as i64;
            reference = shape;
        } else {
            reference = crate::animate::cues::timing::relax(shape);
        }
    }
    out
}

fn prev_phone_dur(al: &Alignment, s: &crate::phonetics::Segment) -> i64 {
    al.segments
        .iter()
        .take_while(|x| x.start_s < s.start_s)
        .filter(|x| !x.phone.is_silence())
        .last()
        .map_or(0, |x| ((x.end_s - x.start_s) * 100.0).round() as i64)
}

/// The share of centiseconds where `cues` shows `reference`'s shape, all shapes as they are
/// and with both sides reduced to the basic six.
pub fn frame_agreement(cues: &CueTrack, reference: &[MouthShape]) -> (f64, f64) {
    let n = reference.len().min(cues.duration_cs as usize);
    if n == 0 {
        return (0.0, 0.0);
    }
    let (mut all, mut basic) = (0usize, 0usize);
    for (k, &r) in reference.iter().enumerate().take(n) {
        let s = cues.shape_at(k as u32).unwrap_or(MouthShape::X);
        all += (s == r) as usize;
        basic += (s.basic() == r.basic()) as usize;
    }
    (all as f64 / n as f64, basic as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Segment;
    use MouthShape::*;

    fn al(v: &[(Phone, u32, u32)]) -> Alignment {
        Alignment::new(
            v.iter()
                .map(|&(phone, a, b)| Segment {
                    phone,
                    start_s: a as f64 / 100.0,
                    end_s: b as f64 / 100.0,
                })
                .collect(),
        )
    }

    fn runs(v: &[MouthShape]) -> Vec<(usize, MouthShape)> {
        let mut o: Vec<(usize, MouthShape)> = Vec::new();
        for (k, &s) in v.iter().enumerate() {
            if o.last().map(|x| x.1) != Some(s) {
                o.push((k, s));
            }
        }
        o
    }

    #[test]
    fn hh_ay_gives_rhubarbs_rough_shapes() {
        // Rhubarb 1.14 (rough pass) on HH 5–12, AY 12–40: HH takes the AY's D by anticipation.
        let r = rhubarb_reference(
            &al(&[(Phone::Hh, 5, 12), (Phone::Ay, 12, 40)]),
            60,
            &ShapeSet::default(),
        );
        assert_eq!(runs(&r), vec![(0, X), (5, D), (28, B), (40, X)]);
    }

    #[test]
    fn plosives_take_a_lead_in_from_the_silence_before() {
        // B 60–70 after 60 cs of silence: a 12 cs closure from 48.
        let r = rhubarb_reference(
            &al(&[(Phone::B, 60, 70), (Phone::Aa, 70, 90), (Phone::B, 90, 100)]),
            150,
            &ShapeSet::default(),
        );
        assert_eq!(r[47], X);
        assert_eq!(r[48], A);
        assert_eq!(r[75], D);
        assert_eq!(r[120], X);
    }
}
