//! Praat TextGrids, long ("text") and short formats, UTF-8 or UTF-16.
//!
//! Both formats are read as Praat itself reads them: everything that is not a number, a
//! quoted string or a `<flag>` is commentary (`xmin =`, `item [1]:`), so the long format
//! reduces to the short one's sequence of values.

use super::error::LabelError;
use super::mapping::LabelOptions;
use super::segments::{
    build_alignment, check_time, words_from_intervals, RawSegment, TIME_TOLERANCE_S,
};
use super::text::decode_text;
use super::words::{expand_words, WordInterval};
use crate::phonetics::{Alignment, Phone, Segment};

/// One tier of a TextGrid: intervals `(text, xmin, xmax, line)`, or points for a TextTier.
#[derive(Clone, Debug, PartialEq)]
pub struct Tier {
    /// The tier's name.
    pub name: String,
    /// Whether it is an IntervalTier (else a TextTier of points).
    pub is_interval: bool,
    /// Start of the tier, seconds.
    pub xmin: f64,
    /// End of the tier, seconds.
    pub xmax: f64,
    /// Intervals `(text, xmin, xmax, line)`; a point has xmin = xmax.
    pub items: Vec<(String, f64, f64, usize)>,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Str(String),
    Flag(String),
}

fn tokenize(text: &str) -> Vec<(Tok, usize)> {
    let mut out = Vec::new();
    let mut line = 1;
    let mut it = text.chars().peekable();
    while let Some(c) = it.next() {
        match c {
            '\n' => line += 1,
            '"' => {
                let start_line = line;
                let mut s = String::new();
                loop {
                    match it.next() {
                        Some('"') if it.peek() == Some(&'"') => {
                            it.next();
                            s.push('"');
                        }
                        Some('"') | None => break,
                        Some(d) => {
                            if d == '\n' {
                                line += 1;
                            }
                            s.push(d)
                        }
                    }
                }
                out.push((Tok::Str(s), start_line));
            }
            '!' => {
                while it.peek().is_some_and(|&d| d != '\n') {
                    it.next();
                }
            }
            '[' => {
                while it.peek().is_some_and(|&d| d != ']' && d != '\n') {
                    it.next();
                }
            }
            '<' => {
                let mut s = String::new();
                while let Some(&d) = it.peek() {
                    it.next();
                    if d == '>' {
                        break;
                    }
                    s.push(d);
                }
                out.push((Tok::Flag(s), line));
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let mut s = String::from(c);
                while let Some(&d) = it.peek() {
                    if d.is_ascii_digit() || matches!(d, '.' | 'e' | 'E' | '-' | '+') {
                        s.push(d);
                        it.next();
                    } else {
                        break;
                    }
                }
                if let Ok(v) = s.parse::<f64>() {
                    out.push((Tok::Num(v), line));
                }
            }
            c if c.is_alphabetic() || c == '_' => {
                // An identifier (xmin, intervals, tiers?): commentary.
                while it
                    .peek()
                    .is_some_and(|&d| d.is_alphanumeric() || d == '_' || d == '?')
                {
                    it.next();
                }
            }
            _ => {}
        }
    }
    out
}

struct Cursor<'a> {
    toks: &'a [(Tok, usize)],
    pos: usize,
    path: &'a str,
}

