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

/// `wFormatTag` of PCM and of IEEE float samples.
const WAVE_FORMAT_PCM: u16 = 1;
const WAVE_FORMAT_FLOAT: u16 = 3;
/// `WAVE_FORMAT_EXTENSIBLE`: the real tag is the first two bytes of its sub-format GUID.
const WAVE_FORMAT_EXTENSIBLE: u16 = 0xFFFE;

/// What a file's RIFF header says of its encoding.
#[derive(Debug, PartialEq)]
enum Header {
    /// Not RIFF/WAVE at all.
    NotRiff,
    /// RIFF/WAVE without a readable `fmt ` chunk (cut short or damaged).
    NoFormat,
    /// The encoding's `wFormatTag` (an extensible one's sub-format).
    Tag(u16),
}

/// Whether `bytes` begin as a RIFF/WAVE file.
fn is_riff_wave(bytes: &[u8]) -> bool {
    bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WAVE"
}

/// The chunks of RIFF/WAVE `bytes` in order, as (where its 8-byte head starts, its id, the
/// size it claims), up to the first whose head the bytes cut short; each is followed by its
/// body and a pad byte when the size is odd.
fn riff_chunks(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8], u32)> + '_ {
    let mut at = 12usize;
    std::iter::from_fn(move || {
        let head = bytes.get(at..at.checked_add(8)?)?;
        let size = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        let here = at;
        at = (at + 8)
            .saturating_add(size as usize)
            .saturating_add(size as usize & 1);
        Some((here, &head[..4], size))
    })
}

/// The encoding named in the `fmt ` chunk of WAV `bytes`.
fn format_tag(bytes: &[u8]) -> Header {
    if !is_riff_wave(bytes) {
        return Header::NotRiff;
    }
    let Some((at, _, size)) = riff_chunks(bytes).find(|c| c.1 == b"fmt ") else {
        return Header::NoFormat;
    };
    let body = at + 8;
    let Some(fmt) = bytes.get(body..body.saturating_add(size as usize)) else {
        return Header::NoFormat;
    };
    let tag = |b: &[u8]| u16::from_le_bytes([b[0], b[1]]);
    match fmt.len() {
        n if n >= 26 && tag(fmt) == WAVE_FORMAT_EXTENSIBLE => Header::Tag(tag(&fmt[24..])),
        n if n >= 2 => Header::Tag(tag(fmt)),
        _ => Header::NoFormat,
    }
}

/// Sizes that a WAV written to a pipe carries where the length was not known yet (ffmpeg
/// writes `0xFFFFFFFF`, some tools 0).
const UNKNOWN_SIZES: [u32; 2] = [u32::MAX, 0];
/// A `data` size at least this large that runs past the end of the file is a placeholder too
/// (sox writes `0x7FFFF000` to a pipe, arecord `0x80000000`); a smaller one is a file cut
/// short.
const PLACEHOLDER_FROM: u32 = 0x7FFF_0000;

/// A WAV written as a stream (to a pipe, or by a recorder that was stopped) whose `data`
/// chunk's size is a placeholder: the same bytes with the data running to the end of the
/// file, in whole frames, as ffmpeg and sox read them. `None` when the sizes are real.
fn with_streamed_sizes(bytes: &[u8]) -> Option<Vec<u8>> {
    if !is_riff_wave(bytes) {
        return None;
    }
    let riff_unknown = UNKNOWN_SIZES.contains(&u32::from_le_bytes(bytes[4..8].try_into().ok()?));
    let mut block_align = 1usize;
    for (at, id, size) in riff_chunks(bytes) {
        let body = at + 8;
        if id == b"fmt " {
            if let Some(b) = bytes.get(body + 12..body + 14) {
                block_align = usize::from(u16::from_le_bytes([b[0], b[1]])).max(1);
            }
        }
        if id == b"data" {
            let remaining = bytes.len() - body;
            let overruns = size as usize > remaining;
            // 0 is a real size when a chunk follows (an empty recording with a LIST after
            // it), unless the RIFF size is unknown too.
            let placeholder = size == u32::MAX
                || (size == 0 && riff_unknown)
                || (overruns && (riff_unknown || size >= PLACEHOLDER_FROM));
            if !placeholder || remaining == 0 || size as usize == remaining {
                return None;
            }
            let data = u32::try_from(remaining - remaining % block_align).ok()?;
            let mut mended = bytes.to_vec();
            mended[at + 4..at + 8].copy_from_slice(&data.to_le_bytes());
            let riff = u32::try_from(body - 8 + data as usize).ok()?;
            mended[4..8].copy_from_slice(&riff.to_le_bytes());
            return Some(mended);
        }
    }
    None
}

