//! `mouthpiece phones "TEXT"`: the phones and durations `say` would use.

use clap::{Args, ValueEnum};
use mouthpiece::phonetics::{htk, labels, textgrid, DurationModel, Frontend};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PhonesFormat {
    Lab,
    Textgrid,
    Json,
}

#[derive(Args, Debug)]
pub struct PhonesArgs {
    /// The text to say.
    pub text: String,
    /// Output format (default: a readable table).
    #[arg(long, value_enum)]
    pub format: Option<PhonesFormat>,
    /// Speaking rate (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Frame rate the times are rounded to.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// User lexicon overriding and extending the built-in one (CMU format).
    #[arg(long)]
    pub lexicon: Option<PathBuf>,
}

pub fn run(a: PhonesArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.rate.is_finite() && a.rate > 0.0,
        "--rate {} (expected a positive number)",
        a.rate
    );
    anyhow::ensure!(
        a.fps.is_finite() && a.fps > 0.0,
        "--fps {} (expected a positive number)",
        a.fps
    );
    let fe = match &a.lexicon {
        Some(p) => Frontend::with_user_lexicon(p)?,
        None => Frontend::builtin(),
    };
    let utt = fe.phones(&a.text)?;
    let al = DurationModel::builtin_default().alignment(&utt, a.rate, a.fps);
    let g2p_words = utt.g2p_words();
    match a.format {
        Some(PhonesFormat::Lab) => print!("{}", htk::to_lab_string(&al)),
        Some(PhonesFormat::Textgrid) => print!("{}", textgrid::to_textgrid_string(&al)),
        Some(PhonesFormat::Json) => {
            let mut v: serde_json::Value = serde_json::from_str(&labels::to_json_string(&al))?;
            v["letter_to_sound_words"] = serde_json::json!(g2p_words);
            v["duration_s"] = serde_json::json!(al.duration_s());
            println!("{}", serde_json::to_string(&v)?);
        }
        None => {
            for w in &utt.words {
                let ph: Vec<&str> = w.phones.iter().map(|p| p.name()).collect();
                println!(
                    "{:<16} {}{}",
                    w.text,
                    ph.join(" "),
                    if w.from_g2p {
                        "   (letter-to-sound)"
                    } else {
                        ""
                    }
                );
            }
            println!();
            for s in &al.segments {
                println!("{:>8.3} {:>8.3}  {}", s.start_s, s.end_s, s.phone);
            }
            println!("total {:.3} s", al.duration_s());
        }
    }
    if !g2p_words.is_empty() && !matches!(a.format, Some(PhonesFormat::Json) | None) {
        eprintln!("from letter-to-sound: {}", g2p_words.join(", "));
    }
    Ok(())
}
