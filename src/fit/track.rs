//! Tracking a video: the first frame from a given start (a shape, a box or the automatic
//! search), every later frame from the previous good fit; frames failing the fit's quality
//! test are flagged. [`write_corpus`] stores the result as a one-sentence corpus `train` reads.

use super::init::{self, BBox};
use super::{FitError, FitResult, Fitter};
use crate::corpus::disk::{alignment_out_of_step, parse_manifest, PathPolicy};
use crate::corpus::manifest::{Manifest, ManifestSentence};
use crate::corpus::CorpusSource;
use crate::corpus::Split;
use crate::geometry::Shape;
use crate::media::{write_frame_folder, write_wav, Audio};
use crate::output::write_bytes_atomic;
use crate::phonetics::{htk::to_lab_string, Alignment};
use image::RgbImage;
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

/// The frames (0-based) of `fits` that fail the fit's quality test under `opts`: the ones a
/// corpus lists as `flagged_frames`.
pub fn flagged_frames(fits: &[FitResult], opts: &super::FitOptions) -> Vec<usize> {
    fits.iter()
        .enumerate()
        .filter(|(_, r)| !r.ok(opts))
        .map(|(k, _)| k)
        .collect()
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
    /// `train` or `test` (`None`: train).
    pub split: Option<Split>,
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
        remove_old_sentences(dir, c.id)?;
    }
    let sentence = write_sentence_files(dir, c)?;
    let (w, h) = c.frames[0].dimensions();
    let manifest = Manifest {
        frame_rate: c.fps,
        width: w,
        height: h,
        sentences: vec![sentence],
    };
    manifest.save(dir).map_err(io(&dir.join("corpus.json")))?;
    Ok(())
}

/// Before `--force` writes a new corpus into `dir`: removes the files its old corpus lists
/// (every sentence's frame images and `.pts` files, label and audio files), then the folders
/// they leave empty, so no old sentence is left behind unlisted, and this sentence's folders.
/// Only files that resolve to a place strictly inside `dir` are touched (no folder is removed
/// whole, nothing reached through a link out of `dir`); an old corpus that does not open
/// leaves its files alone.
fn remove_old_sentences(dir: &Path, id: &str) -> Result<(), FitError> {
    let io = |p: &Path| {
        let path = p.display().to_string();
        move |source| FitError::Io { path, source }
    };
    for sub in ["frames", "landmarks"] {
        let old = dir.join(sub).join(id);
        if old.is_dir() && !old.is_symlink() {
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        }
    }
    let Ok(root) = dir.canonicalize() else {
        return Ok(());
    };
    let Ok(old) = crate::corpus::DiskCorpus::open_with(dir, PathPolicy::Inside) else {
        return Ok(());
    };
    let mut files = Vec::new();
    for k in 0..old.sentences().len() {
        let f = old.sentence_files(k);
        files.extend(f.frames.iter().chain(f.landmarks).cloned());
        files.extend(
            f.alignment
                .into_iter()
                .chain(f.audio)
                .map(Path::to_path_buf),
        );
    }
    let mut parents = std::collections::BTreeSet::new();
    for f in files {
        let Ok(real) = f.canonicalize() else { continue };
        if real == root || !real.starts_with(&root) || !real.is_file() {
            continue;
        }
        std::fs::remove_file(&real).map_err(io(&real))?;
        if let Some(p) = real.parent() {
            parents.insert(p.to_path_buf());
        }
    }
    // Folders the files leave empty (deepest first), never `dir` itself.
    for p in parents.iter().rev() {
        let mut d = p.as_path();
        while d != root && d.starts_with(&root) {
            if std::fs::remove_dir(d).is_err() {
                break;
            }
            match d.parent() {
                Some(up) => d = up,
                None => break,
            }
        }
    }
    Ok(())
}

/// Writes one sentence's frames, landmarks, labels and audio under `dir` and returns its
/// manifest entry.
fn write_sentence_files(dir: &Path, c: &CorpusOut) -> Result<ManifestSentence, FitError> {
    let io = |p: &Path| {
        let path = p.display().to_string();
        move |source| FitError::Io { path, source }
    };
    if c.frames.len() != c.shapes.len() || c.frames.is_empty() {
        return Err(FitError::Invalid(format!(
            "corpus needs one shape a frame, got {} frames and {} shapes",
            c.frames.len(),
            c.shapes.len()
        )));
    }
    if let Some(al) = c.alignment {
        if let Some(covered) = alignment_out_of_step(al, c.frames.len(), c.fps) {
            return Err(FitError::Invalid(format!(
                "sentence {:?}: its alignment ends at {:.3} s = {covered:.1} frames, but it has {} frames at {} fps (out of step)",
                c.id,
                al.end_s(),
                c.frames.len(),
                crate::media::format_frame_rate(c.fps)
            )));
        }
    }
    write_frame_folder(&dir.join("frames").join(c.id), c.frames)?;
    let lm = dir.join("landmarks").join(c.id);
    crate::output::create_folder(&lm).map_err(io(&lm))?;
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
    Ok(ManifestSentence {
        id: c.id.to_string(),
        text: c.text.map(str::to_string),
        frames: format!("frames/{}", c.id),
        landmarks: format!("landmarks/{}", c.id),
        alignment,
        audio,
        split: c.split,
        flagged_frames: c.flagged.clone(),
    })
}

