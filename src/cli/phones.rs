//! `mouthpiece phones "TEXT"`: the phones and durations `say` would use; `--explain` shows
//! how each token was read and where each pronunciation came from.

use clap::{Args, ValueEnum};
use mouthpiece::phonetics::{
    htk, labels, textgrid, DurationModel, Explained, Frontend, PronSource,
};
use std::io::Write;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PhonesFormat {
    Lab,
    Textgrid,
    Json,
    /// One JSON object a phone (`{"phone": "hh", "start": 0.2, "end": 0.28}`): the input
    /// of `mouthpiece stream`.
    Jsonl,
}

#[derive(Args, Debug)]
pub struct PhonesArgs {
    /// The text to say (`-`: read it from standard input), or a label file (a TextGrid with
    /// only a `words` tier has its words said by the lexicon, in their times).
    #[arg(required_unless_present = "text_file", conflicts_with = "text_file")]
    pub text: Option<String>,
    /// A file holding the text to say (`-`: standard input).
    #[arg(long, value_name = "FILE")]
    pub text_file: Option<PathBuf>,
    /// Output format (default: a readable table).
    #[arg(long, value_enum)]
    pub format: Option<PhonesFormat>,
    /// Print one JSON object (the same as `--format json`; with `--explain`, the tokens).
    #[arg(long)]
    pub json: bool,
    /// Show each token, the words it was read as (and by which rule), and where each
    /// word's pronunciation came from (user lexicon, dictionary, rule, letter-to-sound).
    #[arg(long)]
    pub explain: bool,
    #[command(flatten)]
    pub labels: super::LabelFlags,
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
    let format = match (a.json, a.format) {
        (true, None | Some(PhonesFormat::Json)) => Some(PhonesFormat::Json),
        (true, Some(f)) => anyhow::bail!("--json and --format {f:?} ask for two outputs; give one"),
        (false, f) => f,
    };
    let label_file = a
        .text
        .as_deref()
        .map(std::path::Path::new)
        .filter(|p| p.is_file() && labels::LabelFormat::of(p).is_ok());
    let text = match label_file {
        Some(_) => String::new(),
        None => super::text_input::required_text(a.text.as_deref(), a.text_file.as_deref())?,
    };
    if a.explain {
        anyhow::ensure!(
            label_file.is_none(),
            "--explain reads text, not a label file"
        );
        return explain(&fe, &text, format.is_some());
    }
    let (utt, al) = if let Some(as_file) = label_file {
        let al = super::read_labels(as_file, &a.labels.options()?)?;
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
                source: PronSource::Dictionary,
            })
            .collect();
        (
            mouthpiece::phonetics::Utterance {
                words,
                phones: Vec::new(),
            },
            al,
        )
    } else {
        let utt = fe.phones(&text)?;
        let al = DurationModel::builtin_default().alignment(&utt, a.rate, a.fps);
        (utt, al)
    };
    let g2p_words = utt.g2p_words();
    let out = match format {
        Some(PhonesFormat::Lab) => htk::to_lab_string(&al),
        Some(PhonesFormat::Textgrid) => textgrid::to_textgrid_string(&al),
        Some(PhonesFormat::Json) => {
            let mut v: serde_json::Value = serde_json::from_str(&labels::to_json_string(&al))?;
            v["letter_to_sound_words"] = serde_json::json!(g2p_words);
            v["duration_s"] = serde_json::json!(al.duration_s());
            format!("{}\n", serde_json::to_string(&v)?)
        }
        Some(PhonesFormat::Jsonl) => al
            .segments
            .iter()
            .map(|s| {
                format!(
                    "{}\n",
                    serde_json::json!({"phone": s.phone.name(), "start": s.start_s, "end": s.end_s})
                )
            })
            .collect(),
        None => {
            let mut o = String::new();
            for w in &utt.words {
                let ph: Vec<&str> = w.phones.iter().map(|p| p.name()).collect();
                let mark = if w.source == PronSource::LetterToSound {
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
    print(&out)?;
    if !g2p_words.is_empty() && !matches!(format, Some(PhonesFormat::Json) | None) {
        eprintln!("from letter-to-sound: {}", g2p_words.join(", "));
    }
    Ok(())
}

/// Writes `out` to standard output; a closed pipe (`| head`) is not an error.
fn print(out: &str) -> anyhow::Result<()> {
    match std::io::stdout().lock().write_all(out.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// `--explain`: each token, what it was read as and by which rule, and each word's phones
/// with where they came from; as a table, or one JSON object.
fn explain(fe: &Frontend, text: &str, json: bool) -> anyhow::Result<()> {
    let explained: Vec<Explained> = fe.explain(text);
    if json {
        let tokens: Vec<serde_json::Value> = explained
            .iter()
            .map(|e| {
                serde_json::json!({
                    "token": e.token.written,
                    "read_as": e.token.words.iter().map(|w| w.text.as_str()).collect::<Vec<_>>(),
                    "how": e.token.how.iter().map(|h| h.name()).collect::<Vec<_>>(),
                    "break_after": e.token.break_after,
                    "words": e.words.iter().map(|w| serde_json::json!({
                        "word": w.text,
                        "phones": w.phones.iter().map(|p| p.name()).collect::<Vec<_>>(),
                        "from": w.source.name(),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        return print(&format!("{}\n", serde_json::json!({ "tokens": tokens })));
    }
    let mut o = String::new();
    for e in &explained {
        let how: Vec<&str> = e.token.how.iter().map(|h| h.name()).collect();
        let read: Vec<&str> = e.token.words.iter().map(|w| w.text.as_str()).collect();
        o.push_str(&format!(
            "{:<18} -> {}   [{}]{}\n",
            e.token.written,
            if read.is_empty() {
                "(nothing to say)".to_string()
            } else {
                read.join(" ")
            },
            how.join(", "),
            if e.token.break_after { "  | pause" } else { "" }
        ));
        for w in &e.words {
            let ph: Vec<&str> = w.phones.iter().map(|p| p.name()).collect();
            o.push_str(&format!(
                "    {:<16} {:<28} {}\n",
                w.text,
                ph.join(" "),
                w.source.name()
            ));
        }
    }
    print(&o)
}
