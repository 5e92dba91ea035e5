//! Text → phones: the text normalised to words ([`normalise`]: abbreviations, numbers,
//! money, dates, units, Unicode folding, the user lexicon first), each word's pronunciation
//! (user lexicon, dictionary, letter names and spelling rules, letter-to-sound), `sil` at
//! both ends and `sp` at punctuation, and the context each phone sits in (stress, place in
//! the word and the phrase) for the duration model.

pub mod normalise;
mod numbers;

use crate::phonetics::g2p::G2p;
use crate::phonetics::lexicon::{Lexicon, LexiconError, Pron};
use crate::phonetics::Phone;
pub use normalise::{NormWord, Reading, Token};
use std::path::Path;
use std::sync::OnceLock;

/// A word of the utterance with its phones.
#[derive(Clone, Debug, PartialEq)]
pub struct UttWord {
    /// The word as spoken (numbers spelled out, lower case).
    pub text: String,
    /// The word's phones.
    pub phones: Vec<Phone>,
    /// Stress digit per phone (`None` for consonants).
    pub stress: Vec<Option<u8>>,
    /// Where the pronunciation came from.
    pub source: PronSource,
}

/// Where a word's pronunciation came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PronSource {
    /// The user lexicon (`--lexicon`).
    UserLexicon,
    /// The built-in CMU dictionary.
    Dictionary,
    /// A rule over dictionary entries: letters by their names, an acronym spelled, a
    /// hyphenated word said part by part.
    Rule,
    /// Letter-to-sound (the word is in no lexicon).
    LetterToSound,
}

impl PronSource {
    /// The name `phones --explain` prints.
    pub fn name(self) -> &'static str {
        match self {
            PronSource::UserLexicon => "user lexicon",
            PronSource::Dictionary => "dictionary",
            PronSource::Rule => "rule",
            PronSource::LetterToSound => "letter-to-sound",
        }
    }
}

/// Where a phone sits in its word.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WordPosition {
    /// The first phone of a word of several.
    Initial,
    /// Neither the first nor the last phone of its word.
    Medial,
    /// The last phone of a word of several.
    Final,
    /// The word's only phone.
    Single,
    /// `sil`/`sp`.
    Pause,
}

impl WordPosition {
    /// Index for tables (0..5).
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One phone of an utterance in context.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneContext {
    /// The phone.
    pub phone: Phone,
    /// Lexical stress (0 unstressed, 1 primary, 2 secondary), for vowels.
    pub stress: Option<u8>,
    /// Index into `Utterance::words` (`None` for pauses).
    pub word: Option<usize>,
    /// Where the phone sits in its word.
    pub position: WordPosition,
    /// In the last syllable (from its vowel on) of the last word before a pause.
    pub phrase_final: bool,
}

/// The words and phones of a text.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Utterance {
    /// The words.
    pub words: Vec<UttWord>,
    /// The phones of the utterance, silences included.
    pub phones: Vec<PhoneContext>,
}

impl Utterance {
    /// The phone sequence, pauses included.
    pub fn phone_sequence(&self) -> Vec<Phone> {
        self.phones.iter().map(|p| p.phone).collect()
    }

    /// Words that came from letter-to-sound.
    pub fn g2p_words(&self) -> Vec<&str> {
        self.words
            .iter()
            .filter(|w| w.source == PronSource::LetterToSound)
            .map(|w| w.text.as_str())
            .collect()
    }

    /// Builds an utterance from words, with `sp` after the words whose index is in `breaks`.
    pub(crate) fn from_words(words: Vec<UttWord>, breaks: &[usize]) -> Utterance {
        let mut phones = vec![pause(Phone::Sil)];
        for (wi, w) in words.iter().enumerate() {
            let n = w.phones.len();
            let is_phrase_end = breaks.contains(&wi) || wi + 1 == words.len();
            let last_vowel = w.phones.iter().rposition(|p| p.is_vowel()).unwrap_or(0);
            for (k, (&p, &s)) in w.phones.iter().zip(&w.stress).enumerate() {
                let position = match (k, n) {
                    (_, 1) => WordPosition::Single,
                    (0, _) => WordPosition::Initial,
                    (k, n) if k + 1 == n => WordPosition::Final,
                    _ => WordPosition::Medial,
                };
                phones.push(PhoneContext {
                    phone: p,
                    stress: s,
                    word: Some(wi),
                    position,
                    phrase_final: is_phrase_end && k >= last_vowel,
                });
            }
            if breaks.contains(&wi) && wi + 1 < words.len() {
                phones.push(pause(Phone::Sp));
            }
        }
        phones.push(pause(Phone::Sil));
        Utterance { words, phones }
    }
}

