//! Pose coding: raw 32-bit floats (for the float32 reference), or DPCM (first-order, or with a
//! damped second-order prediction, the default) with fixed
//! steps (0.1 % of the first frame's scale, 2^-10 rad, 1/8 px) and adaptive range coding.
//! Pose changes slowly, so this costs little; it is reported apart from the appearance.

use super::range::{IntModel, RangeDecoder, RangeEncoder, MAX_MAGNITUDE};
use super::stream::{ByteSink, ByteSource};
use super::CodecError;
use crate::geometry::Pose;

pub(crate) const ROTATION_STEP_RAD: f64 = 1.0 / 1024.0;
pub(crate) const TRANSLATION_STEP_PX: f64 = 0.125;
pub(crate) const SCALE_STEP_REL: f64 = 1.0 / 1024.0;

/// How the pose payload is coded.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseCoding {
    /// Four 32-bit floats a frame.
    Raw,
    /// DPCM around the first frame's scale `scale_ref`.
    Dpcm {
        /// The scale the DPCM of the log scale starts from.
        scale_ref: f32,
    },
    /// No pose sent: the decoder outputs the identity pose.
    Absent,
    /// As `Dpcm`, but each value is predicted by damped linear extrapolation of the last two
    /// reconstructed poses (`VELOCITY_GAIN`): head motion is smooth at 25 Hz, so the
    /// velocity persists and the residual is smaller than the first difference.
    Dpcm2 {
        /// The scale the DPCM of the log scale starts from.
        scale_ref: f32,
    },
}

/// Share of the last reconstructed velocity carried into the prediction of `Dpcm2`.
pub(crate) const VELOCITY_GAIN: f64 = 0.75;

fn predict(order2: bool, r1: &[f64; 4], r2: &[f64; 4]) -> [f64; 4] {
    if order2 {
        std::array::from_fn(|j| r1[j] + VELOCITY_GAIN * (r1[j] - r2[j]))
    } else {
        *r1
    }
}

impl PoseCoding {
    /// DPCM settings for a track (the scale must be positive and finite).
    pub(crate) fn dpcm_for(poses: &[Pose]) -> Result<PoseCoding, CodecError> {
        check(poses)?;
        let s0 = poses.first().map_or(1.0, |p| p.scale) as f32;
        if !(s0.is_finite() && s0 > 0.0) {
            return Err(CodecError::Input(format!(
                "frame 0 pose scale {s0} (expected positive)"
            )));
        }
        Ok(PoseCoding::Dpcm2 { scale_ref: s0 })
    }

    /// Writes the pose coding into the stream header.
    pub fn write(&self, s: &mut ByteSink) {
        match self {
            PoseCoding::Raw => s.u8(0),
            PoseCoding::Dpcm { scale_ref } => {
                s.u8(1);
                s.f32(*scale_ref);
            }
            PoseCoding::Absent => s.u8(2),
            PoseCoding::Dpcm2 { scale_ref } => {
                s.u8(3);
                s.f32(*scale_ref);
            }
        }
    }

    pub(crate) fn read(r: &mut ByteSource) -> Result<PoseCoding, CodecError> {
        match r.u8("pose coding")? {
            0 => Ok(PoseCoding::Raw),
            k @ (1 | 3) => {
                let s = r.f32("pose scale reference")?;
                if !(s.is_finite() && s > 0.0) {
                    return Err(r.bad(4, format!("pose scale reference {s} (expected > 0)")));
                }
                Ok(if k == 1 {
                    PoseCoding::Dpcm { scale_ref: s }
                } else {
                    PoseCoding::Dpcm2 { scale_ref: s }
                })
            }
            2 => Ok(PoseCoding::Absent),
            k => Err(r.bad(1, format!("pose coding {k} (expected 0, 1, 2 or 3)"))),
        }
    }
}

fn check(poses: &[Pose]) -> Result<(), CodecError> {
    for (k, p) in poses.iter().enumerate() {
        if p.to_array()
            .iter()
            .any(|v| !v.is_finite() || v.abs() > 1e30)
        {
            return Err(CodecError::Input(format!("frame {k} pose is not finite")));
        }
    }
    Ok(())
}

