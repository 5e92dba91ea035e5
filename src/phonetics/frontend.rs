//! Text → phones: tokenising, numbers to words, dictionary lookup (first pronunciation) with
//! letter-to-sound for the rest, `sil` at both ends and `sp` at punctuation, and the context
//! each phone sits in (stress, place in the word and the phrase) for the duration model.

use super::g2p::G2p;
use super::lexicon::{Lexicon, LexiconError, Pron};
use super::Phone;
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
    /// Whether the pronunciation came from letter-to-sound rather than the lexicon.
    pub from_g2p: bool,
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
            .filter(|w| w.from_g2p)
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

/// The text front end: a lexicon and a letter-to-sound model (loaded on first use).
#[derive(Debug)]
pub struct Frontend {
    /// The pronunciation dictionary.
    pub lexicon: Lexicon,
    g2p: OnceLock<G2p>,
}

impl Frontend {
    /// The built-in CMU dictionary with the shipped letter-to-sound model.
    pub fn builtin() -> Self {
        Frontend::new(Lexicon::builtin())
    }

    /// A front end over `lexicon`, with the shipped letter-to-sound model.
    pub fn new(lexicon: Lexicon) -> Self {
        Frontend {
            lexicon,
            g2p: OnceLock::new(),
        }
    }

    /// The built-in dictionary overridden and extended by the user lexicon at `path`.
    pub fn with_user_lexicon(path: &Path) -> Result<Self, FrontendError> {
        let user = Lexicon::load(path)?;
        let mut lex = Lexicon::builtin();
        lex.override_with(user);
        Ok(Frontend::new(lex))
    }

    /// The letter-to-sound model.
    pub fn g2p(&self) -> &G2p {
        self.g2p.get_or_init(G2p::builtin)
    }

    /// The pronunciation of one word: the lexicon's first, else letter-to-sound
    /// (`true` when from letter-to-sound). Hyphenated words not in the lexicon are said part
    /// by part; short all-capital words not in it are spelled as letters.
    pub(crate) fn word_pron(&self, word: &str) -> Option<(Pron, bool)> {
        let w = word.replace(['’', '‘'], "'");
        let w = w.trim_matches(|c: char| c == '\'' || c == '-');
        if w.is_empty() {
            return None;
        }
        if let Some(p) = self
            .lexicon
            .lookup(w)
            .or_else(|| self.lexicon.lookup(&format!("'{w}")))
        {
            return Some((p[0].clone(), false));
        }
        if w.contains('-') {
            let mut out = empty();
            let mut any_g2p = false;
            for part in w.split('-').filter(|p| !p.is_empty()) {
                if let Some((p, g)) = self.word_pron(part) {
                    append(&mut out, &p);
                    any_g2p |= g;
                }
            }
            return (!out.phones.is_empty()).then_some((out, any_g2p));
        }
        let letters = w.chars().filter(|c| c.is_alphabetic()).count();
        if (2..=4).contains(&letters) && w.chars().all(|c| c.is_ascii_uppercase()) {
            let mut out = empty();
            for c in w.chars() {
                let name = c.to_ascii_lowercase().to_string();
                if let Some(p) = self.lexicon.lookup(&name) {
                    append(&mut out, &p[0]);
                }
            }
            if !out.phones.is_empty() {
                return Some((out, false));
            }
        }
        let p = self.g2p().predict(w);
        (!p.phones.is_empty()).then_some((p, true))
    }

    /// Every pronunciation the lexicon gives `word` (the dictionary's first choice first), or
    /// else the one letter-to-sound (or spelling) makes (`true` when from letter-to-sound).
    pub fn word_prons(&self, word: &str) -> Option<(Vec<Pron>, bool)> {
        let w = word.replace(['’', '‘'], "'");
        let w = w.trim_matches(|c: char| c == '\'' || c == '-');
        if let Some(p) = self
            .lexicon
            .lookup(w)
            .or_else(|| self.lexicon.lookup(&format!("'{w}")))
        {
            return Some((p.to_vec(), false));
        }
        self.word_pron(w).map(|(p, g)| (vec![p], g))
    }

