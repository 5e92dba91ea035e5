//! The phone set: ARPAbet as in the CMU dictionary (stress stripped) plus `sil` and `sp`,
//! with the articulatory features that decision trees and the built-in talker ask about.

use std::fmt;
use std::str::FromStr;

macro_rules! phones {
    ($($v:ident => $s:literal),* $(,)?) => {
        /// One phone of the project's phone set.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Phone { $(#[doc = concat!("`", $s, "` (ARPAbet as in the CMU dictionary, or HTK's silences)")] $v),* }

        impl Phone {
            /// Every phone, in a fixed order (the order of `index`).
            pub const ALL: &'static [Phone] = &[$(Phone::$v),*];

            /// The phone's name as written in label files: lower-case ARPAbet, `sil`, `sp`.
            pub fn name(self) -> &'static str {
                match self { $(Phone::$v => $s),* }
            }
        }
    };
}

phones! {
    Aa => "aa", Ae => "ae", Ah => "ah", Ao => "ao", Aw => "aw", Ay => "ay", B => "b", Ch => "ch",
    D => "d", Dh => "dh", Eh => "eh", Er => "er", Ey => "ey", F => "f", G => "g", Hh => "hh",
    Ih => "ih", Iy => "iy", Jh => "jh", K => "k", L => "l", M => "m", N => "n", Ng => "ng",
    Ow => "ow", Oy => "oy", P => "p", R => "r", S => "s", Sh => "sh", T => "t", Th => "th",
    Uh => "uh", Uw => "uw", V => "v", W => "w", Y => "y", Z => "z", Zh => "zh",
    Sil => "sil", Sp => "sp",
}

/// Where the main constriction is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Place {
    /// Both lips (/p b m w/).
    Bilabial,
    /// Lower lip and upper teeth (/f v/).
    Labiodental,
    /// Tongue and teeth (/th dh/).
    Dental,
    /// Tongue and the ridge behind the teeth (/t d n s z l/).
    Alveolar,
    /// Just behind the ridge (/sh zh ch jh r/).
    Postalveolar,
    /// The hard palate (/y/).
    Palatal,
    /// The soft palate (/k g ng/).
    Velar,
    /// The glottis (/hh/).
    Glottal,
    /// Vowels: front, central, back.
    Front,
    /// A central vowel.
    Central,
    /// A back vowel.
    Back,
    /// Silence and pauses.
    None,
}

/// How the sound is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Manner {
    /// A plosive.
    Stop,
    /// A fricative.
    Fricative,
    /// An affricate.
    Affricate,
    /// A nasal.
    Nasal,
    /// A liquid (/l r/).
    Liquid,
    /// A glide (/w y/).
    Glide,
    /// A monophthong.
    Vowel,
    /// A diphthong.
    Diphthong,
    /// `sil` or `sp`.
    Silence,
}

/// Vowel height (open/close); consonants are `NotVowel`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Height {
    /// A high (close) vowel.
    High,
    /// A mid vowel.
    Mid,
    /// A low (open) vowel.
    Low,
    /// Not a vowel.
    NotVowel,
}

/// The features of one phone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Features {
    /// Place of articulation.
    pub place: Place,
    /// Manner of articulation.
    pub manner: Manner,
    /// Vowel height (`NotVowel` for consonants).
    pub height: Height,
    /// Whether the vocal folds vibrate.
    pub voiced: bool,
    /// Lip rounding (rounded vowels, w, and the lip-protruded postalveolars).
    pub rounded: bool,
}

impl Phone {
    /// Position of the phone in `Phone::ALL`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Parses a phone name, ignoring case and an ARPAbet stress digit (`AA1` → `aa`).
    pub fn parse(s: &str) -> Option<Phone> {
        let t = s.trim();
        let t = t.trim_end_matches(|c: char| c.is_ascii_digit());
        let lower = t.to_ascii_lowercase();
        Phone::ALL.iter().copied().find(|p| p.name() == lower)
    }

    /// `sil` or `sp`.
    pub fn is_silence(self) -> bool {
        matches!(self, Phone::Sil | Phone::Sp)
    }

