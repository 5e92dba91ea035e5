//! `mouthpiece labels convert IN -o OUT`: alignment files from one format to another.

use clap::Subcommand;
use mouthpiece::phonetics::labels::{read_label_entries, write_label_entries};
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
            let opts = labels.options()?;
            let entries = read_label_entries(&input, &opts)?;
            super::note_words_only(&input, &opts);
            write_label_entries(&output, &entries, &input.display().to_string())?;
            let segments: usize = entries.iter().map(|(_, a)| a.segments.len()).sum();
            let seconds: f64 = entries.iter().map(|(_, a)| a.duration_s()).sum();
            let of = if entries.len() > 1 {
                format!(" in {} entries", entries.len())
            } else {
                String::new()
            };
            eprintln!(
                "{segments} segments{of}, {seconds:.3} s → {}",
                output.display()
            );
            Ok(())
        }
    }
}
