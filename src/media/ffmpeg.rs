//! Video through the `ffmpeg` program (Debian's has libx264): frames piped as Y4M, sound
//! through a temporary WAV. Keeps the build free of C libraries.

use super::{parse_y4m, Audio, MediaError, Video};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::OnceLock;
use std::thread::JoinHandle;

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

/// The most bytes of decoded video read through ffmpeg: 4 GiB. The frames of a video are
/// held in memory as RGB (and, while reading, as the Y4M ffmpeg sends), and a compressed file
/// of a few kilobytes can decode to any size, so the file cannot justify what it decodes to;
/// 4 GiB is 45 minutes of 320×240 at 25 fps, or 40 seconds of 1080p. Longer or larger
/// videos: cut or scale them with ffmpeg first.
pub const MAX_DECODED_VIDEO_BYTES: u64 = 4 << 30;
/// The longest sound track read through ffmpeg, in seconds: 12 hours, a little more than the
/// longest face stream (`codec` allows 2^20 frames, 11.6 hours at 25 Hz).
pub const MAX_AUDIO_TRACK_S: u64 = 12 * 3600;

/// Runs ffmpeg with `args` and returns what it writes to its standard output, refusing (and
/// stopping ffmpeg) as soon as that passes `limit` bytes; `what` names the output in that
/// error.
fn run_capture(path: &Path, args: &[&str], limit: u64, what: &str) -> Result<Vec<u8>, MediaError> {
    let failed = |message: String| MediaError::Ffmpeg {
        path: path.display().to_string(),
        message,
    };
    let mut child = Command::new("ffmpeg")
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| failed(e.to_string()))?;
    // Drained beside the pipe, so a talkative ffmpeg never blocks on a full stderr.
    let stderr = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = e.read_to_end(&mut buf);
            buf
        })
    });
    let mut out = Vec::new();
    let read = child
        .stdout
        .take()
        .map(|s| s.take(limit + 1).read_to_end(&mut out));
    if out.len() as u64 > limit {
        let _ = child.kill();
        let _ = child.wait();
        return Err(MediaError::Format {
            path: path.display().to_string(),
            message: format!(
                "decodes to more than {} MB of {what} (the most this reads through ffmpeg)",
                limit / 1_000_000
            ),
        });
    }
    if let Some(Err(e)) = read {
        // Reading failed (memory ran out, say): ffmpeg's broken pipe is not the news.
        let _ = child.kill();
        let _ = child.wait();
        return Err(MediaError::Format {
            path: path.display().to_string(),
            message: format!(
                "reading the {what} ffmpeg decodes after {} MB: {e}",
                out.len() / 1_000_000
            ),
        });
    }
    let status = child.wait().map_err(|e| failed(e.to_string()))?;
    let said = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
    if !status.success() {
        let msg = String::from_utf8_lossy(&said);
        return Err(failed(
            msg.trim()
                .lines()
                .last()
                .unwrap_or("unknown error")
                .to_string(),
        ));
    }
    Ok(out)
}

/// What ffprobe says of the first video stream of `path`: width, height and the number of
/// frames (`nb_frames`, else the stream's or else the file's duration × frame rate), or
/// `None` without ffprobe or when it cannot tell.
fn probe_video(path: &Path) -> Option<(u64, u64, Option<u64>)> {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=width,height,nb_frames,duration,r_frame_rate:format=duration",
            "-of",
            "default=noprint_wrappers=1",
        ])
        .arg(path)
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(k)?.strip_prefix('='))
            .map(str::trim)
    };
    let w = field("width")?.parse().ok()?;
    let h = field("height")?.parse().ok()?;
    let rate = field("r_frame_rate").and_then(|r| {
        let (a, b) = r.split_once('/')?;
        let (a, b): (f64, f64) = (a.parse().ok()?, b.parse().ok()?);
        (a > 0.0 && b > 0.0).then(|| a / b)
    });
    let frames = field("nb_frames")
        .and_then(|n| n.parse::<u64>().ok())
        .or_else(|| {
            // The stream's duration, else the file's (Matroska has only the latter).
            let d: f64 = text
                .lines()
                .filter_map(|l| l.strip_prefix("duration=")?.trim().parse().ok())
                .next()?;
            let n = (d * rate?).ceil();
            (n.is_finite() && n >= 0.0).then_some(n as u64)
        });
    Some((w, h, frames))
}

