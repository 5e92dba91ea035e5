//! Alignments as CSV: `start_s,end_s,phone`.

use super::error::LabelError;
use super::mapping::PhoneMapping;
use super::segments::{build_alignment, RawSegment};
use crate::phonetics::Alignment;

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
        // A row without its phone column is an error: an empty label would read as silence.
        // (An explicitly empty field, `0,1,` or `0,1,""`, is a silence as in the other formats.)
        let Some(label) = cols.get(2) else {
            return Err(LabelError::Syntax {
                path: path.into(),
                line: i + 1,
                message: "expected `start_s,end_s,phone`, but the row has no phone column".into(),
            });
        };
        let label = label.trim_matches('"').to_string();
        raw.push(RawSegment {
            label,
            start_s,
            end_s,
            line: i + 1,
        });
    }
    build_alignment(&raw, mapping, path, None)
}
