//! WAV in and out with hound: any PCM/float input mixed to mono, 16-bit PCM output.

use super::{Audio, MediaError};
use std::path::Path;

/// Reads a WAV file, mixing channels to mono, as samples in [-1, 1].
pub fn read_wav(path: &Path) -> Result<Audio, MediaError> {
    let mut r = hound::WavReader::open(path)
        .map_err(|e| MediaError::format(path, format!("not a readable WAV file: {e}")))?;
    let spec = r.spec();
    let ch = spec.channels.max(1) as usize;
    let interleaved: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => r.samples::<f32>().collect::<Result<_, _>>(),
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
            r.samples::<i32>()
                .map(|s| s.map(|v| v as f32 * scale))
                .collect::<Result<_, _>>()
        }
    }
    .map_err(|e| {
        MediaError::format(
            path,
            format!("damaged WAV data (is the file truncated?): {e}"),
        )
    })?;
    let samples = interleaved
        .chunks(ch)
        .map(|c| c.iter().sum::<f32>() / ch as f32)
        .collect();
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
