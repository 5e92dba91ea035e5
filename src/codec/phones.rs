//! The phone stream: the phones of an alignment (order-0 adaptive coding over a 6-level binary
//! tree) and their durations in frames (adaptive Exp-Golomb, one model per phone class), and
//! optionally a coarse `rd`-coded residual track with its pose. The decoder rebuilds the
//! alignment on the frame grid and asks a [`Regenerator`] for c(t).

use super::range::{IntModel, Prob, RangeDecoder, RangeEncoder};
use super::rd::{self, RdSettings};
use super::stream::{ByteSink, ByteSource};
use super::{pose, CodecContext, CodecError, Encoded, Regenerator};
use crate::model::params::Params;
use crate::phonetics::{Alignment, Phone, Segment};
use nalgebra::DVector;

/// Residual step in units of the largest mode s.d.: coarse, so only the first few modes of
/// the residual are sent (reverse water-filling drops modes with sd_k < 0.29 · this · sd_1).
pub(crate) const RESIDUAL_STEP_SD: f64 = 1.0;

/// Largest number of phones a stream may declare.
pub(crate) const MAX_SEGMENTS: u32 = 1 << 20;

/// The coded settings of a phone stream.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneSettings {
    /// Number of phones.
    pub n_segments: u32,
    /// The coarse residual's settings, when the stream has one.
    pub residual: Option<RdSettings>,
}

impl PhoneSettings {
    /// Writes the settings into the stream header.
    pub fn write(&self, s: &mut ByteSink) {
        s.u32(self.n_segments);
        match &self.residual {
            None => s.u8(0),
            Some(r) => {
                s.u8(1);
                r.write(s);
            }
        }
    }

    pub(crate) fn read(
        r: &mut ByteSource,
        t: usize,
        frames: usize,
        version: u16,
    ) -> Result<PhoneSettings, CodecError> {
        let n_segments = r.u32("number of phones")?;
        if n_segments == 0 || n_segments as usize > frames.max(1) || n_segments > MAX_SEGMENTS {
            return Err(r.bad(
                4,
                format!("{n_segments} phones for {frames} frames (expected 1..=frames)"),
            ));
        }
        let residual = match r.u8("residual flag")? {
            0 => None,
            1 => Some(RdSettings::read(r, t, version)?),
            f => return Err(r.bad(1, format!("residual flag {f} (expected 0 or 1)"))),
        };
        Ok(PhoneSettings {
            n_segments,
            residual,
        })
    }
}

fn class_of(p: Phone) -> usize {
    if p.is_silence() {
        0
    } else if p.is_vowel() {
        1
    } else {
        2
    }
}

/// The end frame of each segment on the frame grid: every phone keeps at least one frame and
/// the last ends at `n_frames`.
pub(crate) fn frame_ends(
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
) -> Result<Vec<usize>, CodecError> {
    alignment
        .validate(0.5 / fps)
        .map_err(CodecError::Alignment)?;
    let m = alignment.segments.len();
    let start = (alignment.start_s() * fps).round().max(0.0) as usize;
    if start != 0 {
        return Err(CodecError::Input(format!(
            "alignment starts at {} s (frame {start}); a phone stream starts at frame 0",
            alignment.start_s()
        )));
    }
    if m > n_frames {
        return Err(CodecError::Input(format!(
            "alignment has {m} phones but only {n_frames} frames (a phone needs at least one)"
        )));
    }
    let mut ends = Vec::with_capacity(m);
    let mut prev = 0usize;
    for (i, s) in alignment.segments.iter().enumerate() {
        let want = (s.end_s * fps).round().max(0.0) as usize;
        let e = if i + 1 == m {
            n_frames
        } else {
            want.max(prev + 1).min(n_frames - (m - 1 - i))
        };
        ends.push(e);
        prev = e;
    }
    Ok(ends)
}

/// The alignment the decoder will see: the phones with boundaries on the frame grid.
pub fn on_frames(
    alignment: &Alignment,
    fps: f64,
    n_frames: usize,
) -> Result<Alignment, CodecError> {
    let ends = frame_ends(alignment, fps, n_frames)?;
    Ok(build_alignment(&alignment.phones(), &ends, fps))
}

fn build_alignment(phones: &[Phone], ends: &[usize], fps: f64) -> Alignment {
    let mut prev = 0usize;
    Alignment::new(
        phones
            .iter()
            .zip(ends)
            .map(|(&phone, &e)| {
                let s = Segment {
                    phone,
                    start_s: prev as f64 / fps,
                    end_s: e as f64 / fps,
                };
                prev = e;
                s
            })
            .collect(),
    )
}

struct Models {
    tree: [Prob; 64],
    dur: [IntModel; 3],
}

impl Models {
    fn new() -> Self {
        Models {
            tree: [Prob::default(); 64],
            dur: Default::default(),
        }
    }
}

