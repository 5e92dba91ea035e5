//! The pronunciation lexicon: the CMU dictionary shipped in `lexicon/`, plus user lexicons.

use super::Phone;
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// The CMU dictionary as shipped in the repository (`lexicon/cmudict/cmudict.dict`).
pub(crate) const BUILTIN_CMUDICT: &str = include_str!("../../lexicon/cmudict/cmudict.dict");

/// One pronunciation: phones with the vowel stress digit kept apart (`None` for consonants).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pron {
    /// The phones.
    pub phones: Vec<Phone>,
    /// Lexical stress of each phone (vowels only).
    pub stress: Vec<Option<u8>>,
}

/// Errors reading a lexicon.
#[derive(Debug, thiserror::Error)]
pub enum LexiconError {
    /// The file could not be read.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error("{path}: not UTF-8 text (line {line}, byte {byte}): save it as UTF-8")]
    NotUtf8 {
        /// The file.
        path: String,
        /// The line holding the first byte that is not UTF-8, counted from 1.
        line: usize,
        /// Its offset in the file.
        byte: usize,
    },
    /// A pronunciation holds a symbol that is not a phone of the phone set.
    #[error("{path}:{line}: unknown phone {phone:?} in the pronunciation of {word:?}")]
    UnknownPhone {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// The word.
        word: String,
        /// The symbol that is not a phone.
        phone: String,
    },
    /// A line is not `WORD PH1 PH2 …`.
    #[error("{path}:{line}: expected `WORD PH1 PH2 …`, found {text:?}")]
    Malformed {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The line of the file, counted from 1.
        line: usize,
        /// The line.
        text: String,
    },
}

const NONE: u32 = u32::MAX;

/// One dictionary line `word PH1 PH2 …` in one of the lexicon's source texts.
#[derive(Clone, Debug)]
struct Line {
    src: u32,
    /// Byte range of the phones part of the line.
    start: u32,
    end: u32,
    /// The next line with the same word (an alternative pronunciation), or `NONE`.
    next: u32,
}

/// One word: where its spelling is, its lines, and its pronunciations once asked for.
#[derive(Clone, Debug)]
struct Entry {
    src: u32,
    word_start: u32,
    word_len: u32,
    first_line: u32,
    last_line: u32,
    prons: OnceLock<Vec<Pron>>,
}

/// Words (lower case) to their pronunciations, in dictionary order.
///
/// Loading only checks every line and indexes the words (an open-addressing table over the
/// source text); a word's `Pron`s are built the first time it is looked up. That keeps a load
/// of the whole CMU dictionary to one pass over its bytes and a handful of allocations.
#[derive(Clone, Debug, Default)]
pub struct Lexicon {
    sources: Vec<Arc<str>>,
    lines: Vec<Line>,
    entries: Vec<Entry>,
    /// Entry indices by word hash (`NONE` = empty slot); length a power of two.
    table: Vec<u32>,
    live: usize,
}

