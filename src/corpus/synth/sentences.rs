//! Sentence selection: texts made of common English words that the CMU dictionary knows,
//! chosen greedily so that the corpus covers as many English diphones as it can.

use crate::phonetics::{Lexicon, Phone};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;

/// The paper's test sentence (section 4); always sentence 0 of the built-in corpus, split `test`.
pub const PAPER_TEST_SENTENCE: &str =
    "That boy ought not to gorge food while sitting round the campfire";

/// Common words the sentences are drawn from (only those the lexicon has are used).
const WORD_POOL: &str = "a about above across after again against air all almost alone along also \
always among an and animal another answer any anything apple are arm around as ask at away baby \
back bad bag ball bank bath bay be beach bear beautiful bed been before began behind believe bell \
below beside best better between big bird black blue board boat body book both bottom box boy \
bread break bright bring brother brown build busy but buy by cake call came can car care carry \
cat catch chair change cheap check cheese child choose church city class clean clear close cloth \
cold come cool copy corner could count country cover cow cross crowd cup cut dark daughter day \
deep did dinner do doctor dog door down draw dream dress drink drive dry during each early earth \
easy eat egg eight end enough even evening every eye face fact fall family far farm fast father \
feel feet fell few field fight fill find fine finger fire first fish five floor flower fly follow \
food foot for forest four free fresh friend from front fruit full funny game garden gave get girl \
give glass go gold good got grass great green ground group grow guess hair half hand happy hard \
has hat have he head hear heart heavy help her here high hill him his hold home hope horse hot \
house how hundred hungry hurry idea if in inch inside into is island it its job join judge jump \
just keep key kind king kitchen knew know lady lake land large last late laugh lead leaf learn \
leave left leg less letter light like line lion listen little live long look lot loud love low \
lunch machine made make man many map mark market may me measure meet men middle might mile milk \
mind minute miss money month moon more morning most mother mountain mouth move much music must my \
name near neck need never new next nice night nine no noise north nose nothing now number of off \
often oil old on once one only open or orange other our out over own page paint paper park part \
party pass pay pen people pick picture piece place plain plan plant play please pleasure point \
poor pull push put queen question quick quiet rain ran reach read ready real red remember rest \
rich ride right ring river road rock roof room rope rose round rule run safe said sail salt same \
sand sat save saw say school sea season seat second see seem sell send seven shape share she \
sheep shell ship shoe shop short should shout show shut side sign silver simple sing sister sit \
six size sky sleep slow small smile smooth snow so soft some son song soon sound south speak \
special spring square stand star start station stay step stick still stone stop story street \
strong study such sugar summer sun sure sweet swim table take talk tall teach tell ten than thank \
that the their them then there these they thick thing think this those though thousand three \
through throw time tired to today together told too took top touch town toy train tree true try \
turn twelve two under until up us use usual valley very village visit voice wait walk wall want \
warm was wash watch water wave way we wear weather week well went were west what wheel when where \
which while white who whole why wide wife wild will win wind window winter wish with woman wood \
word work world would write yard year yellow yes yesterday yet you young your zoo";

/// One planned sentence text with its words and phones (first pronunciation, stress kept).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PlannedText {
    /// The text as written (first letter capitalised, words separated by single spaces).
    pub text: String,
    /// Words in lower case.
    pub words: Vec<String>,
    /// Per word: its phones and vowel stress (the lexicon's first pronunciation).
    pub prons: Vec<(Vec<Phone>, Vec<Option<u8>>)>,
}

/// The diphones of a phone string, with silence at both ends.
fn diphones(phones: &[Phone]) -> Vec<(Phone, Phone)> {
    let mut seq = Vec::with_capacity(phones.len() + 2);
    seq.push(Phone::Sil);
    seq.extend_from_slice(phones);
    seq.push(Phone::Sil);
    seq.windows(2).map(|w| (w[0], w[1])).collect()
}

fn plan_words(lex: &Lexicon, words: &[&str]) -> Option<PlannedText> {
    let mut prons = Vec::with_capacity(words.len());
    for w in words {
        let p = lex.lookup(w)?.first()?;
        prons.push((p.phones.clone(), p.stress.clone()));
    }
    let lower: Vec<String> = words.iter().map(|w| w.to_lowercase()).collect();
    let mut text = lower.join(" ");
    if let Some(first) = text.get(0..1) {
        let up = first.to_uppercase();
        text.replace_range(0..1, &up);
    }
    Some(PlannedText {
        text,
        words: lower,
        prons,
    })
}

/// Chooses `n` sentence texts: sentence 0 is the paper's test sentence, then each next one is
/// the candidate (of a few dozen random word strings drawn with a generator seeded by
/// `(seed, index)`) adding the most diphones not yet covered. The choice of sentence `i` depends
/// only on the seed and sentences `0..i`, so a larger corpus extends a smaller one.
pub(crate) fn choose_sentences(lex: &Lexicon, n: usize, seed: u64) -> Vec<PlannedText> {
    let pool: Vec<&str> = WORD_POOL
        .split_whitespace()
        .filter(|w| lex.lookup(w).is_some())
        .collect();
    let mut out = Vec::with_capacity(n);
    let mut covered: HashSet<(Phone, Phone)> = HashSet::new();
    if n == 0 {
        return out;
    }
    let paper: Vec<&str> = PAPER_TEST_SENTENCE.split_whitespace().collect();
    let first =
        plan_words(lex, &paper).expect("the paper's test sentence is in the CMU dictionary");
    covered.extend(diphones(&flat(&first)));
    out.push(first);
    for i in 1..n {
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut best: Option<(usize, PlannedText)> = None;
        for _ in 0..48 {
            let len = rng.random_range(5..=9);
            let words: Vec<&str> = (0..len)
                .map(|_| pool[rng.random_range(0..pool.len())])
                .collect();
            let Some(cand) = plan_words(lex, &words) else {
                continue;
            };
            let ds: HashSet<(Phone, Phone)> = diphones(&flat(&cand)).into_iter().collect();
            let gain = ds.iter().filter(|d| !covered.contains(d)).count();
            if best.as_ref().is_none_or(|(g, _)| gain > *g) {
                best = Some((gain, cand));
            }
        }
        let (_, chosen) = best.expect("the word pool is not empty");
        covered.extend(diphones(&flat(&chosen)));
        out.push(chosen);
    }
    out
}

/// All phones of a planned text, word after word.
pub(crate) fn flat(t: &PlannedText) -> Vec<Phone> {
    t.prons
        .iter()
        .flat_map(|(p, _)| p.iter().copied())
        .collect()
}

/// Distinct diphones (including silence at the ends) covered by a set of texts.
#[cfg(test)]
pub(crate) fn diphone_coverage(texts: &[PlannedText]) -> usize {
    let mut s = HashSet::new();
    for t in texts {
        s.extend(diphones(&flat(t)));
    }
    s.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_choice_extends_a_smaller_corpus_unchanged() {
        let lex = Lexicon::builtin();
        let a = choose_sentences(&lex, 5, 3);
        let b = choose_sentences(&lex, 8, 3);
        assert_eq!(a[..], b[..5]);
        assert_eq!(a[0].text, PAPER_TEST_SENTENCE);
        assert!(diphone_coverage(&b) > diphone_coverage(&a));
    }
}
