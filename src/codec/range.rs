//! Adaptive binary range coder (the LZMA construction: 11-bit probabilities, carry
//! propagation through a cached byte) with count-based adaptation: a probability moves by
//! 1/4 of the way at first and ever more slowly, down to 1/64 after 30 bits
//! (`ADAPT_SHIFT_BY_COUNT`). On top of it, the binarisations the codec uses: signed integers as
//! a zero flag (two contexts), a sign and an Exp-Golomb magnitude whose prefix bits are
//! adaptive (one model per prefix position, up to 18), the top two suffix bits adaptive as a
//! binary tree per prefix length, and the remaining suffix bits sent raw.
//!
//! The encoder and the bit counter share one `BinSink` trait so the rate search can measure
//! a setting by running the real encoder.

const PROB_BITS: u32 = 11;
const PROB_ONE: u16 = 1 << PROB_BITS;
const ADAPT_SHIFT_MAX: u32 = 6;
const TOP: u32 = 1 << 24;

/// The most binary decisions a payload byte can hold, with room to spare. No probability gets
/// closer to certainty than 1985/2048 (the adaptation stops moving it there: the step of
/// `Prob::update` at shift 6 rounds to 0), so every decision narrows the range by at least
/// −log2(1985/2048) ≈ 0.045 bit and a raw bit by 1; a byte is read for every 8 bits of
/// narrowing, and a decoder that needs a byte past its payload fails `check`. 0.04 bit a
/// decision gives 200 a byte.
const MAX_DECISIONS_PER_BYTE: u64 = 200;

/// The most binary decisions a payload of `len` bytes can decode before it runs out (a bound
/// for refusing header counts that the payload cannot justify, before allocating for them).
pub(crate) fn max_decisions(len: usize) -> u64 {
    (len as u64 + 2) * MAX_DECISIONS_PER_BYTE
}

/// Largest Exp-Golomb prefix a valid stream uses (magnitudes below 2^40).
pub(crate) const MAX_PREFIX: u32 = 40;
const N_PREFIX_CTX: usize = 18;

/// An adaptive probability that the next bit is 0, in units of 2^-11. It adapts fast at
/// first (step 1/4) and slower as it sees more bits (down to 1/64), approximating a count-based
/// estimate early and a sliding window later, so short tracks pay little for learning.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prob(u16, u8);

impl Default for Prob {
    fn default() -> Self {
        Prob(PROB_ONE / 2, 0)
    }
}

impl Prob {
    fn update(&mut self, bit: bool) {
        let shift = ADAPT_SHIFT_BY_COUNT[self.1 as usize];
        if (self.1 as usize) < ADAPT_SHIFT_BY_COUNT.len() - 1 {
            self.1 += 1;
        }
        if bit {
            self.0 -= self.0 >> shift;
        } else {
            self.0 += (PROB_ONE - self.0) >> shift;
        }
    }
}

/// Adaptation shift after 0, 1, 2, … observations (the last entry holds from then on).
const ADAPT_SHIFT_BY_COUNT: [u32; 64] = {
    let mut t = [ADAPT_SHIFT_MAX; 64];
    let mut i = 0;
    while i < 64 {
        // 2 for the first 2 bits, 3 up to 6, 4 up to 14, 5 up to 30, then 6.
        let s = match i {
            0..=1 => 2,
            2..=5 => 3,
            6..=13 => 4,
            14..=29 => 5,
            _ => ADAPT_SHIFT_MAX,
        };
        t[i] = s;
        i += 1;
    }
    t
};

/// Where coded binary decisions go.
pub(crate) trait BinSink {
    fn bit(&mut self, p: &mut Prob, bit: bool);
    /// `n` equiprobable bits of `value`, most significant first.
    fn direct(&mut self, value: u64, n: u32);
}

/// Range encoder writing bytes.
#[derive(Debug)]
pub(crate) struct RangeEncoder {
    low: u64,
    range: u32,
    cache: u8,
    cache_size: u64,
    out: Vec<u8>,
}

impl Default for RangeEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl RangeEncoder {
    pub fn new() -> Self {
        RangeEncoder {
            low: 0,
            range: u32::MAX,
            cache: 0,
            cache_size: 1,
            out: Vec::new(),
        }
    }

    fn shift_low(&mut self) {
        if (self.low as u32) < 0xFF00_0000 || (self.low >> 32) != 0 {
            let carry = (self.low >> 32) as u8;
            let mut temp = self.cache;
            loop {
                self.out.push(temp.wrapping_add(carry));
                temp = 0xFF;
                self.cache_size -= 1;
                if self.cache_size == 0 {
                    break;
                }
            }
            self.cache = ((self.low >> 24) & 0xFF) as u8;
        }
        self.cache_size += 1;
        self.low = (self.low & 0x00FF_FFFF) << 8;
    }

