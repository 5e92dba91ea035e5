//! `mouthpiece train CORPUS -o MODEL`: fit the appearance model to a corpus's train split and,
//! when the corpus has alignments, the phone models (`PHMD`) and the duration model (`DURN`)
//! on the train frames projected into it, all in the one model file.

use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::animate::{train_speech, AnimateError, PhoneModelOptions, SpeechTrainReport};
use mouthpiece::container::Container;
use mouthpiece::corpus::CorpusSource;
use mouthpiece::model::{AppearanceModel, TrainOptions};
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
    /// Keep exactly this many shape modes (at most those of non-zero variance) instead of
    /// --sub-variance's.
    #[arg(long)]
    pub shape_modes: Option<usize>,
    /// Keep exactly this many texture modes (at most those of non-zero variance) instead of
    /// --sub-variance's.
    #[arg(long)]
    pub texture_modes: Option<usize>,
    /// Reference-frame pixels (three texture values each) [default: three for each pixel the
    /// training faces cover, 500 to 6000; as many as they cover where 6000 is under 1.5 times
    /// that].
    #[arg(long)]
    pub pixels: Option<usize>,
    /// Train on at most N frames, drawn at random with --seed.
    #[arg(long)]
    pub max_images: Option<usize>,
    /// Seed for --max-images and for a built-in corpus.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Photometric normalisation of the textures.
    #[arg(long)]
    pub normalise_light: bool,
    /// Sub-phone states per phone model (onset, middle, offset).
    #[arg(long, default_value_t = PhoneModelOptions::default().states)]
    pub states: usize,
    /// Fewest frames a phone-model cluster may hold.
    #[arg(long, default_value_t = PhoneModelOptions::default().min_count)]
    pub min_count: usize,
    /// Weight of the decision trees' MDL penalty (smaller grows bigger trees).
    #[arg(long, default_value_t = PhoneModelOptions::default().mdl_factor)]
    pub mdl_factor: f64,
    /// Factor on the static precision of the closure state of /p b m/ when generating.
    #[arg(long, default_value_t = PhoneModelOptions::default().closure_precision_gain)]
    pub closure_gain: f64,
    /// Strength (frames) of the prior shrinking each phone cluster's variances towards the
    /// pooled within-cluster variance; 0 keeps the maximum-likelihood variances.
    #[arg(long, default_value_t = PhoneModelOptions::default().var_prior_frames)]
    pub var_prior: f64,
    /// Keep the appearance model already in --output and (re)train only the phone and
    /// duration models on it (the corpus must be the one it was trained on).
    #[arg(long)]
    pub speech_only: bool,
    /// Do not adapt the acoustic model to the corpus's voice (by default, when the train
    /// sentences have audio and text, the adapted model is stored for align/animate/track).
    #[arg(long)]
    pub no_adapt_voice: bool,
    /// Print one JSON object (the model's info, `train_s` and `speech`).
    #[arg(long)]
    pub json: bool,
}

fn phone_options(args: &TrainArgs) -> PhoneModelOptions {
    PhoneModelOptions {
        states: args.states,
        min_count: args.min_count,
        mdl_factor: args.mdl_factor,
        closure_precision_gain: args.closure_gain,
        var_prior_frames: args.var_prior,
        ..PhoneModelOptions::default()
    }
}

/// Trains the speech models on `model` and writes all sections into `file`; `None` when the
/// corpus has no aligned train sentence, or (with a warning on stderr, unless `--speech-only`
/// asked for nothing else) when its aligned frames are too few for phone models: the
/// appearance model alone is written then. Training's notes on thin data go to stderr too.
fn speech_sections(
    model: AppearanceModel,
    corpus: &dyn CorpusSource,
    args: &TrainArgs,
    file: &mut Container,
) -> Result<Option<SpeechTrainReport>> {
    match train_speech(model, corpus, &phone_options(args)) {
        Ok((head, report)) => {
            for w in &report.warnings {
                super::progress::warning(&format!("phone models: {w}"));
            }
            head.write_sections(file);
            Ok(Some(report))
        }
        Err(AnimateError::NoTrainingData) => Ok(None),
        Err(e @ AnimateError::TooLittleData(_)) if !args.speech_only => {
            super::progress::warning(&format!(
                "{e}; {} keeps the appearance model only (fit, track, encode work; say and animate need phone models: add aligned sentences and `train --speech-only`)",
                args.output.display()
            ));
            Ok(None)
        }
        Err(e) => Err(e).context("training the phone models"),
    }
}

/// Adapts the acoustic model to the corpus's voice and stores it in `file`.
fn voice_section(
    corpus: &dyn CorpusSource,
    args: &TrainArgs,
    file: &mut Container,
) -> Result<Option<mouthpiece::speech::adapt::TalkerAdaptReport>> {
    use mouthpiece::speech::adapt::{adapted_section, AdaptOptions, ADAPTED_SECTION};
    if args.no_adapt_voice {
        return Ok(None);
    }
    let fe = mouthpiece::phonetics::Frontend::builtin();
    let base = mouthpiece::speech::AcousticModel::builtin();
    match super::align::adapt_to_corpus(corpus, &base, &fe, &AdaptOptions::default())
        .context("adapting the acoustic model to the corpus's voice")?
    {
        Some((m, report)) => {
            file.put(ADAPTED_SECTION, adapted_section(&m));
            Ok(Some(report))
        }
        None => Ok(None),
    }
}