impl Cursor<'_> {
    fn line(&self) -> usize {
        self.toks
            .get(self.pos)
            .or(self.toks.last())
            .map_or(1, |t| t.1)
    }
    fn err(&self, what: &str) -> LabelError {
        let found = match self.toks.get(self.pos) {
            Some((Tok::Num(v), _)) => format!("the number {v}"),
            Some((Tok::Str(s), _)) => format!("the text {s:?}"),
            Some((Tok::Flag(s), _)) => format!("<{s}>"),
            None => "the end of the file".into(),
        };
        LabelError::Syntax {
            path: self.path.into(),
            line: self.line(),
            message: format!("expected {what}, found {found} (not a Praat TextGrid?)"),
        }
    }
    fn num(&mut self, what: &str) -> Result<f64, LabelError> {
        match self.toks.get(self.pos) {
            Some((Tok::Num(v), _)) => {
                self.pos += 1;
                Ok(*v)
            }
            _ => Err(self.err(what)),
        }
    }
    /// A number that is a time (finite, within a day of zero: `check_time`).
    fn time(&mut self, what: &str) -> Result<f64, LabelError> {
        let line = self.line();
        let v = self.num(what)?;
        check_time(v, self.path, line, what)
    }
    fn count(&mut self, what: &str) -> Result<usize, LabelError> {
        let v = self.num(what)?;
        if v < 0.0 || v.fract() != 0.0 || v > 1e8 {
            self.pos -= 1;
            return Err(self.err(what));
        }
        Ok(v as usize)
    }
    fn string(&mut self, what: &str) -> Result<(String, usize), LabelError> {
        match self.toks.get(self.pos) {
            Some((Tok::Str(s), l)) => {
                self.pos += 1;
                Ok((s.clone(), *l))
            }
            _ => Err(self.err(what)),
        }
    }
}

/// Reads every tier of a TextGrid (bytes in UTF-8 or UTF-16); `path` names it in errors.
pub fn parse_tiers(bytes: &[u8], path: &str) -> Result<Vec<Tier>, LabelError> {
    let text = decode_text(bytes, path)?;
    let toks = tokenize(&text);
    let mut c = Cursor {
        toks: &toks,
        pos: 0,
        path,
    };
    let (ft, _) = c.string("`File type = \"ooTextFile\"`")?;
    if ft != "ooTextFile" {
        c.pos -= 1;
        return Err(c.err("the file type \"ooTextFile\""));
    }
    let (class, _) = c.string("`Object class = \"TextGrid\"`")?;
    if class != "TextGrid" {
        c.pos -= 1;
        return Err(c.err("the object class \"TextGrid\""));
    }
    c.time("the TextGrid's xmin")?;
    c.time("the TextGrid's xmax")?;
    match c.toks.get(c.pos) {
        Some((Tok::Flag(f), _)) if f == "exists" => c.pos += 1,
        Some((Tok::Flag(_), _)) => return Ok(Vec::new()),
        _ => return Err(c.err("`tiers? <exists>`")),
    }
    let n = c.count("the number of tiers")?;
    // Room only for what the tokens left can hold (a tier takes at least five).
    let mut tiers = Vec::with_capacity(n.min(c.toks.len().saturating_sub(c.pos) / 5));
    for _ in 0..n {
        let (class, _) = c.string("a tier class (\"IntervalTier\" or \"TextTier\")")?;
        let is_interval = match class.as_str() {
            "IntervalTier" => true,
            "TextTier" => false,
            _ => {
                c.pos -= 1;
                return Err(c.err("a tier class (\"IntervalTier\" or \"TextTier\")"));
            }
        };
        let (name, _) = c.string("the tier name")?;
        let xmin = c.time("the tier's xmin")?;
        let xmax = c.time("the tier's xmax")?;
        let m = c.count("the number of intervals")?;
        // Room only for what the tokens left can hold (an item takes at least two).
        let mut items = Vec::with_capacity(m.min(c.toks.len().saturating_sub(c.pos) / 2));
        for _ in 0..m {
            if is_interval {
                let a = c.time("an interval's xmin")?;
                let b = c.time("an interval's xmax")?;
                let (t, l) = c.string("an interval's text")?;
                items.push((t, a, b, l));
            } else {
                let a = c.time("a point's time")?;
                let (t, l) = c.string("a point's mark")?;
                items.push((t, a, a, l));
            }
        }
        tiers.push(Tier {
            name,
            is_interval,
            xmin,
            xmax,
            items,
        });
    }
    Ok(tiers)
}

const PHONE_TIER_NAMES: &[&str] = &[
    "phones", "phone", "phons", "phonemes", "phoneme", "segments", "segment",
];
const WORD_TIER_NAMES: &[&str] = &["words", "word"];

