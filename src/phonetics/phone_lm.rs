//! A phone bigram for recognising phones without a transcript, estimated from the
//! pronunciation dictionary: phone-to-phone moves inside words, and at word ends a move to
//! any word's first phone, sometimes through a pause.

use super::lexicon::Lexicon;
use super::Phone;

/// The bigram shipped with the program (`lexicon/phone-bigram.tsv`), made by
/// [`PhoneBigram::from_lexicon`] on the CMU dictionary.
pub const BUILTIN_TABLE: &str = include_str!("../../lexicon/phone-bigram.tsv");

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

    /// The table as text: a header of next phones, then one row per previous phone.
    pub fn to_tsv(&self) -> String {
        let mut o = String::from("# ln P(next | previous): rows previous, columns next; from the CMU dictionary\nprevious");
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
    fn the_shipped_table_is_the_dictionarys_bigram() {
        let fresh = PhoneBigram::from_lexicon(&Lexicon::builtin());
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
                "{a} {b}: run `mouthpiece g2p bigram`"
            );
        }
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
        let back = PhoneBigram::parse(&lm.to_tsv(), "t").unwrap();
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
