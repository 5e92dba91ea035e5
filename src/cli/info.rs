//! `mouthpiece info MODEL [--json]`: the model's modes, variances, pixels and images.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::model::AppearanceModel;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// The model file.
    pub model: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: InfoArgs) -> Result<()> {
    let model = AppearanceModel::load(&args.model)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    let i = model.info();
    if args.json {
        println!("{}", serde_json::to_string(&i)?);
        return Ok(());
    }
    println!("model        {}", args.model.display());
    println!("fingerprint  {}", i.fingerprint);
    println!(
        "frames       {}x{} at {} frame/s, trained on {} images",
        i.width, i.height, i.frame_rate, i.images
    );
    println!(
        "reference    {} pixels ({} values) in a {}x{} grid, {} triangles{}",
        i.pixels,
        i.texture_values,
        i.reference_width,
        i.reference_height,
        i.triangles,
        if i.normalise_light {
            ", photometric normalisation"
        } else {
            ""
        }
    );
    println!(
        "shape        {} modes, {:.2}% of the variance",
        i.shape_modes,
        100.0 * i.shape_variance_captured
    );
    println!(
        "texture      {} modes, {:.2}% of the variance",
        i.texture_modes,
        100.0 * i.texture_variance_captured
    );
    println!(
        "combined     {} modes, {:.2}% of the variance (W_s = {:.4} I)",
        i.combined_modes,
        100.0 * i.combined_variance_captured,
        i.shape_weight_r
    );
    let cum: Vec<String> = i
        .combined_cumulative_variance
        .iter()
        .take(20)
        .map(|v| format!("{:.1}", 100.0 * v))
        .collect();
    println!(
        "cumulative % {}{}",
        cum.join(" "),
        if i.combined_modes > 20 { " …" } else { "" }
    );
    Ok(())
}
