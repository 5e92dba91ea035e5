//! Forced alignment: a transcript's words (every dictionary pronunciation, letter-to-sound for
//! the rest) aligned to speech audio, giving phone and word times with scores.

use super::acoustic::AcousticModel;
use super::adapt::{path_senones, path_stats, self_adapt, AdaptStats};
use super::audio;
use super::features::FrontEnd;
use super::graph::{EdgeSilence, NodeKind, PhoneGraph, WordChoice};
use super::refine::path_bounds;
use super::viterbi::{best_path, SearchError, SearchOptions};
use super::SpeechError;
use crate::media::Audio;
use crate::phonetics::PronSource;
use crate::phonetics::{Alignment, Frontend, Phone, Segment, WordSpan};

/// The yardstick gap (nats per frame) at which confidence is ½: on the shipped recordings a
/// matching transcript falls 0.4–1.2 nats below the yardstick, another sentence's 4–9.
pub const CONFIDENCE_MIDPOINT_NATS: f64 = 2.5;
/// How quickly confidence falls around the midpoint (nats).
pub const CONFIDENCE_WIDTH_NATS: f64 = 0.5;

/// Confidence (0–1) of an alignment whose states fall `gap` nats per frame below the
/// yardstick.
pub fn confidence_of_gap(gap: f64) -> f64 {
    1.0 / (1.0 + ((gap - CONFIDENCE_MIDPOINT_NATS) / CONFIDENCE_WIDTH_NATS).exp())
}

/// How to align.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignOptions {
    /// The Viterbi search.
    pub search: SearchOptions,
    /// Passes of self-adaptation: align, adapt the means to this recording, align again.
    pub self_adapt_passes: usize,
    /// MAP prior weight (frames) for self-adaptation.
    pub self_adapt_tau: f64,
    /// Whether the audio must begin and end with silence.
    pub edge_silence: EdgeSilence,
    /// Scale of the ln probabilities whose posterior places each boundary below the frame
    /// ([`posterior_boundaries`]); 0 keeps the best path's frame boundaries.
    pub boundary_posterior_scale: f32,
}

/// The default [`AlignOptions::boundary_posterior_scale`]: the best of 0.2, 0.1, 0.07, 0.05,
/// 0.03 and 0.02 on the built-in talker's 194 labelled boundaries (0.05 and 0.07 tie there).
pub const BOUNDARY_POSTERIOR_SCALE: f32 = 0.05;

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            search: SearchOptions::default(),
            self_adapt_passes: 0,
            self_adapt_tau: 50.0,
            edge_silence: EdgeSilence::default(),
            boundary_posterior_scale: BOUNDARY_POSTERIOR_SCALE,
        }
    }
}

/// One aligned phone with its score.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneScore {
    /// The phone.
    pub phone: Phone,
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// The word it belongs to (index into the result's words), `None` for silence.
    pub word: Option<usize>,
    /// Mean acoustic ln likelihood per 10 ms of its frames.
    pub log_likelihood_per_frame: f64,
}

