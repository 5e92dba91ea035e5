//! Reading and writing alignment files by extension (`.lab`, `.mlf`, `.TextGrid`, `.csv`,
//! `.json`), and turning the labels users meet (ARPAbet with stress, MFA's empty intervals,
//! IPA or SAMPA through a mapping table) into the project's phone set.

use super::{htk, textgrid, Alignment, Phone, Segment, WordSpan};
use std::collections::HashMap;
use std::path::Path;

/// Times closer than this (seconds) are the same instant: TextGrid and CSV times are decimal
/// text, so neighbours may differ in the last bits.
pub const TIME_TOLERANCE_S: f64 = 1e-6;

/// Errors reading or writing label files; each names the file and, where there is one, the line.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    #[error("{path}: {source}")]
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

/// How to read labels: which TextGrid tier, and an optional symbol mapping.
#[derive(Clone, Debug, Default)]
pub struct LabelOptions {
    /// TextGrid tier name (default: a tier called phones/phone/phons/phonemes/segments, else
    /// the first interval tier).
    pub tier: Option<String>,
    /// Symbol table for labels that are not ARPAbet (IPA, SAMPA, or corpus oddities).
    pub mapping: Option<PhoneMapping>,
}

/// A table from label symbols to one or more phones (a multi-phone entry splits its interval
/// evenly), loaded from a file of `SYMBOL PHONE [PHONE…]` lines, `#` comments (a `#` that
/// starts a word). The line
/// `@fallback arpabet` lets symbols absent from the table be read as ARPAbet.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneMapping {
    /// Name of the table in error messages (its path).
    pub name: String,
    pub table: HashMap<String, Vec<Phone>>,
    pub fallback_arpabet: bool,
}

/// The IPA table shipped in `lexicon/mappings/ipa.map`.
pub const IPA_MAP: &str = include_str!("../../lexicon/mappings/ipa.map");
/// The SAMPA/X-SAMPA table shipped in `lexicon/mappings/sampa.map`.
pub const SAMPA_MAP: &str = include_str!("../../lexicon/mappings/sampa.map");
/// ARPAbet plus merged clusters such as praatio's `PT` (`lexicon/mappings/arpabet-extra.map`).
pub const ARPABET_EXTRA_MAP: &str = include_str!("../../lexicon/mappings/arpabet-extra.map");

impl PhoneMapping {
    /// Parses mapping text; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<PhoneMapping, LabelError> {
        let mut m = PhoneMapping {
            name: name.to_string(),
            table: HashMap::new(),
            fallback_arpabet: false,
        };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = match raw.find('#') {
                Some(0) => "",
                Some(k) if raw[..k].ends_with(char::is_whitespace) => &raw[..k],
                _ => raw,
            }
            .trim();
            if line.is_empty() {
                continue;
            }
            if line.split_whitespace().next() == Some("@fallback") {
                if line.split_whitespace().collect::<Vec<_>>() == ["@fallback", "arpabet"] {
                    m.fallback_arpabet = true;
                    continue;
                }
                return Err(LabelError::Syntax {
                    path: name.into(),
                    line: i + 1,
                    message: format!("unknown directive {line:?} (expected `@fallback arpabet`)"),
                });
            }
            let mut parts = line.split_whitespace();
            let sym = parts.next().unwrap_or_default().to_string();
            let mut phones = Vec::new();
            for p in parts {
                phones.push(Phone::parse(p).ok_or_else(|| LabelError::Syntax {
                    path: name.into(),
                    line: i + 1,
                    message: format!(
                        "{p:?} is not a phone of the phone set (in the entry for {sym:?})"
                    ),
                })?);
            }
            if phones.is_empty() {
                return Err(LabelError::Syntax {
                    path: name.into(),
                    line: i + 1,
                    message: format!("expected `SYMBOL PHONE [PHONE…]`, found {raw:?}"),
                });
            }
            m.table.insert(sym, phones);
        }
        Ok(m)
    }

    /// Reads a mapping file.
    pub fn load(path: &Path) -> Result<PhoneMapping, LabelError> {
        let text = std::fs::read_to_string(path).map_err(|source| LabelError::Io {
            path: path.display().to_string(),
            source,
        })?;
        PhoneMapping::parse(&text, &path.display().to_string())
    }

    /// The shipped IPA table.
    pub fn ipa() -> PhoneMapping {
        PhoneMapping::parse(IPA_MAP, "lexicon/mappings/ipa.map").expect("shipped table parses")
    }

    /// The shipped SAMPA table.
    pub fn sampa() -> PhoneMapping {
        PhoneMapping::parse(SAMPA_MAP, "lexicon/mappings/sampa.map").expect("shipped table parses")
    }

    /// ARPAbet with the extra clusters of `lexicon/mappings/arpabet-extra.map`.
    pub fn arpabet_extra() -> PhoneMapping {
        PhoneMapping::parse(ARPABET_EXTRA_MAP, "lexicon/mappings/arpabet-extra.map")
            .expect("shipped table parses")
    }

    fn lookup(&self, label: &str) -> Option<&Vec<Phone>> {
        if let Some(p) = self.table.get(label) {
            return Some(p);
        }
        // Stress and length marks do not change the phone.
        let bare: String = label
            .chars()
            .filter(|c| {
                !matches!(
                    c,
                    'ˈ' | 'ˌ' | 'ː' | 'ˑ' | ':' | '"' | '%' | 'ʰ' | 'ʷ' | 'ʲ' | '\u{0300}'
                        ..='\u{036f}'
                )
            })
            .collect();
        self.table.get(&bare)
    }
}

