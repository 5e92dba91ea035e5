//! `mouthpiece eval dub MODEL CORPUS`: self-reenactment. Each test sentence's footage dubbed
//! with its own phones against its real frames, beside pasting the silence mouth and the
//! footage's own tracked face.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::animate::dub::{DubOptions, DEFAULT_FEATHER};
use mouthpiece::animate::TalkingHead;
use mouthpiece::corpus::Split;
use mouthpiece::eval::dub::evaluate_dub;
use mouthpiece::fit::{FitOptions, Fitter};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalDubArgs {
    /// The model file (with phone models).
    pub model: PathBuf,
    /// The corpus whose test sentences are dubbed: a folder or `builtin[:N]`.
    pub corpus: String,
    /// Seed of a built-in corpus (the one the model was trained with).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Width of the lower-face mask's feathered edge, as a fraction of the face width.
    #[arg(long, default_value_t = DEFAULT_FEATHER, allow_negative_numbers = true)]
    pub feather: f64,
    /// Do not correct the face's colour to each frame's light.
    #[arg(long)]
    pub no_colour_match: bool,
    /// Track each sentence's footage with the model as `dub` does (automatic search on its
    /// first frame, default fitting options) instead of projecting its true landmarks.
    #[arg(long)]
    pub track: bool,
    /// Print one JSON object (`rows`, `frames`, `masked_share`, `changed_outside_mask`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvalDubArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let head = TalkingHead::load(&a.model)?;
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    let fitter = if a.track {
        Some(Fitter::new(&head.model, FitOptions::default())?)
    } else {
        None
    };
    let report = evaluate_dub(
        &head,
        corpus.as_ref(),
        Split::Test,
        DubOptions {
            feather: a.feather,
            colour_match: !a.no_colour_match,
        },
        fitter.as_ref(),
    )
    .with_context(|| format!("dubbing the test sentences of {}", a.corpus))?;
    let elapsed_s = start.elapsed().as_secs_f64();
    if a.json {
        let mut v = serde_json::to_value(&report)?;
        v["elapsed_s"] = serde_json::json!(elapsed_s);
        println!("{v}");
    } else {
        println!(
            "{} test sentences, {} frames ({}) dubbed with their own phones; the mask covers {:.1}% of a frame, {} pixels changed outside it",
            report.sentences,
            report.frames,
            if report.tracked { "tracked" } else { "true landmarks projected" },
            100.0 * report.masked_share,
            report.changed_outside_mask
        );
        println!(
            "{:<8} {:>13} {:>15} {:>11}",
            "", "mouth_lmd_px", "mouth_psnr_db", "mouth_ssim"
        );
        for r in &report.rows {
            println!(
                "{:<8} {:>13.3} {:>15.2} {:>11.4}",
                r.method, r.mouth_lmd_px, r.mouth_psnr_db, r.mouth_ssim
            );
        }
        println!("({elapsed_s:.1} s)");
    }
    Ok(())
}
