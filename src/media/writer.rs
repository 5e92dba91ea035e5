//! Writing a video frame by frame, so memory does not grow with its length: Y4M appended to a
//! temporary file, ffmpeg fed through a pipe, PNG folders staged in a temporary folder. The
//! target appears only when [`VideoWriter::finish`] succeeds, and a sound track beside it
//! (`.wav`) is in place before the video is renamed in, so a killed run never leaves a new
//! video beside old sound.

use super::{ffmpeg, frame_file_name, write_wav, y4m, Audio, MediaError, VideoKind, Written};
use image::RgbImage;
use rayon::prelude::*;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Where the frames go while the video is being written.
enum Sink {
    /// PNG files in a temporary folder beside the target.
    Folder { tmp: PathBuf },
    /// A temporary `.y4m` beside the target (opened at the first frame).
    Y4m {
        tmp: PathBuf,
        file: Option<BufWriter<File>>,
    },
    /// ffmpeg reading Y4M on its standard input (started at the first frame).
    Ffmpeg(Option<ffmpeg::Encoder>),
}

/// A video being written one frame at a time; see the module documentation. Dropping it
/// without [`finish`](Self::finish) removes everything it wrote.
pub struct VideoWriter<'a> {
    /// The target as asked for.
    path: PathBuf,
    /// The file or folder the frames end up in (the `.y4m` when ffmpeg is missing).
    target: PathBuf,
    fps: f64,
    audio: Option<&'a Audio>,
    sink: Sink,
    size: Option<(u32, u32)>,
    frames: usize,
    buf: Vec<u8>,
    fallback_reason: Option<String>,
}

impl<'a> VideoWriter<'a> {
    /// Starts writing `path` (format by its extension, as [`super::write_video`] chooses it) at
    /// `fps`, with `audio` as its sound track: muxed by ffmpeg, or a `.wav` beside a `.y4m` or
    /// inside a PNG folder.
    pub fn create(path: &Path, fps: f64, audio: Option<&'a Audio>) -> Result<Self, MediaError> {
        Self::with_kind(path, super::video_kind(path), fps, audio)
    }

