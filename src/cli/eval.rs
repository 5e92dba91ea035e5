//! `mouthpiece eval …`: the evaluations, one subcommand each.
//!
//! - `eval synthesis MODEL CORPUS`: every trajectory generator against the held-out truth.
//! - `eval stream MODEL CORPUS`: streaming MLPG against offline, per look-ahead.
//! - `eval dub MODEL CORPUS`: self-reenactment of the test sentences by `dub`.
//! - `eval reconstruction MODEL CORPUS`: held-out faces from their landmarks, per mode count.

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use mouthpiece::animate::{project_sentences, TalkingHead};
use mouthpiece::corpus::Split;
use mouthpiece::eval::synthesis::{bilabial_max_aperture_px, evaluate, EvalRow, EvalSentence};
use mouthpiece::geometry::landmarks::apertures_px;
use mouthpiece::phonetics::Alignment;
use mouthpiece::FrameParams;
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum EvalCommand {
    /// MLPG, steps and spline against the projected frames of the corpus's test sentences.
    Synthesis(SynthesisArgs),
    /// Rate against quality for every codec mode on the corpus's test sentences.
    Codec(super::eval_codec::EvalCodecArgs),
    /// The paper's Figure 4: combined modes for 70/90/92/95% of the variance vs images.
    Modes(super::eval_figures::EvalModesArgs),
    /// The paper's Figure 5: the objective observer's level for resynthesis vs modes.
    Quality(super::eval_figures::EvalQualityArgs),
    /// Fitting error from perturbed true landmarks on the test sentences.
    Fit(super::eval_fit::EvalFitArgs),
    /// Held-out faces reproduced from their true landmarks, per mode count: the texture model
    /// alone and the combined model, luma PSNR over the landmarks' mesh.
    Reconstruction(super::eval_reconstruction::EvalReconstructionArgs),
    /// Forced-alignment boundary error against reference labels (a recording or a corpus).
    Align(super::eval_align::EvalAlignArgs),
    /// Mouth cues against the shapes Rhubarb's rules give a reference alignment.
    Cues(super::eval_cues::EvalCuesArgs),
    /// Streaming MLPG against offline on the test sentences, per look-ahead.
    Stream(super::eval_stream::EvalStreamArgs),
    /// Self-reenactment: test sentences dubbed with their own phones against their frames.
    Dub(super::eval_dub::EvalDubArgs),
}

/// Runs one `eval` subcommand.
pub fn run(cmd: EvalCommand) -> Result<()> {
    match cmd {
        EvalCommand::Synthesis(a) => run_synthesis(a),
        EvalCommand::Codec(a) => super::eval_codec::run(a),
        EvalCommand::Modes(a) => super::eval_figures::run_modes(a),
        EvalCommand::Quality(a) => super::eval_figures::run_quality(a),
        EvalCommand::Fit(a) => super::eval_fit::run(a),
        EvalCommand::Reconstruction(a) => super::eval_reconstruction::run(a),
        EvalCommand::Align(a) => super::eval_align::run(a),
        EvalCommand::Cues(a) => super::eval_cues::run(a),
        EvalCommand::Stream(a) => super::eval_stream::run(a),
        EvalCommand::Dub(a) => super::eval_dub::run(a),
    }
}

#[derive(Args, Debug)]
pub struct SynthesisArgs {
    /// The model file (with phone models).
    pub model: PathBuf,
    /// The corpus whose test sentences are the truth: a folder or `builtin[:N]`.
    pub corpus: String,
    /// Seed of a built-in corpus (the one the model was trained with).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Skip rendering (no PSNR; faster).
    #[arg(long)]
    pub no_render: bool,
    /// Print one JSON object (`rows`, `truth_bilabial_max_aperture_px`, counts).
    #[arg(long)]
    pub json: bool,
}

