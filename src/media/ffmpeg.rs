//! Video through the `ffmpeg` program (Debian's has libx264): frames piped as Y4M, sound
//! through a temporary WAV. Keeps the build free of C libraries.

use super::{parse_y4m, Audio, MediaError, Video};
use image::RgbImage;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// How to get ffmpeg, for error messages.
pub const FFMPEG_HINT: &str = "This needs the ffmpeg program: install it (Debian/Ubuntu: `apt-get install ffmpeg`, macOS: `brew install ffmpeg`), or write a .y4m or a PNG folder instead.";

/// Whether `ffmpeg` runs on this machine (checked once).
pub fn ffmpeg_available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        Command::new("ffmpeg")
            .arg("-version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

fn run_capture(path: &Path, args: &[&str]) -> Result<Vec<u8>, MediaError> {
    let out = Command::new("ffmpeg")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| MediaError::Ffmpeg {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    if !out.status.success() {
        let msg = String::from_utf8_lossy(&out.stderr);
        return Err(MediaError::Ffmpeg {
            path: path.display().to_string(),
            message: msg
                .trim()
                .lines()
                .last()
                .unwrap_or("unknown error")
                .to_string(),
        });
    }
    Ok(out.stdout)
}

/// Decodes any video ffmpeg reads into RGB frames at the file's own frame rate.
pub(super) fn read_with_ffmpeg(path: &Path) -> Result<Video, MediaError> {
    if !path.exists() {
        return Err(MediaError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    if !ffmpeg_available() {
        return Err(MediaError::NeedsFfmpeg {
            path: path.display().to_string(),
            message: "cannot read this video format without ffmpeg".into(),
        });
    }
    let p = path.to_string_lossy();
    let bytes = run_capture(
        path,
        &[
            "-v",
            "error",
            "-i",
            &p,
            "-f",
            "yuv4mpegpipe",
            "-pix_fmt",
            "yuv444p",
            "-strict",
            "-1",
            "-",
        ],
    )?;
    parse_y4m(&bytes, &p)
}

/// The sound track of a video file as mono audio at `sample_rate`, or `None` if it has none.
pub fn read_audio_track(path: &Path, sample_rate: u32) -> Result<Option<Audio>, MediaError> {
    if !ffmpeg_available() {
        return Err(MediaError::NeedsFfmpeg {
            path: path.display().to_string(),
            message: "cannot read a sound track without ffmpeg".into(),
        });
    }
    let p = path.to_string_lossy();
    let probe = run_capture(
        path,
        &[
            "-v",
            "error",
            "-i",
            &p,
            "-map",
            "0:a:0?",
            "-ac",
            "1",
            "-ar",
            &sample_rate.to_string(),
            "-f",
            "s16le",
            "-",
        ],
    )?;
    if probe.is_empty() {
        return Ok(None);
    }
    let samples = probe
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]) as f32 / 32768.0)
        .collect();
    Ok(Some(Audio {
        sample_rate,
        samples,
    }))
}

fn temp_with_extension(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{stem}.part{}.{ext}", std::process::id()))
}

/// Encodes frames (and audio) to `path` with ffmpeg, choosing codecs by the extension
/// (`.webm`: VP9 + Opus; otherwise H.264 + AAC). Written to a temporary name, then renamed.
pub(super) fn write_with_ffmpeg(
    path: &Path,
    frames: &[RgbImage],
    fps: f64,
    audio: Option<&Audio>,
) -> Result<(), MediaError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| MediaError::io(dir, e))?;
    }
    let tmp = temp_with_extension(path);
    let wav_tmp = tmp.with_extension("wav");
    let webm = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("webm"));
    let result = (|| {
        let mut args: Vec<String> = vec![
            "-y".into(),
            "-v".into(),
            "error".into(),
            "-f".into(),
            "yuv4mpegpipe".into(),
            "-i".into(),
            "-".into(),
        ];
        if let Some(a) = audio {
            super::write_wav(&wav_tmp, a)?;
            args.extend(["-i".into(), wav_tmp.to_string_lossy().into_owned()]);
        }
        if webm {
            args.extend(
                [
                    "-c:v",
                    "libvpx-vp9",
                    "-b:v",
                    "0",
                    "-crf",
                    "30",
                    "-pix_fmt",
                    "yuv420p",
                ]
                .map(String::from),
            );
            if audio.is_some() {
                args.extend(["-c:a", "libopus"].map(String::from));
            }
        } else {
            args.extend(
                [
                    "-c:v",
                    "libx264",
                    "-crf",
                    "18",
                    "-pix_fmt",
                    "yuv420p",
                    "-movflags",
                    "+faststart",
                ]
                .map(String::from),
            );
            if audio.is_some() {
                args.extend(["-c:a", "aac", "-b:a", "128k"].map(String::from));
            }
        }
        args.push(tmp.to_string_lossy().into_owned());
        let mut child = Command::new("ffmpeg")
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| MediaError::Ffmpeg {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        let data = super::y4m_bytes(frames, fps);
        let mut stdin = child.stdin.take().expect("stdin is piped");
        let writer = std::thread::spawn(move || stdin.write_all(&data));
        let out = child.wait_with_output().map_err(|e| MediaError::Ffmpeg {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let wrote = writer.join().map_err(|_| MediaError::Ffmpeg {
            path: path.display().to_string(),
            message: "writer thread panicked".into(),
        })?;
        if !out.status.success() {
            let msg = String::from_utf8_lossy(&out.stderr);
            return Err(MediaError::Ffmpeg {
                path: path.display().to_string(),
                message: msg.trim().to_string(),
            });
        }
        wrote.map_err(|e| MediaError::io(path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| MediaError::io(path, e))
    })();
    let _ = std::fs::remove_file(&wav_tmp);
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
