//! Letter-to-sound: a joint-sequence (graphone) n-gram model trained from the dictionary.
//!
//! Training aligns each word's letters one-to-one with phone chunks (nothing, one phone, or
//! two phones, as in `x` → `K S`) by hard EM, then counts n-grams of the aligned
//! (letter, chunk) pairs. Prediction searches, letter by letter, for the chunk sequence of
//! highest joint probability under an interpolated Witten–Bell n-gram (beam search with
//! recombination of equal histories). Phone tokens keep the dictionary's stress digit, so
//! predictions come with stress.

use super::lexicon::{Lexicon, Pron};
use super::Phone;
use crate::container::{ByteReader, ByteWriter, Container, DecodeError, FileError};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::path::Path;

/// The shipped model (`lexicon/g2p.bin`), rebuilt by `mouthpiece g2p train`.
pub(crate) const BUILTIN_MODEL: &[u8] = include_bytes!("../../lexicon/g2p.bin");
/// Section tag of the model inside its container.
pub(crate) const SECTION: &[u8; 4] = b"G2PN";
const SECTION_VERSION: u32 = 1;

/// Hasher for keys that are already well mixed 64-bit hashes.
#[derive(Default)]
struct KeyHasher(u64);
impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ *b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}
type KeyMap<V> = HashMap<u64, V, BuildHasherDefault<KeyHasher>>;

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn context_key(hist: &[u32]) -> u64 {
    let mut k = mix(0x9e37_79b9_7f4a_7c15 ^ hist.len() as u64);
    for &h in hist {
        k = mix(k ^ (h as u64 + 1));
    }
    k
}

fn ngram_key(ctx: u64, w: u32) -> u64 {
    mix(ctx.rotate_left(17) ^ (w as u64).wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0x5bd1_e995)
}

/// A phone token: phone index × 4 + stress (0–2, 3 = none).
type Token = u8;
const NO_TOKEN: Token = 255;

fn token(p: Phone, stress: Option<u8>) -> Token {
    (p.index() * 4 + stress.map_or(3, |s| s.min(2) as usize)) as Token
}

fn untoken(t: Token) -> (Phone, Option<u8>) {
    let s = t % 4;
    (
        Phone::ALL[(t / 4) as usize],
        if s == 3 { None } else { Some(s) },
    )
}

/// Letters the model knows: `a`–`z` and the apostrophe.
fn letter_index(c: char) -> Option<u8> {
    match c {
        'a'..='z' => Some(c as u8 - b'a'),
        '\'' => Some(26),
        _ => None,
    }
}
const N_LETTERS: usize = 27;

/// Lower-cases a word and folds accented Latin letters to their base letters; other
/// characters are dropped.
pub(crate) fn normalise_word(word: &str) -> Vec<u8> {
    let mut out = Vec::new();
    for c in word.chars().flat_map(char::to_lowercase) {
        let c = match c {
            'à' | 'á' | 'â' | 'ã' | 'ä' | 'å' | 'ā' => 'a',
            'ç' | 'č' | 'ć' => 'c',
            'è' | 'é' | 'ê' | 'ë' | 'ē' | 'ę' => 'e',
            'ì' | 'í' | 'î' | 'ï' | 'ī' => 'i',
            'ñ' | 'ń' => 'n',
            'ò' | 'ó' | 'ô' | 'õ' | 'ö' | 'ø' | 'ō' => 'o',
            'ù' | 'ú' | 'û' | 'ü' | 'ū' => 'u',
            'ý' | 'ÿ' => 'y',
            'š' | 'ś' => 's',
            'ž' | 'ź' | 'ż' => 'z',
            '’' | '‘' => '\'',
            c => c,
        };
        if let Some(l) = letter_index(c) {
            out.push(l);
        }
    }
    out
}

/// A trained letter-to-sound model.
#[derive(Clone, Debug)]
pub struct G2p {
    order: usize,
    /// Graphone `id` ↦ (letter, chunk of up to two phone tokens).
    graphones: Vec<(u8, [Token; 2])>,
    /// Graphone ids per letter.
    by_letter: Vec<Vec<u32>>,
    /// Context key ↦ (count of the context, number of distinct successors).
    contexts: KeyMap<(u32, u32)>,
    /// N-gram key ↦ count.
    ngrams: KeyMap<u32>,
}

