//! Text as people write it → the words they would say.
//!
//! One pass, driven by the tables at the top of this file: Unicode folding (curly quotes,
//! dashes, ellipses, spaces; accented letters to their base letters), then tokens split at
//! white space with their punctuation peeled off, then each token read by the first rule that
//! takes it: a word of the user lexicon as written (it wins over every other rule),
//! abbreviations decided by context (`Dr. Smith` is a title, `Elm Dr.` a place), letters with
//! periods (`U.S.`), numbers (currency with units and cents, times, decades, ordinals, years,
//! ranges, fractions, dates, units of measure, percentages) and words, hyphenated and joined
//! tokens part by part.

use super::numbers::{digit_words, number_words, ordinal_words, plain_number_words, plural};

/// How a token was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reading {
    /// An ordinary word, as written (lower case).
    Word,
    /// A word whose accented letters were folded to their base letters (`café` → cafe).
    Folded,
    /// A word of the user lexicon (`--lexicon`), taken as written before any other rule.
    UserLexicon,
    /// An abbreviation of the table (`etc.`, `Ave.`, `Prof.`).
    Abbreviation,
    /// An abbreviation read as a title because a name follows (`Dr. Smith`, `St. John`).
    Title,
    /// An abbreviation read as a place because it follows a name or number (`Elm Dr.`,
    /// `Main St.`).
    Place,
    /// Letters said one by one (`U.S.`, `a.m.`, `B2`'s B).
    Letters,
    /// A cardinal or decimal number.
    Number,
    /// Digits said one by one (telephone numbers, leading zeros).
    Digits,
    /// A four-digit number said as a year (`1990` → nineteen ninety).
    Year,
    /// A decade (`1990s`, `'90s`).
    Decade,
    /// An ordinal (`3rd`, or a day after a month).
    Ordinal,
    /// An amount of money (`$5.50`, `£3`, `€2m`, `50¢`).
    Currency,
    /// A unit of measure or a percentage after a number (`5 km`, `10%`).
    Unit,
    /// A range between two numbers (`5-10`, `1990–1995`).
    Range,
    /// A clock time (`10:30`, `5pm`).
    Time,
    /// A date (`2020-03-15`, `3/15/2020`, `March 3`).
    Date,
    /// A fraction (`1/2`, `3/4`).
    Fraction,
    /// A symbol said as a word (`&`, `+`, `#1`, `°`).
    Symbol,
    /// A Roman numeral read by what comes before it: `Henry VIII` → henry the eighth,
    /// `World War II` → world war two.
    RomanNumeral,
    /// A web or file name with dots (`example.com`).
    Dotted,
}

impl Reading {
    /// A short name, as `phones --explain` prints it.
    pub fn name(self) -> &'static str {
        match self {
            Reading::Word => "word",
            Reading::Folded => "accents folded",
            Reading::UserLexicon => "user lexicon",
            Reading::Abbreviation => "abbreviation",
            Reading::Title => "abbreviation (title before a name)",
            Reading::Place => "abbreviation (place after a name)",
            Reading::Letters => "letters",
            Reading::Number => "number",
            Reading::Digits => "digits",
            Reading::Year => "year",
            Reading::Decade => "decade",
            Reading::Ordinal => "ordinal",
            Reading::Currency => "currency",
            Reading::Unit => "unit",
            Reading::Range => "range",
            Reading::Time => "time",
            Reading::Date => "date",
            Reading::Fraction => "fraction",
            Reading::Symbol => "symbol",
            Reading::RomanNumeral => "Roman numeral",
            Reading::Dotted => "dotted name",
        }
    }
}

/// One word to say.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NormWord {
    /// The word, lower case (a letter's name for a spelled letter: `u`).
    pub text: String,
    /// Whether it is a letter said by its name (`U.S.` → u, s).
    pub letter: bool,
}

/// One token of the text and how it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// The token as written (several tokens when a rule took the next ones too, as in
    /// `5 km`).
    pub written: String,
    /// The words it is said as (none for a token with nothing to say).
    pub words: Vec<NormWord>,
    /// The rules that read it, in order (one for most tokens; a joined token such as
    /// `3rd-place` has one a part).
    pub how: Vec<Reading>,
    /// Whether a phrase break (punctuation) follows it.
    pub break_after: bool,
}

/// What the normaliser may ask of the lexicons.
pub(crate) struct Knows<'a> {
    /// Whether the user lexicon has the word (as written, lower case).
    pub user: &'a dyn Fn(&str) -> bool,
    /// Whether the dictionary (user lexicon included) has the word.
    pub lexicon: &'a dyn Fn(&str) -> bool,
    /// The text is written in capitals throughout (a caption): its short unknown words are
    /// names and words, not acronyms. [`normalise`] works this out from the text.
    shouted: bool,
}

impl<'a> Knows<'a> {
    /// What the lexicons know: `user` (the user lexicon) and `lexicon` (the dictionary, user
    /// lexicon included).
    pub fn new(user: &'a dyn Fn(&str) -> bool, lexicon: &'a dyn Fn(&str) -> bool) -> Self {
        Knows {
            user,
            lexicon,
            shouted: false,
        }
    }
}

/// Whether `text` is written in capitals throughout: at least two words, and nine letters
/// in ten of them capitals.
fn is_shouted(text: &str) -> bool {
    let words = text
        .split_whitespace()
        .filter(|w| w.chars().any(char::is_alphabetic));
    let (mut upper, mut letters) = (0usize, 0usize);
    for c in text.chars().filter(|c| c.is_alphabetic()) {
        letters += 1;
        upper += usize::from(c.is_uppercase());
    }
    words.count() >= 2 && upper * 10 >= letters * 9
}

// ---------------------------------------------------------------------------------------
// Tables.

/// Characters folded before anything else: quotes, dashes, ellipses, spaces.
const PUNCTUATION_FOLDS: &[(char, &str)] = &[
    ('‘', "'"),
    ('’', "'"),
    ('‚', "'"),
    ('‛', "'"),
    ('′', "'"),
    ('`', "'"),
    ('´', "'"),
    ('“', "\""),
    ('”', "\""),
    ('„', "\""),
    ('‟', "\""),
    ('″', "\""),
    ('«', "\""),
    ('»', "\""),
    ('‐', "-"),
    ('‑', "-"),
    ('‒', "-"),
    ('–', "-"),
    ('−', "-"),
    ('—', " — "),
    ('―', " — "),
    ('…', " … "),
    ('\u{a0}', " "),
    ('\u{2009}', " "),
    ('\u{202f}', " "),
    ('\u{200b}', ""),
    ('\u{ad}', ""),
    ('⁄', "/"),
    ('×', " times "),
];

/// Accented letters (lower case) and the letters they fold to; combining marks
/// (U+0300–U+036F) are dropped.
const LETTER_FOLDS: &[(&str, &str)] = &[
    ("àáâãäåāăą", "a"),
    ("çćĉċč", "c"),
    ("ďđ", "d"),
    ("èéêëēĕėęě", "e"),
    ("ĝğġģ", "g"),
    ("ĥħ", "h"),
    ("ìíîïĩīĭįı", "i"),
    ("ĵ", "j"),
    ("ķ", "k"),
    ("ĺļľŀł", "l"),
    ("ñńņňŉ", "n"),
    ("òóôõöøōŏő", "o"),
    ("ŕŗř", "r"),
    ("śŝşšș", "s"),
    ("ţťŧț", "t"),
    ("ùúûüũūŭůűų", "u"),
    ("ŵ", "w"),
    ("ýÿŷ", "y"),
    ("źżž", "z"),
    ("æ", "ae"),
    ("œ", "oe"),
    ("ß", "ss"),
    ("þ", "th"),
    ("ð", "d"),
];