/// Labels that mean silence in the formats users bring: MFA's empty intervals and `sil`/`sp`/
/// `spn` (spoken noise, no speech gesture for the face), TIMIT's `h#`/`pau`, `<sil>`.
fn silence_label(label: &str) -> Option<Phone> {
    match label.to_ascii_lowercase().as_str() {
        "" | "sil" | "silence" | "<sil>" | "sils" | "spn" | "pau" | "h#" | "#" | "<eps>" => {
            Some(Phone::Sil)
        }
        "sp" | "<sp>" => Some(Phone::Sp),
        _ => None,
    }
}

/// Maps one label to phones; `path`/`line` locate it for errors.
pub fn map_label(
    label: &str,
    mapping: Option<&PhoneMapping>,
    path: &str,
    line: usize,
) -> Result<Vec<Phone>, LabelError> {
    let label = label.trim();
    if let Some(m) = mapping {
        if let Some(p) = m.lookup(label) {
            return Ok(p.clone());
        }
    }
    if let Some(p) = silence_label(label) {
        return Ok(vec![p]);
    }
    match mapping {
        Some(m) if !m.fallback_arpabet => Err(LabelError::NotInMapping {
            path: path.into(),
            line,
            label: label.into(),
            mapping: m.name.clone(),
        }),
        _ => match super::lexicon::parse_arpabet(label.as_bytes()) {
            Some((p, _)) => Ok(vec![p]),
            None => Err(LabelError::UnknownLabel {
                path: path.into(),
                line,
                label: label.into(),
            }),
        },
    }
}

/// One interval as read from a file, before mapping and checking.
#[derive(Clone, Debug)]
pub struct RawSegment {
    pub label: String,
    pub start_s: f64,
    pub end_s: f64,
    /// Line of the file it came from (1-based).
    pub line: usize,
}

/// Builds an alignment from raw intervals: maps labels, drops zero-length intervals, refuses
/// reversed, unsorted or overlapping ones, fills gaps (and a gap from `origin_s`) with `sil`,
/// and merges neighbouring `sil`s.
pub fn build_alignment(
    raw: &[RawSegment],
    mapping: Option<&PhoneMapping>,
    path: &str,
    origin_s: Option<f64>,
) -> Result<Alignment, LabelError> {
    let mut segs: Vec<Segment> = Vec::with_capacity(raw.len());
    let mut prev_end = origin_s;
    for r in raw {
        if !(r.start_s.is_finite() && r.end_s.is_finite()) || r.end_s < r.start_s - TIME_TOLERANCE_S
        {
            return Err(LabelError::Reversed {
                path: path.into(),
                line: r.line,
                label: r.label.clone(),
                start_s: r.start_s,
                end_s: r.end_s,
            });
        }
        let mut start = r.start_s;
        if let Some(pe) = prev_end {
            if start < pe - TIME_TOLERANCE_S {
                return Err(LabelError::Overlap {
                    path: path.into(),
                    line: r.line,
                    label: r.label.clone(),
                    start_s: r.start_s,
                    prev_end_s: pe,
                });
            }
            if start > pe + TIME_TOLERANCE_S {
                push_merged(&mut segs, Phone::Sil, pe, start);
            } else {
                start = pe;
            }
        }
        let phones = map_label(&r.label, mapping, path, r.line)?;
        if r.end_s - start <= TIME_TOLERANCE_S {
            continue; // an empty interval carries no time
        }
        let n = phones.len() as f64;
        for (k, p) in phones.iter().enumerate() {
            let a = start + (r.end_s - start) * k as f64 / n;
            let b = if k + 1 == phones.len() {
                r.end_s
            } else {
                start + (r.end_s - start) * (k + 1) as f64 / n
            };
            push_merged(&mut segs, *p, a, b);
        }
        prev_end = Some(r.end_s);
    }
    if segs.is_empty() {
        return Err(LabelError::Empty { path: path.into() });
    }
    Ok(Alignment::new(segs))
}

