//! `mouthpiece track MODEL VIDEO -o CORPUS [--labels FILE | --text "…"] [--audio FILE]`: fits every
//! frame from the previous one and writes a corpus `train` reads; frames failing the fit's
//! quality test are listed in `corpus.json` as `flagged_frames`.

use super::fit::{read_frames, read_init, FitFlags};
use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::fit::init::BBox;
use mouthpiece::fit::track::{track, write_corpus, CorpusOut, Start};
use mouthpiece::fit::Fitter;
use mouthpiece::media::{read_audio_track, video_kind, VideoKind};
use mouthpiece::model::AppearanceModel;
use mouthpiece::phonetics::labels::read_labels;
use std::path::PathBuf;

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
    /// Starting landmarks for the first frame (.pts); else --bbox, else an automatic search.
    #[arg(long, conflicts_with = "bbox")]
    pub init: Option<PathBuf>,
    /// Starting box X,Y,W,H in pixels for the first frame.
    #[arg(long)]
    pub bbox: Option<String>,
    /// Sentence id in the corpus.
    #[arg(long, default_value = "tracked")]
    pub id: String,
    /// Frame rate of a folder of frames [default: the `frame_rate` of the corpus.json that
    /// lists the folder, else 25; either said on stderr]. A video file keeps its own.
    #[arg(long)]
    pub fps: Option<f64>,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Write into a non-empty output folder, replacing its corpus.json and this sentence's
    /// frames and landmarks.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object (`frames`, `flagged`, `flagged_frames`, `not_converged_frames`,
    /// `ms_per_fit`, …).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: TrackArgs) -> Result<()> {
    mouthpiece::output::check_safe_name(&a.id).context("--id names the sentence's folders")?;
    mouthpiece::fit::track::check_corpus_folder(&a.output, a.force)?;
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let video = read_frames(&a.video, a.fps)?;
    let mut alignment = a
        .labels
        .as_ref()
        .map(|p| {
            read_labels(p, &a.label_flags.options()?)
                .with_context(|| format!("reading {}", p.display()))
        })
        .transpose()?;
    let audio = match &a.audio {
        Some(p) => Some(
            mouthpiece::speech::audio::read_speech(p)
                .with_context(|| format!("reading {}", p.display()))?,
        ),
        None if video_kind(&a.video) == VideoKind::Ffmpeg => {
            let track = read_audio_track(&a.video, 16_000)
                .with_context(|| format!("reading the sound track of {}", a.video.display()))?;
            if track.is_none() {
                eprintln!(
                    "note: {} has no sound track; tracking without sound (give --audio FILE to store one)",
                    a.video.display()
                );
            }
            track
        }
        None => None,
    };
    let text = a.transcript.text()?;
    let mut confidence = None;
    if let Some(t) = &text {
        let Some(au) = &audio else {
            anyhow::bail!(
                "--text/--transcript need the sound: give --audio, or a video with a sound track"
            );
        };
        let fe = a.transcript.frontend()?;
        let am = super::train::acoustic_model_of(&a.model)?;
        let aligner = mouthpiece::speech::Aligner::new(am, Default::default());
        let name = a.audio.as_ref().unwrap_or(&a.video).display().to_string();
        let r = aligner.align_text(au, t, &fe, &name)?;
        super::align::report_warnings(&r, std::path::Path::new(&name));
        confidence = Some(r.confidence);
        alignment = Some(r.alignment);
    }
    let start = match (&a.init, &a.bbox) {
        (Some(p), _) => Start::Shape(read_init(p)?.remove(0)),
        (None, Some(b)) => Start::BBox(BBox::parse(b)?),
        (None, None) => Start::Search,
    };
    let fitter = Fitter::new(&model, a.flags.options()?)?;
    let bar = super::Progress::new("tracking", video.frames.len(), a.json);
    let t0 = std::time::Instant::now();
    let fits = track(&fitter, &video.frames, &start, &|d, n| bar.set(d, n))
        .with_context(|| format!("tracking {}", a.video.display()))?;
    let ms = 1000.0 * t0.elapsed().as_secs_f64() / video.frames.len() as f64;
    bar.finish();
    let flagged: Vec<usize> = fits
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.ok(fitter.options()))
        .map(|(k, _)| k)
        .collect();
    // Reported, not flagged: a fit still moving by a hundredth of a pixel after its last
    // iteration is usually a good one (its residual decides).
    let not_converged: Vec<usize> = fits
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.converged)
        .map(|(k, _)| k)
        .collect();
    let shapes: Vec<_> = fits.iter().map(|r| r.shape.clone()).collect();
    write_corpus(
        &a.output,
        &CorpusOut {
            id: &a.id,
            frames: &video.frames,
            shapes: &shapes,
            fps: video.fps,
            flagged: flagged.clone(),
            alignment: alignment.as_ref(),
            audio: audio.as_ref(),
            text: text.as_deref().map(str::trim),
        },
        a.force,
    )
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
