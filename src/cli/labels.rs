//! `mouthpiece labels convert IN -o OUT`: alignment files from one format to another.

use clap::Subcommand;
use mouthpiece::phonetics::{read_labels, write_labels, LabelOptions, PhoneMapping};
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
        /// Symbol mapping table (e.g. lexicon/mappings/ipa.map) for non-ARPAbet labels.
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
            let mapping = map.as_deref().map(PhoneMapping::load).transpose()?;
            let a = read_labels(&input, &LabelOptions { tier, mapping })?;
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
