//! `mouthpiece track MODEL VIDEO -o CORPUS [--labels FILE | --text "…"] [--audio FILE]`: fits every
//! frame from the previous one and writes a corpus `train` reads; frames failing the fit's
//! quality test are listed in `corpus.json` as `flagged_frames`.

use super::fit::{read_frames, FitFlags};
use super::read_labels;
use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::fit::track::{append_to_corpus, track, write_corpus, CorpusOut, Start};
use mouthpiece::fit::Fitter;
use mouthpiece::media::{read_audio_track, video_kind, Audio, VideoKind};
use mouthpiece::model::AppearanceModel;
use mouthpiece::phonetics::Alignment;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct TrackArgs {
    /// The model file.
    pub model: PathBuf,
    /// A folder of frames, a `.y4m`, or any video ffmpeg reads.
    pub video: PathBuf,
    /// The corpus folder to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Phone alignment (.lab, .mlf, .TextGrid, …) to store with the sentence.
    #[arg(long, conflicts_with_all = ["text", "transcript"])]
    pub labels: Option<PathBuf>,
    #[command(flatten)]
    pub label_flags: super::LabelFlags,
    /// Sound (.wav, or with ffmpeg any audio file); by default the video's sound track when
    /// ffmpeg reads one.
    #[arg(long)]
    pub audio: Option<PathBuf>,
    /// What is said: aligned to the sound (forced alignment) to label the sentence with its
    /// phones and words, and stored as its text.
    #[command(flatten)]
    pub transcript: super::align::TranscriptFlags,
    #[command(flatten)]
    pub start: super::fit::StartFlags,
    /// Sentence id in the corpus.
    #[arg(long, default_value = "tracked")]
    pub id: String,
    /// Frame rate of a folder of frames [default: the `frame_rate` of the corpus.json that
    /// lists the folder, else 25; either said on stderr]. A video file keeps its own.
    #[arg(long)]
    pub fps: Option<f64>,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Write into a non-empty output folder, replacing the corpus there: the files its
    /// corpus.json lists (frames, landmarks, labels, audio) are removed first.
    #[arg(long, conflicts_with = "append")]
    pub force: bool,
    /// Add the sentence to the corpus already in the output folder (same frame rate and
    /// size; its --id must be new there).
    #[arg(long)]
    pub append: bool,
    /// The sentence's split in the corpus: train or test.
    #[arg(long, value_enum, default_value_t = SplitArg::Train)]
    pub split: SplitArg,
    /// Print one JSON object (`frames`, `flagged`, `flagged_frames`, `not_converged_frames`,
    /// `ms_per_fit`, …).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: TrackArgs) -> Result<()> {
    mouthpiece::output::check_safe_name(&a.id).context("--id names the sentence's folders")?;
    let existing = if a.append {
        Some(mouthpiece::fit::track::check_can_append(&a.output, &a.id)?)
    } else {
        mouthpiece::fit::track::check_corpus_folder(&a.output, a.force)?;
        None
    };
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let video = read_frames(&a.video, a.fps)?;
    if let (Some(m), Some(f)) = (&existing, video.frames.first()) {
        mouthpiece::fit::track::check_same_format(&a.output, m, video.fps, f.width(), f.height())?;
    }
    let take = take_sound(
        &a.video,
        a.audio.as_deref(),
        a.labels.as_deref().map(|p| (p, &a.label_flags)),
        &a.transcript,
        || super::train::acoustic_model_of(&a.model),
        (
            video.frames.len(),
            video.fps,
            super::fit::frame_rate_assumed(&a.video, a.fps),
        ),
    )?;
    let TakeSound {
        audio,
        alignment,
        text,
        confidence,
    } = take;
    let start = a.start.start()?;
    if let (Start::Search, Some(f)) = (&start, video.frames.first()) {
        if (f.width(), f.height()) != (model.width(), model.height()) {
            super::progress::note(&format!(
                "{} is {}x{}, the model's frames {}x{}: the face search looks for a face 0.8 to 1.25 times the model's size; give --bbox X,Y,W,H or --init FILE.pts if it does not find it",
                a.video.display(),
                f.width(),
                f.height(),
                model.width(),
                model.height()
            ));
        }
    }
    let fitter = Fitter::new(&model, a.flags.options()?)?;
    let bar = super::Progress::new("tracking", video.frames.len(), a.json);
    let t0 = std::time::Instant::now();
    let fits = track(&fitter, &video.frames, &start, &|d, n| bar.set(d, n))
        .with_context(|| format!("tracking {}", a.video.display()))?;
    let ms = 1000.0 * t0.elapsed().as_secs_f64() / video.frames.len() as f64;
    bar.finish();
    let flagged = mouthpiece::fit::track::flagged_frames(&fits, fitter.options());
    // Reported, not flagged: a fit still moving by a hundredth of a pixel after its last
    // iteration is usually a good one (its residual decides).
    let not_converged: Vec<usize> = fits
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.converged)
        .map(|(k, _)| k)
        .collect();
    let shapes: Vec<_> = fits.iter().map(|r| r.shape.clone()).collect();
    let out = CorpusOut {
        id: &a.id,
        frames: &video.frames,
        shapes: &shapes,
        fps: video.fps,
        flagged: flagged.clone(),
        alignment: alignment.as_ref(),
        audio: audio.as_ref(),
        text: text.as_deref().map(str::trim),
        split: Some(a.split.into()),
    };
    if a.append {
        append_to_corpus(&a.output, std::slice::from_ref(&out))
    } else {
        write_corpus(&a.output, &out, a.force)
    }
    .with_context(|| format!("writing the corpus {}", a.output.display()))?;
    let mean_residual = fits.iter().map(|r| r.residual).sum::<f64>() / fits.len() as f64;
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "output": a.output.display().to_string(),
                "frames": fits.len(),
                "frame_rate": video.fps,
                "flagged": flagged.len(),
                "flagged_frames": flagged,
                "not_converged_frames": not_converged,
                "mean_residual": mean_residual,
                "ms_per_fit": ms,
                "alignment": alignment.is_some(),
                "alignment_confidence": confidence,
                "audio": audio.is_some(),
            })
        );
    } else {
        println!(
            "tracked {} frames into {} ({:.1} ms a frame); {} flagged, {} still moving at the last iteration",
            fits.len(),
            a.output.display(),
            ms,
            flagged.len(),
            not_converged.len()
        );
    }
    Ok(())
}

