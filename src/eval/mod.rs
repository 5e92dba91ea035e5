//! Evaluation: metrics, degradations, the equivalence test (web page + analysis), reports and
//! plots.
//!
//! - [`alignment`]: phone-boundary error of an alignment against a reference.
//! - [`cues`]: mouth cues against the shapes Rhubarb Lip Sync's rules give a reference alignment.
//! - [`metrics`]: PSNR, SSIM, region metrics, landmark error, aperture correlation.
//! - [`degrade`](mod@degrade): the paper's four ways of degrading a reference video on a 0–15 scale.
//! - [`observer`]: the objective observer, which picks the level a person would.
//! - [`perceptual`]: the equivalence test — plan, local web page, results file, analysis.
//! - [`plot`]: line plots with error bars to PNG or SVG, shared by every figure.
//! - [`resynth`]: a sentence re-rendered from a model truncated to each t.
//! - [`modes`]: Figure 4, modes needed for a variance fraction vs training images.
//! - [`quality`]: Figure 5, the observer's level vs modes, and the observer comparison.
//! - [`modes_grid`]: a picture of the first combined modes at ±2 s.d.
//! - [`synthesis`]: the trajectory generators against held-out sentences (`eval synthesis`).
//! - [`stream`](mod@stream): streaming MLPG against offline, per look-ahead (`eval stream`).
//! - [`codec`]: the codec's rate–quality table (`eval codec`).
//! - [`fit`]: fitting error from perturbed true landmarks (`eval fit`).
//! - [`reconstruction`]: held-out faces reproduced from their landmarks, per mode count
//!   (`eval reconstruction`).
//!
//! Every stage's evaluation lives here, so no lower stage imports `eval`.

pub mod alignment;
pub mod codec;
pub mod contact_sheet;
pub mod cues;
pub mod degrade;
pub mod dub;
pub mod fit;
pub mod metrics;
pub mod modes;
pub mod modes_grid;
pub mod observer;
pub mod perceptual;
pub mod plot;
pub mod quality;
pub mod reconstruction;
pub mod resynth;
pub mod stream;
pub mod synthesis;

pub use degrade::{degrade, Method};
pub use observer::{
    observer_consistency, observer_level, observer_results, Consistency, Metric, ObserverCurve,
    ObserverSentence,
};
pub use perceptual::analyse::{analyse, Analysis, ModelSummary};
pub use perceptual::plan::{write_plan, Plan, PlanVideo};
pub use perceptual::results::{append_result, read_results, write_results, ResultRow};
pub use perceptual::server::{serve, ApiReply, ApiRequest, PerceptualServer, RequestHandler};
pub use plot::{plot_lines, plot_lines_labelled, plot_lines_log_x, Series};

use std::path::PathBuf;

/// Everything that can go wrong while evaluating.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: PathBuf,
        /// The error underneath.
        #[source]
        cause: std::io::Error,
    },
    /// A file was read but its content is not what was expected.
    #[error("{path}: {message}")]
    Format {
        /// The file (or the name of the source) it is about.
        path: PathBuf,
        /// What is wrong, in words.
        message: String,
    },
    /// The caller asked for something impossible (empty video, bad level, …).
    #[error("{0}")]
    Invalid(String),
    /// An image could not be encoded or decoded.
    #[error("{path}: image: {message}")]
    Image {
        /// The file (or the name of the source) it is about.
        path: PathBuf,
        /// What is wrong, in words.
        message: String,
    },
    /// Plotting failed.
    #[error("{path}: plot: {message}")]
    Plot {
        /// The file (or the name of the source) it is about.
        path: PathBuf,
        /// What is wrong, in words.
        message: String,
    },
    /// The web server could not start or failed.
    #[error("server: {0}")]
    Server(String),
    /// A sentence of the corpus could not be loaded.
    #[error("sentence {sentence}")]
    Sentence {
        /// The sentence (its index or id).
        sentence: String,
        /// The error underneath.
        #[source]
        source: crate::corpus::CorpusError,
    },
    /// A PCA of the evaluation failed (`what` says which).
    #[error("{what}")]
    Pca {
        /// Which PCA.
        what: &'static str,
        /// The error underneath.
        #[source]
        source: crate::model::pca::PcaError,
    },
    /// Training the model an evaluation measures failed.
    #[error("training the model")]
    Training(#[source] crate::model::ModelError),
    /// A frame, video or image could not be read or written.
    #[error(transparent)]
    Media(#[from] crate::media::MediaError),
    /// The corpus could not be read.
    #[error(transparent)]
    Corpus(#[from] crate::corpus::CorpusError),
    /// The model could not be loaded or could not project a sentence.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The speech models failed.
    #[error(transparent)]
    Animate(#[from] crate::animate::AnimateError),
    /// Encoding or decoding a stream failed.
    #[error(transparent)]
    Codec(#[from] crate::codec::CodecError),
    /// Fitting failed.
    #[error(transparent)]
    Fit(#[from] crate::fit::FitError),
    /// Tracking one sentence's footage failed.
    #[error("sentence {sentence}: tracking its footage")]
    SentenceFit {
        /// The sentence's id.
        sentence: String,
        /// The error underneath.
        #[source]
        source: crate::fit::FitError,
    },
}

impl EvalError {
    pub(crate) fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> EvalError {
        EvalError::Io {
            path: path.into(),
            cause,
        }
    }

    pub(crate) fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> EvalError {
        EvalError::Format {
            path: path.into(),
            message: message.into(),
        }
    }
}
