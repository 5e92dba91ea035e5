//! `mouthpiece perceptual plan|serve|analyse`: the equivalence test's videos, its web page and
//! its analysis.

use anyhow::Context;
use clap::{Args, Subcommand};
use mouthpiece::eval::perceptual::analyse::write_report;
use mouthpiece::eval::{analyse, PerceptualServer};
use std::path::PathBuf;

/// The equivalence test of the paper's section 3.
#[derive(Args, Debug)]
pub struct PerceptualArgs {
    #[command(subcommand)]
    pub command: PerceptualCommand,
}

#[derive(Subcommand, Debug)]
pub enum PerceptualCommand {
    /// Build a plan: a sentence resynthesised with the model cut to each t, and the original
    /// degraded at every slider level, pre-rendered in DIR beside DIR/plan.json.
    Plan(PlanArgs),
    /// Serve a plan's page on 127.0.0.1; matches are appended to the results file at once.
    Serve {
        /// The plan file (`DIR/plan.json`, made by `perceptual plan`).
        #[arg(long)]
        plan: PathBuf,
        /// The port to listen on (0 picks a free one).
        #[arg(long, default_value_t = 8537)]
        port: u16,
        /// The results file [default: results.csv beside the plan].
        #[arg(long)]
        results: Option<PathBuf>,
    },
    /// Per model: mean level ± 2 s.e. over viewers × repeats, and a plot like Figure 5.
    Analyse {
        /// Results files (people's or the objective observer's).
        #[arg(required = true)]
        results: Vec<PathBuf>,
        /// Report folder: summary.csv, quality.png, quality.svg.
        #[arg(short, long)]
        output: PathBuf,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// Runs a `perceptual` subcommand.
pub fn run(args: PerceptualArgs) -> anyhow::Result<()> {
    match args.command {
        PerceptualCommand::Plan(a) => run_plan(a),
        PerceptualCommand::Serve {
            plan,
            port,
            results,
        } => {
            let results = results.unwrap_or_else(|| {
                plan.parent()
                    .unwrap_or(std::path::Path::new("."))
                    .join("results.csv")
            });
            let server = PerceptualServer::bind(&plan, port, &results)
                .context("cannot start the equivalence test")?;
            for w in server.warnings() {
                super::progress::warning(&w.to_string());
            }
            eprintln!(
                "equivalence test on http://127.0.0.1:{}/ (add ?viewer=NAME); results → {}; Ctrl-C stops",
                server.port(),
                results.display()
            );
            server.run(None)?;
            Ok(())
        }
        PerceptualCommand::Analyse {
            results,
            output,
            json,
        } => {
            let analysis = analyse(&results)?;
            let written = write_report(&output, &analysis)?;
            if json {
                let mut v = serde_json::to_value(&analysis)?;
                v["written"] = serde_json::to_value(&written)?;
                println!("{v}");
            } else {
                println!(
                    "{:<16} {:>5} {:>7} {:>10} {:>10}",
                    "model", "n", "viewers", "mean", "±2 s.e."
                );
                for m in &analysis.models {
                    // One match has no standard error.
                    let se = if m.n < 2 {
                        "—".to_string()
                    } else {
                        format!("{:.2}", 2.0 * m.se_level)
                    };
                    println!(
                        "{:<16} {:>5} {:>7} {:>10.2} {:>10}",
                        m.model, m.n, m.viewers, m.mean_level, se
                    );
                }
                for p in &written {
                    eprintln!("wrote {}", p.display());
                }
            }
            Ok(())
        }
    }
}

/// `perceptual plan MODEL CORPUS -o DIR`.
#[derive(Args, Debug)]
pub struct PlanArgs {
    /// The model file.
    pub model: PathBuf,
    /// The corpus: a folder with corpus.json, or `builtin[:N]`.
    pub corpus: String,
    /// The plan folder to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Sentence id [default: the first test sentence — the paper's test sentence in the
    /// built-in talker].
    #[arg(long)]
    pub sentence: Option<String>,
    /// Mode counts t of the test videos, comma-separated (each cut to the model's modes)
    /// [default: 1,2,3,6,14].
    #[arg(long, value_delimiter = ',', hide_default_value = true, default_values_t = vec![1, 2, 3, 6, 14])]
    pub modes: Vec<usize>,
    /// Degradation of the reference: blur | temporal-blur | morph | warp.
    #[arg(long, default_value_t = mouthpiece::eval::Method::TemporalWarp)]
    pub method: mouthpiece::eval::Method,
    /// Times each test video is shown to each viewer.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Seed of the warp jitter and of a built-in corpus.
    #[arg(long, default_value_t = mouthpiece::corpus::DEFAULT_SEED)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn run_plan(a: PlanArgs) -> anyhow::Result<()> {
    use mouthpiece::corpus::Split;
    let model = mouthpiece::model::AppearanceModel::load(&a.model)
        .with_context(|| format!("loading the model {}", a.model.display()))?;
    if a.modes.is_empty() || a.modes.contains(&0) {
        anyhow::bail!("--modes {:?}: expected mode counts of at least 1", a.modes);
    }
    let corpus = super::open_corpus(&a.corpus, a.seed)?;
    let index = match &a.sentence {
        Some(id) => corpus
            .sentences()
            .iter()
            .position(|s| &s.id == id)
            .with_context(|| format!("{}: no sentence with id {id:?}", a.corpus))?,
        None => *corpus
            .split_indices(Split::Test)
            .first()
            .with_context(|| format!("{}: no test sentence; name one with --sentence", a.corpus))?,
    };
    let s = corpus
        .load(index)
        .with_context(|| format!("loading sentence {index} of {}", a.corpus))?;
    if s.frames.is_empty() {
        anyhow::bail!("sentence {:?}: no frames", s.info.id);
    }
    let tests = mouthpiece::eval::resynth::resynthesise(
        &model, &s.info.id, &s.frames, &s.shapes, &a.modes,
    )?;
    let plan = mouthpiece::eval::write_plan(
        &a.output,
        &s.frames,
        corpus.info().frame_rate,
        &tests,
        a.method,
        &mouthpiece::eval::perceptual::plan::default_levels(),
        a.repeats,
        a.seed,
    )?;
    let path = a.output.join(mouthpiece::eval::perceptual::plan::PLAN_FILE);
    let models: Vec<&str> = plan.tests.iter().map(|t| t.model.as_str()).collect();
    if a.json {
        println!(
            "{}",
            serde_json::json!({"plan": path.display().to_string(), "sentence": s.info.id,
                "frames": s.frames.len(), "models": models, "levels": plan.levels.len(),
                "method": plan.method, "repeats": plan.repeats})
        );
    } else {
        eprintln!(
            "plan of sentence {} ({} frames): models {}, {} levels of {} -> {}",
            s.info.id,
            s.frames.len(),
            models.join(" "),
            plan.levels.len(),
            plan.method,
            path.display()
        );
    }
    Ok(())
}
