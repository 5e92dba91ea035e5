//! `mouthpiece render MODEL PARAMS.csv -o OUT`: frames from per-frame `(pose, c)`.

use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::media;
use mouthpiece::model::params::read_csv;
use mouthpiece::model::AppearanceModel;
use mouthpiece::Params;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The model file.
    pub model: PathBuf,
    /// Parameters CSV (`sentence,frame,scale,rotation_rad,tx_px,ty_px,c1,…`).
    pub params: PathBuf,
    /// Output: a `.y4m`, a video file (with ffmpeg: `.mp4`, `.webm`, `.mkv`, `.mov`, `.avi`), or
    /// any other name (`take.2` too): a folder of PNGs. With several
    /// sentences in the CSV and a folder output, each sentence gets a sub-folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Render only this sentence.
    #[arg(long)]
    pub sentence: Option<String>,
    #[command(flatten)]
    pub video: super::VideoFlags,
    /// Print one JSON object (`frames`, `sentences`, `outputs`).
    #[arg(long)]
    pub json: bool,
}

fn render_track(
    model: &AppearanceModel,
    track: &Params,
    video: &super::VideoFlags,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let (params, fps) = video.resample(track.frames.clone(), model.frame_rate())?;
    super::write_rendered_video(model, &params, fps, None, video, out)
}

pub fn run(args: RenderArgs) -> Result<()> {
    let model = AppearanceModel::load(&args.model)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    let mut tracks = read_csv(&args.params)?;
    if let Some(id) = &args.sentence {
        tracks.retain(|t| &t.sentence == id);
        if tracks.is_empty() {
            bail!("{}: no sentence {id:?}", args.params.display());
        }
    }
    if tracks.is_empty() {
        bail!("{}: no frames to render", args.params.display());
    }
    for t in &tracks {
        if t.n_modes() > model.n_modes() {
            bail!(
                "{}: sentence {:?} has {} appearance parameters but the model {} has {} modes",
                args.params.display(),
                t.sentence,
                t.n_modes(),
                args.model.display(),
                model.n_modes()
            );
        }
    }
    // Fewer is how `project --modes T` writes a truncated track; from another model it would
    // draw a wrong face, so say it.
    if let Some(t) = tracks.iter().find(|t| t.n_modes() < model.n_modes()) {
        super::progress::note(&format!(
            "{}: sentence {:?} has {} appearance parameters a frame, the model {} has {}: the \
             other modes are drawn at 0 (as from `project --modes {}`); a file made with \
             another model draws a wrong face",
            args.params.display(),
            t.sentence,
            t.n_modes(),
            args.model.display(),
            model.n_modes(),
            t.n_modes()
        ));
    }
    let folder = media::video_kind(&args.output) == media::VideoKind::Folder;
    if tracks.len() > 1 && !folder {
        bail!(
            "{} holds {} sentences; render one with --sentence ID, or give a folder as -o",
            args.params.display(),
            tracks.len()
        );
    }
    let mut outputs = Vec::new();
    for t in &tracks {
        let out = if tracks.len() > 1 {
            args.output.join(&t.sentence)
        } else {
            args.output.clone()
        };
        outputs.extend(render_track(&model, t, &args.video, &out)?);
    }
    let n: usize = tracks.iter().map(|t| t.frames.len()).sum();
    if args.json {
        let v = serde_json::json!({
            "frames": n,
            "sentences": tracks.len(),
            "outputs": super::path_strings(&outputs),
        });
        println!("{v}");
    } else {
        for p in &outputs {
            eprintln!("wrote {}", p.display());
        }
        eprintln!("{n} frames from {} sentence(s)", tracks.len());
    }
    Ok(())
}
