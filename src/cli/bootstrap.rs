//! `mouthpiece bootstrap VIDEO --labelled PTS_DIR -o CORPUS [--rounds K] [--text …]`: train on
//! a few labelled frames, track the rest, retrain on the confident fits, repeat; writes a
//! corpus, with the video's sound and, given what is said, its phones (as `track` stores
//! them).

use super::fit::{read_frames, FitFlags};
use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::fit::bootstrap::{bootstrap, BootstrapOptions};
use mouthpiece::fit::init::read_pts_folder;
use mouthpiece::fit::track::{write_corpus, CorpusOut};
use mouthpiece::model::TrainOptions;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct BootstrapArgs {
    /// A folder of frames, a `.y4m`, or any video ffmpeg reads.
    pub video: PathBuf,
    /// Folder of `.pts` files for some frames, each name ending in a frame number
    /// (`frame_00012.pts`, `f012.pts`, `12.pts`). Which frame a number names: with
    /// --first-frame, number − N; else, when VIDEO is a folder of numbered frames, the frame
    /// whose file name carries the same number (`000001.pts` → `000001.png`); else 0-based,
    /// except that labels numbered from 1 with no 0 (dlib's and 300-W's `f001`…) are refused
    /// until --first-frame says which numbering is meant.
    #[arg(long)]
    pub labelled: PathBuf,
    /// The number the label files give the video's first frame: 1 for 1-based names
    /// (dlib, 300-W: `f001.pts` is the first frame), 0 for 0-based ones.
    #[arg(long, value_name = "N")]
    pub first_frame: Option<usize>,
    /// The corpus folder to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Track-and-retrain rounds.
    #[arg(long, default_value_t = 2)]
    pub rounds: usize,
    /// Reference-frame pixels of the models trained on the way [default: three for each
    /// pixel the labelled faces cover, 500 to 6000, as `train`'s].
    #[arg(long)]
    pub pixels: Option<usize>,
    /// Frame rate of a folder of frames [default: the `frame_rate` of the corpus.json that
    /// lists the folder, else 25; either said on stderr]. A video file keeps its own.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Also save the last model here.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Sound (.wav, or with ffmpeg any audio file); by default the video's sound track when
    /// ffmpeg reads one. Stored with the sentence, as long as its frames.
    #[arg(long)]
    pub audio: Option<PathBuf>,
    /// What is said: aligned to the sound (forced alignment, with the built-in acoustic
    /// model) to label the sentence with its phones and words, and stored as its text.
    #[command(flatten)]
    pub transcript: super::align::TranscriptFlags,
    /// Sentence id in the corpus.
    #[arg(long, default_value = "bootstrap")]
    pub id: String,
    /// The sentence's split in the corpus: train or test.
    #[arg(long, value_enum, default_value_t = super::track::SplitArg::Train)]
    pub split: super::track::SplitArg,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Write into a non-empty output folder, replacing its corpus.json and this sentence's
    /// frames and landmarks.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object (`frames`, `labelled`, `flagged`, `rounds`).
    #[arg(long)]
    pub json: bool,
}

/// The trailing number of a file stem.
fn frame_number(p: &Path) -> Option<usize> {
    let stem = p.file_stem()?.to_string_lossy();
    let digits: String = stem
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    digits.parse().ok()
}

