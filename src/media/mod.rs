//! Media in and out: PNG sequences, Y4M, WAV (hound), and MP4/WebM through the `ffmpeg` program.

/// Mono audio samples in [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    pub sample_rate: u32,
    pub samples: Vec<f32>,
}

impl Audio {
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / self.sample_rate.max(1) as f64
    }
}
