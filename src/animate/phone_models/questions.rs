//! The phonetic questions the decision trees ask about a triphone context (identity, place,
//! manner, height, voicing, rounding, silence, vowel of the left or right neighbour), the
//! context itself, and a question's three bytes in the model section.

use crate::animate::AnimateError;
use crate::container::{ByteReader, ByteWriter};
use crate::phonetics::{Alignment, Height, Manner, Phone, Place};

/// A phone with its neighbours (`sil` outside the alignment).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Context {
    /// The phone before (`sil` at the start).
    pub left: Phone,
    /// The phone.
    pub centre: Phone,
    /// The phone after (`sil` at the end).
    pub right: Phone,
}

impl Context {
    /// The context of segment `i` of `alignment`.
    pub fn of(alignment: &Alignment, i: usize) -> Context {
        let s = &alignment.segments;
        Context {
            left: if i > 0 { s[i - 1].phone } else { Phone::Sil },
            centre: s[i].phone,
            right: s.get(i + 1).map_or(Phone::Sil, |x| x.phone),
        }
    }
}

/// Which phone of the triphone a question asks about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Position {
    /// The phone before the centre phone (`sil` at the start).
    Left,
    /// The phone itself.
    Centre,
    /// The phone after the centre phone (`sil` at the end).
    Right,
}

/// What a question asks about that phone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Test {
    /// Whether it is this phone.
    Is(Phone),
    /// Whether it has this place of articulation.
    Place(Place),
    /// Whether it has this manner of articulation.
    Manner(Manner),
    /// Whether it is a vowel of this height.
    Height(Height),
    /// Whether it is voiced.
    Voiced,
    /// Whether the lips are rounded.
    Rounded,
    /// Whether it is `sil` or `sp`.
    Silence,
    /// Whether it is a vowel or diphthong.
    Vowel,
}

const PLACES: [Place; 12] = [
    Place::Bilabial,
    Place::Labiodental,
    Place::Dental,
    Place::Alveolar,
    Place::Postalveolar,
    Place::Palatal,
    Place::Velar,
    Place::Glottal,
    Place::Front,
    Place::Central,
    Place::Back,
    Place::None,
];
const MANNERS: [Manner; 9] = [
    Manner::Stop,
    Manner::Fricative,
    Manner::Affricate,
    Manner::Nasal,
    Manner::Liquid,
    Manner::Glide,
    Manner::Vowel,
    Manner::Diphthong,
    Manner::Silence,
];
const HEIGHTS: [Height; 4] = [Height::High, Height::Mid, Height::Low, Height::NotVowel];

/// A yes/no question about a triphone context.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Question {
    /// Which phone of the triphone.
    pub position: Position,
    /// What is asked about it.
    pub test: Test,
}

impl Question {
    /// The answer for `ctx`.
    pub fn ask(&self, ctx: &Context) -> bool {
        let p = match self.position {
            Position::Left => ctx.left,
            Position::Centre => ctx.centre,
            Position::Right => ctx.right,
        };
        let f = p.features();
        match self.test {
            Test::Is(q) => p == q,
            Test::Place(x) => f.place == x,
            Test::Manner(x) => f.manner == x,
            Test::Height(x) => f.height == x && p.is_vowel(),
            Test::Voiced => f.voiced,
            Test::Rounded => f.rounded,
            Test::Silence => p.is_silence(),
            Test::Vowel => p.is_vowel(),
        }
    }

    /// Every question, in a fixed order (feature questions first, so ties favour them).
    /// Questions about the centre phone are not asked: trees are per centre phone.
    pub fn all() -> Vec<Question> {
        let mut tests = vec![Test::Silence, Test::Vowel, Test::Voiced, Test::Rounded];
        tests.extend(PLACES.iter().map(|&p| Test::Place(p)));
        tests.extend(MANNERS.iter().map(|&m| Test::Manner(m)));
        tests.extend(HEIGHTS[..3].iter().map(|&h| Test::Height(h)));
        tests.extend(Phone::ALL.iter().map(|&p| Test::Is(p)));
        let mut out = Vec::new();
        for position in [Position::Left, Position::Right] {
            out.extend(tests.iter().map(|&test| Question { position, test }));
        }
        out
    }

