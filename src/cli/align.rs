//! `mouthpiece align AUDIO (--text "…" | --transcript FILE) -o OUT`: forced alignment of a
//! transcript to speech, written as TextGrid (`words` and `phones` tiers), `.lab`, `.mlf`,
//! `.csv` or `.json`.

use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::phonetics::Frontend;
use mouthpiece::speech::adapt::{adapt_to_talker, AdaptOptions, Recording, TalkerAdaptReport};
use mouthpiece::speech::align::words_of_text;
use mouthpiece::speech::graph::EdgeSilence;
use mouthpiece::speech::{self, AcousticModel, AlignOptions, AlignResult, Aligner};
use std::path::{Path, PathBuf};

/// Where the words to align come from, and how they are said.
#[derive(Args, Debug, Clone, Default)]
pub struct TranscriptFlags {
    /// What is said in the audio (`-`: read it from standard input).
    #[arg(long, conflicts_with = "transcript")]
    pub text: Option<String>,
    /// A text file holding what is said in the audio (`-`: standard input).
    #[arg(long, visible_alias = "text-file", value_name = "FILE")]
    pub transcript: Option<PathBuf>,
    /// Your own pronunciations (CMU dictionary format), overriding and adding to the built-in.
    #[arg(long)]
    pub lexicon: Option<PathBuf>,
    /// Whether the audio begins and ends with silence: `required` (a recording with quiet
    /// edges; breath or a fading vowel there is silence, as HTK and Sphinx align) or
    /// `optional` (audio cut tight to the words).
    #[arg(long, default_value = "required", value_name = "required|optional")]
    pub edge_silence: EdgeSilence,
}

impl TranscriptFlags {
    /// The transcript text, if one was given; an empty one is an error naming where it came
    /// from.
    pub fn text(&self) -> Result<Option<String>> {
        let t = super::text_input::text_from(self.text.as_deref(), self.transcript.as_deref())?;
        if t.as_ref().is_some_and(|t| t.trim().is_empty()) {
            bail!(
                "{}: the transcript is empty: nothing to align",
                self.source()
            );
        }
        Ok(t)
    }

    /// Where the text came from, for messages: the file, standard input, or `--text`.
    pub fn source(&self) -> String {
        super::text_input::source_name(self.text.as_deref(), self.transcript.as_deref(), "--text")
    }

    /// How to align: the defaults with these flags' edge silence.
    pub fn align_options(&self) -> AlignOptions {
        AlignOptions {
            edge_silence: self.edge_silence,
            ..AlignOptions::default()
        }
    }

    /// The text front end with the user lexicon, if any.
    pub fn frontend(&self) -> Result<Frontend> {
        Ok(match &self.lexicon {
            Some(p) => Frontend::with_user_lexicon(p)?,
            None => Frontend::builtin(),
        })
    }
}

/// How the acoustic model is chosen.
#[derive(Args, Debug, Clone, Default)]
pub struct AcousticFlags {
    /// A CMU Sphinx PTM model folder (feat.params, mdef, means, …) instead of the shipped
    /// US-English one.
    #[arg(long, value_name = "DIR")]
    pub acoustic_model: Option<PathBuf>,
}

impl AcousticFlags {
    pub fn load(&self) -> Result<AcousticModel> {
        match &self.acoustic_model {
            Some(d) => Ok(AcousticModel::load(d)?),
            None => Ok(AcousticModel::builtin()),
        }
    }
}

#[derive(Args, Debug)]
pub struct AlignArgs {
    /// The speech: a WAV file, or (with ffmpeg) any audio or video file.
    pub audio: PathBuf,
    #[command(flatten)]
    pub transcript: TranscriptFlags,
    #[command(flatten)]
    pub acoustic: AcousticFlags,
    /// A talker model file (from `train`) whose adapted acoustic model to use.
    #[arg(long, conflicts_with = "adapt")]
    pub model: Option<PathBuf>,
    /// Adapt the acoustic model to the talker first, on a corpus of their recordings (the
    /// train sentences with audio and text; `builtin` is the built-in talker).
    #[arg(long, value_name = "CORPUS")]
    pub adapt: Option<String>,
    /// Output: .TextGrid, .lab, .mlf, .csv or .json (by extension), or `-` for standard
    /// output (a TextGrid unless `-f` says otherwise).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The output's format, whatever its extension: lab, mlf, textgrid, csv or json.
    #[arg(short = 'f', long, value_name = "lab|mlf|textgrid|csv|json", value_parser = label_format)]
    pub format: Option<mouthpiece::phonetics::LabelFormat>,
    /// Refuse (write nothing, exit non-zero) when the confidence is below this (0–1).
    #[arg(long)]
    pub min_confidence: Option<f64>,
    /// Search beam in nats (wider is slower and safer; it is widened by itself when no
    /// path survives).
    #[arg(long, default_value_t = mouthpiece::speech::SearchOptions::default().beam)]
    pub beam: f32,
    /// Print one JSON object: per-phone times and scores, words, confidence.
    #[arg(long)]
    pub json: bool,
}

