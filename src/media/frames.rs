//! Folders of numbered frames: PNG/JPEG (and PPM) in, PNG out.

use super::MediaError;
use image::RgbImage;
use std::path::{Path, PathBuf};

const IMAGE_EXTENSIONS: [&str; 5] = ["png", "jpg", "jpeg", "ppm", "pnm"];

/// The image files of a folder, in file-name order.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>, MediaError> {
    list_files(dir, &IMAGE_EXTENSIONS)
}

/// The files of a folder whose extension (any case) is one of `exts`, in file-name order.
pub fn list_files(dir: &Path, exts: &[&str]) -> Result<Vec<PathBuf>, MediaError> {
    let rd = std::fs::read_dir(dir).map_err(|e| MediaError::io(dir, e))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// Reads one image as RGB.
pub fn read_image(path: &Path) -> Result<RgbImage, MediaError> {
    let img = image::open(path)
        .map_err(|e| MediaError::format(path, format!("cannot read image: {e}")))?;
    Ok(img.to_rgb8())
}

/// Reads every image of a folder in name order; all must have one size.
pub fn read_frame_folder(dir: &Path) -> Result<Vec<RgbImage>, MediaError> {
    let files = list_images(dir)?;
    if files.is_empty() {
        return Err(MediaError::format(dir, "no PNG/JPEG frames in this folder"));
    }
    let mut out: Vec<RgbImage> = Vec::with_capacity(files.len());
    for f in &files {
        let img = read_image(f)?;
        if let Some(first) = out.first() {
            if img.dimensions() != first.dimensions() {
                return Err(MediaError::format(
                    f,
                    format!(
                        "frame is {}×{}, but {} is {}×{}",
                        img.width(),
                        img.height(),
                        files[0].display(),
                        first.width(),
                        first.height()
                    ),
                ));
            }
        }
        out.push(img);
    }
    Ok(out)
}

/// Writes `img` as a PNG file at `path`, atomically (see [`crate::output::write_atomic`]).
pub fn write_png(path: &Path, img: &RgbImage) -> Result<(), MediaError> {
    crate::output::write_atomic(path, |w| {
        img.write_to(w, image::ImageFormat::Png)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| MediaError::io(path, e))
}

/// File name of frame `k` in folders this project writes.
pub fn frame_file_name(k: usize) -> String {
    format!("frame_{k:05}.png")
}

/// Writes frames as `frame_00000.png`, … into `dir`. The frames are written to a temporary
/// folder first and moved in only when all succeeded; stale `frame_*.png` files of an earlier
/// run in `dir` are removed.
pub fn write_frame_folder(dir: &Path, frames: &[RgbImage]) -> Result<(), MediaError> {
    super::VideoWriter::with_kind(dir, super::VideoKind::Folder, 25.0, None)?
        .write_all(frames)
        .map(|_| ())
}