/// How an abbreviation of the table is read.
#[derive(Clone, Copy, Debug)]
enum Abbr {
    /// Always these words.
    Fixed(&'static str),
    /// A title before a capitalised name, a place after a capitalised word or a number,
    /// else the third.
    TitleOrPlace(&'static str, &'static str, &'static str),
    /// These words before a number, else the word as written.
    BeforeNumber(&'static str),
}

/// Abbreviations: the written form (lower case, without its period), whether it needs the
/// period to be read so, and how it is read.
const ABBREVIATIONS: &[(&str, bool, Abbr)] = &[
    ("dr", false, Abbr::TitleOrPlace("doctor", "drive", "doctor")),
    ("st", false, Abbr::TitleOrPlace("saint", "street", "street")),
    ("mr", false, Abbr::Fixed("mister")),
    ("mrs", false, Abbr::Fixed("missus")),
    ("ms", false, Abbr::Fixed("miz")),
    ("messrs", false, Abbr::Fixed("messieurs")),
    ("prof", false, Abbr::Fixed("professor")),
    ("mt", false, Abbr::Fixed("mount")),
    ("ft", true, Abbr::Fixed("fort")),
    ("jr", false, Abbr::Fixed("junior")),
    ("sr", false, Abbr::Fixed("senior")),
    ("gen", true, Abbr::Fixed("general")),
    ("capt", false, Abbr::Fixed("captain")),
    ("lt", true, Abbr::Fixed("lieutenant")),
    ("sgt", false, Abbr::Fixed("sergeant")),
    ("col", true, Abbr::Fixed("colonel")),
    ("rev", true, Abbr::Fixed("reverend")),
    ("gov", true, Abbr::Fixed("governor")),
    ("sen", true, Abbr::Fixed("senator")),
    ("rep", true, Abbr::Fixed("representative")),
    ("pres", true, Abbr::Fixed("president")),
    ("supt", false, Abbr::Fixed("superintendent")),
    ("ave", false, Abbr::Fixed("avenue")),
    ("blvd", false, Abbr::Fixed("boulevard")),
    ("rd", true, Abbr::Fixed("road")),
    ("ln", true, Abbr::Fixed("lane")),
    ("hwy", false, Abbr::Fixed("highway")),
    ("pkwy", false, Abbr::Fixed("parkway")),
    ("apt", false, Abbr::Fixed("apartment")),
    ("ste", true, Abbr::Fixed("suite")),
    ("no", true, Abbr::BeforeNumber("number")),
    ("nos", true, Abbr::BeforeNumber("numbers")),
    ("vol", true, Abbr::Fixed("volume")),
    ("ch", true, Abbr::Fixed("chapter")),
    ("p", true, Abbr::BeforeNumber("page")),
    ("pp", true, Abbr::BeforeNumber("pages")),
    ("fig", true, Abbr::Fixed("figure")),
    ("vs", false, Abbr::Fixed("versus")),
    ("etc", false, Abbr::Fixed("et cetera")),
    ("e.g", false, Abbr::Fixed("for example")),
    ("i.e", false, Abbr::Fixed("that is")),
    ("approx", false, Abbr::Fixed("approximately")),
    ("dept", false, Abbr::Fixed("department")),
    ("est", true, Abbr::Fixed("established")),
    ("inc", true, Abbr::Fixed("incorporated")),
    ("ltd", true, Abbr::Fixed("limited")),
    ("co", true, Abbr::Fixed("company")),
    ("corp", true, Abbr::Fixed("corporation")),
    ("ph.d", false, Abbr::Fixed("p h d")),
    ("jan", true, Abbr::Fixed("january")),
    ("feb", true, Abbr::Fixed("february")),
    ("mar", true, Abbr::Fixed("march")),
    ("apr", true, Abbr::Fixed("april")),
    ("jun", true, Abbr::Fixed("june")),
    ("jul", true, Abbr::Fixed("july")),
    ("aug", true, Abbr::Fixed("august")),
    ("sep", true, Abbr::Fixed("september")),
    ("sept", true, Abbr::Fixed("september")),
    ("oct", true, Abbr::Fixed("october")),
    ("nov", true, Abbr::Fixed("november")),
    ("dec", true, Abbr::Fixed("december")),
    ("mon", true, Abbr::Fixed("monday")),
    ("tue", true, Abbr::Fixed("tuesday")),
    ("tues", true, Abbr::Fixed("tuesday")),
    ("wed", true, Abbr::Fixed("wednesday")),
    ("thu", true, Abbr::Fixed("thursday")),
    ("thurs", true, Abbr::Fixed("thursday")),
    ("fri", true, Abbr::Fixed("friday")),
    ("sat", true, Abbr::Fixed("saturday")),
    ("sun", true, Abbr::Fixed("sunday")),
];

/// Capitalised words that are letters to spell, not the word they look like.
const SPELLED_CAPITALS: &[&str] = &["US"];

/// Whether `core` is an acronym to spell: all capital ASCII letters, short
/// ([`super::SPELLED_ACRONYM_LETTERS`]), unknown to the lexicons (`NASA` and `FBI` are in the
/// dictionary, as one says them), in a text that is not written in capitals throughout
/// (`ELON MUSK` is a name). A Roman numeral that [`roman_numeral`] does not read from its
/// context is spelled too (`an IV drip`, `size XL`).
fn is_unknown_acronym(core: &str, knows: &Knows) -> bool {
    !knows.shouted && !(knows.lexicon)(&core.to_lowercase()) && is_spelled_capitals(core)
}

/// Whether `word`, were no lexicon to have it, is letters to spell: all capital ASCII
/// letters, short ([`super::SPELLED_ACRONYM_LETTERS`]), and not a word one could say
/// ([`is_sayable`]: `COVID` is said, `XKCD` spelled). The normaliser and the words of a
/// words-only label tier both ask this.
pub(crate) fn is_spelled_capitals(word: &str) -> bool {
    super::SPELLED_ACRONYM_LETTERS.contains(&word.len())
        && word.chars().all(|c| c.is_ascii_uppercase())
        && !is_sayable(word)
}

/// Consonant clusters an English word may start with.
const ONSETS: &[&str] = &[
    "b", "bl", "br", "c", "ch", "cl", "cr", "d", "dr", "f", "fl", "fr", "g", "gl", "gr", "h", "j",
    "k", "kl", "kn", "kr", "l", "m", "n", "p", "ph", "pl", "pr", "q", "r", "s", "sc", "sch", "scr",
    "sh", "sk", "sl", "sm", "sn", "sp", "spl", "spr", "squ", "st", "str", "sw", "t", "th", "thr",
    "tr", "tw", "v", "w", "wh", "wr", "y", "z",
];

/// Consonant clusters an English word may end with.
const CODAS: &[&str] = &[
    "b", "c", "ch", "ck", "ct", "d", "f", "ft", "g", "k", "l", "ld", "lf", "lk", "lm", "lp", "lt",
    "m", "mp", "n", "nd", "ng", "nk", "nt", "p", "pt", "r", "rb", "rd", "rk", "rm", "rn", "rp",
    "rt", "s", "sh", "sk", "sp", "st", "t", "th", "ts", "v", "w", "x", "z",
];

/// Whether a capitalised word of four letters or more could be said as a word (`COVID`,
/// `NATO`, `SCUBA`): a vowel and a consonant, a start and an end English words have, and no
/// three consonants together inside; else it is letters (`XKCD`, `LMFAO`, `ESPN`, `JPEG`,
/// `NAACP`, `IEEE`). Shorter ones are letters (`NY`, `ICU`).
fn is_sayable(word: &str) -> bool {
    let w = word.to_ascii_lowercase();
    if w.len() < 4 {
        return false;
    }
    let vowel = |i: usize, c: char| "aeiou".contains(c) || c == 'y' && i > 0;
    let kinds: Vec<bool> = w.chars().enumerate().map(|(i, c)| vowel(i, c)).collect();
    let Some(first_vowel) = kinds.iter().position(|&v| v) else {
        return false;
    };
    let last_vowel = kinds.iter().rposition(|&v| v).unwrap_or(0);
    if kinds.iter().all(|&v| v) {
        return false;
    }
    let onset = &w[..first_vowel];
    let coda = &w[last_vowel + 1..];
    let inner_run = kinds[first_vowel..=last_vowel]
        .split(|&v| v)
        .map(<[bool]>::len)
        .max()
        .unwrap_or(0);
    (onset.is_empty() || ONSETS.contains(&onset))
        && (coda.is_empty() || CODAS.contains(&coda))
        && inner_run < 3
}

/// Words after which a Roman numeral is a cardinal number (`World War II`, `Chapter IV`,
/// `Type II`).
const CARDINAL_NUMERAL_AFTER: &[&str] = &[
    "act", "book", "chapter", "class", "episode", "grade", "level", "part", "phase", "round",
    "scene", "season", "section", "stage", "type", "vol", "volume", "war",
];

/// Names that monarchs and popes share, after which a Roman numeral is an ordinal with
/// `the`: `Henry VIII` → henry the eighth, `John Paul II` → john paul the second.
const REGNAL_NAMES: &[&str] = &[
    "alexander",
    "alfonso",
    "amenhotep",
    "anne",
    "benedict",
    "boniface",
    "carl",
    "carlos",
    "catherine",
    "charles",
    "christian",
    "clement",
    "constantine",
    "david",
    "edward",
    "elizabeth",
    "felipe",
    "ferdinand",
    "francis",
    "frederick",
    "george",
    "gregory",
    "gustav",
    "gustavus",
    "haakon",
    "harald",
    "henry",
    "innocent",
    "ivan",
    "james",
    "john",
    "juan",
    "karl",
    "leo",
    "leopold",
    "louis",
    "ludwig",
    "mary",
    "nicholas",
    "olaf",
    "otto",
    "paul",
    "peter",
    "philip",
    "pius",
    "ptolemy",
    "rama",
    "ramesses",
    "richard",
    "robert",
    "thutmose",
    "umberto",
    "urban",
    "victor",
    "wilhelm",
    "william",
];

/// Words that open a sentence before a noun, so that a Roman numeral after them is letters
/// (`The IV was removed`, `My XL shirt`), not a number.
const SENTENCE_OPENERS: &[&str] = &[
    "a", "an", "any", "each", "every", "her", "his", "its", "my", "no", "our", "some", "that",
    "the", "their", "these", "this", "those", "your",
];

/// Whether `s` has a lower-case letter (a word written `Rocky`, not `ICU`).
fn has_lower(s: &str) -> bool {
    s.chars().any(char::is_lowercase)
}

/// The words of the Roman numeral `c` read from the word before it (`cs[i - 1]`, with no
/// pause between, the period of `Vol.` aside):
/// - a cardinal after one of [`CARDINAL_NUMERAL_AFTER`] (`World War I` too, when that
///   word is capitalised and not the sentence's first, since `the war I fought` and `Part I
///   think` have the pronoun; never a lone `I` in text written in capitals throughout);
/// - the ordinal with `the` after a monarch's name (`Henry V`, but not `Elizabeth I`: `Tell
///   Elizabeth I said` has the pronoun; nor an initial, `Robert X. Cringely`);
/// - a cardinal after any other word written with capitals and small letters (`Rocky II`,
///   `Apollo XIII`), of two letters or more (`Malcolm X`); as the sentence's first word, not
///   one of [`SENTENCE_OPENERS`] (`The IV was removed` is spelled) and not before a numeral
///   the dictionary has as a word (`Use VI`); in text written in capitals throughout, after
///   any word but the first, unless the dictionary has the numeral (`PRESIDENT XI`).
///
/// Only numerals of I, V and X (1 to 39) are read, so `DC` and `CV` are left to the other
/// rules; `'s` after the numeral is kept (`Henry VIII's` → the eighth's). A name's
/// generation (`John Smith III`) is read as a cardinal. Otherwise `None`.
fn roman_numeral(cs: &[Chunk], i: usize, knows: &Knows) -> Option<Vec<NormWord>> {
    let c = &cs[i];
    let (core, possessive) = match c.core.strip_suffix("'s") {
        Some(stem) => (stem, true),
        None => (c.core.as_str(), false),
    };
    if core.is_empty() || !core.chars().all(|ch| matches!(ch, 'I' | 'V' | 'X')) {
        return None;
    }
    let n = roman_value(core)? as u64;
    let prev = &cs[i.checked_sub(1)?];
    let before = prev.core.to_lowercase();
    let pause = if before == "vol" {
        prev.break_after_ignoring_period()
    } else {
        prev.break_after
    };
    if pause {
        return None;
    }
    let single = core.len() == 1;
    let first = prev.sentence_start;
    let mut ws = if CARDINAL_NUMERAL_AFTER.contains(&before.as_str())
        && (!single || is_capitalised(&prev.core) && !first && !(knows.shouted && core == "I"))
    {
        strings(number_words(n, false))
    } else if !is_capitalised(&prev.core) || core == "I" {
        return None;
    } else if REGNAL_NAMES.contains(&before.as_str()) {
        // `Henry V. Smith`: an initial.
        let initial = single
            && c.trail.starts_with('.')
            && cs.get(i + 1).is_some_and(|next| is_capitalised(&next.core));
        if initial {
            return None;
        }
        let mut ws = words("the");
        ws.extend(strings(ordinal_words(n)));
        ws
    } else if single
        || first
            && (SENTENCE_OPENERS.contains(&before.as_str())
                || (knows.lexicon)(&core.to_lowercase()))
    {
        return None;
    } else if knows.shouted {
        if (knows.lexicon)(&core.to_lowercase()) {
            return None;
        }
        strings(number_words(n, false))
    } else if has_lower(&prev.core) {
        strings(number_words(n, false))
    } else {
        return None;
    };
    if possessive {
        if let Some(last) = ws.last_mut() {
            last.text.push_str("'s");
        }
    }
    Some(ws)
}

/// The value of a Roman numeral in its usual form (`IV`, `VIII`, `XLII`, `MCMXC`).
fn roman_value(s: &str) -> Option<u32> {
    let value = |c: char| match c {
        'I' => Some(1),
        'V' => Some(5),
        'X' => Some(10),
        'L' => Some(50),
        'C' => Some(100),
        'D' => Some(500),
        'M' => Some(1000),
        _ => None,
    };
    let digits = s.chars().map(value).collect::<Option<Vec<u32>>>()?;
    let mut total = 0u32;
    for (i, &d) in digits.iter().enumerate() {
        if digits.get(i + 1).is_some_and(|&n| n > d) {
            total = total.wrapping_sub(d);
        } else {
            total = total.wrapping_add(d);
        }
    }
    // The usual form is the one the value writes back to.
    ((1..4000).contains(&total) && to_roman(total) == s).then_some(total)
}

/// `n` (1–3999) in Roman numerals.
fn to_roman(mut n: u32) -> String {
    const TABLE: [(u32, &str); 13] = [
        (1000, "M"),
        (900, "CM"),
        (500, "D"),
        (400, "CD"),
        (100, "C"),
        (90, "XC"),
        (50, "L"),
        (40, "XL"),
        (10, "X"),
        (9, "IX"),
        (5, "V"),
        (4, "IV"),
        (1, "I"),
    ];
    let mut out = String::new();
    for (v, s) in TABLE {
        while n >= v {
            out.push_str(s);
            n -= v;
        }
    }
    out
}

/// Month names, for dates (`March 3` → march third).
const MONTHS: &[&str] = &[
    "january",
    "february",
    "march",
    "april",
    "may",
    "june",
    "july",
    "august",
    "september",
    "october",
    "november",
    "december",
];

/// Currency symbols: the symbol, the unit (one, many), its hundredth (one, many; empty
/// when amounts are not said in hundredths), and whether the hundredths after whole units
/// are said with `and` and their name (`five dollars and fifty cents`) or bare (`seven
/// pounds fifty`).
const CURRENCIES: &[(char, &str, &str, &str, &str, bool)] = &[
    ('$', "dollar", "dollars", "cent", "cents", true),
    ('£', "pound", "pounds", "penny", "pence", false),
    ('€', "euro", "euros", "cent", "cents", false),
    ('¥', "yen", "yen", "", "", true),
    ('₹', "rupee", "rupees", "paisa", "paise", true),
];

/// Scale words and the suffixes that stand for them after an amount of money (`$5m`).
const SCALES: &[(&str, &str)] = &[
    ("thousand", "thousand"),
    ("million", "million"),
    ("billion", "billion"),
    ("trillion", "trillion"),
    ("k", "thousand"),
    ("m", "million"),
    ("mn", "million"),
    ("bn", "billion"),
    ("b", "billion"),
    ("tn", "trillion"),
];

/// Units of measure after a number: as written (matched exactly, then in lower case),
/// singular, plural.
const UNITS: &[(&str, &str, &str)] = &[
    ("%", "percent", "percent"),
    ("percent", "percent", "percent"),
    ("km", "kilometer", "kilometers"),
    ("m", "meter", "meters"),
    ("cm", "centimeter", "centimeters"),
    ("mm", "millimeter", "millimeters"),
    ("kg", "kilogram", "kilograms"),
    ("g", "gram", "grams"),
    ("mg", "milligram", "milligrams"),
    ("lb", "pound", "pounds"),
    ("lbs", "pound", "pounds"),
    ("oz", "ounce", "ounces"),
    ("ft", "foot", "feet"),
    ("yd", "yard", "yards"),
    ("mi", "mile", "miles"),
    ("mph", "mile per hour", "miles per hour"),
    ("km/h", "kilometer per hour", "kilometers per hour"),
    ("kph", "kilometer per hour", "kilometers per hour"),
    ("ml", "milliliter", "milliliters"),
    ("L", "liter", "liters"),
    ("kb", "kilobyte", "kilobytes"),
    ("mb", "megabyte", "megabytes"),
    ("gb", "gigabyte", "gigabytes"),
    ("tb", "terabyte", "terabytes"),
    ("hz", "hertz", "hertz"),
    ("khz", "kilohertz", "kilohertz"),
    ("mhz", "megahertz", "megahertz"),
    ("ghz", "gigahertz", "gigahertz"),
    ("kw", "kilowatt", "kilowatts"),
    ("kwh", "kilowatt hour", "kilowatt hours"),
    ("hr", "hour", "hours"),
    ("hrs", "hour", "hours"),
    ("min", "minute", "minutes"),
    ("mins", "minute", "minutes"),
    ("sec", "second", "seconds"),
    ("secs", "second", "seconds"),
    ("ms", "millisecond", "milliseconds"),
    ("°c", "degree celsius", "degrees celsius"),
    ("°f", "degree fahrenheit", "degrees fahrenheit"),
    ("°", "degree", "degrees"),
];

/// Symbols said as words when they stand alone or start a token.
const SYMBOLS: &[(&str, &str)] = &[
    ("&", "and"),
    ("+", "plus"),
    ("=", "equals"),
    ("@", "at"),
    ("%", "percent"),
    ("°", "degrees"),
    ("~", "about"),
];

/// Small fractions said with their ordinal: denominator ↦ (one, many).
const FRACTIONS: &[(u64, &str, &str)] = &[
    (2, "half", "halves"),
    (3, "third", "thirds"),
    (4, "quarter", "quarters"),
    (5, "fifth", "fifths"),
    (6, "sixth", "sixths"),
    (8, "eighth", "eighths"),
    (10, "tenth", "tenths"),
];

/// Punctuation that ends a phrase (a pause) when it follows a token.
const BREAKS: &[char] = &[
    '.', ',', ';', ':', '!', '?', '(', ')', '"', '—', '…', '[', ']',
];
/// Punctuation peeled off the start of a token.
const LEADING: &[char] = &['"', '(', '[', '{', '¿', '¡', '*', '_', '<'];
/// Punctuation peeled off the end of a token.
const TRAILING: &[char] = &[
    '.', ',', ';', ':', '!', '?', ')', ']', '}', '"', '\'', '*', '_', '>',
];
/// Characters kept inside tokens; anything else separates them.
const KEPT: &str = "'-.,;:!?()[]{}\"$£€¥₹¢%°/&+#@=~*_<>—…";

// ---------------------------------------------------------------------------------------
// Folding.

/// The text with quotes, dashes, ellipses and odd spaces folded (`PUNCTUATION_FOLDS`) and
/// every character that is neither kept punctuation nor a letter or digit made a space.
fn fold_punctuation(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if let Some((_, to)) = PUNCTUATION_FOLDS.iter().find(|(f, _)| *f == c) {
            out.push_str(to);
        } else if c.is_alphanumeric() || c.is_whitespace() || KEPT.contains(c) || is_mark(c) {
            out.push(c);
        } else {
            out.push(' ');
        }
    }
    // A run of dots or dashes between words is a pause, not part of a word.
    out.replace("...", " … ").replace("--", " — ")
}

fn is_mark(c: char) -> bool {
    ('\u{300}'..='\u{36f}').contains(&c)
}

/// A word with its accented letters folded (`naïve` → naive), lower case.
pub(crate) fn fold_letters(word: &str) -> String {
    let mut out = String::with_capacity(word.len());
    for c in word.chars().flat_map(char::to_lowercase) {
        if is_mark(c) {
            continue;
        }
        match LETTER_FOLDS.iter().find(|(from, _)| from.contains(c)) {
            Some((_, to)) => out.push_str(to),
            None => out.push(c),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// Tokens.

/// A white-space-separated piece of text with its punctuation peeled off.
#[derive(Clone, Debug)]
struct Chunk {
    written: String,
    core: String,
    /// The punctuation after the core.
    trail: String,
    /// Punctuation (after it, or standing alone after it) ends a phrase.
    break_after: bool,
    /// The first token of a sentence.
    sentence_start: bool,
}

fn chunks(text: &str) -> Vec<Chunk> {
    let folded = fold_punctuation(text);
    let mut out: Vec<Chunk> = Vec::new();
    let mut sentence_start = true;
    for raw in folded.split_whitespace() {
        let lead_end = raw
            .char_indices()
            .find(|&(i, c)| {
                !(LEADING.contains(&c)
                    || c == '\'' && !raw[i + 1..].starts_with(|d: char| d.is_ascii_digit()))
            })
            .map_or(raw.len(), |(i, _)| i);
        let lead = &raw[..lead_end];
        let rest = &raw[lead_end..];
        let core_end = rest
            .char_indices()
            .rev()
            .find(|&(_, c)| !TRAILING.contains(&c))
            .map_or(0, |(i, c)| i + c.len_utf8());
        let (core, trail) = rest.split_at(core_end);
        if lead.contains(BREAKS) {
            if let Some(last) = out.last_mut() {
                last.break_after = true;
            }
        }
        if core.is_empty()
            || !core
                .chars()
                .any(|c| c.is_alphanumeric() || "$£€¥₹¢%&+=@#°~".contains(c))
        {
            // Punctuation alone (or a stray dash): a pause after the token before.
            if raw.contains(BREAKS) || raw.contains('-') {
                if let Some(last) = out.last_mut() {
                    last.break_after = true;
                }
            }
            if raw.contains(['.', '!', '?', '…']) {
                sentence_start = true;
            }
            continue;
        }
        out.push(Chunk {
            written: raw.to_string(),
            core: core.to_string(),
            trail: trail.to_string(),
            break_after: trail.contains(BREAKS),
            sentence_start,
        });
        sentence_start =
            trail.contains(['!', '?', '…']) || trail.contains('.') && !is_abbreviation(core);
    }
    out
}

fn is_abbreviation(core: &str) -> bool {
    let l = core.to_lowercase();
    ABBREVIATIONS.iter().any(|(k, _, _)| *k == l) || letters_with_periods(core).is_some()
}

/// `U.S` or `a.m` (the last period already peeled off): the letters, when every part
/// between periods is one letter and there are at least two.
fn letters_with_periods(core: &str) -> Option<Vec<char>> {
    let parts: Vec<&str> = core.split('.').collect();
    if parts.len() < 2 {
        return None;
    }
    let mut out = Vec::new();
    for p in parts {
        let mut cs = p.chars();
        match (cs.next(), cs.next()) {
            (Some(c), None) if c.is_alphabetic() => out.push(c),
            _ => return None,
        }
    }
    Some(out)
}

fn words(s: &str) -> Vec<NormWord> {
    s.split_whitespace()
        .map(|w| NormWord {
            text: w.to_string(),
            letter: false,
        })
        .collect()
}

fn strings(v: Vec<String>) -> Vec<NormWord> {
    v.into_iter()
        .map(|text| NormWord {
            text,
            letter: false,
        })
        .collect()
}

fn letters(cs: impl IntoIterator<Item = char>) -> Vec<NormWord> {
    cs.into_iter()
        .map(|c| NormWord {
            text: fold_letters(&c.to_string()),
            letter: true,
        })
        .collect()
}

fn is_capitalised(s: &str) -> bool {
    s.chars().next().is_some_and(char::is_uppercase)
}

fn starts_with_digit(s: &str) -> bool {
    s.trim_start_matches(['#', '$', '£', '€'])
        .starts_with(|c: char| c.is_ascii_digit())
}

fn month_of(word: &str) -> Option<usize> {
    let l = word.to_lowercase();
    let l = l.trim_end_matches('.');
    MONTHS.iter().position(|m| *m == l).or_else(|| {
        ABBREVIATIONS.iter().find_map(|(k, _, a)| match a {
            Abbr::Fixed(w) if *k == l => MONTHS.iter().position(|m| m == w),
            _ => None,
        })
    })
}

/// The text's tokens, read.
pub(crate) fn normalise(text: &str, knows: &Knows) -> Vec<Token> {
    let knows = &Knows {
        user: knows.user,
        lexicon: knows.lexicon,
        shouted: is_shouted(text),
    };
    let cs = chunks(text);
    let mut out = Vec::new();
    let mut i = 0;
    while i < cs.len() {
        let (mut tok, used) = read_chunk(&cs, i, knows);
        let used = used.max(1);
        tok.written = cs[i..i + used]
            .iter()
            .map(|c| c.written.as_str())
            .collect::<Vec<_>>()
            .join(" ");
        out.push(tok);
        i += used;
    }
    out
}

fn token(words: Vec<NormWord>, how: Reading, break_after: bool) -> Token {
    Token {
        written: String::new(),
        words,
        how: vec![how],
        break_after,
    }
}

/// Reads the chunk at `i` (and any that follow and belong to it): the token and how many
/// chunks it took.
fn read_chunk(cs: &[Chunk], i: usize, knows: &Knows) -> (Token, usize) {
    let c = &cs[i];
    let prev = i.checked_sub(1).map(|k| &cs[k]);
    let next = cs.get(i + 1);
    let period = c.trail.starts_with('.');
    let lower = c.core.to_lowercase();
    // The user lexicon wins over every rule.
    let with_period = format!("{lower}.");
    for key in [period.then_some(with_period.as_str()), Some(lower.as_str())]
        .into_iter()
        .flatten()
    {
        if (knows.user)(key) {
            let brk = if key.ends_with('.') && period {
                c.trail[1..].contains(BREAKS) || abbreviation_ends_sentence(next)
            } else {
                c.break_after
            };
            return (
                token(
                    vec![NormWord {
                        text: key.to_string(),
                        letter: false,
                    }],
                    Reading::UserLexicon,
                    brk,
                ),
                1,
            );
        }
    }
    // Abbreviations.
    let next_is_name =
        next.is_some_and(|n| is_capitalised(&n.core) && !c.break_after_ignoring_period());
    if let Some((_, _, abbr)) = ABBREVIATIONS
        .iter()
        .find(|(k, needs_period, _)| *k == lower && (period || !needs_period))
    {
        let after_name = prev.is_some_and(|p| {
            !p.break_after
                && (is_capitalised(&p.core) && !p.sentence_start
                    || p.core.starts_with(|ch: char| ch.is_ascii_digit()))
        });
        let read = match *abbr {
            Abbr::Fixed(w) => Some((words(w), Reading::Abbreviation)),
            Abbr::TitleOrPlace(title, place, default) => Some(if after_name {
                (words(place), Reading::Place)
            } else if next_is_name {
                (words(title), Reading::Title)
            } else {
                (words(default), Reading::Abbreviation)
            }),
            Abbr::BeforeNumber(w) => next
                .filter(|n| starts_with_digit(&n.core))
                .map(|_| (words(w), Reading::Abbreviation)),
        };
        if let Some((ws, how)) = read {
            let title = matches!(how, Reading::Title)
                || matches!(abbr, Abbr::Fixed(_)) && next_is_name && !after_name;
            let brk = if period {
                c.trail[1..].contains(BREAKS) || !title && abbreviation_ends_sentence(next)
            } else {
                c.break_after
            };
            return (token(ws, how, brk), 1);
        }
    }
    if period {
        if let Some(ls) = letters_with_periods(&c.core) {
            let brk = c.trail[1..].contains(BREAKS) || abbreviation_ends_sentence(next);
            return (token(letters(ls), Reading::Letters, brk), 1);
        }
    }
    if let Some(ls) = letters_with_periods(&c.core) {
        return (token(letters(ls), Reading::Letters, c.break_after), 1);
    }
    // Numbers and money.
    if c.core.chars().any(|ch| ch.is_ascii_digit()) {
        return read_numeric(cs, i, knows);
    }
    if let Some(ws) = roman_numeral(cs, i, knows) {
        return (token(ws, Reading::RomanNumeral, c.break_after), 1);
    }
    // Words, symbols, joined words.
    let (ws, how) = read_wordish(&c.core, knows);
    (
        Token {
            written: String::new(),
            words: ws,
            how,
            break_after: c.break_after,
        },
        1,
    )
}

impl Chunk {
    /// Whether punctuation other than one period follows.
    fn break_after_ignoring_period(&self) -> bool {
        let t = self.trail.strip_prefix('.').unwrap_or(&self.trail);
        t.contains(BREAKS)
    }
}

/// After an abbreviation's own period, whether the sentence ends: the next token starts with
/// a capital (or there is none).
fn abbreviation_ends_sentence(next: Option<&Chunk>) -> bool {
    next.is_some_and(|n| is_capitalised(&n.core))
}

/// A weekday or month, written out or abbreviated (`Fri.`, `Jan`, `March`): its name.
fn day_or_month(s: &str) -> Option<&'static str> {
    let l = s.trim_end_matches('.').to_lowercase();
    if let Some(m) = MONTHS.iter().find(|m| **m == l) {
        return Some(m);
    }
    ABBREVIATIONS.iter().find_map(|(k, _, a)| match a {
        Abbr::Fixed(w) if *k == l && (MONTHS.contains(w) || w.ends_with("day")) => Some(*w),
        _ => None,
    })
}

/// Words and symbols: `café`, `well-made`, `and/or`, `example.com`, `&`.
fn read_wordish(core: &str, knows: &Knows) -> (Vec<NormWord>, Vec<Reading>) {
    if let Some((_, w)) = SYMBOLS.iter().find(|(s, _)| *s == core) {
        return (words(w), vec![Reading::Symbol]);
    }
    if SPELLED_CAPITALS.contains(&core) || is_unknown_acronym(core, knows) {
        return (letters(core.chars()), vec![Reading::Letters]);
    }
    // `Mon.–Fri.`, `Jan-Mar`: a span of days or months.
    if let Some((a, b)) = core.split_once('-') {
        if let (Some(x), Some(y)) = (day_or_month(a), day_or_month(b)) {
            let mut ws = words(x);
            ws.extend(words("to"));
            ws.extend(words(y));
            return (ws, vec![Reading::Date]);
        }
    }
    let lower = fold_letters(core);
    let trimmed = lower.trim_matches(|c: char| c == '\'' || c == '-');
    // A word, or words joined by hyphens (`well-made`: one word, said part by part when the
    // dictionary does not have it whole).
    let joined_letters = !trimmed.is_empty()
        && trimmed
            .split('-')
            .all(|p| !p.is_empty() && p.chars().all(|c| c.is_alphabetic() || c == '\''));
    if joined_letters
        || (knows.lexicon)(trimmed) && !trimmed.contains(['/', '&', '+', '#', '@', '='])
    {
        let how = if lower == core.to_lowercase() {
            Reading::Word
        } else {
            Reading::Folded
        };
        return (
            vec![NormWord {
                text: trimmed.to_string(),
                letter: false,
            }],
            vec![how],
        );
    }
    // Split at the joining characters and read each part.
    let mut ws = Vec::new();
    let mut how = Vec::new();
    let mut part = String::new();
    let push_part = |part: &mut String, ws: &mut Vec<NormWord>, how: &mut Vec<Reading>| {
        if part.is_empty() {
            return;
        }
        let p = std::mem::take(part);
        if p.chars().any(|c| c.is_ascii_digit()) {
            let (w, h) = read_number_atom(&p).unwrap_or_else(|| mixed(&p));
            ws.extend(w);
            how.push(h);
        } else {
            let (w, h) = read_wordish(&p, knows);
            ws.extend(w);
            how.extend(h);
        }
    };
    let mut chars = core.chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '-' | '/' | '_' | '~' | '*' | '<' | '>' => push_part(&mut part, &mut ws, &mut how),
            '.' if part.chars().all(|c| c.is_ascii_digit())
                && !part.is_empty()
                && chars.peek().is_some_and(|c| c.is_ascii_digit()) =>
            {
                part.push(ch); // 4.5-magnitude
            }
            '.' => {
                push_part(&mut part, &mut ws, &mut how);
                if chars.peek().is_some_and(|c| c.is_alphanumeric()) && !ws.is_empty() {
                    ws.push(NormWord {
                        text: "dot".into(),
                        letter: false,
                    });
                    how.push(Reading::Dotted);
                }
            }
            // A symbol inside a word (`R&D`, `2+2`) is said; a run of symbols alone is not.
            c if SYMBOLS.iter().any(|(s, _)| s.starts_with(c))
                && c != '\''
                && core.chars().any(char::is_alphanumeric) =>
            {
                push_part(&mut part, &mut ws, &mut how);
                if let Some((_, w)) = SYMBOLS.iter().find(|(s, _)| s.starts_with(c)) {
                    ws.extend(words(w));
                    how.push(Reading::Symbol);
                }
            }
            c if c.is_alphanumeric() || c == '\'' || is_mark(c) => part.push(c),
            _ => push_part(&mut part, &mut ws, &mut how),
        }
    }
    push_part(&mut part, &mut ws, &mut how);
    how.dedup();
    (ws, how)
}

/// A token of letters and digits mixed (`B2`, `MP3`, `4x4`): letter runs as words (one
/// letter by its name), digit runs as numbers.
fn mixed(s: &str) -> (Vec<NormWord>, Reading) {
    let mut out = Vec::new();
    let mut run = String::new();
    let mut digits = false;
    let flush = |run: &mut String, digits: bool, out: &mut Vec<NormWord>| {
        if run.is_empty() {
            return;
        }
        let r = std::mem::take(run);
        if digits {
            out.extend(strings(
                plain_number_words(&r).unwrap_or_else(|| digit_words(&r)),
            ));
        } else if r.chars().count() == 1 {
            out.extend(letters(r.chars()));
        } else {
            out.push(NormWord {
                text: fold_letters(&r),
                letter: false,
            });
        }
    };
    for c in s.chars() {
        if c.is_ascii_digit() || (c == '.' || c == ',') && digits && !run.is_empty() {
            if !digits {
                flush(&mut run, digits, &mut out);
                digits = true;
            }
            run.push(c);
        } else if c.is_alphabetic() || c == '\'' {
            if digits {
                let r = run.trim_end_matches(['.', ',']).to_string();
                run = r;
                flush(&mut run, digits, &mut out);
                digits = false;
            }
            run.push(c);
        } else {
            flush(&mut run, digits, &mut out);
        }
    }
    flush(&mut run, digits, &mut out);
    (out, Reading::Number)
}

/// A number as written: plain number, signed, with a currency symbol, a unit or ordinal
/// suffix, a time, a decade, a fraction or date with slashes, `#1`.
fn read_number_atom(s: &str) -> Option<(Vec<NormWord>, Reading)> {
    if let Some(rest) = s.strip_prefix('-').or_else(|| s.strip_prefix('+')) {
        let sign = if s.starts_with('-') { "minus" } else { "plus" };
        let (w, h) = read_number_atom(rest)?;
        let mut out = words(sign);
        out.extend(w);
        return Some((out, h));
    }
    if let Some(yy) = s.strip_prefix('\'') {
        // `'68`: a year of the century.
        if yy.len() == 2 && yy.chars().all(|c| c.is_ascii_digit()) {
            let n: u64 = yy.parse().ok()?;
            let mut out = Vec::new();
            if n < 10 {
                out.extend(words("oh"));
            }
            out.extend(strings(number_words(n, false)));
            return Some((out, Reading::Year));
        }
    }
    if let Some(rest) = s.strip_prefix('#') {
        let w = plain_number_words(rest)?;
        let mut out = words("number");
        out.extend(strings(w));
        return Some((out, Reading::Symbol));
    }
    if let Some(r) = currency(s, None) {
        return Some((r, Reading::Currency));
    }
    if let Some(cents) = s.strip_suffix('¢') {
        let n = plain_number_words(cents)?;
        let mut out = strings(n);
        out.extend(words(if cents == "1" { "cent" } else { "cents" }));
        return Some((out, Reading::Currency));
    }
    if let Some(r) = time(s) {
        return Some((r, Reading::Time));
    }
    if let Some(w) = plain_number_words(s) {
        let year = s.len() == 4
            && s.parse::<u64>()
                .is_ok_and(|n| (1100..=2099).contains(&n) && !(2000..=2009).contains(&n));
        let how = if year {
            Reading::Year
        } else if s.len() > 1 && s.starts_with('0') && !s.starts_with("0.") {
            Reading::Digits
        } else {
            Reading::Number
        };
        return Some((strings(w), how));
    }
    // Decades: 1990s, 1990's, '90s, 90s.
    let lower = s.to_lowercase();
    if let Some(d) = lower.strip_suffix("'s").or_else(|| lower.strip_suffix('s')) {
        let d2 = d.strip_prefix('\'').unwrap_or(d);
        if d2.chars().all(|c| c.is_ascii_digit())
            && d2.ends_with('0')
            && (d2.len() == 4 || d2.len() == 2)
        {
            let n: u64 = d2.parse().ok()?;
            let mut w = number_words(n, d2.len() == 4);
            if let Some(last) = w.last_mut() {
                *last = plural(last);
            }
            return Some((strings(w), Reading::Decade));
        }
    }
    // Ordinals.
    for suf in ["st", "nd", "rd", "th"] {
        if let Some(num) = lower.strip_suffix(suf) {
            if !num.is_empty() && num.chars().all(|c| c.is_ascii_digit() || c == ',') {
                let n: u64 = num.replace(',', "").parse().ok()?;
                return Some((strings(ordinal_words(n)), Reading::Ordinal));
            }
        }
    }
    // A number with its unit joined (5km, 10%, 20°C) or a time of day (5pm).
    let split = s
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii_digit() || c == '.' || c == ','))
        .map(|(i, _)| i)?;
    let (num, unit) = s.split_at(split);
    let num = num.trim_end_matches(['.', ',']);
    if !num.is_empty() {
        if let Some(ampm) = am_pm(unit) {
            let n: u64 = num.parse().ok().filter(|n| (1..=12).contains(n))?;
            let mut out = strings(number_words(n, false));
            out.extend(ampm);
            return Some((out, Reading::Time));
        }
        if let Some((one, many)) = unit_of(unit) {
            let mut out = strings(plain_number_words(num)?);
            out.extend(words(if num == "1" { one } else { many }));
            return Some((out, Reading::Unit));
        }
    }
    // Slashes: fractions and dates.
    if s.contains('/') {
        return slashed(s);
    }
    None
}

