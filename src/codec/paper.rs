//! The paper's codec (§2, §4) and the 32-bit float reference.
//!
//! Each parameter is scaled to `x = c_k / sd_k · UNITS_PER_SD` and classed as inside
//! [−1, 1] or not; a one-bit token names the class and each class has its own word length:
//!
//! | variant | inside [−1, 1]                | outside                                      |
//! |---------|-------------------------------|----------------------------------------------|
//! | paper1  | 4 bits: 16 levels, step 0.125 | 10 bits: sign + 9 bits, one digit (step 0.1), \|x\| up to 52.15 |
//! | paper2  | 2 bits: ±0.25, ±0.75          | 4 bits: sign + 3 bits, the integers ±1 … ±8  |
//!
//! so a parameter costs 5 or 11 bits (paper1) and 3 or 5 bits (paper2), the paper's "4 to 10"
//! and "2 to 4" bits plus the token. The paper's averages (10.3 and 4.8 bits a parameter)
//! mean most of its parameters fell outside [−1, 1]; scaling by three per s.d. does the same
//! for Gaussian-like c (|z| > 1/3 for three quarters of values) while keeping paper1's
//! outside class wide enough (±17 s.d.) never to clip and paper2's integers at ±2.7 s.d.

use super::bits::{BitReader, BitWriter};
use super::{CodecError, Track};

/// Scaled units per standard deviation of a mode.
pub(crate) const UNITS_PER_SD: f64 = 3.0;

/// Which of the paper's two modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Mode one: one-digit accuracy, 4 or 10 bits a parameter plus a class bit.
    One,
    /// Mode two: a small fixed set of integers, 2 or 4 bits plus a class bit.
    Two,
}

impl Variant {
    fn words(self) -> (u32, u32) {
        match self {
            Variant::One => (4, 10),
            Variant::Two => (2, 4),
        }
    }
}

fn inside_value(v: Variant, i: u64) -> f64 {
    let (w, _) = v.words();
    let levels = (1u64 << w) as f64;
    -1.0 + (i as f64 + 0.5) * 2.0 / levels
}

fn outside_value(v: Variant, m: u64) -> f64 {
    match v {
        Variant::One => 1.05 + 0.1 * m as f64,
        Variant::Two => m as f64 + 1.0,
    }
}

/// Quantises one scaled value: (token, word).
fn quantise(v: Variant, x: f64) -> (bool, u64) {
    let (w_in, w_out) = v.words();
    if (-1.0..=1.0).contains(&x) {
        let levels = (1u64 << w_in) as f64;
        let i = ((x + 1.0) * levels / 2.0).floor().clamp(0.0, levels - 1.0) as u64;
        (false, i)
    } else {
        let max_m = (1u64 << (w_out - 1)) - 1;
        let m = match v {
            Variant::One => ((x.abs() - 1.0) / 0.1).floor(),
            Variant::Two => x.abs().round() - 1.0,
        }
        .clamp(0.0, max_m as f64) as u64;
        let sign = (x < 0.0) as u64;
        (true, (sign << (w_out - 1)) | m)
    }
}

fn dequantise(v: Variant, outside: bool, word: u64) -> f64 {
    let (_, w_out) = v.words();
    if outside {
        let neg = (word >> (w_out - 1)) & 1 == 1;
        let m = word & ((1u64 << (w_out - 1)) - 1);
        let a = outside_value(v, m);
        if neg {
            -a
        } else {
            a
        }
    } else {
        inside_value(v, word)
    }
}

/// Encodes a track; returns the payload and the values the decoder will output.
pub fn encode(track: &Track, mode_sd: &[f64], v: Variant, units: f64) -> (Vec<u8>, Vec<f64>) {
    let units = units as f32 as f64;
    let (w_in, w_out) = v.words();
    let unit: Vec<f64> = mode_sd.iter().map(|s| s / units).collect();
    let mut w = BitWriter::new();
    let mut rec = Vec::with_capacity(track.c.len());
    for (i, &c) in track.c.iter().enumerate() {
        let u = unit[i % track.t];
        // Word plus class token, written in one call.
        let (outside, word) = quantise(v, c / u);
        let n = if outside { w_out } else { w_in };
        w.write(((outside as u64) << n) | word, n + 1);
        rec.push(dequantise(v, outside, word) * u);
    }
    (w.into_bytes(), rec)
}

