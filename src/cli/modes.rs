//! `mouthpiece modes MODEL -o modes.png [--count K]`: the first K combined modes at −2, 0 and
//! +2 standard deviations, one row a mode.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::eval::modes_grid::modes_grid;
use mouthpiece::model::AppearanceModel;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ModesArgs {
    /// The model file.
    pub model: PathBuf,
    /// The PNG to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// How many modes (rows).
    #[arg(long, default_value_t = 5)]
    pub count: usize,
    /// Print one JSON object (`modes`, `width_px`, `height_px`, `output`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ModesArgs) -> Result<()> {
    if a.count == 0 {
        anyhow::bail!("--count must be at least 1");
    }
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let grid = modes_grid(&model, a.count);
    mouthpiece::media::write_png(&a.output, &grid)?;
    let rows = a.count.min(model.n_modes());
    if a.json {
        println!(
            "{}",
            serde_json::json!({"modes": rows, "width_px": grid.width(), "height_px": grid.height(),
                "output": a.output.display().to_string()})
        );
    } else {
        eprintln!("{rows} modes at -2, 0, +2 s.d. -> {}", a.output.display());
    }
    Ok(())
}
