//! `mouthpiece stream MODEL`: phones in as JSON lines on standard input, frames out on
//! standard output as they are ready (Y4M, or c(t) as JSON lines), with a fixed look-ahead.
//!
//! Each input line is one phone: `{"phone": "AA1", "duration": 0.08}`, or with times
//! `{"phone": "AA", "start": 0.31, "end": 0.39}` (`start` may be left out; a gap before
//! `start` is filled with silence). Blank lines are skipped. The input's end is the
//! sentence's end. Frames already written stay written when a later line is bad: the error
//! names the line and the command exits with status 1.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use mouthpiece::animate::{StreamOptions, TalkingHead, TrajectoryStream};
use mouthpiece::media::Y4mStream;
use mouthpiece::phonetics::Phone;
use mouthpiece::FrameParams;
use std::io::{BufRead, Read, Write};
use std::path::PathBuf;

/// The longest phone a line may give, seconds (a longer one is surely a unit mistake).
const MAX_PHONE_S: f64 = 600.0;
/// The longest speech sound (not a pause) a line may give, seconds: held breath runs out
/// long before, so a longer one is times in milliseconds.
const MAX_SPEECH_PHONE_S: f64 = 30.0;
/// The longest input line: a phone's line is tens of bytes, so this only stops runaway input.
const MAX_LINE_BYTES: usize = 64 * 1024;
/// Gaps and overlaps between phones smaller than this are rounding, not pauses.
const TIME_TOLERANCE_S: f64 = 1e-6;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StreamFormat {
    /// Rendered frames as a Y4M stream (pipe it to ffplay or ffmpeg).
    Y4m,
    /// One JSON object a frame: `{"frame": k, "time_s": t, "c": [...]}`.
    Json,
}

#[derive(Args, Debug)]
pub struct StreamArgs {
    /// The model file (with phone models).
    pub model: PathBuf,
    /// What to write on standard output.
    #[arg(long, value_enum, default_value = "y4m")]
    pub format: StreamFormat,
    /// Frames of look-ahead: a frame is written once the phones received reach this many
    /// frames past it (1 frame is 40 ms at 25 frames/s; see `eval stream`).
    #[arg(long, default_value_t = StreamOptions::default().lookahead_frames)]
    pub lookahead: usize,
    /// The most frames one solve covers ahead of the frame it writes.
    #[arg(long, default_value_t = StreamOptions::default().max_window_frames)]
    pub max_window: usize,
    /// Frames past the input's end expected to show whatever phone comes next (0: none).
    #[arg(long, default_value_t = StreamOptions::default().future_frames)]
    pub future: usize,
}

/// One input line's phone, where it starts (when given) and how it says where it ends.
struct PhoneLine {
    phone: Phone,
    /// The phone as the line writes it (`AA1`), for messages.
    label: String,
    start_s: Option<f64>,
    until: Until,
}

/// A phone's `duration`, or its `end` time.
enum Until {
    Duration(f64),
    End(f64),
}

/// Reads one JSON line (`what` names it in errors).
fn parse_line(line: &str, what: &str) -> Result<PhoneLine> {
    let v: serde_json::Value =
        serde_json::from_str(line).with_context(|| format!("{what}: not a JSON object"))?;
    let Some(obj) = v.as_object() else {
        bail!("{what}: expected a JSON object such as {{\"phone\": \"AA\", \"duration\": 0.08}}");
    };
    for key in obj.keys() {
        if !matches!(key.as_str(), "phone" | "start" | "end" | "duration") {
            bail!("{what}: unknown key {key:?} (expected phone, duration, start, end)");
        }
    }
    let name = obj
        .get("phone")
        .and_then(|p| p.as_str())
        .with_context(|| format!("{what}: no \"phone\" string"))?;
    let phone: Phone = name.parse().with_context(|| what.to_string())?;
    let number = |key: &str| -> Result<Option<f64>> {
        match obj.get(key) {
            None => Ok(None),
            Some(x) => match x.as_f64() {
                Some(f) if f.is_finite() => Ok(Some(f)),
                _ => bail!("{what}: \"{key}\" is {x} (expected a finite number of seconds)"),
            },
        }
    };
    let start_s = number("start")?;
    let until = match (number("end")?, number("duration")?) {
        (None, None) => bail!("{what}: give the phone's \"duration\" or its \"end\""),
        (Some(_), Some(_)) => bail!("{what}: give \"duration\" or \"end\", not both"),
        (Some(end), None) => Until::End(end),
        (None, Some(d)) => Until::Duration(d),
    };
    Ok(PhoneLine {
        phone,
        label: name.to_string(),
        start_s,
        until,
    })
}

