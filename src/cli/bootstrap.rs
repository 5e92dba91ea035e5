//! `mouthpiece bootstrap VIDEO --labelled PTS_DIR -o CORPUS [--rounds K]`: train on a few
//! labelled frames, track the rest, retrain on the confident fits, repeat; writes a corpus.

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
    /// Folder of `.pts` files for some frames; each file's name ends in its 0-based frame
    /// number (`frame_00012.pts`, `12.pts`).
    #[arg(long)]
    pub labelled: PathBuf,
    /// The corpus folder to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Track-and-retrain rounds.
    #[arg(long, default_value_t = 2)]
    pub rounds: usize,
    /// Reference-frame pixels of the models trained on the way.
    #[arg(long, default_value_t = 3000)]
    pub pixels: usize,
    /// Frame rate of a folder of frames.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Also save the last model here.
    #[arg(long)]
    pub model: Option<PathBuf>,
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

fn read_labelled(dir: &Path) -> Result<BTreeMap<usize, mouthpiece::Shape>> {
    let mut out = BTreeMap::new();
    for (p, s) in read_pts_folder(dir)? {
        let Some(k) = frame_number(&p) else {
            bail!(
                "{}: expected the frame number at the end of the name",
                p.display()
            );
        };
        out.insert(k, s);
    }
    Ok(out)
}

pub fn run(a: BootstrapArgs) -> Result<()> {
    mouthpiece::fit::track::check_corpus_folder(&a.output, a.force)?;
    let video = read_frames(&a.video, a.fps)?;
    let labelled = read_labelled(&a.labelled)?;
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
            id: "bootstrap",
            frames: &video.frames,
            shapes: &out.shapes,
            fps: video.fps,
            flagged: out.flagged.clone(),
            alignment: None,
            audio: None,
            text: None,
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
