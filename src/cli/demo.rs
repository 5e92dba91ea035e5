//! `mouthpiece demo`: the whole pipeline on the built-in talker, in one folder — train the
//! appearance and speech models, resynthesise a held-out sentence, then speak the paper's test
//! sentence from text.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::animate::{train_speech, Generator, PhoneModelOptions};
use mouthpiece::corpus::synth::{voice, BuiltinCorpus, TalkerConfig, PAPER_TEST_SENTENCE};
use mouthpiece::corpus::{CorpusSource, Split};
use mouthpiece::eval::codec::{rate_quality, RateOptions};
use mouthpiece::eval::contact_sheet::write_phone_sheet;
use mouthpiece::eval::metrics;
use mouthpiece::media;
use mouthpiece::model::{AppearanceModel, TrainOptions};
use mouthpiece::phonetics::Frontend;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Folder for everything the demo writes (`-o`/`--output` as in every other command).
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "out",
        default_value = "demo"
    )]
    pub out: PathBuf,
    /// Sentences of the built-in talker (the default gives about 5,000 frames).
    #[arg(long, default_value_t = mouthpiece::corpus::synth::DEFAULT_SENTENCES)]
    pub sentences: usize,
    /// Frames the appearance model is trained on (drawn at random from the train split).
    #[arg(long, default_value_t = 2000)]
    pub max_images: usize,
    /// Seed of the built-in talker and of the training draw.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Video format of the outputs: `mp4` (needs ffmpeg; falls back to y4m + wav) or `y4m`.
    #[arg(long, default_value = "mp4")]
    pub format: String,
    /// Print one JSON object with the figures.
    #[arg(long)]
    pub json: bool,
}

fn step(json: bool, msg: &str) {
    if !json {
        eprintln!("==> {msg}");
    }
}

/// Writes a video, printing the ffmpeg fallback note; returns the paths.
fn write(
    out: &Path,
    frames: &[image::RgbImage],
    fps: f64,
    audio: Option<&media::Audio>,
) -> Result<Vec<PathBuf>> {
    let w = media::write_video(out, frames, fps, audio)
        .with_context(|| format!("writing {}", out.display()))?;
    if let Some(why) = w.fallback_reason {
        eprintln!("    note: {why}");
    }
    Ok(w.paths)
}

