//! A corpus folder on disk: `corpus.json`, frame folders, `.pts` folders, label files, WAVs.

use super::manifest::{Manifest, ManifestSentence};
use super::{CorpusError, CorpusInfo, CorpusSource, Sentence, SentenceInfo};
use crate::geometry::{pts, Shape};
use crate::phonetics::{self, Alignment, LabelOptions};
use image::RgbImage;
use std::path::{Path, PathBuf};

/// How far (in frames) an alignment's end may be from the sentence's frame count.
pub const ALIGNMENT_TOLERANCE_FRAMES: f64 = 1.0;

/// When `al` does not cover `n_frames` frames at `fps` (its end more than
/// [`ALIGNMENT_TOLERANCE_FRAMES`] and half a frame from the last frame's end), the number of
/// frames it does cover; `None` when the two are in step.
pub fn alignment_out_of_step(al: &Alignment, n_frames: usize, fps: f64) -> Option<f64> {
    let covered = al.end_s() * fps;
    ((covered - n_frames as f64).abs() > ALIGNMENT_TOLERANCE_FRAMES + 0.5).then_some(covered)
}

/// A validated corpus folder. Opening checks the manifest, that every sentence has as many
/// landmark files as frames, that every frame has the manifest's size, and that each
/// alignment covers the frames; the first problem is reported by file name.
pub struct DiskCorpus {
    root: PathBuf,
    info: CorpusInfo,
    sentences: Vec<SentenceInfo>,
    entries: Vec<Entry>,
}

/// The files of one sentence of a [`DiskCorpus`].
#[derive(Clone, Copy, Debug)]
pub struct SentenceFiles<'a> {
    /// Frames, in order.
    pub frames: &'a [PathBuf],
    /// One landmark file a frame, in the frames' order.
    pub landmarks: &'a [PathBuf],
    /// The label file, when the sentence has one.
    pub alignment: Option<&'a Path>,
    /// The recording, when the sentence has one.
    pub audio: Option<&'a Path>,
}

struct Entry {
    frames: Vec<PathBuf>,
    landmarks: Vec<PathBuf>,
    alignment: Option<PathBuf>,
    audio: Option<PathBuf>,
}

fn invalid(path: &Path, message: impl Into<String>) -> CorpusError {
    CorpusError::Invalid {
        path: path.display().to_string(),
        message: message.into(),
    }
}

fn list_with_extension(dir: &Path, exts: &[&str]) -> Result<Vec<PathBuf>, CorpusError> {
    Ok(crate::media::list_files(dir, exts)?)
}

/// The key a frame and its landmark file pair by: the number a file stem ends in
/// (`frame_00012.png` ↔ `000012.pts`, as `track` writes them), else the whole stem
/// (`take3.png` ↔ `take3.pts`).
fn pair_key(p: &Path) -> String {
    let s = stem(p);
    let digits = s.len() - s.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if digits == 0 {
        return format!("name {s}");
    }
    let n = s[s.len() - digits..].trim_start_matches('0');
    format!("number {}", if n.is_empty() { "0" } else { n })
}

