//! Mixture weights from `sendump`: for every senone and stream, a weight per Gaussian of its
//! base phone's codebook, stored as 8-bit negated logarithms.

use super::ModelFileError;
use std::borrow::Cow;

/// ln of Sphinx's log base (1.0001) times 2^10: one quantisation step of `sendump`, in nats.
pub const SENDUMP_STEP_NATS: f32 = 0.102_394_88;

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    file: &'a str,
}

impl Cursor<'_> {
    fn i32(&mut self, what: &str) -> Result<i32, ModelFileError> {
        let s = self.b.get(self.pos..self.pos + 4).ok_or_else(|| {
            ModelFileError::new(
                self.file,
                format!("truncated at byte {} ({what})", self.pos),
            )
        })?;
        self.pos += 4;
        Ok(i32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn string(&mut self, n: usize, what: &str, terminated: bool) -> Result<String, ModelFileError> {
        let s = self.b.get(self.pos..self.pos + n).ok_or_else(|| {
            ModelFileError::new(
                self.file,
                format!("truncated at byte {} ({what})", self.pos),
            )
        })?;
        self.pos += n;
        if terminated && s.last() != Some(&0) {
            return Err(ModelFileError::new(
                self.file,
                format!("{what} at byte {} is not NUL-terminated", self.pos - n),
            ));
        }
        let s = s.strip_suffix(&[0]).unwrap_or(s);
        Ok(String::from_utf8_lossy(s).into_owned())
    }
}

/// Mixture weights as stored: for each stream and density, one byte per senone, the
/// negated ln weight in steps of [`SENDUMP_STEP_NATS`]. Kept in that order: a frame's
/// senone scores read, for each codebook, the rows of its few best densities only, and a
/// base phone's senones sit side by side in each row, so those reads stay in cache. The
/// shipped model's weights are not copied: they are read where the program holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct MixtureWeights {
    /// The `sendump` file's bytes.
    file: Cow<'static, [u8]>,
    /// Where the weights, `[stream][density][senone]`, start in it.
    start: usize,
    /// The weight each stored byte stands for.
    linear: [f32; 256],
    n_stream: usize,
    n_density: usize,
    n_sen: usize,
}

impl MixtureWeights {
    fn new(
        file: Cow<'static, [u8]>,
        start: usize,
        n_stream: usize,
        n_density: usize,
        n_sen: usize,
    ) -> MixtureWeights {
        MixtureWeights {
            file,
            start,
            linear: std::array::from_fn(|b| (-(b as f32) * SENDUMP_STEP_NATS).exp()),
            n_stream,
            n_density,
            n_sen,
        }
    }

    /// ln weight of density `g` of stream `stream` in senone `sen`.
    #[inline]
    pub fn ln(&self, sen: usize, stream: usize, g: usize) -> f32 {
        -(self.byte(sen, stream, g) as f32) * SENDUMP_STEP_NATS
    }

    /// The stored byte of density `g` of stream `stream` in senone `sen`.
    #[inline]
    pub fn byte(&self, sen: usize, stream: usize, g: usize) -> u8 {
        self.density_row(stream, g)[sen]
    }

    /// The stored bytes of stream `stream`'s density `g`, one a senone.
    #[inline]
    pub fn density_row(&self, stream: usize, g: usize) -> &[u8] {
        let at = (stream * self.n_density + g) * self.n_sen;
        &self.stored_bytes()[at..at + self.n_sen]
    }

    /// The weight (not its logarithm) a stored byte stands for.
    #[inline]
    pub fn linear(&self, b: u8) -> f32 {
        self.linear[b as usize]
    }

    /// The weights in the order `sendump` stores them (`[stream][density][senone]`).
    #[inline]
    pub fn stored_bytes(&self) -> &[u8] {
        &self.file[self.start..]
    }
}

