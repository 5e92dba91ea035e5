//! Phonetics: the phone set, the lexicon, letter-to-sound, alignment files (HTK `.lab`/`.mlf`,
//! Praat TextGrid, CSV/JSON) and duration models.

mod alignment;
pub mod htk;
pub mod lexicon;
mod phone;

pub use alignment::{Alignment, AlignmentError, Segment, WordSpan};
pub use lexicon::{Lexicon, Pron};
pub use phone::{Features, Height, Manner, Phone, Place, UnknownPhone};
