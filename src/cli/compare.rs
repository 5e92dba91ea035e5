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
    /// Folder of `.pts` landmarks, one a frame in name order: also measure the face, luma PSNR
    /// and SSIM inside the convex hull of each frame's landmarks.
    #[arg(long, value_name = "PTS_DIR")]
    pub landmarks: Option<PathBuf>,
    /// Print one JSON object (`psnr_db`, `ssim`, `frames`; with --landmarks `face_psnr_db`,
    /// `face_ssim`).
    #[arg(long)]
    pub json: bool,
}

/// Luma PSNR (pooled MSE) and mean SSIM inside each frame's landmark hull.
fn face_figures(
    dir: &std::path::Path,
    a: &[image::RgbImage],
    b: &[image::RgbImage],
) -> Result<(f64, f64)> {
    let shapes = mouthpiece::fit::init::read_pts_folder(dir)?;
    if shapes.len() != a.len() {
        bail!(
            "{}: {} .pts files for {} frames (expected one a frame)",
            dir.display(),
            shapes.len(),
            a.len()
        );
    }
    let (mut sse, mut n, mut ssim) = (0.0, 0u64, 0.0);
    for ((x, y), (_, shape)) in a.iter().zip(b).zip(&shapes) {
        let r = metrics::HullRegion::of_shape(shape, x.width(), x.height());
        let (s, k) = r.luma_sse(x, y);
        sse += s;
        n += k;
        ssim += r.ssim(x, y);
    }
    Ok((metrics::psnr_of_sse(sse, n), ssim / a.len().max(1) as f64))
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
    let face = args
        .landmarks
        .as_deref()
        .map(|d| face_figures(d, &a.frames, &b.frames))
        .transpose()?;
    if args.json {
        let mut v = serde_json::json!({ "psnr_db": psnr, "ssim": ssim, "frames": a.frames.len() });
        if let Some((fp, fs)) = face {
            v["face_psnr_db"] = serde_json::json!(fp);
            v["face_ssim"] = serde_json::json!(fs);
        }
        println!("{v}");
    } else {
        println!(
            "frames  {}\nPSNR    {psnr:.2} dB\nSSIM    {ssim:.4}",
            a.frames.len()
        );
        if let Some((fp, fs)) = face {
            println!("face PSNR (luma, landmarks' hull) {fp:.2} dB\nface SSIM (landmarks' hull)       {fs:.4}");
        }
    }
    Ok(())
}