/// How far (seconds) a sound's end may be from its video's for `track` to fit the
/// alignment of it to the frames: muxing into AAC and the like pads or cuts tens of
/// milliseconds.
const SOUND_SLACK_S: f64 = 0.5;

/// How far (seconds; positive: longer) the sound `audio` of `name` ends from the end of
/// `n_frames` frames at `fps`: `None` within a millisecond, the offset within
/// [`SOUND_SLACK_S`], and an error further off, saying which is the longer (and, when
/// `fps_assumed` because a folder of frames has none, that the rate may be wrong).
pub fn sound_off_video(
    audio: &Audio,
    name: &Path,
    n_frames: usize,
    fps: f64,
    fps_assumed: bool,
) -> Result<Option<f64>> {
    let sound_s = audio.samples.len() as f64 / audio.sample_rate.max(1) as f64;
    let video_s = n_frames as f64 / fps;
    let off = sound_s - video_s;
    if off.abs() < 1e-3 {
        return Ok(None);
    }
    if off.abs() <= SOUND_SLACK_S {
        return Ok(Some(off));
    }
    let longer = if off > 0.0 { "sound" } else { "video" };
    let shorter = if off > 0.0 { "video" } else { "sound" };
    let rate_hint = if fps_assumed {
        format!(
            "; a folder of frames has no frame rate and {} fps was assumed: give --fps if that is not its rate",
            mouthpiece::media::format_frame_rate(fps)
        )
    } else {
        String::new()
    };
    bail!(
        "the sound of {} lasts {sound_s:.3} s and the video {video_s:.3} s ({n_frames} frames at {} fps): the {longer} is {:.3} s longer, more than the {SOUND_SLACK_S} s a sound may be off its video (trim the {longer} to the {shorter}, e.g. with ffmpeg -t){rate_hint}",
        name.display(),
        mouthpiece::media::format_frame_rate(fps),
        off.abs()
    )
}