fn word_hash(w: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in w {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h ^ (h >> 29)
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
        let bytes = std::fs::read(path).map_err(|source| LexiconError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let (line, byte) = super::labels::text::utf8_error_at(&e);
            LexiconError::NotUtf8 {
                path: path.display().to_string(),
                line,
                byte,
            }
        })?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        Lexicon::parse(text, &path.display().to_string())
    }

    /// Parses lexicon text; `source` names it in errors. Words are case-insensitive; a
    /// word's pronunciations keep file order, so `word(2)` follows `word`.
    pub fn parse(text: &str, source: &str) -> Result<Lexicon, LexiconError> {
        let mut lex = Lexicon::default();
        lex.add_text(text, source)?;
        Ok(lex)
    }

    fn word_of(&self, e: &Entry) -> &str {
        &self.sources[e.src as usize][e.word_start as usize..(e.word_start + e.word_len) as usize]
    }

    /// The slot of `word` in the table: where it is, or the empty slot where it would go.
    fn slot(&self, word: &str) -> usize {
        let mask = self.table.len() - 1;
        let mut i = word_hash(word.as_bytes()) as usize & mask;
        loop {
            let k = self.table[i];
            if k == NONE || self.word_of(&self.entries[k as usize]) == word {
                return i;
            }
            i = (i + 1) & mask;
        }
    }

    fn grow_for(&mut self, extra: usize) {
        let need = ((self.live + extra) * 2).next_power_of_two().max(16);
        if self.table.len() >= need {
            return;
        }
        self.table = vec![NONE; need];
        let mask = need - 1;
        for k in 0..self.entries.len() {
            if self.entries[k].first_line == NONE && self.entries[k].prons.get().is_none() {
                continue; // replaced entry
            }
            let w = self.word_of(&self.entries[k]);
            let mut i = word_hash(w.as_bytes()) as usize & mask;
            while self.table[i] != NONE {
                let other = &self.entries[self.table[i] as usize];
                if self.word_of(other) == w {
                    break;
                }
                i = (i + 1) & mask;
            }
            self.table[i] = k as u32;
        }
    }

    fn add_text(&mut self, text: &str, source: &str) -> Result<(), LexiconError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let orig = text;
        // Error messages quote the file as written, not lower-cased.
        let orig_token = |i: usize, lowered: &str| -> String {
            orig.lines()
                .nth(i)
                .and_then(|l| {
                    l.split_ascii_whitespace()
                        .find(|t| t.to_lowercase() == lowered)
                })
                .unwrap_or(lowered)
                .to_string()
        };
        let owned: Arc<str> = if text.bytes().any(|b| b.is_ascii_uppercase()) || !text.is_ascii() {
            Arc::from(text.to_lowercase())
        } else {
            Arc::from(text)
        };
        let src = self.sources.len() as u32;
        self.sources.push(owned.clone());
        let text: &str = &owned;
        let n_lines = text.bytes().filter(|&b| b == b'\n').count() + 1;
        self.grow_for(n_lines);
        self.lines.reserve(n_lines);
        self.entries.reserve(n_lines);
        let base = text.as_ptr() as usize;
        for (i, raw) in text.lines().enumerate() {
            let line = match raw.find('#') {
                Some(k) => &raw[..k],
                None => raw,
            }
            .trim();
            if line.is_empty() || line.starts_with(";;;") {
                continue;
            }
            let (head, rest) = line
                .split_once(|c: char| c.is_ascii_whitespace())
                .unwrap_or((line, ""));
            let word = match head.find('(') {
                Some(k) if head.ends_with(')') && k > 0 => &head[..k],
                _ => head,
            };
            let mut n = 0;
            for ph in rest.split_ascii_whitespace() {
                if parse_arpabet(ph.as_bytes()).is_none() {
                    return Err(LexiconError::UnknownPhone {
                        path: source.to_string(),
                        line: i + 1,
                        word: orig_token(i, word),
                        phone: orig_token(i, ph),
                    });
                }
                n += 1;
            }
            if n == 0 {
                return Err(LexiconError::Malformed {
                    path: source.to_string(),
                    line: i + 1,
                    text: orig.lines().nth(i).unwrap_or(raw).to_string(),
                });
            }
            let rest_start = rest.as_ptr() as usize - base;
            let l = self.lines.len() as u32;
            self.lines.push(Line {
                src,
                start: rest_start as u32,
                end: (rest_start + rest.len()) as u32,
                next: NONE,
            });
            if self.live * 2 >= self.table.len() {
                self.grow_for(1024);
            }
            let slot = self.slot(word);
            match self.table[slot] {
                NONE => {
                    self.table[slot] = self.entries.len() as u32;
                    self.entries.push(Entry {
                        src,
                        word_start: (word.as_ptr() as usize - base) as u32,
                        word_len: word.len() as u32,
                        first_line: l,
                        last_line: l,
                        prons: OnceLock::new(),
                    });
                    self.live += 1;
                }
                k => {
                    let e = &mut self.entries[k as usize];
                    if e.src != src {
                        // A later text replaces the word (user lexicon over the dictionary).
                        *e = Entry {
                            src,
                            word_start: (word.as_ptr() as usize - base) as u32,
                            word_len: word.len() as u32,
                            first_line: l,
                            last_line: l,
                            prons: OnceLock::new(),
                        };
                    } else {
                        let last = e.last_line;
                        e.last_line = l;
                        self.lines[last as usize].next = l;
                    }
                }
            }
        }
        Ok(())
    }

    fn prons_of<'a>(&'a self, e: &'a Entry) -> &'a [Pron] {
        e.prons.get_or_init(|| {
            let mut out = Vec::new();
            let mut l = e.first_line;
            while l != NONE {
                let line = &self.lines[l as usize];
                let text = &self.sources[line.src as usize][line.start as usize..line.end as usize];
                let mut pron = Pron {
                    phones: Vec::new(),
                    stress: Vec::new(),
                };
                for ph in text.split_ascii_whitespace() {
                    let (p, s) = parse_arpabet(ph.as_bytes()).expect("checked when loaded");
                    pron.phones.push(p);
                    pron.stress.push(s);
                }
                out.push(pron);
                l = line.next;
            }
            out
        })
    }

    /// Adds one pronunciation of `word` after those it already has.
    pub fn insert(&mut self, word: &str, pron: Pron) {
        let word = word.to_lowercase();
        let mut prons = self.lookup(&word).map(|p| p.to_vec()).unwrap_or_default();
        prons.push(pron);
        let mut single = Lexicon::default();
        let src: Arc<str> = Arc::from(word.as_str());
        single.sources.push(src);
        single.entries.push(Entry {
            src: 0,
            word_start: 0,
            word_len: word.len() as u32,
            first_line: NONE,
            last_line: NONE,
            prons: OnceLock::from(prons),
        });
        single.live = 1;
        single.grow_for(1);
        self.override_with(single);
    }

    /// Pronunciations of `word` (case-insensitive), the dictionary's first choice first.
    pub fn lookup(&self, word: &str) -> Option<&[Pron]> {
        if self.table.is_empty() {
            return None;
        }
        let k = if word.bytes().any(|b| b.is_ascii_uppercase()) || !word.is_ascii() {
            self.table[self.slot(&word.to_lowercase())]
        } else {
            self.table[self.slot(word)]
        };
        (k != NONE).then(|| self.prons_of(&self.entries[k as usize]))
    }

    /// Adds or replaces entries: each word of `other` replaces this lexicon's entry for it.
    pub(crate) fn override_with(&mut self, other: Lexicon) {
        let src_off = self.sources.len() as u32;
        let line_off = self.lines.len() as u32;
        self.sources.extend(other.sources.iter().cloned());
        self.lines.extend(other.lines.iter().map(|l| Line {
            src: l.src + src_off,
            start: l.start,
            end: l.end,
            next: if l.next == NONE {
                NONE
            } else {
                l.next + line_off
            },
        }));
        self.grow_for(other.live);
        for k in other.table.iter().copied().filter(|&k| k != NONE) {
            let e = &other.entries[k as usize];
            let shift = |x: u32| if x == NONE { NONE } else { x + line_off };
            let moved = Entry {
                src: e.src + src_off,
                word_start: e.word_start,
                word_len: e.word_len,
                first_line: shift(e.first_line),
                last_line: shift(e.last_line),
                prons: e.prons.clone(),
            };
            let w = other.word_of(e).to_string();
            if self.live * 2 >= self.table.len() {
                self.grow_for(1024);
            }
            let slot = self.slot(&w);
            if self.table[slot] == NONE {
                self.table[slot] = self.entries.len() as u32;
                self.entries.push(moved);
                self.live += 1;
            } else {
                self.entries[self.table[slot] as usize] = moved;
            }
        }
    }

    /// Number of words.
    pub fn len(&self) -> usize {
        self.live
    }

    /// Whether the lexicon has no words.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// All words with their pronunciations (arbitrary order).
    pub fn iter(&self) -> impl Iterator<Item = (&str, &[Pron])> {
        self.table.iter().filter(|&&k| k != NONE).map(move |&k| {
            let e = &self.entries[k as usize];
            (self.word_of(e), self.prons_of(e))
        })
    }
}

/// Parses one ARPAbet phone with an optional stress digit (`AA1`, `aa`, `ZH`) without
/// allocating; `sil`/`sp` are not pronunciation phones and are refused.
pub(crate) fn parse_arpabet(b: &[u8]) -> Option<(Phone, Option<u8>)> {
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

    #[test]
    fn a_lexicon_that_is_not_utf8_names_the_line_and_byte() {
        let path = std::env::temp_dir().join(format!("mp-latin1-{}.dict", std::process::id()));
        std::fs::write(&path, b"cafe K AE0 F EY1\ncaf\xe9 K AE0 F EY1\n").unwrap();
        let e = Lexicon::load(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).unwrap();
        assert!(
            e.ends_with("not UTF-8 text (line 2, byte 20): save it as UTF-8"),
            "{e}"
        );
    }
}
