//! The stream container: a fixed header, the mode's settings, two payloads (appearance, pose)
//! and a CRC-32 of everything before it.
//!
//! ```text
//! "MPFS" | version u16 | fingerprint u64 | t u16 | fps f64 | frames u32 | mode u8
//! | sentence (u8 length + UTF-8) | mode settings | pose settings
//! | appearance_len u32 | pose_len u32 | appearance payload | pose payload | crc32 u32
//! ```
//! Version 1 streams (the `rd` settings of [`super::rd::RdSettings`] five bytes a mode) are
//! still read.
//! All integers little-endian. The CRC is checked before anything after the version is
//! trusted, so a damaged or truncated stream is refused before it can make a wrong face.

use super::CodecError;

pub(crate) const MAGIC: &[u8; 4] = b"MPFS";
/// Version of the stream format this build writes. Version 2 sends the `rd` mode's two
/// predictor coefficients in 12 bits each and which modes are sent as a bit mask (version 1
/// took 5 bytes a mode: a quarter of a 1.2 s clip's stream).
pub const VERSION: u16 = 2;
/// The oldest version this build still reads.
pub const OLDEST_VERSION: u16 = 1;
/// The slowest frame rate a stream may carry (frames a second): the decoder refuses slower
/// (a frame rate of 1e-300 would be no video, and frame times would overflow).
pub const MIN_FPS: f64 = 0.1;
/// The fastest frame rate a stream may carry (frames a second).
pub const MAX_FPS: f64 = 1000.0;
/// Bytes before the CRC-protected body can be checked: magic + version.
const PREFIX_LEN: usize = 6;

/// Largest frame count a stream may declare (about 11.6 hours at 25 Hz).
pub(crate) const MAX_FRAMES: u32 = 1 << 20;
/// Largest number of appearance parameters a stream may declare.
pub(crate) const MAX_MODES: u16 = 1024;

/// Little-endian field writer.
#[derive(Debug, Default)]
pub struct ByteSink {
    /// The stream's bytes.
    pub bytes: Vec<u8>,
}

impl ByteSink {
    /// Appends a byte.
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    /// Appends a little-endian `u16`.
    pub fn u16(&mut self, v: u16) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a little-endian `u32`.
    pub fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a little-endian `u64`.
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a little-endian `f32`.
    pub fn f32(&mut self, v: f32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a little-endian `f64`.
    pub fn f64(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
}

/// Little-endian field reader whose errors name the field and its byte offset.
#[derive(Debug)]
pub(crate) struct ByteSource<'a> {
    bytes: &'a [u8],
    pub pos: usize,
}

impl<'a> ByteSource<'a> {
    pub fn new(bytes: &'a [u8], pos: usize) -> Self {
        ByteSource { bytes, pos }
    }

