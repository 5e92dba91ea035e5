//! Intervals as a format reads them ([`RawSegment`]) to an [`Alignment`]: labels mapped, empty
//! intervals dropped, gaps filled with `sil`, silences merged, order and overlap checked; and
//! word spans from word intervals.

use super::error::LabelError;
use super::mapping::map_label;
use super::mapping::PhoneMapping;
use crate::phonetics::duration::default_duration_s;
use crate::phonetics::{Alignment, Phone, Segment, WordSpan};

/// Times closer than this (seconds) are the same instant: TextGrid and CSV times are decimal
/// text, so neighbours may differ in the last bits.
pub const TIME_TOLERANCE_S: f64 = 1e-6;

pub use super::error::MAX_TIME_S;

/// `value` when it is a usable time (finite, within ±[`MAX_TIME_S`]), else
/// [`LabelError::BadTime`] naming `path`, `line` and `what` the time is.
pub fn check_time(value: f64, path: &str, line: usize, what: &str) -> Result<f64, LabelError> {
    if value.is_finite() && value.abs() <= MAX_TIME_S {
        Ok(value)
    } else {
        Err(LabelError::BadTime {
            path: path.into(),
            line,
            what: what.into(),
            value,
        })
    }
}

/// Checks every time of an alignment (before it is written, so no writer prints `inf` or a
/// saturated integer).
pub fn check_alignment_times(a: &Alignment, path: &str) -> Result<(), LabelError> {
    for (i, s) in a.segments.iter().enumerate() {
        check_time(s.start_s, path, i + 1, "the start of a segment")?;
        check_time(s.end_s, path, i + 1, "the end of a segment")?;
    }
    Ok(())
}

/// One interval as read from a file, before mapping and checking.
#[derive(Clone, Debug)]
pub struct RawSegment {
    /// The label as written.
    pub label: String,
    /// Start in seconds.
    pub start_s: f64,
    /// End in seconds.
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
    if let Some(o) = origin_s {
        check_time(
            o,
            path,
            raw.first().map_or(1, |r| r.line),
            "the start of the labels",
        )?;
    }
    let mut prev_end = origin_s;
    for r in raw {
        check_time(
            r.start_s,
            path,
            r.line,
            &format!("the start of {:?}", r.label),
        )?;
        check_time(r.end_s, path, r.line, &format!("the end of {:?}", r.label))?;
        if r.end_s < r.start_s - TIME_TOLERANCE_S {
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
            // An empty interval carries no time, but the gap before it is filled: the next
            // interval continues from here (found by fuzzing: it began at the old end).
            prev_end = Some(start.max(r.end_s));
            continue;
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

/// Intervals for labels that carry no times (a transcription): from time zero, each label
/// lasts the inherent durations of its phones ([`default_duration_s`]), every time rounded to
/// a grid of `units_per_s` (HTK's 10⁷). `labels` are `(line, label)`.
pub(crate) fn transcription(
    labels: &[(usize, String)],
    mapping: Option<&PhoneMapping>,
    path: &str,
    units_per_s: f64,
) -> Result<Vec<RawSegment>, LabelError> {
    let mut t = 0.0;
    let mut raw = Vec::with_capacity(labels.len());
    for (n, label) in labels {
        let phones = map_label(label, mapping, path, *n)?;
        let d: f64 = phones.iter().map(|p| default_duration_s(*p)).sum();
        let d = (d * units_per_s).round() / units_per_s;
        raw.push(RawSegment {
            label: label.clone(),
            start_s: t,
            end_s: t + d,
            line: *n,
        });
        t = ((t + d) * units_per_s).round() / units_per_s;
    }
    Ok(raw)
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
