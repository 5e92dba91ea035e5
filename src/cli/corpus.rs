//! `mouthpiece corpus …`: corpus tools; `synth` writes the built-in talker to disk.

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use mouthpiece::corpus::synth::BuiltinCorpus;
use mouthpiece::corpus::synth::{write_corpus_with, TalkerConfig, DEFAULT_SENTENCES};
use mouthpiece::corpus::{CorpusSource, Split};
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum CorpusCommand {
    /// Write the built-in synthetic talker as a corpus folder (frames, .pts, .lab, .wav,
    /// ground-truth articulator CSVs, corpus.json).
    Synth(SynthArgs),
    /// Join corpus folders into a new one: every sentence's files copied, ids kept unique,
    /// one frame rate and size checked.
    Merge(MergeArgs),
    /// What a corpus holds: sentences per split, minutes, alignments, audio, text, phones
    /// per phone class, flagged frames.
    Info(InfoArgs),
    /// Cut a long recording and its transcript into a corpus: the transcript aligned to the
    /// sound, split into sentences at the pauses, every frame tracked with a model.
    Build(Box<BuildArgs>),
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The corpus folders to join, in order.
    #[arg(required = true, num_args = 1..)]
    pub corpora: Vec<PathBuf>,
    /// The new corpus folder (absent or empty).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Print one JSON object (`sentences`, `frames`, `renamed`).
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A corpus folder (or its corpus.json), or `builtin[:N]`.
    pub corpus: String,
    /// Seed of a built-in corpus.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object with every count.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Output folder (must be empty or absent unless --force).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Number of sentences (the default gives about 5,000 frames at 25 fps).
    #[arg(long, default_value_t = DEFAULT_SENTENCES)]
    pub sentences: usize,
    /// Random seed: the same seed and arguments give byte-identical files.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Frame size as WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "360x288")]
    pub size: String,
    /// Frame rate in frames per second.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Write into a non-empty folder.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object with the corpus figures.
    #[arg(long)]
    pub json: bool,
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("invalid --size {s:?} (expected WIDTHxHEIGHT, e.g. 360x288)"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("invalid --size {s:?}: width {w:?} is not a whole number"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("invalid --size {s:?}: height {h:?} is not a whole number"))?;
    Ok((w, h))
}

pub fn run(cmd: CorpusCommand) -> anyhow::Result<()> {
    match cmd {
        CorpusCommand::Synth(a) => synth(a),
        CorpusCommand::Merge(a) => merge(a),
        CorpusCommand::Info(a) => info(a),
        CorpusCommand::Build(a) => build(*a),
    }
}

fn synth(a: SynthArgs) -> anyhow::Result<()> {
    let (width, height) = parse_size(&a.size)?;
    let cfg = TalkerConfig {
        sentences: a.sentences,
        seed: a.seed,
        width,
        height,
        fps: a.fps,
    };
    cfg.validate()?;
    if a.output.is_file() {
        bail!("{}: is a file, expected a folder", a.output.display());
    }
    let bar = super::Progress::new("sentences", cfg.sentences, a.json);
    let start = std::time::Instant::now();
    write_corpus_with(&cfg, &a.output, a.force, |done, total| bar.set(done, total))?;
    bar.finish();
    let elapsed_s = start.elapsed().as_secs_f64();
    let corpus = BuiltinCorpus::try_new(cfg)?;
    let frames = corpus.total_frames();
    let test = corpus.split_indices(Split::Test).len();
    let duration_s: f64 = (0..corpus.sentences().len())
        .map(|i| corpus.alignment(i).duration_s())
        .sum();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "output": a.output.display().to_string(),
                "sentences": cfg.sentences,
                "test_sentences": test,
                "frames": frames,
                "duration_s": duration_s,
                "width": width,
                "height": height,
                "frame_rate": cfg.fps,
                "seed": cfg.seed,
                "elapsed_s": elapsed_s,
            })
        );
    } else {
        println!(
            "wrote {}: {} sentences ({} test), {} frames, {:.1} s of speech, in {:.1} s",
            a.output.display(),
            cfg.sentences,
            test,
            frames,
            duration_s,
            elapsed_s
        );
    }
    Ok(())
}

fn merge(a: MergeArgs) -> anyhow::Result<()> {
    let policy = if super::allow_outside() {
        mouthpiece::corpus::PathPolicy::AllowOutside
    } else {
        mouthpiece::corpus::PathPolicy::Inside
    };
    let r = mouthpiece::corpus::merge::merge(&a.corpora, &a.output, policy)
        .with_context(|| format!("merging into {}", a.output.display()))?;
    for (src, old, new) in &r.renamed {
        super::progress::note(&format!(
            "{src}: sentence {old:?} is {new:?} in the merged corpus (its id was taken)"
        ));
    }
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{} sentences, {} frames from {} corpora -> {}",
            r.sentences,
            r.frames,
            a.corpora.len(),
            a.output.display()
        );
    }
    Ok(())
}

