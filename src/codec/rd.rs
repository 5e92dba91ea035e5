//! The rate–distortion mode: one uniform step Δ for every mode that is sent (reverse
//! water-filling: with squared error in c as the distortion — the combined model's modes are
//! orthonormal-ish in image space — every mode gets distortion θ = Δ²/12, and a mode whose
//! variance sd_k² is below θ is not sent at all and decodes as its mean 0), closed-loop AR(2)
//! prediction along time per mode (coefficients fitted by least squares, sent in 12 bits), and an
//! adaptive range coder for the quantised prediction errors. `settings_for_rate` searches Δ
//! for a target rate by running the coder's bit counter.

use super::range::{BinSink, BitCounter, IntModel, RangeDecoder, RangeEncoder, MAX_MAGNITUDE};
use super::stream::{ByteSink, ByteSource};
use super::{CodecError, Track};

/// Fixed-point scale of the predictor coefficients as the coder uses them.
const Q12: f64 = 4096.0;
/// Version 2 streams send a mode's two coefficients in three bytes, 12 bits each: `a1`
/// (within ±1.98) in Q10 and `a2` (within ±0.98) in Q11, and the encoder fits them on that
/// grid, these multiples of Q12. On carphone `b` (32 modes, all sent) the stream's header and
/// checks went from 225 to 165 bytes, with the same face PSNR at 0.6, 1.8 and 3 kbit/s within
/// 0.02 dB; a byte each (Q6, 133 bytes) cost 0.09 dB at 0.6 kbit/s.
const A1_UNIT: i16 = 4;
/// See [`A1_UNIT`].
const A2_UNIT: i16 = 2;

/// Lagrange multipliers (in squared steps per bit) the rate search tries for the encoder-only
/// rate–distortion quantisation: each value takes the nearer level or the next one toward
/// zero, whichever costs less distortion + λ · bits under the coder's current probabilities.
/// 0 is plain rounding; (ln 2)/6 ≈ 0.116 is the high-rate optimum. Measured on the synthetic
/// tracks, any λ in 0–0.12 is within 0.1 dB of the best, so two candidates suffice.
pub(crate) const LAMBDAS: [f64; 2] = [0.03, 0.1];

/// The coded settings of an `rd` stream.
#[derive(Clone, Debug, PartialEq)]
pub struct RdSettings {
    /// Quantiser step in units of the largest mode s.d.
    pub step: f32,
    /// Per mode: `None` if not sent, else the predictor `(a1, a2)` in Q12; to be written (version
    /// 2) `a1` a multiple of [`A1_UNIT`] within ±2047 of them and `a2` of [`A2_UNIT`], as the
    /// encoder fits them (version 1 streams read any Q12 value).
    pub predictors: Vec<Option<(i16, i16)>>,
}

impl RdSettings {
    /// Writes the settings into the stream header (version [`super::stream::VERSION`]): the
    /// step, a bit mask of the modes sent (bit `k % 8` of byte `k / 8` for mode `k + 1`),
    /// then each sent mode's `a1`, `a2` packed in three bytes (12 bits each, little-endian,
    /// `a1` in the low bits).
    pub fn write(&self, s: &mut ByteSink) {
        s.f32(self.step);
        let mut mask = vec![0u8; self.predictors.len().div_ceil(8)];
        for (k, p) in self.predictors.iter().enumerate() {
            if p.is_some() {
                mask[k / 8] |= 1 << (k % 8);
            }
        }
        s.bytes.extend_from_slice(&mask);
        for (a1, a2) in self.predictors.iter().flatten() {
            assert!(
                a1 % A1_UNIT == 0 && a2 % A2_UNIT == 0,
                "rd predictors ({a1}, {a2}) are off the grid version 2 sends (a1 a multiple of {A1_UNIT}, a2 of {A2_UNIT}, in Q12)"
            );
            let packed = (a1 / A1_UNIT) as u32 & 0xfff | ((a2 / A2_UNIT) as u32 & 0xfff) << 12;
            s.bytes.extend_from_slice(&packed.to_le_bytes()[..3]);
        }
    }

