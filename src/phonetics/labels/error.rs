//! The one error type of label reading and writing.

/// Errors reading or writing label files; each names the file and, where there is one, the line.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    #[error("{path}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Syntax {
        path: String,
        line: usize,
        message: String,
    },
    #[error("{path}:{line}: unknown label {label:?} (expected ARPAbet as in the CMU dictionary, optionally with stress, or sil/sp/empty; pass a mapping file with --map to read other symbols)")]
    UnknownLabel {
        path: String,
        line: usize,
        label: String,
    },
    #[error("{path}:{line}: symbol {label:?} is not in the mapping table {mapping}")]
    NotInMapping {
        path: String,
        line: usize,
        label: String,
        mapping: String,
    },
    #[error("{path}:{line}: segment {label:?} ends at {end_s} s, before its start {start_s} s")]
    Reversed {
        path: String,
        line: usize,
        label: String,
        start_s: f64,
        end_s: f64,
    },
    #[error("{path}:{line}: segment {label:?} starts at {start_s} s, before the previous segment ends at {prev_end_s} s (segments must be sorted and must not overlap)")]
    Overlap {
        path: String,
        line: usize,
        label: String,
        start_s: f64,
        prev_end_s: f64,
    },
    #[error("{path}: no tier named {tier:?} (tiers: {available})")]
    NoTier {
        path: String,
        tier: String,
        available: String,
    },
    #[error("{path}: no segments")]
    Empty { path: String },
    #[error("{path}: unknown label file type (expected .lab, .mlf, .TextGrid, .csv or .json)")]
    UnknownFormat { path: String },
    #[error("{path}: {message}")]
    Encoding { path: String, message: String },
}
