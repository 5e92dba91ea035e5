//! `mouthpiece labels convert IN -o OUT`: alignment files from one format to another.

use clap::Subcommand;
use mouthpiece::phonetics::{read_labels, write_labels};
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum LabelsCommand {
    /// Convert an alignment (.lab .mlf .TextGrid .csv .json; the extension decides).
    Convert {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        labels: super::LabelFlags,
    },
}

pub fn run(cmd: LabelsCommand) -> anyhow::Result<()> {
    match cmd {
        LabelsCommand::Convert {
            input,
            output,
            labels,
        } => {
            let a = read_labels(&input, &labels.options()?)?;
            write_labels(&output, &a)?;
            eprintln!(
                "{} segments, {:.3} s → {}",
                a.segments.len(),
                a.duration_s(),
                output.display()
            );
            Ok(())
        }
    }
}
