//! WAV in and out with hound: any PCM/float input mixed to mono, 16-bit PCM output.

use super::{Audio, MediaError};
use std::path::Path;

/// Reads a WAV file, mixing channels to mono, as samples in [-1, 1].
pub fn read_wav(path: &Path) -> Result<Audio, MediaError> {
    let bytes = std::fs::read(path).map_err(|e| MediaError::io(path, e))?;
    decode(&bytes, path)
}

/// Parses WAV bytes as [`read_wav`] reads a file; `source` names them in errors.
pub fn parse_wav(bytes: &[u8], source: &str) -> Result<Audio, MediaError> {
    decode(bytes, Path::new(source))
}

/// The samples of 16-bit PCM `bytes` holding `n` samples in all, when each takes two bytes
/// (hound's reader, at the data and then one frame on, says where they start and how wide
/// a frame is); `None` for any other layout, or data cut short.
fn pcm16_samples(bytes: &[u8], n: usize, channels: usize) -> Option<&[u8]> {
    let reader = || hound::WavReader::new(std::io::Cursor::new(bytes)).ok();
    let start = reader()?.into_inner().position() as usize;
    if n >= channels {
        let mut r = reader()?;
        r.seek(1).ok()?;
        if r.into_inner().position() as usize != start + 2 * channels {
            return None;
        }
    }
    bytes.get(start..start.checked_add(n.checked_mul(2)?)?)
}

/// Decodes WAV `bytes`. A header claiming more samples than the bytes hold is refused
/// before anything is allocated for them.
fn decode(bytes: &[u8], path: &Path) -> Result<Audio, MediaError> {
    let size = bytes.len() as u64;
    let unsupported = |message: String| MediaError::UnsupportedWav {
        path: path.display().to_string(),
        message,
    };
    let mut r = hound::WavReader::new(std::io::Cursor::new(bytes)).map_err(|e| match e {
        // A header the reader does not know (another encoding, or another format named
        // .wav), as against a file cut short.
        hound::Error::Unsupported | hound::Error::FormatError(_) => {
            unsupported(format!("not a WAV file the built-in reader decodes: {e}"))
        }
        e => MediaError::format(path, format!("not a readable WAV file: {e}")),
    })?;
    let spec = r.spec();
    if spec.bits_per_sample > 32 {
        return Err(unsupported(format!(
            "{}-bit samples, which the built-in reader does not decode",
            spec.bits_per_sample
        )));
    }
    let bytes_per_sample = u64::from(spec.bits_per_sample).div_ceil(8).max(1);
    let claimed = u64::from(r.len());
    if claimed.saturating_mul(bytes_per_sample) > size {
        return Err(MediaError::format(
            path,
            format!(
                "the header claims {claimed} samples of {bytes_per_sample} bytes, more than the {size} bytes of the file (is it truncated?)"
            ),
        ));
    }
    let ch = spec.channels.max(1) as usize;
    // 16-bit PCM, the usual speech file, straight from its bytes (hound's sample by sample
    // reading took 6 ms for 16 s of speech).
    let fast = (spec.sample_format == hound::SampleFormat::Int && spec.bits_per_sample == 16)
        .then(|| pcm16_samples(bytes, claimed as usize, ch))
        .flatten();
    // One frame's channels mixed to mono (a last frame cut short: those it has).
    fn mix(frame: impl Iterator<Item = f32>, ch: usize) -> f32 {
        frame.sum::<f32>() / ch as f32
    }
    let samples: Vec<f32> = if let Some(data) = fast {
        // Mixed to mono as they are read: an hour of 44.1 kHz stereo would otherwise hold
        // 1.3 GB of interleaved samples beside the file's bytes.
        const SCALE: f32 = 1.0 / 32768.0;
        let sample = |b: &[u8]| i16::from_le_bytes([b[0], b[1]]) as f32 * SCALE;
        if ch == 1 {
            data.chunks_exact(2).map(sample).collect()
        } else {
            data.chunks(2 * ch)
                .map(|f| mix(f.chunks_exact(2).map(sample), ch))
                .collect()
        }
    } else {
        let interleaved: Vec<f32> = match spec.sample_format {
            hound::SampleFormat::Float => r.samples::<f32>().collect::<Result<_, _>>(),
            hound::SampleFormat::Int => {
                let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
                r.samples::<i32>()
                    .map(|s| s.map(|v| v as f32 * scale))
                    .collect::<Result<_, _>>()
            }
        }
        .map_err(|e: hound::Error| {
            MediaError::format(
                path,
                format!("damaged WAV data (is the file truncated?): {e}"),
            )
        })?;
        // Mono is kept as read (a copy of an hour's samples at 16 kHz would be another
        // 230 MB).
        if ch == 1 {
            let mut samples = interleaved;
            // hound's reader gives no length hint, so its buffer may have grown past them.
            samples.shrink_to_fit();
            samples
        } else {
            interleaved
                .chunks(ch)
                .map(|f| mix(f.iter().copied(), ch))
                .collect()
        }
    };
    Ok(Audio {
        sample_rate: spec.sample_rate,
        samples,
    })
}