    fn normalise(&mut self) {
        while self.range < TOP {
            self.range <<= 8;
            self.shift_low();
        }
    }

    /// Flushes the coder state and returns the bytes.
    pub fn finish(mut self) -> Vec<u8> {
        for _ in 0..5 {
            self.shift_low();
        }
        self.out
    }
}

impl BinSink for RangeEncoder {
    fn bit(&mut self, p: &mut Prob, bit: bool) {
        let bound = (self.range >> PROB_BITS) * p.0 as u32;
        if bit {
            self.low += bound as u64;
            self.range -= bound;
        } else {
            self.range = bound;
        }
        p.update(bit);
        self.normalise();
    }

    fn direct(&mut self, value: u64, n: u32) {
        for i in (0..n).rev() {
            self.range >>= 1;
            if (value >> i) & 1 == 1 {
                self.low += self.range as u64;
            }
            self.normalise();
        }
    }
}

/// The data ran out or does not start like a range-coded payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RangeError {
    /// The first byte of a payload is always 0.
    BadStart,
    /// The decoder needed bytes beyond the payload (byte offset of the first missing one).
    Exhausted { byte_offset: usize },
    /// An Exp-Golomb prefix longer than any valid stream writes.
    PrefixTooLong,
}

impl std::fmt::Display for RangeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RangeError::BadStart => f.write_str("the payload does not start with the coder's zero byte"),
            RangeError::Exhausted { byte_offset } => write!(
                f,
                "the coded data ends at payload byte {byte_offset} before the frames do (truncated or damaged)"
            ),
            RangeError::PrefixTooLong => {
                f.write_str("an integer code longer than any valid stream writes (40 bits)")
            }
        }
    }
}

/// Range decoder over a byte slice.
#[derive(Debug)]
pub(crate) struct RangeDecoder<'a> {
    data: &'a [u8],
    pos: usize,
    code: u32,
    range: u32,
    overrun: bool,
}

impl<'a> RangeDecoder<'a> {
    pub fn new(data: &'a [u8]) -> Result<Self, RangeError> {
        if data.len() < 5 {
            return Err(RangeError::Exhausted {
                byte_offset: data.len(),
            });
        }
        if data[0] != 0 {
            return Err(RangeError::BadStart);
        }
        let code = u32::from_be_bytes([data[1], data[2], data[3], data[4]]);
        Ok(RangeDecoder {
            data,
            pos: 5,
            code,
            range: u32::MAX,
            overrun: false,
        })
    }

    fn next_byte(&mut self) -> u8 {
        match self.data.get(self.pos) {
            Some(&b) => {
                self.pos += 1;
                b
            }
            None => {
                self.overrun = true;
                0
            }
        }
    }

    fn normalise(&mut self) {
        while self.range < TOP {
            self.range <<= 8;
            self.code = (self.code << 8) | self.next_byte() as u32;
        }
    }

    /// Fails if any decision so far needed bytes past the payload.
    pub fn check(&self) -> Result<(), RangeError> {
        if self.overrun {
            Err(RangeError::Exhausted {
                byte_offset: self.data.len(),
            })
        } else {
            Ok(())
        }
    }

    pub fn bit(&mut self, p: &mut Prob) -> bool {
        let bound = (self.range >> PROB_BITS).wrapping_mul(p.0 as u32);
        let bit = if self.code < bound {
            self.range = bound;
            false
        } else {
            self.code = self.code.wrapping_sub(bound);
            self.range = self.range.wrapping_sub(bound);
            true
        };
        p.update(bit);
        self.normalise();
        bit
    }

    pub(crate) fn direct(&mut self, n: u32) -> u64 {
        let mut v = 0u64;
        for _ in 0..n {
            self.range >>= 1;
            let bit = self.code >= self.range;
            if bit {
                self.code = self.code.wrapping_sub(self.range);
            }
            v = (v << 1) | bit as u64;
            self.normalise();
        }
        v
    }
}

/// Counts the ideal code length of decisions without producing bytes (for rate searches).
#[derive(Debug, Default)]
pub(crate) struct BitCounter {
    /// Accumulated cost in 1/65536 bit.
    cost: u64,
}

impl BitCounter {
    pub fn bits(&self) -> f64 {
        self.cost as f64 / 65536.0
    }
}

