//! `mouthpiece eval reconstruction MODEL CORPUS [--modes 5,10,14,20,35] [--json]`: held-out
//! faces reproduced from their true landmarks, per mode count, over the landmarks' mesh.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::eval::reconstruction::evaluate;
use mouthpiece::model::AppearanceModel;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalReconstructionArgs {
    /// The model file.
    pub model: PathBuf,
    /// The corpus whose test sentences (or every sentence, if it has none) are measured: a
    /// folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// Mode counts to measure, comma-separated [default: 5,10,14,20,35].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = vec![5, 10, 14, 20, 35])]
    pub modes: Vec<usize>,
    /// Seed of a built-in corpus (the one the model was trained with).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object (`frames`, `held_out`, `mesh_pixels`, `resampling_db`, `rows` of `modes`,
    /// `texture_modes`, `texture_db`, `combined_modes`, `combined_db`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvalReconstructionArgs) -> Result<()> {
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    let r = evaluate(&model, corpus.as_ref(), &a.modes)
        .with_context(|| format!("measuring {} on {}", a.model.display(), a.corpus))?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "{} frames, {:.0} mesh pixels a frame; luma PSNR over the mesh, pooled (resampling alone: {:.2} dB)",
        r.frames, r.mesh_pixels, r.resampling_db
    );
    if !r.held_out {
        println!("(no test split: every sentence measured, training frames included)");
    }
    println!("modes  texture model alone, true landmarks  combined model, rendered");
    for row in &r.rows {
        println!(
            "{:5}  {:6.2} dB ({:3} texture modes)           {:6.2} dB ({:3} modes)",
            row.modes, row.texture_db, row.texture_modes, row.combined_db, row.combined_modes
        );
    }
    Ok(())
}
