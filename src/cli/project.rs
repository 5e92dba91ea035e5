//! `mouthpiece project MODEL CORPUS -o PARAMS.csv`: `(pose, c)` for every frame of every
//! sentence (or of one split).

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use mouthpiece::corpus::Split;
use mouthpiece::model::params::write_csv;
use mouthpiece::model::AppearanceModel;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Which {
    All,
    Train,
    Test,
}

#[derive(Args, Debug)]
pub struct ProjectArgs {
    /// The model file.
    pub model: PathBuf,
    /// The corpus to project: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// The parameters CSV to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Which sentences.
    #[arg(long, value_enum, default_value_t = Which::All)]
    pub split: Which,
    /// Keep only the first T parameters of each frame.
    #[arg(long)]
    pub modes: Option<usize>,
    /// Seed of a built-in corpus (use the one it was trained with).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object (`sentences`, `frames`, `modes`).
    #[arg(long)]
    pub json: bool,
    /// Refine each frame's projection into the parameters whose render matches the frame
    /// best over the hull of its landmarks (analysis by synthesis, N iterations, 8 if N is not
    /// given; about 65 ms a frame on a small face): a closer render, for coding or dubbing.
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "8")]
    pub refine: Option<usize>,
}

pub fn run(args: ProjectArgs) -> Result<()> {
    let mut model = AppearanceModel::load(&args.model)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    if let Some(t) = args.modes {
        model = model.truncated(t);
    }
    let corpus = super::open_corpus(&args.corpus, args.seed)?;
    let indices: Vec<usize> = match args.split {
        Which::All => (0..corpus.sentences().len()).collect(),
        Which::Train => corpus.split_indices(Split::Train),
        Which::Test => corpus.split_indices(Split::Test),
    };
    let mut tracks = Vec::with_capacity(indices.len());
    for i in indices {
        let s = corpus
            .load(i)
            .with_context(|| format!("loading sentence {i} of {}", args.corpus))?;
        let mut track = model.project_sequence(&s.info.id, &s.frames, &s.shapes)?;
        if let Some(n) = args.refine {
            track = mouthpiece::fit::refine::refine_track(&model, &track, &s.frames, &s.shapes, n)?;
        }
        tracks.push(track);
    }
    write_csv(&args.output, &tracks)
        .with_context(|| format!("writing {}", args.output.display()))?;
    let n: usize = tracks.iter().map(|t| t.frames.len()).sum();
    if args.json {
        println!(
            "{}",
            serde_json::json!({"sentences": tracks.len(), "frames": n, "modes": model.n_modes(),
                "refine_iterations": args.refine, "output": args.output.display().to_string()})
        );
    } else {
        let refined = match args.refine {
            Some(k) => format!(", refined by {k} iterations of analysis by synthesis"),
            None => String::new(),
        };
        eprintln!(
            "projected {n} frames of {} sentence(s) onto {} modes{refined} -> {}",
            tracks.len(),
            model.n_modes(),
            args.output.display()
        );
    }
    Ok(())
}
