//! Phone durations: a log-linear model of duration in context, trained from a corpus's
//! alignments, and turning an utterance into an `Alignment` on the frame grid.
//!
//! `ln d = μ[phone] + s[stress] + w[position in word] + f[phrase-final]`, fitted by
//! backfitting (each effect the shrunk mean residual of its cases) so rare contexts stay
//! near zero. The built-in defaults are Klatt's (1979) inherent durations with his
//! unstressed-vowel shortening and phrase-final lengthening factors.

use super::frontend::{Frontend, PhoneContext, Utterance, WordPosition};
use super::{Alignment, Phone, Segment, WordSpan};
use crate::container::{ByteReader, ByteWriter, DecodeError};

/// Section tag for the model container.
pub(crate) const SECTION: &[u8; 4] = b"DURN";
const SECTION_VERSION: u32 = 1;

/// A phone's inherent duration at a normal rate (Klatt 1979, stressed, non-final), in
/// seconds; `sil` is a sentence-edge pause and `sp` a phrase pause.
pub fn default_duration_s(p: Phone) -> f64 {
    use Phone::*;
    let ms = match p {
        Aa => 240,
        Ae => 230,
        Ah => 140,
        Ao => 240,
        Aw => 260,
        Ay => 250,
        Eh => 150,
        Er => 180,
        Ey => 190,
        Ih => 135,
        Iy => 155,
        Ow => 220,
        Oy => 280,
        Uh => 160,
        Uw => 210,
        B => 85,
        Ch => 135,
        D => 75,
        Dh => 50,
        F => 100,
        G => 80,
        Hh => 80,
        Jh => 100,
        K => 80,
        L => 80,
        M => 70,
        N => 60,
        Ng => 95,
        P => 90,
        R => 80,
        S => 105,
        Sh => 105,
        T => 75,
        Th => 90,
        V => 60,
        W => 80,
        Y => 80,
        Z => 75,
        Zh => 90,
        Sil => 200,
        Sp => 120,
    };
    ms as f64 / 1000.0
}

/// Stress classes: consonant/pause, unstressed, primary, secondary.
fn stress_class(c: &PhoneContext) -> usize {
    match (c.phone.is_vowel(), c.stress) {
        (false, _) => 0,
        (true, Some(0)) => 1,
        (true, Some(1)) | (true, None) => 2,
        (true, Some(_)) => 3,
    }
}

/// Phone durations in context.
#[derive(Clone, Debug, PartialEq)]
pub struct DurationModel {
    /// Mean log duration (ln s) per phone, by `Phone::index`.
    pub log_mean: Vec<f64>,
    /// Additive log effects of stress class (4), word position (5), phrase-final (2).
    pub stress_effect: Vec<f64>,
    /// Effect of the position in the word (initial, medial, final), ln s.
    pub position_effect: Vec<f64>,
    /// Effect of phrase-final position, ln s.
    pub final_effect: Vec<f64>,
    /// Shortest segment in seconds before frame rounding.
    pub min_duration_s: f64,
    /// Examples trained on, and skipped because their phones did not match the text.
    pub n_trained: usize,
    /// Sentences training skipped (phones not matching their text).
    pub n_skipped: usize,
}

impl DurationModel {
    /// English defaults without a corpus (Klatt's durations and rules).
    pub fn builtin_default() -> Self {
        let log_mean = Phone::ALL
            .iter()
            .map(|p| default_duration_s(*p).ln())
            .collect();
        DurationModel {
            log_mean,
            // Unstressed vowels about 0.6 of stressed, secondary 0.85 (Klatt's rules 7–8).
            stress_effect: vec![0.0, 0.6f64.ln(), 0.0, 0.85f64.ln()],
            // Non-word-final vowels and consonants shortened (Klatt rule 3: 0.85).
            position_effect: vec![0.85f64.ln(), 0.85f64.ln(), 0.0, 0.0, 0.0],
            // Phrase-final lengthening (Klatt rule 2: 1.4).
            final_effect: vec![0.0, 1.4f64.ln()],
            min_duration_s: 0.03,
            n_trained: 0,
            n_skipped: 0,
        }
    }