fn pause(p: Phone) -> PhoneContext {
    PhoneContext {
        phone: p,
        stress: None,
        word: None,
        position: WordPosition::Pause,
        phrase_final: false,
    }
}

/// Errors of the text front end.
#[derive(Debug, thiserror::Error)]
pub enum FrontendError {
    /// The user lexicon could not be read.
    #[error(transparent)]
    Lexicon(#[from] LexiconError),
    /// The text has no words to say.
    #[error("no words to say in {0:?}")]
    NoWords(String),
}

/// One token of a text, how it was read, and the pronunciation of each of its words.
#[derive(Clone, Debug, PartialEq)]
pub struct Explained {
    /// The token and the words it was read as.
    pub token: Token,
    /// The words with their phones and where those came from (a word with no pronunciation
    /// is left out).
    pub words: Vec<UttWord>,
}

/// All-capital words of this many letters that no lexicon has are spelled letter by letter
/// (`XKCD`, `NY`, `LMFAO`); longer ones are more likely shouted words.
pub const SPELLED_ACRONYM_LETTERS: std::ops::RangeInclusive<usize> = 2..=5;

/// The text front end: a lexicon and a letter-to-sound model (loaded on first use).
#[derive(Debug)]
pub struct Frontend {
    /// The pronunciation dictionary (the user lexicon's words included).
    pub lexicon: Lexicon,
    /// The user lexicon alone, whose words win over the normaliser's rules.
    user: Option<Lexicon>,
    g2p: OnceLock<G2p>,
}

impl Frontend {
    /// The built-in CMU dictionary with the shipped letter-to-sound model.
    pub fn builtin() -> Self {
        Frontend::new(Lexicon::builtin())
    }

    /// One built-in front end for the whole process, made on first use: for readers that
    /// need the dictionary per file (a TextGrid with only a words tier), which would
    /// otherwise parse its 135,000 entries again for every file.
    pub fn shared_builtin() -> &'static Frontend {
        static SHARED: OnceLock<Frontend> = OnceLock::new();
        SHARED.get_or_init(Frontend::builtin)
    }

    /// A front end over `lexicon`, with the shipped letter-to-sound model.
    pub fn new(lexicon: Lexicon) -> Self {
        Frontend {
            lexicon,
            user: None,
            g2p: OnceLock::new(),
        }
    }

    /// The built-in dictionary overridden and extended by the user lexicon at `path`.
    pub fn with_user_lexicon(path: &Path) -> Result<Self, FrontendError> {
        let user = Lexicon::load(path)?;
        Ok(Frontend::builtin().with_user(user))
    }

    /// This front end with `user`'s words overriding and extending its lexicon; they are
    /// also taken as written before any normalisation rule (`Dr.`, `$5`, `café`).
    pub fn with_user(mut self, user: Lexicon) -> Self {
        self.lexicon.override_with(user.clone());
        self.user = Some(user);
        self
    }

    /// The letter-to-sound model.
    pub fn g2p(&self) -> &G2p {
        self.g2p.get_or_init(G2p::builtin)
    }

    fn in_user(&self, w: &str) -> bool {
        self.user.as_ref().is_some_and(|u| u.lookup(w).is_some())
    }

    /// The text's tokens as the normaliser reads them: the words each is said as.
    pub fn normalise(&self, text: &str) -> Vec<Token> {
        let user = |w: &str| self.in_user(w);
        let lexicon = |w: &str| self.lexicon.lookup(w).is_some();
        normalise::normalise(text, &normalise::Knows::new(&user, &lexicon))
    }

    /// Every pronunciation of a normalised word (the first is the one `say` uses) and where
    /// they came from: a letter by its name, the user lexicon, the dictionary (all its
    /// alternatives), a hyphenated word part by part, a short all-capital word spelled, or
    /// letter-to-sound.
    pub fn prons_of(&self, w: &NormWord) -> Option<(Vec<Pron>, PronSource)> {
        if w.letter {
            if let Some(p) = self.lexicon.lookup(&format!("{}.", w.text)) {
                return Some((vec![p[0].clone()], PronSource::Rule));
            }
        }
        self.prons_of_word(&w.text, true)
    }

    /// Every pronunciation of the spoken word `word` (as [`UttWord::text`] holds it) that
    /// the aligner chooses among; none for a word the dictionary lacks.
    pub(crate) fn variants_of(&self, word: &str) -> Vec<Pron> {
        self.prons_of_word(word, true)
            .map(|(p, _)| p)
            .unwrap_or_default()
    }