/// Whether a tier name is one of `names`, also as MFA 1.x writes it per speaker
/// (`"speaker1 - phones"`).
fn tier_is(name: &str, names: &[&str]) -> bool {
    let n = name.trim().to_lowercase();
    let base = n.rsplit(" - ").next().unwrap_or(&n);
    names.contains(&base)
}

/// The words tier whose words [`parse`] says by the lexicon (no tier asked for, and no phone
/// tier), if any.
fn words_only<'a>(tiers: &'a [Tier], opts: &LabelOptions) -> Option<&'a Tier> {
    let mut intervals = tiers.iter().filter(|t| t.is_interval);
    if opts.tier.is_some()
        || intervals
            .clone()
            .any(|t| tier_is(&t.name, PHONE_TIER_NAMES))
    {
        return None;
    }
    intervals.find(|t| tier_is(&t.name, WORD_TIER_NAMES))
}

/// The name of the words tier of a TextGrid that has no phone tier, whose phones [`parse`]
/// times from the lexicon's usual durations within each word rather than reads; `None` for a
/// TextGrid with a phone tier (or that does not parse).
pub fn words_only_tier(bytes: &[u8], opts: &LabelOptions) -> Option<String> {
    words_only(&parse_tiers(bytes, "").ok()?, opts).map(|t| t.name.clone())
}

