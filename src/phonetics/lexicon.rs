//! The pronunciation lexicon: the CMU dictionary shipped in `lexicon/`, plus user lexicons.

use super::Phone;
use std::collections::HashMap;
use std::path::Path;

/// The CMU dictionary as shipped in the repository (`lexicon/cmudict/cmudict.dict`).
pub const BUILTIN_CMUDICT: &str = include_str!("../../lexicon/cmudict/cmudict.dict");

/// One pronunciation: phones with the vowel stress digit kept apart (`None` for consonants).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pron {
    pub phones: Vec<Phone>,
    pub stress: Vec<Option<u8>>,
}

/// Errors reading a lexicon.
#[derive(Debug, thiserror::Error)]
pub enum LexiconError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}:{line}: unknown phone {phone:?} in the pronunciation of {word:?}")]
    UnknownPhone {
        path: String,
        line: usize,
        word: String,
        phone: String,
    },
    #[error("{path}:{line}: expected `WORD PH1 PH2 …`, found {text:?}")]
    Malformed {
        path: String,
        line: usize,
        text: String,
    },
}

/// Words (lower case) to their pronunciations, in dictionary order.
#[derive(Clone, Debug, Default)]
pub struct Lexicon {
    entries: HashMap<String, Vec<Pron>>,
}

impl Lexicon {
    /// The built-in CMU dictionary.
    pub fn builtin() -> Lexicon {
        Lexicon::parse(BUILTIN_CMUDICT, "lexicon/cmudict/cmudict.dict")
            .expect("the shipped CMU dictionary parses")
    }

    /// Adds one pronunciation of `word` after those it already has.
    pub fn insert(&mut self, word: &str, pron: Pron) {
        self.entries
            .entry(word.to_lowercase())
            .or_default()
            .push(pron);
    }

    /// Reads a lexicon file in the CMU format (`word PH1 PH2 …`, `word(2) …` for alternatives,
    /// `#` comments).
    pub fn load(path: &Path) -> Result<Lexicon, LexiconError> {
        let text = std::fs::read_to_string(path).map_err(|source| LexiconError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Lexicon::parse(&text, &path.display().to_string())
    }

    /// Parses lexicon text; `source` names it in errors.
    ///
    /// Fast path: phones are matched on bytes (no allocation per phone), and a word's
    /// pronunciations are appended in file order, so `word(2)` follows `word`.
    pub fn parse(text: &str, source: &str) -> Result<Lexicon, LexiconError> {
        let mut entries: HashMap<String, Vec<Pron>> = HashMap::with_capacity(140_000);
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = match raw.find('#') {
                Some(k) => &raw[..k],
                None => raw,
            }
            .trim();
            if line.is_empty() || line.starts_with(";;;") {
                continue;
            }
            let mut parts = line.split_ascii_whitespace();
            let head = parts.next().unwrap_or("");
            let word = match head.find('(') {
                Some(k) if head.ends_with(')') && k > 0 => &head[..k],
                _ => head,
            };
            let mut pron = Pron {
                phones: Vec::with_capacity(8),
                stress: Vec::with_capacity(8),
            };
            for ph in parts {
                let (phone, stress) =
                    parse_arpabet(ph.as_bytes()).ok_or_else(|| LexiconError::UnknownPhone {
                        path: source.to_string(),
                        line: i + 1,
                        word: word.to_string(),
                        phone: ph.to_string(),
                    })?;
                pron.phones.push(phone);
                pron.stress.push(stress);
            }
            if pron.phones.is_empty() {
                return Err(LexiconError::Malformed {
                    path: source.to_string(),
                    line: i + 1,
                    text: raw.to_string(),
                });
            }
            let key = if word.bytes().any(|b| b.is_ascii_uppercase()) || !word.is_ascii() {
                word.to_lowercase()
            } else {
                word.to_string()
            };
            entries.entry(key).or_default().push(pron);
        }
        Ok(Lexicon { entries })
    }

