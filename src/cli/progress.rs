//! How commands report progress: a bar on a terminal, nothing when not on one, or with
//! `--progress json` (any command) one JSON object a line on stderr, as Rhubarb's
//! `--machineReadable` does: `start`, `progress` with a `value` from 0 to 1, `log` with a
//! `level` (`warning`, `note`) and its `message`, then `success` or `failure` with its
//! `reason`. In JSON mode nothing else is written to stderr.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::OnceLock;

/// The mode the command line chose, set once by [`init`].
static MODE: OnceLock<Mode> = OnceLock::new();

/// `--progress`, taken by every command.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ProgressFlags {
    /// Progress reporting: `auto` or `bar` (a bar on a terminal), `json` (one JSON line a
    /// step, and warnings as JSON, on stderr, for programs, and nothing else there) or
    /// `none`.
    #[arg(
        long,
        global = true,
        default_value = "auto",
        value_parser = ["auto", "json", "bar", "none"]
    )]
    pub progress: String,
    /// Rhubarb's name for `--progress json` (accepted so its scripts run; not shown).
    #[arg(long = "machineReadable", global = true, hide = true)]
    pub machine_readable: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Json,
    Bar,
    None,
}

fn mode() -> Mode {
    *MODE.get().unwrap_or(&Mode::None)
}

/// Whether progress goes out as JSON (then nothing else should be chatted on stderr).
pub fn is_json() -> bool {
    mode() == Mode::Json
}

/// Whether bars may be drawn.
fn bars_allowed() -> bool {
    mode() == Mode::Bar
}

/// In JSON mode, where the JSON lines go: the original stderr, kept apart once stderr itself
/// is pointed at /dev/null so that no other output (a summary line, a library's message) can
/// break a reader of the JSON.
#[cfg(unix)]
static JSON_FD: OnceLock<std::os::fd::RawFd> = OnceLock::new();

fn line(v: serde_json::Value) {
    #[cfg(unix)]
    if let Some(&fd) = JSON_FD.get() {
        use std::os::fd::FromRawFd;
        // SAFETY: `fd` is a descriptor this process duplicated and keeps open; the File is
        // never dropped, so it is never closed.
        let mut f = std::mem::ManuallyDrop::new(unsafe { std::fs::File::from_raw_fd(fd) });
        let _ = writeln!(f, "{v}");
        return;
    }
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "{v}");
    let _ = e.flush();
}

/// JSON mode: the original stderr kept for the JSON lines, stderr itself sent to /dev/null.
#[cfg(unix)]
fn reserve_stderr_for_json() {
    // SAFETY: plain descriptor calls; on any failure stderr is left as it was.
    unsafe {
        let saved = libc::dup(2);
        if saved < 0 {
            return;
        }
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY);
        if null < 0 || libc::dup2(null, 2) < 0 {
            libc::close(saved);
            return;
        }
        libc::close(null);
        let _ = JSON_FD.set(saved);
    }
}

#[cfg(not(unix))]
fn reserve_stderr_for_json() {}

/// Sets the mode from the command line and, in JSON mode, reports that `command` starts
/// (on `file`, when it has one input file).
pub fn init(flags: &ProgressFlags, command: &str, file: Option<&Path>) -> anyhow::Result<()> {
    let mode = match flags.progress.as_str() {
        _ if flags.machine_readable => Mode::Json,
        "json" => Mode::Json,
        "bar" => Mode::Bar,
        "none" => Mode::None,
        "auto" if std::io::stderr().is_terminal() => Mode::Bar,
        "auto" => Mode::None,
        other => anyhow::bail!("--progress {other:?}: expected auto, json, bar or none"),
    };
    let _ = MODE.set(mode);
    if mode == Mode::Json {
        reserve_stderr_for_json();
        // A panic is a failure line too (its message would otherwise go to /dev/null).
        std::panic::set_hook(Box::new(|info| {
            line(
                serde_json::json!({"type": "failure", "reason": format!("internal error: {info}")}),
            );
        }));
        let mut start = serde_json::json!({"type": "start", "command": command});
        if let Some(f) = file {
            start["file"] = f.display().to_string().into();
        }
        line(start);
    }
    Ok(())
}

/// Reports that the command succeeded (JSON mode).
pub fn report_success() {
    if is_json() {
        line(serde_json::json!({"type": "success"}));
    }
}