    /// Reads the settings of a stream of format `version` for `t` modes.
    pub(crate) fn read(
        r: &mut ByteSource,
        t: usize,
        version: u16,
    ) -> Result<RdSettings, CodecError> {
        let step = r.f32("rd step")?;
        if !(step.is_finite() && step > 0.0) {
            return Err(r.bad(4, format!("rd step {step} (expected positive and finite)")));
        }
        let mut predictors = Vec::with_capacity(t);
        if version == 1 {
            for k in 0..t {
                match r.u8("rd mode flag")? {
                    0 => predictors.push(None),
                    1 => {
                        let a1 = r.i16("rd predictor a1")?;
                        let a2 = r.i16("rd predictor a2")?;
                        predictors.push(Some((a1, a2)));
                    }
                    f => return Err(r.bad(1, format!("mode {} flag {f} (expected 0 or 1)", k + 1))),
                }
            }
            return Ok(RdSettings { step, predictors });
        }
        let mask = r.take(t.div_ceil(8), "rd mode mask")?.to_vec();
        if !t.is_multiple_of(8) && mask[t / 8] >> (t % 8) != 0 {
            return Err(r.bad(1, format!("rd mode mask sends modes past the model's {t}")));
        }
        for k in 0..t {
            if mask[k / 8] & (1 << (k % 8)) == 0 {
                predictors.push(None);
                continue;
            }
            let b = r.take(3, "rd predictors a1, a2")?;
            let packed = u32::from_le_bytes([b[0], b[1], b[2], 0]);
            // Each 12-bit field sign-extended.
            let field = |shift: u32| ((packed >> shift << 20) as i32 >> 20) as i16;
            let (a1, a2) = (field(0) * A1_UNIT, field(12) * A2_UNIT);
            predictors.push(Some((a1, a2)));
        }
        Ok(RdSettings { step, predictors })
    }
}

/// Least-squares AR(2) coefficients of column `k`, kept stable, on the grid version 2
/// sends ([`A1_UNIT`], [`A2_UNIT`]), in Q12.
fn fit_ar2(track: &Track, k: usize) -> (i16, i16) {
    let (n, t) = (track.n, track.t);
    let x = |i: usize| track.c[i * t + k];
    let (mut r11, mut r12, mut r22, mut r01, mut r02) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 2..n {
        let (x0, x1, x2) = (x(i), x(i - 1), x(i - 2));
        r11 += x1 * x1;
        r12 += x1 * x2;
        r22 += x2 * x2;
        r01 += x0 * x1;
        r02 += x0 * x2;
    }
    let det = r11 * r22 - r12 * r12;
    let (a1, a2) = if det > 1e-12 * (r11 * r22).max(1e-300) {
        ((r01 * r22 - r02 * r12) / det, (r02 * r11 - r01 * r12) / det)
    } else if r11 > 0.0 {
        (r01 / r11, 0.0)
    } else {
        (0.0, 0.0)
    };
    let a2 = a2.clamp(-0.98, 0.98);
    let a1 = a1.clamp(-1.98, 1.98);
    let on = |a: f64, unit: i16| (a * Q12 / unit as f64).round() as i16 * unit;
    (on(a1, A1_UNIT), on(a2, A2_UNIT))
}

/// Settings for step `step`: modes with sd² ≤ Δ²/12 are dropped.
pub(crate) fn settings_for_step(track: &Track, mode_sd: &[f64], step: f64) -> RdSettings {
    let fits: Vec<(i16, i16)> = (0..track.t).map(|k| fit_ar2(track, k)).collect();
    settings_with(&fits, mode_sd, step)
}

fn settings_with(fits: &[(i16, i16)], mode_sd: &[f64], step: f64) -> RdSettings {
    let step = step as f32;
    let theta = (step as f64).powi(2) / 12.0;
    RdSettings {
        step,
        predictors: fits
            .iter()
            .zip(mode_sd)
            .map(|(&f, sd)| (sd * sd > theta).then_some(f))
            .collect(),
    }
}

/// The closed-loop quantiser shared by encoder, bit counter and (mirrored) decoder.
fn code<S: BinSink>(track: &Track, s: &RdSettings, lambda: f64, sink: &mut S) -> Vec<f64> {
    let (n, t) = (track.n, track.t);
    let step = s.step as f64;
    let coeffs: Vec<Option<(f64, f64)>> = s
        .predictors
        .iter()
        .map(|p| p.map(|(a, b)| (a as f64 / Q12, b as f64 / Q12)))
        .collect();
    let mut models = vec![IntModel::default(); t];
    let mut last_q = vec![0i64; t];
    let mut rec = vec![0.0; n * t];
    for i in 0..n {
        for k in 0..t {
            let Some((a1, a2)) = coeffs[k] else { continue };
            let r1 = if i >= 1 { rec[(i - 1) * t + k] } else { 0.0 };
            let r2 = if i >= 2 { rec[(i - 2) * t + k] } else { 0.0 };
            let pred = a1 * r1 + a2 * r2;
            let e = (track.c[i * t + k] - pred) / step;
            let e = e.clamp(-(MAX_MAGNITUDE as f64), MAX_MAGNITUDE as f64);
            let ctx = last_q[k].unsigned_abs() as usize;
            let mut q = e.round() as i64;
            if lambda > 0.0 && q != 0 {
                let q1 = q - q.signum();
                let j = |q: i64| {
                    let d = e - q as f64;
                    d * d + lambda * models[k].cost(q, ctx) as f64 / 65536.0
                };
                if j(q1) < j(q) {
                    q = q1;
                }
            }
            models[k].put(sink, q, ctx);
            last_q[k] = q;
            rec[i * t + k] = pred + q as f64 * step;
        }
    }
    rec
}

