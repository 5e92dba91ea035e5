//! Hearing: the audio front end (WAV or any file ffmpeg reads, resampled; Sphinx MFCCs), the
//! shipped CMU Sphinx US-English acoustic model and its file readers, and forced alignment of
//! a transcript to speech by Viterbi search over a graph of triphone HMMs.
//!
//! Sits above `phonetics` (phones, lexicon, letter-to-sound) and `media` (audio files), and
//! below everything that animates or builds corpora from sound.

pub mod acoustic;
pub mod adapt;
pub mod align;
pub mod audio;
pub mod features;
pub mod graph;
pub mod recognise;
pub mod sphinx;
pub mod viterbi;

pub use acoustic::AcousticModel;
pub use align::{AlignOptions, AlignResult, Aligner, PhoneScore};
pub use features::{Features, FrontEnd};
pub use graph::{PhoneGraph, WordChoice};
pub use viterbi::{SearchError, SearchOptions};

use crate::media::MediaError;

/// Errors of the speech stage; each names the file (and the time) it is about.
#[derive(Debug, thiserror::Error)]
pub enum SpeechError {
    #[error(transparent)]
    Media(#[from] MediaError),
    #[error("{path}: {message}")]
    Audio { path: String, message: String },
    #[error(transparent)]
    Model(#[from] sphinx::ModelFileError),
    #[error("{path}: {message}")]
    Adapted { path: String, message: String },
    #[error("no words to align in {text:?} (nothing with letters or digits)")]
    NoWords { text: String },
    #[error("{path} ({duration_s:.2} s): {source}")]
    Search {
        path: String,
        duration_s: f64,
        #[source]
        source: SearchError,
    },
}