fn unit_of(unit: &str) -> Option<(&'static str, &'static str)> {
    let u = unit.trim_end_matches('.');
    UNITS
        .iter()
        .find(|(w, _, _)| *w == u)
        .or_else(|| {
            let l = u.to_lowercase();
            UNITS
                .iter()
                .find(|(w, _, _)| w.to_lowercase() == l && *w != "L")
        })
        .map(|(_, one, many)| (*one, *many))
}

fn am_pm(s: &str) -> Option<Vec<NormWord>> {
    match s.to_lowercase().trim_end_matches('.') {
        "am" | "a.m" => Some(letters(['a', 'm'])),
        "pm" | "p.m" => Some(letters(['p', 'm'])),
        _ => None,
    }
}

/// `10:30`, `10:05`, `10:00`, `14:00`, with `am`/`pm` joined or not.
fn time(s: &str) -> Option<Vec<NormWord>> {
    let (h, rest) = s.split_once(':')?;
    if rest.len() < 2 || !rest.is_char_boundary(2) {
        return None;
    }
    let m = &rest[..2];
    let suffix = &rest[m.len()..];
    if h.is_empty()
        || h.len() > 2
        || m.len() != 2
        || !h.chars().chain(m.chars()).all(|c| c.is_ascii_digit())
    {
        return None;
    }
    let (hn, mn): (u64, u64) = (h.parse().ok()?, m.parse().ok()?);
    if hn > 24 || mn > 59 {
        return None;
    }
    let ampm = if suffix.is_empty() {
        None
    } else {
        Some(am_pm(suffix)?)
    };
    let mut out = strings(number_words(hn, false));
    match mn {
        0 if ampm.is_some() => {}
        0 if hn > 12 || hn == 0 => out.extend(words("hundred")),
        0 => out.extend(words("o'clock")),
        m if m < 10 => {
            out.extend(words("oh"));
            out.extend(strings(number_words(m, false)));
        }
        m => out.extend(strings(number_words(m, false))),
    }
    out.extend(ampm.unwrap_or_default());
    Some(out)
}

