//! `mouthpiece corpus …`: corpus tools; `synth` writes the built-in talker to disk.

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use mouthpiece::corpus::synth::BuiltinCorpus;
use mouthpiece::corpus::synth::{write_corpus_with, TalkerConfig, DEFAULT_SENTENCES};
use mouthpiece::corpus::{CorpusSource, Split};
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum CorpusCommand {
    /// Write the built-in synthetic talker as a corpus folder (frames, .pts, .lab, .wav,
    /// ground-truth articulator CSVs, corpus.json).
    Synth(SynthArgs),
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Output folder (must be empty or absent unless --force).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Number of sentences (the default gives about 5,000 frames at 25 fps).
    #[arg(long, default_value_t = DEFAULT_SENTENCES)]
    pub sentences: usize,
    /// Random seed: the same seed and arguments give byte-identical files.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Frame size as WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "360x288")]
    pub size: String,
    /// Frame rate in frames per second.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Write into a non-empty folder.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object with the corpus figures.
    #[arg(long)]
    pub json: bool,
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("invalid --size {s:?} (expected WIDTHxHEIGHT, e.g. 360x288)"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("invalid --size {s:?}: width {w:?} is not a whole number"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("invalid --size {s:?}: height {h:?} is not a whole number"))?;
    Ok((w, h))
}

pub fn run(cmd: CorpusCommand) -> anyhow::Result<()> {
    match cmd {
        CorpusCommand::Synth(a) => synth(a),
    }
}

fn synth(a: SynthArgs) -> anyhow::Result<()> {
    let (width, height) = parse_size(&a.size)?;
    let cfg = TalkerConfig {
        sentences: a.sentences,
        seed: a.seed,
        width,
        height,
        fps: a.fps,
    };
    cfg.validate()?;
    if a.output.is_file() {
        bail!("{}: is a file, expected a folder", a.output.display());
    }
    let bar = super::Progress::new("sentences", cfg.sentences, a.json);
    let start = std::time::Instant::now();
    write_corpus_with(&cfg, &a.output, a.force, |done, total| bar.set(done, total))?;
    bar.finish();
    let elapsed_s = start.elapsed().as_secs_f64();
    let corpus = BuiltinCorpus::try_new(cfg)?;
    let frames = corpus.total_frames();
    let test = corpus.split_indices(Split::Test).len();
    let duration_s: f64 = (0..corpus.sentences().len())
        .map(|i| corpus.alignment(i).duration_s())
        .sum();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "output": a.output.display().to_string(),
                "sentences": cfg.sentences,
                "test_sentences": test,
                "frames": frames,
                "duration_s": duration_s,
                "width": width,
                "height": height,
                "frame_rate": cfg.fps,
                "seed": cfg.seed,
                "elapsed_s": elapsed_s,
            })
        );
    } else {
        println!(
            "wrote {}: {} sentences ({} test), {} frames, {:.1} s of speech, in {:.1} s",
            a.output.display(),
            cfg.sentences,
            test,
            frames,
            duration_s,
            elapsed_s
        );
    }
    Ok(())
}
