//! Media in and out: PNG/JPEG frame folders, Y4M, WAV (hound), and anything else through the
//! `ffmpeg` program when it is installed. The output path's extension decides the format.

mod espeak;
mod ffmpeg;
mod frames;
mod wav;
mod writer;
mod y4m;

pub use espeak::{espeak_available, espeak_say, ESPEAK_HINT};
pub use ffmpeg::{
    ffmpeg_available, read_audio_track, FFMPEG_HINT, MAX_AUDIO_TRACK_S, MAX_DECODED_VIDEO_BYTES,
};
pub use frames::{
    frame_file_name, list_files, list_images, read_frame_folder, read_image, write_frame_folder,
    write_png, IMAGE_EXTENSIONS, MAX_FRAME_SIDE, MAX_IMAGE_PIXELS,
};
pub use wav::{parse_wav, read_wav, write_wav};
pub use writer::{write_rendered, VideoWriter};
pub use y4m::{parse_y4m, read_y4m, write_y4m, y4m_bytes, Y4mStream};

use image::RgbImage;
use std::path::{Path, PathBuf};

/// Relative difference below which two frame rates are the same rate: a probe's exact
/// 30000/1001 (29.97002997…) and the 29.97 written in a manifest differ by 1e-6, and drift
/// apart by under 4 ms an hour; the closest two rates in use, 24 and 23.976, are 0.1% apart.
pub const FRAME_RATE_TOLERANCE: f64 = 1e-5;

/// Whether `a` and `b` frames per second are the same rate (see [`FRAME_RATE_TOLERANCE`]).
pub fn same_frame_rate(a: f64, b: f64) -> bool {
    (a - b).abs() <= FRAME_RATE_TOLERANCE * a.abs().max(b.abs())
}

/// A frame rate as people write it: `25`, `29.97` (for 30000/1001), `12.5`; at most three
/// decimals, trailing zeros dropped.
pub fn format_frame_rate(fps: f64) -> String {
    format_decimal(fps, 3)
}

/// `v` with at most `decimals` decimals, trailing zeros (and a bare point) dropped, and no
/// `-0`: `0.2`, `600.0004`, `25`. For numbers in messages and on plot axes.
pub fn format_decimal(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// Mono audio samples in [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    /// Samples per second.
    pub sample_rate: u32,
    /// The samples.
    pub samples: Vec<f32>,
}

impl Audio {
    /// Length in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / self.sample_rate.max(1) as f64
    }
}

/// Frames with their rate.
#[derive(Clone, Debug)]
pub struct Video {
    /// The frames, in order.
    pub frames: Vec<RgbImage>,
    /// Frames per second.
    pub fps: f64,
}

/// Errors of media I/O; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum MediaError {
    /// The file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// The file is not in the format its name says, or is damaged.
    #[error("{path}: {message}")]
    Format {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// A WAV file in an encoding the built-in reader does not decode (µ-law, ADPCM, 64-bit
    /// samples, …), or not a WAV file at all: ffmpeg may read it.
    #[error("{path}: {message}")]
    UnsupportedWav {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// Reading or writing this file needs the `ffmpeg` program, which is not installed.
    #[error("{path}: {message}\n{hint}", hint = FFMPEG_HINT)]
    NeedsFfmpeg {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
    /// The `ffmpeg` program failed.
    #[error("{path}: ffmpeg failed: {message}")]
    Ffmpeg {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is wrong, in words.
        message: String,
    },
}

impl MediaError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        MediaError::Io {
            path: path.display().to_string(),
            source,
        }
    }
    pub(crate) fn format(path: &Path, message: impl Into<String>) -> Self {
        MediaError::Format {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}

/// The kinds of video container by path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VideoKind {
    /// A folder of numbered PNG files.
    Folder,
    /// A `.y4m` file (YUV4MPEG2).
    Y4m,
    /// Anything ffmpeg writes or reads (`.mp4`, `.webm`, `.mkv`, `.avi`, `.mov`, …).
    Ffmpeg,
}

/// The extensions (any case) that name a video file ffmpeg writes: H.264 + AAC, or for `.webm`
/// VP9 + Opus. With `.y4m`, the only names [`video_kind`] takes for a file that does not exist.
pub const VIDEO_EXTENSIONS: [&str; 8] = ["mp4", "m4v", "mov", "mkv", "avi", "webm", "ts", "flv"];

/// What kind of video `path` names: an existing directory is a folder and an existing file is
/// a `.y4m` or a file for ffmpeg (which reads it whatever its name); a path that does not
/// exist yet (an output) is a `.y4m` or a file for ffmpeg only by one of the
/// [`VIDEO_EXTENSIONS`], and otherwise a folder of frames: `dec_rd0.6` or `take.2` is a
/// folder, not a video with the extension `.6`.
pub fn video_kind(path: &Path) -> VideoKind {
    let s = path.to_string_lossy();
    if path.is_dir() || s.ends_with('/') {
        return VideoKind::Folder;
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("y4m") => VideoKind::Y4m,
        _ if path.is_file() => VideoKind::Ffmpeg,
        Some(e) if VIDEO_EXTENSIONS.contains(&e) => VideoKind::Ffmpeg,
        _ => VideoKind::Folder,
    }
}

/// Reads a video: a folder of PNG/JPEG frames (name order; `default_fps` as its rate), a `.y4m`,
/// or any file ffmpeg reads.
pub fn read_video(path: &Path, default_fps: f64) -> Result<Video, MediaError> {
    match video_kind(path) {
        VideoKind::Folder => Ok(Video {
            frames: read_frame_folder(path)?,
            fps: default_fps,
        }),
        VideoKind::Y4m => read_y4m(path),
        VideoKind::Ffmpeg => ffmpeg::read_with_ffmpeg(path),
    }
}

/// What `write_video` produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// Files or folders written.
    pub paths: Vec<PathBuf>,
    /// Set when ffmpeg was needed but missing and a `.y4m` (+ `.wav`) pair was written instead.
    pub fallback_reason: Option<String>,
}

/// Writes frames (and optionally a sound track) to `path`, the format chosen by its extension.
/// A PNG folder or a `.y4m` gets the audio as a `.wav` beside it; `.mp4`/`.webm` get it muxed by
/// ffmpeg. Without ffmpeg, a `.mp4` request writes `NAME.y4m` + `NAME.wav` and says so. For
/// long videos, [`write_rendered`] or [`VideoWriter`] write frames as they are made.
pub fn write_video(
    path: &Path,
    frames: &[RgbImage],
    fps: f64,
    audio: Option<&Audio>,
) -> Result<Written, MediaError> {
    VideoWriter::create(path, fps, audio)?.write_all(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ntsc_rates_written_two_ways_are_one_rate_and_print_as_people_write_them() {
        assert!(same_frame_rate(30000.0 / 1001.0, 29.97));
        assert!(same_frame_rate(25.0, 25.0));
        assert!(!same_frame_rate(29.97, 30.0));
        assert!(!same_frame_rate(24.0, 23.976));
        assert_eq!(format_frame_rate(30000.0 / 1001.0), "29.97");
        assert_eq!(format_frame_rate(25.0), "25");
        assert_eq!(format_frame_rate(12.5), "12.5");
        assert_eq!(format_frame_rate(23.976), "23.976");
    }
}
