//! MSB-first bit writer and reader for the paper's fixed-word-length codec and raw fields.

/// Appends bits, most significant first, into whole bytes (the last byte zero-padded).
#[derive(Debug, Default, Clone)]
pub struct BitWriter {
    bytes: Vec<u8>,
    n_bits: u64,
}

impl BitWriter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes the low `n` bits of `value` (n ≤ 64), most significant first.
    pub fn write(&mut self, value: u64, n: u32) {
        for i in (0..n).rev() {
            self.write_bit((value >> i) & 1 == 1);
        }
    }

    pub fn write_bit(&mut self, bit: bool) {
        let byte = (self.n_bits / 8) as usize;
        if byte == self.bytes.len() {
            self.bytes.push(0);
        }
        if bit {
            self.bytes[byte] |= 0x80 >> (self.n_bits % 8);
        }
        self.n_bits += 1;
    }

    /// Number of bits written so far.
    pub fn bit_len(&self) -> u64 {
        self.n_bits
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// Reading past the end of the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutOfBits {
    /// Bit offset of the read that failed.
    pub bit_offset: u64,
}

/// Reads bits, most significant first, from a byte slice.
#[derive(Debug, Clone)]
pub struct BitReader<'a> {
    bytes: &'a [u8],
    pos: u64,
}

impl<'a> BitReader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        BitReader { bytes, pos: 0 }
    }

    /// Current bit offset.
    pub fn position(&self) -> u64 {
        self.pos
    }

    pub fn read_bit(&mut self) -> Result<bool, OutOfBits> {
        let byte = (self.pos / 8) as usize;
        let b = *self.bytes.get(byte).ok_or(OutOfBits {
            bit_offset: self.pos,
        })?;
        let bit = (b >> (7 - self.pos % 8)) & 1 == 1;
        self.pos += 1;
        Ok(bit)
    }

    /// Reads `n` bits (n ≤ 64) as an unsigned integer.
    pub fn read(&mut self, n: u32) -> Result<u64, OutOfBits> {
        let mut v = 0u64;
        for _ in 0..n {
            v = (v << 1) | self.read_bit()? as u64;
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_fields_read_back_in_order() {
        let mut w = BitWriter::new();
        w.write(0b101, 3);
        w.write_bit(true);
        w.write(0xABCD, 16);
        w.write(u64::MAX, 64);
        assert_eq!(w.bit_len(), 84);
        let bytes = w.into_bytes();
        assert_eq!(bytes.len(), 11);
        let mut r = BitReader::new(&bytes);
        assert_eq!(r.read(3).unwrap(), 0b101);
        assert!(r.read_bit().unwrap());
        assert_eq!(r.read(16).unwrap(), 0xABCD);
        assert_eq!(r.read(64).unwrap(), u64::MAX);
        assert_eq!(r.position(), 84);
    }

    #[test]
    fn reading_past_the_end_names_the_bit_offset() {
        let mut r = BitReader::new(&[0xFF]);
        assert_eq!(r.read(8).unwrap(), 0xFF);
        assert_eq!(r.read_bit(), Err(OutOfBits { bit_offset: 8 }));
    }
}
