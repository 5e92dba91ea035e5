//! `mouthpiece eval align`: phone-boundary error of forced alignment against reference
//! labels — for one recording (`--audio --reference --text`), or for a corpus's test
//! sentences before and after adapting to the talker on its train sentences (`--adapt`).

use super::read_labels;
use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::corpus::Split;
use mouthpiece::eval::alignment::{boundary_errors, summarise, BoundaryError, BoundaryStats};
use mouthpiece::phonetics::{Alignment, Frontend};
use mouthpiece::speech::adapt::{adapt_to_talker, AdaptOptions, Recording};
use mouthpiece::speech::{AcousticModel, AlignOptions, Aligner};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalAlignArgs {
    /// A corpus whose test sentences have audio, text and alignments (`builtin[:N]` or a
    /// folder); or leave it out and give --audio, --reference and the text.
    pub corpus: Option<String>,
    /// One recording to align.
    #[arg(long, requires = "reference")]
    pub audio: Option<PathBuf>,
    /// Its reference labels (hand alignment).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    #[command(flatten)]
    pub transcript: super::align::TranscriptFlags,
    #[command(flatten)]
    pub labels: super::LabelFlags,
    #[command(flatten)]
    pub acoustic: super::align::AcousticFlags,
    /// Also adapt to the talker on the corpus's train sentences and evaluate again.
    #[arg(long)]
    pub adapt: bool,
    /// MAP prior weight for --adapt, in frames.
    #[arg(long, default_value_t = AdaptOptions::default().tau)]
    pub tau: f64,
    /// Align → re-estimate rounds for --adapt.
    #[arg(long, default_value_t = AdaptOptions::default().passes)]
    pub passes: usize,
    /// With --audio: also draw the waveform, spectrogram and both label tiers to this PNG.
    #[arg(long)]
    pub figure: Option<PathBuf>,
    /// Align at most this many test sentences.
    #[arg(long)]
    pub sentences: Option<usize>,
    /// Seed of a built-in corpus.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn stats_json(s: &BoundaryStats) -> serde_json::Value {
    serde_json::to_value(s).unwrap_or_default()
}

fn print_stats(label: &str, s: &BoundaryStats) {
    eprintln!(
        "{label:<12} {:>4} boundaries ({} unmatched): mean {:5.1} ms, median {:5.1} ms, bias {:+5.1} ms, within 10/20/25 ms {:3.0}% {:3.0}% {:3.0}%",
        s.boundaries,
        s.unmatched,
        s.mean_abs_s * 1e3,
        s.median_abs_s * 1e3,
        s.bias_s * 1e3,
        s.within_10ms * 100.0,
        s.within_20ms * 100.0,
        s.within_25ms * 100.0
    );
}

pub fn run(a: EvalAlignArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let base = a.acoustic.load()?;
    let fe = a.transcript.frontend()?;
    match (&a.corpus, &a.audio) {
        (None, Some(audio)) => {
            let reference = a.reference.as_ref().context("--reference is needed")?;
            let Some(text) = a.transcript.text()? else {
                bail!("give the recording's words: --text \"…\" or --transcript FILE");
            };
            let hand = read_labels(reference, &a.labels.options()?)?;
            let r =
                super::align::align_file(audio, &text, &fe, base, a.transcript.align_options())?;
            let errors = boundary_errors(&hand, &r.alignment);
            let s = summarise(&errors);
            if let Some(fig) = &a.figure {
                let au = mouthpiece::speech::audio::read_speech(audio)?;
                let name = audio
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                mouthpiece::eval::alignment::draw_alignment_figure(
                    &au,
                    &[("hand", &hand), ("ours", &r.alignment)],
                    &format!(
                        "{name}: hand labels (red) and mouthpiece align (blue); mean boundary error {:.1} ms",
                        s.mean_abs_s * 1e3
                    ),
                    fig,
                )?;
            }
            if a.json {
                println!(
                    "{}",
                    serde_json::json!({
                        "audio": audio.display().to_string(),
                        "stats": stats_json(&s),
                        "boundaries": errors.iter().map(error_json).collect::<Vec<_>>(),
                        "confidence": r.confidence,
                        "elapsed_s": start.elapsed().as_secs_f64(),
                    })
                );
            } else {
                for e in &errors {
                    eprintln!(
                        "{:>8.3} s  {:>3}|{:<3} {:+6.1} ms{}",
                        e.reference_s,
                        e.left.name(),
                        e.right.name(),
                        e.error_s * 1e3,
                        if e.matched {
                            ""
                        } else {
                            "  (phones not matched)"
                        }
                    );
                }
                print_stats("alignment", &s);
            }
            Ok(())
        }
        (Some(spec), None) => run_corpus(&a, spec, base, &fe, start),
        (Some(_), Some(_)) => bail!("give a corpus or --audio, not both"),
        (None, None) => bail!("give a corpus, or --audio with --reference and the text"),
    }
}