/// `-f`'s label format by name.
fn label_format(name: &str) -> Result<mouthpiece::phonetics::LabelFormat, String> {
    mouthpiece::phonetics::LabelFormat::from_name(name)
        .ok_or_else(|| format!("{name:?} is not a label format (lab, mlf, textgrid, csv or json)"))
}

/// Aligns `text` to the audio file at `audio_path` with the shipped (or given) model.
pub fn align_file(
    audio_path: &Path,
    text: &str,
    fe: &Frontend,
    model: AcousticModel,
    options: AlignOptions,
) -> Result<AlignResult> {
    let audio = speech::audio::read_speech(audio_path)?;
    let aligner = Aligner::new(model, options);
    let r = aligner.align_text(&audio, text, fe, &audio_path.display().to_string())?;
    Ok(r)
}

/// `--min-confidence`: an error naming `name` (the recording) when the alignment's
/// `confidence` is below `min`, so nothing is written.
pub fn refuse_below_confidence(name: &str, confidence: f64, min: Option<f64>) -> Result<()> {
    if let Some(min) = min {
        if confidence < min {
            bail!(
                "{name}: alignment confidence {confidence:.2} is below --min-confidence {min}; nothing written"
            );
        }
    }
    Ok(())
}

/// Why a confidence was lowered for want of voicing, for a share `share` of voiced windows
/// under the vowels.
pub fn unvoiced_message(share: f64) -> String {
    format!(
        "the audio under the transcript's vowels is mostly unvoiced ({:.0}% of its 30 ms windows voiced; recorded speech measured 90–100%, noise and whispering near 0%): is it speech spoken aloud?",
        100.0 * share
    )
}