/// An amount of money: `$5.50`, `£3`, `€2.5m`, `5€`; `scale` a scale word that followed it.
fn currency(s: &str, scale: Option<&str>) -> Option<Vec<NormWord>> {
    let (sym, rest) = match s.chars().next() {
        Some(c) if CURRENCIES.iter().any(|cur| cur.0 == c) => (c, &s[c.len_utf8()..]),
        _ => {
            let c = s.chars().last()?;
            CURRENCIES.iter().find(|cur| cur.0 == c)?;
            (c, &s[..s.len() - c.len_utf8()])
        }
    };
    let &(_, one, many, cent_one, cent_many, with_and) =
        CURRENCIES.iter().find(|cur| cur.0 == sym)?;
    let split = rest
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii_digit() || c == '.' || c == ','))
        .map_or(rest.len(), |(i, _)| i);
    let (amount, suffix) = rest.split_at(split);
    let amount = amount.trim_end_matches([',']);
    let scale = match suffix.to_lowercase().as_str() {
        "" => scale,
        suf => Some(SCALES.iter().find(|(w, _)| *w == suf)?.1),
    };
    if amount.is_empty() {
        return None;
    }
    let no_year = |a: &str| -> Option<Vec<String>> {
        let plain = a.replace(',', "");
        match plain.parse::<u64>() {
            Ok(n) if !(plain.len() > 1 && plain.starts_with('0')) && plain.len() <= 15 => {
                Some(number_words(
                    n,
                    plain.len() == 4 && !a.contains(',') && n % 100 == 0 && n % 1000 != 0,
                ))
            }
            _ => plain_number_words(a),
        }
    };
    let mut out = Vec::new();
    if let Some(sc) = scale {
        let w = if amount.contains('.') {
            plain_number_words(amount)?
        } else {
            no_year(amount)?
        };
        out.extend(strings(w));
        out.extend(words(sc));
        out.extend(words(many));
        return Some(out);
    }
    match amount.split_once('.') {
        Some((int, frac)) if frac.len() == 2 && !cent_one.is_empty() => {
            let units: u64 = if int.is_empty() {
                0
            } else {
                int.replace(',', "").parse().ok()?
            };
            let cents: u64 = frac.parse().ok()?;
            if units > 0 || cents == 0 {
                out.extend(strings(no_year(if int.is_empty() { "0" } else { int })?));
                out.extend(words(if units == 1 { one } else { many }));
            }
            if cents > 0 {
                if units > 0 && with_and {
                    out.extend(words("and"));
                }
                out.extend(strings(number_words(cents, false)));
                if units == 0 || with_and {
                    out.extend(words(if cents == 1 { cent_one } else { cent_many }));
                }
            }
        }
        _ => {
            out.extend(strings(no_year(amount)?));
            out.extend(words(if amount == "1" { one } else { many }));
        }
    }
    Some(out)
}

