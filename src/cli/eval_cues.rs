//! `mouthpiece eval cues --audio X --reference LABELS --text "…"`: how often our mouth cues
//! show the shape Rhubarb Lip Sync's own rules give the reference (hand) alignment, frame by
//! frame — from the reference alignment itself, from the audio with its text, and from the
//! audio alone.

use super::read_labels;
use anyhow::Result;
use clap::Args;
use mouthpiece::animate::cues::ShapeSet;
use mouthpiece::eval::cues::{frame_agreement, rhubarb_reference};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalCuesArgs {
    /// The recording.
    #[arg(long)]
    pub audio: PathBuf,
    /// Its reference (hand) alignment.
    #[arg(long)]
    pub reference: PathBuf,
    /// What is said (for the forced-alignment row; `-`: read it from standard input).
    #[arg(long, conflicts_with = "text_file")]
    pub text: Option<String>,
    /// A file holding what is said (`-`: standard input).
    #[arg(long, value_name = "FILE")]
    pub text_file: Option<PathBuf>,
    #[command(flatten)]
    pub labels: super::LabelFlags,
    /// The extended shapes in use.
    #[arg(long, default_value = "GHX")]
    pub extended_shapes: String,
    /// For the audio-only row: an ARPA phone n-gram to recognise with (as `cues
    /// --phone-lm`), to measure your own LM. Default: the shipped trigram.
    #[arg(long, value_name = "FILE")]
    pub phone_lm: Option<PathBuf>,
    #[command(flatten)]
    pub self_adapt: super::cues::SelfAdaptFlag,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvalCuesArgs) -> Result<()> {
    let shapes: ShapeSet = a.extended_shapes.parse()?;
    let phone_lm = super::cues::phone_lm_of(a.phone_lm.as_deref())?;
    let hand = read_labels(&a.reference, &a.labels.options()?)?;
    let audio = mouthpiece::speech::audio::read_speech(&a.audio)?;
    let duration_s = audio.duration_s();
    let duration_cs = (duration_s * 100.0 + 1e-6).floor() as u32;
    let reference = rhubarb_reference(&hand, duration_cs, &shapes);
    let fe = mouthpiece::phonetics::Frontend::builtin();
    let none = super::Reporter::none();
    let mut rows = vec![(
        "reference alignment",
        super::cues::cues_of(&hand, duration_s, &shapes),
    )];
    if let Some(t) = &super::text_input::text_from(a.text.as_deref(), a.text_file.as_deref())? {
        let (al, d, _) = super::cues::phones_of(
            &a.audio,
            Some(t),
            &fe,
            super::cues::Hearing::builtin(),
            Default::default(),
            &a.labels,
            &none,
        )?;
        rows.push(("audio and text", super::cues::cues_of(&al, d, &shapes)));
    }
    let (al, d, _) = super::cues::phones_of(
        &a.audio,
        None,
        &fe,
        super::cues::Hearing {
            model: mouthpiece::speech::AcousticModel::builtin(),
            phone_lm,
            recognise: a.self_adapt.options(),
        },
        Default::default(),
        &a.labels,
        &none,
    )?;
    rows.push(("audio only", super::cues::cues_of(&al, d, &shapes)));
    let results: Vec<(&str, f64, f64)> = rows
        .iter()
        .map(|(name, track)| {
            let (all, basic) = frame_agreement(track, &reference);
            (*name, all, basic)
        })
        .collect();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "audio": a.audio.display().to_string(),
                "frames": reference.len(),
                "rows": results.iter().map(|(n, all, basic)| serde_json::json!({
                    "from": n, "agreement": all, "agreement_basic": basic,
                })).collect::<Vec<_>>(),
            })
        );
    } else {
        for (n, all, basic) in &results {
            eprintln!(
                "{n:<20} {:5.1}% of {} frames ({:.1}% counting basic shapes only)",
                all * 100.0,
                reference.len(),
                basic * 100.0
            );
        }
    }
    Ok(())
}