/// Decodes WAV `bytes`. A header claiming more samples than the bytes hold is refused
/// before anything is allocated for them.
fn decode(bytes: &[u8], path: &Path) -> Result<Audio, MediaError> {
    let mended = with_streamed_sizes(bytes);
    let bytes = mended.as_deref().unwrap_or(bytes);
    let size = bytes.len() as u64;
    let unsupported = |message: String| MediaError::UnsupportedWav {
        path: path.display().to_string(),
        message,
    };
    let mut r = hound::WavReader::new(std::io::Cursor::new(bytes)).map_err(|e| {
        // Another format named .wav, or a WAV encoding the reader does not decode, may be
        // ffmpeg's to read; a PCM or float WAV it cannot read is damaged, and refused.
        match (format_tag(bytes), e) {
            (Header::NotRiff, e) => unsupported(format!("not a WAV file: {e}")),
            (Header::Tag(tag), _) if tag != WAVE_FORMAT_PCM && tag != WAVE_FORMAT_FLOAT => {
                unsupported(format!(
                    "WAV encoding {tag:#06x} (not PCM or float), which the built-in reader does not decode"
                ))
            }
            (Header::Tag(_), hound::Error::Unsupported) => {
                unsupported("a PCM layout the built-in reader does not decode".to_string())
            }
            (_, e) => MediaError::format(path, format!("not a readable WAV file: {e}")),
        }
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
    fn other_encodings_are_left_to_ffmpeg_and_damaged_pcm_is_refused() {
        let good = wav(&[0, 1000, -1000, 500], 1, 16);
        assert_eq!(format_tag(&good), Header::Tag(WAVE_FORMAT_PCM));
        assert!(decode(&good, Path::new("ok.wav")).is_ok());
        // The fmt chunk starts at byte 12: its tag at 20, block align at 32.
        let mut mulaw = good.clone();
        mulaw[20..22].copy_from_slice(&7u16.to_le_bytes());
        let e = decode(&mulaw, Path::new("mulaw.wav")).unwrap_err();
        assert!(matches!(e, MediaError::UnsupportedWav { .. }), "{e}");
        // PCM with a block align that does not fit its channels and bits: damaged, refused
        // (ffmpeg would read it, wrongly).
        let mut damaged = good.clone();
        damaged[32..34].copy_from_slice(&3u16.to_le_bytes());
        let e = decode(&damaged, Path::new("damaged.wav")).unwrap_err();
        assert!(matches!(e, MediaError::Format { .. }), "{e}");
        assert!(e.to_string().contains("damaged.wav"), "{e}");
        // Not a RIFF file at all (an MP3 renamed, say): ffmpeg's to try.
        let e = decode(b"ID3\x04\x00 not riff at all", Path::new("song.wav")).unwrap_err();
        assert!(matches!(e, MediaError::UnsupportedWav { .. }), "{e}");
        // Cut short inside its header: damaged.
        let e = decode(&good[..30], Path::new("cut.wav")).unwrap_err();
        assert!(matches!(e, MediaError::Format { .. }), "{e}");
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

    #[test]
    fn a_wav_written_to_a_pipe_is_read_to_its_end() {
        let audio = Audio {
            sample_rate: 16000,
            samples: (0..1601).map(|k| ((k as f32) * 0.01).sin() * 0.5).collect(),
        };
        let path = std::env::temp_dir().join(format!("mp-streamed-{}.wav", std::process::id()));
        write_wav(&path, &audio).unwrap();
        let whole = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).ok();
        let expected = parse_wav(&whole, "whole.wav").unwrap();
        // ffmpeg's sizes for a pipe (both 0xFFFFFFFF), a recorder's zeros, sox's and
        // arecord's placeholders (a RIFF size 36 bytes more than the data's).
        for (riff, data) in [
            (u32::MAX, u32::MAX),
            (0, 0),
            (0x7FFF_F024, 0x7FFF_F000),
            (0x8000_0024, 0x8000_0000),
        ] {
            let mut streamed = whole.clone();
            streamed[4..8].copy_from_slice(&riff.to_le_bytes());
            streamed[40..44].copy_from_slice(&data.to_le_bytes());
            let got = parse_wav(&streamed, "piped.wav").unwrap();
            assert_eq!(got.samples, expected.samples);
            // Cut mid-sample: the whole samples before the cut.
            let got = parse_wav(&streamed[..streamed.len() - 1], "cut.wav").unwrap();
            assert_eq!(got.samples[..], expected.samples[..1600]);
        }
        // A real size past the end is still a truncated file.
        let e = parse_wav(&whole[..whole.len() - 100], "short.wav").unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        // An empty recording with a chunk after its data: no samples, not the chunk's bytes.
        let mut empty = whole[..44].to_vec();
        empty[40..44].copy_from_slice(&0u32.to_le_bytes());
        empty.extend_from_slice(b"LIST\x04\0\0\0INFO");
        let riff = (empty.len() - 8) as u32;
        empty[4..8].copy_from_slice(&riff.to_le_bytes());
        assert!(parse_wav(&empty, "empty.wav").unwrap().samples.is_empty());
    }
}
