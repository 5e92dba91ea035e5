//! HTK label files (`[start [end]] label [score] [aux…]`, times in 100 ns units) and master
//! label files (`#!MLF!#`, `"*/name.lab"` entries ending in `.`), as HTK's tools write them.
//!
//! Reading follows the HTK book: a missing start time is the previous end; untimed
//! (label-only) lines between timed ones share the gap evenly; a file without any times (a
//! transcription) gets each phone's default duration; labels may be quoted; scores and
//! auxiliary labels are ignored; only the first label level (before `///`) is read. Times with
//! a decimal point are taken as seconds (as wavesurfer writes `.lab` files).

use super::error::LabelError;
use super::mapping::PhoneMapping;
use super::segments::{build_alignment, transcription, RawSegment};
use crate::phonetics::Alignment;

/// HTK time units per second (100 ns).
pub(crate) const HTK_UNITS_PER_S: f64 = 1e7;

/// Converts seconds to HTK units, rounded to the nearest unit.
pub(crate) fn seconds_to_htk(t_s: f64) -> i64 {
    (t_s * HTK_UNITS_PER_S).round() as i64
}

/// The alignment as HTK `.lab` text, one `start end phone` line a segment.
pub fn to_lab_string(alignment: &Alignment) -> String {
    let mut out = String::new();
    for s in &alignment.segments {
        out.push_str(&format!(
            "{} {} {}\n",
            seconds_to_htk(s.start_s),
            seconds_to_htk(s.end_s),
            s.phone.name()
        ));
    }
    out
}

/// Alignments as one master label file, entries named `"*/NAME.lab"`.
pub fn to_mlf_string(entries: &[(String, Alignment)]) -> String {
    let mut out = String::from("#!MLF!#\n");
    for (name, a) in entries {
        out.push_str(&format!("\"*/{name}.lab\"\n"));
        out.push_str(&to_lab_string(a));
        out.push_str(".\n");
    }
    out
}

/// Parses `.lab` text with the default label reading (ARPAbet, sil/sp); `source` names it in
/// errors.
pub fn parse_lab(text: &str, source: &str) -> Result<Alignment, LabelError> {
    parse_lab_mapped(text, source, None)
}

/// Parses `.lab` text, mapping labels through `mapping` when given.
pub(crate) fn parse_lab_mapped(
    text: &str,
    source: &str,
    mapping: Option<&PhoneMapping>,
) -> Result<Alignment, LabelError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
    parse_lines(&lines, source, mapping)
}

/// Parses a master label file into `(name, alignment)` entries, `name` being the label file's
/// stem (`"*/s01.lab"` → `s01`).
pub fn parse_mlf(text: &str, source: &str) -> Result<Vec<(String, Alignment)>, LabelError> {
    parse_mlf_mapped(text, source, None)
}

/// Parses a master label file, mapping labels through `mapping` when given.
pub(crate) fn parse_mlf_mapped(
    text: &str,
    source: &str,
    mapping: Option<&PhoneMapping>,
) -> Result<Vec<(String, Alignment)>, LabelError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut it = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let syntax = |line: usize, message: String| LabelError::Syntax {
        path: source.into(),
        line,
        message,
    };
    match it.find(|(_, l)| !l.trim().is_empty()) {
        Some((_, l)) if l.trim() == "#!MLF!#" => {}
        Some((n, l)) => {
            return Err(syntax(
                n,
                format!("expected the header #!MLF!#, found {l:?}"),
            ))
        }
        None => {
            return Err(LabelError::Empty {
                path: source.into(),
            })
        }
    }
    let mut out = Vec::new();
    let mut current: Option<(usize, String, Vec<(usize, &str)>)> = None;
    for (n, l) in it {
        let t = l.trim();
        match &mut current {
            None => {
                if t.is_empty() {
                    continue;
                }
                if t.contains("->") || t.contains("=>") {
                    return Err(syntax(n, format!("MLF subdirectory references ({t:?}) are not supported; list the labels in the file")));
                }
                let name = t.trim_matches('"');
                if !(t.starts_with('"') && t.ends_with('"') && t.len() >= 2) {
                    return Err(syntax(
                        n,
                        format!(
                            "expected a quoted label file name such as \"*/name.lab\", found {t:?}"
                        ),
                    ));
                }
                let stem = name.rsplit(['/', '\\']).next().unwrap_or(name);
                let stem = stem.rsplit_once('.').map_or(stem, |(s, _)| s);
                current = Some((n, stem.to_string(), Vec::new()));
            }
            Some((_, name, lines)) => {
                if t == "." {
                    let a = parse_lines(lines, source, mapping)?;
                    out.push((std::mem::take(name), a));
                    current = None;
                } else {
                    lines.push((n, l));
                }
            }
        }
    }
    if let Some((n, name, _)) = current {
        return Err(syntax(
            n,
            format!("entry {name:?} has no terminating `.` line"),
        ));
    }
    Ok(out)
}

/// Splits one label line into fields, honouring `"…"`/`'…'` quotes and backslash escapes;
/// `Err(column)` (1-based, in characters) when a quote opened there is never closed.
fn fields(line: &str) -> Result<Vec<String>, usize> {
    let mut out = Vec::new();
    let mut chars = line.chars().peekable();
    while let Some(&c) = chars.peek() {
        if c.is_whitespace() {
            chars.next();
            continue;
        }
        let mut f = String::new();
        if c == '"' || c == '\'' {
            let column = line.chars().count() - chars.clone().count() + 1;
            chars.next();
            let mut closed = false;
            while let Some(d) = chars.next() {
                match d {
                    '\\' => {
                        if let Some(e) = chars.next() {
                            f.push(e);
                        }
                    }
                    _ if d == c => {
                        closed = true;
                        break;
                    }
                    _ => f.push(d),
                }
            }
            if !closed {
                return Err(column);
            }
        } else {
            while let Some(&d) = chars.peek() {
                if d.is_whitespace() {
                    break;
                }
                f.push(d);
                chars.next();
            }
        }
        out.push(f);
    }
    Ok(out)
}