    pub fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CodecError> {
        if self.bytes.len().saturating_sub(self.pos) < n {
            return Err(CodecError::Truncated {
                what,
                byte_offset: self.pos,
                needed: n,
                available: self.bytes.len().saturating_sub(self.pos),
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    pub fn u8(&mut self, what: &'static str) -> Result<u8, CodecError> {
        Ok(self.take(1, what)?[0])
    }
    pub fn u16(&mut self, what: &'static str) -> Result<u16, CodecError> {
        Ok(u16::from_le_bytes(self.take(2, what)?.try_into().unwrap()))
    }
    pub(crate) fn i16(&mut self, what: &'static str) -> Result<i16, CodecError> {
        Ok(i16::from_le_bytes(self.take(2, what)?.try_into().unwrap()))
    }
    pub fn u32(&mut self, what: &'static str) -> Result<u32, CodecError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }
    pub fn u64(&mut self, what: &'static str) -> Result<u64, CodecError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
    pub fn f32(&mut self, what: &'static str) -> Result<f32, CodecError> {
        Ok(f32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }
    pub fn f64(&mut self, what: &'static str) -> Result<f64, CodecError> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
    /// A field that failed a check, at the offset where it started.
    pub fn bad(&self, field_len: usize, what: String) -> CodecError {
        CodecError::Malformed {
            what,
            byte_offset: self.pos - field_len,
        }
    }
}

/// The fixed part of the header.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Header {
    pub fingerprint: u64,
    pub t: u16,
    pub fps: f64,
    pub frames: u32,
    pub mode: u8,
    pub sentence: String,
}

impl Header {
    pub fn write(&self, s: &mut ByteSink) {
        s.bytes.extend_from_slice(MAGIC);
        s.u16(VERSION);
        s.u64(self.fingerprint);
        s.u16(self.t);
        s.f64(self.fps);
        s.u32(self.frames);
        s.u8(self.mode);
        let name = truncate_utf8(&self.sentence, 255);
        s.u8(name.len() as u8);
        s.bytes.extend_from_slice(name.as_bytes());
    }

    /// Reads the header after [`check_envelope`] passed.
    pub fn read(r: &mut ByteSource) -> Result<Header, CodecError> {
        let fingerprint = r.u64("model fingerprint")?;
        let t = r.u16("number of modes t")?;
        if t == 0 || t > MAX_MODES {
            return Err(r.bad(2, format!("t = {t} (expected 1..={MAX_MODES})")));
        }
        let fps = r.f64("frame rate")?;
        if !(fps.is_finite() && (MIN_FPS..=MAX_FPS).contains(&fps)) {
            return Err(r.bad(
                8,
                format!("frame rate {fps} (expected {MIN_FPS} <= fps <= {MAX_FPS})"),
            ));
        }
        let frames = r.u32("frame count")?;
        if frames > MAX_FRAMES {
            return Err(r.bad(
                4,
                format!("frame count {frames} (expected <= {MAX_FRAMES})"),
            ));
        }
        let mode = r.u8("mode")?;
        let n = r.u8("sentence name length")? as usize;
        let raw = r.take(n, "sentence name")?;
        let sentence = std::str::from_utf8(raw)
            .map_err(|_| r.bad(n, "sentence name is not UTF-8".into()))?
            .to_string();
        Ok(Header {
            fingerprint,
            t,
            fps,
            frames,
            mode,
            sentence,
        })
    }
}

fn truncate_utf8(s: &str, max: usize) -> &str {
    let mut end = s.len().min(max);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// Appends payload lengths, payloads and the CRC.
pub fn finish(mut s: ByteSink, appearance: &[u8], pose: &[u8]) -> Vec<u8> {
    s.u32(appearance.len() as u32);
    s.u32(pose.len() as u32);
    s.bytes.extend_from_slice(appearance);
    s.bytes.extend_from_slice(pose);
    let crc = crc32fast::hash(&s.bytes);
    s.u32(crc);
    s.bytes
}

/// Checks magic, version and CRC; returns the protected body (without the CRC) and the
/// stream's format version.
pub(crate) fn check_envelope(bytes: &[u8]) -> Result<(&[u8], u16), CodecError> {
    if bytes.len() < 4 || &bytes[..4] != MAGIC {
        let mut found = [0u8; 4];
        for (f, b) in found.iter_mut().zip(bytes) {
            *f = *b;
        }
        return Err(CodecError::BadMagic {
            found: found[..bytes.len().min(4)].to_vec(),
        });
    }
    let mut r = ByteSource::new(bytes, 4);
    let version = r.u16("format version")?;
    if !(OLDEST_VERSION..=VERSION).contains(&version) {
        return Err(CodecError::Version {
            found: version,
            expected: VERSION,
        });
    }
    if bytes.len() < PREFIX_LEN + 4 {
        return Err(CodecError::Truncated {
            what: "checksum",
            byte_offset: bytes.len(),
            needed: PREFIX_LEN + 4 - bytes.len(),
            available: 0,
        });
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes(tail.try_into().unwrap());
    let computed = crc32fast::hash(body);
    if stored != computed {
        return Err(CodecError::Checksum {
            byte_offset: body.len(),
            stored,
            computed,
        });
    }
    Ok((body, version))
}

/// Reads the two payload lengths and splits the rest of the body into the payloads.
pub(crate) fn payloads<'a>(
    r: &mut ByteSource<'a>,
) -> Result<(&'a [u8], &'a [u8], usize), CodecError> {
    let a = r.u32("appearance payload length")? as usize;
    let p = r.u32("pose payload length")? as usize;
    let start = r.pos;
    let rest = r.bytes.len() - start;
    if a.checked_add(p) != Some(rest) {
        return Err(CodecError::Malformed {
            what: format!(
                "payload lengths {a} + {p} bytes do not match the {rest} bytes that follow"
            ),
            byte_offset: start - 8,
        });
    }
    let appearance = r.take(a, "appearance payload")?;
    let pose = r.take(p, "pose payload")?;
    Ok((appearance, pose, start))
}