/// Reports a failure as a JSON line when the command reports progress as JSON; whether it
/// did (then the plain error line is left out).
pub fn report_failure(message: &str) -> bool {
    let json = is_json();
    if json {
        line(serde_json::json!({"type": "failure", "reason": message}));
    }
    json
}

/// A warning on stderr (`warning: …`, or a JSON `log` line in JSON mode).
pub fn warning(message: &str) {
    log("warning", message);
}

/// A note on stderr (`note: …`, or a JSON `log` line in JSON mode).
pub fn note(message: &str) {
    log("note", message);
}

fn log(level: &str, message: &str) {
    if is_json() {
        line(serde_json::json!({"type": "log", "level": level, "message": message}));
    } else {
        eprintln!("{level}: {message}");
    }
}

/// The last value of the command's JSON `progress` lines (its bits; it starts at −1): they
/// only rise, whichever bar, step or thread reports them.
static LAST_JSON: AtomicU64 = AtomicU64::new(0xBFF0_0000_0000_0000);

/// Whether a bar of named steps is on the terminal (a count bar then stays hidden: two bars
/// would draw over each other).
static STEP_BAR_LIVE: AtomicBool = AtomicBool::new(false);

/// A JSON `progress` line, when the value has moved on by at least a hundredth.
fn json_progress(what: &str, value: f64) {
    let value = (value.clamp(0.0, 1.0) * 100.0).round() / 100.0;
    let rose = LAST_JSON
        .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |b| {
            (value > f64::from_bits(b)).then_some(value.to_bits())
        })
        .is_ok();
    if rose {
        line(serde_json::json!({"type": "progress", "value": value, "step": what}));
    }
}

/// A bar of `len` positions drawn with `template` (indicatif's), or none when bars are not
/// drawn, a step bar is already on the terminal (two would draw over each other), or the
/// caller is `quiet`.
fn bar(template: &str, len: u64, quiet: bool) -> Option<indicatif::ProgressBar> {
    (!quiet && bars_allowed() && !STEP_BAR_LIVE.load(Ordering::Relaxed)).then(|| {
        let b = indicatif::ProgressBar::new(len);
        b.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    })
}

/// A command's steps: a bar of named steps on a terminal, `progress` lines in JSON mode.
pub struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    /// Says nothing at all ([`Reporter::none`]).
    silent: bool,
}

impl Reporter {
    /// Steps of `command`, reported as the command line chose.
    pub fn start(command: &str) -> Reporter {
        let bar = bar(&format!("{command} {{bar:40}} {{msg}}"), 100, false);
        STEP_BAR_LIVE.store(bar.is_some(), Ordering::Relaxed);
        Reporter { bar, silent: false }
    }

    /// A reporter that says nothing.
    pub fn none() -> Reporter {
        Reporter {
            bar: None,
            silent: true,
        }
    }

    /// A step `what` begins, `value` (0–1) of the way through.
    pub fn step(&self, what: &str, value: f64) {
        if let Some(b) = &self.bar {
            b.set_position((value.clamp(0.0, 1.0) * 100.0) as u64);
            b.set_message(what.to_string());
        } else if is_json() && !self.silent {
            json_progress(what, value);
        }
    }

    /// The steps are over (the bar is removed).
    pub fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
            STEP_BAR_LIVE.store(false, Ordering::Relaxed);
        }
    }

    /// Whether progress goes out as JSON (then nothing else should be chatted on stderr).
    pub fn is_json(&self) -> bool {
        is_json()
    }
}

/// A progress bar on stderr, `WHAT [bar] done/total`, drawn as the command line chose and
/// when the command is not printing JSON on standard output; in JSON progress mode, `progress`
/// lines instead.
pub struct Progress {
    what: String,
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    /// A bar for `len` steps (0 when the total is not known yet: [`set`](Self::set) gives it);
    /// `quiet`: no bar (the command prints JSON on standard output).
    pub fn new(what: &str, len: usize, quiet: bool) -> Progress {
        Progress {
            what: what.trim().to_string(),
            bar: bar(
                &format!("{what} {{bar:40}} {{pos}}/{{len}}"),
                len as u64,
                quiet,
            ),
        }
    }

    /// `done` of `total` steps.
    pub fn set(&self, done: usize, total: usize) {
        if let Some(b) = &self.bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        } else if is_json() && total > 0 {
            json_progress(&self.what, done as f64 / total as f64);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
