//! Tracking a video: the first frame from a given start (a shape, a box or the automatic
//! search), every later frame from the previous good fit; frames failing the fit's quality
//! test are flagged. [`write_corpus`] stores the result as a one-sentence corpus `train` reads.

use super::init::{self, BBox};
use super::{FitError, FitResult, Fitter};
use crate::corpus::manifest::{Manifest, ManifestSentence};
use crate::geometry::Shape;
use crate::media::{write_frame_folder, write_wav, Audio};
use crate::output::{write_atomic, write_bytes_atomic};
use crate::phonetics::{htk::to_lab_string, Alignment};
use image::RgbImage;
use std::io::Write;
use std::path::Path;

/// Where the first frame's fit starts.
#[derive(Clone, Debug)]
pub enum Start {
    /// Landmarks (a user's `.pts`, or the truth).
    Shape(Shape),
    /// Landmarks for every frame (a user's `.pts` a frame): each frame starts from its own.
    PerFrame(Vec<Shape>),
    /// The mean shape placed in a box.
    BBox(BBox),
    /// The automatic face search.
    Search,
}

/// The first frame's starting shape for `start`, checking it against the image.
pub(crate) fn start_shape(
    fitter: &Fitter,
    image: &RgbImage,
    start: &Start,
) -> Result<Shape, FitError> {
    match start {
        Start::Shape(s) => {
            super::check_points(s, "starting shape")?;
            Ok(s.clone())
        }
        Start::PerFrame(shapes) => {
            let s = shapes
                .first()
                .ok_or_else(|| FitError::Invalid("no starting shapes".into()))?;
            super::check_points(s, "starting shape")?;
            Ok(s.clone())
        }
        Start::BBox(b) => {
            b.check_inside(image.width(), image.height())?;
            Ok(init::shape_in_box(fitter, b))
        }
        Start::Search => init::search(fitter, image),
    }
}

/// Fits every frame in order; `progress(done, total)` after each. A frame starts from the
/// last fit that passed its quality test (the first frame from `start`), or with
/// [`Start::PerFrame`] from its own shape. A failed fit's error names its frame
/// ([`FitError::Frame`]).
pub fn track(
    fitter: &Fitter,
    frames: &[RgbImage],
    start: &Start,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<FitResult>, FitError> {
    let Some(first) = frames.first() else {
        return Err(FitError::Invalid("the video has no frames".into()));
    };
    let per_frame = match start {
        Start::PerFrame(shapes) if shapes.len() != frames.len() => {
            return Err(FitError::Invalid(format!(
                "{} starting shapes for {} frames (expected one a frame)",
                shapes.len(),
                frames.len()
            )))
        }
        Start::PerFrame(shapes) => Some(shapes),
        _ => None,
    };
    let mut from = start_shape(fitter, first, start)?;
    let mut out = Vec::with_capacity(frames.len());
    for (k, img) in frames.iter().enumerate() {
        if let Some(shapes) = per_frame {
            from = shapes[k].clone();
        }
        let r = fitter.fit(img, &from).map_err(|e| FitError::Frame {
            frame: k,
            source: Box::new(e),
        })?;
        if r.ok(fitter.options()) {
            from = r.shape.clone();
        }
        out.push(r);
        progress(k + 1, frames.len());
    }
    Ok(out)
}

/// What goes into a one-sentence corpus written by `track` or `bootstrap`.
pub struct CorpusOut<'a> {
    /// The sentence's id.
    pub id: &'a str,
    /// The frames.
    pub frames: &'a [RgbImage],
    /// Landmarks of every frame.
    pub shapes: &'a [Shape],
    /// Frames per second.
    pub fps: f64,
    /// Frames (0-based) that failed the fit's quality test.
    pub flagged: Vec<usize>,
    /// The phones with their times, when known.
    pub alignment: Option<&'a Alignment>,
    /// The recording, when known.
    pub audio: Option<&'a Audio>,
    /// What is said in the sentence.
    pub text: Option<&'a str>,
}

