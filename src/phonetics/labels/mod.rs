//! Alignment files: reading and writing by extension (`.lab`/`.rec` and `.mlf` in [`htk`],
//! `.TextGrid` in [`textgrid`], `.csv` in [`csv`], `.json` in [`json`]). Every format reads
//! its intervals and leaves the rest to the files below it: [`segments`] turns intervals into
//! an alignment, [`mapping`] turns labels into phones, [`text`] decodes the bytes, `error`
//! says what went wrong. A format never uses this dispatch or another format.

pub mod csv;
mod error;
pub mod htk;
pub mod json;
pub mod mapping;
pub mod segments;
pub mod text;
pub mod textgrid;
mod words;

pub use csv::{parse_csv, to_csv_string};
pub use error::LabelError;
pub use json::{parse_json, to_json_string};
pub use mapping::{map_label, LabelOptions, PhoneMapping, ARPABET_EXTRA_MAP, IPA_MAP, SAMPA_MAP};
pub use segments::{
    build_alignment, check_alignment_times, check_time, words_from_intervals, RawSegment,
    MAX_TIME_S, TIME_TOLERANCE_S,
};
pub use text::decode_text;

use crate::phonetics::Alignment;
use std::path::Path;

/// The label formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelFormat {
    /// HTK `.lab` (and `.rec`).
    Lab,
    /// HTK master label file `.mlf`.
    Mlf,
    /// Praat `.TextGrid`, long or short format.
    TextGrid,
    /// `start_s,end_s,phone` rows.
    Csv,
    /// `{"segments": […], "words": […]}`.
    Json,
}

impl LabelFormat {
    /// The format named `name` (case-insensitive): `lab`, `mlf`, `textgrid`, `csv` or
    /// `json`, as the extensions are.
    pub fn from_name(name: &str) -> Option<LabelFormat> {
        Some(match name.to_ascii_lowercase().as_str() {
            "lab" => LabelFormat::Lab,
            "mlf" => LabelFormat::Mlf,
            "textgrid" => LabelFormat::TextGrid,
            "csv" => LabelFormat::Csv,
            "json" => LabelFormat::Json,
            _ => return None,
        })
    }

    /// The format of `path` by its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<LabelFormat, LabelError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "lab" | "rec" => LabelFormat::Lab,
            "mlf" => LabelFormat::Mlf,
            "textgrid" => LabelFormat::TextGrid,
            "csv" => LabelFormat::Csv,
            "json" => LabelFormat::Json,
            _ => {
                return Err(LabelError::UnknownFormat {
                    path: path.display().to_string(),
                })
            }
        })
    }
}

/// Reads an alignment from a label file, the format chosen by extension (`.mlf`: its first
/// entry).
pub fn read_labels(path: &Path, opts: &LabelOptions) -> Result<Alignment, LabelError> {
    let format = LabelFormat::of(path)?;
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| LabelError::Io {
        path: name.clone(),
        source,
    })?;
    parse_labels(&bytes, format, &name, opts)
}

/// The words tier of a TextGrid at `path` that [`read_labels`] makes into phones through the
/// lexicon (it has no phone tier): those phones' times are estimates, each word's interval
/// shared among its phones by their usual durations. `None` for any other file.
pub fn words_only_tier(path: &Path, opts: &LabelOptions) -> Option<String> {
    if LabelFormat::of(path).ok()? != LabelFormat::TextGrid {
        return None;
    }
    textgrid::words_only_tier(&std::fs::read(path).ok()?, opts)
}

/// Parses label file bytes of a known format; `name` names the source in errors.
pub fn parse_labels(
    bytes: &[u8],
    format: LabelFormat,
    name: &str,
    opts: &LabelOptions,
) -> Result<Alignment, LabelError> {
    let m = opts.mapping.as_ref();
    match format {
        LabelFormat::TextGrid => textgrid::parse(bytes, name, opts),
        _ => {
            let text = decode_text(bytes, name)?;
            match format {
                LabelFormat::Lab => htk::parse_lab_mapped(&text, name, m),
                LabelFormat::Mlf => htk::parse_mlf_mapped(&text, name, m)?
                    .into_iter()
                    .next()
                    .map(|(_, a)| a)
                    .ok_or_else(|| LabelError::Empty { path: name.into() }),
                LabelFormat::Csv => csv::parse_csv(&text, name, m),
                _ => json::parse_json(&text, name, m),
            }
        }
    }
}

