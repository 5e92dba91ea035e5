//! `mouthpiece fit MODEL IMAGES -o PTS_DIR [--init PTS_DIR | --bbox X,Y,W,H]`: landmarks for
//! every image of a folder or video, one `.pts` a frame.

use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::fit::init::{read_pts_folder, BBox};
use mouthpiece::fit::track::{track, Start};
use mouthpiece::fit::{FitOptions, Fitter, Method};
use mouthpiece::geometry::pts::{read_pts, to_pts_string};
use mouthpiece::geometry::Shape;
use mouthpiece::media::{list_images, read_video, video_kind, VideoKind};
use mouthpiece::model::AppearanceModel;
use mouthpiece::output::write_bytes_atomic;
use std::path::{Path, PathBuf};

/// Fitting settings shared by `fit`, `track`, `bootstrap` and `eval fit`.
#[derive(Args, Debug, Clone)]
pub struct FitFlags {
    /// Pyramid levels (1 = full resolution only).
    #[arg(long, default_value_t = 2)]
    pub levels: usize,
    /// Algorithm: project-out, combined or combined+po.
    #[arg(long, default_value = "project-out")]
    pub method: String,
    /// Starting points tried around each start at the coarsest level.
    #[arg(long, default_value_t = 13)]
    pub starts: usize,
    /// Iterations at most per level.
    #[arg(long, default_value_t = 30)]
    pub iterations: usize,
    /// Gaussian blur (pixels of that level) of the coarse pyramid levels; 0 = none.
    #[arg(long, default_value_t = FitOptions::default().smooth_px)]
    pub smooth: f64,
    /// A level stops (converged) when the mean landmark step falls below this many pixels.
    #[arg(long, default_value_t = FitOptions::default().tolerance_px)]
    pub tolerance: f64,
    /// Weight of the shape prior (0 = none): how strongly a shape the image hardly
    /// constrains is kept near the mean.
    #[arg(long, default_value_t = FitOptions::default().prior_weight)]
    pub prior: f64,
}

impl FitFlags {
    pub fn options(&self) -> Result<FitOptions> {
        Ok(FitOptions {
            levels: self.levels,
            iterations: vec![self.iterations],
            method: Method::parse(&self.method)?,
            starts: self.starts.max(1),
            smooth_px: self.smooth,
            tolerance_px: self.tolerance,
            prior_weight: self.prior,
            ..FitOptions::default()
        })
    }
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The model file.
    pub model: PathBuf,
    /// A folder of images, a `.y4m`, or any video ffmpeg reads.
    pub images: PathBuf,
    /// Folder for the `.pts` files, one a frame: named after the images of a folder
    /// (000001.png → 000001.pts), so they pair with it as its landmarks; frame_00000.pts, …
    /// for a video, or when two images share a name but for the extension. A folder holding
    /// other .pts files is refused.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Starting landmarks: a folder with one `.pts` a frame (name order), or one `.pts` file
    /// for the first frame.
    #[arg(long, conflicts_with = "bbox")]
    pub init: Option<PathBuf>,
    /// Starting box X,Y,W,H in pixels for the first frame.
    #[arg(long)]
    pub bbox: Option<String>,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Print one JSON object (`frames`, `failed`, `failed_frames`, `not_converged_frames`,
    /// `ms_per_fit`).
    #[arg(long)]
    pub json: bool,
}

/// Reads starting landmarks: a `.pts` file (one shape) or a folder of them (name order).
pub fn read_init(path: &Path) -> Result<Vec<Shape>> {
    if path.is_dir() {
        return Ok(read_pts_folder(path)?.into_iter().map(|(_, s)| s).collect());
    }
    let s = read_pts(path).with_context(|| format!("reading {}", path.display()))?;
    mouthpiece::fit::check_points(&s, &path.display().to_string())?;
    Ok(vec![s])
}

/// Where tracking starts on the first frame (`track`, `dub`, `corpus build`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct StartFlags {
    /// Starting landmarks for the first frame (.pts); else --bbox, else an automatic search.
    #[arg(long, conflicts_with = "bbox")]
    pub init: Option<PathBuf>,
    /// Starting box X,Y,W,H in pixels for the first frame.
    #[arg(long)]
    pub bbox: Option<String>,
}