    /// Text to phones: words (numbers spelled out), `sil` at both ends, `sp` at punctuation.
    pub fn phones(&self, text: &str) -> Result<Utterance, FrontendError> {
        let mut words = Vec::new();
        let mut breaks = Vec::new();
        for (token, brk) in tokenize(text) {
            for w in spell_numbers(&token) {
                if let Some((p, g)) = self.word_pron(&w) {
                    words.push(UttWord {
                        text: w.to_lowercase(),
                        phones: p.phones,
                        stress: p.stress,
                        from_g2p: g,
                    });
                }
            }
            if brk && !words.is_empty() && breaks.last() != Some(&(words.len() - 1)) {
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

/// Splits text into word tokens, each with whether a phrase break (punctuation) follows it.
pub(crate) fn tokenize(text: &str) -> Vec<(String, bool)> {
    let mut out: Vec<(String, bool)> = Vec::new();
    let mut cur = String::new();
    let flush = |cur: &mut String, out: &mut Vec<(String, bool)>| {
        if !cur.is_empty() {
            out.push((std::mem::take(cur), false));
        }
    };
    let chars: Vec<char> = text.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        let next_digit = chars.get(i + 1).is_some_and(|d| d.is_ascii_digit());
        let prev_digit = i > 0 && chars[i - 1].is_ascii_digit();
        if c.is_alphanumeric()
            || c == '\''
            || c == '’'
            || c == '-' && !cur.is_empty() && chars.get(i + 1).is_some_and(|d| d.is_alphanumeric())
        {
            cur.push(c);
        } else if (c == '.' || c == ',') && prev_digit && next_digit {
            cur.push(c); // 3.5, 1,000
        } else if c == '%' || c == '&' {
            flush(&mut cur, &mut out);
            out.push((if c == '%' { "percent" } else { "and" }.into(), false));
        } else {
            flush(&mut cur, &mut out);
            if matches!(
                c,
                '.' | ',' | ';' | ':' | '!' | '?' | '—' | '–' | '(' | ')' | '"' | '…'
            ) || (c == '-' && chars.get(i + 1) == Some(&'-'))
            {
                if let Some(last) = out.last_mut() {
                    last.1 = true;
                }
            }
        }
    }
    flush(&mut cur, &mut out);
    out
}

const ONES: [&str; 20] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
];
const TENS: [&str; 10] = [
    "", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety",
];

fn below_100(n: u64, out: &mut Vec<String>) {
    if n < 20 {
        out.push(ONES[n as usize].into());
    } else {
        out.push(TENS[(n / 10) as usize].into());
        if n % 10 != 0 {
            out.push(ONES[(n % 10) as usize].into());
        }
    }
}

fn below_1000(n: u64, out: &mut Vec<String>) {
    if n >= 100 {
        out.push(ONES[(n / 100) as usize].into());
        out.push("hundred".into());
        if n % 100 != 0 {
            below_100(n % 100, out);
        }
    } else {
        below_100(n, out);
    }
}

/// A cardinal number in words (`1999` → nineteen ninety nine when `year_style`).
pub(crate) fn number_words(n: u64, year_style: bool) -> Vec<String> {
    let mut out = Vec::new();
    if year_style && (1100..=2099).contains(&n) && !(2000..=2009).contains(&n) {
        below_100(n / 100, &mut out);
        match n % 100 {
            0 => out.push("hundred".into()),
            r if r < 10 => {
                out.push("oh".into());
                below_100(r, &mut out);
            }
            r => below_100(r, &mut out),
        }
        return out;
    }
    if n == 0 {
        return vec!["zero".into()];
    }
    let scales = [
        (1_000_000_000_000u64, "trillion"),
        (1_000_000_000, "billion"),
        (1_000_000, "million"),
        (1000, "thousand"),
    ];
    let mut rest = n;
    for (v, name) in scales {
        if rest >= v {
            let q = rest / v;
            if q >= 1000 {
                out.extend(number_words(q, false));
            } else {
                below_1000(q, &mut out);
            }
            out.push(name.into());
            rest %= v;
        }
    }
    if rest > 0 {
        below_1000(rest, &mut out);
    }
    out
}

fn ordinal(w: &str) -> String {
    match w {
        "one" => "first".into(),
        "two" => "second".into(),
        "three" => "third".into(),
        "five" => "fifth".into(),
        "eight" => "eighth".into(),
        "nine" => "ninth".into(),
        "twelve" => "twelfth".into(),
        w if w.ends_with('y') => format!("{}ieth", &w[..w.len() - 1]),
        w => format!("{w}th"),
    }
}

/// Spells the digits of a token as words (`1999`, `3.5`, `1,000`, `21st`, `B2`); other tokens
/// are returned unchanged.
pub(crate) fn spell_numbers(token: &str) -> Vec<String> {
    if !token.chars().any(|c| c.is_ascii_digit()) {
        return vec![token.to_string()];
    }
    let lower = token.to_lowercase();
    for suf in ["st", "nd", "rd", "th"] {
        if let Some(num) = lower.strip_suffix(suf) {
            if !num.is_empty() && num.chars().all(|c| c.is_ascii_digit()) {
                if let Ok(n) = num.parse::<u64>() {
                    let mut w = number_words(n, false);
                    if let Some(last) = w.last_mut() {
                        *last = ordinal(last);
                    }
                    return w;
                }
            }
        }
    }
    let mut out = Vec::new();
    let mut digits = String::new();
    let mut letters = String::new();
    let flush_digits = |digits: &mut String, out: &mut Vec<String>| {
        if digits.is_empty() {
            return;
        }
        let d = std::mem::take(digits);
        if let Some((a, b)) = d.split_once('.') {
            out.extend(number_words(a.replace(',', "").parse().unwrap_or(0), false));
            out.push("point".into());
            for c in b.chars().filter(|c| c.is_ascii_digit()) {
                out.push(ONES[c as usize - '0' as usize].into());
            }
        } else {
            let plain = d.replace(',', "");
            match plain.parse::<u64>() {
                Ok(n) if plain.len() <= 15 && !(plain.len() > 1 && plain.starts_with('0')) => {
                    out.extend(number_words(n, plain.len() == 4 && !d.contains(',')))
                }
                _ => out.extend(
                    plain
                        .chars()
                        .map(|c| ONES[c as usize - '0' as usize].to_string()),
                ),
            }
        }
    };
    for c in token.chars() {
        if c.is_ascii_digit() || (c == '.' || c == ',') && !digits.is_empty() {
            if !letters.is_empty() {
                out.push(std::mem::take(&mut letters));
            }
            digits.push(c);
        } else {
            flush_digits(&mut digits, &mut out);
            if c.is_alphabetic() || c == '\'' {
                letters.push(c);
            }
        }
    }
    flush_digits(&mut digits, &mut out);
    if !letters.is_empty() {
        out.push(letters);
    }
    out
}
