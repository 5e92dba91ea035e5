//! A phone bigram for recognising phones without a transcript: read from a phone n-gram in
//! ARPA format (the shipped one is the bigram of CMU Sphinx's US-English phone LM, trained on
//! transcribed speech), or estimated from the pronunciation dictionary (phone-to-phone moves
//! inside words, and at word ends a move to any word's first phone, sometimes through a pause).

use super::lexicon::Lexicon;
use super::Phone;

/// The bigram shipped with the program (`lexicon/phone-bigram.tsv`), made by
/// [`PhoneBigram::from_arpa`] from CMU Sphinx's phone LM ([`SPHINX_PHONE_LM_PATH`]).
pub const BUILTIN_TABLE: &str = include_str!("../../lexicon/phone-bigram.tsv");

/// Where the repository keeps the ARPA phone LM the shipped table comes from.
pub const SPHINX_PHONE_LM_PATH: &str = "models/en-us/en-us-phone.lm";

/// Probability of a pause between two words.
pub const PAUSE_PROBABILITY: f64 = 0.15;

/// ln P(next | previous) over the speech phones and silence.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneBigram {
    /// The symbols, silence last.
    pub phones: Vec<Phone>,
    /// `[previous][next]`, natural logarithms.
    pub log_prob: Vec<Vec<f64>>,
}

/// Errors reading a bigram table.
#[derive(Debug, thiserror::Error)]
#[error("{source_name}: line {line}: {message}")]
pub struct PhoneLmError {
    /// The table's file or name.
    pub source_name: String,
    /// The line (from 1).
    pub line: usize,
    /// What is wrong there.
    pub message: String,
}

fn symbols() -> Vec<Phone> {
    let mut v: Vec<Phone> = Phone::ALL
        .iter()
        .copied()
        .filter(|p| !p.is_silence())
        .collect();
    v.push(Phone::Sil);
    v
}

impl PhoneBigram {
    /// The shipped bigram.
    pub fn builtin() -> PhoneBigram {
        PhoneBigram::parse(BUILTIN_TABLE, "lexicon/phone-bigram.tsv")
            .expect("the shipped phone bigram is valid (tested)")
    }

    /// Estimates the bigram from every pronunciation in `lex` (each word counted once),
    /// with add-one smoothing.
    pub fn from_lexicon(lex: &Lexicon) -> PhoneBigram {
        let phones = symbols();
        let n = phones.len();
        let sil = n - 1;
        let idx = |p: Phone| phones.iter().position(|&q| q == p).unwrap_or(sil);
        let mut within = vec![vec![1.0f64; n - 1]; n - 1];
        let mut ends = vec![1.0f64; n - 1];
        let mut starts = vec![1.0f64; n - 1];
        let mut visits = vec![2.0f64; n - 1];
        for (_, prons) in lex.iter() {
            for pron in prons {
                let ph: Vec<usize> = pron
                    .phones
                    .iter()
                    .filter(|p| !p.is_silence())
                    .map(|&p| idx(p))
                    .collect();
                let Some(&first) = ph.first() else { continue };
                starts[first] += 1.0;
                for w in ph.windows(2) {
                    within[w[0]][w[1]] += 1.0;
                    visits[w[0]] += 1.0;
                }
                let last = *ph.last().expect("non-empty");
                ends[last] += 1.0;
                visits[last] += 1.0;
            }
        }
        let start_total: f64 = starts.iter().sum();
        let mut log_prob = vec![vec![f64::NEG_INFINITY; n]; n];
        for a in 0..n - 1 {
            let p_end = ends[a] / visits[a];
            let within_total: f64 = within[a].iter().sum();
            for b in 0..n - 1 {
                let p = (1.0 - p_end) * within[a][b] / within_total
                    + p_end * (1.0 - PAUSE_PROBABILITY) * starts[b] / start_total;
                log_prob[a][b] = p.ln();
            }
            log_prob[a][sil] = (p_end * PAUSE_PROBABILITY).ln();
        }
        for b in 0..n - 1 {
            log_prob[sil][b] = (starts[b] / start_total).ln();
        }
        PhoneBigram { phones, log_prob }
    }