/// `1/2`, `3/4` (fractions, numerator below a denominator of the table), `3/15/2020` and
/// `15/3/2020` (dates), other `a/b` as two numbers.
fn slashed(s: &str) -> Option<(Vec<NormWord>, Reading)> {
    let parts: Vec<&str> = s.split('/').collect();
    if !parts
        .iter()
        .all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()))
    {
        return None;
    }
    let n: Vec<u64> = parts
        .iter()
        .map(|p| p.parse().ok())
        .collect::<Option<_>>()?;
    match n[..] {
        [a, b] => {
            if let Some(&(_, one, many)) = FRACTIONS
                .iter()
                .find(|f| f.0 == b)
                .filter(|_| a < b && a > 0)
            {
                let mut out = strings(number_words(a, false));
                out.extend(words(if a == 1 { one } else { many }));
                return Some((out, Reading::Fraction));
            }
            let mut out = strings(number_words(a, false));
            out.extend(strings(number_words(b, false)));
            Some((out, Reading::Number))
        }
        [a, b, y] if parts[2].len() == 4 || parts[2].len() == 2 => {
            let (m, d) = if (1..=12).contains(&a) && (1..=31).contains(&b) {
                (a, b)
            } else if (1..=12).contains(&b) && (1..=31).contains(&a) {
                (b, a)
            } else {
                return None;
            };
            Some((date_words(m, d, y, parts[2].len() == 2), Reading::Date))
        }
        _ => None,
    }
}