/// Says what a caller should know about a result: low confidence, unsayable tokens,
/// letter-to-sound words.
pub fn report_warnings(r: &AlignResult, audio: &Path) {
    let voicing = mouthpiece::speech::align::voicing_factor(r.voiced_vowel_share);
    if r.confidence < 0.5 && voicing < 1.0 {
        super::progress::warning(&format!(
            "{}: {} (confidence {:.2})",
            audio.display(),
            unvoiced_message(r.voiced_vowel_share.unwrap_or(0.0)),
            r.confidence
        ));
    } else if r.confidence < 0.5 {
        super::progress::warning(&format!(
            "{}: the transcript explains the audio poorly (confidence {:.2}; its states score {:.1} nats a frame below the best phones, worst from {:.2} to {:.2} s): is it the right text for this recording?",
            audio.display(),
            r.confidence,
            r.yardstick_gap_nats,
            r.worst_s.0,
            r.worst_s.1
        ));
    }
    for w in &r.doubtful_words {
        super::progress::warning(&doubtful_word_message(&audio.display().to_string(), w));
    }
    // A long pause warned about for its voicing is not warned about twice.
    for p in r.spoken_pauses.iter().filter(|p| {
        !r.voiced_pauses()
            .any(|(a, b, _)| a < p.end_s && p.start_s < b)
    }) {
        super::progress::warning(&spoken_pause_message(&audio.display().to_string(), p));
    }
    for (a, b, share) in r.voiced_pauses() {
        super::progress::warning(&format!(
            "{}: {a:.2}–{b:.2} s is aligned as a pause, but {:.0}% of it is voiced: does the transcript leave out words said there?",
            audio.display(),
            100.0 * share
        ));
    }
    if !r.skipped.is_empty() {
        super::progress::warning(&format!(
            "nothing to say for {} (no letters or digits); left out",
            r.skipped
                .iter()
                .map(|s| format!("{s:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if r.edge_silence_relaxed {
        super::progress::note(&format!(
            "{} ({:.2} s) is too short for the words with silence at both ends: aligned with it optional",
            audio.display(),
            r.duration_s
        ));
    }
    if !r.letter_to_sound.is_empty() {
        super::progress::note(&format!(
            "not in the dictionary, pronounced by letter-to-sound: {} (add them with --lexicon to be sure)",
            r.letter_to_sound.join(", ")
        ));
    }
}

/// The warning for a word that fits its stretch far worse than the others.
pub fn doubtful_word_message(audio: &str, w: &mouthpiece::speech::align::DoubtfulWord) -> String {
    format!(
        "{audio}: {:?} ({:.2}–{:.2} s) fits the audio far worse than the other words ({:.1} nats a frame below the best phones, the median word {:.1}): does the recording say it there?",
        w.text, w.start_s, w.end_s, w.gap_nats, w.median_gap_nats
    )
}

/// The warning for a pause between words that scores like speech.
pub fn spoken_pause_message(audio: &str, p: &mouthpiece::speech::align::SpokenPause) -> String {
    format!(
        "{audio}: {:.2}–{:.2} s is aligned as a pause between words, but it sounds like speech ({:.1} nats a frame below the best phones, the median word {:.1}): does the transcript leave out a word said there?",
        p.start_s, p.end_s, p.gap_nats, p.median_gap_nats
    )
}

/// The `spoken_pauses` of `--json` (`align`, `corpus build`).
pub fn spoken_pauses_json(pauses: &[mouthpiece::speech::align::SpokenPause]) -> serde_json::Value {
    pauses
        .iter()
        .map(|p| {
            serde_json::json!({
                "start_s": p.start_s,
                "end_s": p.end_s,
                "yardstick_gap_nats": p.gap_nats,
                "median_word_gap_nats": p.median_gap_nats,
            })
        })
        .collect()
}

/// The `doubtful_words` of `--json` (`align`, `corpus build`).
pub fn doubtful_words_json(words: &[mouthpiece::speech::align::DoubtfulWord]) -> serde_json::Value {
    words
        .iter()
        .map(|w| {
            serde_json::json!({
                "word": w.text,
                "start_s": w.start_s,
                "end_s": w.end_s,
                "yardstick_gap_nats": w.gap_nats,
                "median_word_gap_nats": w.median_gap_nats,
            })
        })
        .collect()
}

/// The result as the `--json` object.
pub fn result_json(r: &AlignResult) -> serde_json::Value {
    let words: Vec<serde_json::Value> = r
        .alignment
        .words
        .iter()
        .map(|w| {
            serde_json::json!({
                "word": w.text,
                "start_s": r.alignment.segments[w.first_segment].start_s,
                "end_s": r.alignment.segments[w.end_segment - 1].end_s,
            })
        })
        .collect();
    let phones: Vec<serde_json::Value> = r
        .phones
        .iter()
        .map(|p| {
            serde_json::json!({
                "phone": p.phone.name(),
                "start_s": p.start_s,
                "end_s": p.end_s,
                "word": p.word,
                "log_likelihood_per_frame": p.log_likelihood_per_frame,
            })
        })
        .collect();
    let long_pauses: Vec<serde_json::Value> = r
        .long_pauses
        .iter()
        .map(|&(start_s, end_s, voiced)| {
            serde_json::json!({"start_s": start_s, "end_s": end_s, "voiced_share": voiced})
        })
        .collect();
    serde_json::json!({
        "duration_s": r.duration_s,
        "long_pauses": long_pauses,
        "doubtful_words": doubtful_words_json(&r.doubtful_words),
        "spoken_pauses": spoken_pauses_json(&r.spoken_pauses),
        "confidence": r.confidence,
        "yardstick_gap_nats": r.yardstick_gap_nats,
        "worst_start_s": r.worst_s.0,
        "worst_end_s": r.worst_s.1,
        "voiced_vowel_share": r.voiced_vowel_share,
        "log_likelihood_per_frame": r.log_likelihood_per_frame,
        "words": words,
        "phones": phones,
        "letter_to_sound_words": r.letter_to_sound,
        "skipped_tokens": r.skipped,
    })
}

pub fn run(a: AlignArgs) -> Result<()> {
    super::heap::reserve_huge_pages();
    let start = std::time::Instant::now();
    let Some(text) = a.transcript.text()? else {
        bail!("say what is spoken: --text \"…\" or --transcript FILE");
    };
    let to_stdout = a.output == Path::new("-");
    let format = match a.format {
        Some(f) => f,
        None if to_stdout => mouthpiece::phonetics::LabelFormat::TextGrid,
        None => mouthpiece::phonetics::LabelFormat::of(&a.output)?,
    };
    if to_stdout && a.json {
        bail!("--json prints its summary to standard output, where -o - writes the alignment: give -o FILE");
    }
    let progress = super::Reporter::start("align");
    progress.step("reading the dictionary and the model", 0.0);
    let fe = a.transcript.frontend()?;
    let mut model = match &a.model {
        Some(m) => super::train::acoustic_model_of(m)?,
        None => a.acoustic.load()?,
    };
    if let Some(spec) = &a.adapt {
        let corpus = super::open_corpus(spec, mouthpiece::corpus::DEFAULT_SEED)?;
        match adapt_to_corpus(
            corpus.as_ref(),
            &model,
            &fe,
            &AdaptOptions {
                edge_silence: a.transcript.edge_silence,
                ..AdaptOptions::default()
            },
        )? {
            Some((m, report)) => {
                super::progress::note(&format!(
                    "adapted to the talker of {spec} on {} ({})",
                    super::count(report.recordings, "recording"),
                    super::count(report.passes, "pass")
                ));
                model = m;
            }
            None => bail!("{spec}: no train sentence has both audio and text to adapt on"),
        }
    }
    let mut options = a.transcript.align_options();
    anyhow::ensure!(
        a.beam > 0.0,
        "--beam {} (expected a positive number of nats)",
        a.beam
    );
    options.search.beam = a.beam;
    progress.step("aligning", 0.2);
    let r = align_file(&a.audio, &text, &fe, model, options)?;
    report_warnings(&r, &a.audio);
    refuse_below_confidence(
        &a.audio.display().to_string(),
        r.confidence,
        a.min_confidence,
    )?;
    progress.step("writing", 0.95);
    if to_stdout {
        // An .mlf entry to standard output is named after the audio.
        let text = mouthpiece::phonetics::labels::labels_text(&r.alignment, format, &a.audio)?;
        use std::io::Write;
        std::io::stdout()
            .write_all(text.as_bytes())
            .context("writing the alignment to standard output")?;
    } else {
        mouthpiece::phonetics::labels::write_labels_as(&a.output, &r.alignment, format)?;
    }
    progress.done();
    let elapsed_s = start.elapsed().as_secs_f64();
    if a.json {
        let mut v = result_json(&r);
        v["edge_silence"] = serde_json::json!(a.transcript.edge_silence.as_str());
        v["audio"] = serde_json::json!(a.audio.display().to_string());
        v["output"] = serde_json::json!(a.output.display().to_string());
        v["elapsed_s"] = serde_json::json!(elapsed_s);
        println!("{v}");
    } else if !progress.is_json() {
        eprintln!(
            "{} words, {} phones in {:.2} s of audio (confidence {:.2}) in {elapsed_s:.2} s -> {}",
            r.alignment.words.len(),
            r.alignment.segments.len(),
            r.duration_s,
            r.confidence,
            if to_stdout {
                "standard output".to_string()
            } else {
                a.output.display().to_string()
            }
        );
    }
    Ok(())
}

/// The sentences of `split` that have audio and text, as recordings to align (with their
/// reference alignment when the corpus has one); at most `limit`.
pub fn corpus_recordings(
    corpus: &dyn mouthpiece::corpus::CorpusSource,
    split: mouthpiece::corpus::Split,
    fe: &Frontend,
    limit: Option<usize>,
) -> Result<Vec<(Recording, Option<mouthpiece::phonetics::Alignment>)>> {
    let mut out = Vec::new();
    for i in corpus.split_indices(split) {
        if limit.is_some_and(|n| out.len() >= n) {
            break;
        }
        let info = &corpus.sentences()[i];
        let Some(text) = info.text.clone() else {
            continue;
        };
        let Some(audio) = corpus.load_audio(i)? else {
            continue;
        };
        let (words, _, _) = words_of_text(&text, fe);
        if words.is_empty() {
            continue;
        }
        out.push((
            Recording {
                name: info.id.clone(),
                audio,
                words,
            },
            corpus.load_alignment(i)?,
        ));
    }
    Ok(out)
}

/// Adapts the shipped model to the talker of `corpus` from its train sentences with audio
/// and text; `None` when it has none.
pub fn adapt_to_corpus(
    corpus: &dyn mouthpiece::corpus::CorpusSource,
    base: &AcousticModel,
    fe: &Frontend,
    opts: &AdaptOptions,
) -> Result<Option<(AcousticModel, TalkerAdaptReport)>> {
    let train: Vec<Recording> =
        corpus_recordings(corpus, mouthpiece::corpus::Split::Train, fe, None)?
            .into_iter()
            .map(|r| r.0)
            .collect();
    if train.is_empty() {
        return Ok(None);
    }
    let bar = super::Progress::new("adapting to the voice", train.len() * opts.passes, false);
    let r = adapt_to_talker(base, &train, opts, &|done, total| bar.set(done, total))?;
    bar.finish();
    Ok(Some(r))
}
