//! Pose coding: raw 32-bit floats (for the float32 reference), or DPCM with adaptive range
//! coding. The default (`Dpcm3`) predicts by damped second-order extrapolation (a value whose
//! last residual was zero held still), sets every step by how far it moves the landmarks
//! (1/6 px) and has a dead zone; the older codings
//! (`Dpcm`, `Dpcm2`: fixed steps of 0.1 % of the first frame's scale, 2^-10 rad and 1/8 px)
//! still decode. Their rotation and scale steps moved a 20-pixel face's landmarks by 0.02 px,
//! six times finer than the translation's. On carphone `b` (`eval codec`, rd:1.2) the default
//! went from 753 to 493 bit/s at the same face PSNR (27.10 dB); on the built-in talker's
//! 14-mode model (rd:1.8) from 298 to 227 bit/s for 0.07 dB (29.79 against 29.86). The
//! issue's 150 bit/s is not reached: carphone's head moves 0.6–0.8 px a frame, a shake no
//! prediction foresees.
//! It is reported apart from the appearance.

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
    /// As `Dpcm2` (damped second-order prediction, but a value whose last residual was zero
    /// is predicted to stay), with every step set by how far it moves the landmarks:
    /// `step_px` pixels
    /// of translation, and the rotation and scale steps that move the landmarks' RMS radius
    /// (`scale_ref / √68` for the unit-norm mean shape) by as much; residuals within
    /// [`DEADZONE`] of a step of zero are sent as zero, so a still head does not flicker
    /// between two levels.
    Dpcm3 {
        /// The scale the DPCM of the scale starts from.
        scale_ref: f32,
        /// Landmark displacement (pixels) of one step of any of the four values.
        step_px: f32,
    },
}

/// Landmark displacement (pixels) of one pose step by default: each value within 0.12 px
/// (with the dead zone). A quarter of a pixel cost the built-in talker's sharp 150-pixel
/// face 0.24 dB of face PSNR (a sixth: 0.07 dB); on carphone neither cost any.
pub const DEFAULT_STEP_PX: f64 = 1.0 / 6.0;

/// Share of a step by which rounding leans towards zero in `Dpcm3`.
pub(crate) const DEADZONE: f64 = 0.2;

/// Share of the last reconstructed velocity carried into the prediction of `Dpcm2`.
pub(crate) const VELOCITY_GAIN: f64 = 0.75;

fn predict(order2: bool, r1: &[f64; 4], r2: &[f64; 4]) -> [f64; 4] {
    if order2 {
        std::array::from_fn(|j| r1[j] + VELOCITY_GAIN * (r1[j] - r2[j]))
    } else {
        *r1
    }
}