/// What forced alignment found.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignResult {
    /// Phones (with `sil`/`sp` where the talker paused) and word spans, tiling the audio.
    pub alignment: Alignment,
    /// Every aligned phone with its score.
    pub phones: Vec<PhoneScore>,
    /// The words aligned, as spoken (numbers spelled out, lower case).
    pub words: Vec<String>,
    /// Words whose pronunciation came from letter-to-sound.
    pub letter_to_sound: Vec<String>,
    /// Tokens of the text that had nothing to say (no letters or digits).
    pub skipped: Vec<String>,
    /// Mean acoustic ln likelihood per 10 ms over the utterance.
    pub log_likelihood_per_frame: f64,
    /// The yardstick: mean ln likelihood per 10 ms of the best base-phone state of each
    /// frame, whatever the text (on a sample of frames).
    pub free_log_likelihood_per_frame: f64,
    /// How far (nats per frame) the aligned states fall below the yardstick.
    pub yardstick_gap_nats: f64,
    /// How well the transcript explains the audio, 0–1: [`confidence_of_gap`] of the
    /// yardstick gap times [`voicing_factor`]; below ½ the text most likely does not match
    /// the audio, or the audio is not speech.
    pub confidence: f64,
    /// The half second where the transcript fits the audio worst (start, end in seconds).
    pub worst_s: (f64, f64),
    /// Words that fit the audio far worse than the rest, where the whole fits well (confidence
    /// ½ or more): a word the transcript has but the recording does not say is squeezed
    /// between its neighbours or laid over a pause, and scores so.
    pub doubtful_words: Vec<DoubtfulWord>,
    /// Pauses between words that score like speech, where the whole fits well (confidence ½
    /// or more): a word said but left out of the transcript is laid over a pause, however
    /// short ([`long_pauses`](Self::long_pauses) checks the long ones by their voicing).
    pub spoken_pauses: Vec<SpokenPause>,
    /// The share of voiced 30 ms windows under the transcript's vowels (a sample of them);
    /// `None` when it has none.
    pub voiced_vowel_share: Option<f64>,
    /// Each pause of at least [`LONG_PAUSE_S`] the alignment holds (start, end in seconds)
    /// with the share of its 30 ms windows that are voiced: a transcript that lacks words
    /// leaves their speech in a pause, and speech is mostly voiced where a pause is not.
    pub long_pauses: Vec<(f64, f64, Option<f64>)>,
    /// Length of the audio, seconds.
    pub duration_s: f64,
    /// Silence at both ends was asked for but the audio is too short for it with the phones:
    /// it was made optional.
    pub edge_silence_relaxed: bool,
}

/// The words of `text` with their pronunciations, and the tokens that had none.
pub fn words_of_text(text: &str, fe: &Frontend) -> (Vec<WordChoice>, Vec<String>, Vec<String>) {
    let mut words = Vec::new();
    let mut g2p = Vec::new();
    let mut skipped = Vec::new();
    for token in fe.normalise(text) {
        if token.words.is_empty() {
            skipped.push(token.written.clone());
        }
        for w in &token.words {
            match fe.prons_of(w) {
                Some((prons, source)) => {
                    let prons: Vec<Vec<Phone>> = prons
                        .into_iter()
                        .map(|p| p.phones.into_iter().filter(|p| !p.is_silence()).collect())
                        .filter(|p: &Vec<Phone>| !p.is_empty())
                        .collect();
                    if prons.is_empty() {
                        skipped.push(w.text.clone());
                        continue;
                    }
                    if source == PronSource::LetterToSound {
                        g2p.push(w.text.clone());
                    }
                    words.push(WordChoice {
                        text: w.text.clone(),
                        prons,
                    });
                }
                None => skipped.push(w.text.clone()),
            }
        }
    }
    (words, g2p, skipped)
}

/// Aligns transcripts to audio with one acoustic model.
#[derive(Debug)]
pub struct Aligner {
    /// The acoustic model.
    pub model: AcousticModel,
    front: FrontEnd,
    /// How to align.
    pub options: AlignOptions,
}

impl Aligner {
    /// An aligner with `model`.
    pub fn new(model: AcousticModel, options: AlignOptions) -> Aligner {
        let front = model.front_end();
        Aligner {
            model,
            front,
            options,
        }
    }

    /// The alignment graph of `words` for audio of `n_frames` feature frames: with silence at
    /// the edges as the options say, optional when the audio is too short for it.
    /// (The second value says whether required edge silence had to be made optional.)
    fn graph(&self, words: &[WordChoice], n_frames: usize) -> (PhoneGraph, bool) {
        let ns = self.model.files.mdef.n_emit_state;
        let g = PhoneGraph::for_words(words, &self.model, self.options.edge_silence);
        if self.options.edge_silence == EdgeSilence::Required && g.min_frames(ns) > n_frames {
            let optional = PhoneGraph::for_words(words, &self.model, EdgeSilence::Optional);
            return (optional, true);
        }
        (g, false)
    }

    /// Aligns `text` to `audio` (named `name` in messages).
    pub fn align_text(
        &self,
        audio: &Audio,
        text: &str,
        fe: &Frontend,
        name: &str,
    ) -> Result<AlignResult, SpeechError> {
        let (words, g2p, skipped) = words_of_text(text, fe);
        if words.is_empty() {
            return Err(SpeechError::NoWords {
                text: text.to_string(),
            });
        }
        let mut r = self.align_words(audio, &words, name)?;
        r.letter_to_sound = g2p;
        r.skipped = skipped;
        Ok(r)
    }