/// Reads `sendump`.
pub fn read_sendump(
    contents: Cow<'static, [u8]>,
    file: &str,
    n_stream: usize,
    n_density: usize,
    n_sen: usize,
) -> Result<MixtureWeights, ModelFileError> {
    let err = |m: String| ModelFileError::new(file, m);
    let bytes: &[u8] = &contents;
    let mut c = Cursor {
        b: bytes,
        pos: 0,
        file,
    };
    let title_len = c.i32("title length")?;
    if !(1..1000).contains(&title_len) {
        return Err(err(format!(
            "title length {title_len} is out of range: not a little-endian sendump file"
        )));
    }
    c.string(title_len as usize, "title", true)?;
    let mut clusters = 0usize;
    let mut bits = 8usize;
    let mut header_streams = n_stream;
    let mut header_density = n_density;
    let mut header_sen = n_sen;
    let mut strings = 0;
    loop {
        let n = c.i32("header string length")?;
        if n == 0 {
            break;
        }
        if !(1..1000).contains(&n) {
            return Err(err(format!(
                "header string length {n} at byte {}",
                c.pos - 4
            )));
        }
        strings += 1;
        if strings > 1000 {
            return Err(err("more than 1000 header strings".into()));
        }
        // Sphinx only requires the first two to be NUL-terminated.
        let s = c.string(n as usize, "header string", strings == 1)?;
        let mut parts = s.split_whitespace();
        let (name, value) = (parts.next().unwrap_or(""), parts.next());
        let value = value.and_then(|v| v.parse::<usize>().ok());
        match (name, value) {
            ("feature_count", Some(v)) => header_streams = v,
            ("mixture_count", Some(v)) => header_density = v,
            ("model_count", Some(v)) => header_sen = v,
            ("cluster_count", Some(v)) => clusters = v,
            ("cluster_bits", Some(v)) => bits = v,
            _ => {}
        }
    }
    if clusters != 0 || bits != 8 {
        return Err(err(format!(
            "clustered or {bits}-bit mixture weights (cluster_count {clusters}) are not supported"
        )));
    }
    let rows = c.i32("row count")?;
    let cols = c.i32("column count")?;
    if header_streams != n_stream
        || header_density != n_density
        || header_sen != n_sen
        || rows as usize != n_density
        || cols as usize != n_sen
    {
        return Err(err(format!(
            "holds {header_streams} streams × {rows} densities × {cols} senones, the model has {n_stream} × {n_density} × {n_sen}"
        )));
    }
    // Scoring addresses the weights with 32-bit offsets.
    let Some(n) = n_stream
        .checked_mul(n_density)
        .and_then(|v| v.checked_mul(n_sen))
        .filter(|&n| n <= u32::MAX as usize)
    else {
        return Err(err(format!(
            "{n_stream} × {n_density} × {n_sen} weights: more than 4 GiB is not supported"
        )));
    };
    if bytes.len() < c.pos + n {
        return Err(err(format!(
            "truncated: {n} weights expected after byte {}",
            c.pos
        )));
    }
    if c.pos + n != bytes.len() {
        return Err(err(format!(
            "{} unexpected bytes after the weights",
            bytes.len() - c.pos - n
        )));
    }
    let start = c.pos;
    Ok(MixtureWeights::new(
        contents, start, n_stream, n_density, n_sen,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_read_back_as_stored() {
        let (n_stream, n_density, n_sen) = (3, 5, 7);
        let q: Vec<u8> = (0..n_stream * n_density * n_sen)
            .map(|i| (i * 37 % 251) as u8)
            .collect();
        let mut file = vec![9u8; 3];
        file.extend_from_slice(&q);
        let w = MixtureWeights::new(Cow::Owned(file), 3, n_stream, n_density, n_sen);
        assert_eq!(w.stored_bytes(), &q[..]);
        for s in 0..n_stream {
            for g in 0..n_density {
                for sen in 0..n_sen {
                    let b = q[(s * n_density + g) * n_sen + sen];
                    assert_eq!(w.byte(sen, s, g), b);
                    assert_eq!(w.density_row(s, g)[sen], b);
                    assert_eq!(w.ln(sen, s, g), -(b as f32) * SENDUMP_STEP_NATS);
                    assert!((w.linear(b) - w.ln(sen, s, g).exp()).abs() < 1e-6);
                }
            }
        }
    }
}
