//! `mouthpiece degrade VIDEO --method M --level L -o OUT`: one of the paper's four
//! degradations of a video at a slider level (15 = untouched, 0 = worst).

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::eval::degrade::{degrade, Method, LEVEL_MAX};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct DegradeArgs {
    /// The video: a folder of frames, a .y4m, or (with ffmpeg) any video file.
    pub video: PathBuf,
    /// blur | temporal-blur | morph | warp.
    #[arg(long)]
    pub method: Method,
    /// Slider level, 0 (worst) to 15 (untouched).
    #[arg(long)]
    pub level: f64,
    /// The degraded video (its extension picks the format).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Seed of the temporal warp's jitter.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Frame rate of a folder of frames [default: the `frame_rate` of the corpus.json that
    /// lists the folder, else 25; either said on stderr]. A video file keeps its own.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Print one JSON object (`frames`, `method`, `level`, `output`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: DegradeArgs) -> Result<()> {
    if !(0.0..=LEVEL_MAX).contains(&a.level) {
        anyhow::bail!("--level {} is outside 0..=15", a.level);
    }
    let video = super::fit::read_frames(&a.video, a.fps)?;
    let out = degrade(&video.frames, a.method, a.level, a.seed);
    mouthpiece::media::write_video(&a.output, &out, video.fps, None)
        .with_context(|| format!("writing {}", a.output.display()))?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({"frames": out.len(), "method": a.method.as_str(),
                "level": a.level, "output": a.output.display().to_string()})
        );
    } else {
        eprintln!(
            "{} frames, {} at level {} -> {}",
            out.len(),
            a.method,
            a.level,
            a.output.display()
        );
    }
    Ok(())
}