/// −log2(i / 2048) in 1/65536 bit, for every probability the models can hold.
fn cost_table() -> &'static [u32; PROB_ONE as usize + 1] {
    static TABLE: std::sync::OnceLock<[u32; PROB_ONE as usize + 1]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0u32; PROB_ONE as usize + 1];
        for (i, v) in t.iter_mut().enumerate().skip(1) {
            *v = (-(i as f64 / PROB_ONE as f64).log2() * 65536.0) as u32;
        }
        t[0] = 32 * 65536;
        t
    })
}

impl BinSink for BitCounter {
    fn bit(&mut self, p: &mut Prob, bit: bool) {
        let table = cost_table();
        let p0 = p.0 as usize;
        self.cost += table[if bit { PROB_ONE as usize - p0 } else { p0 }] as u64;
        p.update(bit);
    }

    fn direct(&mut self, _value: u64, n: u32) {
        self.cost += n as u64 * 65536;
    }
}

/// Adaptive model for signed integers. `ctx` (usually the previous value's magnitude) picks
/// the zero-flag and magnitude-prefix contexts: 0, or any larger value as 1.
#[derive(Clone, Debug, Default)]
pub(crate) struct IntModel {
    zero: [Prob; 3],
    sign: Prob,
    prefix: [[Prob; N_PREFIX_CTX]; 3],
    /// The top two suffix bits of each prefix length, as a binary tree.
    suffix: [[Prob; 3]; N_PREFIX_CTX],
}

impl IntModel {
    /// Codes `v` (|v| < 2^40).
    pub fn put<S: BinSink>(&mut self, s: &mut S, v: i64, ctx: usize) {
        let ctx = ctx.min(1);
        s.bit(&mut self.zero[ctx], v != 0);
        if v == 0 {
            return;
        }
        s.bit(&mut self.sign, v < 0);
        put_prefixed(&mut self.prefix[ctx], &mut self.suffix, s, v.unsigned_abs());
    }

    /// Codes an unsigned `m ≥ 1`, m < 2^40.
    pub(crate) fn put_magnitude<S: BinSink>(&mut self, s: &mut S, m: u64) {
        put_prefixed(&mut self.prefix[0], &mut self.suffix, s, m);
    }

    /// Cost of coding `v` now, in 1/65536 bit, without adapting.
    pub fn cost(&self, v: i64, ctx: usize) -> u64 {
        let ctx = ctx.min(1);
        let table = cost_table();
        let c = |p: &Prob, bit: bool| {
            table[if bit {
                PROB_ONE as usize - p.0 as usize
            } else {
                p.0 as usize
            }] as u64
        };
        let mut total = c(&self.zero[ctx], v != 0);
        if v == 0 {
            return total;
        }
        total += c(&self.sign, v < 0);
        let m = v.unsigned_abs();
        let n = 63 - m.leading_zeros();
        let pre = &self.prefix[ctx];
        for i in 0..n {
            total += c(&pre[(i as usize).min(N_PREFIX_CTX - 1)], true);
        }
        total += c(&pre[(n as usize).min(N_PREFIX_CTX - 1)], false);
        let suf = &self.suffix[(n as usize).min(N_PREFIX_CTX - 1)];
        let rest = m - (1u64 << n);
        let mut raw = n;
        if n >= 1 {
            let b0 = (rest >> (n - 1)) & 1 == 1;
            total += c(&suf[0], b0);
            raw -= 1;
            if n >= 2 {
                total += c(&suf[1 + b0 as usize], (rest >> (n - 2)) & 1 == 1);
                raw -= 1;
            }
        }
        total + raw as u64 * 65536
    }

    pub fn get(&mut self, d: &mut RangeDecoder, ctx: usize) -> Result<i64, RangeError> {
        let ctx = ctx.min(1);
        if !d.bit(&mut self.zero[ctx]) {
            return Ok(0);
        }
        let neg = d.bit(&mut self.sign);
        let m = get_prefixed(&mut self.prefix[ctx], &mut self.suffix, d)? as i64;
        Ok(if neg { -m } else { m })
    }

    pub(crate) fn get_magnitude(&mut self, d: &mut RangeDecoder) -> Result<u64, RangeError> {
        get_prefixed(&mut self.prefix[0], &mut self.suffix, d)
    }
}

