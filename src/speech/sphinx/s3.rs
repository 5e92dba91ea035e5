//! The Sphinx-3 binary parameter header (`s3` / `name value` lines / `endhdr` / byte-order
//! magic) shared by the means, variances and transition-matrix files, with a reader of the
//! 32-bit body that keeps Sphinx's running checksum.

use super::ModelFileError;

const BYTE_ORDER_MAGIC: u32 = 0x1122_3344;

/// A parsed header and a cursor over the body that follows it.
pub(crate) struct S3Reader<'a> {
    file: &'a str,
    body: &'a [u8],
    pos: usize,
    swap: bool,
    has_checksum: bool,
    checksum: u32,
}

/// Sphinx's running checksum of a file's 32-bit words: rotate left by 20, add the word.
#[inline]
fn checksum_step(sum: u32, word: u32) -> u32 {
    sum.rotate_left(20).wrapping_add(word)
}

impl<'a> S3Reader<'a> {
    /// Parses the header of `bytes` (the contents of `file`).
    pub fn new(bytes: &'a [u8], file: &'a str) -> Result<S3Reader<'a>, ModelFileError> {
        let bad = |what: String| ModelFileError::new(file, what);
        if !bytes.starts_with(b"s3\n") {
            return Err(bad(
                "not a Sphinx-3 parameter file (it should start with \"s3\")".into(),
            ));
        }
        let mut pos = 3;
        let mut args = Vec::new();
        loop {
            let rest = &bytes[pos..];
            let end = rest
                .iter()
                .position(|&b| b == b'\n')
                .ok_or_else(|| bad("header has no \"endhdr\" line".into()))?;
            let line = String::from_utf8_lossy(&rest[..end]).into_owned();
            pos += end + 1;
            let mut words = line.split_whitespace();
            match words.next() {
                Some("endhdr") => break,
                Some(w) if w.starts_with('#') => continue,
                Some(name) => {
                    let value = words.next().unwrap_or("").to_string();
                    args.push((name.to_string(), value));
                }
                None => return Err(bad(format!("empty header line at byte {pos}"))),
            }
            if args.len() > 256 {
                return Err(bad("header has more than 256 lines".into()));
            }
        }
        let magic = bytes
            .get(pos..pos + 4)
            .ok_or_else(|| bad("truncated after the header (no byte-order mark)".into()))?;
        let m = u32::from_le_bytes([magic[0], magic[1], magic[2], magic[3]]);
        let swap = if m == BYTE_ORDER_MAGIC {
            false
        } else if m.swap_bytes() == BYTE_ORDER_MAGIC {
            true
        } else {
            return Err(bad(format!("bad byte-order mark {m:08x}")));
        };
        let has_checksum = args.iter().any(|(n, _)| n == "chksum0");
        Ok(S3Reader {
            file,
            body: bytes,
            pos: pos + 4,
            swap,
            has_checksum,
            checksum: 0,
        })
    }

    fn word(&mut self, what: &str) -> Result<u32, ModelFileError> {
        let b = self.body.get(self.pos..self.pos + 4).ok_or_else(|| {
            ModelFileError::new(
                self.file,
                format!("truncated at byte {} ({what})", self.pos),
            )
        })?;
        self.pos += 4;
        let mut v = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        if self.swap {
            v = v.swap_bytes();
        }
        self.checksum = checksum_step(self.checksum, v);
        Ok(v)
    }

    /// The next 32-bit signed integer.
    pub fn i32(&mut self, what: &str) -> Result<i32, ModelFileError> {
        self.word(what).map(|v| v as i32)
    }

    /// The next 32-bit integer as a count, refusing negative values and values above `max`.
    pub fn count(&mut self, what: &str, max: usize) -> Result<usize, ModelFileError> {
        let v = self.i32(what)?;
        if v < 0 || v as usize > max {
            return Err(ModelFileError::new(
                self.file,
                format!("{what} is {v}, expected 0 to {max}"),
            ));
        }
        Ok(v as usize)
    }

    /// The next `n` 32-bit floats; the body must hold them.
    pub fn f32s(&mut self, n: usize, what: &str) -> Result<Vec<f32>, ModelFileError> {
        let left = (self.body.len() - self.pos) / 4;
        if n > left {
            return Err(ModelFileError::new(
                self.file,
                format!(
                    "truncated: {what} needs {n} values, the file holds {left} after byte {}",
                    self.pos
                ),
            ));
        }
        // The values first, in a loop the compiler vectorises, then the checksum over them
        // in a second loop of its own (the means and variances are 210,000 values each).
        let swap = self.swap;
        let (quads, _) = self.body[self.pos..self.pos + 4 * n].as_chunks::<4>();
        let words: Vec<u32> = quads
            .iter()
            .map(|&b| {
                let v = u32::from_le_bytes(b);
                if swap {
                    v.swap_bytes()
                } else {
                    v
                }
            })
            .collect();
        let sum = words
            .iter()
            .fold(self.checksum, |s, &w| checksum_step(s, w));
        let out: Vec<f32> = words.into_iter().map(f32::from_bits).collect();
        self.checksum = sum;
        self.pos += 4 * n;
        Ok(out)
    }

    /// Checks the trailing checksum (when the header announces one) and that nothing follows.
    pub fn finish(mut self) -> Result<(), ModelFileError> {
        if self.has_checksum {
            let expected = self.checksum;
            let b = self.body.get(self.pos..self.pos + 4).ok_or_else(|| {
                ModelFileError::new(self.file, "truncated: the checksum is missing")
            })?;
            let mut found = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            if self.swap {
                found = found.swap_bytes();
            }
            self.pos += 4;
            if found != expected {
                return Err(ModelFileError::new(
                    self.file,
                    format!("checksum mismatch (file {found:08x}, computed {expected:08x}): the file is damaged"),
                ));
            }
        }
        if self.pos != self.body.len() {
            return Err(ModelFileError::new(
                self.file,
                format!(
                    "{} unexpected bytes after the data",
                    self.body.len() - self.pos
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(body: &[u32], checksum: bool) -> Vec<u8> {
        let mut b = b"s3\nversion 1.0\n".to_vec();
        if checksum {
            b.extend_from_slice(b"chksum0 yes\n");
        }
        b.extend_from_slice(b"endhdr\n");
        b.extend_from_slice(&BYTE_ORDER_MAGIC.to_le_bytes());
        let mut sum = 0u32;
        for v in body {
            b.extend_from_slice(&v.to_le_bytes());
            sum = sum.rotate_right(12).wrapping_add(*v);
        }
        if checksum {
            b.extend_from_slice(&sum.to_le_bytes());
        }
        b
    }

    #[test]
    fn reads_values_and_checks_the_checksum() {
        let b = file(&[2, 1.5f32.to_bits(), 7], true);
        let mut r = S3Reader::new(&b, "x").unwrap();
        assert_eq!(r.count("n", 10).unwrap(), 2);
        assert_eq!(r.f32s(1, "v").unwrap(), vec![1.5]);
        assert_eq!(r.i32("k").unwrap(), 7);
        r.finish().unwrap();
    }

    #[test]
    fn a_big_endian_file_reads_the_same_values_and_checksum() {
        let values = [1.5f32, -2.25, 1e-30, 3.0e7, 0.1];
        let words: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        // The little-endian file with every word's bytes reversed: magic, values, checksum.
        let le = file(&words, true);
        let header = le.len() - 4 * (words.len() + 2);
        let mut be = le[..header].to_vec();
        for w in le[header..].chunks_exact(4) {
            be.extend(w.iter().rev());
        }
        for b in [&le, &be] {
            let mut r = S3Reader::new(b, "x").unwrap();
            assert_eq!(r.f32s(values.len(), "v").unwrap(), values.to_vec());
            r.finish().unwrap();
        }
    }

    #[test]
    fn a_flipped_bit_fails_the_checksum() {
        let mut b = file(&[2, 1.5f32.to_bits(), 7], true);
        let n = b.len();
        b[n - 6] ^= 1;
        let mut r = S3Reader::new(&b, "means").unwrap();
        r.count("n", 10).unwrap();
        r.f32s(2, "v").unwrap();
        let e = r.finish().unwrap_err().to_string();
        assert!(e.contains("means") && e.contains("checksum"), "{e}");
    }

    #[test]
    fn truncation_and_garbage_are_refused() {
        let b = file(&[5], false);
        let mut r = S3Reader::new(&b, "f").unwrap();
        r.count("n", 10).unwrap();
        let e = r.f32s(5, "data").unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        assert!(S3Reader::new(b"RIFF....", "f").is_err());
        assert!(S3Reader::new(b"s3\nversion 1\n", "f").is_err());
    }
}
