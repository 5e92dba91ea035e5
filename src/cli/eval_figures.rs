//! `mouthpiece eval modes` (the paper's Figure 4) and `mouthpiece eval quality` (Figure 5):
//! each writes a CSV, a PNG and an SVG plot into its output folder.

use anyhow::{Context, Result};
use clap::Args;
use mouthpiece::eval::degrade::Method;
use mouthpiece::eval::modes::{modes_figure, TexturePool, PAPER_FRACTIONS};
use mouthpiece::eval::quality::{quality_figure, QualityOptions, PAPER_MODES};
use mouthpiece::eval::{plot_lines, plot_lines_labelled, write_results, Series};
use mouthpiece::model::TrainOptions;
use std::path::{Path, PathBuf};

/// Figure 4: combined modes for 70/90/92/95% of the variance vs training images.
#[derive(Args, Debug)]
pub struct EvalModesArgs {
    /// The corpus: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// Output folder: modes.csv, modes.png, modes.svg.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Training-set sizes, comma-separated (those larger than the train split are left out,
    /// and said so) [default: 50,100,200,500,1000,2000].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = vec![50, 100, 200, 500, 1000, 2000])]
    pub sizes: Vec<usize>,
    /// Random draws per size.
    #[arg(long, default_value_t = 20)]
    pub draws: usize,
    /// Variance fractions, comma-separated [default: 0.70,0.90,0.92,0.95, the paper's].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = PAPER_FRACTIONS.to_vec())]
    pub fractions: Vec<f64>,
    /// Reference-frame pixels of the textures.
    #[arg(long, default_value_t = mouthpiece::model::MAX_DEFAULT_PIXELS)]
    pub pixels: usize,
    /// Pool at most this many train frames (all by default).
    #[arg(long)]
    pub pool: Option<usize>,
    /// Seed of the draws (and of a built-in corpus).
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object (the figure's numbers and the files written).
    #[arg(long)]
    pub json: bool,
}

/// Figure 5: the objective observer's level for resynthesised test sentences vs modes.
#[derive(Args, Debug)]
pub struct EvalQualityArgs {
    /// The corpus: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// Output folder: quality.csv, observers.csv, observer_results.csv, quality.png/.svg.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Mode counts t, comma-separated (each cut to the model's modes) [default:
    /// 1,2,3,6,14,67,207, the paper's].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = PAPER_MODES.to_vec())]
    pub modes: Vec<usize>,
    /// Training images, drawn at random from the train split.
    #[arg(long, default_value_t = 1000)]
    pub images: usize,
    /// Reference-frame pixels of the model.
    #[arg(long, default_value_t = mouthpiece::model::MAX_DEFAULT_PIXELS)]
    pub pixels: usize,
    /// Degradation methods the observer may use, comma-separated [default: all four].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = Method::ALL.to_vec())]
    pub methods: Vec<Method>,
    /// Spacing of the observer curves' levels.
    #[arg(long, default_value_t = 1.0)]
    pub level_step: f64,
    /// Use at most this many test sentences.
    #[arg(long)]
    pub sentences: Option<usize>,
    /// Seed of the training draw, the warp jitter and a built-in corpus.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object (the figure's numbers and the files written).
    #[arg(long)]
    pub json: bool,
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    mouthpiece::output::write_bytes_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs Figure 4.
pub fn run_modes(a: EvalModesArgs) -> Result<()> {
    if let Some(f) = a.fractions.iter().find(|f| !(**f > 0.0 && **f <= 1.0)) {
        anyhow::bail!("--fractions: {f} is not in (0, 1]");
    }
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    mouthpiece::output::create_folder(&a.output)
        .with_context(|| format!("creating {}", a.output.display()))?;
    eprintln!("warping the training frames of {} ...", a.corpus);
    let pool = TexturePool::build(corpus.as_ref(), a.pixels, a.pool, a.seed)?;
    eprintln!(
        "{} frames, {} values each; {} draws per size ...",
        pool.len(),
        pool.texture_len,
        a.draws
    );
    let fig = modes_figure(
        &pool,
        &a.sizes,
        &a.fractions,
        a.draws,
        TrainOptions::default().sub_variance,
        a.seed,
    )?;
    let csv = a.output.join("modes.csv");
    write_text(&csv, &fig.to_csv())?;
    let series = fig.series();
    let mut written = vec![csv];
    for ext in ["png", "svg"] {
        let p = a.output.join(format!("modes.{ext}"));
        plot_lines(
            &p,
            "Combined modes needed (mean ± 2 s.d. over draws)",
            "training images",
            "modes",
            &series,
        )?;
        written.push(p);
    }
    if a.json {
        let mut v = serde_json::to_value(&fig)?;
        v["written"] = serde_json::to_value(&written)?;
        println!("{v}");
    } else {
        println!(
            "{:>7} {:>9} {:>8} {:>8}",
            "images", "variance", "modes", "±2 s.d."
        );
        for p in &fig.points {
            println!(
                "{:>7} {:>8.0}% {:>8.1} {:>8.1}",
                p.images,
                p.fraction * 100.0,
                p.mean_modes,
                2.0 * p.sd_modes
            );
        }
        if !fig.skipped_sizes.is_empty() {
            eprintln!(
                "left out sizes larger than the {} pooled frames: {:?}",
                fig.pool_frames, fig.skipped_sizes
            );
        }
        for p in &written {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// Runs Figure 5.
pub fn run_quality(a: EvalQualityArgs) -> Result<()> {
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    mouthpiece::output::create_folder(&a.output)
        .with_context(|| format!("creating {}", a.output.display()))?;
    let opts = QualityOptions {
        modes: a.modes.clone(),
        images: a.images,
        pixels: a.pixels,
        seed: a.seed,
        methods: a.methods.clone(),
        level_step: a.level_step,
        max_sentences: a.sentences,
    };
    eprintln!("training on {} images of {} ...", a.images, a.corpus);
    let (fig, rows) = quality_figure(corpus.as_ref(), &opts, &|done, total| {
        eprintln!("test sentence {done}/{total} judged");
    })?;
    let mut written = Vec::new();
    for (name, text) in [
        ("quality.csv", fig.to_csv()),
        ("observers.csv", fig.observers_csv()),
    ] {
        let p = a.output.join(name);
        write_text(&p, &text)?;
        written.push(p);
    }
    let results = a.output.join("observer_results.csv");
    write_results(&results, &rows)?;
    written.push(results);
    let series = vec![Series {
        name: format!("observer: {} by {}", fig.method, fig.metric),
        points: fig
            .points
            .iter()
            .map(|p| (p.variance_fraction, p.mean_level, 2.0 * p.se_level))
            .collect(),
    }];
    let labels: Vec<(f64, f64, String)> = fig
        .points
        .iter()
        .map(|p| (p.variance_fraction, p.mean_level, format!("t={}", p.t)))
        .collect();
    for ext in ["png", "svg"] {
        let p = a.output.join(format!("quality.{ext}"));
        plot_lines_labelled(
            &p,
            "Resynthesis quality (mean ± 2 s.e. over test sentences)",
            "fraction of combined variance",
            "equivalent degradation level (15 = original)",
            &series,
            &labels,
        )?;
        written.push(p);
    }
    if a.json {
        let mut v = serde_json::to_value(&fig)?;
        v["written"] = serde_json::to_value(&written)?;
        println!("{v}");
    } else {
        println!(
            "{:<14} {:<11} {:>10} {:>12}",
            "method", "metric", "mean s.d.", "range means"
        );
        for o in &fig.observers {
            println!(
                "{:<14} {:<11} {:>10.2} {:>12.2}",
                o.method, o.metric, o.mean_sd_level, o.range_of_means_level
            );
        }
        println!("observer used: {} by {}", fig.method, fig.metric);
        println!(
            "{:>5} {:>9} {:>7} {:>8}",
            "t", "variance", "level", "±2 s.e."
        );
        for p in &fig.points {
            println!(
                "{:>5} {:>8.1}% {:>7.2} {:>8.2}",
                p.t,
                100.0 * p.variance_fraction,
                p.mean_level,
                2.0 * p.se_level
            );
        }
        for p in &written {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}