    /// Aligns `words` to `audio` and returns the adaptation statistics of the aligned frames.
    pub fn align_for_adaptation(
        &self,
        audio: &Audio,
        words: &[WordChoice],
        name: &str,
    ) -> Result<AdaptStats, SpeechError> {
        audio::check(audio, name)?;
        let (audio, feats) = self.model.features(&self.front, audio, 1);
        let (graph, _) = self.graph(words, feats.n_frames());
        let opts = SearchOptions {
            frame_factor: 1,
            ..self.options.search.clone()
        };
        let (path, _) = best_path(&graph, &self.model, &feats, &opts).map_err(|source| {
            SpeechError::Search {
                path: name.to_string(),
                duration_s: audio.duration_s(),
                source,
            }
        })?;
        Ok(path_stats(&graph, &self.model, &feats, &path, 1))
    }

    /// Aligns `words` (in order, each with its pronunciations) to `audio`.
    pub fn align_words(
        &self,
        audio: &Audio,
        words: &[WordChoice],
        name: &str,
    ) -> Result<AlignResult, SpeechError> {
        audio::check(audio, name)?;
        audio::check_not_silent(audio, name)?;
        let factor = self.options.search.frame_factor.max(1);
        let (audio, feats) = self.model.features(&self.front, audio, factor);
        let rate = audio.sample_rate;
        let (graph, edge_silence_relaxed) = self.graph(words, feats.n_frames());
        // The beam can cut every path that reaches the end in time; widen it before giving up.
        let search = |model: &AcousticModel| {
            let mut opts = self.options.search.clone();
            let mut last = None;
            for widen in [1.0f32, 3.0, f32::INFINITY] {
                opts.beam = self.options.search.beam * widen;
                match best_path(&graph, model, &feats, &opts) {
                    Ok(r) => return Ok(r),
                    Err(e @ SearchError::TooShort { .. }) => {
                        last = Some(e);
                        break;
                    }
                    Err(e) => last = Some(e),
                }
            }
            Err(SpeechError::Search {
                path: name.to_string(),
                duration_s: audio.duration_s(),
                source: last.expect("at least one search ran"),
            })
        };
        let (path, adapted) = self_adapt(
            &self.model,
            &graph,
            &feats,
            factor,
            (self.options.self_adapt_passes, self.options.self_adapt_tau),
            search(&self.model)?.0,
            |m| search(m).map(|r| r.0),
        )?;
        let duration_s = audio.duration_s();
        let bounds = path_bounds(
            &graph,
            adapted.as_ref().unwrap_or(&self.model),
            &feats,
            &path,
            factor,
            self.options.boundary_posterior_scale,
            duration_s,
        );
        let mut phones = Vec::with_capacity(path.len());
        let mut segments = Vec::with_capacity(path.len());
        let mut spans: Vec<WordSpan> = Vec::new();
        let mut total_acoustic = 0f64;
        for (i, p) in path.iter().enumerate() {
            let node = &graph.nodes[p.node as usize];
            let (start_s, end_s) = (bounds[i], bounds[i + 1]);
            let frames = (p.end - p.start).max(1) as f64 / factor as f64;
            total_acoustic += p.acoustic as f64 / factor as f64;
            let word = match node.kind {
                NodeKind::Phone { word, .. } => Some(word as usize),
                NodeKind::Silence { .. } => None,
            };
            if end_s <= start_s {
                continue;
            }
            if let Some(w) = word {
                match spans.last_mut() {
                    Some(s)
                        if s.text == words[w].text
                            && s.end_segment == segments.len()
                            && is_same_word(&phones, w) =>
                    {
                        s.end_segment += 1
                    }
                    _ => spans.push(WordSpan {
                        text: words[w].text.clone(),
                        first_segment: segments.len(),
                        end_segment: segments.len() + 1,
                    }),
                }
            }
            phones.push(PhoneScore {
                phone: node.phone,
                start_s,
                end_s,
                word,
                log_likelihood_per_frame: p.acoustic as f64 / factor as f64 / frames,
            });
            segments.push(Segment {
                phone: node.phone,
                start_s,
                end_s,
            });
        }
        let mut alignment = Alignment::new(segments);
        alignment.words = spans;
        let n10 = feats.n_frames() as f64 / factor as f64;
        let model = adapted.as_ref().unwrap_or(&self.model);
        // The senone the path scores at each frame, for the yardstick and the words' check.
        let senones = path_senones(&graph, model, &feats, &path);
        let (gap, free_per_frame, worst_s) =
            yardstick_gap(model, &feats, &senones, factor, duration_s);
        let vowels: Vec<(f64, f64)> = alignment
            .segments
            .iter()
            .filter(|s| s.phone.is_vowel())
            .map(|s| (s.start_s, s.end_s))
            .collect();
        let voiced_vowel_share =
            super::voicing::voiced_share(&audio.samples, rate, &vowels, VOICING_WINDOWS);
        let long_pauses = alignment
            .segments
            .iter()
            .filter(|s| s.phone.is_silence() && s.end_s - s.start_s >= LONG_PAUSE_S)
            .map(|s| {
                let share = super::voicing::voiced_share(
                    &audio.samples,
                    rate,
                    &[(s.start_s, s.end_s)],
                    VOICING_WINDOWS,
                );
                (s.start_s, s.end_s, share)
            })
            .collect();

        let confidence = confidence_of_gap(gap) * voicing_factor(voiced_vowel_share);
        // Below ½ the whole is in doubt, which the confidence says.
        let (doubtful_words, spoken_pauses) = if confidence >= 0.5 {
            doubtful_spans(
                model,
                &feats,
                &graph,
                (&path, &bounds),
                &senones,
                &alignment,
                factor,
            )
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(AlignResult {
            alignment,
            phones,
            words: words.iter().map(|w| w.text.clone()).collect(),
            letter_to_sound: Vec::new(),
            skipped: Vec::new(),
            log_likelihood_per_frame: total_acoustic / n10.max(1.0),
            free_log_likelihood_per_frame: free_per_frame,
            confidence,
            yardstick_gap_nats: gap,
            worst_s,
            doubtful_words,
            spoken_pauses,
            voiced_vowel_share,
            long_pauses,
            duration_s,
            edge_silence_relaxed,
        })
    }
}

/// At or below this share of voiced windows under its vowels, the audio is taken for noise,
/// not speech (confidence 0); at or above [`VOICED_SHARE`] voicing does not lower the
/// confidence. Measured (`align --json`'s `voiced_vowel_share`): bobby, mary and damon
/// 0.90–1.0, mary in white noise at about −1 dB SNR 1.0, espeak-ng 1.0; white noise 0.0,
/// pink 0.11, brown 0.14.
pub const UNVOICED_SHARE: f64 = 0.25;
/// See [`UNVOICED_SHARE`].
pub const VOICED_SHARE: f64 = 0.6;

/// How much the voicing under the vowels leaves of the confidence, 0–1 (1 with no vowels).
pub fn voicing_factor(voiced_vowel_share: Option<f64>) -> f64 {
    voiced_vowel_share.map_or(1.0, |s| {
        ((s - UNVOICED_SHARE) / (VOICED_SHARE - UNVOICED_SHARE)).clamp(0.0, 1.0)
    })
}

/// Windows of the vowels the voicing check measures, at most.
const VOICING_WINDOWS: usize = 100;

/// Pauses at least this long are checked for the speech a transcript may have left out.
pub const LONG_PAUSE_S: f64 = 0.4;

/// A long pause with at least this share of voiced windows holds speech the transcript does
/// not say. Measured (`align --json`'s `long_pauses`): the three recordings joined, aligned
/// with their last or middle sentence left out of the text, 0.62 and 0.55 in the pause that
/// took it; true pauses of 1.2–1.8 s (digital silence, pink and brown noise around mary's
/// and bobby's sentences) 0.01–0.10.
pub const VOICED_PAUSE_SHARE: f64 = 0.35;

impl AlignResult {
    /// The long pauses that sound like speech (start, end in seconds, voiced share).
    pub fn voiced_pauses(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.long_pauses.iter().filter_map(|&(a, b, share)| {
            share
                .filter(|&v| v >= VOICED_PAUSE_SHARE)
                .map(|v| (a, b, v))
        })
    }
}

/// A word of the transcript that fits its stretch of audio far worse than the others do.
#[derive(Clone, Debug, PartialEq)]
pub struct DoubtfulWord {
    /// The word as aligned.
    pub text: String,
    /// Where its stretch starts, seconds.
    pub start_s: f64,
    /// Where it ends, seconds.
    pub end_s: f64,
    /// How far (nats per frame) its states score below the best base-phone state.
    pub gap_nats: f64,
    /// The same for the median of the utterance's other words.
    pub median_gap_nats: f64,
}

/// A pause between two words that scores like speech.
#[derive(Clone, Debug, PartialEq)]
pub struct SpokenPause {
    /// Where it starts, seconds.
    pub start_s: f64,
    /// Where it ends, seconds.
    pub end_s: f64,
    /// How far (nats per frame) its silence states score below the best base-phone state.
    pub gap_nats: f64,
    /// The same for the median word of the utterance.
    pub median_gap_nats: f64,
}

/// Pauses between words at least this long are checked for speech (a word is seldom
/// shorter).
pub const SPOKEN_PAUSE_MIN_S: f64 = 0.08;
/// A pause between words is taken for speech when its yardstick gap is at least this (nats
/// per frame)…
///
/// Measured (gap per pause of 0.08 s or more): the three recordings joined by 0.6 s of
/// digital silence or of faint noise, and in white and pink noise at 20, 10 and 5 dB, 0.07–2.6
/// (the median word 0.6–3.6); a pause the aligner laid over a word left out, 8.1–11.4 clean
/// ("ripped" in bobby's sentence alone, "rolled" and "fried" joined) and 5.4–8.1 in white or
/// pink noise at 10 dB (the median word 2.3–2.7), where "rolled" in white noise scored 2.2
/// and was missed; clean, "mary" and "damon" left out went into the long pause before them.
pub const SPOKEN_PAUSE_GAP_NATS: f64 = 4.5;
/// … and this many times the median word's.
pub const SPOKEN_PAUSE_GAP_RATIO: f64 = 2.0;

/// A word is doubtful when its yardstick gap is at least this (nats per frame)…
///
/// Measured (gap per word): the three recordings with their own text, 0.1–3.4 (short
/// function words highest: "the" 3.4); in white or low-passed noise at 10 and 5 dB up to
/// 10.7, with the sentence's median word at 2–4.2; words the recordings do not say, squeezed
/// in ("bobby ripped the old ledger") or laid over digital silence between two sentences
/// ("she said"), 8.0, 16.8 and 8.2 with the median at 1.2 and 0.5.
pub const DOUBTFUL_WORD_GAP_NATS: f64 = 6.0;
/// … and this many times the median word's.
pub const DOUBTFUL_WORD_GAP_RATIO: f64 = 4.0;
/// Frames (at the model's rate) between those each word's gap is measured on.
const WORD_GAP_STRIDE: usize = 2;

/// The words of `alignment` (from `path` through `graph`, scoring `senones`; `bounds` the
/// path's refined boundaries, seconds) that fit far worse than the rest
/// ([`DOUBTFUL_WORD_GAP_NATS`], [`DOUBTFUL_WORD_GAP_RATIO`]), and the pauses between words
/// that score like speech ([`SPOKEN_PAUSE_GAP_NATS`], [`SPOKEN_PAUSE_GAP_RATIO`], against the
/// median word).
fn doubtful_spans(
    am: &AcousticModel,
    feats: &super::features::Features,
    graph: &PhoneGraph,
    (path, bounds): (&[super::viterbi::PathPhone], &[f64]),
    senones: &[u16],
    alignment: &Alignment,
    factor: usize,
) -> (Vec<DoubtfulWord>, Vec<SpokenPause>) {
    let factor = factor.max(1);
    // Each word's frames, in the order the alignment's word spans have them; then the
    // pauses between words long enough to hold one.
    let mut spans: Vec<(u32, usize, usize)> = Vec::new();
    // (first frame, end frame, index in the path)
    let mut pauses: Vec<(usize, usize, usize)> = Vec::new();
    let n_words = alignment.words.len() as u32;
    let min_pause = (SPOKEN_PAUSE_MIN_S * feats.frame_rate_hz).round() as usize;
    for (i, p) in path.iter().enumerate() {
        match graph.nodes[p.node as usize].kind {
            NodeKind::Phone { word, .. } => match spans.last_mut() {
                Some(s) if s.0 == word => s.2 = p.end,
                _ => spans.push((word, p.start, p.end)),
            },
            NodeKind::Silence { before } => {
                if before > 0 && before < n_words && p.end - p.start >= min_pause {
                    pauses.push((p.start, p.end, i));
                }
            }
        }
    }
    if spans.len() != alignment.words.len() || spans.len() < 2 {
        return (Vec::new(), Vec::new());
    }
    let ranges: Vec<(usize, usize)> = spans
        .iter()
        .map(|&(_, a, b)| (a, b))
        .chain(pauses.iter().map(|&(a, b, _)| (a, b)))
        .collect();
    // The frames measured (span, frame), scored a block at a time: every codebook is read
    // once a block.
    let samples: Vec<(usize, usize)> = ranges
        .iter()
        .enumerate()
        .flat_map(|(w, &(a, b))| {
            (a..b.max(a + 1))
                .step_by(WORD_GAP_STRIDE * factor)
                .map(move |t| (w, t))
        })
        .filter(|&(_, t)| t < feats.n_frames())
        .collect();
    const BLOCK: usize = 8;
    let mut scores: Vec<_> = (0..BLOCK).map(|_| am.new_frame_scores()).collect();
    let (mut sum, mut n) = (vec![0f64; ranges.len()], vec![0usize; ranges.len()]);
    for block in samples.chunks(BLOCK) {
        let frames: Vec<&[f32]> = block.iter().map(|&(_, t)| feats.frame(t)).collect();
        am.score_frames(&frames, |_| true, &mut scores[..block.len()]);
        for (&(w, t), fs) in block.iter().zip(&scores) {
            sum[w] += below_best(am, fs, senones[t]).1;
            n[w] += 1;
        }
    }
    let gaps: Vec<f64> = sum
        .iter()
        .zip(&n)
        .map(|(s, &n)| s / n.max(1) as f64)
        .collect();
    let (word_gaps, pause_gaps) = gaps.split_at(spans.len());
    // The lower of two middles of `v` (sorted in place).
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[(v.len() - 1) / 2]
    };
    // Each word against the median of the others (its own gap would raise the bar for
    // itself: in two words, past reach).
    let median_of_others = |i: usize| {
        let mut others: Vec<f64> = word_gaps
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, &g)| g)
            .collect();
        median(&mut others)
    };
    let doubtful =
        |g: f64, median: f64| g >= DOUBTFUL_WORD_GAP_NATS.max(DOUBTFUL_WORD_GAP_RATIO * median);
    let words = alignment
        .words
        .iter()
        .zip(word_gaps)
        .enumerate()
        .filter_map(|(i, (w, &g))| {
            let median = median_of_others(i);
            doubtful(g, median).then(|| DoubtfulWord {
                text: w.text.clone(),
                start_s: alignment.segments[w.first_segment].start_s,
                end_s: alignment.segments[w.end_segment - 1].end_s,
                gap_nats: g,
                median_gap_nats: median,
            })
        })
        .collect();
    let word_median = median(&mut word_gaps.to_vec());
    let spoken = pauses
        .iter()
        .zip(pause_gaps)
        .filter(|&(_, &g)| g >= SPOKEN_PAUSE_GAP_NATS.max(SPOKEN_PAUSE_GAP_RATIO * word_median))
        .map(|(&(_, _, i), &g)| SpokenPause {
            start_s: bounds[i],
            end_s: bounds[i + 1],
            gap_nats: g,
            median_gap_nats: word_median,
        })
        .collect();
    (words, spoken)
}

