//! A phone n-gram for recognising phones without a transcript: read from a phone LM in ARPA
//! format (the shipped one is CMU Sphinx's US-English phone LM, trained on transcribed speech:
//! its bigrams and trigrams), or a bigram estimated from the pronunciation dictionary
//! (phone-to-phone moves inside words, and at word ends a move to any word's first phone,
//! sometimes through a pause).

use super::lexicon::Lexicon;
use super::Phone;

/// The bigram shipped with the program (`lexicon/phone-bigram.tsv`), made by
/// [`PhoneLm::from_arpa`] from CMU Sphinx's phone LM ([`SPHINX_PHONE_LM_PATH`]).
pub const BUILTIN_TABLE: &str = include_str!("../../lexicon/phone-bigram.tsv");

/// The trigram shipped with the program (`lexicon/phone-trigram.bin`, written by
/// [`PhoneLm::trigram_bytes`]), from the same LM.
pub const BUILTIN_TRIGRAM: &[u8] = include_bytes!("../../lexicon/phone-trigram.bin");

/// The first bytes of a trigram table file.
const TRIGRAM_MAGIC: &[u8; 8] = b"MPPHTG01";

/// Where the repository keeps the ARPA phone LM the shipped table comes from.
pub const SPHINX_PHONE_LM_PATH: &str = "models/en-us/en-us-phone.lm";

/// Probability of a pause between two words.
pub const PAUSE_PROBABILITY: f64 = 0.15;

/// A phone as an ARPA phone LM writes it (`AA`, `SIL`).
fn lm_name(p: Phone) -> String {
    p.name().to_ascii_uppercase()
}