/// Encodes `alignment` (and the residual track, when given) as a phone stream's appearance payload and settings.
pub fn encode(
    alignment: &Alignment,
    residual: Option<&Params>,
    ctx: &CodecContext,
) -> Result<Encoded, CodecError> {
    let n_frames = match residual {
        Some(r) => r.frames.len(),
        None => alignment.n_frames(ctx.fps),
    };
    if n_frames > super::stream::MAX_FRAMES as usize {
        return Err(CodecError::Input(format!("{n_frames} frames is too many")));
    }
    let ends = frame_ends(alignment, ctx.fps, n_frames)?;
    let mode = super::Mode::Phones {
        residual: residual.is_some(),
    };
    let name = residual.map_or("", |r| r.sentence.as_str());
    let mut sink = ByteSink::default();
    super::header_for(name, ctx, n_frames, &mode).write(&mut sink);
    let mut enc = RangeEncoder::new();
    let mut m = Models::new();
    let mut prev = 0usize;
    for (s, &e) in alignment.segments.iter().zip(&ends) {
        let idx = s.phone.index();
        let mut node = 1usize;
        for b in (0..6).rev() {
            let bit = (idx >> b) & 1 == 1;
            super::range::BinSink::bit(&mut enc, &mut m.tree[node], bit);
            node = 2 * node + bit as usize;
        }
        m.dur[class_of(s.phone)].put_magnitude(&mut enc, (e - prev) as u64);
        prev = e;
    }
    let (res_settings, poses) = match residual {
        Some(r) => {
            let track = super::track_of(r, ctx)?;
            let max_sd = ctx.mode_sd.iter().cloned().fold(0.0, f64::max);
            let s = rd::settings_for_step(&track, ctx.mode_sd, RESIDUAL_STEP_SD * max_sd);
            rd::encode_into(&track, &s, &mut enc);
            (Some(s), r.frames.iter().map(|f| f.pose).collect::<Vec<_>>())
        }
        None => (None, Vec::new()),
    };
    PhoneSettings {
        n_segments: alignment.segments.len() as u32,
        residual: res_settings,
    }
    .write(&mut sink);
    let coding = if residual.is_some() {
        pose::PoseCoding::dpcm_for(&poses)?
    } else {
        pose::PoseCoding::Absent
    };
    coding.write(&mut sink);
    let (pose_bytes, _) = pose::encode(&poses, &coding)?;
    let appearance = enc.finish();
    let bytes = super::stream::finish(sink, &appearance, &pose_bytes);
    let stats = super::stats_of(
        bytes.len(),
        appearance.len(),
        pose_bytes.len(),
        n_frames,
        ctx.fps,
        mode.name(),
    );
    Ok(Encoded { bytes, stats })
}

/// `regen`'s c(t) for `alignment` (on the frame grid), checked to hold `n` frames of `t`
/// parameters.
pub(crate) fn regenerate(
    regen: &dyn Regenerator,
    alignment: &Alignment,
    n: usize,
    t: usize,
) -> Result<Vec<DVector<f64>>, CodecError> {
    let gen = regen
        .generate(alignment, n)
        .map_err(CodecError::Regenerator)?;
    if gen.len() != n {
        return Err(CodecError::RegeneratorFrames {
            found: gen.len(),
            expected: n,
        });
    }
    if let Some((frame, v)) = gen.iter().enumerate().find(|(_, v)| v.len() != t) {
        return Err(CodecError::RegeneratorModes {
            frame,
            found: v.len(),
            expected: t,
        });
    }
    Ok(gen)
}

/// Decodes the phone payload (and residual) and regenerates c(t).
pub fn decode(
    payload: &[u8],
    s: &PhoneSettings,
    n: usize,
    t: usize,
    fps: f64,
    regen: &dyn Regenerator,
    start: usize,
) -> Result<(Vec<f64>, Alignment), CodecError> {
    let bad = |frame: usize, what: String| CodecError::Payload {
        payload: "phone",
        byte_offset: start,
        frame,
        what,
    };
    // Every phone takes seven coded decisions at least (six for the phone, one for its
    // duration): a phone count the payload cannot hold is refused before allocating for it.
    let most = super::range::max_decisions(payload.len()) / 7;
    if u64::from(s.n_segments) > most {
        return Err(bad(
            0,
            format!(
                "the header says {} phones, but a {}-byte phone payload holds at most {most}",
                s.n_segments,
                payload.len()
            ),
        ));
    }
    let mut dec = RangeDecoder::new(payload).map_err(|e| bad(0, e.to_string()))?;
    let mut m = Models::new();
    let mut phones = Vec::with_capacity(s.n_segments as usize);
    let mut ends = Vec::with_capacity(s.n_segments as usize);
    let mut prev = 0usize;
    for i in 0..s.n_segments as usize {
        let mut node = 1usize;
        for _ in 0..6 {
            let bit = dec.bit(&mut m.tree[node]);
            node = 2 * node + bit as usize;
        }
        let idx = node - 64;
        let phone = *Phone::ALL
            .get(idx)
            .ok_or_else(|| bad(prev, format!("phone {i}: code {idx} is not a phone")))?;
        let dur = m.dur[class_of(phone)]
            .get_magnitude(&mut dec)
            .map_err(|e| bad(prev, format!("phone {i} duration: {e}")))?;
        let e = (prev as u64).saturating_add(dur);
        if e > n as u64 {
            return Err(bad(
                prev,
                format!("phone {i} ({phone}) ends at frame {e}, past the {n} frames"),
            ));
        }
        phones.push(phone);
        ends.push(e as usize);
        prev = e as usize;
    }
    if prev != n {
        return Err(bad(
            prev,
            format!("the phones end at frame {prev}, not at the stream's {n} frames"),
        ));
    }
    let residual = match &s.residual {
        Some(rs) => Some(rd::decode_from(&mut dec, n, t, rs, start)?),
        None => None,
    };
    dec.check().map_err(|e| bad(n, e.to_string()))?;
    let alignment = build_alignment(&phones, &ends, fps);
    let gen = regenerate(regen, &alignment, n, t)?;
    let mut c = Vec::with_capacity(n * t);
    for v in &gen {
        c.extend(v.iter());
    }
    if let Some(r) = residual {
        for (a, b) in c.iter_mut().zip(r) {
            *a += b;
        }
    }
    Ok((c, alignment))
}