/// Errors loading a model.
#[derive(Debug, thiserror::Error)]
pub enum G2pError {
    /// The model file could not be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// The letter-to-sound section is truncated or malformed.
    #[error("{path}")]
    Decode {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: DecodeError,
    },
    /// The letter-to-sound section decodes but is inconsistent (the text says how).
    #[error("{path}: {message}")]
    Invalid {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
}

/// Training settings.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// N-gram order over graphones.
    pub order: usize,
    /// Hard-EM iterations of the letter/phone alignment.
    pub em_iterations: usize,
    /// N-grams of order ≥ 3 seen fewer times than this are dropped from the stored model.
    pub min_count: u32,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            order: 5,
            em_iterations: 5,
            min_count: 2,
        }
    }
}

/// Whether `word` is in the held-out 5% (a fixed hash of its spelling, so the split does not
/// depend on dictionary order).
pub(crate) fn is_held_out(word: &str) -> bool {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in word.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    mix(h).is_multiple_of(20)
}

/// Dictionary words usable for training or testing: letters and apostrophes only.
pub(crate) fn trainable_words(lex: &Lexicon) -> Vec<(String, Vec<Pron>)> {
    let mut v: Vec<(String, Vec<Pron>)> = lex
        .iter()
        .filter(|(w, _)| !w.is_empty() && w.chars().all(|c| c.is_ascii_lowercase() || c == '\''))
        .map(|(w, p)| (w.to_string(), p.to_vec()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

const N_TOKENS: usize = 41 * 4;
fn chunk_index(c: [Token; 2]) -> usize {
    match c {
        [NO_TOKEN, _] => 0,
        [a, NO_TOKEN] => 1 + a as usize,
        [a, b] => 1 + N_TOKENS + a as usize * N_TOKENS + b as usize,
    }
}
const N_CHUNKS: usize = 1 + N_TOKENS + N_TOKENS * N_TOKENS;

/// Aligns letters to chunks by Viterbi under `cost[letter][chunk]` (−log p); `None` when the
/// word cannot be aligned (more than two phones a letter).
fn align(letters: &[u8], toks: &[Token], cost: &[f32]) -> Option<Vec<[Token; 2]>> {
    let (l, p) = (letters.len(), toks.len());
    if p > 2 * l {
        return None;
    }
    let w = p + 1;
    let mut d = vec![f32::INFINITY; (l + 1) * w];
    let mut back = vec![0u8; (l + 1) * w];
    d[0] = 0.0;
    for i in 1..=l {
        let row = letters[i - 1] as usize * N_CHUNKS;
        for j in 0..=p {
            let mut best = f32::INFINITY;
            let mut arg = 0u8;
            for k in 0..=2usize.min(j) {
                let prev = d[(i - 1) * w + j - k];
                if !prev.is_finite() {
                    continue;
                }
                let c = match k {
                    0 => [NO_TOKEN, NO_TOKEN],
                    1 => [toks[j - 1], NO_TOKEN],
                    _ => [toks[j - 2], toks[j - 1]],
                };
                let v = prev + cost[row + chunk_index(c)];
                if v < best {
                    best = v;
                    arg = k as u8;
                }
            }
            d[i * w + j] = best;
            back[i * w + j] = arg;
        }
    }
    if !d[l * w + p].is_finite() {
        return None;
    }
    let mut out = vec![[NO_TOKEN, NO_TOKEN]; l];
    let mut j = p;
    for i in (1..=l).rev() {
        let k = back[i * w + j] as usize;
        out[i - 1] = match k {
            0 => [NO_TOKEN, NO_TOKEN],
            1 => [toks[j - 1], NO_TOKEN],
            _ => [toks[j - 2], toks[j - 1]],
        };
        j -= k;
    }
    Some(out)
}

fn tokens_of(p: &Pron) -> Vec<Token> {
    p.phones
        .iter()
        .zip(&p.stress)
        .map(|(ph, s)| token(*ph, *s))
        .collect()
}

impl G2p {
    /// The shipped model.
    pub fn builtin() -> G2p {
        G2p::from_bytes(BUILTIN_MODEL, "lexicon/g2p.bin").expect("the shipped g2p model loads")
    }

    /// Trains on `(word, pronunciations)` pairs (words lower case, letters and apostrophes).
    pub fn train(words: &[(String, Vec<Pron>)], opts: &TrainOptions) -> G2p {
        let data: Vec<(Vec<u8>, Vec<Vec<Token>>)> = words
            .iter()
            .map(|(w, ps)| (normalise_word(w), ps.iter().map(tokens_of).collect()))
            .filter(|(l, _)| !l.is_empty())
            .collect();
        // Initial costs: one phone a letter is most likely, nothing next, two phones rare.
        let mut cost = vec![0f32; N_LETTERS * N_CHUNKS];
        for l in 0..N_LETTERS {
            for c in 0..N_CHUNKS {
                cost[l * N_CHUNKS + c] = match c {
                    0 => 2.0,
                    c if c <= N_TOKENS => 1.0,
                    _ => 6.0,
                };
            }
        }
        let mut aligned: Vec<Vec<[Token; 2]>> = Vec::new();
        for it in 0..opts.em_iterations.max(1) {
            aligned.clear();
            let mut counts = vec![0f64; N_LETTERS * N_CHUNKS];
            for (letters, prons) in &data {
                for toks in prons {
                    if let Some(a) = align(letters, toks, &cost) {
                        for (l, c) in letters.iter().zip(&a) {
                            counts[*l as usize * N_CHUNKS + chunk_index(*c)] += 1.0;
                        }
                        aligned.push(a);
                    }
                }
            }
            if it + 1 == opts.em_iterations.max(1) {
                break;
            }
            for l in 0..N_LETTERS {
                let row = &counts[l * N_CHUNKS..(l + 1) * N_CHUNKS];
                let total: f64 = row.iter().sum::<f64>() + 1e-3 * N_CHUNKS as f64;
                for c in 0..N_CHUNKS {
                    cost[l * N_CHUNKS + c] = -(((row[c] + 1e-3) / total).ln()) as f32;
                }
            }
        }
        // Graphone inventory and sequences (aligned[k] pairs with the k-th pronunciation).
        let mut ids: HashMap<(u8, [Token; 2]), u32> = HashMap::new();
        let mut graphones = Vec::new();
        let mut seqs: Vec<Vec<u32>> = Vec::with_capacity(aligned.len());
        let mut k = 0;
        for (letters, prons) in &data {
            for toks in prons {
                if toks.len() > 2 * letters.len() {
                    continue;
                }
                let Some(a) = aligned.get(k) else { break };
                if a.len() != letters.len() {
                    continue;
                }
                k += 1;
                seqs.push(
                    letters
                        .iter()
                        .zip(a)
                        .map(|(l, c)| {
                            *ids.entry((*l, *c)).or_insert_with(|| {
                                graphones.push((*l, *c));
                                (graphones.len() - 1) as u32
                            })
                        })
                        .collect(),
                );
            }
        }
        let v = graphones.len() as u32;
        let (bos, eos) = (v, v + 1);
        let mut contexts: KeyMap<(u32, u32)> = KeyMap::default();
        let mut ngrams: KeyMap<u32> = KeyMap::default();
        for s in &seqs {
            let mut full = vec![bos; opts.order - 1];
            full.extend_from_slice(s);
            full.push(eos);
            for i in (opts.order - 1)..full.len() {
                for n in 1..=opts.order {
                    let ctx = context_key(&full[i + 1 - n..i]);
                    let e = ngrams.entry(ngram_key(ctx, full[i])).or_insert(0);
                    *e += 1;
                    let c = contexts.entry(ctx).or_insert((0, 0));
                    c.0 += 1;
                    if *e == 1 {
                        c.1 += 1;
                    }
                }
            }
        }
        // Prune rare high-order n-grams and contexts (their mass goes to the lower orders).
        let low_ctx: std::collections::HashSet<u64> = {
            let mut s = std::collections::HashSet::new();
            for s2 in &seqs {
                let mut full = vec![bos; opts.order - 1];
                full.extend_from_slice(s2);
                for i in (opts.order - 1)..=full.len() {
                    for n in 1..=2usize.min(opts.order) {
                        s.insert(context_key(&full[i + 1 - n..i]));
                    }
                }
            }
            s
        };
        let mut keep_ng: KeyMap<u32> = KeyMap::default();
        for s in &seqs {
            let mut full = vec![bos; opts.order - 1];
            full.extend_from_slice(s);
            full.push(eos);
            for i in (opts.order - 1)..full.len() {
                for n in 1..=opts.order {
                    let ctx = context_key(&full[i + 1 - n..i]);
                    let key = ngram_key(ctx, full[i]);
                    let c = ngrams[&key];
                    if n <= 2 || c >= opts.min_count {
                        keep_ng.insert(key, c);
                    }
                }
            }
        }
        contexts.retain(|k, c| low_ctx.contains(k) || c.0 >= opts.min_count);
        let mut by_letter = vec![Vec::new(); N_LETTERS];
        for (i, (l, _)) in graphones.iter().enumerate() {
            by_letter[*l as usize].push(i as u32);
        }
        G2p {
            order: opts.order,
            graphones,
            by_letter,
            contexts,
            ngrams: keep_ng,
        }
    }

    /// `(key, count, distinct successors)` of the contexts ending `hist` (oldest first),
    /// shortest first, up to the first one never seen in training.
    fn context_stats(&self, hist: &[u32]) -> Vec<(u64, f64, f64)> {
        let mut out = Vec::with_capacity(self.order);
        for n in 1..=self.order {
            let ctx = context_key(&hist[hist.len() + 1 - n..]);
            let Some(&(total, types)) = self.contexts.get(&ctx) else {
                break;
            };
            out.push((ctx, total as f64, types as f64));
        }
        out
    }

    /// Interpolated Witten–Bell probability of graphone `w` in the contexts `ctxs`:
    /// `p_n(w) = (c(h_n, w) + T(h_n) p_{n-1}(w)) / (c(h_n) + T(h_n))`, from a uniform `p_0`.
    fn prob_in(&self, ctxs: &[(u64, f64, f64)], w: u32) -> f64 {
        let mut p = 1.0 / (self.graphones.len() as f64 + 1.0);
        for &(ctx, total, types) in ctxs {
            let c = self.ngrams.get(&ngram_key(ctx, w)).copied().unwrap_or(0) as f64;
            p = (c + types * p) / (total + types);
        }
        p
    }

    /// Probability of graphone `w` after `hist` (oldest first).
    fn prob(&self, hist: &[u32], w: u32) -> f64 {
        self.prob_in(&self.context_stats(hist), w)
    }

    /// The most probable pronunciation of `word` (letters other than a–z and `'` are ignored;
    /// an empty pronunciation when none are left).
    pub fn predict(&self, word: &str) -> Pron {
        self.predict_n(word, 1).into_iter().next().unwrap_or(Pron {
            phones: Vec::new(),
            stress: Vec::new(),
        })
    }

    /// Up to `n` best pronunciations of `word`, best first.
    pub(crate) fn predict_n(&self, word: &str, n: usize) -> Vec<Pron> {
        let letters = normalise_word(word);
        if letters.is_empty() {
            return Vec::new();
        }
        let v = self.graphones.len() as u32;
        let (bos, eos) = (v, v + 1);
        let beam = 24.max(n);
        // (history, log p, sequence)
        let mut hyps: Vec<(Vec<u32>, f64, Vec<u32>)> =
            vec![(vec![bos; self.order - 1], 0.0, Vec::new())];
        for &l in &letters {
            let mut next: HashMap<Vec<u32>, (f64, Vec<u32>)> = HashMap::new();
            for (hist, lp, seq) in &hyps {
                // The contexts of this history, shortest first, until one was never seen.
                let ctxs = self.context_stats(hist);
                for &g in &self.by_letter[l as usize] {
                    let s = lp + self.prob_in(&ctxs, g).ln();
                    let mut h: Vec<u32> = hist[1..].to_vec();
                    h.push(g);
                    match next.get(&h) {
                        Some((old, _)) if *old >= s => {}
                        _ => {
                            let mut sq = seq.clone();
                            sq.push(g);
                            next.insert(h, (s, sq));
                        }
                    }
                }
            }
            let mut v: Vec<(Vec<u32>, f64, Vec<u32>)> =
                next.into_iter().map(|(h, (s, q))| (h, s, q)).collect();
            v.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.2.cmp(&b.2)));
            v.truncate(beam);
            hyps = v;
            if hyps.is_empty() {
                return Vec::new(); // a letter never seen in training
            }
        }
        for h in hyps.iter_mut() {
            h.1 += self.prob(&h.0, eos).ln();
        }
        hyps.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.2.cmp(&b.2)));
        let mut out: Vec<Pron> = Vec::new();
        for (_, _, seq) in hyps {
            let mut p = Pron {
                phones: Vec::new(),
                stress: Vec::new(),
            };
            for g in seq {
                for &t in &self.graphones[g as usize].1 {
                    if t != NO_TOKEN {
                        let (ph, s) = untoken(t);
                        p.phones.push(ph);
                        p.stress.push(s);
                    }
                }
            }
            if !out.contains(&p) {
                out.push(p);
            }
            if out.len() == n {
                break;
            }
        }
        out
    }

    /// The model as a container section payload.
    pub fn write_section(&self) -> Vec<u8> {
        let mut w = ByteWriter::new();
        w.u32(SECTION_VERSION);
        w.u32(self.order as u32);
        w.u32(self.graphones.len() as u32);
        for (l, c) in &self.graphones {
            w.u8(*l);
            w.u8(c[0]);
            w.u8(c[1]);
        }
        let mut ctx: Vec<(&u64, &(u32, u32))> = self.contexts.iter().collect();
        ctx.sort();
        w.u64(ctx.len() as u64);
        for (k, (a, b)) in ctx {
            w.u64(*k);
            w.u32(*a);
            w.u32(*b);
        }
        let mut ng: Vec<(&u64, &u32)> = self.ngrams.iter().collect();
        ng.sort();
        w.u64(ng.len() as u64);
        for (k, c) in ng {
            w.u64(*k);
            w.u32(*c);
        }
        w.into_bytes()
    }

    /// Reads a section written by [`G2p::write_section`]; `path` names it in errors.
    pub fn read_section(b: &[u8], path: &str) -> Result<G2p, G2pError> {
        let de = |source| G2pError::Decode {
            path: path.into(),
            source,
        };
        let invalid = |message: String| G2pError::Invalid {
            path: path.into(),
            message,
        };
        let mut r = ByteReader::new(b, "G2PN");
        let ver = r.u32().map_err(de)?;
        if ver != SECTION_VERSION {
            return Err(invalid(format!("g2p section version {ver}, this build reads {SECTION_VERSION}; rerun `mouthpiece g2p train`")));
        }
        let order = r.u32().map_err(de)? as usize;
        if !(1..=16).contains(&order) {
            return Err(invalid(format!("n-gram order {order} (expected 1..=16)")));
        }
        // Every count is checked against the bytes left before anything is allocated for it
        // (a graphone is 3 bytes, a context 16, an n-gram 12).
        let ng = r.u32().map_err(de)?;
        let ng = r.check_count(ng.into(), 3, "graphones").map_err(de)?;
        let mut graphones = Vec::with_capacity(ng);
        let mut by_letter = vec![Vec::new(); N_LETTERS];
        for i in 0..ng {
            let l = r.u8().map_err(de)?;
            let c = [r.u8().map_err(de)?, r.u8().map_err(de)?];
            let bad_tok = |t: u8| {
                t != NO_TOKEN && (t as usize / 4 >= 39 || (t % 4 != 3 && !untoken(t).0.is_vowel()))
            };
            if l as usize >= N_LETTERS || bad_tok(c[0]) || bad_tok(c[1]) {
                return Err(invalid(format!("graphone {i} is malformed")));
            }
            by_letter[l as usize].push(i as u32);
            graphones.push((l, c));
        }
        let nc = r.u64().map_err(de)?;
        let nc = r.check_count(nc, 16, "contexts").map_err(de)?;
        let mut contexts = KeyMap::default();
        contexts.reserve(nc);
        for _ in 0..nc {
            let k = r.u64().map_err(de)?;
            let a = r.u32().map_err(de)?;
            let t = r.u32().map_err(de)?;
            contexts.insert(k, (a, t));
        }
        let nn = r.u64().map_err(de)?;
        let nn = r.check_count(nn, 12, "n-grams").map_err(de)?;
        let mut ngrams = KeyMap::default();
        ngrams.reserve(nn);
        for _ in 0..nn {
            let k = r.u64().map_err(de)?;
            let c = r.u32().map_err(de)?;
            ngrams.insert(k, c);
        }
        Ok(G2p {
            order,
            graphones,
            by_letter,
            contexts,
            ngrams,
        })
    }

    /// The model as a container file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut c = Container::new();
        c.put(SECTION, self.write_section());
        c.to_bytes()
    }

    /// Reads a model from container bytes.
    pub fn from_bytes(bytes: &[u8], path: &str) -> Result<G2p, G2pError> {
        let c = Container::from_bytes(bytes, path)?;
        G2p::read_section(c.section(SECTION, path)?, path)
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<G2p, G2pError> {
        let c = Container::load(path)?;
        let p = path.display().to_string();
        G2p::read_section(c.section(SECTION, &p)?, &p)
    }

    /// Number of n-grams stored.
    pub fn n_ngrams(&self) -> usize {
        self.ngrams.len()
    }
}