    /// Learns durations from `(text, alignment)` examples: the alignment's speech phones are
    /// matched against the front end's phones of the text (or of the alignment's words) to
    /// know stress and word/phrase position; examples that do not match are skipped and
    /// counted. Phones never seen keep the built-in defaults.
    pub fn train(examples: &[(Option<&str>, &Alignment)], fe: &Frontend) -> Self {
        let mut m = DurationModel::builtin_default();
        // (context, observed ln duration)
        let mut obs: Vec<(PhoneContext, f64)> = Vec::new();
        for (text, a) in examples {
            let words_text;
            let text = match text {
                Some(t) => *t,
                None if !a.words.is_empty() => {
                    words_text = a
                        .words
                        .iter()
                        .map(|w| w.text.as_str())
                        .collect::<Vec<_>>()
                        .join(" ");
                    &words_text
                }
                None => {
                    m.n_skipped += 1;
                    continue;
                }
            };
            match match_alignment(fe, text, a) {
                Some(ctx) => {
                    m.n_trained += 1;
                    for (c, s) in ctx.into_iter().zip(&a.segments) {
                        if s.duration_s() > 0.0 {
                            obs.push((c, s.duration_s().ln()));
                        }
                    }
                }
                None => m.n_skipped += 1,
            }
        }
        if obs.is_empty() {
            return m;
        }
        let shrink = 5.0;
        let n_ph = Phone::ALL.len();
        let predict = |m: &DurationModel, c: &PhoneContext, skip: usize| -> f64 {
            let mut v = 0.0;
            if skip != 0 {
                v += m.log_mean[c.phone.index()];
            }
            if skip != 1 {
                v += m.stress_effect[stress_class(c)];
            }
            if skip != 2 {
                v += m.position_effect[c.position.index()];
            }
            if skip != 3 {
                v += m.final_effect[c.phrase_final as usize];
            }
            v
        };
        m.stress_effect = vec![0.0; 4];
        m.position_effect = vec![0.0; 5];
        m.final_effect = vec![0.0; 2];
        for _ in 0..10 {
            for which in 0..4 {
                let size = [n_ph, 4, 5, 2][which];
                let mut sum = vec![0.0; size];
                let mut cnt = vec![0.0; size];
                for (c, y) in &obs {
                    let k = match which {
                        0 => c.phone.index(),
                        1 => stress_class(c),
                        2 => c.position.index(),
                        _ => c.phrase_final as usize,
                    };
                    sum[k] += y - predict(&m, c, which);
                    cnt[k] += 1.0;
                }
                for k in 0..size {
                    match which {
                        // Phone means shrink towards the default.
                        0 => {
                            let prior = default_duration_s(Phone::ALL[k]).ln() - m.stress_effect[0];
                            m.log_mean[k] = (sum[k] + shrink * prior) / (cnt[k] + shrink);
                        }
                        1 => m.stress_effect[k] = sum[k] / (cnt[k] + shrink),
                        2 => m.position_effect[k] = sum[k] / (cnt[k] + shrink),
                        _ => m.final_effect[k] = sum[k] / (cnt[k] + shrink),
                    }
                }
            }
        }
        m
    }

    /// Duration of one phone in context at rate 1, in seconds.
    pub fn duration_s(&self, c: &PhoneContext) -> f64 {
        (self.log_mean[c.phone.index()]
            + self.stress_effect[stress_class(c)]
            + self.position_effect[c.position.index()]
            + self.final_effect[c.phrase_final as usize])
            .exp()
            .max(self.min_duration_s)
    }

    /// The utterance's alignment at speaking rate `rate` (2 = twice as fast) on a grid of
    /// `fps` frames a second: boundaries are the running sum of durations rounded to frames
    /// (so rounding never accumulates), each phone at least one frame long; word spans set.
    pub fn alignment(&self, utt: &Utterance, rate: f64, fps: f64) -> Alignment {
        let rate = if rate.is_finite() && rate > 0.0 {
            rate
        } else {
            1.0
        };
        let fps = if fps.is_finite() && fps > 0.0 {
            fps
        } else {
            25.0
        };
        let mut t = 0.0;
        let mut prev_frame: i64 = 0;
        let mut segs = Vec::with_capacity(utt.phones.len());
        for c in &utt.phones {
            t += self.duration_s(c) / rate;
            let f = ((t * fps).round() as i64).max(prev_frame + 1);
            segs.push(Segment {
                phone: c.phone,
                start_s: prev_frame as f64 / fps,
                end_s: f as f64 / fps,
            });
            prev_frame = f;
        }
        let mut a = Alignment::new(segs);
        let mut i = 0;
        while i < utt.phones.len() {
            if let Some(w) = utt.phones[i].word {
                let j = (i..utt.phones.len())
                    .find(|&k| utt.phones[k].word != Some(w))
                    .unwrap_or(utt.phones.len());
                a.words.push(WordSpan {
                    text: utt.words[w].text.clone(),
                    first_segment: i,
                    end_segment: j,
                });
                i = j;
            } else {
                i += 1;
            }
        }
        a
    }

