//! `mouthpiece eval fit MODEL CORPUS [--perturb P] [--seed S] [--json]`: fitting error from
//! perturbed true landmarks on the corpus's test sentences.

use super::fit::FitFlags;
use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::fit::{evaluate, Fitter};
use mouthpiece::model::AppearanceModel;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalFitArgs {
    /// The model file.
    pub model: PathBuf,
    /// The corpus: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// Relative size of the random similarity moving the true landmarks.
    #[arg(long, default_value_t = 0.05)]
    pub perturb: f64,
    /// Seed of the perturbations (and of a built-in corpus).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Fit at most this many frames (evenly spaced over the test sentences).
    #[arg(long)]
    pub max_frames: Option<usize>,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Print one JSON object (`mean_error_px`, `median_error_px`, `mean_error_nie`,
    /// `diverged`, `ms_per_fit`, …).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvalFitArgs) -> Result<()> {
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    let fitter = Fitter::new(&model, a.flags.options()?)?;
    let (r, _) = evaluate::evaluate(&fitter, corpus.as_ref(), a.perturb, a.seed, a.max_frames)?;
    if a.json {
        let mut v = serde_json::to_value(&r)?;
        v["method"] = serde_json::to_value(fitter.options().method)?;
        println!("{v}");
    } else {
        println!(
            "{} frames: mean {:.3} px, median {:.3} px, {:.4} of the eye-corner distance; {} diverged ({:.1}%); {:.1} ms a fit (started {:.2} px off)",
            r.frames,
            r.mean_error_px,
            r.median_error_px,
            r.mean_error_nie,
            r.diverged_frames,
            100.0 * r.diverged,
            r.ms_per_fit,
            r.mean_initial_error_px
        );
    }
    Ok(())
}