    /// Starts writing `path` as `kind` whatever its name says (a `.y4m` of another name, a
    /// folder with a dot in its name).
    pub fn with_kind(
        path: &Path,
        kind: VideoKind,
        fps: f64,
        audio: Option<&'a Audio>,
    ) -> Result<Self, MediaError> {
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(MediaError::format(
                path,
                format!("frame rate {fps} is not between 0 and 1000 frames a second"),
            ));
        }
        let (target, sink, fallback_reason) = match kind {
            VideoKind::Folder => (
                path.to_path_buf(),
                Sink::Folder {
                    tmp: crate::output::temp_path(path),
                },
                None,
            ),
            VideoKind::Y4m => (
                path.to_path_buf(),
                Sink::Y4m {
                    tmp: crate::output::temp_path(path),
                    file: None,
                },
                None,
            ),
            VideoKind::Ffmpeg if ffmpeg::ffmpeg_available() => {
                (path.to_path_buf(), Sink::Ffmpeg(None), None)
            }
            VideoKind::Ffmpeg => {
                let y4m = path.with_extension("y4m");
                let why = format!(
                    "{}: ffmpeg is not installed, so wrote a .y4m (+ .wav) pair instead. {}",
                    path.display(),
                    ffmpeg::FFMPEG_HINT
                );
                let tmp = crate::output::temp_path(&y4m);
                (y4m, Sink::Y4m { tmp, file: None }, Some(why))
            }
        };
        if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::output::create_folder(dir).map_err(|e| MediaError::io(dir, e))?;
        }
        Ok(VideoWriter {
            path: path.to_path_buf(),
            target,
            fps,
            audio,
            sink,
            size: None,
            frames: 0,
            buf: Vec::new(),
            fallback_reason,
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Appends one frame; every frame must have the first one's size.
    pub fn push(&mut self, frame: &RgbImage) -> Result<(), MediaError> {
        if crate::output::interrupted() {
            return Err(MediaError::format(&self.path, "interrupted"));
        }
        let (w, h) = frame.dimensions();
        match self.size {
            None if w == 0 || h == 0 => {
                return Err(MediaError::format(
                    &self.path,
                    format!("frame 0 is {w}×{h}: nothing to write"),
                ))
            }
            None => self.size = Some((w, h)),
            Some(s) if s != (w, h) => {
                return Err(MediaError::format(
                    &self.path,
                    format!(
                        "frame {} is {w}×{h}, but frame 0 is {}×{}",
                        self.frames, s.0, s.1
                    ),
                ))
            }
            Some(_) => {}
        }
        let k = self.frames;
        match &mut self.sink {
            Sink::Folder { tmp } => {
                if k == 0 {
                    crate::output::create_folder(&*tmp).map_err(|e| MediaError::io(tmp, e))?;
                }
                let p = tmp.join(frame_file_name(k));
                frame
                    .save(&p)
                    .map_err(|e| MediaError::format(&p, e.to_string()))?;
            }
            Sink::Y4m { tmp, file } => {
                if file.is_none() {
                    let f = File::create(&*tmp).map_err(|e| MediaError::io(tmp, e))?;
                    let mut f = BufWriter::with_capacity(1 << 20, f);
                    f.write_all(y4m::y4m_header(w, h, self.fps).as_bytes())
                        .map_err(|e| MediaError::io(tmp, e))?;
                    *file = Some(f);
                }
                y4m::y4m_frame(frame, &mut self.buf);
                let f = file.as_mut().expect("opened above");
                f.write_all(&self.buf).map_err(|e| MediaError::io(tmp, e))?;
            }
            Sink::Ffmpeg(enc) => {
                if enc.is_none() {
                    let mut e = ffmpeg::Encoder::start(&self.path, self.audio)?;
                    e.write(y4m::y4m_header(w, h, self.fps).as_bytes())?;
                    *enc = Some(e);
                }
                y4m::y4m_frame(frame, &mut self.buf);
                enc.as_mut().expect("started above").write(&self.buf)?;
            }
        }
        self.frames += 1;
        Ok(())
    }

    /// Writes every frame of `frames`, then [`finish`](Self::finish)es.
    pub fn write_all(mut self, frames: &[RgbImage]) -> Result<Written, MediaError> {
        for f in frames {
            self.push(f)?;
        }
        self.finish()
    }

    /// Closes the video and moves it (and its sound) into place. A video of no frames is an
    /// error, and leaves nothing behind; on any error, dropping `self` removes what was
    /// staged.
    pub fn finish(mut self) -> Result<Written, MediaError> {
        if self.frames == 0 {
            return Err(MediaError::format(&self.path, "no frames to write"));
        }
        let wav_path = match (&self.sink, self.audio) {
            (Sink::Ffmpeg(_), _) | (_, None) => None,
            (Sink::Folder { .. }, Some(_)) => Some(self.target.join("audio.wav")),
            (Sink::Y4m { .. }, Some(_)) => Some(self.target.with_extension("wav")),
        };
        let wav = wav_path.clone().zip(self.audio);
        match &mut self.sink {
            Sink::Folder { tmp } => move_frames_in(&self.target, tmp, self.frames, wav)?,
            Sink::Y4m { tmp, file } => {
                let f = file.take().expect("a frame was written");
                let f = f
                    .into_inner()
                    .map_err(|e| MediaError::io(tmp, e.into_error()))?;
                f.sync_all().map_err(|e| MediaError::io(tmp, e))?;
                if let Some((p, a)) = wav {
                    write_wav(&p, a)?;
                }
                std::fs::rename(&*tmp, &self.target)
                    .map_err(|e| MediaError::io(&self.target, e))?;
            }
            Sink::Ffmpeg(enc) => enc
                .take()
                .expect("a frame was written")
                .finish(&self.path)?,
        }
        Ok(Written {
            paths: std::iter::once(self.target.clone())
                .chain(wav_path)
                .collect(),
            fallback_reason: self.fallback_reason.take(),
        })
    }
}

/// Moves `n` frames staged in `tmp` into the folder `dir`, after its sound, removing an
/// earlier run's frames.
fn move_frames_in(
    dir: &Path,
    tmp: &Path,
    n: usize,
    wav: Option<(PathBuf, &Audio)>,
) -> Result<(), MediaError> {
    crate::output::create_folder(dir).map_err(|e| MediaError::io(dir, e))?;
    if let Some((p, a)) = wav {
        write_wav(&p, a)?;
    }
    for e in std::fs::read_dir(dir)
        .map_err(|e| MediaError::io(dir, e))?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("frame_") && name.ends_with(".png") {
            std::fs::remove_file(e.path()).map_err(|err| MediaError::io(&e.path(), err))?;
        }
    }
    for k in 0..n {
        let name = frame_file_name(k);
        std::fs::rename(tmp.join(&name), dir.join(&name))
            .map_err(|e| MediaError::io(&dir.join(&name), e))?;
    }
    Ok(())
}

/// Removes whatever is still staged: everything after a failure, the empty staging folder
/// (or nothing) after success.
impl Drop for VideoWriter<'_> {
    fn drop(&mut self) {
        match &mut self.sink {
            Sink::Folder { tmp } => {
                let _ = std::fs::remove_dir_all(&*tmp);
            }
            Sink::Y4m { tmp, file } => {
                file.take();
                let _ = std::fs::remove_file(&*tmp);
            }
            // An unfinished encoder cleans up after itself when dropped.
            Sink::Ffmpeg(_) => {}
        }
    }
}

/// Writes `n` frames made by `render(k)` to `path` (as [`VideoWriter`]): rendered in parallel
/// chunks, the next chunk rendered while the last is written, so memory holds two chunks
/// however long the video is.
pub fn write_rendered<F>(
    path: &Path,
    n: usize,
    fps: f64,
    audio: Option<&Audio>,
    render: F,
) -> Result<Written, MediaError>
where
    F: Fn(usize) -> RgbImage + Sync,
{
    let mut w = VideoWriter::create(path, fps, audio)?;
    let chunk = 8 * rayon::current_num_threads().max(1);
    let render_chunk = |start: usize| -> Vec<RgbImage> {
        (start..(start + chunk).min(n))
            .into_par_iter()
            .map(&render)
            .collect()
    };
    let mut ready = render_chunk(0);
    let mut start = 0;
    while start < n {
        let next = start + chunk;
        let (wrote, upcoming) = rayon::join(
            || ready.iter().try_for_each(|f| w.push(f)),
            || (next < n).then(|| render_chunk(next)),
        );
        wrote?;
        ready = upcoming.unwrap_or_default();
        start = next;
    }
    w.finish()
}
