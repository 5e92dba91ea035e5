//! The versioned binary container that models (and anything saved with them) live in: a leaf
//! utility below every stage, which each stage fills with its own sections.
//!
//! Layout: magic `MPCE`, format version (u32 LE), a sequence of sections
//! (`tag: [u8; 4]`, `len: u64 LE`, payload), then a CRC-32 of everything before it. Each stage
//! encodes its own section with `ByteWriter` and decodes it with `ByteReader`; a file of
//! another version or with a bad checksum is refused with a clear message.

use std::path::Path;

pub(crate) const MAGIC: &[u8; 4] = b"MPCE";
/// Version of the container layout this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Errors reading a container or one of its sections.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The error underneath.
        source: std::io::Error,
    },
    /// The file does not start with the magic number `MPCE`.
    #[error("{path}: not a mouthpiece model file (bad magic number)")]
    BadMagic {
        /// The file (or the name of the source) it is about.
        path: String,
    },
    /// The file has another container version than this build reads.
    #[error("{path}: format version {found}, but this build reads version {expected}; retrain or convert the model")]
    Version {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// The file's CRC-32 does not match its bytes (damaged or truncated).
    #[error("{path}: checksum mismatch (the file is damaged or truncated)")]
    Checksum {
        /// The file (or the name of the source) it is about.
        path: String,
    },
    /// A section header is cut or claims more bytes than the file holds.
    #[error("{path}: truncated or malformed: {what}")]
    Malformed {
        /// The file (or the name of the source) it is about.
        path: String,
        /// What is cut or claims too much.
        what: String,
    },
    /// The file has no section with the tag asked for.
    #[error("{path}: no {tag:?} section (the model was saved without it)")]
    MissingSection {
        /// The file (or the name of the source) it is about.
        path: String,
        /// The section's four-letter tag.
        tag: String,
    },
}

/// A container being assembled or one that was read.
#[derive(Clone, Debug, Default)]
pub struct Container {
    /// The sections in file order: tag and payload.
    pub sections: Vec<([u8; 4], Vec<u8>)>,
}

impl Container {
    /// An empty container.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) the section `tag`.
    pub fn put(&mut self, tag: &[u8; 4], payload: Vec<u8>) {
        self.sections.retain(|(t, _)| t != tag);
        self.sections.push((*tag, payload));
    }

    /// The payload of section `tag`, if present.
    pub fn get(&self, tag: &[u8; 4]) -> Option<&[u8]> {
        self.sections
            .iter()
            .find(|(t, _)| t == tag)
            .map(|(_, p)| p.as_slice())
    }

    /// The payload of section `tag`, or [`FileError::MissingSection`] naming `path`.
    pub fn section(&self, tag: &[u8; 4], path: &str) -> Result<&[u8], FileError> {
        self.get(tag).ok_or_else(|| FileError::MissingSection {
            path: path.into(),
            tag: String::from_utf8_lossy(tag).into_owned(),
        })
    }