fn push_merged(segs: &mut Vec<Segment>, phone: Phone, start_s: f64, end_s: f64) {
    if let Some(last) = segs.last_mut() {
        if phone == Phone::Sil && last.phone == Phone::Sil {
            last.end_s = end_s;
            return;
        }
    }
    segs.push(Segment {
        phone,
        start_s,
        end_s,
    });
}

/// Decodes label file bytes: UTF-8 (with or without BOM) or UTF-16 LE/BE (BOM, or guessed
/// from zero bytes as Praat writes it).
pub fn decode_text(bytes: &[u8], path: &str) -> Result<String, LabelError> {
    let utf16 = |le: bool, body: &[u8]| -> Result<String, LabelError> {
        if body.len() % 2 != 0 {
            return Err(LabelError::Encoding {
                path: path.into(),
                message: "UTF-16 text with an odd number of bytes".into(),
            });
        }
        let units: Vec<u16> = body
            .chunks_exact(2)
            .map(|c| {
                if le {
                    u16::from_le_bytes([c[0], c[1]])
                } else {
                    u16::from_be_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16(&units).map_err(|e| LabelError::Encoding {
            path: path.into(),
            message: format!("invalid UTF-16: {e}"),
        })
    };
    match bytes {
        [0xFF, 0xFE, rest @ ..] => utf16(true, rest),
        [0xFE, 0xFF, rest @ ..] => utf16(false, rest),
        [0xEF, 0xBB, 0xBF, rest @ ..] => utf8(rest, path),
        [a, 0, ..] if *a != 0 => utf16(true, bytes),
        [0, b, ..] if *b != 0 => utf16(false, bytes),
        _ => utf8(bytes, path),
    }
}

fn utf8(bytes: &[u8], path: &str) -> Result<String, LabelError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        let line = 1 + bytes[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        LabelError::Encoding {
            path: format!("{path}:{line}"),
            message: "not valid UTF-8 (nor UTF-16 with a byte-order mark)".into(),
        }
    })
}

/// The label formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelFormat {
    Lab,
    Mlf,
    TextGrid,
    Csv,
    Json,
}

impl LabelFormat {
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
                LabelFormat::Csv => parse_csv(&text, name, m),
                _ => parse_json(&text, name, m),
            }
        }
    }
}

/// Writes an alignment in the format of `path`'s extension, atomically (`.mlf`: one entry named
/// after the file stem).
pub fn write_labels(path: &Path, a: &Alignment) -> Result<(), LabelError> {
    let text = match LabelFormat::of(path)? {
        LabelFormat::Lab => htk::to_lab_string(a),
        LabelFormat::Mlf => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "labels".into());
            htk::to_mlf_string(&[(stem, a.clone())])
        }
        LabelFormat::TextGrid => textgrid::to_textgrid_string(a),
        LabelFormat::Csv => to_csv_string(a),
        LabelFormat::Json => to_json_string(a),
    };
    crate::output::write_bytes_atomic(path, text.as_bytes()).map_err(|source| LabelError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// The alignment as CSV: a `start_s,end_s,phone` header, one row a segment.
pub fn to_csv_string(a: &Alignment) -> String {
    let mut out = String::from("start_s,end_s,phone\n");
    for s in &a.segments {
        out.push_str(&format!("{},{},{}\n", s.start_s, s.end_s, s.phone));
    }
    out
}

/// Parses the CSV form (`start_s,end_s,phone`, header optional, `;` or tab also accepted).
pub fn parse_csv(
    text: &str,
    path: &str,
    mapping: Option<&PhoneMapping>,
) -> Result<Alignment, LabelError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut raw = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split([',', ';', '\t']).map(str::trim).collect();
        if i == 0 && cols.first().is_some_and(|c| c.parse::<f64>().is_err()) {
            continue; // header
        }
        let num = |k: usize| -> Result<f64, LabelError> {
            cols.get(k)
                .and_then(|c| c.parse::<f64>().ok())
                .ok_or_else(|| LabelError::Syntax {
                    path: path.into(),
                    line: i + 1,
                    message: format!(
                        "expected `start_s,end_s,phone` with times in seconds, found {line:?}"
                    ),
                })
        };
        let (start_s, end_s) = (num(0)?, num(1)?);
        let label = cols
            .get(2)
            .copied()
            .unwrap_or("")
            .trim_matches('"')
            .to_string();
        raw.push(RawSegment {
            label,
            start_s,
            end_s,
            line: i + 1,
        });
    }
    build_alignment(&raw, mapping, path, None)
}