fn steps(scale_ref: f32) -> [f64; 4] {
    [
        scale_ref as f64 * SCALE_STEP_REL,
        ROTATION_STEP_RAD,
        TRANSLATION_STEP_PX,
        TRANSLATION_STEP_PX,
    ]
}

/// Encodes poses; returns the payload and the poses the decoder will output.
pub fn encode(poses: &[Pose], coding: &PoseCoding) -> Result<(Vec<u8>, Vec<Pose>), CodecError> {
    check(poses)?;
    match coding {
        PoseCoding::Absent => Ok((Vec::new(), vec![Pose::IDENTITY; poses.len()])),
        PoseCoding::Raw => {
            let mut out = Vec::with_capacity(poses.len() * 16);
            let mut rec = Vec::with_capacity(poses.len());
            for p in poses {
                let a = p.to_array().map(|v| v as f32);
                for v in a {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                rec.push(Pose::from_array(a.map(|v| v as f64)));
            }
            Ok((out, rec))
        }
        PoseCoding::Dpcm { scale_ref } | PoseCoding::Dpcm2 { scale_ref } => {
            let order2 = matches!(coding, PoseCoding::Dpcm2 { .. });
            let step = steps(*scale_ref);
            let mut r1 = [*scale_ref as f64, 0.0, 0.0, 0.0];
            let mut r2 = r1;
            let mut last_q = [0i64; 4];
            let mut models: [IntModel; 4] = Default::default();
            let mut enc = RangeEncoder::new();
            let mut rec = Vec::with_capacity(poses.len());
            for (k, p) in poses.iter().enumerate() {
                let v = p.to_array();
                let mut cur = predict(order2, &r1, &r2);
                for j in 0..4 {
                    let q = ((v[j] - cur[j]) / step[j])
                        .round()
                        .clamp(-(MAX_MAGNITUDE as f64), MAX_MAGNITUDE as f64)
                        as i64;
                    models[j].put(&mut enc, q, last_q[j].unsigned_abs() as usize);
                    last_q[j] = q;
                    cur[j] += q as f64 * step[j];
                }
                if cur.iter().any(|v| !v.is_finite()) {
                    return Err(CodecError::Input("pose prediction overflowed".into()));
                }
                // No velocity before the second frame: frame 0 is predicted from the
                // scale reference alone.
                r2 = if k == 0 { cur } else { r1 };
                r1 = cur;
                rec.push(Pose::from_array(cur));
            }
            Ok((enc.finish(), rec))
        }
    }
}

/// Decodes `n` poses from the payload starting at stream byte `start`.
pub fn decode(
    payload: &[u8],
    coding: &PoseCoding,
    n: usize,
    start: usize,
) -> Result<Vec<Pose>, CodecError> {
    let bad = |frame: usize, what: String| CodecError::Payload {
        payload: "pose",
        byte_offset: start,
        frame,
        what,
    };
    match coding {
        PoseCoding::Absent => {
            if !payload.is_empty() {
                return Err(bad(0, "a stream without pose has a pose payload".into()));
            }
            Ok(vec![Pose::IDENTITY; n])
        }
        PoseCoding::Raw => {
            if payload.len() != 16 * n {
                return Err(bad(
                    0,
                    format!("{} bytes, expected 16 a frame = {}", payload.len(), 16 * n),
                ));
            }
            let mut out = Vec::with_capacity(n);
            for (k, c) in payload.chunks_exact(16).enumerate() {
                let f =
                    |i: usize| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().unwrap()) as f64;
                let a = [f(0), f(1), f(2), f(3)];
                if a.iter().any(|v| !v.is_finite()) {
                    return Err(bad(k, "pose is not finite".into()));
                }
                out.push(Pose::from_array(a));
            }
            Ok(out)
        }
        PoseCoding::Dpcm { scale_ref } | PoseCoding::Dpcm2 { scale_ref } => {
            let order2 = matches!(coding, PoseCoding::Dpcm2 { .. });
            let step = steps(*scale_ref);
            let mut r1 = [*scale_ref as f64, 0.0, 0.0, 0.0];
            let mut r2 = r1;
            let mut last_q = [0i64; 4];
            let mut models: [IntModel; 4] = Default::default();
            // Every frame takes four coded decisions at least: a frame count the payload
            // cannot hold is refused before anything is allocated for it.
            let most = super::range::max_decisions(payload.len()) / 4;
            if n as u64 > most {
                return Err(bad(
                    0,
                    format!(
                        "the header says {n} frames, but a {}-byte pose payload holds at most {most}",
                        payload.len()
                    ),
                ));
            }
            let mut dec = RangeDecoder::new(payload).map_err(|e| bad(0, e.to_string()))?;
            let mut out = Vec::with_capacity(n);
            for k in 0..n {
                dec.check().map_err(|e| bad(k, e.to_string()))?;
                let mut cur = predict(order2, &r1, &r2);
                for j in 0..4 {
                    let q = models[j]
                        .get(&mut dec, last_q[j].unsigned_abs() as usize)
                        .map_err(|e| bad(k, e.to_string()))?;
                    last_q[j] = q;
                    cur[j] += q as f64 * step[j];
                }
                if cur.iter().any(|v| !v.is_finite()) {
                    return Err(bad(k, "pose is not finite".into()));
                }
                // No velocity before the second frame: frame 0 is predicted from the
                // scale reference alone.
                r2 = if k == 0 { cur } else { r1 };
                r1 = cur;
                out.push(Pose::from_array(cur));
            }
            dec.check().map_err(|e| bad(n, e.to_string()))?;
            Ok(out)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slow sway with a little jitter, like a talking head at 25 Hz.
    fn sway(n: usize) -> Vec<Pose> {
        (0..n)
            .map(|k| {
                let t = k as f64 / 25.0;
                let j = ((k * 7919) % 13) as f64 / 13.0 - 0.5;
                Pose::from_array([
                    2.0 + 0.02 * (0.7 * t).sin(),
                    0.03 * (1.1 * t).sin(),
                    180.0 + 6.0 * (0.9 * t).sin() + 0.1 * j,
                    144.0 + 4.0 * (1.3 * t).cos() - 0.1 * j,
                ])
            })
            .collect()
    }

    #[test]
    fn the_cheapest_pose_track_stays_within_the_frame_bound() {
        // A still head is the cheapest track there is (every decision at its most probable):
        // the bound on frames a payload can hold must not refuse it.
        let n = 200_000;
        let poses = vec![Pose::from_array([2.0, 0.0, 100.0, 100.0]); n];
        let coding = PoseCoding::Dpcm2 { scale_ref: 2.0 };
        let (bytes, rec) = encode(&poses, &coding).unwrap();
        let most = crate::codec::range::max_decisions(bytes.len()) / 4;
        assert!(most >= n as u64, "{} bytes, bound {most}", bytes.len());
        assert!(most < 2 * n as u64, "{} bytes, bound {most}", bytes.len());
        assert_eq!(decode(&bytes, &coding, n, 0).unwrap(), rec);
        // Claiming ten times the frames is refused before decoding, with the claim.
        let e = decode(&bytes, &coding, 10 * n, 0).unwrap_err().to_string();
        assert!(e.contains("2000000 frames"), "{e}");
    }

    #[test]
    fn second_order_prediction_costs_less_on_smooth_motion_and_decodes_exactly() {
        let poses = sway(500);
        let first = PoseCoding::Dpcm { scale_ref: 2.0 };
        let second = PoseCoding::Dpcm2 { scale_ref: 2.0 };
        let (b1, _) = encode(&poses, &first).unwrap();
        let (b2, rec) = encode(&poses, &second).unwrap();
        assert!(b2.len() < b1.len(), "{} vs {} bytes", b2.len(), b1.len());
        let dec = decode(&b2, &second, poses.len(), 0).unwrap();
        assert_eq!(dec, rec);
        for (p, r) in poses.iter().zip(&rec) {
            assert!((p.tx_px - r.tx_px).abs() <= TRANSLATION_STEP_PX / 2.0 + 1e-9);
        }
    }
}
