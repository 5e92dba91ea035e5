//! Measures how fast the built-in talker renders frames in memory:
//! `cargo run --release --example talker_speed -- [FRAMES]` (default 1,000 at 360×288).
//! Prints one JSON object.

use mouthpiece::corpus::synth::{BuiltinCorpus, TalkerConfig};
use mouthpiece::corpus::CorpusSource;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let want: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1000);
    let t0 = Instant::now();
    let corpus = BuiltinCorpus::new(TalkerConfig::default());
    let plan_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let mut frames = 0;
    let mut i = 0;
    while frames < want && i < corpus.sentences().len() {
        let s = corpus.load(i)?;
        frames += s.frames.len();
        i += 1;
    }
    let render_s = t1.elapsed().as_secs_f64();
    println!(
        "{}",
        serde_json::json!({
            "frames": frames,
            "sentences_loaded": i,
            "default_corpus_frames": corpus.total_frames(),
            "default_corpus_sentences": corpus.sentences().len(),
            "threads": rayon::current_num_threads(),
            "plan_s": plan_s,
            "render_s": render_s,
            "ms_per_frame": 1000.0 * render_s / frames.max(1) as f64,
        })
    );
    Ok(())
}