/// Writes mono 16-bit PCM, atomically.
pub fn write_wav(path: &Path, audio: &Audio) -> Result<(), MediaError> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: audio.sample_rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut bytes = std::io::Cursor::new(Vec::with_capacity(audio.samples.len() * 2 + 44));
    {
        let mut w = hound::WavWriter::new(&mut bytes, spec)
            .map_err(|e| MediaError::format(path, e.to_string()))?;
        for s in &audio.samples {
            let v = (s.clamp(-1.0, 1.0) * 32767.0).round() as i16;
            w.write_sample(v)
                .map_err(|e| MediaError::format(path, e.to_string()))?;
        }
        w.finalize()
            .map_err(|e| MediaError::format(path, e.to_string()))?;
    }
    crate::output::write_bytes_atomic(path, bytes.get_ref()).map_err(|e| MediaError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A WAV of `samples` (interleaved, as 16-bit values) in `channels`, `bits` a sample.
    fn wav(samples: &[i16], channels: u16, bits: u16) -> Vec<u8> {
        let spec = hound::WavSpec {
            channels,
            sample_rate: 16_000,
            bits_per_sample: bits,
            sample_format: hound::SampleFormat::Int,
        };
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = hound::WavWriter::new(&mut out, spec).unwrap();
        for &v in samples {
            w.write_sample((v as i32) << (bits - 16)).unwrap();
        }
        w.finalize().unwrap();
        out.into_inner()
    }

    #[test]
    fn sixteen_bit_pcm_read_from_its_bytes_as_hound_reads_it() {
        let samples: Vec<i16> = (0..999)
            .map(|k| ((k * 7919) % 65536 - 32768) as i16)
            .collect();
        for channels in [1u16, 3] {
            let n = samples.len() / channels as usize * channels as usize;
            let want: Vec<f32> = samples[..n]
                .chunks(channels as usize)
                .map(|c| c.iter().map(|&v| v as f32 / 32768.0).sum::<f32>() / channels as f32)
                .collect();
            // 16 bits (read from the bytes) and 24 (read by hound) give the same samples.
            for bits in [16u16, 24] {
                let bytes = wav(&samples[..n], channels, bits);
                if bits == 16 {
                    assert!(pcm16_samples(&bytes, n, channels as usize).is_some());
                }
                let got = parse_wav(&bytes, "t.wav").unwrap();
                assert_eq!(got.samples, want, "{channels} channels, {bits} bits");
            }
        }
        // Cut short: refused, naming the file.
        let bytes = wav(&samples, 1, 16);
        let e = parse_wav(&bytes[..bytes.len() - 100], "cut.wav").unwrap_err();
        assert!(e.to_string().contains("cut.wav"), "{e}");
    }
}
