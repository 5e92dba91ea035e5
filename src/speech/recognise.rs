//! Phone recognition with no transcript: a loop over every phone (and silence), optionally
//! weighted by a phone n-gram, searched with the same Viterbi as alignment. Its score is also
//! the yardstick for an alignment's confidence: a transcript that matches the audio scores
//! nearly as well as the free loop.

use super::acoustic::AcousticModel;
use super::features::Features;
use super::graph::{Node, NodeKind, PhoneGraph};
use super::viterbi::{best_path, PathPhone, SearchError, SearchOptions};
use crate::phonetics::Phone;

/// The phones of the loop: every speech phone and silence.
pub fn loop_phones() -> Vec<Phone> {
    Phone::ALL
        .iter()
        .copied()
        .filter(|p| *p != Phone::Sp)
        .collect()
}

/// A free loop over `phones` (base-phone HMMs); `weight(prev, next)` gives the ln weight of
/// moving from one to the next (0 for a flat loop).
pub fn phone_loop(
    am: &AcousticModel,
    phones: &[Phone],
    weight: impl Fn(Phone, Phone) -> f32,
) -> PhoneGraph {
    let n = phones.len();
    let nodes: Vec<Node> = phones
        .iter()
        .enumerate()
        .map(|(i, &p)| Node {
            phone: p,
            model_phone: am.ci_of(p) as u32,
            kind: if p.is_silence() {
                NodeKind::Silence { before: 0 }
            } else {
                NodeKind::Phone {
                    word: 0,
                    pron: 0,
                    index: i as u16,
                }
            },
            next: (0..n as u32).collect(),
            next_weight: phones.iter().map(|&q| weight(p, q)).collect(),
        })
        .collect();
    PhoneGraph {
        nodes,
        starts: (0..n as u32).collect(),
        finals: vec![true; n],
    }
}

/// The best phone sequence of `feats` through `graph` and its score.
pub fn decode(
    graph: &PhoneGraph,
    am: &AcousticModel,
    feats: &Features,
    opts: &SearchOptions,
) -> Result<(Vec<PathPhone>, f32), SearchError> {
    best_path(graph, am, feats, opts)
}

/// Search settings for the free loop used as a yardstick: a narrower beam (the loop's many
/// paths all score alike) and a mild penalty per phone.
pub fn yardstick_options(factor: usize) -> SearchOptions {
    SearchOptions {
        beam: 60.0,
        frame_factor: factor,
        phone_penalty: -2.0,
    }
}

/// How to recognise phones with no transcript.
#[derive(Clone, Debug, PartialEq)]
pub struct RecogniseOptions {
    /// Weight of the phone bigram's ln probabilities against the acoustic scores.
    pub lm_weight: f32,
    /// Added (nats) at every phone: negative favours fewer, longer phones.
    pub phone_penalty: f32,
    /// Search beam, nats.
    pub beam: f32,
}

impl Default for RecogniseOptions {
    fn default() -> Self {
        RecogniseOptions {
            // Chosen on twenty espeak-ng sentences with their phoneme events (phone error 62%
            // there, against 66–80% for weights 6–8), not on the test recordings.
            lm_weight: 3.0,
            phone_penalty: 0.0,
            beam: 80.0,
        }
    }
}

/// The best phone sequence of `audio` (named `name`) under the bigram `lm`, as an alignment
/// tiling the audio (`sil` for pauses; adjacent silences merged).
pub fn recognise_phones(
    am: &AcousticModel,
    audio: &crate::media::Audio,
    lm: &crate::phonetics::phone_lm::PhoneBigram,
    opts: &RecogniseOptions,
    name: &str,
) -> Result<crate::phonetics::Alignment, super::SpeechError> {
    use crate::phonetics::{Alignment, Segment};
    super::audio::check(audio, name)?;
    super::audio::check_not_silent(audio, name)?;
    let rate = am.files.params.sample_rate_hz as u32;
    let audio = super::audio::resample(audio, rate);
    let feats = am.front_end().features(&audio.samples);
    let phones = loop_phones();
    let w = opts.lm_weight;
    let graph = phone_loop(am, &phones, |a, b| w * lm.log_prob(a, b) as f32);
    let search = SearchOptions {
        beam: opts.beam,
        frame_factor: 1,
        phone_penalty: opts.phone_penalty,
    };
    let (path, _) = best_path(&graph, am, &feats, &search).map_err(|source| {
        super::SpeechError::Search {
            path: name.to_string(),
            duration_s: audio.duration_s(),
            source,
        }
    })?;
    let duration_s = audio.duration_s();
    let boundary = |k: usize| feats.boundary_s(k, duration_s);
    let mut segments: Vec<Segment> = Vec::new();
    for p in &path {
        let phone = graph.nodes[p.node as usize].phone;
        let (start_s, end_s) = (boundary(p.start), boundary(p.end));
        if end_s <= start_s {
            continue;
        }
        match segments.last_mut() {
            Some(last) if last.phone.is_silence() && phone.is_silence() => last.end_s = end_s,
            _ => segments.push(Segment {
                phone,
                start_s,
                end_s,
            }),
        }
    }
    Ok(Alignment::new(segments))
}
