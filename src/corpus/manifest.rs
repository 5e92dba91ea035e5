//! `corpus.json`: the manifest of a corpus folder.

use super::Split;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// The manifest at the root of a corpus folder; paths are relative to that folder. Unknown
/// keys are refused (a typo such as `alignmnet` would otherwise be silently ignored).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Frames per second.
    pub frame_rate: f64,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// The sentences, in order.
    pub sentences: Vec<ManifestSentence>,
}

/// One sentence of a manifest (unknown keys refused).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestSentence {
    /// The sentence's id.
    pub id: String,
    /// The sentence's text, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// Folder of PNG/JPEG frames, taken in file-name order.
    pub frames: String,
    /// Folder of `.pts` files, one per frame, in file-name order.
    pub landmarks: String,
    /// HTK `.lab` (or any label file the phonetics stage reads).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alignment: Option<String>,
    /// The sentence's recording (`.wav`), relative to the corpus folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audio: Option<String>,
    /// `train` (the default) or `test`.
    #[serde(default, skip_serializing_if = "is_train")]
    pub split: Option<Split>,
    /// Frames whose landmarks failed a quality test (0-based), written by `track`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub flagged_frames: Vec<usize>,
}

fn is_train(s: &Option<Split>) -> bool {
    matches!(s, None | Some(Split::Train))
}

impl ManifestSentence {
    /// The sentence's split (`train` when the manifest gives none).
    pub fn split(&self) -> Split {
        self.split.unwrap_or(Split::Train)
    }
}

impl Manifest {
    /// Writes this manifest as `dir/corpus.json` (pretty JSON, atomically).
    pub fn save(&self, dir: &Path) -> std::io::Result<()> {
        crate::output::write_atomic(&dir.join("corpus.json"), |f| {
            serde_json::to_writer_pretty(&mut *f, self).map_err(std::io::Error::other)?;
            f.write_all(b"\n")
        })
    }
}
