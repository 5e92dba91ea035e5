//! MSB-first bit writer and reader for the paper's fixed-word-length codec and raw fields.

/// Appends bits, most significant first, into whole bytes (the last byte zero-padded).
#[derive(Debug, Default, Clone)]
pub(crate) struct BitWriter {
    bytes: Vec<u8>,
    /// Pending bits, right-aligned; fewer than 8 between calls.
    acc: u64,
    acc_bits: u32,
}

impl BitWriter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes the low `n` bits of `value` (n ≤ 64), most significant first.
    pub fn write(&mut self, value: u64, n: u32) {
        if n > 32 {
            self.write(value >> 32, n - 32);
            self.write(value & 0xFFFF_FFFF, 32);
            return;
        }
        if n == 0 {
            return;
        }
        let v = value & ((1u64 << n) - 1);
        self.acc = (self.acc << n) | v;
        self.acc_bits += n;
        while self.acc_bits >= 8 {
            self.acc_bits -= 8;
            self.bytes.push((self.acc >> self.acc_bits) as u8);
        }
        self.acc &= (1u64 << self.acc_bits) - 1;
    }

    #[cfg(test)]
    pub(crate) fn write_bit(&mut self, bit: bool) {
        self.write(bit as u64, 1);
    }

    /// Number of bits written so far.
    #[cfg(test)]
    pub(crate) fn bit_len(&self) -> u64 {
        self.bytes.len() as u64 * 8 + self.acc_bits as u64
    }

    pub fn into_bytes(mut self) -> Vec<u8> {
        if self.acc_bits > 0 {
            self.bytes.push((self.acc << (8 - self.acc_bits)) as u8);
        }
        self.bytes
    }
}

/// Reading past the end of the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct OutOfBits {
    /// Bit offset of the read that failed.
    pub bit_offset: u64,
}

/// Reads bits, most significant first, from a byte slice.
#[derive(Debug, Clone)]
pub(crate) struct BitReader<'a> {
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

    pub(crate) fn read_bit(&mut self) -> Result<bool, OutOfBits> {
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
