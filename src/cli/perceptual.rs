//! `mouthpiece perceptual serve|analyse`: the equivalence test's web page and its analysis.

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
                    println!(
                        "{:<16} {:>5} {:>7} {:>10.2} {:>10.2}",
                        m.model,
                        m.n,
                        m.viewers,
                        m.mean_level,
                        2.0 * m.se_level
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
