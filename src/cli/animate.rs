//! `mouthpiece animate MODEL (--align FILE | --text "…") -o OUT [--audio FILE]`: a face for a
//! phone alignment (HTK .lab/.mlf, Praat TextGrid, CSV, JSON), or for a recording and its
//! words, aligned here (dubbing in one command); the frame for time t shows the phone the
//! alignment has at t. With audio the video lasts as long as the audio, with it as sound.

use super::read_labels;
use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::animate::{Generator, TalkingHead};
use mouthpiece::media::Audio;
use mouthpiece::phonetics::Alignment;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct AnimateArgs {
    /// The model file (trained on a corpus with alignments).
    pub model: PathBuf,
    /// The recording (WAV, or with ffmpeg any audio or video file): sets the length and is
    /// the sound track.
    #[arg(long, required_unless_present = "align")]
    pub audio: Option<PathBuf>,
    #[command(flatten)]
    pub speech: SpeechFlags,
    /// Output: `.y4m`, `.mp4`/`.webm`/`.mkv`/`.mov`/`.avi` (through ffmpeg), or any other name
    /// (`take.2` too): a folder of PNGs.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Trajectory generator: mlpg, steps or spline.
    #[arg(long, default_value = "mlpg")]
    pub generator: String,
    /// Also write the per-frame (pose, c) as CSV.
    #[arg(long)]
    pub params: Option<PathBuf>,
    #[command(flatten)]
    pub video: super::VideoFlags,
    /// Print one JSON object (`frames`, `audio_s`, `video_s`, `outputs`, ...).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: AnimateArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let generator: Generator = a.generator.parse()?;
    let head = TalkingHead::load(&a.model)?;
    let fps = head.fps();
    let audio = match &a.audio {
        Some(p) => Some(
            mouthpiece::speech::audio::read_speech(p)
                .with_context(|| format!("reading {}", p.display()))?,
        ),
        None => None,
    };
    let (alignment, align_name, confidence) = match (&audio, &a.audio) {
        (Some(au), Some(ap)) => a.speech.alignment(&a.model, au, ap)?,
        _ => match &a.speech.align {
            Some(p) => (
                read_labels(p, &a.speech.labels.options()?)?,
                p.display().to_string(),
                None,
            ),
            None => bail!("--text/--transcript need --audio"),
        },
    };
    let n_frames = match &audio {
        Some(au) => {
            let audio_s = au.duration_s();
            let path = a.audio.as_deref().unwrap_or(Path::new(""));
            check_alignment_fits_audio(&alignment, &align_name, path, audio_s, fps)?;
            (audio_s * fps).round() as usize
        }
        None => alignment.n_frames(fps),
    };
    if n_frames == 0 {
        bail!(
            "{align_name}: the alignment ends at {:.4} s, which is no frame at {fps} fps (at least {:.4} s needed); nothing written",
            alignment.end_s(),
            0.5 / fps
        );
    }
    let frames = head.frames_for_alignment(&alignment, n_frames, generator)?;
    let (frames, fps) = a.video.resample(frames, fps)?;
    let n_frames = frames.len();
    let mut outputs = super::write_rendered_video(
        &head.model,
        &frames,
        fps,
        audio.as_ref(),
        &a.video,
        &a.output,
    )?;
    let stem = a
        .speech
        .align
        .as_ref()
        .or(a.audio.as_ref())
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "animate".into());
    outputs.extend(super::say::write_side_outputs(
        &stem,
        &frames,
        &alignment,
        a.params.as_deref(),
        None,
    )?);
    let elapsed_s = start.elapsed().as_secs_f64();
    let audio_s = audio.as_ref().map(|au| au.duration_s());
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "frames": n_frames,
                "fps": fps,
                "video_s": n_frames as f64 / fps,
                "audio_s": audio_s,
                "alignment_end_s": alignment.end_s(),
                "phones": alignment.segments.len(),
                "generator": generator.to_string(),
                "alignment_confidence": confidence,
                "outputs": super::path_strings(&outputs),
                "elapsed_s": elapsed_s,
            })
        );
    } else if !super::progress::is_json() {
        eprintln!(
            "{n_frames} frames ({:.2} s{}) for {} phones in {elapsed_s:.2} s -> {}",
            n_frames as f64 / fps,
            audio_s
                .map(|s| format!(", audio {s:.2} s"))
                .unwrap_or_default(),
            alignment.segments.len(),
            super::path_strings(&outputs).join(", ")
        );
    }
    Ok(())
}

