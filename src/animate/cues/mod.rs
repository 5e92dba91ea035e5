//! Mouth cues for 2D animation, compatible with Rhubarb Lip Sync: a phone alignment drives
//! the coarticulated articulator trajectory, each 10 ms frame of it is read as one of
//! Rhubarb's mouth shapes, and the frames become timed cues written as TSV, JSON, XML or
//! Moho's DAT exactly as Rhubarb writes them.
//!
//! - [`rules`]: Rhubarb's shapes for each phone (the animator's conventions).
//! - [`shapes`]: the trajectory → shape mapping (documented there).
//! - [`timing`]: frames → cues (short shapes absorbed, short pauses held, disabled shapes
//!   replaced).
//! - [`formats`]: the four file formats.

pub mod formats;
pub mod rules;
pub mod shapes;
pub mod timing;

pub use formats::{write_cues, CueFormat, CueFormatError};
pub use shapes::frame_shapes;
pub use timing::cues_from_frames;

use std::fmt;
use std::str::FromStr;

/// Rhubarb's mouth shapes (in its order, which breaks ties).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MouthShape {
    /// Closed, lips pressed: /p b m/.
    A,
    /// Slightly open, teeth clenched: most consonants, the vowel of "bee".
    B,
    /// Open: "men", "bat".
    C,
    /// Wide open: "father".
    D,
    /// Slightly rounded: "off", "bird".
    E,
    /// Puckered: "you", "show", "way".
    F,
    /// Extended: upper teeth on the lower lip, /f v/.
    G,
    /// Extended: long /l/, the tongue raised behind the upper teeth.
    H,
    /// Extended: idle, the mouth at rest in pauses.
    X,
}

impl MouthShape {
    /// Every shape, in Rhubarb's order.
    pub const ALL: [MouthShape; 9] = [
        MouthShape::A,
        MouthShape::B,
        MouthShape::C,
        MouthShape::D,
        MouthShape::E,
        MouthShape::F,
        MouthShape::G,
        MouthShape::H,
        MouthShape::X,
    ];

    /// The basic shape Rhubarb draws when an extended one is not enabled (G→A, H→C, X→A).
    pub fn basic(self) -> MouthShape {
        match self {
            MouthShape::G | MouthShape::X => MouthShape::A,
            MouthShape::H => MouthShape::C,
            s => s,
        }
    }

    /// The letter.
    pub fn letter(self) -> char {
        b"ABCDEFGHX"[self as usize] as char
    }

    /// The Preston Blair name Moho uses (`--dat-preston-blair`).
    pub fn preston_blair(self) -> &'static str {
        ["MBP", "etc", "E", "AI", "O", "U", "FV", "L", "rest"][self as usize]
    }
}

impl fmt::Display for MouthShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.letter())
    }
}

/// Which extended shapes (G, H, X) the animator drew; the basic A–F are always there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapeSet {
    /// G: upper teeth on the lower lip.
    pub g: bool,
    /// H: the tongue behind the teeth.
    pub h: bool,
    /// X: the mouth at rest.
    pub x: bool,
}

impl Default for ShapeSet {
    /// Rhubarb's default: all of G, H and X.
    fn default() -> Self {
        ShapeSet {
            g: true,
            h: true,
            x: true,
        }
    }
}

impl ShapeSet {
    /// `shape` if this set has it, else its basic replacement.
    pub fn map(&self, shape: MouthShape) -> MouthShape {
        let on = match shape {
            MouthShape::G => self.g,
            MouthShape::H => self.h,
            MouthShape::X => self.x,
            _ => true,
        };
        if on {
            shape
        } else {
            shape.basic()
        }
    }
}

/// A bad `--extended-shapes` value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0:?} is not a mouth shape (extended shapes are G, H and X; A–F are always used)")]
pub struct ShapeSetError(pub char);

impl FromStr for ShapeSet {
    type Err = ShapeSetError;
    /// Rhubarb's `--extendedShapes` syntax: the letters of the extended shapes to use, any
    /// case (`GHX`, `x`, or empty for the basic six only).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut set = ShapeSet {
            g: false,
            h: false,
            x: false,
        };
        for c in s.chars() {
            match c.to_ascii_uppercase() {
                'G' => set.g = true,
                'H' => set.h = true,
                'X' => set.x = true,
                'A'..='F' => {}
                _ => return Err(ShapeSetError(c)),
            }
        }
        Ok(set)
    }
}

/// One mouth cue: a shape from `start_cs` to `end_cs` (hundredths of a second).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cue {
    /// Start, in hundredths of a second.
    pub start_cs: u32,
    /// End (exclusive), in hundredths of a second.
    pub end_cs: u32,
    /// The shape shown.
    pub shape: MouthShape,
}

/// Cues tiling `[0, duration_cs)`, as Rhubarb writes them.
#[derive(Clone, Debug, PartialEq)]
pub struct CueTrack {
    /// Length of the audio, in hundredths of a second.
    pub duration_cs: u32,
    /// The cues in order, tiling the duration.
    pub cues: Vec<Cue>,
}

impl CueTrack {
    /// The shape at centisecond `t` (the last cue's past the end).
    pub fn shape_at(&self, t_cs: u32) -> Option<MouthShape> {
        let i = self.cues.partition_point(|c| c.end_cs <= t_cs);
        self.cues
            .get(i.min(self.cues.len().saturating_sub(1)))
            .map(|c| c.shape)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extended_shapes_parse_like_rhubarb() {
        assert_eq!("GHX".parse::<ShapeSet>().unwrap(), ShapeSet::default());
        let basic: ShapeSet = "".parse().unwrap();
        assert_eq!(basic.map(MouthShape::G), MouthShape::A);
        assert_eq!(basic.map(MouthShape::H), MouthShape::C);
        assert_eq!(basic.map(MouthShape::X), MouthShape::A);
        let x: ShapeSet = "xA".parse().unwrap();
        assert!(x.x && !x.g);
        assert!("GQ".parse::<ShapeSet>().is_err());
    }
}
