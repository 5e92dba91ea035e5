//! Alignments as JSON: `{"segments": [{"phone", "start_s", "end_s"}…], "words": […]}`.

use super::error::LabelError;
use super::mapping::PhoneMapping;
use super::segments::{build_alignment, words_from_intervals, RawSegment};
use crate::phonetics::Alignment;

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
    // Words name the file's segments; building may merge silences, split a multi-phone label
    // or drop an empty interval, so they are placed again by their time span.
    let words: Vec<(String, f64, f64)> = j
        .words
        .into_iter()
        .filter(|w| w.first_segment < w.end_segment && w.end_segment <= raw.len())
        .map(|w| {
            let (s, e) = (raw[w.first_segment].start_s, raw[w.end_segment - 1].end_s);
            (w.text, s, e)
        })
        .collect();
    a.words = words_from_intervals(&a, &words);
    Ok(a)
}