/// Encodes a track; returns the payload and the values the decoder will output.
pub fn encode(track: &Track, s: &RdSettings, lambda: f64) -> (Vec<u8>, Vec<f64>) {
    let mut enc = RangeEncoder::new();
    let rec = code(track, s, lambda, &mut enc);
    (enc.finish(), rec)
}

/// Estimated payload bits for settings `s` (within about 1 % of the real coder) and the
/// reconstruction.
pub(crate) fn count_bits(track: &Track, s: &RdSettings, lambda: f64) -> (f64, Vec<f64>) {
    let mut c = BitCounter::default();
    let rec = code(track, s, lambda, &mut c);
    (c.bits() + 40.0, rec)
}

fn squared_error(track: &Track, rec: &[f64]) -> f64 {
    track
        .c
        .iter()
        .zip(rec)
        .map(|(a, b)| (a - b) * (a - b))
        .sum()
}

/// Frames the step search looks at: tracks longer than this are searched on
/// [`SEARCH_BLOCKS`] evenly spread blocks of consecutive frames, then checked at full length.
pub(crate) const SEARCH_FRAMES: usize = 1000;
const SEARCH_BLOCKS: usize = 8;

fn search_sample(track: &Track) -> Option<Track> {
    if track.n <= SEARCH_FRAMES {
        return None;
    }
    let block = SEARCH_FRAMES / SEARCH_BLOCKS;
    let mut c = Vec::with_capacity(SEARCH_FRAMES * track.t);
    for b in 0..SEARCH_BLOCKS {
        let start = b * (track.n - block) / (SEARCH_BLOCKS - 1);
        c.extend_from_slice(&track.c[start * track.t..(start + block) * track.t]);
    }
    Some(Track {
        n: block * SEARCH_BLOCKS,
        t: track.t,
        c,
    })
}

/// The finest step whose bits fit `budget` for one λ (bracketed secant search on log Δ:
/// the rate is nearly linear in log Δ), with its squared error.
fn search_step(
    track: &Track,
    mode_sd: &[f64],
    budget: f64,
    lambda: f64,
    max_sd: f64,
    fits: &[(i16, i16)],
) -> Option<(f64, f64)> {
    let eval = |ln_step: f64| {
        let s = settings_with(fits, mode_sd, ln_step.exp());
        let (bits, rec) = count_bits(track, &s, lambda);
        (bits, squared_error(track, &rec))
    };
    // Bracket: `lo` too many bits, `hi` within budget.
    let (mut lo, mut hi) = ((max_sd * 1e-5).ln(), (max_sd * 4.0).ln());
    let (mut b_lo, _) = eval(lo);
    let (mut b_hi, mut e_hi) = eval(hi);
    if b_hi > budget {
        return None;
    }
    if b_lo <= budget {
        return Some((lo, eval(lo).1));
    }
    for _ in 0..14 {
        // Secant in (ln Δ, bits), kept inside the bracket (bisection when it strays).
        let mut x = hi - (b_hi - budget) * (hi - lo) / (b_hi - b_lo);
        if !(x > lo + 0.05 * (hi - lo) && x < hi - 0.05 * (hi - lo)) {
            x = 0.5 * (lo + hi);
        }
        let (b, e) = eval(x);
        if b <= budget {
            hi = x;
            b_hi = b;
            e_hi = e;
            if b >= 0.99 * budget {
                break;
            }
        } else {
            lo = x;
            b_lo = b;
        }
        if hi - lo < 0.002 {
            break;
        }
    }
    Some((hi, e_hi))
}