fn date_words(month: u64, day: u64, year: u64, two_digit_year: bool) -> Vec<NormWord> {
    let mut out = words(MONTHS[(month - 1) as usize]);
    out.extend(strings(ordinal_words(day)));
    if two_digit_year {
        if year < 10 {
            out.extend(words("oh"));
        }
        out.extend(strings(number_words(year, false)));
    } else {
        out.extend(strings(number_words(year, true)));
    }
    out
}

/// A token with digits: with what follows it when that belongs to it (`5 km`, `$5 million`,
/// `10:30 am`), ranges, telephone numbers, ISO dates, hyphenated tokens (`3rd-place`,
/// `10-year-old`), days next to months.
fn read_numeric(cs: &[Chunk], i: usize, knows: &Knows) -> (Token, usize) {
    let c = &cs[i];
    let next = cs.get(i + 1).filter(|_| !c.break_after);
    let prev = i
        .checked_sub(1)
        .map(|k| &cs[k])
        .filter(|p| !p.break_after || p.trail == ".");
    let core = c.core.as_str();
    // After `a`/`an` an amount is an adjective: `a $5 bill`, `a 10 km run` (singular unit).
    let adjective = prev.is_some_and(|p| matches!(p.core.to_lowercase().as_str(), "a" | "an"));
    let done = |mut ws: Vec<NormWord>, how: Vec<Reading>, used: usize| {
        if adjective && matches!(how[..], [Reading::Currency] | [Reading::Unit]) {
            singular_unit(&mut ws);
        }
        let brk = cs[i + used - 1].break_after;
        (
            Token {
                written: String::new(),
                words: ws,
                how,
                break_after: brk,
            },
            used,
        )
    };
    // An amount of money followed by a scale word: `$5 million`.
    if let Some(n) = next {
        let nl = n.core.to_lowercase();
        if SCALES[..4].iter().any(|(w, _)| *w == nl) {
            if let Some(w) = currency(core, Some(&nl)) {
                return done(w, vec![Reading::Currency], 2);
            }
        }
    }
    // Days next to a month: `March 3`, `3 March`.
    if let Ok(day) = core.parse::<u64>() {
        if (1..=31).contains(&day) && !core.starts_with('0') {
            if prev.is_some_and(|p| month_of(&p.core).is_some()) {
                return done(strings(ordinal_words(day)), vec![Reading::Date], 1);
            }
            if next.is_some_and(|n| month_of(&n.core).is_some() && is_capitalised(&n.core)) {
                let mut w = Vec::new();
                if !prev.is_some_and(|p| p.core.eq_ignore_ascii_case("the")) {
                    w.extend(words("the"));
                }
                w.extend(strings(ordinal_words(day)));
                w.extend(words("of"));
                return done(w, vec![Reading::Date], 1);
            }
        }
    }
    // A number with a unit or am/pm after it: `5 km`, `10 %`, `10:30 am`, `5 pm`.
    if let Some(n) = next {
        let is_amount = plain_number_words(core).is_some() && !core.starts_with('0')
            || core.starts_with('0') && core.starts_with("0.");
        if is_amount {
            if let Some((one, many)) = unit_of(&n.core) {
                let mut w = strings(plain_number_words(core).unwrap_or_default());
                w.extend(words(if core == "1" { one } else { many }));
                return done(w, vec![Reading::Unit], 2);
            }
        }
        if let Some(ampm) = am_pm(&format!(
            "{}{}",
            n.core,
            if n.trail.starts_with('.') { "." } else { "" }
        )) {
            let hour = core.parse::<u64>().ok().filter(|h| (1..=12).contains(h));
            let t = match hour {
                Some(h) => Some(strings(number_words(h, false))),
                None => time(core).map(|mut w| {
                    if w.last().is_some_and(|l| l.text == "o'clock") {
                        w.pop();
                    }
                    w
                }),
            };
            if let Some(mut w) = t {
                w.extend(ampm);
                // The period of `p.m.` may also end the sentence.
                return done(w, vec![Reading::Time], 2);
            }
        }
    }
    if let Some((w, h)) = read_number_atom(core) {
        return done(w, vec![h], 1);
    }
    // Hyphens: ranges, telephone numbers, ISO dates, and joined tokens.
    if core.contains('-') && !core.starts_with('-') {
        let parts: Vec<&str> = core.split('-').collect();
        let all_digits = parts
            .iter()
            .all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()));
        if all_digits {
            let lens: Vec<usize> = parts.iter().map(|p| p.len()).collect();
            if let [4, 2, 2] = lens[..] {
                let (y, m, d): (u64, u64, u64) = (
                    parts[0].parse().unwrap_or(0),
                    parts[1].parse().unwrap_or(0),
                    parts[2].parse().unwrap_or(0),
                );
                if (1..=12).contains(&m) && (1..=31).contains(&d) {
                    return done(date_words(m, d, y, false), vec![Reading::Date], 1);
                }
            }
            if parts.len() >= 3
                || lens[..] == [3, 4]
                || parts.iter().any(|p| p.len() > 1 && p.starts_with('0'))
            {
                let mut w = Vec::new();
                for p in &parts {
                    w.extend(strings(digit_words(p)));
                }
                return done(w, vec![Reading::Digits], 1);
            }
        }
        if parts.len() == 2 && !parts[0].is_empty() && !parts[1].is_empty() {
            let days: Option<(u64, u64)> = parts[0].parse().ok().zip(parts[1].parse().ok());
            if let Some((a, b)) = days.filter(|&(a, b)| {
                (1..=31).contains(&a)
                    && (1..=31).contains(&b)
                    && prev.is_some_and(|p| month_of(&p.core).is_some())
            }) {
                let mut w = strings(ordinal_words(a));
                w.extend(words("to"));
                w.extend(strings(ordinal_words(b)));
                return done(w, vec![Reading::Date], 1);
            }
            if parts[0] == parts[1] {
                // `50-50`: the same number twice.
                if let Some((w, h)) = read_number_atom(parts[0]) {
                    let mut both = w.clone();
                    both.extend(w);
                    return done(both, vec![h], 1);
                }
            }
            if let Some(w) = range(parts[0], parts[1]) {
                return done(w, vec![Reading::Range], 1);
            }
        }
    }
    let (ws, how) = read_wordish(core, knows);
    if ws.is_empty() {
        let (ws, how) = mixed(core);
        return done(ws, vec![how], 1);
    }
    done(ws, how, 1)
}