    /// Pronunciations of `word` (case-insensitive), the dictionary's first choice first.
    pub fn lookup(&self, word: &str) -> Option<&[Pron]> {
        self.entries.get(&word.to_lowercase()).map(|v| v.as_slice())
    }

    /// Adds or replaces entries: each word of `other` replaces this lexicon's entry for it.
    pub fn override_with(&mut self, other: Lexicon) {
        for (w, p) in other.entries {
            self.entries.insert(w, p);
        }
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// All words with their pronunciations (arbitrary order).
    pub fn iter(&self) -> impl Iterator<Item = (&str, &[Pron])> {
        self.entries.iter().map(|(w, p)| (w.as_str(), p.as_slice()))
    }
}

/// Parses one ARPAbet phone with an optional stress digit (`AA1`, `aa`, `ZH`) without
/// allocating; `sil`/`sp` are not pronunciation phones and are refused.
pub fn parse_arpabet(b: &[u8]) -> Option<(Phone, Option<u8>)> {
    use Phone::*;
    let (body, stress) = match b.last() {
        Some(d @ b'0'..=b'2') => (&b[..b.len() - 1], Some(d - b'0')),
        _ => (b, None),
    };
    let mut k = [0u8; 2];
    if body.is_empty() || body.len() > 2 {
        return None;
    }
    for (i, c) in body.iter().enumerate() {
        k[i] = c.to_ascii_uppercase();
    }
    let p = match &k[..body.len()] {
        b"AA" => Aa,
        b"AE" => Ae,
        b"AH" => Ah,
        b"AO" => Ao,
        b"AW" => Aw,
        b"AY" => Ay,
        b"B" => B,
        b"CH" => Ch,
        b"D" => D,
        b"DH" => Dh,
        b"EH" => Eh,
        b"ER" => Er,
        b"EY" => Ey,
        b"F" => F,
        b"G" => G,
        b"HH" => Hh,
        b"IH" => Ih,
        b"IY" => Iy,
        b"JH" => Jh,
        b"K" => K,
        b"L" => L,
        b"M" => M,
        b"N" => N,
        b"NG" => Ng,
        b"OW" => Ow,
        b"OY" => Oy,
        b"P" => P,
        b"R" => R,
        b"S" => S,
        b"SH" => Sh,
        b"T" => T,
        b"TH" => Th,
        b"UH" => Uh,
        b"UW" => Uw,
        b"V" => V,
        b"W" => W,
        b"Y" => Y,
        b"Z" => Z,
        b"ZH" => Zh,
        _ => return None,
    };
    if stress.is_some() && !p.is_vowel() {
        return None;
    }
    Some((p, stress))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pronunciation_phone_parses_with_and_without_stress() {
        for p in Phone::ALL.iter().filter(|p| !p.is_silence()) {
            let up = p.name().to_ascii_uppercase();
            assert_eq!(parse_arpabet(up.as_bytes()), Some((*p, None)));
            if p.is_vowel() {
                assert_eq!(
                    parse_arpabet(format!("{up}1").as_bytes()),
                    Some((*p, Some(1)))
                );
            }
        }
        assert_eq!(parse_arpabet(b"SIL"), None);
        assert_eq!(parse_arpabet(b"T1"), None);
    }

    #[test]
    fn user_entries_override_and_alternatives_keep_order() {
        let mut lex = Lexicon::parse(
            "Tomato T AH0 M EY1 T OW2\ntomato(2) T AH0 M AA1 T OW2\n",
            "t",
        )
        .unwrap();
        assert_eq!(lex.lookup("TOMATO").unwrap().len(), 2);
        assert_eq!(lex.lookup("tomato").unwrap()[1].phones[3], Phone::Aa);
        let user = Lexicon::parse("tomato T AH0 M AA1 T OW0 # mine\n", "u").unwrap();
        lex.override_with(user);
        assert_eq!(lex.lookup("tomato").unwrap().len(), 1);
    }

    #[test]
    fn an_unknown_phone_names_line_and_symbol() {
        let e = Lexicon::parse("a AH0\nb B XX1\n", "f.dict")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.dict:2") && e.contains("XX1"), "{e}");
    }
}
