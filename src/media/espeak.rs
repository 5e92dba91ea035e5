//! Speech from the `espeak-ng` program (called like ffmpeg, so no GPL code is linked): text
//! in, a WAV's samples out.

use super::{Audio, MediaError};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// How to get espeak-ng, for messages.
pub const ESPEAK_HINT: &str = "install the espeak-ng program (Debian/Ubuntu: `apt-get install espeak-ng`, macOS: `brew install espeak-ng`)";

/// espeak-ng's speaking rate at rate 1, in words a minute.
pub const ESPEAK_WORDS_PER_MINUTE: f64 = 175.0;

/// Whether `espeak-ng` runs on this machine (checked once).
pub fn espeak_available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        Command::new("espeak-ng")
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

/// `text` spoken by espeak-ng's `voice` (e.g. `en-us`) at `rate` times its normal speed.
pub fn espeak_say(text: &str, voice: &str, rate: f64) -> Result<Audio, MediaError> {
    let who = format!("espeak-ng -v {voice}");
    let fail = |message: String| MediaError::Format {
        path: who.clone(),
        message,
    };
    if !espeak_available() {
        return Err(MediaError::Format {
            path: "espeak-ng".into(),
            message: format!("is not installed: {ESPEAK_HINT}"),
        });
    }
    if voice.is_empty() || voice.starts_with('-') || voice.contains(char::is_whitespace) {
        return Err(fail(format!(
            "{voice:?} is not a voice name (try en-us, en-gb, en-gb-scotland)"
        )));
    }
    let wpm = (ESPEAK_WORDS_PER_MINUTE * rate).round().clamp(80.0, 500.0) as u32;
    let out = Command::new("espeak-ng")
        .args(["-v", voice, "-s", &wpm.to_string(), "--stdout", "--"])
        .arg(text)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| fail(e.to_string()))?;
    let msg = String::from_utf8_lossy(&out.stderr).trim().to_string();
    if !out.status.success() || out.stdout.len() < 44 {
        return Err(fail(if msg.is_empty() {
            "produced no audio".into()
        } else {
            msg
        }));
    }
    // espeak-ng writes a WAV whose length fields are left unset when it streams: read the
    // header for the format and take the rest as samples.
    let b = &out.stdout;
    let rate_hz = u32::from_le_bytes([b[24], b[25], b[26], b[27]]);
    let bits = u16::from_le_bytes([b[34], b[35]]);
    let channels = u16::from_le_bytes([b[22], b[23]]).max(1) as usize;
    let data = b
        .windows(4)
        .position(|w| w == b"data")
        .map(|i| i + 8)
        .ok_or_else(|| fail("its output has no data chunk".into()))?;
    if bits != 16 || !(4000..=96000).contains(&rate_hz) {
        return Err(fail(format!(
            "unexpected output format: {bits}-bit at {rate_hz} Hz"
        )));
    }
    let frames: Vec<f32> = b[data.min(b.len())..]
        .chunks_exact(2 * channels)
        .map(|c| {
            c.chunks_exact(2)
                .map(|s| i16::from_le_bytes([s[0], s[1]]) as f32 / 32768.0)
                .sum::<f32>()
                / channels as f32
        })
        .collect();
    if frames.is_empty() {
        return Err(fail("produced no audio".into()));
    }
    Ok(Audio {
        sample_rate: rate_hz,
        samples: frames,
    })
}
