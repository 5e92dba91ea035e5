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
    pub fn parse(text: &str, source: &str) -> Result<Lexicon, LexiconError> {
        let mut entries: HashMap<String, Vec<Pron>> = HashMap::with_capacity(140_000);
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() || line.starts_with(";;;") {
                continue;
            }
            let mut parts = line.split_whitespace();
            let head = parts.next().unwrap_or("");
            let word = match head.find('(') {
                Some(k) if head.ends_with(')') => &head[..k],
                _ => head,
            };
            let mut pron = Pron {
                phones: Vec::new(),
                stress: Vec::new(),
            };
            for ph in parts {
                let phone = Phone::parse(ph)
                    .filter(|p| !p.is_silence())
                    .ok_or_else(|| LexiconError::UnknownPhone {
                        path: source.to_string(),
                        line: i + 1,
                        word: word.to_string(),
                        phone: ph.to_string(),
                    })?;
                let stress = ph
                    .chars()
                    .last()
                    .and_then(|c| c.to_digit(10))
                    .map(|d| d as u8);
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
            entries.entry(word.to_lowercase()).or_default().push(pron);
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
