//! `corpus.json`: the manifest of a corpus folder.

use super::Split;
use serde::{Deserialize, Serialize};

/// The manifest at the root of a corpus folder; paths are relative to that folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub frame_rate: f64,
    pub width: u32,
    pub height: u32,
    pub sentences: Vec<ManifestSentence>,
}

/// One sentence of a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestSentence {
    pub id: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// Folder of PNG/JPEG frames, taken in file-name order.
    pub frames: String,
    /// Folder of `.pts` files, one per frame, in file-name order.
    pub landmarks: String,
    /// HTK `.lab` (or any label file the phonetics stage reads).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alignment: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audio: Option<String>,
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
    pub fn split(&self) -> Split {
        self.split.unwrap_or(Split::Train)
    }
}