/// The prediction of `Dpcm3`: as `predict`'s second order, but a value whose last residual
/// was zero is predicted to stay (a velocity carried on after the head stopped would make it
/// drift, and the dead zone then step it back: a still head would shimmer).
fn predict_held(r1: &[f64; 4], r2: &[f64; 4], last_q: &[i64; 4]) -> [f64; 4] {
    std::array::from_fn(|j| {
        if last_q[j] == 0 {
            r1[j]
        } else {
            r1[j] + VELOCITY_GAIN * (r1[j] - r2[j])
        }
    })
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
        Ok(PoseCoding::Dpcm3 {
            scale_ref: s0,
            step_px: DEFAULT_STEP_PX as f32,
        })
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
            PoseCoding::Dpcm3 { scale_ref, step_px } => {
                s.u8(4);
                s.f32(*scale_ref);
                s.f32(*step_px);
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
            4 => {
                let scale_ref = r.f32("pose scale reference")?;
                if !(scale_ref.is_finite() && scale_ref > 0.0) {
                    return Err(r.bad(
                        4,
                        format!("pose scale reference {scale_ref} (expected > 0)"),
                    ));
                }
                let step_px = r.f32("pose step")?;
                if !(step_px.is_finite() && step_px > 0.0 && step_px <= 64.0) {
                    return Err(r.bad(4, format!("pose step {step_px} px (expected 0 to 64)")));
                }
                Ok(PoseCoding::Dpcm3 { scale_ref, step_px })
            }
            k => Err(r.bad(1, format!("pose coding {k} (expected 0 to 4)"))),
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

/// The quantiser of a DPCM coding: steps of (scale, rotation, tx, ty), whether prediction is
/// second order, and the dead zone.
fn quantiser(coding: &PoseCoding) -> Option<([f64; 4], bool, f64)> {
    match *coding {
        PoseCoding::Dpcm { scale_ref } | PoseCoding::Dpcm2 { scale_ref } => Some((
            [
                scale_ref as f64 * SCALE_STEP_REL,
                ROTATION_STEP_RAD,
                TRANSLATION_STEP_PX,
                TRANSLATION_STEP_PX,
            ],
            matches!(coding, PoseCoding::Dpcm2 { .. }),
            0.0,
        )),
        PoseCoding::Dpcm3 { scale_ref, step_px } => {
            // RMS landmark radius of the unit-norm mean shape at scale s: s / √68.
            let root_n = (crate::geometry::N_LANDMARKS as f64).sqrt();
            let d = step_px as f64;
            Some((
                [d * root_n, d * root_n / scale_ref as f64, d, d],
                true,
                DEADZONE,
            ))
        }
        PoseCoding::Raw | PoseCoding::Absent => None,
    }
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
        PoseCoding::Dpcm { scale_ref }
        | PoseCoding::Dpcm2 { scale_ref }
        | PoseCoding::Dpcm3 { scale_ref, .. } => {
            let (step, order2, deadzone) = quantiser(coding).expect("a DPCM coding");
            let held = matches!(coding, PoseCoding::Dpcm3 { .. });
            let mut r1 = [*scale_ref as f64, 0.0, 0.0, 0.0];
            let mut r2 = r1;
            let mut last_q = [0i64; 4];
            let mut models: [IntModel; 4] = Default::default();
            let mut enc = RangeEncoder::new();
            let mut rec = Vec::with_capacity(poses.len());
            for (k, p) in poses.iter().enumerate() {
                let v = p.to_array();
                let mut cur = if held {
                    predict_held(&r1, &r2, &last_q)
                } else {
                    predict(order2, &r1, &r2)
                };
                for j in 0..4 {
                    let x = (v[j] - cur[j]) / step[j];
                    let q = (x.signum() * (x.abs() - deadzone).max(0.0))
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
        PoseCoding::Dpcm { scale_ref }
        | PoseCoding::Dpcm2 { scale_ref }
        | PoseCoding::Dpcm3 { scale_ref, .. } => {
            let (step, order2, _) = quantiser(coding).expect("a DPCM coding");
            let held = matches!(coding, PoseCoding::Dpcm3 { .. });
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
                let mut cur = if held {
                    predict_held(&r1, &r2, &last_q)
                } else {
                    predict(order2, &r1, &r2)
                };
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

    /// Landmark displacement (RMS over the unit-norm mean shape's radius, pixels) between
    /// two poses: translation, and rotation and scale at the face's radius.
    fn displacement_px(a: &Pose, b: &Pose) -> f64 {
        let radius = a.scale / (crate::geometry::N_LANDMARKS as f64).sqrt();
        let ds = (a.scale - b.scale) / (crate::geometry::N_LANDMARKS as f64).sqrt();
        let dr = radius * (a.rotation_rad - b.rotation_rad);
        let (dx, dy) = (a.tx_px - b.tx_px, a.ty_px - b.ty_px);
        (dx * dx + dy * dy + ds * ds + dr * dr).sqrt()
    }

    /// A head the size of carphone's (a 20-pixel landmark radius, scale ≈ 165) moving about
    /// 0.7 px a frame.
    fn shaky(n: usize) -> Vec<Pose> {
        (0..n)
            .map(|k| {
                let t = k as f64 / 30.0;
                let j = ((k * 7919) % 17) as f64 / 17.0 - 0.5;
                Pose::from_array([
                    165.0 + 3.0 * (0.8 * t).sin() + 0.5 * j,
                    0.02 * (1.3 * t).sin(),
                    90.0 + 5.0 * (2.1 * t).sin() + 0.6 * j,
                    70.0 + 4.0 * (1.7 * t).cos() - 0.6 * j,
                ])
            })
            .collect()
    }

    #[test]
    fn landmark_sized_steps_cost_a_quarter_less_than_fixed_ones_within_a_sixth_pixel_a_value() {
        let poses = shaky(300);
        let old = PoseCoding::Dpcm2 { scale_ref: 165.0 };
        let new = PoseCoding::dpcm_for(&poses).unwrap();
        assert!(matches!(new, PoseCoding::Dpcm3 { .. }), "{new:?}");
        let (b_old, _) = encode(&poses, &old).unwrap();
        let (b_new, rec) = encode(&poses, &new).unwrap();
        assert!(
            4 * b_new.len() < 3 * b_old.len(),
            "{} vs {} bytes",
            b_new.len(),
            b_old.len()
        );
        assert_eq!(decode(&b_new, &new, poses.len(), 0).unwrap(), rec);
        // Each of the four values is off by at most (½ + dead zone) of a step.
        let bound = (0.5 + DEADZONE) * DEFAULT_STEP_PX * 2.0 + 1e-6;
        let worst = poses
            .iter()
            .zip(&rec)
            .map(|(p, r)| displacement_px(p, r))
            .fold(0.0, f64::max);
        assert!(worst <= bound, "{worst} px (bound {bound})");
    }

    #[test]
    fn the_coding_adds_no_jitter_a_still_head_stays_still_and_a_noisy_one_no_noisier() {
        let still = vec![Pose::from_array([165.0, 0.01, 90.3, 70.1]); 200];
        let coding = PoseCoding::dpcm_for(&still).unwrap();
        let (bytes, rec) = encode(&still, &coding).unwrap();
        assert!(
            rec.windows(2).skip(1).all(|w| w[0] == w[1]),
            "the decoded head moves"
        );
        assert!(bytes.len() * 8 < still.len(), "{} bytes", bytes.len());
        // ±0.1 px of noise: the decoded track moves no more from frame to frame.
        let noisy: Vec<Pose> = (0..200)
            .map(|k| {
                let j = ((k * 7919) % 11) as f64 / 11.0 - 0.5;
                Pose::from_array([165.0, 0.0, 90.0 + 0.2 * j, 70.0 - 0.2 * j])
            })
            .collect();
        let (_, rec) = encode(&noisy, &PoseCoding::dpcm_for(&noisy).unwrap()).unwrap();
        let motion = |t: &[Pose]| {
            let d: f64 = t[1..]
                .windows(2)
                .map(|w| displacement_px(&w[0], &w[1]).powi(2))
                .sum();
            (d / (t.len() - 2) as f64).sqrt()
        };
        let (m_in, m_out) = (motion(&noisy), motion(&rec));
        assert!(m_out <= m_in, "decoded {m_out} px a frame, input {m_in}");
    }

    #[test]
    fn a_pose_step_out_of_range_is_refused_with_its_value() {
        let mut s = ByteSink::default();
        PoseCoding::Dpcm3 {
            scale_ref: 2.0,
            step_px: -1.0,
        }
        .write(&mut s);
        let e = PoseCoding::read(&mut ByteSource::new(&s.bytes, 0)).unwrap_err();
        assert!(e.to_string().contains("pose step -1"), "{e}");
    }
}