    /// The model as a container section payload.
    pub fn write_section(&self) -> Vec<u8> {
        let mut w = ByteWriter::new();
        w.u32(SECTION_VERSION);
        w.f64s(&self.log_mean);
        w.f64s(&self.stress_effect);
        w.f64s(&self.position_effect);
        w.f64s(&self.final_effect);
        w.f64(self.min_duration_s);
        w.u64(self.n_trained as u64);
        w.u64(self.n_skipped as u64);
        w.into_bytes()
    }

    /// Reads a section written by [`DurationModel::write_section`].
    pub fn read_section(b: &[u8]) -> Result<Self, DecodeError> {
        let mut r = ByteReader::new(b, "DURN");
        let bad = |what: String| DecodeError {
            section: "DURN",
            offset: 0,
            what,
        };
        let v = r.u32()?;
        if v != SECTION_VERSION {
            return Err(bad(format!(
                "duration section version {v}, expected {SECTION_VERSION}"
            )));
        }
        let m = DurationModel {
            log_mean: r.f64s()?,
            stress_effect: r.f64s()?,
            position_effect: r.f64s()?,
            final_effect: r.f64s()?,
            min_duration_s: r.f64()?,
            n_trained: r.u64()? as usize,
            n_skipped: r.u64()? as usize,
        };
        let sizes = [
            m.log_mean.len(),
            m.stress_effect.len(),
            m.position_effect.len(),
            m.final_effect.len(),
        ];
        if sizes != [Phone::ALL.len(), 4, 5, 2] {
            return Err(bad(format!(
                "table sizes {sizes:?}, expected [41, 4, 5, 2]"
            )));
        }
        if !(m
            .log_mean
            .iter()
            .chain(&m.stress_effect)
            .chain(&m.position_effect)
            .chain(&m.final_effect)
            .all(|x| x.is_finite())
            && m.min_duration_s >= 0.0)
        {
            return Err(bad("non-finite duration parameters".into()));
        }
        Ok(m)
    }
}

/// Contexts for each segment of `a`, if its phones are the front end's phones of `text` with
/// pauses (`sil`/`sp`) anywhere between words.
pub(crate) fn match_alignment(
    fe: &Frontend,
    text: &str,
    a: &Alignment,
) -> Option<Vec<PhoneContext>> {
    let mut utt = fe.phones(text).ok()?;
    let speech: Vec<Phone> = a
        .segments
        .iter()
        .map(|s| s.phone)
        .filter(|p| !p.is_silence())
        .collect();
    // Word by word, the front end's pronunciation or, where the alignment has another of the
    // word's (the aligner chooses among them: "the" as /dh iy/), that one.
    let mut k = 0;
    let mut changed = false;
    for w in utt.words.iter_mut() {
        let rest = &speech[k.min(speech.len())..];
        if rest.starts_with(&w.phones) {
            k += w.phones.len();
            continue;
        }
        let other = fe
            .variants_of(&w.text)
            .into_iter()
            .filter(|p| !p.phones.is_empty() && rest.starts_with(&p.phones))
            .max_by_key(|p| p.phones.len())?;
        k += other.phones.len();
        w.phones = other.phones;
        w.stress = other.stress;
        changed = true;
    }
    if changed {
        // The phones again from the words (their pauses come from the alignment below).
        utt = Utterance::from_words(utt.words, &[]);
    }
    let words: Vec<&PhoneContext> = utt
        .phones
        .iter()
        .filter(|c| !c.phone.is_silence())
        .collect();
    if speech.len() != words.len() || speech.iter().zip(&words).any(|(p, c)| *p != c.phone) {
        return None;
    }
    // Rebuild contexts with the pauses the alignment actually has.
    let mut breaks = Vec::new();
    let mut k = 0;
    for s in &a.segments {
        if s.phone.is_silence() {
            if k > 0 {
                if let Some(w) = words[k - 1].word {
                    if !breaks.contains(&w) {
                        breaks.push(w);
                    }
                }
            }
        } else {
            k += 1;
        }
    }
    let rebuilt = Utterance::from_words(utt.words.clone(), &breaks);
    let speech_ctx: Vec<PhoneContext> = rebuilt
        .phones
        .into_iter()
        .filter(|c| !c.phone.is_silence())
        .collect();
    let mut it = speech_ctx.into_iter();
    let out: Vec<PhoneContext> = a
        .segments
        .iter()
        .map(|s| {
            if s.phone.is_silence() {
                PhoneContext {
                    phone: s.phone,
                    stress: None,
                    word: None,
                    position: WordPosition::Pause,
                    phrase_final: false,
                }
            } else {
                it.next().expect("counts matched above")
            }
        })
        .collect();
    Some(out)
}
