//! The command line: thin wiring of the stages, one file a subcommand.

use clap::{Parser, Subcommand};

pub mod perceptual;

/// A talking face from text or phoneme alignments, and a face codec at a few kbit/s.
#[derive(Parser, Debug)]
#[command(name = "mouthpiece", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print the version and the build's capabilities.
    Version,
    /// The equivalence test: serve its page, analyse its results.
    Perceptual(perceptual::PerceptualArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Version => {
            println!("mouthpiece {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Perceptual(args) => perceptual::run(args),
    }
}
