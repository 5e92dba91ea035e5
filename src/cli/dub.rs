//! `mouthpiece dub MODEL VIDEO AUDIO (--text "…" | --transcript FILE | --align FILE) -o OUT`:
//! the footage with its lower face re-animated to new speech (`mouthpiece::animate::dub`):
//! the footage is tracked with the model (or read with `--landmarks`), the audio aligned to
//! its words, the mouth's trajectory generated from the phone models, and the face
//! composited onto the footage's own frames inside a feathered lower-face mask.

use super::fit::{read_frames, FitFlags};
use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::animate::dub::{DubOptions, Dubber, DEFAULT_FEATHER};
use mouthpiece::animate::{Generator, TalkingHead};
use mouthpiece::fit::init::read_pts_folder;
use mouthpiece::fit::track::track;
use mouthpiece::fit::Fitter;
use mouthpiece::model::params::{resample, write_csv};
use mouthpiece::{FrameParams, Params};
use rayon::prelude::*;
use std::path::PathBuf;

/// What the footage does when its length and the audio's differ (the dub always lasts as
/// long as the audio).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum FootageFit {
    /// Play the footage again from its start (and cut it at the audio's end).
    Loop,
    /// Play it forwards, then backwards, and so on: no jump where it restarts.
    Bounce,
    /// Hold its last frame.
    Hold,
    /// Cut the footage at the audio's end (footage longer than the audio only).
    Trim,
}

#[derive(Args, Debug)]
pub struct DubArgs {
    /// The talker's model file (appearance and phone models), trained on footage like VIDEO.
    pub model: PathBuf,
    /// The footage to dub: a video file, a `.y4m` or a folder of frames, at the model's size.
    pub video: PathBuf,
    /// The new speech (WAV, or with ffmpeg any audio or video file): the dub's sound track.
    pub audio: PathBuf,
    /// How AUDIO's phones are known: `--align FILE`, or `--text`/`--transcript` aligned here.
    #[command(flatten)]
    pub speech: super::animate::SpeechFlags,
    /// Output: `.mp4`/`.webm`/`.mkv`/`.mov`/`.avi` (through ffmpeg), `.y4m`, or a folder of PNGs.
    #[arg(short, long)]
    pub output: PathBuf,
    /// When the footage and the audio differ in length by more than a frame: loop, bounce or
    /// hold the footage, or trim it. Without it a difference is an error.
    #[arg(long, value_enum)]
    pub footage: Option<FootageFit>,
    /// The footage's landmarks (a folder of `.pts`, one a frame in name order) instead of
    /// tracking it.
    #[arg(long, conflicts_with_all = ["init", "bbox"])]
    pub landmarks: Option<PathBuf>,
    #[command(flatten)]
    pub start: super::fit::StartFlags,
    /// Frame rate of a folder of frames (default: its corpus.json's, else 25).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Width of the lower-face mask's feathered edge, as a fraction of the face width.
    #[arg(long, default_value_t = DEFAULT_FEATHER, allow_negative_numbers = true)]
    pub feather: f64,
    /// Do not correct the face's colour to each frame's light.
    #[arg(long)]
    pub no_colour_match: bool,
    /// Trajectory generator for the mouth: mlpg, steps or spline.
    #[arg(long, default_value = "mlpg")]
    pub generator: String,
    /// Also write the dubbed per-frame (pose, c) as CSV.
    #[arg(long)]
    pub params: Option<PathBuf>,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Print one JSON object (`frames`, `footage_frames`, `flagged_frames`, `outputs`, …).
    #[arg(long)]
    pub json: bool,
}

/// Which footage frame each of `n_out` dubbed frames shows, for footage of `n_in` frames.
pub fn footage_index(k: usize, n_in: usize, fit: Option<FootageFit>) -> usize {
    let last = n_in.saturating_sub(1);
    match fit {
        Some(FootageFit::Loop) => k % n_in.max(1),
        Some(FootageFit::Bounce) if n_in >= 2 => {
            let p = k % (2 * n_in - 2);
            if p < n_in {
                p
            } else {
                2 * n_in - 2 - p
            }
        }
        _ => k.min(last),
    }
}

