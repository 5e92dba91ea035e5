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
        /// TextGrid tier to read (default: a tier named phones, else the first).
        #[arg(long)]
        tier: Option<String>,
        /// Symbol mapping table (e.g. lexicon/mappings/ipa.map) for non-ARPAbet labels;
        /// default ARPAbet plus lexicon/mappings/arpabet-extra.map (e.g. praatio's `PT`).
        #[arg(long)]
        map: Option<PathBuf>,
    },
}

pub fn run(cmd: LabelsCommand) -> anyhow::Result<()> {
    match cmd {
        LabelsCommand::Convert {
            input,
            output,
            tier,
            map,
        } => {
            let a = read_labels(&input, &super::LabelFlags { tier, map }.options()?)?;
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
