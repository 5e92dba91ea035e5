//! A words-only tier made into phones: each word said as the lexicon says it (its first
//! pronunciation, letter-to-sound for others), its interval shared among its phones in
//! proportion to their usual durations; empty intervals are pauses.

use super::error::LabelError;
use super::segments::TIME_TOLERANCE_S;
use crate::phonetics::duration::default_duration_s;
use crate::phonetics::{Alignment, Frontend, Phone, Segment, WordSpan};

/// One word interval of a tier: its text, times and the line it is on.
pub(crate) struct WordInterval {
    pub text: String,
    pub start_s: f64,
    pub end_s: f64,
    pub line: usize,
}

/// The phones of `words` (in order, tiling their tier), with their word spans.
pub(crate) fn expand_words(
    words: &[WordInterval],
    fe: &Frontend,
    path: &str,
) -> Result<Alignment, LabelError> {
    let mut segments: Vec<Segment> = Vec::new();
    let mut spans = Vec::new();
    let mut prev_end: Option<f64> = None;
    for w in words {
        // Words must follow one another (found by fuzzing: an overlapping word was taken).
        if let Some(pe) = prev_end {
            if w.start_s < pe - TIME_TOLERANCE_S {
                return Err(LabelError::Overlap {
                    path: path.into(),
                    line: w.line,
                    label: w.text.clone(),
                    start_s: w.start_s,
                    prev_end_s: pe,
                });
            }
            if w.start_s > pe + TIME_TOLERANCE_S && w.end_s > w.start_s {
                // A gap between words is a pause.
                match segments.last_mut() {
                    Some(s) if s.phone == Phone::Sil => s.end_s = w.start_s,
                    _ => segments.push(Segment {
                        phone: Phone::Sil,
                        start_s: pe,
                        end_s: w.start_s,
                    }),
                }
            }
        }
        prev_end = Some(prev_end.map_or(w.end_s, |pe: f64| pe.max(w.end_s)));
        if w.end_s <= w.start_s {
            continue;
        }
        let text = w.text.trim();
        if text.is_empty() || matches!(text.to_ascii_lowercase().as_str(), "sil" | "sp" | "<sil>") {
            match segments.last_mut() {
                Some(s) if s.phone == Phone::Sil => s.end_s = w.end_s,
                _ => segments.push(Segment {
                    phone: Phone::Sil,
                    start_s: w.start_s,
                    end_s: w.end_s,
                }),
            }
            continue;
        }
        let mut phones: Vec<Phone> = Vec::new();
        for token in text.split_whitespace() {
            match fe.word_pron(token) {
                Some((p, _)) => phones.extend(p.phones.iter().filter(|p| !p.is_silence())),
                None => {
                    return Err(LabelError::Syntax {
                        path: path.into(),
                        line: w.line,
                        message: format!(
                            "word {token:?} has no pronunciation (no letters or digits); label its phones, or add it with --lexicon"
                        ),
                    })
                }
            }
        }
        if phones.is_empty() {
            return Err(LabelError::Syntax {
                path: path.into(),
                line: w.line,
                message: format!("word {text:?} has no pronunciation"),
            });
        }
        let total: f64 = phones.iter().map(|&p| default_duration_s(p)).sum();
        let first = segments.len();
        let mut t = w.start_s;
        for (i, &p) in phones.iter().enumerate() {
            let end = if i + 1 == phones.len() {
                w.end_s
            } else {
                t + (w.end_s - w.start_s) * default_duration_s(p) / total
            };
            segments.push(Segment {
                phone: p,
                start_s: t,
                end_s: end,
            });
            t = end;
        }
        spans.push(WordSpan {
            text: text.to_lowercase(),
            first_segment: first,
            end_segment: segments.len(),
        });
    }
    let mut a = Alignment::new(segments);
    a.words = spans;
    Ok(a)
}
