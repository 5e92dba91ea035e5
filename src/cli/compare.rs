//! `mouthpiece compare A B`: PSNR and SSIM between two videos or frame folders.

use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::eval::metrics;
use mouthpiece::media;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// First video: a folder of frames, a .y4m, or any file ffmpeg reads.
    pub a: PathBuf,
    /// Second video, the same number of frames and the same size.
    pub b: PathBuf,
    /// Print one JSON object (`psnr_db`, `ssim`, `frames`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: CompareArgs) -> Result<()> {
    let a = media::read_video(&args.a, 25.0)
        .with_context(|| format!("reading {}", args.a.display()))?;
    let b = media::read_video(&args.b, 25.0)
        .with_context(|| format!("reading {}", args.b.display()))?;
    if a.frames.len() != b.frames.len() {
        bail!(
            "{} has {} frames but {} has {} (expected the same number)",
            args.a.display(),
            a.frames.len(),
            args.b.display(),
            b.frames.len()
        );
    }
    if let (Some(fa), Some(fb)) = (a.frames.first(), b.frames.first()) {
        if fa.dimensions() != fb.dimensions() {
            bail!(
                "{} is {}×{} but {} is {}×{} (expected one size)",
                args.a.display(),
                fa.width(),
                fa.height(),
                args.b.display(),
                fb.width(),
                fb.height()
            );
        }
    }
    let psnr = metrics::sequence_psnr_db(&a.frames, &b.frames, None);
    let ssim = if a.frames.is_empty() {
        1.0
    } else {
        a.frames
            .iter()
            .zip(&b.frames)
            .map(|(x, y)| metrics::ssim(x, y))
            .sum::<f64>()
            / a.frames.len() as f64
    };
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "psnr_db": psnr, "ssim": ssim, "frames": a.frames.len() })
        );
    } else {
        println!(
            "frames  {}\nPSNR    {psnr:.2} dB\nSSIM    {ssim:.4}",
            a.frames.len()
        );
    }
    Ok(())
}