    /// The bigram of an ARPA-format phone n-gram over ARPAbet symbols (as CMU Sphinx's
    /// `en-us-phone.lm`, converted to text with `sphinx_lm_convert -ofmt arpa`): P(b | a) is
    /// its bigram where it has one, else a's back-off weight times b's unigram. `SIL` and
    /// the sentence end `</s>` are both the pause; the pause's own row is `SIL`'s. Each row
    /// is renormalised over our phones (the LM's `<UNK>` and `<s>` take some mass); higher
    /// orders are read past. `name` names the text in errors.
    pub fn from_arpa(text: &str, name: &str) -> Result<PhoneBigram, PhoneLmError> {
        let err = |line: usize, message: String| PhoneLmError {
            source_name: name.to_string(),
            line,
            message,
        };
        let phones = symbols();
        let n = phones.len();
        // Index in `phones` of an LM symbol (the pause for SIL, in either case, and </s>), if
        // it is ours.
        let ours = |sym: &str| -> Option<usize> {
            if sym == "</s>" || sym.eq_ignore_ascii_case("sil") {
                return Some(n - 1);
            }
            Phone::parse(sym)
                .filter(|p| !p.is_silence() && sym.chars().all(|c| c.is_ascii_alphabetic()))
                .and_then(|p| phones.iter().position(|&q| q == p))
        };
        let ln10 = std::f64::consts::LN_10;
        // ln unigram and back-off per symbol, and bigrams, as read.
        let mut unigram = vec![f64::NEG_INFINITY; n];
        let mut end_unigram = f64::NEG_INFINITY;
        let mut backoff = vec![0f64; n];
        let mut bigram: Vec<Vec<Option<f64>>> = vec![vec![None; n]; n];
        let mut end_bigram: Vec<Option<f64>> = vec![None; n];
        let mut section = 0;
        let mut seen_data = false;
        let mut ended = false;
        // n-grams of orders 1 and 2: as the header declares them, as read, and the line each
        // section starts on.
        let mut declared = [None::<usize>; 3];
        let mut read = [0usize; 3];
        let mut section_line = [1usize; 3];
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            if line == "\\data\\" {
                seen_data = true;
                continue;
            }
            if section == 0 {
                if let Some((order, count)) =
                    line.strip_prefix("ngram ").and_then(|l| l.split_once('='))
                {
                    let (Ok(order), Ok(count)) =
                        (order.trim().parse::<usize>(), count.trim().parse::<usize>())
                    else {
                        return Err(err(i + 1, format!("{line:?} is not an n-gram count")));
                    };
                    if (1..=2).contains(&order) {
                        declared[order] = Some(count);
                    }
                    continue;
                }
            }
            if let Some(order) = line
                .strip_prefix('\\')
                .and_then(|l| l.strip_suffix("-grams:"))
            {
                section = order
                    .parse::<usize>()
                    .map_err(|_| err(i + 1, format!("{line:?} is not an n-gram section")))?;
                if (1..=2).contains(&section) {
                    section_line[section] = i + 1;
                }
                continue;
            }
            if line == "\\end\\" {
                ended = true;
                break;
            }
            if !(1..=2).contains(&section) {
                continue;
            }
            read[section] += 1;
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() < section + 1 {
                return Err(err(i + 1, format!("{line:?}: too few fields")));
            }
            let lp = f[0]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v <= 0.0)
                .ok_or_else(|| err(i + 1, format!("{:?} is not a log10 probability", f[0])))?;
            let bo = match f.get(section + 1) {
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(i + 1, format!("{v:?} is not a back-off weight")))?,
                None => 0.0,
            };
            if section == 1 {
                let sym = f[1];
                if sym == "</s>" {
                    end_unigram = lp * ln10;
                } else if let Some(a) = ours(sym) {
                    unigram[a] = lp * ln10;
                    backoff[a] = bo * ln10;
                }
            } else {
                // The pause's row is SIL's: the sentence start `<s>` is left out.
                let (Some(a), Some(b)) = (ours(f[1]).filter(|_| f[1] != "</s>"), ours(f[2])) else {
                    continue;
                };
                if f[2] == "</s>" {
                    end_bigram[a] = Some(lp * ln10);
                } else {
                    bigram[a][b] = Some(lp * ln10);
                }
            }
        }
        if !seen_data {
            return Err(err(
                1,
                "no \\data\\ section: not an ARPA language model".into(),
            ));
        }
        if !ended {
            return Err(err(
                text.lines().count(),
                "no \\end\\ line: the file is truncated".into(),
            ));
        }
        for order in 1..=2 {
            if let Some(d) = declared[order].filter(|&d| d != read[order]) {
                return Err(err(
                    section_line[order],
                    format!(
                        "the header declares {d} {order}-grams, the file holds {}",
                        read[order]
                    ),
                ));
            }
        }
        // A phone the LM never saw gets a −∞ column: recognition never moves into it from
        // another phone (it can only begin the recording).
        if unigram.iter().filter(|v| v.is_finite()).count() < 2 {
            return Err(err(
                1,
                "fewer than two ARPAbet phones among its unigrams".into(),
            ));
        }
        let mut log_prob = vec![vec![f64::NEG_INFINITY; n]; n];
        for a in 0..n {
            let prob = |seen: Option<f64>, uni: f64| seen.unwrap_or(backoff[a] + uni).exp();
            let mut row: Vec<f64> = (0..n).map(|b| prob(bigram[a][b], unigram[b])).collect();
            row[n - 1] += prob(end_bigram[a], end_unigram);
            let total: f64 = row.iter().sum();
            for (b, v) in row.into_iter().enumerate() {
                log_prob[a][b] = (v / total).ln();
            }
        }
        Ok(PhoneBigram { phones, log_prob })
    }

    /// ln P(next | previous); silence stands for any pause.
    pub fn log_prob(&self, previous: Phone, next: Phone) -> f64 {
        let i = |p: Phone| {
            if p.is_silence() {
                self.phones.len() - 1
            } else {
                self.phones
                    .iter()
                    .position(|&q| q == p)
                    .unwrap_or(self.phones.len() - 1)
            }
        };
        self.log_prob[i(previous)][i(next)]
    }

    /// The table as text: a comment saying where it is `from`, a header of next phones, then
    /// one row per previous phone.
    pub fn to_tsv(&self, from: &str) -> String {
        let mut o =
            format!("# ln P(next | previous): rows previous, columns next; from {from}\nprevious");
        for p in &self.phones {
            o.push('\t');
            o.push_str(p.name());
        }
        o.push('\n');
        for (a, row) in self.log_prob.iter().enumerate() {
            o.push_str(self.phones[a].name());
            for v in row {
                if v.is_finite() {
                    o.push_str(&format!("\t{v:.4}"));
                } else {
                    o.push_str("\t-inf");
                }
            }
            o.push('\n');
        }
        o
    }

    /// Reads a table written by [`PhoneBigram::to_tsv`]; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<PhoneBigram, PhoneLmError> {
        let err = |line: usize, message: String| PhoneLmError {
            source_name: name.to_string(),
            line,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
        let (hl, header) = lines.next().ok_or_else(|| err(1, "empty table".into()))?;
        let phones: Vec<Phone> = header
            .split('\t')
            .skip(1)
            .map(|s| Phone::parse(s).ok_or_else(|| err(hl + 1, format!("unknown phone {s:?}"))))
            .collect::<Result<_, _>>()?;
        if phones.last() != Some(&Phone::Sil) || phones.len() < 2 {
            return Err(err(hl + 1, "the last column must be sil".into()));
        }
        let n = phones.len();
        let mut log_prob = Vec::with_capacity(n);
        for (li, line) in lines {
            let mut f = line.split('\t');
            let p = f.next().unwrap_or("");
            if Phone::parse(p) != Some(phones[log_prob.len().min(n - 1)]) {
                return Err(err(li + 1, format!("row {p:?} out of order")));
            }
            let row: Vec<f64> = f
                .map(|v| match v {
                    "-inf" => Ok(f64::NEG_INFINITY),
                    _ => v
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && *x <= 0.0)
                        .ok_or_else(|| err(li + 1, format!("{v:?} is not a log probability"))),
                })
                .collect::<Result<_, _>>()?;
            if row.len() != n {
                return Err(err(li + 1, format!("{} values, expected {n}", row.len())));
            }
            log_prob.push(row);
            if log_prob.len() > n {
                return Err(err(li + 1, "more rows than phones".into()));
            }
        }
        if log_prob.len() != n {
            return Err(err(
                text.lines().count(),
                format!("{} rows, expected {n}", log_prob.len()),
            ));
        }
        Ok(PhoneBigram { phones, log_prob })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_table_is_the_sphinx_phone_lms_bigram() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SPHINX_PHONE_LM_PATH);
        let text = std::fs::read_to_string(&path).unwrap();
        let fresh = PhoneBigram::from_arpa(&text, SPHINX_PHONE_LM_PATH).unwrap();
        let shipped = PhoneBigram::builtin();
        assert_eq!(fresh.phones, shipped.phones);
        for (a, b) in fresh
            .log_prob
            .iter()
            .flatten()
            .zip(shipped.log_prob.iter().flatten())
        {
            assert!(
                a == b || (a - b).abs() < 1e-4,
                "{a} {b}: run `mouthpiece g2p bigram --arpa {SPHINX_PHONE_LM_PATH}`"
            );
        }
    }

    /// A small ARPA model: bigrams where given, back-off to unigrams elsewhere.
    const TINY_ARPA: &str = "\\data\\\nngram 1=5\nngram 2=3\n\n\\1-grams:\n-1.0 </s>\n-99 <s> -0.5\n-0.5 AA -0.3\n-0.7 B -0.2\n-0.6 SIL 0.1\n\n\\2-grams:\n-0.2 B AA\n-0.4 AA </s>\n-0.3 <s> B\n\n\\end\\\n";

    #[test]
    fn an_arpa_bigram_backs_off_and_its_rows_are_distributions() {
        let lm = PhoneBigram::from_arpa(TINY_ARPA, "tiny").unwrap();
        for row in &lm.log_prob {
            let s: f64 = row.iter().map(|v| v.exp()).sum();
            assert!((s - 1.0).abs() < 1e-9, "{s}");
        }
        // B → AA is a bigram; B → B backs off (−0.2 + −0.7, log10), so AA is far likelier.
        let ratio = (lm.log_prob(Phone::B, Phone::Aa) - lm.log_prob(Phone::B, Phone::B)).exp();
        assert!(
            (ratio - 10f64.powf(-0.2 - (-0.2 - 0.7))).abs() < 1e-9,
            "{ratio}"
        );
        // AA → pause takes both SIL (backed off) and </s> (a bigram).
        let aa = |p| lm.log_prob(Phone::Aa, p).exp();
        let want = (10f64.powf(-0.3 - 0.6) + 10f64.powf(-0.4)) / 10f64.powf(-0.3 - 0.5);
        assert!((aa(Phone::Sil) / aa(Phone::Aa) - want).abs() < 1e-9);
    }

    #[test]
    fn a_truncated_arpa_model_is_refused() {
        let cut = &TINY_ARPA[..TINY_ARPA.find("-0.4 AA").unwrap()];
        let e = PhoneBigram::from_arpa(cut, "cut.lm").unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let short = TINY_ARPA.replace("-0.4 AA </s>\n", "");
        let e = PhoneBigram::from_arpa(&short, "short.lm").unwrap_err();
        assert!(
            e.to_string()
                .contains("declares 3 2-grams, the file holds 2"),
            "{e}"
        );
        assert_eq!(e.line, 12, "{e}");
        // A lowercase pause is the pause too.
        let lower = PhoneBigram::from_arpa(&TINY_ARPA.replace("SIL", "sil"), "t").unwrap();
        assert_eq!(lower, PhoneBigram::from_arpa(TINY_ARPA, "t").unwrap());
    }

    #[test]
    fn a_malformed_arpa_model_is_refused_with_its_line() {
        let e = PhoneBigram::from_arpa("hello\n", "x.lm").unwrap_err();
        assert!(e.to_string().contains("not an ARPA"), "{e}");
        let bad = TINY_ARPA.replace("-0.7 B -0.2", "oops B -0.2");
        let e = PhoneBigram::from_arpa(&bad, "x.lm").unwrap_err();
        assert_eq!(e.line, 9, "{e}");
        assert!(e.to_string().starts_with("x.lm: line 9:"), "{e}");
    }

    #[test]
    fn rows_are_distributions_and_the_table_round_trips() {
        let lex =
            Lexicon::parse("cat K AE1 T\ncab K AE1 B\nat AE1 T\nbat B AE1 T\n", "test").unwrap();
        let lm = PhoneBigram::from_lexicon(&lex);
        for row in &lm.log_prob[..lm.phones.len() - 1] {
            let s: f64 = row.iter().map(|v| v.exp()).sum();
            assert!((s - 1.0).abs() < 1e-9, "{s}");
        }
        assert!(lm.log_prob(Phone::K, Phone::Ae) > lm.log_prob(Phone::K, Phone::Uw));
        let back = PhoneBigram::parse(&lm.to_tsv("a test"), "t").unwrap();
        for (a, b) in lm
            .log_prob
            .iter()
            .flatten()
            .zip(back.log_prob.iter().flatten())
        {
            assert!(a == b || (a - b).abs() < 1e-4, "{a} {b}");
        }
    }
}