/// The manifest of the corpus in `dir` that sentences are to be added to: its `corpus.json`
/// must exist and parse.
pub fn corpus_to_append_to(dir: &Path) -> Result<Manifest, FitError> {
    let input = |message: String| FitError::Input {
        path: dir.display().to_string(),
        message,
    };
    let json = dir.join("corpus.json");
    let text = std::fs::read_to_string(&json).map_err(|e| {
        input(format!(
            "no corpus to append to ({}: {e}); leave out --append to start one",
            json.display()
        ))
    })?;
    parse_manifest(&text, &json, PathPolicy::Inside).map_err(|e| input(format!("{e}")))
}

/// Checks that sentence `id` can be added to the corpus in `dir` (call it before a long
/// tracking run): its `corpus.json` must exist and parse, and neither list `id` nor have
/// `frames/ID` or `landmarks/ID` already. Returns the manifest.
pub fn check_can_append(dir: &Path, id: &str) -> Result<Manifest, FitError> {
    let manifest = corpus_to_append_to(dir)?;
    check_new_id(dir, &manifest, id)?;
    Ok(manifest)
}

/// Whether `id` is a safe name that neither `manifest` lists nor has files in `dir` yet.
pub fn id_is_free(dir: &Path, manifest: &Manifest, id: &str) -> bool {
    check_new_id(dir, manifest, id).is_ok()
}

/// Where [`write_sentence_files`] puts sentence `id` under `dir`: its frames and landmarks
/// folders, its label and audio files.
fn sentence_paths(dir: &Path, id: &str) -> [std::path::PathBuf; 4] {
    [
        dir.join("frames").join(id),
        dir.join("landmarks").join(id),
        dir.join("labels").join(format!("{id}.lab")),
        dir.join("audio").join(format!("{id}.wav")),
    ]
}

fn check_new_id(dir: &Path, manifest: &Manifest, id: &str) -> Result<(), FitError> {
    let input = |message: String| FitError::Input {
        path: dir.display().to_string(),
        message,
    };
    crate::output::check_safe_name(id).map_err(|e| input(format!("sentence id: {e}")))?;
    if manifest.sentences.iter().any(|s| s.id == id) {
        return Err(input(format!(
            "sentence id {id:?} is already in the corpus; give another --id"
        )));
    }
    for p in sentence_paths(dir, id) {
        if p.exists() {
            return Err(input(format!(
                "{} exists but corpus.json lists no sentence {id:?}; remove it or give another --id",
                p.display()
            )));
        }
    }
    Ok(())
}

/// Checks that a sentence of `width`×`height` frames at `fps` fits the corpus of `manifest`
/// in `dir`: a corpus has one frame size and rate.
pub fn check_same_format(
    dir: &Path,
    manifest: &Manifest,
    fps: f64,
    width: u32,
    height: u32,
) -> Result<(), FitError> {
    if !crate::media::same_frame_rate(manifest.frame_rate, fps)
        || (manifest.width, manifest.height) != (width, height)
    {
        return Err(FitError::Input {
            path: dir.display().to_string(),
            message: format!(
                "the corpus is {}x{} at {} fps, the sentence {width}x{height} at {fps} fps: a corpus has one frame size and rate",
                manifest.width, manifest.height, manifest.frame_rate
            ),
        });
    }
    Ok(())
}

/// How long an append waits for another process appending to the same corpus.
pub const APPEND_LOCK_WAIT: std::time::Duration = std::time::Duration::from_secs(600);

/// Adds sentences to the corpus in `dir` (`track --append`, `corpus build --append`): each id
/// must be new there ([`check_can_append`]) and each sentence of the corpus's frame rate and
/// size; their files are written, then the manifest is rewritten once (atomically) with them
/// at the end. If anything fails, the files written for them are removed again and the
/// corpus is as it was. Appends from concurrent runs into one folder take turns on a lock
/// ([`crate::output::FolderLock`], waiting up to [`APPEND_LOCK_WAIT`]), so none loses
/// another's sentences.
pub fn append_to_corpus(dir: &Path, outs: &[CorpusOut]) -> Result<(), FitError> {
    let _lock = crate::output::FolderLock::acquire(dir, "corpus.json", APPEND_LOCK_WAIT).map_err(
        |source| FitError::Io {
            path: dir.display().to_string(),
            source,
        },
    )?;
    let mut manifest = corpus_to_append_to(dir)?;
    let mut seen = std::collections::HashSet::new();
    for c in outs {
        check_new_id(dir, &manifest, c.id)?;
        if !seen.insert(c.id) {
            return Err(FitError::Invalid(format!("sentence id {:?} twice", c.id)));
        }
        let Some(first) = c.frames.first() else {
            return Err(FitError::Invalid(format!(
                "sentence {:?} has no frames",
                c.id
            )));
        };
        let (w, h) = first.dimensions();
        check_same_format(dir, &manifest, c.fps, w, h)?;
    }
    let json = dir.join("corpus.json");
    let mut started = Vec::new();
    let result = (|| {
        for c in outs {
            started.push(c.id);
            manifest.sentences.push(write_sentence_files(dir, c)?);
        }
        manifest.save(dir).map_err(|source| FitError::Io {
            path: json.display().to_string(),
            source,
        })
    })();
    if result.is_err() {
        for id in started {
            let [frames, landmarks, labels, audio] = sentence_paths(dir, id);
            let _ = std::fs::remove_dir_all(frames);
            let _ = std::fs::remove_dir_all(landmarks);
            let _ = std::fs::remove_file(labels);
            let _ = std::fs::remove_file(audio);
        }
    }
    result
}
