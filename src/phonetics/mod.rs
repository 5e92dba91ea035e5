//! Phonetics: the phone set, the lexicon, letter-to-sound, alignment files (`labels/`: HTK
//! `.lab`/`.mlf`, Praat TextGrid, CSV/JSON), the text front end and duration models.

mod alignment;
pub mod duration;
pub mod frontend;
pub mod g2p;
pub mod labels;
pub mod lexicon;
mod phone;
pub mod phone_lm;
pub mod viseme;

pub use alignment::{Alignment, AlignmentError, Segment, WordSpan};
pub use duration::DurationModel;
pub use frontend::{
    Explained, Frontend, FrontendError, PhoneContext, PronSource, UttWord, Utterance, WordPosition,
};
pub use g2p::G2p;
pub use labels::{
    htk, read_labels, textgrid, write_labels, LabelError, LabelFormat, LabelOptions, PhoneMapping,
};
pub use lexicon::{Lexicon, Pron};
pub use phone::{Features, Height, Manner, Phone, Place, UnknownPhone};