fn info(a: InfoArgs) -> anyhow::Result<()> {
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    let s = mouthpiece::corpus::summary::summarise(corpus.as_ref())
        .with_context(|| format!("reading {}", a.corpus))?;
    if a.json {
        println!("{}", serde_json::to_string(&s)?);
        return Ok(());
    }
    println!(
        "{}: {} ({} train, {} test), {} frames, {:.2} min at {} fps, {}x{}",
        a.corpus,
        super::count(s.train_sentences + s.test_sentences, "sentence"),
        s.train_sentences,
        s.test_sentences,
        s.frames,
        s.minutes,
        mouthpiece::media::format_frame_rate(s.frame_rate),
        s.width,
        s.height
    );
    println!(
        "aligned {}, with audio {}, with text {}; flagged frames {} ({:.1}%)",
        s.aligned_sentences,
        s.audio_sentences,
        s.text_sentences,
        s.flagged_frames,
        100.0 * s.flagged_share
    );
    if !s.phones_per_class.is_empty() {
        let classes: Vec<String> = s
            .phones_per_class
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        println!("phones per class: {}", classes.join(", "));
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct BuildArgs {
    /// The talker's model file: the video is tracked with it, and its (voice-adapted)
    /// acoustic model aligns the transcript.
    #[arg(long)]
    pub model: PathBuf,
    /// The long recording: a video file with its sound, a `.y4m` or a folder of frames (with
    /// --audio).
    pub video: PathBuf,
    /// What is said, in order (sentences end at `.`, `!`, `?` and line breaks).
    #[command(flatten)]
    pub transcript: super::align::TranscriptFlags,
    /// Subtitles (SubRip `.srt`) instead of a transcript: each cue is a sentence, its words
    /// aligned near the cue's times (cues shown at the same time are one sentence).
    #[arg(long, conflicts_with_all = ["text", "transcript"])]
    pub subtitles: Option<PathBuf>,
    /// The sound, when not the video's own sound track.
    #[arg(long)]
    pub audio: Option<PathBuf>,
    /// The corpus folder to write (absent or empty, unless --append).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Add the sentences to the corpus already in the output folder.
    #[arg(long)]
    pub append: bool,
    /// Sentence ids are PREFIX0001, PREFIX0002, … (numbers already taken are skipped).
    #[arg(long, default_value = "s")]
    pub id_prefix: String,
    /// Hold out every Nth sentence as `test` (0: none).
    #[arg(long, default_value_t = 0)]
    pub test_every: usize,
    /// Refuse (write nothing) when the alignment's confidence is below this (0–1).
    #[arg(long)]
    pub min_confidence: Option<f64>,
    #[command(flatten)]
    pub start: super::fit::StartFlags,
    /// Frame rate of a folder of frames (default: its corpus.json's, else 25).
    #[arg(long)]
    pub fps: Option<f64>,
    #[command(flatten)]
    pub flags: super::fit::FitFlags,
    /// Print one JSON object (`sentences`, `frames`, `flagged`, `minutes_per_minute`, …).
    #[arg(long)]
    pub json: bool,
}

fn build(a: BuildArgs) -> anyhow::Result<()> {
    use mouthpiece::fit::track::{
        append_to_corpus, check_same_format, corpus_to_append_to, track, write_corpus, CorpusOut,
    };
    use mouthpiece::speech::segment::{
        merge_overlapping, parse_srt_noting, sentence_spans, split_sentences, subtitle_spans,
    };
    let t_start = std::time::Instant::now();
    mouthpiece::output::check_safe_name(&format!("{}1", a.id_prefix))
        .context("--id-prefix starts the sentences' folder names")?;
    // Either the transcript's sentences or the subtitles' cues.
    let (sentences, cues) = match &a.subtitles {
        Some(p) => {
            // UTF-8 with or without a byte-order mark, or UTF-16 as subtitle editors save it.
            let t = super::text_input::text_file(p)?;
            let (cues, empty) = parse_srt_noting(&t, &p.display().to_string())?;
            for line in empty {
                super::progress::note(&format!(
                    "{}: the cue timed on line {line} has no text; left out",
                    p.display()
                ));
            }
            let (cues, merged) = merge_overlapping(&cues);
            for lines in merged {
                let (last, rest) = lines.split_last().expect("a merged group has two cues");
                let rest: Vec<String> = rest.iter().map(|l| l.to_string()).collect();
                super::progress::note(&format!(
                    "{}: the cues timed on lines {} and {last} are shown at the same time; aligned as one sentence",
                    p.display(),
                    rest.join(", ")
                ));
            }
            (Vec::new(), Some(cues))
        }
        None => {
            let text = a.transcript.text()?.context(
                "give what is said: --text \"…\", --transcript FILE or --subtitles FILE.srt",
            )?;
            let sentences = split_sentences(&text);
            anyhow::ensure!(
                !sentences.is_empty(),
                "{}: the transcript has no sentences",
                a.transcript.source()
            );
            (sentences, None)
        }
    };
    let existing = if a.append {
        Some(corpus_to_append_to(&a.output)?)
    } else {
        let empty = std::fs::read_dir(&a.output).map_or(true, |mut d| d.next().is_none());
        anyhow::ensure!(
            empty,
            "{}: the folder is not empty; corpus build writes a new corpus there (give --append to add to the corpus it holds)",
            a.output.display()
        );
        None
    };
    let model = mouthpiece::model::AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let video = super::fit::read_frames(&a.video, a.fps)?;
    let (w, h) = video.frames[0].dimensions();
    if let Some(m) = &existing {
        check_same_format(&a.output, m, video.fps, w, h)?;
    }
    let audio = super::track::read_sound(&a.video, a.audio.as_deref())?.with_context(|| {
        format!(
            "{} has no sound track of its own: give --audio FILE",
            a.video.display()
        )
    })?;
    let audio_name = a.audio.as_ref().unwrap_or(&a.video).display().to_string();
    // A long recording may end a little off its video (sentences past the shorter are left
    // out, and said so); far off with a frame rate only assumed, the cut would fall on the
    // wrong frames.
    let assumed = super::fit::frame_rate_assumed(&a.video, a.fps);
    let sound_path = a.audio.as_deref().unwrap_or(&a.video);
    if let Err(e) =
        super::track::sound_off_video(&audio, sound_path, video.frames.len(), video.fps, assumed)
    {
        if assumed {
            return Err(e);
        }
        let sound_s = audio.samples.len() as f64 / audio.sample_rate.max(1) as f64;
        super::progress::warning(&format!(
            "the sound of {} lasts {sound_s:.3} s and the video {:.3} s: sentences past the end of the shorter are left out",
            sound_path.display(),
            video.frames.len() as f64 / video.fps
        ));
    }
    let fe = a.transcript.frontend()?;
    let am = super::train::acoustic_model_of(&a.model)?;
    let aligner = mouthpiece::speech::Aligner::new(am, a.transcript.align_options());
    let t_align = std::time::Instant::now();
    let seg = match &cues {
        Some(c) => subtitle_spans(
            &aligner,
            &audio,
            c,
            &fe,
            video.fps,
            video.frames.len(),
            &audio_name,
        )?,
        None => sentence_spans(
            &aligner,
            &audio,
            &sentences,
            &fe,
            video.fps,
            video.frames.len(),
            &audio_name,
        )?,
    };
    anyhow::ensure!(
        !seg.sentences.is_empty(),
        "{audio_name}: no sentence to write (every one was left out)"
    );
    let align_s = t_align.elapsed().as_secs_f64();
    for (s, why) in &seg.skipped {
        super::progress::note(&format!("{s:?} left out: {why}"));
    }
    super::align::refuse_below_confidence(&audio_name, seg.confidence, a.min_confidence)?;
    if seg.confidence < 0.5 {
        super::progress::warning(&format!(
            "{audio_name}: the transcript explains the audio poorly (confidence {:.2}): is it the right text for this recording, and is the recording speech?",
            seg.confidence
        ));
    }
    for w in &seg.doubtful_words {
        super::progress::warning(&super::align::doubtful_word_message(&audio_name, w));
    }
    for p in &seg.spoken_pauses {
        super::progress::warning(&super::align::spoken_pause_message(&audio_name, p));
    }
    let start = a.start.start()?;
    let fitter = mouthpiece::fit::Fitter::new(&model, a.flags.options()?)?;
    let used = seg.sentences.last().map_or(0, |s| s.end_frame);
    let bar = super::Progress::new("tracking", used, a.json);
    let t_track = std::time::Instant::now();
    let fits = track(&fitter, &video.frames[..used], &start, &|d, n| {
        bar.set(d, n)
    })
    .with_context(|| format!("tracking {}", a.video.display()))?;
    bar.finish();
    let track_s = t_track.elapsed().as_secs_f64();
    let bad: Vec<bool> = fits.iter().map(|r| !r.ok(fitter.options())).collect();
    let shapes: Vec<_> = fits.into_iter().map(|r| r.shape).collect();
    // Ids numbered past those the corpus (listed or on disk) already has.
    let mut number = 0usize;
    let mut next_id = || loop {
        number += 1;
        let id = format!("{}{number:04}", a.id_prefix);
        if existing
            .as_ref()
            .is_none_or(|m| mouthpiece::fit::track::id_is_free(&a.output, m, &id))
        {
            return id;
        }
    };
    // A new corpus is written in a folder beside the output and renamed into place.
    let output = a.output.canonicalize().unwrap_or_else(|_| a.output.clone());
    let dir = if a.append {
        output.clone()
    } else {
        mouthpiece::output::temp_path(&output)
    };
    let sr = audio.sample_rate as f64;
    let mut written = Vec::new();
    let mut flagged_total = 0;
    let ids: Vec<String> = seg.sentences.iter().map(|_| next_id()).collect();
    let mut clips = Vec::new();
    for s in &seg.sentences {
        let (a0, a1) = (
            ((s.start_s(video.fps) * sr).round() as usize).min(audio.samples.len()),
            ((s.end_s(video.fps) * sr).round() as usize).min(audio.samples.len()),
        );
        clips.push(mouthpiece::media::Audio {
            sample_rate: audio.sample_rate,
            samples: audio.samples[a0.min(a1)..a1].to_vec(),
        });
    }
    let result = (|| -> anyhow::Result<()> {
        let mut outs = Vec::new();
        for (i, s) in seg.sentences.iter().enumerate() {
            let id = &ids[i];
            let (k0, k1) = (s.first_frame, s.end_frame);
            let flagged: Vec<usize> = (k0..k1).filter(|&k| bad[k]).map(|k| k - k0).collect();
            flagged_total += flagged.len();
            let split = if a.test_every > 0 && (i + 1) % a.test_every == 0 {
                mouthpiece::corpus::Split::Test
            } else {
                mouthpiece::corpus::Split::Train
            };
            outs.push(CorpusOut {
                id,
                frames: &video.frames[k0..k1],
                shapes: &shapes[k0..k1],
                fps: video.fps,
                flagged,
                alignment: Some(&s.alignment),
                audio: Some(&clips[i]),
                text: Some(&s.text),
                split: Some(split),
            });
            written.push(serde_json::json!({
                "id": id,
                "start_s": s.start_s(video.fps),
                "end_s": s.end_s(video.fps),
                "frames": k1 - k0,
                "text": s.text,
            }));
        }
        if a.append {
            append_to_corpus(&dir, &outs)?;
        } else {
            write_corpus(&dir, &outs[0], false)?;
            if outs.len() > 1 {
                append_to_corpus(&dir, &outs[1..])?;
            }
            if output.exists() {
                std::fs::remove_dir(&output)
                    .with_context(|| format!("replacing the empty folder {}", output.display()))?;
            }
            std::fs::rename(&dir, &output)
                .with_context(|| format!("moving the corpus into {}", output.display()))?;
        }
        Ok(())
    })();
    if result.is_err() && !a.append {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result.with_context(|| format!("writing the corpus {}", a.output.display()))?;
    let frames_written: usize = seg
        .sentences
        .iter()
        .map(|s| s.end_frame - s.first_frame)
        .sum();
    let elapsed_s = t_start.elapsed().as_secs_f64();
    let video_min = video.frames.len() as f64 / video.fps / 60.0;
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "output": a.output.display().to_string(),
                "sentences": written,
                "skipped": seg.skipped.iter().map(|(t, why)| serde_json::json!({"text": t, "why": why})).collect::<Vec<_>>(),
                "frames": frames_written,
                "tracked_frames": used,
                "video_frames": video.frames.len(),
                "flagged": flagged_total,
                "alignment_confidence": seg.confidence,
                "doubtful_words": super::align::doubtful_words_json(&seg.doubtful_words),
                "spoken_pauses": super::align::spoken_pauses_json(&seg.spoken_pauses),
                "align_s": align_s,
                "track_s": track_s,
                "elapsed_s": elapsed_s,
                "minutes_per_minute": video_min / (elapsed_s / 60.0),
            })
        );
    } else {
        println!(
            "{}, {frames_written} frames ({flagged_total} flagged) into {} in {elapsed_s:.1} s ({:.2} min of video a minute)",
            super::count(written.len(), "sentence"),
            a.output.display(),
            video_min / (elapsed_s / 60.0)
        );
    }
    Ok(())
}