/// Frames (at the model's rate) between the frames the yardstick looks at.
const YARDSTICK_STRIDE: usize = 8;
/// Recordings longer than this many samples at the stride are sampled more sparsely, to
/// keep about this many (up to twice the stride, from 22.5 s of audio to 40 s): the
/// confidence of a long recording needs no more.
const YARDSTICK_SAMPLES: usize = 250;

/// The stride of the yardstick's frames for a recording of `n` model frames.
fn yardstick_stride(n: usize) -> usize {
    (n / YARDSTICK_SAMPLES).clamp(YARDSTICK_STRIDE, 2 * YARDSTICK_STRIDE)
}

/// How far, in nats per frame, the aligned states score below the best base-phone state on
/// a sample of frames, and the yardstick's own mean.
fn yardstick_gap(
    am: &AcousticModel,
    feats: &super::features::Features,
    senones: &[u16],
    factor: usize,
    duration_s: f64,
) -> (f64, f64, (f64, f64)) {
    let mut fs = am.new_frame_scores();
    let (mut gap, mut best_sum, mut n) = (0f64, 0f64, 0usize);
    let mut samples = Vec::new();
    let factor = factor.max(1);
    let stride = yardstick_stride(feats.n_frames() / factor) * factor;
    for t in (0..feats.n_frames()).step_by(stride) {
        am.score_frame(feats.frame(t), |_| true, &mut fs);
        let (best, below) = below_best(am, &fs, senones[t]);
        gap += below;
        best_sum += best;
        n += 1;
        samples.push((feats.first_centre_s + t as f64 / feats.frame_rate_hz, below));
    }
    let n = n.max(1) as f64;
    (
        gap / n,
        best_sum / n,
        worst_window(&samples, WORST_WINDOW_S, duration_s),
    )
}