/// Searches, for each λ in [`LAMBDAS`] (in parallel), the finest step whose appearance rate
/// does not exceed `kbps`, keeps the pair with the least squared error, and encodes with it.
/// Long tracks are searched on a sample of blocks, then the step is coarsened until the whole
/// track fits. Returns the settings, the payload and the values the decoder will output.
pub(crate) fn encode_at_rate(
    track: &Track,
    mode_sd: &[f64],
    fps: f64,
    kbps: f64,
) -> (RdSettings, Vec<u8>, Vec<f64>) {
    use rayon::prelude::*;
    let max_sd = mode_sd.iter().cloned().fold(0.0, f64::max);
    let sample = search_sample(track);
    let probe = sample.as_ref().unwrap_or(track);
    let budget_of = |n: usize| kbps * 1000.0 * n as f64 / fps;
    // Predictors are fitted on the whole track, once.
    let fits: Vec<(i16, i16)> = (0..track.t).map(|k| fit_ar2(track, k)).collect();
    let found: Vec<(f64, f64, f64)> = LAMBDAS
        .par_iter()
        .filter_map(|&lambda| {
            search_step(probe, mode_sd, budget_of(probe.n), lambda, max_sd, &fits)
                .map(|(ln_step, err)| (err, ln_step, lambda))
        })
        .collect();
    let Some(&(_, mut ln_step, lambda)) = found.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
        let s = settings_for_step(track, mode_sd, max_sd * 4.0);
        let (bytes, rec) = encode(track, &s, 0.0);
        return (s, bytes, rec);
    };
    let budget = budget_of(track.n);
    for _ in 0..8 {
        let s = settings_with(&fits, mode_sd, ln_step.exp());
        let (bytes, rec) = encode(track, &s, lambda);
        let bits = bytes.len() as f64 * 8.0;
        if sample.is_none() || bits <= budget {
            return (s, bytes, rec);
        }
        // About one bit per active value per halving of the step.
        let active = s.predictors.iter().filter(|p| p.is_some()).count().max(1);
        let over = (bits - budget) / (active * track.n) as f64;
        ln_step += (over.max(0.002) * std::f64::consts::LN_2).min(1.0);
    }
    let s = settings_with(&fits, mode_sd, ln_step.exp());
    let (bytes, rec) = encode(track, &s, lambda);
    (s, bytes, rec)
}

/// Decodes `n × t` values from a payload starting at stream byte `start`.
pub fn decode(
    payload: &[u8],
    n: usize,
    t: usize,
    s: &RdSettings,
    start: usize,
) -> Result<Vec<f64>, CodecError> {
    let mut dec = RangeDecoder::new(payload).map_err(|e| CodecError::Payload {
        payload: "appearance",
        byte_offset: start,
        frame: 0,
        what: e.to_string(),
    })?;
    let rec = decode_from(&mut dec, n, t, s, start)?;
    dec.check().map_err(|e| CodecError::Payload {
        payload: "appearance",
        byte_offset: start,
        frame: n,
        what: e.to_string(),
    })?;
    Ok(rec)
}

/// Decodes from a range decoder shared with other data (the phone stream's residual).
pub(crate) fn decode_from(
    dec: &mut RangeDecoder,
    n: usize,
    t: usize,
    s: &RdSettings,
    start: usize,
) -> Result<Vec<f64>, CodecError> {
    let step = s.step as f64;
    let coeffs: Vec<Option<(f64, f64)>> = s
        .predictors
        .iter()
        .map(|p| p.map(|(a, b)| (a as f64 / Q12, b as f64 / Q12)))
        .collect();
    let mut models = vec![IntModel::default(); t];
    let mut last_q = vec![0i64; t];
    let mut rec = vec![0.0; n * t];
    for i in 0..n {
        // A damaged frame count must not make the decoder run on past its data for long.
        dec.check().map_err(|e| CodecError::Payload {
            payload: "appearance",
            byte_offset: start,
            frame: i,
            what: e.to_string(),
        })?;
        for k in 0..t {
            let Some((a1, a2)) = coeffs[k] else { continue };
            let r1 = if i >= 1 { rec[(i - 1) * t + k] } else { 0.0 };
            let r2 = if i >= 2 { rec[(i - 2) * t + k] } else { 0.0 };
            let pred = a1 * r1 + a2 * r2;
            let q = models[k]
                .get(dec, last_q[k].unsigned_abs() as usize)
                .map_err(|e| CodecError::Payload {
                    payload: "appearance",
                    byte_offset: start,
                    frame: i,
                    what: format!("mode {}: {e}", k + 1),
                })?;
            last_q[k] = q;
            let v = pred + q as f64 * step;
            if !v.is_finite() {
                return Err(CodecError::Payload {
                    payload: "appearance",
                    byte_offset: start,
                    frame: i,
                    what: format!("mode {} decodes to a non-finite value", k + 1),
                });
            }
            rec[i * t + k] = v;
        }
    }
    Ok(rec)
}

/// Encodes into a range encoder shared with other data (the phone stream's residual).
pub(crate) fn encode_into(track: &Track, s: &RdSettings, enc: &mut RangeEncoder) -> Vec<f64> {
    code(track, s, 0.0, enc)
}