/// Held-out figures of a model.
#[derive(Clone, Debug, serde::Serialize)]
pub struct G2pEval {
    /// Words evaluated.
    pub n_words: usize,
    /// Fraction of words whose predicted phones (stress stripped) equal one of the
    /// dictionary's pronunciations.
    pub word_accuracy: f64,
    /// Same, against the first pronunciation only.
    pub word_accuracy_first_pron: f64,
    /// Phone edit distance to the closest pronunciation over total reference phones.
    pub phone_error_rate: f64,
    /// Word accuracy with stress digits compared too.
    pub word_accuracy_with_stress: f64,
}

fn edit_distance(a: &[Phone], b: &[Phone]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, x) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, y) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + (x != y) as usize)
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// Evaluates `model` on `(word, pronunciations)` pairs (in parallel).
pub fn evaluate(model: &G2p, words: &[(String, Vec<Pron>)]) -> G2pEval {
    use rayon::prelude::*;
    let per: Vec<(bool, bool, bool, usize, usize)> = words
        .par_iter()
        .map(|(w, refs)| {
            let p = model.predict(w);
            let exact = refs.iter().any(|r| r.phones == p.phones);
            let first = refs[0].phones == p.phones;
            let stress = refs.contains(&p);
            let (d, n) = refs
                .iter()
                .map(|r| (edit_distance(&p.phones, &r.phones), r.phones.len()))
                .min()
                .unwrap_or((0, 0));
            (exact, first, stress, d, n)
        })
        .collect();
    let nw = per.len().max(1) as f64;
    let (d, n) = per.iter().fold((0, 0), |acc, x| (acc.0 + x.3, acc.1 + x.4));
    G2pEval {
        n_words: per.len(),
        word_accuracy: per.iter().filter(|x| x.0).count() as f64 / nw,
        word_accuracy_first_pron: per.iter().filter(|x| x.1).count() as f64 / nw,
        phone_error_rate: d as f64 / n.max(1) as f64,
        word_accuracy_with_stress: per.iter().filter(|x| x.2).count() as f64 / nw,
    }
}

/// The dictionary split into (training, held-out 5%) word lists.
pub fn split_dictionary(lex: &Lexicon) -> (Vec<(String, Vec<Pron>)>, Vec<(String, Vec<Pron>)>) {
    trainable_words(lex)
        .into_iter()
        .partition(|(w, _)| !is_held_out(w))
}
