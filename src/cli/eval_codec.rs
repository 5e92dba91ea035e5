//! `mouthpiece eval codec MODEL CORPUS [-o DIR] [--json]`: the codec's rate–quality table on
//! the test sentences (see `mouthpiece::eval::codec`), with a CSV and plots in DIR: PSNR over
//! the whole frame, and luma PSNR and SSIM over the face (the hull of its landmarks).

use anyhow::{bail, Context, Result};
use clap::Args;
use mouthpiece::animate::PhoneModelOptions;
use mouthpiece::animate::{train_phone_models_from, PhoneModels};
use mouthpiece::eval::codec::{rate_quality, RateOptions, RateRow};
use mouthpiece::eval::{plot_lines_log_x, Method, Series};
use mouthpiece::model::AppearanceModel;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct EvalCodecArgs {
    /// The model file.
    pub model: PathBuf,
    /// The corpus whose test sentences are coded: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// Folder for rate_quality.csv and the plots (PNG + SVG).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Target rates of the rd rows, kbit/s, comma-separated [default: 0.3,0.6,0.9,1.2,1.8,2.4].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = mouthpiece::eval::codec::DEFAULT_RD_KBPS)]
    pub rd_kbps: Vec<f64>,
    /// Degradation the objective observer compares with (blur, temporal-blur, morph, warp),
    /// or `none` to skip the observer.
    #[arg(long, default_value = "blur")]
    pub observer: String,
    /// When the model file has no phone models, learn them from the corpus's train split
    /// (otherwise the phone rows are left out, with a note).
    #[arg(long)]
    pub train_phones: bool,
    /// Use at most N test sentences.
    #[arg(long)]
    pub max_sentences: Option<usize>,
    /// Seed of a built-in corpus and of the observer's degradations.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object: {"rows": [...], "phone_models": ..., "refine_iterations": ...}.
    #[arg(long)]
    pub json: bool,
    /// Encode, in place of each frame's projection, the parameters whose render matches the
    /// frame best (analysis by synthesis, N iterations, 8 if N is not given, as
    /// `fit::refine::DEFAULT_REFINE_ITERATIONS`; about 65 ms a frame on a small face).
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "8")]
    pub refine: Option<usize>,
}

const CSV_COLUMNS: &str = "mode,family,bitrate_bps,pose_bitrate_bps,bits_per_frame,compression_vs_float32,psnr_vs_uncoded_db,psnr_vs_original_db,face_psnr_vs_uncoded_db,face_psnr_vs_original_db,face_ssim_vs_uncoded,face_ssim_vs_original,param_error_sd,observer_level,sentences,frames";

fn csv_line(r: &RateRow) -> String {
    format!(
        "{},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5},{:.5},{:.5},{},{},{}",
        r.mode,
        r.family,
        r.bitrate_bps,
        r.pose_bitrate_bps,
        r.bits_per_frame,
        r.compression_vs_float32,
        r.psnr_vs_uncoded_db,
        r.psnr_vs_original_db,
        r.face_psnr_vs_uncoded_db,
        r.face_psnr_vs_original_db,
        r.face_ssim_vs_uncoded,
        r.face_ssim_vs_original,
        r.param_error_sd,
        r.observer_level
            .map_or(String::new(), |l| format!("{l:.3}")),
        r.sentences,
        r.frames
    )
}