/// A take's sound, phones and text, made to fit its frames before any tracking.
pub struct TakeSound {
    /// The sound stored beside the frames, as long as they are.
    pub audio: Option<Audio>,
    /// The phones: a label file's, or the forced alignment of the transcript.
    pub alignment: Option<Alignment>,
    /// The transcript.
    pub text: Option<String>,
    /// The forced alignment's confidence.
    pub confidence: Option<f64>,
}

/// The sound of `video` (or `audio`), the phones of `labels` or of the transcript aligned to
/// that sound with `acoustic`'s model, and the text, all checked against the take's
/// `(frames, fps, fps_assumed)`: a sound or alignment within [`SOUND_SLACK_S`] of the frames
/// is fitted to them with a note, one further off refused before any tracking.
pub fn take_sound(
    video: &Path,
    audio: Option<&Path>,
    labels: Option<(&Path, &super::LabelFlags)>,
    transcript: &super::align::TranscriptFlags,
    acoustic: impl FnOnce() -> Result<mouthpiece::speech::AcousticModel>,
    (n_frames, fps, fps_assumed): (usize, f64, bool),
) -> Result<TakeSound> {
    let mut alignment = labels
        .map(|(p, flags)| {
            read_labels(p, &flags.options()?).with_context(|| format!("reading {}", p.display()))
        })
        .transpose()?;
    let mut sound = read_sound(video, audio)?;
    if sound.is_none() && audio.is_none() && video_kind(video) == VideoKind::Ffmpeg {
        super::progress::note(&format!(
            "{} has no sound track; tracking without sound (give --audio FILE to store one)",
            video.display()
        ));
    }
    let text = transcript.text()?;
    let mut confidence = None;
    if let Some(t) = &text {
        let Some(au) = &sound else {
            anyhow::bail!(
                "--text/--transcript need the sound: give --audio, or a video with a sound track"
            );
        };
        let name = audio.unwrap_or(video);
        let r = super::animate::align_transcript_with(acoustic()?, au, name, t, transcript)?;
        confidence = Some(r.confidence);
        alignment = Some(r.alignment);
    }
    if let Some(al) = alignment.as_mut() {
        let source = match (labels, audio) {
            (Some((l, _)), _) => Timing::Labels(l),
            (None, Some(s)) => Timing::Sound(s),
            (None, None) => Timing::Sound(video),
        };
        let fitted = if text.is_some() { sound.as_mut() } else { None };
        fit_to_frames(al, fitted, n_frames, fps, source)?;
    }
    // The sound stored beside the frames lasts as long as they do, with or without text.
    if let Some(au) = sound.as_mut() {
        let name = audio.unwrap_or(video);
        if let Some(off) = sound_off_video(au, name, n_frames, fps, fps_assumed)? {
            super::progress::note(&format!(
                "the sound of {} ends {:.3} s {} the video's end; it is {} to the video",
                name.display(),
                off.abs(),
                if off > 0.0 { "after" } else { "before" },
                if off > 0.0 {
                    "cut"
                } else {
                    "padded with silence"
                },
            ));
            let n = (n_frames as f64 / fps * au.sample_rate as f64).round();
            au.samples.resize(n as usize, 0.0);
        }
    }
    Ok(TakeSound {
        audio: sound,
        alignment,
        text,
        confidence,
    })
}

