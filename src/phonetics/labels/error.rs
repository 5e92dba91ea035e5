//! The one error type of label reading and writing, and the bound on the times it checks.

/// The largest time (seconds, either side of zero) a label file may hold: a day. Longer
/// would be no recording, and animating it would ask for more frames than memory holds.
pub const MAX_TIME_S: f64 = 86_400.0;

/// Errors reading or writing label files; each names the file and, where there is one, the line.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    /// The file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// A line does not follow the format (the text says what was expected).
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// What is wrong, in words.
        message: String,
    },
    /// A label is neither in the mapping (when there is one), nor ARPAbet, nor a silence label.
    #[error("{path}:{line}: unknown label {label:?} (expected ARPAbet as in the CMU dictionary, optionally with stress, or sil/sp/empty; for IPA or SAMPA labels pass --map ipa or --map sampa, for other symbols a mapping file with --map FILE)")]
    UnknownLabel {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// The label as written in the file.
        label: String,
    },
    /// A label is not in the mapping table (which has no ARPAbet fallback).
    #[error("{path}:{line}: symbol {label:?} is not in the mapping table {mapping}")]
    NotInMapping {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// The label as written in the file.
        label: String,
        /// The mapping table's name (its path).
        mapping: String,
    },
    /// A segment ends before it starts (or a time is not finite).
    #[error("{path}:{line}: segment {label:?} ends at {end_s} s, before its start {start_s} s")]
    Reversed {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// The label as written in the file.
        label: String,
        /// Start time in seconds.
        start_s: f64,
        /// End time in seconds.
        end_s: f64,
    },
    /// A time is not finite, or further from zero than [`MAX_TIME_S`] (a day): no recording
    /// is that long, and such a time would ask later stages for an impossible number of
    /// frames.
    #[error("{path}:{line}: {what} {value} s is not a usable time (times must be finite and within ±{MAX_TIME_S} s)")]
    BadTime {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1 (a JSON file: the segment, counted from 1).
        line: usize,
        /// Which time it is, in words (`"the end"`, `"the tier's xmax"`).
        what: String,
        /// The time as read.
        value: f64,
    },
    /// A segment starts before the previous one ends.
    #[error("{path}:{line}: segment {label:?} starts at {start_s} s, before the previous segment ends at {prev_end_s} s (segments must be sorted and must not overlap)")]
    Overlap {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// The label as written in the file.
        label: String,
        /// Start time in seconds.
        start_s: f64,
        /// End of the previous segment in seconds.
        prev_end_s: f64,
    },
    /// A TextGrid has no tier of the name asked for (or no interval tier).
    #[error(
        "{path}: no interval tier{} (tiers: {available})",
        if tier.is_empty() { String::new() } else { format!(" named {tier:?}") }
    )]
    NoTier {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The tier asked for (empty: none was, and the file has no interval tier).
        tier: String,
        /// The tiers the file has.
        available: String,
    },
    /// The file has no segments.
    #[error("{path}: no segments")]
    Empty {
        /// The file (or the name of the source) it is about.
        path: String,
    },
    /// A master label file holds several entries, and the output format holds one.
    #[error("{path} holds {count} entries ({names}); a .{format} file holds one: convert to .mlf to keep them all, or split the file")]
    ManyEntries {
        /// The master label file.
        path: String,
        /// How many entries it holds.
        count: usize,
        /// The first few entry names.
        names: String,
        /// The output's extension.
        format: String,
    },
    /// The file's extension is not a label format.
    #[error("{path}: unknown label file type (expected .lab, .mlf, .TextGrid, .csv or .json)")]
    UnknownFormat {
        /// The file (or the name of the source) it is about.
        path: String,
    },
    /// The bytes are neither UTF-8 nor UTF-16.
    #[error("{path}: {message}")]
    Encoding {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
}