fn voice_json(r: &Option<mouthpiece::speech::adapt::TalkerAdaptReport>) -> serde_json::Value {
    match r {
        Some(r) => serde_json::json!({
            "recordings": r.recordings,
            "passes": r.passes,
            "skipped": r.skipped,
            "mean_shift_sd": r.last.as_ref().map(|l| l.mean_shift_sd),
        }),
        None => serde_json::Value::Null,
    }
}

fn speech_summary(r: &Option<SpeechTrainReport>) -> String {
    match r {
        Some(r) => format!(
            "phone models on {} ({} frames, {} clusters); durations from {}{}",
            super::count(r.sentences, "sentence"),
            r.frames,
            r.phone_models.clusters,
            super::count(r.duration_sentences, "sentence"),
            match r.duration_skipped {
                0 => String::new(),
                n => format!(
                    " ({} skipped: without text or a words tier, or with phones that do not \
                     read as their text)",
                    super::count(n, "sentence")
                ),
            }
        ),
        None => "no alignments in the corpus: no phone models (say/animate need them)".into(),
    }
}

fn run_speech_only(args: &TrainArgs) -> Result<()> {
    let corpus = super::open_corpus(&args.corpus, args.seed)?;
    let model = AppearanceModel::load(&args.output)
        .with_context(|| format!("loading {} (--speech-only)", args.output.display()))?;
    let start = std::time::Instant::now();
    let mut file = Container::new();
    model.write_sections(&mut file);
    let report = speech_sections(model, corpus.as_ref(), args, &mut file)?;
    if report.is_none() {
        bail!("{}: no train sentence has an alignment", args.corpus);
    }
    let voice = voice_section(corpus.as_ref(), args, &mut file)?;
    file.save(&args.output)
        .with_context(|| format!("saving {}", args.output.display()))?;
    let train_s = start.elapsed().as_secs_f64();
    if args.json {
        println!(
            "{}",
            serde_json::json!({"model": args.output.display().to_string(), "train_s": train_s, "speech": report, "voice_adaptation": voice_json(&voice)})
        );
    } else {
        eprintln!(
            "{} in {train_s:.1} s -> {}",
            speech_summary(&report),
            args.output.display()
        );
    }
    Ok(())
}

/// The acoustic model a talker's model file carries (adapted to their voice by `train`), or
/// the shipped one when it has none.
pub fn acoustic_model_of(path: &std::path::Path) -> Result<mouthpiece::speech::AcousticModel> {
    Ok(mouthpiece::speech::adapt::acoustic_model_of_file(path)?)
}

pub fn run(args: TrainArgs) -> Result<()> {
    if !(args.variance > 0.0 && args.variance <= 1.0) {
        bail!("--variance {} must be in (0, 1]", args.variance);
    }
    if !(args.sub_variance > 0.0 && args.sub_variance <= 1.0) {
        bail!("--sub-variance {} must be in (0, 1]", args.sub_variance);
    }
    if args.speech_only {
        return run_speech_only(&args);
    }
    let corpus = super::open_corpus(&args.corpus, args.seed)?;
    let opts = TrainOptions {
        modes: args.modes,
        variance: args.variance,
        sub_variance: args.sub_variance,
        shape_modes: args.shape_modes,
        texture_modes: args.texture_modes,
        pixels: args.pixels,
        max_images: args.max_images,
        seed: args.seed,
        normalise_light: args.normalise_light,
    };
    let bar = super::Progress::new("sampling textures", 0, args.json);
    let start = std::time::Instant::now();
    let model = AppearanceModel::train_with_progress(corpus.as_ref(), &opts, &|done, total| {
        bar.set(done, total)
    })
    .with_context(|| format!("training on {}", args.corpus))?;
    bar.finish();
    let train_s = start.elapsed().as_secs_f64();
    let info = model.info();
    // A fresh file: sections of other stages in an old file were made from another model.
    let mut file = Container::new();
    model.write_sections(&mut file);
    let speech_start = std::time::Instant::now();
    let speech = speech_sections(model, corpus.as_ref(), &args, &mut file)?;
    let voice = voice_section(corpus.as_ref(), &args, &mut file)?;
    let speech_s = speech_start.elapsed().as_secs_f64();
    file.save(&args.output)
        .with_context(|| format!("saving {}", args.output.display()))?;
    if args.json {
        let mut v = serde_json::to_value(&info)?;
        v["train_s"] = serde_json::json!(train_s);
        v["speech_train_s"] = serde_json::json!(speech_s);
        v["speech"] = serde_json::to_value(&speech)?;
        v["voice_adaptation"] = voice_json(&voice);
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
        match &speech {
            Some(_) => eprintln!("{} in {speech_s:.1} s", speech_summary(&speech)),
            None => eprintln!("{}", speech_summary(&speech)),
        }
        if let Some(v) = &voice {
            eprintln!(
                "acoustic model adapted to the voice on {} ({})",
                super::count(v.recordings, "recording"),
                super::count(v.passes, "pass")
            );
        }
    }
    Ok(())
}