    /// A short name such as `C-place-bilabial` or `R-is-sil`.
    pub fn name(&self) -> String {
        let pos = match self.position {
            Position::Left => "L",
            Position::Centre => "C",
            Position::Right => "R",
        };
        let what = match self.test {
            Test::Is(p) => format!("is-{p}"),
            Test::Place(x) => format!("place-{x:?}").to_lowercase(),
            Test::Manner(x) => format!("manner-{x:?}").to_lowercase(),
            Test::Height(x) => format!("height-{x:?}").to_lowercase(),
            Test::Voiced => "voiced".into(),
            Test::Rounded => "rounded".into(),
            Test::Silence => "silence".into(),
            Test::Vowel => "vowel".into(),
        };
        format!("{pos}-{what}")
    }

    pub(super) fn encode(&self, w: &mut ByteWriter) {
        w.u8(match self.position {
            Position::Left => 0,
            Position::Centre => 1,
            Position::Right => 2,
        });
        let (kind, value) = match self.test {
            Test::Is(p) => (0, p.index()),
            Test::Place(x) => (1, PLACES.iter().position(|&y| y == x).unwrap_or(0)),
            Test::Manner(x) => (2, MANNERS.iter().position(|&y| y == x).unwrap_or(0)),
            Test::Height(x) => (3, HEIGHTS.iter().position(|&y| y == x).unwrap_or(0)),
            Test::Voiced => (4, 0),
            Test::Rounded => (5, 0),
            Test::Silence => (6, 0),
            Test::Vowel => (7, 0),
        };
        w.u8(kind);
        w.u8(value as u8);
    }

    pub(super) fn decode(r: &mut ByteReader) -> Result<Question, AnimateError> {
        let bad = |what: String| AnimateError::BadSection(what);
        let position = match r.u8()? {
            0 => Position::Left,
            1 => Position::Centre,
            2 => Position::Right,
            x => return Err(bad(format!("question position {x} (expected 0–2)"))),
        };
        let (kind, v) = (r.u8()?, r.u8()? as usize);
        let pick = |n: usize| {
            if v < n {
                Ok(v)
            } else {
                Err(bad(format!(
                    "question kind {kind} value {v} (expected < {n})"
                )))
            }
        };
        let test = match kind {
            0 => Test::Is(Phone::ALL[pick(Phone::ALL.len())?]),
            1 => Test::Place(PLACES[pick(PLACES.len())?]),
            2 => Test::Manner(MANNERS[pick(MANNERS.len())?]),
            3 => Test::Height(HEIGHTS[pick(HEIGHTS.len())?]),
            4 => Test::Voiced,
            5 => Test::Rounded,
            6 => Test::Silence,
            7 => Test::Vowel,
            x => return Err(bad(format!("question kind {x} (expected 0–7)"))),
        };
        Ok(Question { position, test })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn questions_answer_from_the_neighbours_features() {
        let ctx = Context {
            left: Phone::W,
            centre: Phone::Iy,
            right: Phone::Sp,
        };
        let q = |position, test| Question { position, test }.ask(&ctx);
        assert!(q(Position::Left, Test::Rounded));
        assert!(q(Position::Left, Test::Place(Place::Bilabial)));
        assert!(!q(Position::Left, Test::Vowel));
        assert!(q(Position::Right, Test::Silence));
        assert!(!q(Position::Right, Test::Is(Phone::Sil)));
        assert!(q(Position::Centre, Test::Height(Height::High)));
        // Consonants have no vowel height.
        assert!(!q(Position::Left, Test::Height(Height::NotVowel)));
    }

    #[test]
    fn every_question_survives_encoding() {
        for q in Question::all() {
            let mut w = ByteWriter::new();
            q.encode(&mut w);
            let bytes = w.into_bytes();
            let back = Question::decode(&mut ByteReader::new(&bytes, "Q")).unwrap();
            assert_eq!(back, q, "{}", q.name());
        }
    }
}
