//! How long commands report progress: a bar on a terminal, nothing when not on one, or with
//! `--progress json` one JSON object a line on stderr (`start`, `progress` with a `value` from
//! 0 to 1, `success`, `failure` with its `reason`), as Rhubarb's `--machineReadable` does.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set when a command reports progress as JSON, so a failure is reported the same way.
static JSON_PROGRESS: AtomicBool = AtomicBool::new(false);

/// `--progress`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ProgressFlags {
    /// Progress reporting: `auto` (a bar on a terminal), `json` (one JSON line a step on
    /// stderr, for programs), `bar` or `none`.
    #[arg(long, default_value = "auto", value_name = "auto|json|bar|none")]
    pub progress: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Json,
    Bar,
    None,
}

/// A command's progress reporter.
pub struct Reporter {
    mode: Mode,
    bar: Option<indicatif::ProgressBar>,
    last: std::cell::Cell<f64>,
}

fn line(v: serde_json::Value) {
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "{v}");
    let _ = e.flush();
}

impl ProgressFlags {
    /// Starts reporting for `command` on `file`.
    pub fn start(&self, command: &str, file: &Path) -> Reporter {
        let mode = match self.progress.as_str() {
            "json" => Mode::Json,
            "bar" => Mode::Bar,
            "none" => Mode::None,
            _ if std::io::stderr().is_terminal() => Mode::Bar,
            _ => Mode::None,
        };
        let bar = (mode == Mode::Bar).then(|| {
            let b = indicatif::ProgressBar::new(100);
            b.set_style(
                indicatif::ProgressStyle::with_template(&format!("{command} {{bar:40}} {{msg}}"))
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        if mode == Mode::Json {
            JSON_PROGRESS.store(true, Ordering::Relaxed);
            line(serde_json::json!({
                "type": "start",
                "command": command,
                "file": file.display().to_string(),
            }));
        }
        Reporter {
            mode,
            bar,
            last: std::cell::Cell::new(-1.0),
        }
    }
}

impl Reporter {
    /// A reporter that says nothing.
    pub fn none() -> Reporter {
        Reporter {
            mode: Mode::None,
            bar: None,
            last: std::cell::Cell::new(-1.0),
        }
    }

    /// A step `what` begins, `value` (0–1) of the way through.
    pub fn step(&self, what: &str, value: f64) {
        let value = value.clamp(0.0, 1.0);
        if value < self.last.get() {
            return;
        }
        self.last.set(value);
        match self.mode {
            Mode::Json => line(serde_json::json!({
                "type": "progress",
                "value": (value * 100.0).round() / 100.0,
                "step": what,
            })),
            Mode::Bar => {
                if let Some(b) = &self.bar {
                    b.set_position((value * 100.0) as u64);
                    b.set_message(what.to_string());
                }
            }
            Mode::None => {}
        }
    }

    /// The command succeeded.
    pub fn done(&self) {
        match self.mode {
            Mode::Json => line(serde_json::json!({"type": "success"})),
            Mode::Bar => {
                if let Some(b) = &self.bar {
                    b.finish_and_clear();
                }
            }
            Mode::None => {}
        }
    }

    /// Whether progress goes out as JSON (then nothing else should be chatted on stderr).
    pub fn is_json(&self) -> bool {
        self.mode == Mode::Json
    }
}

/// Reports a failure as a JSON line when the command reported progress as JSON.
pub fn report_failure(message: &str) {
    if JSON_PROGRESS.load(Ordering::Relaxed) {
        line(serde_json::json!({"type": "failure", "reason": message}));
    }
}