/// ln(e^a + e^b) without overflow (also what the aligner's posterior boundaries sum with).
pub fn log_add(a: f64, b: f64) -> f64 {
    if a == f64::NEG_INFINITY {
        return b;
    }
    if b == f64::NEG_INFINITY {
        return a;
    }
    let (hi, lo) = if a > b { (a, b) } else { (b, a) };
    // Below e^-36 the smaller term is lost in an f64 anyway.
    if lo - hi < -36.0 {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

/// ln P(next | previous), and optionally ln P(next | the two before), over the speech phones
/// and silence.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneLm {
    /// The symbols, silence last.
    pub phones: Vec<Phone>,
    /// `[previous][next]`, natural logarithms.
    pub log_prob: Vec<Vec<f64>>,
    /// ln P(next | the two before), `[(before · n + previous) · n + next]` over `phones`
    /// (n of them), when the LM it was read from has trigrams.
    pub trigram: Option<Vec<f32>>,
}

/// Errors reading a phone LM or table.
#[derive(Debug, thiserror::Error)]
#[error("{source_name}: {}{message}", if *line > 0 { format!("line {line}: ") } else { String::new() })]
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

impl PhoneLm {
    /// The shipped LM: its bigram and trigram.
    pub fn builtin() -> PhoneLm {
        let mut lm = PhoneLm::parse(BUILTIN_TABLE, "lexicon/phone-bigram.tsv")
            .expect("the shipped phone bigram is valid (tested)");
        lm.trigram = Some(
            lm.read_trigram(BUILTIN_TRIGRAM, "lexicon/phone-trigram.bin")
                .expect("the shipped phone trigram is valid (tested)"),
        );
        lm
    }

    /// The trigram as a file: [`TRIGRAM_MAGIC`], the phone count n (u32) and each phone's
    /// name (a length byte, then the name), then the n³ ln probabilities as little-endian
    /// f32 in `trigram`'s order. None without a trigram.
    pub fn trigram_bytes(&self) -> Option<Vec<u8>> {
        let table = self.trigram.as_ref()?;
        let mut out = TRIGRAM_MAGIC.to_vec();
        out.extend_from_slice(&(self.phones.len() as u32).to_le_bytes());
        for p in &self.phones {
            out.push(p.name().len() as u8);
            out.extend_from_slice(p.name().as_bytes());
        }
        for v in table {
            out.extend_from_slice(&v.to_le_bytes());
        }
        Some(out)
    }

    /// Reads a table written by [`PhoneLm::trigram_bytes`] over this LM's phones; `name`
    /// names it in errors (their line is 0: the file is binary).
    pub fn read_trigram(&self, bytes: &[u8], name: &str) -> Result<Vec<f32>, PhoneLmError> {
        let err = |message: String| PhoneLmError {
            source_name: name.to_string(),
            line: 0,
            message,
        };
        let rest = bytes
            .strip_prefix(TRIGRAM_MAGIC.as_slice())
            .ok_or_else(|| err("not a phone trigram table (wrong magic)".into()))?;
        let (n, mut rest) = rest
            .split_first_chunk::<4>()
            .ok_or_else(|| err("truncated before the phone count".into()))?;
        let n = u32::from_le_bytes(*n) as usize;
        if n != self.phones.len() {
            return Err(err(format!(
                "{n} phones, the bigram has {}",
                self.phones.len()
            )));
        }
        for p in &self.phones {
            let (&len, r) = rest
                .split_first()
                .ok_or_else(|| err("truncated in the phone names".into()))?;
            let (got, r) = r
                .split_at_checked(len as usize)
                .ok_or_else(|| err("truncated in the phone names".into()))?;
            if got != p.name().as_bytes() {
                return Err(err(format!(
                    "phone {:?} where the bigram has {}",
                    String::from_utf8_lossy(got),
                    p.name()
                )));
            }
            rest = r;
        }
        let (values, tail) = rest.as_chunks::<4>();
        if values.len() != n * n * n || !tail.is_empty() {
            return Err(err(format!(
                "{} bytes of probabilities, expected {}",
                rest.len(),
                4 * n * n * n
            )));
        }
        let table: Vec<f32> = values.iter().map(|b| f32::from_le_bytes(*b)).collect();
        if let Some(k) = table.iter().position(|v| v.is_nan() || *v > 0.0) {
            return Err(err(format!(
                "entry {k} is {} (expected a ln probability)",
                table[k]
            )));
        }
        Ok(table)
    }

    /// Estimates the bigram from every pronunciation in `lex` (each word counted once),
    /// with add-one smoothing.
    pub fn from_lexicon(lex: &Lexicon) -> PhoneLm {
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
        PhoneLm {
            phones,
            log_prob,
            trigram: None,
        }
    }

    /// The bigram and trigram of an ARPA-format phone n-gram over ARPAbet symbols (as CMU
    /// Sphinx's `en-us-phone.lm`, converted to text with `sphinx_lm_convert -ofmt arpa`):
    /// P(b | a) is its bigram where it has one, else a's back-off weight times b's unigram;
    /// P(c | a b) its trigram, else the pair's back-off weight times P(c | b). `SIL` and the
    /// sentence end `</s>` are both the pause; the pause's own row is `SIL`'s, and n-grams
    /// with the sentence start `<s>` are left out (a recording's first phones follow a
    /// pause). Each row is renormalised over our phones (the LM's `<UNK>` and `<s>` take
    /// some mass); orders above 3 are read past. `name` names the text in errors.
    pub fn from_arpa<'t>(text: &'t str, name: &str) -> Result<PhoneLm, PhoneLmError> {
        let err = |line: usize, message: String| PhoneLmError {
            source_name: name.to_string(),
            line,
            message,
        };
        let phones = symbols();
        let n = phones.len();
        // Index in `phones` of an LM symbol (the pause for SIL, in either case, and </s>), if
        // it is ours.
        let lookup = |sym: &str| -> Option<usize> {
            if sym == "</s>" || sym.eq_ignore_ascii_case("sil") {
                return Some(n - 1);
            }
            Phone::parse(sym)
                .filter(|p| !p.is_silence() && sym.chars().all(|c| c.is_ascii_alphabetic()))
                .and_then(|p| phones.iter().position(|&q| q == p))
        };
        // The LM's few symbols, each looked up once (its 23,000 n-grams name them 66,000
        // times).
        let known: std::cell::RefCell<std::collections::HashMap<&str, Option<usize>>> =
            Default::default();
        let ours = |sym: &'t str| -> Option<usize> {
            *known.borrow_mut().entry(sym).or_insert_with(|| lookup(sym))
        };
        let ln10 = std::f64::consts::LN_10;
        // ln unigram and back-off per symbol, and bigrams, as read.
        let mut unigram = vec![f64::NEG_INFINITY; n];
        let mut end_unigram = f64::NEG_INFINITY;
        let mut backoff = vec![0f64; n];
        let mut bigram: Vec<Vec<Option<f64>>> = vec![vec![None; n]; n];
        let mut end_bigram: Vec<Option<f64>> = vec![None; n];
        // Each pair's back-off weight, and the trigrams (`[(a · n + b) · n + c]`, the pause's
        // column holding both SIL and </s>).
        let mut pair_backoff = vec![0f64; n * n];
        // The line each history's n-gram (and back-off weight) was read from, for errors about
        // its row (0: none).
        let mut backoff_line = vec![0usize; n];
        let mut pair_line = vec![0usize; n * n];
        let mut trigram: Vec<Option<f64>> = Vec::new();
        let mut end_trigram: Vec<Option<f64>> = Vec::new();
        let mut section = 0;
        let mut seen_data = false;
        let mut ended = false;
        // n-grams of orders 1 to 3: as the header declares them, as read, and the line each
        // section starts on.
        let mut declared = [None::<usize>; 4];
        let mut read = [0usize; 4];
        let mut section_line = [1usize; 4];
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
                    if (1..=3).contains(&order) {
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
                if (1..=3).contains(&section) {
                    section_line[section] = i + 1;
                }
                if section == 3 && trigram.is_empty() {
                    trigram = vec![None; n * n * n];
                    end_trigram = vec![None; n * n];
                }
                continue;
            }
            if line == "\\end\\" {
                ended = true;
                break;
            }
            if !(1..=3).contains(&section) {
                continue;
            }
            read[section] += 1;
            // Up to five fields (a trigram's probability, three symbols and a back-off).
            let mut f = [""; 5];
            let mut fields = 0;
            for (slot, v) in f.iter_mut().zip(line.split_whitespace()) {
                *slot = v;
                fields += 1;
            }
            if fields < section + 1 {
                return Err(err(i + 1, format!("{line:?}: too few fields")));
            }
            let lp = f[0]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v <= 0.0)
                .ok_or_else(|| err(i + 1, format!("{:?} is not a log10 probability", f[0])))?;
            let bo = match f.get(section + 1).filter(|v| !v.is_empty()) {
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
                    backoff_line[a] = i + 1;
                }
            } else if section == 2 {
                // The pause's row is SIL's: the sentence start `<s>` is left out.
                let (Some(a), Some(b)) = (ours(f[1]).filter(|_| f[1] != "</s>"), ours(f[2])) else {
                    continue;
                };
                if f[2] == "</s>" {
                    end_bigram[a] = Some(lp * ln10);
                } else {
                    bigram[a][b] = Some(lp * ln10);
                    pair_backoff[a * n + b] = bo * ln10;
                    pair_line[a * n + b] = i + 1;
                }
            } else {
                // As for bigrams: histories are our phones and SIL (not `<s>` or `</s>`).
                let history = |sym: &'t str| ours(sym).filter(|_| sym != "</s>");
                let (Some(a), Some(b), Some(c)) = (history(f[1]), history(f[2]), ours(f[3])) else {
                    continue;
                };
                if f[3] == "</s>" {
                    end_trigram[a * n + b] = Some(lp * ln10);
                } else {
                    trigram[(a * n + b) * n + c] = Some(lp * ln10);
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
        for order in 1..=3 {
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
        // Rows are normalised in the log domain: a large back-off weight must not overflow a
        // sum of probabilities. A row that still is not a distribution is refused.
        // (`line`: where the history's own n-gram and back-off weight are, if anywhere.)
        let normalised =
            |mut row: Vec<f64>, history: String, line: usize| -> Result<Vec<f64>, PhoneLmError> {
                let top = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let total = top + row.iter().map(|v| (v - top).exp()).sum::<f64>().ln();
                if !total.is_finite() {
                    let why = if top == f64::NEG_INFINITY {
                        "every phone after it has probability 0"
                    } else {
                        "its back-off weights overflow"
                    };
                    return Err(err(
                        line,
                        format!("P(· | {history}) cannot be normalised ({why})"),
                    ));
                }
                row.iter_mut().for_each(|v| *v -= total);
                Ok(row)
            };
        // ln P(b | a) before normalising: the bigram, else a's back-off weight and b's
        // unigram; and the same for the sentence end (which joins the pause's column).
        let bigram_ln = |a: usize, b: usize| bigram[a][b].unwrap_or(backoff[a] + unigram[b]);
        let end_ln = |a: usize| end_bigram[a].unwrap_or(backoff[a] + end_unigram);
        let mut log_prob = Vec::with_capacity(n);
        for a in 0..n {
            let mut row: Vec<f64> = (0..n).map(|b| bigram_ln(a, b)).collect();
            row[n - 1] = log_add(row[n - 1], end_ln(a));
            log_prob.push(normalised(row, lm_name(phones[a]), backoff_line[a])?);
        }
        // P(c | a b): the trigram where there is one, else the pair's back-off weight times
        // P(c | b) (itself backed off as above), each row renormalised over our phones.
        let trigram = if trigram.is_empty() {
            None
        } else {
            let mut table = Vec::with_capacity(n * n * n);
            for ab in 0..n * n {
                let (b, bo) = (ab % n, pair_backoff[ab]);
                let ln = |v: Option<f64>, backed_off: f64| v.unwrap_or(bo + backed_off);
                let mut row: Vec<f64> = (0..n)
                    .map(|c| ln(trigram[ab * n + c], bigram_ln(b, c)))
                    .collect();
                row[n - 1] = log_add(row[n - 1], ln(end_trigram[ab], end_ln(b)));
                let history = format!("{} {}", lm_name(phones[ab / n]), lm_name(phones[b]));
                let line = match pair_line[ab] {
                    0 => backoff_line[b],
                    l => l,
                };
                table.extend(
                    normalised(row, history, line)?
                        .into_iter()
                        .map(|v| v as f32),
                );
            }
            Some(table)
        };
        Ok(PhoneLm {
            phones,
            log_prob,
            trigram,
        })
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

    /// Reads a table written by [`PhoneLm::to_tsv`]; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<PhoneLm, PhoneLmError> {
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
        Ok(PhoneLm {
            phones,
            log_prob,
            trigram: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_table_is_the_sphinx_phone_lms_bigram() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SPHINX_PHONE_LM_PATH);
        let text = std::fs::read_to_string(&path).unwrap();
        let fresh = PhoneLm::from_arpa(&text, SPHINX_PHONE_LM_PATH).unwrap();
        let shipped = PhoneLm::builtin();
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
        let lm = PhoneLm::from_arpa(TINY_ARPA, "tiny").unwrap();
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
    fn the_shipped_trigram_is_the_sphinx_phone_lms_and_tells_histories_apart() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SPHINX_PHONE_LM_PATH);
        let text = std::fs::read_to_string(&path).unwrap();
        let fresh = PhoneLm::from_arpa(&text, SPHINX_PHONE_LM_PATH).unwrap();
        let shipped = PhoneLm::builtin();
        assert!(
            fresh.trigram == shipped.trigram,
            "run `mouthpiece g2p bigram --arpa {SPHINX_PHONE_LM_PATH}`"
        );
        let n = shipped.phones.len();
        let t = shipped.trigram.as_ref().unwrap();
        assert_eq!(t.len(), n * n * n);
        for row in t.chunks(n) {
            let s: f64 = row.iter().map(|v| (*v as f64).exp()).sum();
            assert!((s - 1.0).abs() < 1e-4, "{s}");
        }
        // What follows T depends on what came before it: after S T (as in "stop") a vowel,
        // after N T (as in "into") much more often something else.
        let i = |p: Phone| shipped.phones.iter().position(|&q| q == p).unwrap();
        let row = |a: Phone, b: Phone| &t[(i(a) * n + i(b)) * n..(i(a) * n + i(b) + 1) * n];
        let differ = row(Phone::S, Phone::T)
            .iter()
            .zip(row(Phone::N, Phone::T))
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        assert!(differ > 1.0, "{differ}");
    }

    /// [`TINY_ARPA`] with a pair back-off weight and two trigrams.
    const TINY_TRIGRAM_ARPA: &str = "\\data\\\nngram 1=5\nngram 2=3\nngram 3=2\n\n\\1-grams:\n-1.0 </s>\n-99 <s> -0.5\n-0.5 AA -0.3\n-0.7 B -0.2\n-0.6 SIL 0.1\n\n\\2-grams:\n-0.2 B AA -0.25\n-0.4 AA </s>\n-0.3 <s> B\n\n\\3-grams:\n-0.1 B AA B\n-0.3 B AA </s>\n\n\\end\\\n";

    #[test]
    fn an_arpa_trigram_backs_off_through_its_pair_and_round_trips_as_a_table() {
        let lm = PhoneLm::from_arpa(TINY_TRIGRAM_ARPA, "tiny3").unwrap();
        let n = lm.phones.len();
        let t = lm.trigram.as_ref().unwrap();
        for row in t.chunks(n) {
            let s: f64 = row.iter().map(|v| (*v as f64).exp()).sum();
            assert!((s - 1.0).abs() < 1e-5, "{s}");
        }
        let i = |p: Phone| lm.phones.iter().position(|&q| q == p).unwrap();
        let p3 = |a, b, c| (t[(i(a) * n + i(b)) * n + i(c)] as f64).exp();
        let close = |got: f64, want: f64| (got / want - 1.0).abs() < 1e-5;
        // After B AA: B is a trigram; AA backs off through the pair (−0.25) to AA → AA,
        // itself backed off to AA's unigram (−0.3 − 0.5).
        let want = 10f64.powf(-0.1) / 10f64.powf(-0.25 - 0.3 - 0.5);
        let got = p3(Phone::B, Phone::Aa, Phone::B) / p3(Phone::B, Phone::Aa, Phone::Aa);
        assert!(close(got, want), "{got} {want}");
        // The pause after B AA: SIL backed off (−0.25 − 0.3 − 0.6) and </s> a trigram.
        let want = (10f64.powf(-0.25 - 0.3 - 0.6) + 10f64.powf(-0.3)) / 10f64.powf(-0.1);
        let got = p3(Phone::B, Phone::Aa, Phone::Sil) / p3(Phone::B, Phone::Aa, Phone::B);
        assert!(close(got, want), "{got} {want}");
        // A pair with no trigrams and no back-off weight: the bigram's row.
        for c in [Phone::Aa, Phone::B, Phone::Sil] {
            let (got, want) = (p3(Phone::Aa, Phone::B, c), lm.log_prob(Phone::B, c).exp());
            assert!(close(got, want), "{c:?}: {got} {want}");
        }
        // The shipped file's format round-trips, and a damaged file is refused saying how.
        let bytes = lm.trigram_bytes().unwrap();
        assert_eq!(&lm.read_trigram(&bytes, "t.bin").unwrap(), t);
        let refused = |b: &[u8]| lm.read_trigram(b, "t.bin").unwrap_err().to_string();
        let e = refused(&bytes[..bytes.len() - 3]);
        assert!(
            e.starts_with("t.bin: ") && e.contains("bytes of probabilities"),
            "{e}"
        );
        assert!(refused(&bytes[1..]).contains("wrong magic"));
        let mut renamed = bytes.clone();
        let at = renamed.windows(2).position(|w| w == b"aa").unwrap();
        renamed[at] = b'x';
        assert!(
            refused(&renamed).contains("phone \"xa\""),
            "{}",
            refused(&renamed)
        );
        assert_eq!(
            PhoneLm::from_arpa(TINY_ARPA, "tiny")
                .unwrap()
                .trigram_bytes(),
            None
        );
    }

    #[test]
    fn a_huge_back_off_still_gives_distributions_and_an_overflowing_one_is_refused() {
        // 10^400 overflows a sum of probabilities, not a sum in the log domain.
        let huge = TINY_TRIGRAM_ARPA.replace("-0.2 B AA -0.25", "-0.2 B AA 400");
        let lm = PhoneLm::from_arpa(&huge, "huge.lm").unwrap();
        let n = lm.phones.len();
        for row in lm.trigram.as_ref().unwrap().chunks(n) {
            let s: f64 = row.iter().map(|v| (*v as f64).exp()).sum();
            assert!((s - 1.0).abs() < 1e-5, "{s}");
        }
        let beyond = TINY_TRIGRAM_ARPA.replace("-0.2 B AA -0.25", "-0.2 B AA 1e308");
        let e = PhoneLm::from_arpa(&beyond, "beyond.lm")
            .unwrap_err()
            .to_string();
        // Named at the line of the pair's back-off weight.
        let line = |text: &str, start: &str| {
            1 + text
                .lines()
                .position(|l| l.trim().starts_with(start))
                .unwrap()
        };
        let at = line(&beyond, "-0.2 B AA 1e308");
        assert!(
            e.starts_with(&format!(
                "beyond.lm: line {at}: P(· | B AA) cannot be normalised"
            )) && e.contains("overflow"),
            "{e}"
        );
        // A pause that backs off to nothing: every phone after it is impossible.
        let nothing = TINY_ARPA.replace("-0.6 SIL 0.1", "-0.6 SIL -1e308");
        let e = PhoneLm::from_arpa(&nothing, "nothing.lm")
            .unwrap_err()
            .to_string();
        let at = line(&nothing, "-0.6 SIL -1e308");
        assert!(
            e.starts_with(&format!(
                "nothing.lm: line {at}: P(· | SIL) cannot be normalised (every phone after it"
            )),
            "{e}"
        );
    }

    #[test]
    fn a_truncated_arpa_model_is_refused() {
        let cut = &TINY_ARPA[..TINY_ARPA.find("-0.4 AA").unwrap()];
        let e = PhoneLm::from_arpa(cut, "cut.lm").unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let short = TINY_ARPA.replace("-0.4 AA </s>\n", "");
        let e = PhoneLm::from_arpa(&short, "short.lm").unwrap_err();
        assert!(
            e.to_string()
                .contains("declares 3 2-grams, the file holds 2"),
            "{e}"
        );
        assert_eq!(e.line, 12, "{e}");
        // A lowercase pause is the pause too.
        let lower = PhoneLm::from_arpa(&TINY_ARPA.replace("SIL", "sil"), "t").unwrap();
        assert_eq!(lower, PhoneLm::from_arpa(TINY_ARPA, "t").unwrap());
    }

    #[test]
    fn a_malformed_arpa_model_is_refused_with_its_line() {
        let e = PhoneLm::from_arpa("hello\n", "x.lm").unwrap_err();
        assert!(e.to_string().contains("not an ARPA"), "{e}");
        let bad = TINY_ARPA.replace("-0.7 B -0.2", "oops B -0.2");
        let e = PhoneLm::from_arpa(&bad, "x.lm").unwrap_err();
        assert_eq!(e.line, 9, "{e}");
        assert!(e.to_string().starts_with("x.lm: line 9:"), "{e}");
    }

    #[test]
    fn rows_are_distributions_and_the_table_round_trips() {
        let lex =
            Lexicon::parse("cat K AE1 T\ncab K AE1 B\nat AE1 T\nbat B AE1 T\n", "test").unwrap();
        let lm = PhoneLm::from_lexicon(&lex);
        for row in &lm.log_prob[..lm.phones.len() - 1] {
            let s: f64 = row.iter().map(|v| v.exp()).sum();
            assert!((s - 1.0).abs() < 1e-9, "{s}");
        }
        assert!(lm.log_prob(Phone::K, Phone::Ae) > lm.log_prob(Phone::K, Phone::Uw));
        let back = PhoneLm::parse(&lm.to_tsv("a test"), "t").unwrap();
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