/// Reads the phone tier of a TextGrid into an alignment (tier by `opts.tier`, else one named
/// like `phones`, else the first interval tier), with word spans from a `words` tier; a
/// TextGrid with a `words` tier and no phone tier has its words said by the lexicon.
pub fn parse(bytes: &[u8], path: &str, opts: &LabelOptions) -> Result<Alignment, LabelError> {
    let tiers = parse_tiers(bytes, path)?;
    let intervals: Vec<&Tier> = tiers.iter().filter(|t| t.is_interval).collect();
    // Only words: say each one as the lexicon does.
    if let Some(w) = words_only(&tiers, opts) {
        let words: Vec<WordInterval> = w
            .items
            .iter()
            .map(|(text, a, b, line)| WordInterval {
                text: text.clone(),
                start_s: *a,
                end_s: *b,
                line: *line,
            })
            .collect();
        return expand_words(&words, crate::phonetics::Frontend::shared_builtin(), path);
    }
    let pick = match &opts.tier {
        Some(name) => intervals.iter().find(|t| &t.name == name).copied(),
        None => intervals
            .iter()
            .find(|t| tier_is(&t.name, PHONE_TIER_NAMES))
            .or(intervals.first())
            .copied(),
    };
    let Some(tier) = pick else {
        let available = tiers
            .iter()
            .map(|t| {
                if t.is_interval {
                    format!("{:?}", t.name)
                } else {
                    format!("{:?} (points, not intervals)", t.name)
                }
            })
            .collect::<Vec<_>>()
            .join(", ");
        return Err(LabelError::NoTier {
            path: path.into(),
            tier: opts.tier.clone().unwrap_or_default(),
            available: if available.is_empty() {
                "none".into()
            } else {
                available
            },
        });
    };
    let raw: Vec<RawSegment> = tier
        .items
        .iter()
        .map(|(t, a, b, l)| RawSegment {
            label: t.clone(),
            start_s: *a,
            end_s: *b,
            line: *l,
        })
        .collect();
    let mut a = build_alignment(&raw, opts.mapping.as_ref(), path, Some(tier.xmin))?;
    if tier.xmax > a.end_s() + TIME_TOLERANCE_S {
        let end = a.end_s();
        if let Some(last) = a.segments.last_mut().filter(|s| s.phone == Phone::Sil) {
            last.end_s = tier.xmax;
        } else {
            a.segments.push(Segment {
                phone: Phone::Sil,
                start_s: end,
                end_s: tier.xmax,
            });
        }
    }
    if let Some(w) = intervals
        .iter()
        .find(|t| !std::ptr::eq(**t, tier) && tier_is(&t.name, WORD_TIER_NAMES))
    {
        let words: Vec<(String, f64, f64)> = w
            .items
            .iter()
            .map(|(t, a, b, _)| (t.clone(), *a, *b))
            .collect();
        a.words = words_from_intervals(&a, &words);
    }
    Ok(a)
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// The alignment as a long-format TextGrid: a `phones` tier, and above it a `words` tier when
/// the alignment has word spans (gaps between words as empty intervals), as MFA writes them.
pub fn to_textgrid_string(a: &Alignment) -> String {
    let (x0, x1) = (a.start_s(), a.end_s());
    let mut tiers: Vec<(&str, Vec<(String, f64, f64)>)> = vec![(
        "phones",
        a.segments
            .iter()
            .map(|s| (s.phone.name().to_string(), s.start_s, s.end_s))
            .collect(),
    )];
    if !a.words.is_empty() {
        let mut w = Vec::new();
        let mut t = x0;
        for span in &a.words {
            let (ws, we) = (
                a.segments[span.first_segment].start_s,
                a.segments[span.end_segment - 1].end_s,
            );
            if ws > t {
                w.push((String::new(), t, ws));
            }
            w.push((span.text.clone(), ws, we));
            t = we;
        }
        if x1 > t {
            w.push((String::new(), t, x1));
        }
        // MFA's order: words above phones.
        tiers.insert(0, ("words", w));
    }
    let mut o = String::new();
    o.push_str("File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n");
    o.push_str(&format!(
        "xmin = {x0}\nxmax = {x1}\ntiers? <exists>\nsize = {}\nitem []:\n",
        tiers.len()
    ));
    for (i, (name, items)) in tiers.iter().enumerate() {
        o.push_str(&format!(
            "    item [{}]:\n        class = \"IntervalTier\"\n        name = {}\n        xmin = {x0}\n        xmax = {x1}\n        intervals: size = {}\n",
            i + 1,
            quote(name),
            items.len()
        ));
        for (k, (t, s, e)) in items.iter().enumerate() {
            o.push_str(&format!(
                "        intervals [{}]:\n            xmin = {s}\n            xmax = {e}\n            text = {}\n",
                k + 1,
                quote(t)
            ));
        }
    }
    o
}

/// The alignment as a short-format TextGrid (phones tier only).
pub fn to_short_textgrid_string(a: &Alignment) -> String {
    let (x0, x1) = (a.start_s(), a.end_s());
    let mut o = format!(
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n{x0}\n{x1}\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n{x0}\n{x1}\n{}\n",
        a.segments.len()
    );
    for s in &a.segments {
        o.push_str(&format!(
            "{}\n{}\n{}\n",
            s.start_s,
            s.end_s,
            quote(s.phone.name())
        ));
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::WordSpan;

    #[test]
    fn mfa_speaker_tiers_are_found_by_their_suffix() {
        let mut a = Alignment::new(vec![
            Segment {
                phone: Phone::Sil,
                start_s: 0.0,
                end_s: 0.5,
            },
            Segment {
                phone: Phone::B,
                start_s: 0.5,
                end_s: 0.6,
            },
            Segment {
                phone: Phone::Oy,
                start_s: 0.6,
                end_s: 0.9,
            },
        ]);
        a.words.push(WordSpan {
            text: "boy".into(),
            first_segment: 1,
            end_segment: 3,
        });
        let text = to_textgrid_string(&a)
            .replace("\"phones\"", "\"spk1 - phones\"")
            .replace("\"words\"", "\"spk1 - words\"");
        let b = parse(text.as_bytes(), "mfa.TextGrid", &LabelOptions::default()).unwrap();
        assert_eq!(b, a);
        assert!(tier_is("Speaker A - Phones", PHONE_TIER_NAMES));
        assert!(!tier_is("phonetics", PHONE_TIER_NAMES));
    }

    #[test]
    fn mfa_ipa_phones_with_aspiration_read_through_the_ipa_table() {
        let m = super::super::PhoneMapping::ipa();
        let p = super::super::map_label("tʰ", Some(&m), "x", 1).unwrap();
        assert_eq!(p, vec![Phone::T]);
        let p = super::super::map_label("ɑː", Some(&m), "x", 1).unwrap();
        assert_eq!(p, vec![Phone::Aa]);
    }
}
