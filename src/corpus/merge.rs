//! Joining corpus folders (`corpus merge`): every sentence of each, its files copied into one
//! new folder, ids kept unique, one frame rate and frame size checked across them all.
//!
//! The merged corpus is built in a temporary folder beside the output and renamed into place
//! when complete, so a failed merge leaves nothing behind.

use super::disk::{DiskCorpus, PathPolicy};
use super::manifest::{Manifest, ManifestSentence};
use super::{CorpusError, CorpusSource};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// What [`merge`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MergeReport {
    /// Sentences in the merged corpus.
    pub sentences: usize,
    /// Frames in the merged corpus.
    pub frames: usize,
    /// Sentences whose id was already taken by an earlier corpus: `(source, old id, new id)`.
    pub renamed: Vec<(String, String, String)>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> CorpusError + '_ {
    move |source| CorpusError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn invalid(path: &Path, message: String) -> CorpusError {
    CorpusError::Invalid {
        path: path.display().to_string(),
        message,
    }
}

/// A safe id not in `taken`: `id`, else `PREFIX-id`, else `PREFIX-id-2`, `-3`, …
fn unique_id(id: &str, prefix: &str, taken: &HashSet<String>) -> String {
    if !taken.contains(id) {
        return id.to_string();
    }
    let base = format!("{prefix}-{id}");
    if !taken.contains(&base) {
        return base;
    }
    (2..)
        .map(|k| format!("{base}-{k}"))
        .find(|c| !taken.contains(c))
        .expect("an unused id")
}

/// A file-name-safe prefix from a corpus folder's name.
fn prefix_of(dir: &Path) -> String {
    let name = dir
        .canonicalize()
        .ok()
        .map(|p| match p.is_file() {
            true => p.parent().map(Path::to_path_buf).unwrap_or(p),
            false => p,
        })
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "corpus".into());
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if clean.is_empty() {
        "corpus".into()
    } else {
        clean
    }
}

fn copy_into(files: &[PathBuf], dir: &Path) -> Result<(), CorpusError> {
    crate::output::create_folder(dir).map_err(io_err(dir))?;
    for f in files {
        let name = f.file_name().unwrap_or_default();
        let to = dir.join(name);
        std::fs::copy(f, &to).map_err(io_err(f))?;
    }
    Ok(())
}

/// The extension of `p` with its dot (`.lab`), or nothing.
fn dot_ext(p: &Path) -> String {
    p.extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default()
}

/// Merges the corpus folders `sources` (in order) into the new folder `out`, which must be
/// absent or empty. Each is opened and checked first ([`DiskCorpus::open_with`] with
/// `policy`); they must share one frame rate and frame size. A sentence whose id an earlier
/// one took is renamed `FOLDER-id` (reported).
pub fn merge(
    sources: &[PathBuf],
    out: &Path,
    policy: PathPolicy,
) -> Result<MergeReport, CorpusError> {
    if sources.is_empty() {
        return Err(invalid(out, "no corpus to merge".into()));
    }
    if out.exists() {
        let empty = out.is_dir()
            && std::fs::read_dir(out)
                .map_err(io_err(out))?
                .next()
                .is_none();
        if !empty {
            return Err(invalid(
                out,
                "the output folder is not empty; merge into a new folder".into(),
            ));
        }
    }
    let mut seen = HashSet::new();
    for p in sources {
        let real = p.canonicalize().map_err(io_err(p))?;
        let real = if real.is_file() {
            real.parent().map(Path::to_path_buf).unwrap_or(real)
        } else {
            real
        };
        if !seen.insert(real) {
            return Err(invalid(
                p,
                "given twice (every sentence would be copied twice)".into(),
            ));
        }
    }
    let corpora: Vec<DiskCorpus> = sources
        .iter()
        .map(|p| DiskCorpus::open_with(p, policy))
        .collect::<Result<_, _>>()?;
    let first = corpora[0].info().clone();
    for (c, p) in corpora.iter().zip(sources).skip(1) {
        let i = c.info();
        if !crate::media::same_frame_rate(i.frame_rate, first.frame_rate)
            || (i.width, i.height) != (first.width, first.height)
        {
            return Err(invalid(
                p,
                format!(
                    "{}x{} at {} fps, but {} is {}x{} at {} fps: a corpus has one frame size and rate",
                    i.width,
                    i.height,
                    i.frame_rate,
                    sources[0].display(),
                    first.width,
                    first.height,
                    first.frame_rate
                ),
            ));
        }
    }
    let stage = crate::output::temp_path(out);
    let result = (|| {
        let mut taken = HashSet::new();
        let mut sentences = Vec::new();
        let mut renamed = Vec::new();
        let mut frames = 0;
        for (c, src) in corpora.iter().zip(sources) {
            let prefix = prefix_of(src);
            for (k, info) in c.sentences().iter().enumerate() {
                let id = unique_id(&info.id, &prefix, &taken);
                if id != info.id {
                    renamed.push((src.display().to_string(), info.id.clone(), id.clone()));
                }
                taken.insert(id.clone());
                let files = c.sentence_files(k);
                copy_into(files.frames, &stage.join("frames").join(&id))?;
                copy_into(files.landmarks, &stage.join("landmarks").join(&id))?;
                let one = |from: Option<&Path>, sub: &str| -> Result<_, CorpusError> {
                    let Some(from) = from else { return Ok(None) };
                    let rel = format!("{sub}/{id}{}", dot_ext(from));
                    let to = stage.join(&rel);
                    std::fs::create_dir_all(to.parent().unwrap()).map_err(io_err(&to))?;
                    std::fs::copy(from, &to).map_err(io_err(from))?;
                    Ok(Some(rel))
                };
                let alignment = one(files.alignment, "labels")?;
                let audio = one(files.audio, "audio")?;
                frames += info.n_frames;
                sentences.push(ManifestSentence {
                    id: id.clone(),
                    text: info.text.clone(),
                    frames: format!("frames/{id}"),
                    landmarks: format!("landmarks/{id}"),
                    alignment,
                    audio,
                    split: Some(info.split),
                    flagged_frames: info.flagged_frames.clone(),
                });
            }
        }
        let manifest = Manifest {
            frame_rate: first.frame_rate,
            width: first.width,
            height: first.height,
            sentences,
        };
        manifest
            .save(&stage)
            .map_err(io_err(&stage.join("corpus.json")))?;
        Ok(MergeReport {
            sentences: manifest.sentences.len(),
            frames,
            renamed,
        })
    })();
    let finish = result.and_then(|r| {
        if out.exists() {
            std::fs::remove_dir(out).map_err(io_err(out))?;
        }
        std::fs::rename(&stage, out).map_err(io_err(out))?;
        Ok(r)
    });
    if finish.is_err() {
        let _ = std::fs::remove_dir_all(&stage);
    }
    finish
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_id_gets_the_folders_name_then_a_number() {
        let mut taken: HashSet<String> = ["s1".to_string()].into();
        assert_eq!(unique_id("s2", "a", &taken), "s2");
        assert_eq!(unique_id("s1", "a", &taken), "a-s1");
        taken.insert("a-s1".into());
        assert_eq!(unique_id("s1", "a", &taken), "a-s1-2");
        assert_eq!(dot_ext(Path::new("x/y.TextGrid")), ".TextGrid");
    }
}