fn parse_time(s: &str) -> Option<f64> {
    if s.contains(['.', 'e', 'E']) {
        s.parse::<f64>().ok().filter(|v| v.is_finite())
    } else {
        s.parse::<i64>().ok().map(|v| v as f64 / HTK_UNITS_PER_S)
    }
}

fn parse_lines(
    lines: &[(usize, &str)],
    source: &str,
    mapping: Option<&PhoneMapping>,
) -> Result<Alignment, LabelError> {
    // (line, label, start, end)
    let mut rows: Vec<(usize, String, Option<f64>, Option<f64>)> = Vec::new();
    for &(n, l) in lines {
        let t = l.trim();
        if t.is_empty() {
            continue;
        }
        if t == "///" {
            break; // later label levels are alternatives, not read
        }
        let f = fields(t).map_err(|column| LabelError::Syntax {
            path: source.into(),
            line: n,
            message: format!("the quote at column {column} is never closed"),
        })?;
        // A time field that reads as a number but not a finite one (`1e999`, `inf`).
        for x in f.iter().take(2) {
            if let Ok(v) = x.parse::<f64>() {
                if !v.is_finite() && x.bytes().any(|b| b.is_ascii_digit()) {
                    return Err(LabelError::BadTime {
                        path: source.into(),
                        line: n,
                        what: "a time".into(),
                        value: v,
                    });
                }
            }
        }
        let (start, end, label) = match (
            f.first().and_then(|x| parse_time(x)),
            f.get(1).and_then(|x| parse_time(x)),
        ) {
            (Some(a), Some(b)) if f.len() >= 3 => (Some(a), Some(b), f[2].clone()),
            (Some(a), _) if f.len() >= 2 && f[1].parse::<f64>().is_err() => {
                (Some(a), None, f[1].clone())
            }
            (Some(_), _) => {
                return Err(LabelError::Syntax {
                    path: source.into(),
                    line: n,
                    message: format!(
                        "expected `start end label` (times in 100 ns units), found {t:?}"
                    ),
                })
            }
            _ => (None, None, f[0].clone()),
        };
        rows.push((n, label, start, end));
    }
    if rows.is_empty() {
        return Err(LabelError::Empty {
            path: source.into(),
        });
    }
    let any_time = rows.iter().any(|r| r.2.is_some());
    if !any_time {
        // A transcription: default durations, from time zero, on HTK's time grid.
        let labels: Vec<(usize, String)> = rows.into_iter().map(|(n, l, _, _)| (n, l)).collect();
        let raw = transcription(&labels, mapping, source, HTK_UNITS_PER_S)?;
        return build_alignment(&raw, mapping, source, None);
    }
    // A missing start is the previous end; a missing end is the next start.
    for i in 0..rows.len() {
        if rows[i].2.is_none() && i > 0 {
            rows[i].2 = rows[i - 1].3;
        }
        if rows[i].3.is_none() {
            rows[i].3 = rows.get(i + 1).and_then(|r| r.2);
        }
    }
    // Untimed runs between timed rows share their gap evenly.
    let mut i = 0;
    while i < rows.len() {
        if rows[i].2.is_some() && rows[i].3.is_some() {
            i += 1;
            continue;
        }
        let j = ((i + 1)..rows.len())
            .find(|&k| rows[k].2.is_some())
            .unwrap_or(rows.len());
        let before = if i > 0 { rows[i - 1].3 } else { None };
        let after = rows.get(j).and_then(|r| r.2);
        let (Some(a), Some(b)) = (rows[i].2.or(before), after) else {
            return Err(LabelError::Syntax {
                path: source.into(),
                line: rows[i].0,
                message: "label without times and no timed neighbour to place it by (give times on all lines or on none)".into(),
            });
        };
        let m = (j - i).max(1) as f64;
        for (k, r) in rows[i..j].iter_mut().enumerate() {
            r.2 = Some(a + (b - a) * k as f64 / m);
            r.3 = Some(a + (b - a) * (k + 1) as f64 / m);
        }
        i = j;
    }
    let raw: Vec<RawSegment> = rows
        .into_iter()
        .map(|(line, label, s, e)| RawSegment {
            label,
            start_s: s.unwrap_or(0.0),
            end_s: e.unwrap_or(0.0),
            line,
        })
        .collect();
    build_alignment(&raw, mapping, source, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::Phone;

    #[test]
    fn quoted_fields_keep_spaces_and_escapes() {
        assert_eq!(
            fields(r#"0 10 "s p" 1.5"#).unwrap(),
            vec!["0", "10", "s p", "1.5"]
        );
        assert_eq!(fields(r"0 10 'a\'b'").unwrap(), vec!["0", "10", "a'b"]);
        assert_eq!(fields(r#"0 10 "s p"#), Err(6));
    }

    #[test]
    fn start_only_lines_end_where_the_next_starts() {
        let a = parse_lab("0 sil\n1000000 b\n2000000 3000000 sil\n", "t.lab").unwrap();
        assert_eq!(a.phones(), vec![Phone::Sil, Phone::B, Phone::Sil]);
        assert!((a.segments[1].end_s - 0.2).abs() < 1e-12);
    }
}
