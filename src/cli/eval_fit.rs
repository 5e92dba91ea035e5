//! `mouthpiece eval fit MODEL CORPUS [--perturb P] [--perturb-style normal|menpofit] [--seed S]
//! [--json]`: fitting error from perturbed true landmarks on the corpus's test sentences.

use super::fit::FitFlags;
use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::eval::fit as evaluate;
use mouthpiece::fit::Fitter;
use mouthpiece::model::AppearanceModel;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalFitArgs {
    /// The model file.
    pub model: PathBuf,
    /// The corpus: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// Relative size of the random similarity that makes each start (see --perturb-style).
    #[arg(long, default_value_t = 0.05)]
    pub perturb: f64,
    /// How starts are made: `normal` moves the true landmarks by a similarity with normal
    /// noise (scale, rotation in rad and translation in box sides, each with s.d. P);
    /// `menpofit` puts the model's mean shape in the true landmarks' box and moves it with
    /// menpofit 0.7's uniform noise (rotation in ±P·180°, translation in ±P of the box, about
    /// the box's centre; `src/fit/init.rs` says how it differs from menpofit's own starts).
    #[arg(long, value_enum, default_value_t = PerturbStyleArg::Normal)]
    pub perturb_style: PerturbStyleArg,
    /// Seed of the perturbations (and of a built-in corpus).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Fit at most this many frames (evenly spaced over the test sentences).
    #[arg(long)]
    pub max_frames: Option<usize>,
    /// Also list every frame's outcome (`per_frame` in the JSON: sentence, frame, error,
    /// residual, iterations, …); without `--json`, the diverged and flagged frames.
    #[arg(long)]
    pub per_frame: bool,
    /// Draw each diverged frame with its true (green) and fitted (red) landmarks into this
    /// folder as PNG.
    #[arg(long)]
    pub draw_diverged: Option<PathBuf>,
    #[command(flatten)]
    pub flags: FitFlags,
    /// Print one JSON object (`mean_error_px`, `median_error_px`, `mean_error_nie`,
    /// `diverged`, `ms_per_fit`, …).
    #[arg(long)]
    pub json: bool,
}

/// `--perturb-style`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PerturbStyleArg {
    /// The true landmarks moved by a similarity with normal noise.
    Normal,
    /// The mean shape in the true landmarks' box, moved as menpofit moves it.
    Menpofit,
}

impl From<PerturbStyleArg> for mouthpiece::fit::init::PerturbStyle {
    fn from(a: PerturbStyleArg) -> Self {
        match a {
            PerturbStyleArg::Normal => Self::Normal,
            PerturbStyleArg::Menpofit => Self::Menpofit,
        }
    }
}

/// Marks each landmark of `shape` with a 3×3 cross of `colour` (clipped to the image).
fn mark(img: &mut image::RgbImage, shape: &mouthpiece::Shape, colour: [u8; 3]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    for p in &shape.points {
        if !p.x.is_finite() || !p.y.is_finite() {
            continue;
        }
        let (x, y) = (p.x.round() as i64, p.y.round() as i64);
        for (dx, dy) in [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)] {
            let (u, v) = (x + dx, y + dy);
            if u >= 0 && v >= 0 && u < w && v < h {
                img.put_pixel(u as u32, v as u32, image::Rgb(colour));
            }
        }
    }
}

pub fn run(a: EvalFitArgs) -> Result<()> {
    let model = AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    let fitter = Fitter::new(&model, a.flags.options()?)?;
    let (r, per) = evaluate::evaluate(
        &fitter,
        corpus.as_ref(),
        a.perturb,
        a.perturb_style.into(),
        a.seed,
        a.max_frames,
    )?;
    let bad = |e: &evaluate::FrameError| !(e.error_nie <= evaluate::DIVERGED_NIE);
    if let Some(dir) = &a.draw_diverged {
        mouthpiece::output::create_folder(dir)
            .with_context(|| format!("creating {}", dir.display()))?;
        for e in per.iter().filter(|e| bad(e)) {
            let sent = corpus.load(e.sentence)?;
            let mut img = sent.frames[e.frame].clone();
            mark(&mut img, &sent.shapes[e.frame], [0, 255, 0]);
            mark(&mut img, &e.shape, [255, 0, 0]);
            mouthpiece::output::check_safe_name(&e.sentence_id)
                .context("a drawing of --draw-diverged is named after its sentence id")?;
            let p = dir.join(format!("{}_{:04}.png", e.sentence_id, e.frame));
            mouthpiece::media::write_png(&p, &img)?;
        }
    }
    if a.json {
        let mut v = serde_json::to_value(&r)?;
        v["method"] = serde_json::to_value(fitter.options().method)?;
        if a.per_frame {
            v["per_frame"] = serde_json::to_value(&per)?;
        }
        println!("{v}");
    } else {
        println!(
            "{} frames: mean {:.3} px, median {:.3} px, {:.4} of the eye-corner distance; {} diverged ({:.1}%); {:.1}% flagged, {:.1}% not converged, {} recovered by the fallback; {:.1} ms a fit (started {:.2} px off)",
            r.frames,
            r.mean_error_px,
            r.median_error_px,
            r.mean_error_nie,
            r.diverged_frames,
            100.0 * r.diverged,
            100.0 * r.flagged,
            100.0 * r.not_converged,
            r.recovered_frames,
            r.ms_per_fit,
            r.mean_initial_error_px
        );
        if a.per_frame {
            for e in per.iter().filter(|e| bad(e) || !e.ok) {
                println!(
                    "  {} frame {}: {:.2} px ({:.3}) from {:.2} px, residual {:.3}, {} iterations{}{}",
                    e.sentence_id,
                    e.frame,
                    e.error_px,
                    e.error_nie,
                    e.initial_px,
                    e.residual,
                    e.iterations,
                    if bad(e) { ", diverged" } else { "" },
                    if e.ok { "" } else { ", flagged" }
                );
            }
        }
    }
    Ok(())
}