/// Where an alignment's times came from, for messages.
enum Timing<'a> {
    /// A label file.
    Labels(&'a Path),
    /// The forced alignment of this sound.
    Sound(&'a Path),
}

/// Checks, before any tracking, that the alignment covers the video's frames. The alignment
/// of a sound within [`SOUND_SLACK_S`] of the video's length (to the millisecond) is made to
/// end with the video, and the sound (`sound`, stored with it) cut or padded with silence to
/// match, with a note; a label file out of step, or a sound further off, is refused, saying
/// which is the longer.
fn fit_to_frames(
    al: &mut Alignment,
    sound: Option<&mut Audio>,
    n_frames: usize,
    fps: f64,
    source: Timing,
) -> Result<()> {
    if mouthpiece::corpus::disk::alignment_out_of_step(al, n_frames, fps).is_none() {
        return Ok(());
    }
    let video_s = n_frames as f64 / fps;
    let end = al.end_s();
    let off = end - video_s;
    let off_ms = (off.abs() * 1e3).round();
    let how = if off > 0.0 { "after" } else { "before" };
    let video = format!(
        "the video's end ({video_s:.3} s: {n_frames} frames at {} fps)",
        mouthpiece::media::format_frame_rate(fps)
    );
    match source {
        Timing::Sound(p) if off_ms <= 1e3 * SOUND_SLACK_S => {
            let speech_cut = off > 0.0
                && al
                    .segments
                    .iter()
                    .any(|s| s.end_s > video_s && !s.phone.is_silence());
            super::progress::note(&format!(
                "the sound of {} ends {:.3} s {how} {video}; it is {} to the video, with its alignment{}",
                p.display(),
                off_ms / 1e3,
                if off > 0.0 { "cut" } else { "padded with silence" },
                if speech_cut { " (speech after the video's end is lost)" } else { "" }
            ));
            *al = al.clipped(0.0, video_s);
            if let Some(a) = sound {
                let n = (video_s * a.sample_rate as f64).round() as usize;
                a.samples.resize(n, 0.0);
            }
            Ok(())
        }
        Timing::Sound(p) => bail!(
            "the sound of {} ends at {end:.3} s, {:.3} s {how} {video}, more than the {SOUND_SLACK_S} s a sound may be off its video: the two are not one take (trim the {} to the {}, e.g. with ffmpeg -t)",
            p.display(),
            off_ms / 1e3,
            if off > 0.0 { "sound" } else { "video" },
            if off > 0.0 { "video" } else { "sound" },
        ),
        Timing::Labels(p) => bail!(
            "{}: the alignment ends at {end:.3} s, {:.3} s {how} {video} (out of step: labels of another take, or of another frame rate?)",
            p.display(),
            off_ms / 1e3
        ),
    }
}

/// `--split`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplitArg {
    /// For training.
    Train,
    /// Held out for evaluation.
    Test,
}

impl From<SplitArg> for mouthpiece::corpus::Split {
    fn from(s: SplitArg) -> Self {
        match s {
            SplitArg::Train => mouthpiece::corpus::Split::Train,
            SplitArg::Test => mouthpiece::corpus::Split::Test,
        }
    }
}

/// A video's sound: `audio` when given (WAV, or with ffmpeg any audio file), else the video's
/// own sound track when ffmpeg reads one (`None` for a video without one, or a frame folder
/// or `.y4m`, which carry none).
pub fn read_sound(video: &Path, audio: Option<&Path>) -> Result<Option<Audio>> {
    match audio {
        Some(p) => Ok(Some(
            mouthpiece::speech::audio::read_speech(p)
                .with_context(|| format!("reading {}", p.display()))?,
        )),
        None if video_kind(video) == VideoKind::Ffmpeg => read_audio_track(video, 16_000)
            .with_context(|| format!("reading the sound track of {}", video.display())),
        None => Ok(None),
    }
}