/// Reads every entry of a label file as `(name, alignment)`: a `.mlf` gives all its entries,
/// any other format one entry named after the file stem.
pub fn read_label_entries(
    path: &Path,
    opts: &LabelOptions,
) -> Result<Vec<(String, Alignment)>, LabelError> {
    let format = LabelFormat::of(path)?;
    let name = path.display().to_string();
    if format != LabelFormat::Mlf {
        return Ok(vec![(file_stem(path), read_labels(path, opts)?)]);
    }
    let bytes = std::fs::read(path).map_err(|source| LabelError::Io {
        path: name.clone(),
        source,
    })?;
    let text = decode_text(&bytes, &name)?;
    let entries = htk::parse_mlf_mapped(&text, &name, opts.mapping.as_ref())?;
    if entries.is_empty() {
        return Err(LabelError::Empty { path: name });
    }
    Ok(entries)
}

/// Writes entries read by [`read_label_entries`] in the format of `path`'s extension: a `.mlf`
/// holds them all; any other format takes exactly one, and several are refused
/// ([`LabelError::ManyEntries`]) rather than all but the first dropped. `source` names the
/// file they came from.
pub fn write_label_entries(
    path: &Path,
    entries: &[(String, Alignment)],
    source: &str,
) -> Result<(), LabelError> {
    let format = LabelFormat::of(path)?;
    match (format, entries) {
        (_, []) => Err(LabelError::Empty {
            path: source.into(),
        }),
        (LabelFormat::Mlf, _) if entries.len() > 1 => {
            for (_, a) in entries {
                check_alignment_times(a, &path.display().to_string())?;
            }
            crate::output::write_bytes_atomic(path, htk::to_mlf_string(entries).as_bytes()).map_err(
                |source| LabelError::Io {
                    path: path.display().to_string(),
                    source,
                },
            )
        }
        (_, [(_, a)]) => write_labels(path, a),
        _ => {
            let mut names: Vec<&str> = entries.iter().take(3).map(|(n, _)| n.as_str()).collect();
            if entries.len() > 3 {
                names.push("…");
            }
            Err(LabelError::ManyEntries {
                path: source.into(),
                count: entries.len(),
                names: names.join(", "),
                format: path
                    .extension()
                    .map(|e| e.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            })
        }
    }
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "labels".into())
}

/// Writes an alignment in the format of `path`'s extension, atomically (`.mlf`: one entry named
/// after the file stem).
pub fn write_labels(path: &Path, a: &Alignment) -> Result<(), LabelError> {
    write_labels_as(path, a, LabelFormat::of(path)?)
}

/// The text of an alignment in `format` (`name` in messages, and the `.mlf` entry's name:
/// its file stem), its times checked first.
pub fn labels_text(a: &Alignment, format: LabelFormat, name: &Path) -> Result<String, LabelError> {
    check_alignment_times(a, &name.display().to_string())?;
    Ok(match format {
        LabelFormat::Lab => htk::to_lab_string(a),
        LabelFormat::Mlf => htk::to_mlf_string(&[(file_stem(name), a.clone())]),
        LabelFormat::TextGrid => textgrid::to_textgrid_string(a),
        LabelFormat::Csv => csv::to_csv_string(a),
        LabelFormat::Json => json::to_json_string(a),
    })
}

/// [`write_labels`] in `format`, whatever the extension.
pub fn write_labels_as(path: &Path, a: &Alignment, format: LabelFormat) -> Result<(), LabelError> {
    let text = labels_text(a, format, path)?;
    crate::output::write_bytes_atomic(path, text.as_bytes()).map_err(|source| LabelError::Io {
        path: path.display().to_string(),
        source,
    })
}
