//! `mouthpiece phones "TEXT"`: the phones and durations `say` would use.

use clap::{Args, ValueEnum};
use mouthpiece::phonetics::{htk, labels, textgrid, DurationModel, Frontend};
use std::io::Write;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PhonesFormat {
    Lab,
    Textgrid,
    Json,
}

#[derive(Args, Debug)]
pub struct PhonesArgs {
    /// The text to say, or a label file (a TextGrid with only a `words` tier has its words
    /// said by the lexicon, in their times).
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
    let as_file = std::path::Path::new(&a.text);
    let (utt, al) = if as_file.is_file() && labels::LabelFormat::of(as_file).is_ok() {
        let al = labels::read_labels(as_file, &Default::default())?;
        let words = al
            .words
            .iter()
            .map(|w| mouthpiece::phonetics::UttWord {
                text: w.text.clone(),
                phones: al.segments[w.first_segment..w.end_segment]
                    .iter()
                    .map(|s| s.phone)
                    .collect(),
                stress: vec![None; w.end_segment - w.first_segment],
                from_g2p: false,
            })
            .collect();
        (mouthpiece::phonetics::Utterance { words, phones: Vec::new() }, al)
    } else {
        let utt = fe.phones(&a.text)?;
        let al = DurationModel::builtin_default().alignment(&utt, a.rate, a.fps);
        (utt, al)
    };
    let g2p_words = utt.g2p_words();
    let out = match a.format {
        Some(PhonesFormat::Lab) => htk::to_lab_string(&al),
        Some(PhonesFormat::Textgrid) => textgrid::to_textgrid_string(&al),
        Some(PhonesFormat::Json) => {
            let mut v: serde_json::Value = serde_json::from_str(&labels::to_json_string(&al))?;
            v["letter_to_sound_words"] = serde_json::json!(g2p_words);
            v["duration_s"] = serde_json::json!(al.duration_s());
            format!("{}\n", serde_json::to_string(&v)?)
        }
        None => {
            let mut o = String::new();
            for w in &utt.words {
                let ph: Vec<&str> = w.phones.iter().map(|p| p.name()).collect();
                let mark = if w.from_g2p {
                    "   (letter-to-sound)"
                } else {
                    ""
                };
                o.push_str(&format!("{:<16} {}{mark}\n", w.text, ph.join(" ")));
            }
            o.push('\n');
            for s in &al.segments {
                o.push_str(&format!(
                    "{:>8.3} {:>8.3}  {}\n",
                    s.start_s, s.end_s, s.phone
                ));
            }
            o.push_str(&format!("total {:.3} s\n", al.duration_s()));
            o
        }
    };
    // A closed pipe (`| head`) is not an error.
    match std::io::stdout().lock().write_all(out.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => return Err(e.into()),
        _ => {}
    }
    if !g2p_words.is_empty() && !matches!(a.format, Some(PhonesFormat::Json) | None) {
        eprintln!("from letter-to-sound: {}", g2p_words.join(", "));
    }
    Ok(())
}