/// Makes the plural unit that ends `ws` singular (`five dollars` → five dollar, `ten miles per
/// hour` → ten mile per hour); amounts with cents are left alone.
fn singular_unit(ws: &mut Vec<NormWord>) {
    if ws.iter().any(|w| w.text == "and") {
        return;
    }
    let plurals = CURRENCIES
        .iter()
        .map(|c| (c.2, c.1))
        .chain(UNITS.iter().map(|u| (u.2, u.1)));
    for (many, one) in plurals {
        let tail: Vec<&str> = many.split_whitespace().collect();
        if ws.len() > tail.len()
            && ws[ws.len() - tail.len()..]
                .iter()
                .map(|w| w.text.as_str())
                .eq(tail.iter().copied())
        {
            ws.truncate(ws.len() - tail.len());
            ws.extend(words(one));
            return;
        }
    }
}

/// `5-10`, `1990-1995`, `$5-10`, `$5-$10`, `5-10km`, `10%-20%`: both ends with `to` between,
/// a unit said once at the end when only the second end has it.
fn range(a: &str, b: &str) -> Option<Vec<NormWord>> {
    let left = read_number_atom(a)?;
    let right = read_number_atom(b)?;
    if !matches!(
        left.1,
        Reading::Number
            | Reading::Year
            | Reading::Currency
            | Reading::Unit
            | Reading::Ordinal
            | Reading::Time
            | Reading::Decade
    ) {
        return None;
    }
    let mut out = left.0;
    // `$5-10`: the right end takes the currency of the left.
    let right = if left.1 == Reading::Currency && right.1 != Reading::Currency {
        let sym: String = a.chars().take(1).collect();
        let sym = if CURRENCIES.iter().any(|c| sym.starts_with(c.0)) {
            sym
        } else {
            a.chars().last().map(String::from).unwrap_or_default()
        };
        let cur = currency(&format!("{sym}{b}"), None)?;
        // Say the unit once: drop it from the left end when it is the plain unit.
        if let Some(&(_, one, many, _, _, _)) = CURRENCIES.iter().find(|c| sym.starts_with(c.0)) {
            if out.last().is_some_and(|w| w.text == one || w.text == many)
                && !out.iter().any(|w| w.text == "and")
            {
                out.pop();
            }
        }
        cur
    } else {
        right.0
    };
    out.extend(words("to"));
    out.extend(right);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn said(text: &str) -> String {
        let none = |_: &str| false;
        let knows = Knows::new(&none, &none);
        normalise(text, &knows)
            .iter()
            .flat_map(|t| t.words.iter().map(|w| w.text.clone()))
            .collect::<Vec<_>>()
            .join(" ")
    }

    #[test]
    fn roman_numerals_are_read_by_the_word_before_them() {
        assert_eq!(
            said("Henry VIII met Louis XIV and John Paul II."),
            "henry the eighth met louis the fourteenth and john paul the second"
        );
        assert_eq!(
            said("Henry V and Pius X"),
            "henry the fifth and pius the tenth"
        );
        assert_eq!(
            said("After World War II came Chapter IV of Rocky III"),
            "after world war two came chapter four of rocky three"
        );
        assert_eq!(
            said("World War I ended. Type II"),
            "world war one ended type two"
        );
        // The pronoun stays a pronoun; a letter after an ordinary name stays a letter.
        assert_eq!(said("the war I fought"), "the war i fought");
        assert_eq!(said("Tell Elizabeth I said so"), "tell elizabeth i said so");
        assert_eq!(said("Malcolm X spoke"), "malcolm x spoke");
        // Without a word before it that reads it, a numeral is spelled like an acronym.
        assert_eq!(said("an IV drip, size XL"), "an i v drip size x l");
        // A pause between them breaks the reading.
        assert_eq!(said("Henry, IV"), "henry i v");
        // A sentence's first word, or an acronym, is no name: the numeral is spelled.
        assert_eq!(said("The IV was removed."), "the i v was removed");
        assert_eq!(said("An IV drip. My IV line"), "an i v drip my i v line");
        assert_eq!(said("Start an ICU IV line"), "start an i c u i v line");
        assert_eq!(said("Part I think is wrong"), "part i think is wrong");
        // `Vol.`'s own period is no pause; an initial is no numeral.
        assert_eq!(said("Vol. II is out"), "volume two is out");
        assert_eq!(said("Robert X. Cringely wrote"), "robert x cringely wrote");
        assert_eq!(said("Henry VIII's wives"), "henry the eighth's wives");
        assert_eq!(said("Star Wars Episode IV"), "star wars episode four");
        assert_eq!(said("Apollo XIII landed"), "apollo thirteen landed");
    }

    #[test]
    fn capitals_that_can_be_said_as_words_are_words() {
        for w in ["COVID", "NATO", "SCUBA", "FIFA", "TESLA", "DARPA", "OSHA"] {
            assert!(is_sayable(w), "{w}");
        }
        for w in [
            "XKCD", "LMFAO", "ESPN", "JPEG", "NAACP", "IEEE", "HTML", "BASF", "NY", "ICU",
        ] {
            assert!(!is_sayable(w), "{w}");
        }
        assert_eq!(said("The COVID-19 pandemic"), "the covid nineteen pandemic");
        assert_eq!(said("Read XKCD"), "read x k c d");
    }

    #[test]
    fn roman_numerals_in_capitals_throughout_keep_the_pronoun_and_dictionary_words() {
        let none = |_: &str| false;
        let xi = |w: &str| w == "xi";
        let shouted = |text: &str, lexicon: &dyn Fn(&str) -> bool| -> String {
            normalise(text, &Knows::new(&none, lexicon))
                .iter()
                .flat_map(|t| t.words.iter().map(|w| w.text.clone()))
                .collect::<Vec<_>>()
                .join(" ")
        };
        assert_eq!(shouted("THE WAR I FOUGHT", &none), "the war i fought");
        assert_eq!(shouted("WORLD WAR II ENDED", &none), "world war two ended");
        assert_eq!(shouted("WE LOVED ROCKY II", &none), "we loved rocky two");
        assert_eq!(shouted("THE IV WAS REMOVED", &none), "the iv was removed");
        assert_eq!(shouted("HENRY VIII RULED", &none), "henry the eighth ruled");
        assert_eq!(shouted("PRESIDENT XI SPOKE", &xi), "president xi spoke");
    }

    #[test]
    fn abbreviations_are_read_by_their_place() {
        assert_eq!(
            said("Dr. Smith lives on Elm Dr."),
            "doctor smith lives on elm drive"
        );
        assert_eq!(
            said("St. John lives on Main St. now"),
            "saint john lives on main street now"
        );
        assert_eq!(
            said("Mr. and Mrs. Jones met Prof. Lee"),
            "mister and missus jones met professor lee"
        );
        assert_eq!(said("No. 5 or no"), "number five or no");
    }

    #[test]
    fn money_years_decades_ordinals_ranges_and_units() {
        assert_eq!(said("$5.50"), "five dollars and fifty cents");
        assert_eq!(said("£3"), "three pounds");
        assert_eq!(said("$1"), "one dollar");
        assert_eq!(said("$0.99"), "ninety nine cents");
        assert_eq!(said("€2.5m"), "two point five million euros");
        assert_eq!(said("$5 million"), "five million dollars");
        assert_eq!(said("50¢"), "fifty cents");
        assert_eq!(said("in 1990"), "in nineteen ninety");
        assert_eq!(
            said("the 1990s and '80s"),
            "the nineteen nineties and eighties"
        );
        assert_eq!(said("3rd-place"), "third place");
        assert_eq!(
            said("5-10 and 1990–1995"),
            "five to ten and nineteen ninety to nineteen ninety five"
        );
        assert_eq!(said("$5-10"), "five to ten dollars");
        assert_eq!(
            said("5 km, 1 kg, 10%"),
            "five kilometers one kilogram ten percent"
        );
        assert_eq!(said("60mph"), "sixty miles per hour");
        assert_eq!(said("10:30 am and 5pm"), "ten thirty a m and five p m");
        assert_eq!(said("555-1234"), "five five five one two three four");
        assert_eq!(said("March 3, 2020"), "march third twenty twenty");
        assert_eq!(said("1/2"), "one half");
        assert_eq!(said("10-year-old"), "ten year old");
        assert_eq!(
            said("a 4.5-magnitude quake"),
            "a four point five magnitude quake"
        );
        assert_eq!(
            said("Mon.–Fri., Jan-Mar"),
            "monday to friday january to march"
        );
        assert_eq!(said("the well-made 50-50"), "the well-made fifty fifty");
        assert_eq!(said("@@ ## !! & +"), "and plus");
        assert_eq!(
            said("a $5 bill, an $8 fee"),
            "a five dollar bill an eight dollar fee"
        );
        assert_eq!(said("a $5 million deal"), "a five million dollar deal");
        assert_eq!(
            said("a 10 km run in a 60mph zone"),
            "a ten kilometer run in a sixty mile per hour zone"
        );
        assert_eq!(
            said("a $1.50 coffee costs $5"),
            "a one dollar and fifty cents coffee costs five dollars"
        );
    }

    #[test]
    fn unicode_is_folded() {
        assert_eq!(
            said("naïve café — “quoted” … it’s"),
            "naive cafe quoted it's"
        );
        assert_eq!(said("cafe\u{301}"), "cafe");
        assert_eq!(said("the U.S. and a.m."), "the u s and a m");
    }

    #[test]
    fn breaks_follow_punctuation_but_not_a_title() {
        let none = |_: &str| false;
        let knows = Knows::new(&none, &none);
        let t = normalise("Dr. Smith, hello… bye", &knows);
        let b: Vec<bool> = t.iter().map(|t| t.break_after).collect();
        assert_eq!(b, [false, true, true, false]);
    }
}