/// Refuses a video whose ffprobe-reported size or length would decode past the limits, before
/// ffmpeg decodes anything.
fn check_probe(path: &Path) -> Result<(), MediaError> {
    let Some((w, h, frames)) = probe_video(path) else {
        return Ok(());
    };
    let side = u64::from(super::MAX_FRAME_SIDE);
    if w > side || h > side || w * h > super::MAX_IMAGE_PIXELS {
        return Err(MediaError::format(
            path,
            format!(
                "ffprobe says its frames are {w}×{h}; frames larger than {side} a side or {} Mpixel are not read",
                super::MAX_IMAGE_PIXELS >> 20
            ),
        ));
    }
    if let Some(n) = frames {
        let bytes = n.saturating_mul(w * h * 3);
        if bytes > MAX_DECODED_VIDEO_BYTES {
            return Err(MediaError::format(
                path,
                format!(
                    "ffprobe says it has {n} frames of {w}×{h}, {} MB as RGB, more than the {} MB this reads (cut or scale it with ffmpeg first)",
                    bytes / 1_000_000,
                    MAX_DECODED_VIDEO_BYTES / 1_000_000
                ),
            ));
        }
    }
    Ok(())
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
    check_probe(path)?;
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
        MAX_DECODED_VIDEO_BYTES,
        "video",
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
    let probe = match run_capture(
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
        MAX_AUDIO_TRACK_S * u64::from(sample_rate) * 2,
        "sound",
    ) {
        Ok(b) => b,
        // With no audio stream the optional map leaves ffmpeg nothing to write and it exits 1
        // ("Output file #0 does not contain any stream"): that is a video without sound.
        Err(e) => match has_audio_stream(path) {
            Some(false) => return Ok(None),
            _ => return Err(e),
        },
    };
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

/// Whether ffmpeg lists an audio stream in `path` (`Stream #0:1: Audio: …` in what it says
/// about its input); `None` when ffmpeg cannot be run or lists no stream at all (a missing or
/// unreadable file), so that its error stands.
fn has_audio_stream(path: &Path) -> Option<bool> {
    let out = Command::new("ffmpeg")
        .arg("-hide_banner")
        .arg("-i")
        .arg(path)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .output()
        .ok()?;
    let said = String::from_utf8_lossy(&out.stderr);
    let streams: Vec<&str> = said
        .lines()
        .filter(|l| l.trim_start().starts_with("Stream #"))
        .collect();
    if streams.is_empty() {
        return None;
    }
    Some(streams.iter().any(|l| l.contains(": Audio:")))
}

/// The temporary name for `path` (see [`crate::output::temp_path`], which also clears a
/// killed run's leftovers) with `path`'s extension again, so ffmpeg picks the container.
fn temp_with_extension(path: &Path) -> PathBuf {
    let mut t = crate::output::temp_path(path).into_os_string();
    if let Some(ext) = path.extension() {
        t.push(".");
        t.push(ext);
    }
    t.into()
}

/// An ffmpeg process encoding Y4M from its standard input into a temporary file beside the
/// target (`.webm`: VP9 + Opus; otherwise H.264 + AAC), with the sound from a temporary WAV.
/// Dropped without [`finish`](Self::finish), it stops ffmpeg and removes both.
pub(super) struct Encoder {
    child: Child,
    stdin: Option<BufWriter<ChildStdin>>,
    stderr: Option<JoinHandle<Vec<u8>>>,
    tmp: PathBuf,
    wav_tmp: Option<PathBuf>,
}

impl Encoder {
    /// Starts ffmpeg for `path` (the frame rate comes in the Y4M header), muxing `audio` if given.
    pub(super) fn start(path: &Path, audio: Option<&Audio>) -> Result<Self, MediaError> {
        let tmp = temp_with_extension(path);
        let wav_tmp = match audio {
            Some(a) => {
                let w = tmp.with_extension("wav");
                super::write_wav(&w, a)?;
                Some(w)
            }
            None => None,
        };
        let webm = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("webm"));
        let mut args: Vec<String> = ["-y", "-v", "error", "-f", "yuv4mpegpipe"]
            .map(String::from)
            .into();
        args.extend(["-i".into(), "-".into()]);
        if let Some(w) = &wav_tmp {
            args.extend(["-i".into(), w.to_string_lossy().into_owned()]);
        }
        let (video, sound): (&[&str], &[&str]) = if webm {
            (
                &[
                    "-c:v",
                    "libvpx-vp9",
                    "-b:v",
                    "0",
                    "-crf",
                    "30",
                    "-pix_fmt",
                    "yuv420p",
                ],
                &["-c:a", "libopus"],
            )
        } else {
            (
                &[
                    "-c:v",
                    "libx264",
                    "-preset",
                    "veryfast",
                    "-crf",
                    "18",
                    "-pix_fmt",
                    "yuv420p",
                    "-movflags",
                    "+faststart",
                ],
                &["-c:a", "aac", "-b:a", "128k"],
            )
        };
        args.extend(video.iter().map(|s| s.to_string()));
        if wav_tmp.is_some() {
            args.extend(sound.iter().map(|s| s.to_string()));
        }
        args.push(tmp.to_string_lossy().into_owned());
        let spawned = Command::new("ffmpeg")
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn();
        let mut child = match spawned {
            Ok(c) => c,
            Err(e) => {
                if let Some(w) = &wav_tmp {
                    let _ = std::fs::remove_file(w);
                }
                return Err(MediaError::Ffmpeg {
                    path: path.display().to_string(),
                    message: e.to_string(),
                });
            }
        };
        let stdin = child
            .stdin
            .take()
            .map(|s| BufWriter::with_capacity(1 << 20, s));
        // Drained beside the pipe, so a talkative ffmpeg never blocks on a full stderr.
        let stderr = child.stderr.take().map(|mut e| {
            std::thread::spawn(move || {
                let mut buf = Vec::new();
                let _ = e.read_to_end(&mut buf);
                buf
            })
        });
        Ok(Encoder {
            child,
            stdin,
            stderr,
            tmp,
            wav_tmp,
        })
    }

    /// Sends Y4M bytes to ffmpeg; if it has stopped, the error is what ffmpeg said.
    pub(super) fn write(&mut self, bytes: &[u8]) -> Result<(), MediaError> {
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(self.failure("ffmpeg's input is closed".into()));
        };
        if let Err(e) = stdin.write_all(bytes) {
            self.stdin = None;
            let _ = self.child.wait();
            return Err(self.failure(e.to_string()));
        }
        Ok(())
    }

    /// ffmpeg's own words (or `fallback`) as an error about the output file.
    fn failure(&mut self, fallback: String) -> MediaError {
        let said = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .map(|b| String::from_utf8_lossy(&b).trim().to_string())
            .filter(|s| !s.is_empty());
        MediaError::Ffmpeg {
            path: self.tmp.display().to_string(),
            message: said.unwrap_or(fallback),
        }
    }

    /// Ends the input, waits for ffmpeg and renames its output to `path`.
    pub(super) fn finish(mut self, path: &Path) -> Result<(), MediaError> {
        if let Some(mut stdin) = self.stdin.take() {
            stdin.flush().map_err(|e| self.failure(e.to_string()))?;
        }
        let status = self.child.wait().map_err(|e| MediaError::Ffmpeg {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        if !status.success() {
            let mut e = self.failure(format!("exited with {status}"));
            if let MediaError::Ffmpeg { path: p, .. } = &mut e {
                *p = path.display().to_string();
            }
            return Err(e);
        }
        std::fs::rename(&self.tmp, path).map_err(|e| MediaError::io(path, e))
    }
}

impl Drop for Encoder {
    fn drop(&mut self) {
        self.stdin = None;
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        let _ = std::fs::remove_file(&self.tmp);
        if let Some(w) = &self.wav_tmp {
            let _ = std::fs::remove_file(w);
        }
    }
}
