//! Rhubarb Lip Sync's phone-to-shape conventions (1.14): which mouth shapes an animator
//! draws for each phone. A diphthong has a set for its first 60% and one for the rest; a
//! stop's lips move before it sounds (a closure for /p b/, a set for /t d k g/).

use super::MouthShape;
use crate::phonetics::Phone;

/// A set of mouth shapes as a bit mask (bit = `MouthShape as u16`).
pub type ShapeMask = u16;

/// The mask of `shapes`.
pub const fn mask(shapes: &[MouthShape]) -> ShapeMask {
    let mut m = 0u16;
    let mut i = 0;
    while i < shapes.len() {
        m |= 1 << shapes[i] as u16;
        i += 1;
    }
    m
}

/// Whether `m` has `s`.
pub fn has(m: ShapeMask, s: MouthShape) -> bool {
    m & (1 << s as u16) != 0
}

/// Every shape.
pub const ANY: ShapeMask = mask(&MouthShape::ALL);
/// Every shape but the closed ones.
pub const ANY_OPEN: ShapeMask = {
    use MouthShape::*;
    mask(&[B, C, D, E, F, G, H])
};

/// The shapes of `phone` (lasting `duration_cs`) at `offset_cs` into it; silence is {X}.
pub fn phone_shapes(phone: Phone, duration_cs: i64, offset_cs: i64) -> ShapeMask {
    use MouthShape as M;
    use Phone::*;
    let d = duration_cs;
    let diph = |a: &[M], b: &[M]| {
        if offset_cs < (d as f64 * 0.6) as i64 {
            mask(a)
        } else {
            mask(b)
        }
    };
    match phone {
        Ao => mask(&[M::E]),
        Aa => mask(&[M::D]),
        Iy | Ih => mask(&[M::B]),
        Uw | Uh => mask(&[M::F]),
        Eh | Ae => mask(&[M::C]),
        Ah if d < 6 => mask(&[M::B, M::C]),
        Ah if d < 20 => mask(&[M::C]),
        Ah => mask(&[M::D]),
        Ey => diph(&[M::C], &[M::B]),
        Ay if d < 20 => diph(&[M::C], &[M::B]),
        Ay => diph(&[M::D], &[M::B]),
        Ow => diph(&[M::E], &[M::F]),
        Aw if d < 30 => diph(&[M::C], &[M::E]),
        Aw => diph(&[M::D], &[M::E]),
        Oy => diph(&[M::E], &[M::B]),
        Er if d < 7 => mask(&[M::B, M::C]),
        Er => mask(&[M::E]),
        P | B => ANY,
        T | D | K | G => ANY_OPEN,
        Ch | Jh | Th | Dh | S | Z | Sh | Zh => mask(&[M::B, M::F]),
        F | V => mask(&[M::G]),
        Hh => ANY,
        M => mask(&[M::A]),
        N => mask(&[M::B, M::C, M::F, M::H]),
        Ng => mask(&[M::B, M::C, M::E, M::F]),
        L if d < 20 => mask(&[M::B, M::E, M::F, M::H]),
        L => mask(&[M::H]),
        R => mask(&[M::B, M::E, M::F]),
        Y => mask(&[M::B, M::C, M::F]),
        W => mask(&[M::F]),
        Sil | Sp => mask(&[M::X]),
    }
}

/// The shapes a stop shows in the lead-in before it sounds, if it has one.
pub fn lead_in_shapes(phone: Phone) -> Option<ShapeMask> {
    use MouthShape as M;
    use Phone::*;
    match phone {
        P | B => Some(mask(&[M::A])),
        T | D => Some(mask(&[M::B, M::F])),
        K | G => Some(mask(&[M::B, M::C, M::E, M::F, M::H])),
        _ => None,
    }
}

/// How long a stop's lead-in is: half the time before it, 4 to 12 cs.
pub fn lead_in_cs(before_cs: i64) -> i64 {
    (before_cs / 2).clamp(4, 12)
}

/// Rhubarb's order of preference among a set's shapes, given the shape shown before: the
/// drawing that changes least comes first.
pub fn preference(previous: MouthShape) -> [MouthShape; 9] {
    use MouthShape::*;
    match previous {
        A => [A, X, G, B, C, H, E, D, F],
        B => [B, G, A, X, C, H, E, D, F],
        C => [C, H, B, G, D, A, X, E, F],
        D => [D, C, H, B, G, A, X, E, F],
        E => [E, C, H, B, G, A, X, D, F],
        F => [F, B, G, A, X, C, H, E, D],
        G => [G, A, B, C, H, X, E, D, F],
        H => [H, C, B, G, D, A, X, E, F],
        X => [X, A, G, B, C, H, E, D, F],
    }
}