pub fn run(a: DemoArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let ext = match a.format.as_str() {
        "mp4" | "y4m" | "webm" => a.format.clone(),
        other => anyhow::bail!("--format {other:?} (expected mp4, webm or y4m)"),
    };
    mouthpiece::output::create_folder(&a.out)
        .with_context(|| format!("creating {}", a.out.display()))?;

    step(
        a.json,
        &format!(
            "the built-in talker: {} sentences (seed {})",
            a.sentences, a.seed
        ),
    );
    let corpus = BuiltinCorpus::try_new(TalkerConfig {
        sentences: a.sentences,
        seed: a.seed,
        ..Default::default()
    })?;
    let fps = corpus.info().frame_rate;
    let n_train = corpus.split_indices(Split::Train).len();
    let n_test = corpus.split_indices(Split::Test).len();

    step(
        a.json,
        &format!(
            "training the appearance model on {} of {} frames",
            a.max_images.min(corpus.total_frames()),
            corpus.total_frames()
        ),
    );
    // 99.5% per sub-model and combined: at the paper's 95% the shape model keeps 4 modes and
    // even the projected truth leaves the lips 2 px open in /p b m/ (measured by `eval
    // synthesis`); 99.5% keeps the closures.
    let opts = TrainOptions {
        max_images: Some(a.max_images),
        seed: a.seed,
        variance: 0.995,
        sub_variance: 0.995,
        ..Default::default()
    };
    let bar = super::Progress::new("    sampling textures", 0, a.json);
    let t0 = std::time::Instant::now();
    let model =
        AppearanceModel::train_with_progress(&corpus, &opts, &|done, total| bar.set(done, total))?;
    bar.finish();
    let info = model.info();
    let train_aam_s = t0.elapsed().as_secs_f64();
    if !a.json {
        eprintln!(
            "    {} shape + {} texture modes → {} combined modes ({:.1}% of the variance), {} pixels, {train_aam_s:.1} s",
            info.shape_modes,
            info.texture_modes,
            info.combined_modes,
            100.0 * info.combined_variance_captured,
            info.pixels
        );
    }

    step(
        a.json,
        &format!("training the phone and duration models on {n_train} aligned sentences"),
    );
    let t1 = std::time::Instant::now();
    let (head, report) = train_speech(model, &corpus, &PhoneModelOptions::default())?;
    let train_speech_s = t1.elapsed().as_secs_f64();
    let model_path = a.out.join("model.mpce");
    head.save(&model_path)?;
    if !a.json {
        eprintln!(
            "    {} frames projected, durations from {} sentences, {train_speech_s:.1} s → {}",
            report.frames,
            report.duration_sentences,
            model_path.display()
        );
    }

    // The paper's test sentence is sentence 0 of the built-in talker, held out from training.
    step(
        a.json,
        "resynthesising the held-out paper sentence from its projected frames",
    );
    let s = corpus.load(0)?;
    let params: Vec<_> = s
        .frames
        .par_iter()
        .zip(s.shapes.par_iter())
        .map(|(f, sh)| head.model.project(f, sh))
        .collect();
    let recon: Vec<_> = params.par_iter().map(|p| head.model.render(p)).collect();
    let recon_psnr = metrics::sequence_psnr_db(&s.frames, &recon, None);
    let mouth = |k: usize| {
        metrics::mouth_rect(
            &s.shapes[k],
            0.25,
            s.frames[k].width(),
            s.frames[k].height(),
        )
    };
    let recon_mouth_psnr = metrics::sequence_psnr_db(&s.frames, &recon, Some(&mouth));
    // The model first: the file a user needs next (`say`, `animate`, `encode`).
    let mut outputs = vec![model_path.clone()];
    outputs.extend(write(
        &a.out.join(format!("original.{ext}")),
        &s.frames,
        fps,
        s.audio.as_ref(),
    )?);
    outputs.extend(write(
        &a.out.join(format!("reconstruction.{ext}")),
        &recon,
        fps,
        s.audio.as_ref(),
    )?);
    if !a.json {
        eprintln!("    PSNR {recon_psnr:.2} dB over the frame, {recon_mouth_psnr:.2} dB around the mouth ({} frames)", recon.len());
    }

    step(
        a.json,
        &format!("speaking from text: \"{PAPER_TEST_SENTENCE}\""),
    );
    let t2 = std::time::Instant::now();
    let (alignment, _) = head.alignment_for_text(&Frontend::builtin(), PAPER_TEST_SENTENCE, 1.0)?;
    let n = alignment.n_frames(fps);
    let spoken = head.frames_for_alignment(&alignment, n, Generator::Mlpg)?;
    let spoken_frames: Vec<_> = spoken.par_iter().map(|p| head.model.render(p)).collect();
    let audio = voice::synthesise(&alignment, a.seed);
    let say_s = t2.elapsed().as_secs_f64();
    outputs.extend(write(
        &a.out.join(format!("campfire.{ext}")),
        &spoken_frames,
        fps,
        Some(&audio),
    )?);
    let sheet = a.out.join("campfire-sheet.png");
    let face = head.model.shape_of(&spoken[0].c, &spoken[0].pose);
    write_phone_sheet(&sheet, &spoken_frames, &face, &alignment, fps)
        .with_context(|| format!("writing {}", sheet.display()))?;
    outputs.push(sheet);
    mouthpiece::phonetics::write_labels(&a.out.join("campfire.lab"), &alignment)?;
    outputs.push(a.out.join("campfire.lab"));
    if !a.json {
        eprintln!(
            "    {n} frames ({:.2} s of speech) generated and rendered in {say_s:.2} s",
            alignment.duration_s()
        );
    }

    step(
        a.json,
        &format!(
            "coding the held-out sentences at t = {} (the codec's headline rows)",
            head.model.n_modes()
        ),
    );
    let t3 = std::time::Instant::now();
    let rate_opts = RateOptions {
        rd_kbps: vec![0.9, 1.8],
        observer: None,
        seed: a.seed,
        max_sentences: Some(2),
        refine: None,
    };
    let rows = rate_quality(&head.model, &corpus, Some(&head.phones), &rate_opts)?;
    if !a.json {
        eprintln!(
            "    {:<16} {:>9} {:>10} {:>12}",
            "mode", "bit/s", "dB vs c", "dB vs frames"
        );
        for r in &rows {
            eprintln!(
                "    {:<16} {:>9.0} {:>10.2} {:>12.2}",
                r.mode, r.bitrate_bps, r.psnr_vs_uncoded_db, r.psnr_vs_original_db
            );
        }
        eprintln!("    ({:.1} s; appearance bits only, pose apart; `mouthpiece eval codec` gives the full table)", t3.elapsed().as_secs_f64());
    }

    let total_s = start.elapsed().as_secs_f64();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "sentences": a.sentences, "train_sentences": n_train, "test_sentences": n_test,
                "training_images": info.images, "shape_modes": info.shape_modes, "texture_modes": info.texture_modes,
                "combined_modes": info.combined_modes, "pixels": info.pixels,
                "reconstruction_psnr_db": recon_psnr, "reconstruction_mouth_psnr_db": recon_mouth_psnr,
                "say_frames": n, "say_s": say_s, "codec_rows": rows, "train_s": train_aam_s + train_speech_s, "total_s": total_s,
                "outputs": super::path_strings(&outputs),
            })
        );
    } else {
        eprintln!("done in {total_s:.0} s; wrote:");
        for p in &outputs {
            eprintln!("    {}", p.display());
        }
    }
    Ok(())
}
