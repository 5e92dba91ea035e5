//! Writes a few frames of the built-in talker's first sentence as PNGs for inspection:
//! `cargo run --example talker_frames -- OUT_DIR [FRAME…]`.

use mouthpiece::corpus::synth::{BuiltinCorpus, TalkerConfig};
use mouthpiece::corpus::CorpusSource;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = std::path::PathBuf::from(args.first().map(String::as_str).unwrap_or("talker-frames"));
    std::fs::create_dir_all(&out)?;
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(1));
    let al = corpus.load_alignment(0)?.expect("alignment");
    let n = corpus.sentences()[0].n_frames;
    let frames: Vec<usize> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(|s| s.parse())
            .collect::<Result<_, _>>()?
    } else {
        (0..n).step_by(6).collect()
    };
    for k in frames {
        let (img, _) = corpus.load_frame(0, k)?;
        let seg = al
            .segment_at(k as f64 / corpus.info().frame_rate)
            .unwrap_or(0);
        let name = format!("{k:04}-{}.png", al.segments[seg].phone);
        img.save(out.join(&name))?;
        println!("{name}");
    }
    Ok(())
}
