//! Speech audio in: any WAV (8/16/24/32-bit integer or float, any rate, channels mixed to
//! mono) or, through ffmpeg, any audio or video file; checked for a usable rate and length
//! and resampled to the acoustic model's rate.

use super::SpeechError;
use crate::media::{self, Audio, MediaError};
use audioadapter_buffers::direct::InterleavedSlice;
use rubato::{Fft, FixedSync, Resampler};
use std::path::Path;

/// The lowest sample rate accepted: below it there is no speech band left to hear.
pub const MIN_SAMPLE_RATE_HZ: u32 = 4000;
/// The highest sample rate accepted (a corrupt header can claim anything).
pub const MAX_SAMPLE_RATE_HZ: u32 = 384_000;

/// Reads speech audio from `path`: a `.wav` directly (through ffmpeg when it is in an
/// encoding the built-in reader does not decode), anything else through ffmpeg (its first
/// sound track).
pub fn read_speech(path: &Path) -> Result<Audio, SpeechError> {
    let is_wav = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("wav"));
    let audio = if is_wav {
        match media::read_wav(path) {
            Ok(a) => a,
            // Another encoding in a .wav (µ-law, ADPCM, 64-bit float) or another format
            // under that name: ffmpeg's, when it reads it; else the reader's own error.
            Err(MediaError::UnsupportedWav { path: p, message }) => {
                if !media::ffmpeg_available() {
                    return Err(SpeechError::Media(MediaError::NeedsFfmpeg {
                        path: p,
                        message,
                    }));
                }
                match media::read_audio_track(path, 16_000) {
                    Ok(Some(a)) => a,
                    other => {
                        let why = match other {
                            Err(e) => format!(" ({e})"),
                            _ => " (no sound track)".to_string(),
                        };
                        return Err(SpeechError::Media(MediaError::UnsupportedWav {
                            path: p,
                            message: format!("{message}; ffmpeg does not read it either{why}"),
                        }));
                    }
                }
            }
            Err(e) => return Err(e.into()),
        }
    } else {
        match media::read_audio_track(path, 16_000)? {
            Some(a) => a,
            None => {
                return Err(SpeechError::Media(MediaError::Format {
                    path: path.display().to_string(),
                    message: "has no sound track".into(),
                }))
            }
        }
    };
    check(&audio, &path.display().to_string())?;
    Ok(audio)
}

/// Checks that `audio` (named `name` in messages) has a usable rate and holds samples.
pub fn check(audio: &Audio, name: &str) -> Result<(), SpeechError> {
    if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&audio.sample_rate) {
        return Err(SpeechError::Audio {
            path: name.to_string(),
            message: format!(
                "sample rate {} Hz is not usable for speech (expected {}–{} Hz; 16 kHz or more is best)",
                audio.sample_rate, MIN_SAMPLE_RATE_HZ, MAX_SAMPLE_RATE_HZ
            ),
        });
    }
    if audio.samples.is_empty() {
        return Err(SpeechError::Audio {
            path: name.to_string(),
            message: "holds no samples".into(),
        });
    }
    if let Some(i) = audio.samples.iter().position(|s| !s.is_finite()) {
        return Err(SpeechError::Audio {
            path: name.to_string(),
            message: format!(
                "sample {i} ({:.3} s) is not a finite number",
                i as f64 / audio.sample_rate as f64
            ),
        });
    }
    Ok(())
}

/// Peak level below which audio counts as silent (−80 dB full scale).
pub const SILENT_PEAK: f32 = 1e-4;

/// The largest absolute sample.
fn peak(audio: &Audio) -> f32 {
    audio.samples.iter().fold(0f32, |m, s| m.max(s.abs()))
}

/// Whether `audio` has no sound at all in it (digital silence, below [`SILENT_PEAK`]).
pub fn is_silent(audio: &Audio) -> bool {
    peak(audio) < SILENT_PEAK
}