fn error_json(e: &BoundaryError) -> serde_json::Value {
    serde_json::json!({
        "left": e.left.name(),
        "right": e.right.name(),
        "reference_s": e.reference_s,
        "error_s": e.error_s,
        "matched": e.matched,
    })
}

fn evaluate(
    model: &AcousticModel,
    test: &[(Recording, Option<Alignment>)],
    options: &AlignOptions,
) -> Result<(BoundaryStats, f64)> {
    use rayon::prelude::*;
    let aligner = Aligner::new(model.clone(), options.clone());
    let per: Vec<Result<(Vec<BoundaryError>, f64)>> = test
        .par_iter()
        .filter_map(|(rec, reference)| reference.as_ref().map(|r| (rec, r)))
        .map(|(rec, reference)| {
            let r = aligner.align_words(&rec.audio, &rec.words, &rec.name)?;
            Ok((boundary_errors(reference, &r.alignment), r.confidence))
        })
        .collect();
    let mut all = Vec::new();
    let mut conf = Vec::new();
    for p in per {
        let (e, c) = p?;
        all.extend(e);
        conf.push(c);
    }
    let mean_conf = conf.iter().sum::<f64>() / conf.len().max(1) as f64;
    Ok((summarise(&all), mean_conf))
}

fn run_corpus(
    a: &EvalAlignArgs,
    spec: &str,
    base: AcousticModel,
    fe: &Frontend,
    start: std::time::Instant,
) -> Result<()> {
    let corpus = super::open_corpus(spec, a.seed)?;
    let test = super::align::corpus_recordings(corpus.as_ref(), Split::Test, fe, a.sentences)?;
    anyhow::ensure!(
        test.iter().any(|t| t.1.is_some()),
        "{spec}: no test sentence has audio, text and an alignment to compare with"
    );
    let (before, conf_before) = evaluate(&base, &test, &a.transcript.align_options())?;
    if !a.json {
        print_stats("base model", &before);
    }
    let mut after = None;
    let mut adapt_json = serde_json::Value::Null;
    if a.adapt {
        let train: Vec<Recording> =
            super::align::corpus_recordings(corpus.as_ref(), Split::Train, fe, None)?
                .into_iter()
                .map(|r| r.0)
                .collect();
        anyhow::ensure!(
            !train.is_empty(),
            "{spec}: no train sentence has audio and text to adapt on"
        );
        let (adapted, report) = adapt_to_talker(
            &base,
            &train,
            &AdaptOptions {
                tau: a.tau,
                passes: a.passes,
                edge_silence: a.transcript.edge_silence,
            },
            &|_, _| {},
        )?;
        let (s, c) = evaluate(&adapted, &test, &a.transcript.align_options())?;
        if !a.json {
            print_stats("adapted", &s);
            eprintln!(
                "adapted on {} train recordings in {} passes; means moved {:.2} s.d. on average",
                report.recordings,
                report.passes,
                report.last.as_ref().map_or(0.0, |r| r.mean_shift_sd)
            );
        }
        adapt_json = serde_json::json!({
            "recordings": report.recordings,
            "passes": report.passes,
            "skipped": report.skipped,
            "mean_shift_sd": report.last.as_ref().map(|r| r.mean_shift_sd),
        });
        after = Some((s, c));
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "corpus": spec,
                "test_sentences": test.len(),
                "base": stats_json(&before),
                "base_confidence": conf_before,
                "adapted": after.as_ref().map(|(s, _)| stats_json(s)),
                "adapted_confidence": after.as_ref().map(|(_, c)| *c),
                "adaptation": adapt_json,
                "elapsed_s": start.elapsed().as_secs_f64(),
            })
        );
    }
    Ok(())
}