/// The yardstick at one frame (all codebooks scored into `fs`): the best base-phone state's
/// ln likelihood, and how far the path's `senone` falls below it (nats).
fn below_best(am: &AcousticModel, fs: &super::acoustic::FrameScores, senone: u16) -> (f64, f64) {
    let forced = am.senone_score(senone as usize, fs) as f64;
    let best = (0..am.files.mdef.n_ci_sen)
        .map(|s| am.senone_score(s, fs) as f64)
        .fold(forced, f64::max);
    (best, best - forced)
}

/// Length of the stretch reported as fitting the transcript worst.
const WORST_WINDOW_S: f64 = 0.5;

/// The `len_s` stretch of a recording `duration_s` long whose `(time, gap)` samples (evenly
/// spaced) have the largest mean gap: (start, end). Every stretch considered is a whole
/// `len_s` within the recording, holding as many samples as the first `len_s` does, so a
/// lone bad sample at the end is reported inside a whole stretch, not as a stretch of no
/// length; a recording shorter than `len_s` is reported whole.
fn worst_window(samples: &[(f64, f64)], len_s: f64, duration_s: f64) -> (f64, f64) {
    if duration_s <= len_s || samples.is_empty() {
        return (0.0, duration_s.max(0.0));
    }
    let first = samples[0].0;
    let n = samples
        .iter()
        .take_while(|s| s.0 < first + len_s)
        .count()
        .max(1);
    let mut best = (f64::NEG_INFINITY, 0.0);
    let mut sum: f64 = samples[..n].iter().map(|s| s.1).sum();
    for i in 0..=samples.len() - n {
        if i > 0 {
            sum += samples[i + n - 1].1 - samples[i - 1].1;
        }
        if sum > best.0 {
            best = (sum, samples[i].0);
        }
    }
    let start = best.1.clamp(0.0, duration_s - len_s);
    (start, start + len_s)
}

fn is_same_word(phones: &[PhoneScore], w: usize) -> bool {
    phones.last().is_some_and(|p| p.word == Some(w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_stretch_is_a_whole_window_even_when_the_worst_sample_is_last() {
        // Samples every 0.08 s over 1.2 s; the last one is far the worst.
        let mut samples: Vec<(f64, f64)> = (0..16).map(|k| (k as f64 * 0.08, 1.0)).collect();
        samples.last_mut().unwrap().1 = 50.0;
        let (a, b) = worst_window(&samples, 0.5, 1.23);
        assert!((b - a - 0.5).abs() < 1e-9, "{a}..{b}");
        assert!(a < 1.2 && b > 1.2 && b <= 1.23, "{a}..{b}");
        // A recording shorter than the window is reported whole.
        assert_eq!(worst_window(&samples[..4], 0.5, 0.3), (0.0, 0.3));
        assert_eq!(worst_window(&samples[..1], 0.5, 0.05), (0.0, 0.05));
    }
}
