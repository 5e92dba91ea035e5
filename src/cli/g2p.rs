//! `mouthpiece g2p train|eval|bigram`: rebuild and measure the letter-to-sound model; estimate
//! the phone bigram recognition uses.

use anyhow::Context;
use clap::Subcommand;
use mouthpiece::phonetics::g2p::{self, G2p, TrainOptions};
use mouthpiece::phonetics::Lexicon;
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum G2pCommand {
    /// Train on the dictionary minus the held-out 5% and write the model.
    Train {
        /// Output model file.
        #[arg(short, long, default_value = "lexicon/g2p.bin")]
        output: PathBuf,
        /// Dictionary to train on (default: the built-in CMU dictionary).
        #[arg(long)]
        lexicon: Option<PathBuf>,
        /// N-gram order over letter/phone pairs.
        #[arg(long, default_value_t = 5)]
        order: usize,
        /// Drop n-grams (order ≥ 3) seen fewer times than this.
        #[arg(long, default_value_t = 2)]
        min_count: u32,
    },
    /// Make the phone n-gram recognition without a transcript uses: from an ARPA phone LM
    /// (the shipped tables: `--arpa models/en-us/en-us-phone.lm`), or else a bigram from the
    /// dictionary.
    Bigram {
        /// Output table.
        #[arg(short, long, default_value = "lexicon/phone-bigram.tsv")]
        output: PathBuf,
        /// An ARPA-format phone n-gram over ARPAbet symbols (its bigrams, and trigrams if it
        /// has them).
        #[arg(long, conflicts_with = "lexicon")]
        arpa: Option<PathBuf>,
        /// Where the trigram table goes, when the ARPA LM has trigrams (default:
        /// `phone-trigram.bin` beside the output table).
        #[arg(long)]
        trigram_output: Option<PathBuf>,
        /// Estimate from this dictionary (CMU format; default: the built-in one).
        #[arg(long)]
        lexicon: Option<PathBuf>,
    },
    /// Word accuracy and phone error rate on the held-out 5% of the dictionary.
    Eval {
        /// Model file (default: the shipped model).
        #[arg(short, long)]
        model: Option<PathBuf>,
        #[arg(long)]
        lexicon: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

fn lexicon(path: &Option<PathBuf>) -> anyhow::Result<Lexicon> {
    Ok(match path {
        Some(p) => Lexicon::load(p)?,
        None => Lexicon::builtin(),
    })
}

pub fn run(cmd: G2pCommand) -> anyhow::Result<()> {
    match cmd {
        G2pCommand::Bigram {
            output,
            arpa,
            trigram_output,
            lexicon: lp,
        } => {
            use mouthpiece::phonetics::phone_lm::PhoneLm;
            let (lm, from) = match &arpa {
                Some(p) => (
                    super::cues::phone_lm_of(Some(p))?,
                    format!("the bigrams of {}", p.display()),
                ),
                None => (
                    PhoneLm::from_lexicon(&lexicon(&lp)?),
                    "the pronunciation dictionary".to_string(),
                ),
            };
            mouthpiece::output::write_bytes_atomic(&output, lm.to_tsv(&from).as_bytes())
                .with_context(|| format!("writing {}", output.display()))?;
            eprintln!(
                "phone bigram over {} symbols -> {}",
                lm.phones.len(),
                output.display()
            );
            let trigram_output =
                trigram_output.unwrap_or_else(|| output.with_file_name("phone-trigram.bin"));
            if let Some(bytes) = lm.trigram_bytes() {
                mouthpiece::output::write_bytes_atomic(&trigram_output, &bytes)
                    .with_context(|| format!("writing {}", trigram_output.display()))?;
                eprintln!(
                    "phone trigram over {} symbols -> {}",
                    lm.phones.len(),
                    trigram_output.display()
                );
            } else if let Some(p) = &arpa {
                if trigram_output.exists() {
                    super::progress::warning(&format!(
                        "{} has no trigrams: {} is left as it was, and recognition built from these tables still weighs moves by it",
                        p.display(),
                        trigram_output.display()
                    ));
                }
            }
            Ok(())
        }
        G2pCommand::Train {
            output,
            lexicon: lp,
            order,
            min_count,
        } => {
            anyhow::ensure!(
                (2..=12).contains(&order),
                "--order {order} (expected 2..=12)"
            );
            let lex = lexicon(&lp)?;
            let (train, test) = g2p::split_dictionary(&lex);
            let t0 = std::time::Instant::now();
            let opts = TrainOptions {
                order,
                min_count,
                ..TrainOptions::default()
            };
            let model = G2p::train(&train, &opts);
            let bytes = model.to_bytes();
            mouthpiece::output::write_bytes_atomic(&output, &bytes)
                .with_context(|| format!("writing {}", output.display()))?;
            eprintln!(
                "trained on {} words ({} held out) in {:.1} s: {} n-grams, {} bytes → {}",
                train.len(),
                test.len(),
                t0.elapsed().as_secs_f64(),
                model.n_ngrams(),
                bytes.len(),
                output.display()
            );
            Ok(())
        }
        G2pCommand::Eval {
            model,
            lexicon: lp,
            json,
        } => {
            let lex = lexicon(&lp)?;
            let m = match model {
                Some(p) => G2p::load(&p)?,
                None => G2p::builtin(),
            };
            let (_, test) = g2p::split_dictionary(&lex);
            let t0 = std::time::Instant::now();
            let e = g2p::evaluate(&m, &test);
            let secs = t0.elapsed().as_secs_f64();
            if json {
                let mut v = serde_json::to_value(&e)?;
                v["eval_time_s"] = serde_json::json!(secs);
                println!("{}", serde_json::to_string(&v)?);
            } else {
                println!("held-out words:            {}", e.n_words);
                println!(
                    "word accuracy:             {:.2}% (any dictionary pronunciation)",
                    100.0 * e.word_accuracy
                );
                println!(
                    "word accuracy (1st pron):  {:.2}%",
                    100.0 * e.word_accuracy_first_pron
                );
                println!(
                    "word accuracy with stress: {:.2}%",
                    100.0 * e.word_accuracy_with_stress
                );
                println!(
                    "phone error rate:          {:.2}%",
                    100.0 * e.phone_error_rate
                );
                println!("time:                      {secs:.1} s");
            }
            Ok(())
        }
    }
}
