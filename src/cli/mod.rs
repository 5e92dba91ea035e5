//! The command line: thin wiring of the stages, one file a subcommand.

use clap::{Parser, Subcommand};

mod bootstrap;
mod compare;
pub mod corpus;
mod eval_fit;
mod fit;
pub mod g2p;
mod info;
pub mod labels;
pub mod perceptual;
pub mod phones;
mod project;
mod render;
mod track;
mod train;

/// A talking face from text or phoneme alignments, and a face codec at a few kbit/s.
#[derive(Parser, Debug)]
#[command(name = "mouthpiece", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// PSNR and SSIM between two videos or frame folders.
    Compare(compare::CompareArgs),
    /// Train the appearance model on a corpus's train split.
    Train(train::TrainArgs),
    /// Project every frame of a corpus onto a model: per-frame (pose, c) as CSV.
    Project(project::ProjectArgs),
    /// Describe a model: modes, variance captured, pixels, training images.
    Info(info::InfoArgs),
    /// Render frames from a parameters CSV.
    Render(render::RenderArgs),
    /// Print the version and the build's capabilities.
    Version,
    /// Corpus tools (`corpus synth`: the built-in talker).
    Corpus {
        #[command(subcommand)]
        cmd: corpus::CorpusCommand,
    },
    /// Print the phones and durations `say` would use for TEXT.
    Phones(phones::PhonesArgs),
    /// Alignment files: convert between HTK .lab/.mlf, TextGrid, CSV and JSON.
    #[command(subcommand)]
    Labels(labels::LabelsCommand),
    /// Letter-to-sound: train the model from the dictionary, evaluate it on the held-out 5%.
    #[command(subcommand)]
    G2p(g2p::G2pCommand),
    /// The equivalence test: serve its page, analyse its results.
    Perceptual(perceptual::PerceptualArgs),
    /// Fit the model to images: one .pts a frame.
    Fit(fit::FitArgs),
    /// Track a video with a model and write a corpus (failed fits flagged).
    Track(track::TrackArgs),
    /// Train on a few labelled frames, track the video, retrain on confident fits, repeat.
    Bootstrap(bootstrap::BootstrapArgs),
    /// Evaluations (`eval fit`: fitting error from perturbed landmarks).
    Eval {
        #[command(subcommand)]
        cmd: eval_fit::EvalCommand,
    },
}

/// Opens a corpus spec (`builtin[:N]` or a corpus folder); `seed` drives the built-in talker.
pub fn open_corpus(
    spec: &str,
    seed: u64,
) -> anyhow::Result<Box<dyn mouthpiece::corpus::CorpusSource>> {
    use anyhow::Context;
    mouthpiece::corpus::open(spec, seed).with_context(|| format!("opening the corpus {spec}"))
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Compare(a) => compare::run(a),
        Command::Train(a) => train::run(a),
        Command::Project(a) => project::run(a),
        Command::Info(a) => info::run(a),
        Command::Render(a) => render::run(a),
        Command::Version => {
            println!("mouthpiece {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Corpus { cmd } => corpus::run(cmd),
        Command::Phones(a) => phones::run(a),
        Command::Labels(c) => labels::run(c),
        Command::G2p(c) => g2p::run(c),
        Command::Perceptual(args) => perceptual::run(args),
        Command::Fit(a) => fit::run(a),
        Command::Track(a) => track::run(a),
        Command::Bootstrap(a) => bootstrap::run(a),
        Command::Eval { cmd } => eval_fit::run(cmd),
    }
}