fn put_prefixed<S: BinSink>(
    pre: &mut [Prob; N_PREFIX_CTX],
    suffix: &mut [[Prob; 3]; N_PREFIX_CTX],
    s: &mut S,
    m: u64,
) {
    let n = 63 - m.leading_zeros();
    for i in 0..n {
        s.bit(&mut pre[(i as usize).min(N_PREFIX_CTX - 1)], true);
    }
    let nc = (n as usize).min(N_PREFIX_CTX - 1);
    s.bit(&mut pre[nc], false);
    let rest = m - (1u64 << n);
    let suf = &mut suffix[nc];
    let mut raw = n;
    if n >= 1 {
        let b0 = (rest >> (n - 1)) & 1 == 1;
        s.bit(&mut suf[0], b0);
        raw -= 1;
        if n >= 2 {
            s.bit(&mut suf[1 + b0 as usize], (rest >> (n - 2)) & 1 == 1);
            raw -= 1;
        }
    }
    s.direct(rest & ((1u64 << raw) - 1), raw);
}

fn get_prefixed(
    pre: &mut [Prob; N_PREFIX_CTX],
    suffix: &mut [[Prob; 3]; N_PREFIX_CTX],
    d: &mut RangeDecoder,
) -> Result<u64, RangeError> {
    let mut n = 0u32;
    while d.bit(&mut pre[(n as usize).min(N_PREFIX_CTX - 1)]) {
        n += 1;
        if n >= MAX_PREFIX {
            return Err(RangeError::PrefixTooLong);
        }
    }
    let suf = &mut suffix[(n as usize).min(N_PREFIX_CTX - 1)];
    let mut rest = 0u64;
    let mut raw = n;
    if n >= 1 {
        let b0 = d.bit(&mut suf[0]);
        rest = b0 as u64;
        raw -= 1;
        if n >= 2 {
            rest = (rest << 1) | d.bit(&mut suf[1 + b0 as usize]) as u64;
            raw -= 1;
        }
    }
    rest = (rest << raw) | d.direct(raw);
    Ok((1u64 << n) + rest)
}

/// Largest integer magnitude the integer models carry.
pub(crate) const MAX_MAGNITUDE: i64 = (1i64 << MAX_PREFIX) - 1;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn skewed_bits_and_integers_round_trip_and_compress() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let bits: Vec<bool> = (0..20_000).map(|_| rng.random_bool(0.05)).collect();
        let ints: Vec<i64> = (0..5_000)
            .map(|_| (rng.random_range(-300i64..300)) / rng.random_range(1i64..50))
            .chain([MAX_MAGNITUDE, -MAX_MAGNITUDE, 0])
            .collect();
        let mut enc = RangeEncoder::new();
        let mut p = Prob::default();
        let mut m = IntModel::default();
        for &b in &bits {
            enc.bit(&mut p, b);
        }
        for (i, &v) in ints.iter().enumerate() {
            m.put(&mut enc, v, i);
        }
        enc.direct(0x2A5, 10);
        let bytes = enc.finish();
        let mut d = RangeDecoder::new(&bytes).unwrap();
        let mut p = Prob::default();
        let mut m = IntModel::default();
        for &b in &bits {
            assert_eq!(d.bit(&mut p), b);
        }
        for (i, &v) in ints.iter().enumerate() {
            assert_eq!(m.get(&mut d, i).unwrap(), v);
        }
        assert_eq!(d.direct(10), 0x2A5);
        d.check().unwrap();
        // 20,000 bits at p = 0.05 hold about 5,700 bits of information.
        let mut enc = RangeEncoder::new();
        let mut p = Prob::default();
        for &b in &bits {
            enc.bit(&mut p, b);
        }
        let n = enc.finish().len();
        assert!(n * 8 < 6_500, "{n} bytes");
    }

    #[test]
    fn bit_counter_agrees_with_the_encoder_within_a_percent() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let ints: Vec<i64> = (0..20_000).map(|_| rng.random_range(-20i64..=20)).collect();
        let mut enc = RangeEncoder::new();
        let mut cnt = BitCounter::default();
        let (mut m1, mut m2) = (IntModel::default(), IntModel::default());
        for &v in &ints {
            m1.put(&mut enc, v, 0);
            m2.put(&mut cnt, v, 0);
        }
        let real = enc.finish().len() as f64 * 8.0;
        assert!(
            (real - cnt.bits()).abs() / real < 0.01,
            "{real} vs {}",
            cnt.bits()
        );
    }

    #[test]
    fn a_payload_not_starting_with_zero_is_refused() {
        assert_eq!(
            RangeDecoder::new(&[1, 0, 0, 0, 0]).unwrap_err(),
            RangeError::BadStart
        );
        assert!(matches!(
            RangeDecoder::new(&[0, 0]).unwrap_err(),
            RangeError::Exhausted { .. }
        ));
    }
}