/// Refuses audio with no sound at all in it (digital silence), naming it.
pub fn check_not_silent(audio: &Audio, name: &str) -> Result<(), SpeechError> {
    let peak = peak(audio);
    if peak < SILENT_PEAK {
        return Err(SpeechError::Audio {
            path: name.to_string(),
            message: format!(
                "is silent (peak level {:.0} dB over its {:.2} s): there is no speech to align",
                20.0 * (peak.max(1e-12) as f64).log10(),
                audio.duration_s()
            ),
        });
    }
    Ok(())
}

/// `audio` at `rate_hz` (band-limited FFT resampling; `audio` itself when the rate already
/// matches, since an hour of speech is 230 MB of samples at 16 kHz, or when it is empty).
pub fn resample(audio: &Audio, rate_hz: u32) -> std::borrow::Cow<'_, Audio> {
    if audio.sample_rate == rate_hz || audio.samples.is_empty() {
        return std::borrow::Cow::Borrowed(audio);
    }
    let n_in = audio.samples.len();
    let resampled = (|| {
        let mut r = Fft::<f32>::new(
            audio.sample_rate as usize,
            rate_hz as usize,
            1024,
            1,
            FixedSync::Input,
        )
        .ok()?;
        let input = InterleavedSlice::new(&audio.samples, 1, n_in).ok()?;
        let cap = r.process_all_needed_output_len(n_in);
        let mut out = vec![0f32; cap];
        let (_, n_out) = {
            let mut output = InterleavedSlice::new_mut(&mut out, 1, cap).ok()?;
            r.process_all_into_buffer(&input, &mut output, n_in, None)
                .ok()?
        };
        out.truncate(n_out);
        Some(out)
    })();
    let samples =
        resampled.unwrap_or_else(|| linear_resample(&audio.samples, audio.sample_rate, rate_hz));
    std::borrow::Cow::Owned(Audio {
        sample_rate: rate_hz,
        samples,
    })
}

/// Linear interpolation: the fallback when the FFT resampler cannot be set up for a ratio.
fn linear_resample(x: &[f32], from: u32, to: u32) -> Vec<f32> {
    let n_out = (x.len() as u64 * to as u64 / from as u64) as usize;
    let step = from as f64 / to as f64;
    (0..n_out)
        .map(|i| {
            let p = i as f64 * step;
            let k = p.floor() as usize;
            let f = (p - k as f64) as f32;
            let a = x[k.min(x.len() - 1)];
            let b = x[(k + 1).min(x.len() - 1)];
            a + (b - a) * f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(rate: u32, hz: f32, n: usize) -> Audio {
        Audio {
            sample_rate: rate,
            samples: (0..n)
                .map(|i| (2.0 * std::f32::consts::PI * hz * i as f32 / rate as f32).sin() * 0.5)
                .collect(),
        }
    }

    #[test]
    fn resampling_keeps_length_and_tone() {
        let a = tone(48_000, 440.0, 48_000);
        let b = resample(&a, 16_000);
        assert_eq!(b.sample_rate, 16_000);
        assert!(
            (b.samples.len() as i64 - 16_000).abs() <= 2,
            "{}",
            b.samples.len()
        );
        // Same tone, same phase: compare with a 16 kHz tone away from the edges.
        let want = tone(16_000, 440.0, 16_000);
        let err: f32 = (2000..14000)
            .map(|i| (b.samples[i] - want.samples[i]).abs())
            .fold(0.0, f32::max);
        assert!(err < 0.01, "{err}");
    }

    #[test]
    fn unusable_rates_and_empty_audio_are_refused() {
        for rate in [0, 1, 3999, 1_000_000] {
            let e = check(&tone(rate.max(1), 1.0, 10).clone_with_rate(rate), "x.wav")
                .unwrap_err()
                .to_string();
            assert!(e.contains("x.wav") && e.contains("sample rate"), "{e}");
        }
        let e = check(
            &Audio {
                sample_rate: 16000,
                samples: vec![],
            },
            "y.wav",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("no samples"), "{e}");
    }

    trait WithRate {
        fn clone_with_rate(&self, r: u32) -> Audio;
    }
    impl WithRate for Audio {
        fn clone_with_rate(&self, r: u32) -> Audio {
            Audio {
                sample_rate: r,
                samples: self.samples.clone(),
            }
        }
    }
}