/// The landmark files in the order of `frames`, each frame's found by [`pair_key`]; a frame
/// without one, or a key two files share, is an error naming the file.
fn pair_by_name(
    frames: &[PathBuf],
    landmarks: Vec<PathBuf>,
    lm_dir: &Path,
    id: &str,
) -> Result<Vec<PathBuf>, CorpusError> {
    use std::collections::HashMap;
    if frames
        .iter()
        .zip(&landmarks)
        .all(|(f, l)| stem(f) == stem(l))
    {
        return Ok(landmarks);
    }
    let mut by_key: HashMap<String, PathBuf> = HashMap::new();
    for l in landmarks {
        if let Some(other) = by_key.insert(pair_key(&l), l.clone()) {
            return Err(invalid(
                &l,
                format!(
                    "sentence {id:?}: landmark files {} and {} have the same frame number",
                    other.display(),
                    l.display()
                ),
            ));
        }
    }
    let mut out = Vec::with_capacity(frames.len());
    let mut lonely = None;
    for f in frames {
        match by_key.remove(&pair_key(f)) {
            Some(l) => out.push(l),
            None => lonely = lonely.or(Some(f)),
        }
    }
    if let Some(f) = lonely {
        let mut left: Vec<String> = by_key
            .values()
            .map(|l| {
                l.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        left.sort();
        let unpaired = if left.is_empty() {
            String::new()
        } else {
            format!(" (landmark files without a frame: {})", left.join(", "))
        };
        return Err(invalid(
            lm_dir,
            format!(
                "sentence {id:?}: frame {} has no landmark file of its name or number{unpaired}; frames and landmarks pair by file name",
                f.display()
            ),
        ));
    }
    Ok(out)
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Whether a manifest may name files outside its corpus folder.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PathPolicy {
    /// Paths must be relative and stay inside the corpus folder: no absolute path, no `..`
    /// component (the default: a corpus from elsewhere cannot make a command read, and
    /// report on, arbitrary files).
    #[default]
    Inside,
    /// Any path is taken (`--allow-outside`): for corpora that share frames or recordings
    /// with a neighbouring folder.
    AllowOutside,
}

/// Checks one manifest path (`field` of sentence `id`) against `policy`.
fn check_manifest_path(
    manifest: &Path,
    id: &str,
    field: &str,
    value: &str,
    policy: PathPolicy,
) -> Result<(), CorpusError> {
    if policy == PathPolicy::AllowOutside {
        return Ok(());
    }
    use std::path::Component;
    let p = Path::new(value);
    let why = if p.is_absolute() || value.starts_with(['/', '\\']) {
        Some("is absolute")
    } else if p.components().any(|c| {
        matches!(
            c,
            Component::ParentDir | Component::Prefix(_) | Component::RootDir
        )
    }) || value.split(['/', '\\']).any(|c| c == "..")
    {
        Some("climbs out of the corpus folder with `..`")
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(why) => Err(invalid(
            manifest,
            format!("sentence {id:?}: {field} {value:?} {why}; paths must stay inside the corpus folder (pass --allow-outside to permit it)"),
        )),
    }
}

/// Parses and checks the text of a `corpus.json` (`path` names it in errors) without
/// touching the files it names: the keys (unknown ones refused), frame rate and size, that
/// there are sentences, that ids are safe names and unique, and that paths follow `policy`.
pub fn parse_manifest(
    text: &str,
    path: &Path,
    policy: PathPolicy,
) -> Result<Manifest, CorpusError> {
    let manifest: Manifest = serde_json::from_str(text)
        .map_err(|e| invalid(path, format!("not a valid corpus manifest: {e}")))?;
    if !(manifest.frame_rate > 0.0 && manifest.frame_rate <= 1000.0) {
        return Err(invalid(
            path,
            format!("frame_rate {} (expected > 0, <= 1000)", manifest.frame_rate),
        ));
    }
    use crate::media::{MAX_FRAME_SIDE, MAX_IMAGE_PIXELS};
    let (w, h) = (manifest.width, manifest.height);
    if w == 0
        || h == 0
        || w > MAX_FRAME_SIDE
        || h > MAX_FRAME_SIDE
        || u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS
    {
        return Err(invalid(
            path,
            format!(
                "frame size {w}×{h} (expected 1 to {MAX_FRAME_SIDE} a side, at most {} Mpixel)",
                MAX_IMAGE_PIXELS >> 20
            ),
        ));
    }
    if manifest.sentences.is_empty() {
        return Err(invalid(path, "no sentences"));
    }
    let mut seen = std::collections::HashSet::new();
    for s in &manifest.sentences {
        crate::output::check_safe_name(&s.id)
            .map_err(|e| invalid(path, format!("sentence id: {e}")))?;
        if !seen.insert(s.id.as_str()) {
            return Err(invalid(
                path,
                format!("sentence id {:?} appears twice", s.id),
            ));
        }
        check_manifest_path(path, &s.id, "frames", &s.frames, policy)?;
        check_manifest_path(path, &s.id, "landmarks", &s.landmarks, policy)?;
        for (field, v) in [("alignment", &s.alignment), ("audio", &s.audio)] {
            if let Some(v) = v {
                check_manifest_path(path, &s.id, field, v, policy)?;
            }
        }
    }
    Ok(manifest)
}

impl DiskCorpus {
    /// Opens and validates the corpus in `root` (the folder holding `corpus.json`, or the
    /// manifest file itself); its paths must stay inside the folder ([`PathPolicy::Inside`]).
    pub fn open(root: &Path) -> Result<DiskCorpus, CorpusError> {
        Self::open_with(root, PathPolicy::Inside)
    }

    /// [`open`](Self::open) with a choice of whether manifest paths may leave the folder.
    pub fn open_with(root: &Path, policy: PathPolicy) -> Result<DiskCorpus, CorpusError> {
        let (root, manifest_path) = if root.is_file() {
            (
                root.parent().unwrap_or(Path::new(".")).to_path_buf(),
                root.to_path_buf(),
            )
        } else {
            (root.to_path_buf(), root.join("corpus.json"))
        };
        let text = std::fs::read_to_string(&manifest_path).map_err(|source| CorpusError::Io {
            path: manifest_path.display().to_string(),
            source,
        })?;
        let manifest = parse_manifest(&text, &manifest_path, policy)?;
        let info = CorpusInfo {
            frame_rate: manifest.frame_rate,
            width: manifest.width,
            height: manifest.height,
        };
        let mut sentences = Vec::new();
        let mut entries = Vec::new();
        for s in &manifest.sentences {
            let entry = Self::check_sentence(&root, &info, s)?;
            if let Some(&bad) = s.flagged_frames.iter().find(|&&k| k >= entry.frames.len()) {
                return Err(invalid(
                    &manifest_path,
                    format!(
                        "sentence {:?}: flagged frame {bad}, but it has {} frames (0-based)",
                        s.id,
                        entry.frames.len()
                    ),
                ));
            }
            sentences.push(SentenceInfo {
                id: s.id.clone(),
                text: s.text.clone(),
                split: s.split(),
                n_frames: entry.frames.len(),
                flagged_frames: s.flagged_frames.clone(),
            });
            entries.push(entry);
        }
        Ok(DiskCorpus {
            root,
            info,
            sentences,
            entries,
        })
    }

    fn check_sentence(
        root: &Path,
        info: &CorpusInfo,
        s: &ManifestSentence,
    ) -> Result<Entry, CorpusError> {
        let frames_dir = root.join(&s.frames);
        let lm_dir = root.join(&s.landmarks);
        let frames = list_with_extension(&frames_dir, &["png", "jpg", "jpeg", "ppm"])?;
        let landmarks = list_with_extension(&lm_dir, &["pts"])?;
        if frames.is_empty() {
            return Err(invalid(
                &frames_dir,
                format!("sentence {:?}: no PNG/JPEG frames", s.id),
            ));
        }
        if frames.len() != landmarks.len() {
            let k = frames
                .iter()
                .zip(&landmarks)
                .position(|(f, l)| stem(f) != stem(l))
                .unwrap_or(frames.len().min(landmarks.len()));
            let which = match (frames.get(k), landmarks.get(k)) {
                (Some(f), _) if frames.len() > landmarks.len() => {
                    format!("frame {} has no landmark file", f.display())
                }
                (_, Some(l)) => format!("landmark file {} has no frame", l.display()),
                (Some(f), None) => format!("frame {} has no landmark file", f.display()),
                (None, None) => String::new(),
            };
            return Err(invalid(
                &lm_dir,
                format!(
                    "sentence {:?}: {} frames but {} landmark files; first mismatch: {which}",
                    s.id,
                    frames.len(),
                    landmarks.len()
                ),
            ));
        }
        // Frames and landmarks pair by name, never by position alone: a renamed file would
        // otherwise shift every later frame onto the wrong landmarks.
        let landmarks = pair_by_name(&frames, landmarks, &lm_dir, &s.id)?;
        for f in &frames {
            let (w, h) = image::image_dimensions(f)
                .map_err(|e| invalid(f, format!("cannot read image: {e}")))?;
            if (w, h) != (info.width, info.height) {
                return Err(invalid(
                    f,
                    format!(
                        "frame is {w}×{h}, but corpus.json says {}×{}",
                        info.width, info.height
                    ),
                ));
            }
        }
        let alignment = s.alignment.as_ref().map(|a| root.join(a));
        if let Some(a) = &alignment {
            let al = read_alignment(a)?;
            if let Some(covered) = alignment_out_of_step(&al, frames.len(), info.frame_rate) {
                return Err(invalid(
                    a,
                    format!("alignment ends at {:.3} s = {covered:.1} frames, but sentence {:?} has {} frames at {} fps (out of step)", al.end_s(), s.id, frames.len(), crate::media::format_frame_rate(info.frame_rate)),
                ));
            }
        }
        let audio = s.audio.as_ref().map(|a| root.join(a));
        if let Some(a) = &audio {
            if !a.is_file() {
                return Err(invalid(
                    a,
                    format!("sentence {:?}: audio file missing", s.id),
                ));
            }
        }
        Ok(Entry {
            frames,
            landmarks,
            alignment,
            audio,
        })
    }

    /// The folder the corpus lives in.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The files of sentence `index` (below [`CorpusSource::sentences`]'s length; a larger
    /// one panics), resolved against the corpus folder: its frames in order, their landmark
    /// files paired by name, its label and audio files.
    pub fn sentence_files(&self, index: usize) -> SentenceFiles<'_> {
        let e = &self.entries[index];
        SentenceFiles {
            frames: &e.frames,
            landmarks: &e.landmarks,
            alignment: e.alignment.as_deref(),
            audio: e.audio.as_deref(),
        }
    }

    fn entry(&self, index: usize) -> Result<&Entry, CorpusError> {
        self.entries
            .get(index)
            .ok_or(CorpusError::NoSuchSentence(index))
    }

    fn read_frame(path: &Path) -> Result<RgbImage, CorpusError> {
        Ok(crate::media::read_image(path)?)
    }

    /// Frame `frame` of sentence `index`'s landmarks from `path`, refused if a point lies far
    /// outside the corpus's frame size, unless the frame is flagged (`track` writes the
    /// shape of a fit that failed, and training leaves such frames out).
    fn read_shape(&self, index: usize, frame: usize, path: &Path) -> Result<Shape, CorpusError> {
        let shape = pts::read_pts(path)?;
        if !self.sentences[index].flagged_frames.contains(&frame) {
            pts::check_in_frame(
                &shape,
                self.info.width,
                self.info.height,
                &path.display().to_string(),
            )?;
        }
        Ok(shape)
    }
}

fn read_alignment(path: &Path) -> Result<Alignment, CorpusError> {
    Ok(phonetics::read_labels(path, &LabelOptions::default())?)
}

impl CorpusSource for DiskCorpus {
    fn info(&self) -> &CorpusInfo {
        &self.info
    }

    fn sentences(&self) -> &[SentenceInfo] {
        &self.sentences
    }

    fn load(&self, index: usize) -> Result<Sentence, CorpusError> {
        use rayon::prelude::*;
        let e = self.entry(index)?;
        let frames = e
            .frames
            .par_iter()
            .map(|f| Self::read_frame(f))
            .collect::<Result<Vec<_>, _>>()?;
        let shapes = self.load_shapes(index)?;
        let alignment = self.load_alignment(index)?;
        let audio = self.load_audio(index)?;
        Ok(Sentence {
            info: self.sentences[index].clone(),
            frames,
            shapes,
            alignment,
            audio,
        })
    }

    fn load_audio(&self, index: usize) -> Result<Option<crate::media::Audio>, CorpusError> {
        match &self.entry(index)?.audio {
            Some(a) => Ok(Some(crate::media::read_wav(a)?)),
            None => Ok(None),
        }
    }

    fn load_shapes(&self, index: usize) -> Result<Vec<Shape>, CorpusError> {
        self.entry(index)?
            .landmarks
            .iter()
            .enumerate()
            .map(|(k, p)| self.read_shape(index, k, p))
            .collect()
    }

    fn load_alignment(&self, index: usize) -> Result<Option<Alignment>, CorpusError> {
        self.entry(index)?
            .alignment
            .as_deref()
            .map(read_alignment)
            .transpose()
    }

    fn load_frame(&self, index: usize, frame: usize) -> Result<(RgbImage, Shape), CorpusError> {
        let e = self.entry(index)?;
        let (f, l) = match (e.frames.get(frame), e.landmarks.get(frame)) {
            (Some(f), Some(l)) => (f, l),
            _ => {
                return Err(CorpusError::NoSuchFrame {
                    sentence: self.sentences[index].id.clone(),
                    frame,
                    frames: e.frames.len(),
                })
            }
        };
        Ok((Self::read_frame(f)?, self.read_shape(index, frame, l)?))
    }
}
