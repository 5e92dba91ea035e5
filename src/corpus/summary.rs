//! What a corpus holds (`corpus info`): sentences per split, frames and minutes, which
//! sentences have alignments, audio and text, phones per phone class, and flagged frames.

use super::{CorpusError, CorpusSource, Split};
use crate::phonetics::Manner;
use std::collections::BTreeMap;

/// Counts over a whole corpus.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CorpusSummary {
    /// Frames per second.
    pub frame_rate: f64,
    /// Frame width and height in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Sentences in the train split.
    pub train_sentences: usize,
    /// Sentences in the test split.
    pub test_sentences: usize,
    /// Frames over all sentences.
    pub frames: usize,
    /// Their length in minutes.
    pub minutes: f64,
    /// Sentences with a phone alignment.
    pub aligned_sentences: usize,
    /// Sentences with a recording.
    pub audio_sentences: usize,
    /// Sentences with their text.
    pub text_sentences: usize,
    /// Phone segments per phone class (manner of articulation: `vowel`, `stop`, …,
    /// `silence`), over the aligned sentences.
    pub phones_per_class: BTreeMap<String, usize>,
    /// Phone segments per phone (`aa`, `b`, …).
    pub phones: BTreeMap<String, usize>,
    /// Frames whose landmarks failed the fit's quality test.
    pub flagged_frames: usize,
    /// Their share of all frames.
    pub flagged_share: f64,
}

/// The class name of a manner of articulation.
fn class_name(m: Manner) -> &'static str {
    match m {
        Manner::Stop => "stop",
        Manner::Fricative => "fricative",
        Manner::Affricate => "affricate",
        Manner::Nasal => "nasal",
        Manner::Liquid => "liquid",
        Manner::Glide => "glide",
        Manner::Vowel => "vowel",
        Manner::Diphthong => "diphthong",
        Manner::Silence => "silence",
    }
}

/// Counts what `corpus` holds, reading each sentence's alignment and recording but no frames.
pub fn summarise(corpus: &dyn CorpusSource) -> Result<CorpusSummary, CorpusError> {
    let info = corpus.info();
    let mut s = CorpusSummary {
        frame_rate: info.frame_rate,
        width: info.width,
        height: info.height,
        train_sentences: 0,
        test_sentences: 0,
        frames: 0,
        minutes: 0.0,
        aligned_sentences: 0,
        audio_sentences: 0,
        text_sentences: 0,
        phones_per_class: BTreeMap::new(),
        phones: BTreeMap::new(),
        flagged_frames: 0,
        flagged_share: 0.0,
    };
    for (i, sent) in corpus.sentences().iter().enumerate() {
        match sent.split {
            Split::Train => s.train_sentences += 1,
            Split::Test => s.test_sentences += 1,
        }
        s.frames += sent.n_frames;
        s.flagged_frames += sent.flagged_frames.len();
        s.text_sentences += usize::from(sent.text.as_deref().is_some_and(|t| !t.trim().is_empty()));
        if let Some(a) = corpus.load_alignment(i)? {
            s.aligned_sentences += 1;
            for seg in &a.segments {
                *s.phones_per_class
                    .entry(class_name(seg.phone.features().manner).into())
                    .or_default() += 1;
                *s.phones.entry(seg.phone.name().into()).or_default() += 1;
            }
        }
        s.audio_sentences += usize::from(corpus.load_audio(i)?.is_some());
    }
    s.minutes = s.frames as f64 / info.frame_rate / 60.0;
    s.flagged_share = s.flagged_frames as f64 / s.frames.max(1) as f64;
    Ok(s)
}