impl StartFlags {
    /// `--init` landmarks, else a `--bbox`, else an automatic search.
    pub fn start(&self) -> Result<mouthpiece::fit::track::Start> {
        use mouthpiece::fit::track::Start;
        Ok(match (&self.init, &self.bbox) {
            (Some(p), _) => Start::Shape(read_init(p)?.remove(0)),
            (None, Some(b)) => Start::BBox(BBox::parse(b)?),
            (None, None) => Start::Search,
        })
    }
}

/// The `.pts` file names of `n` fitted frames of `images`: each image's own name for a
/// folder (`000001.png` → `000001.pts`, so a corpus pairs them as they were), unless two
/// images share a stem (with a note); else `frame_00000.pts`, … in frame order.
fn pts_names(images: &Path, n: usize) -> Result<Vec<String>> {
    let numbered = || (0..n).map(|k| format!("frame_{k:05}.pts")).collect();
    if video_kind(images) != VideoKind::Folder {
        return Ok(numbered());
    }
    let stems: Vec<String> = list_images(images)
        .with_context(|| images.display().to_string())?
        .iter()
        .filter_map(|p| {
            p.file_stem()
                .map(|s| format!("{}.pts", s.to_string_lossy()))
        })
        .collect();
    let distinct: std::collections::HashSet<&String> = stems.iter().collect();
    if stems.len() == n && distinct.len() == n {
        return Ok(stems);
    }
    super::progress::note(&format!(
        "two images of {} share a name but for the extension, so the .pts files are numbered frame_00000.pts, … in name order",
        images.display()
    ));
    Ok(numbered())
}

/// Refuses an output folder holding `.pts` files this run would not replace (an earlier
/// run's under other names would sit beside the new ones, and a corpus would find two
/// landmark files for a frame).
fn check_no_other_pts(output: &Path, names: &[String]) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(output) else {
        return Ok(());
    };
    let ours: std::collections::HashSet<&str> = names.iter().map(String::as_str).collect();
    let mut others: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|f| f.to_ascii_lowercase().ends_with(".pts") && !ours.contains(f.as_str()))
        .collect();
    if others.is_empty() {
        return Ok(());
    }
    others.sort();
    bail!(
        "{} holds .pts files this fit would not replace ({}{}): give an empty folder, or remove them",
        output.display(),
        others[..others.len().min(3)].join(", "),
        if others.len() > 3 { ", …" } else { "" }
    )
}

/// Reads the frames of a folder, a `.y4m` or a video file. A folder has no frame rate of its
/// own: it gets `folder_fps` (`--fps`), else [`folder_frame_rate`]'s.
pub fn read_frames(path: &Path, folder_fps: Option<f64>) -> Result<mouthpiece::media::Video> {
    if path.is_dir() && list_images(path).map(|v| v.is_empty()).unwrap_or(true) {
        bail!("{}: no PNG or JPEG frames in this folder", path.display());
    }
    let fps = if video_kind(path) == VideoKind::Folder {
        folder_frame_rate(path, folder_fps)?
    } else {
        25.0
    };
    let v =
        read_video(path, fps).with_context(|| format!("reading the video {}", path.display()))?;
    if v.frames.is_empty() {
        bail!("{}: the video has no frames", path.display());
    }
    Ok(v)
}

/// Whether `video`'s frame rate is one [`read_frames`] had to choose: a folder of frames given
/// no `--fps` (`given`), which has no rate of its own, and no `corpus.json` that gives it one.
pub fn frame_rate_assumed(video: &Path, given: Option<f64>) -> bool {
    video_kind(video) == VideoKind::Folder && given.is_none() && corpus_frame_rate(video).is_none()
}

/// The frame rate of the folder of frames `dir`: `given` (`--fps`); else the `frame_rate` of a
/// `corpus.json` in the folder or up to two levels above whose sentence lists it as its
/// frames (a corpus's `frames/ID`), said on stderr; else 25 fps, said on stderr.
pub fn folder_frame_rate(dir: &Path, given: Option<f64>) -> Result<f64> {
    if let Some(f) = given {
        if !(f.is_finite() && f > 0.0) {
            bail!("--fps {f} must be a positive number of frames per second");
        }
        return Ok(f);
    }
    if let Some((fps, manifest)) = corpus_frame_rate(dir) {
        super::progress::note(&format!(
            "{} is a folder of frames: {} fps from {} (give --fps to override)",
            dir.display(),
            mouthpiece::media::format_frame_rate(fps),
            manifest.display()
        ));
        return Ok(fps);
    }
    super::progress::note(&format!(
        "{} is a folder of frames, which has no frame rate: assuming 25 fps (give --fps)",
        dir.display()
    ));
    Ok(25.0)
}

