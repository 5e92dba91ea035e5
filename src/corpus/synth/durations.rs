//! Phone durations: an intrinsic duration per phone class, lengthened under stress and before a
//! pause (phrase-final lengthening), scaled by a per-sentence speaking rate, with a little
//! jitter. Boundaries fall on whole audio samples so the voice and the labels agree exactly.

use super::sentences::PlannedText;
use crate::phonetics::{Alignment, Height, Manner, Phone, Segment, WordSpan};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Sample rate of the talker's voice; segment boundaries are multiples of one sample.
pub(crate) const SAMPLE_RATE_HZ: u32 = 16_000;

/// Intrinsic duration of a phone in seconds (unstressed, mid-phrase, rate 1).
pub(crate) fn intrinsic_duration_s(p: Phone) -> f64 {
    let f = p.features();
    match f.manner {
        Manner::Vowel => match f.height {
            Height::Low => 0.105,
            Height::Mid => 0.085,
            _ => {
                if matches!(p, Phone::Ih | Phone::Uh) {
                    0.065
                } else {
                    0.090
                }
            }
        },
        Manner::Diphthong => 0.140,
        Manner::Stop => 0.075,
        Manner::Affricate => 0.100,
        Manner::Fricative => {
            if p == Phone::Hh {
                0.060
            } else {
                0.095
            }
        }
        Manner::Nasal => 0.065,
        Manner::Liquid => 0.060,
        Manner::Glide => 0.055,
        Manner::Silence => 0.150,
    }
}

fn round_to_sample(t_s: f64) -> f64 {
    let sr = SAMPLE_RATE_HZ as f64;
    (t_s * sr).round() / sr
}

/// Times a planned text: silence at both ends, short pauses after some words, and each
/// phone's duration from its class, stress, phrase position and the sentence's speaking rate.
/// The result tiles `[0, end]` with boundaries on whole samples.
pub(crate) fn time_sentence(text: &PlannedText, rng: &mut ChaCha8Rng) -> Alignment {
    let rate = rng.random_range(0.85..1.18); // > 1 = slower
    let mut items: Vec<(Phone, f64)> = Vec::new();
    let mut words = Vec::new();
    items.push((Phone::Sil, rng.random_range(0.30..0.50)));
    let n_words = text.prons.len();
    for (wi, (phones, stress)) in text.prons.iter().enumerate() {
        let last_word = wi + 1 == n_words;
        let pause_after = !last_word && rng.random_bool(0.18);
        let pre_boundary = last_word || pause_after;
        // The last vowel of the word gets phrase-final lengthening before a boundary.
        let last_vowel = phones.iter().rposition(|p| p.is_vowel());
        let first = items.len();
        for (k, (&p, &st)) in phones.iter().zip(stress).enumerate() {
            let mut d = intrinsic_duration_s(p);
            if p.is_vowel() {
                d *= match st {
                    Some(1) => 1.30,
                    Some(2) => 1.05,
                    _ => 0.70,
                };
            }
            if pre_boundary && last_vowel.is_some_and(|v| k >= v) {
                d *= 1.35;
            }
            d *= rate * rng.random_range(0.88..1.12);
            items.push((p, d.max(0.03)));
        }
        words.push(WordSpan {
            text: text.words[wi].clone(),
            first_segment: first,
            end_segment: items.len(),
        });
        if pause_after {
            items.push((Phone::Sp, rng.random_range(0.08..0.20)));
        }
    }
    items.push((Phone::Sil, rng.random_range(0.30..0.50)));
    let mut segments = Vec::with_capacity(items.len());
    let mut t = 0.0;
    let mut t_exact = 0.0;
    for (p, d) in items {
        t_exact += d;
        let end = round_to_sample(t_exact).max(t + 1.0 / SAMPLE_RATE_HZ as f64);
        segments.push(Segment {
            phone: p,
            start_s: t,
            end_s: end,
        });
        t = end;
    }
    Alignment { segments, words }
}