    /// The container's bytes: magic, version, sections, CRC-32.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        for (tag, payload) in &self.sections {
            out.extend_from_slice(tag);
            out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
            out.extend_from_slice(payload);
        }
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Parses container bytes; `path` names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: &str) -> Result<Container, FileError> {
        let p = || path.to_string();
        if bytes.len() < 12 || &bytes[..4] != MAGIC {
            return Err(FileError::BadMagic { path: p() });
        }
        let version = u32::from_le_bytes(bytes[4..8].try_into().unwrap());
        if version != FORMAT_VERSION {
            return Err(FileError::Version {
                path: p(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        if crc32fast::hash(body) != u32::from_le_bytes(crc.try_into().unwrap()) {
            return Err(FileError::Checksum { path: p() });
        }
        let mut sections = Vec::new();
        let mut at = 8;
        while at < body.len() {
            if body.len() - at < 12 {
                return Err(FileError::Malformed {
                    path: p(),
                    what: format!("section header at byte {at}"),
                });
            }
            let tag: [u8; 4] = body[at..at + 4].try_into().unwrap();
            let len = u64::from_le_bytes(body[at + 4..at + 12].try_into().unwrap()) as usize;
            at += 12;
            if len > body.len() - at {
                return Err(FileError::Malformed {
                    path: p(),
                    what: format!(
                        "section {:?} claims {len} bytes",
                        String::from_utf8_lossy(&tag)
                    ),
                });
            }
            if sections.iter().any(|(t, _)| *t == tag) {
                return Err(FileError::Malformed {
                    path: p(),
                    what: format!(
                        "section {:?} appears twice (at byte {})",
                        String::from_utf8_lossy(&tag),
                        at - 12
                    ),
                });
            }
            sections.push((tag, body[at..at + len].to_vec()));
            at += len;
        }
        Ok(Container { sections })
    }

    /// Writes the container to `path` atomically.
    pub fn save(&self, path: &Path) -> Result<(), FileError> {
        crate::output::write_bytes_atomic(path, &self.to_bytes()).map_err(|source| FileError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads and checks the container at `path` (magic, version, checksum, section headers).
    pub fn load(path: &Path) -> Result<Container, FileError> {
        let bytes = std::fs::read(path).map_err(|source| FileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Container::from_bytes(&bytes, &path.display().to_string())
    }
}

/// Little-endian encoder for section payloads.
#[derive(Default)]
pub(crate) struct ByteWriter {
    pub buf: Vec<u8>,
}

impl ByteWriter {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }
    pub fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.u32(*x);
        }
    }
    pub fn f32s(&mut self, v: &[f32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// A length-prefixed byte string.
    pub fn bytes(&mut self, v: &[u8]) {
        self.u64(v.len() as u64);
        self.buf.extend_from_slice(v);
    }
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

/// Decoder matching [`ByteWriter`]; every read checks bounds and names what it was reading.
pub(crate) struct ByteReader<'a> {
    data: &'a [u8],
    at: usize,
    what: &'static str,
}

/// A decoding failure inside a section: what was being read and where.
#[derive(Debug, Clone, thiserror::Error)]
#[error("section {section}: truncated or malformed at byte {offset} ({what})")]
pub struct DecodeError {
    /// The section's tag.
    pub section: &'static str,
    /// Byte offset in the section.
    pub offset: usize,
    /// What is cut or claims too much.
    pub what: String,
}

impl<'a> ByteReader<'a> {
    /// A reader over `data`; `what` names the section in errors.
    pub fn new(data: &'a [u8], what: &'static str) -> Self {
        ByteReader { data, at: 0, what }
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], DecodeError> {
        if self.data.len() - self.at < n {
            return Err(DecodeError {
                section: self.what,
                offset: self.at,
                what: what.to_string(),
            });
        }
        let s = &self.data[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1, "u8")?[0])
    }
    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take(4, "u32")?.try_into().unwrap()))
    }
    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.take(8, "u64")?.try_into().unwrap()))
    }
    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.take(8, "f64")?.try_into().unwrap()))
    }
    fn len(&mut self, elem: usize, what: &str) -> Result<usize, DecodeError> {
        let n = self.u64()?;
        self.check_count(n, elem, what)
    }
    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.at
    }
    /// Checks a count `n` read from the section (just before the current position) against
    /// the bytes left: `n` elements of at least `min_bytes` each must fit in them. Call it
    /// before allocating for `n` elements.
    pub fn check_count(&self, n: u64, min_bytes: usize, what: &str) -> Result<usize, DecodeError> {
        let fits = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(min_bytes))
            .is_some_and(|b| b <= self.remaining());
        if !fits {
            return Err(DecodeError {
                section: self.what,
                offset: self.at,
                what: format!(
                    "{what}: {n} claimed, at least {min_bytes} bytes each, but only {} bytes follow",
                    self.remaining()
                ),
            });
        }
        Ok(n as usize)
    }
    pub fn f64s(&mut self) -> Result<Vec<f64>, DecodeError> {
        let n = self.len(8, "f64 array")?;
        Ok(self
            .take(n * 8, "f64 array")?
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    pub fn u32s(&mut self) -> Result<Vec<u32>, DecodeError> {
        let n = self.len(4, "u32 array")?;
        Ok(self
            .take(n * 4, "u32 array")?
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    pub fn f32s(&mut self) -> Result<Vec<f32>, DecodeError> {
        let n = self.len(4, "f32 array")?;
        Ok(self
            .take(n * 4, "f32 array")?
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    /// A length-prefixed byte string written by [`ByteWriter::bytes`].
    pub fn bytes(&mut self) -> Result<Vec<u8>, DecodeError> {
        let n = self.len(1, "byte string")?;
        Ok(self.take(n, "byte string")?.to_vec())
    }
    /// A decoding error at the current position, for checks the caller makes.
    pub fn error(&self, what: String) -> DecodeError {
        DecodeError {
            section: self.what,
            offset: self.at,
            what,
        }
    }
    /// True when every byte has been read.
    pub fn is_done(&self) -> bool {
        self.at == self.data.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn container_round_trips_and_detects_damage() {
        let mut c = Container::new();
        let mut w = ByteWriter::new();
        w.f64s(&[1.0, -2.5]);
        w.bytes(b"hello");
        c.put(b"TEST", w.into_bytes());
        let bytes = c.to_bytes();
        let back = Container::from_bytes(&bytes, "x").unwrap();
        let mut r = ByteReader::new(back.get(b"TEST").unwrap(), "TEST");
        assert_eq!(r.f64s().unwrap(), vec![1.0, -2.5]);
        assert_eq!(r.bytes().unwrap(), b"hello");
        assert!(r.is_done());

        let mut damaged = bytes.clone();
        damaged[14] ^= 1;
        assert!(matches!(
            Container::from_bytes(&damaged, "x"),
            Err(FileError::Checksum { .. })
        ));
        assert!(Container::from_bytes(&bytes[..bytes.len() - 3], "x").is_err());
        let mut other_version = bytes.clone();
        other_version[4] = 9;
        assert!(matches!(
            Container::from_bytes(&other_version, "x"),
            Err(FileError::Version { found: 9, .. })
        ));
    }

    #[test]
    fn reader_refuses_absurd_lengths() {
        let mut w = ByteWriter::new();
        w.u64(u64::MAX);
        let bytes = w.into_bytes();
        let mut r = ByteReader::new(&bytes, "T");
        assert!(r.f64s().is_err());
    }
}
