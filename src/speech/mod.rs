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
pub mod band;
pub mod features;
pub mod graph;
pub mod recognise;
pub mod refine;
pub mod segment;
pub mod sphinx;
mod state_tree;
pub mod viterbi;
pub mod voicing;

pub use acoustic::AcousticModel;
pub use align::{AlignOptions, AlignResult, Aligner, PhoneScore};
pub use features::{Features, FrontEnd};
pub use graph::{PhoneGraph, WordChoice};
pub use viterbi::{SearchError, SearchOptions};

use crate::media::MediaError;

/// Errors of the speech stage; each names the file (and the time) it is about.
#[derive(Debug, thiserror::Error)]
pub enum SpeechError {
    /// Reading an audio file failed.
    #[error(transparent)]
    Media(#[from] MediaError),
    /// The audio cannot be used (rate, length, silence).
    #[error("{path}: {message}")]
    Audio {
        /// The audio file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// An acoustic-model file is wrong.
    #[error(transparent)]
    Model(#[from] sphinx::ModelFileError),
    /// A model file holding a talker's adapted acoustic model cannot be read.
    #[error(transparent)]
    File(#[from] crate::container::FileError),
    /// A talker's adapted acoustic model cannot be used.
    #[error("{path}: {message}")]
    Adapted {
        /// The model file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The text has nothing to say.
    #[error("no words to align in {text:?} (nothing with letters or digits)")]
    NoWords {
        /// The text given.
        text: String,
    },
    /// No alignment was found.
    #[error("{path} ({duration_s:.2} s): {source}")]
    Search {
        /// The audio.
        path: String,
        /// Its length.
        duration_s: f64,
        /// Why the search failed.
        #[source]
        source: SearchError,
    },
}