    /// Whether it is a vowel or a diphthong.
    pub fn is_vowel(self) -> bool {
        matches!(self.features().manner, Manner::Vowel | Manner::Diphthong)
    }

    /// The articulatory features of the phone.
    pub fn features(self) -> Features {
        use Height::*;
        use Manner::*;
        use Phone::*;
        use Place::*;
        let f = |place, manner, height, voiced, rounded| Features {
            place,
            manner,
            height,
            voiced,
            rounded,
        };
        match self {
            Aa => f(Back, Vowel, Low, true, false),
            Ae => f(Front, Vowel, Low, true, false),
            Ah => f(Central, Vowel, Mid, true, false),
            Ao => f(Back, Vowel, Mid, true, true),
            Aw => f(Central, Diphthong, Low, true, true),
            Ay => f(Central, Diphthong, Low, true, false),
            Eh => f(Front, Vowel, Mid, true, false),
            Er => f(Central, Vowel, Mid, true, true),
            Ey => f(Front, Diphthong, Mid, true, false),
            Ih => f(Front, Vowel, High, true, false),
            Iy => f(Front, Vowel, High, true, false),
            Ow => f(Back, Diphthong, Mid, true, true),
            Oy => f(Back, Diphthong, Mid, true, true),
            Uh => f(Back, Vowel, High, true, true),
            Uw => f(Back, Vowel, High, true, true),
            P => f(Bilabial, Stop, NotVowel, false, false),
            B => f(Bilabial, Stop, NotVowel, true, false),
            M => f(Bilabial, Nasal, NotVowel, true, false),
            F => f(Labiodental, Fricative, NotVowel, false, false),
            V => f(Labiodental, Fricative, NotVowel, true, false),
            Th => f(Dental, Fricative, NotVowel, false, false),
            Dh => f(Dental, Fricative, NotVowel, true, false),
            T => f(Alveolar, Stop, NotVowel, false, false),
            D => f(Alveolar, Stop, NotVowel, true, false),
            N => f(Alveolar, Nasal, NotVowel, true, false),
            S => f(Alveolar, Fricative, NotVowel, false, false),
            Z => f(Alveolar, Fricative, NotVowel, true, false),
            L => f(Alveolar, Liquid, NotVowel, true, false),
            R => f(Postalveolar, Liquid, NotVowel, true, true),
            Sh => f(Postalveolar, Fricative, NotVowel, false, true),
            Zh => f(Postalveolar, Fricative, NotVowel, true, true),
            Ch => f(Postalveolar, Affricate, NotVowel, false, true),
            Jh => f(Postalveolar, Affricate, NotVowel, true, true),
            Y => f(Palatal, Glide, NotVowel, true, false),
            W => f(Bilabial, Glide, NotVowel, true, true),
            K => f(Velar, Stop, NotVowel, false, false),
            G => f(Velar, Stop, NotVowel, true, false),
            Ng => f(Velar, Nasal, NotVowel, true, false),
            Hh => f(Glottal, Fricative, NotVowel, false, false),
            Sil | Sp => f(Place::None, Silence, NotVowel, false, false),
        }
    }
}

impl fmt::Display for Phone {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The error of `str::parse::<Phone>()`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown phone {0:?} (expected ARPAbet as in the CMU dictionary, or sil/sp)")]
pub struct UnknownPhone(pub String);

impl FromStr for Phone {
    type Err = UnknownPhone;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Phone::parse(s).ok_or_else(|| UnknownPhone(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_strips_stress_and_case() {
        assert_eq!(Phone::parse("AA1"), Some(Phone::Aa));
        assert_eq!(Phone::parse("zh"), Some(Phone::Zh));
        assert_eq!(Phone::parse("SIL"), Some(Phone::Sil));
        assert_eq!(Phone::parse("xx"), None);
    }

    #[test]
    fn index_matches_position_in_all() {
        for (i, p) in Phone::ALL.iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(Phone::parse(p.name()), Some(*p));
        }
        assert_eq!(Phone::ALL.len(), 41);
    }
}
