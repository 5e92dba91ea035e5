//! Numbers in words: cardinals (`1999` → nineteen ninety nine when read as a year), ordinals,
//! plurals of decades, digits one by one, and decimals.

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
        if !n.is_multiple_of(10) {
            out.push(ONES[(n % 10) as usize].into());
        }
    }
}

fn below_1000(n: u64, out: &mut Vec<String>) {
    if n >= 100 {
        out.push(ONES[(n / 100) as usize].into());
        out.push("hundred".into());
        if !n.is_multiple_of(100) {
            below_100(n % 100, out);
        }
    } else {
        below_100(n, out);
    }
}

/// A cardinal number in words (`1999` → nineteen ninety nine when `year_style`; years
/// 2000–2009 are two thousand …).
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

/// The ordinal of a number word (`one` → first, `twenty` → twentieth).
pub(crate) fn ordinal(w: &str) -> String {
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

/// The plural of a number word, as decades are said (`ninety` → nineties, `six` → sixes).
pub(crate) fn plural(w: &str) -> String {
    match w {
        w if w.ends_with('y') => format!("{}ies", &w[..w.len() - 1]),
        w if w.ends_with('x') => format!("{w}es"),
        w => format!("{w}s"),
    }
}

/// The ordinal of `n` in words (`21` → twenty first).
pub(crate) fn ordinal_words(n: u64) -> Vec<String> {
    let mut w = number_words(n, false);
    if let Some(last) = w.last_mut() {
        *last = ordinal(last);
    }
    w
}

/// Digits said one by one (`007` → zero zero seven); other characters are skipped.
pub(crate) fn digit_words(digits: &str) -> Vec<String> {
    digits
        .chars()
        .filter_map(|c| c.to_digit(10))
        .map(|d| ONES[d as usize].to_string())
        .collect()
}

/// A plain number as written (`1,000`, `3.5`, `.5`, `007`, `1999`) in words, or `None` when
/// it is not one. Four digits without a comma are read as a year; a leading zero (or more than
/// fifteen digits) reads the digits one by one.
pub(crate) fn plain_number_words(s: &str) -> Option<Vec<String>> {
    if s.is_empty()
        || !s
            .chars()
            .all(|c| c.is_ascii_digit() || c == ',' || c == '.')
    {
        return None;
    }
    if !s.chars().any(|c| c.is_ascii_digit()) || s.matches('.').count() > 1 {
        return None;
    }
    let (int, frac) = match s.split_once('.') {
        Some((a, b)) => (a, Some(b)),
        None => (s, None),
    };
    if let Some(f) = frac {
        if f.is_empty() || f.contains(',') {
            return None;
        }
    }
    if int.contains(',') && !valid_grouping(int) {
        return None;
    }
    let mut out = Vec::new();
    let plain = int.replace(',', "");
    if !plain.is_empty() {
        let leading_zero = plain.len() > 1 && plain.starts_with('0');
        match plain.parse::<u64>() {
            Ok(n) if plain.len() <= 15 && !leading_zero => {
                let year = plain.len() == 4 && !int.contains(',') && frac.is_none();
                out.extend(number_words(n, year));
            }
            _ => out.extend(digit_words(&plain)),
        }
    }
    if let Some(f) = frac {
        out.push("point".into());
        out.extend(digit_words(f));
    }
    Some(out)
}

/// Whether `1,234,567` has groups of three after the first.
fn valid_grouping(int: &str) -> bool {
    let mut parts = int.split(',');
    let first = parts.next().unwrap_or_default();
    (1..=3).contains(&first.len()) && parts.all(|p| p.len() == 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn j(v: Vec<String>) -> String {
        v.join(" ")
    }

    #[test]
    fn cardinals_years_ordinals_and_decimals() {
        assert_eq!(j(number_words(1999, true)), "nineteen ninety nine");
        assert_eq!(j(number_words(2005, true)), "two thousand five");
        assert_eq!(j(number_words(1905, true)), "nineteen oh five");
        assert_eq!(j(number_words(1_000_001, false)), "one million one");
        assert_eq!(j(ordinal_words(21)), "twenty first");
        assert_eq!(j(ordinal_words(100)), "one hundredth");
        assert_eq!(plural("ninety"), "nineties");
        assert_eq!(j(plain_number_words("1,000").unwrap()), "one thousand");
        assert_eq!(
            j(plain_number_words("3.25").unwrap()),
            "three point two five"
        );
        assert_eq!(j(plain_number_words(".5").unwrap()), "point five");
        assert_eq!(j(plain_number_words("007").unwrap()), "zero zero seven");
        assert_eq!(plain_number_words("1,00"), None);
        assert_eq!(plain_number_words("1.2.3"), None);
    }
}