/// Where a recording's phones come from: an alignment file, or its words aligned here
/// (`animate`, `dub`).
#[derive(Args, Debug)]
pub struct SpeechFlags {
    /// The recording's phone alignment: .lab, .mlf (first entry), .TextGrid, .csv or .json.
    #[arg(long, required_unless_present_any = ["text", "transcript"], conflicts_with_all = ["text", "transcript"])]
    pub align: Option<PathBuf>,
    /// What the recording says: aligned to it with the model's (voice-adapted) acoustic
    /// model instead of reading --align.
    #[command(flatten)]
    pub transcript: super::align::TranscriptFlags,
    /// Refuse when the alignment's confidence is below this (0–1).
    #[arg(long)]
    pub min_confidence: Option<f64>,
    #[command(flatten)]
    pub labels: super::LabelFlags,
}

impl SpeechFlags {
    /// The phone alignment of `audio` (read from `audio_path`): `--align` when given, else
    /// the transcript's words aligned to it with `model`'s (voice-adapted) acoustic model,
    /// refused below `--min-confidence`. Returns the alignment, a name for it in messages,
    /// and the aligner's confidence.
    pub fn alignment(
        &self,
        model: &Path,
        audio: &Audio,
        audio_path: &Path,
    ) -> Result<(Alignment, String, Option<f64>)> {
        if let Some(p) = &self.align {
            return Ok((
                read_labels(p, &self.labels.options()?)?,
                p.display().to_string(),
                None,
            ));
        }
        let Some(text) = self.transcript.text()? else {
            bail!(
                "give --align FILE, or --text/--transcript with what {} says",
                audio_path.display()
            );
        };
        let r = align_transcript(model, audio, audio_path, &text, &self.transcript)?;
        super::align::refuse_below_confidence(
            &audio_path.display().to_string(),
            r.confidence,
            self.min_confidence,
        )?;
        Ok((
            r.alignment,
            format!("the alignment of {}", audio_path.display()),
            Some(r.confidence),
        ))
    }
}

/// `text` aligned to `audio` (read from `audio_path`) with `model`'s (voice-adapted) acoustic
/// model and `transcript`'s lexicon, its warnings said on stderr (`animate`, `dub`, `track`).
pub fn align_transcript(
    model: &Path,
    audio: &Audio,
    audio_path: &Path,
    text: &str,
    transcript: &super::align::TranscriptFlags,
) -> Result<mouthpiece::speech::AlignResult> {
    align_transcript_with(
        super::train::acoustic_model_of(model)?,
        audio,
        audio_path,
        text,
        transcript,
    )
}

/// [`align_transcript`] with the acoustic model `am`.
pub fn align_transcript_with(
    am: mouthpiece::speech::AcousticModel,
    audio: &Audio,
    audio_path: &Path,
    text: &str,
    transcript: &super::align::TranscriptFlags,
) -> Result<mouthpiece::speech::AlignResult> {
    let fe = transcript.frontend()?;
    let aligner = mouthpiece::speech::Aligner::new(am, transcript.align_options());
    let r = aligner.align_text(audio, text, &fe, &audio_path.display().to_string())?;
    super::align::report_warnings(&r, audio_path);
    Ok(r)
}

/// The alignment `name` must be that of the recording at `audio_path` (`audio_s` long): an
/// error when it ends more than a frame (at `fps`) past the audio, a warning when it stops
/// more than half a second short of it.
pub fn check_alignment_fits_audio(
    alignment: &Alignment,
    name: &str,
    audio_path: &Path,
    audio_s: f64,
    fps: f64,
) -> Result<()> {
    if alignment.end_s() > audio_s + 1.0 / fps {
        bail!(
            "{name}: the alignment ends at {:.3} s, past the end of the audio {} ({audio_s:.3} s) by more than one frame (1/{fps} s); is it the alignment of that recording? nothing written",
            alignment.end_s(),
            audio_path.display()
        );
    }
    if audio_s - alignment.end_s() > 0.5 {
        super::progress::warning(&format!(
            "{name} ends at {:.3} s but {} lasts {audio_s:.3} s; after the alignment the face holds its last phone (is it the alignment of that recording?)",
            alignment.end_s(),
            audio_path.display()
        ));
    }
    Ok(())
}