    fn prons_of_word(&self, word: &str, all: bool) -> Option<(Vec<Pron>, PronSource)> {
        let w = word.replace(['’', '‘'], "'");
        let w = w.trim_matches(|c: char| c == '\'' || c == '-');
        if w.is_empty() {
            return None;
        }
        let from_user = |k: &str| self.in_user(k);
        for key in [w.to_string(), format!("'{w}")] {
            if let Some(p) = self.lexicon.lookup(&key) {
                let source = if from_user(&key) {
                    PronSource::UserLexicon
                } else {
                    PronSource::Dictionary
                };
                let p = if all { p.to_vec() } else { vec![p[0].clone()] };
                return Some((p, source));
            }
        }
        let folded = normalise::fold_letters(w);
        if folded != w.to_lowercase() {
            if let Some(r) = self.prons_of_word(&folded, all) {
                return Some(r);
            }
        }
        if w.contains('-') {
            let mut out = empty();
            let mut source = PronSource::Rule;
            for part in w.split('-').filter(|p| !p.is_empty()) {
                if let Some((p, s)) = self.prons_of_word(part, false) {
                    append(&mut out, &p[0]);
                    if s == PronSource::LetterToSound {
                        source = s;
                    }
                }
            }
            return (!out.phones.is_empty()).then_some((vec![out], source));
        }
        if normalise::is_spelled_capitals(w) {
            let mut out = empty();
            for c in w.chars() {
                let name = format!("{}.", c.to_ascii_lowercase());
                if let Some(p) = self.lexicon.lookup(&name) {
                    append(&mut out, &p[0]);
                }
            }
            if !out.phones.is_empty() {
                return Some((vec![out], PronSource::Rule));
            }
        }
        let p = self.g2p().predict(&folded);
        (!p.phones.is_empty()).then_some((vec![p], PronSource::LetterToSound))
    }

    /// The pronunciation of one word as written (no normalisation): the lexicon's first,
    /// else a rule or letter-to-sound (`true` when from letter-to-sound). Accented letters
    /// are folded when the word as written is in no lexicon; hyphenated words not in the
    /// lexicon are said part by part; short all-capital words not in it are spelled
    /// unless they can be said as a word (`XKCD`, not `COVID`).
    pub(crate) fn word_pron(&self, word: &str) -> Option<(Pron, bool)> {
        self.prons_of_word(word, false)
            .map(|(mut p, s)| (p.swap_remove(0), s == PronSource::LetterToSound))
    }

    /// Every pronunciation the lexicon gives `word` (the dictionary's first choice first), or
    /// else the one a rule or letter-to-sound makes (`true` when from letter-to-sound).
    pub fn word_prons(&self, word: &str) -> Option<(Vec<Pron>, bool)> {
        self.prons_of_word(word, true)
            .map(|(p, s)| (p, s == PronSource::LetterToSound))
    }

    /// Each token of the text, how it was read and its words' pronunciations.
    pub fn explain(&self, text: &str) -> Vec<Explained> {
        self.normalise(text)
            .into_iter()
            .map(|token| {
                let words = token
                    .words
                    .iter()
                    .filter_map(|w| {
                        let (mut p, source) = self.prons_of(w)?;
                        let p = p.swap_remove(0);
                        Some(UttWord {
                            text: w.text.clone(),
                            phones: p.phones,
                            stress: p.stress,
                            source,
                        })
                    })
                    .collect();
                Explained { token, words }
            })
            .collect()
    }

    /// Text to phones: the text normalised to words, `sil` at both ends, `sp` at punctuation.
    pub fn phones(&self, text: &str) -> Result<Utterance, FrontendError> {
        let mut words = Vec::new();
        let mut breaks = Vec::new();
        for e in self.explain(text) {
            words.extend(e.words);
            if e.token.break_after && !words.is_empty() && breaks.last() != Some(&(words.len() - 1))
            {
                breaks.push(words.len() - 1);
            }
        }
        if words.is_empty() {
            return Err(FrontendError::NoWords(text.to_string()));
        }
        Ok(Utterance::from_words(words, &breaks))
    }
}

fn empty() -> Pron {
    Pron {
        phones: Vec::new(),
        stress: Vec::new(),
    }
}

fn append(a: &mut Pron, b: &Pron) {
    a.phones.extend_from_slice(&b.phones);
    a.stress.extend_from_slice(&b.stress);
}