/// `frame_rate` of the nearest `corpus.json` (in `dir` or up to two levels above) with a
/// sentence whose `frames` is `dir`, and that manifest's path.
fn corpus_frame_rate(dir: &Path) -> Option<(f64, PathBuf)> {
    let target = dir.canonicalize().ok()?;
    for root in target.ancestors().take(3) {
        let manifest = root.join("corpus.json");
        let Ok(text) = std::fs::read_to_string(&manifest) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        let lists_it = v["sentences"].as_array().is_some_and(|ss| {
            ss.iter().any(|s| {
                s["frames"]
                    .as_str()
                    .and_then(|f| root.join(f).canonicalize().ok())
                    .is_some_and(|f| f == target)
            })
        });
        match v["frame_rate"].as_f64() {
            Some(fps) if lists_it && fps.is_finite() && fps > 0.0 => return Some((fps, manifest)),
            _ => {}
        }
    }
    None
}

pub fn run(a: FitArgs) -> Result<()> {
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    // Fitting needs no frame rate: no word about a folder's.
    let video = read_frames(&a.images, Some(25.0))?;
    let init = a.init.as_deref().map(read_init).transpose()?;
    if let Some(i) = &init {
        if i.len() > 1 && i.len() != video.frames.len() {
            bail!(
                "{}: {} .pts files for {} frames (expected one a frame, or a single file)",
                a.init.as_ref().unwrap().display(),
                i.len(),
                video.frames.len()
            );
        }
    }
    let start = match (init, &a.bbox) {
        (Some(mut i), _) if i.len() == 1 => Start::Shape(i.remove(0)),
        (Some(i), _) => Start::PerFrame(i),
        (None, Some(b)) => Start::BBox(BBox::parse(b)?),
        (None, None) => Start::Search,
    };
    let names = pts_names(&a.images, video.frames.len())?;
    check_no_other_pts(&a.output, &names)?;
    let fitter = Fitter::new(&model, a.flags.options()?)?;
    let bar = super::Progress::new("fitting", video.frames.len(), a.json);
    let t0 = std::time::Instant::now();
    let fits = track(&fitter, &video.frames, &start, &|d, n| bar.set(d, n))
        .with_context(|| a.images.display().to_string())?;
    let ms = 1000.0 * t0.elapsed().as_secs_f64() / video.frames.len() as f64;
    bar.finish();
    let failed: Vec<usize> = (0..fits.len())
        .filter(|&k| !fits[k].ok(fitter.options()))
        .collect();
    let unsettled: Vec<usize> = (0..fits.len()).filter(|&k| !fits[k].converged).collect();
    let shapes: Vec<Shape> = fits.into_iter().map(|r| r.shape).collect();
    mouthpiece::output::create_folder(&a.output)
        .with_context(|| format!("creating {}", a.output.display()))?;
    for (s, name) in shapes.iter().zip(&names) {
        let p = a.output.join(name);
        write_bytes_atomic(&p, to_pts_string(s).as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "frames": shapes.len(),
                "failed": failed.len(),
                "failed_frames": failed,
                "not_converged_frames": unsettled,
                "ms_per_fit": ms,
                "output": a.output.display().to_string(),
            })
        );
    } else {
        println!(
            "fitted {} frames into {} ({:.1} ms a frame); {} failed the quality test{}; {} did not settle below {} px a step",
            shapes.len(),
            a.output.display(),
            ms,
            failed.len(),
            if failed.is_empty() {
                String::new()
            } else {
                format!(": frames {failed:?}")
            },
            unsettled.len(),
            fitter.options().tolerance_px
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_rated_by_its_corpus_json_is_not_said_to_be_assumed() {
        let root = std::env::temp_dir().join(format!("mp-rate-{}", std::process::id()));
        let frames = root.join("frames/a");
        std::fs::create_dir_all(&frames).unwrap();
        let loose = root.join("loose");
        std::fs::create_dir_all(&loose).unwrap();
        std::fs::write(
            root.join("corpus.json"),
            r#"{"frame_rate": 29.97, "sentences": [{"id": "a", "frames": "frames/a"}]}"#,
        )
        .unwrap();
        assert!(!frame_rate_assumed(&frames, None));
        assert!(frame_rate_assumed(&loose, None));
        assert!(!frame_rate_assumed(&loose, Some(30.0)));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
