//! `mouthpiece train CORPUS -o MODEL`: fit the appearance model to a corpus's train split.

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mouthpiece::model::file::Container;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// The corpus: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// The model file to write (replaced whole: other stages must be retrained on it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Keep exactly T combined modes.
    #[arg(long, conflicts_with = "variance")]
    pub modes: Option<usize>,
    /// Fraction of combined variance to keep; 1 keeps every mode of every sub-model.
    #[arg(long, default_value_t = TrainOptions::default().variance)]
    pub variance: f64,
    /// Fraction of variance each sub-model (shape, texture) keeps.
    #[arg(long, default_value_t = TrainOptions::default().sub_variance)]
    pub sub_variance: f64,
    /// Reference-frame pixels (three texture values each).
    #[arg(long, default_value_t = TrainOptions::default().pixels)]
    pub pixels: usize,
    /// Train on at most N frames, drawn at random with --seed.
    #[arg(long)]
    pub max_images: Option<usize>,
    /// Seed for --max-images and for a built-in corpus.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Photometric normalisation of the textures.
    #[arg(long)]
    pub normalise_light: bool,
    /// Print one JSON object (the model's info and `train_s`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: TrainArgs) -> Result<()> {
    if !(args.variance > 0.0 && args.variance <= 1.0) {
        bail!("--variance {} must be in (0, 1]", args.variance);
    }
    if !(args.sub_variance > 0.0 && args.sub_variance <= 1.0) {
        bail!("--sub-variance {} must be in (0, 1]", args.sub_variance);
    }
    let corpus = super::open_corpus(&args.corpus, args.seed)?;
    let opts = TrainOptions {
        modes: args.modes,
        variance: args.variance,
        sub_variance: args.sub_variance,
        pixels: args.pixels,
        max_images: args.max_images,
        seed: args.seed,
        normalise_light: args.normalise_light,
    };
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template("sampling textures {bar:40} {pos}/{len} frames")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let start = std::time::Instant::now();
    let model = AppearanceModel::train_with_progress(corpus.as_ref(), &opts, &|done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })
    .with_context(|| format!("training on {}", args.corpus))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let train_s = start.elapsed().as_secs_f64();
    // A fresh file: sections of other stages in an old file were made from another model.
    let mut file = Container::new();
    model.write_sections(&mut file);
    file.save(&args.output)
        .with_context(|| format!("saving {}", args.output.display()))?;
    let info = model.info();
    if args.json {
        let mut v = serde_json::to_value(&info)?;
        v["train_s"] = serde_json::json!(train_s);
        v["model"] = serde_json::json!(args.output.display().to_string());
        println!("{v}");
    } else {
        eprintln!(
            "trained on {} images in {train_s:.1} s: {} shape, {} texture, {} combined modes ({:.1}% variance), {} pixels -> {}",
            info.images,
            info.shape_modes,
            info.texture_modes,
            info.combined_modes,
            100.0 * info.combined_variance_captured,
            info.pixels,
            args.output.display()
        );
    }
    Ok(())
}