#[derive(serde::Serialize, serde::Deserialize)]
struct JsonSegment {
    phone: String,
    start_s: f64,
    end_s: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct JsonWord {
    text: String,
    first_segment: usize,
    end_segment: usize,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct JsonAlignment {
    segments: Vec<JsonSegment>,
    #[serde(default)]
    words: Vec<JsonWord>,
}

/// The alignment as JSON: `{"segments":[{"phone","start_s","end_s"}…],"words":[…]}`.
pub fn to_json_string(a: &Alignment) -> String {
    let j = JsonAlignment {
        segments: a
            .segments
            .iter()
            .map(|s| JsonSegment {
                phone: s.phone.name().into(),
                start_s: s.start_s,
                end_s: s.end_s,
            })
            .collect(),
        words: a
            .words
            .iter()
            .map(|w| JsonWord {
                text: w.text.clone(),
                first_segment: w.first_segment,
                end_segment: w.end_segment,
            })
            .collect(),
    };
    let mut s = serde_json::to_string_pretty(&j).expect("alignment serialises");
    s.push('\n');
    s
}

/// Parses the JSON form written by [`to_json_string`].
pub fn parse_json(
    text: &str,
    path: &str,
    mapping: Option<&PhoneMapping>,
) -> Result<Alignment, LabelError> {
    let j: JsonAlignment =
        serde_json::from_str(text.trim_start_matches('\u{feff}')).map_err(|e| {
            LabelError::Syntax {
                path: path.into(),
                line: e.line(),
                message: format!(
                    "{e} (expected {{\"segments\": [{{\"phone\", \"start_s\", \"end_s\"}}, …]}})"
                ),
            }
        })?;
    let raw: Vec<RawSegment> = j
        .segments
        .into_iter()
        .enumerate()
        .map(|(i, s)| RawSegment {
            label: s.phone,
            start_s: s.start_s,
            end_s: s.end_s,
            line: i + 1,
        })
        .collect();
    let mut a = build_alignment(&raw, mapping, path, None)?;
    if a.segments.len() == raw.len() {
        a.words = j
            .words
            .into_iter()
            .filter(|w| w.first_segment < w.end_segment && w.end_segment <= raw.len())
            .map(|w| WordSpan {
                text: w.text,
                first_segment: w.first_segment,
                end_segment: w.end_segment,
            })
            .collect();
    }
    Ok(a)
}

/// Word spans from word intervals `(text, start_s, end_s)`: each word covers the segments that
/// lie inside it; empty words and words covering no segment are skipped.
pub fn words_from_intervals(a: &Alignment, words: &[(String, f64, f64)]) -> Vec<WordSpan> {
    // A segment belongs to the word that contains its midpoint: hand-made tiers need not
    // share boundaries exactly.
    let mut out = Vec::new();
    for (text, ws, we) in words {
        if text.trim().is_empty() {
            continue;
        }
        let first = a.segments.partition_point(|s| s.mid_s() < *ws);
        let end = a.segments.partition_point(|s| s.mid_s() < *we);
        if first < end {
            out.push(WordSpan {
                text: text.trim().to_string(),
                first_segment: first,
                end_segment: end,
            });
        }
    }
    out
}