/// Checks that [`write_corpus`] may write into `dir`: `Ok(true)` when it is absent or empty,
/// `Ok(false)` when it is not but `force` is given, else an error naming it (call it before
/// a long tracking run, not only after).
pub fn check_corpus_folder(dir: &Path, force: bool) -> Result<bool, FitError> {
    if !dir.exists() {
        return Ok(true);
    }
    let empty = std::fs::read_dir(dir)
        .map_err(|source| FitError::Io {
            path: dir.display().to_string(),
            source,
        })?
        .next()
        .is_none();
    if !empty && !force {
        return Err(FitError::Input {
            path: dir.display().to_string(),
            message: "the folder is not empty (a corpus there would lose its other sentences); choose a new folder, or pass --force to replace its corpus.json".into(),
        });
    }
    Ok(empty)
}

/// Writes `corpus.json`, `frames/<id>/`, `landmarks/<id>/`, and `labels/<id>.lab` and
/// `audio/<id>.wav` when given, into `dir` (each file atomically, the manifest last).
///
/// `dir` must be absent or empty: a new one-sentence corpus written into an existing corpus
/// would hide its other sentences and mix old frames with new. With `force` it is written
/// anyway, replacing `corpus.json` and this sentence's frame and landmark folders.
pub fn write_corpus(dir: &Path, c: &CorpusOut, force: bool) -> Result<(), FitError> {
    let io = |p: &Path| {
        let path = p.display().to_string();
        move |source| FitError::Io { path, source }
    };
    crate::output::check_safe_name(c.id).map_err(|e| FitError::Input {
        path: dir.display().to_string(),
        message: format!("sentence id: {e}"),
    })?;
    if !check_corpus_folder(dir, force)? {
        for sub in ["frames", "landmarks"] {
            let old = dir.join(sub).join(c.id);
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(io(&old))?;
            }
        }
    }
    if c.frames.len() != c.shapes.len() || c.frames.is_empty() {
        return Err(FitError::Invalid(format!(
            "corpus needs one shape a frame, got {} frames and {} shapes",
            c.frames.len(),
            c.shapes.len()
        )));
    }
    let (w, h) = c.frames[0].dimensions();
    write_frame_folder(&dir.join("frames").join(c.id), c.frames)?;
    let lm = dir.join("landmarks").join(c.id);
    std::fs::create_dir_all(&lm).map_err(io(&lm))?;
    for (k, s) in c.shapes.iter().enumerate() {
        let p = lm.join(format!("{k:06}.pts"));
        crate::geometry::pts::write_pts(&p, s).map_err(io(&p))?;
    }
    let alignment = match c.alignment {
        Some(al) => {
            let p = dir.join("labels").join(format!("{}.lab", c.id));
            std::fs::create_dir_all(p.parent().unwrap()).map_err(io(&p))?;
            write_bytes_atomic(&p, to_lab_string(al).as_bytes()).map_err(io(&p))?;
            Some(format!("labels/{}.lab", c.id))
        }
        None => None,
    };
    let audio = match c.audio {
        Some(a) => {
            let p = dir.join("audio").join(format!("{}.wav", c.id));
            std::fs::create_dir_all(p.parent().unwrap()).map_err(io(&p))?;
            write_wav(&p, a)?;
            Some(format!("audio/{}.wav", c.id))
        }
        None => None,
    };
    let manifest = Manifest {
        frame_rate: c.fps,
        width: w,
        height: h,
        sentences: vec![ManifestSentence {
            id: c.id.to_string(),
            text: c.text.map(str::to_string),
            frames: format!("frames/{}", c.id),
            landmarks: format!("landmarks/{}", c.id),
            alignment,
            audio,
            split: None,
            flagged_frames: c.flagged.clone(),
        }],
    };
    let json = dir.join("corpus.json");
    write_atomic(&json, |f| {
        serde_json::to_writer_pretty(&mut *f, &manifest).map_err(std::io::Error::other)?;
        f.write_all(b"\n")
    })
    .map_err(io(&json))?;
    Ok(())
}
