//! Folders of numbered frames: PNG/JPEG (and PPM) in, PNG out.

use super::MediaError;
use image::RgbImage;
use std::path::{Path, PathBuf};

/// File extensions read as images (lower case).
pub const IMAGE_EXTENSIONS: [&str; 5] = ["png", "jpg", "jpeg", "ppm", "pnm"];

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

/// The widest or tallest image (and Y4M frame) this reads, in pixels.
pub const MAX_FRAME_SIDE: u32 = 16_384;
/// The most pixels an image may have: 64 Mpixel (192 MB as RGB), twice an 8K UHD frame. A
/// PNG or JPEG header is a few bytes that can claim any size; a frame of a talking-face
/// video is far smaller, so a header beyond this is refused before anything is decoded.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 26;

/// Reads one image as RGB. Its header's size is checked ([`MAX_FRAME_SIDE`],
/// [`MAX_IMAGE_PIXELS`]) before anything is allocated for it, and the decoder runs under the
/// `image` crate's limits for that size.
pub fn read_image(path: &Path) -> Result<RgbImage, MediaError> {
    let cannot =
        |e: &dyn std::fmt::Display| MediaError::format(path, format!("cannot read image: {e}"));
    let open = || -> Result<image::ImageReader<std::io::BufReader<std::fs::File>>, MediaError> {
        image::ImageReader::open(path)
            .map_err(|e| MediaError::io(path, e))?
            .with_guessed_format()
            .map_err(|e| MediaError::io(path, e))
    };
    let (w, h) = open()?.into_dimensions().map_err(|e| cannot(&e))?;
    let pixels = u64::from(w) * u64::from(h);
    if w > MAX_FRAME_SIDE || h > MAX_FRAME_SIDE || pixels > MAX_IMAGE_PIXELS {
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        return Err(MediaError::format(
            path,
            format!(
                "the header says {w}×{h} pixels ({} MB as RGB) in a file of {size} bytes; frames larger than {MAX_FRAME_SIDE} a side or {} Mpixel are not read",
                pixels * 3 / 1_000_000,
                MAX_IMAGE_PIXELS >> 20
            ),
        ));
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_FRAME_SIDE);
    limits.max_image_height = Some(MAX_FRAME_SIDE);
    // Room for the widest pixel type (16-bit RGBA, 8 bytes) of an image of this size.
    limits.max_alloc = Some(pixels * 8 + (1 << 20));
    let mut reader = open()?;
    reader.limits(limits);
    let img = reader.decode().map_err(|e| cannot(&e))?;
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
