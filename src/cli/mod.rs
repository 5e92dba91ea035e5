//! The command line: thin wiring of the stages, one file a subcommand.

use clap::{Parser, Subcommand};

pub mod g2p;
pub mod labels;
pub mod phones;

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
    /// Print the phones and durations `say` would use for TEXT.
    Phones(phones::PhonesArgs),
    /// Alignment files: convert between HTK .lab/.mlf, TextGrid, CSV and JSON.
    #[command(subcommand)]
    Labels(labels::LabelsCommand),
    /// Letter-to-sound: train the model from the dictionary, evaluate it on the held-out 5%.
    #[command(subcommand)]
    G2p(g2p::G2pCommand),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Version => {
            println!("mouthpiece {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Phones(a) => phones::run(a),
        Command::Labels(c) => labels::run(c),
        Command::G2p(c) => g2p::run(c),
    }
}