/// The talking head in `model` and the test sentences of `corpus` with an alignment,
/// projected into it (an error when there are none).
pub(super) fn head_and_test_sentences(
    model: &std::path::Path,
    corpus: &str,
    seed: u64,
) -> Result<(TalkingHead, Vec<mouthpiece::animate::ProjectedSentence>)> {
    let head = TalkingHead::load(model)?;
    let source = super::open_corpus(corpus, seed)?;
    let test = project_sentences(&head.model, source.as_ref(), Split::Test)
        .with_context(|| format!("projecting the test sentences of {corpus}"))?;
    anyhow::ensure!(
        !test.is_empty(),
        "{corpus}: no test sentence with an alignment to evaluate on"
    );
    Ok((head, test))
}

fn run_synthesis(a: SynthesisArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let (head, test) = head_and_test_sentences(&a.model, &a.corpus, a.seed)?;
    let fps = head.fps();
    let pose = head.model.mean_pose();
    let model = &head.model;
    let shape_of = |c: &nalgebra::DVector<f64>| model.shape_of(c, &pose);
    let render = |c: &nalgebra::DVector<f64>| model.render(&FrameParams { pose, c: c.clone() });
    let sentences: Vec<EvalSentence> = test
        .iter()
        .map(|s| EvalSentence {
            alignment: &s.alignment,
            truth_c: &s.c,
        })
        .collect();
    let rows: Vec<EvalRow> = evaluate(
        &head.phones,
        &sentences,
        fps,
        &shape_of,
        if a.no_render { None } else { Some(&render) },
    );
    // The truth's own closure: projected real frames need not close to exactly 0 px.
    let als: Vec<&Alignment> = test.iter().map(|s| &s.alignment).collect();
    let truth_ap: Vec<Vec<f64>> = test
        .iter()
        .map(|s| apertures_px(&s.c.iter().map(shape_of).collect::<Vec<_>>()))
        .collect();
    let truth_bilabial = bilabial_max_aperture_px(&als, &truth_ap, fps);
    // And of the corpus's own landmarks, before projection into the model.
    let landmark_ap: Vec<Vec<f64>> = test
        .iter()
        .map(|s| s.landmark_aperture_px.clone())
        .collect();
    let landmark_bilabial = bilabial_max_aperture_px(&als, &landmark_ap, fps);
    let frames: usize = test.iter().map(|s| s.c.len()).sum();
    let bilabials = test
        .iter()
        .map(|s| {
            s.alignment
                .segments
                .iter()
                .filter(|x| {
                    matches!(
                        x.phone,
                        mouthpiece::Phone::P | mouthpiece::Phone::B | mouthpiece::Phone::M
                    )
                })
                .count()
        })
        .sum::<usize>();
    let elapsed_s = start.elapsed().as_secs_f64();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "model": a.model.display().to_string(),
                "corpus": a.corpus,
                "test_sentences": test.len(),
                "test_frames": frames,
                "bilabial_segments": bilabials,
                "n_modes": head.phones.n_modes(),
                "rows": rows,
                "truth_bilabial_max_aperture_px": truth_bilabial,
                "landmarks_bilabial_max_aperture_px": landmark_bilabial,
                "elapsed_s": elapsed_s,
            })
        );
    } else {
        println!(
            "{} test sentences, {frames} frames, {bilabials} /p b m/ segments, {} modes",
            test.len(),
            head.phones.n_modes()
        );
        println!(
            "{:<8} {:>8} {:>13} {:>14} {:>9} {:>17}",
            "", "rmse_c", "mouth_lmd_px", "aperture_corr", "psnr_db", "bilabial_max_px"
        );
        for r in &rows {
            println!(
                "{:<8} {:>8.3} {:>13.3} {:>14.3} {:>9.2} {:>17.3}",
                r.generator,
                r.rmse_c,
                r.mouth_lmd_px,
                r.aperture_corr,
                r.psnr_db,
                r.bilabial_max_aperture_px
            );
        }
        println!(
            "truth (projected) bilabial_max_px {truth_bilabial:.3}, corpus landmarks {landmark_bilabial:.3}   ({elapsed_s:.1} s)"
        );
    }
    Ok(())
}