pub fn run(a: StreamArgs) -> Result<()> {
    let head = TalkingHead::load(&a.model)?;
    let fps = head.fps();
    let opts = StreamOptions {
        lookahead_frames: a.lookahead,
        max_window_frames: a.max_window.max(a.lookahead),
        future_frames: a.future,
    };
    let mut stream = TrajectoryStream::new(&head.phones, fps, opts)?;
    let pose = head.model.mean_pose();
    let stdout = std::io::stdout().lock();
    let mut out = Output::new(a.format, stdout, fps);
    let emit =
        |stream: &mut TrajectoryStream, out: &mut Output<std::io::StdoutLock>| -> Result<()> {
            while let Some(c) = stream.next_frame()? {
                let k = stream.emitted() - 1;
                out.frame(k, k as f64 / fps, &c, &|c| {
                    head.model.render(&FrameParams { pose, c: c.clone() })
                })?;
            }
            Ok(())
        };
    let mut stdin = std::io::stdin().lock();
    let mut buf = Vec::new();
    for i in 1.. {
        let what = format!("standard input, line {i}");
        buf.clear();
        let n = (&mut stdin)
            .take(MAX_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut buf)
            .with_context(|| what.clone())?;
        if n == 0 {
            break;
        }
        if buf.len() > MAX_LINE_BYTES {
            bail!("{what}: longer than {MAX_LINE_BYTES} bytes (expected one phone a line)");
        }
        let line = std::str::from_utf8(&buf)
            .map_err(|e| anyhow::anyhow!("{what}: not UTF-8 (byte {})", e.valid_up_to() + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let p = parse_line(line, &what)?;
        let now = stream.end_s();
        if let Some(start) = p.start_s {
            if start < now - TIME_TOLERANCE_S {
                if now == 0.0 {
                    bail!(
                        "{what}: phone {} starts at {} s, before 0 s",
                        p.label,
                        seconds(start)
                    );
                }
                bail!(
                    "{what}: phone {} starts at {} s, before the previous one ends at {} s",
                    p.label,
                    seconds(start),
                    seconds(now)
                );
            }
            let gap = start - now;
            if gap > MAX_PHONE_S {
                bail!(
                    "{what}: phone {} starts at {} s, after a pause of {} s (expected at most {MAX_PHONE_S} s: are the times in seconds?)",
                    p.label,
                    seconds(start),
                    seconds(gap)
                );
            }
            if gap > TIME_TOLERANCE_S {
                stream
                    .push(Phone::Sil, start - now)
                    .with_context(|| what.clone())?;
            }
        }
        let begin = stream.end_s();
        let duration = match p.until {
            Until::Duration(d) => d,
            Until::End(end) => end - begin,
        };
        if !(duration > 0.0) {
            bail!(
                "{what}: phone {} lasts {} s (expected a positive duration; it would end at or before {} s)",
                p.label,
                seconds(duration),
                seconds(begin)
            );
        }
        let speech = !p.phone.is_silence();
        if speech && duration > MAX_SPEECH_PHONE_S {
            bail!(
                "{what}: phone {} lasts {} s (expected at most {MAX_SPEECH_PHONE_S} s for a speech sound; a pause may last {MAX_PHONE_S} s: are the times in seconds?)",
                p.label,
                seconds(duration)
            );
        }
        if duration > MAX_PHONE_S {
            bail!(
                "{what}: phone {} lasts {} s (expected at most {MAX_PHONE_S} s: are the times in seconds?)",
                p.label,
                seconds(duration)
            );
        }
        stream
            .push(p.phone, duration)
            .with_context(|| what.clone())?;
        emit(&mut stream, &mut out)?;
    }
    stream.finish();
    emit(&mut stream, &mut out)?;
    if stream.emitted() == 0 {
        super::progress::note("standard input held no phones, so no frames were written");
    }
    Ok(())
}

/// A time in seconds for a message: to the microsecond (so a time just past a limit does not
/// print as the limit), or in scientific notation when huge.
fn seconds(v: f64) -> String {
    if v.abs() < 1e12 {
        mouthpiece::media::format_decimal(v, 6)
    } else {
        format!("{v:.3e}")
    }
}

/// Standard output in the chosen format.
enum Output<W: Write> {
    Y4m(Y4mStream<W>),
    Json(W),
}

impl<W: Write> Output<W> {
    fn new(format: StreamFormat, w: W, fps: f64) -> Self {
        match format {
            StreamFormat::Y4m => Output::Y4m(Y4mStream::new(w, fps)),
            StreamFormat::Json => Output::Json(w),
        }
    }

    fn frame(
        &mut self,
        k: usize,
        t: f64,
        c: &nalgebra::DVector<f64>,
        render: &dyn Fn(&nalgebra::DVector<f64>) -> image::RgbImage,
    ) -> Result<()> {
        match self {
            Output::Y4m(s) => s.push(&render(c)).context("writing standard output")?,
            Output::Json(w) => {
                let line = serde_json::json!({
                    "frame": k,
                    "time_s": t,
                    "c": c.iter().copied().collect::<Vec<f64>>(),
                });
                writeln!(w, "{line}").context("writing standard output")?;
                w.flush().context("writing standard output")?;
            }
        }
        Ok(())
    }
}