/// Decodes `n × t` parameters from a payload starting at stream byte `start`.
pub fn decode(
    payload: &[u8],
    n: usize,
    t: usize,
    mode_sd: &[f64],
    v: Variant,
    units: f64,
    start: usize,
) -> Result<Vec<f64>, CodecError> {
    let (w_in, w_out) = v.words();
    let unit: Vec<f64> = mode_sd.iter().map(|s| s / units).collect();
    // Every parameter costs at least 1 + w_in bits: refuse impossible frame counts early.
    let min_bits = (n * t) as u64 * (1 + w_in) as u64;
    if min_bits > payload.len() as u64 * 8 {
        return Err(CodecError::Payload {
            payload: "appearance",
            byte_offset: start,
            frame: 0,
            what: format!(
                "{} bytes cannot hold {n} frames of {t} parameters (at least {} bytes)",
                payload.len(),
                min_bits.div_ceil(8)
            ),
        });
    }
    let mut r = BitReader::new(payload);
    let mut out = Vec::with_capacity(n * t);
    for i in 0..n * t {
        let err = |e: super::bits::OutOfBits| CodecError::Payload {
            payload: "appearance",
            byte_offset: start,
            frame: i / t,
            what: format!("data ends at bit {} of the payload", e.bit_offset),
        };
        let outside = r.read_bit().map_err(err)?;
        let word = r.read(if outside { w_out } else { w_in }).map_err(err)?;
        out.push(dequantise(v, outside, word) * unit[i % t]);
    }
    let used = r.position().div_ceil(8) as usize;
    if used != payload.len() {
        return Err(CodecError::Payload {
            payload: "appearance",
            byte_offset: start,
            frame: n,
            what: format!(
                "{} bytes left over after the last frame",
                payload.len() - used
            ),
        });
    }
    Ok(out)
}

/// 32-bit floats, big-endian, frame after frame.
pub(crate) fn encode_float32(track: &Track) -> (Vec<u8>, Vec<f64>) {
    let mut out = Vec::with_capacity(track.c.len() * 4);
    let mut rec = Vec::with_capacity(track.c.len());
    for &c in &track.c {
        let f = c as f32;
        out.extend_from_slice(&f.to_be_bytes());
        rec.push(f as f64);
    }
    (out, rec)
}

pub(crate) fn decode_float32(
    payload: &[u8],
    n: usize,
    t: usize,
    start: usize,
) -> Result<Vec<f64>, CodecError> {
    if payload.len() != 4 * n * t {
        return Err(CodecError::Payload {
            payload: "appearance",
            byte_offset: start,
            frame: 0,
            what: format!(
                "{} bytes, expected 4 × {n} frames × {t} = {}",
                payload.len(),
                4 * n * t
            ),
        });
    }
    let out: Vec<f64> = payload
        .chunks_exact(4)
        .map(|b| f32::from_be_bytes(b.try_into().unwrap()) as f64)
        .collect();
    if let Some(i) = out.iter().position(|v| !v.is_finite()) {
        return Err(CodecError::Payload {
            payload: "appearance",
            byte_offset: start + 4 * i,
            frame: i / t,
            what: format!("parameter c{} is not finite", i % t + 1),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantised_values_stay_within_half_a_step_inside_their_range() {
        for v in [Variant::One, Variant::Two] {
            let max = if v == Variant::One { 52.1 } else { 8.0 };
            let half = if v == Variant::One { 0.0625 } else { 0.5 };
            let mut x = -max;
            while x <= max {
                let (o, w) = quantise(v, x);
                let y = dequantise(v, o, w);
                assert!((x - y).abs() <= half + 1e-9, "{v:?} {x} -> {y}");
                x += 0.013;
            }
        }
    }
}