/// One series per mode family, points in rate order; rows whose PSNR is at the metric's cap
/// (float32 against the uncoded render) would flatten the plot and are left out of it.
fn series(rows: &[RateRow], y: impl Fn(&RateRow) -> f64) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    for r in rows {
        let v = y(r);
        if !(v.is_finite() && v < 99.0 && r.bitrate_bps > 0.0) {
            continue;
        }
        match out.iter_mut().find(|s| s.name == r.family) {
            Some(s) => s.points.push((r.bitrate_bps, v, 0.0)),
            None => out.push(Series {
                name: r.family.clone(),
                points: vec![(r.bitrate_bps, v, 0.0)],
            }),
        }
    }
    for s in &mut out {
        s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

fn write_outputs(dir: &Path, rows: &[RateRow]) -> Result<Vec<PathBuf>> {
    mouthpiece::output::create_folder(dir)
        .with_context(|| format!("creating {}", dir.display()))?;
    let csv = dir.join("rate_quality.csv");
    mouthpiece::output::write_atomic(&csv, |w| {
        writeln!(w, "{CSV_COLUMNS}")?;
        for r in rows {
            writeln!(w, "{}", csv_line(r))?;
        }
        Ok(())
    })
    .with_context(|| format!("writing {}", csv.display()))?;
    let mut written = vec![csv];
    let plots: [(&str, &str, &dyn Fn(&RateRow) -> f64); 5] = [
        (
            "rate_quality_vs_uncoded",
            "PSNR of decoded vs uncoded render (dB)",
            &|r| r.psnr_vs_uncoded_db,
        ),
        (
            "rate_quality_vs_original",
            "PSNR of decoded render vs corpus frames (dB)",
            &|r| r.psnr_vs_original_db,
        ),
        (
            "rate_quality_face_vs_uncoded",
            "face luma PSNR, decoded vs uncoded render (dB)",
            &|r| r.face_psnr_vs_uncoded_db,
        ),
        (
            "rate_quality_face_vs_original",
            "face luma PSNR, decoded render vs corpus frames (dB)",
            &|r| r.face_psnr_vs_original_db,
        ),
        (
            "rate_quality_face_ssim_vs_original",
            "face SSIM, decoded render vs corpus frames",
            &|r| r.face_ssim_vs_original,
        ),
    ];
    for (name, y_label, y) in plots {
        let s = series(rows, y);
        for ext in ["png", "svg"] {
            let p = dir.join(format!("{name}.{ext}"));
            plot_lines_log_x(
                &p,
                "Face codec: rate against quality (test sentences)",
                "appearance bit/s (log)",
                y_label,
                &s,
            )
            .with_context(|| format!("writing {}", p.display()))?;
            written.push(p);
        }
    }
    Ok(written)
}

fn print_table(rows: &[RateRow]) {
    println!(
        "{:<16} {:>10} {:>9} {:>8} {:>7} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8}",
        "mode",
        "bit/s",
        "pose b/s",
        "bits/fr",
        "compr",
        "dB vs unc",
        "dB vs orig",
        "face unc",
        "face orig",
        "SSIM unc",
        "SSIM orig",
        "err sd",
        "level"
    );
    for r in rows {
        println!(
            "{:<16} {:>10.1} {:>9.1} {:>8.2} {:>7.2} {:>10.2} {:>10.2} {:>9.2} {:>9.2} {:>9.4} {:>9.4} {:>8.4} {:>8}",
            r.mode,
            r.bitrate_bps,
            r.pose_bitrate_bps,
            r.bits_per_frame,
            r.compression_vs_float32,
            r.psnr_vs_uncoded_db,
            r.psnr_vs_original_db,
            r.face_psnr_vs_uncoded_db,
            r.face_psnr_vs_original_db,
            r.face_ssim_vs_uncoded,
            r.face_ssim_vs_original,
            r.param_error_sd,
            r.observer_level
                .map_or("-".to_string(), |l| format!("{l:.2}"))
        );
    }
}

pub fn run(args: EvalCodecArgs) -> Result<()> {
    let observer = if args.observer.eq_ignore_ascii_case("none") {
        None
    } else {
        Some(
            args.observer
                .parse::<Method>()
                .map_err(|e| anyhow::anyhow!("--observer: {e}"))?,
        )
    };
    if let Some(k) = args.rd_kbps.iter().find(|k| !(k.is_finite() && **k > 0.0)) {
        bail!("--rd-kbps {k}: rates must be positive kbit/s");
    }
    let model = AppearanceModel::load(&args.model)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    let corpus = super::open_corpus(&args.corpus, args.seed)?;
    let (phone_models, phone_source) = match PhoneModels::load(&args.model)? {
        Some(p) => (Some(p), "model file"),
        None if args.train_phones => (
            Some(
                train_phone_models_from(&model, corpus.as_ref(), &PhoneModelOptions::default())
                    .context("learning phone models from the train split")?,
            ),
            "trained on the corpus train split",
        ),
        None => {
            super::progress::note(&format!(
                "{} has no phone models; the phone rows are left out (use --train-phones)",
                args.model.display()
            ));
            (None, "none")
        }
    };
    let opts = RateOptions {
        rd_kbps: args.rd_kbps.clone(),
        observer,
        seed: args.seed,
        max_sentences: args.max_sentences,
        refine: args.refine,
    };
    let rows = rate_quality(&model, corpus.as_ref(), phone_models.as_ref(), &opts)
        .with_context(|| format!("coding the test sentences of {}", args.corpus))?;
    let written = match &args.output {
        Some(dir) => write_outputs(dir, &rows)?,
        None => Vec::new(),
    };
    if args.json {
        let v = serde_json::json!({
            "rows": rows,
            "phone_models": phone_source,
            "observer": observer.map(|m| m.to_string()),
            "refine_iterations": args.refine,
            "outputs": super::path_strings(&written),
        });
        println!("{v}");
    } else {
        print_table(&rows);
        eprintln!("phone models: {phone_source}");
        match args.refine {
            Some(n) => eprintln!(
                "encoder: each frame's projection refined by {n} iterations of analysis by synthesis (\"unc\" is the refined, uncoded render)"
            ),
            None => eprintln!("encoder: each frame's projection (--refine: analysis by synthesis)"),
        }
        eprintln!(
            "dB: RGB PSNR over the whole frame; face: luma PSNR (dB) and SSIM inside the convex hull of each frame's corpus landmarks"
        );
        for p in &written {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}