/// The labelled shapes by the 0-based index of their frame in `video` (`n_frames` frames):
/// the rule of `--labelled`'s help.
fn read_labelled(
    dir: &Path,
    video: &Path,
    n_frames: usize,
    first_frame: Option<usize>,
) -> Result<BTreeMap<usize, mouthpiece::Shape>> {
    let mut numbered = Vec::new();
    for (p, s) in read_pts_folder(dir)? {
        let Some(k) = frame_number(&p) else {
            bail!(
                "{}: expected the frame number at the end of the name",
                p.display()
            );
        };
        numbered.push((p, k, s));
    }
    // A folder of numbered frames names its frames itself: label k is the frame named k.
    let frame_numbers: Option<Vec<usize>> = if video.is_dir() && first_frame.is_none() {
        mouthpiece::media::list_images(video)
            .ok()
            .filter(|f| f.len() == n_frames)
            .and_then(|f| f.iter().map(|p| frame_number(p)).collect())
    } else {
        None
    };
    let lowest = numbered.iter().min_by_key(|(_, k, _)| *k).map(|(p, k, _)| {
        let name = p.file_name().unwrap_or_default().to_string_lossy();
        (*k, name.into_owned())
    });
    if let (None, None, Some((1, name))) = (first_frame, &frame_numbers, &lowest) {
        bail!(
            "{}: the labels are numbered from 1 and none is 0, so it is not clear which frame is the first: give --first-frame 1 if {name} is the video's first frame (dlib, 300-W), or --first-frame 0 if the numbers are 0-based",
            dir.display()
        );
    }
    let mut out = BTreeMap::new();
    for (p, k, s) in numbered {
        let index = match (first_frame, &frame_numbers) {
            (Some(n), _) => k.checked_sub(n).with_context(|| {
                format!(
                    "{}: frame number {k} is below --first-frame {n}",
                    p.display()
                )
            })?,
            (None, Some(names)) => names.iter().position(|&f| f == k).with_context(|| {
                format!(
                    "{}: no frame of {} is numbered {k} (its frames are numbered {}…{}); give --first-frame N to count the labels from N instead",
                    p.display(),
                    video.display(),
                    names.first().copied().unwrap_or(0),
                    names.last().copied().unwrap_or(0),
                )
            })?,
            (None, None) => k,
        };
        out.insert(index, s);
    }
    Ok(out)
}

pub fn run(a: BootstrapArgs) -> Result<()> {
    mouthpiece::output::check_safe_name(&a.id).context("--id names the sentence's folders")?;
    mouthpiece::fit::track::check_corpus_folder(&a.output, a.force)?;
    let video = read_frames(&a.video, a.fps)?;
    let labelled = read_labelled(&a.labelled, &a.video, video.frames.len(), a.first_frame)?;
    // The sound and phones are checked before the long part.
    let take = super::track::take_sound(
        &a.video,
        a.audio.as_deref(),
        None,
        &a.transcript,
        || Ok(mouthpiece::speech::AcousticModel::builtin()),
        (
            video.frames.len(),
            video.fps,
            super::fit::frame_rate_assumed(&a.video, a.fps),
        ),
    )?;
    let opts = BootstrapOptions {
        rounds: a.rounds,
        train: TrainOptions {
            pixels: a.pixels,
            ..TrainOptions::default()
        },
        fit: a.flags.options()?,
    };
    let quiet = a.json;
    let out = bootstrap(&video.frames, video.fps, &labelled, &opts, &|r| {
        if !quiet {
            eprintln!(
                "round {}: trained on {} frames, {} flagged, mean residual {:.3}",
                r.round, r.training_frames, r.flagged_frames, r.mean_residual
            );
        }
    })
    .with_context(|| format!("bootstrapping {}", a.video.display()))?;
    write_corpus(
        &a.output,
        &CorpusOut {
            id: &a.id,
            frames: &video.frames,
            shapes: &out.shapes,
            fps: video.fps,
            flagged: out.flagged.clone(),
            alignment: take.alignment.as_ref(),
            audio: take.audio.as_ref(),
            text: take.text.as_deref().map(str::trim),
            split: Some(a.split.into()),
        },
        a.force,
    )
    .with_context(|| format!("writing the corpus {}", a.output.display()))?;
    if let Some(m) = &a.model {
        out.model
            .save(m)
            .with_context(|| format!("saving the model {}", m.display()))?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "output": a.output.display().to_string(),
                "frames": video.frames.len(),
                "labelled": labelled.len(),
                "flagged": out.flagged.len(),
                "flagged_frames": out.flagged,
                "rounds": out.rounds,
                "audio": take.audio.is_some(),
                "alignment": take.alignment.is_some(),
                "alignment_confidence": take.confidence,
            })
        );
    } else {
        println!(
            "bootstrapped {} frames from {} labelled into {}; {} flagged",
            video.frames.len(),
            labelled.len(),
            a.output.display(),
            out.flagged.len()
        );
    }
    Ok(())
}