/// Checks that `fit` covers the footage and audio lengths (a frame either way needs nothing).
fn check_lengths(a: &DubArgs, n_in: usize, n_out: usize, fps: f64) -> Result<()> {
    let (audio_s, footage_s) = (n_out as f64 / fps, n_in as f64 / fps);
    let names = format!(
        "{} lasts {audio_s:.2} s and the footage {} {footage_s:.2} s",
        a.audio.display(),
        a.video.display()
    );
    if n_out > n_in + 1 {
        match a.footage {
            None => bail!(
                "{names}: say how to lengthen the footage with --footage loop, bounce or hold; nothing written"
            ),
            Some(FootageFit::Trim) => bail!(
                "{names}: --footage trim cannot lengthen the footage; use loop, bounce or hold; nothing written"
            ),
            _ => {}
        }
    }
    if n_in > n_out + 1 && a.footage.is_none() {
        bail!(
            "{names}: give --footage trim to cut the footage at the audio's end; nothing written"
        );
    }
    Ok(())
}

pub fn run(a: DubArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let generator: Generator = a.generator.parse()?;
    let head = TalkingHead::load(&a.model)?;
    let model = &head.model;
    let dubber = Dubber::new(
        model,
        DubOptions {
            feather: a.feather,
            colour_match: !a.no_colour_match,
        },
    )
    .context("--feather")?;
    let audio = mouthpiece::speech::audio::read_speech(&a.audio)
        .with_context(|| format!("reading {}", a.audio.display()))?;
    let video = read_frames(&a.video, a.fps)?;
    let fps = video.fps;
    let (w, h) = (model.width(), model.height());
    if let Some(f) = video.frames.iter().find(|f| f.dimensions() != (w, h)) {
        bail!(
            "{}: {}x{} frames, but the model {} renders {w}x{h} (dub footage of the talker the model was trained on, at its size)",
            a.video.display(),
            f.width(),
            f.height(),
            a.model.display()
        );
    }
    let n_in = video.frames.len();
    let n_out = (audio.duration_s() * fps).round() as usize;
    if n_out == 0 {
        bail!(
            "{}: {:.4} s of audio is no frame at {fps} fps; nothing written",
            a.audio.display(),
            audio.duration_s()
        );
    }
    check_lengths(&a, n_in, n_out, fps)?;
    let (alignment, align_name, confidence) = a.speech.alignment(&a.model, &audio, &a.audio)?;
    // The alignment must be the new audio's: not past its end, nor far short of it.
    super::animate::check_alignment_fits_audio(
        &alignment,
        &align_name,
        &a.audio,
        audio.duration_s(),
        fps,
    )?;
    // The footage frames the dub shows, tracked once each.
    let used = n_out.min(n_in);
    let frames = &video.frames[..used];
    let (tracked_shapes, flagged, ms_per_fit) = match &a.landmarks {
        Some(dir) => {
            let pts = read_pts_folder(dir)?;
            if pts.len() != n_in {
                bail!(
                    "{}: {} landmark files for the {n_in} frames of {} (one .pts a frame, in name order)",
                    dir.display(),
                    pts.len(),
                    a.video.display()
                );
            }
            (
                pts.into_iter()
                    .take(used)
                    .map(|(_, s)| s)
                    .collect::<Vec<_>>(),
                Vec::new(),
                0.0,
            )
        }
        None => {
            let start_at = a.start.start()?;
            let fitter = Fitter::new(model, a.flags.options()?)?;
            let bar = super::Progress::new("tracking", used, a.json);
            let t0 = std::time::Instant::now();
            let fits = track(&fitter, frames, &start_at, &|d, n| bar.set(d, n))
                .with_context(|| format!("tracking {}", a.video.display()))?;
            bar.finish();
            let ms = 1000.0 * t0.elapsed().as_secs_f64() / used as f64;
            let flagged = mouthpiece::fit::track::flagged_frames(&fits, fitter.options());
            (fits.into_iter().map(|r| r.shape).collect(), flagged, ms)
        }
    };
    if !flagged.is_empty() {
        super::progress::warning(&format!(
            "{}: {} of {used} frames fit badly (frames {}); their mouths may sit off the face",
            a.video.display(),
            flagged.len(),
            list_frames(&flagged)
        ));
    }
    let tracked = model
        .project_sequence("footage", frames, &tracked_shapes)
        .with_context(|| format!("projecting {}", a.video.display()))?
        .frames;
    // The mouth's trajectory at the model's rate, then at the footage's.
    let model_fps = head.fps();
    let n_model = (audio.duration_s() * model_fps).round().max(1.0) as usize;
    let speech = head.frames_for_alignment(&alignment, n_model, generator)?;
    let speech = resample(&speech, model_fps, fps);
    let dubbed: Vec<FrameParams> = (0..n_out)
        .into_par_iter()
        .map(|k| {
            let src = footage_index(k, used, a.footage);
            let c = &speech[k.min(speech.len() - 1)].c;
            dubber.params(&tracked[src], c)
        })
        .collect();
    // The parameters first: a bad --params path fails before the render, not after it.
    let mut params_written = None;
    if let Some(p) = &a.params {
        write_csv(
            p,
            &[Params {
                sentence: a
                    .video
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "dub".into()),
                frames: dubbed.clone(),
            }],
        )
        .with_context(|| format!("writing {}", p.display()))?;
        params_written = Some(p.clone());
    }
    let written = mouthpiece::media::write_rendered(&a.output, n_out, fps, Some(&audio), |k| {
        let src = footage_index(k, used, a.footage);
        // Sizes were checked above, so drawing cannot fail; the footage frame stands in if it did.
        dubber
            .frame(&frames[src], &tracked[src], &dubbed[k])
            .map(|d| d.image)
            .unwrap_or_else(|_| frames[src].clone())
    })
    .with_context(|| format!("writing {}", a.output.display()))?;
    if let Some(why) = &written.fallback_reason {
        super::progress::note(&why.to_string());
    }
    let mut outputs = written.paths;
    outputs.extend(params_written);
    let elapsed_s = start.elapsed().as_secs_f64();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "frames": n_out,
                "fps": fps,
                "audio_s": audio.duration_s(),
                "footage_frames": n_in,
                "footage_frames_used": used,
                "footage": a.footage.map(|f| format!("{f:?}").to_lowercase()),
                "tracked": a.landmarks.is_none(),
                "flagged_frames": flagged,
                "ms_per_fit": ms_per_fit,
                "phones": alignment.segments.len(),
                "alignment_confidence": confidence,
                "outputs": super::path_strings(&outputs),
                "elapsed_s": elapsed_s,
            })
        );
    } else if !super::progress::is_json() {
        eprintln!(
            "{n_out} frames ({:.2} s) from {used} footage frames and {} phones in {elapsed_s:.2} s -> {}",
            n_out as f64 / fps,
            alignment.segments.len(),
            super::path_strings(&outputs).join(", ")
        );
    }
    Ok(())
}

/// `3, 7–9, 12` (0-based frame numbers).
fn list_frames(frames: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let mut j = i;
        while j + 1 < frames.len() && frames[j + 1] == frames[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            frames[i].to_string()
        } else {
            format!("{}–{}", frames[i], frames[j])
        });
        i = j + 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footage_plays_looped_bounced_or_held() {
        let idx = |f| (0..8).map(|k| footage_index(k, 3, f)).collect::<Vec<_>>();
        assert_eq!(idx(Some(FootageFit::Loop)), [0, 1, 2, 0, 1, 2, 0, 1]);
        assert_eq!(idx(Some(FootageFit::Bounce)), [0, 1, 2, 1, 0, 1, 2, 1]);
        assert_eq!(idx(Some(FootageFit::Hold)), [0, 1, 2, 2, 2, 2, 2, 2]);
        assert_eq!(footage_index(5, 1, Some(FootageFit::Bounce)), 0);
        assert_eq!(list_frames(&[3, 7, 8, 9, 12]), "3, 7–9, 12");
    }
}
