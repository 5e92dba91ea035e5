//! WAV in and out with hound: any PCM/float input mixed to mono, 16-bit PCM output.

use super::{Audio, MediaError};
use std::path::Path;

/// Reads a WAV file, mixing channels to mono, as samples in [-1, 1].
pub fn read_wav(path: &Path) -> Result<Audio, MediaError> {
    let f = std::fs::File::open(path).map_err(|e| MediaError::io(path, e))?;
    let size = f.metadata().map_err(|e| MediaError::io(path, e))?.len();
    decode(std::io::BufReader::new(f), size, path)
}

/// Parses WAV bytes as [`read_wav`] reads a file; `source` names them in errors.
pub fn parse_wav(bytes: &[u8], source: &str) -> Result<Audio, MediaError> {
    decode(
        std::io::Cursor::new(bytes),
        bytes.len() as u64,
        Path::new(source),
    )
}

/// Decodes a WAV of `size` bytes. A header claiming more samples than the bytes hold is
/// refused before anything is allocated for them.
fn decode<R: std::io::Read>(reader: R, size: u64, path: &Path) -> Result<Audio, MediaError> {
    let mut r = hound::WavReader::new(reader)
        .map_err(|e| MediaError::format(path, format!("not a readable WAV file: {e}")))?;
    let spec = r.spec();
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
